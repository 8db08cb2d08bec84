//! The `design` job: every design the tool makes for one [`Problem`], gathered for output.
//!
//! - `linear`: Proposition 1 on `C·P` (SPEC §3);
//! - `cglp`: the CgLp of the `[cglp]` section — fixed parameters with `𝒦P` from the config
//!   or from Proposition 1 on the SIDF loop, or tuned (SPEC §6); in optimize mode with the
//!   exact method the paper's method is run too (`cglp_paper_method`) for comparison;
//! - `complex_order`: the Theorem-1 bound of the ideal element (SPEC §4), maximised over
//!   `(γ̃, f̃r)`, and at the CgLp's `(γ, fr)`;
//! - `nonrobust_linear`: the linear loop with `KP` set so that `fc(1)` equals the CgLp's.

use indicatif::ProgressBar;
use serde::Serialize;

use crate::block::Chain;
use crate::cglp::Cglp;
use crate::complex_order::{theorem1_at, theorem1_best, ComplexOrderBound};
use crate::config::{CglpRequest, Problem};
use crate::error::Result;
use crate::margins::{rad_s, SampledResponse};
use crate::robust_design::{proposition1, sweep_kappa, KappaSweep, RobustDesign};
use crate::tuning::{tune, Method, Objective, Tuned, TuningSettings};

/// A CgLp design and how its gain was chosen.
#[derive(Debug, Clone, Serialize)]
pub struct CglpDesign {
    #[serde(flatten)]
    pub params: Cglp,
    #[serde(flatten)]
    pub sweep: KappaSweep,
    /// `config`, `proposition1_sidf` or `tuning`.
    pub kp_from: &'static str,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub method: Option<Method>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub objective: Option<Objective>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub active_constraints: Option<Vec<String>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub evaluations: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub beta: Option<f64>,
}

impl CglpDesign {
    pub fn from_tuned(t: Tuned) -> Self {
        Self {
            params: t.cglp,
            sweep: t.sweep,
            kp_from: "tuning",
            method: Some(t.method),
            objective: Some(t.objective),
            active_constraints: Some(t.active_constraints),
            evaluations: Some(t.evaluations),
            beta: t.beta,
        }
    }

    /// The loop chain `CgLp · C · P`.
    pub fn chain(&self, linear_shape: &Chain) -> Result<Chain> {
        Ok(self.params.chain()?.then(linear_shape))
    }
}

#[derive(Debug, Clone, Serialize)]
pub struct ComplexOrderReport {
    /// The best over `(γ̃, f̃r)`.
    #[serde(flatten)]
    pub best: ComplexOrderBound,
    /// At the CgLp's `(γ, fr)` (the element CgLp approximates).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub at_cglp: Option<ComplexOrderBound>,
}

/// Everything `resetshape design` reports (serialised as its JSON).
#[derive(Debug, Clone, Serialize)]
pub struct DesignReport {
    pub linear: RobustDesign,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cglp: Option<CglpDesign>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cglp_paper_method: Option<CglpDesign>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub complex_order: Option<ComplexOrderReport>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub nonrobust_linear: Option<KappaSweep>,
}

/// Runs every design the problem asks for. `progress` shows the tuning (hidden bar: quiet).
pub fn design(problem: &Problem, progress: &ProgressBar) -> Result<DesignReport> {
    let shape = problem.linear_shape();
    let req = &problem.requirements;
    let an = &problem.analysis;
    let linear = proposition1(&shape, req, an)?;
    let linear_fc = (linear.sweep.fc_hz.nominal, linear.sweep.fc_hz.worst);
    let (cglp, cglp_paper_method) = match &problem.cglp {
        None => (None, None),
        Some(CglpRequest::Fixed { cglp, kp }) => {
            let chain = cglp.chain()?.then(&shape);
            let (sweep, kp_from) = match kp {
                Some(k) => {
                    let resp = SampledResponse::new(&chain, &an.grid)?;
                    (sweep_kappa(&chain, &resp, *k, req, an)?, "config")
                }
                None => (proposition1(&chain, req, an)?.sweep, "proposition1_sidf"),
            };
            let d = CglpDesign {
                params: *cglp,
                sweep,
                kp_from,
                method: None,
                objective: None,
                active_constraints: None,
                evaluations: None,
                beta: None,
            };
            (Some(d), None)
        }
        Some(CglpRequest::Optimize(settings)) => {
            let main = tune(&shape, req, an, settings, linear_fc, progress)?;
            let paper = if settings.method == Method::Exact {
                let ps = TuningSettings {
                    method: Method::Paper,
                    objective: Objective::FcNominal,
                    ..*settings
                };
                tune(&shape, req, an, &ps, linear_fc, progress)
                    .ok()
                    .map(CglpDesign::from_tuned)
            } else {
                None
            };
            (Some(CglpDesign::from_tuned(main)), paper)
        }
    };
    let gamma_min = match &problem.cglp {
        Some(CglpRequest::Optimize(s)) => s.gamma_min,
        _ => 0.3,
    };
    let best = theorem1_best(&shape, req, an, gamma_min).ok();
    let at_cglp = cglp
        .as_ref()
        .and_then(|c| theorem1_at(&shape, req, an, c.params.gamma, c.params.fr_hz).ok());
    let complex_order = best.map(|best| ComplexOrderReport { best, at_cglp });
    let nonrobust_linear = match &cglp {
        Some(c) => {
            let kp = 1.0 / shape.response(rad_s(c.sweep.fc_hz.nominal)).norm();
            let resp = SampledResponse::new(&shape, &an.grid)?;
            Some(sweep_kappa(&shape, &resp, kp, req, an)?)
        }
        None => None,
    };
    Ok(DesignReport {
        linear,
        cglp,
        cglp_paper_method,
        complex_order,
        nonrobust_linear,
    })
}
