//! Steady-state harmonics of periodic responses, for comparison with the SIDF / HOSIDF
//! predictions of docs/method.md §5 (for `r = a sin ωt` the first harmonic of `e` is `𝒮1(jω)·a`).
//!
//! Phasor convention (the describing-function one): `x(t) ≈ Σₙ |Xₙ| sin(nωt + ∠Xₙ)`, i.e.
//! `Xₙ = (2j/T_w) ∫ x(t) e^{−jnωt} dt` over a window `T_w` of an integer number of
//! periods ending at the last sample. The integral is exact for the piecewise-linear
//! interpolant of the samples, so the window need not align with the sampling grid.
//! A continuous signal (e, y with a strictly proper plant) is resolved to O(dt²); a signal
//! that jumps at resets (the reset element's output, u with direct feedthrough) to O(dt),
//! the jump being smeared over one sample interval.

use num_complex::Complex64;
use serde::Serialize;

use crate::error::{invalid, positive, Result};
use crate::lti::frequency::rad_s;

use super::Trajectory;

/// One harmonic, `amplitude · sin(n ω t + phase)`; phase in degrees.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Harmonic {
    pub n: usize,
    pub amplitude: f64,
    pub phase_deg: f64,
}

impl Harmonic {
    /// The phasor `amplitude · e^{j phase}`.
    pub fn phasor(&self) -> Complex64 {
        Complex64::from_polar(self.amplitude, self.phase_deg.to_radians())
    }
}

/// Harmonics 1…N of the error and the output of a run with a sine reference at `f_hz`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SteadyStateHarmonics {
    pub f_hz: f64,
    pub periods: usize,
    pub e: Vec<Harmonic>,
    pub y: Vec<Harmonic>,
}

impl SteadyStateHarmonics {
    /// Harmonics of `traj.e` and `traj.y` over the last `periods` periods of `f_hz`.
    pub fn of(traj: &Trajectory, f_hz: f64, n_harmonics: usize, periods: usize) -> Result<Self> {
        let pack = |x: &[f64]| -> Result<Vec<Harmonic>> {
            Ok(harmonics(&traj.t_s, x, f_hz, n_harmonics, periods)?
                .iter()
                .enumerate()
                .map(|(i, z)| Harmonic {
                    n: i + 1,
                    amplitude: z.norm(),
                    phase_deg: z.arg().to_degrees(),
                })
                .collect())
        };
        Ok(Self {
            f_hz,
            periods,
            e: pack(&traj.e)?,
            y: pack(&traj.y)?,
        })
    }
}

/// Phasors `X₁ … X_N` of `x(t)` at `n · f_hz` (module doc) over the last `periods`
/// periods of the record `(t, x)`; `t` increasing (s).
pub fn harmonics(
    t: &[f64],
    x: &[f64],
    f_hz: f64,
    n_harmonics: usize,
    periods: usize,
) -> Result<Vec<Complex64>> {
    positive("f_hz", f_hz)?;
    if periods == 0 || n_harmonics == 0 {
        return Err(invalid("periods / n_harmonics", "must be at least 1"));
    }
    if t.len() < 2 || t.len() != x.len() {
        return Err(invalid(
            "trajectory",
            "needs at least two samples of t and x",
        ));
    }
    let t_end = t[t.len() - 1];
    let tw = periods as f64 / f_hz;
    let t0 = t_end - tw;
    if t0 < t[0] {
        return Err(invalid(
            "periods",
            format!(
                "{periods} periods of {f_hz} Hz ({tw} s) exceed the record length {} s",
                t_end - t[0]
            ),
        ));
    }
    // Samples of the window, the first one interpolated at t0.
    let i0 = t.partition_point(|&ti| ti <= t0).clamp(1, t.len() - 1) - 1;
    let w = (t0 - t[i0]) / (t[i0 + 1] - t[i0]);
    let mut ts = vec![t0];
    let mut xs = vec![x[i0] + w * (x[i0 + 1] - x[i0])];
    for i in i0 + 1..t.len() {
        if t[i] > t0 {
            ts.push(t[i]);
            xs.push(x[i]);
        }
    }
    let j = Complex64::new(0.0, 1.0);
    Ok((1..=n_harmonics)
        .map(|n| {
            let om = rad_s(f_hz) * n as f64;
            let ex = |t: f64| Complex64::from_polar(1.0, -om * t);
            // ∫ f e^{−jΩt} for linear f: j[f E]/Ω + Σ slope_i (E_{i+1} − E_i)/Ω².
            let last = ts.len() - 1;
            let mut acc = j * (xs[last] * ex(ts[last]) - xs[0] * ex(ts[0])) / om;
            for i in 0..last {
                let s = (xs[i + 1] - xs[i]) / (ts[i + 1] - ts[i]);
                acc += s * (ex(ts[i + 1]) - ex(ts[i])) / (om * om);
            }
            2.0 * j * acc / tw
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_known_harmonics() {
        // Reference: x = 2 sin(ωt + 0.3) + 0.5 sin(3ωt − 1), sampled off-grid.
        let f = 123.0;
        let w = 2.0 * std::f64::consts::PI * f;
        let t: Vec<f64> = (0..=33333).map(|k| k as f64 * 0.7e-6).collect();
        let x: Vec<f64> = t
            .iter()
            .map(|&t| 2.0 * (w * t + 0.3).sin() + 0.5 * (3.0 * w * t - 1.0).sin())
            .collect();
        let h = harmonics(&t, &x, f, 3, 2).unwrap();
        assert!((h[0] - Complex64::from_polar(2.0, 0.3)).norm() < 1e-5);
        assert!(h[1].norm() < 1e-5);
        assert!((h[2] - Complex64::from_polar(0.5, -1.0)).norm() < 1e-5);
    }
}
