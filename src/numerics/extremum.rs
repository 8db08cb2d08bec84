//! Refinement of a bracketed maximum: golden-section search (Kiefer 1953; Press et al.,
//! *Numerical Recipes*, 3rd ed., §10.2). The caller brackets the maximum on a grid (a
//! sample larger than its neighbours); the search shrinks the bracket by the golden ratio
//! per step until it is below [`EXTREMUM_TOL`] of its initial width.

/// Relative width (of the initial bracket) at which [`golden_max`] stops: 1e-9. Near a
/// smooth maximum the value is then exact to rounding; the abscissa only to about
/// `√ε ≈ 1e-8` of the bracket, since values closer than that differ by less than rounding
/// (Numerical Recipes §10.2). Callers use the value (a phase margin), not the abscissa.
pub const EXTREMUM_TOL: f64 = 1e-9;

/// Golden-section steps needed to reach [`EXTREMUM_TOL`] (0.618ⁿ ≤ 1e-9): the iteration bound.
const MAX_STEPS: usize = 44;

/// The largest value of `f` on `[a, b]` found by golden-section search, with its abscissa,
/// compared with the values at both ends (so a maximum at an end is returned exactly).
/// `f` is assumed unimodal on the bracket; otherwise the result is a local maximum or an end.
pub fn golden_max(f: &dyn Fn(f64) -> f64, a: f64, b: f64) -> (f64, f64) {
    golden_max_to(f, a, b, EXTREMUM_TOL)
}

/// [`golden_max`] stopped at `rel_tol` (in (0, 1)) of the bracket's width instead of
/// [`EXTREMUM_TOL`], for a caller that needs only the value: a location error `δ` changes a
/// smooth maximum by `O(δ²)`. At most [`MAX_STEPS`] steps.
pub fn golden_max_to(f: &dyn Fn(f64) -> f64, a: f64, b: f64, rel_tol: f64) -> (f64, f64) {
    const INV_PHI: f64 = 0.618_033_988_749_894_9;
    let (mut lo, mut hi) = (a.min(b), a.max(b));
    let width = hi - lo;
    let mut x1 = hi - INV_PHI * (hi - lo);
    let mut x2 = lo + INV_PHI * (hi - lo);
    let (mut f1, mut f2) = (f(x1), f(x2));
    for _ in 0..MAX_STEPS {
        if hi - lo <= rel_tol.max(EXTREMUM_TOL) * width {
            break;
        }
        if f1 >= f2 {
            hi = x2;
            x2 = x1;
            f2 = f1;
            x1 = hi - INV_PHI * (hi - lo);
            f1 = f(x1);
        } else {
            lo = x1;
            x1 = x2;
            f1 = f2;
            x2 = lo + INV_PHI * (hi - lo);
            f2 = f(x2);
        }
    }
    let mut best = if f1 >= f2 { (x1, f1) } else { (x2, f2) };
    for x in [a, b] {
        let fx = f(x);
        if fx > best.1 {
            best = (x, fx);
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_the_maximum_of_a_parabola_and_of_a_sine() {
        // Closed forms: −(x − 0.3)² has its maximum 0 at 0.3; sin on [0, 3] at π/2.
        let (x, fx) = golden_max(&|x| -(x - 0.3) * (x - 0.3), -1.0, 2.0);
        assert!((x - 0.3).abs() < 1e-7 && fx.abs() < 1e-14, "{x} {fx}");
        let (x, fx) = golden_max(&f64::sin, 0.0, 3.0);
        assert!((x - std::f64::consts::FRAC_PI_2).abs() < 1e-7 && (fx - 1.0).abs() < 1e-14);
    }

    #[test]
    fn a_maximum_at_an_end_is_the_end() {
        assert_eq!(golden_max(&|x| x, 1.0, 2.0), (2.0, 2.0));
        assert_eq!(golden_max(&|x| -x, 1.0, 2.0), (1.0, -1.0));
    }
}
