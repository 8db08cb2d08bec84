//! Tuning a CgLp together with a shaping filter `C_s = (s/ωz + 1)/(s/ωp + 1)` in its reset
//! trigger (the element resets when `C_s·v` crosses zero; [`crate::reset::shaped`]), under
//! constraints that keep the describing-function design honest (docs/method.md §6):
//!
//! 1. the phase-margin band over the whole κ interval, as for the unshaped CgLp
//!    ([`super::tuning::Method::Exact`]: Proposition 1 on the shaped SIDF loop);
//! 2. **two resets per period** (when required): for sine references from `resets_f_min_hz` up to the
//!    candidate's `fc(1)`, the exact periodic steady state with two resets per period
//!    exists and is attracting ([`two_reset_margin`]: the trigger must not
//!    change sign inside a half period), at κ = 1 and κ̄, on [`RESETS_POINTS`] log-spaced
//!    frequencies during the search and on [`RESETS_POINTS_FINAL`] for the result;
//! 3. **the certificate at every κ of the grid**: the base-linear loop is Hurwitz and the
//!    frequency-domain H_β condition holds for the loop augmented with `C_s`
//!    ([`theta_n_triggered`]) at each of [`SEARCH_KAPPA_POINTS`] κ values in `[1, κ̄]`;
//! 4. optionally `|𝓛3|/|𝓛1|` below a frequency ([`super::tuning::NonlinearityLimit`],
//!    with the shaped HOSIDF);
//! 5. optionally the accuracy bounds `df_error_max_pct` / `overshoot_max_pct`
//!    ([`super::accuracy`]): the measured prediction error instead of the reset count.
//!    With `df_error_max_pct` given, item 2 is required only when `resets_f_min_hz` is.
//!
//! Search: the unshaped tuner's grid over `(γ, ln ff, ln(fr/(ν ff)))` times a grid over
//! `(ln fz, ln(fp/fz))` with `fp/fz ∈ [1, ratio_max]` (ratio 1 is `C_s = 1`, so the
//! unshaped CgLp is a candidate), then compass searches from the best distinct grid points
//! that meet every constraint. Constraints 2 and 3 cost milliseconds, so they are checked
//! only where they can change the outcome: for grid points in the order of their objective
//! until enough starts are found, and in the compass search only for a point that would be
//! accepted ([`compass_against`]). Deterministic, as the unshaped search.

use serde::Serialize;

use crate::closed_loop::block::Chain;
use crate::closed_loop::pseudo_sensitivity::HarmonicSettings;
use crate::closed_loop::reset_loop::ResetLoop;
use crate::closed_loop::steady_state::two_reset_margin;
use crate::design::cglp::Cglp;
use crate::design::proposition1::{Analysis, Requirements};
use crate::error::{invalid, Error, Result};
use crate::lti::frequency::{hz, FrequencyGrid};
use crate::numerics::eigen::eigenvalues;
use crate::numerics::extremum::golden_max;
use crate::numerics::pattern_search::improves;
use crate::progress::Progress;
use crate::stability::frequency_domain::theta_n_triggered;
use crate::stability::h_beta::{h_beta_triggered, HBetaOptions};
use std::ops::Neg;

use super::accuracy::{kp_fc, AccuracyConstraints, Gate};
use super::objective::{grid_search, Search, ShapingSearch, TuningSettings, SEARCH_KAPPA_POINTS};
use super::search::{
    checked_distinct_starts, refine_starts, SearchReport, SearchSpace, SEARCH_STARTS,
};

/// Frequencies of the two-resets check during the search (log-spaced; minima of the margin
/// between them are refined, see `Checks::two_resets`); the result is checked again on
/// [`RESETS_POINTS_FINAL`].
pub const RESETS_POINTS: usize = 40;
/// A grid minimum of the two-resets margin below this is refined between its neighbours.
pub const REFINE_BELOW: f64 = 0.25;
/// Frequencies of the two-resets check of the result.
pub const RESETS_POINTS_FINAL: usize = 200;
/// Grid points spent looking for starts that meet every constraint, at most.
pub const MAX_START_CHECKS: usize = 400;
/// Grid points per shaping dimension: `ln fz`, `ln(fp/fz)`.
pub const SHAPING_GRID: [usize; 2] = [5, 4];

/// How the result meets the constraints of the module doc.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ShapedConstraints {
    /// Every constraint below holds.
    pub certified: bool,
    /// Two resets per period for sines over `[f_min, f_max]` Hz (`f_max` = fc(1)) at κ = 1
    /// and κ̄, checked at `frequencies` log-spaced points; left out when not required
    /// (`resets_f_min_hz` not given with a `df_error_max_pct` bound).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub two_resets: Option<ConstraintCheck>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub two_resets_f_hz: Option<[f64; 2]>,
    pub two_resets_frequencies: usize,
    /// The frequency-domain H_β condition with `C_s` and a Hurwitz base-linear loop at
    /// every κ of a `kappa_points` grid over `[1, κ̄]`.
    pub certificate: ConstraintCheck,
    pub certificate_kappa_points: usize,
    /// Least θ_N margin over the κ grid (> 0; see `ThetaNReport::margin`); left out when
    /// the certificate fails (`certificate.detail` says where).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub certificate_margin_min: Option<f64>,
    /// The H_β LMI with `C_s` (a second algorithm for the same condition) at κ = 1, the
    /// middle and κ̄.
    pub lmi: ConstraintCheck,
    /// The accuracy bounds (`df_error_max_pct`, `overshoot_max_pct`), when given: the
    /// verdict here, the numbers in the tuned CgLp's `accuracy`
    /// ([`crate::design::accuracy::AccuracyConstraints`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub accuracy: Option<ConstraintCheck>,
    /// Which of these constraints stop the search at the result (see `active_near`).
    pub active: Vec<String>,
    /// Better local optima of the search whose dense checks failed, with the reason.
    pub rejected_optima: Vec<String>,
}

impl ShapedConstraints {
    /// The details of the failed checks.
    pub fn failures(&self) -> Vec<String> {
        [
            ("two resets", self.two_resets.as_ref()),
            ("certificate", Some(&self.certificate)),
            ("LMI", Some(&self.lmi)),
            ("accuracy", self.accuracy.as_ref()),
        ]
        .into_iter()
        .filter_map(|(n, c)| Some((n, c?)))
        .filter(|(_, c)| !c.satisfied)
        .map(|(n, c)| format!("{n}: {}", c.detail))
        .collect()
    }
}

/// One constraint's verdict.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ConstraintCheck {
    pub satisfied: bool,
    /// What failed, empty when satisfied.
    pub detail: String,
}

impl ConstraintCheck {
    fn from(r: std::result::Result<(), String>) -> Self {
        match r {
            Ok(()) => Self {
                satisfied: true,
                detail: String::new(),
            },
            Err(detail) => Self {
                satisfied: false,
                detail,
            },
        }
    }
}

/// The expensive constraints of one candidate (module doc, items 2 and 3).
struct Checks<'a> {
    ctx: &'a Search<'a>,
    linear_shape: &'a Chain,
    req: &'a Requirements,
    shaping: ShapingSearch,
    /// The accuracy bounds' checks, when given.
    gate: Option<Gate<'a>>,
    /// The frequency (rad/s, as bits) where the last two-resets check failed: the grid
    /// frequency nearest it is checked first next time, since neighbouring candidates fail
    /// at the same place. Only the order of the checks depends on it, never the verdict.
    last_failure: std::sync::atomic::AtomicU64,
}

impl Checks<'_> {
    /// `(kp, fc(1) in Hz)` of a candidate the cheap search accepts.
    fn kp_fc1(&self, chain: &Chain) -> Option<(f64, f64)> {
        kp_fc(self.ctx, self.req, chain).map(|(kp, fc1, _)| (kp, fc1))
    }

    /// Every constraint of the search (the accuracy bounds in their quick form).
    fn all(&self, x: &[f64], resets_points: usize) -> std::result::Result<(), String> {
        let (cglp, chain) = self.ctx.chain(x).ok_or("not a valid CgLp")?;
        let (kp, fc1) = self.kp_fc1(&chain).ok_or("the phase-margin band fails")?;
        self.certificate(&cglp, kp, self.ctx.coarse_omega())?;
        if let Some(lo) = self.shaping.resets_f_min_hz {
            self.two_resets(&cglp, kp, lo, fc1, resets_points)?;
        }
        match &self.gate {
            Some(g) => g.quick(x).map_err(|e| format!("accuracy: {e}")),
            None => Ok(()),
        }
    }

    /// The LMI form of the certificate (a second algorithm, [`h_beta_triggered`]) at κ = 1,
    /// the middle and κ̄.
    fn lmi(&self, cglp: &Cglp, kp: f64) -> std::result::Result<(), String> {
        let lp = self.model(cglp, kp)?;
        let mid = 0.5 * (1.0 + self.req.kappa_max());
        for kappa in [1.0, mid, self.req.kappa_max()] {
            let m = lp.with_plant_gain(kappa);
            let r = h_beta_triggered(
                &m.pre,
                m.reset.as_ref().ok_or("no reset element")?,
                m.trigger.as_ref(),
                &m.post,
                &m.plant,
                &HBetaOptions::default(),
            )
            .map_err(|e| e.to_string())?;
            if !r.feasible {
                return Err(format!("κ = {kappa:.4}: H_β LMI {}", r.solver_status));
            }
        }
        Ok(())
    }

    fn model(&self, cglp: &Cglp, kp: f64) -> std::result::Result<ResetLoop, String> {
        let c = cglp.chain().map_err(|e| e.to_string())?;
        ResetLoop::from_chains(kp, &c, self.linear_shape).map_err(|e| e.to_string())
    }

    /// Two resets per period at κ̄ and 1 over `[f_min_hz, fc(1)]`: the margin of
    /// [`two_reset_margin`] is positive at `points` log-spaced frequencies and at the
    /// refined minimum (golden section in `ln ω`, [`golden_max`]) around every grid point
    /// where it dips below [`REFINE_BELOW`], so a band of extra resets narrower than the
    /// grid spacing is found from the dip it causes at its neighbours.
    fn two_resets(
        &self,
        cglp: &Cglp,
        kp: f64,
        f_min_hz: f64,
        fc1_hz: f64,
        points: usize,
    ) -> std::result::Result<(), String> {
        use std::sync::atomic::Ordering::Relaxed;
        let lp = self.model(cglp, kp)?;
        let lo = f_min_hz.min(fc1_hz);
        let grid = FrequencyGrid::log_hz(lo, fc1_hz, points).map_err(|e| e.to_string())?;
        let w = &grid.omega();
        let settings = HarmonicSettings::default();
        let fail = |kappa: f64, w: f64, why: String| {
            self.last_failure.store(w.to_bits(), Relaxed);
            format!("κ = {kappa:.4}, {:.2} Hz: {why}", hz(w))
        };
        let hint = f64::from_bits(self.last_failure.load(Relaxed));
        for kappa in [self.req.kappa_max(), 1.0] {
            let lk = lp.with_plant_gain(kappa);
            let margin = |w: f64| two_reset_margin(&lk, w, &settings);
            // The grid frequency nearest the last failure first: neighbouring candidates
            // fail at the same place. It is one of the grid points checked below anyway,
            // so the verdict does not depend on the hint (nor on the thread that set it).
            if hint >= w[0] && hint <= w[w.len() - 1] {
                let near = w
                    .iter()
                    .copied()
                    .min_by(|a, b| (a - hint).abs().total_cmp(&(b - hint).abs()))
                    .unwrap_or(w[0]);
                match margin(near) {
                    Ok(m) if m > 0.0 => {}
                    Ok(_) => {
                        return Err(fail(kappa, near, "more than two resets per period".into()))
                    }
                    Err(e) => return Err(fail(kappa, near, e.to_string())),
                }
            }
            let mut m = Vec::with_capacity(w.len());
            for &wi in w.iter() {
                match margin(wi) {
                    Ok(v) if v > 0.0 => m.push(v),
                    Ok(_) => return Err(fail(kappa, wi, "more than two resets per period".into())),
                    Err(e) => return Err(fail(kappa, wi, e.to_string())),
                }
            }
            for i in 1..w.len().saturating_sub(1) {
                if m[i] <= m[i - 1] && m[i] <= m[i + 1] && m[i] < REFINE_BELOW {
                    let f = |x: f64| margin(x.exp()).unwrap_or(f64::NEG_INFINITY).min(1.0).neg();
                    let (x, v) = golden_max(&f, w[i - 1].ln(), w[i + 1].ln());
                    if -v <= 0.0 {
                        return Err(fail(
                            kappa,
                            x.exp(),
                            "more than two resets per period (between grid points)".into(),
                        ));
                    }
                }
            }
        }
        Ok(())
    }

    /// The θ_N test with `C_s` and Hurwitz base-linear poles at every κ of the grid;
    /// `Ok` holds the least θ_N margin.
    fn certificate(&self, cglp: &Cglp, kp: f64, omega: &[f64]) -> std::result::Result<f64, String> {
        let fore = cglp.fore().map_err(|e| e.to_string())?;
        let lead = cglp.lead().map_err(|e| e.to_string())?;
        let cs = cglp.chain().map_err(|e| e.to_string())?;
        let cs = cs.reset_trigger().cloned();
        let g1: Vec<_> = omega
            .iter()
            .map(|&w| kp * lead.response(w) * self.linear_shape.response(w))
            .collect();
        let t: Option<Vec<_>> = cs.map(|c| omega.iter().map(|&w| c.response(w)).collect());
        let lp = self.model(cglp, kp)?;
        let n = SEARCH_KAPPA_POINTS;
        let mut margin = f64::INFINITY;
        for i in 0..n {
            let kappa = 1.0 + (self.req.kappa_max() - 1.0) * i as f64 / (n - 1) as f64;
            let a = lp
                .with_plant_gain(kappa)
                .closed_loop()
                .map_err(|e| e.to_string())?
                .a;
            let eig = eigenvalues(&a).map_err(|e| e.to_string())?;
            if eig.iter().any(|l| l.re >= 0.0 || l.re.is_nan()) {
                return Err(format!(
                    "κ = {kappa:.4}: the base-linear loop is not Hurwitz"
                ));
            }
            let g: Vec<_> = g1.iter().map(|x| x * kappa).collect();
            let r = theta_n_triggered(&fore, omega, &g, t.as_deref()).map_err(|e| e.to_string())?;
            if !r.certified {
                return Err(format!("κ = {kappa:.4}: {}", r.reason));
            }
            margin = margin.min(r.margin);
        }
        Ok(margin)
    }
}

/// The shaped result of [`tune_shaped`]: the point, its evaluations and search report.
pub(crate) struct ShapedOptimum {
    pub(crate) cglp: Cglp,
    pub(crate) chain: Chain,
    pub(crate) evaluations: usize,
    pub(crate) search: SearchReport,
    pub(crate) constraints: ShapedConstraints,
    /// The accuracy bounds' dense check of the result, when bounded.
    pub(crate) accuracy: Option<AccuracyConstraints>,
}

/// The search of the module doc. `linear_shape` is `C·P` (realisable: the two-resets check
/// simulates the loop's exact steady state); `ctx` is the unshaped tuner's cached search.
///
/// # Errors
/// A plant without a state-space model (measured FRF), or no grid point that meets every
/// constraint.
pub(crate) fn tune_shaped(
    ctx: &Search<'_>,
    linear_shape: &Chain,
    req: &Requirements,
    analysis: &Analysis,
    settings: &TuningSettings,
    shaping: ShapingSearch,
    progress: &dyn Progress,
) -> Result<ShapedOptimum> {
    if linear_shape.realize().is_err() || linear_shape.realised_delay_s() > 0.0 {
        return Err(invalid(
            "shaping",
            "the shaped tuning checks two resets per period on the exact periodic steady \
             state, which needs a state-space model of every block (a measured FRF's is \
             its fitted model) and no time delay (`delay_s`, or a fit's `fit_delay_s`)",
        ));
    }
    let eps = 1e-9;
    let space = SearchSpace::<5>::from_box(
        [
            settings.gamma_min(),
            settings.ff_min_hz().ln(),
            eps,
            shaping.f_min_hz.ln(),
            0.0,
        ],
        [
            1.0,
            settings.ff_max_hz().ln() - eps,
            (1.0 / settings.nu()).ln(),
            shaping.f_max_hz.ln(),
            shaping.ratio_max.ln(),
        ],
        [6, 16, 12, SHAPING_GRID[0], SHAPING_GRID[1]],
    );
    let gate = Gate::new(ctx, linear_shape, req, analysis, settings.accuracy())?;
    let checks = Checks {
        ctx,
        linear_shape,
        req,
        shaping,
        gate,
        last_failure: std::sync::atomic::AtomicU64::new(0),
    };
    let candidates = space.grid();
    const REFINE_STEPS: u64 = 400;
    progress.start(
        candidates.len() as u64 + MAX_START_CHECKS as u64 + SEARCH_STARTS as u64 * REFINE_STEPS,
    );
    progress.stage("grid search (shaped)");
    let scored = grid_search(ctx, &candidates, progress)?;
    progress.stage("constraints of the best grid points");
    // The best distinct grid points that meet every constraint: candidates in the order of
    // their objective, checked in parallel batches, taken in that order.
    let (starts, checked) =
        checked_distinct_starts(&scored, &space.step, MAX_START_CHECKS, SEARCH_STARTS, |x| {
            checks.all(x, RESETS_POINTS).is_ok()
        });
    // (At most MAX_START_CHECKS checks: the stage's share of the progress.)
    progress.advance(MAX_START_CHECKS as u64);
    if starts.is_empty() {
        let mut what = vec!["phase-margin band over κ".to_string()];
        if let Some(f) = shaping.resets_f_min_hz {
            what.push(format!("two resets per period from {f} Hz to fc(1)"));
        }
        what.push("the H_β certificate at every κ".into());
        if checks.gate.is_some() {
            what.push("the accuracy bounds".into());
        }
        return Err(Error::Design(format!(
            "no shaped CgLp among the {checked} best grid points meets every constraint \
             ({}); relax them or widen the shaping range",
            what.join(", ")
        )));
    }
    progress.stage("local refinement (shaped)");
    let f = |x: &[f64; 5], current: f64| {
        let v = ctx.score(x)?;
        if improves(v, current) {
            checks.all(x, RESETS_POINTS).ok()?;
        }
        Some(v)
    };
    let refined = refine_starts(&f, &starts, &space, REFINE_STEPS, progress);
    let evaluations = candidates.len() + checked + refined.iter().map(|r| r.1).sum::<usize>();
    let search = SearchReport::new(&refined, &space.step, starts.len());
    // The distinct optima best first; the result is the best one whose dense checks (and
    // the LMI) pass, so a basin that only the coarse two-resets grid let through is not it.
    let mut ends: Vec<([f64; 5], f64)> = refined.iter().map(|r| r.0).collect();
    ends.sort_by(|a, b| b.1.total_cmp(&a.1));
    ends.dedup_by(|a, b| (0..5).all(|d| (a.0[d] - b.0[d]).abs() <= 0.5 * space.step[d]));
    progress.stage("constraints of the optima");
    // From here on one thread: the failure hint starts afresh, so the reported details
    // are the same on every run.
    checks
        .last_failure
        .store(0, std::sync::atomic::Ordering::Relaxed);
    let mut rejected = Vec::new();
    let mut chosen = None;
    for (x, v) in &ends {
        let (cglp, chain) = ctx.chain(x).expect("an optimum is a valid CgLp");
        let (c, a) = final_constraints(&checks, &cglp, &chain, x, analysis)?;
        if c.certified {
            chosen = Some((*x, cglp, chain, c, a));
            break;
        }
        rejected.push(format!("fc(1) {v:.2} Hz: {}", c.failures().join("; ")));
    }
    let (x, cglp, chain, mut constraints, accuracy) = match chosen {
        Some(c) => c,
        None => {
            let (x, _) = ends[0];
            let (cglp, chain) = ctx.chain(&x).expect("an optimum is a valid CgLp");
            let (c, a) = final_constraints(&checks, &cglp, &chain, &x, analysis)?;
            (x, cglp, chain, c, a)
        }
    };
    constraints.active = active_near(&checks, &space, &x);
    constraints.rejected_optima = rejected;
    Ok(ShapedOptimum {
        cglp,
        chain,
        evaluations,
        search,
        constraints,
        accuracy,
    })
}

/// The constraints that stop the search at `x`: a step of 1e-3 (in the search coordinates:
/// γ, and the logarithms of the frequencies) in some direction keeps the phase band but
/// breaks the two-resets check or the certificate.
fn active_near(checks: &Checks<'_>, space: &SearchSpace<5>, x: &[f64; 5]) -> Vec<String> {
    let names = ["gamma", "ff", "fr/(nu ff)", "shaping zero", "shaping ratio"];
    let mut active = Vec::new();
    for d in 0..5 {
        for sign in [1.0, -1.0] {
            let mut y = *x;
            y[d] = (y[d] + sign * 1e-3).clamp(space.lo[d], space.hi[d]);
            if y == *x || checks.ctx.score(&y).is_none() {
                continue;
            }
            if let Err(e) = checks.all(&y, RESETS_POINTS) {
                let what = if e.starts_with("accuracy") {
                    "accuracy bounds"
                } else if e.contains("resets") || e.contains("attracting") {
                    "two resets per period"
                } else {
                    "certificate"
                };
                let dir = if sign > 0.0 { "up" } else { "down" };
                active.push(format!("{what} (moving {} {dir})", names[d]));
            }
        }
    }
    active
}

/// The constraints of the result on the full analysis grid and the dense frequency list,
/// and which of them stop the search: a constraint is active when a step of 1e-3 (relative
/// in every frequency, absolute in γ) from the optimum in some direction keeps the phase
/// band but breaks it.
fn final_constraints(
    checks: &Checks<'_>,
    cglp: &Cglp,
    chain: &Chain,
    x: &[f64],
    analysis: &Analysis,
) -> Result<(ShapedConstraints, Option<AccuracyConstraints>)> {
    let (kp, fc1) = checks
        .kp_fc1(chain)
        .ok_or_else(|| Error::Design("the shaped optimum fails its own phase band".into()))?;
    let cert = checks.certificate(cglp, kp, analysis.grid().omega());
    let margin = cert.as_ref().ok().copied();
    let certificate = ConstraintCheck::from(cert.map(|_| ()));
    let lmi = ConstraintCheck::from(checks.lmi(cglp, kp));
    let lo = checks.shaping.resets_f_min_hz;
    let two_resets = lo
        .map(|lo| ConstraintCheck::from(checks.two_resets(cglp, kp, lo, fc1, RESETS_POINTS_FINAL)));
    // The costly dense accuracy check only for a design that is otherwise certified.
    let otherwise =
        certificate.satisfied && lmi.satisfied && two_resets.as_ref().is_none_or(|c| c.satisfied);
    let accuracy_report = checks
        .gate
        .as_ref()
        .filter(|_| otherwise)
        .map(|g| g.dense(x));
    let accuracy = checks.gate.as_ref().map(|_| match &accuracy_report {
        Some(a) => ConstraintCheck::from(if a.satisfied {
            Ok(())
        } else {
            Err(a.detail.clone())
        }),
        None => ConstraintCheck::from(Err("not checked (another constraint fails)".into())),
    });
    let certified = otherwise && accuracy.as_ref().is_none_or(|c| c.satisfied);
    Ok((
        ShapedConstraints {
            certified,
            two_resets,
            two_resets_f_hz: lo.map(|lo| [lo.min(fc1), fc1]),
            two_resets_frequencies: RESETS_POINTS_FINAL,
            certificate,
            certificate_kappa_points: SEARCH_KAPPA_POINTS,
            certificate_margin_min: margin,
            lmi,
            accuracy,
            active: Vec::new(),
            rejected_optima: Vec::new(),
        },
        accuracy_report,
    ))
}
