//! `dpotrf_`, `dpotrs_`, `dgesv_` through `lapack_sys`'s declarations,
//! checked against closed forms (factors chosen first, Hilbert matrices,
//! clarabel's worked examples) and residuals computed with naive loops.

// Index loops mirror the mathematical definitions in these checks.
#![allow(clippy::needless_range_loop, clippy::too_many_arguments)]

mod common;

use common::*;
use std::ffi::c_int;

use resetshape_lapack as _;

const PAD: f64 = 31.5;

macro_rules! same_signature {
    ($($f:ident),*) => {$(
        let _ = [resetshape_lapack::$f, lapack_sys::$f];
    )*};
}

#[test]
fn signatures_match_lapack_sys() {
    same_signature!(dpotrf_, dpotrs_, dgesv_);
}

fn potrf(uplo: u8, n: usize, buf: &mut [f64], lda: usize) -> c_int {
    let (ni, ldai) = (n as c_int, lda as c_int);
    let mut info = 12345;
    unsafe { lapack_sys::dpotrf_(&ch(uplo), &ni, buf.as_mut_ptr(), &ldai, &mut info) };
    info
}

fn potrs(
    uplo: u8,
    n: usize,
    nrhs: usize,
    a: &[f64],
    lda: usize,
    b: &mut [f64],
    ldb: usize,
) -> c_int {
    let (ni, nr, ldai, ldbi) = (n as c_int, nrhs as c_int, lda as c_int, ldb as c_int);
    let mut info = 12345;
    unsafe {
        lapack_sys::dpotrs_(
            &ch(uplo),
            &ni,
            &nr,
            a.as_ptr(),
            &ldai,
            b.as_mut_ptr(),
            &ldbi,
            &mut info,
        )
    };
    info
}

/// Stored copy of symmetric `a` whose unreferenced triangle is NaN.
fn one_triangle(a: &M, upper: bool) -> M {
    M::from_fn(a.r, a.c, |i, j| {
        if i == j || (i < j) == upper {
            a.at(i, j)
        } else {
            f64::NAN
        }
    })
}

#[test]
fn potrf_recovers_a_known_factor_padded_both_triangles() {
    // A = L0 L0^T with a chosen L0 (positive diagonal, so the factor is
    // unique and must be L0 itself). Integer entries: A is exact.
    #[rustfmt::skip]
    let l0 = M::from_rows(&[
        [2., 0., 0., 0., 0.],
        [1., 3., 0., 0., 0.],
        [-1., 2., 1., 0., 0.],
        [0., -2., 4., 2., 0.],
        [3., 1., -1., 1., 5.],
    ]);
    let a = l0.mul(&l0.t());
    let (n, lda) = (5, 8);
    for (uplo, upper) in [(b'L', false), (b'U', true), (b'l', false), (b'u', true)] {
        let stored = one_triangle(&a, upper);
        let before = stored.padded(lda, PAD);
        let mut buf = before.clone();
        assert_eq!(potrf(uplo, n, &mut buf, lda), 0);
        let want = if upper { l0.t() } else { l0.clone() };
        for j in 0..n {
            for i in 0..lda {
                let idx = i + j * lda;
                if i < n && (i == j || (i < j) == upper) {
                    assert_close(buf[idx], want.at(i, j), 1e-14, "factor entry");
                } else {
                    assert_eq!(
                        buf[idx].to_bits(),
                        before[idx].to_bits(),
                        "({i},{j}) touched"
                    );
                }
            }
        }
    }
}

#[test]
fn potrf_random_spd_reconstructs() {
    let mut rng = Rng::new(11);
    for &n in &[1usize, 4, 12, 30] {
        let b = M::random(n, n, &mut rng);
        let a = b.mul(&b.t()).add(&M::identity(n).scale(n as f64 * 0.1));
        for &upper in &[false, true] {
            let lda = n + 1;
            let mut buf = a.padded(lda, PAD);
            assert_eq!(potrf(if upper { b'U' } else { b'L' }, n, &mut buf, lda), 0);
            let f = M::from_padded(&buf, n, n, lda);
            let tri = M::from_fn(n, n, |i, j| {
                if i == j || (i < j) == upper {
                    f.at(i, j)
                } else {
                    0.0
                }
            });
            let rec = if upper {
                tri.t().mul(&tri)
            } else {
                tri.mul(&tri.t())
            };
            assert!(
                rec.max_diff(&a) < 1e-13 * a.max_abs(),
                "n={n}: {:e}",
                rec.max_diff(&a)
            );
        }
    }
}

#[test]
fn potrf_reports_first_non_positive_leading_minor() {
    // Leading minors 4, 4, -12: order 3 is the first that is not PD.
    let a = M::from_rows(&[
        [4., 2., 2., 0.],
        [2., 2., 3., 0.],
        [2., 3., 2., 0.],
        [0., 0., 0., 1.],
    ]);
    for uplo in [b'U', b'L'] {
        let mut buf = a.v.clone();
        assert_eq!(potrf(uplo, 4, &mut buf, 4), 3);
    }
    // Positive semidefinite but singular: minor of order 2 is zero.
    let a = M::from_rows(&[
        [1., 1., 0., 0.],
        [1., 1., 0., 0.],
        [0., 0., 1., 0.],
        [0., 0., 0., 1.],
    ]);
    for uplo in [b'U', b'L'] {
        assert_eq!(potrf(uplo, 4, &mut a.v.clone(), 4), 2);
    }
    // Negative and NaN leading entry.
    assert_eq!(potrf(b'L', 1, &mut [-1.0], 1), 1);
    assert_eq!(potrf(b'U', 2, &mut [f64::NAN, 0.0, 0.0, 1.0], 2), 1);
}

#[test]
fn potrf_illegal_arguments() {
    let mut buf = vec![1.0; 16];
    assert_eq!(potrf(b'X', 4, &mut buf, 4), -1);
    let (n, lda, mut info) = (-1, 4, 0);
    unsafe { lapack_sys::dpotrf_(&ch(b'U'), &n, buf.as_mut_ptr(), &lda, &mut info) };
    assert_eq!(info, -2);
    assert_eq!(potrf(b'U', 4, &mut buf, 3), -4);
    assert!(buf.iter().all(|&x| x == 1.0), "A touched on error");
    assert_eq!(potrf(b'U', 0, &mut buf, 1), 0);
}

#[test]
fn potrs_clarabel_example_and_random_residuals() {
    // clarabel cholesky.rs 4x4 example: S X = B with integer X.
    let s = M::from_rows(&[
        [10., 2., 3., 1.],
        [2., 8., 0., 3.],
        [3., 0., 6., 2.],
        [1., 3., 2., 9.],
    ]);
    let x = M::from_rows(&[[1., 2.], [2., 3.], [3., 1.], [4., 2.]]);
    let b = M::from_rows(&[[27., 31.], [30., 34.], [29., 16.], [49., 31.]]);
    for uplo in [b'L', b'U'] {
        let mut f = s.v.clone();
        assert_eq!(potrf(uplo, 4, &mut f, 4), 0);
        let ldb = 6;
        let mut bb = b.padded(ldb, PAD);
        assert_eq!(potrs(uplo, 4, 2, &f, 4, &mut bb, ldb), 0);
        assert!(M::from_padded(&bb, 4, 2, ldb).max_diff(&x) < 1e-13);
        assert!(padding_intact(&bb, 4, 2, ldb, PAD));
    }
    let mut rng = Rng::new(12);
    for &(n, nrhs) in &[(7usize, 3usize), (20, 1), (1, 2)] {
        let g = M::random(n, n, &mut rng);
        let a = g.mul(&g.t()).add(&M::identity(n));
        let x0 = M::random(n, nrhs, &mut rng);
        let b = a.mul(&x0);
        for uplo in [b'U', b'L'] {
            let lda = n + 2;
            let mut f = a.padded(lda, PAD);
            assert_eq!(potrf(uplo, n, &mut f, lda), 0);
            let ldb = n + 5;
            let mut bb = b.padded(ldb, PAD);
            assert_eq!(potrs(uplo, n, nrhs, &f, lda, &mut bb, ldb), 0);
            let xs = M::from_padded(&bb, n, nrhs, ldb);
            let resid = a.mul(&xs).sub(&b).max_abs();
            assert!(resid < 1e-12 * b.max_abs().max(1.0), "residual {resid:e}");
        }
    }
}

#[test]
fn potrs_hilbert_matrix() {
    // H x = H * 1 has the solution x = 1; cond(H_6) ~ 1.5e7.
    let n = 6;
    let h = hilbert(n);
    let b = h.mul(&M::from_fn(n, 1, |_, _| 1.0));
    for uplo in [b'U', b'L'] {
        let mut f = h.v.clone();
        assert_eq!(potrf(uplo, n, &mut f, n), 0);
        let mut x = b.v.clone();
        assert_eq!(potrs(uplo, n, 1, &f, n, &mut x, n), 0);
        for xi in &x {
            assert_close(*xi, 1.0, 1e-8, "Hilbert solve");
        }
    }
}

#[test]
fn potrs_illegal_arguments() {
    let a = vec![1.0; 9];
    let mut b = vec![2.0; 9];
    assert_eq!(potrs(b'Q', 3, 1, &a, 3, &mut b, 3), -1);
    let (n, nrhs, l3, mut info) = (-2, 1, 3, 0);
    unsafe {
        lapack_sys::dpotrs_(
            &ch(b'U'),
            &n,
            &nrhs,
            a.as_ptr(),
            &l3,
            b.as_mut_ptr(),
            &l3,
            &mut info,
        )
    };
    assert_eq!(info, -2);
    let (n, nrhs) = (3, -1);
    unsafe {
        lapack_sys::dpotrs_(
            &ch(b'U'),
            &n,
            &nrhs,
            a.as_ptr(),
            &l3,
            b.as_mut_ptr(),
            &l3,
            &mut info,
        )
    };
    assert_eq!(info, -3);
    assert_eq!(potrs(b'U', 3, 1, &a, 2, &mut b, 3), -5);
    assert_eq!(potrs(b'U', 3, 1, &a, 3, &mut b, 2), -7);
    assert!(b.iter().all(|&x| x == 2.0));
}

fn gesv(
    n: usize,
    nrhs: usize,
    a: &mut [f64],
    lda: usize,
    ipiv: &mut [c_int],
    b: &mut [f64],
    ldb: usize,
) -> c_int {
    let (ni, nr, ldai, ldbi) = (n as c_int, nrhs as c_int, lda as c_int, ldb as c_int);
    let mut info = 12345;
    unsafe {
        lapack_sys::dgesv_(
            &ni,
            &nr,
            a.as_mut_ptr(),
            &ldai,
            ipiv.as_mut_ptr(),
            b.as_mut_ptr(),
            &ldbi,
            &mut info,
        )
    };
    info
}

#[test]
fn gesv_clarabel_example() {
    // clarabel lu.rs: exact integer solution.
    let mut a = M::from_rows(&[[3., 2., 4.], [2., 0., 2.], [4., 2., 3.]]).v;
    let mut b = M::from_rows(&[[-5., 13.], [-2., 4.], [-2., 9.]]).v;
    let x = M::from_rows(&[[1., -1.], [0., 2.], [-2., 3.]]);
    let mut ipiv = [0; 3];
    assert_eq!(gesv(3, 2, &mut a, 3, &mut ipiv, &mut b, 3), 0);
    assert!(M { r: 3, c: 2, v: b }.max_diff(&x) < 1e-14);
}

#[test]
fn gesv_random_padded_and_plu_reconstruction() {
    let mut rng = Rng::new(13);
    for &(n, nrhs) in &[(7usize, 2usize), (1, 1), (25, 4)] {
        let a = M::random(n, n, &mut rng);
        let x0 = M::random(n, nrhs, &mut rng);
        let b = a.mul(&x0);
        let (lda, ldb) = (n + 3, n + 1);
        let mut abuf = a.padded(lda, PAD);
        let mut bbuf = b.padded(ldb, PAD);
        let mut ipiv = vec![0; n];
        assert_eq!(gesv(n, nrhs, &mut abuf, lda, &mut ipiv, &mut bbuf, ldb), 0);
        assert!(padding_intact(&abuf, n, n, lda, PAD) && padding_intact(&bbuf, n, nrhs, ldb, PAD));
        let xs = M::from_padded(&bbuf, n, nrhs, ldb);
        let resid = a.mul(&xs).sub(&b).max_abs();
        assert!(resid < 1e-12, "residual {resid:e}");
        // P A = L U with the interchanges applied in order.
        let lu = M::from_padded(&abuf, n, n, lda);
        let l = M::from_fn(n, n, |i, j| {
            if i == j {
                1.0
            } else if i > j {
                lu.at(i, j)
            } else {
                0.0
            }
        });
        let u = M::from_fn(n, n, |i, j| if i <= j { lu.at(i, j) } else { 0.0 });
        let mut pa = a.clone();
        for (i, &p) in ipiv.iter().enumerate() {
            assert!(p >= 1 && p as usize <= n && p as usize > i);
            let p = p as usize - 1;
            for j in 0..n {
                let t = pa.at(i, j);
                pa.set(i, j, pa.at(p, j));
                pa.set(p, j, t);
            }
        }
        assert!(l.mul(&u).max_diff(&pa) < 1e-13);
        assert!(
            l.max_abs() <= 1.0 + 1e-15,
            "partial pivoting bounds |L| by 1"
        );
    }
}

#[test]
fn gesv_hilbert_and_singular() {
    let n = 6;
    let h = hilbert(n);
    let b = h.mul(&M::from_fn(n, 1, |_, _| 1.0));
    let (mut a, mut x, mut ipiv) = (h.v.clone(), b.v.clone(), vec![0; n]);
    assert_eq!(gesv(n, 1, &mut a, n, &mut ipiv, &mut x, n), 0);
    for xi in &x {
        assert_close(*xi, 1.0, 1e-8, "Hilbert LU solve");
    }
    // Row 0 = row 1 / 2: elimination gives an exactly zero U(3,3).
    let mut a = M::from_rows(&[[1., 2., 3.], [2., 4., 6.], [1., 1., 1.]]).v;
    let mut b = vec![7.0; 3];
    let mut ipiv = [0; 3];
    assert_eq!(gesv(3, 1, &mut a, 3, &mut ipiv, &mut b, 3), 3);
    assert_eq!(b, vec![7.0; 3], "B must be left alone when U is singular");
}

#[test]
fn gesv_illegal_arguments() {
    let mut a = vec![1.0; 9];
    let mut b = vec![1.0; 3];
    let mut ipiv = [0; 3];
    let (l3, one, mut info) = (3, 1, 0);
    let neg = -1;
    unsafe {
        lapack_sys::dgesv_(
            &neg,
            &one,
            a.as_mut_ptr(),
            &l3,
            ipiv.as_mut_ptr(),
            b.as_mut_ptr(),
            &l3,
            &mut info,
        )
    };
    assert_eq!(info, -1);
    unsafe {
        lapack_sys::dgesv_(
            &l3,
            &neg,
            a.as_mut_ptr(),
            &l3,
            ipiv.as_mut_ptr(),
            b.as_mut_ptr(),
            &l3,
            &mut info,
        )
    };
    assert_eq!(info, -2);
    assert_eq!(gesv(3, 1, &mut a, 2, &mut ipiv, &mut b, 3), -4);
    assert_eq!(gesv(3, 1, &mut a, 3, &mut ipiv, &mut b, 2), -7);
    assert_eq!(gesv(0, 1, &mut a, 1, &mut ipiv, &mut b, 1), 0);
}
