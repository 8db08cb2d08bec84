//! resetshape — robust reset (CgLp) control design for piezo nano-positioners.
//!
//! The crate implements Sebghati & HosseinNia, *Robust reset control design for
//! piezo-actuated nano-positioner in presence of hysteresis nonlinearity*, as restated in
//! `docs/method.md`. This crate is the method: models, loops, describing functions,
//! certificates, simulation, design, hysteresis and the discrete controller. It knows no
//! configuration file, command-line flag or output file: the application crate
//! `resetshape-app` builds its inputs from those, and the binary `resetshape` is a thin
//! shell over that.

// Layers, bottom to top; a module imports only from layers below it (ARCHITECTURE.md).
pub mod closed_loop;
pub mod design;
pub mod error;
pub mod export;
pub mod hysteresis;
pub mod limits;
pub mod lti;
pub mod numerics;
pub mod progress;
pub mod reset;
pub mod simulation;
pub mod stability;
pub mod undefined;

pub use error::{Error, Result};

// Pure-Rust definitions of the BLAS/LAPACK symbols clarabel's PSD cone calls; referenced
// here so that every binary linking this library links them.
use resetshape_lapack as _;
