//! A measured (sampled) frequency response: frequency in Hz and the complex value.
//!
//! Between samples the response is interpolated linearly in `ln f` on `ln |G|` and on the
//! unwrapped phase (unwrapped from the lowest-frequency sample's principal value). Outside
//! the measured range there is no response: callers check [`Frf::omega_range`] first.

use num_complex::Complex64;
use std::f64::consts::PI;

use crate::error::{Error, Result};
use crate::lti::fitted_model::FittedModel;
use crate::lti::frequency::rad_s;

#[derive(Debug, Clone, PartialEq)]
pub struct Frf {
    pub name: String,
    ln_omega: Vec<f64>,
    ln_mag: Vec<f64>,
    phase: Vec<f64>,
    /// The rational model fitted to the data ([`crate::lti::vector_fit`]), which the
    /// methods that need a state space use; the frequency response stays the data's.
    model: Option<std::sync::Arc<FittedModel>>,
}

impl Frf {
    /// `f_hz`: strictly increasing positive frequencies; `values`: the response there.
    pub fn new(name: &str, f_hz: &[f64], values: &[Complex64]) -> Result<Self> {
        let data_err = |reason: String| Error::Data {
            path: name.to_string(),
            reason,
        };
        if f_hz.len() != values.len() {
            return Err(data_err("frequency and value counts differ".into()));
        }
        if f_hz.len() < 2 {
            return Err(data_err(format!(
                "needs at least 2 samples, got {}",
                f_hz.len()
            )));
        }
        for (i, (&f, v)) in f_hz.iter().zip(values).enumerate() {
            if !(f.is_finite() && f > 0.0) {
                return Err(data_err(format!(
                    "sample {}: f_hz must be finite and > 0, got {f}",
                    i + 1
                )));
            }
            if !(v.re.is_finite() && v.im.is_finite()) {
                return Err(data_err(format!(
                    "sample {}: response must be finite, got {v}",
                    i + 1
                )));
            }
            if v.norm() == 0.0 {
                return Err(data_err(format!(
                    "sample {}: response is exactly zero",
                    i + 1
                )));
            }
            if i > 0 && f <= f_hz[i - 1] {
                return Err(data_err(format!(
                    "sample {}: frequencies must increase strictly ({} then {f})",
                    i + 1,
                    f_hz[i - 1]
                )));
            }
        }
        let mut phase = Vec::with_capacity(values.len());
        for v in values {
            let p = v.arg();
            phase.push(match phase.last() {
                None => p,
                Some(&prev) => unwrap_near(p, prev),
            });
        }
        Ok(Self {
            name: name.to_string(),
            ln_omega: f_hz.iter().map(|f| rad_s(*f).ln()).collect(),
            ln_mag: values.iter().map(|v| v.norm().ln()).collect(),
            phase,
            model: None,
        })
    }

    /// The same data with `model` (fitted to it) as its state-space stand-in.
    pub fn with_model(mut self, model: FittedModel) -> Self {
        self.model = Some(std::sync::Arc::new(model));
        self
    }

    /// The fitted model attached by [`Self::with_model`], if any.
    pub fn model(&self) -> Option<&FittedModel> {
        self.model.as_deref()
    }

    /// Parses CSV text with a header naming the columns `f_hz,re,im` (any order, extra
    /// columns rejected), one sample per row; `name` (the file) names the data and its
    /// errors.
    pub fn from_csv_str(text: &str, name: &str) -> Result<Self> {
        let p = name.to_string();
        let data_err = |reason: String| Error::Data {
            path: p.clone(),
            reason,
        };
        let text = crate::data_text::normalised(text);
        let mut rdr = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .comment(Some(b'#'))
            .from_reader(text.as_bytes());
        let headers = rdr.headers().map_err(|e| data_err(e.to_string()))?.clone();
        let col = |name: &str| headers.iter().position(|h| h == name);
        let (Some(cf), Some(cr), Some(ci)) = (col("f_hz"), col("re"), col("im")) else {
            return Err(data_err(format!(
                "header must name the columns f_hz,re,im; found `{}`",
                crate::data_text::clip(&headers.iter().collect::<Vec<_>>().join(","))
            )));
        };
        if headers.len() != 3 {
            return Err(data_err(format!(
                "expected 3 columns, header has {}",
                headers.len()
            )));
        }
        let (mut f, mut v) = (Vec::new(), Vec::new());
        for (i, rec) in rdr.records().enumerate() {
            let rec = rec.map_err(|e| data_err(format!("record {}: {e}", i + 1)))?;
            // The line of the user's file (comment lines counted).
            let line = rec.position().map_or(i as u64 + 2, |p| p.line());
            let num = |c: usize, what: &str| -> Result<f64> {
                let s = rec.get(c).unwrap_or("");
                let x: f64 = s.parse().map_err(|_| {
                    data_err(format!(
                        "line {line}: {what} `{}` is not a number",
                        crate::data_text::clip(s)
                    ))
                })?;
                if x.is_finite() {
                    Ok(x)
                } else {
                    Err(data_err(format!(
                        "line {line}: {what} must be finite, got {s}"
                    )))
                }
            };
            if f.len() == crate::limits::MAX_FRF_SAMPLES {
                return Err(data_err(format!(
                    "line {line}: more than {} samples; the design's work grows with them \
                     (docs/limits.md): resample the FRF",
                    crate::limits::MAX_FRF_SAMPLES
                )));
            }
            let f_hz = num(cf, "f_hz")?;
            if !(crate::limits::MIN_FREQUENCY_HZ..=crate::limits::MAX_FREQUENCY_HZ).contains(&f_hz)
            {
                return Err(data_err(format!(
                    "line {line}: f_hz must be a frequency in [{:e}, {:e}] Hz, got {}",
                    crate::limits::MIN_FREQUENCY_HZ,
                    crate::limits::MAX_FREQUENCY_HZ,
                    crate::error::short(f_hz)
                )));
            }
            f.push(f_hz);
            v.push(Complex64::new(num(cr, "re")?, num(ci, "im")?));
        }
        if f.is_empty() {
            return Err(data_err("no data rows".into()));
        }
        Self::new(&p, &f, &v).map_err(|e| match e {
            Error::Data { reason, .. } => data_err(reason),
            other => other,
        })
    }

    /// The measured range in rad/s.
    /// The measured frequencies (rad/s), ascending: the break points of the interpolation.
    pub fn omega(&self) -> impl Iterator<Item = f64> + '_ {
        self.ln_omega.iter().map(|u| u.exp())
    }

    pub fn omega_range(&self) -> (f64, f64) {
        (
            self.ln_omega[0].exp(),
            self.ln_omega[self.ln_omega.len() - 1].exp(),
        )
    }

    fn locate(&self, omega: f64) -> (usize, f64) {
        let x = omega.ln();
        let n = self.ln_omega.len();
        let i = match self.ln_omega.partition_point(|&v| v <= x) {
            0 => 0,
            k if k >= n => n - 2,
            k => k - 1,
        };
        let t = (x - self.ln_omega[i]) / (self.ln_omega[i + 1] - self.ln_omega[i]);
        (i, t.clamp(0.0, 1.0))
    }

    /// Interpolated unwrapped phase (rad); clamps to the end samples outside the range.
    pub fn phase(&self, omega: f64) -> f64 {
        let (i, t) = self.locate(omega);
        self.phase_in(i, t)
    }

    /// The phase interpolated at `t` of the segment `i` ([`Self::locate`]).
    fn phase_in(&self, i: usize, t: f64) -> f64 {
        self.phase[i] + t * (self.phase[i + 1] - self.phase[i])
    }

    /// Interpolated response; clamps to the end samples outside the range.
    pub fn response(&self, omega: f64) -> Complex64 {
        let (i, t) = self.locate(omega);
        let m = (self.ln_mag[i] + t * (self.ln_mag[i + 1] - self.ln_mag[i])).exp();
        Complex64::from_polar(m, self.phase_in(i, t))
    }
}

/// The representative of `p` (mod 2π) nearest to `reference`.
pub fn unwrap_near(p: f64, reference: f64) -> f64 {
    p + 2.0 * PI * ((reference - p) / (2.0 * PI)).round()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolation_is_exact_for_power_laws() {
        // Reference: 1/(jω)² is a straight line in log-log and has constant phase −180°,
        // so log-frequency interpolation of ln|G| and phase reproduces it exactly.
        let f: Vec<f64> = (0..20).map(|i| 10f64.powf(i as f64 * 0.2)).collect();
        let v: Vec<Complex64> = f
            .iter()
            .map(|&f| 1.0 / (Complex64::new(0.0, 2.0 * PI * f).powi(2)))
            .collect();
        let frf = Frf::new("dbl", &f, &v).unwrap();
        let w = 2.0 * PI * 3.3;
        let expect = 1.0 / Complex64::new(0.0, w).powi(2);
        assert!((frf.response(w) - expect).norm() < 1e-12 * expect.norm());
    }

    #[test]
    fn rejects_bad_samples() {
        let v = [Complex64::new(1.0, 0.0); 3];
        assert!(Frf::new("x", &[1.0, 1.0, 2.0], &v).is_err());
        assert!(Frf::new("x", &[-1.0, 1.0, 2.0], &v).is_err());
        assert!(Frf::new("x", &[1.0], &v[..1]).is_err());
        let bad = [Complex64::new(f64::NAN, 0.0); 2];
        assert!(Frf::new("x", &[1.0, 2.0], &bad).is_err());
    }
}
