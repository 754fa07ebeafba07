//! Quasi-static liquid-fraction sweeps (DESIGN.md sections 2 and 8): the box grows at fixed
//! bubble areas, `phi = 1 - sum A_i / A_box`, and the foam is re-solved after every step.
//!
//! [`set_liquid_fraction`] scales the box and every position about the origin (areas scale
//! with it; the solve restores them). [`sweep`] steps from `phi_start` to `phi_end`, calls
//! back with one [`SweepRow`] per step (so that a caller can write it at once: a killed run
//! keeps what it finished) and stops at the first step whose solve fails or whose state is
//! invalid, saying so. Topological changes are not made here: a film that shrinks below the
//! critical length ends the sweep with [`SweepStop::FilmBelowCritical`].

use crate::energy::Tensions;
use crate::math::Real;
use crate::network::{EdgeId, EdgeKind, Network};
use crate::observe::observe;
use crate::solver::{self, validity, SolverParams};
use serde::Serialize;
use std::time::Instant;

/// Sweep settings.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepParams {
    pub phi_start: Real,
    pub phi_end: Real,
    pub step: Real,
    /// Films shorter than this end the sweep (no topological changes here).
    pub critical_length: Real,
    pub solver: SolverParams,
    /// Index of the first step to run (`phi = phi_start + k * step` for `k >= start_index`):
    /// a resumed sweep passes the index after its last finished row, so that every `phi` is
    /// computed by the same expression as in an uninterrupted run (bit for bit).
    pub start_index: usize,
}

impl Default for SweepParams {
    /// The paper's protocol: 0.03 to 0.25 in steps of 0.001, `L_c = 1e-4`.
    fn default() -> Self {
        SweepParams {
            phi_start: 0.03,
            phi_end: 0.25,
            step: 0.001,
            critical_length: 1e-4,
            solver: SolverParams { certify: false, ..SolverParams::default() },
            start_index: 0,
        }
    }
}

/// Observables after one step (the CSV columns of `wetfoam sweep`).
#[derive(Clone, Debug, Serialize)]
pub struct SweepRow {
    /// Step index `k` (`phi = phi_start + k * step` was asked for).
    pub step: usize,
    pub phi: Real,
    pub energy_per_bubble: Real,
    pub n_borders: usize,
    pub mean_border_area: Real,
    pub max_border_area: Real,
    /// `<A_pb>_pred = (<A>/2) phi / (1 - phi)` (the paper's eqn. pred_area with 2N/N_pb = 1).
    pub pred_border_area: Real,
    pub merges: usize,
    pub splits: usize,
    pub detachments: usize,
    pub min_film_length: Real,
    pub osmotic_pressure: Real,
    pub iterations: usize,
    pub converged: bool,
    pub valid: bool,
    pub max_area_error: Real,
    pub wall_time_s: Real,
}

/// Why a sweep ended.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum SweepStop {
    /// Reached `phi_end`.
    Completed,
    /// A solve did not converge (its residuals are in the last row).
    SolveFailed { phi: Real, termination: String },
    /// The state became invalid (crossing arcs, ...).
    Invalid { phi: Real, defects: Vec<String> },
    /// A film fell below the critical length: a topological change is due.
    FilmBelowCritical { phi: Real, edge: u32, length: Real },
}

/// Scale the box and all positions so that the liquid fraction is `phi` for the current
/// targets (areas scale by the same factor squared; the next solve restores them).
pub fn set_liquid_fraction(net: &mut Network, phi: Real) {
    let sum_a: Real = net.faces.iter().filter_map(|f| f.target()).sum();
    let want = sum_a / (1.0 - phi);
    let s = (want / net.lattice.area()).sqrt();
    net.lattice = net.lattice.scaled(s);
    for x in &mut net.positions {
        *x *= s;
    }
}

/// The shortest film and its length.
fn shortest_film(net: &Network) -> Option<(u32, Real)> {
    (0..net.n_edges())
        .filter(|&e| net.edge_kind(EdgeId(e as u32)) == EdgeKind::Film)
        .map(|e| (e as u32, net.edge_length(EdgeId(e as u32))))
        .min_by(|a, b| a.1.total_cmp(&b.1))
}

/// Run a sweep on `net` (already solved at or below `phi_start`), calling `on_row` after
/// every step with the row and the state.
pub fn sweep(
    net: &mut Network,
    tensions: &Tensions,
    params: &SweepParams,
    mut on_row: impl FnMut(&SweepRow, &Network),
) -> SweepStop {
    let t0 = Instant::now();
    let n_steps = ((params.phi_end - params.phi_start) / params.step).round().max(0.0) as usize;
    for k in params.start_index..=n_steps {
        let phi = params.phi_start + k as Real * params.step;
        set_liquid_fraction(net, phi);
        let rep = solver::minimise(net, tensions, &params.solver);
        let val = validity::check(net);
        let obs = observe(net, tensions, &rep.pressures);
        let row = SweepRow {
            step: k,
            phi: obs.liquid_fraction,
            energy_per_bubble: obs.energy_per_bubble,
            n_borders: obs.n_borders,
            mean_border_area: obs.mean_border_area,
            max_border_area: obs.max_border_area,
            pred_border_area: 0.5 * obs.bubble_area_mean * phi / (1.0 - phi),
            merges: 0,
            splits: 0,
            detachments: 0,
            min_film_length: obs.min_film_length,
            osmotic_pressure: obs.osmotic_pressure,
            iterations: rep.iterations,
            converged: rep.converged(),
            valid: val.is_valid(),
            max_area_error: rep.max_area_error,
            wall_time_s: t0.elapsed().as_secs_f64(),
        };
        on_row(&row, net);
        if !rep.converged() {
            return SweepStop::SolveFailed { phi, termination: format!("{:?}", rep.termination) };
        }
        if !val.is_valid() {
            return SweepStop::Invalid {
                phi,
                defects: val.defects.iter().map(|d| format!("{d:?}")).collect(),
            };
        }
        if let Some((edge, length)) = shortest_film(net) {
            if length < params.critical_length {
                return SweepStop::FilmBelowCritical { phi, edge, length };
            }
        }
    }
    SweepStop::Completed
}

/// Counts of topological events.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct EventCounts {
    pub merges: usize,
    pub splits: usize,
    pub detachments: usize,
}

/// Why [`solve_with_merges`] could not go on.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum TopologyStop {
    #[error("topological change not handled at film {edge}: {message}")]
    Unhandled { edge: u32, message: String },
    #[error("more than {max} events in one solve")]
    TooMany { max: usize },
}

/// Largest number of merges within one solve before giving up.
pub const MAX_EVENTS_PER_SOLVE: usize = 10_000;

/// Solve, and whenever a film's chord falls below `lc` during the solve, merge the borders
/// across it ([`crate::network::merge::wet_merge`]) and solve again. Returns the last solve's
/// report and the events made.
pub fn solve_with_merges(
    net: &mut Network,
    tensions: &Tensions,
    params: &SolverParams,
    lc: Real,
) -> (solver::SolveReport, EventCounts, Option<TopologyStop>) {
    let p = SolverParams { film_stop: lc, ..params.clone() };
    let mut events = EventCounts::default();
    loop {
        let rep = solver::minimise(net, tensions, &p);
        let solver::Termination::FilmBelowCritical { edge, .. } = rep.termination else {
            return (rep, events, None);
        };
        if events.merges >= MAX_EVENTS_PER_SOLVE {
            return (rep, events, Some(TopologyStop::TooMany { max: MAX_EVENTS_PER_SOLVE }));
        }
        match crate::network::merge::wet_merge(net, EdgeId(edge)) {
            Ok(_) => events.merges += 1,
            Err(e) => {
                return (
                    rep,
                    events,
                    Some(TopologyStop::Unhandled { edge, message: e.to_string() }),
                )
            }
        }
    }
}
