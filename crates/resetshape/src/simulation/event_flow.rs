//! The machinery both exact simulators share ([`super::hybrid`], undelayed; [`super::delayed`],
//! with a loop delay): the options, the crossing tolerances, the flow on one internal step
//! and a run's bookkeeping of resets and outputs, and the balancing of the flow. The method
//! is the one of [`super::hybrid`]'s module doc.

use nalgebra::{DMatrix, DVector, RowDVector};

use crate::error::{Error, Result};
use crate::numerics::root_finding::newton_in_bracket;

use super::{dot, matvec, sgn};
/// The crossing instants are refined to this width (s) by [`newton_in_bracket`].
pub(super) const CROSSING_TOLERANCE_S: f64 = 1e-14;
/// Iteration bound of the crossing refinement (each iteration at least halves the bracket
/// when Newton's step leaves it, so 200 covers any bracket of a finite horizon).
pub(super) const CROSSING_MAX_ITERATIONS: usize = 200;
/// The default internal step is `MAX_STEP_TIMES_RHO/ρ(A_aug)`.
pub(super) const MAX_STEP_TIMES_RHO: f64 = 0.2;
/// Two step lengths equal to this fraction of the internal step share one cached
/// exponential (they differ by the round-off of the times that bound them).
pub(super) const STEP_MATCH_RELATIVE: f64 = 1e-9;

/// Options of [`simulate_exact`]. Times in seconds.
#[derive(Debug, Clone, PartialEq)]
pub struct ExactOptions {
    /// Simulated horizon `[0, t_end_s]`.
    pub t_end_s: f64,
    /// Output grid step (the trajectory is recorded at `k · dt_s`).
    pub dt_s: f64,
    /// Upper bound on the internal step; default `0.2/ρ(A_aug)`.
    pub max_step_s: Option<f64>,
    /// Minimum time between two resets; default `1e-9 · t_end_s`.
    pub min_dwell_s: Option<f64>,
    /// Divergence bound relative to the reference scale (default 1e6).
    pub divergence_factor: f64,
    /// Maximum number of resets before giving up with an error (default 10⁶).
    pub max_resets: usize,
    /// `|v|` (the trigger signal `C_s·v` with a trigger filter) at or below this counts
    /// as zero for the reset rule (units of `v`);
    /// default `1e-12 ·` [`Reference::scale`]. Keeps round-off at a tangency from
    /// registering as a crossing.
    pub zero_band: Option<f64>,
}

impl ExactOptions {
    /// Defaults for a horizon `t_end_s` and output step `dt_s`.
    pub fn new(t_end_s: f64, dt_s: f64) -> Self {
        Self {
            t_end_s,
            dt_s,
            max_step_s: None,
            min_dwell_s: None,
            divergence_factor: 1e6,
            max_resets: 1_000_000,
            zero_band: None,
        }
    }
}

/// The augmented, balanced flow and the rows of its signals.
pub(super) struct Flow {
    pub(super) a: DMatrix<f64>,
    /// `X_physical = diag(scale) · X`.
    pub(super) scale: DVector<f64>,
    /// The reset-trigger signal (`v`, or `C_s·v` with a trigger filter).
    pub(super) v: RowDVector<f64>,
    /// The reset input `v`, recorded.
    pub(super) v_rec: RowDVector<f64>,
    pub(super) v_dot: RowDVector<f64>,
    pub(super) v_ddot: RowDVector<f64>,
    pub(super) r: RowDVector<f64>,
    pub(super) e: RowDVector<f64>,
    pub(super) u: RowDVector<f64>,
    pub(super) y: RowDVector<f64>,
    pub(super) reset: std::ops::Range<usize>,
    pub(super) jump: DMatrix<f64>,
    pub(super) gen_start: usize,
}

/// The output rows of a flow before balancing ([`Flow::balanced`]): the recorded reset
/// input `v`, the trigger signal, `e`, `u`, `y` and the reference `r`.
pub(super) struct FlowRows {
    pub(super) v: RowDVector<f64>,
    pub(super) trigger: RowDVector<f64>,
    pub(super) e: RowDVector<f64>,
    pub(super) u: RowDVector<f64>,
    pub(super) y: RowDVector<f64>,
    pub(super) r: RowDVector<f64>,
}

impl Flow {
    /// The flow `a` with its output `rows`, balanced ([`balance_flow`]), with the reset map
    /// `jump` on the states `reset` and the reference generator's states from `gen_start`.
    pub(super) fn balanced(
        mut a: DMatrix<f64>,
        rows: FlowRows,
        reset: std::ops::Range<usize>,
        mut jump: DMatrix<f64>,
        gen_start: usize,
    ) -> Self {
        let FlowRows {
            mut v,
            mut trigger,
            mut e,
            mut u,
            mut y,
            mut r,
        } = rows;
        let scale = balance_flow(
            &mut a,
            &mut [&mut v, &mut trigger, &mut e, &mut u, &mut y, &mut r],
            &reset,
            &mut jump,
        );
        let v_dot = &trigger * &a;
        let v_ddot = &v_dot * &a;
        Flow {
            a,
            scale,
            v: trigger,
            v_rec: v,
            v_dot,
            v_ddot,
            r,
            e,
            u,
            y,
            reset,
            jump,
            gen_start,
        }
    }

    pub(super) fn exp(&self, tau: f64) -> DMatrix<f64> {
        (&self.a * tau).exp()
    }
}

/// A reset applied by [`Run::flow_for`]: its instant (s) and the state just before and
/// just after the jump.
pub(super) struct ResetEvent {
    pub(super) t_s: f64,
    pub(super) before: DVector<f64>,
    pub(super) after: DVector<f64>,
}

/// Mutable state of one run.
pub(super) struct Run<'a> {
    pub(super) flow: &'a Flow,
    pub(super) x: DVector<f64>,
    /// Sign of the last non-zero `v` (0 while `v` has been exactly 0 so far).
    pub(super) sign_prev: i8,
    pub(super) dwell: f64,
    /// `|v|` at or below this counts as zero.
    pub(super) band: f64,
    /// No crossing test before this absolute time (s).
    pub(super) dwell_until: f64,
    pub(super) max_resets: usize,
    pub(super) resets: Vec<f64>,
    /// Scratch state (avoids an allocation per step).
    pub(super) buf: DVector<f64>,
    /// `(v, v̇)` at `x` when known.
    pub(super) v_now: Option<(f64, f64)>,
    /// When `Some`, every reset is also recorded here with the states around its jump
    /// (the delayed simulation keeps the controller output's history from them).
    pub(super) events: Option<Vec<ResetEvent>>,
}

impl Run<'_> {
    /// The side of zero `v` is on: 0 inside the zero band `|v| ≤ band`.
    pub(super) fn side(&self, v: f64) -> i8 {
        if v.abs() <= self.band {
            0
        } else {
            sgn(v)
        }
    }

    /// `(v, v̇)` at `x`.
    fn v_and_rate(&self, x: &DVector<f64>) -> (f64, f64) {
        (dot(&self.flow.v, x), dot(&self.flow.v_dot, x))
    }

    /// Root of `τ ↦ row·exp(Aτ)x0` in `[lo, hi]` (values `f_lo`, `f_hi` of opposite sign
    /// or zero), by bracket-safeguarded Newton with the exact derivative `drow`.
    #[allow(clippy::too_many_arguments)]
    fn solve(
        &self,
        x0: &DVector<f64>,
        lo: f64,
        hi: f64,
        f_lo: f64,
        f_hi: f64,
        row: &RowDVector<f64>,
        drow: &RowDVector<f64>,
    ) -> f64 {
        newton_in_bracket(
            |tau| {
                let xt = self.flow.exp(tau) * x0;
                (dot(row, &xt), dot(drow, &xt))
            },
            (lo, f_lo),
            (hi, f_hi),
            CROSSING_TOLERANCE_S,
            CROSSING_MAX_ITERATIONS,
        )
    }

    /// First reset crossing of `v` in `(0, len]` on the flow from `xa` to `xb`, if any.
    /// `(va, da)` are `(v, v̇)` at `xa`, `(vb, db)` at the end of the segment.
    fn crossing(
        &self,
        xa: &DVector<f64>,
        (va, da): (f64, f64),
        (vb, db): (f64, f64),
        len: f64,
    ) -> Option<f64> {
        let f = self.flow;
        if self.sign_prev == 0 {
            return None;
        }
        let sb = self.side(vb);
        if sb != 0 && sb != self.sign_prev {
            if self.side(va) == sb {
                // v jumped to the other side at the segment start (a knot).
                return Some(0.0);
            }
            if self.side(va) == 0 {
                // v starts at 0 (a crossing on the boundary, or t = 0): the
                // crossing is at 0 unless v first returns to the old side; bracket it on
                // a uniform sub-grid.
                let (mut lo, mut f_lo) = (0.0, 0.0);
                for j in 1..=16 {
                    let tj = len * j as f64 / 16.0;
                    let vj = dot(&f.v, &(f.exp(tj) * xa));
                    if self.side(vj) == sb {
                        return Some(self.solve(xa, lo, tj, f_lo, vj, &f.v, &f.v_dot));
                    }
                    if self.side(vj) == self.sign_prev {
                        (lo, f_lo) = (tj, vj);
                    }
                }
                return Some(self.solve(xa, lo, len, f_lo, vb, &f.v, &f.v_dot));
            }
            return Some(self.solve(xa, 0.0, len, va, vb, &f.v, &f.v_dot));
        }
        if sb == self.sign_prev && self.side(va) == self.sign_prev {
            // Even number of crossings? v heads to zero at the start, away at the end.
            if sgn(da) == -self.sign_prev && sgn(db) == self.sign_prev {
                let te = self.solve(xa, 0.0, len, da, db, &f.v_dot, &f.v_ddot);
                let ve = dot(&f.v, &(f.exp(te) * xa));
                if self.side(ve) == -self.sign_prev {
                    return Some(self.solve(xa, 0.0, te, va, ve, &f.v, &f.v_dot));
                }
            }
        }
        None
    }

    /// Flows for `len` seconds from absolute time `t0`, applying every reset on the way.
    /// `phi_t` is `exp(A·len)ᵀ` when cached.
    pub(super) fn flow_for(
        &mut self,
        t0: f64,
        len: f64,
        phi_t: Option<&DMatrix<f64>>,
    ) -> Result<()> {
        let f = self.flow;
        let mut tau = 0.0;
        let mut first = true;
        while tau < len {
            let rem = len - tau;
            if t0 + tau < self.dwell_until {
                // Inside the dwell time after a reset: flow without crossing checks.
                let to_dwell = self.dwell_until - (t0 + tau);
                let skip = to_dwell.min(rem);
                self.v_now = None;
                self.x = match (first && skip == len, phi_t) {
                    (true, Some(p)) => p.tr_mul(&self.x),
                    _ => f.exp(skip) * &self.x,
                };
                first = false;
                tau += skip;
                if to_dwell <= rem {
                    self.dwell_until = f64::NEG_INFINITY;
                    // v may have jumped at the reset (direct feedthrough): its side now.
                    let vn = self.side(dot(&f.v, &self.x));
                    if vn != 0 {
                        self.sign_prev = vn;
                    }
                }
                continue;
            }
            let mut x_end = std::mem::take(&mut self.buf);
            match (first, phi_t) {
                (true, Some(p)) => matvec(p, &self.x, &mut x_end),
                _ => f.exp(rem).mul_to(&self.x, &mut x_end),
            };
            first = false;
            let at_start = self.v_now.unwrap_or_else(|| self.v_and_rate(&self.x));
            let at_end = self.v_and_rate(&x_end);
            let hit = self.crossing(&self.x, at_start, at_end, rem);
            match hit {
                None => {
                    self.buf = std::mem::replace(&mut self.x, x_end);
                    self.v_now = Some(at_end);
                    if self.sign_prev == 0 {
                        self.sign_prev = self.side(dot(&f.v, &self.x));
                    }
                    return Ok(());
                }
                Some(tc) => {
                    self.buf = x_end;
                    let mut xc = if tc > 0.0 {
                        f.exp(tc) * &self.x
                    } else {
                        self.x.clone()
                    };
                    let r = f.reset.clone();
                    let before = self.events.as_ref().map(|_| xc.clone());
                    let xr = &f.jump * xc.rows(r.start, r.len());
                    xc.rows_mut(r.start, r.len()).copy_from(&xr);
                    let t_reset = t0 + tau + tc;
                    // A linear loop (no reset states) has crossings but no resets.
                    if !r.is_empty() {
                        self.resets.push(t_reset);
                        if let (Some(events), Some(before)) = (self.events.as_mut(), before) {
                            events.push(ResetEvent {
                                t_s: t_reset,
                                before,
                                after: xc.clone(),
                            });
                        }
                    }
                    if self.resets.len() > self.max_resets {
                        return Err(Error::Numerics(format!(
                            "more than {} resets by t = {t_reset} s (Zeno behaviour?)",
                            self.max_resets
                        )));
                    }
                    self.sign_prev = -self.sign_prev;
                    self.dwell_until = t_reset + self.dwell;
                    self.x = xc;
                    self.v_now = None;
                    tau += tc;
                }
            }
        }
        Ok(())
    }
}

/// Balances the flow `a` in place by a diagonal power-of-two similarity
/// `a ← D⁻¹ a D` ([`crate::lti::statespace::balance`]), with its output `rows` (`row ← row·D`)
/// and the reset map `jump` on the states `reset` (`D_R⁻¹ jump D_R`); returns `D`
/// (`X_physical = D · X`).
pub(super) fn balance_flow(
    a: &mut DMatrix<f64>,
    rows: &mut [&mut RowDVector<f64>],
    reset: &std::ops::Range<usize>,
    jump: &mut DMatrix<f64>,
) -> DVector<f64> {
    let nn = a.nrows();
    let scale = crate::lti::statespace::balance(a);
    for i in 0..nn {
        for j in 0..nn {
            a[(i, j)] *= scale[j] / scale[i];
        }
    }
    for row in rows.iter_mut() {
        row.component_mul_assign(&scale.transpose());
    }
    for i in 0..reset.len() {
        for j in 0..reset.len() {
            jump[(i, j)] *= scale[reset.start + j] / scale[reset.start + i];
        }
    }
    scale
}
