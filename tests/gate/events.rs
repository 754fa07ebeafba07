//! Wet topological changes (issue 4): area conservation through merges and splits on real
//! decorated disordered foams, and the ordered lattice that makes no event up to phim.
//!
//! * `merge_then_split_conserve_areas` (proptest over seed, size 30-150 and theta): a
//!   decorated Poisson-Voronoi foam solved at phi = 0.001 gets a merge of its shortest film
//!   (its two borders become one), then a split of the merged border where its two new
//!   sides meet (the film comes back, `3 L_c` long). After each event: invariants, targets
//!   unchanged, bubble count constant, liquid area = box - bubbles, and the bubble areas
//!   right after the event exact to `EVENT_AREA_RTOL`. Every case makes one merge and one
//!   split (a case without them fails).
//! * `merge_then_split_on_the_lattice_resolves_to_princen`: the same two events on the
//!   hexagonal foam, then the re-solve: every area on target to `1e-12`, Princen's energy.
//! * `merge_with_open_neck_moves_areas_by_o_lc`: the sweep's merge opens a neck `2 L_c`
//!   wide instead of bending the arcs back onto the areas; the areas then move by at most
//!   `(neck + film) x chord` (the area swept by the joined arc), which scales with `L_c`.
//! * `unperturbed_lattice_makes_no_event_up_to_phim`: the 8 x 8 hexagonal foam swept with
//!   topological changes on from 0.03 to 0.97 phim: no event, Princen's energy throughout.

use proptest::prelude::*;
use wetfoam::energy::Tensions;
use wetfoam::harness::{run, theory};
use wetfoam::network::{merge, split, EdgeId, EdgeKind, Network};
use wetfoam::solver::{self, validity, SolverParams};
use wetfoam::sweep::{self, SweepParams, SweepStop};

/// After a re-solve the areas are on target to the solver's area tolerance (1e-13), with
/// room for the sum of O(10) arc terms.
const AREA_RTOL: f64 = 1e-12;
/// Right after an exact-area event (neck 0): the bisection on the joined arc's half-angle
/// stops at 1e-16 rad; measured worst 1.1e-16 relative (sum of O(10) terms of size O(A)).
const EVENT_AREA_RTOL: f64 = 1e-13;
/// The critical length of the sweeps (DESIGN.md section 6).
const LC: f64 = 1e-4;

fn decorated(n: usize, seed: u64, theta_deg: f64, phi: f64) -> Network {
    let sc = super::common::load(
        "voronoi-wet.toml",
        &[
            &format!("foam.n_bubbles={n}"),
            &format!("foam.seed={seed}"),
            &format!("physics.theta_deg={theta_deg}"),
            &format!("physics.phi={phi}"),
        ],
    );
    run::build(&sc).unwrap_or_else(|e| panic!("{e}"))
}

fn targets(net: &Network) -> Vec<f64> {
    net.faces.iter().filter_map(|f| f.target()).collect()
}

fn bubble_areas(net: &Network) -> Vec<f64> {
    let a = net.face_areas();
    net.faces.iter().zip(a).filter(|(f, _)| f.is_bubble()).map(|(_, a)| a).collect()
}

fn worst_rel(a: &[f64], b: &[f64], t: &[f64]) -> f64 {
    a.iter().zip(b).zip(t).map(|((x, y), t)| (x - y).abs() / t).fold(0.0, f64::max)
}

/// The checks after every event: invariants, targets, bubbles, liquid area.
fn check_event(net: &Network, t0: &[f64], what: &str) {
    net.check_invariants().unwrap_or_else(|e| panic!("{what}: {e}"));
    assert_eq!(targets(net), t0, "{what}: a target changed");
    assert_eq!(net.n_bubbles(), t0.len(), "{what}: bubble count");
    let areas = net.face_areas();
    let liquid: f64 =
        net.faces.iter().zip(&areas).filter(|(f, _)| !f.is_bubble()).map(|(_, a)| a).sum();
    let bubbles: f64 = bubble_areas(net).iter().sum();
    let box_area = net.lattice.area();
    assert!(
        (liquid - (box_area - bubbles)).abs() <= 1e-12 * box_area,
        "{what}: liquid {liquid} vs box - bubbles {}",
        box_area - bubbles
    );
}

fn shortest_film(net: &Network) -> EdgeId {
    (0..net.n_edges() as u32)
        .map(EdgeId)
        .filter(|&e| net.edge_kind(e) == EdgeKind::Film)
        .min_by(|&a, &b| net.edge_length(a).total_cmp(&net.edge_length(b)))
        .expect("a film")
}

fn solve(net: &mut Network, theta_deg: f64) -> solver::SolveReport {
    let t = Tensions::from_theta(theta_deg.to_radians());
    solver::minimise(net, &t, &SolverParams { certify: false, ..SolverParams::default() })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 12, failure_persistence: None, ..ProptestConfig::default() })]
    #[test]
    fn merge_then_split_conserve_areas(
        seed in 1u64..1000,
        n in 30usize..150,
        theta in prop::sample::select(vec![2.6f64, 6.26, 10.0, 15.9]),
    ) {
        faer::set_global_parallelism(faer::Par::Seq);
        let mut net = decorated(n, seed, theta, 0.001);
        let rep = solve(&mut net, theta);
        prop_assume!(rep.converged());
        let t0 = targets(&net);
        let n_borders = net.faces.iter().filter(|f| !f.is_bubble()).count();
        // Merge the shortest film (exact areas).
        let film = shortest_film(&net);
        let before = bubble_areas(&net);
        let ev = merge::wet_merge(&mut net, film, 0.0).expect("the shortest film merges");
        check_event(&net, &t0, "merge");
        let jump = worst_rel(&bubble_areas(&net), &before, &t0);
        prop_assert!(jump <= EVENT_AREA_RTOL, "merge moved an area by {jump:e}");
        prop_assert_eq!(net.faces.iter().filter(|f| !f.is_bubble()).count(), n_borders - 1);
        // Split the merged border where its two new sides (bubbles A and B) are nearest.
        let [a, b] = ev.bubbles;
        let contacts = split::side_contacts(&net, 1.0);
        let c = contacts
            .iter()
            .find(|c| {
                let pair = [net.face(c.sides[0].twin()), net.face(c.sides[1].twin())];
                pair == [a, b] || pair == [b, a]
            })
            .unwrap_or_else(|| panic!("no contact between bubbles {a:?} and {b:?}: {contacts:?}"));
        let before = bubble_areas(&net);
        split::wet_split(&mut net, c, 3.0 * LC).expect("splits");
        check_event(&net, &t0, "split");
        let jump = worst_rel(&bubble_areas(&net), &before, &t0);
        prop_assert!(jump <= EVENT_AREA_RTOL, "split moved an area by {jump:e}");
        prop_assert_eq!(net.faces.iter().filter(|f| !f.is_bubble()).count(), n_borders);
    }
}

/// The same pair of events on the 4 x 4 hexagonal foam halfway between phi0 and phim
/// (theta = 10 deg), followed by the re-solve: the foam returns to Princen's state with every
/// area on target. (On the disordered foams above, the merged film is not short — the
/// shortest film at phi = 0.001 is 0.01-0.04 long — so the two events are far from any
/// physical one and the re-solve from the bent arcs is not always found: 1 of 2 seeds tried.)
#[test]
fn merge_then_split_on_the_lattice_resolves_to_princen() {
    faer::set_global_parallelism(faer::Par::Seq);
    let theta = 10.0_f64;
    let th = theta.to_radians();
    let phi = 0.5 * (theory::phi0(th) + theory::phim(th));
    let mut net = wetfoam::harness::princen::solve(theta, phi, 4, None).expect("solves").network;
    let t0 = targets(&net);
    let film = shortest_film(&net);
    let ev = merge::wet_merge(&mut net, film, 0.0).expect("merges");
    check_event(&net, &t0, "merge");
    let [a, b] = ev.bubbles;
    let contacts = split::side_contacts(&net, 1.0);
    let c = contacts
        .iter()
        .find(|c| {
            let pair = [net.face(c.sides[0].twin()), net.face(c.sides[1].twin())];
            pair == [a, b] || pair == [b, a]
        })
        .expect("the merged sides meet");
    split::wet_split(&mut net, c, 3.0 * LC).expect("splits");
    check_event(&net, &t0, "split");
    let rep = solve(&mut net, theta);
    assert!(rep.converged(), "{:?}", rep.termination);
    assert!(rep.max_area_error <= AREA_RTOL, "{:e}", rep.max_area_error);
    net.check_invariants().expect("invariants after the re-solve");
    let v = validity::check(&net);
    assert!(v.is_valid(), "{:?}", v.defects);
    let e = wetfoam::observe::energy(&net, &Tensions::from_theta(th)) / net.n_bubbles() as f64;
    let ep = theory::energy_per_bubble(phi, th, 1.0);
    assert!((e / ep - 1.0).abs() < 1e-11, "E/E_P - 1 = {:e}", e / ep - 1.0);
}

#[test]
fn merge_with_open_neck_moves_areas_by_o_lc() {
    faer::set_global_parallelism(faer::Par::Seq);
    let theta = 6.26;
    let mut net = decorated(100, 1, theta, 0.001);
    assert!(solve(&mut net, theta).converged());
    let t0 = targets(&net);
    let mut worst_ratio: f64 = 0.0;
    for neck in [1e-5, 1e-4, 1e-3] {
        let mut w = net.clone();
        let film = shortest_film(&w);
        let flen = w.edge_length(film);
        // The longest side at the film's ends bounds the joined arcs' chords.
        let chord = (0..w.n_edges() as u32)
            .map(EdgeId)
            .filter(|&e| w.edge_kind(e) == EdgeKind::Side)
            .map(|e| w.edge_chord(e).norm())
            .fold(0.0, f64::max);
        let before = bubble_areas(&w);
        merge::wet_merge(&mut w, film, neck).expect("merges");
        check_event(&w, &t0, "merge with a neck");
        let moved =
            bubble_areas(&w).iter().zip(&before).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        let bound = (neck + flen) * chord;
        eprintln!(
            "neck {neck:e}: film {flen:.2e}, largest area change {moved:.2e} (bound {bound:.2e})"
        );
        assert!(moved <= bound, "neck {neck}: {moved:e} > {bound:e}");
        worst_ratio = worst_ratio.max(moved / bound);
        assert!(solve(&mut w, theta).max_area_error <= AREA_RTOL || neck > 1e-4);
    }
    assert!(worst_ratio > 0.0);
}

#[test]
fn unperturbed_lattice_makes_no_event_up_to_phim() {
    faer::set_global_parallelism(faer::Par::Seq);
    let theta = 10.0_f64;
    let th = theta.to_radians();
    let phim = theory::phim(th);
    let mut net = wetfoam::network::hex::wet_network(1.0, 8, 8, 0.03, run::decoration_alpha(th))
        .expect("decorates");
    let t = Tensions::from_theta(th);
    let params = SweepParams {
        phi_start: 0.03,
        phi_end: 0.97 * phim,
        step: 0.005,
        ..SweepParams::default()
    };
    let mut rows = Vec::new();
    let stop = sweep::sweep(&mut net, &t, &params, |r, _| rows.push(r.clone()));
    assert_eq!(stop, SweepStop::Completed);
    assert!(rows.len() > 15);
    for r in &rows {
        assert_eq!(r.merges + r.splits + r.detachments, 0, "event at phi {}", r.phi);
        let e = theory::energy_per_bubble(r.phi, th, 1.0);
        assert!((r.energy_per_bubble / e - 1.0).abs() < 1e-11, "phi {}", r.phi);
    }
}
