//! # wetfoam
//!
//! Verification and validation of ideal two-dimensional wet foams and emulsions with a
//! finite contact angle (Cox, Kraynik, Weaire, Hutzler).
//!
//! The **core** (everything but [`harness`]) is a periodic network of circular arcs whose
//! interfacial energy is minimised at fixed bubble areas:
//!
//! * [`math`]: `Real`, `Vec2`, the periodic [`math::Lattice`] and image [`math::Shift`]s;
//! * [`geometry`]: one arc's length and segment area with exact derivatives, arc intersection;
//! * [`network`]: the half-edge network on the torus and its builders (hexagonal, Voronoi,
//!   decoration of dry foams with Plateau borders);
//! * [`energy`]: assembly of energy, areas, gradients and Hessians;
//! * [`solver`]: the sparse KKT Newton minimiser, certification of minima, validity;
//! * [`observe`]: observables (energy, osmotic pressure, border statistics, polydispersity);
//! * [`topology`]: dry T1s and the dry relaxation driver;
//! * [`sweep`]: liquid-fraction sweeps by box growth, solves with wet merges;
//! * [`io`]: versioned state files, Surface Evolver export.
//!
//! The **harness** ([`harness`]) holds the closed-form results it checks the core against,
//! the scene files, the command-line runs and the report. The core never imports it.

pub mod energy;
pub mod geometry;
pub mod io;
pub mod math;
pub mod network;
pub mod observe;
pub mod solver;
pub mod sweep;
pub mod topology;

pub mod harness;
