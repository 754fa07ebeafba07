//! Certification of a strict constrained local minimum (DESIGN.md section 5).
//!
//! At a KKT point, the state is a strict local minimum at fixed areas iff `W` is positive
//! definite on the null space of `J`. For `rho` large enough that is equivalent to
//! `W + rho J^T J` being positive definite (Finsler's lemma). We first try `W - sigma I`
//! alone (sufficient, and without the fill of `J^T J`), then factorise
//! `W + rho J^T J - sigma I` by sparse Cholesky on the pinned space for a ladder of `rho`,
//! and certify when one succeeds. `sigma > 0` is a margin so that round-off cannot certify a
//! zero mode.

use super::linalg::{is_positive_definite, DefinitenessTest};
use super::Certification;
use crate::energy::Dofs;
use crate::math::Real;

/// Margin on the smallest eigenvalue, relative to the largest diagonal entry of `W`: well
/// above the round-off of `W + rho J^T J` (`~ 1e-16 rho |J|^2`) for the rho ladder below.
const SIGMA_REL: Real = 1e-9;
/// Penalty ladder, relative to `max diag W / mean |J_i|^2`.
const RHO_LADDER: [Real; 3] = [1e1, 1e3, 1e5];

/// Certify a KKT point with Lagrangian Hessian `hess` (lower triplets) and the Jacobian
/// `jac` of its `m` active constraints (areas, and contacts held at a vertex).
pub fn certify(
    dofs: &Dofs,
    hess: &[(usize, usize, Real)],
    jac: &[(usize, usize, Real)],
    m: usize,
) -> Certification {
    let n = dofs.n;
    // Sum duplicates of J per row.
    let mut rows: Vec<Vec<(usize, Real)>> = vec![Vec::new(); m];
    for &(r, c, v) in jac {
        rows[r].push((c, v));
    }
    for row in &mut rows {
        row.sort_by_key(|e| e.0);
        let mut merged: Vec<(usize, Real)> = Vec::with_capacity(row.len());
        for &(c, v) in row.iter() {
            match merged.last_mut() {
                Some(last) if last.0 == c => last.1 += v,
                _ => merged.push((c, v)),
            }
        }
        *row = merged;
    }
    let mut diag = vec![0.0; n];
    for &(i, j, v) in hess {
        if i == j {
            diag[i] += v;
        }
    }
    let wmax = diag.iter().fold(0.0f64, |a, b| a.max(b.abs())).max(1e-300);
    let jnorm2 = if m > 0 {
        rows.iter().map(|r| r.iter().map(|e| e.1 * e.1).sum::<Real>()).sum::<Real>() / m as Real
    } else {
        1.0
    };
    let sigma = SIGMA_REL * wmax;
    // W itself positive definite is sufficient (and cheap: no J^T J fill).
    let mut t = hess.to_vec();
    for i in 0..n {
        t.push((i, i, -sigma));
    }
    if let Ok(true) = is_positive_definite(n, &t) {
        return Certification { strict_minimum: true, rho: 0.0, sigma };
    }
    let mut last_rho = 0.0;
    // One pattern for the whole ladder: analysed once.
    let mut test: Option<DefinitenessTest> = None;
    for rel in RHO_LADDER {
        let rho = rel * wmax / jnorm2.max(1e-300);
        last_rho = rho;
        let mut t = hess.to_vec();
        for i in 0..n {
            t.push((i, i, -sigma));
        }
        for row in &rows {
            for (a, &(ci, vi)) in row.iter().enumerate() {
                for &(cj, vj) in &row[..=a] {
                    let (i, j) = if ci >= cj { (ci, cj) } else { (cj, ci) };
                    t.push((i, j, rho * vi * vj));
                }
            }
        }
        if test.is_none() {
            test = DefinitenessTest::new(n, &t).ok();
        }
        if let Some(Ok(true)) = test.as_ref().map(|d| d.is_positive_definite(&t)) {
            return Certification { strict_minimum: true, rho, sigma };
        }
    }
    Certification { strict_minimum: false, rho: last_rho, sigma }
}
