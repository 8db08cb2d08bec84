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

use super::reference::Reference;
use super::{dot, matvec, sgn, Outcome, ResetLoop, Trajectory};

pub use super::event_flow::ExactOptions;
use super::event_flow::{Flow, FlowRows, Run, MAX_STEP_TIMES_RHO, STEP_MATCH_RELATIVE};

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
    let mut r = RowDVector::zeros(nn);
    r.columns_mut(n, nz).copy_from(&g.c);
    // Zero crossings are located on the trigger signal (`v` without a trigger filter).
    let rows = FlowRows {
        v: aug(&cl.v),
        trigger: aug(cl.trigger_signal()),
        e: aug(&cl.e),
        u: aug(&cl.u),
        y: aug(&cl.y),
        r,
    };
    let flow = Flow::balanced(a, rows, cl.reset_states.clone(), cl.a_rho.clone(), n);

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
