//! resetshape — robust reset (CgLp) control design for piezo nano-positioners.
//!
//! The crate implements Sebghati & HosseinNia, *Robust reset control design for
//! piezo-actuated nano-positioner in presence of hysteresis nonlinearity*, as restated in
//! `docs/method.md`. The binary `resetshape` is a thin shell over this library.

pub mod block;
pub mod cglp;
pub mod closed_loop_hosidf;
pub mod complex_order;
pub mod config;
pub mod curves;
pub mod design;
pub mod elements;
pub mod error;
pub mod frf;
pub mod hosidf;
pub mod hysteresis;
pub mod margins;
pub mod pattern_search;
pub mod pseudo_sensitivity;
pub mod report;
pub mod reset;
pub mod robust_design;
pub mod root_finding;
pub mod shaped_reset;
pub mod simulation;
pub mod stability;
pub mod statespace;
pub mod time_response;
pub mod transfer_function;
pub mod tuning;

pub use error::{Error, Result};

// Pure-Rust definitions of the BLAS/LAPACK symbols clarabel's PSD cone calls; referenced
// here so that every binary linking this library links them.
use resetshape_lapack as _;
