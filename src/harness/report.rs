//! Regenerate `REPORT.md`: one section per check with its numbers, tolerance, verdict and
//! run time, a summary table at the top. Every number comes from this run; the report
//! prints what the solver reports and never recomputes it.
//!
//! Sections (names for `--only`): `princen-energy`, `critical-fractions`, `lattice`, `dry`,
//! `extreme`, `timing`, `work-precision`. `--quick` runs a subset of each in well under two
//! minutes.

use super::princen::{self, THETAS_DEG};
use super::svg;
use super::theory;
use crate::energy::Tensions;
use crate::math::Real;
use crate::network::perturb::perturb;
use crate::solver::{self, descent, SolverParams};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Tolerances the report judges by (the gate's, from `tests/gate/princen.rs`).
pub const ENERGY_RTOL: Real = 1e-11;
pub const OSMOTIC_RTOL: Real = 1e-8;
pub const PHI0_PRESSURE_TOL: Real = 1e-9;
pub const PHI0_ENERGY_TOL: Real = 1e-6;
pub const PHIM_TOL: Real = 1e-9;

/// Options of a report run.
#[derive(Clone, Debug, Default)]
pub struct ReportOptions {
    pub quick: bool,
    pub only: Option<String>,
    /// Directory for figures and tables (default `validation/`).
    pub out_dir: PathBuf,
}

/// The verdict of one section.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    Pass,
    Fail,
    /// Measured, not judged (timings, studies).
    Info,
}

impl Verdict {
    fn label(self) -> &'static str {
        match self {
            Verdict::Pass => "pass",
            Verdict::Fail => "**FAIL**",
            Verdict::Info => "measured",
        }
    }
}

/// One section of the report.
pub struct Section {
    pub name: &'static str,
    pub title: String,
    pub verdict: Verdict,
    /// One line for the summary table: what was measured against what.
    pub headline: String,
    pub tolerance: String,
    pub body: String,
    pub seconds: Real,
}

pub(super) fn e(x: Real) -> String {
    if x.is_nan() {
        "–".into()
    } else if x == 0.0 {
        "0".into()
    } else {
        format!("{x:.1e}")
    }
}

fn median(v: &mut [Real]) -> Real {
    v.sort_by(|a, b| a.total_cmp(b));
    if v.is_empty() {
        Real::NAN
    } else {
        v[v.len() / 2]
    }
}

fn princen_energy(quick: bool) -> Section {
    let t0 = Instant::now();
    let thetas: Vec<Real> = if quick { vec![0.0, 2.6, 10.0, 29.5] } else { THETAS_DEG.to_vec() };
    let mut body = String::new();
    let _ = writeln!(
        body,
        "The minimal hexagonal cell (one bubble, two triangular borders), from a start whose \
vertices are moved by up to {:.0} % of the shortest edge and whose half-angles are bent (seed \
{}), solved to `|grad E - J^T p| <= 1e-12 E/N`, `|A - A0| <= 1e-13 A`. Error \
`E / E_Princen - 1` per bubble; osmotic pressure `Pi = (2 sum p_i A_i - E) / (2 A_box)` \
against `-(dE/dphi)(1 - phi)^2 / A`, relative to `max(|Pi|, gamma_f / R)`.\n",
        100.0 * princen::GATE_AMPLITUDE,
        princen::GATE_SEED
    );
    let _ = writeln!(body, "| theta (deg) | phi | E / E_P - 1 | Pi error | iterations | certified | valid | time (ms) |");
    let _ = writeln!(body, "|---|---|---|---|---|---|---|---|");
    let mut worst: Real = 0.0;
    let mut worst_pi: Real = 0.0;
    let mut fails = 0;
    let mut count = 0;
    for &theta in &thetas {
        for phi in princen::gate_phis(theta) {
            count += 1;
            let c = princen::energy_case(theta, phi, 1);
            let pi_err = (c.osmotic_pressure - c.osmotic_princen).abs()
                / c.osmotic_princen.abs().max(0.5 * std::f64::consts::PI.sqrt());
            let ok = c.converged
                && c.valid
                && c.certified
                && c.rel_error.abs() <= ENERGY_RTOL
                && pi_err <= OSMOTIC_RTOL;
            if !ok {
                fails += 1;
            }
            if c.rel_error.is_finite() {
                worst = worst.max(c.rel_error.abs());
            }
            if pi_err.is_finite() {
                worst_pi = worst_pi.max(pi_err);
            }
            let _ = writeln!(
                body,
                "| {theta} | {phi:.6} | {} | {} | {} | {} | {} | {:.2} |{}",
                e(c.rel_error),
                e(pi_err),
                c.iterations,
                c.certified,
                c.valid,
                1e3 * c.wall_time_s,
                if ok { "" } else { " **fails**" }
            );
        }
    }
    Section {
        name: "princen-energy",
        title: "Energy and osmotic pressure against Princen".into(),
        verdict: if fails == 0 { Verdict::Pass } else { Verdict::Fail },
        headline: format!(
            "{count} cases, {fails} failing; worst |E/E_P - 1| = {}, worst Pi error = {}",
            e(worst),
            e(worst_pi)
        ),
        tolerance: format!("{} / {}", e(ENERGY_RTOL), e(OSMOTIC_RTOL)),
        body,
        seconds: t0.elapsed().as_secs_f64(),
    }
}

fn critical_fractions(quick: bool) -> Section {
    let t0 = Instant::now();
    let thetas: Vec<Real> = if quick { vec![0.0, 6.26, 25.0] } else { THETAS_DEG.to_vec() };
    let mut body = String::from(
        "Recovered from the simulation alone (unperturbed minimal cell): `phim` by secant steps \
on the film length from below and a quadratic extrapolation to zero; `phi0` as the zero of the \
simulated osmotic pressure (Illinois regula falsi) and as the minimum of the simulated energy \
(golden section, then a parabola). At theta = 0, phi0 = phim: the films vanish at the root.\n\n\
| theta (deg) | phim exact | phim error | solves | phi0 exact | phi0(Pi) error | solves | phi0(E) error | solves |\n|---|---|---|---|---|---|---|---|---|\n",
    );
    let mut ok = true;
    let (mut w_m, mut w_p, mut w_e): (Real, Real, Real) = (0.0, 0.0, 0.0);
    for &theta in &thetas {
        let th = theta.to_radians();
        let pm = princen::phim_from_film(theta);
        let pm_err = pm.map_or(Real::NAN, |r| r.phi - theory::phim(th));
        ok &= pm_err.abs() <= PHIM_TOL;
        w_m = w_m.max(pm_err.abs());
        let (p, en) = match (theta > 0.0, pm) {
            (true, Some(pm)) => (
                princen::phi0_from_pressure(theta, pm.phi),
                princen::phi0_from_energy(theta, pm.phi),
            ),
            _ => (None, None),
        };
        let p_err = p.map_or(Real::NAN, |r| r.phi - theory::phi0(th));
        let e_err = en.map_or(Real::NAN, |r| r.phi - theory::phi0(th));
        if theta > 0.0 {
            ok &= p_err.abs() <= PHI0_PRESSURE_TOL && e_err.abs() <= PHI0_ENERGY_TOL;
            w_p = w_p.max(p_err.abs());
            w_e = w_e.max(e_err.abs());
        }
        let _ = writeln!(
            body,
            "| {theta} | {:.12} | {} | {} | {:.12} | {} | {} | {} | {} |",
            theory::phim(th),
            e(pm_err),
            pm.map_or(0, |r| r.solves),
            theory::phi0(th),
            e(p_err),
            p.map_or(0, |r| r.solves),
            e(e_err),
            en.map_or(0, |r| r.solves)
        );
    }
    Section {
        name: "critical-fractions",
        title: "phi0(theta) and phim(theta) recovered by simulation".into(),
        verdict: if ok { Verdict::Pass } else { Verdict::Fail },
        headline: format!(
            "worst errors: phim {}, phi0 from Pi {}, phi0 from E {}",
            e(w_m),
            e(w_p),
            e(w_e)
        ),
        tolerance: format!("{} / {} / {}", e(PHIM_TOL), e(PHI0_PRESSURE_TOL), e(PHI0_ENERGY_TOL)),
        body,
        seconds: t0.elapsed().as_secs_f64(),
    }
}

fn lattice(quick: bool) -> Section {
    let t0 = Instant::now();
    let thetas: Vec<Real> = if quick { vec![10.0] } else { vec![2.6, 6.26, 10.0, 25.0] };
    let mut body = String::from(
        "16 x 16 lattice (256 bubbles). Below phi0(theta): from a 5 % perturbation (seed 3), \
energy per bubble against the minimal cell's. Between phi0(theta) and phim(theta): \
unperturbed, the homogeneous metastable state, certified a local minimum.\n\n\
| theta (deg) | phi | start | E / E_cell - 1 | iterations | certified | valid | time (ms) |\n|---|---|---|---|---|---|---|---|\n",
    );
    let mut ok = true;
    let mut worst: Real = 0.0;
    for &theta in &thetas {
        let th = theta.to_radians();
        let (p0, pm) = (theory::phi0(th), theory::phim(th));
        for (phi, pert) in [(0.5 * p0, Some((0.05, 3))), (0.5 * (p0 + pm), None)] {
            let cell = princen::solve(theta, phi, 1, None);
            let lat = princen::solve(theta, phi, 16, pert);
            let (Some(cell), Some(lat)) = (cell, lat) else {
                ok = false;
                continue;
            };
            let d = lat.summary.energy_per_bubble / cell.summary.energy_per_bubble - 1.0;
            let good = lat.summary.converged
                && lat.summary.valid
                && lat.summary.certified_minimum
                && d.abs() <= ENERGY_RTOL;
            ok &= good;
            worst = worst.max(d.abs());
            let _ = writeln!(
                body,
                "| {theta} | {phi:.6} | {} | {} | {} | {} | {} | {:.1} |",
                if pert.is_some() { "5 % perturbed" } else { "unperturbed" },
                e(d),
                lat.summary.iterations,
                lat.summary.certified_minimum,
                lat.summary.valid,
                1e3 * lat.summary.wall_time_s
            );
        }
    }
    Section {
        name: "lattice",
        title: "16 x 16 lattice: general solver, symmetric answer".into(),
        verdict: if ok { Verdict::Pass } else { Verdict::Fail },
        headline: format!("worst |E/E_cell - 1| = {}", e(worst)),
        tolerance: e(ENERGY_RTOL),
        body,
        seconds: t0.elapsed().as_secs_f64(),
    }
}

fn dry() -> Section {
    let t0 = Instant::now();
    let mut body = String::from(
        "Dry hexagons from a 5 % perturbation: energy per bubble / (2 gamma_f sqrt A) against \
12^(1/4).\n\n| cells | A | ratio / 12^(1/4) - 1 | iterations | certified |\n|---|---|---|---|---|\n",
    );
    let mut ok = true;
    let mut worst: Real = 0.0;
    for (cells, area) in [(1u32, 1.0), (4, 2.5), (16, 1.0)] {
        let mut sc = princen::hex_scene(0.0, None, cells, Some((0.05, 2)));
        sc.bubble_area = area;
        match super::run::run(&sc) {
            Ok(o) => {
                let d = o.summary.energy_per_bubble / area.sqrt() / 12f64.powf(0.25) - 1.0;
                let good = o.summary.converged && o.summary.certified_minimum && d.abs() < 1e-12;
                ok &= good;
                worst = worst.max(d.abs());
                let _ = writeln!(
                    body,
                    "| {cells} x {cells} | {area} | {} | {} | {} |",
                    e(d),
                    o.summary.iterations,
                    o.summary.certified_minimum
                );
            }
            Err(_) => ok = false,
        }
    }
    Section {
        name: "dry",
        title: "Dry hexagons".into(),
        verdict: if ok { Verdict::Pass } else { Verdict::Fail },
        headline: format!("worst {}", e(worst)),
        tolerance: "1e-12".into(),
        body,
        seconds: t0.elapsed().as_secs_f64(),
    }
}

/// The KKT condition estimate of a solved state, for a table cell.
pub(crate) fn condition(
    net: &crate::network::Network,
    theta_deg: Real,
    rep: &solver::SolveReport,
) -> String {
    let t = Tensions::from_theta(theta_deg.to_radians());
    match solver::kkt_condition(net, &t, &rep.pressures) {
        Ok(c) => format!("{c:.1e}"),
        Err(err) => format!("singular to round-off ({err})"),
    }
}

fn extreme() -> Section {
    let t0 = Instant::now();
    let mut body = String::from(
        "Stiff and extreme minimal-cell cases from the 5 % perturbed start. Each converges and \
is checked against Princen, or the row says what failed. cond_1(KKT) is Hager's estimate of \
the 1-norm condition number of the final state's KKT matrix `[[W, J^T], [J, 0]]` (areas only, \
contacts left out).\n\n\
| case | theta (deg) | phi | E / E_P - 1 | iterations | cond_1(KKT) est. | certified | valid | film length | outcome |\n|---|---|---|---|---|---|---|---|---|---|\n",
    );
    let mut ok = true;
    let th299 = 29.9_f64.to_radians();
    let cases: Vec<(&str, Real, Real)> = vec![
        ("theta = 0 exactly", 0.0, 0.05),
        ("theta = 29.9 deg", 29.9, 0.05),
        ("tiny borders, phi = 1e-8", 6.26, 1e-8),
        ("1 - phi/phim = 1e-6", 6.26, theory::phim(6.26_f64.to_radians()) * (1.0 - 1e-6)),
        ("1 - phi/phim = 1e-6 at 29.9 deg", 29.9, theory::phim(th299) * (1.0 - 1e-6)),
    ];
    for (name, theta, phi) in cases {
        let c = princen::energy_case(theta, phi, 1);
        let out =
            princen::solve(theta, phi, 1, Some((princen::GATE_AMPLITUDE, princen::GATE_SEED)));
        let film = out.as_ref().map_or(Real::NAN, |o| o.summary.min_film_length);
        let cond =
            out.as_ref().map_or("–".to_string(), |o| condition(&o.network, theta, &o.report));
        let good = c.converged && c.valid && c.rel_error.abs() <= ENERGY_RTOL;
        ok &= good;
        let _ = writeln!(
            body,
            "| {name} | {theta} | {phi:.3e} | {} | {} | {cond} | {} | {} | {} | {} |",
            e(c.rel_error),
            c.iterations,
            c.certified,
            c.valid,
            e(film),
            if good { "pass".to_string() } else { format!("**fails**: {}", c.termination) }
        );
    }
    Section {
        name: "extreme",
        title: "Stiff and extreme cases".into(),
        verdict: if ok { Verdict::Pass } else { Verdict::Fail },
        headline: "theta = 0, 29.9 deg, phi = 1e-8, films about to vanish".into(),
        tolerance: e(ENERGY_RTOL),
        body,
        seconds: t0.elapsed().as_secs_f64(),
    }
}

/// The timing and work-precision start: the hexagonal scene with a 5 % perturbation
/// (seed 1), swapped tangents put back in order, as `run::run` does.
fn perturbed_start(cells: u32, theta: Real, phi: Real) -> crate::network::Network {
    let sc = princen::hex_scene(theta, Some(phi), cells, Some((0.05, 1)));
    let mut base = super::run::build(&sc).expect("hexagonal build");
    let d = 0.05 * base.shortest_chord();
    perturb(&mut base, d, sc.perturb.alpha_amplitude, 1);
    crate::network::order::repair_vertex_order(&mut base, 1e-3);
    base
}

/// Median wall time of `reps` solves of the same perturbed start.
fn time_solves(
    cells: u32,
    theta: Real,
    phi: Real,
    reps: usize,
    params: &SolverParams,
) -> (Real, usize, Real) {
    let base = perturbed_start(cells, theta, phi);
    let t = Tensions::from_theta(theta.to_radians());
    let mut times = Vec::new();
    let mut its = 0;
    let mut err = Real::NAN;
    for _ in 0..reps {
        let mut n = base.clone();
        let t0 = Instant::now();
        let r = solver::minimise(&mut n, &t, params);
        times.push(t0.elapsed().as_secs_f64());
        its = r.iterations;
        err = r.energy
            / (cells * cells) as Real
            / theory::energy_per_bubble(phi, theta.to_radians(), 1.0)
            - 1.0;
    }
    (median(&mut times), its, err)
}

fn timing(quick: bool) -> Section {
    let t0 = Instant::now();
    let reps = if quick { 3 } else { 11 };
    let mut body = format!(
        "Median wall time of {reps} solves (one core, sequential faer) from the same 5 % \
perturbed start, theta = 6.26 deg, phi = 0.03. Surface Evolver 2.70 on the same machine class \
(CPU seconds, `reference-data/surface-evolver/`): 256 bubbles `g 100` + `hessian_seek` to 1e-9 \
in 0.7-1.1 s; plain `g` 2.5e-9 after 23 s.\n\n\
| foam | bubbles | to tolerance (ms) | iterations | with certification (ms) | E / E_P - 1 |\n|---|---|---|---|---|---|\n"
    );
    let mut rows = vec![(1u32, 1usize), (2, 4), (16, 256)];
    if quick {
        rows.truncate(2);
    }
    for (cells, nb) in rows {
        let plain = SolverParams { certify: false, ..SolverParams::default() };
        let (t_plain, its, err) = time_solves(cells, 6.26, 0.03, reps, &plain);
        let (t_cert, _, _) = time_solves(cells, 6.26, 0.03, reps, &SolverParams::default());
        let _ = writeln!(
            body,
            "| {cells} x {cells} | {nb} | {:.3} | {its} | {:.3} | {} |",
            1e3 * t_plain,
            1e3 * t_cert,
            e(err)
        );
    }
    body.push_str(&hot_paths(quick));
    Section {
        name: "timing",
        title: "Run time of the Princen scenes".into(),
        verdict: Verdict::Info,
        headline: "see table (targets: cell <= 1 ms, 16 x 16 <= 50 ms)".into(),
        tolerance: "–".into(),
        body,
        seconds: t0.elapsed().as_secs_f64(),
    }
}

/// Median of `reps` wall times of `f` (seconds).
fn median_time(reps: usize, mut f: impl FnMut()) -> Real {
    let mut t: Vec<Real> = (0..reps.max(1))
        .map(|_| {
            let t0 = Instant::now();
            f();
            t0.elapsed().as_secs_f64()
        })
        .collect();
    t.sort_by(Real::total_cmp);
    t[t.len() / 2]
}

/// The hot paths of the criterion benches (`benches/solver.rs`, `benches/disordered.rs`),
/// timed in this run (one core, sequential faer): a table for the timing section.
fn hot_paths(quick: bool) -> String {
    use crate::energy::{assemble, Dofs, Level};
    use crate::network::VertexId;
    faer::set_global_parallelism(faer::Par::Seq);
    let reps = if quick { 3 } else { 11 };
    let mut out = format!(
        "\nThe hot paths of the criterion benches, timed in this run (median of {reps}, one \
core):\n\n| what | size | median |\n|---|---|---|\n"
    );
    let net = perturbed_start(16, 6.26, 0.05);
    let t = Tensions::from_theta(6.26_f64.to_radians());
    let dofs = Dofs::new(&net, &t, VertexId(0));
    let p = vec![0.3; dofs.m()];
    let asm = assemble(&net, &dofs, Level::Hessian, Some(&p));
    let ta = median_time(reps, || {
        std::hint::black_box(assemble(&net, &dofs, Level::Hessian, Some(&p)).energy);
    });
    let _ = writeln!(
        out,
        "| Hessian assembly | 16 x 16 lattice, {} unknowns | {:.3} ms |",
        dofs.n,
        1e3 * ta
    );
    let (n, m) = (dofs.n, dofs.m());
    let kkt = solver::kkt_triplets(&asm.hess, &asm.jac, n, m, 0.0);
    let rhs = vec![1.0; n + m];
    let mut solver = solver::linalg::SymmetricSolver::new();
    let tk = median_time(reps, || {
        std::hint::black_box(solver.solve_kkt(n + m, n, &kkt, &rhs, true).is_ok());
    });
    let _ = writeln!(out, "| KKT factorisation + solve | 16 x 16 lattice | {:.3} ms |", 1e3 * tk);
    out.push_str(&step_scaling(quick));
    out
}

/// Sizes of the cost-per-step table (the last one run once: its relaxation, first solve and
/// step take about 30, 55 and 75 s on one core).
const SCALING_SIZES: [usize; 4] = [100, 400, 1500, 10_000];

/// How the cost of a sweep step grows with the number of bubbles: a table for the timing
/// section (medians of 3, one run at 10^4).
fn step_scaling(quick: bool) -> String {
    let sizes: &[usize] = if quick { &SCALING_SIZES[..1] } else { &SCALING_SIZES };
    let mut out = String::from(
        "\nCost of one sweep step against the number of bubbles (a seed-1 Poisson-Voronoi foam \
relaxed dry, decorated at phi = 0.001 and solved there with its events, then stepped to 0.002; \
theta = 6.26 deg, one core; medians of 3, one run at 10^4). The exponent is \
`log(t / t_prev) / log(N / N_prev)` of the step's time. At this liquid fraction the events \
are holds; the steps past phi = 0.03 make merges and splits and cost more (README, speed). \
The step's Newton iterations are counted by kind of solve (`sweep::take_solve_costs`: whole-foam \
solves, those that bisect the step to locate its events, and the local solves of an event's \
neighbourhood), and the last column is the wall time of one whole-foam iteration (of both whole-foam kinds; assembly, \
factorisation, line search), so that a growth of the step's cost can be told apart into more \
iterations and dearer ones.\n\n\
| bubbles | dry relaxation (s) | first solve at 0.001 (s) | step 0.001 -> 0.002 (s) | holds in the step | exponent | Newton iterations: whole-foam / bisection / local | ms per whole-foam iteration |\n|---|---|---|---|---|---|---|---|\n",
    );
    let mut prev: Option<(usize, Real)> = None;
    for &nb in sizes {
        let reps = if nb > 2000 { 1 } else { 3 };
        match sweep_step_time(nb, reps) {
            Ok(m) => {
                let exponent = prev.map_or("–".to_string(), |(n0, t0)| {
                    format!("{:.2}", (m.step / t0).ln() / (nb as Real / n0 as Real).ln())
                });
                let c = &m.costs;
                let whole = c.whole + c.bisection;
                let _ = writeln!(
                    out,
                    "| {nb} | {:.2} | {:.2} | {:.2} | {} | {exponent} | {} / {} / {} | {:.1} |",
                    m.relax,
                    m.first,
                    m.step,
                    m.holds,
                    c.whole.iterations,
                    c.bisection.iterations,
                    c.local.iterations,
                    1e3 * whole.seconds_per_iteration()
                );
                prev = Some((nb, m.step));
            }
            Err(e) => {
                let _ = writeln!(out, "| {nb} | not measured: {e} | | | | | | |");
            }
        }
    }
    out
}

/// The times of [`sweep_step_time`] (seconds) and the holds of the step.
struct StepTimes {
    relax: Real,
    first: Real,
    step: Real,
    holds: usize,
    /// The solves of the step's last run.
    costs: crate::sweep::SolveCosts,
}

/// Medians of `reps` of the dry relaxation of a seed-1 Poisson-Voronoi foam of `nb` bubbles,
/// of the solve of its decoration at 0.001 and of one sweep step from there (as
/// `benches/disordered.rs`).
fn sweep_step_time(nb: usize, reps: usize) -> Result<StepTimes, String> {
    use crate::network::disorder::{voronoi_dry, AreaDistribution, DisorderSpec, PointProcess};
    use crate::sweep::{self, SweepParams, SweepStop};
    let spec = DisorderSpec {
        n_bubbles: nb,
        seed: 1,
        points: PointProcess::Poisson,
        areas: AreaDistribution::Cells,
    };
    let foam = voronoi_dry(&spec).map_err(|e| e.to_string())?;
    let dry_t = Tensions::from_theta(0.0);
    let topo = crate::topology::TopologyParams::default();
    let mut dry = foam.clone();
    let relax = median_time(reps, || {
        dry = foam.clone();
        let _ = crate::topology::relax_dry(&mut dry, &dry_t, &SolverParams::default(), &topo);
    });
    let theta = 6.26_f64.to_radians();
    let t = Tensions::from_theta(theta);
    let alpha = super::run::decoration_alpha(theta);
    let decorated =
        crate::network::decorate::wet_from_dry(&dry, 0.001, alpha).ok_or("the decoration fails")?;
    let params =
        SweepParams { phi_start: 0.001, phi_end: 0.002, step: 0.001, ..SweepParams::default() };
    let first = SweepParams { phi_end: 0.001, ..params.clone() };
    let mut start = decorated.clone();
    let mut stop = SweepStop::Completed;
    let first_t = median_time(reps, || {
        start = decorated.clone();
        stop = sweep::sweep(&mut start, &t, &first, |_, _| {});
    });
    if stop != SweepStop::Completed {
        return Err(format!("the start at 0.001 does not solve: {stop:?}"));
    }
    let mut holds = 0;
    let mut costs = sweep::SolveCosts::default();
    let step = median_time(reps, || {
        let mut net = start.clone();
        let p = SweepParams { start_index: 1, ..params.clone() };
        (stop, costs) =
            sweep::measure_solves(|| sweep::sweep(&mut net, &t, &p, |row, _| holds = row.holds));
    });
    if stop != SweepStop::Completed {
        return Err(format!("the step stops: {stop:?}"));
    }
    Ok(StepTimes { relax, first: first_t, step, holds, costs })
}

/// One measured Surface Evolver point: `(method, iterations, cpu_s, |rel_error|)`.
pub type SePoint = (String, usize, Real, Real);

/// One point of a work-precision diagram.
#[derive(Clone, Debug)]
pub struct WorkPoint {
    pub method: String,
    pub setting: String,
    pub iterations: usize,
    pub seconds: Real,
    pub error: Real,
}

/// Newton over a ladder of tolerances and gradient descent over a ladder of iteration caps,
/// from the same perturbed start.
pub fn work_precision(cells: u32, theta: Real, phi: Real, quick: bool) -> Vec<WorkPoint> {
    let base = perturbed_start(cells, theta, phi);
    let t = Tensions::from_theta(theta.to_radians());
    let exact = theory::energy_per_bubble(phi, theta.to_radians(), 1.0);
    ladders(&base, &t, exact, quick)
}

/// The first step of a disordered sweep: a relaxed 100-bubble Poisson-Voronoi foam (seed 1)
/// decorated at phi = 0.001 and solved there (theta = 6.26 deg), at fixed topology (no film
/// vanishes in this solve). The error is against a Newton solve to 1e-13. Returns the points
/// and the reference `E/N`, or why the reference did not converge.
pub fn work_precision_disordered(quick: bool) -> Result<(Vec<WorkPoint>, Real), String> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("validation/scenes/voronoi-wet.toml");
    let sets: Vec<String> =
        ["foam.n_bubbles=100", "foam.seed=1", "physics.theta_deg=6.26", "physics.phi=0.001"]
            .iter()
            .map(|s| s.to_string())
            .collect();
    let sc = super::scene::load(&path, &sets).map_err(|e| e.to_string())?;
    let base = super::run::build(&sc)?;
    let t = Tensions::from_theta(sc.theta());
    let mut reference = base.clone();
    let tight = SolverParams { tolerance: 1e-13, certify: false, ..SolverParams::default() };
    let r = solver::minimise(&mut reference, &t, &tight);
    if !r.converged() {
        return Err(format!("the reference solve: {:?}", r.termination));
    }
    let exact = r.energy / base.n_bubbles() as Real;
    Ok((ladders(&base, &t, exact, quick), exact))
}

/// Newton over a ladder of tolerances and gradient descent over a ladder of iteration caps
/// from `base`, errors `|E/N / exact - 1|`.
fn ladders(
    base: &crate::network::Network,
    t: &Tensions,
    exact: Real,
    quick: bool,
) -> Vec<WorkPoint> {
    let nb = base.n_bubbles() as Real;
    let mut out = Vec::new();
    for tol in [1e-2, 1e-4, 1e-6, 1e-8, 1e-10, 1e-12] {
        let params = SolverParams {
            tolerance: tol,
            area_tolerance: 0.1 * tol,
            certify: false,
            ..SolverParams::default()
        };
        let mut times = Vec::new();
        let mut last = None;
        for _ in 0..if quick { 1 } else { 5 } {
            let mut n = base.clone();
            let t0 = Instant::now();
            let r = solver::minimise(&mut n, t, &params);
            times.push(t0.elapsed().as_secs_f64());
            last = Some(r);
        }
        let r = last.expect("ran");
        out.push(WorkPoint {
            method: "wetfoam Newton".into(),
            setting: format!("tol {tol:.0e}"),
            iterations: r.iterations,
            seconds: median(&mut times),
            error: (r.energy / nb / exact - 1.0).abs(),
        });
    }
    let caps: &[usize] = if quick { &[10, 100] } else { &[3, 10, 30, 100, 300, 1000, 3000] };
    for &cap in caps {
        let params = SolverParams {
            max_iterations: cap,
            tolerance: 1e-14,
            area_tolerance: 1e-15,
            certify: false,
            ..SolverParams::default()
        };
        let mut n = base.clone();
        let r = descent::minimise_gradient(&mut n, t, &params);
        out.push(WorkPoint {
            method: "gradient descent (SE-style g)".into(),
            setting: format!("{cap} iterations"),
            iterations: r.iterations,
            seconds: r.wall_time_s,
            error: (r.energy / nb / exact - 1.0).abs(),
        });
    }
    out
}

/// Surface Evolver's measured points at `(theta, phi, n_bubbles)` from the reference CSV:
/// `(method, iterations, cpu_s, |rel_error|)`.
pub fn surface_evolver_points(theta: Real, phi: Real, n_bubbles: usize) -> Vec<SePoint> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("reference-data/surface-evolver/hexagonal-wet-foam.csv");
    let Ok(mut rdr) = csv::Reader::from_path(&path) else {
        return Vec::new();
    };
    let mut out = Vec::new();
    for rec in rdr.records().flatten() {
        let get = |k: usize| rec.get(k).unwrap_or("");
        let num = |k: usize| get(k).parse::<Real>().unwrap_or(Real::NAN);
        if (num(0) - theta).abs() < 1e-9
            && (num(1) - phi).abs() < 1e-9
            && get(9) == n_bubbles.to_string()
            && get(10) == "perturbed"
            && (get(2) == "g" || get(2) == "g+seek")
        {
            out.push((get(2).to_string(), num(3) as usize, num(4), num(7).abs()));
        }
    }
    out
}

fn work_precision_section(opts: &ReportOptions) -> Section {
    let quick = opts.quick;
    let t0 = Instant::now();
    let mut wp_plots: Vec<WorkDiagram> = Vec::new();
    let (theta, phi) = (6.26, 0.03);
    let mut body = format!(
        "Error `|E/E_P - 1|` against wall time at theta = {theta} deg, phi = {phi}, from a 5 % \
perturbed start: wetfoam's Newton over a ladder of force tolerances (median of 5), a projected \
gradient descent in the style of Surface Evolver's `g` over a ladder of iteration counts, and \
Surface Evolver 2.70's own measured points (`g`, and `g 50/100` + `hessian_seek`; CPU seconds, \
their perturbation: border corners moved by up to 5 % of the dry film length).\n"
    );
    for (cells, nb) in [(2u32, 4usize), (16, 256)] {
        if quick && cells == 16 {
            continue;
        }
        let pts = work_precision(cells, theta, phi, quick);
        let _ = writeln!(body, "\n**{nb} bubbles** ({cells} x {cells})\n\n| method | setting | iterations | time (s) | error |\n|---|---|---|---|---|");
        work_rows(&mut body, &pts);
        let se = surface_evolver_points(theta, phi, nb);
        wp_plots.push(WorkDiagram {
            name: format!("work-precision-{nb}"),
            what: format!("{nb} bubbles, theta = {theta} deg, phi = {phi}"),
            y_label: "|E / E_Princen - 1|",
            pts,
            se: se.clone(),
        });
        // Summarise SE: for each method, the last point and the first reaching 1e-9.
        for method in ["g", "g+seek"] {
            let pts: Vec<_> = se.iter().filter(|p| p.0 == method).collect();
            if let Some(last) = pts.last() {
                let first_9 = pts.iter().find(|p| p.3 <= 1e-9);
                let _ = writeln!(
                    body,
                    "| Surface Evolver | `{method}` last | {} | {:.2e} | {} |",
                    last.1,
                    last.2,
                    e(last.3)
                );
                if let Some(f) = first_9 {
                    let _ = writeln!(
                        body,
                        "| Surface Evolver | `{method}` first <= 1e-9 | {} | {:.2e} | {} |",
                        f.1,
                        f.2,
                        e(f.3)
                    );
                }
            }
        }
    }
    if !quick {
        match work_precision_disordered(quick) {
            Ok((pts, exact)) => {
                let _ = writeln!(body, "\n**One disordered sweep step** (100 bubbles: a relaxed Poisson-Voronoi foam, seed 1, decorated at phi = 0.001 and solved there, theta = 6.26 deg; error against a Newton solve to 1e-13, E/N = {exact:.15}; no Surface Evolver points)\n\n| method | setting | iterations | time (s) | error |\n|---|---|---|---|---|");
                work_rows(&mut body, &pts);
                wp_plots.push(WorkDiagram {
                    name: "work-precision-100".into(),
                    what: "a 100-bubble disordered foam, theta = 6.26 deg, phi = 0.001".into(),
                    y_label: "|E / E_ref - 1|",
                    pts,
                    se: Vec::new(),
                });
            }
            Err(why) => {
                let _ = writeln!(body, "\n**One disordered sweep step**: not measured: {why}\n");
            }
        }
    }
    for WorkDiagram { name, what, y_label, pts, se } in &wp_plots {
        let series = |m: &str| -> Vec<(Real, Real)> {
            pts.iter()
                .filter(|p| p.method.starts_with(m))
                .map(|p| (p.seconds, p.error.max(1e-17)))
                .collect()
        };
        let se_series = |m: &str| -> Vec<(Real, Real)> {
            se.iter().filter(|p| p.0 == m && p.2 > 0.0).map(|p| (p.2, p.3.max(1e-17))).collect()
        };
        let plot = svg::Plot::new(format!("Error against run time, {what}"))
            .x_label("wall / CPU time (s)")
            .y_label(*y_label)
            .x_log(true)
            .y_log(true)
            .series(svg::Series::line_markers(
                "wetfoam Newton (tolerance ladder)",
                series("wetfoam"),
                svg::Marker::Circle,
            ))
            .series(svg::Series::line_markers(
                "gradient descent, SE-style g",
                series("gradient"),
                svg::Marker::Square,
            ))
            .series(svg::Series::line("Surface Evolver g", se_series("g")))
            .series(svg::Series::line("Surface Evolver g + hessian_seek", se_series("g+seek")))
            .legend(svg::Legend::TopRight);
        let file = format!("{name}.svg");
        if write_figure(&opts.out_dir, &file, &plot.to_svg(720.0, 480.0)).is_ok() {
            let alt = name.replacen("precision-", "precision ", 1);
            let _ = writeln!(body, "\n![{alt}](validation/figures/{file})\n");
        }
    }
    Section {
        name: "work-precision",
        title: "Error against run time".into(),
        verdict: Verdict::Info,
        headline: "Newton vs gradient descent vs Surface Evolver".into(),
        tolerance: "–".into(),
        body,
        seconds: t0.elapsed().as_secs_f64(),
    }
}

/// One work-precision diagram: figure name, what it shows, its error axis, our points and
/// Surface Evolver's.
struct WorkDiagram {
    name: String,
    what: String,
    y_label: &'static str,
    pts: Vec<WorkPoint>,
    se: Vec<SePoint>,
}

/// The rows of a work-precision table: method, setting, iterations, time, error.
fn work_rows(body: &mut String, pts: &[WorkPoint]) {
    for p in pts {
        let _ = writeln!(
            body,
            "| {} | {} | {} | {:.2e} | {} |",
            p.method,
            p.setting,
            p.iterations,
            p.seconds,
            e(p.error)
        );
    }
}

type SectionFn = fn(&ReportOptions) -> Section;

fn sections() -> Vec<(&'static str, SectionFn)> {
    vec![
        ("princen-energy", (|o| princen_energy(o.quick)) as SectionFn),
        ("critical-fractions", |o| critical_fractions(o.quick)),
        ("lattice", |o| lattice(o.quick)),
        ("dry", |_| dry()),
        ("extreme", |_| extreme()),
        ("timing", |o| timing(o.quick)),
        ("work-precision", work_precision_section),
        ("figures", figures),
        ("wet-ordered", super::wet_report::ordered),
        ("wet-disordered", super::wet_report::disordered),
        ("sweeps-1500", super::sweeps_1500::section),
        ("corrections", super::corrections::section),
        ("wet-cluster", super::cluster_report::section),
        ("wet-polydisperse", super::wet_report::polydisperse),
        ("wet-seeds", super::seed_spread::section),
        ("stiff-disordered", super::wet_report::stiff),
    ]
}

/// Where a report goes when no file is named: `REPORT.md` for the whole report, else
/// `REPORT-quick.md`, `REPORT-<section>.md` or `REPORT-<section>-quick.md` (a partial report
/// never replaces the whole one).
pub fn default_output(only: Option<&str>, quick: bool) -> PathBuf {
    let quick = if quick { "-quick" } else { "" };
    match only {
        None if quick.is_empty() => PathBuf::from("REPORT.md"),
        None => PathBuf::from("REPORT-quick.md"),
        Some(name) => PathBuf::from(format!("REPORT-{name}{quick}.md")),
    }
}

/// Names accepted by `--only`.
pub fn section_names() -> Vec<&'static str> {
    sections().into_iter().map(|s| s.0).collect()
}

/// The header's claim, which a report with sections replaced since (`--into`) qualifies.
const EVERY_NUMBER: &str = "Every number below comes from this run.";
/// The qualified claim; a list of the later runs follows the paragraph.
const EVERY_NUMBER_BUT: &str =
    "Every number below comes from this run, except in the sections replaced since (listed below).";
/// The head of that list.
const REPLACED_SINCE: &str = "Replaced since:";

/// The command that generates a report with `opts`.
fn command_line(opts: &ReportOptions) -> String {
    format!(
        "cargo run --release -- report{}{}",
        if opts.quick { " --quick" } else { "" },
        opts.only.as_ref().map_or(String::new(), |o| format!(" --only {o}"))
    )
}

/// A section's line in the summary table.
fn summary_row(s: &Section) -> String {
    format!(
        "| [{}](#{}) | {} | {} | {} | {:.1} |",
        s.title,
        s.name,
        s.headline.replace("|", "\\|"),
        s.tolerance,
        s.verdict.label(),
        s.seconds
    )
}

/// The summary table of `rows` (each a [`summary_row`]) and the line naming the failing checks.
fn summary(rows: &[String]) -> String {
    let mut md = String::from(
        "## Summary\n\n| check | measured | tolerance | verdict | time (s) |\n|---|---|---|---|---|\n",
    );
    for r in rows {
        md.push_str(r);
        md.push('\n');
    }
    let fail = format!("| {} |", Verdict::Fail.label());
    let failing: Vec<&str> = rows
        .iter()
        .filter(|r| r.contains(&fail))
        .filter_map(|r| r.strip_prefix("| [").and_then(|r| r.split("](#").next()))
        .collect();
    if failing.is_empty() {
        md.push_str("\nAll judged checks pass.\n\n");
    } else {
        let _ = writeln!(md, "\n**Failing checks:** {}.\n", failing.join("; "));
    }
    md
}

/// A section as the report writes it, from its anchor on.
fn section_text(s: &Section) -> String {
    format!(
        "<a id=\"{}\"></a>\n## {}\n\nVerdict: {}. Time {:.1} s.\n\n{}\n",
        s.name,
        s.title,
        s.verdict.label(),
        s.seconds,
        s.body
    )
}

/// The anchor name of a summary row (`| [title](#name) | ...`).
fn row_name(row: &str) -> Option<&str> {
    row.split("](#").nth(1).and_then(|r| r.split(')').next())
}

/// `old`, a whole report, with the sections of `done` put in: each replaces the section of
/// its name and its summary line, or is added in the report's order of sections. The header
/// names the run (`command`, `seconds`). Sections of `old` that `done` does not replace are
/// kept as they were, figures included.
fn merge_report(
    old: &str,
    done: &[Section],
    command: &str,
    seconds: Real,
) -> Result<String, String> {
    let at = old.find("## Summary\n").ok_or("no '## Summary' heading: not a wetfoam report")?;
    let mut header = old[..at].trim_end().to_string();
    if header.contains(EVERY_NUMBER) {
        header = header.replacen(EVERY_NUMBER, EVERY_NUMBER_BUT, 1);
        let _ = write!(header, "\n\n{REPLACED_SINCE}");
    } else if !header.contains(REPLACED_SINCE) {
        return Err("the header does not say which run made it: not a whole wetfoam report".into());
    }
    let names: Vec<&str> = done.iter().map(|s| s.name).collect();
    // An earlier run whose sections this run all replaces leaves the list.
    let superseded = |line: &str| {
        line.starts_with("* `")
            && line
                .rsplit("s: ")
                .next()
                .and_then(|l| l.strip_suffix('.'))
                .is_some_and(|l| l.split(", ").all(|n| names.contains(&n)))
    };
    header = header.lines().filter(|l| !superseded(l)).collect::<Vec<_>>().join("\n");
    let _ = write!(
        header,
        "\n* `{command}` (wetfoam {}), {seconds:.0} s: {}.\n\n",
        env!("CARGO_PKG_VERSION"),
        names.join(", ")
    );
    let rest = &old[at..];
    // (The summary table's rows only: a section's own tables may start with a link too.)
    let old_summary = rest.split("<a id=\"").next().unwrap_or_default();
    let old_rows: Vec<&str> = old_summary.lines().filter(|l| l.starts_with("| [")).collect();
    // The old sections by name, each from its anchor to the next.
    let old_sections: Vec<(String, &str)> = rest
        .split("<a id=\"")
        .skip(1)
        .map(|c| (c.split('"').next().unwrap_or_default().to_string(), c))
        .collect();
    let mut order: Vec<String> = section_names().into_iter().map(str::to_string).collect();
    for (n, _) in &old_sections {
        if !order.contains(n) {
            order.push(n.clone());
        }
    }
    let mut rows = Vec::new();
    let mut body = String::new();
    for name in &order {
        if let Some(s) = done.iter().find(|s| s.name == name) {
            rows.push(summary_row(s));
            body.push_str(&section_text(s));
        } else if let Some((_, text)) = old_sections.iter().find(|(n, _)| n == name) {
            if let Some(r) = old_rows.iter().find(|r| row_name(r) == Some(name)) {
                rows.push(r.to_string());
            }
            body.push_str("<a id=\"");
            body.push_str(text);
        }
    }
    Ok(format!("{header}{}{body}", summary(&rows)))
}

/// Run the sections of `opts` (`--only` one) and put them into the whole report at `into`
/// ([`merge_report`]), which is rewritten atomically.
pub fn generate_into(into: &Path, opts: &ReportOptions) -> Result<(), String> {
    if opts.quick {
        return Err("--into puts whole sections into a whole report: not with --quick".into());
    }
    if opts.only.is_none() {
        return Err("--into needs --only SECTION (a whole report is written with --out)".into());
    }
    let old = std::fs::read_to_string(into).map_err(|e| format!("{}: {e}", into.display()))?;
    let t0 = Instant::now();
    let done = run_sections(opts)?;
    let command = format!("{} --into {}", command_line(opts), into.display());
    let md = merge_report(&old, &done, &command, t0.elapsed().as_secs_f64())
        .map_err(|e| format!("{}: {e}", into.display()))?;
    write_atomically(into, &md)?;
    eprintln!(
        "put {} section(s) into {} ({:.1} s)",
        done.len(),
        into.display(),
        t0.elapsed().as_secs_f64()
    );
    Ok(())
}

/// Write `text` to `path` through a temporary file and a rename.
fn write_atomically(path: &Path, text: &str) -> Result<(), String> {
    let tmp = path.with_extension("md.tmp");
    std::fs::write(&tmp, text).map_err(|e| format!("{}: {e}", tmp.display()))?;
    std::fs::rename(&tmp, path).map_err(|e| format!("{}: {e}", path.display()))
}

/// Run the sections that `opts` chooses (all, or `--only` one), one after the other, with a
/// progress bar.
fn run_sections(opts: &ReportOptions) -> Result<Vec<Section>, String> {
    let all = sections();
    if let Some(only) = &opts.only {
        if !all.iter().any(|s| s.0 == only) {
            return Err(format!(
                "--only {only}: unknown section (known: {})",
                section_names().join(", ")
            ));
        }
    }
    let chosen: Vec<_> =
        all.into_iter().filter(|s| opts.only.as_deref().is_none_or(|o| o == s.0)).collect();
    let bar = indicatif::ProgressBar::new(chosen.len() as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:30} {pos}/{len} sections, {elapsed} elapsed, ~{eta} left: {msg}",
        )
        .map_err(|e| e.to_string())?,
    );
    let mut done = Vec::new();
    // Sections run one after the other: the timing sections must not share the cores.
    for (name, f) in chosen {
        bar.set_message(name);
        done.push(f(opts));
        bar.inc(1);
    }
    bar.finish_and_clear();
    Ok(done)
}

/// Run the sections and write the report to `out`.
pub fn generate(out: &Path, opts: &ReportOptions) -> Result<(), String> {
    let t0 = Instant::now();
    let done = run_sections(opts)?;
    let mut md = String::new();
    let _ = writeln!(md, "# wetfoam validation report\n");
    let _ = writeln!(
        md,
        "Generated by `{}` (wetfoam {}), {:.0} s. {EVERY_NUMBER} Units: `2 gamma_f = 1`, bubble \
area 1.\n",
        command_line(opts),
        env!("CARGO_PKG_VERSION"),
        t0.elapsed().as_secs_f64()
    );
    let rows: Vec<String> = done.iter().map(summary_row).collect();
    md.push_str(&summary(&rows));
    for s in &done {
        md.push_str(&section_text(s));
    }
    write_atomically(out, &md)?;
    eprintln!(
        "wrote {} ({} sections, {:.1} s)",
        out.display(),
        done.len(),
        t0.elapsed().as_secs_f64()
    );
    Ok(())
}

/// Write a figure under `out_dir/figures/` atomically.
fn write_figure(out_dir: &Path, name: &str, content: &str) -> Result<(), String> {
    let dir = out_dir.join("figures");
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let path = dir.join(name);
    let tmp = dir.join(format!(".{name}.tmp"));
    std::fs::write(&tmp, content).map_err(|e| format!("{}: {e}", tmp.display()))?;
    std::fs::rename(&tmp, &path).map_err(|e| format!("{}: {e}", path.display()))
}

/// Write figure `name` under `out_dir/figures/` and reference it in `body` with its caption
/// (or say in `body` why it could not be written). Returns whether it was written.
pub(super) fn put_figure(
    out_dir: &Path,
    name: &str,
    caption: &str,
    svg_text: &str,
    body: &mut String,
) -> bool {
    match write_figure(out_dir, name, svg_text) {
        Ok(()) => {
            let _ = writeln!(body, "![{caption}](validation/figures/{name})\n\n*{caption}*\n");
            true
        }
        Err(e) => {
            let _ = writeln!(body, "Could not write {name}: {e}\n");
            false
        }
    }
}

/// The paper's figures 3, 4, 5 and 6 from our own simulations.
fn figures(opts: &ReportOptions) -> Section {
    let t0 = Instant::now();
    let mut body = String::new();
    let mut ok = true;
    let mut put = |name: &str, caption: &str, svg_text: String, body: &mut String| {
        ok &= put_figure(&opts.out_dir, name, caption, &svg_text, body);
    };
    // Figure 3: hexagonal foams at phi0(theta) and near phim(theta), theta = 6.26 deg.
    let th = 6.26_f64.to_radians();
    for (label, phi) in [("phi0", theory::phi0(th)), ("phim", 0.995 * theory::phim(th))] {
        if let Some(o) = princen::solve(6.26, phi, 3, None) {
            // A rectangular window around the middle of the 3 x 3 box, as in the paper.
            let lat = o.network.lattice;
            let c = (lat.l1 + lat.l2) * 0.5;
            let d = lat.l1.norm() / 3.0;
            let half = crate::math::Vec2::new(1.2 * d, 0.9 * d);
            let style =
                svg::FoamStyle { width_px: 420.0, ..svg::FoamStyle::window(c - half, c + half) };
            put(
                &format!("fig3-hex-{label}.svg"),
                &format!("Hexagonal foam, theta = 6.26 deg, phi = {phi:.4} (simulated, 3 x 3 cells; paper figure 3)"),
                svg::foam_svg(&o.network, &style),
                &mut body,
            );
        }
    }
    // Figure 4: reduced energy against phi, closed form and simulated points.
    let thetas = [0.0, 2.6, 6.26, 10.0, 15.9, 20.0, 25.0, 29.5];
    let mut plot = svg::Plot::new("Energy per bubble of the hexagonal foam (paper figure 4)")
        .x_label("liquid fraction phi")
        .y_label("E / (2 pi R gamma cos theta)")
        .legend(svg::Legend::TopLeft);
    let mut p0s = Vec::new();
    let mut pms = Vec::new();
    const PALETTE: [&str; 8] =
        ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#17becf"];
    for (k, &deg) in thetas.iter().enumerate() {
        let colour = PALETTE[k % PALETTE.len()];
        let t = (deg as Real).to_radians();
        let pm = theory::phim(t);
        let curve: Vec<(Real, Real)> = (0..=100)
            .map(|k| pm * k as Real / 100.0)
            .map(|p| (p, theory::reduced_energy(p, t)))
            .collect();
        plot = plot.series(svg::Series::line(format!("{deg} deg"), curve).with_colour(colour));
        let sims: Vec<(Real, Real)> = (1..=6)
            .map(|k| pm * k as Real / 7.0)
            .filter_map(|p| {
                princen::solve(deg, p, 1, None).map(|o| {
                    let r = (1.0 / std::f64::consts::PI).sqrt();
                    (p, o.summary.energy_per_bubble / (std::f64::consts::PI * r))
                })
            })
            .collect();
        plot = plot.series(svg::Series::markers("", sims, svg::Marker::Circle).with_colour(colour));
        if deg > 0.0 {
            p0s.push((theory::phi0(t), theory::reduced_energy(theory::phi0(t), t)));
        }
        pms.push((pm, theory::reduced_energy(pm, t)));
    }
    plot = plot
        .series(svg::Series::markers("phi0(theta)", p0s, svg::Marker::Square))
        .series(svg::Series::markers("phim(theta)", pms, svg::Marker::Triangle));
    put("fig4-energy.svg", "Closed form (lines) and simulated minimal cells (circles); squares phi0(theta), triangles phim(theta)", plot.to_svg(760.0, 520.0), &mut body);
    // Figure 5: phi0 and phim against theta, closed form and recovered by simulation.
    let line = |f: fn(Real) -> Real| -> Vec<(Real, Real)> {
        (0..=59).map(|k| k as Real * 0.5).map(|d| (d, f(d.to_radians()))).collect()
    };
    let step = if opts.quick { 4 } else { 1 };
    let mut rec0 = Vec::new();
    let mut recm = Vec::new();
    for &deg in THETAS_DEG.iter().step_by(step) {
        if let Some(pm) = princen::phim_from_film(deg) {
            recm.push((deg, pm.phi));
            if deg > 0.0 {
                if let Some(p0) = princen::phi0_from_pressure(deg, pm.phi) {
                    rec0.push((deg, p0.phi));
                }
            }
        }
    }
    let plot = svg::Plot::new("Critical liquid fractions of the hexagonal foam (paper figure 5)")
        .x_label("contact angle theta (deg)")
        .y_label("liquid fraction")
        .series(svg::Series::line("phi0(theta) (Princen)", line(theory::phi0)))
        .series(svg::Series::line("phim(theta) (Princen)", line(theory::phim)))
        .series(svg::Series::markers("phi0 recovered (zero of Pi)", rec0, svg::Marker::Square))
        .series(svg::Series::markers(
            "phim recovered (film length -> 0)",
            recm,
            svg::Marker::Triangle,
        ))
        .legend(svg::Legend::TopLeft);
    put(
        "fig5-critical.svg",
        "phi0(theta) and phim(theta): closed forms (lines), recovered by simulation (markers)",
        plot.to_svg(760.0, 480.0),
        &mut body,
    );
    // Figure 6: the metastable branch, a sweep of the minimal cell at theta = 10 deg.
    let t10 = 10_f64.to_radians();
    let sc = princen::hex_scene(10.0, Some(0.03), 1, None);
    if let Ok(mut net) = super::run::build(&sc) {
        let params = crate::sweep::SweepParams {
            phi_start: 0.03,
            phi_end: 0.99 * theory::phim(t10),
            step: if opts.quick { 0.01 } else { 0.002 },
            ..Default::default()
        };
        let mut pts = Vec::new();
        let mut worst: Real = 0.0;
        let stop = crate::sweep::sweep(&mut net, &Tensions::from_theta(t10), &params, |row, _| {
            let r = (1.0 / std::f64::consts::PI).sqrt();
            let red = row.energy_per_bubble / (std::f64::consts::PI * r);
            worst = worst.max((red / theory::reduced_energy(row.phi, t10) - 1.0).abs());
            pts.push((row.phi, red));
        });
        let curve: Vec<(Real, Real)> = (0..=100)
            .map(|k| theory::phim(t10) * k as Real / 100.0)
            .map(|p| (p, theory::reduced_energy(p, t10)))
            .collect();
        let e0 = theory::reduced_energy(theory::phi0(t10), t10);
        let plot = svg::Plot::new("Metastable hexagonal branch, theta = 10 deg (paper figure 6)")
            .x_label("liquid fraction phi")
            .y_label("E / (2 pi R gamma cos theta)")
            .series(svg::Series::line("Princen E(phi)", curve))
            .series(svg::Series::markers(
                "quasi-static sweep (minimal cell)",
                pts,
                svg::Marker::Circle,
            ))
            .series(svg::Series::line(
                "E(phi0(theta)): the inhomogeneous limit",
                vec![(theory::phi0(t10), e0), (theory::phim(t10), e0)],
            ));
        put("fig6-metastable.svg", &format!("Sweep by box growth, 0.03 to 0.99 phim: worst |E/E_P - 1| along the branch {} ({stop:?})", e(worst)), plot.to_svg(760.0, 480.0), &mut body);
    }
    Section {
        name: "figures",
        title: "Figures from our own simulations".into(),
        verdict: if ok { Verdict::Info } else { Verdict::Fail },
        headline: "paper figures 3, 4, 5, 6; work-precision diagrams above".into(),
        tolerance: "–".into(),
        body,
        seconds: t0.elapsed().as_secs_f64(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn section(name: &'static str, verdict: Verdict, body: &str) -> Section {
        Section {
            name,
            title: format!("Title of {name}"),
            verdict,
            headline: format!("{name} | measured"),
            tolerance: "1e-12".into(),
            body: body.into(),
            seconds: 1.5,
        }
    }

    fn whole(sections: &[Section]) -> String {
        let rows: Vec<String> = sections.iter().map(summary_row).collect();
        let mut md = format!(
            "# wetfoam validation report\n\nGenerated by x, 9 s. {EVERY_NUMBER} Units.\n\n"
        );
        md.push_str(&summary(&rows));
        sections.iter().for_each(|s| md.push_str(&section_text(s)));
        md
    }

    /// A section put into a whole report replaces its namesake and its summary line, a new one
    /// goes in at its place in the report's order, the rest is kept byte for byte, the failing
    /// checks are recounted, and the header names the run.
    #[test]
    fn merge_replaces_and_inserts_in_order() {
        let old = whole(&[
            section("princen-energy", Verdict::Pass, "P body\n"),
            section("extreme", Verdict::Fail, "E body\n"),
            section("wet-disordered", Verdict::Pass, "D body\n"),
        ]);
        let done = [
            section("extreme", Verdict::Pass, "E body, fixed\n"),
            section("sweeps-1500", Verdict::Fail, "S body\n"),
        ];
        let md = merge_report(&old, &done, "cmd", 2.0).expect("a whole report");
        assert!(md.contains(EVERY_NUMBER_BUT) && !md.contains(EVERY_NUMBER));
        assert!(md.contains("Replaced since:\n* `cmd` (wetfoam"), "{md}");
        let at = |s: &str| md.find(s).unwrap_or_else(|| panic!("{s} missing:\n{md}"));
        assert!(at("P body") < at("E body, fixed") && at("E body, fixed") < at("D body"));
        assert!(at("D body") < at("S body"), "sweeps-1500 follows wet-disordered");
        assert!(!md.contains("E body\n"), "the old extreme section is gone");
        assert_eq!(md.matches("](#extreme)").count(), 1);
        assert!(md.contains("**Failing checks:** Title of sweeps-1500."), "{md}");
        assert!(md.contains(&section_text(&section("princen-energy", Verdict::Pass, "P body\n"))));
        // A second run adds a line to the list and keeps the rest; a run that replaces all the
        // sections of an earlier one takes its line.
        let again = merge_report(&md, &done[1..], "cmd2", 1.0).expect("still whole");
        assert!(again.contains("* `cmd` (") && again.contains("* `cmd2` ("), "{again}");
        assert_eq!(again.matches("<a id=").count(), 4);
        let third = merge_report(&again, &done[1..], "cmd3", 1.0).expect("still whole");
        assert!(third.contains("* `cmd` (") && !third.contains("cmd2"), "{third}");
        assert!(third.contains("* `cmd3` ("), "{third}");
    }

    #[test]
    fn merge_refuses_what_is_not_a_whole_report() {
        let e = merge_report("# notes\n", &[], "cmd", 0.0).expect_err("no summary");
        assert!(e.contains("## Summary"), "{e}");
        let e = merge_report("# r\n\n## Summary\n", &[], "cmd", 0.0).expect_err("no header claim");
        assert!(e.contains("not a whole wetfoam report"), "{e}");
    }
}
