//! A plain periodic graph: vertex positions and straight edges with image shifts.
//!
//! Builders (hexagonal, Voronoi, decoration) produce a [`PeriodicGraph`]; the half-edge
//! [`Network`](super::Network) is made from it by [`Network::from_graph`](super::Network::from_graph),
//! which orders the edges around each vertex by angle and traces the faces.

use crate::math::{Lattice, Real, Shift, Vec2};

/// An edge from vertex `tail` to the image `head + shift` of vertex `head`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GraphEdge {
    pub tail: u32,
    pub head: u32,
    pub shift: Shift,
    /// Initial signed half-angle of the arc (0 for a straight edge).
    pub alpha: Real,
}

impl GraphEdge {
    pub fn straight(tail: u32, head: u32, shift: Shift) -> Self {
        GraphEdge { tail, head, shift, alpha: 0.0 }
    }
}

/// Vertex positions, edges with periodic shifts, on a lattice.
#[derive(Clone, Debug, PartialEq)]
pub struct PeriodicGraph {
    pub lattice: Lattice,
    pub positions: Vec<Vec2>,
    pub edges: Vec<GraphEdge>,
}

impl PeriodicGraph {
    /// Chord of edge `e`: `x_head + shift - x_tail`.
    pub fn chord(&self, e: &GraphEdge) -> Vec2 {
        self.positions[e.head as usize] + self.lattice.shift(e.shift)
            - self.positions[e.tail as usize]
    }

    /// Tile the graph `m x n` times: the new lattice is `(m L1, n L2)`.
    pub fn tile(&self, m: u32, n: u32) -> PeriodicGraph {
        let nv = self.positions.len() as u32;
        let lattice =
            Lattice::new(self.lattice.l1 * Real::from(m), self.lattice.l2 * Real::from(n));
        let (mi, ni) = (m as i32, n as i32);
        let cell = |u: i32, v: i32| (u.rem_euclid(mi) + v.rem_euclid(ni) * mi) as u32;
        let mut positions = Vec::with_capacity((nv * m * n) as usize);
        for v in 0..ni {
            for u in 0..mi {
                for x in &self.positions {
                    positions.push(x + self.lattice.shift(Shift::new(u, v)));
                }
            }
        }
        let mut edges = Vec::with_capacity(self.edges.len() * (m * n) as usize);
        for v in 0..ni {
            for u in 0..mi {
                for e in &self.edges {
                    let (tu, tv) = (u + e.shift.i, v + e.shift.j);
                    let shift = Shift::new(tu.div_euclid(mi), tv.div_euclid(ni));
                    edges.push(GraphEdge {
                        tail: cell(u, v) * nv + e.tail,
                        head: cell(tu, tv) * nv + e.head,
                        shift,
                        alpha: e.alpha,
                    });
                }
            }
        }
        PeriodicGraph { lattice, positions, edges }
    }

    /// Scale positions and lattice by `s` (areas by `s^2`).
    pub fn scale(&mut self, s: Real) {
        self.lattice = self.lattice.scaled(s);
        for x in &mut self.positions {
            *x *= s;
        }
    }
}
