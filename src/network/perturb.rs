//! Seeded random perturbation of a state: every vertex moves by a uniform random vector in
//! a disc of radius `displacement`, every half-angle by a uniform amount in
//! `[-alpha_amplitude, alpha_amplitude]`. ChaCha8 from the seed: same seed, same start, bit
//! for bit.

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
        for e in &mut net.edges {
            e.alpha += rng.random_range(-alpha_amplitude..=alpha_amplitude);
        }
    }
}
