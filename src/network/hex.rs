//! Hexagonal builders: the minimal periodic cell (one bubble in a rhombic box, three films,
//! two vertices) and its `m x n` tilings (DESIGN.md section 7).

use super::graph::{GraphEdge, PeriodicGraph};
use crate::math::{Lattice, Real, Shift, Vec2};

/// The dry minimal hexagonal cell for bubbles of area `area`: lattice
/// `L1 = (d, 0)`, `L2 = (d/2, d sqrt3 / 2)` with `d = sqrt(2 A / sqrt 3)` the distance between
/// bubble centres; two vertices and three straight films.
pub fn dry_cell(area: Real) -> PeriodicGraph {
    let s3 = (3.0 as Real).sqrt();
    let d = (2.0 * area / s3).sqrt();
    let lattice = Lattice::new(Vec2::new(d, 0.0), Vec2::new(0.5 * d, 0.5 * d * s3));
    // Hexagon corners at 30 deg (vertex 0) and 90 deg (vertex 1), radius d / sqrt3.
    let v0 = Vec2::new(0.5 * d, 0.5 * d / s3);
    let v1 = Vec2::new(0.0, d / s3);
    let edges = vec![
        GraphEdge::straight(0, 1, Shift::new(0, 0)),
        GraphEdge::straight(0, 1, Shift::new(1, -1)),
        GraphEdge::straight(0, 1, Shift::new(1, 0)),
    ];
    PeriodicGraph { lattice, positions: vec![v0, v1], edges }
}

/// The dry `m x n` hexagonal lattice (`m n` bubbles).
pub fn dry_lattice(area: Real, m: u32, n: u32) -> PeriodicGraph {
    dry_cell(area).tile(m, n)
}

use super::{decorate, Network};

/// The dry `m x n` hexagonal network: one bubble of target `area` per cell.
pub fn dry_network(area: Real, m: u32, n: u32) -> Network {
    Network::from_graph(&dry_lattice(area, m, n), |_, _| super::FaceKind::Bubble { target: area })
}

/// The wet `m x n` hexagonal network at liquid fraction `phi`: decorated dry hexagons with
/// PB sides of initial half-angle `side_alpha`.
pub fn wet_network(area: Real, m: u32, n: u32, phi: Real, side_alpha: Real) -> Option<Network> {
    decorate::wet_from_dry(&dry_network(area, m, n), phi, side_alpha)
}
