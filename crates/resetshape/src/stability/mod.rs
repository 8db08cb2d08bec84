//! Stability certificates for reset control systems.
//!
//! * [`base_linear`]: closed-loop matrices of the loop `pre → reset → post → plant` with
//!   unity negative feedback, the base-linear (reset removed) pole test, and the closed loop
//!   in reset form `x = [x_nr; x_r]`, `A_ρ̄ = diag(I, A_ρ)`.
//! * [`h_beta`]: Lyapunov/LMI certificates for the reset system (the H_β condition of
//!   Beker, Hollot, Chait & Han 2004 and the reset-surface LMI of Baños & Barreiro 2012),
//!   solved with the conic solver Clarabel and verified independently.
//! * [`nyquist`]: Nyquist stability test from frequency-response samples (FRF loops).
//! * [`frequency_domain`]: the H_β condition from frequency responses (θ_N half-plane
//!   test) for first-order reset elements — works on measured FRF plants.
//! * [`nonlinearity`]: σ₂ (higher-harmonic share of the closed-loop error) and the
//!   reset-instant shift of the HOSIDF closed loop, over frequency.
//! * [`sampled_base_linear`]: the poles of the sampled base-linear closed loop over κ (the
//!   stability test of `export`).
//! * [`summary`]: all verdicts of one controller over the κ grid ([`stability_summary`]).

pub mod base_linear;
pub mod frequency_domain;
pub mod h_beta;
pub mod nonlinearity;
pub mod nyquist;
pub mod sampled_base_linear;
pub mod summary;

pub use base_linear::{
    base_linear_closed_loop, base_linear_stability, hurwitz_report, linear_closed_loop,
    linear_stability, reset_form, reset_form_triggered, BaseLinearReport, ClosedLoop, ResetForm,
};
pub use frequency_domain::{
    h_beta_from_loop, h_beta_from_loop_triggered, theta_n, theta_n_triggered, ThetaNReport,
};
pub use h_beta::{
    h_beta, h_beta_response, h_beta_triggered, reset_form_lmi, HBetaMethod, HBetaOptions,
    HBetaReport,
};
pub use nonlinearity::{nonlinearity, nonlinearity_with, sigma2_pct, NonlinearityPoint};
pub use nyquist::{nyquist_stable, NyquistReport};
pub use summary::{
    stability_summary, stability_summary_with, KappaStability, PoleAt, StabilityChecks,
    StabilitySummary,
};

#[cfg(test)]
pub(crate) mod testutil {
    //! Small realisation helpers for the tests of this module only.
    use crate::lti::statespace::StateSpace;
    use crate::reset::ResetElement;
    use nalgebra::{DMatrix, DVector, RowDVector};
    use num_complex::Complex64;

    /// Controllable canonical realisation of `num(s)/den(s)`, coefficients in descending
    /// powers, `deg num ≤ deg den`.
    pub fn tf(num: &[f64], den: &[f64]) -> StateSpace {
        let n = den.len() - 1;
        assert!(num.len() <= den.len());
        let a0 = den[0];
        let den: Vec<f64> = den.iter().map(|x| x / a0).collect();
        let mut nm = vec![0.0; n + 1 - num.len()];
        nm.extend(num.iter().map(|x| x / a0));
        let d = nm[0];
        // strictly proper remainder: nm − d·den
        let rem: Vec<f64> = (0..=n).map(|i| nm[i] - d * den[i]).collect();
        let mut a = DMatrix::zeros(n, n);
        for j in 0..n {
            a[(0, j)] = -den[j + 1];
        }
        for i in 1..n {
            a[(i, i - 1)] = 1.0;
        }
        let mut b = DVector::zeros(n);
        if n > 0 {
            b[0] = 1.0;
        }
        let c = RowDVector::from_fn(n, |_, j| rem[j + 1]);
        StateSpace::new(a, b, c, d).unwrap()
    }

    /// Polynomial product (descending coefficients).
    pub fn conv(p: &[f64], q: &[f64]) -> Vec<f64> {
        let mut r = vec![0.0; p.len() + q.len() - 1];
        for (i, a) in p.iter().enumerate() {
            for (j, b) in q.iter().enumerate() {
                r[i + j] += a * b;
            }
        }
        r
    }

    /// Evaluates a polynomial (descending coefficients) at `s`.
    pub fn polyval(p: &[f64], s: Complex64) -> Complex64 {
        p.iter()
            .fold(Complex64::new(0.0, 0.0), |acc, &c| acc * s + c)
    }

    /// The FORE `1/(s/ωr + 1)` with corner `omega_r` in rad/s and reset factor `|γ| ≤ 1`.
    pub fn fore(omega_r: f64, gamma: f64) -> ResetElement {
        assert!(gamma.abs() <= 1.0, "γ = {gamma}: use expanding_fore");
        expanding_fore(omega_r, gamma)
    }

    /// The FORE of [`fore`] with any `gamma`, also `|γ| > 1` (an expanding reset, which
    /// `ResetElement::new` rejects), for the tests of the certificates' refusals.
    pub fn expanding_fore(omega_r: f64, gamma: f64) -> ResetElement {
        ResetElement::new_unchecked(
            "fore",
            DMatrix::from_element(1, 1, -omega_r),
            DVector::from_element(1, omega_r),
            RowDVector::from_element(1, 1.0),
            0.0,
            DMatrix::from_element(1, 1, gamma),
        )
    }

    pub fn clegg() -> ResetElement {
        ResetElement::new(
            "clegg",
            DMatrix::zeros(1, 1),
            DVector::from_element(1, 1.0),
            RowDVector::from_element(1, 1.0),
            0.0,
            DMatrix::zeros(1, 1),
        )
        .unwrap()
    }

    /// Loops whose base-linear system is stable and whose resets on `v` decay, but which
    /// diverge when the reset is triggered by the lag `C_s = (s/ωz + 1)/(s/ωp + 1)`:
    /// `(element, plant numerator, denominator, ωz, ωp)`. Found by a random search over
    /// third-order plants (seeds 777 and 4242, 1200 draws); the FORE loop is certified
    /// without the filter.
    pub fn destabilised_by_trigger() -> Vec<(crate::reset::ResetElement, StateSpace, f64, f64)> {
        vec![
            (
                clegg(),
                tf(&[0.601, 1.4973, 1.2269], &[1.0, 0.72457, 2.40858, 0.184149]),
                5.253,
                0.606,
            ),
            (
                fore(1.526, 0.0),
                tf(
                    &[0.28551, 0.30018, 0.14141],
                    &[1.0, 2.06518, 0.062663, 0.506476],
                ),
                5.665,
                0.046,
            ),
        ]
    }

    /// A deterministic uniform [0, 1) sequence (a 64-bit LCG, Knuth's MMIX constants) for
    /// the random families of loops in the tests.
    pub fn lcg(mut seed: u64) -> impl FnMut() -> f64 {
        move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64) / ((1u64 << 53) as f64)
        }
    }

    /// Event-located simulation of the autonomous reset system `ẋ = A x`, `x⁺ = A_ρ̄ x` at
    /// sign changes of `v = C_v x`: exact flow by the matrix exponential over steps `h`,
    /// crossing instant by bisection (60 halvings). Returns `‖x(t)‖` at every step end.
    /// An independent (time-domain) reference for the LMI verdicts.
    pub fn simulate_reset(
        form: &crate::stability::ResetForm,
        x0: &DVector<f64>,
        h: f64,
        steps: usize,
    ) -> Vec<f64> {
        simulate_reset_states(form, x0, h, steps)
            .iter()
            .map(|x| x.norm())
            .collect()
    }

    /// As [`simulate_reset`], returning the states at every step end.
    pub fn simulate_reset_states(
        form: &crate::stability::ResetForm,
        x0: &DVector<f64>,
        h: f64,
        steps: usize,
    ) -> Vec<DVector<f64>> {
        let e_h = (&form.a * h).exp();
        let v_of = |x: &DVector<f64>| (&form.c_v * x)[0];
        let mut x = x0.clone();
        let mut norms = Vec::with_capacity(steps);
        let tol = 1e-13;
        let mut last_sign = v_of(&x).signum();
        for _ in 0..steps {
            let xn = &e_h * &x;
            let vn = v_of(&xn);
            let scale = x.norm().max(xn.norm()) * form.c_v.norm();
            if vn.abs() > tol * scale && vn.signum() != last_sign && last_sign != 0.0 {
                // bisection for the crossing time τ ∈ (0, h)
                let (mut lo, mut hi) = (0.0, h);
                for _ in 0..60 {
                    let mid = 0.5 * (lo + hi);
                    let vm = v_of(&((&form.a * mid).exp() * &x));
                    if vm.signum() == last_sign {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                let xc = (&form.a * hi).exp() * &x;
                let xr = &form.a_rho_bar * xc;
                x = (&form.a * (h - hi)).exp() * xr;
                let v_after = v_of(&x);
                last_sign = if v_after.abs() > tol * scale {
                    v_after.signum()
                } else {
                    vn.signum()
                };
            } else {
                x = xn;
                if vn.abs() > tol * scale {
                    last_sign = vn.signum();
                }
            }
            norms.push(x.clone());
        }
        norms
    }

    #[test]
    fn tf_realisation_matches_rational_function() {
        // Reference: direct polynomial evaluation of (2s² + 3)/(s³ + 4s² + 5s + 6) and of
        // the biproper (s + 3)/(2s + 1).
        for (num, den) in [
            (vec![2.0, 0.0, 3.0], vec![1.0, 4.0, 5.0, 6.0]),
            (vec![1.0, 3.0], vec![2.0, 1.0]),
        ] {
            let g = tf(&num, &den);
            for w in [0.1, 1.0, 7.0] {
                let s = Complex64::new(0.0, w);
                let expect = polyval(&num, s) / polyval(&den, s);
                assert!((g.response(w).unwrap() - expect).norm() < 1e-12);
            }
        }
    }
}
