//! The Princen gate: the general minimiser against the exact hexagonal results across the
//! contact angle (issue 2; DESIGN.md section 9).

use wetfoam::harness::princen::{self, THETAS_DEG};
use wetfoam::harness::theory;

/// The minimiser converges to `1e-12 E / N` in force; the energy error of a converged state
/// is second order in the position error, and the measured errors are below 1e-13: the
/// issue's bound.
const ENERGY_RTOL: f64 = 1e-11;
/// Osmotic pressure from the multipliers: relative error bound of the issue, relative to
/// `max(|Pi_Princen|, gamma_f / R)` because Pi vanishes at phi0(theta).
const OSMOTIC_RTOL: f64 = 1e-8;
/// phi0(theta) as the zero of the simulated osmotic pressure (issue bound).
const PHI0_PRESSURE_TOL: f64 = 1e-9;
/// phi0(theta) as the minimum of the simulated energy (issue bound; E is flat there).
const PHI0_ENERGY_TOL: f64 = 1e-6;
/// phim(theta) where the simulated film length reaches zero (issue bound).
const PHIM_TOL: f64 = 1e-9;

/// Cases that fail today, each with its explanation; the gate fails if one of them starts
/// passing (update the list) or another case fails (a regression). Empty: every case passes.
const EXPECTED_FAILURES: &[(f64, f64)] = &[];

fn is_expected_failure(theta: f64, phi: f64) -> bool {
    EXPECTED_FAILURES.iter().any(|&(t, p)| t == theta && (p - phi).abs() < 1e-15)
}

#[test]
fn energy_and_osmotic_pressure_match_princen_from_perturbed_starts() {
    faer::set_global_parallelism(faer::Par::Seq);
    let mut failures = Vec::new();
    let mut passing_expected = Vec::new();
    let mut worst: f64 = 0.0;
    let mut count = 0;
    for &theta in &THETAS_DEG {
        let phis = princen::gate_phis(theta);
        assert!(phis.len() >= 8);
        for phi in phis {
            count += 1;
            let c = princen::energy_case(theta, phi, 1);
            // gamma_f / R = (1/2) / sqrt(A / pi) for A = 1.
            let pi_scale = c.osmotic_princen.abs().max(0.5 * std::f64::consts::PI.sqrt());
            let pi_err = (c.osmotic_pressure - c.osmotic_princen).abs() / pi_scale;
            let ok = c.converged
                && c.valid
                && c.certified
                && c.rel_error.abs() <= ENERGY_RTOL
                && pi_err <= OSMOTIC_RTOL;
            if ok {
                worst = worst.max(c.rel_error.abs());
                if is_expected_failure(theta, phi) {
                    passing_expected.push((theta, phi));
                }
            } else if !is_expected_failure(theta, phi) {
                failures.push(format!(
                    "theta {theta} phi {phi}: err {:e} Pi err {pi_err:e} converged {} valid {} certified {} iterations {}",
                    c.rel_error, c.converged, c.valid, c.certified, c.iterations
                ));
            }
        }
    }
    assert!(count >= 9 * 8);
    assert!(failures.is_empty(), "unexpected failures:\n{}", failures.join("\n"));
    assert!(passing_expected.is_empty(), "expected failures now pass: {passing_expected:?}");
    eprintln!("{count} cases, worst |E/E_Princen - 1| = {worst:e}");
}

#[test]
fn critical_liquid_fractions_are_recovered_by_the_simulation() {
    faer::set_global_parallelism(faer::Par::Seq);
    // theta = 0: phi0 = phim, the films vanish at the root; recovered as phim only.
    for &theta in &THETAS_DEG {
        let th = theta.to_radians();
        let pm = princen::phim_from_film(theta).expect("phim recovered");
        assert!(
            (pm.phi - theory::phim(th)).abs() <= PHIM_TOL,
            "theta {theta}: phim {} vs {} ({} solves)",
            pm.phi,
            theory::phim(th),
            pm.solves
        );
        if theta == 0.0 {
            continue;
        }
        let p = princen::phi0_from_pressure(theta, pm.phi).expect("phi0 from Pi");
        assert!(
            (p.phi - theory::phi0(th)).abs() <= PHI0_PRESSURE_TOL,
            "theta {theta}: phi0(Pi) {} vs {}",
            p.phi,
            theory::phi0(th)
        );
        let e = princen::phi0_from_energy(theta, pm.phi).expect("phi0 from E");
        assert!(
            (e.phi - theory::phi0(th)).abs() <= PHI0_ENERGY_TOL,
            "theta {theta}: phi0(E) {} vs {}",
            e.phi,
            theory::phi0(th)
        );
    }
}

/// 16 x 16 lattice: the solver knows nothing of the symmetry, yet finds the cell's energy.
const LATTICE_RTOL: f64 = 1e-11;

#[test]
fn lattice_matches_the_minimal_cell_and_keeps_the_metastable_branch() {
    faer::set_global_parallelism(faer::Par::Seq);
    for theta in [2.6f64, 10.0, 25.0] {
        let th: f64 = theta.to_radians();
        let p0 = theory::phi0(th);
        let pm = theory::phim(th);
        // Below phi0(theta), from a 5 % perturbation.
        for phi in [0.3 * p0, 0.8 * p0] {
            let cell = princen::solve(theta, phi, 1, None).expect("cell");
            let lat = princen::solve(theta, phi, 16, Some((0.05, 3))).expect("lattice");
            assert!(lat.summary.converged && lat.summary.valid && lat.summary.certified_minimum);
            let d = lat.summary.energy_per_bubble / cell.summary.energy_per_bubble - 1.0;
            assert!(d.abs() <= LATTICE_RTOL, "theta {theta} phi {phi}: {d:e}");
        }
        // Between phi0(theta) and phim(theta), unperturbed: the homogeneous metastable state.
        let phi = 0.5 * (p0 + pm);
        let lat = princen::solve(theta, phi, 16, None).expect("lattice");
        assert!(lat.summary.converged && lat.summary.valid);
        assert!(lat.summary.certified_minimum, "metastable state certified a local minimum");
        let e = theory::energy_per_bubble(phi, th, 1.0);
        assert!((lat.summary.energy_per_bubble / e - 1.0).abs() <= LATTICE_RTOL);
    }
}

/// Dry hexagons: energy per bubble / (2 gamma_f sqrt A) = 12^(1/4), from a perturbed start.
const DRY_RTOL: f64 = 1e-12;

#[test]
fn dry_hexagons_have_energy_twelve_to_the_quarter() {
    faer::set_global_parallelism(faer::Par::Seq);
    for (cells, area) in [(1, 1.0), (4, 2.5), (16, 1.0)] {
        let mut sc = princen::hex_scene(0.0, None, cells, Some((0.05, 2)));
        sc.bubble_area = area;
        let o = wetfoam::harness::run::run(&sc).expect("dry run");
        assert!(o.summary.converged && o.summary.valid && o.summary.certified_minimum);
        let ratio = o.summary.energy_per_bubble / area.sqrt();
        assert!((ratio / 12f64.powf(0.25) - 1.0).abs() <= DRY_RTOL, "{cells}: {ratio}");
    }
}
