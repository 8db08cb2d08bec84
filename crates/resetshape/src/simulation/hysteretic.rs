//! The hysteretic actuator in the closed loop (docs/method.md §8: "the time-domain plant can then
//! contain the hysteresis itself instead of a fixed κ"), as a plant-input operator of the
//! sampled simulator ([`InputOperator`]), and step responses over travel ranges.
//!
//! # Composition
//! The paper's plant is `P = Pe·Pm` (docs/method.md §1): amplifier `Pe` (Ke = 10, 935 Hz), then the
//! piezo, whose hysteresis acts on the amplifier's output, then the mechanics `Pm`. The
//! sampled simulator applies its operator to the held command before its plant, so the
//! split is made by giving the simulator only `Pm` as plant and putting `Pe` inside the
//! operator ([`HystereticActuator::with_electrical`]):
//! `y = Pm·[ke·H_n(Pe(u)/ke)]`, `ke = Pe(0)`, `H_n` seeing amplifier-input-equivalent volts
//! (the unit the loops are measured in). Inside, `Pe` is propagated exactly for the held
//! command (ZOH) and sampled at mid-interval; its output is held over the sample. So the
//! only approximation is that hold, a delay of half a sample (0.5 µs at the default
//! 1 MHz). Without `with_electrical` the operator acts before the whole plant
//! (`y = Pe·Pm·H_n(u)`), which lets the operator see the reset jumps of the command
//! unfiltered by `Pe` — a real difference for a memory operator (a short spike moves the
//! plays by its full height), so use the split for `Pe·Pm` plants.
//!
//! # Normalisation (how κ = 1 is mapped)
//! The operator's output is a V-equivalent input of the *linear* plant:
//! `H_n(u) = (H(c(u)) − H(c(0))) / G`, with `H` the stage hysteresis (µm per amplifier V),
//! `c` the optional inverse compensator and `G` the smallest equivalent gain of `H∘c`
//! over the normalisation amplitudes (by default including a small-signal one, see
//! [`TravelRangeOptions`]). So `H_n` has equivalent gain `κ(A) ∈ [1, κ̄]`, and
//! the loop sees `κ(A)·P(s)` at κ = 1 for the configured plant (`Ke·Km` = 4.986 µm/V for
//! the paper's): the gain the design calls κ = 1 is the smallest-travel gain, as in
//! [`uncertainty`](super::uncertainty).

use serde::Serialize;

use nalgebra::{DMatrix, DVector, RowDVector};

use super::metrics::Metrics;
use super::reference::Reference;
use super::sampled::{simulate_sampled, InputOperator, SampledOptions};
use super::trajectory::Outcome;
use crate::closed_loop::reset_loop::ResetLoop;
use crate::error::{finite, Error, Result};
use crate::hysteresis::equivalent_gain::{equivalent_gain, Compensation};
use crate::hysteresis::model::{check_amplitudes, FittedModel};
use crate::hysteresis::prandtl_ishlinskii::PiModel;
use crate::hysteresis::{Hysteresis, InverseCompensator};
use crate::lti::statespace::StateSpace;

/// The stage hysteresis, optionally behind an inverse compensator, normalised to a
/// V-equivalent input of the linear plant (module doc): `u ↦ (H(c(u)) − H(c(0)))/G`.
#[derive(Debug, Clone)]
pub struct HystereticActuator {
    stage: FittedModel,
    compensator: Option<InverseCompensator>,
    scale: f64,
    rest: f64,
    kappas: Vec<f64>,
    amplitudes_v: Vec<f64>,
    electrical: Option<ElectricalStage>,
    /// Least and largest input seen since the last reset (V).
    seen: (f64, f64),
}

/// A linear block (the amplifier `Pe`) propagated exactly for a held input, sampled at
/// mid-interval (module doc).
#[derive(Debug, Clone)]
struct ElectricalStage {
    /// `e^{AT}` and `∫₀ᵀ e^{Aτ}dτ B`, and the same over `T/2`.
    phi: DMatrix<f64>,
    gamma: DVector<f64>,
    phi_half: DMatrix<f64>,
    gamma_half: DVector<f64>,
    c: RowDVector<f64>,
    d: f64,
    dc_gain: f64,
    x: DVector<f64>,
}

impl ElectricalStage {
    fn new(pe: &StateSpace, fs_hz: f64) -> Result<Self> {
        crate::error::positive("fs_hz", fs_hz)?;
        let dc_gain = pe
            .response(0.0)
            .map(|r| r.re)
            .filter(|g| g.is_finite() && g.abs() > 0.0)
            .ok_or_else(|| Error::Model {
                block: "electrical".into(),
                reason: "needs a finite, non-zero DC gain".into(),
            })?;
        if pe.spectral_abscissa()? >= 0.0 {
            return Err(Error::Model {
                block: "electrical".into(),
                reason: "must be stable".into(),
            });
        }
        let t = 1.0 / fs_hz;
        let (phi, gamma) = pe.zoh(t);
        let (phi_half, gamma_half) = pe.zoh(t / 2.0);
        Ok(Self {
            phi,
            gamma,
            phi_half,
            gamma_half,
            c: pe.c.clone(),
            d: pe.d,
            dc_gain,
            x: DVector::zeros(pe.order()),
        })
    }

    /// Output at mid-interval for the held input `u`, then advance one sample.
    fn advance(&mut self, u: f64) -> f64 {
        let mid = &self.phi_half * &self.x + &self.gamma_half * u;
        let y = (&self.c * &mid)[0] + self.d * u;
        self.x = &self.phi * &self.x + &self.gamma * u;
        y
    }

    fn reset(&mut self) {
        self.x.fill(0.0);
    }
}

impl HystereticActuator {
    /// `stage`: the stage hysteresis (V → µm). `compensator`: inverse feed-forward in
    /// front, if any. `G` is the smallest equivalent gain of the chain over
    /// `normalise_amplitudes_v` (V, > 0) about `offset_v`.
    pub fn new(
        stage: FittedModel,
        compensator: Option<InverseCompensator>,
        normalise_amplitudes_v: &[f64],
        offset_v: f64,
    ) -> Result<Self> {
        check_amplitudes(normalise_amplitudes_v)?;
        finite("offset_v", offset_v)?;
        let mut a = Self {
            stage,
            compensator,
            scale: 1.0,
            rest: 0.0,
            kappas: Vec::new(),
            amplitudes_v: normalise_amplitudes_v.to_vec(),
            electrical: None,
            seen: (f64::INFINITY, f64::NEG_INFINITY),
        };
        Hysteresis::reset(&mut a);
        a.rest = a.raw(0.0);
        Hysteresis::reset(&mut a);
        let g = equivalent_gain(&mut a, normalise_amplitudes_v, offset_v, Compensation::None)?;
        let g_min = g
            .gain_um_per_v
            .iter()
            .cloned()
            .fold(f64::INFINITY, f64::min);
        a.scale = 1.0 / g_min;
        a.kappas = g.gain_um_per_v.iter().map(|x| x / g_min).collect();
        Hysteresis::reset(&mut a);
        Ok(a)
    }

    fn raw(&mut self, u: f64) -> f64 {
        let v = match &mut self.compensator {
            Some(c) => c.step(u),
            None => u,
        };
        self.stage.operator_mut().step(v)
    }

    /// Puts the linear electrical stage `pe` (e.g. the amplifier `Pe`, stable, non-zero DC
    /// gain `ke`) in front of the hysteresis, for a simulation at `fs_hz`: the operator
    /// then maps the command `u` to `ke·H_n(Pe(u)/ke)`, the input of the mechanics `Pm`
    /// (module doc). Use with a loop whose plant is `Pm` only.
    pub fn with_electrical(mut self, pe: &StateSpace, fs_hz: f64) -> Result<Self> {
        self.electrical = Some(ElectricalStage::new(pe, fs_hz)?);
        Ok(self)
    }

    /// `κ(A)` = normalised equivalent gain at each normalisation amplitude (min = 1).
    pub fn kappas(&self) -> &[f64] {
        &self.kappas
    }

    /// The normalisation amplitudes (V).
    pub fn amplitudes_v(&self) -> &[f64] {
        &self.amplitudes_v
    }

    /// `G` (µm/V): the smallest equivalent gain of `H∘c`.
    pub fn normalising_gain_um_per_v(&self) -> f64 {
        1.0 / self.scale
    }

    /// Least and largest input (V, amplifier-input equivalent: what `H∘c` saw) since the
    /// last reset; `None` before the first step.
    pub fn input_range_v(&self) -> Option<(f64, f64)> {
        (self.seen.0 <= self.seen.1).then_some(self.seen)
    }
}

impl Hysteresis for HystereticActuator {
    fn step(&mut self, u: f64) -> f64 {
        self.seen = (self.seen.0.min(u), self.seen.1.max(u));
        (self.raw(u) - self.rest) * self.scale
    }
    fn reset(&mut self) {
        self.seen = (f64::INFINITY, f64::NEG_INFINITY);
        self.stage.operator_mut().reset();
        if let Some(c) = &mut self.compensator {
            c.reset();
        }
    }
}

impl InputOperator for HystereticActuator {
    fn apply(&mut self, u: f64) -> f64 {
        match &mut self.electrical {
            None => self.step(u),
            Some(e) => {
                let ke = e.dc_gain;
                let p = e.advance(u);
                ke * self.step(p / ke)
            }
        }
    }
    fn reset(&mut self) {
        Hysteresis::reset(self);
        if let Some(e) = &mut self.electrical {
            e.reset();
        }
    }
}

/// Options of [`travel_range_steps`].
#[derive(Debug, Clone, PartialEq)]
pub struct TravelRangeOptions {
    /// Sampled simulation (default 1 MHz Tustin, 20 ms): at 1 MHz the sampled simulator
    /// matches the exact one within 0.15 overshoot points (tests/it/simulation.rs).
    pub sampled: SampledOptions,
    /// Amplitudes (V) over which `G` is the smallest gain (κ = 1); default: a small-signal
    /// amplitude (10⁻³ of the smallest half-travel) and half of each travel of the call.
    /// The small-signal one matters: a PI stage's gain for small motions (the settling
    /// around a set-point) is its linear weight, below the gain of any measured range.
    pub normalise_amplitudes_v: Option<Vec<f64>>,
    /// Sine offset of the normalisation (V); immaterial for PI stages. Default 0.
    pub offset_v: f64,
}

impl Default for TravelRangeOptions {
    fn default() -> Self {
        Self {
            sampled: SampledOptions::new(1e6, 20e-3),
            normalise_amplitudes_v: None,
            offset_v: 0.0,
        }
    }
}

/// One step response of [`travel_range_steps`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TravelRangeStep {
    /// The step's size at the hysteresis input, V (amplifier-input equivalent).
    pub travel_v: f64,
    pub compensated: bool,
    /// Step reference `P(0)·H_n(travel)` on the initial loading curve (µm): the position a
    /// steady command `travel_v` reaches from rest.
    pub reference_um: f64,
    /// `H_n(travel)/travel`: the loading-curve secant gain (κ units).
    pub secant_kappa: f64,
    /// κ̄ of the normalised chain over the normalisation amplitudes.
    pub kappa_max: f64,
    pub metrics: Metrics,
}

/// Step responses of `lp` with the hysteretic `stage` (V → µm) at the plant input, for
/// each travel in `travels_v` (V, > 0), without and — if `compensator_model` is given —
/// with its PI inverse in front. With `electrical` (e.g. the application's `cglp_loop_split`),
/// `lp`'s plant is the mechanics and `electrical` the amplifier in front of the hysteresis
/// ([`HystereticActuator::with_electrical`]); without, the operator acts before `lp`'s
/// whole plant. The reference of each step is the position the travel reaches from rest
/// (µm). Errors on invalid inputs, a non-invertible compensator, or a diverged run.
pub fn travel_range_steps(
    lp: &ResetLoop,
    electrical: Option<&StateSpace>,
    stage: &FittedModel,
    compensator_model: Option<&PiModel>,
    travels_v: &[f64],
    opts: &TravelRangeOptions,
) -> Result<Vec<TravelRangeStep>> {
    crate::limits::travels_v("travels_v", travels_v, crate::limits::MAX_AMPLITUDE_LIST)?;
    let norm: Vec<f64> = opts.normalise_amplitudes_v.clone().unwrap_or_else(|| {
        let half_min = travels_v.iter().cloned().fold(f64::INFINITY, f64::min) / 2.0;
        std::iter::once(1e-3 * half_min)
            .chain(travels_v.iter().map(|t| t / 2.0))
            .collect()
    });
    let plant = match electrical {
        Some(pe) => pe.series(&lp.plant),
        None => lp.plant.clone(),
    };
    let dc = plant
        .response(0.0)
        .ok_or_else(|| Error::Model {
            block: "plant".into(),
            reason: "no DC gain (pole at s = 0)".into(),
        })?
        .re;
    let a_min = norm.iter().cloned().fold(f64::INFINITY, f64::min);
    let mut out = Vec::new();
    let mut variants = vec![None];
    if let Some(m) = compensator_model {
        variants.push(Some(InverseCompensator::with_nominal_gain(
            m,
            a_min,
            opts.offset_v,
        )?));
    }
    for comp in variants {
        let compensated = comp.is_some();
        let mut act = HystereticActuator::new(stage.clone(), comp, &norm, opts.offset_v)?;
        if let Some(pe) = electrical {
            act = act.with_electrical(pe, opts.sampled.fs_hz)?;
        }
        let kappa_max = act
            .kappas()
            .iter()
            .cloned()
            .fold(f64::NEG_INFINITY, f64::max);
        for (i, &travel) in travels_v.iter().enumerate() {
            Hysteresis::reset(&mut act);
            let h = act.step(travel);
            InputOperator::reset(&mut act);
            let amplitude =
                crate::limits::reference_of_travel(&format!("travels_v[{i}]"), travel, dc * h)?;
            let reference = Reference::Step { amplitude };
            let traj = simulate_sampled(lp, &reference, &opts.sampled, Some(&mut act))?;
            if let Outcome::Unstable { t_s } = traj.outcome {
                return Err(Error::Numerics(format!(
                    "travel {travel} V (compensated: {compensated}): the loop diverged at t = {t_s} s"
                )));
            }
            out.push(TravelRangeStep {
                travel_v: travel,
                compensated,
                reference_um: dc * h,
                secant_kappa: h / travel,
                kappa_max,
                metrics: Metrics::of(&traj, &reference, None)?,
            });
        }
    }
    Ok(out)
}
