//! The ideal complex-order element of Theorem 1, eq. (10) (docs/method.md §4):
//! `𝒞̃(jω) = exp(j·(1−γ̃)/2·atan(ω/ω̃r))` — unit gain, phase lead from 0 to (1−γ̃)·45°… 90°.
//! It is not realisable by a causal linear filter; CgLp reset control approximates it.

use num_complex::Complex64;

use crate::error::{reset_factor, Result};
use crate::lti::frequency::rad_s;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ComplexOrder {
    /// γ̃ ∈ [−1, 1]: γ̃ = 1 adds no phase, γ̃ = −1 adds up to 90°.
    pub gamma: f64,
    /// Corner frequency ω̃r (rad/s).
    pub omega_r: f64,
}

impl ComplexOrder {
    pub fn new(gamma: f64, fr_hz: f64) -> Result<Self> {
        reset_factor("gamma", gamma)?;
        let wr = rad_s(crate::limits::frequency_hz("fr_hz", fr_hz)?);
        Ok(Self { gamma, omega_r: wr })
    }

    /// Phase lead (rad) at `omega`.
    pub fn phase(&self, omega: f64) -> f64 {
        0.5 * (1.0 - self.gamma) * (omega / self.omega_r).atan()
    }

    pub fn response(&self, omega: f64) -> Complex64 {
        Complex64::from_polar(1.0, self.phase(omega))
    }
}
