//! One function per `resetshape` command: load the configuration, run the job, write
//! the files it asks for. Each returns what the command prints (or the values to print);
//! `main.rs` only parses arguments, calls these and prints.

use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::config::{
    CglpRequest, Config, Problem, P621_FRF_TOML, P621_SHAPED_DF_TOML, P621_SHAPED_TOML, P621_TOML,
    P621_TUNED_TOML, VOICE_COIL_TF_TOML,
};
use crate::curves::{closed_loop_csv, exact_closed_loop_csv, hosidf_csv, open_loop_csv, NamedLoop};
use crate::design::{design, design_with, tuned_for_comparison, DesignReport, Scope};
use crate::hysteresis_fit::{gain_command, load_model};
use crate::output::{OutputSet, Text};
use crate::time_response::{compare_with, trace_csv, Comparison};
use resetshape::closed_loop::pseudo_sensitivity::HarmonicSettings;
use resetshape::error::{invalid, Error, Result};
use resetshape::hysteresis::{FittedModel, ModelKind};
use resetshape::limits;
use resetshape::lti::frequency::FrequencyGrid;
use resetshape::progress::{NoProgress, Progress};
use resetshape::reset::ResetElement;

/// The configuration `config` (the built-in P-621 one when `None`) and its validated
/// problem; relative paths in it resolve against its folder.
///
/// # Errors
/// An unreadable file, invalid TOML, or a value that fails validation (named by field).
pub fn load(config: Option<&Path>) -> Result<(Config, Problem)> {
    load_with_inputs(config).map(|(c, p, _)| (c, p))
}

/// [`load`], and the output set of the run with every input file declared
/// ([`OutputSet::input`]): the configuration and the files it names.
///
/// # Errors
/// As [`load`].
pub fn load_with_inputs(config: Option<&Path>) -> Result<(Config, Problem, OutputSet)> {
    load_from(&source_of(config))
}

/// Where a command's configuration comes from.
#[derive(Debug, Clone, Copy)]
pub enum ConfigSource<'a> {
    /// The built-in P-621 configuration (relative paths resolve against `.`).
    BuiltIn,
    /// A TOML file (relative paths resolve against its folder).
    File(&'a Path),
    /// TOML text (from a library caller); `origin` names it in messages, relative paths
    /// resolve against `base_dir`.
    Text {
        text: &'a str,
        origin: &'a str,
        base_dir: &'a Path,
    },
}

/// [`load_with_inputs`] for any [`ConfigSource`].
///
/// # Errors
/// As [`load`].
pub fn load_from(source: &ConfigSource<'_>) -> Result<(Config, Problem, OutputSet)> {
    load_text(&read_source(source)?)
}

/// The TOML text of a [`ConfigSource`] as given, with the name messages use for it and
/// the folder its relative paths resolve against.
struct SourceText<'a> {
    text: std::borrow::Cow<'a, str>,
    /// The file's path, or the source's own name.
    origin: String,
    base: PathBuf,
    file: Option<&'a Path>,
}

fn read_source<'a>(source: &ConfigSource<'a>) -> Result<SourceText<'a>> {
    Ok(match *source {
        ConfigSource::BuiltIn => SourceText {
            text: crate::config::P621_TOML.into(),
            origin: "built-in p621".into(),
            base: PathBuf::from("."),
            file: None,
        },
        ConfigSource::File(p) => SourceText {
            text: crate::files::read_text(p)?.into(),
            origin: p.display().to_string(),
            base: p.parent().map(Path::to_path_buf).unwrap_or_default(),
            file: Some(p),
        },
        ConfigSource::Text {
            text,
            origin,
            base_dir,
        } => SourceText {
            text: text.into(),
            origin: origin.into(),
            base: base_dir.to_path_buf(),
            file: None,
        },
    })
}

/// The configuration and problem of `src`, and the output set with every input declared.
fn load_text(src: &SourceText<'_>) -> Result<(Config, Problem, OutputSet)> {
    let cfg = Config::from_toml(&src.text, &src.origin)?;
    let problem = cfg.problem_located(&src.base, &src.text, &src.origin)?;
    let mut set = OutputSet::new();
    if let Some(p) = src.file {
        set.input(p);
    }
    for p in cfg.input_files(&src.base) {
        set.input(&p);
    }
    Ok((cfg, problem, set))
}

/// The built-in configurations `resetshape example NAME` prints.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Example {
    /// The paper's P-621 problem with its fixed CgLp (Table 2).
    P621,
    /// The same problem with the CgLp tuned (`mode = "optimize"`).
    P621Tuned,
    /// The same problem with the CgLp and a shaping filter in its reset trigger tuned
    /// together, under the two-resets and certificate constraints.
    P621Shaped,
    /// The paper's problem designed for its digital target (`[implementation]`: 20 kHz,
    /// one sample of computational delay).
    P621Target,
    /// The same tuned against the describing function's measured accuracy
    /// (`df_error_max_pct`) and the step overshoot (`overshoot_max_pct`).
    P621ShapedDf,
    /// A plant of one's own as a rational transfer function (a voice-coil stage with a
    /// flexure mode), PI, lead and notch, and a tuned CgLp.
    Tf,
    /// A measured-FRF plant (the repository's synthetic noisy P-621 data) with the paper's
    /// CgLp; the comments say what an FRF plant cannot do.
    Frf,
    /// A PCI-PID (`[reset]`: a Clegg element with a pre gain ωi and a parallel gain 1/ωi,
    /// then a lead and a low-pass) on a delayed mass.
    MassPci,
    /// A PI + Clegg integrator (PI+CI: part of the PI's integral reset) on a delayed mass.
    MassClegg,
    /// The P-621 problem with a SORE-based CgLp (`[reset] element = "sore"`).
    P621Sore,
    /// A shaped Clegg integrator (a lead in the reset trigger) on the delayed mass.
    MassShapedCi,
}

/// The TOML text of `example`.
pub fn example_toml(example: Example) -> &'static str {
    match example {
        Example::P621 => P621_TOML,
        Example::P621Tuned => P621_TUNED_TOML,
        Example::P621Shaped => P621_SHAPED_TOML,
        Example::P621Target => crate::config::P621_TARGET_TOML,
        Example::P621ShapedDf => P621_SHAPED_DF_TOML,
        Example::Tf => VOICE_COIL_TF_TOML,
        Example::Frf => P621_FRF_TOML,
        Example::MassPci => crate::reset_config::MASS_PCI_TOML,
        Example::MassClegg => crate::reset_config::MASS_CLEGG_TOML,
        Example::P621Sore => crate::reset_config::P621_SORE_TOML,
        Example::MassShapedCi => crate::reset_config::MASS_SHAPED_CI_TOML,
    }
}

/// What `resetshape design` asks for.
#[derive(Debug, Clone, Default)]
pub struct DesignRequest<'a> {
    pub config: Option<&'a Path>,
    /// JSON destination (`-`: standard output).
    pub json: Option<&'a str>,
    /// Folder of the HTML report; without a configuration `None` means
    /// [`DesignRequest::DEFAULT_REPORT_DIR`] (the paper's design and its report).
    pub report_dir: Option<&'a Path>,
    /// Also a PNG copy of every figure of the report (`design --png`).
    pub png: bool,
    /// Write the design as a fixed configuration to this file (`design --save-config`,
    /// [`crate::fixed_config`]).
    pub save_config: Option<&'a Path>,
}

impl DesignRequest<'_> {
    /// The report folder of `design` without a configuration.
    pub const DEFAULT_REPORT_DIR: &'static str = "resetshape-report";
}

/// What `resetshape design` produced. Unless the JSON went to standard output, the
/// design tables (and the report's path) have been printed.
#[derive(Debug, Clone)]
pub struct DesignOutcome {
    pub report: DesignReport,
    /// `index.html` of the written report.
    pub report_index: Option<PathBuf>,
}

/// `resetshape design`: every design of the problem, the HTML report (with, beside a
/// fixed CgLp, the tool's own tuned CgLp for comparison) and the JSON. `on_stage` hears
/// the stage names ("designing", …), `progress` the tuning's steps.
///
/// # Errors
/// Those of [`load`], [`design`], the report and the output files; nothing is written
/// when the design fails.
pub fn run_design(
    request: &DesignRequest<'_>,
    progress: &dyn Progress,
    on_stage: &mut dyn FnMut(&str),
) -> Result<DesignOutcome> {
    // Without a configuration the report is written by default.
    let default_dir = Path::new(DesignRequest::DEFAULT_REPORT_DIR);
    let report_dir = request
        .report_dir
        .or_else(|| request.config.is_none().then_some(default_dir));
    if request.png && report_dir.is_none() {
        return Err(invalid(
            "--png",
            "writes the report's figures as PNG: it needs --report DIR",
        ));
    }
    let request = &DesignRequest {
        report_dir,
        ..request.clone()
    };
    // Refused before the design (which may tune for a while); the output set refuses the
    // other inputs and non-regular files when the file is staged.
    if let (Some(dest), Some(config)) = (request.save_config, request.config) {
        let same = dest == config
            || matches!((dest.canonicalize(), config.canonicalize()), (Ok(a), Ok(b)) if a == b);
        if same {
            return Err(invalid(
                "--save-config",
                format!(
                    "`{}` is the input configuration; refusing to replace it (save the fixed \
                     design to another file)",
                    dest.display()
                ),
            ));
        }
    }
    let source = read_source(&source_of(request.config))?;
    let (cfg, problem, mut set) = load_text(&source)?;
    on_stage("designing");
    let mut report = design(&problem, progress)?;
    // Beside a configured CgLp, or a CgLp tuned with a trigger filter, the report shows the
    // tool's own (unshaped) tuned CgLp.
    let compare = match &problem.cglp {
        Some(CglpRequest::Fixed { .. }) => true,
        Some(CglpRequest::Optimize(s)) => s.shaping().is_some(),
        None => false,
    };
    if request.report_dir.is_some() && compare {
        on_stage("tuning a CgLp for comparison");
        crate::design::attach_tuned_for_comparison(&problem, &mut report, progress);
    }
    let report_index = match request.report_dir {
        Some(dir) => {
            on_stage("writing the report");
            let rep = crate::report::design_report::build(
                &cfg,
                &problem,
                &report,
                report.cglp_tuned_for_comparison.as_ref(),
                &crate::report::design_report::ConfigEcho {
                    origin: &source.origin,
                    text: &source.text,
                },
            )?;
            let png = if request.png {
                crate::report::html::Png::Write
            } else {
                crate::report::html::Png::Skip
            };
            Some(crate::report::html::stage_report(&rep, &mut set, dir, png)?)
        }
        None => None,
    };
    if let Some(dest) = request.json {
        set.text("--json", dest, &to_json_pretty(&report)?)?;
    }
    if let Some(dest) = request.save_config {
        let (text, origin, base) = match request.config {
            Some(p) => (
                crate::files::read_text(p)?,
                format!("`{}`", p.display()),
                p.parent().map(Path::to_path_buf).unwrap_or_default(),
            ),
            None => (
                P621_TOML.to_string(),
                "the built-in p621 configuration".to_string(),
                PathBuf::from("."),
            ),
        };
        let dest_dir = match dest.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => Path::new("."),
        };
        let base = if base.as_os_str().is_empty() {
            PathBuf::from(".")
        } else {
            base
        };
        let saved =
            crate::fixed_config::fixed_config(&text, &origin, &base, dest_dir, &problem, &report)?;
        set.file("--save-config", dest, saved.as_bytes())?;
    }
    // The printed tables go through the set too, so a failed write to standard output
    // (a full disk) leaves no report or JSON behind.
    if request.json != Some("-") {
        set.print(&crate::text::design_text(&report));
        if let Some(index) = &report_index {
            set.print(&format!("\nreport: {}\n", index.display()));
        }
        if let Some(dest) = request.save_config {
            set.print(&format!("\nfixed configuration: {}\n", dest.display()));
        }
    }
    set.commit()?;
    Ok(DesignOutcome {
        report,
        report_index,
    })
}

/// What `resetshape simulate` asks for.
#[derive(Debug, Clone, Default)]
pub struct SimulateRequest<'a> {
    pub config: Option<&'a Path>,
    pub json: Option<&'a str>,
    /// Folder for one trace CSV per case.
    pub csv_dir: Option<&'a Path>,
    /// Overrides `[simulation] fs_hz` (sampled digital controller).
    pub fs_hz: Option<f64>,
    /// Overrides `[simulation] duration_s` (s): the length of every run.
    pub duration_s: Option<f64>,
    /// Overrides `[simulation] kappas`: the plant-gain factors κ simulated.
    pub kappas: Option<Vec<f64>>,
    /// Overrides `[simulation] member`: the member of a set of measured plants simulated
    /// (1-based).
    pub member: Option<usize>,
    /// The comparison's table for a person (unless the JSON goes to standard output).
    pub text: Text,
}

/// `resetshape simulate`: the time-domain comparison of the designed loops.
///
/// # Errors
/// Those of [`load`] and [`design`], a bad `fs_hz`, a failed simulation, the outputs.
pub fn run_simulate(request: &SimulateRequest<'_>) -> Result<Comparison> {
    run_simulate_with_progress(request, &NoProgress)
}

/// [`run_simulate`] reporting the simulated cases to `progress`.
///
/// # Errors
/// As [`run_simulate`].
pub fn run_simulate_with_progress(
    request: &SimulateRequest<'_>,
    progress: &dyn Progress,
) -> Result<Comparison> {
    run_simulate_from_with(request, &source_of(request.config), progress)
}

fn source_of(config: Option<&Path>) -> ConfigSource<'_> {
    match config {
        None => ConfigSource::BuiltIn,
        Some(p) => ConfigSource::File(p),
    }
}

/// [`run_simulate`] with the configuration from `source` (`request.config` is ignored).
///
/// # Errors
/// As [`run_simulate`].
pub fn run_simulate_from(
    request: &SimulateRequest<'_>,
    source: &ConfigSource<'_>,
) -> Result<Comparison> {
    run_simulate_from_with(request, source, &NoProgress)
}

/// [`run_simulate_from`] reporting the simulated cases to `progress`.
///
/// # Errors
/// As [`run_simulate`].
pub fn run_simulate_from_with(
    request: &SimulateRequest<'_>,
    source: &ConfigSource<'_>,
    progress: &dyn Progress,
) -> Result<Comparison> {
    let (_, problem, mut set) = load_from(source)?;
    let spec = simulation_overrides(&problem, request)?;
    // The rate and the run's size checked against the design: blamed on the flag that set
    // them.
    let flag = |e: Error| match e {
        Error::InvalidParameter { field, reason }
            if request.fs_hz.is_some() && field.is("simulation.fs_hz") =>
        {
            invalid("--fs-hz", reason)
        }
        Error::InvalidParameter { field, reason }
            if request.member.is_some() && field.is("simulation.member") =>
        {
            invalid("--member", reason)
        }
        Error::InvalidParameter { field, reason } if field.is("simulation.duration_s") => {
            match (request.duration_s, &request.kappas) {
                (Some(_), _) => invalid("--duration-s", reason),
                (None, Some(_)) => invalid("--kappas", reason),
                (None, None) => invalid(field, reason),
            }
        }
        other => other,
    };
    let report = design_with(&problem, Scope::Loops, &NoProgress)?;
    let cmp = compare_with(&problem, &report, &spec, progress).map_err(flag)?;
    if let Some(dir) = request.csv_dir {
        let d = set.dir(dir, "--csv")?;
        for c in &cmp.cases {
            set.dir_file(
                &d,
                &trace_file_name(c),
                trace_csv(&c.trajectory)?.as_bytes(),
            )?;
        }
    }
    if let Some(dest) = request.json {
        set.text("--json", dest, &to_json_pretty(&cmp)?)?;
    }
    if request.text == Text::Printed && request.json != Some("-") {
        set.print(&crate::text::simulate_text(&cmp));
    }
    set.commit()?;
    Ok(cmp)
}

/// The `[simulation]` section of `problem` with the overrides of `request` (`--fs-hz`,
/// `--duration-s`, `--kappas`), checked. The configuration was valid on its own, so an
/// override is applied and checked one at a time and a new failure is the flag's: the
/// error names it (`--kappas[1]`), whichever key of the section the check is on.
fn simulation_overrides(
    problem: &Problem,
    request: &SimulateRequest<'_>,
) -> Result<crate::config::SimulationSpec> {
    let check = |spec: &crate::config::SimulationSpec, key: &str, flag: &str| {
        spec.validate(&problem.base_dir).map_err(|e| match e {
            Error::InvalidParameter { field, reason } => {
                // `simulation.kappas[1]` → `--kappas[1]`; another key of the section
                // (`dt_s` above the new duration) → the flag itself.
                let path = field.key();
                match path
                    .strip_prefix(&format!("simulation.{key}"))
                    .filter(|rest| rest.is_empty() || rest.starts_with('['))
                {
                    Some(entry) => invalid(format!("{flag}{entry}"), reason),
                    None => invalid(flag, format!("with it, `{path}` {reason}")),
                }
            }
            other => other,
        })
    };
    let mut spec = problem.simulation.clone();
    if let Some(fs) = request.fs_hz {
        spec.fs_hz = Some(fs);
        check(&spec, "fs_hz", "--fs-hz")?;
    }
    if let Some(d) = request.duration_s {
        spec.duration_s = d;
        check(&spec, "duration_s", "--duration-s")?;
    }
    if let Some(k) = &request.kappas {
        spec.kappas = Some(k.clone());
        check(&spec, "kappas", "--kappas")?;
    }
    if let Some(m) = request.member {
        spec.member = Some(m);
    }
    Ok(spec)
}

/// The name of a case's trace file in `simulate --csv DIR` (`cglp_k1_step_1.csv`).
pub fn trace_file_name(case: &crate::time_response::Case) -> String {
    let name: String = format!("{}_k{}_{}", case.controller, case.kappa, case.reference)
        .chars()
        .map(|ch| {
            if ch.is_ascii_alphanumeric() || ch == '.' || ch == '_' {
                ch
            } else {
                '_'
            }
        })
        .collect();
    format!("{name}.csv")
}

/// What `resetshape analyze` asks for.
#[derive(Debug, Clone)]
pub struct AnalyzeRequest<'a> {
    pub config: Option<&'a Path>,
    pub csv_dir: &'a Path,
    /// The grid and harmonic settings (the flags).
    pub settings: AnalyzeSettings,
    /// The one-line summary for a person.
    pub text: Text,
}

/// The grid and harmonic settings of `resetshape analyze` (its flags).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AnalyzeSettings {
    /// Default: the configuration's analysis grid (`[analysis]`, or an FRF's own range).
    pub f_min_hz: Option<f64>,
    /// Default: as `f_min_hz`.
    pub f_max_hz: Option<f64>,
    pub points: usize,
    /// Highest harmonic of the pseudo-sensitivity (odd).
    pub harmonics: usize,
    /// Time samples per period for the maximum of `𝒮∞`.
    pub samples_per_period: usize,
    /// Also the exact periodic steady state of the CgLp loop.
    pub exact: bool,
}

impl AnalyzeSettings {
    /// The defaults of `resetshape analyze`: the configuration's grid at 1000 points,
    /// harmonics up to the 21st, 256 time samples per period, no exact steady state.
    pub const DEFAULT: AnalyzeSettings = AnalyzeSettings {
        f_min_hz: None,
        f_max_hz: None,
        points: 1000,
        harmonics: 21,
        samples_per_period: 256,
        exact: false,
    };
}

impl Default for AnalyzeSettings {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// The CSV tables of `resetshape analyze`, computed and not written.
#[derive(Debug, Clone)]
pub struct AnalyzeTables {
    /// `(file name, CSV text)`, in the order the command writes them.
    pub files: Vec<(&'static str, String)>,
    /// The grid's ends (Hz) after the defaults were applied.
    pub f_min_hz: f64,
    pub f_max_hz: f64,
}

/// `resetshape analyze`: the open-loop, sensitivity, pseudo-sensitivity and HOSIDF curves
/// as CSV files; returns the one-line summary the command prints.
///
/// # Errors
/// Those of [`load`] and [`design`], bad grid or harmonic settings, the outputs. Every
/// file is computed before any is written.
pub fn run_analyze(request: &AnalyzeRequest<'_>) -> Result<String> {
    let (_, problem, mut set) = load_with_inputs(request.config)?;
    let tables = analyze_tables(&problem, &request.settings)?;
    let dir = request.csv_dir;
    let d = set.dir(dir, "--csv")?;
    for (name, text) in &tables.files {
        set.dir_file(&d, name, text.as_bytes())?;
    }
    let summary = format!(
        "wrote {} files to {} ({} points, {:.0}–{:.0} Hz, κ = 1 and {}, harmonics up to {}, {} samples per period)",
        tables.files.len(),
        dir.display(),
        request.settings.points,
        tables.f_min_hz,
        tables.f_max_hz,
        problem.requirements.kappa_max(),
        request.settings.harmonics,
        request.settings.samples_per_period
    );
    let summary = format!(
        "{}{summary}",
        crate::text::frf_import_text(&problem.measured)
    );
    if request.text == Text::Printed {
        set.print(&format!("{summary}\n"));
    }
    set.commit()?;
    Ok(summary)
}

/// The tables `resetshape analyze` writes for `problem`, without writing them.
///
/// # Errors
/// Those of [`design`], bad grid or harmonic settings (named by flag).
pub fn analyze_tables(problem: &Problem, request: &AnalyzeSettings) -> Result<AnalyzeTables> {
    // Every request value is checked before the design runs; they are the job's arguments.
    let (grid, settings) = analyze_grid(problem, request).map_err(Error::as_argument)?;
    analyze_tables_on(problem, request, grid, settings)
}

/// The frequency grid of `analyze` with its ends as the user (or the configuration) gave
/// them.
struct AnalyzeGrid {
    grid: FrequencyGrid,
    f_min_hz: f64,
    f_max_hz: f64,
}

/// The grid and harmonic settings of `request` on `problem`, checked.
fn analyze_grid(
    problem: &Problem,
    request: &AnalyzeSettings,
) -> Result<(AnalyzeGrid, HarmonicSettings)> {
    let (f_min_hz, f_max_hz) = (
        request
            .f_min_hz
            .unwrap_or_else(|| problem.analysis.f_min_hz()),
        request
            .f_max_hz
            .unwrap_or_else(|| problem.analysis.f_max_hz()),
    );
    // An end the user gave is blamed when it lies beyond the other, default end.
    if f_max_hz <= f_min_hz && request.f_min_hz.is_some() != request.f_max_hz.is_some() {
        let (field, end, other) = if request.f_min_hz.is_some() {
            ("f_min_hz", "below the upper end", f_max_hz)
        } else {
            ("f_max_hz", "above the lower end", f_min_hz)
        };
        return Err(resetshape::error::invalid(
            field,
            format!(
                "must lie {end} {} Hz of the configuration's analysis range (give both ends \
                 to choose another range), got {}",
                resetshape::error::short(other),
                resetshape::error::short(if request.f_min_hz.is_some() {
                    f_min_hz
                } else {
                    f_max_hz
                })
            ),
        ));
    }
    let grid = FrequencyGrid::log_hz(f_min_hz, f_max_hz, request.points)?;
    let settings = HarmonicSettings::new(request.harmonics, request.samples_per_period)?;
    // A product over its limit is blamed on the factor the user raised most above its
    // default.
    let d = AnalyzeSettings::DEFAULT;
    let raised = |factors: &[(&'static str, usize, usize)]| -> &'static str {
        factors
            .iter()
            .max_by(|a, b| (a.1 as f64 / a.2 as f64).total_cmp(&(b.1 as f64 / b.2 as f64)))
            .map_or("points", |f| f.0)
    };
    let points = ("points", request.points, d.points);
    let harmonics = ("harmonics", request.harmonics, d.harmonics);
    let samples = (
        "samples_per_period",
        request.samples_per_period,
        d.samples_per_period,
    );
    table_size(
        request.points,
        request.harmonics,
        raised(&[points, harmonics]),
    )?;
    let work = request
        .points
        .saturating_mul(request.harmonics)
        .saturating_mul(request.samples_per_period);
    if work > limits::MAX_SAMPLED_TABLE_WORK {
        return Err(resetshape::error::invalid(
            raised(&[points, harmonics, samples]),
            format!(
                "points × harmonics × samples per period = {} × {} × {} exceeds the limit {:e}",
                request.points,
                request.harmonics,
                request.samples_per_period,
                limits::MAX_SAMPLED_TABLE_WORK as f64
            ),
        ));
    }
    if request.exact && request.points > limits::MAX_EXACT_POINTS {
        return Err(resetshape::error::invalid(
            "points",
            format!(
                "--exact computes at most {} points (a located periodic steady state each), got {}",
                limits::MAX_EXACT_POINTS,
                request.points
            ),
        ));
    }
    Ok((
        AnalyzeGrid {
            grid,
            f_min_hz,
            f_max_hz,
        },
        settings,
    ))
}

fn analyze_tables_on(
    problem: &Problem,
    request: &AnalyzeSettings,
    AnalyzeGrid {
        grid,
        f_min_hz,
        f_max_hz,
    }: AnalyzeGrid,
    settings: HarmonicSettings,
) -> Result<AnalyzeTables> {
    let report = design_with(problem, Scope::Loops, &NoProgress)?;
    let shape = problem.linear_shape();
    let mut loops = vec![NamedLoop {
        name: "robust_linear",
        chain: shape.clone(),
        kp: report.linear.sweep.kp,
    }];
    let mut files: Vec<(&'static str, String)> = Vec::new();
    if let Some(c) = &report.cglp {
        loops.push(NamedLoop {
            name: "cglp",
            chain: c.chain(&shape)?,
            kp: c.sweep.kp,
        });
        files.push((
            "hosidf.csv",
            hosidf_csv(&c.params.fore()?, &grid, request.harmonics)?,
        ));
    }
    if let Some(r) = &report.reset {
        loops.push(NamedLoop {
            name: "reset",
            chain: r.controller.chain().then(&shape),
            kp: r.sweep.kp,
        });
        // The element with its parallel path: the harmonics the loop sees.
        files.push((
            "hosidf.csv",
            hosidf_csv(r.controller.combined(), &grid, request.harmonics)?,
        ));
    }
    if let Some(n) = &report.nonrobust_linear {
        loops.push(NamedLoop {
            name: "nonrobust_linear",
            chain: shape.clone(),
            kp: n.kp,
        });
    }
    let kappas = [1.0, problem.requirements.kappa_max()];
    files.push(("open_loop.csv", open_loop_csv(&loops, &kappas, &grid)?));
    let (sens, pseudo) = closed_loop_csv(&loops, &kappas, &grid, &settings)?;
    if request.exact {
        files.push((
            "exact_closed_loop.csv",
            exact_closed_loop_csv(&loops, &kappas, &grid, &settings)?,
        ));
    }
    files.push(("sensitivity.csv", sens));
    files.push(("pseudo_sensitivity.csv", pseudo));
    Ok(AnalyzeTables {
        files,
        f_min_hz,
        f_max_hz,
    })
}

/// The reset elements `resetshape hosidf` knows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ElementKind {
    /// First-order reset element (generalised: γ ≠ 0 allowed).
    Fore,
    /// Clegg integrator (no corner frequency).
    Clegg,
    /// Second-order reset element.
    Sore,
}

/// What `resetshape hosidf` asks for.
#[derive(Debug, Clone)]
pub struct HosidfRequest<'a> {
    pub element: ElementKind,
    pub fr_hz: f64,
    pub gamma: f64,
    /// Damping of the SORE.
    pub zeta: f64,
    /// Highest harmonic (odd ones are listed).
    pub harmonics: usize,
    pub f_min_hz: f64,
    pub f_max_hz: f64,
    pub points: usize,
    pub json: &'a str,
}

/// `resetshape hosidf`: the describing functions of a reset element on a log grid, as
/// JSON (`{element, f_hz, harmonics: [{n, re, im}], note}`).
///
/// # Errors
/// Bad element parameters (named by field), `harmonics` = 0, a bad grid, the output.
pub fn run_hosidf(request: &HosidfRequest<'_>) -> Result<()> {
    let out = hosidf_value(request)?;
    let mut set = OutputSet::new();
    set.text("--json", request.json, &checked_json(&out)?.to_string())?;
    set.commit()
}

impl HosidfRequest<'static> {
    /// The defaults of `resetshape hosidf`: the paper's FORE (324 Hz, γ = 0.3), a SORE
    /// damping of 0.7, harmonics up to the 7th, 200 points over 1 Hz–10 kHz, JSON on
    /// standard output.
    pub const DEFAULT: HosidfRequest<'static> = HosidfRequest {
        element: ElementKind::Fore,
        fr_hz: 324.0,
        gamma: 0.3,
        zeta: 0.7,
        harmonics: 7,
        f_min_hz: 1.0,
        f_max_hz: 10000.0,
        points: 200,
        json: "-",
    };
}

/// The JSON `resetshape hosidf` writes, without writing it (`request.json` is ignored).
///
/// # Errors
/// As [`run_hosidf`], but no output.
pub fn hosidf_value(request: &HosidfRequest<'_>) -> Result<serde_json::Value> {
    // Every value of the request is one of the job's arguments.
    let checked = || -> Result<_> {
        // Every flag is checked whether or not the element uses it (a bad value is
        // refused, not silently ignored).
        limits::frequency_hz("fr_hz", request.fr_hz)?;
        resetshape::error::reset_factor("gamma", request.gamma)?;
        limits::damping("zeta", request.zeta, true)?;
        let el = match request.element {
            ElementKind::Fore => ResetElement::fore(request.fr_hz, request.gamma)?,
            ElementKind::Clegg => ResetElement::clegg(),
            ElementKind::Sore => ResetElement::sore(request.fr_hz, request.zeta, request.gamma)?,
        };
        let harmonics = limits::count("harmonics", request.harmonics, 1, limits::MAX_HARMONICS)?;
        // The end the user moved is blamed when it passes the other, default end.
        let d = HosidfRequest::DEFAULT;
        if request.f_max_hz <= request.f_min_hz
            && request.f_min_hz != d.f_min_hz
            && request.f_max_hz == d.f_max_hz
        {
            return Err(resetshape::error::invalid(
                "f_min_hz",
                format!(
                    "must lie below the upper end {} Hz (the default; give --f-max-hz too), \
                     got {}",
                    resetshape::error::short(d.f_max_hz),
                    resetshape::error::short(request.f_min_hz)
                ),
            ));
        }
        let grid = FrequencyGrid::log_hz(request.f_min_hz, request.f_max_hz, request.points)?;
        table_size(request.points, harmonics, "harmonics")?;
        Ok((el, harmonics, grid))
    };
    let (el, harmonics, grid) = checked().map_err(Error::as_argument)?;
    let mut re = vec![Vec::new(); harmonics];
    let mut im = vec![Vec::new(); harmonics];
    for &w in grid.omega() {
        for (i, h) in el.harmonics(w, harmonics)?.iter().enumerate() {
            re[i].push(h.re);
            im[i].push(h.im);
        }
    }
    let list: Vec<serde_json::Value> = (0..harmonics)
        .step_by(2)
        .map(|i| serde_json::json!({"n": i + 1, "re": re[i], "im": im[i]}))
        .collect();
    let out = serde_json::json!({
        "element": el.name(),
        "f_hz": grid.f_hz(),
        "harmonics": list,
        "note": "odd harmonics only; even harmonics of a zero-crossing reset element are zero",
    });
    Ok(out)
}

/// `resetshape hysteresis fit` with its outputs (`plays`: play operators of a PI fit,
/// default chosen from the data ([`resetshape::hysteresis::PiFitOptions`]), at most
/// [`resetshape::limits::MAX_PLAYS`] and the work bound
/// [`resetshape::limits::pi_fit_work`]): the model file `out_model` and the report
/// to `json` (`-`: standard output) are written together or not at all; returns the
/// report ([`crate::hysteresis_fit::fit_command`]'s JSON) and the summary table for a
/// person (`None` when the JSON went to standard output; printed with [`Text::Printed`]).
///
/// # Errors
/// Those of [`crate::hysteresis_fit::fit_command`] and the outputs.
pub fn run_hysteresis_fit_to(
    loops_csv: &Path,
    model: ModelKind,
    plays: Option<usize>,
    out_model: Option<&Path>,
    json: Option<&str>,
    text: Text,
) -> Result<(serde_json::Value, Option<String>)> {
    let mut settings = resetshape::hysteresis::FitSettings::default();
    if let Some(n) = plays {
        if model != ModelKind::Pi {
            return Err(resetshape::error::invalid(
                "--plays",
                "sets the play operators of a Prandtl–Ishlinskii fit (--model pi)",
            ));
        }
        resetshape::limits::count("plays", n, 1, resetshape::limits::MAX_PLAYS)
            .map_err(Error::as_argument)?;
        settings.pi.n_thresholds = Some(n);
    }
    let mut set = OutputSet::new();
    let v =
        crate::hysteresis_fit::fit_command_into(loops_csv, model, &settings, out_model, &mut set)
            .map_err(|e| {
            if e.field().is_some_and(|f| f.is("n_thresholds")) {
                e.renamed("n_thresholds", "plays").as_argument()
            } else {
                e
            }
        })?;
    if text == Text::Printed {
        crate::hysteresis_fit::print_notes(&v);
    }
    let summary = crate::text::hysteresis_fit_text(&v);
    let summary = emit_report(&v, json, set, summary, text)?;
    Ok((v, summary))
}

/// [`run_hysteresis_gain`] with its output: the JSON to `json` (`-`: standard output)
/// and, unless it went to standard output, the summary table (returned; printed with
/// [`Text::Printed`]); the model is declared an input.
///
/// # Errors
/// Those of [`run_hysteresis_gain`] and the output's.
pub fn run_hysteresis_gain_to(
    model_json: &Path,
    amplitudes_v: &[f64],
    offset_v: f64,
    compensated: bool,
    json: Option<&str>,
    text: Text,
) -> Result<(serde_json::Value, Option<String>)> {
    let value = run_hysteresis_gain(model_json, amplitudes_v, offset_v, compensated)?;
    if text == Text::Printed {
        crate::hysteresis_fit::print_notes(&value);
    }
    let mut set = OutputSet::new();
    set.input(model_json);
    let summary = crate::text::hysteresis_gain_text(&value);
    let summary = emit_report(&value, json, set, summary, text)?;
    Ok((value, summary))
}

/// `resetshape hysteresis gain`: equivalent gains per amplitude and κ̄.
///
/// # Errors
/// Those of [`gain_command`].
pub fn run_hysteresis_gain(
    model_json: &Path,
    amplitudes_v: &[f64],
    offset_v: f64,
    compensated: bool,
) -> Result<serde_json::Value> {
    gain_command(model_json, amplitudes_v, offset_v, compensated)
        .map_err(|e| e.argument_if(&["amplitudes_v", "offset_v", "compensated"]))
}

/// `resetshape hysteresis steps`: the CgLp loop designed from `config` (the built-in
/// P-621 one when `None`) with the stage `model_json` at the actuator, stepped over
/// `travels_v` (`None`: [`crate::hysteresis_steps::DEFAULT_TRAVELS_V`]); the JSON goes to
/// `json` (`-`: standard output) and, unless it went to standard output, the summary
/// table is returned (printed with [`Text::Printed`]). Every file the run reads — the
/// model, the configuration and the files it names — is declared an input, so the JSON
/// may replace none of them.
///
/// # Errors
/// Those of [`load`], [`design`], [`load_model`] and
/// [`crate::hysteresis_steps::hysteresis_steps`], and the output's.
pub fn run_hysteresis_steps(
    model_json: &Path,
    config: Option<&Path>,
    travels_v: Option<&[f64]>,
    compensated: bool,
    json: Option<&str>,
    text: Text,
) -> Result<(Vec<crate::hysteresis_steps::HysteresisStep>, Option<String>)> {
    let travels_v = travels_v.unwrap_or(&crate::hysteresis_steps::DEFAULT_TRAVELS_V);
    let (_, problem, mut set) = load_with_inputs(config)?;
    set.input(model_json);
    let stage = load_model(model_json)?;
    let report = design_with(&problem, Scope::Loops, &NoProgress)?;
    let steps = crate::hysteresis_steps::hysteresis_steps(
        &problem,
        &report,
        &stage,
        compensated,
        travels_v,
    )
    .map_err(|e| e.argument_if(&["travels_v", "compensated"]))?;
    let summary = crate::text::hysteresis_steps_text(&steps, crate::text::reset_loop_name(&report));
    let summary = emit_report(&to_value(&steps)?, json, set, summary, text)?;
    Ok((steps, summary))
}

/// What `resetshape verify` asks for.
#[derive(Debug, Clone)]
pub struct VerifyRequest<'a> {
    pub config: Option<&'a Path>,
    /// The stage: a saved model (or the bare parameters of a generating model).
    pub model: &'a Path,
    /// Travels (V); `None`: [`crate::verify::DEFAULT_TRAVELS_V`].
    pub travels_v: Option<Vec<f64>>,
    /// With a PI inverse in front of the stage: of `compensator`, else of the stage itself.
    pub compensated: bool,
    /// The PI model whose inverse compensates (implies `compensated`).
    pub compensator: Option<&'a Path>,
    /// Sine frequency (Hz); `None`: 100 Hz.
    pub sine_hz: Option<f64>,
    /// Skip the search of the recommended κ̄.
    pub no_recommend: bool,
    /// A set of measured plants: the one member (1-based) verified; `None`: every member.
    pub member: Option<usize>,
    /// JSON destination (`-`: standard output).
    pub json: Option<&'a str>,
    /// Folder of the HTML report (overshoot over travel against the band, the cases).
    pub report_dir: Option<&'a Path>,
    /// The verification's table for a person (unless the JSON goes to standard output).
    pub text: Text,
}

/// `resetshape verify`: every designed loop of `config` with the stage `model` in the
/// loop ([`crate::verify::verify`]); writes the JSON if asked and returns the result
/// with the text to print (`None` when the JSON went to standard output).
///
/// # Errors
/// Those of [`load`], [`design_with`], [`FittedModel::load`], a compensator that is not a
/// PI model (named `--compensated` / `--compensator`), and the verification's.
pub fn run_verify(
    request: &VerifyRequest<'_>,
    progress: &dyn Progress,
) -> Result<(crate::verify::Verification, Option<String>)> {
    run_verify_from(request, &source_of(request.config), progress)
}

/// [`run_verify`] with the configuration from `source` (`request.config` is ignored).
///
/// # Errors
/// As [`run_verify`].
pub fn run_verify_from(
    request: &VerifyRequest<'_>,
    source: &ConfigSource<'_>,
    progress: &dyn Progress,
) -> Result<(crate::verify::Verification, Option<String>)> {
    use crate::verify::{verify, verify_text, VerifySettings};
    let (_, problem, mut set) = load_from(source)?;
    set.input(request.model);
    let stage = load_model(request.model)?;
    let compensator = match (request.compensator, request.compensated, &stage) {
        (Some(p), _, _) => {
            set.input(p);
            match load_model(p)? {
                FittedModel::Pi(m) => Some(m),
                FittedModel::BoucWen(_) => {
                    return Err(invalid(
                        "--compensator",
                        "must be a prandtl_ishlinskii model: bouc_wen has no analytic inverse",
                    ))
                }
            }
        }
        (None, true, FittedModel::Pi(m)) => Some(m.clone()),
        (None, true, FittedModel::BoucWen(_)) => {
            return Err(invalid(
                "--compensated",
                "needs a prandtl_ishlinskii model (or --compensator PI.json): bouc_wen has no \
                 analytic inverse",
            ))
        }
        (None, false, _) => None,
    };
    let mut settings = VerifySettings {
        compensator,
        recommend: !request.no_recommend,
        member: request.member,
        ..VerifySettings::default()
    };
    if let Some(t) = &request.travels_v {
        settings.travels_v = t.clone();
    }
    if let Some(f) = request.sine_hz {
        settings.sine_hz = f;
    }
    // Before the design: a bad setting is reported at once (named by the request's field;
    // the CLI names its flag).
    crate::verify::check_settings(&settings)?;
    let report = design_with(&problem, Scope::Loops, &NoProgress)?;
    // The stage's model is the hysteresis an operator error is about: name its file.
    let v = verify(&problem, &report, &stage, &settings, progress).map_err(|e| match e {
        Error::Model { ref block, .. } if block == "hysteresis" => {
            e.within(&request.model.display().to_string())
        }
        e => e,
    })?;
    if let Some(dest) = request.json {
        set.text("--json", dest, &to_json_pretty(&v)?)?;
    }
    if let Some(dir) = request.report_dir {
        let rep = crate::report::verify_figure::verify_report(&v)?;
        // one figure: its PNG costs little
        crate::report::html::stage_report(&rep, &mut set, dir, crate::report::html::Png::Write)?;
    }
    let text = (request.json != Some("-")).then(|| verify_text(&v));
    if let (Some(t), Text::Printed) = (&text, request.text) {
        set.print(t);
    }
    set.commit()?;
    Ok((v, text))
}

/// Writes a report's JSON pretty-printed to `dest` (committing `set`, whose inputs it may
/// not replace) and, unless the JSON went to standard output, its `summary` for a person
/// (printed with [`Text::Printed`], returned either way). The JSON is checked for `null`
/// whether or not it is written ([`checked_json`]).
fn emit_report(
    value: &serde_json::Value,
    dest: Option<&str>,
    mut set: OutputSet,
    summary: String,
    text: Text,
) -> Result<Option<String>> {
    let json = to_json_pretty(value)?;
    if let Some(d) = dest {
        set.text("--json", d, &json)?;
    }
    let summary = (dest != Some("-")).then_some(summary);
    if let (Some(t), Text::Printed) = (&summary, text) {
        set.print(t);
    }
    set.commit()?;
    Ok(summary)
}

/// `value` as JSON, refused when a field would be `null`: serde writes a NaN or an
/// infinity as `null` (and a `None` not marked `skip_serializing_if`), and no output
/// holds one where a number belongs (an absent value is left out, and said so under
/// `undefined`). Every JSON output goes through here — the commands' files and standard
/// output, and the Python bindings' results.
///
/// # Errors
/// [`Error::Numerics`] naming the first `null`'s path (`cases[3].df_check.peak_rel_dev`).
pub fn checked_json<T: Serialize + ?Sized>(value: &T) -> Result<serde_json::Value> {
    let v = serde_json::to_value(value)
        .map_err(|e| Error::Numerics(format!("cannot serialise the results as JSON: {e}")))?;
    if let Some(at) = first_null(&v, "") {
        return Err(Error::Numerics(format!(
            "the result `{at}` is not a finite number (it would be written as null); \
             nothing was written"
        )));
    }
    Ok(v)
}

/// The pretty-printed JSON text of `value`, checked by [`checked_json`].
fn to_json_pretty<T: Serialize + ?Sized>(value: &T) -> Result<String> {
    serde_json::to_string_pretty(&checked_json(value)?)
        .map_err(|e| Error::Numerics(format!("cannot serialise the results as JSON: {e}")))
}

/// The path (`a.b[2]`) of the first `null` in `v`, if any.
fn first_null(v: &serde_json::Value, at: &str) -> Option<String> {
    use serde_json::Value;
    match v {
        Value::Null => Some(if at.is_empty() {
            "(root)".into()
        } else {
            at.into()
        }),
        Value::Array(a) => a
            .iter()
            .enumerate()
            .find_map(|(i, x)| first_null(x, &format!("{at}[{i}]"))),
        Value::Object(o) => o.iter().find_map(|(k, x)| {
            first_null(
                x,
                &if at.is_empty() {
                    k.clone()
                } else {
                    format!("{at}.{k}")
                },
            )
        }),
        _ => None,
    }
}

fn to_value<T: Serialize>(value: &T) -> Result<serde_json::Value> {
    serde_json::to_value(value)
        .map_err(|e| Error::Numerics(format!("cannot serialise the results as JSON: {e}")))
}

/// Refuses a table of `points × per_point` entries above [`limits::MAX_TABLE_ENTRIES`],
/// naming `field` (the per-point size the user chose).
fn table_size(points: usize, per_point: usize, field: &str) -> Result<()> {
    match points.checked_mul(per_point) {
        Some(n) if n <= limits::MAX_TABLE_ENTRIES => Ok(()),
        _ => Err(resetshape::error::invalid(
            field,
            format!(
                "points × harmonics = {points} × {per_point} exceeds the limit of {} table entries",
                limits::MAX_TABLE_ENTRIES
            ),
        )),
    }
}

/// Which designed loop `resetshape export` writes out.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ExportedLoop {
    /// The configured CgLp (fixed or tuned by the configuration), or the `[reset]` loop of
    /// a configuration that has one instead.
    Cglp,
    /// The general reset loop of `[reset]`.
    Reset,
    /// The robust linear loop of Proposition 1.
    RobustLinear,
    /// The tool's own tuned CgLp (exact method, γ ≥ 0.3, ff ≤ 7 kHz), as the report shows.
    CglpTuned,
}

/// The files `resetshape export` can write (names: [`resetshape::export::FileNames`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ExportFormat {
    /// `<stem>.h`, `<stem>.c`, the golden vectors `<stem>_vectors.csv` and their test
    /// program `<stem>_test.c`.
    C,
    /// `<stem>.rs` for the `resetshape-runtime` crate.
    Rust,
    /// `<stem>.json`.
    Json,
    /// `<stem>_cmsis.h`, `<stem>_cmsis.c`: the linear blocks for CMSIS-DSP.
    Cmsis,
}

/// What `resetshape export` asks for.
#[derive(Debug, Clone)]
pub struct ExportRequest<'a> {
    pub config: Option<&'a Path>,
    pub out_dir: &'a Path,
    /// `None`: `[implementation] fs_hz` (or `[simulation] fs_hz`).
    pub fs_hz: Option<f64>,
    /// `None`: the configuration's `[simulation] discretisation` (Tustin by default).
    pub discretisation: Option<crate::choice::DiscretisationKind>,
    /// Overrides `[simulation] prewarp_hz` (Tustin only).
    pub prewarp_hz: Option<f64>,
    pub controller: ExportedLoop,
    /// The files to write; `None`: [`ExportRequest::DEFAULT_FORMATS`].
    pub formats: Option<Vec<ExportFormat>>,
    pub precision: resetshape::export::Precision,
    pub prefix: &'a str,
    /// The command sent in fault; `None`: hold the last command.
    pub safe_output: Option<f64>,
    /// δ of the reset rule (default 0).
    pub reset_band: f64,
    /// Tolerance (deg) on the PM band in the sampled-loop check.
    pub pm_tolerance_deg: f64,
    /// Write the files even when the sampled loop leaves the band or the rate breaks the
    /// sampling-rate rule (without it such an export fails and writes nothing).
    pub allow_outside_band: bool,
    /// The summary for a person (files written, sampled margins).
    pub text: Text,
}

impl ExportRequest<'_> {
    /// The loop `export` writes by default.
    pub const DEFAULT_CONTROLLER: ExportedLoop = ExportedLoop::Cglp;
    /// The files `export` writes by default: all of them.
    pub const DEFAULT_FORMATS: [ExportFormat; 3] =
        [ExportFormat::C, ExportFormat::Rust, ExportFormat::Json];
    /// The arithmetic of the generated code by default (the simulator's).
    pub const DEFAULT_PRECISION: resetshape::export::Precision = resetshape::export::Precision::F64;
    /// The prefix of the C functions and types by default.
    pub const DEFAULT_PREFIX: &'static str = resetshape::export::DEFAULT_PREFIX;
    /// δ of the reset rule by default: reset at every zero crossing.
    pub const DEFAULT_RESET_BAND: f64 = 0.0;
    /// Tolerance (deg) on the PM band in the sampled-loop check by default.
    pub const DEFAULT_PM_TOLERANCE_DEG: f64 = 0.0;
}

/// What `resetshape export` produced.
#[derive(Debug, Clone, Serialize)]
pub struct ExportOutcome {
    pub design: String,
    pub description: String,
    /// The files written (not in `sampled_loop.json`, which is one of them).
    #[serde(skip)]
    pub files: Vec<PathBuf>,
    pub sampled_loop: resetshape::export::sampled_loop::SampledLoop,
    /// The lowest fs keeping the band (same discretisation and delay; designed for the
    /// target, KP redesigned at each rate, else the exported KP); `None`: none up to
    /// [`resetshape::export::sampled_loop::FS_SEARCH_MAX_HZ`].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lowest_fs_hz: Option<f64>,
    /// `lowest_fs_hz` when there is none, with the reason.
    #[serde(skip_serializing_if = "resetshape::undefined::Undefined::is_empty")]
    pub undefined: resetshape::undefined::Undefined,
    /// A measured plant: the fitted model the sampled loop's realisation used.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub plant_model: Option<resetshape::lti::vector_fit::ModelUse>,
    /// The continuous design's PM band over κ (deg).
    pub continuous_pm_deg: (f64, f64),
    pub pm_band_deg: (f64, f64),
    /// KP was designed for this target (`[implementation]`: Proposition 1 on the sampled
    /// loop); `false`: the continuous design's KP.
    pub designed_for_target: bool,
    /// The continuous design's KP (the exported one when not `designed_for_target`).
    pub continuous_kp: f64,
    /// The exported KP.
    #[serde(rename = "kp")]
    pub sampled_loop_kp: f64,
    /// Tustin was pre-warped at the controller's most lightly damped pair by default (Hz).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub default_prewarp_hz: Option<f64>,
    /// Plain Tustin, no pre-warping (`prewarp_hz = 0`, `--prewarp-hz 0`).
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub plain_tustin: bool,
    /// Written with `--allow-outside-band` although the export is unsafe: why.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub unsafe_reason: Option<String>,
    /// A set of measured plants: the sampled loop of every member (its fitted model behind
    /// the hold); `sampled_loop` is the binding member's, the one nearest (or farthest
    /// outside) the band's edge.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub members: Vec<MemberSampledLoop>,
    /// Index (0-based) of the binding member.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub binding_member: Option<usize>,
}

/// One member's sampled loop in [`ExportOutcome::members`].
#[derive(Debug, Clone, Serialize)]
pub struct MemberSampledLoop {
    pub name: String,
    pub pm_deg: resetshape::design::proposition1::Ends,
    pub pm_deg_min_over_kappa: f64,
    pub pm_deg_max_over_kappa: f64,
    /// Every PM within the band (with the tolerance) and the discrete loop stable.
    pub robust: bool,
    pub stable: bool,
}

/// The loop `export` writes out: name, description, controller chain, KP, continuous sweep.
pub struct ExportedDesign {
    pub name: &'static str,
    pub description: String,
    pub chain: resetshape::closed_loop::block::Chain,
    pub kp: f64,
    pub sweep: resetshape::design::proposition1::KappaSweep,
    /// KP is the configuration's (`[cglp] kp`), kept when designing for the target.
    pub kp_from_config: bool,
    /// The CgLp's parameters (`None`: the robust linear loop or a `[reset]` loop), for
    /// [`Self::describe`].
    pub cglp: Option<resetshape::design::cglp::Cglp>,
    /// A `[reset]` loop's one-line summary, for [`Self::describe`].
    pub reset: Option<String>,
}

impl ExportedDesign {
    /// The one-line description with the gain `kp` (`description` is it at `self.kp`).
    pub fn describe(&self, kp: f64) -> String {
        match (&self.cglp, &self.reset) {
            (Some(c), _) => format!(
                "CgLp (FORE fr {:.4} Hz, γ {}, lead to ff {:.4} Hz, α {:.6}), KP {kp:.6}, then the configured linear blocks",
                c.fr_hz(), c.gamma(), c.ff_hz(), c.alpha()
            ),
            (None, Some(r)) => format!(
                "reset loop ({r}), KP {kp:.6}, then the configured linear blocks"
            ),
            (None, None) => format!(
                "robust linear loop (Proposition 1), KP {kp:.6}, the configured linear blocks"
            ),
        }
    }
}

/// The designed loop `which` of `problem`.
///
/// # Errors
/// A CgLp requested from a configuration without `[cglp]`, a failed design or tuning.
pub fn exported_design(
    problem: &Problem,
    which: ExportedLoop,
    progress: &dyn Progress,
) -> Result<ExportedDesign> {
    let report = design_with(problem, Scope::Loops, progress)?;
    let with_description = |mut d: ExportedDesign| {
        d.description = d.describe(d.kp);
        d
    };
    let cglp_design =
        |name: &'static str, c: &crate::design::CglpDesign| -> Result<ExportedDesign> {
            Ok(with_description(ExportedDesign {
                name,
                description: String::new(),
                chain: c.params.chain()?.then(&problem.linear),
                kp: c.sweep.kp,
                sweep: c.sweep.clone(),
                kp_from_config: c.kp_from == crate::design::KpFrom::Config,
                cglp: Some(c.params),
                reset: None,
            }))
        };
    let d = match which {
        ExportedLoop::RobustLinear => Ok(with_description(ExportedDesign {
            name: "robust_linear",
            description: String::new(),
            chain: problem.linear.clone(),
            kp: report.linear.sweep.kp,
            sweep: report.linear.sweep.clone(),
            kp_from_config: false,
            cglp: None,
            reset: None,
        })),
        ExportedLoop::Cglp | ExportedLoop::Reset => match (&report.cglp, &report.reset) {
            (Some(c), _) if which == ExportedLoop::Cglp => cglp_design("cglp", c),
            (_, Some(r)) => Ok(with_description(ExportedDesign {
                name: "reset",
                description: String::new(),
                chain: r.controller_chain(&problem.linear),
                kp: r.sweep.kp,
                sweep: r.sweep.clone(),
                kp_from_config: r.kp_from == crate::design::KpFrom::Config,
                cglp: None,
                reset: Some(crate::text::reset_loop_text(&r.params)),
            })),
            (Some(_), None) => Err(invalid(
                "--controller",
                "the configuration has no [reset] section (it has [cglp]); use --controller cglp",
            )),
            (None, None) => Err(invalid(
                "--controller",
                "the configuration has no [cglp] or [reset] section; use --controller robust-linear",
            )),
        },
        ExportedLoop::CglpTuned => {
            let (c, _) = tuned_for_comparison(problem, &report, progress).map_err(|e| {
                Error::Design(format!(
                    "the CgLp tuning found no design for this problem: {e}"
                ))
            })?;
            cglp_design("cglp_tuned", &c)
        }
    }?;
    Ok(at_set_gain(problem, &report, d))
}

/// On a set of measured plants (without `[implementation]`): the robust linear loop and the
/// CgLp at the set's gain (`frf_set.kp`, `frf_set_methods.cglp.kp`), with the binding
/// member's continuous sweep, as `simulate` runs them; every other design as it is.
fn at_set_gain(problem: &Problem, report: &DesignReport, mut d: ExportedDesign) -> ExportedDesign {
    if problem.plant_set.is_empty() || problem.for_target {
        return d;
    }
    let set = match d.name {
        "robust_linear" => report.frf_set.as_ref(),
        "cglp" => report
            .frf_set_methods
            .as_ref()
            .and_then(|m| m.cglp.as_ref()),
        _ => None,
    };
    if let Some(s) = set {
        d.kp = s.kp;
        d.sweep = s.members[s.binding_member].sweep.clone();
        d.description = d.describe(d.kp);
    }
    d
}

/// `resetshape export`: the designed controller discretised at `fs_hz`, written as C,
/// Rust and/or JSON into `out_dir`, with the sampled-loop check (also written as
/// `sampled_loop.json`). Everything is computed before anything is written; if a write
/// fails, the files this run wrote are removed.
///
/// # Errors
/// Those of [`load`] and [`exported_design`]; `--fs-hz` out of `(0, 10 MHz]` or too low
/// for the check, a bad `--prewarp-hz`, `--reset-band`, `--prefix` or
/// `--pm-tolerance-deg`, no format, the outputs.
pub fn run_export(request: &ExportRequest<'_>, progress: &dyn Progress) -> Result<ExportOutcome> {
    run_export_from(request, &source_of(request.config), progress)
}

/// [`run_export`] with the configuration from `source` (`request.config` is ignored).
///
/// # Errors
/// As [`run_export`].
pub fn run_export_from(
    request: &ExportRequest<'_>,
    source: &ConfigSource<'_>,
    progress: &dyn Progress,
) -> Result<ExportOutcome> {
    use resetshape::export::sampled_loop::{lowest_fs, sampled_loop, DesignedLoop};
    use resetshape::export::{c, json, rust, Meta};
    use resetshape::simulation::discrete::{DiscreteController, Discretisation};

    let check_fs = |fs: f64| -> Result<()> {
        if !(fs.is_finite() && fs > 0.0 && fs <= limits::MAX_SAMPLING_RATE_HZ) {
            return Err(invalid(
                "--fs-hz",
                format!(
                    "must be a finite rate in (0, {}] Hz, got {fs}",
                    limits::MAX_SAMPLING_RATE_HZ
                ),
            ));
        }
        Ok(())
    };
    if let Some(fs) = request.fs_hz {
        check_fs(fs)?;
    }
    let formats = request
        .formats
        .clone()
        .unwrap_or_else(|| ExportRequest::DEFAULT_FORMATS.to_vec());
    if formats.is_empty() {
        return Err(invalid(
            "--format",
            "give at least one of c, rust, json, cmsis",
        ));
    }
    for (i, f) in formats.iter().enumerate() {
        if formats[..i].contains(f) {
            return Err(invalid(
                "--format",
                format!("`{}` is listed twice", crate::choice::Choice::name(*f)),
            ));
        }
    }
    limits::reset_band("--reset-band", request.reset_band)?;
    if !(0.0..=limits::MAX_PM_TOLERANCE_DEG).contains(&request.pm_tolerance_deg) {
        return Err(invalid(
            "--pm-tolerance-deg",
            format!(
                "must be a tolerance in [0, {}] deg, got {}",
                limits::MAX_PM_TOLERANCE_DEG,
                resetshape::error::short(request.pm_tolerance_deg)
            ),
        ));
    }
    let prefix = resetshape::export::Prefix::new(request.prefix, "--prefix")?;
    let (_, problem, mut set) = load_from(source)?;
    let spec = &problem.simulation;
    let fs = match request.fs_hz.or(spec.fs_hz) {
        Some(fs) => fs,
        None => {
            return Err(invalid(
                "--fs-hz",
                "give the target's sampling rate: --fs-hz, or fs_hz in [implementation]",
            ))
        }
    };
    use crate::choice::DiscretisationKind;
    let flagged = match request.discretisation {
        Some(DiscretisationKind::Zoh) => Some(Discretisation::Zoh),
        Some(DiscretisationKind::Tustin) => Some(Discretisation::Tustin {
            prewarp_hz: request.prewarp_hz.or(spec.prewarp_hz),
        }),
        None => match (spec.discretisation()?, request.prewarp_hz) {
            (Discretisation::Tustin { .. }, Some(p)) => Some(Discretisation::Tustin {
                prewarp_hz: Some(p),
            }),
            _ => None,
        },
    };
    if request.prewarp_hz.is_some()
        && flagged.unwrap_or(spec.discretisation()?) == Discretisation::Zoh
    {
        return Err(invalid(
            "--prewarp-hz",
            "applies to Tustin only, not to zoh",
        ));
    }
    let mut d = exported_design(&problem, request.controller, progress)?;
    let (mut options, prewarp_defaulted) =
        crate::target::controller_options(spec, flagged, &d.chain, fs)?;
    options.reset_band = request.reset_band;
    options.discretisation.validate(fs, "--prewarp-hz")?;
    // With [implementation], a tuned CgLp is tuned again on the loop this target runs
    // (its continuous design stays in `d.sweep`, `d.kp`).
    if request.controller == ExportedLoop::Cglp {
        if let Some(c) = crate::target::cglp_tuned_for_target(&problem, options, progress)? {
            d.chain = c.chain()?.then(&problem.linear);
            d.cglp = Some(c);
        }
    }
    // With [implementation], KP is designed for the loop this target runs.
    let target = if problem.for_target {
        Some(
            crate::target::loop_for_target(
                &problem,
                &d.chain,
                d.kp,
                d.kp_from_config.then_some(d.kp),
                options,
                prewarp_defaulted,
            )
            .map_err(|e| {
                invalid(
                    "--fs-hz",
                    format!(
                        "no design for the target at {} Hz: {e}",
                        resetshape::error::short(fs)
                    ),
                )
            })?,
        )
    } else {
        None
    };
    let kp = target.as_ref().map_or(d.kp, |t| t.sweep.kp);
    let fc_hz = target.as_ref().map_or(d.sweep.fc_hz, |t| t.sweep.fc_hz);
    // The sampling-rate rule simulate applies too (limits::sampling_rate).
    let rate_rule = limits::sampling_rate("--fs-hz", fs, fc_hz.nominal.max(fc_hz.worst));
    let system =
        resetshape::closed_loop::reset_loop::ResetLoop::from_chains(kp, &d.chain, &problem.plant)?;
    let on_fault = match request.safe_output {
        Some(u) => resetshape::simulation::discrete::FaultOutput::Safe(u),
        None => resetshape::simulation::discrete::FaultOutput::Hold,
    };
    // Far below the sampling-rate rule the discretisation itself may fail: the rule says why.
    let ctrl = match DiscreteController::new(&system, options) {
        Ok(c) => c,
        Err(e) => return Err(rate_rule.err().unwrap_or(e)),
    }
    .with_fault_output(on_fault, "--safe-output")?;
    let shape = d.chain.then(&problem.plant);
    let lp = DesignedLoop {
        shape: &shape,
        kp,
        system: &system,
        requirements: &problem.requirements,
        analysis: &problem.analysis,
        fc_hz,
    };
    let check = match sampled_loop(&lp, options, request.pm_tolerance_deg) {
        Ok(c) => c,
        Err(Error::InvalidParameter { reason, .. }) => {
            // Too low for the check itself: the rule's message if it has one.
            return Err(match rate_rule {
                Err(e) => e,
                Ok(_) => invalid("--fs-hz", reason),
            });
        }
        Err(e) => return Err(rate_rule.err().unwrap_or(e)),
    };
    // A set: the same controller on every member; the binding member's check is the one
    // reported (and refused).
    let mut members = Vec::new();
    let mut binding = None;
    let mut check = check;
    let mut binding_loop = None;
    if !problem.plant_set.is_empty() && !problem.for_target {
        let req = &problem.requirements;
        let margin = |c: &resetshape::export::sampled_loop::SampledLoop| {
            if c.stability.stable {
                (c.pm_deg_min_over_kappa - req.pm_min_deg())
                    .min(req.pm_max_deg() - c.pm_deg_max_over_kappa)
            } else {
                f64::NEG_INFINITY
            }
        };
        let mut checks = Vec::new();
        for (name, plant) in &problem.plant_set {
            let sys =
                resetshape::closed_loop::reset_loop::ResetLoop::from_chains(kp, &d.chain, plant)?;
            let sh = d.chain.then(plant);
            let c = sampled_loop(
                &DesignedLoop {
                    shape: &sh,
                    kp,
                    system: &sys,
                    requirements: req,
                    analysis: &problem.analysis,
                    fc_hz,
                },
                options,
                request.pm_tolerance_deg,
            )?;
            members.push(MemberSampledLoop {
                name: name.clone(),
                pm_deg: c.pm_deg,
                pm_deg_min_over_kappa: c.pm_deg_min_over_kappa,
                pm_deg_max_over_kappa: c.pm_deg_max_over_kappa,
                robust: c.robust && c.stability.stable,
                stable: c.stability.stable,
            });
            checks.push((c, sh, sys));
        }
        let b = (0..checks.len())
            .min_by(|&i, &j| margin(&checks[i].0).total_cmp(&margin(&checks[j].0)))
            .expect("a set has members");
        let (c, sh, sys) = checks.swap_remove(b);
        check = c;
        binding = Some(b);
        binding_loop = Some((sh, sys));
    }
    // Designed for the target, the lowest rate redesigns KP at each rate; the continuous
    // design keeps its KP.
    let lowest_for_target = || {
        resetshape::export::sampled_loop::lowest_fs_for_target(
            &shape,
            &system,
            &problem.requirements,
            &problem.analysis,
            options,
        )
    };
    let lowest = match (&binding_loop, problem.for_target) {
        (_, true) => lowest_for_target()?,
        (Some((sh, sys)), false) => lowest_fs(
            &DesignedLoop {
                shape: sh,
                system: sys,
                ..lp
            },
            options,
            request.pm_tolerance_deg,
        )?,
        (None, false) => lowest_fs(&lp, options, request.pm_tolerance_deg)?,
    };
    let unsafe_reason = resetshape::export::sampled_loop::unsafe_reason(
        &check,
        &problem.requirements,
        rate_rule.err().map(|e| e.to_string()),
    )
    .map(|why| match binding {
        Some(b) => format!(
            "member {} of the set ({}), the binding one: {why}",
            b + 1,
            problem.plant_set[b].0
        ),
        None => why,
    });
    if let Some(why) = &unsafe_reason {
        if !request.allow_outside_band {
            let target_lowest = if problem.for_target {
                None
            } else {
                lowest_for_target()?
            };
            return Err(Error::Design(crate::text::export_refusal(
                why,
                lowest,
                problem.for_target,
                target_lowest,
            )));
        }
    }
    let meta = Meta {
        design: d.name.to_string(),
        description: d.describe(kp),
        prefix,
        precision: request.precision,
        tool_version: env!("CARGO_PKG_VERSION").to_string(),
        context: Some(resetshape::export::DesignContext {
            plant: problem
                .plant
                .blocks
                .iter()
                .map(|b| b.name().to_string())
                .collect::<Vec<_>>()
                .join(" * "),
            kappa_max: problem.requirements.kappa_max(),
            pm_band_deg: (
                problem.requirements.pm_min_deg(),
                problem.requirements.pm_max_deg(),
            ),
            sampled: check.clone(),
        }),
    };
    let names = resetshape::export::FileNames::of(&meta.prefix);
    let mut files: Vec<(String, String)> = Vec::new();
    for f in &formats {
        match f {
            ExportFormat::C => {
                let (h, src) = c::render(&ctrl, &meta);
                let golden = resetshape::export::vectors::golden(&ctrl)?;
                files.push((names.header.clone(), h));
                files.push((names.source.clone(), src));
                files.push((
                    names.vectors.clone(),
                    resetshape::export::vectors::csv(&golden),
                ));
                files.push((
                    names.test_program.clone(),
                    c::test_program(&ctrl, &meta, &golden),
                ));
            }
            ExportFormat::Rust => files.push((names.rust.clone(), rust::render(&ctrl, &meta))),
            ExportFormat::Json => files.push((
                names.json.clone(),
                to_json_pretty(&json::controller_json(&ctrl, &system, &meta))?,
            )),
            ExportFormat::Cmsis => {
                let (h, src) = resetshape::export::cmsis::render(&ctrl, &meta);
                files.push((names.cmsis_header.clone(), h));
                files.push((names.cmsis_source.clone(), src));
            }
        }
    }
    files.dedup_by(|a, b| a.0 == b.0);
    let outcome = ExportOutcome {
        plant_model: crate::design::plant_model_use(
            binding.map_or(&problem.plant, |b| &problem.plant_set[b].1),
            &[
                ("fc(1)", d.sweep.fc_hz.nominal),
                ("fc(κ̄)", d.sweep.fc_hz.worst),
            ],
            false,
        ),
        design: d.name.to_string(),
        description: d.describe(kp),
        files: Vec::new(),
        sampled_loop: check,
        lowest_fs_hz: lowest,
        undefined: {
            let mut u = resetshape::undefined::Undefined::default();
            if lowest.is_none() {
                u.note(
                    "lowest_fs_hz",
                    format!(
                        "no sampling rate up to {} Hz keeps every phase margin of the κ grid \
                         in the band: the continuous design is at the edge of its band \
                         (see --pm-tolerance-deg)",
                        resetshape::export::sampled_loop::FS_SEARCH_MAX_HZ
                    ),
                );
            }
            u
        },
        continuous_pm_deg: (d.sweep.pm_deg_min_over_kappa, d.sweep.pm_deg_max_over_kappa),
        pm_band_deg: (
            problem.requirements.pm_min_deg(),
            problem.requirements.pm_max_deg(),
        ),
        designed_for_target: target.is_some(),
        continuous_kp: d.kp,
        sampled_loop_kp: kp,
        default_prewarp_hz: match options.discretisation {
            Discretisation::Tustin { prewarp_hz } if prewarp_defaulted => prewarp_hz,
            _ => None,
        },
        plain_tustin: options.discretisation.is_plain_tustin(),
        unsafe_reason,
        members,
        binding_member: binding,
    };
    files.push(("sampled_loop.json".to_string(), to_json_pretty(&outcome)?));
    // Every file of the export appears together or not at all (`output::OutputSet`).
    let dir = request.out_dir;
    let d = set.dir(dir, "--out")?;
    for (name, text) in &files {
        set.dir_file(&d, name, text.as_bytes())?;
    }
    let outcome = ExportOutcome {
        files: files.iter().map(|(name, _)| dir.join(name)).collect(),
        ..outcome
    };
    if request.text == Text::Printed {
        set.print(&crate::text::export_text(&outcome));
    }
    set.commit()?;
    Ok(outcome)
}
