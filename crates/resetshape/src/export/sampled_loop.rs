//! What sampling does to the design: the discrete controller's response against the
//! continuous one at the cross-overs, and the phase margins of the sampled loop over κ.
//!
//! The sampled loop at `z = e^{jωT}` (ω below Nyquist) is the continuous describing-function
//! loop `KP·κ·𝒞1·C·P(jω)` (the design's open loop, docs/method.md §2–§5) times the factor
//!
//! `F(ω) = [C_d(e^{jωT}) · P_zoh(e^{jωT})] / [C(jω) · P(jω)]`,
//!
//! with `C`, `C_d` the base-linear controller (pre · reset element without resets · post)
//! continuous and discretised (with the computational delay `z⁻¹` when configured), and
//! `P_zoh` the plant discretised by ZOH (the DAC hold); with a loop delay `τ`
//! ([`ResetLoop::plant_delay_s`]) `P` includes `e^{−jωτ}` and `P_zoh` is the exact discrete
//! equivalent of the hold and the delay ([`DelayedZoh`], the modified z-transform, as the
//! sampled simulator runs it). For a linear controller this is the
//! exact discrete loop; for the CgLp it takes the discretisation of the reset element's
//! base-linear part as the change of its describing function (the SIDF of a sampled reset
//! element is not computed). The margins are found by the design's own κ sweep
//! ([`crate::design::proposition1::sweep_kappa`]) with `F` as a measured block.

use num_complex::Complex64;
use serde::Serialize;

use crate::closed_loop::block::{Block, Chain};
use crate::closed_loop::margins::SampledResponse;
use crate::closed_loop::reset_loop::ResetLoop;
use crate::design::cglp::Cglp;
use crate::design::objective::{TuningSettings, SEARCH_POINTS};
use crate::design::proposition1::{
    proposition1_sampled, sweep_kappa, Analysis, Ends, PmViolation, Requirements, RobustDesign,
    PM_TOL_DEG,
};
use crate::design::tuning::{tune_sampled, Tuned};
use crate::error::{short, Error, Result};
use crate::lti::delay::{DelayedZoh, TimeDelay};
use crate::lti::frequency::{hz, rad_s, FrequencyGrid};
use crate::lti::frf::Frf;
use crate::progress::Progress;
use crate::simulation::discrete::{
    ControllerOptions, DiscreteBlock, DiscreteController, Discretisation,
};
use crate::stability::sampled_base_linear::{sampled_base_linear_poles, SampledStability};

/// The designed loop whose sampling is checked.
#[derive(Debug, Clone, Copy)]
pub struct DesignedLoop<'a> {
    /// The describing-function open loop without KP: controller chain then plant (κ = 1).
    pub shape: &'a Chain,
    pub kp: f64,
    /// The same loop realised (its controller is what is discretised).
    pub system: &'a ResetLoop,
    pub requirements: &'a Requirements,
    pub analysis: &'a Analysis,
    /// The continuous design's cross-overs `fc(1)`, `fc(κ̄)` (Hz).
    pub fc_hz: Ends,
}

/// The controller's response at one cross-over frequency, discrete against continuous.
#[derive(Debug, Clone, Serialize)]
pub struct PhaseLoss {
    /// `fc(1)` or `fc(κ̄)`.
    pub at: &'static str,
    pub f_hz: f64,
    /// `20 log10 |C_d / C|` (dB).
    pub controller_gain_change_db: f64,
    /// `−∠(C_d / C)` (deg, positive = lag): discretisation and computational delay.
    pub controller_phase_loss_deg: f64,
    /// The computational delay's share, `ωT` (deg; 0 without delay).
    pub delay_phase_loss_deg: f64,
    /// `−∠(P_zoh / P)` (deg): the DAC hold.
    pub hold_phase_loss_deg: f64,
    /// Controller and hold together: the loop's phase loss at this frequency (deg).
    pub loop_phase_loss_deg: f64,
}

/// The sampled loop's margins over the κ grid.
#[derive(Debug, Clone, Serialize)]
pub struct SampledLoop {
    pub fs_hz: f64,
    /// Highest analysis frequency (below Nyquist).
    pub f_max_hz: f64,
    pub phase_loss: Vec<PhaseLoss>,
    pub fc_hz: Ends,
    pub pm_deg: Ends,
    pub pm_deg_min_over_kappa: f64,
    pub pm_deg_max_over_kappa: f64,
    /// Tolerance (deg) on the band used for `robust`.
    pub pm_tolerance_deg: f64,
    /// Every PM within `[pm_min − tol, pm_max + tol]`.
    pub robust: bool,
    /// The κ whose sampled-loop PM leaves the band.
    pub kappas_outside_band: Vec<f64>,
    /// The κ point farthest outside the band, and by how much (absent inside the band).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub worst_violation: Option<PmViolation>,
    /// The warning to print when `robust` is false (absent from the JSON when it is true).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub warning: Option<String>,
    /// The closed-loop stability of the sampled loop over the κ grid: the poles of its
    /// discrete base-linear closed loop ([`sampled_base_linear_poles`]).
    pub stability: SampledStability,
}

/// Fraction of Nyquist up to which the sampled loop is analysed.
const NYQUIST_FRACTION: f64 = 0.45;

fn base_linear(system: &ResetLoop, omega: f64) -> Option<Complex64> {
    Some(
        system.pre.response(omega)?
            * system.reset_base().response(omega)?
            * system.post.response(omega)?,
    )
}

/// The plant behind the DAC hold, without or with the loop's delay.
enum HeldPlant {
    Zoh(DiscreteBlock),
    Delayed(DelayedZoh),
}

struct Factor {
    ctrl: DiscreteController,
    plant_zoh: HeldPlant,
    t: f64,
}

impl Factor {
    fn new(system: &ResetLoop, options: ControllerOptions) -> Result<Self> {
        let t = 1.0 / options.fs_hz;
        Ok(Self {
            ctrl: DiscreteController::new(system, options)?,
            plant_zoh: if system.plant_delay_s > 0.0 {
                HeldPlant::Delayed(DelayedZoh::new(
                    &system.plant,
                    t,
                    TimeDelay::new("delay_s", system.plant_delay_s)?,
                ))
            } else {
                HeldPlant::Zoh(DiscreteBlock::new(
                    &system.plant,
                    t,
                    Discretisation::Zoh,
                    "plant",
                )?)
            },
            t,
        })
    }

    /// `(C_d/C, P_zoh/P)` at `omega`.
    fn ratios(&self, system: &ResetLoop, omega: f64) -> Result<(Complex64, Complex64)> {
        let fail = || {
            Error::Numerics(format!(
                "controller or plant response undefined at {:.6} Hz",
                hz(omega)
            ))
        };
        let c = base_linear(system, omega).ok_or_else(fail)?;
        let cd = self.ctrl.linear_response(omega).ok_or_else(fail)?;
        let (p, pd) = match &self.plant_zoh {
            HeldPlant::Zoh(b) => (
                system.plant.response(omega).ok_or_else(fail)?,
                b.response(omega, self.t).ok_or_else(fail)?,
            ),
            HeldPlant::Delayed(z) => (
                system.plant.response(omega).ok_or_else(fail)?
                    * Complex64::from_polar(1.0, -omega * system.plant_delay_s),
                z.response(omega, self.t).ok_or_else(fail)?,
            ),
        };
        Ok((cd / c, pd / p))
    }
}

/// The loop the target runs, as a loop shape: the describing-function loop `shape`
/// (without KP) times the measured factor `F` of the module header, on the analysis grid
/// cut at [`NYQUIST_FRACTION`]`·fs` (the grid's density kept). `F` depends on the
/// controller's blocks, the plant and the options, not on KP (`C_d/C` is a ratio of two
/// responses linear in KP), so Proposition 1 on this shape is the design for the target.
pub struct TargetShape {
    /// `shape · F`.
    pub shape: Chain,
    /// `shape` sampled on `analysis`'s grid.
    pub response: SampledResponse,
    /// The cut grid, with the design's κ points.
    pub analysis: Analysis,
    /// Highest analysis frequency (Hz).
    pub f_max_hz: f64,
}

/// [`TargetShape`] of `shape` for the controller of `system` at `options` (KP of `system`
/// is immaterial); also the factor, for the phase-loss table.
fn target_shape_with(
    shape: &Chain,
    system: &ResetLoop,
    analysis: &Analysis,
    options: ControllerOptions,
) -> Result<(TargetShape, Factor)> {
    let factor = Factor::new(system, options)?;
    let fs = options.fs_hz;
    let grid_f = analysis.grid().f_hz();
    let (f_lo, f_hi) = (grid_f[0], grid_f[grid_f.len() - 1]);
    let f_top = f_hi.min(NYQUIST_FRACTION * fs);
    if f_top <= f_lo {
        return Err(crate::error::invalid(
            "fs_hz",
            format!(
                "{fs} Hz is too low: {NYQUIST_FRACTION}·fs = {} Hz must exceed the analysis grid start {f_lo} Hz",
                NYQUIST_FRACTION * fs
            ),
        ));
    }
    // Keep the analysis grid's density (points per decade).
    let per_decade = grid_f.len() as f64 / (f_hi / f_lo).log10();
    let points = ((f_top / f_lo).log10() * per_decade).ceil().max(2.0) as usize;
    let grid = FrequencyGrid::log_hz(f_lo, f_top, points)?;
    let values: Vec<Complex64> = grid
        .omega()
        .iter()
        .map(|&w| factor.ratios(system, w).map(|(c, p)| c * p))
        .collect::<Result<_>>()?;
    let frf = Frf::new("sampling", &grid.f_hz(), &values)?;
    let shape = shape.with(Block::Measured(frf));
    let analysis = Analysis::on_grid(grid, analysis.kappa_points())?;
    let response = SampledResponse::new(&shape, analysis.grid())?;
    Ok((
        TargetShape {
            shape,
            response,
            analysis,
            f_max_hz: f_top,
        },
        factor,
    ))
}

/// The loop shape the target runs ([`TargetShape`]).
///
/// # Errors
/// A sampling rate whose analysis grid would be empty, a failed discretisation, a
/// response undefined on the grid.
pub fn target_shape(
    shape: &Chain,
    system: &ResetLoop,
    analysis: &Analysis,
    options: ControllerOptions,
) -> Result<TargetShape> {
    Ok(target_shape_with(shape, system, analysis, options)?.0)
}

/// The design for the target: Proposition 1 (docs/method.md §3, eq. 7–8) on the loop the
/// target runs, `shape · F` ([`target_shape`]): KP, the cross-overs and the phase margins
/// over κ of the sampled loop. `system` realises `shape` with any KP (the continuous
/// design's).
///
/// # Errors
/// Those of [`target_shape`]; Assumption 1 failing on the sampled loop (no phase band).
pub fn design_for_target(
    shape: &Chain,
    system: &ResetLoop,
    requirements: &Requirements,
    analysis: &Analysis,
    options: ControllerOptions,
) -> Result<RobustDesign> {
    let t = target_shape(shape, system, analysis, options)?;
    proposition1_sampled(&t.shape, &t.response, requirements, &t.analysis)
}

/// The phase lost at `fc(1)`, `fc(κ̄)` and the sampled loop's margins at `options.fs_hz`,
/// with the band of `lp.requirements` widened by `pm_tolerance_deg`.
///
/// # Errors
/// A sampling rate too low for the analysis grid (Nyquist below the grid start or the
/// cross-overs), a failed discretisation, no cross-over of the sampled loop.
pub fn sampled_loop(
    lp: &DesignedLoop<'_>,
    options: ControllerOptions,
    pm_tolerance_deg: f64,
) -> Result<SampledLoop> {
    let fs = options.fs_hz;
    let f_lo = lp.analysis.f_min_hz();
    let f_top = lp.analysis.f_max_hz().min(NYQUIST_FRACTION * fs);
    if f_top <= f_lo || f_top <= lp.fc_hz.worst.max(lp.fc_hz.nominal) {
        return Err(crate::error::invalid(
            "fs_hz",
            format!(
                "{fs} Hz is too low: {NYQUIST_FRACTION}·fs = {} Hz must exceed the cross-overs (up to {:.1} Hz) and the analysis grid start {f_lo} Hz",
                NYQUIST_FRACTION * fs,
                lp.fc_hz.worst.max(lp.fc_hz.nominal)
            ),
        ));
    }
    let (target, factor) = target_shape_with(lp.shape, lp.system, lp.analysis, options)?;
    let sweep = sweep_kappa(
        &target.shape,
        &target.response,
        lp.kp,
        lp.requirements,
        &target.analysis,
    )?;

    let mut phase_loss = Vec::new();
    for (at, f) in [("fc(1)", lp.fc_hz.nominal), ("fc(κ̄)", lp.fc_hz.worst)] {
        let w = rad_s(f);
        let (c, p) = factor.ratios(lp.system, w)?;
        let delay = if options.computational_delay {
            (w / fs).to_degrees()
        } else {
            0.0
        };
        phase_loss.push(PhaseLoss {
            at,
            f_hz: f,
            controller_gain_change_db: 20.0 * c.norm().log10(),
            controller_phase_loss_deg: -c.arg().to_degrees(),
            delay_phase_loss_deg: delay,
            hold_phase_loss_deg: -p.arg().to_degrees(),
            loop_phase_loss_deg: -(c * p).arg().to_degrees(),
        });
    }
    let kappas: Vec<f64> = sweep.points.iter().map(|p| p.kappa).collect();
    let stability = sampled_base_linear_poles(&factor.ctrl, lp.system, &kappas)?;
    let tol = pm_tolerance_deg.max(PM_TOL_DEG);
    let req = lp.requirements;
    let outside: Vec<f64> = sweep
        .points
        .iter()
        .filter(|p| p.pm_deg < req.pm_min_deg() - tol || p.pm_deg > req.pm_max_deg() + tol)
        .map(|p| p.kappa)
        .collect();
    let robust = outside.is_empty();
    let warning = (!robust).then(|| {
        format!(
            "at fs = {} Hz the sampled loop leaves the phase-margin band [{}, {}]° (tolerance {pm_tolerance_deg}°) \
             for {} of {} κ values (κ = {:.4} … {:.4}); PM over κ {:.2}–{:.2}°",
            short(fs),
            req.pm_min_deg(),
            req.pm_max_deg(),
            outside.len(),
            sweep.points.len(),
            outside[0],
            outside[outside.len() - 1],
            sweep.pm_deg_min_over_kappa,
            sweep.pm_deg_max_over_kappa
        )
    });
    Ok(SampledLoop {
        fs_hz: fs,
        f_max_hz: target.f_max_hz,
        phase_loss,
        fc_hz: sweep.fc_hz,
        pm_deg: sweep.pm_deg,
        pm_deg_min_over_kappa: sweep.pm_deg_min_over_kappa,
        pm_deg_max_over_kappa: sweep.pm_deg_max_over_kappa,
        pm_tolerance_deg,
        robust,
        kappas_outside_band: outside,
        worst_violation: if robust {
            None
        } else {
            sweep.worst_violation.clone()
        },
        warning,
        stability,
    })
}

/// Why a controller with this sampled loop is not safe to export, or `None`: the rule
/// `export` refuses by (issue 29 item 3), in one place. Unsafe are a rate that breaks the
/// sampling-rate rule ([`crate::limits::sampling_rate`], the rule `simulate` refuses low
/// rates by; `rate_rule` is its message), an unstable sampled loop (a pole of the discrete
/// base-linear closed loop on or outside the unit circle at some κ,
/// [`sampled_base_linear_poles`]; docs/method.md §9), and a stable sampled loop whose
/// phase margin leaves the band at some κ (`sampled.robust` false: the band is lost).
pub fn unsafe_reason(
    sampled: &SampledLoop,
    requirements: &Requirements,
    rate_rule: Option<String>,
) -> Option<String> {
    let mut why: Vec<String> = rate_rule.into_iter().collect();
    let st = &sampled.stability;
    if !st.stable {
        let worst = st
            .points
            .iter()
            .max_by(|a, b| a.pole_modulus_max.total_cmp(&b.pole_modulus_max))
            .expect("an unstable κ");
        why.push(format!(
            "unstable: the sampled loop at {} Hz is unstable at {} of its κ values \
             (κ = {:.4} … {:.4}): its discrete base-linear closed loop has a pole of modulus \
             {:.4} outside the unit circle at κ = {:.4}",
            short(sampled.fs_hz),
            st.unstable_kappas.len(),
            st.unstable_kappas[0],
            st.unstable_kappas[st.unstable_kappas.len() - 1],
            worst.pole_modulus_max,
            worst.kappa
        ));
    }
    if !sampled.robust {
        let band = format!(
            "[{}, {}]°",
            requirements.pm_min_deg(),
            requirements.pm_max_deg()
        );
        let lost =
            match &sampled.worst_violation {
                Some(v) => {
                    format!(
                "the sampled loop at {} Hz leaves the phase-margin band {band} at {} of its κ \
                 values (κ = {:.4} … {:.4}); farthest at κ = {:.4}: PM {:.2}° at {:.1} Hz, \
                 {:.2}° {} {} = {}°",
                short(sampled.fs_hz),
                sampled.kappas_outside_band.len(),
                sampled.kappas_outside_band[0],
                sampled.kappas_outside_band[sampled.kappas_outside_band.len() - 1],
                v.kappa,
                v.pm_deg,
                v.f_hz,
                v.by_deg,
                if v.pm_deg < v.bound_deg { "below" } else { "above" },
                v.requirement,
                v.bound_deg
            )
                }
                None => format!(
                    "the sampled loop at {} Hz leaves the phase-margin band {band}: PM over κ \
                 {:.2}–{:.2}°",
                    short(sampled.fs_hz),
                    sampled.pm_deg_min_over_kappa,
                    sampled.pm_deg_max_over_kappa
                ),
            };
        why.push(if st.stable {
            format!("band lost: {lost} (the sampled loop is stable at every κ)")
        } else {
            lost
        });
    }
    (!why.is_empty()).then(|| why.join("; "))
}

/// Highest sampling rate tried by [`lowest_fs`] (Hz).
pub const FS_SEARCH_MAX_HZ: f64 = 1e6;

/// The lowest sampling rate (Hz, to 0.5 %) at which the sampled loop keeps the band
/// (with `pm_tolerance_deg`) and is stable, searched from `options.fs_hz`
/// ([`lowest_rate`]); `None` when even [`FS_SEARCH_MAX_HZ`] does not keep it (a design at the edge of its band loses it to any sampling).
/// The other options (discretisation, delay) are those of `options`.
///
/// # Errors
/// A failure of [`sampled_loop`] other than a rate too low for it or a loop without a
/// design.
pub fn lowest_fs(
    lp: &DesignedLoop<'_>,
    options: ControllerOptions,
    pm_tolerance_deg: f64,
) -> Result<Option<f64>> {
    let at = |fs: f64| ControllerOptions {
        fs_hz: fs,
        discretisation: match options.discretisation {
            // A pre-warping frequency must stay below every tried Nyquist frequency.
            Discretisation::Tustin {
                prewarp_hz: Some(p),
            } if p >= fs / 2.0 => Discretisation::Tustin { prewarp_hz: None },
            d => d,
        },
        ..options
    };
    // A rate keeps the band when its sampled loop is robust. A rate too low for the
    // cross-overs (the check's own refusal) or whose sampled loop has no design (no
    // cross-over, no band: `Error::Design`) loses it; any other failure is an error of
    // its own and is returned, not taken for a lost band.
    // Below the sampling-rate rule's minimum no export is written: the band counts as lost.
    let fs_min = crate::limits::MIN_SAMPLES_PER_CROSSOVER * lp.fc_hz.nominal.max(lp.fc_hz.worst);
    let ok = |fs: f64| -> Result<bool> {
        if fs < fs_min {
            return Ok(false);
        }
        match sampled_loop(lp, at(fs), pm_tolerance_deg) {
            Ok(s) => Ok(s.robust && s.stability.stable),
            Err(Error::InvalidParameter { .. } | Error::Design(_)) => Ok(false),
            Err(e) => Err(e),
        }
    };
    lowest_rate(ok, options.fs_hz)
}

/// The lowest rate (Hz, to 0.5 %) up to [`FS_SEARCH_MAX_HZ`] where `ok` holds, searched
/// from `start` (the requested rate): halved while it holds, else (when it holds at
/// [`FS_SEARCH_MAX_HZ`], otherwise `None`) doubled until it holds, then bisected in ln fs.
/// Bounded: at most `log2(FS_SEARCH_MAX_HZ / start) + 1` doublings or about 20 halvings,
/// and 8 bisections;
/// a refused export (the requested rate fails) starts next to the answer instead of
/// decades above it (for the default design refused at 2 kHz, the band held from 4.1 kHz:
/// 1 + 8 halvings + 8 bisections from [`FS_SEARCH_MAX_HZ`], 1 + 1 + 2 doublings + 8
/// bisections from 2 kHz). `ok` is taken to be monotonic in fs.
fn lowest_rate(ok: impl Fn(f64) -> Result<bool>, start: f64) -> Result<Option<f64>> {
    let start = start.clamp(1.0, FS_SEARCH_MAX_HZ);
    let (mut good, mut bad);
    if ok(start)? {
        good = start;
        bad = start / 2.0;
        while ok(bad)? {
            good = bad;
            bad /= 2.0;
            if bad < 1.0 {
                return Ok(Some(good));
            }
        }
    } else {
        // One look at the top first: a band lost everywhere costs two evaluations.
        if start >= FS_SEARCH_MAX_HZ || !ok(FS_SEARCH_MAX_HZ)? {
            return Ok(None);
        }
        bad = start;
        loop {
            let next = (bad * 2.0).min(FS_SEARCH_MAX_HZ);
            if ok(next)? {
                good = next;
                break;
            }
            bad = next;
        }
    }
    while good / bad > 1.005 {
        let mid = (good * bad).sqrt();
        if ok(mid)? {
            good = mid;
        } else {
            bad = mid;
        }
    }
    Ok(Some(good))
}

/// The lowest sampling rate (Hz, to 0.5 %) at which the design for the target
/// ([`design_for_target`], KP redone at each rate) keeps the band, with the sampling-rate
/// rule's minimum ([`crate::limits::MIN_SAMPLES_PER_CROSSOVER`]) on its cross-overs,
/// searched from `options.fs_hz` ([`lowest_rate`]); `None` when even
/// [`FS_SEARCH_MAX_HZ`] does not. The other options are `options`'.
///
/// # Errors
/// A failure other than a lost band (no phase band, a rate too low for the grid).
pub fn lowest_fs_for_target(
    shape: &Chain,
    system: &ResetLoop,
    requirements: &Requirements,
    analysis: &Analysis,
    options: ControllerOptions,
) -> Result<Option<f64>> {
    let ok = |fs: f64| -> Result<bool> {
        let o = ControllerOptions {
            fs_hz: fs,
            discretisation: match options.discretisation {
                Discretisation::Tustin {
                    prewarp_hz: Some(p),
                } if p >= fs / 2.0 => Discretisation::Tustin { prewarp_hz: None },
                d => d,
            },
            ..options
        };
        match design_for_target(shape, system, requirements, analysis, o) {
            Ok(d) => Ok(d.sweep.robust
                && fs
                    >= crate::limits::MIN_SAMPLES_PER_CROSSOVER
                        * d.sweep.fc_hz.nominal.max(d.sweep.fc_hz.worst)),
            Err(Error::InvalidParameter { .. } | Error::Design(_)) => Ok(false),
            Err(e) => Err(e),
        }
    };
    lowest_rate(ok, options.fs_hz)
}

/// The CgLp tuned for the target: the tuner's result on the sampled loop and the one-step
/// correction it took.
#[derive(Debug, Clone)]
pub struct TargetTuning {
    pub tuned: Tuned,
    /// The first pass's CgLp (tuned with the sampling factor of the linear blocks only).
    pub first_pass: Cglp,
}

/// The tuners (`[cglp] mode = "optimize"`, exact or paper method, shaped or not) on the
/// loop the target of `options` runs (issue 29 item 1): the constraints, the objective and
/// KP on `C·P·F` ([`crate::design::tuning::tune_sampled`]), with `F` of the module header
/// sampled on the tuner's own frequency grid (the analysis grid cut at
/// [`NYQUIST_FRACTION`]`·fs`). `F` depends on the CgLp's blocks too (their Tustin or ZOH
/// form), so it is taken in two passes: the first with `F` of the linear blocks
/// `linear` (the CgLp's own blocks continuous), the second with `F` of the first pass's
/// CgLp and `linear`; the KP and margins the target then has come from
/// [`design_for_target`] on the result (exact `F`, full grid).
///
/// # Errors
/// Those of [`target_shape`] and of the tuner (no feasible CgLp on the sampled loop).
pub fn tune_for_target(
    linear: &Chain,
    plant: &Chain,
    requirements: &Requirements,
    analysis: &Analysis,
    settings: &TuningSettings,
    options: ControllerOptions,
    progress: &dyn Progress,
) -> Result<TargetTuning> {
    let shape = linear.then(plant);
    let linear_system = ResetLoop::from_chains(1.0, linear, plant)?;
    let linear_design = design_for_target(&shape, &linear_system, requirements, analysis, options)?;
    let fc = linear_design.sweep.fc_hz;
    let cut = target_shape(&shape, &linear_system, analysis, options)?.analysis;
    let w = cut.grid().omega();
    let (w0, w1) = (w[0], w[w.len() - 1]);
    // The tuner's search grid (design::objective::Search): F is known where it looks.
    let grid = FrequencyGrid::log_hz(hz(w0), hz(w1), SEARCH_POINTS.min(w.len()))?
        .with_points(shape.resonance_omega(w0, w1));
    // F = e^{−jωτ}·G with τ = (d + ½)T, the computational delay's d samples and the
    // hold's half sample: G, nearly flat, is interpolated between the grid's points with
    // an error far below the delay's (about 0.01° at fc(κ̄) for F itself at 20 kHz).
    let t = 1.0 / options.fs_hz;
    let tau = (f64::from(u8::from(options.computational_delay)) + 0.5) * t;
    let sampling = |controller: &Chain| -> Result<Vec<Block>> {
        let system = ResetLoop::from_chains(1.0, controller, plant)?;
        let factor = Factor::new(&system, options)?;
        let values: Vec<Complex64> = grid
            .omega()
            .iter()
            .map(|&w| {
                factor
                    .ratios(&system, w)
                    .map(|(c, p)| c * p * Complex64::from_polar(1.0, w * tau))
            })
            .collect::<Result<_>>()?;
        Ok(vec![
            Block::Delay(TimeDelay::new("delay_s", tau)?),
            Block::Measured(Frf::new("sampling", &grid.f_hz(), &values)?),
        ])
    };
    let tune = |f: &[Block]| {
        tune_sampled(
            &shape,
            f,
            requirements,
            &cut,
            settings,
            (fc.nominal, fc.worst),
            progress,
        )
    };
    let first = tune(&sampling(linear)?)?;
    let tuned = tune(&sampling(&first.cglp.chain()?.then(linear))?)?;
    Ok(TargetTuning {
        tuned,
        first_pass: first.cglp,
    })
}
