//! Nyquist stability test of a unity-feedback loop from frequency-response samples only
//! (measured FRF plant, docs/method.md §1).
//!
//! # Method (argument principle on the Nyquist contour)
//! Nyquist contour: up the imaginary axis, indented to the right of the `m` open-loop poles
//! at `s = 0` by `s = εe^{jθ}`, `θ: −90° → +90°`, closed by the large right semicircle.
//! With `P` open-loop poles in the open right half plane, the number of closed-loop RHP
//! poles is `Z = P + N`, `N` the number of clockwise encirclements of `0` by `1 + L`, i.e.
//! `N = −Δarg(1+L)/2π` along the (clockwise) contour. For a real-rational `L`
//! (`L(−jω) = conj L(jω)`):
//! * the two imaginary half-axes contribute `2·Δφ`, `Δφ` = unwrapped change of
//!   `arg(1 + L(jω))` from `ω = 0⁺` to `ω = ∞`;
//! * the indentation: `L ≈ K/sᵐ` there, so `arg(1+L)` changes by `−m·180°`;
//! * the large semicircle: `1 + L → 1 + L(j∞)`, no change (proper `L`).
//!
//! Hence `Z = P + m/2 − Δφ/π` (Åström & Murray, *Feedback Systems*, 2nd ed., §10.2; the
//! indentation term is the standard one for poles on the imaginary axis). From samples,
//! `Δφ` is the unwrapped phase change between the first and last sample, so the grid must
//! start low enough that `L ≈ K/(jω)ᵐ` (phase within 45° of its asymptote) and end high
//! enough that `|L| ≪ 1` (or `L` has converged to its feedthrough); `Z` is then the
//! nearest integer of the raw value, and the residual is reported. Unwrapping needs a
//! grid dense enough that `arg(1+L)` moves less than 180° between samples; a step larger
//! than [`MAX_PHASE_STEP_DEG`] in `arg(1+L)`, or in `arg L` where `|L| > 0.5`, is refused
//! as ambiguous. This is a necessary check only: no finite sampling can exclude a loop that
//! turns fully between two samples (the caller must supply a grid that resolves the
//! loop's resonances).

use num_complex::Complex64;

use crate::error::{invalid, Error, Result};

/// Largest accepted change of `arg(1+L)` between consecutive samples (degrees).
pub const MAX_PHASE_STEP_DEG: f64 = 120.0;

/// Result of [`nyquist_stable`].
#[derive(Debug, Clone, PartialEq)]
pub struct NyquistReport {
    /// `Z == 0`.
    pub stable: bool,
    /// `Z`: number of closed-loop poles in the closed right half plane (rounded).
    pub closed_loop_rhp_poles: i64,
    /// `N = Z − P`: net clockwise encirclements of −1 by the full Nyquist plot.
    pub encirclements_cw: i64,
    /// `P + m/2 − Δφ/π` before rounding.
    pub z_raw: f64,
    /// `|z_raw − Z|`: large values (> 0.25) mean the grid ends are too close in.
    pub rounding_residual: f64,
    /// `min |1 + L(jω)|` over the samples (the modulus margin; near 0 ⇒ marginal).
    pub min_distance_to_minus_one: f64,
    /// Unwrapped phase change `Δφ` of `1 + L` over the grid (degrees).
    pub phase_change_deg: f64,
    /// Largest phase step between samples (degrees).
    pub max_phase_step_deg: f64,
}

/// Nyquist test for `L(jω)` given at `freqs_rad` (rad/s, strictly increasing, > 0) with
/// values `l_values`; `n_unstable_open` = open-loop poles with `Re s > 0` (`P`),
/// `n_integrators` = open-loop poles at `s = 0` (`m`). Errors: mismatched lengths, fewer
/// than 2 samples, non-finite or non-increasing data, `1 + L = 0` at a sample, a phase
/// step above [`MAX_PHASE_STEP_DEG`], or a rounding residual above 0.25 (grid too short).
pub fn nyquist_stable(
    freqs_rad: &[f64],
    l_values: &[Complex64],
    n_unstable_open: usize,
    n_integrators: usize,
) -> Result<NyquistReport> {
    if freqs_rad.len() != l_values.len() {
        return Err(invalid(
            "nyquist.l_values",
            format!(
                "length {} differs from freqs length {}",
                l_values.len(),
                freqs_rad.len()
            ),
        ));
    }
    if freqs_rad.len() < 2 {
        return Err(invalid("nyquist.freqs", "need at least 2 samples"));
    }
    for (i, w) in freqs_rad.iter().enumerate() {
        if !(w.is_finite() && *w > 0.0) {
            return Err(invalid(
                format!("nyquist.freqs[{i}]"),
                format!("must be finite and > 0 rad/s, got {w}"),
            ));
        }
        if i > 0 && *w <= freqs_rad[i - 1] {
            return Err(invalid(
                format!("nyquist.freqs[{i}]"),
                "frequencies must be strictly increasing",
            ));
        }
    }
    let mut min_dist = f64::INFINITY;
    let mut phase_change = 0.0;
    let mut max_step: f64 = 0.0;
    let mut prev: Option<f64> = None;
    for (i, l) in l_values.iter().enumerate() {
        if !(l.re.is_finite() && l.im.is_finite()) {
            return Err(invalid(
                format!("nyquist.l_values[{i}]"),
                "non-finite value",
            ));
        }
        let g = Complex64::new(1.0, 0.0) + l;
        let dist = g.norm();
        min_dist = min_dist.min(dist);
        if dist == 0.0 {
            return Err(Error::Design(format!(
                "Nyquist: 1 + L = 0 at {} rad/s (closed-loop pole on the imaginary axis)",
                freqs_rad[i]
            )));
        }
        let ph = g.arg();
        if i > 0 && l.norm().max(l_values[i - 1].norm()) > 0.5 {
            // Where |L| is not small the curve can reach −1: L itself must be sampled densely.
            let mut d = l.arg() - l_values[i - 1].arg();
            d -= (d / std::f64::consts::TAU).round() * std::f64::consts::TAU;
            if d.abs().to_degrees() > MAX_PHASE_STEP_DEG {
                return Err(Error::Design(format!(
                    "Nyquist: arg L moves {:.0}° between {} and {} rad/s where |L| > 0.5; grid \
                     too coarse",
                    d.abs().to_degrees(),
                    freqs_rad[i - 1],
                    freqs_rad[i]
                )));
            }
        }
        if let Some(p) = prev {
            let mut d = ph - p;
            d -= (d / std::f64::consts::TAU).round() * std::f64::consts::TAU;
            max_step = max_step.max(d.abs());
            if d.abs().to_degrees() > MAX_PHASE_STEP_DEG {
                return Err(Error::Design(format!(
                    "Nyquist: arg(1+L) moves {:.0}° between {} and {} rad/s; grid too coarse to \
                     unwrap",
                    d.abs().to_degrees(),
                    freqs_rad[i - 1],
                    freqs_rad[i]
                )));
            }
            phase_change += d;
        }
        prev = Some(ph);
    }
    let z_raw =
        n_unstable_open as f64 + n_integrators as f64 / 2.0 - phase_change / std::f64::consts::PI;
    let z = z_raw.round();
    let residual = (z_raw - z).abs();
    if residual > 0.25 {
        return Err(Error::Design(format!(
            "Nyquist: encirclement count {z_raw:.3} is not near an integer; extend the frequency \
             grid (low end: L must follow K/(jω)^m, high end: |L| ≪ 1)"
        )));
    }
    if z < 0.0 {
        return Err(Error::Design(format!(
            "Nyquist: negative closed-loop RHP pole count {z}; check n_unstable_open / \
             n_integrators"
        )));
    }
    let z = z as i64;
    Ok(NyquistReport {
        stable: z == 0,
        closed_loop_rhp_poles: z,
        encirclements_cw: z - n_unstable_open as i64,
        z_raw,
        rounding_residual: residual,
        min_distance_to_minus_one: min_dist,
        phase_change_deg: phase_change.to_degrees(),
        max_phase_step_deg: max_step.to_degrees(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stability::testutil::{conv, polyval, tf};

    fn grid(lo: f64, hi: f64, n: usize) -> Vec<f64> {
        (0..n)
            .map(|i| lo * (hi / lo).powf(i as f64 / (n - 1) as f64))
            .collect()
    }

    /// Evaluates num/den on the grid (the FRF "measurement").
    fn frf(num: &[f64], den: &[f64], w: &[f64]) -> Vec<Complex64> {
        w.iter()
            .map(|&w| {
                let s = Complex64::new(0.0, w);
                polyval(num, s) / polyval(den, s)
            })
            .collect()
    }

    /// Reference verdict: eigenvalues of the closed loop of the rational realisation.
    fn rhp_poles(num: &[f64], den: &[f64]) -> i64 {
        let cl = tf(num, den).unity_feedback().unwrap();
        cl.poles().unwrap().iter().filter(|p| p.re > 0.0).count() as i64
    }

    fn check(num: &[f64], den: &[f64], p_open: usize, m: usize) -> NyquistReport {
        let w = grid(1e-4, 1e4, 4000);
        let r = nyquist_stable(&w, &frf(num, den, &w), p_open, m).unwrap();
        assert_eq!(
            r.closed_loop_rhp_poles,
            rhp_poles(num, den),
            "{num:?}/{den:?}"
        );
        assert_eq!(r.stable, rhp_poles(num, den) == 0);
        r
    }

    #[test]
    fn third_order_type_one_loop_against_closed_loop_poles() {
        // Reference: closed-loop eigenvalues (and Routh: s³ + 3s² + 2s + k is Hurwitz iff
        // 0 < k < 6). L = k/(s(s+1)(s+2)), one integrator.
        let den = conv(&[1.0, 0.0], &conv(&[1.0, 1.0], &[1.0, 2.0]));
        assert!(check(&[3.0], &den, 0, 1).stable);
        let r = check(&[12.0], &den, 0, 1);
        assert!(!r.stable && r.closed_loop_rhp_poles == 2 && r.encirclements_cw == 2);
    }

    #[test]
    fn no_integrator_loop() {
        // Reference: closed-loop eigenvalues; (s+1)³ + k Hurwitz iff k < 8.
        let den = conv(&conv(&[1.0, 1.0], &[1.0, 1.0]), &[1.0, 1.0]);
        assert!(check(&[4.0], &den, 0, 0).stable);
        assert_eq!(check(&[10.0], &den, 0, 0).closed_loop_rhp_poles, 2);
    }

    #[test]
    fn open_loop_unstable_plant() {
        // Reference: closed form. L = k/(s − 1), P = 1: closed-loop pole 1 − k.
        // k = 2 stable (one counter-clockwise encirclement, N = −1), k = 0.5 unstable.
        let r = check(&[2.0], &[1.0, -1.0], 1, 0);
        assert!(r.stable && r.encirclements_cw == -1);
        assert!(!check(&[0.5], &[1.0, -1.0], 1, 0).stable);
    }

    #[test]
    fn double_integrator_with_pi_squared_and_lead() {
        // Reference: closed-loop eigenvalues. L = k (s+1)²(s+2)/(s³ (s+10)(s+20)) — three
        // integrators (PI² on a type-1 plant), conditionally stable: unstable for small k.
        let num = conv(&conv(&[1.0, 1.0], &[1.0, 1.0]), &[1.0, 2.0]);
        let den = conv(&[1.0, 0.0, 0.0, 0.0], &conv(&[1.0, 10.0], &[1.0, 20.0]));
        let mut verdicts = Vec::new();
        for k in [1.0, 30.0, 100.0, 300.0, 3000.0] {
            let nk: Vec<f64> = num.iter().map(|c| c * k).collect();
            verdicts.push(check(&nk, &den, 0, 3).stable);
        }
        // Both verdicts must occur for the test to exercise both branches.
        assert!(
            verdicts.contains(&true) && verdicts.contains(&false),
            "{verdicts:?}"
        );
    }

    #[test]
    fn piezo_linear_design_is_stable_and_triple_gain_is_not() {
        // Reference: closed-loop eigenvalues. docs/method.md §3 robust linear loop
        // KP*·C_PI·C_N·κ·Pe·Pm at κ = 1 and κ̄ = 1.6165 (PM 70°/60° ⇒ stable); ×8 gain
        // pushes the cross-over past the phase cross-over ⇒ unstable.
        let tau = std::f64::consts::TAU;
        let (we, wm, wi, wi2) = (tau * 935.0, tau * 747.0, tau * 300.0, tau * 40.0);
        let (ke, km, xm, xn) = (10.0, 0.4986, 0.0089, 1.0);
        // C_PI = (s+wi)(s+wi2)/s²; C_N·Pm = Km/((s/wm)² + 2ξN s/wm + 1); Pe = Ke/(s/we + 1).
        let num0 = conv(&[1.0, wi], &[1.0, wi2]);
        let den = conv(
            &[1.0, 0.0, 0.0],
            &conv(&[1.0 / we, 1.0], &[1.0 / (wm * wm), 2.0 * xn / wm, 1.0]),
        );
        let _ = xm; // the notch cancels the lightly damped mode exactly (docs/method.md §3)
        let w = grid(1.0, 1e7, 6000);
        for (gain, expect) in [(1.0, true), (1.6165, true), (8.0 * 1.6165, false)] {
            let k = 0.13027 * gain * ke * km;
            let num: Vec<f64> = num0.iter().map(|c| c * k).collect();
            let r = nyquist_stable(&w, &frf(&num, &den, &w), 0, 2).unwrap();
            assert_eq!(r.stable, expect, "gain {gain}: {r:?}");
            assert_eq!(r.closed_loop_rhp_poles, rhp_poles(&num, &den));
        }
    }

    #[test]
    fn bad_inputs_are_errors() {
        let w = [1.0, 2.0];
        let l = [Complex64::new(0.1, 0.0); 2];
        assert!(nyquist_stable(&w, &l[..1], 0, 0).is_err());
        assert!(nyquist_stable(&[2.0, 1.0], &l, 0, 0).is_err());
        assert!(nyquist_stable(&[0.0, 1.0], &l, 0, 0).is_err());
        // coarse grid on a fast-turning loop: refused
        let den = conv(&conv(&[1.0, 1.0], &[1.0, 1.0]), &[1.0, 1.0]);
        let wc = [0.01, 1.5, 100.0];
        assert!(nyquist_stable(&wc, &frf(&[10.0], &den, &wc), 0, 0).is_err());
    }
}
