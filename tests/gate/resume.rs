//! Resumable sweeps (issue 6, item 3): a real `wetfoam sweep` killed with SIGKILL after some
//! rows, resumed with `--resume`, killed again and resumed to the end writes the CSV of an
//! uninterrupted run, every column bit for bit except `wall_time_s` (the one column that is
//! the time of the run that computed the row; it must stay increasing). A resume of another
//! sweep (other `--step`, other `--set`) is refused with exit 2 naming the key; a resume of a
//! finished sweep says so and exits 0; `--resume` with nothing to resume starts afresh; no
//! temporary file of the killed runs is left.
//!
//! The sweep: 8 x 8 hexagonal cells (theta = 6.26 deg) from phi = 0.02 to 0.1 in 81 steps,
//! well below phim (no film vanishes), about 10 ms a step (measured 0.84 s in all).

use super::cli::wait_with_timeout;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_wetfoam");
const EXIT_OK: i32 = 0;
const EXIT_BAD_INPUT: i32 = 2;
/// Limit of one run (they take about a second; this only stops a hang).
const RUN_TIMEOUT: Duration = Duration::from_secs(60);
/// The sweep's arguments after the scene.
const SWEEP: &[&str] =
    &["--set", "foam.cells=[8,8]", "--from", "0.02", "--to", "0.1", "--step", "0.001"];
/// Rows of the whole sweep (header not counted).
const N_ROWS: usize = 81;
/// The column that is not reproducible.
const WALL_TIME: &str = "wall_time_s";

fn scene() -> String {
    super::common::scene_path("hex-cell.toml").display().to_string()
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("wetfoam-resume-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("scratch directory");
    d
}

fn command(out: &Path, extra: &[&str], sweep: &[&str]) -> Command {
    let mut cmd = Command::new(BIN);
    cmd.arg("sweep").arg(scene()).args(sweep).arg("--out").arg(out).args(extra);
    cmd.stdin(Stdio::null()).stdout(Stdio::piped()).stderr(Stdio::piped());
    cmd
}

fn run(out: &Path, extra: &[&str], sweep: &[&str]) -> Output {
    let child = command(out, extra, sweep).spawn().expect("start wetfoam");
    wait_with_timeout(child, RUN_TIMEOUT).expect("wetfoam sweep ran too long")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Rows of `csv` now (0 if it does not exist yet).
fn rows(csv: &Path) -> usize {
    std::fs::read_to_string(csv).map_or(0, |t| t.lines().count().saturating_sub(1))
}

/// Start the sweep (with `extra`), wait until its CSV has at least `min_rows` rows, and
/// kill it with SIGKILL. Returns the rows at the kill.
fn kill_after(out: &Path, extra: &[&str], min_rows: usize) -> usize {
    let csv = out.join("sweep.csv");
    let mut child = command(out, extra, SWEEP)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("start wetfoam");
    let start = Instant::now();
    while rows(&csv) < min_rows {
        if let Ok(Some(status)) = child.try_wait() {
            panic!("the sweep ended ({status}) before it had {min_rows} rows");
        }
        assert!(start.elapsed() < RUN_TIMEOUT, "no {min_rows} rows in {RUN_TIMEOUT:?}");
        std::thread::sleep(Duration::from_millis(1));
    }
    assert!(
        matches!(child.try_wait(), Ok(None)),
        "the sweep finished before it could be killed: make it longer"
    );
    child.kill().expect("SIGKILL");
    let status = child.wait().expect("wait for the killed sweep");
    assert!(status.code().is_none(), "the sweep was not killed by the signal: {status}");
    rows(&csv)
}

/// Header and rows of a CSV, each split into fields.
fn table(csv: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(csv).unwrap_or_else(|e| panic!("{}: {e}", csv.display()));
    let mut lines = text.lines().map(|l| l.split(',').map(str::to_string).collect::<Vec<_>>());
    let header = lines.next().unwrap_or_default();
    (header, lines.collect())
}

#[test]
fn killed_sweep_resumes_to_the_uninterrupted_csv() {
    let whole = scratch("whole");
    let o = run(&whole, &[], SWEEP);
    assert_eq!(o.status.code(), Some(EXIT_OK), "{}", stderr(&o));
    let (header, want) = table(&whole.join("sweep.csv"));
    assert_eq!(want.len(), N_ROWS);
    let wall = header.iter().position(|c| c == WALL_TIME).expect("wall_time_s column");

    // Kill early, resume and kill again later, resume to the end.
    let dir = scratch("killed");
    let first = kill_after(&dir, &[], 10);
    let second = kill_after(&dir, &["--resume"], first.max(40) + 5);
    assert!(second < N_ROWS, "the second kill came too late ({second} rows)");
    let o = run(&dir, &["--resume"], SWEEP);
    assert_eq!(o.status.code(), Some(EXIT_OK), "{}", stderr(&o));

    let mut files: Vec<String> = std::fs::read_dir(&dir)
        .expect("output directory")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    files.sort();
    assert_eq!(
        files,
        ["resume.json", "sweep.csv", "sweep.svg"],
        "temporary files left by the kills"
    );
    // The picture drawn at the end of the resumed run has every row, the killed runs' too.
    let svg = std::fs::read_to_string(dir.join("sweep.svg")).expect("the sweep's picture");
    assert!(svg.contains(&format!(": {N_ROWS} rows, phi ")), "{svg}");

    let (got_header, got) = table(&dir.join("sweep.csv"));
    assert_eq!(got_header, header);
    assert_eq!(got.len(), want.len(), "rows (killed at {first} and {second} rows)");
    let mut last_time = 0.0;
    for (k, (g, w)) in got.iter().zip(&want).enumerate() {
        assert_eq!(g.len(), w.len(), "row {k}");
        for (c, name) in header.iter().enumerate() {
            if c != wall {
                assert_eq!(g[c], w[c], "row {k}, column {name} (killed at {first}, {second} rows)");
            }
        }
        let t: f64 = g[wall].parse().expect("wall_time_s is a number");
        assert!(t >= last_time, "row {k}: wall_time_s {t} < {last_time}");
        last_time = t;
    }

    // Resuming a finished sweep does nothing and says so.
    let before = std::fs::read(dir.join("sweep.csv")).expect("csv");
    let o = run(&dir, &["--resume"], SWEEP);
    assert_eq!(o.status.code(), Some(EXIT_OK), "{}", stderr(&o));
    assert!(stderr(&o).contains("already complete"), "{}", stderr(&o));
    assert_eq!(std::fs::read(dir.join("sweep.csv")).expect("csv"), before);
    let _ = std::fs::remove_dir_all(&whole);
    let _ = std::fs::remove_dir_all(&dir);
}

/// `--events-at-step-end` runs the sweep (one row per step) and resumes its own sweep.
#[test]
fn sweep_with_events_at_step_end_runs_and_resumes() {
    let args = &["--from", "0.02", "--to", "0.025", "--step", "0.001", "--events-at-step-end"];
    let dir = scratch("step-end");
    let o = run(&dir, &[], args);
    assert_eq!(o.status.code(), Some(EXIT_OK), "{}", stderr(&o));
    assert_eq!(rows(&dir.join("sweep.csv")), 6);
    let o = run(&dir, &["--resume"], args);
    assert_eq!(o.status.code(), Some(EXIT_OK), "{}", stderr(&o));
    assert!(stderr(&o).contains("already complete"), "{}", stderr(&o));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn resume_of_another_sweep_is_refused_naming_the_key() {
    let short = &["--from", "0.02", "--to", "0.025", "--step", "0.001"];
    let dir = scratch("other");
    let o = run(&dir, &[], short);
    assert_eq!(o.status.code(), Some(EXIT_OK), "{}", stderr(&o));
    let csv = std::fs::read(dir.join("sweep.csv")).expect("csv");
    let cases: &[(&[&str], &[&str])] = &[
        (&["--from", "0.02", "--to", "0.025", "--step", "0.0005"], &["--step", "0.0005", "0.001"]),
        (&["--from", "0.02", "--to", "0.03", "--step", "0.001"], &["--to", "0.03", "0.025"]),
        (
            &[
                "--from",
                "0.02",
                "--to",
                "0.025",
                "--step",
                "0.001",
                "--set",
                "solver.tolerance=1e-9",
            ],
            &["solver.tolerance", "1e-9", "1e-12"],
        ),
        (
            &["--from", "0.02", "--to", "0.025", "--step", "0.001", "--set", "physics.theta_deg=7"],
            &["physics.theta_deg", "7", "6.26"],
        ),
        (
            &["--from", "0.02", "--to", "0.025", "--step", "0.001", "--events-at-step-end"],
            &["--events-at-step-end", "given now, not given"],
        ),
    ];
    for (args, needles) in cases {
        let o = run(&dir, &["--resume"], args);
        let msg = stderr(&o);
        assert_eq!(o.status.code(), Some(EXIT_BAD_INPUT), "{args:?}: {msg}");
        for n in *needles {
            assert!(msg.contains(n), "{args:?}: message does not name `{n}`: {msg}");
        }
        assert!(msg.contains("resume.json"), "{args:?}: message does not name the file: {msg}");
        assert!(!msg.contains("panicked"), "{msg}");
    }
    // Nothing was touched.
    assert_eq!(std::fs::read(dir.join("sweep.csv")).expect("csv"), csv);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn resume_with_nothing_to_resume_starts_afresh() {
    let short = &["--from", "0.02", "--to", "0.025", "--step", "0.001"];
    let dir = scratch("fresh");
    let o = run(&dir, &["--resume"], short);
    assert_eq!(o.status.code(), Some(EXIT_OK), "{}", stderr(&o));
    assert!(stderr(&o).contains("starting from the first step"), "{}", stderr(&o));
    assert_eq!(rows(&dir.join("sweep.csv")), 6);
    let _ = std::fs::remove_dir_all(&dir);
}

/// A sweep that stops keeps what it has: the state it stopped in goes to
/// `DIR/stopped-state.json` (with a picture), exactly the CSV's last row; the resume file
/// keeps the step before, the last that finished; `--resume` is refused and names the state;
/// a rerun starts afresh and removes the old one first. The sweep: the one-bubble hexagonal
/// cell (theta = 6.26 deg) from phi = 0.05 to 0.95 in steps of 0.05; the bubble, adhering to
/// its own periodic images, stays attached until two sides of one border belong to it at
/// phi = 0.907, where no split can be made (a `TopologyError`, measured: 19 rows, 40 ms).
#[test]
fn a_stopped_sweep_saves_the_state_it_stopped_in_and_its_last_finished_step() {
    const EXIT_FAILED: i32 = 3;
    let args = &["--from", "0.05", "--to", "0.95", "--step", "0.05"];
    let dir = scratch("stopped");
    let o = run(&dir, &[], args);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(EXIT_FAILED), "{err}");
    let state_path = dir.join("stopped-state.json");
    assert!(err.contains("Topology") && err.contains(&state_path.display().to_string()), "{err}");
    assert!(dir.join("stopped-foam.svg").exists());
    // Its curves, drawn to the stop, named with the rows.
    let curves = dir.join("sweep.svg");
    assert!(err.contains(&format!("its curves in {}", curves.display())), "{err}");
    let svg = std::fs::read_to_string(&curves).expect("the sweep's picture");
    assert!(svg.contains("; stopped at phi 0.9"), "the stop in the title: {svg}");

    let (header, rows) = table(&dir.join("sweep.csv"));
    let col = |name: &str| header.iter().position(|h| h == name).expect(name);
    let last = rows.last().expect("rows");
    assert!(rows.len() >= 2, "the sweep should stop after some steps: {} rows", rows.len());
    let st = wetfoam::io::state::load(&state_path).expect("the stopped state loads");
    let tensions = wetfoam::energy::Tensions::from_theta(6.26_f64.to_radians());
    let obs = wetfoam::observe::observe(&st.network, &tensions, &[]);
    let field = |name: &str| -> f64 { last[col(name)].parse().expect(name) };
    // Exact: the state file keeps every bit, and the row was observed on the same network.
    assert_eq!(obs.liquid_fraction, field("phi"), "the state is the last row's");
    assert_eq!(obs.energy_per_bubble, field("energy_per_bubble"));
    // The stop names where it stopped (inside the last step), not the step's end.
    let at = format!("phi: {:?}", field("phi"));
    assert!(err.contains(&at), "the stop should say {at}: {err}");
    let steps: Vec<usize> = rows.iter().map(|r| r[col("step")].parse().expect("step")).collect();

    let resume: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("resume.json")).expect("resume.json"),
    )
    .expect("resume.json parses");
    assert_eq!(resume["status"], "stopped");
    assert_eq!(resume["last_step"].as_u64(), Some(steps[steps.len() - 2] as u64));

    let again = run(&dir, &["--resume"], args);
    assert_eq!(again.status.code(), Some(EXIT_FAILED), "{}", stderr(&again));
    assert!(stderr(&again).contains("stopped-state.json"), "{}", stderr(&again));

    // A rerun that completes (a shorter sweep) leaves no stopped state behind.
    let short = run(&dir, &[], &["--from", "0.05", "--to", "0.1", "--step", "0.05"]);
    assert_eq!(short.status.code(), Some(EXIT_OK), "{}", stderr(&short));
    assert!(!state_path.exists() && !dir.join("stopped-foam.svg").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// Energies of a sweep started from a saved state against the uninterrupted sweep's: the first
/// row re-solves the saved state where it is (0 iterations, or a round-off move), so the rows
/// that follow agree to round-off (measured on this sweep: 2.0e-14 in E/N ~ 1.8, the osmotic
/// pressure, from the multipliers, to 5.9e-10); 1e-12 leaves a factor 50.
const START_ENERGY_RTOL: f64 = 1e-12;

/// `--start FILE` sweeps from a saved state (here `--save-at`'s at 0.05) instead of building
/// the scene's foam, and follows the uninterrupted sweep; a start of another contact angle is
/// refused naming both, and so is a resume with another start.
#[test]
fn a_sweep_started_from_a_saved_state_follows_the_uninterrupted_one() {
    let whole = scratch("start-whole");
    let o = run(&whole, &["--save-at", "0.05"], SWEEP);
    assert_eq!(o.status.code(), Some(EXIT_OK), "{}", stderr(&o));
    let saved = whole.join("state-phi0.0500.json");
    let saved_arg = saved.display().to_string();
    let tail = &["--set", "foam.cells=[8,8]", "--from", "0.05", "--to", "0.1", "--step", "0.001"];
    let dir = scratch("start-tail");
    let o = run(&dir, &["--start", &saved_arg], tail);
    assert_eq!(o.status.code(), Some(EXIT_OK), "{}", stderr(&o));

    let (h, all) = table(&whole.join("sweep.csv"));
    let (h2, started) = table(&dir.join("sweep.csv"));
    assert_eq!(h, h2);
    let col = |name: &str| h.iter().position(|c| c == name).expect(name);
    let num = |r: &Vec<String>, name: &str| -> f64 { r[col(name)].parse().expect(name) };
    assert_eq!(started.len(), 51);
    for r in &started {
        let phi = num(r, "phi");
        let twin = all
            .iter()
            .find(|a| (num(a, "phi") - phi).abs() < 1e-9)
            .unwrap_or_else(|| panic!("no row at phi {phi} in the uninterrupted sweep"));
        let (e, e0) = (num(r, "energy_per_bubble"), num(twin, "energy_per_bubble"));
        assert!((e - e0).abs() <= START_ENERGY_RTOL * e0, "phi {phi}: E/N {e} against {e0}");
    }

    // Another contact angle than the start's.
    let bad = run(
        &scratch("start-bad"),
        &["--start", &saved_arg, "--set", "physics.theta_deg=10.0"],
        tail,
    );
    assert_eq!(bad.status.code(), Some(EXIT_BAD_INPUT), "{}", stderr(&bad));
    assert!(stderr(&bad).contains("6.26") && stderr(&bad).contains("10"), "{}", stderr(&bad));
    // A resume with another start (the uninterrupted sweep's resume file: its last step).
    let other = whole.join("resume.json").display().to_string();
    let again = run(&dir, &["--start", &other, "--resume"], tail);
    assert_eq!(again.status.code(), Some(EXIT_BAD_INPUT), "{}", stderr(&again));
    assert!(stderr(&again).contains("--start"), "{}", stderr(&again));
    for d in [whole, dir] {
        let _ = std::fs::remove_dir_all(&d);
    }
}

/// The `[sweep]` keys reach the sweep's solves (the `[solver]` keys set only the dry
/// relaxation): one Newton step is not enough for the first step of this sweep (it takes 6),
/// which stops there with `MaxIterations`; `--set solver.*` gets a note.
#[test]
fn sweep_keys_set_the_sweep_solver() {
    let dir = scratch("sweep-keys");
    let o =
        run(&dir, &["--set", "sweep.max_iterations=1", "--set", "solver.max_iterations=7"], SWEEP);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(3), "{err}");
    assert!(err.contains("MaxIterations") && err.contains("sweep.max_iterations"), "{err}");
    assert_eq!(rows(&dir.join("sweep.csv")), 1);
    let _ = std::fs::remove_dir_all(&dir);
}
