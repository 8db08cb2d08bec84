//! Time-domain simulation of the reset (hybrid) control loop of docs/method.md §7.
//!
//! The loop is the chain
//!
//! ```text
//! r ─(+)─ e → [pre] → v → [reset element] → w → [post] → u → [plant] → y ─┐
//!     └(−)──────────────────────────────────────────────────────────────┘
//! ```
//!
//! (paper Section 5: `pre = KP`, reset element = FORE, `post = C_L·C_PI·C_N`,
//! `plant = κ·Pe·Pm`). The reset element resets when its input `v` crosses zero,
//! `x_R⁺ = A_ρ x_R` (docs/method.md §5) — or, with a shaping filter `C_s` in the trigger path
//! ([`ResetLoop::trigger`]), when `C_s·v` crosses zero (both simulators).
//!
//! Two simulators are provided:
//! - [`hybrid`]: exact continuous-time simulation — the closed loop and the reference
//!   generator are one autonomous linear flow propagated with the matrix exponential,
//!   zero crossings of `v` are located on the exact trajectory (event location, not
//!   "the sample after");
//! - [`sampled`]: the controller as a digital controller at `fs_hz` (ZOH or Tustin),
//!   actuator ZOH, plant exact between samples — how it is deployed on the E712.
//!
//! [`mod@reference`] holds the reference signals, [`metrics`] the step / error metrics,
//! [`mod@harmonics`] the steady-state Fourier analysis (for comparison with SIDF/HOSIDF),
//! [`mod@sweep`] runs many independent cases in parallel.

pub mod delayed;
pub mod discrete;
pub mod event_flow;
pub mod harmonics;
pub mod hybrid;
pub mod hysteretic;
pub mod metrics;
pub mod prewarp;
pub mod reference;
pub mod sampled;
pub mod sections;
pub mod sweep;
pub mod trajectory;

pub use crate::closed_loop::reset_loop::{ClosedLoop, OutputMap, ResetLoop};
pub use harmonics::{harmonics, Harmonic, SteadyStateHarmonics};
pub use hybrid::{simulate_exact, ExactOptions};
pub use hysteretic::{travel_range_steps, HystereticActuator, TravelRangeOptions, TravelRangeStep};
pub use metrics::Metrics;
pub use reference::{Reference, SineComponent};
pub use sampled::{simulate_sampled, Discretisation, InputOperator, SampledOptions, Saturation};
pub use sweep::{grid, sweep, Case, CaseResult, Method};
pub(crate) use trajectory::{dot, matvec, sgn};
pub use trajectory::{Outcome, Trajectory};
