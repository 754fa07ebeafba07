//! Interoperability (issue 6): state files and the Surface Evolver cross-check.
