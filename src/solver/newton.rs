//! The KKT Newton iteration (see the module doc of [`crate::solver`]).

use super::linalg::{sym_matvec, SymmetricSolver};
use super::{certify, SolveReport, SolverParams, Termination};
use crate::energy::{assemble, Assembly, Dofs, Level, Tensions};
use crate::math::Real;
use crate::network::{Network, VertexId};
use std::time::Instant;

/// Armijo constant of the merit line search.
const ARMIJO: Real = 1e-4;
/// Relative slack of the merit comparison: the merit is a sum of `O(edges)` terms, each
/// exact to an ulp, so differences below `~100 eps |merit|` are noise.
const MERIT_NOISE: Real = 100.0 * Real::EPSILON;
/// Smallest line-search step before giving up.
const MIN_STEP: Real = 1e-12;
/// Curvature test: accept a step when `dz^T (W + delta I) dz > CURVATURE * |dz|^2`.
const CURVATURE: Real = 1e-10;
/// First regularisation when the curvature test fails (units of the tensions over lengths).
const DELTA_MIN: Real = 1e-6;
/// Keep `|alpha|` this far from pi.
const ALPHA_MARGIN: Real = 1e-3;

fn max_abs(v: &[Real]) -> Real {
    v.iter().fold(0.0, |m, x| m.max(x.abs()))
}

struct State<'a> {
    targets: &'a [Real],
}

impl State<'_> {
    fn violation(&self, areas: &[Real]) -> Vec<Real> {
        areas.iter().zip(self.targets).map(|(a, t)| a - t).collect()
    }
    fn rel_area_error(&self, areas: &[Real]) -> Real {
        areas.iter().zip(self.targets).fold(0.0, |m, (a, t)| m.max((a - t).abs() / t.abs()))
    }
    fn merit(&self, asm: &Assembly, mu: Real) -> Real {
        asm.energy + mu * self.violation(&asm.areas).iter().map(|c| c.abs()).sum::<Real>()
    }
}

/// KKT lower triplets for `W + delta I` and `J`, in a fixed order (the pattern depends only
/// on the topology).
fn kkt_triplets(asm: &Assembly, dofs: &Dofs, delta: Real) -> Vec<(usize, usize, Real)> {
    let n = dofs.n;
    let mut t = Vec::with_capacity(asm.hess.len() + asm.jac.len() + n + dofs.m());
    t.extend_from_slice(&asm.hess);
    for i in 0..n {
        t.push((i, i, delta));
    }
    for &(r, c, v) in &asm.jac {
        t.push((n + r, c, v));
    }
    for r in 0..dofs.m() {
        t.push((n + r, n + r, 0.0));
    }
    t
}

/// Least-squares multipliers `p = argmin |grad E - J^T p|`, from `[I J^T; J 0]`.
fn initial_pressures(asm: &Assembly, dofs: &Dofs) -> Result<Vec<Real>, String> {
    let n = dofs.n;
    let m = dofs.m();
    let mut t: Vec<(usize, usize, Real)> = (0..n).map(|i| (i, i, 1.0)).collect();
    for &(r, c, v) in &asm.jac {
        t.push((n + r, c, v));
    }
    for r in 0..m {
        t.push((n + r, n + r, 0.0));
    }
    let mut b = asm.grad.clone();
    b.resize(n + m, 0.0);
    let (x, _) = SymmetricSolver::new().solve_kkt(n + m, n, &t, &b).map_err(|e| e.to_string())?;
    Ok(x[n..].to_vec())
}

/// Largest step fraction in `(0, 1]` that keeps every chord from collapsing and every
/// half-angle inside `(-pi, pi)`.
fn step_guard(net: &Network, dofs: &Dofs, z: &[Real], dz: &[Real], params: &SolverParams) -> Real {
    let mut t: Real = 1.0;
    let d = |v: Option<usize>| {
        v.map_or(nalgebra::Vector2::zeros(), |i| nalgebra::Vector2::new(dz[i], dz[i + 1]))
    };
    for (e, ed) in net.edges.iter().enumerate() {
        let c = net.edge_chord(crate::network::EdgeId(e as u32));
        let dc = d(dofs.vertex[ed.head.idx()]) - d(dofs.vertex[ed.tail.idx()]);
        let ratio = dc.norm() / c.norm();
        if ratio > params.max_chord_change {
            t = t.min(params.max_chord_change / ratio);
        }
        let i = dofs.edge[e];
        let da = dz[i].abs();
        if da > params.max_alpha_step {
            t = t.min(params.max_alpha_step / da);
        }
        let lim = std::f64::consts::PI - ALPHA_MARGIN;
        let a_new = z[i] + t * dz[i];
        if a_new.abs() > lim {
            // Largest t with |z + t dz| <= lim.
            let room = lim - z[i].abs().min(lim);
            t = t.min(room / da.max(Real::MIN_POSITIVE));
        }
    }
    t
}

/// Minimise the energy of `net` at fixed bubble areas, in place. The final state is left in
/// `net` whatever the outcome; the report says how it ended.
pub fn minimise(net: &mut Network, tensions: &Tensions, params: &SolverParams) -> SolveReport {
    let start = Instant::now();
    let dofs = Dofs::new(net, tensions, VertexId(0));
    let targets = dofs.targets.clone();
    let st = State { targets: &targets };
    let n = dofs.n;
    let m = dofs.m();
    let nb = m.max(1) as Real;
    let mut z = dofs.gather(net);
    let mut report = SolveReport {
        termination: Termination::MaxIterations,
        iterations: 0,
        energy: Real::NAN,
        max_force_residual: Real::NAN,
        max_area_error: Real::NAN,
        pressures: Vec::new(),
        regularisations: 0,
        certification: None,
        wall_time_s: 0.0,
        history: Vec::new(),
    };
    let asm0 = assemble(net, &dofs, Level::Gradient, None);
    let mut p = match initial_pressures(&asm0, &dofs) {
        Ok(p) => p,
        Err(message) => {
            report.termination = Termination::LinearSolveFailed { message };
            report.wall_time_s = start.elapsed().as_secs_f64();
            return report;
        }
    };
    let mut solver = SymmetricSolver::new();
    let mut mu: Real = 0.0;
    let mut delta_prev: Real = 0.0;
    let mut asm = assemble(net, &dofs, Level::Hessian, Some(&p));
    loop {
        let r = asm.force_residual(&p);
        let viol = st.violation(&asm.areas);
        report.energy = asm.energy;
        report.max_force_residual = max_abs(&r);
        report.max_area_error = st.rel_area_error(&asm.areas);
        report.pressures = p.clone();
        report.history.push(report.max_force_residual);
        if !asm.energy.is_finite() || !report.max_force_residual.is_finite() {
            report.termination = Termination::NonFinite;
            break;
        }
        let force_tol = params.tolerance * asm.energy.abs() / nb;
        if report.max_force_residual <= force_tol && report.max_area_error <= params.area_tolerance
        {
            report.termination = Termination::Converged;
            break;
        }
        if report.iterations >= params.max_iterations {
            report.termination = Termination::MaxIterations;
            break;
        }
        report.iterations += 1;
        // Newton step with inertia control by the curvature test.
        let mut rhs: Vec<Real> = r.iter().map(|v| -v).collect();
        rhs.extend(viol.iter().map(|v| -v));
        let mut delta = if delta_prev > 0.0 { delta_prev * 0.25 } else { 0.0 };
        if delta < DELTA_MIN {
            delta = 0.0;
        }
        let (dz, p_new) = loop {
            let t = kkt_triplets(&asm, &dofs, delta);
            match solver.solve_kkt(n + m, n, &t, &rhs) {
                Ok((x, _)) => {
                    let dz = x[..n].to_vec();
                    let wdz = sym_matvec(n, &asm.hess, &dz);
                    let dz2: Real = dz.iter().map(|v| v * v).sum();
                    let curv: Real =
                        dz.iter().zip(&wdz).map(|(a, b)| a * b).sum::<Real>() + delta * dz2;
                    if curv > CURVATURE * dz2 || dz2 == 0.0 || delta > 1e12 {
                        let p_new: Vec<Real> =
                            p.iter().zip(&x[n..]).map(|(pi, q)| pi - q).collect();
                        break (dz, p_new);
                    }
                }
                Err(e) if delta > 1e12 => {
                    report.termination = Termination::LinearSolveFailed { message: e.to_string() };
                    report.wall_time_s = start.elapsed().as_secs_f64();
                    return report;
                }
                Err(_) => {}
            }
            delta = (delta * 10.0).max(DELTA_MIN);
            report.regularisations += 1;
        };
        delta_prev = delta;
        // Merit line search.
        mu = mu.max(2.0 * max_abs(&p_new)).max(1.0);
        let merit0 = st.merit(&asm, mu);
        let slope: Real = asm.grad.iter().zip(&dz).map(|(g, d)| g * d).sum::<Real>()
            - mu * viol.iter().map(|c| c.abs()).sum::<Real>();
        let mut t = step_guard(net, &dofs, &z, &dz, params);
        let z0 = z.clone();
        let accepted = loop {
            for i in 0..n {
                z[i] = z0[i] + t * dz[i];
            }
            dofs.scatter(&z, net);
            let trial = assemble(net, &dofs, Level::Value, None);
            let merit = st.merit(&trial, mu);
            let noise = MERIT_NOISE * merit0.abs();
            if merit.is_finite() && merit <= merit0 + ARMIJO * t * slope.min(0.0) + noise {
                break true;
            }
            t *= 0.5;
            if t < MIN_STEP {
                break false;
            }
        };
        if !accepted {
            z.copy_from_slice(&z0);
            dofs.scatter(&z, net);
            report.termination = Termination::LineSearchFailed { step: t };
            break;
        }
        for (pi, pn) in p.iter_mut().zip(&p_new) {
            *pi += t * (pn - *pi);
        }
        asm = assemble(net, &dofs, Level::Hessian, Some(&p));
    }
    if params.certify && report.converged() {
        report.certification = Some(certify::certify(net, &dofs, &asm));
    }
    report.wall_time_s = start.elapsed().as_secs_f64();
    report
}
