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

fn find_crossings(net: &Network, defects: &mut Vec<Defect>, max_report: usize) {
    let ne = net.n_edges();
    let lat = net.lattice;
    // Bounding boxes (in the unwrapped frame of each tail) and their fractional centres.
    let arcs: Vec<PlacedArc> = (0..ne).map(|e| placed(net, e, Vec2::zeros())).collect();
    let boxes: Vec<(Vec2, Vec2)> = arcs.iter().map(|a| a.bbox()).collect();
    let ext = boxes.iter().map(|(lo, hi)| (hi - lo).norm()).fold(0.0, Real::max);
    // Bin size in fractional units: at least the largest extent in each direction.
    let h1 = lat.l1.norm();
    let h2 = lat.l2.norm();
    let area = lat.area();
    // Width of the cell across each lattice direction.
    let w1 = area / h2;
    let w2 = area / h1;
    let nb1 = ((w1 / ext.max(1e-300)).floor() as usize).clamp(1, 4096);
    let nb2 = ((w2 / ext.max(1e-300)).floor() as usize).clamp(1, 4096);
    let brute = nb1 < 3 || nb2 < 3;
    let key = |e: usize| {
        let centre = (boxes[e].0 + boxes[e].1) * 0.5;
        let (u, v) = lat.to_fractional(&centre);
        let (u, v) = (u.rem_euclid(1.0), v.rem_euclid(1.0));
        (((u * nb1 as Real) as usize).min(nb1 - 1), ((v * nb2 as Real) as usize).min(nb2 - 1))
    };
    let shared = |e1: usize, e2: usize| {
        let a = &net.edges[e1];
        let b = &net.edges[e2];
        [a.tail, a.head].iter().any(|v| *v == b.tail || *v == b.head)
    };
    let test_pair = |e1: usize, e2: usize, shifts: &[Shift], defects: &mut Vec<Defect>| {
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
    let mut bins: Vec<Vec<usize>> = vec![Vec::new(); nb1 * nb2];
    for e in 0..ne {
        let (i, j) = key(e);
        bins[i + nb1 * j].push(e);
    }
    // Shift of each arc's frame relative to its bin: arcs are placed at their tails, which
    // may be anywhere; bring each candidate to the minimum image near e1.
    let all_shifts: Vec<Shift> =
        (-1..=1).flat_map(|i| (-1..=1).map(move |j| Shift::new(i, j))).collect();
    for e1 in 0..ne {
        let (i1, j1) = key(e1);
        let c1 = (boxes[e1].0 + boxes[e1].1) * 0.5;
        for di in -1i64..=1 {
            for dj in -1i64..=1 {
                let bi = (i1 as i64 + di).rem_euclid(nb1 as i64) as usize;
                let bj = (j1 as i64 + dj).rem_euclid(nb2 as i64) as usize;
                for &e2 in &bins[bi + nb1 * bj] {
                    if e2 < e1 {
                        continue;
                    }
                    // Minimum-image shift of e2's centre next to e1's.
                    let c2 = (boxes[e2].0 + boxes[e2].1) * 0.5;
                    let (u, v) = lat.to_fractional(&(c1 - c2));
                    let base = Shift::new(u.round() as i32, v.round() as i32);
                    let shifts: Vec<Shift> = all_shifts.iter().map(|s| *s + base).collect();
                    test_pair(e1, e2, &shifts, defects);
                }
            }
        }
    }
}
