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
use super::operator::Hysteresis;
use super::prandtl_ishlinskii::PiModel;
use crate::error::{invalid, Error, Result};
use crate::limits::MAX_KAPPA;

/// Input samples per loop branch (half period) of the sampled bounds.
pub const SAMPLES_PER_BRANCH: usize = 4000;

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
    /// (a falling or flat branch: no positive gain interval covers it) or not finite, or
    /// when the κ they span exceeds [`MAX_KAPPA`] (a nearly flat branch).
    pub fn from_pairs(amplitudes_v: &[f64], pairs: &[(f64, f64)]) -> Result<Self> {
        if pairs.is_empty() || pairs.len() != amplitudes_v.len() {
            return Err(invalid(
                "amplitudes_v",
                "one (min, max) pair per amplitude, at least one",
            ));
        }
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
        let (i_min, s_min) = extreme(&lo, |a, b| a < b);
        let (i_max, s_max) = extreme(&hi, |a, b| a > b);
        let kappa = s_max / s_min;
        if kappa > MAX_KAPPA {
            return Err(Error::Model {
                block: "hysteresis".into(),
                reason: format!(
                    "the incremental slopes along the loops span κ = {kappa:.4e} (largest dy/du \
                     {s_max:.4e} at {} V, least {s_min:.4e} at {} V), beyond κ's limit of \
                     {MAX_KAPPA}: a branch of the model is nearly flat, and no robust design \
                     covers such an interval",
                    amplitudes_v[i_max], amplitudes_v[i_min]
                ),
            });
        }
        Ok(Self {
            amplitudes_v: amplitudes_v.to_vec(),
            slope_min_um_per_v: lo,
            slope_max_um_per_v: hi,
            kappa_max_slope: kappa,
        })
    }
}

/// The index and value of the first element of `v` that no other beats (`better(a, b)`:
/// `a` beats `b`).
fn extreme(v: &[f64], better: impl Fn(f64, f64) -> bool) -> (usize, f64) {
    v.iter().enumerate().fold(
        (0, v[0]),
        |m, (i, &x)| if better(x, m.1) { (i, x) } else { m },
    )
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

/// Change of the slope bounds from one period to the next, relative to the larger of
/// them, accepted as the periodic state. (The state itself may still drift: a small
/// Bouc–Wen loop's centre relaxes by `e^{−2(β−γ)A}` a branch, but the slopes it changes
/// move by `(β+γ)` times that drift, far below the bounds.)
const STEADY_TOLERANCE: f64 = 1e-10;
/// Periods run at most while waiting for the periodic state.
pub const MAX_PERIODS: usize = 1000;

/// The inputs of one period `+A → −A → +A` of the loop (a triangle wave on
/// `SAMPLES_PER_BRANCH` samples a branch: the same turning points, hence for a
/// rate-independent operator the same loop, as the sine), without its first sample `+A`.
fn period_inputs(amplitude_v: f64, offset_v: f64) -> impl Iterator<Item = f64> {
    let m = SAMPLES_PER_BRANCH;
    let down = (1..=m).map(move |k| offset_v + amplitude_v * (1.0 - 2.0 * k as f64 / m as f64));
    let up = (1..=m).map(move |k| offset_v + amplitude_v * (-1.0 + 2.0 * k as f64 / m as f64));
    down.chain(up)
}

/// Runs `step` (an operator from its reset state) from `offset` up to `offset + A`, then
/// whole periods; on each, `slopes(u_prev, u, y_prev, y)` after every step gives the least
/// and largest slope it sees at that sample. Returns the bounds of the first period whose
/// bounds differ from the previous period's by at most `STEADY_TOLERANCE`.
///
/// # Errors
/// No periodic state within `MAX_PERIODS` periods.
fn steady_loop(
    step: &mut dyn FnMut(f64) -> f64,
    amplitude_v: f64,
    offset_v: f64,
    slopes: &mut dyn FnMut(f64, f64, f64, f64) -> (f64, f64),
) -> Result<(f64, f64)> {
    let m = SAMPLES_PER_BRANCH;
    let mut top = 0.0;
    for k in 0..=m / 2 {
        top = step(offset_v + amplitude_v * (2.0 * k as f64 / m as f64));
    }
    let mut previous: Option<(f64, f64)> = None;
    for _ in 0..MAX_PERIODS {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        let (mut u_prev, mut y_prev) = (offset_v + amplitude_v, top);
        for u in period_inputs(amplitude_v, offset_v) {
            let y = step(u);
            let (a, b) = slopes(u_prev, u, y_prev, y);
            lo = lo.min(a);
            hi = hi.max(b);
            (u_prev, y_prev) = (u, y);
        }
        top = y_prev;
        if !(lo.is_finite() && hi.is_finite()) {
            return Err(Error::Numerics(format!(
                "slope bounds: not finite along the loop of amplitude {amplitude_v} V"
            )));
        }
        if let Some((lo0, hi0)) = previous {
            let scale = lo.abs().max(hi.abs()).max(f64::MIN_POSITIVE);
            if (lo - lo0).abs() <= STEADY_TOLERANCE * scale
                && (hi - hi0).abs() <= STEADY_TOLERANCE * scale
            {
                return Ok((lo, hi));
            }
        }
        previous = Some((lo, hi));
    }
    Err(Error::Numerics(format!(
        "slope bounds: no periodic loop after {MAX_PERIODS} periods at amplitude {amplitude_v} V"
    )))
}

/// Slope bounds of any operator by difference quotients `Δy/Δu` along its sampled loop
/// of amplitude `amplitude_v` about `offset_v`, in periodic state (module doc); `op` is
/// reset first. Each quotient is the mean slope over one sample (`2A /
/// SAMPLES_PER_BRANCH` of input), so a slope that holds on a shorter stretch is averaged
/// with its neighbours.
///
/// # Errors
/// No periodic state within a bounded number of periods.
pub fn sampled_slope_bounds(
    op: &mut dyn Hysteresis,
    amplitude_v: f64,
    offset_v: f64,
) -> Result<(f64, f64)> {
    op.reset();
    steady_loop(
        &mut |u| op.step(u),
        amplitude_v,
        offset_v,
        &mut |u0, u1, y0, y1| {
            let q = (y1 - y0) / (u1 - u0);
            (q, q)
        },
    )
}

/// Slope bounds of a Bouc–Wen operator along its loop of amplitude `amplitude_v` about
/// `offset_v`, in periodic state: `dy/du = a − dz/du(z, sign du)` at every state of the
/// sampled loop, on both sides of each sample (module doc). `model` is reset first.
///
/// # Errors
/// No periodic state within a bounded number of periods.
pub fn bouc_wen_slope_bounds(
    model: &mut BoucWenModel,
    amplitude_v: f64,
    offset_v: f64,
) -> Result<(f64, f64)> {
    model.reset();
    let a = model.parameters().linear_gain;
    let probe = model.clone();
    // the states before and after the last step, for the slopes
    let states = std::cell::Cell::new((0.0, 0.0));
    steady_loop(
        &mut |u| {
            let before = model.hysteretic_state();
            let y = model.step(u);
            states.set((before, model.hysteretic_state()));
            y
        },
        amplitude_v,
        offset_v,
        &mut |u0, u1, _, _| {
            let s = (u1 - u0).signum();
            let (z0, z1) = states.get();
            let a0 = a - bouc_wen_dz_du(&probe, z0, s);
            let a1 = a - bouc_wen_dz_du(&probe, z1, s);
            (a0.min(a1), a0.max(a1))
        },
    )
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
    model: &mut super::model::FittedModel,
    amplitudes_v: &[f64],
    offset_v: f64,
) -> Result<SlopeBounds> {
    use super::model::FittedModel;
    let pairs: Vec<(f64, f64)> = amplitudes_v
        .iter()
        .map(|&a| match model {
            FittedModel::Pi(m) => Ok(pi_slope_bounds(m, a)),
            FittedModel::BoucWen(m) => bouc_wen_slope_bounds(m, a, offset_v),
        })
        .collect::<Result<_>>()?;
    model.operator_mut().reset();
    SlopeBounds::from_pairs(amplitudes_v, &pairs)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kappa_is_the_largest_slope_over_the_least_and_bounded() {
        // Reference: the ratio by hand (largest max 3 at 2 V, least min 0.5 at 2 V).
        let b = SlopeBounds::from_pairs(&[1.0, 2.0], &[(1.0, 2.0), (0.5, 3.0)]).unwrap();
        assert_eq!(b.kappa_max_slope, 6.0);
        // At the limit of κ (limits::MAX_KAPPA) accepted, beyond it refused with the
        // slopes and amplitudes that decided it.
        let at = SlopeBounds::from_pairs(&[1.0], &[(1e-3, 1.0)]).unwrap();
        assert_eq!(at.kappa_max_slope, MAX_KAPPA);
        let e = SlopeBounds::from_pairs(&[1.0, 5.0], &[(1.0, 2.0), (1e-4, 1.0)])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("span κ = 2.0000e4 (largest dy/du 2.0000e0 at 1 V, least 1.0000e-4 at 5 V)"),
            "{e}"
        );
        assert!(SlopeBounds::from_pairs(&[], &[]).is_err());
        assert!(SlopeBounds::from_pairs(&[1.0], &[(0.0, 1.0)]).is_err());
    }
}
