//! Topological changes (DESIGN.md section 6) and the dry relaxation that uses them.
//!
//! * [`t1()`](t1::t1): the dry T1, a film between bubbles A | B shorter than the critical length `L_c`
//!   flips to a film C | D of length `new_length_factor * L_c`;
//! * [`relax_dry`]: minimise a dry foam to a certified minimum in which no film is shorter
//!   than `L_c`, alternating Newton ([`crate::solver::minimise`]) and T1s.
//!
//! # The dry relaxation
//!
//! Newton's step guard scales the whole step so that no chord shrinks (or turns) by more than
//! the fraction `max_chord_change` in one iteration (growth is free). A film on its way
//! through zero length thus shrinks geometrically and would never be flipped by the solver
//! alone; the driver minimises in rounds that stop as soon as a film's chord is below `L_c`
//! (the solver's `film_stop`) or after [`TopologyParams::round_iterations`] iterations, and
//! after each round flips every film shorter than `L_c` (a set of films with no vertex in
//! common, shortest first). The rounds go on until one converges with no film below `L_c`;
//! that state is re-solved once with the caller's parameters, which certifies it (a strict
//! constrained local minimum, [`crate::solver::certify`]).
//!
//! While a film shrinks so, the guard holds the whole foam's step to its pace (`t ~ 1e-2`
//! over its last iterations). A round therefore also stops *before* a Newton step that would
//! take a film shorter than [`TopologyParams::collapse_factor`]` * L_c` below `L_c` while that
//! film holds the guard below [`solver::COLLAPSE_STEP`] (the solver's `collapse_stop`,
//! [`Termination::FilmsCollapsing`]), and those films are flipped too. Far from equilibrium a new film can be crushed whichever way it
//! is flipped; an edge flipped again gets a new film twice as long each time (up to
//! `2^MAX_DOUBLINGS` times), see [`flip_short_films_with_history`]; from
//! [`RELAXATION_WORKSPACE_MIN_BUBBLES`] on, an edge flipped again in the round right after its
//! last flip with no Newton step in between gets one `2^BACK_TO_BACK_DOUBLINGS` times longer
//! ([`BACK_TO_BACK_DOUBLINGS`]). The rounds use a larger
//! chord-change fraction ([`TopologyParams::round_chord_change`]) than the caller's.

//! A start far from its targets (drawn areas on Voronoi cells, up to a factor 30 off) is
//! taken there in stages: the targets go from the start's areas `a` to the final `A` along
//! `a^(1 - s) A^s` (renormalised to the box), each stage changing no area by more than the
//! factor [`TopologyParams::max_stage_ratio`], each relaxed with T1s; the final stage has the
//! final targets bit for bit. A T1 itself never changes a target.
//!
//! A relaxation that cannot finish says why ([`RelaxTermination`]): the round cap, a solver
//! failure without progress, the solver's round-off floor, or a stall of the residual just
//! above the tolerance ([`STALL_ROUNDS`]).
//!
//! Measured cost (one core, release, Poisson-Voronoi cells, seed 1; medians of three on a
//! shared machine on which the earlier driver, whose guard also bounded growth and which had
//! no collapse stop, took 35, 138 and 376 iterations and 0.05, 0.85 and 8 to 10 s at the first
//! three sizes): N = 100: 2 T1s, 12 Newton iterations, 0.02 s; 400: 19, 42, 0.27 s; 1500:
//! 38, 77, 2.0 s; 4000: 83, 131, 10 to 12 s; 10^4 (at `tolerance = 1e-11`, the default
//! being below the round-off floor there): 269, 209, 67 s (one run; the earlier driver took
//! 1094 iterations and 300 s). Most rounds are one Newton step and the step that finds the
//! next collapsing film; besides the factorisations, a round costs a symbolic analysis and
//! the least-squares start pressures, ~20 % of the time at N = 1500. The rounds share one
//! [`solver::Workspace`] (the final solve reuses the last round's analysis, the factor's
//! storage is kept) and the start pressures are built without faer's triplet sort (same
//! numbers bit for bit): measured on a loaded 2-core machine, two runs each, 10^4 went from
//! 60 and 53 s to 50 and 49 s, N <= 4000 by ~5 %. From [`RELAXATION_WORKSPACE_MIN_BUBBLES`]
//! on, the workspace keeps the fill-reducing ordering across T1s (AMD is redone only when the
//! factor has grown by 20 %) and solves the Newton steps to 1e-10 relative instead of the
//! round-off floor ([`solver::Workspace::relaxation`]); medians of three, alternated, on the
//! shared machine: 1500 from 1.58 to 1.36 s (same 28 rounds, 77 iterations, 38 T1s), 4000
//! from 8.1 to 5.9 s (46 rounds and 106 iterations instead of 49 and 131, 83 T1s), 10^4 from
//! 47.6 to 30.5 s (89 rounds, 177 iterations, 268 T1s instead of 95, 209, 269: the T1 path
//! changes at round-off level). Then the start pressures' ordering kept too
//! ([`solver::linalg::NormalSolver`]), films re-flipped with no step in between grown faster
//! ([`BACK_TO_BACK_DOUBLINGS`]) and the areas and energies evaluated without the unused shape
//! functions ([`crate::geometry::arc::shape_g`], same numbers): medians of three, alternated,
//! 1500 from 1.36 to 1.27 s (same path), 4000 from 5.98 to 5.51 s (47 rounds, 107 iterations,
//! 85 T1s: the start pressures' round-off), 10^4 from 29.4 to 27.9 s (70 rounds, 176
//! iterations, 214 T1s instead of 89, 177, 268; another certified minimum, energy higher by
//! 8e-5 relative). The rounds saved were rounds of no step, so the factorisations (one per
//! iteration, ~60 % of the time) barely moved; on 4000-bubble foams of seeds 2 to 4 the faster
//! growth took 71, 59, 47 rounds against 82, 54, 47 (the T1 path is chaotic).
//!
//! Entry points: [`relax_dry`], [`TopologyParams`], [`RelaxReport`], [`short_films`],
//! [`t1::t1`], [`TopologyError`].

pub mod t1;

use crate::energy::Tensions;
use crate::math::Real;
use crate::network::{EdgeId, EdgeKind, FaceKind, Network, VertexId};
use crate::solver::{self, SolveReport, SolverParams, Termination};
use serde::{Deserialize, Serialize};
use std::time::Instant;

pub use t1::{t1, T1Event};

/// A topological change that could not be made, naming what it was about.
#[derive(Debug, Clone, PartialEq, thiserror::Error, Serialize, Deserialize)]
pub enum TopologyError {
    #[error("T1 on edge {edge} (faces {faces:?}): {reason}")]
    T1 { edge: u32, faces: Vec<u32>, reason: &'static str },
    #[error("vertex {vertex} has degree {degree}, a dry T1 needs 3 (faces {faces:?})")]
    NotThreeFold { vertex: u32, degree: usize, faces: Vec<u32> },
    #[error("the dry relaxation needs a dry foam: face {face} is a Plateau border (phi = {phi})")]
    NotDry { face: u32, phi: Real },
    #[error("face {face} has area {area} and target {target}: both must be positive")]
    BadArea { face: u32, area: Real, target: Real },
    #[error("network invariant broken after T1s on edges {edges:?}: {message}")]
    Invariant { edges: Vec<u32>, message: String },
    #[error("invalid topology parameter {name} = {value}: expected {expected}")]
    InvalidParameter { name: &'static str, value: Real, expected: &'static str },
}

/// Tuning of the topological changes and of the dry relaxation driver.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TopologyParams {
    /// Critical film length `L_c`: a shorter film is flipped. Range `(0, 0.1)` in units of
    /// the bubble size; default `1e-4` (the paper's value).
    pub critical_length: Real,
    /// Length of the film a T1 creates, in units of `L_c`; range `(1, 100]`, default 3: long
    /// enough not to flip straight back, short enough to be a small perturbation.
    pub new_length_factor: Real,
    /// Newton iterations per round (default 20). A round also ends as soon as a film's chord
    /// falls below `L_c` (the solver's `film_stop`); the cap restarts Newton (fresh
    /// multipliers and regularisation) on a slow stretch. Measured on 400-bubble foams: caps
    /// of 8, 20 and 50 cost the same within 10 %. Without `film_stop` a round of 20 let
    /// collapsing films reach 1e-10, where the KKT solves fall back to LU and the relaxation
    /// took 5 to 30 times longer.
    pub round_iterations: usize,
    /// The solver's `max_chord_change` during the rounds (default 0.95, range `(0, 1)`):
    /// the step guard scales the *whole* Newton step so that no chord shrinks by more than
    /// this fraction. Measured with an earlier guard that bounded growth too (a film born
    /// `3 L_c` long must grow by a factor ~1000): at 0.5 a 400-bubble Poisson foam took 431
    /// iterations, at 0.95 159. The final, certifying solve uses the caller's value.
    pub round_chord_change: Real,
    /// Films shorter than `collapse_factor * L_c` that the Newton step would take below `L_c`
    /// (and that hold the step guard below [`solver::COLLAPSE_STEP`]) end a round and are
    /// flipped then; 0 turns this off. Default 100; range 0 or `[1, new_length_factor *
    /// 2^MAX_DOUBLINGS)`: an edge flipped [`MAX_DOUBLINGS`] times gets a new film longer than
    /// the collapse length, which must shrink under the guard before it can be flipped early
    /// again (measured, at factor 300 a 400-bubble Poisson foam flipped one film 400 times).
    /// The guard shrinks such a film by `round_chord_change` per iteration and scales the
    /// whole step with it, to `t ~ 1e-2` over the last few iterations of its life. Measured on
    /// Poisson foams (seeds 1 to 4, N = 400 and 1500): factor 100 took 26 to 77 iterations
    /// against 95 to 132 without, the same or a few more T1s; factor 1000 took as few
    /// iterations at N = 1500 but flipped twice as many films on some foams (films that would
    /// have survived).
    pub collapse_factor: Real,
    /// Cap on the rounds (default 400); reaching it ends the relaxation unconverged.
    pub max_rounds: usize,
    /// Largest factor by which one stage of the area continuation changes a target (default
    /// 2; more than 1). Measured on lognormal and bidisperse foams of 400 bubbles, factors
    /// 1.2 to 3 cost the same within 30 % (Newton copes with large area changes; what costs
    /// is the T1s).
    pub max_stage_ratio: Real,
    /// Run [`Network::check_invariants`] after every batch of T1s (default: in debug builds;
    /// the gate turns it on).
    pub verify: bool,
}

impl Default for TopologyParams {
    fn default() -> Self {
        TopologyParams {
            critical_length: 1e-4,
            new_length_factor: 3.0,
            round_iterations: 20,
            round_chord_change: 0.95,
            collapse_factor: 100.0,
            max_rounds: 400,
            max_stage_ratio: 2.0,
            verify: cfg!(debug_assertions),
        }
    }
}

impl TopologyParams {
    /// Parameters with critical length `lc` and the defaults otherwise.
    pub fn with_critical_length(lc: Real) -> Self {
        TopologyParams { critical_length: lc, ..Default::default() }
    }

    /// Check every field against its documented range.
    pub fn validate(&self) -> Result<(), TopologyError> {
        let bad =
            |name, value, expected| Err(TopologyError::InvalidParameter { name, value, expected });
        if !(self.critical_length > 0.0 && self.critical_length < 0.1) {
            return bad("critical_length", self.critical_length, "a length in (0, 0.1)");
        }
        if !(self.new_length_factor > 1.0 && self.new_length_factor <= 100.0) {
            return bad("new_length_factor", self.new_length_factor, "a factor in (1, 100]");
        }
        if self.round_iterations == 0 {
            return bad("round_iterations", 0.0, "at least 1");
        }
        if !(self.round_chord_change > 0.0 && self.round_chord_change < 1.0) {
            return bad("round_chord_change", self.round_chord_change, "a fraction in (0, 1)");
        }
        let longest_new = self.new_length_factor * Real::from(1u32 << MAX_DOUBLINGS);
        if !(self.collapse_factor == 0.0
            || (self.collapse_factor >= 1.0 && self.collapse_factor < longest_new))
        {
            return bad(
                "collapse_factor",
                self.collapse_factor,
                "0 or a factor in [1, new_length_factor * 2^MAX_DOUBLINGS)",
            );
        }
        if self.max_rounds == 0 {
            return bad("max_rounds", 0.0, "at least 1");
        }
        if !(self.max_stage_ratio > 1.0 && self.max_stage_ratio.is_finite()) {
            return bad("max_stage_ratio", self.max_stage_ratio, "a finite factor > 1");
        }
        Ok(())
    }
}

/// Why a relaxation stopped.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum RelaxTermination {
    /// Converged with no film shorter than `L_c` (and certified if the caller asked).
    Converged,
    /// The round cap was reached.
    MaxRounds,
    /// A round ended without convergence and without a film to flip.
    SolverFailed { termination: Termination },
    /// `STALL_ROUNDS` rounds in a row made no T1 and did not halve the best force residual,
    /// which was already within `STALL_NEAR` of the tolerance (typically a residual floored
    /// just above the tolerance by round-off).
    Stalled { residual: Real },
}

/// Rounds without a T1 and without halving the best residual that end a relaxation: measured
/// on a 1500-bubble bidisperse foam (area ratio 10), the residual sat at 2.1e-12 to 2.6e-12
/// (tolerance 1.7e-12) for 250 rounds of 8 iterations; a converging relaxation halves it
/// within one or two rounds.
pub const STALL_ROUNDS: usize = 5;
/// Stalls count only once the force residual is within this factor of the tolerance (far from
/// it a slow stretch while a new film grows is normal).
pub const STALL_NEAR: Real = 1e3;

/// From this many bubbles on, [`relax_dry`] solves with [`solver::Workspace::relaxation`]
/// (kept fill-reducing orderings across T1s, Newton steps solved to 1e-10 relative); smaller
/// foams keep the default workspace, whose results do not depend on the solver's history.
/// Below it the gain is within the noise (measured, one core: N = 100 0.02 s either way,
/// 400 0.25 -> 0.22 s, 1500 1.58 -> 1.36 s, 10^4 47.6 -> 30.5 s), and the wet sweeps of the
/// gate start from relaxed foams of 40 and 100 bubbles and are sensitive to their start at
/// round-off level: measured, either half of the relaxation workspace alone moves the first
/// merges of the 100-bubble `disordered_sweep_snapshot` (theta = 6.26 deg) at phi = 0.028,
/// and the inexact steps leave the 40-bubble theta = 2.56 deg `disordered_trends` sweep
/// unconverged at phi = 0.2145. At 400 the gate's dry relaxations (`gate::disordered`)
/// exercise it. The same size switches on the faster growth of films re-flipped with no step
/// in between ([`BACK_TO_BACK_DOUBLINGS`]), so that below it the T1 path is as before.
pub const RELAXATION_WORKSPACE_MIN_BUBBLES: usize = 400;

/// What a dry relaxation did.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RelaxReport {
    pub termination: RelaxTermination,
    /// The final solve (with the caller's parameters: certification, tolerances).
    pub solve: SolveReport,
    /// T1s made, over all stages.
    pub t1_count: usize,
    /// Minimisation rounds (calls of [`solver::minimise`]), the final one included.
    pub rounds: usize,
    /// Newton iterations over all rounds.
    pub iterations: usize,
    /// Stages of the area continuation (1 when the start is on target).
    pub stages: usize,
    /// Shortest film of the final state.
    pub min_film_length: Real,
    /// Largest area change made by one T1 itself (before the next solve), over all T1s.
    pub max_t1_area_change: Real,
    /// Largest `area_change / (l_old + l_new)` of one T1: the length of the adjacent films'
    /// lever, `O(film length)` (the area moved is a thin sliver along them).
    pub max_t1_area_ratio: Real,
    pub wall_time_s: Real,
}

impl RelaxReport {
    pub fn converged(&self) -> bool {
        self.termination == RelaxTermination::Converged && self.solve.converged()
    }
    pub fn certified(&self) -> bool {
        self.solve.certified()
    }
}

/// Films whose chord is shorter than `lc`, shortest first (ties by edge id). The chord, as
/// in the solver's `film_stop`: below `L_c` a film's arc and chord differ by the factor
/// `alpha / sin(alpha) = 1 + O(alpha^2)`, and the two tests must agree.
pub fn short_films(net: &Network, lc: Real) -> Vec<(EdgeId, Real)> {
    let mut out: Vec<(EdgeId, Real)> = (0..net.n_edges() as u32)
        .map(EdgeId)
        .filter(|&e| net.edge_kind(e) == EdgeKind::Film)
        .map(|e| (e, net.edge_chord(e).norm()))
        .filter(|&(_, l)| l < lc)
        .collect();
    out.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
    out
}

/// Flip every film shorter than `lc` that does not share a vertex (or an adjacent film) with
/// one flipped before it in this call, shortest first. Returns the events; stops at the first
/// error (the events before it stay made).
pub fn flip_short_films(
    net: &mut Network,
    params: &TopologyParams,
) -> Result<Vec<T1Event>, TopologyError> {
    flip_short_films_with_history(net, params, &mut vec![0; net.n_edges()])
}

/// Doublings of the new film length for an edge flipped again and again (at most
/// `2^MAX_DOUBLINGS` times the usual length, 0.019 for `L_c = 1e-4`).
pub const MAX_DOUBLINGS: u32 = 6;

/// [`flip_short_films`], the `k`-th flip of the same edge (counted in `flips`) making a film
/// `2^min(k, MAX_DOUBLINGS)` times longer. Far from equilibrium the Newton step moves the
/// vertices by much more than `3 L_c`: a new film that short is crushed whichever way it is
/// flipped (measured: a 400-bubble lognormal foam flipped one film back and forth 390 times),
/// and while it lives the step guard throttles the whole foam's step to its size.
pub fn flip_short_films_with_history(
    net: &mut Network,
    params: &TopologyParams,
    flips: &mut [u32],
) -> Result<Vec<T1Event>, TopologyError> {
    flip_films_with_history(net, params, flips, &[])
}

/// [`flip_short_films_with_history`] on the films shorter than `L_c` and the films `extra`
/// (whatever their length), shortest first.
pub fn flip_films_with_history(
    net: &mut Network,
    params: &TopologyParams,
    flips: &mut [u32],
    extra: &[EdgeId],
) -> Result<Vec<T1Event>, TopologyError> {
    flip_films_boosted(net, params, flips, extra, &[])
}

/// Doublings of the new film length for an edge flipped again with no Newton step since its
/// last flip (instead of one), from [`RELAXATION_WORKSPACE_MIN_BUBBLES`] bubbles on (see
/// [`relax_dry`]): its film was crushed by the very first step, and a film twice as long is
/// crushed again. Measured on the dry relaxation of 10^4 Poisson-Voronoi bubbles (seed 1):
/// with one doubling, film 3741 was flipped in six rounds in a row (lengths `6 L_c` to
/// `192 L_c`) and film 1689 in four, each round a factorisation and no step (~0.2 s).
pub const BACK_TO_BACK_DOUBLINGS: u32 = 3;

/// [`flip_films_with_history`]; an edge `e` with `boosted[e]` (an empty slice: none) is
/// counted as flipped [`BACK_TO_BACK_DOUBLINGS`] times before this flip instead of once.
fn flip_films_boosted(
    net: &mut Network,
    params: &TopologyParams,
    flips: &mut [u32],
    extra: &[EdgeId],
    boosted: &[bool],
) -> Result<Vec<T1Event>, TopologyError> {
    let lc = params.critical_length;
    let mut touched: Vec<bool> = vec![false; net.n_vertices()];
    let mut events = Vec::new();
    let mut candidates = short_films(net, lc);
    for &e in extra {
        if !candidates.iter().any(|c| c.0 == e) {
            candidates.push((e, net.edge_chord(e).norm()));
        }
    }
    candidates.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
    for (e, _) in candidates {
        let ed = net.edges[e.idx()];
        // Both end vertices and the far ends of the four adjacent films: flips around one
        // small region are done one round at a time.
        let mut around: Vec<VertexId> = vec![ed.tail, ed.head];
        for h in [e.half(0), e.half(1)] {
            let o = net.next[h.idx()];
            around.push(net.target(o));
            let q = net.next[net.next[h.twin().idx()].twin().idx()];
            around.push(net.target(q));
        }
        if around.iter().any(|v| touched[v.idx()]) {
            continue;
        }
        // Still short (an earlier flip may have moved an end)?
        if net.edge_chord(e).norm() >= lc && !extra.contains(&e) {
            continue;
        }
        if boosted.get(e.idx()).is_some_and(|&b| b) {
            flips[e.idx()] += BACK_TO_BACK_DOUBLINGS - 1;
        }
        let k = flips[e.idx()].min(MAX_DOUBLINGS);
        let ev = t1(net, e, params.new_length_factor * lc * Real::from(1u32 << k))?;
        flips[e.idx()] += 1;
        events.push(ev);
        for v in around {
            touched[v.idx()] = true;
        }
    }
    Ok(events)
}

fn set_targets(net: &mut Network, targets: &[Real]) {
    let mut k = 0;
    for f in &mut net.faces {
        if let FaceKind::Bubble { target } = &mut f.kind {
            *target = targets[k];
            k += 1;
        }
    }
}

/// Relax a dry foam to a certified minimum in which no film is shorter than
/// `topo.critical_length`, with T1s (see the module doc). The final state is left in `net`
/// whatever the outcome, with the final targets. `params` are the caller's solver settings
/// (tolerances, certification); the rounds use them with the iteration cap of a round and
/// without certification.
pub fn relax_dry(
    net: &mut Network,
    tensions: &Tensions,
    params: &SolverParams,
    topo: &TopologyParams,
) -> Result<RelaxReport, TopologyError> {
    let start = Instant::now();
    topo.validate()?;
    let box_area = net.lattice.area();
    if let Some(f) = net.faces.iter().position(|f| !f.is_bubble()) {
        let sum: Real = net.faces.iter().filter_map(|f| f.target()).sum();
        return Err(TopologyError::NotDry { face: f as u32, phi: 1.0 - sum / box_area });
    }
    let final_targets: Vec<Real> = net.faces.iter().filter_map(|f| f.target()).collect();
    let areas: Vec<Real> = net.face_areas();
    for (f, (&a, &t)) in areas.iter().zip(&final_targets).enumerate() {
        if !(a > 0.0 && a.is_finite() && t > 0.0 && t.is_finite()) {
            return Err(TopologyError::BadArea { face: f as u32, area: a, target: t });
        }
    }
    // Stages of the area continuation.
    let worst =
        areas.iter().zip(&final_targets).map(|(a, t)| (t / a).ln().abs()).fold(0.0, Real::max);
    let stages = ((worst / topo.max_stage_ratio.ln()).ceil() as usize).max(1);
    let round_params = SolverParams {
        max_iterations: topo.round_iterations,
        certify: false,
        max_chord_change: topo.round_chord_change,
        film_stop: topo.critical_length,
        collapse_stop: topo.critical_length * topo.collapse_factor,
        ..params.clone()
    };
    let mut t1_count = 0;
    let mut rounds = 0;
    let mut iterations = 0;
    let mut termination = RelaxTermination::Converged;
    let mut max_t1_area_change: Real = 0.0;
    let mut max_t1_area_ratio: Real = 0.0;
    let mut flips: Vec<u32> = vec![0; net.n_edges()];
    // Whether the next round may stop on collapsing films: not right after a round whose
    // collapsing films could not be flipped (it would stop at once again).
    let mut collapse_ok = true;
    let mut last: Option<SolveReport> = None;
    // From RELAXATION_WORKSPACE_MIN_BUBBLES on, an edge flipped in the last round and again
    // with no step in between grows faster (BACK_TO_BACK_DOUBLINGS): `flipped_last[e]`.
    let boost = net.n_bubbles() >= RELAXATION_WORKSPACE_MIN_BUBBLES;
    let mut flipped_last: Vec<bool> = vec![false; net.n_edges()];
    let mut boosted: Vec<bool> = Vec::new();
    let mut workspace =
        if boost { solver::Workspace::relaxation() } else { solver::Workspace::default() };
    let (mut best_residual, mut quiet_rounds): (Real, usize);
    'stages: for k in 1..=stages {
        (best_residual, quiet_rounds) = (Real::INFINITY, 0);
        if k == stages {
            set_targets(net, &final_targets);
        } else {
            let s = k as Real / stages as Real;
            let mut t: Vec<Real> = areas
                .iter()
                .zip(&final_targets)
                .map(|(a, t)| (a.ln() * (1.0 - s) + t.ln() * s).exp())
                .collect();
            crate::network::disorder::normalise_to_box(&mut t, box_area);
            set_targets(net, &t);
        }
        loop {
            if rounds >= topo.max_rounds {
                termination = RelaxTermination::MaxRounds;
                break 'stages;
            }
            rounds += 1;
            let rep = if collapse_ok {
                solver::minimise_with(net, tensions, &round_params, &mut workspace)
            } else {
                let p = SolverParams { collapse_stop: 0.0, ..round_params.clone() };
                solver::minimise_with(net, tensions, &p, &mut workspace)
            };
            iterations += rep.iterations;
            let collapsing: Vec<EdgeId> = match &rep.termination {
                Termination::FilmsCollapsing { edges } => {
                    edges.iter().map(|&e| EdgeId(e)).collect()
                }
                _ => Vec::new(),
            };
            // No step in this round: it stopped on collapsing films at its first iteration.
            let no_step = rep.iterations <= 1 && !collapsing.is_empty();
            boosted.clear();
            if boost && no_step {
                boosted.extend_from_slice(&flipped_last);
            }
            let events = flip_films_boosted(net, topo, &mut flips, &collapsing, &boosted)?;
            if boost {
                flipped_last.fill(false);
                for ev in &events {
                    flipped_last[ev.edge.idx()] = true;
                }
            }
            collapse_ok = !events.is_empty() || collapsing.is_empty();
            if std::env::var_os("WETFOAM_TRACE").is_some() {
                eprintln!(
                    "round {rounds} stage {k}: {} iterations {:.3} s, {:?}, residual {:.2e}, {} T1s",
                    rep.iterations,
                    rep.wall_time_s,
                    rep.termination,
                    rep.max_force_residual,
                    events.len()
                );
            }
            t1_count += events.len();
            for ev in &events {
                max_t1_area_change = max_t1_area_change.max(ev.area_change);
                max_t1_area_ratio =
                    max_t1_area_ratio.max(ev.area_change / (ev.old_length + ev.new_length));
            }
            if topo.verify && !events.is_empty() {
                net.check_invariants().map_err(|err| TopologyError::Invariant {
                    edges: events.iter().map(|ev| ev.edge.0).collect(),
                    message: err.to_string(),
                })?;
            }
            if !events.is_empty() {
                (best_residual, quiet_rounds) = (Real::INFINITY, 0);
                last = Some(rep);
                continue;
            }
            let m = rep.pressures.len().max(1) as Real;
            let near =
                rep.max_force_residual <= STALL_NEAR * params.tolerance * rep.energy.abs() / m;
            if rep.max_force_residual <= 0.5 * best_residual || !near {
                (best_residual, quiet_rounds) = (rep.max_force_residual.min(best_residual), 0);
            } else {
                quiet_rounds += 1;
            }
            let converged = rep.converged();
            let term = rep.termination.clone();
            let rep_iterations = rep.iterations;
            last = Some(rep);
            if converged {
                break;
            }
            // A round cut short by a failed line search or linear solve after some progress is
            // retried from where it stopped (fresh multipliers, fresh regularisation). A round
            // that made no progress, a non-finite state, or a residual stuck at the round-off
            // floor of the geometry (above the tolerance: at N = 1e4 the coordinates reach 100
            // and a 1e-3 film's forces are known to ~1e-11; measured, the default 1e-12 E/N
            // is then out of reach) ends the relaxation.
            let retry = match term {
                Termination::MaxIterations => true,
                Termination::NonFinite | Termination::RoundOffFloor { .. } => false,
                _ => rep_iterations > 0,
            };
            if !retry {
                termination = RelaxTermination::SolverFailed { termination: term };
                break 'stages;
            }
            if quiet_rounds >= STALL_ROUNDS {
                termination = RelaxTermination::Stalled { residual: best_residual };
                break 'stages;
            }
        }
    }
    if termination != RelaxTermination::Converged {
        set_targets(net, &final_targets);
    }
    let solve = if termination == RelaxTermination::Converged {
        rounds += 1;
        let rep = solver::minimise_with(net, tensions, params, &mut workspace);
        iterations += rep.iterations;
        if !rep.converged() {
            termination = RelaxTermination::SolverFailed { termination: rep.termination.clone() };
        }
        rep
    } else {
        last.expect("at least one round ran")
    };
    let min_film_length = (0..net.n_edges() as u32)
        .map(EdgeId)
        .filter(|&e| net.edge_kind(e) == EdgeKind::Film)
        .map(|e| net.edge_length(e))
        .fold(Real::INFINITY, Real::min);
    Ok(RelaxReport {
        termination,
        solve,
        t1_count,
        rounds,
        iterations,
        stages,
        min_film_length,
        max_t1_area_change,
        max_t1_area_ratio,
        wall_time_s: start.elapsed().as_secs_f64(),
    })
}
