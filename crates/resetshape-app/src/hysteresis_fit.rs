//! The `hysteresis fit` and `hysteresis gain` jobs (docs/method.md §8): fit a model family
//! to measured loops and save it, and tabulate a saved model's equivalent gain over
//! amplitudes. Both return the JSON report the CLI prints.

use std::path::Path;

use serde_json::{json, Value};

pub use crate::files::load_model;
use crate::output::OutputSet;
use resetshape::error::{invalid, Error, Result};
use resetshape::hysteresis::equivalent_gain::{equivalent_gain, Compensation};
use resetshape::hysteresis::model::{check_amplitudes, CompensatedPi};
use resetshape::hysteresis::slopes::{model_slope_bounds, sampled_slope_bounds, SlopeBounds};
use resetshape::hysteresis::{fit_model_with, FitSettings, FittedModel, ModelKind};

/// `hysteresis fit`: fits `model` to the loops in `loops_csv` (format:
/// [`loops`](super::loops)) and, if `out_model` is given, saves the fitted model there
/// ([`FittedModel`] JSON, written atomically: a failed run leaves an existing file intact).
///
/// Returns `{"model", "parameters", "rms_error_um", "max_error_um", "loops": [{range,
/// samples, peak_to_peak_um, rms_error_um, max_error_um, rms_error_pct, max_error_pct}],
/// "play_grid" (PI only: {plays, threshold_spacing_v, max_threshold_v, resolution_v,
/// smallest_loop_amplitude_v, chosen, reason}), "warnings": [..], "out_model"}` (errors are
/// model − measured, µm; see [`FitReport`](resetshape::hysteresis::FitReport)).
pub fn fit_command(loops_csv: &Path, model: ModelKind, out_model: Option<&Path>) -> Result<Value> {
    fit_command_with(loops_csv, model, &FitSettings::default(), out_model)
}

/// [`fit_command`] with fitting options, e.g. an explicit number of PI plays: a
/// compensator needs plays as fine as the smallest motions it must linearise (with 20
/// plays on the synthetic data, the CgLp overshoots 20 % at 0.5 V travel; with 80, the
/// automatic choice there, 10 %).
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
    let loops = crate::files::load_loops(loops_csv)?;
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
/// "kappa_max_slope", "resolution_v" (PI only), "warnings"}` (gain in the model's output unit per V; `kappa_max` = max/min
/// gain, see [`EquivalentGain`](super::EquivalentGain); the slopes are the least and
/// largest `dy/du` along the loop of each amplitude and `kappa_max_slope` = largest slope
/// / least slope over all amplitudes, see [`super::slopes`]; with `compensated` they are
/// those of the chain, by difference quotients). `warnings` (never null) names the
/// amplitudes below a PI model's resolution ([`PiModel::resolution_v`](resetshape::hysteresis::PiModel::resolution_v)), where its slopes
/// and gains are not resolved.
pub fn gain_command(
    model_json: &Path,
    amplitudes_v: &[f64],
    offset_v: f64,
    compensated: bool,
) -> Result<Value> {
    check_amplitudes(amplitudes_v)?;
    if offset_v.is_nan() || offset_v.abs() > resetshape::limits::MAX_TRAVEL_V {
        return Err(invalid(
            "offset_v",
            format!(
                "must be an input offset within ±{:e} V, got {}",
                resetshape::limits::MAX_TRAVEL_V,
                resetshape::error::short(offset_v)
            ),
        ));
    }
    let mut model = load_model(model_json)?;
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
    let in_file = |e: Error| e.within(&model_json.display().to_string());
    let slopes = match (&mut model, g.nominal_gain_um_per_v) {
        (FittedModel::Pi(m), Some(g_n)) if compensated => {
            let mut chain = CompensatedPi::new(m, g_n)?;
            let pairs: Vec<(f64, f64)> = amplitudes_v
                .iter()
                .map(|&a| sampled_slope_bounds(&mut chain, a, offset_v))
                .collect::<Result<_>>()?;
            SlopeBounds::from_pairs(amplitudes_v, &pairs).map_err(in_file)?
        }
        (m, _) => model_slope_bounds(m, amplitudes_v, offset_v).map_err(in_file)?,
    };
    let mut v = serde_json::to_value(&g)
        .map_err(|e| Error::Numerics(format!("cannot serialise the gain report: {e}")))?;
    v["model"] = json!(family);
    v["slope_min_um_per_v"] = json!(slopes.slope_min_um_per_v);
    v["slope_max_um_per_v"] = json!(slopes.slope_max_um_per_v);
    v["kappa_max_slope"] = json!(slopes.kappa_max_slope);
    let mut warnings = Vec::new();
    if let FittedModel::Pi(m) = &model {
        v["resolution_v"] = json!(m.resolution_v());
        warnings.extend(m.resolution_warning(amplitudes_v, "amplitudes"));
    }
    v["warnings"] = json!(warnings);
    Ok(v)
}

/// Prints to standard error what a fit or gain report `v` tells the user beside its JSON:
/// a PI fit's threshold grid (`play_grid`) and every entry of `warnings`.
pub fn print_notes(v: &Value) {
    if let Some(g) = v.get("play_grid") {
        eprintln!(
            "PI fit: {} plays, thresholds {:.4} V apart up to {:.4} V, resolving amplitudes from \
             {:.4} V ({})",
            g["plays"],
            g["threshold_spacing_v"].as_f64().unwrap_or(0.0),
            g["max_threshold_v"].as_f64().unwrap_or(0.0),
            g["resolution_v"].as_f64().unwrap_or(0.0),
            g["reason"].as_str().unwrap_or("")
        );
    }
    for w in v["warnings"].as_array().into_iter().flatten() {
        eprintln!("warning: {}", w.as_str().unwrap_or(""));
    }
}
