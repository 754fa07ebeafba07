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
