//! The wet merge (DESIGN.md section 6): a film A|B shorter than `L_c` whose ends `u`, `v` sit
//! on Plateau borders P1 and P2 is deleted with its two vertices; the two A-sides at its ends
//! join into one arc through their far ends and the film's midpoint, the same for B; P1 and
//! P2 become one border (if P1 = P2 the border gains a boundary loop). The joined arcs are
//! then bent so that A and B keep their areas exactly (to round-off): right after the event
//! only the liquid area has moved.
//!
//! With `h_A = u -> v` the film's half-edge with A on its left, the neighbourhood is
//! `a1_in -> h_A -> a2_out` around A, `b2_in -> h_B -> b1_out` around B, and on the borders
//! `X -> twin(b1_out) -> twin(a1_in) -> Y` (P1), `Z -> twin(a2_out) -> twin(b2_in) -> W`
//! (P2). After the merge: `newA = a1 -> a2`, `newB = b2 -> b1`, and the border runs
//! `Z -> twin(newA) -> Y`, `X -> twin(newB) -> W`.
//!
//! Entry point: [`wet_merge`]. Anything outside this case (a film end that is not on a
//! border, a bubble whose last film goes: detachment) is a [`MergeError`] and leaves the
//! network untouched.

use super::{EdgeId, FaceId, HalfEdgeId, Network, VertexId};
use crate::math::{cross, Real, Vec2};

/// Why a merge was not made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MergeError {
    #[error("edge {edge} is not a film")]
    NotAFilm { edge: u32 },
    #[error("film {edge}: end vertex {vertex} is not on a Plateau border (degree {degree})")]
    DryEnd { edge: u32, vertex: u32, degree: usize },
    #[error("film {edge}: degenerate neighbourhood ({what})")]
    Degenerate { edge: u32, what: &'static str },
    /// No half-angle of a joined arc keeps bubble `bubble`'s area (its two ends too close
    /// for the arc to go round it): the network is left as it was.
    #[error("film {edge}: no joined arc keeps the area of bubble {bubble}")]
    AreaNotKept { edge: u32, bubble: u32 },
}

/// What a merge did.
#[derive(Clone, Debug, PartialEq)]
pub struct MergeEvent {
    /// The two bubbles (ids after the event).
    pub bubbles: [FaceId; 2],
    /// The merged border (its id after the event) and the removed one (its old id).
    pub borders: [FaceId; 2],
    /// The border gained a loop (P1 = P2 on the same loop).
    pub new_loop: bool,
    /// A bubble lost its last film and now floats in the border as a circle (two arcs
    /// between two vertices of degree 2).
    pub detached: Option<FaceId>,
}

/// Half-angle of the arc from `a` to `b` through `m` (positive when `m` is left of a -> b):
/// the inscribed angle at `m` is `pi - |alpha|`.
fn alpha_through(a: Vec2, m: Vec2, b: Vec2) -> Real {
    let (p, q) = (a - m, b - m);
    let at_m = cross(&p, &q).abs().atan2(p.dot(&q));
    let side = cross(&(b - a), &(m - a)).signum();
    side * (std::f64::consts::PI - at_m)
}

pub(crate) fn prev(net: &Network, h: HalfEdgeId) -> HalfEdgeId {
    // Around the face: walk its loop.
    let mut p = h;
    loop {
        let n = net.next[p.idx()];
        if n == h {
            return p;
        }
        p = n;
    }
}

/// Merge the borders across film `e`. With `neck = 0` the joined arcs pass through the
/// film's midpoint and are then bent so that A and B keep their areas exactly; with
/// `neck > 0` they pass through points `neck / 2` either side of it (towards A and towards
/// B), so that the new border opens with a neck of that width instead of two arcs touching
/// (which the split rule would undo at once); the areas then move by `O(neck * side length)`
/// and the next solve restores them.
pub fn wet_merge(net: &mut Network, e: EdgeId, neck: Real) -> Result<MergeEvent, MergeError> {
    let before = net.clone();
    let out = merge_in_place(net, e, neck);
    if matches!(out, Err(MergeError::AreaNotKept { .. })) {
        *net = before;
    }
    out
}

/// [`wet_merge`], except that an [`MergeError::AreaNotKept`] leaves the network changed.
fn merge_in_place(net: &mut Network, e: EdgeId, neck: Real) -> Result<MergeEvent, MergeError> {
    let ed = e.0;
    let f0 = net.face(e.half(0));
    let f1 = net.face(e.half(1));
    if !(net.faces[f0.idx()].is_bubble() && net.faces[f1.idx()].is_bubble()) {
        return Err(MergeError::NotAFilm { edge: ed });
    }
    let h_a = e.half(0);
    let h_b = e.half(1);
    let (u, v) = (net.origin(h_a), net.target(h_a));
    if u == v {
        return Err(MergeError::Degenerate {
            edge: ed,
            what: "film from a vertex to its own image",
        });
    }
    let a1_in = prev(net, h_a);
    let a2_out = net.next[h_a.idx()];
    let b2_in = prev(net, h_b);
    let b1_out = net.next[h_b.idx()];
    let p1 = net.face(a1_in.twin());
    let p2 = net.face(a2_out.twin());
    for (w, side_b, p) in [(u, b1_out, p1), (v, b2_in, p2)] {
        if net.faces[p.idx()].is_bubble() || net.face(side_b.twin()) != p {
            let degree = net.rotation(net.next[h_b.idx()]).len();
            return Err(MergeError::DryEnd { edge: ed, vertex: w.0, degree });
        }
    }
    let (fa, fb) = (net.face(h_a), net.face(h_b));
    let (area_a, area_b) = (net.face_area(fa), net.face_area(fb));
    let lone_a = a1_in.edge() == a2_out.edge();
    let lone_b = b1_out.edge() == b2_in.edge();
    if lone_a && lone_b {
        return Err(MergeError::Degenerate { edge: ed, what: "both bubbles would detach" });
    }
    if lone_a {
        return detach(net, h_a, neck);
    }
    if lone_b {
        return detach(net, h_b, neck);
    }
    if [a1_in, a2_out, b2_in, b1_out].iter().any(|h| h.edge() == e) {
        return Err(MergeError::Degenerate { edge: ed, what: "film adjacent to itself" });
    }
    // Border successors/predecessors.
    let y = net.next[a1_in.twin().idx()];
    let x = prev(net, b1_out.twin());
    let w = net.next[b2_in.twin().idx()];
    let z = prev(net, a2_out.twin());
    // Geometry: far ends in the frame of u.
    let xu = net.positions[u.idx()];
    let a1 = xu - net.chord(a1_in);
    let vv = xu + net.chord(h_a);
    let a2 = vv + net.chord(a2_out);
    let b2 = vv - net.chord(b2_in);
    let b1 = xu + net.chord(b1_out);
    let mid = 0.5 * (xu + vv);
    let shift_a = net.shift(a1_in) + net.shift(h_a) + net.shift(a2_out);
    let shift_b = net.shift(b2_in) + net.shift(h_b) + net.shift(b1_out);
    // Unit normal of the film towards A (A lies left of h_a).
    let n_a = {
        let c = vv - xu;
        Vec2::new(-c.y, c.x) / c.norm()
    };
    let alpha_a = alpha_through(a1, mid + n_a * (0.5 * neck), a2);
    let alpha_b = alpha_through(b2, mid - n_a * (0.5 * neck), b1);
    let (va1, va2) = (net.origin(a1_in), net.target(a2_out));
    let (vb2, vb1) = (net.origin(b2_in), net.target(b1_out));
    // Rewrite a1_in's edge as newA = a1 -> a2 (forward half-edge = newA), b1_out's as newB.
    let new_a = a1_in.edge();
    let new_b = b1_out.edge();
    net.edges[new_a.idx()] = super::Edge { tail: va1, head: va2, shift: shift_a, alpha: alpha_a };
    net.edges[new_b.idx()] = super::Edge { tail: vb2, head: vb1, shift: shift_b, alpha: alpha_b };
    // Half-edge ids of the rewritten edges changed direction meaning: rebuild next pointers.
    let na = new_a.half(0);
    let nb = new_b.half(0);
    let prev_a1 = prev(net, a1_in);
    let next_a2 = net.next[a2_out.idx()];
    let prev_b2 = prev(net, b2_in);
    let next_b1 = net.next[b1_out.idx()];
    let set_next = |net: &mut Network, from: HalfEdgeId, to: HalfEdgeId| net.next[from.idx()] = to;
    let map = |h: HalfEdgeId| -> HalfEdgeId {
        // The removed/rewritten half-edges as seen by their neighbours.
        if h == a1_in || h == a2_out {
            na
        } else if h == a1_in.twin() || h == a2_out.twin() {
            na.twin()
        } else if h == b1_out || h == b2_in {
            nb
        } else if h == b1_out.twin() || h == b2_in.twin() {
            nb.twin()
        } else {
            h
        }
    };
    let (prev_a1, next_a2, prev_b2, next_b1) =
        (map(prev_a1), map(next_a2), map(prev_b2), map(next_b1));
    let (x, y, z, w) = (map(x), map(y), map(z), map(w));
    set_next(net, prev_a1, na);
    set_next(net, na, next_a2);
    set_next(net, prev_b2, nb);
    set_next(net, nb, next_b1);
    set_next(net, z, na.twin());
    set_next(net, na.twin(), y);
    set_next(net, x, nb.twin());
    set_next(net, nb.twin(), w);
    // Faces of the new half-edges.
    net.face_of[na.idx()] = fa;
    net.face_of[nb.idx()] = fb;
    net.face_of[na.twin().idx()] = p1;
    net.face_of[nb.twin().idx()] = p1;
    // Remove the film and the two other old sides, then the vertices u and v.
    let mut dead = vec![e, a2_out.edge(), b2_in.edge()];
    dead.sort();
    dead.dedup();
    let (mut new_a, mut new_b) = (new_a, new_b);
    for &d in dead.iter().rev() {
        // The last edge moves into the freed slot: follow the two joined arcs.
        let last = EdgeId(net.edges.len() as u32 - 1);
        remove_edge(net, d);
        for x in [&mut new_a, &mut new_b] {
            if *x == last {
                *x = d;
            }
        }
    }
    let mut dead_v = [u, v];
    dead_v.sort();
    for &d in dead_v.iter().rev() {
        remove_vertex(net, d);
    }
    // Merge P2 into P1, rebuild the loops of the faces involved, then drop P2.
    let loops_before = net.faces[p1.idx()].loops.len();
    if p2 != p1 {
        for f in net.face_of.iter_mut() {
            if *f == p2 {
                *f = p1;
            }
        }
        net.faces[p2.idx()].loops.clear();
    }
    for f in [fa, fb, p1] {
        rebuild_loops(net, f);
    }
    let new_loop = p1 == p2 && net.faces[p1.idx()].loops.len() > loops_before;
    // Bend the joined arcs so that A and B keep their areas exactly: the liquid takes the
    // difference (all borders share one pressure, nothing is repartitioned). The arcs then
    // differ from the ones through the film's midpoint by O(theta) in half-angle.
    if fa != fb && neck == 0.0 {
        for (edge, f, area) in [(new_a, fa, area_a), (new_b, fb, area_b)] {
            if !preserve_area(net, edge, f, area) {
                return Err(MergeError::AreaNotKept { edge: ed, bubble: f.0 });
            }
        }
    }
    let n_faces_before = net.faces.len() as u32;
    let swapped_last = !net.faces[net.faces.len() - 1].is_bubble();
    if p2 != p1 {
        remove_face(net, p2);
    }
    // Report the ids as they are now (P2's id is the removed border's old id): either the
    // last face (a border) took P2's slot, or the later faces shifted down by one.
    let now = |f: FaceId| {
        if p2 == p1 {
            f
        } else if swapped_last {
            if f.0 == n_faces_before - 1 {
                p2
            } else {
                f
            }
        } else if f.0 > p2.0 {
            FaceId(f.0 - 1)
        } else {
            f
        }
    };
    Ok(MergeEvent { bubbles: [now(fa), now(fb)], borders: [now(p1), p2], new_loop, detached: None })
}

/// Detachment: bubble A (left of the film half-edge `h_a = u -> v`) has one side `s: v -> u`
/// besides the film, so the film is A's last. The film becomes A's second side (A is then a
/// circle through `u` and `v`, which keep degree 2 and float in the border), B's two sides
/// at `u` and `v` join into one arc through their far ends and the film's midpoint, and the
/// border gains the circle as a loop. Both areas are kept exactly, as in the merge.
fn detach(net: &mut Network, h_a: HalfEdgeId, neck: Real) -> Result<MergeEvent, MergeError> {
    let h_b = h_a.twin();
    let u = net.origin(h_a);
    let (fa, fb) = (net.face(h_a), net.face(h_b));
    let (area_a, area_b) = (net.face_area(fa), net.face_area(fb));
    let side = net.next[h_a.idx()];
    let p = net.face(side.twin());
    let b2_in = prev(net, h_b);
    let b1_out = net.next[h_b.idx()];
    // Border around the junction: X -> twin(b1_out) -> twin(side) -> twin(b2_in) -> W.
    let x = prev(net, b1_out.twin());
    let w = net.next[b2_in.twin().idx()];
    let prev_b2 = prev(net, b2_in);
    let next_b1 = net.next[b1_out.idx()];
    let xu = net.positions[u.idx()];
    let vv = xu + net.chord(h_a);
    let b2 = vv - net.chord(b2_in);
    let b1 = xu + net.chord(b1_out);
    let mid = 0.5 * (xu + vv);
    let shift_b = net.shift(b2_in) + net.shift(h_b) + net.shift(b1_out);
    let alpha_b = alpha_through(b2, mid, b1);
    let (vb2, vb1) = (net.origin(b2_in), net.target(b1_out));
    let new_b = b1_out.edge();
    let dead = b2_in.edge();
    net.edges[new_b.idx()] = super::Edge { tail: vb2, head: vb1, shift: shift_b, alpha: alpha_b };
    let nb = new_b.half(0);
    let map = |h: HalfEdgeId| -> HalfEdgeId {
        if h == b1_out || h == b2_in {
            nb
        } else if h == b1_out.twin() || h == b2_in.twin() {
            nb.twin()
        } else {
            h
        }
    };
    let (x, w, prev_b2, next_b1) = (map(x), map(w), map(prev_b2), map(next_b1));
    for (from, to) in [
        (prev_b2, nb),
        (nb, next_b1),
        (x, nb.twin()),
        (nb.twin(), w),
        (h_b, side.twin()),
        (side.twin(), h_b),
    ] {
        net.next[from.idx()] = to;
    }
    net.face_of[nb.idx()] = fb;
    net.face_of[nb.twin().idx()] = p;
    net.face_of[h_b.idx()] = p;
    // Orphaned half-edges of the dead edge must not be traced into a loop.
    for d in 0..2 {
        let h = dead.half(d);
        net.face_of[h.idx()] = FaceId(u32::MAX);
    }
    for f in [fa, fb, p] {
        rebuild_loops(net, f);
    }
    // A's circle: bend the old film so that A keeps its area (h_a is its forward half on A
    // when e runs u -> v; otherwise flip the sign through the reverse half).
    let film = h_a.edge().0;
    if !preserve_area_half(net, h_a, fa, area_a) {
        return Err(MergeError::AreaNotKept { edge: film, bubble: fa.0 });
    }
    if neck == 0.0 {
        if !preserve_area(net, new_b, fb, area_b) {
            return Err(MergeError::AreaNotKept { edge: film, bubble: fb.0 });
        }
    } else {
        // B's arc passes `neck` beyond the top of A's circle arc (which bulges towards B).
        let c = vv - xu;
        let n_a = Vec2::new(-c.y, c.x) / c.norm();
        let top = mid + n_a * (0.5 * c.norm() * (0.5 * net.alpha(film_half(net, u, fa))).tan());
        net.edges[new_b.idx()].alpha = alpha_through(b2, top - n_a * neck, b1);
    }
    remove_edge(net, dead);
    Ok(MergeEvent { bubbles: [fa, fb], borders: [p, p], new_loop: true, detached: Some(fa) })
}

/// The half-edge of bubble `f` leaving vertex `u` (A's circle arc that was the film).
fn film_half(net: &Network, u: VertexId, f: FaceId) -> HalfEdgeId {
    let l = net.faces[f.idx()].loops[0];
    net.loop_iter(l).find(|&h| net.origin(h) == u).unwrap_or(l)
}

/// [`preserve_area`] for a half-edge on face `f` (either direction of its edge).
/// A reverse half-edge's edge is flipped first, so that `h` becomes its forward half (the
/// network does not care which way an edge runs), and left flipped.
pub(crate) fn preserve_area_half(
    net: &mut Network,
    h: HalfEdgeId,
    f: FaceId,
    target: Real,
) -> bool {
    if h.dir() == 1 {
        flip_edge(net, h.edge());
    }
    preserve_area(net, h.edge(), f, target)
}

/// Reverse edge `e` (tail <-> head, shift and half-angle negated), renaming its two
/// half-edges everywhere.
fn flip_edge(net: &mut Network, e: EdgeId) {
    let ed = net.edges[e.idx()];
    net.edges[e.idx()] =
        super::Edge { tail: ed.head, head: ed.tail, shift: -ed.shift, alpha: -ed.alpha };
    let (h0, h1) = (e.half(0), e.half(1));
    let swap = |h: HalfEdgeId| {
        if h == h0 {
            h1
        } else if h == h1 {
            h0
        } else {
            h
        }
    };
    net.next.swap(h0.idx(), h1.idx());
    net.face_of.swap(h0.idx(), h1.idx());
    for n in net.next.iter_mut() {
        *n = swap(*n);
    }
    for face in net.faces.iter_mut() {
        for l in face.loops.iter_mut() {
            *l = swap(*l);
        }
    }
}

/// A bent arc's half-angle stays this far inside `(-pi, pi)` (ten times the validity
/// check's margin). Measured on 300 bubbles (theta = 6.26 deg, phi = 0.243, held merges
/// tried again: `SweepParams::retry_force_factor` = 2): a merge left a
/// bubble whose joined arc spans the 2e-4 between the ends of its last other film and
/// needs `pi - 3.7e-4`; with a margin of 1e-3 no half-angle was found and the bubble's
/// area moved by 15 %.
const BEND_PI_MARGIN: Real = 1e-5;

/// Set the half-angle of edge `e` (its forward half-edge lies on face `f`) so that `f` has
/// area `target`; false (the half-angle as it was) if no half-angle within
/// [`BEND_PI_MARGIN`] of `(-pi, pi)` does it.
fn preserve_area(net: &mut Network, e: EdgeId, f: FaceId, target: Real) -> bool {
    let keep = net.edges[e.idx()].alpha;
    net.edges[e.idx()].alpha = 0.0;
    let a0 = net.face_area(f);
    let l2 = net.edge_chord(e).norm_squared();
    // face area = a0 - l^2 g(alpha): g(alpha) = (a0 - target) / l^2, g increasing and odd.
    let want = (a0 - target) / l2;
    let g = |a: Real| crate::geometry::arc::shape(a).g;
    let lim = std::f64::consts::PI - BEND_PI_MARGIN;
    if !(want > g(-lim) && want < g(lim)) {
        net.edges[e.idx()].alpha = keep;
        return false;
    }
    let (mut lo, mut hi) = (-lim, lim);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if g(mid) < want {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo < 1e-16 {
            break;
        }
    }
    net.edges[e.idx()].alpha = 0.5 * (lo + hi);
    true
}

/// Trace the loops of face `f` again from its half-edges.
pub fn rebuild_loops(net: &mut Network, f: FaceId) {
    let mut seen = vec![false; net.next.len()];
    let mut loops = Vec::new();
    for h in 0..net.next.len() {
        if net.face_of[h] != f || seen[h] {
            continue;
        }
        let start = HalfEdgeId(h as u32);
        let mut cur = start;
        loop {
            seen[cur.idx()] = true;
            cur = net.next[cur.idx()];
            if cur == start || seen[cur.idx()] {
                break;
            }
        }
        loops.push(start);
    }
    net.faces[f.idx()].loops = loops;
}

/// Remove edge `e` by moving the last edge into its slot (and renumbering its half-edges).
pub fn remove_edge(net: &mut Network, e: EdgeId) {
    let last = EdgeId(net.edges.len() as u32 - 1);
    let ren = |h: HalfEdgeId| -> HalfEdgeId {
        if h.edge() == last {
            e.half(h.dir())
        } else {
            h
        }
    };
    if e != last {
        net.edges[e.idx()] = net.edges[last.idx()];
        for d in 0..2 {
            net.next[e.half(d).idx()] = net.next[last.half(d).idx()];
            net.face_of[e.half(d).idx()] = net.face_of[last.half(d).idx()];
        }
        for n in net.next.iter_mut() {
            *n = ren(*n);
        }
        for face in net.faces.iter_mut() {
            for l in face.loops.iter_mut() {
                *l = ren(*l);
            }
        }
    }
    net.edges.pop();
    net.next.truncate(2 * net.edges.len());
    net.face_of.truncate(2 * net.edges.len());
}

/// Remove vertex `v` (no edge may use it) by moving the last vertex into its slot.
pub fn remove_vertex(net: &mut Network, v: VertexId) {
    let last = VertexId(net.positions.len() as u32 - 1);
    net.positions.swap_remove(v.idx());
    if v != last {
        for e in net.edges.iter_mut() {
            if e.tail == last {
                e.tail = v;
            }
            if e.head == last {
                e.head = v;
            }
        }
    }
}

/// Remove face `f` (no half-edge may use it). When the last face is a border it moves into
/// the freed slot, so that no bubble changes its id (see [`Network::bubbles_first`]);
/// otherwise the later faces shift down by one, which keeps the bubbles' order (their
/// constraint rows and saved targets stay in step) but not their ids.
pub fn remove_face(net: &mut Network, f: FaceId) {
    let last = FaceId(net.faces.len() as u32 - 1);
    if !net.faces[last.idx()].is_bubble() {
        net.faces.swap_remove(f.idx());
        if f != last {
            for x in net.face_of.iter_mut() {
                if *x == last {
                    *x = f;
                }
            }
        }
        return;
    }
    net.faces.remove(f.idx());
    for x in net.face_of.iter_mut() {
        if x.0 > f.0 && x.0 != u32::MAX {
            x.0 -= 1;
        }
    }
}

/// Films shorter than `lc` whose both ends are on borders, shortest first.
pub fn short_wet_films(net: &Network, lc: Real) -> Vec<EdgeId> {
    let mut v: Vec<(Real, EdgeId)> = (0..net.n_edges() as u32)
        .map(EdgeId)
        .filter(|&e| net.edge_kind(e) == super::EdgeKind::Film)
        .map(|e| (net.edge_length(e), e))
        .filter(|(l, _)| *l < lc)
        .collect();
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    v.into_iter().map(|x| x.1).collect()
}
