//! The TOML configuration: schema, validation, and assembly into a [`Problem`].
//!
//! Unknown keys are errors (`deny_unknown_fields`), so are non-finite numbers (TOML has
//! `nan` and `inf` literals), zero or negative frequencies, reversed bounds, and unstable
//! or improper models. Every message names the field (`linear[1].f_hz`).

use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

pub use crate::block_spec::{
    reject_unstable, BlockSpec, EstimateWord, FitOrderName, FitOrderSpec, FrfDelay, FrfSetSpec,
    FrfSpec, GainSpec, LeadSpec, LowpassSpec, MassSpec, MeasuredInput, NotchSpec, Pi2Spec, PiSpec,
    PiezoSpec, PlantSpec, RootHz, SsSpec, TfSpec, ZpkSpec,
};
use resetshape::closed_loop::block::{Block, Chain};
use resetshape::design::cglp::Cglp;
use resetshape::design::objective::{PAPER_FF_MAX_HZ, PAPER_GAMMA_MIN, PAPER_NU};
use resetshape::design::proposition1::{self, Analysis, Requirements};
use resetshape::design::tuning::{Method, Objective, TuningSettings};
use resetshape::error::{finite, invalid, positive, short, Error, Result};
use resetshape::lti::frequency::{hz, rad_s};
use resetshape::lti::transfer_function::TransferFunction;

/// The built-in configuration of the paper's P-621 stage (printed by `resetshape example`).
pub const P621_TOML: &str = include_str!("../../../configs/p621.toml");

/// The same stage with the CgLp tuned instead of fixed (`resetshape example p621-tuned`).
pub const P621_TUNED_TOML: &str = include_str!("../../../configs/p621_tuned.toml");
/// The P-621 problem with the CgLp and a reset-trigger shaping filter tuned together
/// (`resetshape example p621-shaped`).
pub const P621_SHAPED_TOML: &str = include_str!("../../../configs/p621_shaped.toml");
/// The P-621 problem designed for its digital target, `[implementation]` at 20 kHz with
/// one sample of computational delay (`resetshape example p621-target`).
pub const P621_TARGET_TOML: &str = include_str!("../../../configs/p621_target.toml");
/// The same tuned against the describing function's measured accuracy and the step
/// overshoot instead of the reset count (`resetshape example p621-shaped-df`).
pub const P621_SHAPED_DF_TOML: &str = include_str!("../../../configs/p621_shaped_df.toml");
/// A plant of one's own as a rational transfer function: a voice-coil stage with a flexure
/// mode (`resetshape example tf`).
pub const VOICE_COIL_TF_TOML: &str = include_str!("../../../configs/voice_coil_tf.toml");
/// A measured-FRF plant, the repository's synthetic noisy P-621 data
/// (`resetshape example frf`; its `csv` path is relative to `configs/`).
pub const P621_FRF_TOML: &str = include_str!("../../../configs/p621_frf.toml");

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// A block of kind `piezo`, `tf`, `frf`, `mass`, `zpk` or `ss` ([`PlantSpec`]): the controller's kinds are
    /// refused here, and the error lists the plant kinds only.
    #[serde(deserialize_with = "crate::block_spec::plant_spec")]
    pub plant: BlockSpec,
    pub uncertainty: UncertaintySpec,
    pub requirements: RequirementsSpec,
    #[serde(default)]
    pub linear: Vec<BlockSpec>,
    #[serde(default)]
    pub analysis: AnalysisSpec,
    #[serde(default)]
    pub cglp: Option<CglpSpec>,
    /// The general reset controller ([`crate::reset_config::ResetSpec`]); not with `cglp`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reset: Option<crate::reset_config::ResetSpec>,
    #[serde(default)]
    pub simulation: Option<SimulationSpec>,
    /// The target the design is for ([`ImplementationSpec`]); absent: the continuous loop.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub implementation: Option<ImplementationSpec>,
}

pub use crate::defaults;

/// The `[simulation]` section (docs/method.md §7). Every field has a default ([`defaults`]):
/// 30 ms at a 1 µs output step, κ ∈ {1, 1.3, κ̄}, a unit step and a unit 100 Hz sine, the
/// exact simulator.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SimulationSpec {
    #[serde(default = "d_duration")]
    pub duration_s: f64,
    #[serde(default = "d_dt")]
    pub dt_s: f64,
    #[serde(default)]
    pub kappas: Option<Vec<f64>>,
    #[serde(default)]
    pub references: Option<Vec<ReferenceSpec>>,
    /// Sample rate of the digital controller; absent: the exact continuous simulator.
    #[serde(default)]
    pub fs_hz: Option<f64>,
    /// `tustin` (default) or `zoh`; also spelled `discretization`.
    #[serde(default, alias = "discretization")]
    pub discretisation: Option<String>,
    #[serde(default)]
    pub prewarp_hz: Option<f64>,
    /// One sample of computational delay; absent: [`defaults::COMPUTATIONAL_DELAY`]
    /// ([`SimulationSpec::computational_delay`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub computational_delay: Option<bool>,
    /// Clip the actuator to the E712 range −3 … 13.5 V; absent:
    /// [`defaults::SATURATION_E712`] ([`SimulationSpec::saturation_e712`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub saturation_e712: Option<bool>,
    /// A set of measured plants: the member simulated (1-based); absent: the member that
    /// binds the set's robust linear design.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub member: Option<usize>,
}

/// The `[implementation]` section: the target the design is for (issue 29 item 1). With it,
/// `design` also gives KP and the margins of the loop the target runs
/// ([`resetshape::export::sampled_loop::design_for_target`]), and `simulate` and `export`
/// run and write that design; its keys are the defaults of `[simulation]`'s sampled keys
/// (which may not repeat them) and of `export`'s flags.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ImplementationSpec {
    /// The target's sampling rate (Hz).
    pub fs_hz: f64,
    /// One sample of computational delay (the command is written at the next tick).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub computational_delay: Option<bool>,
    /// `tustin` (default) or `zoh`; also spelled `discretization`.
    #[serde(
        default,
        alias = "discretization",
        skip_serializing_if = "Option::is_none"
    )]
    pub discretisation: Option<String>,
    /// Tustin's pre-warping frequency (Hz); 0: plain Tustin, no pre-warping
    /// ([`NO_PREWARP_HZ`](resetshape::simulation::discrete::NO_PREWARP_HZ)); absent: the controller's most lightly damped pair
    /// ([`resetshape::simulation::prewarp::lightly_damped_hz`]), if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub prewarp_hz: Option<f64>,
    /// Clip the command to the E712 range −3 … 13.5 V.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub saturation_e712: Option<bool>,
}

impl ImplementationSpec {
    /// `simulation` with this section's keys filled in where it leaves them out.
    ///
    /// # Errors
    /// A key given in both sections (the target is stated once), named as
    /// `simulation.<key>`; a bad value of this section, named as `implementation.<key>`.
    pub fn fill(&self, simulation: &SimulationSpec) -> Result<SimulationSpec> {
        let both = |key: &str, given: bool| {
            if given {
                Err(invalid(
                    format!("simulation.{key}"),
                    format!(
                        "is also set in [implementation] (implementation.{key}), which states \
                         the target the design is for: give it once, there"
                    ),
                ))
            } else {
                Ok(())
            }
        };
        both("fs_hz", simulation.fs_hz.is_some())?;
        both(
            "discretisation",
            simulation.discretisation.is_some() && self.discretisation.is_some(),
        )?;
        both(
            "prewarp_hz",
            simulation.prewarp_hz.is_some() && self.prewarp_hz.is_some(),
        )?;
        both(
            "computational_delay",
            simulation.computational_delay.is_some() && self.computational_delay.is_some(),
        )?;
        both(
            "saturation_e712",
            simulation.saturation_e712.is_some() && self.saturation_e712.is_some(),
        )?;
        positive("implementation.fs_hz", self.fs_hz)?;
        if self.fs_hz > resetshape::limits::MAX_SAMPLING_RATE_HZ {
            return Err(invalid(
                "implementation.fs_hz",
                format!(
                    "must be at most {:e} Hz, got {}",
                    resetshape::limits::MAX_SAMPLING_RATE_HZ,
                    short(self.fs_hz)
                ),
            ));
        }
        if let Some(p) = self.prewarp_hz {
            resetshape::simulation::discrete::Discretisation::Tustin {
                prewarp_hz: Some(p),
            }
            .validate(self.fs_hz, "implementation.prewarp_hz")?;
        }
        if let Some(d) = &self.discretisation {
            use crate::choice::{Choice, DiscretisationKind};
            DiscretisationKind::parse("implementation.discretisation", d)?;
        }
        Ok(SimulationSpec {
            fs_hz: Some(self.fs_hz),
            discretisation: simulation
                .discretisation
                .clone()
                .or_else(|| self.discretisation.clone()),
            prewarp_hz: simulation.prewarp_hz.or(self.prewarp_hz),
            computational_delay: simulation.computational_delay.or(self.computational_delay),
            saturation_e712: simulation.saturation_e712.or(self.saturation_e712),
            ..simulation.clone()
        })
    }
}

fn d_duration() -> f64 {
    defaults::DURATION_S
}
fn d_dt() -> f64 {
    defaults::DT_S
}

impl Default for SimulationSpec {
    fn default() -> Self {
        Self {
            duration_s: d_duration(),
            dt_s: d_dt(),
            kappas: None,
            references: None,
            fs_hz: None,
            discretisation: None,
            prewarp_hz: None,
            computational_delay: None,
            saturation_e712: None,
            member: None,
        }
    }
}

/// A `[simulation] kappas` value outside the design's κ interval `[1, κ̄]`
/// ([`SimulationSpec::kappas_outside`]); the commands that simulate print it as a warning.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct KappaOutside {
    /// Its position in `kappas`.
    pub index: usize,
    pub kappa: f64,
    /// κ̄ of the design (`[uncertainty]`).
    pub kappa_max: f64,
}

/// One reference of `[simulation]`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ReferenceSpec {
    Step {
        amplitude: f64,
    },
    Sine {
        amplitude: f64,
        f_hz: f64,
    },
    /// A sum of sines: `components = [{amplitude, f_hz, phase_deg}, …]`.
    MultiSine {
        components: Vec<SineSpec>,
    },
    /// A CSV with columns `t_s,r` (relative to the config's folder).
    Csv {
        path: PathBuf,
    },
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SineSpec {
    pub amplitude: f64,
    pub f_hz: f64,
    #[serde(default)]
    pub phase_deg: f64,
}

impl SimulationSpec {
    /// Checks every field; `base_dir` resolves reference CSV paths.
    pub fn validate(&self, base_dir: &Path) -> Result<()> {
        positive("simulation.duration_s", self.duration_s)?;
        positive("simulation.dt_s", self.dt_s)?;
        if self.dt_s >= self.duration_s {
            return Err(invalid(
                "simulation.dt_s",
                format!("must be below duration_s = {}", self.duration_s),
            ));
        }
        use resetshape::limits::{
            MAX_CONTROLLER_STEPS, MAX_KAPPA, MAX_SAMPLES_PER_CASE, MAX_SAMPLING_RATE_HZ,
            MAX_SIMULATION_LIST,
        };
        if self.duration_s / self.dt_s > MAX_SAMPLES_PER_CASE {
            return Err(invalid(
                "simulation.dt_s",
                format!(
                    "duration_s / dt_s = {:.3e} output samples per case, more than the limit \
                     {MAX_SAMPLES_PER_CASE:e}; use a larger step or a shorter run",
                    self.duration_s / self.dt_s
                ),
            ));
        }
        if let Some(k) = &self.kappas {
            if k.is_empty() {
                return Err(invalid("simulation.kappas", "must list at least one κ"));
            }
            if k.len() > MAX_SIMULATION_LIST {
                return Err(invalid(
                    "simulation.kappas",
                    format!(
                        "lists {} values, more than the limit {MAX_SIMULATION_LIST}",
                        k.len()
                    ),
                ));
            }
            for (i, &x) in k.iter().enumerate() {
                let field = format!("simulation.kappas[{i}]");
                positive(&field, x)?;
                if x > MAX_KAPPA {
                    return Err(invalid(
                        field,
                        format!(
                            "must be at most {MAX_KAPPA} (a plant-gain factor), got {}",
                            resetshape::error::short(x)
                        ),
                    ));
                }
                if let Some(j) = k[..i].iter().position(|&y| y == x) {
                    return Err(invalid(
                        field,
                        format!(
                            "{} is listed twice (also kappas[{j}])",
                            resetshape::error::short(x)
                        ),
                    ));
                }
            }
        }
        if let Some(r) = &self.references {
            if r.len() > MAX_SIMULATION_LIST {
                return Err(invalid(
                    "simulation.references",
                    format!(
                        "lists {} references, more than the limit {MAX_SIMULATION_LIST}",
                        r.len()
                    ),
                ));
            }
        }
        if let Some(fs) = self.fs_hz {
            positive("simulation.fs_hz", fs)?;
            if fs > MAX_SAMPLING_RATE_HZ {
                return Err(invalid(
                    "simulation.fs_hz",
                    format!("must be at most {MAX_SAMPLING_RATE_HZ:e} Hz, got {fs}"),
                ));
            }
            if fs * self.duration_s > MAX_CONTROLLER_STEPS {
                return Err(invalid(
                    "simulation.fs_hz",
                    format!(
                        "fs_hz · duration_s = {:.3e} controller steps per case, more than the \
                         limit {MAX_CONTROLLER_STEPS:e}",
                        fs * self.duration_s
                    ),
                ));
            }
        }
        if let Some(p) = self.prewarp_hz {
            // The sampling rate is checked with the discretisation (it may come from a
            // flag); here the frequency alone.
            resetshape::simulation::discrete::Discretisation::Tustin {
                prewarp_hz: Some(p),
            }
            .validate(f64::INFINITY, "simulation.prewarp_hz")?;
        }
        self.discretisation()?;
        self.references_in(base_dir)?;
        Ok(())
    }

    /// `computational_delay`, or its default [`defaults::COMPUTATIONAL_DELAY`].
    pub fn computational_delay(&self) -> bool {
        self.computational_delay
            .unwrap_or(defaults::COMPUTATIONAL_DELAY)
    }

    /// `saturation_e712`, or its default [`defaults::SATURATION_E712`].
    pub fn saturation_e712(&self) -> bool {
        self.saturation_e712.unwrap_or(defaults::SATURATION_E712)
    }

    pub fn discretisation(&self) -> Result<resetshape::simulation::sampled::Discretisation> {
        use crate::choice::{Choice, DiscretisationKind};
        use resetshape::simulation::sampled::Discretisation;
        let kind = match self.discretisation.as_deref() {
            None => DiscretisationKind::Tustin,
            Some(o) => DiscretisationKind::parse("simulation.discretisation", o)?,
        };
        Ok(match kind {
            DiscretisationKind::Tustin => Discretisation::Tustin {
                prewarp_hz: self.prewarp_hz,
            },
            DiscretisationKind::Zoh => Discretisation::Zoh,
        })
    }

    /// The κ values to simulate: `kappas`, or [`defaults::kappas`] of the problem's κ̄.
    pub fn kappas(&self, problem: &Problem) -> Vec<f64> {
        let kappa_max = problem.requirements.kappa_max();
        self.kappas
            .clone()
            .unwrap_or_else(|| defaults::kappas(kappa_max))
    }

    /// The listed κ values outside the design's interval `[1, kappa_max]`: simulated, but
    /// the design promises nothing there (`simulation.kappas[i]` and the value).
    pub fn kappas_outside(&self, kappa_max: f64) -> Vec<KappaOutside> {
        self.kappas
            .iter()
            .flatten()
            .enumerate()
            .filter(|(_, &k)| !(1.0..=kappa_max).contains(&k))
            .map(|(index, &kappa)| KappaOutside {
                index,
                kappa,
                kappa_max,
            })
            .collect()
    }

    pub fn references(
        &self,
        problem: &Problem,
    ) -> Result<Vec<resetshape::simulation::reference::Reference>> {
        self.references_in(&problem.base_dir)
    }

    fn references_in(
        &self,
        base_dir: &Path,
    ) -> Result<Vec<resetshape::simulation::reference::Reference>> {
        use resetshape::simulation::reference::Reference;
        let specs = self.references.clone().unwrap_or_else(|| {
            vec![
                ReferenceSpec::Step {
                    amplitude: defaults::REFERENCE_AMPLITUDE,
                },
                ReferenceSpec::Sine {
                    amplitude: defaults::REFERENCE_AMPLITUDE,
                    f_hz: defaults::SINE_F_HZ,
                },
            ]
        });
        // Overshoot, IAE relative to the step and the describing-function checks are
        // relative to the amplitude: a zero one has no results.
        use resetshape::limits::nonzero_amplitude;
        let amp = |i: usize| format!("simulation.references[{i}].amplitude");
        specs
            .iter()
            .enumerate()
            .map(|(i, s)| {
                let r = match s {
                    ReferenceSpec::Step { amplitude } => Reference::Step {
                        amplitude: nonzero_amplitude(&amp(i), *amplitude)?,
                    },
                    ReferenceSpec::Sine { amplitude, f_hz } => Reference::Sine {
                        amplitude: nonzero_amplitude(&amp(i), *amplitude)?,
                        f_hz: *f_hz,
                    },
                    ReferenceSpec::MultiSine { components } => Reference::MultiSine {
                        components: components
                            .iter()
                            .map(|c| resetshape::simulation::reference::SineComponent {
                                amplitude: c.amplitude,
                                f_hz: c.f_hz,
                                phase_deg: c.phase_deg,
                            })
                            .collect(),
                    },
                    ReferenceSpec::Csv { path } => {
                        let path = base_dir.join(path);
                        let key = format!("simulation.references[{i}].path");
                        resetshape::simulation::Reference::table_from_csv_str(
                            &crate::files::read_keyed(&path, &key)?,
                            &path.display().to_string(),
                        )?
                    }
                };
                r.validate()
                    .map_err(|e| e.within(&format!("simulation.references[{i}]")))?;
                // A sine above the Nyquist frequency of the output step is not resolved
                // (and would need one located reset per half period: unbounded work).
                let nyquist = 0.5 / self.dt_s;
                let top = r.highest_frequency_hz();
                if top > nyquist {
                    return Err(invalid(
                        format!("simulation.references[{i}].f_hz"),
                        format!(
                            "{top} Hz is above the Nyquist frequency 1/(2·dt_s) = {nyquist} Hz \
                             of the output step dt_s = {}",
                            self.dt_s
                        ),
                    ));
                }
                Ok(r)
            })
            .collect()
    }
}

#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum CglpMode {
    /// Parameters given (`fr_hz`, `ff_hz`, `gamma`, optional `alpha`, `kp`).
    #[default]
    Fixed,
    /// Tuned by eq. (18) or the exact method (`gamma_min`, `nu`, `ff_max_hz`, `method`).
    Optimize,
}

/// The `[cglp]` section.
#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CglpSpec {
    #[serde(default)]
    pub mode: CglpMode,
    pub fr_hz: Option<f64>,
    pub ff_hz: Option<f64>,
    pub gamma: Option<f64>,
    pub alpha: Option<f64>,
    pub kp: Option<f64>,
    pub gamma_min: Option<f64>,
    pub nu: Option<f64>,
    pub ff_max_hz: Option<f64>,
    pub ff_min_hz: Option<f64>,
    pub method: Option<Method>,
    pub objective: Option<Objective>,
    /// Optimize mode: `|𝓛3|/|𝓛1| ≤ this` (dB) below `nonlinearity_below_hz`.
    pub max_h3_to_h1_db: Option<f64>,
    /// Default: the candidate's own fc(κ̄).
    pub nonlinearity_below_hz: Option<f64>,
    /// Optional shaping filter in the reset-trigger path,
    /// `C_s = (s/ωz + 1)/(s/ωp + 1)` (Hz; both or neither; fixed mode only): the FORE
    /// resets when `C_s·v` crosses zero (see [`resetshape::reset::shaped`]).
    pub shaping_f_zero_hz: Option<f64>,
    /// The pole of the shaping filter (Hz), see `shaping_f_zero_hz`.
    pub shaping_f_pole_hz: Option<f64>,
    /// Optimize mode: `shaping = "lead"` tunes a lead `C_s` in the reset trigger with the
    /// CgLp (docs/method.md §6, [`resetshape::design::shaped_tuning`]).
    pub shaping: Option<ShapingKind>,
    /// Range of the lead's zero (Hz); default 100 Hz … `ff_max_hz`.
    pub shaping_f_min_hz: Option<f64>,
    pub shaping_f_max_hz: Option<f64>,
    /// Largest pole/zero ratio of the lead (default 10, at most 100).
    pub shaping_ratio_max: Option<f64>,
    /// Two resets per period are required for sines from this frequency (Hz) up to
    /// fc(1); default: the lower end of the analysis range, or not required when
    /// `df_error_max_pct` is given.
    pub resets_f_min_hz: Option<f64>,
    /// Optimize mode (exact method): the largest allowed describing-function prediction
    /// error (%) over the band from the analysis range's lower end to fc(κ̄), at κ = 1 and
    /// κ̄ ([`resetshape::design::accuracy`]); default: no bound.
    pub df_error_max_pct: Option<f64>,
    /// Optimize mode (exact method): the largest allowed exact step overshoot (%) at every
    /// κ of [`resetshape::design::accuracy::OVERSHOOT_KAPPA_POINTS`] over `[1, κ̄]`;
    /// default: no bound.
    pub overshoot_max_pct: Option<f64>,
}

/// The shaping filter the tuner may add to the reset trigger.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ShapingKind {
    /// `C_s = (s/ωz + 1)/(s/ωp + 1)` with `fp ≥ fz`.
    Lead,
}

/// What the `[cglp]` section asks for, validated.
#[derive(Debug, Clone, PartialEq)]
pub enum CglpRequest {
    Fixed { cglp: Cglp, kp: Option<f64> },
    Optimize(TuningSettings),
}

impl CglpSpec {
    /// The reset-trigger shaping filter `C_s = (s/ωz + 1)/(s/ωp + 1)` from
    /// `shaping_f_zero_hz` and `shaping_f_pole_hz` (Hz, both finite and > 0, given
    /// together), `None` when neither is given. A lead when the zero is below the pole, a
    /// lag otherwise (Karbasizadeh & HosseinNia's shaping filter for reset control).
    /// Errors name the field (`cglp.shaping_f_zero_hz` / `cglp.shaping_f_pole_hz`).
    pub fn shaping_filter(&self) -> Result<Option<TransferFunction>> {
        match (self.shaping_f_zero_hz, self.shaping_f_pole_hz) {
            (None, None) => Ok(None),
            (Some(_), None) => Err(invalid(
                "cglp.shaping_f_pole_hz",
                "is required with shaping_f_zero_hz (the filter needs both)",
            )),
            (None, Some(_)) => Err(invalid(
                "cglp.shaping_f_zero_hz",
                "is required with shaping_f_pole_hz (the filter needs both)",
            )),
            (Some(fz), Some(fp)) => {
                let wz = rad_s(resetshape::limits::frequency_hz(
                    "cglp.shaping_f_zero_hz",
                    fz,
                )?);
                let wp = rad_s(resetshape::limits::frequency_hz(
                    "cglp.shaping_f_pole_hz",
                    fp,
                )?);
                TransferFunction::new("C_s", &[1.0 / wz, 1.0], &[1.0 / wp, 1.0])
                    .map(Some)
                    .map_err(|e| e.within("cglp"))
            }
        }
    }

    /// The shaping search of `shaping = "lead"` with its defaults (`ff_max_hz` of the
    /// tuning, the analysis range's lower end); `None` without `shaping`. The range keys
    /// without `shaping` are an error naming them.
    fn shaping_search(
        &self,
        ff_max_hz: f64,
        analysis_f_min_hz: f64,
    ) -> Result<Option<resetshape::design::objective::ShapingSearch>> {
        // With a bound on the measured prediction error, the reset count (the premise) is
        // required only when asked for.
        let resets_default = self.df_error_max_pct.is_none().then_some(analysis_f_min_hz);
        if self.shaping.is_none() {
            for (n, g) in [
                ("shaping_f_min_hz", self.shaping_f_min_hz.is_some()),
                ("shaping_f_max_hz", self.shaping_f_max_hz.is_some()),
                ("shaping_ratio_max", self.shaping_ratio_max.is_some()),
                ("resets_f_min_hz", self.resets_f_min_hz.is_some()),
            ] {
                if g {
                    return Err(invalid(
                        format!("cglp.{n}"),
                        "needs shaping = \"lead\" (the filter it configures)",
                    ));
                }
            }
            return Ok(None);
        }
        resetshape::design::objective::ShapingSearch::new(
            self.shaping_f_min_hz.unwrap_or(defaults::SHAPING_F_MIN_HZ),
            self.shaping_f_max_hz.unwrap_or(ff_max_hz),
            self.shaping_ratio_max
                .unwrap_or(defaults::SHAPING_RATIO_MAX),
            self.resets_f_min_hz.or(resets_default),
        )
        .map(Some)
        .map_err(|e| e.key_within("cglp"))
    }

    /// [`Self::request_with`] with the default analysis range's lower end.
    pub fn request(&self) -> Result<CglpRequest> {
        self.request_with(proposition1::DEFAULT_F_MIN_HZ)
    }

    /// The validated request; `analysis_f_min_hz` (the analysis range's lower end) is the
    /// default start of the two-resets range of a shaped tuning.
    pub fn request_with(&self, analysis_f_min_hz: f64) -> Result<CglpRequest> {
        let only = |name: &str, given: bool, mode: &str| -> Result<()> {
            if given {
                Err(invalid(
                    format!("cglp.{name}"),
                    format!("is not used with mode = \"{mode}\""),
                ))
            } else {
                Ok(())
            }
        };
        match self.mode {
            CglpMode::Fixed => {
                for (n, g) in [
                    ("gamma_min", self.gamma_min.is_some()),
                    ("nu", self.nu.is_some()),
                    ("ff_max_hz", self.ff_max_hz.is_some()),
                    ("ff_min_hz", self.ff_min_hz.is_some()),
                    ("method", self.method.is_some()),
                    ("objective", self.objective.is_some()),
                    ("max_h3_to_h1_db", self.max_h3_to_h1_db.is_some()),
                    (
                        "nonlinearity_below_hz",
                        self.nonlinearity_below_hz.is_some(),
                    ),
                    ("shaping", self.shaping.is_some()),
                    ("shaping_f_min_hz", self.shaping_f_min_hz.is_some()),
                    ("shaping_f_max_hz", self.shaping_f_max_hz.is_some()),
                    ("shaping_ratio_max", self.shaping_ratio_max.is_some()),
                    ("resets_f_min_hz", self.resets_f_min_hz.is_some()),
                    ("df_error_max_pct", self.df_error_max_pct.is_some()),
                    ("overshoot_max_pct", self.overshoot_max_pct.is_some()),
                ] {
                    only(n, g, "fixed")?;
                }
                let need = |name: &str, v: Option<f64>| {
                    v.ok_or_else(|| {
                        invalid(format!("cglp.{name}"), "is required with mode = \"fixed\"")
                    })
                };
                let cglp = Cglp::new(
                    need("fr_hz", self.fr_hz)?,
                    need("ff_hz", self.ff_hz)?,
                    need("gamma", self.gamma)?,
                    self.alpha,
                )
                .map_err(|e| e.within("cglp"))?;
                // The CgLp is FORE + lead: the lead's zero α·fr must lie below its pole ff,
                // otherwise it is a lag and the phase the CgLp exists for is lost.
                // The key blamed is `alpha` when the user gave it, else `ff_hz`.
                if cglp.ff_hz() <= cglp.alpha() * cglp.fr_hz() {
                    let zero = format!(
                        "the lead's zero α·fr_hz = {:.4} · {} = {} Hz",
                        cglp.alpha(),
                        short(cglp.fr_hz()),
                        short(cglp.alpha() * cglp.fr_hz()),
                    );
                    return Err(match self.alpha {
                        Some(a) => invalid(
                            "cglp.alpha",
                            format!(
                                "puts {zero} at or above ff_hz = {} Hz (the CgLp's lead would \
                                 be a lag), got {}",
                                short(cglp.ff_hz()),
                                short(a)
                            ),
                        ),
                        None => invalid(
                            "cglp.ff_hz",
                            format!(
                                "must exceed {zero} (the CgLp's lead would be a lag), got {}",
                                short(cglp.ff_hz())
                            ),
                        ),
                    });
                }
                if let Some(k) = self.kp {
                    resetshape::limits::gain("cglp.kp", k)?;
                }
                // Validated with field names, then carried by the CgLp's reset block.
                let cglp = match (
                    self.shaping_filter()?,
                    self.shaping_f_zero_hz,
                    self.shaping_f_pole_hz,
                ) {
                    (Some(_), Some(fz), Some(fp)) => {
                        cglp.with_shaping(fz, fp).map_err(|e| e.within("cglp"))?
                    }
                    _ => cglp,
                };
                Ok(CglpRequest::Fixed { cglp, kp: self.kp })
            }
            CglpMode::Optimize => {
                for (n, g) in [
                    ("fr_hz", self.fr_hz.is_some()),
                    ("ff_hz", self.ff_hz.is_some()),
                    ("gamma", self.gamma.is_some()),
                    ("alpha", self.alpha.is_some()),
                    ("kp", self.kp.is_some()),
                    ("shaping_f_zero_hz", self.shaping_f_zero_hz.is_some()),
                    ("shaping_f_pole_hz", self.shaping_f_pole_hz.is_some()),
                ] {
                    only(n, g, "optimize")?;
                }
                let mut t = TuningSettings::new(
                    self.gamma_min.unwrap_or(PAPER_GAMMA_MIN),
                    self.nu.unwrap_or(PAPER_NU),
                    self.ff_max_hz.unwrap_or(PAPER_FF_MAX_HZ),
                    self.ff_min_hz,
                    self.method.unwrap_or(Method::Exact),
                    self.objective.unwrap_or(Objective::FcNominal),
                )
                .map_err(|e| e.key_within("cglp"))?;
                match (self.max_h3_to_h1_db, self.nonlinearity_below_hz) {
                    (Some(db), below) => {
                        t = t
                            .with_nonlinearity_limit(db, below)
                            .map_err(|e| e.key_within("cglp"))?
                    }
                    (None, Some(_)) => {
                        return Err(invalid(
                            "cglp.nonlinearity_below_hz",
                            "needs max_h3_to_h1_db (the limit it applies to)",
                        ))
                    }
                    (None, None) => {}
                }
                let shaping = self.shaping_search(t.ff_max_hz(), analysis_f_min_hz)?;
                let t = t.with_shaping(shaping).map_err(|e| e.key_within("cglp"))?;
                let bounds = resetshape::design::accuracy::AccuracyBounds::new(
                    self.df_error_max_pct,
                    self.overshoot_max_pct,
                )
                .map_err(|e| e.key_within("cglp"))?;
                let t = t.with_accuracy(bounds).map_err(|e| e.key_within("cglp"))?;
                Ok(CglpRequest::Optimize(t))
            }
        }
    }
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct UncertaintySpec {
    /// κ̄ given directly …
    #[serde(default)]
    pub kappa_max: Option<f64>,
    /// … or `from = "hysteresis"`: κ̄ read off measured loops (docs/method.md §8).
    #[serde(default)]
    pub from: Option<UncertaintySource>,
    /// Loops CSV (`t_s,u_v,y_um`, optional `range` column), relative to the config.
    #[serde(default)]
    pub loops_csv: Option<PathBuf>,
    /// Travel ranges (peak-to-peak input, V) over which κ is taken.
    #[serde(default)]
    pub ranges_v: Option<Vec<f64>>,
    #[serde(default)]
    pub offset_v: Option<f64>,
    /// With the inverse-model compensator in front (default true).
    #[serde(default)]
    pub compensated: Option<bool>,
    /// `pi` (default) or `bouc_wen`.
    #[serde(default)]
    pub model: Option<resetshape::hysteresis::ModelKind>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum UncertaintySource {
    Hysteresis,
}

impl UncertaintySpec {
    /// κ̄, and the hysteresis analysis it came from when `from = "hysteresis"`.
    pub fn resolve(
        &self,
        base_dir: &Path,
    ) -> Result<(f64, Option<resetshape::hysteresis::KappaFromHysteresis>)> {
        let field = |n: &str| format!("uncertainty.{n}");
        match (self.kappa_max, self.from) {
            (Some(_), Some(_)) => Err(invalid(
                field("from"),
                "give either kappa_max or from = \"hysteresis\", not both",
            )),
            (None, None) => Err(invalid(
                field("kappa_max"),
                "is required (or from = \"hysteresis\" with loops_csv and ranges_v)",
            )),
            (Some(k), None) => {
                for (n, g) in [
                    ("loops_csv", self.loops_csv.is_some()),
                    ("ranges_v", self.ranges_v.is_some()),
                    ("offset_v", self.offset_v.is_some()),
                    ("compensated", self.compensated.is_some()),
                    ("model", self.model.is_some()),
                ] {
                    if g {
                        return Err(invalid(field(n), "is only used with from = \"hysteresis\""));
                    }
                }
                Ok((k, None))
            }
            (None, Some(UncertaintySource::Hysteresis)) => {
                let csv = self.loops_csv.as_ref().ok_or_else(|| {
                    invalid(field("loops_csv"), "is required with from = \"hysteresis\"")
                })?;
                let ranges = self.ranges_v.as_ref().ok_or_else(|| {
                    invalid(field("ranges_v"), "is required with from = \"hysteresis\"")
                })?;
                let offset = self.offset_v.unwrap_or(defaults::OFFSET_V);
                finite(&field("offset_v"), offset)?;
                let path = base_dir.join(csv);
                let loops = resetshape::hysteresis::parse_loops(
                    &crate::files::read_keyed(&path, &field("loops_csv"))?,
                    &path.display().to_string(),
                )?;
                let h = resetshape::hysteresis::kappa_from_loops(
                    &loops,
                    ranges,
                    offset,
                    self.compensated.unwrap_or(defaults::COMPENSATED),
                    self.model.unwrap_or(resetshape::hysteresis::ModelKind::Pi),
                )
                .map_err(|e| e.within("uncertainty"))?;
                Ok((h.kappa_max, Some(h)))
            }
        }
    }
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RequirementsSpec {
    pub pm_min_deg: f64,
    pub pm_max_deg: f64,
}

/// Numerical settings; every field has a default. Without `f_min_hz` / `f_max_hz` the
/// grid spans 1 Hz–100 kHz, or, when the loop has measured FRF blocks, exactly the range
/// their data share.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct AnalysisSpec {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub f_min_hz: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub f_max_hz: Option<f64>,
    #[serde(default = "d_points")]
    pub points: usize,
    #[serde(default = "d_kpoints")]
    pub kappa_points: usize,
}

fn d_points() -> usize {
    proposition1::DEFAULT_POINTS
}
fn d_kpoints() -> usize {
    proposition1::DEFAULT_KAPPA_POINTS
}

impl Default for AnalysisSpec {
    fn default() -> Self {
        Self {
            f_min_hz: None,
            f_max_hz: None,
            points: d_points(),
            kappa_points: d_kpoints(),
        }
    }
}

/// A validated design problem.
#[derive(Debug, Clone)]
pub struct Problem {
    pub plant: Chain,
    /// How many leading blocks of `plant` act *before* the actuator's hysteresis: 1 for
    /// the piezo plant (the amplifier `Pe` drives the stack, whose hysteresis precedes the
    /// mechanics `Pm`), 0 for every other plant kind (the hysteresis acts at the plant
    /// input). Used by the hysteretic-stage simulations.
    pub amplifier_blocks: usize,
    pub linear: Chain,
    pub requirements: Requirements,
    pub analysis: Analysis,
    pub cglp: Option<CglpRequest>,
    /// The `[reset]` section, validated ([`crate::reset_config::ResetRequest`]).
    pub reset: Option<crate::reset_config::ResetRequest>,
    /// The `[simulation]` section (defaults when absent).
    pub simulation: SimulationSpec,
    /// Folder that relative paths of the config refer to.
    pub base_dir: PathBuf,
    /// The hysteresis analysis behind κ̄ (`[uncertainty] from = "hysteresis"`).
    pub hysteresis: Option<resetshape::hysteresis::KappaFromHysteresis>,
    /// The reset-trigger shaping filter `C_s` of `[cglp] shaping_f_zero_hz /
    /// shaping_f_pole_hz` ([`CglpSpec::shaping_filter`]); `None` without one. Used by
    /// [`resetshape::closed_loop::pseudo_sensitivity::closed_loop_shaped`] and
    /// [`resetshape::closed_loop::reset_loop::ResetLoop::with_trigger`] (realised); the design pipeline
    /// does not use it yet.
    pub cglp_shaping: Option<TransferFunction>,
    /// Without `[[linear]]` blocks: the starting controller proposed for the plant, which
    /// `linear` then holds ([`crate::design::propose_linear`]).
    pub proposal: Option<resetshape::design::proposal::Proposal>,
    /// `[implementation]` is given: `simulation`'s sampled keys hold the target, and the
    /// sampled controllers (`design`'s `implementation`, `simulate`, `export`) are designed
    /// for the loop they run at.
    pub for_target: bool,
    /// What was read from each measured FRF (`kind = "frf"` blocks, the members of a
    /// set), in block order.
    pub measured: Vec<MeasuredInput>,
    /// `kind = "frf_set"`: every member as a plant `(name, chain)`; `plant` is the first.
    /// Empty for any other plant.
    pub plant_set: Vec<(String, Chain)>,
}

impl Problem {
    /// `L̂ = C·P`: the loop shape without `KP` and `κ`.
    pub fn linear_shape(&self) -> Chain {
        self.linear.then(&self.plant)
    }
}

impl Config {
    /// Parses TOML text; `origin` names the source in messages.
    pub fn from_toml(text: &str, origin: &str) -> Result<Self> {
        if text.trim().is_empty() {
            return Err(Error::Config {
                path: origin.to_string(),
                message: "the file is empty".into(),
            });
        }
        let cfg: Self = toml::from_str(text).map_err(|e| Error::Config {
            path: origin.to_string(),
            message: tagged_table_error(text).unwrap_or_else(|| {
                let m = e.to_string().trim_end().to_string();
                // The key whose value the parser's span points into, named like every
                // other error (`cglp.objective`: …), before the parser's own text.
                match e.span().and_then(|s| key_at(text, s.start)) {
                    Some(key) => format!("`{key}`: {m}"),
                    None => m,
                }
            }),
        })?;
        // serde fills a struct from a list as well as from a table (its fields in order):
        // `simulation = [1.0]` would set the first key of [simulation]. What the user
        // wrote as a list where the configuration holds a table is refused, found by
        // comparing the text with the configuration it gave.
        let written: toml::Value = toml::from_str(text).map_err(|e| Error::Config {
            path: origin.to_string(),
            message: e.to_string(),
        })?;
        if let Ok(read) = toml::Value::try_from(&cfg) {
            let mut at = resetshape::error::FieldPath::parse("");
            if let Some(path) = list_for_table(&written, &read, &mut at) {
                let line = line_of(text, &path).map_or(String::new(), |l| format!(" (line {l})"));
                return Err(Error::Config {
                    path: origin.to_string(),
                    message: format!(
                        "`{}`{line}: must be a table (`[{0}]`, or `{{ key = value, … }}` inline), \
                         got a list of values",
                        path.key()
                    ),
                });
            }
        }
        Ok(cfg)
    }

    pub fn from_file(path: &Path) -> Result<Self> {
        let text = crate::files::read_text(path)?;
        Self::from_toml(&text, &path.display().to_string())
    }

    /// [`Config::problem`] with a refused key's line in `text` (the TOML this
    /// configuration was read from, named `origin`) attached to the error
    /// (`simulation.fs_hz` (c.toml line 31)).
    ///
    /// # Errors
    /// As [`Config::problem`].
    pub fn problem_located(&self, base_dir: &Path, text: &str, origin: &str) -> Result<Problem> {
        self.problem(base_dir).map_err(|e| located(e, text, origin))
    }

    /// The files this configuration reads (FRF data, reference tables, hysteresis loops),
    /// relative paths resolved against `base_dir`: outputs may not replace them.
    pub fn input_files(&self, base_dir: &Path) -> Vec<PathBuf> {
        let mut v = Vec::new();
        for b in std::iter::once(&self.plant).chain(&self.linear) {
            if let BlockSpec::FrfSet(f) = b {
                v.extend(f.paths.iter().map(|p| base_dir.join(p)));
            }
            if let BlockSpec::Frf(f) = b {
                v.push(base_dir.join(&f.path));
            }
        }
        if let Some(p) = &self.uncertainty.loops_csv {
            v.push(base_dir.join(p));
        }
        for r in self
            .simulation
            .iter()
            .flat_map(|s| s.references.iter().flatten())
        {
            if let ReferenceSpec::Csv { path } = r {
                v.push(base_dir.join(path));
            }
        }
        v
    }

    /// The block spec a key names (`plant`, `linear[i]`).
    fn block_spec(&self, key: &str) -> Option<&BlockSpec> {
        if key == "plant" {
            return Some(&self.plant);
        }
        let i: usize = key
            .strip_prefix("linear[")?
            .strip_suffix(']')?
            .parse()
            .ok()?;
        self.linear.get(i)
    }

    pub fn p621() -> Self {
        Self::from_toml(P621_TOML, "built-in p621").expect("the built-in config parses")
    }

    /// Validates every value and builds the problem. `base_dir` resolves relative paths.
    pub fn problem(&self, base_dir: &Path) -> Result<Problem> {
        let plant = Chain::new(self.plant.blocks(base_dir).map_err(|e| e.within("plant"))?);
        for b in &plant.blocks {
            if let Block::Rational { tf, .. } = b {
                reject_unstable(tf, "plant")?;
                // An undamped plant mode is marginally stable: no phase margin makes the
                // loop robustly stable, so the design is refused rather than reported.
                let marginal = tf.marginal_poles();
                if !marginal.is_empty() {
                    return Err(Error::Model {
                        block: "plant".into(),
                        reason: format!(
                            "marginally stable: undamped pole(s) on the imaginary axis at {:?} \
                             rad/s; the design method needs a damped (stable) plant",
                            marginal
                                .iter()
                                .map(|p| format!("{:.4}{:+.4}j", p.re, p.im))
                                .collect::<Vec<_>>()
                        ),
                    });
                }
            }
        }
        let mut linear = Vec::new();
        // The key of each block (`plant`, `linear[i]`), for the errors found later.
        let mut keys: Vec<String> = vec!["plant".into(); plant.blocks.len()];
        for (i, spec) in self.linear.iter().enumerate() {
            let at = format!("linear[{i}]");
            let blocks = spec.blocks(base_dir).map_err(|e| e.within(&at))?;
            for b in &blocks {
                if let Block::Rational { tf, .. } = b {
                    reject_unstable(tf, &at)?;
                }
                keys.push(at.clone());
            }
            linear.extend(blocks);
        }
        // The realised loop's order bounds the eigenvalue, matrix-exponential and LMI
        // work (their cost grows with its square to cube).
        let order = |blocks: &[Block]| -> usize {
            blocks
                .iter()
                .map(|b| match b {
                    Block::Rational { tf, .. } => tf.den().len() - 1,
                    _ => 0,
                })
                .sum()
        };
        if self.cglp.is_some() && self.reset.is_some() {
            return Err(invalid(
                "reset",
                "cannot be used together with [cglp] (the [cglp] section is the shorthand \
                 of one [reset] loop, the paper's CgLp): keep one of them",
            ));
        }
        let reset = self
            .reset
            .as_ref()
            .map(|r| r.request(base_dir))
            .transpose()?;
        let reset_order = reset
            .as_ref()
            .map_or(CGLP_ORDER, crate::reset_config::ResetSpec::order);
        let total = order(&plant.blocks) + order(&linear) + reset_order;
        if total > resetshape::limits::MAX_LOOP_ORDER {
            return Err(invalid(
                "linear",
                format!(
                    "the loop has order {total} (plant {}, [[linear]] blocks {}, reset part {reset_order}), \
                     more than the limit {}",
                    order(&plant.blocks),
                    order(&linear),
                    resetshape::limits::MAX_LOOP_ORDER
                ),
            ));
        }
        resetshape::limits::count(
            "linear",
            self.linear.len(),
            0,
            resetshape::limits::MAX_LINEAR_BLOCKS,
        )?;
        let (kappa_max, hysteresis) = self.uncertainty.resolve(base_dir)?;
        // κ̄ is a key of [uncertainty], the phase band of [requirements].
        let requirements = Requirements::new(
            kappa_max,
            self.requirements.pm_min_deg,
            self.requirements.pm_max_deg,
        )
        .map_err(|e| match e.field().map(|f| f.is("kappa_max")) {
            Some(true) => e.key_within("uncertainty"),
            _ => e.key_within("requirements"),
        })?;
        // The import summaries (the files are read again: a few milliseconds each).
        let mut imports = Vec::new();
        let keyed = std::iter::once(("plant".to_string(), &self.plant)).chain(
            self.linear
                .iter()
                .enumerate()
                .map(|(i, s)| (format!("linear[{i}]"), s)),
        );
        let mut plant_set = Vec::new();
        for (key, spec) in keyed {
            match spec {
                BlockSpec::Frf(f) => {
                    imports.push(
                        f.import(base_dir, &key)
                            .map_err(|e| e.within(&key))?
                            .measured,
                    );
                }
                BlockSpec::FrfSet(f) if key == "plant" => {
                    let (members, read) = f.import(base_dir).map_err(|e| e.within(&key))?;
                    imports.extend(read);
                    plant_set = members
                        .into_iter()
                        .map(|m| {
                            let name = m.name.clone();
                            let chain = f.member_chain(m).map_err(|e| e.within(&key))?;
                            Ok((name, chain))
                        })
                        .collect::<Result<Vec<_>>>()?;
                }
                BlockSpec::FrfSet(_) => {
                    return Err(invalid(
                        key.as_str(),
                        "kind = \"frf_set\" is a plant, not a controller block",
                    ));
                }
                _ => {}
            }
        }
        let a = &self.analysis;
        // Measured blocks are not extrapolated: by default the grid is the range their data
        // share (the intersection), else the defaults of Proposition 1.
        let measured: Vec<(f64, f64)> = plant
            .blocks
            .iter()
            .chain(&linear)
            .filter_map(|b| match b {
                Block::Measured(frf) => Some(frf.omega_range()),
                _ => None,
            })
            // Every member of a set.
            .chain(plant_set.iter().map(|(_, c)| c.omega_range()))
            .collect();
        let (f_lo, f_hi) = if measured.is_empty() {
            (
                proposition1::DEFAULT_F_MIN_HZ,
                proposition1::DEFAULT_F_MAX_HZ,
            )
        } else {
            measured
                .iter()
                .fold((0.0, f64::INFINITY), |(lo, hi), &(w_lo, w_hi)| {
                    (f64::max(lo, hz(w_lo)), f64::min(hi, hz(w_hi)))
                })
        };
        let analysis = Analysis::new(
            a.f_min_hz.unwrap_or(f_lo),
            a.f_max_hz.unwrap_or(f_hi),
            a.points,
            a.kappa_points,
        )
        .map_err(|e| e.key_within("analysis"))?;
        // Every rational block is finite and non-zero on the analysis grid: coefficients
        // that over- or underflow there are the user's `num`/`den`, not a numerics failure.
        for (b, key) in plant.blocks.iter().chain(&linear).zip(&keys) {
            if let Block::Rational { tf, .. } = b {
                if let Some(&w) = analysis.grid().omega().iter().find(|&&w| {
                    let r = tf.response(w);
                    // |r| > 0 without the hypot: this runs on every point of the grid.
                    !(r.re.is_finite() && r.im.is_finite() && (r.re != 0.0 || r.im != 0.0))
                }) {
                    let field = match self.block_spec(key) {
                        Some(BlockSpec::Tf(_)) => format!("{key}.num"),
                        _ => key.clone(),
                    };
                    return Err(invalid(
                        field,
                        format!(
                            "the block `{}` evaluates to {} {} {}j at {} Hz of the analysis \
                             grid (its coefficients over- or underflow there): scale them, \
                             e.g. write the frequencies in krad/s",
                            b.name(),
                            short(tf.response(w).re),
                            if tf.response(w).im < 0.0 { '-' } else { '+' },
                            short(tf.response(w).im.abs()),
                            short(hz(w))
                        ),
                    ));
                }
            }
        }
        let proposal =
            crate::design::propose_linear(&self.linear, &plant, &requirements, &analysis)?;
        if let Some(p) = &proposal {
            linear = p.chain()?.blocks;
        }
        let f_lo_analysis = hz(analysis.grid().omega()[0]);
        let cglp = self
            .cglp
            .as_ref()
            .map(|c| c.request_with(f_lo_analysis))
            .transpose()?;
        let cglp_shaping = match &self.cglp {
            Some(c) => c.shaping_filter()?,
            None => None,
        };
        let mut simulation = self.simulation.clone().unwrap_or_default();
        if let Some(i) = &self.implementation {
            simulation = i.fill(&simulation)?;
        }
        simulation
            .validate(base_dir)
            .map_err(|e| implementation_key(e, self.implementation.as_ref()))?;
        let amplifier_blocks = usize::from(matches!(self.plant, BlockSpec::Piezo(_)));
        Ok(Problem {
            plant,
            amplifier_blocks,
            linear: Chain::new(linear),
            requirements,
            analysis,
            cglp,
            reset,
            simulation,
            base_dir: base_dir.to_path_buf(),
            hysteresis,
            cglp_shaping,
            proposal,
            for_target: self.implementation.is_some(),
            measured: imports,
            plant_set,
        })
    }
}

/// An error of the filled-in `[simulation]` section on a key that came from
/// `[implementation]`, renamed to that section's key.
fn implementation_key(e: Error, implementation: Option<&ImplementationSpec>) -> Error {
    let Some(i) = implementation else {
        return e;
    };
    match e {
        Error::InvalidParameter { field, reason } => {
            let from = [
                ("simulation.fs_hz", true),
                ("simulation.prewarp_hz", i.prewarp_hz.is_some()),
                ("simulation.discretisation", i.discretisation.is_some()),
            ]
            .into_iter()
            .find(|(k, from_implementation)| *from_implementation && field.is(k));
            match from {
                Some((k, _)) => invalid(k.replacen("simulation", "implementation", 1), reason),
                None => Error::InvalidParameter { field, reason },
            }
        }
        other => other,
    }
}

/// The tables read through a `kind` tag (`[plant]`, `[[linear]]`,
/// `[[simulation.references]]`) are buffered by serde before their fields are read, so
/// the TOML parser's message for an error inside them points at the table's header.
/// This finds the key:
/// - a missing or an unknown field is the key serde names (`missing field `fe_hz``);
/// - otherwise (a wrong type or value) the table is re-read with one key left out at a
///   time, and the key whose absence makes that error go away is the one at fault (its
///   absence gives success, a missing-field error for that key, or another error).
///
/// `None` when the error is elsewhere.
fn tagged_table_error(text: &str) -> Option<String> {
    use serde::de::DeserializeOwned;
    fn named_field<'a>(err: &'a str, what: &str) -> Option<&'a str> {
        let rest = &err[err.find(what)? + what.len()..];
        let rest = rest.strip_prefix('`')?;
        Some(&rest[..rest.find('`')?])
    }
    fn culprit<T: DeserializeOwned>(at: &str, table: &toml::Table) -> Option<String> {
        let err = toml::Value::Table(table.clone())
            .try_into::<T>()
            .err()?
            .to_string();
        let err = err.trim_end();
        // The tag itself: a wrong type or an unknown name of `kind`.
        if err.contains("variant") && table.contains_key("kind") {
            let mut rest = table.clone();
            rest.remove("kind");
            let tag_at_fault = match toml::Value::Table(rest).try_into::<T>() {
                Ok(_) => true,
                Err(e) => e.to_string().trim_end() != err,
            };
            if tag_at_fault {
                return Some(format!("`{at}.kind`: {err}"));
            }
        }
        for what in ["missing field ", "unknown field "] {
            if let Some(key) = named_field(err, what) {
                return Some(format!("`{at}.{key}`: {err}"));
            }
        }
        for key in table.keys().filter(|k| k.as_str() != "kind") {
            let mut rest = table.clone();
            rest.remove(key);
            let gone = match toml::Value::Table(rest).try_into::<T>() {
                Ok(_) => true,
                Err(e) => e.to_string().trim_end() != err,
            };
            if gone {
                return Some(format!("`{at}.{key}`: {err}"));
            }
        }
        Some(format!("`{at}`: {err}"))
    }
    let root: toml::Table = toml::from_str(text).ok()?;
    // `[cglp]` is read whole too (its choices are enums): the same search finds the key.
    if let Some(toml::Value::Table(t)) = root.get("cglp") {
        if let Some(m) = culprit::<CglpSpec>("cglp", t) {
            return Some(m);
        }
    }
    if let Some(toml::Value::Table(t)) = root.get("plant") {
        if let Some(m) = culprit::<PlantSpec>("plant", t) {
            return Some(m);
        }
    }
    if let Some(toml::Value::Array(a)) = root.get("linear") {
        for (i, v) in a.iter().enumerate() {
            if let toml::Value::Table(t) = v {
                if let Some(m) = culprit::<BlockSpec>(&format!("linear[{i}]"), t) {
                    return Some(m);
                }
            }
        }
    }
    // The `[reset]` block lists (an empty table there is the unit block, not an error).
    for list in ["pre", "trigger", "parallel"] {
        let Some(toml::Value::Array(a)) = root.get("reset").and_then(|r| r.get(list)) else {
            continue;
        };
        for (i, v) in a.iter().enumerate() {
            if let toml::Value::Table(t) = v {
                if t.is_empty() {
                    continue;
                }
                if let Some(m) = culprit::<BlockSpec>(&format!("reset.{list}[{i}]"), t) {
                    return Some(m);
                }
            }
        }
    }
    let refs = root
        .get("simulation")
        .and_then(|s| s.get("references"))
        .and_then(toml::Value::as_array)?;
    for (i, v) in refs.iter().enumerate() {
        if let toml::Value::Table(t) = v {
            if let Some(m) = culprit::<ReferenceSpec>(&format!("simulation.references[{i}]"), t) {
                return Some(m);
            }
        }
    }
    None
}

/// The order a CgLp adds to the loop (FORE and lead), counted in the loop-order limit.
const CGLP_ORDER: usize = 2;

/// `e` with its field's line in the TOML `text` (named `origin`), when the field is a key
/// written there.
pub fn located(e: Error, text: &str, origin: &str) -> Error {
    match e {
        Error::InvalidParameter { field, reason }
            if field.origin() == resetshape::error::Origin::Key =>
        {
            let field = match line_of(text, &field) {
                Some(line) => field.at(origin, line),
                None => field,
            };
            Error::InvalidParameter { field, reason }
        }
        other => other,
    }
}

/// The 1-based line of the key `path` in the TOML `text` (of a list entry, the entry's),
/// or `None` when the path is not written there (a default, a derived value).
/// The key path (`cglp.objective`, `linear[1].f_hz`) of the innermost value of `text` whose
/// span holds the byte `offset`; `None` outside every value or when `text` does not parse.
fn key_at(text: &str, offset: usize) -> Option<String> {
    use toml::de::{DeTable, DeValue};
    // A child's own span may cover only its header (a `[table]`), so every child is
    // searched, and a value is taken when nothing inside it holds the offset.
    fn child(x: &toml::Spanned<DeValue<'_>>, path: String, offset: usize) -> Option<String> {
        walk(x.get_ref(), &path, offset).or_else(|| x.span().contains(&offset).then_some(path))
    }
    fn walk(v: &DeValue<'_>, at: &str, offset: usize) -> Option<String> {
        match v {
            DeValue::Table(t) => t.iter().find_map(|(k, x)| {
                let name = k.get_ref().as_ref();
                let path = if at.is_empty() {
                    name.to_string()
                } else {
                    format!("{at}.{name}")
                };
                child(x, path, offset)
            }),
            DeValue::Array(items) => items
                .iter()
                .enumerate()
                .find_map(|(i, x)| child(x, format!("{at}[{i}]"), offset)),
            _ => None,
        }
    }
    let doc = DeTable::parse(text).ok()?;
    let root = doc.get_ref();
    root.iter()
        .find_map(|(k, x)| child(x, k.get_ref().as_ref().to_string(), offset))
}

/// The first path where `written` (the user's TOML) holds a list and `read` (the
/// configuration it deserialised to, serialised back) a table; `at` is the path so far.
fn list_for_table(
    written: &toml::Value,
    read: &toml::Value,
    at: &mut resetshape::error::FieldPath,
) -> Option<resetshape::error::FieldPath> {
    use resetshape::error::FieldPath;
    match (written, read) {
        (toml::Value::Array(_), toml::Value::Table(_)) => Some(at.clone()),
        (toml::Value::Table(w), toml::Value::Table(r)) => w.iter().find_map(|(k, v)| {
            let next = if at.key().is_empty() {
                k.clone()
            } else {
                format!("{}.{k}", at.key())
            };
            r.get(k)
                .and_then(|rv| list_for_table(v, rv, &mut FieldPath::parse(&next)))
        }),
        (toml::Value::Array(w), toml::Value::Array(r)) => {
            w.iter().zip(r).enumerate().find_map(|(i, (v, rv))| {
                list_for_table(v, rv, &mut FieldPath::parse(&format!("{}[{i}]", at.key())))
            })
        }
        _ => None,
    }
}

pub fn line_of(text: &str, path: &resetshape::error::FieldPath) -> Option<usize> {
    use resetshape::error::Segment;
    use toml::de::{DeTable, DeValue};
    let doc = DeTable::parse(text).ok()?;
    let mut start = None;
    let mut value: Option<&DeValue<'_>> = None;
    let root = doc.get_ref();
    for segment in path.segments() {
        match segment {
            Segment::Key(k) => {
                let table = match value {
                    None => root,
                    Some(DeValue::Table(t)) => t,
                    Some(_) => return None,
                };
                let (key, v) = table
                    .iter()
                    .find(|(key, _)| key.get_ref().as_ref() == k.as_str())?;
                start = Some(key.span().start);
                value = Some(v.get_ref());
            }
            Segment::Index(i) => {
                let Some(DeValue::Array(items)) = value else {
                    return None;
                };
                let v = items.get(*i)?;
                start = Some(v.span().start);
                value = Some(v.get_ref());
            }
        }
    }
    let start = start?;
    Some(text.get(..start)?.matches('\n').count() + 1)
}
