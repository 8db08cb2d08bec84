//! The time-domain comparison of docs/method.md §7 (`resetshape simulate`): the robust linear loop,
//! the CgLp and the non-robust linear loop, over a κ grid and a set of references, by the
//! exact event-located simulator or the sampled digital controller. For sine references
//! the steady state is compared with the describing-function predictions: the first
//! harmonic of the error against `|𝒮1|·A`, and the peak error against `|𝒮∞|·A`.

use rayon::prelude::*;
use serde::Serialize;

use crate::config::{Problem, SimulationSpec};
use crate::design::DesignReport;
use resetshape::closed_loop::block::Chain;
use resetshape::closed_loop::periodic_orbit::{periodic_orbit, OrbitSettings};
use resetshape::closed_loop::pseudo_sensitivity::{closed_loop, HarmonicSettings};
use resetshape::closed_loop::reset_loop::ResetLoop;
use resetshape::closed_loop::steady_state::steady_state_resets;
use resetshape::error::{Error, Result};
use resetshape::lti::frequency::rad_s;
use resetshape::progress::{NoProgress, Progress};
use resetshape::reset::hosidf::Workspace;
use resetshape::simulation::hybrid::{simulate_exact, ExactOptions};
use resetshape::simulation::metrics::Metrics;
use resetshape::simulation::reference::Reference;
use resetshape::simulation::sampled::{simulate_sampled, SampledOptions};
use resetshape::simulation::{Outcome, SteadyStateHarmonics, Trajectory};
use resetshape::undefined::Undefined;

/// A controller of the comparison: name, controller chain (with its reset element) and KP.
#[derive(Debug, Clone)]
pub struct Controller {
    pub name: &'static str,
    pub chain: Chain,
    pub kp: f64,
}

/// The controllers a design report defines, in the order of docs/method.md §7.
pub fn controllers(problem: &Problem, report: &DesignReport) -> Result<Vec<Controller>> {
    let mut v = vec![Controller {
        name: "robust_linear",
        chain: problem.linear.clone(),
        kp: report.linear.sweep.kp,
    }];
    if let Some(c) = &report.cglp {
        v.push(Controller {
            name: "cglp",
            chain: c.params.chain()?.then(&problem.linear),
            kp: c.sweep.kp,
        });
    }
    if let Some(r) = &report.reset {
        v.push(Controller {
            name: "reset",
            chain: r.controller_chain(&problem.linear),
            kp: r.sweep.kp,
        });
    }
    if let Some(n) = &report.nonrobust_linear {
        v.push(Controller {
            name: "nonrobust_linear",
            chain: problem.linear.clone(),
            kp: n.kp,
        });
    }
    Ok(v)
}

/// Which simulator ran (JSON: `exact`, `sampled`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SimulationMethod {
    /// Event-located continuous-time simulation.
    Exact,
    /// The sampled digital controller at `fs_hz`.
    Sampled,
}

impl std::fmt::Display for SimulationMethod {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            SimulationMethod::Exact => "exact",
            SimulationMethod::Sampled => "sampled",
        })
    }
}

/// Describing-function check of one sine case.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct DfCheck {
    /// `|e1| / (|𝒮1| A) − 1` (the steady state's first harmonic against the SIDF
    /// prediction): from the exact periodic orbit of the continuous loop (any number of
    /// resets, [`resetshape::closed_loop::periodic_orbit`], the points of `design`'s
    /// `df_prediction`) when the simulation is exact and the orbit converges, else from
    /// the simulated window (`deviations_source`).
    pub first_harmonic_rel_dev: f64,
    /// `max|e| / (|𝒮∞| A) − 1` over a period of the steady state, from the same source.
    pub peak_rel_dev: f64,
    /// Where the two deviations come from: `periodic_orbit` or `simulated_window`.
    pub deviations_source: ResetsSource,
    /// The two deviations in the simulation's last `periods` periods (they carry what is
    /// left of the start-up transient).
    pub window_first_harmonic_rel_dev: f64,
    pub window_peak_rel_dev: f64,
    pub periods: usize,
    /// Resets per period of the steady state; the describing functions assume two (one
    /// per zero crossing of the trigger). From the exact periodic orbit of the continuous
    /// loop at this κ and frequency when it says how many
    /// ([`resetshape::closed_loop::steady_state::steady_state_resets`], the criterion of
    /// `design`'s two-resets check), else counted in the simulated window (`resets_source`).
    /// `resets` of the case counts the whole run, start-up transient included.
    pub resets_per_period: f64,
    /// Where `resets_per_period` comes from: `periodic_orbit` or `simulated_window`.
    pub resets_source: ResetsSource,
    /// Resets per period counted in the simulation's last `periods` periods: equal to
    /// `resets_per_period` once the start-up transient has decayed by then.
    pub window_resets_per_period: f64,
}

/// Where [`DfCheck::resets_per_period`] comes from (JSON: `periodic_orbit`,
/// `simulated_window`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ResetsSource {
    /// The exact periodic orbit (any number of resets; with a sampled simulation, the
    /// two-resets orbit of the continuous loop: 0 (linear loop) or 2).
    PeriodicOrbit,
    /// The simulated window: the orbit has more than two resets per period, or does not
    /// exist or attract.
    SimulatedWindow,
}

/// A diverged run, checked against the base-linear closed loop (`A_ρ = I`) at the same κ:
/// the simulator judges divergence against the reference's scale; the poles say whether
/// the loop without resets is unstable too. For a linear controller stable poles mean the
/// divergence is numerical, not a property of the loop; for a reset controller they mean the
/// resets destabilise a stable base-linear loop (which the H_β certificate excludes).
#[derive(Debug, Clone, Serialize)]
pub struct DivergenceCheck {
    /// Largest real part of the base-linear closed-loop poles (rad/s).
    pub base_linear_max_re_rad_s: f64,
    /// The poles confirm an unstable loop (a pole in the right half-plane, or a reset
    /// controller whose resets may destabilise).
    pub confirmed: bool,
    pub note: String,
}

impl DivergenceCheck {
    fn of(sys: &ResetLoop) -> Option<Self> {
        let cl = sys.closed_loop().ok()?;
        let rep = resetshape::stability::base_linear::hurwitz_report(&cl.a).ok()?;
        let re = rep.spectral_abscissa;
        let reset = sys.reset.is_some();
        let (confirmed, note) = match (rep.stable, reset) {
            (false, _) => (
                true,
                format!(
                    "confirmed: the base-linear closed loop has a pole at Re λ = {re:.4e} rad/s"
                ),
            ),
            (true, true) => (
                true,
                format!(
                    "the base-linear closed loop is stable (max Re λ = {re:.4e} rad/s): the \
                     resets destabilise it"
                ),
            ),
            (true, false) => (
                false,
                format!(
                    "not confirmed: the closed loop is linear and its poles are stable (max Re λ \
                     = {re:.4e} rad/s); the divergence is numerical (step size, scaling)"
                ),
            ),
        };
        Some(Self {
            base_linear_max_re_rad_s: re,
            confirmed,
            note,
        })
    }
}

/// One simulated case and its metrics.
#[derive(Debug, Clone, Serialize)]
pub struct Case {
    pub controller: &'static str,
    pub kappa: f64,
    pub reference: String,
    pub outcome: Outcome,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub overshoot_pct: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rise_time_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub settling_time_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub iae: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ise: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub steady_state_error: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub peak_abs_u: Option<f64>,
    pub resets: usize,
    /// The metrics above that are undefined for this case, with the reason.
    #[serde(skip_serializing_if = "Undefined::is_empty")]
    pub undefined: Undefined,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub df_check: Option<DfCheck>,
    /// For a run that diverged: what the base-linear closed-loop poles say about it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub divergence: Option<DivergenceCheck>,
    #[serde(skip)]
    pub trajectory: Trajectory,
}

/// The whole comparison.
#[derive(Debug, Clone, Serialize)]
pub struct Comparison {
    /// `exact` (event-located, continuous controller) or `sampled`.
    pub method: SimulationMethod,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fs_hz: Option<f64>,
    pub duration_s: f64,
    pub cases: Vec<Case>,
    /// `[simulation] kappas` values outside the design's `[1, κ̄]` (simulated all the same).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub kappas_outside: Vec<crate::config::KappaOutside>,
    /// The sampled controllers' KP was designed for this target (`[implementation]`).
    pub designed_for_target: bool,
    /// Tustin was pre-warped by default at a controller's most lightly damped pair (Hz).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub default_prewarp_hz: Option<f64>,
    /// The sampled controllers are plain Tustin (`prewarp_hz = 0`: no pre-warping).
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub plain_tustin: bool,
    /// A measured plant: the fitted model simulated in its place.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub plant_model: Option<resetshape::lti::vector_fit::ModelUse>,
    /// A set of measured plants (`kind = "frf_set"`): the member simulated.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub member: Option<SimulatedMember>,
}

/// The member of a set that `simulate` runs ([`compare_with`]): its fitted model is the
/// plant, at the set's gains (the robust linear loop at the set's KP, the CgLp at the
/// set's CgLp KP; the non-robust linear loop and a `[reset]` loop keep theirs).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SimulatedMember {
    /// 1-based, as `[simulation] member` and `--member` count.
    pub member: usize,
    pub name: String,
    pub members: usize,
    /// The member binds the set's robust linear design (the default).
    pub binding: bool,
    /// Chosen by `[simulation] member` or `--member` (else the binding member).
    pub chosen: bool,
}

fn label(r: &Reference) -> String {
    match r {
        Reference::Step { amplitude } => format!("step {amplitude}"),
        Reference::Sine { amplitude, f_hz } => format!("sine {amplitude} @ {f_hz} Hz"),
        Reference::MultiSine { components } => {
            format!("multisine ({} components)", components.len())
        }
        Reference::Table { t_s, .. } => format!("table ({} samples)", t_s.len()),
    }
}

/// The describing-function check of one sine case of `sys` (the loop at `kappa`).
#[allow(clippy::too_many_arguments)]
fn df_check(
    c: &Controller,
    problem: &Problem,
    sys: &ResetLoop,
    kappa: f64,
    amp: f64,
    f_hz: f64,
    traj: &Trajectory,
    dur: f64,
    exact: bool,
) -> Option<DfCheck> {
    // Steady state: the last half of the run, whole periods only.
    let periods = ((0.5 * dur * f_hz).floor() as usize).max(1);
    if (periods as f64) / f_hz > dur {
        return None;
    }
    let h = SteadyStateHarmonics::of(traj, f_hz, 1, periods).ok()?;
    let chain = c.chain.then(&problem.plant);
    let settings = HarmonicSettings::default();
    // A shaped trigger is handled by `closed_loop` (it delegates to `closed_loop_shaped`).
    let p = closed_loop(
        &chain,
        c.kp * kappa,
        rad_s(f_hz),
        &settings,
        &mut Workspace::default(),
    )
    .ok()?;
    let t0 = traj.t_s[traj.t_s.len() - 1] - periods as f64 / f_hz;
    let peak = traj
        .t_s
        .iter()
        .zip(&traj.e)
        .filter(|(t, _)| **t >= t0)
        .fold(0.0f64, |m, (_, e)| m.max(e.abs()));
    let resets = traj.reset_times_s.iter().filter(|t| **t > t0).count();
    let window = resets as f64 / periods as f64;
    // The steady state's count, from the orbit `design` checks: a short run may still be
    // in its start-up transient in the window.
    let orbit = steady_state_resets(sys, rad_s(f_hz), &settings)
        .ok()
        .and_then(|r| r.per_period());
    let (resets_per_period, resets_source) = match orbit {
        Some(n) => (n as f64, ResetsSource::PeriodicOrbit),
        None => (window, ResetsSource::SimulatedWindow),
    };
    let window_fh = h.e[0].amplitude / (p.s1.norm() * amp.abs()) - 1.0;
    let window_peak = peak / (p.sinf_abs * amp.abs()) - 1.0;
    // The exact loop's steady state without the start-up transient: the general periodic
    // orbit (unit amplitude; the loop is homogeneous), which also counts its resets.
    let general = exact
        .then(|| periodic_orbit(sys, rad_s(f_hz), &OrbitSettings::default()).ok())
        .flatten();
    let (fh, pk, source, resets_per_period, resets_source) = match general {
        Some(o) => (
            o.e1().norm() / p.s1.norm() - 1.0,
            o.e_peak / p.sinf_abs - 1.0,
            ResetsSource::PeriodicOrbit,
            o.resets_per_period() as f64,
            ResetsSource::PeriodicOrbit,
        ),
        None => (
            window_fh,
            window_peak,
            ResetsSource::SimulatedWindow,
            resets_per_period,
            resets_source,
        ),
    };
    Some(DfCheck {
        first_harmonic_rel_dev: fh,
        peak_rel_dev: pk,
        deviations_source: source,
        window_first_harmonic_rel_dev: window_fh,
        window_peak_rel_dev: window_peak,
        periods,
        resets_per_period,
        resets_source,
        window_resets_per_period: window,
    })
}

/// Runs every controller × κ × reference case of `spec` for the report's controllers.
pub fn compare(
    problem: &Problem,
    report: &DesignReport,
    spec: &SimulationSpec,
) -> Result<Comparison> {
    compare_with(problem, report, spec, &NoProgress)
}

/// [`compare`] reporting one progress step per finished case.
pub fn compare_with(
    problem: &Problem,
    report: &DesignReport,
    spec: &SimulationSpec,
    progress: &dyn Progress,
) -> Result<Comparison> {
    if let Some(fs) = spec.fs_hz {
        let mut fc_max = report
            .linear
            .sweep
            .fc_hz
            .nominal
            .max(report.linear.sweep.fc_hz.worst);
        if let Some(c) = &report.cglp {
            fc_max = fc_max.max(c.sweep.fc_hz.nominal).max(c.sweep.fc_hz.worst);
        }
        if let Some(r) = &report.reset {
            fc_max = fc_max.max(r.sweep.fc_hz.nominal).max(r.sweep.fc_hz.worst);
        }
        if let Some(n) = &report.nonrobust_linear {
            fc_max = fc_max.max(n.fc_hz.nominal).max(n.fc_hz.worst);
        }
        resetshape::limits::sampling_rate("simulation.fs_hz", fs, fc_max)?;
    }
    let mut ctrls = controllers(problem, report)?;
    if let (true, Some(fs)) = (problem.for_target, spec.fs_hz) {
        // With [implementation], the sampled controllers are designed for the loop they
        // run: KP by Proposition 1 on it (the non-robust linear loop and a configured CgLp
        // KP keep theirs), a tuned CgLp tuned again on it.
        let fixed = report
            .cglp
            .as_ref()
            .is_some_and(|c| c.kp_from == crate::design::KpFrom::Config);
        for c in &mut ctrls {
            if c.name == "nonrobust_linear" || (c.name == "cglp" && fixed) {
                continue;
            }
            let (o, defaulted) = crate::target::controller_options(spec, None, &c.chain, fs)?;
            if c.name == "cglp" {
                if let Some(t) = crate::target::cglp_tuned_for_target(problem, o, progress)? {
                    c.chain = t.chain()?.then(&problem.linear);
                }
            }
            c.kp = crate::target::loop_for_target(problem, &c.chain, c.kp, None, o, defaulted)?
                .sweep
                .kp;
        }
    }
    if !problem.plant_set.is_empty() && !problem.for_target {
        return compare_set_member(problem, report, ctrls, spec, progress);
    }
    if let Some(m) = spec.member {
        return Err(resetshape::error::invalid(
            "simulation.member",
            format!(
                "is {m}, but {}",
                if problem.plant_set.is_empty() {
                    "the plant is not a set of measured plants (`kind = \"frf_set\"`)"
                } else {
                    "a set with [implementation] is simulated on its first member"
                }
            ),
        ));
    }
    let mut cmp = compare_controllers_with(problem, &ctrls, spec, progress)?;
    cmp.plant_model = report.plant_model.clone();
    Ok(cmp)
}

/// [`compare_with`] on a set of measured plants: one member's fitted model is the plant
/// (`[simulation] member`, 1-based; absent: the member that binds the set's robust linear
/// design), at the set's gains ([`SimulatedMember`]). One member, not all: every member
/// multiplies the run's cases, and the binding member is the one nearest the band's edge.
fn compare_set_member(
    problem: &Problem,
    report: &DesignReport,
    mut ctrls: Vec<Controller>,
    spec: &SimulationSpec,
    progress: &dyn Progress,
) -> Result<Comparison> {
    let n = problem.plant_set.len();
    let binding = report.frf_set.as_ref().map(|s| s.binding_member);
    let index = match spec.member {
        Some(m) if (1..=n).contains(&m) => m - 1,
        Some(m) => {
            return Err(resetshape::error::invalid(
                "simulation.member",
                format!("is {m}, but the set has members 1 to {n}"),
            ))
        }
        None => binding.unwrap_or(0),
    };
    at_set_gains(report, &mut ctrls);
    let (name, plant) = &problem.plant_set[index];
    let mut member_problem = problem.clone();
    member_problem.plant = plant.clone();
    let mut cmp = compare_controllers_with(&member_problem, &ctrls, spec, progress)?;
    let mut at = vec![("linear fc(1)", report.linear.sweep.fc_hz.nominal)];
    if let Some(s) = &report.frf_set {
        at = vec![
            ("linear fc(1)", s.members[index].sweep.fc_hz.nominal),
            ("linear fc(κ̄)", s.members[index].sweep.fc_hz.worst),
        ];
    }
    cmp.plant_model = crate::design::plant_model_use(plant, &at, false);
    cmp.member = Some(SimulatedMember {
        member: index + 1,
        name: name.clone(),
        members: n,
        binding: binding == Some(index),
        chosen: spec.member.is_some(),
    });
    Ok(cmp)
}

/// The controllers of a set of measured plants at the set's gains, as `simulate` and
/// `verify` run them on a member: the robust linear loop at `frf_set.kp`, the CgLp at
/// `frf_set_methods.cglp.kp` (the gains that hold the band over every member); the other
/// loops as they are.
pub(crate) fn at_set_gains(report: &DesignReport, ctrls: &mut [Controller]) {
    for c in ctrls {
        match c.name {
            "robust_linear" => {
                if let Some(s) = &report.frf_set {
                    c.kp = s.kp;
                }
            }
            "cglp" => {
                if let Some(s) = report
                    .frf_set_methods
                    .as_ref()
                    .and_then(|m| m.cglp.as_ref())
                {
                    c.kp = s.kp;
                }
            }
            _ => {}
        }
    }
}

/// Runs every controller × κ × reference case of `spec`, in parallel (rayon).
pub fn compare_controllers(
    problem: &Problem,
    ctrls: &[Controller],
    spec: &SimulationSpec,
) -> Result<Comparison> {
    compare_controllers_with(problem, ctrls, spec, &NoProgress)
}

/// [`compare_controllers`] reporting one progress step per finished case.
pub fn compare_controllers_with(
    problem: &Problem,
    ctrls: &[Controller],
    spec: &SimulationSpec,
    progress: &dyn Progress,
) -> Result<Comparison> {
    let cases = Cases {
        kappas: spec.kappas(problem),
        df_check: true,
    };
    compare_controllers_at(problem, ctrls, spec, &cases, progress)
}

/// Which cases [`compare_controllers_at`] runs: the plant gains, and whether each sine
/// case is checked against the describing functions (the exact periodic orbit,
/// [`DfCheck`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Cases {
    pub kappas: Vec<f64>,
    pub df_check: bool,
}

/// [`compare_controllers_with`] at the plant gains of `cases` (instead of the spec's)
/// with or without the DF check. A case's trajectory and metrics are those
/// [`compare_controllers`] computes at the same κ: the same simulation of the same spec.
///
/// # Errors
/// As [`compare_controllers`].
pub fn compare_controllers_at(
    problem: &Problem,
    ctrls: &[Controller],
    spec: &SimulationSpec,
    cases: &Cases,
    progress: &dyn Progress,
) -> Result<Comparison> {
    if spec.saturation_e712() && spec.fs_hz.is_none() {
        // The exact simulation runs the continuous controller: a clamp there would be a
        // different controller from the one `export` writes; refuse rather than ignore it.
        return Err(resetshape::error::invalid(
            "simulation.saturation_e712",
            "the exact (continuous-time) simulation does not clip the command; set \
             [simulation] fs_hz (or --fs-hz) to simulate the sampled controller with the \
             E712 saturation, or set saturation_e712 = false",
        ));
    }
    let refs = spec.references(problem)?;
    let kappas = &cases.kappas;
    // Every case's traces stay in memory until the outputs are written: bound their sum.
    let per_case =
        (spec.duration_s / spec.dt_s).max(spec.fs_hz.map_or(0.0, |fs| fs * spec.duration_s));
    let n_cases = (ctrls.len() * kappas.len() * refs.len()) as f64;
    if n_cases * per_case > resetshape::limits::MAX_SAMPLES_PER_RUN {
        return Err(resetshape::error::invalid(
            "simulation.duration_s",
            format!(
                "{n_cases} cases × {per_case:.3e} samples = {:.3e} samples, more than the limit {:e} \
                 of one run; shorten duration_s, enlarge dt_s, or list fewer kappas or references",
                n_cases * per_case,
                resetshape::limits::MAX_SAMPLES_PER_RUN
            ),
        ));
    }
    let mut jobs = Vec::new();
    for c in ctrls {
        // A shaping filter C_s in the chain's reset block becomes the simulated trigger.
        let sys = ResetLoop::from_chains(c.kp, &c.chain, &problem.plant)?;
        for &k in kappas {
            for r in &refs {
                jobs.push((c, sys.with_plant_gain(k), k, r));
            }
        }
    }
    progress.start(jobs.len() as u64);
    progress.stage("simulating");
    let cases: Vec<Result<Case>> = jobs
        .par_iter()
        .map(|(c, sys, kappa, r)| {
            let traj = match spec.fs_hz {
                None => simulate_exact(sys, r, &ExactOptions::new(spec.duration_s, spec.dt_s))?,
                Some(fs) => {
                    let mut o = SampledOptions::new(fs, spec.duration_s);
                    o.discretisation = crate::target::controller_options(spec, None, &c.chain, fs)?
                        .0
                        .discretisation;
                    o.computational_delay = spec.computational_delay();
                    if spec.saturation_e712() {
                        o.saturation = Some(resetshape::simulation::sampled::Saturation::E712);
                    }
                    simulate_sampled(sys, r, &o, None)?
                }
            };
            let metrics = Metrics::of(&traj, r, None);
            let mut undefined = Undefined::default();
            let why_not = metrics.as_ref().err().map(|e| e.to_string());
            let m: Option<Metrics> = metrics.ok();
            let df = match r {
                Reference::Sine { amplitude, f_hz }
                    if cases.df_check && traj.outcome == Outcome::Completed =>
                {
                    df_check(
                        c,
                        problem,
                        sys,
                        *kappa,
                        *amplitude,
                        *f_hz,
                        &traj,
                        spec.duration_s,
                        spec.fs_hz.is_none(),
                    )
                }
                _ => None,
            };
            if let Some(why) = &why_not {
                for f in ["iae", "ise", "steady_state_error", "peak_abs_u"] {
                    undefined.note(f, why.clone());
                }
            }
            Ok(Case {
                controller: c.name,
                kappa: *kappa,
                reference: label(r),
                outcome: traj.outcome,
                overshoot_pct: undefined.unless(
                    "overshoot_pct",
                    m.as_ref().and_then(|m| m.overshoot_pct),
                    || step_reason(r, why_not.as_deref(), "y has no finite peak"),
                ),
                rise_time_s: undefined.unless(
                    "rise_time_s",
                    m.as_ref().and_then(|m| m.rise_time_s),
                    || step_reason(r, why_not.as_deref(), "y does not reach 90 % of the step"),
                ),
                settling_time_s: undefined.unless(
                    "settling_time_s",
                    m.as_ref().and_then(|m| m.settling_time_s),
                    || {
                        step_reason(
                            r,
                            why_not.as_deref(),
                            "y is outside ±2 % of the step at the end of the run",
                        )
                    },
                ),
                iae: bounded(&mut undefined, "iae", m.as_ref().map(|m| m.iae)),
                ise: bounded(&mut undefined, "ise", m.as_ref().map(|m| m.ise)),
                steady_state_error: bounded(
                    &mut undefined,
                    "steady_state_error",
                    m.as_ref().map(|m| m.steady_state_error),
                ),
                peak_abs_u: bounded(
                    &mut undefined,
                    "peak_abs_u",
                    m.as_ref().map(|m| m.peak_abs_u),
                ),
                resets: traj.reset_times_s.len(),
                df_check: df,
                divergence: matches!(traj.outcome, Outcome::Unstable { .. })
                    .then(|| DivergenceCheck::of(sys))
                    .flatten(),
                trajectory: traj,
                undefined,
            })
        })
        .inspect(|_| progress.advance(1))
        .collect();
    progress.finish();
    let cases = cases.into_iter().collect::<Result<Vec<_>>>()?;
    if cases.is_empty() {
        return Err(Error::Design("nothing to simulate".into()));
    }
    Ok(Comparison {
        method: if spec.fs_hz.is_some() {
            SimulationMethod::Sampled
        } else {
            SimulationMethod::Exact
        },
        fs_hz: spec.fs_hz,
        duration_s: spec.duration_s,
        cases,
        kappas_outside: spec.kappas_outside(problem.requirements.kappa_max()),
        designed_for_target: problem.for_target && spec.fs_hz.is_some(),
        default_prewarp_hz: match spec.fs_hz {
            Some(fs) => ctrls.iter().find_map(|c| {
                match crate::target::controller_options(spec, None, &c.chain, fs) {
                    Ok((o, true)) => match o.discretisation {
                        resetshape::simulation::discrete::Discretisation::Tustin { prewarp_hz } => {
                            prewarp_hz
                        }
                        _ => None,
                    },
                    _ => None,
                }
            }),
            None => None,
        },
        member: None,
        plain_tustin: spec.fs_hz.is_some()
            && spec.discretisation().is_ok_and(|d| d.is_plain_tustin()),
        plant_model: None,
    })
}

/// `value` when its magnitude is within [`MAX_AMPLITUDE`](resetshape::limits::MAX_AMPLITUDE),
/// the bound of every number an output holds; beyond it `field` is undefined with the
/// reason (an amplitude inside the input limits can make a squared metric such as the
/// ISE exceed it: 1e9 µm gave 6.4e15 µm²·s).
fn bounded(undefined: &mut Undefined, field: &'static str, value: Option<f64>) -> Option<f64> {
    use resetshape::limits::MAX_AMPLITUDE;
    match value {
        Some(x) if x.abs() > MAX_AMPLITUDE => {
            undefined.note(
                field,
                format!(
                    "{x:.3e} is beyond the bound {MAX_AMPLITUDE:e} of an output: the loop is \
                     linear in the reference, scale its amplitude down"
                ),
            );
            None
        }
        v => v,
    }
}

/// Why a step metric is undefined: no step reference, no metrics at all (`no_metrics`, the
/// reason), or the step response's own `otherwise`.
fn step_reason(r: &Reference, no_metrics: Option<&str>, otherwise: &str) -> String {
    match (r, no_metrics) {
        (_, Some(why)) => why.to_string(),
        (Reference::Step { .. }, None) => otherwise.to_string(),
        (_, None) => "step metrics are defined for step references only".to_string(),
    }
}

/// The traces of a case as CSV: `t_s,r,y,e,u`.
pub fn trace_csv(traj: &Trajectory) -> Result<String> {
    let mut s = crate::report::csv_out::CsvText::new(&["t_s", "r", "y", "e", "u"])?;
    for i in 0..traj.t_s.len() {
        s.row(
            &[traj.t_s[i], traj.r[i], traj.y[i], traj.e[i], traj.u[i]].map(|x| format!("{x:.9e}")),
        )?;
    }
    s.finish()
}
