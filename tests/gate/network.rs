//! Network structure: invariants of the builders, Euler's formula on the torus, seeded
//! determinism of the perturbation, Voronoi-built dry networks.

use wetfoam::network::{hex, perturb::perturb, voronoi, EdgeId, EdgeKind, Network};

fn counts(net: &Network) -> (usize, usize, usize) {
    (net.n_vertices(), net.n_edges(), net.faces.len())
}

#[test]
fn hexagonal_builders_satisfy_invariants() {
    for (m, n) in [(1, 1), (2, 3), (16, 16)] {
        let dry = hex::dry_network(1.0, m, n);
        dry.check_invariants().expect("dry invariants");
        let nb = (m * n) as usize;
        assert_eq!(counts(&dry), (2 * nb, 3 * nb, nb));
        let wet = hex::wet_network(1.0, m, n, 0.05, 0.3).expect("decorates");
        wet.check_invariants().expect("wet invariants");
        // Every dry vertex became a triangle: 3 corners, 3 sides, one border.
        assert_eq!(counts(&wet), (6 * nb, 9 * nb, 3 * nb));
        assert_eq!(wet.n_bubbles(), nb);
        let films = (0..wet.n_edges())
            .filter(|&e| wet.edge_kind(EdgeId(e as u32)) == EdgeKind::Film)
            .count();
        assert_eq!(films, 3 * nb);
        // Euler characteristic of the torus: V - E + F = 0.
        let (v, e, f) = counts(&wet);
        assert_eq!(v as i64 - e as i64 + f as i64, 0);
    }
}

#[test]
fn wet_builder_sets_the_liquid_fraction_and_keeps_targets() {
    let wet = hex::wet_network(2.0, 4, 4, 0.07, 0.3).expect("decorates");
    let targets: Vec<f64> = wet.faces.iter().filter_map(|f| f.target()).collect();
    assert!(targets.iter().all(|&t| t == 2.0));
    let phi = 1.0 - targets.iter().sum::<f64>() / wet.lattice.area();
    assert!((phi - 0.07).abs() < 1e-14);
}

#[test]
fn perturbation_is_seeded_and_keeps_invariants() {
    let base = hex::wet_network(1.0, 3, 3, 0.05, 0.3).expect("decorates");
    let mut a = base.clone();
    let mut b = base.clone();
    let mut c = base.clone();
    perturb(&mut a, 0.01, 0.05, 7);
    perturb(&mut b, 0.01, 0.05, 7);
    perturb(&mut c, 0.01, 0.05, 8);
    assert_eq!(a, b, "same seed, same start, bit for bit");
    assert_ne!(a, c);
    a.check_invariants().expect("invariants after perturbation");
    for (x, y) in a.positions.iter().zip(&base.positions) {
        assert!((x - y).norm() <= 0.01);
    }
}

#[test]
fn voronoi_dry_network_satisfies_invariants() {
    let lat = wetfoam::math::Lattice::new(
        wetfoam::math::Vec2::new(20.0, 0.0),
        wetfoam::math::Vec2::new(0.0, 20.0),
    );
    let pts = voronoi::poisson_points(&lat, 400, 3);
    let vd = voronoi::periodic_voronoi(&lat, &pts).expect("voronoi");
    let net = Network::dry_from_graph(&vd.graph);
    net.check_invariants().expect("invariants");
    assert_eq!(net.n_bubbles(), 400);
    // Mean number of sides is exactly 6 on the torus.
    let sides: usize = net.faces.iter().map(|f| net.loop_iter(f.loops[0]).count()).sum();
    assert_eq!(sides, 6 * 400);
}
