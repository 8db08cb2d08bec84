//! What the CgLp tuners score (docs/method.md §6): their settings, the CgLp of a search
//! point, its objective and constraints on a coarse analysis (`Search`), and the grid
//! search over those points.

use serde::Serialize;
use std::f64::consts::PI;

use crate::closed_loop::block::{Block, Chain};
use crate::closed_loop::margins::SampledResponse;
use crate::design::cglp::Cglp;
use crate::design::proposition1::{
    band, kappa_crossovers, sweep_kappa, Analysis, KappaCrossovers, Requirements, PM_TOL_DEG,
};
use crate::error::{invalid, Error, Result};
use crate::lti::frequency::{hz, rad_s, FrequencyGrid};
use crate::lti::frf::Frf;
use crate::numerics::pattern_search::improves;
use crate::progress::Progress;
use crate::reset::shaped::hosidf_with_trigger;

use super::sampled_cglp::{SampledCglp, LANES};
use super::search::rank;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    Paper,
    Exact,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Objective {
    /// `𝒻c(1)`, the paper's.
    FcNominal,
    /// The mean bandwidth `f̄c` over `[1, κ̄]`.
    FcMean,
}

/// The paper's tuning constraints (Section 4.3): the least reset factor γm = 0.3, the
/// least ratio ν = 1/13 of fr to ff, and the largest ff 𝒻M = 7 kHz — the defaults of
/// `[cglp] mode = "optimize"` and the settings of the tool's own tuned CgLp.
pub const PAPER_GAMMA_MIN: f64 = 0.3;
/// See [`PAPER_GAMMA_MIN`].
pub const PAPER_NU: f64 = 1.0 / 13.0;
/// See [`PAPER_GAMMA_MIN`].
pub const PAPER_FF_MAX_HZ: f64 = 7000.0;

/// The settings of eq. (18) and of the search.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TuningSettings {
    gamma_min: f64,
    nu: f64,
    ff_max_hz: f64,
    /// Lower end of the ff search range (Hz); default `ff_max_hz / 100`.
    ff_min_hz: f64,
    method: Method,
    objective: Objective,
    /// Optional limit on the nonlinearity (see [`NonlinearityLimit`]).
    nonlinearity: Option<NonlinearityLimit>,
    /// Tune a shaping filter in the reset trigger too, under the constraints of
    /// [`super::shaped_tuning`] (exact method only).
    #[serde(skip_serializing_if = "Option::is_none")]
    shaping: Option<ShapingSearch>,
    /// Bounds on the describing functions' measured accuracy and the step overshoot
    /// ([`super::accuracy`]; exact method only).
    #[serde(skip_serializing_if = "Option::is_none")]
    accuracy: Option<super::accuracy_bounds::AccuracyBounds>,
}

/// Keeps the SIDF-based design valid: the third harmonic of the open loop stays below the
/// first by `max_h3_to_h1_db` (a negative number of dB) at every frequency up to
/// `below_hz` (default: the candidate's own `𝒻c(κ̄)`), i.e.
/// `max_{f ≤ below} |𝓛3(jω)|/|𝓛1(jω)| ≤ 10^(max_h3_to_h1_db/20)` with
/// `𝓛n = Hn(ω)·(blocks after the reset element)(jnω)` (KP and κ cancel in the ratio).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct NonlinearityLimit {
    pub max_h3_to_h1_db: f64,
    pub below_hz: Option<f64>,
}

/// Largest `|𝓛3|/|𝓛1|` (dB) of a chain with a reset element on `omega` up to `omega_max`.
pub fn max_h3_to_h1_db(chain: &Chain, omega: &[f64], omega_max: f64) -> Result<f64> {
    let Some((pre, reset, post)) = chain.split_at_reset()? else {
        return Ok(f64::NEG_INFINITY);
    };
    let trigger = chain.reset_trigger();
    let mut worst = f64::NEG_INFINITY;
    for &w in omega.iter().take_while(|&&w| w <= omega_max) {
        let (h1, h3) = match trigger {
            None => {
                let at = reset.hosidf_at(w)?;
                (at.harmonic(1)?, at.harmonic(3)?)
            }
            // A shaped trigger shifts the resets by ∠C_s(jω) (crate::reset::shaped).
            Some(cs) => {
                let h = hosidf_with_trigger(reset, w, cs.response(w).arg(), 3)?;
                (h[0], h[2])
            }
        };
        let l1 = (h1 * post.response(w) * pre.response(w)).norm();
        let l3 = (h3 * post.response(3.0 * w) * pre.response(w)).norm();
        worst = worst.max(20.0 * (l3 / l1).log10());
    }
    Ok(worst)
}

impl TuningSettings {
    pub fn gamma_min(&self) -> f64 {
        self.gamma_min
    }
    pub fn nu(&self) -> f64 {
        self.nu
    }
    pub fn ff_max_hz(&self) -> f64 {
        self.ff_max_hz
    }
    /// Lower end of the ff search range (Hz).
    pub fn ff_min_hz(&self) -> f64 {
        self.ff_min_hz
    }
    pub fn method(&self) -> Method {
        self.method
    }
    pub fn objective(&self) -> Objective {
        self.objective
    }
    pub fn nonlinearity(&self) -> Option<NonlinearityLimit> {
        self.nonlinearity
    }
    pub fn shaping(&self) -> Option<ShapingSearch> {
        self.shaping
    }
    pub fn accuracy(&self) -> Option<super::accuracy_bounds::AccuracyBounds> {
        self.accuracy
    }

    /// The same settings with accuracy bounds (`None`: none).
    ///
    /// # Errors
    /// Bounds with the paper's method: they are imposed by the exact method only.
    pub fn with_accuracy(
        mut self,
        bounds: Option<super::accuracy_bounds::AccuracyBounds>,
    ) -> Result<Self> {
        if let Some(b) = bounds {
            if self.method != Method::Exact {
                let key = if b.df_error_max_pct.is_some() {
                    "df_error_max_pct"
                } else {
                    "overshoot_max_pct"
                };
                return Err(invalid(
                    key,
                    "is imposed by the exact method only (method = \"exact\")",
                ));
            }
        }
        self.accuracy = bounds;
        Ok(self)
    }

    /// The same settings with a shaping filter tuned in the reset trigger (`None`: none).
    ///
    /// # Errors
    /// A shaping filter with the paper's method: it is tuned by the exact method only.
    pub fn with_shaping(mut self, shaping: Option<ShapingSearch>) -> Result<Self> {
        if shaping.is_some() && self.method != Method::Exact {
            return Err(invalid(
                "shaping",
                "is tuned by the exact method only (method = \"exact\")",
            ));
        }
        self.shaping = shaping;
        Ok(self)
    }

    /// The same constraints tuned by the paper's method (eq. 18, objective fc(1), no
    /// trigger filter), for the comparison beside an exact tuning.
    pub fn paper_method(&self) -> Self {
        Self {
            method: Method::Paper,
            objective: Objective::FcNominal,
            shaping: None,
            accuracy: None,
            ..*self
        }
    }

    /// Adds a nonlinearity limit (validated: a finite dB value, a positive frequency).
    pub fn with_nonlinearity_limit(
        mut self,
        max_h3_to_h1_db: f64,
        below_hz: Option<f64>,
    ) -> Result<Self> {
        crate::error::finite("max_h3_to_h1_db", max_h3_to_h1_db)?;
        if let Some(f) = below_hz {
            crate::limits::frequency_hz("nonlinearity_below_hz", f)?;
        }
        self.nonlinearity = Some(NonlinearityLimit {
            max_h3_to_h1_db,
            below_hz,
        });
        Ok(self)
    }

    pub fn new(
        gamma_min: f64,
        nu: f64,
        ff_max_hz: f64,
        ff_min_hz: Option<f64>,
        method: Method,
        objective: Objective,
    ) -> Result<Self> {
        if !(gamma_min.is_finite() && (-1.0..1.0).contains(&gamma_min)) {
            return Err(invalid(
                "gamma_min",
                format!("must lie in [-1, 1), got {gamma_min}"),
            ));
        }
        if !(nu.is_finite() && nu > 0.0 && nu < 1.0) {
            return Err(invalid("nu", format!("must lie in (0, 1), got {nu}")));
        }
        crate::limits::frequency_hz("ff_max_hz", ff_max_hz)?;
        let ff_min_hz = ff_min_hz.unwrap_or(ff_max_hz / 100.0);
        crate::limits::frequency_hz("ff_min_hz", ff_min_hz)?;
        if ff_min_hz >= ff_max_hz {
            return Err(invalid(
                "ff_min_hz",
                format!("must be below ff_max_hz = {ff_max_hz}, got {ff_min_hz}"),
            ));
        }
        if method == Method::Paper && objective != Objective::FcNominal {
            return Err(invalid(
                "objective",
                "the paper's method maximises fc(1) only; use method = \"exact\" for the mean",
            ));
        }
        Ok(Self {
            gamma_min,
            nu,
            ff_max_hz,
            ff_min_hz,
            method,
            objective,
            nonlinearity: None,
            shaping: None,
            accuracy: None,
        })
    }
}

/// The shaping-filter variables and the constraints that come with them (`[cglp]`
/// `shaping = "lead"`, docs/method.md §6). Frequencies in Hz.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ShapingSearch {
    /// Range of the zero `fz` of `C_s`.
    pub f_min_hz: f64,
    pub f_max_hz: f64,
    /// Largest `fp/fz` (≥ 1; 1 is no filter).
    pub ratio_max: f64,
    /// Two resets per period for sines from this frequency up to `fc(1)`; `None`: not
    /// required (a tuning bounded by `df_error_max_pct` instead, [`super::accuracy`]).
    pub resets_f_min_hz: Option<f64>,
}

impl ShapingSearch {
    /// Validated; errors name the argument (the configuration prefixes its section).
    pub fn new(
        f_min_hz: f64,
        f_max_hz: f64,
        ratio_max: f64,
        resets_f_min_hz: Option<f64>,
    ) -> Result<Self> {
        crate::limits::frequency_hz("shaping_f_min_hz", f_min_hz)?;
        crate::limits::frequency_hz("shaping_f_max_hz", f_max_hz)?;
        if let Some(f) = resets_f_min_hz {
            crate::limits::frequency_hz("resets_f_min_hz", f)?;
        }
        if f_min_hz >= f_max_hz {
            return Err(invalid(
                "shaping_f_min_hz",
                format!("must be below shaping_f_max_hz = {f_max_hz}, got {f_min_hz}"),
            ));
        }
        if !(ratio_max.is_finite() && ratio_max > 1.0 && ratio_max <= MAX_SHAPING_RATIO) {
            return Err(invalid(
                "shaping_ratio_max",
                format!("must lie in (1, {MAX_SHAPING_RATIO}], got {ratio_max}"),
            ));
        }
        Ok(Self {
            f_min_hz,
            f_max_hz,
            ratio_max,
            resets_f_min_hz,
        })
    }
}

/// Upper bound of `shaping_ratio_max` (a lead of more than two decades buys no phase a
/// describing function can be trusted with).
pub const MAX_SHAPING_RATIO: f64 = 100.0;

/// Everything fixed during the search: the linear part sampled once on a coarse grid.
pub struct Search<'a> {
    linear_shape: &'a Chain,
    req: &'a Requirements,
    coarse: Analysis,
    /// `ln|C·P|` and its unwrapped phase (rad) on the coarse grid.
    linear_ln_mag: Vec<f64>,
    linear_phase: Vec<f64>,
    /// `π/ω` on the coarse grid (the CgLp's SIDF needs it at every frequency).
    pi_over_omega: Vec<f64>,
    settings: TuningSettings,
    pub(crate) beta: f64,
    /// The other plant instances of a set (`C·P_m`, m ≥ 2; `linear_shape` is the first),
    /// each with `ln|C·P_m|` and its unwrapped phase on the coarse grid
    /// ([`Self::with_members`]); empty for one plant.
    members: Vec<SampledLinear>,
}

/// A member's linear loop shape `C·P_m` sampled on the search's coarse grid.
struct SampledLinear {
    shape: Chain,
    ln_mag: Vec<f64>,
    phase: Vec<f64>,
}

/// Maps the search box point `x = (γ, ln ff, ln(fr/(ν ff)))` to CgLp parameters.
fn params(x: &[f64], nu: f64) -> (f64, f64, f64) {
    let ff = x[1].exp();
    (x[0], nu * ff * x[2].exp(), ff)
}

/// The trigger filter of a five-dimensional search point `(…, ln fz, ln(fp/fz))`: `(fz, fp)`
/// in Hz; `None` for a three-dimensional point or `fp = fz` (no shaping filter).
fn shaping_of(x: &[f64]) -> Option<(f64, f64)> {
    // ln(fp/fz) = 0 is C_s = 1: the unshaped CgLp, built without a trigger filter.
    (x.len() == 5 && x[4] > 0.0).then(|| {
        let fz = x[3].exp();
        (fz, fz * x[4].exp())
    })
}

impl<'a> Search<'a> {
    /// The search's objective for `linear_shape` (`C·P`): the linear part sampled once on
    /// `search_points` log-spaced frequencies over the analysis range plus the measured
    /// frequencies of FRF blocks in it.
    ///
    /// # Errors
    /// The analysis range is outside measured data, or the grid is invalid.
    pub fn new(
        linear_shape: &'a Chain,
        req: &'a Requirements,
        analysis: &Analysis,
        settings: &TuningSettings,
        linear_fc: (f64, f64),
        search_points: usize,
    ) -> Result<Self> {
        let w = &analysis.grid().omega();
        // Measured data bends at its own frequencies, a resonance within its width: the
        // search grid holds both, whatever its density.
        let grid = FrequencyGrid::log_hz(hz(w[0]), hz(w[w.len() - 1]), search_points.min(w.len()))?
            .with_points(
                linear_shape
                    .measured_omega(w[0], w[w.len() - 1])
                    .into_iter()
                    .chain(linear_shape.resonance_omega(w[0], w[w.len() - 1])),
            );
        let coarse = Analysis::on_grid(grid, SEARCH_KAPPA_POINTS)?;
        linear_shape.check_range(w[0], w[w.len() - 1])?;
        let linear = SampledResponse::new(linear_shape, coarse.grid())?;
        let pi_over_omega = coarse.grid().omega().iter().map(|w| PI / w).collect();
        Ok(Self {
            pi_over_omega,
            linear_shape,
            req,
            coarse,
            linear_ln_mag: linear.ln_mag,
            linear_phase: linear.phase,
            settings: *settings,
            beta: linear_fc.1 / linear_fc.0,
            members: Vec::new(),
        })
    }

    /// The search over a set of plant instances: `members` are the other members' linear
    /// shapes `C·P_m` (the first is the `linear_shape` of [`Self::new`]). The exact
    /// method's candidate then takes `KP = min_m KP*_m` (Proposition 1 over the set,
    /// [`crate::design::frf_set`]), must keep every member × κ in the phase-margin band,
    /// and scores the least objective over the members (`𝒻c(1)`: the slowest member's
    /// cross-over at κ = 1, which for κ-scaled copies of one plant is `fc(1)` itself). The
    /// paper's method keeps its own rule on the first member.
    ///
    /// # Errors
    /// A member's response cannot be evaluated on the search grid.
    pub fn with_members(mut self, members: &[Chain]) -> Result<Self> {
        let w = self.coarse.grid().omega();
        for m in members {
            m.check_range(w[0], w[w.len() - 1])?;
            let r = SampledResponse::new(m, self.coarse.grid())?;
            self.members.push(SampledLinear {
                shape: m.clone(),
                ln_mag: r.ln_mag,
                phase: r.phase,
            });
        }
        Ok(self)
    }

    /// The search's frequency grid (rad/s).
    pub(crate) fn coarse_omega(&self) -> &[f64] {
        self.coarse.grid().omega()
    }

    /// The objective (Hz) of the CgLp `(γ, fr, ff)` as the search sees it, `None` when it
    /// is infeasible or not a valid CgLp.
    pub fn objective(&self, gamma: f64, fr_hz: f64, ff_hz: f64) -> Option<f64> {
        let nu = self.settings.nu;
        self.score(&[gamma, ff_hz.ln(), (fr_hz / (nu * ff_hz)).ln()])
    }

    /// An upper bound of [`Self::objective`] for the CgLp `(γ, fr, ff)`: equal to it
    /// whenever that is feasible, and without the phase-margin check over κ when that check
    /// does not change the objective (the exact method with `𝒻c(1)`), so an exhaustive
    /// search can rank candidates before the costly check; `None` when no bound is known.
    pub fn objective_upper_bound(&self, gamma: f64, fr_hz: f64, ff_hz: f64) -> Option<f64> {
        let nu = self.settings.nu;
        self.objective_bound(&[gamma, ff_hz.ln(), (fr_hz / (nu * ff_hz)).ln()])
    }

    /// [`Self::objective_upper_bound`] and [`Self::objective`] of the CgLp `(γ, fr, ff)`
    /// from one sampling of its loop (`(bound, objective)`), as the search along the edge
    /// takes them.
    pub fn objective_with_bound(
        &self,
        gamma: f64,
        fr_hz: f64,
        ff_hz: f64,
    ) -> (Option<f64>, Option<f64>) {
        let nu = self.settings.nu;
        let x = [gamma, ff_hz.ln(), (fr_hz / (nu * ff_hz)).ln()];
        self.bound_and_score_against(&x, f64::NEG_INFINITY)
    }

    pub(crate) fn chain(&self, x: &[f64]) -> Option<(Cglp, Chain)> {
        let (c, mut blocks) = self.cglp_blocks(x)?;
        blocks.extend(self.linear_shape.blocks.iter().cloned());
        Some((c, Chain::new(blocks)))
    }

    /// The phase events of the edge (docs/method.md §6, "Phase events"): every `s = ln ff`
    /// inside one of `windows` at which the loop with the CgLp at the search point
    /// `[gamma, s, r]` has, at a measured frequency of the data, a phase on a bound of the
    /// phase-margin band (`−180° + φm` or `−180° + φM`), ascending. The data's phase is
    /// interpolated linearly between its measured frequencies, so the loop's phase has its
    /// kinks there: a noisy wiggle's extremum sits at a measured frequency, and the
    /// feasible set changes abruptly (a band splits, its edge and KP jump) where such an
    /// extremum reaches a bound. The loop phase at each measured frequency is sampled every
    /// [`PHASE_EVENT_BRACKET_LN`] in `s` (the CgLp's phase varies on the scale of its own
    /// width, ln(1/ν) ≈ 2.6), every sign change bracketed and bisected to
    /// [`PHASE_EVENT_TOL_LN`]; no evaluation of the objective is needed. Empty without
    /// measured data.
    pub fn phase_events(&self, gamma: f64, r: f64, windows: &[(f64, f64)]) -> Vec<f64> {
        self.events(gamma, r, windows, false)
    }

    /// The [`Self::phase_events`] where a band splits or closes: those whose measured
    /// frequency is an extremum of the loop's phase among its neighbours in the data (at
    /// the event's `s`; the first and the last measured frequency always count). At any
    /// other event the crossing of the bound only passes through a measured frequency: the
    /// band's edge, KP and the cross-overs move continuously, and the feasible set does
    /// not change abruptly.
    pub fn band_split_events(&self, gamma: f64, r: f64, windows: &[(f64, f64)]) -> Vec<f64> {
        self.events(gamma, r, windows, true)
    }

    /// [`Self::phase_events`], only the band splits ([`Self::band_split_events`]) when
    /// `splits_only`.
    fn events(&self, gamma: f64, r: f64, windows: &[(f64, f64)], splits_only: bool) -> Vec<f64> {
        let w = self.coarse_omega();
        let knots: Vec<(f64, f64)> = self
            .linear_shape
            .measured_omega(w[0], w[w.len() - 1])
            .into_iter()
            .filter_map(|k| {
                let i = w.binary_search_by(|v| v.total_cmp(&k)).ok()?;
                Some((k, self.linear_phase[i]))
            })
            .collect();
        let levels = [self.req.pm_min_deg(), self.req.pm_max_deg()].map(|pm| -PI + pm.to_radians());
        let cglp_phase = |s: f64, omega: f64| -> Option<f64> {
            let (_, chain) = self.cglp_blocks(&[gamma, s, r])?;
            let c = chain
                .iter()
                .fold(num_complex::Complex64::new(1.0, 0.0), |acc, b| {
                    acc * b.response(omega)
                });
            Some(c.arg())
        };
        let mut events = Vec::new();
        for &(lo, hi) in windows {
            let n = (((hi - lo) / PHASE_EVENT_BRACKET_LN).ceil() as usize).max(1) + 1;
            let samples: Vec<f64> = (0..n)
                .map(|j| lo + (hi - lo) * j as f64 / (n - 1) as f64)
                .collect();
            // The CgLp's blocks at every sample, evaluated at every measured frequency.
            let blocks: Vec<Option<Vec<Block>>> = samples
                .iter()
                .map(|&s| self.cglp_blocks(&[gamma, s, r]).map(|(_, b)| b))
                .collect();
            for (ki, &(omega, linear)) in knots.iter().enumerate() {
                let phase: Vec<Option<f64>> = blocks
                    .iter()
                    .map(|b| {
                        b.as_ref().map(|b| {
                            b.iter()
                                .fold(num_complex::Complex64::new(1.0, 0.0), |acc, b| {
                                    acc * b.response(omega)
                                })
                                .arg()
                                + linear
                        })
                    })
                    .collect();
                for level in levels {
                    for j in 0..n - 1 {
                        let (Some(p0), Some(p1)) = (phase[j], phase[j + 1]) else {
                            continue;
                        };
                        if (p0 - level).signum() == (p1 - level).signum() {
                            continue;
                        }
                        let (mut a, mut b) = (samples[j], samples[j + 1]);
                        let below_at_a = p0 < level;
                        // Bisection: at most 64 halvings of a bracket of one sample step.
                        for _ in 0..64 {
                            if b - a <= PHASE_EVENT_TOL_LN {
                                break;
                            }
                            let m = 0.5 * (a + b);
                            match cglp_phase(m, omega) {
                                Some(p) if (p + linear < level) == below_at_a => a = m,
                                Some(_) => b = m,
                                None => break,
                            }
                        }
                        let e = 0.5 * (a + b);
                        let splits = || {
                            let (Some(prev), Some(next)) = (ki.checked_sub(1), knots.get(ki + 1))
                            else {
                                return true;
                            };
                            let at = |&(w, lin): &(f64, f64)| cglp_phase(e, w).map(|p| p + lin);
                            match (at(&knots[prev]), at(&knots[ki]), at(next)) {
                                (Some(p0), Some(p1), Some(p2)) => (p1 - p0) * (p2 - p1) <= 0.0,
                                _ => true,
                            }
                        };
                        if !splits_only || splits() {
                            events.push(e);
                        }
                    }
                }
            }
        }
        events.sort_by(f64::total_cmp);
        events.dedup_by(|a, b| (*a - *b).abs() <= PHASE_EVENT_TOL_LN);
        events
    }

    /// The CgLp of the search point `x` and its blocks alone (without `C·P`).
    fn cglp_blocks(&self, x: &[f64]) -> Option<(Cglp, Vec<Block>)> {
        let (gamma, fr, ff) = params(x, self.settings.nu);
        let mut c = Cglp::new(fr, ff, gamma, None).ok()?;
        if let Some((fz, fp)) = shaping_of(x) {
            c = c.with_shaping(fz, fp).ok()?;
        }
        let chain = c.chain().ok()?;
        Some((c, chain.blocks))
    }

    /// The loop `cglp · C·P` on the coarse grid: the cached `ln|C·P|` and unwrapped phase
    /// of `C·P` plus those of the CgLp's SIDF, whose phase lies in (−180°, 180°) (a FORE
    /// and a lead: between −90° and +90°), so it needs no unwrapping.
    /// `chain` is the candidate's loop, the CgLp's blocks followed by `C·P`'s.
    pub(crate) fn sampled(&self, chain: &Chain) -> Option<SampledResponse> {
        let cglp = &chain.blocks[..chain.blocks.len() - self.linear_shape.blocks.len()];
        self.sampled_with(cglp, &self.linear_ln_mag, &self.linear_phase)
    }

    /// The CgLp `cglp` (its blocks) in front of a linear part sampled as
    /// `(linear_ln_mag, linear_phase)` on the coarse grid.
    fn sampled_with(
        &self,
        cglp: &[Block],
        linear_ln_mag: &[f64],
        linear_phase: &[f64],
    ) -> Option<SampledResponse> {
        let w = &self.coarse.grid().omega();
        let n = w.len();
        let (mut ln_mag, mut phase) = (vec![0.0; n], vec![0.0; n]);
        let mut put = |i: usize, cglp_log_polar: Option<(f64, f64)>| {
            let (m, p) = cglp_log_polar.unwrap_or_else(|| {
                let c = cglp
                    .iter()
                    .fold(num_complex::Complex64::new(1.0, 0.0), |acc, b| {
                        acc * b.response(w[i])
                    });
                (0.5 * c.norm_sqr().ln(), c.arg())
            });
            ln_mag[i] = m + linear_ln_mag[i];
            phase[i] = p + linear_phase[i];
        };
        match SampledCglp::new(cglp) {
            // The frequencies in groups of `LANES`, the last group filled with its last one.
            Some(scalars) => {
                for start in (0..n).step_by(LANES) {
                    let at = |l: usize| (start + l).min(n - 1);
                    let lanes = scalars.log_polar(
                        std::array::from_fn(|l| w[at(l)]),
                        std::array::from_fn(|l| self.pi_over_omega[at(l)]),
                    );
                    for (l, v) in lanes.into_iter().enumerate().take(n - start) {
                        put(start + l, v);
                    }
                }
            }
            None => (0..n).for_each(|i| put(i, None)),
        }
        SampledResponse::from_log_polar(self.coarse.grid(), ln_mag, phase).ok()
    }

    /// Objective value (Hz) or `None` when infeasible.
    pub(crate) fn score(&self, x: &[f64]) -> Option<f64> {
        self.score_against(x, f64::NEG_INFINITY)
    }

    /// Whether [`Self::objective_bound`] skips a check that [`Self::score`] makes: with
    /// the exact method and the objective `𝒻c(1)`, the phase margins over κ.
    pub(crate) fn bound_is_partial(&self) -> bool {
        self.settings.method == Method::Exact && self.settings.objective == Objective::FcNominal
    }

    /// The objective of `x` as [`Self::score`] has it, without the phase-margin check over
    /// κ when [`Self::bound_is_partial`]: `Some(v)` with `v ≥ score(x)` whenever
    /// `score(x)` is `Some`, so candidates can be ranked before the costly check.
    pub(crate) fn objective_bound(&self, x: &[f64]) -> Option<f64> {
        if !self.bound_is_partial() {
            return self.score(x);
        }
        let (_, chain) = self.chain(x)?;
        let resp = self.sampled(&chain)?;
        let (_, k) = self.exact_crossovers(&chain, &resp)?;
        Some(hz(k.omega_c.0))
    }

    /// [`Self::score`] for a search that only accepts a value that [`improves`] on
    /// `beat`: `None` also for a feasible `x` whose objective does not, and when the
    /// objective `𝒻c(1)` is known before the phase-margin check over κ (the costly part of
    /// a candidate), that check is skipped for such an `x`.
    pub(crate) fn score_against(&self, x: &[f64], beat: f64) -> Option<f64> {
        let (_, chain) = self.chain(x)?;
        let resp = self.sampled(&chain)?;
        match self.settings.method {
            Method::Exact if !self.members.is_empty() => {
                let v = self.set_score(&chain, resp, beat)?;
                improves(v, beat).then_some(v)
            }
            Method::Exact => {
                let (kp, k) = self.exact_crossovers(&chain, &resp)?;
                self.exact_value(&chain, &resp, kp, &k, beat)
            }
            Method::Paper => {
                let wc1 = paper_omega_c1_rad_s(&chain, &resp, self.req, self.beta)?;
                self.nonlinearity_ok(&chain, hz(self.beta * wc1))?;
                let v = hz(wc1);
                improves(v, beat).then_some(v)
            }
        }
    }

    /// [`Self::objective_bound`] and [`Self::score_against`] of `x` together, from one
    /// sampling of its loop where the bound is partial and the loop is one (the exact
    /// method's `𝒻c(1)` without members): the two values the separate calls return.
    pub(crate) fn bound_and_score_against(
        &self,
        x: &[f64],
        beat: f64,
    ) -> (Option<f64>, Option<f64>) {
        if !self.bound_is_partial() || !self.members.is_empty() {
            return (self.objective_bound(x), self.score_against(x, beat));
        }
        let Some((_, chain)) = self.chain(x) else {
            return (None, None);
        };
        let Some(resp) = self.sampled(&chain) else {
            return (None, None);
        };
        let Some((kp, k)) = self.exact_crossovers(&chain, &resp) else {
            return (None, None);
        };
        let bound = hz(k.omega_c.0);
        (Some(bound), self.exact_value(&chain, &resp, kp, &k, beat))
    }

    /// The exact method's objective of one loop `chain` (sampled as `resp`, KP and
    /// cross-overs from [`Self::exact_crossovers`]) when it is feasible and [`improves`]
    /// on `beat` (checked before the margins over κ when [`Self::bound_is_partial`]).
    fn exact_value(
        &self,
        chain: &Chain,
        resp: &SampledResponse,
        kp: f64,
        k: &KappaCrossovers,
        beat: f64,
    ) -> Option<f64> {
        let (fc1, fc_worst) = (hz(k.omega_c.0), hz(k.omega_c.1));
        if self.bound_is_partial() && !improves(fc1, beat) {
            return None;
        }
        let m = k.interval(chain, resp)?;
        if !(self.req.pm_ok(m.pm_deg_min, PM_TOL_DEG) && self.req.pm_ok(m.pm_deg_max, PM_TOL_DEG)) {
            return None;
        }
        let objective = match self.settings.objective {
            Objective::FcNominal => fc1,
            Objective::FcMean => {
                sweep_kappa(chain, resp, kp, self.req, &self.coarse)
                    .ok()?
                    .fc_mean_hz
            }
        };
        self.nonlinearity_ok(chain, fc_worst)?;
        improves(objective, beat).then_some(objective)
    }

    /// The exact method's objective over the set ([`Self::with_members`]) of the candidate
    /// `chain` (the first member's loop, sampled as `resp`): `None` when a member fails
    /// eq. (7) or the band, or when the objective does not improve on `beat` (checked
    /// before the margins over κ when [`Self::bound_is_partial`]).
    fn set_score(&self, chain: &Chain, resp: SampledResponse, beat: f64) -> Option<f64> {
        let n_cglp = chain.blocks.len() - self.linear_shape.blocks.len();
        let cglp = &chain.blocks[..n_cglp];
        let mut loops = vec![(chain.clone(), resp)];
        for m in &self.members {
            let mut c = Chain::new(cglp.to_vec());
            c.blocks.extend(m.shape.blocks.iter().cloned());
            let r = self.sampled_with(cglp, &m.ln_mag, &m.phase)?;
            loops.push((c, r));
        }
        let kappa_max = self.req.kappa_max();
        let mut kp = f64::INFINITY;
        for (c, r) in &loops {
            let b = band(c, r, self.req).ok()?;
            if b.kappa_bound < kappa_max {
                return None;
            }
            kp = kp.min(b.kp);
        }
        let mut crossings = Vec::with_capacity(loops.len());
        for (c, r) in &loops {
            crossings.push(kappa_crossovers(c, r, kp, kappa_max).ok()??);
        }
        let fc1 = crossings
            .iter()
            .map(|k| hz(k.omega_c.0))
            .fold(f64::INFINITY, f64::min);
        if self.bound_is_partial() && !improves(fc1, beat) {
            return None;
        }
        for ((c, r), k) in loops.iter().zip(&crossings) {
            let m = k.interval(c, r)?;
            if !(self.req.pm_ok(m.pm_deg_min, PM_TOL_DEG)
                && self.req.pm_ok(m.pm_deg_max, PM_TOL_DEG))
            {
                return None;
            }
        }
        let objective = match self.settings.objective {
            Objective::FcNominal => fc1,
            Objective::FcMean => {
                let mut least = f64::INFINITY;
                for (c, r) in &loops {
                    let s = sweep_kappa(c, r, kp, self.req, &self.coarse).ok()?;
                    least = least.min(s.fc_mean_hz);
                }
                least
            }
        };
        let fc_worst = crossings
            .iter()
            .map(|k| hz(k.omega_c.1))
            .fold(0.0, f64::max);
        self.nonlinearity_ok(chain, fc_worst)?;
        Some(objective)
    }

    /// Steps 1–2 of Proposition 1 on the candidate's loop and its cross-overs at `κ = 1`
    /// and `κ̄`: `(KP, cross-overs)`, `None` when eq. (7) fails or a cross-over is missing.
    fn exact_crossovers(
        &self,
        chain: &Chain,
        resp: &SampledResponse,
    ) -> Option<(f64, KappaCrossovers)> {
        let b = band(chain, resp, self.req).ok()?;
        if b.kappa_bound < self.req.kappa_max() {
            return None;
        }
        let k = kappa_crossovers(chain, resp, b.kp, self.req.kappa_max()).ok()??;
        Some((b.kp, k))
    }

    /// `Some(())` when the nonlinearity limit (if any) holds up to `default_below_hz`.
    fn nonlinearity_ok(&self, chain: &Chain, default_below_hz: f64) -> Option<()> {
        let Some(lim) = self.settings.nonlinearity else {
            return Some(());
        };
        let w_max = rad_s(lim.below_hz.unwrap_or(default_below_hz));
        let worst = max_h3_to_h1_db(chain, self.coarse.grid().omega(), w_max).ok()?;
        (worst <= lim.max_h3_to_h1_db).then_some(())
    }
}

/// `chain` with every measured block replaced by its moving average over
/// `±half_width_ln` in `ln ω` (of `ln|G|` and of the unwrapped phase, at every measured
/// frequency, the window clipped at the ends of the data); `None` when the chain has no
/// measured block (nothing to smooth). The global search's smoothed objective
/// (docs/method.md §6): on a noisy FRF the phase noise makes the edge of the feasible set
/// jagged; the average keeps the plant's shape over the window and divides the noise's RMS
/// by about the square root of the samples in it. The average varies on the scale of the
/// window, so it is kept at measured frequencies at least `half_width_ln ·`
/// [`SMOOTHED_SPACING_FRACTION`] apart (and at both ends): a dense FRF's search on it then
/// samples a fraction of the data's frequencies.
pub(crate) fn smoothed_chain(chain: &Chain, half_width_ln: f64) -> Option<Chain> {
    let mut any = false;
    let blocks = chain
        .blocks
        .iter()
        .map(|b| match b {
            Block::Measured(frf) => {
                any = true;
                smoothed_frf(frf, half_width_ln).map_or_else(|| b.clone(), Block::Measured)
            }
            other => other.clone(),
        })
        .collect();
    any.then(|| Chain::new(blocks))
}

/// `chain` with every measured block that carries a fitted model
/// ([`crate::lti::frf::Frf::with_model`]) replaced by that model sampled at the measured
/// frequencies (the model kept with it, so the block still realises as before); `None` when
/// no block has a fit. The shaped tuner's search runs on it (issue 30; docs/method.md §6):
/// the noise of the data makes spurious favourable points, the fit has none, and the
/// methods that need a state space use the same model anyway.
pub(crate) fn fitted_chain(chain: &Chain) -> Option<Chain> {
    let mut any = false;
    let blocks = chain
        .blocks
        .iter()
        .map(|b| match b {
            Block::Measured(frf) => match frf.model().and_then(|m| sampled_fit(frf, m)) {
                Some(fitted) => {
                    any = true;
                    Block::Measured(fitted)
                }
                None => b.clone(),
            },
            other => other.clone(),
        })
        .collect();
    any.then(|| Chain::new(blocks))
}

/// The fitted model `model` of `frf` at its measured frequencies, the model attached
/// (`None` if refused, which a stable fit's finite samples never are).
fn sampled_fit(frf: &Frf, model: &crate::lti::fitted_model::FittedModel) -> Option<Frf> {
    let omega: Vec<f64> = frf.omega().collect();
    let values: Vec<num_complex::Complex64> = omega.iter().map(|&w| model.response(w)).collect();
    let f_hz: Vec<f64> = omega.iter().map(|&w| hz(w)).collect();
    Frf::new(&frf.name, &f_hz, &values)
        .ok()
        .map(|f| f.with_model(model.clone()))
}

/// The least spacing in `ln ω` of the frequencies a smoothed FRF keeps, as a fraction of
/// the window's half-width ([`smoothed_chain`]): four points per half-width. Measured on
/// the 306 members of docs/search_family.md against keeping every frequency: 28 tuned
/// values moved, by at most 5.0e-4 %, either way (0.5 moved 52, by at most 1.0e-3 %).
pub(crate) const SMOOTHED_SPACING_FRACTION: f64 = 0.25;

/// The moving average of [`smoothed_chain`] of one FRF (`None` if the result is refused,
/// which finite averages of valid samples never are).
fn smoothed_frf(frf: &Frf, half_width_ln: f64) -> Option<Frf> {
    let omega: Vec<f64> = frf.omega().collect();
    let u: Vec<f64> = omega.iter().map(|w| w.ln()).collect();
    let ln_mag: Vec<f64> = omega.iter().map(|&w| frf.response(w).norm().ln()).collect();
    let phase: Vec<f64> = omega.iter().map(|&w| frf.phase(w)).collect();
    let prefix = |v: &[f64]| {
        std::iter::once(0.0)
            .chain(v.iter().scan(0.0, |acc, x| {
                *acc += x;
                Some(*acc)
            }))
            .collect::<Vec<f64>>()
    };
    let (sm, sp) = (prefix(&ln_mag), prefix(&phase));
    let values: Vec<num_complex::Complex64> = u
        .iter()
        .map(|&ui| {
            let a = u.partition_point(|&x| x < ui - half_width_ln);
            let b = u.partition_point(|&x| x <= ui + half_width_ln);
            let n = (b - a) as f64;
            num_complex::Complex64::from_polar(((sm[b] - sm[a]) / n).exp(), (sp[b] - sp[a]) / n)
        })
        .collect();
    let spacing = half_width_ln * SMOOTHED_SPACING_FRACTION;
    let mut kept: Vec<usize> = Vec::with_capacity(u.len());
    for i in 0..u.len() {
        let last = kept.last().map_or(f64::NEG_INFINITY, |&k| u[k]);
        if u[i] - last >= spacing || i + 1 == u.len() {
            kept.push(i);
        }
    }
    let f_hz: Vec<f64> = kept.iter().map(|&i| hz(omega[i])).collect();
    let values: Vec<num_complex::Complex64> = kept.iter().map(|&i| values[i]).collect();
    let smooth = Frf::new(&frf.name, &f_hz, &values).ok()?;
    Some(match frf.model() {
        Some(m) => smooth.with_model(m.clone()),
        None => smooth,
    })
}

/// The paper's eq. (18) for fixed `(γ, fr, ff)`: the largest `𝓌c(1)` with the SIDF phase
/// at `𝓌c(1)` and `β𝓌c(1)` inside `[−180+φm, −180+φM]` (and `β𝓌c(1)` inside the grid).
/// The set `F` where the phase lies in the band is computed as intervals whose ends are
/// refined level crossings ([`SampledResponse::phase_in_band`], which also finds a band
/// entered and left between two grid points); the answer is the upper end of
/// `F ∩ F/β`, so it does not depend on the grid.
pub(crate) fn paper_omega_c1_rad_s(
    chain: &Chain,
    resp: &SampledResponse,
    req: &Requirements,
    beta: f64,
) -> Option<f64> {
    let (lo, hi) = (
        -PI + req.pm_min_deg().to_radians(),
        -PI + req.pm_max_deg().to_radians(),
    );
    let w_top = resp.omega[resp.omega.len() - 1] / beta;
    let f = resp.phase_in_band(chain, lo, hi).ok()?;
    let mut best: Option<f64> = None;
    for &(a, b) in &f {
        for &(c, d) in &f {
            // [a, b] ∩ [c/β, d/β] ∩ (0, w_top]
            let (l, u) = (a.max(c / beta), b.min(d / beta).min(w_top));
            if l <= u {
                best = Some(best.map_or(u, |x: f64| x.max(u)));
            }
        }
    }
    best
}

/// The phase events' bracketing step in `ln ff` ([`Search::phase_events`]).
pub const PHASE_EVENT_BRACKET_LN: f64 = 0.01;
/// The width in `ln ff` to which a phase event is bisected.
pub const PHASE_EVENT_TOL_LN: f64 = 1e-12;

/// Coarse analysis used during the search: the problem's frequency range at
/// `SEARCH_POINTS` log-spaced points, plus the measured frequencies of FRF blocks and nine
/// points across every lightly damped resonance of the fixed blocks
/// ([`Chain::resonance_omega`]); `SEARCH_KAPPA_POINTS` κ points where a κ grid is used (the
/// mean bandwidth). The grid only brackets: cross-overs, band edges and phase extremes are
/// refined, so the optimum is the same from 100 to 5000 points
/// (`tests/it/cglp_design.rs::tuned_optimum_does_not_depend_on_the_search_grid`).
pub const SEARCH_POINTS: usize = 100;
pub const SEARCH_KAPPA_POINTS: usize = 21;

/// The feasible grid points with their objective, best first (ties broken by position,
/// so the result does not depend on the thread schedule).
pub(crate) fn grid_search<const N: usize>(
    ctx: &Search<'_>,
    candidates: &[[f64; N]],
    progress: &dyn Progress,
) -> Result<Vec<([f64; N], f64)>> {
    let scored = rank(candidates, progress, |x| ctx.score(x));
    if scored.is_empty() {
        return Err(no_feasible_grid_point());
    }
    Ok(scored)
}

pub(crate) fn no_feasible_grid_point() -> Error {
    Error::Design(
        "no CgLp on the search grid meets the constraints (phase-margin band over κ, \
         γ ≥ γm, fr > ν·ff, ff < ff_max_hz); relax them or change the linear part"
            .into(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_complex::Complex64;

    /// Reference: [`SampledResponse::new`] on the candidate's whole loop (every block's
    /// `try_response` multiplied in complex arithmetic, the phase unwrapped along the
    /// grid). The search's sampling (the CgLp's scalars four frequencies at a time in SIMD
    /// lanes, added to the cached `ln|C·P|` and phase) gives the same ln-magnitude and
    /// phase to 1e-12 (neper, rad) at every frequency, on grids of 101 to 104 log-spaced
    /// points and the plant's resonance (every padding of the last group of lanes), for
    /// CgLps across the tuner's box.
    #[test]
    fn the_searchs_sampled_loop_is_the_loop() {
        use crate::lti::transfer_function::TransferFunction;
        let plant = Chain::new(vec![Block::rational(
            "P",
            TransferFunction::new("P", &[4e6], &[1.0, 80.0, 4e6]).unwrap(),
        )]);
        let req = Requirements::new(1.5, 30.0, 80.0).unwrap();
        let settings =
            TuningSettings::new(0.3, 0.1, 9000.0, None, Method::Exact, Objective::FcNominal)
                .unwrap();
        for points in 101..=104 {
            let analysis = Analysis::new(1.0, 1e4, points, 21).unwrap();
            let ctx =
                Search::new(&plant, &req, &analysis, &settings, (100.0, 150.0), points).unwrap();
            for x in [
                [0.3, 3000f64.ln(), 0.0],
                [-0.5, 200f64.ln(), 1.0],
                [0.9, 9000f64.ln(), 2.0],
            ] {
                let (_, chain) = ctx.chain(&x).unwrap();
                let fast = ctx.sampled(&chain).unwrap();
                let reference = SampledResponse::new(&chain, ctx.coarse.grid()).unwrap();
                let n = reference.ln_mag.len();
                assert_eq!(fast.ln_mag.len(), n);
                for i in 0..n {
                    let d = (fast.ln_mag[i] - reference.ln_mag[i])
                        .abs()
                        .max((fast.phase[i] - reference.phase[i]).abs());
                    assert!(d < 1e-12, "{points} points, x {x:?}, point {i}: {d:e}");
                }
            }
        }
    }

    #[test]
    fn smoothing_keeps_a_power_law_and_averages_alternating_noise() {
        // Reference (closed form): G = (jω)^(−3/2) has ln|G| linear in ln ω and a constant
        // phase, so a window symmetric in ln ω (log-spaced samples, away from the ends)
        // returns it exactly; a factor 1 ± 0.02 alternating from sample to sample averages
        // over a window of 5 samples (3 of one sign, 2 of the other) to within 0.02/5 of 1
        // in |G| (to first order; 0.0042 exactly).
        let n = 401;
        let f: Vec<f64> = (0..n)
            .map(|i| 10f64.powf(1.0 + 2.0 * i as f64 / 400.0))
            .collect();
        let g = |f: f64| Complex64::new(0.0, rad_s(f)).powf(-1.5);
        let noisy: Vec<Complex64> = f
            .iter()
            .enumerate()
            .map(|(i, &f)| g(f) * if i % 2 == 0 { 1.02 } else { 0.98 })
            .collect();
        let du = 2.0 * 10f64.ln() / 400.0;
        for (values, tol) in [
            (f.iter().map(|&f| g(f)).collect::<Vec<_>>(), 1e-9),
            (noisy, 4.5e-3),
        ] {
            let chain = Chain::new(vec![Block::Measured(Frf::new("g", &f, &values).unwrap())]);
            // Window ±2.5 samples: 5 samples, 2 of one sign and 3 of the other.
            let smooth = smoothed_chain(&chain, 2.5 * du).unwrap();
            for &fi in &f[10..n - 10] {
                let (a, b) = (smooth.response(rad_s(fi)), g(fi));
                assert!(((a / b).norm() - 1.0).abs() < tol, "{fi} Hz: {a} vs {b}");
                assert!((a / b).arg().abs() < 1e-9, "{fi} Hz: {a} vs {b}");
            }
        }
        assert!(smoothed_chain(&Chain::new(Vec::new()), 0.1).is_none());
    }

    /// Reference (closed form): a dense FRF of `G = (jω)^(−3/2)` (3 000 log-spaced points
    /// over three decades, spacing 0.0023 in ln ω), smoothed over ±0.06: the smoothed FRF
    /// keeps its first and last frequencies and others at least 0.06·0.25 = 0.015 apart:
    /// every 7th (7·0.0023 = 0.0161 ≥ 0.015 > 6·0.0023), 429 points, and the last, 430 in
    /// all; since ln|G| and the phase are linear in ln ω it still gives `G` at every one
    /// of the 3 000 frequencies, between its own points too.
    #[test]
    fn smoothing_keeps_a_dense_frf_at_the_windows_resolution() {
        let n = 3000;
        let f: Vec<f64> = (0..n)
            .map(|i| 10f64.powf(1.0 + 3.0 * i as f64 / (n - 1) as f64))
            .collect();
        let g = |f: f64| Complex64::new(0.0, rad_s(f)).powf(-1.5);
        let values: Vec<Complex64> = f.iter().map(|&f| g(f)).collect();
        let chain = Chain::new(vec![Block::Measured(Frf::new("g", &f, &values).unwrap())]);
        let half = 0.06;
        let smooth = smoothed_chain(&chain, half).unwrap();
        let Block::Measured(s) = &smooth.blocks[0] else {
            panic!("a measured block")
        };
        let kept: Vec<f64> = s.omega().collect();
        assert_eq!(kept.len(), 430);
        assert!((kept[0] - rad_s(f[0])).abs() <= 1e-9 * kept[0]);
        assert!((kept[kept.len() - 1] - rad_s(f[n - 1])).abs() <= 1e-9 * rad_s(f[n - 1]));
        let gaps: Vec<f64> = kept.windows(2).map(|p| (p[1] / p[0]).ln()).collect();
        let inner = &gaps[..gaps.len() - 1];
        assert!(inner
            .iter()
            .all(|&d| d >= half * SMOOTHED_SPACING_FRACTION - 1e-12));
        // The last point is kept whatever its distance; every step is below one spacing more.
        assert!(gaps
            .iter()
            .all(|&d| d < half * SMOOTHED_SPACING_FRACTION + 0.0024));
        for &fi in &f[40..n - 40] {
            let (a, b) = (smooth.response(rad_s(fi)), g(fi));
            assert!(((a / b).norm() - 1.0).abs() < 1e-9, "{fi} Hz: {a} vs {b}");
            assert!((a / b).arg().abs() < 1e-9, "{fi} Hz: {a} vs {b}");
        }
    }
}
