//! Disordered foams (issue 3): periodic Voronoi, dry equilibrium with T1s, 1/(1+p) scaling.
