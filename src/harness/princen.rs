//! The Princen checks: the hexagonal wet foam against its closed forms ([`super::theory`]).
//!
//! Used by the gate (`tests/gate/princen.rs`) and the report. Each check runs the core on
//! hexagonal scenes and compares; the critical liquid fractions are recovered from the
//! simulation alone (root finding on simulated observables), then compared.

use super::run::{self, RunOutcome};
use super::scene::{FoamSpec, Perturb, Scene};
use super::theory;
use crate::math::Real;
use crate::solver::SolverParams;

/// Contact angles of the gate (degrees).
pub const THETAS_DEG: [Real; 9] = [0.0, 0.5, 2.6, 6.26, 10.0, 15.9, 20.0, 25.0, 29.5];

/// Perturbation of the gate's starts: 5 % of the shortest edge, seed 1.
pub const GATE_AMPLITUDE: Real = 0.05;
pub const GATE_SEED: u64 = 1;

/// A hexagonal scene (no file): `cells x cells`, unit bubble area.
pub fn hex_scene(
    theta_deg: Real,
    phi: Option<Real>,
    cells: u32,
    perturb: Option<(Real, u64)>,
) -> Scene {
    let (amplitude, seed) = perturb.unwrap_or((0.0, 0));
    Scene {
        file: format!("<hexagonal {cells}x{cells}>"),
        name: format!("hex-{cells}x{cells}"),
        foam: FoamSpec::Hexagonal { cells: [cells, cells] },
        bubble_area: 1.0,
        theta_deg,
        phi,
        perturb: Perturb {
            amplitude,
            alpha_amplitude: super::scene::ALPHA_AMPLITUDE_FACTOR * amplitude,
            seed,
        },
        solver: SolverParams::default(),
        sweep_solver: crate::sweep::SweepParams::default().solver,
        sweep_event_location: crate::sweep::SweepParams::default().event_location,
        sweep_event_bisections: crate::sweep::SweepParams::default().event_bisections,
        sweep_inexact_steps: crate::sweep::SweepParams::default().inexact_steps,
        sweep_crossing_stop: crate::sweep::SweepParams::default().crossing_stop,
        topology: false,
    }
}

/// Run a hexagonal scene; `None` when the foam cannot be built there.
pub fn solve(
    theta_deg: Real,
    phi: Real,
    cells: u32,
    perturb: Option<(Real, u64)>,
) -> Option<RunOutcome> {
    run::run(&hex_scene(theta_deg, Some(phi), cells, perturb)).ok()
}

/// The gate's liquid fractions for one contact angle: from 1e-4 to 0.995 phim(theta),
/// phi0(theta) among them (for theta > 0; at theta = 0 it coincides with phim, where the
/// films have zero length).
pub fn gate_phis(theta_deg: Real) -> Vec<Real> {
    let th = theta_deg.to_radians();
    let pm = theory::phim(th);
    let p0 = theory::phi0(th);
    let mut v = vec![1e-4, 1e-3, 1e-2, 0.3 * pm, 0.6 * pm, 0.9 * pm, 0.99 * pm, 0.995 * pm];
    if theta_deg > 0.0 {
        v.push(p0);
        v.push(0.5 * (p0 + pm));
    }
    v.sort_by(|a, b| a.total_cmp(b));
    v.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
    v
}

/// One energy comparison.
#[derive(Clone, Debug)]
pub struct EnergyCase {
    pub theta_deg: Real,
    pub phi: Real,
    pub energy_per_bubble: Real,
    pub princen: Real,
    pub rel_error: Real,
    pub osmotic_pressure: Real,
    pub osmotic_princen: Real,
    pub converged: bool,
    pub valid: bool,
    pub certified: bool,
    pub iterations: usize,
    pub wall_time_s: Real,
    /// Why the solve stopped.
    pub termination: String,
}

/// Solve the perturbed minimal cell at `(theta, phi)` and compare with Princen.
pub fn energy_case(theta_deg: Real, phi: Real, cells: u32) -> EnergyCase {
    let th = theta_deg.to_radians();
    let princen = theory::energy_per_bubble(phi, th, 1.0);
    let osmotic_princen = theory::osmotic_pressure(phi, th, 1.0);
    match solve(theta_deg, phi, cells, Some((GATE_AMPLITUDE, GATE_SEED))) {
        Some(o) => EnergyCase {
            theta_deg,
            phi,
            energy_per_bubble: o.summary.energy_per_bubble,
            princen,
            rel_error: o.summary.energy_per_bubble / princen - 1.0,
            osmotic_pressure: o.summary.osmotic_pressure,
            osmotic_princen,
            converged: o.summary.converged,
            valid: o.summary.valid,
            certified: o.summary.certified_minimum,
            iterations: o.summary.iterations,
            wall_time_s: o.summary.wall_time_s,
            termination: o.summary.termination.clone(),
        },
        None => EnergyCase {
            theta_deg,
            phi,
            energy_per_bubble: Real::NAN,
            princen,
            rel_error: Real::NAN,
            osmotic_pressure: Real::NAN,
            osmotic_princen,
            converged: false,
            valid: false,
            certified: false,
            iterations: 0,
            wall_time_s: 0.0,
            termination: "not built".into(),
        },
    }
}

/// A simulated observable at `phi` (unperturbed minimal cell), `None` when the state there
/// is not a converged, valid foam (e.g. beyond the films' end).
fn observe_at(theta_deg: Real, phi: Real, what: impl Fn(&RunOutcome) -> Real) -> Option<Real> {
    let o = solve(theta_deg, phi, 1, None)?;
    (o.summary.converged && o.summary.valid).then(|| what(&o))
}

/// Upper end of the searches for phi0(theta), as a fraction of the simulated phim: phi0 is
/// within 3 % of phim at theta = 0.5 deg.
const UPPER: Real = 0.999;
/// Lower end of the searches: phi0(29.5 deg) = 9.95e-5.
const LOWER: Real = 1e-5;

/// A recovered critical liquid fraction and the number of solves it took.
#[derive(Clone, Copy, Debug)]
pub struct Recovered {
    pub phi: Real,
    pub solves: usize,
}

/// phim(theta) from the simulation alone: the liquid fraction where the film length
/// extrapolates to zero from valid states below it. Secant steps on `L(phi)` that stay below
/// the root (90 % of the way), then a quadratic through the last three states.
pub fn phim_from_film(theta_deg: Real) -> Option<Recovered> {
    let film = |phi: Real| observe_at(theta_deg, phi, |o| o.summary.min_film_length);
    let mut pts: Vec<(Real, Real)> = vec![(0.01, film(0.01)?), (0.02, film(0.02)?)];
    let mut solves = 2;
    for _ in 0..60 {
        let (a, la) = pts[pts.len() - 2];
        let (b, lb) = pts[pts.len() - 1];
        let root = b - lb * (b - a) / (lb - la);
        if root.is_nan() || root <= b {
            return None;
        }
        if (root - b) < 1e-4 * root && pts.len() >= 3 {
            break;
        }
        let mut next = b + 0.9 * (root - b);
        // Back off if the state there is no longer a valid foam.
        let mut l = None;
        for _ in 0..30 {
            solves += 1;
            if let Some(v) = film(next) {
                l = Some(v);
                break;
            }
            next = b + 0.5 * (next - b);
        }
        pts.push((next, l?));
    }
    // Quadratic through the last three points (Newton form), root nearest the last point.
    let n = pts.len();
    let (x0, y0) = pts[n - 3];
    let (x1, y1) = pts[n - 2];
    let (x2, y2) = pts[n - 1];
    let d01 = (y1 - y0) / (x1 - x0);
    let d12 = (y2 - y1) / (x2 - x1);
    let c2 = (d12 - d01) / (x2 - x0);
    // y(x) = y2 + b (x - x2) + c2 (x - x2)^2 with b = d12 + c2 (x2 - x1).
    let b = d12 + c2 * (x2 - x1);
    // Root nearest x2 of y2 + b h + c2 h^2 = 0, in the form without cancellation.
    let disc = (b * b - 4.0 * c2 * y2).max(0.0);
    let h = -2.0 * y2 / (b + b.signum() * disc.sqrt());
    Some(Recovered { phi: x2 + h, solves })
}

/// phi0(theta) as the zero of the simulated osmotic pressure: secant iteration from
/// `[1e-5, 0.999 phim_sim]`, bisection when a step leaves the bracket.
pub fn phi0_from_pressure(theta_deg: Real, phim_sim: Real) -> Option<Recovered> {
    let pi = |phi: Real| observe_at(theta_deg, phi, |o| o.summary.osmotic_pressure);
    let (mut a, mut b) = (LOWER, UPPER * phim_sim);
    let (mut fa, mut fb) = (pi(a)?, pi(b)?);
    let mut solves = 2;
    if fa * fb > 0.0 {
        return None;
    }
    let mut x = b;
    for _ in 0..100 {
        // Secant (regula falsi with Illinois modification).
        x = b - fb * (b - a) / (fb - fa);
        if !(x > a.min(b) && x < a.max(b)) {
            x = 0.5 * (a + b);
        }
        let fx = pi(x)?;
        solves += 1;
        if fx == 0.0 || (b - a).abs() < 1e-15 {
            break;
        }
        if fx * fb < 0.0 {
            a = b;
            fa = fb;
        } else {
            fa *= 0.5;
        }
        b = x;
        fb = fx;
        if fx.abs() < 1e-15 {
            break;
        }
    }
    Some(Recovered { phi: x, solves })
}

/// phi0(theta) as the minimum of the simulated energy per bubble: golden-section search on
/// `[1e-5, 0.999 phim_sim]`, then a parabola through the last three points.
pub fn phi0_from_energy(theta_deg: Real, phim_sim: Real) -> Option<Recovered> {
    let e = |phi: Real| observe_at(theta_deg, phi, |o| o.summary.energy_per_bubble);
    let g = 0.5 * (5.0_f64.sqrt() - 1.0);
    let (mut a, mut b) = (LOWER, UPPER * phim_sim);
    let mut c = b - g * (b - a);
    let mut d = a + g * (b - a);
    let (mut fc, mut fd) = (e(c)?, e(d)?);
    let mut solves = 2;
    // Stop at a bracket small against the minimum (E has a sqrt(phi) term near 0).
    while (b - a) > 1e-3 * (a + b) {
        if fc < fd {
            b = d;
            d = c;
            fd = fc;
            c = b - g * (b - a);
            fc = e(c)?;
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + g * (b - a);
            fd = e(d)?;
        }
        solves += 1;
    }
    // Parabola through three symmetric points around the bracket's centre.
    let m = 0.5 * (a + b);
    let h = 0.5 * (b - a);
    let (f0, f1, f2) = (e(m - h)?, e(m)?, e(m + h)?);
    solves += 3;
    let den = f0 - 2.0 * f1 + f2;
    let x = m + 0.5 * h * (f0 - f2) / den;
    Some(Recovered { phi: x, solves })
}
