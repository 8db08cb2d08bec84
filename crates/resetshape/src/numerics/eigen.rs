//! Eigenvalues with a bounded iteration count. nalgebra's `complex_eigenvalues` runs the
//! QR (Schur) iteration without limit, and it does not converge on some matrices (the
//! nilpotent companion matrix of `s³`, matrices with NaN): every eigenvalue in the crate
//! goes through [`eigenvalues`], which stops after [`MAX_QR_ITERATIONS_PER_EIGENVALUE`]
//! iterations per eigenvalue and says so.

use nalgebra::{linalg::Schur, DMatrix};
use num_complex::Complex64;

use crate::error::{Error, Result};

/// QR iterations allowed per eigenvalue (LAPACK's `hseqr` allows 30; the unshifted start
/// of nalgebra's iteration needs more on defective matrices).
pub const MAX_QR_ITERATIONS_PER_EIGENVALUE: usize = 300;

/// The eigenvalues of the square matrix `m`, or an error when an entry is not finite or
/// the QR iteration did not converge within `MAX_QR_ITERATIONS_PER_EIGENVALUE · n`
/// iterations.
///
/// # Errors
/// [`Error::Numerics`] naming the cause.
pub fn eigenvalues(m: &DMatrix<f64>) -> Result<Vec<Complex64>> {
    let n = m.nrows();
    if n == 0 {
        return Ok(Vec::new());
    }
    if !m.iter().all(|x| x.is_finite()) {
        return Err(Error::Numerics(format!(
            "eigenvalues of a {n}×{n} matrix with non-finite entries"
        )));
    }
    let max = MAX_QR_ITERATIONS_PER_EIGENVALUE * n;
    let schur = Schur::try_new(m.clone(), f64::EPSILON, max).ok_or_else(|| {
        Error::Numerics(format!(
            "the eigenvalues of a {n}×{n} matrix did not converge in {max} QR iterations"
        ))
    })?;
    Ok(schur.complex_eigenvalues().iter().copied().collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eigenvalues_of_a_rotation_and_of_a_nilpotent_block_end() {
        // Reference: closed form, the rotation generator [[0, -w], [w, 0]] has ±jw.
        let m = DMatrix::from_row_slice(2, 2, &[0.0, -3.0, 3.0, 0.0]);
        let mut e = eigenvalues(&m).unwrap();
        e.sort_by(|a, b| a.im.total_cmp(&b.im));
        assert!((e[0] - Complex64::new(0.0, -3.0)).norm() < 1e-12);
        assert!((e[1] - Complex64::new(0.0, 3.0)).norm() < 1e-12);
        // The companion matrix of s³ (a nilpotent Jordan block): an answer or an error,
        // and in either case it returns.
        let mut j = DMatrix::zeros(3, 3);
        j[(1, 0)] = 1.0;
        j[(2, 1)] = 1.0;
        if let Ok(e) = eigenvalues(&j) {
            assert!(e.iter().all(|l| l.norm() < 1e-3), "{e:?}");
        }
        assert!(eigenvalues(&DMatrix::from_element(2, 2, f64::NAN)).is_err());
    }
}
