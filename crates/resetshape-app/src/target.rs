//! The design for the target (issue 29 items 1–2): the sampled controller's options from
//! the configuration (with Tustin pre-warped at the controller's notch by default), and each
//! loop's KP and margins computed on the loop the target runs
//! ([`resetshape::export::sampled_loop::design_for_target`]).

use serde::Serialize;

use resetshape::closed_loop::block::Chain;
use resetshape::closed_loop::reset_loop::ResetLoop;
use resetshape::design::cglp::Cglp;
use resetshape::design::proposition1::{sweep_kappa, KappaSweep};
use resetshape::error::Result;
use resetshape::export::sampled_loop::{design_for_target, target_shape, tune_for_target};
use resetshape::progress::Progress;
use resetshape::simulation::discrete::{ControllerOptions, Discretisation, Saturation};
use resetshape::simulation::prewarp::with_default_prewarp;

use crate::config::{CglpRequest, Problem, SimulationSpec};

/// The sampled controller's options for `controller` at `fs_hz` from `spec`
/// (`[simulation]`, filled in from `[implementation]`), with `discretisation` when a flag
/// gives it; Tustin without a pre-warping frequency is pre-warped at the controller's most
/// lightly damped pair ([`resetshape::simulation::prewarp`]). The second value says whether
/// that default was applied.
///
/// # Errors
/// A bad `discretisation` key (checked when the configuration was read).
pub fn controller_options(
    spec: &SimulationSpec,
    discretisation: Option<Discretisation>,
    controller: &Chain,
    fs_hz: f64,
) -> Result<(ControllerOptions, bool)> {
    let d = match discretisation {
        Some(d) => d,
        None => spec.discretisation()?,
    };
    let (discretisation, defaulted) = with_default_prewarp(d, controller, fs_hz);
    Ok((
        ControllerOptions {
            fs_hz,
            discretisation,
            saturation: spec.saturation_e712().then_some(Saturation::E712),
            computational_delay: spec.computational_delay(),
            reset_band: 0.0,
        },
        defaulted,
    ))
}

/// One loop as the target runs it.
#[derive(Debug, Clone, Serialize)]
pub struct TargetLoop {
    /// `proposition1_sampled` (KP by Proposition 1 on the sampled loop) or `config` (the
    /// configured KP, only its margins on the sampled loop).
    pub kp_from: &'static str,
    /// Tustin's pre-warping frequency (Hz; absent: none, or ZOH).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub prewarp_hz: Option<f64>,
    /// The pre-warping is the default one, at the controller's most lightly damped pair.
    pub prewarp_default: bool,
    /// KP, cross-overs and phase margins over κ of the sampled loop.
    #[serde(flatten)]
    pub sweep: KappaSweep,
    /// A tuned CgLp (`[cglp] mode = "optimize"`) re-tuned on this sampled loop
    /// ([`resetshape::export::sampled_loop::tune_for_target`]): its parameters (the KP and
    /// margins above are its own); absent for a fixed CgLp or a linear loop.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tuned_for_target: Option<Cglp>,
}

/// With `[implementation]` and a tuned CgLp (`[cglp] mode = "optimize"`): the CgLp tuned
/// on the loop the target of `options` runs (`None` otherwise).
///
/// # Errors
/// Those of [`tune_for_target`] (no feasible CgLp on the sampled loop), under `cglp`.
pub fn cglp_tuned_for_target(
    problem: &Problem,
    options: ControllerOptions,
    progress: &dyn Progress,
) -> Result<Option<Cglp>> {
    let Some(CglpRequest::Optimize(settings)) = &problem.cglp else {
        return Ok(None);
    };
    if !problem.for_target {
        return Ok(None);
    }
    let t = tune_for_target(
        &problem.linear,
        &problem.plant,
        &problem.requirements,
        &problem.analysis,
        settings,
        options,
        progress,
    )
    .map_err(|e| e.key_within("cglp"))?;
    Ok(Some(t.tuned.cglp))
}

/// `controller` (without KP) designed for the target of `options`: KP by Proposition 1 on
/// the sampled loop, or the sampled margins at `fixed_kp`. `kp` is the continuous design's
/// (it only realises the loop; the sampled loop's shape does not depend on it).
///
/// # Errors
/// Those of [`design_for_target`] (no phase band on the sampled loop, a rate too low for
/// the analysis grid).
pub fn loop_for_target(
    problem: &Problem,
    controller: &Chain,
    kp: f64,
    fixed_kp: Option<f64>,
    options: ControllerOptions,
    prewarp_default: bool,
) -> Result<TargetLoop> {
    let shape = controller.then(&problem.plant);
    let system = ResetLoop::from_chains(kp, controller, &problem.plant)?;
    let sweep = match fixed_kp {
        None => {
            design_for_target(
                &shape,
                &system,
                &problem.requirements,
                &problem.analysis,
                options,
            )?
            .sweep
        }
        Some(k) => {
            let t = target_shape(&shape, &system, &problem.analysis, options)?;
            sweep_kappa(&t.shape, &t.response, k, &problem.requirements, &t.analysis)?
        }
    };
    Ok(TargetLoop {
        kp_from: if fixed_kp.is_some() {
            "config"
        } else {
            "proposition1_sampled"
        },
        prewarp_hz: match options.discretisation {
            Discretisation::Tustin { prewarp_hz } => prewarp_hz,
            Discretisation::Zoh => None,
        },
        prewarp_default,
        sweep,
        tuned_for_target: None,
    })
}

/// `design`'s `implementation`: the target and the designed loops as it runs them.
#[derive(Debug, Clone, Serialize)]
pub struct ImplementationReport {
    pub fs_hz: f64,
    /// `tustin` or `zoh`.
    pub discretisation: &'static str,
    pub computational_delay: bool,
    pub saturation_e712: bool,
    pub linear: TargetLoop,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cglp: Option<TargetLoop>,
    /// The `[reset]` loop, as the CgLp.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reset: Option<TargetLoop>,
}

/// The `implementation` of `design` for a problem with `[implementation]`: the robust
/// linear loop, the CgLp and the `[reset]` loop (KP of the configuration kept, otherwise Proposition 1 on the
/// sampled loop; a tuned CgLp is tuned again on the sampled loop,
/// [`cglp_tuned_for_target`]).
///
/// # Errors
/// As [`loop_for_target`].
pub fn implementation_report(
    problem: &Problem,
    linear_kp: f64,
    cglp: Option<(&Chain, f64, Option<f64>)>,
    reset: Option<(&Chain, f64, Option<f64>)>,
    progress: &dyn Progress,
) -> Result<Option<ImplementationReport>> {
    let spec = &problem.simulation;
    let Some(fs) = spec.fs_hz.filter(|_| problem.for_target) else {
        return Ok(None);
    };
    // A tuned CgLp is tuned again, on the sampled loop.
    let (o, _) = controller_options(spec, None, &problem.linear, fs)?;
    let retuned = cglp_tuned_for_target(problem, o, progress)?;
    let retuned_chain = retuned
        .as_ref()
        .map(|c| -> Result<Chain> { Ok(c.chain()?.then(&problem.linear)) })
        .transpose()?;
    let one = |chain: &Chain, kp: f64, fixed: Option<f64>| -> Result<TargetLoop> {
        let (o, defaulted) = controller_options(spec, None, chain, fs)?;
        loop_for_target(problem, chain, kp, fixed, o, defaulted)
    };
    Ok(Some(ImplementationReport {
        fs_hz: fs,
        discretisation: match spec.discretisation()? {
            Discretisation::Zoh => "zoh",
            Discretisation::Tustin { .. } => "tustin",
        },
        computational_delay: spec.computational_delay(),
        saturation_e712: spec.saturation_e712(),
        linear: one(&problem.linear, linear_kp, None)?,
        cglp: cglp
            .map(|(c, kp, fixed)| -> Result<TargetLoop> {
                let mut l = one(retuned_chain.as_ref().unwrap_or(c), kp, fixed)?;
                l.tuned_for_target = retuned;
                Ok(l)
            })
            .transpose()?,
        reset: reset.map(|(c, kp, fixed)| one(c, kp, fixed)).transpose()?,
    }))
}
