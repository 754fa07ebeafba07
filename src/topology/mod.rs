//! Topological changes (DESIGN.md section 6) and the dry relaxation that uses them.
//!
//! * [`t1`]: the dry T1, a film between bubbles A | B shorter than the critical length `L_c`
//!   flips to a film C | D of length `new_length_factor * L_c`;
//! * [`relax_dry`]: minimise a dry foam to a certified minimum in which no film is shorter
//!   than `L_c`, alternating Newton ([`crate::solver::minimise`]) and T1s.
//!
//! # The dry relaxation
//!
//! Newton's step guard lets a chord shrink by at most `max_chord_change` (one half) per
//! iteration, so a film on its way through zero length reaches `L_c` within about
//! `log2(l / L_c) ~ 12` iterations and would then shrink geometrically for ever. The driver
//! therefore minimises in rounds of at most [`TopologyParams::round_iterations`] iterations;
//! after each round every film shorter than `L_c` is flipped (a vertex-disjoint set at a time,
//! shortest first), and the rounds go on until a round converges with no film below `L_c`.
//! The converged state is then re-solved once with the caller's parameters, which certifies
//! it (a strict constrained local minimum, [`crate::solver::certify`]).
//!
//! A start far from its targets (drawn areas on Voronoi cells, up to a factor 30 off) is
//! taken there in stages: the targets go from the start's areas `a` to the final `A` along
//! `a^(1 - s) A^s` (renormalised to the box), each stage changing no area by more than the
//! factor [`TopologyParams::max_stage_ratio`], each relaxed with T1s; the final stage has the
//! final targets bit for bit. A T1 itself never changes a target.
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
    /// Newton iterations per round before the films are checked (default 20: a film reaches
    /// `L_c` from `O(1)` in about 12 guarded steps).
    pub round_iterations: usize,
    /// Cap on the rounds (default 400); reaching it ends the relaxation unconverged.
    pub max_rounds: usize,
    /// Largest factor by which one stage of the area continuation changes a target (default
    /// 1.5; more than 1).
    pub max_stage_ratio: Real,
}

impl Default for TopologyParams {
    fn default() -> Self {
        TopologyParams {
            critical_length: 1e-4,
            new_length_factor: 3.0,
            round_iterations: 20,
            max_rounds: 400,
            max_stage_ratio: 1.5,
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
        let bad = |name, value, expected| Err(TopologyError::InvalidParameter { name, value, expected });
        if !(self.critical_length > 0.0 && self.critical_length < 0.1) {
            return bad("critical_length", self.critical_length, "a length in (0, 0.1)");
        }
        if !(self.new_length_factor > 1.0 && self.new_length_factor <= 100.0) {
            return bad("new_length_factor", self.new_length_factor, "a factor in (1, 100]");
        }
        if self.round_iterations == 0 {
            return bad("round_iterations", 0.0, "at least 1");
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
}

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

/// Films shorter than `lc` (arc length), shortest first (ties by edge id).
pub fn short_films(net: &Network, lc: Real) -> Vec<(EdgeId, Real)> {
    let mut out: Vec<(EdgeId, Real)> = (0..net.n_edges() as u32)
        .map(EdgeId)
        .filter(|&e| net.edge_kind(e) == EdgeKind::Film)
        .map(|e| (e, net.edge_length(e)))
        .filter(|&(_, l)| l < lc)
        .collect();
    out.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
    out
}

/// Flip every film shorter than `lc` that does not share a vertex (or an adjacent film) with
/// one flipped before it in this call, shortest first. Returns the events; stops at the first
/// error (the events before it stay made).
pub fn flip_short_films(net: &mut Network, params: &TopologyParams) -> Result<Vec<T1Event>, TopologyError> {
    let lc = params.critical_length;
    let mut touched: Vec<bool> = vec![false; net.n_vertices()];
    let mut events = Vec::new();
    for (e, _) in short_films(net, lc) {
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
        if net.edge_length(e) >= lc {
            continue;
        }
        let ev = t1(net, e, std::env::var("NL").ok().and_then(|s| s.parse().ok()).unwrap_or(params.new_length_factor * lc))?;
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
    // Stages of the area continuation.
    let worst = areas
        .iter()
        .zip(&final_targets)
        .map(|(a, t)| (t / a).ln().abs())
        .fold(0.0, Real::max);
    let stages = ((worst / topo.max_stage_ratio.ln()).ceil() as usize).max(1);
    let env = |k: &str, d: Real| std::env::var(k).ok().and_then(|s| s.parse().ok()).unwrap_or(d);
    let round_params = SolverParams {
        max_iterations: env("RI", topo.round_iterations as Real) as usize,
        certify: false,
        max_chord_change: env("MCC", params.max_chord_change),
        ..params.clone()
    };
    let mut t1_count = 0;
    let mut rounds = 0;
    let mut iterations = 0;
    let mut termination = RelaxTermination::Converged;
    let mut last: Option<SolveReport> = None;
    'stages: for k in 1..=stages {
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
            let rep = solver::minimise(net, tensions, &round_params);
            iterations += rep.iterations;
            let events = flip_short_films(net, topo)?;
            t1_count += events.len();
            if std::env::var_os("WETFOAM_RELAX_TRACE").is_some() {
                eprintln!(
                    "round {rounds} stage {k}: its {} {:?} res {:.2e} area {:.2e} t1 {} min film {:.2e} regs {}",
                    rep.iterations, rep.termination, rep.max_force_residual, rep.max_area_error,
                    events.len(), net.shortest_chord(), rep.regularisations
                );
                for ev in &events {
                    eprintln!("   t1 edge {} lost {:?} gained {:?} old {:.2e}", ev.edge.0, ev.lost, ev.gained, ev.old_length);
                }
            }
            if !events.is_empty() {
                last = Some(rep);
                continue;
            }
            let converged = rep.converged();
            let term = rep.termination.clone();
            last = Some(rep);
            if converged {
                break;
            }
            if term != Termination::MaxIterations {
                termination = RelaxTermination::SolverFailed { termination: term };
                break 'stages;
            }
        }
    }
    if termination != RelaxTermination::Converged {
        set_targets(net, &final_targets);
    }
    let solve = if termination == RelaxTermination::Converged {
        rounds += 1;
        let rep = solver::minimise(net, tensions, params);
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
        wall_time_s: start.elapsed().as_secs_f64(),
    })
}
