//! Exact continuous-time simulation of the reset loop with event location (docs/method.md §7).
//!
//! Method. The closed loop `ẋ = A x + B r` ([`ResetLoop::closed_loop`]) and the reference
//! generator `ż = A_g z, r = c_g z` ([`Reference::generator`]) form one autonomous linear
//! flow `Ẋ = A_aug X`, propagated exactly by `exp(A_aug h)` (nalgebra's Padé
//! scaling-and-squaring, cached for the fixed internal step `h`). `A_aug` is first
//! balanced by a diagonal power-of-two similarity (Parlett–Reinsch, as LAPACK `gebal`),
//! which changes no value but keeps the exponential accurate for badly scaled
//! realisations (controllable canonical forms with ω² ≈ 10⁷ entries).
//!
//! Event location. The reset input `v(τ) = c_v exp(A τ) X` is checked at both ends of
//! every step. A sign change brackets a crossing; two crossings inside one step (v dips
//! through zero and back) are caught by the derivative test — `v` heading towards zero
//! at the start and away from it at the end — followed by locating the extremum
//! (root of `v̇`) and testing the sign of `v` there. The internal step is at most
//! `0.2/ρ(A_aug)` (ρ: spectral radius), so `v` has at most one extremum per step in
//! practice. Crossings are refined by a bracket-safeguarded Newton iteration
//! (Numerical Recipes `rtsafe`) on the exact trajectory, `v̇ = c_v A exp(Aτ) X` being
//! exact too, to |Δτ| ≤ 1e-14 s; the jump `x_R⁺ = A_ρ x_R` is applied at that instant
//! and the flow continues from it.
//!
//! Anti-chattering rule. A reset happens only on a *strict* sign change of `v`: the sign
//! of the last non-zero value of `v` is remembered, and a reset occurs when `v` takes the
//! opposite non-zero sign. "Zero" is the band `|v| ≤ zero_band` (default
//! `1e-12 ·` reference scale), so that round-off at a tangency is not a crossing.
//! Touching zero (or staying at 0) resets nothing; a crossing exactly on a step boundary
//! (`v = 0` there) is reset once, at that boundary.
//! After a reset the crossing test is suspended for a dwell time `ε`
//! (default `1e-9 · t_end`), which excludes Zeno sequences of resets.
//!
//! Divergence: when `|e|` or `|y|` exceeds `divergence_factor ·` [`Reference::scale`]
//! (both are in the reference's unit), or `u` or a state becomes non-finite, the run
//! stops with [`Outcome::Unstable`]. `u` has the loop's own scale (a voice-coil stage
//! needs 10⁴ times the control effort of a piezo for the same motion), so it is not
//! compared with the reference.

use nalgebra::{DMatrix, DVector, RowDVector};

use crate::error::{positive, Error, Result};
use crate::numerics::root_finding::newton_in_bracket;

use super::reference::Reference;
use super::{dot, matvec, sgn, Outcome, ResetLoop, Trajectory};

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

impl Flow {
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

/// Exact hybrid simulation of `system` driven by `reference` from a zero initial state,
/// recorded at `k · dt_s`, `k = 0 … round(t_end_s/dt_s)` (see the module doc for the
/// method and the reset rule). Returns the trajectory (with [`Outcome::Unstable`] if the
/// loop diverged) or an error for invalid options / models / a Zeno run.
///
/// # Example
/// A Clegg integrator in loop with `1/(s + 1)` and gain 5: until its first reset the loop
/// is linear, `E(s) = (s + 1)/(s² + s + 5)` for a unit step, whose first zero crossing is
/// at `t1 = (π − atan(2ω_d))/ω_d`, `ω_d = √4.75` — where the first reset must be.
/// ```
/// use resetshape::lti::statespace::StateSpace;
/// use resetshape::reset::ResetElement;
/// use resetshape::simulation::{simulate_exact, ExactOptions, Reference, ResetLoop};
/// use nalgebra::{DMatrix, DVector, RowDVector};
///
/// let plant = StateSpace::new(
///     DMatrix::from_element(1, 1, -1.0),
///     DVector::from_element(1, 1.0),
///     RowDVector::from_element(1, 1.0),
///     0.0,
/// )?;
/// let lp = ResetLoop::new(
///     StateSpace::gain(5.0),
///     Some(ResetElement::clegg()),
///     StateSpace::gain(1.0),
///     plant,
/// )?;
/// let step = Reference::Step { amplitude: 1.0 };
/// let t = simulate_exact(&lp, &step, &ExactOptions::new(2.0, 1e-3))?;
/// let wd = 4.75_f64.sqrt();
/// let t1 = (std::f64::consts::PI - (2.0 * wd).atan()) / wd;
/// assert!((t.reset_times_s[0] - t1).abs() < 1e-9);
/// # Ok::<(), resetshape::Error>(())
/// ```
///
/// # Errors
/// Invalid options (non-positive horizon or step), an invalid reference or loop, more
/// resets than `max_resets` (a Zeno run).
pub fn simulate_exact(
    system: &ResetLoop,
    reference: &Reference,
    opts: &ExactOptions,
) -> Result<Trajectory> {
    reference.validate().map_err(|e| e.within("reference"))?;
    positive("t_end_s", opts.t_end_s)?;
    positive("dt_s", opts.dt_s)?;
    positive("divergence_factor", opts.divergence_factor)?;
    if let Some(h) = opts.max_step_s {
        positive("max_step_s", h)?;
    }
    let dwell = match opts.min_dwell_s {
        Some(d) => positive("min_dwell_s", d)?,
        None => 1e-9 * opts.t_end_s,
    };
    let band = match opts.zero_band {
        Some(b) => crate::error::non_negative("zero_band", b)?,
        None => 1e-12 * reference.scale(),
    };
    if system.plant_delay_s > 0.0 {
        return super::delayed::simulate_delayed(system, reference, opts, dwell, band);
    }
    let cl = system.closed_loop()?;
    let g = reference.generator();
    let (n, nz) = (cl.a.nrows(), g.a.nrows());
    let nn = n + nz;
    let mut a = DMatrix::zeros(nn, nn);
    a.view_mut((0, 0), (n, n)).copy_from(&cl.a);
    a.view_mut((0, n), (n, nz)).copy_from(&(&cl.b * &g.c));
    a.view_mut((n, n), (nz, nz)).copy_from(&g.a);
    let aug = |m: &super::OutputMap| {
        let mut row = RowDVector::zeros(nn);
        row.columns_mut(0, n).copy_from(&m.c);
        row.columns_mut(n, nz).copy_from(&(&g.c * m.d));
        row
    };
    let (mut v, mut e, mut u, mut y) = (aug(&cl.v), aug(&cl.e), aug(&cl.u), aug(&cl.y));
    // Zero crossings are located on the trigger signal (`v` without a trigger filter).
    let mut trig = aug(cl.trigger_signal());
    let mut r = RowDVector::zeros(nn);
    r.columns_mut(n, nz).copy_from(&g.c);

    let rs = cl.reset_states.clone();
    let mut jump = cl.a_rho.clone();
    let scale = balance_flow(
        &mut a,
        &mut [&mut v, &mut trig, &mut e, &mut u, &mut y, &mut r],
        &rs,
        &mut jump,
    );
    let v_dot = &trig * &a;
    let v_ddot = &v_dot * &a;
    let flow = Flow {
        a,
        scale,
        v: trig,
        v_rec: v,
        v_dot,
        v_ddot,
        r,
        e,
        u,
        y,
        reset: rs,
        jump,
        gen_start: n,
    };

    let n_out = (opts.t_end_s / opts.dt_s).round().max(1.0) as usize;
    let rho = crate::numerics::eigen::eigenvalues(&flow.a)?
        .iter()
        .fold(0.0_f64, |m, l| m.max(l.norm()));
    let h_max = opts.max_step_s.unwrap_or(if rho > 0.0 {
        MAX_STEP_TIMES_RHO / rho
    } else {
        opts.dt_s
    });
    let m_f = (opts.dt_s / h_max).ceil().max(1.0);
    if m_f.is_nan() || m_f * n_out as f64 > crate::limits::MAX_FLOW_SUBSTEPS {
        return Err(Error::Numerics(format!(
            "the loop is too stiff for the exact simulation: its fastest mode (spectral radius \
             {rho:.3e} rad/s) needs {m_f:.3e} substeps per output step, {:.3e} in all, more than \
             the limit {:e}; check the damping ratios and corner frequencies",
            m_f * n_out as f64,
            crate::limits::MAX_FLOW_SUBSTEPS
        )));
    }
    let m = m_f as usize;
    let h = opts.dt_s / m as f64;
    let phi_h_t = flow.exp(h).transpose();

    let set_generator = |x: &mut DVector<f64>, z: &DVector<f64>| {
        for k in 0..nz {
            x[flow.gen_start + k] = z[k] / flow.scale[flow.gen_start + k];
        }
    };
    let mut xb = DVector::zeros(nn);
    set_generator(&mut xb, &g.z0);
    let mut run = Run {
        flow: &flow,
        x: xb,
        sign_prev: 0,
        dwell,
        band,
        dwell_until: f64::NEG_INFINITY,
        max_resets: opts.max_resets,
        resets: Vec::new(),
        buf: DVector::zeros(nn),
        v_now: None,
        events: None,
    };
    // Starting exactly at v = 0, the side v is heading to counts as its sign.
    run.sign_prev = match run.side(dot(&flow.v, &run.x)) {
        0 => sgn(dot(&flow.v_dot, &run.x)),
        s => s,
    };

    let bound = opts.divergence_factor * reference.scale();
    let mut traj = Trajectory::with_capacity(n_out + 1);
    // Rows r, e, v, u, y stacked (transposed for `matvec`).
    let outputs_t = DMatrix::from_rows(&[
        flow.r.clone(),
        flow.e.clone(),
        flow.v_rec.clone(),
        flow.u.clone(),
        flow.y.clone(),
    ])
    .transpose();
    let mut sig = DVector::zeros(5);
    // `e` and `y` are in the reference's unit and judged against its scale; `u` is in
    // the actuator's unit, whose scale is the loop's own (a plant ×10⁵ with KP ×10⁻⁵ is
    // the same loop): it must stay finite. An unstable mode of the loop shows in `y`
    // (an unstable plant mode cannot be cancelled: such plants are refused).
    let mut record = |traj: &mut Trajectory, t: f64, x: &DVector<f64>| -> bool {
        matvec(&outputs_t, x, &mut sig);
        let (r, e, v, u, y) = (sig[0], sig[1], sig[2], sig[3], sig[4]);
        traj.push(t, r, e, v, u, y);
        [e, y].iter().all(|s| s.is_finite() && s.abs() <= bound)
            && u.is_finite()
            && x.iter().all(|s| s.is_finite())
    };
    record(&mut traj, 0.0, &run.x);

    let mut knot = 0;
    let knots = &g.knots;
    let mut t = 0.0;
    'outer: for k in 1..=n_out {
        for s in 0..m {
            let t_next = ((k - 1) * m + s + 1) as f64 * h;
            while knot < knots.len() && knots[knot].0 <= t_next + STEP_MATCH_RELATIVE * h {
                let tk = knots[knot].0.max(t);
                if tk > t {
                    let len = tk - t;
                    let cached = (len - h).abs() <= STEP_MATCH_RELATIVE * h;
                    run.flow_for(t, len, cached.then_some(&phi_h_t))?;
                    t = tk;
                }
                set_generator(&mut run.x, &knots[knot].1);
                run.v_now = None;
                knot += 1;
            }
            if t_next > t {
                let len = t_next - t;
                let cached = (len - h).abs() <= STEP_MATCH_RELATIVE * h;
                run.flow_for(t, len, cached.then_some(&phi_h_t))?;
            }
            t = t_next;
        }
        if !record(&mut traj, k as f64 * opts.dt_s, &run.x) {
            traj.outcome = Outcome::Unstable {
                t_s: k as f64 * opts.dt_s,
            };
            break 'outer;
        }
    }
    traj.reset_times_s = run.resets;
    Ok(traj)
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn balancing_is_an_exact_similarity() {
        // Reference: trace and determinant are similarity invariants; powers of two are exact.
        let a = DMatrix::from_row_slice(3, 3, &[0.0, 1.0, 0.0, 0.0, 0.0, 1.0, -2e10, -3e7, -4e3]);
        let d = crate::lti::statespace::balance(&a);
        let mut b = a.clone();
        for i in 0..3 {
            for j in 0..3 {
                b[(i, j)] *= d[j] / d[i];
            }
            assert_eq!(d[i].log2().fract(), 0.0);
        }
        // Invariants of a similarity: trace and determinant.
        assert_eq!(a.trace(), b.trace());
        let (da, db) = (a.determinant(), b.determinant());
        assert!((da - db).abs() < 1e-12 * da.abs(), "{da} vs {db}");
        assert!(b.amax() < a.amax() / 100.0);
    }
}
