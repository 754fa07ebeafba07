//! The dry T1 (neighbour swap, DESIGN.md section 6): a film between bubbles A | B flips to a
//! film between C | D.
//!
//! ```text
//!        A                      A
//!   p1 \     / n1          p1 \   / n1
//!       u---v        ->         u
//!   n2 /     \ p2       D       |       C
//!        B                      v
//!                          n2 /   \ p2
//!                               B
//! ```
//!
//! Film `e` runs `u -> v` (half-edge `h`, bubble A on its left, B on the left of the twin
//! `h'`); `n1 = next(h)` and `p1 = prev(h)` bound A, `n2 = next(h')` and `p2 = prev(h')`
//! bound B; C is across `n1` (at `v`), D across `n2` (at `u`). After the flip `u` joins
//! `p1`, `n1` and the new film, `v` joins `p2`, `n2` and the new film: `n1` leaves from `u`
//! instead of `v`, `n2` from `v` instead of `u`, and
//!
//! ```text
//! next(p1) = n1,  next(p2) = n2,  next(twin n1) = h,  next(h) = twin p2,
//! next(twin n2) = h',  next(h') = twin p1,  face(h) = C,  face(h') = D.
//! ```
//!
//! The new film is straight, centred on the old film's midpoint `m`, perpendicular to it, of
//! length `l_new` (a few `L_c`): `u = m + (l_new / 2) nu`, `v = m - (l_new / 2) nu` with `nu` the
//! unit normal on A's side. The four other arcs keep their half-angles. Image shifts are kept
//! consistent by re-representing `v` in `u`'s frame first; the two vertices are wrapped back
//! into the fundamental cell at the end. No target area changes. The areas of A, B, C and D
//! move by a thin sliver along the four adjacent films, about `(l_old + l_new)` times an
//! adjacent film's length ([`T1Event::area_change`], bounded in the gate), and the next solve
//! restores them.
//!
//! Entry points: [`t1`] (checks everything before touching the network: on error the network
//! is unchanged) and [`T1Event`].

use super::TopologyError;
use crate::math::{Real, Shift, Vec2};
use crate::network::{EdgeId, EdgeKind, FaceId, HalfEdgeId, Network, VertexId};
use serde::{Deserialize, Serialize};

/// What one T1 did.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct T1Event {
    pub edge: EdgeId,
    /// The bubbles that were neighbours across the film.
    pub lost: [FaceId; 2],
    /// The bubbles that are neighbours across the new film.
    pub gained: [FaceId; 2],
    pub old_length: Real,
    pub new_length: Real,
    /// The new film's end vertices: `u` (on A's side) then `v` (on B's side).
    pub vertices: [VertexId; 2],
    /// Largest change of the area of A, B, C or D made by the flip itself (the only faces it
    /// touches), `O((l_old + l_new) x adjacent film length)`.
    pub area_change: Real,
}

/// Re-represent vertex `v` by its image `x_v + shift(k)`: the geometry is unchanged; each of
/// the listed edges (they must include all of `v`'s) leaving `v` gets `k` added to its image
/// shift and each arriving `k` subtracted (an edge from `v` to itself keeps its shift).
fn rebase(net: &mut Network, v: VertexId, k: Shift, edges: &[EdgeId]) {
    if k == Shift::ZERO {
        return;
    }
    net.positions[v.idx()] += net.lattice.shift(k);
    let mut done: Vec<EdgeId> = Vec::with_capacity(edges.len());
    for &e in edges {
        if done.contains(&e) {
            continue;
        }
        done.push(e);
        let ed = &mut net.edges[e.idx()];
        if ed.tail == v {
            ed.shift = ed.shift + k;
        }
        if ed.head == v {
            ed.shift = ed.shift - k;
        }
    }
}

/// The half-edge before `h` around its face, at a vertex of degree 3:
/// `prev(h) = twin(next(twin(next(twin(h)))))` (the rotation at `origin(h)` has period 3).
fn prev3(net: &Network, h: HalfEdgeId) -> HalfEdgeId {
    net.next[net.next[h.twin().idx()].twin().idx()].twin()
}

fn degree(net: &Network, v: VertexId) -> usize {
    // Around a vertex o -> next(twin(o)) cycles through its outgoing half-edges.
    let start = net.edges.iter().position(|e| e.tail == v).map(|e| EdgeId(e as u32).half(0));
    let start = start
        .or_else(|| net.edges.iter().position(|e| e.head == v).map(|e| EdgeId(e as u32).half(1)));
    match start {
        None => 0,
        Some(s) => net.rotation(s).len(),
    }
}

/// Whether the rotation at the origin of `h` has exactly three half-edges.
fn three_fold_at(net: &Network, h: HalfEdgeId) -> bool {
    let a = net.next[h.twin().idx()];
    let b = net.next[a.twin().idx()];
    let c = net.next[b.twin().idx()];
    c == h && a != h && b != h
}

/// Flip film `e` (A | B becomes C | D), the new film straight and `new_length` long.
///
/// Errors, with the network left unchanged: the edge is not a film between two different
/// bubbles; an end is not three-fold; the five edges involved are not distinct, or the four
/// faces are not (a flip on so small a periodic foam that it would make a bubble its own
/// neighbour); `new_length` is not positive.
pub fn t1(net: &mut Network, e: EdgeId, new_length: Real) -> Result<T1Event, TopologyError> {
    let degenerate = |reason: &'static str, faces: Vec<FaceId>| TopologyError::T1 {
        edge: e.0,
        faces: faces.iter().map(|f| f.0).collect(),
        reason,
    };
    if e.idx() >= net.n_edges() {
        return Err(degenerate("no such edge", vec![]));
    }
    if !(new_length.is_finite() && new_length > 0.0) {
        return Err(degenerate("the new film length must be positive", vec![]));
    }
    let h = e.half(0);
    let ht = e.half(1);
    let (a, b) = (net.face(h), net.face(ht));
    if net.edge_kind(e) != EdgeKind::Film {
        return Err(degenerate("not a film (a dry T1 needs bubbles on both sides)", vec![a, b]));
    }
    let (u, v) = (net.origin(h), net.target(h));
    if u == v {
        return Err(degenerate("the film is a loop from a vertex to itself", vec![a, b]));
    }
    if !three_fold_at(net, h) || !three_fold_at(net, ht) {
        let bad = if three_fold_at(net, h) { v } else { u };
        return Err(TopologyError::NotThreeFold {
            vertex: bad.0,
            degree: degree(net, bad),
            faces: vec![a.0, b.0],
        });
    }
    let n1 = net.next[h.idx()];
    let n2 = net.next[ht.idx()];
    let p1 = prev3(net, h);
    let p2 = prev3(net, ht);
    let (c, d) = (net.face(n1.twin()), net.face(n2.twin()));
    let faces = vec![a, b, c, d];
    let edges = [e, n1.edge(), n2.edge(), p1.edge(), p2.edge()];
    for i in 0..edges.len() {
        for j in 0..i {
            if edges[i] == edges[j] {
                return Err(degenerate("the films around the flip are not distinct", faces));
            }
        }
    }
    if a == b || c == d || [a, b].contains(&c) || [a, b].contains(&d) {
        return Err(degenerate("the four bubbles around the flip are not distinct", faces));
    }
    if !faces.iter().all(|f| net.faces[f.idx()].is_bubble()) {
        return Err(degenerate("a dry T1 needs four bubbles around the film", faces));
    }
    let old_length = net.edge_length(e);
    let areas_before: Vec<Real> = faces.iter().map(|&f| net.face_area(f)).collect();

    // Geometry in u's frame: bring v next to u (then the film's shift is zero).
    let local: Vec<EdgeId> = edges.to_vec();
    let s_h = net.shift(h);
    rebase(net, v, s_h, &local);
    debug_assert_eq!(net.shift(h), Shift::ZERO);
    let c_h = net.chord(h);
    let len = c_h.norm();
    let mid = net.positions[u.idx()] + c_h * 0.5;
    // Unit normal on A's side (left of u -> v); a zero chord has no direction: use any.
    let nu = if len > 0.0 { Vec2::new(-c_h.y, c_h.x) / len } else { Vec2::new(0.0, 1.0) };

    // Rewire: n1 now leaves from u, n2 from v (u and v share a frame, so shifts stay).
    let set_origin = |net: &mut Network, o: HalfEdgeId, w: VertexId| {
        let ed = &mut net.edges[o.edge().idx()];
        if o.dir() == 0 {
            ed.tail = w;
        } else {
            ed.head = w;
        }
    };
    set_origin(net, n1, u);
    set_origin(net, n2, v);
    net.next[p1.idx()] = n1;
    net.next[p2.idx()] = n2;
    net.next[n1.twin().idx()] = h;
    net.next[h.idx()] = p2.twin();
    net.next[n2.twin().idx()] = ht;
    net.next[ht.idx()] = p1.twin();
    net.face_of[h.idx()] = c;
    net.face_of[ht.idx()] = d;
    // A and B lose a half-edge: their loops must not start on it.
    for (f, old, new) in [(a, h, n1), (b, ht, n2)] {
        for l in &mut net.faces[f.idx()].loops {
            if *l == old {
                *l = new;
            }
        }
    }
    net.edges[e.idx()].alpha = 0.0;
    net.positions[u.idx()] = mid + nu * (0.5 * new_length);
    net.positions[v.idx()] = mid - nu * (0.5 * new_length);
    // Wrap both vertices back into the fundamental cell.
    for w in [u, v] {
        let (_, k) = net.lattice.wrap(&net.positions[w.idx()]);
        rebase(net, w, -k, &local);
    }
    let area_change = faces
        .iter()
        .zip(&areas_before)
        .map(|(&f, before)| (net.face_area(f) - before).abs())
        .fold(0.0, Real::max);
    Ok(T1Event {
        edge: e,
        lost: [a, b],
        gained: [c, d],
        old_length,
        new_length,
        vertices: [u, v],
        area_change,
    })
}
