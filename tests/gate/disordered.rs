//! Disordered foams (issue 3): periodic Voronoi, dry equilibrium with T1s, 1/(1+p) scaling.
//!
//! * `dry_energy_scales_with_one_over_one_plus_p`: ten dry foams of 400 bubbles from p = 0
//!   (hexagons) to p = 0.17, each relaxed with T1s to a certified minimum; Kraynik's constant
//!   `c = E_area (1 + p) <R^2>^(1/2) / (2 gamma_f)` (the paper's appendix, eqn. 1pp) is
//!   compared across the set, with and without the factor `(1 + p)`. Measured: the spread
//!   `(max - min) / mean` of c is 0.046 against 0.131 without the factor (a reduction by
//!   2.8); hexagons give 1.0501, the disordered foams 1.069 to 1.100, rising weakly with p;
//! * `every_dry_state_satisfies_the_dry_invariants`: mean sides 6, 120 degrees at every
//!   vertex and Laplace on every film to the solver tolerance, no film shorter than `L_c`,
//!   every area on target, network invariants, validity, certification;
//! * `same_seed_same_foam_bit_for_bit`: builder and relaxation are deterministic;
//! * `t1_keeps_targets_and_invariants`: a T1 on every film of a relaxed foam;
//! * `wet_scaling_needs_wet_topological_changes`: the decorated foams at theta = 6.26 deg and
//!   phi in {0.03, 0.06, 0.09}, solved at fixed topology (see there for what it pins);
//! * `voronoi_scene_reports_the_disordered_observables`: `voronoi-dry.toml` with overrides,
//!   its JSON fields, and scene errors that name file, key, value and expectation.

use std::sync::OnceLock;
use wetfoam::energy::Tensions;
use wetfoam::network::disorder::{self, AreaDistribution, DisorderSpec, PointProcess};
use wetfoam::network::{hex, EdgeId, EdgeKind, Network};
use wetfoam::observe::{self, DryChecks};
use wetfoam::solver::{validity, SolverParams, Termination};
use wetfoam::topology::{self, RelaxReport, TopologyParams};

/// Bubbles per foam of the gate (the issue asks for N >= 400; the report uses 1500).
const N: usize = 400;
/// Hexagonal 20 x 20 lattice: the p = 0 member of the set.
const HEX_CELLS: u32 = 20;

/// A foam of the set.
struct Case {
    name: &'static str,
    /// `None`: the hexagonal lattice.
    spec: Option<DisorderSpec>,
}

fn poisson(seed: u64, areas: AreaDistribution) -> Option<DisorderSpec> {
    Some(DisorderSpec { n_bubbles: N, seed, points: PointProcess::Poisson, areas })
}

fn hard_core(seed: u64, min_distance: f64) -> Option<DisorderSpec> {
    Some(DisorderSpec {
        n_bubbles: N,
        seed,
        points: PointProcess::HardCore { min_distance },
        areas: AreaDistribution::Cells,
    })
}

fn cases() -> Vec<Case> {
    use AreaDistribution::*;
    vec![
        Case { name: "hexagonal", spec: None },
        Case { name: "hard-core 0.75", spec: hard_core(1, 0.75) },
        Case { name: "hard-core 0.5", spec: hard_core(2, 0.5) },
        Case { name: "poisson cells", spec: poisson(1, Cells) },
        Case { name: "lognormal 0.4", spec: poisson(3, Lognormal { sigma: 0.4 }) },
        Case { name: "lognormal 0.7", spec: poisson(4, Lognormal { sigma: 0.7 }) },
        Case { name: "lognormal 1.0", spec: poisson(5, Lognormal { sigma: 1.0 }) },
        Case { name: "lognormal 1.2", spec: poisson(6, Lognormal { sigma: 1.2 }) },
        Case {
            name: "bidisperse 4 / 0.3",
            spec: poisson(7, Bidisperse { ratio: 4.0, fraction: 0.3 }),
        },
        Case {
            name: "bidisperse 10 / 0.3",
            spec: poisson(8, Bidisperse { ratio: 10.0, fraction: 0.3 }),
        },
    ]
}

/// One relaxed dry foam and what was measured on it.
struct Relaxed {
    name: &'static str,
    spec: Option<DisorderSpec>,
    net: Network,
    report: RelaxReport,
    checks: DryChecks,
    p: f64,
    c: f64,
}

fn dry_tensions() -> Tensions {
    Tensions::from_theta(0.0)
}

fn topo() -> TopologyParams {
    TopologyParams { verify: true, ..TopologyParams::default() }
}

fn start(spec: &Option<DisorderSpec>) -> Network {
    match spec {
        None => hex::dry_network(1.0, HEX_CELLS, HEX_CELLS),
        Some(s) => disorder::voronoi_dry(s).expect("Voronoi foam builds"),
    }
}

fn relax(name: &'static str, spec: Option<DisorderSpec>) -> Relaxed {
    faer::set_global_parallelism(faer::Par::Seq);
    let mut net = start(&spec);
    let t = dry_tensions();
    let report = topology::relax_dry(&mut net, &t, &SolverParams::default(), &topo())
        .unwrap_or_else(|e| panic!("{name}: {e}"));
    let checks = observe::dry_checks(&net, &t, &report.solve.pressures);
    let p = observe::foam_polydispersity(&net);
    let c = observe::kraynik_c(&net, &t);
    Relaxed { name, spec, net, report, checks, p, c }
}

/// The set, relaxed once for all tests of this module (two foams at a time).
fn relaxed_set() -> &'static [Relaxed] {
    static SET: OnceLock<Vec<Relaxed>> = OnceLock::new();
    SET.get_or_init(|| {
        use rayon::prelude::*;
        let t0 = std::time::Instant::now();
        let out: Vec<Relaxed> =
            cases().into_par_iter().map(|c| relax(c.name, c.spec)).collect();
        for r in &out {
            eprintln!(
                "{:22} p {:.5} c {:.6} c/(1+p) {:.6}  T1 {:3} rounds {:3} iterations {:4} stages {} {:.2} s  min film {:.2e}  dA(T1) {:.2e}",
                r.name,
                r.p,
                r.c,
                r.c / (1.0 + r.p),
                r.report.t1_count,
                r.report.rounds,
                r.report.iterations,
                r.report.stages,
                r.report.wall_time_s,
                r.checks.min_film_length,
                r.report.max_t1_area_change
            );
        }
        eprintln!("relaxed set: {:.1} s", t0.elapsed().as_secs_f64());
        out
    })
}

/// Spread of a set of values, `(max - min) / mean`.
fn spread(v: &[f64]) -> f64 {
    let max = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let min = v.iter().copied().fold(f64::INFINITY, f64::min);
    (max - min) / (v.iter().sum::<f64>() / v.len() as f64)
}

/// Kraynik's constant of dry hexagons, `(1 - phi0)^(-1/2) = (2 sqrt3 / pi)^(1/2) = 1.0501`
/// (DESIGN.md section 9).
fn hex_c() -> f64 {
    (2.0 * 3f64.sqrt() / std::f64::consts::PI).sqrt()
}

/// Dry hexagons reproduce c to the solver's accuracy (energy converged to ~1e-13 relative,
/// as in the Princen gate's dry check).
const HEX_C_RTOL: f64 = 1e-12;
/// Measured spread `(max - min) / mean` of `c` over the ten foams (hexagons included):
/// 0.0463. Hexagons are the lowest (1.0501, the honeycomb minimises the perimeter); the
/// disordered foams lie between 1.069 and 1.100, rising weakly with p (least-squares
/// `dc/dp = 0.13`): the (1 + p) scaling holds to +-1.4 % among disordered foams, and
/// topological disorder adds 2 to 5 % over the honeycomb.
const C_SPREAD: f64 = 0.0463;
/// Measured spread of the same foams' `E_area <R^2>^(1/2)` (c without the factor 1 + p):
/// 0.131.
const RAW_SPREAD: f64 = 0.131;
/// How far the pinned spreads may move. A change of solver or relaxation protocol can
/// leave a foam in another metastable state: between the protocols tried (rounds of 8 or
/// 20 iterations, with and without the solver's film stop, stage ratios 1.5 and 2) the c of
/// a foam moved by up to 0.0011 and the spread of c by 0.0007.
const SPREAD_TOL: f64 = 0.005;
/// The factor by which `(1 + p)` reduces the spread: measured 2.83 (4.7 without the
/// hexagons). The gate asks for at least this (the pinned spreads at their worst).
const MIN_REDUCTION: f64 = (RAW_SPREAD - SPREAD_TOL) / (C_SPREAD + SPREAD_TOL);

#[test]
fn dry_energy_scales_with_one_over_one_plus_p() {
    let set = relaxed_set();
    assert!(set.len() >= 8);
    assert!(set.iter().all(|r| r.net.n_bubbles() >= N));
    let p: Vec<f64> = set.iter().map(|r| r.p).collect();
    assert_eq!(p[0], 0.0, "the hexagonal foam is monodisperse");
    assert!(p.iter().copied().fold(0.0, f64::max) >= 0.15, "p reaches 0.15: {p:?}");
    assert!((set[0].c / hex_c() - 1.0).abs() <= HEX_C_RTOL, "hexagons: c = {}", set[0].c);
    let c: Vec<f64> = set.iter().map(|r| r.c).collect();
    let raw: Vec<f64> = set.iter().map(|r| r.c / (1.0 + r.p)).collect();
    let (sc, sr) = (spread(&c), spread(&raw));
    // Least-squares slope dc/dp over the disordered foams (for the record).
    let d = &set[1..];
    let n = d.len() as f64;
    let (mp, mc) = (d.iter().map(|r| r.p).sum::<f64>() / n, d.iter().map(|r| r.c).sum::<f64>() / n);
    let slope = d.iter().map(|r| (r.p - mp) * (r.c - mc)).sum::<f64>()
        / d.iter().map(|r| (r.p - mp).powi(2)).sum::<f64>();
    eprintln!(
        "spread of c {sc:.4} (pinned {C_SPREAD}), of E_area <R^2>^(1/2) {sr:.4} (pinned {RAW_SPREAD}), reduction {:.2}; dc/dp over the disordered foams {slope:.3}",
        sr / sc
    );
    assert!((sc - C_SPREAD).abs() <= SPREAD_TOL, "spread of c {sc}");
    assert!((sr - RAW_SPREAD).abs() <= SPREAD_TOL, "spread of E_area <R^2>^(1/2) {sr}");
    assert!(sr / sc >= MIN_REDUCTION, "(1 + p) reduces the spread by {} only", sr / sc);
    // Topological disorder costs energy: every disordered foam lies above the honeycomb.
    assert!(d.iter().all(|r| r.c > set[0].c), "c: {c:?}");
}

/// 120 degrees at a vertex: three unit tensions with a net force `r` deviate from 120
/// degrees by `O(r)`; measured `max |angle - 120 deg| / force tolerance` over the set: 0.37.
const ANGLE_TOL_FACTOR: f64 = 10.0;
/// Laplace on every film, in force units, is the half-angle row of the KKT residual
/// (bounded by the force tolerance); recomputed in another order: measured ratio 0.025.
const LAPLACE_TOL_FACTOR: f64 = 1.0;
/// The gauge bubble of a dry foam (the one without an area row) absorbs the round-off of all
/// the others: `N` errors of up to `1e-13 A` each; measured 9e-12 relative (bidisperse,
/// a small gauge bubble), 4e-14 on Poisson cells.
const GAUGE_AREA_RTOL: f64 = 1e-10;
/// Area moved by one T1, over `(l_old + l_new)`: the lever of the adjacent films' rotation,
/// at most about the length of an adjacent film (~1 at mean area 1); measured 0.76 over the
/// T1s of the relaxations, 0.65 over a T1 on every film of the Poisson foam.
const T1_AREA_RATIO_MAX: f64 = 3.0;
/// Round-off of a vertex coordinate relative to the box side (positions are stored in the
/// fundamental cell, `|x| <= sqrt(N)`; a few ulps).
const COORD_ROUNDOFF: f64 = 1e-14;

#[test]
fn every_dry_state_satisfies_the_dry_invariants() {
    let params = SolverParams::default();
    let lc = TopologyParams::default().critical_length;
    let mut worst = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for r in relaxed_set() {
        let name = r.name;
        assert!(r.report.converged(), "{name}: {:?}", r.report.termination);
        assert!(r.report.certified(), "{name}: not certified a strict local minimum");
        r.net.check_invariants().unwrap_or_else(|e| panic!("{name}: {e}"));
        let v = validity::check(&r.net);
        assert!(v.is_valid(), "{name}: {:?}", v.defects);
        let ch = &r.checks;
        assert_eq!(ch.mean_sides, 6.0, "{name}: mean number of sides");
        assert_eq!(ch.non_three_fold, 0, "{name}");
        let m = r.report.solve.pressures.len().max(1) as f64;
        let force_tol = params.tolerance * r.report.solve.energy / m;
        assert!(ch.max_angle_error <= ANGLE_TOL_FACTOR * force_tol, "{name}: {ch:?}");
        assert!(ch.max_laplace_residual <= LAPLACE_TOL_FACTOR * force_tol, "{name}: {ch:?}");
        assert!(ch.min_film_length >= lc, "{name}: a film shorter than L_c");
        assert!(r.report.solve.max_area_error <= params.area_tolerance, "{name}");
        assert!(ch.max_area_error <= GAUGE_AREA_RTOL, "{name}: {ch:?}");
        assert!(r.report.max_t1_area_ratio <= T1_AREA_RATIO_MAX, "{name}");
        // The targets after relaxation (stages, T1s) are the builder's, bit for bit.
        let built = start(&r.spec);
        assert_eq!(observe::bubble_targets(&r.net), observe::bubble_targets(&built), "{name}");
        worst.0 = worst.0.max(ch.max_angle_error / force_tol);
        worst.1 = worst.1.max(ch.max_laplace_residual / force_tol);
        worst.2 = worst.2.max(ch.max_area_error);
        worst.3 = worst.3.max(r.report.max_t1_area_ratio);
    }
    eprintln!(
        "worst angle error / force tol {:.2e}, Laplace / force tol {:.2e}, area error {:.2e}, T1 area ratio {:.2}",
        worst.0, worst.1, worst.2, worst.3
    );
}

fn bits(net: &Network) -> Vec<u64> {
    let mut v: Vec<u64> =
        net.positions.iter().flat_map(|x| [x.x.to_bits(), x.y.to_bits()]).collect();
    v.extend(net.edges.iter().flat_map(|e| {
        [
            u64::from(e.tail.0),
            u64::from(e.head.0),
            e.shift.i as u64,
            e.shift.j as u64,
            e.alpha.to_bits(),
        ]
    }));
    v.extend(net.next.iter().map(|h| u64::from(h.0)));
    v.extend(net.faces.iter().map(|f| f.target().unwrap_or(-1.0).to_bits()));
    v
}

#[test]
fn same_seed_same_foam_bit_for_bit() {
    let set = relaxed_set();
    let case = set.iter().find(|r| r.name == "lognormal 0.7").expect("in the set");
    let again = relax(case.name, case.spec);
    assert_eq!(bits(&again.net), bits(&case.net), "relaxed foam differs between runs");
    assert_eq!(again.report.solve.energy.to_bits(), case.report.solve.energy.to_bits());
    assert_eq!(again.report.t1_count, case.report.t1_count);
    let spec = case.spec.expect("a Voronoi foam");
    let other = disorder::voronoi_dry(&DisorderSpec { seed: spec.seed + 1, ..spec }).unwrap();
    assert_ne!(bits(&other), bits(&start(&case.spec)), "another seed, another foam");
}

/// The unordered pair of faces across each edge.
fn neighbour_pairs(net: &Network) -> Vec<(u32, u32)> {
    let mut v: Vec<(u32, u32)> = (0..net.n_edges() as u32)
        .map(|e| {
            let (a, b) = (net.face(EdgeId(e).half(0)).0, net.face(EdgeId(e).half(1)).0);
            (a.min(b), a.max(b))
        })
        .collect();
    v.sort_unstable();
    v
}

#[test]
fn t1_keeps_targets_and_invariants() {
    let set = relaxed_set();
    let base = &set.iter().find(|r| r.name == "poisson cells").expect("in the set").net;
    let targets = observe::bubble_targets(base);
    let pairs = neighbour_pairs(base);
    let lc = TopologyParams::default().critical_length;
    let mut flips = 0;
    let box_side = base.lattice.area().sqrt();
    let mut worst_ratio: f64 = 0.0;
    for e in films(base) {
        let mut net = base.clone();
        let ev = topology::t1(&mut net, e, 3.0 * lc).unwrap_or_else(|err| panic!("{err}"));
        net.check_invariants().unwrap_or_else(|err| panic!("T1 on edge {}: {err}", e.0));
        assert_eq!(observe::bubble_targets(&net), targets, "a T1 changed a target");
        assert_eq!(observe::mean_sides(&net), 6.0);
        let l_new = net.edge_length(e);
        assert!((l_new - 3.0 * lc).abs() <= COORD_ROUNDOFF * box_side, "new length {l_new}");
        worst_ratio = worst_ratio.max(ev.area_change / (ev.old_length + ev.new_length));
        let (a, b) = (ev.lost[0].0.min(ev.lost[1].0), ev.lost[0].0.max(ev.lost[1].0));
        let (c, d) = (ev.gained[0].0.min(ev.gained[1].0), ev.gained[0].0.max(ev.gained[1].0));
        let now = neighbour_pairs(&net);
        assert!(now.contains(&(c, d)));
        // Flipping back restores every neighbour pair.
        topology::t1(&mut net, e, 3.0 * lc).expect("flips back");
        net.check_invariants().expect("invariants after flipping back");
        assert_eq!(neighbour_pairs(&net), pairs, "edge {}: A|B = {a}|{b}", e.0);
        flips += 1;
    }
    assert_eq!(flips, 3 * N);
    eprintln!(
        "T1 on each of {flips} films: largest area change / (l_old + l_new) {worst_ratio:.3}"
    );
    assert!(worst_ratio <= T1_AREA_RATIO_MAX);
    // A PB side is not a film: the T1 refuses and leaves the network as it was.
    let wet = hex::wet_network(1.0, 2, 2, 0.05, 0.3).expect("decorates");
    let side = (0..wet.n_edges() as u32).map(EdgeId).find(|&e| wet.edge_kind(e) == EdgeKind::Side);
    let mut w = wet.clone();
    assert!(topology::t1(&mut w, side.expect("a side"), 3.0 * lc).is_err());
    assert_eq!(w, wet);
}

/// Contact angle and liquid fractions of the wet check (the issue; the paper's 6.26 deg is
/// `gamma = 0.503`).
const WET_THETA_DEG: f64 = 6.26;
const WET_PHIS: [f64; 3] = [0.03, 0.06, 0.09];
/// Newton iterations allowed to the fixed-topology wet solve, which stops as soon as a film's
/// chord is below L_c (`film_stop`): measured, that happens after 5 to 14 iterations.
const WET_ITERATIONS: usize = 60;
/// The Princen energy of the hexagons at these phi, as in the Princen gate.
const WET_HEX_RTOL: f64 = 1e-11;

/// The decorated foams at theta = 6.26 deg and phi in {0.03, 0.06, 0.09}.
///
/// What is true today: a relaxed disordered foam has films far shorter than a Plateau
/// border at these liquid fractions (shortest films 0.004 to 0.03 at N = 400, borders reach
/// ~0.15 from their vertex at phi = 0.03), so the decorated foam has no equilibrium at fixed
/// topology: its short films shrink through L_c and the borders at their ends would have
/// to merge (a wet topological change, issue 4). The test pins exactly that for a Poisson
/// foam (p = 0.03) and a lognormal one (p = 0.14): within `WET_ITERATIONS` a film is below
/// `L_c` and no certified valid state is reached. The hexagonal foam (p = 0) keeps its
/// topology up to phim(theta) = 0.128 and matches Princen. So the collapse of `E (1 + p)` at
/// `phi > 0` cannot be measured at fixed topology: it is measured through sweeps with their
/// events in `wet_scaling_collapse_is_measured`.
#[test]
fn wet_scaling_needs_wet_topological_changes() {
    use wetfoam::network::decorate::wet_from_dry;
    let set = relaxed_set();
    let theta = WET_THETA_DEG.to_radians();
    let t = Tensions::from_theta(theta);
    let lc = TopologyParams::default().critical_length;
    let params =
        SolverParams { max_iterations: WET_ITERATIONS, film_stop: lc, ..SolverParams::default() };
    let alpha0 = wetfoam::harness::run::decoration_alpha(theta);
    for phi in WET_PHIS {
        let hex = &set[0];
        let mut w = wet_from_dry(&hex.net, phi, alpha0).expect("decorates");
        let rep = wetfoam::solver::minimise(&mut w, &t, &SolverParams::default());
        assert!(rep.converged() && rep.certified() && validity::check(&w).is_valid());
        let e = observe::energy(&w, &t) / w.n_bubbles() as f64;
        let princen = wetfoam::harness::theory::energy_per_bubble(phi, theta, 1.0);
        assert!((e / princen - 1.0).abs() <= WET_HEX_RTOL, "hexagons at phi {phi}");
        for name in ["poisson cells", "lognormal 1.0"] {
            let r = set.iter().find(|r| r.name == name).expect("in the set");
            let mut w = wet_from_dry(&r.net, phi, alpha0).expect("decorates");
            w.check_invariants().expect("decorated invariants");
            let rep = wetfoam::solver::minimise(&mut w, &t, &params);
            let min_film =
                films(&w).iter().map(|&e| w.edge_length(e)).fold(f64::INFINITY, f64::min);
            let ok = rep.converged() && rep.certified() && validity::check(&w).is_valid();
            eprintln!(
                "{name} (p {:.3}) phi {phi}: {:?} after {} iterations, shortest film {min_film:.1e}",
                r.p, rep.termination, rep.iterations
            );
            assert!(!ok, "{name} at phi {phi} now solves at fixed topology: measure the collapse");
            assert!(
                matches!(rep.termination, Termination::FilmBelowCritical { .. }),
                "{name} at phi {phi}: {:?}",
                rep.termination
            );
            assert!(min_film < lc, "{name} at phi {phi}: shortest film {min_film}");
        }
    }
}

/// The scene path: `voronoi-dry.toml` with overrides gives the JSON fields of issue 3.
#[test]
fn voronoi_scene_reports_the_disordered_observables() {
    faer::set_global_parallelism(faer::Par::Seq);
    let sets: Vec<String> =
        ["foam.n_bubbles=100", "foam.seed=3", "foam.area_distribution=lognormal", "foam.sigma=0.6"]
            .iter()
            .map(|s| s.to_string())
            .collect();
    let path = super::common::scene_path("voronoi-dry.toml");
    let sc = wetfoam::harness::scene::load(&path, &sets).unwrap_or_else(|e| panic!("{e}"));
    let out = wetfoam::harness::run::run(&sc).unwrap_or_else(|e| panic!("{e}"));
    let s = &out.summary;
    assert!(s.converged && s.valid && s.certified_minimum, "{s:?}");
    assert_eq!(s.n_bubbles, 100);
    assert_eq!(s.mean_sides, 6.0);
    let relax = out.relax.as_ref().expect("a relaxation");
    assert_eq!(s.t1_count, relax.t1_count);
    let spec = DisorderSpec {
        n_bubbles: 100,
        seed: 3,
        points: PointProcess::Poisson,
        areas: AreaDistribution::Lognormal { sigma: 0.6 },
    };
    let built = disorder::voronoi_dry(&spec).unwrap();
    assert_eq!(s.polydispersity, observe::foam_polydispersity(&built));
    assert_eq!(s.energy_per_area, observe::energy_per_area(&out.network, &dry_tensions()));
    let json = serde_json::to_value(s).unwrap();
    for key in ["polydispersity", "energy_per_area", "mean_sides", "t1_count"] {
        assert!(json.get(key).is_some(), "JSON lacks {key}");
    }
    // Bad input names the file, the key, the value and what was expected.
    for (set, key) in [
        ("foam.points=\"grid\"", "foam.points"),
        ("foam.n_bubbles=5", "foam.n_bubbles"),
        ("foam.ratio=3", "foam.ratio"),
        ("topology.critical_length=0.5", "topology.critical_length"),
        ("foam.cells=[2,2]", "foam.cells"),
        ("sweep.corrections_after_poor_steps=0", "sweep.corrections_after_poor_steps"),
        ("sweep.corrections_after_poor_steps=\"always\"", "sweep.corrections_after_poor_steps"),
        ("sweep.event_location=\"newton\"", "sweep.event_location"),
        ("sweep.event_location=1", "sweep.event_location"),
        ("sweep.inexact_steps=\"no\"", "sweep.inexact_steps"),
        ("sweep.event_bisections=0", "sweep.event_bisections"),
        ("sweep.event_bisections=21", "sweep.event_bisections"),
        ("sweep.event_bisections=4.0", "sweep.event_bisections"),
        ("sweep.crossing_stop=1", "sweep.crossing_stop"),
    ] {
        let err = wetfoam::harness::scene::load(&path, &[set.to_string()]).unwrap_err().to_string();
        assert!(
            err.contains("voronoi-dry.toml") && err.contains(key) && err.contains("expected"),
            "{err}"
        );
    }
    // The sweep's corrections come after 2 poor steps unless the scene says otherwise;
    // "never" is the sweeps of before.
    assert_eq!(sc.sweep_solver.corrections_after_poor_steps, 2);
    for (set, k) in [("5", 5), ("\"never\"", wetfoam::solver::CORRECTIONS_NEVER)] {
        let set = [format!("sweep.corrections_after_poor_steps={set}")];
        let sc = wetfoam::harness::scene::load(&path, &set).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(sc.sweep_solver.corrections_after_poor_steps, k);
    }
    // Events are located by bisection unless the scene says "secant".
    use wetfoam::sweep::EventLocation;
    assert_eq!(sc.sweep_event_location, EventLocation::Bisection);
    let set = ["sweep.event_location=\"secant\"".to_string()];
    let sc = wetfoam::harness::scene::load(&path, &set).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(sc.sweep_event_location, EventLocation::Secant);
    // Events are located to step / 2^8 unless the scene says otherwise, and the sweep takes it.
    assert_eq!(sc.sweep_event_bisections, 8);
    let set = ["sweep.event_bisections=4".to_string()];
    let sc = wetfoam::harness::scene::load(&path, &set).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(sc.sweep_event_bisections, 4);
    let params = wetfoam::harness::sweep_cmd::sweep_params(&sc, 0.03, 0.05, 0.001, true);
    assert_eq!(params.event_bisections, 4);
    // The sweep's Newton steps are inexact unless the scene says false (the sweeps of before).
    assert!(sc.sweep_inexact_steps);
    let set = ["sweep.inexact_steps=false".to_string()];
    let sc = wetfoam::harness::scene::load(&path, &set).unwrap_or_else(|e| panic!("{e}"));
    assert!(!sc.sweep_inexact_steps);
    // A theta = 0 sweep keeps its steps free of crossing arcs unless the scene says false,
    // and the sweep takes it.
    assert!(sc.sweep_crossing_stop);
    let set = ["sweep.crossing_stop=false".to_string()];
    let sc = wetfoam::harness::scene::load(&path, &set).unwrap_or_else(|e| panic!("{e}"));
    assert!(!sc.sweep_crossing_stop);
    let params = wetfoam::harness::sweep_cmd::sweep_params(&sc, 0.03, 0.05, 0.001, true);
    assert!(!params.crossing_stop);
}

fn films(net: &Network) -> Vec<EdgeId> {
    (0..net.n_edges() as u32).map(EdgeId).filter(|&e| net.edge_kind(e) == EdgeKind::Film).collect()
}

/// Stiff case of issue 5: bubble areas differing 100-fold (bidisperse 1 : 100, 30 % large).
/// Measured: 100 bubbles relax with 44 T1s in 154 iterations to a certified minimum, area
/// error 2.3e-14.
#[test]
fn hundredfold_areas_relax_to_a_certified_minimum() {
    let out = super::common::run_scene(
        "voronoi-dry.toml",
        &["foam.n_bubbles=100", "foam.area_distribution=\"bidisperse\"", "foam.ratio=100"],
    );
    let s = &out.summary;
    assert!(s.converged && s.valid && s.certified_minimum, "{s:?}");
    assert_eq!(s.mean_sides, 6.0);
    assert!(s.max_area_error <= 1e-12, "{:e}", s.max_area_error);
    let t: Vec<f64> = out.network.faces.iter().filter_map(|f| f.target()).collect();
    let (lo, hi) = t.iter().fold((f64::INFINITY, 0.0_f64), |(a, b), &x| (a.min(x), b.max(x)));
    assert!((hi / lo - 100.0).abs() < 1e-9, "area ratio {}", hi / lo);
    out.network.check_invariants().expect("invariants");
}

/// Measured spreads `(max - min) / mean` of `(1 + p) E/N` in
/// `wet_scaling_collapse_is_measured`, at phi = 0.03, 0.06, 0.09.
const WET_SCALED_SPREAD: [f64; 3] = [0.0125, 0.0098, 0.0061];
/// ... and of `E/N` without the factor.
const WET_RAW_SPREAD: [f64; 3] = [0.0788, 0.0825, 0.0857];
/// The factor narrows the spread at least this much at each phi (measured 6.3, 8.4, 14.0
/// with the wet T1 of stop 11; 2.4, 3.4, 5.3 with held merges tried again, the default since
/// December 2026; 2.4, 2.7, 3.4 before; dry at 400 bubbles: 2.8).
const WET_MIN_REDUCTION: f64 = 2.0;

/// The (1 + p) scaling at phi > 0, which the paper assumes without test (issue 3), measured
/// with sweeps through the wet topological changes: three 40-bubble foams (hexagons 4 x 4,
/// p = 0; Poisson cells, p = 0.032; lognormal 1.0, p = 0.094) at theta = 6.26 deg swept from
/// 0.001 to 0.09 (`harness::wet_report::wet_collapse`, which the report runs at 100 bubbles
/// with five foams, p up to 0.14). Measured here: spreads of E/N 0.0703, 0.0778, 0.0842 at
/// 0.03, 0.06, 0.09 become 0.0287, 0.0231, 0.0159 with the factor: it works at phi > 0 about
/// as well as dry, and better as phi grows; what is left is mostly the hexagons sitting ~3 %
/// below the disordered foams (as dry). Pinned: each spread within `SPREAD_TOL` (the dry
/// gate's band) of its measured value, and the reduction at least `WET_MIN_REDUCTION`. The
/// spreads follow the events the sweeps make: the event loop's changes of December 2026
/// (local solves after events, the border-inversion and side-collapse stops) moved them by
/// up to 0.0065 (from 0.0700, 0.0781, 0.0825 and 0.0278, 0.0266, 0.0206); the solver's
/// blocked film steps (films caught by their floors in one step, session 5) moved the two at
/// 0.09 by 0.0003 and 0.0085 (from 0.0785, 0.0234) and the scaled one at 0.06 by 0.0010 (from
/// 0.0262): the lognormal foam's events between 0.06 and 0.09 changed; dropping the local
/// solves' empty floors and warm-starting the floors' multipliers (December 2026) moved
/// those three back to 0.0785, 0.0234 and 0.0262; trying held merges again as their films
/// press harder (`retry_force_factor` = 2, the default since December 2026) moved the raw
/// spreads from 0.0697, 0.0716, 0.0785 and the scaled ones at 0.06 and 0.09 from 0.0262,
/// 0.0234 to 0.0703, 0.0778, 0.0842 and 0.0287, 0.0231, 0.0159; the wet T1 (a merged border
/// whose other two sides cross before it turns inside out is split there, stop 11) moved
/// them to the values pinned now: the raw spreads by up to 0.0085, and the scaled ones down
/// to 0.0125, 0.0098, 0.0061 (2-3 times narrower: the foams no longer keep films held that
/// wanted a T1).
#[test]
fn wet_scaling_collapse_is_measured() {
    faer::set_global_parallelism(faer::Par::Seq);
    let runs = wetfoam::harness::wet_report::wet_collapse(40, true);
    let mut foams = Vec::new();
    for (name, r) in runs {
        let (p, e) = r.unwrap_or_else(|e| panic!("{name}: the sweep stopped: {e}"));
        eprintln!("{name}: p {p:.4}, E/N {e:?}");
        assert!(e.iter().all(|x| x.is_finite()), "{name}: {e:?}");
        foams.push((p, e));
    }
    assert!(foams[0].0.abs() < 1e-12, "hexagons first, p = 0");
    // Every spread is printed before the first assertion.
    let spreads: Vec<(f64, f64)> = (0..3)
        .map(|k| {
            let raw: Vec<f64> = foams.iter().map(|f| f.1[k + 1]).collect();
            let scaled: Vec<f64> = foams.iter().map(|f| (1.0 + f.0) * f.1[k + 1]).collect();
            let (a, b) = (
                wetfoam::harness::wet_report::spread(&raw),
                wetfoam::harness::wet_report::spread(&scaled),
            );
            eprintln!("phi {}: spread {a:.4} -> {b:.4}", [0.03, 0.06, 0.09][k]);
            (a, b)
        })
        .collect();
    for (k, (a, b)) in spreads.into_iter().enumerate() {
        assert!((a - WET_RAW_SPREAD[k]).abs() <= SPREAD_TOL, "raw spread {a} at {k}");
        assert!((b - WET_SCALED_SPREAD[k]).abs() <= SPREAD_TOL, "scaled spread {b} at {k}");
        assert!(a / b >= WET_MIN_REDUCTION, "reduction {} at {k}", a / b);
    }
}
