//! Constant-gain lead-phase (CgLp) reset control (docs/method.md §5, paper Section 4.2, eq. 16): a
//! FORE `1/(s/ωr + 1)` with reset factor γ, followed by the lead `C_L = (s/(α ωr) + 1)/(s/ωf + 1)`.
//! The lead comes after the FORE so that measurement noise is not amplified into the
//! reset trigger. `α` corrects the FORE's high-frequency SIDF gain so that the CgLp gain
//! stays near 1: by default `α = sqrt(1 + θ∞²)`, `θ∞ = 4(1−γ)/(π(1+γ))`.

use num_complex::Complex64;
use serde::Serialize;

use crate::closed_loop::block::{Block, Chain};
use crate::error::{invalid, reset_factor, short, Result};
use crate::lti::elements;
use crate::reset::hosidf::cglp_alpha;
use crate::reset::ResetElement;

/// CgLp parameters. Frequencies in Hz.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Cglp {
    // Private, so that only validated parameters exist ([`Cglp::new`],
    // [`Cglp::with_shaping`]): read them through the methods of the same name.
    fr_hz: f64,
    ff_hz: f64,
    gamma: f64,
    alpha: f64,
    /// Optional shaping filter `C_s = (s/ωz+1)/(s/ωp+1)` in the reset trigger path.
    #[serde(skip_serializing_if = "Option::is_none")]
    shaping: Option<Shaping>,
}

/// The reset-trigger shaping filter `C_s = (s/ωz + 1)/(s/ωp + 1)`: the FORE resets when
/// `C_s·v` crosses zero. Frequencies in Hz.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Shaping {
    pub f_zero_hz: f64,
    pub f_pole_hz: f64,
}

impl Cglp {
    /// The FORE's corner frequency `fr` (Hz).
    pub fn fr_hz(&self) -> f64 {
        self.fr_hz
    }

    /// The lead's pole frequency `ff` (Hz).
    pub fn ff_hz(&self) -> f64 {
        self.ff_hz
    }

    /// The reset factor `γ`.
    pub fn gamma(&self) -> f64 {
        self.gamma
    }

    /// The lead's zero correction `α` (the lead's zero is at `α·fr`).
    pub fn alpha(&self) -> f64 {
        self.alpha
    }

    /// The shaping filter in the reset trigger, if any.
    pub fn shaping(&self) -> Option<Shaping> {
        self.shaping
    }

    /// `alpha = None` selects the default correction `α(γ)`.
    pub fn new(fr_hz: f64, ff_hz: f64, gamma: f64, alpha: Option<f64>) -> Result<Self> {
        crate::limits::frequency_hz("fr_hz", fr_hz)?;
        crate::limits::frequency_hz("ff_hz", ff_hz)?;
        reset_factor("gamma", gamma)?;
        let alpha = match alpha {
            Some(a) => {
                if !(a.is_finite() && a >= 1.0) {
                    return Err(invalid(
                        "alpha",
                        format!("must be a finite number >= 1, got {}", short(a)),
                    ));
                }
                // The lead's zero α·fr is a frequency like any other.
                if a * fr_hz > crate::limits::MAX_FREQUENCY_HZ {
                    return Err(invalid(
                        "alpha",
                        format!(
                            "puts the lead's zero α·fr_hz = {} · {} Hz above {:e} Hz, got {}",
                            short(a),
                            short(fr_hz),
                            crate::limits::MAX_FREQUENCY_HZ,
                            short(a)
                        ),
                    ));
                }
                a
            }
            None => {
                let a = cglp_alpha(gamma);
                if !a.is_finite() {
                    return Err(invalid(
                        "gamma",
                        "γ = −1 makes the default α infinite; give `alpha` explicitly",
                    ));
                }
                a
            }
        };
        Ok(Self {
            fr_hz,
            ff_hz,
            gamma,
            alpha,
            shaping: None,
        })
    }

    /// The same CgLp with the shaping filter `(s/ωz+1)/(s/ωp+1)` in its reset trigger.
    pub fn with_shaping(mut self, f_zero_hz: f64, f_pole_hz: f64) -> Result<Self> {
        elements::lead(f_zero_hz, f_pole_hz)?;
        self.shaping = Some(Shaping {
            f_zero_hz,
            f_pole_hz,
        });
        Ok(self)
    }

    pub fn fore(&self) -> Result<ResetElement> {
        ResetElement::fore(self.fr_hz, self.gamma)
    }

    /// The lead `C_L`, zero at α·fr, pole at ff.
    pub fn lead(&self) -> Result<Block> {
        Ok(Block::rational(
            "C_L",
            elements::lead(self.alpha * self.fr_hz, self.ff_hz)?,
        ))
    }

    /// `[FORE, C_L]`, to be placed in a loop chain.
    pub fn chain(&self) -> Result<Chain> {
        let reset = match self.shaping {
            None => Block::Reset(self.fore()?),
            Some(s) => Block::ShapedReset {
                element: self.fore()?,
                trigger: elements::lead(s.f_zero_hz, s.f_pole_hz)?,
            },
        };
        Ok(Chain::new(vec![reset, self.lead()?]))
    }

    /// SIDF of the whole CgLp, `𝒞1 = R1·C_L` (eq. 16).
    pub fn sidf(&self, omega: f64) -> Result<Complex64> {
        Ok(self.chain()?.response(omega))
    }
}
