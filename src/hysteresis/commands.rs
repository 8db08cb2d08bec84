//! Library side of the `hysteresis fit` and `hysteresis gain` commands (docs/method.md §8): fit a
//! model family to measured loops and save it, and tabulate a saved model's equivalent
//! gain over amplitudes. Both return the JSON report the CLI prints.
//!
//! # Saved model format
//! A [`FittedModel`] is JSON tagged with its family:
//! ```text
//! {"family": "prandtl_ishlinskii", "parameters": { thresholds, weights, ... }}
//! {"family": "bouc_wen",           "parameters": { linear_gain, hysteretic_gain, ... }}
//! ```
//! `parameters` is exactly [`PiParameters`](super::prandtl_ishlinskii::PiParameters) or
//! [`BoucWenParameters`](super::bouc_wen::BoucWenParameters), validated on load.

use std::path::Path;

use serde::{Deserialize, Serialize};
use serde_json::{json, Value};

use super::actuator::InverseCompensator;
use super::bouc_wen::BoucWenModel;
use super::equivalent_gain::{equivalent_gain, Compensation};
use super::identification::{fit_bouc_wen, fit_pi, BoucWenFitOptions, FitReport, PiFitOptions};
use super::loops::{load_loops, MeasuredLoop};
use super::prandtl_ishlinskii::PiModel;
use super::slopes::{model_slope_bounds, sampled_slope_bounds, SlopeBounds};
use super::Hysteresis;
use crate::error::{invalid, Error, Result};
use crate::output::OutputSet;

/// Which model family to fit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ModelKind {
    /// Prandtl–Ishlinskii ([`fit_pi`], default options): invertible, so it can compensate.
    Pi,
    /// Bouc–Wen ([`fit_bouc_wen`], default options).
    BoucWen,
}

impl ModelKind {
    /// The family name used in reports and the saved JSON (`prandtl_ishlinskii`, `bouc_wen`).
    pub fn family(self) -> &'static str {
        match self {
            ModelKind::Pi => "prandtl_ishlinskii",
            ModelKind::BoucWen => "bouc_wen",
        }
    }
}

/// A saved hysteresis model of either family (module doc for the JSON).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "family", content = "parameters", rename_all = "snake_case")]
pub enum FittedModel {
    #[serde(rename = "prandtl_ishlinskii")]
    Pi(PiModel),
    BoucWen(BoucWenModel),
}

impl FittedModel {
    /// The model family.
    pub fn kind(&self) -> ModelKind {
        match self {
            FittedModel::Pi(_) => ModelKind::Pi,
            FittedModel::BoucWen(_) => ModelKind::BoucWen,
        }
    }

    /// The operator, for simulation and equivalent gain.
    pub fn operator_mut(&mut self) -> &mut dyn Hysteresis {
        match self {
            FittedModel::Pi(m) => m,
            FittedModel::BoucWen(m) => m,
        }
    }

    /// Reads a saved model (or a bare parameter object of either family, as the generating
    /// models `data/*_true.json` are saved). Errors: [`Error::Io`] if unreadable, [`Error::Data`] if the JSON
    /// is malformed, has an unknown `family` or invalid parameters.
    pub fn load(path: &Path) -> Result<FittedModel> {
        let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
            path: path.display().to_string(),
            source,
        })?;
        serde_json::from_str(&text)
            .or_else(|e| {
                // A bare parameter object (as the generating models in data/ are saved).
                serde_json::from_str::<PiModel>(&text)
                    .map(FittedModel::Pi)
                    .or_else(|_| {
                        serde_json::from_str::<BoucWenModel>(&text).map(FittedModel::BoucWen)
                    })
                    .map_err(|_| e)
            })
            .map_err(|e| Error::Data {
                path: path.display().to_string(),
                reason: format!(
                    "not a hysteresis model (expected {{\"family\": \"prandtl_ishlinskii\" | \
                     \"bouc_wen\", \"parameters\": {{...}}}}, or the bare parameters of \
                     either family): {e}"
                ),
            })
    }
}

/// Options of both fitting routines (only the one of the chosen family is used).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FitSettings {
    pub pi: PiFitOptions,
    pub bouc_wen: BoucWenFitOptions,
}

/// Fits `kind` to `loops` with the default options of its fitting routine.
pub fn fit_model(loops: &[MeasuredLoop], kind: ModelKind) -> Result<(FittedModel, FitReport)> {
    fit_model_with(loops, kind, &FitSettings::default())
}

/// Fits `kind` to `loops` with `settings`.
pub fn fit_model_with(
    loops: &[MeasuredLoop],
    kind: ModelKind,
    settings: &FitSettings,
) -> Result<(FittedModel, FitReport)> {
    Ok(match kind {
        ModelKind::Pi => {
            let (m, r) = fit_pi(loops, &settings.pi)?;
            (FittedModel::Pi(m), r)
        }
        ModelKind::BoucWen => {
            let (m, r) = fit_bouc_wen(loops, &settings.bouc_wen)?;
            (FittedModel::BoucWen(m), r)
        }
    })
}

/// `hysteresis fit`: fits `model` to the loops in `loops_csv` (format:
/// [`loops`](super::loops)) and, if `out_model` is given, saves the fitted model there
/// ([`FittedModel`] JSON, written atomically: a failed run leaves an existing file intact).
///
/// Returns `{"model", "parameters", "rms_error_um", "max_error_um", "loops": [{range,
/// samples, peak_to_peak_um, rms_error_um, max_error_um, rms_error_pct, max_error_pct}],
/// "out_model"}` (errors are model − measured, µm; see [`FitReport`]).
pub fn fit_command(loops_csv: &Path, model: ModelKind, out_model: Option<&Path>) -> Result<Value> {
    fit_command_with(loops_csv, model, &FitSettings::default(), out_model)
}

/// [`fit_command`] with fitting options, e.g. more PI thresholds: a compensator needs
/// plays as fine as the smallest motions it must linearise (with the default 20 plays on
/// the synthetic data, the CgLp overshoots 20 % at 0.5 V travel; with 80, 10 %).
pub fn fit_command_with(
    loops_csv: &Path,
    model: ModelKind,
    settings: &FitSettings,
    out_model: Option<&Path>,
) -> Result<Value> {
    let mut set = OutputSet::new();
    let v = fit_command_into(loops_csv, model, settings, out_model, &mut set)?;
    set.commit()?;
    Ok(v)
}

/// [`fit_command_with`], the model file staged in the output set `set` (written with the
/// run's other outputs when the caller commits it); `loops_csv` is declared its input.
///
/// # Errors
/// As [`fit_command_with`].
pub fn fit_command_into(
    loops_csv: &Path,
    model: ModelKind,
    settings: &FitSettings,
    out_model: Option<&Path>,
    set: &mut OutputSet,
) -> Result<Value> {
    set.input(loops_csv);
    let loops = load_loops(loops_csv)?;
    let (fitted, report) = fit_model_with(&loops, model, settings)?;
    if let Some(path) = out_model {
        let text = serde_json::to_string_pretty(&fitted)
            .map_err(|e| Error::Numerics(format!("cannot serialise the fitted model: {e}")))?;
        set.file("--out", path, (text + "\n").as_bytes())?;
    }
    let mut v = serde_json::to_value(&report)
        .map_err(|e| Error::Numerics(format!("cannot serialise the fit report: {e}")))?;
    if let Some(p) = out_model {
        v["out_model"] = json!(p.display().to_string());
    }
    Ok(v)
}

/// `hysteresis gain`: equivalent (first-harmonic) gain of the saved model in `model_json`
/// for `u = offset_v + A sin θ`, each `A` in `amplitudes_v` (V, finite, > 0, at least one).
/// With `compensated`, the model's own PI inverse stands in front
/// ([`Compensation::InversePi`]): the gain an ideal inverse-model compensator leaves, which
/// is constant (κ̄ = 1 up to numerics) — a check of the inverse. Compensation needs a
/// Prandtl–Ishlinskii model (Bouc–Wen has no analytic inverse).
///
/// Returns `{"model", "amplitudes_v", "gain_um_per_v", "phase_lag_deg", "kappa_max",
/// "compensated", "nominal_gain_um_per_v", "slope_min_um_per_v", "slope_max_um_per_v",
/// "kappa_max_slope"}` (gain in the model's output unit per V; `kappa_max` = max/min
/// gain, see [`EquivalentGain`](super::EquivalentGain); the slopes are the least and
/// largest `dy/du` along the loop of each amplitude and `kappa_max_slope` = largest slope
/// / least slope over all amplitudes, see [`super::slopes`]; with `compensated` they are
/// those of the chain, by difference quotients).
pub fn gain_command(
    model_json: &Path,
    amplitudes_v: &[f64],
    offset_v: f64,
    compensated: bool,
) -> Result<Value> {
    check_amplitudes(amplitudes_v)?;
    crate::limits::amplitude("offset_v", offset_v)?;
    let mut model = FittedModel::load(model_json)?;
    let family = model.kind().family();
    let g = match (&mut model, compensated) {
        (m, false) => {
            equivalent_gain(m.operator_mut(), amplitudes_v, offset_v, Compensation::None)?
        }
        (FittedModel::Pi(m), true) => {
            let comp = m.clone();
            equivalent_gain(m, amplitudes_v, offset_v, Compensation::InversePi(&comp))?
        }
        (FittedModel::BoucWen(_), true) => {
            return Err(invalid(
                "compensated",
                "needs a prandtl_ishlinskii model: bouc_wen has no analytic inverse",
            ))
        }
    };
    let slopes = match (&mut model, g.nominal_gain_um_per_v) {
        (FittedModel::Pi(m), Some(g_n)) if compensated => {
            let mut chain = Compensated {
                compensator: InverseCompensator::new(m, g_n)?,
                stage: m.clone(),
            };
            let pairs: Vec<(f64, f64)> = amplitudes_v
                .iter()
                .map(|&a| sampled_slope_bounds(&mut chain, a, offset_v))
                .collect::<Result<_>>()?;
            SlopeBounds::from_pairs(amplitudes_v, &pairs)?
        }
        (m, _) => model_slope_bounds(m, amplitudes_v, offset_v)?,
    };
    let mut v = serde_json::to_value(&g)
        .map_err(|e| Error::Numerics(format!("cannot serialise the gain report: {e}")))?;
    v["model"] = json!(family);
    v["slope_min_um_per_v"] = json!(slopes.slope_min_um_per_v);
    v["slope_max_um_per_v"] = json!(slopes.slope_max_um_per_v);
    v["kappa_max_slope"] = json!(slopes.kappa_max_slope);
    Ok(v)
}

/// A PI model behind its own inverse compensator (the chain `hysteresis gain
/// --compensated` tabulates).
struct Compensated {
    compensator: InverseCompensator,
    stage: PiModel,
}

impl Hysteresis for Compensated {
    fn step(&mut self, u: f64) -> f64 {
        let v = self.compensator.step(u);
        self.stage.step(v)
    }
    fn reset(&mut self) {
        self.compensator.reset();
        self.stage.reset();
    }
}

/// Amplitudes: non-empty, each finite and > 0; errors name `amplitudes_v[i]`.
pub(crate) fn check_amplitudes(amplitudes_v: &[f64]) -> Result<()> {
    if amplitudes_v.is_empty() {
        return Err(invalid("amplitudes_v", "needs at least one amplitude"));
    }
    crate::limits::count(
        "amplitudes_v",
        amplitudes_v.len(),
        1,
        crate::limits::MAX_AMPLITUDE_LIST,
    )?;
    for (i, &a) in amplitudes_v.iter().enumerate() {
        crate::limits::nonzero_amplitude(
            &format!("amplitudes_v[{i}]"),
            crate::error::positive(&format!("amplitudes_v[{i}]"), a)?,
        )?;
    }
    Ok(())
}
