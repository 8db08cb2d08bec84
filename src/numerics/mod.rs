//! Numerical building blocks with no control-engineering content: bracketed root
//! refinement, derivative-free pattern search, quadrature.

pub mod pattern_search;
pub mod quadrature;
pub mod root_finding;
