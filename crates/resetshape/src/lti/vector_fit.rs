//! A rational model of a measured frequency response by vector fitting: the model every
//! method that needs a state space (the exact and sampled simulations, the two-resets
//! check, the H_β LMI, `export`, `verify`) uses when the plant is an [`Frf`].
//!
//! The model is `G(s) = Σᵢ cᵢ/(s − pᵢ) · e^{−sτ}`: strictly proper (a physical plant rolls
//! off), with stable poles, real or in complex-conjugate pairs, and an optional input delay
//! `τ` the caller passes (removed from the data before the fit, a separate term after).
//!
//! Algorithm: Gustavsen & Semlyen, "Rational approximation of frequency domain responses
//! by vector fitting", IEEE Trans. Power Delivery 14(3), 1999 — pole relocation by the
//! zeros of a weighting function σ(s) fitted together with σ·G in one linear least-squares
//! problem — with the relaxed normalisation of σ (Gustavsen, IEEE TPWRD 21(3), 2006) and
//! unstable poles flipped into the left half-plane after every relocation (§V of the 1999
//! paper). Each least-squares row is weighted by `1/|G(jωₖ)|` (relative error, the error
//! that matters on a Bode plot spanning decades) times the square root of the caller's
//! weight (e.g. from coherence). The frequency is scaled by the geometric mean of the
//! measured range inside the fit, so the matrices stay well conditioned.
//!
//! The order is the user's, or ([`FitOrder::Auto`]) the smallest order whose weighted RMS
//! relative error is below [`AUTO_TARGET_RMS_PCT`] or is not improved by
//! [`AUTO_MIN_IMPROVEMENT`] (relative) at any of the next [`AUTO_LOOKAHEAD`] orders — more
//! poles would fit the noise.

use nalgebra::{DMatrix, DVector, RowDVector};
use num_complex::Complex64;

use crate::error::{invalid, Error, Result};
use crate::lti::fitted_model::{rational, real_form};
pub use crate::lti::fitted_model::{FittedModel, PoleResidue};
use crate::lti::frf::Frf;

/// Pole relocations per order (the 1999 paper converges in 3–5 on clean data; noisy data
/// settles to a pole set that moves less than [`RELOCATION_TOLERANCE`] within a few more).
pub const MAX_RELOCATIONS: usize = 30;

/// Largest relative change of any pole (against its modulus) that ends the relocation.
pub const RELOCATION_TOLERANCE: f64 = 1e-10;

/// [`FitOrder::Auto`] stops at an order whose RMS relative error is below this (%).
pub const AUTO_TARGET_RMS_PCT: f64 = 0.01;

/// [`FitOrder::Auto`] stops at an order that none of the next [`AUTO_LOOKAHEAD`] orders
/// improves by this fraction of its RMS relative error.
pub const AUTO_MIN_IMPROVEMENT: f64 = 0.1;

/// Orders tried beyond the last one that improved the fit: one more real pole, one more
/// pair, or both (a pair may fit only once a real pole has settled).
pub const AUTO_LOOKAHEAD: usize = 3;

/// Starting damping of the initial complex pairs (Gustavsen 1999: `α = β/100`).
const START_DAMPING: f64 = 0.01;

/// The number of poles of the fit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FitOrder {
    /// Chosen by the fit error (module doc), at most [`crate::limits::MAX_LOOP_ORDER`].
    Auto,
    /// Exactly this many poles (1 … [`crate::limits::MAX_LOOP_ORDER`]).
    Fixed(usize),
}

/// What to fit and how.
#[derive(Debug, Clone, PartialEq)]
pub struct FitOptions {
    pub order: FitOrder,
    /// Input delay contained in the data (s, ≥ 0); 0 for none.
    pub delay_s: f64,
    /// Weight of each sample (≥ 0, one per sample of the FRF, e.g. `γ²/(1 − γ²)` from the
    /// coherence γ², [`coherence_weights`]); `None`: all equal.
    pub weights: Option<Vec<f64>>,
}

impl Default for FitOptions {
    fn default() -> Self {
        Self {
            order: FitOrder::Auto,
            delay_s: 0.0,
            weights: None,
        }
    }
}

/// Coherence above this counts as this in [`coherence_weights`]: a printed coherence of
/// 1.0000 would otherwise weigh infinitely. 1 − 10⁻⁴ caps a sample's weight at ≈ 10⁴, the
/// weight of a sample whose relative error is 100 times smaller than at γ² = 0.5.
pub const MAX_WEIGHTED_COHERENCE: f64 = 1.0 - 1e-4;

/// The fit's weights from the magnitude-squared coherence `γ²` of each sample (what an
/// analyser prints in its coherence column, in [0, 1]): `w = γ²/(1 − γ²)`, `γ²` capped at
/// [`MAX_WEIGHTED_COHERENCE`].
///
/// Why this form: for an H1 estimate `Ĝ = Ŝ_yu/Ŝ_uu` averaged over `n_d` blocks, the
/// variance of `Ĝ` relative to `|G|²` is `(1 − γ²)/(2 n_d γ²)` (Bendat & Piersol, *Random
/// Data*, 4th ed., eq. 9.90, the normalised random error of the gain estimate). The fit's
/// rows are already relative (`1/|G|`, module doc), so `γ²/(1 − γ²)` is the inverse of that
/// variance up to the common factor `2 n_d`: the Gauss–Markov (inverse-variance) weight. A
/// sample with `γ² = 0` weighs nothing.
///
/// # Example
/// ```
/// let w = resetshape::lti::vector_fit::coherence_weights(&[0.5, 0.9, 0.0, 1.0]);
/// assert!((w[0] - 1.0).abs() < 1e-12 && (w[1] - 9.0).abs() < 1e-9 && w[2] == 0.0);
/// assert!((w[3] - 9999.0).abs() < 1e-6); // capped, finite
/// ```
pub fn coherence_weights(gamma2: &[f64]) -> Vec<f64> {
    gamma2
        .iter()
        .map(|&g| {
            let g = g.clamp(0.0, MAX_WEIGHTED_COHERENCE);
            g / (1.0 - g)
        })
        .collect()
}

/// `|G_fit − G|/|G|` (%) at `omega` (rad/s), `G` the FRF's (interpolated) response.
pub fn error_pct_at(model: &FittedModel, frf: &Frf, omega: f64) -> f64 {
    let g = frf.response(omega);
    100.0 * (model.response(omega) - g).norm() / g.norm()
}

/// What a method that needed a state space used for a measured block: its fitted model
/// and the model's error against the data (serialised as a result's `plant_model`).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ModelUse {
    /// `"fitted"`: vector fitting of the measured data.
    pub kind: &'static str,
    /// The measured block (its file).
    pub block: String,
    pub order: usize,
    /// The fit's input delay (s).
    pub delay_s: f64,
    /// Weighted RMS of `|G_fit − G|/|G|` over the samples (%).
    pub rms_error_pct: f64,
    /// Largest `|G_fit − G|/|G|` over the samples (%).
    pub max_error_pct: f64,
    /// The poles in Hz (`p/2π`: real part, imaginary part), ascending in modulus.
    pub poles_hz: Vec<[f64; 2]>,
    /// `|G_fit − G|/|G|` at the cross-overs the caller names.
    pub error_at_fc: Vec<ErrorAt>,
    /// `|G_fit − G|/|G|` at every measured frequency (design only; absent elsewhere).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error_over_frequency: Option<ErrorCurve>,
}

/// The fit's relative error at one cross-over.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ErrorAt {
    /// Which cross-over (`"linear fc(1)"`, `"cglp fc(κ̄)"`, …).
    pub at: String,
    pub fc_hz: f64,
    pub error_pct: f64,
}

/// The fit's relative error over the measured frequencies.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ErrorCurve {
    pub f_hz: Vec<f64>,
    pub error_pct: Vec<f64>,
}

impl ModelUse {
    /// The use of `model` (fitted to `frf`) with its error at `crossovers` (label, Hz;
    /// those outside the data's range are left out) and, with `curve`, over frequency.
    pub fn new(frf: &Frf, model: &FittedModel, crossovers: &[(&str, f64)], curve: bool) -> Self {
        let (lo, hi) = frf.omega_range();
        Self {
            kind: "fitted",
            block: frf.name.clone(),
            order: model.order(),
            delay_s: model.delay_s,
            rms_error_pct: model.rms_error_pct,
            max_error_pct: model.error_pct.iter().copied().fold(0.0, f64::max),
            poles_hz: model
                .poles()
                .iter()
                .map(|p| {
                    [
                        crate::lti::frequency::hz(p.re),
                        crate::lti::frequency::hz(p.im),
                    ]
                })
                .collect(),
            error_at_fc: crossovers
                .iter()
                .map(|&(at, f)| (at, f, crate::lti::frequency::rad_s(f)))
                .filter(|&(_, f, w)| f.is_finite() && w >= lo && w <= hi)
                .map(|(at, fc_hz, w)| ErrorAt {
                    at: at.to_string(),
                    fc_hz,
                    error_pct: error_pct_at(model, frf, w),
                })
                .collect(),
            error_over_frequency: curve.then(|| ErrorCurve {
                f_hz: model.error_f_hz.clone(),
                error_pct: model.error_pct.clone(),
            }),
        }
    }
}

/// The real basis of one pole (Gustavsen 1999, eq. 9): `1/(s − p)` for a real pole; for a
/// pair, `1/(s − p) + 1/(s − p̄)` and `j/(s − p) − j/(s − p̄)`, whose coefficients are the
/// real and imaginary parts of the residue of `p`.
fn basis(poles: &[Complex64], s: Complex64) -> Vec<Complex64> {
    let j = Complex64::new(0.0, 1.0);
    let mut out = Vec::with_capacity(2 * poles.len());
    for &p in poles {
        if p.im == 0.0 {
            out.push(1.0 / (s - p));
        } else {
            let (a, b) = (1.0 / (s - p), 1.0 / (s - p.conj()));
            out.push(a + b);
            out.push(j * a - j * b);
        }
    }
    out
}

/// The samples of a fit: scaled `s = jω/ω0`, the delay-free response, the row weights
/// (`√weight/|G|`) and the error weights.
struct Samples {
    s: Vec<Complex64>,
    g: Vec<Complex64>,
    row_weight: Vec<f64>,
    weight: Vec<f64>,
    omega0: f64,
    f_hz: Vec<f64>,
}

/// Fits a rational model to `frf` (module doc).
///
/// # Errors
/// A `weights` vector of the wrong length or with a negative, non-finite or all-zero entry;
/// a fixed order outside `1 ..= MAX_LOOP_ORDER` or above the number of samples; a negative
/// or non-finite `delay_s` (each names the field); a least-squares problem that does not
/// solve (degenerate data).
///
/// # Example
/// ```
/// use num_complex::Complex64;
/// use resetshape::lti::frf::Frf;
/// use resetshape::lti::vector_fit::{fit, FitOptions};
/// // 1/(s + 10) sampled from 0.1 to 100 Hz: auto order finds the single real pole.
/// let f: Vec<f64> = (0..60).map(|i| 0.1 * 10f64.powf(i as f64 / 20.0)).collect();
/// let g: Vec<Complex64> = f.iter().map(|f| 1.0 / Complex64::new(10.0, 2.0 * std::f64::consts::PI * f)).collect();
/// let model = fit(&Frf::new("g", &f, &g).unwrap(), &FitOptions::default()).unwrap();
/// assert_eq!(model.order(), 1);
/// assert!((model.poles()[0] - Complex64::new(-10.0, 0.0)).norm() < 1e-8);
/// ```
pub fn fit(frf: &Frf, options: &FitOptions) -> Result<FittedModel> {
    let samples = samples(frf, options)?;
    let k = samples.s.len();
    let max_order = crate::limits::MAX_LOOP_ORDER
        .min(k.saturating_sub(1))
        .max(1);
    match options.order {
        FitOrder::Fixed(n) => {
            if n == 0 || n > crate::limits::MAX_LOOP_ORDER {
                return Err(invalid(
                    "order",
                    format!(
                        "must be \"auto\" or an integer in 1 ..= {}, got {n}",
                        crate::limits::MAX_LOOP_ORDER
                    ),
                ));
            }
            if n >= k {
                return Err(invalid(
                    "order",
                    format!("{n} poles need more than {n} samples; the FRF has {k}"),
                ));
            }
            fit_order(&samples, n, options.delay_s)
        }
        FitOrder::Auto => {
            // `best`: the order that last improved the error by AUTO_MIN_IMPROVEMENT.
            let mut best = fit_order(&samples, 1, options.delay_s)?;
            let mut best_n = 1;
            for n in 2..=max_order {
                if best.rms_error_pct < AUTO_TARGET_RMS_PCT || n > best_n + AUTO_LOOKAHEAD {
                    break;
                }
                let m = fit_order(&samples, n, options.delay_s)?;
                if m.rms_error_pct < (1.0 - AUTO_MIN_IMPROVEMENT) * best.rms_error_pct {
                    best = m;
                    best_n = n;
                }
            }
            Ok(best)
        }
    }
}

fn samples(frf: &Frf, options: &FitOptions) -> Result<Samples> {
    let tau = options.delay_s;
    if !(tau.is_finite() && tau >= 0.0) {
        return Err(invalid(
            "delay_s",
            format!(
                "must be a finite number ≥ 0 s, got {}",
                crate::error::short(tau)
            ),
        ));
    }
    let omega: Vec<f64> = frf.omega().collect();
    let weight = match &options.weights {
        None => vec![1.0; omega.len()],
        Some(w) => {
            if w.len() != omega.len() {
                return Err(invalid(
                    "weights",
                    format!(
                        "has {} entries; the FRF has {} samples",
                        w.len(),
                        omega.len()
                    ),
                ));
            }
            if let Some(i) = w.iter().position(|x| !(x.is_finite() && *x >= 0.0)) {
                return Err(invalid(
                    ("weights".to_string() + &format!("[{i}]")).as_str(),
                    format!("must be finite and ≥ 0, got {}", crate::error::short(w[i])),
                ));
            }
            if w.iter().all(|&x| x == 0.0) {
                return Err(invalid("weights", "are all zero: nothing to fit"));
            }
            w.clone()
        }
    };
    let (lo, hi) = frf.omega_range();
    let omega0 = (lo * hi).sqrt();
    let g: Vec<Complex64> = omega
        .iter()
        .map(|&w| frf.response(w) * Complex64::from_polar(1.0, w * tau))
        .collect();
    Ok(Samples {
        s: omega
            .iter()
            .map(|&w| Complex64::new(0.0, w / omega0))
            .collect(),
        row_weight: g
            .iter()
            .zip(&weight)
            .map(|(g, w)| w.sqrt() / g.norm())
            .collect(),
        g,
        weight,
        omega0,
        f_hz: omega
            .iter()
            .map(|&w| crate::lti::frequency::hz(w))
            .collect(),
    })
}

/// Starting poles (scaled): `n / 2` lightly damped pairs log-spaced over the measured band
/// and, for odd `n`, one real pole at its geometric centre (Gustavsen 1999, §IV).
fn starting_poles(samples: &Samples, n: usize) -> Vec<Complex64> {
    let lo = samples.s[0].im;
    let hi = samples.s[samples.s.len() - 1].im;
    let pairs = n / 2;
    let mut poles = Vec::with_capacity(pairs + 1);
    for i in 0..pairs {
        let t = if pairs == 1 {
            0.5
        } else {
            i as f64 / (pairs - 1) as f64
        };
        let beta = lo * (hi / lo).powf(t);
        poles.push(Complex64::new(-START_DAMPING * beta, beta));
    }
    if n % 2 == 1 {
        poles.push(Complex64::new(-(lo * hi).sqrt(), 0.0));
    }
    poles
}

/// Least squares `min ‖M x − y‖` by SVD (rank-revealing: columns of the basis may be
/// nearly dependent while poles move), after scaling each column to unit norm.
fn least_squares(m: DMatrix<f64>, y: DVector<f64>) -> Result<DVector<f64>> {
    let mut m = m;
    let scale: Vec<f64> = m
        .column_iter()
        .map(|c| {
            let n = c.norm();
            if n > 0.0 {
                1.0 / n
            } else {
                1.0
            }
        })
        .collect();
    for (j, s) in scale.iter().enumerate() {
        m.column_mut(j).scale_mut(*s);
    }
    let svd = m.svd(true, true);
    let tol = 1e-14 * svd.singular_values.max();
    let x = svd
        .solve(&y, tol)
        .map_err(|e| Error::Numerics(format!("vector fitting least squares: {e}")))?;
    if !x.iter().all(|v| v.is_finite()) {
        return Err(Error::Numerics(
            "vector fitting least squares: non-finite solution (degenerate data)".into(),
        ));
    }
    Ok(DVector::from_iterator(
        x.len(),
        x.iter().zip(&scale).map(|(v, s)| v * s),
    ))
}

/// One pole relocation (relaxed, Gustavsen 2006): fits `σ·G ≈ Σ cᵢφᵢ` and
/// `σ = d̃ + Σ c̃ᵢφᵢ` with `Re Σₖ σ(sₖ) = K` (weighted as the data rows), and returns the
/// zeros of σ, flipped into the left half-plane and sorted into real poles and pairs.
fn relocate(samples: &Samples, poles: &[Complex64]) -> Result<Vec<Complex64>> {
    let k = samples.s.len();
    let n: usize = poles.iter().map(|p| if p.im == 0.0 { 1 } else { 2 }).sum();
    // Columns: c (n), c̃ (n), d̃ (1). Rows: Re and Im of every sample, then the relaxation.
    let cols = 2 * n + 1;
    let mut m = DMatrix::<f64>::zeros(2 * k + 1, cols);
    let mut y = DVector::<f64>::zeros(2 * k + 1);
    let mut sigma_sum = vec![0.0; cols];
    for (i, ((&s, &g), &w)) in samples
        .s
        .iter()
        .zip(&samples.g)
        .zip(&samples.row_weight)
        .enumerate()
    {
        let phi = basis(poles, s);
        let mut row = vec![Complex64::new(0.0, 0.0); cols];
        for (j, p) in phi.iter().enumerate() {
            row[j] = w * p;
            row[n + j] = -w * g * p;
            sigma_sum[n + j] += p.re;
        }
        row[2 * n] = -w * g;
        sigma_sum[2 * n] += 1.0;
        for (j, v) in row.iter().enumerate() {
            m[(2 * i, j)] = v.re;
            m[(2 * i + 1, j)] = v.im;
        }
    }
    // The relaxation row, weighted like an average data row (Gustavsen 2006, eq. 8).
    let mean_w: f64 = samples
        .row_weight
        .iter()
        .zip(&samples.g)
        .map(|(w, g)| (w * g).norm())
        .sum::<f64>()
        / k as f64;
    let relax = mean_w / k as f64;
    for (j, v) in sigma_sum.iter().enumerate().skip(n) {
        m[(2 * k, j)] = relax * v;
    }
    y[2 * k] = relax * k as f64;
    let x = least_squares(m.clone(), y.clone())?;
    let mut d = x[2 * n];
    let mut c_tilde: Vec<f64> = x.rows(n, n).iter().copied().collect();
    if d.abs() < 1e-8 {
        // σ's constant vanished: the relaxation degenerates; fix d̃ = 1 (the 1999 form).
        let mut m1 = m.columns(0, 2 * n).into_owned();
        m1 = m1.remove_rows(2 * k, 1);
        let mut y1 = DVector::<f64>::zeros(2 * k);
        for i in 0..k {
            let v = samples.row_weight[i] * samples.g[i];
            y1[2 * i] = v.re;
            y1[2 * i + 1] = v.im;
        }
        let x1 = least_squares(m1, y1)?;
        d = 1.0;
        c_tilde = x1.rows(n, n).iter().copied().collect();
    }
    // Zeros of σ: eigenvalues of A − b c̃ᵀ/d̃ (Gustavsen 1999, eq. A.5).
    let (a, b, _) = real_form(poles);
    let ct = RowDVector::from_iterator(n, c_tilde.iter().map(|v| v / d));
    let h = a - b * ct;
    let z = crate::numerics::eigen::eigenvalues(&h)?;
    Ok(sort_poles(&z))
}

/// Flips unstable roots into the left half-plane, makes near-real roots real and keeps
/// one member (`im > 0`) of each pair; a root on the imaginary axis is given a small
/// damping (a fit with marginal poles has no stable realisation).
fn sort_poles(z: &[Complex64]) -> Vec<Complex64> {
    let mut real = Vec::new();
    let mut upper = Vec::new();
    let mut lower = 0usize;
    for &r in z {
        let scale = r.norm().max(1e-12);
        let re = -(r.re.abs()).max(1e-6 * scale);
        if r.im.abs() <= 1e-9 * scale {
            real.push(Complex64::new(re, 0.0));
        } else if r.im > 0.0 {
            upper.push(Complex64::new(re, r.im));
        } else {
            lower += 1;
        }
    }
    // Eigenvalues of a real matrix come in pairs; if rounding made one member real, the
    // counts still add up: keep the upper members.
    debug_assert!(lower == upper.len() || lower + upper.len() + real.len() == z.len());
    let mut out = real;
    out.extend(upper);
    out
}

/// The residues for fixed poles (σ = 1): weighted least squares of `G ≈ Σ cᵢφᵢ`.
fn residues(samples: &Samples, poles: &[Complex64]) -> Result<Vec<Complex64>> {
    let k = samples.s.len();
    let n: usize = poles.iter().map(|p| if p.im == 0.0 { 1 } else { 2 }).sum();
    let mut m = DMatrix::<f64>::zeros(2 * k, n);
    let mut y = DVector::<f64>::zeros(2 * k);
    for (i, ((&s, &g), &w)) in samples
        .s
        .iter()
        .zip(&samples.g)
        .zip(&samples.row_weight)
        .enumerate()
    {
        for (j, p) in basis(poles, s).iter().enumerate() {
            m[(2 * i, j)] = w * p.re;
            m[(2 * i + 1, j)] = w * p.im;
        }
        y[2 * i] = w * g.re;
        y[2 * i + 1] = w * g.im;
    }
    let x = least_squares(m, y)?;
    let mut out = Vec::with_capacity(poles.len());
    let mut j = 0;
    for p in poles {
        if p.im == 0.0 {
            out.push(Complex64::new(x[j], 0.0));
            j += 1;
        } else {
            out.push(Complex64::new(x[j], x[j + 1]));
            j += 2;
        }
    }
    Ok(out)
}

/// The fit of order `n` on the scaled samples, returned in rad/s.
fn fit_order(samples: &Samples, n: usize, delay_s: f64) -> Result<FittedModel> {
    let mut poles = starting_poles(samples, n);
    for _ in 0..MAX_RELOCATIONS {
        let next = relocate(samples, &poles)?;
        let order: usize = next.iter().map(|p| if p.im == 0.0 { 1 } else { 2 }).sum();
        if order != n {
            // Rounding split a pair; keep the previous poles.
            break;
        }
        let moved = if next.len() == poles.len() {
            let mut a = next.clone();
            let mut b = poles.clone();
            let key = |p: &Complex64, q: &Complex64| {
                (p.im == 0.0)
                    .cmp(&(q.im == 0.0))
                    .then(p.norm().total_cmp(&q.norm()))
            };
            a.sort_by(key);
            b.sort_by(key);
            a.iter()
                .zip(&b)
                .map(|(p, q)| (p - q).norm() / p.norm().max(1e-300))
                .fold(0.0, f64::max)
        } else {
            f64::INFINITY
        };
        poles = next;
        if moved < RELOCATION_TOLERANCE {
            break;
        }
    }
    let res = residues(samples, &poles)?;
    let terms: Vec<PoleResidue> = poles
        .iter()
        .zip(&res)
        .map(|(p, c)| PoleResidue {
            pole: p * samples.omega0,
            residue: c * samples.omega0,
        })
        .collect();
    let error_pct: Vec<f64> = samples
        .s
        .iter()
        .zip(&samples.g)
        .map(|(s, g)| {
            let fit = rational(&terms, s * samples.omega0);
            100.0 * (fit - g).norm() / g.norm()
        })
        .collect();
    let wsum: f64 = samples.weight.iter().sum();
    let rms = (error_pct
        .iter()
        .zip(&samples.weight)
        .map(|(e, w)| w * e * e)
        .sum::<f64>()
        / wsum)
        .sqrt();
    if !rms.is_finite() {
        return Err(Error::Numerics(format!(
            "vector fitting of order {n} gave a non-finite error (degenerate data)"
        )));
    }
    Ok(FittedModel {
        terms,
        delay_s,
        rms_error_pct: rms,
        error_f_hz: samples.f_hz.clone(),
        error_pct,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn sampled(poles_residues: &[PoleResidue], f: &[f64]) -> Frf {
        let g: Vec<Complex64> = f
            .iter()
            .map(|&f| rational(poles_residues, Complex64::new(0.0, 2.0 * PI * f)))
            .collect();
        Frf::new("g", f, &g).unwrap()
    }

    #[test]
    fn recovers_a_real_pole_and_a_pair_from_exact_data() {
        // Reference: the generating poles (the fit of exact data of the true order is exact).
        let truth = [
            PoleResidue {
                pole: Complex64::new(-2.0 * PI * 900.0, 0.0),
                residue: Complex64::new(3e4, 0.0),
            },
            PoleResidue {
                pole: Complex64::new(-40.0, 2.0 * PI * 750.0),
                residue: Complex64::new(-1e3, 5e3),
            },
        ];
        let f: Vec<f64> = (0..200)
            .map(|i| 5.0 * 10f64.powf(i as f64 / 60.0))
            .collect();
        let m = fit(&sampled(&truth, &f), &FitOptions::default()).unwrap();
        assert_eq!(m.order(), 3);
        assert!(m.rms_error_pct() < 1e-6, "{}", m.rms_error_pct());
        let p = m.poles();
        assert!((p[0] - truth[1].pole.conj()).norm() < 1e-6 * p[0].norm());
        assert!((p[1] - truth[1].pole).norm() < 1e-6 * p[1].norm());
        assert!((p[2] - truth[0].pole).norm() < 1e-6 * p[2].norm());
        // The modal realisation has the same response (the closed form Σ c/(s − p)).
        let ss = m.state_space().unwrap();
        let w = 2.0 * PI * 123.0;
        let g = rational(&truth, Complex64::new(0.0, w));
        assert!((ss.response(w).unwrap() - g).norm() < 1e-6 * g.norm());
    }

    #[test]
    fn a_delay_is_a_separate_term() {
        // Reference: 1/(s + 100)·e^{−sτ}; with τ given, the rational part is one pole.
        let tau = 2e-4;
        let f: Vec<f64> = (0..100)
            .map(|i| 1.0 * 10f64.powf(i as f64 / 33.0))
            .collect();
        let g: Vec<Complex64> = f
            .iter()
            .map(|&f| {
                let w = 2.0 * PI * f;
                Complex64::from_polar(1.0, -w * tau) / Complex64::new(100.0, w)
            })
            .collect();
        let frf = Frf::new("g", &f, &g).unwrap();
        let m = fit(
            &frf,
            &FitOptions {
                delay_s: tau,
                ..FitOptions::default()
            },
        )
        .unwrap();
        assert_eq!(m.order(), 1);
        assert!((m.poles()[0].re + 100.0).abs() < 1e-6);
        // At a measured frequency (between samples the FRF is an interpolation).
        assert!(error_pct_at(&m, &frf, 2.0 * PI * f[50]) < 1e-6);
    }

    #[test]
    fn bad_options_name_the_field() {
        let f = [1.0, 2.0, 3.0];
        let g = [Complex64::new(1.0, 0.0); 3];
        let frf = Frf::new("g", &f, &g).unwrap();
        let e = fit(
            &frf,
            &FitOptions {
                weights: Some(vec![1.0, 2.0]),
                ..FitOptions::default()
            },
        )
        .unwrap_err();
        assert!(e.to_string().contains("weights"), "{e}");
        let e = fit(
            &frf,
            &FitOptions {
                order: FitOrder::Fixed(0),
                ..FitOptions::default()
            },
        )
        .unwrap_err();
        assert!(e.to_string().contains("order"), "{e}");
    }
}
