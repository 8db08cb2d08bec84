//! Closed-loop higher-order sensitivities and the pseudo-sensitivities
//! (docs/method.md §5, paper eq. 17a–c).
//!
//! The loop is `k · pre · R · post` with the reset element `R` anywhere in the chain
//! (`pre` maps the error to the reset input, `post` the reset output to the plant
//! output; `k = KP·κ`). For a reference `r = sin ωt`:
//! - first harmonic: `𝓛1 = k·pre·H1·post`, `𝒮1 = 1/(1+𝓛1)`, `𝒯1 = 𝓛1/(1+𝓛1)`;
//! - the reset input is `v ≈ |pre 𝒮1| sin(ωt + ∠(pre 𝒮1))`, so by homogeneity the reset
//!   output's n-th harmonic is `Hn(ω)·|v| e^{jn∠v}`; it travels through `post` at `nω`
//!   and around the loop with the base-linear sensitivity `S_bl(jnω)`:
//!   `𝒯n = S_bl(jnω)·k·post(jnω)·Hn(ω)·(pre 𝒮1)ⁿ/|pre 𝒮1|ⁿ⁻¹`, `𝒮n = −𝒯n` (n odd).
//!
//! With the reset element first (`pre` = 1) this is the paper's eq. (17) (Saikumar,
//! Heinen, HosseinNia 2021); the factor `(pre/|pre|)ⁿ⁻¹` is the paper's `(R/|R|)ⁿ⁻¹`.
//! This is the HOSIDF closed-loop *approximation*: the higher harmonics fed back into the
//! reset input are assumed not to move its zero crossings. The pseudo-sensitivity is
//! `|𝒮∞(ω)| = max_t |Σn |𝒮n| sin(nωt + ∠𝒮n)|` over one period (eq. 17c), found on
//! `samples_per_period` points and refined by a parabola through the best three.

use num_complex::Complex64;
use serde::Serialize;
use std::f64::consts::PI;

use crate::closed_loop::block::Chain;
use crate::error::{invalid, Error, Result};
use crate::lti::frequency::hz;
use crate::lti::transfer_function::TransferFunction;
use crate::reset::hosidf::Workspace;
use crate::reset::shaped::hosidf_with_trigger;

/// Harmonics and time resolution of the pseudo-sensitivity.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct HarmonicSettings {
    /// Highest harmonic used (odd): 21 by default.
    pub max_harmonic: usize,
    /// Time samples per period for the maximum over t: 256 by default.
    pub samples_per_period: usize,
}

impl Default for HarmonicSettings {
    fn default() -> Self {
        Self {
            max_harmonic: 21,
            samples_per_period: 256,
        }
    }
}

impl HarmonicSettings {
    pub fn new(max_harmonic: usize, samples_per_period: usize) -> Result<Self> {
        if max_harmonic == 0 || max_harmonic.is_multiple_of(2) {
            return Err(invalid(
                "harmonics",
                format!("must be odd and >= 1, got {max_harmonic}"),
            ));
        }
        crate::limits::count("harmonics", max_harmonic, 1, crate::limits::MAX_HARMONICS)?;
        crate::limits::count(
            "samples_per_period",
            samples_per_period,
            16,
            crate::limits::MAX_SAMPLES_PER_PERIOD,
        )?;
        Ok(Self {
            max_harmonic,
            samples_per_period,
        })
    }
}

/// Closed-loop describing functions at one frequency.
#[derive(Debug, Clone, PartialEq)]
pub struct ClosedLoopPoint {
    pub omega: f64,
    /// `𝓛1`, `𝒮1`, `𝒯1`.
    pub l1: Complex64,
    pub s1: Complex64,
    pub t1: Complex64,
    /// `𝒮n` for n = 1, 3, 5, … up to the harmonics used (index i ↔ n = 2i+1).
    pub s_odd: Vec<Complex64>,
    pub sinf_abs: f64,
    pub tinf_abs: f64,
    /// Highest harmonic actually used (lower than requested where `nω` leaves the
    /// frequency range of measured data).
    pub harmonics_used: usize,
}

/// `max_t |Σ c_i sin(n_i θ) terms|` with `c_i` complex amplitudes of odd harmonics:
/// the signal is `Im Σ c_i e^{j n_i θ}`.
pub(crate) fn peak_of_odd_harmonics(c: &[Complex64], samples: usize) -> f64 {
    peak_on(c, &UnitSamples::new(samples, c.len()))
}

/// The powers `e^{jnθ}` (odd n) at the time samples `θ = i·2π/samples` that
/// [`peak_of_odd_harmonics`] looks at: they depend on neither the frequency nor the
/// gain, so a sweep computes them once ([`unit_samples`]), by the same recurrence as one
/// peak at a time, so the same values.
struct UnitSamples {
    samples: usize,
    /// Odd harmonics per sample (`n = 1, 3, …, 2·odd − 1`).
    odd: usize,
    /// `e^{jnθ_i}` row by row for the samples of `[0, π)` (every other one of them with
    /// an even count): odd harmonics give `v(θ + π) = −v(θ)`, so |v| repeats every half
    /// period.
    powers: Vec<Complex64>,
}

impl UnitSamples {
    fn new(samples: usize, odd: usize) -> Self {
        let h = 2.0 * PI / samples as f64;
        let half = if samples.is_multiple_of(2) {
            samples / 2
        } else {
            samples
        };
        let mut powers = Vec::with_capacity(half * odd);
        for i in 0..half {
            let w = Complex64::from_polar(1.0, i as f64 * h);
            let w2 = w * w;
            let mut z = w;
            for _ in 0..odd {
                powers.push(z);
                z *= w2;
            }
        }
        Self {
            samples,
            odd,
            powers,
        }
    }
}

thread_local! {
    /// The last [`UnitSamples`] of this thread: the same for every frequency of a sweep.
    static UNIT_SAMPLES: std::cell::RefCell<Option<std::rc::Rc<UnitSamples>>> =
        const { std::cell::RefCell::new(None) };
}

/// [`UnitSamples::new`] for `samples` and at least `odd` harmonics, built once per thread
/// and sweep (rows longer than `odd` serve it: a peak reads the first `c.len()` of a row).
fn unit_samples(samples: usize, odd: usize) -> std::rc::Rc<UnitSamples> {
    UNIT_SAMPLES.with(|cell| {
        let mut cached = cell.borrow_mut();
        match cached.as_ref() {
            Some(t) if t.samples == samples && t.odd >= odd => t.clone(),
            _ => {
                let t = std::rc::Rc::new(UnitSamples::new(samples, odd));
                *cached = Some(t.clone());
                t
            }
        }
    })
}

/// `Im Σ c_i z_i`: the signal of odd harmonics `c` from the powers `z_i = e^{j(2i+1)θ}`.
/// Only the imaginary part is accumulated: it is the same sum, in the same order, as the
/// imaginary part of the complex one.
fn odd_signal(c: &[Complex64], z: impl Iterator<Item = Complex64>) -> f64 {
    let mut im = 0.0;
    for (ci, z) in c.iter().zip(z) {
        im += ci.re * z.im + ci.im * z.re;
    }
    im
}

/// The powers `e^{j(2i+1)θ}` at any `θ`, by the recurrence of [`UnitSamples::new`].
fn odd_powers(theta: f64) -> impl Iterator<Item = Complex64> {
    let w = Complex64::from_polar(1.0, theta);
    let w2 = w * w;
    std::iter::successors(Some(w), move |z| Some(z * w2))
}

fn peak_on(c: &[Complex64], t: &UnitSamples) -> f64 {
    assert!(
        c.len() <= t.odd,
        "the samples hold fewer harmonics than asked for"
    );
    let eval = |theta: f64| odd_signal(c, odd_powers(theta));
    let h = 2.0 * PI / t.samples as f64;
    let vals: Vec<f64> = t
        .powers
        .chunks_exact(t.odd)
        .map(|row| odd_signal(c, row.iter().copied()).abs())
        .collect();
    let half = vals.len();
    let (imax, &vmax) = vals
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(b.1))
        .expect("samples > 0");
    // Parabolic refinement through the neighbours of the best sample (the sample before
    // θ = 0 is |v(−h)| = |v(π − h)|, the one after the last is |v(π)| = |v(0)|).
    let at = |i: isize| -> f64 {
        let n = half as isize;
        vals[i.rem_euclid(n) as usize]
    };
    let (a, b) = (at(imax as isize - 1), at(imax as isize + 1));
    let denom = a - 2.0 * vmax + b;
    if denom < 0.0 {
        let dt = 0.5 * (a - b) / denom;
        let refined = eval((imax as f64 + dt.clamp(-1.0, 1.0)) * h).abs();
        refined.max(vmax)
    } else {
        vmax
    }
}

/// The closed loop of `chain` (which holds one reset element) with loop gain `k`, at
/// `omega` (rad/s). Without a reset element the loop is linear and `𝒮∞ = 𝒮1`. A reset
/// block with a shaping filter in its trigger is handled by [`closed_loop_shaped`].
pub fn closed_loop(
    chain: &Chain,
    k: f64,
    omega: f64,
    settings: &HarmonicSettings,
    ws: &mut Workspace,
) -> Result<ClosedLoopPoint> {
    let mut points = closed_loop_at_gains(chain, &[k], omega, settings, ws)?;
    Ok(points.remove(0))
}

/// [`closed_loop`] at each loop gain of `gains` (`KP·κ` for several κ), at `omega`
/// (rad/s). κ is a gain: the chain's responses at `ω` and `nω` and the reset element's
/// harmonics `Hn(ω)` do not depend on it, so they are evaluated once and only the
/// closed loop (`𝒮1`, `S_bl(jnω)`, `𝒯n`, the peaks) per gain — the same operations
/// as [`closed_loop`] at each gain, so the same numbers, at about a gain's share of
/// the cost.
///
/// # Errors
/// As [`closed_loop`].
pub fn closed_loop_at_gains(
    chain: &Chain,
    gains: &[f64],
    omega: f64,
    settings: &HarmonicSettings,
    ws: &mut Workspace,
) -> Result<Vec<ClosedLoopPoint>> {
    match chain.reset_trigger() {
        Some(cs) => shaped_at_gains(chain, gains, omega, settings, cs),
        None => plain_at_gains(chain, gains, omega, settings, ws),
    }
}

fn plain_at_gains(
    chain: &Chain,
    gains: &[f64],
    omega: f64,
    settings: &HarmonicSettings,
    ws: &mut Workspace,
) -> Result<Vec<ClosedLoopPoint>> {
    let l = chain.response(omega);
    let Some((pre, reset, post)) = chain.split_at_reset()? else {
        return gains
            .iter()
            .map(|&k| {
                let l1 = l * k;
                let (s1, t1) = first_harmonic(l1, omega)?;
                Ok(ClosedLoopPoint {
                    omega,
                    l1,
                    s1,
                    t1,
                    s_odd: vec![s1],
                    sinf_abs: s1.norm(),
                    tinf_abs: t1.norm(),
                    harmonics_used: 1,
                })
            })
            .collect();
    };
    let at = reset.hosidf_at(omega)?;
    let n_top = top_harmonic(chain, omega, settings);
    let free = GainFree::new(chain, &pre, &post, omega, l, n_top, settings, |n| {
        at.harmonic_with(n, ws)
    })?;
    gains.iter().map(|&k| free.closed_loop(l * k, k)).collect()
}

/// [`closed_loop`] with a shaping filter `trigger` = `C_s` in the reset-trigger path: the
/// reset element's input is still `v = pre·e`, but it resets when `C_s·v` crosses zero
/// (Karbasizadeh & HosseinNia, continuous reset element / shaping filter for reset
/// control). `omega` in rad/s, `k = KP·κ` as in [`closed_loop`].
///
/// Derivation: the same HOSIDF closed-loop approximation as [`closed_loop`] (the higher
/// harmonics fed back do not move the zero crossings), with the reset instants set by the
/// trigger signal's first harmonic `C_s·pre·𝒮1`. Relative to `v = pre·𝒮1` its phase is
/// `φ(ω) = ∠C_s(jω)`, so in the frame of `v` the resets sit at `ωt = kπ − φ` and the
/// element's describing functions are `Hn(ω, φ)` of [`hosidf_with_trigger`]. Since
/// `Hn(ω, φ)` does not depend on the amplitude or phase of `v`,
/// `𝓛1 = k·pre·H1(ω, φ)·post` is explicit and
/// `𝒯n = S_bl(jnω)·k·post(jnω)·Hn(ω, φ)·|v|·(v/|v|)ⁿ`, `𝒮n = −𝒯n`, as in [`closed_loop`].
/// With `C_s = 1` (φ = 0) it equals [`closed_loop`] to rounding.
///
/// Errors: as [`closed_loop`], plus a `trigger` response that is zero or not finite at
/// `omega` (no defined trigger phase), naming `trigger`.
pub fn closed_loop_shaped(
    chain: &Chain,
    k: f64,
    omega: f64,
    settings: &HarmonicSettings,
    trigger: &TransferFunction,
) -> Result<ClosedLoopPoint> {
    let mut points = shaped_at_gains(chain, &[k], omega, settings, trigger)?;
    Ok(points.remove(0))
}

fn shaped_at_gains(
    chain: &Chain,
    gains: &[f64],
    omega: f64,
    settings: &HarmonicSettings,
    trigger: &TransferFunction,
) -> Result<Vec<ClosedLoopPoint>> {
    let Some((pre, reset, post)) = chain.split_at_reset()? else {
        return plain_at_gains(chain, gains, omega, settings, &mut Workspace::default());
    };
    let cs = trigger.response(omega);
    if !(cs.re.is_finite() && cs.im.is_finite()) || cs.norm() == 0.0 {
        return Err(invalid(
            "trigger",
            format!("response {cs} at {:.6} Hz has no phase", hz(omega)),
        ));
    }
    let n_top = top_harmonic(chain, omega, settings);
    let h = hosidf_with_trigger(reset, omega, cs.arg(), n_top)?;
    let l = pre.response(omega) * h[0] * post.response(omega);
    let free = GainFree::new(chain, &pre, &post, omega, l, n_top, settings, |n| {
        Ok(h[n - 1])
    })?;
    gains.iter().map(|&k| free.closed_loop(l * k, k)).collect()
}

/// What one frequency's closed loop needs that does not depend on the loop gain: the
/// responses at the odd harmonics and the reset element's harmonics (module doc).
struct GainFree {
    omega: f64,
    n_top: usize,
    /// `pre(jω)`.
    pre: Complex64,
    /// For n = 3, 5, … `n_top`: the base-linear loop at `jnω` (without the gain),
    /// `post(jnω)` and `Hn(ω)`.
    harmonics: Vec<[Complex64; 3]>,
    samples: std::rc::Rc<UnitSamples>,
}

impl GainFree {
    #[allow(clippy::too_many_arguments)]
    fn new(
        chain: &Chain,
        pre: &Chain,
        post: &Chain,
        omega: f64,
        l: Complex64,
        n_top: usize,
        settings: &HarmonicSettings,
        mut hn: impl FnMut(usize) -> Result<Complex64>,
    ) -> Result<Self> {
        // An open loop that is not finite fails before any harmonic is evaluated.
        first_harmonic(l, omega)?;
        let mut harmonics = Vec::new();
        for n in (3..=n_top).step_by(2) {
            let wn = n as f64 * omega;
            harmonics.push([chain.base_linear_response(wn), post.response(wn), hn(n)?]);
        }
        Ok(Self {
            omega,
            n_top,
            pre: pre.response(omega),
            harmonics,
            samples: unit_samples(settings.samples_per_period, n_top.div_ceil(2)),
        })
    }

    /// 𝒮n, 𝒯n (odd n = 3 … `n_top`) and the pseudo-sensitivities from `𝓛1` at the loop
    /// gain `k`, by the formula of the module doc.
    fn closed_loop(&self, l1: Complex64, k: f64) -> Result<ClosedLoopPoint> {
        let omega = self.omega;
        let (s1, t1) = first_harmonic(l1, omega)?;
        let v = self.pre * s1;
        let (v_abs, v_unit) = (v.norm(), v / v.norm());
        let mut s_odd = vec![s1];
        let mut t_odd = vec![t1];
        for (i, &[bl, post, h]) in self.harmonics.iter().enumerate() {
            let n = 2 * i + 3;
            let s_bl = 1.0 / (1.0 + k * bl);
            let tn = s_bl * k * post * h * v_abs * v_unit.powi(n as i32);
            s_odd.push(-tn);
            t_odd.push(tn);
        }
        Ok(ClosedLoopPoint {
            omega,
            l1,
            s1,
            t1,
            sinf_abs: peak_on(&s_odd, &self.samples),
            tinf_abs: peak_on(&t_odd, &self.samples),
            s_odd,
            harmonics_used: self.n_top,
        })
    }
}
/// `(𝒮1, 𝒯1)` from `𝓛1`; an error when `𝓛1` is not finite.
fn first_harmonic(l1: Complex64, omega: f64) -> Result<(Complex64, Complex64)> {
    if !(l1.re.is_finite() && l1.im.is_finite()) {
        return Err(Error::Numerics(format!(
            "open loop not finite at {:.6} Hz",
            hz(omega)
        )));
    }
    let s1 = 1.0 / (1.0 + l1);
    Ok((s1, l1 * s1))
}

/// The highest odd harmonic used at `omega`: at most `settings.max_harmonic`, and `nω`
/// inside the chain's frequency range (measured data ends somewhere).
fn top_harmonic(chain: &Chain, omega: f64, settings: &HarmonicSettings) -> usize {
    let (_, omega_max) = chain.omega_range();
    let mut n_top = 1;
    while n_top + 2 <= settings.max_harmonic && (n_top + 2) as f64 * omega <= omega_max {
        n_top += 2;
    }
    n_top
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn peak_of_single_harmonic_is_its_amplitude() {
        // Reference: max |a sin(θ+φ)| = |a|.
        let c = [Complex64::from_polar(0.7, 0.3)];
        assert!((peak_of_odd_harmonics(&c, 64) - 0.7).abs() < 1e-4);
    }

    #[test]
    fn peak_of_square_wave_partial_sum() {
        // Reference: Σ_{n odd ≤ 3} (4/πn) sin nθ peaks at θ = π/2 with value
        // (4/π)(1 − 1/3), since its derivative cos θ + cos 3θ vanishes there.
        let c = [
            Complex64::new(4.0 / PI, 0.0),
            Complex64::new(4.0 / (3.0 * PI), 0.0),
        ];
        let expect = 4.0 / PI * (1.0 - 1.0 / 3.0);
        // θ = π/2 is a sample point for 256 samples; the maximum of |·| may lie elsewhere:
        // cos θ + cos 3θ = 0 also at θ = π/4, where the value is (4/π)(√2/2)(1 + 1/3).
        let alt = 4.0 / PI * (2f64.sqrt() / 2.0) * (1.0 + 1.0 / 3.0);
        let got = peak_of_odd_harmonics(&c, 256);
        assert!((got - expect.max(alt)).abs() < 1e-6, "{got}");
    }

    fn shaped_test_chain() -> Chain {
        use crate::closed_loop::block::Block;
        use crate::reset::ResetElement;
        let tf = |num: &[f64], den: &[f64]| TransferFunction::new("t", num, den).unwrap();
        Chain::new(vec![
            Block::rational("pre", tf(&[1.0, 300.0], &[1.0, 2000.0])),
            Block::Reset(ResetElement::fore(100.0, 0.3).unwrap()),
            Block::rational("post", tf(&[4000.0], &[1.0, 50.0, 0.0])),
        ])
    }

    #[test]
    fn several_gains_at_once_equal_the_gain_inside_the_chain() {
        // Reference: the loop gain k as a block of the chain (after the reset element)
        // and `closed_loop` at gain 1: k then enters every response, not the gain argument.
        use crate::closed_loop::block::Block;
        let chain = shaped_test_chain();
        let settings = HarmonicSettings::default();
        let gains = [0.7, 2.0, 3.1];
        for f in [5.0, 40.0, 200.0] {
            let omega = 2.0 * PI * f;
            let at =
                closed_loop_at_gains(&chain, &gains, omega, &settings, &mut Workspace::default())
                    .unwrap();
            assert_eq!(at.len(), gains.len());
            for (&k, a) in gains.iter().zip(&at) {
                let mut blocks = chain.blocks.clone();
                blocks.push(Block::rational(
                    "k",
                    TransferFunction::gain("k", k).unwrap(),
                ));
                let b = closed_loop(
                    &Chain::new(blocks),
                    1.0,
                    omega,
                    &settings,
                    &mut Workspace::default(),
                )
                .unwrap();
                assert_eq!(a.harmonics_used, b.harmonics_used);
                assert!(
                    (a.l1 - b.l1).norm() < 1e-12 * b.l1.norm(),
                    "{f} Hz, k = {k}"
                );
                for (x, y) in a.s_odd.iter().zip(&b.s_odd) {
                    assert!((x - y).norm() < 1e-12, "{f} Hz, k = {k}: {x} vs {y}");
                }
                assert!((a.sinf_abs - b.sinf_abs).abs() < 1e-12, "{f} Hz, k = {k}");
                assert!((a.tinf_abs - b.tinf_abs).abs() < 1e-12, "{f} Hz, k = {k}");
            }
        }
    }

    #[test]
    fn unit_trigger_equals_unshaped_closed_loop() {
        // Reference: `closed_loop` (Thm 3.1 HOSIDF); C_s = 1 means φ = 0.
        let chain = shaped_test_chain();
        let settings = HarmonicSettings::default();
        let one = TransferFunction::gain("one", 1.0).unwrap();
        for f in [5.0, 40.0, 200.0] {
            let omega = 2.0 * PI * f;
            let a = closed_loop(&chain, 2.0, omega, &settings, &mut Workspace::default()).unwrap();
            let b = closed_loop_shaped(&chain, 2.0, omega, &settings, &one).unwrap();
            assert_eq!(a.harmonics_used, b.harmonics_used);
            for (x, y) in a.s_odd.iter().zip(&b.s_odd) {
                assert!(
                    (x - y).norm() < 1e-12 * a.s1.norm().max(1.0),
                    "{f} Hz: {x} vs {y}"
                );
            }
            assert!((a.sinf_abs - b.sinf_abs).abs() < 1e-12);
        }
    }

    #[test]
    fn shaped_first_harmonic_uses_the_shifted_sidf() {
        // Reference: 𝓛1 = k·pre·H1(ω, φ)·post with every factor in closed form, written out
        // here: pre = (s+300)/(s+2000), post = 4000/(s²+50s), φ = ∠C_s(jω) of
        // C_s = (s/300+1)/(s/3000+1), and H1(ω, φ) of the FORE ωr/(s+ωr) (γ = 0.3) with
        // resets at ωt = kπ − φ, derived by hand (not by `hosidf_with_trigger`'s matrix
        // solve): forced part x_p = Im(G e^{jωt}), G = ωr/(ωr+jω); half-wave antisymmetry
        // with x⁺ = γx⁻ at t0 = −φ/ω gives the transient h0 = −(1−γ) Im(G e^{−jφ})/(1+γq),
        // q = e^{−πωr/ω}, whose first Fourier coefficient over a half period is
        // (2jω/π) h0 e^{jφ} (1+q)/(ωr+jω); at φ = 0 this is the paper's eq. (16)
        // (`fore_sidf_closed_form`, checked). Tolerance 1e-10 relative (closed forms in
        // double precision); the opposite shift kπ + φ changes 𝓛1 by more than 10 %.
        // Also: a pure gain C_s = −2 shifts the resets by π, which changes nothing.
        let chain = shaped_test_chain();
        let settings = HarmonicSettings::default();
        let lead = TransferFunction::new("cs", &[1.0 / 300.0, 1.0], &[1.0 / 3000.0, 1.0]).unwrap();
        let omega = 2.0 * PI * 60.0;
        let (wr, gamma) = (2.0 * PI * 100.0, 0.3);
        let h1_closed = |phi: f64| {
            let g = Complex64::new(wr, 0.0) / Complex64::new(wr, omega);
            let q = (-PI * wr / omega).exp();
            let h0 = -(1.0 - gamma) * (g * Complex64::from_polar(1.0, -phi)).im / (1.0 + gamma * q);
            g + Complex64::new(0.0, 2.0 * omega / PI)
                * h0
                * Complex64::from_polar(1.0, phi)
                * (1.0 + q)
                / Complex64::new(wr, omega)
        };
        let eq16 = crate::reset::hosidf::fore_sidf_closed_form(omega, wr, gamma);
        assert!((h1_closed(0.0) - eq16).norm() < 1e-14 * eq16.norm());
        let s = Complex64::new(0.0, omega);
        let phi = ((s / 300.0 + 1.0) / (s / 3000.0 + 1.0)).arg();
        let pre = (s + 300.0) / (s + 2000.0);
        let post = 4000.0 / (s * s + 50.0 * s);
        let l1 = 2.0 * pre * h1_closed(phi) * post;
        let b = closed_loop_shaped(&chain, 2.0, omega, &settings, &lead).unwrap();
        assert!((b.l1 - l1).norm() < 1e-10 * l1.norm(), "{} vs {l1}", b.l1);
        let wrong = 2.0 * pre * h1_closed(-phi) * post;
        assert!((wrong - l1).norm() > 0.1 * l1.norm());
        let a = closed_loop(&chain, 2.0, omega, &settings, &mut Workspace::default()).unwrap();
        assert!(
            (a.l1 - b.l1).norm() > 1e-3 * a.l1.norm(),
            "lead must change 𝓛1"
        );
        let neg = TransferFunction::gain("neg", -2.0).unwrap();
        let c = closed_loop_shaped(&chain, 2.0, omega, &settings, &neg).unwrap();
        assert!((a.sinf_abs - c.sinf_abs).abs() < 1e-10);
    }
}
