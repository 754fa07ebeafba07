//! The report's wet-sweep sections (issues 3, 4 and 5): sweeps with topological changes on
//! the hexagonal lattice (through phim; displaced just above phi0: the paper's figure 7), on
//! 100-bubble decorated disordered foams at the paper's contact angles (figures 8, 9, 10 and
//! the trends of its section 5; sweeps in parallel with rayon), the (1+p) collapse at
//! phi > 0, and stiff disordered cases.

use super::report::{e, put_figure, ReportOptions, Section, Verdict};
use super::{run, scene, svg, theory};
use crate::energy::Tensions;
use crate::math::Real;
use crate::network::Network;
use crate::sweep::{self, SweepParams, SweepRow, SweepStop};
use std::fmt::Write as _;
use std::time::Instant;

pub(super) struct Outcome {
    pub(super) rows: Vec<SweepRow>,
    pub(super) stop: SweepStop,
    pub(super) net: Network,
    pub(super) seconds: Real,
}

pub(super) fn scene_with(name: &str, sets: &[String]) -> Result<scene::Scene, String> {
    let path =
        std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("validation/scenes").join(name);
    scene::load(&path, sets).map_err(|e| e.to_string())
}

/// The sweep parameters of the report: `from` to `to` in `step`, the rest default.
pub(super) fn span(from: Real, to: Real, step: Real) -> SweepParams {
    SweepParams { phi_start: from, phi_end: to, step, ..SweepParams::default() }
}

/// Build a scene at `params.phi_start` (perturbed as the scene says) and sweep it.
pub(super) fn sweep_scene(
    name: &str,
    sets: &[String],
    params: &SweepParams,
) -> Result<Outcome, String> {
    sweep_scene_with_states(name, sets, params, &[]).map(|(o, _)| o)
}

/// A sweep's outcome and the states kept along it (phi, state).
type WithStates = (Outcome, Vec<(Real, Network)>);

/// [`sweep_scene`], also keeping the states of the rows nearest to each of `at` (phi).
fn sweep_scene_with_states(
    name: &str,
    sets: &[String],
    params: &SweepParams,
    at: &[Real],
) -> Result<WithStates, String> {
    let mut sets = sets.to_vec();
    sets.push(format!("physics.phi={}", params.phi_start));
    let sc = scene_with(name, &sets)?;
    let mut net = run::sweep_start(&sc)?;
    let t = Tensions::from_theta(sc.theta());
    let t0 = Instant::now();
    let mut rows = Vec::new();
    let mut states = Vec::new();
    let stop = sweep::sweep(&mut net, &t, params, |r, n| {
        rows.push(r.clone());
        if let Some(&p) = at.iter().find(|&&p| (r.phi - p).abs() < 0.5 * params.step) {
            states.push((p, n.clone()));
        }
    });
    Ok((Outcome { rows, stop, net, seconds: t0.elapsed().as_secs_f64() }, states))
}

pub(super) fn totals(rows: &[SweepRow]) -> [usize; 4] {
    rows.iter().fold([0; 4], |a, r| {
        [a[0] + r.merges, a[1] + r.splits, a[2] + r.detachments, a[3] + r.holds]
    })
}

/// The median of a sweep's step times (`wall_time_s` from row to row); NaN with one row.
pub(super) fn median_step_time(rows: &[SweepRow]) -> Real {
    let mut d: Vec<Real> = rows.windows(2).map(|w| w[1].wall_time_s - w[0].wall_time_s).collect();
    d.sort_by(|a, b| a.total_cmp(b));
    d.get(d.len() / 2).copied().unwrap_or(Real::NAN)
}

/// The last row's energy per bubble of a sweep that completed; NaN for one that stopped early
/// (it has no state at the end to compare).
fn final_energy(o: &Outcome) -> Real {
    match (&o.stop, o.rows.last()) {
        (SweepStop::Completed, Some(r)) => r.energy_per_bubble,
        _ => Real::NAN,
    }
}

pub(super) fn stop_text(stop: &SweepStop) -> String {
    match stop {
        SweepStop::Completed => "completed".into(),
        other => format!("{other:?}").chars().take(160).collect(),
    }
}

/// Sweeps of the hexagonal lattice with topological changes.
pub fn ordered(opts: &ReportOptions) -> Section {
    let t0 = Instant::now();
    let mut body = String::new();
    let mut ok = true;
    let th = 10.0_f64.to_radians();
    let (phi0, phim) = (theory::phi0(th), theory::phim(th));
    // 1. Through phim, three steps.
    let _ = writeln!(
        body,
        "**Through phim.** The unperturbed 4 x 4 foam at theta = 10 deg (phim = {phim:.6}) swept \
from 0.14 to 0.156: films vanish at phim and their borders merge. Events are located by \
bisecting the step 8 times.\n\n| step | first merges at row phi | merges | E/N before | E/N after | \
E/N at 0.156 | median s/step |\n|---|---|---|---|---|---|---|"
    );
    let mut finals = Vec::new();
    let sets = |cells: u32, amp: Real, seed: u64| {
        vec![
            format!("foam.cells=[{cells},{cells}]"),
            "physics.theta_deg=10".to_string(),
            "topology.enabled=true".to_string(),
            format!("perturb.amplitude={amp}"),
            format!("perturb.seed={seed}"),
        ]
    };
    for step in [0.004, 0.002, 0.001] {
        match sweep_scene("hex-lattice.toml", &sets(4, 0.0, 1), &span(0.14, 0.156, step)) {
            Ok(o) => {
                let k = o.rows.iter().position(|r| r.merges > 0);
                let [m, ..] = totals(&o.rows);
                let last = final_energy(&o);
                finals.push(last);
                let (at, before, after) = match k {
                    Some(k) if k > 0 => (
                        format!("{:.4}", o.rows[k].phi),
                        o.rows[k - 1].energy_per_bubble,
                        o.rows[k].energy_per_bubble,
                    ),
                    _ => {
                        ok = false;
                        ("none".into(), Real::NAN, Real::NAN)
                    }
                };
                ok &= o.stop == SweepStop::Completed;
                let _ = writeln!(
                    body,
                    "| {step} | {at} | {m} | {before:.10} | {after:.10} | {last:.13} | {:.4} |",
                    median_step_time(&o.rows)
                );
            }
            Err(e) => {
                ok = false;
                let _ = writeln!(body, "| {step} | failed: {e} | | | | | |");
            }
        }
    }
    let spread = finals.iter().fold(0.0_f64, |a, x| a.max((x / finals[0] - 1.0).abs()));
    let _ = writeln!(
        body,
        "\nThe energy after the event does not depend on the step: largest relative difference \
of E/N at 0.156 across the three steps {}.\n",
        super::report::e(spread)
    );
    ok &= spread <= 1e-12;
    // The critical length: how the result moves with L_c.
    let _ = writeln!(
        body,
        "**The critical length.** The same sweep (step 0.002) with `L_c` from 1e-6 to 1e-3: where \
the first merges come and the state after them.\n\n| L_c | first merges at row phi | merges | \
E/N there | E/N at 0.156 | relative to L_c = 1e-4 | stop |\n|---|---|---|---|---|---|---|"
    );
    let reference = finals.get(1).copied().unwrap_or(Real::NAN);
    for lc in [1e-6, 1e-5, 1e-4, 1e-3] {
        match sweep_scene(
            "hex-lattice.toml",
            &sets(4, 0.0, 1),
            &SweepParams { critical_length: lc, ..span(0.14, 0.156, 0.002) },
        ) {
            Ok(o) => {
                let k = o.rows.iter().position(|r| r.merges > 0);
                let [m, ..] = totals(&o.rows);
                let last = final_energy(&o);
                let (at, there) = k.map_or(("none".into(), Real::NAN), |k| {
                    (format!("{:.4}", o.rows[k].phi), o.rows[k].energy_per_bubble)
                });
                let _ = writeln!(
                    body,
                    "| {lc:.0e} | {at} | {m} | {there:.10} | {last:.13} | {} | {} |",
                    super::report::e(last / reference - 1.0),
                    stop_text(&o.stop)
                );
            }
            Err(e) => {
                let _ = writeln!(body, "| {lc:.0e} | failed: {e} | | | | | |");
            }
        }
    }
    let _ = writeln!(body);
    // 2. Ordered instability (figure 7).
    let cells = if opts.quick { 8 } else { 16 };
    let _ = writeln!(
        body,
        "**Ordered instability (paper figure 7).** The {cells} x {cells} foam at theta = 10 deg \
(phi0 = {phi0:.4}), its vertices displaced at phi = 0.075 by a fraction of the shortest edge \
(seed 1), swept to 0.14 in steps of 0.005.\n\n| displacement | merges | splits | holds | borders at \
the end | E/N at 0.14 | homogeneous E/N | E(phi0)/N | stop | time (s) |\n|---|---|---|---|---|---|---|---|---|---|"
    );
    let e_hom = theory::energy_per_bubble(0.14, th, 1.0);
    let e_phi0 = theory::energy_per_bubble(phi0, th, 1.0);
    let mut plot = lattice_energy_plot(
        format!("{cells} x {cells} hexagonal foam, theta = 10 deg: displaced just above phi0 (paper figure 7)"),
        th,
        ("Princen, homogeneous", 0.06, 0.09, 60),
        0.15,
    );
    let mut cracked: Option<Network> = None;
    for (amp, marker) in [(0.05, svg::Marker::Circle), (0.3, svg::Marker::Triangle)] {
        match sweep_scene("hex-lattice.toml", &sets(cells, amp, 1), &span(0.075, 0.14, 0.005)) {
            Ok(o) => {
                let [m, s, _, h] = totals(&o.rows);
                let last = o.rows.last();
                let _ = writeln!(
                    body,
                    "| {amp} | {m} | {s} | {h} | {} | {:.6} | {e_hom:.6} | {e_phi0:.6} | {} | {:.1} |",
                    last.map_or(0, |r| r.n_borders),
                    last.map_or(Real::NAN, |r| r.energy_per_bubble),
                    stop_text(&o.stop),
                    o.seconds
                );
                plot = plot.series(svg::Series::markers(
                    format!("displaced by {amp} of the shortest edge"),
                    o.rows.iter().map(|r| (r.phi, r.energy_per_bubble)).collect(),
                    marker,
                ));
                if amp > 0.1 {
                    cracked = Some(o.net);
                }
            }
            Err(e) => {
                ok = false;
                let _ = writeln!(body, "| {amp} | failed: {e} | | | | | | | | |");
            }
        }
    }
    let paper_case = paper_instability(cells);
    body.push_str(&paper_case.0);
    let put = |name: &str, caption: &str, text: String, body: &mut String| {
        body.push('\n');
        put_figure(&opts.out_dir, name, caption, &text, body);
    };
    if let Some(plot) = paper_case.1 {
        put(
            "fig7-paper-case.svg",
            &format!("The paper's case: {cells} x {cells} at theta = 6.26 deg, displaced at phi = 0.085, swept up to 0.14 and back down"),
            plot.to_svg(760.0, 480.0),
            &mut body,
        );
    }
    put("fig7-ordered-instability.svg", "Energy per bubble along the two sweeps: the small displacement follows the homogeneous branch, the large one cracks and stays near E(phi0)", plot.to_svg(760.0, 480.0), &mut body);
    if let Some(net) = cracked {
        let style = svg::FoamStyle { width_px: 600.0, ..svg::FoamStyle::default() };
        put(
            "fig7-cracked-lattice.svg",
            "The displaced lattice at phi = 0.14: merged borders (cracks) between ordered domains",
            svg::foam_svg(&net, &style),
            &mut body,
        );
    }
    Section {
        name: "wet-ordered",
        title: "Wet topological changes on the hexagonal lattice".into(),
        verdict: if ok { Verdict::Pass } else { Verdict::Fail },
        headline: format!(
            "merges at phim, step-independent to {}; displaced lattice cracks above phi0",
            super::report::e(spread)
        ),
        tolerance: "1e-12 (step)".into(),
        body,
        seconds: t0.elapsed().as_secs_f64(),
    }
}

/// The paper's five PB tensions (2 gamma_f = 1): theta = 2.6 to 15.9 deg.
pub const PAPER_GAMMAS: [Real; 5] = [0.5005, 0.501, 0.503, 0.507, 0.52];

/// Least-squares line `y = a + b x` through `pts`: `(b, r^2)`.
pub fn linear_fit(pts: &[(Real, Real)]) -> (Real, Real) {
    let n = pts.len() as Real;
    let (mx, my) =
        (pts.iter().map(|p| p.0).sum::<Real>() / n, pts.iter().map(|p| p.1).sum::<Real>() / n);
    let sxx: Real = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: Real = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let syy: Real = pts.iter().map(|p| (p.1 - my).powi(2)).sum();
    let b = sxy / sxx;
    (b, if syy > 0.0 { b * sxy / syy } else { 1.0 })
}

/// Least-squares fit `ln y = a + b x` over the points with `y > 0`: `(b, r^2)` (NaN with
/// fewer than 3).
pub fn exp_fit(points: &[(Real, Real)]) -> (Real, Real) {
    let pts: Vec<(Real, Real)> =
        points.iter().filter(|p| p.1 > 0.0).map(|&(x, y)| (x, y.ln())).collect();
    if pts.len() < 3 {
        return (Real::NAN, Real::NAN);
    }
    linear_fit(&pts)
}

/// The row at `phi` (within 1e-6), if the sweep got there.
pub(super) fn row_at(rows: &[SweepRow], phi: Real) -> Option<&SweepRow> {
    rows.iter().find(|r| (r.phi - phi).abs() < 1e-6)
}

/// A rise of `E/N` along a theta = 0 sweep larger than this fails the wet-disordered section.
/// The solves converge `E/N` to ~1e-10 (relative force tolerance 1e-10), and a split at
/// theta = 0 replaces two touching sides of tension `gamma = 1/2` by a film of tension 1:
/// no energy at first order. Measured on the report's 100 bubbles: the held films made
/// E/N rise by 2.2e-2 without retries (1.7687 at 0.079 to 1.7908 at 0.157), by 5.7e-3
/// with them (from its lowest, 1.75578 at 0.141), and by 6.8e-4 once a failed line search
/// released the contacts that want to open (from 1.754574 at 0.164; the sweep stops at
/// 0.204), and by 3.2e-3 with the wet T1 (the sweep completes to 0.25 again). Since a
/// merge's swapped start is projected (the merges stand), it never rises; the sweep
/// stopped at 0.041 (`MaxIterations`: whole-foam solves of 520-1000 steps while hundreds of
/// tangencies are held), and with the last try of second-order corrections it goes on to
/// 0.164 (stopping at 0.165, near the wet limit), still never rising.
pub const THETA0_ENERGY_RISE_TOL: Real = 1e-6;

/// A theta = 0 sweep that stops where the osmotic pressure of its last converged row, in
/// units of `2 gamma_f / sqrt(<A>)` ([`reduced_osmotic_pressure`]), is below this has reached
/// its wet limit: at theta = 0 the bubbles do not adhere, the osmotic pressure falls to zero
/// where they stop pressing on each other (the paper's section 2: the wet limit is the liquid
/// fraction at zero osmotic pressure), and past it the equilibrium is not unique (bubbles free
/// to move), so a quasi-static sweep has nothing left to follow and its solves fail there.
/// Measured on the report's 100-bubble foam (seed 1): 0.670 at phi = 0.03, 0.498 at 0.041
/// (where a solver failure, not the wet limit, stopped the sweep before the second-order
/// corrections), 0.054 at 0.138, 0.0102 at 0.152, 0.0094 at 0.153, 0.0043 at 0.160 and
/// 0.0026 at 0.164, the last converged row (the failed solve's state at 0.1634 has -0.002).
/// So 1e-2 is crossed 0.011 of phi before that stop, and it is 50 times below the pressure at
/// the stop that was a failure.
/// Only at theta = 0: at a finite angle the bubbles adhere and the wet limit is ill-defined
/// (the paper's conclusions).
pub const WET_LIMIT_PRESSURE: Real = 1e-2;

/// The osmotic pressure of `row` in units of `2 gamma_f / sqrt(<A>)` (film tension 1, so
/// `Pi sqrt(<A>)`), with `<A>` the mean bubble area of `net` (fixed along a sweep).
pub fn reduced_osmotic_pressure(row: &SweepRow, net: &Network) -> Real {
    let targets = crate::observe::bubble_targets(net);
    let mean = targets.iter().sum::<Real>() / targets.len().max(1) as Real;
    row.osmotic_pressure * mean.sqrt()
}

/// The reduced osmotic pressure of the last converged, valid row of a theta = 0 sweep that
/// stopped with a failed solve, when it is below [`WET_LIMIT_PRESSURE`]: the sweep ended at
/// its wet limit. `None` for a sweep at a finite angle, a completed one, one that stopped for
/// another reason, or one whose last pressure is higher. `theta` in any unit: only whether
/// it is 0 matters.
pub fn wet_limit(theta: Real, stop: &SweepStop, rows: &[SweepRow], net: &Network) -> Option<Real> {
    if theta != 0.0 || !matches!(stop, SweepStop::SolveFailed { .. }) {
        return None;
    }
    let last = rows.iter().rev().find(|r| r.converged && r.valid)?;
    let pi = reduced_osmotic_pressure(last, net);
    (pi < WET_LIMIT_PRESSURE).then_some(pi)
}

/// The largest rise of `E/N` along `rows`: the largest `E_k - min_(j <= k) E_j` (0 if it
/// never rises).
pub fn energy_rise(rows: &[SweepRow]) -> Real {
    let mut lowest = Real::INFINITY;
    let mut rise: Real = 0.0;
    for r in rows {
        lowest = lowest.min(r.energy_per_bubble);
        rise = rise.max(r.energy_per_bubble - lowest);
    }
    rise
}

/// Slope of `E/N` against phi over rows in `[lo, hi]` (least squares).
fn energy_slope(rows: &[SweepRow], lo: Real, hi: Real) -> Real {
    let pts: Vec<(Real, Real)> = rows
        .iter()
        .filter(|r| r.phi >= lo - 1e-9 && r.phi <= hi + 1e-9)
        .map(|r| (r.phi, r.energy_per_bubble))
        .collect();
    linear_fit(&pts).0
}

/// The paper's trends of one sweep (its section 5), fitted over `phi >= 0.03`.
#[derive(Clone, Copy, Debug)]
pub struct Trends {
    /// Fitted rate `b` of `A_pb^max / <A_pb>_pred ~ e^(b phi)`, and the fit's r^2.
    pub rate: Real,
    pub r2: Real,
    /// Slope of `E/N` against phi over 0.03-0.08, and over `late` (phi from, to).
    pub early_slope: Real,
    pub late_slope: Real,
    /// `<A_pb> / <A_pb>_pred` at the last row.
    pub mean: Real,
}

/// A sweep's growth rate must be at least this (the gate's `disordered_trends`: measured 10.5
/// to 15.9 on its 100- and 300-bubble foams; the paper's figure 9 rises by 2 to 3 decades
/// over 0.22 of phi, a rate of 20 to 30).
pub const TREND_MIN_RATE: Real = 3.0;
/// ... with r^2 of the exponential fit at least this (the gate's
/// `disordered_trends_at_300_bubbles`: measured 0.62 to 0.95 on 300 bubbles over the solver's
/// changes, single merges of the largest border making steps in the curve).
pub const TREND_MIN_R2: Real = 0.5;
/// `E/N` falls: its slope over 0.03-0.08 is at most `-TREND_FALL` (the gate's
/// `Trends::assert_energy_falls_and_flattens`: below every slope measured since the wet T1,
/// -0.192 to -0.539).
pub const TREND_FALL: Real = 0.15;
/// ... and flattens: its slope over the last 0.05 is at most this fraction of the first in size.
pub const TREND_FLATTEN: Real = 0.25;

impl Trends {
    /// The trends of `rows` (use the converged ones), with the late slope over `late`.
    pub fn of(rows: &[SweepRow], late: (Real, Real)) -> Trends {
        let growth: Vec<(Real, Real)> = rows
            .iter()
            .filter(|r| r.phi >= 0.03 - 1e-9)
            .map(|r| (r.phi, r.max_border_area / r.pred_border_area))
            .collect();
        let (rate, r2) = exp_fit(&growth);
        Trends {
            rate,
            r2,
            early_slope: energy_slope(rows, 0.03, 0.08),
            late_slope: energy_slope(rows, late.0, late.1),
            mean: rows.last().map_or(Real::NAN, |r| r.mean_border_area / r.pred_border_area),
        }
    }

    /// `A_pb^max` grows roughly exponentially: rate at least [`TREND_MIN_RATE`], r^2 at least
    /// [`TREND_MIN_R2`].
    pub fn grows_exponentially(&self) -> bool {
        self.rate >= TREND_MIN_RATE && self.r2 >= TREND_MIN_R2
    }

    /// `E/N` falls and flattens ([`TREND_FALL`], [`TREND_FLATTEN`]).
    pub fn energy_falls_and_flattens(&self) -> bool {
        self.early_slope <= -TREND_FALL
            && self.late_slope.abs() <= TREND_FLATTEN * self.early_slope.abs()
    }
}

/// The paper's figure 9, its inset and figure 10 drawn from sweeps, one curve per sweep:
/// `A_pb^max / <A_pb>_pred` (log axis), `<A_pb> / <A_pb>_pred` and `(1+p) E/N` against phi.
pub(super) struct PaperPlots {
    pub(super) growth: svg::Plot,
    pub(super) mean: svg::Plot,
    pub(super) energy: svg::Plot,
}

impl PaperPlots {
    /// Empty plots with these titles (growth, mean, energy).
    pub(super) fn new(titles: [&str; 3]) -> Self {
        let plot = |t: &str, y: &str| svg::Plot::new(t).x_label("liquid fraction phi").y_label(y);
        PaperPlots {
            growth: plot(titles[0], "A_pb^max / <A_pb>_pred")
                .y_log(true)
                .legend(svg::Legend::TopLeft),
            mean: plot(titles[1], "<A_pb> / <A_pb>_pred").legend(svg::Legend::TopLeft),
            energy: plot(titles[2], "(1+p) E/N").legend(svg::Legend::TopRight),
        }
    }

    /// Add the curves of `rows` (a sweep's converged rows) labelled `label`; `p` is the
    /// foam's polydispersity.
    pub(super) fn add(self, label: &str, rows: &[SweepRow], p: Real) -> Self {
        let curve = |f: &dyn Fn(&SweepRow) -> Real| -> Vec<(Real, Real)> {
            rows.iter().map(|r| (r.phi, f(r))).collect()
        };
        let line = |f: &dyn Fn(&SweepRow) -> Real| svg::Series::line(label, curve(f));
        PaperPlots {
            growth: self.growth.series(line(&|r| r.max_border_area / r.pred_border_area)),
            mean: self.mean.series(line(&|r| r.mean_border_area / r.pred_border_area)),
            energy: self.energy.series(line(&|r| (1.0 + p) * r.energy_per_bubble)),
        }
    }
}

/// Sweeps of decorated disordered foams at the paper's contact angles (and theta = 0):
/// how far they get, Plateau-border growth (figure 9), cracks (figure 8), energy (figure 10).
pub fn disordered(opts: &ReportOptions) -> Section {
    use rayon::prelude::*;
    let t0 = Instant::now();
    let mut body = String::new();
    let n = 100;
    let gammas: Vec<Real> =
        if opts.quick { vec![0.503] } else { std::iter::once(0.5).chain(PAPER_GAMMAS).collect() };
    let to = if opts.quick { 0.04 } else { 0.25 };
    let snaps: Vec<Real> = (1..=6).map(|k| 0.04 * k as Real).filter(|&p| p <= to).collect();
    let _ = writeln!(
        body,
        "Decorated Poisson-Voronoi foams of {n} bubbles (seed 1, relaxed dry, decorated at \
phi = 0.001) swept to {to} in steps of 0.001 at the paper's contact angles (gamma = 0.5005 ... \
0.52 with 2 gamma_f = 1) and at theta = 0, which Surface Evolver cannot run. Every sweep \
starts from the same foam, so differences are due to theta alone. The paper's 1500 bubbles \
are **not run here**: see the speed line below.\n\n| theta (deg) | gamma | rows | last phi | \
merges | splits | detachments | holds | borders at the end | E/N at 0.03 | E/N at the end | \
largest rise of E/N | s | stop |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    let cases: Vec<(Real, Result<WithStates, String>)> = gammas
        .par_iter()
        .map(|&g| {
            let theta = (0.5 / g).acos().to_degrees();
            let sets = vec![
                format!("foam.n_bubbles={n}"),
                "foam.seed=1".to_string(),
                format!("physics.theta_deg={theta:?}"),
            ];
            let want = if g == PAPER_GAMMAS[0] || opts.quick { snaps.clone() } else { vec![] };
            (g, sweep_scene_with_states("voronoi-wet.toml", &sets, &span(0.001, to, 0.001), &want))
        })
        .collect();
    let mut all_ok = true;
    // The rise of E/N at theta = 0 when it is over its tolerance.
    let mut theta0_rise: Option<Real> = None;
    let mut plots = PaperPlots::new([
        "Largest Plateau border over the predicted mean (paper figure 9)",
        "Mean Plateau border over the predicted mean (figure 9, inset)",
        "Energy per bubble rescaled by (1+p) (paper figure 10)",
    ]);
    let mut trends = String::from(
        "\n**Trends** (the paper's section 5, fitted over 0.03 <= phi <= the last row):\n\n| theta \
(deg) | growth rate b of A_pb^max/pred ~ e^(b phi) | r^2 | <A_pb>/pred at the end | dE/dphi over \
0.03-0.08 | dE/dphi over the last 0.05 |\n|---|---|---|---|---|---|\n",
    );
    let mut pictures = Vec::new();
    let mut fig1a: Option<Network> = None;
    for (g, res) in cases {
        let theta = (0.5 / g).acos().to_degrees();
        match res {
            Ok((o, states)) => {
                let [m, s, d, h] = totals(&o.rows);
                let good: Vec<SweepRow> =
                    o.rows.iter().filter(|r| r.converged && r.valid).cloned().collect();
                let at_limit = wet_limit(theta, &o.stop, &o.rows, &o.net);
                let done = o.stop == SweepStop::Completed || at_limit.is_some();
                all_ok &= done;
                let rise = energy_rise(&good);
                if theta == 0.0 && rise > THETA0_ENERGY_RISE_TOL {
                    all_ok = false;
                    theta0_rise = Some(rise);
                }
                let last = good.last();
                let at03 = row_at(&good, 0.03)
                    .map_or("not reached".to_string(), |r| format!("{:.6}", r.energy_per_bubble));
                let _ = writeln!(
                    body,
                    "| {theta:.2} | {g} | {} | {:.3} | {m} | {s} | {d} | {h} | {} | {at03} | {:.6} | \
{} | {:.1} | {} |",
                    o.rows.len(),
                    last.map_or(Real::NAN, |r| r.phi),
                    last.map_or(0, |r| r.n_borders),
                    last.map_or(Real::NAN, |r| r.energy_per_bubble),
                    e(rise),
                    o.seconds,
                    match at_limit {
                        Some(pi) => format!(
                            "wet limit: Pi sqrt(<A>) = {pi:.1e} < {WET_LIMIT_PRESSURE:e} at phi = {:.3}; then {}",
                            last.map_or(Real::NAN, |r| r.phi),
                            stop_text(&o.stop)
                        ),
                        None => stop_text(&o.stop),
                    }
                );
                let p = crate::observe::foam_polydispersity(&o.net);
                let label = format!("theta {theta:.1}");
                let hi = last.map_or(Real::NAN, |r| r.phi);
                let tr = Trends::of(&good, (hi - 0.05, hi));
                let end = tr.mean;
                if hi >= 0.13 {
                    let _ = writeln!(
                        trends,
                        "| {theta:.2} | {:.2} | {:.3} | {end:.3} | {:.4} | {:.4} |",
                        tr.rate, tr.r2, tr.early_slope, tr.late_slope
                    );
                } else {
                    let _ = writeln!(
                        trends,
                        "| {theta:.2} | – | – | {end:.3} | – | – | (stopped at {hi:.3}) |"
                    );
                }
                plots = plots.add(&label, &good, p);
                if !states.is_empty() {
                    pictures = states;
                }
                if g == 0.503 {
                    fig1a = Some(o.net);
                }
            }
            Err(e) => {
                all_ok = false;
                let _ = writeln!(body, "| {theta:.2} | {g} | failed: {e} | | | | | | | | | | | |");
            }
        }
    }
    let _ = writeln!(
        body,
        "\n*Largest rise of E/N*: the largest `E_k - min_(j <= k) E_j` over the converged rows. At \
theta = 0 the bubbles do not adhere, so E/N must fall all the way (the osmotic pressure \
`-dE/dA_box` is positive up to the wet limit): a rise above {THETA0_ENERGY_RISE_TOL:e} fails the \
section{}. At a finite angle the bubbles adhere and the energy may rise (a crack costs border \
surface), so the column is shown only.",
        theta0_rise.map_or(String::new(), |r| format!(
            " (theta = 0 rises by {}: films held at their floors, where merges failed, hold the \
borders apart)",
            e(r)
        ))
    );
    let _ = writeln!(
        body,
        "\n*Wet limit*: at theta = 0 the osmotic pressure falls to zero at the wet limit, where \
the bubbles stop pressing on each other; past it the equilibrium is not unique and the solves \
fail. A theta = 0 sweep whose solve fails where the last converged row has `Pi sqrt(<A>) / \
(2 gamma_f)` below {WET_LIMIT_PRESSURE:e} has reached its wet limit and counts as complete (the \
stop column says so); a stop at a higher pressure fails the section. At a finite angle the \
wet limit is ill-defined (the paper's conclusions) and every sweep must reach phi = {to}."
    );
    body.push_str(&trends);
    if !opts.quick {
        all_ok &= step_dependence(n, &mut body);
    }
    let put = |name: &str, caption: &str, text: String, body: &mut String| {
        body.push('\n');
        put_figure(&opts.out_dir, name, caption, &text, body);
    };
    put(
        "fig9-pb-growth.svg",
        "Largest border area over the predicted mean, log axis (paper figure 9)",
        plots.growth.to_svg(760.0, 480.0),
        &mut body,
    );
    put(
        "fig9-inset-mean.svg",
        "Mean border area over the predicted mean (figure 9, inset): above 1 once borders merge",
        plots.mean.to_svg(760.0, 420.0),
        &mut body,
    );
    put("fig10-energy.svg", "Energy per bubble times (1+p) against phi (paper figure 10; one foam, so p is the same for every curve)", plots.energy.to_svg(760.0, 480.0), &mut body);
    let style = svg::FoamStyle { width_px: 420.0, ..svg::FoamStyle::default() };
    let theta0 = (0.5 / if opts.quick { 0.503 } else { PAPER_GAMMAS[0] }).acos().to_degrees();
    if let Some(net) = &fig1a {
        let phi = sweep::liquid_fraction(net);
        put(
            "fig1a-wet-disordered.svg",
            &format!("A wet disordered foam from our sweep (100 bubbles, theta = 6.26 deg, phi = {phi:.3}; paper figure 1a)"),
            svg::foam_svg(net, &svg::FoamStyle { width_px: 600.0, ..svg::FoamStyle::default() }),
            &mut body,
        );
    }
    for (k, (phi, net)) in pictures.iter().enumerate() {
        put(
            &format!("fig8-cracks-{}.svg", k + 1),
            &format!("Paper figure 8: the foam at theta = {theta0:.1} deg, phi = {phi:.2}"),
            svg::foam_svg(net, &style),
            &mut body,
        );
    }
    Section {
        name: "wet-disordered",
        title: "Wet sweeps of disordered foams".into(),
        verdict: if all_ok { Verdict::Pass } else { Verdict::Fail },
        headline: if all_ok {
            format!("{} sweeps of {n} bubbles reach phi = {to} or (theta = 0) the wet limit", gammas.len())
        } else if let Some(r) = theta0_rise {
            format!("some sweeps stop early or rise (see table); theta = 0: E/N rises by {}", e(r))
        } else {
            "some sweeps stop early (see table)".into()
        },
        tolerance: format!(
            "theta = 0: E/N rise <= {THETA0_ENERGY_RISE_TOL:e}; a stop counts as the wet limit at Pi sqrt(<A>) < {WET_LIMIT_PRESSURE:e}"
        ),
        body,
        seconds: t0.elapsed().as_secs_f64(),
    }
}

/// How much a sweep's rows depend on its step (issue 4): the `n`-bubble foam of
/// [`disordered`] swept from 0.001 to 0.1 at two angles and three steps, with events located
/// by bisection and made at the step's end ([`SweepParams::locate_events`]), each compared
/// with the bisected sweep in steps of 0.001 on their common rows. Appends the table to
/// `body`; false if a sweep failed.
fn step_dependence(n: usize, body: &mut String) -> bool {
    use rayon::prelude::*;
    const STEPS: [Real; 3] = [0.002, 0.001, 0.0005];
    const TO: Real = 0.1;
    let mut cases = Vec::new();
    for g in [PAPER_GAMMAS[0], PAPER_GAMMAS[2]] {
        for locate in [true, false] {
            for step in STEPS {
                cases.push((g, locate, step));
            }
        }
    }
    let runs: Vec<Result<Outcome, String>> = cases
        .par_iter()
        .map(|&(g, locate, step)| {
            let theta = (0.5 / g).acos().to_degrees();
            let sets = vec![
                format!("foam.n_bubbles={n}"),
                "foam.seed=1".to_string(),
                format!("physics.theta_deg={theta:?}"),
            ];
            let params = SweepParams { locate_events: locate, ..span(0.001, TO, step) };
            sweep_scene("voronoi-wet.toml", &sets, &params)
        })
        .collect();
    let _ = writeln!(
        body,
        "
**Step dependence** (issue 4): the same foam swept from 0.001 to {TO} at three steps, with the events located by bisection (to step/256, the default) or made at the end of their step (`wetfoam sweep --events-at-step-end`). Each sweep is compared with the bisected one in steps of 0.001, on their common rows (every row of the coarser sweep). A marginal merge (one whose merged border barely has an equilibrium) can go either way when it is met a little earlier or later, and the foams then part: the differences are those of such forks, not of a drift.

| theta (deg) | events | step | rows | merges | borders at the end | E/N at the last common row | largest change of E/N against 0.001 bisected | largest change of borders | s |
|---|---|---|---|---|---|---|---|---|---|"
    );
    let mut ok = true;
    for (k, &(g, locate, step)) in cases.iter().enumerate() {
        let theta = (0.5 / g).acos().to_degrees();
        let how = if locate { "bisected" } else { "at step end" };
        let base =
            cases.iter().position(|&c| c == (g, true, 0.001)).and_then(|b| runs[b].as_ref().ok());
        match (&runs[k], base) {
            (Ok(o), Some(b)) => {
                ok &= o.stop == SweepStop::Completed;
                // Rows at the same phi (the steps are 1, 2 and 1/2 thousandths from 0.001).
                let common: Vec<(&SweepRow, &SweepRow)> = o
                    .rows
                    .iter()
                    .filter_map(|r| {
                        b.rows.iter().find(|q| (q.phi - r.phi).abs() < 1e-9).map(|q| (r, q))
                    })
                    .collect();
                let de = common
                    .iter()
                    .map(|(r, q)| (r.energy_per_bubble - q.energy_per_bubble).abs())
                    .fold(0.0, Real::max);
                let db = common
                    .iter()
                    .map(|(r, q)| r.n_borders.abs_diff(q.n_borders))
                    .max()
                    .unwrap_or(0);
                let last = common.last().map(|(r, _)| r);
                let _ = writeln!(
                    body,
                    "| {theta:.2} | {how} | {step} | {} | {} | {} | {} | {} | {db} | {:.1} |",
                    o.rows.len(),
                    totals(&o.rows)[0],
                    o.rows.last().map_or(0, |r| r.n_borders),
                    last.map_or("–".into(), |r| format!(
                        "{:.6} (phi {:.3})",
                        r.energy_per_bubble, r.phi
                    )),
                    super::report::e(de),
                    o.seconds
                );
            }
            (Ok(_), None) | (Err(_), _) => {
                ok = false;
                let why = runs[k].as_ref().err().cloned().unwrap_or("no baseline".into());
                let _ =
                    writeln!(body, "| {theta:.2} | {how} | {step} | failed: {why} | | | | | | |");
            }
        }
    }
    ok
}

/// The foams of the wet (1+p) collapse: name, scene, overrides (mean bubble area 1 each).
fn collapse_foams(n: usize, quick: bool) -> Vec<(String, &'static str, Vec<String>)> {
    let v = |name: &str, extra: &[&str]| {
        let mut sets = vec![format!("foam.n_bubbles={n}"), "foam.seed=1".to_string()];
        sets.extend(extra.iter().map(|s| s.to_string()));
        (name.to_string(), "voronoi-wet.toml", sets)
    };
    let cells = if quick { 4 } else { 10 };
    let mut foams = vec![(
        "hexagons".to_string(),
        "hex-lattice.toml",
        vec![format!("foam.cells=[{cells},{cells}]"), "perturb.amplitude=0.0".to_string()],
    )];
    foams.push(v("Poisson cells", &[]));
    if !quick {
        foams.push(v("lognormal 0.4", &["foam.area_distribution=\"lognormal\"", "foam.sigma=0.4"]));
        foams.push(v("lognormal 0.7", &["foam.area_distribution=\"lognormal\"", "foam.sigma=0.7"]));
    }
    foams.push(v("lognormal 1.0", &["foam.area_distribution=\"lognormal\"", "foam.sigma=1.0"]));
    foams
}

/// Relative spread `(max - min) / mean`.
pub fn spread(v: &[Real]) -> Real {
    let (lo, hi) =
        v.iter().fold((Real::INFINITY, Real::NEG_INFINITY), |a, &x| (a.0.min(x), a.1.max(x)));
    (hi - lo) / (v.iter().sum::<Real>() / v.len() as Real)
}

/// One foam of the collapse study: its polydispersity and `E/N` at [`COLLAPSE_PHIS`].
pub type Collapse = (Real, Vec<Real>);

/// The liquid fractions of the collapse study (0.001: nearly dry).
pub const COLLAPSE_PHIS: [Real; 4] = [0.001, 0.03, 0.06, 0.09];

/// The collapse study's sweeps (in parallel): for each foam its name and either its
/// polydispersity and `E/N` at [`COLLAPSE_PHIS`], or why its sweep stopped. `quick`: three
/// foams (hexagons 4 x 4, Poisson cells, lognormal 1.0), else five (hexagons 10 x 10).
pub fn wet_collapse(n: usize, quick: bool) -> Vec<(String, Result<Collapse, String>)> {
    use rayon::prelude::*;
    let theta = 6.26_f64;
    collapse_foams(n, quick)
        .par_iter()
        .map(|(name, scene, sets)| {
            let mut sets = sets.clone();
            sets.push(format!("physics.theta_deg={theta}"));
            let run = || -> Result<Collapse, String> {
                let (o, states) = sweep_scene_with_states(
                    scene,
                    &sets,
                    &span(0.001, 0.09, 0.001),
                    &COLLAPSE_PHIS,
                )?;
                if o.stop != SweepStop::Completed {
                    return Err(stop_text(&o.stop));
                }
                let t = Tensions::from_theta(theta.to_radians());
                let e = COLLAPSE_PHIS
                    .iter()
                    .map(|&f| {
                        states.iter().find(|s| s.0 == f).map_or(Real::NAN, |(_, net)| {
                            crate::observe::energy(net, &t) / net.n_bubbles() as Real
                        })
                    })
                    .collect();
                Ok((crate::observe::foam_polydispersity(&o.net), e))
            };
            (name.clone(), run())
        })
        .collect()
}

/// The paper's own case of its figure 7 (section 2): the `cells x cells` hexagonal foam at
/// theta = 6.26 deg (phi0 = 0.0837), its vertices displaced at phi = 0.085, just above phi0,
/// by [`PAPER_CASE_DISPLACEMENT`] of the shortest edge (seed 1), swept up to 0.14 and from
/// there back down to 0.085 in steps of 0.001: "increasing or decreasing the liquid fraction
/// keeps the foam at roughly constant energy". The markdown (measured, not judged) and the
/// plot of E/N both ways.
fn paper_instability(cells: u32) -> (String, Option<svg::Plot>) {
    let theta_deg = 6.26;
    let th = Real::to_radians(theta_deg);
    let (phi0, phim) = (theory::phi0(th), theory::phim(th));
    let e_phi0 = theory::energy_per_bubble(phi0, th, 1.0);
    let (lo, hi) = (PAPER_CASE_FROM, PAPER_CASE_TO);
    let mut out = format!(
        "\n**The paper's case (figure 7).** The {cells} x {cells} foam at theta = {theta_deg} deg \
(phi0 = {phi0:.4}, phim = {phim:.4}), its vertices displaced at phi = {lo} by \
{PAPER_CASE_DISPLACEMENT} of the shortest edge (seed 1), swept up to {hi} in steps of 0.001, \
then from there back down to {lo} (\"increasing or decreasing the liquid fraction keeps the \
foam at roughly constant energy\"). Measured, not judged.\n\n| sweep | rows | merges | splits | \
holds | borders at the end | E/N at the start -> end | lowest -> highest E/N | E(phi0)/N | \
largest relative departure of E/N from E(phi0)/N | stop | time (s) |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n"
    );
    let sets = vec![
        format!("foam.cells=[{cells},{cells}]"),
        format!("physics.theta_deg={theta_deg}"),
        "topology.enabled=true".to_string(),
        format!("perturb.amplitude={PAPER_CASE_DISPLACEMENT}"),
        "perturb.seed=1".to_string(),
    ];
    let row = |name: &str, rows: &[SweepRow], stop: &SweepStop, seconds: Real| -> String {
        let [m, s, _, h] = totals(rows);
        let e: Vec<Real> = rows.iter().map(|r| r.energy_per_bubble).collect();
        let (emin, emax) =
            e.iter().fold((Real::INFINITY, Real::NEG_INFINITY), |a, &x| (a.0.min(x), a.1.max(x)));
        let dev = e.iter().fold(0.0, |a: Real, x| a.max((x / e_phi0 - 1.0).abs()));
        format!(
            "| {name} | {} | {m} | {s} | {h} | {} | {:.6} -> {:.6} | {emin:.6} -> {emax:.6} | \
{e_phi0:.6} | {} | {} | {seconds:.1} |\n",
            rows.len(),
            rows.last().map_or(0, |r| r.n_borders),
            e.first().copied().unwrap_or(Real::NAN),
            e.last().copied().unwrap_or(Real::NAN),
            super::report::e(dev),
            stop_text(stop),
        )
    };
    let up = match sweep_scene("hex-lattice.toml", &sets, &span(lo, hi, 0.001)) {
        Ok(o) => o,
        Err(e) => {
            let _ = writeln!(out, "| up | failed: {e} | | | | | | | | | | |");
            return (out, None);
        }
    };
    out.push_str(&row(&format!("up, {lo} -> {hi}"), &up.rows, &up.stop, up.seconds));
    let mut plot = lattice_energy_plot(
        format!(
            "{cells} x {cells} hexagons, theta = 6.26 deg, displaced at phi = {lo}: up, then down"
        ),
        th,
        ("Princen, homogeneous (to phim)", 0.07, phim - 0.07, 40),
        hi + 0.005,
    )
    .series(svg::Series::markers(
        "up",
        up.rows.iter().map(|r| (r.phi, r.energy_per_bubble)).collect(),
        svg::Marker::Circle,
    ));
    if up.stop == SweepStop::Completed {
        let t = Tensions::from_theta(th);
        let mut net = up.net;
        let params = SweepParams { step: -0.001, ..span(hi, lo, 0.001) };
        let t0 = Instant::now();
        let mut rows = Vec::new();
        let stop = sweep::sweep(&mut net, &t, &params, |r, _| rows.push(r.clone()));
        let seconds = t0.elapsed().as_secs_f64();
        out.push_str(&row(&format!("down, {hi} -> {lo}"), &rows, &stop, seconds));
        plot = plot.series(svg::Series::markers(
            "back down",
            rows.iter().map(|r| (r.phi, r.energy_per_bubble)).collect(),
            svg::Marker::Triangle,
        ));
    }
    (out, Some(plot))
}

/// The energy plot of a swept hexagonal foam at `theta` (radians) for the paper's figure 7:
/// Princen's homogeneous branch (`curve`: its label, and `n + 1` points from `from` over
/// `width` of phi) and the level E(phi0) from phi0 to `level_to`; the sweeps' points go on it.
fn lattice_energy_plot(
    title: String,
    theta: Real,
    curve: (&str, Real, Real, usize),
    level_to: Real,
) -> svg::Plot {
    let (label, from, width, n) = curve;
    let phi0 = theory::phi0(theta);
    let e_phi0 = theory::energy_per_bubble(phi0, theta, 1.0);
    let branch = (0..=n)
        .map(|k| from + width * k as Real / n as Real)
        .map(|p| (p, theory::energy_per_bubble(p, theta, 1.0)))
        .collect();
    svg::Plot::new(title)
        .x_label("liquid fraction phi")
        .y_label("energy per bubble")
        .legend(svg::Legend::TopLeft)
        .series(svg::Series::line(label, branch))
        .series(svg::Series::line("E(phi0)", vec![(phi0, e_phi0), (level_to, e_phi0)]))
}

/// [`paper_instability`]'s displacement, in units of the shortest edge: the report's
/// cracking one of the theta = 10 deg case (0.05 leaves that lattice on its homogeneous
/// branch).
pub const PAPER_CASE_DISPLACEMENT: Real = 0.3;
/// [`paper_instability`]'s range: from just above phi0(6.26 deg) = 0.0837 (the paper: "just
/// above phi0") to 0.14, past the paper's picture at 0.12.
pub const PAPER_CASE_FROM: Real = 0.085;
pub const PAPER_CASE_TO: Real = 0.14;

/// Issue 3's untested assumption of the paper (its figure 10): does `E (1 + p)` collapse at
/// phi > 0 as it does dry? Foams of different polydispersity at theta = 6.26 deg, swept
/// with their topological changes, compared at phi = 0.03, 0.06 and 0.09.
pub fn polydisperse(opts: &ReportOptions) -> Section {
    let t0 = Instant::now();
    let n = if opts.quick { 40 } else { 100 };
    let phis = COLLAPSE_PHIS;
    let (foams, results): (Vec<String>, Vec<_>) = wet_collapse(n, opts.quick).into_iter().unzip();
    let mut body = format!(
        "Foams of {n} bubbles (seed 1; hexagons: a {c} x {c} lattice) of different polydispersity p \
at theta = 6.26 deg, each swept from phi = 0.001 with its topological changes (as in \
wet-disordered); E/N at phi = 0.001 (nearly dry), 0.03, 0.06, 0.09 with and without the \
factor (1 + p). Dry, at 400 bubbles, the factor cuts the spread of E sqrt<R^2> 2.8-fold (issue \
3's gate, `tests/gate/disordered.rs`).\n\n| foam | p | E/N 0.001 | E/N 0.03 | E/N 0.06 | E/N 0.09 | \
(1+p) E/N 0.001 | (1+p) E/N 0.03 | (1+p) E/N 0.06 | (1+p) E/N 0.09 |\n|---|---|---|---|---|---|---|---|---|---|\n",
        c = if opts.quick { 4 } else { 10 }
    );
    let mut ok = true;
    let mut good: Vec<(Real, Vec<Real>)> = Vec::new();
    for (name, r) in foams.iter().zip(results) {
        match r {
            Ok((p, e)) => {
                let raw: Vec<String> = e.iter().map(|x| format!("{x:.5}")).collect();
                let scaled: Vec<String> =
                    e.iter().map(|x| format!("{:.5}", (1.0 + p) * x)).collect();
                let _ = writeln!(
                    body,
                    "| {name} | {p:.4} | {} | {} |",
                    raw.join(" | "),
                    scaled.join(" | ")
                );
                good.push((p, e));
            }
            Err(e) => {
                ok = false;
                let _ = writeln!(body, "| {name} | failed: {e} | | | | | | | | |");
            }
        }
    }
    let _ = writeln!(
        body,
        "\n| phi | spread of E/N | spread of (1+p) E/N | reduction |\n|---|---|---|---|"
    );
    let mut worst: Real = 0.0;
    for (k, phi) in phis.iter().enumerate() {
        let raw: Vec<Real> = good.iter().map(|g| g.1[k]).collect();
        let scaled: Vec<Real> = good.iter().map(|g| (1.0 + g.0) * g.1[k]).collect();
        let (a, b) = (spread(&raw), spread(&scaled));
        if *phi >= 0.03 {
            worst = worst.max(b);
        }
        let _ = writeln!(body, "| {phi} | {a:.4} | {b:.4} | {:.2} |", a / b);
    }
    Section {
        name: "wet-polydisperse",
        title: "The (1+p) scaling at phi > 0 (issue 3)".into(),
        verdict: if ok { Verdict::Pass } else { Verdict::Fail },
        headline: format!(
            "spread of (1+p) E/N at most {worst:.4} over phi = 0.03-0.09 ({} foams)",
            good.len()
        ),
        tolerance: "measured".into(),
        body,
        seconds: t0.elapsed().as_secs_f64(),
    }
}

/// One row per merge of `almost_detached`: films left, converged, iterations, certified,
/// valid, max area error, widest half-angle, condition estimate.
type DetachRow = (usize, bool, usize, bool, bool, Real, Real, String);

/// The gate's almost-detached bubble (`tests/gate/events.rs`), as report rows.
fn almost_detached() -> Result<Vec<DetachRow>, String> {
    use crate::network::{merge, EdgeId, EdgeKind, FaceId};
    use crate::solver::{self, validity, SolverParams};
    let th = 10.0_f64.to_radians();
    let phi = 0.5 * (theory::phi0(th) + theory::phim(th));
    let mut net =
        super::princen::solve(10.0, phi, 4, None).ok_or("the 4 x 4 lattice did not solve")?.network;
    net.bubbles_first();
    let t = Tensions::from_theta(th);
    let bubble = FaceId(0);
    let mut rows = Vec::new();
    for k in 0..5 {
        let film = (0..net.n_edges() as u32)
            .map(EdgeId)
            .find(|&e| {
                net.edge_kind(e) == EdgeKind::Film
                    && (net.face(e.half(0)) == bubble || net.face(e.half(1)) == bubble)
            })
            .ok_or("no film left")?;
        merge::wet_merge(&mut net, film, 0.0).map_err(|e| e.to_string())?;
        let mut w = net.clone();
        let rep = solver::minimise(&mut w, &t, &SolverParams::default());
        let widest = w.edges.iter().map(|e| e.alpha.abs()).fold(0.0, Real::max);
        rows.push((
            5 - k,
            rep.converged(),
            rep.iterations,
            rep.certified(),
            validity::check(&w).is_valid(),
            rep.max_area_error,
            widest,
            super::report::condition(&w, 10.0, &rep),
        ));
    }
    Ok(rows)
}

/// Stiff disordered cases of issue 5: bubble areas differing 100-fold (dry, and wet at a tiny
/// liquid fraction) and, in the full report, the 10^4-bubble dry relaxation.
pub fn stiff(opts: &ReportOptions) -> Section {
    let t0 = Instant::now();
    let mut body = String::new();
    let mut ok = true;
    let _ = writeln!(
        body,
        "Bidisperse Poisson-Voronoi foams (areas 1 : 100, 30 % large) and large foams, run \
through `wetfoam run` (dry: relaxation with T1s to a certified minimum; wet: decorated, one \
fixed-topology solve). cond_1(KKT): Hager's estimate of the 1-norm condition number of the \
final state's KKT matrix (areas only).\n\n| case | converged | certified | valid | iterations | \
cond_1(KKT) est. | max area error | polydispersity | time (s) | note |\n\
|---|---|---|---|---|---|---|---|---|---|"
    );
    let mut cases: Vec<(&str, &str, Vec<String>)> = vec![
        (
            "100-fold areas, dry, N = 400",
            "voronoi-dry.toml",
            vec![
                "foam.n_bubbles=400".into(),
                "foam.area_distribution=\"bidisperse\"".into(),
                "foam.ratio=100".into(),
            ],
        ),
        (
            "100-fold areas, wet phi = 0.001, N = 100",
            "voronoi-wet.toml",
            vec![
                "foam.n_bubbles=100".into(),
                "foam.area_distribution=\"bidisperse\"".into(),
                "foam.ratio=100".into(),
                "physics.phi=0.001".into(),
            ],
        ),
    ];
    if !opts.quick {
        cases.push((
            "N = 10^4, dry (tolerance 1e-11)",
            "voronoi-dry.toml",
            vec!["foam.n_bubbles=10000".into(), "solver.tolerance=1e-11".into()],
        ));
    }
    for (label, file, sets) in cases {
        let t = Instant::now();
        let out = scene_with(file, &sets).and_then(|sc| run::run(&sc));
        match out {
            Ok(o) => {
                let s = &o.summary;
                let dry = file.contains("dry");
                if dry {
                    ok &= s.converged && s.valid && s.certified_minimum;
                }
                let note = if s.converged {
                    String::new()
                } else {
                    format!("fixed topology: shortest film {:.1e} (films vanish: a wet sweep with events is needed)", s.min_film_length)
                };
                let cond = super::report::condition(&o.network, s.theta_deg, &o.report);
                let _ = writeln!(
                    body,
                    "| {label} | {} | {} | {} | {} | {cond} | {} | {:.3} | {:.2} | {note} |",
                    s.converged,
                    s.certified_minimum,
                    s.valid,
                    s.iterations,
                    super::report::e(s.max_area_error),
                    s.polydispersity,
                    t.elapsed().as_secs_f64()
                );
            }
            Err(e) => {
                ok = false;
                let _ = writeln!(body, "| {label} | failed: {e} | | | | | | | | |");
            }
        }
    }
    // Arcs of more than a semicircle: one bubble of the 4 x 4 lattice (theta = 10 deg, halfway
    // between phi0 and phim) loses five of its six films by merges, with a solve after each.
    let _ = writeln!(
        body,
        "\n**Arcs beyond a semicircle (a bubble almost detached).** One bubble of the 4 x 4 \
lattice at theta = 10 deg, halfway between phi0 and phim, loses its films one by one (merges \
with exact areas), each followed by a solve from there.\n\n| films left | converged | \
iterations | cond_1(KKT) est. | certified | valid | max area error | widest side half-angle (rad) \
|\n|---|---|---|---|---|---|---|---|"
    );
    match almost_detached() {
        Ok(rows) => {
            for r in &rows {
                let _ = writeln!(
                    body,
                    "| {} | {} | {} | {} | {} | {} | {} | {:.3} |",
                    r.0,
                    r.1,
                    r.2,
                    r.7,
                    r.3,
                    r.4,
                    super::report::e(r.5),
                    r.6
                );
                ok &= r.1 && r.4;
            }
            if let Some(last) = rows.last() {
                let _ = writeln!(
                    body,
                    "\nWith one film left the side is an arc of half-angle {:.3} rad ({:.0} deg of \
turning: beyond a semicircle); that state is converged and valid but not certified (its margin \
fails: a soft mode of the nearly free bubble).",
                    last.6,
                    2.0 * last.6.to_degrees()
                );
            }
        }
        Err(e) => {
            ok = false;
            let _ = writeln!(body, "| failed: {e} | | | | | | |");
        }
    }
    Section {
        name: "stiff-disordered",
        title: "Stiff disordered cases".into(),
        verdict: if ok { Verdict::Pass } else { Verdict::Fail },
        headline: "100-fold areas and large N, dry: certified minima; wet 100-fold at fixed topology: films vanish; arcs beyond a semicircle converge".into(),
        tolerance: "certified".into(),
        body,
        seconds: t0.elapsed().as_secs_f64(),
    }
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;

    /// A row of a sweep with only what [`wet_limit`] reads set (the harness's other tests
    /// set more over it).
    pub(in crate::harness) fn row(phi: Real, osmotic_pressure: Real, converged: bool) -> SweepRow {
        SweepRow {
            step: 0,
            phi,
            energy_per_bubble: 1.7,
            n_borders: 1,
            mean_border_area: 0.0,
            max_border_area: 0.0,
            pred_border_area: 0.0,
            merges: 0,
            splits: 0,
            detachments: 0,
            holds: 0,
            min_film_length: 0.1,
            osmotic_pressure,
            iterations: 1,
            converged,
            valid: true,
            max_force_residual: 0.0,
            max_area_error: 0.0,
            max_event_area_error: 0.0,
            wall_time_s: 0.0,
            tolerance: 1e-10,
        }
    }

    #[test]
    fn a_theta_0_stop_is_the_wet_limit_only_at_a_vanishing_osmotic_pressure() {
        // Bubbles of area 4: Pi sqrt(<A>) is twice Pi.
        let net = crate::network::hex::dry_network(4.0, 2, 2);
        let failed = SweepStop::SolveFailed {
            phi: 0.165,
            termination: crate::solver::Termination::MaxIterations,
        };
        let rows = [row(0.163, 0.004, true), row(0.164, 0.003, true), row(0.1645, -0.002, false)];
        // The last converged row counts, not the failed one: 2 * 0.003.
        assert_eq!(wet_limit(0.0, &failed, &rows, &net), Some(0.006));
        // Above the threshold (2 * 0.006 = 0.012): a failure.
        let high = [row(0.164, 0.006, true)];
        assert_eq!(wet_limit(0.0, &failed, &high, &net), None);
        // Not at theta > 0, not for a stop other than a failed solve.
        assert_eq!(wet_limit(1e-3, &failed, &rows, &net), None);
        let invalid = SweepStop::Invalid { phi: 0.165, defects: vec![] };
        assert_eq!(wet_limit(0.0, &invalid, &rows, &net), None);
        assert_eq!(wet_limit(0.0, &SweepStop::Completed, &rows, &net), None);
    }
}
