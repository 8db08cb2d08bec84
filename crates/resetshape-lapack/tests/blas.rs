//! BLAS routines, called through `blas_sys`'s own `extern "C"`
//! declarations (exactly as clarabel's `blas` wrappers do), checked against
//! naive loops on explicitly transposed operands and against the worked
//! examples in clarabel's own unit tests.

// Index loops mirror the mathematical definitions in these checks.
#![allow(clippy::needless_range_loop, clippy::too_many_arguments)]

mod common;

use common::*;
use std::ffi::c_int;

use resetshape_lapack as _;

const PAD: f64 = -777.25;

/// Compile-time check: our definitions have exactly the `blas-sys`
/// signatures (an array literal needs one common fn-pointer type).
macro_rules! same_signature {
    ($($f:ident),*) => {$(
        let _ = [resetshape_lapack::$f, blas_sys::$f];
    )*};
}

#[test]
fn signatures_match_blas_sys() {
    same_signature!(dgemm_, dgemv_, dsymv_, dsyrk_, dsyr2k_);
}

fn op(t: u8, a: &M) -> M {
    if t.eq_ignore_ascii_case(&b'N') {
        a.clone()
    } else {
        a.t()
    }
}

/// Calls `dgemm_` on padded copies; returns the padded C buffer.
#[allow(clippy::too_many_arguments)]
fn call_gemm(
    ta: u8,
    tb: u8,
    m: usize,
    n: usize,
    k: usize,
    alpha: f64,
    a: &M,
    lda: usize,
    b: &M,
    ldb: usize,
    beta: f64,
    c: &[f64],
    ldc: usize,
) -> Vec<f64> {
    let abuf = a.padded(lda, PAD);
    let bbuf = b.padded(ldb, PAD);
    let mut cbuf = c.to_vec();
    let (mi, ni, ki) = (m as c_int, n as c_int, k as c_int);
    let (lda, ldb, ldc) = (lda as c_int, ldb as c_int, ldc as c_int);
    unsafe {
        blas_sys::dgemm_(
            &ch(ta),
            &ch(tb),
            &mi,
            &ni,
            &ki,
            &alpha,
            abuf.as_ptr(),
            &lda,
            bbuf.as_ptr(),
            &ldb,
            &beta,
            cbuf.as_mut_ptr(),
            &ldc,
        );
    }
    assert!(same_bits(&abuf, &a.padded(lda as usize, PAD)), "A modified");
    assert!(same_bits(&bbuf, &b.padded(ldb as usize, PAD)), "B modified");
    cbuf
}

#[test]
fn gemm_all_transposes_padded_against_naive() {
    let mut rng = Rng::new(1);
    for &ta in b"NTCntc" {
        for &tb in b"NTCntc" {
            for &(m, n, k) in &[(3, 4, 5), (5, 2, 1), (1, 1, 1), (4, 4, 7), (6, 3, 9)] {
                let opa = M::random(m, k, &mut rng);
                let opb = M::random(k, n, &mut rng);
                // Stored operands, such that op(stored) == opa / opb.
                let a = op(ta, &opa);
                let b = op(tb, &opb);
                let c0 = M::random(m, n, &mut rng);
                for &(alpha, beta) in &[(1.3, 0.7), (1.0, 1.0), (-0.5, 0.0), (0.0, 2.0)] {
                    let ldc = m + 2;
                    let cbuf = if beta == 0.0 {
                        // beta = 0: C must not be read, NaN must not leak.
                        M::from_fn(m, n, |_, _| f64::NAN).padded(ldc, PAD)
                    } else {
                        c0.padded(ldc, PAD)
                    };
                    let out = call_gemm(
                        ta,
                        tb,
                        m,
                        n,
                        k,
                        alpha,
                        &a,
                        a.r + 3,
                        &b,
                        b.r + 1,
                        beta,
                        &cbuf,
                        ldc,
                    );
                    let mut expect = opa.mul(&opb).scale(alpha);
                    if beta != 0.0 {
                        expect = expect.add(&c0.scale(beta));
                    }
                    let got = M::from_padded(&out, m, n, ldc);
                    assert!(
                        got.max_diff(&expect) < 1e-13,
                        "gemm {}{} {m}x{n}x{k} alpha={alpha} beta={beta}: diff {:e}",
                        ta as char,
                        tb as char,
                        got.max_diff(&expect)
                    );
                    assert!(padding_intact(&out, m, n, ldc, PAD), "C padding written");
                }
            }
        }
    }
}

#[test]
fn gemm_clarabel_examples() {
    // From clarabel's gemm.rs unit test: C = A*B + C, then C = B^T*A^T.
    let (m, n, k) = (2, 4, 3);
    let a = M {
        r: m,
        c: k,
        v: vec![1.0, 4.0, 2.0, 5.0, 3.0, 6.0],
    };
    let b = M {
        r: k,
        c: n,
        v: vec![
            1.0, 5.0, 9.0, 2.0, 6.0, 10.0, 3.0, 7.0, 11.0, 4.0, 8.0, 12.0,
        ],
    };
    let c = vec![2.0, 7.0, 6.0, 2.0, 0.0, 7.0, 4.0, 2.0];
    let out = call_gemm(b'N', b'N', m, n, k, 1.0, &a, m, &b, k, 1.0, &c, m);
    assert_eq!(out, vec![40.0, 90.0, 50.0, 100.0, 50.0, 120.0, 60.0, 130.0]);
    let out = call_gemm(
        b'T',
        b'T',
        n,
        m,
        k,
        1.0,
        &b,
        k,
        &a,
        m,
        0.0,
        &[f64::NAN; 8],
        n,
    );
    assert_eq!(out, vec![38.0, 44.0, 50.0, 56.0, 83.0, 98.0, 113.0, 128.0]);
}

#[test]
fn gemm_edge_cases() {
    let mut rng = Rng::new(2);
    let (m, n) = (3, 2);
    let a = M::random(m, 4, &mut rng);
    let b = M::random(4, n, &mut rng);
    let c0 = M::random(m, n, &mut rng);
    // k = 0: C = beta * C.
    let (a0, b0) = (M::zeros(m, 0), M::zeros(0, n));
    let out = call_gemm(
        b'N',
        b'N',
        m,
        n,
        0,
        2.0,
        &a0,
        m,
        &b0,
        1,
        0.5,
        &c0.padded(m, PAD),
        m,
    );
    assert!(M::from_padded(&out, m, n, m).max_diff(&c0.scale(0.5)) < 1e-15);
    // alpha = 0, beta = 0 on NaN garbage: exact zeros.
    let nan = vec![f64::NAN; m * n];
    let out = call_gemm(b'N', b'N', m, n, 4, 0.0, &a, m, &b, 4, 0.0, &nan, m);
    assert!(out.iter().all(|&x| x == 0.0));
    // m = 0: quick return, C untouched.
    let out = call_gemm(b'N', b'N', 0, n, 4, 1.0, &a, m, &b, 4, 0.0, &nan, 1);
    assert!(same_bits(&out, &nan));
    // Illegal arguments (bad flag, ldc < m): no output written.
    let out = call_gemm(b'X', b'N', m, n, 4, 1.0, &a, m, &b, 4, 0.0, &nan, m);
    assert!(same_bits(&out, &nan));
    let out = call_gemm(b'N', b'N', m, n, 4, 1.0, &a, m, &b, 4, 0.0, &nan, m - 1);
    assert!(same_bits(&out, &nan));
}

/// Strided storage of a logical vector; the gaps hold `PAD`.
fn strided(x: &[f64], inc: i32) -> Vec<f64> {
    let step = inc.unsigned_abs() as usize;
    let mut buf = vec![PAD; 1 + (x.len() - 1) * step + 2];
    for (i, v) in x.iter().enumerate() {
        let pos = if inc > 0 {
            i * step
        } else {
            (x.len() - 1 - i) * step
        };
        buf[pos] = *v;
    }
    buf
}

fn unstrided(buf: &[f64], len: usize, inc: i32) -> Vec<f64> {
    let step = inc.unsigned_abs() as usize;
    (0..len)
        .map(|i| {
            buf[if inc > 0 {
                i * step
            } else {
                (len - 1 - i) * step
            }]
        })
        .collect()
}

fn gaps_intact(buf: &[f64], len: usize, inc: i32) -> bool {
    let step = inc.unsigned_abs() as usize;
    buf.iter()
        .enumerate()
        .all(|(p, x)| (p % step == 0 && p / step < len) || x.to_bits() == PAD.to_bits())
}

#[test]
fn gemv_transposes_and_increments_against_naive() {
    let mut rng = Rng::new(3);
    for &t in b"NTC" {
        for &(m, n) in &[(4, 3), (3, 5), (1, 6), (7, 1)] {
            let a = M::random(m, n, &mut rng);
            let lda = m + 2;
            let abuf = a.padded(lda, PAD);
            let (lenx, leny) = if t == b'N' { (n, m) } else { (m, n) };
            let x: Vec<f64> = (0..lenx).map(|_| rng.uniform()).collect();
            let y0: Vec<f64> = (0..leny).map(|_| rng.uniform()).collect();
            let opa = op(t, &a);
            for &incx in &[1, 2, -1, -3] {
                for &incy in &[1, 3, -1, -2] {
                    for &(alpha, beta) in &[(0.9, 0.0), (1.0, 1.0), (-1.5, 0.5), (0.0, 0.5)] {
                        let xbuf = strided(&x, incx);
                        let mut ybuf = if beta == 0.0 {
                            strided(&vec![f64::NAN; leny], incy)
                        } else {
                            strided(&y0, incy)
                        };
                        let (mi, ni, ldai) = (m as c_int, n as c_int, lda as c_int);
                        unsafe {
                            blas_sys::dgemv_(
                                &ch(t),
                                &mi,
                                &ni,
                                &alpha,
                                abuf.as_ptr(),
                                &ldai,
                                xbuf.as_ptr(),
                                &incx,
                                &beta,
                                ybuf.as_mut_ptr(),
                                &incy,
                            );
                        }
                        let got = unstrided(&ybuf, leny, incy);
                        for i in 0..leny {
                            let mut e = 0.0;
                            for (j, xj) in x.iter().enumerate() {
                                e += opa.at(i, j) * xj;
                            }
                            e *= alpha;
                            if beta != 0.0 {
                                e += beta * y0[i];
                            }
                            assert_close(got[i], e, 1e-14, "gemv");
                        }
                        assert!(gaps_intact(&ybuf, leny, incy), "y gaps written");
                    }
                }
            }
        }
    }
}

#[test]
fn gemv_clarabel_example_and_illegal_increment() {
    // clarabel gemv.rs: A = [1 2 3; 4 5 6], y = 2*A*x + 3*y and with A^T.
    let a = M::from_rows(&[[1., 2., 3.], [4., 5., 6.]]);
    let (m, n, lda, one) = (2, 3, 2, 1);
    let mut y = [-1.0, -2.0];
    unsafe {
        blas_sys::dgemv_(
            &ch(b'N'),
            &m,
            &n,
            &2.0,
            a.v.as_ptr(),
            &lda,
            [1., 2., 3.].as_ptr(),
            &one,
            &3.0,
            y.as_mut_ptr(),
            &one,
        );
    }
    assert_eq!(y, [25.0, 58.0]);
    let mut y = [-1.0, -2.0, -3.0];
    unsafe {
        blas_sys::dgemv_(
            &ch(b'T'),
            &m,
            &n,
            &2.0,
            a.v.as_ptr(),
            &lda,
            [1., 2.].as_ptr(),
            &one,
            &3.0,
            y.as_mut_ptr(),
            &one,
        );
    }
    assert_eq!(y, [15.0, 18.0, 21.0]);
    // incx = 0 is illegal: y untouched.
    let mut y = [f64::NAN; 2];
    unsafe {
        blas_sys::dgemv_(
            &ch(b'N'),
            &m,
            &n,
            &2.0,
            a.v.as_ptr(),
            &lda,
            [1., 2., 3.].as_ptr(),
            &0,
            &0.0,
            y.as_mut_ptr(),
            &one,
        );
    }
    assert!(y.iter().all(|v| v.is_nan()));
}

#[test]
fn symv_reads_only_its_triangle() {
    let mut rng = Rng::new(4);
    for &u in b"ULul" {
        let upper = u.eq_ignore_ascii_case(&b'U');
        for &n in &[1usize, 4, 7] {
            let full = M::random(n, n, &mut rng).symmetrize(true);
            // Stored matrix: the other triangle is NaN garbage.
            let stored = M::from_fn(n, n, |i, j| {
                if i == j || (i < j) == upper {
                    full.at(i, j)
                } else {
                    f64::NAN
                }
            });
            let lda = n + 3;
            let abuf = stored.padded(lda, PAD);
            let x: Vec<f64> = (0..n).map(|_| rng.uniform()).collect();
            let y0: Vec<f64> = (0..n).map(|_| rng.uniform()).collect();
            for &incx in &[1, -2] {
                for &incy in &[1, 2, -1] {
                    for &(alpha, beta) in &[(1.1, 0.0), (0.7, -0.4), (1.0, 1.0)] {
                        let xbuf = strided(&x, incx);
                        let mut ybuf = if beta == 0.0 {
                            strided(&vec![f64::NAN; n], incy)
                        } else {
                            strided(&y0, incy)
                        };
                        let (ni, ldai) = (n as c_int, lda as c_int);
                        unsafe {
                            blas_sys::dsymv_(
                                &ch(u),
                                &ni,
                                &alpha,
                                abuf.as_ptr(),
                                &ldai,
                                xbuf.as_ptr(),
                                &incx,
                                &beta,
                                ybuf.as_mut_ptr(),
                                &incy,
                            );
                        }
                        let got = unstrided(&ybuf, n, incy);
                        for i in 0..n {
                            let mut e = 0.0;
                            for (j, xj) in x.iter().enumerate() {
                                e += full.at(i, j) * xj;
                            }
                            e *= alpha;
                            if beta != 0.0 {
                                e += beta * y0[i];
                            }
                            assert_close(got[i], e, 1e-14, "symv");
                        }
                        assert!(gaps_intact(&ybuf, n, incy));
                    }
                }
            }
        }
    }
}

#[test]
fn symv_clarabel_example() {
    // clarabel symv.rs: y = 2*A*x + 3*y from either triangle.
    for (u, rows) in [
        (b'U', [[1., 2., 4.], [0., 3., 5.], [0., 0., 6.]]),
        (b'L', [[1., 0., 0.], [2., 3., 0.], [4., 5., 6.]]),
    ] {
        let a = M::from_rows(&rows);
        let (n, one) = (3, 1);
        let mut y = [-4., -1., 3.];
        unsafe {
            blas_sys::dsymv_(
                &ch(u),
                &n,
                &2.0,
                a.v.as_ptr(),
                &n,
                [1., -2., 3.].as_ptr(),
                &one,
                &3.0,
                y.as_mut_ptr(),
                &one,
            );
        }
        assert_eq!(y, [6.0, 19.0, 33.0]);
    }
}

/// Checks the `uplo` triangle of `got` (n x n in a padded buffer) against
/// `expect` and that the other triangle and the padding are bit-identical
/// to `before`.
fn check_triangle(got: &[f64], before: &[f64], expect: &M, ldc: usize, upper: bool, what: &str) {
    let n = expect.r;
    for j in 0..n {
        for i in 0..ldc {
            let idx = i + j * ldc;
            if i < n && (i == j || (i < j) == upper) {
                assert_close(got[idx], expect.at(i, j), 1e-13, what);
            } else {
                assert_eq!(
                    got[idx].to_bits(),
                    before[idx].to_bits(),
                    "{what}: ({i},{j}) written"
                );
            }
        }
    }
}

#[test]
fn syrk_all_cases_against_naive() {
    let mut rng = Rng::new(5);
    for &u in b"UL" {
        for &t in b"NTC" {
            for &(n, k) in &[(5, 3), (4, 1), (1, 4), (6, 8)] {
                let upper = u == b'U';
                let a = if t == b'N' {
                    M::random(n, k, &mut rng)
                } else {
                    M::random(k, n, &mut rng)
                };
                let opa = op(t, &a); // n x k
                let lda = a.r + 2;
                let abuf = a.padded(lda, PAD);
                let c0 = M::random(n, n, &mut rng);
                let ldc = n + 1;
                for &(alpha, beta) in &[(1.0, 0.0), (0.8, 1.0), (-2.0, 0.25), (0.0, 0.5)] {
                    // Unreferenced triangle NaN; with beta = 0 all of C NaN.
                    let stored = M::from_fn(n, n, |i, j| {
                        if beta == 0.0 || !(i == j || (i < j) == upper) {
                            f64::NAN
                        } else {
                            c0.at(i, j)
                        }
                    });
                    let before = stored.padded(ldc, PAD);
                    let mut cbuf = before.clone();
                    let (ni, ki, ldai, ldci) = (n as c_int, k as c_int, lda as c_int, ldc as c_int);
                    unsafe {
                        blas_sys::dsyrk_(
                            &ch(u),
                            &ch(t),
                            &ni,
                            &ki,
                            &alpha,
                            abuf.as_ptr(),
                            &ldai,
                            &beta,
                            cbuf.as_mut_ptr(),
                            &ldci,
                        );
                    }
                    let mut expect = opa.mul(&opa.t()).scale(alpha);
                    if beta != 0.0 {
                        expect = expect.add(&c0.scale(beta));
                    }
                    check_triangle(&cbuf, &before, &expect, ldc, upper, "syrk");
                }
            }
        }
    }
}

#[test]
fn syrk_clarabel_examples() {
    // clarabel syrk.rs: A A^T into triu of zeros, then 2 A^T A + C (C = 1).
    let a = M::from_rows(&[[1., 2., 3.], [4., 5., 6.]]);
    let (two, three) = (2, 3);
    let mut c = vec![0.0; 4];
    unsafe {
        blas_sys::dsyrk_(
            &ch(b'U'),
            &ch(b'N'),
            &two,
            &three,
            &1.0,
            a.v.as_ptr(),
            &two,
            &0.0,
            c.as_mut_ptr(),
            &two,
        );
    }
    assert_eq!(
        M { r: 2, c: 2, v: c },
        M::from_rows(&[[14., 32.], [0., 77.]])
    );
    let mut c = vec![1.0; 9];
    unsafe {
        blas_sys::dsyrk_(
            &ch(b'U'),
            &ch(b'T'),
            &three,
            &two,
            &2.0,
            a.v.as_ptr(),
            &two,
            &1.0,
            c.as_mut_ptr(),
            &three,
        );
    }
    assert_eq!(
        M { r: 3, c: 3, v: c },
        M::from_rows(&[[35., 45., 55.], [1., 59., 73.], [1., 1., 91.]])
    );
}

#[test]
fn syr2k_all_cases_against_naive() {
    let mut rng = Rng::new(6);
    for &u in b"UL" {
        for &t in b"NTC" {
            for &(n, k) in &[(5, 3), (3, 1), (1, 2), (6, 7)] {
                let upper = u == b'U';
                let (a, b) = if t == b'N' {
                    (M::random(n, k, &mut rng), M::random(n, k, &mut rng))
                } else {
                    (M::random(k, n, &mut rng), M::random(k, n, &mut rng))
                };
                let (opa, opb) = (op(t, &a), op(t, &b)); // n x k
                let (lda, ldb) = (a.r + 1, a.r + 4);
                let (abuf, bbuf) = (a.padded(lda, PAD), b.padded(ldb, PAD));
                let c0 = M::random(n, n, &mut rng);
                let ldc = n + 2;
                for &(alpha, beta) in &[(1.0, 0.0), (0.6, 1.0), (-1.25, -0.5), (0.0, 0.0)] {
                    let stored = M::from_fn(n, n, |i, j| {
                        if beta == 0.0 || !(i == j || (i < j) == upper) {
                            f64::NAN
                        } else {
                            c0.at(i, j)
                        }
                    });
                    let before = stored.padded(ldc, PAD);
                    let mut cbuf = before.clone();
                    let (ni, ki) = (n as c_int, k as c_int);
                    let (ldai, ldbi, ldci) = (lda as c_int, ldb as c_int, ldc as c_int);
                    unsafe {
                        blas_sys::dsyr2k_(
                            &ch(u),
                            &ch(t),
                            &ni,
                            &ki,
                            &alpha,
                            abuf.as_ptr(),
                            &ldai,
                            bbuf.as_ptr(),
                            &ldbi,
                            &beta,
                            cbuf.as_mut_ptr(),
                            &ldci,
                        );
                    }
                    let mut expect = opa.mul(&opb.t()).add(&opb.mul(&opa.t())).scale(alpha);
                    if beta != 0.0 {
                        expect = expect.add(&c0.scale(beta));
                    }
                    check_triangle(&cbuf, &before, &expect, ldc, upper, "syr2k");
                }
            }
        }
    }
}

#[test]
fn syr2k_clarabel_example() {
    // clarabel syr2k.rs: C = 2 (A B^T + B A^T) + I, upper triangle only.
    let a = M::from_rows(&[[1., -5.], [-4., 3.], [2., 6.]]);
    let b = M::from_rows(&[[4., 5.], [2., -2.], [-3., -2.]]);
    let mut c = M::identity(3).v;
    let (n, k) = (3, 2);
    unsafe {
        blas_sys::dsyr2k_(
            &ch(b'U'),
            &ch(b'N'),
            &n,
            &k,
            &2.0,
            a.v.as_ptr(),
            &n,
            b.v.as_ptr(),
            &n,
            &1.0,
            c.as_mut_ptr(),
            &n,
        );
    }
    assert_eq!(
        M { r: 3, c: 3, v: c },
        M::from_rows(&[[-83., 22., 90.], [0., -55., -4.], [0., 0., -71.]])
    );
}
