//! A projected gradient-descent minimiser in the style of Surface Evolver's `g`, for the
//! error-against-run-time comparison (DESIGN.md section 5; not used by the scenes).
//!
//! Each iteration: multipliers by least squares `p = (J J^T)^{-1} J grad E`; the projected
//! force `f = -(grad E - J^T p)`; a trial step `z + h f`; one projection back onto the area
//! constraints `z -= J^T (J J^T)^{-1} (A(z) - A^0)`; the step is accepted when the energy
//! falls (then `h` grows by 1.25), otherwise halved. Convergence as for Newton.

use super::linalg::{jt, normal_matrix, spd_solve};
use super::{SolveReport, SolverParams, Termination};
use crate::energy::{assemble, Dofs, Level, Tensions};
use crate::math::Real;
use crate::network::{Network, VertexId};
use std::time::Instant;

/// Growth of the step after an accepted step.
const GROW: Real = 1.25;
/// Initial step (length units per unit force).
const H0: Real = 1e-2;

/// Minimise by projected gradient descent; at most `params.max_iterations` iterations.
pub fn minimise_gradient(
    net: &mut Network,
    tensions: &Tensions,
    params: &SolverParams,
) -> SolveReport {
    let start = Instant::now();
    let dofs = Dofs::new(net, tensions, VertexId(0));
    let m = dofs.m();
    let nb = m.max(1) as Real;
    let mut z = dofs.gather(net);
    let mut h = H0;
    let mut report = SolveReport::start();
    loop {
        let asm = assemble(net, &dofs, Level::Gradient, None);
        let (jjt, by_col) = normal_matrix(&asm, &dofs);
        let mut jg = vec![0.0; m];
        for &(r, c, v) in &asm.jac {
            jg[r] += v * asm.grad[c];
        }
        let p = match spd_solve(m, &jjt, &jg) {
            Ok(p) => p,
            Err(e) => {
                report.termination = Termination::LinearSolveFailed { message: e.to_string() };
                break;
            }
        };
        let jtp = jt(&by_col, &p);
        let force: Vec<Real> = asm.grad.iter().zip(&jtp).map(|(g, q)| -(g - q)).collect();
        report.energy = asm.energy;
        report.max_force_residual = force.iter().fold(0.0, |a, f| a.max(f.abs()));
        report.max_area_error = asm
            .areas
            .iter()
            .zip(&dofs.targets)
            .fold(0.0, |a, (x, t)| a.max((x - t).abs() / t.abs()));
        report.pressures = p.clone();
        report.history.push(report.max_force_residual);
        if report.max_force_residual <= params.tolerance * asm.energy.abs() / nb
            && report.max_area_error <= params.area_tolerance
        {
            report.termination = Termination::Converged;
            break;
        }
        if report.iterations >= params.max_iterations {
            break;
        }
        report.iterations += 1;
        // Merit: energy plus a penalty on the area error (the projection trades one for the
        // other while the start is off the constraints).
        let mu = 2.0 * p.iter().fold(1.0, |a: Real, x| a.max(x.abs()));
        let merit = |energy: Real, areas: &[Real]| {
            energy + mu * areas.iter().zip(&dofs.targets).map(|(a, t)| (a - t).abs()).sum::<Real>()
        };
        let e0 = merit(asm.energy, &asm.areas);
        let z0 = z.clone();
        let mut accepted = false;
        for _ in 0..60 {
            for i in 0..dofs.n {
                z[i] = z0[i] + h * force[i];
            }
            dofs.scatter(&z, net);
            // One projection onto the area constraints with the current J.
            let trial = assemble(net, &dofs, Level::Value, None);
            let viol: Vec<Real> =
                trial.areas.iter().zip(&dofs.targets).map(|(a, t)| a - t).collect();
            if let Ok(y) = spd_solve(m, &jjt, &viol) {
                let corr = jt(&by_col, &y);
                for i in 0..dofs.n {
                    z[i] -= corr[i];
                }
                dofs.scatter(&z, net);
            }
            let after = assemble(net, &dofs, Level::Value, None);
            let e = merit(after.energy, &after.areas);
            if e.is_finite() && e <= e0 {
                h *= GROW;
                accepted = true;
                break;
            }
            h *= 0.5;
        }
        if !accepted {
            z.copy_from_slice(&z0);
            dofs.scatter(&z, net);
            report.termination = Termination::LineSearchFailed { step: h };
            break;
        }
    }
    report.wall_time_s = start.elapsed().as_secs_f64();
    report
}
