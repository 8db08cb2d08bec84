//! Fitting hysteresis models to measured loops (docs/method.md §8).
//!
//! - [`fit_pi`]: Prandtl–Ishlinskii weights on an equally spaced threshold grid, its
//!   number of plays chosen from the data ([`PiFitOptions`], "How many plays" in
//!   docs/method.md §8) unless given, by non-negative least squares (Lawson & Hanson, *Solving Least Squares Problems*, 1974,
//!   ch. 23, algorithm NNLS) with a free output offset. Non-negative weights make the
//!   model invertible whenever the linear weight is > 0 (Kuhnen 2003).
//! - [`fit_bouc_wen`]: Bouc–Wen parameters by nonlinear least squares (Levenberg–Marquardt
//!   with Marquardt's diagonal scaling and Nielsen's damping update, Madsen, Nielsen &
//!   Tingleff, *Methods for non-linear least squares problems*, DTU 2004, Alg. 3.16;
//!   central-difference Jacobian), from a few starting points.
//!
//! Every loop is simulated from the model's demagnetised state, taken at the first input
//! sample of the first loop (`input_offset`): loops are expected to start from rest at the
//! same input, as a measurement of several travel ranges from 0 V does.

use nalgebra::{DMatrix, DVector};
use serde::Serialize;

use super::bouc_wen::{BoucWenModel, BoucWenParameters};
use super::loops::MeasuredLoop;
use super::operator::{Hysteresis, SignalUnit};
use super::prandtl_ishlinskii::{play, PiModel, PiParameters, RESOLUTION_CELLS};
use crate::error::{invalid, Error, Result};

/// Options of [`fit_pi`].
///
/// # How many plays (`n_thresholds = None`, the default)
/// The largest slope along the loop of amplitude `A` is `w0` plus the weights of the plays
/// with `r_i < A` ([`super::slopes`]), so a fit resolves `A` only when its thresholds are
/// fine near and below it. The automatic choice spaces the thresholds `h = R/N` at most
/// `A_min / FIT_CELLS` apart, `A_min` the smallest amplitude to resolve: the smallest loop
/// amplitude in the data (half the input span of its smallest loop) and
/// `resolve_amplitude_v` when given. `N = ⌈FIT_CELLS · R / A_min⌉`, at least
/// [`MIN_AUTO_PLAYS`], at most [`crate::limits::MAX_AUTO_PLAYS`], the work bound
/// [`crate::limits::max_pi_fit_plays`] and fewer unknowns than samples; when a cap stops
/// it short, the report says so in its `warnings`. The fit's residual is reported, not used
/// to stop: on the synthetic data it reaches the noise at 80 plays (RMS 0.0570 µm with 20,
/// 0.0501 with 80, 0.0500 with 160), where the resolution rule also stops, but on a
/// noise-free stage it keeps falling, and on a noisy one it can stop falling before the
/// small amplitudes' slopes are resolved.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PiFitOptions {
    /// Number `N` of play operators (besides the linear term); `None`: chosen from the data
    /// (above).
    pub n_thresholds: Option<usize>,
    /// Largest threshold `R` (V); thresholds are `r_i = i·R/N`, `i = 1..N`. Default: half
    /// the largest input span of any loop, beyond which a play only moves on first loading.
    pub max_threshold_v: Option<f64>,
    /// The smallest amplitude (V) the model will be asked about, when known (e.g. the
    /// half travel ranges of `[uncertainty]`): the automatic choice resolves it as well as
    /// the smallest loop amplitude. Ignored with an explicit `n_thresholds`.
    pub resolve_amplitude_v: Option<f64>,
}

impl PiFitOptions {
    /// Exactly `n` plays (no automatic choice).
    pub fn with_plays(n: usize) -> Self {
        Self {
            n_thresholds: Some(n),
            ..Self::default()
        }
    }
}

/// Fewest plays of the automatic choice (the former fixed default).
pub const MIN_AUTO_PLAYS: usize = 20;

/// Threshold gaps per smallest amplitude of the automatic choice: twice
/// [`RESOLUTION_CELLS`], so the fit's resolution ([`PiModel::resolution_v`]) is half the
/// smallest amplitude it must resolve. The margin is for plays of the stage that sit just
/// below an amplitude: the fit splits such a play between the grid points around it, and
/// the share above the amplitude drops out of that loop's largest slope. Measured on the
/// generated stages of tests/it/hysteresis_resolution.rs: with 8 gaps the worst slope
/// bound was 5.7 % off (a play 0.24 V below the 7.5 V asked about, gaps 0.625 V).
pub const FIT_CELLS: f64 = 2.0 * RESOLUTION_CELLS;

/// The threshold grid a PI fit used, and why ([`PiFitOptions`]).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlayGrid {
    /// Number of plays (all of them).
    pub plays: usize,
    /// Of those, the automatic fit's plays above `R`, `R/8` apart, which move only on the
    /// first loading from rest ([`fit_pi`]); 0 with an explicit number of plays.
    pub first_loading_plays: usize,
    /// `h = R/N` (V) of the `N` plays up to `R`.
    pub threshold_spacing_v: f64,
    /// The largest threshold `R` (V).
    pub max_threshold_v: f64,
    /// The smallest amplitude the grid resolves (V; [`PiModel::resolution_v`]).
    pub resolution_v: f64,
    /// Half the input span of the smallest loop in the data (V).
    pub smallest_loop_amplitude_v: f64,
    /// The amplitude asked about that the choice had to resolve too (V), when given.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub resolve_amplitude_v: Option<f64>,
    /// `automatic` or `explicit`.
    pub chosen: String,
    /// Why this many plays.
    pub reason: String,
}

/// Options of [`fit_bouc_wen`].
#[derive(Debug, Clone, PartialEq)]
pub struct BoucWenFitOptions {
    /// The exponent `n ≥ 1`, held fixed (the fit is poorly conditioned in `n`). Default 1.
    pub exponent: f64,
    /// Levenberg–Marquardt iterations per starting point. Default 200.
    pub max_iterations: usize,
}

impl Default for BoucWenFitOptions {
    fn default() -> Self {
        Self {
            exponent: 1.0,
            max_iterations: 200,
        }
    }
}

/// Fit quality on one loop. Errors are `model − measured`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LoopFit {
    pub range: String,
    pub samples: usize,
    /// The loop's measured peak-to-peak displacement (µm).
    pub peak_to_peak_um: f64,
    pub rms_error_um: f64,
    pub max_error_um: f64,
    /// `rms_error_um` in % of `peak_to_peak_um`.
    pub rms_error_pct: f64,
    /// `max_error_um` in % of `peak_to_peak_um`.
    pub max_error_pct: f64,
}

/// Fit quality of a model on every loop, and over all samples.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FitReport {
    /// `prandtl_ishlinskii` or `bouc_wen`.
    pub model: String,
    /// Number of fitted parameters.
    pub parameters: usize,
    pub loops: Vec<LoopFit>,
    /// RMS error over all samples of all loops (µm).
    pub rms_error_um: f64,
    /// Largest absolute error over all loops (µm).
    pub max_error_um: f64,
    /// Prandtl–Ishlinskii only: the threshold grid and why.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub play_grid: Option<PlayGrid>,
    /// What the user should know about the fit (e.g. a grid too coarse for the smallest
    /// loop); empty when nothing.
    pub warnings: Vec<String>,
}

/// Evaluates `model` on every loop (reset before each). Reference for the errors: the
/// measured `y_um`.
pub fn fit_report(
    model_name: &str,
    parameters: usize,
    model: &mut dyn Hysteresis,
    loops: &[MeasuredLoop],
) -> FitReport {
    let mut all_sq = 0.0;
    let mut all_n = 0usize;
    let mut all_max: f64 = 0.0;
    let per_loop = loops
        .iter()
        .map(|l| {
            let y_model = model.simulate(&l.u_v);
            let errors: Vec<f64> = y_model.iter().zip(&l.y_um).map(|(m, y)| m - y).collect();
            let sq: f64 = errors.iter().map(|e| e * e).sum();
            let max = errors.iter().fold(0.0_f64, |m, e| m.max(e.abs()));
            all_sq += sq;
            all_n += errors.len();
            all_max = all_max.max(max);
            let rms = (sq / errors.len() as f64).sqrt();
            let pp = l.peak_to_peak_um();
            let pct = |x: f64| if pp > 0.0 { 100.0 * x / pp } else { f64::NAN };
            LoopFit {
                range: l.range.clone(),
                samples: errors.len(),
                peak_to_peak_um: pp,
                rms_error_um: rms,
                max_error_um: max,
                rms_error_pct: pct(rms),
                max_error_pct: pct(max),
            }
        })
        .collect();
    FitReport {
        model: model_name.to_string(),
        parameters,
        loops: per_loop,
        rms_error_um: (all_sq / all_n.max(1) as f64).sqrt(),
        max_error_um: all_max,
        play_grid: None,
        warnings: Vec::new(),
    }
}

fn check_loops(loops: &[MeasuredLoop], unknowns: usize) -> Result<(f64, f64)> {
    if loops.is_empty() {
        return Err(invalid("loops", "no loop to fit"));
    }
    let samples: usize = loops.iter().map(|l| l.u_v.len()).sum();
    if samples <= unknowns {
        return Err(invalid(
            "loops",
            format!("{samples} samples are too few for {unknowns} unknowns"),
        ));
    }
    let half_span = loops.iter().map(|l| l.input_span_v()).fold(0.0, f64::max) / 2.0;
    if half_span.is_nan() || half_span <= 0.0 {
        return Err(invalid(
            "loops.u_v",
            "the input is constant; there is no loop to fit",
        ));
    }
    Ok((loops[0].u_v[0], half_span))
}

/// Half the input span of the smallest loop that moves (V); `None` if none does.
fn smallest_loop_amplitude(loops: &[MeasuredLoop]) -> Option<f64> {
    loops
        .iter()
        .map(|l| l.input_span_v() / 2.0)
        .filter(|a| a.is_finite() && *a > 0.0)
        .min_by(f64::total_cmp)
}

/// The number of plays of a fit of `rows` samples with largest threshold `r_max`, and why,
/// with the warnings it gives ([`PiFitOptions`]).
fn choose_plays(
    loops: &[MeasuredLoop],
    options: &PiFitOptions,
    rows: usize,
    r_max: f64,
) -> Result<(usize, String, Vec<String>)> {
    let a_data = smallest_loop_amplitude(loops).unwrap_or(r_max);
    let mut warnings = Vec::new();
    if let Some(n) = options.n_thresholds {
        if n == 0 {
            return Err(invalid("n_thresholds", "must be >= 1"));
        }
        crate::limits::count("n_thresholds", n, 1, crate::limits::MAX_PLAYS)?;
        crate::limits::pi_fit_work("n_thresholds", rows, n)?;
        let resolution = RESOLUTION_CELLS * r_max / n as f64;
        if resolution > a_data * (1.0 + 1e-9) {
            let needed = (FIT_CELLS * r_max / a_data).ceil();
            warnings.push(format!(
                "{n} plays ({:.4} V apart) resolve amplitudes from {resolution:.4} V, above the \
                 smallest loop amplitude in the data ({a_data:.4} V): slopes and gains below \
                 {resolution:.4} V are not resolved; about {needed} plays would resolve it \
                 (or leave the number of plays to the fit)",
                r_max / n as f64
            ));
        }
        return Ok((n, format!("explicit: {n} plays as asked"), warnings));
    }
    if let Some(a) = options.resolve_amplitude_v {
        crate::error::positive("resolve_amplitude_v", a)?;
    }
    let a_min = options
        .resolve_amplitude_v
        .map_or(a_data, |a| a.min(a_data));
    let what = if a_min < a_data {
        format!("the smallest amplitude asked about, {a_min:.4} V")
    } else {
        format!("the smallest loop amplitude in the data, {a_data:.4} V")
    };
    let wanted = (FIT_CELLS * r_max / a_min).ceil();
    let caps = [
        (
            crate::limits::MAX_AUTO_PLAYS,
            "the automatic choice's limit MAX_AUTO_PLAYS",
        ),
        (
            crate::limits::max_pi_fit_plays(rows),
            "the work bound on samples × plays (MAX_PI_FIT_ENTRIES, MAX_PI_FIT_WORK)",
        ),
        (rows.saturating_sub(3).max(1), "the number of samples"),
    ];
    let (cap, why_cap) = caps
        .iter()
        .min_by_key(|c| c.0)
        .copied()
        .unwrap_or((crate::limits::MAX_AUTO_PLAYS, ""));
    let lowest = MIN_AUTO_PLAYS.min(cap);
    let n = if wanted.is_finite() && wanted <= cap as f64 {
        (wanted as usize).max(lowest)
    } else {
        cap
    };
    let spacing = r_max / n as f64;
    let reason = if (n as f64) < wanted {
        let resolution = RESOLUTION_CELLS * spacing;
        warnings.push(format!(
            "resolving {what} needs about {wanted} plays, capped at {n} by {why_cap}: the fit \
             resolves amplitudes from {resolution:.4} V only; give --plays to choose, or fit \
             fewer samples"
        ));
        format!(
            "automatic: {n} plays {spacing:.4} V apart, capped by {why_cap} (resolving {what} \
             needs {wanted})"
        )
    } else if n as f64 > wanted {
        format!(
            "automatic: {n} plays {spacing:.4} V apart, the fewest the fit uses \
             (MIN_AUTO_PLAYS); spacing at most 1/{FIT_CELLS} of {what} needs only {wanted}"
        )
    } else {
        format!("automatic: {n} plays {spacing:.4} V apart, at most 1/{FIT_CELLS} of {what}")
    };
    Ok((n, reason, warnings))
}

/// Fits a Prandtl–Ishlinskii model (V → µm) to the loops: thresholds `r_i = i·R/N` (`N`
/// given or chosen from the data, [`PiFitOptions`]), weights `w0 … wN ≥ 0` by NNLS, output
/// offset free (eliminated by centring the regressors). Returns the model and its
/// [`FitReport`] (with its [`PlayGrid`]). Errors on empty or constant data, on an explicit
/// `N` outside `1 ..= MAX_PLAYS` or beyond the work bound ([`crate::limits::pi_fit_work`],
/// naming `n_thresholds`), and when the fit gives `w0 = 0` (a model that cannot be
/// inverted).
pub fn fit_pi(loops: &[MeasuredLoop], options: &PiFitOptions) -> Result<(PiModel, FitReport)> {
    if options.n_thresholds == Some(0) {
        return Err(invalid("n_thresholds", "must be >= 1"));
    }
    let (input_offset, half_span) = check_loops(loops, 3)?;
    let r_max = match options.max_threshold_v {
        Some(r) => crate::error::positive("max_threshold_v", r)?,
        None => half_span,
    };
    let rows: usize = loops.iter().map(|l| l.u_v.len()).sum();
    let tail = if options.n_thresholds.is_none() && options.max_threshold_v.is_none() {
        first_loading_thresholds(loops, input_offset, r_max)
    } else {
        Vec::new()
    };
    let (wanted, mut reason, mut warnings) = choose_plays(loops, options, rows, r_max)?;
    // the first-loading plays count towards the work bound
    let wanted = wanted.min(
        crate::limits::max_pi_fit_plays(rows)
            .saturating_sub(tail.len())
            .max(1),
    );
    let mut n = wanted;
    let mut model = loop {
        check_loops(loops, n + tail.len() + 2)?;
        let mut thresholds: Vec<f64> = (1..=n).map(|i| i as f64 * r_max / n as f64).collect();
        thresholds.extend(&tail);
        match fit_pi_on_grid(loops, thresholds, input_offset, rows) {
            Ok(m) => break m,
            // the automatic choice falls back to coarser grids (halving, down to
            // MIN_AUTO_PLAYS) when a fine one gives w0 = 0 (e.g. on Bouc–Wen loops)
            Err(Error::Numerics(e))
                if options.n_thresholds.is_none() && n > MIN_AUTO_PLAYS && e.contains("w0 = 0") =>
            {
                n = (n / 2).max(MIN_AUTO_PLAYS);
            }
            Err(e) => return Err(e),
        }
    };
    if n < wanted {
        let resolution = RESOLUTION_CELLS * r_max / n as f64;
        warnings.push(format!(
            "the fit with {wanted} plays gave linear weight w0 = 0 (no inverse), so it uses \
             {n} plays: it resolves amplitudes from {resolution:.4} V only"
        ));
        reason = format!("{reason}; fell back to {n} plays (w0 = 0 with finer grids)");
    }
    let mut report = fit_report("prandtl_ishlinskii", n + tail.len() + 2, &mut model, loops);
    report.play_grid = Some(PlayGrid {
        plays: n + tail.len(),
        first_loading_plays: tail.len(),
        threshold_spacing_v: r_max / n as f64,
        max_threshold_v: r_max,
        resolution_v: model.resolution_v(),
        smallest_loop_amplitude_v: smallest_loop_amplitude(loops).unwrap_or(half_span),
        resolve_amplitude_v: options
            .n_thresholds
            .is_none()
            .then_some(options.resolve_amplitude_v)
            .flatten(),
        chosen: if options.n_thresholds.is_some() {
            "explicit"
        } else {
            "automatic"
        }
        .to_string(),
        reason,
    });
    report.warnings = warnings;
    Ok((model, report))
}

/// Thresholds of the automatic fit above `r_max` (half the largest input span): plays
/// there move only on the first loading from rest (up to the largest excursion
/// `max |u − u_off|`), and without them the fit bends `w0` and the small plays to imitate
/// that loading (measured on a stage with plays up to 60 V and loops up to 100 V: `w0`
/// 7 % low). `r_max + k·r_max/RESOLUTION_CELLS` below the largest excursion.
fn first_loading_thresholds(loops: &[MeasuredLoop], input_offset: f64, r_max: f64) -> Vec<f64> {
    let excursion = loops
        .iter()
        .flat_map(|l| l.u_v.iter())
        .map(|u| (u - input_offset).abs())
        .fold(0.0_f64, f64::max);
    let step = r_max / RESOLUTION_CELLS;
    (1..)
        .map(|k| r_max + k as f64 * step)
        .take_while(|r| *r < excursion * (1.0 - 1e-9))
        .take(4 * RESOLUTION_CELLS as usize)
        .collect()
}

/// The NNLS fit on the thresholds `thresholds` ([`fit_pi`]); errors (`Numerics`, naming
/// `w0 = 0`) when the linear weight comes out 0.
fn fit_pi_on_grid(
    loops: &[MeasuredLoop],
    thresholds: Vec<f64>,
    input_offset: f64,
    rows: usize,
) -> Result<PiModel> {
    let n = thresholds.len();

    // Regressors: column 0 = v (linear term), column i = F_{r_i}[v]; one row per sample.
    let mut phi = DMatrix::<f64>::zeros(rows, n + 1);
    let mut y = DVector::<f64>::zeros(rows);
    let mut row = 0;
    for l in loops {
        let mut state = vec![0.0; n];
        for (&u, &ym) in l.u_v.iter().zip(&l.y_um) {
            let v = u - input_offset;
            phi[(row, 0)] = v;
            for (i, z) in state.iter_mut().enumerate() {
                *z = play(v, thresholds[i], *z);
                phi[(row, i + 1)] = *z;
            }
            y[row] = ym;
            row += 1;
        }
    }
    let column_means = phi.row_mean();
    let y_mean = y.mean();
    for j in 0..=n {
        let m = column_means[j];
        phi.column_mut(j).add_scalar_mut(-m);
    }
    let y_centred = y.add_scalar(-y_mean);
    let w = nnls(&phi, &y_centred)?;
    let output_offset = y_mean - column_means.transpose().dot(&w);
    if w[0].is_nan() || w[0] <= 0.0 {
        return Err(Error::Numerics(
            "Prandtl-Ishlinskii fit gave linear weight w0 = 0, so the model has no inverse; \
             use fewer or smaller thresholds (max_threshold_v)"
                .into(),
        ));
    }
    PiModel::new(PiParameters {
        thresholds,
        weights: w.iter().skip(1).cloned().collect(),
        linear_weight: w[0],
        input_offset,
        output_offset,
        input_unit: SignalUnit::Volt,
        output_unit: SignalUnit::Micrometre,
    })
}

/// Non-negative least squares `min ‖A x − b‖₂` subject to `x ≥ 0`, by the active-set
/// algorithm of Lawson & Hanson (1974, ch. 23). `A` is first reduced to its `n×n` triangular
/// QR factor (`‖Ax − b‖² = ‖Rx − Qᵀb‖² + const`, for `m ≥ n`), so the iterations work on a
/// small system without squaring the condition number; the subproblems are solved by SVD.
pub fn nnls(a: &DMatrix<f64>, b: &DVector<f64>) -> Result<DVector<f64>> {
    let (m, n) = a.shape();
    if b.len() != m {
        return Err(invalid(
            "nnls.b",
            format!("has {} rows, A has {m}", b.len()),
        ));
    }
    if a.iter().chain(b.iter()).any(|x| !x.is_finite()) {
        return Err(invalid("nnls", "A and b must be finite"));
    }
    let (a, b) = if m > n {
        let qr = a.clone().qr();
        let mut qtb = b.clone();
        qr.q_tr_mul(&mut qtb);
        (qr.r(), qtb.rows(0, n).into_owned())
    } else {
        (a.clone(), b.clone())
    };
    let scale = a
        .iter()
        .fold(0.0_f64, |s, x| s.max(x.abs()))
        .max(f64::MIN_POSITIVE);
    let tol = 10.0 * f64::EPSILON * scale * scale * (m.max(n) as f64);

    let mut x = DVector::<f64>::zeros(n);
    let mut passive = vec![false; n];
    let solve_passive = |passive: &[bool]| -> DVector<f64> {
        let idx: Vec<usize> = (0..n).filter(|&j| passive[j]).collect();
        let sub = a.select_columns(&idx);
        let svd = sub.svd(true, true);
        let smax = svd.singular_values.max();
        let sol = svd
            .solve(&b, 1e-13 * smax)
            .unwrap_or_else(|_| DVector::zeros(idx.len()));
        let mut s = DVector::zeros(n);
        for (k, &j) in idx.iter().enumerate() {
            s[j] = sol[k];
        }
        s
    };
    let mut gradient = a.tr_mul(&(&b - &a * &x));
    for _outer in 0..(3 * n + 10) {
        let candidate = (0..n)
            .filter(|&j| !passive[j])
            .max_by(|&i, &j| gradient[i].total_cmp(&gradient[j]));
        let Some(t) = candidate else { break };
        if gradient[t] <= tol {
            break;
        }
        passive[t] = true;
        let mut converged_inner = false;
        for _inner in 0..(3 * n + 10) {
            let s = solve_passive(&passive);
            let feasible = (0..n).filter(|&j| passive[j]).all(|j| s[j] > 0.0);
            if feasible {
                x = s;
                converged_inner = true;
                break;
            }
            // step back to the boundary of the feasible set, drop the variables that hit it
            let mut alpha = f64::INFINITY;
            for j in (0..n).filter(|&j| passive[j] && s[j] <= 0.0) {
                alpha = alpha.min(x[j] / (x[j] - s[j]));
            }
            if !alpha.is_finite() {
                alpha = 0.0;
            }
            x += (s - &x) * alpha;
            for j in 0..n {
                if passive[j] && x[j] <= f64::EPSILON * scale {
                    passive[j] = false;
                    x[j] = 0.0;
                }
            }
        }
        if !converged_inner {
            return Err(Error::Numerics("NNLS: inner loop did not converge".into()));
        }
        gradient = a.tr_mul(&(&b - &a * &x));
    }
    Ok(x)
}

/// Fits a Bouc–Wen model (V → µm) with the exponent held at `options.exponent`:
/// parameters `y_off, a, A, β, γ` by Levenberg–Marquardt on all samples of all loops,
/// from three starting points (β:γ = 1:1, 1:4, 4:1 around the input's half span); keeps the
/// best. Returns the model and its [`FitReport`].
pub fn fit_bouc_wen(
    loops: &[MeasuredLoop],
    options: &BoucWenFitOptions,
) -> Result<(BoucWenModel, FitReport)> {
    let exponent = options.exponent;
    if !(exponent.is_finite() && exponent >= 1.0) {
        return Err(invalid("exponent", format!("must be >= 1, got {exponent}")));
    }
    let (input_offset, half_span) = check_loops(loops, 6)?;

    // Linear regression y ≈ c + g·v as the scale of the starting points.
    let (mut su, mut sy, mut suu, mut suy, mut count) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for l in loops {
        for (&u, &y) in l.u_v.iter().zip(&l.y_um) {
            let v = u - input_offset;
            su += v;
            sy += y;
            suu += v * v;
            suy += v * y;
            count += 1.0;
        }
    }
    let g = (count * suy - su * sy) / (count * suu - su * su);
    let c = (sy - g * su) / count;
    let z_scale = (0.3 * g * half_span).abs().max(1e-12);

    let build = |p: &DVector<f64>| -> Result<BoucWenModel> {
        BoucWenModel::new(BoucWenParameters {
            linear_gain: p[1],
            hysteretic_gain: p[2],
            beta: p[3],
            gamma: p[4],
            exponent,
            input_offset,
            output_offset: p[0],
            input_unit: SignalUnit::Volt,
            output_unit: SignalUnit::Micrometre,
        })
    };
    let total: usize = loops.iter().map(|l| l.u_v.len()).sum();
    let residual = |p: &DVector<f64>| -> DVector<f64> {
        let Ok(mut model) = build(p) else {
            return DVector::from_element(total, f64::INFINITY);
        };
        let mut r = Vec::with_capacity(total);
        for l in loops {
            let y_model = model.simulate(&l.u_v);
            r.extend(y_model.iter().zip(&l.y_um).map(|(m, y)| m - y));
        }
        DVector::from_vec(r)
    };

    let mut best: Option<(DVector<f64>, f64)> = None;
    for (b_share, g_share) in [(0.5, 0.5), (0.2, 0.8), (0.8, 0.2)] {
        let k = 1.0 / (half_span * z_scale.powf(exponent - 1.0));
        let p0 = DVector::from_vec(vec![c, g, 0.3 * g, b_share * k, g_share * k]);
        let (p, cost) = levenberg_marquardt(&residual, p0, options.max_iterations);
        if cost.is_finite() && best.as_ref().is_none_or(|(_, c)| cost < *c) {
            best = Some((p, cost));
        }
    }
    let (p, _) = best.ok_or_else(|| {
        Error::Numerics("Bouc-Wen fit: no starting point gave a finite error".into())
    })?;
    let mut model = build(&p)?;
    let report = fit_report("bouc_wen", 5, &mut model, loops);
    Ok((model, report))
}

/// Levenberg–Marquardt on `½‖r(p)‖²` with a central-difference Jacobian; Marquardt's
/// scaling `(JᵀJ + μ·diag(JᵀJ)) δ = −Jᵀr` and Nielsen's update of `μ` (Madsen, Nielsen &
/// Tingleff 2004, §3.2). Returns the best parameters and their cost `½‖r‖²` (∞ if never
/// finite).
fn levenberg_marquardt(
    residual: &dyn Fn(&DVector<f64>) -> DVector<f64>,
    mut p: DVector<f64>,
    max_iterations: usize,
) -> (DVector<f64>, f64) {
    let cost_of = |r: &DVector<f64>| {
        let c = 0.5 * r.norm_squared();
        if c.is_finite() {
            c
        } else {
            f64::INFINITY
        }
    };
    let mut r = residual(&p);
    let mut cost = cost_of(&r);
    if !cost.is_finite() {
        return (p, cost);
    }
    let np = p.len();
    let m = r.len();
    let jacobian = |p: &DVector<f64>| -> DMatrix<f64> {
        let mut j = DMatrix::zeros(m, np);
        for k in 0..np {
            let h = 1e-6 * p[k].abs().max(1e-9);
            let mut plus = p.clone();
            plus[k] += h;
            let mut minus = p.clone();
            minus[k] -= h;
            let d = (residual(&plus) - residual(&minus)) / (2.0 * h);
            j.set_column(k, &d);
        }
        j
    };
    let mut jac = jacobian(&p);
    let mut mu = -1.0;
    let mut nu = 2.0;
    for _ in 0..max_iterations {
        let jtj = jac.tr_mul(&jac);
        let g = jac.tr_mul(&r);
        if !jtj.iter().chain(g.iter()).all(|x| x.is_finite()) {
            break;
        }
        if mu < 0.0 {
            mu = 1e-3;
        }
        let diag: DVector<f64> = jtj.diagonal().map(|d| d.max(1e-12 * jtj.diagonal().max()));
        let mut lhs = jtj.clone();
        for k in 0..np {
            lhs[(k, k)] += mu * diag[k];
        }
        let Some(delta) = lhs.cholesky().map(|ch| ch.solve(&(-&g))) else {
            mu *= nu;
            nu *= 2.0;
            continue;
        };
        if delta.norm() <= 1e-12 * (p.norm() + 1e-12) {
            break;
        }
        let p_new = &p + &delta;
        let r_new = residual(&p_new);
        let cost_new = cost_of(&r_new);
        // predicted reduction of the quadratic model: ½ δᵀ(μ·D δ − g)
        let predicted = 0.5 * delta.dot(&(diag.component_mul(&delta) * mu - &g));
        let rho = (cost - cost_new) / predicted;
        if cost_new < cost && rho > 0.0 {
            let relative = (cost - cost_new) / cost.max(f64::MIN_POSITIVE);
            p = p_new;
            r = r_new;
            cost = cost_new;
            jac = jacobian(&p);
            mu *= (1.0_f64 / 3.0).max(1.0 - (2.0 * rho - 1.0).powi(3));
            nu = 2.0;
            if relative < 1e-12 {
                break;
            }
        } else {
            mu *= nu;
            nu *= 2.0;
            if mu > 1e16 {
                break;
            }
        }
    }
    (p, cost)
}

#[cfg(test)]
mod tests {
    use super::*;

    // Reference: a 3×2 NNLS problem solved by hand. Unconstrained LS of
    // A = [[1,0],[0,1],[1,1]], b = [1,-1,0] gives x = (1,-1); with x ≥ 0 the optimum is
    // x2 = 0 and x1 = argmin (x1−1)² + x1² = 0.5.
    #[test]
    fn nnls_matches_hand_solution() {
        let a = DMatrix::from_row_slice(3, 2, &[1.0, 0.0, 0.0, 1.0, 1.0, 1.0]);
        let b = DVector::from_vec(vec![1.0, -1.0, 0.0]);
        let x = nnls(&a, &b).unwrap();
        assert!((x[0] - 0.5).abs() < 1e-12 && x[1] == 0.0, "{x}");
    }

    // Reference: the KKT conditions of NNLS (x ≥ 0, gradient Aᵀ(b − Ax) ≤ 0 where x = 0 and
    // = 0 where x > 0), checked on a random 50×8 problem.
    #[test]
    fn nnls_satisfies_kkt_on_random_problem() {
        let mut seed = 12345u64;
        let mut rnd = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let a = DMatrix::from_fn(50, 8, |_, _| rnd());
        let b = DVector::from_fn(50, |_, _| rnd());
        let x = nnls(&a, &b).unwrap();
        let g = a.tr_mul(&(&b - &a * &x));
        for j in 0..8 {
            assert!(x[j] >= 0.0);
            if x[j] > 0.0 {
                assert!(g[j].abs() < 1e-10, "g[{j}] = {}", g[j]);
            } else {
                assert!(g[j] < 1e-10, "g[{j}] = {}", g[j]);
            }
        }
    }
}
