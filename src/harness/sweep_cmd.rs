//! `wetfoam sweep SCENE --out DIR [--resume]`: a liquid-fraction sweep of a scene's foam, one
//! CSV row per step (`DIR/sweep.csv`), a progress bar with phi, events and time left, and a
//! resume point (`DIR/resume.json`, [`super::resume`]) so that a sweep killed at any point,
//! `kill -9` included, continues with `--resume` from its last finished step and writes the
//! same CSV as an uninterrupted run.
//!
//! **Writes.** Both files are rewritten whole and atomically after every step (temporary
//! file, then rename: a reader or a killed run sees the old file or the new one, never a
//! torn one). The CSV goes first, then the resume file, and the resume file records step
//! `k` (with the network after it) only once step `k + 1` has been computed, that is once
//! the sweep has gone on past `k`; when the sweep ends it records its status (`completed`
//! or `stopped`) with the last step that finished: the last row when it completed (or ran
//! out of time), the row before when a step failed, whose state goes to
//! [`STOPPED_STATE`]. So the resume file never runs ahead of the CSV, and it never marks as
//! resumable a step at which an uninterrupted run stopped. On `--resume` the
//! CSV rows after the resume point are dropped and recomputed from the saved network; a row
//! missing before it is an error, and so is a resume file of another sweep (the message names
//! the key that differs: scene key, `--set`, `--from`, `--to`, `--step`). Temporary files
//! left by killed runs are removed when a sweep starts or resumes (two sweeps writing one
//! directory at once are not supported).
//!
//! **What is identical.** The saved network is exact to the last bit and each step depends on
//! nothing else, so every column of a resumed CSV is the uninterrupted run's, bit for bit,
//! except `wall_time_s`: it is the time of the run that computed the row, continued across a
//! resume from the time recorded at the resume point (it stays increasing, but the time lost
//! between the kill and the resume is not counted and the recomputed steps are timed again).

use super::resume::{self, Resume, Status, SweepIdentity};
use super::run;
use super::scene::Scene;
use super::sweep_plot;
use crate::energy::Tensions;
use crate::io::{state, write_atomic};
use crate::math::Real;
use crate::network::Network;
use crate::solver::Termination;
use crate::sweep::{self, SweepParams, SweepRow, SweepStop};
use std::path::{Path, PathBuf};

/// The CSV file's name in the output directory.
pub const CSV_NAME: &str = "sweep.csv";
/// The state a sweep stopped in (failed solve, invalid state, topological error: the
/// network after the step of the CSV's last row) and its picture; the resume file keeps the
/// step before, the last one that finished.
pub const STOPPED_STATE: &str = "stopped-state.json";
pub const STOPPED_PICTURE: &str = "stopped-foam.svg";

/// A sweep to run: the scene, where it came from (the identity a resume must match) and the
/// output directory.
#[derive(Clone, Debug)]
pub struct SweepJob {
    /// The scene, loaded with `sets` (its `phi` is replaced by `params.phi_start`).
    pub scene: Scene,
    /// The scene file.
    pub scene_path: PathBuf,
    /// The user's `--set` overrides.
    pub sets: Vec<String>,
    pub params: SweepParams,
    pub out_dir: PathBuf,
    /// Liquid fractions at which the state and a picture are written
    /// (`DIR/state-phi0.0400.json`, `DIR/foam-phi0.0400.svg`; the row nearest to each).
    pub save_at: Vec<Real>,
    /// `--start FILE`: start from this state (a state file, or a sweep's resume file: its
    /// last finished step) instead of building the scene's foam ([`start_network`]).
    pub start: Option<PathBuf>,
    /// The liquid fraction the scene's foam is built at when that is below `--from` (the
    /// scene's `physics.phi`, [`ramp_from`]): the sweep first goes from there to `--from` in
    /// steps of `--step`, with its events, writing no rows ([`RAMP`]). `None`: the foam is
    /// built at `--from`. A resumed sweep goes on from its resume point and does not ramp;
    /// one killed in its ramp has no resume point and ramps again.
    pub ramp_from: Option<Real>,
}

/// What the ramp of a sweep whose scene builds its foam below `--from` is (see
/// [`SweepJob::ramp_from`]), for messages and the README: a foam decorated with triangular
/// borders at a liquid fraction where its shortest films are shorter than its borders can
/// have no first equilibrium to find (the paper-size scenes at the default `--from 0.03`:
/// measured, a side collapsing below `L_c` in the first solve), so those scenes build their
/// foam at `physics.phi = 0.001` and a sweep from 0.03 reaches 0.03 by sweeping there.
pub const RAMP: &str = "the foam is built at the scene's physics.phi and swept from there to \
--from in steps of --step, with its events, before the first row";

/// [`SweepJob::ramp_from`] of a sweep from `from` of a scene whose `physics.phi` is
/// `scene_phi`, with `start` (`--start`: no foam is built, no ramp).
pub fn ramp_from(scene_phi: Option<Real>, from: Real, has_start: bool) -> Option<Real> {
    scene_phi.filter(|&p| !has_start && p > 0.0 && p < from)
}

/// The most steps, the ramp's included, a `wetfoam sweep` takes on: more is refused as bad
/// input ([`sweep_step_count`]). The paper's protocol is 220 steps (0.03 to 0.25 in 0.001),
/// and a step at 1500 bubbles takes a median 2 s (REPORT.md, the paper's protocol at 15.9
/// deg), at 100 bubbles about 0.24 s: 10^6 steps is some 67 hours even at 100 bubbles, far
/// past any study here, while a mistyped `--step 1e-9` (2.2 x 10^8 steps) would otherwise
/// run for years without a word.
pub const MAX_SWEEP_STEPS: Real = 1e6;

/// How many steps of `step` a sweep from `from` to `to` takes, with its ramp from
/// `ramp_from` up to `from` ([`ramp_from`]): what [`MAX_SWEEP_STEPS`] bounds.
pub fn sweep_step_count(ramp_from: Option<Real>, from: Real, to: Real, step: Real) -> Real {
    let ramp = ramp_from.map_or(0.0, |p| ((from - p) / step).floor().max(0.0));
    ((to - from).abs() / step).round() + ramp
}

/// A note for a sweep that stopped in the first solve of a foam built from its scene (no
/// `--start`), at the liquid fraction it was decorated at: a decorated foam can find no first
/// equilibrium there. Measured: the paper-size scenes (1500 bubbles) decorated at the default
/// `--from 0.03` stop at once (15.9 deg: a side collapsing below `L_c` in the first solve, as
/// on the code of December 23), while from 0.001 they sweep to 0.25; 100 bubbles start at 0.03.
pub fn first_solve_note(job: &SweepJob, stop: &SweepStop) -> Option<String> {
    let phi = match stop {
        SweepStop::SolveFailed { phi, .. }
        | SweepStop::Invalid { phi, .. }
        | SweepStop::FilmBelowCritical { phi, .. }
        | SweepStop::Topology { phi, .. } => *phi,
        SweepStop::Completed | SweepStop::TimeLimit { .. } => return None,
    };
    let p = &job.params;
    let built_at = job.ramp_from.unwrap_or(p.phi_start);
    let at_start = (phi - built_at).abs() < 0.5 * p.step.abs() && p.start_index == 0;
    (at_start && job.start.is_none()).then(|| {
        format!(
            "note: the sweep stopped in its first solve, at the liquid fraction its foam was \
decorated at ({built_at}); a decorated foam may have no equilibrium there to find: build it \
lower (--set physics.phi=X, X below {built_at}; the paper-size scenes build theirs at 0.001; \
{RAMP}) or start from a saved state (--start)"
        )
    })
}

/// The parameters of `wetfoam sweep SCENE --from --to --step` (and `--events-at-step-end`
/// when not `locate_events`): the sweep's solver from the scene's `[sweep]` keys, the rest
/// default.
pub fn sweep_params(
    scene: &Scene,
    from: Real,
    to: Real,
    step: Real,
    locate_events: bool,
) -> SweepParams {
    SweepParams {
        phi_start: from,
        phi_end: to,
        step,
        locate_events,
        solver: scene.sweep_solver.clone(),
        event_location: scene.sweep_event_location,
        event_bisections: scene.sweep_event_bisections,
        inexact_steps: scene.sweep_inexact_steps,
        crossing_stop: scene.sweep_crossing_stop,
        ..Default::default()
    }
}

/// The network of a `--start` file and its identity: a state file (`wetfoam-state`, as
/// `--save-at` and a stopped sweep write) or a sweep's resume file (its last finished
/// step). Its contact angle must be the scene's, bit for bit.
pub fn start_network(
    path: &Path,
    scene: &Scene,
) -> Result<(Network, resume::StartIdentity), SweepError> {
    let file = path.display().to_string();
    let bytes = std::fs::read(path)
        .map_err(|e| SweepError::Input(format!("--start {file}: cannot read: {e}")))?;
    let text = String::from_utf8_lossy(&bytes);
    let is_resume = serde_json::from_str::<serde_json::Value>(&text)
        .ok()
        .and_then(|v| v.get("format").and_then(|f| f.as_str()).map(|f| f == resume::FORMAT))
        .unwrap_or(false);
    let (net, physics) = if is_resume {
        let r = Resume::from_json(&file, &text).map_err(SweepError::Input)?;
        let Some((_, net)) = r.last else {
            return Err(SweepError::Input(format!(
                "--start {file}: the sweep of this resume file finished no step"
            )));
        };
        (net, r.physics)
    } else {
        let st = state::State::from_json(&file, &text)
            .map_err(|e| SweepError::Input(format!("--start: {e}")))?;
        (st.network, st.physics)
    };
    if physics.theta_deg.to_bits() != scene.theta_deg.to_bits() {
        return Err(SweepError::Input(format!(
            "--start {file}: its contact angle is theta = {} deg, the scene {}'s is {} deg",
            physics.theta_deg, scene.file, scene.theta_deg
        )));
    }
    Ok((net, resume::StartIdentity::new(path, &bytes)))
}

/// How `run_sweep` ended.
// (One per sweep, returned once: boxing the large variant would buy nothing.)
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug, PartialEq)]
pub enum SweepEnd {
    /// The sweep ran (or went on from its resume point) and ended so.
    Ran {
        stop: SweepStop,
        /// Where the state a stopped sweep ended in was written ([`STOPPED_STATE`]).
        stopped_state: Option<PathBuf>,
        /// At theta = 0, a stop at the wet limit: the reduced osmotic pressure of the last
        /// converged row ([`super::wet_report::wet_limit`]).
        wet_limit: Option<(Real, Real)>,
        /// What this run's solves cost, by kind, and its wall time (s): [`cost_summary`].
        costs: (sweep::SolveCosts, Real),
        /// A stop at the round-off floor of the geometry: how to go on past it
        /// ([`round_off_hint`]).
        round_off: Option<RoundOffHint>,
        /// A stop in the ramp to `--from` ([`SweepJob::ramp_from`]): the liquid fraction the
        /// foam was built at. No row was written.
        in_ramp: Option<Real>,
    },
    /// `--resume` of a sweep that had already reached `--to`: nothing was done.
    AlreadyComplete { last_step: Option<usize> },
}

/// Why `run_sweep` failed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SweepError {
    /// Bad input: unreadable scene or output directory, a resume file of another sweep or
    /// a damaged one, a CSV that does not match its resume file.
    #[error("{0}")]
    Input(String),
    /// The foam could not be built, a file could not be written, or `--resume` of a sweep
    /// that stopped early.
    #[error("{0}")]
    Failed(String),
}

/// Run the sweep (or, with `resume`, go on from `DIR/resume.json`), writing `DIR/sweep.csv`
/// and `DIR/resume.json`. Without `resume` an existing sweep in `DIR` is overwritten; with it
/// and no resume file the sweep starts from its first step (a note says so).
pub fn run_sweep(job: &SweepJob, resume: bool) -> Result<SweepEnd, SweepError> {
    let out_dir = &job.out_dir;
    std::fs::create_dir_all(out_dir)
        .map_err(|e| SweepError::Input(format!("--out {}: {e}", out_dir.display())))?;
    let csv_path = out_dir.join(CSV_NAME);
    let resume_path = out_dir.join(resume::FILE_NAME);
    remove_stale_temporaries(out_dir);
    let start = match &job.start {
        Some(path) => Some(start_network(path, &job.scene)?),
        None => None,
    };
    let identity = SweepIdentity::new(
        &job.scene_path,
        &job.sets,
        &job.params,
        start.as_ref().map(|(_, id)| id.clone()),
    )
    .map_err(SweepError::Input)?;
    let physics = state::Physics::from_theta_deg(job.scene.theta_deg);
    let provenance = job.scene.provenance(&job.sets);
    let fresh = Resume {
        sweep: identity.clone(),
        status: Status::Running,
        stop: None,
        last: None,
        wall_time_s: 0.0,
        physics,
        provenance: provenance.clone(),
    };

    let saved = if resume && resume_path.exists() {
        Some(Resume::load(&resume_path).map_err(SweepError::Input)?)
    } else {
        if resume {
            eprintln!(
                "note: {}: no sweep to resume, starting from the first step",
                resume_path.display()
            );
        }
        None
    };
    // The resume point: the last finished step, its network and wall time; the CSV so far.
    let (mut prev, mut csv): (Option<(usize, Network, Real)>, CsvText) = match saved {
        None => {
            // Resume file first: a kill before the CSV is emptied leaves "nothing finished",
            // and an old CSV is then dropped on resume.
            fresh.save(&resume_path).map_err(SweepError::Failed)?;
            let csv = CsvText::default();
            csv.write(&csv_path)?;
            (None, csv)
        }
        Some(saved) => {
            let rfile = resume_path.display();
            if let Some(why) = saved.sweep.mismatch(&identity) {
                return Err(SweepError::Input(format!(
                    "{rfile}: cannot resume: not the same sweep: {why} (rerun without --resume to start over)"
                )));
            }
            match saved.status {
                Status::Running => {}
                Status::Completed => {
                    return Ok(SweepEnd::AlreadyComplete {
                        last_step: saved.last.as_ref().map(|(k, _)| *k),
                    })
                }
                Status::Stopped => {
                    let state = out_dir.join(STOPPED_STATE);
                    return Err(SweepError::Failed(format!(
                        "{rfile}: nothing to resume: after step {} the sweep stopped: {}{} (rerun without --resume to start over)",
                        saved.last.as_ref().map_or_else(|| "none".into(), |(k, _)| k.to_string()),
                        saved.stop.as_deref().unwrap_or(""),
                        if state.exists() {
                            format!("; the state it stopped in is {}", state.display())
                        } else {
                            String::new()
                        }
                    )));
                }
            }
            let last = saved.last.as_ref().map(|(k, _)| *k);
            let csv = CsvText::read_until(&csv_path, last)?;
            csv.write(&csv_path)?;
            (saved.last.map(|(k, net)| (k, net, saved.wall_time_s)), csv)
        }
    };

    // A stopped sweep's state left in DIR by an earlier run is not this run's.
    for name in [STOPPED_STATE, STOPPED_PICTURE] {
        let path = out_dir.join(name);
        if path.exists() {
            std::fs::remove_file(&path).map_err(|e| {
                SweepError::Failed(format!("{}: cannot remove: {e}", path.display()))
            })?;
        }
    }
    let save_point = |status: Status,
                      stop: Option<String>,
                      point: &Option<(usize, Network, Real)>|
     -> Result<(), SweepError> {
        Resume {
            status,
            stop,
            last: point.as_ref().map(|(k, net, _)| (*k, net.clone())),
            wall_time_s: point.as_ref().map_or(0.0, |(_, _, t)| *t),
            ..fresh.clone()
        }
        .save(&resume_path)
        .map_err(SweepError::Failed)
    };
    // The state a sweep stopped in, with its picture: where it went.
    let save_stopped = |net: &Network| -> Result<PathBuf, SweepError> {
        let path = out_dir.join(STOPPED_STATE);
        save_state(&path, &out_dir.join(STOPPED_PICTURE), net, &physics, &provenance)?;
        Ok(path)
    };
    let start_index = prev.as_ref().map_or(0, |(k, _, _)| k + 1);
    let mut offset = prev.as_ref().map_or(0.0, |(_, _, t)| *t);
    let tensions = Tensions::from_theta(job.scene.theta());
    let run_start = std::time::Instant::now();
    let mut ramp_costs = sweep::SolveCosts::default();
    let mut net = match (&prev, start) {
        (Some((_, net, _)), _) => net.clone(),
        (None, Some((net, _))) => {
            // The first row moves the state to --from in one go: far from where it is, that
            // one step can cross events a sweep would have located (a 30-bubble free cluster
            // at 0.44 moved to 0.03 stops at once, its cluster overlapping its images).
            let at = sweep::liquid_fraction(&net);
            if (at - job.params.phi_start).abs() > job.params.step.abs() {
                eprintln!(
                    "note: --start {}: its foam is at phi = {at:.4}, and the first row moves it to --from {} in one step; give --from {at:.4} to sweep from where it is",
                    job.start.as_deref().unwrap_or(Path::new("")).display(),
                    job.params.phi_start
                );
            }
            net
        }
        (None, None) => {
            let mut sc = job.scene.clone();
            sc.phi = Some(job.ramp_from.unwrap_or(job.params.phi_start));
            let mut net = run::sweep_start(&sc)
                .map_err(|e| SweepError::Failed(format!("{}: {e}", job.scene.file)))?;
            if let Some(built_at) = job.ramp_from {
                let (stop, costs) = ramp(&mut net, &tensions, &job.params, built_at)?;
                ramp_costs = costs;
                if stop != SweepStop::Completed {
                    let path = save_stopped(&net)?;
                    let why = format!("in the ramp from phi = {built_at} to --from: {stop:?}");
                    save_point(Status::Stopped, Some(why), &None)?;
                    let costs = (ramp_costs, run_start.elapsed().as_secs_f64());
                    return Ok(SweepEnd::Ran {
                        stop,
                        stopped_state: Some(path),
                        wet_limit: None,
                        costs,
                        round_off: None,
                        in_ramp: Some(built_at),
                    });
                }
                // The rows' wall time is the sweep's, the ramp included.
                offset = run_start.elapsed().as_secs_f64();
            }
            net
        }
    };
    let params = SweepParams { start_index, ..job.params.clone() };
    let n_steps = ((params.phi_end - params.phi_start) / params.step).round().max(0.0) as u64 + 1;
    let mut bar = Steps::new(n_steps, "")?;
    bar.set_position(start_index as u64);
    let mut write_err: Option<SweepError> = None;
    // The step before `prev` (where a sweep that stops at `prev` can be resumed from), and the
    // last converged, valid row.
    let mut before: Option<(usize, Network, Real)> = None;
    let mut last_good: Option<SweepRow> = None;
    // E/N of the last row (the stopped one, for a stop's [`round_off_hint`]).
    let mut last_energy = Real::NAN;
    // The curves' picture: redrawn at most every PICTURE_EVERY_S on a long run, and at its end.
    let heading = picture_heading(job);
    let mut picture_due = Every::new(sweep_plot::PICTURE_EVERY_S);
    let (stop, solve_costs) = sweep::measure_solves(|| {
        sweep::sweep(&mut net, &tensions, &params, |row, net| {
            if row.converged && row.valid {
                last_good = Some(row.clone());
            }
            last_energy = row.energy_per_bubble;
            if write_err.is_none() {
                let mut row = row.clone();
                row.wall_time_s += offset;
                let r =
                    csv.push(&csv_path, &row).and_then(|()| csv.write(&csv_path)).and_then(|()| {
                        // Step `prev` is finished for good now that the sweep has gone past it.
                        if prev.is_some() {
                            save_point(Status::Running, None, &prev)?;
                        }
                        before = prev.replace((row.step, net.clone(), row.wall_time_s));
                        Ok(())
                    });
                write_err = r.err();
            }
            if write_err.is_none() {
                if let Some(&p) =
                    job.save_at.iter().find(|&&p| (row.phi - p).abs() < 0.5 * params.step.abs())
                {
                    write_err = save_snapshot(out_dir, p, net, &physics, &provenance).err();
                }
            }
            if write_err.is_none() && picture_due.due() {
                redraw_picture(&csv_path, &heading);
            }
            bar.step(format!(
                "phi {:.4} E/N {:.6} borders {} events {}",
                row.phi,
                row.energy_per_bubble,
                row.n_borders,
                row.merges + row.splits + row.detachments
            ));
        })
    });
    bar.finish();
    let costs = (ramp_costs + solve_costs, run_start.elapsed().as_secs_f64());
    if let Some(e) = write_err {
        return Err(e);
    }
    redraw_picture(&csv_path, &heading);
    let mut stopped_state = None;
    match &stop {
        SweepStop::Completed => save_point(Status::Completed, None, &prev)?,
        // The last step finished; only the time ran out.
        s @ SweepStop::TimeLimit { .. } => {
            save_point(Status::Stopped, Some(format!("{s:?}")), &prev)?
        }
        s => {
            if let Some((_, net, _)) = &prev {
                stopped_state = Some(save_stopped(net)?);
            }
            save_point(Status::Stopped, Some(format!("{s:?}")), &before)?
        }
    }
    let wet_limit = last_good.as_ref().and_then(|r| {
        super::wet_report::wet_limit(job.scene.theta(), &stop, std::slice::from_ref(r), &net)
            .map(|pi| (r.phi, pi))
    });
    let round_off = before.as_ref().and_then(|(k, _, _)| {
        round_off_hint(&stop, last_energy, job.params.phi(*k), job.params.solver.tolerance)
    });
    Ok(SweepEnd::Ran { stop, stopped_state, wet_limit, costs, round_off, in_ramp: None })
}

/// The title of a sweep's picture: its scene and contact angle.
fn picture_heading(job: &SweepJob) -> String {
    format!("{}, theta = {} deg", job.scene.name, job.scene.theta_deg)
}

/// Redraw `DIR/sweep.svg` from the CSV so far. A picture that cannot be made loses nothing
/// (the CSV is written): a note on stderr says why, and the sweep goes on.
fn redraw_picture(csv: &Path, heading: &str) {
    if let Err(e) = sweep_plot::redraw(csv, heading) {
        eprintln!("note: the sweep's picture was not drawn: {e}");
    }
}

/// The ramp of [`SweepJob::ramp_from`]: sweep `net`, built at `built_at`, to the last
/// liquid fraction `built_at + k step` not past `params.phi_start`, with the sweep's
/// settings, writing nothing (a progress bar on stderr). The sweep's first row then solves
/// it at `phi_start`, less than a step on. Returns how the ramp ended and what its solves
/// cost (an error only if its progress bar cannot be made).
fn ramp(
    net: &mut Network,
    tensions: &Tensions,
    params: &SweepParams,
    built_at: Real,
) -> Result<(SweepStop, sweep::SolveCosts), SweepError> {
    // (The margin keeps a start on the ramp's grid, 0.001 + 29 x 0.001 for 0.03, from
    // losing its last step to round-off.)
    let steps = ((params.phi_start - built_at) / params.step + 1e-9).floor().max(0.0);
    let ramp = SweepParams {
        phi_start: built_at,
        phi_end: built_at + steps * params.step,
        start_index: 0,
        ..params.clone()
    };
    let mut bar = Steps::new(steps as u64 + 1, "ramp to --from: ")?;
    let out = sweep::measure_solves(|| {
        sweep::sweep(net, tensions, &ramp, |row, _| {
            bar.step(format!("phi {:.4} borders {}", row.phi, row.n_borders));
        })
    });
    bar.finish();
    Ok(out)
}

/// Seconds between two progress lines of a sweep whose stderr is not a terminal (a log file,
/// `nohup`); the environment variable `WETFOAM_PROGRESS_EVERY_S` sets another interval (0: a
/// line per step).
pub const PROGRESS_LINE_EVERY_S: Real = 60.0;

/// A sweep's progress on stderr: a bar on a terminal (indicatif hides it elsewhere); where
/// stderr is not a terminal, a plain line at most every [`PROGRESS_LINE_EVERY_S`] seconds, so
/// that a long run's log says how far it is.
struct Steps {
    bar: indicatif::ProgressBar,
    prefix: String,
    /// The plain lines, where stderr is not a terminal.
    plain: Option<PlainLines>,
}

/// Something done at most every so many seconds: the plain progress lines, the redrawn
/// picture.
struct Every {
    /// Seconds between two times.
    seconds: Real,
    /// The last time (the start before the first).
    last: std::time::Instant,
}

impl Every {
    fn new(seconds: Real) -> Every {
        Every { seconds, last: std::time::Instant::now() }
    }

    /// Whether it is time again (then the clock restarts).
    fn due(&mut self) -> bool {
        let now = std::time::Instant::now();
        let due = now.duration_since(self.last).as_secs_f64() >= self.seconds;
        if due {
            self.last = now;
        }
        due
    }
}

/// When a sweep's plain progress lines come.
struct PlainLines {
    every: Every,
    /// The position the sweep started from (a resumed sweep's first step), for the time left.
    from: u64,
}

impl Steps {
    /// Progress of `len` sweep steps, its line starting with `prefix`.
    fn new(len: u64, prefix: &str) -> Result<Steps, SweepError> {
        use std::io::IsTerminal;
        let template =
            format!("{prefix}{{bar:30}} {{pos}}/{{len}} steps {{msg}} [{{elapsed}} < {{eta}}]");
        let style = indicatif::ProgressStyle::with_template(&template)
            .map_err(|e| SweepError::Failed(e.to_string()))?;
        let bar = indicatif::ProgressBar::new(len).with_style(style);
        let plain = (!std::io::stderr().is_terminal()).then(|| PlainLines {
            every: Every::new(
                std::env::var("WETFOAM_PROGRESS_EVERY_S")
                    .ok()
                    .and_then(|v| v.parse::<Real>().ok())
                    .filter(|v| *v >= 0.0)
                    .unwrap_or(PROGRESS_LINE_EVERY_S),
            ),
            from: 0,
        });
        Ok(Steps { bar, prefix: prefix.to_string(), plain })
    }

    fn set_position(&mut self, pos: u64) {
        self.bar.set_position(pos);
        if let Some(p) = &mut self.plain {
            p.from = pos;
        }
    }

    /// A step done: `msg` says where the sweep is.
    fn step(&mut self, msg: String) {
        self.bar.set_message(msg.clone());
        self.bar.inc(1);
        let Some(p) = &mut self.plain else { return };
        if !p.every.due() {
            return;
        }
        let (pos, len) = (self.bar.position(), self.bar.length().unwrap_or(0));
        let elapsed = self.bar.elapsed().as_secs_f64();
        let left = match pos.saturating_sub(p.from) {
            0 => String::new(),
            done => format!(
                ", about {:.0} s left",
                elapsed / done as Real * len.saturating_sub(pos) as Real
            ),
        };
        eprintln!("{}step {pos}/{len}: {msg}, {elapsed:.0} s{left}", self.prefix);
    }

    fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

/// How to go on past a step whose whole-foam solve stopped at the round-off floor of the
/// geometry (`Termination::RoundOffFloor`): from the resume file (the last finished step,
/// at `from`), that one step with the force tolerance loosened to `tolerance`, then on with
/// the scene's. Measured: the 1500-bubble sweep at 2.56 deg stopped so at phi = 0.18443 (residual
/// 2.12e-10, 1.23e-10 E/N against the tolerance 1e-10 E/N, floor 2.13e-11), deterministically;
/// the step went through at 2.5e-10.
#[derive(Clone, Debug, PartialEq)]
pub struct RoundOffHint {
    /// The liquid fraction of the resume file's step.
    pub from: Real,
    /// The stopped solve's force residual relative to `E / N` (the scale of the tolerance).
    pub relative_residual: Real,
    /// A tolerance that takes the step: twice the relative residual, rounded up to two digits.
    pub tolerance: Real,
}

/// The [`RoundOffHint`] of a sweep that stopped with `stop` in a state of energy per bubble
/// `energy_per_bubble`, the last finished step being at `from`, its tolerance `tolerance`;
/// `None` unless the stop is a solve that ended at the round-off floor above the tolerance.
pub fn round_off_hint(
    stop: &SweepStop,
    energy_per_bubble: Real,
    from: Real,
    tolerance: Real,
) -> Option<RoundOffHint> {
    let SweepStop::SolveFailed { termination: Termination::RoundOffFloor { residual, .. }, .. } =
        stop
    else {
        return None;
    };
    let relative_residual = residual / energy_per_bubble.abs();
    if !(relative_residual.is_finite() && relative_residual > tolerance) {
        return None;
    }
    let tolerance = crate::sweep::round_off_tolerance(relative_residual);
    Some(RoundOffHint { from, relative_residual, tolerance })
}

impl RoundOffHint {
    /// What `wetfoam sweep` says after such a stop of `job`: why, and the two commands that go
    /// on past it (with the job's own `--set` keys, step and event mode).
    pub fn note(&self, job: &SweepJob) -> String {
        let p = &job.params;
        let next = self.from + p.step;
        let mut opts: String = job.sets.iter().map(|kv| format!(" --set {kv}")).collect();
        opts.push_str(&format!(" --step {}", p.step.abs()));
        if !p.locate_events {
            opts.push_str(" --events-at-step-end");
        }
        let scene = job.scene_path.display();
        format!(
            "note: the solve stopped at the round-off floor of the geometry (its force residual {:.3e} E/N, the tolerance {:e} E/N): the forces on its shortest chord are known no better. To go on past this step, take it alone with a looser tolerance from the last finished one, then go on with the scene's:\n  wetfoam sweep {scene}{opts} --start {dir}/resume.json --from {:.6} --to {next:.6} --set sweep.tolerance={:.1e} --out DIR2\n  wetfoam sweep {scene}{opts} --start DIR2/resume.json --from {next:.6} --to {:.6} --out DIR3",
            self.relative_residual,
            p.solver.tolerance,
            self.from,
            self.tolerance,
            p.phi_end,
            dir = job.out_dir.display(),
        )
    }
}

/// One line saying where a run's time went: each kind of solve with its count, Newton
/// iterations, seconds and milliseconds per iteration, then the run's wall time (the rest is
/// making the events, observing and writing).
pub fn cost_summary(costs: &sweep::SolveCosts, wall_s: Real) -> String {
    let kind = |name: &str, c: &sweep::SolveCost| {
        if c.iterations == 0 {
            return format!("{name} {} ({:.1} s)", c.solves, c.seconds);
        }
        format!(
            "{name} {} ({} Newton iterations, {:.1} s, {:.1} ms each)",
            c.solves,
            c.iterations,
            c.seconds,
            1e3 * c.seconds_per_iteration()
        )
    };
    format!(
        "solves of this run: {}, {}, {}; {:.1} s in all, {:.1} s of it solving",
        kind("whole-foam", &costs.whole),
        kind("bisection", &costs.bisection),
        kind("local", &costs.local),
        wall_s,
        costs.total().seconds
    )
}

/// Write the state at `phi` and its picture (see [`SweepJob::save_at`]).
fn save_snapshot(
    dir: &Path,
    phi: Real,
    net: &Network,
    physics: &state::Physics,
    provenance: &state::Provenance,
) -> Result<(), SweepError> {
    save_state(
        &dir.join(format!("state-phi{phi:.4}.json")),
        &dir.join(format!("foam-phi{phi:.4}.svg")),
        net,
        physics,
        provenance,
    )
}

/// Write the state of `net` to `json` and its picture to `svg_path`.
fn save_state(
    json: &Path,
    svg_path: &Path,
    net: &Network,
    physics: &state::Physics,
    provenance: &state::Provenance,
) -> Result<(), SweepError> {
    let st = state::State {
        network: net.clone(),
        physics: *physics,
        provenance: provenance.clone(),
        solve: None,
    };
    state::save(json, &st).map_err(|e| SweepError::Failed(e.to_string()))?;
    let picture = super::svg::foam_svg(net, &super::svg::FoamStyle::default());
    write_atomic(svg_path, picture.as_bytes())
        .map_err(|e| SweepError::Failed(format!("{}: {e}", svg_path.display())))
}

/// Remove the temporary files (`.sweep.csv.tmp.PID`, `.resume.json.tmp.PID`, see
/// [`write_atomic`]) that killed runs left in `dir`. Best effort: a file that cannot be
/// removed is left.
fn remove_stale_temporaries(dir: &Path) {
    let prefixes = [format!(".{CSV_NAME}.tmp."), format!(".{}.tmp.", resume::FILE_NAME)];
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let name = entry.file_name();
        let name = name.to_string_lossy();
        if prefixes.iter().any(|p| name.starts_with(p.as_str())) {
            let _ = std::fs::remove_file(entry.path());
        }
    }
}

/// The CSV as text: the header line and one line per row, each with its terminator, so that
/// rows read back on resume are kept byte for byte.
#[derive(Clone, Debug, Default)]
struct CsvText {
    header: Option<String>,
    rows: Vec<String>,
}

impl CsvText {
    /// The lines of `path` up to and including step `last` (none if `last` is `None`);
    /// an error if a step before it is missing or out of order.
    fn read_until(path: &Path, last: Option<usize>) -> Result<CsvText, SweepError> {
        let file = path.display();
        let Some(last) = last else {
            return Ok(CsvText::default());
        };
        let text = std::fs::read_to_string(path).map_err(|e| {
            SweepError::Input(format!("{file}: cannot read (the resume point is step {last}): {e}"))
        })?;
        let mut lines = text.split_inclusive('\n');
        let header = lines.next().unwrap_or("").to_string();
        let col = header
            .trim_end()
            .split(',')
            .position(|c| c == "step")
            .ok_or_else(|| SweepError::Input(format!("{file}: line 1: no column `step`")))?;
        let mut rows = Vec::new();
        for (n, line) in lines.enumerate() {
            let field = line.trim_end().split(',').nth(col).unwrap_or("");
            let k: usize = field.parse().map_err(|_| {
                SweepError::Input(format!(
                    "{file}: line {}: column `step` = {field:?}: expected a step index",
                    n + 2
                ))
            })?;
            if k > last {
                break;
            }
            if k != rows.len() {
                return Err(SweepError::Input(format!(
                    "{file}: line {}: step {k}, expected step {}",
                    n + 2,
                    rows.len()
                )));
            }
            rows.push(line.to_string());
        }
        if rows.len() != last + 1 {
            return Err(SweepError::Input(format!(
                "{file}: {} rows, but the resume point is step {last} (rows of steps 0 to {last} expected)",
                rows.len()
            )));
        }
        Ok(CsvText { header: Some(header), rows })
    }

    /// Append `row` (its header must be the file's).
    fn push(&mut self, path: &Path, row: &SweepRow) -> Result<(), SweepError> {
        let failed = |e: String| SweepError::Failed(format!("{}: {e}", path.display()));
        let mut w = csv::Writer::from_writer(Vec::new());
        w.serialize(row).map_err(|e| failed(e.to_string()))?;
        let bytes = w.into_inner().map_err(|e| failed(e.to_string()))?;
        let text = String::from_utf8(bytes).map_err(|e| failed(e.to_string()))?;
        let (header, line) = text.split_at(text.find('\n').map_or(text.len(), |i| i + 1));
        match &self.header {
            None => self.header = Some(header.to_string()),
            Some(h) if h == header => {}
            Some(h) if header.trim_end().starts_with(&format!("{},", h.trim_end())) => {
                // A CSV from before this wetfoam's last columns were added (they are added at
                // the end): its rows get them as NaN, "not recorded", as the report reads them.
                let added = &header.trim_end()[h.trim_end().len()..];
                let nan: String = added.matches(',').map(|_| ",NaN").collect();
                for r in &mut self.rows {
                    let body = r.trim_end_matches(['\r', '\n']).len();
                    r.insert_str(body, &nan);
                }
                self.header = Some(header.to_string());
            }
            Some(h) => {
                return Err(SweepError::Input(format!(
                    "{}: cannot resume: its columns ({}) are not this wetfoam's ({}); rerun without --resume",
                    path.display(),
                    h.trim_end(),
                    header.trim_end()
                )))
            }
        }
        self.rows.push(line.to_string());
        Ok(())
    }

    /// Write the whole file atomically.
    fn write(&self, path: &Path) -> Result<(), SweepError> {
        let mut s = self.header.clone().unwrap_or_default();
        for r in &self.rows {
            s.push_str(r);
        }
        write_atomic(path, s.as_bytes())
            .map_err(|e| SweepError::Failed(format!("{}: cannot write: {e}", path.display())))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Resuming a CSV written before the last columns were added: its rows get them as NaN
    /// and the file reads back whole; a CSV with other columns is refused, naming both.
    #[test]
    fn a_csv_without_the_last_columns_goes_on_with_them() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let reference = root.join("reference-data/sweeps-1500/voronoi-sweep-theta15.9.csv");
        let rows = super::super::sweeps_1500::read_rows(&reference).expect("reference rows");
        let dir = std::env::temp_dir().join(format!("wetfoam-csv-columns-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("scratch");
        let path = dir.join(CSV_NAME);
        let mut full = CsvText::default();
        full.push(&path, &rows[0]).expect("a first row");
        let header = full.header.clone().expect("header");
        let old_header = header.replace(",tolerance", "");
        assert_ne!(old_header, header, "tolerance is a column");
        let n_old = old_header.trim_end().split(',').count();
        let old_row: Vec<&str> = full.rows[0].trim_end().split(',').take(n_old).collect();
        let mut old = CsvText { header: Some(old_header), rows: vec![old_row.join(",") + "\n"] };
        let next = SweepRow { tolerance: 1e-10, ..rows[1].clone() };
        old.push(&path, &next).expect("goes on");
        old.write(&path).expect("written");
        let back = super::super::sweeps_1500::read_rows(&path).expect("reads back");
        assert_eq!(back.len(), 2);
        assert!(back[0].tolerance.is_nan(), "not recorded in the old row");
        assert_eq!(back[1].tolerance, 1e-10);
        assert_eq!(back[0].energy_per_bubble, rows[0].energy_per_bubble);
        let mut other = CsvText { header: Some("step,phi,foo\n".into()), rows: vec![] };
        let err = other.push(&path, &rows[1]).expect_err("other columns").to_string();
        assert!(err.contains("step,phi,foo") && err.contains("cannot resume"), "{err}");
        let _ = std::fs::remove_dir_all(dir);
    }

    #[test]
    fn round_off_hint_only_for_a_floor_stop_above_the_tolerance() {
        let stop = |residual: Real| SweepStop::SolveFailed {
            phi: 0.18443,
            termination: Termination::RoundOffFloor { residual, floor: 2.13e-11 },
        };
        // The 2.56 deg stop: 2.12e-10 / 1.72 = 1.233e-10 -> 2.466e-10 -> 2.5e-10.
        let h = round_off_hint(&stop(2.12e-10), 1.72, 0.184, 1e-10).unwrap();
        assert_eq!(h.from, 0.184);
        assert!((h.relative_residual - 2.12e-10 / 1.72).abs() < 1e-24);
        assert_eq!(h.tolerance, 2.5e-10, "the double of \"2.5e-10\" itself");
        assert_eq!(crate::sweep::round_off_tolerance(1.21e-12), 2.5e-12);
        assert_eq!(crate::sweep::round_off_tolerance(4.01e-13), 8.1e-13);
        assert!(h.tolerance > 2.0 * h.relative_residual);
        // Not for other stops, nor for a residual within the tolerance, nor without an energy.
        let other = SweepStop::SolveFailed { phi: 0.1, termination: Termination::MaxIterations };
        assert_eq!(round_off_hint(&other, 1.72, 0.184, 1e-10), None);
        assert_eq!(round_off_hint(&SweepStop::Completed, 1.72, 0.184, 1e-10), None);
        assert_eq!(round_off_hint(&stop(1e-10), 1.72, 0.184, 1e-10), None);
        assert_eq!(round_off_hint(&stop(Real::NAN), 1.72, 0.184, 1e-10), None);
        assert_eq!(round_off_hint(&stop(2.12e-10), 0.0, 0.184, 1e-10), None);
        assert_eq!(round_off_hint(&stop(2.12e-10), Real::NAN, 0.184, 1e-10), None);
    }

    /// The first-solve note: only for a stop at the decorated start of a foam built from the
    /// scene (at `--from`, or below it where the scene ramps), not one later in the sweep,
    /// nor from `--start`, nor a completed sweep.
    #[test]
    fn first_solve_note_only_at_the_decorated_start() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let scene_path = root.join("validation/scenes/voronoi-sweep-theta15.9.toml");
        let scene = super::super::scene::load(&scene_path, &[]).expect("scene");
        let params = sweep_params(&scene, 0.03, 0.25, 0.001, true);
        let job = SweepJob {
            scene,
            scene_path,
            sets: vec![],
            params,
            out_dir: PathBuf::from("unused"),
            save_at: vec![],
            start: None,
            ramp_from: None,
        };
        let failed = |phi| SweepStop::SolveFailed { phi, termination: Termination::MaxIterations };
        let note = first_solve_note(&job, &failed(0.030033)).unwrap_or_default();
        assert!(note.contains("(0.03)") && note.contains("physics.phi=X, X below 0.03"), "{note}");
        assert_eq!(first_solve_note(&job, &failed(0.031)), None, "a later step");
        assert_eq!(first_solve_note(&job, &SweepStop::Completed), None);
        let ramped = SweepJob { ramp_from: Some(0.001), ..job.clone() };
        let note = first_solve_note(&ramped, &failed(0.001)).unwrap_or_default();
        assert!(note.contains("(0.001)"), "{note}");
        assert_eq!(first_solve_note(&ramped, &failed(0.030033)), None, "after the ramp");
        let from_file = SweepJob { start: Some(PathBuf::from("state.json")), ..job };
        assert_eq!(first_solve_note(&from_file, &failed(0.030033)), None, "--start");
    }

    /// A ramp only from a scene that builds its foam below `--from`, and not from `--start`.
    #[test]
    fn a_sweep_ramps_only_from_below_its_start() {
        assert_eq!(ramp_from(Some(0.001), 0.03, false), Some(0.001));
        assert_eq!(ramp_from(Some(0.03), 0.03, false), None, "built at --from");
        assert_eq!(ramp_from(Some(0.05), 0.03, false), None, "built at --from, below the scene");
        assert_eq!(ramp_from(Some(0.001), 0.03, true), None, "--start");
        assert_eq!(ramp_from(None, 0.03, false), None, "a dry scene");
        assert_eq!(ramp_from(Some(0.0), 0.03, false), None, "phi = 0 is dry");
    }
}
