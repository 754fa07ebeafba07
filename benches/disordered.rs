//! Dry relaxation of Poisson-Voronoi foams to a certified minimum (issue 3): the periodic
//! Voronoi tessellation of `N` seeded Poisson points, cell areas as targets, relaxed with T1s
//! by [`wetfoam::topology::relax_dry`] until no film is shorter than `L_c = 1e-4` and the
//! state is certified a strict local minimum.
//!
//! `cargo bench --bench disordered` measures N = 100, 400 and 1500 (the paper's size; the
//! issue's target is 2 s on one core). The cost against N is measured at five sizes; the two
//! large ones (4000, 10^4) run only with `WETFOAM_BENCH_LARGE=1`. Building the Voronoi foam
//! is outside the timed region (a few ms). Medians of one run (December 2026, shared 2-core
//! machine): 12.3 ms, 207 ms, 1.57 s, 4.99 s and 25.9 s for N = 100, 400, 1500, 4000 and
//! 10^4 (about N^1.5 from 400 on); more in the module doc of [`wetfoam::topology`]. At 10^4
//! the default force
//! tolerance (1e-12 E/N) is below the round-off floor of the geometry: that size is relaxed
//! at `tolerance = 1e-11`.

use criterion::{criterion_group, criterion_main, BatchSize, BenchmarkId, Criterion};
use std::time::Duration;
use wetfoam::energy::Tensions;
use wetfoam::network::disorder::{voronoi_dry, AreaDistribution, DisorderSpec, PointProcess};
use wetfoam::network::Network;
use wetfoam::solver::SolverParams;
use wetfoam::topology::{relax_dry, TopologyParams};

/// The seed of every benchmarked foam.
const SEED: u64 = 1;

fn foam(n: usize) -> Network {
    let spec = DisorderSpec {
        n_bubbles: n,
        seed: SEED,
        points: PointProcess::Poisson,
        areas: AreaDistribution::Cells,
    };
    voronoi_dry(&spec).expect("Voronoi foam builds")
}

fn relax(mut net: Network) -> Network {
    let mut params = SolverParams::default();
    if net.n_bubbles() >= 10_000 {
        params.tolerance = 1e-11;
    }
    let report =
        relax_dry(&mut net, &Tensions::from_theta(0.0), &params, &TopologyParams::default())
            .expect("relaxes");
    assert!(report.converged() && report.certified(), "{:?}", report.termination);
    net
}

fn dry_relaxation(c: &mut Criterion) {
    faer::set_global_parallelism(faer::Par::Seq);
    let mut sizes = vec![100usize, 400, 1500];
    if std::env::var_os("WETFOAM_BENCH_LARGE").is_some() {
        sizes.extend([4000, 10_000]);
    }
    let mut group = c.benchmark_group("dry_relaxation_poisson_voronoi");
    group.sample_size(10);
    for n in sizes {
        // Ten samples of the slowest size take about ten relaxations.
        group.measurement_time(Duration::from_secs_f64(1.0 + 0.01 * n as f64));
        group.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, &n| {
            b.iter_batched(|| foam(n), relax, BatchSize::LargeInput)
        });
    }
    group.finish();
}

/// One step of a wet sweep with events (issue 4/5): a relaxed Poisson-Voronoi foam
/// decorated at phi = 0.001 (theta = 6.26 deg) and solved there with events, then moved to
/// phi = 0.002 by [`wetfoam::sweep::sweep`] (one step: box growth, solve, events). Setup
/// (relaxation, decoration, first solve) is outside the timed region. N = 100, 400 and 1500
/// (the paper's size). Medians of 3 measured by `REPORT.md`'s timing section (December 2026,
/// after the local event solves, the fast stops of hopeless merges and the holds at the end
/// of a step): 0.06 s, 0.49 s and 4.26 s; this bench in one run on the shared machine:
/// 49.6 ms, 463 ms and 5.76 s (before them: 0.31 s, 11.8 s, and the 1500-bubble start at
/// 0.001 did not finish in 200 s). With films caught by their floors in one Newton step and
/// undone merges resuming their converged state (the next stop), one run: 29.5 ms, 181 ms and
/// 1.55 s; the report's medians 0.05 s, 0.25 s and 2.08 s. With local solves that visit
/// only their region, known holds not located and collapsing films held before the step
/// (the stop after), one run: 39.0 ms, 184 ms and 635 ms; the report's medians 0.03 s,
/// 0.16 s and 0.63 s. With the floors' multipliers warm-started, no empty floors in local
/// solves and 4-ring regions from about 1200 bubbles (December 2026), one run: 42.2 ms,
/// 244 ms and 1.28 s; the report's medians 0.04 s, 0.21 s and 1.26 s. This early step got
/// slower (the wider regions' local solves at 1500 bubbles, where the events are holds);
/// the steps past phi = 0.03 got faster (two steps from 0.034 and two from 0.051: 90 s
/// against 178 s).
fn sweep_step(c: &mut Criterion) {
    use wetfoam::sweep::{self, SweepParams};
    faer::set_global_parallelism(faer::Par::Seq);
    let sizes = [100usize, 400, 1500];
    let theta = 6.26_f64.to_radians();
    let t = Tensions::from_theta(theta);
    let mut group = c.benchmark_group("sweep_step_poisson_voronoi");
    group.sample_size(10);
    for n in sizes {
        let dry = relax(foam(n));
        let alpha = wetfoam::harness::run::decoration_alpha(theta);
        let mut start =
            wetfoam::network::decorate::wet_from_dry(&dry, 0.001, alpha).expect("decorates");
        let params =
            SweepParams { phi_start: 0.001, phi_end: 0.002, step: 0.001, ..SweepParams::default() };
        // Step 0: the decorated foam solved at 0.001 (with its events).
        let first = SweepParams { phi_end: 0.001, ..params.clone() };
        let stop = sweep::sweep(&mut start, &t, &first, |_, _| {});
        if stop != sweep::SweepStop::Completed {
            // Measured at N = 1500 (seed 1): Cycle { a: 94, b: 97, times: 4 }.
            eprintln!(
                "sweep_step N = {n}: the start at phi = 0.001 does not solve: {stop:?}; skipped"
            );
            continue;
        }
        group.measurement_time(Duration::from_secs_f64(1.0 + 0.005 * n as f64));
        group.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            b.iter_batched(
                || start.clone(),
                |mut net| {
                    let p = SweepParams { start_index: 1, ..params.clone() };
                    sweep::sweep(&mut net, &t, &p, |_, _| {})
                },
                BatchSize::LargeInput,
            )
        });
    }
    group.finish();
}

criterion_group!(benches, dry_relaxation, sweep_step);
criterion_main!(benches);
