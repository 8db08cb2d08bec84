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
//! - [`operator`]: the [`Hysteresis`] trait every model implements, and [`SignalUnit`];
//! - [`model`]: a saved model of either family ([`FittedModel`]) and fitting one;
//! - [`inverse`]: the inverse-model compensator of a PI stage.
//!
//! The hysteretic stage inside the closed-loop simulation is
//! [`simulation::hysteretic`](crate::simulation::hysteretic).
//!
//! # Units of a model
//! Every model maps its input (V) to an output whose unit is recorded in the model
//! ([`SignalUnit`]). A model fitted to loops maps V → µm directly (the displacement scale is
//! inside its weights). For use in series with the linear mechanics `Km·Pm(s)`, convert it
//! with `to_voltage_equivalent(km_um_per_v)`: the output is then a "hysteretic voltage" in V
//! whose static map is the fitted one divided by `Km`.

pub mod bouc_wen;
pub mod equivalent_gain;
pub mod identification;
pub mod inverse;
pub mod loops;
pub mod model;
pub mod operator;
pub mod prandtl_ishlinskii;
pub mod slopes;
pub mod uncertainty;

pub use bouc_wen::BoucWenModel;
pub use equivalent_gain::{equivalent_gain, Compensation, EquivalentGain};
pub use identification::{
    fit_bouc_wen, fit_pi, BoucWenFitOptions, FitReport, LoopFit, PiFitOptions, PlayGrid,
};
pub use inverse::InverseCompensator;
pub use loops::{parse_loops, travel_range_input, MeasuredLoop};
pub use model::{fit_model, fit_model_with, FitSettings, FittedModel, ModelKind};
pub use operator::{Hysteresis, SignalUnit};
pub use prandtl_ishlinskii::PiModel;
pub use slopes::{model_slope_bounds, pi_slope_bounds, sampled_slope_bounds, SlopeBounds};
pub use uncertainty::{kappa_from_loops, pi_with_kappa_max, KappaFromHysteresis};
