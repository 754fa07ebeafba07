//! The `wetfoam` command line: `run`, `export`, `sweep`, `plot`, `regress`, `report`.
//!
//! Exit statuses: 0 success; 2 bad input (scene, override, state file, output path, a
//! `sweep --resume` of another sweep), with a message naming the file, the key and value and
//! what was expected; 3 the solve failed or its state is invalid (the message gives the
//! residuals and, with `--save-state`, the path of the saved state), the state cannot be
//! exported, or a sweep stopped early.

use clap::{Parser, Subcommand, ValueEnum};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use wetfoam::harness::{regress, report, run, scene, sweep_cmd};
use wetfoam::io::{fe, state};

#[derive(Parser)]
#[command(
    name = "wetfoam",
    version,
    about = "Ideal 2D wet foams with a finite contact angle: solver and validation suite"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Sweep the liquid fraction by growing the box; one CSV row per step in DIR/sweep.csv.
    Sweep {
        /// Scene file (TOML).
        scene: PathBuf,
        /// Override a scene key: KEY=VALUE (VALUE in TOML), repeatable.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        sets: Vec<String>,
        /// Output directory.
        #[arg(long)]
        out: PathBuf,
        /// First liquid fraction (the first row). A scene whose physics.phi is lower builds
        /// its foam there and sweeps up to --from first, with its events, writing no rows (the
        /// paper-size scenes build theirs at 0.001).
        #[arg(long, default_value_t = 0.03)]
        from: f64,
        /// Last liquid fraction; below --from, a sweep down (the box shrinks), which starts
        /// from a saved state (--start).
        #[arg(long, default_value_t = 0.25)]
        to: f64,
        /// Step (positive, also for a sweep down).
        #[arg(long, default_value_t = 0.001)]
        step: f64,
        /// Go on from the last finished step of a killed sweep in DIR (DIR/resume.json), with
        /// the same scene and options; the CSV comes out as an uninterrupted run's.
        #[arg(long)]
        resume: bool,
        /// Write the state and a picture at these liquid fractions (comma-separated):
        /// DIR/state-phiX.json, DIR/foam-phiX.svg.
        #[arg(long, value_delimiter = ',', value_name = "PHI,...")]
        save_at: Vec<f64>,
        /// Make each step's events at its end instead of locating them by bisection (faster;
        /// the rows depend more on the step: REPORT.md, wet-disordered).
        #[arg(long)]
        events_at_step_end: bool,
        /// Start from the network in FILE instead of building the scene's foam: a state file
        /// (DIR/state-phiX.json of --save-at, DIR/stopped-state.json of a stopped sweep) or a
        /// sweep's DIR/resume.json (its last finished step). Its contact angle must be the
        /// scene's; the first row is the state moved to --from and solved there.
        #[arg(long, value_name = "FILE")]
        start: Option<PathBuf>,
    },
    /// Rerun the baselines of reference-data/baselines.json and compare (exit 1 on a regression).
    Regress {
        /// Rewrite the baselines from this run (records a line in CHANGES.md).
        #[arg(long)]
        bless: bool,
        /// Why the baselines move (required with --bless).
        #[arg(long)]
        reason: Option<String>,
        /// Extra override for every scene (e.g. solver.tolerance=1e-3), to see what it changes.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        sets: Vec<String>,
        /// Baseline file.
        #[arg(long)]
        baselines: Option<PathBuf>,
        /// Also rerun the first N rows of each 1500-bubble reference sweep
        /// (reference-data/sweeps-1500/) and compare them row by row (5-20 s a row).
        #[arg(long, value_name = "N", default_value_t = 0)]
        sweep_rows: usize,
        /// Also rerun, from each state in reference-data/sweeps-1500/known-stops/, the step
        /// of its reference sweep that once stopped there, and compare the row (minutes each).
        #[arg(long)]
        known_stops: bool,
    },
    /// Run one scene and print its summary.
    Run {
        /// Scene file (TOML).
        scene: PathBuf,
        /// Override a scene key: KEY=VALUE (VALUE in TOML), repeatable.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        sets: Vec<String>,
        /// Print one JSON object on stdout.
        #[arg(long)]
        json: bool,
        /// Save the final state (versioned JSON), also when the solve fails.
        #[arg(long = "save-state", value_name = "FILE.json")]
        save_state: Option<PathBuf>,
    },
    /// Export a saved state to another program's format.
    Export {
        /// State file (JSON, written by `run --save-state`).
        state: PathBuf,
        /// Output format.
        #[arg(long, value_enum)]
        format: ExportFormat,
        /// Output file.
        #[arg(long, value_name = "FILE")]
        out: PathBuf,
        /// Export a state whose network breaks an invariant (a sweep stopped by a
        /// topological change that went wrong saves such a stopped-state.json), saying which;
        /// the file must still read as a network (indices, loops, finite numbers)
        #[arg(long)]
        unchecked: bool,
    },
    /// Draw sweeps' curves (borders, border areas over predicted, E/N, Pi, events) in one SVG.
    Plot {
        /// Sweeps to draw over each other: each a sweep.csv or the directory of a sweep
        /// (`wetfoam sweep --out DIR`) holding one.
        #[arg(required = true, value_name = "CSV_OR_DIR")]
        sweeps: Vec<PathBuf>,
        /// A sweep's name in the legend, one per sweep in their order [default: the CSV's
        /// directory].
        #[arg(long = "label", value_name = "NAME")]
        labels: Vec<String>,
        /// The figure's title [default: the sweep's name, rows and range; or how many].
        #[arg(long)]
        title: Option<String>,
        /// Output file (SVG).
        #[arg(long, value_name = "FILE.svg")]
        out: PathBuf,
    },
    /// Regenerate REPORT.md and its figures.
    Report {
        /// Output file [default: REPORT.md; with --quick or --only, REPORT-quick.md,
        /// REPORT-<section>.md or REPORT-<section>-quick.md, so that a partial report never
        /// replaces the whole one].
        #[arg(long)]
        out: Option<PathBuf>,
        /// A subset of every section, in well under two minutes.
        #[arg(long)]
        quick: bool,
        /// Only this section (princen-energy, critical-fractions, lattice, dry, extreme, timing, work-precision, figures, wet-ordered, wet-disordered, sweeps-1500, corrections, wet-cluster, wet-polydisperse, wet-seeds, stiff-disordered).
        #[arg(long)]
        only: Option<String>,
        /// With --only: put the section into this whole report (REPORT.md) instead, replacing
        /// the section of that name and its summary line; the header names this run.
        #[arg(long, requires = "only", conflicts_with_all = ["out", "quick"])]
        into: Option<PathBuf>,
    },
}

/// Formats of `export`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum ExportFormat {
    /// Surface Evolver 2.70 datafile (string model, torus, exact circular arcs).
    Fe,
}

/// Exit status: the state is converged and valid.
const EXIT_OK: u8 = 0;
/// Exit status of `regress`: a quantity moved beyond its tolerance.
const EXIT_REGRESSION: u8 = 1;
/// Exit status: bad input.
const EXIT_BAD_INPUT: u8 = 2;
/// Exit status: the solve failed or the state is invalid.
const EXIT_FAILED: u8 = 3;

/// Allocations from this size up are mapped on their own and returned to the system when
/// freed (glibc's `M_MMAP_THRESHOLD`). By default glibc raises this threshold to the size of
/// each mapped block freed, up to 32 MB, after which the sparse LU's factor vectors (10-40 MB
/// at 1500 bubbles) come from the heap and stay resident when freed. Measured on the 9.53 deg
/// 1500-bubble sweep's step 0.199 -> 0.200 (13 LU fallbacks, from its state at 0.199): peak
/// resident memory 213 MB with the default, 191 MB with 16 MB, 168 MB with 4 MB, 160 MB with
/// 1 MB and 159 MB with 128 KB (that step then 15 % slower), the same rows bit for bit; on
/// five ordinary steps of the 3.62 deg sweep from its state at 0.213, 4 MB changed neither
/// the time (16.8-16.9 s against 16.6-17.1 s) nor the peak (125 MB against 126 MB).
#[cfg(all(target_os = "linux", target_env = "gnu"))]
const MMAP_THRESHOLD_BYTES: i32 = 4 << 20;

/// Fix the allocator's mmap threshold at [`MMAP_THRESHOLD_BYTES`] unless the environment
/// sets one (`MALLOC_MMAP_THRESHOLD_`, which glibc reads itself).
fn set_allocator_policy() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    if std::env::var_os("MALLOC_MMAP_THRESHOLD_").is_none() {
        // SAFETY: `mallopt` only changes a tuning parameter of glibc's allocator; it is
        // called before any other thread exists.
        unsafe {
            libc::mallopt(libc::M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES);
        }
    }
}

fn main() -> ExitCode {
    set_allocator_policy();
    faer::set_global_parallelism(faer::Par::Seq);
    let cli = Cli::parse();
    match cli.command {
        Command::Run { scene, sets, json, save_state } => {
            let sc = match scene::load(&scene, &sets) {
                Ok(s) => s,
                Err(e) => {
                    eprintln!("error: {e}");
                    return ExitCode::from(EXIT_BAD_INPUT);
                }
            };
            if let Some(path) = &save_state {
                if let Err(e) = check_output_path(path) {
                    eprintln!("error: --save-state {}: {e}", path.display());
                    return ExitCode::from(EXIT_BAD_INPUT);
                }
            }
            let out = match run::run(&sc) {
                Ok(o) => o,
                Err(e) => {
                    let no_state = if save_state.is_some() { " (no state to save)" } else { "" };
                    eprintln!("error: {}: {e}{no_state}", sc.file);
                    return ExitCode::from(EXIT_FAILED);
                }
            };
            let saved = match &save_state {
                None => Ok(None),
                Some(path) => state::save(path, &state_of(&sc, &sets, &out)).map(|()| Some(path)),
            };
            let s = &out.summary;
            if json {
                println!("{}", serde_json::to_string(s).expect("summary serialises"));
            } else {
                println!(
                    "{}: {} bubbles, theta = {} deg, phi = {:.6}\n  energy per bubble {:.15}\n  osmotic pressure {:.6e}\n  converged {} (iterations {}, force residual {:.2e}, area error {:.2e}), valid {}, certified minimum {}\n  {:.3} ms",
                    s.scene, s.n_bubbles, s.theta_deg, s.phi, s.energy_per_bubble, s.osmotic_pressure,
                    s.converged, s.iterations, s.max_force_residual, s.max_area_error, s.valid,
                    s.certified_minimum, 1e3 * s.wall_time_s
                );
            }
            let failed = !s.converged || !s.valid;
            if failed {
                eprintln!(
                    "error: {}: solve {} (termination {}, force residual {:.3e}, area error {:.3e}){}",
                    sc.file,
                    if s.converged { "converged but the state is invalid" } else { "did not converge" },
                    s.termination,
                    s.max_force_residual,
                    s.max_area_error,
                    if s.defects.is_empty() { String::new() } else { format!("; defects: {}", s.defects.join("; ")) }
                );
            }
            match saved {
                Ok(Some(path)) if failed => {
                    eprintln!("error: {}: final state saved to {}", sc.file, path.display());
                }
                Ok(_) => {}
                Err(e) => {
                    eprintln!("error: {e}");
                    return ExitCode::from(if failed { EXIT_FAILED } else { EXIT_BAD_INPUT });
                }
            }
            ExitCode::from(if failed { EXIT_FAILED } else { EXIT_OK })
        }
        Command::Plot { sweeps, labels, title, out } => {
            use wetfoam::harness::sweep_plot;
            let runs = match sweep_plot::read_runs(&sweeps, &labels) {
                Ok(r) => r,
                Err(e) => {
                    eprintln!("error: {e}");
                    return ExitCode::from(EXIT_BAD_INPUT);
                }
            };
            let svg = sweep_plot::figure(&runs, title.as_deref().unwrap_or(""));
            if let Err(e) = sweep_plot::write_picture(&out, &svg) {
                eprintln!("error: --out {e}");
                return ExitCode::from(EXIT_BAD_INPUT);
            }
            ExitCode::from(EXIT_OK)
        }
        Command::Export { state: path, format, out, unchecked } => {
            let (st, note) = match state::load_unchecked(&path) {
                Ok((st, None)) => (st, None),
                Ok((st, Some(broken))) if unchecked => {
                    eprintln!(
                        "note: {}: exported as it is, though its network breaks an invariant: {broken}",
                        path.display()
                    );
                    let note = format!(
                        "exported with --unchecked: the state breaks an invariant of wetfoam's network ({broken})"
                    );
                    (st, Some(note))
                }
                Ok((_, Some(broken))) => {
                    eprintln!(
                        "error: {}: invalid state: {broken}; --unchecked exports it as it is (it reads as a network)",
                        path.display()
                    );
                    return ExitCode::from(EXIT_BAD_INPUT);
                }
                Err(e) => {
                    eprintln!("error: {e}");
                    return ExitCode::from(EXIT_BAD_INPUT);
                }
            };
            match format {
                ExportFormat::Fe => match fe::write_noted(&out, &st, note.as_deref()) {
                    Ok(()) => ExitCode::from(EXIT_OK),
                    Err(e @ fe::FeError::Io { .. }) => {
                        eprintln!("error: --out: {e}");
                        ExitCode::from(EXIT_BAD_INPUT)
                    }
                    Err(e) => {
                        eprintln!(
                            "error: {}: cannot export as a Surface Evolver datafile: {e}",
                            path.display()
                        );
                        ExitCode::from(EXIT_FAILED)
                    }
                },
            }
        }
        Command::Sweep {
            scene,
            sets,
            out,
            from,
            to,
            step,
            resume,
            save_at,
            events_at_step_end,
            start,
        } => {
            let user_sets = sets.clone();
            if let Some(key) = sets.iter().find(|s| s.trim_start().starts_with("solver.")) {
                eprintln!(
                    "note: --set {key}: the solver keys set the dry relaxation of a Voronoi foam only; the sweep's own solves take sweep.tolerance and sweep.max_iterations"
                );
            }
            // Where the scene builds its foam: below --from, the sweep ramps from there.
            let scene_phi = scene::load(&scene, &sets).ok().and_then(|s| s.phi);
            let ramp_from = sweep_cmd::ramp_from(scene_phi, from, start.is_some());
            let mut sets = sets;
            // The scene's own phi is replaced by the sweep's start.
            sets.push(format!("physics.phi={from}"));
            let sc = match scene::load(&scene, &sets) {
                Ok(s) => s,
                Err(e) => {
                    eprintln!("error: {e}");
                    return ExitCode::from(EXIT_BAD_INPUT);
                }
            };
            if !(from > 0.0 && from < 1.0 && to > 0.0 && to < 1.0 && step > 0.0 && step.is_finite())
            {
                eprintln!("error: --from {from} --to {to} --step {step}: expected 0 < from, to < 1 and a finite step > 0");
                return ExitCode::from(EXIT_BAD_INPUT);
            }
            let n_steps = sweep_cmd::sweep_step_count(ramp_from, from, to, step);
            if n_steps > sweep_cmd::MAX_SWEEP_STEPS {
                let ramp = ramp_from.map_or_else(String::new, |p| {
                    format!(", the ramp from the scene's physics.phi = {p} included")
                });
                eprintln!(
                    "error: --step {step:e}: {n_steps:.3e} steps from {from} to {to}{ramp}, more than the {max:.0e} a sweep takes on; give a larger --step",
                    max = sweep_cmd::MAX_SWEEP_STEPS
                );
                return ExitCode::from(EXIT_BAD_INPUT);
            }
            let (lo, hi) = (from.min(to) - 0.5 * step, from.max(to) + 0.5 * step);
            if let Some(p) = save_at.iter().find(|&&p| p.is_nan() || p <= lo || p >= hi) {
                eprintln!(
                    "error: --save-at {p}: outside the sweep from {from} to {to}: a state is saved at the row within half a step ({}) of each value",
                    0.5 * step
                );
                return ExitCode::from(EXIT_BAD_INPUT);
            }
            if to < from && start.is_none() {
                // (A scene's foam is built, and ramped, up to --from; a sweep down follows a
                // state that got there.)
                eprintln!("error: --from {from} --to {to}: a sweep down (--to below --from) starts from a saved state: give --start FILE (a state at --from, e.g. a sweep's --save-at or resume.json)");
                return ExitCode::from(EXIT_BAD_INPUT);
            }
            // A sweep down takes its steps negative.
            let signed = if to < from { -step } else { step };
            let params = sweep_cmd::sweep_params(&sc, from, to, signed, !events_at_step_end);
            let job = sweep_cmd::SweepJob {
                scene: sc,
                scene_path: scene,
                sets: user_sets,
                params,
                out_dir: out.clone(),
                save_at,
                start,
                ramp_from,
            };
            let csv = out.join(sweep_cmd::CSV_NAME);
            // The sweep's picture, once drawn (a failure to draw it is a note of its own).
            let picture = || {
                Some(out.join(wetfoam::harness::sweep_plot::PICTURE_NAME))
                    .filter(|p| p.exists())
                    .map_or_else(String::new, |p| format!(", its curves in {}", p.display()))
            };
            match sweep_cmd::run_sweep(&job, resume) {
                Ok(sweep_cmd::SweepEnd::Ran {
                    stop: wetfoam::sweep::SweepStop::Completed,
                    costs: (costs, wall),
                    ..
                }) => {
                    eprintln!("{}", sweep_cmd::cost_summary(&costs, wall));
                    eprintln!("rows in {}{}", csv.display(), picture());
                    ExitCode::from(EXIT_OK)
                }
                Ok(sweep_cmd::SweepEnd::AlreadyComplete { last_step }) => {
                    eprintln!(
                        "{}: the sweep is already complete (last step {}), nothing to resume",
                        csv.display(),
                        last_step.map_or_else(|| "none".into(), |k| k.to_string())
                    );
                    ExitCode::from(EXIT_OK)
                }
                Ok(sweep_cmd::SweepEnd::Ran {
                    stop,
                    stopped_state,
                    wet_limit,
                    costs,
                    round_off,
                    in_ramp,
                }) => {
                    eprintln!("{}", sweep_cmd::cost_summary(&costs.0, costs.1));
                    eprintln!(
                        "error: {}: sweep stopped: {stop:?} (rows so far in {}{}{})",
                        job.scene.file,
                        csv.display(),
                        picture(),
                        stopped_state.map_or_else(String::new, |p| format!(
                            ", the state it stopped in: {}",
                            p.display()
                        ))
                    );
                    if let Some(built_at) = in_ramp {
                        eprintln!(
                            "note: it stopped before --from {from}, in the ramp from phi = {built_at} (the scene's physics.phi, where its foam is built: {}); no row was written",
                            sweep_cmd::RAMP
                        );
                    }
                    if let Some(note) = sweep_cmd::first_solve_note(&job, &stop) {
                        eprintln!("{note}");
                    }
                    if let Some((phi, pi)) = wet_limit {
                        eprintln!(
                            "note: at theta = 0 this is the wet limit: the last converged row (phi = {phi:.4}) has osmotic pressure Pi sqrt(<A>) / (2 gamma_f) = {pi:.2e}, below {:e}; the bubbles no longer press on each other and there is no unique equilibrium to follow",
                            wetfoam::harness::wet_report::WET_LIMIT_PRESSURE
                        );
                    }
                    if let Some(h) = round_off {
                        eprintln!("{}", h.note(&job));
                    }
                    ExitCode::from(EXIT_FAILED)
                }
                Err(e @ sweep_cmd::SweepError::Input(_)) => {
                    eprintln!("error: {e}");
                    ExitCode::from(EXIT_BAD_INPUT)
                }
                Err(e) => {
                    eprintln!("error: {e}");
                    ExitCode::from(EXIT_FAILED)
                }
            }
        }
        Command::Regress { bless, reason, sets, baselines, sweep_rows, known_stops } => {
            let path = baselines.unwrap_or_else(regress::default_path);
            if bless {
                let Some(reason) = reason else {
                    eprintln!(
                        "error: regress --bless needs --reason TEXT (it goes into CHANGES.md)"
                    );
                    return ExitCode::from(EXIT_BAD_INPUT);
                };
                return match regress::bless(&path, &reason) {
                    Ok(n) => {
                        eprintln!("blessed {}: {n} values changed", path.display());
                        ExitCode::from(EXIT_OK)
                    }
                    Err(e) => {
                        eprintln!("error: {e}");
                        ExitCode::from(EXIT_BAD_INPUT)
                    }
                };
            }
            let b = match regress::load(&path) {
                Ok(b) => b,
                Err(e) => {
                    eprintln!("error: {e}");
                    return ExitCode::from(EXIT_BAD_INPUT);
                }
            };
            let checks = regress::check(&b, &sets).and_then(|mut c| {
                if sweep_rows > 0 {
                    c.extend(regress::check_sweeps(sweep_rows, &sets)?);
                }
                if known_stops {
                    c.extend(regress::check_known_stops(&sets)?);
                }
                Ok(c)
            });
            match checks {
                Ok(checks) => {
                    print!("{}", regress::table(&checks));
                    let bad = checks.iter().filter(|c| !c.ok).count();
                    println!("{} quantities, {bad} regressions", checks.len());
                    ExitCode::from(if bad == 0 { EXIT_OK } else { EXIT_REGRESSION })
                }
                Err(e) => {
                    eprintln!("error: {e}");
                    ExitCode::from(EXIT_BAD_INPUT)
                }
            }
        }
        Command::Report { out, quick, only, into } => {
            let opts = report::ReportOptions { quick, only, out_dir: PathBuf::from("validation") };
            let written = match into {
                Some(into) => report::generate_into(&into, &opts),
                None => report::generate(
                    &out.unwrap_or_else(|| report::default_output(opts.only.as_deref(), quick)),
                    &opts,
                ),
            };
            match written {
                Ok(()) => ExitCode::from(EXIT_OK),
                Err(e) => {
                    eprintln!("error: {e}");
                    ExitCode::from(EXIT_FAILED)
                }
            }
        }
    }
}

/// The state file of a run: its final network, physics, provenance and solve record.
fn state_of(sc: &scene::Scene, sets: &[String], out: &run::RunOutcome) -> state::State {
    state::State {
        network: out.network.clone(),
        physics: state::Physics { theta_deg: sc.theta_deg, gamma: out.summary.gamma },
        provenance: sc.provenance(sets),
        solve: Some(state::SolveRecord::from_report(
            &out.network,
            &out.report,
            out.validity.is_valid(),
        )),
    }
}

/// An output file can be created where `path` points: its directory exists and `path` is
/// not a directory (checked before a run, so that a long solve does not end in a lost state).
fn check_output_path(path: &Path) -> Result<(), String> {
    if path.is_dir() {
        return Err("is a directory, expected a file name".into());
    }
    match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() && !dir.is_dir() => {
            Err(format!("directory {} does not exist", dir.display()))
        }
        _ => Ok(()),
    }
}
