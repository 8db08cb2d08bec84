//! Time-domain performance metrics of a simulated trajectory (docs/method.md §7: overshoot, rise
//! time, IAE; the paper's Fig. 6). Signals are treated as the piecewise-linear
//! interpolant of their samples: level crossings are interpolated, not the nearest
//! sample, and integrals are exact for that interpolant.

use serde::Serialize;

use crate::error::{invalid, Error, Result};

use super::reference::Reference;
use super::{Outcome, Trajectory};

/// Metrics of one run. Step metrics (rise, overshoot, settling) are only given for a
/// [`Reference::Step`] and are relative to the step amplitude (the final value of a loop
/// with integral action); they are `None` when undefined (level never reached, not
/// settled by the end), and then absent from the JSON. Times in seconds, `iae` in (unit·s), `ise` in (unit²·s).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Metrics {
    /// 10 % → 90 % rise time.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rise_time_s: Option<f64>,
    /// `(max y − A)/|A| · 100` (can be negative for an overdamped response).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub overshoot_pct: Option<f64>,
    /// Last exit from the ±2 % band around `A`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub settling_time_s: Option<f64>,
    /// `∫|e| dt` over the window.
    pub iae: f64,
    /// `∫e² dt` over the window.
    pub ise: f64,
    /// Mean of `e` over the last 10 % of the window.
    pub steady_state_error: f64,
    /// `max |u|` over the whole run.
    pub peak_abs_u: f64,
    /// Number of resets over the whole run.
    pub resets: usize,
    /// The integration window `[t0, t1]` (s).
    pub window_s: (f64, f64),
}

impl Metrics {
    /// Metrics of `traj` driven by `reference`; `window_s` is the IAE/ISE window
    /// (default: the whole run). Fails for a diverged run or an empty/invalid window.
    pub fn of(
        traj: &Trajectory,
        reference: &Reference,
        window_s: Option<(f64, f64)>,
    ) -> Result<Metrics> {
        if let Outcome::Unstable { t_s } = traj.outcome {
            return Err(Error::Numerics(format!(
                "no metrics: the loop diverged at t = {t_s} s"
            )));
        }
        let (t, e) = (&traj.t_s, &traj.e);
        if t.len() < 2 {
            return Err(invalid("trajectory", "needs at least two samples"));
        }
        let (t0, t1) = window_s.unwrap_or((t[0], t[t.len() - 1]));
        if !(t0.is_finite() && t1.is_finite() && t0 < t1 && t0 >= t[0] && t1 <= t[t.len() - 1]) {
            return Err(invalid(
                "window_s",
                format!(
                    "[{t0}, {t1}] must be a non-empty interval inside the run [{}, {}]",
                    t[0],
                    t[t.len() - 1]
                ),
            ));
        }
        let (tw, ew) = clip(t, e, t0, t1);
        let (tl, el) = clip(t, e, t1 - 0.1 * (t1 - t0), t1);
        let step = match reference {
            Reference::Step { amplitude } if *amplitude != 0.0 => Some(*amplitude),
            _ => None,
        };
        let y = &traj.y;
        Ok(Metrics {
            rise_time_s: step.and_then(|a| rise_time(t, y, a)),
            overshoot_pct: step.and_then(|a| overshoot_pct(y, a)),
            settling_time_s: step.and_then(|a| settling_time(t, y, a, 0.02)),
            iae: iae(&tw, &ew),
            ise: ise(&tw, &ew),
            steady_state_error: integral(&tl, &el) / (tl[tl.len() - 1] - tl[0]),
            peak_abs_u: traj.u.iter().fold(0.0, |m: f64, u| m.max(u.abs())),
            resets: traj.reset_times_s.len(),
            window_s: (t0, t1),
        })
    }
}

/// The samples of `x(t)` inside `[t0, t1]`, with interpolated end points.
fn clip(t: &[f64], x: &[f64], t0: f64, t1: f64) -> (Vec<f64>, Vec<f64>) {
    let at = |tq: f64| {
        let i = t.partition_point(|&ti| ti <= tq).clamp(1, t.len() - 1) - 1;
        let w = (tq - t[i]) / (t[i + 1] - t[i]);
        x[i] + w * (x[i + 1] - x[i])
    };
    let (mut tc, mut xc) = (vec![t0], vec![at(t0)]);
    for i in 0..t.len() {
        if t[i] > t0 && t[i] < t1 {
            tc.push(t[i]);
            xc.push(x[i]);
        }
    }
    tc.push(t1);
    xc.push(at(t1));
    (tc, xc)
}

/// First time the linear interpolant of `y/target` reaches `level`, searching from `from`.
fn first_crossing(
    t: &[f64],
    y: &[f64],
    target: f64,
    level: f64,
    from: usize,
) -> Option<(f64, usize)> {
    for i in from.max(1)..t.len() {
        let (a, b) = (y[i - 1] / target, y[i] / target);
        if a < level && b >= level {
            return Some((t[i - 1] + (level - a) / (b - a) * (t[i] - t[i - 1]), i));
        }
    }
    None
}

/// 10–90 % rise time of `y` towards `target` (interpolated crossings).
pub fn rise_time(t: &[f64], y: &[f64], target: f64) -> Option<f64> {
    let (t10, i) = first_crossing(t, y, target, 0.1, 1)?;
    let (t90, _) = first_crossing(t, y, target, 0.9, i)?;
    Some(t90 - t10)
}

/// Percentage overshoot of `y` over `target`.
pub fn overshoot_pct(y: &[f64], target: f64) -> Option<f64> {
    let peak = y
        .iter()
        .map(|v| v / target)
        .fold(f64::NEG_INFINITY, f64::max);
    peak.is_finite().then_some((peak - 1.0) * 100.0)
}

/// Time of the last exit of `y` from the band `|y/target − 1| ≤ band` (interpolated);
/// `None` if `y` is outside the band at the end.
pub fn settling_time(t: &[f64], y: &[f64], target: f64, band: f64) -> Option<f64> {
    let dev = |i: usize| (y[i] / target - 1.0).abs();
    let last = t.len() - 1;
    if dev(last) > band {
        return None;
    }
    match (0..last).rev().find(|&i| dev(i) > band) {
        None => Some(t[0]),
        Some(i) => {
            let (a, b) = (y[i] / target - 1.0, y[i + 1] / target - 1.0);
            let edge = if a > 0.0 { band } else { -band };
            Some(t[i] + (edge - a) / (b - a) * (t[i + 1] - t[i]))
        }
    }
}

fn integral(t: &[f64], x: &[f64]) -> f64 {
    (1..t.len())
        .map(|i| 0.5 * (x[i] + x[i - 1]) * (t[i] - t[i - 1]))
        .sum()
}

/// `∫|x| dt` of the piecewise-linear interpolant (sign changes split exactly).
pub fn iae(t: &[f64], x: &[f64]) -> f64 {
    (1..t.len())
        .map(|i| {
            let (a, b, h) = (x[i - 1], x[i], t[i] - t[i - 1]);
            if a * b >= 0.0 {
                0.5 * (a.abs() + b.abs()) * h
            } else {
                0.5 * (a * a + b * b) / (a - b).abs() * h
            }
        })
        .sum()
}

/// `∫x² dt` of the piecewise-linear interpolant.
pub fn ise(t: &[f64], x: &[f64]) -> f64 {
    (1..t.len())
        .map(|i| {
            let (a, b) = (x[i - 1], x[i]);
            (a * a + a * b + b * b) / 3.0 * (t[i] - t[i - 1])
        })
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_order_step_metrics_match_closed_form() {
        // Reference: y = 1 − e^{−t/τ}: t10→90 = τ ln 9, 2 % settling = τ ln 50,
        // overshoot −100·e^{−20} % (the max is at the end); IAE of e = e^{−t/τ} over [0, ∞) ≈ τ, ISE = τ/2.
        let tau = 1e-3;
        let t: Vec<f64> = (0..=20000).map(|k| k as f64 * 1e-6).collect();
        let y: Vec<f64> = t.iter().map(|&t| 1.0 - (-t / tau).exp()).collect();
        let e: Vec<f64> = y.iter().map(|y| 1.0 - y).collect();
        assert!((rise_time(&t, &y, 1.0).unwrap() - tau * 9f64.ln()).abs() < 1e-9);
        assert!((settling_time(&t, &y, 1.0, 0.02).unwrap() - tau * 50f64.ln()).abs() < 1e-9);
        assert!((overshoot_pct(&y, 1.0).unwrap() + 100.0 * (-20.0f64).exp()).abs() < 1e-9);
        let tail = (-20.0f64).exp();
        assert!((iae(&t, &e) - tau * (1.0 - tail)).abs() < 1e-9);
        assert!((ise(&t, &e) - tau / 2.0 * (1.0 - tail * tail)).abs() < 1e-9);
    }

    #[test]
    fn iae_splits_sign_changes() {
        // Reference: ∫₀¹ |2t − 1| dt = 1/2 on a two-point grid (the crossing at 0.5).
        assert!((iae(&[0.0, 1.0], &[-1.0, 1.0]) - 0.5).abs() < 1e-15);
    }
}
