//! The assembled energy, area constraints and Lagrangian Hessian of a whole network against
//! central finite differences (DESIGN.md section 5): the oracle for the per-edge formulas
//! and their signs, the polygon terms and the periodic shifts.

use wetfoam::energy::{assemble, Dofs, Level, Tensions};
use wetfoam::network::{hex, perturb::perturb, Network, VertexId};

/// Central-difference step.
const H: f64 = 1e-6;
/// Central differences: truncation `h^2 |f'''| / 6 ~ 1e-12` plus round-off `eps |f| / h ~
/// 1e-10`, relative to the largest entry compared.
const FD_RTOL: f64 = 1e-7;

fn perturbed(theta_deg: f64, cells: u32, seed: u64) -> (Network, Tensions) {
    let th = theta_deg.to_radians();
    let mut net = hex::wet_network(1.0, cells, cells, 0.06, std::f64::consts::PI / 6.0 - th)
        .expect("decorates");
    let d = 0.1 * net.mean_film_length();
    perturb(&mut net, d, 0.2, seed);
    (net, Tensions::from_theta(th))
}

fn dense_sym(n: usize, lower: &[(usize, usize, f64)]) -> Vec<Vec<f64>> {
    let mut w = vec![vec![0.0; n]; n];
    for &(i, j, v) in lower {
        w[i][j] += v;
        if i != j {
            w[j][i] += v;
        }
    }
    w
}

fn max_abs<'a>(it: impl IntoIterator<Item = &'a f64>) -> f64 {
    it.into_iter().fold(0.0, |m, x| m.max(x.abs()))
}

#[test]
#[allow(clippy::needless_range_loop)]
fn gradient_jacobian_and_hessian_match_finite_differences() {
    for (theta, cells, seed) in [(10.0, 1, 1), (2.6, 2, 2), (25.0, 2, 3)] {
        let (mut net, t) = perturbed(theta, cells, seed);
        let dofs = Dofs::new(&net, &t, VertexId(0));
        let n = dofs.n;
        let m = dofs.m();
        let p: Vec<f64> = (0..m).map(|i| 0.3 + 0.1 * i as f64).collect();
        let asm = assemble(&net, &dofs, Level::Hessian, Some(&p));
        let mut jac = vec![vec![0.0; n]; m];
        for &(r, c, v) in &asm.jac {
            jac[r][c] += v;
        }
        let w = dense_sym(n, &asm.hess);
        let z0 = dofs.gather(&net);
        let lagr_grad = |net: &Network| {
            let a = assemble(net, &dofs, Level::Gradient, None);
            a.force_residual(&p)
        };
        let mut fd_grad = vec![0.0; n];
        let mut fd_jac = vec![vec![0.0; n]; m];
        let mut fd_w = vec![vec![0.0; n]; n];
        for k in 0..n {
            let mut z = z0.clone();
            z[k] = z0[k] + H;
            dofs.scatter(&z, &mut net);
            let plus = assemble(&net, &dofs, Level::Value, None);
            let gp = lagr_grad(&net);
            z[k] = z0[k] - H;
            dofs.scatter(&z, &mut net);
            let minus = assemble(&net, &dofs, Level::Value, None);
            let gm = lagr_grad(&net);
            fd_grad[k] = (plus.energy - minus.energy) / (2.0 * H);
            for r in 0..m {
                fd_jac[r][k] = (plus.areas[r] - minus.areas[r]) / (2.0 * H);
            }
            for i in 0..n {
                fd_w[i][k] = (gp[i] - gm[i]) / (2.0 * H);
            }
        }
        dofs.scatter(&z0, &mut net);
        let gs = max_abs(&asm.grad);
        for k in 0..n {
            assert!((asm.grad[k] - fd_grad[k]).abs() <= FD_RTOL * gs, "grad[{k}] theta {theta}");
        }
        let js = max_abs(jac.iter().flatten());
        for r in 0..m {
            for k in 0..n {
                assert!((jac[r][k] - fd_jac[r][k]).abs() <= FD_RTOL * js, "J[{r}][{k}]");
            }
        }
        let ws = max_abs(w.iter().flatten());
        for i in 0..n {
            for k in 0..n {
                assert!(
                    (w[i][k] - fd_w[i][k]).abs() <= FD_RTOL * ws,
                    "W[{i}][{k}] = {} vs {} (theta {theta}, {cells}x{cells})",
                    w[i][k],
                    fd_w[i][k]
                );
            }
        }
    }
}

#[test]
fn area_values_agree_with_the_box() {
    // Sum of all face areas (bubbles and borders) equals the box area for perturbed states.
    for seed in 0..5 {
        let (net, _) = perturbed(8.0, 3, seed);
        let sum: f64 = net.face_areas().iter().sum();
        let box_area = net.lattice.area();
        assert!((sum - box_area).abs() <= wetfoam::network::AREA_SUM_RTOL * box_area);
    }
}
