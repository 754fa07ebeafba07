//! The command-line contract (issue 6): `wetfoam run` prints the JSON summary with stable
//! fields and exits 0 on a converged valid state; bad input exits 2 with a message naming
//! the file, the key, the value and what was expected; a failed solve exits 3 with its
//! residuals and the saved state's path; the same scene and seed give the same output bit for
//! bit, with 1 or 2 worker threads; no scene file, however mangled, makes it panic.

use proptest::prelude::*;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};
use wetfoam::harness::theory;
use wetfoam::io::state;

/// The binary under test.
const BIN: &str = env!("CARGO_BIN_EXE_wetfoam");
/// Exit statuses of the contract.
const EXIT_OK: i32 = 0;
const EXIT_BAD_INPUT: i32 = 2;
const EXIT_FAILED: i32 = 3;
/// Rust's exit status after a panic.
const EXIT_PANIC: i32 = 101;
/// Wall-clock limit of one small run (they take milliseconds; this only stops a hang).
const RUN_TIMEOUT: Duration = Duration::from_secs(60);
/// Fields of `wetfoam run --json` that scripts rely on.
const JSON_FIELDS: &[&str] = &[
    "n_bubbles",
    "theta_deg",
    "gamma",
    "phi",
    "bubble_area_mean",
    "energy_per_bubble",
    "osmotic_pressure",
    "min_film_length",
    "converged",
    "valid",
    "certified_minimum",
    "iterations",
    "max_force_residual",
    "max_area_error",
    "wall_time_s",
];
const BOOL_FIELDS: &[&str] = &["converged", "valid", "certified_minimum"];

/// Wait for `child` at most `timeout`, collecting its output (read on threads, so a full pipe
/// cannot block it). `None` if it had to be killed.
pub fn wait_with_timeout(mut child: Child, timeout: Duration) -> Option<Output> {
    fn drain<R: Read + Send + 'static>(r: Option<R>) -> std::thread::JoinHandle<Vec<u8>> {
        std::thread::spawn(move || {
            let mut buf = Vec::new();
            if let Some(mut r) = r {
                let _ = r.read_to_end(&mut buf);
            }
            buf
        })
    }
    let out = drain(child.stdout.take());
    let err = drain(child.stderr.take());
    let start = Instant::now();
    let status = loop {
        match child.try_wait() {
            Ok(Some(status)) => break status,
            Ok(None) if start.elapsed() < timeout => std::thread::sleep(Duration::from_millis(2)),
            _ => {
                let _ = child.kill();
                let _ = child.wait();
                return None;
            }
        }
    };
    Some(Output {
        status,
        stdout: out.join().unwrap_or_default(),
        stderr: err.join().unwrap_or_default(),
    })
}

/// Run the binary with `args` (and extra environment), within [`RUN_TIMEOUT`].
fn wetfoam_env(args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut cmd = Command::new(BIN);
    cmd.args(args).stdin(Stdio::null()).stdout(Stdio::piped()).stderr(Stdio::piped());
    for (k, v) in env {
        cmd.env(k, v);
    }
    let child = cmd.spawn().expect("start wetfoam");
    wait_with_timeout(child, RUN_TIMEOUT)
        .unwrap_or_else(|| panic!("wetfoam {args:?} ran longer than {RUN_TIMEOUT:?}"))
}

fn wetfoam(args: &[&str]) -> Output {
    wetfoam_env(args, &[])
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn scene(name: &str) -> String {
    super::common::scene_path(name).display().to_string()
}

/// A fresh scratch directory for one test.
fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("wetfoam-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("scratch directory");
    d
}

/// No panic, whatever happened.
fn assert_no_panic(o: &Output, what: &str) {
    assert_ne!(o.status.code(), Some(EXIT_PANIC), "{what}: panicked:\n{}", stderr(o));
    assert!(o.status.code().is_some(), "{what}: killed by a signal ({})", o.status);
    assert!(!stderr(o).contains("panicked"), "{what}: panicked:\n{}", stderr(o));
}

/// Exit 2 with every one of `needles` in the message.
fn assert_bad_input(o: &Output, what: &str, needles: &[&str]) {
    assert_no_panic(o, what);
    let msg = stderr(o);
    assert_eq!(o.status.code(), Some(EXIT_BAD_INPUT), "{what}: expected exit 2, stderr:\n{msg}");
    assert!(o.stdout.is_empty(), "{what}: bad input printed a result");
    for n in needles {
        assert!(msg.contains(n), "{what}: message does not name `{n}`:\n{msg}");
    }
}

#[test]
fn json_summary_has_the_contract_fields() {
    let o = wetfoam(&["run", &scene("hex-cell.toml"), "--json"]);
    assert_eq!(o.status.code(), Some(EXIT_OK), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("one JSON object");
    for f in JSON_FIELDS {
        let x = v.get(f).unwrap_or_else(|| panic!("field {f} missing"));
        if BOOL_FIELDS.contains(f) {
            assert_eq!(x.as_bool(), Some(true), "{f}");
        } else {
            assert!(x.as_f64().is_some_and(f64::is_finite), "{f} = {x} is not a finite number");
        }
    }
    assert_eq!(v["n_bubbles"], 1);
    assert_eq!(v["theta_deg"].as_f64(), Some(6.26));
    assert!((v["phi"].as_f64().unwrap() - 0.05).abs() < 1e-12);
    // Without --json: a human summary, exit 0, nothing on stderr.
    let o = wetfoam(&["run", &scene("hex-cell.toml")]);
    assert_eq!(o.status.code(), Some(EXIT_OK));
    assert!(String::from_utf8_lossy(&o.stdout).contains("energy per bubble"));
    assert!(o.stderr.is_empty(), "{}", stderr(&o));
}

#[test]
fn each_scene_error_kind_exits_2_naming_file_key_and_value() {
    let hex = scene("hex-cell.toml");
    let run = |sets: &[&str]| {
        let mut args = vec!["run", hex.as_str(), "--json"];
        for s in sets {
            args.extend(["--set", s]);
        }
        wetfoam(&args)
    };
    // Invalid values: the contact angle range, the liquid fraction, its upper bound phim.
    for t in ["30", "30.0", "45.5", "-1"] {
        let o = run(&[&format!("physics.theta_deg={t}")]);
        assert_bad_input(&o, "theta", &[&hex, "physics.theta_deg", t, "0 <= theta < 30"]);
    }
    for p in ["0", "0.0", "-0.1"] {
        let o = run(&[&format!("physics.phi={p}")]);
        assert_bad_input(&o, "phi", &[&hex, "physics.phi", p, "0 < phi < 1"]);
    }
    let phim = format!("{:.12}", theory::phim(10f64.to_radians()));
    let o = run(&["physics.theta_deg=10", "physics.phi=0.2"]);
    assert_bad_input(&o, "phi > phim", &[&hex, "physics.phi", "0.2", "phim(theta)", &phim]);
    // Wrong type.
    let o = run(&["physics.phi=\"much\""]);
    assert_bad_input(&o, "type", &[&hex, "physics.phi", "much"]);
    let o = run(&["foam.cells=[2]"]);
    assert_bad_input(&o, "cells", &[&hex, "foam.cells", "[2]", "two integers"]);
    // Unknown keys, from --set and from the file.
    let o = run(&["physics.colour=1"]);
    assert_bad_input(&o, "unknown --set key", &[&hex, "unknown key", "physics.colour"]);
    let dir = scratch("errors");
    let unknown = dir.join("unknown.toml");
    std::fs::write(
        &unknown,
        "[foam]\nbuilder = \"hexagonal\"\n[physics]\nphi = 0.05\nthetadeg = 5\n",
    )
    .unwrap();
    let f = unknown.display().to_string();
    assert_bad_input(
        &wetfoam(&["run", &f]),
        "unknown key",
        &[&f, "unknown key", "physics.thetadeg"],
    );
    // Malformed TOML, a missing file.
    let bad = dir.join("malformed.toml");
    std::fs::write(&bad, "name = \"x\"\n[physics\nphi = 0.05\n").unwrap();
    let f = bad.display().to_string();
    assert_bad_input(&wetfoam(&["run", &f]), "malformed", &[&f, "malformed TOML", "line 2"]);
    let missing = dir.join("missing.toml").display().to_string();
    assert_bad_input(&wetfoam(&["run", &missing]), "missing", &[&missing, "cannot read"]);
    // Bad --set arguments.
    for arg in ["physics.phi", "=0.1", "physics..phi=0.1", "physics.phi.x=1"] {
        let o = run(&[arg]);
        assert_bad_input(&o, "bad --set", &[&hex, "bad --set", arg]);
    }
    // --save-state where no file can be written: refused before the run.
    let nowhere = dir.join("no/such/dir/state.json").display().to_string();
    let o = wetfoam(&["run", &hex, "--save-state", &nowhere]);
    assert_bad_input(&o, "save-state", &["--save-state", &nowhere, "does not exist"]);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn export_errors_exit_2_naming_the_file() {
    let dir = scratch("export-errors");
    let missing = dir.join("missing.json").display().to_string();
    let out = dir.join("x.fe").display().to_string();
    let o = wetfoam(&["export", &missing, "--format", "fe", "--out", &out]);
    assert_bad_input(&o, "missing state", &[&missing, "cannot read"]);
    // A state file of a newer format version.
    let good = dir.join("good.json").display().to_string();
    let o = wetfoam(&["run", &scene("hex-cell.toml"), "--save-state", &good]);
    assert_eq!(o.status.code(), Some(EXIT_OK), "{}", stderr(&o));
    let text = std::fs::read_to_string(&good).unwrap();
    let newer = dir.join("newer.json");
    std::fs::write(&newer, text.replacen("\"version\": 1,", "\"version\": 2,", 1)).unwrap();
    let f = newer.display().to_string();
    let o = wetfoam(&["export", &f, "--format", "fe", "--out", &out]);
    assert_bad_input(&o, "newer state", &[&f, "version 2", "expected version 1", "newer"]);
    // A state that reads as a network but breaks an invariant (its bubble made a border, so
    // that every film lies between borders), as a sweep stopped by a topological change gone
    // wrong can save: refused, naming the invariant and --unchecked; exported with it.
    let bubble = r#"{"kind":"bubble","target":1.0,"loops":[1]}"#;
    assert!(text.contains(bubble), "the hexagonal cell's bubble: {text}");
    let broken = dir.join("broken.json");
    std::fs::write(&broken, text.replacen(bubble, r#"{"kind":"border","loops":[1]}"#, 1)).unwrap();
    let b = broken.display().to_string();
    let o = wetfoam(&["export", &b, "--format", "fe", "--out", &out]);
    assert_bad_input(&o, "broken state", &[&b, "invalid state", "edge 0", "--unchecked"]);
    assert!(!Path::new(&out).exists());
    let o = wetfoam(&["export", &b, "--format", "fe", "--out", &out, "--unchecked"]);
    assert_eq!(o.status.code(), Some(EXIT_OK), "{}", stderr(&o));
    assert!(stderr(&o).contains("breaks an invariant"), "{}", stderr(&o));
    let fe = std::fs::read_to_string(&out).unwrap();
    assert!(fe.contains("\nEDGES\n"), "{fe}");
    let second = fe.lines().nth(1).unwrap_or("");
    assert!(second.starts_with("// ") && second.contains("edge 0 separates two borders"), "{fe}");
    std::fs::remove_file(&out).unwrap();
    // An unknown format is a usage error (clap: exit 2).
    let o = wetfoam(&["export", &good, "--format", "obj", "--out", &out]);
    assert_bad_input(&o, "format", &["obj"]);
    assert!(!Path::new(&out).exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn failed_solve_exits_3_with_residuals_and_the_saved_state() {
    let dir = scratch("failed");
    let path = dir.join("failed.json");
    let p = path.display().to_string();
    let hex = scene("hex-cell.toml");
    let o = wetfoam(&["run", &hex, "--set", "solver.max_iterations=1", "--save-state", &p]);
    assert_no_panic(&o, "failed solve");
    let msg = stderr(&o);
    assert_eq!(o.status.code(), Some(EXIT_FAILED), "{msg}");
    for n in [hex.as_str(), "did not converge", "force residual", "area error", &p] {
        assert!(msg.contains(n), "message does not name `{n}`:\n{msg}");
    }
    let st = state::load(&path).expect("the failed state was saved");
    let rec = st.solve.expect("with its solve record");
    assert!(!rec.converged);
    assert_eq!(rec.iterations, 1);
    assert_eq!(st.provenance.overrides, ["solver.max_iterations=1"]);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn save_state_then_export_writes_a_datafile() {
    let dir = scratch("export");
    let json = dir.join("cell.json").display().to_string();
    let fe = dir.join("cell.fe").display().to_string();
    let o = wetfoam(&["run", &scene("hex-cell.toml"), "--json", "--save-state", &json]);
    assert_eq!(o.status.code(), Some(EXIT_OK), "{}", stderr(&o));
    assert!(o.stderr.is_empty(), "a successful run is quiet on stderr: {}", stderr(&o));
    let o = wetfoam(&["export", &json, "--format", "fe", "--out", &fe]);
    assert_eq!(o.status.code(), Some(EXIT_OK), "{}", stderr(&o));
    let text = std::fs::read_to_string(&fe).unwrap();
    assert!(text.contains("\nBODIES\n1 1 VOLUME 1.0\n"), "{text}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A state names the seeds that made it: a disordered foam's own (`foam.seed`) beside the
/// perturbation's, in the state file and in the exported datafile's header (the state
/// recorded only `perturb.seed`, so a Voronoi foam of seed 7 said "seed 0").
#[test]
fn a_state_records_the_seeds_that_made_it() {
    let dir = scratch("seeds");
    let json = dir.join("v.json");
    let fe = dir.join("v.fe");
    let (json_s, fe_s) = (json.display().to_string(), fe.display().to_string());
    let sets = ["--set", "foam.n_bubbles=16", "--set", "foam.seed=7"];
    let voronoi = scene("voronoi-dry.toml");
    let mut args = vec!["run", voronoi.as_str()];
    args.extend(sets);
    args.extend(["--save-state", &json_s]);
    let o = wetfoam(&args);
    assert_eq!(o.status.code(), Some(EXIT_OK), "{}", stderr(&o));
    let st = wetfoam::io::state::load(&json).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!((st.provenance.foam_seed, st.provenance.seed), (Some(7), 0));
    let o = wetfoam(&["export", &json_s, "--format", "fe", "--out", &fe_s]);
    assert_eq!(o.status.code(), Some(EXIT_OK), "{}", stderr(&o));
    let text = std::fs::read_to_string(&fe).unwrap();
    assert!(text.contains("foam seed 7, perturbation seed 0"), "{}", &text[..300.min(text.len())]);
    let _ = std::fs::remove_dir_all(&dir);
}

/// The arguments of a sweep of the 4 x 4 hexagonal foam from 0.03 to 0.05 in five steps
/// into `out`, with `extra` before `--out`.
fn small_hex_sweep(hex: &str, out: &str, extra: &[&str]) -> Vec<String> {
    let mut args = ["sweep", hex, "--set", "foam.cells=[4,4]"].map(String::from).to_vec();
    args.extend(["--from", "0.03", "--to", "0.05", "--step", "0.005"].map(String::from));
    args.extend(extra.iter().map(|a| a.to_string()));
    args.extend(["--out".to_string(), out.to_string()]);
    args
}

/// A sweep whose stderr is not a terminal (a log file) says how far it is in plain lines, at
/// most one every `PROGRESS_LINE_EVERY_S` seconds: none in a run of a second, one per step with
/// `WETFOAM_PROGRESS_EVERY_S=0`.
#[test]
fn a_sweep_logs_its_progress_where_stderr_is_not_a_terminal() {
    let dir = scratch("progress");
    let args = small_hex_sweep(&scene("hex-lattice.toml"), &dir.display().to_string(), &[]);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let o = wetfoam_env(&args, &[("WETFOAM_PROGRESS_EVERY_S", "0")]);
    assert_eq!(o.status.code(), Some(EXIT_OK), "{}", stderr(&o));
    let lines: Vec<String> =
        stderr(&o).lines().filter(|l| l.starts_with("step ")).map(String::from).collect();
    assert_eq!(lines.len(), 5, "one line per step (0.03 to 0.05 by 0.005): {lines:?}");
    assert!(lines[0].starts_with("step 1/5: phi 0.0300 E/N "), "{lines:?}");
    assert!(lines[4].starts_with("step 5/5: phi 0.0500 E/N ") && lines[4].contains(" s left"));
    let _ = std::fs::remove_dir_all(&dir);
    let o = wetfoam(&args);
    assert_eq!(o.status.code(), Some(EXIT_OK), "{}", stderr(&o));
    assert!(!stderr(&o).lines().any(|l| l.starts_with("step ")), "{}", stderr(&o));
    let _ = std::fs::remove_dir_all(&dir);
}

/// A sweep draws its curves next to its CSV (`DIR/sweep.svg`: six panels, titled with the
/// scene, its rows and range), and `wetfoam plot` draws sweeps over each other, one legend
/// entry per sweep; bad input exits 2 naming the file, the row or the option.
#[test]
fn a_sweep_draws_its_curves_and_plot_overlays_sweeps() {
    let dir = scratch("plot");
    let d = dir.display().to_string();
    let args = small_hex_sweep(&scene("hex-lattice.toml"), &d, &[]);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let o = wetfoam(&args);
    assert_eq!(o.status.code(), Some(EXIT_OK), "{}", stderr(&o));
    let svg = std::fs::read_to_string(dir.join("sweep.svg")).expect("the sweep's picture");
    assert!(svg.contains("hex-lattice, theta = 6.26 deg: 5 rows, phi 0.0300 to 0.0500"), "{svg}");
    let named = format!("its curves in {}", dir.join("sweep.svg").display());
    assert!(stderr(&o).contains(&named), "the end of the run names the picture: {}", stderr(&o));
    for k in 0..6 {
        assert!(svg.contains(&format!("id=\"p{k}\"")), "panel {k}");
    }
    // Two sweeps (the same one twice, named apart) over each other.
    let two = dir.join("two.svg");
    let t = two.display().to_string();
    let o = wetfoam(&[
        "plot",
        &d,
        &format!("{d}/sweep.csv"),
        "--label",
        "first",
        "--label",
        "second",
        "--out",
        &t,
    ]);
    assert_eq!(o.status.code(), Some(EXIT_OK), "{}", stderr(&o));
    let svg = std::fs::read_to_string(&two).expect("the plot");
    assert!(
        svg.contains("2 sweeps") && svg.contains(">first<") && svg.contains(">second<"),
        "{svg}"
    );
    // Bad input, each named.
    let missing = format!("{d}/none/sweep.csv");
    let o = wetfoam(&["plot", &missing, "--out", &t]);
    assert_eq!(o.status.code(), Some(EXIT_BAD_INPUT));
    assert!(stderr(&o).contains(&format!("{missing}: no such file")), "{}", stderr(&o));
    let o = wetfoam(&["plot", &d, "--label", "a", "--label", "b", "--out", &t]);
    assert_eq!(o.status.code(), Some(EXIT_BAD_INPUT));
    assert!(stderr(&o).contains("--label given 2 times for 1 sweeps"), "{}", stderr(&o));
    let broken = dir.join("broken.csv");
    let text = std::fs::read_to_string(dir.join("sweep.csv")).expect("the CSV");
    let header = text.lines().next().expect("a header");
    std::fs::write(&broken, format!("{header}\n0,not-a-number\n")).expect("write");
    let b = broken.display().to_string();
    let o = wetfoam(&["plot", &b, "--out", &t]);
    assert_eq!(o.status.code(), Some(EXIT_BAD_INPUT));
    assert!(stderr(&o).contains(&format!("{b}: row 1:")), "{}", stderr(&o));
    let o = wetfoam(&["plot", &d, "--out", &format!("{d}/no/such/dir/x.svg")]);
    assert_eq!(o.status.code(), Some(EXIT_BAD_INPUT));
    assert!(stderr(&o).contains("--out ") && stderr(&o).contains("cannot write"), "{}", stderr(&o));
    let _ = std::fs::remove_dir_all(&dir);
}

/// `sweep --save-at`: a state file and a picture at each asked liquid fraction; the state
/// loads back (`export` reads it) and is the row's foam.
#[test]
fn sweep_saves_states_and_pictures_at_chosen_phi() {
    let dir = scratch("save-at");
    let out = dir.display().to_string();
    let args = small_hex_sweep(&scene("hex-lattice.toml"), &out, &["--save-at", "0.04,0.05"]);
    let o = wetfoam(&args.iter().map(String::as_str).collect::<Vec<_>>());
    assert_eq!(o.status.code(), Some(EXIT_OK), "{}", stderr(&o));
    for phi in ["0.0400", "0.0500"] {
        let json = dir.join(format!("state-phi{phi}.json"));
        let svg = std::fs::read_to_string(dir.join(format!("foam-phi{phi}.svg"))).expect("svg");
        assert!(svg.starts_with("<svg") && svg.contains("<path"), "foam picture at {phi}");
        let st = wetfoam::io::state::load(&json).unwrap_or_else(|e| panic!("{e}"));
        let got = wetfoam::sweep::liquid_fraction(&st.network);
        assert!((got - phi.parse::<f64>().unwrap()).abs() < 1e-12, "state at {phi}: phi {got}");
    }
    assert!(!dir.join("state-phi0.0300.json").exists(), "only the asked fractions");
    // A fraction the sweep never reaches would save nothing: refused, before anything runs.
    let refused = dir.join("refused");
    let refused_s = refused.display().to_string();
    for bad in ["0.9", "NaN"] {
        let o = wetfoam(&[
            "sweep",
            &scene("hex-lattice.toml"),
            "--set",
            "foam.cells=[4,4]",
            "--to",
            "0.05",
            "--save-at",
            &format!("0.04,{bad}"),
            "--out",
            &refused_s,
        ]);
        assert_bad_input(
            &o,
            "--save-at outside the sweep",
            &[&format!("--save-at {bad}"), "outside"],
        );
    }
    assert!(!refused.exists(), "a refused sweep wrote {}", refused.display());
    let _ = std::fs::remove_dir_all(&dir);
}

/// A sweep of more steps than `MAX_SWEEP_STEPS`, ramp included, is bad input, refused before
/// any foam is built or any file written (it would run for years: `--step 1e-300` once ran
/// on without a word); the message names `--step`, its value and the count.
#[test]
fn a_sweep_of_too_many_steps_is_refused_before_it_starts() {
    let dir = scratch("too-many-steps");
    let out = dir.join("out");
    let out_s = out.display().to_string();
    let lattice = scene("hex-lattice.toml");
    let run = |extra: &[&str]| {
        let mut args = vec!["sweep", lattice.as_str(), "--set", "foam.cells=[4,4]"];
        args.extend(extra);
        args.extend(["--out", &out_s]);
        wetfoam(&args)
    };
    let o = run(&["--step", "1e-300"]);
    assert_bad_input(&o, "--step 1e-300", &["--step 1e-300", "2.200e299 steps"]);
    // 0.1 -> 0.1 is one row, but the ramp from the scene's phi = 0.001 takes 1.98e6 steps.
    let o = run(&["--set", "physics.phi=0.001", "--from", "0.1", "--to", "0.1", "--step", "5e-8"]);
    assert_bad_input(&o, "the ramp's steps", &["--step 5e-8", "1.980e6 steps", "ramp"]);
    assert!(!out.exists(), "a refused sweep wrote {}", out.display());
    let _ = std::fs::remove_dir_all(&dir);
}

/// Liquid fractions and energies per bubble of a sweep CSV, by row.
fn sweep_energies(csv: &Path) -> Vec<(f64, f64)> {
    let rows = wetfoam::harness::sweeps_1500::read_rows(csv).unwrap_or_else(|e| panic!("{e}"));
    rows.iter().map(|r| (r.phi, r.energy_per_bubble)).collect()
}

/// How far the rows of a sweep that ramped to its start may be from the same rows of a sweep
/// from the ramp's start: the steps are the same solves up to round-off in the box's size,
/// each converged to a force residual of 1e-10 of E/N, so E/N, stationary, differs at
/// second order (measured: not at all on this 8 x 8 lattice, where no event happens).
const RAMP_ENERGY_TOLERANCE: f64 = 1e-12;

/// A scene that builds its foam below `--from` (its `physics.phi`) sweeps from there to
/// `--from` first, writing no rows: the rows are those of the sweep from the scene's phi from
/// `--from` on. A ramp that stops exits 3 naming the ramp, with no row, the state saved, and
/// nothing to resume.
#[test]
fn a_sweep_above_its_scenes_phi_ramps_there_first() {
    let dir = scratch("ramp");
    let hex = scene("hex-cell.toml");
    let sweep = |extra: &[&str], from: &str, out: &Path| {
        let out = out.display().to_string();
        let mut args =
            vec!["sweep", &hex, "--set", "foam.cells=[8,8]", "--set", "physics.phi=0.02"];
        args.extend(["--from", from, "--to", "0.03", "--step", "0.001", "--out", &out]);
        args.extend(extra);
        wetfoam(&args)
    };
    let (ramped, whole) = (dir.join("ramped"), dir.join("whole"));
    let o = sweep(&[], "0.025", &ramped);
    assert_eq!(o.status.code(), Some(EXIT_OK), "{}", stderr(&o));
    let o = sweep(&[], "0.02", &whole);
    assert_eq!(o.status.code(), Some(EXIT_OK), "{}", stderr(&o));
    let (r, w) =
        (sweep_energies(&ramped.join("sweep.csv")), sweep_energies(&whole.join("sweep.csv")));
    assert_eq!((r.len(), w.len()), (6, 11), "rows from 0.025 and from 0.02 to 0.03");
    assert!((r[0].0 - 0.025).abs() < 1e-12, "the first row at --from: {}", r[0].0);
    for ((pr, er), (pw, ew)) in r.iter().zip(&w[5..]) {
        assert!((pr - pw).abs() < 1e-12, "phi {pr} against {pw}");
        assert!((er - ew).abs() <= RAMP_ENERGY_TOLERANCE * ew, "E/N at {pr}: {er} against {ew}");
    }
    // One Newton step cannot solve the foam built at 0.02: the ramp stops in its first solve.
    let stopped = dir.join("stopped");
    let one_step = ["--set", "sweep.max_iterations=1"];
    let o = sweep(&one_step, "0.025", &stopped);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(EXIT_FAILED), "{err}");
    assert!(err.contains("in the ramp from phi = 0.02") && err.contains("no row"), "{err}");
    assert!(stopped.join("stopped-state.json").exists(), "the state it stopped in");
    let csv = std::fs::read_to_string(stopped.join("sweep.csv")).unwrap_or_default();
    assert_eq!(csv.lines().count(), 0, "no row: {csv}");
    let o = sweep(&[&one_step[..], &["--resume"]].concat(), "0.025", &stopped);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(EXIT_FAILED), "{err}");
    assert!(err.contains("nothing to resume") && err.contains("in the ramp"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// `sweep --to` below `--from` sweeps down from a saved state: refused without `--start`
/// (exit 2, naming it); with the state a sweep up saved at its last row, the rows fall by the
/// step and, on the 4 x 4 lattice below phim (no event either way: one equilibrium per phi),
/// retrace the sweep up's energies ([`RAMP_ENERGY_TOLERANCE`]'s argument: the same converged
/// states, E/N stationary).
#[test]
fn a_sweep_down_retraces_the_homogeneous_branch() {
    let dir = scratch("down");
    let hex = scene("hex-lattice.toml");
    let (up, down) = (dir.join("up"), dir.join("down"));
    let sweep = |extra: &[&str], from: &str, to: &str, out: &Path| {
        let out = out.display().to_string();
        let mut args =
            vec!["sweep", &hex, "--set", "foam.cells=[4,4]", "--set", "physics.phi=0.03"];
        args.extend(["--from", from, "--to", to, "--step", "0.005", "--out", &out]);
        args.extend(extra);
        wetfoam(&args)
    };
    let o = sweep(&["--save-at", "0.05"], "0.03", "0.05", &up);
    assert_eq!(o.status.code(), Some(EXIT_OK), "{}", stderr(&o));
    let o = sweep(&[], "0.05", "0.03", &down);
    assert_bad_input(&o, "a sweep down without --start", &["--start", "sweep down"]);
    let start = up.join("state-phi0.0500.json").display().to_string();
    let o = sweep(&["--start", &start], "0.05", "0.03", &down);
    assert_eq!(o.status.code(), Some(EXIT_OK), "{}", stderr(&o));
    assert!(!stderr(&o).contains("note: --start"), "a start where it is: {}", stderr(&o));
    // A start far from --from is taken there in one step, and the sweep says so.
    let jump = dir.join("jump");
    let o = sweep(&["--start", &start], "0.03", "0.035", &jump);
    assert_eq!(o.status.code(), Some(EXIT_OK), "{}", stderr(&o));
    assert!(stderr(&o).contains("its foam is at phi = 0.0500"), "{}", stderr(&o));
    let (u, d) = (sweep_energies(&up.join("sweep.csv")), sweep_energies(&down.join("sweep.csv")));
    assert_eq!((u.len(), d.len()), (5, 5), "0.03 -> 0.05 and back");
    for ((pu, eu), (pd, ed)) in u.iter().rev().zip(&d) {
        assert!((pu - pd).abs() < 1e-12, "phi {pd} against {pu}");
        assert!((eu - ed).abs() <= RAMP_ENERGY_TOLERANCE * eu, "E/N at {pd}: {ed} against {eu}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// The JSON summary without its wall time.
fn without_wall_time(stdout: &[u8]) -> serde_json::Value {
    let mut v: serde_json::Value = serde_json::from_slice(stdout).expect("JSON");
    v.as_object_mut().expect("an object").remove("wall_time_s").expect("wall_time_s");
    v
}

#[test]
fn same_scene_and_seed_give_identical_output_with_1_or_2_threads() {
    let dir = scratch("determinism");
    // Perturbed starts (seeded), two sizes. Nothing in a run is multi-threaded today (faer is
    // sequential in the binary); RAYON_NUM_THREADS guards the day something is.
    let cases: &[(&str, &[&str])] = &[
        ("hex-cell.toml", &["foam.cells=[2,2]", "perturb.seed=5", "physics.theta_deg=3"]),
        ("hex-lattice.toml", &["foam.cells=[6,6]"]),
    ];
    for (k, (name, sets)) in cases.iter().enumerate() {
        let mut outputs = Vec::new();
        for threads in ["1", "2", "2"] {
            let st = dir.join(format!("{k}-{threads}-{}.json", outputs.len()));
            let st = st.display().to_string();
            let sc = scene(name);
            let mut args = vec!["run", sc.as_str(), "--json", "--save-state", st.as_str()];
            for s in *sets {
                args.extend(["--set", s]);
            }
            let o = wetfoam_env(&args, &[("RAYON_NUM_THREADS", threads)]);
            assert_eq!(o.status.code(), Some(EXIT_OK), "{name}: {}", stderr(&o));
            let fe = format!("{st}.fe");
            let e = wetfoam(&["export", &st, "--format", "fe", "--out", &fe]);
            assert_eq!(e.status.code(), Some(EXIT_OK), "{}", stderr(&e));
            outputs.push((
                without_wall_time(&o.stdout),
                std::fs::read(&st).unwrap(),
                std::fs::read(&fe).unwrap(),
            ));
        }
        for o in &outputs[1..] {
            assert_eq!(o.0, outputs[0].0, "{name}: JSON summaries differ");
            assert!(o.1 == outputs[0].1, "{name}: state files differ");
            assert!(o.2 == outputs[0].2, "{name}: datafiles differ");
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

// ---------------------------------------------------------------------------------------
// Mangled scene files

/// The scene keys (`harness::scene`'s schema) and a few that are not.
const KEYS: &[&str] = &[
    "name",
    "foam.builder",
    "foam.cells",
    "foam.bubble_area",
    "physics.theta_deg",
    "physics.gamma",
    "physics.phi",
    "physics.dry",
    "perturb.amplitude",
    "perturb.alpha_amplitude",
    "perturb.seed",
    "solver.tolerance",
    "solver.area_tolerance",
    "solver.max_iterations",
    "solver.certify",
    "topology.enabled",
    // Not keys, or whole tables.
    "foam.colour",
    "physics.thetadeg",
    "extra",
    "solver.tolerance.x",
    "physics",
    "solver",
];

/// Keys whose values are checked together (the physics and the hexagonal foam's phim
/// bound): an error may name any of them after a change to another.
fn coupled(key: &str) -> bool {
    key.starts_with("physics") || key.starts_with("topology") || key.starts_with("foam")
}

/// TOML values of every type, in and out of every key's range. No valid value makes a big
/// foam: cells stay small (a mangled scene must still run in milliseconds).
fn values() -> Vec<toml::Value> {
    let src = r#"
        v = [0, 1, 2, 3, -1, 29, 30, 1001, 9223372036854775807,
             -1.0, 0.0, -0.0, 1e-300, 0.05, 0.2, 0.49, 0.5, 0.9, 1.0, 29.999, 30.0, 1e308,
             nan, inf, -inf,
             "", "hexagonal", "voronoi", "x",
             true, false,
             [1, 1], [2, 2], [3, 1], [0, 1], [2], [1, 2, 3], ["a", 1], [], [1001, 1], [1.5, 2],
             {}, {phi = 0.1}, 1979-05-27]
    "#;
    let t: toml::Table = src.parse().expect("value pool");
    t["v"].as_array().expect("array").clone()
}

/// One change to a scene table.
#[derive(Clone, Debug)]
enum Mutation {
    Set { key: &'static str, value: toml::Value, by_override: bool },
    Remove { key: &'static str },
}

impl Mutation {
    fn key(&self) -> &'static str {
        match self {
            Mutation::Set { key, .. } | Mutation::Remove { key } => key,
        }
    }
}

fn set_path(table: &mut toml::Table, key: &str, value: toml::Value) {
    let parts: Vec<&str> = key.split('.').collect();
    let mut t = table;
    for p in &parts[..parts.len() - 1] {
        let entry =
            t.entry(p.to_string()).or_insert_with(|| toml::Value::Table(Default::default()));
        if !entry.is_table() {
            *entry = toml::Value::Table(Default::default());
        }
        t = entry.as_table_mut().expect("table");
    }
    t.insert(parts[parts.len() - 1].to_string(), value);
}

fn remove_path(table: &mut toml::Table, key: &str) {
    let parts: Vec<&str> = key.split('.').collect();
    let mut t = table;
    for p in &parts[..parts.len() - 1] {
        match t.get_mut(*p).and_then(|v| v.as_table_mut()) {
            Some(sub) => t = sub,
            None => return,
        }
    }
    t.remove(parts[parts.len() - 1]);
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let key = prop::sample::select(KEYS.to_vec());
    prop_oneof![
        4 => (key.clone(), prop::sample::select(values()), any::<bool>())
            .prop_map(|(key, value, by_override)| Mutation::Set { key, value, by_override }),
        1 => key.prop_map(|key| Mutation::Remove { key }),
    ]
}

/// Text damage: a fragment inserted at a relative position.
fn damage() -> impl Strategy<Value = Option<(f64, &'static str)>> {
    prop_oneof![
        6 => Just(None),
        1 => (0.0f64..1.0, prop::sample::select(vec![
            "[", "=", "\"", "[[foam]]", "\n[physics]\n", "x = ", "}", "\u{0}", "\n= 1\n",
            "\nphysics.phi = 0.1\n", "é", "'''", "\n[foam]\ncells = [1,1]\n",
        ])).prop_map(Some),
    ]
}

proptest! {
    // Seeded (the same cases every run); a failure is recorded for replay in
    // proptest-regressions/cli.txt (commit it).
    #![proptest_config(ProptestConfig {
        cases: 64,
        rng_seed: proptest::test_runner::RngSeed::Fixed(6),
        failure_persistence: Some(Box::new(proptest::test_runner::FileFailurePersistence::Direct(
            "proptest-regressions/cli.txt",
        ))),
        ..ProptestConfig::default()
    })]
    /// Random keys, values, types and ranges in a scene, by file or by `--set`, and damaged
    /// text: the program never panics, exits 0, 2 or 3, and a bad key or value is named.
    #[test]
    fn mangled_scenes_never_panic_and_name_the_key(
        muts in prop::collection::vec(mutation(), 1..=2),
        dmg in damage(),
        case in any::<u32>(),
    ) {
        let base = std::fs::read_to_string(super::common::scene_path("hex-cell.toml")).unwrap();
        let mut table: toml::Table = base.parse().unwrap();
        let mut sets = Vec::new();
        for m in &muts {
            match m {
                Mutation::Set { key, value, by_override: true } => sets.push(format!("{key}={value}")),
                Mutation::Set { key, value, by_override: false } => set_path(&mut table, key, value.clone()),
                Mutation::Remove { key } => remove_path(&mut table, key),
            }
        }
        let mut text = toml::to_string(&table).unwrap_or(base);
        if let Some((at, frag)) = dmg {
            let mut k = ((at * text.len() as f64) as usize).min(text.len());
            while !text.is_char_boundary(k) { k -= 1; }
            text.insert_str(k, frag);
        }
        let dir = std::env::temp_dir().join(format!("wetfoam-cli-{}-mangled", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join(format!("scene-{case}.toml"));
        std::fs::write(&file, &text).unwrap();
        let f = file.display().to_string();
        let mut args = vec!["run".to_string(), f.clone(), "--json".to_string()];
        for s in &sets {
            args.push("--set".into());
            args.push(s.clone());
        }
        let argv: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = wetfoam(&argv);
        let _ = std::fs::remove_file(&file);
        // (Empty by now: nothing of the run is left in the temporary directory.)
        let _ = std::fs::remove_dir(&dir);
        let msg = stderr(&o);
        let what = format!("{muts:?} {dmg:?}\n{text}");
        prop_assert!(o.status.code().is_some(), "killed: {what}");
        prop_assert!(o.status.code() != Some(EXIT_PANIC) && !msg.contains("panicked"), "panic: {what}\n{msg}");
        let code = o.status.code().unwrap();
        prop_assert!([EXIT_OK, EXIT_BAD_INPUT, EXIT_FAILED].contains(&code), "exit {code}: {what}\n{msg}");
        match code {
            EXIT_OK => {
                let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("JSON on success");
                prop_assert_eq!(v["converged"].as_bool(), Some(true));
            }
            EXIT_BAD_INPUT => {
                prop_assert!(msg.contains(&f), "the file is not named: {what}\n{msg}");
                // A structured change (valid TOML) gives an error about a key: the changed
                // one, or one checked together with it.
                let parse_error = msg.contains("malformed TOML");
                if msg.contains("bad --set") {
                    prop_assert!(sets.iter().any(|a| msg.contains(&format!("`{a}`"))), "the --set is not named: {what}\n{msg}");
                } else if !parse_error {
                    let named = msg
                        .split_once("key `")
                        .and_then(|(_, rest)| rest.split_once('`'))
                        .map(|(k, _)| k.to_string());
                    prop_assert!(named.is_some(), "no key named: {what}\n{msg}");
                    let named = named.unwrap();
                    let ok = muts.iter().any(|m| {
                        m.key() == named || (coupled(m.key()) && coupled(&named))
                            || named.starts_with(&format!("{}.", m.key()))
                            || m.key().starts_with(&format!("{named}."))
                    });
                    prop_assert!(ok || dmg.is_some(), "names `{named}`, not a changed key: {what}\n{msg}");
                }
            }
            _ => {
                prop_assert!(msg.contains("error:"), "exit 3 without a message: {what}");
            }
        }
    }
}
