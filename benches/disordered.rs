use wetfoam::energy::Tensions;
use wetfoam::network::disorder::*;
use wetfoam::observe;
use wetfoam::solver::SolverParams;
use wetfoam::topology::{relax_dry, TopologyParams};

fn main() {
    faer::set_global_parallelism(faer::Par::Seq);
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(400);
    let kind = args.get(2).cloned().unwrap_or("cells".into());
    let par: f64 = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(0.0);
    let seed: u64 = args.get(4).and_then(|s| s.parse().ok()).unwrap_or(1);
    let (points, areas) = match kind.as_str() {
        "cells" => (PointProcess::Poisson, AreaDistribution::Cells),
        "hc" => (PointProcess::HardCore { min_distance: par }, AreaDistribution::Cells),
        "ln" => (PointProcess::Poisson, AreaDistribution::Lognormal { sigma: par }),
        "bi" => (PointProcess::Poisson, AreaDistribution::Bidisperse { ratio: par, fraction: 0.3 }),
        _ => panic!(),
    };
    let spec = DisorderSpec { n_bubbles: n, seed, points, areas };
    let mut net = voronoi_dry(&spec).unwrap();
    let t = Tensions::from_theta(0.0);
    let params = SolverParams::default();
    let topo = TopologyParams::default();
    let sweeps: usize = std::env::var("SWEEPS").ok().and_then(|s| s.parse().ok()).unwrap_or(0);
    let out = net.outgoing();
    for _ in 0..sweeps {
        for v in 0..net.n_vertices() {
            let x = net.positions[v];
            let nb: Vec<_> = out[v].iter().map(|&o| x + net.chord(o)).collect();
            let mut y = x;
            for _ in 0..5 {
                let (mut s, mut w) = (wetfoam::math::Vec2::zeros(), 0.0);
                for q in &nb { let d = (q - y).norm().max(1e-12); s += q / d; w += 1.0 / d; }
                y = s / w;
            }
            net.positions[v] = y;
        }
    }
    println!("after sweeps: max area err {:e}", net.face_areas().iter().zip(net.faces.iter()).map(|(a,f)| (a/f.target().unwrap()-1.0).abs()).fold(0.0,f64::max));
    let rep = relax_dry(&mut net, &t, &params, &topo).unwrap();
    let ch = observe::dry_checks(&net, &t, &rep.solve.pressures);
    println!("{:?} t1 {} rounds {} its {} stages {} time {:.3} certified {} res {:.2e}",
        rep.termination, rep.t1_count, rep.rounds, rep.iterations, rep.stages, rep.wall_time_s, rep.certified(), rep.solve.max_force_residual);
    println!("{:?}", ch);
    println!("p {} c {} ", observe::foam_polydispersity(&net), observe::kraynik_c(&net, &t));
    net.check_invariants().unwrap();
    println!("valid {:?}", wetfoam::solver::validity::check(&net).defects.len());
    let theta = 6.26f64.to_radians();
    let tw = Tensions::from_theta(theta);
    for phi in [0.03, 0.06, 0.09] {
        let mut w = wetfoam::network::decorate::wet_from_dry(&net, phi, (std::f64::consts::PI / 6.0 - theta).max(0.0)).unwrap();
        w.check_invariants().unwrap();
        let r = wetfoam::solver::minimise(&mut w, &tw, &params);
        let v = wetfoam::solver::validity::check(&w);
        let o = observe::observe(&w, &tw, &r.pressures);
        println!("wet phi {phi}: {:?} its {} res {:.2e} cert {} valid {} ({:?}) minfilm {:.2e} E/bubble {:.6} E(1+p)/.. {:.6} t {:.2}", r.termination, r.iterations, r.max_force_residual, r.certified(), v.is_valid(), v.defects.first(), o.min_film_length, o.energy_per_bubble, o.energy_per_bubble*(1.0+observe::foam_polydispersity(&w)), r.wall_time_s);
    }
}
