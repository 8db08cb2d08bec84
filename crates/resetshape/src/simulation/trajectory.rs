//! A simulated trajectory, how the run ended, and the small vector helpers both simulators share.

use nalgebra::{DMatrix, DVector, RowDVector};
use serde::Serialize;

/// How a simulation ended.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum Outcome {
    /// The whole horizon was simulated.
    Completed,
    /// A signal exceeded the divergence bound (or became non-finite) at `t_s` seconds;
    /// the trajectory stops there.
    Unstable { t_s: f64 },
}

/// A simulated trajectory on the output grid. Signals: reference `r`, error `e`,
/// reset input `v`, actuator command `u` (V), output `y`; times in seconds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Trajectory {
    pub t_s: Vec<f64>,
    pub r: Vec<f64>,
    pub e: Vec<f64>,
    pub v: Vec<f64>,
    pub u: Vec<f64>,
    pub y: Vec<f64>,
    /// The instants (s) at which the reset map was applied.
    pub reset_times_s: Vec<f64>,
    pub outcome: Outcome,
}

impl Trajectory {
    pub(crate) fn with_capacity(n: usize) -> Self {
        Self {
            t_s: Vec::with_capacity(n),
            r: Vec::with_capacity(n),
            e: Vec::with_capacity(n),
            v: Vec::with_capacity(n),
            u: Vec::with_capacity(n),
            y: Vec::with_capacity(n),
            reset_times_s: Vec::new(),
            outcome: Outcome::Completed,
        }
    }

    pub(crate) fn push(&mut self, t: f64, r: f64, e: f64, v: f64, u: f64, y: f64) {
        self.t_s.push(t);
        self.r.push(r);
        self.e.push(e);
        self.v.push(v);
        self.u.push(u);
        self.y.push(y);
    }
}

/// `sign(x)` as −1, 0 or +1 (0 only for an exact zero).
pub(crate) fn sgn(x: f64) -> i8 {
    if x > 0.0 {
        1
    } else if x < 0.0 {
        -1
    } else {
        0
    }
}

/// `row · x` without a temporary.
pub(crate) fn dot(row: &RowDVector<f64>, x: &DVector<f64>) -> f64 {
    row.as_slice()
        .iter()
        .zip(x.as_slice())
        .map(|(a, b)| a * b)
        .sum()
}

/// `out = a · x` with `a_t = aᵀ` (so that each output is a contiguous dot product):
/// allocation-free and several times faster than nalgebra's generic product at n ≈ 10.
pub(crate) fn matvec(a_t: &DMatrix<f64>, x: &DVector<f64>, out: &mut DVector<f64>) {
    let n = a_t.nrows();
    if n == 0 {
        return;
    }
    let xs = x.as_slice();
    for (oi, row) in out
        .as_mut_slice()
        .iter_mut()
        .zip(a_t.as_slice().chunks_exact(n))
    {
        let mut acc = [0.0; 4];
        let mut chunks = row.chunks_exact(4);
        let mut xc = xs.chunks_exact(4);
        for (r4, x4) in (&mut chunks).zip(&mut xc) {
            for k in 0..4 {
                acc[k] += r4[k] * x4[k];
            }
        }
        let tail: f64 = chunks
            .remainder()
            .iter()
            .zip(xc.remainder())
            .map(|(a, b)| a * b)
            .sum();
        *oi = acc[0] + acc[1] + acc[2] + acc[3] + tail;
    }
}
