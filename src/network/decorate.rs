//! Wet from dry: decorate each three-fold vertex of a dry graph with a small triangular
//! Plateau border (DESIGN.md section 7).
//!
//! Each vertex `v` with films in directions `u_1, u_2, u_3` gets three corners
//! `v + s u_k`; the films are shortened to run between corners and the corners are joined by
//! PB sides curved into the border with half-angle `alpha_0`. With 120-degree films the
//! border area is `s^2 (3 sqrt3 / 4 - 9 g(alpha_0))`; `s` is chosen so that the borders
//! together hold the liquid area: equal borders where the shortest adjacent film allows,
//! smaller ones where it does not (water-filling), flatter sides only if all are capped.

use super::graph::{GraphEdge, PeriodicGraph};
use crate::geometry::arc;
use crate::math::{Real, Shift};

/// Largest fraction of an adjacent film a corner may take (two corners share a film).
const MAX_CORNER_FRACTION: Real = 0.45;

/// A decorated graph: the wet graph and, per edge, whether it is a PB side.
pub struct Decorated {
    pub graph: PeriodicGraph,
    pub is_side: Vec<bool>,
}

/// Decorate every vertex of `dry` with a triangle of total border area `liquid_area /
/// n_vertices` each, PB sides curved by `alpha0` (into the border).
/// Returns `None` when a vertex is not three-fold.
pub fn decorate(dry: &PeriodicGraph, liquid_area: Real, alpha0: Real) -> Option<Decorated> {
    let nv = dry.positions.len();
    // Outgoing directions per vertex: (edge index, forward?).
    let mut inc: Vec<Vec<(usize, bool)>> = vec![Vec::new(); nv];
    for (k, e) in dry.edges.iter().enumerate() {
        inc[e.tail as usize].push((k, true));
        inc[e.head as usize].push((k, false));
    }
    if inc.iter().any(|l| l.len() != 3) {
        return None;
    }
    let shape = 3.0 * (3.0 as Real).sqrt() / 4.0 - 9.0 * arc::shape(alpha0).g;
    // Largest border each vertex can hold with concave sides (corners capped by the shortest
    // adjacent film), then water-filling: every vertex gets the same border area T* unless
    // capped, with sum_v min(T*, cap_v) = liquid. Only if even the caps cannot hold the
    // liquid are the sides flattened (all in proportion).
    let cap: Vec<Real> = (0..nv)
        .map(|v| {
            let min_len = inc[v]
                .iter()
                .map(|&(k, _)| dry.chord(&dry.edges[k]).norm())
                .fold(Real::INFINITY, Real::min);
            shape * (MAX_CORNER_FRACTION * min_len).powi(2)
        })
        .collect();
    let cap_sum: Real = cap.iter().sum();
    let per_vertex: Vec<Real> = if cap_sum <= liquid_area {
        cap.iter().map(|c| c * liquid_area / cap_sum).collect()
    } else {
        let mut sorted = cap.clone();
        sorted.sort_by(|a, b| a.total_cmp(b));
        let mut rest = liquid_area;
        let mut level = 0.0;
        for (k, c) in sorted.iter().enumerate() {
            let remaining = (nv - k) as Real;
            if c * remaining >= rest {
                level = rest / remaining;
                break;
            }
            rest -= c;
        }
        cap.iter().map(|c| c.min(level)).collect()
    };
    let mut positions = Vec::with_capacity(3 * nv);
    // corner[v][slot] = new vertex index; slot order = order in inc[v] sorted by angle.
    let mut corner_of_end: Vec<[u32; 2]> = vec![[0; 2]; dry.edges.len()];
    let mut edges = Vec::new();
    let mut is_side = Vec::new();
    for v in 0..nv {
        let mut dirs: Vec<(Real, usize, bool, crate::math::Vec2)> = inc[v]
            .iter()
            .map(|&(k, fwd)| {
                let c = dry.chord(&dry.edges[k]);
                let c = if fwd { c } else { -c };
                (c.y.atan2(c.x), k, fwd, c)
            })
            .collect();
        dirs.sort_by(|a, b| a.0.total_cmp(&b.0));
        let per = per_vertex[v];
        let s = (per.min(cap[v]) / shape).sqrt();
        // A capped corner holds more than its concave border with flatter sides: solve
        // s^2 (3 sqrt3 / 4 - 9 g(alpha)) = per for alpha (g is increasing).
        let alpha_v = if per > cap[v] { flatter_alpha(per / (s * s), alpha0) } else { alpha0 };
        let base = positions.len() as u32;
        for (slot, &(_, k, fwd, c)) in dirs.iter().enumerate() {
            // The corner lies on the (possibly curved) film at chord distance s from v: the
            // sub-arc from v has the film's tangent at v and half-angle beta with
            // sin(beta) = s sin|a| / l (same circle).
            let a = if fwd { dry.edges[k].alpha } else { -dry.edges[k].alpha };
            let l = c.norm();
            let beta = a.signum() * (s * a.abs().sin() / l).clamp(-1.0, 1.0).asin();
            let dir = c.y.atan2(c.x) + a - beta;
            positions.push(dry.positions[v] + crate::math::Vec2::new(dir.cos(), dir.sin()) * s);
            corner_of_end[k][usize::from(!fwd)] = base + slot as u32;
        }
        // Sides: corner slot i -> slot i+1 (counter-clockwise around v), bulging into the
        // border, i.e. to the left of the counter-clockwise border loop.
        for slot in 0..3u32 {
            edges.push(GraphEdge {
                tail: base + slot,
                head: base + (slot + 1) % 3,
                shift: Shift::ZERO,
                alpha: alpha_v,
            });
            is_side.push(true);
        }
    }
    for (k, e) in dry.edges.iter().enumerate() {
        let (t, h) = (corner_of_end[k][0], corner_of_end[k][1]);
        // The shortened film stays on its circle: sin(alpha') = l' sin|alpha| / l.
        let l = dry.chord(e).norm();
        let lp =
            (positions[h as usize] + dry.lattice.shift(e.shift) - positions[t as usize]).norm();
        let alpha = e.alpha.signum() * (lp * e.alpha.abs().sin() / l).clamp(-1.0, 1.0).asin();
        edges.push(GraphEdge { tail: t, head: h, shift: e.shift, alpha });
        is_side.push(false);
    }
    // Sides first, films after: reorder not needed, but keep corners' positions consistent.
    Some(Decorated { graph: PeriodicGraph { lattice: dry.lattice, positions, edges }, is_side })
}

use super::{FaceKind, HalfEdgeId, Network};

/// The half-angle `alpha <= alpha0` with `3 sqrt3 / 4 - 9 g(alpha) = ratio`, by bisection
/// (`g` increases with `alpha`; the result is clamped to `[-pi/3, alpha0]`).
fn flatter_alpha(ratio: Real, alpha0: Real) -> Real {
    let h = |a: Real| 3.0 * (3.0 as Real).sqrt() / 4.0 - 9.0 * arc::shape(a).g - ratio;
    let (mut lo, mut hi) = (-std::f64::consts::FRAC_PI_3, alpha0);
    if h(hi) >= 0.0 {
        return alpha0;
    }
    if h(lo) <= 0.0 {
        return lo;
    }
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if h(mid) > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// A wet network from a dry one: scale the box so that the liquid fraction is `phi` with
/// the dry network's bubble targets, decorate every vertex with a triangular border, and
/// keep each bubble's target. Returns `None` if a vertex is not three-fold or `phi` is not
/// in `(0, 1)`.
pub fn wet_from_dry(dry: &Network, phi: Real, alpha0: Real) -> Option<Network> {
    if !(phi > 0.0 && phi < 1.0) {
        return None;
    }
    let targets: Vec<Option<Real>> = dry.faces.iter().map(|f| f.target()).collect();
    let sum_a: Real = targets.iter().flatten().sum();
    let mut graph = dry.to_graph();
    let lambda = (sum_a / ((1.0 - phi) * graph.lattice.area())).sqrt();
    graph.scale(lambda);
    let liquid = graph.lattice.area() - sum_a;
    let nv = graph.positions.len();
    let dec = decorate(&graph, liquid, alpha0)?;
    let n_sides = 3 * nv;
    let net = Network::from_graph(&dec.graph, |hs, _area| {
        match hs.iter().find(|h| h.edge().idx() >= n_sides) {
            None => FaceKind::Border,
            Some(h) => {
                let dry_h = HalfEdgeId(2 * (h.edge().0 - n_sides as u32) + h.dir() as u32);
                match targets[dry.face(dry_h).idx()] {
                    Some(target) => FaceKind::Bubble { target },
                    None => FaceKind::Border,
                }
            }
        }
    });
    Some(net)
}
