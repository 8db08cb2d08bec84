//! The rational model a vector fit produces ([`crate::lti::vector_fit`]): poles and
//! residues, an input delay, the fit's error against the data, and the model's state space.
//! It holds no reference to the data it was fitted to, so a measured block ([`crate::lti::frf`])
//! can carry it without the fit.

use nalgebra::{DMatrix, DVector, RowDVector};
use num_complex::Complex64;

use crate::error::Result;
use crate::lti::statespace::StateSpace;

/// One pole of the fit and its residue: a real pole, or the upper member of a conjugate
/// pair (which stands for both).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoleResidue {
    /// rad/s.
    pub pole: Complex64,
    pub residue: Complex64,
}

/// The fitted model and its error against the data.
#[derive(Debug, Clone, PartialEq)]
pub struct FittedModel {
    pub(crate) terms: Vec<PoleResidue>,
    pub(crate) delay_s: f64,
    /// Weighted RMS of `|G_fit − G|/|G|` over the samples (%).
    pub(crate) rms_error_pct: f64,
    /// The measured frequencies (Hz) and `|G_fit − G|/|G|` there (%).
    pub(crate) error_f_hz: Vec<f64>,
    pub(crate) error_pct: Vec<f64>,
}

impl FittedModel {
    /// Number of poles (a conjugate pair counts two).
    pub fn order(&self) -> usize {
        self.terms
            .iter()
            .map(|t| if t.pole.im == 0.0 { 1 } else { 2 })
            .sum()
    }

    /// The poles and residues (real poles, and one member with `im > 0` per pair).
    pub fn terms(&self) -> &[PoleResidue] {
        &self.terms
    }

    /// Every pole (rad/s), conjugates included, ascending in modulus.
    pub fn poles(&self) -> Vec<Complex64> {
        let mut p: Vec<Complex64> = self
            .terms
            .iter()
            .flat_map(|t| {
                if t.pole.im == 0.0 {
                    vec![t.pole]
                } else {
                    vec![t.pole, t.pole.conj()]
                }
            })
            .collect();
        p.sort_by(|a, b| a.norm().total_cmp(&b.norm()).then(a.im.total_cmp(&b.im)));
        p
    }

    /// The input delay of the model (s).
    pub fn delay_s(&self) -> f64 {
        self.delay_s
    }

    /// Weighted RMS relative error over the samples (%).
    pub fn rms_error_pct(&self) -> f64 {
        self.rms_error_pct
    }

    /// The relative error `|G_fit − G|/|G|` (%) at each measured frequency (Hz).
    pub fn error_over_frequency(&self) -> (&[f64], &[f64]) {
        (&self.error_f_hz, &self.error_pct)
    }

    /// Response of the rational part (no delay) at `omega` (rad/s).
    pub fn rational_response(&self, omega: f64) -> Complex64 {
        rational(&self.terms, Complex64::new(0.0, omega))
    }

    /// Response of the model, delay included, at `omega` (rad/s).
    pub fn response(&self, omega: f64) -> Complex64 {
        self.rational_response(omega) * Complex64::from_polar(1.0, -omega * self.delay_s)
    }

    /// The rational part in real modal form: one state per real pole, a 2×2 block
    /// `[[σ, ω], [−ω, σ]]` with input `[2, 0]ᵀ` and output `[Re c, Im c]` per pair
    /// (Gustavsen 1999, eq. A.4); `D = 0`. The delay is not part of it ([`Self::delay_s`]).
    pub fn state_space(&self) -> Result<StateSpace> {
        let (a, b, c) = real_form(&self.terms.iter().map(|t| t.pole).collect::<Vec<_>>());
        let c = RowDVector::from_iterator(
            c.len(),
            self.terms.iter().flat_map(|t| {
                if t.pole.im == 0.0 {
                    vec![t.residue.re]
                } else {
                    vec![t.residue.re, t.residue.im]
                }
            }),
        );
        StateSpace::new(a, b, c, 0.0)
    }
}

pub(crate) fn rational(terms: &[PoleResidue], s: Complex64) -> Complex64 {
    terms
        .iter()
        .map(|t| {
            if t.pole.im == 0.0 {
                t.residue / (s - t.pole)
            } else {
                t.residue / (s - t.pole) + t.residue.conj() / (s - t.pole.conj())
            }
        })
        .sum()
}

/// `(A, b, c-length)` of the real modal form of [`FittedModel::state_space`] (c zero).
pub(crate) fn real_form(poles: &[Complex64]) -> (DMatrix<f64>, DVector<f64>, DVector<f64>) {
    let n: usize = poles.iter().map(|p| if p.im == 0.0 { 1 } else { 2 }).sum();
    let mut a = DMatrix::zeros(n, n);
    let mut b = DVector::zeros(n);
    let mut i = 0;
    for p in poles {
        if p.im == 0.0 {
            a[(i, i)] = p.re;
            b[i] = 1.0;
            i += 1;
        } else {
            a[(i, i)] = p.re;
            a[(i, i + 1)] = p.im;
            a[(i + 1, i)] = -p.im;
            a[(i + 1, i + 1)] = p.re;
            b[i] = 2.0;
            i += 2;
        }
    }
    (a, b, DVector::zeros(n))
}
