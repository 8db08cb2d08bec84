//! The `hysteresis steps` job: the designed CgLp loop of a problem with a hysteretic
//! stage at the actuator, stepped over several travels (docs/method.md §8).

use crate::config::Problem;
use crate::design::DesignReport;
use resetshape::closed_loop::block::Chain;
use resetshape::closed_loop::reset_loop::ResetLoop;
use resetshape::error::{Error, Result};
use resetshape::hysteresis::FittedModel;
use resetshape::lti::statespace::StateSpace;
use resetshape::simulation::{travel_range_steps, TravelRangeOptions, TravelRangeStep};
use resetshape::undefined::Undefined;
use serde::Serialize;

/// The designed CgLp loop of `problem` (`report.cglp`: fixed or tuned): `KP·CgLp·C`
/// as controller, the whole plant at κ = 1.
///
/// # Errors
/// The problem has no `[cglp]` section, or a block cannot be realised in state space
/// (measured FRF blocks cannot be simulated).
pub fn cglp_loop(problem: &Problem, report: &DesignReport) -> Result<ResetLoop> {
    if let (None, Some(r)) = (&report.cglp, &report.reset) {
        let controller = r.controller_chain(&problem.linear);
        return ResetLoop::from_chains(r.sweep.kp, &controller, &problem.plant);
    }
    let c = report
        .cglp
        .as_ref()
        .ok_or_else(|| Error::InvalidParameter {
            field: "cglp".into(),
            reason:
                "the configuration has no [cglp] section; the hysteresis steps run the CgLp loop"
                    .into(),
        })?;
    let controller = c.params.chain()?.then(&problem.linear);
    ResetLoop::from_chains(c.sweep.kp, &controller, &problem.plant)
}

/// [`cglp_loop`] split for [`resetshape::hysteresis::HystereticActuator::with_electrical`]: the
/// loop whose plant is what follows the hysteresis, and the amplifier in front of it
/// (`None` when the plant has no amplifier block, [`Problem::amplifier_blocks`]).
pub fn cglp_loop_split(
    problem: &Problem,
    report: &DesignReport,
) -> Result<(ResetLoop, Option<StateSpace>)> {
    split_at_stage(problem, cglp_loop(problem, report)?)
}

/// Any loop `full` of `problem` (controller and the whole plant) split where the
/// hysteretic stage acts: the loop whose plant is what follows the stage, and the
/// amplifier in front of it (`None` when the plant has no amplifier block).
///
/// # Errors
/// A plant block that cannot be realised in state space.
pub fn split_at_stage(
    problem: &Problem,
    full: ResetLoop,
) -> Result<(ResetLoop, Option<StateSpace>)> {
    let n = problem.amplifier_blocks;
    if n == 0 {
        return Ok((full, None));
    }
    let blocks = &problem.plant.blocks;
    let amplifier = Chain::new(blocks[..n].to_vec()).realize()?;
    let mechanics = Chain::new(blocks[n..].to_vec()).realize()?;
    // The controller as it is, trigger filter included: only the plant is cut.
    Ok((full.with_plant(mechanics)?, Some(amplifier)))
}

/// The travels (V) `hysteresis steps` steps over by default.
pub const DEFAULT_TRAVELS_V: [f64; 5] = [0.5, 1.0, 2.0, 5.0, 10.0];

/// One step of `hysteresis steps` as its JSON has it: the run ([`TravelRangeStep`], its
/// fields flattened) and, under `undefined`, each step metric of `metrics` that does not
/// exist for the run, with the reason — e.g. `"settling_time_s": "y is outside ±2 % of
/// the step at the end of the 0.02 s run: not settled"`. An undefined metric is left out
/// of `metrics`, never written as `null`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HysteresisStep {
    #[serde(flatten)]
    pub run: TravelRangeStep,
    #[serde(skip_serializing_if = "Undefined::is_empty")]
    pub undefined: Undefined,
}

impl HysteresisStep {
    fn of(run: TravelRangeStep) -> Self {
        let m = &run.metrics;
        let (t0, t1) = m.window_s;
        let mut undefined = Undefined::default();
        undefined.unless("overshoot_pct", m.overshoot_pct, || {
            "y has no finite peak".into()
        });
        undefined.unless("rise_time_s", m.rise_time_s, || {
            format!("y does not reach 90 % of the step in the {} s run", t1 - t0)
        });
        undefined.unless("settling_time_s", m.settling_time_s, || {
            format!(
                "y is outside ±2 % of the step at the end of the {} s run: not settled",
                t1 - t0
            )
        });
        Self { run, undefined }
    }
}

/// Step responses of the problem's CgLp loop with `stage` (V → µm) in front of the
/// mechanics, for each travel in `travels_v` (V), and with the stage's PI inverse in
/// front when `compensated`.
///
/// # Errors
/// `compensated` with a model that has no analytic inverse (only Prandtl–Ishlinskii
/// has one), bad travels, and the errors of [`cglp_loop`].
pub fn hysteresis_steps(
    problem: &Problem,
    report: &DesignReport,
    stage: &FittedModel,
    compensated: bool,
    travels_v: &[f64],
) -> Result<Vec<HysteresisStep>> {
    let compensator = match (stage, compensated) {
        (FittedModel::Pi(pi), true) => Some(pi.clone()),
        (_, false) => None,
        (_, true) => {
            return Err(Error::InvalidParameter {
                field: "compensated".into(),
                reason: "only a Prandtl–Ishlinskii model has an analytic inverse".into(),
            })
        }
    };
    plant_dc_gain(problem)?;
    let (lp, amplifier) = cglp_loop_split(problem, report)?;
    travel_range_steps(
        &lp,
        amplifier.as_ref(),
        stage,
        compensator.as_ref(),
        travels_v,
        &TravelRangeOptions::default(),
    )
    .map(|runs| runs.into_iter().map(HysteresisStep::of).collect())
}

/// The DC gain of `problem`'s plant (µm/V), which maps a travel to a position. A delay is
/// 1 at DC, so the delay-free blocks give it.
///
/// # Errors
/// [`Error::Model`] naming the plant when it has no finite, nonzero DC gain.
pub fn plant_dc_gain(problem: &Problem) -> Result<f64> {
    use resetshape::closed_loop::block::{Block, Chain};
    let delay_free: Vec<Block> = problem
        .plant
        .blocks
        .iter()
        .filter(|b| !matches!(b, Block::Delay(_)))
        .cloned()
        .collect();
    Chain::new(delay_free)
        .realize()?
        .response(0.0)
        .map(|r| r.re)
        .filter(|g| g.is_finite() && *g != 0.0)
        .ok_or_else(|| Error::Model {
            block: "plant".into(),
            reason: "no finite DC gain (pole at s = 0): the travels have no position. \
                     `verify` and `hysteresis steps` step to the position a travel reaches at \
                     the stage input, P(0)·travel, as on a piezo stage; a mass (kind = \
                     \"mass\") or any plant with an integrator cannot be run this way"
                .into(),
        })
}
