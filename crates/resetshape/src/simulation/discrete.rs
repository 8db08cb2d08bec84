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

use nalgebra::{DMatrix, DVector, RowDVector};

use crate::error::{invalid, positive, Error, Result};
use crate::lti::frequency::rad_s;
use crate::lti::statespace::StateSpace;
use crate::lti::transfer_function::TransferFunction;

use super::sections::{continuous_zpk, discrete_zeros, zpk_sections, Sections};
use super::{dot, matvec, sgn, ResetLoop};

/// How the controller blocks are discretised.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Discretisation {
    /// Zero-order hold on the block inputs.
    Zoh,
    /// Bilinear (Tustin), optionally pre-warped at `prewarp_hz` (< fs/2).
    Tustin { prewarp_hz: Option<f64> },
}

impl Discretisation {
    /// The effective Tustin step `T'` for a sampling period `t` (`None` for ZOH).
    pub fn tustin_step(&self, t: f64) -> Option<f64> {
        match *self {
            Discretisation::Zoh => None,
            Discretisation::Tustin { prewarp_hz: None } => Some(t),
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

    pub fn output(&self, input: f64) -> f64 {
        dot(&self.c, &self.x) + self.d * input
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
    /// Reset input `v_k`.
    pub v: f64,
    /// Controller output `u_k` after saturation, before the delay.
    pub u: f64,
    /// The command sent to the actuator: `u_k`, or `u_{k−1}` with the delay.
    pub command: f64,
    /// Whether the reset map was applied at this sample.
    pub reset: bool,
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
    sign_prev: i8,
    u_pending: f64,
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
        Ok(Self {
            pre: linear_sections(&system.pre, f.pre.as_deref(), t, disc, "pre")?,
            reset: DiscreteBlock::new(&system.reset_base(), t, disc, "reset")?,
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
            post: linear_sections(&system.post, f.post.as_deref(), t, disc, "post")?,
            options,
            sign_prev: 0,
            u_pending: 0.0,
        })
    }

    /// One sample: error `e_k` in, [`Step`] out.
    pub fn step(&mut self, e: f64) -> Step {
        let v = self.pre.step(e);
        self.reset.advance(v);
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
            if self.sign_prev != 0 && sv != self.sign_prev {
                if let Some(ar) = &self.a_rho {
                    self.reset.x = ar * &self.reset.x;
                    reset = true;
                }
            }
            self.sign_prev = sv;
        }
        let w = self.reset.output(v);
        let mut u = self.post.step(w);
        if let Some(sat) = self.options.saturation {
            u = u.clamp(sat.u_min, sat.u_max);
        }
        let command = if self.options.computational_delay {
            std::mem::replace(&mut self.u_pending, u)
        } else {
            u
        };
        Step {
            v,
            u,
            command,
            reset,
        }
    }

    /// Back to the initial state (all states, past inputs, trigger memory, delay zero).
    pub fn clear(&mut self) {
        self.pre.clear();
        self.reset.clear();
        if let Some(t) = self.trigger.as_mut() {
            t.clear();
        }
        self.post.clear();
        self.sign_prev = 0;
        self.u_pending = 0.0;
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
