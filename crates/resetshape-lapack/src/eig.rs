//! Symmetric eigendecomposition: `dsyevr_`.

use std::ffi::{c_char, c_int};

use nalgebra::{DMatrix, SymmetricEigen};

use crate::util::{flag, int, lapack_guard, max1, Mat, MatMut};

/// Iteration budget handed to nalgebra per matrix dimension; exceeding it
/// is reported as `info > 0` (LAPACK: "internal error").
const SWEEPS_PER_DIM: usize = 1000;

/// Eigenvalues and, optionally, eigenvectors of a real symmetric `n x n`
/// matrix `A` (only the `uplo` triangle is read).
///
/// * `jobz`: `'N'` eigenvalues only (`Z` is not referenced), `'V'` also
///   eigenvectors.
/// * `range`: `'A'` all eigenvalues, `'V'` those in the half-open interval
///   `(vl, vu]`, `'I'` the `il`-th through `iu`-th (1-based, ascending).
/// * `m` receives the number found; `w[0..m]` the eigenvalues in ascending
///   order; with `jobz = 'V'`, column `j` of `Z` (`n x m`, leading
///   dimension `ldz`) the orthonormal eigenvector of `w[j]`, and
///   `isuppz[2j]..=isuppz[2j+1]` (1-based) the rows where that column is
///   non-zero.
/// * Workspace: `lwork >= max(1, 26n)`, `liwork >= max(1, 10n)`, as in
///   LAPACK; `lwork = -1` or `liwork = -1` is a query that only writes
///   those sizes to `work[0]`, `iwork[0]`. The workspaces are otherwise not
///   used (the computation allocates internally).
/// * `abstol` is accepted but ignored: the accuracy is that of nalgebra's
///   implicit-shift QR on the tridiagonal form (backward stable,
///   `O(eps * ||A||)` absolute error). `A` is left unchanged (LAPACK only
///   promises to destroy it).
///
/// `info`: `0` on success; `-i` for an illegal argument `i`; `-5` also
/// when the referenced triangle of `A` contains NaN or infinity; `1` if the
/// iteration did not converge; [`crate::INFO_INTERNAL_ERROR`] on an
/// internal error.
///
/// # Safety
/// Pointers valid for the Fortran `DSYEVR` interface (`z` need not be
/// valid beyond one element when `jobz = 'N'`, `isuppz` needs `2 * m`
/// elements when `jobz = 'V'`).
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn dsyevr_(
    jobz: *const c_char,
    range: *const c_char,
    uplo: *const c_char,
    n: *const c_int,
    a: *mut f64,
    lda: *const c_int,
    vl: *const f64,
    vu: *const f64,
    il: *const c_int,
    iu: *const c_int,
    abstol: *const f64,
    m: *mut c_int,
    w: *mut f64,
    z: *mut f64,
    ldz: *const c_int,
    isuppz: *mut c_int,
    work: *mut f64,
    lwork: *const c_int,
    iwork: *mut c_int,
    liwork: *const c_int,
    info: *mut c_int,
) {
    let _ = abstol;
    let (jobz, range, uplo) = unsafe { (flag(jobz), flag(range), flag(uplo)) };
    let (n, lda, ldz) = unsafe { (int(n), int(lda), int(ldz)) };
    let (lwork, liwork) = unsafe { (int(lwork), int(liwork)) };
    unsafe {
        lapack_guard(info, || {
            let wantz = jobz == b'V';
            let lquery = lwork == -1 || liwork == -1;
            if !wantz && jobz != b'N' {
                return -1;
            }
            if !matches!(range, b'A' | b'V' | b'I') {
                return -2;
            }
            if uplo != b'U' && uplo != b'L' {
                return -3;
            }
            if n < 0 {
                return -4;
            }
            if lda < max1(n) {
                return -6;
            }
            let (mut ilv, mut iuv) = (0, 0);
            if range == b'V' && n > 0 && *vu <= *vl {
                return -8;
            }
            if range == b'I' {
                ilv = int(il);
                iuv = int(iu);
                if ilv < 1 || ilv > max1(n) {
                    return -9;
                }
                if iuv < n.min(ilv) || iuv > n {
                    return -10;
                }
            }
            if ldz < 1 || (wantz && ldz < n) {
                return -15;
            }
            let lwmin = max1(26 * n);
            let liwmin = max1(10 * n);
            *work = lwmin as f64;
            *iwork = liwmin;
            if lwork < lwmin && !lquery {
                return -18;
            }
            if liwork < liwmin && !lquery {
                return -20;
            }
            if lquery {
                return 0;
            }
            *m = 0;
            if n == 0 {
                return 0;
            }
            let n = n as usize;
            let av = Mat::new(a, lda);
            let upper = uplo == b'U';
            let sym = DMatrix::from_fn(n, n, |i, j| {
                let (r, c) = if (i <= j) == upper { (i, j) } else { (j, i) };
                av.at(r, c)
            });
            if sym.iter().any(|v| !v.is_finite()) {
                return -5;
            }
            let Some(eig) = SymmetricEigen::try_new(sym, f64::EPSILON, SWEEPS_PER_DIM * n) else {
                return 1;
            };
            let mut order: Vec<usize> = (0..n).collect();
            order.sort_by(|&p, &q| eig.eigenvalues[p].total_cmp(&eig.eigenvalues[q]));
            let selected: Vec<usize> = match range {
                b'A' => order,
                b'V' => {
                    let (lo, hi) = (*vl, *vu);
                    order
                        .into_iter()
                        .filter(|&p| eig.eigenvalues[p] > lo && eig.eigenvalues[p] <= hi)
                        .collect()
                }
                _ => order[(ilv - 1) as usize..iuv as usize].to_vec(),
            };
            let zv = MatMut::new(z, ldz);
            for (col, &p) in selected.iter().enumerate() {
                *w.add(col) = eig.eigenvalues[p];
                if wantz {
                    let v = eig.eigenvectors.column(p);
                    for (i, vi) in v.iter().enumerate() {
                        zv.set(i, col, *vi);
                    }
                    let first = v.iter().position(|x| *x != 0.0).unwrap_or(0);
                    let last = v.iter().rposition(|x| *x != 0.0).unwrap_or(0);
                    *isuppz.add(2 * col) = (first + 1) as c_int;
                    *isuppz.add(2 * col + 1) = (last + 1) as c_int;
                }
            }
            *m = selected.len() as c_int;
            0
        })
    }
}
