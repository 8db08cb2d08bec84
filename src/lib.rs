//! resetshape — robust reset (CgLp) control design for piezo nano-positioners.
//!
//! The crate implements Sebghati & HosseinNia, *Robust reset control design for
//! piezo-actuated nano-positioner in presence of hysteresis nonlinearity*, as restated in
//! `docs/method.md`. The binary `resetshape` is a thin shell over this library.

// Layers, bottom to top; a module imports only from layers below it (ARCHITECTURE.md).
pub mod app;
pub mod closed_loop;
pub mod design;
pub mod error;
pub mod export;
pub mod hysteresis;
pub mod limits;
pub mod lti;
pub mod numerics;
pub mod output;
pub mod progress;
pub mod reset;
pub mod simulation;
pub mod stability;
pub mod undefined;

pub use error::{Error, Result};

// Pure-Rust definitions of the BLAS/LAPACK symbols clarabel's PSD cone calls; referenced
// here so that every binary linking this library links them.
use resetshape_lapack as _;
