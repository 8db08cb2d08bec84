//! Constrained CgLp tuning, eq. (18)–(19) and an exact alternative (docs/method.md §6).
//!
//! Variables `(γ, fr, ff)` with `γ ∈ [γm, 1]`, `fr > ν·ff`, `ff < 𝒻M`. The search runs in
//! `(γ, ln ff, ln(fr/(ν ff)))`, where the coupled constraint becomes a box:
//! 1. a coarse full-factorial grid over the box (parallel over candidates with rayon);
//!    with the objective `𝒻c(1)` of the exact method, the grid is ranked by the objective,
//!    which is known before the phase-margin check over κ, and only the best candidates
//!    are checked until the starts are found (`Search::objective_bound`);
//! 2. compass (pattern) search — Kolda, Lewis & Torczon, SIAM Review 45 (2003) — from the
//!    [`SEARCH_STARTS`] best distinct grid points (a multi-start: each start climbs its own
//!    basin; the distinct optima and the gap between the best two are reported), halving
//!    the step down to a tolerance; a poll point whose objective cannot improve skips the
//!    phase-margin check (`Search::score_against`);
//! 3. the winner is re-evaluated on the full analysis grid and κ grid.
//!
//! Every step is deterministic: the result depends on no random seed.
//!
//! Methods:
//! - [`Method::Exact`]: Proposition 1 on the SIDF loop `𝒞1·C·P` (the SIDF does not depend
//!   on the gain, so `𝒦P = 1/(κ̄ |𝓛̂1(j𝓌B)|)`), feasible when eq. (7) holds and every phase
//!   margin over the κ grid lies in `[φm, φM]`. Objective `𝒻c(1)` or the mean `f̄c`.
//! - [`Method::Paper`]: the paper's eq. (18): maximise `𝒻c(1)` subject to the SIDF phase
//!   at `𝓌c(1)` and `β𝓌c(1)` in the band, `β = fc*(κ̄)/fc*(1)` from the linear design, then
//!   `𝒦P` by eq. (19) at `𝓌c(κ̄) ≈ β𝓌c(1)`. The κ-grid margins are reported, not imposed.

use rayon::prelude::*;
use serde::Serialize;
use std::f64::consts::PI;

use crate::closed_loop::block::Chain;
use crate::closed_loop::margins::SampledResponse;
use crate::design::cglp::Cglp;
use crate::design::proposition1::{
    band, kappa_crossovers, proposition1, sweep_kappa, Analysis, KappaCrossovers, KappaSweep,
    Requirements, PM_TOL_DEG,
};
use crate::error::{invalid, Error, Result};
use crate::lti::frequency::{hz, rad_s, FrequencyGrid};
use crate::numerics::pattern_search::{compass_against, improves};
use crate::progress::Progress;
use crate::reset::shaped::hosidf_with_trigger;

use super::shaped_tuning::{tune_shaped, ShapedConstraints, ShapingSearch};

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

/// The settings of eq. (18) and of the search.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TuningSettings {
    pub gamma_min: f64,
    pub nu: f64,
    pub ff_max_hz: f64,
    /// Lower end of the ff search range (Hz); default `ff_max_hz / 100`.
    pub ff_min_hz: f64,
    pub method: Method,
    pub objective: Objective,
    /// Optional limit on the nonlinearity (see [`NonlinearityLimit`]).
    pub nonlinearity: Option<NonlinearityLimit>,
    /// Tune a shaping filter in the reset trigger too, under the constraints of
    /// [`super::shaped_tuning`] (exact method only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shaping: Option<ShapingSearch>,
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
    /// Adds a nonlinearity limit (validated: a finite dB value, a positive frequency).
    pub fn with_nonlinearity_limit(
        mut self,
        max_h3_to_h1_db: f64,
        below_hz: Option<f64>,
    ) -> Result<Self> {
        crate::error::finite("cglp.max_h3_to_h1_db", max_h3_to_h1_db)?;
        if let Some(f) = below_hz {
            crate::limits::frequency_hz("cglp.nonlinearity_below_hz", f)?;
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
                "cglp.gamma_min",
                format!("must lie in [-1, 1), got {gamma_min}"),
            ));
        }
        if !(nu.is_finite() && nu > 0.0 && nu < 1.0) {
            return Err(invalid("cglp.nu", format!("must lie in (0, 1), got {nu}")));
        }
        crate::limits::frequency_hz("cglp.ff_max_hz", ff_max_hz)?;
        let ff_min_hz = ff_min_hz.unwrap_or(ff_max_hz / 100.0);
        crate::limits::frequency_hz("cglp.ff_min_hz", ff_min_hz)?;
        if ff_min_hz >= ff_max_hz {
            return Err(invalid(
                "cglp.ff_min_hz",
                format!("must be below ff_max_hz = {ff_max_hz}, got {ff_min_hz}"),
            ));
        }
        if method == Method::Paper && objective != Objective::FcNominal {
            return Err(invalid(
                "cglp.objective",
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
        })
    }
}

/// A tuned CgLp.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Tuned {
    pub cglp: Cglp,
    pub sweep: KappaSweep,
    pub method: Method,
    pub objective: Objective,
    /// Constraints at their bounds at the optimum (within a relative 1e-3).
    pub active_constraints: Vec<String>,
    /// Objective evaluations (each one a full SIDF-loop analysis).
    pub evaluations: usize,
    /// The local optima of the multi-start search.
    pub search: SearchReport,
    /// `β` of the paper's method (`None` for the exact method).
    pub beta: Option<f64>,
    /// The constraints of a shaped CgLp (two resets per period, the certificate over κ);
    /// `None` without a shaping filter.
    pub shaped_constraints: Option<ShapedConstraints>,
}

/// Everything fixed during the search: the linear part sampled once on a coarse grid.
pub struct Search<'a> {
    linear_shape: &'a Chain,
    req: &'a Requirements,
    coarse: Analysis,
    /// `ln|C·P|` and its unwrapped phase (rad) on the coarse grid.
    linear_ln_mag: Vec<f64>,
    linear_phase: Vec<f64>,
    settings: TuningSettings,
    beta: f64,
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
        let w = &analysis.grid.omega;
        let mut grid =
            FrequencyGrid::log_hz(hz(w[0]), hz(w[w.len() - 1]), search_points.min(w.len()))?;
        // Measured data bends at its own frequencies, a resonance within its width: the
        // search grid holds both, whatever its density.
        grid.omega
            .extend(linear_shape.measured_omega(w[0], w[w.len() - 1]));
        grid.omega
            .extend(linear_shape.resonance_omega(w[0], w[w.len() - 1]));
        grid.omega.sort_by(f64::total_cmp);
        grid.omega.dedup();
        let coarse = Analysis {
            grid,
            kappa_points: SEARCH_KAPPA_POINTS,
        };
        linear_shape.check_range(w[0], w[w.len() - 1])?;
        let linear = SampledResponse::new(linear_shape, &coarse.grid)?;
        Ok(Self {
            linear_shape,
            req,
            coarse,
            linear_ln_mag: linear.ln_mag,
            linear_phase: linear.phase,
            settings: *settings,
            beta: linear_fc.1 / linear_fc.0,
        })
    }

    /// The search's frequency grid (rad/s).
    pub(crate) fn coarse_omega(&self) -> &[f64] {
        &self.coarse.grid.omega
    }

    /// The objective (Hz) of the CgLp `(γ, fr, ff)` as the search sees it, `None` when it
    /// is infeasible or not a valid CgLp.
    pub fn objective(&self, gamma: f64, fr_hz: f64, ff_hz: f64) -> Option<f64> {
        let nu = self.settings.nu;
        self.score(&[gamma, ff_hz.ln(), (fr_hz / (nu * ff_hz)).ln()])
    }

    pub(crate) fn chain(&self, x: &[f64]) -> Option<(Cglp, Chain)> {
        let (gamma, fr, ff) = params(x, self.settings.nu);
        let mut c = Cglp::new(fr, ff, gamma, None).ok()?;
        if let Some((fz, fp)) = shaping_of(x) {
            c = c.with_shaping(fz, fp).ok()?;
        }
        let mut chain = c.chain().ok()?;
        chain
            .blocks
            .extend(self.linear_shape.blocks.iter().cloned());
        Some((c, chain))
    }

    /// The loop `cglp · C·P` on the coarse grid: the cached `ln|C·P|` and unwrapped phase
    /// of `C·P` plus those of the CgLp's SIDF, whose phase lies in (−180°, 180°) (a FORE
    /// and a lead: between −90° and +90°), so it needs no unwrapping.
    /// `chain` is the candidate's loop, the CgLp's blocks followed by `C·P`'s.
    pub(crate) fn sampled(&self, chain: &Chain) -> Option<SampledResponse> {
        let cglp = &chain.blocks[..chain.blocks.len() - self.linear_shape.blocks.len()];
        let w = &self.coarse.grid.omega;
        let mut ln_mag = Vec::with_capacity(w.len());
        let mut phase = Vec::with_capacity(w.len());
        for (i, &w) in w.iter().enumerate() {
            let c = cglp
                .iter()
                .fold(num_complex::Complex64::new(1.0, 0.0), |acc, b| {
                    acc * b.response(w)
                });
            ln_mag.push(0.5 * c.norm_sqr().ln() + self.linear_ln_mag[i]);
            phase.push(c.arg() + self.linear_phase[i]);
        }
        SampledResponse::from_log_polar(&self.coarse.grid, ln_mag, phase).ok()
    }

    /// Objective value (Hz) or `None` when infeasible.
    pub(crate) fn score(&self, x: &[f64]) -> Option<f64> {
        self.score_against(x, f64::NEG_INFINITY)
    }

    /// Whether [`Self::objective_bound`] skips a check that [`Self::score`] makes: with
    /// the exact method and the objective `𝒻c(1)`, the phase margins over κ.
    fn bound_is_partial(&self) -> bool {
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
        let value = match self.settings.method {
            Method::Exact => {
                let (kp, k) = self.exact_crossovers(&chain, &resp)?;
                let (fc1, fc_worst) = (hz(k.omega_c.0), hz(k.omega_c.1));
                if self.bound_is_partial() && !improves(fc1, beat) {
                    return None;
                }
                let m = k.interval(&chain, &resp)?;
                if !(self.req.pm_ok(m.pm_deg_min, PM_TOL_DEG)
                    && self.req.pm_ok(m.pm_deg_max, PM_TOL_DEG))
                {
                    return None;
                }
                let objective = match self.settings.objective {
                    Objective::FcNominal => fc1,
                    Objective::FcMean => {
                        sweep_kappa(&chain, &resp, kp, self.req, &self.coarse)
                            .ok()?
                            .fc_mean_hz
                    }
                };
                self.nonlinearity_ok(&chain, fc_worst)?;
                objective
            }
            Method::Paper => {
                let wc1 = paper_omega_c1_rad_s(&chain, &resp, self.req, self.beta)?;
                self.nonlinearity_ok(&chain, hz(self.beta * wc1))?;
                hz(wc1)
            }
        };
        improves(value, beat).then_some(value)
    }

    /// Steps 1–2 of Proposition 1 on the candidate's loop and its cross-overs at `κ = 1`
    /// and `κ̄`: `(KP, cross-overs)`, `None` when eq. (7) fails or a cross-over is missing.
    fn exact_crossovers(
        &self,
        chain: &Chain,
        resp: &SampledResponse,
    ) -> Option<(f64, KappaCrossovers)> {
        let b = band(chain, resp, self.req).ok()?;
        if b.kappa_bound < self.req.kappa_max {
            return None;
        }
        let k = kappa_crossovers(chain, resp, b.kp, self.req.kappa_max).ok()??;
        Some((b.kp, k))
    }

    /// `Some(())` when the nonlinearity limit (if any) holds up to `default_below_hz`.
    fn nonlinearity_ok(&self, chain: &Chain, default_below_hz: f64) -> Option<()> {
        let Some(lim) = self.settings.nonlinearity else {
            return Some(());
        };
        let w_max = rad_s(lim.below_hz.unwrap_or(default_below_hz));
        let worst = max_h3_to_h1_db(chain, &self.coarse.grid.omega, w_max).ok()?;
        (worst <= lim.max_h3_to_h1_db).then_some(())
    }
}

/// The paper's eq. (18) for fixed `(γ, fr, ff)`: the largest `𝓌c(1)` with the SIDF phase
/// at `𝓌c(1)` and `β𝓌c(1)` inside `[−180+φm, −180+φM]` (and `β𝓌c(1)` inside the grid).
/// The set `F` where the phase lies in the band is computed as intervals whose ends are
/// refined level crossings ([`SampledResponse::phase_in_band`], which also finds a band
/// entered and left between two grid points); the answer is the upper end of
/// `F ∩ F/β`, so it does not depend on the grid.
fn paper_omega_c1_rad_s(
    chain: &Chain,
    resp: &SampledResponse,
    req: &Requirements,
    beta: f64,
) -> Option<f64> {
    let (lo, hi) = (
        -PI + req.pm_min_deg.to_radians(),
        -PI + req.pm_max_deg.to_radians(),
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

/// Coarse analysis used during the search: the problem's frequency range at
/// `SEARCH_POINTS` log-spaced points, plus the measured frequencies of FRF blocks and nine
/// points across every lightly damped resonance of the fixed blocks
/// ([`Chain::resonance_omega`]); `SEARCH_KAPPA_POINTS` κ points where a κ grid is used (the
/// mean bandwidth). The grid only brackets: cross-overs, band edges and phase extremes are
/// refined, so the optimum is the same from 100 to 5000 points
/// (`tests/it/cglp_design.rs::tuned_optimum_does_not_depend_on_the_search_grid`).
pub const SEARCH_POINTS: usize = 100;
/// Compass searches from the best distinct grid points (the multi-start of the global search).
pub const SEARCH_STARTS: usize = 8;
pub const SEARCH_KAPPA_POINTS: usize = 21;

/// Tunes a CgLp in front of `linear_shape` (`C·P`). `linear_fc` are the linear design's
/// cross-overs `(fc*(1), fc*(κ̄))`, which give the paper's `β`.
pub fn tune(
    linear_shape: &Chain,
    req: &Requirements,
    analysis: &Analysis,
    settings: &TuningSettings,
    linear_fc: (f64, f64),
    progress: &dyn Progress,
) -> Result<Tuned> {
    tune_with_search_points(
        linear_shape,
        req,
        analysis,
        settings,
        linear_fc,
        SEARCH_POINTS,
        progress,
    )
}

/// [`tune`] with `search_points` frequencies in the search (instead of [`SEARCH_POINTS`]),
/// to show that the optimum does not depend on them.
pub fn tune_with_search_points(
    linear_shape: &Chain,
    req: &Requirements,
    analysis: &Analysis,
    settings: &TuningSettings,
    linear_fc: (f64, f64),
    search_points: usize,
    progress: &dyn Progress,
) -> Result<Tuned> {
    let ctx = Search::new(
        linear_shape,
        req,
        analysis,
        settings,
        linear_fc,
        search_points,
    )?;
    if let Some(shaping) = settings.shaping {
        if settings.method != Method::Exact {
            return Err(invalid(
                "cglp.shaping",
                "a shaping filter is tuned by the exact method only (method = \"exact\")",
            ));
        }
        let o = tune_shaped(
            &ctx,
            linear_shape,
            req,
            analysis,
            settings,
            shaping,
            progress,
        )?;
        progress.stage("final analysis");
        let sweep = proposition1(&o.chain, req, analysis)?.sweep;
        let mut active = active_constraints(&o.cglp, &o.chain, &sweep, req, settings, analysis)?;
        active.extend(o.constraints.active.iter().cloned());
        progress.finish();
        return Ok(Tuned {
            cglp: o.cglp,
            sweep,
            method: settings.method,
            objective: settings.objective,
            active_constraints: active,
            evaluations: o.evaluations,
            search: o.search,
            beta: None,
            shaped_constraints: Some(o.constraints),
        });
    }
    let space = SearchSpace::new(settings);
    let candidates = space.grid();
    // Progress: one step per grid candidate, REFINE_STEPS per compass start (its
    // evaluations, capped; the unused rest is counted when it ends).
    const REFINE_STEPS: u64 = 200;
    progress.start(candidates.len() as u64 + SEARCH_STARTS as u64 * REFINE_STEPS);
    progress.stage("grid search");
    let starts = grid_starts(&ctx, &candidates, &space.step, progress)?;
    progress.stage("local refinement");
    let f = |x: &[f64; 3], current: f64| ctx.score_against(x, current);
    let refined: Vec<(([f64; 3], f64), usize)> = starts
        .par_iter()
        .map(|(x0, f0)| {
            let mut n = 0;
            let r = compass_against(&f, *x0, *f0, space.lo, space.hi, space.step, 1e-4, &mut n);
            progress.advance(REFINE_STEPS.min(n as u64));
            (r, n)
        })
        .collect();
    let counted: u64 = refined.iter().map(|r| REFINE_STEPS.min(r.1 as u64)).sum();
    progress.advance(SEARCH_STARTS as u64 * REFINE_STEPS - counted);
    let evaluations = candidates.len() + refined.iter().map(|r| r.1).sum::<usize>();
    let search = SearchReport::new(&refined, &space.step, starts.len());
    let ((xbest, _), _) = refined
        .iter()
        .copied()
        .max_by(|a, b| a.0 .1.total_cmp(&b.0 .1))
        .expect("at least one start");
    let (cglp, chain) = ctx.chain(&xbest).expect("the optimum is a valid CgLp");
    progress.stage("final analysis");
    let (sweep, beta) = match settings.method {
        Method::Exact => (proposition1(&chain, req, analysis)?.sweep, None),
        Method::Paper => {
            let resp = SampledResponse::new(&chain, &analysis.grid)?;
            let wc1 = paper_omega_c1_rad_s(&chain, &resp, req, ctx.beta).ok_or_else(|| {
                Error::Design("the paper's phase constraint fails on the full grid".into())
            })?;
            let kp = 1.0 / (req.kappa_max * chain.response(ctx.beta * wc1).norm());
            (
                sweep_kappa(&chain, &resp, kp, req, analysis)?,
                Some(ctx.beta),
            )
        }
    };
    let active = active_constraints(&cglp, &chain, &sweep, req, settings, analysis)?;
    progress.finish();
    Ok(Tuned {
        cglp,
        sweep,
        method: settings.method,
        objective: settings.objective,
        active_constraints: active,
        evaluations,
        search,
        beta,
        shaped_constraints: None,
    })
}

/// Distinct local optima the multi-start search reached.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SearchReport {
    /// Compass searches started (the best distinct grid points).
    pub starts: usize,
    /// The objective (Hz) of each distinct local optimum, best first (starts that end
    /// within half a grid step of each other in every coordinate count once).
    pub basins_hz: Vec<f64>,
    /// `100·(best − second best)/best` over the distinct optima; 0 when every start ends
    /// at the same optimum.
    pub gap_to_second_pct: f64,
}

impl SearchReport {
    pub(crate) fn new<const N: usize>(
        refined: &[(([f64; N], f64), usize)],
        step: &[f64; N],
        starts: usize,
    ) -> Self {
        let mut ends: Vec<([f64; N], f64)> = refined.iter().map(|r| r.0).collect();
        ends.sort_by(|a, b| b.1.total_cmp(&a.1));
        let mut basins: Vec<([f64; N], f64)> = Vec::new();
        for e in ends {
            let same =
                |b: &([f64; N], f64)| (0..N).all(|d| (e.0[d] - b.0[d]).abs() <= 0.5 * step[d]);
            if !basins.iter().any(same) {
                basins.push(e);
            }
        }
        let basins_hz: Vec<f64> = basins.iter().map(|b| b.1).collect();
        let gap_to_second_pct = match basins_hz.as_slice() {
            [a, b, ..] => 100.0 * (a - b) / a,
            _ => 0.0,
        };
        Self {
            starts,
            basins_hz,
            gap_to_second_pct,
        }
    }
}

/// The search box over `(γ, ln ff, ln(fr/(ν ff)))` (and, for a shaped CgLp,
/// `(ln fz, ln(fp/fz))`) and its full-factorial grid.
pub(crate) struct SearchSpace<const N: usize> {
    pub(crate) lo: [f64; N],
    pub(crate) hi: [f64; N],
    /// Points per dimension of the grid.
    pub(crate) n: [usize; N],
    /// Grid step per dimension (the compass search's initial step).
    pub(crate) step: [f64; N],
}

impl SearchSpace<3> {
    fn new(settings: &TuningSettings) -> Self {
        let eps = 1e-9;
        let lo = [settings.gamma_min, settings.ff_min_hz.ln(), eps];
        let hi = [1.0, settings.ff_max_hz.ln() - eps, (1.0 / settings.nu).ln()];
        Self::from_box(lo, hi, [6usize, 16, 12])
    }
}

impl<const N: usize> SearchSpace<N> {
    pub(crate) fn from_box(lo: [f64; N], hi: [f64; N], n: [usize; N]) -> Self {
        let step = std::array::from_fn(|d| (hi[d] - lo[d]) / (n[d] - 1) as f64);
        Self { lo, hi, n, step }
    }

    /// Every grid point, the last dimension running fastest.
    pub(crate) fn grid(&self) -> Vec<[f64; N]> {
        let total: usize = self.n.iter().product();
        (0..total)
            .map(|mut k| {
                let mut x = [0.0; N];
                for d in (0..N).rev() {
                    let i = k % self.n[d];
                    k /= self.n[d];
                    x[d] =
                        self.lo[d] + (self.hi[d] - self.lo[d]) * i as f64 / (self.n[d] - 1) as f64;
                }
                x
            })
            .collect()
    }
}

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

/// The compass search's starts: the [`SEARCH_STARTS`] best distinct feasible grid points,
/// as [`distinct_starts`] takes them from [`grid_search`]. When the objective is known
/// before the phase-margin check ([`Search::objective_bound`]), the grid is ranked by it
/// and only the candidates [`distinct_starts`] would reach are checked, in that order (in
/// parallel batches whose verdicts are taken in order), so the starts are the same.
fn grid_starts(
    ctx: &Search<'_>,
    candidates: &[[f64; 3]],
    step: &[f64; 3],
    progress: &dyn Progress,
) -> Result<Vec<([f64; 3], f64)>> {
    if !ctx.bound_is_partial() {
        let scored = grid_search(ctx, candidates, progress)?;
        return Ok(distinct_starts(&scored, step, SEARCH_STARTS));
    }
    let ranked = rank(candidates, progress, |x| ctx.objective_bound(x));
    let (starts, _) =
        checked_distinct_starts(&ranked, step, ranked.len(), |x| ctx.score(x).is_some());
    if starts.is_empty() {
        return Err(no_feasible_grid_point());
    }
    Ok(starts)
}

/// What [`distinct_starts`] takes from the points of `ranked` (best first) that pass
/// `check`: up to [`SEARCH_STARTS`] points, each more than 1.5 grid steps from the ones
/// taken before it in some dimension. `check` runs in parallel batches on the candidates
/// in rank order, only on those not already too close to a taken point, and its verdicts
/// are taken in rank order, so the result is that of checking one by one. At most
/// `max_checks` checks; returns the starts and the checks made.
pub(crate) fn checked_distinct_starts<const N: usize>(
    ranked: &[([f64; N], f64)],
    step: &[f64; N],
    max_checks: usize,
    check: impl Fn(&[f64; N]) -> bool + Sync,
) -> (Vec<([f64; N], f64)>, usize) {
    let far = |s: &[f64; N], t: &[f64; N]| (0..N).any(|d| (s[d] - t[d]).abs() > 1.5 * step[d]);
    let batch = 2 * rayon::current_num_threads().max(1);
    let mut starts: Vec<([f64; N], f64)> = Vec::new();
    let (mut next, mut checked) = (0, 0);
    // Every pass checks at least one candidate or ends the scan: at most
    // `ranked.len()` passes.
    while starts.len() < SEARCH_STARTS && checked < max_checks && next < ranked.len() {
        let mut pending = Vec::with_capacity(batch);
        while pending.len() < batch && checked + pending.len() < max_checks && next < ranked.len() {
            let s = ranked[next];
            next += 1;
            if starts.iter().all(|t| far(&s.0, &t.0)) {
                pending.push(s);
            }
        }
        checked += pending.len();
        let ok: Vec<bool> = pending.par_iter().map(|s| check(&s.0)).collect();
        for (s, ok) in pending.into_iter().zip(ok) {
            if ok && starts.len() < SEARCH_STARTS && starts.iter().all(|t| far(&s.0, &t.0)) {
                starts.push(s);
            }
        }
    }
    (starts, checked)
}

fn no_feasible_grid_point() -> Error {
    Error::Design(
        "no CgLp on the search grid meets the constraints (phase-margin band over κ, \
         γ ≥ γm, fr > ν·ff, ff < ff_max_hz); relax them or change the linear part"
            .into(),
    )
}

/// `candidates` with a value of `value`, best first (ties broken by position, so the
/// result does not depend on the thread schedule); evaluated in parallel.
fn rank<const N: usize>(
    candidates: &[[f64; N]],
    progress: &dyn Progress,
    value: impl Fn(&[f64; N]) -> Option<f64> + Sync,
) -> Vec<([f64; N], f64)> {
    let mut scored: Vec<([f64; N], f64)> = candidates
        .par_iter()
        .filter_map(|x| {
            let s = value(x);
            progress.advance(1);
            s.map(|s| (*x, s))
        })
        .collect();
    scored.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.partial_cmp(&b.0).unwrap()));
    scored
}

/// Up to `count` of the best `scored` points that lie more than 1.5 grid steps apart in
/// some dimension from every point taken before them.
pub(crate) fn distinct_starts<const N: usize>(
    scored: &[([f64; N], f64)],
    step: &[f64; N],
    count: usize,
) -> Vec<([f64; N], f64)> {
    let mut starts: Vec<([f64; N], f64)> = Vec::new();
    for s in scored {
        let far = starts
            .iter()
            .all(|t| (0..N).any(|d| (s.0[d] - t.0[d]).abs() > 1.5 * step[d]));
        if far {
            starts.push(*s);
        }
        if starts.len() == count {
            break;
        }
    }
    starts
}

/// The constraints the optimum sits on (within 0.1 %, or 0.05 dB for the H3/H1 limit).
fn active_constraints(
    cglp: &Cglp,
    chain: &Chain,
    sweep: &KappaSweep,
    req: &Requirements,
    settings: &TuningSettings,
    analysis: &Analysis,
) -> Result<Vec<String>> {
    let mut active = Vec::new();
    let near = |a: f64, b: f64| (a - b).abs() <= 1e-3 * b.abs().max(1e-3);
    if near(cglp.gamma(), settings.gamma_min) {
        active.push("gamma >= gamma_min".to_string());
    }
    if near(cglp.fr_hz(), settings.nu * cglp.ff_hz()) {
        active.push("fr > nu*ff".to_string());
    }
    if near(cglp.ff_hz(), settings.ff_max_hz) {
        active.push("ff < ff_max_hz".to_string());
    }
    if near(sweep.pm_deg_max_over_kappa, req.pm_max_deg) {
        active.push("pm <= pm_max_deg".to_string());
    }
    if near(sweep.pm_deg_min_over_kappa, req.pm_min_deg) {
        active.push("pm >= pm_min_deg".to_string());
    }
    if let Some(lim) = settings.nonlinearity {
        let w_max = rad_s(lim.below_hz.unwrap_or(sweep.fc_hz.worst));
        let worst = max_h3_to_h1_db(chain, &analysis.grid.omega, w_max)?;
        if (worst - lim.max_h3_to_h1_db).abs() < 0.05 {
            active.push("h3/h1 <= max_h3_to_h1_db".to_string());
        }
    }
    Ok(active)
}
