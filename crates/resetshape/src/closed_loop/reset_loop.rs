//! The reset control loop as a closed-loop state-space system: the chain
//! `e = r − y → pre → reset element → post → plant → y` of docs/method.md §7 (optionally with a
//! shaping filter `C_s` in the reset trigger), and its closed loop `ẋ = A x + B r` between
//! resets with the reset map on the reset states. The simulators
//! ([`crate::simulation`]), the exact periodic steady state
//! ([`crate::closed_loop::steady_state`]) and the stability tests all start from it.

use std::ops::Range;

use nalgebra::{DMatrix, DVector, RowDVector};

use crate::closed_loop::block::Chain;
use crate::error::{Error, Result};
use crate::lti::statespace::StateSpace;
use crate::lti::transfer_function::TransferFunction;
use crate::reset::ResetElement;

/// The reset control loop of docs/method.md §7: `e = r − y → pre → reset → post → plant → y`.
///
/// `reset = None` gives the purely linear loop `pre·post·plant` (the reset element is
/// replaced by a unit gain). All blocks are SISO; `pre` maps the error to the reset
/// input `v`, `post` maps the reset output to the actuator command `u` (V), `plant`
/// maps `u` to the position `y` (µm in the paper).
#[derive(Debug, Clone, PartialEq)]
pub struct ResetLoop {
    pub pre: StateSpace,
    pub reset: Option<ResetElement>,
    pub post: StateSpace,
    pub plant: StateSpace,
    /// Optional shaping filter `C_s` in the reset-trigger path: the reset element still
    /// takes `v` as its input but resets when `C_s·v` crosses zero (Karbasizadeh &
    /// HosseinNia, continuous reset element / shaping filter for reset control). `None`
    /// (the default of [`ResetLoop::new`]) triggers on `v` itself.
    pub trigger: Option<StateSpace>,
    /// The rational transfer functions whose series `pre`, `post` and `trigger` realise,
    /// when known ([`ResetLoop::from_chains`] sets them). The digital controller factors
    /// its linear blocks into second-order sections from their poles and zeros
    /// ([`crate::simulation::discrete`]); a block whose factors are unknown, or do not
    /// match its realisation (a field changed afterwards), is factored from its
    /// discretised realisation instead.
    pub factors: RationalFactors,
    /// The loop's time delay (s), taken at the plant input: the sum of every block's
    /// `delay_s` ([`Chain::delay_s`]). The blocks are time-invariant, so a delay anywhere in
    /// the loop acts on `r → e, y` as this one does (the recorded `v`, `u` are the
    /// controller's, before it). 0 from [`ResetLoop::new`]. The sampled simulator and the
    /// sampled-loop check take it exactly ([`crate::lti::delay::DelayedZoh`]), the exact
    /// simulator by the delayed input's history ([`crate::simulation::delayed`]); the
    /// closed-loop flow [`ResetLoop::closed_loop`] — so the exact periodic steady state and
    /// the pole test — refuses a delayed loop.
    pub plant_delay_s: f64,
}

/// The continuous rational factors of the controller's linear blocks, in chain order
/// (`None`: not known). `pre` includes KP as a gain.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RationalFactors {
    pub pre: Option<Vec<TransferFunction>>,
    pub post: Option<Vec<TransferFunction>>,
    pub trigger: Option<Vec<TransferFunction>>,
}

/// A linear output of the closed loop: `value = c·x + d·r` (x: closed-loop state,
/// r: reference value at the same instant).
#[derive(Debug, Clone, PartialEq)]
pub struct OutputMap {
    pub c: RowDVector<f64>,
    pub d: f64,
}

/// The closed loop of a [`ResetLoop`] as one state-space flow `ẋ = A x + B r`
/// (between resets), with the signals `e, v, u, y` as [`OutputMap`]s and the reset map
/// `x_R⁺ = A_ρ x_R` acting on the states `reset_states` (docs/method.md §7).
///
/// State order: pre, reset element, post, plant (as in [`StateSpace::series`]), then the
/// trigger filter's states when the loop has one.
#[derive(Debug, Clone, PartialEq)]
pub struct ClosedLoop {
    pub a: DMatrix<f64>,
    pub b: DVector<f64>,
    pub e: OutputMap,
    pub v: OutputMap,
    pub u: OutputMap,
    pub y: OutputMap,
    pub reset_states: Range<usize>,
    /// `A_ρ` (square, `reset_states.len()`); empty for a linear loop.
    pub a_rho: DMatrix<f64>,
    /// The reset-trigger signal `C_s·v` when the loop has a trigger filter
    /// ([`ResetLoop::trigger`]); `None`: the trigger is `v`.
    pub trigger: Option<OutputMap>,
}

impl ClosedLoop {
    /// The signal whose zero crossings reset the element: the trigger or `v`.
    pub fn trigger_signal(&self) -> &OutputMap {
        self.trigger.as_ref().unwrap_or(&self.v)
    }
}

fn model_error(reason: impl Into<String>) -> Error {
    Error::Model {
        block: "reset loop".into(),
        reason: reason.into(),
    }
}

impl ResetLoop {
    /// Builds and validates a loop (see [`ResetLoop::validate`]).
    pub fn new(
        pre: StateSpace,
        reset: Option<ResetElement>,
        post: StateSpace,
        plant: StateSpace,
    ) -> Result<Self> {
        let l = Self {
            pre,
            reset,
            post,
            plant,
            trigger: None,
            factors: RationalFactors::default(),
            plant_delay_s: 0.0,
        };
        l.validate()?;
        Ok(l)
    }

    /// The same loop with the shaping filter `trigger` = `C_s` in the reset-trigger path
    /// (see [`ResetLoop::trigger`]); validated like [`ResetLoop::new`].
    pub fn with_trigger(&self, trigger: StateSpace) -> Result<Self> {
        let mut factors = self.factors.clone();
        factors.trigger = None;
        let l = Self {
            trigger: Some(trigger),
            factors,
            ..self.clone()
        };
        l.validate()?;
        Ok(l)
    }

    /// The same controller (pre, reset element, post, trigger filter and their rational
    /// factors) around another plant, e.g. the part of the plant behind a hysteretic stage;
    /// validated like [`ResetLoop::new`].
    pub fn with_plant(&self, plant: StateSpace) -> Result<Self> {
        let l = Self {
            plant,
            ..self.clone()
        };
        l.validate()?;
        Ok(l)
    }

    /// Checks the trigger filter's dimensions and finiteness, and well-posedness of the
    /// feedback: the loop's direct feedthrough `D = D_pre·D_R·D_post·D_plant` must satisfy
    /// `1 + D ≠ 0` (otherwise `e = r − y` has no unique solution). (A [`ResetElement`]
    /// holds its own invariants: sizes and finiteness are checked when it is built.)
    pub fn validate(&self) -> Result<()> {
        if let Some(t) = &self.trigger {
            let m = t.order();
            let ok = t.a.ncols() == m && t.b.len() == m && t.c.len() == m;
            let finite =
                t.a.iter()
                    .chain(t.b.iter())
                    .chain(t.c.iter())
                    .all(|x| x.is_finite())
                    && t.d.is_finite();
            if !(ok && finite) {
                return Err(model_error(
                    "trigger filter: dimension mismatch or non-finite entry",
                ));
            }
        }
        crate::limits::delay_s("delay_s", self.plant_delay_s)?;
        let d = self.pre.d * self.reset_base().d * self.post.d * self.plant.d;
        if (1.0 + d).abs() < 1e-12 {
            return Err(model_error(format!(
                "ill-posed feedback: 1 + D = {} with loop feedthrough D = {d}",
                1.0 + d
            )));
        }
        Ok(())
    }

    /// The reset element's base-linear system (A_R, B_R, C_R, D_R), or a unit gain for a
    /// linear loop.
    pub fn reset_base(&self) -> StateSpace {
        match &self.reset {
            Some(r) => r.base_linear(),
            None => StateSpace::gain(1.0),
        }
    }

    /// The same loop with the plant output multiplied by `kappa` (𝒫 = κ·P, docs/method.md §1).
    pub fn with_plant_gain(&self, kappa: f64) -> ResetLoop {
        ResetLoop {
            plant: self.plant.scaled(kappa),
            ..self.clone()
        }
    }

    /// The closed loop as one flow plus reset map (see [`ClosedLoop`]).
    ///
    /// With `L = pre·R·post·plant` (base-linear R) and `e = (r − C_L x)/(1 + D_L)`:
    /// `A = A_L − B_L C_L/(1+D_L)`, `B = B_L/(1+D_L)`, and every block output
    /// `z = C_z x + D_z e` becomes `(C_z − D_z C_L/(1+D_L)) x + D_z/(1+D_L) r`.
    ///
    /// # Errors
    /// An invalid loop ([`Self::validate`]), or a loop with a time delay: its closed loop
    /// has no finite state.
    pub fn closed_loop(&self) -> Result<ClosedLoop> {
        self.validate()?;
        if self.plant_delay_s > 0.0 {
            return Err(Error::Model {
                block: "delay".into(),
                reason: format!(
                    "the loop has a time delay of {} s (`delay_s`): its closed loop has no \
                     finite state, so the exact periodic steady state and the closed-loop poles \
                     do not apply; the simulations (exact, and sampled with `[simulation] \
                     fs_hz` or `simulate --fs-hz`) and the frequency-domain analyses take \
                     the delay exactly",
                    self.plant_delay_s
                ),
            });
        }
        let k1 = self.pre.clone();
        let k2 = k1.series(&self.reset_base());
        let k3 = k2.series(&self.post);
        let l = k3.series(&self.plant);
        let n = l.order();
        let den = 1.0 + l.d;
        let c_e = -&l.c / den;
        let d_e = 1.0 / den;
        let pad = |c: &RowDVector<f64>| {
            let mut p = RowDVector::zeros(n);
            p.columns_mut(0, c.len()).copy_from(c);
            p
        };
        let map = |c: RowDVector<f64>, d: f64| OutputMap {
            c: &c + &c_e * d,
            d: d * d_e,
        };
        let a = &l.a + &l.b * &c_e;
        let b = &l.b * d_e;
        let nr = self.reset.as_ref().map_or(0, |r| r.a_r().nrows());
        let n1 = self.pre.order();
        let v = map(pad(&k1.c), k1.d);
        let mut cl = ClosedLoop {
            a,
            b,
            e: OutputMap {
                c: c_e.clone(),
                d: d_e,
            },
            v: v.clone(),
            u: map(pad(&k3.c), k3.d),
            y: map(l.c.clone(), l.d),
            reset_states: n1..n1 + nr,
            a_rho: self
                .reset
                .as_ref()
                .map_or(DMatrix::zeros(0, 0), |r| r.a_rho().clone()),
            trigger: None,
        };
        if let Some(t) = &self.trigger {
            // ẋ_s = A_s x_s + B_s v, v = C_v x + D_v r; trigger = C_s x_s + D_s v.
            let m = t.order();
            let nn = n + m;
            let mut a = DMatrix::zeros(nn, nn);
            a.view_mut((0, 0), (n, n)).copy_from(&cl.a);
            a.view_mut((n, 0), (m, n)).copy_from(&(&t.b * &v.c));
            a.view_mut((n, n), (m, m)).copy_from(&t.a);
            let mut b = DVector::zeros(nn);
            b.rows_mut(0, n).copy_from(&cl.b);
            b.rows_mut(n, m).copy_from(&(&t.b * v.d));
            let widen = |o: &OutputMap| {
                let mut c = RowDVector::zeros(nn);
                c.columns_mut(0, n).copy_from(&o.c);
                OutputMap { c, d: o.d }
            };
            let mut trig = widen(
                &(OutputMap {
                    c: &v.c * t.d,
                    d: v.d * t.d,
                }),
            );
            trig.c.columns_mut(n, m).copy_from(&t.c);
            cl = ClosedLoop {
                a,
                b,
                e: widen(&cl.e),
                v: widen(&cl.v),
                u: widen(&cl.u),
                y: widen(&cl.y),
                trigger: Some(trig),
                ..cl
            };
        }
        Ok(cl)
    }
}

impl ResetLoop {
    /// The loop `e → KP → controller → plant` realised from block chains (docs/method.md §7 order):
    /// `pre` = KP · (controller blocks before the reset element), the reset element, `post`
    /// = the controller blocks after it, `plant` = the plant chain (at κ = 1). A controller
    /// without a reset element gives a linear loop (`pre` = KP · controller, `post` = 1).
    ///
    /// The chains' delay blocks, and the input delays of the models fitted to measured
    /// blocks ([`Chain::realised_delay_s`]), become the loop's [`Self::plant_delay_s`].
    pub fn from_chains(kp: f64, controller: &Chain, plant: &Chain) -> Result<Self> {
        let delay = crate::limits::delay_s(
            "delay_s",
            controller.realised_delay_s() + plant.realised_delay_s(),
        )?;
        let mut lp =
            Self::from_finite_chains(kp, &controller.without_delays(), &plant.without_delays())?;
        lp.plant_delay_s = delay;
        Ok(lp)
    }

    fn from_finite_chains(kp: f64, controller: &Chain, plant: &Chain) -> Result<Self> {
        let plant = plant.realize()?;
        let with_kp = |c: &Chain| -> Option<Vec<TransferFunction>> {
            let mut v = vec![TransferFunction::gain("KP", kp).ok()?];
            v.extend(c.rational_factors()?);
            Some(v)
        };
        match controller.split_at_reset()? {
            Some((before, reset, after)) => {
                let mut lp = Self::new(
                    before.realize()?.scaled(kp),
                    Some(reset.clone()),
                    after.realize()?,
                    plant,
                )?;
                lp.factors.pre = with_kp(&before);
                lp.factors.post = after.rational_factors();
                match controller.reset_trigger() {
                    Some(cs) => {
                        let mut lp = lp.with_trigger(cs.realize())?;
                        lp.factors.trigger = Some(vec![cs.clone()]);
                        Ok(lp)
                    }
                    None => Ok(lp),
                }
            }
            None => {
                let mut lp = Self::new(
                    controller.realize()?.scaled(kp),
                    None,
                    StateSpace::gain(1.0),
                    plant,
                )?;
                lp.factors.pre = with_kp(controller);
                lp.factors.post = Some(Vec::new());
                Ok(lp)
            }
        }
    }
}
