//! Singular value decomposition: `dgesdd_`, `dgesvd_`.
//!
//! Both routines share one implementation (nalgebra's Golub–Kahan
//! bidiagonalisation with implicit-shift QR); they differ only in their
//! argument conventions, which are reproduced exactly.

use std::ffi::{c_char, c_int};

use nalgebra::{DMatrix, QR, SVD};

use crate::util::{flag, int, lapack_guard, max1, MatMut};

/// Iteration budget handed to nalgebra per singular value.
const SWEEPS_PER_DIM: usize = 1000;

/// What to compute for one side (`U` or `V^T`) and where to put it.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Job {
    /// Not computed.
    None,
    /// The leading `min(m, n)` vectors into the dedicated array.
    Thin,
    /// All vectors (square orthogonal matrix) into the dedicated array.
    Full,
    /// The leading `min(m, n)` vectors overwrite `A`.
    OverwriteA,
}

fn job_from_flag(c: u8) -> Option<Job> {
    match c {
        b'N' => Some(Job::None),
        b'S' => Some(Job::Thin),
        b'A' => Some(Job::Full),
        b'O' => Some(Job::OverwriteA),
        _ => None,
    }
}

fn size_to_work(x: i64) -> f64 {
    x.clamp(1, i32::MAX as i64) as f64
}

/// Returns an orthonormal basis (`p x (p - r)`) of the orthogonal
/// complement of the range of `q` (`p x r`, orthonormal columns), from the
/// full Householder `Q` of `q`'s QR factorisation.
fn orthonormal_complement(q: &DMatrix<f64>) -> DMatrix<f64> {
    let (p, r) = q.shape();
    let qr = QR::new(q.clone());
    let mut qt = DMatrix::<f64>::identity(p, p);
    qr.q_tr_mul(&mut qt);
    qt.transpose().columns(r, p - r).into_owned()
}

/// Everything both drivers need after argument checking.
struct SvdCall {
    m: usize,
    n: usize,
    a: MatMut,
    s: *mut f64,
    u: MatMut,
    vt: MatMut,
    job_u: Job,
    job_vt: Job,
    /// `info` to report when `A` contains NaN or infinity.
    nonfinite_info: c_int,
    /// `info` to report when the iteration does not converge.
    noconv_info: c_int,
}

impl SvdCall {
    /// # Safety
    /// The pointers must be valid for the shapes implied by the jobs.
    unsafe fn run(self) -> c_int {
        let SvdCall {
            m,
            n,
            a,
            s,
            u,
            vt,
            job_u,
            job_vt,
            nonfinite_info,
            noconv_info,
        } = self;
        let mn = m.min(n);
        let av = a.as_const();
        let mat = DMatrix::from_fn(m, n, |i, j| unsafe { av.at(i, j) });
        if mat.iter().any(|v| !v.is_finite()) {
            return nonfinite_info;
        }
        let want_u = job_u != Job::None;
        let want_vt = job_vt != Job::None;
        let Some(svd) = SVD::try_new(mat, want_u, want_vt, f64::EPSILON, SWEEPS_PER_DIM * mn)
        else {
            return noconv_info;
        };
        // `try_new` already sorts in descending order; re-establish it
        // here so the output contract does not hinge on that detail.
        let mut order: Vec<usize> = (0..mn).collect();
        order.sort_by(|&p, &q| svd.singular_values[q].total_cmp(&svd.singular_values[p]));
        unsafe {
            for (k, &p) in order.iter().enumerate() {
                *s.add(k) = svd.singular_values[p];
            }
        }
        if let Some(uu) = svd.u.as_ref() {
            // Columns of U in the chosen order (m x mn).
            let thin = DMatrix::from_fn(m, mn, |i, k| uu[(i, order[k])]);
            let dst = if job_u == Job::OverwriteA { a } else { u };
            unsafe {
                for k in 0..mn {
                    for i in 0..m {
                        dst.set(i, k, thin[(i, k)]);
                    }
                }
                if job_u == Job::Full && m > mn {
                    let comp = orthonormal_complement(&thin);
                    for k in 0..m - mn {
                        for i in 0..m {
                            dst.set(i, mn + k, comp[(i, k)]);
                        }
                    }
                }
            }
        }
        if let Some(vv) = svd.v_t.as_ref() {
            // Rows of V^T in the chosen order (mn x n).
            let thin = DMatrix::from_fn(mn, n, |k, j| vv[(order[k], j)]);
            let dst = if job_vt == Job::OverwriteA { a } else { vt };
            unsafe {
                for j in 0..n {
                    for k in 0..mn {
                        dst.set(k, j, thin[(k, j)]);
                    }
                }
                if job_vt == Job::Full && n > mn {
                    let comp = orthonormal_complement(&thin.transpose());
                    for j in 0..n {
                        for k in 0..n - mn {
                            dst.set(mn + k, j, comp[(j, k)]);
                        }
                    }
                }
            }
        }
        0
    }
}

/// SVD `A = U * diag(s) * V^T` of a general `m x n` matrix (the
/// divide-and-conquer driver's interface). `s` receives the `min(m, n)`
/// singular values in descending order.
///
/// * `jobz = 'A'`: all of `U` (`m x m`) and `V^T` (`n x n`);
///   `'S'`: the leading `min(m,n)` columns of `U` and rows of `V^T`;
///   `'O'`: like `'S'`, but if `m >= n` `U` overwrites `A` and `V^T` goes
///   to `vt`, otherwise `U` goes to `u` (`m x m`) and `V^T` overwrites `A`;
///   `'N'`: singular values only.
/// * `lwork = -1` is a workspace query: `work[0]` receives LAPACK's
///   documented minimum for the job and nothing else is done. The
///   workspaces `work`, `iwork` are otherwise unused; any `lwork >= 1` is
///   accepted.
/// * Except for `'O'`, `A` is left unchanged.
///
/// `info`: `0` success; `-i` illegal argument `i`; `-4` also when `A`
/// contains NaN (as in LAPACK) or infinity; `1` no convergence;
/// [`crate::INFO_INTERNAL_ERROR`] internal error.
///
/// # Safety
/// Pointers valid for the Fortran `DGESDD` interface.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn dgesdd_(
    jobz: *const c_char,
    m: *const c_int,
    n: *const c_int,
    a: *mut f64,
    lda: *const c_int,
    s: *mut f64,
    u: *mut f64,
    ldu: *const c_int,
    vt: *mut f64,
    ldvt: *const c_int,
    work: *mut f64,
    lwork: *const c_int,
    iwork: *mut c_int,
    info: *mut c_int,
) {
    let _ = iwork;
    let jobz = unsafe { flag(jobz) };
    let (m, n, lda) = unsafe { (int(m), int(n), int(lda)) };
    let (ldu, ldvt, lwork) = unsafe { (int(ldu), int(ldvt), int(lwork)) };
    unsafe {
        lapack_guard(info, || {
            let Some(job) = job_from_flag(jobz) else {
                return -1;
            };
            if m < 0 {
                return -2;
            }
            if n < 0 {
                return -3;
            }
            if lda < max1(m) {
                return -5;
            }
            let mn = m.min(n);
            let (wntqa, wntqs, wntqo) =
                (job == Job::Full, job == Job::Thin, job == Job::OverwriteA);
            if ldu < 1 || ((wntqa || wntqs) && ldu < m) || (wntqo && m < n && ldu < m) {
                return -8;
            }
            if ldvt < 1
                || (wntqa && ldvt < n)
                || (wntqs && ldvt < mn)
                || (wntqo && m >= n && ldvt < n)
            {
                return -10;
            }
            let (mn64, mx64) = (mn as i64, m.max(n) as i64);
            let size = if mn == 0 {
                1
            } else {
                match job {
                    Job::None => 3 * mn64 + mx64.max(7 * mn64),
                    Job::OverwriteA => 3 * mn64 + mx64.max(5 * mn64 * mn64 + 4 * mn64),
                    Job::Thin => 4 * mn64 * mn64 + 7 * mn64,
                    Job::Full => 4 * mn64 * mn64 + 6 * mn64 + mx64,
                }
            };
            *work = size_to_work(size);
            if lwork == -1 {
                return 0;
            }
            if lwork < 1 {
                return -12;
            }
            if mn == 0 {
                return 0;
            }
            // Where U and V^T go for each job (see the doc comment).
            let (job_u, job_vt) = match job {
                Job::OverwriteA if m >= n => (Job::OverwriteA, Job::Thin),
                Job::OverwriteA => (Job::Full, Job::OverwriteA),
                other => (other, other),
            };
            let info = SvdCall {
                m: m as usize,
                n: n as usize,
                a: MatMut::new(a, lda),
                s,
                u: MatMut::new(u, ldu),
                vt: MatMut::new(vt, ldvt),
                job_u,
                job_vt,
                nonfinite_info: -4,
                noconv_info: 1,
            }
            .run();
            *work = size_to_work(size);
            info
        })
    }
}

/// SVD `A = U * diag(s) * V^T` of a general `m x n` matrix (the QR
/// driver's interface). `jobu` / `jobvt` independently select
/// `'A'` (all `m` columns of `U` / `n` rows of `V^T`), `'S'` (the leading
/// `min(m,n)`), `'O'` (the leading `min(m,n)` overwrite `A`; not both) or
/// `'N'` (none). `s` receives the singular values in descending order.
///
/// `lwork = -1` is a workspace query writing LAPACK's documented minimum
/// `max(1, 3*min(m,n) + max(m,n), 5*min(m,n))` to `work[0]`; otherwise the
/// workspace is unused and any `lwork >= 1` is accepted. Unless a job is
/// `'O'`, `A` is left unchanged.
///
/// `info`: `0` success; `-i` illegal argument `i`; `-5` also when `A`
/// contains NaN or infinity; `max(1, min(m,n) - 1)` no convergence;
/// [`crate::INFO_INTERNAL_ERROR`] internal error.
///
/// # Safety
/// Pointers valid for the Fortran `DGESVD` interface.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn dgesvd_(
    jobu: *const c_char,
    jobvt: *const c_char,
    m: *const c_int,
    n: *const c_int,
    a: *mut f64,
    lda: *const c_int,
    s: *mut f64,
    u: *mut f64,
    ldu: *const c_int,
    vt: *mut f64,
    ldvt: *const c_int,
    work: *mut f64,
    lwork: *const c_int,
    info: *mut c_int,
) {
    let (jobu, jobvt) = unsafe { (flag(jobu), flag(jobvt)) };
    let (m, n, lda) = unsafe { (int(m), int(n), int(lda)) };
    let (ldu, ldvt, lwork) = unsafe { (int(ldu), int(ldvt), int(lwork)) };
    unsafe {
        lapack_guard(info, || {
            let Some(job_u) = job_from_flag(jobu) else {
                return -1;
            };
            let job_vt = match job_from_flag(jobvt) {
                Some(j) if !(j == Job::OverwriteA && job_u == Job::OverwriteA) => j,
                _ => return -2,
            };
            if m < 0 {
                return -3;
            }
            if n < 0 {
                return -4;
            }
            if lda < max1(m) {
                return -6;
            }
            let mn = m.min(n);
            if ldu < 1 || (matches!(job_u, Job::Full | Job::Thin) && ldu < m) {
                return -9;
            }
            if ldvt < 1 || (job_vt == Job::Full && ldvt < n) || (job_vt == Job::Thin && ldvt < mn) {
                return -11;
            }
            let (mn64, mx64) = (mn as i64, m.max(n) as i64);
            let size = (3 * mn64 + mx64).max(5 * mn64);
            *work = size_to_work(size);
            if lwork == -1 {
                return 0;
            }
            if lwork < 1 {
                return -13;
            }
            if mn == 0 {
                return 0;
            }
            let info = SvdCall {
                m: m as usize,
                n: n as usize,
                a: MatMut::new(a, lda),
                s,
                u: MatMut::new(u, ldu),
                vt: MatMut::new(vt, ldvt),
                job_u,
                job_vt,
                nonfinite_info: -5,
                noconv_info: (mn - 1).max(1),
            }
            .run();
            *work = size_to_work(size);
            info
        })
    }
}
