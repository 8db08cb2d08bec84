//! Cholesky factorisation and solve: `dpotrf_`, `dpotrs_`.

use std::ffi::{c_char, c_int};

use crate::util::{axpy, dot, flag, int, lapack_guard, max1, MatMut};

/// Cholesky factorisation of a symmetric positive definite `n x n` matrix:
/// `A = U^T U` (`uplo = 'U'`) or `A = L L^T` (`uplo = 'L'`). Only the
/// `uplo` triangle is read and overwritten by the factor; the other
/// triangle is untouched.
///
/// `info = 0` on success; `info = i > 0` when the leading minor of order
/// `i` is not positive definite (the factorisation stops there, as in
/// LAPACK, with the offending non-positive pivot stored on the diagonal);
/// `info = -i` when argument `i` is illegal.
///
/// # Safety
/// Pointers valid for the Fortran `DPOTRF` interface.
#[no_mangle]
pub unsafe extern "C" fn dpotrf_(
    uplo: *const c_char,
    n: *const c_int,
    a: *mut f64,
    lda: *const c_int,
    info: *mut c_int,
) {
    let u = unsafe { flag(uplo) };
    let (n, lda) = unsafe { (int(n), int(lda)) };
    let a = unsafe { MatMut::new(a, lda) };
    unsafe {
        lapack_guard(info, || {
            if u != b'U' && u != b'L' {
                return -1;
            }
            if n < 0 {
                return -2;
            }
            if lda < max1(n) {
                return -4;
            }
            potrf(u == b'U', n as usize, a)
        })
    }
}

/// Unblocked Cholesky; returns `info`.
fn potrf(upper: bool, n: usize, a: MatMut) -> c_int {
    // SAFETY (whole body): the caller guarantees `a` covers an `n x n`
    // column-major matrix; every slice below stays inside one column.
    unsafe {
        if upper {
            // Column j of U: u(i,j) = (a(i,j) - u(0..i,i).u(0..i,j)) / u(i,i)
            // for i < j, then the pivot u(j,j) = sqrt(a(j,j) - |u(0..j,j)|^2).
            for j in 0..n {
                for i in 0..j {
                    let s = dot(a.as_const().col(i, 0, i), a.as_const().col(j, 0, i));
                    let v = (a.at(i, j) - s) / a.at(i, i);
                    a.set(i, j, v);
                }
                let colj = a.as_const().col(j, 0, j);
                let ajj = a.at(j, j) - dot(colj, colj);
                if ajj <= 0.0 || ajj.is_nan() {
                    a.set(j, j, ajj);
                    return (j + 1) as c_int;
                }
                a.set(j, j, ajj.sqrt());
            }
        } else {
            // Right-looking, column oriented: after column j is final, its
            // rank-1 contribution is removed from the trailing lower part.
            for j in 0..n {
                let ajj = a.at(j, j);
                if ajj <= 0.0 || ajj.is_nan() {
                    return (j + 1) as c_int;
                }
                let ljj = ajj.sqrt();
                a.set(j, j, ljj);
                let below = a.col_mut(j, j + 1, n - j - 1);
                let r = 1.0 / ljj;
                for v in below.iter_mut() {
                    *v *= r;
                }
                for c in j + 1..n {
                    let t = -a.at(c, j);
                    let src = a.as_const().col(j, c, n - c);
                    let dst = a.col_mut(c, c, n - c);
                    axpy(t, src, dst);
                }
            }
        }
    }
    0
}

/// Solves `A X = B` with the factor computed by [`dpotrf_`] (same `uplo`).
/// `B` (`n x nrhs`, leading dimension `ldb`) is overwritten by `X`.
///
/// # Safety
/// Pointers valid for the Fortran `DPOTRS` interface.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn dpotrs_(
    uplo: *const c_char,
    n: *const c_int,
    nrhs: *const c_int,
    a: *const f64,
    lda: *const c_int,
    b: *mut f64,
    ldb: *const c_int,
    info: *mut c_int,
) {
    let u = unsafe { flag(uplo) };
    let (n, nrhs, lda, ldb) = unsafe { (int(n), int(nrhs), int(lda), int(ldb)) };
    let a = unsafe { MatMut::new(a as *mut f64, lda) };
    let b = unsafe { MatMut::new(b, ldb) };
    unsafe {
        lapack_guard(info, || {
            if u != b'U' && u != b'L' {
                return -1;
            }
            if n < 0 {
                return -2;
            }
            if nrhs < 0 {
                return -3;
            }
            if lda < max1(n) {
                return -5;
            }
            if ldb < max1(n) {
                return -7;
            }
            if n == 0 || nrhs == 0 {
                return 0;
            }
            let n = n as usize;
            for col in 0..nrhs as usize {
                let x = b.col_mut(col, 0, n);
                if u == b'U' {
                    upper_solve_transposed(a, n, x);
                    upper_solve(a, n, x);
                } else {
                    lower_solve(a, n, x, false);
                    lower_solve_transposed(a, n, x);
                }
            }
            0
        })
    }
}

/// `x := U^{-1} x` with `U` the upper triangle of `a` (non-unit diagonal).
pub(crate) fn upper_solve(a: MatMut, n: usize, x: &mut [f64]) {
    let a = a.as_const();
    // SAFETY: `a` covers an `n x n` matrix (caller contract).
    unsafe {
        for j in (0..n).rev() {
            let xj = x[j] / a.at(j, j);
            x[j] = xj;
            axpy(-xj, a.col(j, 0, j), &mut x[..j]);
        }
    }
}

/// `x := U^{-T} x` with `U` the upper triangle of `a`.
fn upper_solve_transposed(a: MatMut, n: usize, x: &mut [f64]) {
    let a = a.as_const();
    // SAFETY: `a` covers an `n x n` matrix (caller contract).
    unsafe {
        for j in 0..n {
            let s = dot(a.col(j, 0, j), &x[..j]);
            x[j] = (x[j] - s) / a.at(j, j);
        }
    }
}

/// `x := L^{-1} x` with `L` the lower triangle of `a`; unit diagonal
/// assumed when `unit` is true.
pub(crate) fn lower_solve(a: MatMut, n: usize, x: &mut [f64], unit: bool) {
    let a = a.as_const();
    // SAFETY: `a` covers an `n x n` matrix (caller contract).
    unsafe {
        for j in 0..n {
            let xj = if unit { x[j] } else { x[j] / a.at(j, j) };
            x[j] = xj;
            axpy(-xj, a.col(j, j + 1, n - j - 1), &mut x[j + 1..]);
        }
    }
}

/// `x := L^{-T} x` with `L` the lower triangle of `a` (non-unit diagonal).
fn lower_solve_transposed(a: MatMut, n: usize, x: &mut [f64]) {
    let a = a.as_const();
    // SAFETY: `a` covers an `n x n` matrix (caller contract).
    unsafe {
        for j in (0..n).rev() {
            let s = dot(a.col(j, j + 1, n - j - 1), &x[j + 1..]);
            x[j] = (x[j] - s) / a.at(j, j);
        }
    }
}
