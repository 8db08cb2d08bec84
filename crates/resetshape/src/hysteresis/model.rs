//! A fitted hysteresis model of either family (docs/method.md §8): the saved model, fitting
//! a family to measured loops, and a PI model behind its own inverse.
//!
//! # Saved model format
//! A [`FittedModel`] is JSON tagged with its family:
//! ```text
//! {"family": "prandtl_ishlinskii", "parameters": { thresholds, weights, ... }}
//! {"family": "bouc_wen",           "parameters": { linear_gain, hysteretic_gain, ... }}
//! ```
//! `parameters` is exactly [`PiParameters`](super::prandtl_ishlinskii::PiParameters) or
//! [`BoucWenParameters`](super::bouc_wen::BoucWenParameters), validated on load.

use serde::{Deserialize, Serialize};

use super::bouc_wen::BoucWenModel;
use super::identification::{fit_bouc_wen, fit_pi, BoucWenFitOptions, FitReport, PiFitOptions};
use super::inverse::InverseCompensator;
use super::loops::MeasuredLoop;
use super::operator::Hysteresis;
use super::prandtl_ishlinskii::PiModel;
use crate::error::{invalid, Error, Result};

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

    /// Parses a saved model (or a bare parameter object of either family, as the generating
    /// models `data/*_true.json` are saved); `source` names the text in errors (its file).
    /// Errors: [`Error::Data`] if the JSON is malformed, has an unknown `family` or invalid
    /// parameters.
    pub fn from_json(text: &str, source: &str) -> Result<FittedModel> {
        let data_err = |reason: String| Error::Data {
            path: source.to_string(),
            reason,
        };
        let expected = "expected {\"family\": \"prandtl_ishlinskii\" | \"bouc_wen\", \
                        \"parameters\": {...}}, or the bare parameters of either family";
        let value: serde_json::Value = serde_json::from_str(text)
            .map_err(|e| data_err(format!("not a hysteresis model ({expected}): {e}")))?;
        let Some(object) = value.as_object() else {
            return Err(data_err(format!("not a hysteresis model ({expected})")));
        };
        // The wrapped form: only `family` and `parameters`, like a configuration's tables.
        if object.contains_key("family") {
            if let Some(k) = object
                .keys()
                .find(|k| !["family", "parameters"].contains(&k.as_str()))
            {
                return Err(data_err(format!(
                    "unknown key `{}` beside `family` and `parameters`",
                    crate::data_text::clip(k)
                )));
            }
            let family = object["family"].as_str().unwrap_or("").to_string();
            // serde fills a struct from a list too (its fields in order): only an object
            // names each parameter.
            if let Some(p) = object.get("parameters").filter(|p| !p.is_object()) {
                return Err(data_err(format!(
                    "{family} model: `parameters` must be an object {{\"key\": value, …}}, got {}",
                    match p {
                        serde_json::Value::Array(_) => "a list",
                        serde_json::Value::Null => "null",
                        _ => "a single value",
                    }
                )));
            }
            return keyed::<FittedModel>(value)
                .map_err(|e| data_err(format!("{family} model: {e}")));
        }
        // The bare parameters of one family, told apart by a key only it has; its own
        // error names the key at fault.
        if object.contains_key("thresholds") {
            keyed::<PiModel>(value)
                .map(FittedModel::Pi)
                .map_err(|e| data_err(format!("prandtl_ishlinskii parameters: {e}")))
        } else if object.contains_key("hysteretic_gain") || object.contains_key("beta") {
            keyed::<BoucWenModel>(value)
                .map(FittedModel::BoucWen)
                .map_err(|e| data_err(format!("bouc_wen parameters: {e}")))
        } else {
            Err(data_err(format!("not a hysteresis model ({expected})")))
        }
    }
}

/// `value` read as a `T`; an error names the key at fault (`thresholds[23]: invalid type`).
fn keyed<T: serde::de::DeserializeOwned>(
    value: serde_json::Value,
) -> std::result::Result<T, String> {
    serde_path_to_error::deserialize(value).map_err(|e| {
        let path = e.path().to_string();
        if path == "." || path.is_empty() {
            e.inner().to_string()
        } else {
            format!("`{path}`: {}", e.inner())
        }
    })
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

/// A PI model behind its own inverse compensator (the chain `hysteresis gain
/// --compensated` tabulates).
pub struct CompensatedPi {
    compensator: InverseCompensator,
    stage: PiModel,
}

impl CompensatedPi {
    /// `stage` behind the inverse of itself, scaled to the nominal gain `nominal_gain`.
    pub fn new(stage: &PiModel, nominal_gain: f64) -> Result<Self> {
        Ok(Self {
            compensator: InverseCompensator::new(stage, nominal_gain)?,
            stage: stage.clone(),
        })
    }
}

impl Hysteresis for CompensatedPi {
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
pub fn check_amplitudes(amplitudes_v: &[f64]) -> Result<()> {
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
