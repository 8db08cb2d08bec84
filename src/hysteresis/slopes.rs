//! Incremental-slope bounds of a hysteresis operator along symmetric loops
//! (docs/method.md §8, "Which κ interval").
//!
//! The first-harmonic gain of [`equivalent_gain`](super::equivalent_gain) averages the
//! operator over a whole loop. A loop in closed loop does not see that average: after a
//! reversal the stage moves with its *incremental* slope `dy/du`, which for a
//! Prandtl–Ishlinskii operator starts at the linear weight `w0` and climbs as plays
//! engage. The bounds of `dy/du` along the loop of each amplitude give a κ interval that
//! covers every motion inside that loop, not only its first harmonic:
//! `κ̄_slope = max_A slope_max(A) / min_A slope_min(A)`.
//!
//! The loop of amplitude `A` about `offset` is the periodic steady state of
//! `u = offset + A sin θ` (as for the first-harmonic gain): the branches between
//! `offset − A` and `offset + A`.
//!
//! - Prandtl–Ishlinskii ([`pi_slope_bounds`]): closed form. On a branch at input distance
//!   `d` from the last reversal, exactly the plays with `2 r_i < d` move, so
//!   `dy/du = w0 + Σ_{2r_i<d} w_i`; along a loop `d` covers `(0, 2A]`, so the slopes are
//!   the partial sums `w0, w0 + w1, …` of the plays with `r_i < A` (the weights of the
//!   active plays; Krasnosel'skii & Pokrovskii 1989, Masing's rule).
//! - Bouc–Wen ([`bouc_wen_slope_bounds`]): `dy/du = a − dz/du` with `dz/du` the model's
//!   right-hand side, evaluated at the states of a finely sampled simulated loop.
//! - Any operator ([`sampled_slope_bounds`]): difference quotients `Δy/Δu` along a finely
//!   sampled simulated loop (used for compensated chains, and as the second algorithm in
//!   the tests).

use serde::Serialize;

use super::bouc_wen::BoucWenModel;
use super::prandtl_ishlinskii::PiModel;
use super::Hysteresis;
use crate::error::{Error, Result};

/// Input samples per loop branch (half period) of the sampled bounds.
pub const SAMPLES_PER_BRANCH: usize = 4000;
/// Whole periods run before the loop that is measured (the Bouc–Wen loop converges to its
/// periodic state geometrically; a PI loop is periodic after the first half period).
const SETTLING_PERIODS: usize = 8;

/// Least and largest incremental slope `dy/du` along the loop of each amplitude, and the
/// κ they span.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SlopeBounds {
    /// Peak input amplitudes `A` of the symmetric loops (V).
    pub amplitudes_v: Vec<f64>,
    /// Least `dy/du` along each loop (output unit per V).
    pub slope_min_um_per_v: Vec<f64>,
    /// Largest `dy/du` along each loop (output unit per V).
    pub slope_max_um_per_v: Vec<f64>,
    /// `max_A slope_max / min_A slope_min`.
    pub kappa_max_slope: f64,
}

impl SlopeBounds {
    /// Gathers per-amplitude `(min, max)` pairs; errors when a least slope is not > 0
    /// (a falling or flat branch: no positive gain interval covers it) or not finite.
    pub fn from_pairs(amplitudes_v: &[f64], pairs: &[(f64, f64)]) -> Result<Self> {
        let lo: Vec<f64> = pairs.iter().map(|p| p.0).collect();
        let hi: Vec<f64> = pairs.iter().map(|p| p.1).collect();
        if let Some(i) = lo
            .iter()
            .zip(&hi)
            .position(|(a, b)| !(a.is_finite() && b.is_finite()) || *a <= 0.0)
        {
            return Err(Error::Model {
                block: "hysteresis".into(),
                reason: format!(
                    "the incremental slope along the loop of amplitude {} V is not positive \
                     (least dy/du = {:.4e}): no positive gain interval covers it",
                    amplitudes_v[i], lo[i]
                ),
            });
        }
        let s_min = lo.iter().cloned().fold(f64::INFINITY, f64::min);
        let s_max = hi.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        Ok(Self {
            amplitudes_v: amplitudes_v.to_vec(),
            slope_min_um_per_v: lo,
            slope_max_um_per_v: hi,
            kappa_max_slope: s_max / s_min,
        })
    }
}

/// Closed-form slope bounds of a PI operator along its loop of amplitude `amplitude_v`
/// (module doc): min and max of the partial sums `w0 + … + w_k` over the plays with
/// `r_k < A`. Independent of the offset.
pub fn pi_slope_bounds(model: &PiModel, amplitude_v: f64) -> (f64, f64) {
    let p = model.parameters();
    let slopes = model.loading_slopes();
    let active = p.thresholds.iter().filter(|&&r| r < amplitude_v).count();
    let used = &slopes[..=active];
    (
        used.iter().cloned().fold(f64::INFINITY, f64::min),
        used.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
    )
}

/// The input path of the sampled bounds: from `offset` up to `offset + A`, then
/// `SETTLING_PERIODS + 1` periods `+A → −A → +A` on `SAMPLES_PER_BRANCH` samples per
/// branch (a triangle wave: the same turning points, hence for a rate-independent
/// operator the same loop, as the sine). Returns the path and where the measured period
/// starts.
fn loop_path(amplitude_v: f64, offset_v: f64) -> (Vec<f64>, usize) {
    let m = SAMPLES_PER_BRANCH;
    let mut u = Vec::with_capacity(m / 2 + 2 * m * (SETTLING_PERIODS + 1));
    for k in 0..=m / 2 {
        u.push(offset_v + amplitude_v * (2.0 * k as f64 / m as f64));
    }
    let mut start = 0;
    for period in 0..=SETTLING_PERIODS {
        if period == SETTLING_PERIODS {
            start = u.len() - 1;
        }
        for k in 1..=m {
            u.push(offset_v + amplitude_v * (1.0 - 2.0 * k as f64 / m as f64));
        }
        for k in 1..=m {
            u.push(offset_v + amplitude_v * (-1.0 + 2.0 * k as f64 / m as f64));
        }
    }
    (u, start)
}

/// Slope bounds of any operator by difference quotients `Δy/Δu` along its sampled loop
/// of amplitude `amplitude_v` about `offset_v` (module doc); `op` is reset first. Each
/// quotient is the mean slope over one sample (`2A / SAMPLES_PER_BRANCH` of input), so a
/// slope that holds on a shorter stretch is averaged with its neighbours.
pub fn sampled_slope_bounds(
    op: &mut dyn Hysteresis,
    amplitude_v: f64,
    offset_v: f64,
) -> (f64, f64) {
    let (u, start) = loop_path(amplitude_v, offset_v);
    let y = op.simulate(&u);
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for k in start + 1..u.len() {
        let s = (y[k] - y[k - 1]) / (u[k] - u[k - 1]);
        lo = lo.min(s);
        hi = hi.max(s);
    }
    (lo, hi)
}

/// Slope bounds of a Bouc–Wen operator along its loop of amplitude `amplitude_v` about
/// `offset_v`: `dy/du = a − dz/du(z, sign du)` at every state of the sampled loop, on both
/// sides of each sample (module doc). `model` is reset first and left after the loop.
pub fn bouc_wen_slope_bounds(
    model: &mut BoucWenModel,
    amplitude_v: f64,
    offset_v: f64,
) -> (f64, f64) {
    let (u, start) = loop_path(amplitude_v, offset_v);
    model.reset();
    let a = model.parameters().linear_gain;
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for k in 0..u.len() {
        let before = model.hysteretic_state();
        model.step(u[k]);
        if k > start {
            let s = (u[k] - u[k - 1]).signum();
            for z in [before, model.hysteretic_state()] {
                let slope = a - bouc_wen_dz_du(model, z, s);
                lo = lo.min(slope);
                hi = hi.max(slope);
            }
        }
    }
    (lo, hi)
}

/// `dz/du` of the Bouc–Wen equation on a branch of direction `s = ±1` at state `z`:
/// `A − s·β·|z|^{n−1}·z − γ·|z|^n` (the model's right-hand side, [`super::bouc_wen`]).
pub fn bouc_wen_dz_du(model: &BoucWenModel, z: f64, s: f64) -> f64 {
    let p = model.parameters();
    let pow_nm1 = if p.exponent == 1.0 {
        1.0
    } else {
        z.abs().powf(p.exponent - 1.0)
    };
    p.hysteretic_gain - s * p.beta * pow_nm1 * z - p.gamma * pow_nm1 * z.abs()
}

/// Slope bounds of `model` along its loops of each amplitude in `amplitudes_v` (V, > 0)
/// about `offset_v`: closed form for PI, the model's right-hand side along the sampled
/// loop for Bouc–Wen (module doc). `model` is left reset.
///
/// # Errors
/// A least slope that is not positive ([`SlopeBounds::from_pairs`]).
pub fn model_slope_bounds(
    model: &mut super::commands::FittedModel,
    amplitudes_v: &[f64],
    offset_v: f64,
) -> Result<SlopeBounds> {
    use super::commands::FittedModel;
    let pairs: Vec<(f64, f64)> = amplitudes_v
        .iter()
        .map(|&a| match model {
            FittedModel::Pi(m) => pi_slope_bounds(m, a),
            FittedModel::BoucWen(m) => bouc_wen_slope_bounds(m, a, offset_v),
        })
        .collect();
    model.operator_mut().reset();
    SlopeBounds::from_pairs(amplitudes_v, &pairs)
}
