//! Interoperability (issue 6): state files and the Surface Evolver cross-check.
//!
//! * State files round-trip bit for bit, refuse other format versions with a message naming
//!   the file and both versions, and refuse corrupt content without panicking.
//! * The Surface Evolver gate: converged wetfoam states are exported as `.fe` datafiles and
//!   loaded into Surface Evolver 2.70 (`evolver`, Debian package `evolver-nox`) in batch
//!   mode. Its energy of our state must equal ours to [`SE_ENERGY_RTOL`] and its bubble
//!   pressures at our state ours to [`SE_PRESSURE_RTOL`]; then it iterates (`g 5`,
//!   `hessian_seek`) and must not find a lower energy than ours beyond [`SE_NO_DESCENT_RTOL`]
//!   (our state is its minimum too), keeping the areas and leaving the vertices in place. Without `evolver` the gate
//!   prints a loud warning and passes, except under `CI=true`, where it fails.

use super::cli::wait_with_timeout;
use super::common;
use proptest::prelude::*;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;
use wetfoam::energy::Tensions;
use wetfoam::harness::run::{decoration_alpha, RunOutcome};
use wetfoam::io::fe;
use wetfoam::io::state::{self, Physics, Provenance, SolveRecord, State, StateError};
use wetfoam::math::{Real, Vec2};
use wetfoam::network::{decorate, voronoi, Network};
use wetfoam::solver::{self, validity, SolverParams};

/// Energy agreement with Surface Evolver at our state (issue 6). Both evaluate the same
/// exact arcs; measured differences are 1e-16 relative.
const SE_ENERGY_RTOL: Real = 1e-9;
/// Surface Evolver's iterations may not lower the energy below ours by more than this
/// (issue 6). Measured: it moves by at most ~1e-15 relative, from restoring areas that we
/// hold to 1e-13.
const SE_NO_DESCENT_RTOL: Real = 1e-9;
/// Bubble pressures at our state (Surface Evolver's area multipliers against ours), relative
/// to the largest `|p|`: the multipliers of the same stationary point; measured 1e-13.
const SE_PRESSURE_RTOL: Real = 1e-9;
/// Surface Evolver's body areas at load against our targets, relative: our converged areas
/// are within the solver's 1e-13 tolerance, evaluated by another formula (round-off of
/// `O(10)` terms of size `O(area)`).
const SE_AREA_RTOL: Real = 1e-11;
/// Largest vertex displacement by Surface Evolver's iterations, relative to the square root
/// of the mean bubble area. At a minimum the energy is flat to round-off (`eps E`) within a
/// distance `~ sqrt(eps E / k)` of it, so a line search on energies can wander by `O(1e-8)`
/// (measured: 3e-13 on the hexagonal cell, 6e-9 on the disordered foam); a real descent
/// would move by orders of magnitude more.
const SE_DISPLACEMENT_RTOL: Real = 1e-6;
/// Wall-clock limit of one Surface Evolver batch run (a run on these states takes ~50 ms).
const SE_TIMEOUT: Duration = Duration::from_secs(60);
/// The issue's batch iterations: a few gradient steps, then one Hessian seek.
const SE_GRADIENT_STEPS: u32 = 5;

/// A converged wetfoam state from a scene with overrides.
fn solved_state(scene: &str, sets: &[&str]) -> (State, RunOutcome) {
    let out = common::run_scene(scene, sets);
    let sc = common::load(scene, sets);
    let st = State {
        network: out.network.clone(),
        physics: Physics::from_theta_deg(sc.theta_deg),
        provenance: sc.provenance(&sets.iter().map(|s| s.to_string()).collect::<Vec<_>>()),
        solve: Some(SolveRecord::from_report(&out.network, &out.report, out.validity.is_valid())),
    };
    (st, out)
}

/// A fresh scratch directory for one test.
fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("wetfoam-interop-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("scratch directory");
    d
}

fn assert_bit_identical(a: &Network, b: &Network) {
    assert_eq!(a, b);
    let bits = |n: &Network| -> Vec<u64> {
        let mut v = vec![
            n.lattice.l1.x.to_bits(),
            n.lattice.l1.y.to_bits(),
            n.lattice.l2.x.to_bits(),
            n.lattice.l2.y.to_bits(),
        ];
        v.extend(n.positions.iter().flat_map(|p| [p.x.to_bits(), p.y.to_bits()]));
        v.extend(n.edges.iter().map(|e| e.alpha.to_bits()));
        v.extend(n.faces.iter().filter_map(|f| f.target()).map(Real::to_bits));
        v
    };
    assert_eq!(bits(a), bits(b), "a value changed in its last bits");
}

#[test]
fn state_round_trip_is_bit_exact() {
    let dir = scratch("round-trip");
    let (wet, _) = solved_state("hex-cell.toml", &["foam.cells=[2,2]", "physics.theta_deg=10"]);
    // A perturbed, unsolved start: no symmetry, arbitrary last bits everywhere.
    let mut start = wet.clone();
    wetfoam::network::perturb::perturb(&mut start.network, 1e-3, 1e-2, 7);
    start.solve = None;
    // A held film and the floors' forces of two pairs (one never to be tried again).
    start.network.held_films = vec![[0, 1]];
    start.network.hold_forces = vec![([0, 1], 1.234_567_890_123_4e-4), ([1, 2], f64::MAX)];
    let dry_scene = dir.join("dry.toml");
    std::fs::write(&dry_scene, "[foam]\ncells = [3, 2]\n[physics]\ndry = true\n").unwrap();
    let dry = {
        let sc = wetfoam::harness::scene::load(&dry_scene, &[]).unwrap();
        let out = wetfoam::harness::run::run(&sc).unwrap();
        State {
            network: out.network.clone(),
            physics: Physics::from_theta_deg(0.0),
            provenance: Provenance::default(),
            solve: Some(SolveRecord::from_report(&out.network, &out.report, true)),
        }
    };
    for (k, st) in [wet, start, dry].iter().enumerate() {
        let text = st.to_json();
        let back = State::from_json("memory", &text).unwrap_or_else(|e| panic!("{e}"));
        assert_bit_identical(&st.network, &back.network);
        assert_eq!(&back, st);
        assert_eq!(back.to_json(), text, "second round trip changed the text");

        let path = dir.join(format!("state-{k}.json"));
        state::save(&path, st).unwrap();
        let loaded = state::load(&path).unwrap();
        assert_bit_identical(&st.network, &loaded.network);
        assert_eq!(&loaded, st);
    }
    // Atomic writes leave no temporary files behind.
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["dry.toml", "state-0.json", "state-1.json", "state-2.json"]);
    let _ = std::fs::remove_dir_all(&dir);
}

/// `text` with the top-level `"version": 1` replaced by `"version": <v>`.
fn with_version(text: &str, v: &str) -> String {
    let old = format!("\"version\": {},", state::FORMAT_VERSION);
    assert!(text.contains(&old));
    text.replacen(&old, &format!("\"version\": {v},"), 1)
}

#[test]
fn state_of_another_version_is_refused_with_file_and_versions() {
    let (st, _) = solved_state("hex-cell.toml", &[]);
    let text = st.to_json();
    for (v, found, word) in
        [("0", "0", "older"), ("2", "2", "newer"), ("\"1\"", "\"1\"", "integer")]
    {
        let err = State::from_json("old-run/state.json", &with_version(&text, v)).unwrap_err();
        match &err {
            StateError::Version { file, found: f, expected, .. } => {
                assert_eq!(file, "old-run/state.json");
                assert_eq!(f, found);
                assert_eq!(*expected, state::FORMAT_VERSION);
            }
            other => panic!("expected a version error, got {other}"),
        }
        let msg = err.to_string();
        assert!(msg.contains("old-run/state.json"), "{msg}");
        assert!(msg.contains(&format!("version {found}")), "{msg}");
        assert!(msg.contains(&format!("expected version {}", state::FORMAT_VERSION)), "{msg}");
        assert!(msg.contains(word), "{msg}");
    }
    // A missing version, and a file that is not a state at all.
    let no_version = text.replacen(&format!("\"version\": {},", state::FORMAT_VERSION), "", 1);
    let err = State::from_json("s.json", &no_version).unwrap_err();
    assert!(matches!(&err, StateError::Version { found, .. } if found == "missing"), "{err}");
    let err = State::from_json("s.json", r#"{"format": "other", "version": 1}"#).unwrap_err();
    assert!(matches!(err, StateError::NotAState { .. }), "{err}");
    let err = State::from_json("s.json", "{\"format\": ").unwrap_err();
    assert!(matches!(err, StateError::Parse { .. }), "{err}");
    assert!(err.to_string().starts_with("s.json: "), "{err}");
}

#[test]
fn corrupt_states_are_refused_by_name() {
    let (st, _) = solved_state("hex-cell.toml", &[]);
    let text = st.to_json();
    let cases: &[(&str, &str, &str)] = &[
        ("\"tail\":0,", "\"tail\":99,", "out of range"),
        ("\"next\":[", "\"next\":[7", "out of range"),
        ("\"kind\":\"bubble\",\"target\":1.0", "\"kind\":\"bubble\",\"target\":-1.0", "target"),
        ("\"theta_deg\":6.26", "\"theta_deg\":7.0", "physics.gamma"),
        ("\"alpha\":", "\"alpha\":4.0,\"x\":", "malformed"),
        ("\"box\": {\"l1\":[", "\"box\": {\"l1\":[-", "l1 x l2"),
    ];
    for (from, to, expect) in cases {
        assert!(text.contains(from), "{from}");
        let bad = text.replacen(from, to, 1);
        let err = State::from_json("bad.json", &bad).expect_err(to);
        let msg = err.to_string();
        assert!(msg.starts_with("bad.json: "), "{msg}");
        assert!(msg.contains(expect), "{to}: {msg}");
    }
}

proptest! {
    // Seeded (the same cases every run); a failure is recorded for replay in
    // proptest-regressions/interop.txt (commit it).
    #![proptest_config(ProptestConfig {
        cases: 256,
        rng_seed: proptest::test_runner::RngSeed::Fixed(6),
        failure_persistence: Some(Box::new(proptest::test_runner::FileFailurePersistence::Direct(
            "proptest-regressions/interop.txt",
        ))),
        ..ProptestConfig::default()
    })]
    /// Any edit of a number or index in a state file gives a state or an error, never a panic.
    #[test]
    fn state_loading_never_panics(pos in 0.0f64..1.0, repl in prop::sample::select(vec![
        "0", "-1", "7", "1e308", "-0.0", "3.1415926535897931", "4294967295", "99999999999",
        "null", "[]", "\"x\"", "1.5", "{}", "true",
    ])) {
        let st = SOLVED_CELL.with(|s| s.clone());
        let text = st.to_json();
        // The number token nearest to a random position.
        let b = text.as_bytes();
        let mut k = ((pos * b.len() as f64) as usize).min(b.len() - 1);
        while k < b.len() && !(b[k].is_ascii_digit()) { k += 1; }
        prop_assume!(k < b.len());
        let mut start = k;
        while start > 0 && matches!(b[start - 1], b'0'..=b'9' | b'.' | b'-' | b'e' | b'E' | b'+') { start -= 1; }
        let mut end = k;
        while end < b.len() && matches!(b[end], b'0'..=b'9' | b'.' | b'-' | b'e' | b'E' | b'+') { end += 1; }
        let bad = format!("{}{}{}", &text[..start], repl, &text[end..]);
        let result = std::panic::catch_unwind(|| State::from_json("p.json", &bad));
        prop_assert!(result.is_ok(), "panicked on {}", &bad[start.saturating_sub(40)..(start + 40).min(bad.len())]);
        if let Ok(Err(e)) = result {
            prop_assert!(e.to_string().starts_with("p.json: "));
        }
    }
}

thread_local! {
    /// The solved hexagonal cell, once per proptest thread.
    static SOLVED_CELL: State = solved_state("hex-cell.toml", &[]).0;
}

// ---------------------------------------------------------------------------------------
// Surface Evolver

/// The Surface Evolver binary: `$EVOLVER`, or `evolver` on the `PATH`.
fn evolver_binary() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("EVOLVER") {
        return Some(PathBuf::from(p));
    }
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path).map(|d| d.join("evolver")).find(|p| p.is_file())
}

/// The binary, or `None` after a loud warning; under `CI=true` a missing binary fails.
fn evolver_or_warn(test: &str) -> Option<PathBuf> {
    let found = evolver_binary();
    if found.is_none() {
        let bar = "!".repeat(78);
        // Straight to the process's stderr: the test harness captures `eprintln!` of passing
        // tests, and this warning must be seen.
        use std::io::Write;
        let _ = writeln!(
            std::io::stderr(),
            "\n{bar}\n!! {test}: Surface Evolver (`evolver`) NOT FOUND: the cross-check DID NOT RUN.\n\
             !! Install it (`apt-get install -y evolver-nox`) or set EVOLVER=/path/to/evolver.\n{bar}\n"
        );
        assert!(
            std::env::var("CI").map_or(true, |v| v != "true"),
            "{test}: Surface Evolver is required under CI=true (apt-get install -y evolver-nox)"
        );
    }
    found
}

/// What Surface Evolver reported on one datafile, from two batch runs: a probe at our state
/// and the issue's iterations.
#[derive(Debug, Default)]
struct SeRun {
    /// Energy at load (our state, no iteration).
    energy_loaded: Real,
    /// Body areas at load.
    areas_loaded: Vec<Real>,
    /// Body pressures after a zero-length step (`m 0`, `g 1`: only the projection onto the
    /// area constraints, which computes the multipliers), i.e. at our state.
    pressures_probe: Vec<Real>,
    /// Energy after `g SE_GRADIENT_STEPS`.
    energy_gradient: Real,
    /// Energy after `hessian_seek`.
    energy_final: Real,
    /// Body areas and pressures at the end.
    areas_final: Vec<Real>,
    pressures_final: Vec<Real>,
    /// Vertex positions at the end, by 1-based Surface Evolver id.
    vertices_final: Vec<(usize, Vec2)>,
    /// Surface Evolver's own line for `hessian_seek` (its energy and step scale).
    seek_lines: Vec<String>,
    wall_s: Real,
}

/// `printf` of every body's id, area and pressure, tagged.
fn se_print_bodies(tag: &str) -> String {
    format!(
        "foreach body bb do printf \"{tag} %d %.17g %.17g\\n\", bb.id, bb.volume, bb.pressure\n"
    )
}

/// Batch commands of the probe run: energy and areas at load, pressures at our state.
fn se_probe_commands() -> String {
    let mut c = String::from("printf \"WF_E0 %.17g\\n\", total_energy\n");
    c += &se_print_bodies("WF_B0");
    c += "m 0\ng 1\n";
    c += &se_print_bodies("WF_P0");
    // `q` asks for a new datafile name; a second `q` quits.
    c + "q\nq\n"
}

/// Batch commands of the issue's run: `g SE_GRADIENT_STEPS`, then `hessian_seek`.
fn se_iterate_commands() -> String {
    let mut c = format!("g {SE_GRADIENT_STEPS}\n");
    c += "printf \"WF_EG %.17g\\n\", total_energy\n";
    c += "printf \"WF_SEEK\\n\"\nhessian_seek\n";
    c += "printf \"WF_E1 %.17g\\n\", total_energy\n";
    c += &se_print_bodies("WF_B1");
    c += "foreach vertex vv do printf \"WF_V %d %.17g %.17g\\n\", vv.id, vv.x, vv.y\n";
    c + "q\nq\n"
}

/// Run Surface Evolver in batch mode on `fe_path`: `commands` on stdin, `-x` (exit on any
/// error). Returns its standard output; fails the test on a non-zero exit or a timeout.
fn run_evolver(bin: &Path, fe_path: &Path, commands: &str) -> String {
    let mut child = Command::new(bin)
        .arg("-x")
        .arg(fe_path)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("cannot start {}: {e}", bin.display()));
    {
        use std::io::Write;
        let mut stdin = child.stdin.take().expect("piped stdin");
        stdin.write_all(commands.as_bytes()).expect("write commands");
    }
    let out = wait_with_timeout(child, SE_TIMEOUT)
        .unwrap_or_else(|| panic!("evolver on {} took over {SE_TIMEOUT:?}", fe_path.display()));
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "evolver failed on {} ({}):\n{stdout}\n{}",
        fe_path.display(),
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    stdout
}

/// Both batch runs on `fe_path`, parsed.
fn evolver_report(bin: &Path, fe_path: &Path) -> SeRun {
    let t0 = std::time::Instant::now();
    let stdout = run_evolver(bin, fe_path, &se_probe_commands())
        + &run_evolver(bin, fe_path, &se_iterate_commands());
    let mut r = SeRun { wall_s: t0.elapsed().as_secs_f64(), ..Default::default() };
    let num = |s: &str| -> Real {
        s.parse().unwrap_or_else(|_| panic!("evolver printed `{s}`, not a number:\n{stdout}"))
    };
    let (mut e0, mut eg, mut e1) = (None, None, None);
    let mut in_seek = false;
    for line in stdout.lines() {
        let w: Vec<&str> = line.split_whitespace().collect();
        match (w.first().copied(), w.len()) {
            (Some("WF_E0"), 2) => e0 = Some(num(w[1])),
            (Some("WF_EG"), 2) => eg = Some(num(w[1])),
            (Some("WF_SEEK"), _) => in_seek = true,
            (Some("WF_E1"), 2) => {
                e1 = Some(num(w[1]));
                in_seek = false;
            }
            (Some("WF_B0"), 4) => r.areas_loaded.push(num(w[2])),
            (Some("WF_P0"), 4) => r.pressures_probe.push(num(w[3])),
            (Some("WF_B1"), 4) => {
                r.areas_final.push(num(w[2]));
                r.pressures_final.push(num(w[3]));
            }
            (Some("WF_V"), 4) => {
                r.vertices_final.push((num(w[1]) as usize, Vec2::new(num(w[2]), num(w[3]))))
            }
            // Surface Evolver's iteration line: `1. length: ... energy: ... scale: ...`
            // (command echoes, which also mention the energy, start with the prompt).
            _ if in_seek && line.contains("energy:") && !line.contains("printf") => {
                r.seek_lines.push(w.join(" "))
            }
            _ => {}
        }
    }
    match (e0, eg, e1) {
        (Some(a), Some(b), Some(c)) => {
            (r.energy_loaded, r.energy_gradient, r.energy_final) = (a, b, c);
        }
        _ => panic!("could not parse evolver's output on {}:\n{stdout}", fe_path.display()),
    }
    r
}

/// Largest displacement of our vertices by Surface Evolver, modulo the lattice.
fn max_displacement(net: &Network, se: &SeRun) -> Real {
    let mut worst: Real = 0.0;
    for &(id, x) in &se.vertices_final {
        if id == 0 || id > net.n_vertices() {
            continue; // arc midpoints
        }
        let d = x - net.positions[id - 1];
        let (u, v) = net.lattice.to_fractional(&d);
        let d = d - net.lattice.l1 * u.round() - net.lattice.l2 * v.round();
        worst = worst.max(d.norm());
    }
    worst
}

/// Export `st`, run Surface Evolver on it and check the gate; prints and returns a one-line
/// summary.
fn cross_check(bin: &Path, dir: &Path, label: &str, st: &State) -> String {
    let net = &st.network;
    let ours = st.solve.as_ref().expect("a solved state");
    assert!(ours.converged && ours.valid && ours.certified_minimum, "{label}: {ours:?}");
    let e_ours = wetfoam::observe::energy(net, &st.physics.tensions());
    let fe_path = dir.join(format!("{label}.fe"));
    fe::write(&fe_path, st).unwrap_or_else(|e| panic!("{label}: {e}"));
    let se = evolver_report(bin, &fe_path);

    let targets: Vec<Real> = net.faces.iter().filter_map(|f| f.target()).collect();
    assert_eq!(se.areas_loaded.len(), targets.len(), "{label}: one body per bubble");
    for (k, (a, t)) in se.areas_loaded.iter().zip(&targets).enumerate() {
        assert!(
            (a - t).abs() <= SE_AREA_RTOL * t,
            "{label}: body {} area {a} at load, target {t}",
            k + 1
        );
    }
    let rel_loaded = (se.energy_loaded - e_ours) / e_ours;
    let rel_gradient = (se.energy_gradient - e_ours) / e_ours;
    let rel_final = (se.energy_final - e_ours) / e_ours;
    let p_scale = ours.pressures.iter().fold(0.0, |m: Real, p| m.max(p.abs()));
    assert_eq!(se.pressures_probe.len(), ours.pressures.len(), "{label}: one pressure per bubble");
    let dp = se
        .pressures_probe
        .iter()
        .zip(&ours.pressures)
        .fold(0.0, |m: Real, (a, b)| m.max((a - b).abs()))
        / p_scale;
    let scale = (targets.iter().sum::<Real>() / targets.len() as Real).sqrt();
    let moved = max_displacement(net, &se) / scale;
    let dp_final = se
        .pressures_final
        .iter()
        .zip(&ours.pressures)
        .fold(0.0, |m: Real, (a, b)| m.max((a - b).abs()))
        / p_scale;
    let summary = format!(
        "{label}: N = {}, E_ours = {e_ours:.17}, force residual {:.1e}; Surface Evolver: at load {rel_loaded:+.2e}, after g {SE_GRADIENT_STEPS} {rel_gradient:+.2e}, after hessian_seek {rel_final:+.2e} (relative to ours); pressures {dp:.1e} at our state, {dp_final:.1e} after its iterations; max vertex move {moved:.1e}; hessian_seek: `{}`; evolver {:.0} ms",
        targets.len(),
        ours.max_force_residual,
        se.seek_lines.join(" | "),
        1e3 * se.wall_s
    );
    eprintln!("{summary}");
    assert!(
        rel_loaded.abs() <= SE_ENERGY_RTOL,
        "{label}: Surface Evolver's energy of our state {} differs from ours {e_ours} by {rel_loaded:e} relative",
        se.energy_loaded
    );
    assert!(
        rel_final >= -SE_NO_DESCENT_RTOL && rel_gradient >= -SE_NO_DESCENT_RTOL,
        "{label}: Surface Evolver lowered the energy below ours: {rel_gradient:e} after g {SE_GRADIENT_STEPS}, {rel_final:e} after hessian_seek"
    );
    for (k, (a, t)) in se.areas_final.iter().zip(&targets).enumerate() {
        assert!(
            (a - t).abs() <= SE_AREA_RTOL * t,
            "{label}: body {} area {a} at the end, target {t}",
            k + 1
        );
    }
    assert!(
        dp <= SE_PRESSURE_RTOL,
        "{label}: pressures at our state differ by {dp:e} relative: {:?} vs {:?}",
        se.pressures_probe,
        ours.pressures
    );
    assert!(
        moved <= SE_DISPLACEMENT_RTOL,
        "{label}: Surface Evolver moved a vertex by {moved:e} (relative)"
    );
    summary
}

/// The same foam with every vertex translated by `t` and wrapped into the unit cell, so that
/// curved border sides cross the cell boundary (their midpoints then lie outside the cell).
fn translated_and_wrapped(st: &State, t: Vec2) -> State {
    let mut out = st.clone();
    let net = &mut out.network;
    let lattice = net.lattice;
    let ks: Vec<_> = net
        .positions
        .iter_mut()
        .map(|x| {
            let (w, k) = lattice.wrap(&(*x + t));
            *x = w;
            k
        })
        .collect();
    for e in &mut net.edges {
        e.shift = e.shift + ks[e.head.idx()] - ks[e.tail.idx()];
    }
    out
}

#[test]
fn surface_evolver_agrees_on_the_hexagonal_cell() {
    let Some(bin) = evolver_or_warn("surface_evolver_agrees_on_the_hexagonal_cell") else {
        return;
    };
    let dir = scratch("se-hex");
    for theta in [10.0, 25.0] {
        let t = format!("physics.theta_deg={theta}");
        let (st, _) = solved_state("hex-cell.toml", &["foam.cells=[2,2]", &t, "physics.phi=0.05"]);
        cross_check(&bin, &dir, &format!("hex2x2-theta{theta}"), &st);
        if theta == 10.0 {
            let l = st.network.lattice;
            let moved = translated_and_wrapped(&st, l.l1 * 0.3 + l.l2 * 0.45);
            let wrapped_sides = moved
                .network
                .edges
                .iter()
                .filter(|e| e.shift != wetfoam::math::Shift::ZERO && e.alpha.abs() > 1e-3)
                .count();
            assert!(wrapped_sides > 0, "the translation must wrap curved border sides");
            cross_check(&bin, &dir, "hex2x2-theta10-wrapped", &moved);
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// The small disordered foam: 16 hard-core points (exclusion 0.75 of the mean spacing, so
/// no film is short and neither the dry relaxation nor the wet solve needs a T1). Seed 5: of
/// 30 combinations of 8, 12 or 16 points, seeds 1 to 5, relaxed dry or not, the solver as of
/// this gate converged to a certified wet minimum from only two (16 points, seeds 2 and 5,
/// relaxed dry first); the others stop with a failed linear solve or the iteration cap.
const DISORDERED_POINTS: usize = 16;
const DISORDERED_MIN_DIST: Real = 0.75;
const DISORDERED_SEED: u64 = 5;
const DISORDERED_PHI: Real = 0.05;
const DISORDERED_THETA_DEG: Real = 10.0;

/// A small decorated disordered foam, solved: periodic Voronoi of seeded hard-core points,
/// cell areas as targets, relaxed dry, decorated at `phi`, minimised wet. Built here from the
/// core because no disordered wet scene exists yet (`validation/scenes/voronoi-wet.toml`).
fn disordered_state() -> Result<State, String> {
    faer::set_global_parallelism(faer::Par::Seq);
    let n = DISORDERED_POINTS as Real;
    let lattice = wetfoam::math::Lattice::new(Vec2::new(n.sqrt(), 0.0), Vec2::new(0.0, n.sqrt()));
    let pts = voronoi::hard_core_points(
        &lattice,
        DISORDERED_POINTS,
        DISORDERED_MIN_DIST,
        DISORDERED_SEED,
    )
    .map_err(|e| e.to_string())?;
    let vd = voronoi::periodic_voronoi(&lattice, &pts).map_err(|e| e.to_string())?;
    let mut dry = Network::dry_from_graph(&vd.graph);
    let report = solver::minimise(&mut dry, &Tensions::from_theta(0.0), &SolverParams::default());
    if !report.converged() {
        return Err(format!("dry relaxation: {:?}", report.termination));
    }
    let theta = DISORDERED_THETA_DEG.to_radians();
    let mut net = decorate::wet_from_dry(&dry, DISORDERED_PHI, decoration_alpha(theta))
        .ok_or("decoration failed")?;
    let tensions = Tensions::from_theta(theta);
    let report = solver::minimise(&mut net, &tensions, &SolverParams::default());
    let valid = validity::check(&net);
    if !report.converged() || !valid.is_valid() || !report.certified() {
        return Err(format!(
            "wet solve: {:?} after {} iterations, certified {}, defects {:?}",
            report.termination,
            report.iterations,
            report.certified(),
            valid.defects
        ));
    }
    Ok(State {
        solve: Some(SolveRecord::from_report(&net, &report, true)),
        network: net,
        physics: Physics::from_theta_deg(DISORDERED_THETA_DEG),
        provenance: Provenance {
            scene: "disordered-test".into(),
            seed: DISORDERED_SEED,
            wetfoam_version: env!("CARGO_PKG_VERSION").into(),
            ..Provenance::default()
        },
    })
}

#[test]
fn surface_evolver_agrees_on_a_disordered_wet_foam() {
    let st = disordered_state().unwrap_or_else(|e| panic!("disordered wet foam: {e}"));
    let Some(bin) = evolver_or_warn("surface_evolver_agrees_on_a_disordered_wet_foam") else {
        return;
    };
    let dir = scratch("se-disordered");
    cross_check(&bin, &dir, "voronoi16-theta10", &st);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn fe_datafile_structure() {
    let (st, _) = solved_state("hex-cell.toml", &["foam.cells=[2,2]", "physics.theta_deg=10"]);
    let text = fe::to_fe(&st).unwrap();
    let net = &st.network;
    let section = |name: &str| -> Vec<&str> {
        let mut lines = text.lines().skip_while(|l| *l != name).skip(1);
        let mut out = Vec::new();
        for l in lines.by_ref() {
            if l.trim().is_empty() {
                break;
            }
            out.push(l);
        }
        out
    };
    for key in ["STRING", "SPACE_DIMENSION 2", "QUADRATIC", "TORUS", "PERIODS"] {
        assert!(text.lines().any(|l| l == key), "missing {key}");
    }
    assert!(text.contains("length_method_name \"circular_arc_length\""));
    assert!(text.contains("area_method_name \"circular_arc_area\""));
    assert_eq!(section("VERTICES").len(), net.n_vertices() + net.n_edges());
    let edges = section("EDGES");
    assert_eq!(edges.len(), net.n_edges());
    let films = edges.iter().filter(|l| l.ends_with("TENSION 1")).count();
    let sides = edges.iter().filter(|l| l.contains("TENSION pb_tension")).count();
    assert_eq!((films, sides), (12, 24));
    assert_eq!(section("FACES").len(), 4);
    assert_eq!(
        section("BODIES"),
        ["1 1 VOLUME 1.0", "2 2 VOLUME 1.0", "3 3 VOLUME 1.0", "4 4 VOLUME 1.0"]
    );
    // The midpoint of every arc is on its circle: distance to the centre equals the radius.
    for e in 0..net.n_edges() {
        let id = wetfoam::network::EdgeId(e as u32);
        let ed = &net.edges[e];
        let c = net.edge_chord(id);
        let a = net.positions[ed.tail.idx()];
        let m = fe::arc_midpoint(net, id);
        let (l, s) = (c.norm(), ed.alpha.sin());
        if s.abs() < 1e-12 {
            continue;
        }
        // Centre: chord midpoint plus (l / 2) cot(alpha) along the left normal... toward the
        // arc's concave side: the arc bulges left for alpha > 0, so the centre is to the right.
        let left = Vec2::new(-c.y, c.x) / l;
        let centre = a + c * 0.5 - left * (0.5 * l * ed.alpha.cos() / s);
        let r = l / (2.0 * s.abs());
        assert!(((m - centre).norm() - r).abs() <= 1e-12 * r, "edge {e}");
        assert!(((a - centre).norm() - r).abs() <= 1e-12 * r, "edge {e}");
    }
}
