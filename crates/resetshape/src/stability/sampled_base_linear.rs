//! The closed-loop stability of the sampled loop: the poles of the discrete base-linear
//! closed loop at each κ (issue 29 item 3; docs/method.md §9 "Is the sampled loop stable?").
//!
//! The loop the target runs, `e_k = −κ y_k → C_d (KP, pre, the reset element without
//! resets, post) → [z⁻¹] → DAC hold → P`, sampled exactly: every controller block in the
//! state-space form it is simulated and exported in ([`DiscreteController`]), the plant by
//! ZOH (with a loop delay, the modified z-transform of [`DelayedZoh`]). The closed loop is
//! `ξ_{k+1} = A_cl ξ_k`, stable iff every eigenvalue lies inside the unit circle (Franklin,
//! Powell & Workman, *Digital Control of Dynamic Systems*, §4.3). For a linear controller
//! this is the sampled loop's stability; for a reset controller it is the stability of its
//! base-linear system (γ = 1), condition (i) of every reset-stability theorem
//! ([`super::base_linear`]), which the SIDF loop's margins complement.
//!
//! Each block's realisation in the standard form `x_{k+1} = A x_k + B in_k`,
//! `out_k = C x_k + D in_k`:
//! - a TDF-II section `(b0, b1, b2, a1, a2)` ([`Sections`]): `A = [[−a1, 1], [−a2, 0]]`,
//!   `B = [b1 − a1 b0, b2 − a2 b0]ᵀ`, `C = [1, 0]`, `D = b0`;
//! - a block `x_k = Φ x_{k−1} + Γ₀ in_{k−1} + Γ₁ in_k`, `out_k = C x_k + D in_k`
//!   ([`DiscreteBlock`]): with `ξ_k = x_k − Γ₁ in_k`, `A = Φ`, `B = Φ Γ₁ + Γ₀`, `C`,
//!   `D + C Γ₁`;
//! - the computational delay `z⁻¹`: `A = 0`, `B = C = 1`, `D = 0`.

use nalgebra::{DMatrix, DVector, RowDVector};
use serde::Serialize;

use crate::closed_loop::reset_loop::ResetLoop;
use crate::error::{Error, Result};
use crate::lti::delay::{DelayedZoh, TimeDelay};
use crate::numerics::eigen::eigenvalues;
use crate::simulation::discrete::{DiscreteBlock, DiscreteController};
use crate::simulation::sections::Sections;

/// A discrete single-input single-output realisation `x_{k+1} = A x_k + B in_k`,
/// `out_k = C x_k + D in_k`.
#[derive(Debug, Clone)]
struct Discrete {
    a: DMatrix<f64>,
    b: DVector<f64>,
    c: RowDVector<f64>,
    d: f64,
}

impl Discrete {
    fn gain(d: f64) -> Self {
        Self {
            a: DMatrix::zeros(0, 0),
            b: DVector::zeros(0),
            c: RowDVector::zeros(0),
            d,
        }
    }

    fn unit_delay() -> Self {
        Self {
            a: DMatrix::zeros(1, 1),
            b: DVector::from_element(1, 1.0),
            c: RowDVector::from_element(1, 1.0),
            d: 0.0,
        }
    }

    /// `x_k = Φ x_{k−1} + Γ₀ in_{k−1} + Γ₁ in_k` in the standard form (module doc).
    fn of_block(b: &DiscreteBlock) -> Self {
        let n = b.order();
        let phi = DMatrix::from_row_slice(n, n, b.phi_row_major());
        let g0 = DVector::from_column_slice(b.gamma0());
        let g1 = DVector::from_column_slice(b.gamma1());
        let c = RowDVector::from_row_slice(b.c());
        let d = b.d() + (&c * &g1)[(0, 0)];
        Self {
            b: &phi * &g1 + g0,
            a: phi,
            c,
            d,
        }
    }

    /// A gain and its TDF-II sections in series (module doc).
    fn of_sections(s: &Sections) -> Self {
        s.sections().iter().fold(Self::gain(s.gain()), |acc, q| {
            acc.then(&Self {
                a: DMatrix::from_row_slice(2, 2, &[-q.a1, 1.0, -q.a2, 0.0]),
                b: DVector::from_column_slice(&[q.b1 - q.a1 * q.b0, q.b2 - q.a2 * q.b0]),
                c: RowDVector::from_row_slice(&[1.0, 0.0]),
                d: q.b0,
            })
        })
    }

    /// The plant behind the DAC hold, with its loop delay if any: `x_{k+1} = Φ x_k +
    /// Γ₀ w_k + Γ₁ w_{k−1}`, `y_k = C x_k + D w_{k−1}` after `d` unit delays
    /// ([`DelayedZoh`]).
    fn of_delayed_plant(z: &DelayedZoh) -> Self {
        let n = z.phi.nrows();
        let plant = z.plant();
        // States (x, w_{k−1}).
        let mut a = DMatrix::zeros(n + 1, n + 1);
        a.view_mut((0, 0), (n, n)).copy_from(&z.phi);
        a.view_mut((0, n), (n, 1)).copy_from(&z.gamma1);
        let mut b = DVector::zeros(n + 1);
        b.rows_mut(0, n).copy_from(&z.gamma0);
        b[n] = 1.0;
        let mut c = RowDVector::zeros(n + 1);
        c.columns_mut(0, n).copy_from(&plant.c);
        c[n] = plant.d;
        let held = Self { a, b, c, d: 0.0 };
        (0..z.whole_samples)
            .fold(Self::gain(1.0), |acc, _| acc.then(&Self::unit_delay()))
            .then(&held)
    }

    /// `self` then `next` (the output of `self` is the input of `next`).
    fn then(&self, next: &Self) -> Self {
        let (n1, n2) = (self.a.nrows(), next.a.nrows());
        let mut a = DMatrix::zeros(n1 + n2, n1 + n2);
        a.view_mut((0, 0), (n1, n1)).copy_from(&self.a);
        a.view_mut((n1, n1), (n2, n2)).copy_from(&next.a);
        a.view_mut((n1, 0), (n2, n1))
            .copy_from(&(&next.b * &self.c));
        let mut b = DVector::zeros(n1 + n2);
        b.rows_mut(0, n1).copy_from(&self.b);
        b.rows_mut(n1, n2).copy_from(&(&next.b * self.d));
        let mut c = RowDVector::zeros(n1 + n2);
        c.columns_mut(0, n1).copy_from(&(&self.c * next.d));
        c.columns_mut(n1, n2).copy_from(&next.c);
        Self {
            a,
            b,
            c,
            d: self.d * next.d,
        }
    }

    /// `A_cl` of the loop closed by `in_k = −κ out_k`:
    /// `A − κ B C / (1 + κ D)` (`None` when `1 + κ D = 0`, an ill-posed loop).
    fn closed_by(&self, kappa: f64) -> Option<DMatrix<f64>> {
        let den = 1.0 + kappa * self.d;
        (den != 0.0).then(|| &self.a - (&self.b * &self.c) * (kappa / den))
    }
}

/// The sampled base-linear closed loop at one κ.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SampledPoles {
    pub kappa: f64,
    /// The largest pole modulus `max |z_i|` of the closed loop, without its marginal
    /// fixed modes.
    pub pole_modulus_max: f64,
    /// Poles on the unit circle (to [`FIXED_MODE_TOL`]) that the feedback does not move
    /// (the same pole at `FIXED_MODE_GAIN_RATIO·κ`): states the loop neither drives nor
    /// sees, e.g. the difference of two integrators of the same signal (a Clegg
    /// integrator and a parallel PI's integrator, both of `v`), which stays constant in
    /// the base-linear loop and is moved only by the resets. They are reported, not
    /// counted as unstable.
    pub marginal_fixed_modes: usize,
    /// Every other pole inside the unit circle.
    pub stable: bool,
}

/// Tolerance of a marginal fixed mode ([`SampledPoles::marginal_fixed_modes`]): its
/// distance from the unit circle, and from the same pole at a second gain.
pub const FIXED_MODE_TOL: f64 = 1e-8;

/// The second gain, relative to κ, at which a fixed mode is looked for.
pub const FIXED_MODE_GAIN_RATIO: f64 = 1.5;

/// The poles of the sampled base-linear closed loop over κ.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SampledStability {
    /// `discrete_base_linear_poles` (module doc).
    pub test: &'static str,
    pub points: Vec<SampledPoles>,
    /// The κ at which a pole lies on or outside the unit circle.
    pub unstable_kappas: Vec<f64>,
    /// The largest pole modulus over κ.
    pub pole_modulus_max: f64,
    pub stable: bool,
}

/// The poles of the loop `ctrl` (the discretised controller of `system`, with its
/// computational delay) closes around `system`'s plant held by ZOH, at each of `kappas`
/// (module doc). Saturation, resets and the trigger are ignored (the base-linear system).
///
/// # Errors
/// An ill-posed loop (`1 + κ D = 0`), a pole computation that fails to converge.
///
/// # Example
/// ```
/// use resetshape::closed_loop::block::{Block, Chain};
/// use resetshape::closed_loop::reset_loop::ResetLoop;
/// use resetshape::lti::transfer_function::TransferFunction;
/// use resetshape::simulation::discrete::{ControllerOptions, DiscreteController, Discretisation};
/// use resetshape::stability::sampled_base_linear::sampled_base_linear_poles;
/// // An integrator plant 1/s under a gain k with one sample of delay, T = 1 s:
/// // y_{k+1} = y_k + k u_{k−1} closes to z² − z + κk = 0, stable iff κk < 1.
/// let integrator = TransferFunction::new("p", &[1.0], &[1.0, 0.0]).unwrap();
/// let plant = Chain::new(vec![Block::rational("p", integrator)]);
/// let system = ResetLoop::from_chains(0.8, &Chain::new(vec![]), &plant).unwrap();
/// let options = ControllerOptions { fs_hz: 1.0, discretisation: Discretisation::Zoh,
///     saturation: None, computational_delay: true, reset_band: 0.0 };
/// let ctrl = DiscreteController::new(&system, options).unwrap();
/// let s = sampled_base_linear_poles(&ctrl, &system, &[1.0, 1.5]).unwrap();
/// assert!(s.points[0].stable && !s.points[1].stable);
/// // κk = 0.8: |z|² = 0.8 (complex pair).
/// assert!((s.points[0].pole_modulus_max - 0.8f64.sqrt()).abs() < 1e-12);
/// ```
pub fn sampled_base_linear_poles(
    ctrl: &DiscreteController,
    system: &ResetLoop,
    kappas: &[f64],
) -> Result<SampledStability> {
    let t = 1.0 / ctrl.options.fs_hz;
    let mut lp = Discrete::of_sections(&ctrl.pre)
        .then(&Discrete::of_block(&ctrl.reset))
        .then(&Discrete::of_sections(&ctrl.post));
    if ctrl.options.computational_delay {
        lp = lp.then(&Discrete::unit_delay());
    }
    let plant = if system.plant_delay_s > 0.0 {
        Discrete::of_delayed_plant(&DelayedZoh::new(
            &system.plant,
            t,
            TimeDelay::new("delay_s", system.plant_delay_s)?,
        ))
    } else {
        let (phi, gamma) = system.plant.zoh(t);
        Discrete {
            a: phi,
            b: gamma,
            c: system.plant.c.clone(),
            d: system.plant.d,
        }
    };
    let lp = lp.then(&plant);
    let points = kappas
        .iter()
        .map(|&kappa| {
            let a = lp.closed_by(kappa).ok_or_else(|| {
                Error::Numerics(format!(
                    "the sampled loop at κ = {kappa} is ill-posed (1 + κ·D = 0)"
                ))
            })?;
            let poles = eigenvalues(&a)?;
            // The fixed modes: poles the feedback does not move (at a second gain they
            // are still there), i.e. states the loop neither drives nor sees.
            let other = lp
                .closed_by(FIXED_MODE_GAIN_RATIO * kappa)
                .map_or_else(|| Ok(Vec::new()), |a2| eigenvalues(&a2))?;
            let fixed_on_circle = |z: &num_complex::Complex64| {
                (z.norm() - 1.0).abs() <= FIXED_MODE_TOL
                    && other.iter().any(|w| (w - z).norm() <= FIXED_MODE_TOL)
            };
            let marginal_fixed_modes = poles.iter().filter(|z| fixed_on_circle(z)).count();
            let rho = poles
                .iter()
                .filter(|z| !fixed_on_circle(z))
                .map(|z| z.norm())
                .fold(0.0, f64::max);
            Ok(SampledPoles {
                kappa,
                pole_modulus_max: rho,
                marginal_fixed_modes,
                stable: rho < 1.0,
            })
        })
        .collect::<Result<Vec<_>>>()?;
    let unstable_kappas: Vec<f64> = points
        .iter()
        .filter(|p| !p.stable)
        .map(|p| p.kappa)
        .collect();
    Ok(SampledStability {
        test: "discrete_base_linear_poles",
        pole_modulus_max: points
            .iter()
            .map(|p| p.pole_modulus_max)
            .fold(0.0, f64::max),
        stable: unstable_kappas.is_empty(),
        points,
        unstable_kappas,
    })
}
