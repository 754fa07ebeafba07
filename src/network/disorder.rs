//! Disordered dry foams: periodic Voronoi tessellations of seeded points with target areas
//! from a chosen distribution (DESIGN.md section 7, issue 3).
//!
//! The box is the square of side `sqrt(N)`, so that the mean bubble area is 1. The point
//! process ([`PointProcess`]) sets the disorder of the Voronoi cells (Poisson points give
//! `p ~ 0.03`, hard-core points less); an area distribution ([`AreaDistribution`]) gives
//! larger polydispersities `p = R21 / <R^2>^(1/2) - 1` ([`crate::observe::polydispersity`]):
//!
//! * [`AreaDistribution::Cells`]: the targets are the Voronoi cells' own areas;
//! * [`AreaDistribution::Lognormal`]: `ln A` normal of standard deviation `sigma`, for which
//!   `p = exp(sigma^2 / 8) - 1` exactly in the limit of many bubbles
//!   (`<A^(1/2)> = <A>^(1/2) exp(-sigma^2 / 8)`);
//! * [`AreaDistribution::Bidisperse`]: `round(f N)` bubbles of area `r a` and the rest of area
//!   `a`, for which `p = ((1 - f + f r)^(1/2)) / (1 - f + f r^(1/2)) - 1`.
//!
//! Drawn areas are normalised so that they sum to the box area (mean exactly 1 up to
//! round-off) and are given to the cells by rank (the largest drawn area to the largest cell,
//! and so on), which makes the start as close to the targets as a Voronoi tessellation can
//! be; the relaxation ([`crate::topology::relax_dry`]) takes it the rest of the way.
//!
//! Every random choice comes from [`DisorderSpec::seed`]: the points from the `ChaCha8`
//! stream 0 of the seed (as in [`super::voronoi`]), the areas from stream 1. Same seed, same
//! foam, bit for bit.
//!
//! Entry points: [`DisorderSpec`] (validated by [`DisorderSpec::validate`]),
//! [`draw_areas`], [`voronoi_dry`].

use super::voronoi::{self, VoronoiError};
use super::{FaceKind, Network};
use crate::math::{Lattice, Real, Vec2};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Largest number of bubbles accepted: the Voronoi builder is tested to 1e5 and vertex ids
/// are `u32`; beyond that a foam does not fit the solver's memory anyway.
pub const MAX_BUBBLES: usize = 1_000_000;
/// Largest lognormal width `sigma` of `ln A`: `sigma = 2` already spans areas over a factor
/// `e^8 ~ 3000` between the 2nd and the 98th percentile (`p = 0.65`).
pub const MAX_LOGNORMAL_SIGMA: Real = 2.0;
/// Largest bidisperse area ratio: beyond it the small bubbles are far smaller than a film of a
/// large one and the Voronoi start is hopeless.
pub const MAX_BIDISPERSE_RATIO: Real = 100.0;
/// ChaCha8 stream of the area draws (points use stream 0 of the same seed).
const AREA_STREAM: u64 = 1;

/// How the Voronoi generators are placed.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum PointProcess {
    /// Independent uniform points.
    Poisson,
    /// Random sequential addition with minimum distance `min_distance` in units of the mean
    /// spacing `sqrt(A_box / N) = 1`; valid range `[0, 0.8]` (RSA jams near 0.83).
    HardCore { min_distance: Real },
}

/// Where the target areas come from.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum AreaDistribution {
    /// The Voronoi cells' own areas.
    Cells,
    /// `ln A` normal with standard deviation `sigma` in `(0, MAX_LOGNORMAL_SIGMA]`.
    Lognormal { sigma: Real },
    /// A fraction `fraction` in `(0, 1)` of the bubbles (by number) `ratio` times larger in
    /// area than the others, `ratio` in `[1, MAX_BIDISPERSE_RATIO]`.
    Bidisperse { ratio: Real, fraction: Real },
}

/// A disordered foam: size, seed, point process and area distribution.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct DisorderSpec {
    /// Number of bubbles, `1..=MAX_BUBBLES` (10 and up make sense; 2 or 3 are degenerate).
    pub n_bubbles: usize,
    /// The one seed of every random choice.
    pub seed: u64,
    pub points: PointProcess,
    pub areas: AreaDistribution,
}

impl Default for DisorderSpec {
    /// 1500 Poisson-Voronoi cells with their own areas, seed 1 (the paper's foam size).
    fn default() -> Self {
        DisorderSpec {
            n_bubbles: 1500,
            seed: 1,
            points: PointProcess::Poisson,
            areas: AreaDistribution::Cells,
        }
    }
}

/// Why a disordered foam could not be built.
#[derive(Debug, thiserror::Error)]
pub enum DisorderError {
    #[error("invalid parameter {name} = {value}: expected {expected}")]
    InvalidParameter { name: &'static str, value: String, expected: &'static str },
    #[error("periodic Voronoi of {n} points (seed {seed}): {source}")]
    Voronoi {
        n: usize,
        seed: u64,
        #[source]
        source: VoronoiError,
    },
}

fn invalid(name: &'static str, value: impl ToString, expected: &'static str) -> DisorderError {
    DisorderError::InvalidParameter { name, value: value.to_string(), expected }
}

impl DisorderSpec {
    /// Check every parameter against its documented range.
    pub fn validate(&self) -> Result<(), DisorderError> {
        if !(1..=MAX_BUBBLES).contains(&self.n_bubbles) {
            return Err(invalid("n_bubbles", self.n_bubbles, "an integer 1..=1000000"));
        }
        if let PointProcess::HardCore { min_distance } = self.points {
            if !(min_distance.is_finite() && (0.0..=0.8).contains(&min_distance)) {
                return Err(invalid(
                    "min_distance",
                    min_distance,
                    "a fraction of the mean spacing in [0, 0.8]",
                ));
            }
        }
        match self.areas {
            AreaDistribution::Cells => {}
            AreaDistribution::Lognormal { sigma } => {
                if !(sigma.is_finite() && sigma > 0.0 && sigma <= MAX_LOGNORMAL_SIGMA) {
                    return Err(invalid("sigma", sigma, "a width of ln A in (0, 2]"));
                }
            }
            AreaDistribution::Bidisperse { ratio, fraction } => {
                if !(ratio.is_finite() && (1.0..=MAX_BIDISPERSE_RATIO).contains(&ratio)) {
                    return Err(invalid("ratio", ratio, "an area ratio in [1, 100]"));
                }
                if !(fraction.is_finite() && fraction > 0.0 && fraction < 1.0) {
                    return Err(invalid("fraction", fraction, "a number fraction in (0, 1)"));
                }
            }
        }
        Ok(())
    }

    /// The square box of side `sqrt(N)` (mean area 1).
    pub fn lattice(&self) -> Lattice {
        let side = (self.n_bubbles as Real).sqrt();
        Lattice::new(Vec2::new(side, 0.0), Vec2::new(0.0, side))
    }

    /// The seeded generators in the box.
    pub fn points(&self) -> Result<Vec<Vec2>, DisorderError> {
        self.validate()?;
        let lat = self.lattice();
        let (n, seed) = (self.n_bubbles, self.seed);
        match self.points {
            PointProcess::Poisson => Ok(voronoi::poisson_points(&lat, n, seed)),
            PointProcess::HardCore { min_distance } => {
                voronoi::hard_core_points(&lat, n, min_distance, seed)
                    .map_err(|source| DisorderError::Voronoi { n, seed, source })
            }
        }
    }
}

/// A standard normal deviate by Box-Muller (one of the pair; `u1` in `(0, 1]` so the
/// logarithm is finite).
fn standard_normal(rng: &mut ChaCha8Rng) -> Real {
    let u1: Real = 1.0 - rng.random_range(0.0..1.0);
    let u2: Real = rng.random_range(0.0..1.0);
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// `n` areas drawn from `dist` with the `ChaCha8` stream 1 of `seed`, scaled to mean 1.
/// [`AreaDistribution::Cells`] has nothing to draw and gives `None`.
///
/// Bidisperse: exactly `round(fraction n)` large bubbles (at least one, at most `n - 1` for
/// `n >= 2`), at positions chosen by a seeded partial Fisher-Yates shuffle, so that the set of
/// areas (and `p`) is exact.
pub fn draw_areas(dist: &AreaDistribution, n: usize, seed: u64) -> Option<Vec<Real>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(AREA_STREAM);
    let mut a: Vec<Real> = match *dist {
        AreaDistribution::Cells => return None,
        AreaDistribution::Lognormal { sigma } => {
            (0..n).map(|_| (sigma * standard_normal(&mut rng)).exp()).collect()
        }
        AreaDistribution::Bidisperse { ratio, fraction } => {
            let k =
                if n >= 2 { ((fraction * n as Real).round() as usize).clamp(1, n - 1) } else { 0 };
            let mut a = vec![1.0; n];
            let mut idx: Vec<usize> = (0..n).collect();
            for i in 0..k {
                let j = rng.random_range(i..n);
                idx.swap(i, j);
                a[idx[i]] = ratio;
            }
            a
        }
    };
    let mean = a.iter().sum::<Real>() / n as Real;
    for x in &mut a {
        *x /= mean;
    }
    Some(a)
}

/// The dry network of the periodic Voronoi tessellation of `spec`'s points, every cell a
/// bubble whose target is its own area ([`AreaDistribution::Cells`]) or a drawn area
/// assigned by rank. Targets are scaled to sum to the box area `N`, the last one set to the
/// remainder so that the sum is the box area to one rounding (a dry foam's areas sum to the
/// box identically). The start is straight-edged and, for drawn areas, off target: relax it
/// with [`crate::topology::relax_dry`].
pub fn voronoi_dry(spec: &DisorderSpec) -> Result<Network, DisorderError> {
    let points = spec.points()?;
    let lat = spec.lattice();
    let (n, seed) = (spec.n_bubbles, spec.seed);
    let vd = voronoi::periodic_voronoi(&lat, &points).map_err(|source| DisorderError::Voronoi {
        n,
        seed,
        source,
    })?;
    let mut net = Network::dry_from_graph(&vd.graph);
    let cell_areas: Vec<Real> =
        net.faces.iter().map(|f| net.loop_polygon_area(f.loops[0])).collect();
    let mut targets = match draw_areas(&spec.areas, cell_areas.len(), seed) {
        None => cell_areas.clone(),
        Some(mut drawn) => {
            // Rank matching: sort both, hand the k-th largest drawn area to the k-th largest
            // cell (ties broken by face index: deterministic).
            drawn.sort_by(|a, b| a.total_cmp(b));
            let mut order: Vec<usize> = (0..cell_areas.len()).collect();
            order.sort_by(|&i, &j| cell_areas[i].total_cmp(&cell_areas[j]).then(i.cmp(&j)));
            let mut t = vec![0.0; cell_areas.len()];
            for (rank, &f) in order.iter().enumerate() {
                t[f] = drawn[rank];
            }
            t
        }
    };
    normalise_to_box(&mut targets, lat.area());
    for (face, t) in net.faces.iter_mut().zip(&targets) {
        face.kind = FaceKind::Bubble { target: *t };
    }
    Ok(net)
}

/// Scale `t` to sum to `box_area`, the last entry taking the remainder.
pub(crate) fn normalise_to_box(t: &mut [Real], box_area: Real) {
    let Some(last) = t.len().checked_sub(1) else { return };
    let s = box_area / t.iter().sum::<Real>();
    for x in t.iter_mut() {
        *x *= s;
    }
    let rest: Real = t[..last].iter().sum();
    t[last] = box_area - rest;
}

/// A wet Poisson-Voronoi foam for unit tests: `n_bubbles` cells of their own areas (seed
/// `seed`), decorated at liquid fraction `phi` with border sides of half-angle 0.1.
#[cfg(test)]
pub(crate) fn wet_test_foam(n_bubbles: usize, seed: u64, phi: Real) -> Network {
    let dry = voronoi_dry(&DisorderSpec { n_bubbles, seed, ..DisorderSpec::default() })
        .expect("a test foam builds");
    super::decorate::wet_from_dry(&dry, phi, 0.1).expect("a test foam decorates")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Sampling error of `p` for 20000 lognormal bubbles: `p ~ sigma^2 / 8` with relative
    /// standard error `~ 2 sqrt(2 / n)`, a few percent.
    const P_SAMPLE_RTOL: Real = 0.05;

    fn p_of(a: &[Real]) -> Real {
        let n = a.len() as Real;
        let m2: Real = a.iter().sum::<Real>() / n;
        let m1: Real = a.iter().map(|x| x.sqrt()).sum::<Real>() / n;
        m2.sqrt() / m1 - 1.0
    }

    #[test]
    fn drawn_areas_have_mean_one_and_the_predicted_polydispersity() {
        let n = 20_000;
        for sigma in [0.3, 0.7, 1.1] {
            let a = draw_areas(&AreaDistribution::Lognormal { sigma }, n, 4).unwrap();
            let mean = a.iter().sum::<Real>() / n as Real;
            assert!((mean - 1.0).abs() < 1e-12);
            let p = p_of(&a);
            let exact = (sigma * sigma / 8.0).exp() - 1.0;
            assert!((p / exact - 1.0).abs() < P_SAMPLE_RTOL, "sigma {sigma}: {p} vs {exact}");
        }
        let (r, f) = (10.0, 0.3);
        let a =
            draw_areas(&AreaDistribution::Bidisperse { ratio: r, fraction: f }, 1000, 2).unwrap();
        let large = a.iter().filter(|&&x| x > 1.0).count();
        assert_eq!(large, 300);
        let exact = (1.0 - f + f * r as Real).sqrt() / (1.0 - f + f * r.sqrt()) - 1.0;
        assert!((p_of(&a) - exact).abs() < 1e-12);
    }

    #[test]
    fn builder_is_seeded_and_targets_sum_to_the_box() {
        for areas in [
            AreaDistribution::Cells,
            AreaDistribution::Lognormal { sigma: 0.5 },
            AreaDistribution::Bidisperse { ratio: 4.0, fraction: 0.5 },
        ] {
            let spec =
                DisorderSpec { n_bubbles: 200, seed: 9, points: PointProcess::Poisson, areas };
            let a = voronoi_dry(&spec).unwrap();
            let b = voronoi_dry(&spec).unwrap();
            assert_eq!(a, b);
            a.check_invariants().unwrap();
            let s: Real = a.faces.iter().filter_map(|f| f.target()).sum();
            assert!((s - 200.0).abs() < 1e-12);
            let c = voronoi_dry(&DisorderSpec { seed: 10, ..spec }).unwrap();
            assert_ne!(a, c);
        }
    }

    #[test]
    fn bad_parameters_are_named() {
        let bad = [
            DisorderSpec { n_bubbles: 0, ..Default::default() },
            DisorderSpec {
                points: PointProcess::HardCore { min_distance: 0.95 },
                ..Default::default()
            },
            DisorderSpec {
                areas: AreaDistribution::Lognormal { sigma: -1.0 },
                ..Default::default()
            },
            DisorderSpec {
                areas: AreaDistribution::Bidisperse { ratio: 2.0, fraction: 1.0 },
                ..Default::default()
            },
        ];
        let names = ["n_bubbles", "min_distance", "sigma", "fraction"];
        for (s, name) in bad.iter().zip(names) {
            match s.validate() {
                Err(DisorderError::InvalidParameter { name: got, .. }) => assert_eq!(got, name),
                other => panic!("{name}: {other:?}"),
            }
        }
    }
}
