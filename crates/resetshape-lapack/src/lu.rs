//! LU factorisation with partial pivoting and solve: `dgesv_`.

use std::ffi::c_int;

use crate::chol::{lower_solve, upper_solve};
use crate::util::{axpy, int, lapack_guard, max1, MatMut};

/// Solves `A X = B` for a general `n x n` matrix `A` via `A = P L U`
/// (partial pivoting). On exit `A` holds `L` (unit diagonal, not stored)
/// and `U`, `ipiv` the 1-based row interchanges (row `i` was swapped with
/// row `ipiv[i]`), and `B` (`n x nrhs`) the solution `X`.
///
/// `info = i > 0` when `U(i,i)` is exactly zero: the factorisation is
/// complete but `X` is not computed (`B` unchanged). `info = -i` for an
/// illegal argument `i`.
///
/// # Safety
/// Pointers valid for the Fortran `DGESV` interface.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn dgesv_(
    n: *const c_int,
    nrhs: *const c_int,
    a: *mut f64,
    lda: *const c_int,
    ipiv: *mut c_int,
    b: *mut f64,
    ldb: *const c_int,
    info: *mut c_int,
) {
    let (n, nrhs, lda, ldb) = unsafe { (int(n), int(nrhs), int(lda), int(ldb)) };
    let a = unsafe { MatMut::new(a, lda) };
    let b = unsafe { MatMut::new(b, ldb) };
    unsafe {
        lapack_guard(info, || {
            if n < 0 {
                return -1;
            }
            if nrhs < 0 {
                return -2;
            }
            if lda < max1(n) {
                return -4;
            }
            if ldb < max1(n) {
                return -7;
            }
            if n == 0 {
                return 0;
            }
            let n = n as usize;
            let ipiv = std::slice::from_raw_parts_mut(ipiv, n);
            let info = getrf(n, a, ipiv);
            if info != 0 {
                return info;
            }
            let nrhs = nrhs as usize;
            for (i, &p) in ipiv.iter().enumerate() {
                b.swap_rows(i, (p - 1) as usize, 0..nrhs);
            }
            for col in 0..nrhs {
                let x = b.col_mut(col, 0, n);
                lower_solve(a, n, x, true);
                upper_solve(a, n, x);
            }
            0
        })
    }
}

/// Right-looking unblocked LU with partial pivoting (`DGETF2` semantics);
/// returns `info`.
///
/// # Safety
/// `a` covers an `n x n` matrix; `ipiv.len() == n`.
unsafe fn getrf(n: usize, a: MatMut, ipiv: &mut [c_int]) -> c_int {
    let mut info = 0;
    unsafe {
        for (j, piv) in ipiv.iter_mut().enumerate() {
            // Pivot: first row with the largest |a(i,j)|, i >= j (IDAMAX).
            let col = a.as_const().col(j, j, n - j);
            let mut p = 0;
            let mut best = col[0].abs();
            for (off, v) in col.iter().enumerate().skip(1) {
                if v.abs() > best {
                    best = v.abs();
                    p = off;
                }
            }
            let p = j + p;
            *piv = (p + 1) as c_int;
            if a.at(p, j) != 0.0 {
                a.swap_rows(j, p, 0..n);
                let pivot = a.at(j, j);
                let below = a.col_mut(j, j + 1, n - j - 1);
                if pivot.abs() >= f64::MIN_POSITIVE {
                    let r = 1.0 / pivot;
                    for v in below.iter_mut() {
                        *v *= r;
                    }
                } else {
                    for v in below.iter_mut() {
                        *v /= pivot;
                    }
                }
            } else if info == 0 {
                info = (j + 1) as c_int;
            }
            for c in j + 1..n {
                let t = -a.at(j, c);
                let src = a.as_const().col(j, j + 1, n - j - 1);
                let dst = a.col_mut(c, j + 1, n - j - 1);
                axpy(t, src, dst);
            }
        }
    }
    info
}
