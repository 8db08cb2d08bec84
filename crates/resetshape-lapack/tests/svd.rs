//! `dgesdd_` / `dgesvd_` through `lapack_sys`'s declarations, called the
//! way clarabel's `SVDEngine` calls them (workspace query, then compute),
//! checked against matrices built as `Q1 diag(sigma) Q2^T` from closed-form
//! orthogonal factors (so the singular values are known), a rank-one
//! `x y^T` (singular value `|x||y|`), and reconstruction/orthogonality.

// Index loops mirror the mathematical definitions in these checks.
#![allow(clippy::needless_range_loop, clippy::too_many_arguments)]

mod common;

use common::*;
use std::ffi::c_int;

use resetshape_lapack as _;

const PAD: f64 = 123.0;

#[test]
fn signatures_match_lapack_sys() {
    let _ = [resetshape_lapack::dgesdd_, lapack_sys::dgesdd_];
    let _ = [resetshape_lapack::dgesvd_, lapack_sys::dgesvd_];
}

/// `m x n` matrix with singular values `sigma` (descending, len min(m,n)).
fn with_singular_values(m: usize, n: usize, sigma: &[f64], rng: &mut Rng) -> M {
    let q1 = orthogonal(m, rng);
    let q2 = orthogonal(n, rng);
    let s = M::from_fn(m, n, |i, j| if i == j { sigma[i] } else { 0.0 });
    q1.mul(&s).mul(&q2.t())
}

struct Bufs {
    a: Vec<f64>,
    s: Vec<f64>,
    u: Vec<f64>,
    vt: Vec<f64>,
    info: c_int,
}

#[derive(Clone, Copy)]
enum Driver {
    Gesdd(u8),
    Gesvd(u8, u8),
}

#[allow(clippy::too_many_arguments)]
fn call(
    d: Driver,
    m: i32,
    n: i32,
    b: &mut Bufs,
    lda: i32,
    ldu: i32,
    ldvt: i32,
    work: &mut [f64],
    lwork: i32,
) {
    let mut iwork = vec![0; 8 * m.min(n).max(1) as usize];
    unsafe {
        match d {
            Driver::Gesdd(j) => lapack_sys::dgesdd_(
                &ch(j),
                &m,
                &n,
                b.a.as_mut_ptr(),
                &lda,
                b.s.as_mut_ptr(),
                b.u.as_mut_ptr(),
                &ldu,
                b.vt.as_mut_ptr(),
                &ldvt,
                work.as_mut_ptr(),
                &lwork,
                iwork.as_mut_ptr(),
                &mut b.info,
            ),
            Driver::Gesvd(ju, jv) => lapack_sys::dgesvd_(
                &ch(ju),
                &ch(jv),
                &m,
                &n,
                b.a.as_mut_ptr(),
                &lda,
                b.s.as_mut_ptr(),
                b.u.as_mut_ptr(),
                &ldu,
                b.vt.as_mut_ptr(),
                &ldvt,
                work.as_mut_ptr(),
                &lwork,
                &mut b.info,
            ),
        }
    }
}

/// Query + compute, as clarabel does. Returns the buffers after the call.
fn run(d: Driver, a: &M, lda: usize, ldu: usize, ucols: usize, ldvt: usize, vtcols: usize) -> Bufs {
    let (m, n) = (a.r, a.c);
    let mn = m.min(n);
    let mut b = Bufs {
        a: a.padded(lda, PAD),
        s: vec![f64::NAN; mn.max(1)],
        u: vec![PAD; ldu * ucols.max(1)],
        vt: vec![PAD; ldvt * vtcols.max(1)],
        info: 12345,
    };
    let (mi, ni, ldai, ldui, ldvti) = (m as i32, n as i32, lda as i32, ldu as i32, ldvt as i32);
    let mut work = vec![1.0];
    let a_before = b.a.clone();
    call(d, mi, ni, &mut b, ldai, ldui, ldvti, &mut work, -1);
    assert_eq!(b.info, 0, "query failed");
    assert!(b.s.iter().all(|x| x.is_nan()), "query computed");
    assert!(same_bits(&b.a, &a_before), "query touched A");
    let lwork = work[0] as i32;
    assert!(lwork >= 1 && work[0] == lwork as f64);
    work.resize(lwork as usize, 0.0);
    call(d, mi, ni, &mut b, ldai, ldui, ldvti, &mut work, lwork);
    b
}

fn check_orthonormal_cols(q: &M, what: &str) {
    let e = q.t().mul(q).max_diff(&M::identity(q.c));
    assert!(e < 1e-13, "{what}: Q^T Q - I = {e:e}");
}

/// Which columns of U / rows of V^T a job yields and where they live.
#[derive(Clone, Copy, PartialEq)]
enum Side {
    None,
    Thin,
    Full,
    InA,
}

fn side(job: u8) -> Side {
    match job {
        b'N' => Side::None,
        b'S' => Side::Thin,
        b'A' => Side::Full,
        _ => Side::InA,
    }
}

fn check_case(d: Driver, a: &M, sigma: &[f64]) {
    let (m, n) = (a.r, a.c);
    let mn = m.min(n);
    let (su, sv) = match d {
        Driver::Gesvd(ju, jv) => (side(ju), side(jv)),
        Driver::Gesdd(b'O') if m >= n => (Side::InA, Side::Full),
        Driver::Gesdd(b'O') => (Side::Full, Side::InA),
        Driver::Gesdd(j) => (side(j), side(j)),
    };
    let lda = m + 2;
    let (ldu, ucols) = match su {
        Side::Full => (m + 1, m),
        _ => (m + 1, mn),
    };
    let (ldvt, vtcols) = match sv {
        Side::Full => (n + 3, n),
        _ => (mn + 3, n),
    };
    let b = run(d, a, lda, ldu, ucols, ldvt, vtcols);
    assert_eq!(b.info, 0);
    for k in 0..mn {
        assert_close(b.s[k], sigma[k], 1e-13 * sigma[0], "singular value");
    }
    assert!(b.s.windows(2).all(|p| p[0] >= p[1]), "not descending");
    let u = match su {
        Side::None => {
            assert!(
                b.u.iter().all(|&x| x == PAD),
                "U written though not requested"
            );
            None
        }
        Side::InA => Some(M::from_padded(&b.a, m, mn, lda)),
        Side::Thin | Side::Full => {
            assert!(
                padding_intact(&b.u, m, ucols, ldu, PAD),
                "U padding written"
            );
            Some(M::from_padded(&b.u, m, ucols, ldu))
        }
    };
    let vt = match sv {
        Side::None => {
            assert!(
                b.vt.iter().all(|&x| x == PAD),
                "VT written though not requested"
            );
            None
        }
        Side::InA => Some(M::from_padded(&b.a, mn, n, lda)),
        Side::Thin | Side::Full => {
            let rows = if sv == Side::Full { n } else { mn };
            assert!(
                padding_intact(&b.vt, rows, n, ldvt, PAD),
                "VT padding written"
            );
            Some(M::from_padded(&b.vt, rows, n, ldvt))
        }
    };
    if su != Side::InA && sv != Side::InA {
        assert!(same_bits(&b.a, &a.padded(lda, PAD)), "A modified");
    }
    if let Some(u) = &u {
        check_orthonormal_cols(u, "U");
    }
    if let Some(vt) = &vt {
        check_orthonormal_cols(&vt.t(), "V");
    }
    if let (Some(u), Some(vt)) = (&u, &vt) {
        let us = M::from_fn(m, mn, |i, k| u.at(i, k) * b.s[k]);
        let rec = us.mul(&vt.rows(0, mn));
        assert!(
            rec.max_diff(a) < 1e-13 * sigma[0],
            "U S V^T != A: {:e}",
            rec.max_diff(a)
        );
    }
    // A single side still determines A's Gram matrices: U^T A A^T U = S^2.
    if let (Some(u), None) = (&u, &vt) {
        let g = u.cols(0, mn).t().mul(a);
        for k in 0..mn {
            let nrm: f64 = (0..n).map(|j| g.at(k, j).powi(2)).sum::<f64>().sqrt();
            assert_close(nrm, b.s[k], 1e-12 * sigma[0], "|u_k^T A| = s_k");
        }
    }
}

fn shapes() -> Vec<(usize, usize, Vec<f64>)> {
    vec![
        (6, 4, vec![5.0, 3.0, 2.0, 0.5]),
        (4, 6, vec![4.0, 2.5, 1.0, 1e-3]),
        (5, 5, vec![9.0, 9.0, 3.0, 1.0, 0.25]),
        (8, 1, vec![2.0]),
        (1, 3, vec![0.75]),
    ]
}

#[test]
fn gesdd_all_jobs_all_shapes() {
    let mut rng = Rng::new(31);
    for (m, n, sigma) in shapes() {
        let a = with_singular_values(m, n, &sigma, &mut rng);
        for &j in b"SANOsano" {
            check_case(Driver::Gesdd(j.to_ascii_uppercase()), &a, &sigma);
        }
    }
}

#[test]
fn gesvd_all_job_pairs_all_shapes() {
    let mut rng = Rng::new(32);
    for (m, n, sigma) in shapes() {
        let a = with_singular_values(m, n, &sigma, &mut rng);
        for &ju in b"ASON" {
            for &jv in b"ASON" {
                if ju == b'O' && jv == b'O' {
                    continue;
                }
                check_case(Driver::Gesvd(ju, jv), &a, &sigma);
            }
        }
    }
}

#[test]
fn rank_one_and_rotation_closed_forms() {
    // x y^T has the single non-zero singular value |x| |y|.
    let x = [1.0, -2.0, 2.0, 4.0, 0.0]; // |x| = 5
    let y = [3.0, 0.0, 4.0, 0.0]; // |y| = 5
    let a = M::from_fn(5, 4, |i, j| x[i] * y[j]);
    for d in [Driver::Gesdd(b'S'), Driver::Gesvd(b'S', b'S')] {
        check_case(d, &a, &[25.0, 0.0, 0.0, 0.0]);
    }
    // 3 R(theta) for a plane rotation: both singular values equal 3.
    let th: f64 = 0.7;
    let r = M::from_rows(&[[th.cos(), -th.sin()], [th.sin(), th.cos()]]).scale(3.0);
    for d in [Driver::Gesdd(b'A'), Driver::Gesvd(b'A', b'A')] {
        check_case(d, &r, &[3.0, 3.0]);
    }
}

#[test]
fn larger_random_matrix() {
    let mut rng = Rng::new(33);
    let (m, n) = (30, 24);
    let sigma: Vec<f64> = (0..n).map(|k| 10.0 * 0.8f64.powi(k as i32)).collect();
    let a = with_singular_values(m, n, &sigma, &mut rng);
    check_case(Driver::Gesdd(b'S'), &a, &sigma);
    check_case(Driver::Gesvd(b'A', b'A'), &a.t(), &sigma);
}

fn info_of(
    d: Driver,
    m: i32,
    n: i32,
    lda: i32,
    ldu: i32,
    ldvt: i32,
    lwork: i32,
    a: Vec<f64>,
) -> c_int {
    let mut b = Bufs {
        a,
        s: vec![0.0; 10],
        u: vec![0.0; 100],
        vt: vec![0.0; 100],
        info: 12345,
    };
    let mut work = vec![0.0; 1000];
    call(d, m, n, &mut b, lda, ldu, ldvt, &mut work, lwork);
    b.info
}

#[test]
fn illegal_arguments_and_non_finite_input() {
    let a = vec![1.0; 100];
    let sd = Driver::Gesdd(b'S');
    assert_eq!(
        info_of(Driver::Gesdd(b'X'), 4, 3, 4, 4, 3, 100, a.clone()),
        -1
    );
    assert_eq!(info_of(sd, -1, 3, 4, 4, 3, 100, a.clone()), -2);
    assert_eq!(info_of(sd, 4, -1, 4, 4, 3, 100, a.clone()), -3);
    assert_eq!(info_of(sd, 4, 3, 3, 4, 3, 100, a.clone()), -5);
    assert_eq!(info_of(sd, 4, 3, 4, 3, 3, 100, a.clone()), -8);
    assert_eq!(info_of(sd, 4, 3, 4, 4, 2, 100, a.clone()), -10);
    assert_eq!(
        info_of(Driver::Gesdd(b'A'), 4, 3, 4, 4, 2, 100, a.clone()),
        -10
    );
    assert_eq!(info_of(sd, 4, 3, 4, 4, 3, 0, a.clone()), -12);
    assert_eq!(info_of(sd, 0, 3, 1, 1, 1, 100, a.clone()), 0);
    let mut nan = a.clone();
    nan[5] = f64::NAN;
    assert_eq!(info_of(sd, 4, 3, 4, 4, 3, 100, nan.clone()), -4);
    let mut inf = a.clone();
    inf[2] = f64::NEG_INFINITY;
    assert_eq!(
        info_of(Driver::Gesdd(b'N'), 4, 3, 4, 1, 1, 100, inf.clone()),
        -4
    );

    let sv = Driver::Gesvd(b'S', b'S');
    assert_eq!(
        info_of(Driver::Gesvd(b'X', b'S'), 4, 3, 4, 4, 3, 100, a.clone()),
        -1
    );
    assert_eq!(
        info_of(Driver::Gesvd(b'S', b'X'), 4, 3, 4, 4, 3, 100, a.clone()),
        -2
    );
    assert_eq!(
        info_of(Driver::Gesvd(b'O', b'O'), 4, 3, 4, 4, 3, 100, a.clone()),
        -2
    );
    assert_eq!(info_of(sv, -1, 3, 4, 4, 3, 100, a.clone()), -3);
    assert_eq!(info_of(sv, 4, -1, 4, 4, 3, 100, a.clone()), -4);
    assert_eq!(info_of(sv, 4, 3, 3, 4, 3, 100, a.clone()), -6);
    assert_eq!(info_of(sv, 4, 3, 4, 3, 3, 100, a.clone()), -9);
    assert_eq!(info_of(sv, 4, 3, 4, 4, 2, 100, a.clone()), -11);
    assert_eq!(info_of(sv, 4, 3, 4, 4, 3, 0, a.clone()), -13);
    assert_eq!(info_of(sv, 4, 3, 4, 4, 3, 100, nan), -5);
    assert_eq!(
        info_of(Driver::Gesvd(b'N', b'N'), 4, 3, 4, 1, 1, 100, inf),
        -5
    );
}
