//! Closed-loop matrices of a reset control loop and the stability of its base-linear system.
//!
//! Loop (docs/method.md §5, §7): `e = r − y → pre (e → v) → reset element (v → w) → post (w → u)
//! → plant (u → y)`, unity negative feedback. The *base-linear* system is the same loop
//! with the reset law removed (the reset element acts as the LTI filter
//! `(A_R, B_R, C_R, D_R)`); Beker, Hollot, Chait & Han (2004), *Fundamental properties of
//! reset control systems*, Automatica 40, Sect. 2. Its stability is condition (i) of
//! every reset-stability theorem used in [`super::h_beta`].

use nalgebra::{DMatrix, DVector, RowDVector};
use num_complex::Complex64;

use crate::error::{invalid, Error, Result};
use crate::lti::statespace::StateSpace;
use crate::reset::ResetElement;

/// Homogeneous closed loop `ẋ = A x + B r`, `y = C x + D r`, together with the input of
/// the reset element `v = C_v x + D_v r`. State order (as built by
/// [`base_linear_closed_loop`]): `[x_pre; x_reset; x_post; x_plant]`.
#[derive(Debug, Clone, PartialEq)]
pub struct ClosedLoop {
    pub a: DMatrix<f64>,
    pub b: DVector<f64>,
    pub c: RowDVector<f64>,
    pub d: f64,
    /// Reset-element input row `C_v` (for `r = 0`, `v = C_v x`).
    pub c_v: RowDVector<f64>,
    pub d_v: f64,
    /// Orders of the four pieces, in state order.
    pub n_pre: usize,
    pub n_reset: usize,
    pub n_post: usize,
    pub n_plant: usize,
}

impl ClosedLoop {
    pub fn order(&self) -> usize {
        self.a.nrows()
    }
    /// Index range of the reset states in the state vector.
    pub fn reset_states(&self) -> std::ops::Range<usize> {
        self.n_pre..self.n_pre + self.n_reset
    }
}

fn closed_loop_of_chain(
    pre: &StateSpace,
    mid: &StateSpace,
    post: &StateSpace,
    plant: &StateSpace,
) -> Result<ClosedLoop> {
    // Open loop e → y, states [x_pre; x_mid; x_post; x_plant] (`series` stacks in order).
    let ol = pre.series(mid).series(post).series(plant);
    let cl = ol.unity_feedback()?;
    // e = (r − C_ol x)/(1 + D_ol); v = C_pre x_pre + D_pre e.
    let den = 1.0 + ol.d;
    let n = ol.order();
    let mut c_pre_ext = RowDVector::zeros(n);
    c_pre_ext.columns_mut(0, pre.order()).copy_from(&pre.c);
    let c_v = c_pre_ext - &ol.c * (pre.d / den);
    Ok(ClosedLoop {
        a: cl.a,
        b: cl.b,
        c: cl.c,
        d: cl.d,
        c_v,
        d_v: pre.d / den,
        n_pre: pre.order(),
        n_reset: mid.order(),
        n_post: post.order(),
        n_plant: plant.order(),
    })
}

/// Closed loop of the base-linear system (reset removed) of `pre → reset → post → plant`
/// under unity negative feedback. Fails if the loop is ill-posed (`1 + D = 0`).
pub fn base_linear_closed_loop(
    pre: &StateSpace,
    reset: &ResetElement,
    post: &StateSpace,
    plant: &StateSpace,
) -> Result<ClosedLoop> {
    closed_loop_of_chain(pre, &reset.base_linear(), post, plant)
}

/// Closed loop of the purely linear loop `pre → post → plant` (no reset element);
/// `n_reset = 0`, and `c_v`/`d_v` give `pre`'s output (the signal a reset element would
/// receive), so the reset trigger of a design can be inspected on its linear counterpart.
pub fn linear_closed_loop(
    pre: &StateSpace,
    post: &StateSpace,
    plant: &StateSpace,
) -> Result<ClosedLoop> {
    closed_loop_of_chain(pre, &StateSpace::gain(1.0), post, plant)
}

/// Pole-based stability verdict of an LTI closed loop.
#[derive(Debug, Clone, PartialEq)]
pub struct BaseLinearReport {
    /// All closed-loop poles (rad/s), eigenvalues of `A_cl`.
    pub poles: Vec<Complex64>,
    /// `max Re λ` (rad/s); `−∞` for a loop without states.
    pub spectral_abscissa: f64,
    /// The pole with the largest real part.
    pub worst_pole: Option<Complex64>,
    /// `true` iff every pole has `Re λ < −tol·(1 + max|λ|)`, `tol = 1e-10`: poles on the
    /// imaginary axis up to rounding count as unstable.
    pub stable: bool,
}

/// Eigenvalue test of `ẋ = A x` (Hurwitz test). Source: Lyapunov's linearisation
/// theorem; the verdict tolerance is stated on [`BaseLinearReport::stable`].
pub fn hurwitz_report(a: &DMatrix<f64>) -> Result<BaseLinearReport> {
    if a.nrows() != a.ncols() {
        return Err(invalid("a", "closed-loop matrix must be square"));
    }
    if !a.iter().all(|x| x.is_finite()) {
        return Err(Error::Numerics(
            "closed-loop matrix has non-finite entries".into(),
        ));
    }
    let poles: Vec<Complex64> = crate::numerics::eigen::eigenvalues(a)?;
    let worst_pole = poles.iter().copied().max_by(|p, q| p.re.total_cmp(&q.re));
    let spectral_abscissa = worst_pole.map_or(f64::NEG_INFINITY, |p| p.re);
    let scale = 1.0 + poles.iter().map(|p| p.norm()).fold(0.0, f64::max);
    let stable = spectral_abscissa < -1e-10 * scale;
    Ok(BaseLinearReport {
        poles,
        spectral_abscissa,
        worst_pole,
        stable,
    })
}

/// Stability of the base-linear system of `pre → reset → post → plant` (condition (i) of
/// Beker et al. 2004, Thm 1).
pub fn base_linear_stability(
    pre: &StateSpace,
    reset: &ResetElement,
    post: &StateSpace,
    plant: &StateSpace,
) -> Result<BaseLinearReport> {
    hurwitz_report(&base_linear_closed_loop(pre, reset, post, plant)?.a)
}

/// Stability of the linear loop `pre → post → plant` (no reset element).
pub fn linear_stability(
    pre: &StateSpace,
    post: &StateSpace,
    plant: &StateSpace,
) -> Result<BaseLinearReport> {
    hurwitz_report(&linear_closed_loop(pre, post, plant)?.a)
}

/// The closed loop in reset form (r = 0): `ẋ = A x` while the trigger `t = C_v x ≠ 0`,
/// `x⁺ = A_ρ̄ x` when `t = 0`, with `x = [x_nr; x_r]`, `x_nr = [x_pre; x_post; x_plant]`
/// (followed by the states of a trigger filter, if any), `x_r` the reset element's states
/// and `A_ρ̄ = diag(I, A_ρ)` (Beker et al. 2004 eq. (4)). Without a trigger filter the
/// trigger is the reset element's own input `v` (docs/method.md §5); with a shaping filter
/// `C_s` it is `t = C_s·v` ([`reset_form_triggered`]), and the field name `c_v` is then
/// the trigger row.
#[derive(Debug, Clone, PartialEq)]
pub struct ResetForm {
    pub a: DMatrix<f64>,
    /// The trigger row: `t = c_v·x` (`v` itself without a trigger filter).
    pub c_v: RowDVector<f64>,
    pub a_rho_bar: DMatrix<f64>,
    /// Number of non-reset states `n_nr` (the first `n_nr` entries of `x`).
    pub n_nr: usize,
    /// Number of reset states `n_r` (the last `n_r` entries).
    pub n_r: usize,
    /// `perm[k]` = index in the [`ClosedLoop`] state order of reset-form state `k`; the
    /// states of a trigger filter, which the [`ClosedLoop`] does not have, are numbered
    /// after its states (`n_cl + i`).
    pub perm: Vec<usize>,
}

/// Builds the [`ResetForm`] of `pre → reset → post → plant`.
pub fn reset_form(
    pre: &StateSpace,
    reset: &ResetElement,
    post: &StateSpace,
    plant: &StateSpace,
) -> Result<ResetForm> {
    reset_form_triggered(pre, reset, None, post, plant)
}

/// The [`ResetForm`] of `pre → reset → post → plant` when the element resets on the
/// zero crossings of `t = C_s·v` (`trigger` = `C_s`, a shaping filter in the reset-trigger
/// path) instead of `v`.
///
/// The filter does not act on the loop, only on the reset instants, so its states join
/// the non-reset states with the flow `ẋ_s = A_s x_s + B_s v`, `v = C_v x` (r = 0):
///
/// ```text
///   A_aug = [[A, 0], [B_s C_v, A_s]],   t = [D_s C_v, C_s] x_aug,   A_ρ̄ = diag(I, A_ρ).
/// ```
///
/// The reset surface is `{x_aug : t = 0}`, so every certificate stated for a zero-crossing
/// reset system on its reset surface (Beker et al. 2004, Thm 1; Baños & Barreiro 2012,
/// Ch. 3) applies unchanged to this augmented system ([`super::h_beta`]). Its poles are
/// those of the base-linear loop and of `C_s`, so `C_s` must be stable.
pub fn reset_form_triggered(
    pre: &StateSpace,
    reset: &ResetElement,
    trigger: Option<&StateSpace>,
    post: &StateSpace,
    plant: &StateSpace,
) -> Result<ResetForm> {
    let cl = base_linear_closed_loop(pre, reset, post, plant)?;
    let n_cl = cl.order();
    let n_s = trigger.map_or(0, |t| t.order());
    let n = n_cl + n_s;
    // The augmented flow and trigger row in ClosedLoop order followed by the filter.
    let mut a_aug = DMatrix::zeros(n, n);
    a_aug.view_mut((0, 0), (n_cl, n_cl)).copy_from(&cl.a);
    let mut c_t = RowDVector::zeros(n);
    match trigger {
        None => c_t.columns_mut(0, n_cl).copy_from(&cl.c_v),
        Some(s) => {
            a_aug
                .view_mut((n_cl, 0), (n_s, n_cl))
                .copy_from(&(&s.b * &cl.c_v));
            a_aug.view_mut((n_cl, n_cl), (n_s, n_s)).copy_from(&s.a);
            c_t.columns_mut(0, n_cl).copy_from(&(&cl.c_v * s.d));
            c_t.columns_mut(n_cl, n_s).copy_from(&s.c);
        }
    }
    let rs = cl.reset_states();
    let mut perm: Vec<usize> = (0..n).filter(|i| !rs.contains(i)).collect();
    perm.extend(rs.clone());
    let a = DMatrix::from_fn(n, n, |i, j| a_aug[(perm[i], perm[j])]);
    let c_v = RowDVector::from_fn(n, |_, j| c_t[perm[j]]);
    let n_r = cl.n_reset;
    let n_nr = n - n_r;
    let mut a_rho_bar = DMatrix::identity(n, n);
    a_rho_bar
        .view_mut((n_nr, n_nr), (n_r, n_r))
        .copy_from(reset.a_rho());
    Ok(ResetForm {
        a,
        c_v,
        a_rho_bar,
        n_nr,
        n_r,
        perm,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stability::testutil::{clegg, fore, tf};

    #[test]
    fn clegg_first_order_plant_closed_loop_poles() {
        // Reference: closed form. Clegg 1/s with k/(s+1): char. polynomial s² + s + k.
        let k = 4.0;
        let rep = base_linear_stability(
            &StateSpace::gain(1.0),
            &clegg(),
            &StateSpace::gain(1.0),
            &tf(&[k], &[1.0, 1.0]),
        )
        .unwrap();
        // roots −1/2 ± j√(k − 1/4)
        let im = (k - 0.25f64).sqrt();
        assert!(rep.stable);
        assert_eq!(rep.poles.len(), 2);
        for p in &rep.poles {
            assert!((p.re + 0.5).abs() < 1e-12 && (p.im.abs() - im).abs() < 1e-12);
        }
        assert!((rep.spectral_abscissa + 0.5).abs() < 1e-12);
    }

    #[test]
    fn base_linear_routh_boundary_third_order() {
        // Reference: Routh–Hurwitz. FORE ωr/(s+ωr) with k/(s+1)²: s³ + (2+ωr)s² +
        // (1+2ωr)s + ωr(1+k) is Hurwitz iff k < (2+ωr)(1+2ωr)/ωr − 1 (= 24.2 for ωr = 10).
        let w = 10.0;
        let plant = |k: f64| tf(&[k], &[1.0, 2.0, 1.0]);
        let g = StateSpace::gain(1.0);
        for (k, expect) in [(24.0, true), (24.4, false), (1.0, true)] {
            let rep = base_linear_stability(&g, &fore(w, 0.3), &g, &plant(k)).unwrap();
            assert_eq!(rep.stable, expect, "k = {k}");
        }
    }

    #[test]
    fn reset_form_orders_reset_states_last_and_jump_matrix() {
        // Reference: definition. Pre = 2 (static), FORE with γ = 0.3, post = 1/(s+3),
        // plant 1/(s+1): x_nr = [x_post, x_plant], x_r = FORE state; A_ρ̄ = diag(1, 1, 0.3);
        // v = 2·e = −2·y = −2·x_plant.
        let f = reset_form(
            &StateSpace::gain(2.0),
            &fore(5.0, 0.3),
            &tf(&[1.0], &[1.0, 3.0]),
            &tf(&[1.0], &[1.0, 1.0]),
        )
        .unwrap();
        assert_eq!((f.n_nr, f.n_r), (2, 1));
        assert_eq!(f.perm, vec![1, 2, 0]);
        let expect = DMatrix::from_diagonal(&DVector::from_vec(vec![1.0, 1.0, 0.3]));
        assert_eq!(f.a_rho_bar, expect);
        assert!((f.c_v[1] + 2.0).abs() < 1e-15 && f.c_v[0] == 0.0 && f.c_v[2] == 0.0);
        // FORE row: ẋ_r = −5 x_r + 5 v = −5 x_r − 10 x_plant.
        assert!((f.a[(2, 2)] + 5.0).abs() < 1e-14 && (f.a[(2, 1)] + 10.0).abs() < 1e-14);
        // Base-linear poles (reference: product of the three-block characteristic
        // polynomial (s+5)(s+3)(s+1) + 2·5 evaluated at the computed poles is zero).
        for p in hurwitz_report(&f.a).unwrap().poles {
            let v = (p + 5.0) * (p + 3.0) * (p + 1.0) + 10.0;
            assert!(v.norm() < 1e-9);
        }
    }
}
