//! Constrained CgLp tuning, eq. (18)–(19) and an exact alternative (docs/method.md §6).
//!
//! Variables `(γ, fr, ff)` with `γ ∈ [γm, 1]`, `fr > ν·ff`, `ff < 𝒻M`. The search runs in
//! `(γ, ln ff, ln(fr/(ν ff)))`, where the coupled constraint becomes a box:
//! 1. a coarse full-factorial grid over the box (parallel over candidates with rayon);
//! 2. compass (pattern) search — Kolda, Lewis & Torczon, SIAM Review 45 (2003) — from the
//!    [`SEARCH_STARTS`] best distinct grid points (a multi-start: each start climbs its own
//!    basin; the distinct optima and the gap between the best two are reported), halving
//!    the step down to a tolerance;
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
    band, kappa_interval, proposition1, sweep_kappa, Analysis, KappaSweep, Requirements, PM_TOL_DEG,
};
use crate::error::{invalid, Error, Result};
use crate::lti::frequency::{hz, rad_s, FrequencyGrid};
use crate::numerics::pattern_search::compass;
use crate::progress::Progress;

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
    let mut worst = f64::NEG_INFINITY;
    for &w in omega.iter().take_while(|&&w| w <= omega_max) {
        let at = reset.hosidf_at(w)?;
        let l1 = (at.harmonic(1)? * post.response(w) * pre.response(w)).norm();
        let l3 = (at.harmonic(3)? * post.response(3.0 * w) * pre.response(w)).norm();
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
fn params(x: &[f64; 3], nu: f64) -> (f64, f64, f64) {
    let ff = x[1].exp();
    (x[0], nu * ff * x[2].exp(), ff)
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

    /// The objective (Hz) of the CgLp `(γ, fr, ff)` as the search sees it, `None` when it
    /// is infeasible or not a valid CgLp.
    pub fn objective(&self, gamma: f64, fr_hz: f64, ff_hz: f64) -> Option<f64> {
        let nu = self.settings.nu;
        self.score(&[gamma, ff_hz.ln(), (fr_hz / (nu * ff_hz)).ln()])
    }

    fn chain(&self, x: &[f64; 3]) -> Option<(Cglp, Chain)> {
        let (gamma, fr, ff) = params(x, self.settings.nu);
        let c = Cglp::new(fr, ff, gamma, None).ok()?;
        let chain = c.chain().ok()?.then(self.linear_shape);
        Some((c, chain))
    }

    /// The loop `cglp · C·P` on the coarse grid: the cached `ln|C·P|` and unwrapped phase
    /// of `C·P` plus those of the CgLp's SIDF, whose phase lies in (−180°, 180°) (a FORE
    /// and a lead: between −90° and +90°), so it needs no unwrapping.
    /// `chain` is the candidate's loop, the CgLp's blocks followed by `C·P`'s.
    fn sampled(&self, chain: &Chain) -> Option<SampledResponse> {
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
    fn score(&self, x: &[f64; 3]) -> Option<f64> {
        let (_, chain) = self.chain(x)?;
        let resp = self.sampled(&chain)?;
        match self.settings.method {
            Method::Exact => {
                let b = band(&chain, &resp, self.req).ok()?;
                if b.kappa_bound < self.req.kappa_max {
                    return None;
                }
                let k = kappa_interval(&chain, &resp, b.kp, self.req.kappa_max).ok()??;
                if !(self.req.pm_ok(k.pm_deg_min, PM_TOL_DEG)
                    && self.req.pm_ok(k.pm_deg_max, PM_TOL_DEG))
                {
                    return None;
                }
                let (fc1, fc_worst) = (hz(k.omega_c.0), hz(k.omega_c.1));
                let objective = match self.settings.objective {
                    Objective::FcNominal => fc1,
                    Objective::FcMean => {
                        sweep_kappa(&chain, &resp, b.kp, self.req, &self.coarse)
                            .ok()?
                            .fc_mean_hz
                    }
                };
                self.nonlinearity_ok(&chain, fc_worst)?;
                Some(objective)
            }
            Method::Paper => {
                let wc1 = paper_omega_c1_rad_s(&chain, &resp, self.req, self.beta)?;
                self.nonlinearity_ok(&chain, hz(self.beta * wc1))?;
                Some(hz(wc1))
            }
        }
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
pub const SEARCH_POINTS: usize = 200;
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
    let space = SearchSpace::new(settings);
    let candidates = space.grid();
    // Progress: one step per grid candidate, REFINE_STEPS per compass start (its
    // evaluations, capped; the unused rest is counted when it ends).
    const REFINE_STEPS: u64 = 200;
    progress.start(candidates.len() as u64 + SEARCH_STARTS as u64 * REFINE_STEPS);
    progress.stage("grid search");
    let scored = grid_search(&ctx, &candidates, progress)?;
    let starts = distinct_starts(&scored, &space.step, SEARCH_STARTS);
    progress.stage("local refinement");
    let f = |x: &[f64; 3]| ctx.score(x);
    let refined: Vec<(([f64; 3], f64), usize)> = starts
        .par_iter()
        .map(|(x0, f0)| {
            let mut n = 0;
            let r = compass(&f, *x0, *f0, space.lo, space.hi, space.step, 1e-4, &mut n);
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
    fn new(refined: &[(([f64; 3], f64), usize)], step: &[f64; 3], starts: usize) -> Self {
        let mut ends: Vec<([f64; 3], f64)> = refined.iter().map(|r| r.0).collect();
        ends.sort_by(|a, b| b.1.total_cmp(&a.1));
        let mut basins: Vec<([f64; 3], f64)> = Vec::new();
        for e in ends {
            let same =
                |b: &([f64; 3], f64)| (0..3).all(|d| (e.0[d] - b.0[d]).abs() <= 0.5 * step[d]);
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

/// The search box over `(γ, ln ff, ln(fr/(ν ff)))` and its full-factorial grid.
struct SearchSpace {
    lo: [f64; 3],
    hi: [f64; 3],
    /// Points per dimension of the grid.
    n: [usize; 3],
    /// Grid step per dimension (the compass search's initial step).
    step: [f64; 3],
}

impl SearchSpace {
    fn new(settings: &TuningSettings) -> Self {
        let eps = 1e-9;
        let lo = [settings.gamma_min, settings.ff_min_hz.ln(), eps];
        let hi = [1.0, settings.ff_max_hz.ln() - eps, (1.0 / settings.nu).ln()];
        let n = [6usize, 16, 12];
        let step = [0, 1, 2].map(|d| (hi[d] - lo[d]) / (n[d] - 1) as f64);
        Self { lo, hi, n, step }
    }

    fn grid(&self) -> Vec<[f64; 3]> {
        let at = |i: usize, d: usize| {
            self.lo[d] + (self.hi[d] - self.lo[d]) * i as f64 / (self.n[d] - 1) as f64
        };
        let mut v = Vec::with_capacity(self.n.iter().product());
        for i in 0..self.n[0] {
            for j in 0..self.n[1] {
                for k in 0..self.n[2] {
                    v.push([at(i, 0), at(j, 1), at(k, 2)]);
                }
            }
        }
        v
    }
}

/// The feasible grid points with their objective, best first (ties broken by position,
/// so the result does not depend on the thread schedule).
fn grid_search(
    ctx: &Search<'_>,
    candidates: &[[f64; 3]],
    progress: &dyn Progress,
) -> Result<Vec<([f64; 3], f64)>> {
    let mut scored: Vec<([f64; 3], f64)> = candidates
        .par_iter()
        .filter_map(|x| {
            let s = ctx.score(x);
            progress.advance(1);
            s.map(|s| (*x, s))
        })
        .collect();
    if scored.is_empty() {
        return Err(Error::Design(
            "no CgLp on the search grid meets the constraints (phase-margin band over κ, \
             γ ≥ γm, fr > ν·ff, ff < ff_max_hz); relax them or change the linear part"
                .into(),
        ));
    }
    scored.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.partial_cmp(&b.0).unwrap()));
    Ok(scored)
}

/// Up to `count` of the best `scored` points that lie more than 1.5 grid steps apart in
/// some dimension from every point taken before them.
fn distinct_starts(
    scored: &[([f64; 3], f64)],
    step: &[f64; 3],
    count: usize,
) -> Vec<([f64; 3], f64)> {
    let mut starts: Vec<([f64; 3], f64)> = Vec::new();
    for s in scored {
        let far = starts
            .iter()
            .all(|t| (0..3).any(|d| (s.0[d] - t.0[d]).abs() > 1.5 * step[d]));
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
    if near(cglp.gamma, settings.gamma_min) {
        active.push("gamma >= gamma_min".to_string());
    }
    if near(cglp.fr_hz, settings.nu * cglp.ff_hz) {
        active.push("fr > nu*ff".to_string());
    }
    if near(cglp.ff_hz, settings.ff_max_hz) {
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
