//! Hot paths of the Princen scenes: assembly, one KKT factorisation, whole solves of the
//! minimal cell and of the 16 x 16 lattice from a 5 % perturbation (issue 2 targets: 1 ms and
//! 50 ms on one core).

use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use std::hint::black_box;
use wetfoam::energy::{assemble, Dofs, Level, Tensions};
use wetfoam::harness::princen;
use wetfoam::harness::run;
use wetfoam::network::{perturb::perturb, Network, VertexId};
use wetfoam::solver::{self, SolverParams};

fn start(cells: u32, theta_deg: f64, phi: f64) -> (Network, Tensions) {
    let sc = princen::hex_scene(theta_deg, Some(phi), cells, Some((0.05, 1)));
    let mut net = run::build(&sc).expect("builds");
    let d = sc.perturb.amplitude * net.shortest_chord();
    perturb(&mut net, d, sc.perturb.alpha_amplitude, sc.perturb.seed);
    (net, Tensions::from_theta(theta_deg.to_radians()))
}

fn solves(c: &mut Criterion) {
    faer::set_global_parallelism(faer::Par::Seq);
    let mut g = c.benchmark_group("solve");
    for (name, cells) in [("cell", 1u32), ("lattice16", 16)] {
        let (net, t) = start(cells, 6.26, 0.05);
        for certify in [false, true] {
            let params = SolverParams { certify, ..SolverParams::default() };
            let id = format!("{name}/{}", if certify { "certified" } else { "to_tolerance" });
            g.bench_function(id, |b| {
                b.iter_batched(
                    || net.clone(),
                    |mut n| {
                        let r = solver::minimise(&mut n, &t, &params);
                        assert!(r.converged());
                        black_box(r.energy)
                    },
                    BatchSize::SmallInput,
                )
            });
        }
    }
    g.finish();
}

fn kernels(c: &mut Criterion) {
    faer::set_global_parallelism(faer::Par::Seq);
    let (net, t) = start(16, 6.26, 0.05);
    let dofs = Dofs::new(&net, &t, VertexId(0));
    let p = vec![0.3; dofs.m()];
    c.bench_function("assemble_hessian/lattice16", |b| {
        b.iter(|| black_box(assemble(&net, &dofs, Level::Hessian, Some(&p)).energy))
    });
    let asm = assemble(&net, &dofs, Level::Hessian, Some(&p));
    let n = dofs.n;
    let m = dofs.m();
    let mut t3 = asm.hess.clone();
    for &(r, col, v) in &asm.jac {
        t3.push((n + r, col, v));
    }
    for r in 0..m {
        t3.push((n + r, n + r, 0.0));
    }
    let rhs = vec![1.0; n + m];
    let mut s = wetfoam::solver::linalg::SymmetricSolver::new();
    c.bench_function("kkt_factor_solve/lattice16", |b| {
        b.iter(|| black_box(s.solve_kkt(n + m, n, &t3, &rhs, true).map(|x| x.1.residual)))
    });
}

/// The crossing check of every accepted step at theta = 0 ([`SolverParams::crossing_stop`])
/// on the 1500-bubble state of `reference-data/states/` (3.62 deg, phi = 0.213, 13 500
/// arcs), against one assembly of its Hessian at the same size.
fn crossings(c: &mut Criterion) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("reference-data/states/theta3.62-1500-phi0.213.json");
    let state = wetfoam::io::state::load(&path).expect("the 1500-bubble state loads");
    let net = state.network;
    let t = state.physics.tensions();
    c.bench_function("crossing_pairs/1500", |b| {
        b.iter(|| black_box(solver::validity::crossing_pairs(&net, 16).len()))
    });
    let dofs = Dofs::new(&net, &t, VertexId(0));
    let p = vec![0.3; dofs.m()];
    c.bench_function("assemble_hessian/1500", |b| {
        b.iter(|| black_box(assemble(&net, &dofs, Level::Hessian, Some(&p)).energy))
    });
}

fn voronoi(c: &mut Criterion) {
    use wetfoam::math::{Lattice, Vec2};
    use wetfoam::network::voronoi;
    for n in [1500usize, 10_000] {
        let l = (n as f64).sqrt();
        let lat = Lattice::new(Vec2::new(l, 0.0), Vec2::new(0.0, l));
        let pts = voronoi::poisson_points(&lat, n, 1);
        c.bench_function(&format!("periodic_voronoi/{n}"), |b| {
            b.iter(|| black_box(voronoi::periodic_voronoi(&lat, &pts).map(|d| d.graph.edges.len())))
        });
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = solves, kernels, crossings, voronoi
}
criterion_main!(benches);
