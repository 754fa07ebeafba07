//! Energy minimisation at fixed bubble areas (DESIGN.md section 5).
//!
//! [`minimise`] runs a sparse KKT Newton method on vertex positions and half-angles with
//! one area constraint per bubble, the rigid motions removed by holding one vertex of each
//! connected piece of the network (and one more coordinate in a piece that does not wind round
//! the box, which could otherwise turn: [`crate::energy::rigid_gauge`]):
//!
//! ```text
//! [ W   J^T ] [ dz ]     [ grad E - J^T p ]
//! [ J    0  ] [ -dp ] = -[ A(z) - A^0     ]      W = hess E - sum_i p_i hess A_i
//! ```
//!
//! with inertia control by a curvature test (`W + delta I` until `dz^T W dz > 0`), a step
//! guard (no chord shrinks or turns by more than `max_chord_change`, no `|alpha|` reaches pi)
//! and an l1 merit-function line search.
//! Every solve returns a [`SolveReport`] saying why it stopped; [`minimise_with`] keeps a
//! [`Workspace`] (the symbolic analysis of the KKT matrix) from one solve to the next.
//! [`certify`] decides whether a converged state is a strict constrained local minimum;
//! [`validity`] whether the state is a physical foam (no crossing arcs, positive borders).

pub mod certify;
pub mod descent;
pub mod linalg;
pub mod newton;
pub mod validity;

use crate::math::Real;
use serde::{Deserialize, Serialize};

pub use newton::{kkt_triplets, minimise, minimise_with};

/// State that [`minimise_with`] keeps from one solve to the next: the KKT solver with its
/// symbolic analysis (reused while the sparsity pattern is unchanged: a round that made no
/// topological change, the final certifying solve of a relaxation) and the storage of its
/// factor. It holds no numbers of a solution: a solve with a used (default) workspace gives
/// bit for bit the result of one with a fresh workspace (not so with
/// [`Workspace::relaxation`]).
#[derive(Default)]
pub struct Workspace {
    kkt: linalg::SymmetricSolver,
    /// For local solves ([`SolverParams::free_vertices`]), so that the whole foam's analysis
    /// stays cached between them.
    local_kkt: linalg::SymmetricSolver,
    /// The start pressures' normal equations (of the whole foam).
    normal: linalg::NormalSolver,
    /// The Newton iterations' storage ([`newton::Scratch`]).
    scratch: newton::Scratch,
}

impl Workspace {
    /// A workspace for a sequence of solves with T1s in between
    /// ([`linalg::SymmetricSolver::relaxation`]): after a topological change that keeps the
    /// numbers of vertices and edges the analysis reuses the fill-reducing ordering (no AMD),
    /// and the Newton steps are solved to 1e-10 relative instead of the round-off floor; the
    /// start pressures' normal equations keep their ordering too
    /// ([`linalg::NormalSolver::relaxation`]).
    /// Results then depend on the workspace's history at round-off level (a fresh workspace
    /// gives them bit for bit only for its first pattern), so this is for a caller that owns
    /// the workspace for one computation, as [`crate::topology::relax_dry`] does.
    pub fn relaxation() -> Self {
        Workspace {
            kkt: linalg::SymmetricSolver::relaxation(),
            local_kkt: Default::default(),
            normal: linalg::NormalSolver::relaxation(),
            scratch: Default::default(),
        }
    }

    /// Refine the KKT solves of the next solves (whole and local) to
    /// [`linalg::RELAXATION_REFINE_RTOL`] (`inexact`: inexact Newton steps, as a sweep's at
    /// theta > 0 are) or to the round-off floor (the default). Each new pattern still gets a
    /// fresh AMD analysis, so a default workspace's results still do not depend on its
    /// history. Measured on 1500 bubbles (15.9 deg, phi 0.001 -> 0.011, side by side with the
    /// round-off floor): the same solves, events and Newton iterations, E/N within 2e-15, 243 s
    /// against 260 s; on the 3.62 deg step 0.213 -> 0.216 from its kept state, 18.7 s against
    /// 19.2 s.
    pub fn set_inexact_steps(&mut self, inexact: bool) {
        self.kkt.set_inexact(inexact);
        self.local_kkt.set_inexact(inexact);
    }
}

/// Estimate of the 1-norm condition number of the KKT matrix `[[W, J^T], [J, 0]]` of `net`
/// at the bubble pressures `pressures` (one per constraint row, as in
/// [`SolveReport::pressures`]; contacts not included): a diagnostic of how stiff a state is
/// ([`linalg::condition_estimate`]).
pub fn kkt_condition(
    net: &crate::network::Network,
    tensions: &crate::energy::Tensions,
    pressures: &[crate::math::Real],
) -> Result<crate::math::Real, String> {
    use crate::energy::{assemble, Dofs, Level};
    let dofs = Dofs::new(net, tensions, crate::network::VertexId(0));
    let (n, m) = (dofs.n, dofs.m());
    if pressures.len() != m {
        return Err(format!("{} pressures for {m} constraint rows", pressures.len()));
    }
    let asm = assemble(net, &dofs, Level::Hessian, Some(pressures));
    let k = kkt_triplets(&asm.hess, &asm.jac, n, m, 0.0);
    linalg::condition_estimate(n + m, n, &k).map_err(|e| e.to_string())
}

/// Tuning of the minimiser (physics lives elsewhere).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SolverParams {
    /// Force tolerance: converged when `|grad E - J^T p|_inf <= tolerance * E / N`.
    /// Range `(0, 1)`; default `1e-12`.
    pub tolerance: Real,
    /// Area tolerance: converged when every `|A_i - A_i^0| <= area_tolerance * A_i^0`.
    /// Default `1e-13`.
    pub area_tolerance: Real,
    /// Newton iteration cap (default 200).
    pub max_iterations: usize,
    /// Largest change of a half-angle in one step, radians (default 0.5).
    pub max_alpha_step: Real,
    /// Largest shrink of a chord in one step, as a fraction of its length, and largest turn
    /// (`atan` of this); a chord may grow freely (default 0.5).
    pub max_chord_change: Real,
    /// Certify the final state as a strict local minimum (default true).
    pub certify: bool,
    /// Stop as soon as a film's chord falls below this length (0: never), so that a
    /// topological change can be made (see [`crate::sweep::solve_with_events`]).
    pub film_stop: Real,
    /// Films `(edge, length)` whose chord is held at least at `length` while the film
    /// pushes against it (an active set, released when the film would lengthen); the
    /// `film_stop` does not apply to them (default none).
    pub hold_films: Vec<(u32, Real)>,
    /// When positive, a film whose chord falls below `film_stop` does not end the solve:
    /// it is held at this length from then on (a floor as in `hold_films`) and listed in
    /// [`SolveReport::new_holds`] (default 0: stop).
    pub hold_new_films: Real,
    /// With `hold_new_films`, only the films listed here (by edge) are held when they fall
    /// below `film_stop`; any other film ends the solve there as without `hold_new_films`
    /// (`None`, the default: every film). Not read from scene files.
    #[serde(skip)]
    pub hold_new_only: Option<Vec<u32>>,
    /// Stop before a Newton step that would take a film shorter than this below `film_stop`
    /// when that film holds the step guard below [`COLLAPSE_STEP`] (0: never): such a film
    /// is on its way out, and shrinking it by the guard's fraction per iteration throttles
    /// the whole foam. Ends the solve with [`Termination::FilmsCollapsing`]; used by the dry
    /// relaxation, which flips those films. Needs `film_stop > 0`.
    pub collapse_stop: Real,
    /// Stop before a Newton step that shrinks a border side shorter than this and whose
    /// chord holds the step guard below [`COLLAPSE_STEP`] (0: never). No topological change
    /// removes a side: a side on its way to zero length halves at every iteration for as
    /// long as the solve lasts (measured on 100- and 200-bubble disordered sweeps: every such
    /// solve, 77-200 iterations, ended unconverged, and no converged solve ever had a side
    /// below `L_c` limiting its step). Ends the solve with [`Termination::SidesCollapsing`].
    pub side_collapse_stop: Real,
    /// A local solve: only the vertices `v` with `free_vertices[v]` move, and the edges with
    /// a free end (every other vertex and edge is held fixed; the bubbles with a free edge
    /// keep their areas). Not certified. `None` (the default), a mask of the wrong length or
    /// one that frees every vertex: the whole foam. Not read from scene files.
    #[serde(skip)]
    pub free_vertices: Option<Vec<bool>>,
    /// Stop after a Newton step that leaves a Plateau border with a non-positive area (its
    /// sides have crossed: turned inside out). No valid state lies that way: measured on
    /// 100-bubble disordered sweeps, 21 of 24 merge solves that ran to the iteration cap
    /// ended with a border of negative area. Ends the solve with
    /// [`Termination::BorderInverted`] (default false).
    pub border_inversion_stop: bool,
    /// When a full Newton step fails the merit test, try it with a second-order correction
    /// first (the least-norm step back onto the linearised constraints at the trial point,
    /// with the same KKT matrix; Nocedal and Wright, section 18.3) before halving it: the
    /// remedy for the Maratos effect, where the curvature of the constraints along a long
    /// step rejects a good one. Default false: the sweep turns them on from the first step
    /// only for a last try where its whole-foam solve would otherwise end a sweep (see
    /// [`crate::sweep::SweepParams`]); [`SolverParams::corrections_after_poor_steps`] turns
    /// them on within a solve.
    pub second_order_correction: bool,
    /// After this many poor steps (the line search cut a step below a tenth of its length) a
    /// solve turns on [`SolverParams::second_order_correction`] for the rest of it: poor
    /// steps again and again near a solution are the mark of the Maratos effect (the
    /// constraints' curvature rejects the full step, and the regularisation that follows
    /// every poor step shrinks the next ones). Default [`CORRECTIONS_NEVER`] for a single
    /// solve; a sweep's whole-foam solves take [`CORRECTIONS_AFTER_POOR_STEPS`] (see there).
    /// Scene key `sweep.corrections_after_poor_steps` (an integer, or `"never"`).
    pub corrections_after_poor_steps: usize,
    /// Keep every accepted step free of crossing arcs (away from a shared vertex): a trial
    /// step that makes two arcs cross is halved, except where two sides of one Plateau
    /// border cross, where the step is cut back to where they have just crossed and the
    /// solve ends there ([`Termination::SidesTouched`]: a split is due). A solve that starts
    /// with crossing arcs is not checked. Default false; a sweep's solves at theta = 0 take
    /// it where [`crate::sweep::SweepParams::crossing_stop`] asks for it. Not read from scene files. Its cost
    /// is one crossing check per accepted step (and about 20 more where sides touch): 11.0 ms
    /// on 1500 bubbles (`cargo bench --bench solver -- crossing_pairs`), against 2.76 ms for
    /// an assembly of the Hessian there and about 60 ms for a Newton iteration; 8.2 ms since
    /// the check skips arcs through a shared vertex before testing them (one run, a noisier
    /// machine: the assembly 4.0 ms in it).
    #[serde(default)]
    pub crossing_stop: bool,
    /// Review the held contacts also when the solve stalls (the residual not halved in
    /// `STALL_WINDOW` = 10 iterations), releasing those whose multipliers want them open, as
    /// at convergence (default true). False: contacts are reviewed only at convergence (and
    /// after a failed line search). A sweep's solves at theta = 0 take false with
    /// [`crate::sweep::SweepParams::crossing_stop`]: at a fold of the held state the solve
    /// stalls with its residual near 1e-7, and each review released 22 to 52 of its 130
    /// contacts, which closed again within a few iterations (a kick of 1e-2 in the
    /// constraints each time), so that it never went on to the branch beyond (measured on
    /// `reference-data/states/theta0-30-fold-phi0.135.json` at 0.135664).
    #[serde(default = "yes")]
    pub stall_review: bool,
}

/// See [`SolverParams::corrections_after_poor_steps`]. Measured on 1500 bubbles (theta =
/// 3.62 deg, the sweep's step 0.213 -> 0.214 with its 4 merges and a split): without the
/// corrections, three whole-foam solves after a merge whose local solve had converged crawled
/// for 417-687 Newton iterations each (the step cut to 1/32 every third iteration, the
/// residual falling by a tenth per cycle), 1601 iterations and 96 s for the step; with them
/// after 1 / 2 / 3 poor steps 79 / 86 / 94 iterations and 12 s, the same events and E/N to
/// 2e-15; after 10 / 20 poor steps, 157 / 247 iterations and 18 / 22 s. A solve with fewer
/// poor steps is as before, bit for bit. But a sweep whose solves take other iterates takes
/// other event paths: a merge's local solve stops at the first iterate that turns the merged
/// border inside out, and the wet T1 starts from that iterate. Measured on 200 bubbles (6.26
/// deg, `voronoi-sweep-theta6.26.toml` with 200 bubbles) at phi = 0.007: the same retried
/// merge stopped at iteration 22 (border area -2.4e-6) without the corrections and at 13
/// (-1.5e-3) with them, and only the second's T1 converged. The gate pins such paths: with
/// 2, its 100-bubble snapshot parts at phi = 0.009 and the 300-bubble trends come out with a
/// growth rate of 7.80 at 6.26 deg against the 11.06 pinned then (band 25 %); with 10, the
/// snapshot and the 100-bubble trends trip. Both paths converge at every row; nothing says
/// which is right. Since December 23, 2026 it is the default of a sweep's whole-foam solves
/// ([`crate::sweep::SweepParams`]), where the crawls are; its local solves and the solves
/// that bisect a step, whose iterates locate the events, make none (with them too, the
/// paths part as above; without, the gate's snapshot parts only at 0.048 at 6.26 deg and not
/// at 15.9 deg). `sweep.corrections_after_poor_steps = "never"` gives the sweeps of before
/// (the 1500-bubble reference sweeps were made so).
pub const CORRECTIONS_AFTER_POOR_STEPS: usize = 2;

/// [`SolverParams::corrections_after_poor_steps`] of a solve that makes no second-order
/// corrections after poor steps (no count of poor steps reaches it).
pub const CORRECTIONS_NEVER: usize = usize::MAX;

/// See [`SolverParams::collapse_stop`].
pub const COLLAPSE_STEP: Real = 0.5;

/// `true` (a serde default).
fn yes() -> bool {
    true
}

impl Default for SolverParams {
    fn default() -> Self {
        SolverParams {
            tolerance: 1e-12,
            area_tolerance: 1e-13,
            max_iterations: 200,
            max_alpha_step: 0.5,
            max_chord_change: 0.5,
            certify: true,
            film_stop: 0.0,
            hold_films: Vec::new(),
            hold_new_films: 0.0,
            hold_new_only: None,
            collapse_stop: 0.0,
            side_collapse_stop: 0.0,
            free_vertices: None,
            border_inversion_stop: false,
            second_order_correction: false,
            corrections_after_poor_steps: CORRECTIONS_NEVER,
            crossing_stop: false,
            stall_review: true,
        }
    }
}

/// Why a solve stopped.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Termination {
    /// Force and area residuals below tolerance.
    Converged,
    /// Iteration cap reached.
    MaxIterations,
    /// The line search could not decrease the merit function.
    LineSearchFailed { step: Real },
    /// The KKT system could not be solved.
    LinearSolveFailed { message: String },
    /// A non-finite value appeared.
    NonFinite,
    /// The residual stopped falling at the round-off floor of the geometry, above the
    /// tolerance: forces on an edge of chord `l` between vertices at coordinates of size `X`
    /// are only known to `~ eps X / l` (films about to vanish). Not converged.
    RoundOffFloor { residual: Real, floor: Real },
    /// A film became shorter than `film_stop`: a topological change is due.
    FilmBelowCritical { edge: u32, length: Real },
    /// The Newton step would take these films (shortest first, each shorter than
    /// `collapse_stop`) below `film_stop`, and they held the step guard below
    /// [`COLLAPSE_STEP`]: topological changes are due. The state is the one before that step.
    FilmsCollapsing { edges: Vec<u32> },
    /// The Newton step would shrink these border sides (each shorter than
    /// `side_collapse_stop`), and they held the step guard below [`COLLAPSE_STEP`]: the
    /// topology has no equilibrium nearby. Not converged; the state is the one before that
    /// step.
    SidesCollapsing { edges: Vec<u32> },
    /// A step left this Plateau border with a non-positive area (see
    /// [`SolverParams::border_inversion_stop`]; `area` is its area after the step). Not
    /// converged; the state is the one before that step (where a merged border's sides that
    /// cross on its way to zero area can be split: [`crate::sweep`], the wet T1).
    BorderInverted { face: u32, area: Real },
    /// The step guard allowed no step along the Newton direction for
    /// `newton::BLOCKED_ITERATIONS` iterations in a row (edge `edge` blocks it: a half-angle
    /// at its limit that every direction pushes further out, or a chord of length zero), the
    /// contacts unchanged: the state cannot move. Not converged; the state is the one it was
    /// in.
    StepBlocked { edge: u32 },
    /// ([`SolverParams::crossing_stop`]) The Newton step would make sides `edges` of border
    /// `border` cross: the state is the step cut back to where they have just crossed (the
    /// step from the last state without a crossing to this one is `gap` long). Not
    /// converged: a split is due there.
    SidesTouched { border: u32, edges: [u32; 2], gap: Real },
}

/// Outcome of a certification.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Certification {
    /// `W + rho J^T J - sigma I` factorised by Cholesky on the pinned space.
    pub strict_minimum: bool,
    /// The penalty that was used.
    pub rho: Real,
    /// The margin `sigma` (a lower bound on the smallest eigenvalue when certified).
    pub sigma: Real,
}

/// What a solve did.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SolveReport {
    pub termination: Termination,
    pub iterations: usize,
    pub energy: Real,
    /// `|grad E - J^T p|_inf`.
    pub max_force_residual: Real,
    /// `max_i |A_i - A_i^0| / A_i^0`.
    pub max_area_error: Real,
    /// Bubble pressures (over the liquid) per constraint row.
    pub pressures: Vec<Real>,
    /// Number of regularised (`W + delta I`) factorisations.
    pub regularisations: usize,
    /// Tangency contacts active at the end (pairs of arcs held from swapping at a vertex).
    pub active_contacts: usize,
    pub certification: Option<Certification>,
    pub wall_time_s: Real,
    /// Force residual after each iteration (for convergence plots).
    pub history: Vec<Real>,
    /// Films held during the solve because they fell below `film_stop`
    /// ([`SolverParams::hold_new_films`]).
    #[serde(default)]
    pub new_holds: Vec<u32>,
    /// `(film, multiplier)` of each film held at its floor where the solve ended: how hard
    /// it presses on the floor (positive: it would shorten).
    #[serde(default)]
    pub floor_forces: Vec<(u32, Real)>,
}

impl SolveReport {
    /// An empty report, before the first iteration.
    pub fn start() -> Self {
        SolveReport {
            termination: Termination::MaxIterations,
            iterations: 0,
            energy: Real::NAN,
            max_force_residual: Real::NAN,
            max_area_error: Real::NAN,
            pressures: Vec::new(),
            regularisations: 0,
            active_contacts: 0,
            certification: None,
            wall_time_s: 0.0,
            history: Vec::new(),
            new_holds: Vec::new(),
            floor_forces: Vec::new(),
        }
    }
    pub fn converged(&self) -> bool {
        self.termination == Termination::Converged
    }
    pub fn certified(&self) -> bool {
        self.certification.as_ref().is_some_and(|c| c.strict_minimum)
    }
}
