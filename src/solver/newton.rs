//! The KKT Newton iteration (see the module doc of [`crate::solver`]).

use super::linalg::sym_matvec;
use super::{certify, SolveReport, SolverParams, Termination, Workspace};
use crate::energy::{assemble, assemble_into, Assembly, Dofs, Level, Tensions};
use crate::math::Real;
use crate::network::order::{repair_rotations_from, rotation_index, swapped_in};
use crate::network::{tangents_in_order, HalfEdgeId, Network, VertexId};
use std::time::Instant;

/// Armijo constant of the merit line search.
const ARMIJO: Real = 1e-4;
/// Relative slack of the merit comparison: the merit is a sum of `O(edges)` terms, each
/// exact to an ulp, so differences below `~100 eps |merit|` are noise.
const MERIT_NOISE: Real = 100.0 * Real::EPSILON;
/// A full Newton step that fails the merit test is still taken when it cuts the KKT
/// residual to this fraction.
const FILTER_DECREASE: Real = 0.5;
/// Smallest line-search step before giving up.
const MIN_STEP: Real = 1e-12;
/// Curvature test: accept a step when `dz^T (W + delta I) dz > CURVATURE * |dz|^2`.
const CURVATURE: Real = 1e-10;
/// Smallest regularisation when the curvature test fails (units of the tensions over
/// lengths, `W ~ 1`).
const DELTA_MIN: Real = 1e-4;
/// Regularisation from which a failed LDL^T solve falls back to LU.
const LU_DELTA: Real = 1e-2;
/// Growth of the regularisation between attempts.
const DELTA_GROWTH: Real = 8.0;
/// Opening left by the projection of a trial step whose tangents swapped at a vertex:
/// a few hundred ulps of an angle, so that the projected state is on the valid side.
const PROJECTION_GAP: Real = 1e-13;
/// A contact is satisfied when its tangent difference is within this of the target gap
/// (radians; a few hundred ulps).
const CONTACT_TOL: Real = 1e-13;
/// [`CONTACT_TOL`], or for a tangency between arcs with a short chord `l` the round-off of
/// its tangent angles, `FLOOR_FACTOR * eps * X / l` (`X` the box size): measured on the
/// perturbed 8 x 8 lattice at theta = 10 deg, a tangency next to a film held at `2 L_c` =
/// 2e-4 stayed at 4.6e-12 (eps X / l = 9e-12) and was released and taken again for 150
/// iterations.
fn contact_tolerance(net: &Network, c: &Contact) -> Real {
    match c {
        Contact::Tangency { a, b } => {
            let l = net.chord(*a).norm().min(net.chord(*b).norm());
            CONTACT_TOL.max(FLOOR_FACTOR * chord_roundoff(net, l))
        }
        Contact::FilmFloor { .. } => CONTACT_TOL,
    }
}

/// Relative round-off of a chord of length `l`: chords are differences of coordinates of
/// size `X` (the box), known to `eps X`, so `eps X / l` (the error of its direction, and of
/// the force on it per unit tension).
fn chord_roundoff(net: &Network, l: Real) -> Real {
    let x_scale = net.lattice.l1.norm().max(net.lattice.l2.norm());
    Real::EPSILON * x_scale / l
}
/// A contact released `REHOLD_LIMIT` times in one solve is kept at a converged state whose
/// multiplier for it is this small (relative to `E / N`): the energy it would gain by opening
/// is negligible, and opening it only swaps the arcs again. Measured on the perturbed 8 x 8
/// lattice at theta = 10 deg: a tangency with multiplier -2.5e-7 (E / N = 1.8) was released
/// and taken again by the next step's projection for 150 iterations; on the 100-bubble
/// disordered sweep at theta = 0 (report, wet-disordered), two cusp tangencies with
/// multipliers -1.8e-5 (1.03e-5 E / N) were released and taken again every third iteration
/// until the iteration cap, which stopped that sweep at phi = 0.044 (with 1e-4 it reaches
/// 0.137). At theta = 0 the corner arcs are tangent at equilibrium: the multiplier of such a
/// contact is that of a nearly natural tangency, not a force holding arcs apart.
const WEAK_MULTIPLIER: Real = 1e-4;

/// [`SolverParams::crossing_stop`]: the step is cut back to where two sides of a border
/// touch to this fraction of the film stop (`SolverParams::film_stop`, the sweep's `L_c`),
/// well inside the split check's reach (`split_gap_factor` of `L_c`).
const TOUCH_RTOL: Real = 0.1;
/// At most this many halvings locate that touch.
const TOUCH_BISECTIONS: usize = 40;
/// The crossings [`crossed`] looks at.
const CROSSINGS_SEEN: usize = 16;

/// Whether arcs with no vertex in common cross in a state, and which
/// ([`super::validity::crossing_pairs`]).
#[derive(Clone, Copy, Debug, PartialEq)]
enum Crossed {
    None,
    /// Two sides of border `border` cross (the first such pair found).
    Sides {
        border: u32,
        edges: [u32; 2],
    },
    /// Only arcs that are not two sides of one border (the first pair found).
    Other([u32; 2]),
}

/// See [`Crossed`].
fn crossed(net: &Network) -> Crossed {
    let pairs = super::validity::crossing_pairs(net, CROSSINGS_SEEN);
    if pairs.is_empty() {
        return Crossed::None;
    }
    let border_of = |e: u32| {
        let e = crate::network::EdgeId(e);
        [e.half(0), e.half(1)]
            .into_iter()
            .map(|h| net.face(h))
            .find(|f| !net.faces[f.idx()].is_bubble())
    };
    pairs
        .iter()
        .find_map(|&[a, b]| match (border_of(a), border_of(b)) {
            (Some(f), Some(g)) if f == g => Some(Crossed::Sides { border: f.0, edges: [a, b] }),
            _ => None,
        })
        .unwrap_or(Crossed::Other(pairs[0]))
}

/// `z = z0 + t dz`: the point at step length `t` along the Newton direction.
fn along(z: &mut [Real], z0: &[Real], dz: &[Real], t: Real) {
    for ((zi, a), d) in z.iter_mut().zip(z0).zip(dz) {
        *zi = a + t * d;
    }
}

/// A contact's identity across its releases.
fn contact_key(c: &Contact) -> (u32, u32) {
    match c {
        Contact::Tangency { a, b } => (a.0, b.0),
        Contact::FilmFloor { edge, .. } => (u32::MAX, edge.0),
    }
}

/// Release the contacts marked in `open` (counted in `released`): each is dropped with its
/// multiplier (`p[m + k]`) and its pair opened by [`RELEASE_KICK`]: at the contact the energy
/// is nearly flat along the opening mode (an inflection at small theta), so Newton from there
/// is poor.
fn release_contacts(
    net: &mut Network,
    contacts: &mut Vec<Contact>,
    p: &mut Vec<Real>,
    m: usize,
    open: &[bool],
    released: &mut std::collections::BTreeMap<(u32, u32), usize>,
) {
    let mut kept_p = p[..m].to_vec();
    let mut kept = Vec::new();
    for (k, c) in contacts.iter().enumerate() {
        if open[k] {
            *released.entry(contact_key(c)).or_insert(0) += 1;
            c.open(net, RELEASE_KICK);
        } else {
            kept.push(*c);
            kept_p.push(p[m + k]);
        }
    }
    *contacts = kept;
    *p = kept_p;
}

/// Opening given to a released contact, radians.
const RELEASE_KICK: Real = 1e-2;
/// An accepted step shorter than this fraction of the guarded step marks the Newton model as
/// poor.
const BLOCKED_STEP: Real = 0.1;
/// Regularisation after a poor step (units of the tensions over lengths, `W ~ 1`).
const BLOCKED_DELTA: Real = 1e-1;
/// A stalled residual within this factor of the round-off floor estimate ends the solve.
const FLOOR_FACTOR: Real = 10.0;
/// A held film's floor released and re-held this many times in one solve stays held.
const REHOLD_LIMIT: usize = 2;
/// Iterations without halving the residual that count as a stall.
const STALL_WINDOW: usize = 10;
/// Arcs at a vertex closer than this (radians) are held in contact.
const CONTACT_CLOSE: Real = 1e-3;
/// Keep `|alpha|` this far from pi.
const ALPHA_MARGIN: Real = 1e-3;
/// Newton iterations in a row whose step guard allowed no step at all (an arc at its
/// half-angle limit `pi - ALPHA_MARGIN` that every direction pushes further out, or a chord of
/// length zero) end the solve ([`Termination::StepBlocked`]). Such an iteration leaves the
/// state, its contacts and its multipliers as they were; only the regularisation of the next
/// KKT solve moves, and from STALL_WINDOW iterations on each iteration reviews the contacts as
/// a stall. Measured on the report's 100-bubble foam at theta = 0, the step 0.125 -> 0.126:
/// 12 solves (merge trials, local and whole-foam) made 196-1000 such iterations in a row, to
/// their iteration caps (6 whole-foam solves of 1000, 21-26 s each, most of the step's 418 s),
/// and no iteration after such a run ever made a step.
const BLOCKED_ITERATIONS: usize = 2 * STALL_WINDOW;
/// A film that a floor will catch ([`SolverParams::hold_new_films`]) may shrink in one step
/// to this fraction of `film_stop` (below it, so that the film is held at once).
const BLOCK_FRACTION: Real = 0.5;

fn max_abs(v: &[Real]) -> Real {
    v.iter().fold(0.0, |m, x| m.max(x.abs()))
}

/// KKT lower triplets for `W + delta I` and `J` (`nc` rows), in a fixed order: the pattern
/// depends only on the topology and the active contacts.
pub fn kkt_triplets(
    hess: &[(usize, usize, Real)],
    jac: &[(usize, usize, Real)],
    n: usize,
    nc: usize,
    delta: Real,
) -> Vec<(usize, usize, Real)> {
    let mut t = Vec::new();
    kkt_triplets_into(&mut t, hess, jac, n, nc, delta);
    t
}

/// [`kkt_triplets`] written into `t` (cleared first), whose storage is reused: the Newton
/// loop's KKT triplets are tens of MB at 1500 wet bubbles, and a fresh allocation of that
/// size is mapped anew and page-faulted in at every iteration (see [`minimise_with`]).
pub fn kkt_triplets_into(
    t: &mut Vec<(usize, usize, Real)>,
    hess: &[(usize, usize, Real)],
    jac: &[(usize, usize, Real)],
    n: usize,
    nc: usize,
    delta: Real,
) {
    t.clear();
    t.reserve(hess.len() + jac.len() + n + nc);
    t.extend_from_slice(hess);
    for i in 0..n {
        t.push((i, i, delta));
    }
    for &(r, c, v) in jac {
        t.push((n + r, c, v));
    }
    for r in 0..nc {
        t.push((n + r, n + r, 0.0));
    }
}

/// Least-squares multipliers `p = argmin |grad E - J^T p|` of the `rows` constraint rows
/// `jac` over `n` unknowns: the normal equations `(J J^T) p = J grad E`, sparse and small
/// (one row per bubble or contact, coupling neighbours).
fn initial_multipliers(
    grad: &[Real],
    jac: &[(usize, usize, Real)],
    rows: usize,
    n: usize,
    normal: &mut super::linalg::NormalSolver,
) -> Result<Vec<Real>, String> {
    if rows == 0 {
        return Ok(Vec::new());
    }
    let mut jg = vec![0.0; rows];
    for &(r, c, v) in jac {
        jg[r] += v * grad[c];
    }
    normal.solve(rows, n, jac, &jg).map_err(|e| e.to_string())
}

/// Largest `t` in `(0, 1]` such that the chord `c + s dc`, `s` in `[0, t]`, neither shrinks
/// below `(1 - kappa) |c|` nor turns by more than `atan(kappa)` from `c` (`kappa` is
/// `max_chord_change`). A chord may grow by any factor: a film born a few `L_c` long grows
/// by ~1000 towards equilibrium, and a bound on `|dc| / |c|` (the earlier guard) held the
/// whole foam's step to its size while it did, ten iterations per T1 (measured on a
/// 1500-bubble Poisson foam: 376 iterations, 267 of them with `t < 0.01`; 132 with this
/// guard). The shrink and turn bounds are those of `t |dc| <= kappa |c|` for a step along
/// `-c` and across `c`.
fn chord_limit(c: &nalgebra::Vector2<Real>, dc: &nalgebra::Vector2<Real>, kappa: Real) -> Real {
    let l = c.norm();
    let dd = dc.norm_squared();
    if dd == 0.0 {
        return 1.0;
    }
    if l == 0.0 {
        return 0.0;
    }
    let q = (1.0 - (1.0 - kappa).powi(2)) * l * l;
    shrink_root(c.dot(dc), dd, q).min(turn_limit(c, dc, kappa))
}

/// [`chord_limit`] for a film that a floor catches below `floor`: the shrink bound is replaced
/// by the first `s` at which `|c + s dc|` reaches `floor` (none if the step passes above it;
/// the turn bound stays). A film already at or below `floor` keeps [`chord_limit`].
fn blocked_limit(
    c: &nalgebra::Vector2<Real>,
    dc: &nalgebra::Vector2<Real>,
    kappa: Real,
    floor: Real,
) -> Real {
    let l = c.norm();
    let dd = dc.norm_squared();
    if l <= floor || dd == 0.0 {
        return chord_limit(c, dc, kappa);
    }
    shrink_root(c.dot(dc), dd, l * l - floor * floor).min(turn_limit(c, dc, kappa))
}

/// Smallest positive root of `|c + s dc|^2 = |c|^2 - q` (`q > 0`; `cd = c . dc`,
/// `dd = |dc|^2`), or 1 if the chord never shrinks that far.
fn shrink_root(cd: Real, dd: Real, q: Real) -> Real {
    if cd >= 0.0 {
        return 1.0;
    }
    let disc = cd * cd - dd * q;
    if disc < 0.0 {
        return 1.0;
    }
    // Root -(cd + sqrt(disc)) / dd, written stably as q / (-cd + sqrt(disc)).
    (q / (-cd + disc.sqrt())).min(1.0)
}

/// Largest `s` for which the chord `c + s dc` has turned by at most `atan(kappa)` from `c`
/// (the polar angle of `c + s dc` is monotone in `s`), or 1.
fn turn_limit(c: &nalgebra::Vector2<Real>, dc: &nalgebra::Vector2<Real>, kappa: Real) -> Real {
    let l = c.norm();
    let a = c.dot(dc) / l;
    let b = (c.x * dc.y - c.y * dc.x).abs() / l;
    let (sin, cos) = (kappa / (1.0 + kappa * kappa).sqrt(), 1.0 / (1.0 + kappa * kappa).sqrt());
    let den = b * cos - a * sin;
    if den > 0.0 {
        (sin * l / den).min(1.0)
    } else {
        1.0
    }
}

/// The change of edge `e`'s chord under the step `dz` (held vertices do not move).
fn chord_step(net: &Network, dofs: &Dofs, e: usize, dz: &[Real]) -> nalgebra::Vector2<Real> {
    let d = |[x, y]: [Option<usize>; 2]| {
        nalgebra::Vector2::new(x.map_or(0.0, |i| dz[i]), y.map_or(0.0, |i| dz[i]))
    };
    let ed = &net.edges[e];
    d(dofs.vertex[ed.head.idx()]) - d(dofs.vertex[ed.tail.idx()])
}

/// The edges of `edges` shorter than `shorter_than` that the full step `dz` shrinks to a
/// chord below `below` and whose chord limits the step below [`super::COLLAPSE_STEP`],
/// shortest first: films on their way out (`collapse_stop`, `film_stop`) or border sides
/// (`side_collapse_stop`, any length).
fn collapsing(
    net: &Network,
    dofs: &Dofs,
    edges: &[u32],
    dz: &[Real],
    shorter_than: Real,
    below: Real,
    kappa: Real,
) -> Vec<u32> {
    let mut out: Vec<(u32, Real)> = Vec::new();
    for &e in edges {
        let c = net.edge_chord(crate::network::EdgeId(e));
        let l = c.norm();
        if l >= shorter_than {
            continue;
        }
        let dc = chord_step(net, dofs, e as usize, dz);
        let Some(closest) = closest_chord(&c, &dc) else { continue };
        if closest < below && chord_limit(&c, &dc, kappa) < super::COLLAPSE_STEP {
            out.push((e, l));
        }
    }
    out.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
    out.into_iter().map(|(e, _)| e).collect()
}

/// The shortest chord `|c + s dc|` over `s` in `[0, 1]` when the step `dc` shrinks `c`
/// (`None` if it does not).
fn closest_chord(c: &nalgebra::Vector2<Real>, dc: &nalgebra::Vector2<Real>) -> Option<Real> {
    let (cd, dd) = (c.dot(dc), dc.norm_squared());
    (cd < 0.0 && dd != 0.0).then(|| (c + dc * (-cd / dd).min(1.0)).norm())
}

/// A film that falls below `film_stop` is held at `length` from now on (a floor, see
/// [`SolverParams::hold_new_films`]): listed in `holds`, marked in `is_held` and reported.
fn hold_new(
    e: u32,
    length: Real,
    holds: &mut Vec<(u32, Real)>,
    is_held: &mut [bool],
    new_holds: &mut Vec<u32>,
) {
    holds.push((e, length));
    is_held[e as usize] = true;
    new_holds.push(e);
}

/// Largest step fraction in `[0, 1]` that keeps every chord from collapsing or turning too
/// far ([`chord_limit`]) and every half-angle inside `(-pi, pi)`, and the edge that allows no
/// step at all when it is 0 (the first found).
///
/// Films held at a floor (`floored`, by edge) are exempt from the chord limit: the floor
/// keeps them from collapsing, and a held film of length ~ `L_c` turning under a foam-scale
/// step would otherwise hold every step to ~ `L_c` (measured on disordered sweeps: steps of
/// 1e-3).
fn step_guard(
    net: &Network,
    dofs: &Dofs,
    z: &[Real],
    dz: &[Real],
    params: &SolverParams,
    floored: &[bool],
    may_hold: &[bool],
) -> (Real, Option<u32>) {
    let mut t: Real = 1.0;
    // Films that fall below `film_stop` are held by a floor (`hold_new_films`): such a film may
    // shrink to `BLOCK_FRACTION * film_stop` in one step (the floor then takes it), where the
    // shrink bound would halve it once per iteration.
    let block = (params.hold_new_films > 0.0 && params.film_stop > 0.0)
        .then_some(BLOCK_FRACTION * params.film_stop);
    let kappa = params.max_chord_change;
    // (A held edge neither moves nor bends: only the moving ones limit the step.)
    for e in dofs.moving_edges() {
        let (held, dof) = (floored[e], dofs.edge[e]);
        if !held {
            let c = net.edge_chord(crate::network::EdgeId(e as u32));
            let dc = chord_step(net, dofs, e, dz);
            let limit = match block {
                Some(floor) if may_hold[e] => blocked_limit(&c, &dc, kappa, floor),
                _ => chord_limit(&c, &dc, kappa),
            };
            t = t.min(limit);
        }
        if let Some(i) = dof {
            let da = dz[i].abs();
            if da > params.max_alpha_step {
                t = t.min(params.max_alpha_step / da);
            }
            let lim = std::f64::consts::PI - ALPHA_MARGIN;
            let a_new = z[i] + t * dz[i];
            if a_new.abs() > lim {
                // Largest t with |z + t dz| <= lim.
                let room = lim - z[i].abs().min(lim);
                t = t.min(room / da.max(Real::MIN_POSITIVE));
            }
        }
        if t <= 0.0 {
            // (Every limit is at least 0: no later edge changes it.)
            return (t, Some(e as u32));
        }
    }
    (t, None)
}

/// An active inequality held as an equality while its multiplier says it pushes:
///
/// * `Tangency`: the tangent of outgoing half-edge `a` minus that of `b` (its clockwise
///   neighbour) stays at [`PROJECTION_GAP`], so that two arcs at a vertex do not swap.
///   Activated when a trial step had to be projected (the solution lies on the boundary of
///   the valid set, as at theta = 0 where PB sides leave a corner tangentially).
/// * `FilmFloor`: the chord of film `edge` stays at `length` (a film held at the critical
///   scale where neither it nor the merged border has an equilibrium: two borders touching
///   at a point; see [`crate::sweep::solve_with_events`]). Asked for by
///   [`SolverParams::hold_films`].
///
/// Both are released when their multiplier turns negative.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Contact {
    Tangency { a: HalfEdgeId, b: HalfEdgeId },
    FilmFloor { edge: crate::network::EdgeId, length: Real },
}

/// Push the gradient of a function of the chord of half-edge `o` (`x_target + shift -
/// x_origin`) whose derivative by the chord is `g`: `-g` on the origin's free coordinates,
/// `+g` on the target's, as `(dof, value)` entries.
fn push_chord_gradient(
    net: &Network,
    dofs: &Dofs,
    o: HalfEdgeId,
    g: nalgebra::Vector2<Real>,
    out: &mut Vec<(usize, Real)>,
) {
    for (v, s) in [(net.origin(o), -1.0), (net.target(o), 1.0)] {
        for (i, gi) in dofs.vertex[v.idx()].into_iter().zip([g.x, g.y]) {
            if let Some(i) = i {
                out.push((i, s * gi));
            }
        }
    }
}

/// Gradient of the tangent angle of outgoing half-edge `o`, as `(dof, value)` entries.
fn tangent_gradient(
    net: &Network,
    dofs: &Dofs,
    o: HalfEdgeId,
    sign: Real,
    out: &mut Vec<(usize, Real)>,
) {
    let c = net.chord(o);
    let l2 = c.norm_squared();
    // d atan2(c) / dc = (-c_y, c_x) / |c|^2; c = x_target + shift - x_origin.
    let g = nalgebra::Vector2::new(-c.y, c.x) / l2;
    push_chord_gradient(net, dofs, o, sign * g, out);
    let da = if o.dir() == 0 { 1.0 } else { -1.0 };
    if let Some(i) = dofs.edge[o.edge().idx()] {
        out.push((i, sign * da));
    }
}

/// Add `scale * H` on the chord `c = x_b - x_a` of half-edge `o`'s two vertices, where `H`
/// is a 2 x 2 Hessian of a function of the chord: blocks `(a,a) = (b,b) = H`, `(a,b) = -H`
/// (lower triplets).
fn add_chord_hessian(
    net: &Network,
    dofs: &Dofs,
    o: HalfEdgeId,
    h: &[[Real; 2]; 2],
    scale: Real,
    out: &mut Vec<(usize, usize, Real)>,
) {
    let (a, b) = (net.origin(o), net.target(o));
    let (va, vb) = (dofs.vertex[a.idx()], dofs.vertex[b.idx()]);
    // (`same`: the block lies on the diagonal block of one vertex.)
    let blocks = [(va, va, 1.0, true), (vb, vb, 1.0, true), (vb, va, -1.0, a == b)];
    for (bi, bj, sgn, same) in blocks {
        for (di, row) in h.iter().enumerate() {
            for (dj, hv) in row.iter().enumerate() {
                let (Some(i), Some(j)) = (bi[di], bj[dj]) else {
                    continue;
                };
                let v = scale * sgn * hv;
                if same && sgn < 0.0 {
                    // An arc from a vertex to its own image: both cross blocks land on the
                    // diagonal block.
                    if i >= j {
                        out.push((i, j, 2.0 * v));
                    }
                } else if same {
                    if i >= j {
                        out.push((i, j, v));
                    }
                } else if i >= j {
                    out.push((i, j, v));
                } else {
                    out.push((j, i, v));
                }
            }
        }
    }
}

impl Contact {
    /// Tangency: `t_a - t_b - gap`, wrapped to `(-pi, pi]`; film floor: `|chord| - length`.
    fn value(&self, net: &Network) -> Real {
        match *self {
            Contact::Tangency { a, b } => {
                let d = net.tangent_angle(a) - net.tangent_angle(b);
                let two_pi = std::f64::consts::TAU;
                let w = (d + std::f64::consts::PI).rem_euclid(two_pi) - std::f64::consts::PI;
                w - PROJECTION_GAP
            }
            Contact::FilmFloor { edge, length } => net.edge_chord(edge).norm() - length,
        }
    }
    /// Turn the two tangents apart by `angle` in all (half each way); a film floor is
    /// released as it is.
    fn open(&self, net: &mut Network, angle: Real) {
        if let Contact::Tangency { a, b } = *self {
            for (o, d) in [(a, 0.5 * angle), (b, -0.5 * angle)] {
                let e = &mut net.edges[o.edge().idx()];
                e.alpha += if o.dir() == 0 { d } else { -d };
            }
        }
    }

    /// Add `scale * hess(c)` (lower triplets) for this contact.
    fn add_hessian(
        &self,
        net: &Network,
        dofs: &Dofs,
        scale: Real,
        out: &mut Vec<(usize, usize, Real)>,
    ) {
        match *self {
            Contact::Tangency { a, b } => {
                for (o, sign) in [(a, 1.0), (b, -1.0)] {
                    let c = net.chord(o);
                    let r4 = c.norm_squared().powi(2);
                    // Hessian of atan2(c_y, c_x) in c: [[2xy, y^2 - x^2], [y^2 - x^2, -2xy]] / r^4.
                    let (x, y) = (c.x, c.y);
                    let h = [
                        [2.0 * x * y / r4, (y * y - x * x) / r4],
                        [(y * y - x * x) / r4, -2.0 * x * y / r4],
                    ];
                    add_chord_hessian(net, dofs, o, &h, scale * sign, out);
                }
            }
            Contact::FilmFloor { edge, .. } => {
                // Hessian of |c|: (I - u u^T) / |c|.
                let c = net.edge_chord(edge);
                let l = c.norm();
                let u = c / l;
                let h = [
                    [(1.0 - u.x * u.x) / l, -u.x * u.y / l],
                    [-u.x * u.y / l, (1.0 - u.y * u.y) / l],
                ];
                add_chord_hessian(net, dofs, edge.half(0), &h, scale, out);
            }
        }
    }

    fn gradient(&self, net: &Network, dofs: &Dofs) -> Vec<(usize, Real)> {
        let mut g = Vec::with_capacity(10);
        match *self {
            Contact::Tangency { a, b } => {
                tangent_gradient(net, dofs, a, 1.0, &mut g);
                tangent_gradient(net, dofs, b, -1.0, &mut g);
            }
            Contact::FilmFloor { edge, .. } => {
                let h = edge.half(0);
                let c = net.chord(h);
                push_chord_gradient(net, dofs, h, c / c.norm(), &mut g);
            }
        }
        g
    }

    /// Whether the contact involves an unknown of this solve (a local solve holds part of
    /// the foam; a contact between held arcs would be an empty row of the KKT matrix).
    fn moves(&self, net: &Network, dofs: &Dofs) -> bool {
        !self.gradient(net, dofs).is_empty()
    }
}

/// The swapped pair at a vertex (consecutive clockwise half-edges with the second just
/// counter-clockwise of the first), if any.
fn swapped_pair(net: &Network, rot: &[HalfEdgeId]) -> Option<Contact> {
    net.with_tangents(rot, |t| {
        if tangents_in_order(t) {
            return None;
        }
        let i = swapped_in(t).0;
        Some(Contact::Tangency { a: rot[i], b: rot[(i + 1) % rot.len()] })
    })
}

/// Turn the arcs swapped at the vertices of `rotations` back onto the valid side, a
/// [`PROJECTION_GAP`] apart ([`repair_rotations_from`]); returns the pairs that were swapped, to
/// be held in contact.
/// `out_of_order`: the indices of the rotations out of order (ascending, as
/// [`out_of_order`] gives them). Also returns the rotations that may be out of order after
/// it (the rest are in order). `rotation_of` is [`rotation_index`]`(net, rotations)`.
fn project_swapped(
    net: &mut Network,
    rotations: &[Vec<HalfEdgeId>],
    rotation_of: &[u32],
    out_of_order: &[usize],
) -> (Vec<Contact>, Vec<usize>) {
    let swapped: Vec<Contact> =
        out_of_order.iter().filter_map(|&i| swapped_pair(net, &rotations[i])).collect();
    if swapped.is_empty() {
        return (swapped, out_of_order.to_vec());
    }
    // (Only the swapped rotations can be out of order: the repair starts from them.)
    let (_, looked) =
        repair_rotations_from(net, rotations, rotation_of, out_of_order, PROJECTION_GAP);
    (swapped, looked)
}

/// The indices of `rotations` (among `among`, or all) whose tangents are out of order.
fn out_of_order(
    net: &Network,
    rotations: &[Vec<HalfEdgeId>],
    among: Option<&[usize]>,
) -> Vec<usize> {
    let ok = |i: usize| net.vertex_order_ok(&rotations[i]);
    match among {
        Some(a) => a.iter().copied().filter(|&i| !ok(i)).collect(),
        None => (0..rotations.len()).filter(|&i| !ok(i)).collect(),
    }
}

/// The consecutive pair at a vertex whose clockwise tangent gap is below [`CONTACT_CLOSE`]
/// (but still in order), if any.
fn closing_pair(net: &Network, rot: &[HalfEdgeId]) -> Option<Contact> {
    net.with_tangents(rot, |t| {
        if !tangents_in_order(t) {
            return None;
        }
        let k = rot.len();
        (0..k)
            .map(|i| (i, (t[i] - t[(i + 1) % k]).rem_euclid(std::f64::consts::TAU)))
            .filter(|&(_, g)| g < CONTACT_CLOSE)
            .min_by(|x, y| x.1.total_cmp(&y.1))
            .map(|(i, _)| Contact::Tangency { a: rot[i], b: rot[(i + 1) % k] })
    })
}

/// Constraint values and Jacobian of areas and active contacts.
#[derive(Default)]
struct Constraints {
    /// `A_i - A_i^0` then contact values.
    viol: Vec<Real>,
    /// Triplets `(row, col, value)`: the area rows then the contact rows.
    jac: Vec<(usize, usize, Real)>,
}

/// Storage that [`minimise_with`] reuses from one Newton iteration and one solve to the next
/// (in [`Workspace`]): the assembly, the constraints, `W` with the contacts' terms and the
/// KKT triplets. Each is cleared before it is filled, so it holds no numbers of a solution,
/// and a solve gives the same result bit for bit with a used workspace as with a fresh one.
/// At 1500 wet bubbles each is several MB (up to about 20 MB at theta = 0, with its 9000
/// held corners); freshly allocated above glibc's mmap threshold (4 MB, set at `wetfoam`'s
/// start-up) each was mapped anew and faulted in page by page at every iteration. Measured
/// on the 1500-bubble theta = 0 foam (its state at 0.010 solved at 0.0102 with its events:
/// 115 whole-foam and 203 local Newton iterations, the same row bit for bit): 1.71 million
/// page faults and 4.5-5.4 s of system time before, 0.64 million and 2.0 s with this
/// storage (the CPU time in all, 22.4-27.4 s before and 22.9-23.4 s after, one run after
/// another beside other runs, is too noisy to tell more), peak memory 152 MB against
/// 161 MB; the whole step 0.010 -> 0.011 of that sweep, the two run side by side (sharing
/// the machine with a third run): 348 s of CPU (20 s system) against 411 s (74 s), the same
/// row. Most of the faults left are the AMD analyses' own (a new contact set is a new KKT
/// pattern: 177 analyses in that solve). At a finite angle (3.62 deg, 1500 bubbles, the step
/// 0.213 -> 0.214) the faults went from 169 000 to 67 000 and the peak from 121 to 109 MB, the
/// time the same within the noise (10.4-10.6 s against 10.1-11.2 s).
#[derive(Default)]
pub struct Scratch {
    assembly: Assembly,
    cons: Constraints,
    with_contacts: Vec<(usize, usize, Real)>,
    kkt: Vec<(usize, usize, Real)>,
}

fn constraints(
    net: &Network,
    dofs: &Dofs,
    asm: &Assembly,
    targets: &[Real],
    contacts: &[Contact],
) -> Constraints {
    constraints_into(Constraints::default(), net, dofs, asm, targets, contacts)
}

/// [`constraints`] into the storage of `old` (whose contents are dropped; see [`Scratch`]).
fn constraints_into(
    old: Constraints,
    net: &Network,
    dofs: &Dofs,
    asm: &Assembly,
    targets: &[Real],
    contacts: &[Contact],
) -> Constraints {
    let m = dofs.m();
    let Constraints { mut viol, mut jac } = old;
    viol.clear();
    viol.extend(asm.areas.iter().zip(targets).map(|(a, t)| a - t));
    jac.clear();
    jac.extend_from_slice(&asm.jac);
    for (k, c) in contacts.iter().enumerate() {
        viol.push(c.value(net));
        for (i, v) in c.gradient(net, dofs) {
            jac.push((m + k, i, v));
        }
    }
    Constraints { viol, jac }
}

/// `grad E - J^T p`.
fn residual(grad: &[Real], jac: &[(usize, usize, Real)], p: &[Real]) -> Vec<Real> {
    let mut r = grad.to_vec();
    for &(i, j, v) in jac {
        r[j] -= p[i] * v;
    }
    r
}

/// Minimise the energy of `net` at fixed bubble areas, in place. The final state is left in
/// `net` whatever the outcome; the report says how it ended.
pub fn minimise(net: &mut Network, tensions: &Tensions, params: &SolverParams) -> SolveReport {
    minimise_with(net, tensions, params, &mut Workspace::default())
}

/// [`minimise`] with a [`Workspace`] kept by the caller across solves (same result).
pub fn minimise_with(
    net: &mut Network,
    tensions: &Tensions,
    params: &SolverParams,
    workspace: &mut Workspace,
) -> SolveReport {
    let start = Instant::now();
    // (A mask that frees every vertex is the whole foam, with its translation gauge.)
    let local = params
        .free_vertices
        .as_deref()
        .filter(|f| f.len() == net.n_vertices() && !f.iter().all(|&x| x));
    let dofs = match local {
        Some(free) => Dofs::new_local(net, tensions, free),
        None => Dofs::new(net, tensions, VertexId(0)),
    };
    let targets = dofs.targets.clone();
    let n = dofs.n;
    let m = dofs.m();
    // The force scale E / N counts every bubble, also in a local solve.
    let nb = if local.is_some() { net.n_bubbles() } else { m }.max(1) as Real;
    let trace = std::env::var_os("WETFOAM_TRACE").is_some();
    // Rotation order at every vertex: a step may not swap the arcs at a vertex (they would
    // cross next to it), the local half of the validity check, cheap enough for every trial.
    // (Only where an arc can move: the order of held arcs cannot change.)
    let outgoing = net.outgoing();
    let rotations: Vec<Vec<HalfEdgeId>> = outgoing
        .iter()
        .filter(|l| l.len() >= 3 && l.iter().any(|h| dofs.edge[h.edge().idx()].is_some()))
        .map(|l| net.rotation(l[0]))
        .collect();
    // Which rotation each half-edge is in, for the projections (the topology is fixed in a
    // solve).
    let rotation_of = rotation_index(net, &rotations);
    // At theta = 0 (`2 gamma = 2 gamma_f`) a start with arcs swapped at a vertex is first
    // projected onto the valid side, those pairs held in contact. There a border's sides
    // leave its corners tangentially, and a merge joins tangent arcs: its border starts with
    // swapped pairs (4 in the first merge of the report's 100-bubble foam). Left swapped,
    // every trial step was projected, and the projection turned those pairs back too, a jump
    // the size of their swap at any step length: the line search failed (steps of 1e-12),
    // and the merge was undone and its film held. (At theta > 0 the corners open at 2 theta,
    // and a swapped start is left to the solve as before: measured at 6.26 deg, projecting
    // it there too moved the 100-bubble sweep to another path, E/N 1.759011 against 1.756648
    // at 0.03.)
    let start_contacts = if tensions.zero_contact_angle() {
        project_swapped(net, &rotations, &rotation_of, &out_of_order(net, &rotations, None)).0
    } else {
        vec![]
    };
    if trace && !start_contacts.is_empty() {
        eprintln!("start: {} swapped pairs projected and held", start_contacts.len());
    }
    // (A start with crossing arcs is not checked: every step from it would be refused.)
    let check_crossings = params.crossing_stop && crossed(net) == Crossed::None;
    let mut z = dofs.gather(net);
    let mut report = SolveReport::start();
    let asm0 = assemble(net, &dofs, Level::Gradient, None);
    let solver = if local.is_some() { &mut workspace.local_kkt } else { &mut workspace.kkt };
    let mut mu: Real = 0.0;
    let mut delta_prev: Real = 0.0;
    let mut delta_floor: Real = 0.0;
    let mut poor_steps: usize = 0;
    let mut inverted = out_of_order(net, &rotations, None).len();
    // The borders that can move (all of them but in a local solve).
    let borders: Vec<crate::network::FaceId> = {
        let moves = dofs.moving_faces(net);
        (0..net.faces.len())
            .filter(|&f| moves[f] && !net.faces[f].is_bubble())
            .map(|f| crate::network::FaceId(f as u32))
            .collect()
    };
    // The films and the border sides that can move (all of them but in a local solve).
    let (films, sides): (Vec<u32>, Vec<u32>) = dofs
        .moving_edges()
        .map(|e| e as u32)
        .partition(|&e| net.edge_kind(crate::network::EdgeId(e)) == crate::network::EdgeKind::Film);
    // `may_hold[e]`: film `e` is held by a floor when it falls below `film_stop`
    // (`hold_new_films`, restricted by `hold_new_only`).
    let mut may_hold = vec![false; net.n_edges()];
    match &params.hold_new_only {
        None => films.iter().for_each(|&e| may_hold[e as usize] = true),
        Some(only) => only.iter().for_each(|&e| {
            if let Some(m) = may_hold.get_mut(e as usize) {
                *m = net.edge_kind(crate::network::EdgeId(e)) == crate::network::EdgeKind::Film;
            }
        }),
    }
    // The held films this solve can move (a local solve's films with both ends held have no
    // unknown: their floors would be empty rows of a singular KKT matrix, measured on 1500
    // bubbles, theta = 6.26 deg, as 170 such floors re-held after a merge's first local
    // iteration, an LU fallback at every iteration and a failed line search).
    let mut holds: Vec<(u32, Real)> = params
        .hold_films
        .iter()
        .copied()
        .filter(|&(e, _)| dofs.edge.get(e as usize).is_some_and(|d| d.is_some()))
        .collect();
    let mut contacts: Vec<Contact> = holds
        .iter()
        .map(|&(edge, length)| Contact::FilmFloor { edge: crate::network::EdgeId(edge), length })
        .chain(start_contacts.iter().copied().filter(|c| c.moves(net, &dofs)))
        .collect();
    // The pressures and the floors' multipliers from one least squares: the floors' curvature
    // terms enter the first Newton matrix with them. Started at zero, each solve of a foam
    // with held films spent its first iterations rebuilding them: measured on 1500 bubbles
    // (theta = 6.26 deg, four steps at 0.035 and 0.052, events at the step's end), 2153
    // whole-foam Newton iterations without this and 1718 with it. (The pressures alone, the
    // floors at zero, when that fails.)
    let with_floors = (!contacts.is_empty())
        .then(|| {
            let cons = constraints(net, &dofs, &asm0, &targets, &contacts);
            let rows = cons.viol.len();
            let mut fresh = super::linalg::NormalSolver::default();
            initial_multipliers(&asm0.grad, &cons.jac, rows, n, &mut fresh).ok()
        })
        .flatten()
        .filter(|q| q.iter().all(|v| v.is_finite()));
    let mut p = match with_floors {
        Some(q) => q,
        None => {
            // A local solve's normal equations are those of its free bubbles: a fresh solver.
            let mut fresh = super::linalg::NormalSolver::default();
            let normal = if local.is_some() { &mut fresh } else { &mut workspace.normal };
            match initial_multipliers(&asm0.grad, &asm0.jac, m, n, normal) {
                Ok(mut p) => {
                    p.resize(m + contacts.len(), 0.0);
                    p
                }
                Err(message) => {
                    report.termination = Termination::LinearSolveFailed { message };
                    report.wall_time_s = start.elapsed().as_secs_f64();
                    return report;
                }
            }
        }
    };
    let mut last_release = 0usize;
    // The last iteration at which the set of contacts changed.
    let mut last_change = 0usize;
    // The iteration from which every step had length zero, and the edge that blocked the first
    // of them ([`BLOCKED_ITERATIONS`]).
    let mut blocked_since: Option<(usize, u32)> = None;
    let mut reheld: std::collections::BTreeMap<u32, usize> = Default::default();
    // How often each contact was released in this solve (see WEAK_MULTIPLIER).
    let mut released: std::collections::BTreeMap<(u32, u32), usize> = Default::default();
    // `is_held[e]`: film `e` is in `holds` (exempt from the film stop).
    let mut is_held = vec![false; net.n_edges()];
    for &(e, _) in &holds {
        if let Some(h) = is_held.get_mut(e as usize) {
            *h = true;
        }
    }
    // The iterations' large arrays keep their storage from one iteration and one solve to the
    // next (`workspace.scratch`, see [`Scratch`]).
    let Scratch { assembly, mut cons, mut with_contacts, mut kkt } =
        std::mem::take(&mut workspace.scratch);
    let mut asm = assemble_into(assembly, net, &dofs, Level::Hessian, Some(&p[..m]));
    // The Hessian-level assembly again, after the state or the pressures changed.
    let reassemble = |asm: &mut Assembly, net: &Network, p: &[Real]| {
        *asm = assemble_into(std::mem::take(asm), net, &dofs, Level::Hessian, Some(&p[..m]));
    };
    loop {
        // Hold arcs that are about to touch at a vertex (a border corner closing into a cusp
        // at theta = 0): their opening mode is degenerate there. (`keys`: those of
        // `contacts`, for the test of membership; searching `contacts` itself for each
        // closing corner took 16 % of a 1500-bubble sweep at theta = 0, 8863 contacts held.)
        let mut keys: std::collections::HashSet<(u32, u32)> =
            contacts.iter().map(contact_key).collect();
        for rot in &rotations {
            if dofs.vertex[net.origin(rot[0]).idx()][0].is_none() && local.is_some() {
                // A held vertex of a local solve: its arcs' tangents barely move (only
                // through the half-angles of edges with a free far end), and a contact
                // there is nearly dependent on its neighbours' (measured: a singular KKT
                // matrix and a failed line search on the perturbed 8 x 8 lattice).
                continue;
            }
            if let Some(c) = closing_pair(net, rot) {
                // (`c` is a tangency, and no film floor's key is a tangency's.)
                if !keys.contains(&contact_key(&c)) && c.moves(net, &dofs) {
                    keys.insert(contact_key(&c));
                    contacts.push(c);
                    p.push(0.0);
                    last_change = report.iterations;
                }
            }
        }
        // A changed set of contacts changes the KKT pattern: the solver redoes its analysis.
        cons = constraints_into(std::mem::take(&mut cons), net, &dofs, &asm, &targets, &contacts);
        let nc = cons.viol.len();
        let r = residual(&asm.grad, &cons.jac, &p);
        report.energy = asm.energy;
        report.max_force_residual = max_abs(&r);
        report.max_area_error = asm
            .areas
            .iter()
            .zip(&targets)
            .fold(0.0, |acc, (a, t)| acc.max((a - t).abs() / t.abs()));
        report.pressures = p[..m].to_vec();
        report.active_contacts = contacts.len();
        report.history.push(report.max_force_residual);
        if !asm.energy.is_finite() || !report.max_force_residual.is_finite() {
            report.termination = Termination::NonFinite;
            break;
        }
        let force_tol = params.tolerance * asm.energy.abs() / nb;
        let contact_ok =
            cons.viol[m..].iter().zip(&contacts).all(|(v, c)| v.abs() <= contact_tolerance(net, c));
        let converged_on_set = report.max_force_residual <= force_tol
            && report.max_area_error <= params.area_tolerance
            && contact_ok;
        // A stall (no halving of the residual in STALL_WINDOW iterations) with contacts held
        // is also a reason to review them.
        let h = &report.history;
        let stalled = params.stall_review
            && !contacts.is_empty()
            && report.iterations >= last_release + STALL_WINDOW
            && h.len() > STALL_WINDOW
            && h[h.len() - 1] > 0.5 * h[h.len() - 1 - STALL_WINDOW];
        if converged_on_set || stalled {
            // Release contacts whose multiplier says the arcs want to open, and go on if any
            // was released.
            let keep: Vec<bool> = p[m..]
                .iter()
                .zip(&contacts)
                .map(|(&l, c)| {
                    l >= -force_tol
                        || matches!(c, Contact::FilmFloor { edge, .. }
                            if reheld.get(&edge.0).is_some_and(|&n| n >= REHOLD_LIMIT))
                        || (converged_on_set
                            && l >= -WEAK_MULTIPLIER * asm.energy.abs() / nb
                            && released.get(&contact_key(c)).is_some_and(|&n| n >= REHOLD_LIMIT))
                })
                .collect();
            if keep.iter().all(|k| *k) {
                if converged_on_set {
                    report.termination = Termination::Converged;
                    break;
                }
            } else {
                last_release = report.iterations;
                last_change = report.iterations;
                let open: Vec<bool> = keep.iter().map(|k| !k).collect();
                release_contacts(net, &mut contacts, &mut p, m, &open, &mut released);
                z = dofs.gather(net);
                reassemble(&mut asm, net, &p);
                continue;
            }
        }
        // Round-off floor: chords are differences of coordinates of size X, so the force on a
        // chord of length l is known to ~ eps X / l times the tensions.
        // (Only over iterations on one set of contacts: a released or new contact restarts the
        // residual's history, measured on the perturbed 8 x 8 lattice at theta = 10 deg, where a
        // re-held floor two iterations before convergence read as a stall.)
        let h = &report.history;
        if h.len() > STALL_WINDOW
            && report.iterations >= last_change + STALL_WINDOW
            && report.max_force_residual > 0.5 * h[h.len() - 1 - STALL_WINDOW]
        {
            let t_max = dofs.tension.iter().fold(0.0, |a: Real, t| a.max(*t));
            let floor = chord_roundoff(net, net.shortest_chord()) * t_max;
            if report.max_force_residual <= FLOOR_FACTOR * floor {
                report.termination =
                    Termination::RoundOffFloor { residual: report.max_force_residual, floor };
                break;
            }
        }
        if let Some((since, edge)) = blocked_since {
            // (Counted from the last change of the contacts, which changes the problem.)
            if report.iterations >= since.max(last_change) + BLOCKED_ITERATIONS {
                report.termination = Termination::StepBlocked { edge };
                break;
            }
        }
        if report.iterations >= params.max_iterations {
            report.termination = Termination::MaxIterations;
            break;
        }
        report.iterations += 1;
        // Newton step with inertia control by the curvature test.
        let mut rhs: Vec<Real> = r.iter().map(|v| -v).collect();
        rhs.extend(cons.viol.iter().map(|v| -v));
        // W with the contacts' curvature terms (a copy only when there are contacts).
        let hess: &[(usize, usize, Real)] = if contacts.is_empty() {
            &asm.hess
        } else {
            with_contacts.clear();
            with_contacts.extend_from_slice(&asm.hess);
            for (k, c) in contacts.iter().enumerate() {
                c.add_hessian(net, &dofs, -p[m + k], &mut with_contacts);
            }
            &with_contacts
        };
        // First try: no regularisation unless a poor step asked for a floor (which decays).
        delta_floor *= 0.25;
        if delta_floor < DELTA_MIN {
            delta_floor = 0.0;
        }
        let mut delta = delta_floor;
        let (dz, p_new, refinements) = loop {
            kkt_triplets_into(&mut kkt, hess, &cons.jac, n, nc, delta);
            // LU with pivoting only once a regularised LDL^T has failed too: near convergence
            // an unpivoted LDL^T can lose accuracy, and a small `delta` (cheaper) restores it.
            match solver.solve_kkt(n + nc, n, &kkt, &rhs, delta >= LU_DELTA) {
                Ok((x, info)) => {
                    let dz = x[..n].to_vec();
                    let wdz = sym_matvec(n, hess, &dz);
                    let dz2: Real = dz.iter().map(|v| v * v).sum();
                    let curv: Real =
                        dz.iter().zip(&wdz).map(|(a, b)| a * b).sum::<Real>() + delta * dz2;
                    let p_new: Vec<Real> = p.iter().zip(&x[n..]).map(|(pi, q)| pi - q).collect();
                    // The Newton step may meet negative curvature of W in the range of J^T
                    // (W need only be positive on the null space of J); it is still good when
                    // it descends the merit function.
                    let mu_trial = mu.max(2.0 * max_abs(&p_new)).max(1.0);
                    let slope = asm.grad.iter().zip(&dz).map(|(g, d)| g * d).sum::<Real>()
                        - mu_trial * cons.viol.iter().map(|c| c.abs()).sum::<Real>();
                    let descends = slope < -CURVATURE * dz2;
                    if curv > CURVATURE * dz2 || descends || dz2 == 0.0 || delta > 1e12 {
                        break (dz, p_new, info.refinements);
                    }
                }
                Err(e) if delta > 1e12 => {
                    report.termination = Termination::LinearSolveFailed { message: e.to_string() };
                    report.wall_time_s = start.elapsed().as_secs_f64();
                    return report;
                }
                Err(_) => {}
            }
            // Inertia correction (as in interior-point codes): restart from a third of the last
            // successful regularisation, then grow geometrically.
            delta = if delta == delta_floor {
                (delta_prev / 3.0).max(DELTA_MIN).max(delta * DELTA_GROWTH)
            } else {
                delta * DELTA_GROWTH
            };
            report.regularisations += 1;
        };
        if delta > 0.0 {
            delta_prev = delta;
        }
        // Merit line search on E + mu |constraints|_1.
        mu = mu.max(2.0 * max_abs(&p_new)).max(1.0);
        let l1 = |v: &[Real]| v.iter().map(|c| c.abs()).sum::<Real>();
        let merit0 = asm.energy + mu * l1(&cons.viol);
        let slope: Real =
            asm.grad.iter().zip(&dz).map(|(g, d)| g * d).sum::<Real>() - mu * l1(&cons.viol);
        // `floored[e]`: film `e`'s floor is an active contact.
        let mut floored = vec![false; net.n_edges()];
        for c in &contacts {
            if let Contact::FilmFloor { edge, .. } = c {
                floored[edge.idx()] = true;
            }
        }
        if params.hold_new_films > 0.0 && params.film_stop > 0.0 {
            // A film that the Newton step would take below `BLOCK_FRACTION * film_stop` is
            // held by its floor now, and the step is computed again with those floors (the
            // floors the films would get after the step). Without this each such film held
            // the step guard to its own shrink, one film per iteration: measured on 1500
            // bubbles (theta = 6.26 deg), a sweep step's first solve spent 12 of its 15
            // iterations so, and took 7 with it (the same rows to 1e-6 in E/N up to 0.022).
            // (Also for films longer than a few L_c: bounded to 4 L_c, the 1500-bubble sweep
            // to 0.03 took 174 s instead of 141 s, and a 100-bubble sweep failed once.)
            let below = BLOCK_FRACTION * params.film_stop;
            let mut preempted = false;
            for &e in &films {
                if is_held[e as usize] || !may_hold[e as usize] {
                    continue;
                }
                let c = net.edge_chord(crate::network::EdgeId(e));
                let dc = chord_step(net, &dofs, e as usize, &dz);
                if closest_chord(&c, &dc).is_some_and(|l| l < below) {
                    let length = params.hold_new_films;
                    hold_new(e, length, &mut holds, &mut is_held, &mut report.new_holds);
                    contacts.push(Contact::FilmFloor { edge: crate::network::EdgeId(e), length });
                    p.push(0.0);
                    preempted = true;
                }
            }
            if preempted {
                if trace {
                    eprintln!(
                        "iter {}: films held before the step, {} contacts",
                        report.iterations,
                        contacts.len()
                    );
                }
                last_change = report.iterations;
                continue;
            }
        }
        let (t_guard, blocker) = step_guard(net, &dofs, &z, &dz, params, &floored, &may_hold);
        let kappa = params.max_chord_change;
        if params.collapse_stop > 0.0 && t_guard < super::COLLAPSE_STEP {
            let edges =
                collapsing(net, &dofs, &films, &dz, params.collapse_stop, params.film_stop, kappa);
            if !edges.is_empty() {
                report.termination = Termination::FilmsCollapsing { edges };
                break;
            }
        }
        if params.side_collapse_stop > 0.0 && t_guard < super::COLLAPSE_STEP {
            let (stop, any) = (params.side_collapse_stop, Real::INFINITY);
            let edges = collapsing(net, &dofs, &sides, &dz, stop, any, kappa);
            if !edges.is_empty() {
                report.termination = Termination::SidesCollapsing { edges };
                break;
            }
        }
        let mut t = t_guard;
        let z0 = z.clone();
        let mut new_contacts: Vec<Contact> = Vec::new();
        // The state at `z`, put into `net` and projected back onto the valid side where its
        // arcs swapped at a vertex (swapped tangents turned apart; the pairs new to
        // `contacts` go to `held`, to be held in contact from now on): its merit, count of
        // swapped vertices and constraint values.
        let evaluate = |net: &mut Network,
                        z: &mut Vec<Real>,
                        held: &mut Vec<Contact>,
                        inverted: usize|
         -> (Real, usize, Vec<Real>) {
            dofs.scatter(z, net);
            held.clear();
            // (One pass over the vertices: the projection looks again only where it turned
            // arcs, the rest being in order.)
            let bad = out_of_order(net, &rotations, None);
            let mut now = bad.len();
            if now > inverted {
                let (swapped, looked) = project_swapped(net, &rotations, &rotation_of, &bad);
                held.extend(swapped.into_iter().filter(|c| !contacts.contains(c)));
                *z = dofs.gather(net);
                now = out_of_order(net, &rotations, Some(&looked)).len();
            }
            let trial = assemble(net, &dofs, Level::Value, None);
            let mut viol: Vec<Real> =
                trial.areas.iter().zip(&targets).map(|(a, t)| a - t).collect();
            viol.extend(contacts.iter().map(|c| c.value(net)));
            (trial.energy + mu * l1(&viol), now, viol)
        };
        // (`crossing_stop`: a step accepted below that makes arcs cross is halved and searched
        // again, or, where sides of one border cross, ends the solve where they touch.)
        let mut touched: Option<(u32, [u32; 2], Real)> = None;
        let accepted = 'search: loop {
            let accepted = loop {
                along(&mut z, &z0, &dz, t);
                let (merit, now, viol) = evaluate(net, &mut z, &mut new_contacts, inverted);
                let noise = MERIT_NOISE * merit0.abs();
                let enough = |merit: Real| merit <= merit0 + ARMIJO * t * slope.min(0.0) + noise;
                if merit.is_finite() && enough(merit) && now <= inverted {
                    inverted = now;
                    break true;
                }
                if (params.second_order_correction
                    || poor_steps >= params.corrections_after_poor_steps)
                    && t == t_guard
                    && now <= inverted
                    && merit.is_finite()
                    && new_contacts.is_empty()
                {
                    // Second-order correction (`SolverParams::second_order_correction`): back onto
                    // the constraints at the trial point, `[W J^T; J 0] (dc, q) = (0, -c)`, a
                    // correction no longer than the step. (No pair was projected at the trial
                    // point, so `z` is `z0 + t dz` to go back to.)
                    let mut rhs_soc = vec![0.0; n];
                    rhs_soc.extend(viol.iter().map(|v| -v));
                    // (`kkt` still holds the step's matrix, of this `delta`.)
                    if let Ok((x, _)) =
                        solver.solve_kkt(n + nc, n, &kkt, &rhs_soc, delta >= LU_DELTA)
                    {
                        if max_abs(&x[..n]) <= t * max_abs(&dz) {
                            for (zi, xi) in z.iter_mut().zip(&x[..n]) {
                                *zi += xi;
                            }
                            let (merit2, now2, _) =
                                evaluate(net, &mut z, &mut new_contacts, inverted);
                            if merit2.is_finite() && enough(merit2) && now2 <= inverted {
                                inverted = now2;
                                break true;
                            }
                            along(&mut z, &z0, &dz, t);
                            dofs.scatter(&z, net);
                            new_contacts.clear();
                        }
                    }
                }
                if t == t_guard && now <= inverted && merit.is_finite() {
                    // The full (guarded) Newton step failed the merit test. Near a nearly
                    // degenerate minimum (small contact angles: the opening of a border corner has
                    // curvature ~ theta but an O(1) cubic term) the quadratic model is right about
                    // where the minimum is but not about the merit on the way; accept the step
                    // when it reduces the KKT residual markedly (a residual filter).
                    let ta = assemble(net, &dofs, Level::Gradient, None);
                    let tc = constraints(net, &dofs, &ta, &targets, &contacts);
                    let pt: Vec<Real> =
                        p.iter().zip(&p_new).map(|(a, b)| a + t * (b - a)).collect();
                    let rt = residual(&ta.grad, &tc.jac, &pt);
                    let kkt_now = max_abs(&rt).max(max_abs(&tc.viol));
                    let kkt_before = report.max_force_residual.max(max_abs(&cons.viol));
                    if kkt_now <= FILTER_DECREASE * kkt_before {
                        inverted = now;
                        break true;
                    }
                }
                t *= 0.5;
                if t < MIN_STEP {
                    break false;
                }
            };
            if !accepted || !check_crossings {
                break 'search accepted;
            }
            match crossed(net) {
                Crossed::None => break 'search true,
                Crossed::Other(pair) => {
                    if trace {
                        eprintln!(
                            "iter {}: step {t:.3e} makes arcs {pair:?} cross: halved",
                            report.iterations
                        );
                    }
                    t *= 0.5;
                    if t < MIN_STEP {
                        break 'search false;
                    }
                }
                Crossed::Sides { .. } => {
                    // Back along the step to where arcs first cross: a bisection of the step
                    // between its clean start and a crossed state, to `TOUCH_RTOL` of the
                    // film stop (`at_hi`: what crosses at `hi`, once a probe has found it;
                    // the accepted step may have been corrected off `z0 + t dz`).
                    let (mut lo, mut hi, mut at_hi) = (0.0, t, None);
                    let step = max_abs(&dz);
                    let tol = TOUCH_RTOL * params.film_stop.max(Real::EPSILON);
                    for _ in 0..TOUCH_BISECTIONS {
                        if (hi - lo) * step <= tol {
                            break;
                        }
                        let mid = 0.5 * (lo + hi);
                        along(&mut z, &z0, &dz, mid);
                        evaluate(net, &mut z, &mut new_contacts, inverted);
                        match crossed(net) {
                            Crossed::None => lo = mid,
                            now => (hi, at_hi) = (mid, Some(now)),
                        }
                    }
                    // The first crossed state of the bisection, where that crossing is of
                    // two sides of a border: the split check splits sides that cross (laying
                    // the film over their overlap, shorter than `tol`). Where other arcs cross
                    // first, the last clean state is the step (and the next ones go on).
                    along(&mut z, &z0, &dz, hi);
                    let (_, now, _) = evaluate(net, &mut z, &mut new_contacts, inverted);
                    if let Crossed::Sides { border, edges } = at_hi.unwrap_or_else(|| crossed(net))
                    {
                        inverted = now;
                        t = hi;
                        touched = Some((border, edges, (hi - lo) * step));
                        break 'search true;
                    }
                    if lo == 0.0 {
                        break 'search false;
                    }
                    along(&mut z, &z0, &dz, lo);
                    let (_, now, _) = evaluate(net, &mut z, &mut new_contacts, inverted);
                    inverted = now;
                    t = lo;
                    break 'search true;
                }
            }
        };
        if !accepted {
            z.copy_from_slice(&z0);
            dofs.scatter(&z, net);
            // Contacts whose multipliers say the arcs want to open may be what blocks every
            // step (the review above comes only at convergence or after a stall of
            // STALL_WINDOW iterations): release those tangencies, each at most REHOLD_LIMIT
            // times, and go on. Measured on the report's 100-bubble foam at theta = 0 (0.001
            // to 0.25), where most merge trials ended in a failed line search: E/N falls to
            // 1.754574 at 0.164 and rises by 6.8e-4 to 0.203, against 1.756780 at 0.159 and
            // 5.0e-3 to 0.25 before; the sweep then stops at 0.204, where no equilibrium is
            // found next to the converged state. At 2.56 and 6.26 deg the sweeps end within
            // 2e-6 and exactly at the E/N of before.
            let open: Vec<bool> = p[m..]
                .iter()
                .zip(&contacts)
                .map(|(&l, c)| {
                    l < -force_tol
                        && matches!(c, Contact::Tangency { .. })
                        && released.get(&contact_key(c)).is_none_or(|&n| n < REHOLD_LIMIT)
                })
                .collect();
            if open.iter().any(|o| *o) {
                last_release = report.iterations;
                last_change = report.iterations;
                release_contacts(net, &mut contacts, &mut p, m, &open, &mut released);
                z = dofs.gather(net);
                reassemble(&mut asm, net, &p);
                continue;
            }
            report.termination = Termination::LineSearchFailed { step: t };
            break;
        }
        if t < BLOCKED_STEP * t_guard {
            // A step cut back by the line search means the quadratic model is poor: the
            // direction runs into the boundary of the valid set (typically just after a
            // contact was released, where the model points at the swapped equilibrium) or
            // along a nearly singular mode. Make the next direction more like steepest
            // descent (a trust-region-like shrink). Steps limited only by the guard (a short
            // film shrinking by half) do not count.
            delta_floor = (10.0 * delta_floor).max(BLOCKED_DELTA);
            poor_steps += 1;
        }
        if params.border_inversion_stop {
            if let Some((face, area)) = borders
                .iter()
                .map(|&f| (f.0, net.face_area(f)))
                .find(|&(_, a)| a <= 0.0 || a.is_nan())
            {
                // Back to the state before the step, whose energy, residuals and multipliers
                // the report and `p` already hold.
                report.termination = Termination::BorderInverted { face, area };
                z.copy_from_slice(&z0);
                dofs.scatter(&z, net);
                break;
            }
        }
        for (pi, pn) in p.iter_mut().zip(&p_new) {
            *pi += t * (pn - *pi);
        }
        if let Some((border, edges, gap)) = touched {
            report.termination = Termination::SidesTouched { border, edges, gap };
            report.energy = assemble(net, &dofs, Level::Value, None).energy;
            break;
        }
        // (A blocker means a guard of 0, so the step just taken had length zero.)
        blocked_since = blocker.map(|edge| blocked_since.unwrap_or((report.iterations, edge)));
        if trace {
            eprintln!(
                "iter {} t {t:.3e} guard {t_guard:.3e} delta {delta:.1e} refine {refinements} contacts {} new {} res {:.3e} viol {:.3e}",
                report.iterations,
                contacts.len(),
                new_contacts.len(),
                report.max_force_residual,
                max_abs(&cons.viol)
            );
        }
        if params.film_stop > 0.0 {
            // Held films are exempt: a released floor whose film comes back below its length
            // is held again (below), not stopped at.
            if params.hold_new_films > 0.0 {
                for &e in &films {
                    if !is_held[e as usize]
                        && may_hold[e as usize]
                        && net.edge_chord(crate::network::EdgeId(e)).norm() < params.film_stop
                    {
                        let length = params.hold_new_films;
                        hold_new(e, length, &mut holds, &mut is_held, &mut report.new_holds);
                    }
                }
            }
            let shortest = films
                .iter()
                .filter(|&&e| !is_held[e as usize])
                .map(|&e| (e, net.edge_chord(crate::network::EdgeId(e)).norm()))
                .min_by(|a, b| a.1.total_cmp(&b.1));
            if let Some((edge, length)) = shortest {
                if length < params.film_stop {
                    report.termination = Termination::FilmBelowCritical { edge, length };
                    report.energy = assemble(net, &dofs, Level::Value, None).energy;
                    break;
                }
            }
        }
        // Released floors whose film shrank back below its length: hold again (and for good
        // after REHOLD_LIMIT times: the multiplier test at a stall is then not to be trusted).
        // (Each film is in `holds` once, and the line search adds no floors: `floored`, of the
        // contacts before the step, says which are active; `holds` has only films that move.)
        for &(edge, length) in &holds {
            let e = crate::network::EdgeId(edge);
            if !floored[edge as usize] && net.edge_chord(e).norm() < length {
                *reheld.entry(edge).or_insert(0) += 1;
                new_contacts.push(Contact::FilmFloor { edge: e, length });
            }
        }
        if !new_contacts.is_empty() {
            last_change = report.iterations;
        }
        for c in new_contacts.drain(..) {
            contacts.push(c);
            p.push(0.0);
        }
        reassemble(&mut asm, net, &p);
    }
    workspace.scratch.cons = cons;
    workspace.scratch.with_contacts = with_contacts;
    workspace.scratch.kkt = kkt;
    // The floors' multipliers where the solve ended (of a converged solve: how hard each
    // held film presses on its floor).
    report.floor_forces = contacts
        .iter()
        .zip(p.get(m..).unwrap_or(&[]))
        .filter_map(|(c, &l)| match c {
            Contact::FilmFloor { edge, .. } => Some((edge.0, l)),
            Contact::Tangency { .. } => None,
        })
        .collect();
    if params.certify && local.is_none() && report.converged() {
        let cons = constraints(net, &dofs, &asm, &targets, &contacts);
        report.certification = Some(certify::certify(&dofs, &asm.hess, &cons.jac, cons.viol.len()));
    }
    workspace.scratch.assembly = asm;
    report.wall_time_s = start.elapsed().as_secs_f64();
    report
}
