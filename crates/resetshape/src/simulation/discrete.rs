//! The digital reset controller: one representation, run by the sampled simulator
//! ([`super::sampled`]) and written out by `export` (C, Rust, JSON are renderings of it).
//!
//! From the error `e_k` to the command `u_k` (docs/method.md §7 order):
//! 1. `v_k` = `pre`(e) (KP and the blocks before the reset element);
//! 2. the reset element's base-linear state update with input `v_k`; then the trigger
//!    `s_k` (= `v_k`, or the shaping filter `C_s`'s output); if `s_k` lies outside the band
//!    `|s| ≤ δ` and has the strict opposite sign of the last sample of `s` that lay
//!    outside it, the reset map `x_R ← A_ρ x_R` is applied;
//! 3. `w_k = C_R x_R + D_R v_k`, `u_k` = `post`(w);
//! 4. saturation `[u_min, u_max]` (optional), then the one-sample computational delay
//!    (optional): the command sent to the actuator at sample k is `u_{k−1}`.
//!
//! `pre`, `trigger` and `post` are rational: each runs as a gain and a cascade of
//! second-order sections in transposed direct form II ([`Sections`]; how they are
//! obtained: [`super::sections`]). The reset element stays a [`DiscreteBlock`]
//! `x_k = Φ x_{k−1} + Γ₀ in_{k−1} + Γ₁ in_k`, `out_k = C x_k + D in_k` (Φ, Γ₀, Γ₁ by ZOH or
//! Tustin, [`DiscreteBlock::new`]): its reset map `x_R ← A_ρ x_R` acts on the states of
//! `A_R`, which a section's TDF-II states are not.
//!
//! **Faults.** A non-finite error `e_k` (a broken sensor, a NaN from upstream), or a
//! non-finite `u_k` from finite inputs (an overflow), puts the controller in fault: from
//! that sample on it sends the [`FaultOutput`] (by default the last command it sent) and
//! leaves its states alone, until [`DiscreteController::clear`] or
//! [`DiscreteController::preset`]. For finite inputs that do not overflow nothing changes.
//!
//! **Anti-windup.** With a saturation configured, the controller remembers in which
//! direction its last command was clipped ([`DiscreteController::saturated`]: +1 at
//! `u_max`, −1 at `u_min`, 0 inside), and that flag changes two things at the next sample
//! (docs/deploy.md "Anti-windup" has the measurements behind them):
//! 1. *Conditional integration.* While the command is clipped, every integrating state
//!    skips its update at the samples where its increment would push the command further
//!    into the limit; it integrates normally in the other direction, so it unwinds as soon
//!    as the error changes sign. The integrating states are the poles at `z = 1` (each
//!    factor of the PI² `(1 + ωi/s)(1 + ωi'/s)`, a PI, a Clegg integrator):
//!    - a section of `pre` or `post` with a pole at `z = 1`: its integrator mode is
//!      `s1 + s2`, whose increment is `(b0 + b1 + b2)·x` (`x` the section's input); held,
//!      the section keeps both states (its output is still `b0·x + s1`);
//!    - the reset element when it is a first-order integrator (Clegg, PCI: `Φ = 1`): its
//!      increment is `Γ₀ v_{k−1} + Γ₁ v_k`; held, `x_R` keeps its value.
//!
//!    "Further into the limit" uses the sign σ of the state's effect on the command
//!    ([`AntiWindup`]), so a state is held when `direction · σ · increment > 0`. Stable
//!    poles do not count: a stable state is bounded by its input and forgets it in a few
//!    time constants (in the P-621 designs the FORE at 324 Hz, the notch's over-damped
//!    pair at 747 Hz and the lead pole at 4206 Hz, all above the cross-over); the FORE's
//!    state is not held either (holding it changed the 60/80 µm steps by at most 1.2 % of
//!    overshoot).
//! 2. *Resets that respect the limits.* No reset is applied while the last command was
//!    clipped (the sign memory still follows the trigger), and a reset whose jump would
//!    take the command beyond a limit is applied only as far as that limit:
//!    `x_R ← x_R + λ (A_ρ x_R − x_R)` with `λ = clamp((limit − u0)/(u1 − u0), 0, 1)`, `u0`,
//!    `u1` the commands without and with the full reset ([`Sections::peek`]) — so not at
//!    all when the command already lies beyond the limit the reset would deepen. The CgLp's reset jump
//!    passes `post`'s high-frequency gain (the 80 µm step's reach ±170 V); clipped, it
//!    acts as a relay on the 747 Hz resonance and sustains the bang-bang limit cycle,
//!    which no hold of the linear states removes.
//!
//! The command sent at a sample is computed from the states as they are, the flag of the
//! last sample deciding this sample's updates and resets, so the rule is causal and the
//! exports evaluate it in the same order. Without a saturation, or while the command stays
//! inside the limits, the controller is the plain one, bit for bit.
//!
//! **Bumpless start.** [`DiscreteController::preset`]`(u0)` sets every state to the steady
//! state of a constant command `u0` at zero error ([`DiscreteController::unit_preset`]
//! times `u0`), so that `step(0)` returns `u0` from the first sample on.

use nalgebra::{DMatrix, DVector, RowDVector};

use crate::error::{invalid, positive, Error, Result};
use crate::lti::frequency::rad_s;
use crate::lti::statespace::StateSpace;
use crate::lti::transfer_function::TransferFunction;

use super::sections::{continuous_zpk, deepens, discrete_zeros, zpk_sections, Biquad, Sections};
use super::{dot, matvec, sgn, ResetLoop};

/// How the controller blocks are discretised.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Discretisation {
    /// Zero-order hold on the block inputs.
    Zoh,
    /// Bilinear (Tustin), optionally pre-warped at `prewarp_hz` (< fs/2).
    Tustin { prewarp_hz: Option<f64> },
}

/// `prewarp_hz` of plain Tustin: pre-warping at 0 Hz is the limit `T' → T` of
/// [`Discretisation::tustin_step`], no pre-warping at all; it also keeps the default
/// pre-warping ([`crate::simulation::prewarp::with_default_prewarp`]) off.
pub const NO_PREWARP_HZ: f64 = 0.0;

impl Discretisation {
    /// Tustin with `prewarp_hz = 0` ([`NO_PREWARP_HZ`]): the user's opt-out of pre-warping.
    pub fn is_plain_tustin(&self) -> bool {
        *self
            == Discretisation::Tustin {
                prewarp_hz: Some(NO_PREWARP_HZ),
            }
    }

    /// The effective Tustin step `T'` for a sampling period `t` (`None` for ZOH).
    pub fn tustin_step(&self, t: f64) -> Option<f64> {
        match *self {
            Discretisation::Zoh => None,
            Discretisation::Tustin { prewarp_hz: None } => Some(t),
            Discretisation::Tustin {
                prewarp_hz: Some(fp),
            } if fp == NO_PREWARP_HZ => Some(t),
            Discretisation::Tustin {
                prewarp_hz: Some(fp),
            } => {
                let wp = rad_s(fp);
                Some(2.0 * (wp * t / 2.0).tan() / wp)
            }
        }
    }

    /// Checks a pre-warping frequency against the sampling rate; `field` names it.
    pub fn validate(&self, fs_hz: f64, field: &str) -> Result<()> {
        if let Discretisation::Tustin {
            prewarp_hz: Some(fp),
        } = *self
        {
            if fp == NO_PREWARP_HZ && fp.is_sign_negative() {
                // −0 compares equal to 0 but is written as -0.0: a sign the user typed.
                return Err(invalid(
                    field,
                    "must be 0 (no pre-warping) or a frequency, got -0",
                ));
            }
            if fp == NO_PREWARP_HZ {
                return Ok(());
            }
            crate::limits::frequency_hz(field, fp)?;
            if fp >= fs_hz / 2.0 {
                return Err(invalid(
                    field,
                    format!(
                        "must be below the Nyquist frequency {} Hz, got {fp}",
                        fs_hz / 2.0
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// Actuator saturation `[u_min, u_max]` in volts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Saturation {
    pub u_min: f64,
    pub u_max: f64,
}

impl Saturation {
    /// The E712 amplifier range, −3 … 13.5 V.
    pub const E712: Saturation = Saturation {
        u_min: -3.0,
        u_max: 13.5,
    };
}

/// `x_k = Φ x_{k−1} + Γ₀ in_{k−1} + Γ₁ in_k`, `out_k = C x_k + D in_k`, with its state.
#[derive(Debug, Clone)]
pub struct DiscreteBlock {
    /// `Φᵀ` (for [`matvec`]): its column-major storage is Φ row by row.
    phi_t: DMatrix<f64>,
    g0: DVector<f64>,
    g1: DVector<f64>,
    c: RowDVector<f64>,
    d: f64,
    x: DVector<f64>,
    scratch: DVector<f64>,
    last_in: f64,
}

impl DiscreteBlock {
    /// Discretises `ss` with sampling period `t`; `block` names it in errors.
    ///
    /// # Errors
    /// A Tustin discretisation with a pole at `2/T'` (singular `I − AT'/2`).
    pub fn new(ss: &StateSpace, t: f64, disc: Discretisation, block: &str) -> Result<Self> {
        let n = ss.order();
        let (phi, g0, g1) = match disc.tustin_step(t) {
            None => {
                let (phi, g) = ss.zoh(t);
                (phi, g, DVector::zeros(n))
            }
            Some(te) => {
                let half = &ss.a * (te / 2.0);
                let ima = DMatrix::identity(n, n) - &half;
                let inv = ima.try_inverse().ok_or_else(|| Error::Model {
                    block: block.into(),
                    reason: "Tustin discretisation singular (pole at 2/T)".into(),
                })?;
                let phi = &inv * (DMatrix::identity(n, n) + &half);
                let g = &inv * &ss.b * (te / 2.0);
                (phi, g.clone(), g)
            }
        };
        Ok(Self {
            phi_t: phi.transpose(),
            g0,
            g1,
            c: ss.c.clone(),
            d: ss.d,
            x: DVector::zeros(n),
            scratch: DVector::zeros(n),
            last_in: 0.0,
        })
    }

    pub fn order(&self) -> usize {
        self.x.len()
    }

    /// Φ row by row (`order()²` entries).
    pub fn phi_row_major(&self) -> &[f64] {
        self.phi_t.as_slice()
    }
    pub fn gamma0(&self) -> &[f64] {
        self.g0.as_slice()
    }
    pub fn gamma1(&self) -> &[f64] {
        self.g1.as_slice()
    }
    pub fn c(&self) -> &[f64] {
        self.c.as_slice()
    }
    pub fn d(&self) -> f64 {
        self.d
    }

    /// State update to sample k with input `input` (state and input are 0 before k = 0).
    pub fn advance(&mut self, input: f64) {
        matvec(&self.phi_t, &self.x, &mut self.scratch);
        self.scratch.axpy(self.last_in, &self.g0, 1.0);
        self.scratch.axpy(input, &self.g1, 1.0);
        std::mem::swap(&mut self.x, &mut self.scratch);
        self.last_in = input;
    }

    /// Whether the block is a first-order integrator (`Φ = 1`: Clegg, PCI), the only
    /// reset element whose state anti-windup holds (module doc).
    pub fn is_integrator(&self) -> bool {
        self.order() == 1 && (1.0 - self.phi_t[(0, 0)]).abs() <= INTEGRATOR_TOL
    }

    /// The state's increment of a first-order integrator at input `input`:
    /// `Γ₀ in_{k−1} + Γ₁ in_k` (0 for any other block).
    fn increment(&self, input: f64) -> f64 {
        if self.order() == 1 {
            self.last_in * self.g0[0] + input * self.g1[0]
        } else {
            0.0
        }
    }

    /// The sample's update skipped (anti-windup): the state keeps its value, the input is
    /// remembered.
    fn hold(&mut self, input: f64) {
        self.last_in = input;
    }

    pub fn output(&self, input: f64) -> f64 {
        dot(&self.c, &self.x) + self.d * input
    }

    /// The state `x` for a constant input 1, `(I − Φ)⁻¹ (Γ₀ + Γ₁)`, and the gain at
    /// `z = 1`, `C x + D`; `None` when `I − Φ` is singular (an integrator in the block).
    fn dc(&self) -> Option<(DVector<f64>, f64)> {
        let n = self.order();
        let ima = DMatrix::identity(n, n) - self.phi_t.transpose();
        let x = if n == 0 {
            DVector::zeros(0)
        } else {
            ima.lu().solve(&(&self.g0 + &self.g1))?
        };
        let gain = dot(&self.c, &x) + self.d;
        x.iter().all(|v| v.is_finite()).then_some((x, gain))
    }

    /// Zero state and zero past input.
    pub fn clear(&mut self) {
        self.x.fill(0.0);
        self.last_in = 0.0;
    }

    /// Φ, Γ₀, Γ₁ as matrices (for [`super::sections::discrete_zeros`]).
    fn matrices(&self) -> (DMatrix<f64>, DVector<f64>, DVector<f64>) {
        (self.phi_t.transpose(), self.g0.clone(), self.g1.clone())
    }

    /// The discrete transfer function at `z = e^{jωT}`: `C (zI − Φ)⁻¹ (Γ₀ + zΓ₁) + D`
    /// (the block has `x_k = Φ x_{k−1} + Γ₀ in_{k−1} + Γ₁ in_k`).
    pub fn response(&self, omega: f64, t: f64) -> Option<num_complex::Complex64> {
        use num_complex::Complex64;
        let n = self.order();
        let z = Complex64::from_polar(1.0, omega * t);
        if n == 0 {
            return Some(Complex64::new(self.d, 0.0));
        }
        // X = Φ X z⁻¹ + Γ₀ z⁻¹ + Γ₁  ⇒  (I − Φ z⁻¹) X = Γ₀ z⁻¹ + Γ₁.
        let zi = 1.0 / z;
        let m = DMatrix::<Complex64>::from_fn(n, n, |i, j| {
            let id = if i == j { 1.0 } else { 0.0 };
            Complex64::new(id, 0.0) - self.phi_t[(j, i)] * zi
        });
        let rhs = DVector::<Complex64>::from_fn(n, |i, _| self.g0[i] * zi + self.g1[i]);
        let x = m.lu().solve(&rhs)?;
        Some((0..n).map(|i| x[i] * self.c[i]).sum::<Complex64>() + self.d)
    }
}

/// Options of the digital controller besides its blocks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControllerOptions {
    pub fs_hz: f64,
    pub discretisation: Discretisation,
    /// Output saturation, applied before the delay.
    pub saturation: Option<Saturation>,
    /// One-sample computational delay of the command.
    pub computational_delay: bool,
    /// Reset band δ ≥ 0: `|s| ≤ δ` counts as zero for the reset rule.
    pub reset_band: f64,
}

/// What one controller step computed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    /// Reset input `v_k` (0 in fault).
    pub v: f64,
    /// Controller output `u_k` after saturation, before the delay (the fault command in
    /// fault).
    pub u: f64,
    /// The command sent to the actuator: `u_k`, or `u_{k−1}` with the delay.
    pub command: f64,
    /// Whether the reset map was applied at this sample.
    pub reset: bool,
    /// Whether the controller is in fault (module doc).
    pub fault: bool,
    /// The direction in which `u_k` was clipped: +1 at `u_max`, −1 at `u_min`, 0 inside
    /// the limits or without a saturation (the next sample's anti-windup uses it; left as
    /// it was in fault).
    pub saturated: i8,
}

/// What the controller sends in fault (module doc).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum FaultOutput {
    /// The last command sent before the fault (0 before any step, `u0` after a preset).
    #[default]
    Hold,
    /// A fixed safe command (in the plant's input unit).
    Safe(f64),
}

/// The controller's state for a constant command 1 at zero error (the preset of
/// [`DiscreteController::preset`] is `u0` times it): the TDF-II states of each block's
/// sections, the reset element's state `x_R` and input `v`, the trigger signal `s`.
///
/// Derivation (TDF-II section `y = b0 x + s1; s1 ← b1 x − a1 y + s2; s2 ← b2 x − a2 y`,
/// constant `x`, `y`): `s1 = y − b0 x`, `s2 = b2 x − a2 y`, with `y (1 + a1 + a2) =
/// (b0 + b1 + b2) x`. A constant output at zero input needs a pole at `z = 1`
/// (`1 + a1 + a2 = 0`): the integrator closest to the output carries the command
/// (`s1 = y`, `s2 = −a2 y`, input 0), every block before it is at rest and every block
/// after it passes its constant input at its gain at `z = 1` (solved backwards from
/// `u = 1`); the reset element at constant input `v` sits at `x_R = (I − Φ)⁻¹(Γ₀ + Γ₁) v`.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PresetState {
    pub pre: Vec<[f64; 2]>,
    pub reset_x: Vec<f64>,
    /// The reset element's (constant) input, its previous input in the state.
    pub v: f64,
    pub trigger: Vec<[f64; 2]>,
    /// The trigger signal `s` (= `v` without a trigger filter), for the sign memory.
    pub trigger_signal: f64,
    pub post: Vec<[f64; 2]>,
}

/// Which states the conditional integration may hold and the sign σ of each one's effect on
/// the command (module doc): one entry per section of `pre` and `post`, and one for the
/// reset element's state; 0 for a state that is never held (not an integrator, or one
/// whose effect on the command vanishes at low frequency, a zero at `z = 1` after it).
///
/// σ is the sign of the static gain from the state to the command: the product over the
/// sections after it of `(b0 + b1 + b2)/(1 + a1 + a2)`, or `(b0 + b1 + b2)/(1 − a2)` for
/// a section with a pole at `z = 1` (its residue), times the reset element's static gain
/// (`C (I − Φ)⁻¹ (Γ₀ + Γ₁) + D`, or `C (Γ₀ + Γ₁)` for an integrator) and the block gains.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct AntiWindup {
    pub pre: Vec<i8>,
    pub reset: i8,
    pub post: Vec<i8>,
}

/// The sign of a section's static gain (an integrator by its residue, module doc).
fn static_sign(q: &Biquad) -> i8 {
    let den = if is_integrator(q) {
        1.0 - q.a2
    } else {
        1.0 + q.a1 + q.a2
    };
    sgn(q.b0 + q.b1 + q.b2) * if den < 0.0 { -1 } else { 1 }
}

/// σ of each section of `sec` (0 for a non-integrating one), with `after` the sign of the
/// static gain of what follows the cascade.
fn cascade_signs(sec: &Sections, after: i8) -> Vec<i8> {
    let qs = sec.sections();
    let mut signs = vec![0; qs.len()];
    let mut downstream = after;
    for (i, q) in qs.iter().enumerate().rev() {
        if is_integrator(q) {
            signs[i] = downstream;
        }
        downstream *= static_sign(q);
    }
    signs
}

/// The sign of a cascade's static gain (block gain included).
fn cascade_static_sign(sec: &Sections) -> i8 {
    sec.sections()
        .iter()
        .fold(sgn(sec.gain()), |acc, q| acc * static_sign(q))
}

impl AntiWindup {
    /// The rule for the blocks `pre`, `reset`, `post` (module doc).
    fn of(pre: &Sections, reset: &DiscreteBlock, post: &Sections) -> Self {
        let post_sign = cascade_static_sign(post);
        let (reset_sigma, reset_static) = if reset.is_integrator() {
            let residue = reset.c[0] * (reset.g0[0] + reset.g1[0]);
            (sgn(reset.c[0]) * post_sign, sgn(residue))
        } else {
            (0, reset.dc().map_or(0, |(_, gain)| sgn(gain)))
        };
        Self {
            pre: cascade_signs(pre, reset_static * post_sign),
            reset: reset_sigma,
            post: cascade_signs(post, 1),
        }
    }

    /// Whether any state can be held.
    pub fn any(&self) -> bool {
        self.reset != 0 || self.pre.iter().chain(&self.post).any(|&s| s != 0)
    }
}

/// Relative size of `1 + a1 + a2` under which a section has a pole at `z = 1` (an
/// integrator: the sections place it there up to the rounding of `a1 = −(1 + p)`, ~1e-16).
const INTEGRATOR_TOL: f64 = 1e-12;

fn is_integrator(q: &Biquad) -> bool {
    (1.0 + q.a1 + q.a2).abs() <= INTEGRATOR_TOL * (1.0 + q.a1.abs() + q.a2.abs())
}

/// A cascade's input for a constant output: `Some(x)`, or `None` when an integrator
/// holds the output at zero input.
type CascadeInput = Option<f64>;

/// The states of `sec` for the constant output `y`, solved from the last section back
/// ([`PresetState`]); `None` when the output is unreachable (a zero at `z = 1`, a zero
/// gain).
fn steady_backward(sec: &Sections, y: f64) -> Option<(Vec<[f64; 2]>, CascadeInput)> {
    let qs = sec.sections();
    let mut st = vec![[0.0; 2]; qs.len()];
    let mut y = y;
    for (i, q) in qs.iter().enumerate().rev() {
        if is_integrator(q) {
            st[i] = [y, -q.a2 * y];
            return Some((st, None));
        }
        let num = q.b0 + q.b1 + q.b2;
        if num == 0.0 {
            return None;
        }
        let x = y * (1.0 + q.a1 + q.a2) / num;
        st[i] = [y - q.b0 * x, q.b2 * x - q.a2 * y];
        y = x;
    }
    (sec.gain() != 0.0).then(|| (st, Some(y / sec.gain())))
}

/// The states and output of `sec` for the constant input `x`; `None` when an integrator
/// integrates a nonzero input (no steady state).
fn steady_forward(sec: &Sections, x: f64) -> Option<(Vec<[f64; 2]>, f64)> {
    let mut x = sec.gain() * x;
    let mut st = Vec::with_capacity(sec.sections().len());
    for q in sec.sections() {
        if x == 0.0 {
            st.push([0.0; 2]);
            continue;
        }
        if is_integrator(q) {
            return None;
        }
        let y = x * (q.b0 + q.b1 + q.b2) / (1.0 + q.a1 + q.a2);
        st.push([y - q.b0 * x, q.b2 * x - q.a2 * y]);
        x = y;
    }
    Some((st, x))
}

/// The discretised controller `e → u` of a [`ResetLoop`] with its state (module doc).
#[derive(Debug, Clone)]
pub struct DiscreteController {
    /// KP and the blocks before the reset element (e → v), as sections.
    pub pre: Sections,
    /// The reset element's base-linear system (a unit gain for a linear loop).
    pub reset: DiscreteBlock,
    /// `A_ρ` (row-major), `None` for a linear loop.
    pub a_rho: Option<DMatrix<f64>>,
    /// The shaping filter `C_s` whose output triggers the reset (`None`: `v` itself).
    pub trigger: Option<Sections>,
    /// The blocks after the reset element (w → u), as sections.
    pub post: Sections,
    pub options: ControllerOptions,
    /// The conditional-integration rule (module doc; used only with a saturation).
    pub anti_windup: AntiWindup,
    on_fault: FaultOutput,
    sign_prev: i8,
    u_pending: f64,
    /// The last command sent (what [`FaultOutput::Hold`] holds).
    u_held: f64,
    fault: bool,
    saturated: i8,
}

impl DiscreteController {
    /// The controller of `system` (its plant is not used), discretised at `options.fs_hz`.
    ///
    /// # Errors
    /// Non-positive `fs_hz`, a pre-warping frequency at or above Nyquist, a bad
    /// saturation or band, a singular Tustin discretisation.
    pub fn new(system: &ResetLoop, options: ControllerOptions) -> Result<Self> {
        system.validate()?;
        positive("fs_hz", options.fs_hz)?;
        options
            .discretisation
            .validate(options.fs_hz, "prewarp_hz")?;
        if let Some(s) = options.saturation {
            if !(s.u_min.is_finite() && s.u_max.is_finite() && s.u_min < s.u_max) {
                return Err(invalid(
                    "saturation",
                    format!("need finite u_min < u_max, got [{}, {}]", s.u_min, s.u_max),
                ));
            }
        }
        crate::limits::reset_band("reset_band", options.reset_band)?;
        let t = 1.0 / options.fs_hz;
        let disc = options.discretisation;
        let f = &system.factors;
        let pre = linear_sections(&system.pre, f.pre.as_deref(), t, disc, "pre")?;
        let reset = DiscreteBlock::new(&system.reset_base(), t, disc, "reset")?;
        let post = linear_sections(&system.post, f.post.as_deref(), t, disc, "post")?;
        let anti_windup = AntiWindup::of(&pre, &reset, &post);
        Ok(Self {
            pre,
            reset,
            a_rho: system.reset.as_ref().map(|r| r.a_rho().clone()),
            trigger: match &system.trigger {
                Some(ts) => Some(linear_sections(
                    ts,
                    f.trigger.as_deref(),
                    t,
                    disc,
                    "trigger",
                )?),
                None => None,
            },
            post,
            options,
            anti_windup,
            on_fault: FaultOutput::default(),
            sign_prev: 0,
            u_pending: 0.0,
            u_held: 0.0,
            fault: false,
            saturated: 0,
        })
    }

    /// The controller sending `on_fault` in fault (module doc).
    ///
    /// # Errors
    /// A non-finite safe command, or one outside the saturation; `field` names it.
    pub fn with_fault_output(mut self, on_fault: FaultOutput, field: &str) -> Result<Self> {
        if let FaultOutput::Safe(u) = on_fault {
            if !u.is_finite() {
                return Err(invalid(field, format!("must be a finite command, got {u}")));
            }
            if let Some(sat) = self.options.saturation {
                if !(sat.u_min..=sat.u_max).contains(&u) {
                    return Err(invalid(
                        field,
                        format!(
                            "must lie inside the output saturation [{}, {}], got {u}",
                            sat.u_min, sat.u_max
                        ),
                    ));
                }
            }
        }
        self.on_fault = on_fault;
        Ok(self)
    }

    pub fn fault_output(&self) -> FaultOutput {
        self.on_fault
    }

    /// Whether the controller is in fault (module doc).
    pub fn fault(&self) -> bool {
        self.fault
    }

    /// The direction in which the last command was clipped (+1 at `u_max`, −1 at `u_min`,
    /// 0 inside or without a saturation): the anti-windup flag (module doc).
    pub fn saturated(&self) -> i8 {
        self.saturated
    }

    /// Enters (or stays in) fault: the fault command, states untouched.
    fn faulted(&mut self) -> Step {
        self.fault = true;
        let command = match self.on_fault {
            FaultOutput::Hold => self.u_held,
            FaultOutput::Safe(u) => u,
        };
        Step {
            v: 0.0,
            u: command,
            command,
            reset: false,
            fault: true,
            saturated: self.saturated,
        }
    }

    /// One sample: error `e_k` in, [`Step`] out.
    pub fn step(&mut self, e: f64) -> Step {
        if self.fault || !e.is_finite() {
            return self.faulted();
        }
        // Anti-windup (module doc): the clip of the last sample decides this update.
        let dir = self.saturated;
        let aw = &self.anti_windup;
        let v = self.pre.step_conditional(e, dir, &aw.pre);
        if deepens(dir * aw.reset, self.reset.increment(v)) {
            self.reset.hold(v);
        } else {
            self.reset.advance(v);
        }
        let s = match self.trigger.as_mut() {
            Some(tb) => tb.step(v),
            None => v,
        };
        let sv = if s.abs() <= self.options.reset_band {
            0
        } else {
            sgn(s)
        };
        let mut reset = false;
        if sv != 0 {
            // Anti-windup: no reset while the last command was clipped (module doc).
            if self.sign_prev != 0 && sv != self.sign_prev && dir == 0 {
                if let Some(ar) = &self.a_rho {
                    let full = ar * &self.reset.x;
                    match self.partial_reset(&full, v) {
                        None => self.reset.x = full,
                        Some(lambda) => {
                            for (x, f) in self.reset.x.iter_mut().zip(full.iter()) {
                                *x += lambda * (f - *x);
                            }
                        }
                    }
                    reset = true;
                }
            }
            self.sign_prev = sv;
        }
        let w = self.reset.output(v);
        let mut u = self.post.step_conditional(w, dir, &self.anti_windup.post);
        if !u.is_finite() {
            return self.faulted();
        }
        if let Some(sat) = self.options.saturation {
            self.saturated = if u > sat.u_max {
                1
            } else if u < sat.u_min {
                -1
            } else {
                0
            };
            u = u.clamp(sat.u_min, sat.u_max);
        }
        let command = if self.options.computational_delay {
            std::mem::replace(&mut self.u_pending, u)
        } else {
            u
        };
        self.u_held = command;
        Step {
            v,
            u,
            command,
            reset,
            fault: false,
            saturated: self.saturated,
        }
    }

    /// The fraction `λ ∈ [0, 1)` of a reset (`x_R ← x_R + λ (A_ρ x_R − x_R)`) that takes
    /// the command no further than the limit the full reset would cross (module doc):
    /// `λ = clamp((limit − u0)/(u1 − u0), 0, 1)` from the commands without the reset (`u0`)
    /// and with the full one (`u1`, state `full`), 0 when the command already lies beyond
    /// that limit and the reset would deepen it (continuous in `u0`, `u1`); `None` (a full
    /// reset) without a saturation, when the full reset stays inside, or `λ = 1`.
    fn partial_reset(&self, full: &DVector<f64>, v: f64) -> Option<f64> {
        let sat = self.options.saturation?;
        let u0 = self.post.peek(self.reset.output(v));
        let u1 = self.post.peek(dot(&self.reset.c, full) + self.reset.d * v);
        let limit = if u1 > sat.u_max {
            sat.u_max
        } else if u1 < sat.u_min {
            sat.u_min
        } else {
            return None;
        };
        if u1 == u0 {
            return None;
        }
        let lambda = ((limit - u0) / (u1 - u0)).clamp(0.0, 1.0);
        (lambda < 1.0).then_some(lambda)
    }

    /// Back to the initial state (all states, past inputs, trigger memory, delay, held
    /// command zero; no fault, not saturated).
    pub fn clear(&mut self) {
        self.pre.clear();
        self.reset.clear();
        if let Some(t) = self.trigger.as_mut() {
            t.clear();
        }
        self.post.clear();
        self.sign_prev = 0;
        self.u_pending = 0.0;
        self.u_held = 0.0;
        self.fault = false;
        self.saturated = 0;
    }

    /// The state for a constant command 1 at zero error ([`PresetState`]); `None` when the
    /// controller has none: no integrator (its command at zero error is 0), a zero at
    /// `z = 1` after the integrator, an integrator in the reset element or in the trigger
    /// filter fed by a nonzero `v`.
    pub fn unit_preset(&self) -> Option<PresetState> {
        let (post, w) = steady_backward(&self.post, 1.0)?;
        let n = self.reset.order();
        let (pre, reset_x, v) = match w {
            None => (vec![[0.0; 2]; self.pre.sections().len()], vec![0.0; n], 0.0),
            Some(w) => {
                let (x1, gain) = self.reset.dc()?;
                if gain == 0.0 {
                    return None;
                }
                let v = w / gain;
                let (pre, e) = steady_backward(&self.pre, v)?;
                if e.is_some() {
                    // No integrator anywhere: the command at zero error is 0.
                    return None;
                }
                (pre, x1.iter().map(|x| x * v).collect(), v)
            }
        };
        let (trigger, trigger_signal) = match &self.trigger {
            Some(t) => steady_forward(t, v)?,
            None => (Vec::new(), v),
        };
        Some(PresetState {
            pre,
            reset_x,
            v,
            trigger,
            trigger_signal,
            post,
        })
    }

    /// Bumpless start: the states of a constant command `u0` at zero error (`u0` times
    /// [`Self::unit_preset`]; with the delay, the pending command is `u0` too), no fault.
    /// `step(0.0)` then returns `u0` (to rounding) from the first sample on. `u0 = 0` is
    /// [`Self::clear`].
    ///
    /// # Errors
    /// A non-finite `u0`, one outside the saturation, or a nonzero `u0` for a controller
    /// without a [`Self::unit_preset`]; the state is then unchanged. `field` names `u0`.
    ///
    /// # Example
    /// ```
    /// use resetshape::simulation::discrete::{ControllerOptions, DiscreteController, Discretisation};
    /// use resetshape::simulation::ResetLoop;
    /// use resetshape::closed_loop::block::{Block, Chain};
    /// use resetshape::lti::elements::{lowpass, pi};
    /// // A PI (corner at 100 Hz) on a first-order plant, no reset element.
    /// let pi = Chain::new(vec![Block::rational("C_PI", pi(100.0).unwrap())]);
    /// let plant = Chain::new(vec![Block::rational("P", lowpass(500.0, None).unwrap())]);
    /// let lp = ResetLoop::from_chains(2.0, &pi, &plant).unwrap();
    /// let options = ControllerOptions {
    ///     fs_hz: 10_000.0,
    ///     discretisation: Discretisation::Tustin { prewarp_hz: None },
    ///     saturation: None,
    ///     computational_delay: false,
    ///     reset_band: 0.0,
    /// };
    /// let mut c = DiscreteController::new(&lp, options).unwrap();
    /// c.preset(1.5, "u0").unwrap();
    /// assert!((c.step(0.0).command - 1.5).abs() < 1e-12 * 1.5);
    /// ```
    pub fn preset(&mut self, u0: f64, field: &str) -> Result<()> {
        if !u0.is_finite() {
            return Err(invalid(
                field,
                format!("must be a finite command, got {u0}"),
            ));
        }
        if let Some(sat) = self.options.saturation {
            if !(sat.u_min..=sat.u_max).contains(&u0) {
                return Err(invalid(
                    field,
                    format!(
                        "must lie inside the output saturation [{}, {}], got {u0}",
                        sat.u_min, sat.u_max
                    ),
                ));
            }
        }
        if u0 == 0.0 {
            self.clear();
            return Ok(());
        }
        let p = self.unit_preset().ok_or_else(|| {
            invalid(
                field,
                format!(
                    "the controller has no integrator to hold a command at zero error: only 0 \
                     is a bumpless start, got {u0}"
                ),
            )
        })?;
        self.pre.set_scaled_states(&p.pre, u0);
        for (x, x1) in self.reset.x.iter_mut().zip(&p.reset_x) {
            *x = u0 * x1;
        }
        self.reset.last_in = u0 * p.v;
        if let Some(t) = self.trigger.as_mut() {
            t.set_scaled_states(&p.trigger, u0);
        }
        self.post.set_scaled_states(&p.post, u0);
        let s = u0 * p.trigger_signal;
        self.sign_prev = if s.abs() <= self.options.reset_band {
            0
        } else {
            sgn(s)
        };
        self.u_pending = u0;
        self.u_held = u0;
        self.fault = false;
        self.saturated = 0;
        Ok(())
    }

    /// The base-linear frequency response `e → command` at `omega` (rad/s): the blocks
    /// in series (reset element without resets, trigger not involved), times `z⁻¹` with
    /// the computational delay. Saturation is ignored.
    pub fn linear_response(&self, omega: f64) -> Option<num_complex::Complex64> {
        let t = 1.0 / self.options.fs_hz;
        let mut h = self.pre.response(omega, t)
            * self.reset.response(omega, t)?
            * self.post.response(omega, t);
        if self.options.computational_delay {
            h *= num_complex::Complex64::from_polar(1.0, -omega * t);
        }
        Some(h)
    }
}

/// Relative deviation allowed between a block's sections and its discretised realisation
/// (a guard against a failed factorisation; both agree to about 1e-12 on the built-in
/// designs).
const SECTIONS_CHECK_TOL: f64 = 1e-7;

/// The sections of the rational block realised by `ss` with continuous factors `factors`
/// (when they describe `ss`), discretised by `disc` at period `t` (see
/// [`super::sections`] for the rule).
///
/// # Errors
/// A singular Tustin discretisation (a pole or zero at `2/T'`), a factorisation that does
/// not reproduce the block, a failed eigenvalue iteration.
fn linear_sections(
    ss: &StateSpace,
    factors: Option<&[TransferFunction]>,
    t: f64,
    disc: Discretisation,
    block: &str,
) -> Result<Sections> {
    use num_complex::Complex64;
    let model = |reason: String| Error::Model {
        block: block.into(),
        reason,
    };
    let n = ss.order();
    if n == 0 {
        return Ok(Sections::new(ss.d, Vec::new()));
    }
    let db = DiscreteBlock::new(ss, t, disc, block)?;
    // The factors, if they are the block's.
    let zpk = factors.map(continuous_zpk).filter(|(_, p, _)| p.len() == n);
    let zpk = zpk.filter(|(z, p, k)| {
        [0.3, 3.0].iter().all(|&scale| {
            let s = Complex64::new(0.0, scale / t);
            let h = z.iter().fold(Complex64::new(*k, 0.0), |h, zi| h * (s - zi))
                / p.iter()
                    .fold(Complex64::new(1.0, 0.0), |h, pi| h * (s - pi));
            ss.response(scale / t)
                .is_some_and(|r| (h - r).norm() <= 1e-9 * r.norm())
        })
    });
    let (phi, g0, g1) = db.matrices();
    let (zeros, poles, delays, gain) = match (&zpk, disc.tustin_step(t)) {
        (Some((zc, pc, kc)), Some(te)) => {
            let w = 2.0 / te;
            let map = |s: &Complex64| -> Result<Complex64> {
                if (w - s).norm() <= 1e-12 * w {
                    return Err(model(
                        "Tustin discretisation singular (pole or zero at 2/T)".into(),
                    ));
                }
                Ok((w + s) / (w - s))
            };
            let mut zeros = zc.iter().map(map).collect::<Result<Vec<_>>>()?;
            let poles = pc.iter().map(map).collect::<Result<Vec<_>>>()?;
            zeros.extend(std::iter::repeat_n(
                Complex64::new(-1.0, 0.0),
                poles.len() - zc.len(),
            ));
            let k = zc.iter().fold(Complex64::new(*kc, 0.0), |k, z| k * (w - z))
                / pc.iter().fold(Complex64::new(1.0, 0.0), |k, p| k * (w - p));
            (zeros, poles, 0, Some(k.re))
        }
        (zpk, te) => {
            let poles = match (zpk, te) {
                (Some((_, pc, _)), None) => pc.iter().map(|p| (p * t).exp()).collect(),
                _ => crate::numerics::eigen::eigenvalues(&phi)?,
            };
            let (zeros, delays) = discrete_zeros(&phi, &g0, &g1, &ss.c, ss.d)?;
            (zeros, poles, delays, None)
        }
    };
    let sections = zpk_sections(&zeros, &poles, delays).map_err(|e| model(e.to_string()))?;
    let gain = match gain {
        Some(k) => k,
        None => {
            // Match the realisation at the point of the unit circle farthest from every
            // pole and zero.
            let roots: Vec<Complex64> = zeros.iter().chain(&poles).copied().collect();
            let theta = [0.3, 0.9, 1.7, 2.5]
                .into_iter()
                .max_by(|a: &f64, b: &f64| {
                    let dist = |th: f64| {
                        let z = Complex64::from_polar(1.0, th);
                        roots
                            .iter()
                            .map(|r| (z - r).norm())
                            .fold(f64::INFINITY, f64::min)
                    };
                    dist(*a).total_cmp(&dist(*b))
                })
                .unwrap_or(1.0);
            let monic = Sections::new(1.0, sections.clone()).response(theta, 1.0);
            let h = db
                .response(theta, 1.0)
                .ok_or_else(|| model("response undefined".into()))?;
            (h / monic).re
        }
    };
    let out = Sections::new(gain, sections);
    // Guard: the sections are the discretised block.
    for wt in [0.05, 0.5, 2.0] {
        let (a, b) = (out.response(wt, 1.0), db.response(wt, 1.0));
        if let Some(b) = b {
            let rel = (a - b).norm() / b.norm();
            let off = !a.is_finite() || rel.is_nan() || rel > SECTIONS_CHECK_TOL;
            if b.is_finite() && b.norm() > 0.0 && off {
                return Err(Error::Numerics(format!(
                    "`{block}`: second-order sections deviate from the discretised block by {rel:e}"
                )));
            }
        }
    }
    Ok(out)
}
