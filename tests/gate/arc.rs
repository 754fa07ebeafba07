//! Arc geometry: exact derivatives against hyper-dual numbers (DESIGN.md section 3).
//!
//! The reference evaluates `L = l alpha / sin(alpha)` and `S = l^2 (alpha - sin cos) / (4
//! sin^2)` in hyper-dual arithmetic, which gives exact first and second derivatives. Near
//! `alpha = 0` the closed forms cancel in any arithmetic, so there the reference is the Taylor
//! series of `f` and `g` (coefficients from the closed forms, through `alpha^24`, truncation
//! below `1e-18` for `|alpha| < 0.5`).

use num_dual::{DualNum, HyperDual64};
use proptest::prelude::*;
use wetfoam::geometry::arc::{arc_local, expand_grad, expand_hess, shape};
use wetfoam::math::Vec2;

/// Taylor coefficients of `f(a) = a / sin a` in even powers `a^0 .. a^24`.
const F_SERIES: [f64; 13] = [
    1.0,
    1.0 / 6.0,
    7.0 / 360.0,
    31.0 / 15120.0,
    127.0 / 604800.0,
    73.0 / 3421440.0,
    1414477.0 / 653837184000.0,
    8191.0 / 37362124800.0,
    16931177.0 / 762187345920000.0,
    5749691557.0 / 2554547108585472000.0,
    91546277357.0 / 401428831349145600000.0,
    3324754717.0 / 143888775912161280000.0,
    1982765468311237.0 / 846912068365871834726400000.0,
];
/// Taylor coefficients of `g(a) = (a - sin a cos a) / (4 sin^2 a)` in odd powers `a^1 .. a^25`.
const G_SERIES: [f64; 13] = [
    1.0 / 6.0,
    1.0 / 45.0,
    1.0 / 315.0,
    2.0 / 4725.0,
    1.0 / 18711.0,
    1382.0 / 212837625.0,
    2.0 / 2606175.0,
    14468.0 / 162820783125.0,
    43867.0 / 4331032831125.0,
    349222.0 / 306265893058125.0,
    155366.0 / 1222532449149375.0,
    945456364.0 / 67306523987918840625.0,
    1315862.0 / 853421690463890625.0,
];
/// Below this `|alpha|` the reference uses the series.
const SERIES_BELOW: f64 = 0.5;

/// Relative tolerance of the derivative comparison: both sides are exact formulas evaluated
/// in double precision; the closed-form reference loses up to `~ 1e3 eps` through the
/// cancellation of `sin a - a cos a` just above `SERIES_BELOW`, and entries are compared
/// against the largest entry of their matrix.
const DERIV_RTOL: f64 = 1e-12;

fn f_ref<D: DualNum<f64> + Copy>(a: D) -> D {
    if a.re().abs() < SERIES_BELOW {
        let a2 = a * a;
        let mut s = D::from(0.0);
        for c in F_SERIES.iter().rev() {
            s = s * a2 + D::from(*c);
        }
        s
    } else {
        a / a.sin()
    }
}

fn g_ref<D: DualNum<f64> + Copy>(a: D) -> D {
    if a.re().abs() < SERIES_BELOW {
        let a2 = a * a;
        let mut s = D::from(0.0);
        for c in G_SERIES.iter().rev() {
            s = s * a2 + D::from(*c);
        }
        s * a
    } else {
        let (s, c) = (a.sin(), a.cos());
        (a - s * c) / (s * s * 4.0)
    }
}

/// Reference value, gradient and Hessian of `L` (`which = 0`) or `S` (`which = 1`) in
/// `(c_x, c_y, alpha)`.
fn reference(c: Vec2, alpha: f64, which: usize) -> (f64, [f64; 3], [[f64; 3]; 3]) {
    let y = [c.x, c.y, alpha];
    let eval = |v: [HyperDual64; 3]| {
        let l2 = v[0] * v[0] + v[1] * v[1];
        if which == 0 {
            l2.sqrt() * f_ref(v[2])
        } else {
            l2 * g_ref(v[2])
        }
    };
    let mut g = [0.0; 3];
    let mut h = [[0.0; 3]; 3];
    let mut val = 0.0;
    #[allow(clippy::needless_range_loop)]
    for i in 0..3 {
        for j in 0..3 {
            let v: [HyperDual64; 3] = std::array::from_fn(|k| {
                HyperDual64::new(
                    y[k],
                    if k == i { 1.0 } else { 0.0 },
                    if k == j { 1.0 } else { 0.0 },
                    0.0,
                )
            });
            let r = eval(v);
            val = r.re;
            g[i] = r.eps1;
            h[i][j] = r.eps1eps2;
        }
    }
    (val, g, h)
}

fn close(a: f64, b: f64, scale: f64) -> bool {
    (a - b).abs() <= DERIV_RTOL * scale.max(f64::MIN_POSITIVE)
}

fn check_arc(c: Vec2, alpha: f64) -> Result<(), TestCaseError> {
    let arc = arc_local(&c, alpha);
    for which in 0..2 {
        let (v, g, h) = reference(c, alpha, which);
        let (av, ag, ah) = if which == 0 {
            (arc.length, arc.grad_length, arc.hess_length)
        } else {
            (arc.area, arc.grad_area, arc.hess_area)
        };
        prop_assert!(close(av, v, v.abs()), "value {which}: {av:e} vs {v:e}");
        let gs = g.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        for k in 0..3 {
            prop_assert!(close(ag[k], g[k], gs), "grad {which}[{k}]: {:e} vs {:e}", ag[k], g[k]);
        }
        let hs = h.iter().flatten().fold(0.0f64, |m, x| m.max(x.abs()));
        for i in 0..3 {
            for j in 0..3 {
                prop_assert!(
                    close(ah[i][j], h[i][j], hs),
                    "hess {which}[{i}][{j}]: {:e} vs {:e} (alpha {alpha:e}, l {:e})",
                    ah[i][j],
                    h[i][j],
                    c.norm()
                );
            }
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    /// Whole range of half-angles, chords from 1e-8 to 10.
    #[test]
    fn derivatives_match_hyperdual(
        alpha in -std::f64::consts::PI + 1e-3..std::f64::consts::PI - 1e-3,
        log_l in -8.0f64..1.0,
        dir in 0.0f64..std::f64::consts::TAU,
    ) {
        let l = 10f64.powf(log_l);
        check_arc(Vec2::new(l * dir.cos(), l * dir.sin()), alpha)?;
    }

    /// Tiny half-angles, where the cancelling numerators come from their series.
    #[test]
    fn derivatives_match_near_zero(
        log_a in -12.0f64..-0.3,
        sign in prop::bool::ANY,
        log_l in -8.0f64..1.0,
        dir in 0.0f64..std::f64::consts::TAU,
    ) {
        let a = if sign { 1.0 } else { -1.0 } * 10f64.powf(log_a);
        let l = 10f64.powf(log_l);
        check_arc(Vec2::new(l * dir.cos(), l * dir.sin()), a)?;
    }
}

#[test]
fn zero_half_angle_is_a_straight_segment() {
    let s = shape(0.0);
    assert_eq!((s.f, s.df, s.g, s.d2g), (1.0, 0.0, 0.0, 0.0));
    assert_eq!(s.d2f, 1.0 / 3.0);
    assert_eq!(s.dg, 1.0 / 6.0);
}

#[test]
fn semicircle_has_known_length_and_area() {
    // alpha = pi/2: a half circle on a chord of length 2 (radius 1).
    let arc = arc_local(&Vec2::new(2.0, 0.0), std::f64::consts::FRAC_PI_2);
    assert!((arc.length - std::f64::consts::PI).abs() < 4.0 * f64::EPSILON);
    assert!((arc.area - std::f64::consts::FRAC_PI_2).abs() < 4.0 * f64::EPSILON);
}

#[test]
fn five_variable_expansion_is_translation_invariant() {
    // Moving both ends together changes nothing: gradient rows of a and b cancel, and the
    // Hessian annihilates (1, 0, 1, 0, 0) and (0, 1, 0, 1, 0).
    let arc = arc_local(&Vec2::new(0.3, -0.7), 0.4);
    let g = expand_grad(&arc.grad_length);
    assert_eq!(g[0] + g[2], 0.0);
    assert_eq!(g[1] + g[3], 0.0);
    let h = expand_hess(&arc.hess_area);
    for row in &h {
        assert!((row[0] + row[2]).abs() < 1e-15 && (row[1] + row[3]).abs() < 1e-15);
    }
}
