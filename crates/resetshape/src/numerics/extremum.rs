//! Refinement of a bracketed maximum. The caller brackets the maximum on a grid (a sample
//! larger than its neighbours).
//! - [`golden_max`]: golden-section search (Kiefer 1953; Press et al., *Numerical Recipes*,
//!   3rd ed., §10.2), which shrinks the bracket by the golden ratio per step until it is
//!   below [`EXTREMUM_TOL`] of its initial width: about 44 evaluations, whatever `f`.
//! - [`brent_max`]: Brent's method (R. P. Brent, *Algorithms for Minimization without
//!   Derivatives*, 1973, ch. 5, procedure `localmin`; Numerical Recipes §10.3), parabolic
//!   interpolation through the best three points with golden-section steps where a
//!   parabola does not shrink the bracket fast enough. On a smooth maximum it converges
//!   superlinearly (about 10 evaluations to [`BRENT_REL_TOL`]); it never needs more than a
//!   few times the golden-section count ([`MAX_BRENT_STEPS`]).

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

/// Relative location tolerance of [`brent_max`]: `√ε` of `|x|` (Brent 1973, §5.4: values
/// closer than that differ by less than rounding at a smooth extremum), plus
/// [`BRENT_ABS_TOL`] so that `x = 0` is handled.
pub const BRENT_REL_TOL: f64 = 1.490_116_119_384_765_6e-8;
/// Absolute location tolerance of [`brent_max`].
pub const BRENT_ABS_TOL: f64 = 1e-12;
/// Iteration bound of [`brent_max`]: Brent's method takes a golden-section step whenever
/// interpolation stalls, so it needs at most a small multiple of the golden-section count.
pub const MAX_BRENT_STEPS: usize = 200;

/// The largest value of `f` on `[a, b]` by Brent's method, with its abscissa, compared
/// with the values at both ends (so a maximum at an end is returned exactly), like
/// [`golden_max`]. The abscissa is located to `τ(x) = BRENT_REL_TOL·|x| + BRENT_ABS_TOL`;
/// at a smooth maximum the value is then exact to rounding. `f` is assumed unimodal on
/// the bracket; otherwise the result is a local maximum or an end. At most
/// [`MAX_BRENT_STEPS`] + 5 evaluations.
///
/// A maximum at an end, where Brent's iteration would creep towards the end by
/// golden-section steps (about 28 of them from a bracket of 0.2 at `|x| ≈ 8`), is found
/// first: for unimodal `f`, `f(b − τ) < f(b)` puts the maximiser in `(b − τ, b]`, so the
/// end's value is the maximum to within `½·max|f''|·τ²`, the accuracy of the iteration
/// itself; likewise at `a`.
pub fn brent_max(f: &dyn Fn(f64) -> f64, a: f64, b: f64) -> (f64, f64) {
    let (lo, hi) = (a.min(b), a.max(b));
    let (t_lo, t_hi) = (brent_tol(lo), brent_tol(hi));
    let (f_lo, f_hi) = (f(lo), f(hi));
    let best_end = if f_hi > f_lo { (hi, f_hi) } else { (lo, f_lo) };
    if hi - lo > 2.0 * (t_lo + t_hi) && (f(hi - t_hi) < f_hi || f(lo + t_lo) < f_lo) {
        return best_end;
    }
    let (x, fx) = brent_iteration(f, lo, hi);
    if best_end.1 > fx {
        best_end
    } else {
        (x, fx)
    }
}

/// The location tolerance `τ(x)` of [`brent_max`].
fn brent_tol(x: f64) -> f64 {
    BRENT_REL_TOL * x.abs() + BRENT_ABS_TOL
}

/// Brent's iteration of [`brent_max`] on `[lo, hi]`: its best point.
fn brent_iteration(f: &dyn Fn(f64) -> f64, lo: f64, hi: f64) -> (f64, f64) {
    // Brent's `localmin` on −f. (a, b) bracket the minimum of g = −f; x is the best point
    // so far, w the second best, v the previous w; e is the step before last, d the last.
    const C: f64 = 0.381_966_011_250_105_1; // (3 − √5)/2
    let g = |x: f64| -f(x);
    let (mut lo, mut hi) = (lo, hi);
    let mut x = lo + C * (hi - lo);
    let (mut w, mut v) = (x, x);
    let mut gx = g(x);
    let (mut gw, mut gv) = (gx, gx);
    let (mut d, mut e) = (0.0f64, 0.0f64);
    for _ in 0..MAX_BRENT_STEPS {
        let m = 0.5 * (lo + hi);
        let tol = brent_tol(x);
        let t2 = 2.0 * tol;
        if (x - m).abs() <= t2 - 0.5 * (hi - lo) {
            break;
        }
        let mut parabolic = false;
        if e.abs() > tol {
            // The parabola through (v, gv), (w, gw), (x, gx): its vertex is x + p/q.
            let r = (x - w) * (gx - gv);
            let q0 = (x - v) * (gx - gw);
            let mut p = (x - v) * q0 - (x - w) * r;
            let mut q = 2.0 * (q0 - r);
            if q > 0.0 {
                p = -p;
            } else {
                q = -q;
            }
            // Accept the vertex only inside the bracket and for a step below half the
            // step before last (else the interpolation is not converging).
            if p.abs() < (0.5 * q * e).abs() && p > q * (lo - x) && p < q * (hi - x) {
                e = d;
                d = p / q;
                let u = x + d;
                if u - lo < t2 || hi - u < t2 {
                    d = if x < m { tol } else { -tol };
                }
                parabolic = true;
            }
        }
        if !parabolic {
            e = if x < m { hi - x } else { lo - x };
            d = C * e;
        }
        let u = if d.abs() >= tol {
            x + d
        } else if d > 0.0 {
            x + tol
        } else {
            x - tol
        };
        let gu = g(u);
        if gu <= gx {
            if u < x {
                hi = x;
            } else {
                lo = x;
            }
            (v, gv) = (w, gw);
            (w, gw) = (x, gx);
            (x, gx) = (u, gu);
        } else {
            if u < x {
                lo = u;
            } else {
                hi = u;
            }
            if gu <= gw || w == x {
                (v, gv) = (w, gw);
                (w, gw) = (u, gu);
            } else if gu <= gv || v == x || v == w {
                (v, gv) = (u, gu);
            }
        }
    }
    (x, -gx)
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

    /// Counts the evaluations of `f` in [`brent_max`].
    fn brent_counted(f: &dyn Fn(f64) -> f64, a: f64, b: f64) -> ((f64, f64), usize) {
        let n = std::cell::Cell::new(0);
        let r = brent_max(
            &|x| {
                n.set(n.get() + 1);
                f(x)
            },
            a,
            b,
        );
        (r, n.get())
    }

    #[test]
    fn brent_finds_smooth_maxima_in_few_evaluations() {
        // Closed forms: −(x − 0.3)² has its maximum 0 at 0.3; sin on [0, 3] at π/2;
        // x·e^{−x} on [0, 4] has its maximum 1/e at 1.
        let ((x, fx), n) = brent_counted(&|x| -(x - 0.3) * (x - 0.3), -1.0, 2.0);
        assert!((x - 0.3).abs() < 1e-7 && fx.abs() < 1e-14, "{x} {fx}");
        assert!(n <= 20, "{n} evaluations");
        let ((x, fx), n) = brent_counted(&f64::sin, 0.0, 3.0);
        assert!((x - std::f64::consts::FRAC_PI_2).abs() < 1e-7 && (fx - 1.0).abs() < 1e-15);
        assert!(n <= 20, "{n} evaluations");
        let ((x, fx), n) = brent_counted(&|x| x * (-x).exp(), 0.0, 4.0);
        assert!((x - 1.0).abs() < 1e-7 && (fx - (-1.0f64).exp()).abs() < 1e-15);
        assert!(n <= 20, "{n} evaluations");
    }

    #[test]
    fn brent_agrees_with_golden_section_on_a_kink_and_at_the_ends() {
        // |x − 0.3| is not smooth: interpolation fails and golden steps take over. Both
        // methods must still find the maximum −|x − 0.3| = 0 at 0.3.
        let kink = |x: f64| -(x - 0.3f64).abs();
        let ((x, fx), n) = brent_counted(&kink, -1.0, 2.0);
        assert!((x - 0.3).abs() < 1e-7 && fx.abs() < 1e-7, "{x} {fx}");
        assert!(n <= MAX_BRENT_STEPS + 3);
        let (xg, _) = golden_max(&kink, -1.0, 2.0);
        assert!((x - xg).abs() < 1e-7);
        assert_eq!(brent_max(&|x| x, 1.0, 2.0), (2.0, 2.0));
        assert_eq!(brent_max(&|x| -x, 1.0, 2.0), (1.0, -1.0));
    }

    #[test]
    fn brent_finds_a_maximum_at_an_end_in_four_evaluations() {
        // sin on [0, 1] rises to its end (maximum sin 1 at 1); e^{−x} on [0.5, 3] falls from
        // its start. Golden section would take 46 evaluations, Brent's iteration ~30.
        let ((x, fx), n) = brent_counted(&f64::sin, 0.0, 1.0);
        assert_eq!((x, fx, n), (1.0, 1f64.sin(), 3));
        let ((x, fx), n) = brent_counted(&|x| (-x).exp(), 0.5, 3.0);
        assert_eq!((x, fx, n), (0.5, (-0.5f64).exp(), 4));
        // A maximum just inside the end (0.2 of the bracket away) is not taken for one.
        let ((x, fx), _) = brent_counted(&|x| -(x - 0.8) * (x - 0.8), 0.0, 1.0);
        assert!((x - 0.8).abs() < 1e-7 && fx.abs() < 1e-14, "{x} {fx}");
    }
}
