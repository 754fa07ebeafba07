//! Validity of a state, checked after every solve apart from convergence (DESIGN.md
//! section 5): no two arcs cross except at a shared vertex, every face has positive area,
//! no `|alpha|` at pi, every film of positive length.
//!
//! Crossings are found by binning arc bounding boxes in fractional coordinates on the torus
//! and testing candidate pairs (all periodic images that can meet) with
//! [`crate::geometry::intersect::intersections`].

use crate::geometry::intersect::{intersections, PlacedArc};
use crate::math::{Real, Shift, Vec2};
use crate::network::{EdgeId, EdgeKind, Network};
use serde::{Deserialize, Serialize};

/// An intersection within this distance of a shared vertex (relative to the shorter chord)
/// is the vertex itself: tangent arcs at theta = 0 locate their double root only to
/// `~ sqrt(eps)`.
const SHARED_VERTEX_RTOL: Real = 1e-6;
/// Largest shared-vertex radius (relative to the shorter chord) when nearly straight arcs
/// make the intersection ill-conditioned; crossings closer to a shared vertex than this are
/// not seen.
const SHARED_VERTEX_MAX_RTOL: Real = 1e-3;
/// `|alpha|` closer than this to pi is degenerate.
const ALPHA_PI_MARGIN: Real = 1e-6;

/// What is wrong with a state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Defect {
    /// Two arcs cross away from a shared vertex.
    Crossing { edges: [u32; 2], at: [Real; 2] },
    /// A face has non-positive area.
    NonPositiveArea { face: u32, area: Real },
    /// A film has zero length.
    ZeroFilm { edge: u32 },
    /// A half-angle is at pi.
    AlphaAtPi { edge: u32, alpha: Real },
    /// A non-finite coordinate or angle.
    NonFinite,
}

/// Result of the validity check.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Validity {
    pub defects: Vec<Defect>,
}

impl Validity {
    pub fn is_valid(&self) -> bool {
        self.defects.is_empty()
    }
}

fn placed(net: &Network, e: usize, shift: Vec2) -> PlacedArc {
    let ed = &net.edges[e];
    PlacedArc {
        a: net.positions[ed.tail.idx()] + shift,
        c: net.edge_chord(EdgeId(e as u32)),
        alpha: ed.alpha,
    }
}

/// Check a state. Reports at most a few crossings (the first found).
pub fn check(net: &Network) -> Validity {
    let mut defects = Vec::new();
    if net.positions.iter().any(|p| !p.x.is_finite() || !p.y.is_finite())
        || net.edges.iter().any(|e| !e.alpha.is_finite())
    {
        return Validity { defects: vec![Defect::NonFinite] };
    }
    for (e, ed) in net.edges.iter().enumerate() {
        if ed.alpha.abs() >= std::f64::consts::PI - ALPHA_PI_MARGIN {
            defects.push(Defect::AlphaAtPi { edge: e as u32, alpha: ed.alpha });
        }
        if net.edge_kind(EdgeId(e as u32)) == EdgeKind::Film
            && net.edge_chord(EdgeId(e as u32)).norm() == 0.0
        {
            defects.push(Defect::ZeroFilm { edge: e as u32 });
        }
    }
    for (f, a) in net.face_areas().iter().enumerate() {
        if a.is_nan() || *a <= 0.0 {
            defects.push(Defect::NonPositiveArea { face: f as u32, area: *a });
        }
    }
    find_crossings(net, &mut defects, 8);
    Validity { defects }
}

/// Crossings of arcs, at most `max_report` of them, with candidate pairs from bins
/// ([`find_crossings_binned`]).
fn find_crossings(net: &Network, defects: &mut Vec<Defect>, max_report: usize) {
    find_crossings_binned(net, defects, max_report, false, false);
}

/// The pairs of arcs with no vertex in common that cross, at most `max` of them (those of
/// the crossings [`check`] reports, in the same order). Arcs through a shared vertex that
/// meet again elsewhere are left out: at theta = 0 two sides at a corner leave it tangent
/// and meet again at round-off distances (the solver's rotation check watches the order of
/// the arcs at a vertex).
pub fn crossing_pairs(net: &Network, max: usize) -> Vec<[u32; 2]> {
    let mut defects = Vec::new();
    find_crossings_binned(net, &mut defects, max, false, true);
    defects
        .iter()
        .filter_map(|d| match d {
            Defect::Crossing { edges, .. } => Some(*edges),
            _ => None,
        })
        .collect()
}

/// Bins hold this many arcs' typical extents across (see [`find_crossings_binned`]).
const BIN_EXTENTS: Real = 2.0;

/// [`find_crossings`], or with `brute` every pair of arcs in every nearby image.
///
/// Each arc goes into every bin (in fractional coordinates on the torus) that its bounding
/// box meets, and two arcs are a candidate pair when they share a bin; each pair is tested
/// once, in order of its edges. Bins are [`BIN_EXTENTS`] mean extents wide, so that one large
/// Plateau border's long sides (at phi = 0.213, 1500 bubbles, a border of 37 bubble areas)
/// span many bins instead of making every bin as wide as they are. The images tested for a
/// pair are the minimum image of its centres and its eight neighbours, which holds while no
/// arc is wider than a third of the cell; wider ones make the test brute force.
/// With `apart`, only arcs with no vertex in common are tested ([`crossing_pairs`]).
fn find_crossings_binned(
    net: &Network,
    defects: &mut Vec<Defect>,
    max_report: usize,
    brute: bool,
    apart: bool,
) {
    let ne = net.n_edges();
    let lat = net.lattice;
    // Bounding boxes and their centres (in the unwrapped frame of each tail).
    let arcs: Vec<PlacedArc> = (0..ne).map(|e| placed(net, e, Vec2::zeros())).collect();
    let boxes: Vec<(Vec2, Vec2)> = arcs.iter().map(|a| a.bbox()).collect();
    let extents: Vec<Real> = boxes.iter().map(|(lo, hi)| (hi - lo).norm()).collect();
    let ext = extents.iter().copied().fold(0.0, Real::max);
    let h1 = lat.l1.norm();
    let h2 = lat.l2.norm();
    let area = lat.area();
    // Width of the cell across each lattice direction.
    let w1 = area / h2;
    let w2 = area / h1;
    let brute = brute || w1 < 3.0 * ext || w2 < 3.0 * ext;
    let shared = |e1: usize, e2: usize| {
        let a = &net.edges[e1];
        let b = &net.edges[e2];
        [a.tail, a.head].iter().any(|v| *v == b.tail || *v == b.head)
    };
    let test_pair = |e1: usize, e2: usize, shifts: &[Shift], defects: &mut Vec<Defect>| {
        if apart && shared(e1, e2) {
            return;
        }
        for &s in shifts {
            if e1 == e2 && s == Shift::ZERO {
                continue;
            }
            let off = lat.shift(s);
            let (lo1, hi1) = boxes[e1];
            let (lo2, hi2) = (boxes[e2].0 + off, boxes[e2].1 + off);
            let pad = 1e-12 * ext;
            if lo1.x > hi2.x + pad
                || lo2.x > hi1.x + pad
                || lo1.y > hi2.y + pad
                || lo2.y > hi1.y + pad
            {
                continue;
            }
            let p = arcs[e1];
            let mut q = arcs[e2];
            q.a += off;
            let l_min = p.c.norm().min(q.c.norm());
            // Circle-circle intersections lose accuracy like sqrt(eps) R for large radii R
            // (nearly straight arcs): widen the shared-vertex radius accordingly, at most to
            // SHARED_VERTEX_MAX_RTOL of the shorter chord.
            let radius = |a: &PlacedArc| {
                if a.alpha.abs() < crate::geometry::intersect::STRAIGHT_ALPHA {
                    0.0
                } else {
                    a.circle().1
                }
            };
            let cond = Real::EPSILON.sqrt() * radius(&p).max(radius(&q));
            let tol = (SHARED_VERTEX_RTOL * l_min).max(cond.min(SHARED_VERTEX_MAX_RTOL * l_min));
            let qends = [q.a, q.end()];
            let could_share = shared(e1, e2);
            // The ends of `p` at an end of `q` (within `tol`), for arcs that may share a vertex.
            let mut common = [p.a, p.end()]
                .into_iter()
                .filter(|a| could_share && qends.iter().any(|b| (a - b).norm() <= tol));
            let crossing = match (common.next(), common.next()) {
                // Two circles through both ends meet nowhere else.
                (Some(_), Some(_)) => None,
                // Arcs through a shared vertex: their only other meeting point, computed from
                // the vertex (well conditioned where the two are tangent, as at a theta = 0
                // cusp). Measured at theta = 0 (100 bubbles, phi = 0.158): the two sides of a
                // cusp met, by the general formula, 5.8e-7 from their vertex, outside its
                // radius of 4.8e-7.
                (Some(v), None) => crate::geometry::intersect::second_intersection(&p, &q, v)
                    .filter(|x| (x - v).norm() > SHARED_VERTEX_RTOL * l_min),
                (None, _) => intersections(&p, &q).into_iter().next(),
            };
            if let Some(x) = crossing {
                if defects.len() < max_report {
                    defects
                        .push(Defect::Crossing { edges: [e1 as u32, e2 as u32], at: [x.x, x.y] });
                }
                return;
            }
        }
    };
    if brute {
        let r = 2;
        let shifts: Vec<Shift> =
            (-r..=r).flat_map(|i| (-r..=r).map(move |j| Shift::new(i, j))).collect();
        for e1 in 0..ne {
            for e2 in e1..ne {
                test_pair(e1, e2, &shifts, defects);
            }
        }
        return;
    }
    let typical = BIN_EXTENTS * extents.iter().sum::<Real>() / ne as Real;
    // (At most about 4 bins per arc: more bins than arcs only cost memory.)
    let most = (2.0 * (ne as Real).sqrt()).ceil().clamp(1.0, 4096.0);
    let nb1 = (w1 / typical).floor().clamp(1.0, most) as i64;
    let nb2 = (w2 / typical).floor().clamp(1.0, most) as i64;
    // The bins each arc's box meets: a range in each direction (unwrapped, at most all).
    let ranges: Vec<[i64; 4]> = boxes
        .iter()
        .map(|(lo, hi)| {
            let corners = [*lo, Vec2::new(hi.x, lo.y), Vec2::new(lo.x, hi.y), *hi];
            let (mut u0, mut u1, mut v0, mut v1) =
                (Real::INFINITY, Real::NEG_INFINITY, Real::INFINITY, Real::NEG_INFINITY);
            for c in &corners {
                let (u, v) = lat.to_fractional(c);
                (u0, u1, v0, v1) = (u0.min(u), u1.max(u), v0.min(v), v1.max(v));
            }
            // (Padded by far more than the pair test's own 1e-12 of the extent.)
            let pad = 1e-9;
            let i0 = ((u0 - pad) * nb1 as Real).floor() as i64;
            let i1 = ((u1 + pad) * nb1 as Real).floor() as i64;
            let j0 = ((v0 - pad) * nb2 as Real).floor() as i64;
            let j1 = ((v1 + pad) * nb2 as Real).floor() as i64;
            [i0, i1.min(i0 + nb1 - 1), j0, j1.min(j0 + nb2 - 1)]
        })
        .collect();
    let bins_of = |e: usize| {
        let [i0, i1, j0, j1] = ranges[e];
        (j0..=j1).flat_map(move |j| {
            (i0..=i1).map(move |i| (i.rem_euclid(nb1) + nb1 * j.rem_euclid(nb2)) as usize)
        })
    };
    let mut bins: Vec<Vec<usize>> = vec![Vec::new(); (nb1 * nb2) as usize];
    for e in 0..ne {
        for b in bins_of(e) {
            bins[b].push(e);
        }
    }
    let centres: Vec<Vec2> = boxes.iter().map(|(lo, hi)| (lo + hi) * 0.5).collect();
    let all_shifts: [Shift; 9] =
        std::array::from_fn(|k| Shift::new(k as i32 / 3 - 1, k as i32 % 3 - 1));
    // `seen[e2] == e1`: the pair is already a candidate of e1.
    let mut seen = vec![usize::MAX; ne];
    let mut candidates = Vec::new();
    let mut shifts = [Shift::ZERO; 9];
    for e1 in 0..ne {
        candidates.clear();
        for b in bins_of(e1) {
            for &e2 in &bins[b] {
                if e2 >= e1 && seen[e2] != e1 {
                    seen[e2] = e1;
                    candidates.push(e2);
                }
            }
        }
        candidates.sort_unstable();
        for &e2 in &candidates {
            // Minimum-image shift of e2's centre next to e1's.
            let (u, v) = lat.to_fractional(&(centres[e1] - centres[e2]));
            let base = Shift::new(u.round() as i32, v.round() as i32);
            for (s, a) in shifts.iter_mut().zip(&all_shifts) {
                *s = *a + base;
            }
            test_pair(e1, e2, &shifts, defects);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Every crossing pair, sorted, by the binned search or by brute force.
    fn crossing_pairs(net: &Network, brute: bool) -> Vec<[u32; 2]> {
        let mut defects = Vec::new();
        find_crossings_binned(net, &mut defects, usize::MAX, brute, false);
        let mut pairs: Vec<[u32; 2]> = defects
            .iter()
            .filter_map(|d| match d {
                Defect::Crossing { edges, .. } => Some(*edges),
                _ => None,
            })
            .collect();
        pairs.sort_unstable();
        pairs
    }

    /// The binned search finds the crossings that testing every pair in every image finds,
    /// on a foam without any and on the same foam with its vertices displaced and its arcs
    /// bent at random, some to |alpha| near pi. Measured: the displaced foam has 452
    /// crossings, in 18 x 18 bins, its widest arc's box about three bins across.
    #[test]
    fn binned_crossings_are_the_brute_force_crossings() {
        let net = crate::network::disorder::wet_test_foam(150, 7, 0.05);
        assert_eq!(crossing_pairs(&net, false), Vec::<[u32; 2]>::new());
        assert_eq!(crossing_pairs(&net, true), Vec::<[u32; 2]>::new());
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let mut bent = net.clone();
        for p in &mut bent.positions {
            p.x += rng.random_range(-0.15..0.15);
            p.y += rng.random_range(-0.15..0.15);
        }
        for e in &mut bent.edges {
            e.alpha = if rng.random_range(0.0..1.0) < 0.02 {
                rng.random_range(-3.0..3.0)
            } else {
                e.alpha + rng.random_range(-0.3..0.3)
            };
        }
        let binned = crossing_pairs(&bent, false);
        assert!(binned.len() > 20, "the displaced foam has crossings: {}", binned.len());
        assert_eq!(binned, crossing_pairs(&bent, true));
    }
}
