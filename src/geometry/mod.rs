//! Geometry of circular arcs on the torus.
//!
//! * [`arc`]: length and signed segment area of one arc, exact derivatives (DESIGN.md section 3).
//! * [`intersect`]: arc-arc intersection, used by the validity check.

pub mod arc;
pub mod intersect;
