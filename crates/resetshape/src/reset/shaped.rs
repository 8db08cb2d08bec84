//! Reset elements whose resets are triggered by a *shaped* signal: the element's input is
//! `v`, but it resets when `C_s·v` crosses zero, with `C_s` a linear shaping filter in the
//! reset-trigger path (Karbasizadeh & HosseinNia, *Continuous reset element: transient and
//! steady-state analysis for precision motion systems*; the "shaping filter" of the
//! reset-control literature, e.g. Karbasizadeh, Saikumar, HosseinNia 2021).
//!
//! For the input `v = sin(ωt)` the trigger signal's first harmonic is
//! `|C_s(jω)| sin(ωt + φ)`, `φ = ∠C_s(jω)`, so in the describing-function (HOSIDF)
//! approximation the reset instants move from `ωt = kπ` to `ωt = kπ − φ`
//! ([`hosidf_with_trigger`]). With `φ = 0` this is Saikumar, Heinen, HosseinNia 2021,
//! Thm 3.1 ([`ResetElement::harmonics`]).

use std::f64::consts::PI;

use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;

use crate::error::{finite, Error, Result};
use crate::reset::{hz_text, ResetElement};

fn to_complex(m: &DMatrix<f64>) -> DMatrix<Complex64> {
    m.map(|x| Complex64::new(x, 0.0))
}

/// `[H1, H2, …, H_{n_max}]` of `element` when its resets happen at `ωt = kπ − φ`
/// (`trigger_phase_rad` = φ, radians, any finite value; `omega` > 0 in rad/s): the
/// phasors, in the convention of [`crate::reset::hosidf`] (`u(t) = Σ |Hn| sin(nωt + ∠Hn)` for
/// the input `sin ωt`), of the periodic steady state of `ẋ = A_R x + B_R sin ωt`,
/// `u = C_R x + D_R sin ωt`, `x⁺ = A_ρ x` at each reset. Even harmonics are 0.
///
/// Derivation (closed form, no time stepping). Let `θ0 = −φ`, `t0 = θ0/ω`,
/// `T = π/ω`, `Φ = e^{A_R T}` and `x_p(t) = Im((jωI − A_R)⁻¹ B_R e^{jωt})` the forced
/// solution, `x_p(t + T) = −x_p(t)`. The steady state is half-wave antisymmetric, so the
/// post-reset state `x0 = x(t0⁺)` satisfies `A_ρ(Φ x0 + Γ) = −x0` with
/// `Γ = x_p(t0+T) − Φ x_p(t0)`, i.e. `(I + A_ρ Φ) x0 = −A_ρ Γ`. On `(t0, t0+T)`,
/// `x = x_p + e^{A_R(t−t0)} h0`, `h0 = x0 − x_p(t0)`. For odd n,
/// `Hn = (2j/T)∫_{t0}^{t0+T} u e^{−jnωt} dt`; the forced part gives the base-linear
/// response `G(jω)` to `H1` only, and the homogeneous part, with
/// `∫₀ᵀ e^{(A−jnω)τ}dτ = (A − jnωI)⁻¹(e^{(A−jnω)T} − I)` and `e^{−jnπ} = −1`, gives
/// `(2j/T) e^{−jnθ0} C_R (A_R − jnωI)⁻¹ (−(I + Φ) h0)`.
///
/// Errors: those of [`ResetElement::check_steady_state`] (no periodic steady state at
/// this frequency), a non-finite `trigger_phase_rad`, or a numerically singular solve.
pub fn hosidf_with_trigger(
    element: &ResetElement,
    omega: f64,
    trigger_phase_rad: f64,
    n_max: usize,
) -> Result<Vec<Complex64>> {
    element.check_steady_state(omega)?;
    let phi = finite("trigger_phase_rad", trigger_phase_rad)?;
    let singular = |what: &str| {
        Error::Numerics(format!(
            "reset element `{}`: {what} is numerically singular at {}",
            element.name,
            hz_text(omega)
        ))
    };
    let n = element.order();
    let eye = DMatrix::<f64>::identity(n, n);
    let half = PI / omega;
    let theta0 = -phi;
    let a_c = to_complex(&element.a_r);
    let b_c = element.b_r.map(|x| Complex64::new(x, 0.0));
    let jw = Complex64::new(0.0, omega);
    let g = (DMatrix::<Complex64>::identity(n, n) * jw - &a_c)
        .lu()
        .solve(&b_c)
        .ok_or_else(|| singular("jωI − A_R"))?;
    let rot = Complex64::from_polar(1.0, theta0);
    let xp0: DVector<f64> = g.map(|z| (z * rot).im);
    let phi_m = (&element.a_r * half).exp();
    let gamma = -(&eye + &phi_m) * &xp0;
    let x0 = (&eye + &element.a_rho * &phi_m)
        .lu()
        .solve(&(-(&element.a_rho * gamma)))
        .ok_or_else(|| singular("I + A_ρ e^{πA_R/ω}"))?;
    let h0 = x0 - &xp0;
    let w = (-(&eye + &phi_m) * h0).map(|x| Complex64::new(x, 0.0));
    let c_c = element.c_r.map(|x| Complex64::new(x, 0.0));
    let g1 = (&c_c * &g)[0] + element.d_r;
    (1..=n_max)
        .map(|k| {
            if k % 2 == 0 {
                return Ok(Complex64::new(0.0, 0.0));
            }
            let jnw = Complex64::new(0.0, k as f64 * omega);
            let y = (&a_c - DMatrix::<Complex64>::identity(n, n) * jnw)
                .lu()
                .solve(&w)
                .ok_or_else(|| singular("A_R − jnωI"))?;
            let hom = Complex64::new(0.0, 2.0 / half)
                * Complex64::from_polar(1.0, -(k as f64) * theta0)
                * (&c_c * y)[0];
            Ok(if k == 1 { g1 + hom } else { hom })
        })
        .collect()
}

/// The SIDF `H1` of `element` with resets at `ωt = kπ − φ` (`trigger_phase_rad` = φ):
/// [`hosidf_with_trigger`]'s first harmonic, in scalars for a one-state element (no matrix
/// exponential, solve or allocation; the tuner evaluates it thousands of times per
/// candidate) and by the general path otherwise or when the steady state may not exist
/// (`|A_ρ e^{πA_R/ω}| ≥ 1`), whose error then says why.
pub fn sidf_with_trigger(
    element: &ResetElement,
    omega: f64,
    trigger_phase_rad: f64,
) -> Result<Complex64> {
    if let Some(h) = first_order_sidf_with_trigger(element, omega, trigger_phase_rad) {
        return Ok(h);
    }
    hosidf_with_trigger(element, omega, trigger_phase_rad, 1).map(|h| h[0])
}

/// [`hosidf_with_trigger`] for `n = 1` and one state, term by term in scalars: with
/// `a = A_R`, `ρ = A_ρ`, `g = B_R/(jω − a)`, `θ0 = −φ`, `Φ = e^{πa/ω}`,
/// `x_p0 = Im(g e^{jθ0})`, `h0 = −(1 − ρ) x_p0/(1 + ρΦ)` (from `x0 = ρ(1 + Φ) x_p0/(1 + ρΦ)`),
/// `H1 = C_R g + D_R + (2jω/π) e^{−jθ0} C_R (−(1 + Φ) h0)/(a − jω)`.
fn first_order_sidf_with_trigger(
    element: &ResetElement,
    omega: f64,
    phi: f64,
) -> Option<Complex64> {
    if element.order() != 1 || !(omega.is_finite() && omega > 0.0 && phi.is_finite()) {
        return None;
    }
    let (a, b, c, rho) = (
        element.a_r[(0, 0)],
        element.b_r[0],
        element.c_r[0],
        element.a_rho[(0, 0)],
    );
    let big_phi = (PI * a / omega).exp();
    if !(big_phi.is_finite() && (rho * big_phi).abs() < 1.0) {
        return None;
    }
    let g = b / Complex64::new(-a, omega);
    let xp0 = (g * Complex64::from_polar(1.0, -phi)).im;
    let h0 = -(1.0 - rho) * xp0 / (1.0 + rho * big_phi);
    let hom = Complex64::new(0.0, 2.0 * omega / PI)
        * Complex64::from_polar(1.0, phi)
        * (c * (-(1.0 + big_phi) * h0))
        / Complex64::new(a, -omega);
    let h = c * g + element.d_r + hom;
    h.is_finite().then_some(h)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn elements() -> Vec<ResetElement> {
        vec![
            ResetElement::fore(100.0, 0.0).unwrap(),
            ResetElement::fore(324.0, 0.3).unwrap(),
            ResetElement::sore(200.0, 0.4, -0.2).unwrap(),
            ResetElement::pci(0.5, 300.0, 0.1).unwrap(),
            ResetElement::clegg(),
        ]
    }

    #[test]
    fn zero_trigger_phase_is_theorem_3_1() {
        // Reference: Saikumar et al. 2021 Thm 3.1 as implemented in `harmonics`
        // (a different formula: Θ_D(ω) and the base-linear resolvent).
        for el in elements() {
            for f in [20.0, 150.0, 700.0] {
                let omega = 2.0 * PI * f;
                let a = el.harmonics(omega, 9).unwrap();
                let b = hosidf_with_trigger(&el, omega, 0.0, 9).unwrap();
                for (n, (x, y)) in a.iter().zip(&b).enumerate() {
                    let tol = 1e-10 * a[0].norm().max(1.0);
                    assert!(
                        (x - y).norm() < tol,
                        "{} f={f} n={}: {x} vs {y}",
                        el.name,
                        n + 1
                    );
                }
            }
        }
    }

    #[test]
    fn scalar_first_order_path_equals_the_matrix_path() {
        // Reference: the general (matrix) derivation of `hosidf_with_trigger`, on the
        // one-state elements (stable, partial reset, Clegg) over lead and lag phases.
        for el in [
            ResetElement::fore(100.0, 0.0).unwrap(),
            ResetElement::fore(324.0, 0.3).unwrap(),
            ResetElement::fore(50.0, -0.4).unwrap(),
            ResetElement::clegg(),
        ] {
            for f in [20.0, 150.0, 700.0, 5000.0] {
                for phi in [-1.2, -0.3, 0.0, 0.2, 0.9, 2.5] {
                    let omega = 2.0 * PI * f;
                    let m = hosidf_with_trigger(&el, omega, phi, 1).unwrap()[0];
                    let s = first_order_sidf_with_trigger(&el, omega, phi).unwrap();
                    assert!(
                        (m - s).norm() < 1e-12 * m.norm(),
                        "{} f={f} φ={phi}: {m} vs {s}",
                        el.name
                    );
                }
            }
        }
        // more than one state: the general path
        let sore = ResetElement::sore(200.0, 0.4, -0.2).unwrap();
        assert!(first_order_sidf_with_trigger(&sore, 1000.0, 0.3).is_none());
    }

    #[test]
    fn trigger_phase_pi_is_no_shift() {
        // Reference: resets at kπ − π are the same instants as at kπ.
        let el = ResetElement::fore(324.0, 0.3).unwrap();
        let omega = 2.0 * PI * 250.0;
        let a = hosidf_with_trigger(&el, omega, 0.0, 7).unwrap();
        let b = hosidf_with_trigger(&el, omega, PI, 7).unwrap();
        for (x, y) in a.iter().zip(&b) {
            assert!((x - y).norm() < 1e-10, "{x} vs {y}");
        }
    }

    #[test]
    fn no_reset_gives_base_linear_for_any_phase() {
        // Reference: with A_ρ = I the element is linear, H1 = G(jω), Hn = 0.
        let el = ResetElement::fore(100.0, 1.0).unwrap();
        let omega = 2.0 * PI * 80.0;
        let h = hosidf_with_trigger(&el, omega, 0.8, 5).unwrap();
        let g = el.base_linear_response(omega).unwrap();
        assert!((h[0] - g).norm() < 1e-12);
        assert!(h[2].norm() < 1e-12 && h[4].norm() < 1e-12);
    }

    /// Brute force: augment with the sine generator, propagate exactly with the matrix
    /// exponential on a fine grid, reset at ωt = kπ − φ, iterate to steady state, then
    /// Fourier coefficients by composite Simpson over one half period.
    fn brute_force(el: &ResetElement, omega: f64, phi: f64, n_max: usize) -> Vec<Complex64> {
        let n = el.order();
        let m = n + 2;
        let mut a = DMatrix::<f64>::zeros(m, m);
        a.view_mut((0, 0), (n, n)).copy_from(&el.a_r);
        a.view_mut((0, n), (n, 1)).copy_from(&el.b_r);
        a[(n, n + 1)] = omega; // s' = ω c
        a[(n + 1, n)] = -omega; // c' = −ω s
        let half = PI / omega;
        let steps = 4000;
        let h = half / steps as f64;
        let step = (&a * h).exp();
        let t0 = -phi / omega;
        let mut z = DVector::<f64>::zeros(m);
        z[n] = (omega * t0).sin();
        z[n + 1] = (omega * t0).cos();
        let reset = |z: &mut DVector<f64>| {
            let x = &el.a_rho * z.rows(0, n);
            z.rows_mut(0, n).copy_from(&x);
        };
        let mut samples = Vec::new();
        for period in 0..=400 {
            reset(&mut z);
            let last = period == 400; // an even number of half periods after t0
            for k in 0..=steps {
                if last {
                    let u = (&el.c_r * z.rows(0, n))[0] + el.d_r * z[n];
                    samples.push(u);
                }
                if k < steps {
                    z = &step * &z;
                }
            }
        }
        (1..=n_max)
            .map(|k| {
                let mut acc = Complex64::new(0.0, 0.0);
                for (i, u) in samples.iter().enumerate() {
                    let w = if i == 0 || i == steps {
                        1.0
                    } else if i % 2 == 1 {
                        4.0
                    } else {
                        2.0
                    };
                    let t = t0 + i as f64 * h;
                    acc += Complex64::from_polar(w * u, -(k as f64) * omega * t);
                }
                Complex64::new(0.0, 2.0 / half) * acc * (h / 3.0)
            })
            .collect()
    }

    #[test]
    fn shifted_resets_match_time_domain() {
        // Reference: brute-force periodic steady state (see `brute_force`).
        for (el, f, phi) in [
            (ResetElement::fore(324.0, 0.3).unwrap(), 150.0, 0.4),
            (ResetElement::fore(100.0, 0.0).unwrap(), 300.0, -0.9),
            (ResetElement::sore(200.0, 0.4, -0.2).unwrap(), 120.0, 1.2),
            (ResetElement::pci(0.5, 300.0, 0.1).unwrap(), 60.0, -0.3),
        ] {
            let omega = 2.0 * PI * f;
            let a = hosidf_with_trigger(&el, omega, phi, 7).unwrap();
            let b = brute_force(&el, omega, phi, 7);
            // Odd harmonics only: the half-period integral is their Fourier integral.
            for (n, (x, y)) in a.iter().zip(&b).enumerate().step_by(2) {
                let err = (x - y).norm();
                println!("{} n={}: |H|={:.6} err={err:.2e}", el.name, n + 1, x.norm());
                assert!(err < 1e-6, "{} n={}: {x} vs {y} ({err:e})", el.name, n + 1);
            }
        }
    }

    #[test]
    fn rejects_bad_inputs() {
        let el = ResetElement::fore(100.0, 0.3).unwrap();
        assert!(hosidf_with_trigger(&el, 2.0 * PI * 10.0, f64::NAN, 3).is_err());
        assert!(hosidf_with_trigger(&el, -1.0, 0.0, 3).is_err());
    }
}
