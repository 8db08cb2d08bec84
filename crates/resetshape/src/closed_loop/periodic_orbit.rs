//! The exact periodic orbit of a reset loop under `r = sin ωt` with any number of resets per
//! period (docs/method.md §5): shooting on the period map with event-located resets.
//!
//! [`crate::closed_loop::steady_state::periodic_steady_state`] solves the orbit in closed
//! form under the hypothesis of one reset per half period and refuses when the trigger
//! changes sign between two resets. This module assumes no reset count.
//!
//! # Method
//! - Closed loop between resets `ẋ = A x + b r` ([`ResetLoop::closed_loop`], balanced by a
//!   diagonal similarity as in the simulator), reset map `x⁺ = J x` on a strict sign change
//!   of the trigger `v = c_v x + d_v r` (`v`, or `C_s·v` with a shaping filter).
//! - Split `x = x_p + z`, `x_p(t) = Im(X e^{jωt})`, `X = (jωI − A)⁻¹ b`: the free part obeys
//!   `ż = A z` between resets and jumps to `J(z + x_p) − x_p` at a reset. So
//!   `v(t) = p cos ωt + q sin ωt + c_v z(t)` is exact on a grid `z_{k+1} = e^{Ah} z_k`.
//! - Period map `Φ: x(0) ↦ x(T)`, `T = 2π/ω`: steps `h ≤ min(T/min_steps, 0.2/ρ(A))` (as
//!   the simulator, `v` has at most one extremum per step); a sign change in a step, or an
//!   extremum across zero found by the derivative test, is located by bracket-safeguarded
//!   Newton on the exact flow; after a reset the test is suspended for `1e-9·T` (the
//!   simulator's anti-chattering rule).
//! - Its Jacobian (the monodromy matrix) is exact: `M = ∏ S_k e^{A L_k}` over the
//!   reset-to-reset segments, with the saltation matrix of each reset
//!   `S = J + (f⁺ − J f⁻) c_v / v̇⁻` (`f∓` the flow just before / after it; the reset
//!   instant moves with a perturbation).
//! - Newton on `x ↦ Φ(x) − x`, `x ← x − (M − I)⁻¹(Φ(x) − x)`, from the base-linear forced
//!   state `x_p(0)`; a Newton step that does not reduce the residual is replaced by a
//!   fixed-point step `x ← Φ(x)` (one simulated period, which converges on an attracting
//!   orbit whatever its reset count changes). At most `max_iterations` steps; converged
//!   when `|Φ(x) − x| ≤ tolerance · max(|X|, |x|)`.
//! - The orbit must attract: the spectral radius of `M` is below 1.
//! - Harmonics, exact, for `e = c_e x + d_e r`:
//!   `E_n = (c_e X + d_e)[n = 1] + (2j/T) Σ_k e^{−jnωt_k} c_e (A − jnωI)⁻¹ (e^{−jnωL_k} z_k⁻ − z_k⁺)`
//!   over the segments `[t_k, t_k + L_k)` (`z_k⁺` after the reset at `t_k`, `z_k⁻` at the
//!   end of the segment), the closed form of the Fourier integral of `c_e e^{Aτ} z_k⁺`.
//!   Phasor convention as [`mod@crate::simulation::harmonics`]:
//!   `e(t) = Σ |E_n| sin(nωt + ∠E_n)`.
//! - `max_t |e(t)|`: the step samples, the best local maxima refined by golden-section
//!   search on the exact flow.

use nalgebra::{DMatrix, DVector, RowDVector};
use num_complex::Complex64;
use std::f64::consts::PI;

use crate::closed_loop::reset_loop::{OutputMap, ResetLoop};
use crate::error::{positive, Error, Result};
use crate::lti::frequency::hz;
use crate::lti::statespace::balance;
use crate::numerics::dense::{dot, matvec, sgn};
use crate::numerics::eigen::eigenvalues;
use crate::numerics::extremum::golden_max_to;
use crate::numerics::root_finding::newton_in_bracket;

/// Default of [`OrbitSettings::tolerance`]: the period-map residual, relative to the
/// forced response, at which the orbit is accepted.
pub const ORBIT_TOL: f64 = 1e-11;

/// Default of [`OrbitSettings::max_iterations`] (Newton or fixed-point steps).
pub const ORBIT_MAX_ITERATIONS: usize = 80;

/// Default of [`OrbitSettings::min_steps_per_period`].
pub const ORBIT_MIN_STEPS: usize = 512;

/// Default of [`OrbitSettings::max_resets_per_period`]. The describing functions describe
/// two resets per period; the loops of the repository's examples settle on 2 to 6. A pass
/// of the period map with more resets than this chatters: its cost grows with every reset
/// (an exponential per reset and per root-finding step; thousands per period on an
/// overdamped plant at 1 Hz took seconds per frequency), and no describing function
/// describes it.
pub const ORBIT_MAX_RESETS: usize = 64;

/// Largest number of steps per period: beyond it the loop is too stiff for this frequency.
/// A describing-function check computes some 150 orbits of two or three passes each; at
/// this bound a pass of a 10-state loop costs about 40 ms, so the check takes seconds. The
/// repository's examples need at most 161 044 (`configs/p621_shaped.toml` at 1 Hz); a CgLp
/// with its lead pole at 10 MHz needed 1.8 million at 173 Hz and the check took 12 s with
/// the former bound of 2 million.
pub const ORBIT_MAX_STEPS: usize = 500_000;

/// Step bound `STEP_RHO/ρ(A)` (as [`crate::simulation::hybrid`]).
const STEP_RHO: f64 = 0.2;

/// Bracket width (relative to two steps) at which a peak of `|e|` is no longer refined.
const PEAK_TOL: f64 = 1e-6;

/// Settings of [`periodic_orbit`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrbitSettings {
    /// Newton or fixed-point steps at most.
    pub max_iterations: usize,
    /// Period-map residual at which the orbit is accepted, relative to `max(|X|, |x|)`
    /// (balanced coordinates).
    pub tolerance: f64,
    /// Steps per period at least (more when the loop is fast: `h ≤ 0.2/ρ(A)`).
    pub min_steps_per_period: usize,
    /// Harmonics `n = 1 ..= max_harmonic` of `e` are returned.
    pub max_harmonic: usize,
    /// Resets in one pass of the period map at most: beyond it the pass stops with an
    /// error (the loop chatters at this frequency).
    pub max_resets_per_period: usize,
}

impl Default for OrbitSettings {
    fn default() -> Self {
        Self {
            max_iterations: ORBIT_MAX_ITERATIONS,
            tolerance: ORBIT_TOL,
            min_steps_per_period: ORBIT_MIN_STEPS,
            max_harmonic: 1,
            max_resets_per_period: ORBIT_MAX_RESETS,
        }
    }
}

/// The exact periodic orbit of a reset loop under `r = sin ωt` (module doc). Amplitude 1:
/// the loop is homogeneous (the reset condition `v = 0` does not depend on the scale), so
/// for `r = A sin ωt` every signal scales by `A`.
#[derive(Debug, Clone, PartialEq)]
pub struct PeriodicOrbit {
    /// Input frequency (rad/s).
    pub omega: f64,
    /// Closed-loop state at `t = 0` (`r = 0`, rising), physical coordinates.
    pub x0: DVector<f64>,
    /// Phases `ωt` (rad, in `[0, 2π)`) of the resets in one period, in order.
    pub reset_phases: Vec<f64>,
    /// Phasors of `e` at `n = 1 ..= max_harmonic` (index `n − 1`), reference amplitude 1.
    pub e_harmonics: Vec<Complex64>,
    /// `max_t |e(t)|` over the period, reference amplitude 1.
    pub e_peak: f64,
    /// Spectral radius of the monodromy matrix (resets' saltation included): < 1, the
    /// rate per period at which the loop settles on the orbit.
    pub multiplier: f64,
    /// Newton or fixed-point steps taken.
    pub iterations: usize,
    /// Final period-map residual, relative (see [`OrbitSettings::tolerance`]).
    pub residual: f64,
    /// Steps per period of each period-map evaluation (the cost: about one simulated
    /// period per evaluation, `iterations + 1` to `2·iterations + 1` evaluations).
    pub steps_per_period: usize,
}

impl PeriodicOrbit {
    /// Resets in one period.
    pub fn resets_per_period(&self) -> usize {
        self.reset_phases.len()
    }

    /// The first harmonic of `e`.
    pub fn e1(&self) -> Complex64 {
        self.e_harmonics[0]
    }
}

fn numerics(msg: String) -> Error {
    Error::Numerics(msg)
}

/// The loop in balanced coordinates with what the period map needs.
struct Flow {
    omega: f64,
    period: f64,
    a: DMatrix<f64>,
    b: DVector<f64>,
    /// `x = diag(s) x̃`.
    s: DVector<f64>,
    jump: DMatrix<f64>,
    linear: bool,
    x_forced: DVector<Complex64>,
    x_re: DVector<f64>,
    x_im: DVector<f64>,
    cv: RowDVector<f64>,
    dv: f64,
    cva: RowDVector<f64>,
    cvaa: RowDVector<f64>,
    /// `v_p(θ) = p cos θ + q sin θ`.
    p: f64,
    q: f64,
    ce: RowDVector<f64>,
    /// `c_e X + d_e`: the forced part of `e`.
    e_forced: Complex64,
    steps: usize,
    h: f64,
    /// `e^{Ah}ᵀ` (for [`matvec`]).
    step_exp_t: DMatrix<f64>,
    band: f64,
    dwell: f64,
    max_resets: usize,
}

/// One reset-to-reset segment `[t0, t0 + len)` of a pass, free part `z0` after its
/// opening reset and `z_end` at its end.
struct Segment {
    t0: f64,
    len: f64,
    z0: DVector<f64>,
    z_end: DVector<f64>,
}

/// One evaluation of the period map.
struct Pass {
    x_end: DVector<f64>,
    monodromy: DMatrix<f64>,
    segments: Vec<Segment>,
    reset_times: Vec<f64>,
    /// `|v̇|` just before each reset, relative to `ω·|v_p|`.
    reset_rates: Vec<f64>,
    /// `(t, e)` at the step ends and the resets.
    samples: Vec<(f64, f64)>,
}

impl Flow {
    fn new(lp: &ResetLoop, omega: f64, settings: &OrbitSettings) -> Result<Self> {
        positive("omega", omega)?;
        let cl = lp.closed_loop()?;
        let n = cl.a.nrows();
        let s = balance(&cl.a);
        let a = DMatrix::from_fn(n, n, |i, j| cl.a[(i, j)] * s[j] / s[i]);
        let b = DVector::from_fn(n, |i, _| cl.b[i] / s[i]);
        let mut jump = DMatrix::<f64>::identity(n, n);
        let rs = cl.reset_states.clone();
        for i in 0..rs.len() {
            for j in 0..rs.len() {
                jump[(rs.start + i, rs.start + j)] =
                    cl.a_rho[(i, j)] * s[rs.start + j] / s[rs.start + i];
            }
        }
        let row = |m: &OutputMap| m.c.component_mul(&s.transpose());
        let (cv, dv) = (row(cl.trigger_signal()), cl.trigger_signal().d);
        let (ce, de) = (row(&cl.e), cl.e.d);
        let eye = DMatrix::<Complex64>::identity(n, n);
        let m = eye * Complex64::new(0.0, omega) - a.map(|x| Complex64::new(x, 0.0));
        let x_forced = m
            .lu()
            .solve(&b.map(|x| Complex64::new(x, 0.0)))
            .ok_or_else(|| {
                numerics(format!(
                    "jω at {:.6} Hz is an eigenvalue of the closed loop: no forced response",
                    hz(omega)
                ))
            })?;
        let (x_re, x_im) = (x_forced.map(|z| z.re), x_forced.map(|z| z.im));
        let cplx = |r: &RowDVector<f64>| r.map(|x| Complex64::new(x, 0.0));
        let e_forced = (cplx(&ce) * &x_forced)[0] + de;
        // x_p(θ) = X_im cos θ + X_re sin θ.
        let p = (&cv * &x_im)[0];
        let q = (&cv * &x_re)[0] + dv;
        let period = 2.0 * PI / omega;
        let rho = eigenvalues(&a)?
            .iter()
            .fold(0.0_f64, |m, l| m.max(l.norm()));
        let need = (period * rho / STEP_RHO).ceil();
        let steps = need.max(settings.min_steps_per_period.max(8) as f64);
        if !steps.is_finite() || steps > ORBIT_MAX_STEPS as f64 {
            return Err(numerics(format!(
                "at {:.6} Hz the loop is too stiff for the periodic orbit: its fastest mode \
                 ({rho:.3e} rad/s) needs {steps:.3e} steps per period, more than {ORBIT_MAX_STEPS}",
                hz(omega)
            )));
        }
        let steps = steps as usize;
        let h = period / steps as f64;
        let cva = &cv * &a;
        let cvaa = &cva * &a;
        let amp = p.hypot(q);
        Ok(Self {
            omega,
            period,
            step_exp_t: (&a * h).exp().transpose(),
            cva,
            cvaa,
            a,
            b,
            s,
            jump,
            linear: lp.reset.is_none() || rs.is_empty(),
            x_forced,
            x_re,
            x_im,
            cv,
            dv,
            p,
            q,
            ce,
            e_forced,
            steps,
            h,
            band: 1e-12 * amp.max(f64::MIN_POSITIVE),
            dwell: 1e-9 * period,
            max_resets: settings.max_resets_per_period,
        })
    }

    fn xp(&self, t: f64) -> DVector<f64> {
        let th = self.omega * t;
        &self.x_im * th.cos() + &self.x_re * th.sin()
    }

    fn exp(&self, tau: f64) -> DMatrix<f64> {
        (&self.a * tau).exp()
    }

    /// Trigger and its rate at `t` with free part `z`.
    fn v(&self, t: f64, z: &DVector<f64>) -> (f64, f64) {
        let th = self.omega * t;
        let (c, s) = (th.cos(), th.sin());
        (
            self.p * c + self.q * s + dot(&self.cv, z),
            self.omega * (self.q * c - self.p * s) + dot(&self.cva, z),
        )
    }

    /// Trigger, its rate and `e` at `t` with free part `z`.
    fn signals(&self, t: f64, z: &DVector<f64>) -> (f64, f64, f64) {
        let (s, c) = (self.omega * t).sin_cos();
        (
            self.p * c + self.q * s + dot(&self.cv, z),
            self.omega * (self.q * c - self.p * s) + dot(&self.cva, z),
            self.e_forced.im * c + self.e_forced.re * s + dot(&self.ce, z),
        )
    }

    fn v_ddot(&self, t: f64, z: &DVector<f64>) -> f64 {
        let th = self.omega * t;
        -self.omega * self.omega * (self.p * th.cos() + self.q * th.sin()) + dot(&self.cvaa, z)
    }

    fn e(&self, t: f64, z: &DVector<f64>) -> f64 {
        let th = self.omega * t;
        self.e_forced.im * th.cos() + self.e_forced.re * th.sin() + dot(&self.ce, z)
    }

    fn side(&self, v: f64) -> i8 {
        if v.abs() <= self.band {
            0
        } else {
            sgn(v)
        }
    }

    /// Root in `[lo, hi]` of `τ ↦ g(t + τ, e^{Aτ} z)` (`which`: 0 the trigger, 1 its rate),
    /// `g(lo)`, `g(hi)` of opposite signs: bracket-safeguarded Newton (Numerical Recipes
    /// `rtsafe`) to 1e-14 of the step.
    fn root(&self, t: f64, z: &DVector<f64>, (lo, hi): (f64, f64), which: u8) -> f64 {
        let eval = |tau: f64| {
            let zt = self.exp(tau) * z;
            let (v, vd) = self.v(t + tau, &zt);
            if which == 0 {
                (v, vd)
            } else {
                (vd, self.v_ddot(t + tau, &zt))
            }
        };
        let (f_lo, f_hi) = (eval(lo).0, eval(hi).0);
        newton_in_bracket(eval, (lo, f_lo), (hi, f_hi), 1e-14 * self.h, 100)
    }

    /// The first reset in `(0, len]` of the step from `(t, z)`, trigger and rate `va, da`
    /// there and `vb, db` at its end, if any, for the
    /// trigger last seen on side `sign` (the simulator's rule: a strict sign change).
    fn crossing(
        &self,
        t: f64,
        z: &DVector<f64>,
        (va, da): (f64, f64),
        (vb, db): (f64, f64),
        len: f64,
        sign: i8,
    ) -> Option<f64> {
        let (sa, sb) = (self.side(va), self.side(vb));
        if sb == -sign {
            return Some(if sgn(va) == -sgn(vb) {
                self.root(t, z, (0.0, len), 0)
            } else {
                0.0
            });
        }
        if sa == sign && sb == sign && sgn(da) == -sign && sgn(db) == sign && {
            // An extremum inside the step. The exact search below costs a matrix
            // exponential per iteration; it is skipped when the cubic Hermite interpolant
            // of (v, v̇) at the ends (error O(h⁴), a small fraction of the dip on a step
            // within 0.2/ρ) keeps its dip less than half-way to zero.
            let sv = |x: f64| f64::from(sign) * x;
            let dip = (0..=16)
                .map(|i| {
                    let u = i as f64 / 16.0;
                    let (u2, u3) = (u * u, u * u * u);
                    (2.0 * u3 - 3.0 * u2 + 1.0) * va
                        + (u3 - 2.0 * u2 + u) * len * da
                        + (3.0 * u2 - 2.0 * u3) * vb
                        + (u3 - u2) * len * db
                })
                .fold(f64::INFINITY, |m, x| m.min(sv(x)));
            dip <= 0.5 * sv(va).min(sv(vb))
        } {
            // Does the extremum cross zero?
            let te = self.root(t, z, (0.0, len), 1);
            let ze = self.exp(te) * z;
            let ve = self.v(t + te, &ze).0;
            if self.side(ve) == -sign {
                return Some(self.root(t, z, (0.0, te), 0));
            }
        }
        None
    }

    /// The period map from `x0` (balanced coordinates).
    fn pass(&self, x0: &DVector<f64>) -> Result<Pass> {
        let n = self.a.nrows();
        let t_end = self.period;
        let mut z = x0 - self.xp(0.0);
        let (v0, vd0) = self.v(0.0, &z);
        let mut sign = match self.side(v0) {
            0 => sgn(vd0),
            s => s,
        };
        let mut monodromy = DMatrix::<f64>::identity(n, n);
        let mut segments = Vec::new();
        let (mut reset_times, mut reset_rates) = (Vec::new(), Vec::new());
        let mut samples = Vec::with_capacity(self.steps + 8);
        samples.push((0.0, self.e(0.0, &z)));
        let (mut seg_t0, mut seg_z0) = (0.0, z.clone());
        let mut dwell_until = f64::NEG_INFINITY;
        let (mut t, mut k) = (0.0, 0usize);
        let mut z_b = DVector::zeros(n);
        // (v, v̇) at (t, z) when known.
        let mut at_start: Option<(f64, f64)> = None;
        let mut on_grid = true;
        let amp = self.p.hypot(self.q) * self.omega;
        while k < self.steps {
            let t_next = if k + 1 == self.steps {
                t_end
            } else {
                (k + 1) as f64 * self.h
            };
            let len = t_next - t;
            if t < dwell_until {
                let d = (dwell_until - t).min(len);
                z = self.exp(d) * &z;
                at_start = None;
                t += d;
                if t >= dwell_until {
                    dwell_until = f64::NEG_INFINITY;
                    let s = self.side(self.v(t, &z).0);
                    if s != 0 {
                        sign = s;
                    }
                }
                on_grid = false;
                if t >= t_next {
                    t = t_next;
                    on_grid = true;
                    k += 1;
                    samples.push((t, self.e(t, &z)));
                }
                continue;
            }
            // A whole step (from a grid point): the cached e^{Ah}. Its length differs from
            // h by the rounding of k·h only.
            if on_grid {
                matvec(&self.step_exp_t, &z, &mut z_b);
            } else {
                z_b.copy_from(&(self.exp(len) * &z));
            }
            let here = at_start.unwrap_or_else(|| self.v(t, &z));
            let (vb, db, eb) = self.signals(t_next, &z_b);
            let hit = if self.linear || sign == 0 {
                None
            } else {
                self.crossing(t, &z, here, (vb, db), len, sign)
            };
            match hit {
                None => {
                    std::mem::swap(&mut z, &mut z_b);
                    at_start = Some((vb, db));
                    t = t_next;
                    on_grid = true;
                    k += 1;
                    samples.push((t, eb));
                    if sign == 0 {
                        sign = self.side(self.v(t, &z).0);
                    }
                }
                Some(tau) => {
                    let zc = if tau > 0.0 {
                        self.exp(tau) * &z
                    } else {
                        z.clone()
                    };
                    let tc = t + tau;
                    samples.push((tc, self.e(tc, &zc)));
                    // Saltation matrix of this reset.
                    let xp = self.xp(tc);
                    let x_minus = &zc + &xp;
                    let x_plus = &self.jump * &x_minus;
                    let r = (self.omega * tc).sin();
                    let f_minus = &self.a * &x_minus + &self.b * r;
                    let f_plus = &self.a * &x_plus + &self.b * r;
                    let v_dot =
                        dot(&self.cv, &f_minus) + self.dv * self.omega * (self.omega * tc).cos();
                    reset_rates.push(v_dot.abs() / amp.max(f64::MIN_POSITIVE));
                    let salt = if v_dot != 0.0 {
                        &self.jump + (&f_plus - &self.jump * &f_minus) * &self.cv / v_dot
                    } else {
                        self.jump.clone()
                    };
                    monodromy = salt * self.exp(tc - seg_t0) * monodromy;
                    segments.push(Segment {
                        t0: seg_t0,
                        len: tc - seg_t0,
                        z0: seg_z0,
                        z_end: zc,
                    });
                    reset_times.push(tc);
                    z = x_plus - xp;
                    (seg_t0, seg_z0) = (tc, z.clone());
                    sign = -sign;
                    at_start = None;
                    on_grid = false;
                    dwell_until = tc + self.dwell;
                    t = tc;
                    if reset_times.len() > self.max_resets {
                        return Err(numerics(format!(
                            "at {:.6} Hz the loop chatters: more than {} resets in one period \
                             of the period map (the describing functions describe two)",
                            hz(self.omega),
                            self.max_resets
                        )));
                    }
                }
            }
        }
        monodromy = self.exp(t_end - seg_t0) * monodromy;
        segments.push(Segment {
            t0: seg_t0,
            len: t_end - seg_t0,
            z0: seg_z0,
            z_end: z.clone(),
        });
        let x_end = z + self.xp(t_end);
        if !x_end.iter().all(|x| x.is_finite()) {
            return Err(numerics("the period map is not finite".into()));
        }
        Ok(Pass {
            x_end,
            monodromy,
            segments,
            reset_times,
            reset_rates,
            samples,
        })
    }

    /// `e` at any `t` of a pass, on the exact flow of its segment.
    fn e_at(&self, pass: &Pass, t: f64) -> f64 {
        let i = pass
            .segments
            .partition_point(|s| s.t0 <= t)
            .saturating_sub(1);
        let s = &pass.segments[i];
        let z = self.exp(t - s.t0) * &s.z0;
        self.e(t, &z)
    }

    fn harmonics(&self, pass: &Pass, max_harmonic: usize) -> Result<Vec<Complex64>> {
        let n = self.a.nrows();
        let a = self.a.map(|x| Complex64::new(x, 0.0));
        let ce = self.ce.map(|x| Complex64::new(x, 0.0));
        let mut out = Vec::with_capacity(max_harmonic);
        for nh in 1..=max_harmonic.max(1) {
            let nw = nh as f64 * self.omega;
            let m = &a - DMatrix::<Complex64>::identity(n, n) * Complex64::new(0.0, nw);
            let lu = m.lu();
            let mut sum = Complex64::new(0.0, 0.0);
            for s in &pass.segments {
                let rhs = s.z_end.map(|x| Complex64::new(x, 0.0))
                    * Complex64::from_polar(1.0, -nw * s.len)
                    - s.z0.map(|x| Complex64::new(x, 0.0));
                let sol = lu.solve(&rhs).ok_or_else(|| {
                    numerics(format!(
                        "{nh}·ω at {:.6} Hz is an eigenvalue of the closed loop",
                        hz(self.omega)
                    ))
                })?;
                sum += Complex64::from_polar(1.0, -nw * s.t0) * (&ce * sol)[0];
            }
            let delta = Complex64::new(0.0, 2.0 / self.period) * sum;
            out.push(if nh == 1 {
                self.e_forced + delta
            } else {
                delta
            });
        }
        Ok(out)
    }

    fn peak(&self, pass: &Pass) -> f64 {
        let v = &pass.samples;
        let best = v.iter().fold(0.0_f64, |m, s| m.max(s.1.abs()));
        let mut cands: Vec<usize> = (0..v.len())
            .filter(|&i| {
                let here = v[i].1.abs();
                let l = if i == 0 { -1.0 } else { v[i - 1].1.abs() };
                let r = v.get(i + 1).map_or(-1.0, |s| s.1.abs());
                here >= l && here >= r && here >= 0.8 * best
            })
            .collect();
        cands.sort_by(|&i, &j| v[j].1.abs().total_cmp(&v[i].1.abs()));
        cands.truncate(6);
        let mut peak = best;
        for i in cands {
            let lo = v[i.saturating_sub(1)].0;
            let hi = v[(i + 1).min(v.len() - 1)].0;
            if hi > lo {
                let f = |t: f64| self.e_at(pass, t).abs();
                peak = peak.max(golden_max_to(&f, lo, hi, PEAK_TOL).1);
            }
        }
        peak
    }
}

/// The exact periodic orbit of `lp` under `r = sin ωt`, `omega` in rad/s, with any number
/// of resets per period (module doc): the reset phases, the harmonics of `e` up to
/// `settings.max_harmonic`, its peak, the orbit's multiplier.
///
/// # Example
/// A FORE in loop with `300/(s + 10)` at 80 Hz has two resets per period, and its orbit is the
/// closed-form two-resets steady state
/// ([`crate::closed_loop::steady_state::periodic_steady_state`]):
/// ```
/// use nalgebra::{DMatrix, DVector, RowDVector};
/// use resetshape::closed_loop::periodic_orbit::{periodic_orbit, OrbitSettings};
/// use resetshape::closed_loop::pseudo_sensitivity::HarmonicSettings;
/// use resetshape::closed_loop::steady_state::periodic_steady_state;
/// use resetshape::lti::statespace::StateSpace;
/// use resetshape::reset::ResetElement;
/// use resetshape::simulation::ResetLoop;
///
/// let plant = StateSpace::new(
///     DMatrix::from_element(1, 1, -10.0),
///     DVector::from_element(1, 10.0),
///     RowDVector::from_element(1, 30.0),
///     0.0,
/// )?;
/// let lp = ResetLoop::new(
///     StateSpace::gain(2.0),
///     Some(ResetElement::fore(50.0, 0.2)?),
///     StateSpace::gain(1.0),
///     plant,
/// )?;
/// let w = 2.0 * std::f64::consts::PI * 80.0;
/// let orbit = periodic_orbit(&lp, w, &OrbitSettings::default())?;
/// let two = periodic_steady_state(&lp, w, &HarmonicSettings::default())?;
/// assert_eq!(orbit.resets_per_period(), 2);
/// assert!((orbit.e1() - two.e_odd[0]).norm() < 1e-9 * two.e_odd[0].norm());
/// assert!((orbit.e_peak - two.e_peak).abs() < 1e-9 * two.e_peak);
/// # Ok::<(), resetshape::Error>(())
/// ```
///
/// # Errors
/// `omega` not positive, an ill-posed loop, `jω` (or `jnω`) an eigenvalue of the closed
/// loop, a loop too stiff for the step bound ([`ORBIT_MAX_STEPS`]), no convergence within
/// `settings.max_iterations` (the residual reached is said), an orbit that does not
/// attract (multiplier ≥ 1) or that grazes the reset surface (a tangential crossing).
pub fn periodic_orbit(
    lp: &ResetLoop,
    omega: f64,
    settings: &OrbitSettings,
) -> Result<PeriodicOrbit> {
    positive("tolerance", settings.tolerance)?;
    let flow = Flow::new(lp, omega, settings)?;
    let n = flow.a.nrows();
    let eye = DMatrix::<f64>::identity(n, n);
    let forced = flow.x_forced.norm();
    let resid = |x: &DVector<f64>, p: &Pass| (&p.x_end - x).norm() / forced.max(x.norm());
    let mut x = flow.xp(0.0);
    let mut cur = flow.pass(&x)?;
    let mut res = resid(&x, &cur);
    let mut iterations = 0;
    while res > settings.tolerance {
        if iterations == settings.max_iterations {
            return Err(numerics(format!(
                "at {:.6} Hz the periodic orbit did not converge in {} iterations (period-map \
                 residual {res:.3e}, tolerance {:.1e}): no attracting periodic orbit, or a \
                 reset count that keeps changing",
                hz(omega),
                settings.max_iterations,
                settings.tolerance
            )));
        }
        iterations += 1;
        let newton = (&cur.monodromy - &eye)
            .lu()
            .solve(&(&cur.x_end - &x))
            .map(|d| &x - d);
        let mut accepted = false;
        if let Some(xn) = newton {
            if let Ok(pn) = flow.pass(&xn) {
                let rn = resid(&xn, &pn);
                if rn < res {
                    (x, cur, res) = (xn, pn, rn);
                    accepted = true;
                }
            }
        }
        if !accepted {
            x = cur.x_end.clone();
            cur = flow.pass(&x)?;
            res = resid(&x, &cur);
        }
    }
    let multiplier = eigenvalues(&cur.monodromy)?
        .iter()
        .fold(0.0_f64, |m, l| m.max(l.norm()));
    if multiplier >= 1.0 || !multiplier.is_finite() {
        return Err(numerics(format!(
            "at {:.6} Hz the periodic orbit with {} resets per period does not attract \
             (largest multiplier {multiplier:.6}): the loop does not settle on it",
            hz(omega),
            cur.reset_times.len()
        )));
    }
    if let Some(r) = cur.reset_rates.iter().find(|&&r| r <= 1e-9) {
        return Err(numerics(format!(
            "at {:.6} Hz the periodic orbit grazes the reset surface (trigger rate {r:.1e} of \
             its scale at a reset): the reset count is not robust there",
            hz(omega)
        )));
    }
    let e_harmonics = flow.harmonics(&cur, settings.max_harmonic)?;
    let e_peak = flow.peak(&cur);
    Ok(PeriodicOrbit {
        omega,
        x0: x.component_mul(&flow.s),
        reset_phases: cur.reset_times.iter().map(|t| omega * t).collect(),
        e_harmonics,
        e_peak,
        multiplier,
        iterations,
        residual: res,
        steps_per_period: flow.steps,
    })
}
