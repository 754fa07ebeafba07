//! Run one scene: build, perturb, minimise, check validity, observe.
//!
//! Hexagonal scenes are built directly. Voronoi scenes (issue 3) are built as a periodic
//! Voronoi tessellation ([`crate::network::disorder::voronoi_dry`]) relaxed dry with T1s to
//! a certified minimum ([`crate::topology::relax_dry`]); a dry scene reports that state, a wet
//! one decorates it with triangular borders at the scene's `phi`
//! ([`crate::network::decorate::wet_from_dry`], PB sides at [`decoration_alpha`]), perturbs
//! and solves at fixed topology (wet topological changes are issue 4).

use super::scene::{FoamSpec, Scene};
use crate::energy::Tensions;
use crate::math::Real;
use crate::network::{
    decorate, disorder, hex, order::repair_vertex_order, perturb::perturb, Network,
};
use crate::observe::{self, observe, Observables};
use crate::solver::{self, validity, SolveReport, SolverParams};
use crate::topology::{self, RelaxReport, TopologyParams};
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
    /// `p = R21 / <R^2>^(1/2) - 1` of the target areas (0 for hexagons).
    pub polydispersity: Real,
    /// Energy per unit box area (units `2 gamma_f = 1`).
    pub energy_per_area: Real,
    /// Mean number of sides of the bubbles (6 for a dry foam).
    pub mean_sides: Real,
    /// T1s of the dry relaxation (0 without one).
    pub t1_count: usize,
}

/// Everything a run produced.
pub struct RunOutcome {
    pub network: Network,
    pub report: SolveReport,
    /// The dry relaxation of a Voronoi scene (`None` for hexagonal scenes).
    pub relax: Option<RelaxReport>,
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

/// Build the scene's start state (before perturbation). A Voronoi scene's start is its
/// relaxed dry foam (decorated at `phi` for a wet scene), which takes a full dry relaxation.
pub fn build(scene: &Scene) -> Result<Network, String> {
    match scene.foam {
        FoamSpec::Hexagonal { cells: [m, n] } => match scene.phi {
            None => Ok(hex::dry_network(scene.bubble_area, m, n)),
            Some(phi) => {
                hex::wet_network(scene.bubble_area, m, n, phi, decoration_alpha(scene.theta()))
                    .ok_or_else(|| format!("cannot decorate the hexagonal foam at phi = {phi}"))
            }
        },
        FoamSpec::Voronoi { .. } => {
            let (dry, relax) = relaxed_dry(scene)?;
            if !relax.converged() {
                return Err(format!(
                    "dry relaxation of the Voronoi foam did not converge: {:?} after {} rounds",
                    relax.termination, relax.rounds
                ));
            }
            match scene.phi {
                None => Ok(dry),
                Some(phi) => decorate_dry(scene, &dry, phi),
            }
        }
    }
}

/// The unrelaxed dry Voronoi foam of a Voronoi scene, scaled to its mean bubble area.
pub fn voronoi_start(scene: &Scene) -> Result<Network, String> {
    let FoamSpec::Voronoi { disorder, .. } = &scene.foam else {
        return Err(format!("{}: not a Voronoi scene", scene.file));
    };
    let mut net = disorder::voronoi_dry(disorder).map_err(|e| e.to_string())?;
    if scene.bubble_area != 1.0 {
        let s = scene.bubble_area.sqrt();
        net.lattice = net.lattice.scaled(s);
        for x in &mut net.positions {
            *x *= s;
        }
        for f in &mut net.faces {
            if let crate::network::FaceKind::Bubble { target } = &mut f.kind {
                *target *= scene.bubble_area;
            }
        }
    }
    Ok(net)
}

/// The topology parameters of a Voronoi scene (`L_c` scaled by `sqrt(bubble_area)`).
pub fn topology_params(scene: &Scene) -> TopologyParams {
    let lc = match scene.foam {
        FoamSpec::Voronoi { critical_length, .. } => critical_length,
        FoamSpec::Hexagonal { .. } => super::scene::DEFAULT_CRITICAL_LENGTH,
    };
    TopologyParams::with_critical_length(lc * scene.bubble_area.sqrt())
}

/// Build a Voronoi scene's dry foam and relax it: with T1s ([`topology::relax_dry`]) when
/// `topology.enabled`, else by one plain solve (reported as a relaxation without T1s).
pub fn relaxed_dry(scene: &Scene) -> Result<(Network, RelaxReport), String> {
    let mut net = voronoi_start(scene)?;
    let dry = Tensions::from_theta(0.0);
    // The dry relaxation is certified with the scene's tolerances whatever phi is.
    let params: SolverParams = scene.solver.clone();
    let relax = if scene.topology {
        topology::relax_dry(&mut net, &dry, &params, &topology_params(scene))
            .map_err(|e| format!("dry relaxation: {e}"))?
    } else {
        let solve = solver::minimise(&mut net, &dry, &params);
        let converged = solve.converged();
        RelaxReport {
            termination: if converged {
                topology::RelaxTermination::Converged
            } else {
                topology::RelaxTermination::SolverFailed { termination: solve.termination.clone() }
            },
            t1_count: 0,
            rounds: 1,
            iterations: solve.iterations,
            stages: 1,
            min_film_length: (0..net.n_edges() as u32)
                .map(|e| net.edge_length(crate::network::EdgeId(e)))
                .fold(Real::INFINITY, Real::min),
            max_t1_area_change: 0.0,
            max_t1_area_ratio: 0.0,
            wall_time_s: solve.wall_time_s,
            solve,
        }
    };
    Ok((net, relax))
}

/// Decorate a relaxed dry foam with triangular borders at liquid fraction `phi`.
pub fn decorate_dry(scene: &Scene, dry: &Network, phi: Real) -> Result<Network, String> {
    decorate::wet_from_dry(dry, phi, decoration_alpha(scene.theta()))
        .ok_or_else(|| format!("cannot decorate the relaxed Voronoi foam at phi = {phi}"))
}

/// Apply the scene's `[perturb]` to a start state: vertices moved by up to `amplitude` times
/// the shortest chord, half-angles bent, both from the scene's seed; vertex order repaired.
pub fn perturb_start(scene: &Scene, net: &mut Network) {
    if scene.perturb.amplitude > 0.0 || scene.perturb.alpha_amplitude > 0.0 {
        let d = scene.perturb.amplitude * net.shortest_chord();
        perturb(net, d, scene.perturb.alpha_amplitude, scene.perturb.seed);
        repair_vertex_order(net, START_GAP);
    }
}

/// The start of a sweep: the scene built at its `phi` and perturbed as it says (the
/// ordered-instability protocol: a lattice displaced just above phi0), not solved.
pub fn sweep_start(scene: &Scene) -> Result<Network, String> {
    let mut net = build(scene)?;
    perturb_start(scene, &mut net);
    Ok(net)
}

/// Build, perturb and solve a scene.
pub fn run(scene: &Scene) -> Result<RunOutcome, String> {
    let t0 = Instant::now();
    let tensions = Tensions::from_theta(scene.theta());
    let (mut net, relax) = match scene.foam {
        FoamSpec::Hexagonal { .. } => (build(scene)?, None),
        FoamSpec::Voronoi { .. } => {
            let (dry, relax) = relaxed_dry(scene)?;
            match scene.phi {
                // A dry Voronoi scene is its relaxation: no perturbation, no second solve.
                None => {
                    return Ok(finish(scene, dry, relax.solve.clone(), Some(relax), &tensions, t0));
                }
                Some(phi) => {
                    if !relax.converged() {
                        return Err(format!(
                            "dry relaxation of the Voronoi foam did not converge: {:?} after {} rounds",
                            relax.termination, relax.rounds
                        ));
                    }
                    (decorate_dry(scene, &dry, phi)?, Some(relax))
                }
            }
        }
    };
    perturb_start(scene, &mut net);
    let report = solver::minimise(&mut net, &tensions, &scene.solver);
    Ok(finish(scene, net, report, relax, &tensions, t0))
}

/// Check, observe and summarise a solved state.
fn finish(
    scene: &Scene,
    net: Network,
    report: SolveReport,
    relax: Option<RelaxReport>,
    tensions: &Tensions,
    t0: Instant,
) -> RunOutcome {
    let validity = validity::check(&net);
    let observables = observe(&net, tensions, &report.pressures);
    let wall = t0.elapsed().as_secs_f64();
    let converged = report.converged() && relax.as_ref().is_none_or(|r| r.converged());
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
        converged,
        valid: validity.is_valid(),
        certified_minimum: report.certified(),
        // A dry Voronoi run is its relaxation: all its Newton iterations.
        iterations: match (&relax, scene.phi) {
            (Some(r), None) => r.iterations,
            _ => report.iterations,
        },
        max_force_residual: report.max_force_residual,
        max_area_error: report.max_area_error,
        wall_time_s: wall,
        termination: format!("{:?}", report.termination),
        defects: validity.defects.iter().map(|d| format!("{d:?}")).collect(),
        n_borders: observables.n_borders,
        regularisations: report.regularisations,
        polydispersity: observe::foam_polydispersity(&net),
        energy_per_area: observe::energy_per_area(&net, tensions),
        mean_sides: observe::mean_sides(&net),
        t1_count: relax.as_ref().map_or(0, |r| r.t1_count),
    };
    RunOutcome { network: net, report, relax, observables, validity, summary }
}
