//! The `design` job: every design the tool makes for one [`Problem`], gathered for output.
//!
//! - `linear`: Proposition 1 on `C·P` (docs/method.md §3);
//! - `cglp`: the CgLp of the `[cglp]` section — fixed parameters with `𝒦P` from the config
//!   or from Proposition 1 on the SIDF loop, or tuned (docs/method.md §6); in optimize mode
//!   with the exact method the paper's method is run too (`cglp_paper_method`) for comparison;
//! - `complex_order`: the Theorem-1 bound of the ideal element (docs/method.md §4), maximised
//!   over `(γ̃, f̃r)`, and at the CgLp's `(γ, fr)`;
//! - `nonrobust_linear`: the linear loop with `KP` set so that `fc(1)` equals the CgLp's;
//! - `proposal`: without `[[linear]]` blocks, the starting controller proposed for the
//!   plant (docs/method.md §3.1), which every design above uses;
//! - `hints`: for a linear, CgLp or `[reset]` design that is not robust, the requirement that binds
//!   and the parameters that move it the right way (docs/method.md §3.2).

use resetshape::design::objective::{PAPER_FF_MAX_HZ, PAPER_GAMMA_MIN, PAPER_NU};
use resetshape::lti::vector_fit::ModelUse;
use resetshape::progress::Progress;
use serde::Serialize;

use resetshape::stability::summary::StabilitySummary;

use crate::config::{
    BlockSpec, CglpRequest, LeadSpec, LowpassSpec, NotchSpec, Pi2Spec, PiSpec, Problem,
};
use resetshape::closed_loop::block::Chain;
use resetshape::closed_loop::df_prediction::{df_prediction, DfPrediction, DF_PREDICTION_POINTS};
use resetshape::closed_loop::margins::SampledResponse;
use resetshape::design::cglp::Cglp;
use resetshape::design::hint::{hint, root_knobs, Hint, Knob, RootKind, RootKnob, Step};
use resetshape::design::proposal::{propose, Proposal, ProposedBlock};
use resetshape::design::proposition1::{
    proposition1, proposition1_sampled, sweep_kappa, Ends, KappaSweep, RobustDesign,
};
use resetshape::design::proposition1::{Analysis, Requirements};
use resetshape::design::theorem1::{theorem1_at, theorem1_best, ComplexOrderBound};
use resetshape::design::tuning::{
    tune, tune_over_members, Method, Objective, Tuned, TuningSettings,
};
use resetshape::error::{Error, Result};
use resetshape::lti::frequency::rad_s;
use resetshape::stability::summary::StabilityChecks;

/// How a CgLp's gain `𝒦P` was chosen (JSON: `config`, `proposition1_sidf`, `tuning`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum KpFrom {
    /// Given in the configuration (`[cglp] kp`).
    Config,
    /// Proposition 1 on the SIDF loop `𝒞1·C·P`.
    Proposition1Sidf,
    /// Chosen by the tuning together with the CgLp's parameters.
    Tuning,
}

impl std::fmt::Display for KpFrom {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            KpFrom::Config => "config",
            KpFrom::Proposition1Sidf => "proposition1_sidf",
            KpFrom::Tuning => "tuning",
        })
    }
}

/// A CgLp design and how its gain was chosen.
#[derive(Debug, Clone, Serialize)]
pub struct CglpDesign {
    #[serde(flatten)]
    pub params: Cglp,
    #[serde(flatten)]
    pub sweep: KappaSweep,
    /// How `𝒦P` was chosen.
    pub kp_from: KpFrom,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub method: Option<Method>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub objective: Option<Objective>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub active_constraints: Option<Vec<String>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub evaluations: Option<usize>,
    /// The local optima the tuner's multi-start search reached.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub search: Option<resetshape::design::tuning::SearchReport>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub beta: Option<f64>,
    /// A tuned shaped CgLp: the two-resets and certificate constraints and their verdicts.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub constraints: Option<resetshape::design::shaped_tuning::ShapedConstraints>,
    /// A CgLp tuned under `df_error_max_pct` / `overshoot_max_pct`: how it meets them.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub accuracy: Option<resetshape::design::accuracy::AccuracyConstraints>,
    /// What the CgLp's SIDF adds to the loop (phase lead, gain flatness).
    pub sidf: Option<SidfSummary>,
    /// How well the describing functions predict this loop ([`cglp_df_prediction`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub df_prediction: Option<DfPrediction>,
    /// A shaped CgLp tuned on measured data: its shape came from the fitted model, its
    /// margins from the data, its KP as [`ShapeFromFit`] says.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shape_from_fit: Option<ShapeFromFit>,
}

/// Which parts of a shaped CgLp tuned on measured data came from the fitted model
/// (docs/method.md §6.1, "On measured data"): the shape `(γ, fr, ff, C_s)` was searched on
/// the model; KP is the fit's where the data's κ sweep keeps the band at it (`kp_from =
/// "fit"`), else the nearest KP where it does (`"data"`), else the fit's, not robust on the
/// data (`"not_robust_on_data"`); the margins are always the data's.
#[derive(Debug, Clone, Serialize)]
pub struct ShapeFromFit {
    pub fit_order: usize,
    pub fit_rms_error_pct: f64,
    /// The fit's relative error at the CgLp's cross-overs.
    pub error_at_fc: Vec<resetshape::lti::vector_fit::ErrorAt>,
    #[serde(flatten)]
    pub kp: resetshape::design::tuning::KpOnDataReport,
}

/// The CgLp's SIDF `𝒞1 = R1·C_L` over the analysis grid: how much phase it leads and how
/// flat its gain stays (docs/method.md §5: ideally a phase lead at unit gain).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SidfSummary {
    pub max_phase_lead_deg: f64,
    pub max_phase_lead_f_hz: f64,
    /// Smallest and largest `20 log10 |𝒞1|` over the grid below `ff` (dB); above the lead
    /// pole the gain rolls off by design.
    pub gain_db_min: f64,
    pub gain_db_max: f64,
    /// The same at the cross-over band `[fc(1), fc(κ̄)]`.
    pub phase_lead_at_fc_deg: Ends,
}

/// Phase lead and gain range of `cglp`'s SIDF on `grid`.
pub fn sidf_summary(
    cglp: &Cglp,
    grid: &resetshape::lti::frequency::FrequencyGrid,
    fc_hz: Ends,
) -> Result<SidfSummary> {
    let values: Vec<_> = {
        let chain = cglp.chain()?;
        grid.omega().iter().map(|&w| chain.response(w)).collect()
    };
    sidf_summary_sampled(cglp, grid, &values, fc_hz)
}

/// [`sidf_summary`] from the CgLp's response already sampled on `grid` (`values`).
///
/// # Errors
/// The CgLp's chain cannot be built.
pub fn sidf_summary_sampled(
    cglp: &Cglp,
    grid: &resetshape::lti::frequency::FrequencyGrid,
    values: &[num_complex::Complex64],
    fc_hz: Ends,
) -> Result<SidfSummary> {
    let chain = cglp.chain()?;
    let mut best = (f64::NEG_INFINITY, 0.0);
    let (mut gmin, mut gmax) = (f64::INFINITY, f64::NEG_INFINITY);
    for (&w, &v) in grid.omega().iter().zip(values) {
        let lead = v.arg().to_degrees();
        if lead > best.0 {
            best = (lead, resetshape::lti::frequency::hz(w));
        }
        if w <= rad_s(cglp.ff_hz()) {
            let g = 20.0 * v.norm().log10();
            gmin = gmin.min(g);
            gmax = gmax.max(g);
        }
    }
    let lead_at = |f: f64| chain.response(rad_s(f)).arg().to_degrees();
    Ok(SidfSummary {
        max_phase_lead_deg: best.0,
        max_phase_lead_f_hz: best.1,
        gain_db_min: gmin,
        gain_db_max: gmax,
        phase_lead_at_fc_deg: Ends {
            nominal: lead_at(fc_hz.nominal),
            worst: lead_at(fc_hz.worst),
        },
    })
}

impl CglpDesign {
    pub fn from_tuned(t: Tuned) -> Self {
        Self {
            params: t.cglp,
            sweep: t.sweep,
            kp_from: KpFrom::Tuning,
            method: Some(t.method),
            objective: Some(t.objective),
            active_constraints: Some(t.active_constraints),
            evaluations: Some(t.evaluations),
            search: Some(t.search),
            beta: t.beta,
            constraints: t.shaped_constraints,
            accuracy: t.accuracy,
            sidf: None,
            df_prediction: None,
            shape_from_fit: None,
        }
    }

    /// [`Self::from_tuned`] with, for a shaped CgLp searched on the fitted model of
    /// `plant`'s measured data, which parts came from the fit ([`ShapeFromFit`]).
    fn from_tuned_on(t: Tuned, plant: &Chain) -> Self {
        let kp = t.kp_on_data.clone();
        let mut d = Self::from_tuned(t);
        d.shape_from_fit = kp.and_then(|kp| {
            let at = [
                ("cglp fc(1)", d.sweep.fc_hz.nominal),
                ("cglp fc(κ̄)", d.sweep.fc_hz.worst),
            ];
            plant_model_use(plant, &at, false).map(|m| ShapeFromFit {
                fit_order: m.order,
                fit_rms_error_pct: m.rms_error_pct,
                error_at_fc: m.error_at_fc,
                kp,
            })
        });
        d
    }

    /// The loop chain `CgLp · C · P`.
    pub fn chain(&self, linear_shape: &Chain) -> Result<Chain> {
        Ok(self.params.chain()?.then(linear_shape))
    }
}

/// A design of the general reset loop of `[reset]` (docs/method.md §7): the reset part
/// `C_pre → R + C_par` (trigger `C_s`) before the `[[linear]]` blocks, with the fields of a
/// CgLp design (`kp`, `fc_hz`, `pm_deg`, `robust`, `stability`, …).
#[derive(Debug, Clone, Serialize)]
pub struct ResetDesign {
    /// The `[reset]` section as written (without `kp`, which the sweep reports).
    #[serde(flatten)]
    pub params: crate::reset_config::ResetSpec,
    #[serde(flatten)]
    pub sweep: KappaSweep,
    /// How `𝒦P` was chosen (`config` or `proposition1_sidf`).
    pub kp_from: KpFrom,
    /// What the resets add to the reset part's SIDF over its base-linear response:
    /// `∠(𝒞1/𝒞_bl)` and `20 log10 |𝒞1/𝒞_bl|` over the whole analysis grid.
    pub sidf: Option<SidfSummary>,
    /// How well the describing functions predict this loop ([`reset_df_prediction`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub df_prediction: Option<DfPrediction>,
    #[serde(skip)]
    pub controller: resetshape::closed_loop::reset_controller::ResetController,
}

impl ResetDesign {
    /// The controller chain `C_pre · (R + C_par) · C_linear` (KP not included).
    pub fn controller_chain(&self, linear: &Chain) -> Chain {
        self.controller.chain().then(linear)
    }
}

/// What the resets add to the reset part's SIDF (see [`ResetDesign::sidf`]) on `grid`.
pub fn reset_sidf_summary(
    controller: &resetshape::closed_loop::reset_controller::ResetController,
    grid: &resetshape::lti::frequency::FrequencyGrid,
    fc_hz: Ends,
) -> Result<SidfSummary> {
    let chain = controller.chain();
    let added = |w: f64| -> Result<num_complex::Complex64> {
        Ok(chain.try_response(w)? / chain.base_linear_response(w))
    };
    let mut best = (f64::NEG_INFINITY, 0.0);
    let (mut gmin, mut gmax) = (f64::INFINITY, f64::NEG_INFINITY);
    for &w in grid.omega() {
        let v = added(w)?;
        let lead = v.arg().to_degrees();
        if lead > best.0 {
            best = (lead, resetshape::lti::frequency::hz(w));
        }
        let g = 20.0 * v.norm().log10();
        gmin = gmin.min(g);
        gmax = gmax.max(g);
    }
    let lead_at = |f: f64| -> Result<f64> { Ok(added(rad_s(f))?.arg().to_degrees()) };
    Ok(SidfSummary {
        max_phase_lead_deg: best.0,
        max_phase_lead_f_hz: best.1,
        gain_db_min: gmin,
        gain_db_max: gmax,
        phase_lead_at_fc_deg: Ends {
            nominal: lead_at(fc_hz.nominal)?,
            worst: lead_at(fc_hz.worst)?,
        },
    })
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

/// A design with the stability verdicts of its loop. The design methods (Proposition 1,
/// the CgLp, tuning) know nothing of stability; this job attaches the verdicts beside the
/// design, and the JSON shows them as one object (`stability` next to the design's fields).
/// Derefs to the design, so `assessed.sweep` reads the design's sweep.
#[derive(Debug, Clone, Serialize)]
pub struct Assessed<T> {
    #[serde(flatten)]
    pub design: T,
    /// Stability verdicts over κ ([`resetshape::stability::summary::stability_summary`]);
    /// `None` when they could not be computed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stability: Option<StabilitySummary>,
}

impl<T> Assessed<T> {
    /// `design` without verdicts (yet).
    pub fn unassessed(design: T) -> Self {
        Self {
            design,
            stability: None,
        }
    }
}

impl<T> std::ops::Deref for Assessed<T> {
    type Target = T;
    fn deref(&self) -> &T {
        &self.design
    }
}

impl<T> std::ops::DerefMut for Assessed<T> {
    fn deref_mut(&mut self) -> &mut T {
        &mut self.design
    }
}

/// Everything `resetshape design` reports (serialised as its JSON).
#[derive(Debug, Clone, Serialize)]
pub struct DesignReport {
    pub linear: Assessed<RobustDesign>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cglp: Option<Assessed<CglpDesign>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cglp_paper_method: Option<Assessed<CglpDesign>>,
    /// The general reset loop of `[reset]`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reset: Option<Assessed<ResetDesign>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub complex_order: Option<ComplexOrderReport>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub nonrobust_linear: Option<Assessed<KappaSweep>>,
    /// With a fixed CgLp and a report: the tool's own tuned CgLp for comparison
    /// ([`tuned_for_comparison`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cglp_tuned_for_comparison: Option<Assessed<CglpDesign>>,
    /// How κ̄ was read off hysteresis loops (`[uncertainty] from = "hysteresis"`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub uncertainty_from_hysteresis: Option<resetshape::hysteresis::KappaFromHysteresis>,
    /// The starting controller proposed for a configuration without `[[linear]]` blocks
    /// (the loops above use it).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub proposal: Option<Proposal>,
    /// For each design that is not robust (linear, CgLp): what binds and what helps
    /// (absent when every design is robust, or without the full scope).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub hints: Vec<Hint>,
    /// With `[implementation]`: the target and the loops designed for it (KP and margins
    /// of the loop the target runs), beside the continuous designs above.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub implementation: Option<crate::target::ImplementationReport>,
    /// Results this job tried to compute and could not, with the reason (absent from
    /// the JSON when everything was computed).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub omitted: Vec<Omitted>,
    /// A measured plant: the fitted model the stability LMI and the two-resets check used,
    /// with its error at the cross-overs and over frequency (the frequency-domain results
    /// above are on the data).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub plant_model: Option<ModelUse>,
    /// What was read from each measured FRF (absent without one).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub frf_import: Vec<crate::config::MeasuredInput>,
    /// `kind = "frf_set"`: Proposition 1 over the members, the binding member and the κ
    /// interval of their low-frequency gains; the sections above are the design on the
    /// first member (κ-scaled as the paper's model).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub frf_set: Option<resetshape::design::frf_set::SetDesign>,
    /// `kind = "frf_set"`: the other methods over every member (each member one plant
    /// instance, κ-scaled by `[1, κ̄]` in addition): the CgLp loop, each member's fitted
    /// model, the stability verdicts.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub frf_set_methods: Option<SetMethods>,
    /// `[cglp] mode = "optimize"` over a set that no CgLp of the search satisfies: the
    /// tuner's reason and where the CgLp tuned on the first member alone fails over the
    /// set (the report then has no `cglp`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cglp_tuning_failure: Option<SetTuningFailure>,
}

/// The methods of a design over the members of a set (`kind = "frf_set"`, issue 30): the
/// report's `cglp` and stability sections are the first member's; these hold every member's.
#[derive(Debug, Clone, Serialize)]
pub struct SetMethods {
    /// The `cglp` section's filter (configured, or tuned over the members) over every
    /// member × κ: the SIDF loops `KP·κ·C_CgLp·C·P_m` at the least of the members' eq. (8)
    /// gains (or at the configured KP, or the paper method's KP), and the member that binds.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cglp: Option<resetshape::design::frf_set::SetDesign>,
    /// Each member, in set order: its fitted model and stability verdicts.
    pub members: Vec<MemberMethods>,
    /// Every member's base-linear loops (linear at `frf_set.kp`, CgLp at `cglp.kp`) stable
    /// at every κ and, for the CgLp, H_β certified (LMI or θ_N) at every κ; `None` without
    /// the stability verdicts (scope without them, or one could not be computed). A
    /// `false` is a missing certificate, not a proof of instability.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub certified_for_every_member: Option<bool>,
    /// The first member (by index, 0-based) without the certificate, when one lacks it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub first_uncertified_member: Option<usize>,
}

/// One member of a set under the methods that need a state space.
#[derive(Debug, Clone, Serialize)]
pub struct MemberMethods {
    pub name: String,
    /// The model fitted to the member (vector fitting, weighted by the coherence when the
    /// file has it) with its error at the member's cross-overs.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub model: Option<ModelUse>,
    /// The robust linear loop at the set's KP on this member.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub linear_stability: Option<StabilitySummary>,
    /// The CgLp at the set's CgLp KP on this member.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cglp_stability: Option<StabilitySummary>,
}

impl MemberMethods {
    /// The member's verdicts (see [`SetMethods::certified_for_every_member`]); `None` when
    /// one is missing.
    fn certified(&self, with_cglp: bool) -> Option<bool> {
        let lin = self.linear_stability.as_ref()?.base_linear_stable;
        if !with_cglp {
            return Some(lin);
        }
        let c = self.cglp_stability.as_ref()?;
        let certified = c.h_beta_feasible == Some(true) || c.theta_n_certified == Some(true);
        Some(lin && c.base_linear_stable && certified)
    }
}

/// The model fitted to `plant`'s first measured block, when it has one, with its error
/// at `crossovers` (label, Hz) and, with `curve`, over frequency.
pub fn plant_model_use(plant: &Chain, crossovers: &[(&str, f64)], curve: bool) -> Option<ModelUse> {
    plant
        .fitted_models()
        .next()
        .map(|(frf, m)| ModelUse::new(frf, m, crossovers, curve))
}

/// Why the tuner over a set found no CgLp ([`DesignReport::cglp_tuning_failure`]).
#[derive(Debug, Clone, Serialize)]
pub struct SetTuningFailure {
    /// The tuner's error.
    pub reason: String,
    /// The CgLp the same tuner finds on the first member alone, at its own KP rule
    /// (Proposition 1 over the set), absent when that tuning fails too.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub first_member_cglp: Option<Cglp>,
    /// That CgLp over the set: every member × κ at the least of the members' gains.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub over_set: Option<resetshape::design::frf_set::SetDesign>,
    /// The member (0-based) whose margin misses the band by the most there, its name and
    /// the violation (κ, cross-over, margin, by how much).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub worst_member: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub worst_member_name: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub worst_violation: Option<resetshape::design::proposition1::PmViolation>,
    /// Why the diagnosis is missing (the first member's tuning or the set's analysis
    /// failed).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub diagnosis_error: Option<String>,
}

impl SetTuningFailure {
    /// The tuner's `reason`, and where the CgLp tuned on the first member (`shape`,
    /// `C·P_1`) alone leaves the set's band: that member's optimum is what the set's
    /// search would have reached without the other members.
    fn diagnose(
        problem: &Problem,
        shape: &Chain,
        settings: &TuningSettings,
        linear_fc: (f64, f64),
        reason: String,
        progress: &dyn Progress,
    ) -> Self {
        let mut f = Self {
            reason,
            first_member_cglp: None,
            over_set: None,
            worst_member: None,
            worst_member_name: None,
            worst_violation: None,
            diagnosis_error: None,
        };
        let (req, an) = (&problem.requirements, &problem.analysis);
        let over = tune(shape, req, an, settings, linear_fc, progress).and_then(|t| {
            let controller = t.cglp.chain()?.then(&problem.linear);
            let shapes: Vec<(String, Chain)> = problem
                .plant_set
                .iter()
                .map(|(name, plant)| (name.clone(), controller.then(plant)))
                .collect();
            let set = resetshape::design::frf_set::proposition1_over_set(&shapes, req, an)?;
            Ok((t.cglp, set))
        });
        match over {
            Ok((cglp, set)) => {
                let worst = set
                    .members
                    .iter()
                    .enumerate()
                    .filter_map(|(i, m)| Some((i, m.sweep.worst_violation.as_ref()?)))
                    .max_by(|a, b| a.1.by_deg.total_cmp(&b.1.by_deg));
                if let Some((i, v)) = worst {
                    f.worst_member = Some(i);
                    f.worst_member_name = Some(set.members[i].name.clone());
                    f.worst_violation = Some(v.clone());
                }
                f.first_member_cglp = Some(cglp);
                f.over_set = Some(set);
            }
            Err(e) => f.diagnosis_error = Some(e.to_string()),
        }
        f
    }
}

/// A result left out of a [`DesignReport`], and why.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Omitted {
    /// What is missing, as the JSON names it (`cglp_paper_method`, `complex_order`,
    /// `cglp.stability`, …).
    pub what: String,
    /// The error that prevented it.
    pub why: String,
}

impl Omitted {
    fn new(what: &str, why: impl std::fmt::Display) -> Self {
        Self {
            what: what.into(),
            why: why.to_string(),
        }
    }
}

/// Runs every design the problem asks for. `progress` shows the tuning (hidden bar: quiet).
///
/// # Example
/// The paper's robust linear design and CgLp (Table 2) from a configuration text:
/// ```
/// use resetshape_app::config::{Config, P621_TOML};
/// use resetshape_app::design::design;
/// use resetshape::progress::NoProgress;
///
/// let problem = Config::from_toml(P621_TOML, "p621")?.problem(std::path::Path::new("."))?;
/// let report = design(&problem, &NoProgress)?;
/// let fc = report.linear.sweep.fc_hz.nominal; // Hz, at κ = 1
/// assert!((fc - 220.0).abs() < 0.5, "{fc}"); // paper Table 2: 220 Hz
/// let cglp = report.cglp.as_ref().expect("the p621 problem has a CgLp");
/// assert!((cglp.sweep.kp - 0.1645).abs() < 2e-4); // Table 2: 𝒦P = 0.1645
/// # Ok::<(), resetshape::Error>(())
/// ```
///
/// # Errors
/// A loop without a phase band (Assumption 1 violated), a tuning with no feasible point,
/// frequency responses that cannot be evaluated on the analysis grid (e.g. measured data
/// that does not cover it). Stability verdicts that cannot be computed do not fail the
/// design; they are left out (`stability` absent).
pub fn design(problem: &Problem, progress: &dyn Progress) -> Result<DesignReport> {
    design_with(problem, Scope::Full, progress)
}

/// How much of the design job to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scope {
    /// Everything `resetshape design` reports.
    Full,
    /// Only the loops (robust linear, CgLp, non-robust linear): no stability verdicts, no
    /// Theorem 1, no paper-method comparison — what `simulate`, `analyze`, `export` and
    /// `hysteresis steps` use. The loops are the same as with [`Scope::Full`].
    Loops,
    /// The loops and their stability verdicts over κ: what the designer's page shows on
    /// every change. `stability` of every loop as [`Scope::Full`] computes it except the
    /// tests [`VERDICTS_CHECKS`] leaves out (the H_β LMI, the reset shift); no DF
    /// prediction (the exact periodic orbit), Theorem 1, paper-method comparison,
    /// implementation or hints.
    Verdicts,
}

/// [`design`] limited to `scope`.
///
/// # Errors
/// As [`design`].
pub fn design_with(
    problem: &Problem,
    scope: Scope,
    progress: &dyn Progress,
) -> Result<DesignReport> {
    let full = scope == Scope::Full;
    let verdicts = scope != Scope::Loops;
    let shape = problem.linear_shape();
    let req = &problem.requirements;
    let an = &problem.analysis;
    let mut omitted = Vec::new();
    // The linear shape sampled once: Proposition 1, the fixed CgLp's loop (the CgLp's
    // SIDF samples times these) and the non-robust linear loop (the same shape) use it.
    let shape_values = SampledResponse::values(&shape, an.grid())?;
    let shape_resp = SampledResponse::from_values(&shape, an.grid(), shape_values.clone())?;
    let linear = proposition1_sampled(&shape, &shape_resp, req, an)?;
    let linear_fc = (linear.sweep.fc_hz.nominal, linear.sweep.fc_hz.worst);
    // The fixed CgLp's SIDF on the grid, kept for its summary.
    let mut cglp_values = None;
    let (cglp, cglp_paper_method) = match &problem.cglp {
        None => (None, None),
        Some(CglpRequest::Fixed { cglp, kp }) => {
            let alone = cglp.chain()?;
            let values = SampledResponse::values(&alone, an.grid())?;
            let chain = alone.then(&shape);
            let product = values
                .iter()
                .zip(&shape_values)
                .map(|(c, s)| c * s)
                .collect();
            let resp = SampledResponse::from_values(&chain, an.grid(), product)?;
            cglp_values = Some(values);
            let (sweep, kp_from) = match kp {
                Some(k) => (sweep_kappa(&chain, &resp, *k, req, an)?, KpFrom::Config),
                None => (
                    proposition1_sampled(&chain, &resp, req, an)?.sweep,
                    KpFrom::Proposition1Sidf,
                ),
            };
            let d = CglpDesign {
                params: *cglp,
                sweep,
                kp_from,
                method: None,
                objective: None,
                active_constraints: None,
                evaluations: None,
                search: None,
                beta: None,
                constraints: None,
                accuracy: None,
                sidf: None,
                df_prediction: None,
                shape_from_fit: None,
            };
            (Some(d), None)
        }
        Some(CglpRequest::Optimize(settings)) => {
            // A set: the exact search scores every member (the first is `shape`).
            let others: Vec<Chain> = problem
                .plant_set
                .iter()
                .skip(1)
                .map(|(_, p)| problem.linear.then(p))
                .collect();
            let main = if others.is_empty() {
                tune(&shape, req, an, settings, linear_fc, progress)
            } else {
                match tune_over_members(&shape, &others, req, an, settings, linear_fc, progress) {
                    // A set the tuner cannot satisfy: the rest of the design is reported
                    // with the tuner's reason, as a fixed design that is not robust is
                    // (exit status 0, the verdict in the output).
                    Err(Error::Design(reason)) => {
                        let failure = SetTuningFailure::diagnose(
                            problem, &shape, settings, linear_fc, reason, progress,
                        );
                        let mut without = problem.clone();
                        without.cglp = None;
                        let mut report = design_with(&without, scope, progress)?;
                        report.cglp_tuning_failure = Some(failure);
                        return Ok(report);
                    }
                    other => other,
                }
            }
            .map_err(|e| e.key_within("cglp"))?;
            let paper = if full && settings.method() == Method::Exact {
                // The paper's method has no trigger filter.
                let ps = settings.paper_method();
                match tune(&shape, req, an, &ps, linear_fc, progress) {
                    Ok(t) => Some(CglpDesign::from_tuned(t)),
                    Err(e) => {
                        omitted.push(Omitted::new("cglp_paper_method", e));
                        None
                    }
                }
            } else {
                None
            };
            (Some(CglpDesign::from_tuned_on(main, &problem.plant)), paper)
        }
    };
    let mut reset = match &problem.reset {
        None => None,
        Some(r) => {
            let chain = r.controller.chain().then(&shape);
            let (sweep, kp_from) = match r.kp {
                Some(k) => {
                    let resp = SampledResponse::new(&chain, an.grid())?;
                    (sweep_kappa(&chain, &resp, k, req, an)?, KpFrom::Config)
                }
                None => (
                    proposition1(&chain, req, an)
                        .map_err(|e| e.key_within("reset"))?
                        .sweep,
                    KpFrom::Proposition1Sidf,
                ),
            };
            let sidf = Some(reset_sidf_summary(&r.controller, an.grid(), sweep.fc_hz)?);
            let mut params = r.spec.clone();
            params.kp = None;
            Some(ResetDesign {
                params,
                sweep,
                kp_from,
                sidf,
                df_prediction: None,
                controller: r.controller.clone(),
            })
        }
    };
    if full {
        if let Some(d) = reset.as_mut() {
            match reset_df_prediction(problem, d, progress) {
                Ok(p) => d.df_prediction = Some(p),
                Err(e) => omitted.push(Omitted::new("reset.df_prediction", e)),
            }
        }
    }
    let (mut cglp, mut cglp_paper_method) = (cglp, cglp_paper_method);
    if let Some(c) = cglp.as_mut() {
        c.sidf = Some(match &cglp_values {
            Some(values) => sidf_summary_sampled(&c.params, an.grid(), values, c.sweep.fc_hz)?,
            None => sidf_summary(&c.params, an.grid(), c.sweep.fc_hz)?,
        });
    }
    if let Some(c) = cglp_paper_method.as_mut() {
        c.sidf = Some(sidf_summary(&c.params, an.grid(), c.sweep.fc_hz)?);
    }
    if full {
        for (name, c) in [
            ("cglp", cglp.as_mut()),
            ("cglp_paper_method", cglp_paper_method.as_mut()),
        ] {
            if let Some(c) = c {
                match cglp_df_prediction(problem, c, progress) {
                    Ok(d) => c.df_prediction = Some(d),
                    Err(e) => omitted.push(Omitted::new(&format!("{name}.df_prediction"), e)),
                }
            }
        }
    }
    let gamma_min = match &problem.cglp {
        Some(CglpRequest::Optimize(s)) => s.gamma_min(),
        _ => 0.3,
    };
    let best = full
        .then(|| {
            theorem1_best(&shape, req, an, gamma_min)
                .map_err(|e| omitted.push(Omitted::new("complex_order", e)))
                .ok()
        })
        .flatten();
    let at_cglp = cglp.as_ref().filter(|_| full).and_then(|c| {
        theorem1_at(&shape, req, an, c.params.gamma(), c.params.fr_hz())
            .map_err(|e| omitted.push(Omitted::new("complex_order.at_cglp", e)))
            .ok()
    });
    let complex_order = best.map(|best| ComplexOrderReport { best, at_cglp });
    let reset_fc = cglp
        .as_ref()
        .map(|c| c.sweep.fc_hz.nominal)
        .or(reset.as_ref().map(|r| r.sweep.fc_hz.nominal));
    let nonrobust_linear = match reset_fc {
        Some(fc) => {
            let kp = 1.0 / shape.response(rad_s(fc)).norm();
            Some(sweep_kappa(&shape, &shape_resp, kp, req, an)?)
        }
        None => None,
    };
    let frf_set = if problem.plant_set.is_empty() {
        None
    } else {
        let shapes: Vec<(String, Chain)> = problem
            .plant_set
            .iter()
            .map(|(name, plant)| (name.clone(), problem.linear.then(plant)))
            .collect();
        Some(resetshape::design::frf_set::proposition1_over_set(
            &shapes,
            &problem.requirements,
            &problem.analysis,
        )?)
    };
    let frf_set_cglp = match (&frf_set, &cglp) {
        (Some(_), Some(c)) => {
            let controller = c.params.chain()?.then(&problem.linear);
            let shapes: Vec<(String, Chain)> = problem
                .plant_set
                .iter()
                .map(|(name, plant)| (name.clone(), controller.then(plant)))
                .collect();
            // KP as the single-plant design chose it: Proposition 1 (the SIDF rule, the
            // exact tuner) becomes Proposition 1 over the set; a configured KP or the
            // paper method's own KP rule is kept and checked on every member.
            let own_rule = c.kp_from == KpFrom::Config || c.method == Some(Method::Paper);
            let set = if own_rule {
                resetshape::design::frf_set::set_at_gain(
                    &shapes,
                    c.sweep.kp,
                    &problem.requirements,
                    &problem.analysis,
                )
            } else {
                resetshape::design::frf_set::proposition1_over_set(
                    &shapes,
                    &problem.requirements,
                    &problem.analysis,
                )
            };
            match set {
                Ok(s) => Some(s),
                Err(e) => {
                    omitted.push(Omitted::new("frf_set_methods.cglp", e));
                    None
                }
            }
        }
        _ => None,
    };
    let frf_set_methods = frf_set.as_ref().map(|set| {
        let members = problem
            .plant_set
            .iter()
            .zip(&set.members)
            .enumerate()
            .map(|(i, ((name, plant), m))| {
                let mut at = vec![
                    ("linear fc(1)", m.sweep.fc_hz.nominal),
                    ("linear fc(κ̄)", m.sweep.fc_hz.worst),
                ];
                if let Some(c) = &frf_set_cglp {
                    at.push(("cglp fc(1)", c.members[i].sweep.fc_hz.nominal));
                    at.push(("cglp fc(κ̄)", c.members[i].sweep.fc_hz.worst));
                }
                MemberMethods {
                    name: name.clone(),
                    model: plant_model_use(plant, &at, false),
                    linear_stability: None,
                    cglp_stability: None,
                }
            })
            .collect();
        SetMethods {
            cglp: frf_set_cglp,
            members,
            certified_for_every_member: None,
            first_uncertified_member: None,
        }
    });
    let mut report = DesignReport {
        linear: Assessed::unassessed(linear),
        cglp: cglp.map(Assessed::unassessed),
        cglp_paper_method: cglp_paper_method.map(Assessed::unassessed),
        reset: reset.map(Assessed::unassessed),
        complex_order,
        nonrobust_linear: nonrobust_linear.map(Assessed::unassessed),
        cglp_tuned_for_comparison: None,
        uncertainty_from_hysteresis: problem.hysteresis.clone(),
        proposal: problem.proposal.clone(),
        hints: Vec::new(),
        implementation: None,
        omitted,
        plant_model: None,
        frf_import: problem.measured.clone(),
        frf_set,
        frf_set_methods,
        cglp_tuning_failure: None,
    };
    let mut crossovers = vec![
        ("linear fc(1)", report.linear.sweep.fc_hz.nominal),
        ("linear fc(κ̄)", report.linear.sweep.fc_hz.worst),
    ];
    if let Some(c) = &report.cglp {
        crossovers.push(("cglp fc(1)", c.sweep.fc_hz.nominal));
        crossovers.push(("cglp fc(κ̄)", c.sweep.fc_hz.worst));
    }
    report.plant_model = plant_model_use(&problem.plant, &crossovers, full);
    if full {
        report.implementation = implementation_for(problem, &report, progress)?;
    }
    if full {
        attach_stability(problem, &mut report, StabilityChecks::ALL)?;
    } else if verdicts {
        assess(problem, &mut report)?;
    }
    if full {
        report.hints = hints(problem, &report);
    }
    Ok(report)
}

/// The loops of `report` designed for `problem`'s `[implementation]` target (`None`
/// without one): the robust linear loop and the CgLp, whose configured KP is kept.
///
/// # Errors
/// As [`crate::target::implementation_report`].
pub fn implementation_for(
    problem: &Problem,
    report: &DesignReport,
    progress: &dyn Progress,
) -> Result<Option<crate::target::ImplementationReport>> {
    let cglp = match &report.cglp {
        Some(c) => Some((
            c.params.chain()?.then(&problem.linear),
            c.sweep.kp,
            (c.kp_from == KpFrom::Config).then_some(c.sweep.kp),
        )),
        None => None,
    };
    let reset = report.reset.as_ref().map(|r| {
        (
            r.controller_chain(&problem.linear),
            r.sweep.kp,
            (r.kp_from == KpFrom::Config).then_some(r.sweep.kp),
        )
    });
    crate::target::implementation_report(
        problem,
        report.linear.sweep.kp,
        cglp.as_ref().map(|(c, kp, fixed)| (c, *kp, *fixed)),
        reset.as_ref().map(|(c, kp, fixed)| (c, *kp, *fixed)),
        progress,
    )
}

/// Without `[[linear]]` blocks (`specs` empty): the starting controller for `plant`
/// ([`propose`], docs/method.md §3.1); with blocks, `None`.
///
/// # Errors
/// As [`propose`]: no target gives the proposal's loop a phase band.
pub fn propose_linear(
    specs: &[BlockSpec],
    plant: &Chain,
    req: &Requirements,
    analysis: &Analysis,
) -> Result<Option<Proposal>> {
    if !specs.is_empty() {
        return Ok(None);
    }
    propose(plant, req, analysis).map(Some)
}

/// The proposal's blocks as `[[linear]]` blocks of a configuration (what
/// `design --save-config` writes for a configuration without them).
pub fn proposed_specs(p: &Proposal) -> Vec<BlockSpec> {
    p.blocks
        .iter()
        .map(|b| match *b {
            ProposedBlock::Pi { fi_hz } => BlockSpec::Pi(PiSpec {
                fi_hz,
                delay_s: None,
            }),
            ProposedBlock::Pi2 { fi_hz, fi2_hz } => BlockSpec::Pi2(Pi2Spec {
                fi_hz,
                fi2_hz,
                delay_s: None,
            }),
            ProposedBlock::Lead {
                f_zero_hz,
                f_pole_hz,
            } => BlockSpec::Lead(LeadSpec {
                f_zero_hz,
                f_pole_hz,
                delay_s: None,
            }),
            ProposedBlock::Notch {
                f_hz,
                zeta_num,
                zeta_den,
            } => BlockSpec::Notch(NotchSpec {
                f_hz,
                zeta_num,
                zeta_den,
                delay_s: None,
            }),
            ProposedBlock::Lowpass { f_hz } => BlockSpec::Lowpass(LowpassSpec {
                f_hz,
                zeta: None,
                delay_s: None,
            }),
        })
        .collect()
}

/// The configuration key of a root of block `i` of the linear controller, by the kind
/// the block was built from (its name): `linear[1].f_pole_hz`; the two corners of a PI²
/// cannot be told apart (`(1 + ωi/s)(1 + ωi'/s)` is symmetric), nor the roots of a `tf`.
fn root_key(chain: &Chain, k: &RootKnob) -> String {
    let at = format!("linear[{}]", k.block);
    let field = match (chain.blocks[k.block].name(), k.kind) {
        ("lead", RootKind::Zero) => "f_zero_hz",
        ("lead", RootKind::Pole) => "f_pole_hz",
        ("PI", RootKind::Zero) => "fi_hz",
        ("C_PI", RootKind::Zero) => "fi_hz or fi2_hz",
        ("C_N", RootKind::Notch) | ("lowpass", RootKind::Pole) => "f_hz",
        (_, RootKind::Zero) => return format!("{at} (its zero at {:.4} Hz)", k.f_hz),
        (_, RootKind::Pole) => return format!("{at} (its pole at {:.4} Hz)", k.f_hz),
        (_, RootKind::Notch) => return format!("{at} (its notch at {:.4} Hz)", k.f_hz),
    };
    format!("{at}.{field}")
}

/// The hints of every design of `report` that is not robust ([`hint`]): the linear
/// design's parameters are the root frequencies of its blocks (Proposition 1 sets KP
/// again); a CgLp's are those and γ, fr, ff, and KP when the configuration gives it; a
/// `[reset]` loop's are those and the section's numbers ([`reset_hints`]).
fn hints(problem: &Problem, report: &DesignReport) -> Vec<Hint> {
    let (req, an) = (&problem.requirements, &problem.analysis);
    let lin = &problem.linear;
    let roots = root_knobs(lin);
    let root_knob = |k: &RootKnob| Knob {
        parameter: root_key(lin, k),
        value: k.f_hz,
        unit: "Hz",
        step: Step::Relative,
    };
    let mut out = Vec::new();
    let linear_knobs: Vec<Knob> = roots.iter().map(root_knob).collect();
    let linear_eval = |i: usize, v: f64| -> Result<KappaSweep> {
        let moved = roots[i].moved(lin, v)?;
        Ok(proposition1(&moved.then(&problem.plant), req, an)?.sweep)
    };
    out.extend(hint(
        "linear",
        &report.linear.sweep,
        req,
        &linear_knobs,
        &linear_eval,
    ));
    if let Some(c) = &report.cglp {
        let p = c.params;
        let mut knobs = linear_knobs.clone();
        let n_roots = knobs.len();
        knobs.push(Knob {
            parameter: "cglp.gamma".into(),
            value: p.gamma(),
            unit: "",
            step: Step::Absolute {
                step: resetshape::design::hint::GAMMA_STEP,
                min: -1.0 + resetshape::design::hint::GAMMA_STEP,
                max: 1.0,
            },
        });
        for (name, v) in [("cglp.fr_hz", p.fr_hz()), ("cglp.ff_hz", p.ff_hz())] {
            knobs.push(Knob {
                parameter: name.into(),
                value: v,
                unit: "Hz",
                step: Step::Relative,
            });
        }
        let fixed_kp = (c.kp_from == KpFrom::Config).then_some(c.sweep.kp);
        if let Some(kp) = fixed_kp {
            knobs.push(Knob {
                parameter: "cglp.kp".into(),
                value: kp,
                unit: "",
                step: Step::Relative,
            });
        }
        let default_alpha =
            (p.alpha() - resetshape::reset::hosidf::cglp_alpha(p.gamma())).abs() < 1e-12;
        let eval = |i: usize, v: f64| -> Result<KappaSweep> {
            let mut linear = lin.clone();
            let (mut gamma, mut fr, mut ff, mut kp) = (p.gamma(), p.fr_hz(), p.ff_hz(), fixed_kp);
            match i.checked_sub(n_roots) {
                None => linear = roots[i].moved(lin, v)?,
                Some(0) => gamma = v,
                Some(1) => fr = v,
                Some(2) => ff = v,
                Some(_) => kp = Some(v),
            }
            let mut moved = Cglp::new(fr, ff, gamma, (!default_alpha).then_some(p.alpha()))?;
            if let Some(s) = p.shaping() {
                moved = moved.with_shaping(s.f_zero_hz, s.f_pole_hz)?;
            }
            let chain = moved.chain()?.then(&linear).then(&problem.plant);
            match kp {
                Some(k) => {
                    let resp = SampledResponse::new(&chain, an.grid())?;
                    sweep_kappa(&chain, &resp, k, req, an)
                }
                None => Ok(proposition1(&chain, req, an)?.sweep),
            }
        };
        out.extend(hint("cglp", &c.sweep, req, &knobs, &eval));
    }
    if let (Some(d), Some(request)) = (&report.reset, &problem.reset) {
        out.extend(reset_hints(
            problem,
            d,
            &request.spec,
            &linear_knobs,
            &roots,
        ));
    }
    out
}

/// The hints of a `[reset]` design that is not robust: the linear blocks' roots, the
/// section's numbers by their keys ([`crate::reset_config::ResetSpec::numbers`]:
/// `reset.gamma`, `reset.fr_hz`, `reset.pre[0].k`, …) and `reset.kp` when the
/// configuration gives it.
fn reset_hints(
    problem: &Problem,
    d: &ResetDesign,
    spec: &crate::reset_config::ResetSpec,
    linear_knobs: &[Knob],
    roots: &[RootKnob],
) -> Option<Hint> {
    let (req, an) = (&problem.requirements, &problem.analysis);
    let lin = &problem.linear;
    let n_roots = linear_knobs.len();
    let numbers = spec.numbers();
    let mut knobs = linear_knobs.to_vec();
    for (key, value) in &numbers {
        knobs.push(Knob {
            parameter: key.clone(),
            value: *value,
            unit: if key.ends_with("_hz") { "Hz" } else { "" },
            step: if key == "reset.gamma" {
                Step::Absolute {
                    step: resetshape::design::hint::GAMMA_STEP,
                    min: -1.0 + resetshape::design::hint::GAMMA_STEP,
                    max: 1.0,
                }
            } else {
                Step::Relative
            },
        });
    }
    let fixed_kp = (d.kp_from == KpFrom::Config).then_some(d.sweep.kp);
    if let Some(kp) = fixed_kp {
        knobs.push(Knob {
            parameter: "reset.kp".into(),
            value: kp,
            unit: "",
            step: Step::Relative,
        });
    }
    let eval = |i: usize, v: f64| -> Result<KappaSweep> {
        let (mut linear, mut moved, mut kp) = (lin.clone(), spec.clone(), fixed_kp);
        match i.checked_sub(n_roots) {
            None => linear = roots[i].moved(lin, v)?,
            Some(j) if j < numbers.len() => moved = spec.with_number(&numbers[j].0, v)?,
            Some(_) => kp = Some(v),
        }
        let controller = moved.request(&problem.base_dir)?.controller;
        let chain = controller.chain().then(&linear).then(&problem.plant);
        match kp {
            Some(k) => {
                let resp = SampledResponse::new(&chain, an.grid())?;
                sweep_kappa(&chain, &resp, k, req, an)
            }
            None => Ok(proposition1(&chain, req, an)?.sweep),
        }
    };
    hint("reset", &d.sweep, req, &knobs, &eval)
}

/// The tool's own CgLp for `problem`, tuned by the exact method with the paper's settings
/// (γm 0.3, ν 1/13, 𝒻M 7 kHz): shown in the report beside a fixed (configured) CgLp.
///
/// # Errors
/// The tuning's: no feasible CgLp exists (the error says which constraint), or a step of
/// its analysis failed. The describing-function summary and the stability verdicts that
/// cannot be computed are left out with their reason in `omitted`, as for the other designs.
pub fn tuned_for_comparison(
    problem: &Problem,
    report: &DesignReport,
    progress: &dyn Progress,
) -> Result<(Assessed<CglpDesign>, Vec<Omitted>)> {
    let settings = TuningSettings::new(
        PAPER_GAMMA_MIN,
        PAPER_NU,
        PAPER_FF_MAX_HZ,
        None,
        Method::Exact,
        Objective::FcNominal,
    )?;
    let l = &report.linear.sweep;
    let t = tune(
        &problem.linear_shape(),
        &problem.requirements,
        &problem.analysis,
        &settings,
        (l.fc_hz.nominal, l.fc_hz.worst),
        progress,
    )?;
    let mut omitted = Vec::new();
    let mut d = CglpDesign::from_tuned(t);
    d.sidf = match sidf_summary(&d.params, problem.analysis.grid(), d.sweep.fc_hz) {
        Ok(s) => Some(s),
        Err(e) => {
            omitted.push(Omitted::new("cglp_tuned_for_comparison.sidf", e));
            None
        }
    };
    match cglp_df_prediction(problem, &d, progress) {
        Ok(p) => d.df_prediction = Some(p),
        Err(e) => omitted.push(Omitted::new("cglp_tuned_for_comparison.df_prediction", e)),
    }
    let chain = d.params.chain()?.then(&problem.linear);
    let stability = match stability_on(
        problem,
        &problem.plant,
        &chain,
        d.sweep.kp,
        StabilityChecks::ALL,
    ) {
        Ok(s) => Some(s),
        Err(e) => {
            omitted.push(Omitted::new("cglp_tuned_for_comparison.stability", e));
            None
        }
    };
    Ok((
        Assessed {
            design: d,
            stability,
        },
        omitted,
    ))
}

/// [`tuned_for_comparison`] into `report`: the design, or its absence with the reason in
/// `report.omitted` (`cglp_tuned_for_comparison`).
pub fn attach_tuned_for_comparison(
    problem: &Problem,
    report: &mut DesignReport,
    progress: &dyn Progress,
) {
    match tuned_for_comparison(problem, report, progress) {
        Ok((d, mut omitted)) => {
            report.cglp_tuned_for_comparison = Some(d);
            report.omitted.append(&mut omitted);
        }
        Err(e) => {
            report.cglp_tuned_for_comparison = None;
            report
                .omitted
                .push(Omitted::new("cglp_tuned_for_comparison", e));
        }
    }
}

/// The describing functions' prediction error of the CgLp loop `c` on the problem's plant
/// ([`resetshape::closed_loop::df_prediction::df_prediction`]): at κ = 1 and κ̄,
/// [`DF_PREDICTION_POINTS`] log-spaced frequencies from the analysis grid's lower end to
/// fc(κ̄). The data the report plots.
///
/// # Errors
/// A loop that cannot be realised (a measured plant) or an empty band (fc(κ̄) below the
/// analysis grid's lower end).
pub fn cglp_df_prediction(
    problem: &Problem,
    c: &CglpDesign,
    progress: &dyn Progress,
) -> Result<DfPrediction> {
    let controller = c.params.chain()?.then(&problem.linear);
    let f_min = resetshape::lti::frequency::hz(problem.analysis.grid().omega()[0]);
    df_prediction(
        &controller,
        &problem.plant,
        c.sweep.kp,
        &[1.0, problem.requirements.kappa_max()],
        f_min,
        c.sweep.fc_hz.worst,
        DF_PREDICTION_POINTS,
        progress,
    )
}

/// [`cglp_df_prediction`] for the general reset loop `r`.
///
/// # Errors
/// As [`cglp_df_prediction`]; a delayed loop has no finite state for the exact orbit.
pub fn reset_df_prediction(
    problem: &Problem,
    r: &ResetDesign,
    progress: &dyn Progress,
) -> Result<DfPrediction> {
    let controller = r.controller_chain(&problem.linear);
    let delay = controller.delay_s() + problem.plant.delay_s();
    if delay > 0.0 {
        return Err(resetshape::Error::Model {
            block: "delay".into(),
            reason: format!(
                "the exact periodic orbit needs a finite state and the loop has a time delay \
                 of {delay} s (`delay_s`); the sampled simulation (`simulate --fs-hz`) shows \
                 the resets of the delayed loop"
            ),
        });
    }
    let f_min = resetshape::lti::frequency::hz(problem.analysis.grid().omega()[0]);
    df_prediction(
        &controller,
        &problem.plant,
        r.sweep.kp,
        &[1.0, problem.requirements.kappa_max()],
        f_min,
        r.sweep.fc_hz.worst,
        DF_PREDICTION_POINTS,
        progress,
    )
}

/// Points of the κ grid of the stability verdicts (H_β runs at 3 of them).
pub const STABILITY_KAPPA_POINTS: usize = 21;

/// The stability tests of [`Scope::Verdicts`]: base-linear stability, θ_N and σ₂ — not the
/// H_β LMI (three SDPs) nor the reset shift, which the page's list does not hold and which
/// [`Scope::Full`] (the page's report on request) computes.
pub const VERDICTS_CHECKS: StabilityChecks = StabilityChecks {
    lmi: false,
    reset_shift: false,
};

/// The stability verdicts [`Scope::Verdicts`] adds to a report of [`Scope::Loops`]:
/// `design_with(p, Verdicts)` is `design_with(p, Loops)` then `assess(p, &mut report)`
/// (the designer runs the two halves beside its time responses).
///
/// # Errors
/// As [`design`]; a verdict that cannot be computed is left out (named in `omitted`).
pub fn assess(problem: &Problem, report: &mut DesignReport) -> Result<()> {
    attach_stability(problem, report, VERDICTS_CHECKS)
}

/// Fills `stability` of every designed loop: base-linear poles (or Nyquist for FRF
/// plants), the H_β LMI, the frequency-domain H_β (θ_N) test, σ₂ and the reset-timing
/// shift ([`resetshape::stability::summary::stability_summary`]) over 21 κ values and
/// 800 frequencies from the analysis grid's lower end to its upper end. A test that cannot
/// run leaves `stability` empty, with the reason in `omitted`, rather than failing the
/// design.
fn attach_stability(
    problem: &Problem,
    report: &mut DesignReport,
    checks: StabilityChecks,
) -> Result<()> {
    use rayon::prelude::*;
    let lin = &problem.linear;
    // The loops in a fixed order: linear, non-robust linear, CgLp, CgLp (paper's method).
    let mut loops: Vec<(&str, Chain, f64)> = vec![("linear", lin.clone(), report.linear.sweep.kp)];
    if let Some(nr) = &report.nonrobust_linear {
        loops.push(("nonrobust_linear", lin.clone(), nr.kp));
    }
    for (name, c) in [
        ("cglp", &report.cglp),
        ("cglp_paper_method", &report.cglp_paper_method),
    ] {
        if let Some(c) = c {
            loops.push((name, c.params.chain()?.then(lin), c.sweep.kp));
        }
    }
    if let Some(r) = &report.reset {
        loops.push(("reset", r.controller_chain(lin), r.sweep.kp));
    }
    let results = loops
        .par_iter()
        .map(|(_, chain, kp)| stability_on(problem, &problem.plant, chain, *kp, checks))
        .collect::<Vec<_>>();
    let mut verdicts = Vec::with_capacity(results.len());
    for ((name, ..), result) in loops.iter().zip(results) {
        match result {
            Ok(v) => verdicts.push(Some(v)),
            Err(e) => {
                let what = format!("{name}.stability");
                report.omitted.push(Omitted::new(&what, e));
                verdicts.push(None);
            }
        }
    }
    let mut verdicts = verdicts.into_iter();
    report.linear.stability = verdicts.next().flatten();
    if let Some(nr) = report.nonrobust_linear.as_mut() {
        nr.stability = verdicts.next().flatten();
    }
    for c in [report.cglp.as_mut(), report.cglp_paper_method.as_mut()]
        .into_iter()
        .flatten()
    {
        c.stability = verdicts.next().flatten();
    }
    if let Some(r) = report.reset.as_mut() {
        r.stability = verdicts.next().flatten();
    }
    attach_set_stability(problem, report, checks);
    Ok(())
}

/// The stability verdicts of the set's loops on every member ([`SetMethods`]): the robust
/// linear loop at the set's KP and the CgLp at the set's CgLp KP, each on the member's
/// fitted model over κ ∈ [1, κ̄]. A verdict that cannot be computed is left out (named in
/// `omitted`).
fn attach_set_stability(problem: &Problem, report: &mut DesignReport, checks: StabilityChecks) {
    use rayon::prelude::*;
    let (Some(set), Some(methods)) = (&report.frf_set, report.frf_set_methods.as_mut()) else {
        return;
    };
    let lin = &problem.linear;
    let cglp = match (&report.cglp, &methods.cglp) {
        (Some(c), Some(s)) => c.params.chain().ok().map(|ch| (ch.then(lin), s.kp)),
        _ => None,
    };
    // (member, loop name, controller, KP)
    let mut jobs: Vec<(usize, &str, Chain, f64)> = Vec::new();
    for i in 0..problem.plant_set.len() {
        jobs.push((i, "linear", lin.clone(), set.kp));
        if let Some((ch, kp)) = &cglp {
            jobs.push((i, "cglp", ch.clone(), *kp));
        }
    }
    let results = jobs
        .par_iter()
        .map(|(i, _, ch, kp)| stability_on(problem, &problem.plant_set[*i].1, ch, *kp, checks))
        .collect::<Vec<_>>();
    for ((i, name, ..), r) in jobs.iter().zip(results) {
        let m = &mut methods.members[*i];
        match r {
            Ok(v) if *name == "linear" => m.linear_stability = Some(v),
            Ok(v) => m.cglp_stability = Some(v),
            Err(e) => report.omitted.push(Omitted::new(
                &format!("frf_set_methods.members[{i}].{name}_stability"),
                e,
            )),
        }
    }
    let verdicts: Vec<Option<bool>> = methods
        .members
        .iter()
        .map(|m| m.certified(cglp.is_some()))
        .collect();
    if verdicts.iter().all(Option::is_some) {
        methods.certified_for_every_member = Some(verdicts.iter().all(|v| *v == Some(true)));
        methods.first_uncertified_member = verdicts.iter().position(|v| *v == Some(false));
    }
}

/// Stability verdicts (the tests of `checks`) of `controller` with gain `kp` on `plant`
/// (the problem's, or a member of a set) over [`STABILITY_KAPPA_POINTS`] κ values and 800
/// frequencies spanning the analysis grid.
fn stability_on(
    problem: &Problem,
    plant: &Chain,
    controller: &Chain,
    kp: f64,
    checks: StabilityChecks,
) -> Result<StabilitySummary> {
    let w = &problem.analysis.grid().omega();
    let grid = resetshape::lti::frequency::FrequencyGrid::log_hz(
        resetshape::lti::frequency::hz(w[0]),
        resetshape::lti::frequency::hz(w[w.len() - 1]),
        800,
    )?;
    let kmax = problem.requirements.kappa_max();
    let n = STABILITY_KAPPA_POINTS;
    let kappas: Vec<f64> = (0..n)
        .map(|i| 1.0 + (kmax - 1.0) * i as f64 / (n - 1) as f64)
        .collect();
    resetshape::stability::summary::stability_summary_with(
        plant, controller, kp, &kappas, &grid, checks,
    )
}
