//! Reference signals `r(t)` for the time-domain simulations (docs/method.md §7), and their exact
//! realisation as the output of an autonomous linear generator `ż = A_g z, r = c_g z`
//! with state re-initialisations at given knots (piecewise-linear tables).

use nalgebra::{DMatrix, DVector, RowDVector};
use serde::Serialize;

use crate::error::{finite, invalid, Error, Result};
use crate::lti::frequency::rad_s;

/// One sinusoid `amplitude · sin(2π f_hz t + phase)`; `phase_deg` in degrees.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SineComponent {
    pub amplitude: f64,
    pub f_hz: f64,
    pub phase_deg: f64,
}

/// A reference signal, `t ≥ 0` in seconds, values in the output's unit (µm).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub enum Reference {
    /// `r(t) = amplitude` for `t ≥ 0` (the step is applied at t = 0).
    Step { amplitude: f64 },
    /// `r(t) = amplitude · sin(2π f_hz t)`.
    Sine { amplitude: f64, f_hz: f64 },
    /// Sum of sinusoids.
    MultiSine { components: Vec<SineComponent> },
    /// Piecewise-linear interpolation of the samples `(t_s[i], r[i])`; held constant
    /// before the first and after the last time. `t_s` strictly increasing.
    Table { t_s: Vec<f64>, r: Vec<f64> },
}

/// The reference as an autonomous linear system: `ż = a z`, `r = c z`, `z(0) = z0`, and
/// at each knot `(t, z)` the state is set to `z` (used for the slope changes of a table).
#[derive(Debug, Clone, PartialEq)]
pub struct Generator {
    pub a: DMatrix<f64>,
    pub c: RowDVector<f64>,
    pub z0: DVector<f64>,
    pub knots: Vec<(f64, DVector<f64>)>,
}

impl Reference {
    /// Checks every field (finite amplitudes, positive frequencies, a valid table); errors
    /// name the field relative to the reference (`amplitude`, `components[2].f_hz`).
    pub fn validate(&self) -> Result<()> {
        match self {
            Reference::Step { amplitude } => {
                crate::limits::amplitude("amplitude", *amplitude)?;
            }
            Reference::Sine { amplitude, f_hz } => {
                crate::limits::amplitude("amplitude", *amplitude)?;
                crate::limits::frequency_hz("f_hz", *f_hz)?;
            }
            Reference::MultiSine { components } => {
                if components.is_empty() {
                    return Err(invalid("components", "needs at least one sine"));
                }
                crate::limits::count(
                    "components",
                    components.len(),
                    1,
                    crate::limits::MAX_MULTISINE_COMPONENTS,
                )?;
                for (i, c) in components.iter().enumerate() {
                    crate::limits::amplitude(&format!("components[{i}].amplitude"), c.amplitude)?;
                    crate::limits::frequency_hz(&format!("components[{i}].f_hz"), c.f_hz)?;
                    finite(&format!("components[{i}].phase_deg"), c.phase_deg)?;
                }
            }
            Reference::Table { t_s, r } => check_table(t_s, r, "reference")?,
        }
        Ok(())
    }

    /// The highest frequency (Hz) of a sine or multi-sine reference; 0 for the others.
    pub fn highest_frequency_hz(&self) -> f64 {
        match self {
            Reference::Sine { f_hz, .. } => *f_hz,
            Reference::MultiSine { components } => {
                components.iter().fold(0.0, |m, c| m.max(c.f_hz))
            }
            Reference::Step { .. } | Reference::Table { .. } => 0.0,
        }
    }

    /// `r(t)`.
    pub fn value(&self, t: f64) -> f64 {
        match self {
            Reference::Step { amplitude } => *amplitude,
            Reference::Sine { amplitude, f_hz } => amplitude * (rad_s(*f_hz) * t).sin(),
            Reference::MultiSine { components } => components
                .iter()
                .map(|c| c.amplitude * (rad_s(c.f_hz) * t + c.phase_deg.to_radians()).sin())
                .sum(),
            Reference::Table { t_s, r } => {
                if t <= t_s[0] {
                    return r[0];
                }
                let last = t_s.len() - 1;
                if t >= t_s[last] {
                    return r[last];
                }
                let i = t_s.partition_point(|&ti| ti <= t) - 1;
                let w = (t - t_s[i]) / (t_s[i + 1] - t_s[i]);
                r[i] + w * (r[i + 1] - r[i])
            }
        }
    }

    /// A magnitude scale of the signal (max |r| bound, or 1 for a zero signal); the
    /// divergence bounds of the simulators are relative to it.
    pub fn scale(&self) -> f64 {
        let s = match self {
            Reference::Step { amplitude } | Reference::Sine { amplitude, .. } => amplitude.abs(),
            Reference::MultiSine { components } => {
                components.iter().map(|c| c.amplitude.abs()).sum()
            }
            Reference::Table { r, .. } => r.iter().fold(0.0, |m: f64, x| m.max(x.abs())),
        };
        if s > 0.0 {
            s
        } else {
            1.0
        }
    }

    /// The exact generator of this reference. A sine `a sin(ωt + φ)` is the first state
    /// of the oscillator `ż = [[0, ω], [−ω, 0]] z`, `z(0) = [sin φ, cos φ]`; a table is
    /// the ramp generator `ż₁ = z₂, ż₂ = 0` re-initialised to `(r_i, slope_i)` at each
    /// knot; a step is `ż = 0`.
    pub fn generator(&self) -> Generator {
        match self {
            Reference::Step { amplitude } => Generator {
                a: DMatrix::zeros(1, 1),
                c: RowDVector::from_element(1, *amplitude),
                z0: DVector::from_element(1, 1.0),
                knots: Vec::new(),
            },
            Reference::Sine { amplitude, f_hz } => sines(&[SineComponent {
                amplitude: *amplitude,
                f_hz: *f_hz,
                phase_deg: 0.0,
            }]),
            Reference::MultiSine { components } => sines(components),
            Reference::Table { t_s, r } => {
                let slope = |i: usize| {
                    if i + 1 < t_s.len() {
                        (r[i + 1] - r[i]) / (t_s[i + 1] - t_s[i])
                    } else {
                        0.0
                    }
                };
                // The segment active just after t = 0 (none before the first time).
                let s0 = if t_s[0] > 0.0 {
                    0.0
                } else {
                    slope(t_s.partition_point(|&ti| ti <= 0.0) - 1)
                };
                let z0 = DVector::from_vec(vec![self.value(0.0), s0]);
                let knots = (0..t_s.len())
                    .filter(|&i| t_s[i] > 0.0)
                    .map(|i| (t_s[i], DVector::from_vec(vec![r[i], slope(i)])))
                    .collect();
                Generator {
                    a: DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]),
                    c: RowDVector::from_row_slice(&[1.0, 0.0]),
                    z0,
                    knots,
                }
            }
        }
    }

    /// A table reference from CSV text with two columns, time (s) and reference; an
    /// optional header line and `#` comments are skipped; `label` names the source in
    /// errors, which name the line too: empty table, unparsable or non-finite value, time
    /// not strictly increasing.
    pub fn table_from_csv_str(text: &str, label: &str) -> Result<Reference> {
        let data_err = |reason: String| Error::Data {
            path: label.to_string(),
            reason,
        };
        let text = crate::data_text::normalised(text);
        let mut rdr = csv::ReaderBuilder::new()
            .has_headers(false)
            .flexible(true)
            .trim(csv::Trim::All)
            .comment(Some(b'#'))
            .from_reader(text.as_bytes());
        let (mut t_s, mut r) = (Vec::new(), Vec::new());
        for (i, rec) in rdr.records().enumerate() {
            let rec = rec.map_err(|e| data_err(e.to_string()))?;
            let line = rec.position().map_or(i as u64 + 1, |p| p.line());
            if rec.iter().all(|f| f.is_empty()) {
                continue;
            }
            if rec.len() < 2 {
                return Err(data_err(format!(
                    "line {line}: expected two columns (time_s, reference), got {}",
                    rec.len()
                )));
            }
            let parsed: std::result::Result<Vec<f64>, _> =
                rec.iter().take(2).map(str::parse::<f64>).collect();
            let v = match parsed {
                Ok(v) => v,
                Err(_) if t_s.is_empty() && i == 0 => continue, // header line
                Err(_) => {
                    return Err(data_err(format!(
                        "line {line}: cannot parse `{}` as numbers",
                        rec.iter().take(2).collect::<Vec<_>>().join(",")
                    )))
                }
            };
            if !v[0].is_finite() || !v[1].is_finite() {
                return Err(data_err(format!(
                    "line {line}: non-finite value (time {}, reference {})",
                    v[0], v[1]
                )));
            }
            if let Some(&prev) = t_s.last() {
                if v[0] <= prev {
                    return Err(data_err(format!(
                        "line {line}: time {} s is not greater than the previous time {prev} s \
                         (times must be strictly increasing)",
                        v[0]
                    )));
                }
            }
            t_s.push(v[0]);
            r.push(v[1]);
        }
        if t_s.is_empty() {
            return Err(data_err("no data rows (empty reference table)".into()));
        }
        Ok(Reference::Table { t_s, r })
    }
}

fn check_table(t_s: &[f64], r: &[f64], field: &str) -> Result<()> {
    if t_s.is_empty() {
        return Err(invalid(format!("{field}.t_s"), "empty table"));
    }
    if t_s.len() != r.len() {
        return Err(invalid(
            format!("{field}.r"),
            format!("length {} differs from t_s length {}", r.len(), t_s.len()),
        ));
    }
    for i in 0..t_s.len() {
        finite(&format!("{field}.t_s[{i}]"), t_s[i])?;
        finite(&format!("{field}.r[{i}]"), r[i])?;
        if i > 0 && t_s[i] <= t_s[i - 1] {
            return Err(invalid(
                format!("{field}.t_s[{i}]"),
                format!(
                    "times must be strictly increasing, got {} after {}",
                    t_s[i],
                    t_s[i - 1]
                ),
            ));
        }
    }
    Ok(())
}

/// Block-diagonal oscillators, one per component.
fn sines(components: &[SineComponent]) -> Generator {
    let n = 2 * components.len();
    let mut a = DMatrix::zeros(n, n);
    let mut c = RowDVector::zeros(n);
    let mut z0 = DVector::zeros(n);
    for (k, s) in components.iter().enumerate() {
        let w = rad_s(s.f_hz);
        let phi = s.phase_deg.to_radians();
        a[(2 * k, 2 * k + 1)] = w;
        a[(2 * k + 1, 2 * k)] = -w;
        c[2 * k] = s.amplitude;
        z0[2 * k] = phi.sin();
        z0[2 * k + 1] = phi.cos();
    }
    Generator {
        a,
        c,
        z0,
        knots: Vec::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_errors_are_clear() {
        // Reference: the error cases named in the task (empty, NaN, non-monotonic).
        let e = Reference::table_from_csv_str("", "x.csv")
            .unwrap_err()
            .to_string();
        assert!(e.contains("x.csv") && e.contains("empty"), "{e}");
        let e = Reference::table_from_csv_str("t,r\n0,1\n1,NaN\n", "x.csv")
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 3") && e.contains("non-finite"), "{e}");
        let e = Reference::table_from_csv_str("0,1\n1,2\n1,3\n", "x.csv")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("line 3") && e.contains("strictly increasing"),
            "{e}"
        );
        let e = Reference::table_from_csv_str("0,1\n1,a\n", "x.csv")
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 2"), "{e}");
        let ok = Reference::table_from_csv_str("time_s, r_um\n0, 0\n1e-3, 2\n", "x.csv").unwrap();
        assert_eq!(ok.value(0.5e-3), 1.0);
        assert_eq!(ok.value(1.0), 2.0);
    }

    #[test]
    fn generator_reproduces_value() {
        // Reference: the closed-form `value` (sine, table interpolation) against the
        // generator flow exp(A t) z0 with knot re-initialisation.
        let refs = [
            Reference::MultiSine {
                components: vec![
                    SineComponent {
                        amplitude: 1.0,
                        f_hz: 50.0,
                        phase_deg: 30.0,
                    },
                    SineComponent {
                        amplitude: 0.3,
                        f_hz: 170.0,
                        phase_deg: 0.0,
                    },
                ],
            },
            Reference::Table {
                t_s: vec![1e-3, 2e-3, 4e-3],
                r: vec![1.0, -1.0, 0.5],
            },
            Reference::Table {
                t_s: vec![0.0, 2e-3, 4e-3],
                r: vec![1.0, -1.0, 0.5],
            },
            Reference::Table {
                t_s: vec![-1e-3, 2e-3, 4e-3],
                r: vec![1.0, -1.0, 0.5],
            },
        ];
        for r in &refs {
            let g = r.generator();
            for &t in &[0.0, 0.7e-3, 1.5e-3, 3.3e-3, 5e-3] {
                let (mut t0, mut z) = (0.0, g.z0.clone());
                for (tk, zk) in &g.knots {
                    if *tk <= t {
                        t0 = *tk;
                        z = zk.clone();
                    }
                }
                let zt = (&g.a * (t - t0)).exp() * z;
                let got = (&g.c * zt)[0];
                assert!((got - r.value(t)).abs() < 1e-12, "{r:?} t={t}: {got}");
            }
        }
    }
}
