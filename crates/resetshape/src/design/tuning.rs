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
//! 3. with the exact method and the objective `𝒻c(1)` on measured data (a chain with an
//!    FRF block), a global stage on a *smoothed* objective: the FRF averaged over ±6 % in
//!    frequency (`smoothed_chain`), the grid ranked by its bound, its best feasible point
//!    climbed by a compass search — a point near which the noisy objective's best basin
//!    lies, however far from the multi-start's optima;
//! 4. with the exact method and the objective `𝒻c(1)`, a local densification around the
//!    best optimum, the smoothed objective's optimum and the second-best distinct one,
//!    each after the first against the best value found (`search::densify`): a grid four
//!    times finer over one grid step on either side, ranked by the objective bound, its
//!    best feasible point climbed by a compass search, re-centred until a round improves
//!    nothing — on a noisy measured FRF the multi-start stops in one of many shallow
//!    optima, and this walks to the better ones nearby;
//! 5. on measured data, a *search along the edge* `γ = γm`, `fr = ν ff` within ±0.3 in
//!    `ln ff` of the best point and of the smoothed optimum: 2 points per spacing of the
//!    measured frequencies and both sides of every *phase event* (where the loop's phase at
//!    a measured frequency reaches a bound of the band: a band splits there), the ends of
//!    the feasible runs between them bisected, the best that beats the best value found
//!    densified — a noisy FRF's feasible set has islands narrower than any grid step there
//!    (docs/method.md §6, "Feasible islands");
//! 6. the winner is re-evaluated on the full analysis grid and κ grid.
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

use crate::closed_loop::block::{Block, Chain};
use crate::closed_loop::margins::SampledResponse;
use crate::design::cglp::Cglp;
use crate::design::proposition1::{proposition1, sweep_kappa, Analysis, KappaSweep, Requirements};
use crate::error::{Error, Result};
use crate::lti::frequency::rad_s;
use crate::progress::{NoProgress, Progress};

use super::accuracy::{AccuracyConstraints, Gate};
use super::objective::{
    fitted_chain, grid_search, no_feasible_grid_point, paper_omega_c1_rad_s, smoothed_chain, Search,
};
pub use super::objective::{
    max_h3_to_h1_db, Method, NonlinearityLimit, Objective, ShapingSearch, TuningSettings,
    MAX_SHAPING_RATIO, SEARCH_KAPPA_POINTS, SEARCH_POINTS,
};
use super::search::{
    best_on_line, checked_distinct_starts, densify, distinct_starts, rank, refine_starts,
    SearchSpace,
};
pub use super::search::{SearchReport, SEARCH_STARTS};
use super::shaped_tuning::{tune_shaped, KpOnData, ShapedConstraints};
use crate::numerics::pattern_search::{compass_against, improves, rotating_against, RotatingPoll};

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
    /// How the result meets `df_error_max_pct` / `overshoot_max_pct`
    /// ([`super::accuracy`]); `None` without those bounds.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub accuracy: Option<AccuracyConstraints>,
    /// A shaped CgLp searched on the fitted model of measured data: where its KP came
    /// from (the margins are always the data's); `None` otherwise.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub kp_on_data: Option<KpOnDataReport>,
}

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
    tune_on(
        linear_shape,
        &[],
        None,
        req,
        analysis,
        settings,
        linear_fc,
        search_points,
        progress,
    )
}

/// [`tune`] over a set of plant instances (`kind = "frf_set"`, issue 30): `linear_shape`
/// is the first member's `C·P_1`, `members` the others' `C·P_m`. The exact method's
/// search scores each candidate over every member × κ ([`Search::with_members`]), and so
/// does the shaped tuner's search on the members' fitted loops; the shaped tuner's model
/// checks (two resets, certificate, LMI) and its KP on the data, the smoothed global stage,
/// the accuracy bounds, the paper's method and the final analysis (the returned `sweep`)
/// stay on the first member: the set's own KP and margins are Proposition 1 over the set
/// ([`crate::design::frf_set`]).
///
/// # Errors
/// As [`tune`], and a member that cannot be evaluated on the search grid.
pub fn tune_over_members(
    linear_shape: &Chain,
    members: &[Chain],
    req: &Requirements,
    analysis: &Analysis,
    settings: &TuningSettings,
    linear_fc: (f64, f64),
    progress: &dyn Progress,
) -> Result<Tuned> {
    tune_on(
        linear_shape,
        members,
        None,
        req,
        analysis,
        settings,
        linear_fc,
        SEARCH_POINTS,
        progress,
    )
}

/// [`tune`] on the loop a target runs: the phase-margin band, the objective and KP on
/// `C·P·F` with `sampling` the blocks of `F` of the sampled loop
/// ([`crate::export::sampled_loop::tune_for_target`], which builds it); the certificates
/// of a shaped CgLp and the accuracy bounds, which need a state-space model, stay on the
/// continuous `linear_shape` (`C·P`). `linear_fc` are the cross-overs of the linear design
/// on the same sampled loop.
pub fn tune_sampled(
    linear_shape: &Chain,
    sampling: &[Block],
    req: &Requirements,
    analysis: &Analysis,
    settings: &TuningSettings,
    linear_fc: (f64, f64),
    progress: &dyn Progress,
) -> Result<Tuned> {
    tune_on(
        linear_shape,
        &[],
        Some(sampling),
        req,
        analysis,
        settings,
        linear_fc,
        SEARCH_POINTS,
        progress,
    )
}

/// The tuner of the module doc on `linear_shape` (and the further plant instances
/// `members`, [`tune_over_members`]) times `sampling` (if any, [`tune_sampled`]).
#[allow(clippy::too_many_arguments)]
fn tune_on(
    linear_shape: &Chain,
    members: &[Chain],
    sampling: Option<&[Block]>,
    req: &Requirements,
    analysis: &Analysis,
    settings: &TuningSettings,
    linear_fc: (f64, f64),
    search_points: usize,
    progress: &dyn Progress,
) -> Result<Tuned> {
    let with_sampling = |c: Chain| match sampling {
        Some(blocks) => blocks.iter().fold(c, |c, b| c.with(b.clone())),
        None => c,
    };
    let search_shape = with_sampling(linear_shape.clone());
    let member_shapes: Vec<Chain> = members.iter().cloned().map(with_sampling).collect();
    let ctx = Search::new(
        &search_shape,
        req,
        analysis,
        settings,
        linear_fc,
        search_points,
    )?
    .with_members(&member_shapes)?;
    // A shaping filter comes with the exact method (TuningSettings::with_shaping).
    if let Some(shaping) = settings.shaping() {
        // On measured data the search, KP and the checks that need a model run on the
        // fitted model; the margins and cross-overs are those of the data at that KP
        // (docs/method.md §6.1, "On measured data").
        // With a target, the fit's search runs on the fitted loop times the same sampling
        // blocks as the data's; the certificates on the continuous fitted loop.
        let fitted = fitted_chain(linear_shape);
        let fitted_search = fitted.clone().map(with_sampling);
        // A set: the fit's search scores every member's fitted loop, as the exact tuner
        // scores every member's data (`Search::with_members`).
        let fitted_ctx = match &fitted_search {
            Some(f) => {
                let fitted_members: Vec<Chain> = members
                    .iter()
                    .map(|m| fitted_chain(m).map(with_sampling))
                    .collect::<Option<_>>()
                    .ok_or_else(|| {
                        Error::Design("a member of the set has no fitted model".into())
                    })?;
                Some(
                    Search::new(f, req, analysis, settings, linear_fc, search_points)?
                        .with_members(&fitted_members)?,
                )
            }
            None => None,
        };
        let (sctx, shape) = match (&fitted_ctx, &fitted) {
            (Some(c), Some(f)) => (c, f),
            _ => (&ctx, linear_shape),
        };
        // KP on the data (issue 30): the fit's KP where the data's κ sweep at it keeps
        // the band, else the nearest KP where it does; the optima's constraints are
        // checked at it, and it is the KP the design reports.
        let fit_search_shape = fitted_search.as_ref().unwrap_or(shape);
        let on_data = |cglp: &Cglp| -> Result<(KappaSweep, KpOnDataReport)> {
            let c = cglp.chain()?;
            let fit_kp = proposition1(&c.then(fit_search_shape), req, analysis)?
                .sweep
                .kp;
            kp_on_data(&c.then(&search_shape), fit_kp, req, analysis)
        };
        let kp_on = |cglp: &Cglp| match on_data(cglp) {
            Ok((s, r)) if r != KpOnDataReport::NotRobustOnData => Some((s.kp, s.fc_hz.nominal)),
            _ => None,
        };
        let o = tune_shaped(
            sctx,
            shape,
            req,
            analysis,
            settings,
            shaping,
            fitted.is_some().then_some(&kp_on as &KpOnData<'_>),
            progress,
        )?;
        progress.stage("final analysis");
        let mut sweep = proposition1(&o.chain, req, analysis)?.sweep;
        let mut shape_from_fit = None;
        if fitted.is_some() {
            let (s, r) = on_data(&o.cglp)?;
            sweep = s;
            shape_from_fit = Some(r);
        }
        let mut active = active_constraints(&o.cglp, &o.chain, &sweep, req, settings, analysis)?;
        active.extend(o.constraints.active.iter().cloned());
        progress.finish();
        return Ok(Tuned {
            cglp: o.cglp,
            sweep,
            method: settings.method(),
            objective: settings.objective(),
            active_constraints: active,
            evaluations: o.evaluations,
            search: o.search,
            beta: None,
            shaped_constraints: Some(o.constraints),
            accuracy: o.accuracy,
            kp_on_data: shape_from_fit,
        });
    }
    let space = unshaped_space(settings);
    let candidates = space.grid();
    // Progress: one step per grid candidate, REFINE_STEPS per compass start (its
    // evaluations, capped; the unused rest is counted when it ends).
    const REFINE_STEPS: u64 = 200;
    progress.start(candidates.len() as u64 + SEARCH_STARTS as u64 * REFINE_STEPS);
    // The accuracy bounds (super::accuracy): the quick check for a start and for a point
    // the search would accept, the dense one on the optima at the end.
    let gate = Gate::new(&ctx, linear_shape, req, analysis, settings.accuracy())?;
    let quick_why = |x: &[f64; 3]| gate.as_ref().map_or(Ok(()), |g| g.quick(x));
    let quick = |x: &[f64; 3]| quick_why(x).is_ok();
    progress.stage("grid search");
    let starts = grid_starts(
        &ctx,
        &candidates,
        &space.step,
        gate.as_ref().map(|_| &quick_why as &Accept<'_>),
        progress,
    )?;
    progress.stage("local refinement");
    let f = |x: &[f64; 3], current: f64| {
        let v = ctx.score_against(x, current)?;
        (!improves(v, current) || quick(x)).then_some(v)
    };
    let refined = refine_starts(&f, &starts, &space, REFINE_STEPS, progress);
    let mut evaluations = candidates.len() + refined.iter().map(|r| r.1).sum::<usize>();
    let search = SearchReport::new(&refined, &space.step, starts.len());
    let ends: Vec<([f64; 3], f64)> = refined.iter().map(|r| r.0).collect();
    let optima = distinct_optima(&ends, &space.step);
    // Only where the objective can be bounded before the costly check (the exact method
    // with the objective fc(1)); the other objectives keep the multi-start's optimum.
    let xbest = if ctx.bound_is_partial() {
        let mut smoothed = None;
        // A global stage for measured data, whose noise makes the edge of the feasible set
        // jagged (docs/method.md §6); a model's landscape keeps the multi-start's.
        let smooth = smoothed_chain(linear_shape, SMOOTHING_HALF_WIDTH_LN).map(with_sampling);
        let sctx = match &smooth {
            Some(s) => Some(Search::new(
                s,
                req,
                analysis,
                settings,
                linear_fc,
                search_points,
            )?),
            None => None,
        };
        if let Some(sctx) = &sctx {
            progress.stage("smoothed search");
            if let Some((x, n)) = smoothed_optimum(sctx, &candidates, &space) {
                evaluations += n;
                smoothed = Some(x);
            }
        }
        progress.stage("local densification");
        let bound = |x: &[f64; 3]| ctx.objective_bound(x);
        // The best optimum, the smoothed objective's optimum and the next distinct optimum,
        // each after the first challenged against the best value found so far: a local
        // grid point that beats it moves the best there.
        let mut centres: Vec<([f64; 3], f64)> =
            optima.iter().copied().take(DENSIFY_CENTRES).collect();
        if let Some(x) = smoothed {
            centres.insert(1, (x, f64::NEG_INFINITY));
        }
        let mut best = centres[0];
        for (k, c) in centres.into_iter().enumerate() {
            let ((x, v), n) = densify(
                &f,
                &bound,
                (c.0, if k == 0 { c.1 } else { best.1 }),
                &space,
                DENSIFY_FINE,
                DENSIFY_RADIUS,
                DENSIFY_ROUNDS,
            );
            evaluations += n;
            if k == 0 || v > best.1 {
                best = (x, v);
            }
        }
        // The edge where the CgLp's own constraints both bind, searched at its phase events
        // and the ends of its feasible runs: a feasible island of the noisy landscape there
        // is narrower than any grid step (docs/method.md §6, "Feasible islands").
        if let Some(spacing) = measured_spacing_ln(linear_shape, analysis) {
            progress.stage("polish on the best point's γ");
            let (polished, n) = face_polish(&f, best, &space);
            evaluations += n;
            best = polished;
            progress.stage("search along the edge");
            let on_edge =
                |x: &[f64; 3]| x[0] - space.lo[0] <= EDGE_TOL && x[2] - space.lo[2] <= EDGE_TOL;
            let centres: Vec<f64> = std::iter::once(best.0[1])
                .chain(smoothed.map(|x| x[1]))
                .chain(optima.iter().filter(|o| on_edge(&o.0)).map(|o| o.0[1]))
                .collect();
            let mut windows = edge_windows(&space, &centres);
            if let Some(sctx) = &sctx {
                let (beyond, n) = smoothed_edge_windows(sctx, &space, best.1);
                evaluations += n;
                windows = merged_windows(windows.into_iter().chain(beyond).collect());
            }
            let max_points = edge_max_points(ctx.coarse_omega().len());
            let mut edge = edge_candidates(&space, spacing, &windows, max_points);
            edge.extend(phase_event_candidates(
                &ctx, &space, spacing, &windows, max_points,
            ));
            edge.sort_by(|a, b| a[1].total_cmp(&b[1]));
            edge.dedup();
            let both = |x: &[f64; 3], current: f64| {
                let (b, v) = ctx.bound_and_score_against(x, current);
                (b, v.filter(|&v| !improves(v, current) || quick(x)))
            };
            let (found, n) = best_on_line(&f, &both, &edge, best.1, EDGE_BISECTIONS);
            evaluations += n;
            if let Some(start) = found {
                let (climbed, n) = densify(
                    &f,
                    &bound,
                    start,
                    &space,
                    DENSIFY_FINE,
                    DENSIFY_RADIUS,
                    DENSIFY_ROUNDS,
                );
                evaluations += n;
                best = climbed;
            }
        }
        best
    } else {
        optima[0]
    };
    let (xbest, accuracy) = match &gate {
        None => (xbest.0, None),
        Some(g) => {
            let mut optima: Vec<([f64; 3], f64)> = std::iter::once(xbest)
                .chain(optima.iter().copied())
                .collect();
            optima.sort_by(|a, b| b.1.total_cmp(&a.1));
            optima.dedup_by(|a, b| (0..3).all(|d| (a.0[d] - b.0[d]).abs() <= 0.5 * space.step[d]));
            progress.stage("accuracy bounds of the optima");
            let (x, a) = g.first_passing(&optima).expect("at least one optimum");
            (x, Some(a))
        }
    };
    let (cglp, chain) = ctx.chain(&xbest).expect("the optimum is a valid CgLp");
    progress.stage("final analysis");
    let (sweep, beta) = match settings.method() {
        Method::Exact => (proposition1(&chain, req, analysis)?.sweep, None),
        Method::Paper => {
            let resp = SampledResponse::new(&chain, analysis.grid())?;
            let wc1 = paper_omega_c1_rad_s(&chain, &resp, req, ctx.beta).ok_or_else(|| {
                Error::Design("the paper's phase constraint fails on the full grid".into())
            })?;
            let mag = chain.response(ctx.beta * wc1).norm();
            let kp = crate::limits::designed_gain(1.0 / (req.kappa_max() * mag), mag)?;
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
        method: settings.method(),
        objective: settings.objective(),
        active_constraints: active,
        evaluations,
        search,
        beta,
        shaped_constraints: None,
        accuracy,
        kp_on_data: None,
    })
}

/// Where a shaped CgLp searched on the fitted model of measured data takes its KP
/// (docs/method.md §6.1, "On measured data"; JSON `kp_from`). The margins shown are always
/// the data's.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kp_from", rename_all = "snake_case")]
pub enum KpOnDataReport {
    /// The fit's KP (Proposition 1 on the fitted loop); the data's κ sweep at it keeps the
    /// band.
    Fit,
    /// The data's κ sweep leaves the band at the fit's KP `kp_fit`: KP is the nearest
    /// (in ratio) at which it keeps the band, `change_pct` from `kp_fit`.
    Data { kp_fit: f64, change_pct: f64 },
    /// No KP within ±[`KP_SCAN_RANGE`] of the fit's keeps the data's sweep in the band:
    /// the fit's KP, not robust on the data.
    NotRobustOnData,
}

/// How far from the fit's KP [`kp_on_data`] looks for a KP the data admit (relative), and
/// its step: 0.05 % steps to ±10 %, each edge then bisected to 1e-9.
pub const KP_SCAN_RANGE: f64 = 0.10;
const KP_SCAN_STEP: f64 = 5e-4;

/// The KP of the data's loop `on_data` for a shaped CgLp searched on the fitted model:
/// the fit's `fit_kp` when the data's κ sweep at it keeps the band, else the nearest KP
/// (stepping outwards in both directions, the edge of the admissible interval bisected)
/// where it does, else `fit_kp` ([`KpOnDataReport`]). Proposition 1 on the data itself is
/// not used: its band edge is the noisy phase's, and its KP left the band on a noisy
/// P-621 FRF (docs/method.md §6.1).
///
/// # Errors
/// The data's loop cannot be evaluated on the analysis grid.
fn kp_on_data(
    on_data: &Chain,
    fit_kp: f64,
    req: &Requirements,
    analysis: &Analysis,
) -> Result<(KappaSweep, KpOnDataReport)> {
    let resp = SampledResponse::new(on_data, analysis.grid())?;
    let at = |kp: f64| sweep_kappa(on_data, &resp, kp, req, analysis);
    let at_fit = at(fit_kp)?;
    if at_fit.robust {
        return Ok((at_fit, KpOnDataReport::Fit));
    }
    let steps = (KP_SCAN_RANGE / KP_SCAN_STEP).round() as usize;
    for k in 1..=steps {
        for sign in [-1.0, 1.0] {
            let ratio = |k: f64| 1.0 + sign * k * KP_SCAN_STEP;
            if !at(fit_kp * ratio(k as f64))?.robust {
                continue;
            }
            // Bisect between the last step outside the band and this one.
            let (mut out, mut inside) = ((k - 1) as f64, k as f64);
            while inside - out > 1e-9 / KP_SCAN_STEP {
                let mid = 0.5 * (out + inside);
                if at(fit_kp * ratio(mid))?.robust {
                    inside = mid;
                } else {
                    out = mid;
                }
            }
            let kp = fit_kp * ratio(inside);
            return Ok((
                at(kp)?,
                KpOnDataReport::Data {
                    kp_fit: fit_kp,
                    change_pct: 100.0 * (kp / fit_kp - 1.0),
                },
            ));
        }
    }
    Ok((at_fit, KpOnDataReport::NotRobustOnData))
}

/// The second stage (docs/method.md §6, `search::densify`): a local grid of `DENSIFY_FINE`
/// points per grid step, `DENSIFY_RADIUS` grid steps on either side of the best optimum,
/// re-centred on every improvement, at most `DENSIFY_ROUNDS` times. On a noisy measured
/// FRF the multi-start stops in one of many shallow optima; the local grid sees the
/// better ones nearby, and the rounds walk to them (tests/it/search_family.rs).
const DENSIFY_FINE: usize = 4;
const DENSIFY_RADIUS: usize = 1;
const DENSIFY_ROUNDS: usize = 10;
/// Distinct optima of the multi-start densified around, best first (a third one found
/// nothing more on the family of tests/it/search_family.rs and cost 15 % more).
const DENSIFY_CENTRES: usize = 2;

/// The distinct optima among `ends`, best first: an optimum within half a grid step of a
/// better one in every coordinate is the same basin (as [`SearchReport`] counts them).
fn distinct_optima(ends: &[([f64; 3], f64)], step: &[f64; 3]) -> Vec<([f64; 3], f64)> {
    let mut ends = ends.to_vec();
    ends.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.partial_cmp(&b.0).unwrap()));
    let mut out: Vec<([f64; 3], f64)> = Vec::new();
    for e in ends {
        if !out
            .iter()
            .any(|b| (0..3).all(|d| (e.0[d] - b.0[d]).abs() <= 0.5 * step[d]))
        {
            out.push(e);
        }
    }
    out
}

/// The search along the edge (docs/method.md §6, "Feasible islands"): points per spacing of the
/// measured data (in `ln ω`), the half-width in `ln ff` of the scanned windows of the edge
/// (around the best point's ff, the smoothed objective's optimum's and every distinct
/// multi-start optimum's that lies on the edge; beside them the edge is searched wherever
/// the smoothed objective beats the best value found, [`smoothed_edge_windows`]), and at
/// most about this many points in all (a data set denser than the windows' length/20 000 is scanned
/// at that step: the bound on the stage's work). Measured on the noisy-FRF families: the
/// islands that held the optimum were 3.7e-4 to 1e-2 wide in `ln ff` (a thirtieth to a
/// half of the data's spacing); every optimum a whole-edge scan found lay within 0.27 of
/// one of the two centres. The scan's points are few because the islands are not found
/// by sampling alone: the phase events ([`phase_event_candidates`]) hold the points where
/// a band splits, and the ends of the feasible runs between the points are bisected
/// ([`best_on_line`]). Of 1, 2, 4 and 16 points per spacing on 306 members of the
/// families (docs/search_family.md), 2 was the least that kept every member the denser
/// scans reach (1 left the voice coil at 1 500 points, 1 %, draw 2, 2.5 % short).
const EDGE_SCAN_PER_SPACING: f64 = 2.0;
const EDGE_SCAN_HALF_WIDTH_LN: f64 = 0.3;
const EDGE_SCAN_MAX_POINTS: usize = 20_000;
/// The bound on the edge stage's work, in points × frequencies of the search grid: each of
/// the scan and the phase-event candidates has at most this divided by the grid's
/// frequencies (and at most [`EDGE_SCAN_MAX_POINTS`]) points. Up to 4 000 frequencies (the
/// families' 3 000 points and the analysis grid's) it leaves the 20 000; at the 20 000
/// samples of the largest FRF (`limits::MAX_FRF_SAMPLES`) about 4 000 of each, so that
/// the stage takes seconds there as well (P-621 at 20 000 points, 3 % noise, the edge's
/// windows reaching far beyond the centres: the stage 17.5 s with 20 000 of each, 7.2 s
/// with this bound, the design 23.0 s and 12.0 s, the same optimum).
const EDGE_SCAN_MAX_WORK: usize = 80_000_000;

/// The most points of each kind the edge stage takes on a search grid of `frequencies`
/// ([`EDGE_SCAN_MAX_WORK`]).
fn edge_max_points(frequencies: usize) -> usize {
    (EDGE_SCAN_MAX_WORK / frequencies.max(1)).min(EDGE_SCAN_MAX_POINTS)
}
/// Bisections of the end of a feasible run along the edge ([`best_on_line`]): a step of
/// the scan divided by 2^8 (at 2 points per spacing of 400 points over 5 Hz–8 kHz,
/// 3.6e-5 in `ln ff`, so `𝒻c(1)` within about 4e-3 % of the end; the densification's
/// compass search from the winner then refines to its own last step).
const EDGE_BISECTIONS: usize = 8;
/// How near (in `γ` and in `ln(fr/(ν ff))`) a multi-start optimum must lie to the box's
/// lower bounds to count as on the edge (its compass search ends on the bound itself).
const EDGE_TOL: f64 = 1e-6;

/// The pattern search of [`face_polish`]: rotating bases from two fine steps of the
/// densification down to 1/256 of one, 8 bases per step, at most 400 evaluations (the
/// iteration bound; the points of a poll are evaluated together, so all count).
const FACE_POLL: RotatingPoll = RotatingPoll {
    first_step: 2.0,
    min_step_fraction: 1.0 / 256.0,
    bases_per_step: 8,
    max_evaluations: 400,
    max_extensions: 6,
    parallel_polls: true,
};

/// The best point of measured data polished in the plane of its own `γ` (`ln ff` and
/// `ln(fr/(ν ff))`, in the densification's fine steps) by a pattern search on rotating
/// bases, each poll's points evaluated in parallel ([`rotating_against`],
/// [`FACE_POLL`]): the feasible set of a noisy FRF holds thin
/// ridges that run diagonally in that plane (on P-621 at 400 points, 2 %, draw 3 a strip
/// 0.005 wide in `ln(fr/(ν ff))` along `Δ ln(fr/(ν ff)) ≈ −Δ ln ff / 2`), which the
/// coordinate steps of the compass search leave at once; `γ` stays, as it lies on its lower
/// bound at almost every optimum of the families (docs/search_family.md), and a rotating
/// direction that moved it would be cut there. Returns the point and the evaluations.
fn face_polish(
    f: &(dyn Fn(&[f64; 3], f64) -> Option<f64> + Sync),
    best: ([f64; 3], f64),
    space: &SearchSpace<3>,
) -> (([f64; 3], f64), usize) {
    let gamma = best.0[0];
    let in_plane = |y: &[f64; 2], current: f64| f(&[gamma, y[0], y[1]], current);
    let fine = |d: usize| space.step[d] / DENSIFY_FINE as f64;
    let mut n = 0;
    let (y, v) = rotating_against(
        &in_plane,
        [best.0[1], best.0[2]],
        best.1,
        [space.lo[1], space.lo[2]],
        [space.hi[1], space.hi[2]],
        [fine(1), fine(2)],
        &FACE_POLL,
        &mut n,
    );
    (([gamma, y[0], y[1]], v), n)
}

/// The smallest spacing in `ln ω` of the measured frequencies of `shape`'s FRF blocks
/// inside the analysis band; `None` without measured data (no edge search: a model's
/// landscape has no noise islands) or with fewer than two points in the band.
fn measured_spacing_ln(shape: &Chain, analysis: &Analysis) -> Option<f64> {
    let w = analysis.grid().omega();
    let knots = shape.measured_omega(w[0], w[w.len() - 1]);
    knots
        .windows(2)
        .map(|p| (p[1] / p[0]).ln())
        .filter(|d| *d > 0.0)
        .min_by(f64::total_cmp)
}

/// The edge scan's windows in `ln ff`: within [`EDGE_SCAN_HALF_WIDTH_LN`] of any of
/// `centres` (the best point's, the smoothed objective's optimum's and those of the
/// multi-start's distinct optima on the edge), clamped to the
/// box, overlapping windows merged (ascending, disjoint).
fn edge_windows(space: &SearchSpace<3>, centres: &[f64]) -> Vec<(f64, f64)> {
    merged_windows(
        centres
            .iter()
            .map(|c| {
                (
                    (c - EDGE_SCAN_HALF_WIDTH_LN).max(space.lo[1]),
                    (c + EDGE_SCAN_HALF_WIDTH_LN).min(space.hi[1]),
                )
            })
            .collect(),
    )
}

/// Step in `ln ff` of the smoothed objective's profile along the edge
/// ([`smoothed_edge_windows`]): 1 % in ff, a sixth of the smoothing's half-width, so the
/// profile (which varies on the scale of the window) is resolved.
const SMOOTHED_EDGE_STEP_LN: f64 = 0.01;

/// The runs of the edge (`γ = γm`, `fr = ν ff`) on which the smoothed objective `sctx`
/// beats `beat` (the best value found so far), each widened by one profile step on either
/// side and clamped to the box: where the plant, its noise averaged out, could hold a
/// better CgLp than the one found, the edge search also looks, however far that is from
/// the centres of [`edge_windows`] (docs/method.md §6, "Feasible islands"). When the best
/// point found is about as good as the smoothed objective's optimum these runs are short;
/// when it is well below, they are long, and so is the search. Returns the windows and the
/// evaluations of the profile.
fn smoothed_edge_windows(
    sctx: &Search<'_>,
    space: &SearchSpace<3>,
    beat: f64,
) -> (Vec<(f64, f64)>, usize) {
    let (lo, hi) = (space.lo[1], space.hi[1]);
    let n = ((hi - lo) / SMOOTHED_EDGE_STEP_LN).ceil() as usize + 1;
    let at = |i: usize| lo + (hi - lo) * i as f64 / (n - 1) as f64;
    let beats: Vec<bool> = (0..n)
        .into_par_iter()
        .map(|i| {
            sctx.score_against(&[space.lo[0], at(i), space.lo[2]], beat)
                .is_some()
        })
        .collect();
    let windows = true_runs(&beats)
        .into_iter()
        .map(|(first, last)| (at(first.saturating_sub(1)), at((last + 1).min(n - 1))))
        .collect();
    (windows, n)
}

/// The runs of `true` in `flags`: `(first, last)` index of each, inclusive, ascending.
fn true_runs(flags: &[bool]) -> Vec<(usize, usize)> {
    let mut runs: Vec<(usize, usize)> = Vec::new();
    for (i, &f) in flags.iter().enumerate() {
        match runs.last_mut() {
            Some(run) if f && run.1 + 1 == i => run.1 = i,
            _ if f => runs.push((i, i)),
            _ => {}
        }
    }
    runs
}

/// `windows` sorted, overlapping ones merged (ascending, disjoint).
fn merged_windows(mut windows: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    windows.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut merged: Vec<(f64, f64)> = Vec::new();
    for w in windows {
        match merged.last_mut() {
            Some(last) if w.0 <= last.1 => last.1 = last.1.max(w.1),
            _ => merged.push(w),
        }
    }
    merged
}

/// The edge scan's points: `γ = γm`, `fr = ν ff` (the two constraints of the CgLp itself,
/// which the exact optimum meets on most measured plants: docs/search_family.md), `ln ff`
/// in `windows` ([`edge_windows`]) at [`EDGE_SCAN_PER_SPACING`] points per `spacing_ln`,
/// at most `max_points` in all ([`edge_max_points`]). On the edge the CgLp keeps its shape and
/// slides in frequency, so the step in `ln ff` is the step at which the loop's cross-overs
/// pass the measured points.
fn edge_candidates(
    space: &SearchSpace<3>,
    spacing_ln: f64,
    windows: &[(f64, f64)],
    max_points: usize,
) -> Vec<[f64; 3]> {
    let length: f64 = windows.iter().map(|w| w.1 - w.0).sum();
    let h = (spacing_ln / EDGE_SCAN_PER_SPACING).max(length / max_points.max(1) as f64);
    windows
        .iter()
        .flat_map(|&(lo, hi)| {
            let n = (((hi - lo) / h).ceil() as usize + 1).max(2);
            (0..n).map(move |i| {
                let s = lo + (hi - lo) * i as f64 / (n - 1) as f64;
                [space.lo[0], s, space.lo[2]]
            })
        })
        .collect()
}

/// The edge's points on either side of every band split in `windows`
/// ([`Search::band_split_events`]: an extremum of the loop's phase at a measured frequency
/// on a bound of the band; the other phase events only move a band's edge continuously,
/// and leaving them out took 4 % of the evaluations off P-621 at 3 000 points, 2 %, with
/// every member's optimum kept to 0.001 %), [`PHASE_EVENT_OFFSET`] of the data's spacing away, at most
/// `max_points` ([`edge_max_points`]; the events nearest the windows' start kept). A feasible
/// island that opens where a band splits starts at such an event, however narrow it is
/// (docs/method.md §6, "Phase events").
fn phase_event_candidates(
    ctx: &Search<'_>,
    space: &SearchSpace<3>,
    spacing_ln: f64,
    windows: &[(f64, f64)],
    max_points: usize,
) -> Vec<[f64; 3]> {
    let d = PHASE_EVENT_OFFSET * spacing_ln;
    ctx.band_split_events(space.lo[0], space.lo[2], windows)
        .into_iter()
        .flat_map(|s| [s - d, s + d])
        .filter(|s| (space.lo[1]..=space.hi[1]).contains(s))
        .take(max_points)
        .map(|s| [space.lo[0], s, space.lo[2]])
        .collect()
}

/// How far from a phase event (a fraction of the data's spacing in `ln ω`) its two
/// candidates lie: far enough that the side of the event is unambiguous (the events are
/// bisected to 1e-12 in `ln ff`, `objective::PHASE_EVENT_TOL_LN`; 1e-6 of the spacing is
/// 2.8e-9 at 3 000 points over 2 Hz–8 kHz), near enough that a feasible island which begins
/// at the event holds the candidate. The noisy families have such islands down to 2e-7
/// wide in `ln ff` (P-621 at 1 500 points, 2 %, draw 8, 261.77 Hz; docs/search_family.md):
/// at 1e-3 of the spacing the candidates stepped over the optima of P-621 at 3 000 points,
/// 2 %, draw 4 (an island 1.6e-6 wide, 6.10 % short) and of eight members at 800–1 500
/// points (up to 6.18 % short); 1e-6 reaches them (tests/it/search_family.rs). Across so narrow an island
/// `𝒻c(1)` moves by about its width, relatively, so the candidate stands for it; a wider
/// one's far end is bisected by [`best_on_line`].
const PHASE_EVENT_OFFSET: f64 = 1e-6;

/// Half-width in `ln ω` of the moving average of the smoothed objective
/// ([`smoothed_chain`]): ±6 % in frequency. Of 0.025, 0.03, 0.04, 0.06, 0.08 and 0.1 on
/// the short members of the family (docs/method.md §6), 0.06 reached the most.
const SMOOTHING_HALF_WIDTH_LN: f64 = 0.06;

/// The multi-start's best optimum on the smoothed objective `ctx` (the linear shape with
/// its measured blocks smoothed, [`smoothed_chain`]): the global grid `candidates` ranked
/// by its bound, the best feasible grid point climbed by a compass search. `None` without
/// a feasible grid point of the smoothed problem. Returns the point and the evaluations.
fn smoothed_optimum(
    ctx: &Search<'_>,
    candidates: &[[f64; 3]],
    space: &SearchSpace<3>,
) -> Option<([f64; 3], usize)> {
    let ranked = rank(candidates, &NoProgress, |x| ctx.objective_bound(x));
    let (starts, checks) = checked_distinct_starts(&ranked, &space.step, ranked.len(), 1, |x| {
        ctx.score(x).is_some()
    });
    let &(x0, f0) = starts.first()?;
    let f = |x: &[f64; 3], current: f64| ctx.score_against(x, current);
    let mut n = 0;
    let (x, _) = compass_against(&f, x0, f0, space.lo, space.hi, space.step, 1e-4, &mut n);
    Some((x, candidates.len() + checks + n))
}

/// The unshaped search box over `(γ, ln ff, ln(fr/(ν ff)))` and its grid.
fn unshaped_space(settings: &TuningSettings) -> SearchSpace<3> {
    let eps = 1e-9;
    let lo = [settings.gamma_min(), settings.ff_min_hz().ln(), eps];
    let hi = [
        1.0,
        settings.ff_max_hz().ln() - eps,
        (1.0 / settings.nu()).ln(),
    ];
    SearchSpace::from_box(lo, hi, [6usize, 16, 12])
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
    accept: Option<&Accept<'_>>,
    progress: &dyn Progress,
) -> Result<Vec<([f64; 3], f64)>> {
    let accept_all = accept.is_none();
    // No start: with accuracy bounds, why the best point of the phase-margin band fails.
    let none_accepted = |best: Option<&[f64; 3]>| match (accept, best) {
        (Some(a), Some(x)) => Error::Design(format!(
            "no CgLp on the search grid meets the accuracy bounds with the phase-margin band \
             over κ; the best grid point fails by {}; relax df_error_max_pct / \
             overshoot_max_pct",
            a(x).err().unwrap_or_default()
        )),
        _ => no_feasible_grid_point(),
    };
    let accept = |x: &[f64; 3]| accept.is_none_or(|a| a(x).is_ok());
    if !ctx.bound_is_partial() {
        let scored = grid_search(ctx, candidates, progress)?;
        if accept_all {
            return Ok(distinct_starts(&scored, step, SEARCH_STARTS));
        }
        let (starts, _) =
            checked_distinct_starts(&scored, step, scored.len(), SEARCH_STARTS, accept);
        if starts.is_empty() {
            return Err(none_accepted(scored.first().map(|s| &s.0)));
        }
        return Ok(starts);
    }
    let ranked = rank(candidates, progress, |x| ctx.objective_bound(x));
    let (starts, _) = checked_distinct_starts(&ranked, step, ranked.len(), SEARCH_STARTS, |x| {
        ctx.score(x).is_some() && accept(x)
    });
    if starts.is_empty() {
        return Err(none_accepted(
            ranked
                .iter()
                .map(|r| &r.0)
                .find(|x| ctx.score(&x[..]).is_some()),
        ));
    }
    Ok(starts)
}

/// A start's check beyond the phase-margin band (the accuracy bounds' quick form): `Err`
/// says why it fails.
type Accept<'a> = dyn Fn(&[f64; 3]) -> std::result::Result<(), String> + Sync + 'a;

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
    if near(cglp.gamma(), settings.gamma_min()) {
        active.push("gamma >= gamma_min".to_string());
    }
    if near(cglp.fr_hz(), settings.nu() * cglp.ff_hz()) {
        active.push("fr > nu*ff".to_string());
    }
    if near(cglp.ff_hz(), settings.ff_max_hz()) {
        active.push("ff < ff_max_hz".to_string());
    }
    if near(sweep.pm_deg_max_over_kappa, req.pm_max_deg()) {
        active.push("pm <= pm_max_deg".to_string());
    }
    if near(sweep.pm_deg_min_over_kappa, req.pm_min_deg()) {
        active.push("pm >= pm_min_deg".to_string());
    }
    if let Some(lim) = settings.nonlinearity() {
        let w_max = rad_s(lim.below_hz.unwrap_or(sweep.fc_hz.worst));
        let worst = max_h3_to_h1_db(chain, analysis.grid().omega(), w_max)?;
        if (worst - lim.max_h3_to_h1_db).abs() < 0.05 {
            active.push("h3/h1 <= max_h3_to_h1_db".to_string());
        }
    }
    Ok(active)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Reference (by hand): the edge stage's bound on its points, [`EDGE_SCAN_MAX_WORK`]
    /// divided by the search grid's frequencies, at most [`EDGE_SCAN_MAX_POINTS`].
    #[test]
    fn the_edge_stage_takes_fewer_points_on_a_denser_grid() {
        assert_eq!(edge_max_points(0), 20_000);
        assert_eq!(edge_max_points(3_110), 20_000);
        assert_eq!(edge_max_points(4_000), 20_000);
        assert_eq!(edge_max_points(4_001), 19_995);
        assert_eq!(edge_max_points(20_100), 3_980);
    }

    /// Reference (by hand): the runs of `true` and the merge of overlapping windows.
    #[test]
    fn runs_and_windows_by_hand() {
        let t = true;
        let f = false;
        assert_eq!(true_runs(&[]), vec![]);
        assert_eq!(true_runs(&[f, f]), vec![]);
        assert_eq!(true_runs(&[t]), vec![(0, 0)]);
        assert_eq!(
            true_runs(&[t, t, f, t, f, f, t, t, t]),
            vec![(0, 1), (3, 3), (6, 8)]
        );
        assert_eq!(
            merged_windows(vec![
                (3.0, 4.0),
                (0.0, 1.0),
                (0.5, 2.0),
                (4.0, 5.0),
                (6.0, 7.0)
            ]),
            vec![(0.0, 2.0), (3.0, 5.0), (6.0, 7.0)]
        );
    }
}
