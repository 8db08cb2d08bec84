//! Linear time-invariant models: transfer functions, state space, measured frequency
//! responses (FRF), time delays, the paper's plant and filters, the ideal complex-order element, and
//! frequency units and grids.

pub mod complex_order;
pub mod delay;
pub mod elements;
pub mod fitted_model;
pub mod frequency;
pub mod frf;
pub mod frf_delay;
pub mod frf_import;
pub mod statespace;
pub mod transfer_function;
pub mod vector_fit;
