//! The half-edge network on the torus (DESIGN.md section 4).
//!
//! Vertices carry positions; edge `e` carries its tail and head vertices, the image shift of
//! the head and its signed half-angle; it owns the half-edges `2e` (tail -> head) and
//! `2e + 1` (head -> tail). Each half-edge has the face on its left and the next half-edge
//! around that face. Faces are **bubbles** (with a target area) or **borders** of liquid and
//! have one or more boundary loops.
//!
//! Entry points: [`Network::from_graph`] (from a [`graph::PeriodicGraph`]), the geometric
//! queries ([`Network::chord`], [`Network::face_area`], ...) and
//! [`Network::check_invariants`]. Builders live in [`hex`] and [`decorate`].

pub mod decorate;
pub mod disorder;
pub mod graph;
pub mod hex;
pub mod merge;
pub mod order;
pub mod perturb;
pub mod split;
pub mod voronoi;

use crate::geometry::arc;
use crate::math::{cross, Lattice, Real, Shift, Vec2};
use graph::PeriodicGraph;
use serde::{Deserialize, Serialize};

macro_rules! id_type {
    ($name:ident, $doc:literal) => {
        #[doc = $doc]
        #[derive(
            Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize,
        )]
        pub struct $name(pub u32);
        impl $name {
            #[inline]
            pub fn idx(self) -> usize {
                self.0 as usize
            }
        }
    };
}

id_type!(VertexId, "Index of a vertex.");
id_type!(EdgeId, "Index of an edge.");
id_type!(HalfEdgeId, "Index of a half-edge: `2e` runs tail -> head, `2e + 1` head -> tail.");
id_type!(FaceId, "Index of a face (bubble or border).");

impl HalfEdgeId {
    #[inline]
    pub fn edge(self) -> EdgeId {
        EdgeId(self.0 >> 1)
    }
    #[inline]
    pub fn twin(self) -> HalfEdgeId {
        HalfEdgeId(self.0 ^ 1)
    }
    /// 0 for the forward half-edge, 1 for the reverse.
    #[inline]
    pub fn dir(self) -> usize {
        (self.0 & 1) as usize
    }
}

impl EdgeId {
    #[inline]
    pub fn half(self, dir: usize) -> HalfEdgeId {
        HalfEdgeId(2 * self.0 + dir as u32)
    }
}

/// What a face is.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum FaceKind {
    /// A gas bubble with a fixed target area.
    Bubble { target: Real },
    /// A liquid-filled Plateau border (shares the liquid pressure, no area constraint).
    Border,
}

/// A face and the first half-edge of each of its boundary loops.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Face {
    pub kind: FaceKind,
    pub loops: Vec<HalfEdgeId>,
}

impl Face {
    pub fn is_bubble(&self) -> bool {
        matches!(self.kind, FaceKind::Bubble { .. })
    }
    pub fn target(&self) -> Option<Real> {
        match self.kind {
            FaceKind::Bubble { target } => Some(target),
            FaceKind::Border => None,
        }
    }
}

/// One edge: an arc from `tail` to the image `head + shift`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Edge {
    pub tail: VertexId,
    pub head: VertexId,
    pub shift: Shift,
    pub alpha: Real,
}

/// Interface kind of an edge, from its two faces.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EdgeKind {
    /// Between two bubbles: tension `2 gamma_f = 1`.
    Film,
    /// Between a bubble and a border: tension `gamma`.
    Side,
}

/// The periodic network of arcs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Network {
    pub lattice: Lattice,
    pub positions: Vec<Vec2>,
    pub edges: Vec<Edge>,
    /// Next half-edge around the face on the left, per half-edge.
    pub next: Vec<HalfEdgeId>,
    /// Face on the left, per half-edge.
    pub face_of: Vec<FaceId>,
    pub faces: Vec<Face>,
    /// Bubble pairs `[a, b]` (`a < b`) whose film is held at the critical scale during
    /// solves with events (two borders touching at a point: see
    /// [`crate::sweep::solve_with_events`]). Empty for every builder's network.
    #[serde(default)]
    pub held_films: Vec<[u32; 2]>,
    /// How hard each held film pressed on its floor when its merge was last tried
    /// (the floor's multiplier; a pair not listed has no known force, and takes the force it
    /// presses with next as its baseline): with
    /// [`crate::sweep::SweepParams::retry_force_factor`] the merge is tried again once the
    /// film presses that many times as hard. See [`Network::update_hold_force`].
    #[serde(default)]
    pub hold_forces: Vec<([u32; 2], Real)>,
}

/// A failed network invariant, with where it failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InvariantError {
    #[error("half-edge {he}: next starts at vertex {got}, expected {expected}")]
    NextMismatch { he: u32, got: u32, expected: u32 },
    #[error("half-edge {he}: next lies on face {got}, expected {expected}")]
    FaceMismatch { he: u32, got: u32, expected: u32 },
    #[error("vertex {vertex} has degree {degree}")]
    Degree { vertex: u32, degree: usize },
    #[error("vertex {vertex}: rotation around it does not close")]
    Rotation { vertex: u32 },
    #[error("edge {edge} separates two borders")]
    BorderBorder { edge: u32 },
    #[error("half-edge {he} is not on any loop of its face {face}")]
    LoopCover { he: u32, face: u32 },
    #[error("face areas sum to {sum}, box area is {box_area}")]
    AreaSum { sum: Real, box_area: Real },
}

/// Relative tolerance of the face-area sum against the box area: each face area is a sum of
/// `O(10)` terms of size `O(area)`, each exact to a few ulps.
pub const AREA_SUM_RTOL: Real = 1e-12;

impl Network {
    /// Build the half-edge network of a straight periodic graph. `classify` gets the
    /// half-edges of each traced loop and the loop's signed polygon area and returns its face
    /// kind (each loop becomes one face). Next pointers come from sorting the chords by angle
    /// around each vertex.
    pub fn from_graph(
        graph: &PeriodicGraph,
        mut classify: impl FnMut(&[HalfEdgeId], Real) -> FaceKind,
    ) -> Network {
        let nv = graph.positions.len();
        let edges: Vec<Edge> = graph
            .edges
            .iter()
            .map(|e| Edge {
                tail: VertexId(e.tail),
                head: VertexId(e.head),
                shift: e.shift,
                alpha: e.alpha,
            })
            .collect();
        let nh = 2 * edges.len();
        let mut net = Network {
            lattice: graph.lattice,
            positions: graph.positions.clone(),
            edges,
            next: vec![HalfEdgeId(0); nh],
            face_of: vec![FaceId(u32::MAX); nh],
            faces: Vec::new(),
            held_films: Vec::new(),
            hold_forces: Vec::new(),
        };
        // Outgoing half-edges per vertex, sorted counter-clockwise by chord angle.
        let mut out: Vec<Vec<(Real, HalfEdgeId)>> = vec![Vec::new(); nv];
        for h in 0..nh as u32 {
            let h = HalfEdgeId(h);
            let c = net.chord(h);
            out[net.origin(h).idx()].push((c.y.atan2(c.x), h));
        }
        for list in &mut out {
            list.sort_by(|a, b| a.0.total_cmp(&b.0));
        }
        // next(h) = outgoing half-edge at target(h) immediately clockwise of twin(h).
        for h in 0..nh as u32 {
            let h = HalfEdgeId(h);
            let v = net.target(h).idx();
            let list = &out[v];
            let pos = list.iter().position(|&(_, o)| o == h.twin()).expect("twin is outgoing");
            let cw = (pos + list.len() - 1) % list.len();
            net.next[h.idx()] = list[cw].1;
        }
        // Trace loops: one face per loop.
        for h in 0..nh as u32 {
            if net.face_of[h as usize].0 != u32::MAX {
                continue;
            }
            let start = HalfEdgeId(h);
            let f = FaceId(net.faces.len() as u32);
            let mut hs = Vec::new();
            let mut cur = start;
            loop {
                net.face_of[cur.idx()] = f;
                hs.push(cur);
                cur = net.next[cur.idx()];
                if cur == start {
                    break;
                }
            }
            let area = net.loop_polygon_area(start);
            let kind = classify(&hs, area);
            net.faces.push(Face { kind, loops: vec![start] });
        }
        net
    }

    pub fn n_vertices(&self) -> usize {
        self.positions.len()
    }
    pub fn n_edges(&self) -> usize {
        self.edges.len()
    }
    pub fn n_bubbles(&self) -> usize {
        self.faces.iter().filter(|f| f.is_bubble()).count()
    }

    #[inline]
    pub fn origin(&self, h: HalfEdgeId) -> VertexId {
        let e = &self.edges[h.edge().idx()];
        if h.dir() == 0 {
            e.tail
        } else {
            e.head
        }
    }
    #[inline]
    pub fn target(&self, h: HalfEdgeId) -> VertexId {
        self.origin(h.twin())
    }
    /// Image shift from origin to target of `h`.
    #[inline]
    pub fn shift(&self, h: HalfEdgeId) -> Shift {
        let s = self.edges[h.edge().idx()].shift;
        if h.dir() == 0 {
            s
        } else {
            -s
        }
    }
    /// Half-angle of `h` (positive bulging left of `h`).
    #[inline]
    pub fn alpha(&self, h: HalfEdgeId) -> Real {
        let a = self.edges[h.edge().idx()].alpha;
        if h.dir() == 0 {
            a
        } else {
            -a
        }
    }
    /// Chord of half-edge `h`.
    #[inline]
    pub fn chord(&self, h: HalfEdgeId) -> Vec2 {
        self.positions[self.target(h).idx()] + self.lattice.shift(self.shift(h))
            - self.positions[self.origin(h).idx()]
    }
    /// Chord of edge `e` (tail to head image).
    #[inline]
    pub fn edge_chord(&self, e: EdgeId) -> Vec2 {
        self.chord(e.half(0))
    }
    #[inline]
    pub fn face(&self, h: HalfEdgeId) -> FaceId {
        self.face_of[h.idx()]
    }
    /// Film or PB side.
    pub fn edge_kind(&self, e: EdgeId) -> EdgeKind {
        let f0 = &self.faces[self.face(e.half(0)).idx()];
        let f1 = &self.faces[self.face(e.half(1)).idx()];
        if f0.is_bubble() && f1.is_bubble() {
            EdgeKind::Film
        } else {
            EdgeKind::Side
        }
    }

    /// Arc length of edge `e`.
    pub fn edge_length(&self, e: EdgeId) -> Real {
        let c = self.edge_chord(e);
        c.norm() * arc::shape(self.edges[e.idx()].alpha).f
    }

    /// Half-edges of the loop starting at `start`.
    pub fn loop_iter(&self, start: HalfEdgeId) -> impl Iterator<Item = HalfEdgeId> + '_ {
        let mut cur = Some(start);
        std::iter::from_fn(move || {
            let h = cur?;
            let n = self.next[h.idx()];
            cur = if n == start { None } else { Some(n) };
            Some(h)
        })
    }

    /// Sum of the image shifts around a loop: zero iff the loop is contractible.
    pub fn loop_winding(&self, start: HalfEdgeId) -> Shift {
        self.loop_iter(start).fold(Shift::ZERO, |acc, h| acc + self.shift(h))
    }

    /// Shoelace area of the chord polygon of a loop, computed relative to its first vertex
    /// (unwrapped by chords, so coordinates stay of the size of the face).
    pub fn loop_polygon_area(&self, start: HalfEdgeId) -> Real {
        let mut p = Vec2::zeros();
        let mut twice = 0.0;
        for h in self.loop_iter(start) {
            let c = self.chord(h);
            twice += cross(&p, &c);
            p += c;
        }
        0.5 * twice
    }

    /// Area enclosed by a loop: chord polygon minus the arc segments bulging into it.
    pub fn loop_area(&self, start: HalfEdgeId) -> Real {
        self.loop_area_and_winding(start).0
    }

    /// [`Self::loop_area`] and [`Self::loop_winding`] in one walk around the loop, each chord
    /// computed once. The same numbers bit for bit as the polygon's shoelace sum followed by
    /// the segments subtracted in loop order ([`Self::loop_polygon_area`]): the segments are
    /// kept until the polygon's sum is complete.
    fn loop_area_and_winding(&self, start: HalfEdgeId) -> (Real, Shift) {
        self.loop_area_and_winding_kept::<32>(start)
    }

    /// [`Self::loop_area_and_winding`] keeping `KEPT` segments on the stack (the rest in a
    /// `Vec`).
    fn loop_area_and_winding_kept<const KEPT: usize>(&self, start: HalfEdgeId) -> (Real, Shift) {
        let mut p = Vec2::zeros();
        let mut twice = 0.0;
        let mut winding = Shift::ZERO;
        let mut segments = [0.0; KEPT];
        let mut more = Vec::new();
        let mut k = 0;
        for h in self.loop_iter(start) {
            let c = self.chord(h);
            twice += cross(&p, &c);
            p += c;
            winding = winding + self.shift(h);
            let segment = c.norm_squared() * arc::shape_g(self.alpha(h));
            if k < KEPT {
                segments[k] = segment;
                k += 1;
            } else {
                more.push(segment);
            }
        }
        let mut a = 0.5 * twice;
        for s in segments[..k].iter().chain(&more) {
            a -= s;
        }
        (a, winding)
    }

    /// Area of face `f`: the sum over its loops. A face with a loop that winds around the
    /// torus, and the complement face ([`Self::complement_face`]), get the remainder of the
    /// box.
    pub fn face_area(&self, f: FaceId) -> Real {
        // (One walk per loop for its area and its winding.)
        let mut winds = false;
        let area: Real = self.faces[f.idx()]
            .loops
            .iter()
            .map(|&h| {
                let (a, winding) = self.loop_area_and_winding(h);
                winds |= winding != Shift::ZERO;
                a
            })
            .sum();
        // (A border's loops sum to a negative area only where it is the complement face or
        // turned inside out: only then is the whole network looked at.)
        let complement =
            || area < 0.0 && !self.faces[f.idx()].is_bubble() && self.complement_face() == Some(f);
        if winds || complement() {
            let others: Real = (0..self.faces.len() as u32)
                .filter(|&g| g != f.0)
                .map(|g| self.contractible_face_area(FaceId(g)))
                .sum();
            return self.lattice.area() - others;
        }
        area
    }

    /// The Plateau border that surrounds the bubbles rather than lying between them, if
    /// there is one: past the point where the foam comes apart, a merge can leave the bubbles
    /// as one or more clusters that no longer span the periodic box, and the liquid around
    /// them is then a face of genus 1 (the torus with the clusters cut out) whose every loop
    /// is a hole (clockwise, of negative area), and whose area is the rest of the box.
    /// Measured on 30 bubbles at 6.26 deg swept to 0.43 (`wetfoam sweep` of
    /// `voronoi-wet.toml` with `foam.n_bubbles=30`): before this the merge at 0.4265 stopped
    /// the sweep with the face areas summing to 0 instead of the box. Found by the genus of
    /// the network: with every face a disc with holes, `V - E + sum (2 - loops) = 0` on the
    /// torus; a larger sum means a face of genus 1, the border of most negative loop area.
    /// None where there is none (every foam before it comes apart).
    pub fn complement_face(&self) -> Option<FaceId> {
        let holes: usize = self.faces.iter().map(|f| f.loops.len()).sum();
        // `V - E + 2F - holes` is twice the total genus of the faces.
        let euler = self.n_vertices() + 2 * self.faces.len();
        if euler <= self.n_edges() + holes {
            return None;
        }
        (0..self.faces.len() as u32)
            .map(FaceId)
            .filter(|&g| !self.faces[g.idx()].is_bubble())
            .filter(|&g| {
                self.faces[g.idx()].loops.iter().all(|&h| self.loop_winding(h) == Shift::ZERO)
            })
            .map(|g| (g, self.contractible_face_area(g)))
            .filter(|&(_, a)| a < 0.0)
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(g, _)| g)
    }

    fn contractible_face_area(&self, f: FaceId) -> Real {
        self.faces[f.idx()].loops.iter().map(|&h| self.loop_area(h)).sum()
    }

    /// All face areas.
    pub fn face_areas(&self) -> Vec<Real> {
        (0..self.faces.len() as u32).map(|f| self.face_area(FaceId(f))).collect()
    }

    /// Areas of the bubbles, in face order (the order of their targets and constraint rows).
    pub fn bubble_areas(&self) -> Vec<Real> {
        (0..self.faces.len() as u32)
            .filter(|&f| self.faces[f as usize].is_bubble())
            .map(|f| self.face_area(FaceId(f)))
            .collect()
    }

    /// Outgoing half-edges at each vertex.
    pub fn outgoing(&self) -> Vec<Vec<HalfEdgeId>> {
        let mut out = vec![Vec::new(); self.n_vertices()];
        for h in 0..2 * self.n_edges() as u32 {
            out[self.origin(HalfEdgeId(h)).idx()].push(HalfEdgeId(h));
        }
        out
    }

    /// Check the invariants of DESIGN.md section 4.
    pub fn check_invariants(&self) -> Result<(), InvariantError> {
        let nh = 2 * self.n_edges();
        for h in 0..nh as u32 {
            let h = HalfEdgeId(h);
            let n = self.next[h.idx()];
            if self.origin(n) != self.target(h) {
                return Err(InvariantError::NextMismatch {
                    he: h.0,
                    got: self.origin(n).0,
                    expected: self.target(h).0,
                });
            }
            if self.face(n) != self.face(h) {
                return Err(InvariantError::FaceMismatch {
                    he: h.0,
                    got: self.face(n).0,
                    expected: self.face(h).0,
                });
            }
        }
        let out = self.outgoing();
        for (v, list) in out.iter().enumerate() {
            let d = list.len();
            if d != 3 && d != 2 {
                return Err(InvariantError::Degree { vertex: v as u32, degree: d });
            }
            // Rotation: o -> next(twin(o)) visits all outgoing half-edges once.
            let mut o = list[0];
            for _ in 0..d {
                o = self.next[o.twin().idx()];
            }
            let mut seen = 0;
            let mut o2 = list[0];
            loop {
                seen += 1;
                o2 = self.next[o2.twin().idx()];
                if o2 == list[0] || seen > d {
                    break;
                }
            }
            if o != list[0] || seen != d {
                return Err(InvariantError::Rotation { vertex: v as u32 });
            }
        }
        for e in 0..self.n_edges() as u32 {
            let e = EdgeId(e);
            let a = &self.faces[self.face(e.half(0)).idx()];
            let b = &self.faces[self.face(e.half(1)).idx()];
            if !a.is_bubble() && !b.is_bubble() {
                return Err(InvariantError::BorderBorder { edge: e.0 });
            }
        }
        let mut covered = vec![false; nh];
        for face in &self.faces {
            for &l in &face.loops {
                for h in self.loop_iter(l) {
                    covered[h.idx()] = true;
                }
            }
        }
        if let Some(h) = covered.iter().position(|c| !c) {
            return Err(InvariantError::LoopCover {
                he: h as u32,
                face: self.face(HalfEdgeId(h as u32)).0,
            });
        }
        let sum: Real = self.face_areas().iter().sum();
        let box_area = self.lattice.area();
        if (sum - box_area).abs() > AREA_SUM_RTOL * box_area {
            return Err(InvariantError::AreaSum { sum, box_area });
        }
        Ok(())
    }
}

impl Network {
    /// Set the recorded force of the held pair `key` to `f(old)` (`old` none when the pair
    /// has no entry in [`Network::hold_forces`]; a new entry goes at the end).
    pub fn update_hold_force(&mut self, key: [u32; 2], f: impl FnOnce(Option<Real>) -> Real) {
        match self.hold_forces.iter_mut().find(|(k, _)| *k == key) {
            Some((_, force)) => *force = f(Some(*force)),
            None => self.hold_forces.push((key, f(None))),
        }
    }

    /// Renumber the faces so that all bubbles come first (in their present order), then the
    /// borders. Events then add and remove only borders at the end, and bubble ids (and
    /// constraint rows) stay fixed through any sequence of events.
    pub fn bubbles_first(&mut self) {
        let mut order: Vec<usize> =
            (0..self.faces.len()).filter(|&i| self.faces[i].is_bubble()).collect();
        order.extend((0..self.faces.len()).filter(|&i| !self.faces[i].is_bubble()));
        if order.iter().enumerate().all(|(k, &i)| k == i) {
            return;
        }
        let mut new_id = vec![0u32; self.faces.len()];
        for (k, &i) in order.iter().enumerate() {
            new_id[i] = k as u32;
        }
        self.faces = order.iter().map(|&i| self.faces[i].clone()).collect();
        let renumber = |pair: &mut [u32; 2]| {
            let (a, b) = (new_id[pair[0] as usize], new_id[pair[1] as usize]);
            *pair = [a.min(b), a.max(b)];
        };
        self.held_films.iter_mut().for_each(renumber);
        self.hold_forces.iter_mut().for_each(|(pair, _)| renumber(pair));
        for f in self.face_of.iter_mut() {
            if f.0 != u32::MAX {
                f.0 = new_id[f.idx()];
            }
        }
    }
}

impl Network {
    /// The straight periodic graph of this network (positions, edges with shifts and
    /// half-angles); faces are not kept.
    pub fn to_graph(&self) -> PeriodicGraph {
        PeriodicGraph {
            lattice: self.lattice,
            positions: self.positions.clone(),
            edges: self
                .edges
                .iter()
                .map(|e| graph::GraphEdge {
                    tail: e.tail.0,
                    head: e.head.0,
                    shift: e.shift,
                    alpha: e.alpha,
                })
                .collect(),
        }
    }

    /// A dry network from a straight graph: every loop is a bubble whose target is its
    /// current area (`target_of` may override it per loop).
    pub fn dry_from_graph(graph: &PeriodicGraph) -> Network {
        Network::from_graph(graph, |_, area| FaceKind::Bubble { target: area })
    }

    /// Length of the shortest chord (film or PB side).
    pub fn shortest_chord(&self) -> Real {
        (0..self.n_edges())
            .map(|e| self.edge_chord(EdgeId(e as u32)).norm())
            .fold(Real::INFINITY, Real::min)
    }

    /// Mean length of the films.
    pub fn mean_film_length(&self) -> Real {
        let (mut s, mut k) = (0.0, 0usize);
        for e in 0..self.n_edges() {
            let e = EdgeId(e as u32);
            if self.edge_kind(e) == EdgeKind::Film {
                s += self.edge_length(e);
                k += 1;
            }
        }
        if k == 0 {
            0.0
        } else {
            s / k as Real
        }
    }
}

/// Tolerance of the cyclic-order test: the clockwise gaps of a correctly ordered vertex sum
/// to exactly `2 pi` up to round-off of a few atan2 evaluations.
const ORDER_SUM_TOL: Real = 1e-9;

impl Network {
    /// Tangent direction (angle) of the outgoing half-edge `o` at its origin: the chord
    /// angle rotated counter-clockwise by the half-angle.
    pub fn tangent_angle(&self, o: HalfEdgeId) -> Real {
        let c = self.chord(o);
        c.y.atan2(c.x) + self.alpha(o)
    }

    /// The outgoing half-edges at `v` in the clockwise rotation order of the topology,
    /// starting from `first` (`o -> next(twin(o))`).
    pub fn rotation(&self, first: HalfEdgeId) -> Vec<HalfEdgeId> {
        let mut out = vec![first];
        let mut o = self.next[first.twin().idx()];
        while o != first && out.len() < 16 {
            out.push(o);
            o = self.next[o.twin().idx()];
        }
        out
    }

    /// Whether the arc tangents at a vertex of degree >= 3 follow its topological rotation
    /// (clockwise gaps summing to `2 pi`); arcs leaving a vertex in swapped order cross next
    /// to it. `out` are the vertex's outgoing half-edges in rotation order.
    pub fn vertex_order_ok(&self, out: &[HalfEdgeId]) -> bool {
        if out.len() < 3 {
            return true;
        }
        self.with_tangents(out, tangents_in_order)
    }

    /// `f` of the tangent angles of the outgoing half-edges `out` (no allocation for up to
    /// 16 of them: this runs at every vertex for every line-search trial).
    pub fn with_tangents<R>(&self, out: &[HalfEdgeId], f: impl FnOnce(&[Real]) -> R) -> R {
        let mut buf = [0.0; 16];
        if out.len() <= buf.len() {
            for (t, &o) in buf.iter_mut().zip(out) {
                *t = self.tangent_angle(o);
            }
            f(&buf[..out.len()])
        } else {
            f(&out.iter().map(|&o| self.tangent_angle(o)).collect::<Vec<_>>())
        }
    }

    /// Vertices whose arc tangents are out of rotation order.
    pub fn inverted_vertices(&self) -> Vec<VertexId> {
        let out = self.outgoing();
        (0..self.n_vertices())
            .filter(|&v| !out[v].is_empty() && !self.vertex_order_ok(&self.rotation(out[v][0])))
            .map(|v| VertexId(v as u32))
            .collect()
    }
}

/// Whether tangent angles `t` (of a vertex's outgoing half-edges in rotation order) are in
/// that cyclic order: `sum_k (t_k - t_{k+1}) mod 2 pi` (cyclically, in that order) is one
/// turn. Fewer than 3: true.
pub fn tangents_in_order(t: &[Real]) -> bool {
    if t.len() < 3 {
        return true;
    }
    let two_pi = std::f64::consts::TAU;
    let mut sum: Real = 0.0;
    for w in t.windows(2) {
        sum += (w[0] - w[1]).rem_euclid(two_pi);
    }
    sum += (t[t.len() - 1] - t[0]).rem_euclid(two_pi);
    (sum - two_pi).abs() < ORDER_SUM_TOL
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The one-walk area and winding of every loop of a wet Poisson-Voronoi foam are the
    /// shoelace sum minus the segments in loop order, and the sum of shifts, bit for bit;
    /// also when only two segments are kept on the stack (the rest in the `Vec`).
    #[test]
    fn one_walk_loop_area_is_the_two_walk_area_bit_for_bit() {
        let net = disorder::wet_test_foam(60, 3, 0.05);
        let mut loops = 0;
        for face in &net.faces {
            for &h in &face.loops {
                let mut two_walk = net.loop_polygon_area(h);
                for g in net.loop_iter(h) {
                    two_walk -= net.chord(g).norm_squared() * arc::shape_g(net.alpha(g));
                }
                let winding = net.loop_winding(h);
                for (a, w) in [net.loop_area_and_winding(h), net.loop_area_and_winding_kept::<2>(h)]
                {
                    assert_eq!(a.to_bits(), two_walk.to_bits(), "loop at half-edge {}", h.0);
                    assert_eq!(w, winding);
                }
                loops += 1;
            }
        }
        assert!(loops > 100, "{loops} loops");
    }
}
