//! Closed-form results the harness checks the core against (DESIGN.md section 9). They live
//! here only: the core never sees them.
//!
//! Princen (1979) for the monodisperse hexagonal wet foam with contact angle `theta`, as
//! rewritten by Cox, Kraynik, Weaire & Hutzler:
//!
//! * `phi0(theta) = 1 - (pi - 6 theta + 3 sin 2theta) / (2 sqrt3 cos^2 theta)` (eqn. phi_0_theta):
//!   zero osmotic pressure, minimum of the energy;
//! * `phim(theta) = sqrt3 / (8 sin^2(f/2)) [2 sin(f/2) (sin(f/2)/sqrt3 + cos(f/2)) - f]`,
//!   `f = pi/3 - 2 theta` (eqn. phi_m_theta): films vanish;
//! * `E / (2 pi R gamma cos theta) = (1 - sqrt(phi0(theta) phi)) / sqrt((1 - phi)(1 - phi0))`
//!   per bubble (eqn. e_phi_gamma), `R = sqrt(A / pi)`, `phi0 = 1 - pi / (2 sqrt3)`;
//! * osmotic pressure `Pi = -(dE/dphi) (1 - phi)^2 / A`;
//! * dry hexagons: `E / (2 gamma_f sqrt A) = 12^(1/4)` per bubble.

use crate::math::Real;
use std::f64::consts::PI;

/// `phi0 = 1 - pi / (2 sqrt 3)`, the close-packed liquid fraction of discs.
pub fn phi0_zero() -> Real {
    1.0 - PI / (2.0 * (3.0 as Real).sqrt())
}

/// `phi0(theta)`: zero osmotic pressure of the hexagonal foam (theta in radians).
pub fn phi0(theta: Real) -> Real {
    let c = theta.cos();
    1.0 - (PI - 6.0 * theta + 3.0 * (2.0 * theta).sin()) / (2.0 * (3.0 as Real).sqrt() * c * c)
}

/// `phim(theta)`: the films of the hexagonal foam vanish (theta in radians).
pub fn phim(theta: Real) -> Real {
    let f = PI / 3.0 - 2.0 * theta;
    let s3 = (3.0 as Real).sqrt();
    let (s, c) = (0.5 * f).sin_cos();
    s3 / (8.0 * s * s) * (2.0 * s * (s / s3 + c) - f)
}

/// Energy per bubble of the hexagonal foam in units `2 gamma_f = 1`, bubble area `area`.
/// `2 pi R gamma cos theta = 2 pi R gamma_f = pi R` in these units.
pub fn energy_per_bubble(phi: Real, theta: Real, area: Real) -> Real {
    let r = (area / PI).sqrt();
    PI * r * reduced_energy(phi, theta)
}

/// `E / (2 pi R gamma cos theta) = (1 - sqrt(phi0(theta) phi)) / sqrt((1 - phi)(1 - phi0))`.
pub fn reduced_energy(phi: Real, theta: Real) -> Real {
    (1.0 - (phi0(theta) * phi).sqrt()) / ((1.0 - phi) * (1.0 - phi0_zero())).sqrt()
}

/// `d/dphi` of [`reduced_energy`].
pub fn reduced_energy_dphi(phi: Real, theta: Real) -> Real {
    let p0 = phi0(theta);
    let s = (p0 * phi).sqrt();
    let ds = 0.5 * (p0 / phi).sqrt();
    let k = (1.0 - phi0_zero()).sqrt();
    let q = (1.0 - phi).sqrt();
    (-ds * q + (1.0 - s) * 0.5 / q) / (k * (1.0 - phi))
}

/// Osmotic pressure `Pi = -(dE/dphi) (1 - phi)^2 / A` of the hexagonal foam, units
/// `2 gamma_f = 1`.
pub fn osmotic_pressure(phi: Real, theta: Real, area: Real) -> Real {
    let r = (area / PI).sqrt();
    -PI * r * reduced_energy_dphi(phi, theta) * (1.0 - phi).powi(2) / area
}

/// Dry hexagons: energy per bubble `12^(1/4) sqrt(A)` (units `2 gamma_f = 1`).
pub fn dry_hex_energy_per_bubble(area: Real) -> Real {
    (12.0 as Real).powf(0.25) * area.sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Closed forms are evaluated to a few ulps.
    const FORM_TOL: Real = 1e-14;

    #[test]
    fn theta_zero_limits_coincide() {
        assert!((phi0(0.0) - phi0_zero()).abs() < FORM_TOL);
        assert!((phim(0.0) - phi0_zero()).abs() < FORM_TOL);
    }

    #[test]
    fn paper_values_at_6_26_deg() {
        // The paper's figure 3: phi0(theta) = 0.084, phim(theta) = 0.128 at 6.26 deg.
        let t = 6.26_f64.to_radians();
        assert!((phi0(t) - 0.084).abs() < 5e-4, "{}", phi0(t));
        assert!((phim(t) - 0.128).abs() < 5e-4, "{}", phim(t));
    }

    #[test]
    fn osmotic_pressure_vanishes_at_phi0() {
        for deg in [2.6, 10.0, 20.0] {
            let t = (deg as Real).to_radians();
            assert!(osmotic_pressure(phi0(t), t, 1.0).abs() < FORM_TOL);
        }
    }

    #[test]
    fn dry_limit_matches_hexagons() {
        // E(0)/(pi R) = (1 - phi0)^(-1/2): pi R / sqrt(1 - phi0) = 12^(1/4) for A = 1.
        let e = energy_per_bubble(0.0, 0.1, 1.0);
        assert!((e - dry_hex_energy_per_bubble(1.0)).abs() < FORM_TOL);
    }

    #[test]
    fn derivative_matches_finite_difference() {
        let t = 0.2;
        for phi in [0.01, 0.05, 0.1] {
            let h = 1e-6;
            let fd = (reduced_energy(phi + h, t) - reduced_energy(phi - h, t)) / (2.0 * h);
            // Central difference: O(h^2 E''') truncation plus eps/h round-off ~ 1e-10.
            assert!((fd - reduced_energy_dphi(phi, t)).abs() < 1e-8);
        }
    }
}
