//! Test helpers: a naive dense matrix type (the independent reference),
//! padded column-major buffers with sentinel values, a small deterministic
//! RNG and closed-form orthogonal matrices. Nothing here uses the crate
//! under test or nalgebra.

#![allow(dead_code)]

use std::ffi::c_char;

/// A Fortran `CHARACTER*1` flag.
pub fn ch(c: u8) -> c_char {
    c as c_char
}

/// SplitMix64: deterministic, dependency-free.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(seed)
    }
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [-1, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
}

/// Tight column-major dense matrix with naive operations.
#[derive(Clone, Debug, PartialEq)]
pub struct M {
    pub r: usize,
    pub c: usize,
    pub v: Vec<f64>,
}

impl M {
    pub fn zeros(r: usize, c: usize) -> Self {
        M {
            r,
            c,
            v: vec![0.0; r * c],
        }
    }
    pub fn from_fn(r: usize, c: usize, mut f: impl FnMut(usize, usize) -> f64) -> Self {
        let mut m = M::zeros(r, c);
        for j in 0..c {
            for i in 0..r {
                m.v[i + j * r] = f(i, j);
            }
        }
        m
    }
    /// From row-major nested arrays (readable literals).
    pub fn from_rows<const C: usize>(rows: &[[f64; C]]) -> Self {
        M::from_fn(rows.len(), C, |i, j| rows[i][j])
    }
    pub fn identity(n: usize) -> Self {
        M::from_fn(n, n, |i, j| if i == j { 1.0 } else { 0.0 })
    }
    pub fn random(r: usize, c: usize, rng: &mut Rng) -> Self {
        M::from_fn(r, c, |_, _| rng.uniform())
    }
    pub fn at(&self, i: usize, j: usize) -> f64 {
        self.v[i + j * self.r]
    }
    pub fn set(&mut self, i: usize, j: usize, x: f64) {
        self.v[i + j * self.r] = x;
    }
    pub fn t(&self) -> M {
        M::from_fn(self.c, self.r, |i, j| self.at(j, i))
    }
    /// Naive triple loop.
    pub fn mul(&self, o: &M) -> M {
        assert_eq!(self.c, o.r);
        M::from_fn(self.r, o.c, |i, j| {
            let mut s = 0.0;
            for l in 0..self.c {
                s += self.at(i, l) * o.at(l, j);
            }
            s
        })
    }
    pub fn scale(&self, a: f64) -> M {
        M::from_fn(self.r, self.c, |i, j| a * self.at(i, j))
    }
    pub fn add(&self, o: &M) -> M {
        assert_eq!((self.r, self.c), (o.r, o.c));
        M::from_fn(self.r, self.c, |i, j| self.at(i, j) + o.at(i, j))
    }
    pub fn sub(&self, o: &M) -> M {
        self.add(&o.scale(-1.0))
    }
    pub fn max_abs(&self) -> f64 {
        self.v.iter().fold(0.0, |m, x| m.max(x.abs()))
    }
    pub fn max_diff(&self, o: &M) -> f64 {
        assert_eq!((self.r, self.c), (o.r, o.c));
        self.v.iter().zip(&o.v).fold(0.0, |m, (a, b)| {
            if (a - b).is_nan() {
                f64::INFINITY
            } else {
                m.max((a - b).abs())
            }
        })
    }
    pub fn cols(&self, c0: usize, n: usize) -> M {
        M::from_fn(self.r, n, |i, j| self.at(i, c0 + j))
    }
    pub fn rows(&self, r0: usize, n: usize) -> M {
        M::from_fn(n, self.c, |i, j| self.at(r0 + i, j))
    }
    /// Column-major buffer with leading dimension `ld >= r`; the padding
    /// rows are filled with `pad`.
    pub fn padded(&self, ld: usize, pad: f64) -> Vec<f64> {
        assert!(ld >= self.r.max(1));
        let mut buf = vec![pad; ld * self.c.max(1)];
        for j in 0..self.c {
            for i in 0..self.r {
                buf[i + j * ld] = self.at(i, j);
            }
        }
        buf
    }
    pub fn from_padded(buf: &[f64], r: usize, c: usize, ld: usize) -> M {
        M::from_fn(r, c, |i, j| buf[i + j * ld])
    }
    /// Symmetric matrix from one triangle.
    pub fn symmetrize(&self, upper: bool) -> M {
        M::from_fn(self.r, self.c, |i, j| {
            if (i <= j) == upper {
                self.at(i, j)
            } else {
                self.at(j, i)
            }
        })
    }
}

/// Whether every padding slot (rows `r..ld` of the `c` columns, and
/// anything after the last column) still holds exactly `pad` (bitwise, so a
/// NaN sentinel is checked too).
pub fn padding_intact(buf: &[f64], r: usize, c: usize, ld: usize, pad: f64) -> bool {
    buf.iter().enumerate().all(|(idx, x)| {
        let (i, j) = (idx % ld, idx / ld);
        let inside = i < r && j < c;
        inside || x.to_bits() == pad.to_bits()
    })
}

/// Bitwise equality of two buffers (NaN-aware).
pub fn same_bits(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

/// Householder reflection `I - 2 v v^T / (v^T v)`: a closed-form
/// symmetric orthogonal matrix.
pub fn householder(n: usize, rng: &mut Rng) -> M {
    let v: Vec<f64> = (0..n).map(|_| rng.uniform() + 0.1).collect();
    let vv: f64 = v.iter().map(|x| x * x).sum();
    M::from_fn(n, n, |i, j| {
        let d = if i == j { 1.0 } else { 0.0 };
        d - 2.0 * v[i] * v[j] / vv
    })
}

/// Givens rotation in the `(p, q)` plane of `R^n`.
pub fn givens(n: usize, p: usize, q: usize, theta: f64) -> M {
    let mut g = M::identity(n);
    let (c, s) = (theta.cos(), theta.sin());
    g.set(p, p, c);
    g.set(q, q, c);
    g.set(p, q, -s);
    g.set(q, p, s);
    g
}

/// Product of two Householder reflections and a few Givens rotations: a
/// generic (non-symmetric) orthogonal matrix in closed form.
pub fn orthogonal(n: usize, rng: &mut Rng) -> M {
    let mut q = householder(n, rng).mul(&householder(n, rng));
    for p in 0..n.saturating_sub(1) {
        q = q.mul(&givens(n, p, p + 1, 0.3 + 0.2 * p as f64));
    }
    q
}

/// `tridiag(-1, 2, -1)` of order `n`, whose eigenvalues are
/// `2 - 2 cos(k pi / (n + 1))`, `k = 1..n`, with eigenvectors
/// `v_k(j) = sqrt(2 / (n + 1)) sin(j k pi / (n + 1))`, `j = 1..n`.
pub fn toeplitz(n: usize) -> M {
    M::from_fn(n, n, |i, j| {
        if i == j {
            2.0
        } else if i.abs_diff(j) == 1 {
            -1.0
        } else {
            0.0
        }
    })
}

pub fn toeplitz_eigenvalue(n: usize, k: usize) -> f64 {
    2.0 - 2.0 * (k as f64 * std::f64::consts::PI / (n as f64 + 1.0)).cos()
}

pub fn toeplitz_eigenvector(n: usize, k: usize) -> Vec<f64> {
    let h = std::f64::consts::PI / (n as f64 + 1.0);
    let s = (2.0 / (n as f64 + 1.0)).sqrt();
    (1..=n)
        .map(|j| s * (j as f64 * k as f64 * h).sin())
        .collect()
}

/// Hilbert matrix `H(i, j) = 1 / (i + j + 1)` (0-based).
pub fn hilbert(n: usize) -> M {
    M::from_fn(n, n, |i, j| 1.0 / (i + j + 1) as f64)
}

/// Asserts `|a - b| <= tol` with a readable message.
#[track_caller]
pub fn assert_close(a: f64, b: f64, tol: f64, what: &str) {
    assert!(
        (a - b).abs() <= tol,
        "{what}: {a} vs {b} (|diff| = {:e} > {tol:e})",
        (a - b).abs()
    );
}
