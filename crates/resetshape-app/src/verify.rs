//! The `verify` job (docs/method.md §8, "Verification against the operator"): every designed
//! loop run with the hysteretic stage in the loop over travel ranges, step and sine
//! references, against what its κ interval promised, and the smallest enlarged κ̄ whose
//! design keeps that promise.
//!
//! # What is promised
//! A design for `κ ∈ [1, κ̄]` promises the responses of its loop with a *fixed* plant gain
//! anywhere in that interval. For each controller the fixed-κ loop is simulated at
//! [`VerifySettings::kappa_points`] gains evenly spread over `[1, κ̄]` (the same sampled
//! simulator, unit step and unit sine: the loops are homogeneous, so the overshoot and the
//! reset count do not depend on the amplitude and the IAE scales with it). The promised
//! band of a quantity is its `[min, max]` over those gains.
//!
//! # What is checked
//! The same loop with the hysteretic stage between amplifier and mechanics
//! ([`resetshape::hysteresis::HystereticActuator`], normalised so that κ = 1 is the stage's
//! smallest gain over a small-signal amplitude and the half travels), for each travel:
//! a step to the position the travel reaches from rest, and a sine of half the travel
//! (`P(0)·travel/2` µm) at [`VerifySettings::sine_hz`]. A step case keeps the promise
//! when its overshoot is at most the promised maximum plus [`OVERSHOOT_TOLERANCE_PCT`];
//! a sine case when its IAE is at most the promised maximum times
//! `1 + IAE_REL_TOLERANCE`.
//!
//! # The recommended κ̄
//! The judged loop is the configured reset loop — the CgLp of `[cglp]` or the general
//! loop of `[reset]` — and the robust linear loop without either. If
//! its verified worst step overshoot over the travels breaks the promise, the problem is
//! redesigned with `κ̄' = κ̄·1.25^i` (at most [`MAX_GROWTH_STEPS`] steps, until the design
//! keeps its own promise or no design exists), then bisected between the last failing
//! and the first passing κ̄' ([`BISECTION_STEPS`] halvings): the smallest κ̄' found whose
//! design, verified the same way over the same travels, stays within its band.
//!
//! # Which loops
//! Robust linear, the configured reset loop (`cglp` or `reset`), and beside a fixed
//! `[cglp]` the tool's tuned CgLp (`cglp_tuned`). The tuning is the CgLp's (a FORE and its
//! lead): a `[reset]` loop is verified as configured, and `undefined.cglp_tuned` says so.
//! The stage sits between the amplifier and the mechanics and the step goes to the
//! position a travel reaches, `P(0)·travel`: the plant needs a finite DC gain (a mass,
//! with its pole at s = 0, has none and is refused before anything runs).

use rayon::prelude::*;
use serde::Serialize;

use crate::config::Problem;
use crate::design::{design_with, tuned_for_comparison, DesignReport, Scope};
use crate::hysteresis_steps::{plant_dc_gain, split_at_stage};
use crate::time_response::{controllers, Controller};
use resetshape::closed_loop::reset_loop::ResetLoop;
use resetshape::design::proposition1::{KappaSweep, Requirements};
use resetshape::error::{invalid, Error, Result};
use resetshape::hysteresis::equivalent_gain::{equivalent_gain, Compensation};
use resetshape::hysteresis::slopes::{sampled_slope_bounds, SlopeBounds};
use resetshape::hysteresis::{FittedModel, Hysteresis, InverseCompensator, PiModel};
use resetshape::lti::statespace::StateSpace;
use resetshape::progress::Progress;
use resetshape::simulation::HystereticActuator;
use resetshape::simulation::{
    simulate_sampled, InputOperator, Metrics, Outcome, Reference, SampledOptions,
};
use resetshape::undefined::Undefined;

/// Tolerance (percentage points) of the overshoot verdict: the split operator holds the
/// amplifier output over half a sample, which moves the overshoot by up to 0.05 points
/// against the unsplit loop (tests/it/hysteresis_commands.rs,
/// `split_operator_with_a_linear_stage_reproduces_the_linear_loop`).
pub const OVERSHOOT_TOLERANCE_PCT: f64 = 0.05;
/// Relative tolerance of the sine IAE verdict, for the same hold.
pub const IAE_REL_TOLERANCE: f64 = 0.01;
/// Largest number of κ̄ enlargements (×1.25 each) of the recommendation.
pub const MAX_GROWTH_STEPS: usize = 8;
/// Bisection halvings between the last failing and the first passing κ̄'.
pub const BISECTION_STEPS: usize = 5;
/// What the recommendation adds when no enlarged interval holds.
const NO_INTERVAL_HINT: &str = "The stage's memory is not a gain an interval covers: compensate \
     it, or refine the compensator (plays as fine as the smallest travel's motions)";
/// Default travels (V at the stage input).
pub const DEFAULT_TRAVELS_V: [f64; 6] = [0.5, 1.0, 2.0, 5.0, 7.5, 10.0];

/// What `verify` runs.
#[derive(Debug, Clone)]
pub struct VerifySettings {
    /// Travels (V at the stage input, > 0; at most [`resetshape::limits::MAX_VERIFY_TRAVELS`]).
    pub travels_v: Vec<f64>,
    /// The PI model whose inverse stands in front of the stage (`None`: uncompensated).
    pub compensator: Option<PiModel>,
    /// Frequency of the sine references (Hz).
    pub sine_hz: f64,
    /// Fixed gains over `[1, κ̄]` of the promised bands (≥ 2).
    pub kappa_points: usize,
    /// Search the recommended κ̄ (item 3 of the module doc).
    pub recommend: bool,
    /// The sampled simulation (default: 1 MHz Tustin, 20 ms).
    pub sampled: SampledOptions,
    /// A set of measured plants: the one member (1-based, as `simulate --member`) verified;
    /// `None`: every member.
    pub member: Option<usize>,
}

impl Default for VerifySettings {
    fn default() -> Self {
        Self {
            travels_v: DEFAULT_TRAVELS_V.to_vec(),
            compensator: None,
            sine_hz: 100.0,
            kappa_points: 9,
            recommend: true,
            sampled: SampledOptions::new(1e6, 20e-3),
            member: None,
        }
    }
}

/// One hysteretic case.
#[derive(Debug, Clone, Serialize)]
pub struct VerifyCase {
    /// A set of measured plants: the member (1-based) whose fitted model is the plant.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub member: Option<usize>,
    pub controller: String,
    /// Travel at the stage input (V).
    pub travel_v: f64,
    /// `step` or `sine`.
    pub reference: String,
    /// Reference amplitude (µm).
    pub amplitude_um: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub overshoot_pct: Option<f64>,
    /// `[min, max]` of the fixed-κ overshoot over `[1, κ̄]` (step cases).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub promised_overshoot_pct: Option<[f64; 2]>,
    /// Absent when the loop diverged (`outcome`; `undefined` says when).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub iae: Option<f64>,
    /// `[min, max]` of the fixed-κ IAE over `[1, κ̄]` at this amplitude.
    pub promised_iae: [f64; 2],
    /// Resets over the run (up to the divergence, when it diverged).
    pub resets: usize,
    pub promised_resets: [usize; 2],
    /// How the run ended, as `simulate` reports it: a diverged run (the stage's gain beyond
    /// what the loop tolerates) is a case that breaks its promise, not an error.
    pub outcome: Outcome,
    /// Half the peak-to-peak input the stage saw (V): the range seen by the loop.
    /// Absent when the loop diverged (the range up to the divergence says nothing of the
    /// stage's use).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stage_amplitude_v: Option<f64>,
    /// Whether the case keeps the promise (module doc).
    pub within_promise: bool,
    #[serde(skip_serializing_if = "Undefined::is_empty")]
    pub undefined: Undefined,
}

/// The case that breaks its promise by the most: a diverged step (the smallest travel)
/// (the smallest travel) before any other, else the step whose overshoot exceeds its
/// promised maximum (plus [`OVERSHOOT_TOLERANCE_PCT`]) by the most, or comes nearest it.
#[derive(Debug, Clone, Serialize)]
pub struct WorstCase {
    /// A set of measured plants: the member (1-based).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub member: Option<usize>,
    pub controller: String,
    pub travel_v: f64,
    pub reference: String,
    pub within_promise: bool,
}

/// A κ interval obtained one way.
#[derive(Debug, Clone, Serialize)]
pub struct Interval {
    /// How it was obtained.
    pub method: String,
    /// Input amplitudes (V) it is taken over.
    pub amplitudes_v: Vec<f64>,
    pub kappa_max: f64,
}

/// One design judged against the stage (the paper's interval or an enlarged one).
#[derive(Debug, Clone, Serialize)]
pub struct JudgedDesign {
    pub kappa_max: f64,
    pub controller: String,
    /// Cross-over at κ = 1 and at κ̄ (Hz).
    pub fc_hz_at_kappa_1: f64,
    pub fc_hz_at_kappa_max: f64,
    /// Worst verified step overshoot over the travels whose loop did not diverge (%);
    /// absent when every step diverged.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub worst_overshoot_pct: Option<f64>,
    /// The travel (V) of the worst step: the smallest travel whose loop diverged, if any
    /// did, else that of the largest overshoot.
    pub worst_travel_v: f64,
    /// The smallest travel (V) whose step diverged; absent when none did.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub diverged_at_travel_v: Option<f64>,
    pub promised_overshoot_pct: [f64; 2],
    pub within_promise: bool,
}

impl JudgedDesign {
    /// The worst step in words: its overshoot, or that the loop diverged.
    pub fn worst_step(&self) -> String {
        match (self.diverged_at_travel_v, self.worst_overshoot_pct) {
            (Some(_), _) | (None, None) => "the step diverges".into(),
            (None, Some(os)) => format!("worst step OS {os:.2} %"),
        }
    }
}

/// The recommended interval and its design.
#[derive(Debug, Clone, Serialize)]
pub struct Recommended {
    pub kappa_max: f64,
    /// How it was chosen.
    pub how: String,
    pub within_promise: bool,
    pub design: JudgedDesign,
    /// The configured (paper's) interval's design, for comparison.
    pub paper: JudgedDesign,
    /// `fc(1)` of the recommended design over the paper's, minus 1 (negative: bandwidth
    /// given up for the verified band).
    pub fc_change_at_kappa_1: f64,
    /// The largest κ̄' below `kappa_max` whose design breaks its promise (the configured
    /// one or one the search tried): with `design`, the bracket of the smallest κ̄ that
    /// keeps it. Absent (and said so under `undefined`) when the configured interval keeps
    /// its promise, or when no κ̄' does.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub broken_below: Option<JudgedDesign>,
    /// Designs made and verified by the search.
    pub designs_tried: usize,
    /// Every κ̄' the search tried, in order, with its outcome.
    pub search: Vec<SearchStep>,
    #[serde(skip_serializing_if = "Undefined::is_empty")]
    pub undefined: Undefined,
}

/// One κ̄' of the search.
#[derive(Debug, Clone, Serialize)]
pub struct SearchStep {
    pub kappa_max: f64,
    /// The verified design (absent when there is none; `undefined` says why).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub design: Option<JudgedDesign>,
    #[serde(skip_serializing_if = "Undefined::is_empty")]
    pub undefined: Undefined,
}

/// What `verify` reports.
#[derive(Debug, Clone, Serialize)]
pub struct Verification {
    pub model: String,
    pub compensated: bool,
    /// The design's κ̄ (the configured interval).
    pub kappa_max: f64,
    /// The κ intervals of the stage chain (normalised, κ = 1 its smallest gain), side by
    /// side: first-harmonic and slope bounds over the normalisation amplitudes, and both
    /// over the amplitudes the loops actually produced.
    pub intervals: Vec<Interval>,
    pub travels_v: Vec<f64>,
    pub sine_hz: f64,
    pub cases: Vec<VerifyCase>,
    /// Every case keeps its promise.
    pub all_within_promise: bool,
    /// The case nearest breaking its promise, or breaking it by the most ([`WorstCase`]).
    pub worst_case: WorstCase,
    /// A set of measured plants: the members verified (1-based; every member unless
    /// `--member`), each one plant instance.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub members: Vec<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub recommended: Option<Recommended>,
    /// Half travels below the resolution of a Prandtl–Ishlinskii stage model or compensator
    /// ([`PiModel::resolution_v`]): the model is not resolved at those motions, so the
    /// verdicts there say little about the real stage. Empty when none.
    pub warnings: Vec<String>,
    #[serde(skip_serializing_if = "Undefined::is_empty")]
    pub undefined: Undefined,
    /// A measured plant: the fitted model simulated in its place (absent on a set:
    /// `member_models`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub plant_model: Option<resetshape::lti::vector_fit::ModelUse>,
    /// A set of measured plants: the fitted model of each member verified (`members`), in
    /// that order, its error at the member's linear cross-overs.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub member_models: Vec<resetshape::lti::vector_fit::ModelUse>,
}

/// The warnings of [`Verification::warnings`]: half travels below the resolution of the
/// PI stage model and of the PI compensator.
fn resolution_warnings(model: &FittedModel, settings: &VerifySettings) -> Vec<String> {
    let half: Vec<f64> = settings.travels_v.iter().map(|t| t / 2.0).collect();
    let mut warnings = Vec::new();
    if let FittedModel::Pi(m) = model {
        warnings.extend(m.resolution_warning(&half, "stage model: the half travels (--travels-v)"));
    }
    if let Some(c) = &settings.compensator {
        warnings.extend(c.resolution_warning(&half, "compensator: the half travels (--travels-v)"));
    }
    warnings
}

/// Fixed-κ bands of one loop (unit amplitude).
struct Bands {
    overshoot: [f64; 2],
    step_iae: [f64; 2],
    step_resets: [usize; 2],
    sine_iae: [f64; 2],
    sine_resets: [usize; 2],
}

fn span(v: impl Iterator<Item = f64>) -> [f64; 2] {
    v.fold([f64::INFINITY, f64::NEG_INFINITY], |[a, b], x| {
        [a.min(x), b.max(x)]
    })
}

fn span_usize(v: impl Iterator<Item = usize>) -> [usize; 2] {
    v.fold([usize::MAX, 0], |[a, b], x| [a.min(x), b.max(x)])
}

/// A fixed-κ run of the promised band: the design promised a stable loop there, so a
/// divergence is an error naming the run.
fn run(
    lp: &ResetLoop,
    r: &Reference,
    o: &SampledOptions,
    op: Option<&mut dyn InputOperator>,
    what: &str,
) -> Result<Metrics> {
    match run_case(lp, r, o, op)? {
        CaseRun::Completed(m) => Ok(m),
        CaseRun::Diverged { t_s, .. } => Err(Error::Numerics(format!(
            "{what}: the loop diverged at t = {t_s} s"
        ))),
    }
}

/// How one run with the stage ended.
enum CaseRun {
    Completed(Metrics),
    /// The loop diverged at `t_s` after `resets` resets.
    Diverged {
        t_s: f64,
        resets: usize,
    },
}

fn run_case(
    lp: &ResetLoop,
    r: &Reference,
    o: &SampledOptions,
    op: Option<&mut dyn InputOperator>,
) -> Result<CaseRun> {
    let t = simulate_sampled(lp, r, o, op)?;
    match t.outcome {
        Outcome::Unstable { t_s } => Ok(CaseRun::Diverged {
            t_s,
            resets: t.reset_times_s.len(),
        }),
        Outcome::Completed => Ok(CaseRun::Completed(Metrics::of(&t, r, None)?)),
    }
}

fn bands(full: &ResetLoop, kappa_max: f64, s: &VerifySettings, name: &str) -> Result<Bands> {
    let n = s.kappa_points;
    let kappas: Vec<f64> = (0..n)
        .map(|i| 1.0 + (kappa_max - 1.0) * i as f64 / (n - 1) as f64)
        .collect();
    let step = Reference::Step { amplitude: 1.0 };
    let sine = Reference::Sine {
        amplitude: 1.0,
        f_hz: s.sine_hz,
    };
    let runs: Vec<(Metrics, Metrics)> = kappas
        .par_iter()
        .map(|&k| {
            let lp = full.with_plant_gain(k);
            let what = format!("{name} at fixed κ = {k:.4}");
            Ok((
                run(&lp, &step, &s.sampled, None, &what)?,
                run(&lp, &sine, &s.sampled, None, &what)?,
            ))
        })
        .collect::<Result<_>>()?;
    let os = runs
        .iter()
        .map(|(m, _)| m.overshoot_pct)
        .collect::<Option<Vec<f64>>>()
        .ok_or_else(|| {
            Error::Numerics(format!(
                "{name}: a fixed-κ step response has no overshoot (no finite peak)"
            ))
        })?;
    Ok(Bands {
        overshoot: span(os.into_iter()),
        step_iae: span(runs.iter().map(|(m, _)| m.iae)),
        step_resets: span_usize(runs.iter().map(|(m, _)| m.resets)),
        sine_iae: span(runs.iter().map(|(_, m)| m.iae)),
        sine_resets: span_usize(runs.iter().map(|(_, m)| m.resets)),
    })
}

/// The stage chain for one run (fresh state), split for the loop.
struct Stage<'a> {
    model: &'a FittedModel,
    compensator: Option<&'a InverseCompensator>,
    norm: Vec<f64>,
}

impl Stage<'_> {
    fn actuator(&self, electrical: Option<&StateSpace>, fs_hz: f64) -> Result<HystereticActuator> {
        let mut a = HystereticActuator::new(
            self.model.clone(),
            self.compensator.cloned(),
            &self.norm,
            0.0,
        )?;
        if let Some(pe) = electrical {
            a = a.with_electrical(pe, fs_hz)?;
        }
        Ok(a)
    }
}

/// The judged loop of `report` (module doc): its controller's name (as [`controllers`]
/// names it) and its κ sweep.
fn judged_loop(report: &DesignReport) -> (&'static str, &KappaSweep) {
    match (&report.cglp, &report.reset) {
        (Some(c), _) => ("cglp", &c.sweep),
        (None, Some(r)) => ("reset", &r.sweep),
        (None, None) => ("robust_linear", &report.linear.sweep),
    }
}

/// Why `cglp_tuned` is not verified for `problem`, when that is because of the
/// configuration (a `[reset]` loop: the tuning is the CgLp's).
fn tuned_not_verified(problem: &Problem) -> Option<&'static str> {
    problem.reset.is_some().then_some(
        "the tuning is the CgLp's (a FORE and its lead, [cglp]): the [reset] loop is \
         verified as configured, without a tuned loop beside it",
    )
}

/// The controllers verified: robust linear, the configured reset loop (`cglp` or
/// `reset`), and (beside a fixed CgLp) the tool's tuned CgLp.
fn verified_controllers(
    problem: &Problem,
    report: &DesignReport,
    with_tuned: bool,
    progress: &dyn Progress,
) -> Result<Vec<Controller>> {
    // The loops of `simulate` without the non-robust linear one (it has no κ interval).
    let mut v: Vec<Controller> = controllers(problem, report)?
        .into_iter()
        .filter(|c| c.name != "nonrobust_linear")
        .collect();
    let fixed = matches!(problem.cglp, Some(crate::config::CglpRequest::Fixed { .. }));
    if with_tuned && fixed && report.cglp.is_some() {
        // Without a tuned CgLp (none is feasible) the verification runs the other loops;
        // the design JSON of the same problem says why.
        if let Ok((t, _)) = tuned_for_comparison(problem, report, progress) {
            v.push(Controller {
                name: "cglp_tuned",
                chain: t.params.chain()?.then(&problem.linear),
                kp: t.sweep.kp,
            });
        }
    }
    Ok(v)
}

/// Checks the settings; errors name the field (`travels_v[i]`, `sine_hz`, `kappa_points`).
pub fn check_settings(s: &VerifySettings) -> Result<()> {
    // The travels and the sine frequency are the job's arguments (flags, keywords).
    check_arguments(s).map_err(Error::as_argument)?;
    resetshape::limits::count(
        "kappa_points",
        s.kappa_points,
        2,
        resetshape::limits::MAX_KAPPA_POINTS,
    )?;
    Ok(())
}

fn check_arguments(s: &VerifySettings) -> Result<()> {
    resetshape::limits::travels_v(
        "travels_v",
        &s.travels_v,
        resetshape::limits::MAX_VERIFY_TRAVELS,
    )?;
    resetshape::limits::frequency_hz("sine_hz", s.sine_hz)?;
    if s.sine_hz >= 0.5 * s.sampled.fs_hz {
        return Err(invalid(
            "sine_hz",
            format!(
                "must be below the simulation's Nyquist frequency {} Hz",
                0.5 * s.sampled.fs_hz
            ),
        ));
    }
    Ok(())
}

/// Verifies the designs of `problem` (report `report`) against the stage `model`.
/// Progress: one step per simulated hysteretic case, and one per design of the search.
///
/// # Errors
/// Bad settings (named by field), a model that cannot be compensated, a diverged run
/// (named by controller, travel and reference), and the errors of the design.
pub fn verify(
    problem: &Problem,
    report: &DesignReport,
    model: &FittedModel,
    settings: &VerifySettings,
    progress: &dyn Progress,
) -> Result<Verification> {
    check_settings(settings)?;
    let members = verified_members(problem, settings.member)?;
    let mut ctrls = verified_controllers(problem, report, true, progress)?;
    if !members.is_empty() {
        crate::time_response::at_set_gains(report, &mut ctrls);
    }
    // Every member one plant instance (its fitted model), or the plant itself.
    let plants: Vec<(Option<usize>, Problem)> = if members.is_empty() {
        vec![(None, problem.clone())]
    } else {
        members
            .iter()
            .map(|&m| {
                let mut p = problem.clone();
                p.plant = problem.plant_set[m - 1].1.clone();
                (Some(m), p)
            })
            .collect()
    };
    for (_, p) in &plants {
        plant_dc_gain(p)?;
    }
    let runs = plants.len() * settings.travels_v.len() * 2 * ctrls.len();
    if runs > resetshape::limits::MAX_VERIFY_RUNS {
        return Err(invalid(
            "member",
            format!(
                "{} members × {} travels × 2 references × {} controllers = {runs} runs with \
                 the stage, more than the {} one verification runs: verify one member",
                plants.len(),
                settings.travels_v.len(),
                ctrls.len(),
                resetshape::limits::MAX_VERIFY_RUNS
            ),
        )
        .as_argument());
    }
    let compensator = settings
        .compensator
        .as_ref()
        .map(|m| {
            let a_min = settings
                .travels_v
                .iter()
                .cloned()
                .fold(f64::INFINITY, f64::min);
            InverseCompensator::with_nominal_gain(m, 1e-3 * a_min / 2.0, 0.0)
        })
        .transpose()?;
    let stage = Stage {
        model,
        compensator: compensator.as_ref(),
        norm: normalisation(&settings.travels_v),
    };
    let kappa_max = problem.requirements.kappa_max();
    progress.start(runs as u64);
    progress.stage(&if members.is_empty() {
        format!("verifying ({runs} runs)")
    } else {
        format!(
            "verifying {} members × {} travels × 2 references × {} controllers ({runs} runs)",
            plants.len(),
            settings.travels_v.len(),
            ctrls.len()
        )
    });
    let mut cases = Vec::new();
    for (member, p) in &plants {
        for c in &ctrls {
            let mut v = verify_controller(p, c, kappa_max, &stage, settings, true, progress)?;
            for case in &mut v {
                case.member = *member;
            }
            cases.extend(v);
        }
    }
    progress.finish();

    let mut undefined = Undefined::default();
    if let Some(why) = tuned_not_verified(problem) {
        undefined.note("cglp_tuned", why);
    }
    let intervals = intervals(&stage, &cases, &mut undefined)?;
    let all_within_promise = cases.iter().all(|c| c.within_promise);
    let worst_case = worst_case(&cases)?;
    let recommended = if !members.is_empty() {
        undefined.note(
            "recommended",
            "not searched on a set of measured plants: the search redesigns the loops at \
             every κ̄' tried and verifies each design on every member; the set's own design \
             already carries the members' variation (κ̄ scales every member in addition)",
        );
        None
    } else if settings.recommend {
        Some(recommend(
            problem, report, &stage, settings, &cases, progress,
        )?)
    } else {
        undefined.note("recommended", "not searched (--no-recommend)");
        None
    };
    Ok(Verification {
        model: model.kind().family().to_string(),
        compensated: compensator.is_some(),
        kappa_max,
        intervals,
        travels_v: settings.travels_v.clone(),
        sine_hz: settings.sine_hz,
        cases,
        all_within_promise,
        worst_case,
        recommended,
        warnings: resolution_warnings(model, settings),
        undefined,
        plant_model: members
            .is_empty()
            .then(|| report.plant_model.clone())
            .flatten(),
        member_models: plants
            .iter()
            .filter_map(|(m, p)| {
                let at = report.frf_set.as_ref().zip(*m).map(|(s, m)| {
                    let fc = &s.members[m - 1].sweep.fc_hz;
                    vec![("linear fc(1)", fc.nominal), ("linear fc(κ̄)", fc.worst)]
                })?;
                crate::design::plant_model_use(&p.plant, &at, false)
            })
            .collect(),
        members,
    })
}

/// The members of a set verified (1-based): `member` alone, or every one; empty when the
/// plant is not a set. A member out of range, or a member on a plant that is not a set,
/// is refused by the argument's name.
fn verified_members(problem: &Problem, member: Option<usize>) -> Result<Vec<usize>> {
    let n = problem.plant_set.len();
    match member {
        None => Ok((1..=n).collect()),
        Some(m) if n == 0 => Err(invalid(
            "member",
            format!("is {m}, but the plant is not a set of measured plants (`kind = \"frf_set\"`)"),
        )
        .as_argument()),
        Some(m) if (1..=n).contains(&m) => Ok(vec![m]),
        Some(m) => Err(invalid(
            "member",
            format!("is {m}, but the set has members 1 to {n}"),
        )
        .as_argument()),
    }
}

/// The case of [`WorstCase`]: by how much each case passes (negative) or breaks
/// (positive) its promise, a diverged step the worst of all.
fn worst_case(cases: &[VerifyCase]) -> Result<WorstCase> {
    // (diverged, how bad): a diverged case outranks every finite excess, the smallest
    // travel first; then a step's overshoot over its promised maximum.
    let badness = |c: &VerifyCase| -> (bool, f64) {
        match (&c.outcome, c.overshoot_pct, c.promised_overshoot_pct) {
            (Outcome::Unstable { .. }, ..) => (true, -c.travel_v),
            (_, Some(os), Some([_, hi])) => (false, os - hi - OVERSHOOT_TOLERANCE_PCT),
            _ => (false, f64::NEG_INFINITY),
        }
    };
    let worse = |a: (bool, f64), b: (bool, f64)| (a.0 && !b.0) || (a.0 == b.0 && a.1 > b.1);
    let c = cases
        .iter()
        .filter(|c| c.reference == "step" || !matches!(c.outcome, Outcome::Completed))
        // the first of equally bad cases (member, controller, travel order)
        .reduce(|best, c| {
            if worse(badness(c), badness(best)) {
                c
            } else {
                best
            }
        })
        .ok_or_else(|| Error::Design("no case to verify".into()))?;
    Ok(WorstCase {
        member: c.member,
        controller: c.controller.clone(),
        travel_v: c.travel_v,
        reference: c.reference.clone(),
        within_promise: c.within_promise,
    })
}

/// The normalisation amplitudes of the stage: a small-signal one (10⁻³ of the smallest
/// half travel) and every half travel ([`resetshape::hysteresis::TravelRangeOptions`]).
fn normalisation(travels_v: &[f64]) -> Vec<f64> {
    let half_min = travels_v.iter().cloned().fold(f64::INFINITY, f64::min) / 2.0;
    std::iter::once(1e-3 * half_min)
        .chain(travels_v.iter().map(|t| t / 2.0))
        .collect()
}

fn verify_controller(
    problem: &Problem,
    c: &Controller,
    kappa_max: f64,
    stage: &Stage<'_>,
    s: &VerifySettings,
    with_sine: bool,
    progress: &dyn Progress,
) -> Result<Vec<VerifyCase>> {
    let full = ResetLoop::from_chains(c.kp, &c.chain, &problem.plant)?;
    let b = bands(&full, kappa_max, s, c.name)?;
    let (lp, pe) = split_at_stage(problem, full)?;
    let dc = plant_dc_gain(problem)?;
    let jobs: Vec<(usize, f64, bool)> = s
        .travels_v
        .iter()
        .enumerate()
        .flat_map(|(i, &t)| [(i, t, true), (i, t, false)])
        .filter(|&(_, _, is_step)| is_step || with_sine)
        .collect();
    jobs.par_iter()
        .map(|&(i, travel, is_step)| {
            let mut act = stage.actuator(pe.as_ref(), s.sampled.fs_hz)?;
            Hysteresis::reset(&mut act);
            let h = resetshape::limits::reference_of_travel(
                &format!("travels_v[{i}]"),
                travel,
                dc * act.step(travel),
            )
            .map_err(Error::as_argument)?
                / dc;
            InputOperator::reset(&mut act);
            let (r, kind) = if is_step {
                (Reference::Step { amplitude: dc * h }, "step")
            } else {
                (
                    Reference::Sine {
                        amplitude: dc * travel / 2.0,
                        f_hz: s.sine_hz,
                    },
                    "sine",
                )
            };
            let run = run_case(&lp, &r, &s.sampled, Some(&mut act))?;
            let amp = match r {
                Reference::Step { amplitude } | Reference::Sine { amplitude, .. } => {
                    amplitude.abs()
                }
                _ => 1.0,
            };
            let stage_amplitude_v = act.input_range_v().map_or(0.0, |(lo, hi)| 0.5 * (hi - lo));
            let mut undefined = Undefined::default();
            let (m, outcome, resets) = match run {
                CaseRun::Completed(m) => (Some(m.clone()), Outcome::Completed, m.resets),
                CaseRun::Diverged { t_s, resets } => {
                    let why = format!(
                        "the loop diverged at t = {t_s:.6} s: the stage's gain leaves what this \
                         loop tolerates"
                    );
                    undefined.note("iae", &why);
                    undefined.note("stage_amplitude_v", &why);
                    if is_step {
                        undefined.note("overshoot_pct", &why);
                    }
                    (None, Outcome::Unstable { t_s }, resets)
                }
            };
            let (overshoot_pct, promised, within) = match (&m, is_step) {
                (None, true) => (None, Some(b.overshoot), false),
                (None, false) => {
                    undefined.note(
                        "promised_overshoot_pct",
                        "a sine reference has no step response",
                    );
                    (None, None, false)
                }
                (Some(m), true) => match m.overshoot_pct {
                    Some(os) => (
                        Some(os),
                        Some(b.overshoot),
                        os <= b.overshoot[1] + OVERSHOOT_TOLERANCE_PCT,
                    ),
                    None => {
                        undefined.note("overshoot_pct", "the step response has no finite peak");
                        (None, Some(b.overshoot), false)
                    }
                },
                (Some(m), false) => {
                    for f in ["overshoot_pct", "promised_overshoot_pct"] {
                        undefined.note(f, "a sine reference has no step response");
                    }
                    (
                        None,
                        None,
                        m.iae <= b.sine_iae[1] * amp * (1.0 + IAE_REL_TOLERANCE),
                    )
                }
            };
            let (iae_band, resets_band) = if is_step {
                (b.step_iae, b.step_resets)
            } else {
                (b.sine_iae, b.sine_resets)
            };
            progress.advance(1);
            Ok(VerifyCase {
                member: None,
                controller: c.name.to_string(),
                travel_v: travel,
                reference: kind.to_string(),
                amplitude_um: amp,
                overshoot_pct,
                promised_overshoot_pct: promised,
                iae: m.map(|m| m.iae),
                promised_iae: [iae_band[0] * amp, iae_band[1] * amp],
                resets,
                promised_resets: resets_band,
                outcome,
                stage_amplitude_v: (outcome == Outcome::Completed).then_some(stage_amplitude_v),
                within_promise: within,
                undefined,
            })
        })
        .collect()
}

/// The intervals of the stage chain side by side (module doc of `verify`).
fn intervals(
    stage: &Stage<'_>,
    cases: &[VerifyCase],
    undefined: &mut Undefined,
) -> Result<Vec<Interval>> {
    let mut chain = stage.actuator(None, 1.0)?;
    let mut out = Vec::new();
    let first_harmonic = |chain: &mut HystereticActuator, amps: &[f64]| -> Result<f64> {
        Ok(equivalent_gain(chain, amps, 0.0, Compensation::None)?.kappa_max)
    };
    let slope = |chain: &mut HystereticActuator, amps: &[f64]| -> Result<f64> {
        let pairs: Vec<(f64, f64)> = amps
            .iter()
            .map(|&a| sampled_slope_bounds(chain, a, 0.0))
            .collect::<Result<_>>()?;
        Ok(SlopeBounds::from_pairs(amps, &pairs)?.kappa_max_slope)
    };
    let norm = stage.norm.clone();
    out.push(Interval {
        method: "first_harmonic".into(),
        kappa_max: first_harmonic(&mut chain, &norm)?,
        amplitudes_v: norm.clone(),
    });
    out.push(Interval {
        method: "slope".into(),
        kappa_max: slope(&mut chain, &norm)?,
        amplitudes_v: norm.clone(),
    });
    let mut seen: Vec<f64> = cases
        .iter()
        .filter_map(|c| c.stage_amplitude_v)
        .filter(|a| *a > 0.0)
        .collect();
    seen.sort_by(f64::total_cmp);
    seen.dedup_by(|a, b| (*a - *b).abs() <= 1e-9 * b.abs());
    if seen.is_empty() {
        undefined.note("intervals.seen", "no case moved the stage");
    } else {
        let mut amps = vec![norm[0]];
        amps.extend(seen);
        out.push(Interval {
            method: "first_harmonic_seen".into(),
            kappa_max: first_harmonic(&mut chain, &amps)?,
            amplitudes_v: amps.clone(),
        });
        out.push(Interval {
            method: "slope_seen".into(),
            kappa_max: slope(&mut chain, &amps)?,
            amplitudes_v: amps,
        });
    }
    Ok(out)
}

/// The judged controller's design at `kappa_max` verified over the travels (step cases).
fn judge(
    problem: &Problem,
    kappa_max: f64,
    stage: &Stage<'_>,
    s: &VerifySettings,
) -> Result<JudgedDesign> {
    let mut p = problem.clone();
    p.requirements = Requirements::new(
        kappa_max,
        problem.requirements.pm_min_deg(),
        problem.requirements.pm_max_deg(),
    )?;
    let report = design_with(&p, Scope::Loops, &resetshape::progress::NoProgress)?;
    let (name, sweep) = judged_loop(&report);
    let c = verified_controllers(&p, &report, false, &resetshape::progress::NoProgress)?
        .into_iter()
        .find(|c| c.name == name)
        .ok_or_else(|| Error::Design("no controller to judge".into()))?;
    if !sweep.robust {
        return Err(Error::Design(format!(
            "the {} design for κ̄ = {kappa_max:.4} leaves the phase-margin band [{}, {}]° \
             somewhere in [1, κ̄]: no robust design",
            c.name,
            problem.requirements.pm_min_deg(),
            problem.requirements.pm_max_deg()
        )));
    }
    let cases = verify_controller(
        &p,
        &c,
        kappa_max,
        stage,
        s,
        false,
        &resetshape::progress::NoProgress,
    )?;
    judged(
        c.name,
        kappa_max,
        sweep.fc_hz.nominal,
        sweep.fc_hz.worst,
        &cases,
    )
}

fn judged(
    name: &str,
    kappa_max: f64,
    fc1: f64,
    fck: f64,
    cases: &[VerifyCase],
) -> Result<JudgedDesign> {
    let steps: Vec<&VerifyCase> = cases
        .iter()
        .filter(|x| x.controller == name && x.reference == "step")
        .collect();
    let diverged_at_travel_v = steps
        .iter()
        .filter(|x| matches!(x.outcome, Outcome::Unstable { .. }))
        .map(|x| x.travel_v)
        .min_by(f64::total_cmp);
    let worst = steps
        .iter()
        .filter(|x| x.outcome == Outcome::Completed)
        .map(|x| x.overshoot_pct.map(|os| (x.travel_v, os)))
        .collect::<Option<Vec<(f64, f64)>>>()
        .ok_or_else(|| Error::Numerics(format!("{name}: a step response has no overshoot")))?
        .into_iter()
        .max_by(|a, b| a.1.total_cmp(&b.1));
    let worst_travel_v = diverged_at_travel_v
        .or(worst.map(|w| w.0))
        .ok_or_else(|| Error::Design("no step case to judge".into()))?;
    let promised = steps
        .first()
        .and_then(|x| x.promised_overshoot_pct)
        .ok_or_else(|| Error::Design("no step case to judge".into()))?;
    Ok(JudgedDesign {
        kappa_max,
        controller: name.to_string(),
        fc_hz_at_kappa_1: fc1,
        fc_hz_at_kappa_max: fck,
        worst_overshoot_pct: worst.map(|w| w.1),
        worst_travel_v,
        diverged_at_travel_v,
        promised_overshoot_pct: promised,
        within_promise: steps.iter().all(|x| x.within_promise),
    })
}

fn recommend(
    problem: &Problem,
    report: &DesignReport,
    stage: &Stage<'_>,
    s: &VerifySettings,
    cases: &[VerifyCase],
    progress: &dyn Progress,
) -> Result<Recommended> {
    let k0 = problem.requirements.kappa_max();
    let (name, sweep) = judged_loop(report);
    let paper = judged(name, k0, sweep.fc_hz.nominal, sweep.fc_hz.worst, cases)?;
    let done = |design: JudgedDesign, how: String, search: Vec<SearchStep>, paper: JudgedDesign| {
        // The bracket's lower end: the largest broken κ̄' below a design that keeps it.
        let broken_below = design
            .within_promise
            .then(|| {
                std::iter::once(&paper)
                    .chain(search.iter().filter_map(|x| x.design.as_ref()))
                    .filter(|j| !j.within_promise && j.kappa_max < design.kappa_max)
                    .max_by(|a, b| a.kappa_max.total_cmp(&b.kappa_max))
                    .cloned()
            })
            .flatten();
        let mut undefined = Undefined::default();
        if broken_below.is_none() {
            undefined.note(
                "broken_below",
                if design.within_promise {
                    "the configured interval's design keeps its promise: nothing below it was tried"
                } else {
                    "no κ̄' tried keeps its promise: there is no bracket"
                },
            );
        }
        Recommended {
            kappa_max: design.kappa_max,
            how,
            within_promise: design.within_promise,
            fc_change_at_kappa_1: design.fc_hz_at_kappa_1 / paper.fc_hz_at_kappa_1 - 1.0,
            design,
            paper,
            broken_below,
            designs_tried: search.len(),
            search,
            undefined,
        }
    };
    let mut search = Vec::new();
    let try_one = |k: f64, search: &mut Vec<SearchStep>| -> Option<JudgedDesign> {
        progress.advance(1);
        let r = judge(problem, k, stage, s);
        let mut undefined = Undefined::default();
        if let Err(e) = &r {
            undefined.note("design", e.to_string());
        }
        search.push(SearchStep {
            kappa_max: k,
            design: r.as_ref().ok().cloned(),
            undefined,
        });
        r.ok()
    };
    if paper.within_promise {
        return Ok(done(
            paper.clone(),
            "the configured interval: its design already keeps its promise".into(),
            search,
            paper,
        ));
    }
    progress.start((MAX_GROWTH_STEPS + BISECTION_STEPS) as u64);
    progress.stage("searching κ̄");
    let mut lo = k0;
    let mut pass: Option<JudgedDesign> = None;
    let mut last_designed = paper.clone();
    let mut stop_reason = format!(
        "none: no κ̄' up to {:.4} (×1.25 steps) keeps its promise; the last one designed is \
         shown. {NO_INTERVAL_HINT}",
        k0 * 1.25f64.powi(MAX_GROWTH_STEPS as i32)
    );
    for i in 1..=MAX_GROWTH_STEPS {
        let k = k0 * 1.25f64.powi(i as i32);
        if k > resetshape::limits::MAX_KAPPA {
            break;
        }
        match try_one(k, &mut search) {
            Some(j) if j.within_promise => {
                pass = Some(j);
                break;
            }
            Some(j) => {
                lo = k;
                last_designed = j;
            }
            None => {
                stop_reason = format!(
                    "none: no κ̄' up to {lo:.4} keeps its promise, and there is no robust \
                     design for κ̄' = {k:.4} (see search); the last one designed is shown. \
                     {NO_INTERVAL_HINT}"
                );
                break;
            }
        }
    }
    let Some(mut best) = pass else {
        progress.finish();
        return Ok(done(last_designed, stop_reason, search, paper));
    };
    let mut hi = best.kappa_max;
    for _ in 0..BISECTION_STEPS {
        let mid = (lo * hi).sqrt();
        match try_one(mid, &mut search) {
            Some(j) if j.within_promise => {
                hi = mid;
                best = j;
            }
            _ => lo = mid,
        }
    }
    progress.finish();
    let tried = search.len();
    Ok(done(
        best,
        format!(
            "the smallest κ̄' ≥ {k0:.4} found ({tried} designs: ×1.25 steps, then {BISECTION_STEPS} \
             geometric bisections) whose design's verified worst step overshoot over the \
             travels stays within the band its own interval promises"
        ),
        search,
        paper,
    ))
}

/// What `verify` prints: the intervals, one line per case, the verdict and the
/// recommendation.
pub fn verify_text(v: &Verification) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    for m in v.plant_model.iter().chain(&v.member_models) {
        let _ = writeln!(s, "{}", crate::text::plant_model_line(m));
    }
    let _ = writeln!(
        s,
        "Verification against the hysteretic stage ({}, {}), design κ̄ = {:.4}",
        v.model,
        if v.compensated {
            "behind its PI inverse"
        } else {
            "uncompensated"
        },
        v.kappa_max
    );
    let _ = writeln!(s, "κ intervals of the stage (κ = 1: its smallest gain):");
    for i in &v.intervals {
        let _ = writeln!(s, "  {:<22} κ̄ = {:.4}", i.method, i.kappa_max);
    }
    if !v.members.is_empty() {
        let _ = writeln!(
            s,
            "a set of measured plants: members {:?} verified, each its fitted model at the set's gains",
            v.members
        );
    }
    let _ = writeln!(
        s,
        "{}controller      travel V  ref    OS %    promised OS %     IAE        promised IAE           resets  within",
        if v.members.is_empty() { "" } else { "member  " }
    );
    for c in &v.cases {
        let os = c
            .overshoot_pct
            .map_or("-".to_string(), |x| format!("{x:.2}"));
        let pos = c
            .promised_overshoot_pct
            .map_or("-".to_string(), |[a, b]| format!("{a:.2} .. {b:.2}"));
        let iae = c.iae.map_or("diverged".to_string(), |x| format!("{x:.3e}"));
        let _ = writeln!(
            s,
            "{}{:<15} {:>8.2}  {:<5} {:>6}  {:>15}  {:>10}  {:.3e} .. {:.3e}  {:>6}  {}",
            c.member.map_or(String::new(), |m| format!("{m:>6}  ")),
            c.controller,
            c.travel_v,
            c.reference,
            os,
            pos,
            iae,
            c.promised_iae[0],
            c.promised_iae[1],
            c.resets,
            match c.outcome {
                Outcome::Unstable { t_s } => format!("NO: diverged at t = {:.2} ms", 1e3 * t_s),
                Outcome::Completed if c.within_promise => "yes".into(),
                Outcome::Completed => "NO".into(),
            }
        );
    }
    let _ = writeln!(
        s,
        "verdict: {}",
        if v.all_within_promise {
            "every loop stays within what the κ interval promised"
        } else {
            "some loops leave what the κ interval promised (NO above)"
        }
    );
    let w = &v.worst_case;
    if !v.members.is_empty() {
        let _ = writeln!(
            s,
            "worst case: {}{} {} at {} V ({})",
            w.member.map_or(String::new(), |m| format!("member {m}, ")),
            w.controller,
            w.reference,
            w.travel_v,
            if w.within_promise {
                "keeps its promise"
            } else {
                "breaks its promise"
            }
        );
    }
    for w in &v.warnings {
        let _ = writeln!(s, "warning: {w}");
    }
    if let (true, Some(why)) = (!v.members.is_empty(), v.undefined.reason("recommended")) {
        let _ = writeln!(s, "κ̄ recommendation: {why}");
    }
    if let Some(why) = v.undefined.reason("cglp_tuned") {
        let _ = writeln!(s, "not verified: cglp_tuned: {why}");
    }
    if let Some(r) = &v.recommended {
        let d = |j: &JudgedDesign| {
            format!(
                "κ̄ {:.4}: {} fc(1) {:.1} Hz, {} at {} V against promised {:.2} .. {:.2} % ({})",
                j.kappa_max,
                j.controller,
                j.fc_hz_at_kappa_1,
                j.worst_step(),
                j.worst_travel_v,
                j.promised_overshoot_pct[0],
                j.promised_overshoot_pct[1],
                if j.within_promise {
                    "keeps its promise"
                } else {
                    "breaks its promise"
                }
            )
        };
        let _ = writeln!(s, "configured  {}", d(&r.paper));
        let _ = writeln!(s, "{}", recommendation_text(r));
        if r.design.kappa_max != r.paper.kappa_max {
            let _ = writeln!(s, "  its design {}", d(&r.design));
            let _ = writeln!(
                s,
                "  fc(1) {:+.1} % vs the configured interval",
                100.0 * r.fc_change_at_kappa_1
            );
        }
        let _ = writeln!(s, "  how: {}", r.how);
    }
    s
}

/// The recommendation as a result: the smallest κ̄ whose design keeps its promise, with
/// the broken κ̄ just below it and the travel where it breaks; the configured κ̄ when it
/// keeps its own; or that none was found up to the largest κ̄ designed.
fn recommendation_text(r: &Recommended) -> String {
    match (r.within_promise, &r.broken_below) {
        (true, Some(b)) => format!(
            "smallest κ̄ whose design keeps its promise: {:.4} (at {:.4} the promise breaks at \
             {} V: {} against at most {:.2} %)",
            r.kappa_max,
            b.kappa_max,
            b.worst_travel_v,
            b.worst_step(),
            b.promised_overshoot_pct[1]
        ),
        (true, None) => format!(
            "the configured κ̄ {:.4} keeps its promise: no larger interval is needed",
            r.kappa_max
        ),
        (false, _) => format!(
            "no κ̄ up to {:.4} keeps its promise (there its design breaks it at {} V: {} \
             against at most {:.2} %)",
            r.kappa_max,
            r.design.worst_travel_v,
            r.design.worst_step(),
            r.design.promised_overshoot_pct[1]
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn judged(kappa_max: f64, worst: f64, at: f64, within_promise: bool) -> JudgedDesign {
        JudgedDesign {
            kappa_max,
            controller: "cglp".into(),
            fc_hz_at_kappa_1: 250.0,
            fc_hz_at_kappa_max: 400.0,
            worst_overshoot_pct: Some(worst),
            worst_travel_v: at,
            diverged_at_travel_v: None,
            promised_overshoot_pct: [8.0, 13.0],
            within_promise,
        }
    }

    fn recommended(design: JudgedDesign, broken_below: Option<JudgedDesign>) -> Recommended {
        Recommended {
            kappa_max: design.kappa_max,
            how: String::new(),
            within_promise: design.within_promise,
            paper: judged(1.6165, 20.0, 0.5, false),
            design,
            broken_below,
            fc_change_at_kappa_1: 0.0,
            designs_tried: 0,
            search: Vec::new(),
            undefined: Undefined::default(),
        }
    }

    fn case(member: usize, travel_v: f64, os: Option<f64>, diverged: bool) -> VerifyCase {
        VerifyCase {
            member: Some(member),
            controller: "cglp".into(),
            travel_v,
            reference: "step".into(),
            amplitude_um: 1.0,
            overshoot_pct: os,
            promised_overshoot_pct: Some([8.0, 13.0]),
            iae: os.map(|_| 1.0),
            promised_iae: [1.0, 1.0],
            resets: 0,
            promised_resets: [0, 0],
            outcome: if diverged {
                Outcome::Unstable { t_s: 1e-3 }
            } else {
                Outcome::Completed
            },
            stage_amplitude_v: None,
            within_promise: !diverged && os.is_some_and(|x| x <= 13.05),
            undefined: Undefined::default(),
        }
    }

    #[test]
    fn the_worst_case_is_a_diverged_run_at_the_smallest_travel_else_the_largest_excess() {
        // Closed form of the ordering: divergence before any overshoot, the smallest
        // travel among diverged runs (however close the travels), else the largest
        // overshoot over the promised maximum; ties keep the first case.
        let cases = [
            case(1, 1.0, Some(20.0), false),
            case(2, 5.0, None, true),
            case(3, 0.5, None, true),
            case(4, 0.5, None, true),
        ];
        let w = worst_case(&cases).unwrap();
        assert_eq!((w.member, w.travel_v), (Some(3), 0.5));
        let cases = [
            case(1, 1.0, Some(12.0), false),
            case(2, 2.0, Some(14.0), false),
        ];
        let w = worst_case(&cases).unwrap();
        assert_eq!(
            (w.member, w.travel_v, w.within_promise),
            (Some(2), 2.0, false)
        );
    }

    #[test]
    fn the_recommendation_reads_as_a_result() {
        // The bracket found by the search: the smallest κ̄ that keeps the promise, the
        // largest below it that breaks it, and where.
        let found = recommended(
            judged(1.83, 12.0, 7.5, true),
            Some(judged(1.80, 14.2, 7.5, false)),
        );
        assert_eq!(
            recommendation_text(&found),
            "smallest κ̄ whose design keeps its promise: 1.8300 (at 1.8000 the promise breaks \
             at 7.5 V: worst step OS 14.20 % against at most 13.00 %)"
        );
        let kept = recommended(judged(1.6165, 12.0, 10.0, true), None);
        assert!(recommendation_text(&kept).starts_with("the configured κ̄ 1.6165 keeps"));
        let none = recommended(judged(4.9332, 28.7, 0.5, false), None);
        assert!(recommendation_text(&none).starts_with("no κ̄ up to 4.9332 keeps its promise"));
        for r in [&found, &kept, &none] {
            assert!(!recommendation_text(r).contains("broken"));
        }
    }
}
