//! Inverse-model compensation of a Prandtl–Ishlinskii stage (Kuhnen 2003): the feed-forward
//! that turns a commanded voltage into the voltage producing the desired displacement.

use super::equivalent_gain::first_harmonic;
use super::operator::Hysteresis;
use super::prandtl_ishlinskii::PiModel;
use crate::error::Result;

/// Inverse-model feed-forward `u ↦ Ĥ⁻¹(y_off + g_n·(u − u_off))` (Kuhnen 2003): the
/// commanded V is turned into the desired displacement `g_n·u` and the PI inverse gives
/// the voltage that produces it. `g_n` (µm/V) is the model's equivalent gain at the
/// smallest amplitude, as in [`Compensation::InversePi`].
#[derive(Debug, Clone)]
pub struct InverseCompensator {
    inverse: PiModel,
    gain_um_per_v: f64,
    output_offset: f64,
    input_offset: f64,
}

impl InverseCompensator {
    /// Compensator for `model` (V → µm, invertible) with nominal gain `g_n`
    /// (µm/V, > 0). Errors if `model` is not invertible.
    pub fn new(model: &PiModel, gain_um_per_v: f64) -> Result<Self> {
        crate::error::positive("gain_um_per_v", gain_um_per_v)?;
        Ok(Self {
            inverse: model.inverse()?,
            gain_um_per_v,
            output_offset: model.parameters().output_offset,
            input_offset: model.parameters().input_offset,
        })
    }

    /// Compensator with `g_n` = the model's own equivalent gain at amplitude
    /// `min_amplitude_v` about `offset_v` (the normalisation of [`Compensation::InversePi`]).
    pub fn with_nominal_gain(model: &PiModel, min_amplitude_v: f64, offset_v: f64) -> Result<Self> {
        crate::error::positive("min_amplitude_v", min_amplitude_v)?;
        let mut own = model.clone();
        own.reset();
        let g_n = first_harmonic(&mut |u| own.step(u), min_amplitude_v, offset_v)?.norm();
        Self::new(model, g_n)
    }

    /// `g_n` (µm/V).
    pub fn gain_um_per_v(&self) -> f64 {
        self.gain_um_per_v
    }
}

impl Hysteresis for InverseCompensator {
    fn step(&mut self, u: f64) -> f64 {
        self.inverse
            .step(self.output_offset + self.gain_um_per_v * (u - self.input_offset))
    }
    fn reset(&mut self) {
        self.inverse.reset();
    }
}
