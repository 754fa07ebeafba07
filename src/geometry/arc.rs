//! Length and signed segment area of one circular arc, with exact gradients and Hessians.
//!
//! An arc runs from `a` to `b'` (the periodic image of its head), chord `c = b' - a`,
//! `l = |c|`, signed half-angle `alpha` in `(-pi, pi)` between the chord and the tangent at
//! `a`, positive when the arc bulges to the left of `a -> b'` (DESIGN.md section 3):
//!
//! * length `L = l f(alpha)`, `f(a) = a / sin a`;
//! * signed area between chord and arc `S = l^2 g(alpha)`, `g(a) = (a - sin a cos a) / (4 sin^2 a)`;
//! * curvature `kappa = 2 sin(alpha) / l`.
//!
//! The numerators of `f'`, `f''`, `g`, `g'`, `g''` cancel catastrophically near `alpha = 0`;
//! they are evaluated from their own power series (no cancellation) for `|alpha| < 1`, and
//! the whole functions from short Taylor series for `|alpha| < 1e-4`.
//!
//! Entry point: [`arc_local`], derivatives in the three local variables `(c_x, c_y, alpha)`;
//! [`expand_grad`] and [`expand_hess`] map them to the five variables
//! `(a_x, a_y, b_x, b_y, alpha)`.

use crate::math::{Real, Vec2};

/// Below this `|alpha|` the shape functions come from Taylor series through the fourth
/// order beyond the leading term: truncation `~ alpha^6 < 1e-24` relative.
const TAYLOR_ALPHA: Real = 1e-4;
/// Below this `|alpha|` the cancelling numerators are summed from their series
/// (terms shrink at least by `(2 alpha)^2 / 20 <= 0.2` each).
const SERIES_ALPHA: Real = 1.0;

/// The shape functions `f, g` and their first two derivatives at one half-angle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Shape {
    pub f: Real,
    pub df: Real,
    pub d2f: Real,
    pub g: Real,
    pub dg: Real,
    pub d2g: Real,
}

/// Sum `sum_{k >= k0} (-1)^k w(k) u^(2k+1) / (2k+1)!` until the terms vanish.
fn odd_series(u: Real, k0: u32, w: impl Fn(u32) -> Real) -> Real {
    let u2 = u * u;
    // term_k = u^(2k+1)/(2k+1)!
    let mut t = u;
    for k in 1..=k0 {
        t *= u2 / Real::from((2 * k) * (2 * k + 1));
    }
    let mut sum = 0.0;
    let mut k = k0;
    loop {
        let sign = if k.is_multiple_of(2) { 1.0 } else { -1.0 };
        let term = sign * w(k) * t;
        sum += term;
        if term.abs() <= 1e-18 * sum.abs() || k > k0 + 30 {
            break;
        }
        k += 1;
        t *= u2 / Real::from((2 * k) * (2 * k + 1));
    }
    sum
}

/// `f, f', f'', g, g', g''` at `alpha` (DESIGN.md section 3).
pub fn shape(alpha: Real) -> Shape {
    let a = alpha;
    if a.abs() < TAYLOR_ALPHA {
        let a2 = a * a;
        return Shape {
            f: 1.0 + a2 / 6.0 + 7.0 * a2 * a2 / 360.0,
            df: a / 3.0 + 7.0 * a * a2 / 90.0,
            d2f: 1.0 / 3.0 + 7.0 * a2 / 30.0,
            g: a / 6.0 + a * a2 / 45.0 + a * a2 * a2 / 315.0,
            dg: 1.0 / 6.0 + a2 / 15.0 + a2 * a2 / 63.0,
            d2g: 2.0 * a / 15.0 + 4.0 * a * a2 / 63.0,
        };
    }
    let (s, c) = a.sin_cos();
    // N = sin a - a cos a; P = a - sin a cos a; Q = a sin^2 a - 2 cos a N; M = a sin^2 a - 3 cos a N.
    let (n, p, q, m) = if a.abs() < SERIES_ALPHA {
        let u = 2.0 * a;
        // N(a) = sum_{k>=1} (-1)^(k+1) 2k a^(2k+1)/(2k+1)!
        let n = -odd_series(a, 1, |k| Real::from(2 * k));
        // P(a) = (u - sin u)/2 = sum_{k>=1} (-1)^(k+1) u^(2k+1) / (2 (2k+1)!)
        let p = -0.5 * odd_series(u, 1, |_| 1.0);
        // Q(a) = sum_{k>=1} (-1)^k (2k-3) u^(2k+1) / (4 (2k+1)!)
        let q = 0.25 * odd_series(u, 1, |k| Real::from(2 * k) - 3.0);
        // M(a) = sum_{k>=2} (-1)^k (k-1) u^(2k+1) / (2k+1)!
        let m = odd_series(u, 2, |k| Real::from(k) - 1.0);
        (n, p, q, m)
    } else {
        let n = s - a * c;
        (n, a - s * c, a * s * s - 2.0 * c * n, a * s * s - 3.0 * c * n)
    };
    let s2 = s * s;
    Shape {
        f: a / s,
        df: n / s2,
        d2f: q / (s2 * s),
        g: p / (4.0 * s2),
        dg: n / (2.0 * s2 * s),
        d2g: m / (2.0 * s2 * s2),
    }
}

/// `shape(alpha).g` alone, by the same operations (bit for bit): the face areas need only
/// `g`, and [`shape`]'s other series cost as much again (measured, one core: `shape` was 7 %
/// of the dry relaxation of 10^4 bubbles, half of it for the areas).
pub fn shape_g(alpha: Real) -> Real {
    let a = alpha;
    if a.abs() < TAYLOR_ALPHA {
        let a2 = a * a;
        return a / 6.0 + a * a2 / 45.0 + a * a2 * a2 / 315.0;
    }
    let s = a.sin();
    let p = if a.abs() < SERIES_ALPHA {
        -0.5 * odd_series(2.0 * a, 1, |_| 1.0)
    } else {
        a - s * a.cos()
    };
    p / (4.0 * (s * s))
}

/// `shape(alpha).f` alone, by the same operations (bit for bit).
pub fn shape_f(alpha: Real) -> Real {
    let a = alpha;
    if a.abs() < TAYLOR_ALPHA {
        let a2 = a * a;
        return 1.0 + a2 / 6.0 + 7.0 * a2 * a2 / 360.0;
    }
    a / a.sin()
}

/// Length and signed area of one arc with derivatives in the local variables
/// `y = (c_x, c_y, alpha)`.
#[derive(Clone, Copy, Debug)]
pub struct ArcLocal {
    pub chord_len: Real,
    pub length: Real,
    pub area: Real,
    pub grad_length: [Real; 3],
    pub hess_length: [[Real; 3]; 3],
    pub grad_area: [Real; 3],
    pub hess_area: [[Real; 3]; 3],
}

/// Evaluate one arc of chord `c` and half-angle `alpha`. The chord must be non-zero
/// (the solver's step guard keeps it so).
pub fn arc_local(c: &Vec2, alpha: Real) -> ArcLocal {
    let sh = shape(alpha);
    let l2 = c.norm_squared();
    let l = l2.sqrt();
    let u = c / l;
    let mut hl = [[0.0; 3]; 3];
    let mut ha = [[0.0; 3]; 3];
    for i in 0..2 {
        for j in 0..2 {
            let delta = if i == j { 1.0 } else { 0.0 };
            hl[i][j] = sh.f * (delta - u[i] * u[j]) / l;
            ha[i][j] = 2.0 * sh.g * delta;
        }
        hl[i][2] = sh.df * u[i];
        hl[2][i] = hl[i][2];
        ha[i][2] = 2.0 * sh.dg * c[i];
        ha[2][i] = ha[i][2];
    }
    hl[2][2] = l * sh.d2f;
    ha[2][2] = l2 * sh.d2g;
    ArcLocal {
        chord_len: l,
        length: l * sh.f,
        area: l2 * sh.g,
        grad_length: [sh.f * u.x, sh.f * u.y, l * sh.df],
        hess_length: hl,
        grad_area: [2.0 * sh.g * c.x, 2.0 * sh.g * c.y, l2 * sh.dg],
        hess_area: ha,
    }
}

/// Map local derivatives in `(c, alpha)` to `(a_x, a_y, b_x, b_y, alpha)` with `c = b - a`.
pub fn expand_grad(g: &[Real; 3]) -> [Real; 5] {
    [-g[0], -g[1], g[0], g[1], g[2]]
}

/// Map a local Hessian in `(c, alpha)` to `(a_x, a_y, b_x, b_y, alpha)` with `c = b - a`.
pub fn expand_hess(h: &[[Real; 3]; 3]) -> [[Real; 5]; 5] {
    if !h.iter().flatten().all(|v| v.is_finite()) {
        return expand_hess_product(h);
    }
    // Each column of T (see `expand_hess_product`) has one entry, +-1: local variable p is
    // component IDX[p] of (c, alpha), with sign SIGN[p]. Of the product's terms for H5[p][q]
    // only SIGN[p] H3[IDX[p]][IDX[q]] SIGN[q] is not zero, and a sum of it and zeros is that
    // term, or +0 when it is a zero (hence the `0.0 +`): the product's entries bit for bit.
    // (A non-finite entry times zero is NaN, which the product spreads: it is kept for those.)
    const IDX: [usize; 5] = [0, 1, 0, 1, 2];
    const SIGN: [Real; 5] = [-1.0, -1.0, 1.0, 1.0, 1.0];
    let mut out = [[0.0; 5]; 5];
    for (p, row) in out.iter_mut().enumerate() {
        for (q, v) in row.iter_mut().enumerate() {
            *v = 0.0 + SIGN[p] * h[IDX[p]][IDX[q]] * SIGN[q];
        }
    }
    out
}

/// [`expand_hess`] as the product `T^T H3 T`, term by term.
fn expand_hess_product(h: &[[Real; 3]; 3]) -> [[Real; 5]; 5] {
    // T maps 5 -> 3: c_i = b_i - a_i, alpha = alpha. H5 = T^T H3 T.
    const T: [[Real; 5]; 3] =
        [[-1.0, 0.0, 1.0, 0.0, 0.0], [0.0, -1.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 0.0, 1.0]];
    let mut out = [[0.0; 5]; 5];
    for (p, row) in out.iter_mut().enumerate() {
        for (q, v) in row.iter_mut().enumerate() {
            let mut s = 0.0;
            for i in 0..3 {
                if T[i][p] == 0.0 {
                    continue;
                }
                for j in 0..3 {
                    s += T[i][p] * h[i][j] * T[j][q];
                }
            }
            *v = s;
        }
    }
    out
}

impl ArcLocal {
    /// Curvature `2 sin(alpha) / l` (signed: positive bulging left).
    pub fn curvature(alpha: Real, chord_len: Real) -> Real {
        2.0 * alpha.sin() / chord_len
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `expand_hess` is the product `T^T H3 T` bit for bit: on arcs' Hessians, and on
    /// matrices with zeros of both signs, infinities and NaN.
    #[test]
    fn expand_hess_is_the_product_bit_for_bit() {
        let bits = |m: [[Real; 5]; 5]| m.map(|r| r.map(Real::to_bits));
        let mut cases: Vec<[[Real; 3]; 3]> = Vec::new();
        for alpha in [0.0, 1e-9, 0.3, -1.2, 3.0] {
            let a = arc_local(&Vec2::new(0.7, -0.2), alpha);
            cases.push(a.hess_length);
            cases.push(a.hess_area);
        }
        let specials = [0.0, -0.0, 1.5, -2.25, 1e-300, Real::INFINITY, Real::NAN];
        for (k, v) in specials.iter().enumerate() {
            let mut h = [[0.3, -0.0, 0.0], [-0.0, 2.0, 0.1], [0.0, 0.1, -0.0]];
            h[k % 3][(k + 1) % 3] = *v;
            cases.push(h);
        }
        for h in &cases {
            assert_eq!(bits(expand_hess(h)), bits(expand_hess_product(h)), "{h:?}");
        }
    }

    /// `shape_f` and `shape_g` are `shape`'s `f` and `g` bit for bit, on every branch.
    #[test]
    fn shape_f_g_match_shape() {
        let mut alphas = vec![0.0, 1e-300, 1e-9, 0.999e-4, 1e-4, 0.3, 0.999, 1.0, 1.5, 3.1];
        for k in 0..20_000 {
            alphas.push(3.1 * (2.0 * k as Real / 20_000.0 - 1.0));
        }
        for a in alphas.iter().flat_map(|&a| [a, -a]) {
            let sh = shape(a);
            assert_eq!(shape_f(a).to_bits(), sh.f.to_bits(), "f at {a}");
            assert_eq!(shape_g(a).to_bits(), sh.g.to_bits(), "g at {a}");
        }
    }
}
