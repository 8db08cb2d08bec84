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
    let go_on = &mut |_: &[f64; N], _: u32| true;
    compass_along_while(
        f,
        x0,
        f0,
        lo,
        hi,
        step0,
        &[],
        min_step_fraction,
        evals,
        go_on,
    )
    .0
}

/// [`compass_against`] polling, after the coordinate directions, also along `± extra[k]`
/// (absolute vectors at the initial step, scaled with it): a pattern search on a
/// positive spanning set larger than the coordinate one (Kolda, Lewis & Torczon 2003,
/// §3.4), which can follow a feasible ridge that runs diagonally in the coordinates.
///
/// At the start of every sweep it asks `go_on(x, halvings)` (the current point and how
/// often the step has halved) and stops there when it says no: searches that share their
/// visited states can stop where another has been. Returns the point and whether the
/// search ran to its own end.
#[allow(clippy::too_many_arguments)]
pub fn compass_along_while<const N: usize>(
    f: &dyn Fn(&[f64; N], f64) -> Option<f64>,
    x0: [f64; N],
    f0: f64,
    lo: [f64; N],
    hi: [f64; N],
    step0: [f64; N],
    extra: &[[f64; N]],
    min_step_fraction: f64,
    evals: &mut usize,
    go_on: &mut dyn FnMut(&[f64; N], u32) -> bool,
) -> (([f64; N], f64), bool) {
    let (mut x, mut fx) = (x0, f0);
    let mut scale = 1.0;
    let mut halvings = 0u32;
    let axes = (0..N).map(|d| {
        let mut e = [0.0; N];
        e[d] = step0[d];
        e
    });
    let directions: Vec<[f64; N]> = axes.chain(extra.iter().copied()).collect();
    while scale > min_step_fraction {
        if !go_on(&x, halvings) {
            return ((x, fx), false);
        }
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
            halvings += 1;
        }
    }
    ((x, fx), true)
}

/// The bounds of [`rotating_against`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RotatingPoll {
    /// The first step, in units of the step `step0` (a step longer than the grid's can
    /// reach the next island of a ridge broken by noise).
    pub first_step: f64,
    /// The polish stops when the step has shrunk to this fraction of `step0`.
    pub min_step_fraction: f64,
    /// Orthogonal bases polled at one step before the step is halved.
    pub bases_per_step: usize,
    /// At most this many evaluations (the iteration bound).
    pub max_evaluations: usize,
    /// After a successful poll, the step along its direction is doubled while it improves,
    /// at most this many times (a Hooke–Jeeves pattern move).
    pub max_extensions: usize,
    /// Evaluate the points of each poll in parallel ([`rotating_against`]).
    pub parallel_polls: bool,
}

/// A pattern search on rotating orthogonal bases (OrthoMADS: Abramson, Audet, Dennis &
/// Le Digabel, SIAM J. Optim. 20 (2009), §3), to follow a feasible ridge whose direction
/// is none of the coordinates'. In the coordinates scaled by `step0`, each poll tries `±h·b`
/// for the columns `b` of the Householder matrix `I − 2 v vᵀ/(vᵀv)` of the next direction
/// `v` of a Halton sequence (bases 2, 3, 5, …), so over the polls the directions fill the
/// sphere; the first improvement is taken, and the step along it doubled while it
/// improves (a Hooke–Jeeves pattern move: Hooke & Jeeves, J. ACM 8 (1961)), and the next
/// poll begins with that direction. After [`RotatingPoll::bases_per_step`] bases without an
/// improvement the step `h` (from [`RotatingPoll::first_step`]) halves, down to
/// [`RotatingPoll::min_step_fraction`]; at most
/// [`RotatingPoll::max_evaluations`] evaluations. `f(y, current)` as in
/// [`compass_against`]; the result is never worse than `(x0, f0)`.
///
/// With [`RotatingPoll::parallel_polls`] the points of each poll are evaluated in parallel
/// (rayon), all `2N` of a basis at once: the same moves (the first improvement in the
/// poll's order is taken), in the wall time of about `2N / threads` evaluations a poll
/// instead of up to `2N`; every point evaluated counts towards
/// [`RotatingPoll::max_evaluations`], so a search stopped by that bound ends earlier
/// along the same path.
#[allow(clippy::too_many_arguments)]
pub fn rotating_against<const N: usize>(
    f: &(dyn Fn(&[f64; N], f64) -> Option<f64> + Sync),
    x0: [f64; N],
    f0: f64,
    lo: [f64; N],
    hi: [f64; N],
    step0: [f64; N],
    poll: &RotatingPoll,
    evals: &mut usize,
) -> ([f64; N], f64) {
    use rayon::prelude::*;
    let one_by_one = |ys: &[[f64; N]], current: f64| -> Vec<Option<f64>> {
        ys.iter().map(|y| f(y, current)).collect()
    };
    let all_at_once = |ys: &[[f64; N]], current: f64| -> Vec<Option<f64>> {
        ys.par_iter().map(|y| f(y, current)).collect()
    };
    let (eval, chunk): (&Values<'_, N>, usize) = match poll.parallel_polls {
        false => (&one_by_one, 1),
        true => (&all_at_once, 2 * N),
    };
    rotating_in_chunks(eval, chunk, x0, f0, (lo, hi), step0, poll, evals)
}

/// The values `f(y, current)` of the points `ys`, in order: `eval(ys, current)`.
type Values<'a, const N: usize> = dyn Fn(&[[f64; N]], f64) -> Vec<Option<f64>> + 'a;

/// The search of [`rotating_against`], the points of a poll taken `chunk` at a time and
/// evaluated by `eval` ([`Values`]).
#[allow(clippy::too_many_arguments)]
fn rotating_in_chunks<const N: usize>(
    eval: &Values<'_, N>,
    chunk: usize,
    x0: [f64; N],
    f0: f64,
    (lo, hi): ([f64; N], [f64; N]),
    step0: [f64; N],
    poll: &RotatingPoll,
    evals: &mut usize,
) -> ([f64; N], f64) {
    let (mut x, mut fx) = (x0, f0);
    let start = *evals;
    let mut scale = poll.first_step;
    let mut halton = 1usize;
    let mut last: Option<[f64; N]> = None;
    let at = |x: &[f64; N], dir: &[f64; N], h: f64| -> [f64; N] {
        std::array::from_fn(|d| (x[d] + h * dir[d] * step0[d]).clamp(lo[d], hi[d]))
    };
    let f = |y: &[f64; N], current: f64| eval(std::slice::from_ref(y), current)[0];
    'steps: while scale > poll.min_step_fraction {
        let mut failed = 0;
        while failed < poll.bases_per_step {
            let basis = householder_basis::<N>(halton_direction(halton));
            halton += 1;
            let directions: Vec<[f64; N]> = last
                .into_iter()
                .chain(
                    basis
                        .iter()
                        .flat_map(|b| [*b, std::array::from_fn(|d| -b[d])]),
                )
                .collect();
            let mut moved = None;
            for dirs in directions.chunks(chunk.max(1)) {
                let left = poll.max_evaluations.saturating_sub(*evals - start);
                let points: Vec<([f64; N], [f64; N])> = dirs
                    .iter()
                    .map(|dir| (*dir, at(&x, dir, scale)))
                    .filter(|(_, y)| *y != x)
                    .take(left)
                    .collect();
                if left == 0 {
                    break 'steps;
                }
                let ys: Vec<[f64; N]> = points.iter().map(|p| p.1).collect();
                *evals += ys.len();
                let values = eval(&ys, fx);
                if let Some(((dir, y), fy)) = points
                    .into_iter()
                    .zip(values)
                    .find_map(|(p, v)| v.filter(|&fy| improves(fy, fx)).map(|fy| (p, fy)))
                {
                    moved = Some((dir, y, fy));
                    break;
                }
            }
            let Some((dir, y, fy)) = moved else {
                failed += 1;
                last = None;
                continue;
            };
            (x, fx) = (y, fy);
            let mut h = scale;
            for _ in 0..poll.max_extensions {
                if *evals - start >= poll.max_evaluations {
                    break 'steps;
                }
                h *= 2.0;
                let z = at(&x, &dir, h);
                if z == x {
                    break;
                }
                *evals += 1;
                match f(&z, fx).filter(|&fz| improves(fz, fx)) {
                    Some(fz) => (x, fx) = (z, fz),
                    None => break,
                }
            }
            last = Some(dir);
            failed = 0;
        }
        scale *= 0.5;
    }
    (x, fx)
}

/// The `k`-th point of the Halton sequence in `[-1, 1]^N` (radical inverses in the first
/// `N` primes), never the origin for `k ≥ 1`.
fn halton_direction<const N: usize>(k: usize) -> [f64; N] {
    const PRIMES: [usize; 8] = [2, 3, 5, 7, 11, 13, 17, 19];
    std::array::from_fn(|d| {
        let (b, mut i, mut r, mut w) = (PRIMES[d % PRIMES.len()], k, 0.0, 1.0);
        while i > 0 {
            w /= b as f64;
            r += w * (i % b) as f64;
            i /= b;
        }
        2.0 * r - 1.0
    })
}

/// The columns of the Householder matrix `I − 2 v vᵀ/(vᵀv)`: an orthonormal basis whose
/// first column is `∓v/|v|` (the identity for `v = 0`).
fn householder_basis<const N: usize>(v: [f64; N]) -> [[f64; N]; N] {
    let vv: f64 = v.iter().map(|a| a * a).sum();
    std::array::from_fn(|j| {
        std::array::from_fn(|i| {
            let id = if i == j { 1.0 } else { 0.0 };
            if vv > 0.0 {
                id - 2.0 * v[i] * v[j] / vv
            } else {
                id
            }
        })
    })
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
    fn the_rotating_polish_follows_a_ridge_of_any_slope() {
        // A feasible ridge |y − 0.37 x − 0.1| ≤ 0.004 on [0,1]², the objective x rising
        // along it: its maximum, in closed form, is x = 1 (y = 0.47). From (0.2, 0.174)
        // the coordinate compass search stays where it is (every coordinate step of the
        // grid leaves the ridge, and the smaller ones cannot climb along it); the rotating
        // polish walks to within 1 % of the end.
        let f = |x: &[f64; 2], _: f64| ((x[1] - 0.37 * x[0] - 0.1).abs() <= 0.004).then_some(x[0]);
        let x0 = [0.2, 0.174];
        let (lo, hi, step) = ([0.0; 2], [1.0; 2], [0.25; 2]);
        let mut n = 0;
        let (xc, compass) = super::compass_against(&f, x0, 0.2, lo, hi, step, 1e-4, &mut n);
        let poll = &super::RotatingPoll {
            first_step: 2.0,
            min_step_fraction: 1.0 / 64.0,
            bases_per_step: 8,
            max_evaluations: 1000,
            max_extensions: 6,
            parallel_polls: false,
        };
        let (x, v) = super::rotating_against(&f, xc, compass, lo, hi, step, poll, &mut n);
        assert!(compass < 0.25, "the compass search walked to {compass}");
        assert!(
            v > 0.99 && f(&x, 0.0).is_some(),
            "{x:?} {v} after {n} evaluations"
        );
    }

    #[test]
    fn the_parallel_polls_make_the_same_moves() {
        // Reference: the sequential polish. On the ridge of the test above (and on three
        // more slopes) the parallel polls take the same first improvement of every poll,
        // so without the evaluation bound they end at the same point with the same value;
        // they evaluate at least as many points (the rest of each successful poll).
        for slope in [0.37, -0.5, 1.8, 0.0] {
            let f = move |x: &[f64; 2], _: f64| {
                ((x[1] - slope * x[0] - 0.3).abs() <= 0.004).then_some(x[0])
            };
            let x0 = [0.2, 0.3 + slope * 0.2];
            let (lo, hi, step) = ([0.0, -2.0], [1.0, 3.0], [0.25; 2]);
            let sequential = super::RotatingPoll {
                first_step: 2.0,
                min_step_fraction: 1.0 / 64.0,
                bases_per_step: 8,
                max_evaluations: 100_000,
                max_extensions: 6,
                parallel_polls: false,
            };
            let parallel = super::RotatingPoll {
                parallel_polls: true,
                ..sequential
            };
            let (mut n1, mut n2) = (0, 0);
            let seq = super::rotating_against(&f, x0, 0.2, lo, hi, step, &sequential, &mut n1);
            let par = super::rotating_against(&f, x0, 0.2, lo, hi, step, &parallel, &mut n2);
            assert_eq!(seq, par, "slope {slope}");
            assert!(n2 >= n1 && seq.1 > 0.2, "slope {slope}: {n1} {n2} {seq:?}");
        }
    }

    #[test]
    fn householder_bases_are_orthonormal() {
        // Reference: H = I − 2vvᵀ/(vᵀv) is orthogonal (HᵀH = I) for every v ≠ 0.
        for k in 1..50 {
            let b = super::householder_basis::<3>(super::halton_direction(k));
            for i in 0..3 {
                for j in 0..3 {
                    let dot: f64 = (0..3).map(|d| b[i][d] * b[j][d]).sum();
                    let want = if i == j { 1.0 } else { 0.0 };
                    assert!((dot - want).abs() < 1e-12, "k {k}: {i}·{j} = {dot}");
                }
            }
        }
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
            super::compass_along_while(
                &f,
                [0.2, 0.8],
                0.2,
                [0.0; 2],
                [1.0; 2],
                [0.25; 2],
                extra,
                1e-6,
                &mut n,
                &mut |_, _| true,
            )
            .0
        };
        let (_, axes_only) = run(&[]);
        let (x, v) = run(&[[0.25, -0.25]]);
        assert!(axes_only < 0.22, "the coordinate search walked {axes_only}");
        assert!((v - 1.0).abs() < 1e-9 && x[1].abs() < 1e-9, "{x:?} {v}");
    }
}
