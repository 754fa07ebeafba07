//! The report's section on the paper's 1500-bubble sweeps (issue 4; the paper's figures 9 and
//! 10 at its size). It reads the CSVs of `reference-data/sweeps-1500/`, each written by
//! `wetfoam sweep` from the scene of the same name under `validation/scenes/`, and judges the
//! paper's trends on them. It runs no sweep: one takes 16 to 70 minutes or more
//! (`reference-data/sweeps-1500/README.md`), so a scene without its CSV is listed as not run.
//! The runs of the paper's protocol kept in [`PROTOCOL_DIR`] (0.03 -> 0.25 after a ramp from
//! 0.001) must have their reference's rows; their times are shown.

use super::report::{e, put_figure, ReportOptions, Section, Verdict};
use super::wet_report::{energy_rise, median_step_time, row_at, totals, PaperPlots, Trends};
use super::wet_report::{THETA0_ENERGY_RISE_TOL, WET_LIMIT_PRESSURE};
use super::wet_report::{TREND_FALL, TREND_FLATTEN, TREND_MIN_R2, TREND_MIN_RATE};
use super::{run, scene, svg, sweep_statements};
use crate::math::Real;
use crate::sweep::SweepRow;
use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

/// Largest relative bubble-area error accepted in a row: the gate's bound after every
/// re-solve (issue 4: `|A_i - A_i^0| <= 1e-12 A_i`).
pub const AREA_RTOL: Real = 1e-12;

/// The scenes of the paper-size sweeps: `validation/scenes/voronoi-sweep-theta*.toml`.
const SCENE_PREFIX: &str = "voronoi-sweep-theta";

/// Where the CSVs are, under the crate root.
const DATA_DIR: &str = "reference-data/sweeps-1500";

/// Where a sweep that did not finish in one session is kept, one directory per scene stem
/// (`DIR/sweep.csv` and `DIR/resume.json` of `wetfoam sweep`), to go on with `--resume`.
pub const IN_PROGRESS_DIR: &str = "reference-data/sweeps-1500/in-progress";

/// Where the paper's protocol is kept: `wetfoam sweep SCENE --out DIR` with the defaults
/// (0.03 -> 0.25, the foam built at the scene's `physics.phi = 0.001` and ramped to 0.03),
/// one `<stem>.csv` per scene that was run so, compared with the reference CSV of that scene.
pub const PROTOCOL_DIR: &str = "reference-data/sweeps-1500/paper-protocol";

/// Largest relative difference in E/N between a row of the paper's protocol and the
/// reference's row at the same phi: the ramp takes the reference's steps (one grid,
/// `0.001 + k 0.001`) from the same foam, so the two differ by round-off only (measured at
/// 15.9 deg: 3.8e-15 absolute, 2.1e-15 relative); a solver change that moved one path and
/// not the other would show far above this.
pub const PROTOCOL_ENERGY_RTOL: Real = 1e-12;

/// How the paper's protocol (`protocol`, its rows) compares with the reference sweep
/// (`reference`) of the same scene: `None` when every row of the protocol has a reference row
/// at its phi with the same borders, E/N within [`PROTOCOL_ENERGY_RTOL`], and (past the
/// first row, whose step's events the ramp made) the same events, every row converged and
/// valid; else the first difference.
pub(super) fn protocol_difference(protocol: &[SweepRow], reference: &[SweepRow]) -> Option<String> {
    if protocol.is_empty() {
        return Some("no rows".into());
    }
    for (k, r) in protocol.iter().enumerate() {
        let Some(x) = row_at(reference, r.phi) else {
            return Some(format!("no reference row at phi = {:.4}", r.phi));
        };
        let rel = (r.energy_per_bubble - x.energy_per_bubble).abs() / x.energy_per_bubble.abs();
        let events = |r: &SweepRow| [r.merges, r.splits, r.detachments, r.holds];
        let why = if !(r.converged && r.valid) {
            Some("not converged and valid".to_string())
        } else if r.n_borders != x.n_borders {
            Some(format!("{} borders against {}", r.n_borders, x.n_borders))
        } else if over(rel, PROTOCOL_ENERGY_RTOL) {
            Some(format!(
                "E/N {} against {} ({rel:.1e} relative)",
                r.energy_per_bubble, x.energy_per_bubble
            ))
        } else if k > 0 && events(r) != events(x) {
            Some(format!("events {:?} against {:?}", events(r), events(x)))
        } else {
            None
        };
        if let Some(why) = why {
            return Some(format!("at phi = {:.4}: {why}", r.phi));
        }
    }
    None
}

/// The paper's protocol runs kept in [`PROTOCOL_DIR`]: a table row each (times, and whether
/// its rows are its reference's) and whether all pass; empty when none is kept.
fn protocol_table(root: &Path, refs: &[Reference]) -> (String, bool) {
    let mut out = String::new();
    let mut ok = true;
    for r in refs {
        let path = root.join(PROTOCOL_DIR).join(format!("{}.csv", r.stem));
        if !path.exists() {
            continue;
        }
        let th = r.theta_deg;
        let verdict = match (read_rows(&path), &r.rows) {
            (Ok(rows), Ok(Some(reference))) => {
                let diff = protocol_difference(&rows, reference);
                ok &= diff.is_none();
                let (first, last) = (rows.first(), rows.last());
                let longest = rows
                    .windows(2)
                    .map(|w| w[1].wall_time_s - w[0].wall_time_s)
                    .fold(Real::NAN, Real::max);
                let t = |x: Option<&SweepRow>| x.map_or(Real::NAN, |x| x.wall_time_s);
                let _ = writeln!(
                    out,
                    "| {th:.2} | {} | {:.3} -> {:.3} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {} |",
                    rows.len(),
                    first.map_or(Real::NAN, |x| x.phi),
                    last.map_or(Real::NAN, |x| x.phi),
                    t(first),
                    t(last) - t(first),
                    t(last),
                    median_step_time(&rows),
                    longest,
                    diff.map_or("yes".to_string(), |d| format!("**no**: {d}"))
                );
                continue;
            }
            (Err(e), _) => e,
            (Ok(_), Ok(None)) => "no reference CSV to compare with".to_string(),
            (Ok(_), Err(e)) => e.clone(),
        };
        ok = false;
        let _ = writeln!(out, "| {th:.2} | {verdict} | | | | | | | |");
    }
    if out.is_empty() {
        return (out, ok);
    }
    let head = format!(
        "\n**The paper's protocol** as the issue gives it, 0.03 -> 0.25 in steps of 0.001: \
`wetfoam sweep validation/scenes/<name>.toml --out DIR` with the defaults, kept in \
`{PROTOCOL_DIR}/` (its README gives the code and the machine). The foam is built at the scene's \
`physics.phi = 0.001` and swept to 0.03 before the first row (the ramp: a foam decorated at 0.03 \
has no first equilibrium at this size), so its rows must be the reference's from 0.03 on: the \
same borders in every row, E/N within {PROTOCOL_ENERGY_RTOL:e} relative, the same events past \
the first row (whose step's events the ramp made). Times are the run's own (`wall_time_s`), \
one run, not judged.\n\n| theta (deg) | rows | phi | ramp and first row (s) | 0.03 -> end (s) \
| in all (s) | a step's median (s) | longest step (s) | the reference's rows |\n\
|---|---|---|---|---|---|---|---|---|\n"
    );
    (head + &out, ok)
}

/// One scene's reference sweep.
pub(super) struct Reference {
    /// The scene's file stem, also the CSV's.
    pub(super) stem: String,
    pub(super) scene_path: std::path::PathBuf,
    pub(super) theta_deg: Real,
    gamma: Real,
    /// The foam's polydispersity `p` and mean bubble area (of its targets, fixed along the
    /// sweep).
    p: Real,
    mean_area: Real,
    /// The CSV's rows; `None` when the scene has no CSV (not run); an error names the file
    /// and the line.
    pub(super) rows: Result<Option<Vec<SweepRow>>, String>,
    /// The rows of an unfinished run kept in [`IN_PROGRESS_DIR`], if any.
    in_progress: Option<Result<Vec<SweepRow>, String>>,
    /// The `--set` options with which this program goes on with that run (`--resume`), or
    /// why it could not.
    resume: Result<Vec<String>, String>,
    /// Why that run stopped, if its resume file says it stopped (a solve that failed, an
    /// invalid state): it is shown as stopped, not as in progress, and not judged.
    stopped: Option<String>,
}

/// The `--set` options with which `wetfoam sweep SCENE --from 0.001 --to 0.25 --resume` (the
/// command of the in-progress README) goes on from the resume file `path` (`saved`, as read):
/// none, or those that restore the settings it started with
/// ([`super::resume::BEFORE_CORRECTIONS`], [`super::resume::BISECTED`]); else why it would
/// refuse the file.
fn resume_sets(
    scene_path: &Path,
    path: &Path,
    saved: &Result<super::resume::Resume, String>,
) -> Result<Vec<String>, String> {
    let saved = saved.as_ref().map_err(Clone::clone)?;
    let identity = |sets: &[String]| -> Result<super::resume::SweepIdentity, String> {
        let sc = scene::load(scene_path, sets).map_err(|e| e.to_string())?;
        let params = super::sweep_cmd::sweep_params(&sc, 0.001, 0.25, 0.001, true);
        super::resume::SweepIdentity::new(scene_path, sets, &params, None)
    };
    let refused = |why: String| format!("{}: {why}", path.display());
    let now = identity(&[]).map_err(refused)?;
    let Some(why) = saved.sweep.mismatch(&now) else {
        return Ok(Vec::new());
    };
    // The settings it started with, where they are what differs.
    let sets: Vec<String> =
        saved.sweep.restoring_sets(&now).into_iter().map(str::to_string).collect();
    match identity(&sets) {
        Ok(again) if !sets.is_empty() && saved.sweep.mismatch(&again).is_none() => Ok(sets),
        _ => Err(refused(why)),
    }
}

/// Read a sweep CSV (`wetfoam sweep`'s `sweep.csv`).
pub fn read_rows(path: &Path) -> Result<Vec<SweepRow>, String> {
    let mut rdr = csv::Reader::from_path(path).map_err(|e| format!("{}: {e}", path.display()))?;
    rdr.deserialize()
        .enumerate()
        .map(|(k, r)| r.map_err(|e| format!("{}: row {}: {e}", path.display(), k + 1)))
        .collect()
}

/// The paper-size scenes (sorted by contact angle) with their CSVs under `root`.
pub(super) fn references(root: &Path) -> Result<Vec<Reference>, String> {
    let dir = root.join("validation/scenes");
    let entries = std::fs::read_dir(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let mut out = Vec::new();
    for entry in entries {
        let path = entry.map_err(|e| format!("{}: {e}", dir.display()))?.path();
        let Some(stem) = path.file_stem().and_then(|s| s.to_str()).map(str::to_string) else {
            continue;
        };
        if !stem.starts_with(SCENE_PREFIX) || path.extension().is_none_or(|x| x != "toml") {
            continue;
        }
        let sc = scene::load(&path, &[]).map_err(|e| e.to_string())?;
        let dry = run::voronoi_start(&sc)?;
        let p = crate::observe::foam_polydispersity(&dry);
        let targets = crate::observe::bubble_targets(&dry);
        let mean_area = targets.iter().sum::<Real>() / targets.len().max(1) as Real;
        let csv = root.join(DATA_DIR).join(format!("{stem}.csv"));
        let rows = if csv.exists() { read_rows(&csv).map(Some) } else { Ok(None) };
        let partial = root.join(IN_PROGRESS_DIR).join(&stem).join("sweep.csv");
        let in_progress = partial.exists().then(|| read_rows(&partial));
        let resume_file = partial.with_file_name(super::resume::FILE_NAME);
        let saved = in_progress.as_ref().map(|_| super::resume::Resume::load(&resume_file));
        let resume = saved.as_ref().map_or(Ok(Vec::new()), |r| resume_sets(&path, &resume_file, r));
        let stopped = saved
            .and_then(Result::ok)
            .filter(|r| r.status == super::resume::Status::Stopped)
            .map(|r| r.stop.unwrap_or_default());
        let (theta_deg, gamma) = (sc.theta_deg, sc.gamma());
        let scene_path = path;
        out.push(Reference {
            stem,
            scene_path,
            theta_deg,
            gamma,
            p,
            mean_area,
            rows,
            in_progress,
            resume,
            stopped,
        });
    }
    out.sort_by(|a, b| a.theta_deg.total_cmp(&b.theta_deg));
    Ok(out)
}

/// `x` is above `bound` or NaN (a NaN error fails a check, where `Real::max` or a negated
/// comparison would let it pass unseen).
pub(super) fn over(x: Real, bound: Real) -> bool {
    x.is_nan() || x > bound
}

/// What one sweep's checks found: the defects, empty when it passes. `mean_area` is the
/// foam's mean bubble area (for the reduced osmotic pressure of a theta = 0 sweep's end).
///
/// At a finite angle a sweep must reach 0.25 and show the paper's trends. At theta = 0, which
/// the paper does not run, the report's 100-bubble rules apply instead
/// (`wet_report::disordered`): the bubbles do not adhere, so E/N never rises (by at most
/// [`THETA0_ENERGY_RISE_TOL`]), and the sweep may end early only at its wet limit, where the
/// reduced osmotic pressure of its last row is below [`WET_LIMIT_PRESSURE`].
fn defects(rows: &[SweepRow], theta_deg: Real, mean_area: Real, tr: &Trends) -> Vec<String> {
    let mut d = Vec::new();
    let bad = rows.iter().filter(|r| !(r.converged && r.valid)).count();
    if bad > 0 {
        d.push(format!("{bad} rows not converged or not valid"));
    }
    if let Some(r) = rows.iter().find(|r| over(r.max_area_error, AREA_RTOL)) {
        d.push(format!(
            "area error {:.1e} > {AREA_RTOL:e} at phi = {:.3}",
            r.max_area_error, r.phi
        ));
    }
    let Some(last) = rows.last() else {
        d.push("no rows".into());
        return d;
    };
    let short = last.phi.is_nan() || last.phi < 0.25 - 1e-9;
    if theta_deg == 0.0 {
        let pi = last.osmotic_pressure * mean_area.sqrt();
        if short && over(pi, WET_LIMIT_PRESSURE) {
            d.push(format!(
                "stops at phi = {:.3} with Pi sqrt(<A>) = {pi:.1e}, above the wet limit's {WET_LIMIT_PRESSURE:e}",
                last.phi
            ));
        }
        let rise = energy_rise(rows);
        if over(rise, THETA0_ENERGY_RISE_TOL) {
            d.push(format!("E/N rises by {rise:.1e} > {THETA0_ENERGY_RISE_TOL:e}"));
        }
        return d;
    }
    if short {
        d.push(format!("stops at phi = {:.3}, before 0.25", last.phi));
    }
    if !tr.grows_exponentially() {
        d.push(format!("A_pb^max: rate {:.2}, r^2 {:.3}", tr.rate, tr.r2));
    }
    if !tr.energy_falls_and_flattens() {
        d.push(format!(
            "E/N slopes {:.4} then {:.4} (must fall and flatten)",
            tr.early_slope, tr.late_slope
        ));
    }
    d
}

/// The paper's 1500-bubble sweeps from `reference-data/sweeps-1500/`: their rows' health, the
/// paper's trends (section 5) on each, the angle ordering of `<A_pb>/<A_pb>_pred`, and the
/// paper's figures 9 and 10 drawn from them.
pub fn section(opts: &ReportOptions) -> Section {
    section_at(opts, Path::new(env!("CARGO_MANIFEST_DIR")))
}

fn section_at(opts: &ReportOptions, root: &Path) -> Section {
    let t0 = Instant::now();
    let fail = |body: String, why: String| Section {
        name: "sweeps-1500",
        title: "The paper's 1500-bubble sweeps".into(),
        verdict: Verdict::Fail,
        headline: why,
        tolerance: String::new(),
        body,
        seconds: t0.elapsed().as_secs_f64(),
    };
    let refs = match references(root) {
        Ok(r) => r,
        Err(e) => return fail(format!("Could not read the scenes: {e}\n"), e),
    };
    let mut body = String::new();
    let _ = writeln!(
        body,
        "The paper's disordered sweeps at its size: the 1500-bubble Poisson-Voronoi foam (seed 1, \
relaxed dry, decorated at phi = 0.001) swept 0.001 -> 0.25 in steps of 0.001 with its wet \
topological changes, one CSV per contact angle in `{DATA_DIR}/` as `wetfoam sweep` wrote it from \
`validation/scenes/<name>.toml` (the README there gives each file's code and run). This section \
reads those files and runs nothing: a sweep takes 16 to 70 minutes or more. Every row must be \
converged and valid with bubble areas within {AREA_RTOL:e} of their targets, and each sweep must \
show the paper's trends (section 5) with the gate's bounds: `A_pb^max / <A_pb>_pred` grows \
roughly exponentially over phi >= 0.03 (rate at least {TREND_MIN_RATE}, r^2 at least \
{TREND_MIN_R2}), E/N falls (slope at most -{TREND_FALL} over 0.03-0.08) and flattens (at most \
{TREND_FLATTEN} of that over the last 0.05), and `<A_pb> / <A_pb>_pred` at the end is larger at \
every smaller angle (\"the average Plateau border area rises more quickly at lower contact \
angles\").\n\n| theta (deg) | gamma | scene | rows | last phi | largest area error | merges | \
splits | detachments | holds | borders at 0.03 -> end | E/N at 0.03 -> end | run (s) |\n\
|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    let mut trends = String::from(
        "\n**Trends** (fitted over 0.03 <= phi <= the last row; the late slope over its last \
0.05):\n\n| theta (deg) | growth rate b of A_pb^max/pred ~ e^(b phi) | r^2 | <A_pb>/pred at \
the end | dE/dphi over 0.03-0.08 | dE/dphi at the end | checks |\n|---|---|---|---|---|---|---|\n",
    );
    let mut plots = PaperPlots::new([
        "Largest Plateau border over the predicted mean, 1500 bubbles",
        "Mean Plateau border over the predicted mean, 1500 bubbles",
        "Energy per bubble rescaled by (1+p), 1500 bubbles",
    ]);
    let mut borders = svg::Plot::new("Number of Plateau borders, 1500 bubbles")
        .x_label("liquid fraction phi")
        .y_label("N_pb")
        .legend(svg::Legend::TopRight);
    let mut ok = true;
    let mut not_run = Vec::new();
    let mut unfinished = Vec::new();
    let mut stopped = Vec::new();
    // (theta, <A_pb>/pred at the end) of the sweeps that reached 0.25.
    let mut ends: Vec<(Real, Real)> = Vec::new();
    // (theta, converged rows, mean bubble area) of the same sweeps, for the statements along
    // them (`sweep_statements`).
    let mut completed: Vec<(Real, Vec<SweepRow>, Real)> = Vec::new();
    let mut read = Vec::new();
    for r in &refs {
        let th = r.theta_deg;
        let rows = match &r.rows {
            Ok(Some(rows)) if !rows.is_empty() => rows,
            Ok(_) => {
                match (&r.in_progress, &r.stopped) {
                    (Some(p), Some(_)) => {
                        stopped.push(match p.as_ref().ok().and_then(|p| p.last()) {
                            Some(l) => format!("theta = {th:.2} deg at phi = {:.5}", l.phi),
                            None => format!("theta = {th:.2} deg"),
                        })
                    }
                    (Some(_), None) => unfinished.push(format!("theta = {th:.2} deg")),
                    (None, _) => not_run.push(format!("theta = {th:.2} deg")),
                }
                // An unfinished run is shown, not judged; but one this program cannot go
                // on with fails the section.
                if let Err(why) = &r.resume {
                    ok = false;
                    let _ = writeln!(
                        body,
                        "| {th:.2} | {:.4} | `{}` | in progress, but not resumable: {why} | | | | | | | | | |",
                        r.gamma, r.stem
                    );
                    continue;
                }
                let status = match &r.in_progress {
                    Some(Ok(p)) if r.stopped.is_some() => format!(
                        "stopped: {} rows to phi = {:.5} in {:.0} s, {} (`{IN_PROGRESS_DIR}/{}/`, see its README)",
                        p.len(),
                        p.last().map_or(Real::NAN, |l| l.phi),
                        p.last().map_or(Real::NAN, |l| l.wall_time_s),
                        r.stopped.as_deref().unwrap_or_default(),
                        r.stem
                    ),
                    Some(Ok(p)) => p.last().map_or("not run".into(), |l| {
                        let sets: String = r
                            .resume
                            .iter()
                            .flatten()
                            .map(|s| format!(" --set '{s}'"))
                            .collect();
                        format!(
                            "in progress: {} rows to phi = {:.3} in {:.0} s (`{IN_PROGRESS_DIR}/{}/`, \
goes on with `--resume{sets}`)",
                            p.len(),
                            l.phi,
                            l.wall_time_s,
                            r.stem
                        )
                    }),
                    Some(Err(e)) => format!("in progress, unreadable: {e}"),
                    None => "not run".into(),
                };
                let _ = writeln!(
                    body,
                    "| {th:.2} | {:.4} | `{}` | {status} | | | | | | | | | |",
                    r.gamma, r.stem
                );
                continue;
            }
            Err(e) => {
                ok = false;
                let _ = writeln!(
                    body,
                    "| {th:.2} | {:.4} | `{}` | {e} | | | | | | | | | |",
                    r.gamma, r.stem
                );
                continue;
            }
        };
        read.push(format!("{th:.2}"));
        let last = rows.last().expect("not empty");
        let [m, s, d, h] = totals(rows);
        let area = rows.iter().map(|r| r.max_area_error).fold(0.0, Real::max);
        let at03 = row_at(rows, 0.03);
        let _ = writeln!(
            body,
            "| {th:.2} | {:.4} | `{}` | {} | {:.3} | {} | {m} | {s} | {d} | {h} | {} -> {} | {} -> {:.6} | {:.0} |",
            r.gamma,
            r.stem,
            rows.len(),
            last.phi,
            e(area),
            at03.map_or("–".into(), |r| r.n_borders.to_string()),
            last.n_borders,
            at03.map_or("–".into(), |r| format!("{:.6}", r.energy_per_bubble)),
            last.energy_per_bubble,
            last.wall_time_s
        );
        let good: Vec<SweepRow> = rows.iter().filter(|r| r.converged && r.valid).cloned().collect();
        let tr = Trends::of(&good, (last.phi - 0.05, last.phi));
        let found = defects(rows, th, r.mean_area, &tr);
        ok &= found.is_empty();
        let _ = writeln!(
            trends,
            "| {th:.2} | {:.2} | {:.3} | {:.3} | {:.4} | {:.4} | {} |",
            tr.rate,
            tr.r2,
            tr.mean,
            tr.early_slope,
            tr.late_slope,
            if found.is_empty() { "pass".to_string() } else { format!("**{}**", found.join("; ")) }
        );
        let label = format!("theta {th:.2}");
        plots = plots.add(&label, &good, r.p);
        let n_pb = good.iter().map(|r| (r.phi, r.n_borders as Real)).collect();
        borders = borders.series(svg::Series::line(label, n_pb));
        if last.phi >= 0.25 - 1e-9 {
            ends.push((th, tr.mean));
            completed.push((th, good, r.mean_area));
        }
    }
    body.push_str(&trends);
    let (protocol, protocol_ok) = protocol_table(root, &refs);
    body.push_str(&protocol);
    ok &= protocol_ok;
    // The paper's ordering: the mean border rises faster at the smaller angle.
    let ordered = ends.windows(2).all(|w| w[0].1 > w[1].1);
    ok &= ordered;
    let order =
        ends.iter().map(|(t, m)| format!("{m:.3} at {t:.2}")).collect::<Vec<_>>().join(", ");
    let _ = writeln!(
        body,
        "\n*Angle ordering* of `<A_pb>/<A_pb>_pred` at phi = 0.25 (smaller angle first): {order}: {}.",
        if ordered { "larger at every smaller angle, as in the paper" } else { "**not ordered by angle**" }
    );
    let along: Vec<sweep_statements::Sweep<'_>> = completed
        .iter()
        .map(|(t, rows, a)| sweep_statements::Sweep { theta_deg: *t, rows, mean_area: *a })
        .collect();
    let (statements, pressure) = sweep_statements::statements(&along);
    body.push_str(&statements);
    if !not_run.is_empty() {
        let _ = writeln!(
            body,
            "\n*Not run* at this size: {} (their scenes are there; the README's \
speed section says why they are not).",
            not_run.join(", ")
        );
    }
    if !unfinished.is_empty() {
        let _ = writeln!(
            body,
            "\n*In progress*: {}, kept in `{IN_PROGRESS_DIR}/` to go on with \
`wetfoam sweep SCENE --from 0.001 --to 0.25 --out DIR --resume` (its README); shown, not judged.",
            unfinished.join(", ")
        );
    }
    if !stopped.is_empty() {
        let _ = writeln!(
            body,
            "\n*Stopped*: {}: the sweep stopped before 0.25 (why, in the table), its rows \
and resume file kept in `{IN_PROGRESS_DIR}/`, whose README says what was tried past the stop; \
shown, not judged, and not a reference until it runs to 0.25.",
            stopped.join(", ")
        );
    }
    let put = |name: &str, caption: &str, text: String, body: &mut String| {
        body.push('\n');
        put_figure(&opts.out_dir, name, caption, &text, body);
    };
    if !read.is_empty() {
        put(
            "fig9-1500-pb-growth.svg",
            "Largest border area over the predicted mean, log axis, 1500 bubbles (paper figure 9)",
            plots.growth.to_svg(760.0, 480.0),
            &mut body,
        );
        put(
            "fig9-1500-inset-mean.svg",
            "Mean border area over the predicted mean, 1500 bubbles (paper figure 9, inset)",
            plots.mean.to_svg(760.0, 420.0),
            &mut body,
        );
        let p = refs.first().map_or(Real::NAN, |r| r.p);
        put(
            "fig10-1500-energy.svg",
            &format!("Energy per bubble times (1+p) against phi, 1500 bubbles (paper figure 10; one foam, p = {p:.4})"),
            plots.energy.to_svg(760.0, 480.0),
            &mut body,
        );
        if let Some(plot) = pressure {
            let phi0: Vec<String> = completed
                .iter()
                .map(|(t, _, _)| format!("{:.3}", super::theory::phi0(t.to_radians())))
                .collect();
            put(
                "fig-1500-osmotic-pressure.svg",
                &format!(
                    "Reduced osmotic pressure against phi, 1500 bubbles (the hexagonal foam's is \
zero at phi0(theta): {} at these angles)",
                    phi0.join(", ")
                ),
                plot.to_svg(760.0, 420.0),
                &mut body,
            );
        }
        put(
            "fig-1500-borders.svg",
            "Number of Plateau borders against phi, 1500 bubbles (3000 three-sided borders before any merge)",
            borders.to_svg(760.0, 420.0),
            &mut body,
        );
    }
    Section {
        name: "sweeps-1500",
        title: "The paper's 1500-bubble sweeps".into(),
        verdict: if ok { Verdict::Pass } else { Verdict::Fail },
        headline: format!(
            "{} of {} sweeps read (theta = {} deg): {}{}",
            read.len(),
            refs.len(),
            read.join(", "),
            if ok { "rows and trends as the paper's" } else { "see the table" },
            [("stopped", &stopped), ("in progress", &unfinished), ("not run", &not_run)]
                .iter()
                .filter(|(_, v)| !v.is_empty())
                .map(|(k, v)| format!("; {k} (not judged): {}", v.join(", ")))
                .collect::<String>(),
        ),
        tolerance: format!(
            "area {AREA_RTOL:e}; rate >= {TREND_MIN_RATE}, r^2 >= {TREND_MIN_R2}; E/N slope <= -{TREND_FALL}, then <= {TREND_FLATTEN} of it"
        ),
        body,
        seconds: t0.elapsed().as_secs_f64(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn root() -> &'static Path {
        Path::new(env!("CARGO_MANIFEST_DIR"))
    }

    fn scratch(name: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("wetfoam-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        dir
    }

    fn reference_rows(stem: &str) -> Vec<SweepRow> {
        read_rows(&root().join(DATA_DIR).join(format!("{stem}.csv"))).expect("reference CSV")
    }

    /// The repository's reference sweeps pass the section's checks; the section writes its
    /// figures and lists the scenes that have no CSV.
    #[test]
    fn the_reference_sweeps_pass() {
        let out = scratch("sweeps-1500");
        let opts = ReportOptions { quick: false, only: None, out_dir: out.clone() };
        let s = section_at(&opts, root());
        assert_eq!(s.verdict, Verdict::Pass, "{}\n{}", s.headline, s.body);
        assert!(s.body.contains("| 6.26 | 0.5030 | `voronoi-sweep-theta6.26` | 250 | 0.250 |"));
        // A run kept in progress is listed as such, with its directory ...
        let dirs = std::fs::read_dir(root().join(IN_PROGRESS_DIR)).into_iter().flatten();
        for d in dirs.flatten().filter(|d| d.path().join("sweep.csv").exists()) {
            let stem = d.file_name().to_string_lossy().to_string();
            let line =
                s.body.lines().find(|l| l.contains(&format!("`{stem}`"))).unwrap_or_default();
            // ... or, when its resume file says it stopped, as stopped, with why.
            let saved = super::super::resume::Resume::load(&d.path().join("resume.json"));
            match saved.expect("resume file").stop {
                Some(why) => {
                    assert!(line.contains("stopped: ") && line.contains(&why), "{stem}: {line}")
                }
                None => assert!(line.contains("in progress: "), "{stem}: {line}"),
            }
        }
        let figures = [
            "fig9-1500-pb-growth.svg",
            "fig9-1500-inset-mean.svg",
            "fig10-1500-energy.svg",
            "fig-1500-borders.svg",
            "fig-1500-osmotic-pressure.svg",
        ];
        for f in figures {
            assert!(out.join("figures").join(f).exists(), "{f}");
        }
        let _ = std::fs::remove_dir_all(out);
    }

    /// A kept run that this program would not resume is named with the reason; one it would
    /// resume is not.
    #[test]
    fn an_unresumable_run_is_named() {
        use super::super::resume::{Resume, Status, SweepIdentity};
        let scene_path = root().join("validation/scenes/voronoi-sweep-theta2.56.toml");
        let sc = scene::load(&scene_path, &[]).expect("scene");
        let out = scratch("resumable");
        let save = |to: Real| {
            let params = super::super::sweep_cmd::sweep_params(&sc, 0.001, to, 0.001, true);
            let sweep = SweepIdentity::new(&scene_path, &[], &params, None).expect("identity");
            let r = Resume {
                sweep,
                status: Status::Running,
                stop: None,
                last: None,
                wall_time_s: 0.0,
                physics: crate::io::state::Physics::from_theta_deg(sc.theta_deg),
                provenance: Default::default(),
            };
            let path = out.join(format!("resume-{to}.json"));
            r.save(&path).expect("saved");
            path
        };
        let sets = |p: &Path| resume_sets(&scene_path, p, &Resume::load(p));
        assert_eq!(sets(&save(0.25)), Ok(Vec::new()));
        let why = sets(&save(0.3)).err().unwrap_or_default();
        assert!(why.contains("resume-0.3.json") && why.contains("--to"), "{why}");
        let missing = sets(&out.join("none.json")).err().unwrap_or_default();
        assert!(missing.contains("none.json"), "{missing}");
        // A run started before the corrections were the default goes on with "never".
        let mut before = Resume::load(&save(0.25)).expect("read back");
        assert_eq!(before.sweep.event_location, "bisection", "bisection by default");
        let never = crate::solver::CORRECTIONS_NEVER;
        assert_ne!(sc.sweep_solver.corrections_after_poor_steps, never, "corrections by default");
        let old = crate::solver::SolverParams {
            corrections_after_poor_steps: never,
            ..super::super::sweep_cmd::sweep_params(&sc, 0.001, 0.25, 0.001, true).solver
        };
        // (As such a file has it: without the setting, which did not exist.)
        before.sweep.solver = super::super::resume::solver_identity(&old);
        assert!(!before.sweep.solver.contains("corrections_after_poor_steps"));
        let path = out.join("resume-before.json");
        before.save(&path).expect("saved");
        assert_eq!(sets(&path), Ok(vec![super::super::resume::BEFORE_CORRECTIONS.to_string()]));
        let _ = std::fs::remove_dir_all(out);
    }

    /// A CSV from before `max_force_residual` was a column reads with NaN there.
    #[test]
    fn an_older_csv_reads_without_the_force_residual() {
        let rows = reference_rows("voronoi-sweep-theta6.26");
        assert_eq!(rows.len(), 250);
        assert!(rows.iter().all(|r| r.max_force_residual.is_nan()));
        let rows = reference_rows("voronoi-sweep-theta15.9");
        assert!(rows.iter().all(|r| r.max_force_residual < 1e-9), "a recorded column");
    }

    /// A bad value names the file and the row.
    #[test]
    fn a_bad_row_names_the_file_and_the_row() {
        let dir = scratch("bad-csv");
        let src =
            std::fs::read_to_string(root().join(DATA_DIR).join("voronoi-sweep-theta15.9.csv"))
                .expect("reference CSV");
        let mut lines: Vec<String> = src.lines().take(4).map(str::to_string).collect();
        lines[2] = lines[2].replacen(",true,", ",maybe,", 1);
        let path = dir.join("sweep.csv");
        std::fs::write(&path, lines.join("\n")).expect("write");
        let err = read_rows(&path).expect_err("a bad bool");
        assert!(err.contains(&path.display().to_string()) && err.contains("row 2"), "{err}");
        let _ = std::fs::remove_dir_all(dir);
    }

    /// The checks can fail: an energy that rises at the end, a foam that loses area, a row
    /// not converged, and a sweep that stops early are each named.
    #[test]
    fn the_checks_name_what_fails() {
        let rows = reference_rows("voronoi-sweep-theta15.9");
        let tr = |rows: &[SweepRow]| {
            let hi = rows.last().map_or(Real::NAN, |r| r.phi);
            Trends::of(rows, (hi - 0.05, hi))
        };
        assert!(defects(&rows, 15.9, 1.0, &tr(&rows)).is_empty());
        // A late slope of +0.175 against -0.309 early (a quarter of that is 0.077).
        let mut rising = rows.clone();
        for r in rising.iter_mut().filter(|r| r.phi > 0.2) {
            r.energy_per_bubble += 0.2 * (r.phi - 0.2);
        }
        let d = defects(&rising, 15.9, 1.0, &tr(&rising));
        assert!(d.len() == 1 && d[0].contains("E/N slopes"), "{d:?}");
        let mut lost = rows.clone();
        lost[100].max_area_error = 1e-9;
        lost[101].converged = false;
        let d = defects(&lost, 15.9, 1.0, &tr(&lost));
        assert!(d.iter().any(|x| x.contains("area error 1.0e-9")), "{d:?}");
        assert!(d.iter().any(|x| x.contains("1 rows not converged")), "{d:?}");
        let short = &rows[..200];
        let d = defects(short, 15.9, 1.0, &tr(short));
        assert!(d.iter().any(|x| x.contains("before 0.25")), "{d:?}");
    }

    /// At theta = 0 a sweep may stop early at its wet limit only, and E/N may not rise; the
    /// finite-angle trends are not asked for.
    #[test]
    fn theta_0_is_judged_by_its_wet_limit_and_its_energy() {
        let mut rows: Vec<SweepRow> = reference_rows("voronoi-sweep-theta15.9")[..165].to_vec();
        for r in rows.iter_mut() {
            r.energy_per_bubble = 1.8 - 0.5 * r.phi;
        }
        let tr = Trends::of(&rows, (0.115, 0.165));
        rows.last_mut().expect("rows").osmotic_pressure = 5e-3;
        assert!(defects(&rows, 0.0, 1.0, &tr).is_empty(), "{:?}", defects(&rows, 0.0, 1.0, &tr));
        rows.last_mut().expect("rows").osmotic_pressure = 0.2;
        let d = defects(&rows, 0.0, 1.0, &tr);
        assert!(d.len() == 1 && d[0].contains("above the wet limit"), "{d:?}");
        rows.last_mut().expect("rows").osmotic_pressure = 5e-3;
        rows[100].energy_per_bubble = rows[99].energy_per_bubble + 1e-5;
        let d = defects(&rows, 0.0, 1.0, &tr);
        assert!(d.len() == 1 && d[0].contains("E/N rises by 1.0e-5"), "{d:?}");
    }

    /// The paper's protocol passes with the reference's own rows from 0.03 (the first row's
    /// events made by the ramp) and fails, naming the row, with a border, an event or E/N
    /// beyond round-off changed; the kept 15.9 deg run is its reference's.
    #[test]
    fn the_papers_protocol_has_the_references_rows_from_0_03() {
        let reference = reference_rows("voronoi-sweep-theta15.9");
        let mut protocol: Vec<SweepRow> =
            reference.iter().filter(|r| r.phi > 0.03 - 1e-9).cloned().collect();
        protocol[0].merges = 0;
        assert_eq!(protocol_difference(&protocol, &reference), None);
        let mut moved = protocol.clone();
        moved[40].energy_per_bubble *= 1.0 + 1e-10;
        let d = protocol_difference(&moved, &reference).unwrap_or_default();
        assert!(d.contains("at phi = 0.0700") && d.contains("E/N"), "{d}");
        let mut events = protocol.clone();
        events[3].holds += 1;
        let d = protocol_difference(&events, &reference).unwrap_or_default();
        assert!(d.contains("at phi = 0.0330") && d.contains("events"), "{d}");
        let mut borders = protocol.clone();
        borders[0].n_borders += 1;
        assert!(protocol_difference(&borders, &reference).is_some_and(|d| d.contains("borders")));
        let kept = root().join(PROTOCOL_DIR).join("voronoi-sweep-theta15.9.csv");
        let kept = read_rows(&kept).expect("the kept run");
        assert_eq!(kept.len(), 221, "0.03 -> 0.25");
        assert_eq!(protocol_difference(&kept, &reference), None);
    }

    /// The paper's statements along the reference sweeps (`sweep_statements`), as measured
    /// on them (they are shown, not judged, in the report): a reference sweep made again or
    /// replaced must keep them, or this says which one it broke.
    #[test]
    fn the_references_bear_out_the_papers_statements() {
        let stems = ["2.56", "3.62", "6.26", "9.53", "15.9"];
        let rows: Vec<Vec<SweepRow>> =
            stems.iter().map(|t| reference_rows(&format!("{SCENE_PREFIX}{t}"))).collect();
        let thetas = [2.56, 3.62, 6.26, 9.53, 15.94];
        let sweeps: Vec<sweep_statements::Sweep<'_>> = rows
            .iter()
            .zip(thetas)
            .map(|(r, t)| sweep_statements::Sweep { theta_deg: t, rows: r, mean_area: 1.0 })
            .collect();
        let (text, plot) = sweep_statements::statements(&sweeps);
        assert!(plot.is_some());
        // E/N larger at every larger angle from 0.005 (measured: 246 of 250 rows).
        assert!(text.contains("holds on 246 of 250 rows, on every row from phi = 0.005"), "{text}");
        let along: Vec<_> = sweeps.iter().map(sweep_statements::Along::of).collect();
        for (a, t) in along.iter().zip(thetas) {
            let phi0 = crate::harness::theory::phi0(Real::to_radians(t));
            let from = a.pi_negative_from.expect("Pi turns negative");
            assert!(from > phi0 && a.pi_stays_negative, "theta {t}: Pi < 0 from {from}");
            assert!(a.inset_slopes.1 < a.inset_slopes.0, "theta {t}: the inset is not concave");
        }
        // Fewer merges, a larger share of the liquid in the largest border, and an earlier
        // zero of Pi at every larger angle.
        assert!(along.windows(2).all(|w| w[0].merges > w[1].merges));
        assert!(along.windows(2).all(|w| w[0].largest_share < w[1].largest_share));
        assert!(along.windows(2).all(|w| w[0].pi_negative_from > w[1].pi_negative_from));
    }
}
