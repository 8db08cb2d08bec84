//! The Prandtl–Ishlinskii (PI) hysteresis operator and its analytic inverse.
//!
//! ```text
//! y(k) = y_off + w0·v(k) + Σ_{i=1..n} w_i · F_{r_i}[v](k),     v = u − u_off
//! F_r[v](k) = max(v(k) − r, min(v(k) + r, F_r[v](k−1))),      F_r[v](0⁻) = 0
//! ```
//!
//! `F_r` is the play (backlash) operator of half-width `r`; its state starts at 0, i.e. the
//! operator is demagnetised at `u = u_off`. Sources: Krasnosel'skii & Pokrovskii, *Systems
//! with Hysteresis* (1989), for the play operator; Krejčí & Kuhnen, "Inverse control of
//! systems with hysteresis and creep", IEE Proc. Control Theory Appl. 148(3), 2001, and
//! Kuhnen, "Modeling, identification and compensation of complex hysteretic nonlinearities:
//! a modified Prandtl–Ishlinskii approach", European J. Control 9(4), 2003, eq. (12)–(14),
//! for the inverse (see [`PiModel::inverse`]). docs/method.md §8.

use serde::{Deserialize, Serialize};

use super::operator::{Hysteresis, SignalUnit};
use crate::error::{invalid, Error, Result};

/// Threshold gaps per amplitude that resolve it ([`PiModel::resolution_v`]): an amplitude
/// `A` is resolved when the gap between the thresholds around it is at most
/// `A / RESOLUTION_CELLS` (docs/method.md §8, "How many plays"). The automatic PI fit
/// spaces its thresholds so ([`super::identification::fit_pi`]).
pub const RESOLUTION_CELLS: f64 = 8.0;

/// Play (backlash) operator update of half-width `r` (input unit): the output follows the
/// input once it is more than `r` away and stays put otherwise.
#[inline]
pub fn play(v: f64, r: f64, previous: f64) -> f64 {
    (v - r).max((v + r).min(previous))
}

/// A Prandtl–Ishlinskii operator: linear term plus a weighted sum of play operators.
///
/// Fields (units for a model fitted to loops in parentheses):
/// - `thresholds`: `r_1 < … < r_n`, all > 0 (V, input unit);
/// - `weights`: `w_1 … w_n` (µm/V, output unit per input unit); any sign, but the model is
///   invertible only when every partial sum `w0 + w_1 + … + w_i` is > 0;
/// - `linear_weight`: `w0` (the play of threshold 0) (µm/V);
/// - `input_offset`: `u_off`, where the plays are demagnetised (V);
/// - `output_offset`: `y_off` (µm).
///
/// Serialises to JSON as its parameters only; deserialising validates them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "PiParameters", into = "PiParameters")]
pub struct PiModel {
    params: PiParameters,
    state: Vec<f64>,
}

/// The serialised (and validated) parameters of a [`PiModel`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PiParameters {
    pub thresholds: Vec<f64>,
    pub weights: Vec<f64>,
    pub linear_weight: f64,
    pub input_offset: f64,
    pub output_offset: f64,
    pub input_unit: SignalUnit,
    pub output_unit: SignalUnit,
}

/// The sizes and magnitudes of `p` within the bounds of [`crate::limits`], as a
/// configuration's: at most [`crate::limits::MAX_PLAYS`] plays, thresholds at most a
/// travel ([`crate::limits::MAX_TRAVEL_V`]), every weight and the total slope
/// `w0 + Σ wi` at most [`crate::limits::MAX_GAIN`] in magnitude and the total not below
/// [`crate::limits::MIN_GAIN`] (a model with no gain), the offsets within a travel and an
/// amplitude.
fn check_magnitudes(p: &PiParameters) -> Result<()> {
    use crate::error::short;
    use crate::limits::{MAX_AMPLITUDE, MAX_GAIN, MAX_PLAYS, MAX_TRAVEL_V, MIN_GAIN};
    let field = "prandtl_ishlinskii";
    crate::limits::count(
        &format!("{field}.thresholds"),
        p.thresholds.len(),
        0,
        MAX_PLAYS,
    )?;
    if let Some((i, r)) = p
        .thresholds
        .iter()
        .enumerate()
        .find(|(_, r)| **r > MAX_TRAVEL_V)
    {
        return Err(invalid(
            format!("{field}.thresholds[{i}]"),
            format!("must be at most {MAX_TRAVEL_V:e} V, got {}", short(*r)),
        ));
    }
    let named = std::iter::once(("linear_weight".to_string(), p.linear_weight)).chain(
        p.weights
            .iter()
            .enumerate()
            .map(|(i, w)| (format!("weights[{i}]"), *w)),
    );
    for (name, w) in named {
        if w.abs() > MAX_GAIN {
            return Err(invalid(
                format!("{field}.{name}"),
                format!(
                    "must be at most {MAX_GAIN:e} in magnitude, got {}",
                    short(w)
                ),
            ));
        }
    }
    let total = p.linear_weight + p.weights.iter().sum::<f64>();
    if !(MIN_GAIN..=MAX_GAIN).contains(&total.abs()) {
        return Err(invalid(
            format!("{field}.linear_weight"),
            format!(
                "the model's largest slope w0 + Σ wi = {} must lie in [{MIN_GAIN:e}, \
                 {MAX_GAIN:e}] in magnitude",
                short(total)
            ),
        ));
    }
    for (name, x, max) in [
        ("input_offset", p.input_offset, MAX_TRAVEL_V),
        ("output_offset", p.output_offset, MAX_AMPLITUDE),
    ] {
        if x.abs() > max {
            return Err(invalid(
                format!("{field}.{name}"),
                format!("must be at most {max:e} in magnitude, got {}", short(x)),
            ));
        }
    }
    Ok(())
}

impl TryFrom<PiParameters> for PiModel {
    type Error = Error;
    /// A model read from a file is bounded like a configuration ([`check_magnitudes`]).
    fn try_from(p: PiParameters) -> Result<Self> {
        check_magnitudes(&p)?;
        PiModel::new(p)
    }
}

impl From<PiModel> for PiParameters {
    fn from(m: PiModel) -> Self {
        m.params
    }
}

impl PiModel {
    /// Validates the parameters: thresholds finite, > 0, strictly increasing; as many
    /// weights as thresholds; everything finite.
    pub fn new(params: PiParameters) -> Result<Self> {
        let field = "prandtl_ishlinskii";
        if params.weights.len() != params.thresholds.len() {
            return Err(invalid(
                format!("{field}.weights"),
                format!(
                    "has {} entries but there are {} thresholds",
                    params.weights.len(),
                    params.thresholds.len()
                ),
            ));
        }
        let mut previous = 0.0;
        for (i, &r) in params.thresholds.iter().enumerate() {
            if !r.is_finite() || r <= previous {
                return Err(invalid(
                    format!("{field}.thresholds[{i}]"),
                    format!("must be finite, > 0 and greater than the previous threshold, got {r}"),
                ));
            }
            previous = r;
        }
        for (i, &w) in params.weights.iter().enumerate() {
            if !w.is_finite() {
                return Err(invalid(
                    format!("{field}.weights[{i}]"),
                    format!("must be finite, got {w}"),
                ));
            }
        }
        for (name, x) in [
            ("linear_weight", params.linear_weight),
            ("input_offset", params.input_offset),
            ("output_offset", params.output_offset),
        ] {
            if !x.is_finite() {
                return Err(invalid(
                    format!("{field}.{name}"),
                    format!("must be finite, got {x}"),
                ));
            }
        }
        let state = vec![0.0; params.thresholds.len()];
        Ok(Self { params, state })
    }

    /// The model's parameters.
    pub fn parameters(&self) -> &PiParameters {
        &self.params
    }

    /// Current play-operator states `F_{r_i}` (input unit, relative to `input_offset`).
    pub fn play_states(&self) -> &[f64] {
        &self.state
    }

    /// The smallest amplitude the thresholds resolve (input unit): every amplitude `A` at
    /// or above it lies in a gap between neighbouring thresholds (`r_0 = 0`) no wider than
    /// `A / RESOLUTION_CELLS`, or above the last threshold. The largest slope along the
    /// loop of amplitude `A` is `w0` plus the weights of the plays with `r_i < A`
    /// ([`super::slopes`]), so below this amplitude that sum jumps by a whole gap's plays
    /// over a stretch of amplitudes comparable to `A` itself: the model does not resolve
    /// it. `0` for a model without plays (a linear map resolves every amplitude).
    pub fn resolution_v(&self) -> f64 {
        let mut lower = 0.0;
        let mut resolution: f64 = 0.0;
        for &r in &self.params.thresholds {
            let gap = r - lower;
            // amplitudes A in [lower, r) are unresolved while A < RESOLUTION_CELLS·gap
            let limit = RESOLUTION_CELLS * gap;
            if lower < limit {
                resolution = resolution.max(limit.min(r));
            }
            lower = r;
        }
        resolution
    }

    /// A warning when amplitudes in `amplitudes_v` (input unit) lie below
    /// [`Self::resolution_v`]: `what` names them (e.g. `--amplitudes-v`).
    pub fn resolution_warning(&self, amplitudes_v: &[f64], what: &str) -> Option<String> {
        let resolution = self.resolution_v();
        let below: Vec<String> = amplitudes_v
            .iter()
            // (a relative 1e-9 for the rounding of thresholds i·R/N)
            .filter(|a| a.abs() < resolution * (1.0 - 1e-9))
            .map(|a| format!("{a}"))
            .collect();
        if below.is_empty() {
            return None;
        }
        Some(format!(
            "{what} {} V lie below the Prandtl-Ishlinskii model's resolution {resolution:.4} V \
             ({} plays, the smallest amplitude whose threshold gap is at most 1/{} of it): \
             slopes and gains there are not resolved; refit with finer plays (`hysteresis fit \
             --plays N`, or loops of that amplitude in the data)",
            below.join(", "),
            self.params.thresholds.len(),
            RESOLUTION_CELLS
        ))
    }

    /// Slope of the initial loading curve on the segment `[r_i, r_{i+1})`, i.e. the partial
    /// sums `w0, w0 + w1, …, w0 + … + wn` (output unit per input unit).
    pub fn loading_slopes(&self) -> Vec<f64> {
        let mut s = self.params.linear_weight;
        let mut out = vec![s];
        for &w in &self.params.weights {
            s += w;
            out.push(s);
        }
        out
    }

    /// The exact inverse operator, again a PI model (output unit → input unit).
    ///
    /// With `r_0 = 0`, `w_0` the linear weight and `r_1 < … < r_n` (Kuhnen 2003, eq. (13);
    /// Krejčí & Kuhnen 2001, Prop. 3):
    /// ```text
    /// r'_i = Σ_{j=0..i} w_j (r_i − r_j)                       i = 1..n
    /// w'_0 = 1 / w_0
    /// w'_i = −w_i / ((w_0 + … + w_i)(w_0 + … + w_{i−1}))      i = 1..n
    /// ```
    /// Offsets swap roles: the inverse is demagnetised at `y_off` and returns `u_off` there.
    /// Both operators start from zero play states, which correspond to each other.
    /// Requires `w_0 > 0` and every partial sum `w_0 + … + w_i > 0` (the initial loading
    /// curve strictly increasing); otherwise [`Error::Model`].
    pub fn inverse(&self) -> Result<PiModel> {
        let p = &self.params;
        let slopes = self.loading_slopes();
        // The inverse's slopes are the reciprocals: each loading slope at least MIN_GAIN
        // keeps them within MAX_GAIN, and the inverse finite.
        let min = crate::limits::MIN_GAIN;
        if let Some(i) = slopes.iter().position(|&s| s.is_nan() || s < min) {
            return Err(Error::Model {
                block: "prandtl_ishlinskii".into(),
                reason: format!(
                    "not invertible: the initial loading slope w0 + ... + w{i} = {:.6e} must be \
                     at least {min:e} (w0 = {:.6e}), so that the inverse's slope stays finite",
                    slopes[i], p.linear_weight
                ),
            });
        }
        let n = p.thresholds.len();
        let mut thresholds = Vec::with_capacity(n);
        let mut weights = Vec::with_capacity(n);
        for i in 0..n {
            let ri = p.thresholds[i];
            let mut r_inv = p.linear_weight * ri;
            for j in 0..i {
                r_inv += p.weights[j] * (ri - p.thresholds[j]);
            }
            thresholds.push(r_inv);
            weights.push(-p.weights[i] / (slopes[i + 1] * slopes[i]));
        }
        PiModel::new(PiParameters {
            thresholds,
            weights,
            linear_weight: 1.0 / p.linear_weight,
            input_offset: p.output_offset,
            output_offset: p.input_offset,
            input_unit: p.output_unit,
            output_unit: p.input_unit,
        })
    }

    /// The same operator with its output multiplied by `factor` and relabelled `unit`
    /// (weights and output offset scale; thresholds, which live on the input, do not).
    pub fn with_output_scale(&self, factor: f64, unit: SignalUnit) -> Result<PiModel> {
        crate::error::positive("output scale factor", factor)?;
        let p = &self.params;
        PiModel::new(PiParameters {
            thresholds: p.thresholds.clone(),
            weights: p.weights.iter().map(|w| w * factor).collect(),
            linear_weight: p.linear_weight * factor,
            input_offset: p.input_offset,
            output_offset: p.output_offset * factor,
            input_unit: p.input_unit,
            output_unit: unit,
        })
    }

    /// For a model fitted in µm: the V-equivalent "hysteretic voltage" operator that drives
    /// `Km·Pm(s)` (output divided by `km_um_per_v`, the plant's mechanical DC gain in µm/V,
    /// docs/method.md §1). Errors unless the output is in µm and `km_um_per_v` > 0.
    pub fn to_voltage_equivalent(&self, km_um_per_v: f64) -> Result<PiModel> {
        if self.params.output_unit != SignalUnit::Micrometre {
            return Err(invalid(
                "prandtl_ishlinskii.output_unit",
                "must be um to convert to V-equivalent",
            ));
        }
        crate::error::positive("km_um_per_v", km_um_per_v)?;
        self.with_output_scale(1.0 / km_um_per_v, SignalUnit::Volt)
    }
}

impl Hysteresis for PiModel {
    fn step(&mut self, u: f64) -> f64 {
        let p = &self.params;
        let v = u - p.input_offset;
        let mut y = p.output_offset + p.linear_weight * v;
        for ((z, &r), &w) in self.state.iter_mut().zip(&p.thresholds).zip(&p.weights) {
            *z = play(v, r, *z);
            y += w * *z;
        }
        y
    }

    fn reset(&mut self) {
        self.state.iter_mut().for_each(|z| *z = 0.0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model(thresholds: Vec<f64>, weights: Vec<f64>, w0: f64) -> PiModel {
        PiModel::new(PiParameters {
            thresholds,
            weights,
            linear_weight: w0,
            input_offset: 0.0,
            output_offset: 0.0,
            input_unit: SignalUnit::Volt,
            output_unit: SignalUnit::Micrometre,
        })
        .unwrap()
    }

    // Reference: the play operator's definition (Krasnosel'skii & Pokrovskii) evaluated by
    // hand on a triangle 0 → 3 → 1 → 2 with r = 1: output 0 → 2 → 2 → 2 → 1 … .
    #[test]
    fn play_operator_follows_hand_computed_path() {
        let mut m = model(vec![1.0], vec![1.0], 0.0);
        let y: Vec<f64> = [0.0, 3.0, 2.0, 1.0, 0.0, 2.0, 3.5]
            .iter()
            .map(|&u| m.step(u))
            .collect();
        assert_eq!(y, vec![0.0, 2.0, 2.0, 2.0, 1.0, 1.0, 2.5]);
    }

    // Reference: the closed-form inverse of a single play plus linear term, derived by hand:
    // w0 = 1, w1 = 1, r1 = 1 → r'1 = 1, w'0 = 1, w'1 = −1/(2·1) = −0.5.
    #[test]
    fn inverse_of_two_term_model_matches_hand_derivation() {
        let inv = model(vec![1.0], vec![1.0], 1.0).inverse().unwrap();
        assert_eq!(inv.parameters().thresholds, vec![1.0]);
        assert_eq!(inv.parameters().weights, vec![-0.5]);
        assert_eq!(inv.parameters().linear_weight, 1.0);
    }

    #[test]
    fn rejects_bad_parameters_and_non_invertible_models() {
        let bad = PiParameters {
            thresholds: vec![1.0, 0.5],
            weights: vec![1.0, 1.0],
            linear_weight: 1.0,
            input_offset: 0.0,
            output_offset: 0.0,
            input_unit: SignalUnit::Volt,
            output_unit: SignalUnit::Micrometre,
        };
        let e = PiModel::new(bad).unwrap_err().to_string();
        assert!(e.contains("thresholds[1]"), "{e}");
        let e = model(vec![1.0], vec![-2.0], 1.0)
            .inverse()
            .unwrap_err()
            .to_string();
        assert!(e.contains("not invertible"), "{e}");
        let e = model(vec![1.0], vec![1.0], 0.0)
            .inverse()
            .unwrap_err()
            .to_string();
        assert!(e.contains("w0"), "{e}");
    }

    #[test]
    fn json_round_trip_validates() {
        let m = model(vec![0.5, 1.0], vec![0.3, 0.2], 1.0);
        let s = serde_json::to_string(&m).unwrap();
        let back: PiModel = serde_json::from_str(&s).unwrap();
        assert_eq!(back, m);
        let broken = s.replace("0.5", "-0.5");
        assert!(serde_json::from_str::<PiModel>(&broken).is_err());
    }
}
