//! The robust linear design of Proposition 1 (docs/method.md §3, paper eq. 6–9), for any
//! loop shape.
//!
//! Given the loop shape `L̂ = Ĉ·P` (controller blocks and plant, without `KP`), the DC-gain
//! interval `κ ∈ [1, κ̄]` and the phase-margin band `[φm, φM]`:
//! 1. the phase band `[fb, fB]` where `∠L̂ ≥ −180° + φm` (edges refined by Brent);
//! 2. the κ bound `|L̂(jωb)| / |L̂(jωB)|` (eq. 7) and `KP* = 1/(κ̄ |L̂(jωB)|)` (eq. 8);
//! 3. `fc(κ)` and the phase margin on a dense κ grid (eq. 9) — not only at the ends —
//!    and the mean bandwidth `f̄c = 1/(κ̄−1) ∫ fc dκ` by composite Simpson on that grid.
//!
//! The same routine designs the SIDF loop of a CgLp controller (its describing function is
//! amplitude independent, docs/method.md §6) and the loop with the ideal complex-order
//! element (§4).

use serde::Serialize;
use std::f64::consts::PI;

use crate::closed_loop::block::Chain;
use crate::closed_loop::margins::{Crossover, SampledResponse};
use crate::error::{invalid, Error, Result};
use crate::lti::frequency::{hz, FrequencyGrid};
use crate::numerics::extremum::brent_max;
use crate::numerics::quadrature::simpson;

/// Robustness requirements: `κ ∈ [1, κ̄]`, phase margin in `[φm, φM]` (degrees). Only
/// [`Requirements::new`] builds them, so every one holds `1 ≤ κ̄ ≤ MAX_KAPPA` and
/// `0 < φm < φM < 180°`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Requirements {
    kappa_max: f64,
    pm_min_deg: f64,
    pm_max_deg: f64,
}

impl Requirements {
    pub fn new(kappa_max: f64, pm_min_deg: f64, pm_max_deg: f64) -> Result<Self> {
        if !(kappa_max.is_finite() && (1.0..=crate::limits::MAX_KAPPA).contains(&kappa_max)) {
            return Err(invalid(
                "kappa_max",
                format!(
                    "must be a finite number in [1, {}] (κ ∈ [1, κ̄]), got {kappa_max}",
                    crate::limits::MAX_KAPPA
                ),
            ));
        }
        for (f, v) in [("pm_min_deg", pm_min_deg), ("pm_max_deg", pm_max_deg)] {
            if !(v.is_finite() && v > 0.0 && v < 180.0) {
                return Err(invalid(f, format!("must lie in (0, 180) degrees, got {v}")));
            }
        }
        if pm_min_deg >= pm_max_deg {
            return Err(invalid(
                "pm_max_deg",
                format!(
                    "must exceed pm_min_deg = {pm_min_deg}, got {pm_max_deg} (bounds reversed?)"
                ),
            ));
        }
        Ok(Self {
            kappa_max,
            pm_min_deg,
            pm_max_deg,
        })
    }

    /// κ̄: the plant gain varies over `[1, κ̄]`.
    pub fn kappa_max(&self) -> f64 {
        self.kappa_max
    }

    /// φm (degrees).
    pub fn pm_min_deg(&self) -> f64 {
        self.pm_min_deg
    }

    /// φM (degrees).
    pub fn pm_max_deg(&self) -> f64 {
        self.pm_max_deg
    }

    pub fn pm_ok(&self, pm_deg: f64, tol_deg: f64) -> bool {
        pm_deg >= self.pm_min_deg - tol_deg && pm_deg <= self.pm_max_deg + tol_deg
    }
}

/// Numerical settings shared by every frequency-domain analysis: a frequency grid and the
/// points of the κ grid on `[1, κ̄]` (odd, at least 3, for Simpson's rule). Built by
/// [`Analysis::new`] (the user's settings, bounded by `limits`) or [`Analysis::on_grid`].
#[derive(Debug, Clone, PartialEq)]
pub struct Analysis {
    grid: FrequencyGrid,
    kappa_points: usize,
}

/// Defaults: 20 000 log-spaced points from 1 Hz to 100 kHz, 201 κ points.
pub const DEFAULT_F_MIN_HZ: f64 = 1.0;
pub const DEFAULT_F_MAX_HZ: f64 = 1e5;
pub const DEFAULT_POINTS: usize = 20_000;
pub const DEFAULT_KAPPA_POINTS: usize = 201;

impl Default for Analysis {
    fn default() -> Self {
        Self {
            grid: FrequencyGrid::log_hz(DEFAULT_F_MIN_HZ, DEFAULT_F_MAX_HZ, DEFAULT_POINTS)
                .expect("default grid is valid"),
            kappa_points: DEFAULT_KAPPA_POINTS,
        }
    }
}

impl Analysis {
    pub fn new(f_min_hz: f64, f_max_hz: f64, points: usize, kappa_points: usize) -> Result<Self> {
        let grid = FrequencyGrid::log_hz(f_min_hz, f_max_hz, points)?;
        crate::limits::count(
            "kappa_points",
            kappa_points,
            3,
            crate::limits::MAX_KAPPA_POINTS,
        )?;
        Self::on_grid(grid, kappa_points)
    }

    /// The analysis on `grid` with `kappa_points` κ points.
    ///
    /// # Errors
    /// `kappa_points` even or below 3.
    pub fn on_grid(grid: FrequencyGrid, kappa_points: usize) -> Result<Self> {
        if kappa_points < 3 || kappa_points.is_multiple_of(2) {
            return Err(invalid(
                "kappa_points",
                format!("must be odd and >= 3 (Simpson's rule), got {kappa_points}"),
            ));
        }
        Ok(Self { grid, kappa_points })
    }

    /// The frequency grid.
    pub fn grid(&self) -> &FrequencyGrid {
        &self.grid
    }

    /// Points of the κ grid on `[1, κ̄]`.
    pub fn kappa_points(&self) -> usize {
        self.kappa_points
    }

    /// The lowest frequency of the grid (Hz).
    pub fn f_min_hz(&self) -> f64 {
        crate::lti::frequency::hz(self.grid.omega()[0])
    }

    /// The highest frequency of the grid (Hz).
    pub fn f_max_hz(&self) -> f64 {
        crate::lti::frequency::hz(self.grid.omega()[self.grid.omega().len() - 1])
    }

    /// `n` equally spaced κ values on `[1, κ̄]`.
    pub fn kappa_grid(&self, kappa_max: f64) -> Vec<f64> {
        let n = self.kappa_points;
        (0..n)
            .map(|i| 1.0 + (kappa_max - 1.0) * i as f64 / (n - 1) as f64)
            .collect()
    }
}

/// A value at the nominal (κ = 1) and worst (κ = κ̄) ends of the interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Ends {
    pub nominal: f64,
    pub worst: f64,
}

/// Cross-over and phase margin at one κ.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct KappaPoint {
    pub kappa: f64,
    /// The highest decreasing cross-over (the loop's bandwidth).
    pub fc_hz: f64,
    /// The worst phase margin over every cross-over (the one that decides robustness).
    pub pm_deg: f64,
    /// The cross-over where `pm_deg` is taken (Hz); `fc_hz` when there is one cross-over.
    pub pm_at_hz: f64,
    /// Every cross-over found (usually one).
    pub crossovers: Vec<Crossover>,
}

/// Cross-overs and margins of `KP·κ·L̂` over the κ grid, and their summary.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct KappaSweep {
    pub kp: f64,
    pub fc_hz: Ends,
    pub pm_deg: Ends,
    pub pm_deg_min_over_kappa: f64,
    pub pm_deg_max_over_kappa: f64,
    /// `1/(κ̄−1) ∫₁^κ̄ fc(κ) dκ` (Hz) — the mean over the interval, not eq. (4)'s
    /// division by `fc(κ̄)−fc(1)`, which is not a frequency (docs/method.md §2). Composite Simpson.
    pub fc_mean_hz: f64,
    /// Every PM over κ within the requirements, to [`PM_TOL_DEG`].
    pub robust: bool,
    /// When not `robust`: the κ point whose PM lies farthest outside the band, and by how
    /// much (absent when robust).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub worst_violation: Option<PmViolation>,
    /// Present only when |L| crosses 1 more than once at some κ (a noisy FRF, a
    /// resonance): every cross-over at both ends with its own margin, and which decides.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub multiple_crossovers: Option<MultipleCrossovers>,
    #[serde(skip)]
    pub points: Vec<KappaPoint>,
}

/// A phase margin outside the required band at one κ ([`KappaSweep::worst_violation`]).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PmViolation {
    pub kappa: f64,
    /// The cross-over where the margin is taken (Hz).
    pub f_hz: f64,
    pub pm_deg: f64,
    /// `pm_min_deg` or `pm_max_deg`: the requirement the margin breaks.
    pub requirement: String,
    pub bound_deg: f64,
    /// How far outside the bound the margin lies (deg, > [`PM_TOL_DEG`]).
    pub by_deg: f64,
}

impl PmViolation {
    /// The violation in words, with the digits that decide it: "PM 59.9999987° at κ =
    /// 1.6165 (441.32 Hz) is below φm = 60° by 1.3e-6° (tolerance 1e-6°)".
    pub fn text(&self) -> String {
        let below = self.requirement == "pm_min_deg";
        format!(
            "PM {}° at κ = {:.4} ({:.2} Hz) is {} {} = {}° by {}° (tolerance {PM_TOL_DEG:e}°)",
            pm_text(self.pm_deg, self.bound_deg),
            self.kappa,
            self.f_hz,
            if below { "below" } else { "above" },
            if below { "φm" } else { "φM" },
            self.bound_deg,
            if self.by_deg >= 0.01 {
                format!("{:.2}", self.by_deg)
            } else {
                format!("{:.1e}", self.by_deg)
            },
        )
    }
}

/// A phase margin (deg) printed with the digits that tell it from `bound_deg`: two
/// decimals, or seven (a tenth of [`PM_TOL_DEG`]) when it lies outside the bound's
/// tolerance but would print as the bound with two.
pub fn pm_text(pm_deg: f64, bound_deg: f64) -> String {
    let off = (pm_deg - bound_deg).abs();
    if off > PM_TOL_DEG && off < 0.005 {
        format!("{pm_deg:.7}")
    } else {
        format!("{pm_deg:.2}")
    }
}

/// Every cross-over of a loop that crosses |L| = 1 several times, with its own phase
/// margin: `fc` is the highest cross-over, the margin that counts is the worst of all.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MultipleCrossovers {
    /// The largest number of cross-overs at one κ, and that κ.
    pub count_max: usize,
    pub at_kappa: f64,
    /// Every cross-over at κ = 1 and at κ = κ̄.
    pub nominal: Vec<Crossover>,
    pub worst: Vec<Crossover>,
    /// The cross-over (Hz) whose margin is `pm_deg` at each end.
    pub pm_decided_at_hz: Ends,
    /// The same, in words.
    pub warning: String,
}

/// Phase margins in this tolerance (degrees) of a bound count as meeting it: the bounds
/// are reached exactly by construction at the band edges, up to root-finding error.
pub const PM_TOL_DEG: f64 = 1e-6;

/// The κ point of `points` whose PM lies farthest outside `req`'s band (beyond
/// [`PM_TOL_DEG`]), if any.
fn worst_violation(points: &[KappaPoint], req: &Requirements) -> Option<PmViolation> {
    points
        .iter()
        .filter(|p| !req.pm_ok(p.pm_deg, PM_TOL_DEG))
        .map(|p| {
            let (requirement, bound) = if p.pm_deg < req.pm_min_deg {
                ("pm_min_deg", req.pm_min_deg)
            } else {
                ("pm_max_deg", req.pm_max_deg)
            };
            PmViolation {
                kappa: p.kappa,
                f_hz: p.pm_at_hz,
                pm_deg: p.pm_deg,
                requirement: requirement.to_string(),
                bound_deg: bound,
                by_deg: (p.pm_deg - bound).abs(),
            }
        })
        .max_by(|a, b| a.by_deg.total_cmp(&b.by_deg))
}

/// Sweeps `KP·κ·L̂` over the κ grid of `analysis`.
pub fn sweep_kappa(
    shape: &Chain,
    response: &SampledResponse,
    kp: f64,
    req: &Requirements,
    analysis: &Analysis,
) -> Result<KappaSweep> {
    let kappas = analysis.kappa_grid(req.kappa_max);
    let mut points = Vec::with_capacity(kappas.len());
    for &kappa in &kappas {
        let crossovers = response.gain_crossovers(shape, kp * kappa)?;
        let Some(main) = crossovers.iter().rev().find(|c| c.decreasing).copied() else {
            return Err(Error::Design(format!(
                "no gain cross-over of the loop at κ = {kappa:.4} with KP = {kp:.6} inside \
                 {:.3}–{:.3} Hz; widen the analysis grid",
                hz(response.omega[0]),
                hz(response.omega[response.omega.len() - 1])
            )));
        };
        let deciding = crossovers
            .iter()
            .copied()
            .min_by(|a, b| a.pm_deg.total_cmp(&b.pm_deg))
            .unwrap_or(main);
        points.push(KappaPoint {
            kappa,
            fc_hz: main.f_hz,
            pm_deg: deciding.pm_deg,
            pm_at_hz: deciding.f_hz,
            crossovers,
        });
    }
    let first = &points[0];
    let last = &points[points.len() - 1];
    let pm_min = points
        .iter()
        .map(|p| p.pm_deg)
        .fold(f64::INFINITY, f64::min);
    let pm_max = points
        .iter()
        .map(|p| p.pm_deg)
        .fold(f64::NEG_INFINITY, f64::max);
    let fc: Vec<f64> = points.iter().map(|p| p.fc_hz).collect();
    let busiest = points
        .iter()
        .max_by_key(|p| p.crossovers.len())
        .expect("the κ grid has points");
    let multiple_crossovers = (busiest.crossovers.len() > 1).then(|| {
        let list = |p: &KappaPoint| {
            p.crossovers
                .iter()
                .map(|c| format!("{:.1} Hz (PM {:.1}°)", c.f_hz, c.pm_deg))
                .collect::<Vec<_>>()
                .join(", ")
        };
        MultipleCrossovers {
            count_max: busiest.crossovers.len(),
            at_kappa: busiest.kappa,
            nominal: first.crossovers.clone(),
            worst: last.crossovers.clone(),
            pm_decided_at_hz: Ends {
                nominal: first.pm_at_hz,
                worst: last.pm_at_hz,
            },
            warning: format!(
                "|L| crosses 1 {} times at κ = {:.4}: {}. fc is the highest cross-over; the \
                 phase margin that decides robustness is the worst of all cross-overs \
                 ({:.1}° at {:.1} Hz at κ = 1, {:.1}° at {:.1} Hz at κ̄). Measured data \
                 with noise near |L| = 1 does this: smooth the FRF, or check each cross-over",
                busiest.crossovers.len(),
                busiest.kappa,
                list(busiest),
                first.pm_deg,
                first.pm_at_hz,
                last.pm_deg,
                last.pm_at_hz
            ),
        }
    });
    let fc_mean_hz = if req.kappa_max > 1.0 {
        simpson(&fc, (req.kappa_max - 1.0) / (fc.len() - 1) as f64) / (req.kappa_max - 1.0)
    } else {
        fc[0]
    };
    Ok(KappaSweep {
        kp,
        fc_hz: Ends {
            nominal: first.fc_hz,
            worst: last.fc_hz,
        },
        pm_deg: Ends {
            nominal: first.pm_deg,
            worst: last.pm_deg,
        },
        pm_deg_min_over_kappa: pm_min,
        pm_deg_max_over_kappa: pm_max,
        fc_mean_hz,
        multiple_crossovers,
        robust: points.iter().all(|p| req.pm_ok(p.pm_deg, PM_TOL_DEG)),
        worst_violation: worst_violation(&points, req),
        points,
    })
}

/// Cross-overs and phase margins of `KP·κ·L̂` over the whole interval `κ ∈ [1, κ̄]`, not
/// only on a κ grid ([`kappa_interval`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KappaInterval {
    /// `ωc(1)` and `ωc(κ̄)` (rad/s): the highest decreasing cross-over at each end, as in
    /// [`sweep_kappa`].
    pub omega_c: (f64, f64),
    /// Least and largest phase margin of every cross-over at every `κ ∈ [1, κ̄]` (deg).
    pub pm_deg_min: f64,
    pub pm_deg_max: f64,
    /// Disjoint frequency intervals that hold cross-overs (1 for a loop whose |L̂| falls
    /// monotonically through the κ band).
    pub pieces: usize,
}

/// The κ sweep over the whole interval, without a κ grid. Every `ω` with
/// `KP·κ̄·|L̂(jω)| ≥ 1 ≥ KP·|L̂(jω)|` is a cross-over for exactly one `κ ∈ [1, κ̄]` and every
/// cross-over is such an `ω`; so the set `W` of all cross-overs is a union of frequency
/// intervals whose ends are the cross-overs at `κ = 1` and `κ = κ̄` (bracketed on the grid,
/// refined by Brent), and the margins over `κ ∈ [1, κ̄]` are `∠L̂ + 180°` over `W`. Their
/// extremes are at the ends of `W` or at the grid sample of `W` with the largest (least)
/// phase, refined by Brent's method on its neighbouring cells
/// ([`crate::numerics::extremum::brent_max`]).
///
/// With one cross-over per κ this is the exact κ sweep. With several (a resonance, a noisy
/// FRF) it asks more than [`sweep_kappa`], which bounds only the least margin of the
/// cross-overs at each κ by `φM`: here every cross-over's margin must lie in the band, so a
/// loop accepted here passes [`sweep_kappa`] on any κ grid.
///
/// # Errors
/// A cross-over that cannot be refined.
pub fn kappa_interval(
    shape: &Chain,
    resp: &SampledResponse,
    kp: f64,
    kappa_max: f64,
) -> Result<Option<KappaInterval>> {
    Ok(kappa_crossovers(shape, resp, kp, kappa_max)?.and_then(|k| k.interval(shape, resp)))
}

/// The first stage of [`kappa_interval`]: the cross-overs at `κ = 1` and `κ = κ̄`, which
/// give `ωc(1)` and `ωc(κ̄)`. A tuner reads the objective here and runs the phase-margin
/// stage ([`KappaCrossovers::interval`]) only for a candidate that could be accepted.
#[derive(Debug, Clone, PartialEq)]
pub struct KappaCrossovers {
    /// Every cross-over at `κ = 1` and at `κ = κ̄`.
    ends: (Vec<Crossover>, Vec<Crossover>),
    /// `ωc(1)` and `ωc(κ̄)` (rad/s), as in [`KappaInterval::omega_c`].
    pub omega_c: (f64, f64),
    /// `(ln(1/(KP κ̄)), ln(1/KP))`: `ln|L̂|` between them is inside the κ band.
    ln_band: (f64, f64),
}

/// The cross-overs of `KP·|L̂|` and `KP·κ̄·|L̂|` on the grid, refined; `None` when either
/// has no decreasing cross-over (no `ωc`).
///
/// # Errors
/// A cross-over that cannot be refined.
pub fn kappa_crossovers(
    shape: &Chain,
    resp: &SampledResponse,
    kp: f64,
    kappa_max: f64,
) -> Result<Option<KappaCrossovers>> {
    let ends = (
        resp.gain_crossovers(shape, kp)?,
        resp.gain_crossovers(shape, kp * kappa_max)?,
    );
    let main = |c: &[Crossover]| c.iter().rev().find(|c| c.decreasing).copied();
    let (Some(c1), Some(ck)) = (main(&ends.0), main(&ends.1)) else {
        return Ok(None);
    };
    Ok(Some(KappaCrossovers {
        ends,
        omega_c: (c1.omega, ck.omega),
        ln_band: (-(kp * kappa_max).ln(), -kp.ln()),
    }))
}

impl KappaCrossovers {
    /// The second stage of [`kappa_interval`]: the least and largest phase margin over
    /// every cross-over at every `κ ∈ [1, κ̄]`; `None` when no piece of the loop lies
    /// inside the κ band.
    pub fn interval(&self, shape: &Chain, resp: &SampledResponse) -> Option<KappaInterval> {
        let n = resp.omega.len();
        let (l_lo, l_hi) = self.ln_band;
        // The grid ends bound W too when the loop is inside the κ band there.
        let grid_ends = [0, n - 1].map(|i| Crossover::new(resp.omega[i], resp.phase[i], true));
        let mut cuts: Vec<&Crossover> = self
            .ends
            .0
            .iter()
            .chain(&self.ends.1)
            .chain(&grid_ends)
            .collect();
        cuts.sort_by(|a, b| a.omega.total_cmp(&b.omega));
        let inside = |w: f64| (l_lo..=l_hi).contains(&shape.response(w).norm().ln());
        let pm = |phase_rad: f64| Crossover::new(1.0, phase_rad, true).pm_deg;
        let (mut pm_min, mut pm_max) = (f64::INFINITY, f64::NEG_INFINITY);
        let mut pieces = 0;
        // Consecutive cut points bound the pieces of W.
        for pair in cuts.windows(2) {
            let (a, b) = (pair[0], pair[1]);
            if !inside((a.omega * b.omega).sqrt()) {
                continue;
            }
            pieces += 1;
            pm_min = pm_min.min(a.pm_deg).min(b.pm_deg);
            pm_max = pm_max.max(a.pm_deg).max(b.pm_deg);
            let (u1, u2) = (a.omega.ln(), b.omega.ln());
            let lo = resp.omega.partition_point(|&w| w <= a.omega);
            let hi = resp.omega.partition_point(|&w| w < b.omega);
            let bracket = |i: usize| {
                let l = if i > 0 {
                    resp.omega[i - 1].ln().max(u1)
                } else {
                    u1
                };
                let h = if i + 1 < n {
                    resp.omega[i + 1].ln().min(u2)
                } else {
                    u2
                };
                (l, h)
            };
            let by_phase = |x: &usize, y: &usize| resp.phase[*x].total_cmp(&resp.phase[*y]);
            // Refine a sampled extremum only where it can pass the ends' margins
            // (SampledResponse::phase_reach).
            let reach = |i: usize| resp.phase_reach(i).to_degrees();
            if let Some(i) = (lo..hi).max_by(by_phase) {
                if pm(resp.phase[i]) + reach(i) >= pm_max {
                    let (l, h) = bracket(i);
                    let (_, p) = brent_max(&|u| resp.phase_at(shape, u.exp()), l, h);
                    pm_max = pm_max.max(pm(p));
                }
            }
            if let Some(i) = (lo..hi).min_by(by_phase) {
                if pm(resp.phase[i]) - reach(i) <= pm_min {
                    let (l, h) = bracket(i);
                    let (_, p) = brent_max(&|u| -resp.phase_at(shape, u.exp()), l, h);
                    pm_min = pm_min.min(pm(-p));
                }
            }
        }
        (pieces > 0).then_some(KappaInterval {
            omega_c: self.omega_c,
            pm_deg_min: pm_min,
            pm_deg_max: pm_max,
            pieces,
        })
    }
}

/// Which conditions of Assumption 1 (eq. 6) hold on the analysis grid.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Assumption1 {
    /// `∠L̂ < −180° + φM` throughout the chosen band.
    pub phase_below_upper_bound_in_band: bool,
    /// Largest phase margin `∠L̂ + 180°` inside the band (deg).
    pub max_phase_margin_in_band_deg: f64,
    /// `|L̂|` decreases over the whole grid.
    pub magnitude_decreasing: bool,
    /// Number of disjoint bands where `∠L̂ ≥ −180° + φm` (Assumption 1 wants one).
    pub bands: usize,
    /// Plain-language notes on every condition that fails.
    pub violations: Vec<String>,
}

/// Result of Proposition 1.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RobustDesign {
    pub f_b_hz: f64,
    #[serde(rename = "f_B_hz")]
    pub f_upper_hz: f64,
    /// Largest κ̄ for which a robust KP exists, eq. (7).
    pub kappa_bound: f64,
    #[serde(flatten)]
    pub sweep: KappaSweep,
    pub assumption1: Assumption1,
}

/// Proposition 1 for the loop shape `L̂ = shape` on `analysis.grid`, with the measured
/// frequencies of the shape's FRF blocks added to it: measured data bends at its own
/// points, and a grid without them can miss a wiggle of the noisy phase that makes a
/// band edge, so that the band, KP and the verdict differ from the tuner's search, which
/// samples them too (`objective::Search::new`; tests/it/search_family.rs).
pub fn proposition1(
    shape: &Chain,
    req: &Requirements,
    analysis: &Analysis,
) -> Result<RobustDesign> {
    let w = analysis.grid.omega();
    let knots = shape.measured_omega(w[0], w[w.len() - 1]);
    let resp = if knots.is_empty() {
        SampledResponse::new(shape, &analysis.grid)?
    } else {
        SampledResponse::new(shape, &analysis.grid.clone().with_points(knots))?
    };
    proposition1_sampled(shape, &resp, req, analysis)
}

/// Steps 1–2 of Proposition 1 on a sampled loop shape: the phase band and the gain.
#[derive(Debug, Clone, PartialEq)]
pub struct Band {
    /// Every band where `∠L̂ ≥ −180° + φm`, open ends as `None`.
    pub bands: Vec<(Option<f64>, Option<f64>)>,
    /// The band used (rad/s).
    pub omega_b: f64,
    pub omega_upper: f64,
    /// `|L̂(jωb)| / |L̂(jωB)|`, eq. (7).
    pub kappa_bound: f64,
    /// `1/(κ̄ |L̂(jωB)|)`, eq. (8).
    pub kp: f64,
}

/// The phase band `[ωb, ωB]` of Proposition 1 (edges refined by Brent), the κ bound of
/// eq. (7) and `KP*` of eq. (8): the part of [`proposition1`] before the κ sweep.
///
/// # Errors
/// Assumption 1 fails (no closed band inside the grid).
pub fn band(shape: &Chain, resp: &SampledResponse, req: &Requirements) -> Result<Band> {
    let level = -PI + req.pm_min_deg.to_radians();
    let n = resp.omega.len();
    let crossings = resp.phase_crossings(shape, level)?;
    // Bands where ∠L̂ ≥ level: [rising crossing, next falling crossing].
    let mut bands: Vec<(Option<f64>, Option<f64>)> = Vec::new();
    if resp.phase[0] >= level {
        bands.push((None, None));
    }
    for c in &crossings {
        if c.rising {
            bands.push((Some(c.omega), None));
        } else if let Some(last) = bands.last_mut().filter(|b| b.1.is_none()) {
            last.1 = Some(c.omega);
        }
    }
    let closed: Vec<(f64, f64)> = bands
        .iter()
        .filter_map(|b| match b {
            (Some(lo), Some(hi)) => Some((*lo, *hi)),
            _ => None,
        })
        .collect();
    if closed.is_empty() {
        let grid_span = format!("{:.4}–{:.4} Hz", hz(resp.omega[0]), hz(resp.omega[n - 1]));
        return Err(Error::Design(if bands.is_empty() {
            format!(
                "Assumption 1 fails: the loop phase never reaches −180° + φm = {:.2}° on \
                 {grid_span}; no KP gives the minimum phase margin",
                level.to_degrees()
            )
        } else {
            format!(
                "Assumption 1 fails: the band where the phase is above −180° + φm is not \
                 closed inside {grid_span} (phase above the bound at a grid edge); widen the \
                 analysis grid"
            )
        }));
    }
    let mag = |w: f64| shape.response(w).norm();
    // Proposition 1 on each band; prefer the highest band whose κ bound admits κ̄.
    let with_mags = |&(lo, hi): &(f64, f64)| (lo, hi, mag(lo), mag(hi));
    let (wb, wbu, mag_b, mag_upper) = closed
        .iter()
        .rev()
        .map(with_mags)
        .find(|(_, _, m_lo, m_hi)| m_lo / m_hi >= req.kappa_max)
        .unwrap_or_else(|| with_mags(closed.last().expect("closed is non-empty")));
    Ok(Band {
        bands,
        omega_b: wb,
        omega_upper: wbu,
        kappa_bound: mag_b / mag_upper,
        kp: 1.0 / (req.kappa_max * mag_upper),
    })
}

/// [`proposition1`] on an already sampled loop shape (the tuner reuses the samples).
pub fn proposition1_sampled(
    shape: &Chain,
    resp: &SampledResponse,
    req: &Requirements,
    analysis: &Analysis,
) -> Result<RobustDesign> {
    let n = resp.omega.len();
    let Band {
        bands,
        omega_b: wb,
        omega_upper: wbu,
        kappa_bound,
        kp,
    } = band(shape, resp, req)?;
    let closed = bands
        .iter()
        .filter(|b| b.0.is_some() && b.1.is_some())
        .count();
    let mut violations = Vec::new();
    if closed > 1 || bands.len() > closed {
        violations.push(format!(
            "{} separate bands have ∠L̂ ≥ −180° + φm; the band {:.3}–{:.3} Hz is used",
            bands.len(),
            hz(wb),
            hz(wbu)
        ));
    }
    let in_band = (0..n).filter(|&i| resp.omega[i] >= wb && resp.omega[i] <= wbu);
    let max_pm = in_band
        .map(|i| resp.phase[i].to_degrees() + 180.0)
        .fold(f64::NEG_INFINITY, f64::max)
        .max(req.pm_min_deg);
    let below_upper = max_pm < req.pm_max_deg;
    if !below_upper {
        violations.push(format!(
            "the phase margin reaches {max_pm:.2}° inside the band, above φM = {}°",
            req.pm_max_deg
        ));
    }
    let rising = (1..n).find(|&i| resp.ln_mag[i] >= resp.ln_mag[i - 1]);
    if let Some(i) = rising {
        violations.push(format!(
            "|L̂| does not decrease everywhere (it rises at {:.3} Hz)",
            hz(resp.omega[i])
        ));
    }
    if kappa_bound < req.kappa_max {
        violations.push(format!(
            "eq. (7) fails: κ̄ = {} exceeds the bound {kappa_bound:.4}; no robust KP exists",
            req.kappa_max
        ));
    }
    let kp = crate::limits::designed_gain(kp, shape.response(wbu).norm())?;
    let sweep = sweep_kappa(shape, resp, kp, req, analysis)?;
    Ok(RobustDesign {
        f_b_hz: hz(wb),
        f_upper_hz: hz(wbu),
        kappa_bound,
        sweep,
        assumption1: Assumption1 {
            phase_below_upper_bound_in_band: below_upper,
            max_phase_margin_in_band_deg: max_pm,
            magnitude_decreasing: rising.is_none(),
            bands: bands.len(),
            violations,
        },
    })
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_margin_beside_its_verdict_shows_the_digits_that_decide_it() {
        // The case: 59.9999987° fails φm = 60° (tolerance 1e-6°) and must not
        // print as 60.00; a margin within the tolerance prints as the bound.
        assert_eq!(pm_text(59.999_998_7, 60.0), "59.9999987");
        assert_eq!(pm_text(59.999_999_5, 60.0), "60.00");
        assert_eq!(pm_text(70.74, 71.0), "70.74");
        assert_eq!(pm_text(71.000_02, 71.0), "71.0000200");
        let v = PmViolation {
            kappa: 1.6165,
            f_hz: 441.3153,
            pm_deg: 59.999_998_7,
            requirement: "pm_min_deg".into(),
            bound_deg: 60.0,
            by_deg: 1.3e-6,
        };
        assert_eq!(
            v.text(),
            "PM 59.9999987° at κ = 1.6165 (441.32 Hz) is below φm = 60° by 1.3e-6° \
             (tolerance 1e-6°)"
        );
    }

    use super::*;
    use crate::closed_loop::block::Block;
    use crate::lti::transfer_function::TransferFunction;

    /// `L̂ = (s/ωz + 1)/(s²(s/ωp + 1))`: the phase has its hump `−180° + asin((p−z)/(p+z))`
    /// at `√(ωz ωp)` (closed form). With cross-overs on both sides of the hump, the largest
    /// phase margin over κ is inside the interval.
    fn lead_double_integrator() -> (Chain, f64, f64) {
        let (wz, wp) = (2.0 * PI * 100.0, 2.0 * PI * 1000.0);
        let tf = TransferFunction::new("L", &[1.0 / wz, 1.0], &[1.0 / wp, 1.0, 0.0, 0.0]).unwrap();
        (Chain::new(vec![Block::rational("L", tf)]), wz, wp)
    }

    #[test]
    fn kappa_interval_finds_the_phase_hump_between_the_crossovers() {
        let (shape, wz, wp) = lead_double_integrator();
        let hump_pm = ((wp - wz) / (wp + wz)).asin().to_degrees();
        // KP so that fc(1) = 150 Hz; κ̄ = 8 moves fc(κ̄) well past the hump at 316 Hz.
        let kp = 1.0 / shape.response(2.0 * PI * 150.0).norm();
        for points in [40, 200, 2000] {
            let grid = FrequencyGrid::log_hz(1.0, 1e5, points).unwrap();
            let resp = SampledResponse::new(&shape, &grid).unwrap();
            let k = kappa_interval(&shape, &resp, kp, 8.0)
                .unwrap()
                .expect("cross-overs");
            assert!(
                (hz(k.omega_c.0) - 150.0).abs() < 1e-9,
                "{points}: {:?}",
                k.omega_c
            );
            assert!(
                (k.pm_deg_max - hump_pm).abs() < 1e-9,
                "{points}: {} vs {hump_pm}",
                k.pm_deg_max
            );
            // The least margin is at an end: the phase at fc(1) and at fc(κ̄) (closed form).
            let pm_at = |w: f64| ((w / wz).atan() - (w / wp).atan()).to_degrees();
            let ends = pm_at(k.omega_c.0).min(pm_at(k.omega_c.1));
            assert!((k.pm_deg_min - ends).abs() < 1e-9);
        }
    }

    #[test]
    fn kappa_interval_agrees_with_a_dense_kappa_grid() {
        // Second algorithm: the cross-over and margin at each of 2001 κ points.
        let (shape, ..) = lead_double_integrator();
        let kp = 1.0 / shape.response(2.0 * PI * 150.0).norm();
        let grid = FrequencyGrid::log_hz(1.0, 1e5, 300).unwrap();
        let resp = SampledResponse::new(&shape, &grid).unwrap();
        let req = Requirements::new(8.0, 30.0, 70.0).unwrap();
        let an = Analysis::on_grid(grid, 2001).unwrap();
        let s = sweep_kappa(&shape, &resp, kp, &req, &an).unwrap();
        let k = kappa_interval(&shape, &resp, kp, 8.0).unwrap().unwrap();
        assert_eq!(k.pieces, 1);
        assert!((hz(k.omega_c.1) - s.fc_hz.worst).abs() < 1e-9 * s.fc_hz.worst);
        assert!(k.pm_deg_max >= s.pm_deg_max_over_kappa - 1e-12);
        assert!(k.pm_deg_max - s.pm_deg_max_over_kappa < 1e-4);
        assert!((k.pm_deg_min - s.pm_deg_min_over_kappa).abs() < 1e-9);
    }

    #[test]
    fn kappa_interval_covers_every_crossover_of_a_resonant_loop() {
        // A lightly damped resonance after the cross-over region makes |L̂| cross the κ
        // band three times. Second algorithm: every cross-over at each of 20 001 κ points.
        let w0 = 2.0 * PI * 400.0;
        let tf =
            TransferFunction::new("L", &[1.0], &[1.0 / (w0 * w0), 0.02 / w0, 1.0, 0.0]).unwrap();
        let shape = Chain::new(vec![Block::rational("L", tf)]);
        let grid = FrequencyGrid::log_hz(1.0, 1e5, 2000).unwrap();
        let resp = SampledResponse::new(&shape, &grid).unwrap();
        let kp = 1.0 / shape.response(2.0 * PI * 100.0).norm();
        assert!(resp.gain_crossovers(&shape, kp).unwrap().len() > 1);
        let k = kappa_interval(&shape, &resp, kp, 2.0).unwrap().unwrap();
        assert!(k.pieces >= 2, "{k:?}");
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for i in 0..=20_000 {
            let kappa = 1.0 + i as f64 / 20_000.0;
            for c in resp.gain_crossovers(&shape, kp * kappa).unwrap() {
                lo = lo.min(c.pm_deg);
                hi = hi.max(c.pm_deg);
            }
        }
        assert!(
            k.pm_deg_min <= lo + 1e-12 && lo - k.pm_deg_min < 1e-3,
            "{k:?} vs {lo}"
        );
        assert!(
            k.pm_deg_max >= hi - 1e-12 && k.pm_deg_max - hi < 1e-3,
            "{k:?} vs {hi}"
        );
    }
}
