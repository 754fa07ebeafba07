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
    let all: Vec<usize> = (0..rotations.len()).collect();
    repair_rotations_from(net, rotations, &rotation_index(net, rotations), &all, gap).0
}

/// For each half-edge of `net`, the index of the rotation of `rotations` it is in (as an
/// outgoing half-edge), or `u32::MAX`: what [`repair_rotations_from`] needs to find the
/// rotations a turned arc reaches. It depends on the topology only, so a solve builds it
/// once for all its projections.
pub fn rotation_index(net: &Network, rotations: &[Vec<HalfEdgeId>]) -> Vec<u32> {
    let mut rotation_of = vec![u32::MAX; 2 * net.n_edges()];
    for (i, rot) in rotations.iter().enumerate() {
        for o in rot {
            rotation_of[o.idx()] = i as u32;
        }
    }
    rotation_of
}

/// [`repair_rotations`] knowing that only the rotations `dirty` (indices into `rotations`,
/// ascending) may be out of order. Each sweep looks only at the rotations out of order before
/// it or turned since they were looked at (a repair turns the tangents at both ends of its
/// two arcs), in the order of `rotations`: the rest are in order and a sweep leaves them as
/// they are, so the repairs, and the result, are those of sweeps over every rotation, bit for
/// bit, without the tangents of every vertex at every sweep (their `atan2`s were 5 % of a
/// 1500-bubble sweep at theta = 0, where most line-search trials are projected). Returns the
/// number out of order at the last sweep, and every rotation looked at (ascending): the
/// others are as they were. `rotation_of` is [`rotation_index`]`(net, rotations)`.
pub fn repair_rotations_from(
    net: &mut Network,
    rotations: &[Vec<HalfEdgeId>],
    rotation_of: &[u32],
    dirty: &[usize],
    gap: Real,
) -> (usize, Vec<usize>) {
    // The rotations of this sweep (ascending) and of the next, and every one queued so far
    // (as flags, and as a list).
    let mut now: std::collections::BTreeSet<usize> = dirty.iter().copied().collect();
    let mut looked = vec![false; rotations.len()];
    let mut looked_list: Vec<usize> = now.iter().copied().collect();
    for &i in &now {
        looked[i] = true;
    }
    let mut bad = 0;
    for _ in 0..REPAIR_SWEEPS {
        bad = 0;
        let mut next = std::collections::BTreeSet::new();
        while let Some(i) = now.pop_first() {
            let rot = &rotations[i];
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
            // The rotations these turns reach: later in this sweep if it has not looked at
            // them yet, else in the next.
            for o in [a, a.twin(), b, b.twin()] {
                let j = rotation_of[o.idx()];
                if j == u32::MAX {
                    continue;
                }
                let j = j as usize;
                if !looked[j] {
                    looked[j] = true;
                    looked_list.push(j);
                }
                if j > i {
                    now.insert(j);
                } else {
                    next.insert(j);
                }
            }
        }
        if bad == 0 {
            break;
        }
        now = next;
    }
    looked_list.sort_unstable();
    (bad, looked_list)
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::network::{hex, perturb::perturb};

    /// The repair as it was before the worklist: every sweep looks at every rotation.
    fn repair_every_rotation(net: &mut Network, rotations: &[Vec<HalfEdgeId>], gap: Real) -> usize {
        let mut bad = 0;
        for _ in 0..REPAIR_SWEEPS {
            bad = 0;
            for rot in rotations {
                let swapped =
                    net.with_tangents(rot, |t| (!tangents_in_order(t)).then(|| swapped_in(t)));
                let Some((best, best_gap)) = swapped else { continue };
                bad += 1;
                let k = rot.len();
                let turn = 0.5 * (best_gap + gap);
                rotate_tangent(net, rot[best], turn);
                rotate_tangent(net, rot[(best + 1) % k], -turn);
            }
            if bad == 0 {
                break;
            }
        }
        bad
    }

    fn alphas(net: &Network) -> Vec<u64> {
        net.edges.iter().map(|e| e.alpha.to_bits()).collect()
    }

    /// The worklist repair turns the same arcs by the same angles as sweeps over every
    /// rotation, bit for bit, from every rotation or from the swapped ones only; and the
    /// rotations it did not look at are in order. On wet 6 x 6 lattices at phi = 0.02 whose
    /// half-angles are perturbed by up to 0.3 - 1.25 (seeds 0 - 19): measured, 15 of the 20
    /// starts have swapped corners, and in all 15 the repair also looks at rotations that were
    /// in order (at the other ends of the arcs it turns).
    #[test]
    fn the_worklist_repair_is_the_sweeps_over_every_rotation() {
        let mut swapped_cases = 0;
        let mut reached = 0;
        for seed in 0..20u64 {
            let mut net = hex::wet_network(1.0, 6, 6, 0.02, 0.05).expect("a wet lattice");
            perturb(&mut net, 0.0, 0.3 + 0.05 * seed as Real, seed);
            let rotations: Vec<Vec<HalfEdgeId>> = net
                .outgoing()
                .iter()
                .filter(|l| l.len() >= 3)
                .map(|l| net.rotation(l[0]))
                .collect();
            let out: Vec<usize> =
                (0..rotations.len()).filter(|&i| !net.vertex_order_ok(&rotations[i])).collect();
            if out.is_empty() {
                continue;
            }
            swapped_cases += 1;
            let (mut a, mut b, mut c) = (net.clone(), net.clone(), net.clone());
            let bad_a = repair_every_rotation(&mut a, &rotations, 1e-3);
            let bad_b = repair_rotations(&mut b, &rotations, 1e-3);
            let index = rotation_index(&c, &rotations);
            let (bad_c, looked) = repair_rotations_from(&mut c, &rotations, &index, &out, 1e-3);
            assert_eq!(
                (bad_a, alphas(&a)),
                (bad_b, alphas(&b)),
                "seed {seed}: from every rotation"
            );
            assert_eq!((bad_a, alphas(&a)), (bad_c, alphas(&c)), "seed {seed}: from the swapped");
            for (i, rot) in rotations.iter().enumerate() {
                if !looked.contains(&i) {
                    assert!(c.vertex_order_ok(rot), "seed {seed}: rotation {i} not looked at");
                }
            }
            if looked.len() > out.len() {
                reached += 1;
            }
        }
        assert!(swapped_cases >= 10, "only {swapped_cases} of 20 starts had swapped corners");
        assert!(reached >= 1, "no repair reached beyond the swapped rotations");
    }
}
