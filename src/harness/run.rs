//! Run one scene: build, perturb, minimise, check validity, observe.

use super::scene::{FoamSpec, Scene};
use crate::energy::Tensions;
use crate::math::Real;
use crate::network::{hex, order::repair_vertex_order, perturb::perturb, Network};
use crate::observe::{observe, Observables};
use crate::solver::{self, validity, SolveReport};
use serde::Serialize;
use std::time::Instant;

/// The JSON summary of a run (the command-line contract: keep the field names stable).
#[derive(Clone, Debug, Serialize)]
pub struct RunSummary {
    pub scene: String,
    pub n_bubbles: usize,
    pub theta_deg: Real,
    pub gamma: Real,
    pub phi: Real,
    pub bubble_area_mean: Real,
    pub energy_per_bubble: Real,
    pub osmotic_pressure: Real,
    pub min_film_length: Real,
    pub converged: bool,
    pub valid: bool,
    pub certified_minimum: bool,
    pub iterations: usize,
    pub max_force_residual: Real,
    pub max_area_error: Real,
    pub wall_time_s: Real,
    pub termination: String,
    pub defects: Vec<String>,
    pub n_borders: usize,
    pub regularisations: usize,
}

/// Everything a run produced.
pub struct RunOutcome {
    pub network: Network,
    pub report: SolveReport,
    pub observables: Observables,
    pub validity: validity::Validity,
    pub summary: RunSummary,
}

/// Opening left between swapped tangents of a perturbed start when they are put back in
/// order (radians): small against the perturbation, large against round-off.
const START_GAP: Real = 1e-3;

/// Initial PB-side half-angle for decorated three-fold vertices: the sides leave the
/// 120-degree films at the contact angle, `alpha0 = pi/6 - theta`.
pub fn decoration_alpha(theta: Real) -> Real {
    (std::f64::consts::PI / 6.0 - theta).max(0.0)
}

/// Build the scene's start state (before perturbation).
pub fn build(scene: &Scene) -> Result<Network, String> {
    match scene.foam {
        FoamSpec::Hexagonal { cells: [m, n] } => match scene.phi {
            None => Ok(hex::dry_network(scene.bubble_area, m, n)),
            Some(phi) => {
                hex::wet_network(scene.bubble_area, m, n, phi, decoration_alpha(scene.theta()))
                    .ok_or_else(|| format!("cannot decorate the hexagonal foam at phi = {phi}"))
            }
        },
    }
}

/// Build, perturb and solve a scene.
pub fn run(scene: &Scene) -> Result<RunOutcome, String> {
    let t0 = Instant::now();
    let mut net = build(scene)?;
    let tensions = Tensions::from_theta(scene.theta());
    if scene.perturb.amplitude > 0.0 || scene.perturb.alpha_amplitude > 0.0 {
        let d = scene.perturb.amplitude * net.shortest_chord();
        perturb(&mut net, d, scene.perturb.alpha_amplitude, scene.perturb.seed);
        repair_vertex_order(&mut net, START_GAP);
    }
    let report = solver::minimise(&mut net, &tensions, &scene.solver);
    let validity = validity::check(&net);
    let observables = observe(&net, &tensions, &report.pressures);
    let wall = t0.elapsed().as_secs_f64();
    let summary = RunSummary {
        scene: scene.name.clone(),
        n_bubbles: observables.n_bubbles,
        theta_deg: scene.theta_deg,
        gamma: tensions.side,
        phi: observables.liquid_fraction,
        bubble_area_mean: observables.bubble_area_mean,
        energy_per_bubble: observables.energy_per_bubble,
        osmotic_pressure: observables.osmotic_pressure,
        min_film_length: observables.min_film_length,
        converged: report.converged(),
        valid: validity.is_valid(),
        certified_minimum: report.certified(),
        iterations: report.iterations,
        max_force_residual: report.max_force_residual,
        max_area_error: report.max_area_error,
        wall_time_s: wall,
        termination: format!("{:?}", report.termination),
        defects: validity.defects.iter().map(|d| format!("{d:?}")).collect(),
        n_borders: observables.n_borders,
        regularisations: report.regularisations,
    };
    Ok(RunOutcome { network: net, report, observables, validity, summary })
}
