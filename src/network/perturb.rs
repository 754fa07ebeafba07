//! Seeded random perturbation of a state: every vertex moves by a uniform random vector in
//! a disc of radius `displacement`; the half-angle of an edge of chord `l` changes by a
//! uniform amount in `[-a, a]` with `a = alpha_amplitude * l_min / l` (`l_min` the shortest
//! chord), so that no arc's sagitta moves by more than `alpha_amplitude * l_min / 2`: short
//! films next to long border sides are not swamped. ChaCha8 from the seed: same seed, same
//! start, bit for bit.

use super::Network;
use crate::math::{Real, Vec2};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Perturb `net` in place.
pub fn perturb(net: &mut Network, displacement: Real, alpha_amplitude: Real, seed: u64) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    for x in &mut net.positions {
        // Uniform in the disc by rejection from the square.
        let d = loop {
            let v = Vec2::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
            if v.norm_squared() <= 1.0 {
                break v;
            }
        };
        *x += d * displacement;
    }
    if alpha_amplitude > 0.0 {
        let chords: Vec<Real> =
            (0..net.n_edges()).map(|e| net.edge_chord(super::EdgeId(e as u32)).norm()).collect();
        let l_min = chords.iter().copied().fold(Real::INFINITY, Real::min);
        for (e, l) in net.edges.iter_mut().zip(&chords) {
            let a = alpha_amplitude * l_min / l;
            e.alpha += rng.random_range(-1.0..=1.0) * a;
        }
    }
}
