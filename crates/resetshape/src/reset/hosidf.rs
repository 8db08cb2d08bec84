//! Sinusoidal-input describing functions of reset elements: the SIDF `H1` and the
//! higher-order SIDFs `Hn` (docs/method.md §5; Saikumar, Heinen, HosseinNia 2021, *Loop-shaping for
//! reset control systems: a higher-order sinusoidal-input describing functions approach*,
//! Theorem 3.1).
//!
//! Convention: for the input `e(t) = sin(ωt)` the periodic steady-state output of the reset
//! element is `u(t) = Σ_n |Hn(ω)| sin(nωt + ∠Hn(ω))`. The even harmonics vanish (the output
//! is half-wave antisymmetric).
//!
//! The state-space formula of Theorem 3.1 is the one definition used by every element; the
//! FORE closed forms of the paper's eq. (16)–(17) are provided only as independent
//! references ([`fore_sidf_closed_form`], [`fore_hosidf_closed_form`]).

use std::f64::consts::PI;

use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;

use crate::error::{invalid, positive, Error, Result};
use crate::reset::{hz_text, ResetElement};

/// The ω-dependent part of the HOSIDF of one element at one frequency, computed once and
/// reused for every harmonic (Saikumar et al. 2021, Thm 3.1):
/// `theta_b = Θ_D(ω) B_R`, so that
/// `H1 = C_R (jωI − A_R)⁻¹ (B_R + j·theta_b) + D_R` and
/// `Hn = C_R (jnωI − A_R)⁻¹ j·theta_b` for odd n ≥ 3.
#[derive(Debug, Clone)]
pub struct HosidfAt<'a> {
    pub element: &'a ResetElement,
    /// Input frequency (rad/s).
    pub omega: f64,
    /// `Θ_D(ω) B_R` (length n).
    pub theta_b: DVector<f64>,
    /// Eigenvalues of `A_R`, to reject harmonics that hit a pole of the base linear system.
    eig_a_r: Vec<Complex64>,
}

/// `(Λ, Δ, Δr, eigenvalues of A_R)` at one frequency.
type ThetaFactors = (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>, Vec<Complex64>);

/// Reusable storage for the complex solve `(sI − A_R) y = r`, so that evaluating many
/// harmonics does not allocate per harmonic.
#[derive(Debug, Clone, Default)]
pub struct Workspace {
    m: Vec<Complex64>,
    r: Vec<Complex64>,
}

impl ResetElement {
    /// `Θ_D(ω)` of Saikumar et al. 2021, Thm 3.1 (docs/method.md §5), `omega` > 0 in rad/s:
    ///
    /// `Λ = ω²I + A_R²`, `Δ = I + e^{πA_R/ω}`, `Δr = I + A_ρ e^{πA_R/ω}`,
    /// `Γr = Δr⁻¹ A_ρ Δ Λ⁻¹`, `Θ_D = −(2ω²/π) Δ (Γr − Λ⁻¹)`.
    ///
    /// Evaluated in the algebraically identical form `Θ_D = (2ω²/π) Δ Δr⁻¹ (I − A_ρ) Λ⁻¹`
    /// (because `A_ρΔ − Δr = A_ρ − I`), which avoids the cancellation in `Γr − Λ⁻¹` and
    /// gives `Θ_D = 0` exactly for `A_ρ = I`. Fails (naming the frequency in Hz) when the
    /// steady state does not exist, see [`ResetElement::check_steady_state`].
    pub fn theta_d(&self, omega: f64) -> Result<DMatrix<f64>> {
        let (lambda, delta, delta_r, _) = self.theta_factors(omega)?;
        let n = self.order();
        let lambda_inv = lambda
            .lu()
            .try_inverse()
            .ok_or_else(|| self.singular(omega, "Λ"))?;
        let rhs = (DMatrix::identity(n, n) - &self.a_rho) * lambda_inv;
        let z = delta_r
            .lu()
            .solve(&rhs)
            .ok_or_else(|| self.singular(omega, "Δr"))?;
        Ok(delta * z * (2.0 * omega * omega / PI))
    }

    /// Precomputes `Θ_D(ω) B_R` for all harmonics at `omega` (rad/s, > 0); see [`HosidfAt`].
    pub fn hosidf_at(&self, omega: f64) -> Result<HosidfAt<'_>> {
        let (lambda, delta, delta_r, eig_a_r) = self.theta_factors(omega)?;
        let v = lambda
            .lu()
            .solve(&self.b_r)
            .ok_or_else(|| self.singular(omega, "Λ"))?;
        let w = &v - &self.a_rho * &v;
        let z = delta_r
            .lu()
            .solve(&w)
            .ok_or_else(|| self.singular(omega, "Δr"))?;
        let theta_b = delta * z * (2.0 * omega * omega / PI);
        Ok(HosidfAt {
            element: self,
            omega,
            theta_b,
            eig_a_r,
        })
    }

    /// SIDF `H1(ω)` (docs/method.md §5; Saikumar et al. 2021 Thm 3.1), `omega` > 0 in rad/s:
    /// `H1 = C_R (jωI − A_R)⁻¹ (I + jΘ_D) B_R + D_R`. For the FORE this is the paper's
    /// eq. (16).
    pub fn sidf(&self, omega: f64) -> Result<Complex64> {
        if let Some(h) = self.first_order_sidf(omega) {
            return Ok(h);
        }
        self.hosidf(omega, 1)
    }

    /// Theorem 3.1 for a one-state element (the FORE, a Clegg integrator, any first-order
    /// reset element), written out in scalars: with `a = A_R`, `ρ = A_ρ`, `e = e^{πa/ω}`,
    /// `θ_b = (2ω²/π)(1 + e)(1 − ρ) B_R / ((1 + ρe)(ω² + a²))` and
    /// `H1 = C_R (B_R + jθ_b)/(jω − a) + D_R` — the same formula as the general path, with
    /// no matrix exponential, eigendecomposition or allocation (the tuner evaluates it
    /// thousands of times per candidate). `None` when the element has more than one state
    /// or the steady state may not exist (`|ρe| ≥ 1`, `e` not finite, `ω` not positive):
    /// the general path then gives the value or the error with its reason.
    fn first_order_sidf(&self, omega: f64) -> Option<Complex64> {
        let [a, b, c, rho, _] = self.first_order_scalars()?;
        if !(omega.is_finite() && omega > 0.0) {
            return None;
        }
        let e = (PI * a / omega).exp();
        let lambda = omega * omega + a * a;
        if !(e.is_finite() && (rho * e).abs() < 1.0 && lambda > 0.0) {
            return None;
        }
        // |jω − a|² = λ, so (B_R + jθ_b)/(jω − a) = (B_R + jθ_b)(−a − jω)/λ: two divisions
        // in all (1/λ and the one inside θ_b) instead of five.
        let inv_lambda = 1.0 / lambda;
        let theta_b =
            2.0 / PI * omega * omega * inv_lambda * (1.0 - rho) * b * (1.0 + e) / (1.0 + rho * e);
        let ci = c * inv_lambda;
        let h = Complex64::new(
            ci * (theta_b * omega - a * b) + self.d_r,
            -ci * (b * omega + a * theta_b),
        );
        h.is_finite().then_some(h)
    }

    /// `[A_R, B_R, C_R, A_ρ, D_R]` of a one-state element (the scalars of
    /// [`Self::first_order_sidf`]); `None` for more states.
    pub(crate) fn first_order_scalars(&self) -> Option<[f64; 5]> {
        (self.order() == 1).then(|| {
            [
                self.a_r[(0, 0)],
                self.b_r[0],
                self.c_r[0],
                self.a_rho[(0, 0)],
                self.d_r,
            ]
        })
    }

    /// n-th harmonic describing function `Hn(ω)`, `omega` > 0 in rad/s, `n` ≥ 1:
    /// `H1` as in [`ResetElement::sidf`], `Hn = C_R (jnωI − A_R)⁻¹ jΘ_D B_R` for odd
    /// n ≥ 3, `Hn = 0` for even n (Saikumar et al. 2021 Thm 3.1).
    pub fn hosidf(&self, omega: f64, n: usize) -> Result<Complex64> {
        if n == 0 {
            return Err(invalid("n", "harmonic number must be >= 1, got 0"));
        }
        self.hosidf_at(omega)?
            .harmonic_with(n, &mut Workspace::default())
    }

    /// `[H1, H2, …, H_{n_max}]` at `omega` (rad/s, > 0): entry i is harmonic n = i + 1, the
    /// even ones are 0. `Θ_D(ω)` is computed once; no allocation per harmonic.
    ///
    /// # Example
    /// The paper's FORE (fr = 324 Hz, γ = 0.3) at 1 kHz, against the closed form of eq. 16:
    /// ```
    /// use resetshape::reset::ResetElement;
    /// use resetshape::reset::hosidf::fore_sidf_closed_form;
    /// use std::f64::consts::PI;
    ///
    /// let fore = ResetElement::fore(324.0, 0.3)?;
    /// let (w, wr) = (2.0 * PI * 1000.0, 2.0 * PI * 324.0);
    /// let h = fore.harmonics(w, 3)?;
    /// assert!((h[0] - fore_sidf_closed_form(w, wr, 0.3)).norm() < 1e-12);
    /// assert_eq!(h[1].norm(), 0.0); // even harmonics vanish
    /// assert!(h[2].norm() < h[0].norm()); // the third harmonic is smaller
    /// # Ok::<(), resetshape::Error>(())
    /// ```
    ///
    /// # Errors
    /// `omega` not finite and positive, or `ω` on a pole of the base linear system.
    pub fn harmonics(&self, omega: f64, n_max: usize) -> Result<Vec<Complex64>> {
        let at = self.hosidf_at(omega)?;
        let mut ws = Workspace::default();
        (1..=n_max).map(|n| at.harmonic_with(n, &mut ws)).collect()
    }

    /// Λ, Δ, Δr of Thm 3.1 (and the eigenvalues of A_R) after the existence conditions
    /// have been checked.
    fn theta_factors(&self, omega: f64) -> Result<ThetaFactors> {
        positive("omega", omega)?;
        let n = self.order();
        let eye = DMatrix::<f64>::identity(n, n);
        let lambda = &eye * (omega * omega) + &self.a_r * &self.a_r;
        let e_half = (&self.a_r * (PI / omega)).exp();
        let eig_a_r: Vec<Complex64> = crate::numerics::eigen::eigenvalues(&self.a_r)?;
        self.steady_state_conditions(omega, &lambda, &e_half, &eig_a_r)?;
        let delta_r = &eye + &self.a_rho * &e_half;
        let delta = eye + e_half;
        Ok((lambda, delta, delta_r, eig_a_r))
    }

    fn singular(&self, omega: f64, what: &str) -> Error {
        Error::Numerics(format!(
            "reset element `{}`: {what}(ω) is numerically singular at {}",
            self.name,
            hz_text(omega)
        ))
    }
}

impl HosidfAt<'_> {
    /// Harmonic `n` ≥ 1 (see [`ResetElement::hosidf`]).
    pub fn harmonic(&self, n: usize) -> Result<Complex64> {
        self.harmonic_with(n, &mut Workspace::default())
    }

    /// Harmonic `n` ≥ 1 using `ws` as scratch space (allocation-free once `ws` has grown).
    pub fn harmonic_with(&self, n: usize, ws: &mut Workspace) -> Result<Complex64> {
        let el = self.element;
        if n == 0 {
            return Err(invalid("n", "harmonic number must be >= 1, got 0"));
        }
        if n.is_multiple_of(2) {
            return Ok(Complex64::new(0.0, 0.0));
        }
        let s = Complex64::new(0.0, n as f64 * self.omega);
        if self
            .eig_a_r
            .iter()
            .any(|l| (l - s).norm() <= 1e-12 * s.im.max(l.norm()))
        {
            return Err(Error::Model {
                block: el.name.clone(),
                reason: format!(
                    "harmonic {n} of {} falls on a pole of the base linear system",
                    hz_text(self.omega)
                ),
            });
        }
        let k = el.order();
        ws.m.clear();
        ws.m.extend((0..k * k).map(|idx| {
            let (i, j) = (idx / k, idx % k);
            let diag = if i == j { s } else { Complex64::new(0.0, 0.0) };
            diag - el.a_r[(i, j)]
        }));
        ws.r.clear();
        if n == 1 {
            ws.r.extend((0..k).map(|i| Complex64::new(el.b_r[i], self.theta_b[i])));
        } else {
            ws.r.extend((0..k).map(|i| Complex64::new(0.0, self.theta_b[i])));
        }
        if !solve_in_place(k, &mut ws.m, &mut ws.r) {
            return Err(Error::Numerics(format!(
                "reset element `{}`: j{n}ω·I − A_R is numerically singular at {}",
                el.name,
                hz_text(self.omega)
            )));
        }
        let y: Complex64 = (0..k).map(|i| ws.r[i] * el.c_r[i]).sum();
        Ok(if n == 1 { y + el.d_r } else { y })
    }
}

/// Gaussian elimination with partial pivoting on the row-major k×k matrix `m`; the solution
/// overwrites `r`. Returns false on an exactly zero or non-finite pivot.
fn solve_in_place(k: usize, m: &mut [Complex64], r: &mut [Complex64]) -> bool {
    for col in 0..k {
        let piv = (col..k)
            .max_by(|&a, &b| m[a * k + col].norm().total_cmp(&m[b * k + col].norm()))
            .unwrap_or(col);
        let p = m[piv * k + col];
        if p.norm() == 0.0 || !p.is_finite() {
            return false;
        }
        if piv != col {
            for j in 0..k {
                m.swap(piv * k + j, col * k + j);
            }
            r.swap(piv, col);
        }
        for row in col + 1..k {
            let f = m[row * k + col] / p;
            if f.norm() == 0.0 {
                continue;
            }
            for j in col..k {
                let v = m[col * k + j];
                m[row * k + j] -= f * v;
            }
            let v = r[col];
            r[row] -= f * v;
        }
    }
    for row in (0..k).rev() {
        let mut acc = r[row];
        for j in row + 1..k {
            acc -= m[row * k + j] * r[j];
        }
        r[row] = acc / m[row * k + row];
    }
    true
}

/// `θ(ω)` of the paper's eq. (16) for the FORE (`omega`, `omega_r` in rad/s, `gamma` the
/// reset factor): `2ω²(1−γ)(1+e^{−πωr/ω}) / (π(1+γe^{−πωr/ω})(ω²+ωr²))`.
fn fore_theta(omega: f64, omega_r: f64, gamma: f64) -> f64 {
    let e = (-PI * omega_r / omega).exp();
    2.0 * omega * omega * (1.0 - gamma) * (1.0 + e)
        / (PI * (1.0 + gamma * e) * (omega * omega + omega_r * omega_r))
}

/// SIDF of the FORE in closed form, the paper's eq. (16):
/// `R1(jω) = (1 + jθ(ω)) / (jω/ωr + 1)`. `omega`, `omega_r` in rad/s, `gamma ∈ [−1, 1]`.
/// An independent reference for tests; the library itself uses [`ResetElement::sidf`].
pub fn fore_sidf_closed_form(omega: f64, omega_r: f64, gamma: f64) -> Complex64 {
    let theta = fore_theta(omega, omega_r, gamma);
    Complex64::new(1.0, theta) / Complex64::new(1.0, omega / omega_r)
}

/// HOSIDF of the FORE in closed form, the paper's eq. (17) (`Rn`):
/// `Rn(jω) = jθ(ω) / (jnω/ωr + 1)` for odd n ≥ 3, 0 for even n (and n = 0); n = 1 returns
/// the SIDF [`fore_sidf_closed_form`]. `omega`, `omega_r` in rad/s. Test reference only.
pub fn fore_hosidf_closed_form(omega: f64, omega_r: f64, gamma: f64, n: usize) -> Complex64 {
    match n {
        1 => fore_sidf_closed_form(omega, omega_r, gamma),
        n if n.is_multiple_of(2) => Complex64::new(0.0, 0.0),
        n => {
            let theta = fore_theta(omega, omega_r, gamma);
            Complex64::new(0.0, theta) / Complex64::new(1.0, n as f64 * omega / omega_r)
        }
    }
}

/// Gain correction `α = sqrt(1 + θ∞²)`, `θ∞ = 4(1−γ)/(π(1+γ))`, of the CgLp lead filter
/// (docs/method.md §5): the FORE's SIDF tends to α times its base linear gain as ω → ∞.
/// `gamma` is the reset factor in [−1, 1]; γ = 0.3 gives 1.2125 (paper: 1.21).
/// γ = −1 returns `f64::INFINITY` (θ∞ is unbounded), not an error.
pub fn cglp_alpha(gamma: f64) -> f64 {
    if gamma <= -1.0 {
        return f64::INFINITY;
    }
    let theta_inf = 4.0 * (1.0 - gamma) / (PI * (1.0 + gamma));
    (1.0 + theta_inf * theta_inf).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::RowDVector;

    fn log_grid(f_lo: f64, f_hi: f64, n: usize) -> Vec<f64> {
        (0..n)
            .map(|i| 2.0 * PI * f_lo * (f_hi / f_lo).powf(i as f64 / (n - 1) as f64))
            .collect()
    }

    fn rel(a: Complex64, b: Complex64) -> f64 {
        (a - b).norm() / b.norm()
    }

    #[test]
    fn fore_sidf_and_hosidf_match_paper_eq16_eq17() {
        // Reference: closed forms of the paper's eq. (16) (R1) and eq. (17) (Rn).
        let mut worst: f64 = 0.0;
        for fr in [324.0, 7.0] {
            let wr = 2.0 * PI * fr;
            for gamma in [-0.9, -0.5, 0.0, 0.3, 0.7, 1.0] {
                let fore = ResetElement::fore(fr, gamma).unwrap();
                for w in log_grid(1.0, 1e5, 241) {
                    let h = fore.harmonics(w, 7).unwrap();
                    for n in [1usize, 3, 5, 7] {
                        let c = fore_hosidf_closed_form(w, wr, gamma, n);
                        let err = (h[n - 1] - c).norm();
                        assert!(
                            err <= 1e-10 * c.norm(),
                            "fr {fr} γ {gamma} ω {w} n {n}: {} vs {c}",
                            h[n - 1]
                        );
                        if c.norm() > 0.0 {
                            worst = worst.max(err / c.norm());
                        }
                    }
                    for n in [2usize, 4, 6] {
                        assert_eq!(h[n - 1], Complex64::new(0.0, 0.0));
                    }
                }
            }
        }
        eprintln!("worst relative error vs eq. 16/17: {worst:e}");
    }

    #[test]
    fn first_order_sidf_equals_the_general_theorem_path_and_eq16() {
        // Two references for the scalar path of `sidf`: the matrix path of Thm 3.1
        // (`hosidf(ω, 1)`, matrix exponential and LU solves) on first-order elements with
        // arbitrary (a, b, c, d, ρ), and the paper's closed form eq. (16) for the FORE.
        let mut worst: f64 = 0.0;
        for (a, b, c, d, rho) in [
            (-2000.0, 2000.0, 1.0, 0.0, 0.3),
            (-50.0, 3.0, -0.7, 0.2, -0.6),
            (0.0, 1.0, 1.0, 0.0, 0.0),
            (120.0, 1.0, 2.0, 0.0, 0.0),
            (-1e4, 5e3, 1.5, -0.1, 0.95),
        ] {
            let el = ResetElement::new(
                "first order",
                DMatrix::from_element(1, 1, a),
                DVector::from_element(1, b),
                RowDVector::from_element(1, c),
                d,
                DMatrix::from_element(1, 1, rho),
            )
            .unwrap();
            for w in log_grid(1.0, 1e5, 97) {
                assert!(
                    el.first_order_sidf(w).is_some() || (rho * (PI * a / w).exp()).abs() >= 1.0
                );
                match (el.sidf(w), el.hosidf(w, 1)) {
                    (Ok(fast), Ok(general)) => worst = worst.max(rel(fast, general)),
                    (fast, general) => assert_eq!(fast.is_err(), general.is_err(), "a {a} ω {w}"),
                }
            }
        }
        assert!(worst < 1e-12, "scalar vs matrix path: {worst:e}");
        let fore = ResetElement::fore(250.5, 0.3).unwrap();
        for w in log_grid(1.0, 1e5, 97) {
            let r = fore_sidf_closed_form(w, 2.0 * PI * 250.5, 0.3);
            assert!(rel(fore.sidf(w).unwrap(), r) < 1e-13);
        }
    }

    #[test]
    fn fore_sidf_gives_phase_lead_over_base_linear() {
        // Reference: eq. (16), θ(ω) > 0 for γ < 1 ⇒ ∠R1 > ∠(1/(jω/ωr+1)).
        let fore = ResetElement::fore(100.0, 0.3).unwrap();
        for w in log_grid(1.0, 1e4, 50) {
            let h1 = fore.sidf(w).unwrap();
            let bl = fore.base_linear_response(w).unwrap();
            assert!(h1.arg() > bl.arg(), "ω {w}: {h1} vs {bl}");
        }
    }

    #[test]
    fn no_reset_gives_base_linear_and_no_harmonics() {
        // Reference: with A_ρ = I the element is its base linear system (eq. 16 with γ = 1).
        for el in [
            ResetElement::fore(324.0, 1.0).unwrap(),
            ResetElement::sore(200.0, 0.4, 1.0).unwrap(),
        ] {
            for w in log_grid(1.0, 1e5, 60) {
                let h = el.harmonics(w, 9).unwrap();
                let bl = el.base_linear_response(w).unwrap();
                assert!(rel(h[0], bl) < 1e-12, "{}: ω {w}", el.name);
                for hn in &h[1..] {
                    assert!(hn.norm() <= 1e-14 * bl.norm());
                }
            }
        }
    }

    #[test]
    fn clegg_sidf_is_1_over_jw_times_1_plus_j4_over_pi() {
        // Reference: Clegg 1958 / Krishnan & Horowitz 1974: H1 = (1 + j4/π)/(jω), phase
        // atan(4/π) − 90° = −38.146°, gain 1.61899/ω. Harmonics from the exact steady-state
        // output (1/ω)(−cos ωt + square wave): Hn = 4/(πnω) for odd n.
        let clegg = ResetElement::clegg();
        for w in [0.01, 1.0, 2.0 * PI * 324.0, 1e6] {
            let h = clegg.harmonics(w, 7).unwrap();
            let expect = Complex64::new(1.0, 4.0 / PI) / Complex64::new(0.0, w);
            assert!(rel(h[0], expect) < 1e-13, "ω {w}");
            assert!((h[0].arg().to_degrees() + 38.146).abs() < 1e-3);
            assert!((h[0].norm() * w - 1.61899).abs() < 1e-5);
            for n in [3usize, 5, 7] {
                let e = Complex64::new(4.0 / (PI * n as f64 * w), 0.0);
                assert!(rel(h[n - 1], e) < 1e-13, "ω {w} n {n}");
            }
        }
    }

    #[test]
    fn pci_sidf_matches_hand_derived_closed_form() {
        // Reference: Thm 3.1 with A_R = 0 reduces by hand to
        // H1 = kp + (ki/(jω))(1 + j·4(1−γ)/(π(1+γ))) (Baños & Vidal 2007 for the PCI).
        let (kp, ki, gamma) = (1.5, 40.0, 0.25);
        let pci = ResetElement::pci(kp, ki, gamma).unwrap();
        let th = 4.0 * (1.0 - gamma) / (PI * (1.0 + gamma));
        for w in [0.3, 3.0, 300.0] {
            let expect =
                Complex64::new(kp, 0.0) + Complex64::new(ki, ki * th) / Complex64::new(0.0, w);
            assert!(rel(pci.sidf(w).unwrap(), expect) < 1e-13);
        }
        // γ = −1 makes the reset-to-reset map a reflection: no steady state.
        let msg = ResetElement::pci(1.0, 1.0, -1.0)
            .unwrap()
            .sidf(10.0)
            .unwrap_err()
            .to_string();
        assert!(msg.contains("spectral radius"), "{msg}");
    }

    #[test]
    fn implementation_matches_literal_theorem_formula() {
        // Reference: Thm 3.1 as written in docs/method.md §5, evaluated literally with explicit
        // inverses, Θ_D = −(2ω²/π) Δ (Δr⁻¹ A_ρ Δ Λ⁻¹ − Λ⁻¹), on a 3-state element with a
        // non-commuting, non-symmetric reset map.
        let a = DMatrix::from_row_slice(
            3,
            3,
            &[-50.0, 20.0, 0.0, -30.0, -10.0, 5.0, 1.0, 0.0, -200.0],
        );
        let b = DVector::from_column_slice(&[1.0, -2.0, 30.0]);
        let c = RowDVector::from_row_slice(&[0.5, 1.0, -0.1]);
        let rho = DMatrix::from_row_slice(3, 3, &[0.2, 0.1, 0.0, -0.1, 0.5, 0.0, 0.0, 0.3, 0.8]);
        let el =
            ResetElement::new("three", a.clone(), b.clone(), c.clone(), 0.7, rho.clone()).unwrap();
        let eye = DMatrix::<f64>::identity(3, 3);
        for w in [3.0, 40.0, 400.0, 5000.0] {
            let lam = &eye * (w * w) + &a * &a;
            let e = (&a * (PI / w)).exp();
            let delta = &eye + &e;
            let delta_r = &eye + &rho * &e;
            let lam_inv = lam.clone().try_inverse().unwrap();
            let gamma_r = delta_r.clone().try_inverse().unwrap() * &rho * &delta * &lam_inv;
            let theta = -(2.0 * w * w / PI) * &delta * (gamma_r - &lam_inv);
            let got = el.theta_d(w).unwrap();
            assert!((&got - &theta).norm() <= 1e-11 * theta.norm(), "ω {w}");
            let cplx = |m: &DMatrix<f64>| m.map(|x| Complex64::new(x, 0.0));
            for n in [1usize, 3, 5] {
                let s = Complex64::new(0.0, n as f64 * w);
                let res = (cplx(&eye) * s - cplx(&a)).try_inverse().unwrap();
                let jt = cplx(&theta) * Complex64::new(0.0, 1.0);
                let mid = if n == 1 { cplx(&eye) + jt } else { jt };
                let cc = c.map(|x| Complex64::new(x, 0.0));
                let bc = b.map(|x| Complex64::new(x, 0.0));
                let hn = (cc * res * mid * bc)[(0, 0)] + if n == 1 { 0.7 } else { 0.0 };
                let h = el.hosidf(w, n).unwrap();
                assert!(rel(h, hn) < 1e-11, "ω {w} n {n}: {h} vs {hn}");
            }
        }
    }

    #[test]
    fn harmonics_match_the_simulated_steady_state_of_a_sore() {
        // Reference: the periodic steady state computed in the time domain here, not by
        // Thm 3.1. The SORE is driven by sin ωt; the state [x; sin ωt; cos ωt] is propagated
        // exactly by the matrix exponential over 2000 steps per half period, reset by
        // x⁺ = A_ρ x at the known zero crossings t = kπ/ω, for 80 half periods (the
        // reset-to-reset map contracts by ≈ 0.1·e^{−ζωrπ/ω} ≈ 0.008 per half period); then
        // Hn = bₙ + j aₙ, bₙ = (2/T)∫u sin nωt, aₙ = (2/T)∫u cos nωt over the last period by
        // Simpson's rule on each half (the output jumps at the resets). Entry i of
        // `harmonics` must be harmonic n = i + 1. Tolerance 1e-8·|H1|: the propagation is
        // exact to rounding and Simpson's error is (h/T)⁴-small; neighbouring odd harmonics
        // differ by more than 10 % of themselves, an index shift would show.
        let sore = ResetElement::sore(200.0, 0.6, 0.1).unwrap();
        let w = 2.0 * PI * 150.0;
        let all = sore.harmonics(w, 11).unwrap();
        assert_eq!(all.len(), 11);
        let n = sore.order();
        let mut a = DMatrix::<f64>::zeros(n + 2, n + 2);
        a.view_mut((0, 0), (n, n)).copy_from(&sore.a_r);
        a.view_mut((0, n), (n, 1)).copy_from(&sore.b_r);
        a[(n, n + 1)] = w; // d/dt sin ωt = ω cos ωt
        a[(n + 1, n)] = -w; // d/dt cos ωt = −ω sin ωt
        let steps = 2000;
        let half = PI / w;
        let h = half / steps as f64;
        let step = (&a * h).exp();
        let mut z = DVector::<f64>::zeros(n + 2);
        z[n + 1] = 1.0; // t = 0: sin 0 = 0, cos 0 = 1
        let reset = |z: &mut DVector<f64>| {
            let x = &sore.a_rho * z.rows(0, n);
            z.rows_mut(0, n).copy_from(&x);
        };
        for _ in 0..80 {
            for _ in 0..steps {
                z = &step * &z;
            }
            reset(&mut z);
        }
        let mut sim = vec![Complex64::new(0.0, 0.0); 11];
        for k_half in 0..2 {
            let t0 = k_half as f64 * half;
            let mut u = Vec::with_capacity(steps + 1);
            for i in 0..=steps {
                u.push((&sore.c_r * z.rows(0, n))[0] + sore.d_r * z[n]);
                if i < steps {
                    z = &step * &z;
                }
            }
            reset(&mut z);
            for (m, hm) in sim.iter_mut().enumerate() {
                let nn = (m + 1) as f64;
                let (mut sb, mut sa) = (0.0, 0.0);
                for (i, ui) in u.iter().enumerate() {
                    let wgt = match i {
                        0 => 1.0,
                        i if i == steps => 1.0,
                        i if i % 2 == 1 => 4.0,
                        _ => 2.0,
                    };
                    let t = t0 + i as f64 * h;
                    sb += wgt * ui * (nn * w * t).sin();
                    sa += wgt * ui * (nn * w * t).cos();
                }
                let c = (2.0 / (2.0 * half)) * h / 3.0;
                *hm += Complex64::new(c * sb, c * sa);
            }
        }
        let tol = 1e-8 * sim[0].norm();
        let worst = all
            .iter()
            .zip(&sim)
            .map(|(a, b)| (a - b).norm() / sim[0].norm())
            .fold(0.0f64, f64::max);
        eprintln!("SORE harmonics vs simulated steady state: worst |ΔHn|/|H1| = {worst:.2e}");
        for (i, (got, expect)) in all.iter().zip(&sim).enumerate() {
            if i % 2 == 1 {
                assert_eq!(*got, Complex64::new(0.0, 0.0), "n = {}", i + 1);
            }
            assert!(
                (got - expect).norm() < tol,
                "n = {}: {got} vs simulated {expect}",
                i + 1
            );
        }
        // The single-harmonic entry point returns the same numbers.
        for (i, h) in all.iter().enumerate() {
            assert_eq!(*h, sore.hosidf(w, i + 1).unwrap());
        }
        assert!(sore.harmonics(w, 0).unwrap().is_empty());
        assert!(matches!(
            sore.hosidf(w, 0),
            Err(Error::InvalidParameter { ref field, .. }) if field.is("n")
        ));
        assert!(sore.sidf(-1.0).is_err());
    }

    #[test]
    fn missing_steady_state_is_reported_with_frequency() {
        // A_R = +5 (unstable) and A_ρ = I: spectral radius e^{5π/ω} > 1.
        let el = ResetElement::new(
            "grow",
            DMatrix::from_element(1, 1, 5.0),
            DVector::from_element(1, 1.0),
            RowDVector::from_element(1, 1.0),
            0.0,
            DMatrix::identity(1, 1),
        )
        .unwrap();
        let msg = el.sidf(2.0 * PI * 3.0).unwrap_err().to_string();
        assert!(
            msg.contains("3 Hz") && msg.contains("spectral radius"),
            "{msg}"
        );
    }

    #[test]
    fn cglp_alpha_matches_spec_and_fore_high_frequency_gain() {
        // Reference: α = sqrt(1 + θ∞²) of docs/method.md §5 (γ = 0.3 → 1.2125, paper 1.21) and the
        // ω → ∞ limit of eq. (16),
        // |R1| · ω/ωr → sqrt(1 + θ∞²).
        assert!((cglp_alpha(0.3) - 1.2125).abs() < 1e-4);
        assert_eq!(cglp_alpha(1.0), 1.0);
        assert_eq!(cglp_alpha(-1.0), f64::INFINITY);
        for gamma in [-0.5, 0.0, 0.3, 0.8] {
            let fore = ResetElement::fore(10.0, gamma).unwrap();
            let wr = 2.0 * PI * 10.0;
            let w = 1e5 * wr;
            let g = fore.sidf(w).unwrap().norm() * w / wr;
            assert!((g / cglp_alpha(gamma) - 1.0).abs() < 1e-4, "γ {gamma}: {g}");
        }
    }

    #[test]
    fn harmonic_on_a_base_linear_pole_is_an_error() {
        // Lightly damped SORE: poles at ωr(−ζ ± j sqrt(1−ζ²)) are off the axis, so use an
        // explicit oscillator whose pole j·ω0 equals the third harmonic of ω0/3.
        let w0 = 2.0 * PI * 90.0;
        let el = ResetElement::new(
            "osc",
            DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -w0 * w0, 0.0]),
            DVector::from_column_slice(&[0.0, 1.0]),
            RowDVector::from_row_slice(&[1.0, 0.0]),
            0.0,
            DMatrix::zeros(2, 2),
        )
        .unwrap();
        el.sidf(w0 / 3.0).unwrap();
        let msg = el.hosidf(w0 / 3.0, 3).unwrap_err().to_string();
        assert!(msg.contains("harmonic 3") && msg.contains("30 Hz"), "{msg}");
    }
}
