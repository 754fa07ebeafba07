//! Scalar and vector aliases and the periodic lattice.
//!
//! No algorithm names a concrete nalgebra type: they use [`Real`] and [`Vec2`].
//! A periodic image shift is its own small type, [`Shift`]: the integer offset `(i, j)` of
//! a lattice translation `i L1 + j L2`.

use serde::{Deserialize, Serialize};

/// The floating-point type used throughout.
pub type Real = f64;
/// A 2-vector.
pub type Vec2 = nalgebra::Vector2<Real>;

/// 2D cross product `u x w = u_x w_y - u_y w_x`.
#[inline]
pub fn cross(u: &Vec2, w: &Vec2) -> Real {
    u.x * w.y - u.y * w.x
}

/// Rotate by -90 degrees: `(w_y, -w_x)`, the right normal of `w`.
#[inline]
pub fn perp_right(w: &Vec2) -> Vec2 {
    Vec2::new(w.y, -w.x)
}

/// Integer periodic image offset `(i, j)`: the translation `i L1 + j L2`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Shift {
    pub i: i32,
    pub j: i32,
}

impl Shift {
    pub const ZERO: Shift = Shift { i: 0, j: 0 };
    pub fn new(i: i32, j: i32) -> Self {
        Shift { i, j }
    }
}

impl std::ops::Neg for Shift {
    type Output = Shift;
    fn neg(self) -> Shift {
        Shift { i: -self.i, j: -self.j }
    }
}

impl std::ops::Add for Shift {
    type Output = Shift;
    fn add(self, o: Shift) -> Shift {
        Shift { i: self.i + o.i, j: self.j + o.j }
    }
}

impl std::ops::Sub for Shift {
    type Output = Shift;
    fn sub(self, o: Shift) -> Shift {
        Shift { i: self.i - o.i, j: self.j - o.j }
    }
}

/// A periodic box spanned by the lattice vectors `l1`, `l2` (counter-clockwise: `l1 x l2 > 0`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Lattice {
    pub l1: Vec2,
    pub l2: Vec2,
}

impl Lattice {
    pub fn new(l1: Vec2, l2: Vec2) -> Self {
        Lattice { l1, l2 }
    }

    /// The translation vector `i L1 + j L2`.
    #[inline]
    pub fn shift(&self, s: Shift) -> Vec2 {
        self.l1 * Real::from(s.i) + self.l2 * Real::from(s.j)
    }

    /// Box area `|L1 x L2|`.
    pub fn area(&self) -> Real {
        cross(&self.l1, &self.l2).abs()
    }

    /// Fractional coordinates `(u, v)` with `x = u L1 + v L2`.
    pub fn to_fractional(&self, x: &Vec2) -> (Real, Real) {
        let det = cross(&self.l1, &self.l2);
        (cross(x, &self.l2) / det, cross(&self.l1, x) / det)
    }

    /// The same lattice scaled by `s` in both directions.
    pub fn scaled(&self, s: Real) -> Lattice {
        Lattice { l1: self.l1 * s, l2: self.l2 * s }
    }

    /// Wrap `x` into the fundamental cell; returns the wrapped point and the shift `k`
    /// such that `x = wrapped + shift(k)`.
    pub fn wrap(&self, x: &Vec2) -> (Vec2, Shift) {
        let (u, v) = self.to_fractional(x);
        let k = Shift::new(u.floor() as i32, v.floor() as i32);
        (x - self.shift(k), k)
    }
}

/// FNV-1a (64 bits) offset basis: the start of [`fnv1a`].
pub const FNV1A_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;

/// One FNV-1a (64 bits) step: fold the word `x` into the hash `h`. Not cryptographic; for
/// cache keys and file fingerprints.
pub fn fnv1a(h: u64, x: u64) -> u64 {
    (h ^ x).wrapping_mul(0x0100_0000_01b3)
}
