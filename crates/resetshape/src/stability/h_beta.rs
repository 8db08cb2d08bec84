//! Lyapunov–LMI stability certificates for zero-crossing reset control systems.
//!
//! # The system
//! The closed loop in reset form ([`super::base_linear::ResetForm`], `r = 0`):
//! `ẋ = A x` while the reset element's input `v = C_v x ≠ 0`, `x⁺ = A_ρ̄ x` when `v = 0`,
//! `x = [x_nr; x_r]`, `A_ρ̄ = diag(I, A_ρ)`.
//!
//! # The condition solved (reset-surface LMI)
//! Baños & Barreiro, *Reset Control Systems*, Springer 2012, Ch. 3 (quadratic Lyapunov
//! function `V = xᵀPx` decreasing along the flow and not increasing across resets, which
//! only happen on the reset surface `{x : C_v x = 0}`); also Guo, Wang & Xie (2009),
//! *Frequency-domain and LMI-based stability conditions for reset systems*, Automatica 45.
//! The reset system is globally asymptotically stable (for well-posed, non-Zeno
//! solutions) if ∃ `P = Pᵀ`:
//!
//! ```text
//!   P ≻ 0,   AᵀP + PA ≺ 0,   Θᵀ(A_ρ̄ᵀ P A_ρ̄ − P)Θ ⪯ 0,   Θ: orthonormal basis of ker C_v.
//! ```
//!
//! # The H_β condition (Beker, Hollot, Chait & Han 2004, Automatica 40, Thm. 1)
//! Base linear stable, and ∃ `β ∈ R^{n_r}`, `P_ρ = P_ρᵀ ≻ 0` such that
//! `H_β(s) = C_0 (sI − A)⁻¹ B_0` is strictly positive real, with `B_0 = [0; I_{n_r}]`,
//! `C_0 = [β C_{v,nr}, P_ρ]`, and `A_ρᵀ P_ρ A_ρ − P_ρ ⪯ 0`. (Beker writes
//! `C_0 = [β C_p, 0, P_ρ]` with `e = −C_p x_p`; here the trigger row is the reset
//! element's input `C_v = [C_{v,nr}, 0]`, so `β_here = −β_Beker` when `v = e`.) By the
//! Kalman–Yakubovich–Popov lemma, SPR of `H_β` ⇔ ∃ `P ≻ 0`: `AᵀP + PA ≺ 0`,
//! `P B_0 = C_0ᵀ`, i.e. `P = [[P_11, (β C_{v,nr})ᵀ], [β C_{v,nr}, P_ρ]]`. That is the
//! reset-surface LMI above restricted to this block structure: with `P_21 = β C_{v,nr}`
//! the jump term on `ker C_v` is exactly `x_rᵀ(A_ρᵀP_ρA_ρ − P_ρ)x_r`. When `A_ρ − I` is
//! invertible (every reset state is actually reset) the structure is also *necessary*
//! for the jump condition, so both forms are equivalent; otherwise the structured form
//! is a (conservative) special case.
//!
//! [`HBetaMethod::Structured`] solves the KYP form (exact block structure in the decision
//! variables, so its certificate verifies exactly); [`HBetaMethod::ResetSurface`] solves the
//! general form (needed when `C_v` depends on the reset states, i.e. direct feedthrough
//! from the reset element to its own input). `Auto` picks Structured when applicable.
//!
//! # Numerics
//! Both are solved as one SDP with Clarabel's PSD cone: maximise `t` subject to
//! `P − tI ⪰ 0`, `−(ÂᵀP + PÂ) − tI ⪰ 0`, the jump LMI `⪰ 0` (not strict) and
//! `trace P = n` (normalisation; the LMIs are homogeneous in `P`). The problem is always
//! feasible; the LMI system is feasible iff `t* > 0`. Before solving, time is scaled by a
//! power of two `ω_s` (default: near the geometric mean of the extreme pole magnitudes of
//! `A`; `Â = A/ω_s`, the LMIs are invariant to positive scaling of `A`) and the states by
//! a power-of-two diagonal balancing `D` (Osborne/Parlett–Reinsch; `Â = D⁻¹(A/ω_s)D`,
//! `P = D⁻¹ P̂ D⁻¹`). Powers of two make both transformations exact in floating point, so
//! the independent verification (nalgebra symmetric eigenvalues of the three LMI
//! expressions, computed from `P̂` and `Â`) holds for the original system as given. This
//! matters: for the paper's piezo loop `P` spans ~23 decades in the original coordinates,
//! and without balancing Clarabel stops with `NumericalError`.
//!
//! `feasible = false` means *not certified*: either `t* ≤ 0` (the LMI is infeasible to
//! solver accuracy), the base linear loop is unstable, or the solver failed
//! (`solver_status` says which). Neither LMI is necessary for stability.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use nalgebra::{DMatrix, DVector, RowDVector};
use num_complex::Complex64;

use crate::error::{invalid, positive, Error, Result};
use crate::lti::statespace::StateSpace;
use crate::reset::ResetElement;

#[cfg(test)]
use super::base_linear::reset_form;
use super::base_linear::{hurwitz_report, reset_form_triggered, ResetForm};

// Clarabel's `sdp` feature calls Fortran-interface BLAS/LAPACK (dsyevr, dpotrf, dgemm, …);
// the workspace crate `resetshape-lapack` defines those symbols in pure Rust (see its
// documentation), so no system library is linked. `lib.rs` references it so it is linked.

/// Which LMI is solved (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HBetaMethod {
    /// Structured when `C_v` has no reset-state component, else ResetSurface.
    Auto,
    /// KYP form of the H_β condition (Beker et al. 2004): `P_21 = β C_{v,nr}`.
    Structured,
    /// General reset-surface LMI (Baños & Barreiro 2012).
    ResetSurface,
}

/// Options of [`h_beta`].
#[derive(Debug, Clone, PartialEq)]
pub struct HBetaOptions {
    pub method: HBetaMethod,
    /// Time scale `ω_s` (rad/s) used before solving, rounded to the nearest power of two;
    /// `None`: the geometric mean of the smallest and largest non-zero closed-loop pole
    /// magnitudes (balances slow and fast modes in the strict margins).
    pub omega_scale: Option<f64>,
    /// Diagonal state balancing before solving.
    pub balance: bool,
    /// A certificate counts only if both strict margins (normalised, see
    /// [`HBetaReport::min_eig_margin`]) exceed this. Default `1e-7`.
    pub margin_threshold: f64,
    /// Allowed `λ_max` of the (non-strict) jump LMI, relative to `‖P̂‖₂`. Default `1e-9`.
    pub jump_tolerance: f64,
}

impl Default for HBetaOptions {
    fn default() -> Self {
        Self {
            method: HBetaMethod::Auto,
            omega_scale: None,
            balance: true,
            margin_threshold: 1e-7,
            jump_tolerance: 1e-9,
        }
    }
}

/// Outcome of an H_β / reset-surface LMI test.
#[derive(Debug, Clone, PartialEq)]
pub struct HBetaReport {
    /// `true` only when the base linear system is stable, the solver finished, and the
    /// returned `P` passed the independent eigenvalue verification.
    pub feasible: bool,
    /// Clarabel's termination status, or why the solver was not run / the certificate
    /// was rejected.
    pub solver_status: String,
    /// Method actually used.
    pub method: HBetaMethod,
    pub base_linear_stable: bool,
    /// Lyapunov matrix in the reset-form coordinates `x = [x_nr; x_r]`, original units.
    pub p: Option<DMatrix<f64>>,
    /// `β` (Structured method only): `P_21 = β C_{v,nr}`.
    pub beta: Option<DVector<f64>>,
    /// `P_ρ = P_22` block (reset states).
    pub p_rho: Option<DMatrix<f64>>,
    /// `min(λ_min(P̂), −λ_max(ÂᵀP̂ + P̂Â))` in the scaled coordinates with `trace P̂ = n`
    /// (dimensionless); positive with a margin ⇔ certificate. `NaN` if not solved.
    pub min_eig_margin: f64,
    /// `λ_max(Θ̂ᵀ(Â_ρ̄ᵀP̂Â_ρ̄ − P̂)Θ̂)` in the scaled coordinates (≤ 0 required).
    pub jump_max_eig: f64,
    /// The power-of-two time scale used (rad/s).
    pub omega_scale: f64,
    /// Power-of-two state scaling `d` (`x = D z`, `D = diag(d)`): the scaled system is
    /// `Â = D⁻¹(A/ω_s)D`, `P̂ = D P D`. Empty if not solved.
    pub state_scaling: DVector<f64>,
}

/// H_β / reset-surface stability test of the reset loop `pre → reset → post → plant`
/// (unity negative feedback, reset when the reset element's input crosses zero).
pub fn h_beta(
    pre: &StateSpace,
    reset: &ResetElement,
    post: &StateSpace,
    plant: &StateSpace,
    opts: &HBetaOptions,
) -> Result<HBetaReport> {
    h_beta_triggered(pre, reset, None, post, plant, opts)
}

/// [`h_beta`] for an element that resets when `trigger·v` crosses zero (a shaping filter
/// `C_s` in the reset-trigger path; `None`: on `v`). The filter's states are non-reset
/// states of the augmented loop ([`reset_form_triggered`]); `H_β`, the KYP form and the
/// reset-surface LMI are those of the module documentation with the trigger row in place
/// of `C_v`.
pub fn h_beta_triggered(
    pre: &StateSpace,
    reset: &ResetElement,
    trigger: Option<&StateSpace>,
    post: &StateSpace,
    plant: &StateSpace,
    opts: &HBetaOptions,
) -> Result<HBetaReport> {
    let form = reset_form_triggered(pre, reset, trigger, post, plant)?;
    reset_form_lmi(&form, opts)
}

fn pow2_round(x: f64) -> f64 {
    2f64.powi(x.log2().round() as i32)
}

/// Orthonormal basis of `ker c` (Householder reflector); `I` when `c = 0`.
fn kernel_basis(c: &RowDVector<f64>) -> DMatrix<f64> {
    let n = c.len();
    let norm = c.norm();
    if norm == 0.0 {
        return DMatrix::identity(n, n);
    }
    let u: DVector<f64> = c.transpose() / norm;
    let k = u.iamax();
    let mut w = u.clone();
    w[k] += u[k].signum();
    let h = DMatrix::identity(n, n) - &w * w.transpose() * (2.0 / w.norm_squared());
    let cols: Vec<usize> = (0..n).filter(|&j| j != k).collect();
    DMatrix::from_fn(n, n - 1, |i, j| h[(i, cols[j])])
}

/// Symmetric-matrix `svec` in Clarabel's PSD-triangle order (upper triangle by columns,
/// off-diagonals × √2).
fn svec(m: &DMatrix<f64>) -> Vec<f64> {
    let k = m.nrows();
    let mut v = Vec::with_capacity(k * (k + 1) / 2);
    for col in 0..k {
        for row in 0..=col {
            let x = 0.5 * (m[(row, col)] + m[(col, row)]);
            v.push(if row == col {
                x
            } else {
                x * std::f64::consts::SQRT_2
            });
        }
    }
    v
}

fn sym_eig_extremes(m: &DMatrix<f64>) -> (f64, f64) {
    if m.nrows() == 0 {
        return (f64::INFINITY, f64::NEG_INFINITY);
    }
    let s = 0.5 * (m + m.transpose());
    let e = s.symmetric_eigenvalues();
    (e.min(), e.max())
}

/// One LMI block `F0 + Σ x_k F_k ⪰ 0` (the `t` coefficient is `ft`).
struct Lmi {
    f0: DMatrix<f64>,
    fk: Vec<DMatrix<f64>>,
    ft: DMatrix<f64>,
}

/// `H_β(jω) = C_0 (jωI − A)⁻¹ B_0` (n_r × n_r) of Beker et al. (2004), with
/// `C_0 = [β C_{v,nr}, P_ρ]`, `B_0 = [0; I]`, for the reset form `form` at `omega` (rad/s).
/// A Structured certificate makes `H_β` strictly positive real (KYP lemma), which can be
/// checked on a frequency grid: `H_β(jω) + H_β(jω)ᴴ ≻ 0`. Returns `None` if `jω` is a pole.
pub fn h_beta_response(
    form: &ResetForm,
    beta: &DVector<f64>,
    p_rho: &DMatrix<f64>,
    omega: f64,
) -> Result<Option<DMatrix<Complex64>>> {
    let (n, n_nr, n_r) = (form.a.nrows(), form.n_nr, form.n_r);
    if beta.len() != n_r || p_rho.nrows() != n_r || p_rho.ncols() != n_r {
        return Err(invalid(
            "h_beta.beta",
            format!("β must have {n_r} entries and P_ρ be {n_r}x{n_r}"),
        ));
    }
    let mut c0 = DMatrix::<f64>::zeros(n_r, n);
    for q in 0..n_r {
        for j in 0..n_nr {
            c0[(q, j)] = beta[q] * form.c_v[j];
        }
    }
    c0.view_mut((0, n_nr), (n_r, n_r)).copy_from(p_rho);
    let m = DMatrix::<Complex64>::from_fn(n, n, |i, j| {
        let diag = if i == j {
            Complex64::new(0.0, omega)
        } else {
            Complex64::new(0.0, 0.0)
        };
        diag - form.a[(i, j)]
    });
    let b0 = DMatrix::<Complex64>::from_fn(n, n_r, |i, j| {
        Complex64::new(if i == n_nr + j { 1.0 } else { 0.0 }, 0.0)
    });
    let Some(x) = m.lu().solve(&b0) else {
        return Ok(None);
    };
    Ok(Some(c0.map(|v| Complex64::new(v, 0.0)) * x))
}

/// Solves the LMI of the module documentation for a closed loop in reset form.
pub fn reset_form_lmi(form: &ResetForm, opts: &HBetaOptions) -> Result<HBetaReport> {
    positive("h_beta.margin_threshold", opts.margin_threshold)?;
    positive("h_beta.jump_tolerance", opts.jump_tolerance)?;
    let n = form.a.nrows();
    let (n_nr, n_r) = (form.n_nr, form.n_r);
    let base = hurwitz_report(&form.a)?;
    let c_v_r_zero = form.c_v.columns(n_nr, n_r).iter().all(|&x| x == 0.0)
        || form.c_v.columns(n_nr, n_r).norm() <= 1e-14 * form.c_v.norm();
    let method =
        match opts.method {
            HBetaMethod::Auto if c_v_r_zero => HBetaMethod::Structured,
            HBetaMethod::Auto => HBetaMethod::ResetSurface,
            HBetaMethod::Structured if !c_v_r_zero => return Err(invalid(
                "h_beta.method",
                "Structured (KYP) form needs a reset trigger that does not depend on the reset \
                 states (no feedthrough from the reset element to its own input); use \
                 ResetSurface",
            )),
            m => m,
        };
    let omega_scale = match opts.omega_scale {
        Some(w) => pow2_round(positive("h_beta.omega_scale", w)?),
        None => {
            let mags: Vec<f64> = base
                .poles
                .iter()
                .map(|p| p.norm())
                .filter(|m| *m > 0.0 && m.is_finite())
                .collect();
            let hi = mags.iter().copied().fold(0.0, f64::max);
            let lo = mags.iter().copied().fold(f64::INFINITY, f64::min);
            if hi > 0.0 {
                pow2_round((hi * lo).sqrt())
            } else {
                1.0
            }
        }
    };
    let mut report = HBetaReport {
        feasible: false,
        solver_status: String::new(),
        method,
        base_linear_stable: base.stable,
        p: None,
        beta: None,
        p_rho: None,
        min_eig_margin: f64::NAN,
        jump_max_eig: f64::NAN,
        omega_scale,
        state_scaling: DVector::zeros(0),
    };
    if !base.stable {
        report.solver_status = format!(
            "not solved: base-linear system unstable (spectral abscissa {:.4e} rad/s)",
            base.spectral_abscissa
        );
        return Ok(report);
    }
    if n == 0 {
        report.feasible = true;
        report.solver_status = "trivial: no states".into();
        return Ok(report);
    }

    // Scaled, balanced coordinates (exact: powers of two).
    let a1 = &form.a / omega_scale;
    let d = if opts.balance {
        crate::lti::statespace::balance(&a1)
    } else {
        DVector::from_element(n, 1.0)
    };
    report.state_scaling = d.clone();
    let dinv = d.map(|x| 1.0 / x);
    let dm = DMatrix::from_diagonal(&d);
    let dinvm = DMatrix::from_diagonal(&dinv);
    let ah = &dinvm * &a1 * &dm;
    let arh = &dinvm * &form.a_rho_bar * &dm;
    let cvh = &form.c_v * &dm;

    // Decision-variable basis G_k.
    let mut basis: Vec<DMatrix<f64>> = Vec::new();
    let mut beta_index: Vec<Option<usize>> = vec![None; n_r];
    let sym_e = |i: usize, j: usize| {
        let mut g = DMatrix::zeros(n, n);
        g[(i, j)] = 1.0;
        g[(j, i)] = 1.0;
        g
    };
    match method {
        HBetaMethod::Structured => {
            for j in 0..n_nr {
                for i in 0..=j {
                    basis.push(sym_e(i, j));
                }
            }
            for j in n_nr..n {
                for i in n_nr..=j {
                    basis.push(sym_e(i, j));
                }
            }
            let cnr = cvh.columns(0, n_nr).into_owned();
            if cnr.norm() > 0.0 {
                for (q, slot) in beta_index.iter_mut().enumerate() {
                    let mut g = DMatrix::zeros(n, n);
                    for j in 0..n_nr {
                        g[(n_nr + q, j)] = cnr[j];
                        g[(j, n_nr + q)] = cnr[j];
                    }
                    *slot = Some(basis.len());
                    basis.push(g);
                }
            }
        }
        _ => {
            for j in 0..n {
                for i in 0..=j {
                    basis.push(sym_e(i, j));
                }
            }
        }
    }
    let nx = basis.len();
    let eye = DMatrix::<f64>::identity(n, n);
    let mut lmis = vec![
        Lmi {
            f0: DMatrix::zeros(n, n),
            fk: basis.clone(),
            ft: -&eye,
        },
        Lmi {
            f0: DMatrix::zeros(n, n),
            fk: basis
                .iter()
                .map(|g| -(ah.transpose() * g + g * &ah))
                .collect(),
            ft: -&eye,
        },
    ];
    let theta = kernel_basis(&cvh);
    if n_r > 0 {
        match method {
            HBetaMethod::Structured => {
                let ar = arh.view((n_nr, n_nr), (n_r, n_r)).into_owned();
                lmis.push(Lmi {
                    f0: DMatrix::zeros(n_r, n_r),
                    fk: basis
                        .iter()
                        .map(|g| {
                            let g22 = g.view((n_nr, n_nr), (n_r, n_r)).into_owned();
                            &g22 - ar.transpose() * &g22 * &ar
                        })
                        .collect(),
                    ft: DMatrix::zeros(n_r, n_r),
                });
            }
            _ => {
                let k = theta.ncols();
                if k > 0 {
                    lmis.push(Lmi {
                        f0: DMatrix::zeros(k, k),
                        fk: basis
                            .iter()
                            .map(|g| theta.transpose() * (g - arh.transpose() * g * &arh) * &theta)
                            .collect(),
                        ft: DMatrix::zeros(k, k),
                    });
                }
            }
        }
    }

    // Assemble s = b − A x ∈ K, x = [x_1..x_nx, t].
    let ncol = nx + 1;
    let mut rows: Vec<Vec<f64>> = Vec::new(); // row-major dense constraint matrix
    let mut b: Vec<f64> = Vec::new();
    let mut cones: Vec<SupportedConeT<f64>> = Vec::new();
    // trace P = n (zero cone)
    let mut tr = vec![0.0; ncol];
    for (k, g) in basis.iter().enumerate() {
        tr[k] = g.trace();
    }
    rows.push(tr);
    b.push(n as f64);
    cones.push(SupportedConeT::ZeroConeT(1));
    for l in &lmis {
        let cols: Vec<Vec<f64>> = l.fk.iter().map(svec).chain([svec(&l.ft)]).collect();
        let b0 = svec(&l.f0);
        for (r, b0r) in b0.iter().enumerate() {
            rows.push(cols.iter().map(|c| -c[r]).collect());
            b.push(*b0r);
        }
        cones.push(SupportedConeT::PSDTriangleConeT(l.f0.nrows()));
    }
    let m = rows.len();
    let (mut colptr, mut rowval, mut nzval) = (vec![0usize], Vec::new(), Vec::new());
    for j in 0..ncol {
        for (i, row) in rows.iter().enumerate() {
            if row[j] != 0.0 {
                rowval.push(i);
                nzval.push(row[j]);
            }
        }
        colptr.push(rowval.len());
    }
    let a_mat = CscMatrix::new(m, ncol, colptr, rowval, nzval);
    let p_mat = CscMatrix::<f64>::zeros((ncol, ncol));
    let mut q = vec![0.0; ncol];
    q[nx] = -1.0;
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .max_iter(300)
        .tol_gap_abs(1e-10)
        .tol_gap_rel(1e-10)
        .tol_feas(1e-10)
        .build()
        .map_err(|e| Error::Numerics(format!("clarabel settings: {e:?}")))?;
    let mut solver = DefaultSolver::new(&p_mat, &q, &a_mat, &b, &cones, settings)
        .map_err(|e| Error::Numerics(format!("clarabel setup: {e:?}")))?;
    solver.solve();
    let sol = &solver.solution;
    report.solver_status = format!("{:?}", sol.status);
    if !matches!(
        sol.status,
        SolverStatus::Solved | SolverStatus::AlmostSolved
    ) {
        return Ok(report);
    }
    let mut ph = DMatrix::zeros(n, n);
    for (k, g) in basis.iter().enumerate() {
        ph += g * sol.x[k];
    }

    // Independent verification (scaled coordinates; exact congruence of the original).
    let (p_min, p_max) = sym_eig_extremes(&ph);
    let (_, flow_max) = sym_eig_extremes(&(ah.transpose() * &ph + &ph * &ah));
    let jump_max = if n_r > 0 && theta.ncols() > 0 {
        sym_eig_extremes(&(theta.transpose() * (arh.transpose() * &ph * &arh - &ph) * &theta)).1
    } else {
        f64::NEG_INFINITY
    };
    let margin = p_min.min(-flow_max);
    report.min_eig_margin = margin;
    report.jump_max_eig = jump_max;
    let ok = margin > opts.margin_threshold && jump_max <= opts.jump_tolerance * p_max.abs();
    if !ok {
        report.solver_status = format!(
            "{:?}; no certificate: margin {margin:.3e}, jump λmax {jump_max:.3e} (t* = {:.3e})",
            sol.status, sol.x[nx]
        );
        return Ok(report);
    }
    report.feasible = true;
    let p = &dinvm * &ph * &dinvm;
    report.p_rho = Some(p.view((n_nr, n_nr), (n_r, n_r)).into_owned());
    if method == HBetaMethod::Structured {
        report.beta = Some(DVector::from_fn(n_r, |qi, _| {
            beta_index[qi].map_or(0.0, |k| sol.x[k] / d[n_nr + qi])
        }));
    }
    report.p = Some(p);
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stability::testutil::{clegg, conv, expanding_fore, fore, tf};

    fn unit() -> StateSpace {
        StateSpace::gain(1.0)
    }

    fn opts(method: HBetaMethod) -> HBetaOptions {
        HBetaOptions {
            method,
            ..HBetaOptions::default()
        }
    }

    /// Second, independent check of a returned certificate in the ORIGINAL reset-form
    /// coordinates: P ≻ 0, AᵀP + PA ≺ 0, jump LMI on ker C_v (relative tolerances).
    fn check_certificate(form: &ResetForm, p: &DMatrix<f64>) {
        let pn = p.norm();
        let (pmin, _) = sym_eig_extremes(p);
        assert!(pmin > 0.0, "P not positive definite: {pmin}");
        let (_, fmax) = sym_eig_extremes(&(form.a.transpose() * p + p * &form.a));
        assert!(fmax < 0.0, "flow LMI fails: {fmax}");
        let th = kernel_basis(&form.c_v);
        let j = th.transpose() * (form.a_rho_bar.transpose() * p * &form.a_rho_bar - p) * &th;
        let (_, jmax) = sym_eig_extremes(&j);
        assert!(jmax <= 1e-8 * pn, "jump LMI fails: {jmax} (‖P‖ {pn})");
    }

    #[test]
    fn clegg_with_first_order_plant_is_certified_for_all_gains() {
        // Reference: closed form (Beker et al. 2004, Clegg + first-order plant). The reset
        // surface is {x_p = 0}, so the jump term is −P_ρ x_r² ≤ 0 for any P; the base
        // loop s² + s + k is stable for every k > 0 ⇒ H_β holds for every k > 0.
        for k in [0.5, 5.0, 50.0] {
            let plant = tf(&[k], &[1.0, 1.0]);
            let form = reset_form(&unit(), &clegg(), &unit(), &plant).unwrap();
            for m in [HBetaMethod::Structured, HBetaMethod::ResetSurface] {
                let r = reset_form_lmi(&form, &opts(m)).unwrap();
                assert!(r.feasible, "k = {k}, {m:?}: {}", r.solver_status);
                assert!(r.min_eig_margin > 1e-3);
                check_certificate(&form, r.p.as_ref().unwrap());
            }
        }
    }

    #[test]
    fn clegg_with_relative_degree_two_plant_is_not_certified() {
        // Reference: closed form. With P = k/(s+1)² the KYP equality P B_0 = C_0ᵀ forces
        // B_0ᵀ(AᵀP+PA)B_0 = 2 C_0 A B_0 = 2 β C_p B_p = 0 (C_p B_p = 0 for relative
        // degree 2, A_R = 0 for Clegg), so AᵀP + PA ≺ 0 is impossible although the base
        // loop s³ + 2s² + s + k is stable for k < 2 (Routh).
        let plant = tf(&[1.0], &[1.0, 2.0, 1.0]);
        let form = reset_form(&unit(), &clegg(), &unit(), &plant).unwrap();
        for m in [HBetaMethod::Structured, HBetaMethod::ResetSurface] {
            let r = reset_form_lmi(&form, &opts(m)).unwrap();
            assert!(r.base_linear_stable);
            assert!(!r.feasible, "{m:?}: {}", r.solver_status);
            assert!(
                r.min_eig_margin < 1e-6,
                "{m:?}: margin {}",
                r.min_eig_margin
            );
        }
    }

    #[test]
    fn fore_with_second_order_plant_matches_spr_closed_form() {
        // Reference: closed form. FORE ωr/(s+ωr), plant k/(s+1)², ωr = 10:
        // H_β(s) = (P_ρ (s+1)² + b)/((s+ωr)(s+1)² + ωr k) (b ∝ β). Re H_β(jω) > 0 ∀ω
        // reduces to ωr w² + (2 + 3ωr − ωr k − c(2+ωr)) w + c ωr (1+k) > 0 on w = ω² ≥ 0,
        // c = 1 + b/P_ρ; a c > 0 exists iff 80k < 1936, i.e. k < 24.2 — the same bound as
        // Routh–Hurwitz for the base loop. So: certified for k < 24.2, base-unstable above.
        for gamma in [0.0, 0.3] {
            for (k, expect) in [(1.0, true), (10.0, true), (20.0, true), (30.0, false)] {
                let plant = tf(&[k], &[1.0, 2.0, 1.0]);
                let form = reset_form(&unit(), &fore(10.0, gamma), &unit(), &plant).unwrap();
                for m in [HBetaMethod::Structured, HBetaMethod::ResetSurface] {
                    let r = reset_form_lmi(&form, &opts(m)).unwrap();
                    assert_eq!(
                        r.feasible, expect,
                        "γ {gamma} k {k} {m:?}: {}",
                        r.solver_status
                    );
                    assert_eq!(r.base_linear_stable, expect);
                    if expect {
                        check_certificate(&form, r.p.as_ref().unwrap());
                    }
                }
            }
        }
    }

    #[test]
    fn energy_increasing_jump_is_infeasible() {
        // Reference: closed form. FORE with A_ρ = γ = 1.5 and plant 1/(s+1): on the reset
        // surface {x_p = 0} the jump term is (γ² − 1) P_ρ x_r² > 0 for every P ≻ 0.
        // γ = −1 gives (γ² − 1) = 0: still certified (base loop stable).
        let plant = tf(&[1.0], &[1.0, 1.0]);
        for (gamma, expect) in [(1.5, false), (-1.0, true), (0.3, true)] {
            let form = reset_form(&unit(), &expanding_fore(3.0, gamma), &unit(), &plant).unwrap();
            for m in [HBetaMethod::Structured, HBetaMethod::ResetSurface] {
                let r = reset_form_lmi(&form, &opts(m)).unwrap();
                assert_eq!(r.feasible, expect, "γ {gamma} {m:?}: {}", r.solver_status);
            }
        }
    }

    #[test]
    fn unstable_base_linear_is_not_certified() {
        // Reference: Routh–Hurwitz. PI² (1 + 1/s)² with gain 20 (pre) + FORE (ωr = 5)
        // + plant 1/(s+1)³: the base loop's characteristic polynomial
        // s²(s+5)(s+1)³ + 100 (s+1)² has a sign change in its Routh column (checked via the
        // eigenvalues: its largest real part is > 0).
        let pre = tf(&[20.0, 40.0, 20.0], &[1.0, 0.0, 0.0]);
        let plant = tf(&[1.0], &conv(&conv(&[1.0, 1.0], &[1.0, 1.0]), &[1.0, 1.0]));
        let base =
            super::super::base_linear_stability(&pre, &fore(5.0, 0.3), &unit(), &plant).unwrap();
        assert!(!base.stable && base.spectral_abscissa > 0.0);
        let r = h_beta(
            &pre,
            &fore(5.0, 0.3),
            &unit(),
            &plant,
            &HBetaOptions::default(),
        )
        .unwrap();
        assert!(!r.feasible && !r.base_linear_stable && r.p.is_none());
        assert!(r.solver_status.contains("base-linear"));
    }

    #[test]
    fn structured_certificate_makes_h_beta_spr_on_a_grid() {
        // Reference: KYP lemma, checked in the frequency domain (a second method). With the
        // returned β, P_ρ, H_β(jω) = C_0(jωI − A)⁻¹B_0 must have Re H_β > 0 on a dense grid
        // and ω² Re H_β(jω) → −C_0 A B_0 > 0 (Tao–Ioannou SPR limit condition).
        for (plant, r) in [
            (tf(&[10.0], &[1.0, 2.0, 1.0]), fore(10.0, 0.3)),
            (tf(&[5.0], &[1.0, 1.0]), clegg()),
            (tf(&[2.0, 1.0], &[1.0, 3.0, 3.0, 1.0]), fore(2.0, 0.0)),
        ] {
            let form = reset_form(&unit(), &r, &unit(), &plant).unwrap();
            let rep = reset_form_lmi(&form, &opts(HBetaMethod::Structured)).unwrap();
            assert!(rep.feasible, "{}", rep.solver_status);
            let (beta, p_rho) = (rep.beta.unwrap(), rep.p_rho.unwrap());
            let mut min_re = f64::INFINITY;
            for i in 0..=600 {
                let w = 10f64.powf(-3.0 + 7.0 * i as f64 / 600.0);
                let h = h_beta_response(&form, &beta, &p_rho, w).unwrap().unwrap();
                min_re = min_re.min(h[(0, 0)].re * (1.0 + w * w));
            }
            assert!(min_re > 0.0, "Re H_β(jω)(1+ω²) reaches {min_re}");
        }
    }

    #[test]
    fn reset_trigger_with_feedthrough_uses_reset_surface_form() {
        // Reference: definitions + simulation. Biproper plant (s+2)/(s+1) makes the reset
        // input v = −y depend on the FORE state directly, so the KYP structure does not
        // apply (Structured is refused) and Auto solves the general reset-surface LMI. Base
        // loop: (s+ωr)(s+1) + ωr(s+2) Hurwitz. The certified loop must decay in an
        // event-located simulation.
        let plant = tf(&[1.0, 2.0], &[1.0, 1.0]);
        let form = reset_form(&unit(), &fore(3.0, 0.2), &unit(), &plant).unwrap();
        assert!(form.c_v[form.n_nr] != 0.0);
        assert!(reset_form_lmi(&form, &opts(HBetaMethod::Structured)).is_err());
        let r = reset_form_lmi(&form, &HBetaOptions::default()).unwrap();
        assert_eq!(r.method, HBetaMethod::ResetSurface);
        assert!(r.feasible, "{}", r.solver_status);
        check_certificate(&form, r.p.as_ref().unwrap());
        let x0 = DVector::from_vec(vec![1.0, -0.5]);
        let norms = crate::stability::testutil::simulate_reset(&form, &x0, 0.01, 2000);
        assert!(norms[1999] < 1e-3 * x0.norm());
    }

    #[test]
    fn structured_beta_reproduces_p21() {
        // Reference: definition of the KYP structure P_21 = β C_{v,nr}.
        let plant = tf(&[10.0], &[1.0, 2.0, 1.0]);
        let form = reset_form(&unit(), &fore(10.0, 0.3), &unit(), &plant).unwrap();
        let r = reset_form_lmi(&form, &opts(HBetaMethod::Structured)).unwrap();
        let p = r.p.unwrap();
        let beta = r.beta.unwrap();
        let n_nr = form.n_nr;
        for j in 0..n_nr {
            let expect = beta[0] * form.c_v[j];
            assert!((p[(n_nr, j)] - expect).abs() <= 1e-12 * p.norm());
        }
        assert!((r.p_rho.unwrap()[(0, 0)] - p[(n_nr, n_nr)]).abs() < 1e-15);
    }
}

#[cfg(test)]
mod paper_tests {
    use super::*;
    use crate::stability::testutil::{conv, fore, tf};

    /// docs/method.md §1/§5/§6 CgLp loop: KP → FORE → C_L → C_PI → C_N → κ·Pe·Pm.
    pub(crate) fn paper_loop(kappa: f64) -> (StateSpace, ResetElement, StateSpace, StateSpace) {
        let tau = std::f64::consts::TAU;
        let (wr, wf) = (tau * 324.0, tau * 4206.0);
        let alpha = 1.2125;
        let (wi, wi2) = (tau * 300.0, tau * 40.0);
        let (we, wm, xm, xn) = (tau * 935.0, tau * 747.0, 0.0089, 1.0);
        let (ke, km) = (10.0, 0.4986);
        let c_l = tf(&[1.0 / (alpha * wr), 1.0], &[1.0 / wf, 1.0]);
        let c_pi = tf(&conv(&[1.0, wi], &[1.0, wi2]), &[1.0, 0.0, 0.0]);
        let c_n = tf(
            &[1.0 / (wm * wm), 2.0 * xm / wm, 1.0],
            &[1.0 / (wm * wm), 2.0 * xn / wm, 1.0],
        );
        let plant = tf(
            &[kappa * ke * km],
            &conv(&[1.0 / we, 1.0], &[1.0 / (wm * wm), 2.0 * xm / wm, 1.0]),
        );
        let post = c_l.series(&c_pi).series(&c_n);
        (StateSpace::gain(0.1645), fore(wr, 0.3), post, plant)
    }

    #[test]
    fn paper_cglp_loop_h_beta_report() {
        // Reference for the base-linear verdict: closed-loop eigenvalues (the paper's Table 2
        // design, PM 69°/60°; tests/reference/README.md). The H_β verdict has no published
        // reference: the test requires a definite answer that does not depend on the numerical
        // scaling (time scale at the spectral radius or at ω_c = 2π·269 Hz, with and without
        // balancing), agreement of the two LMI forms, and a certificate that also verifies in the
        // original coordinates (second, unscaled eigenvalue check).
        for kappa in [1.0, 1.6165] {
            let (pre, r, post, plant) = paper_loop(kappa);
            let form = reset_form(&pre, &r, &post, &plant).unwrap();
            assert!(hurwitz_report(&form.a).unwrap().stable);
            let mut verdicts = Vec::new();
            for m in [HBetaMethod::Structured, HBetaMethod::ResetSurface] {
                for (ws, bal) in [
                    (None, true),
                    (Some(std::f64::consts::TAU * 269.0), true),
                    (Some(std::f64::consts::TAU * 4206.0), true),
                    (None, false),
                ] {
                    let o = HBetaOptions {
                        method: m,
                        omega_scale: ws,
                        balance: bal,
                        ..Default::default()
                    };
                    let rep = reset_form_lmi(&form, &o).unwrap();
                    println!(
                        "κ = {kappa}, {m:?}, ω_s {} bal {bal}: feasible {}, status {}, margin \
                         {:.3e}, jump {:.3e}",
                        rep.omega_scale,
                        rep.feasible,
                        rep.solver_status,
                        rep.min_eig_margin,
                        rep.jump_max_eig
                    );
                    if let Some(p) = &rep.p {
                        // Second check by Cholesky factorisation in the exactly rescaled
                        // coordinates (P itself spans ~1e23: an unscaled eigenvalue test
                        // would be rounding noise).
                        let dm = DMatrix::from_diagonal(&rep.state_scaling);
                        let dinv = DMatrix::from_diagonal(&rep.state_scaling.map(|x| 1.0 / x));
                        let ph = &dm * p * &dm;
                        let ah = &dinv * (&form.a / rep.omega_scale) * &dm;
                        let flow = -(ah.transpose() * &ph + &ph * &ah);
                        assert!(ph.clone().cholesky().is_some(), "P̂ not PD");
                        assert!(flow.cholesky().is_some(), "−(ÂᵀP̂+P̂Â) not PD");
                        let th = kernel_basis(&(&form.c_v * &dm));
                        let arh = &dinv * &form.a_rho_bar * &dm;
                        let j = th.transpose() * (&ph - arh.transpose() * &ph * &arh) * &th;
                        let (jmin, _) = sym_eig_extremes(&j);
                        assert!(jmin >= -1e-9 * ph.norm(), "jump {jmin}");
                    }
                    if bal {
                        verdicts.push(rep.feasible);
                    } else {
                        // Unbalanced (states spanning ~1e12): the solver may fail, but must
                        // then say so rather than return a certificate.
                        assert!(rep.feasible || rep.p.is_none());
                    }
                }
            }
            assert!(verdicts.iter().all(|&v| v), "κ {kappa}: {verdicts:?}");
        }
    }

    #[test]
    fn paper_cglp_certificate_decreases_along_simulated_trajectories() {
        // Reference: event-located time-domain simulation. The Lyapunov function
        // V = xᵀPx = zᵀP̂z (z = D⁻¹x) of the certificate must not increase between
        // consecutive samples (flow: strictly decreasing; resets: non-increasing), and the
        // state must decay over 0.4 s (slowest closed-loop mode: the notch-cancelled plant
        // mode, Re λ = −ξm ωm ≈ −41.8 rad/s).
        for kappa in [1.0, 1.6165] {
            let (pre, r, post, plant) = paper_loop(kappa);
            let form = reset_form(&pre, &r, &post, &plant).unwrap();
            let rep = reset_form_lmi(&form, &HBetaOptions::default()).unwrap();
            assert!(rep.feasible);
            let d = &rep.state_scaling;
            let dm = DMatrix::from_diagonal(d);
            let ph = &dm * rep.p.as_ref().unwrap() * &dm;
            let v = |x: &DVector<f64>| {
                let z = x.component_div(d);
                (z.transpose() * &ph * &z)[0]
            };
            let n = form.a.nrows();
            for trial in 0..3 {
                let x0 = DVector::from_fn(n, |i, _| ((i + 1 + 5 * trial) as f64 * 1.3).sin());
                let xs = crate::stability::testutil::simulate_reset_states(&form, &x0, 1e-5, 40000);
                let mut prev = v(&x0);
                let v0 = prev;
                for (k, x) in xs.iter().enumerate() {
                    let vk = v(x);
                    assert!(vk <= prev * (1.0 + 1e-9), "κ {kappa}: V rises at step {k}");
                    prev = vk;
                }
                // resets really happen along these trajectories (sign changes of v)
                let vs: Vec<f64> = xs.iter().map(|x| (&form.c_v * x)[0]).collect();
                let crossings = vs.windows(2).filter(|w| w[0] * w[1] < 0.0).count();
                println!(
                    "κ {kappa} trial {trial}: V(0.4 s)/V(0) = {:.3e}, {crossings} resets",
                    prev / v0
                );
                assert!(prev / v0 < 1e-6 && crossings > 10);
            }
        }
    }
}

#[cfg(test)]
mod simulation_tests {
    use super::*;
    use crate::stability::testutil::{clegg, fore, simulate_reset, tf};

    fn growth(form: &ResetForm, h: f64, steps: usize) -> f64 {
        let n = form.a.nrows();
        (0..3)
            .map(|trial| {
                let x0 = DVector::from_fn(n, |i, _| ((i + 1 + trial * 7) as f64 * 0.77).sin());
                simulate_reset(form, &x0, h, steps)[steps - 1] / x0.norm()
            })
            .fold(0.0, f64::max)
    }

    #[test]
    fn reset_destabilised_loop_is_not_certified() {
        // Reference: event-located time-domain simulation (testutil::simulate_reset) and the
        // base-linear eigenvalues. Clegg integrator with the open-loop unstable plant
        // (0.28s² + 2.26s + 0.1)/(s³ + 1.77s² + 1.57s − 0.39) (found by a random search):
        // the base linear loop is stable, the reset loop grows by orders of magnitude, so no
        // Lyapunov certificate can exist and both LMI forms must report infeasible.
        let plant = tf(&[0.28, 2.26, 0.1], &[1.0, 1.77, 1.57, -0.39]);
        let g = StateSpace::gain(1.0);
        let form = reset_form(&g, &clegg(), &g, &plant).unwrap();
        let lin = crate::stability::hurwitz_report(&form.a).unwrap();
        assert!(lin.stable, "base linear: {:?}", lin.worst_pole);
        let grow = growth(&form, 0.02, 10000);
        assert!(grow > 1e2, "simulated growth {grow}");
        // the same loop without resets decays (sanity of the simulator)
        let mut no_reset = form.clone();
        no_reset.a_rho_bar = DMatrix::identity(form.a.nrows(), form.a.nrows());
        assert!(growth(&no_reset, 0.02, 10000) < 1e-3);
        for m in [HBetaMethod::Structured, HBetaMethod::ResetSurface] {
            let r = reset_form_lmi(
                &form,
                &HBetaOptions {
                    method: m,
                    ..Default::default()
                },
            )
            .unwrap();
            assert!(
                r.base_linear_stable && !r.feasible,
                "{m:?}: {}",
                r.solver_status
            );
        }
    }

    #[test]
    fn certified_loops_decay_in_simulation() {
        // Reference: time-domain simulation. Soundness over a pseudo-random family of
        // third-order plants with Clegg / FORE: every loop the LMI certifies must decay.
        // (An exploratory run of the same family over 400 draws gave 153 base-stable loops,
        // 124 certified, 2 simulated unstable — both uncertified; one is the test above.)
        let g = StateSpace::gain(1.0);
        let mut rnd = crate::stability::testutil::lcg(12345);
        let mut certified = 0;
        for it in 0..120 {
            let k = 10f64.powf(rnd() * 2.0 - 1.0);
            let num = [k * (rnd() * 2.0 - 0.5), k * rnd() * 3.0, k * rnd() * 3.0];
            let den = [1.0, rnd() * 3.0, rnd() * 3.0, rnd() * 2.0 - 0.5];
            let wr = 10f64.powf(rnd() * 2.0 - 1.0);
            let r = if it % 2 == 0 { clegg() } else { fore(wr, 0.0) };
            let form = reset_form(&g, &r, &g, &tf(&num, &den)).unwrap();
            let rep = reset_form_lmi(&form, &HBetaOptions::default()).unwrap();
            if rep.feasible {
                certified += 1;
                let grow = growth(&form, 0.02, 10000);
                assert!(grow < 1.0, "certified but growth {grow}: {num:?}/{den:?}");
            }
        }
        assert!(certified > 20, "only {certified} certified");
    }
}

#[cfg(test)]
mod shaped_trigger_tests {
    //! The certificates with a shaping filter `C_s` in the reset trigger
    //! ([`reset_form_triggered`]). References: the closed loop that the simulator builds
    //! for a loop with a trigger filter (`ResetLoop::closed_loop`, a second construction),
    //! and event-located time-domain simulation (`testutil::simulate_reset`).
    use super::*;
    use crate::closed_loop::reset_loop::ResetLoop;
    use crate::stability::testutil::{
        clegg, destabilised_by_trigger, fore, simulate_reset, simulate_reset_states, tf,
    };

    fn lead_lag(wz: f64, wp: f64) -> StateSpace {
        tf(&[1.0 / wz, 1.0], &[1.0 / wp, 1.0])
    }

    fn norm_at(form: &ResetForm, steps: &[usize]) -> Vec<f64> {
        let n = form.a.nrows();
        let x0 = DVector::from_fn(n, |i, _| ((i + 1) as f64 * 0.77).sin());
        let v = simulate_reset(form, &x0, 0.02, *steps.iter().max().unwrap());
        steps.iter().map(|&k| v[k - 1] / x0.norm()).collect()
    }

    #[test]
    fn triggered_reset_form_is_the_simulated_closed_loop() {
        // Reference: `ResetLoop::with_trigger(..).closed_loop()`, the flow and trigger the
        // time-domain simulator uses (built by `closed_loop::reset_loop`, not by this
        // module), in the same state order (pre, reset, post, plant, trigger filter).
        let pre = tf(&[2.0, 1.0], &[1.0, 3.0]);
        let post = tf(&[1.0], &[1.0, 0.5]);
        let plant = tf(&[3.0], &[1.0, 1.0, 4.0]);
        for (r, cs) in [
            (fore(2.0, 0.2), lead_lag(1.0, 5.0)),
            (clegg(), lead_lag(4.0, 0.7)),
        ] {
            let form = reset_form_triggered(&pre, &r, Some(&cs), &post, &plant).unwrap();
            let lp = ResetLoop::new(pre.clone(), Some(r.clone()), post.clone(), plant.clone())
                .unwrap()
                .with_trigger(cs.clone())
                .unwrap();
            let cl = lp.closed_loop().unwrap();
            let t = cl.trigger.as_ref().expect("a trigger filter");
            let n = form.a.nrows();
            assert_eq!(n, cl.a.nrows());
            assert_eq!(
                form.perm[form.n_nr..],
                cl.reset_states.clone().collect::<Vec<_>>()[..]
            );
            let scale = cl.a.amax();
            for i in 0..n {
                for j in 0..n {
                    let (x, y) = (form.a[(i, j)], cl.a[(form.perm[i], form.perm[j])]);
                    assert!((x - y).abs() <= 1e-12 * scale, "A[{i},{j}]: {x} vs {y}");
                }
                let (x, y) = (form.c_v[i], t.c[form.perm[i]]);
                assert!((x - y).abs() <= 1e-12 * t.c.amax(), "C_t[{i}]: {x} vs {y}");
            }
        }
    }

    #[test]
    fn a_shaped_trigger_that_destabilises_is_not_certified() {
        // Reference: event-located simulation of the augmented loop (whose matrices the
        // test above checks against the simulator's own closed loop): with C_s the state
        // grows by orders of magnitude, so no quadratic certificate can exist.
        let g = StateSpace::gain(1.0);
        for (k, (r, plant, wz, wp)) in destabilised_by_trigger().into_iter().enumerate() {
            let cs = lead_lag(wz, wp);
            let plain = reset_form_triggered(&g, &r, None, &g, &plant).unwrap();
            let shaped = reset_form_triggered(&g, &r, Some(&cs), &g, &plant).unwrap();
            assert!(hurwitz_report(&shaped.a).unwrap().stable);
            let decay = norm_at(&plain, &[40000]);
            let grow = norm_at(&shaped, &[20000, 40000]);
            println!("{}: plain {decay:?}, shaped {grow:?}", r.name());
            assert!(decay[0] < 0.2, "{}: plain {decay:?}", r.name());
            assert!(
                grow[1] > 1e3 && grow[1] > 10.0 * grow[0],
                "{}: shaped {grow:?}",
                r.name()
            );
            for m in [HBetaMethod::Structured, HBetaMethod::ResetSurface] {
                let o = HBetaOptions {
                    method: m,
                    ..Default::default()
                };
                let rep = reset_form_lmi(&shaped, &o).unwrap();
                assert!(
                    rep.base_linear_stable && !rep.feasible,
                    "{m:?}: {}",
                    rep.solver_status
                );
            }
            if k == 1 {
                // the filter, not the loop, breaks the certificate
                assert!(
                    reset_form_lmi(&plain, &HBetaOptions::default())
                        .unwrap()
                        .feasible
                );
            }
        }
    }

    #[test]
    fn certified_shaped_loops_decrease_their_certificate_in_simulation() {
        // Reference: event-located simulation. Over a pseudo-random family (third-order
        // plants, Clegg / FORE, random lead or lag C_s), every loop the LMI certifies must
        // have V = xᵀPx non-increasing along simulated trajectories, across resets included.
        let g = StateSpace::gain(1.0);
        let mut rnd = crate::stability::testutil::lcg(2026);
        let (mut certified, mut refused) = (0, 0);
        for it in 0..100 {
            let k = 10f64.powf(rnd() * 2.0 - 1.0);
            let num = [k * (rnd() * 2.0 - 0.5), k * rnd() * 3.0, k * rnd() * 3.0];
            let den = [1.0, rnd() * 3.0, rnd() * 3.0, rnd() * 2.0 - 0.5];
            let wr = 10f64.powf(rnd() * 2.0 - 1.0);
            let (wz, wp) = (10f64.powf(rnd() * 2.0 - 1.0), 10f64.powf(rnd() * 2.0 - 1.0));
            let r = if it % 2 == 0 { clegg() } else { fore(wr, 0.0) };
            let form =
                reset_form_triggered(&g, &r, Some(&lead_lag(wz, wp)), &g, &tf(&num, &den)).unwrap();
            let rep = reset_form_lmi(&form, &HBetaOptions::default()).unwrap();
            if !rep.base_linear_stable {
                continue;
            }
            let Some(p) = rep.p.filter(|_| rep.feasible) else {
                refused += 1;
                continue;
            };
            certified += 1;
            let n = form.a.nrows();
            let x0 = DVector::from_fn(n, |i, _| ((i + 1) as f64 * 0.77).sin());
            let xs = simulate_reset_states(&form, &x0, 0.02, 5000);
            let v = |x: &DVector<f64>| (x.transpose() * &p * x)[0];
            let mut last = v(&x0);
            for (i, x) in xs.iter().enumerate() {
                let now = v(x);
                assert!(
                    now <= last * (1.0 + 1e-9) + 1e-14 * v(&x0),
                    "{it} step {i}: {now} > {last}"
                );
                last = now;
            }
            assert!(last < v(&x0), "{it}: no decrease");
        }
        println!("certified {certified}, refused {refused}");
        assert!(certified >= 20 && refused >= 5, "{certified}/{refused}");
    }
}
