//! `dsyevr_` through `lapack_sys`'s declaration, called the way clarabel's
//! `EigEngine` calls it (workspace query first, then the computation), and
//! checked against closed-form spectra: `tridiag(-1, 2, -1)` (eigenvalues
//! `2 - 2 cos(k pi/(n+1))`, sine eigenvectors) and `Q diag(lambda) Q^T`
//! with a Householder `Q`, plus residuals `A z = lambda z`, `Z^T Z = I`.

// Index loops mirror the mathematical definitions in these checks.
#![allow(clippy::needless_range_loop, clippy::too_many_arguments)]

mod common;

use common::*;
use std::ffi::c_int;

use resetshape_lapack as _;

const PAD: f64 = -5.5;

#[test]
fn signature_matches_lapack_sys() {
    let _ = [resetshape_lapack::dsyevr_, lapack_sys::dsyevr_];
}

struct Out {
    info: c_int,
    m: c_int,
    w: Vec<f64>,
    z: Vec<f64>,
    isuppz: Vec<c_int>,
    a_after: Vec<f64>,
}

/// One call with explicit workspace sizes (`lwork`, `liwork` may be -1).
#[allow(clippy::too_many_arguments)]
fn syevr_raw(
    jobz: u8,
    range: u8,
    uplo: u8,
    n: i32,
    a: &[f64],
    lda: i32,
    (vl, vu, il, iu): (f64, f64, i32, i32),
    z: Vec<f64>,
    ldz: i32,
    lwork: i32,
    liwork: i32,
    work: &mut Vec<f64>,
    iwork: &mut Vec<c_int>,
) -> Out {
    let mut a = a.to_vec();
    let nn = n.max(1) as usize;
    let mut w = vec![f64::NAN; nn];
    let mut z = z;
    let mut isuppz = vec![-7; 2 * nn];
    let (mut m, mut info) = (-3, 12345);
    unsafe {
        lapack_sys::dsyevr_(
            &ch(jobz),
            &ch(range),
            &ch(uplo),
            &n,
            a.as_mut_ptr(),
            &lda,
            &vl,
            &vu,
            &il,
            &iu,
            &-1.0,
            &mut m,
            w.as_mut_ptr(),
            z.as_mut_ptr(),
            &ldz,
            isuppz.as_mut_ptr(),
            work.as_mut_ptr(),
            &lwork,
            iwork.as_mut_ptr(),
            &liwork,
            &mut info,
        );
    }
    Out {
        info,
        m,
        w,
        z,
        isuppz,
        a_after: a,
    }
}

/// clarabel's two-phase protocol: query with lwork = liwork = -1 on
/// one-element workspaces, resize to the answers, compute.
#[allow(clippy::too_many_arguments)]
fn syevr(
    jobz: u8,
    range: u8,
    uplo: u8,
    n: usize,
    a: &[f64],
    lda: usize,
    sel: (f64, f64, i32, i32),
    z: Vec<f64>,
    ldz: usize,
) -> Out {
    let (n, lda, ldz) = (n as i32, lda as i32, ldz as i32);
    let mut work = vec![1.0];
    let mut iwork = vec![1];
    let q = syevr_raw(
        jobz,
        range,
        uplo,
        n,
        a,
        lda,
        sel,
        z.clone(),
        ldz,
        -1,
        -1,
        &mut work,
        &mut iwork,
    );
    assert_eq!(q.info, 0, "query failed");
    assert!(q.w.iter().all(|x| x.is_nan()), "query computed eigenvalues");
    assert_eq!(q.m, -3, "query wrote m");
    let lwork = work[0] as i32;
    let liwork = iwork[0];
    assert!(lwork >= (26 * n).max(1) && liwork >= (10 * n).max(1));
    work.resize(lwork as usize, 0.0);
    iwork.resize(liwork as usize, 0);
    syevr_raw(
        jobz, range, uplo, n, a, lda, sel, z, ldz, lwork, liwork, &mut work, &mut iwork,
    )
}

const ALL: (f64, f64, i32, i32) = (0.0, 0.0, 0, 0);

fn stored_triangle(a: &M, upper: bool, lda: usize) -> Vec<f64> {
    M::from_fn(a.r, a.c, |i, j| {
        if i == j || (i < j) == upper {
            a.at(i, j)
        } else {
            f64::NAN
        }
    })
    .padded(lda, PAD)
}

/// Z^T Z = I and A Z = Z diag(w) for the first m columns.
fn check_eigenpairs(a: &M, w: &[f64], z: &M, tol: f64) {
    let m = z.c;
    let ztz = z.t().mul(z);
    assert!(
        ztz.max_diff(&M::identity(m)) < tol,
        "Z not orthonormal: {:e}",
        ztz.max_diff(&M::identity(m))
    );
    let az = a.mul(z);
    let zl = M::from_fn(a.r, m, |i, j| z.at(i, j) * w[j]);
    assert!(
        az.max_diff(&zl) < tol * a.max_abs().max(1.0),
        "A z != lambda z: {:e}",
        az.max_diff(&zl)
    );
}

#[test]
fn toeplitz_closed_form_both_triangles_padded() {
    for &n in &[4usize, 8, 17] {
        let t = toeplitz(n);
        for &uplo in b"ULul" {
            let upper = uplo.eq_ignore_ascii_case(&b'U');
            let (lda, ldz) = (n + 3, n + 2);
            let abuf = stored_triangle(&t, upper, lda);
            let out = syevr(
                b'V',
                b'A',
                uplo,
                n,
                &abuf,
                lda,
                ALL,
                vec![PAD; ldz * n],
                ldz,
            );
            assert_eq!((out.info, out.m), (0, n as c_int));
            for k in 0..n {
                assert_close(
                    out.w[k],
                    toeplitz_eigenvalue(n, k + 1),
                    1e-13,
                    "Toeplitz eigenvalue",
                );
            }
            assert!(padding_intact(&out.z, n, n, ldz, PAD), "Z padding written");
            let z = M::from_padded(&out.z, n, n, ldz);
            check_eigenpairs(&t, &out.w, &z, 1e-13);
            for k in 0..n {
                // Simple eigenvalues: z_k = +-v_k.
                let v = toeplitz_eigenvector(n, k + 1);
                let d: f64 = (0..n).map(|i| z.at(i, k) * v[i]).sum();
                assert_close(d.abs(), 1.0, 1e-12, "eigenvector vs closed form");
                assert_eq!(&out.isuppz[2 * k..2 * k + 2], &[1, n as c_int]);
            }
            assert!(same_bits(&out.a_after, &abuf), "A modified");
        }
    }
}

#[test]
fn eigenvalues_only_like_clarabel() {
    // jobz = 'N' with a one-element Z and ldz = n, exactly as clarabel's
    // EigEngine::eigvals passes them: Z must not be touched.
    let n = 6;
    let t = toeplitz(n);
    let out = syevr(b'N', b'A', b'U', n, &t.v, n, ALL, vec![PAD], n);
    assert_eq!((out.info, out.m), (0, n as c_int));
    assert_eq!(out.z[0].to_bits(), PAD.to_bits());
    for k in 0..n {
        assert_close(out.w[k], toeplitz_eigenvalue(n, k + 1), 1e-13, "eigenvalue");
    }
}

#[test]
fn householder_similarity_with_repeated_eigenvalues() {
    let mut rng = Rng::new(21);
    let lambda = [7.0, -2.0, 0.5, 3.0, 0.5, 7.0, 7.0, -1e-3];
    let n = lambda.len();
    let q = householder(n, &mut rng).mul(&householder(n, &mut rng));
    let d = M::from_fn(n, n, |i, j| if i == j { lambda[i] } else { 0.0 });
    let a = q.mul(&d).mul(&q.t()).symmetrize(false);
    let mut sorted = lambda.to_vec();
    sorted.sort_by(f64::total_cmp);
    for uplo in [b'U', b'L'] {
        let abuf = stored_triangle(&a, uplo == b'U', n);
        let out = syevr(b'V', b'A', uplo, n, &abuf, n, ALL, vec![0.0; n * n], n);
        assert_eq!(out.info, 0);
        for k in 0..n {
            assert_close(out.w[k], sorted[k], 1e-13, "eigenvalue");
        }
        let z = M::from_padded(&out.z, n, n, n);
        check_eigenpairs(&a, &out.w, &z, 1e-13);
        // Reconstruction A = Z diag(w) Z^T.
        let rec = M::from_fn(n, n, |i, j| z.at(i, j) * out.w[j]).mul(&z.t());
        assert!(rec.max_diff(&a) < 1e-13);
    }
}

#[test]
fn random_symmetric_reconstructs() {
    let mut rng = Rng::new(22);
    for &n in &[1usize, 5, 40] {
        let a = M::random(n, n, &mut rng).symmetrize(true);
        let out = syevr(b'V', b'A', b'L', n, &a.v, n, ALL, vec![0.0; n * n], n);
        assert_eq!(out.info, 0);
        assert!(out.w.windows(2).all(|p| p[0] <= p[1]), "not ascending");
        let z = M::from_padded(&out.z, n, n, n);
        check_eigenpairs(&a, &out.w, &z, 1e-12);
        let trace: f64 = (0..n).map(|i| a.at(i, i)).sum();
        assert_close(
            out.w.iter().sum(),
            trace,
            1e-12,
            "trace = sum of eigenvalues",
        );
    }
}

#[test]
fn value_and_index_ranges() {
    let n = 9;
    let t = toeplitz(n);
    let exact: Vec<f64> = (1..=n).map(|k| toeplitz_eigenvalue(n, k)).collect();
    // range 'V': the half-open interval (1, 3].
    let out = syevr(
        b'V',
        b'V',
        b'U',
        n,
        &t.v,
        n,
        (1.0, 3.0, 0, 0),
        vec![0.0; n * n],
        n,
    );
    let want: Vec<f64> = exact
        .iter()
        .copied()
        .filter(|&x| x > 1.0 && x <= 3.0)
        .collect();
    assert_eq!((out.info, out.m as usize), (0, want.len()));
    for (g, w) in out.w.iter().zip(&want) {
        assert_close(*g, *w, 1e-13, "range V");
    }
    let z = M::from_padded(&out.z, n, want.len(), n);
    check_eigenpairs(&t, &out.w[..want.len()], &z, 1e-13);
    // range 'I': the 3rd to 6th smallest.
    let out = syevr(b'N', b'I', b'L', n, &t.v, n, (0.0, 0.0, 3, 6), vec![0.0], n);
    assert_eq!((out.info, out.m), (0, 4));
    for k in 0..4 {
        assert_close(out.w[k], exact[k + 2], 1e-13, "range I");
    }
    assert!(out.w[4..].iter().all(|x| x.is_nan()), "wrote past m");
}

#[test]
fn workspace_too_small_and_illegal_arguments() {
    let n = 5i32;
    let t = toeplitz(5);
    let run = |jobz, range, uplo, n, lda, sel, ldz, lwork, liwork| {
        let mut work = vec![0.0; 200];
        let mut iwork = vec![0; 100];
        syevr_raw(
            jobz,
            range,
            uplo,
            n,
            &t.v,
            lda,
            sel,
            vec![0.0; 25],
            ldz,
            lwork,
            liwork,
            &mut work,
            &mut iwork,
        )
        .info
    };
    assert_eq!(run(b'V', b'A', b'U', n, 5, ALL, 5, 26 * 5 - 1, 50), -18);
    assert_eq!(run(b'V', b'A', b'U', n, 5, ALL, 5, 130, 49), -20);
    assert_eq!(run(b'X', b'A', b'U', n, 5, ALL, 5, 130, 50), -1);
    assert_eq!(run(b'V', b'X', b'U', n, 5, ALL, 5, 130, 50), -2);
    assert_eq!(run(b'V', b'A', b'X', n, 5, ALL, 5, 130, 50), -3);
    assert_eq!(run(b'V', b'A', b'U', -1, 5, ALL, 5, 130, 50), -4);
    assert_eq!(run(b'V', b'A', b'U', n, 4, ALL, 5, 130, 50), -6);
    assert_eq!(
        run(b'V', b'V', b'U', n, 5, (1.0, 1.0, 0, 0), 5, 130, 50),
        -8
    );
    assert_eq!(
        run(b'V', b'I', b'U', n, 5, (0.0, 0.0, 0, 2), 5, 130, 50),
        -9
    );
    assert_eq!(
        run(b'V', b'I', b'U', n, 5, (0.0, 0.0, 2, 6), 5, 130, 50),
        -10
    );
    assert_eq!(run(b'V', b'A', b'U', n, 5, ALL, 4, 130, 50), -15);
    // With jobz = 'N' a short ldz is fine.
    assert_eq!(run(b'N', b'A', b'U', n, 5, ALL, 1, 130, 50), 0);
    assert_eq!(run(b'V', b'A', b'U', 0, 1, ALL, 1, 1, 1), 0);
    // NaN in the referenced triangle: rejected as an illegal A (-5).
    let mut bad = t.v.clone();
    bad[5 + 1] = f64::NAN; // (1,1)
    let (mut m, mut info) = (0, 0);
    let (mut w, mut z, mut isuppz) = (vec![0.0; 5], vec![0.0; 25], vec![0; 10]);
    let (mut work, mut iwork) = (vec![0.0; 130], vec![0; 50]);
    unsafe {
        lapack_sys::dsyevr_(
            &ch(b'V'),
            &ch(b'A'),
            &ch(b'U'),
            &n,
            bad.as_mut_ptr(),
            &n,
            &0.0,
            &0.0,
            &0,
            &0,
            &0.0,
            &mut m,
            w.as_mut_ptr(),
            z.as_mut_ptr(),
            &n,
            isuppz.as_mut_ptr(),
            work.as_mut_ptr(),
            &130,
            iwork.as_mut_ptr(),
            &50,
            &mut info,
        );
    }
    assert_eq!(info, -5);
    // NaN only in the unreferenced triangle is harmless.
    bad[5 + 1] = 2.0;
    bad[1] = f64::NAN; // (1,0): lower triangle
    unsafe {
        lapack_sys::dsyevr_(
            &ch(b'V'),
            &ch(b'A'),
            &ch(b'U'),
            &n,
            bad.as_mut_ptr(),
            &n,
            &0.0,
            &0.0,
            &0,
            &0,
            &0.0,
            &mut m,
            w.as_mut_ptr(),
            z.as_mut_ptr(),
            &n,
            isuppz.as_mut_ptr(),
            work.as_mut_ptr(),
            &130,
            iwork.as_mut_ptr(),
            &50,
            &mut info,
        );
    }
    assert_eq!((info, m), (0, 5));
}
