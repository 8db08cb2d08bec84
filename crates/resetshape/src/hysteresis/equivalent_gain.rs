//! Equivalent (first-harmonic) gain of a hysteresis operator versus input amplitude —
//! the sinusoidal-input describing function of a rate-independent operator (docs/method.md §8).
//!
//! For `u(θ) = offset + A·sin θ` the operator is run to its periodic steady state and the
//! first Fourier coefficient of the output is taken:
//! ```text
//! N(A) = (a1 + j·b1)/A,  a1 = (1/π)∫ y sin θ dθ,  b1 = (1/π)∫ y cos θ dθ   over one period
//! ```
//! (Gelb & Vander Velde, *Multiple-Input Describing Functions and Nonlinear System Design*,
//! 1968, ch. 2). Being rate independent, the operator sees the phase θ as time, so the
//! result holds at any frequency. The gain `|N(A)|` over the travel ranges is the
//! DC-gain variation the paper reads off its loops; `κ̄ = max |N| / min |N|` (docs/method.md §1).

use num_complex::Complex64;
use serde::Serialize;

use super::operator::Hysteresis;
use super::prandtl_ishlinskii::PiModel;
use crate::error::{finite, invalid, Error, Result};

/// Samples per period; a multiple of 4 so that the extrema θ = π/2, 3π/2 are samples.
const SAMPLES_PER_PERIOD: usize = 4096;
/// Periods run while waiting for consecutive periods to agree.
const MAX_PERIODS: usize = 200;
/// Periods run at most, with Aitken's extrapolation after [`MAX_PERIODS`] (slow loops).
const MAX_SLOW_PERIODS: usize = 2000;
/// Relative change of `N(A)` between consecutive periods accepted as steady state.
const STEADY_TOLERANCE: f64 = 1e-10;

/// What stands in front of the operator.
#[derive(Debug, Clone, Copy)]
pub enum Compensation<'a> {
    /// The operator alone: `u → model → y`.
    None,
    /// Inverse-model feed-forward: `u → ŷ = y_off + g_n·(u − u_off) → PI⁻¹ → model → y`,
    /// with `PI` the given (fitted) model, `y_off, u_off` its offsets and `g_n` its own
    /// equivalent gain at the smallest amplitude. A perfect compensator makes the chain
    /// linear with gain `g_n`, so κ = 1 at the smallest amplitude as in the paper's
    /// normalisation `κ ∈ [1, κ̄]`.
    InversePi(&'a PiModel),
}

/// Equivalent gain over amplitudes (the result of [`equivalent_gain`]).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EquivalentGain {
    /// Sine amplitudes `A` (V, half the travel range in input).
    pub amplitudes_v: Vec<f64>,
    /// `|N(A)|`, output unit per input unit (µm/V for a model fitted to loops).
    pub gain_um_per_v: Vec<f64>,
    /// `−∠N(A)` in degrees (positive: the output lags).
    pub phase_lag_deg: Vec<f64>,
    /// `max gain / min gain` over the amplitudes: κ̄ of docs/method.md §1.
    pub kappa_max: f64,
    /// Whether an inverse model was in front.
    pub compensated: bool,
    /// `g_n` of [`Compensation::InversePi`] (µm/V), if compensated (omitted otherwise).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub nominal_gain_um_per_v: Option<f64>,
}

/// First-harmonic describing function `N(A)` of `op` driven by `offset + A sin θ`,
/// after reaching periodic steady state (at least one discarded period).
pub fn first_harmonic(
    op: &mut dyn FnMut(f64) -> f64,
    amplitude: f64,
    offset: f64,
) -> Result<Complex64> {
    let m = SAMPLES_PER_PERIOD;
    let two_pi = 2.0 * std::f64::consts::PI;
    let run_period = |op: &mut dyn FnMut(f64) -> f64| {
        let (mut a1, mut b1) = (0.0, 0.0);
        for k in 0..m {
            let theta = two_pi * k as f64 / m as f64;
            let (s, c) = theta.sin_cos();
            let y = op(offset + amplitude * s);
            a1 += y * s;
            b1 += y * c;
        }
        Complex64::new(a1, b1) * (2.0 / m as f64) / amplitude
    };
    let not_finite = || {
        Error::Numerics(format!(
            "equivalent gain: output not finite at amplitude {amplitude}"
        ))
    };
    let close = |a: Complex64, b: Complex64| {
        (a - b).norm() <= STEADY_TOLERANCE * a.norm().max(f64::MIN_POSITIVE)
    };
    let mut history = vec![run_period(op)];
    for _ in 1..MAX_PERIODS {
        let n = run_period(op);
        if !(n.re.is_finite() && n.im.is_finite()) {
            return Err(not_finite());
        }
        if close(n, history[history.len() - 1]) {
            return Ok(n);
        }
        history.push(n);
    }
    // A slow loop (a Bouc–Wen operator at a small amplitude: its state relaxes by a factor
    // ρ ≈ 0.99 per period) approaches its steady state geometrically, N_k = N* + C ρ^k. Keep
    // running, and accept Aitken's Δ² extrapolation N* ≈ N_k − (ΔN_k)²/Δ²N_k (Aitken 1926)
    // once two consecutive extrapolations agree to STEADY_TOLERANCE.
    let aitken = |h: &[Complex64]| -> Option<Complex64> {
        let [a, b, c] = [h[h.len() - 3], h[h.len() - 2], h[h.len() - 1]];
        let d2 = c - 2.0 * b + a;
        (d2.norm() > 0.0).then(|| c - (c - b) * (c - b) / d2)
    };
    let mut last = aitken(&history);
    for _ in MAX_PERIODS..MAX_SLOW_PERIODS {
        let n = run_period(op);
        if !(n.re.is_finite() && n.im.is_finite()) {
            return Err(not_finite());
        }
        if close(n, history[history.len() - 1]) {
            return Ok(n);
        }
        history.push(n);
        let now = aitken(&history);
        if let (Some(a), Some(b)) = (now, last) {
            if a.re.is_finite() && a.im.is_finite() && close(a, b) {
                return Ok(a);
            }
        }
        last = now;
    }
    Err(Error::Numerics(format!(
        "equivalent gain: no periodic steady state after {MAX_SLOW_PERIODS} periods at \
         amplitude {amplitude}"
    )))
}

/// Equivalent gain of `model` for `u = offset_v + A sin θ`, each `A` in `amplitudes_v`
/// (V, > 0), with or without inverse compensation. `model` is reset before each amplitude
/// (and left in the state of the last run). Errors on invalid amplitudes, a
/// non-invertible compensator, or no steady state.
pub fn equivalent_gain(
    model: &mut dyn Hysteresis,
    amplitudes_v: &[f64],
    offset_v: f64,
    compensation: Compensation,
) -> Result<EquivalentGain> {
    if amplitudes_v.is_empty() {
        return Err(invalid("amplitudes_v", "needs at least one amplitude"));
    }
    for (i, &a) in amplitudes_v.iter().enumerate() {
        crate::limits::nonzero_amplitude(
            &format!("amplitudes_v[{i}]"),
            crate::error::positive(&format!("amplitudes_v[{i}]"), a)?,
        )?;
    }
    finite("offset_v", offset_v)?;
    let a_min = amplitudes_v.iter().cloned().fold(f64::INFINITY, f64::min);

    let mut responses = Vec::with_capacity(amplitudes_v.len());
    let mut nominal = None;
    match compensation {
        Compensation::None => {
            for &a in amplitudes_v {
                model.reset();
                responses.push(first_harmonic(&mut |u| model.step(u), a, offset_v)?);
            }
        }
        Compensation::InversePi(pi) => {
            let mut own = pi.clone();
            own.reset();
            let g_n = first_harmonic(&mut |u| own.step(u), a_min, offset_v)?.norm();
            let mut inverse = pi.inverse()?;
            let (y_off, u_off) = (pi.parameters().output_offset, pi.parameters().input_offset);
            for &a in amplitudes_v {
                model.reset();
                inverse.reset();
                let mut chain = |u: f64| model.step(inverse.step(y_off + g_n * (u - u_off)));
                responses.push(first_harmonic(&mut chain, a, offset_v)?);
            }
            nominal = Some(g_n);
        }
    }
    let gain: Vec<f64> = responses.iter().map(|n| n.norm()).collect();
    let phase_lag_deg = responses.iter().map(|n| -n.arg().to_degrees()).collect();
    let g_max = gain.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let g_min = gain.iter().cloned().fold(f64::INFINITY, f64::min);
    if g_min.is_nan() || g_min <= 0.0 {
        return Err(Error::Model {
            block: "hysteresis".into(),
            reason: "equivalent gain is zero at some amplitude (output does not move); κ̄ undefined"
                .into(),
        });
    }
    Ok(EquivalentGain {
        amplitudes_v: amplitudes_v.to_vec(),
        gain_um_per_v: gain,
        phase_lag_deg,
        kappa_max: g_max / g_min,
        compensated: !matches!(compensation, Compensation::None),
        nominal_gain_um_per_v: nominal,
    })
}
