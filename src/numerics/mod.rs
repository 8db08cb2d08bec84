//! Numerical building blocks with no control-engineering content: bracketed root
//! refinement, derivative-free pattern search, quadrature, eigenvalues with a bounded
//! iteration count.

pub mod eigen;
pub mod pattern_search;
pub mod quadrature;
pub mod root_finding;
