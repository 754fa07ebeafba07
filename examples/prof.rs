use std::time::Instant;
use wetfoam::energy::{assemble, Dofs, Level, Tensions};
use wetfoam::network::{hex, VertexId};
fn main() {
    faer::set_global_parallelism(faer::Par::Seq);
    let th = 6.26f64.to_radians();
    let t = Tensions::from_theta(th);
    let mut net = hex::wet_network(1.0, 16, 16, 0.05, std::f64::consts::PI / 6.0 - th).unwrap();
    let d = 0.05 * net.mean_film_length();
    wetfoam::network::perturb::perturb(&mut net, d, 0.05, 1);
    let mut p = wetfoam::solver::SolverParams::default();
    p.certify = false;
    let reps: usize = std::env::var("REPS").ok().and_then(|s| s.parse().ok()).unwrap_or(1);
    let base = net.clone();
    let t0 = Instant::now();
    let mut rep = wetfoam::solver::minimise(&mut net, &t, &p);
    for _ in 1..reps { net = base.clone(); rep = wetfoam::solver::minimise(&mut net, &t, &p); }
    eprintln!("per solve {:?}", t0.elapsed() / reps as u32);
    println!("solve {:?} iters {} regs {}", t0.elapsed(), rep.iterations, rep.regularisations);
    let t0 = Instant::now();
    let dofs = Dofs::new(&net, &t, VertexId(0));
    let asm = assemble(&net, &dofs, Level::Hessian, Some(&rep.pressures));
    println!(
        "assemble {:?} n {} hess {} jac {}",
        t0.elapsed(),
        dofs.n,
        asm.hess.len(),
        asm.jac.len()
    );
    let t0 = Instant::now();
    let c = wetfoam::solver::certify::certify(&dofs, &asm.hess, &asm.jac, dofs.m());
    println!("certify {:?} {:?}", t0.elapsed(), c);
    let t0 = Instant::now();
    let v = wetfoam::solver::validity::check(&net);
    println!("validity {:?} {}", t0.elapsed(), v.is_valid());
    let t0 = Instant::now();
    let a = net.face_areas();
    println!("face areas {:?} {}", t0.elapsed(), a.len());
}
