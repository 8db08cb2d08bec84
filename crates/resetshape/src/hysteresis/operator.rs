//! The hysteresis operator every model implements, and the units of its signals.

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
