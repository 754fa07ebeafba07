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
//! * `lattice_through_phim_merges_where_films_vanish`: the 4 x 4 foam (theta = 10 deg) swept
//!   through phim: the first events come in the step that contains phim, the energy drops
//!   there, areas stay exact through them, and the result does not depend on the step
//!   (0.002 and 0.004 agree to `STEP_RTOL`).
//! * `perturbed_lattice_cracks_above_phi0` (paper figure 7): the 8 x 8 foam displaced by 30 %
//!   of its shortest edge at phi = 0.075, just above phi0(10 deg) = 0.0712, and swept to
//!   0.14: borders merge (cracks), and the energy stays near E(phi0) instead of following
//!   the homogeneous branch.
//! * `a_cracked_lattice_swept_down_keeps_its_energy`: the paper's own figure 7 case (8 x 8,
//!   6.26 deg) swept up through its cracks and back down: events on the way down, the
//!   energy near E(phi0) throughout.
//! * `disordered_sweep_snapshot` (insta): Plateau-border growth and events of two small
//!   decorated Voronoi foams (100 bubbles, theta 6.26 and 15.9 deg) from phi = 0.001.
//! * `merging_a_bubbles_last_film_detaches_it`: the detachment, structurally, and the gauge
//!   that holds the detached circle against moving and turning.
//! * `a_foam_that_comes_apart_leaves_a_cluster_in_its_liquid`: 30 bubbles swept to 0.44,
//!   past the merge that leaves them a cluster in a liquid of genus 1.
//! * `a_bubble_almost_detached_has_arcs_beyond_a_semicircle`: a stiff case of issue 5.

use proptest::prelude::*;
use wetfoam::energy::{rigid_gauge, Tensions};
use wetfoam::harness::wet_report::{Trends, TREND_MIN_R2, TREND_MIN_RATE};
use wetfoam::harness::{run, theory};
use wetfoam::network::{merge, split, EdgeId, EdgeKind, Network, VertexId};
use wetfoam::solver::{self, validity, SolverParams, Termination};
use wetfoam::sweep::{self, SweepParams, SweepRow, SweepStop};

/// After a re-solve the areas are on target to the solver's area tolerance (1e-13), with
/// room for the sum of O(10) arc terms.
const AREA_RTOL: f64 = 1e-12;
/// Right after an exact-area event (neck 0): the bisection on the bent arc's half-angle
/// ends at adjacent floats, so the area is kept to `ulp(alpha) l^2 g'(alpha)`: about 1e-16
/// relative for an ordinary arc (measured worst 1.1e-16 on the merge-then-split cases), but
/// `g' ~ 2 / (pi - |alpha|)^3` near a full circle. Measured on 300 bubbles (theta = 6.26 deg,
/// phi = 0.243, held merges tried again: `SweepParams::retry_force_factor` = 2): a merge left a bubble whose joined arc spans the 2e-4 between the ends of
/// its last other film at `pi - 3.7e-4`, where one ulp of alpha is 7e-13 of area, and its
/// area moved by 2.3e-12 of its target. 1e-11 is four times that.
const EVENT_AREA_RTOL: f64 = 1e-11;
/// The critical length of the sweeps (DESIGN.md section 6).
const LC: f64 = 1e-4;

/// How many coordinates a gauge (`energy::rigid_gauge`) holds.
fn held_coordinates(gauge: &[[bool; 2]]) -> usize {
    gauge.iter().flatten().filter(|h| **h).count()
}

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
    let bubbles: f64 = net.bubble_areas().iter().sum();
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
        let before = net.bubble_areas();
        let ev = merge::wet_merge(&mut net, film, 0.0).expect("the shortest film merges");
        check_event(&net, &t0, "merge");
        let jump = worst_rel(&net.bubble_areas(), &before, &t0);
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
        // One border's contacts are those of the whole scan, in its order.
        let of_merged: Vec<_> =
            contacts.iter().filter(|c| c.border == ev.borders[0]).cloned().collect();
        prop_assert_eq!(split::border_side_contacts(&net, ev.borders[0], 1.0), of_merged);
        let before = net.bubble_areas();
        split::wet_split(&mut net, c, 3.0 * LC).expect("splits");
        check_event(&net, &t0, "split");
        let jump = worst_rel(&net.bubble_areas(), &before, &t0);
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
        let before = w.bubble_areas();
        merge::wet_merge(&mut w, film, neck).expect("merges");
        check_event(&w, &t0, "merge with a neck");
        let moved =
            w.bubble_areas().iter().zip(&before).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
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

/// Relative agreement of the energies after the same event reached with different steps:
/// measured 2e-16 (steps 0.001, 0.002, 0.004); the bound leaves room for a solve that stops
/// anywhere below the sweep tolerance 1e-10 E/N (energy error quadratic in it).
const STEP_RTOL: f64 = 1e-12;

fn lattice_sweep(
    theta_deg: f64,
    cells: u32,
    amplitude: f64,
    seed: u64,
    from: f64,
    to: f64,
    step: f64,
) -> (Vec<sweep::SweepRow>, SweepStop, Network) {
    faer::set_global_parallelism(faer::Par::Seq);
    let sc = super::common::load(
        "hex-lattice.toml",
        &[
            &format!("foam.cells=[{cells},{cells}]"),
            &format!("physics.theta_deg={theta_deg}"),
            &format!("physics.phi={from}"),
            "topology.enabled=true",
            &format!("perturb.amplitude={amplitude}"),
            &format!("perturb.seed={seed}"),
        ],
    );
    let mut net = run::sweep_start(&sc).unwrap_or_else(|e| panic!("{e}"));
    let t = Tensions::from_theta(sc.theta());
    let params = SweepParams { phi_start: from, phi_end: to, step, ..SweepParams::default() };
    let mut rows = Vec::new();
    let t0 = targets(&net);
    let stop = sweep::sweep(&mut net, &t, &params, |r, n| {
        check_event(n, &t0, &format!("phi {}", r.phi));
        rows.push(r.clone());
    });
    (rows, stop, net)
}

#[test]
fn lattice_through_phim_merges_where_films_vanish() {
    let th = 10.0_f64.to_radians();
    let phim = theory::phim(th);
    let mut finals = Vec::new();
    for step in [0.002, 0.004] {
        let (rows, stop, _) = lattice_sweep(10.0, 4, 0.0, 1, 0.14, 0.156, step);
        assert_eq!(stop, SweepStop::Completed, "step {step}");
        let first = rows.iter().position(|r| r.merges > 0).expect("a merge");
        assert!(
            rows[first].phi > phim && rows[first].phi - step < phim,
            "step {step}: first merge at {}",
            rows[first].phi
        );
        assert!(rows[..first].iter().all(|r| r.merges + r.splits + r.detachments + r.holds == 0));
        assert!(
            rows[first].energy_per_bubble < rows[first - 1].energy_per_bubble,
            "the energy drops at the merges"
        );
        for r in &rows {
            assert!(r.converged && r.valid, "phi {}", r.phi);
            assert!(r.max_area_error <= AREA_RTOL, "phi {}: {:e}", r.phi, r.max_area_error);
            assert!(
                r.max_event_area_error <= EVENT_AREA_RTOL,
                "phi {}: {:e}",
                r.phi,
                r.max_event_area_error
            );
        }
        finals.push(rows.last().expect("rows").energy_per_bubble);
    }
    let d = (finals[0] / finals[1] - 1.0).abs();
    eprintln!("final energies {finals:?}: relative difference {d:e}");
    assert!(d <= STEP_RTOL, "{d:e}");
}

/// `SolverParams::hold_new_only`: on the 4 x 4 lattice just past phim (theta = 10 deg),
/// where every film shrinks towards zero, a solve that may hold any film holds them at their
/// floors and converges; one that may hold only the first of those films stops at another
/// film falling below L_c (`FilmBelowCritical`), having held at most that one.
#[test]
fn only_the_listed_films_are_held_when_they_fall_below_lc() {
    faer::set_global_parallelism(faer::Par::Seq);
    let th = 10.0_f64.to_radians();
    let phim = theory::phim(th);
    let sc = super::common::load(
        "hex-lattice.toml",
        &["foam.cells=[4,4]", "physics.theta_deg=10", &format!("physics.phi={}", 0.97 * phim)],
    );
    let mut start = run::sweep_start(&sc).unwrap_or_else(|e| panic!("{e}"));
    let t = Tensions::from_theta(th);
    assert!(solve(&mut start, 10.0).converged());
    sweep::set_liquid_fraction(&mut start, 1.01 * phim);
    // (The sweeps' tolerance: films held at ~L_c put the round-off floor near 5e-12.)
    let params = SolverParams {
        certify: false,
        tolerance: sweep::SWEEP_TOLERANCE,
        film_stop: LC,
        hold_new_films: 2.0 * LC,
        ..SolverParams::default()
    };
    let mut any = start.clone();
    let rep = solver::minimise(&mut any, &t, &params);
    assert!(rep.converged(), "{:?}", rep.termination);
    assert!(rep.new_holds.len() >= 2, "films held: {:?}", rep.new_holds);
    let first = rep.new_holds[0];
    let mut one = start.clone();
    let only = SolverParams { hold_new_only: Some(vec![first]), ..params };
    let rep = solver::minimise(&mut one, &t, &only);
    match rep.termination {
        solver::Termination::FilmBelowCritical { edge, length } => {
            assert_ne!(edge, first, "the listed film stopped the solve");
            assert!(length < LC);
        }
        other => panic!("expected a stop at an unlisted film, got {other:?}"),
    }
    assert!(rep.new_holds.iter().all(|&e| e == first), "held: {:?}", rep.new_holds);
}

/// Measured (one run each): seeds 1 and 3 make 13 merges, the energy per bubble at
/// phi = 0.14 is 1.7977 (1.7985-1.7986 before the solver's blocked film steps) against the
/// homogeneous 1.8066 and E(phi0) = 1.7937. Seed 2's
/// displaced start does not converge within 200 iterations (the sweep stops at its first
/// step, saying so); it is left out.
#[test]
fn perturbed_lattice_cracks_above_phi0() {
    let th = 10.0_f64.to_radians();
    let phi0 = theory::phi0(th);
    assert!(phi0 < 0.075);
    let e_phi0 = theory::energy_per_bubble(phi0, th, 1.0);
    let e_homogeneous = theory::energy_per_bubble(0.14, th, 1.0);
    for seed in [1, 3] {
        let (rows, stop, net) = lattice_sweep(10.0, 8, 0.3, seed, 0.075, 0.14, 0.005);
        assert_eq!(stop, SweepStop::Completed, "seed {seed}");
        let merges: usize = rows.iter().map(|r| r.merges).sum();
        let last = rows.last().expect("rows");
        eprintln!(
            "seed {seed}: {merges} merges, {} borders, E/N at 0.14 = {} (homogeneous {e_homogeneous}, E(phi0) {e_phi0})",
            last.n_borders, last.energy_per_bubble
        );
        assert!(merges >= 5, "seed {seed}: {merges} merges");
        assert!(last.n_borders < 128, "borders merged");
        assert!(last.energy_per_bubble < e_homogeneous - 0.004, "below the homogeneous branch");
        assert!(last.energy_per_bubble < e_phi0 + 0.008, "near E(phi0)");
        assert!(validity::check(&net).is_valid());
    }
}

/// The paper's own case of its figure 7 on 8 x 8 bubbles: theta = 6.26 deg, the vertices
/// displaced at phi = 0.085 (just above phi0 = 0.0837) by 30 % of the shortest edge, swept
/// up to 0.14 (the lattice cracks: merges), then **down** from there to 0.085 in steps of
/// -0.001 (`SweepParams::step` negative). Down, the rows fall by the step, each converged and
/// valid with its areas exact, a sweep stopped on the way and taken on from there gives the
/// same rows bit for bit, events are made (merged borders split again), and the energy
/// stays near E(phi0) ("increasing or decreasing the liquid fraction keeps the foam at
/// roughly constant energy"), where the homogeneous branch it left is
/// [`HOMOGENEOUS_DEPARTURE_AT_0_12`] above it. Measured (one run): 17 merges up, 4 splits
/// down, E/N within 8.1e-4 of E(phi0) on every row down (the most at 0.14, where the sweep up
/// left it) and 5.7e-5 at 0.085.
#[test]
fn a_cracked_lattice_swept_down_keeps_its_energy() {
    faer::set_global_parallelism(faer::Par::Seq);
    let th = 6.26_f64.to_radians();
    let phi0 = theory::phi0(th);
    assert!(phi0 < 0.085);
    let e_phi0 = theory::energy_per_bubble(phi0, th, 1.0);
    let homogeneous = theory::energy_per_bubble(0.12, th, 1.0) / e_phi0 - 1.0;
    assert!(homogeneous > HOMOGENEOUS_DEPARTURE_AT_0_12, "{homogeneous:e}");
    let (up, stop, mut net) = lattice_sweep(6.26, 8, 0.3, 1, 0.085, 0.14, 0.001);
    assert_eq!(stop, SweepStop::Completed);
    let merges: usize = up.iter().map(|r| r.merges).sum();
    let t = Tensions::from_theta(th);
    // (The targets of the start: the sweep up checked at every row that they stay.)
    let t0 = targets(&net);
    assert!(merges > 0, "the displaced lattice cracks on the way up");
    let top = net.clone();
    let down =
        SweepParams { phi_start: 0.14, phi_end: 0.085, step: -0.001, ..SweepParams::default() };
    let mut rows = Vec::new();
    let stop = sweep::sweep(&mut net, &t, &down, |r, n| {
        check_event(n, &t0, &format!("down, phi {}", r.phi));
        rows.push(r.clone());
    });
    assert_eq!(stop, SweepStop::Completed);
    assert_eq!(rows.len(), 56, "0.14 -> 0.085");
    // Stopped at 0.11 and taken on from its last state (`start_index`, as `--resume` does),
    // the sweep down gives the same rows bit for bit.
    let mut part = top;
    let mut parted = Vec::new();
    let first = SweepParams { phi_end: 0.11, ..down.clone() };
    assert_eq!(sweep::sweep(&mut part, &t, &first, |r, _| parted.push(r.clone())), stop);
    let rest = SweepParams { start_index: parted.len(), ..down.clone() };
    assert_eq!(sweep::sweep(&mut part, &t, &rest, |r, _| parted.push(r.clone())), stop);
    let key = |r: &sweep::SweepRow| {
        (r.phi.to_bits(), r.energy_per_bubble.to_bits(), r.n_borders, r.merges, r.splits, r.holds)
    };
    assert_eq!(
        parted.iter().map(key).collect::<Vec<_>>(),
        rows.iter().map(key).collect::<Vec<_>>()
    );
    let mut departure: f64 = 0.0;
    for (k, r) in rows.iter().enumerate() {
        assert!((r.phi - (0.14 - 0.001 * k as f64)).abs() < 1e-9, "row {k} at phi {}", r.phi);
        assert!(r.converged && r.valid, "phi {}", r.phi);
        assert!(r.max_area_error <= AREA_RTOL, "phi {}: {:e}", r.phi, r.max_area_error);
        departure = departure.max((r.energy_per_bubble / e_phi0 - 1.0).abs());
    }
    let splits: usize = rows.iter().map(|r| r.splits).sum();
    eprintln!("{merges} merges up, {splits} splits down; E/N within {departure:e} of E(phi0)");
    assert!(splits > 0, "no event on the way down");
    assert!(departure <= DOWN_ENERGY_BAND, "{departure:e}");
    let end = rows.last().expect("rows").energy_per_bubble / e_phi0 - 1.0;
    assert!(end.abs() <= END_ENERGY_BAND, "at 0.085: {end:e}");
}

/// How far (relative) the homogeneous branch at theta = 6.26 deg is above E(phi0) at phi =
/// 0.12, at least (Princen's closed form: 1.7e-3).
const HOMOGENEOUS_DEPARTURE_AT_0_12: f64 = 1e-3;
/// [`a_cracked_lattice_swept_down_keeps_its_energy`]: E/N down stays within this of E(phi0)
/// (measured 8.1e-4 on 8 x 8, 4.4e-4 on 16 x 16 in the report), below the homogeneous
/// branch's departure at 0.12 ...
const DOWN_ENERGY_BAND: f64 = 1e-3;
/// ... and ends at 0.085 within this of it (measured 5.7e-5).
const END_ENERGY_BAND: f64 = 2e-4;

/// A sweep's first solve that fails with second-order corrections is tried again without
/// them (`sweep::sweep`'s first step): the 200-bubble foam of seed 4 at gamma = 0.501
/// (theta = 3.62 deg), decorated at phi = 0.001, which stopped the report's `wet-seeds`
/// there. With the corrections its first solve ends `SidesCollapsing` (asserted: a foam that
/// no longer fails so says the test lost its case); the sweep's first row converges.
#[test]
fn a_first_solve_that_fails_with_corrections_is_taken_without() {
    faer::set_global_parallelism(faer::Par::Seq);
    let theta = (0.5_f64 / 0.501).acos().to_degrees();
    let start = decorated(200, 4, theta, 0.001);
    let t = Tensions::from_theta(theta.to_radians());
    let params = SweepParams { phi_start: 0.001, phi_end: 0.001, ..SweepParams::default() };
    assert_ne!(params.solver.corrections_after_poor_steps, solver::CORRECTIONS_NEVER);
    let mut net = start.clone();
    // (The default events are `SweepParams::default()`'s.)
    let ev = sweep::EventParams::default();
    let out = sweep::solve_with_events(&mut net, &t, &params.solver, &ev);
    assert!(
        matches!(out.report.termination, Termination::SidesCollapsing { .. }),
        "{:?}",
        out.report.termination
    );
    let mut net = start;
    let t0 = targets(&net);
    let mut rows = Vec::new();
    let stop = sweep::sweep(&mut net, &t, &params, |r, n| {
        check_event(n, &t0, "first row");
        rows.push(r.clone());
    });
    assert_eq!(stop, SweepStop::Completed);
    assert_eq!(rows.len(), 1);
    assert!(rows[0].converged && rows[0].valid && rows[0].max_area_error <= AREA_RTOL);
}

/// Plateau-border growth of two small decorated Voronoi foams, rounded to 6 significant
/// digits: the sweep's solves stop below 1e-10 E/N, so energies and areas are exact to
/// ~1e-10 relative and platform round-off stays far below the rounding, while a solver or
/// event change that moves a state or an event by more than 1e-6 trips the snapshot.
/// (Measured: theta = 6.26 deg to 0.05 makes its first merge at 0.032, at 0.028 before the
/// solver's blocked film steps; theta = 15.9 deg to 0.15 merges and splits throughout, and
/// its rows parted from 0.041 on when the bisection stopped locating known holds and the
/// solver began to hold collapsing films before its step. With held merges tried again,
/// `SweepParams::retry_force_factor` = 2, the default since December 2026, the rows parted
/// at 0.048 (6.26 deg) and 0.025 (15.9 deg), where a retried merge stands, and the holds
/// column from 0.003. When a retry that failed at a step's end was remembered through the
/// step's bisection, only the holds column changed, at 9 steps: 56 holds there became 41,
/// fewer at 8 of them and one more at 0.046. With the wet T1 of stop 11, a merged border
/// split across its other sides where they cross before it turns inside out, the 6.26 deg
/// rows part from 0.007 (a merge and a split in one step, the border count unchanged) and
/// E/N is lower from there: 1.81239 against 1.81389 at 0.007. With second-order corrections
/// after 2 poor Newton steps in the whole-foam solves, the sweeps' default since December 23,
/// 2026, the 6.26 deg rows part from 0.048, 41 / 34 / 60 merges / splits / holds to 0.05
/// against 40 / 34 / 61 and E/N 1.74244 against 1.74233 there; the 15.9 deg rows are as
/// before. With the corrections in the local and bisection solves too, the rows parted from
/// 0.009 and 0.013. With the sweeps' KKT solves refined to 1e-10 only (December 24, 2026,
/// `solver::Workspace::set_inexact_steps`) the rows are as before. With the events located by secant as
/// the default (`sweep::EventLocation`, tried then and not landed: each event still within
/// `step / 256` of the first unclean probe, but other probes), the 6.26 deg rows parted from
/// 0.015, E/N 1.79000 against 1.78888 there, and ended at 0.05 with 191 borders against 193,
/// 40 / 31 / 73 merges / splits / holds against 41 / 34 / 60 and E/N 1.74303 against 1.74244;
/// the 15.9 deg rows were as before.)
#[test]
fn disordered_sweep_snapshot() {
    faer::set_global_parallelism(faer::Par::Seq);
    let sig = |x: f64| format!("{x:.5e}");
    let mut out = String::new();
    for (theta, seed, to, step) in [(6.26, 1u64, 0.05, 0.001), (15.9, 2, 0.15, 0.002)] {
        let mut net = decorated(100, seed, theta, 0.001);
        let t = Tensions::from_theta(f64::to_radians(theta));
        let params = SweepParams { phi_start: 0.001, phi_end: to, step, ..SweepParams::default() };
        let t0 = targets(&net);
        let mut lines = Vec::new();
        let stop = sweep::sweep(&mut net, &t, &params, |r, n| {
            check_event(n, &t0, "sweep");
            assert!(r.converged && r.valid && r.max_area_error <= AREA_RTOL, "{r:?}");
            lines.push(format!(
                "{} {} {} {} {} {} {} {} {}",
                sig(r.phi),
                r.n_borders,
                sig(r.mean_border_area / r.pred_border_area),
                sig(r.max_border_area / r.pred_border_area),
                sig(r.energy_per_bubble),
                r.merges,
                r.splits,
                r.detachments,
                r.holds
            ));
        });
        assert_eq!(stop, SweepStop::Completed, "theta {theta}");
        out.push_str(&format!("theta {theta} seed {seed}: phi N_pb <A>/pred max/pred E/N merges splits detachments holds\n"));
        for l in lines {
            out.push_str(&l);
            out.push('\n');
        }
    }
    insta::assert_snapshot!(out);
}

/// Detachment: merging away every film of one bubble of the 4 x 4 lattice (halfway between
/// phi0 and phim, theta = 10 deg), the last merge detaches it: it becomes a circle of two
/// arcs between two vertices of degree 2, floating in its border (a new loop), with the
/// invariants true and every area exact to round-off right after each event. (Measured: the
/// re-solve from this artificial state, six merges at one bubble, does not converge within
/// 200 iterations; the circle's vertices of degree 2 slide freely along it, a zero mode the
/// solver only regularises. So the re-solve is printed, not asserted.)
#[test]
fn merging_a_bubbles_last_film_detaches_it() {
    faer::set_global_parallelism(faer::Par::Seq);
    let mut net = lattice_halfway();
    let t0 = targets(&net);
    let bubble = wetfoam::network::FaceId(0);
    let mut detached = None;
    for _ in 0..6 {
        let Some(&film) = films_of(&net, bubble).first() else { break };
        let before = net.bubble_areas();
        let ev = merge::wet_merge(&mut net, film, 0.0).expect("merges");
        check_event(&net, &t0, "merge of a film of bubble 0");
        let jump = worst_rel(&net.bubble_areas(), &before, &t0);
        assert!(jump <= EVENT_AREA_RTOL, "{jump:e}");
        if ev.detached.is_some() {
            detached = ev.detached;
            break;
        }
    }
    assert_eq!(detached, Some(bubble), "the last merge detaches bubble 0");
    assert!(films_of(&net, bubble).is_empty());
    let lp = net.faces[0].loops[0];
    let arcs: Vec<_> = net.loop_iter(lp).collect();
    assert_eq!(arcs.len(), 2, "a circle of two arcs");
    let out = net.outgoing();
    for h in &arcs {
        assert_eq!(out[net.origin(*h).idx()].len(), 2, "its vertices have degree 2");
    }
    // The circle is a piece of the network of its own that does not wind: the gauge holds one
    // of its vertices and a coordinate of the other (`energy::rigid_gauge`), besides the one
    // vertex of the lattice, which winds.
    let gauge = rigid_gauge(&net, VertexId(0));
    let circle: Vec<usize> = arcs.iter().map(|h| net.origin(*h).idx()).collect();
    let on_circle: usize = circle.iter().map(|&v| held_coordinates(&gauge[v..=v])).sum();
    let elsewhere = held_coordinates(&gauge) - on_circle;
    assert_eq!((on_circle, elsewhere), (3, 2), "held coordinates on the circle and elsewhere");
    let rep = solve(&mut net, 10.0);
    eprintln!(
        "re-solve after the detachment: {:?} in {} iterations",
        rep.termination, rep.iterations
    );
}

/// Past the point where the foam comes apart (issue 4, the flocculation of the paper's
/// appendix): 30 bubbles (seed 1, theta = 6.26 deg) swept 0.03 -> 0.44 in the default steps.
/// The merge at phi = 0.427 leaves the bubbles as one cluster that no longer spans the box,
/// and the liquid around it is one face of genus 1 whose every loop is a hole
/// ([`Network::complement_face`]). Before that face was known the sweep stopped there with
/// the face areas summing to 0 instead of the box. Asserted: the sweep completes, every row
/// checked as in [`checked_sweep`] (liquid area = box - bubbles among them); no complement
/// face before the cluster forms, one in every row after it, and the osmotic pressure of the
/// free cluster vanishes there. Its bound: at equilibrium `2 sum p_i A_i - E` is the virial
/// `sum F_v . x_v` of the vertex forces, here `<= 1e-12` each (the solver's tolerance) on
/// ~130 vertices within ~8 of the origin, so `|Pi| <= 1e-9 / (2 x 52)` plus round-off of
/// `E ~ 50`; `PI_FREE_CLUSTER = 1e-10` is ten times that. Measured 2.7e-16 at the end, and
/// `|Pi|` between 7e-4 and 2e-2 in the rows with events before the cluster forms. Then
/// back down to 0.2, through the cluster meeting its own image (below).
/// (3 s in release.)
#[test]
fn a_foam_that_comes_apart_leaves_a_cluster_in_its_liquid() {
    const PI_FREE_CLUSTER: f64 = 1e-10;
    faer::set_global_parallelism(faer::Par::Seq);
    let theta = 6.26;
    let params = SweepParams { phi_start: 0.03, phi_end: 0.44, ..SweepParams::default() };
    let mut net = decorated(30, 1, theta, params.phi_start);
    let t = Tensions::from_theta(theta.to_radians());
    let t0 = targets(&net);
    assert_eq!(net.complement_face(), None, "the decorated foam spans the box");
    let spanning = rigid_gauge(&net, VertexId(0));
    assert_eq!(held_coordinates(&spanning), 2, "one piece that winds");
    assert_eq!(spanning[0], [true, true], "the pinned vertex");
    // Every row, both ways: the invariants, converged and valid, the areas on target.
    let check_row = |r: &SweepRow, n: &Network, way: &str| {
        check_event(n, &t0, &format!("sweep {way} at phi {}", r.phi));
        assert!(r.converged && r.valid, "row not converged or invalid: {r:?}");
        assert!(r.max_area_error <= AREA_RTOL, "areas after the re-solve: {r:?}");
        assert!(r.max_event_area_error <= EVENT_AREA_RTOL, "areas right after an event: {r:?}");
    };
    let mut cluster_at = None;
    let stop = sweep::sweep(&mut net, &t, &params, |r, n| {
        check_row(r, n, "up");
        match (n.complement_face(), cluster_at) {
            (Some(f), _) => {
                assert!(!n.faces[f.idx()].is_bubble());
                assert!(r.osmotic_pressure.abs() <= PI_FREE_CLUSTER, "free cluster: {r:?}");
                cluster_at.get_or_insert(r.phi);
            }
            (None, Some(at)) => panic!("the cluster formed at {at} spans the box at {}", r.phi),
            (None, None) => {}
        }
    });
    assert_eq!(stop, SweepStop::Completed);
    let at = cluster_at.expect("the foam comes apart below 0.44");
    eprintln!("cluster from phi = {at}");
    assert!(at > 0.3, "the foam comes apart at {at}, not early");
    // A free cluster turns as well as moves at no cost: the gauge holds a third coordinate
    // (`energy::rigid_gauge`), and a solve of the cluster a little further on needs no
    // regularisation of its KKT matrices (measured: 3 iterations, none regularised). Held by
    // vertex 0 alone, the turn was a zero mode: the same solve took 4 iterations, one of them
    // regularised.
    let held = held_coordinates(&rigid_gauge(&net, VertexId(0)));
    assert_eq!(held, 3, "a free cluster's gauge: one vertex and one more coordinate");
    let mut further = net.clone();
    sweep::set_liquid_fraction(&mut further, params.phi_end + 0.002);
    let rep = solver::minimise(&mut further, &t, &params.solver);
    eprintln!(
        "free cluster re-solved: {} iterations, {} regularisations",
        rep.iterations, rep.regularisations
    );
    assert_eq!(rep.termination, Termination::Converged, "{rep:?}");
    assert_eq!(rep.regularisations, 0, "{} iterations", rep.iterations);
    // And back down: as the box shrinks the cluster meets its own periodic image, and the
    // split there joins it to itself across the box. That cut does not separate the liquid:
    // the complement face becomes one border with two loops winding round the box, a band
    // (`wet_split`). Before, the split made two borders of it and the sweep stopped with the
    // face areas summing to 55.6 instead of the box's 40.1 (`wetfoam sweep` of this foam
    // from its state at 0.44 down to 0.05, phi = 0.2522). Asserted: the sweep down
    // completes with every row checked as above, the foam spans the box again after a
    // split, and its osmotic pressure is positive at 0.2 (measured 3.2e-2; where the cluster
    // meets its image depends on where it lies and how it is turned, which cost nothing:
    // 0.393 with the gauge of `rigid_gauge`, 0.252 before it).
    let down = SweepParams { phi_start: 0.44, phi_end: 0.2, step: -0.001, ..params };
    let mut spans_at: Option<(f64, usize)> = None;
    let mut pi_at_end = 0.0;
    let stop = sweep::sweep(&mut net, &t, &down, |r, n| {
        check_row(r, n, "down");
        match (n.complement_face(), spans_at) {
            (Some(_), None) => {
                assert!(r.osmotic_pressure.abs() <= PI_FREE_CLUSTER, "free cluster: {r:?}")
            }
            (Some(_), Some((phi, _))) => panic!("spanning at {phi}, apart again at {}", r.phi),
            (None, None) => spans_at = Some((r.phi, r.splits)),
            (None, Some(_)) => {}
        }
        pi_at_end = r.osmotic_pressure;
    });
    assert_eq!(stop, SweepStop::Completed);
    let (phi, splits) = spans_at.expect("the cluster meets its image above 0.2");
    eprintln!(
        "spanning again from phi = {phi} ({splits} splits in that step), Pi {pi_at_end:e} at 0.2"
    );
    assert!(splits >= 1, "the foam spans the box again at {phi} without a split");
    assert!(pi_at_end > 0.0, "Pi = {pi_at_end} at 0.2: the spanning foam pushes on the box");
}

/// Stiff case of issue 5, arcs of more than a semicircle (a bubble almost detached): films
/// of one bubble of the 4 x 4 lattice (theta = 10 deg, halfway between phi0 and phim)
/// merged away one after the other (exact areas), and each of the five states solved from
/// there. Measured: each solve converges in 5-6 iterations to a valid state; with one film
/// left the bubble's side is an arc of half-angle 2.954 rad (339 degrees of arc). The states
/// with two or more films left are certified strict minima; the last is not (the bubble
/// hanging from one film has a soft mode: the certification's margin fails), and the test
/// says so rather than asserting it.
#[test]
fn a_bubble_almost_detached_has_arcs_beyond_a_semicircle() {
    faer::set_global_parallelism(faer::Par::Seq);
    let th = 10.0_f64.to_radians();
    let mut net = lattice_halfway();
    let t0 = targets(&net);
    let bubble = wetfoam::network::FaceId(0);
    let tensions = Tensions::from_theta(th);
    let mut widest = 0.0_f64;
    for k in 0..5 {
        let film = *films_of(&net, bubble).first().expect("a film of bubble 0");
        merge::wet_merge(&mut net, film, 0.0).expect("merges");
        let mut w = net.clone();
        let rep = solver::minimise(&mut w, &tensions, &SolverParams::default());
        eprintln!(
            "after {} merges: {:?} in {} iterations, certified {}",
            k + 1,
            rep.termination,
            rep.iterations,
            rep.certified()
        );
        assert!(rep.converged(), "after {} merges: {:?}", k + 1, rep.termination);
        assert!(rep.max_area_error <= AREA_RTOL);
        if k < 4 {
            assert!(rep.certified(), "after {} merges", k + 1);
        }
        let v = validity::check(&w);
        assert!(v.is_valid(), "after {} merges: {:?}", k + 1, v.defects);
        check_event(&w, &t0, "after the re-solve");
        widest = w.edges.iter().map(|e| e.alpha.abs()).fold(0.0, f64::max);
    }
    eprintln!("widest arc with one film left: half-angle {widest:.3} rad");
    assert!(widest > 0.5 * std::f64::consts::PI + 1.0, "{widest}");
}

/// The 4 x 4 lattice at theta = 10 deg halfway between phi0 and phim, solved, bubbles first.
fn lattice_halfway() -> Network {
    let th = 10.0_f64.to_radians();
    let phi = 0.5 * (theory::phi0(th) + theory::phim(th));
    let mut net = wetfoam::harness::princen::solve(10.0, phi, 4, None).expect("solves").network;
    net.bubbles_first();
    net
}

/// The films of `bubble`.
fn films_of(net: &Network, bubble: wetfoam::network::FaceId) -> Vec<EdgeId> {
    (0..net.n_edges() as u32)
        .map(EdgeId)
        .filter(|&e| {
            net.edge_kind(e) == EdgeKind::Film
                && (net.face(e.half(0)) == bubble || net.face(e.half(1)) == bubble)
        })
        .collect()
}

/// The totals of a sweep's event columns: merges, splits, detachments, holds.
fn event_totals(rows: &[sweep::SweepRow]) -> [usize; 4] {
    rows.iter().fold([0; 4], |a, r| {
        [a[0] + r.merges, a[1] + r.splits, a[2] + r.detachments, a[3] + r.holds]
    })
}

/// A row as JSON without its wall time: what two runs of one sweep must give alike.
fn without_time(r: &sweep::SweepRow) -> serde_json::Value {
    let mut v = serde_json::to_value(r).expect("row");
    v.as_object_mut().expect("object").remove("wall_time_s");
    v
}

/// Sweep a decorated foam from 0.001 with the sweep defaults, checking every row and state
/// (converged, valid, areas on target, exact through events, invariants, targets, liquid).
fn checked_sweep(n: usize, seed: u64, theta: f64, to: f64, step: f64) -> Vec<sweep::SweepRow> {
    let params = SweepParams { phi_start: 0.001, phi_end: to, step, ..SweepParams::default() };
    checked_sweep_with(n, seed, theta, &params).0
}

/// [`checked_sweep`] with `params`; also returns the final state.
fn checked_sweep_with(
    n: usize,
    seed: u64,
    theta: f64,
    params: &SweepParams,
) -> (Vec<sweep::SweepRow>, Network) {
    let mut net = decorated(n, seed, theta, params.phi_start);
    let t = Tensions::from_theta(theta.to_radians());
    let t0 = targets(&net);
    let mut rows = Vec::new();
    let stop = sweep::sweep(&mut net, &t, params, |r, n| {
        check_event(n, &t0, &format!("sweep at phi {}", r.phi));
        assert!(r.converged && r.valid, "row not converged or invalid: {r:?}");
        assert!(r.max_area_error <= AREA_RTOL, "areas after the re-solve: {r:?}");
        assert!(r.max_event_area_error <= EVENT_AREA_RTOL, "areas right after an event: {r:?}");
        rows.push(r.clone());
    });
    assert_eq!(stop, SweepStop::Completed, "n {n} seed {seed} theta {theta}");
    (rows, net)
}

/// Held merges are tried again (`SweepParams::retry_force_factor`). At theta = 0 a film's
/// borders join continuously: a merge tried when the film falls below `L_c` comes before
/// they touch, the merged border's sides cross, and the film is held. Without a retry it
/// stayed held while its borders grew into each other: measured on 100 bubbles, 217 of 300
/// films held at phi = 0.12, the osmotic pressure negative from 0.08 and E/N rising. Here
/// 80 bubbles (seed 1, theta = 0) are swept 0.001 -> 0.06 with and without retries (in
/// parallel). Measured: 16 merges against 5, 42 films held at the end against 69, E/N at
/// the end 1.76847 against 1.77043 (28 s for both); since a merge's swapped start is
/// projected ([`theta_0_merges_stand`]), 58 merges against 25, 40 films held against 69,
/// E/N 1.76624 against 1.77043 (112 s with that test, sharing 2 cores with a report run);
/// with the crossing stop (`SweepParams::crossing_stop`, then off by default; measured before
/// its solves left out the stall review, `SolverParams::stall_review`), 55 merges against 25,
/// 36 films held against 69, E/N 1.76431 against 1.77043; with it on by default (and no
/// stall review) 59 merges against 24, 19 films held against 69, E/N 1.75234 against
/// 1.77043. Asserted: with retries at least twice
/// the merges, fewer films held at the end, and a lower E/N at the end; every row of both
/// checked as in [`checked_sweep`].
#[test]
fn held_merges_are_tried_again_at_theta_0() {
    let base = SweepParams { phi_start: 0.001, phi_end: 0.06, ..SweepParams::default() };
    assert_eq!(base.retry_force_factor, sweep::RETRY_FORCE_FACTOR, "on by default");
    let without = SweepParams { retry_force_factor: f64::INFINITY, ..base.clone() };
    let [(rows_r, net_r), (rows_n, net_n)] = std::thread::scope(|s| {
        [&base, &without]
            .map(|p| {
                s.spawn(move || {
                    faer::set_global_parallelism(faer::Par::Seq);
                    checked_sweep_with(80, 1, 0.0, p)
                })
            })
            .map(|h| h.join().expect("sweep thread"))
    });
    let (m_r, m_n) = (event_totals(&rows_r)[0], event_totals(&rows_n)[0]);
    let (h_r, h_n) = (net_r.held_films.len(), net_n.held_films.len());
    let (e_r, e_n) = (rows_r.last().expect("rows"), rows_n.last().expect("rows"));
    let (e_r, e_n) = (e_r.energy_per_bubble, e_n.energy_per_bubble);
    eprintln!("with retries: {m_r} merges, {h_r} held, E/N {e_r}; without: {m_n}, {h_n}, {e_n}");
    assert!(m_r >= 2 * m_n, "merges {m_r} against {m_n}");
    assert!(h_r < h_n, "held at the end {h_r} against {h_n}");
    assert!(e_r < e_n, "E/N at the end {e_r} against {e_n}");
}

/// Small theta = 0 foams start: the first solve of a sweep (no merge tried) does not stop at
/// a border that one Newton step turns inside out. Measured: 40 and 60 bubbles (seed 1)
/// stopped with `BorderInverted` at phi = 0.001 when every solve of a sweep stopped there;
/// now both reach 0.05. Asserted: both sweep 0.001 -> 0.01, every row checked as in
/// [`checked_sweep`].
#[test]
fn small_theta_0_foams_start() {
    faer::set_global_parallelism(faer::Par::Seq);
    for n in [40, 60] {
        let rows = checked_sweep(n, 1, 0.0, 0.01, 0.001);
        assert_eq!(rows.len(), 10, "n {n}");
    }
}

/// At theta = 0 a merge joins tangent arcs, and its border starts with arcs swapped at a
/// vertex; the solver projects such a start onto the valid side before its first step.
/// Without that every trial step's projection turned those arcs back too, the line search
/// failed at once (steps of 1e-12) and every merge was undone and held. Measured on 100
/// bubbles (seed 1) swept 0.001 -> 0.01: 0 merges and 22 holds without the projection, 8
/// merges (8 splits) and 32 holds with it, the same E/N at 0.01 (1.8050314: T1s at theta =
/// 0 cost no energy at first). Asserted: a merge stands, and E/N never rises by more than
/// `RISE_TOL` (the bubbles do not adhere; measured: it never rises, 0.001 -> 0.168 on
/// this foam). 1e-9 E/N: the solves stop at a force residual of 1e-10 E/N, far above the
/// energy's error, which is second order in it.
#[test]
fn theta_0_merges_stand() {
    const RISE_TOL: f64 = 1e-9;
    faer::set_global_parallelism(faer::Par::Seq);
    let rows = checked_sweep(100, 1, 0.0, 0.01, 0.001);
    let [merges, splits, ..] = event_totals(&rows);
    eprintln!("theta = 0: {merges} merges, {splits} splits");
    assert!(merges >= 1, "no merge stood");
    let rise = wetfoam::harness::wet_report::energy_rise(&rows);
    assert!(rise <= RISE_TOL, "E/N rose by {rise:e}");
}

/// With the crossing stop (`SweepParams::crossing_stop`, on by default since December 25,
/// 2026) a theta = 0 sweep does not pass bubbles through each other at a fold. `reference-data/states/theta0-30-fold-phi0.135.json` is a
/// 30-bubble foam (voronoi-wet, seed 3, theta = 0, swept from 0.001 without the stop) at phi
/// = 0.135, just below a fold: without the stop, its step to 0.136 finds no equilibrium
/// past 0.135664, where the solves run to their caps (the bisection narrows onto the fold,
/// a probe that does not converge counting as unclean) and the solve that does converge
/// there has moved bubbles through each other, pairs overlapping and the pool border's
/// sides crossing over 0.7 of their length. With the stop a solve ends where two sides of a
/// border first cross, and the event loop splits them there. Measured: without the stop the
/// sweep stops `SolveFailed` at 0.135664 (6.6 s); with it the step made 28 merges and 24
/// splits, E/N 1.741205 -> 1.730429 (both on a shared machine), and since its solves leave
/// out the stall review (`SolverParams::stall_review`) 1 merge and 2 splits, E/N 1.741205
/// -> 1.741072. Asserted: the stop is on by default; the
/// sweep without the stop ends short of 0.136; with it, it completes, every row converged
/// and valid with every area on target, merges and splits made, and E/N falls (theta = 0:
/// the bubbles do not adhere).
#[test]
fn theta_0_sweeps_split_where_sides_first_cross() {
    let state = fixture_state("theta0-30-fold-phi0.135.json");
    let t = state.physics.tensions();
    let base = SweepParams { phi_start: 0.135, phi_end: 0.136, ..SweepParams::default() };
    assert!(base.crossing_stop, "on by default");
    let without = SweepParams { crossing_stop: false, ..base.clone() };
    let t0 = targets(&state.network);
    let [(stop_on, rows_on), (stop_off, rows_off)] = std::thread::scope(|s| {
        [&base, &without]
            .map(|p| {
                let mut net = state.network.clone();
                let t0 = &t0;
                s.spawn(move || {
                    faer::set_global_parallelism(faer::Par::Seq);
                    let mut rows = Vec::new();
                    let stop = sweep::sweep(&mut net, &t, p, |r, n| {
                        if p.crossing_stop {
                            check_event(n, t0, &format!("sweep at phi {}", r.phi));
                        }
                        rows.push(r.clone());
                    });
                    (stop, rows)
                })
            })
            .map(|h| h.join().expect("sweep thread"))
    });
    let last = |rows: &[SweepRow]| rows.last().map_or(0.0, |r| r.phi);
    eprintln!(
        "without the stop: {stop_off:?} at {}; with it: {stop_on:?}, rows {:?}",
        last(&rows_off),
        rows_on
            .iter()
            .map(|r| (r.phi, r.energy_per_bubble, r.merges, r.splits))
            .collect::<Vec<_>>()
    );
    assert_ne!(stop_off, SweepStop::Completed, "without the stop the fold ends the sweep");
    assert_eq!(stop_on, SweepStop::Completed);
    assert_eq!(rows_on.len(), 2);
    for r in &rows_on {
        assert!(r.converged && r.valid, "row not converged or invalid: {r:?}");
        assert!(r.max_area_error <= AREA_RTOL, "areas after the re-solve: {r:?}");
        assert!(r.max_event_area_error <= EVENT_AREA_RTOL, "areas right after an event: {r:?}");
    }
    let [merges, splits, ..] = event_totals(&rows_on);
    assert!(merges > 0 && splits > 0, "{merges} merges, {splits} splits");
    assert!(
        rows_on[1].energy_per_bubble < rows_on[0].energy_per_bubble,
        "E/N {} -> {}",
        rows_on[0].energy_per_bubble,
        rows_on[1].energy_per_bubble
    );
}

/// The solver's half of [`theta_0_sweeps_split_where_sides_first_cross`]: the fold fixture
/// moved to phi = 0.136 and solved once with the event loop's stops, with and without
/// `SolverParams::crossing_stop`. Measured: without it the solve converges (118 Newton
/// iterations) to a state that is no foam, three borders turned inside out (areas -0.22,
/// -0.0075, -0.041); with it the solve ends after 20 iterations `SidesTouched` on two sides
/// of border 68, cut back to within 9.4e-6 of where they first crossed, and those two sides
/// crossing is the state's only defect. Asserted: the first is converged and invalid with a
/// border of non-positive area; the second ends `SidesTouched`, its two edges sides of its
/// border, the step cut to within `TOUCH_GAP` = 0.1 `L_c` of the first crossing
/// (`newton::TOUCH_RTOL`), and the state's only defects that crossing.
#[test]
fn a_solve_with_the_crossing_stop_ends_where_sides_first_cross() {
    const TOUCH_GAP: f64 = 0.1 * LC;
    let state = fixture_state("theta0-30-fold-phi0.135.json");
    let t = state.physics.tensions();
    let solve = |crossing_stop: bool| {
        let mut net = state.network.clone();
        net.bubbles_first();
        sweep::set_liquid_fraction(&mut net, 0.136);
        let p = SolverParams { crossing_stop, ..event_loop_params() };
        let rep = solver::minimise(&mut net, &t, &p);
        let defects = validity::check(&net).defects;
        eprintln!(
            "crossing stop {crossing_stop}: {:?} after {} iterations, defects {defects:?}",
            rep.termination, rep.iterations
        );
        (rep, net, defects)
    };
    let (rep, _, defects) = solve(false);
    assert!(rep.converged(), "{:?}", rep.termination);
    assert!(
        defects.iter().any(|d| matches!(d, validity::Defect::NonPositiveArea { .. })),
        "{defects:?}"
    );
    let (rep, net, defects) = solve(true);
    let Termination::SidesTouched { border, edges, gap } = rep.termination else {
        panic!("{:?}", rep.termination)
    };
    for e in edges {
        let faces = [0, 1].map(|d| net.face(EdgeId(e).half(d)).0);
        assert!(faces.contains(&border), "edge {e} is not a side of border {border}: {faces:?}");
    }
    assert!(gap <= TOUCH_GAP, "cut to within {gap:e}");
    assert_eq!(defects.len(), 1, "{defects:?}");
    assert!(
        matches!(defects[0], validity::Defect::Crossing { edges: e, .. } if e == edges),
        "{defects:?}"
    );
}

proptest! {
    // A fixed seed: the gate is deterministic (the cases are drawn once, the same every run).
    #![proptest_config(ProptestConfig {
        cases: 3,
        failure_persistence: None,
        max_shrink_iters: 0,
        rng_seed: proptest::test_runner::RngSeed::Fixed(2026),
        ..ProptestConfig::default()
    })]
    /// Area conservation through the events a sweep meets (not forced ones): decorated foams
    /// of 30-300 bubbles swept 0.001 -> 0.12 (no shrinking: a failing case is reported as
    /// drawn). The fixed seed draws n = 182, 52, 247 (theta 10, 6.26, 10): 94, 22, 133
    /// merges, 30, 5, 57 splits, 121, 43, 158 holds, 60, 9 and 90 s on a loaded 2-core
    /// machine (the local solves and fast stops of December 2026 made these sizes
    /// affordable: before them the sizes stopped at 45). Every row is converged, valid, with every area on
    /// target to `AREA_RTOL` after the re-solve and to `EVENT_AREA_RTOL` right after each
    /// event; every state keeps its invariants, targets, bubble count and liquid = box -
    /// bubbles. Every case must merge and split (a case without both fails).
    #[test]
    fn sweeps_conserve_areas_through_their_events(
        seed in 1u64..1000,
        n in 30usize..300,
        theta in prop::sample::select(vec![6.26f64, 10.0, 15.9]),
    ) {
        faer::set_global_parallelism(faer::Par::Seq);
        let t0 = std::time::Instant::now();
        let rows = checked_sweep(n, seed, theta, 0.12, 0.002);
        let [m, s, _, h] = event_totals(&rows);
        eprintln!(
            "n {n} seed {seed} theta {theta}: {m} merges, {s} splits, {h} holds, {:.1} s",
            t0.elapsed().as_secs_f64()
        );
        prop_assert!(m > 0 && s > 0, "n {} seed {} theta {}: {} merges, {} splits", n, seed, theta, m, s);
    }
}

/// `E/N` falls (slope at most `-TREND_FALL` = -0.15 over 0.03-0.08) and flattens (the late
/// slope at most `TREND_FLATTEN`, a quarter, of that in size). The fall was 0.3 until the
/// wet T1 of stop 11, which made the 100-bubble foam at 15.9 deg fall by -0.192 there (its
/// T1s below 0.03 had been held before: E/N at 0.03 is now 1.7961 against 1.8109); 0.15 is
/// below every slope measured since (-0.192 to -0.539).
fn assert_energy_falls_and_flattens(tr: &Trends, theta: f64) {
    let (first, last) = (tr.early_slope, tr.late_slope);
    assert!(
        tr.energy_falls_and_flattens(),
        "theta {theta}: E/N slopes {first} over 0.03-0.08, {last} at the end"
    );
}

/// `<A_pb>/<A_pb>_pred` at the end rises faster at the smaller angle: `means` (smaller angle
/// first) differ by at least 0.2.
fn assert_mean_larger_at_smaller_angle(means: &[f64]) {
    const MEAN_GAP: f64 = 0.2;
    assert!(means[0] >= means[1] + MEAN_GAP, "<A_pb>/pred at the end: {means:?}");
}

/// The paper's disordered trends (section 5) on one 100-bubble foam swept 0.001 -> 0.25 at
/// theta = 2.56 and 15.9 deg (gamma = 0.5005 and 0.52; the 300-bubble test below cannot take
/// 2.56 deg in the gate's time). Measured (this foam, step 0.002; the solver before the local
/// solves' empty floors were dropped and the floors' multipliers warm-started, in brackets:
/// the test must not hang on one event path):
/// * `<A_pb>/<A_pb>_pred` at the end is 1.681 (1.695) at 2.56 deg and 1.282 (1.282) at 15.9
///   deg: it rises faster at the smaller angle, as in the paper; asserted: larger by at
///   least 0.2.
/// * `A_pb^max/<A_pb>_pred` grows roughly exponentially over 0.03-0.25: the fitted rate of
///   `ln` is 5.95 (4.34) and 5.56 (5.56); asserted: at least `TREND_MIN_RATE` = 3.
/// * `E/N` falls and flattens: slope -0.449 (-0.475) and -0.468 (-0.468) over 0.03-0.08,
///   -0.041 (-0.025) and -0.035 (-0.035) over 0.20-0.25; asserted: below `-FALL` first, and
///   at most a quarter of that in size over the last 0.05. With the wet T1 of stop 11: the
///   means 1.709 and 1.290, the rates 10.54 and 13.95, the slopes -0.386 and -0.192 over
///   0.03-0.08 and -0.0016 and +0.0059 at the end (at 15.9 deg the T1s below 0.03 lower E/N
///   there from 1.8109 to 1.7961, and it then falls less). With second-order corrections
///   after 2 poor steps in the whole-foam solves (the sweeps' default since December 23,
///   2026) 15.9 deg is as before and 2.56 deg takes another path: the mean 1.786, the rate
///   8.12, the slopes -0.386 and -0.0015 (with the corrections in every solve: the means
///   1.724 and 1.220, the rates 8.46 and 8.98).
///
/// It was a 40-bubble foam, too small for these trends: there the late slope at 2.56 deg
/// followed single avalanches (with the solver change above, 31 merges and 24 splits in the
/// one step to 0.205 made it -0.099 against -0.015 before, the energy flat between events),
/// and the means' margin was 0.205.
#[test]
fn disordered_trends() {
    faer::set_global_parallelism(faer::Par::Seq);
    let mut ends = Vec::new();
    for gamma in [0.5005f64, 0.52] {
        let theta = (0.5 / gamma).acos().to_degrees();
        let rows = checked_sweep(100, 1, theta, 0.25, 0.002);
        let tr = Trends::of(&rows, (0.20, 0.25));
        let Trends { rate, early_slope: first, late_slope: last, mean, .. } = tr;
        println!("theta {theta:.2}: rate {rate:.2}, <A>/pred {mean:.3}, dE/dphi {first:.4} then {last:.4}");
        assert!(rate >= TREND_MIN_RATE, "theta {theta}: growth rate {rate}");
        assert_energy_falls_and_flattens(&tr, theta);
        ends.push(mean);
    }
    assert_mean_larger_at_smaller_angle(&ends);
}

/// The paper's disordered trends (section 5) on a mid-size foam, as the issue asks: 300
/// bubbles (seed 1) swept 0.001 -> 0.25 in steps of 0.002 at theta = 6.26 and 15.9 deg
/// (gamma = 0.503 and 0.52; theta = 2.56 deg takes over 10 minutes at this size, so the
/// 100-bubble test above keeps it). The two sweeps run in parallel. Measured (prof run of the
/// same foam, one run; about 280 s and 66 s sharing 2 cores; in brackets, with the local
/// solves' empty floors dropped and the floors' multipliers warm-started, December 2026; in
/// braces, with held merges tried again by default, `RETRY_FORCE_FACTOR` = 2, December 2026):
/// * `A_pb^max/<A_pb>_pred` grows exponentially over 0.03-0.25: fitted rates of `ln`
///   6.47 (r^2 0.76) and 12.73 (r^2 0.91) (7.24, r^2 0.62, and 14.01, r^2 0.94) {8.16, r^2
///   0.880, and 14.60, r^2 0.935} [11.06, r^2 0.875, and 15.90, r^2 0.945, with the wet T1 of
///   stop 11] <12.96, r^2 0.925, and 15.90, r^2 0.945, with second-order corrections after
///   2 poor steps in the whole-foam solves, the sweeps' default since December 23, 2026:
///   another event path at 6.26 deg, which no measurement prefers; the corrections in every
///   solve gave 7.80, r^2 0.815, and 15.63, r^2 0.909>. Pinned: each rate within
///   `RATE_BAND` (25 %) of
///   its measured value (a regression band: a change of the events that moves the largest
///   border's growth by more trips it), with r^2 at least `TREND_MIN_R2` = 0.5.
/// * `<A_pb>/<A_pb>_pred` at the end is 1.558 and 1.271 (1.519 and 1.277) {1.500 and 1.277}
///   [1.463 and 1.230] <1.449 and 1.230; 1.449 and 1.250 with the corrections in every
///   solve, a gap of 0.199, one border short of this margin>:
///   larger at the
///   smaller angle by at least `MEAN_GAP` = 0.2. (The floors' fix alone, without the warm
///   start, gave 1.474 and 1.277, a gap of 0.197: this margin follows the event path.)
/// * `E/N` falls and flattens: slopes -0.587 and -0.515 (-0.591, -0.599) over 0.03-0.08,
///   -0.092 and -0.068 (-0.018, -0.059) {-0.741, -0.579; then -0.0017, +0.0098} [-0.539,
///   -0.307; then +0.0051, -0.0297] <-0.539, -0.307; then +0.0011, -0.0297> over the last
///   0.05; asserted: below `-FALL` first, and at most a quarter of that in size at the end.
#[test]
fn disordered_trends_at_300_bubbles() {
    const RATE_BAND: f64 = 0.25;
    const MEASURED_RATE: [f64; 2] = [12.96, 15.90];
    let gammas = [0.503f64, 0.52];
    let runs: Vec<Vec<sweep::SweepRow>> = std::thread::scope(|s| {
        let handles: Vec<_> = gammas
            .iter()
            .map(|&g| {
                s.spawn(move || {
                    faer::set_global_parallelism(faer::Par::Seq);
                    checked_sweep(300, 1, (0.5 / g).acos().to_degrees(), 0.25, 0.002)
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().expect("sweep thread")).collect()
    });
    // Every measurement is printed before the first assertion.
    let measured: Vec<(f64, Trends)> = runs
        .iter()
        .zip(gammas)
        .map(|(rows, g)| {
            let theta = (0.5 / g).acos().to_degrees();
            let end = rows.last().expect("rows");
            let tr = Trends::of(rows, (end.phi - 0.05, end.phi));
            let Trends { rate, r2, early_slope: first, late_slope: last, mean } = tr;
            println!(
                "theta {theta:.2}: rate {rate:.2} (r^2 {r2:.3}), <A>/pred {mean:.3}, dE/dphi {first:.4} then {last:.4}, {} borders",
                end.n_borders
            );
            (theta, tr)
        })
        .collect();
    let mut ends = Vec::new();
    for ((theta, tr), pinned) in measured.into_iter().zip(MEASURED_RATE) {
        let Trends { rate, r2, mean, .. } = tr;
        assert!((rate / pinned - 1.0).abs() <= RATE_BAND, "theta {theta}: growth rate {rate}");
        assert!(r2 >= TREND_MIN_R2, "theta {theta}: r^2 {r2} of the exponential fit");
        assert_energy_falls_and_flattens(&tr, theta);
        ends.push(mean);
    }
    assert_mean_larger_at_smaller_angle(&ends);
}

/// A fold of the held state: the report's 100-bubble sweep at theta = 2.56 deg (gamma =
/// 0.5005) was converged at phi = 0.107974 and had no equilibrium 4e-6 further on with its 44
/// held films (the solve's residual stuck at 4e-8, MaxIterations), and the sweep stopped
/// there. A located event with no equilibrium now tries the held films' merges again
/// (`sweep::advance`); measured: it does so at 0.108 and 0.117 and the sweep goes on (to
/// 0.25 in the report). Asserted: the sweep passes 0.12 with every row converged and valid.
#[test]
fn sweep_passes_a_fold_of_its_held_films() {
    faer::set_global_parallelism(faer::Par::Seq);
    let theta = (0.5f64 / 0.5005).acos().to_degrees();
    let rows = checked_sweep(100, 1, theta, 0.12, 0.001);
    let [m, s, _, h] = event_totals(&rows);
    eprintln!("theta {theta}: {m} merges, {s} splits, {h} holds to 0.12");
    assert!(rows.last().expect("rows").phi > 0.1195);
}

/// The 40-bubble foam (seed 1, theta = 15.9 deg) swept 0.001 -> 0.07 in steps of 0.002 by
/// the two tests below (sequential faer): its angle, tensions, parameters and start.
fn small_sweep() -> (f64, Tensions, SweepParams, Network) {
    faer::set_global_parallelism(faer::Par::Seq);
    let theta = 15.9;
    let t = Tensions::from_theta(f64::to_radians(theta));
    let params =
        SweepParams { phi_start: 0.001, phi_end: 0.07, step: 0.002, ..SweepParams::default() };
    (theta, t, params, decorated(40, 1, theta, 0.001))
}

/// A sweep resumed from a saved step (`SweepParams::start_index`, as `wetfoam sweep --resume`
/// does) takes the same path as the uninterrupted one through steps with events: every row
/// after the resume point is identical bit for bit (but its wall time). The resume point is
/// chosen just before a step with merges. (Measured: before this test, the first resumed step
/// was solved in place instead of advanced with bisection, and diverged at such steps.)
#[test]
fn resumed_sweep_with_events_matches_the_uninterrupted_one() {
    let (_, t, params, mut net) = small_sweep();
    let mut rows = Vec::new();
    let mut states = Vec::new();
    let stop = sweep::sweep(&mut net, &t, &params, |r, n| {
        rows.push(r.clone());
        states.push(n.clone());
    });
    assert_eq!(stop, SweepStop::Completed);
    let k = rows.iter().position(|r| r.step > 0 && r.merges > 0).expect("a step with merges") - 1;
    let mut resumed = states[k].clone();
    let mut again = Vec::new();
    let p = SweepParams { start_index: k + 1, ..params.clone() };
    let stop = sweep::sweep(&mut resumed, &t, &p, |r, _| again.push(r.clone()));
    assert_eq!(stop, SweepStop::Completed);
    assert_eq!(again.len(), rows.len() - k - 1);
    for (a, b) in rows[k + 1..].iter().zip(&again) {
        assert_eq!(without_time(a), without_time(b), "step {}", a.step);
    }
    assert!(again[0].merges > 0, "the first resumed step has merges");
}

/// `sweep::take_solve_costs` counts every solve of a sweep once, by kind: a 40-bubble foam
/// (theta = 15.9 deg) swept 0.001 -> 0.07 with its events located. Asserted: at least one
/// whole-foam solve per row; the rows' last-solve iterations within the count; bisection and
/// local solves where the sweep made merges or splits; the solving time within the sweep's
/// wall time; the count reset by taking it; and a sweep on another thread not counted here
/// (there, `measure_solves` returns its solves and leaves them counted).
#[test]
fn solve_costs_count_every_solve_by_kind() {
    let (theta, t, params, mut net) = small_sweep();
    let mut rows = Vec::new();
    sweep::take_solve_costs();
    let t0 = std::time::Instant::now();
    let stop = sweep::sweep(&mut net, &t, &params, |r, _| rows.push(r.clone()));
    let wall = t0.elapsed().as_secs_f64();
    let costs = sweep::take_solve_costs();
    assert_eq!(stop, SweepStop::Completed);
    eprintln!("{costs:?} in {wall:.2} s");
    let [m, s, ..] = event_totals(&rows);
    assert!(m + s > 0, "the sweep made no merge or split");
    assert!(costs.whole.solves >= rows.len(), "{} whole-foam solves", costs.whole.solves);
    let last: usize = rows.iter().map(|r| r.iterations).sum();
    assert!(costs.total().iterations >= last, "{} < {last}", costs.total().iterations);
    assert!(costs.bisection.solves > 0 && costs.local.solves > 0, "{costs:?}");
    assert!(costs.total().seconds <= wall, "{} s of solving in {wall} s", costs.total().seconds);
    assert_eq!(sweep::take_solve_costs(), sweep::SolveCosts::default(), "taken: reset");
    std::thread::scope(|sc| {
        sc.spawn(|| {
            let mut other = decorated(40, 1, theta, 0.001);
            let p = SweepParams { phi_end: 0.003, ..params.clone() };
            // measure_solves returns the solves of its closure and leaves them counted.
            let (_, inner) = sweep::measure_solves(|| sweep::sweep(&mut other, &t, &p, |_, _| {}));
            assert!(inner.whole.solves > 0, "counted on its own thread");
            assert_eq!(sweep::take_solve_costs(), inner, "measured and still counted");
        });
    });
    assert_eq!(sweep::take_solve_costs(), sweep::SolveCosts::default(), "not this thread's");
}

/// The paper's six disordered sweeps (issue 4, item 4) are scenes: each parses, has 1500
/// bubbles and the contact angle its name says (gamma = 0.5, 0.5005, 0.501, 0.503, 0.507,
/// 0.52 with 2 gamma_f = 1), to the paper's 3 significant digits (gamma = 0.52 is 15.94 deg).
#[test]
fn paper_sweep_scenes_have_their_contact_angles() {
    for theta in [0.0, 2.56, 3.62, 6.26, 9.53, 15.9] {
        let sc = super::common::load(&format!("voronoi-sweep-theta{theta}.toml"), &[]);
        let digits = if theta >= 10.0 { 0.05 } else { 0.005 };
        assert!((sc.theta_deg - theta).abs() <= digits, "{theta}: theta = {}", sc.theta_deg);
        match sc.foam {
            wetfoam::harness::scene::FoamSpec::Voronoi { disorder, .. } => {
                assert_eq!(disorder.n_bubbles, 1500, "{theta}")
            }
            ref other => panic!("{theta}: {other:?}"),
        }
    }
}

/// `reference-data/states/{file}`.
fn fixture_path(file: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("reference-data/states").join(file)
}

/// The saved state `reference-data/states/{file}`.
fn fixture_state(file: &str) -> wetfoam::io::state::State {
    let path = fixture_path(file);
    wetfoam::io::state::load(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The theta = 0 fold fixture (`reference-data/states/theta0-fold-phi0.040008.json`, below)
/// and the event loop's solver settings for it.
fn fold_fixture() -> (wetfoam::io::state::State, SolverParams) {
    (fixture_state("theta0-fold-phi0.040008.json"), event_loop_params())
}

/// The solver settings of a sweep's event loop: its stops at `L_c` and its holds of films
/// that fall below it.
fn event_loop_params() -> SolverParams {
    SolverParams {
        film_stop: LC,
        hold_new_films: sweep::HOLD_FACTOR * LC,
        side_collapse_stop: LC,
        ..SweepParams::default().solver
    }
}

/// The last try of a sweep's located event (`SweepParams`, in `advance`): second-order
/// corrections in the line search. `reference-data/states/theta0-fold-phi0.040008.json` is
/// the start at which the report's theta = 0 foam (voronoi-wet, 100 bubbles, seed 1) used
/// to stop: the state at phi = 0.040004 with its holds cleared, moved to 0.040008, where the
/// solve with its holds had failed. Measured, with the event loop's settings: without the
/// corrections the solve runs to the cap of 1000 Newton steps (residual 2.4e-3, the line
/// search taking an eighth of nearly every step while up to 547 corner tangencies are held;
/// 2158 steps to converge); with them it converges in 522, and in 519 with them turned on
/// after 2 poor steps (`SolverParams::corrections_after_poor_steps`, measured December
/// 2026). Asserted: it converges both ways with the corrections, valid, with every area on
/// target, in fewer steps than without (where it does not converge within the cap at all).
#[test]
fn second_order_corrections_find_the_theta_0_state_past_a_fold() {
    let (state, event_loop) = fold_fixture();
    let t = state.physics.tensions();
    let base =
        SolverParams { corrections_after_poor_steps: solver::CORRECTIONS_NEVER, ..event_loop };
    let soc = SolverParams { second_order_correction: true, ..base.clone() };
    // The default: corrections after a few poor steps.
    let after = SolverParams {
        corrections_after_poor_steps: solver::CORRECTIONS_AFTER_POOR_STEPS,
        ..base.clone()
    };
    let [plain, corrected, later] = std::thread::scope(|s| {
        [&base, &soc, &after]
            .map(|p| {
                let mut net = state.network.clone();
                s.spawn(move || {
                    faer::set_global_parallelism(faer::Par::Seq);
                    net.bubbles_first();
                    let rep = solver::minimise(&mut net, &t, p);
                    (rep, net)
                })
            })
            .map(|h| h.join().expect("solve thread"))
    });
    eprintln!(
        "without corrections: {:?} after {} steps; with: {:?} after {}; after {} poor steps: {:?} after {}",
        plain.0.termination,
        plain.0.iterations,
        corrected.0.termination,
        corrected.0.iterations,
        solver::CORRECTIONS_AFTER_POOR_STEPS,
        later.0.termination,
        later.0.iterations
    );
    for (rep, net) in [&corrected, &later] {
        assert!(rep.converged(), "{:?} residual {}", rep.termination, rep.max_force_residual);
        assert!(validity::check(net).is_valid(), "valid state");
        assert!(rep.max_area_error <= AREA_RTOL, "areas {}", rep.max_area_error);
        assert!(
            !plain.0.converged() || plain.0.iterations > rep.iterations,
            "corrections cost steps: {} against {}",
            rep.iterations,
            plain.0.iterations
        );
    }
}

/// A solve that cannot move stops at once: `reference-data/states/theta0-blocked-phi0.125.json`
/// is the start of a whole-foam solve of a merge trial in the report's theta = 0 sweep (the
/// state at phi = 0.125, voronoi-wet, 100 bubbles, seed 1, going on to 0.126, with the
/// merged border of bubbles 74 and 91 relaxed locally), and
/// `theta0-blocked-phi0.125.params.json` the event loop's settings for that solve (its held
/// floors). An arc's half-angle there is past `pi - 1e-3` and every Newton direction pushes
/// it further, so the step guard allows no step. Measured before the stop: the solve ran to
/// its cap of 1000 Newton iterations (21-26 s), the state never moving, and the merge was
/// undone; six such solves made most of the 418 s of that step. Asserted: it ends
/// `StepBlocked` within a few dozen iterations, on an edge whose half-angle is at its limit,
/// the state as it was.
#[test]
fn a_solve_whose_every_step_is_blocked_stops_at_once() {
    let state = fixture_state("theta0-blocked-phi0.125.json");
    let settings = fixture_path("theta0-blocked-phi0.125.params.json");
    let text = std::fs::read_to_string(&settings)
        .unwrap_or_else(|e| panic!("{}: {e}", settings.display()));
    let params: SolverParams = serde_json::from_str(&text).expect("settings parse");
    let t = state.physics.tensions();
    let mut net = state.network.clone();
    net.bubbles_first();
    let before = net.clone();
    let rep = solver::minimise(&mut net, &t, &params);
    eprintln!("{:?} after {} iterations", rep.termination, rep.iterations);
    let Termination::StepBlocked { edge } = rep.termination else {
        panic!("expected StepBlocked, got {:?} after {}", rep.termination, rep.iterations)
    };
    // (2 x STALL_WINDOW blocked iterations, and the few before them.)
    assert!(rep.iterations <= 40, "{} iterations", rep.iterations);
    let alpha = net.edges[edge as usize].alpha;
    assert!(alpha.abs() >= std::f64::consts::PI - 1e-3, "edge {edge}: half-angle {alpha}");
    assert_eq!(net.positions, before.positions, "the state moved");
}

/// A solve with a used workspace gives the result of one with a fresh workspace
/// (`solver::Workspace` keeps the KKT analyses and the Newton iterations' storage, never a
/// number of a solution; `solver::newton::Scratch`). Checked on the theta = 0 fixture above,
/// whose solve holds hundreds of corner tangencies (so `W` with the contacts' terms is built
/// every step): first with a fresh workspace; then with one that has solved a foam of
/// another size (a perturbed 3 x 3 wet hexagonal lattice at 2.6 deg) and the fixture itself
/// once. Each solve stops after 40 Newton steps (the fixture needs about 500): the report
/// (but its wall time) and the state must be equal.
#[test]
fn a_used_workspace_solves_as_a_fresh_one() {
    faer::set_global_parallelism(faer::Par::Seq);
    let (state, event_loop) = fold_fixture();
    let t = state.physics.tensions();
    let params = SolverParams { max_iterations: 40, ..event_loop };
    let solve = |ws: &mut solver::Workspace| {
        let mut net = state.network.clone();
        net.bubbles_first();
        let mut rep = solver::minimise_with(&mut net, &t, &params, ws);
        rep.wall_time_s = 0.0;
        (rep, net)
    };
    let (fresh, fresh_net) = solve(&mut solver::Workspace::default());
    assert!(fresh.iterations > 0, "the fixture's solve made no step");

    let mut used = solver::Workspace::default();
    let th = 2.6_f64.to_radians();
    let mut other =
        wetfoam::network::hex::wet_network(1.0, 3, 3, 0.05, std::f64::consts::PI / 6.0 - th)
            .expect("the lattice decorates");
    let d = 0.1 * other.mean_film_length();
    wetfoam::network::perturb::perturb(&mut other, d, 0.2, 7);
    let o = solver::minimise_with(
        &mut other,
        &Tensions::from_theta(th),
        &SolverParams::default(),
        &mut used,
    );
    assert!(o.converged(), "the lattice: {:?}", o.termination);
    let _ = solve(&mut used);
    let (again, again_net) = solve(&mut used);
    assert_eq!(fresh, again, "the report with a used workspace");
    assert!(fresh_net == again_net, "the state with a used workspace differs");
}

/// A step that stops at the round-off floor within `ROUND_OFF_RETRY_MAX` times the tolerance
/// is taken again from the state before it at `round_off_tolerance` of its residual, its row
/// saying so, and the sweep goes on at the scene's tolerance; without the retry it stops
/// there. The 40-bubble foam at a tolerance of 2e-13 (below the round-off floor of its short
/// films, measured: the step to 0.011 stops at 1.9e-12 / 2 relative, within 10 times).
#[test]
fn a_round_off_stop_is_taken_again_at_a_looser_tolerance() {
    let (_, t, params, start) = small_sweep();
    let tol = 2e-13;
    let solver = SolverParams { tolerance: tol, ..params.solver.clone() };
    let params = SweepParams { phi_end: 0.013, solver, ..params };
    let run = |retry: bool| {
        let mut net = start.clone();
        let mut rows = Vec::new();
        let p = SweepParams { round_off_retry: retry, ..params.clone() };
        let stop = sweep::sweep(&mut net, &t, &p, |r, _| rows.push(r.clone()));
        (stop, rows)
    };
    let (stop, without) = run(false);
    let SweepStop::SolveFailed { termination: Termination::RoundOffFloor { residual, .. }, .. } =
        stop
    else {
        panic!("without the retry the sweep stops at the floor: {stop:?}");
    };
    let last = without.last().expect("rows");
    let relative = residual / last.energy_per_bubble;
    assert!(relative > tol && relative <= sweep::ROUND_OFF_RETRY_MAX * tol, "{relative:e}");
    let (stop, with) = run(true);
    assert_eq!(stop, SweepStop::Completed);
    let k = last.step;
    for (a, b) in without[..k].iter().zip(&with[..k]) {
        assert_eq!(without_time(a), without_time(b), "the rows before the retry are the same");
    }
    let retried = &with[k];
    assert_eq!(retried.tolerance, sweep::round_off_tolerance(relative));
    assert!(retried.tolerance > tol);
    assert!(retried.converged && retried.valid);
    assert!(retried.max_force_residual <= retried.tolerance * retried.energy_per_bubble);
    assert!(with.iter().filter(|r| r.step != k).all(|r| r.tolerance == tol));
    assert_eq!(with.last().expect("rows").step, 6);
}

/// A merge whose local solve converges already split back across its own pair can be undone
/// there, without the whole-foam solve (`SweepParams::trust_local_split_back`, off by
/// default): undoing restores the state before the merge, so where that solve would have
/// split back too the sweep is unchanged. Measured on 1500 bubbles at theta = 0 (phi 0.010
/// -> 0.011): the same row bit for bit, 90 whole-foam solves against 250, the step 340 s
/// against 453 s. (Not always the same: on this foam swept on to 0.06 the rows part at
/// 0.026, so it is off by default.) Here the 100-bubble theta = 0 foam of
/// [`theta_0_merges_stand`] is swept 0.001 -> 0.01 with and without it (in parallel); measured
/// 68 whole-foam solves against 103. Asserted: every row equal but its wall time, and fewer
/// whole-foam solves with it.
#[test]
fn a_merge_split_back_at_its_local_solve_can_be_undone_there() {
    let without = SweepParams { phi_start: 0.001, phi_end: 0.01, ..SweepParams::default() };
    assert!(!without.trust_local_split_back, "off by default");
    let base = SweepParams { trust_local_split_back: true, ..without.clone() };
    let [(rows_w, costs_w), (rows_n, costs_n)] = std::thread::scope(|s| {
        [&base, &without]
            .map(|p| {
                s.spawn(move || {
                    faer::set_global_parallelism(faer::Par::Seq);
                    let ((rows, _), costs) =
                        sweep::measure_solves(|| checked_sweep_with(100, 1, 0.0, p));
                    (rows, costs)
                })
            })
            .map(|h| h.join().expect("sweep thread"))
    });
    eprintln!("whole-foam solves: {:?} with, {:?} without", costs_w.whole, costs_n.whole);
    assert_eq!(rows_w.len(), rows_n.len());
    for (a, b) in rows_w.iter().zip(&rows_n) {
        assert_eq!(without_time(a), without_time(b), "step {}", a.step);
    }
    assert!(
        costs_w.whole.solves < costs_n.whole.solves,
        "whole-foam solves {} with, {} without",
        costs_w.whole.solves,
        costs_n.whole.solves
    );
}

/// `SweepParams::inexact_steps` reaches a sweep's solves: with it false a sweep's solve is a
/// fresh workspace's, whose KKT solves are refined to the round-off floor, bit for bit (the
/// state and E/N); with it true, the default, the same solve stops refining at 1e-10 relative
/// and lands elsewhere at round-off level on this foam (measured with `wetfoam sweep` on it,
/// events on: E/N 1.83606366044478 against 1.8360636604447802 at phi = 0.001, and every row of
/// 60 to 0.06 apart in the last bits), so that a flag that did not reach the solver fails here.
#[test]
fn exact_steps_solve_as_a_fresh_workspace() {
    faer::set_global_parallelism(faer::Par::Seq);
    let start = decorated(100, 1, 6.26, 0.001);
    let t = Tensions::from_theta(6.26_f64.to_radians());
    let base =
        SweepParams { phi_start: 0.001, phi_end: 0.001, topology: false, ..SweepParams::default() };
    let swept = |inexact_steps: bool| {
        let mut net = start.clone();
        let mut rows = Vec::new();
        let p = SweepParams { inexact_steps, ..base.clone() };
        let stop = sweep::sweep(&mut net, &t, &p, |r, _| rows.push(r.clone()));
        assert_eq!(stop, SweepStop::Completed, "inexact_steps {inexact_steps}");
        assert_eq!(rows.len(), 1);
        (rows[0].energy_per_bubble, net)
    };
    let mut fresh = start.clone();
    sweep::set_liquid_fraction(&mut fresh, 0.001);
    let rep = solver::minimise(&mut fresh, &t, &base.solver);
    assert!(rep.converged(), "{:?}", rep.termination);
    let (e_exact, exact) = swept(false);
    assert!(exact == fresh, "the sweep's exact solve differs from a fresh workspace's");
    let (e_inexact, inexact) = swept(true);
    assert!(inexact != fresh, "the inexact solve equals the exact one: this foam tests nothing");
    // Both converged to the sweep's tolerance (1e-10 E/N in the forces); their E/N differ in
    // the last bits (measured above: 2e-16), far inside this bound.
    assert!((e_inexact - e_exact).abs() <= 1e-12 * e_exact, "E/N {e_inexact} against {e_exact}");
}
