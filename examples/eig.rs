use nalgebra::DMatrix;
use wetfoam::energy::{assemble, Dofs, Level, Tensions};
use wetfoam::network::{hex, VertexId};
fn main() {
    for deg in [0.0f64, 0.5, 1.0, 2.6, 10.0] {
        let th = deg.to_radians();
        let mut net = hex::wet_network(1.0, 1, 1, 0.05, std::f64::consts::PI / 6.0 - th).unwrap();
        let t = Tensions::from_theta(th);
        let rep = wetfoam::solver::minimise(&mut net, &t, &Default::default());
        let dofs = Dofs::new(&net, &t, VertexId(0));
        let asm = assemble(&net, &dofs, Level::Hessian, Some(&rep.pressures));
        let n = dofs.n;
        let mut w = DMatrix::<f64>::zeros(n, n);
        for &(i, j, v) in &asm.hess {
            w[(i, j)] += v;
            if i != j {
                w[(j, i)] += v;
            }
        }
        let mut jm = DMatrix::<f64>::zeros(dofs.m(), n);
        for &(r, c, v) in &asm.jac {
            jm[(r, c)] += v;
        }
        // null space of J via SVD
        let svd = jm.clone().transpose().svd(true, false);
        let u = svd.u.unwrap(); // n x m range basis
        let mut p = DMatrix::<f64>::identity(n, n) - &u * u.transpose();
        let ev = (p.clone() * &w * p.clone()).symmetric_eigen();
        let mut e: Vec<f64> = ev.eigenvalues.iter().cloned().collect();
        e.sort_by(|a, b| a.partial_cmp(b).unwrap());
        p.fill(0.0);
        println!(
            "theta {deg}: conv {} iters {} eig {:?}",
            rep.converged(),
            rep.iterations,
            &e[..4]
        );
    }
}
