//! The wet split (DESIGN.md section 6): two sides of one Plateau border that share no vertex
//! come closer than `L_c` (bubbles A and B bulging into the liquid touch across it). Both are
//! cut at their nearest points and a straight film A|B of length `film_length` (a few `L_c`,
//! longer than `L_c` so that the merge rule does not undo it at once) is inserted along the
//! common tangent, centred between the two points. The border becomes two borders, or, if
//! the two sides lie on different loops of the border, loses a loop.
//!
//! Notation (`h1`, `h2` are the border's half-edges, the border on their left; bubble A lies
//! across `h1`, B across `h2`; `t` is the direction of `h1` at the contact, `h2` runs along
//! `-t`): the pieces are `h1a: v1 -> wL`, `h1b: wR -> t1`, `h2a: v2 -> wR`, `h2b: wL -> t2`
//! with `wR = q + (l/2) t`, `wL = q - (l/2) t`, and the film runs `wR -> wL` with A on its
//! left. The border loops become `.. -> h1a -> h2b -> ..` and `.. -> h2a -> h1b -> ..`.
//! Each piece keeps its share of the old arc's turning angle; then one piece per bubble is
//! bent so that A and B keep their areas exactly (to round-off), as in the merge.
//!
//! Entry points: [`side_contacts`] finds the pairs, [`wet_split`] makes one split. Anything
//! outside the case above is a [`SplitError`] and leaves the network untouched.

use super::merge::{preserve_area_half, prev, rebuild_loops};
use super::{Edge, EdgeId, Face, FaceId, FaceKind, HalfEdgeId, Network, VertexId};
use crate::geometry::intersect::{closest_points, intersections, PlacedArc};
use crate::math::{cross, Real, Shift, Vec2};

/// Two sides of one border that come closer than the critical length.
#[derive(Clone, Debug, PartialEq)]
pub struct SideContact {
    pub border: FaceId,
    /// The two border half-edges (the border on their left).
    pub sides: [HalfEdgeId; 2],
    /// Their distance (0 if they cross).
    pub gap: Real,
    /// The nearest point on each, in the frame of `sides[0]`'s origin vertex.
    pub points: [Vec2; 2],
    /// Lattice shift that carries `sides[1]` (from its origin vertex) into that frame.
    pub shift: Shift,
    /// Where crossing sides cross twice: the two crossing points (the film is then laid
    /// over the whole overlap between them).
    pub span: Option<[Vec2; 2]>,
}

/// Why a split was not made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SplitError {
    #[error("border {border}: sides {h1} and {h2} both belong to bubble {bubble}")]
    SameBubble { border: u32, h1: u32, h2: u32, bubble: u32 },
    #[error(
        "border {border}: sides {h1} and {h2} touch at an end of one of them (vertex contact)"
    )]
    VertexContact { border: u32, h1: u32, h2: u32 },
    #[error("border {border}: sides {h1} and {h2}: {what}")]
    Degenerate { border: u32, h1: u32, h2: u32, what: &'static str },
    /// No half-angle of a cut side keeps bubble `bubble`'s area: the network is left as it
    /// was.
    #[error("border {border}: sides {h1} and {h2}: no cut side keeps the area of bubble {bubble}")]
    AreaNotKept { border: u32, h1: u32, h2: u32, bubble: u32 },
}

/// What a split did.
#[derive(Clone, Debug, PartialEq)]
pub struct SplitEvent {
    pub bubbles: [FaceId; 2],
    /// The border that was split and the new border (equal when a loop was lost instead, or
    /// when the cut joined a free cluster to its own image and the border became a band).
    pub borders: [FaceId; 2],
    pub film: EdgeId,
}

fn placed(net: &Network, h: HalfEdgeId, base: Vec2) -> PlacedArc {
    PlacedArc { a: base, c: net.chord(h), alpha: net.alpha(h) }
}

/// Pairs of sides of the same border that share no vertex and are closer than `lc`,
/// nearest first. Periodic images: the second side is tried in the 3 x 3 images around the
/// one whose midpoint is nearest the first side's midpoint.
pub fn side_contacts(net: &Network, lc: Real) -> Vec<SideContact> {
    let mut out = Vec::new();
    let mut sides: Vec<HalfEdgeId> = Vec::new();
    for (f, face) in net.faces.iter().enumerate() {
        if !face.is_bubble() {
            push_contacts(net, FaceId(f as u32), lc, &mut sides, &mut out);
        }
    }
    out.sort_by(|a, b| a.gap.total_cmp(&b.gap));
    out
}

/// [`side_contacts`] of the one border `border`, nearest first (the same contacts, in the
/// same order, as those of `border` in [`side_contacts`]).
pub fn border_side_contacts(net: &Network, border: FaceId, lc: Real) -> Vec<SideContact> {
    let mut out = Vec::new();
    push_contacts(net, border, lc, &mut Vec::new(), &mut out);
    out.sort_by(|a, b| a.gap.total_cmp(&b.gap));
    out
}

/// Append the contacts of border `f` closer than `lc` to `out` (`sides`: scratch).
fn push_contacts(
    net: &Network,
    f: FaceId,
    lc: Real,
    sides: &mut Vec<HalfEdgeId>,
    out: &mut Vec<SideContact>,
) {
    sides.clear();
    for &l in &net.faces[f.idx()].loops {
        sides.extend(net.loop_iter(l));
    }
    let arcs: Vec<(PlacedArc, (Vec2, Vec2))> = sides
        .iter()
        .map(|&h| {
            let a = placed(net, h, net.positions[net.origin(h).idx()]);
            let bb = a.bbox();
            (a, bb)
        })
        .collect();
    for i in 0..sides.len() {
        for j in i + 1..sides.len() {
            let (h1, h2) = (sides[i], sides[j]);
            let (v1, v2) = ([net.origin(h1), net.target(h1)], [net.origin(h2), net.target(h2)]);
            if v1.iter().any(|v| v2.contains(v)) {
                continue;
            }
            let (p, (lo1, hi1)) = arcs[i];
            let (q0, (lo2, hi2)) = arcs[j];
            // Nearest image of the second side by bounding-box centres.
            let d = 0.5 * (lo1 + hi1) - 0.5 * (lo2 + hi2);
            let (u, w) = net.lattice.to_fractional(&d);
            let (ku, kw) = (u.round() as i32, w.round() as i32);
            for di in -1..=1 {
                for dj in -1..=1 {
                    let s = Shift::new(ku + di, kw + dj);
                    let off = net.lattice.shift(s);
                    let (lo, hi) = (lo2 + off, hi2 + off);
                    if lo.x > hi1.x + lc
                        || lo1.x > hi.x + lc
                        || lo.y > hi1.y + lc
                        || lo1.y > hi.y + lc
                    {
                        continue;
                    }
                    let q = PlacedArc { a: q0.a + off, ..q0 };
                    let (gap, x, y) = closest_points(&p, &q);
                    if gap < lc {
                        let xs = if gap == 0.0 { intersections(&p, &q) } else { Vec::new() };
                        let span = (xs.len() == 2).then(|| [xs[0], xs[1]]);
                        out.push(SideContact {
                            border: f,
                            sides: [h1, h2],
                            gap,
                            points: [x, y],
                            shift: s,
                            span,
                        });
                    }
                }
            }
        }
    }
}

/// Point-in-loop test on the chord polygon of a contractible loop (lifted by its chords
/// from its first vertex), trying the 3 x 3 images of `x` around the nearest one.
fn loop_contains(net: &Network, start: HalfEdgeId, x: Vec2) -> bool {
    let base = net.positions[net.origin(start).idx()];
    let mut poly = vec![base];
    for h in net.loop_iter(start) {
        let p = *poly.last().expect("non-empty");
        poly.push(p + net.chord(h));
    }
    let (u, w) = net.lattice.to_fractional(&(x - base));
    for di in -1..=1 {
        for dj in -1..=1 {
            let s = Shift::new(di - u.round() as i32, dj - w.round() as i32);
            let y = x + net.lattice.shift(s);
            let mut wind = 0i32;
            for k in 0..poly.len() - 1 {
                let (a, b) = (poly[k], poly[k + 1]);
                if a.y <= y.y {
                    if b.y > y.y && cross(&(b - a), &(y - a)) > 0.0 {
                        wind += 1;
                    }
                } else if b.y <= y.y && cross(&(b - a), &(y - a)) < 0.0 {
                    wind -= 1;
                }
            }
            if wind != 0 {
                return true;
            }
        }
    }
    false
}

/// Split the border at contact `c`, inserting a film of length `film_length`.
pub fn wet_split(
    net: &mut Network,
    c: &SideContact,
    film_length: Real,
) -> Result<SplitEvent, SplitError> {
    let before = net.clone();
    let out = split_in_place(net, c, film_length);
    if matches!(out, Err(SplitError::AreaNotKept { .. })) {
        *net = before;
    }
    out
}

/// [`wet_split`], except that an [`SplitError::AreaNotKept`] leaves the network changed.
fn split_in_place(
    net: &mut Network,
    c: &SideContact,
    film_length: Real,
) -> Result<SplitEvent, SplitError> {
    let [h1, h2] = c.sides;
    let p = c.border;
    let (border, e1, e2) = (p.0, h1.0, h2.0);
    let fa = net.face(h1.twin());
    let fb = net.face(h2.twin());
    if fa == fb {
        return Err(SplitError::SameBubble { border, h1: e1, h2: e2, bubble: fa.0 });
    }
    if net.face(h1) != p || net.face(h2) != p || h1.edge() == h2.edge() {
        return Err(SplitError::Degenerate { border, h1: e1, h2: e2, what: "not two sides of it" });
    }
    let x1 = net.positions[net.origin(h1).idx()];
    let arc1 = placed(net, h1, x1);
    let x2 = net.positions[net.origin(h2).idx()] + net.lattice.shift(c.shift);
    let arc2 = placed(net, h2, x2);
    // Crossing twice: lay the film over the overlap, centred between the crossings.
    let (mid1, mid2, half) = match c.span {
        Some([x, y]) => {
            let m = 0.5 * (x + y);
            let (p1, p2) = (arc1.closest_point(&m), arc2.closest_point(&m));
            (p1, p2, (0.5 * (x - y).norm()).max(0.5 * film_length))
        }
        None => (c.points[0], c.points[1], 0.5 * film_length),
    };
    let (s1, s2) = (arc1.fraction_of(&mid1), arc2.fraction_of(&mid2));
    // The film's ends must fall inside both sides.
    let room = |a: &PlacedArc, s: Real| {
        let len = a.c.norm() * crate::geometry::arc::shape(a.alpha).f;
        (s * len).min((1.0 - s) * len)
    };
    if room(&arc1, s1) <= half || room(&arc2, s2) <= half {
        return Err(SplitError::VertexContact { border, h1: e1, h2: e2 });
    }
    let t1 = arc1.tangent_at(s1);
    let t2 = arc2.tangent_at(s2);
    let t = t1 - t2;
    if t.norm() < 1e-3 {
        return Err(SplitError::Degenerate {
            border,
            h1: e1,
            h2: e2,
            what: "sides run the same way",
        });
    }
    let t = t / t.norm();
    let q = 0.5 * (mid1 + mid2);
    let w_r = q + t * half;
    let w_l = q - t * half;
    let (area_a, area_b) = (net.face_area(fa), net.face_area(fb));
    let same_loop = net.faces[p.idx()].loops.iter().any(|&l| {
        let hs: Vec<_> = net.loop_iter(l).collect();
        hs.contains(&h1) && hs.contains(&h2)
    });
    // Old neighbourhood.
    let p1 = prev(net, h1);
    let n1 = net.next[h1.idx()];
    let p2 = prev(net, h2);
    let n2 = net.next[h2.idx()];
    let pa = prev(net, h1.twin());
    let na = net.next[h1.twin().idx()];
    let pb = prev(net, h2.twin());
    let nb = net.next[h2.twin().idx()];
    let (v1, t1v) = (net.origin(h1), net.target(h1));
    let (v2, t2v) = (net.origin(h2), net.target(h2));
    let (sh1, sh2) = (net.shift(h1), net.shift(h2));
    let (al1, al2) = (net.alpha(h1), net.alpha(h2));
    // New vertices (in the frame of h1's origin).
    let wl = VertexId(net.positions.len() as u32);
    let wr = VertexId(wl.0 + 1);
    net.positions.push(w_l);
    net.positions.push(w_r);
    // Edges: reuse h1's and h2's edges for h1a and h2a (forward halves), push h1b, h2b, film.
    let (ea1, ea2) = (h1.edge(), h2.edge());
    net.edges[ea1.idx()] = Edge { tail: v1, head: wl, shift: Shift::ZERO, alpha: s1 * al1 };
    net.edges[ea2.idx()] = Edge { tail: v2, head: wr, shift: -c.shift, alpha: s2 * al2 };
    let eb1 = EdgeId(net.edges.len() as u32);
    let eb2 = EdgeId(eb1.0 + 1);
    let ef = EdgeId(eb1.0 + 2);
    net.edges.push(Edge { tail: wr, head: t1v, shift: sh1, alpha: (1.0 - s1) * al1 });
    net.edges.push(Edge { tail: wl, head: t2v, shift: sh2 + c.shift, alpha: (1.0 - s2) * al2 });
    net.edges.push(Edge { tail: wr, head: wl, shift: Shift::ZERO, alpha: 0.0 });
    net.next.resize(2 * net.edges.len(), HalfEdgeId(0));
    net.face_of.resize(2 * net.edges.len(), p);
    let (h1a, h2a) = (ea1.half(0), ea2.half(0));
    let (h1b, h2b, f0) = (eb1.half(0), eb2.half(0), ef.half(0));
    let f1 = f0.twin();
    // Old half-edge ids now name h1a/h2a (forward) or their twins: remap the neighbours.
    let map = |h: HalfEdgeId| -> HalfEdgeId {
        if h == h1 {
            h1a
        } else if h == h1.twin() {
            h1a.twin()
        } else if h == h2 {
            h2a
        } else if h == h2.twin() {
            h2a.twin()
        } else {
            h
        }
    };
    let (p1, n1, p2, n2, pa, na, pb, nb) =
        (map(p1), map(n1), map(p2), map(n2), map(pa), map(na), map(pb), map(nb));
    let links = [
        // Border: .. p1 -> h1a -> h2b -> n2 .. and .. p2 -> h2a -> h1b -> n1 ..
        (p1, h1a),
        (h1a, h2b),
        (h2b, n2),
        (p2, h2a),
        (h2a, h1b),
        (h1b, n1),
        // A: pa -> twin(h1b) -> f0 -> twin(h1a) -> na
        (pa, h1b.twin()),
        (h1b.twin(), f0),
        (f0, h1a.twin()),
        (h1a.twin(), na),
        // B: pb -> twin(h2b) -> f1 -> twin(h2a) -> nb
        (pb, h2b.twin()),
        (h2b.twin(), f1),
        (f1, h2a.twin()),
        (h2a.twin(), nb),
    ];
    for (from, to) in links {
        net.next[from.idx()] = to;
    }
    for (h, f) in [
        (h1a, p),
        (h2a, p),
        (h1b, p),
        (h2b, p),
        (h1a.twin(), fa),
        (h1b.twin(), fa),
        (f0, fa),
        (h2a.twin(), fb),
        (h2b.twin(), fb),
        (f1, fb),
    ] {
        net.face_of[h.idx()] = f;
    }
    let mut new_border = p;
    // A cut that joins a free cluster to its own periodic image (the foam spanning the box
    // again, on a sweep down from where it came apart) does not separate the liquid around
    // it (the complement face, `Network::complement_face`, of genus 1): both pieces of the
    // loop it cuts wind round the box, one each way, and stay one border, now a band. A
    // cut of a loop that separates leaves at least one piece that does not wind (on a
    // planar face every cut does; a piece that bounds a disc does not wind).
    // (Whether each piece winds: walked once, for this and for where the old loops go.)
    let (old_wind, new_wind) = if same_loop {
        (net.loop_winding(h1a) != Shift::ZERO, net.loop_winding(h1b) != Shift::ZERO)
    } else {
        (false, false)
    };
    if same_loop && !(old_wind && new_wind) {
        // The loop through h2a -> h1b becomes a new border; other loops of the old border go
        // where they lie.
        let q_face = FaceId(net.faces.len() as u32);
        net.faces.push(Face { kind: FaceKind::Border, loops: vec![h1b] });
        let hs: Vec<HalfEdgeId> = net.loop_iter(h1b).collect();
        for &h in &hs {
            net.face_of[h.idx()] = q_face;
        }
        let old_loops = net.faces[p.idx()].loops.clone();
        let rest: Vec<HalfEdgeId> = net.loop_iter(h1a).collect();
        for l in old_loops {
            if net.face_of[l.idx()] != p || rest.contains(&l) || hs.contains(&l) {
                continue;
            }
            let x = net.positions[net.origin(l).idx()];
            let to_new = if new_wind {
                true
            } else if old_wind {
                false
            } else {
                loop_contains(net, h1b, x)
            };
            if to_new {
                for h in net.loop_iter(l).collect::<Vec<_>>() {
                    net.face_of[h.idx()] = q_face;
                }
            }
        }
        new_border = q_face;
        rebuild_loops(net, p);
        rebuild_loops(net, q_face);
    } else {
        rebuild_loops(net, p);
    }
    for f in [fa, fb] {
        rebuild_loops(net, f);
    }
    // Keep the bubble areas: bend the longer piece of each side.
    let longer = |net: &Network, a: EdgeId, b: EdgeId| {
        if net.edge_chord(a).norm() >= net.edge_chord(b).norm() {
            a
        } else {
            b
        }
    };
    // h1a/h1b have the border on their left: their reverse halves lie on A (h2a/h2b on B).
    let ea = longer(net, ea1, eb1);
    let kept_a = preserve_area_half(net, ea.half(1), fa, area_a);
    let eb = longer(net, ea2, eb2);
    if !(kept_a && preserve_area_half(net, eb.half(1), fb, area_b)) {
        let bubble = if kept_a { fb.0 } else { fa.0 };
        return Err(SplitError::AreaNotKept { border, h1: e1, h2: e2, bubble });
    }
    Ok(SplitEvent { bubbles: [fa, fb], borders: [p, new_border], film: ef })
}
