//! Theorem 1 (eq. 11–14, docs/method.md §4): the robust bandwidth the ideal complex-order
//! element [`ComplexOrder`] would allow — Proposition 1 on `𝒞̃·C·P` — at given `(γ̃, f̃r)`
//! and maximised over them.

use rayon::prelude::*;
use serde::Serialize;

use crate::error::Result;
use crate::lti::complex_order::ComplexOrder;

use crate::closed_loop::block::{Block, Chain};
use crate::design::proposition1::{proposition1, Analysis, Ends, Requirements};
use crate::lti::frequency::hz;
use crate::numerics::pattern_search::compass;

/// The robust bandwidth the ideal element allows (Theorem 1, eq. 11–14): Proposition 1
/// on `𝒞̃·C·P`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ComplexOrderBound {
    pub gamma: f64,
    pub fr_hz: f64,
    pub kp: f64,
    pub fc_hz: Ends,
    pub fc_mean_hz: f64,
    pub robust: bool,
}

/// Theorem 1 at given `(γ̃, f̃r)`.
pub fn theorem1_at(
    linear_shape: &Chain,
    req: &Requirements,
    analysis: &Analysis,
    gamma: f64,
    fr_hz: f64,
) -> Result<ComplexOrderBound> {
    let c = ComplexOrder::new(gamma, fr_hz)?;
    let chain = Chain::new(vec![Block::ComplexOrder(c)]).then(linear_shape);
    let d = proposition1(&chain, req, analysis)?;
    Ok(ComplexOrderBound {
        gamma,
        fr_hz,
        kp: d.sweep.kp,
        fc_hz: d.sweep.fc_hz,
        fc_mean_hz: d.sweep.fc_mean_hz,
        robust: d.sweep.robust && d.kappa_bound >= req.kappa_max(),
    })
}

/// Theorem 1 maximised over `γ̃ ∈ [γ_min, 1]` and `f̃r` within the analysis range: the
/// largest mean robust bandwidth `f̄c` over robust designs. Grid (11 × 25 on a coarse
/// frequency grid), then compass search, then the full grid.
pub fn theorem1_best(
    linear_shape: &Chain,
    req: &Requirements,
    analysis: &Analysis,
    gamma_min: f64,
) -> Result<ComplexOrderBound> {
    let w = &analysis.grid().omega();
    let (f0, f1) = (hz(w[0]), hz(w[w.len() - 1]));
    let coarse = Analysis::new(f0, f1, 1200.min(w.len()), 21)?;
    let score = |x: &[f64; 2]| -> Option<f64> {
        theorem1_at(linear_shape, req, &coarse, x[0], x[1].exp())
            .ok()
            .filter(|b| b.robust)
            .map(|b| b.fc_mean_hz)
    };
    let lo = [gamma_min, (f0 * 10.0).ln()];
    let hi = [1.0, (f1 / 10.0).ln()];
    let (ng, nf) = (11, 25);
    // The grid in parallel; the first best point in grid order wins, as in a serial scan.
    let points: Vec<[f64; 2]> = (0..ng * nf)
        .map(|k| {
            let (i, j) = (k / nf, k % nf);
            [
                lo[0] + (hi[0] - lo[0]) * i as f64 / (ng - 1) as f64,
                lo[1] + (hi[1] - lo[1]) * j as f64 / (nf - 1) as f64,
            ]
        })
        .collect();
    let scores: Vec<Option<f64>> = points.par_iter().map(&score).collect();
    let mut best: Option<([f64; 2], f64)> = None;
    for (x, s) in points.iter().zip(scores) {
        if let Some(s) = s {
            if best.is_none_or(|b| s > b.1) {
                best = Some((*x, s));
            }
        }
    }
    let Some((x0, s0)) = best else {
        return Err(crate::error::Error::Design(
            "no complex-order element on the search grid gives a robust loop".into(),
        ));
    };
    let step = [
        (hi[0] - lo[0]) / (ng - 1) as f64,
        (hi[1] - lo[1]) / (nf - 1) as f64,
    ];
    let mut n = 0;
    let (x, _) = compass(&score, x0, s0, lo, hi, step, 1e-4, &mut n);
    theorem1_at(linear_shape, req, analysis, x[0], x[1].exp())
}
