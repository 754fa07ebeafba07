//! Energy, bubble-area constraints and their derivatives, assembled edge by edge.
//!
//! `E = sum_e gamma_e L_e` with `gamma = 1` on films and `gamma = 1 / (2 cos theta)` on PB
//! sides (units `2 gamma_f = 1`). The area of face `F` is the chord polygon of its loops minus
//! the arc segments bulging into it: per half-edge `h` (from `p` to `q`, chord `c_h`, face on
//! the left) the polygon term `p x q / 2` has gradient `perp_right(c_h) / 2` at both ends and
//! Hessian block `d^2 / dp_i dq_j = eps_ij / 2`, and the segment term is `-S(c_h, alpha_h)`.
//! Values of the areas come from [`Network::face_area`] (relative coordinates, accurate);
//! the per-edge formulas give their exact derivatives.
//!
//! Unknowns `z`: the coordinates of every vertex but the gauge's (one vertex pinned in each
//! connected piece of the network, and one more coordinate in a piece that does not wind round
//! the box, [`rigid_gauge`]), then one half-angle per edge ([`Dofs`]). Constraint rows: one
//! per bubble.

use crate::geometry::arc::{arc_local, expand_grad, expand_hess};
use crate::math::{perp_right, Real, Shift, Vec2};
use crate::network::{EdgeId, EdgeKind, FaceId, Network, VertexId};
use serde::{Deserialize, Serialize};

/// Interfacial tensions in units `2 gamma_f = 1`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Tensions {
    /// Film tension (`2 gamma_f`), 1 in the project's units.
    pub film: Real,
    /// PB-side tension `gamma = 1 / (2 cos theta)`.
    pub side: Real,
}

impl Tensions {
    /// Tensions for contact angle `theta` (radians): film 1, side `1 / (2 cos theta)`.
    pub fn from_theta(theta: Real) -> Self {
        Tensions { film: 1.0, side: 0.5 / theta.cos() }
    }
    /// Whether the contact angle is zero (`2 gamma <= 2 gamma_f`): a border's sides leave its
    /// corners tangentially, and the KKT matrices are singular to round-off there (the cusp
    /// modes of the corners).
    pub fn zero_contact_angle(&self) -> bool {
        2.0 * self.side <= self.film
    }

    pub fn of(&self, kind: EdgeKind) -> Real {
        match kind {
            EdgeKind::Film => self.film,
            EdgeKind::Side => self.side,
        }
    }
}

/// Map from network entities to unknowns and constraint rows.
#[derive(Clone, Debug)]
pub struct Dofs {
    /// Index of the x and y coordinates of each vertex, `None` for a coordinate held fixed
    /// (the gauge, or a held vertex of a local solve).
    pub vertex: Vec<[Option<usize>; 2]>,
    /// Index of the half-angle of each edge, `None` for an edge held fixed (a local solve).
    pub edge: Vec<Option<usize>>,
    /// Number of unknowns.
    pub n: usize,
    /// Constraint row of each face (`None` for borders).
    pub row: Vec<Option<usize>>,
    /// The bubble of each constraint row (all bubbles, except one in a dry foam).
    pub bubbles: Vec<FaceId>,
    /// Target area per constraint row.
    pub targets: Vec<Real>,
    /// Tension per edge.
    pub tension: Vec<Real>,
    /// The edges with an unknown half-angle, in increasing order, when some edges are held
    /// (a local numbering); `None`: every edge.
    pub moving: Option<Vec<u32>>,
    /// The energy of the held edges (constant while they are held; 0 without them).
    pub held_energy: Real,
}

impl Dofs {
    /// Number the unknowns of `net` with the rigid motions removed ([`rigid_gauge`]): vertex
    /// `pinned` is held in its connected piece of the network (the whole foam, where it spans
    /// the box), and the rest as the gauge says.
    pub fn new(net: &Network, tensions: &Tensions, pinned: VertexId) -> Dofs {
        let held = rigid_gauge(net, pinned);
        let mut vertex = Vec::with_capacity(net.n_vertices());
        let mut n = 0;
        for fixed in &held {
            let mut idx = [None; 2];
            for (slot, &f) in idx.iter_mut().zip(fixed) {
                if !f {
                    *slot = Some(n);
                    n += 1;
                }
            }
            vertex.push(idx);
        }
        let edge: Vec<Option<usize>> = (0..net.n_edges()).map(|e| Some(n + e)).collect();
        n += net.n_edges();
        // Without borders the bubble areas sum to the box area identically: one constraint is
        // redundant (and the pressures are defined up to a constant). The last bubble then
        // has no row; its pressure is the gauge, 0.
        let dry = net.faces.iter().all(|f| f.is_bubble());
        let last_bubble = net.faces.iter().rposition(|f| f.is_bubble());
        Dofs::with_rows(net, tensions, vertex, edge, n, |f| !(dry && Some(f) == last_bubble))
    }

    /// The constraint rows (one per bubble `f` with `has_row(f)`) and tensions of the
    /// numbering `vertex`, `edge` of `n` unknowns.
    fn with_rows(
        net: &Network,
        tensions: &Tensions,
        vertex: Vec<[Option<usize>; 2]>,
        edge: Vec<Option<usize>>,
        n: usize,
        has_row: impl Fn(usize) -> bool,
    ) -> Dofs {
        let mut row = vec![None; net.faces.len()];
        let mut bubbles = Vec::new();
        let mut targets = Vec::new();
        for (f, face) in net.faces.iter().enumerate() {
            if let (Some(t), true) = (face.target(), has_row(f)) {
                row[f] = Some(bubbles.len());
                bubbles.push(FaceId(f as u32));
                targets.push(t);
            }
        }
        let tension: Vec<Real> =
            (0..net.n_edges()).map(|e| tensions.of(net.edge_kind(EdgeId(e as u32)))).collect();
        let (moving, held_energy) = if edge.iter().all(Option::is_some) {
            (None, 0.0)
        } else {
            let moving =
                (0..net.n_edges() as u32).filter(|&e| edge[e as usize].is_some()).collect();
            let held = (0..net.n_edges())
                .filter(|&e| edge[e].is_none())
                .map(|e| edge_energy(net, tension[e], e))
                .sum();
            (Some(moving), held)
        };
        Dofs { vertex, edge, n, row, bubbles, targets, tension, moving, held_energy }
    }

    /// The edges with an unknown half-angle (every edge but in a local numbering), in
    /// increasing order.
    pub fn moving_edges(&self) -> impl Iterator<Item = usize> + '_ {
        let all = self.moving.is_none().then_some(0..self.edge.len());
        let listed = self.moving.iter().flatten().map(|&e| e as usize);
        all.into_iter().flatten().chain(listed)
    }

    /// The faces with a free edge (all of them but in a local numbering).
    pub fn moving_faces(&self, net: &Network) -> Vec<bool> {
        faces_of_free_edges(net, &self.edge)
    }

    /// Number the unknowns of a local solve: only the vertices with `free[v]` move, and only
    /// the edges with a free end bend; every other vertex and edge is held where it is. A
    /// bubble has a constraint row when one of its edges is free (the others keep their
    /// areas with their frozen boundaries). No vertex is pinned: the frozen ones fix the
    /// translations.
    pub fn new_local(net: &Network, tensions: &Tensions, free: &[bool]) -> Dofs {
        let mut n = 0;
        let vertex: Vec<[Option<usize>; 2]> = (0..net.n_vertices())
            .map(|v| match free[v] {
                true => {
                    n += 2;
                    [Some(n - 2), Some(n - 1)]
                }
                false => [None; 2],
            })
            .collect();
        let edge: Vec<Option<usize>> = net
            .edges
            .iter()
            .map(|ed| {
                (free[ed.tail.idx()] || free[ed.head.idx()]).then(|| {
                    n += 1;
                    n - 1
                })
            })
            .collect();
        let moves = faces_of_free_edges(net, &edge);
        Dofs::with_rows(net, tensions, vertex, edge, n, |f| moves[f])
    }

    pub fn m(&self) -> usize {
        self.bubbles.len()
    }

    /// The five local unknowns `(a_x, a_y, b_x, b_y, alpha)` of edge `e`.
    pub fn local(&self, net: &Network, e: usize) -> [Option<usize>; 5] {
        let ed = &net.edges[e];
        let [ax, ay] = self.vertex[ed.tail.idx()];
        let [bx, by] = self.vertex[ed.head.idx()];
        [ax, ay, bx, by, self.edge[e]]
    }

    /// Read the unknowns from the network.
    pub fn gather(&self, net: &Network) -> Vec<Real> {
        let mut z = vec![0.0; self.n];
        for (v, [dx, dy]) in self.vertex.iter().enumerate() {
            if let Some(i) = *dx {
                z[i] = net.positions[v].x;
            }
            if let Some(i) = *dy {
                z[i] = net.positions[v].y;
            }
        }
        for (e, d) in self.edge.iter().enumerate() {
            if let Some(i) = *d {
                z[i] = net.edges[e].alpha;
            }
        }
        z
    }

    /// Write the unknowns into the network.
    pub fn scatter(&self, z: &[Real], net: &mut Network) {
        for (v, [dx, dy]) in self.vertex.iter().enumerate() {
            if let Some(i) = *dx {
                net.positions[v].x = z[i];
            }
            if let Some(i) = *dy {
                net.positions[v].y = z[i];
            }
        }
        for (e, d) in self.edge.iter().enumerate() {
            if let Some(i) = *d {
                net.edges[e].alpha = z[i];
            }
        }
    }
}

/// The vertex coordinates held fixed to remove the rigid motions of `net` (`[x, y]` per
/// vertex, `true` for held), which cost no energy and change no area: each connected piece of
/// the network (vertices joined by edges) can be translated, and a piece that does not wind
/// round the box can also be turned. In each piece one vertex is held (`pinned` in its own
/// piece, the lowest-numbered vertex in any other), and in a piece that does not wind, one
/// coordinate of the vertex farthest from it (the one a turn about the held vertex moves
/// most). A foam that spans the box is one piece that winds: only `pinned` is held.
///
/// A free cluster of bubbles (the liquid round it, [`Network::complement_face`]) or a
/// detached bubble in its border is a piece that does not wind. Held by translation alone,
/// its turn is a zero mode of the KKT matrix, which the Newton steps then regularise.
/// Measured on the gate's 30-bubble free cluster (theta = 6.26 deg, seed 1, its state at
/// phi = 0.44 solved at 0.442): 4 iterations, one regularised, held by translation alone; 3,
/// none regularised, with the turn held. Its sweep 0.03 -> 0.9 (steps of 0.002) took 861
/// Newton iterations past 0.43 before, 705 with it, the largest force residual there 2.5e-12
/// before and 1.9e-13 with it.
pub fn rigid_gauge(net: &Network, pinned: VertexId) -> Vec<[bool; 2]> {
    let nv = net.n_vertices();
    let out = net.outgoing();
    let mut held = vec![[false; 2]; nv];
    // The lattice offset of the image of each vertex that its piece's walk reached.
    let mut offset: Vec<Option<Shift>> = vec![None; nv];
    let roots = std::iter::once(pinned.idx()).filter(|&v| v < nv).chain(0..nv);
    // The piece being walked: its vertices with their offsets.
    let mut piece: Vec<(usize, Shift)> = Vec::new();
    for root in roots {
        if offset[root].is_some() {
            continue;
        }
        held[root] = [true, true];
        offset[root] = Some(Shift::ZERO);
        piece.clear();
        piece.push((root, Shift::ZERO));
        let mut winds = false;
        let mut k = 0;
        while k < piece.len() {
            let (v, ov) = piece[k];
            k += 1;
            for &h in &out[v] {
                let (w, ow) = (net.target(h).idx(), ov + net.shift(h));
                match offset[w] {
                    None => {
                        offset[w] = Some(ow);
                        piece.push((w, ow));
                    }
                    Some(o) => winds |= o != ow,
                }
            }
        }
        if winds {
            continue;
        }
        let at = |(v, o): (usize, Shift)| net.positions[v] + net.lattice.shift(o);
        let (mut far, mut d) = (root, Vec2::zeros());
        for &entry in &piece {
            let dv = at(entry) - at(piece[0]);
            if dv.norm_squared() > d.norm_squared() {
                (far, d) = (entry.0, dv);
            }
        }
        if far != root {
            // A turn by w moves `far` by w (-d_y, d_x).
            let coord = if d.y.abs() >= d.x.abs() { 0 } else { 1 };
            held[far][coord] = true;
        }
    }
    held
}

/// The faces on either side of an edge with an unknown half-angle (`edge[e]` is `Some`).
fn faces_of_free_edges(net: &Network, edge: &[Option<usize>]) -> Vec<bool> {
    let mut moves = vec![false; net.faces.len()];
    for (e, d) in edge.iter().enumerate() {
        if d.is_some() {
            let id = EdgeId(e as u32);
            moves[net.face(id.half(0)).idx()] = true;
            moves[net.face(id.half(1)).idx()] = true;
        }
    }
    moves
}

/// What to assemble.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Level {
    /// Energy and areas.
    Value,
    /// ... and the energy gradient and the constraint Jacobian.
    Gradient,
    /// ... and the Lagrangian Hessian `W = hess E - sum p_i hess A_i`.
    Hessian,
}

/// Result of one assembly.
#[derive(Clone, Debug, Default)]
pub struct Assembly {
    pub energy: Real,
    /// Area of each constrained bubble (per constraint row).
    pub areas: Vec<Real>,
    /// Energy gradient (length `n`).
    pub grad: Vec<Real>,
    /// Constraint Jacobian triplets `(row, col, value)`; duplicates are to be summed.
    pub jac: Vec<(usize, usize, Real)>,
    /// Lower triangle of `W` as triplets `(i, j, value)`, `i >= j`, in a fixed order that
    /// depends only on the topology (zeros included).
    pub hess: Vec<(usize, usize, Real)>,
}

impl Assembly {
    /// `grad E - J^T p`.
    pub fn force_residual(&self, p: &[Real]) -> Vec<Real> {
        let mut r = self.grad.clone();
        for &(i, j, v) in &self.jac {
            r[j] -= p[i] * v;
        }
        r
    }
}

/// Assemble energy, areas and (by `level`) derivatives at the network's current state.
/// `p` (pressures per constraint row) is needed only for [`Level::Hessian`].
pub fn assemble(net: &Network, dofs: &Dofs, level: Level, p: Option<&[Real]>) -> Assembly {
    assemble_into(Assembly::default(), net, dofs, level, p)
}

/// [`assemble`] into the storage of `old` (an earlier assembly, whose contents are dropped):
/// the same result, bit for bit, without a fresh allocation of the Jacobian and Hessian
/// triplets (tens of MB at 1500 wet bubbles, page-faulted in anew each time they are fresh).
pub fn assemble_into(
    old: Assembly,
    net: &Network,
    dofs: &Dofs,
    level: Level,
    p: Option<&[Real]>,
) -> Assembly {
    let Assembly { mut areas, mut grad, mut jac, mut hess, .. } = old;
    areas.clear();
    areas.extend(dofs.bubbles.iter().map(|&f| net.face_area(f)));
    grad.clear();
    jac.clear();
    hess.clear();
    let mut out = Assembly { energy: 0.0, areas, grad, jac, hess };
    // (Sized by the moving edges: a local solve's region is a few % of the foam.)
    let moving = dofs.moving.as_ref().map_or(net.n_edges(), |m| m.len());
    if level >= Level::Gradient {
        out.grad.resize(dofs.n, 0.0);
        out.jac.reserve(20 * moving);
    }
    if level == Level::Hessian {
        out.hess.reserve(15 * moving);
    }
    // A local numbering visits only its moving edges: the held ones add their energy, a
    // constant, and no derivatives.
    out.energy = dofs.held_energy;
    for e in dofs.moving_edges() {
        add_edge(net, dofs, level, p, e, &mut out);
    }
    out
}

/// `gamma L` of edge `e` at tension `gamma`.
fn edge_energy(net: &Network, gamma: Real, e: usize) -> Real {
    let c = net.edge_chord(EdgeId(e as u32));
    gamma * c.norm() * crate::geometry::arc::shape_f(net.edges[e].alpha)
}

/// Add the terms of edge `e`, which has an unknown half-angle, to `out` (see [`assemble`]).
fn add_edge(
    net: &Network,
    dofs: &Dofs,
    level: Level,
    p: Option<&[Real]>,
    e: usize,
    out: &mut Assembly,
) {
    let gamma = dofs.tension[e];
    if level == Level::Value {
        out.energy += edge_energy(net, gamma, e);
        return;
    }
    let ed = &net.edges[e];
    let c = net.edge_chord(EdgeId(e as u32));
    let loc = dofs.local(net, e);
    let arc = arc_local(&c, ed.alpha);
    out.energy += gamma * arc.length;
    let gl = expand_grad(&arc.grad_length);
    let ga = expand_grad(&arc.grad_area);
    for k in 0..5 {
        if let Some(i) = loc[k] {
            out.grad[i] += gamma * gl[k];
        }
    }
    let f0 = net.face(EdgeId(e as u32).half(0));
    let f1 = net.face(EdgeId(e as u32).half(1));
    let r0 = dofs.row[f0.idx()];
    let r1 = dofs.row[f1.idx()];
    // Forward half-edge area gradient: polygon perp_right(c)/2 at both ends, minus S.
    let pr = perp_right(&c) * 0.5;
    let gpoly = [pr.x, pr.y, pr.x, pr.y, 0.0];
    for (row, sign) in [(r0, 1.0), (r1, -1.0)] {
        if let Some(row) = row {
            for k in 0..5 {
                if let Some(i) = loc[k] {
                    out.jac.push((row, i, sign * (gpoly[k] - ga[k])));
                }
            }
        }
    }
    if level == Level::Hessian {
        let p = p.expect("pressures are needed for the Hessian");
        let p0 = r0.map_or(0.0, |r| p[r]);
        let p1 = r1.map_or(0.0, |r| p[r]);
        let dp = p0 - p1;
        let hl = expand_hess(&arc.hess_length);
        let ha = expand_hess(&arc.hess_area);
        // W = gamma H_L - dp (H_poly - H_S).
        for r in 0..5 {
            for s in 0..=r {
                let hpoly = poly_hess(r, s);
                let w = gamma * hl[r][s] - dp * (hpoly - ha[r][s]);
                if let (Some(i), Some(j)) = (loc[r], loc[s]) {
                    if i == j && r != s {
                        // An edge from a vertex to its own image: both off-diagonal
                        // blocks land on the diagonal.
                        out.hess.push((i, i, 2.0 * w));
                    } else if i >= j {
                        out.hess.push((i, j, w));
                    } else {
                        out.hess.push((j, i, w));
                    }
                }
            }
        }
    }
}

/// Hessian of the polygon term `a x b' / 2` of the forward half-edge in the local variables
/// `(a_x, a_y, b_x, b_y, alpha)`: `d^2 / da_i db_j = eps_ij / 2`, `eps = [[0, 1], [-1, 0]]`.
#[inline]
fn poly_hess(r: usize, s: usize) -> Real {
    // Symmetric: entry (b_j, a_i) = entry (a_i, b_j); only (a_i, b_j) pairs are non-zero.
    match (r.min(s), r.max(s)) {
        (0, 3) => 0.5,
        (1, 2) => -0.5,
        _ => 0.0,
    }
}
