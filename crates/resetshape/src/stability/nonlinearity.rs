//! Nonlinearity and reliability metrics of the HOSIDF closed loop (docs/method.md §5), over
//! frequency.
//!
//! * `σ₂(ω) = 100 · sqrt(Σ_{n≥3} |𝒮n(ω)|²) / |𝒮1(ω)|` (%): how much the higher harmonics
//!   add to the first-order closed-loop error for `r = sin ωt`. This is the total
//!   harmonic distortion of the error (IEEE Std 1459-2010 §3.1.2.1 definition of THD)
//!   applied to the closed-loop higher-order sensitivities `𝒮n` of Saikumar, Heinen &
//!   HosseinNia (2021) / the paper's eq. (17b). Where `σ₂` is small, `𝒮1` alone predicts the
//!   steady-state error; where it is large it does not (checked against simulation in
//!   `tests/it/stability_summary.rs`). Truncation: well below the bandwidth `|𝒮n|` grows
//!   with `n` until `nω` nears the cross-over (the base-linear `S(jnω)` rises), so σ₂
//!   depends on [`HarmonicSettings::max_harmonic`] there (paper CgLp at 10 Hz: 0.094 % with
//!   9, 0.148 % with 21, 0.220 % with 61 harmonics); near its maximum below `fc` it does
//!   not (8.03 / 8.04 / 8.04 % at 200 Hz).
//! * Reset-timing reliability: the HOSIDF closed loop assumes the reset input `v` crosses
//!   zero where its first harmonic does. From the harmonics `v_n = pre(jnω)·𝒮n(ω)` the
//!   periodic signal `v(θ) = Σ_n |v_n| sin(nθ + ∠v_n)` is rebuilt over one period
//!   (`θ = ωt`); each zero crossing of the first harmonic (`θ_k = −∠v_1 + kπ`) is matched
//!   with the nearest zero crossing of `v` and the shift is reported in degrees of the
//!   fundamental. A large shift, or more than two crossings per period, means the
//!   HOSIDF prediction is not self-consistent at that frequency.

use std::f64::consts::PI;

use num_complex::Complex64;
use serde::Serialize;

use crate::closed_loop::block::Chain;
use crate::closed_loop::pseudo_sensitivity::{closed_loop, ClosedLoopPoint, HarmonicSettings};
use crate::error::Result;
use crate::lti::frequency::{hz, FrequencyGrid};
use crate::reset::hosidf::Workspace;

/// Metrics at one frequency.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NonlinearityPoint {
    pub f_hz: f64,
    /// `σ₂` in percent.
    pub sigma2_pct: f64,
    /// Largest `|shift|` between the zero crossings of `v` and of its first harmonic,
    /// degrees of the fundamental period; `None` for a linear loop.
    pub reset_shift_deg: Option<f64>,
    /// Zero crossings of the rebuilt `v` per period (2 expected).
    pub crossings_per_period: usize,
}

/// `σ₂` (%) of a closed-loop point (module doc); 0 for a linear loop.
pub fn sigma2_pct(point: &ClosedLoopPoint) -> f64 {
    let s1 = point.s_odd[0].norm();
    let hi: f64 = point.s_odd[1..].iter().map(|s| s.norm_sqr()).sum();
    100.0 * hi.sqrt() / s1
}

/// `Im Σ c_i e^{j n_i θ}` with `c_i` the phasors of the odd harmonics `n_i = 2i + 1`;
/// `e^{j n_i θ}` by the recurrence `e^{j(n+2)θ} = e^{jnθ}·e^{j2θ}` (one sine and cosine per
/// call instead of one per harmonic).
fn odd_signal(c: &[Complex64], theta: f64) -> f64 {
    let z = Complex64::from_polar(1.0, theta);
    let z2 = z * z;
    let mut w = z;
    let mut sum = 0.0;
    for ci in c {
        sum += (ci * w).im;
        w *= z2;
    }
    sum
}

/// Zero crossings (radians in `[0, 2π)`) of the periodic odd-harmonic signal with phasors
/// `c`, located on `samples` points per period and refined by bisection to
/// [`CROSSING_TOL`]. Odd harmonics make the signal half-wave antisymmetric,
/// `v(θ + π) = −v(θ)`, so the scan covers `[0, π)` and the crossings in `[π, 2π)` are those
/// plus π. The scan rotates each harmonic's phasor by `e^{j n_i h}` per sample (no
/// trigonometric call per sample; the drift over a half period is ~1e-13, far below the
/// bisection, which evaluates [`odd_signal`] directly).
pub fn zero_crossings(c: &[Complex64], samples: usize) -> Vec<f64> {
    let half = (samples / 2).max(1);
    let h = PI / half as f64;
    let step: Vec<Complex64> = (0..c.len())
        .map(|i| Complex64::from_polar(1.0, (2 * i + 1) as f64 * h))
        .collect();
    let mut phasor: Vec<Complex64> = c.to_vec();
    let mut first = Vec::new();
    let mut prev = odd_signal(c, 0.0);
    for i in 1..=half {
        let t1 = i as f64 * h;
        let mut cur = 0.0;
        for (p, r) in phasor.iter_mut().zip(&step) {
            *p *= r;
            cur += p.im;
        }
        if prev == 0.0 {
            first.push((i - 1) as f64 * h);
        } else if prev.signum() != cur.signum() && cur != 0.0 {
            // (a zero exactly at θ = π is that of θ = 0 again and is not counted here)
            let (mut lo, mut hi) = (t1 - h, t1);
            while hi - lo > CROSSING_TOL {
                let mid = 0.5 * (lo + hi);
                if odd_signal(c, mid).signum() == prev.signum() {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            first.push(0.5 * (lo + hi));
        }
        prev = cur;
    }
    let mut out = first.clone();
    out.extend(first.iter().map(|z| (z + PI) % (2.0 * PI)));
    out
}

/// Bisection width (rad) of the zero crossings of [`zero_crossings`].
pub const CROSSING_TOL: f64 = 1e-13;

/// Largest shift (degrees) between the first harmonic's zero crossings and the nearest
/// crossings of the full signal, and the number of crossings per period.
pub fn reset_shift_deg(v: &[Complex64]) -> (f64, usize) {
    let zc = zero_crossings(v, 2048);
    if zc.is_empty() {
        return (f64::INFINITY, 0);
    }
    let wrap = |d: f64| d - (d / (2.0 * PI)).round() * 2.0 * PI;
    let mut worst: f64 = 0.0;
    for k in 0..2 {
        let t1 = -v[0].arg() + k as f64 * PI;
        let d = zc
            .iter()
            .map(|&z| wrap(z - t1).abs())
            .fold(f64::INFINITY, f64::min);
        worst = worst.max(d);
    }
    (worst.to_degrees(), zc.len())
}

/// Metrics at every frequency of `grid` for the loop `k·chain` (chain = controller then
/// plant, holding at most one reset element; `k = KP·κ`).
pub fn nonlinearity(
    chain: &Chain,
    k: f64,
    grid: &FrequencyGrid,
    settings: &HarmonicSettings,
) -> Result<Vec<NonlinearityPoint>> {
    nonlinearity_with(chain, k, grid, settings, true)
}

/// [`nonlinearity`], with the reset shift and the crossings per period only when
/// `reset_shift` (else `reset_shift_deg` is `None` and `crossings_per_period` 0). The
/// frequencies are evaluated in parallel, each on its own (a workspace per thread): the
/// same numbers as one after the other.
///
/// # Errors
/// As [`nonlinearity`].
pub fn nonlinearity_with(
    chain: &Chain,
    k: f64,
    grid: &FrequencyGrid,
    settings: &HarmonicSettings,
    reset_shift: bool,
) -> Result<Vec<NonlinearityPoint>> {
    use rayon::prelude::*;
    let split = chain.split_at_reset()?;
    grid.omega()
        .par_iter()
        .map_init(Workspace::default, |ws, &w| {
            let p = closed_loop(chain, k, w, settings, ws)?;
            let (shift, crossings) = match &split {
                Some(_) if !reset_shift => (None, 0),
                Some((pre, _, _)) => {
                    let v: Vec<Complex64> = p
                        .s_odd
                        .iter()
                        .enumerate()
                        .map(|(i, s)| pre.response((2 * i + 1) as f64 * w) * s)
                        .collect();
                    let (s, c) = reset_shift_deg(&v);
                    (Some(s), c)
                }
                None => (None, 2),
            };
            Ok(NonlinearityPoint {
                f_hz: hz(w),
                sigma2_pct: sigma2_pct(&p),
                reset_shift_deg: shift,
                crossings_per_period: crossings,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pure_sine_has_no_shift() {
        // Reference: sin(θ + φ) crosses zero exactly at −φ + kπ.
        let (s, n) = reset_shift_deg(&[Complex64::from_polar(2.0, 0.7)]);
        assert!(s < 1e-9 && n == 2, "{s} {n}");
    }

    #[test]
    fn third_harmonic_shift_closed_form() {
        // Reference: closed form. v = sin θ + a sin(3θ + φ₃) near θ = 0: to first order
        // in a, the crossing moves by δ = −a sin φ₃ /(1 + 3a cos φ₃); solved exactly here by
        // Newton on the scalar equation as an independent check of the bisection.
        let (a, p3) = (0.2f64, 1.0f64);
        let f = |t: f64| t.sin() + a * (3.0 * t + p3).sin();
        let df = |t: f64| t.cos() + 3.0 * a * (3.0 * t + p3).cos();
        let mut t: f64 = 0.0;
        for _ in 0..50 {
            t -= f(t) / df(t);
        }
        // the crossing near π moves by the same amount (odd-harmonic half-wave symmetry)
        let (s, n) = reset_shift_deg(&[Complex64::new(1.0, 0.0), Complex64::from_polar(a, p3)]);
        assert_eq!(n, 2);
        assert!(
            (s - t.abs().to_degrees()).abs() < 1e-8,
            "{s} vs {}",
            t.to_degrees()
        );
    }

    #[test]
    fn extra_crossings_are_counted() {
        // Reference: sin 3θ = 3 sin θ − 4 sin³θ, so sin θ + a sin 3θ = sin θ (1 + 3a −
        // 4a sin²θ): 2 crossings for a = 0.5 (factor ≥ 0.5), 6 for a = 2 (sin²θ = 7/8).
        assert_eq!(
            zero_crossings(&[Complex64::new(1.0, 0.0), Complex64::new(0.5, 0.0)], 4096).len(),
            2
        );
        assert_eq!(
            zero_crossings(&[Complex64::new(1.0, 0.0), Complex64::new(2.0, 0.0)], 4096).len(),
            6
        );
    }

    #[test]
    fn sigma2_of_known_harmonics() {
        // Reference: definition, |𝒮1| = 2, |𝒮3| = 0.3, |𝒮5| = 0.4 ⇒ 100·0.5/2 = 25 %.
        let p = ClosedLoopPoint {
            omega: 1.0,
            l1: Complex64::new(0.0, 0.0),
            s1: Complex64::new(2.0, 0.0),
            t1: Complex64::new(0.0, 0.0),
            s_odd: vec![
                Complex64::new(2.0, 0.0),
                Complex64::new(0.0, 0.3),
                Complex64::new(-0.4, 0.0),
            ],
            sinf_abs: 0.0,
            tinf_abs: 0.0,
            harmonics_used: 5,
        };
        assert!((sigma2_pct(&p) - 25.0).abs() < 1e-12);
    }
}
