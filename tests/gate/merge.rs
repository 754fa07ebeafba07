//! The wet merge (issue 4, first event): invariants, targets and the liquid area survive it,
//! and the re-solve restores every area.

use wetfoam::energy::Tensions;
use wetfoam::harness::princen;
use wetfoam::network::{merge, EdgeId, EdgeKind};
use wetfoam::solver::{self, validity, SolverParams};

/// After the re-solve, areas are on target to the solver's tolerance.
const AREA_RTOL: f64 = 1e-12;

#[test]
fn merging_a_short_film_keeps_invariants_and_areas() {
    faer::set_global_parallelism(faer::Par::Seq);
    let theta = 10.0_f64;
    let th = theta.to_radians();
    let phi = 0.5 * (wetfoam::harness::theory::phi0(th) + wetfoam::harness::theory::phim(th));
    let mut net = princen::solve(theta, phi, 4, None).expect("solves").network;
    let targets: Vec<f64> = net.faces.iter().filter_map(|f| f.target()).collect();
    let n_borders = net.faces.iter().filter(|f| !f.is_bubble()).count();
    let film = (0..net.n_edges() as u32)
        .map(EdgeId)
        .find(|&e| net.edge_kind(e) == EdgeKind::Film)
        .expect("a film");
    let len = net.edge_length(film);
    let ev = merge::wet_merge(&mut net, film, 0.0).expect("merges");
    assert_ne!(ev.borders[0], ev.borders[1]);
    net.check_invariants().expect("invariants after the merge");
    let after: Vec<f64> = net.faces.iter().filter_map(|f| f.target()).collect();
    assert_eq!(after, targets, "targets never change");
    assert_eq!(net.faces.iter().filter(|f| !f.is_bubble()).count(), n_borders - 1);
    // Right after the event: the joined arcs are bent to keep A and B on target, so every
    // bubble area is exact to round-off (a sum of O(10) terms of size O(A)).
    let areas = net.face_areas();
    let worst = net
        .faces
        .iter()
        .zip(&areas)
        .filter_map(|(f, a)| f.target().map(|t| (a - t).abs() / t))
        .fold(0.0, f64::max);
    eprintln!("film {len:e}: worst area error right after the merge {worst:e}");
    assert!(worst < AREA_RTOL, "{worst:e}");
    let t = Tensions::from_theta(th);
    let rep = solver::minimise(&mut net, &t, &SolverParams::default());
    assert!(rep.converged(), "{:?}", rep.termination);
    assert!(rep.max_area_error <= AREA_RTOL);
    let v = validity::check(&net);
    assert!(v.is_valid(), "{:?}", v.defects);
    net.check_invariants().expect("invariants after the re-solve");
}
