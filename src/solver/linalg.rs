//! Sparse symmetric factorisations (faer) used by the solver.
//!
//! * [`SymmetricSolver::solve_kkt`]: `LDL^T` (supernodal from [`SUPERNODAL_MIN_DIM`]
//!   unknowns on, else simplicial) with AMD ordering and dynamic regularisation of vanishing
//!   pivots only (no expected signs: see the call), followed by iterative
//!   refinement against the assembled matrix; where refinement does not converge and the
//!   caller allows an LU, the same factorisation of the equilibrated matrix
//!   ([`equilibrate`]) first, then sparse LU with partial pivoting; the symbolic analysis and
//!   the factor's storage
//!   are kept while the sparsity pattern is unchanged ([`SymmetricSolver::relaxation`]: the
//!   fill-reducing ordering is also kept across patterns of one dimension, and the steps are
//!   solved to [`RELAXATION_REFINE_RTOL`]).
//! * [`is_positive_definite`]: sparse Cholesky `LL^T`; failure (`NonPositivePivot`) is the test
//!   of definiteness used to certify minima ([`DefinitenessTest`] for several matrices of one
//!   pattern).
//! * [`normal_solve`]: the least-squares normal equations `(J J^T) y = b` by sparse Cholesky.
//!
//! Matrices are given as lower-triangle triplets `(i, j, v)`, `i >= j`; duplicates are summed.

use crate::energy::{Assembly, Dofs};
use crate::math::{fnv1a, Real};
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::ldlt::factor::LdltRegularization;
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::perm::PermRef;
use faer::prelude::*;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, LdltRef, LltRef, SymbolicCholesky, SymbolicCholeskyRaw,
    SymmetricOrdering,
};
use faer::sparse::{Argsort, Pair, SparseColMat, SymbolicSparseColMat, Triplet};
use faer::{Conj, Side};

/// Refinement stops once the relative residual is below this (a few ulps of the entries).
const REFINE_RTOL: Real = 1e-15;
/// `REFINE_RTOL` of [`SymmetricSolver::relaxation`]: an inexact Newton step. A step of
/// relative error `eta` (of a right-hand side that is the residual itself) cuts the residual
/// by the factor `eta` besides Newton's quadratic rate, so `1e-10` costs no iteration (the
/// argument of `LU_FALLBACK_RTOL`, with two orders to spare). Measured on the dry
/// relaxation of 10^4 Poisson-Voronoi bubbles (seed 1, kept orderings): the first solve of a
/// factorisation leaves 1e-13 to 1e-9 (80 % of them at most 1e-10), refinement to the floor
/// (1e-13 to 1e-15, `REFINE_STAGNATION`) took 2 to 4 solves; with this stop most
/// factorisations need one solve, and the solves and residuals went from 10.3 s to 3.4 s,
/// with 177 Newton iterations against 173 (a round-off-level change of the T1 path).
pub const RELAXATION_REFINE_RTOL: Real = 1e-10;
/// Above this relative residual after refinement the LDL^T solve is retried by LU: a Newton
/// step accurate to 1e-8 relative (of a right-hand side that shrinks with the residual) still
/// reaches the 1e-12 force tolerance in one more step at most.
const LU_FALLBACK_RTOL: Real = 1e-8;
/// Above this relative residual a solve is an error (the Newton step would be garbage).
const ACCEPT_RTOL: Real = 1e-8;
/// Refinement goes on while each step cuts the relative residual by at least this factor.
const REFINE_STAGNATION: Real = 0.5;
/// At most this many refinement steps.
const MAX_REFINE: usize = 4;

/// Why a linear solve failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LinalgError {
    #[error("sparse matrix assembly failed: {0}")]
    Assembly(String),
    #[error("symbolic factorisation failed: {0}")]
    Symbolic(String),
    #[error("LDL^T factorisation hit a zero pivot at index {pivot}")]
    ZeroPivot { pivot: usize },
    #[error("solve residual {residual:.1e} (relative) after refinement")]
    Inaccurate { residual: Real },
}

/// Lower triplets of `J J^T` and the columns of `J`.
pub type NormalMatrix = (Vec<(usize, usize, Real)>, Vec<Vec<(usize, Real)>>);

pub fn normal_matrix(asm: &Assembly, dofs: &Dofs) -> NormalMatrix {
    let mut by_col: Vec<Vec<(usize, Real)>> = vec![Vec::new(); dofs.n];
    for &(r, c, v) in &asm.jac {
        by_col[c].push((r, v));
    }
    let mut jjt = Vec::new();
    for col in &by_col {
        for &(r1, v1) in col {
            for &(r2, v2) in col {
                if r1 >= r2 {
                    jjt.push((r1, r2, v1 * v2));
                }
            }
        }
    }
    (jjt, by_col)
}

/// Solve the normal equations `(J J^T) y = b` for `J` (`m` rows, `n` columns) given as
/// triplets `(row, col, value)`, duplicates summed, by sparse Cholesky: the result of
/// [`spd_solve`] on the triplets of [`normal_matrix`], bit for bit, about four times faster
/// (measured at 10^4 bubbles: 130 ms per solve, of which 90 ms to sort the 10^6 products
/// through faer's triplet constructor).
///
/// The products `J_ic J_kc` are those of [`normal_matrix`], made in the same order; each
/// column of the lower triangle collects its products in that order (a counting sort, as
/// faer's constructor does) and sorts them by row with the same unstable sort, on keys of
/// the same type and with the same comparisons, so that duplicates are summed in the same
/// order as [`SparseColMat::try_new_from_triplets`] sums them. Only the data layout differs:
/// each column's rows and values are contiguous instead of scattered over the triplets.
pub fn normal_solve(
    m: usize,
    n: usize,
    jac: &[(usize, usize, Real)],
    b: &[Real],
) -> Result<Vec<Real>, LinalgError> {
    cholesky_solve(&normal_csc(m, n, jac), b)
}

/// The lower triangle of `J J^T` of [`normal_solve`], duplicates summed as faer sums them.
fn normal_csc(m: usize, n: usize, jac: &[(usize, usize, Real)]) -> SparseColMat<usize, Real> {
    // J by columns, each in the order of `jac` (as `normal_matrix` has them).
    let mut col_ptr = vec![0usize; n + 1];
    for &(_, c, _) in jac {
        col_ptr[c + 1] += 1;
    }
    for c in 0..n {
        col_ptr[c + 1] += col_ptr[c];
    }
    let mut fill = col_ptr.clone();
    let mut by_col = vec![(0usize, 0.0); jac.len()];
    for &(r, c, v) in jac {
        by_col[fill[c]] = (r, v);
        fill[c] += 1;
    }
    let column = |c: usize| &by_col[col_ptr[c]..col_ptr[c + 1]];
    // Products (r1, r2, v1 v2), r1 >= r2, counted and then placed by lower column r2.
    let mut ptr = vec![0usize; m + 1];
    for c in 0..n {
        let col = column(c);
        for &(r1, _) in col {
            for &(r2, _) in col {
                if r1 >= r2 {
                    ptr[r2 + 1] += 1;
                }
            }
        }
    }
    for j in 0..m {
        ptr[j + 1] += ptr[j];
    }
    let mut fill = ptr.clone();
    let mut rows = vec![0usize; ptr[m]];
    let mut prods = vec![0.0; ptr[m]];
    for c in 0..n {
        let col = column(c);
        for &(r1, v1) in col {
            for &(r2, v2) in col {
                if r1 >= r2 {
                    rows[fill[r2]] = r1;
                    prods[fill[r2]] = v1 * v2;
                    fill[r2] += 1;
                }
            }
        }
    }
    // Per column: faer sorts the positions (`usize`, ascending) with
    // `sort_unstable_by_key` on (row, col); the same sort of the local positions with the
    // row as key makes the same comparisons, hence the same permutation.
    let mut out_ptr = Vec::with_capacity(m + 1);
    let mut out_rows = Vec::new();
    let mut out_vals: Vec<Real> = Vec::new();
    let mut order: Vec<usize> = Vec::new();
    out_ptr.push(0);
    for j in 0..m {
        let (r, v) = (&rows[ptr[j]..ptr[j + 1]], &prods[ptr[j]..ptr[j + 1]]);
        order.clear();
        order.extend(0..r.len());
        order.sort_unstable_by_key(|&k| (r[k], j));
        let mut prev = usize::MAX;
        for &k in &order {
            if r[k] == prev {
                let last = out_vals.len() - 1;
                out_vals[last] += v[k];
            } else {
                prev = r[k];
                out_rows.push(r[k]);
                out_vals.push(v[k]);
            }
        }
        out_ptr.push(out_rows.len());
    }
    let symbolic = SymbolicSparseColMat::new_checked(m, m, out_ptr, None, out_rows);
    SparseColMat::new(symbolic, out_vals)
}

/// [`normal_solve`] for a sequence of solves with T1s in between
/// ([`NormalSolver::relaxation`], as [`SymmetricSolver::relaxation`] for the KKT matrix): the
/// fill-reducing ordering of the last AMD analysis of `J J^T` is kept for the next patterns of
/// its dimension while their factor stays within [`ORDERING_FILL_SLACK`] of AMD's (a T1
/// changes which bubbles are neighbours, the pattern only locally), and the factor's storage
/// is kept. Results then depend on the solver's history at round-off level. Measured on the
/// dry relaxation of 10^4 Poisson-Voronoi bubbles (one core): AMD was ~0.45 s of the 2.4 s
/// of start pressures over 89 rounds. [`NormalSolver::default`] is [`normal_solve`] bit for
/// bit.
#[derive(Default)]
pub struct NormalSolver {
    /// `Some` when the ordering is reused (`None` inside until the first AMD analysis).
    kept: Option<Option<KeptOrdering>>,
    l_vals: Vec<Real>,
}

impl NormalSolver {
    /// A solver that keeps its orderings (see the type's doc).
    pub fn relaxation() -> Self {
        NormalSolver { kept: Some(None), l_vals: Vec::new() }
    }

    /// [`normal_solve`] (with the kept ordering of a [`NormalSolver::relaxation`]).
    pub fn solve(
        &mut self,
        m: usize,
        n: usize,
        jac: &[(usize, usize, Real)],
        b: &[Real],
    ) -> Result<Vec<Real>, LinalgError> {
        let a = normal_csc(m, n, jac);
        let Some(kept) = &mut self.kept else {
            return cholesky_solve(&a, b);
        };
        let params = symbolic_params(m);
        let sym = KeptOrdering::analyse(
            kept,
            m,
            |ordering| {
                factorize_symbolic_cholesky(a.symbolic(), Side::Lower, ordering, params)
                    .map_err(|e| LinalgError::Symbolic(format!("{e:?}")))
            },
            |s| s,
        )?;
        let par = faer::get_global_parallelism();
        self.l_vals.clear();
        self.l_vals.resize(sym.len_val(), 0.0);
        let req = sym
            .factorize_numeric_llt_scratch::<Real>(par, Default::default())
            .or(sym.solve_in_place_scratch::<Real>(1, par));
        let mut mem = MemBuffer::new(req);
        sym.factorize_numeric_llt(
            &mut self.l_vals,
            a.as_ref(),
            Side::Lower,
            LltRegularization::default(),
            par,
            MemStack::new(&mut mem),
            Default::default(),
        )
        .map_err(|e| LinalgError::Assembly(format!("Cholesky: {e:?}")))?;
        let mut x = Mat::<Real>::from_fn(m, 1, |i, _| b[i]);
        LltRef::new(&sym, &self.l_vals).solve_in_place_with_conj(
            Conj::No,
            x.as_mut(),
            par,
            MemStack::new(&mut mem),
        );
        Ok((0..m).map(|i| x[(i, 0)]).collect())
    }
}

/// From this many unknowns on, the factorisations are supernodal; below it faer chooses by
/// its flop ratio (which picks simplicial for all of this crate's matrices: their factors
/// have only about twice the entries of the matrix). Measured on the 1500-bubble KKT matrix
/// at theta = 3.62 deg, phi = 0.213 (26215 unknowns, factor 510090 entries, one core): the
/// numeric LDL^T took 23.5 ms simplicial against 17.0 ms supernodal (medians of 15), and a
/// whole-foam Newton iteration 64.5 ms against 54 ms. The 16 x 16 lattice was equal within
/// noise (47-54 ms per solve either way). Below this size the matrices, and so the results,
/// are as before bit for bit: the gate's foams (at most 400 bubbles) and the dry relaxations
/// of the 1500-bubble scenes stay under it.
pub const SUPERNODAL_MIN_DIM: usize = 10_000;

/// The symbolic factorisation's parameters for a matrix of dimension `n`
/// ([`SUPERNODAL_MIN_DIM`]).
fn symbolic_params(n: usize) -> faer::sparse::linalg::cholesky::CholeskySymbolicParams<'static> {
    let mut params = faer::sparse::linalg::cholesky::CholeskySymbolicParams::default();
    if n >= SUPERNODAL_MIN_DIM {
        params.supernodal_flop_ratio_threshold =
            faer::sparse::linalg::SupernodalThreshold::FORCE_SUPERNODAL;
    }
    params
}

/// Solve `A x = b` by sparse Cholesky of the lower triangle of `A` (`b`: its first
/// `a.nrows()` entries).
fn cholesky_solve(a: &SparseColMat<usize, Real>, b: &[Real]) -> Result<Vec<Real>, LinalgError> {
    let n = a.nrows();
    let llt = a
        .sp_cholesky(Side::Lower)
        .map_err(|e| LinalgError::Assembly(format!("Cholesky: {e:?}")))?;
    let rhs = Mat::<Real>::from_fn(n, 1, |i, _| b[i]);
    let x = llt.solve(&rhs);
    Ok((0..n).map(|i| x[(i, 0)]).collect())
}

/// `J^T y` with `J` given by columns.
pub fn jt(by_col: &[Vec<(usize, Real)>], y: &[Real]) -> Vec<Real> {
    by_col.iter().map(|col| col.iter().map(|&(r, v)| v * y[r]).sum()).collect()
}

/// `y = A x` for a symmetric `A` given by its lower triangle.
pub fn sym_matvec(n: usize, lower: &[(usize, usize, Real)], x: &[Real]) -> Vec<Real> {
    let mut y = vec![0.0; n];
    for &(i, j, v) in lower {
        y[i] += v * x[j];
        if i != j {
            y[j] += v * x[i];
        }
    }
    y
}

fn pattern_hash(n: usize, lower: &[(usize, usize, Real)]) -> u64 {
    // FNV-1a over the index pattern.
    let h = crate::math::FNV1A_OFFSET ^ n as u64;
    lower.iter().fold(h, |h, &(i, j, _)| fnv1a(fnv1a(h, i as u64), j as u64))
}

fn to_faer(
    n: usize,
    lower: &[(usize, usize, Real)],
) -> Result<SparseColMat<usize, Real>, LinalgError> {
    let trip: Vec<Triplet<usize, usize, Real>> =
        lower.iter().map(|&(i, j, v)| Triplet::new(i, j, v)).collect();
    SparseColMat::try_new_from_triplets(n, n, &trip)
        .map_err(|e| LinalgError::Assembly(format!("{e:?}")))
}

/// Iterative refinement of `K x = b` (`K` symmetric, lower triplets) with an approximate
/// solver `solve` that overwrites its argument `r` by `K^-1 r`: at most [`MAX_REFINE`] steps,
/// until the relative residual is below `rtol` ([`REFINE_RTOL`], or [`RELAXATION_REFINE_RTOL`]
/// for an inexact Newton step) or stops falling (by the factor
/// [`REFINE_STAGNATION`]: it has reached the round-off of the residual itself, measured
/// 1e-14 to 1e-12 on 1500-bubble dry foams with films of 1e-4 next to films of 1); returns
/// the iterate with the smallest residual.
fn refine(
    n: usize,
    lower: &[(usize, usize, Real)],
    b: &[Real],
    rtol: Real,
    mut solve: impl FnMut(&mut Mat<Real>),
) -> (Vec<Real>, SolveInfo) {
    let bnorm = b.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(Real::MIN_POSITIVE);
    let mut x = vec![0.0; n];
    let mut r = b.to_vec();
    let mut best: Option<(Vec<Real>, SolveInfo)> = None;
    let mut previous = Real::INFINITY;
    for step in 0..=MAX_REFINE {
        let mut dx = Mat::<Real>::from_fn(n, 1, |i, _| r[i]);
        solve(&mut dx);
        for (i, xi) in x.iter_mut().enumerate() {
            *xi += dx[(i, 0)];
        }
        let ax = sym_matvec(n, lower, &x);
        r = b.iter().zip(&ax).map(|(bi, ai)| bi - ai).collect();
        let scale = bnorm.max(ax.iter().fold(0.0f64, |m, v| m.max(v.abs())));
        // `max` skips NaNs: a factor that produced NaNs would otherwise measure as exact.
        let rmax = r.iter().try_fold(0.0f64, |m, v| v.is_finite().then(|| m.max(v.abs())));
        let info = SolveInfo { refinements: step, residual: rmax.map_or(Real::NAN, |m| m / scale) };
        // A NaN residual is never better (and ends the loop below).
        if best.as_ref().is_none_or(|(_, b)| info.residual < b.residual) {
            best = Some((x.clone(), info));
        }
        if !(info.residual > rtol && info.residual <= REFINE_STAGNATION * previous) {
            break;
        }
        previous = info.residual;
    }
    best.expect("at least one step ran")
}

/// Passes of [`equilibrate`]. Measured on the nine KKT matrices (41 055 unknowns, entries up
/// to 7e3 - 7e5) whose LDL^T failed before an LU fallback (relative residual 2.2e-8 to 8.6e-2
/// after refinement) in the 1500-bubble step 0.031 -> 0.032 at theta = 0: equilibrated with
/// two passes, all nine solve to 2.5e-13 - 7.0e-10 (refined against `K`), without the LU.
/// (Refined in the scaled space, two passes gave 3.5e-13 - 6.9e-12 relative to `K`, one pass
/// 2.5e-13 - 4.5e-11; five and ten passes left one matrix at 7e-6 and 1.2e-5.)
const EQUILIBRATION_PASSES: usize = 2;

/// A symmetric scaling `d` of `K` (lower triplets) toward unit entries: each pass divides
/// row and column `i` by the square root of the largest `|(D K D)_ij|` (Ruiz's
/// equilibration, on the triplets, so duplicates count apart). A row of zeros keeps 1.
fn equilibrate(n: usize, lower: &[(usize, usize, Real)], passes: usize) -> Vec<Real> {
    let mut d = vec![1.0; n];
    let mut largest = vec![0.0f64; n];
    for _ in 0..passes {
        largest.fill(0.0);
        for &(i, j, v) in lower {
            let a = (d[i] * v * d[j]).abs();
            largest[i] = largest[i].max(a);
            largest[j] = largest[j].max(a);
        }
        for (di, &l) in d.iter_mut().zip(&largest) {
            if l > 0.0 && l.is_finite() {
                *di /= l.sqrt();
            }
        }
    }
    d
}

/// Diagnostics of one KKT solve.
#[derive(Clone, Copy, Debug, Default)]
pub struct SolveInfo {
    pub refinements: usize,
    pub residual: Real,
}

impl SolveInfo {
    /// Whether the residual is at most [`LU_FALLBACK_RTOL`] (false for NaN): no retry.
    fn within_lu_fallback_rtol(&self) -> bool {
        self.residual <= LU_FALLBACK_RTOL
    }

    /// Whether this solve's residual is smaller than `other`'s, or `other`'s is NaN.
    fn improves_on(&self, other: &SolveInfo) -> bool {
        self.residual < other.residual || other.residual.is_nan()
    }
}

/// The cached analysis of one sparsity pattern: the CSC structure, the order in which the
/// triplet values fill it (duplicates summed), and the symbolic Cholesky factorisation.
struct Pattern {
    key: u64,
    n: usize,
    len: usize,
    matrix: SymbolicSparseColMat<usize>,
    order: Argsort<usize>,
    cholesky: SymbolicCholesky<usize>,
}

impl Pattern {
    fn new(n: usize, lower: &[(usize, usize, Real)]) -> Result<Pattern, LinalgError> {
        Pattern::with_ordering(n, lower, pattern_hash(n, lower), SymmetricOrdering::Amd)
    }

    /// The analysis with a given fill-reducing ordering (AMD, or a kept permutation), of the
    /// pattern whose [`pattern_hash`] is `key` (worked out once by the caller, who looked it
    /// up in the cache with it).
    fn with_ordering(
        n: usize,
        lower: &[(usize, usize, Real)],
        key: u64,
        ordering: SymmetricOrdering<'_, usize>,
    ) -> Result<Pattern, LinalgError> {
        let pairs: Vec<Pair<usize, usize>> =
            lower.iter().map(|&(i, j, _)| Pair { row: i, col: j }).collect();
        let (matrix, order) = SymbolicSparseColMat::try_new_from_indices(n, n, &pairs)
            .map_err(|e| LinalgError::Assembly(format!("{e:?}")))?;
        let params = symbolic_params(n);
        let cholesky = factorize_symbolic_cholesky(matrix.as_ref(), Side::Lower, ordering, params)
            .map_err(|e| LinalgError::Symbolic(format!("{e:?}")))?;
        Ok(Pattern { key, n, len: lower.len(), matrix, order, cholesky })
    }

    fn numeric(
        &self,
        lower: &[(usize, usize, Real)],
    ) -> Result<SparseColMat<usize, Real>, LinalgError> {
        let vals: Vec<Real> = lower.iter().map(|t| t.2).collect();
        SparseColMat::new_from_argsort(self.matrix.clone(), &self.order, &vals)
            .map_err(|e| LinalgError::Assembly(format!("{e:?}")))
    }

    /// [`Self::numeric`] without copying the pattern's structure: it is moved into the matrix
    /// (the pattern holds an empty one meanwhile) and [`Self::give_back`] returns it; `vals`
    /// is scratch for the values. The same matrix, bit for bit (the same structure, values
    /// and sums of duplicates); at 1500 wet bubbles the structure and the values are each
    /// several MB, faulted in anew at every Newton iteration when fresh. On an error the
    /// structure is lost and the pattern must be dropped.
    fn take_numeric(
        &mut self,
        lower: &[(usize, usize, Real)],
        scale: Option<&[Real]>,
        vals: &mut Vec<Real>,
    ) -> Result<SparseColMat<usize, Real>, LinalgError> {
        vals.clear();
        match scale {
            None => vals.extend(lower.iter().map(|t| t.2)),
            Some(d) => vals.extend(lower.iter().map(|&(i, j, v)| d[i] * v * d[j])),
        }
        let empty = SymbolicSparseColMat::new_checked(0, 0, vec![0], None, Vec::new());
        let matrix = std::mem::replace(&mut self.matrix, empty);
        SparseColMat::new_from_argsort(matrix, &self.order, vals)
            .map_err(|e| LinalgError::Assembly(format!("{e:?}")))
    }

    /// Puts back the structure that [`Self::take_numeric`] moved into `a`.
    fn give_back(&mut self, a: SparseColMat<usize, Real>) {
        self.matrix = a.into_parts().0;
    }
}

/// A symmetric indefinite solver with a cached symbolic analysis and the storage of the
/// factor (kept from one solve to the next: a factor of 10^4 bubbles is 30 MB, and fresh
/// zeroed pages cost their page faults each time). The analysis is redone whenever the
/// sparsity pattern changes (a topological change, a contact), so one solver may serve
/// any sequence of solves, as [`super::Workspace`] does across the rounds of a relaxation.
///
/// [`SymmetricSolver::relaxation`] makes a solver for a sequence of topological changes that
/// keep the dimension (T1s): a new pattern is analysed with the fill-reducing permutation of
/// the last AMD analysis instead of a fresh AMD ([`ORDERING_FILL_SLACK`]), and refinement stops
/// at [`RELAXATION_REFINE_RTOL`]. Its results then depend on its history (at round-off
/// level), so only a caller that owns the solver for one computation (the dry relaxation)
/// uses it; [`SymmetricSolver::new`] gives the same result for a pattern whatever came before.
pub struct SymmetricSolver {
    /// The analyses of the last [`PATTERN_CACHE`] patterns (fewer when they hold more than
    /// `cache_triplets` triplets), the one in use first.
    cached: Vec<Pattern>,
    l_vals: Vec<Real>,
    /// Scratch for the matrix's values ([`Pattern::take_numeric`]).
    vals: Vec<Real>,
    /// The scratch memory and the requirement it was made for.
    mem: Option<(StackReq, MemBuffer)>,
    /// `Some` when the ordering is reused (`None` inside until the first AMD analysis).
    kept: Option<Option<KeptOrdering>>,
    /// Refinement stops below this relative residual ([`REFINE_RTOL`] or
    /// [`RELAXATION_REFINE_RTOL`]).
    refine_rtol: Real,
    /// The kept analyses hold at most this many triplets ([`PATTERN_CACHE_TRIPLETS`]).
    cache_triplets: usize,
}

/// What [`SymmetricSolver::factor_and_refine`] gave.
enum Factored {
    Solved(Vec<Real>, SolveInfo),
    /// A pivot vanished (its index).
    ZeroPivot(usize),
}

impl Default for SymmetricSolver {
    fn default() -> Self {
        SymmetricSolver {
            cached: Vec::new(),
            l_vals: Vec::new(),
            vals: Vec::new(),
            mem: None,
            kept: None,
            refine_rtol: REFINE_RTOL,
            cache_triplets: PATTERN_CACHE_TRIPLETS,
        }
    }
}

/// A kept ordering ([`SymmetricSolver::relaxation`]) serves a new pattern while its factor is
/// at most this fraction larger than the one of its AMD analysis; beyond, AMD is redone. A T1
/// changes the pattern only locally, and a kept AMD permutation stays nearly as good, but not
/// steadily: measured on the dry relaxation of 10^4 Poisson-Voronoi bubbles (seed 1; factors
/// of 3.9 to 4.2 million entries, a fresh AMD itself varies by 8 %), the kept factors grew in
/// jumps of up to 10 % at single rounds, 0 to 20 % over 5 to 20 rounds. An analysis with a kept
/// ordering took ~15 ms at 4000 bubbles against ~45 ms with AMD (the pattern itself ~5 ms of
/// each), a factorisation ~25 ms; slacks of 0.1, 0.2 and 0.35 redid AMD 7, 6 and 4 times in
/// 85 to 90 rounds and cost the same within the noise (32 to 36 s at 10^4, whose T1 paths
/// differ at round-off level). 0.2: the 11 s of AMD every round down to ~4 s of analysis.
pub const ORDERING_FILL_SLACK: Real = 0.2;

/// How many patterns' analyses a [`SymmetricSolver::new`] keeps at most (see also
/// [`PATTERN_CACHE_TRIPLETS`]). A sweep's solves go back and forth between a few patterns
/// (the state before a merge trial and after it, one set of floors and another; the
/// bisection's solves all start from one state), and each change of pattern cost a fresh AMD
/// analysis when only the last was kept: 16 % of a 1500-bubble sweep step (theta = 6.26 deg,
/// phi 0.030 -> 0.031, perf). Measured on that step, one core: 10.3 and 11.1 s with one
/// pattern kept, 9.9 and 10.0 s with 8 (the same row, bit for bit). Counted on it again: 77,
/// 72, 68 and 68 whole-foam analyses (of 33 000 unknowns, 326 000 triplets) and 429, 398, 388
/// and 384 local ones with 1, 2, 4 and 8 kept, while the step's peak memory (`VmHWM`) was 121,
/// 121, 136-142 and 178-183 MB: an analysis there is about 10 MB, and 4 keep nearly every
/// reuse that 8 did.
pub const PATTERN_CACHE: usize = 4;

/// The analyses kept hold at most this many triplets in all (at least one analysis is kept):
/// an analysis is about 30 bytes per triplet (measured above: 10 MB for 326 000 triplets), so
/// this is about 45 MB, four whole-foam analyses at 1500 bubbles and one from about 4000 (a
/// count alone would keep 4 x 70 MB at 10^4 bubbles).
pub const PATTERN_CACHE_TRIPLETS: usize = 1_500_000;

/// The fill-reducing permutation of the last AMD analysis, kept for patterns of the same
/// dimension, and the size of the factor that analysis gave.
struct KeptOrdering {
    n: usize,
    fwd: Vec<usize>,
    inv: Vec<usize>,
    amd_len_val: usize,
}

impl KeptOrdering {
    /// Analyse a new pattern of dimension `n` (`analyse`, whose symbolic factor `cholesky`
    /// gives): with the kept ordering while its factor stays within [`ORDERING_FILL_SLACK`] of
    /// its AMD analysis', else with AMD, whose permutation is then kept.
    fn analyse<T>(
        kept: &mut Option<KeptOrdering>,
        n: usize,
        analyse: impl Fn(SymmetricOrdering<'_, usize>) -> Result<T, LinalgError>,
        cholesky: impl Fn(&T) -> &SymbolicCholesky<usize>,
    ) -> Result<T, LinalgError> {
        let trace = std::env::var_os("WETFOAM_TRACE").is_some();
        if let Some(k) = kept.as_ref().filter(|k| k.n == n) {
            let perm = PermRef::new_checked(&k.fwd, &k.inv, n);
            let out = analyse(SymmetricOrdering::Custom(perm))?;
            let len = cholesky(&out).len_val();
            if len as Real <= (1.0 + ORDERING_FILL_SLACK) * k.amd_len_val as Real {
                if trace {
                    eprintln!("  kept ordering: factor {len} (its AMD's {})", k.amd_len_val);
                }
                return Ok(out);
            }
        }
        let out = analyse(SymmetricOrdering::Amd)?;
        let sym = cholesky(&out);
        let (fwd, inv) = sym.perm().expect("AMD gives a permutation").arrays();
        if trace {
            eprintln!("  AMD ordering: factor {}", sym.len_val());
        }
        *kept = Some(KeptOrdering {
            n,
            fwd: fwd.to_vec(),
            inv: inv.to_vec(),
            amd_len_val: sym.len_val(),
        });
        Ok(out)
    }
}

impl SymmetricSolver {
    pub fn new() -> Self {
        Self::default()
    }

    /// A solver for a sequence of T1s (see the type's doc): it analyses a new pattern of the
    /// dimension of the last AMD analysis with that analysis' permutation, redoing AMD once
    /// the factor would be more than [`ORDERING_FILL_SLACK`] larger than AMD's was, and stops
    /// refinement at [`RELAXATION_REFINE_RTOL`]. Measured on the dry relaxation of 10^4
    /// bubbles (one core): the analyses went from 12 s (AMD every round) to 4 s.
    pub fn relaxation() -> Self {
        SymmetricSolver { kept: Some(None), refine_rtol: RELAXATION_REFINE_RTOL, ..Self::default() }
    }

    /// Refine the next solves to [`RELAXATION_REFINE_RTOL`] (`inexact`, an inexact Newton
    /// step) or to [`REFINE_RTOL`], the round-off floor: [`super::Workspace::set_inexact_steps`].
    /// The kept analyses and factor storage stay; only where refinement stops changes.
    pub fn set_inexact(&mut self, inexact: bool) {
        self.refine_rtol = if inexact { RELAXATION_REFINE_RTOL } else { REFINE_RTOL };
    }

    /// The analysis of a new pattern: AMD, or the kept ordering when it is kept and its fill
    /// is within [`ORDERING_FILL_SLACK`] of its AMD analysis'. `key` is the pattern's
    /// [`pattern_hash`].
    fn analyse(
        &mut self,
        n: usize,
        lower: &[(usize, usize, Real)],
        key: u64,
    ) -> Result<Pattern, LinalgError> {
        let Some(kept) = &mut self.kept else {
            return Pattern::with_ordering(n, lower, key, SymmetricOrdering::Amd);
        };
        KeptOrdering::analyse(
            kept,
            n,
            |ordering| Pattern::with_ordering(n, lower, key, ordering),
            |p| &p.cholesky,
        )
    }

    /// Frees the kept analyses, the factor and the scratch memory before a sparse LU, which
    /// needs a second, unsymmetric factor (about 110 MB at the 33 000 unknowns of 1500 wet
    /// bubbles, against about 10 MB for an analysis): the LU's factor no longer sits on top of
    /// everything kept. Measured on the 9.53 deg sweep's step 0.199 -> 0.200 (13 LU
    /// fallbacks): peak 231 MB, against 257 MB without the release and 118 MB without LU.
    /// The next solve analyses its pattern again, and gives the same result bit for bit (a
    /// fresh analysis is the kept one; [`PATTERN_CACHE`]). A solver that keeps its ordering
    /// ([`SymmetricSolver::relaxation`]) keeps everything: its analyses depend on its history.
    fn release_for_lu(&mut self) {
        if self.kept.is_none() {
            self.cached = Vec::new();
            self.l_vals = Vec::new();
            self.vals = Vec::new();
            self.mem = None;
        }
    }

    /// The LU fallback of [`Self::solve_kkt`]: [`lu_solve`] with this solver's memory
    /// released first ([`Self::release_for_lu`]).
    fn lu_fallback(
        &mut self,
        n: usize,
        lower: &[(usize, usize, Real)],
        b: &[Real],
    ) -> Result<(Vec<Real>, SolveInfo), LinalgError> {
        self.release_for_lu();
        lu_solve(n, lower, b)
    }

    /// Factorise `K` (its pattern analysed, first in `cached`) and solve `K x = b` with
    /// [`refine`]; with `scale` (`d`), factorise `D K D` instead and refine `K x = b` with
    /// `x = D (D K D)^-1 D r`.
    fn factor_and_refine(
        &mut self,
        n: usize,
        lower: &[(usize, usize, Real)],
        b: &[Real],
        scale: Option<&[Real]>,
    ) -> Result<Factored, LinalgError> {
        let a = match self.cached[0].take_numeric(lower, scale, &mut self.vals) {
            Ok(a) => a,
            Err(e) => {
                // (Its structure went with the failed matrix.)
                self.cached.remove(0);
                return Err(e);
            }
        };
        let par = faer::get_global_parallelism();
        let l_vals = &mut self.l_vals;
        let mem = &mut self.mem.as_mut().expect("allocated with the pattern").1;
        if !matches!(self.cached[0].cholesky.raw(), SymbolicCholeskyRaw::Supernodal(_)) {
            // The supernodal factorisation clears its storage itself.
            l_vals.fill(0.0);
        }
        // No expected signs: W may be indefinite off the null space of J, and a sign-driven
        // regularisation would replace its legitimate negative pivots (and the multiplier
        // pivots -J W^-1 J^T need not be negative either). Only vanishing pivots are
        // regularised; refinement (or the LU fallback) removes the error.
        let reg = LdltRegularization {
            dynamic_regularization_signs: None,
            dynamic_regularization_delta: 1e-10,
            dynamic_regularization_epsilon: 1e-13,
        };
        let factored = self.cached[0].cholesky.factorize_numeric_ldlt(
            l_vals,
            a.as_ref(),
            Side::Lower,
            reg,
            par,
            MemStack::new(mem),
            Default::default(),
        );
        let zero_pivot = match factored {
            Err(faer::linalg::cholesky::ldlt::factor::LdltError::ZeroPivot { index }) => {
                Some(index)
            }
            _ => None,
        };
        self.cached[0].give_back(a);
        if let Some(index) = zero_pivot {
            return Ok(Factored::ZeroPivot(index));
        }
        let sym = &self.cached[0].cholesky;
        let l_vals = &self.l_vals;
        let mem = &mut self.mem.as_mut().expect("allocated with the pattern").1;
        let ldlt = LdltRef::new(sym, l_vals);
        // `x = D (D K D)^-1 D r` with the scaling, `K^-1 r` without.
        let scale_rows = |dx: &mut Mat<Real>| {
            if let Some(d) = scale {
                for (i, di) in d.iter().enumerate() {
                    dx[(i, 0)] *= di;
                }
            }
        };
        let (x, info) = refine(n, lower, b, self.refine_rtol, |dx| {
            scale_rows(dx);
            ldlt.solve_in_place_with_conj(Conj::No, dx.as_mut(), par, MemStack::new(mem));
            scale_rows(dx);
        });
        Ok(Factored::Solved(x, info))
    }

    /// Solve `K x = b` for the KKT matrix `K` (lower triplets), whose first `n_primal`
    /// unknowns are primal (positive pivots expected) and the rest multipliers (negative).
    pub fn solve_kkt(
        &mut self,
        n: usize,
        n_primal: usize,
        lower: &[(usize, usize, Real)],
        b: &[Real],
        allow_lu: bool,
    ) -> Result<(Vec<Real>, SolveInfo), LinalgError> {
        let _ = n_primal;
        let key = (pattern_hash(n, lower), n, lower.len());
        let hit = self.cached.iter().position(|c| (c.key, c.n, c.len) == key);
        match hit {
            Some(0) => {}
            Some(i) => self.cached[..=i].rotate_right(1),
            None => {
                if std::env::var_os("WETFOAM_TRACE").is_some() {
                    eprintln!(
                        "  KKT analysis: pattern {:016x}, {n} unknowns, {} triplets",
                        key.0,
                        lower.len()
                    );
                }
                let pattern = self.analyse(n, lower, key.0)?;
                self.cached.insert(0, pattern);
                // (A solver that keeps orderings analyses a pattern anew each time it comes
                // back: its analyses depend on its history.)
                let most = if self.kept.is_some() { 1 } else { PATTERN_CACHE };
                let mut triplets = 0;
                let keep = self
                    .cached
                    .iter()
                    .take(most)
                    .take_while(|c| {
                        triplets += c.len;
                        triplets <= self.cache_triplets
                    })
                    .count();
                self.cached.truncate(keep.max(1));
            }
        }
        let pattern = &self.cached[0];
        if hit != Some(0) {
            // A pattern that is new or comes back: size the factor's storage for it.
            let par = faer::get_global_parallelism();
            let sym = &pattern.cholesky;
            // The storage of the last pattern is reused when large enough (after a T1 the
            // factor has about the same size; fresh pages cost their faults): the supernodal
            // factorisation clears its storage itself, the simplicial one is cleared below.
            self.l_vals.resize(sym.len_val(), 0.0);
            let req = sym
                .factorize_numeric_ldlt_scratch::<Real>(par, Default::default())
                .or(sym.solve_in_place_scratch::<Real>(1, par));
            if self.mem.as_ref().is_none_or(|(have, _)| have.or(req) != *have) {
                self.mem = Some((req, MemBuffer::new(req)));
            }
        }
        let (mut x, mut info) = match self.factor_and_refine(n, lower, b, None)? {
            Factored::Solved(x, info) => (x, info),
            Factored::ZeroPivot(pivot) => {
                // A pivot vanished in AMD order: LU with partial pivoting instead.
                return self.lu_fallback(n, lower, b).map_err(|_| LinalgError::ZeroPivot { pivot });
            }
        };
        if allow_lu && !info.within_lu_fallback_rtol() {
            // Badly pivoted (LDL^T pivots in AMD order without interchanges), where an LU
            // may be tried: the same factorisation of the equilibrated matrix first
            // ([`equilibrate`]), then LU with partial pivoting. (Only there: a solve without
            // the LU fails as before, and its caller regularises. Tried for those too, it
            // changed the report's slow 3.62 deg step without corrections, a hold more in
            // 2214 Newton iterations against 1609.)
            // (Looked up here, on the failure path only: not at every solve.)
            let trace = std::env::var_os("WETFOAM_TRACE").is_some();
            let d = equilibrate(n, lower, EQUILIBRATION_PASSES);
            let scaled = self.factor_and_refine(n, lower, b, Some(&d))?;
            if trace {
                eprintln!(
                    "  LDL^T residual {:.1e} after {} refinements; equilibrated: {}",
                    info.residual,
                    info.refinements,
                    match &scaled {
                        Factored::Solved(_, i) =>
                            format!("{:.1e} after {}", i.residual, i.refinements),
                        Factored::ZeroPivot(_) => "a zero pivot".to_string(),
                    }
                );
            }
            if let Factored::Solved(xs, is) = scaled {
                if is.improves_on(&info) {
                    (x, info) = (xs, is);
                }
            }
            if !info.within_lu_fallback_rtol() {
                // Ill-conditioned, or badly pivoted even so: sparse LU with partial
                // pivoting, refined the same way.
                if trace {
                    eprintln!(
                        "  LDL^T residual {:.1e} after {} refinements: LU fallback",
                        info.residual, info.refinements
                    );
                }
                let lu = self.lu_fallback(n, lower, b);
                if trace {
                    match &lu {
                        Ok((_, il)) => eprintln!(
                            "  LU residual {:.1e} after {} refinements{}",
                            il.residual,
                            il.refinements,
                            if il.improves_on(&info) { ": kept" } else { ": not kept" }
                        ),
                        Err(e) => eprintln!("  LU failed: {e}"),
                    }
                }
                if let Ok((xl, il)) = lu {
                    if il.improves_on(&info) {
                        return Ok((xl, il));
                    }
                }
            }
        }
        if !info.residual.is_finite() || info.residual > ACCEPT_RTOL {
            return Err(LinalgError::Inaccurate { residual: info.residual });
        }
        Ok((x, info))
    }
}

/// Whether the symmetric matrix (lower triplets) is positive definite, by sparse Cholesky.
pub fn is_positive_definite(n: usize, lower: &[(usize, usize, Real)]) -> Result<bool, LinalgError> {
    DefinitenessTest::new(n, lower)?.is_positive_definite(lower)
}

/// [`is_positive_definite`] for a sequence of matrices of one sparsity pattern (the triplets
/// in the same order, as the penalty ladder of [`super::certify`] gives them): the pattern,
/// its AMD ordering and the symbolic factorisation are computed once. Each test gives the
/// result of [`is_positive_definite`] bit for bit (same ordering, same sums of duplicates).
pub struct DefinitenessTest {
    pattern: Pattern,
}

impl DefinitenessTest {
    pub fn new(n: usize, lower: &[(usize, usize, Real)]) -> Result<Self, LinalgError> {
        Ok(DefinitenessTest { pattern: Pattern::new(n, lower)? })
    }

    /// Whether the matrix with these triplets (the pattern given to [`Self::new`]) is
    /// positive definite.
    pub fn is_positive_definite(
        &self,
        lower: &[(usize, usize, Real)],
    ) -> Result<bool, LinalgError> {
        let p = &self.pattern;
        if (pattern_hash(p.n, lower), lower.len()) != (p.key, p.len) {
            return Err(LinalgError::Assembly("the pattern changed".into()));
        }
        let a = p.numeric(lower)?;
        let sym = &p.cholesky;
        let par = faer::get_global_parallelism();
        let mut l_vals = vec![0.0; sym.len_val()];
        let mut mem =
            MemBuffer::new(sym.factorize_numeric_llt_scratch::<Real>(par, Default::default()));
        let reg = LltRegularization {
            dynamic_regularization_delta: 0.0,
            dynamic_regularization_epsilon: 0.0,
        };
        Ok(sym
            .factorize_numeric_llt(
                &mut l_vals,
                a.as_ref(),
                Side::Lower,
                reg,
                par,
                MemStack::new(&mut mem),
                Default::default(),
            )
            .is_ok())
    }
}

/// Solve `A x = b` for a symmetric positive definite `A` (lower triplets) by sparse Cholesky.
pub fn spd_solve(
    n: usize,
    lower: &[(usize, usize, Real)],
    b: &[Real],
) -> Result<Vec<Real>, LinalgError> {
    cholesky_solve(&to_faer(n, lower)?, b)
}

/// Solve `K x = b` (symmetric, lower triplets) by sparse LU with iterative refinement.
fn lu_solve(
    n: usize,
    lower: &[(usize, usize, Real)],
    b: &[Real],
) -> Result<(Vec<Real>, SolveInfo), LinalgError> {
    let mut full = Vec::with_capacity(2 * lower.len());
    for &(i, j, v) in lower {
        full.push(Triplet::new(i, j, v));
        if i != j {
            full.push(Triplet::new(j, i, v));
        }
    }
    let a = SparseColMat::<usize, Real>::try_new_from_triplets(n, n, &full)
        .map_err(|e| LinalgError::Assembly(format!("{e:?}")))?;
    // The triplets are not needed during the factorisation (the peak of a sweep's memory is
    // in the LU steps): at 1500 bubbles the KKT matrix has about 256 000 lower triplets, so
    // these are 12 MB.
    drop(full);
    let lu = a.sp_lu().map_err(|e| LinalgError::Assembly(format!("LU: {e:?}")))?;
    drop(a);
    Ok(refine(n, lower, b, REFINE_RTOL, |dx| *dx = lu.solve(&*dx)))
}

/// Estimate of the 1-norm condition number `||K||_1 ||K^-1||_1` of the symmetric matrix `K`
/// (lower triplets, `n` unknowns of which the first `n_primal` are primal), by Hager's
/// estimator with Higham's extra test vector (LAPACK's `xLACON`): a lower bound on
/// `||K^-1||_1`, exact in most cases, from at most [`HAGER_STEPS`] pairs of solves and one
/// more, with one factorisation pattern.
pub fn condition_estimate(
    n: usize,
    n_primal: usize,
    lower: &[(usize, usize, Real)],
) -> Result<Real, LinalgError> {
    if n == 0 {
        return Ok(1.0);
    }
    let mut col = vec![0.0; n];
    for &(i, j, v) in lower {
        col[j] += v.abs();
        if i != j {
            col[i] += v.abs();
        }
    }
    let norm = col.iter().fold(0.0f64, |m, &c| m.max(c));
    let mut solver = SymmetricSolver::new();
    let mut x = vec![1.0 / n as Real; n];
    let mut est: Real = 0.0;
    for step in 0..HAGER_STEPS {
        let (y, _) = solver.solve_kkt(n, n_primal, lower, &x, true)?;
        let y1: Real = y.iter().map(|v| v.abs()).sum();
        if step > 0 && y1 <= est {
            break;
        }
        est = y1;
        let sign: Vec<Real> = y.iter().map(|&v| if v >= 0.0 { 1.0 } else { -1.0 }).collect();
        let (z, _) = solver.solve_kkt(n, n_primal, lower, &sign, true)?;
        let (j, zj) = z.iter().enumerate().map(|(k, v)| (k, v.abs())).fold((0, 0.0), |a, b| {
            if b.1 > a.1 {
                b
            } else {
                a
            }
        });
        let ztx: Real = z.iter().zip(&x).map(|(a, b)| a * b).sum();
        if zj <= ztx {
            break;
        }
        x = vec![0.0; n];
        x[j] = 1.0;
    }
    // Higham's extra test vector (as in LAPACK): it catches matrices on which the uniform
    // start is an eigenvector and the iteration stops at once.
    let den = (n.max(2) - 1) as Real;
    let alt: Vec<Real> =
        (0..n).map(|i| if i % 2 == 0 { 1.0 } else { -1.0 } * (1.0 + i as Real / den)).collect();
    let (y, _) = solver.solve_kkt(n, n_primal, lower, &alt, true)?;
    let y1: Real = y.iter().map(|v| v.abs()).sum();
    Ok(norm * est.max(2.0 * y1 / (3.0 * n as Real)))
}

/// At most this many steps of [`condition_estimate`] (Higham: the estimate has usually
/// settled after 2; LAPACK allows 5).
pub const HAGER_STEPS: usize = 5;

#[cfg(test)]
mod tests {
    use super::*;

    /// Hager's estimate is exact on these: `diag(1, 10, -100)` has `cond_1 = 100`, and
    /// `[[2, 1], [1, 2]]` (inverse `[[2, -1], [-1, 2]] / 3`) has `3 * 1 = 3`.
    #[test]
    fn condition_estimate_is_exact_on_small_matrices() {
        let d = [(0, 0, 1.0), (1, 1, 10.0), (2, 2, -100.0)];
        let c = condition_estimate(3, 2, &d).expect("solves");
        assert!((c - 100.0).abs() <= 1e-12 * 100.0, "{c}");
        let a = [(0, 0, 2.0), (1, 0, 1.0), (1, 1, 2.0)];
        let c = condition_estimate(2, 2, &a).expect("solves");
        assert!((c - 3.0).abs() <= 1e-12 * 3.0, "{c}");
    }

    /// A tridiagonal KKT-like matrix of size `n` (positive diagonal, one multiplier row `n - 1`
    /// coupled to the first `k` unknowns): its pattern changes with `k`.
    fn kkt(n: usize, k: usize) -> Vec<(usize, usize, Real)> {
        let mut t = Vec::new();
        for i in 0..n - 1 {
            t.push((i, i, 4.0 + i as Real * 0.1));
            if i + 1 < n - 1 {
                t.push((i + 1, i, -1.0));
            }
        }
        for j in 0..k {
            t.push((n - 1, j, 1.0 + j as Real));
        }
        t
    }

    /// `equilibrate` scales a diagonal matrix to unit entries in one pass (the second leaves
    /// it), keeps 1 for a row of zeros, and balances a symmetric pair by its larger entry.
    #[test]
    fn equilibration_scales_to_unit_entries() {
        let diag = [(0, 0, 4.0), (1, 1, -1e-6), (2, 2, 0.0)];
        assert_eq!(equilibrate(3, &diag, 2), vec![0.5, 1e3, 1.0]);
        // [[1e-12, 1e4], [1e4, 1]]: both rows by their 1e4, then the scaled matrix
        // [[1e-16, 1], [1, 1e-4]] is left as it is.
        let pair = [(0, 0, 1e-12), (1, 0, 1e4), (1, 1, 1.0)];
        let d = equilibrate(2, &pair, EQUILIBRATION_PASSES);
        assert_eq!(d, vec![1e-2, 1e-2]);
    }

    /// A well-conditioned indefinite KKT matrix whose first pivot in AMD order is tiny next
    /// to its column (`1e-12` against `1e4`: the unpivoted LDL^T grows by 1e16 relative, and the pivot
    /// is above the regularisation's absolute 1e-13): refinement with that factor fails, and
    /// the factor of the equilibrated matrix (the pivot 1e-16 next to 1, regularised) solves
    /// it, as `solve_kkt` then does.
    #[test]
    fn equilibration_rescues_a_badly_pivoted_ldlt() {
        let n = 30;
        let mut lower = kkt(n, 2);
        lower[0].2 = 1e-12;
        lower[1].2 = 1e4;
        lower[2].2 = 1.0;
        let x_true: Vec<Real> = (0..n).map(|i| (i as Real * 0.3).cos()).collect();
        let b = sym_matvec(n, &lower, &x_true);
        let mut s = SymmetricSolver::new();
        let (x, info) = s.solve_kkt(n, n - 1, &lower, &b, true).expect("solves");
        let d = equilibrate(n, &lower, EQUILIBRATION_PASSES);
        let Ok(Factored::Solved(xe, ie)) = s.factor_and_refine(n, &lower, &b, Some(&d)) else {
            panic!("the equilibrated matrix factorises");
        };
        assert_eq!((&x, info.residual), (&xe, ie.residual), "the equilibrated solve, not the LU");
        // Measured: residual 1.8e-16 after 2 refinements, error 4.2e-13 (entries up to 1e4);
        // the refinement's target and a decade over the error.
        assert!(info.residual <= REFINE_RTOL, "{info:?}");
        let err = x.iter().zip(&x_true).fold(0.0f64, |m, (a, c)| m.max((a - c).abs()));
        assert!(err <= 1e-11, "error {err:e}");
        // The factor of the matrix itself, refined, is what failed (measured 8.9e-2); without
        // the LU allowed, the solve fails as before.
        let Ok(Factored::Solved(_, plain)) = s.factor_and_refine(n, &lower, &b, None) else {
            panic!("the matrix factorises");
        };
        assert!(plain.residual > LU_FALLBACK_RTOL, "{plain:?}");
        assert!(s.solve_kkt(n, n - 1, &lower, &b, false).is_err());
    }

    /// A solver that returns NaNs is not exact: its residual is NaN (`f64::max` skips NaNs,
    /// so a plain maximum of the residual's entries measured such a solve as 0).
    #[test]
    fn refinement_of_nans_has_a_nan_residual() {
        let n = 10;
        let lower = kkt(n, 2);
        let b = vec![1.0; n];
        let (_, info) =
            refine(n, &lower, &b, REFINE_RTOL, |r| *r = Mat::from_fn(n, 1, |_, _| Real::NAN));
        assert!(info.residual.is_nan(), "{info:?}");
    }

    /// A pattern that comes back after others is solved from its kept analysis, and the answer
    /// is the one a fresh solver gives, bit for bit (more patterns than the cache holds too).
    #[test]
    fn revisited_patterns_solve_as_fresh_ones() {
        let n = 40;
        let b: Vec<Real> = (0..n).map(|i| (i as Real * 0.7).sin()).collect();
        let fresh = |k: usize| SymmetricSolver::new().solve_kkt(n, n - 1, &kkt(n, k), &b, true);
        let mut kept = SymmetricSolver::new();
        let ks: Vec<usize> = (1..=PATTERN_CACHE + 3).chain([2, 1, PATTERN_CACHE + 2, 3]).collect();
        for k in ks {
            let (x, _) = kept.solve_kkt(n, n - 1, &kkt(n, k), &b, true).expect("solves");
            let (y, _) = fresh(k).expect("solves");
            assert_eq!(x, y, "pattern k = {k}");
        }
        assert_eq!(kept.cached.len(), PATTERN_CACHE);
    }

    /// Releasing the kept analyses and the factor before an LU leaves nothing kept, and the
    /// next solves give what a fresh solver gives, bit for bit; a solver that keeps its
    /// ordering keeps everything.
    #[test]
    fn release_before_lu_changes_no_result() {
        let n = 40;
        let b: Vec<Real> = (0..n).map(|i| (i as Real * 0.7).sin()).collect();
        let mut s = SymmetricSolver::new();
        for k in [1, 2, 3] {
            s.solve_kkt(n, n - 1, &kkt(n, k), &b, true).expect("solves");
        }
        s.release_for_lu();
        assert!(s.cached.is_empty() && s.l_vals.capacity() == 0 && s.mem.is_none());
        for k in [3, 2, 4] {
            let (x, _) = s.solve_kkt(n, n - 1, &kkt(n, k), &b, true).expect("solves");
            let (y, _) = SymmetricSolver::new().solve_kkt(n, n - 1, &kkt(n, k), &b, true).unwrap();
            assert_eq!(x, y, "pattern k = {k}");
        }
        let mut r = SymmetricSolver::relaxation();
        r.solve_kkt(n, n - 1, &kkt(n, 1), &b, true).expect("solves");
        r.release_for_lu();
        assert_eq!(r.cached.len(), 1);
    }

    /// The kept analyses stay within their budget of triplets, and always keep the last one.
    #[test]
    fn kept_analyses_stay_within_their_triplet_budget() {
        let n = 40;
        let b: Vec<Real> = (0..n).map(|i| (i as Real * 0.7).sin()).collect();
        let last = PATTERN_CACHE + 1;
        // The last three patterns fit, not four; less than one: the last is kept all the same.
        let three: usize = (last - 2..=last).map(|k| kkt(n, k).len()).sum();
        for (budget, kept_len) in [(three, 3), (kkt(n, last).len() - 1, 1)] {
            let mut s = SymmetricSolver { cache_triplets: budget, ..SymmetricSolver::new() };
            for k in 1..=last {
                s.solve_kkt(n, n - 1, &kkt(n, k), &b, true).expect("solves");
            }
            assert_eq!(s.cached.len(), kept_len, "budget {budget}");
        }
    }
}
