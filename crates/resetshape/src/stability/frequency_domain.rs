//! Frequency-domain form of the H_β condition for a loop with one *first-order* reset
//! element, evaluated from frequency responses only (measured FRF plants, docs/method.md §1).
//!
//! # What is implemented (and what it is not)
//! The TU Delft reset-control literature gives frequency-domain versions of the H_β test
//! (Dastjerdi, Astolfi & HosseinNia, *A frequency-domain stability method for reset
//! systems*, CDC 2020, arXiv:2005.02887, and *Frequency-domain stability method for reset
//! control systems*, arXiv:2009.00569; Hosseini & HosseinNia, arXiv:2502.09309 and IEEE
//! Access 2026), stated through an angle `θ_N(ω)` whose spread must stay below 180°.
//! Only their abstracts were available to this work, so the expression below is **our own
//! derivation** of the frequency-domain H_β condition, of the same kind (a family of
//! vectors `N(ω)` that must lie in an admissible open half-plane); its `θ_N` may differ
//! in scaling from the published one. The verdict is that of the H_β condition itself.
//!
//! # Derivation
//! H_β (Beker, Hollot, Chait & Han 2004, Thm 1; [`super::h_beta()`]) with one reset state:
//! `H_β(s) = C_0 (sI − A)⁻¹ B_0`, `B_0` injecting `w` into `ẋ_r`, output
//! `z = β v + P_ρ x_r` (`v` the reset element's input). Let `G(s)` be the loop without
//! the reset element (`v = −G u_R`, `G = KP·κ·pre·post·plant`) and `g = G/(1 + G D_R)`.
//! From `ẋ_r = a_R x_r + b_R v + w`, `u_R = c_R x_r + d_R v`:
//!
//! ```text
//!   x_r = w / M(s),  M(s) = s − a_R + b_R c_R g(s),   v = −c_R g x_r,
//!   H_β(s) = (P_ρ − β c_R g(s)) / M(s).
//! ```
//!
//! With `d_R = 0`, `M = (s − a_R)(1 + L)`, `L = R·G` the base-linear loop. H_β is
//! homogeneous in `(β, P_ρ)`, so `P_ρ = 1` (the jump condition `a_ρ² P_ρ ≤ P_ρ` is then
//! `|a_ρ| ≤ 1`). Strict positive realness on the imaginary axis,
//! `Re H_β(jω) = a(ω) − β b(ω) > 0`, with `a = Re(1/M)`, `b = Re(c_R g/M)`, is affine in
//! β. Put `N(ω) = s_a a(ω) + j s_b b(ω)` (`s_a = |b_R c_R|`, `s_b = |b_R|`, positive
//! scalings that make `N` dimensionless; for a FORE `N = Re(R S) + j Re(T)` with the
//! base-linear `R`, `S = 1/(1+L)`, `T = L/(1+L)`). Then `Re H_β > 0` ⇔
//! `Re{N(ω)·(1 + jβ')} > 0` (`β' = β s_a/s_b`): **a β exists iff all `N(ω)` lie in one
//! open half-plane whose inward normal `1 − jβ'` has positive real part**, i.e. with
//! `θ_N = ∠N ∈ (−180°, 180°]`: `max θ_N − min θ_N < 180°` and no `N` on the negative real
//! axis. The H_β poles are the base-linear closed-loop poles, so the test also needs the
//! base linear loop stable (condition (i), checked separately: poles or Nyquist).
//!
//! # Shaped trigger
//! When the element resets on `t = C_s·v` (a shaping filter in the reset-trigger path,
//! [`super::base_linear::reset_form_triggered`]) the filter's states are non-reset states
//! and the output of `H_β` is `z = β t + P_ρ x_r`. The filter does not act on the loop, so
//! `M` is unchanged and `t = C_s v = −C_s c_R g x_r`:
//!
//! ```text
//!   H_β(s) = (P_ρ − β C_s(s) c_R g(s)) / M(s),
//! ```
//!
//! i.e. `b(ω) = Re(C_s c_R g/M)`, and the half-plane test is the same. The poles of
//! `H_β` are now those of the base-linear loop and of `C_s`, so the test also needs a
//! stable `C_s` (a lead or lag filter with a pole in the left half-plane is; the caller
//! checks it).
//!
//! # Limits
//! Checked on the frequency grid only: strict positivity between samples and the
//! asymptotic SPR condition `lim ω² Re H_β(jω) > 0` beyond the last sample are not
//! certified (the grid must extend to where `|L| ≪ 1`). Only first-order reset elements
//! (FORE, GFORE, Clegg): with `n_r > 1`, β is a vector and the test is an LMI per
//! frequency (not implemented here; use [`super::h_beta()`] on a model).

use num_complex::Complex64;
use serde::Serialize;

use crate::error::{invalid, Error, Result};
use crate::lti::frequency::hz;
use crate::reset::ResetElement;

/// Result of [`theta_n`]. Angles in degrees, frequencies in Hz.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ThetaNReport {
    /// All `N(ω)` lie in an admissible open half-plane, `|a_ρ| ≤ 1`, and no sample is
    /// degenerate. (Base-linear stability is *not* included: see the module doc.)
    pub certified: bool,
    /// Smallest and largest `θ_N` on the grid (principal branch).
    pub theta_min_deg: f64,
    pub theta_max_deg: f64,
    /// `θ_max − θ_min`; below 180° is necessary.
    pub spread_deg: f64,
    /// A β (with `P_ρ = 1`, in the units of [`super::h_beta()`]'s β) meeting the condition on
    /// the grid, at the centre of the admissible normals; `None` if not certified.
    pub beta: Option<f64>,
    /// `min_ω cos(θ_N − φ*)` for the chosen normal `φ*` (> 0 ⇔ certified; a robustness
    /// margin in [0, 1]).
    pub margin: f64,
    /// Why not certified (empty when certified).
    pub reason: String,
    pub f_hz: Vec<f64>,
    pub theta_n_deg: Vec<f64>,
}

/// `H_β(jω)` of the module doc for one first-order reset element, from `g_loop = G(jω)`
/// (the loop without the reset element, including `KP·κ`), with `P_ρ = p_rho`.
pub fn h_beta_from_loop(
    reset: &ResetElement,
    g_loop: Complex64,
    omega: f64,
    beta: f64,
    p_rho: f64,
) -> Result<Complex64> {
    h_beta_from_loop_triggered(reset, g_loop, Complex64::new(1.0, 0.0), omega, beta, p_rho)
}

/// [`h_beta_from_loop`] for an element that resets on `t = C_s·v` (module doc, "Shaped
/// trigger"): `c_s = C_s(jω)`, `H_β = (P_ρ − β C_s c_R g)/M`.
pub fn h_beta_from_loop_triggered(
    reset: &ResetElement,
    g_loop: Complex64,
    c_s: Complex64,
    omega: f64,
    beta: f64,
    p_rho: f64,
) -> Result<Complex64> {
    let (a, b, c, d) = first_order(reset)?;
    let g = g_loop / (1.0 + g_loop * d);
    let m = Complex64::new(-a, omega) + b * c * g;
    Ok((p_rho - beta * c_s * c * g) / m)
}

fn first_order(reset: &ResetElement) -> Result<(f64, f64, f64, f64)> {
    // (A_ρ is order × order by the element's invariant.)
    if reset.order() != 1 {
        return Err(invalid(
            format!("reset[{}]", reset.name()),
            format!(
                "the frequency-domain H_β (θ_N) test needs a first-order reset element, got \
                 order {}",
                reset.order()
            ),
        ));
    }
    Ok((
        reset.a_r()[(0, 0)],
        reset.b_r()[0],
        reset.c_r()[0],
        reset.d_r(),
    ))
}

/// The frequency-domain H_β test (module doc) from samples `g_loop[i] = G(jω_i)` of the
/// loop without the reset element (`KP·κ·pre·post·plant`), `omega` in rad/s (> 0,
/// increasing). Errors: not a first-order element, mismatched or non-finite data.
pub fn theta_n(reset: &ResetElement, omega: &[f64], g_loop: &[Complex64]) -> Result<ThetaNReport> {
    theta_n_triggered(reset, omega, g_loop, None)
}

/// [`theta_n`] for an element that resets when `t = C_s·v` crosses zero (module doc,
/// "Shaped trigger"): `trigger[i] = C_s(jω_i)`; `None` is `C_s = 1`.
pub fn theta_n_triggered(
    reset: &ResetElement,
    omega: &[f64],
    g_loop: &[Complex64],
    trigger: Option<&[Complex64]>,
) -> Result<ThetaNReport> {
    let (a_r, b_r, c_r, d_r) = first_order(reset)?;
    if let Some(t) = trigger {
        if t.len() != omega.len() {
            return Err(invalid(
                "theta_n.trigger",
                format!(
                    "needs one sample per frequency, got {} for {} frequencies",
                    t.len(),
                    omega.len()
                ),
            ));
        }
        if let Some(i) = t
            .iter()
            .position(|z| !(z.re.is_finite() && z.im.is_finite()))
        {
            return Err(invalid(format!("theta_n.trigger[{i}]"), "non-finite value"));
        }
    }
    if omega.len() != g_loop.len() || omega.is_empty() {
        return Err(invalid(
            "theta_n.g_loop",
            format!(
                "needs one sample per frequency, got {} for {} frequencies",
                g_loop.len(),
                omega.len()
            ),
        ));
    }
    for (i, w) in omega.iter().enumerate() {
        if !(w.is_finite() && *w > 0.0) || (i > 0 && *w <= omega[i - 1]) {
            return Err(invalid(
                format!("theta_n.omega[{i}]"),
                "must be finite, > 0 and strictly increasing (rad/s)",
            ));
        }
    }
    let s_a = if b_r * c_r != 0.0 {
        (b_r * c_r).abs()
    } else {
        1.0
    };
    let s_b = if b_r != 0.0 { b_r.abs() } else { 1.0 };
    let mut n = Vec::with_capacity(omega.len());
    for (i, (&w, &gl)) in omega.iter().zip(g_loop).enumerate() {
        if !(gl.re.is_finite() && gl.im.is_finite()) {
            return Err(invalid(format!("theta_n.g_loop[{i}]"), "non-finite value"));
        }
        let g = gl / (1.0 + gl * d_r);
        let m = Complex64::new(-a_r, w) + b_r * c_r * g;
        if m.norm() == 0.0 || !(g.re.is_finite() && g.im.is_finite()) {
            return Err(Error::Design(format!(
                "θ_N: base-linear closed loop has a pole at {:.6} Hz",
                hz(w)
            )));
        }
        let c_s = trigger.map_or(Complex64::new(1.0, 0.0), |t| t[i]);
        let a = (1.0 / m).re;
        let b = (c_s * c_r * g / m).re;
        n.push(Complex64::new(s_a * a, s_b * b));
    }
    let theta: Vec<f64> = n.iter().map(|z| z.arg()).collect();
    let nmax = n.iter().map(|z| z.norm()).fold(0.0, f64::max);
    let tmin = theta.iter().copied().fold(f64::INFINITY, f64::min);
    let tmax = theta.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let half = std::f64::consts::FRAC_PI_2;
    // Admissible normals φ ∈ (−90°, 90°) ∩ (θ_max − 90°, θ_min + 90°).
    let lo = (tmax - half).max(-half);
    let hi = (tmin + half).min(half);
    let mut reason = String::new();
    if reset.a_rho()[(0, 0)].abs() > 1.0 {
        reason = format!(
            "|A_ρ| = {} > 1: the reset increases the Lyapunov function",
            reset.a_rho()[(0, 0)].abs()
        );
    } else if let Some(i) = n.iter().position(|z| z.norm() <= 1e-14 * nmax) {
        reason = format!(
            "N(ω) = 0 at {:.6} Hz (Re H_β = 0 for every β)",
            hz(omega[i])
        );
    } else if hi <= lo {
        reason = format!(
            "θ_N spans {:.2}° … {:.2}°: no admissible half-plane (spread {:.2}° or a sample \
             on the negative real axis)",
            tmin.to_degrees(),
            tmax.to_degrees(),
            (tmax - tmin).to_degrees()
        );
    }
    let phi = 0.5 * (lo + hi);
    let margin = theta
        .iter()
        .map(|t| (t - phi).cos())
        .fold(f64::INFINITY, f64::min);
    let certified = reason.is_empty() && margin > 1e-12;
    if reason.is_empty() && !certified {
        reason = format!("margin {margin:.3e} too small");
    }
    // Normal 1 − jβ' at angle φ: β' = −tan φ; β = β' s_b / s_a.
    let beta = certified.then(|| -phi.tan() * s_b / s_a);
    Ok(ThetaNReport {
        certified,
        theta_min_deg: tmin.to_degrees(),
        theta_max_deg: tmax.to_degrees(),
        spread_deg: (tmax - tmin).to_degrees(),
        beta,
        margin,
        reason,
        f_hz: omega.iter().map(|&w| hz(w)).collect(),
        theta_n_deg: theta.iter().map(|t| t.to_degrees()).collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lti::statespace::StateSpace;
    use crate::stability::h_beta::{h_beta_response, reset_form_lmi, HBetaMethod, HBetaOptions};
    use crate::stability::testutil::{clegg, expanding_fore, fore, tf};
    use crate::stability::{hurwitz_report, reset_form, reset_form_triggered};

    fn grid(lo: f64, hi: f64, n: usize) -> Vec<f64> {
        (0..n)
            .map(|i| lo * (hi / lo).powf(i as f64 / (n - 1) as f64))
            .collect()
    }

    #[test]
    fn loop_formula_matches_state_space_h_beta() {
        // Reference: H_β(jω) = C_0 (jωI − A)⁻¹ B_0 from the closed-loop state space
        // (h_beta_response; with a trigger filter, of the augmented loop), against the
        // closed form (P_ρ − β C_s c_R g)/M from G(jω) and C_s(jω) only.
        let pre = tf(&[2.0, 1.0], &[1.0, 3.0]);
        let post = tf(&[1.0], &[1.0, 0.5]);
        let plant = tf(&[3.0], &[1.0, 1.0, 4.0]);
        let lead = tf(&[1.0, 1.0], &[1.0 / 6.0, 1.0]);
        let lag = tf(&[1.0 / 3.0, 1.0], &[1.0 / 0.4, 1.0]);
        for (r, cs) in [
            (fore(2.0, 0.2), None),
            (clegg(), None),
            (fore(2.0, 0.2), Some(&lead)),
            (clegg(), Some(&lag)),
        ] {
            let form = reset_form_triggered(&pre, &r, cs, &post, &plant).unwrap();
            let (beta, p_rho) = (0.7, 1.3);
            for w in [0.05, 0.9, 3.0, 40.0] {
                let ss = h_beta_response(
                    &form,
                    &nalgebra::DVector::from_element(1, beta),
                    &nalgebra::DMatrix::from_element(1, 1, p_rho),
                    w,
                )
                .unwrap()
                .unwrap()[(0, 0)];
                let g = pre.response(w).unwrap()
                    * post.response(w).unwrap()
                    * plant.response(w).unwrap();
                let fd = match cs {
                    None => h_beta_from_loop(&r, g, w, beta, p_rho).unwrap(),
                    Some(c) => {
                        let c_s = c.response(w).unwrap();
                        h_beta_from_loop_triggered(&r, g, c_s, w, beta, p_rho).unwrap()
                    }
                };
                assert!(
                    (ss - fd).norm() < 1e-10 * ss.norm(),
                    "{}: {ss} vs {fd}",
                    r.name()
                );
            }
        }
    }

    #[test]
    fn verdict_agrees_with_kyp_lmi_on_random_loops() {
        verdicts_agree_on_random_loops(987654321, false);
    }

    /// Reference: the Structured (KYP) LMI of `h_beta`, solved by Clarabel — for one reset
    /// state, LMI feasibility ⇔ H_β SPR ⇔ the half-plane condition (KYP lemma), with or
    /// without a trigger filter, so the two verdicts must agree wherever neither is
    /// marginal. 80 pseudo-random third-order plants with a Clegg integrator or a FORE,
    /// each with a random lead or lag `C_s` in the trigger when `shaped`.
    pub(super) fn verdicts_agree_on_random_loops(seed: u64, shaped: bool) {
        let g1 = StateSpace::gain(1.0);
        let mut rnd = crate::stability::testutil::lcg(seed);
        let w = grid(1e-4, 1e5, 3000);
        let (mut yes, mut no, mut marginal) = (0, 0, 0);
        for it in 0..80 {
            let k = 10f64.powf(rnd() * 2.0 - 1.0);
            let num = [k * (rnd() * 2.0 - 0.5), k * rnd() * 3.0, k * rnd() * 3.0];
            let den = [
                1.0,
                rnd() * 3.0 + 0.1,
                rnd() * 3.0 + 0.1,
                rnd() * 2.0 + 0.05,
            ];
            let r = if it % 2 == 0 {
                clegg()
            } else {
                fore(10f64.powf(rnd() * 2.0 - 1.0), rnd() * 0.8)
            };
            let cs = shaped.then(|| {
                let (wz, wp) = (10f64.powf(rnd() * 2.0 - 1.0), 10f64.powf(rnd() * 2.0 - 1.0));
                tf(&[1.0 / wz, 1.0], &[1.0 / wp, 1.0])
            });
            let plant = tf(&num, &den);
            let form = reset_form_triggered(&g1, &r, cs.as_ref(), &g1, &plant).unwrap();
            if !hurwitz_report(&form.a).unwrap().stable {
                continue;
            }
            let o = HBetaOptions {
                method: HBetaMethod::Structured,
                ..Default::default()
            };
            let lmi = reset_form_lmi(&form, &o).unwrap();
            let g: Vec<Complex64> = w.iter().map(|&w| plant.response(w).unwrap()).collect();
            let c: Vec<Complex64> = w
                .iter()
                .map(|&w| {
                    cs.as_ref()
                        .map_or(Complex64::new(1.0, 0.0), |c| c.response(w).unwrap())
                })
                .collect();
            let fd = theta_n_triggered(&r, &w, &g, cs.as_ref().map(|_| c.as_slice())).unwrap();
            if fd.margin.abs() < 1e-3 || lmi.min_eig_margin.abs() < 1e-6 {
                marginal += 1;
                continue;
            }
            assert_eq!(
                fd.certified,
                lmi.feasible,
                "{}: {num:?}/{den:?}: θ_N {fd:?} vs LMI {}",
                r.name(),
                lmi.solver_status
            );
            if fd.certified {
                yes += 1;
                // the β found makes H_β positive real on the grid
                let b = fd.beta.unwrap();
                for ((wi, gi), ci) in w.iter().zip(&g).zip(&c) {
                    let h = h_beta_from_loop_triggered(&r, *gi, *ci, *wi, b, 1.0).unwrap();
                    assert!(h.re > 0.0);
                }
            } else {
                no += 1;
            }
        }
        println!("certified {yes}, not {no}, marginal {marginal}");
        assert!(yes >= 5 && no >= 5, "both verdicts must occur: {yes}/{no}");
    }

    #[test]
    fn reset_destabilised_loop_is_not_certified() {
        // Reference: event-located time-domain simulation (testutil::simulate_reset). The
        // Clegg loop with (0.28s² + 2.26s + 0.1)/(s³ + 1.77s² + 1.57s − 0.39) has a stable
        // base linear loop but grows by orders of magnitude with resets: no H_β
        // certificate can exist, so the frequency-domain test must refuse it.
        let plant = tf(&[0.28, 2.26, 0.1], &[1.0, 1.77, 1.57, -0.39]);
        let g1 = StateSpace::gain(1.0);
        let form = reset_form(&g1, &clegg(), &g1, &plant).unwrap();
        assert!(hurwitz_report(&form.a).unwrap().stable);
        let x0 = nalgebra::DVector::from_fn(form.a.nrows(), |i, _| (i as f64 + 1.0).sin());
        let norms = crate::stability::testutil::simulate_reset(&form, &x0, 0.02, 10000);
        assert!(norms[norms.len() - 1] / x0.norm() > 1e2);
        let w = grid(1e-4, 1e5, 3000);
        let g: Vec<Complex64> = w.iter().map(|&w| plant.response(w).unwrap()).collect();
        let r = theta_n(&clegg(), &w, &g).unwrap();
        assert!(!r.certified && r.spread_deg > 180.0, "{r:?}");
        println!("spread {:.2}°, {}", r.spread_deg, r.reason);
    }

    #[test]
    fn clegg_first_order_plant_closed_form() {
        // Reference: closed form. Clegg 1/s with k/(s+1): H_β = (1 − β g)/(s(1+L)) with
        // L = k/(s(s+1)); β = 0 gives H = (s+1)/(s² + s + k), Re H(jω) = k/|·|² > 0: SPR
        // for every k > 0 (Beker et al. 2004, the Clegg/first-order-plant example).
        let w = grid(1e-3, 1e4, 2000);
        for k in [0.1, 1.0, 50.0] {
            let g: Vec<Complex64> = w.iter().map(|&w| k / Complex64::new(1.0, w)).collect();
            let r = theta_n(&clegg(), &w, &g).unwrap();
            assert!(r.certified, "k {k}: {r:?}");
        }
    }

    #[test]
    fn expanding_reset_and_higher_order_elements_are_refused() {
        let w = grid(1.0, 10.0, 5);
        let g = vec![Complex64::new(0.5, 0.0); 5];
        let r = theta_n(&expanding_fore(1.0, -1.5), &w, &g).unwrap();
        assert!(!r.certified && r.reason.contains("A_ρ"));
        let sore = crate::reset::ResetElement::sore(10.0, 0.5, 0.2).unwrap();
        assert!(theta_n(&sore, &w, &g).is_err());
        assert!(theta_n(&fore(1.0, 0.2), &w, &g[..3]).is_err());
    }
}

#[cfg(test)]
mod shaped_tests {
    //! The θ_N test with a shaping filter `C_s` in the reset trigger (module doc, "Shaped
    //! trigger"). References: `H_β` from the augmented state space
    //! (`reset_form_triggered` + `h_beta_response`) and the Structured (KYP) LMI.
    use super::*;
    use crate::lti::statespace::StateSpace;
    use crate::stability::testutil::{destabilised_by_trigger, tf};

    fn lead_lag(wz: f64, wp: f64) -> StateSpace {
        tf(&[1.0 / wz, 1.0], &[1.0 / wp, 1.0])
    }

    #[test]
    fn shaped_verdict_agrees_with_kyp_lmi_on_random_loops() {
        super::tests::verdicts_agree_on_random_loops(31337, true);
    }

    #[test]
    fn a_shaped_trigger_that_destabilises_is_refused() {
        // Reference: event-located simulation (h_beta::shaped_trigger_tests): these loops
        // diverge with the filter, so no H_β certificate exists.
        let w: Vec<f64> = (0..3000)
            .map(|i| 1e-4 * (1e9f64).powf(i as f64 / 2999.0))
            .collect();
        for (r, plant, wz, wp) in destabilised_by_trigger() {
            let cs = lead_lag(wz, wp);
            let g: Vec<Complex64> = w.iter().map(|&w| plant.response(w).unwrap()).collect();
            let c: Vec<Complex64> = w.iter().map(|&w| cs.response(w).unwrap()).collect();
            let fd = theta_n_triggered(&r, &w, &g, Some(&c)).unwrap();
            println!("{}: spread {:.2}°, {}", r.name(), fd.spread_deg, fd.reason);
            assert!(!fd.certified, "{}: {fd:?}", r.name());
        }
    }
}
