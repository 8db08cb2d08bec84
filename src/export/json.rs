//! The controller as JSON: every coefficient with its meaning, so any other target can
//! be generated from it (format documented in README.md, "Deploying the controller").

use serde::Serialize;

use super::{blocks, discretisation_text, Meta};
use crate::closed_loop::reset_loop::ResetLoop;
use crate::lti::statespace::StateSpace;
use crate::simulation::discrete::{DiscreteController, Discretisation};

/// A continuous block `ẋ = A x + B in, out = C x + D in` (A row by row).
#[derive(Debug, Clone, Serialize)]
pub struct ContinuousJson {
    pub a: Vec<Vec<f64>>,
    pub b: Vec<f64>,
    pub c: Vec<f64>,
    pub d: f64,
}

impl ContinuousJson {
    fn of(ss: &StateSpace) -> Self {
        let n = ss.order();
        Self {
            a: (0..n)
                .map(|i| (0..n).map(|j| ss.a[(i, j)]).collect())
                .collect(),
            b: ss.b.iter().copied().collect(),
            c: ss.c.iter().copied().collect(),
            d: ss.d,
        }
    }
}

/// One discrete block.
#[derive(Debug, Clone, Serialize)]
pub struct BlockJson {
    pub name: &'static str,
    pub meaning: &'static str,
    pub order: usize,
    /// Φ, row by row.
    pub phi: Vec<Vec<f64>>,
    pub gamma0: Vec<f64>,
    pub gamma1: Vec<f64>,
    pub c: Vec<f64>,
    pub d: f64,
    /// The continuous block it discretises.
    pub continuous: ContinuousJson,
}

#[derive(Debug, Clone, Serialize)]
pub struct DiscretisationJson {
    /// `tustin` or `zoh`.
    pub method: &'static str,
    pub prewarp_hz: Option<f64>,
    /// `T'` of the bilinear substitution `s = (2/T')(z−1)/(z+1)` (Tustin only).
    pub tustin_step_s: Option<f64>,
    pub description: String,
}

#[derive(Debug, Clone, Serialize)]
pub struct ResetJson {
    /// `x_reset ← a_rho · x_reset`, row by row.
    pub a_rho: Vec<Vec<f64>>,
    /// `v` (the reset element's input) or `trigger` (the output of the `trigger` block).
    pub trigger_signal: &'static str,
    /// δ: samples with `|s| ≤ δ` count as zero.
    pub band: f64,
    pub rule: &'static str,
}

#[derive(Debug, Clone, Serialize)]
pub struct SaturationJson {
    pub u_min: f64,
    pub u_max: f64,
}

/// The whole exported controller.
#[derive(Debug, Clone, Serialize)]
pub struct ControllerJson {
    pub format: &'static str,
    pub format_version: u32,
    pub tool_version: String,
    pub design: String,
    pub description: String,
    pub fs_hz: f64,
    pub sample_period_s: f64,
    pub discretisation: DiscretisationJson,
    pub signal_flow: &'static str,
    pub block_equations: &'static str,
    pub blocks: Vec<BlockJson>,
    /// `None` for a linear controller.
    pub reset: Option<ResetJson>,
    pub saturation: Option<SaturationJson>,
    /// 0 or 1: the command at sample k is u_(k − delay).
    pub computational_delay_samples: u32,
    pub initial_state: &'static str,
}

/// The JSON of `ctrl`, discretised from `system` (whose blocks give the `continuous`
/// entries).
pub fn controller_json(
    ctrl: &DiscreteController,
    system: &ResetLoop,
    meta: &Meta,
) -> ControllerJson {
    let o = &ctrl.options;
    let t = 1.0 / o.fs_hz;
    let continuous = |name: &str| -> StateSpace {
        match name {
            "pre" => system.pre.clone(),
            "reset" => system.reset_base(),
            "trigger" => system
                .trigger
                .clone()
                .unwrap_or_else(|| StateSpace::gain(1.0)),
            _ => system.post.clone(),
        }
    };
    let blocks = blocks(ctrl)
        .into_iter()
        .map(|b| {
            let n = b.block.order();
            let phi = b.block.phi_row_major();
            BlockJson {
                name: b.name,
                meaning: b.role,
                order: n,
                phi: (0..n).map(|i| phi[i * n..(i + 1) * n].to_vec()).collect(),
                gamma0: b.block.gamma0().to_vec(),
                gamma1: b.block.gamma1().to_vec(),
                c: b.block.c().to_vec(),
                d: b.block.d(),
                continuous: ContinuousJson::of(&continuous(b.name)),
            }
        })
        .collect();
    let nr = ctrl.reset.order();
    ControllerJson {
        format: "resetshape-controller",
        format_version: 1,
        tool_version: meta.tool_version.clone(),
        design: meta.design.clone(),
        description: meta.description.clone(),
        fs_hz: o.fs_hz,
        sample_period_s: t,
        discretisation: DiscretisationJson {
            method: match o.discretisation {
                Discretisation::Zoh => "zoh",
                Discretisation::Tustin { .. } => "tustin",
            },
            prewarp_hz: match o.discretisation {
                Discretisation::Tustin { prewarp_hz } => prewarp_hz,
                Discretisation::Zoh => None,
            },
            tustin_step_s: o.discretisation.tustin_step(t),
            description: discretisation_text(o.discretisation),
        },
        signal_flow: "e -> pre -> v -> reset -> w -> post -> u -> saturation -> delay -> command; \
                      the reset trigger is v, or trigger(v) when a trigger block is present",
        block_equations: "x_k = phi x_(k-1) + gamma0 in_(k-1) + gamma1 in_k; out_k = c x_k + d in_k; \
                          per sample: advance pre and output v; advance reset; advance trigger and \
                          output s; apply the reset rule; output w; advance post and output u",
        blocks,
        reset: ctrl.a_rho.as_ref().map(|ar| ResetJson {
            a_rho: (0..nr)
                .map(|i| (0..nr).map(|j| ar[(i, j)]).collect())
                .collect(),
            trigger_signal: if ctrl.trigger.is_some() {
                "trigger"
            } else {
                "v"
            },
            band: o.reset_band,
            rule: "after the reset block's state update at sample k: if |s_k| > band and sign(s_k) \
                   is opposite to the sign of the last sample with |s| > band, x_reset <- a_rho x_reset \
                   (before w_k is formed)",
        }),
        saturation: o.saturation.map(|s| SaturationJson {
            u_min: s.u_min,
            u_max: s.u_max,
        }),
        computational_delay_samples: u32::from(o.computational_delay),
        initial_state: "all block states, previous inputs, the trigger memory and the delayed command zero",
    }
}
