//! Timing of the dry relaxation of Poisson-Voronoi foams: `cargo run --release --example
//! dry_relax -- N [N ...]` prints wall time, T1s, rounds, Newton iterations, energy and c.
use wetfoam::energy::Tensions;
use wetfoam::network::disorder::{voronoi_dry, AreaDistribution, DisorderSpec, PointProcess};
use wetfoam::solver::SolverParams;
use wetfoam::topology::{relax_dry, TopologyParams};

fn main() {
    faer::set_global_parallelism(faer::Par::Seq);
    let sizes: Vec<usize> = std::env::args().skip(1).map(|a| a.parse().expect("a size")).collect();
    for n in sizes {
        let spec = DisorderSpec {
            n_bubbles: n,
            seed: std::env::var("SEED").ok().and_then(|s| s.parse().ok()).unwrap_or(1),
            points: PointProcess::Poisson,
            areas: AreaDistribution::Cells,
        };
        let mut net = voronoi_dry(&spec).expect("Voronoi foam builds");
        let t = Tensions::from_theta(0.0);
        let mut params = SolverParams::default();
        if n >= 10_000 {
            params.tolerance = 1e-11;
        }
        let cpu0 = cpu_time();
        let rep = relax_dry(&mut net, &t, &params, &TopologyParams::default()).expect("relaxes");
        let c = wetfoam::observe::kraynik_c(&net, &t);
        println!(
            "N {n:6} {:8.3} s cpu {:7.2} s  T1 {:4} rounds {:4} iterations {:5}  E {:.10} c {:.6} {:?} certified {}",
            rep.wall_time_s,
            cpu_time() - cpu0,
            rep.t1_count,
            rep.rounds,
            rep.iterations,
            rep.solve.energy,
            c,
            rep.termination,
            rep.certified()
        );
    }
}

/// User + system CPU time of this process, seconds (from /proc/self/stat, 10 ms ticks).
fn cpu_time() -> f64 {
    let s = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let rest = s.rsplit(')').next().unwrap_or("");
    let f: Vec<&str> = rest.split_whitespace().collect();
    let tick = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    (tick(11) + tick(12)) / 100.0
}
