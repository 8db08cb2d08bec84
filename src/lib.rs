//! resetshape — robust reset (CgLp) control design for piezo nano-positioners.
//!
//! The crate implements Sebghati & HosseinNia, *Robust reset control design for
//! piezo-actuated nano-positioner in presence of hysteresis nonlinearity*, as restated in
//! `SPEC.md`. The binary `resetshape` is a thin shell over this library.

pub mod error;
pub mod reset;
pub mod simulation;
pub mod statespace;

pub use error::{Error, Result};
