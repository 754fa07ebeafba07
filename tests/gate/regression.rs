//! Regression checking: the baselines in `reference-data/baselines.json` hold, and a
//! deliberately worsened solver setting or a wrong tension is caught.

use wetfoam::harness::regress;

fn baselines() -> regress::Baselines {
    regress::load(&regress::default_path()).expect("baselines load")
}

#[test]
fn baselines_hold() {
    faer::set_global_parallelism(faer::Par::Seq);
    let checks = regress::check(&baselines(), &[]).expect("runs");
    assert!(checks.len() >= 40);
    let bad: Vec<_> = checks.iter().filter(|c| !c.ok).collect();
    assert!(bad.is_empty(), "regressions:\n{}", regress::table(&checks));
}

#[test]
fn a_looser_tolerance_is_caught() {
    faer::set_global_parallelism(faer::Par::Seq);
    let checks = regress::check(&baselines(), &["solver.tolerance=1e-3".into()]).expect("runs");
    let bad = checks.iter().filter(|c| !c.ok && c.label.contains("energy_per_bubble")).count();
    assert!(
        bad > 0,
        "a 1e-3 force tolerance must move some energy beyond 1e-12:\n{}",
        regress::table(&checks)
    );
}

#[test]
fn a_wrong_tension_is_caught() {
    faer::set_global_parallelism(faer::Par::Seq);
    let mut b = baselines();
    b.baselines.retain(|x| x.scene.ends_with("hex-lattice.toml"));
    assert!(!b.baselines.is_empty());
    // theta 6.26 -> 6.2 deg: gamma changes by 2e-5 relative.
    let checks = regress::check(&b, &["physics.theta_deg=6.2".into()]).expect("runs");
    assert!(
        checks.iter().any(|c| !c.ok && c.label.contains("energy_per_bubble")),
        "{}",
        regress::table(&checks)
    );
}
