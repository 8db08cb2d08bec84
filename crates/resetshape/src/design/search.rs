//! The global search both CgLp tuners share (docs/method.md §6): a full-factorial grid over
//! a box, the best distinct grid points as starts (optionally only those that pass a costly
//! check, checked in rank order), a compass-search refinement from each, and the report of
//! the distinct optima reached. It knows nothing of CgLps: a point is `[f64; N]`, its
//! value an `Option<f64>` (`None`: infeasible), larger is better.

use rayon::prelude::*;
use serde::Serialize;

use crate::numerics::pattern_search::{compass_against, improves};
use crate::progress::Progress;

/// Compass searches from the best distinct grid points (the multi-start of the global search).
pub const SEARCH_STARTS: usize = 8;

/// A search box (for the tuners: `(γ, ln ff, ln(fr/(ν ff)))` and, for a shaped CgLp,
/// `(ln fz, ln(fp/fz))`) and its full-factorial grid.
pub(crate) struct SearchSpace<const N: usize> {
    pub(crate) lo: [f64; N],
    pub(crate) hi: [f64; N],
    /// Points per dimension of the grid.
    pub(crate) n: [usize; N],
    /// Grid step per dimension (the compass search's initial step).
    pub(crate) step: [f64; N],
}

impl<const N: usize> SearchSpace<N> {
    pub(crate) fn from_box(lo: [f64; N], hi: [f64; N], n: [usize; N]) -> Self {
        let step = std::array::from_fn(|d| (hi[d] - lo[d]) / (n[d] - 1) as f64);
        Self { lo, hi, n, step }
    }

    /// Every grid point, the last dimension running fastest.
    pub(crate) fn grid(&self) -> Vec<[f64; N]> {
        let total: usize = self.n.iter().product();
        (0..total)
            .map(|mut k| {
                let mut x = [0.0; N];
                for d in (0..N).rev() {
                    let i = k % self.n[d];
                    k /= self.n[d];
                    x[d] =
                        self.lo[d] + (self.hi[d] - self.lo[d]) * i as f64 / (self.n[d] - 1) as f64;
                }
                x
            })
            .collect()
    }
}

/// `candidates` with a value of `value`, best first (ties broken by position, so the
/// result does not depend on the thread schedule); evaluated in parallel.
pub(crate) fn rank<const N: usize>(
    candidates: &[[f64; N]],
    progress: &dyn Progress,
    value: impl Fn(&[f64; N]) -> Option<f64> + Sync,
) -> Vec<([f64; N], f64)> {
    let mut scored: Vec<([f64; N], f64)> = candidates
        .par_iter()
        .filter_map(|x| {
            let s = value(x);
            progress.advance(1);
            s.map(|s| (*x, s))
        })
        .collect();
    scored.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.partial_cmp(&b.0).unwrap()));
    scored
}

/// Up to `count` of the best `scored` points that lie more than 1.5 grid steps apart in
/// some dimension from every point taken before them.
pub(crate) fn distinct_starts<const N: usize>(
    scored: &[([f64; N], f64)],
    step: &[f64; N],
    count: usize,
) -> Vec<([f64; N], f64)> {
    let mut starts: Vec<([f64; N], f64)> = Vec::new();
    for s in scored {
        let far = starts
            .iter()
            .all(|t| (0..N).any(|d| (s.0[d] - t.0[d]).abs() > 1.5 * step[d]));
        if far {
            starts.push(*s);
        }
        if starts.len() == count {
            break;
        }
    }
    starts
}

/// What [`distinct_starts`] takes from the points of `ranked` (best first) that pass
/// `check`: up to [`SEARCH_STARTS`] points, each more than 1.5 grid steps from the ones
/// taken before it in some dimension. `check` runs in parallel batches on the candidates
/// in rank order, only on those not already too close to a taken point, and its verdicts
/// are taken in rank order, so the result is that of checking one by one. At most
/// `max_checks` checks; returns the starts and the checks made.
pub(crate) fn checked_distinct_starts<const N: usize>(
    ranked: &[([f64; N], f64)],
    step: &[f64; N],
    max_checks: usize,
    count: usize,
    check: impl Fn(&[f64; N]) -> bool + Sync,
) -> (Vec<([f64; N], f64)>, usize) {
    let far = |s: &[f64; N], t: &[f64; N]| (0..N).any(|d| (s[d] - t[d]).abs() > 1.5 * step[d]);
    let batch = 2 * rayon::current_num_threads().max(1);
    let mut starts: Vec<([f64; N], f64)> = Vec::new();
    let (mut next, mut checked) = (0, 0);
    // Every pass checks at least one candidate or ends the scan: at most
    // `ranked.len()` passes.
    while starts.len() < count && checked < max_checks && next < ranked.len() {
        let mut pending = Vec::with_capacity(batch);
        while pending.len() < batch && checked + pending.len() < max_checks && next < ranked.len() {
            let s = ranked[next];
            next += 1;
            if starts.iter().all(|t| far(&s.0, &t.0)) {
                pending.push(s);
            }
        }
        checked += pending.len();
        let ok: Vec<bool> = pending.par_iter().map(|s| check(&s.0)).collect();
        for (s, ok) in pending.into_iter().zip(ok) {
            if ok && starts.len() < count && starts.iter().all(|t| far(&s.0, &t.0)) {
                starts.push(s);
            }
        }
    }
    (starts, checked)
}

/// Distinct local optima the multi-start search reached.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SearchReport {
    /// Compass searches started (the best distinct grid points).
    pub starts: usize,
    /// The objective (Hz) of each distinct local optimum, best first (starts that end
    /// within half a grid step of each other in every coordinate count once).
    pub basins_hz: Vec<f64>,
    /// `100·(best − second best)/best` over the distinct optima; 0 when every start ends
    /// at the same optimum.
    pub gap_to_second_pct: f64,
}

impl SearchReport {
    pub(crate) fn new<const N: usize>(
        refined: &[(([f64; N], f64), usize)],
        step: &[f64; N],
        starts: usize,
    ) -> Self {
        let mut ends: Vec<([f64; N], f64)> = refined.iter().map(|r| r.0).collect();
        ends.sort_by(|a, b| b.1.total_cmp(&a.1));
        let mut basins: Vec<([f64; N], f64)> = Vec::new();
        for e in ends {
            let same =
                |b: &([f64; N], f64)| (0..N).all(|d| (e.0[d] - b.0[d]).abs() <= 0.5 * step[d]);
            if !basins.iter().any(same) {
                basins.push(e);
            }
        }
        let basins_hz: Vec<f64> = basins.iter().map(|b| b.1).collect();
        let gap_to_second_pct = match basins_hz.as_slice() {
            [a, b, ..] => 100.0 * (a - b) / a,
            _ => 0.0,
        };
        Self {
            starts,
            basins_hz,
            gap_to_second_pct,
        }
    }
}

/// The multi-start refinement both tuners share: a compass search
/// ([`compass_against`], to 1e-4 of the grid step) from every start, in parallel, on the
/// objective `f(x, current)` (`None`: infeasible). Progress: `steps_per_start` per start
/// (its evaluations, capped; the unused rest is counted when all have ended). Returns each
/// start's optimum and the evaluations it took.
pub(crate) fn refine_starts<const N: usize>(
    f: &(dyn Fn(&[f64; N], f64) -> Option<f64> + Sync),
    starts: &[([f64; N], f64)],
    space: &SearchSpace<N>,
    steps_per_start: u64,
    progress: &dyn Progress,
) -> Vec<(([f64; N], f64), usize)> {
    let refined: Vec<(([f64; N], f64), usize)> = starts
        .par_iter()
        .map(|(x0, f0)| {
            let mut n = 0;
            let r = compass_against(f, *x0, *f0, space.lo, space.hi, space.step, 1e-4, &mut n);
            progress.advance(steps_per_start.min(n as u64));
            (r, n)
        })
        .collect();
    let counted: u64 = refined
        .iter()
        .map(|r| steps_per_start.min(r.1 as u64))
        .sum();
    progress.advance((SEARCH_STARTS as u64 * steps_per_start).saturating_sub(counted));
    refined
}

/// The best of `candidates` that beats `current`, found without evaluating all of them:
/// the candidates are ranked by `bound` (an upper bound of the objective `f`, cheap),
/// only those whose bound beats `current` are checked, best first, by `f(x, current)` (in
/// parallel batches whose verdicts are taken in rank order), and the first that passes is
/// the best, since every candidate ranked after it has a bound, hence a value, no higher.
/// Returns it (`None`: no candidate beats `current`) and the evaluations made (bounds and
/// checks).
pub(crate) fn best_in_bound_order<const N: usize>(
    f: &(dyn Fn(&[f64; N], f64) -> Option<f64> + Sync),
    bound: &(dyn Fn(&[f64; N]) -> Option<f64> + Sync),
    candidates: &[[f64; N]],
    current: f64,
) -> (Option<([f64; N], f64)>, usize) {
    let mut evals = candidates.len();
    let mut ranked: Vec<([f64; N], f64)> = candidates
        .par_iter()
        .filter_map(|x| bound(x).filter(|&b| improves(b, current)).map(|b| (*x, b)))
        .collect();
    ranked.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.partial_cmp(&b.0).unwrap()));
    let batch = 2 * rayon::current_num_threads().max(1);
    for chunk in ranked.chunks(batch) {
        evals += chunk.len();
        let ok: Vec<Option<f64>> = chunk.par_iter().map(|c| f(&c.0, current)).collect();
        if let Some(found) = chunk.iter().zip(ok).find_map(|(c, v)| v.map(|v| (c.0, v))) {
            return (Some(found), evals);
        }
    }
    (None, evals)
}

/// A candidate of [`best_on_line`]: its position along the line (for ties), point, value.
type OnLine<const N: usize> = (usize, [f64; N], f64);

/// The best point of the line `line` (points in order along it: consecutive points are
/// neighbours) whose value `f(x, current)` beats `current`, with the ends of the feasible
/// runs refined. `both(x, current)` gives every point's bound (an upper bound of the value,
/// equal to it where the point is feasible) and, from the same evaluation, `f(x, current)`
/// (with the exact method's `𝒻c(1)`, `f` skips the phase-margin check of a point that
/// cannot beat `current`: [`crate::design::objective::Search::bound_and_score_against`]);
/// a point whose bound beats `current` and whose value is `None` is therefore infeasible.
/// Then wherever such a point lies beside a feasible neighbour (checked by `f(x, −∞)` when
/// the neighbour's bound did not beat `current`), the end of the feasible run between them
/// is bisected `bisections` times (the last feasible midpoint is a candidate): on a noisy
/// landscape the value often peaks where a feasible run ends, and a sampled line steps
/// over that end. Ties go to the first candidate along the line, so the result does not
/// depend on the thread schedule. Returns it (`None`: none beats `current`) and the
/// evaluations made (one per point of the line, one per neighbour checked and per
/// bisection step). The pairs are taken in parallel batches, the highest bound first,
/// until a batch's bound cannot beat the best value found.
#[allow(clippy::type_complexity)]
pub(crate) fn best_on_line<const N: usize>(
    f: &(dyn Fn(&[f64; N], f64) -> Option<f64> + Sync),
    both: &(dyn Fn(&[f64; N], f64) -> (Option<f64>, Option<f64>) + Sync),
    line: &[[f64; N]],
    current: f64,
    bisections: usize,
) -> (Option<([f64; N], f64)>, usize) {
    let n = line.len();
    let (bounds, scored): (Vec<Option<f64>>, Vec<Option<f64>>) = line
        .par_iter()
        .map(|x| {
            let (b, v) = both(x, current);
            let b = b.filter(|&b| improves(b, current));
            (b, v.filter(|_| b.is_some()))
        })
        .unzip();
    let mut evals = n;
    // Ties go to the first point along the line.
    let better = |a: &OnLine<N>, b: &OnLine<N>| a.2 > b.2 || (a.2 == b.2 && a.0 < b.0);
    let mut best: Option<OnLine<N>> = None;
    for (i, s) in scored.iter().enumerate() {
        if let Some(v) = *s {
            let c = (i, line[i], v);
            if best.is_none_or(|b| better(&c, &b)) {
                best = Some(c);
            }
        }
    }
    // (feasible side, infeasible side, the infeasible side's bound) for every infeasible
    // point whose bound beats `current` and each of its neighbours, the highest bound
    // first: the end of the run between them is worth at most about that bound (the
    // bound is continuous between two neighbours but at a phase event, which the line
    // holds as a pair of points).
    let mut pairs: Vec<(usize, usize, f64)> = (0..n)
        .filter_map(|i| Some((i, bounds[i]?)).filter(|_| scored[i].is_none()))
        .flat_map(|(i, b)| {
            [i.checked_sub(1), Some(i + 1).filter(|&j| j < n)].map(move |j| j.map(|j| (j, i, b)))
        })
        .flatten()
        .collect();
    pairs.sort_by(|a, b| b.2.total_cmp(&a.2).then(a.0.cmp(&b.0)));
    let batch = 2 * rayon::current_num_threads().max(1);
    for chunk in pairs.chunks(batch) {
        let floor = best.map_or(current, |b| b.2);
        if !improves(chunk[0].2, floor) {
            break;
        }
        let refined: Vec<(Option<OnLine<N>>, usize)> = chunk
            .par_iter()
            .map(|&(j, i, _)| {
                let mut evals = 0;
                let start = match (scored[j], bounds[j]) {
                    (Some(v), _) => Some(v),
                    // Its bound beats `current` and `f` found nothing: infeasible.
                    (None, Some(_)) => None,
                    (None, None) => {
                        evals += 1;
                        f(&line[j], f64::NEG_INFINITY)
                    }
                };
                let Some(v) = start else {
                    return (None, evals);
                };
                let (mut a, mut va, mut b) = (line[j], v, line[i]);
                for _ in 0..bisections {
                    let m: [f64; N] = std::array::from_fn(|d| 0.5 * (a[d] + b[d]));
                    evals += 1;
                    match f(&m, f64::NEG_INFINITY) {
                        Some(vm) => (a, va) = (m, vm),
                        None => b = m,
                    }
                }
                (Some((j.min(i), a, va)), evals)
            })
            .collect();
        for (c, e) in refined {
            evals += e;
            if let Some(c) = c {
                if best.is_none_or(|b| better(&c, &b)) {
                    best = Some(c);
                }
            }
        }
    }
    let best = best
        .filter(|b| improves(b.2, current))
        .map(|(_, x, v)| (x, v));
    (best, evals)
}

/// The second stage of the global search: the best point found so far, `best`, is
/// challenged by a finer local grid around it — `fine` points per grid step, `radius` grid
/// steps on either side in every dimension (clamped to the box, duplicates dropped). The
/// local candidates are ranked by `bound` (an upper bound of the objective, cheap) and
/// only those whose bound beats `best` are checked, best first, by `f(x, best)`; the first
/// that passes is the best point of the local grid, and a compass search from it (from the
/// fine step) climbs its basin. Rounds repeat around the new best until a round improves
/// nothing or `rounds` have run. Returns the best point and the evaluations made.
#[allow(clippy::too_many_arguments)]
pub(crate) fn densify<const N: usize>(
    f: &(dyn Fn(&[f64; N], f64) -> Option<f64> + Sync),
    bound: &(dyn Fn(&[f64; N]) -> Option<f64> + Sync),
    best: ([f64; N], f64),
    space: &SearchSpace<N>,
    fine: usize,
    radius: usize,
    rounds: usize,
) -> (([f64; N], f64), usize) {
    let (mut best, mut evals) = (best, 0);
    let fine_step: [f64; N] = std::array::from_fn(|d| space.step[d] / fine as f64);
    let half = (fine * radius) as i64;
    let per_dim = (2 * half + 1) as usize;
    for _ in 0..rounds {
        let total = per_dim.pow(N as u32);
        let mut local: Vec<[f64; N]> = (0..total)
            .map(|mut k| {
                std::array::from_fn(|d| {
                    let i = (k % per_dim) as i64 - half;
                    k /= per_dim;
                    (best.0[d] + i as f64 * fine_step[d]).clamp(space.lo[d], space.hi[d])
                })
            })
            .collect();
        local.sort_by(|a, b| a.partial_cmp(b).expect("finite points"));
        local.dedup();
        let (found, n) = best_in_bound_order(f, bound, &local, best.1);
        evals += n;
        let Some((x0, f0)) = found else { break };
        let mut n = 0;
        best = compass_against(
            f,
            x0,
            f0,
            space.lo,
            space.hi,
            fine_step,
            1e-4 * fine as f64,
            &mut n,
        );
        evals += n;
    }
    (best, evals)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Reference (closed form): on the line x ∈ [0, 1] the value is `x` where feasible and
    /// the bound is `x` everywhere; the feasible set is [0, 0.437] ∪ [0.6, 0.65], sampled
    /// every 0.1. With the current value 0.2, the best is the end of the second run, 0.65
    /// (between the samples 0.6 and 0.7, the best sample being 0.6); with the second run
    /// infeasible, the end of the first, 0.437 (between 0.4 and 0.5): each found to within
    /// 0.1/2^k after k bisections. With nothing that could beat the current value, only
    /// the bounds are evaluated.
    #[test]
    fn best_on_line_bisects_the_end_of_a_feasible_run() {
        let line: Vec<[f64; 1]> = (0..=10).map(|i| [i as f64 / 10.0]).collect();
        for (second_run, expect) in [(true, 0.65), (false, 0.437)] {
            let feasible = move |x: f64| x <= 0.437 || (second_run && (0.6..=0.65).contains(&x));
            let f = move |x: &[f64; 1], beat: f64| {
                (feasible(x[0]) && improves(x[0], beat)).then_some(x[0])
            };
            let both = |x: &[f64; 1], beat: f64| (Some(x[0]), f(x, beat));
            let k = 20;
            let (best, evals) = best_on_line(&f, &both, &line, 0.2, k);
            let (x, v) = best.expect("a point beats 0.2");
            assert!(
                (x[0] - expect).abs() <= 0.1 / f64::from(1 << k) && v == x[0],
                "second run {second_run}: {x:?} {v}"
            );
            assert!(evals > line.len());
        }
        // Nothing above the line's bounds: bounds only.
        let f = |x: &[f64; 1], beat: f64| (x[0] <= 0.437 && improves(x[0], beat)).then_some(x[0]);
        let both = |x: &[f64; 1], beat: f64| (Some(x[0]), f(x, beat));
        let (best, evals) = best_on_line(&f, &both, &line, 2.0, 20);
        assert!(best.is_none());
        assert_eq!(evals, line.len());
    }
}
