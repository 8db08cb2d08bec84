//! Parallel runs over a κ grid × controllers (docs/method.md §7: "compare, over κ ∈ [1, κ̄]").
//! Every case is independent; they are run with rayon's work-stealing `par_iter`.

use rayon::prelude::*;

use crate::error::Result;

use super::hybrid::{simulate_exact, ExactOptions};
use super::metrics::Metrics;
use super::reference::Reference;
use super::sampled::{simulate_sampled, SampledOptions};
use super::{ResetLoop, Trajectory};

/// Which simulator runs a case (the sampled one without a plant-input operator).
#[derive(Debug, Clone, PartialEq)]
pub enum Method {
    Exact(ExactOptions),
    Sampled(SampledOptions),
}

/// One simulation: `system` with its plant scaled by `kappa`.
#[derive(Debug, Clone, PartialEq)]
pub struct Case {
    pub label: String,
    pub kappa: f64,
    pub system: ResetLoop,
    pub reference: Reference,
    pub method: Method,
}

/// The result of one [`Case`]: the trajectory and its metrics (whole-run window), or the
/// error (a diverged run gives an `Ok` trajectory with `Unstable` and an `Err` metrics).
#[derive(Debug)]
pub struct CaseResult {
    pub label: String,
    pub kappa: f64,
    pub trajectory: Result<Trajectory>,
    pub metrics: Result<Metrics>,
}

/// Runs one case.
pub fn run(case: &Case) -> CaseResult {
    let system = case.system.with_plant_gain(case.kappa);
    let trajectory = match &case.method {
        Method::Exact(o) => simulate_exact(&system, &case.reference, o),
        Method::Sampled(o) => simulate_sampled(&system, &case.reference, o, None),
    };
    let metrics = match &trajectory {
        Ok(t) => Metrics::of(t, &case.reference, None),
        Err(e) => Err(crate::error::Error::Numerics(format!("no trajectory: {e}"))),
    };
    CaseResult {
        label: case.label.clone(),
        kappa: case.kappa,
        trajectory,
        metrics,
    }
}

/// Runs all cases in parallel; results in the order of `cases`.
pub fn sweep(cases: &[Case]) -> Vec<CaseResult> {
    cases.par_iter().map(run).collect()
}

/// The cases `controllers × kappas` (controller-major order), all with the same
/// reference and method. `controllers` are `(label, loop at κ = 1)`.
pub fn grid(
    controllers: &[(String, ResetLoop)],
    kappas: &[f64],
    reference: &Reference,
    method: &Method,
) -> Vec<Case> {
    controllers
        .iter()
        .flat_map(|(label, system)| {
            kappas.iter().map(move |&kappa| Case {
                label: label.clone(),
                kappa,
                system: system.clone(),
                reference: reference.clone(),
                method: method.clone(),
            })
        })
        .collect()
}
