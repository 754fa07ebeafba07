//! The report's section on the sample-to-sample spread of the disordered sweeps: the paper's
//! trends (section 5) rest on one sample per contact angle ("five simulations of disordered
//! foams"), and so do this project's 1500-bubble references (seed 1). Here the same sweep,
//! 0.001 -> 0.25 in steps of 0.001 with its topological changes, is made on [`SEEDS`]
//! independent foams of [`SEED_BUBBLES`] bubbles at each of the paper's five angles: the
//! spread over the seeds of each quantity that the trends compare (mean and standard
//! deviation), whether each ordering with the angle holds seed by seed, and whether the
//! paper's `(1+p)` rescaling of the energy (its figure 10, across samples of differing
//! polydispersity) narrows the spread between samples at phi > 0. Measured, not judged.

use super::report::{put_figure, ReportOptions, Section, Verdict};
use super::svg;
use super::sweep_statements::{Along, Sweep};
use super::wet_report::{row_at, span, stop_text, sweep_scene, Trends, PAPER_GAMMAS};
use crate::math::Real;
use crate::sweep::{SweepRow, SweepStop};
use std::fmt::Write as _;
use std::time::Instant;

/// Bubbles per foam: the largest size at which the 25 sweeps fit the report (measured: a
/// 200-bubble sweep 0.001 -> 0.25 takes 62 s at 6.26 deg and 203 s at 2.56 deg on one core,
/// about 500 s per seed over the five angles), twice the `wet-disordered` section's 100.
pub const SEED_BUBBLES: usize = 200;

/// The seeds of the foams (each a Poisson-Voronoi foam of its own, relaxed dry, decorated at
/// 0.001).
pub const SEEDS: [u64; 5] = [1, 2, 3, 4, 5];

/// The liquid fractions at which the `(1+p)` rescaling is tried.
pub const RESCALING_PHIS: [Real; 3] = [0.03, 0.1, 0.25];

/// The stems of the 1500-bubble references of `reference-data/sweeps-1500/`, in the order of
/// [`PAPER_GAMMAS`] (shown beside the spread, one sample each).
const REFERENCE_STEMS: [&str; 5] = ["2.56", "3.62", "6.26", "9.53", "15.9"];

/// One sweep of the study.
struct Run {
    theta_deg: Real,
    seed: u64,
    /// The foam's polydispersity.
    p: Real,
    rows: Vec<SweepRow>,
    /// Why it stopped before 0.25 (`None`: completed).
    stop: Option<String>,
    seconds: Real,
    /// Its trends (the late slope over 0.20-0.25) and what it shows along its rows.
    trends: Trends,
    along: Along,
}

impl Run {
    fn new(
        theta_deg: Real,
        seed: u64,
        p: Real,
        rows: Vec<SweepRow>,
        stop: Option<String>,
        seconds: Real,
    ) -> Run {
        let trends = Trends::of(&rows, (0.20, 0.25));
        let along = Along::of(&Sweep { theta_deg, rows: &rows, mean_area: 1.0 });
        Run { theta_deg, seed, p, rows, stop, seconds, trends, along }
    }

    fn at(&self, phi: Real) -> Option<&SweepRow> {
        row_at(&self.rows, phi)
    }
}

/// Mean and sample standard deviation (NaN for the deviation with fewer than two values).
pub fn mean_sd(v: &[Real]) -> (Real, Real) {
    let n = v.len() as Real;
    let mean = v.iter().sum::<Real>() / n;
    if v.len() < 2 {
        return (mean, Real::NAN);
    }
    let var = v.iter().map(|x| (x - mean) * (x - mean)).sum::<Real>() / (n - 1.0);
    (mean, var.sqrt())
}

fn pm(v: &[Real], digits: usize) -> String {
    if v.is_empty() {
        return "–".into();
    }
    let (m, s) = mean_sd(v);
    format!("{m:.digits$} ± {s:.digits$}")
}

/// The sweeps (in parallel): every angle of `gammas` with every seed of `seeds`, `n` bubbles.
fn runs(n: usize, gammas: &[Real], seeds: &[u64]) -> Vec<Run> {
    use rayon::prelude::*;
    let cases: Vec<(Real, u64)> =
        gammas.iter().flat_map(|&g| seeds.iter().map(move |&s| (g, s))).collect();
    cases
        .par_iter()
        .map(|&(g, seed)| {
            let theta_deg = (0.5 / g).acos().to_degrees();
            let sets = vec![
                format!("foam.n_bubbles={n}"),
                format!("foam.seed={seed}"),
                format!("physics.theta_deg={theta_deg:?}"),
            ];
            let t0 = Instant::now();
            match sweep_scene("voronoi-wet.toml", &sets, &span(0.001, 0.25, 0.001)) {
                Ok(o) => Run::new(
                    theta_deg,
                    seed,
                    crate::observe::foam_polydispersity(&o.net),
                    o.rows.into_iter().filter(|r| r.converged && r.valid).collect(),
                    (o.stop != SweepStop::Completed).then(|| stop_text(&o.stop)),
                    o.seconds,
                ),
                Err(e) => Run::new(
                    theta_deg,
                    seed,
                    Real::NAN,
                    Vec::new(),
                    Some(e),
                    t0.elapsed().as_secs_f64(),
                ),
            }
        })
        .collect()
}

/// Seed by seed, between neighbouring angles (smaller first): in how many seeds that
/// completed both does `smaller_first(small, large)` hold, of how many.
fn pairwise(
    by_angle: &[Vec<&Run>],
    seeds: &[u64],
    f: impl Fn(&Run) -> Real,
    smaller_first: impl Fn(Real, Real) -> bool,
) -> Vec<(usize, usize)> {
    by_angle
        .windows(2)
        .map(|w| {
            let mut k = (0, 0);
            for s in seeds {
                let a = w[0].iter().find(|r| r.seed == *s);
                let b = w[1].iter().find(|r| r.seed == *s);
                if let (Some(a), Some(b)) = (a, b) {
                    let (x, y) = (f(a), f(b));
                    if x.is_finite() && y.is_finite() {
                        k.1 += 1;
                        k.0 += usize::from(smaller_first(x, y));
                    }
                }
            }
            k
        })
        .collect()
}

pub fn section(opts: &ReportOptions) -> Section {
    let t0 = Instant::now();
    let (n, gammas, seeds): (usize, Vec<Real>, Vec<u64>) = if opts.quick {
        (40, vec![0.503, 0.52], SEEDS[..3].to_vec())
    } else {
        (SEED_BUBBLES, PAPER_GAMMAS.to_vec(), SEEDS.to_vec())
    };
    let all = runs(n, &gammas, &seeds);
    let mut body = String::new();
    let _ = writeln!(
        body,
        "The paper's trends rest on one sample per contact angle, and so do the 1500-bubble \
references (seed 1). Here the sweep of `wet-disordered` (0.001 -> 0.25 in steps of 0.001, \
with its topological changes) is made on {} Poisson-Voronoi foams of {n} bubbles (seeds {}; \
each relaxed dry and decorated at 0.001) at each angle: the mean ± the standard deviation \
over the seeds of what the trends compare, seed by seed whether each ordering with the angle \
holds, and whether `(1+p)` (the paper's rescaling of figure 10, across samples of differing \
polydispersity p) narrows the spread of E/N between samples. Measured, not judged; the \
1500-bubble column is the one reference sample (another size).\n",
        seeds.len(),
        seeds.iter().map(|s| s.to_string()).collect::<Vec<_>>().join(", ")
    );
    let stopped: Vec<&Run> = all.iter().filter(|r| r.stop.is_some()).collect();
    let done: Vec<&Run> = all.iter().filter(|r| r.stop.is_none()).collect();
    // Completed runs by angle, in the order of `gammas`.
    let by_angle: Vec<Vec<&Run>> = gammas
        .iter()
        .map(|&g| {
            let th = (0.5 / g).acos().to_degrees();
            done.iter().copied().filter(|r| r.theta_deg == th).collect()
        })
        .collect();
    let _ = writeln!(
        body,
        "| theta (deg) | completed | p | growth rate b of A_pb^max/pred | r^2 (lowest) | \
<A_pb>/pred at 0.25 | 1500 bubbles | E/N at 0.25 | (1+p) E/N at 0.25 | Pi < 0 from phi | \
merges | largest border's share of the liquid at 0.25 | s (all seeds) |\n\
|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    let mut growth = svg::Plot::new(format!(
        "<A_pb>/<A_pb>_pred at phi = 0.25 against theta, {n} bubbles ({} seeds) and 1500",
        seeds.len()
    ))
    .x_label("contact angle theta (deg)")
    .y_label("<A_pb> / <A_pb>_pred at phi = 0.25")
    .legend(svg::Legend::TopRight);
    let mut reference_points = Vec::new();
    for (k, runs) in by_angle.iter().enumerate() {
        let th = (0.5 / gammas[k]).acos().to_degrees();
        let tr: Vec<&Trends> = runs.iter().map(|r| &r.trends).collect();
        let al: Vec<&Along> = runs.iter().map(|r| &r.along).collect();
        let end = |f: &dyn Fn(&SweepRow) -> Real| -> Vec<Real> {
            runs.iter().filter_map(|r| r.at(0.25).map(f)).collect()
        };
        let reference = PAPER_GAMMAS.iter().position(|&g| g == gammas[k]).and_then(|i| {
            let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(format!(
                "reference-data/sweeps-1500/voronoi-sweep-theta{}.csv",
                REFERENCE_STEMS[i]
            ));
            super::sweeps_1500::read_rows(&path).ok()
        });
        let reference_mean = reference
            .as_ref()
            .and_then(|rows| row_at(rows, 0.25).map(|r| r.mean_border_area / r.pred_border_area));
        if let Some(m) = reference_mean {
            reference_points.push((th, m));
        }
        let ps: Vec<Real> = runs.iter().map(|r| r.p).collect();
        let scaled: Vec<Real> = runs
            .iter()
            .filter_map(|r| r.at(0.25).map(|x| (1.0 + r.p) * x.energy_per_bubble))
            .collect();
        let _ = writeln!(
            body,
            "| {th:.2} | {} of {} | {} | {} | {:.3} | {} | {} | {} | {} | {} | {} | {} | {:.0} |",
            runs.len(),
            seeds.len(),
            pm(&ps, 4),
            pm(&tr.iter().map(|t| t.rate).collect::<Vec<_>>(), 2),
            tr.iter().map(|t| t.r2).fold(Real::INFINITY, Real::min),
            pm(&end(&|r| r.mean_border_area / r.pred_border_area), 3),
            reference_mean.map_or("–".into(), |m| format!("{m:.3}")),
            pm(&end(&|r| r.energy_per_bubble), 5),
            pm(&scaled, 5),
            pm(&al.iter().filter_map(|a| a.pi_negative_from).collect::<Vec<_>>(), 3),
            pm(&al.iter().map(|a| a.merges as Real).collect::<Vec<_>>(), 0),
            pm(&al.iter().map(|a| a.largest_share).collect::<Vec<_>>(), 3),
            all.iter().filter(|r| r.theta_deg == th).map(|r| r.seconds).sum::<Real>(),
        );
        let pts: Vec<(Real, Real)> = end(&|r| r.mean_border_area / r.pred_border_area)
            .into_iter()
            .map(|m| (th, m))
            .collect();
        growth = growth
            .series(svg::Series::markers("", pts, svg::Marker::Circle).with_colour("#1f77b4"));
    }
    growth = growth.series(
        svg::Series::markers(
            format!("{n} bubbles, one point per seed"),
            Vec::new(),
            svg::Marker::Circle,
        )
        .with_colour("#1f77b4"),
    );
    if !reference_points.is_empty() {
        growth = growth.series(
            svg::Series::line_markers(
                "1500 bubbles (seed 1)",
                reference_points,
                svg::Marker::Square,
            )
            .with_colour("#d62728"),
        );
    }
    for r in &stopped {
        let _ = writeln!(
            body,
            "\n*Stopped*: theta = {:.2} deg, seed {}: {} (left out of the table).",
            r.theta_deg,
            r.seed,
            r.stop.as_deref().unwrap_or_default()
        );
    }
    // Orderings, seed by seed.
    let end_of = |f: fn(&SweepRow) -> Real| move |r: &Run| r.at(0.25).map_or(Real::NAN, f);
    let mean_end =
        pairwise(&by_angle, &seeds, end_of(|x| x.mean_border_area / x.pred_border_area), |a, b| {
            a > b
        });
    let energy_end = pairwise(&by_angle, &seeds, end_of(|x| x.energy_per_bubble), |a, b| a < b);
    let pi_zero = pairwise(
        &by_angle,
        &seeds,
        |r| r.along.pi_negative_from.unwrap_or(Real::NAN),
        |a, b| a > b,
    );
    let rate = pairwise(&by_angle, &seeds, |r| r.trends.rate, |a, b| a < b);
    let merges = pairwise(&by_angle, &seeds, |r| r.along.merges as Real, |a, b| a > b);
    let _ = writeln!(
        body,
        "\n**Seed by seed** between neighbouring angles (smaller first): in how many of the \
seeds that completed both the ordering holds.\n\n| angles (deg) | <A_pb>/pred at 0.25 larger \
at the smaller angle (the paper's) | E/N at 0.25 smaller at the smaller angle (the paper's) | \
merges more at the smaller angle | Pi < 0 later at the smaller angle | b smaller at the \
smaller angle |\n|---|---|---|---|---|---|"
    );
    let show = |k: (usize, usize)| format!("{} of {}", k.0, k.1);
    for (i, w) in gammas.windows(2).enumerate() {
        let [a, b] = [w[0], w[1]].map(|g| (0.5 / g).acos().to_degrees());
        let _ = writeln!(
            body,
            "| {a:.2} < {b:.2} | {} | {} | {} | {} | {} |",
            show(mean_end[i]),
            show(energy_end[i]),
            show(merges[i]),
            show(pi_zero[i]),
            show(rate[i]),
        );
    }
    // The (1+p) rescaling across samples.
    let _ = writeln!(
        body,
        "\n**The (1+p) rescaling across samples**: the standard deviation of E/N over the seeds \
at one angle, without and with the factor (1+p) (the foams' p: {}).\n\n| theta (deg) | {} |\n|---|{}",
        pm(&done.iter().map(|r| r.p).collect::<Vec<_>>(), 4),
        RESCALING_PHIS.map(|f| format!("sd of E/N at {f} | with (1+p)")).join(" | "),
        "---|".repeat(2 * RESCALING_PHIS.len()),
    );
    let mut narrower = (0, 0);
    for (k, runs) in by_angle.iter().enumerate() {
        let th = (0.5 / gammas[k]).acos().to_degrees();
        let mut cells = Vec::new();
        for phi in RESCALING_PHIS {
            let raw: Vec<Real> =
                runs.iter().filter_map(|r| r.at(phi).map(|x| x.energy_per_bubble)).collect();
            let scaled: Vec<Real> = runs
                .iter()
                .filter_map(|r| r.at(phi).map(|x| (1.0 + r.p) * x.energy_per_bubble))
                .collect();
            let (a, b) = (mean_sd(&raw).1, mean_sd(&scaled).1);
            if a.is_finite() && b.is_finite() {
                narrower.1 += 1;
                narrower.0 += usize::from(b < a);
            }
            cells.push(format!("{a:.2e} | {b:.2e}"));
        }
        let _ = writeln!(body, "| {th:.2} | {} |", cells.join(" | "));
    }
    let _ = writeln!(
        body,
        "\nThe factor narrows the spread between samples in {} of {} cases.\n",
        narrower.0, narrower.1
    );
    let _ = put_figure(
        &opts.out_dir,
        "fig-seeds-mean-border.svg",
        &format!(
            "<A_pb>/<A_pb>_pred at phi = 0.25 against theta: {n}-bubble foams, one point per seed, \
and the 1500-bubble reference"
        ),
        &growth.to_svg(760.0, 420.0),
        &mut body,
    );
    Section {
        name: "wet-seeds",
        title: "Sample-to-sample spread of the disordered sweeps".into(),
        verdict: Verdict::Info,
        headline: format!(
            "{} of {} sweeps of {n} bubbles completed ({} seeds x {} angles); <A_pb>/pred at 0.25 \
ordered by angle in {} of {} neighbouring pairs seed by seed",
            done.len(),
            all.len(),
            seeds.len(),
            gammas.len(),
            mean_end.iter().map(|k| k.0).sum::<usize>(),
            mean_end.iter().map(|k| k.1).sum::<usize>(),
        ),
        tolerance: "measured".into(),
        body,
        seconds: t0.elapsed().as_secs_f64(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_and_sample_deviation() {
        let (m, s) = mean_sd(&[1.0, 2.0, 3.0, 4.0]);
        assert_eq!(m, 2.5);
        // Sample variance 5/3.
        assert!((s - (5.0 as Real / 3.0).sqrt()).abs() < 1e-15);
        assert!(mean_sd(&[1.0]).1.is_nan());
    }

    fn run(theta_deg: Real, seed: u64, p: Real) -> Run {
        Run::new(theta_deg, seed, p, Vec::new(), None, 0.0)
    }

    /// Orderings are counted seed by seed, only over the seeds that completed both angles
    /// and have the quantity.
    #[test]
    fn pairwise_orderings_match_seeds() {
        let small = [run(1.0, 1, 0.1), run(1.0, 2, 0.3), run(1.0, 3, 0.2)];
        // Seed 3 did not complete the larger angle; seed 4 only that one.
        let large = [run(2.0, 1, 0.2), run(2.0, 2, 0.1), run(2.0, 4, 0.5)];
        let by_angle = vec![small.iter().collect(), large.iter().collect()];
        let k = pairwise(&by_angle, &[1, 2, 3, 4], |r| r.p, |a, b| a < b);
        assert_eq!(k, vec![(1, 2)]);
        // A NaN quantity leaves the seed out.
        let k = pairwise(
            &by_angle,
            &[1, 2],
            |r| if r.seed == 2 { Real::NAN } else { r.p },
            |a, b| a < b,
        );
        assert_eq!(k, vec![(1, 1)]);
    }
}
