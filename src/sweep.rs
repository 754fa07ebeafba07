//! Quasi-static liquid-fraction sweeps with wet topological changes (DESIGN.md sections 2, 6
//! and 8): the box grows at fixed bubble areas, `phi = 1 - sum A_i / A_box`, and the foam is
//! re-solved after every step.
//!
//! * [`set_liquid_fraction`] scales the box and every position about the origin (areas scale
//!   with it; the solve restores them).
//! * [`solve_with_events`] solves at fixed box and makes the wet events the solve runs into
//!   until it reaches a clean equilibrium: a film whose chord falls below `L_c` is merged
//!   away ([`crate::network::merge::wet_merge`], a detachment when it was a bubble's last
//!   film), two sides of one border closer than `L_c` are split by a new film
//!   ([`crate::network::split::wet_split`]). Anything else is a [`TopologyError`].
//! * [`sweep`] steps from `phi_start` to `phi_end`. A step whose solve meets a merge that
//!   stands or a split is **bisected**: the bracket between the last clean state and the
//!   first unclean one is halved down to `step / 2^event_bisections` (or narrowed with probes
//!   where the films' lengths extrapolate to `L_c`, guarded by halving: [`EventLocation`]), the events
//!   are made at the upper end, and the step is then finished from there. So events happen
//!   within `step / 2^k` of where the quasi-static path meets them, whatever the step. A
//!   step whose only events are holds (below) makes them at its end, unbisected
//!   ([`SweepParams::holds_at_step_end`]: a hold changes no topology).
//! * After each event the faces within [`SweepParams::local_rings`] rings of it are solved
//!   first, the rest of the foam held fixed ([`SolverParams::free_vertices`]), then the whole
//!   foam; the solves of a sweep stop early on a border turned inside out or a side
//!   collapsing below `L_c` ([`SolverParams::border_inversion_stop`],
//!   [`SolverParams::side_collapse_stop`]), the marks of a merge with no valid outcome.
//! * A located event whose solve finds no equilibrium next to the converged state below it
//!   (a fold of the held state: the held films pin a configuration that ceases to exist)
//!   tries the held films' merges again there. The merges a step's end rejected are held
//!   without a trial at its earlier events, and the bisection does not locate them
//!   ([`EventParams::known_holds`]).
//! * Every step calls back with one [`SweepRow`] (a caller writes it at once: a killed run
//!   keeps what it finished), and the sweep stops at the first step that cannot be solved,
//!   saying why.
//!
//! Clean means: converged, no film below `L_c`, no two sides of a border crossing (or closer
//! than `split_gap_factor * L_c`). The inserted film is `split_film_factor * L_c` long (3 by
//! default) so that the merge rule does not remove it at once; a merge keeps the bubble
//! areas exactly (`merge_neck_factor = 0`).
//!
//! **Holds.** When a merge has no valid outcome (the converged merged border's new sides
//! cross, so the split puts the film back, or the next solve fails), the state before the
//! merge comes back and the film is held at `HOLD_FACTOR * L_c` by an active-set floor in
//! the solver ([`SolverParams::hold_films`]): two borders touching at a point. Holds live in
//! [`Network::held_films`] (saved with the state) and go when the film lengthens; with
//! [`SweepParams::retry_force_factor`] (2 by default) a held merge is tried again when its
//! film presses on the floor that many times as hard as at its last trial (at theta = 0,
//! where a film's borders join continuously, a merge tried at `L_c` comes before the
//! borders touch and fails, and without the retry every such film stays held). A pair that
//! still cycles ends with [`TopologyError::Cycle`], never with a silent wrong state.
//!
//! **A film re-laid.** A merge that splits back across its own pair normally goes back to
//! the state before it and holds the film. If that state is not valid, it is not gone back
//! to: the film the split laid over the overlap of the merged border's two sides is kept and
//! the solve goes on (a merge and a split in the counts). Such a state is a held film on the
//! wrong branch: at a contact angle of a few degrees a film held at its floor can be pressed
//! so hard (floor force above `2 gamma_f`) that its borders' corners turn inside out, the
//! two bubbles' arcs overlapping past the film's ends. Measured on 1500 bubbles at 2.56 deg,
//! phi 0.215 -> 0.216 (`reference-data/sweeps-1500/known-stops/`): the film 951 | 1428 was
//! held at 2e-4 with hold force 2.0005 and the sweep stopped on that state as invalid; with
//! the film re-laid the step converges to a valid state.
//!
//! **A split back seen early** (off by default, [`SweepParams::trust_local_split_back`]): a
//! merge whose local solve converges to a state that the split check would split back across
//! the merge's own pair can be undone there, without the whole-foam solve. Where that solve
//! would have split back too the outcome is the same (the undo restores the state before the
//! merge), and the step is faster (1500 bubbles at theta = 0: 340 s against 453 s, the same
//! row). But relaxing the rest of the foam can uncross the merged border's sides, and the
//! merge then stands: on 100 bubbles at theta = 0 the sweeps part at phi = 0.026.
//!
//! **Merges one at a time.** A film that falls below `L_c` during a solve is held at its
//! floor and the solve goes on ([`SolverParams::hold_new_films`]); from the converged state
//! the films pressing on their floors are merged one by one, each followed by a converged
//! solve, and a merge with no valid outcome is undone and held. Measured on a 100-bubble
//! decorated foam (theta = 6.26 deg, seed 1): merging mid-solve, at the first stop, stopped
//! the sweep at phi = 0.027; one at a time it runs from 0.026 to 0.25 (200 to 130 borders).
//!
//! **The wet T1.** A merge makes a four-sided border A, C, B, D (A and B the bubbles of the
//! film). Where the foam wants a T1, that border's C and D sides come together and cross,
//! and the border goes on through zero area: its local solve stops at
//! [`Termination::BorderInverted`], which leaves the state of one Newton step before. If two
//! sides of that border other than A's and B's cross there, the border is split across them
//! ([`crate::network::split::wet_split`]): a film C | D, two three-sided borders (a merge
//! and a split in the counts; the split counts towards [`MAX_CYCLES`] as any other). If
//! only A's and B's cross, the film comes back and is held, as before. Measured on 1500
//! bubbles (theta = 6.26 deg, the two steps 0.015 -> 0.017 from a state saved at 0.015 with
//! 150 films held): before this, 109 of 111 merge trials ended inverted and every one was
//! held (retried as it pressed harder, failing the same way); now 139 trials found C's and
//! D's sides crossed, 46 T1s stood, and E/N at 0.017 is 1.792422 against 1.797710.

use crate::energy::Tensions;
use crate::math::Real;
use crate::network::{merge, split, EdgeId, EdgeKind, FaceId, HalfEdgeId, Network};
use crate::observe::observe;
use crate::solver::{self, validity, SolverParams, Termination};
use serde::{Deserialize, Serialize};
use std::time::Instant;

thread_local! {
    /// The solver's workspace, kept across a sweep's many solves of the same pattern (the
    /// symbolic analysis is reused; same results as a fresh one: [`solver::minimise_with`]),
    /// its KKT solves inexact where the sweep asks for it ([`SweepParams::inexact_steps`])
    /// and [`inexact_steps`] allows it.
    static WORKSPACE: std::cell::RefCell<solver::Workspace> = Default::default();
}

/// Whether a sweep's solves at these tensions may take inexact Newton steps
/// ([`solver::Workspace::set_inexact_steps`], where [`SweepParams::inexact_steps`] asks for
/// them): at every contact angle but theta = 0
/// ([`Tensions::zero_contact_angle`]), whose KKT matrices are singular to round-off (their condition estimate 1.9e15
/// in REPORT.md's extreme cases, the cusp modes of the border corners): there the inexact
/// steps made the gate's 80-bubble sweep (`held_merges_are_tried_again_at_theta_0`) stop at
/// 0.049, a whole-foam solve at its 1000 iterations, where the steps refined to the round-off
/// floor complete it.
fn inexact_steps(tensions: &Tensions) -> bool {
    !tensions.zero_contact_angle()
}

thread_local! {
    /// What this thread's sweep solves have cost since the last [`take_solve_costs`].
    static COSTS: std::cell::Cell<SolveCosts> = Default::default();
    /// Whether the solves now running bisect a step ([`SolveCosts::bisection`]).
    static BISECTING: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// [`solver::minimise`] with this thread's kept workspace, its cost added to this thread's
/// [`SolveCosts`]; `inexact`: the sweep's [`SweepParams::inexact_steps`].
fn minimise(
    net: &mut Network,
    tensions: &Tensions,
    params: &SolverParams,
    inexact: bool,
) -> solver::SolveReport {
    let t0 = Instant::now();
    let rep = WORKSPACE.with(|ws| {
        let mut ws = ws.borrow_mut();
        // (Set at every solve: a thread's sweeps may alternate contact angles, the report's do.)
        ws.set_inexact_steps(inexact && inexact_steps(tensions));
        solver::minimise_with(net, tensions, params, &mut ws)
    });
    let seconds = t0.elapsed().as_secs_f64();
    COSTS.with(|c| {
        let mut costs = c.get();
        let kind = if params.free_vertices.is_some() {
            &mut costs.local
        } else if BISECTING.with(|b| b.get()) {
            &mut costs.bisection
        } else {
            &mut costs.whole
        };
        kind.solves += 1;
        kind.iterations += rep.iterations;
        kind.seconds += seconds;
        c.set(costs);
    });
    rep
}

/// The cost of one kind of solve: how many, their Newton iterations, their wall time.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct SolveCost {
    pub solves: usize,
    pub iterations: usize,
    pub seconds: Real,
}

impl SolveCost {
    /// Wall time per Newton iteration (NaN without iterations).
    pub fn seconds_per_iteration(&self) -> Real {
        if self.iterations == 0 {
            Real::NAN
        } else {
            self.seconds / self.iterations as Real
        }
    }
}

/// Where a sweep's solving time goes ([`take_solve_costs`]). The three kinds are disjoint and
/// cover every solve of [`sweep`], [`solve_with_events`] and their callees; what a sweep
/// spends besides (making the events, observing, the caller's writing) is its wall time less
/// their sum.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct SolveCosts {
    /// Whole-foam solves: a step's end, a located event and the re-solves after its events.
    pub whole: SolveCost,
    /// Whole-foam solves that bisect a step to locate its events (`SweepParams::event_bisections`).
    pub bisection: SolveCost,
    /// Solves of an event's neighbourhood, the rest of the foam held fixed
    /// (`SweepParams::local_rings`).
    pub local: SolveCost,
}

impl std::ops::Add for SolveCost {
    type Output = SolveCost;
    fn add(self, o: SolveCost) -> SolveCost {
        SolveCost {
            solves: self.solves + o.solves,
            iterations: self.iterations + o.iterations,
            seconds: self.seconds + o.seconds,
        }
    }
}

impl std::ops::Add for SolveCosts {
    type Output = SolveCosts;
    fn add(self, o: SolveCosts) -> SolveCosts {
        SolveCosts {
            whole: self.whole + o.whole,
            bisection: self.bisection + o.bisection,
            local: self.local + o.local,
        }
    }
}

impl SolveCosts {
    /// All three kinds together.
    pub fn total(&self) -> SolveCost {
        self.whole + self.bisection + self.local
    }
}

/// What this thread's sweep solves have cost since the last call (or since the thread
/// started), by kind; the count starts again from zero. A sweep runs on its caller's thread,
/// so sweeps on other threads are not counted here. Measured with it on 1500 bubbles (theta =
/// 3.62 deg, five steps from the kept state at 0.213): see the report's timing section.
pub fn take_solve_costs() -> SolveCosts {
    COSTS.with(|c| c.take())
}

/// Run `f` and return what its sweep solves cost ([`SolveCosts`]), leaving in this thread's
/// count what was there before plus them (so that a caller counting around it still counts
/// them).
pub fn measure_solves<R>(f: impl FnOnce() -> R) -> (R, SolveCosts) {
    let before = take_solve_costs();
    let r = f();
    let costs = take_solve_costs();
    COSTS.with(|c| c.set(before + costs));
    (r, costs)
}

/// Marks the solves made while it lives as bisection solves ([`SolveCosts::bisection`]).
struct Bisecting;

impl Bisecting {
    fn start() -> Bisecting {
        BISECTING.with(|b| b.set(true));
        Bisecting
    }
}

impl Drop for Bisecting {
    fn drop(&mut self) {
        BISECTING.with(|b| b.set(false));
    }
}

/// Force tolerance of a sweep's solves (relative to `E / N`, see [`SweepParams::default`]).
pub const SWEEP_TOLERANCE: Real = 1e-10;

/// Iteration cap of a sweep's whole-foam solves (a single solve's default is 200). Where the
/// quasi-static path meets a fold (the state it follows ceases to exist), the foam snaps to
/// a state some way off, and Newton with its line search walks there like a descent, for
/// hundreds of steps. Measured on the report's 100-bubble foam at theta = 2.56 deg (held
/// merges tried again): with 200 the sweep ended at phi = 0.13242 (`MaxIterations`, with and
/// without its 24 holds; 2000 steps from there did not converge either); with 1000 its
/// longest converged solves took 261-529 steps earlier on, a different path, and it
/// completed to 0.25 (101 s).
pub const SWEEP_MAX_ITERATIONS: usize = 1000;

/// Iteration cap of the solves that bisect a step to locate its event. A solve there that
/// needs more has crossed a fold between the bracket's ends (the state it starts from has
/// ceased to exist) and counts as unclean: the bracket closes on the fold, and the located
/// event's solve, with the full [`SWEEP_MAX_ITERATIONS`], follows the snap from there.
/// Measured on the report's 100-bubble foam at theta = 0 (0.001 to 0.08): of 482 bisection
/// solves, 456 converged, 443 of them within 5 steps and 13 in 466-894; the 26 others ran to
/// the cap of 1000 (5 s each), and the step to 0.077 took 118 s.
pub const BISECTION_MAX_ITERATIONS: usize = 200;

/// Iteration cap of the local solve after an event: it is only a start for the whole-foam
/// solve, which follows whatever it ends with.
pub const LOCAL_MAX_ITERATIONS: usize = 200;

/// Sweep settings.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepParams {
    pub phi_start: Real,
    pub phi_end: Real,
    /// Negative for a sweep down, `phi_end` below `phi_start` (the box shrinks; an event is
    /// located in the step the same way, its bracket running down).
    pub step: Real,
    /// Critical length `L_c` of the events (films below it merge away, sides closer than
    /// it split).
    pub critical_length: Real,
    /// Make topological changes (false: the first one due ends the sweep).
    pub topology: bool,
    /// How many times a step with an event is halved back to locate it (default 8: events
    /// within `step / 256` of the quasi-static path); a later event of the same step is
    /// located to the same width from its narrower bracket, with fewer halvings.
    pub event_bisections: usize,
    /// Length of a film inserted by a split, in units of `L_c` (default 3).
    pub split_film_factor: Real,
    /// Width of the neck a merge opens between the joined sides, in units of `L_c`
    /// (default 0: the joined arcs are bent so that the bubbles keep their areas exactly;
    /// measured with 2 on the 4 x 4 lattice through phim: 3 merges where 0 gives 5, and areas
    /// moved by up to 20 % before the re-solve).
    pub merge_neck_factor: Real,
    /// At a converged state, split where two sides come closer than this, in units of `L_c`
    /// (default 0: only where they cross).
    pub split_gap_factor: Real,
    /// After an event, first solve only the faces within this many rings of it, the rest
    /// of the foam held fixed, then the whole foam (0: the whole foam at once); on large
    /// foams more rings, up to [`LOCAL_RINGS_MAX`] (see there). Default 2:
    /// measured on 400-bubble foams (theta = 15.9 deg, 0.001 to 0.02) the event solves took
    /// 23.0 s whole and 6.5 s with 2 rings, the same events; on 100 bubbles (theta = 6.26
    /// deg, 0.001 to 0.08) 3 rings, a third of that foam, were slower than 2 (19.5 s of
    /// local solves against 7.9 s).
    pub local_rings: usize,
    /// A merge whose local solve fails is undone at once (default true; false: the whole
    /// foam is solved from the state before the local solve, as without local solves).
    /// Measured on those 400 bubbles: 42 of 44 local solves failed, every one a merge that
    /// the whole-foam solve also rejected. A failed line search counts as a failure too:
    /// measured at theta = 0 (100 bubbles, phi = 0.06, held merges tried again), 104 of the
    /// 122 local solves of one step failed their line search (step 1e-12), the whole-foam
    /// solve after each then turned a border inside out (71 times), and the step took 57 s.
    pub trust_local_failure: bool,
    /// A merge whose local solve converges to a state that the whole-foam solve's split check
    /// would split back across the merge's own pair is undone at once, without that solve
    /// (default false: the whole foam is solved first and the check made there). Undoing
    /// restores the state before the merge, so where the whole-foam solve would have split
    /// back too the sweep is the same bit for bit. But it does not always: relaxing the rest
    /// of the foam can uncross the merged border's sides, and the merge then stands (a T1).
    /// Measured on 1500 bubbles at theta = 0 (phi 0.010 -> 0.011, 14 merges and 14 splits
    /// standing): the same row bit for bit, 90 whole-foam solves against 250, the step 340 s
    /// against 453 s. On 100 bubbles at theta = 0 (seed 1, 0.001 -> 0.06) the rows part at
    /// 0.026, where without it a merge stands and a split follows, and with it the film is
    /// held (82 merges against 111 at 0.06, E/N 1.760205 against 1.757718, 91 s against
    /// 137 s). So it is off: the whole-foam equilibrium decides whether a merge stands.
    pub trust_local_split_back: bool,
    /// A held film's merge is tried again once the film presses on its floor this many
    /// times as hard as at its last trial (default [`RETRY_FORCE_FACTOR`]; infinite: never).
    /// Measured on the report's 100-bubble foam (seed 1) to 0.25: without retries theta = 0
    /// keeps nearly every film held (all 200 borders to the end), its E/N rises from 0.08
    /// and its osmotic pressure is negative from 0.08 (-0.45 at 0.185, where it stopped);
    /// with them E/N falls to 0.141 and the pressure stays positive to 0.145 (150 borders
    /// there, 128 at 0.25), and 2.56 deg ends at E/N 1.721735 against 1.736935. (Off until
    /// the solves outside merge trials stopped at an inverted border: the retries then
    /// ended theta = 0 at 0.065 and 2.56 deg at 0.132.)
    pub retry_force_factor: Real,
    /// A step whose only events are holds (merges with no valid outcome, undone) makes them
    /// at the end of the step, without locating them: a hold changes no topology, and the
    /// film it keeps is at `HOLD_FACTOR * L_c` either way. A step with a merge that stands or
    /// a split is bisected as before (default true; false: every event is located).
    pub holds_at_step_end: bool,
    /// Locate the events of a step by bisection (default true). False: every event is made
    /// at the end of its step, from the state the step's solve reaches with the films that
    /// fell below `L_c` held at their floors; the events then lag the quasi-static path by up
    /// to one step (REPORT.md, wet-disordered, measures what that changes).
    pub locate_events: bool,
    /// How a located event's bracket is narrowed ([`EventLocation`]; default
    /// [`EventLocation::Bisection`]: with the secant the report's 100-bubble theta = 0 sweep
    /// stops at 0.114, see there).
    pub event_location: EventLocation,
    /// Stop with [`SweepStop::TimeLimit`] after the first step that ends past this many
    /// seconds of wall time (0: no limit, the default).
    pub time_limit_s: Real,
    /// A step whose solve stops at the round-off floor of the geometry above the tolerance,
    /// but within [`ROUND_OFF_RETRY_MAX`] times it, is taken again from the state before it
    /// at the looser tolerance [`round_off_tolerance`] (the row's `tolerance` says so); the
    /// next step goes on at `solver.tolerance` (default true; false: such a step stops the
    /// sweep, [`SweepStop::SolveFailed`]). Measured on the 1500-bubble sweep at 2.56 deg:
    /// two such stops, at phi = 0.18443 (1.24 times the tolerance) and 0.24363 (2.9 times),
    /// each deterministic, and each taken past by hand in this way before this setting.
    pub round_off_retry: bool,
    /// Refine the KKT solves of the Newton steps only to
    /// [`solver::linalg::RELAXATION_REFINE_RTOL`] (inexact Newton steps, default true; never at
    /// theta = 0: [`inexact_steps`]). False: to the round-off floor, as every sweep did before
    /// 76f231c (scene key `sweep.inexact_steps`). The two part at round-off level, and over
    /// many steps a marginal event can go the other way: at 9.53 deg on 1500 bubbles they
    /// part at 0.033 (2985 borders against 2984), which is why the reference sweeps of
    /// `reference-data/sweeps-1500/` are rerun with false.
    pub inexact_steps: bool,
    /// At theta = 0, keep every accepted Newton step of the event loop's and the
    /// bisection's solves free of crossing arcs ([`SolverParams::crossing_stop`]: a step that
    /// makes two sides of one border cross ends the solve where they have just crossed, and
    /// the event loop splits them there; a step that makes other arcs cross is halved), except
    /// in the solves of a merge being tried; and review the held contacts of those solves
    /// only at convergence and after a failed line search, not at each stall
    /// ([`SolverParams::stall_review`]). Default true since December 25, 2026 (scene key
    /// `sweep.crossing_stop`; false: as every sweep before). No effect at theta > 0.
    ///
    /// Without it a solve checks for crossing sides only once it has converged, and a solve
    /// that travels far, past a fold, can move bubbles through each other on the way, past
    /// the first touch of two sides where the split belongs. Without the stall review's
    /// leaving out, the stop alone mended that and none of the folds: at a fold the solve
    /// stalls near a residual of 1e-7, and each stall review released 22 to 52 of its 130
    /// contacts, which closed again within a few iterations, so that the solve never left the
    /// fold (the gate's `theta_0_sweeps_split_where_sides_first_cross`).
    ///
    /// Measured with both, against without (the default before):
    /// * 30 bubbles (voronoi-wet, seeds 1-5, 0.001 -> 0.15): all five sweeps complete
    ///   against four (seed 3 stopped at a fold at 0.135664), every row valid and E/N never
    ///   rising; E/N at 0.15 1.747129, 1.718352, 1.719721, 1.731811 and 1.708195 (without:
    ///   1.757837, 1.729766, seed 3 stopped, 1.734919, 1.709504); 41-55 s each.
    /// * The report's 100 bubbles (wet-disordered, seed 1, 0.001 -> 0.25): the wet limit at
    ///   0.194 (Pi sqrt(<A>) = 5.0e-3) against 0.180; 858 merges, 768 splits, 1276 holds
    ///   against 905, 800, 2007; E/N 1.774633 at 0.03 against 1.780904, never rising;
    ///   1427.5 s against 3418.1 s (sharing the machine). The finite-angle sweeps give the
    ///   same rows.
    /// * Stopping also in merge trials split every theta = 0 merge back at its first step
    ///   (the merged border's sides cross at its neck before it opens: 0 merges stood on 100
    ///   bubbles to 0.01).
    /// * At theta > 0 the stop changed nothing measured (100 bubbles, seed 1, 6.26 deg,
    ///   0.001 -> 0.1: every column of every row the same but the time), and the check costs
    ///   about 8 ms a step on 1500 bubbles; so it is made at theta = 0 only.
    pub crossing_stop: bool,
    pub solver: SolverParams,
    /// Index of the first step to run (`phi = phi_start + k * step` for `k >= start_index`):
    /// a resumed sweep passes the index after its last finished row, so that every `phi` is
    /// computed by the same expression as in an uninterrupted run (bit for bit).
    pub start_index: usize,
}

impl SweepParams {
    /// The liquid fraction step `k` is asked for (the one expression of it, see
    /// [`SweepParams::start_index`]).
    pub fn phi(&self, k: usize) -> Real {
        self.phi_start + k as Real * self.step
    }
}

impl Default for SweepParams {
    /// The paper's protocol: 0.03 to 0.25 in steps of 0.001, `L_c = 1e-4`.
    fn default() -> Self {
        SweepParams {
            phi_start: 0.03,
            phi_end: 0.25,
            step: 0.001,
            critical_length: 1e-4,
            topology: true,
            event_bisections: 8,
            split_film_factor: 3.0,
            merge_neck_factor: 0.0,
            split_gap_factor: 0.0,
            local_rings: 2,
            trust_local_failure: true,
            trust_local_split_back: false,
            retry_force_factor: RETRY_FORCE_FACTOR,
            holds_at_step_end: true,
            locate_events: true,
            event_location: EventLocation::Bisection,
            time_limit_s: 0.0,
            round_off_retry: true,
            inexact_steps: true,
            crossing_stop: true,
            // Films held at or merged near L_c put the round-off floor of the forces at
            // eps X / L_c ~ 1e-11 (box X ~ 10) to 4e-11 (1500 bubbles): a sweep asks for
            // 1e-10 E/N, above it, instead of the single solve's 1e-12.
            solver: SolverParams {
                certify: false,
                tolerance: SWEEP_TOLERANCE,
                max_iterations: SWEEP_MAX_ITERATIONS,
                // Whole-foam solves after an event crawl on the Maratos effect at 1500
                // bubbles without them (see there: 10 times slower on a 3.62 deg step). The
                // local and bisection solves, whose iterates locate events, make none.
                corrections_after_poor_steps: solver::CORRECTIONS_AFTER_POOR_STEPS,
                ..SolverParams::default()
            },
            start_index: 0,
        }
    }
}

/// Observables after one step (the CSV columns of `wetfoam sweep`; read back by the report,
/// which takes files from before `max_force_residual` was a column: it is NaN there).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SweepRow {
    /// Step index `k` (`phi = phi_start + k * step` was asked for).
    pub step: usize,
    pub phi: Real,
    pub energy_per_bubble: Real,
    pub n_borders: usize,
    pub mean_border_area: Real,
    pub max_border_area: Real,
    /// `<A_pb>_pred = (<A>/2) phi / (1 - phi)` (the paper's eqn. pred_area with 2N/N_pb = 1).
    pub pred_border_area: Real,
    pub merges: usize,
    pub splits: usize,
    pub detachments: usize,
    /// Films held at the critical scale in this step (see [`EventCounts::holds`]).
    pub holds: usize,
    pub min_film_length: Real,
    pub osmotic_pressure: Real,
    pub iterations: usize,
    pub converged: bool,
    pub valid: bool,
    /// `|grad E - J^T p|_inf` where the step's last solve ended
    /// ([`solver::SolveReport::max_force_residual`]).
    #[serde(default = "not_recorded")]
    pub max_force_residual: Real,
    pub max_area_error: Real,
    /// Worst relative bubble-area error right after an event of this step, before the
    /// re-solve (0 without events).
    pub max_event_area_error: Real,
    pub wall_time_s: Real,
    /// The solver's relative force tolerance in this step: `solver.tolerance`, or looser
    /// where the step was taken again past the round-off floor
    /// ([`SweepParams::round_off_retry`]). NaN in a CSV from before this column.
    #[serde(default = "not_recorded")]
    pub tolerance: Real,
}

/// [`SweepParams::round_off_retry`] takes a step again at the round-off floor only when the
/// floor stop's relative force residual is at most this many times the tolerance: a floor
/// far above the tolerance says the state is ill-posed there (a film about to vanish), not
/// that the last digits are out of reach. The two stops measured were at 1.24 and 2.9 times.
pub const ROUND_OFF_RETRY_MAX: Real = 10.0;

/// The tolerance at which a solve that stopped at the round-off floor with relative force
/// residual `relative_residual` (force residual over E/N) is taken again: twice it, to two
/// digits rounded up (1.233e-10 -> 2.5e-10), so that the same floor converges.
pub fn round_off_tolerance(relative_residual: Real) -> Real {
    let t = 2.0 * relative_residual;
    let e = t.log10().floor() as i32 - 1;
    let digits = (t / 10.0_f64.powi(e)).ceil();
    // The double nearest to "25e-11", as a user would type it (not 25 * 1e-11's rounding).
    format!("{digits}e{e}").parse().unwrap_or(t)
}

/// A column that an older sweep CSV does not have.
fn not_recorded() -> Real {
    Real::NAN
}

/// Scale the box and all positions so that the liquid fraction is `phi` for the current
/// targets (areas scale by the same factor squared; the next solve restores them).
pub fn set_liquid_fraction(net: &mut Network, phi: Real) {
    let sum_a: Real = net.faces.iter().filter_map(|f| f.target()).sum();
    let want = sum_a / (1.0 - phi);
    let s = (want / net.lattice.area()).sqrt();
    net.lattice = net.lattice.scaled(s);
    for x in &mut net.positions {
        *x *= s;
    }
}

/// The shortest film and its length.
fn shortest_film(net: &Network) -> Option<(u32, Real)> {
    (0..net.n_edges())
        .filter(|&e| net.edge_kind(EdgeId(e as u32)) == EdgeKind::Film)
        .map(|e| (e as u32, net.edge_length(EdgeId(e as u32))))
        .min_by(|a, b| a.1.total_cmp(&b.1))
}

/// Counts of topological events, and the worst bubble-area error right after an event
/// (before the re-solve), relative to the target.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct EventCounts {
    pub merges: usize,
    pub splits: usize,
    pub detachments: usize,
    /// Merge trials with no valid outcome, whose films were held (again) at
    /// `HOLD_FACTOR * L_c`, retries of held merges included (the merges and splits of such a
    /// trial are not counted).
    pub holds: usize,
    pub max_event_area_error: Real,
}

impl EventCounts {
    pub fn total(&self) -> usize {
        self.merges + self.splits + self.detachments
    }
    fn add(&mut self, o: &EventCounts) {
        self.merges += o.merges;
        self.splits += o.splits;
        self.detachments += o.detachments;
        self.holds += o.holds;
        self.max_event_area_error = self.max_event_area_error.max(o.max_event_area_error);
    }
}

/// A topological change that no rule makes, named by its faces and edges.
#[derive(Clone, Debug, PartialEq, Serialize, thiserror::Error)]
pub enum TopologyError {
    #[error("merge of film {edge} not made: {message}")]
    Merge { edge: u32, message: String },
    #[error("split of border {border} not made: {message}")]
    Split { border: u32, message: String },
    #[error("more than {max} events in one solve")]
    TooMany { max: usize },
    #[error(
        "bubbles {a} and {b} were split apart and merged again {times} times in one solve: \
         neither topology has a nearby equilibrium"
    )]
    Cycle { a: u32, b: u32, times: usize },
    #[error("after an event the network is inconsistent: {message}")]
    Invariant { message: String },
    #[error("the sweep's wall-time limit passed during the events of a step")]
    TimeLimit,
}

/// Settings of the event loop.
#[derive(Clone, Debug, PartialEq)]
pub struct EventParams {
    pub critical_length: Real,
    pub split_film_factor: Real,
    /// Width of the neck a merge opens, in units of `L_c`.
    pub merge_neck_factor: Real,
    /// Give up (with [`TopologyError::TimeLimit`]) once this instant has passed.
    pub deadline: Option<Instant>,
    /// A converged state is split where two sides come closer than this, in units of `L_c`
    /// (0: only where they cross).
    pub split_gap_factor: Real,
    pub max_events: usize,
    /// After an event, first solve only the faces within this many rings of it (the rest
    /// of the foam held fixed), then the whole foam (0: the whole foam at once).
    pub local_rings: usize,
    /// A merge whose local solve fails has no valid outcome (no whole-foam solve is tried).
    pub trust_local_failure: bool,
    /// See [`SweepParams::trust_local_split_back`].
    pub trust_local_split_back: bool,
    /// See [`SweepParams::retry_force_factor`].
    pub retry_force_factor: Real,
    /// Bubble pairs whose merge had no valid outcome at the end of the step being located
    /// (and that were not held before the step): held without a trial at the step's earlier
    /// events, where the borders are smaller, instead of being tried again at each of them.
    /// The bisection does not locate them either: their films are held where they fall below
    /// `L_c` in its solves, so that it brackets only the events that change the topology.
    /// Measured on 1500 bubbles (theta = 6.26 deg, 0.001 to 0.03): 390 s to 269 s, the same
    /// rows to 1e-6 in E/N (each such film had cost a bisection, a located solve and a new
    /// attempt at the step's end: 10 of them in the step to 0.026, 73 s to 32 s). On 100
    /// bubbles (0.001 to 0.1) the rows then depend more on the step (see the README).
    pub known_holds: Vec<[u32; 2]>,
    /// See [`SweepParams::inexact_steps`].
    pub inexact_steps: bool,
    /// See [`SweepParams::crossing_stop`].
    pub crossing_stop: bool,
}

impl EventParams {
    fn from_sweep(p: &SweepParams) -> Self {
        EventParams {
            critical_length: p.critical_length,
            split_film_factor: p.split_film_factor,
            merge_neck_factor: p.merge_neck_factor,
            deadline: None,
            split_gap_factor: p.split_gap_factor,
            max_events: MAX_EVENTS_PER_SOLVE,
            local_rings: p.local_rings,
            trust_local_failure: p.trust_local_failure,
            trust_local_split_back: p.trust_local_split_back,
            retry_force_factor: p.retry_force_factor,
            known_holds: Vec::new(),
            inexact_steps: p.inexact_steps,
            crossing_stop: p.crossing_stop,
        }
    }
}

impl Default for EventParams {
    fn default() -> Self {
        EventParams::from_sweep(&SweepParams::default())
    }
}

/// A film held because its bubbles cycled stays at least this many `L_c` long.
pub const HOLD_FACTOR: Real = 2.0;

/// A held film's merge is tried again once the film presses on its floor this many times as
/// hard as at its last trial ([`Network::hold_forces`]). A hold is made where the merged
/// border had no valid equilibrium yet; as phi grows, the film's natural length `l` falls
/// and the floor's force grows like `k (HOLD_FACTOR L_c - l)`. A film held at `l` between 0
/// and `L_c` presses with between `k L_c` and `2 k L_c`, so the force has at most doubled
/// when `l` reaches 0, where the borders touch: a factor of 2 retries every such merge
/// within `l >= -2 L_c` of that point (a few 1e-5 in phi for films shrinking like phi), and
/// a hold that keeps failing is tried about `log2` of its force's growth times. Measured at
/// theta = 0 (100 bubbles, seed 1): without retries 217 films were held at phi = 0.12 (of
/// 300), the osmotic pressure was negative from 0.08 and E/N rose; clearing the holds there
/// and solving again made 172 merges and 117 splits and lowered E/N from 1.7751 to 1.7249.
pub const RETRY_FORCE_FACTOR: Real = 2.0;

/// A pair of bubbles split apart more often than this within one solve has its film held
/// (measured: theta = 2.56 deg, 100 bubbles, stopped at phi = 0.173 with a cycle before; with
/// the hold it ran on to 0.25); a held pair that still cycles is a [`TopologyError::Cycle`].
pub const MAX_CYCLES: usize = 3;

/// The local solve after an event takes up to this many rings around it
/// ([`SweepParams::local_rings`] at least) while the region holds at most [`LOCAL_SHARE`] of
/// the bubbles. Measured on 1500 bubbles (theta = 6.26 deg, four steps at 0.035 and 0.052,
/// events at the step's end), the whole-foam Newton iterations with 2 / 3 / 4 / 5 rings:
/// 1718 / 1051 / 842 / 996. A wider region's converged local solve more often means a
/// merge that stands, so fewer whole-foam solves fail after it. (Below phi = 0.03, where the
/// events are mostly holds, the wider regions cost more than they save: 0.001 to 0.03,
/// bisected, took 273 s against 251 s with 2 rings and the code before this stop's floor
/// fix, the same events.)
pub const LOCAL_RINGS_MAX: usize = 4;

/// See [`LOCAL_RINGS_MAX`]. A merge's region holds about 30 bubbles at 2 rings, 55 at 3 and
/// 92 at 4 (measured at 1500 bubbles), so 8 % gives 2 rings below about 700 bubbles and 4
/// from about 1200. On 100 bubbles (0.001 to 0.1, theta = 6.26 deg) 3 / 4 / 5 rings were
/// slower than 2 (16.4 / 26.1 / 30.5 s against 13.9 s): there a local solve costs nearly
/// what a whole-foam solve does.
pub const LOCAL_SHARE: Real = 0.08;

/// Largest number of events within one solve before giving up.
pub const MAX_EVENTS_PER_SOLVE: usize = 10_000;

/// The result of [`solve_with_events`].
#[derive(Clone, Debug)]
pub struct EventSolve {
    pub report: solver::SolveReport,
    pub events: EventCounts,
    pub error: Option<TopologyError>,
    /// Only holds were to be made, and a merge stood or a split was due (the state is not
    /// to be used).
    pub event_due: bool,
}

impl EventSolve {
    /// Converged at a clean state (no event due) without a topology error.
    pub fn clean(&self) -> bool {
        self.error.is_none() && self.report.converged()
    }
}

/// Largest change of a bubble area made by an event, relative to its target. Bubbles keep
/// their ids through events (they are numbered first: see [`Network::bubbles_first`]), so
/// the areas before and after match in order.
fn event_area_change(net: &Network, before: &[Real], targets_before: &[Real]) -> Real {
    net.bubble_areas()
        .iter()
        .zip(before)
        .zip(targets_before)
        .map(|((a, b), t)| (a - b).abs() / t)
        .fold(0.0, Real::max)
}

/// The bubble pair of faces `a` and `b`, smaller id first (the key of `held_films` and the
/// event loop's maps).
fn ordered_pair(a: FaceId, b: FaceId) -> [u32; 2] {
    [a.0.min(b.0), a.0.max(b.0)]
}

/// The bubble pair of film `e`.
fn pair_of(net: &Network, e: EdgeId) -> [u32; 2] {
    ordered_pair(net.face(e.half(0)), net.face(e.half(1)))
}

/// The faces whose neighbourhood is solved first after the split `sp`, and its bubble pair.
fn split_around(sp: &split::SplitEvent) -> (Vec<FaceId>, [u32; 2]) {
    let [a, b] = sp.bubbles;
    (vec![a, b, sp.borders[0], sp.borders[1]], ordered_pair(a, b))
}

/// `params` with the held films of `net` (films whose bubble pair is in
/// `net.held_films`, held at `HOLD_FACTOR * lc`); holds whose film is gone are dropped.
fn with_holds(
    net: &mut Network,
    params: &SolverParams,
    lc: Real,
    extra: &[[u32; 2]],
) -> SolverParams {
    let mut p = params.clone();
    let films: Vec<(EdgeId, [u32; 2])> = (0..net.n_edges() as u32)
        .map(EdgeId)
        .filter(|&e| net.edge_kind(e) == EdgeKind::Film)
        .map(|e| (e, pair_of(net, e)))
        .collect();
    net.held_films.retain(|k| films.iter().any(|(_, q)| q == k));
    let held = &net.held_films;
    net.hold_forces.retain(|(k, _)| held.contains(k));
    p.hold_films = films
        .iter()
        .filter(|(_, q)| net.held_films.contains(q) || extra.contains(q))
        .map(|(e, _)| (e.0, HOLD_FACTOR * lc))
        .collect();
    p
}

/// Keep only the bubble pairs of `keys` whose films are still at their floor: drop those
/// with no film left or with a film grown past it (released by the solver).
fn keep_at_floor(net: &Network, lc: Real, keys: &mut Vec<[u32; 2]>) {
    let floor = HOLD_FACTOR * lc * (1.0 + 1e-6);
    let (mut present, mut grown) = (Vec::new(), Vec::new());
    for e in (0..net.n_edges() as u32).map(EdgeId) {
        if net.edge_kind(e) == EdgeKind::Film {
            present.push(pair_of(net, e));
            if net.edge_chord(e).norm() > floor {
                grown.push(pair_of(net, e));
            }
        }
    }
    keys.retain(|k| present.contains(k) && !grown.contains(k));
}

/// Drop the holds of films that have grown past their floor (see [`keep_at_floor`]).
fn release_grown(net: &mut Network, lc: Real) {
    let mut held = std::mem::take(&mut net.held_films);
    keep_at_floor(net, lc, &mut held);
    net.held_films = held;
}

/// Solve at the current box, making every event the solve meets, until a clean state (see
/// the module doc). The report is the last solve's.
///
/// Merges are made one at a time from converged states: a film that falls below `L_c`
/// during a solve is first held at its floor (`HOLD_FACTOR * L_c`) and the solve goes on to
/// convergence; then the films still pressing on their floors are merged one by one, each
/// followed by a converged solve. A merge whose solve fails, or whose border is split back
/// into the same film, is undone and its film held for good ([`Network::held_films`]).
/// Measured on 100-bubble decorated foams: merging at the first stop, mid-solve, cascaded
/// through states with crossing sides and ended in failed solves.
pub fn solve_with_events(
    net: &mut Network,
    tensions: &Tensions,
    params: &SolverParams,
    ev: &EventParams,
) -> EventSolve {
    event_loop(net, tensions, params, ev, false)
}

/// `params` with the stops of a solve with events at `L_c` (`ev.critical_length`): a film
/// shorter than `L_c`, a border side collapsing below it, a border turned inside out and (at
/// theta = 0, [`SweepParams::crossing_stop`]) sides of a border that cross end the solve
/// (where the event loop makes its events, or the bisection learns that the state is not
/// clean).
fn event_stops(params: &SolverParams, ev: &EventParams, tensions: &Tensions) -> SolverParams {
    let lc = ev.critical_length;
    let crossing_stop = ev.crossing_stop && tensions.zero_contact_angle();
    SolverParams {
        film_stop: lc,
        crossing_stop: params.crossing_stop || crossing_stop,
        stall_review: params.stall_review && !crossing_stop,
        side_collapse_stop: lc,
        border_inversion_stop: true,
        ..params.clone()
    }
}

/// [`solve_with_events`]; with `holds_only`, it makes only the holds of merges with no valid
/// outcome, and ends with [`EventSolve::event_due`] (`net` is then to be discarded) when a
/// split is due or a merge stood. A merge that stands is undone and its film kept at its
/// floor untried, and the other candidates are still tried: every merge with no valid
/// outcome is then known to the caller ([`EventParams::known_holds`]). Measured on 1500
/// bubbles (theta = 6.26 deg): giving up at the first merge that stood left the candidates
/// after it untried, and each of them then cost the bisection a located event of its own.
fn event_loop(
    net: &mut Network,
    tensions: &Tensions,
    params: &SolverParams,
    ev: &EventParams,
    holds_only: bool,
) -> EventSolve {
    let lc = ev.critical_length;
    let p = SolverParams { hold_new_films: HOLD_FACTOR * lc, ..event_stops(params, ev, tensions) };
    net.bubbles_first();
    let trace = std::env::var_os("WETFOAM_TRACE_EVENTS").is_some();
    let mut events = EventCounts::default();
    let mut split_pairs: std::collections::BTreeMap<[u32; 2], usize> = Default::default();
    // Films that fell below L_c in this solve, held at their floors until they are merged.
    let mut candidates: Vec<[u32; 2]> = Vec::new();
    // The merge being tried: its pair and the state, counts and candidates before it.
    let mut trying: Option<Tried> = None;
    let done = |rep, events, error| EventSolve { report: rep, events, error, event_due: false };
    let due = |rep, events| EventSolve { report: rep, events, error: None, event_due: true };
    // The faces of the last event, whose neighbourhood is solved first.
    let mut around: Option<Vec<FaceId>> = None;
    // The converged solve of the state an undone merge went back to: that state needs no
    // new solve (the same floors hold it: its film was a candidate and is now held).
    let mut resume: Option<solver::SolveReport> = None;
    // (`holds_only`) The pairs whose merge stood, undone: held at their floors, not tried.
    let mut stood: Vec<[u32; 2]> = Vec::new();
    loop {
        if let Some(out) = time_up(ev, net, tensions, &p, events) {
            return out;
        }
        let rep = if let Some(rep) = resume.take() {
            around = None;
            rep
        } else {
            if let Some(seeds) = around.take().filter(|_| ev.local_rings > 0) {
                let lp = SolverParams {
                    free_vertices: Some(local_region(net, &seeds, ev.local_rings)),
                    certify: false,
                    max_iterations: p.max_iterations.min(LOCAL_MAX_ITERATIONS),
                    // Its iterates decide a merge (the first that turns the border inside
                    // out starts the wet T1): as they were (`CORRECTIONS_AFTER_POOR_STEPS`).
                    corrections_after_poor_steps: solver::CORRECTIONS_NEVER,
                    crossing_stop: p.crossing_stop && trying.is_none(),
                    ..with_holds(net, &p, lc, &[&candidates[..], &stood].concat())
                };
                let before = net.clone();
                let local = minimise(net, tensions, &lp, ev.inexact_steps);
                if trace {
                    eprintln!(
                        "local solve: {:?} ({} it, {:.3} s)",
                        local.termination, local.iterations, local.wall_time_s
                    );
                }
                if local.converged() && holds_only && trying.is_some() {
                    // A merge that converges locally most likely stands: it is undone without
                    // its whole-foam solve (if it would not stand, the located event finds
                    // that out).
                    let t = trying.take().expect("checked");
                    resume = Some(set_aside(net, &mut events, &mut candidates, &mut stood, t));
                    continue;
                } else if local.converged() {
                    if ev.trust_local_split_back
                        && trying.as_ref().is_some_and(|t| splits_back(net, ev, t))
                    {
                        // What the whole-foam solve's split check would most often find
                        // below, not always (see `SweepParams::trust_local_split_back`).
                        let t = trying.take().expect("checked");
                        let why = "split back (local solve)";
                        resume = Some(undo_merge(net, &mut events, &mut candidates, t, trace, why));
                        continue;
                    }
                    add_candidates(net, &local.new_holds, &stood, &mut candidates);
                } else if ev.trust_local_failure
                    && trying.is_some()
                    && matches!(
                        local.termination,
                        Termination::BorderInverted { .. }
                            | Termination::SidesCollapsing { .. }
                            | Termination::LineSearchFailed { .. }
                    )
                {
                    // A merged border that went through zero area: its other two sides
                    // crossed on the way (a T1: split there), or only its first two (no valid
                    // merge: held below).
                    let key = trying.as_ref().expect("checked").key;
                    if let Some((c, pair)) = t1_sides(net, &local, key) {
                        if trace {
                            eprintln!(
                                "bubbles {key:?}: the merged border's sides {pair:?} crossed before it inverted"
                            );
                        }
                        if holds_only {
                            let t = trying.take().expect("checked");
                            resume =
                                Some(set_aside(net, &mut events, &mut candidates, &mut stood, t));
                            continue;
                        }
                        let bubble_before = net.bubble_areas();
                        if let Ok(sp) = split::wet_split(net, &c, ev.split_film_factor * lc) {
                            let (faces, pair) = split_around(&sp);
                            around = Some(faces);
                            let areas = &bubble_before;
                            if let Err(e) =
                                split_made(net, &mut events, &mut split_pairs, pair, areas, trace)
                            {
                                return done(local, events, Some(e));
                            }
                            continue;
                        }
                    }
                    let t = trying.take().expect("checked");
                    let why = "the local solve failed";
                    resume = Some(undo_merge(net, &mut events, &mut candidates, t, trace, why));
                    continue;
                } else {
                    *net = before;
                }
            }
            // A border turned inside out on the way ends the solve only when a merge is being
            // tried (the mark of one with no valid outcome): elsewhere it is a Newton step's
            // overshoot that the next steps undo. Measured at theta = 0 on 40 and 60 bubbles:
            // the first solve at phi = 0.001 inverted a small border at its first step and
            // stopped the sweep there; without the stop it converges, valid, in 12 steps.
            let sp = SolverParams {
                border_inversion_stop: trying.is_some(),
                crossing_stop: p.crossing_stop && trying.is_none(),
                ..with_holds(net, &p, lc, &[&candidates[..], &stood].concat())
            };
            let rep = minimise(net, tensions, &sp, ev.inexact_steps);
            add_candidates(net, &rep.new_holds, &stood, &mut candidates);
            if !matches!(rep.termination, Termination::SidesTouched { .. }) {
                // (A solve stopped where sides touched is midway: its held films stand off
                // their floors where the box grew under them until the solve goes on, and
                // keep their holds. Measured on 1500 bubbles at theta = 0 (0.031 -> 0.032):
                // released there, all 459 holds were lost at a located split, and the solve
                // after it tried their 461 merges again, each failing.)
                release_grown(net, lc);
                keep_at_floor(net, lc, &mut candidates);
            }
            if trace {
                eprintln!(
                    "solve: {:?} ({} it, {:.3} s, area error {:.1e}, {} contacts held), {} held, {} candidates",
                    rep.termination,
                    rep.iterations,
                    rep.wall_time_s,
                    rep.max_area_error,
                    rep.active_contacts,
                    net.held_films.len(),
                    candidates.len()
                );
            }
            rep
        };
        if events.total() >= ev.max_events {
            return done(rep, events, Some(TopologyError::TooMany { max: ev.max_events }));
        }
        // (With `hold_new_films` the solver holds a vanishing film instead of stopping: a solve
        // either converges or fails, or with `crossing_stop` ends where sides touched, which
        // are split there as a converged state's crossing sides are.)
        let touched = matches!(rep.termination, Termination::SidesTouched { .. });
        let contacts =
            if rep.converged() || touched { contacts_to_split(net, ev) } else { Vec::new() };
        if !rep.converged() && contacts.is_empty() {
            // The merge being tried has no equilibrium to reach: undo it, hold its film.
            if let Some(t) = trying.take() {
                let why = "the solve failed";
                resume = Some(undo_merge(net, &mut events, &mut candidates, t, trace, why));
                continue;
            }
            return done(rep, events, None);
        }
        // Converged (or sides touched). Crossing sides first: split them.
        if holds_only && trying.is_none() && !contacts.is_empty() {
            return due(rep, events);
        }
        if let Some(c) = contacts.first() {
            if trace {
                eprintln!(
                    "split at border {} sides {:?} gap {:e} ({} contacts)",
                    c.border.0,
                    c.sides,
                    c.gap,
                    contacts.len()
                );
            }
            let bubble_before = net.bubble_areas();
            match split::wet_split(net, c, ev.split_film_factor * lc) {
                Ok(sp) => {
                    let (faces, key) = split_around(&sp);
                    around = Some(faces);
                    if trying.as_ref().is_some_and(|t| undoes(t, key)) {
                        // Merged, then split back: the merged border has no valid
                        // equilibrium (its new sides cross) and the film had none either:
                        // two borders touching at a point. Undo the merge, hold the film.
                        let t = trying.take().expect("checked");
                        let why = "split back";
                        resume = Some(undo_merge(net, &mut events, &mut candidates, t, trace, why));
                        continue;
                    }
                    // Split back, but the state before the merge is not valid (see
                    // `undoes`): the film is re-laid over the overlap and the solve goes on,
                    // as after any split. If that solve fails, the merge is undone and the
                    // film held.
                    if trace && trying.as_ref().is_some_and(|t| t.key == key) {
                        eprintln!(
                            "bubbles {key:?}: split back after their merge; the state before it is not valid: film re-laid"
                        );
                    }
                    if holds_only {
                        return due(rep, events);
                    }
                    let areas = &bubble_before;
                    if let Err(e) =
                        split_made(net, &mut events, &mut split_pairs, key, areas, trace)
                    {
                        return done(rep, events, Some(e));
                    }
                    continue;
                }
                Err(e) => {
                    if let Some(t) = trying.take() {
                        // The merged border pinches where no split applies (a corner on
                        // the opposite side): no valid outcome of the merge either.
                        let why = "no split";
                        resume = Some(undo_merge(net, &mut events, &mut candidates, t, trace, why));
                        continue;
                    }
                    let error = TopologyError::Split { border: c.border.0, message: e.to_string() };
                    return done(rep, events, Some(error));
                }
            }
        }
        // A clean converged state: the merge being tried stands if the state is valid (a
        // corner of the merged border turned inside out is not).
        if trying.is_some() && !validity::check(net).is_valid() {
            let t = trying.take().expect("checked");
            let why = "invalid state";
            resume = Some(undo_merge(net, &mut events, &mut candidates, t, trace, why));
            continue;
        }
        if holds_only && trying.is_some() {
            let t = trying.take().expect("checked");
            resume = Some(set_aside(net, &mut events, &mut candidates, &mut stood, t));
            continue;
        }
        trying = None;
        // Converged films below L_c that are not held (the stop only sees them shrink).
        for e in merge::short_wet_films(net, lc) {
            let key = pair_of(net, e);
            if !net.held_films.contains(&key) && !candidates.contains(&key) && !stood.contains(&key)
            {
                candidates.push(key);
            }
        }
        if candidates.is_empty() {
            let force_tol = p.tolerance * rep.energy.abs() / net.n_bubbles() as Real;
            let retry = holds_to_retry(net, &rep, ev.retry_force_factor, force_tol);
            if trace && !retry.is_empty() {
                eprintln!("held pairs {retry:?} press harder on their floors: merges tried again");
            }
            net.held_films.retain(|k| !retry.contains(k));
            candidates.extend(retry);
        }
        let Some(key) = candidates.first().copied() else {
            if !stood.is_empty() {
                return due(rep, events);
            }
            return done(rep, events, None);
        };
        let Some(edge) = film_of(net, key) else {
            candidates.remove(0);
            continue;
        };
        if ev.known_holds.contains(&key) {
            if trace {
                eprintln!("bubbles {key:?}: no valid merge at the step's end; held");
            }
            candidates.remove(0);
            let force = floor_force(net, &rep, key).unwrap_or(0.0);
            hold(net, &mut events, key, force);
            resume = Some(rep);
            continue;
        }
        trying = Some(Tried {
            key,
            net: net.clone(),
            events,
            candidates: candidates.clone(),
            report: rep.clone(),
        });
        candidates.remove(0);
        let bubble_before = net.bubble_areas();
        match merge::wet_merge(net, edge, ev.merge_neck_factor * lc) {
            Ok(m) => {
                around = Some(vec![m.bubbles[0], m.bubbles[1], m.borders[0]]);
                if m.detached.is_some() {
                    events.detachments += 1;
                } else {
                    events.merges += 1;
                }
            }
            Err(merge::MergeError::AreaNotKept { .. }) => {
                // No joined arc goes round the bubble (its other films' ends too close):
                // no valid outcome of the merge (the network is as it was).
                let t = trying.take().expect("set above");
                let why = "no joined arc keeps the areas";
                resume = Some(undo_merge(net, &mut events, &mut candidates, t, trace, why));
                continue;
            }
            Err(e) => {
                let error = TopologyError::Merge { edge: edge.0, message: e.to_string() };
                return done(rep, events, Some(error));
            }
        }
        if trace {
            eprintln!("merge of bubbles {key:?} (film {})", edge.0);
        }
        if let Err(e) = after_event(net, &bubble_before, &mut events, trace) {
            return done(rep, events, Some(e));
        }
    }
}

/// The side contacts that the split check of a converged state splits, nearest first.
fn contacts_to_split(net: &Network, ev: &EventParams) -> Vec<split::SideContact> {
    split::side_contacts(net, ev.split_gap_factor * ev.critical_length + Real::MIN_POSITIVE)
}

/// Whether a split that lays a film between the bubble pair `key` undoes the merge `tried`
/// (split back): it is the merge's own pair, and the state before the merge is valid. If
/// that state is not valid (its film's bubbles overlap past the film's ends, the film held
/// short on the branch where its borders' corners turn inside out), going back to it is no
/// outcome: the film the split laid over the overlap is kept instead.
fn undoes(tried: &Tried, key: [u32; 2]) -> bool {
    tried.key == key && validity::check(&tried.net).is_valid()
}

/// Whether the merge `tried` would be undone as split back if `net` were the converged
/// state of its whole-foam solve: the first contact the split check splits ([`undoes`]).
fn splits_back(net: &Network, ev: &EventParams, tried: &Tried) -> bool {
    let Some(c) = contacts_to_split(net, ev).into_iter().next() else { return false };
    let mut t = net.clone();
    split::wet_split(&mut t, &c, ev.split_film_factor * ev.critical_length)
        .is_ok_and(|sp| undoes(tried, split_around(&sp).1))
}

/// Add the bubble pairs of the films `held` (a solve's new holds) to `candidates`, except
/// those in `untried`.
fn add_candidates(
    net: &Network,
    held: &[u32],
    untried: &[[u32; 2]],
    candidates: &mut Vec<[u32; 2]>,
) {
    for &e in held {
        let key = pair_of(net, EdgeId(e));
        if !candidates.contains(&key) && !untried.contains(&key) {
            candidates.push(key);
        }
    }
}

/// The vertices of the faces within `rings` rings of `seeds` (ring 0: the seeds' own
/// vertices; each ring adds every face that shares a vertex with the region). More rings, up
/// to [`LOCAL_RINGS_MAX`], while the region holds at most [`LOCAL_SHARE`] of the bubbles.
fn local_region(net: &Network, seeds: &[FaceId], rings: usize) -> Vec<bool> {
    let halves = || (0..2 * net.n_edges() as u32).map(HalfEdgeId);
    let mut in_face = vec![false; net.faces.len()];
    for f in seeds {
        if let Some(x) = in_face.get_mut(f.idx()) {
            *x = true;
        }
    }
    let bubbles_in =
        |faces: &[bool]| faces.iter().zip(&net.faces).filter(|(&i, f)| i && f.is_bubble()).count();
    let cap = LOCAL_SHARE * net.n_bubbles() as Real;
    let mut free = vec![false; net.n_vertices()];
    let mut ring = 0;
    loop {
        for h in halves() {
            if in_face[net.face(h).idx()] {
                free[net.origin(h).idx()] = true;
            }
        }
        if ring == rings.max(LOCAL_RINGS_MAX) {
            break;
        }
        let mut next = in_face.clone();
        for h in halves() {
            if free[net.origin(h).idx()] {
                next[net.face(h).idx()] = true;
            }
        }
        if ring >= rings && bubbles_in(&next) as Real > cap {
            break;
        }
        in_face = next;
        ring += 1;
    }
    if std::env::var_os("WETFOAM_TRACE_EVENTS").is_some() {
        eprintln!("local region: {} bubbles, {ring} rings", bubbles_in(&in_face));
    }
    free
}

/// Past `ev.deadline`: the [`TopologyError::TimeLimit`] outcome, with a report of the state as
/// it is (no iteration).
fn time_up(
    ev: &EventParams,
    net: &mut Network,
    tensions: &Tensions,
    params: &SolverParams,
    events: EventCounts,
) -> Option<EventSolve> {
    ev.deadline.filter(|&d| Instant::now() > d).map(|_| {
        let p = SolverParams { max_iterations: 0, ..params.clone() };
        let report = minimise(net, tensions, &p, ev.inexact_steps);
        EventSolve { report, events, error: Some(TopologyError::TimeLimit), event_due: false }
    })
}

/// A merge being tried: its bubble pair and what came before it.
struct Tried {
    key: [u32; 2],
    net: Network,
    events: EventCounts,
    candidates: Vec<[u32; 2]>,
    /// The converged solve of `net`.
    report: solver::SolveReport,
}

/// Undo the merge being tried (it had no valid outcome: `why`) and hold its film for good;
/// returns the converged solve of the state it goes back to.
fn undo_merge(
    net: &mut Network,
    events: &mut EventCounts,
    candidates: &mut Vec<[u32; 2]>,
    tried: Tried,
    trace: bool,
    why: &str,
) -> solver::SolveReport {
    if trace {
        eprintln!("bubbles {:?}: {why} after their merge; back to their film, held", tried.key);
    }
    let (key, report) = go_back(net, events, candidates, tried);
    let force = floor_force(net, &report, key).unwrap_or(0.0);
    hold(net, events, key, force);
    report
}

/// The floor's multiplier on the film of the bubble pair `key` where the solve `rep` of
/// `net` ended, if that film was held at its floor.
fn floor_force(net: &Network, rep: &solver::SolveReport, key: [u32; 2]) -> Option<Real> {
    let e = film_of(net, key)?;
    rep.floor_forces.iter().find(|(f, _)| *f == e.0).map(|(_, l)| *l)
}

/// Hold the film of the bubble pair `key` (count it), with `force` as the floor's force at
/// its last merge trial.
fn hold(net: &mut Network, events: &mut EventCounts, key: [u32; 2], force: Real) {
    net.held_films.push(key);
    events.holds += 1;
    net.update_hold_force(key, |_| force);
}

/// The held pairs whose films press on their floors at least `factor` times as hard as at
/// their last merge trial, in the order they were held: their merges are due to be tried
/// again.
///
/// A pair held with no force known (its film was not at its floor when its merge was tried,
/// or the state was saved before forces were kept: a force below `force_tol`) is not retried
/// at once: the force it presses with now becomes its baseline. That is the force the floor
/// would have had at the trial (the film is pushed up to the floor from where it was tried).
/// Measured on 1500 bubbles (theta = 6.26 deg) from a state saved at phi = 0.03 without
/// forces: retrying such pairs as soon as they pressed made 394 holds in the first step.
fn holds_to_retry(
    net: &mut Network,
    rep: &solver::SolveReport,
    factor: Real,
    force_tol: Real,
) -> Vec<[u32; 2]> {
    if !factor.is_finite() {
        return Vec::new();
    }
    let mut retry = Vec::new();
    for i in 0..net.held_films.len() {
        let key = net.held_films[i];
        let Some(now) = floor_force(net, rep, key) else { continue };
        net.update_hold_force(key, |before| match before {
            Some(b) if b >= force_tol => {
                if now >= factor * b {
                    retry.push(key);
                }
                b
            }
            _ => now,
        });
    }
    retry
}

/// Count a split that made a film between the bubble pair `key` in this solve, then check
/// the invariants and record its area change against `bubble_before` ([`after_event`]). A
/// pair split apart more than [`MAX_CYCLES`] times goes on splitting apart and merging
/// again: the film the split just made is held (two borders touching at a point); a held
/// pair that still does is a [`TopologyError::Cycle`].
fn split_made(
    net: &mut Network,
    events: &mut EventCounts,
    split_pairs: &mut std::collections::BTreeMap<[u32; 2], usize>,
    key: [u32; 2],
    bubble_before: &[Real],
    trace: bool,
) -> Result<(), TopologyError> {
    events.splits += 1;
    let n = split_pairs.entry(key).or_insert(0);
    *n += 1;
    if *n > MAX_CYCLES {
        if net.held_films.contains(&key) {
            return Err(TopologyError::Cycle { a: key[0], b: key[1], times: *n });
        }
        if trace {
            eprintln!("bubbles {key:?}: split {n} times in one solve; held");
        }
        hold(net, events, key, Real::MAX);
    }
    after_event(net, bubble_before, events, trace)
}

/// The wet T1 of the merge of the pair `key` whose local solve ended as `local` (see the
/// module doc): when it stopped at a border turned inside out, the nearest pair of that
/// border's sides that cross in `net` (the state one step before) other than the sides of
/// `key`'s bubbles, and the bubble pair across them.
fn t1_sides(
    net: &Network,
    local: &solver::SolveReport,
    key: [u32; 2],
) -> Option<(split::SideContact, [u32; 2])> {
    let Termination::BorderInverted { face, .. } = local.termination else { return None };
    split::border_side_contacts(net, FaceId(face), Real::MIN_POSITIVE)
        .into_iter()
        .map(|c| {
            let pair = ordered_pair(net.face(c.sides[0].twin()), net.face(c.sides[1].twin()));
            (c, pair)
        })
        .find(|&(_, pair)| pair != key)
}

/// Undo the merge being tried although it stood (a holds-only attempt: see [`event_loop`])
/// and set its pair aside in `stood`; returns the converged solve of the state it goes back
/// to.
fn set_aside(
    net: &mut Network,
    events: &mut EventCounts,
    candidates: &mut Vec<[u32; 2]>,
    stood: &mut Vec<[u32; 2]>,
    tried: Tried,
) -> solver::SolveReport {
    let (key, report) = go_back(net, events, candidates, tried);
    stood.push(key);
    report
}

/// Restore the state, counts and candidates from before the merge being tried (its pair no
/// longer a candidate); returns its pair and the converged solve of that state.
fn go_back(
    net: &mut Network,
    events: &mut EventCounts,
    candidates: &mut Vec<[u32; 2]>,
    tried: Tried,
) -> ([u32; 2], solver::SolveReport) {
    *net = tried.net;
    *events = tried.events;
    *candidates = tried.candidates;
    candidates.retain(|k| *k != tried.key);
    (tried.key, tried.report)
}

/// Check the invariants after an event and record its area change.
fn after_event(
    net: &Network,
    bubble_before: &[Real],
    events: &mut EventCounts,
    trace: bool,
) -> Result<(), TopologyError> {
    net.check_invariants().map_err(|e| TopologyError::Invariant { message: e.to_string() })?;
    let targets: Vec<Real> = net.faces.iter().filter_map(|f| f.target()).collect();
    let err = event_area_change(net, bubble_before, &targets);
    if trace {
        eprintln!("  the event moved bubble areas by up to {err:e} of their targets");
    }
    events.max_event_area_error = events.max_event_area_error.max(err);
    Ok(())
}

/// The film between the bubble pair `key`, if there is one.
fn film_of(net: &Network, key: [u32; 2]) -> Option<EdgeId> {
    (0..net.n_edges() as u32)
        .map(EdgeId)
        .find(|&e| net.edge_kind(e) == EdgeKind::Film && pair_of(net, e) == key)
}

/// A fixed-topology solve with event detection: clean iff converged with no film or side
/// contact below `lc`. The films of the bubble pairs `known` (holds due at the step's end,
/// see [`EventParams::known_holds`]) are held at their floors when they fall below `lc`
/// instead of making the state unclean: the bisection then locates only the events that
/// change the topology.
fn solve_clean(
    net: &mut Network,
    tensions: &Tensions,
    params: &SolverParams,
    ev: &EventParams,
    known: &[[u32; 2]],
) -> (bool, solver::SolveReport) {
    let lc = ev.critical_length;
    let mut p = with_holds(net, &event_stops(params, ev, tensions), lc, &[]);
    if !known.is_empty() {
        // A known hold's film is held where it falls below `lc`, as the event loop would.
        p.hold_new_films = HOLD_FACTOR * lc;
        p.hold_new_only = Some(
            (0..net.n_edges() as u32)
                .map(EdgeId)
                .filter(|&e| net.edge_kind(e) == EdgeKind::Film && known.contains(&pair_of(net, e)))
                .map(|e| e.0)
                .collect(),
        );
    }
    let rep = minimise(net, tensions, &p, ev.inexact_steps);
    release_grown(net, lc);
    let clean = rep.converged()
        && merge::short_wet_films(net, lc).is_empty()
        && contacts_to_split(net, ev).is_empty();
    if std::env::var_os("WETFOAM_TRACE_EVENTS").is_some() {
        eprintln!(
            "step solve at phi {:.6}: {:?} ({} it, {:.3} s), clean {clean}",
            liquid_fraction(net),
            rep.termination,
            rep.iterations,
            rep.wall_time_s
        );
    }
    (clean, rep)
}

/// `1 - sum of targets / box area`: the liquid fraction [`set_liquid_fraction`] sets.
pub fn liquid_fraction(net: &Network) -> Real {
    let sum_a: Real = net.faces.iter().filter_map(|f| f.target()).sum();
    1.0 - sum_a / net.lattice.area()
}

/// Why a sweep ended.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum SweepStop {
    /// Reached `phi_end`.
    Completed,
    /// A solve did not converge (its residuals are in the last row). Here and below, `phi` is
    /// the liquid fraction of the state the sweep stopped in, the last row's.
    SolveFailed { phi: Real, termination: Termination },
    /// The state became invalid (crossing arcs, ...).
    Invalid { phi: Real, defects: Vec<String> },
    /// A film fell below the critical length and topological changes are off.
    FilmBelowCritical { phi: Real, edge: u32, length: Real },
    /// A topological change that no rule makes.
    Topology { phi: Real, error: TopologyError },
    /// The wall-time limit was reached after the step at `phi`.
    TimeLimit { phi: Real, seconds: Real },
}

/// The looser tolerance at which [`SweepParams::round_off_retry`] takes the step `out` again
/// (`net` the state it ended in, `tolerance` the one it was taken at), if it stopped at the
/// round-off floor above `tolerance` and within [`ROUND_OFF_RETRY_MAX`] times it.
fn round_off_retry(out: &EventSolve, net: &Network, tolerance: Real) -> Option<Real> {
    let Termination::RoundOffFloor { residual, .. } = out.report.termination else { return None };
    let relative = residual / (out.report.energy.abs() / net.n_bubbles() as Real);
    (out.error.is_none()
        && relative.is_finite()
        && relative > tolerance
        && relative <= ROUND_OFF_RETRY_MAX * tolerance)
        .then(|| round_off_tolerance(relative))
}

/// How a sweep (`advance`) narrows the bracket of a step's event to `step / 2^event_bisections`.
/// Either way the event is made at the bracket's unclean end, within that width of the first
/// unclean liquid fraction; the two take their probes at other liquid fractions, so their
/// paths differ by up to that width at each event.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EventLocation {
    /// Halve the bracket (`event_bisections` solves per event at most).
    Bisection,
    /// Probe where the films of the bracket's last two clean states, extrapolated linearly,
    /// first reach `L_c`, just above it, then one width below the unclean end: a bracket in
    /// two probes when the prediction holds (a split, which no film predicts, or a probe that
    /// does not halve the bracket falls back to halving for the next probe). Measured on
    /// 1500 bubbles, side by side with bisection: at 15.9 deg, phi 0.001 -> 0.011, 200
    /// locating solves (675 Newton iterations, 38 s) against 324 (1000, 56 s), the sweep 144 s
    /// against 163 s, on another path from 0.004 (E/N 1.81132 against 1.81307 at 0.011: which
    /// events a step makes is sensitive to where, as between step sizes); at 3.62 deg, 0.213
    /// -> 0.216 from the kept state, 23 against 39 (80 against 98 iterations), the same
    /// events, 18.0 s against 18.7 s. Not the default: with it, the report's 100-bubble sweep
    /// at theta = 0 stops at 0.114 on an invalid state (crossing arcs; at 0.046 on a solve at
    /// MaxIterations with the inexact steps, then also at theta = 0), where bisection reaches
    /// the wet limit at 0.180; its sweeps at 2.56-15.9 deg completed.
    Secant,
}

impl EventLocation {
    /// The scene's name of it (`sweep.event_location`).
    pub fn name(self) -> &'static str {
        match self {
            EventLocation::Bisection => "bisection",
            EventLocation::Secant => "secant",
        }
    }
}

/// The chord lengths of `net`'s films that can make a located event, by edge (NaN for every
/// other edge, and for films of the pairs held or in `known`, which are held at their floors).
fn event_film_lengths(net: &Network, known: &[[u32; 2]]) -> Vec<Real> {
    (0..net.n_edges() as u32)
        .map(EdgeId)
        .map(|e| {
            let free = net.edge_kind(e) == EdgeKind::Film && {
                let key = pair_of(net, e);
                !net.held_films.contains(&key) && !known.contains(&key)
            };
            if free {
                net.edge_chord(e).norm()
            } else {
                Real::NAN
            }
        })
        .collect()
}

/// Where the first film reaches `lc`, extrapolating each film's length linearly from the clean
/// states `a` and `b` (liquid fraction and [`event_film_lengths`], one topology, `a.0 < b.0`);
/// `None` when no film shrinks.
fn predicted_crossing(a: &(Real, Vec<Real>), b: &(Real, Vec<Real>), lc: Real) -> Option<Real> {
    if a.1.len() != b.1.len() || b.0 <= a.0 {
        return None;
    }
    let dphi = b.0 - a.0;
    a.1.iter()
        .zip(&b.1)
        .filter_map(|(&la, &lb)| {
            let slope = (lb - la) / dphi;
            (slope < 0.0 && lb > lc).then(|| b.0 + (lb - lc) / -slope)
        })
        .filter(|x| x.is_finite())
        .min_by(|x, y| x.total_cmp(y))
}

/// The next liquid fraction at which [`advance`] probes the bracket `(lo, hi)` (wider than
/// `width`): the middle, or with `guess` (a [`predicted_crossing`]) just above it, or one
/// width below `hi` when that is closer than half a width (or the guess is past `hi`).
fn probe(lo: Real, hi: Real, width: Real, guess: Option<Real>) -> Real {
    let Some(g) = guess else { return 0.5 * (lo + hi) };
    let p = g + 0.5 * width;
    if p >= hi - 0.5 * width {
        hi - width
    } else if p > lo {
        p
    } else {
        0.5 * (lo + hi)
    }
}

/// Move a clean state at its liquid fraction to `phi_to`, bisecting back to locate events
/// (see the module doc). Returns the last solve and the events of the whole move.
fn advance(
    net: &mut Network,
    tensions: &Tensions,
    params: &SweepParams,
    phi_to: Real,
    deadline: Option<Instant>,
) -> EventSolve {
    let mut ev = EventParams { deadline, ..EventParams::from_sweep(params) };
    let lc = params.critical_length;
    let mut total = EventCounts::default();
    let mut phi_lo = liquid_fraction(net);
    if !params.locate_events {
        // Events at the end of the step; a step that does not end clean is bisected.
        let mut trial = net.clone();
        set_liquid_fraction(&mut trial, phi_to);
        let out = solve_with_events(&mut trial, tensions, &params.solver, &ev);
        if out.clean() {
            *net = trial;
            return out;
        }
    }
    let bisect = SolverParams {
        max_iterations: params.solver.max_iterations.min(BISECTION_MAX_ITERATIONS),
        // Its iterates locate the event: as they were (`CORRECTIONS_AFTER_POOR_STEPS`).
        corrections_after_poor_steps: solver::CORRECTIONS_NEVER,
        ..params.solver.clone()
    };
    for _ in 0..ev.max_events {
        if let Some(out) = time_up(&ev, net, tensions, &params.solver, total) {
            return out;
        }
        let mut trial = net.clone();
        set_liquid_fraction(&mut trial, phi_to);
        if params.holds_at_step_end {
            // Merges with no valid outcome only (holds): made at the end of the step.
            let out = event_loop(&mut trial, tensions, &params.solver, &ev, true);
            if out.clean() && !out.event_due {
                *net = trial;
                total.add(&out.events);
                return EventSolve { events: total, ..out };
            }
            // (Not the pairs `net` holds already, whose hold the trial released and made again:
            // measured on 100 bubbles, theta = 6.26 deg, to 0.1, holding those without a trial
            // changed the rows by up to 0.011 in E/N and made them depend on the step.)
            for key in &trial.held_films {
                if !net.held_films.contains(key) && !ev.known_holds.contains(key) {
                    ev.known_holds.push(*key);
                }
            }
            remember_failed_retries(net, &trial);
        } else {
            let (clean, report) = solve_clean(&mut trial, tensions, &params.solver, &ev, &[]);
            if clean {
                *net = trial;
                return EventSolve { report, events: total, error: None, event_due: false };
            }
        }
        let mut hi = phi_to;
        // Narrow down to `step / 2^event_bisections` (not a count of halvings: a step's later
        // events start from a narrower bracket, the rest of the step).
        // (Brackets are measured by their size: a sweep down has `hi` below `phi_lo`.)
        let width = params.step.abs() / Real::from(1u32 << params.event_bisections.min(30));
        let secant = params.event_location == EventLocation::Secant;
        // The bracket's last two clean states (one topology: no event is made in it).
        let mut clean_states: Vec<(Real, Vec<Real>)> = Vec::new();
        if secant {
            clean_states.push((phi_lo, event_film_lengths(net, &ev.known_holds)));
        }
        // Whether the last probe, if guessed, halved the bracket at least.
        let mut guesses_help = true;
        while (hi - phi_lo).abs() > width * (1.0 + 1e-9) {
            let before = (hi - phi_lo).abs();
            let guess = match clean_states.as_slice() {
                [.., a, b] if guesses_help => predicted_crossing(a, b, lc),
                _ => None,
            };
            let mid = probe(phi_lo, hi, width, guess);
            let mut t = net.clone();
            set_liquid_fraction(&mut t, mid);
            let bisecting = Bisecting::start();
            let clean = solve_clean(&mut t, tensions, &bisect, &ev, &ev.known_holds).0;
            drop(bisecting);
            if clean {
                if secant {
                    clean_states.push((mid, event_film_lengths(&t, &ev.known_holds)));
                    if clean_states.len() > 2 {
                        clean_states.remove(0);
                    }
                }
                *net = t;
                phi_lo = mid;
            } else {
                hi = mid;
            }
            guesses_help = guess.is_none() || (hi - phi_lo).abs() <= 0.5 * before;
        }
        // The state to go back to if `hi` has no equilibrium with its holds, or none that the
        // solves find (below).
        let start = net.clone();
        set_liquid_fraction(net, hi);
        let mut out = solve_with_events(net, tensions, &params.solver, &ev);
        // Where that solve fails, the tries from `start`, in order (holds cleared, second-order
        // corrections), while none ends clean:
        // * no equilibrium at `hi` with the films held where their merges had no valid
        //   outcome (a fold of the held state): try those merges again there;
        // * the sweep would end here: a last try with second-order corrections, with the
        //   holds, then without them. Measured on the report's 100-bubble foam at theta = 0,
        //   where the sweep stopped at 0.041: the whole-foam solve from the start without
        //   holds ran to the cap of 1000 steps (residual 2.4e-3, the line search taking an
        //   eighth of nearly every step while 547 corner tangencies were held), and converged
        //   in 522 steps with the corrections (2158 without). (On for every solve, they change
        //   the paths: 3 of the gate's sweeps then differ, one at theta = 0 ending unconverged
        //   at 0.059.)
        let held = !start.held_films.is_empty();
        // (Clearing needs holds; adding the corrections needs a solve that had them off.)
        let corrections_off = !params.solver.second_order_correction;
        let tries = [(true, false), (false, true), (true, true)];
        for (clear, corrections) in
            tries.into_iter().filter(|&(c, k)| (held || !c) && (corrections_off || !k))
        {
            if out.error.is_some() || out.report.converged() {
                break;
            }
            if std::env::var_os("WETFOAM_TRACE_EVENTS").is_some() {
                eprintln!(
                    "no equilibrium found at phi {hi:.6} with {} holds: tried again{}{}",
                    start.held_films.len(),
                    if clear { ", their merges too" } else { "" },
                    if corrections { ", with second-order corrections" } else { "" },
                );
            }
            let mut retry = start.clone();
            if clear {
                retry.held_films.clear();
            }
            set_liquid_fraction(&mut retry, hi);
            let sp = SolverParams {
                second_order_correction: corrections || params.solver.second_order_correction,
                ..params.solver.clone()
            };
            solve_again(net, &mut out, retry, tensions, &sp, &ev);
        }
        total.add(&out.events);
        if !out.clean() || hi == phi_to {
            return EventSolve { events: total, ..out };
        }
        phi_lo = hi;
    }
    let report = minimise(net, tensions, &params.solver, ev.inexact_steps);
    let error = Some(TopologyError::TooMany { max: ev.max_events });
    EventSolve { report, events: total, error, event_due: false }
}

/// A sweep's first solve, of the start where it is ([`solve_with_events`]); where it fails
/// with second-order corrections on ([`SweepParams::solver`]'s
/// `corrections_after_poor_steps`), it is tried once more from the same start without them.
/// There is no converged state before it to bisect back to, as a later step has. Measured:
/// the 200-bubble foam of seed 4 at theta = 3.62 deg (gamma = 0.501), decorated at 0.001 (the
/// report's `wet-seeds`), stopped there (`SidesCollapsing`: a three-sided border shrinking
/// to a point, after 28 Newton iterations) with the corrections after 1 or 2 poor steps, and
/// converges without them; built at 0.0005 or 0.002 it converges either way. A first solve
/// that converges is as before, bit for bit.
fn first_solve(
    net: &mut Network,
    tensions: &Tensions,
    params: &SweepParams,
    ev: &EventParams,
) -> EventSolve {
    // (The start is kept only where there is a retry to make.)
    let never = params.solver.corrections_after_poor_steps == solver::CORRECTIONS_NEVER;
    let start = (!never).then(|| net.clone());
    let mut out = solve_with_events(net, tensions, &params.solver, ev);
    if let Some(start) = start.filter(|_| !out.clean()) {
        if std::env::var_os("WETFOAM_TRACE_EVENTS").is_some() {
            eprintln!(
                "the first solve ended {:?}: tried again without second-order corrections",
                out.report.termination
            );
        }
        let sp = SolverParams {
            corrections_after_poor_steps: solver::CORRECTIONS_NEVER,
            ..params.solver.clone()
        };
        solve_again(net, &mut out, start, tensions, &sp, ev);
    }
    out
}

/// A retry of a solve that did not end clean: `retry` (a state the caller set up) solved with
/// `sp`; where it ends clean it becomes `net`, and its outcome `out`, else both stay.
fn solve_again(
    net: &mut Network,
    out: &mut EventSolve,
    mut retry: Network,
    tensions: &Tensions,
    sp: &SolverParams,
    ev: &EventParams,
) {
    let again = solve_with_events(&mut retry, tensions, sp, ev);
    if again.clean() {
        *net = retry;
        *out = again;
    }
}

/// Give the pairs that `net` holds the larger force `trial` recorded for them: a held pair
/// whose merge the trial at a step's end tried again, and which failed there, is then not
/// tried again at the step's earlier events, where it presses less (the trial itself is
/// discarded when the step is bisected). Measured on 1500 bubbles (theta = 6.26 deg) from
/// a state saved at phi = 0.016: the step to 0.017 made 63 holds in 24.3 s without this, such
/// pairs being tried again at each located event of the step, and 16 in 16.9 s with it, the
/// same E/N to the last digit.
fn remember_failed_retries(net: &mut Network, trial: &Network) {
    for &(key, f) in &trial.hold_forces {
        if net.held_films.contains(&key) && trial.held_films.contains(&key) {
            net.update_hold_force(key, |old| old.map_or(f, |o| o.max(f)));
        }
    }
}

/// Run a sweep on `net` (already solved at or below `phi_start`), calling `on_row` after
/// every step with the row and the state.
pub fn sweep(
    net: &mut Network,
    tensions: &Tensions,
    params: &SweepParams,
    mut on_row: impl FnMut(&SweepRow, &Network),
) -> SweepStop {
    let t0 = Instant::now();
    let n_steps = ((params.phi_end - params.phi_start) / params.step).round().max(0.0) as usize;
    let deadline = (params.time_limit_s > 0.0)
        .then(|| t0 + std::time::Duration::from_secs_f64(params.time_limit_s));
    let trace = std::env::var_os("WETFOAM_TRACE_EVENTS").is_some();
    for k in params.start_index..=n_steps {
        let phi = params.phi(k);
        if trace {
            eprintln!("step {k} to phi {phi:.6} at {:.3} s", t0.elapsed().as_secs_f64());
        }
        let take = |net: &mut Network, params: &SweepParams| {
            if !params.topology {
                set_liquid_fraction(net, phi);
                let report = minimise(net, tensions, &params.solver, params.inexact_steps);
                EventSolve { report, events: EventCounts::default(), error: None, event_due: false }
            } else if k == 0 {
                // The first step solves the start where it is; every later one (also the first
                // of a resumed sweep, whose state is step `start_index - 1`'s) moves there by
                // `advance`, so a resumed sweep takes the same path as an uninterrupted one.
                set_liquid_fraction(net, phi);
                let ev = EventParams { deadline, ..EventParams::from_sweep(params) };
                first_solve(net, tensions, params, &ev)
            } else {
                advance(net, tensions, params, phi, deadline)
            }
        };
        let before = params.round_off_retry.then(|| net.clone());
        let mut out = take(net, params);
        let mut tolerance = params.solver.tolerance;
        if let Some((before, t)) =
            before.and_then(|b| round_off_retry(&out, net, tolerance).map(|t| (b, t)))
        {
            if trace {
                eprintln!(
                    "step {k}: the solve stopped at the round-off floor; taken again at tolerance {t:e}"
                );
            }
            *net = before;
            tolerance = t;
            let solver = SolverParams { tolerance, ..params.solver.clone() };
            out = take(net, &SweepParams { solver, ..params.clone() });
        }
        let rep = &out.report;
        let val = validity::check(net);
        let obs = observe(net, tensions, &rep.pressures);
        let row = SweepRow {
            step: k,
            phi: obs.liquid_fraction,
            energy_per_bubble: obs.energy_per_bubble,
            n_borders: obs.n_borders,
            mean_border_area: obs.mean_border_area,
            max_border_area: obs.max_border_area,
            pred_border_area: 0.5 * obs.bubble_area_mean * phi / (1.0 - phi),
            merges: out.events.merges,
            splits: out.events.splits,
            detachments: out.events.detachments,
            holds: out.events.holds,
            min_film_length: obs.min_film_length,
            osmotic_pressure: obs.osmotic_pressure,
            iterations: rep.iterations,
            converged: rep.converged(),
            valid: val.is_valid(),
            max_force_residual: rep.max_force_residual,
            max_area_error: rep.max_area_error,
            max_event_area_error: out.events.max_event_area_error,
            wall_time_s: t0.elapsed().as_secs_f64(),
            tolerance,
        };
        // A stop names the liquid fraction of the state it stopped in (the row's): inside the
        // step when an event was located there, not the step's end that was asked for.
        let at = row.phi;
        on_row(&row, net);
        if let Some(error) = out.error {
            return SweepStop::Topology { phi: at, error };
        }
        if !rep.converged() {
            return SweepStop::SolveFailed { phi: at, termination: rep.termination.clone() };
        }
        if !val.is_valid() {
            return SweepStop::Invalid {
                phi: at,
                defects: val.defects.iter().map(|d| format!("{d:?}")).collect(),
            };
        }
        let elapsed = t0.elapsed().as_secs_f64();
        if params.time_limit_s > 0.0 && elapsed > params.time_limit_s && k < n_steps {
            return SweepStop::TimeLimit { phi: at, seconds: elapsed };
        }
        if !params.topology {
            if let Some((edge, length)) = shortest_film(net) {
                if length < params.critical_length {
                    return SweepStop::FilmBelowCritical { phi: at, edge, length };
                }
            }
        }
    }
    SweepStop::Completed
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The secant's prediction: the first film to reach `lc` on the line through two clean
    /// states, none when no film shrinks; held films (NaN) and growing ones do not count.
    #[test]
    fn the_first_film_to_reach_lc_is_predicted() {
        let a = (0.10, vec![3e-4, 5e-4, Real::NAN, 2e-4]);
        let b = (0.11, vec![2e-4, 3e-4, 1e-9, 3e-4]);
        // Film 0 shrinks by 1e-2 per unit of phi and film 1 by 2e-2: both reach 1e-4 at
        // 0.12; film 2 is held (NaN) and film 3 grows.
        let x = predicted_crossing(&a, &b, 1e-4).unwrap_or(Real::NAN);
        assert!((x - 0.12).abs() < 1e-12, "{x}");
        let c = (0.11, vec![3e-4, 5e-4, Real::NAN, 3e-4]);
        assert_eq!(predicted_crossing(&a, &c, 1e-4), None);
        assert_eq!(predicted_crossing(&b, &a, 1e-4), None, "the states in order");
    }

    /// A probe lies strictly inside its bracket: just above the guess, one width below the
    /// unclean end when the guess is within half a width of it or past it, else the middle.
    #[test]
    fn probes_lie_inside_the_bracket() {
        let (lo, hi, w) = (0.0, 1.0, 0.01);
        assert_eq!(probe(lo, hi, w, None), 0.5);
        assert_eq!(probe(lo, hi, w, Some(0.3)), 0.3 + 0.5 * w);
        assert_eq!(probe(lo, hi, w, Some(0.992)), hi - w);
        assert_eq!(probe(lo, hi, w, Some(2.0)), hi - w);
        assert_eq!(probe(lo, hi, w, Some(-1.0)), 0.5);
    }
}
