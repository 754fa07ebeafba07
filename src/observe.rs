//! Observables of a state (DESIGN.md section 8).

use crate::energy::Tensions;
use crate::math::Real;
use crate::network::{EdgeId, EdgeKind, FaceKind, Network};
use serde::{Deserialize, Serialize};

/// Summary observables of one state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Observables {
    pub n_bubbles: usize,
    pub n_borders: usize,
    pub energy: Real,
    pub energy_per_bubble: Real,
    pub box_area: Real,
    /// `phi = 1 - sum A_i / A_box`.
    pub liquid_fraction: Real,
    pub bubble_area_mean: Real,
    /// `Pi = (2 sum_i p_i A_i - E) / (2 A_box)` (envelope theorem under dilation).
    pub osmotic_pressure: Real,
    pub min_film_length: Real,
    pub n_films: usize,
    pub mean_border_area: Real,
    pub max_border_area: Real,
}

/// Total energy `sum_e gamma_e L_e`.
pub fn energy(net: &Network, t: &Tensions) -> Real {
    (0..net.n_edges())
        .map(|e| {
            let e = EdgeId(e as u32);
            t.of(net.edge_kind(e)) * net.edge_length(e)
        })
        .sum()
}

/// Observables of `net` with bubble pressures `pressures` (per bubble, in face order).
pub fn observe(net: &Network, t: &Tensions, pressures: &[Real]) -> Observables {
    let e = energy(net, t);
    let areas = net.face_areas();
    let mut sum_a = 0.0;
    let mut sum_pa = 0.0;
    let mut nb = 0;
    let mut border_areas = Vec::new();
    for (f, face) in net.faces.iter().enumerate() {
        match face.kind {
            FaceKind::Bubble { .. } => {
                sum_a += areas[f];
                sum_pa += pressures.get(nb).copied().unwrap_or(Real::NAN) * areas[f];
                nb += 1;
            }
            FaceKind::Border => border_areas.push(areas[f]),
        }
    }
    let box_area = net.lattice.area();
    let mut min_film = Real::INFINITY;
    let mut n_films = 0;
    for k in 0..net.n_edges() {
        let k = EdgeId(k as u32);
        if net.edge_kind(k) == EdgeKind::Film {
            n_films += 1;
            min_film = min_film.min(net.edge_length(k));
        }
    }
    let nbr = border_areas.len();
    Observables {
        n_bubbles: nb,
        n_borders: nbr,
        energy: e,
        energy_per_bubble: e / nb as Real,
        box_area,
        liquid_fraction: 1.0 - sum_a / box_area,
        bubble_area_mean: sum_a / nb as Real,
        osmotic_pressure: (2.0 * sum_pa - e) / (2.0 * box_area),
        min_film_length: min_film,
        n_films,
        mean_border_area: if nbr > 0 {
            border_areas.iter().sum::<Real>() / nbr as Real
        } else {
            0.0
        },
        max_border_area: border_areas.iter().copied().fold(0.0, Real::max),
    }
}

// ---------------------------------------------------------------------------------------
// Disordered foams (issue 3): polydispersity, energy per unit area, sides, dry checks.

/// Polydispersity `p = R21 / <R^2>^(1/2) - 1` with `R = sqrt(A / pi)` and the Sauter mean
/// `R21 = <R^2> / <R>` (the paper's appendix, eqn. poly-p; Kraynik 2003). With `R^2 ~ A`
/// this is `p = <A>^(1/2) / <A^(1/2)> - 1`: zero for equal areas, positive otherwise
/// (Cauchy-Schwarz). `NaN` for no areas.
pub fn polydispersity(areas: &[Real]) -> Real {
    let n = areas.len() as Real;
    let r2 = areas.iter().sum::<Real>() / n; // pi <R^2>
    let r1 = areas.iter().map(|a| a.sqrt()).sum::<Real>() / n; // sqrt(pi) <R>
    r2.sqrt() / r1 - 1.0
}

/// `<R^2>^(1/2)` with `R = sqrt(A / pi)`.
pub fn rms_radius(areas: &[Real]) -> Real {
    (areas.iter().sum::<Real>() / (areas.len() as Real * std::f64::consts::PI)).sqrt()
}

/// The bubbles' target areas, in face order.
pub fn bubble_targets(net: &Network) -> Vec<Real> {
    net.faces.iter().filter_map(|f| f.target()).collect()
}

/// Polydispersity of the bubbles' target areas.
pub fn foam_polydispersity(net: &Network) -> Real {
    polydispersity(&bubble_targets(net))
}

/// Energy per unit box area `E / |L1 x L2|` (in units `2 gamma_f = 1`).
pub fn energy_per_area(net: &Network, t: &Tensions) -> Real {
    energy(net, t) / net.lattice.area()
}

/// Kraynik's constant `c = E_area (1 + p) <R^2>^(1/2) / (2 gamma_f)` (the paper's appendix,
/// eqn. 1pp, with its `gamma` the film tension `2 gamma_f`): 1.0501 for dry hexagons.
pub fn kraynik_c(net: &Network, t: &Tensions) -> Real {
    let a = bubble_targets(net);
    energy_per_area(net, t) * (1.0 + polydispersity(&a)) * rms_radius(&a) / t.film
}

/// Mean number of sides (edges around the boundary loops) of the bubbles. For a dry foam on
/// the torus with three-fold vertices it is exactly 6 (Euler: `V - E + F = 0`, `2E = 3V`).
pub fn mean_sides(net: &Network) -> Real {
    let (mut sides, mut nb) = (0usize, 0usize);
    for f in net.faces.iter().filter(|f| f.is_bubble()) {
        nb += 1;
        sides += f.loops.iter().map(|&l| net.loop_iter(l).count()).sum::<usize>();
    }
    sides as Real / nb as Real
}

/// Pressure of every face from the solver's multipliers (per constraint row): borders are
/// the reference 0; a bubble without a row (the gauge bubble of a dry foam) is 0.
pub fn face_pressures(net: &Network, t: &Tensions, pressures: &[Real]) -> Vec<Real> {
    let dofs = crate::energy::Dofs::new(net, t, crate::network::VertexId(0));
    dofs.row.iter().map(|r| r.and_then(|r| pressures.get(r).copied()).unwrap_or(0.0)).collect()
}

/// The checks that hold in every dry equilibrium (issue 3), measured.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DryChecks {
    /// Mean number of sides of the bubbles (exactly 6).
    pub mean_sides: Real,
    /// Largest `|angle - 120 deg|` between consecutive arc tangents at a vertex, radians.
    pub max_angle_error: Real,
    /// Largest Laplace residual of a film in force units, `|l^2 g'(alpha) (gamma kappa -
    /// (p_right - p_left))|` with `kappa = 2 sin(alpha) / l`: exactly the half-angle row of
    /// the KKT residual, so bounded by the solver's force tolerance.
    pub max_laplace_residual: Real,
    /// Largest relative Laplace error `|gamma kappa - dp| / (|dp| + gamma / l)`, the film's
    /// own scale (for reading; the residual above is what the solver controls).
    pub max_laplace_rel: Real,
    /// Shortest film (arc length).
    pub min_film_length: Real,
    /// `max_i |A_i - A_i^0| / A_i^0` over every bubble, the gauge bubble included.
    pub max_area_error: Real,
    /// Number of vertices that are not three-fold.
    pub non_three_fold: usize,
}

/// Measure [`DryChecks`] on `net` with the solver's multipliers `pressures`.
pub fn dry_checks(net: &Network, t: &Tensions, pressures: &[Real]) -> DryChecks {
    let fp = face_pressures(net, t, pressures);
    let areas = net.face_areas();
    let mut max_area_error: Real = 0.0;
    for (f, face) in net.faces.iter().enumerate() {
        if let Some(target) = face.target() {
            max_area_error = max_area_error.max((areas[f] - target).abs() / target.abs());
        }
    }
    let third = std::f64::consts::TAU / 3.0;
    let mut max_angle_error: Real = 0.0;
    let mut non_three_fold = 0;
    for list in net.outgoing() {
        if list.len() != 3 {
            non_three_fold += 1;
            continue;
        }
        let rot = net.rotation(list[0]);
        let th: Vec<Real> = rot.iter().map(|&o| net.tangent_angle(o)).collect();
        for k in 0..th.len() {
            let gap = (th[k] - th[(k + 1) % th.len()]).rem_euclid(std::f64::consts::TAU);
            max_angle_error = max_angle_error.max((gap - third).abs());
        }
    }
    let (mut max_laplace_residual, mut max_laplace_rel): (Real, Real) = (0.0, 0.0);
    let mut min_film_length = Real::INFINITY;
    for e in 0..net.n_edges() as u32 {
        let e = EdgeId(e);
        if net.edge_kind(e) != EdgeKind::Film {
            continue;
        }
        min_film_length = min_film_length.min(net.edge_length(e));
        let l = net.edge_chord(e).norm();
        let alpha = net.edges[e.idx()].alpha;
        let gamma = t.of(EdgeKind::Film);
        let kappa = 2.0 * alpha.sin() / l;
        let dp = fp[net.face(e.half(1)).idx()] - fp[net.face(e.half(0)).idx()];
        let err = gamma * kappa - dp;
        let dg = crate::geometry::arc::shape(alpha).dg;
        max_laplace_residual = max_laplace_residual.max((l * l * dg * err).abs());
        max_laplace_rel = max_laplace_rel.max(err.abs() / (dp.abs() + gamma / l));
    }
    DryChecks {
        mean_sides: mean_sides(net),
        max_angle_error,
        max_laplace_residual,
        max_laplace_rel,
        min_film_length,
        max_area_error,
        non_three_fold,
    }
}
