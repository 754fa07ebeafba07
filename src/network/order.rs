//! Cyclic order of the arcs at a vertex.
//!
//! Arcs leaving a vertex in an order other than the topology's rotation cross next to it.
//! [`repair_vertex_order`] turns swapped tangents back (half-angles only): it makes a randomly
//! perturbed start valid and projects solver trial steps back onto the valid side (at
//! theta = 0 the PB sides of a border corner are tangent, so the solution lies on the
//! boundary of that set).

use super::{tangents_in_order, HalfEdgeId, Network};
use crate::math::Real;

/// Sweeps of [`repair_vertex_order`] (a repair at one end of an arc turns the tangent at
/// the other).
const REPAIR_SWEEPS: usize = 20;

/// Put the arc tangents at every vertex back into the rotation order of the topology by
/// turning the two closest (swapped) tangents apart, changing half-angles only. A random
/// perturbation can swap nearly tangent arcs (PB sides at a small contact angle leave a
/// vertex only `2 theta` apart); the start of a solve must be a valid foam. Returns the
/// number of vertices that were still out of order afterwards (0 on success).
pub fn repair_vertex_order(net: &mut Network, gap: Real) -> usize {
    let rotations: Vec<Vec<HalfEdgeId>> =
        net.outgoing().iter().filter(|l| l.len() >= 3).map(|l| net.rotation(l[0])).collect();
    repair_rotations(net, &rotations, gap)
}

/// [`repair_vertex_order`] at the vertices of `rotations` only (each a vertex's outgoing
/// half-edges in rotation order, as [`Network::rotation`] gives them).
pub fn repair_rotations(net: &mut Network, rotations: &[Vec<HalfEdgeId>], gap: Real) -> usize {
    let mut bad = 0;
    for _ in 0..REPAIR_SWEEPS {
        bad = 0;
        for rot in rotations {
            // The swapped pair: consecutive (clockwise) half-edges whose clockwise gap is
            // nearly a full turn, i.e. the second lies just counter-clockwise of the first.
            let swapped =
                net.with_tangents(rot, |t| (!tangents_in_order(t)).then(|| swapped_in(t)));
            let Some((best, best_gap)) = swapped else { continue };
            bad += 1;
            let k = rot.len();
            // b lies `best_gap` counter-clockwise of a: turn a counter-clockwise and b
            // clockwise so that b ends `gap` clockwise of a.
            let (a, b): (HalfEdgeId, HalfEdgeId) = (rot[best], rot[(best + 1) % k]);
            let turn = 0.5 * (best_gap + gap);
            rotate_tangent(net, a, turn);
            rotate_tangent(net, b, -turn);
        }
        if bad == 0 {
            break;
        }
    }
    bad
}

/// The swapped pair among tangent angles `t` (of a vertex's outgoing half-edges in rotation
/// order): the `i` whose successor `i + 1` (cyclically) lies the least angle counter-clockwise
/// of it, and that angle (the first such `i` on a tie).
pub fn swapped_in(t: &[Real]) -> (usize, Real) {
    let k = t.len();
    let (mut best, mut best_gap) = (0, Real::INFINITY);
    for i in 0..k {
        let ccw = (t[(i + 1) % k] - t[i]).rem_euclid(std::f64::consts::TAU);
        if ccw < best_gap {
            best_gap = ccw;
            best = i;
        }
    }
    (best, best_gap)
}

/// Turn the tangent of outgoing half-edge `o` at its origin by `d` (counter-clockwise).
fn rotate_tangent(net: &mut Network, o: HalfEdgeId, d: Real) {
    let e = &mut net.edges[o.edge().idx()];
    if o.dir() == 0 {
        e.alpha += d;
    } else {
        e.alpha -= d;
    }
}
