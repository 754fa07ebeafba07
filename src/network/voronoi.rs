//! Random point sets and their periodic Voronoi tessellation on the torus of a [`Lattice`].
//!
//! Entry points:
//! - [`poisson_points`]: `n` independent uniform points in the fundamental cell.
//! - [`hard_core_points`]: random sequential addition (RSA) with a periodic minimum-image
//!   exclusion distance, accelerated by a cell grid.
//! - [`periodic_voronoi`]: the periodic Voronoi tessellation of a point set, returned as a
//!   [`VoronoiDiagram`] holding the dual [`PeriodicGraph`] (2N vertices of degree 3, 3N
//!   straight edges) and, for every point, the counter-clockwise corner loop of its cell.
//!
//! # Method
//!
//! The points are wrapped into the fundamental cell `C = {u L1 + v L2 : 0 <= u, v < 1}` and
//! surrounded by a band of periodic images: every image whose Euclidean distance to the
//! parallelogram `C` is at most `d`. The Delaunay triangulation (spade, exact predicates) of
//! this finite set `S` is built. A triangle of `DT(S)` whose circumdisk lies within the band
//! region `R = {x : dist(x, C) <= d}` is a true triangle of the periodic Delaunay triangulation
//! (its disk is empty of `S`, and `S` holds every periodic point in `R`); conversely every
//! periodic triangle whose disk lies in `R` is in `DT(S)`. We require this for every triangle
//! incident to a central (unshifted) point and require no central point on the hull; if that
//! fails, `d` is doubled (it never needs to exceed twice the cell diameter, which bounds every
//! empty circumdisk) and the triangulation rebuilt. This works for any cell shape (skewed
//! rhombi included) and small `N`, while for large `N` the band adds only `O(sqrt N)` images.
//!
//! Each periodic triangle is identified by a translation-invariant key: its three vertices in
//! counter-clockwise order written as `(point index, shift relative to the first)`, minimised
//! over the three rotations. The *canonical* image is the one whose key vertex is unshifted;
//! every canonical triangle gives one Voronoi vertex (its circumcentre, wrapped into the cell;
//! vertex ids follow the sorted keys). Any other image of the triangle maps to that vertex with
//! the integer shift between the images. Each periodic Delaunay edge is taken once, from its
//! central endpoint, in the orientation `(i, j, k)` lexicographically below `(j, i, -k)`; its dual
//! Voronoi edge runs from the circumcentre of the triangle on its right to the one on its left.
//! Cell loops are the faces around each central point in spade's counter-clockwise order.
//!
//! Four or more cocircular points (a Voronoi vertex of degree >= 4) are detected as a Voronoi
//! edge shorter than [`DEGENERATE_EDGE_TOL`] mean spacings and reported as
//! [`VoronoiError::Degenerate`]. The output is deterministic: no hash maps are used, and
//! vertices, edges and loops are ordered by integer keys only.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use spade::handles::{FixedVertexHandle, InnerTag};
use spade::{DelaunayTriangulation, HasPosition, Point2, Triangulation};

use crate::math::{cross, Lattice, Real, Shift, Vec2};
use crate::network::graph::{GraphEdge, PeriodicGraph};

/// Initial width of the image band, in mean spacings `sqrt(A/N)`: Poisson-Delaunay circumradii
/// above ~2 spacings are rare even for N = 1e5, and the check needs centre distance + radius.
pub const MARGIN_INITIAL: Real = 4.0;
/// Relative slack on the "circumdisk inside the band" test: absorbs rounding in distances that
/// are of the order of the box size (~1e-16 relative), with a wide safety factor.
pub const MARGIN_SAFETY: Real = 1e-9;
/// A Voronoi edge shorter than this many mean spacings signals >= 4 cocircular points: rounding
/// error of circumcentres is ~1e-13 spacings even at N = 1e5, and a Poisson foam of 1e5 cells
/// has such a short edge with probability ~1e-4.
pub const DEGENERATE_EDGE_TOL: Real = 1e-9;
/// RSA attempts allowed per wanted point (in total, `n` times this) before giving up: ample up
/// to a covered area fraction ~0.5 (f ~ 0.8), while the jamming limit is 0.547 (f ~ 0.83).
pub const HARD_CORE_ATTEMPTS_PER_POINT: usize = 200;

/// Errors of the point generators and the tessellation.
#[derive(Debug, thiserror::Error)]
pub enum VoronoiError {
    #[error("need at least one point for a periodic Voronoi tessellation, got {n}")]
    TooFewPoints { n: usize },
    #[error("too many points ({n}); vertex indices are u32")]
    TooManyPoints { n: usize },
    #[error("invalid lattice: area {area} must be finite and positive")]
    InvalidLattice { area: Real },
    #[error("point {index} has a non-finite coordinate")]
    NonFinitePoint { index: usize },
    #[error("invalid parameter {name} = {value}")]
    InvalidParameter { name: &'static str, value: Real },
    #[error("points {a} and {b} coincide (modulo the lattice)")]
    DuplicatePoint { a: usize, b: usize },
    #[error(
        "degenerate configuration near point {point}: four or more cocircular points \
         (a Voronoi vertex of degree > 3)"
    )]
    Degenerate { point: usize },
    #[error(
        "hard-core RSA placed only {placed} of {wanted} points with minimum distance {min_dist} \
         after {attempts} attempts (too dense; reduce min_dist_fraction)"
    )]
    HardCoreFailed { placed: usize, wanted: usize, min_dist: Real, attempts: usize },
    #[error("spade rejected a coordinate: {0}")]
    Triangulation(#[from] spade::InsertionError),
    #[error("internal error in the periodic Voronoi construction: {0}")]
    Internal(&'static str),
}

/// The periodic Voronoi tessellation of a point set.
#[derive(Clone, Debug, PartialEq)]
pub struct VoronoiDiagram {
    /// Voronoi vertices (circumcentres, wrapped into the cell) and straight edges.
    pub graph: PeriodicGraph,
    /// The generators wrapped into the fundamental cell, in input order.
    pub points: Vec<Vec2>,
    /// `input[i] = points[i] + lattice.shift(point_shifts[i])`.
    pub point_shifts: Vec<Shift>,
    /// For each point `i`, the corners of its cell in counter-clockwise order as
    /// `(vertex, shift)`: `graph.positions[vertex] + lattice.shift(shift)` are the unwrapped
    /// corners around `points[i]`. Consecutive corners are joined by a graph edge.
    pub cells: Vec<CellLoop>,
}

impl VoronoiDiagram {
    /// Unwrapped corner positions of cell `i`, counter-clockwise around `points[i]`.
    pub fn cell_corners(&self, i: usize) -> Vec<Vec2> {
        self.cells[i]
            .iter()
            .map(|&(v, s)| self.graph.positions[v as usize] + self.graph.lattice.shift(s))
            .collect()
    }

    /// Cell areas by the shoelace formula (taken about the generator, for accuracy).
    pub fn cell_areas(&self) -> Vec<Real> {
        (0..self.cells.len())
            .map(|i| {
                let p = self.points[i];
                let c = self.cell_corners(i);
                let m = c.len();
                0.5 * (0..m).map(|k| cross(&(c[k] - p), &(c[(k + 1) % m] - p))).sum::<Real>()
            })
            .collect()
    }
}

/// `n` independent uniform points in the fundamental cell (uniform fractional coordinates),
/// from a `ChaCha8` stream seeded by `seed`.
pub fn poisson_points(lattice: &Lattice, n: usize, seed: u64) -> Vec<Vec2> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            let u: Real = rng.random_range(0.0..1.0);
            let v: Real = rng.random_range(0.0..1.0);
            lattice.l1 * u + lattice.l2 * v
        })
        .collect()
}

/// Random sequential addition of `n` points in the fundamental cell with periodic
/// minimum-image distance `>= min_dist_fraction * sqrt(area / n)` between every pair.
///
/// Candidates are uniform (seeded `ChaCha8`); a candidate closer than the minimum distance to
/// any image of an accepted point is discarded. A grid of bins in fractional coordinates, each
/// at least `min_dist` wide across (unless the cell itself is narrower, then more bins are
/// searched), makes each test `O(1)`. After `n * HARD_CORE_ATTEMPTS_PER_POINT` candidates the
/// function gives up with [`VoronoiError::HardCoreFailed`]. Points are returned in order of
/// acceptance.
pub fn hard_core_points(
    lattice: &Lattice,
    n: usize,
    min_dist_fraction: Real,
    seed: u64,
) -> Result<Vec<Vec2>, VoronoiError> {
    let area = lattice.area();
    if !(area.is_finite() && area > 0.0) {
        return Err(VoronoiError::InvalidLattice { area });
    }
    if !(min_dist_fraction.is_finite() && min_dist_fraction >= 0.0) {
        return Err(VoronoiError::InvalidParameter {
            name: "min_dist_fraction",
            value: min_dist_fraction,
        });
    }
    if n == 0 {
        return Ok(Vec::new());
    }
    let min_dist = min_dist_fraction * (area / n as Real).sqrt();
    let min_dist2 = min_dist * min_dist;
    // Widths of the cell across the L2 and L1 directions (distance between opposite sides).
    let (h1, h2) = (area / lattice.l2.norm(), area / lattice.l1.norm());
    // Bins at least min_dist across, but not much smaller than the spacing (bounded memory).
    let bin_target = min_dist.max(0.5 * (area / n as Real).sqrt());
    let nu = ((h1 / bin_target).floor() as usize).clamp(1, 4 * n + 1);
    let nv = ((h2 / bin_target).floor() as usize).clamp(1, 4 * n + 1);
    // Bins to search each side: a point within min_dist differs in u by at most min_dist / h1.
    let ru = ((min_dist * nu as Real / h1).ceil() as i64).max(1);
    let rv = ((min_dist * nv as Real / h2).ceil() as i64).max(1);

    const NONE: u32 = u32::MAX;
    let mut head = vec![NONE; nu * nv];
    let mut next: Vec<u32> = Vec::with_capacity(n);
    let mut pts: Vec<Vec2> = Vec::with_capacity(n);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let max_attempts = n.saturating_mul(HARD_CORE_ATTEMPTS_PER_POINT);
    let mut attempts = 0usize;
    while pts.len() < n {
        if attempts >= max_attempts {
            return Err(VoronoiError::HardCoreFailed {
                placed: pts.len(),
                wanted: n,
                min_dist,
                attempts,
            });
        }
        attempts += 1;
        let u: Real = rng.random_range(0.0..1.0);
        let v: Real = rng.random_range(0.0..1.0);
        let x = lattice.l1 * u + lattice.l2 * v;
        let bu = ((u * nu as Real) as usize).min(nu - 1) as i64;
        let bv = ((v * nv as Real) as usize).min(nv - 1) as i64;
        let mut ok = true;
        'search: for dj in -rv..=rv {
            let (tv, sj) = wrap_bin(bv + dj, nv);
            for di in -ru..=ru {
                let (tu, si) = wrap_bin(bu + di, nu);
                let image = lattice.shift(Shift::new(si, sj));
                let mut q = head[tu + tv * nu];
                while q != NONE {
                    if (x - (pts[q as usize] + image)).norm_squared() < min_dist2 {
                        ok = false;
                        break 'search;
                    }
                    q = next[q as usize];
                }
            }
        }
        if ok {
            let b = bu as usize + bv as usize * nu;
            next.push(head[b]);
            head[b] = pts.len() as u32;
            pts.push(x);
        }
    }
    Ok(pts)
}

/// Unwrapped bin index `b` to (bin in `0..n`, lattice shift of that image).
fn wrap_bin(b: i64, n: usize) -> (usize, i32) {
    let n = n as i64;
    (b.rem_euclid(n) as usize, b.div_euclid(n) as i32)
}

/// Corners of one cell: `(vertex, shift)` pairs, counter-clockwise.
pub type CellLoop = Vec<(u32, Shift)>;

/// A vertex of the finite triangulation: a periodic image of input point `idx`.
#[derive(Clone, Copy, Debug)]
struct Site {
    pos: Vec2,
    idx: u32,
    shift: Shift,
}

impl HasPosition for Site {
    type Scalar = Real;
    fn position(&self) -> Point2<Real> {
        Point2::new(self.pos.x, self.pos.y)
    }
}

type Dt = DelaunayTriangulation<Site>;

/// Translation-invariant key of a periodic triangle:
/// `(i0, i1, s1.i, s1.j, i2, s2.i, s2.j)` with shifts relative to vertex 0.
type TriKey = (u32, u32, i32, i32, u32, i32, i32);

/// A triangle of the finite triangulation incident to a central point.
#[derive(Clone, Copy, Debug)]
struct FaceInfo {
    key: TriKey,
    /// The face is the canonical image translated by `shift(m)`.
    m: Shift,
    centre: Vec2,
}

/// The periodic Voronoi tessellation of `points` in the periodic box of `lattice`.
///
/// Points may lie anywhere; they are wrapped into the fundamental cell first. The result has
/// `2N` vertices (circumcentres, wrapped into the cell), each of degree 3, `3N` straight edges
/// with integer image shifts, and one counter-clockwise corner loop per point. Errors:
/// [`VoronoiError::TooFewPoints`] for no points, [`VoronoiError::DuplicatePoint`] for points
/// coinciding modulo the lattice, [`VoronoiError::Degenerate`] for four or more cocircular
/// points. Deterministic: the same input gives bit-identical output.
pub fn periodic_voronoi(
    lattice: &Lattice,
    points: &[Vec2],
) -> Result<VoronoiDiagram, VoronoiError> {
    let n = points.len();
    if n == 0 {
        return Err(VoronoiError::TooFewPoints { n });
    }
    // Sites hold u32 indices; the image band multiplies the count by a small factor.
    if n > (u32::MAX / 16) as usize {
        return Err(VoronoiError::TooManyPoints { n });
    }
    let area = lattice.area();
    if !(area.is_finite() && area > 0.0) {
        return Err(VoronoiError::InvalidLattice { area });
    }
    let mut wrapped = Vec::with_capacity(n);
    let mut point_shifts = Vec::with_capacity(n);
    for (index, p) in points.iter().enumerate() {
        if !(p.x.is_finite() && p.y.is_finite()) {
            return Err(VoronoiError::NonFinitePoint { index });
        }
        let (w, k) = lattice.wrap(p);
        wrapped.push(flush_tiny(w));
        point_shifts.push(k);
    }
    let spacing = (area / n as Real).sqrt();
    let diameter = (lattice.l1 + lattice.l2).norm().max((lattice.l1 - lattice.l2).norm());
    // Empty circumdisks have radius <= diameter and contain their vertex: 2 diameters suffice.
    let d_max = 2.0 * diameter * (1.0 + 1e3 * MARGIN_SAFETY);
    let mut d = (MARGIN_INITIAL * spacing).min(d_max);
    loop {
        if let Some((graph, cells)) = build(lattice, &wrapped, d, spacing)? {
            return Ok(VoronoiDiagram { graph, points: wrapped, point_shifts, cells });
        }
        if d >= d_max {
            return Err(VoronoiError::Internal("image band of two cell diameters insufficient"));
        }
        d = (2.0 * d).min(d_max);
    }
}

/// Spade rejects nonzero coordinates below `MIN_ALLOWED_VALUE` (underflow of its exact
/// predicates); replace them by zero (a perturbation of at most 1.8e-43).
fn flush_tiny(x: Vec2) -> Vec2 {
    let f = |c: Real| if c.abs() < spade::MIN_ALLOWED_VALUE { 0.0 } else { c };
    Vec2::new(f(x.x), f(x.y))
}

/// Distance from `x` to the closed parallelogram spanned by `l1`, `l2` at the origin.
fn dist_to_cell(lattice: &Lattice, x: &Vec2) -> Real {
    let (u, v) = lattice.to_fractional(x);
    if (0.0..=1.0).contains(&u) && (0.0..=1.0).contains(&v) {
        return 0.0;
    }
    let (o, a, b) = (Vec2::zeros(), lattice.l1, lattice.l2);
    let ab = a + b;
    seg_dist(x, &o, &a).min(seg_dist(x, &a, &ab)).min(seg_dist(x, &b, &ab)).min(seg_dist(x, &o, &b))
}

fn seg_dist(x: &Vec2, a: &Vec2, b: &Vec2) -> Real {
    let ab = b - a;
    let t = ((x - a).dot(&ab) / ab.norm_squared()).clamp(0.0, 1.0);
    (x - (a + ab * t)).norm()
}

/// Circumcentre and circumradius of triangle `a b c` (computed relative to `a`).
fn circumcircle(a: &Vec2, b: &Vec2, c: &Vec2) -> Option<(Vec2, Real)> {
    let (ab, ac) = (b - a, c - a);
    let den = 2.0 * cross(&ab, &ac);
    let (ab2, ac2) = (ab.norm_squared(), ac.norm_squared());
    let u = Vec2::new(ac.y * ab2 - ab.y * ac2, ab.x * ac2 - ac.x * ab2) / den;
    let r = u.norm();
    (den != 0.0 && r.is_finite()).then(|| (a + u, r))
}

/// Key and translation of a triangle given by its sites in counter-clockwise order.
fn tri_key(s: [Site; 3]) -> (TriKey, Shift) {
    (0..3)
        .map(|r| {
            let (p, q, t) = (s[r], s[(r + 1) % 3], s[(r + 2) % 3]);
            let (dq, dt) = (q.shift - p.shift, t.shift - p.shift);
            ((p.idx, q.idx, dq.i, dq.j, t.idx, dt.i, dt.j), p.shift)
        })
        .min_by_key(|&(k, _)| k)
        .expect("three rotations")
}

fn face_sites(face: &spade::handles::FaceHandle<'_, InnerTag, Site, (), (), ()>) -> [Site; 3] {
    face.vertices().map(|v| *v.data())
}

/// One attempt with image band width `d`; `Ok(None)` if the band proved too narrow.
fn build(
    lattice: &Lattice,
    wrapped: &[Vec2],
    d: Real,
    spacing: Real,
) -> Result<Option<(PeriodicGraph, Vec<CellLoop>)>, VoronoiError> {
    let n = wrapped.len();
    let area = lattice.area();
    let (h1, h2) = (area / lattice.l2.norm(), area / lattice.l1.norm());
    let (ku, kv) = ((d / h1).ceil() as i32 + 1, (d / h2).ceil() as i32 + 1);
    let (mu, mv) = (d / h1 + 1e-6, d / h2 + 1e-6);
    let frac: Vec<(Real, Real)> = wrapped.iter().map(|p| lattice.to_fractional(p)).collect();

    // Central points first, then the images in the band.
    let mut sites: Vec<Site> = wrapped
        .iter()
        .enumerate()
        .map(|(i, &pos)| Site { pos, idx: i as u32, shift: Shift::ZERO })
        .collect();
    for j in -kv..=kv {
        for i in -ku..=ku {
            if i == 0 && j == 0 {
                continue;
            }
            let s = Shift::new(i, j);
            let t = lattice.shift(s);
            for (idx, (p, &(u, v))) in wrapped.iter().zip(&frac).enumerate() {
                let (u, v) = (u + Real::from(i), v + Real::from(j));
                if u < -mu || u > 1.0 + mu || v < -mv || v > 1.0 + mv {
                    continue;
                }
                let pos = flush_tiny(p + t);
                if dist_to_cell(lattice, &pos) <= d {
                    sites.push(Site { pos, idx: idx as u32, shift: s });
                }
            }
        }
    }
    let num_sites = sites.len();
    let dt = Dt::bulk_load(sites.clone())?;
    if dt.num_vertices() != num_sites {
        return Err(find_duplicate(&sites));
    }

    // Central vertex handles, in spade's storage order (memory locality).
    let central: Vec<FixedVertexHandle> =
        dt.vertices().filter(|v| v.data().shift == Shift::ZERO).map(|v| v.fix()).collect();
    if central.len() != n {
        return Err(VoronoiError::Internal("central point missing from the triangulation"));
    }

    // Faces around central points: verify, key, circumcentre.
    let limit = d * (1.0 - MARGIN_SAFETY);
    let mut info: Vec<Option<FaceInfo>> = vec![None; dt.num_all_faces()];
    for &vh in &central {
        for e in dt.vertex(vh).out_edges() {
            let Some(face) = e.face().as_inner() else {
                return Ok(None); // a central point on the hull: band too narrow
            };
            let fi = face.fix().index();
            if info[fi].is_some() {
                continue;
            }
            let s = face_sites(&face);
            let (centre, r) = circumcircle(&s[0].pos, &s[1].pos, &s[2].pos)
                .ok_or(VoronoiError::Degenerate { point: s[0].idx as usize })?;
            if dist_to_cell(lattice, &centre) + r > limit {
                return Ok(None);
            }
            let (key, m) = tri_key(s);
            info[fi] = Some(FaceInfo { key, m, centre });
        }
    }

    // Cocircularity: a (verified) face and a neighbour with (nearly) the same circumcentre.
    let tol = DEGENERATE_EDGE_TOL * spacing;
    for face in dt.inner_faces() {
        let Some(fi) = info[face.fix().index()] else { continue };
        for e in face.adjacent_edges() {
            let Some(other) = e.rev().face().as_inner() else { continue };
            let s = face_sites(&other);
            if let Some((c, _)) = circumcircle(&s[0].pos, &s[1].pos, &s[2].pos) {
                if (c - fi.centre).norm() < tol {
                    return Err(VoronoiError::Degenerate { point: e.from().data().idx as usize });
                }
            }
        }
    }

    // Canonical faces become the Voronoi vertices, numbered in key order.
    let mut canon: Vec<(TriKey, usize)> = info
        .iter()
        .enumerate()
        .filter_map(|(fi, f)| f.filter(|f| f.m == Shift::ZERO).map(|f| (f.key, fi)))
        .collect();
    canon.sort_unstable_by_key(|&(k, _)| k);
    if canon.len() != 2 * n || canon.windows(2).any(|w| w[0].0 == w[1].0) {
        let point = canon.first().map_or(0, |c| c.0 .0 as usize);
        return Err(VoronoiError::Degenerate { point });
    }
    // Image (vertex, shift) of every verified face: canonical ones directly, the others (only
    // near the cell boundary) by looking up their key.
    let mut image: Vec<Option<(u32, Shift)>> = vec![None; info.len()];
    let mut positions = Vec::with_capacity(2 * n);
    let mut centre_shift = Vec::with_capacity(2 * n);
    for (v, &(_, fi)) in canon.iter().enumerate() {
        let centre = info[fi].map_or(Vec2::zeros(), |f| f.centre);
        let (w, k) = lattice.wrap(&centre);
        positions.push(w);
        centre_shift.push(k);
        image[fi] = Some((v as u32, k));
    }
    for (fi, f) in info.iter().enumerate() {
        if let Some(f) = f.filter(|f| f.m != Shift::ZERO) {
            let v = canon
                .binary_search_by_key(&f.key, |&(k, _)| k)
                .map_err(|_| VoronoiError::Degenerate { point: f.key.0 as usize })?;
            image[fi] = Some((v as u32, centre_shift[v] + f.m));
        }
    }
    let face_image = |e: &spade::handles::DirectedEdgeHandle<'_, Site, (), (), ()>| {
        e.face()
            .as_inner()
            .and_then(|f| image[f.fix().index()])
            .ok_or(VoronoiError::Internal("face around a central point not verified"))
    };

    // Voronoi edges, one per periodic Delaunay edge, in key order.
    let mut keyed_edges: Vec<((u32, u32, i32, i32), GraphEdge)> = Vec::with_capacity(3 * n);
    let mut cells: Vec<CellLoop> = vec![Vec::new(); n];
    for &vh in &central {
        let v = dt.vertex(vh);
        let a = v.data().idx;
        let mut cell = Vec::with_capacity(8);
        for e in v.out_edges() {
            let left = face_image(&e)?;
            cell.push(left);
            let b = *e.to().data();
            let (k, kr) = (b.shift, -b.shift);
            if (a, b.idx, k.i, k.j) < (b.idx, a, kr.i, kr.j) {
                let right = face_image(&e.rev())?;
                let edge = GraphEdge::straight(right.0, left.0, left.1 - right.1);
                keyed_edges.push(((a, b.idx, k.i, k.j), edge));
            }
        }
        // Start each loop at its smallest entry, independent of spade's internal order.
        let start = (0..cell.len())
            .min_by_key(|&i| (cell[i].0, cell[i].1.i, cell[i].1.j))
            .ok_or(VoronoiError::Internal("empty cell"))?;
        cell.rotate_left(start);
        cells[a as usize] = cell;
    }
    keyed_edges.sort_by_key(|&(k, _)| k);
    if keyed_edges.len() != 3 * n {
        return Err(VoronoiError::Internal("Euler characteristic violated: edges != 3N"));
    }
    let graph = PeriodicGraph {
        lattice: *lattice,
        positions,
        edges: keyed_edges.into_iter().map(|(_, e)| e).collect(),
    };
    // Short edges via the canonical vertices (a second guard against cocircular points).
    for e in &graph.edges {
        if graph.chord(e).norm() < tol {
            let point = cells.iter().position(|c| c.iter().any(|&(v, _)| v == e.tail)).unwrap_or(0);
            return Err(VoronoiError::Degenerate { point });
        }
    }
    Ok(Some((graph, cells)))
}

/// Name two sites at the same position (spade merged them).
fn find_duplicate(sites: &[Site]) -> VoronoiError {
    let mut order: Vec<usize> = (0..sites.len()).collect();
    let key = |s: &Site| (s.pos.x.to_bits(), s.pos.y.to_bits());
    order.sort_by_key(|&i| (key(&sites[i]), i));
    for w in order.windows(2) {
        let (a, b) = (&sites[w[0]], &sites[w[1]]);
        if a.pos == b.pos {
            let (a, b) = (a.idx.min(b.idx) as usize, a.idx.max(b.idx) as usize);
            return VoronoiError::DuplicatePoint { a, b };
        }
    }
    VoronoiError::Internal("triangulation lost vertices without duplicate positions")
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Instant;

    /// Relative tolerance on the total area: a sum of 2N..6N rounded terms of size ~A/N.
    const AREA_REL_TOL: Real = 1e-12;
    /// Tolerance of geometric predicates in the tests, relative to the spacing squared.
    const GEOM_TOL: Real = 1e-9;

    fn square(a: Real) -> Lattice {
        Lattice::new(Vec2::new(a, 0.0), Vec2::new(0.0, a))
    }

    fn rhombic(a: Real) -> Lattice {
        Lattice::new(Vec2::new(a, 0.0), Vec2::new(0.5 * a, a * (3.0 as Real).sqrt() / 2.0))
    }

    /// Exact minimum-image distance for any lattice: from the fractional difference reduced
    /// to `[-1/2, 1/2]^2`, at distance `d0`, a nearer image differs by at most
    /// `d0 / h + 1/2` cells in each direction (`h` the cell width across that direction).
    fn min_image_dist(lat: &Lattice, a: &Vec2, b: &Vec2) -> Real {
        let (u, v) = lat.to_fractional(&(b - a));
        let (u, v) = (u - u.round(), v - v.round());
        let d0 = (lat.l1 * u + lat.l2 * v).norm();
        let (h1, h2) = (lat.area() / lat.l2.norm(), lat.area() / lat.l1.norm());
        let (ku, kv) = ((d0 / h1 + 0.5) as i32, (d0 / h2 + 0.5) as i32);
        let mut best = d0;
        for j in -kv..=kv {
            for i in -ku..=ku {
                let d = lat.l1 * (u + Real::from(i)) + lat.l2 * (v + Real::from(j));
                best = best.min(d.norm());
            }
        }
        best
    }

    /// All structural and geometric invariants of a periodic Voronoi diagram.
    fn check(lat: &Lattice, pts: &[Vec2], brute_force: bool) -> VoronoiDiagram {
        let n = pts.len();
        let vd = periodic_voronoi(lat, pts).expect("voronoi");
        let g = &vd.graph;
        let spacing = (lat.area() / n as Real).sqrt();
        assert_eq!(g.positions.len(), 2 * n, "V = 2N");
        assert_eq!(g.edges.len(), 3 * n, "E = 3N");
        let mut degree = vec![0usize; g.positions.len()];
        for e in &g.edges {
            degree[e.tail as usize] += 1;
            degree[e.head as usize] += 1;
            assert_eq!(e.alpha, 0.0);
            assert!(g.chord(e).norm() > DEGENERATE_EDGE_TOL * spacing);
        }
        assert!(degree.iter().all(|&k| k == 3), "all vertices of degree 3");
        for x in &g.positions {
            let (u, v) = lat.to_fractional(x);
            assert!((-1e-12..=1.0 + 1e-12).contains(&u) && (-1e-12..=1.0 + 1e-12).contains(&v));
        }
        // Mean number of sides exactly 6.
        let sides: usize = vd.cells.iter().map(Vec::len).sum();
        assert_eq!(sides, 6 * n);
        assert!(vd.cells.iter().all(|c| c.len() >= 3));
        // Total area.
        let total: Real = vd.cell_areas().iter().sum();
        assert!(
            ((total - lat.area()) / lat.area()).abs() < AREA_REL_TOL,
            "area sum {total} vs {}",
            lat.area()
        );
        // Wrapping is consistent with the input.
        for ((w, &k), p) in vd.points.iter().zip(&vd.point_shifts).zip(pts) {
            assert!((w + lat.shift(k) - p).norm() <= 1e-12 * (1.0 + p.norm()));
        }
        // Each cell convex, counter-clockwise, containing its point; every cell side is a graph
        // edge with the matching shift, used once in each direction over all cells.
        let mut used: Vec<[usize; 2]> = vec![[0, 0]; g.edges.len()];
        let mut edge_index: Vec<((u32, u32, i32, i32), usize)> = g
            .edges
            .iter()
            .enumerate()
            .map(|(k, e)| ((e.tail, e.head, e.shift.i, e.shift.j), k))
            .collect();
        edge_index.sort();
        let tol = GEOM_TOL * spacing * spacing;
        for i in 0..n {
            let c = vd.cell_corners(i);
            let p = vd.points[i];
            let m = c.len();
            for k in 0..m {
                let (a, b, cc) = (c[k], c[(k + 1) % m], c[(k + 2) % m]);
                assert!(cross(&(b - a), &(cc - b)) > tol, "cell {i} not strictly convex");
                assert!(cross(&(b - a), &(p - a)) > tol, "cell {i} does not contain its point");
                let ((va, sa), (vb, sb)) = (vd.cells[i][k], vd.cells[i][(k + 1) % m]);
                let fwd = (va, vb, (sb - sa).i, (sb - sa).j);
                let rev = (vb, va, (sa - sb).i, (sa - sb).j);
                let find = |key| edge_index.binary_search_by_key(&key, |&(k, _)| k).ok();
                match (find(fwd), find(rev)) {
                    (Some(j), _) => used[edge_index[j].1][0] += 1,
                    (None, Some(j)) => used[edge_index[j].1][1] += 1,
                    _ => panic!("cell {i} side {k} is not a graph edge"),
                }
            }
        }
        assert!(used.iter().all(|&u| u == [1, 1]), "each edge bounds two cells, once each way");
        if brute_force {
            // True Voronoi: every corner of cell i is equidistant (nearest) to point i.
            for i in 0..n {
                for x in vd.cell_corners(i) {
                    let di = (x - vd.points[i]).norm();
                    let dmin = vd
                        .points
                        .iter()
                        .map(|q| min_image_dist(lat, &x, q))
                        .fold(Real::INFINITY, Real::min);
                    assert!(di - dmin < 1e-9 * spacing, "corner of cell {i} not nearest to it");
                }
            }
        }
        vd
    }

    #[test]
    fn poisson_and_hard_core_foams() {
        for (name, lat) in [("square", square(1.0)), ("rhombic", rhombic(2.0))] {
            for &n in &[10usize, 100, 1000] {
                for seed in 0..3u64 {
                    let p = poisson_points(&lat, n, seed);
                    check(&lat, &p, n <= 1000);
                    let h = hard_core_points(&lat, n, 0.6, seed).unwrap();
                    check(&lat, &h, n <= 1000);
                    eprintln!("{name} n={n} seed={seed} ok");
                }
            }
        }
    }

    #[test]
    fn small_n_and_skewed_cells() {
        // Very few points and a strongly skewed box need a wide image band.
        let skew = Lattice::new(Vec2::new(1.0, 0.0), Vec2::new(2.3, 0.4));
        for lat in [square(1.0), rhombic(1.0), skew] {
            for n in 1..=12 {
                let p = poisson_points(&lat, n, 17 + n as u64);
                if n == 1 && lat == square(1.0) {
                    // One point on a square lattice: a square grid, four cocircular points.
                    let r = periodic_voronoi(&lat, &p);
                    assert!(matches!(r, Err(VoronoiError::Degenerate { point: 0 })));
                    continue;
                }
                check(&lat, &p, true);
            }
        }
    }

    #[test]
    fn clustered_points_need_a_wider_band() {
        // All points in a small corner: the empty circles span the rest of the box, far wider
        // than the initial band of MARGIN_INITIAL spacings, so the band must be widened.
        for lat in [square(1.0), rhombic(1.0)] {
            let p: Vec<Vec2> =
                poisson_points(&lat, 40, 11).iter().map(|x| x * 0.15 + lat.l2 * 0.4).collect();
            check(&lat, &p, true);
        }
    }

    #[test]
    fn large_foam() {
        let lat = square(1.0);
        let p = poisson_points(&lat, 100_000, 5);
        let vd = check(&lat, &p, false);
        assert_eq!(vd.graph.positions.len(), 200_000);
    }

    #[test]
    fn hexagonal_points_give_regular_hexagons() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let s = 1.0;
        let h = s * (3.0 as Real).sqrt() / 2.0;
        // (a) 10 x 10 triangular lattice in the rhombic cell, (b) 8 x 12 rows in a rectangle.
        let rect = Lattice::new(Vec2::new(8.0 * s, 0.0), Vec2::new(0.0, 12.0 * h));
        let rh = rhombic(10.0 * s);
        let mut sets = Vec::new();
        let mut pts = Vec::new();
        for j in 0..10 {
            for i in 0..10 {
                pts.push(Vec2::new(Real::from(i) * s + Real::from(j) * 0.5 * s, Real::from(j) * h));
            }
        }
        sets.push((rh, pts));
        let mut pts = Vec::new();
        for j in 0..12 {
            for i in 0..8 {
                let x = Real::from(i) * s + if j % 2 == 1 { 0.5 * s } else { 0.0 };
                pts.push(Vec2::new(x, Real::from(j) * h));
            }
        }
        sets.push((rect, pts));
        for (lat, mut pts) in sets {
            for p in &mut pts {
                *p += Vec2::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)) * 1e-6;
            }
            let vd = check(&lat, &pts, true);
            let cell_area = lat.area() / pts.len() as Real;
            let side = s / (3.0 as Real).sqrt();
            for (i, a) in vd.cell_areas().iter().enumerate() {
                assert_eq!(vd.cells[i].len(), 6);
                assert!((a / cell_area - 1.0).abs() < 1e-4);
                let c = vd.cell_corners(i);
                for k in 0..6 {
                    assert!(((c[(k + 1) % 6] - c[k]).norm() / side - 1.0).abs() < 1e-4);
                    assert!(((c[k] - vd.points[i]).norm() / side - 1.0).abs() < 1e-4);
                }
            }
        }
    }

    #[test]
    fn deterministic_and_seed_dependent() {
        let lat = rhombic(3.0);
        let a = periodic_voronoi(&lat, &poisson_points(&lat, 500, 42)).unwrap();
        let b = periodic_voronoi(&lat, &poisson_points(&lat, 500, 42)).unwrap();
        let bits = |vd: &VoronoiDiagram| {
            let mut v: Vec<u64> =
                vd.graph.positions.iter().flat_map(|x| [x.x.to_bits(), x.y.to_bits()]).collect();
            v.extend(vd.graph.edges.iter().flat_map(|e| {
                [u64::from(e.tail), u64::from(e.head), e.shift.i as u64, e.shift.j as u64]
            }));
            v
        };
        assert_eq!(bits(&a), bits(&b));
        assert_eq!(a.cells, b.cells);
        let c = periodic_voronoi(&lat, &poisson_points(&lat, 500, 43)).unwrap();
        assert_ne!(bits(&a), bits(&c));
        let h1 = hard_core_points(&lat, 500, 0.7, 9).unwrap();
        let h2 = hard_core_points(&lat, 500, 0.7, 9).unwrap();
        let h3 = hard_core_points(&lat, 500, 0.7, 10).unwrap();
        assert_eq!(h1, h2);
        assert_ne!(h1, h3);
    }

    #[test]
    fn input_outside_the_cell_is_wrapped() {
        let lat = rhombic(1.0);
        let p = poisson_points(&lat, 50, 8);
        let q: Vec<Vec2> = p
            .iter()
            .enumerate()
            .map(|(i, x)| x + lat.shift(Shift::new(i as i32 % 5 - 2, 3 - i as i32 % 7)))
            .collect();
        let a = check(&lat, &p, true);
        let b = check(&lat, &q, true);
        assert_eq!(a.graph.edges.len(), b.graph.edges.len());
        let (sa, sb): (Real, Real) = (a.cell_areas().iter().sum(), b.cell_areas().iter().sum());
        assert!((sa - sb).abs() < 1e-12);
        for (x, y) in a.cell_areas().iter().zip(b.cell_areas()) {
            assert!((x - y).abs() < 1e-12);
        }
    }

    #[test]
    fn hard_core_respects_min_distance() {
        for lat in [square(1.0), rhombic(1.0)] {
            for &(n, f) in &[(10usize, 0.5), (200, 0.7), (1000, 0.75)] {
                let pts = hard_core_points(&lat, n, f, 1).unwrap();
                assert_eq!(pts.len(), n);
                let dmin = f * (lat.area() / n as Real).sqrt();
                for (i, p) in pts.iter().enumerate() {
                    let (u, v) = lat.to_fractional(p);
                    assert!((0.0..1.0 + 1e-12).contains(&u) && (0.0..1.0 + 1e-12).contains(&v));
                    for q in &pts[..i] {
                        assert!(min_image_dist(&lat, p, q) >= dmin);
                    }
                }
            }
        }
        // Fast at N = 1e5.
        let t = Instant::now();
        let pts = hard_core_points(&square(1.0), 100_000, 0.6, 2).unwrap();
        assert_eq!(pts.len(), 100_000);
        eprintln!("hard core 1e5: {:?}", t.elapsed());
    }

    #[test]
    fn errors() {
        let lat = square(1.0);
        assert!(matches!(
            hard_core_points(&lat, 100, 1.2, 0),
            Err(VoronoiError::HardCoreFailed { wanted: 100, .. })
        ));
        assert!(matches!(
            hard_core_points(&lat, 10, -1.0, 0),
            Err(VoronoiError::InvalidParameter { .. })
        ));
        assert!(matches!(periodic_voronoi(&lat, &[]), Err(VoronoiError::TooFewPoints { n: 0 })));
        // A square grid: four cocircular points everywhere.
        let grid: Vec<Vec2> = (0..36)
            .map(|k| Vec2::new(Real::from(k % 6) + 0.5, Real::from(k / 6) + 0.5) / 6.0)
            .collect();
        assert!(matches!(periodic_voronoi(&lat, &grid), Err(VoronoiError::Degenerate { .. })));
        let mut p = poisson_points(&lat, 20, 1);
        p[7] = p[3] + lat.l1;
        assert!(matches!(
            periodic_voronoi(&lat, &p),
            Err(VoronoiError::DuplicatePoint { a: 3, b: 7 })
        ));
        p[7] = Vec2::new(Real::NAN, 0.0);
        assert!(matches!(
            periodic_voronoi(&lat, &p),
            Err(VoronoiError::NonFinitePoint { index: 7 })
        ));
    }
}
