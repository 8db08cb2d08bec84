//! Scalar root refinement: Brent's method (argmin's `BrentRoot`) on a bracketing interval.

use argmin::core::{CostFunction, Executor};
use argmin::solver::brent::BrentRoot;

use crate::error::{Error, Result};

/// Relative tolerance of every refined root (cross-overs, phase-band edges): 1e-12 in
/// `ln ω`, i.e. well below the 1e-9 relative frequency accuracy the tool promises.
pub const ROOT_TOL: f64 = 1e-12;

struct Scalar<'a>(&'a dyn Fn(f64) -> f64);

impl CostFunction for Scalar<'_> {
    type Param = f64;
    type Output = f64;
    fn cost(&self, x: &f64) -> std::result::Result<f64, argmin::core::Error> {
        Ok((self.0)(*x))
    }
}

/// Root of `f` in `[a, b]`, where `f(a)` and `f(b)` have opposite signs (or one is 0).
pub fn brent(f: &dyn Fn(f64) -> f64, a: f64, b: f64) -> Result<f64> {
    let (fa, fb) = (f(a), f(b));
    if fa == 0.0 {
        return Ok(a);
    }
    if fb == 0.0 {
        return Ok(b);
    }
    if !(fa.is_finite() && fb.is_finite()) || fa.signum() == fb.signum() {
        return Err(Error::Numerics(format!(
            "root not bracketed on [{a}, {b}] (f = {fa}, {fb})"
        )));
    }
    let res = Executor::new(Scalar(f), BrentRoot::new(a, b, ROOT_TOL))
        .configure(|s| s.param(0.5 * (a + b)).max_iters(200))
        // no wall-clock time per iteration: the roots are refined thousands of times a run
        .timer(false)
        .run()
        .map_err(|e| Error::Numerics(format!("Brent on [{a}, {b}]: {e}")))?;
    res.state
        .best_param
        .ok_or_else(|| Error::Numerics(format!("Brent on [{a}, {b}] returned no root")))
}

#[cfg(test)]
mod tests {
    #[test]
    fn finds_cube_root_of_two() {
        // Reference: closed form 2^(1/3).
        let r = super::brent(&|x| x * x * x - 2.0, 0.0, 3.0).unwrap();
        assert!((r - 2f64.cbrt()).abs() < 1e-11);
    }
}
