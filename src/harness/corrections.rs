//! The report's `corrections` section: one slow step of the paper-size sweep, with and
//! without second-order corrections after poor Newton steps
//! ([`crate::solver::SolverParams::corrections_after_poor_steps`]).
//!
//! The step is the 1500-bubble, 3.62 deg sweep's 0.213 -> 0.214 (4 merges and a split), from
//! its state at 0.213 in `reference-data/states/`. Without the corrections three of its
//! whole-foam solves after a merge crawl for hundreds of Newton iterations; the section runs
//! the step both ways, one after the other on one core, and judges that the corrections leave
//! the result as it was: the same events and counts, E/N within [`regress::SWEEP_ROW_RTOL`],
//! both converged and valid with every area on target. The times are measured, not judged.

use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

use super::regress;
use super::report::{e, ReportOptions, Section, Verdict};
use super::sweeps_1500::over;
use super::{scene, sweep_cmd};
use crate::math::Real;
use crate::sweep::{self, SweepRow, SweepStop};

/// The state the step starts from (under the crate root).
pub const STATE: &str = "reference-data/states/theta3.62-1500-phi0.213.json";
/// Its scene.
pub const SCENE: &str = "validation/scenes/voronoi-sweep-theta3.62.toml";
/// The step.
const FROM: Real = 0.213;
const TO: Real = 0.214;
/// Areas on target after each row's solve (the gate's bound).
const AREA_RTOL: Real = 1e-12;

/// One run of the step: its rows, how it ended and its wall time.
struct Run {
    rows: Vec<SweepRow>,
    stop: SweepStop,
    seconds: Real,
    costs: sweep::SolveCosts,
}

fn run(root: &Path, corrections_after: usize) -> Result<Run, String> {
    let sc = scene::load(&root.join(SCENE), &[]).map_err(|e| e.to_string())?;
    let (mut net, _) =
        sweep_cmd::start_network(&root.join(STATE), &sc).map_err(|e| e.to_string())?;
    let mut params = sweep_cmd::sweep_params(&sc, FROM, TO, 0.001, true);
    params.solver.corrections_after_poor_steps = corrections_after;
    let tensions = crate::energy::Tensions::from_theta(sc.theta());
    let mut rows = Vec::new();
    let t0 = Instant::now();
    let (stop, costs) = sweep::measure_solves(|| {
        sweep::sweep(&mut net, &tensions, &params, |row, _| rows.push(row.clone()))
    });
    Ok(Run { rows, stop, seconds: t0.elapsed().as_secs_f64(), costs })
}

/// What differs between the two runs' rows, or why a run is not good (empty: nothing).
fn problems(plain: &Run, corrected: &Run) -> Vec<String> {
    let mut out = Vec::new();
    for (name, r) in [("without", plain), ("with", corrected)] {
        if r.stop != SweepStop::Completed {
            out.push(format!("{name} corrections the step stops: {:?}", r.stop));
        }
        for row in &r.rows {
            if !(row.converged && row.valid) || over(row.max_area_error, AREA_RTOL) {
                out.push(format!(
                    "{name} corrections, phi {:.3}: converged {} valid {} area error {}",
                    row.phi,
                    row.converged,
                    row.valid,
                    e(row.max_area_error)
                ));
            }
        }
    }
    if plain.rows.len() != corrected.rows.len() {
        out.push(format!("{} rows against {}", plain.rows.len(), corrected.rows.len()));
    }
    for (a, b) in plain.rows.iter().zip(&corrected.rows) {
        let counts = |r: &SweepRow| [r.n_borders, r.merges, r.splits, r.detachments, r.holds];
        if counts(a) != counts(b) {
            out.push(format!(
                "phi {:.3}: borders, merges, splits, detachments, holds {:?} against {:?}",
                a.phi,
                counts(a),
                counts(b)
            ));
        }
        let rel = (a.energy_per_bubble / b.energy_per_bubble - 1.0).abs();
        if over(rel, regress::SWEEP_ROW_RTOL) {
            out.push(format!("phi {:.3}: E/N differs by {} (relative)", a.phi, e(rel)));
        }
    }
    out
}

/// The section (`--quick` skips the runs: about 110 s).
pub fn section(opts: &ReportOptions) -> Section {
    section_at(opts, Path::new(env!("CARGO_MANIFEST_DIR")))
}

fn section_at(opts: &ReportOptions, root: &Path) -> Section {
    let t0 = Instant::now();
    let mut body = format!(
        "One slow step of the paper-size sweep, run twice from the same state (`{STATE}`, the \
1500-bubble sweep at theta = 3.62 deg at phi = {FROM}) to {TO}, one after the other on one core: \
without second-order corrections (`--set 'sweep.corrections_after_poor_steps=\"never\"'`, \
the sweeps' default until December 23, 2026) and with them after {k} poor Newton steps (the \
default since). Without them three \
whole-foam solves after a merge crawl (the Maratos effect; README, speed). Judged: the same \
rows (events and counts equal, E/N within {}), both converged and valid with every area \
within {}. The times are one run each, measured, not judged.\n\n",
        e(regress::SWEEP_ROW_RTOL),
        e(AREA_RTOL),
        k = crate::solver::CORRECTIONS_AFTER_POOR_STEPS,
    );
    let section = |verdict, headline: String, body: String| Section {
        name: "corrections",
        title: "Second-order corrections on a slow 1500-bubble step".into(),
        verdict,
        headline,
        tolerance: format!("E/N {}, counts equal", e(regress::SWEEP_ROW_RTOL)),
        body,
        seconds: t0.elapsed().as_secs_f64(),
    };
    if opts.quick {
        body.push_str("Not run with `--quick` (about 110 s).\n");
        return section(Verdict::Info, "not run (--quick)".into(), body);
    }
    faer::set_global_parallelism(faer::Par::Seq);
    let runs = run(root, crate::solver::CORRECTIONS_NEVER)
        .and_then(|p| run(root, crate::solver::CORRECTIONS_AFTER_POOR_STEPS).map(|c| (p, c)));
    let (plain, corrected) = match runs {
        Ok(r) => r,
        Err(why) => {
            body.push_str(&format!("Could not run: {why}\n"));
            return section(Verdict::Fail, format!("not run: {why}"), body);
        }
    };
    body.push_str(
        "| corrections | rows | E/N at the end | merges / splits / holds in the step | time (s) | whole-foam solves: s (solves, Newton iterations) | bisection solves | local solves |\n|---|---|---|---|---|---|---|---|\n",
    );
    let cost = |c: &sweep::SolveCost| format!("{:.1} ({}, {})", c.seconds, c.solves, c.iterations);
    for (name, r) in [("never", &plain), ("after poor steps", &corrected)] {
        let last = r.rows.last();
        let _ = writeln!(
            body,
            "| {name} | {} | {} | {} | {:.1} | {} | {} | {} |",
            r.rows.len(),
            last.map_or("–".into(), |l| format!("{:.15}", l.energy_per_bubble)),
            last.map_or("–".into(), |l| format!("{} / {} / {}", l.merges, l.splits, l.holds)),
            r.seconds,
            cost(&r.costs.whole),
            cost(&r.costs.bisection),
            cost(&r.costs.local)
        );
    }
    let found = problems(&plain, &corrected);
    let ratio = plain.seconds / corrected.seconds;
    if found.is_empty() {
        let _ = writeln!(body, "\nThe same rows; the step {ratio:.1} times faster with them.");
        section(
            Verdict::Pass,
            format!(
                "same rows; {:.1} s against {:.1} s ({ratio:.1}x)",
                corrected.seconds, plain.seconds
            ),
            body,
        )
    } else {
        body.push('\n');
        for p in &found {
            let _ = writeln!(body, "* {p}");
        }
        section(Verdict::Fail, found[0].clone(), body)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The reference sweep's rows at 0.213 and 0.214.
    fn rows() -> Vec<SweepRow> {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let path = root.join("reference-data/sweeps-1500/voronoi-sweep-theta3.62.csv");
        let all = super::super::sweeps_1500::read_rows(&path).expect("reference CSV");
        all[213..=214].to_vec()
    }

    fn done(rows: Vec<SweepRow>) -> Run {
        Run { rows, stop: SweepStop::Completed, seconds: 1.0, costs: Default::default() }
    }

    #[test]
    fn each_difference_is_named() {
        let a = done(rows());
        assert!(problems(&a, &done(rows())).is_empty());
        let mut other = rows();
        other[1].merges += 1;
        assert!(problems(&a, &done(other))[0].contains("merges"));
        let mut other = rows();
        other[1].energy_per_bubble *= 1.0 + 1e-8;
        assert!(problems(&a, &done(other))[0].contains("E/N"));
        let mut other = rows();
        other[1].energy_per_bubble = Real::NAN;
        assert!(problems(&a, &done(other))[0].contains("E/N"));
        let mut other = rows();
        other[1].max_area_error = 1e-9;
        assert!(problems(&a, &done(other))[0].contains("area error"));
        let mut other = rows();
        other[0].converged = false;
        assert!(problems(&a, &done(other))[0].contains("converged false"));
        assert!(problems(&a, &done(rows()[..1].to_vec()))[0].contains("rows"));
        let stopped =
            Run { stop: SweepStop::Invalid { phi: 0.214, defects: vec![] }, ..done(rows()) };
        assert!(problems(&a, &stopped)[0].contains("stops"));
    }
}
