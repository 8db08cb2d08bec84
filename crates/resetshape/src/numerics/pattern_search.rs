//! Compass (pattern) search for bounded derivative-free maximisation — Kolda, Lewis &
//! Torczon, "Optimization by direct search", SIAM Review 45 (2003), §3: poll ±step along
//! each coordinate, move to the first improvement, halve the step when none improves.
//! Infeasible points are `None` and never accepted.

/// Maximises `f` in the box `[lo, hi]` from `(x0, f0)`; stops when the step has shrunk to
/// `min_step_fraction` of `step0`. `evals` counts the evaluations.
#[allow(clippy::too_many_arguments)]
pub fn compass<const N: usize>(
    f: &dyn Fn(&[f64; N]) -> Option<f64>,
    x0: [f64; N],
    f0: f64,
    lo: [f64; N],
    hi: [f64; N],
    step0: [f64; N],
    min_step_fraction: f64,
    evals: &mut usize,
) -> ([f64; N], f64) {
    let g = |x: &[f64; N], _: f64| f(x);
    compass_against(&g, x0, f0, lo, hi, step0, min_step_fraction, evals)
}

/// [`compass`] where `f(y, f_current)` also receives the value to beat, so that a costly
/// feasibility check need only run for a point that would be accepted: a value at or below
/// `f_current` is never accepted, whatever the check would have said.
#[allow(clippy::too_many_arguments)]
pub fn compass_against<const N: usize>(
    f: &dyn Fn(&[f64; N], f64) -> Option<f64>,
    x0: [f64; N],
    f0: f64,
    lo: [f64; N],
    hi: [f64; N],
    step0: [f64; N],
    min_step_fraction: f64,
    evals: &mut usize,
) -> ([f64; N], f64) {
    compass_along(f, x0, f0, lo, hi, step0, &[], min_step_fraction, evals)
}

/// [`compass_against`] polling, after the coordinate directions, also along `± extra[k]`
/// (absolute vectors at the initial step, scaled with it): a pattern search on a
/// positive spanning set larger than the coordinate one (Kolda, Lewis & Torczon 2003,
/// §3.4), which can follow a feasible ridge that runs diagonally in the coordinates.
#[allow(clippy::too_many_arguments)]
pub fn compass_along<const N: usize>(
    f: &dyn Fn(&[f64; N], f64) -> Option<f64>,
    x0: [f64; N],
    f0: f64,
    lo: [f64; N],
    hi: [f64; N],
    step0: [f64; N],
    extra: &[[f64; N]],
    min_step_fraction: f64,
    evals: &mut usize,
) -> ([f64; N], f64) {
    let (mut x, mut fx) = (x0, f0);
    let mut scale = 1.0;
    let axes = (0..N).map(|d| {
        let mut e = [0.0; N];
        e[d] = step0[d];
        e
    });
    let directions: Vec<[f64; N]> = axes.chain(extra.iter().copied()).collect();
    while scale > min_step_fraction {
        let mut improved = false;
        for dir in &directions {
            // The point the last move came from: its value is known not to improve.
            let mut came_from = None;
            for sign in [1.0, -1.0] {
                let y: [f64; N] =
                    std::array::from_fn(|d| (x[d] + sign * scale * dir[d]).clamp(lo[d], hi[d]));
                if y == x || Some(y) == came_from {
                    continue;
                }
                *evals += 1;
                if let Some(fy) = f(&y, fx) {
                    if improves(fy, fx) {
                        came_from = Some(x);
                        x = y;
                        fx = fy;
                        improved = true;
                    }
                }
            }
        }
        if !improved {
            scale *= 0.5;
        }
    }
    (x, fx)
}

/// Relative improvement a move must make to be accepted.
pub const IMPROVEMENT: f64 = 1e-12;

/// `true` when `candidate` improves on `current` ([`IMPROVEMENT`]).
pub fn improves(candidate: f64, current: f64) -> bool {
    candidate > current * (1.0 + IMPROVEMENT)
}

#[cfg(test)]
mod tests {
    #[test]
    fn finds_the_maximum_of_a_concave_quadratic_on_the_boundary() {
        // Reference: max of −(x−2)² − (y+1)² on [0,1]×[0,1] is at (1, 0), value −2.
        let f = |x: &[f64; 2]| Some(-(x[0] - 2.0).powi(2) - (x[1] + 1.0).powi(2));
        let mut n = 0;
        let (x, v) = super::compass(
            &f,
            [0.5, 0.5],
            f(&[0.5, 0.5]).unwrap(),
            [0.0; 2],
            [1.0; 2],
            [0.25; 2],
            1e-6,
            &mut n,
        );
        assert!((x[0] - 1.0).abs() < 1e-9 && x[1].abs() < 1e-9 && (v + 2.0).abs() < 1e-9);
    }

    #[test]
    fn follows_a_diagonal_ridge_only_with_the_diagonal_direction() {
        // A feasible ridge |x − (1 − y)| ≤ 0.01 rising with x on [0,1]²: its maximum, in
        // closed form, is x = 1, y = 0 (value 1). From (0.2, 0.8) a coordinate step of
        // 0.25 leaves the ridge at once, and so does every smaller one but those within
        // 0.01; along (1, −1) the search walks to the end.
        let f = |x: &[f64; 2], _: f64| ((x[0] + x[1] - 1.0).abs() <= 0.01).then_some(x[0]);
        let run = |extra: &[[f64; 2]]| {
            let mut n = 0;
            super::compass_along(
                &f,
                [0.2, 0.8],
                0.2,
                [0.0; 2],
                [1.0; 2],
                [0.25; 2],
                extra,
                1e-6,
                &mut n,
            )
        };
        let (_, axes_only) = run(&[]);
        let (x, v) = run(&[[0.25, -0.25]]);
        assert!(axes_only < 0.22, "the coordinate search walked {axes_only}");
        assert!((v - 1.0).abs() < 1e-9 && x[1].abs() < 1e-9, "{x:?} {v}");
    }
}
