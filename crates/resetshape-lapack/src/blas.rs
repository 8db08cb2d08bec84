//! Level-2/3 BLAS: `dgemm_`, `dgemv_`, `dsymv_`, `dsyrk_`, `dsyr2k_`.
//!
//! Semantics follow the reference BLAS: column-major storage, leading
//! dimensions may exceed the row count, `beta == 0` means the output is
//! overwritten without being read, only the `uplo` triangle of a symmetric
//! operand is read (`dsymv_`) or written (`dsyrk_`, `dsyr2k_`). An illegal
//! argument (the reference BLAS would call `XERBLA`) makes the routine
//! return without touching any output.

use std::ffi::{c_char, c_double, c_int};

use crate::util::{axpy, blas_guard, dot, flag, int, max1, scale_by_beta, Mat, MatMut, Strided};

#[inline]
fn is_trans_flag(t: u8) -> bool {
    matches!(t, b'N' | b'T' | b'C')
}

#[inline]
fn is_uplo_flag(u: u8) -> bool {
    matches!(u, b'U' | b'L')
}

/// Row range of column `j` that lies in the referenced triangle of an
/// `n x n` matrix.
#[inline]
fn tri_rows(upper: bool, j: usize, n: usize) -> (usize, usize) {
    if upper {
        (0, j + 1)
    } else {
        (j, n - j)
    }
}

/// `C := alpha * op(A) * op(B) + beta * C` with `op(X) = X` (`'N'`) or
/// `X^T` (`'T'` or `'C'`); `op(A)` is `m x k`, `op(B)` is `k x n`.
///
/// # Safety
/// All pointers must be valid for the Fortran `DGEMM` interface: scalars
/// readable, `a`, `b` covering their `lda`/`ldb`-strided extents, `c`
/// writable over `ldc * (n - 1) + m` elements and not overlapping `a`, `b`.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn dgemm_(
    transa: *const c_char,
    transb: *const c_char,
    m: *const c_int,
    n: *const c_int,
    k: *const c_int,
    alpha: *const c_double,
    a: *const c_double,
    lda: *const c_int,
    b: *const c_double,
    ldb: *const c_int,
    beta: *const c_double,
    c: *mut c_double,
    ldc: *const c_int,
) {
    let (ta, tb) = unsafe { (flag(transa), flag(transb)) };
    let (m, n, k) = unsafe { (int(m), int(n), int(k)) };
    let (lda, ldb, ldc) = unsafe { (int(lda), int(ldb), int(ldc)) };
    let nota = ta == b'N';
    let notb = tb == b'N';
    let nrowa = if nota { m } else { k };
    let nrowb = if notb { k } else { n };
    let illegal = !is_trans_flag(ta)
        || !is_trans_flag(tb)
        || m < 0
        || n < 0
        || k < 0
        || lda < max1(nrowa)
        || ldb < max1(nrowb)
        || ldc < max1(m);
    if illegal {
        return;
    }
    let (alpha, beta) = unsafe { (*alpha, *beta) };
    if m == 0 || n == 0 || ((alpha == 0.0 || k == 0) && beta == 1.0) {
        return;
    }
    let (m, n, k) = (m as usize, n as usize, k as usize);
    let a = unsafe { Mat::new(a, lda) };
    let b = unsafe { Mat::new(b, ldb) };
    let c = unsafe { MatMut::new(c, ldc) };
    blas_guard(|| unsafe {
        for j in 0..n {
            let cj = c.col_mut(j, 0, m);
            scale_by_beta(beta, cj);
            if alpha == 0.0 || k == 0 {
                continue;
            }
            match (nota, notb) {
                (true, true) => {
                    for l in 0..k {
                        axpy(alpha * b.at(l, j), a.col(l, 0, m), cj);
                    }
                }
                (true, false) => {
                    for l in 0..k {
                        axpy(alpha * b.at(j, l), a.col(l, 0, m), cj);
                    }
                }
                (false, true) => {
                    let bj = b.col(j, 0, k);
                    for (i, cij) in cj.iter_mut().enumerate() {
                        *cij += alpha * dot(a.col(i, 0, k), bj);
                    }
                }
                (false, false) => {
                    for (i, cij) in cj.iter_mut().enumerate() {
                        let ai = a.col(i, 0, k);
                        let mut s = 0.0;
                        for (l, ail) in ai.iter().enumerate() {
                            s += ail * b.at(j, l);
                        }
                        *cij += alpha * s;
                    }
                }
            }
        }
    });
}

/// `y := alpha * op(A) * x + beta * y` with `A` `m x n` and
/// `op(A) = A` (`'N'`) or `A^T` (`'T'`/`'C'`); `incx`, `incy` non-zero,
/// negative increments as in the reference BLAS.
///
/// # Safety
/// Pointers valid for the Fortran `DGEMV` interface; `y` writable and not
/// overlapping `a` or `x`.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn dgemv_(
    trans: *const c_char,
    m: *const c_int,
    n: *const c_int,
    alpha: *const c_double,
    a: *const c_double,
    lda: *const c_int,
    x: *const c_double,
    incx: *const c_int,
    beta: *const c_double,
    y: *mut c_double,
    incy: *const c_int,
) {
    let t = unsafe { flag(trans) };
    let (m, n, lda) = unsafe { (int(m), int(n), int(lda)) };
    let (incx, incy) = unsafe { (int(incx), int(incy)) };
    if !is_trans_flag(t) || m < 0 || n < 0 || lda < max1(m) || incx == 0 || incy == 0 {
        return;
    }
    let (alpha, beta) = unsafe { (*alpha, *beta) };
    if m == 0 || n == 0 || (alpha == 0.0 && beta == 1.0) {
        return;
    }
    let notrans = t == b'N';
    let (m, n) = (m as usize, n as usize);
    let (lenx, leny) = if notrans { (n, m) } else { (m, n) };
    let a = unsafe { Mat::new(a, lda) };
    let x = unsafe { Strided::new(x, lenx, incx) };
    let y = unsafe { Strided::new(y, leny, incy) };
    blas_guard(|| unsafe {
        if let Some(ys) = y.unit_slice_mut() {
            scale_by_beta(beta, ys);
        } else if beta != 1.0 {
            for i in 0..leny {
                y.set(i, if beta == 0.0 { 0.0 } else { beta * y.get(i) });
            }
        }
        if alpha == 0.0 {
            return;
        }
        if notrans {
            if let Some(ys) = y.unit_slice_mut() {
                for j in 0..n {
                    axpy(alpha * x.get(j), a.col(j, 0, m), ys);
                }
            } else {
                for j in 0..n {
                    let t = alpha * x.get(j);
                    for (i, aij) in a.col(j, 0, m).iter().enumerate() {
                        y.set(i, y.get(i) + t * aij);
                    }
                }
            }
        } else {
            for j in 0..n {
                let aj = a.col(j, 0, m);
                let s = match x.unit_slice() {
                    Some(xs) => dot(aj, xs),
                    None => aj.iter().enumerate().map(|(i, v)| v * x.get(i)).sum(),
                };
                y.set(j, y.get(j) + alpha * s);
            }
        }
    });
}

/// `y := alpha * A * x + beta * y` with `A` symmetric `n x n`, of which
/// only the `uplo` triangle is read.
///
/// # Safety
/// Pointers valid for the Fortran `DSYMV` interface; `y` writable and not
/// overlapping `a` or `x`.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn dsymv_(
    uplo: *const c_char,
    n: *const c_int,
    alpha: *const c_double,
    a: *const c_double,
    lda: *const c_int,
    x: *const c_double,
    incx: *const c_int,
    beta: *const c_double,
    y: *mut c_double,
    incy: *const c_int,
) {
    let u = unsafe { flag(uplo) };
    let (n, lda, incx, incy) = unsafe { (int(n), int(lda), int(incx), int(incy)) };
    if !is_uplo_flag(u) || n < 0 || lda < max1(n) || incx == 0 || incy == 0 {
        return;
    }
    let (alpha, beta) = unsafe { (*alpha, *beta) };
    if n == 0 || (alpha == 0.0 && beta == 1.0) {
        return;
    }
    let n = n as usize;
    let a = unsafe { Mat::new(a, lda) };
    let x = unsafe { Strided::new(x, n, incx) };
    let y = unsafe { Strided::new(y, n, incy) };
    let upper = u == b'U';
    blas_guard(|| unsafe {
        if beta != 1.0 {
            for i in 0..n {
                y.set(i, if beta == 0.0 { 0.0 } else { beta * y.get(i) });
            }
        }
        if alpha == 0.0 {
            return;
        }
        for j in 0..n {
            let t1 = alpha * x.get(j);
            let mut t2 = 0.0;
            let (r0, len) = if upper { (0, j) } else { (j + 1, n - j - 1) };
            for (off, aij) in a.col(j, r0, len).iter().enumerate() {
                let i = r0 + off;
                y.set(i, y.get(i) + t1 * aij);
                t2 += aij * x.get(i);
            }
            y.set(j, y.get(j) + t1 * a.at(j, j) + alpha * t2);
        }
    });
}

/// Symmetric rank-k update of the `uplo` triangle of `C` (`n x n`):
/// `C := alpha * A * A^T + beta * C` (`'N'`, `A` is `n x k`) or
/// `C := alpha * A^T * A + beta * C` (`'T'`/`'C'`, `A` is `k x n`).
/// The other triangle of `C` is neither read nor written.
///
/// # Safety
/// Pointers valid for the Fortran `DSYRK` interface; `c` writable and not
/// overlapping `a`.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn dsyrk_(
    uplo: *const c_char,
    trans: *const c_char,
    n: *const c_int,
    k: *const c_int,
    alpha: *const c_double,
    a: *const c_double,
    lda: *const c_int,
    beta: *const c_double,
    c: *mut c_double,
    ldc: *const c_int,
) {
    let (u, t) = unsafe { (flag(uplo), flag(trans)) };
    let (n, k, lda, ldc) = unsafe { (int(n), int(k), int(lda), int(ldc)) };
    let notrans = t == b'N';
    let nrowa = if notrans { n } else { k };
    if !is_uplo_flag(u) || !is_trans_flag(t) || n < 0 || k < 0 || lda < max1(nrowa) || ldc < max1(n)
    {
        return;
    }
    let (alpha, beta) = unsafe { (*alpha, *beta) };
    if n == 0 || ((alpha == 0.0 || k == 0) && beta == 1.0) {
        return;
    }
    let (n, k) = (n as usize, k as usize);
    let upper = u == b'U';
    let a = unsafe { Mat::new(a, lda) };
    let c = unsafe { MatMut::new(c, ldc) };
    blas_guard(|| unsafe {
        for j in 0..n {
            let (r0, len) = tri_rows(upper, j, n);
            let cj = c.col_mut(j, r0, len);
            scale_by_beta(beta, cj);
            if alpha == 0.0 || k == 0 {
                continue;
            }
            if notrans {
                for l in 0..k {
                    axpy(alpha * a.at(j, l), a.col(l, r0, len), cj);
                }
            } else {
                let aj = a.col(j, 0, k);
                for (off, cij) in cj.iter_mut().enumerate() {
                    *cij += alpha * dot(a.col(r0 + off, 0, k), aj);
                }
            }
        }
    });
}

/// Symmetric rank-2k update of the `uplo` triangle of `C` (`n x n`):
/// `C := alpha * (A * B^T + B * A^T) + beta * C` (`'N'`, `A`, `B` are
/// `n x k`) or `C := alpha * (A^T * B + B^T * A) + beta * C` (`'T'`/`'C'`,
/// `A`, `B` are `k x n`). The other triangle of `C` is untouched.
///
/// # Safety
/// Pointers valid for the Fortran `DSYR2K` interface; `c` writable and not
/// overlapping `a` or `b`.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn dsyr2k_(
    uplo: *const c_char,
    trans: *const c_char,
    n: *const c_int,
    k: *const c_int,
    alpha: *const c_double,
    a: *const c_double,
    lda: *const c_int,
    b: *const c_double,
    ldb: *const c_int,
    beta: *const c_double,
    c: *mut c_double,
    ldc: *const c_int,
) {
    let (u, t) = unsafe { (flag(uplo), flag(trans)) };
    let (n, k) = unsafe { (int(n), int(k)) };
    let (lda, ldb, ldc) = unsafe { (int(lda), int(ldb), int(ldc)) };
    let notrans = t == b'N';
    let nrowa = if notrans { n } else { k };
    if !is_uplo_flag(u)
        || !is_trans_flag(t)
        || n < 0
        || k < 0
        || lda < max1(nrowa)
        || ldb < max1(nrowa)
        || ldc < max1(n)
    {
        return;
    }
    let (alpha, beta) = unsafe { (*alpha, *beta) };
    if n == 0 || ((alpha == 0.0 || k == 0) && beta == 1.0) {
        return;
    }
    let (n, k) = (n as usize, k as usize);
    let upper = u == b'U';
    let a = unsafe { Mat::new(a, lda) };
    let b = unsafe { Mat::new(b, ldb) };
    let c = unsafe { MatMut::new(c, ldc) };
    blas_guard(|| unsafe {
        for j in 0..n {
            let (r0, len) = tri_rows(upper, j, n);
            let cj = c.col_mut(j, r0, len);
            scale_by_beta(beta, cj);
            if alpha == 0.0 || k == 0 {
                continue;
            }
            if notrans {
                for l in 0..k {
                    axpy(alpha * b.at(j, l), a.col(l, r0, len), cj);
                    axpy(alpha * a.at(j, l), b.col(l, r0, len), cj);
                }
            } else {
                let (aj, bj) = (a.col(j, 0, k), b.col(j, 0, k));
                for (off, cij) in cj.iter_mut().enumerate() {
                    let i = r0 + off;
                    let s1 = dot(a.col(i, 0, k), bj);
                    let s2 = dot(b.col(i, 0, k), aj);
                    *cij += alpha * s1 + alpha * s2;
                }
            }
        }
    });
}
