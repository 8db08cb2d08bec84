//! End to end: clarabel's PSD cone, linked against this crate's routines
//! (no BLAS/LAPACK provider anywhere in the graph), on SDPs whose optimum
//! is known in closed form. The cones are 6 x 6, above clarabel's 1-3
//! closed-form special cases, so its LAPACK path (syevr, potrf, gemm,
//! syrk, ...) is what runs.

// Index loops mirror the mathematical definitions in these checks.
#![allow(clippy::needless_range_loop, clippy::too_many_arguments)]

mod common;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use common::{toeplitz, toeplitz_eigenvalue, toeplitz_eigenvector, M};

use resetshape_lapack as _;

const N: usize = 6;

/// clarabel's `svec`: upper triangle, column by column, off-diagonal
/// entries scaled by sqrt(2).
fn svec(a: &M) -> Vec<f64> {
    let mut v = Vec::new();
    for j in 0..a.c {
        for i in 0..=j {
            v.push(if i == j {
                a.at(i, j)
            } else {
                a.at(i, j) * std::f64::consts::SQRT_2
            });
        }
    }
    v
}

fn unsvec(v: &[f64], n: usize) -> M {
    let mut a = M::zeros(n, n);
    let mut k = 0;
    for j in 0..n {
        for i in 0..=j {
            let x = if i == j {
                v[k]
            } else {
                v[k] / std::f64::consts::SQRT_2
            };
            a.set(i, j, x);
            a.set(j, i, x);
            k += 1;
        }
    }
    a
}

fn solve(
    p: &CscMatrix<f64>,
    q: &[f64],
    a: &CscMatrix<f64>,
    b: &[f64],
    cones: &[SupportedConeT<f64>],
) -> (SolverStatus, f64, Vec<f64>) {
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .tol_gap_abs(1e-10)
        .tol_gap_rel(1e-10)
        .tol_feas(1e-10)
        .build()
        .unwrap();
    let mut solver = DefaultSolver::new(p, q, a, b, cones, settings).unwrap();
    solver.solve();
    let sol = &solver.solution;
    (sol.status, sol.obj_val, sol.x.clone())
}

/// max t  s.t.  T - t I is PSD, T = tridiag(-1, 2, -1):
/// the optimum is lambda_min(T) = 2 - 2 cos(pi / (N + 1)).
#[test]
fn minimum_eigenvalue_sdp() {
    let t = toeplitz(N);
    let nvec = N * (N + 1) / 2;
    // A x + s = b with s = svec(T) - t svec(I) in the PSD cone.
    let id = svec(&M::identity(N));
    let rows: Vec<usize> = (0..nvec).filter(|&k| id[k] != 0.0).collect();
    let a = CscMatrix::new(
        nvec,
        1,
        vec![0, rows.len()],
        rows.clone(),
        vec![1.0; rows.len()],
    );
    let p = CscMatrix::<f64>::zeros((1, 1));
    let (status, obj, x) = solve(
        &p,
        &[-1.0],
        &a,
        &svec(&t),
        &[SupportedConeT::PSDTriangleConeT(N)],
    );
    assert_eq!(status, SolverStatus::Solved);
    let exact = toeplitz_eigenvalue(N, 1);
    assert!((x[0] - exact).abs() < 1e-7, "t* = {} vs {exact}", x[0]);
    assert!((obj + exact).abs() < 1e-7, "objective {obj} vs {}", -exact);
}

/// min trace(X)  s.t.  X PSD, X - M PSD, with M = tridiag(-1, 2, -1) - 2 I
/// (eigenvalues -2 cos(k pi / (N + 1))): the optimum is the sum of M's
/// positive eigenvalues, attained at X = M_+ (the positive part of M).
#[test]
fn trace_of_positive_part_sdp() {
    let m = toeplitz(N).sub(&M::identity(N).scale(2.0));
    let nvec = N * (N + 1) / 2;
    // q picks the diagonal of svec(X).
    let diag = svec(&M::identity(N));
    // A = [-I; -I], b = [0; -svec(M)], two PSD cones.
    let colptr: Vec<usize> = (0..=nvec).map(|k| 2 * k).collect();
    let rowval: Vec<usize> = (0..nvec).flat_map(|k| [k, nvec + k]).collect();
    let a = CscMatrix::new(2 * nvec, nvec, colptr, rowval, vec![-1.0; 2 * nvec]);
    let mut b = vec![0.0; nvec];
    b.extend(svec(&m).iter().map(|x| -x));
    let p = CscMatrix::<f64>::zeros((nvec, nvec));
    let cones = [
        SupportedConeT::PSDTriangleConeT(N),
        SupportedConeT::PSDTriangleConeT(N),
    ];
    let (status, obj, x) = solve(&p, &diag, &a, &b, &cones);
    assert_eq!(status, SolverStatus::Solved);

    let mut exact = 0.0;
    let mut m_plus = M::zeros(N, N);
    for k in 1..=N {
        let lambda = toeplitz_eigenvalue(N, k) - 2.0;
        if lambda > 0.0 {
            exact += lambda;
            let v = toeplitz_eigenvector(N, k);
            m_plus = m_plus.add(&M::from_fn(N, N, |i, j| lambda * v[i] * v[j]));
        }
    }
    assert!((obj - exact).abs() < 1e-7, "objective {obj} vs {exact}");
    let xm = unsvec(&x, N);
    assert!(
        xm.max_diff(&m_plus) < 1e-7,
        "X* differs from M_+ by {:e}",
        xm.max_diff(&m_plus)
    );
}
