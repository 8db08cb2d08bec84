//! The HOSIDF of Saikumar, Heinen, HosseinNia 2021 (Thm 3.1, docs/method.md §5) against an
//! independent time-domain computation: the reset element is driven by `e(t) = sin(ωt)`,
//! integrated with classical RK4 (4000 steps per half period) between the exactly known
//! zero crossings `t = kπ/ω`, reset by `x⁺ = A_ρ x` at each crossing, run until the state
//! at the start of a period changes by less than 1e-13 (relative), and the Fourier
//! coefficients of the last period are taken by Simpson's rule on each half period (the
//! output jumps at the resets, so each half is integrated on its own).
//!
//! Convention checked: `u(t) = Σ |Hn| sin(nωt + ∠Hn)`, i.e. `Hn = bₙ + j·aₙ` with
//! `bₙ = (2/T)∫u sin(nωt)dt`, `aₙ = (2/T)∫u cos(nωt)dt`.

use std::f64::consts::PI;

use nalgebra::{DMatrix, DVector, RowDVector};
use num_complex::Complex64;
use resetshape::reset::ResetElement;

/// Steps per half period (even, for Simpson).
const STEPS: usize = 4000;

/// `ẋ = A_R x + B_R sin(ωt)` into `dx`.
fn rhs(el: &ResetElement, w: f64, t: f64, x: &[f64], dx: &mut [f64]) {
    let e = (w * t).sin();
    for (i, d) in dx.iter_mut().enumerate() {
        *d = el.b_r()[i] * e + (0..x.len()).map(|j| el.a_r()[(i, j)] * x[j]).sum::<f64>();
    }
}

/// One RK4 step of length `h` from time `t`.
#[allow(clippy::needless_range_loop)] // five index-parallel stage vectors
fn rk4_step(el: &ResetElement, w: f64, t: f64, h: f64, x: &mut [f64]) {
    let n = x.len();
    let (mut k1, mut k2, mut k3, mut k4, mut tmp) = (
        vec![0.0; n],
        vec![0.0; n],
        vec![0.0; n],
        vec![0.0; n],
        vec![0.0; n],
    );
    rhs(el, w, t, x, &mut k1);
    for i in 0..n {
        tmp[i] = x[i] + 0.5 * h * k1[i];
    }
    rhs(el, w, t + 0.5 * h, &tmp, &mut k2);
    for i in 0..n {
        tmp[i] = x[i] + 0.5 * h * k2[i];
    }
    rhs(el, w, t + 0.5 * h, &tmp, &mut k3);
    for i in 0..n {
        tmp[i] = x[i] + h * k3[i];
    }
    rhs(el, w, t + h, &tmp, &mut k4);
    for i in 0..n {
        x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
}

fn output(el: &ResetElement, w: f64, t: f64, x: &[f64]) -> f64 {
    (0..x.len()).map(|i| el.c_r()[i] * x[i]).sum::<f64>() + el.d_r() * (w * t).sin()
}

fn reset(el: &ResetElement, x: &mut [f64]) {
    let v = DVector::from_column_slice(x);
    x.copy_from_slice((el.a_rho() * v).as_slice());
}

/// Harmonics H1..H_{n_max} of the simulated periodic steady state at `w` (rad/s).
fn simulated_harmonics(el: &ResetElement, w: f64, n_max: usize) -> Vec<Complex64> {
    let n = el.order();
    let h = PI / w / STEPS as f64;
    let mut x = vec![0.0; n];
    // Run whole periods from t = 0 (the input phase repeats) until periodic.
    let mut converged = false;
    for _period in 0..2000 {
        let start = x.clone();
        for half in 0..2 {
            let t0 = half as f64 * PI / w;
            for k in 0..STEPS {
                rk4_step(el, w, t0 + k as f64 * h, h, &mut x);
            }
            reset(el, &mut x);
        }
        let scale = x
            .iter()
            .chain(start.iter())
            .fold(1e-300, |m: f64, v| m.max(v.abs()));
        let change = x
            .iter()
            .zip(&start)
            .fold(0.0, |m: f64, (a, b)| m.max((a - b).abs()));
        if change < 1e-13 * scale {
            converged = true;
            break;
        }
    }
    assert!(
        converged,
        "{}: no periodic steady state reached at ω = {w}",
        el.name()
    );
    // Record one period: Simpson on each half period with the one-sided end values.
    let mut coef = vec![Complex64::new(0.0, 0.0); n_max];
    for half in 0..2 {
        let t0 = half as f64 * PI / w;
        let mut ys = Vec::with_capacity(STEPS + 1);
        ys.push(output(el, w, t0, &x));
        for k in 0..STEPS {
            rk4_step(el, w, t0 + k as f64 * h, h, &mut x);
            ys.push(output(el, w, t0 + (k + 1) as f64 * h, &x));
        }
        reset(el, &mut x);
        for (m, c) in coef.iter_mut().enumerate() {
            let nn = (m + 1) as f64;
            let (mut sb, mut sa) = (0.0, 0.0);
            for (k, y) in ys.iter().enumerate() {
                let wgt = if k == 0 || k == STEPS {
                    1.0
                } else if k % 2 == 1 {
                    4.0
                } else {
                    2.0
                };
                let t = t0 + k as f64 * h;
                sb += wgt * y * (nn * w * t).sin();
                sa += wgt * y * (nn * w * t).cos();
            }
            // (2/T)·(h/3)·Σ, T = 2π/ω
            let f = 2.0 / (2.0 * PI / w) * h / 3.0;
            *c += Complex64::new(f * sb, f * sa);
        }
    }
    coef
}

fn elements() -> Vec<(ResetElement, Vec<f64>)> {
    let wr = |fr: f64| 2.0 * PI * fr;
    let three = ResetElement::new(
        "3-state, non-diagonal A_ρ",
        DMatrix::from_row_slice(
            3,
            3,
            &[-50.0, 20.0, 0.0, -30.0, -10.0, 5.0, 1.0, 0.0, -200.0],
        ),
        DVector::from_column_slice(&[1.0, -2.0, 30.0]),
        RowDVector::from_row_slice(&[0.5, 1.0, -0.1]),
        0.7,
        DMatrix::from_row_slice(3, 3, &[0.2, 0.1, 0.0, -0.1, 0.5, 0.0, 0.0, 0.3, 0.8]),
    )
    .unwrap();
    vec![
        (
            ResetElement::fore(324.0, 0.3).unwrap(),
            vec![0.3 * wr(324.0), wr(324.0), 5.0 * wr(324.0)],
        ),
        (
            ResetElement::gfore(50.0, -0.5).unwrap(),
            vec![0.3 * wr(50.0), wr(50.0), 5.0 * wr(50.0)],
        ),
        (
            ResetElement::sore(200.0, 0.7, 0.3).unwrap(),
            vec![0.3 * wr(200.0), wr(200.0), 5.0 * wr(200.0)],
        ),
        (ResetElement::clegg(), vec![wr(10.0), wr(324.0), wr(1000.0)]),
        (
            ResetElement::pci(1.0, wr(50.0), 0.5).unwrap(),
            vec![0.3 * wr(50.0), wr(50.0), 5.0 * wr(50.0)],
        ),
        (three, vec![5.0, 30.0, 300.0]),
    ]
}

#[test]
fn hosidf_matches_simulated_steady_state_harmonics() {
    // Reference: RK4 + Simpson time-domain computation described in the module doc.
    // Required agreement 1 %; asserted 1e-6 (relative, complex, so phase included).
    let mut worst = 0.0f64;
    let mut worst_phase_deg = 0.0f64;
    for (el, omegas) in elements() {
        for &w in &omegas {
            let sim = simulated_harmonics(&el, w, 5);
            let hos = el.harmonics(w, 5).unwrap();
            for n in [1usize, 3, 5] {
                let (s, h) = (sim[n - 1], hos[n - 1]);
                let rel = (s - h).norm() / h.norm();
                eprintln!(
                    "{:28} f = {:9.3} Hz  n = {n}  |Hn| = {:.6e}  rel.err = {rel:.2e}",
                    el.name(),
                    w / (2.0 * PI),
                    h.norm()
                );
                assert!(
                    rel < 1e-6,
                    "{} ω {w} n {n}: simulated {s} vs HOSIDF {h}",
                    el.name()
                );
                worst = worst.max(rel);
                if n == 1 {
                    let dphi = (s / h).arg().to_degrees().abs();
                    worst_phase_deg = worst_phase_deg.max(dphi);
                }
            }
            // Even harmonics of the simulated output vanish (half-wave antisymmetry).
            for n in [2usize, 4] {
                assert!(
                    sim[n - 1].norm() < 1e-8 * sim[0].norm(),
                    "{} n {n}",
                    el.name()
                );
            }
        }
    }
    eprintln!("worst relative error {worst:.2e}, worst H1 phase error {worst_phase_deg:.2e} deg");
}
