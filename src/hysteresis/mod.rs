//! Rate-independent hysteresis of the piezo actuator (docs/method.md §8, paper Section 2.1).
//!
//! The paper reads a DC-gain variation off hysteresis loops measured for several travel
//! ranges, and uses an inverse model to shrink it to κ̄ = 1.6165. This module provides the
//! pieces of that step:
//!
//! - [`prandtl_ishlinskii`]: the Prandtl–Ishlinskii (PI) operator and its analytic inverse;
//! - [`bouc_wen`]: the Bouc–Wen operator, the usual alternative model family;
//! - [`loops`]: measured loops (`t_s,u_v,y_um` CSV) and travel-range test inputs;
//! - [`identification`]: fitting both models to measured loops, with a [`FitReport`];
//! - [`equivalent_gain`](mod@equivalent_gain): first-harmonic gain versus amplitude, with or without inverse
//!   compensation, which gives the κ interval of docs/method.md §1;
//! - [`slopes`]: the incremental-slope bounds `dy/du` along loops, the conservative κ
//!   interval beside the first-harmonic one;
//! - [`uncertainty`]: that κ interval from measured loops (for `[uncertainty]` configs);
//! - [`commands`]: the `hysteresis fit` / `hysteresis gain` commands and the saved model;
//! - [`actuator`]: the hysteresis as the plant-input operator of the sampled closed-loop
//!   simulation, with the inverse compensator, and step responses over travel ranges.
//!
//! # Units of a model
//! Every model maps its input (V) to an output whose unit is recorded in the model
//! ([`SignalUnit`]). A model fitted to loops maps V → µm directly (the displacement scale is
//! inside its weights). For use in series with the linear mechanics `Km·Pm(s)`, convert it
//! with `to_voltage_equivalent(km_um_per_v)`: the output is then a "hysteretic voltage" in V
//! whose static map is the fitted one divided by `Km`.

pub mod actuator;
pub mod bouc_wen;
pub mod commands;
pub mod equivalent_gain;
pub mod identification;
pub mod loops;
pub mod prandtl_ishlinskii;
pub mod slopes;
pub mod uncertainty;

pub use actuator::{
    pi_with_kappa_max, travel_range_steps, HystereticActuator, InverseCompensator,
    TravelRangeOptions, TravelRangeStep,
};
pub use bouc_wen::BoucWenModel;
pub use commands::{
    fit_command, fit_command_with, gain_command, FitSettings, FittedModel, ModelKind,
};
pub use equivalent_gain::{equivalent_gain, Compensation, EquivalentGain};
pub use identification::{
    fit_bouc_wen, fit_pi, BoucWenFitOptions, FitReport, LoopFit, PiFitOptions,
};
pub use loops::{load_loops, parse_loops, travel_range_input, MeasuredLoop};
pub use prandtl_ishlinskii::PiModel;
pub use slopes::{model_slope_bounds, pi_slope_bounds, sampled_slope_bounds, SlopeBounds};
pub use uncertainty::{kappa_from_hysteresis, kappa_from_loops, KappaFromHysteresis};

use serde::{Deserialize, Serialize};

/// A rate-independent hysteresis operator with internal state, driven sample by sample.
///
/// Between two samples the input is taken to move monotonically (linear interpolation), so
/// only the sequence of input values matters, not the time stamps.
pub trait Hysteresis {
    /// Advances the operator to input `u` (input unit, usually V) and returns the output.
    fn step(&mut self, u: f64) -> f64;

    /// Returns the operator to its initial (demagnetised) state.
    fn reset(&mut self);

    /// Resets, then runs the whole input sequence; returns one output per input sample.
    fn simulate(&mut self, u: &[f64]) -> Vec<f64> {
        self.reset();
        u.iter().map(|&x| self.step(x)).collect()
    }
}

/// The physical unit of a model's input or output signal.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum SignalUnit {
    /// Volt: the actuator (amplifier input) voltage, or a V-equivalent hysteretic voltage.
    #[serde(rename = "V")]
    Volt,
    /// Micrometre: stage displacement.
    #[serde(rename = "um")]
    Micrometre,
}

impl SignalUnit {
    /// Short label used in reports (`V`, `um`).
    pub fn label(self) -> &'static str {
        match self {
            SignalUnit::Volt => "V",
            SignalUnit::Micrometre => "um",
        }
    }
}
