//! The gain-uncertainty interval `κ ∈ [1, κ̄]` of docs/method.md §1 read off hysteresis loops
//! (docs/method.md §8, paper Section 2.1): fit a model, take its equivalent gain over the travel
//! ranges, normalise by the smallest.
//!
//! # Normalisation
//! `κ(range) = g(range) / min_ranges g`, so `κ ∈ [1, κ̄]` with `κ̄ = max g / min g`: κ = 1
//! is the *smallest* equivalent gain (for a piezo, the smallest travel range). The design's
//! nominal plant `P(s)` (κ = 1) must therefore carry that smallest gain: for the piezo
//! plant, `Ke·Km = nominal_gain_um_per_v` (µm per amplifier volt). [`KappaFromHysteresis`]
//! returns `nominal_gain_um_per_v` so a caller can check it against the plant.

use num_complex::Complex64;
use serde::Serialize;

use super::equivalent_gain::{equivalent_gain, first_harmonic, Compensation};
use super::identification::{fit_pi, FitReport, PiFitOptions};
use super::inverse::InverseCompensator;
use super::loops::MeasuredLoop;
use super::model::{check_amplitudes, fit_model_with, FitSettings, FittedModel, ModelKind};
use super::operator::Hysteresis;
use super::prandtl_ishlinskii::PiModel;
use crate::error::{finite, invalid, Error, Result};

/// Result of [`kappa_from_loops`]. Per-range vectors are in the order of `ranges_v`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct KappaFromHysteresis {
    /// Family of the fitted model (`prandtl_ishlinskii`, `bouc_wen`).
    pub model: String,
    pub compensated: bool,
    /// How the gains were obtained (see [`kappa_from_hysteresis`]).
    pub method: String,
    /// Travel ranges, peak-to-peak input (V).
    pub ranges_v: Vec<f64>,
    /// Sine amplitudes `range/2` at the stage input (V).
    pub amplitudes_v: Vec<f64>,
    /// Compensated only: the command amplitudes (V) at the compensator input that move the
    /// stage input over each range, `φ̂(range/2)/g_n` (`φ̂`: the PI fit's initial loading
    /// curve, which gives the half peak-to-peak of its periodic loops — Masing's rule).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub command_amplitudes_v: Option<Vec<f64>>,
    /// Equivalent (first-harmonic) gain per range (µm/V).
    pub gains_um_per_v: Vec<f64>,
    /// `gain / min gain` per range, in `[1, kappa_max]`.
    pub kappas: Vec<f64>,
    /// `κ̄ = max gain / min gain`.
    pub kappa_max: f64,
    /// The smallest gain, which κ = 1 stands for (µm/V; module doc).
    pub nominal_gain_um_per_v: f64,
    /// Uncompensated PI only: the fitted model's gain for small motions (amplitude 10⁻³ of
    /// the smallest half-range) over `nominal_gain_um_per_v`. Below 1 (a PI model's
    /// small-signal gain is its linear weight) it warns that settling around a set-point
    /// runs below the interval's κ = 1. Absent from the JSON otherwise (compensated or
    /// Bouc–Wen).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub small_signal_kappa: Option<f64>,
    /// Quality of the fit(s) used.
    pub fit: FitReport,
    /// The fitted model of the configured family (the one `fit` reports on), for a report
    /// that shows it against the loops without fitting again.
    #[serde(skip)]
    pub fitted: FittedModel,
    /// The loops the interval was measured on.
    #[serde(skip)]
    pub loops: Vec<MeasuredLoop>,
}

/// κ interval from measured loops `loops` over the travel ranges `ranges_v` (V,
/// peak-to-peak, as a config gives them: at least two, finite, > 0, none larger than the
/// largest input span in the data — beyond it the fitted model would extrapolate), with
/// sine inputs `offset_v + (range/2) sin θ` (`offset_v` finite; immaterial for a PI model,
/// whose periodic first harmonic does not depend on it).
///
/// - `compensated = false`: fit `model`, κ from its equivalent gain
///   ([`equivalent_gain`], no compensation).
/// - `compensated = true`, `model = Pi`: what a PI inverse compensator fitted to these
///   loops leaves on the *measured* stage. With `Ĥ` the fit and `H` the stage, the chain
///   `H∘Ĥ⁻¹` has gain `g_n·|N_H|/|N_Ĥ|` to first order in the model error; the ratio
///   `|N_H|/|N_Ĥ|` is measured on each range's loop (first harmonic of the measured and of
///   the modelled output over the loop's whole periods after the initial loading), and
///   `g_n` is Ĥ's gain at the smallest range. The gains are per range of the *stage
///   input* (the same motion as uncompensated); `command_amplitudes_v` gives the
///   compensator-input amplitudes that produce them. Needs a loop per range (input span within
///   2 %) with at least one full period after the first maximum; otherwise an error.
/// - `compensated = true`, `model = BoucWen`: model against model — the Bouc–Wen fit
///   stands for the stage, a PI fit's inverse compensates it
///   ([`Compensation::InversePi`]), driven at the command amplitudes that move the stage
///   input over each range (as above); `fit` then reports the Bouc–Wen fit.
pub fn kappa_from_loops(
    loops: &[MeasuredLoop],
    ranges_v: &[f64],
    offset_v: f64,
    compensated: bool,
    model: ModelKind,
) -> Result<KappaFromHysteresis> {
    if ranges_v.len() < 2 {
        return Err(invalid(
            "ranges_v",
            format!(
                "needs at least two travel ranges to give a gain variation, got {}",
                ranges_v.len()
            ),
        ));
    }
    crate::limits::count(
        "ranges_v",
        ranges_v.len(),
        2,
        crate::limits::MAX_AMPLITUDE_LIST,
    )?;
    for (i, &r) in ranges_v.iter().enumerate() {
        crate::limits::nonzero_amplitude(
            &format!("ranges_v[{i}]"),
            crate::error::positive(&format!("ranges_v[{i}]"), r)?,
        )?;
    }
    finite("offset_v", offset_v)?;
    let max_span = loops
        .iter()
        .map(|l| l.input_span_v())
        .fold(0.0_f64, f64::max);
    for (i, &r) in ranges_v.iter().enumerate() {
        if r > max_span * 1.001 {
            return Err(invalid(
                format!("ranges_v[{i}]"),
                format!(
                    "{r} V is larger than the largest input span in the loops ({max_span:.4} V); \
                     the data cannot support it"
                ),
            ));
        }
    }
    let amplitudes: Vec<f64> = ranges_v.iter().map(|r| r / 2.0).collect();

    let a_min = amplitudes.iter().cloned().fold(f64::INFINITY, f64::min);
    // the PI fit resolves the smallest half range asked about as well as the data's loops
    let pi_options = PiFitOptions {
        resolve_amplitude_v: Some(a_min),
        ..PiFitOptions::default()
    };
    let settings = FitSettings {
        pi: pi_options.clone(),
        ..FitSettings::default()
    };
    let mut small_signal_gain = None;
    let mut command_amplitudes = None;
    let (gains, fit, method, fitted) = match (compensated, model) {
        (false, _) => {
            let (mut fitted, fit) = fit_model_with(loops, model, &settings)?;
            let g = equivalent_gain(
                fitted.operator_mut(),
                &amplitudes,
                offset_v,
                Compensation::None,
            )?;
            if let FittedModel::Pi(pi) = &mut fitted {
                let small = equivalent_gain(pi, &[1e-3 * a_min], offset_v, Compensation::None)?;
                small_signal_gain = Some(small.gain_um_per_v[0]);
            }
            (
                g.gain_um_per_v,
                fit,
                "equivalent gain of the fitted model",
                fitted,
            )
        }
        (true, ModelKind::Pi) => {
            let (pi, fit) = fit_pi(loops, &pi_options)?;
            let mut own = pi.clone();
            own.reset();
            let g_n = first_harmonic(&mut |u| own.step(u), a_min, offset_v)?.norm();
            let mut gains = Vec::with_capacity(ranges_v.len());
            for (i, &r) in ranges_v.iter().enumerate() {
                let l = loops
                    .iter()
                    .find(|l| (l.input_span_v() - r).abs() <= 0.02 * r)
                    .ok_or_else(|| {
                        invalid(
                            format!("ranges_v[{i}]"),
                            format!(
                                "no measured loop spans {r} V (within 2 %); the compensated κ \
                                 is measured on the loop of each range (loops span: {})",
                                loops
                                    .iter()
                                    .map(|l| format!("{}: {:.3} V", l.range, l.input_span_v()))
                                    .collect::<Vec<_>>()
                                    .join(", ")
                            ),
                        )
                    })?;
                let mut m = pi.clone();
                let y_model = m.simulate(&l.u_v);
                let measured = loop_first_harmonic(l, &l.y_um)?;
                let modelled = loop_first_harmonic(l, &y_model)?;
                gains.push(g_n * measured.norm() / modelled.norm());
            }
            command_amplitudes = Some(
                amplitudes
                    .iter()
                    .map(|&a| loading_curve(&pi, a) / g_n)
                    .collect(),
            );
            (
                gains,
                fit,
                "PI inverse on the measured loops: g_n * |N_measured| / |N_model| per range",
                FittedModel::Pi(pi),
            )
        }
        (true, ModelKind::BoucWen) => {
            let (pi, _) = fit_pi(loops, &pi_options)?;
            let (fitted, fit) = fit_model_with(loops, ModelKind::BoucWen, &settings)?;
            let FittedModel::BoucWen(mut bw) = fitted.clone() else {
                unreachable!("fit_model(BoucWen) returns a Bouc-Wen model")
            };
            let mut own = pi.clone();
            own.reset();
            let g_n = first_harmonic(&mut |u| own.step(u), a_min, offset_v)?.norm();
            let commands: Vec<f64> = amplitudes
                .iter()
                .map(|&a| loading_curve(&pi, a) / g_n)
                .collect();
            let mut comp = InverseCompensator::new(&pi, g_n)?;
            let mut gains = Vec::with_capacity(commands.len());
            for &b in &commands {
                bw.reset();
                comp.reset();
                let n = first_harmonic(&mut |u| bw.step(comp.step(u)), b, offset_v)?;
                // gain per command volt → per stage-input volt is the same motion scaled
                // by b/a; report it per command volt, as the compensated loop sees it
                gains.push(n.norm());
            }
            command_amplitudes = Some(commands);
            (
                gains,
                fit,
                "PI-fit inverse in front of the Bouc-Wen fit (model against model)",
                fitted,
            )
        }
    };
    let g_min = gains.iter().cloned().fold(f64::INFINITY, f64::min);
    let g_max = gains.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    if !(g_min.is_finite() && g_min > 0.0) {
        return Err(Error::Model {
            block: "hysteresis".into(),
            reason: format!("equivalent gain {g_min} at some range; κ̄ undefined"),
        });
    }
    Ok(KappaFromHysteresis {
        model: model.family().to_string(),
        compensated,
        method: method.to_string(),
        ranges_v: ranges_v.to_vec(),
        amplitudes_v: amplitudes,
        kappas: gains.iter().map(|g| g / g_min).collect(),
        kappa_max: g_max / g_min,
        nominal_gain_um_per_v: g_min,
        small_signal_kappa: small_signal_gain.map(|g| g / g_min),
        command_amplitudes_v: command_amplitudes,
        gains_um_per_v: gains,
        fit,
        fitted,
        loops: loops.to_vec(),
    })
}

/// Initial loading curve of a PI model, `φ(x) = w0·x + Σ w_i·max(x − r_i, 0)` (output
/// unit): the half peak-to-peak of its periodic response to a symmetric input of
/// amplitude `x` (Masing's rule; Brokate & Sprekels, *Hysteresis and Phase Transitions*,
/// 1996, §2.3).
pub fn loading_curve(pi: &super::prandtl_ishlinskii::PiModel, x: f64) -> f64 {
    let p = pi.parameters();
    p.linear_weight * x
        + p.thresholds
            .iter()
            .zip(&p.weights)
            .map(|(r, w)| w * (x - r).max(0.0))
            .sum::<f64>()
}

/// First-harmonic coefficient of `y` over the whole periods of a loop after its initial
/// loading: from the first to the last maximum of the input (a maximum: a run of samples
/// within 1 % of the span below the top, located at its largest sample), frequency =
/// (number of maxima − 1) / (their time distance). Trapezoidal rule on `t_s`.
fn loop_first_harmonic(l: &MeasuredLoop, y: &[f64]) -> Result<Complex64> {
    let u = &l.u_v;
    let top = u.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let near = top - 0.01 * l.input_span_v();
    let mut peaks = Vec::new();
    let mut i = 0;
    while i < u.len() {
        if u[i] >= near {
            let start = i;
            while i < u.len() && u[i] >= near {
                i += 1;
            }
            let best = (start..i)
                .max_by(|&a, &b| u[a].total_cmp(&u[b]))
                .expect("non-empty run");
            peaks.push(best);
        } else {
            i += 1;
        }
    }
    if peaks.len() < 2 {
        return Err(Error::Data {
            path: format!("loop `{}`", l.range),
            reason: "needs at least one full period after the initial loading (two maxima of \
                     the input) to measure its first harmonic"
                .into(),
        });
    }
    let (k0, k1) = (peaks[0], peaks[peaks.len() - 1]);
    let (t0, t1) = (l.t_s[k0], l.t_s[k1]);
    let omega = 2.0 * std::f64::consts::PI * (peaks.len() - 1) as f64 / (t1 - t0);
    let mut acc = Complex64::new(0.0, 0.0);
    for k in k0..k1 {
        let f = |j: usize| y[j] * Complex64::from_polar(1.0, -omega * l.t_s[j]);
        acc += (f(k) + f(k + 1)) * (0.5 * (l.t_s[k + 1] - l.t_s[k]));
    }
    Ok(acc * (2.0 / (t1 - t0)))
}

/// A PI stage with the same thresholds and linear weight as `model` but its play weights
/// scaled by `α ∈ (0, 1]`, chosen by bisection so that its κ̄ (max/min equivalent gain over
/// `amplitudes_v` about `offset_v`) equals `kappa_max` — e.g. the design's κ̄ = 1.6165 as
/// "the hysteresis left after compensation" (docs/method.md §1). Needs `1 < kappa_max ≤` the
/// model's own κ̄ (κ̄ grows monotonically with α for non-negative weights).
pub fn pi_with_kappa_max(
    model: &PiModel,
    amplitudes_v: &[f64],
    offset_v: f64,
    kappa_max: f64,
) -> Result<PiModel> {
    check_amplitudes(amplitudes_v)?;
    let kappa_of = |alpha: f64| -> Result<(PiModel, f64)> {
        let mut p = model.parameters().clone();
        p.weights.iter_mut().for_each(|w| *w *= alpha);
        let mut m = PiModel::new(p)?;
        let g = equivalent_gain(&mut m, amplitudes_v, offset_v, Compensation::None)?;
        m.reset();
        Ok((m, g.kappa_max))
    };
    let (full, k_full) = kappa_of(1.0)?;
    if !(kappa_max.is_finite() && kappa_max > 1.0 && kappa_max <= k_full) {
        return Err(invalid(
            "kappa_max",
            format!("must lie in (1, {k_full:.4}] (the model's own κ̄), got {kappa_max}"),
        ));
    }
    if kappa_max == k_full {
        return Ok(full);
    }
    let (mut lo, mut hi) = (0.0, 1.0);
    for _ in 0..40 {
        let mid = 0.5 * (lo + hi);
        if kappa_of(mid)?.1 < kappa_max {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Ok(kappa_of(0.5 * (lo + hi))?.0)
}
