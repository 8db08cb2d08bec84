//! Gain cross-overs and phase margins of a loop (docs/method.md §2; issue
//! "Margins and cross-overs").
//!
//! Method: the loop is sampled on a log-spaced grid; the phase is unwrapped along the grid
//! and anchored on the continuous low-frequency branch of its blocks; every sign change of
//! `ln|k·L|` between grid points brackets a cross-over, which is refined by Brent's method
//! in `ln ω` to [`ROOT_TOL`](crate::numerics::root_finding::ROOT_TOL). The phase at a refined point
//! is the principal value shifted to the branch of the interpolated grid phase.
//!
//! A chain with a time delay `τ` ([`Chain::delay_s`]) is unwrapped without it and `−ωτ`
//! added exactly: the delay turns the phase by `τ·Δω` between grid points, more than a
//! half turn at high frequency, which no unwrapping of samples can follow.

use num_complex::Complex64;
use serde::Serialize;

use crate::closed_loop::block::Chain;
use crate::error::{Error, Result};
use crate::lti::frequency::{hz, FrequencyGrid};
use crate::lti::frf::unwrap_near;
use crate::numerics::extremum::brent_max;
use crate::numerics::root_finding::{brent, brent_from};

/// `arg(v·e^{jωτ})`: the phase of a response `v` at `omega` without the delay `tau` (s).
fn delay_free_arg(v: Complex64, omega: f64, tau: f64) -> f64 {
    if tau == 0.0 {
        v.arg()
    } else {
        (v * Complex64::from_polar(1.0, omega * tau)).arg()
    }
}

/// A chain evaluated on a grid, with the phase unwrapped (rad).
#[derive(Debug, Clone)]
pub struct SampledResponse {
    pub omega: Vec<f64>,
    pub ln_mag: Vec<f64>,
    pub phase: Vec<f64>,
    runs: Vec<(usize, usize)>,
}

fn monotone_runs(y: &[f64]) -> Vec<(usize, usize)> {
    let mut runs = Vec::new();
    let mut start = 0;
    let mut dir = 0.0f64;
    for i in 1..y.len() {
        let d = (y[i] - y[i - 1]).signum();
        if y[i] == y[i - 1] {
            continue;
        }
        if dir != 0.0 && d != dir {
            runs.push((start, i - 1));
            start = i - 1;
        }
        dir = d;
    }
    runs.push((start, y.len() - 1));
    runs
}

impl SampledResponse {
    /// Evaluates `chain` on `grid`. Fails outside measured data ranges or where the
    /// response is not finite and non-zero (a pole or zero on the imaginary axis).
    pub fn new(chain: &Chain, grid: &FrequencyGrid) -> Result<Self> {
        Self::from_values(chain, grid, Self::values(chain, grid)?)
    }

    /// `chain`'s response on `grid`, as [`Self::new`] evaluates it (a caller that
    /// multiplies chains keeps the factors' samples: [`Self::from_values`]).
    ///
    /// # Errors
    /// As [`Self::new`]: outside measured data ranges, a block that fails to evaluate.
    pub fn values(chain: &Chain, grid: &FrequencyGrid) -> Result<Vec<Complex64>> {
        let w = &grid.omega();
        chain.check_range(w[0], w[w.len() - 1])?;
        // The frequencies in parallel (the designer redraws on every change); the first
        // failing one in grid order is reported, as by a serial loop.
        use rayon::prelude::*;
        w.par_iter()
            .map(|&w| chain.try_response(w))
            .collect::<Vec<Result<Complex64>>>()
            .into_iter()
            .collect()
    }

    /// As [`Self::new`] with the chain's values on the grid already computed (a tuner
    /// multiplies cached samples of the fixed blocks by those of the tuned ones).
    pub fn from_values(chain: &Chain, grid: &FrequencyGrid, value: Vec<Complex64>) -> Result<Self> {
        let w = &grid.omega();
        // Each |L| once (a hypot per point: this runs on every grid of every design).
        let norm: Vec<f64> = value.iter().map(|v| v.norm()).collect();
        if let Some(i) = norm.iter().position(|m| !(m.is_finite() && *m > 0.0)) {
            let ok = |v: Complex64| v.norm().is_finite() && v.norm() > 0.0;
            let culprit =
                chain
                    .blocks
                    .iter()
                    .find(|b| !ok(b.response(w[i])))
                    .map_or(String::new(), |b| {
                        format!(
                            ": block `{}` evaluates to {} (its coefficients over- or underflow, \
                         or it has a pole or zero on the imaginary axis)",
                            b.name(),
                            b.response(w[i])
                        )
                    });
            return Err(Error::Numerics(format!(
                "loop response is {} at {:.6} Hz{}",
                value[i],
                hz(w[i]),
                if culprit.is_empty() {
                    " (a pole or zero on the imaginary axis, or the product of the blocks \
                     over- or underflows)"
                        .to_string()
                } else {
                    culprit
                }
            )));
        }
        let tau = chain.delay_s();
        let mut phase = Vec::with_capacity(w.len());
        let mut prev = chain.continuous_phase(w[0]) + w[0] * tau;
        for (v, &w) in value.iter().zip(w.iter()) {
            let p = unwrap_near(delay_free_arg(*v, w, tau), prev);
            phase.push(p - w * tau);
            prev = p;
        }
        let ln_mag: Vec<f64> = norm.iter().map(|m| m.ln()).collect();
        let runs = monotone_runs(&ln_mag);
        Ok(Self {
            omega: w.to_vec(),
            ln_mag,
            phase,
            runs,
        })
    }

    /// As [`Self::from_values`] from `ln|L|` and the unwrapped phase (rad) on `grid`,
    /// already computed (a tuner adds the logarithm and phase of the tuned blocks to cached
    /// ones of the fixed blocks: no complex product, norm or unwrapping per point).
    ///
    /// # Errors
    /// A length mismatch or a value that is not finite.
    pub fn from_log_polar(grid: &FrequencyGrid, ln_mag: Vec<f64>, phase: Vec<f64>) -> Result<Self> {
        let n = grid.omega().len();
        if ln_mag.len() != n || phase.len() != n {
            return Err(Error::Numerics(format!(
                "sampled response: {} magnitudes and {} phases for {n} frequencies",
                ln_mag.len(),
                phase.len()
            )));
        }
        if let Some(i) = (0..n).find(|&i| !(ln_mag[i].is_finite() && phase[i].is_finite())) {
            return Err(Error::Numerics(format!(
                "loop response is not finite at {:.6} Hz",
                hz(grid.omega()[i])
            )));
        }
        let runs = monotone_runs(&ln_mag);
        Ok(Self {
            omega: grid.omega().to_vec(),
            ln_mag,
            phase,
            runs,
        })
    }

    /// Index `i` with `omega[i] ≤ ω ≤ omega[i+1]`.
    fn segment(&self, omega: f64) -> usize {
        let k = self.omega.partition_point(|&w| w <= omega);
        k.saturating_sub(1).min(self.omega.len() - 2)
    }

    /// Unwrapped phase (rad) at any `omega` in the grid range: the exact principal value
    /// of `chain` placed on the branch of the log-interpolated grid phase.
    pub fn phase_at(&self, chain: &Chain, omega: f64) -> f64 {
        let i = self.segment(omega);
        let (u0, u1) = (self.omega[i].ln(), self.omega[i + 1].ln());
        let t = ((omega.ln() - u0) / (u1 - u0)).clamp(0.0, 1.0);
        let tau = chain.delay_s();
        let (p0, p1) = (
            self.phase[i] + self.omega[i] * tau,
            self.phase[i + 1] + self.omega[i + 1] * tau,
        );
        let guess = p0 + t * (p1 - p0);
        unwrap_near(delay_free_arg(chain.response(omega), omega, tau), guess) - omega * tau
    }

    /// Every ω where `gain·|L(jω)| = 1`, bracketed on the grid and refined.
    ///
    /// The grid is split once into runs where `ln|L|` is monotone ([`Self::monotone_runs`]);
    /// each run holds at most one bracket, found by bisection on the grid, so a cross-over
    /// search costs O(runs · log N) instead of a scan of the grid.
    pub fn gain_crossovers(&self, chain: &Chain, gain: f64) -> Result<Vec<Crossover>> {
        let lg = gain.ln();
        let g = |u: f64| chain.response(u.exp()).norm().ln() + lg;
        let mut out = Vec::new();
        for &(s, e) in &self.runs {
            let (a, b) = (self.ln_mag[s] + lg, self.ln_mag[e] + lg);
            // A root on a run's first point belongs to that run; on its last, to the next
            // run (or to this one when it is the last run).
            let last_run = e == self.omega.len() - 1;
            let brackets = a == 0.0 || (a.signum() != b.signum() && (b != 0.0 || last_run));
            if !brackets {
                continue;
            }
            let decreasing = b < a;
            // Bisection on the grid for the segment [i, i+1] containing the sign change.
            let (mut lo, mut hi) = (s, e);
            while hi - lo > 1 {
                let mid = (lo + hi) / 2;
                let v = self.ln_mag[mid] + lg;
                if (v > 0.0) == decreasing || (v == 0.0 && !decreasing) {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            let u = brent_from(
                &g,
                (self.omega[lo].ln(), self.ln_mag[lo] + lg),
                (self.omega[hi].ln(), self.ln_mag[hi] + lg),
            )?;
            let omega = u.exp();
            out.push(Crossover::new(
                omega,
                self.phase_at(chain, omega),
                decreasing,
            ));
        }
        Ok(out)
    }

    /// Maximal index runs `(start, end)` on which `ln|L|` is monotone; consecutive runs
    /// share their end point.
    pub fn monotone_runs(&self) -> &[(usize, usize)] {
        &self.runs
    }

    /// Every ω where the unwrapped phase crosses `level` (rad), refined; `rising` tells
    /// the direction.
    pub fn phase_crossings(&self, chain: &Chain, level: f64) -> Result<Vec<PhaseCrossing>> {
        let mut out = Vec::new();
        for i in 0..self.omega.len() - 1 {
            let (a, b) = (self.phase[i] - level, self.phase[i + 1] - level);
            if a == 0.0 || (a.signum() != b.signum() && b != 0.0) {
                let f = |u: f64| self.phase_at(chain, u.exp()) - level;
                let u = brent_from(&f, (self.omega[i].ln(), a), (self.omega[i + 1].ln(), b))?;
                out.push(PhaseCrossing {
                    omega: u.exp(),
                    rising: b > a,
                });
            }
        }
        Ok(out)
    }
}

/// Phase (rad) by which a sampled extremum may fall short of a bound and still be refined
/// ([`SampledResponse::phase_reach`]), beyond the parabola's own estimate.
pub const PHASE_REACH_SLACK: f64 = 1e-3;

/// How far the vertex of the parabola through `(−h1, a)`, `(0, m)`, `(h2, b)` lies from
/// `m` (signed); 0 when the three points are collinear.
fn parabola_vertex_rise(a: f64, m: f64, b: f64, h1: f64, h2: f64) -> f64 {
    // p(x) = m + c1 x + c2 x²
    let c2 = ((b - m) / h2 + (a - m) / h1) / (h1 + h2);
    let c1 = (b - m) / h2 - c2 * h2;
    if c2 == 0.0 {
        0.0
    } else {
        -c1 * c1 / (4.0 * c2)
    }
}

impl SampledResponse {
    /// How far (rad) the phase between the neighbours of sample `i` may go beyond
    /// `phase[i]`: twice the rise of the parabola through the three samples (in ln ω) to
    /// its vertex, plus [`PHASE_REACH_SLACK`]. An extremum refinement is worth running only
    /// when a bound lies within this reach of the sample (0 at the grid ends).
    pub fn phase_reach(&self, i: usize) -> f64 {
        if i == 0 || i + 1 >= self.omega.len() {
            return PHASE_REACH_SLACK;
        }
        let u = self.omega[i].ln();
        let (h1, h2) = (u - self.omega[i - 1].ln(), self.omega[i + 1].ln() - u);
        let rise =
            parabola_vertex_rise(self.phase[i - 1], self.phase[i], self.phase[i + 1], h1, h2);
        2.0 * rise.abs() + PHASE_REACH_SLACK
    }

    /// Every ω where the phase equals `level` (rad), sorted: the sign changes between grid
    /// samples, refined by Brent, and the pairs that a smooth extremum of the phase adds
    /// inside one grid cell (a sampled local maximum below `level` whose refined maximum
    /// — Brent's maximiser on the neighbouring cells — reaches above it, or a minimum the other
    /// way round). So a crossing is missed only where the phase has two extrema between
    /// neighbouring grid points, and the result does not depend on the grid otherwise.
    pub fn phase_level_points(&self, chain: &Chain, level: f64) -> Result<Vec<f64>> {
        let n = self.omega.len();
        let f = |u: f64| self.phase_at(chain, u.exp()) - level;
        let mut out: Vec<f64> = self
            .phase_crossings(chain, level)?
            .iter()
            .map(|c| c.omega)
            .collect();
        for i in 1..n.saturating_sub(1) {
            let (a, m, b) = (self.phase[i - 1], self.phase[i], self.phase[i + 1]);
            let (ua, ub) = (self.omega[i - 1].ln(), self.omega[i + 1].ln());
            // s = +1: a maximum below the level; s = −1: a minimum above it.
            for s in [1.0, -1.0] {
                // The sampled extremum m (and so every sample near it) is on the far side.
                // Strict on the left, so a pair of equal samples counts once.
                let extremum = s * m > s * a && s * m >= s * b;
                if !(extremum && s * (m - level) < 0.0) {
                    continue;
                }
                // Refine only where the extremum can reach the level: the vertex of the
                // parabola through the three samples (in ln ω) estimates how far the
                // phase goes past m; twice that, plus PHASE_REACH_SLACK, must reach.
                if s * (m - level) + self.phase_reach(i) < 0.0 {
                    continue;
                }
                let (u, v) = brent_max(&|u| s * f(u), ua, ub);
                if v > 0.0 {
                    out.push(brent(&f, ua, u)?.exp());
                    out.push(brent(&f, u, ub)?.exp());
                }
            }
        }
        out.sort_by(f64::total_cmp);
        Ok(out)
    }

    /// The intervals (rad/s) of the grid range where `lo ≤ ∠L ≤ hi`, from the level
    /// points of both bounds ([`Self::phase_level_points`]).
    pub fn phase_in_band(&self, chain: &Chain, lo: f64, hi: f64) -> Result<Vec<(f64, f64)>> {
        let n = self.omega.len();
        let mut cuts = vec![self.omega[0]];
        cuts.extend(self.phase_level_points(chain, lo)?);
        cuts.extend(self.phase_level_points(chain, hi)?);
        cuts.push(self.omega[n - 1]);
        cuts.sort_by(f64::total_cmp);
        let mut out: Vec<(f64, f64)> = Vec::new();
        for w in cuts.windows(2) {
            let (a, b) = (w[0], w[1]);
            let p = self.phase_at(chain, (a * b).sqrt());
            if !(lo..=hi).contains(&p) {
                continue;
            }
            match out.last_mut() {
                Some(last) if last.1 == a => last.1 = b,
                _ => out.push((a, b)),
            }
        }
        Ok(out)
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhaseCrossing {
    pub omega: f64,
    pub rising: bool,
}

/// A gain cross-over: frequency, unwrapped loop phase there, and phase margin
/// `∠L + 180°` wrapped into (−180°, 180°].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Crossover {
    pub f_hz: f64,
    #[serde(skip)]
    pub omega: f64,
    pub phase_deg: f64,
    pub pm_deg: f64,
    /// `true` when |L| decreases through 1 (the usual cross-over).
    pub decreasing: bool,
}

impl Crossover {
    pub(crate) fn new(omega: f64, phase_rad: f64, decreasing: bool) -> Self {
        let phase_deg = phase_rad.to_degrees();
        let mut pm = (phase_deg + 180.0).rem_euclid(360.0);
        if pm > 180.0 {
            pm -= 360.0;
        }
        Self {
            f_hz: hz(omega),
            omega,
            phase_deg,
            pm_deg: pm,
            decreasing,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::closed_loop::block::Block;
    use crate::lti::transfer_function::TransferFunction;
    use std::f64::consts::PI;

    #[test]
    fn a_band_entered_and_left_between_two_grid_points_is_found() {
        // L = (s/ωz+1)/(s²(s/ωp+1)): phase −180° + atan(ω/ωz) − atan(ω/ωp), largest
        // (54.90°) at √(ωz ωp) ≈ 316 Hz. The level −180° + 54.5° is reached on a short
        // interval; its ends solve T ω²/(ωz ωp) − (1/ωz − 1/ωp) ω + T = 0, T = tan 54.5°.
        let (wz, wp) = (2.0 * PI * 100.0, 2.0 * PI * 1000.0);
        let tf = TransferFunction::new("L", &[1.0 / wz, 1.0], &[1.0 / wp, 1.0, 0.0, 0.0]).unwrap();
        let chain = Chain::new(vec![Block::rational("L", tf)]);
        let t = 54.5f64.to_radians().tan();
        let (a, b, c) = (t / (wz * wp), -(1.0 / wz - 1.0 / wp), t);
        let disc = (b * b - 4.0 * a * c).sqrt();
        let exact = [(-b - disc) / (2.0 * a), (-b + disc) / (2.0 * a)];
        let level = (-180.0f64 + 54.5).to_radians();
        // 8 and 12 points leave every sample near the hump below the level.
        for points in [8, 12, 50, 1000] {
            let grid = FrequencyGrid::log_hz(1.0, 1e5, points).unwrap();
            let resp = SampledResponse::new(&chain, &grid).unwrap();
            let found = resp.phase_level_points(&chain, level).unwrap();
            assert_eq!(found.len(), 2, "{points} points: {found:?}");
            for (f, e) in found.iter().zip(exact) {
                assert!((f / e - 1.0).abs() < 1e-9, "{points} points: {f} vs {e}");
            }
            let band = resp
                .phase_in_band(&chain, level, (-100.0f64).to_radians())
                .unwrap();
            assert_eq!(band.len(), 1);
            assert!((band[0].0 / exact[0] - 1.0).abs() < 1e-9);
            assert!((band[0].1 / exact[1] - 1.0).abs() < 1e-9);
        }
    }

    #[test]
    fn a_frequency_without_describing_function_is_reported_with_its_cause() {
        // An undamped oscillator as reset element: its base linear system has poles at
        // ±jω0, so its SIDF does not exist at ω0 (Saikumar et al. 2021 Thm 3.1 needs
        // jωI − A_R invertible). The sampled analysis must say so, not "a pole or zero
        // on the imaginary axis?".
        use crate::reset::ResetElement;
        use nalgebra::{DMatrix, DVector, RowDVector};
        let grid = FrequencyGrid::log_hz(10.0, 1000.0, 21).unwrap();
        let w0 = grid.omega()[10];
        let el = ResetElement::new(
            "oscillator",
            DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -w0 * w0, 0.0]),
            DVector::from_column_slice(&[0.0, 1.0]),
            RowDVector::from_row_slice(&[1.0, 0.0]),
            0.0,
            DMatrix::identity(2, 2) * 0.5,
        )
        .unwrap();
        let err = SampledResponse::new(&Chain::new(vec![Block::Reset(el)]), &grid)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("oscillator") && err.contains("no periodic steady state at 100 Hz"),
            "{err}"
        );
        assert!(!err.contains("imaginary axis?"), "{err}");
    }

    fn chain(num: &[f64], den: &[f64]) -> Chain {
        Chain::new(vec![Block::rational(
            "g",
            TransferFunction::new("g", num, den).unwrap(),
        )])
    }

    #[test]
    fn integrator_crosses_at_k_over_two_pi() {
        // Reference: closed form — |K/(jω)| = 1 at ω = K, so fc = K/2π Hz, PM = 90°.
        let k = 1234.5;
        let c = chain(&[1.0], &[1.0, 0.0]);
        let grid = FrequencyGrid::log_hz(1.0, 1e5, 300).unwrap();
        let r = SampledResponse::new(&c, &grid).unwrap();
        let x = r.gain_crossovers(&c, k).unwrap();
        assert_eq!(x.len(), 1);
        assert!((x[0].f_hz / (k / (2.0 * PI)) - 1.0).abs() < 1e-9);
        assert!((x[0].pm_deg - 90.0).abs() < 1e-9);
    }

    #[test]
    fn first_order_lag_with_integrator_closed_form() {
        // Reference: L = K/(s(s+1)): ωc² sqrt(ωc²+1)... solved as ωc⁴+ωc² = K², PM = 90°−atan(ωc).
        let k = 10.0;
        let c = chain(&[k], &[1.0, 1.0, 0.0]);
        let grid = FrequencyGrid::log_hz(1e-3, 1e3, 500).unwrap();
        let r = SampledResponse::new(&c, &grid).unwrap();
        let x = r.gain_crossovers(&c, 1.0).unwrap();
        let wc2 = (-1.0 + (1.0f64 + 4.0 * k * k).sqrt()) / 2.0;
        let wc = wc2.sqrt();
        assert_eq!(x.len(), 1);
        assert!((x[0].omega / wc - 1.0).abs() < 1e-9);
        assert!((x[0].pm_deg - (90.0 - wc.atan().to_degrees())).abs() < 1e-8);
    }
}
