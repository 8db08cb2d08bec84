//! `resetshape` command line: parses arguments, calls the library
//! ([`resetshape_app::commands`]), prints. The progress bar is drawn here.

use clap::builder::{PossibleValue, TypedValueParser};
use clap::error::{ContextKind, ContextValue, ErrorKind};
use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use std::io::{IsTerminal, Write};
use std::marker::PhantomData;
use std::path::PathBuf;
use std::process::ExitCode;

use resetshape::error::{Error, Result};
use resetshape::export::Precision;
use resetshape::hysteresis::ModelKind;
use resetshape::progress::Progress;
use resetshape_app::choice::{Choice, DiscretisationKind};
use resetshape_app::commands::{
    self, AnalyzeRequest, AnalyzeSettings, DesignRequest, ElementKind, Example, ExportFormat,
    ExportRequest, ExportedLoop, HosidfRequest, SimulateRequest, VerifyRequest,
};
use resetshape_app::output::Text;
use resetshape_app::serve::{self, ServeRequest};

/// The command line's parser of a named choice: the names come from the application's
/// list ([`Choice`]), so `--help` and the error list them as every other shell does.
#[derive(Clone)]
struct ChoiceParser<T>(PhantomData<T>);

fn choice<T: Choice>() -> ChoiceParser<T> {
    ChoiceParser(PhantomData)
}

impl<T: Choice> TypedValueParser for ChoiceParser<T> {
    type Value = T;

    fn parse_ref(
        &self,
        cmd: &clap::Command,
        arg: Option<&clap::Arg>,
        value: &std::ffi::OsStr,
    ) -> std::result::Result<T, clap::Error> {
        let text = value.to_string_lossy();
        T::parse("", &text).map_err(|_| {
            let mut e = clap::Error::new(ErrorKind::InvalidValue).with_cmd(cmd);
            if let Some(arg) = arg {
                // A flag with another spelling is named in both: the user's is one of them.
                let also: Vec<String> = arg
                    .get_all_aliases()
                    .unwrap_or_default()
                    .iter()
                    .map(|a| format!(" (or --{a})"))
                    .collect();
                e.insert(
                    ContextKind::InvalidArg,
                    ContextValue::String(format!("{arg}{}", also.concat())),
                );
            }
            e.insert(
                ContextKind::InvalidValue,
                ContextValue::String(text.into_owned()),
            );
            e.insert(
                ContextKind::ValidValue,
                ContextValue::Strings(T::names().iter().map(|n| n.to_string()).collect()),
            );
            e
        })
    }

    fn possible_values(&self) -> Option<Box<dyn Iterator<Item = PossibleValue> + '_>> {
        Some(Box::new(T::names().into_iter().map(PossibleValue::new)))
    }
}

#[derive(Parser)]
#[command(
    name = "resetshape",
    version,
    about = "Robust reset (CgLp) control design for piezo nano-positioners"
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Robust linear design (Proposition 1) and, when configured, the CgLp (`[cglp]`) or
    /// general reset loop (`[reset]`) design.
    /// Without CONFIG: the built-in P-621 configuration of the paper.
    Design {
        /// TOML configuration (see `resetshape example p621`).
        config: Option<PathBuf>,
        /// Write the results as JSON to PATH, or to standard output with `-`.
        #[arg(long, value_name = "PATH|-")]
        json: Option<String>,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
        /// Write the HTML report (figures as SVG, data as CSV) into DIR.
        /// Default without CONFIG: ./resetshape-report
        #[arg(long, value_name = "DIR")]
        report: Option<PathBuf>,
        /// Also write every figure of the report as PNG (1900 px wide; about 0.25 s more).
        #[arg(long)]
        png: bool,
        /// Write the design as a fixed configuration to FILE: the tuned CgLp's parameters
        /// filled in (`mode = "fixed"`), or the `[reset]` loop's KP as `[reset] kp`, the rest
        /// of the configuration kept.
        #[arg(long, value_name = "FILE")]
        save_config: Option<PathBuf>,
    },
    /// Describing functions (SIDF/HOSIDF) of a reset element on a log grid, as JSON.
    Hosidf {
        /// Corner frequency of the element (Hz); not used by `clegg`.
        #[arg(long, default_value_t = HosidfRequest::DEFAULT.fr_hz, allow_hyphen_values = true)]
        fr_hz: f64,
        /// Reset factor γ ∈ [−1, 1].
        #[arg(long, default_value_t = HosidfRequest::DEFAULT.gamma, allow_hyphen_values = true)]
        gamma: f64,
        /// The reset element (gfore = fore).
        #[arg(long, value_parser = choice::<ElementKind>(), default_value = HosidfRequest::DEFAULT.element.name())]
        element: ElementKind,
        /// Damping of the SORE.
        #[arg(long, default_value_t = HosidfRequest::DEFAULT.zeta, allow_hyphen_values = true)]
        zeta: f64,
        /// Highest harmonic (odd ones are listed; even ones are zero).
        #[arg(long, default_value_t = HosidfRequest::DEFAULT.harmonics)]
        harmonics: usize,
        #[arg(long, default_value_t = HosidfRequest::DEFAULT.f_min_hz, allow_hyphen_values = true)]
        f_min_hz: f64,
        #[arg(long, default_value_t = HosidfRequest::DEFAULT.f_max_hz, allow_hyphen_values = true)]
        f_max_hz: f64,
        #[arg(long, default_value_t = HosidfRequest::DEFAULT.points)]
        points: usize,
        /// Output path, or `-` for standard output.
        #[arg(long, value_name = "PATH|-", default_value = HosidfRequest::DEFAULT.json)]
        json: String,
    },
    /// Frequency-domain curves (open loop, 𝒮1/𝒮∞/𝒯1/𝒯∞, HOSIDF) as CSV files in DIR.
    Analyze {
        config: Option<PathBuf>,
        #[arg(long, value_name = "DIR")]
        csv: PathBuf,
        /// Lowest frequency (Hz). Default: `[analysis] f_min_hz`, or the FRF data's range.
        #[arg(long)]
        f_min_hz: Option<f64>,
        /// Highest frequency (Hz). Default: `[analysis] f_max_hz`, or the FRF data's range.
        #[arg(long)]
        f_max_hz: Option<f64>,
        #[arg(long, default_value_t = AnalyzeSettings::DEFAULT.points)]
        points: usize,
        /// Highest harmonic in the pseudo-sensitivity (odd).
        #[arg(long, default_value_t = AnalyzeSettings::DEFAULT.harmonics)]
        harmonics: usize,
        /// Time samples per period for the maximum of 𝒮∞.
        #[arg(long, default_value_t = AnalyzeSettings::DEFAULT.samples_per_period)]
        samples_per_period: usize,
        /// Also write `exact_closed_loop.csv`: the reset loop's exact periodic steady state
        /// (two resets per period) at every frequency — slower (a few ms per point).
        #[arg(long)]
        exact: bool,
    },
    /// Time-domain comparison (docs/method.md §7): robust linear, reset (CgLp or `[reset]`) and non-robust linear loops
    /// over κ and the references of `[simulation]` (default: unit step and 100 Hz sine,
    /// κ ∈ {1, 1.3, κ̄}, exact event-located simulation).
    Simulate {
        config: Option<PathBuf>,
        #[arg(long, value_name = "PATH|-")]
        json: Option<String>,
        /// Write the traces (t_s, r, y, e, u) of every case as CSV files into DIR.
        #[arg(long, value_name = "DIR")]
        csv: Option<PathBuf>,
        /// Override `[simulation] fs_hz`: run the sampled digital controller at this rate (Hz).
        #[arg(long)]
        fs_hz: Option<f64>,
        /// Override `[simulation] duration_s`: the length of every run (s; default 0.03).
        #[arg(long, value_name = "S", allow_hyphen_values = true)]
        duration_s: Option<f64>,
        /// Override `[simulation] kappas`: the plant-gain factors κ simulated, comma
        /// separated (dimensionless, > 0; default 1, 1.3, κ̄).
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        kappas: Option<Vec<f64>>,
        /// Override `[simulation] member`: on a set of measured plants, the member (1-based)
        /// whose fitted model is simulated (default: the member that binds the set).
        #[arg(long, value_name = "N")]
        member: Option<usize>,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
    },
    /// The designed controller (e → u) discretised at --fs-hz, as C99, no_std Rust and JSON
    /// in DIR, with the phase margins of the sampled loop over κ.
    Export {
        /// TOML configuration (default: the built-in P-621 one).
        config: Option<PathBuf>,
        /// Sampling rate of the controller (Hz), in (0, 1e7] (default: `[implementation]
        /// fs_hz`).
        #[arg(long)]
        fs_hz: Option<f64>,
        /// Output folder (created if missing).
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
        /// Discretisation (default: `[simulation] discretisation`, else tustin). Also
        /// spelled --discretization.
        #[arg(long, alias = "discretization", value_parser = choice::<DiscretisationKind>())]
        discretisation: Option<DiscretisationKind>,
        /// Tustin pre-warping frequency (Hz, below fs/2; 0: plain Tustin, no pre-warping;
        /// default `prewarp_hz` of `[implementation]` or `[simulation]`, else the
        /// controller's most lightly damped pair, ζ < 0.3, if it has one).
        #[arg(long)]
        prewarp_hz: Option<f64>,
        /// Which designed loop: cglp (the configured CgLp, or the `[reset]` loop),
        /// robust-linear (Proposition 1), cglp-tuned (the tool's own tuned CgLp) or reset.
        #[arg(long, value_parser = choice::<ExportedLoop>(), default_value = ExportRequest::DEFAULT_CONTROLLER.name())]
        controller: ExportedLoop,
        /// Files to write (comma-separated; default: c, rust, json; cmsis on request).
        #[arg(long, value_parser = choice::<ExportFormat>(), value_delimiter = ',')]
        format: Option<Vec<ExportFormat>>,
        /// Arithmetic of the generated code.
        #[arg(long, value_parser = choice::<Precision>(), default_value = ExportRequest::DEFAULT_PRECISION.name())]
        precision: Precision,
        /// Prefix of the C functions and types.
        #[arg(long, default_value = ExportRequest::DEFAULT_PREFIX)]
        prefix: String,
        /// Command sent after a non-finite error (default: hold the last command).
        #[arg(long, allow_hyphen_values = true)]
        safe_output: Option<f64>,
        /// Reset band δ ≥ 0 (units of the reset input): reset only when the trigger leaves ±δ.
        #[arg(long, default_value_t = ExportRequest::DEFAULT_RESET_BAND, allow_hyphen_values = true)]
        reset_band: f64,
        /// Tolerance (deg) on the phase-margin band in the sampled-loop check.
        #[arg(long, default_value_t = ExportRequest::DEFAULT_PM_TOLERANCE_DEG, allow_hyphen_values = true)]
        pm_tolerance_deg: f64,
        /// Write the controller even when its sampled loop leaves the phase-margin band
        /// (or is unstable) or the rate is below 10 samples per cross-over; without it
        /// such an export exits 1 and writes nothing.
        #[arg(long)]
        allow_outside_band: bool,
        /// No progress bar (tuning with --controller cglp-tuned).
        #[arg(long)]
        quiet: bool,
    },
    /// Every designed loop (robust linear, the CgLp or `[reset]` loop, tuned CgLp) run with the hysteretic stage
    /// MODEL in the loop over travels, against what the design's κ interval promised, and
    /// the smallest κ̄ whose design keeps its promise (docs/method.md §8).
    Verify {
        /// TOML configuration (default: the built-in P-621 one).
        config: Option<PathBuf>,
        /// The stage: a model saved by `hysteresis fit`, or a generating model's parameters.
        #[arg(long, value_name = "MODEL.json")]
        hysteresis: PathBuf,
        /// Travels at the stage input (V), comma separated (default 0.5,1,2,5,7.5,10).
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        travels_v: Option<Vec<f64>>,
        /// With a PI inverse in front of the stage (of --compensator, else of MODEL).
        #[arg(long)]
        compensated: bool,
        /// The PI model whose inverse compensates (e.g. a fit, when MODEL is the truth).
        #[arg(long, value_name = "PI.json")]
        compensator: Option<PathBuf>,
        /// Frequency of the sine references (Hz).
        #[arg(long)]
        sine_hz: Option<f64>,
        /// Do not search the recommended κ̄.
        #[arg(long)]
        no_recommend: bool,
        /// On a set of measured plants, the one member (1-based) verified (default: every
        /// member).
        #[arg(long)]
        member: Option<usize>,
        #[arg(long, value_name = "PATH|-")]
        json: Option<String>,
        /// Write the HTML report (overshoot over travel against the band) into DIR.
        #[arg(long, value_name = "DIR")]
        report: Option<PathBuf>,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
    },
    /// Hysteresis models of measured loops (docs/method.md §8): fit, and equivalent gain per range.
    Hysteresis {
        #[command(subcommand)]
        command: HysteresisCommand,
    },
    /// The interactive designer in the browser: a local web server on 127.0.0.1; prints
    /// the URL with its access token (`http://127.0.0.1:PORT/?token=TOKEN`) and serves
    /// until stopped (Ctrl-C). Without CONFIG: the built-in P-621 configuration.
    Serve {
        /// TOML configuration the designer starts from.
        config: Option<PathBuf>,
        /// Port on 127.0.0.1 (0: a free one).
        #[arg(long, default_value_t = ServeRequest::default().port)]
        port: u16,
    },
    /// Print a built-in configuration as TOML.
    Example {
        /// Name of the example.
        #[arg(value_parser = choice::<Example>())]
        name: Example,
    },
}

#[derive(Subcommand)]
enum HysteresisCommand {
    /// Fit a model to loops (CSV with header `t_s,u_v,y_um`, optional `range` column);
    /// prints the fit errors per loop (the report as JSON with --json).
    Fit {
        loops: PathBuf,
        /// Prandtl–Ishlinskii (invertible) or Bouc–Wen.
        #[arg(long, value_parser = choice::<ModelKind>(), default_value = ModelKind::Pi.name())]
        model: ModelKind,
        /// Play operators of the PI fit (default: chosen from the data, thresholds at most
        /// 1/16 of the smallest loop amplitude apart; finer plays resolve smaller motions).
        #[arg(long, value_name = "N")]
        plays: Option<usize>,
        /// Write the fitted model as JSON (for `hysteresis gain`).
        #[arg(long, value_name = "MODEL.json")]
        out: Option<PathBuf>,
        /// Write the report as JSON to PATH, or to standard output with `-` (which then
        /// replaces the table).
        #[arg(long, value_name = "PATH|-")]
        json: Option<String>,
    },
    /// Step responses of the reset loop (CgLp or `[reset]`) designed from CONFIG (default: the built-in P-621
    /// configuration) with the hysteretic stage MODEL at the actuator, for several travels
    /// (the paper's "references with different amplitudes"); prints a table (the runs as
    /// JSON with --json).
    Steps {
        model: PathBuf,
        /// TOML configuration with a `[cglp]` section.
        config: Option<PathBuf>,
        /// Step sizes at the hysteresis input (V), comma separated (default 0.5,1,2,5,10).
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        travels_v: Option<Vec<f64>>,
        /// Also with the model's PI inverse as compensator in front.
        #[arg(long)]
        compensated: bool,
        /// Write the report as JSON to PATH, or to standard output with `-` (which then
        /// replaces the table).
        #[arg(long, value_name = "PATH|-")]
        json: Option<String>,
    },
    /// First-harmonic gain and phase lag for inputs `offset + A·sin(ωt)`, and κ̄; prints a
    /// table (the report as JSON with --json).
    Gain {
        model: PathBuf,
        /// Amplitudes A in V, comma separated.
        #[arg(
            long,
            value_delimiter = ',',
            required = true,
            allow_hyphen_values = true
        )]
        amplitudes_v: Vec<f64>,
        #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
        offset_v: f64,
        /// With the model's own inverse in front (what an inverse compensator leaves).
        #[arg(long)]
        compensated: bool,
        /// Write the report as JSON to PATH, or to standard output with `-` (which then
        /// replaces the table).
        #[arg(long, value_name = "PATH|-")]
        json: Option<String>,
    },
}

/// The terminal progress bar (stderr), hidden when quiet or not a terminal.
struct Bar(ProgressBar);

impl Bar {
    /// A bar counting tuning evaluations.
    fn new(quiet: bool) -> Self {
        Self::counting("evaluations", quiet)
    }

    /// A bar counting simulated cases.
    fn cases(quiet: bool) -> Self {
        Self::counting("cases", quiet)
    }

    fn counting(unit: &str, quiet: bool) -> Self {
        if quiet || !std::io::stderr().is_terminal() {
            return Self(ProgressBar::hidden());
        }
        let pb = ProgressBar::new(0);
        pb.set_style(
            ProgressStyle::with_template(&format!(
                "{{msg:>18}} [{{bar:40}}] {{pos}}/{{len}} {unit}"
            ))
            .expect("valid template")
            .progress_chars("=> "),
        );
        Self(pb)
    }
}

impl Progress for Bar {
    fn start(&self, total: u64) {
        self.0.set_length(total);
        self.0.set_position(0);
    }
    fn stage(&self, name: &str) {
        self.0.set_message(name.to_string());
    }
    fn advance(&self, n: u64) {
        self.0.inc(n);
    }
    fn finish(&self) {
        self.0.finish_and_clear();
    }
}

fn main() -> ExitCode {
    // Usage errors exit with 1 like every other error (clap's default is 2); --help and
    // --version print to stdout and exit 0.
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let _ = e.print();
            return if e.use_stderr() {
                ExitCode::FAILURE
            } else {
                ExitCode::SUCCESS
            };
        }
    };
    let command = cli.command.unwrap_or(Command::Design {
        config: None,
        json: None,
        quiet: false,
        report: None,
        png: false,
        save_config: None,
    });
    match run(command) {
        Ok(()) => ExitCode::SUCCESS,
        // The reader of our standard output went away (`resetshape simulate | head`):
        // nothing is wrong with the run, and there is nobody left to tell.
        Err(Error::Io { path, source })
            if path == STDOUT && source.kind() == std::io::ErrorKind::BrokenPipe =>
        {
            ExitCode::SUCCESS
        }
        Err(e) => {
            // A closed or full standard error cannot be reported anywhere: ignored.
            let _ = writeln!(std::io::stderr(), "error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// The name standard output has in errors (as in [`resetshape_app::output::OutputSet`]).
const STDOUT: &str = "stdout";

/// Writes `text` to standard output and flushes it; a full disk or a closed pipe is an
/// error (`print!` would panic).
fn out(text: &str) -> Result<()> {
    let mut o = std::io::stdout().lock();
    o.write_all(text.as_bytes())
        .and_then(|()| o.flush())
        .map_err(|source| Error::Io {
            path: STDOUT.into(),
            source,
        })
}

fn run(command: Command) -> Result<()> {
    match command {
        Command::Design {
            config,
            json,
            quiet,
            report,
            png,
            save_config,
        } => {
            let chatty = !quiet && std::io::stderr().is_terminal();
            let request = DesignRequest {
                config: config.as_deref(),
                json: json.as_deref(),
                report_dir: report.as_deref(),
                png,
                save_config: save_config.as_deref(),
            };
            let report = commands::run_design(&request, &Bar::new(quiet), &mut |stage| {
                if chatty {
                    let _ = writeln!(std::io::stderr(), "resetshape: {stage}");
                }
            })?;
            // The tables and the report path were printed by `run_design` (with its
            // outputs, all or nothing); with the JSON on stdout the path goes to stderr.
            if let (Some(index), Some("-")) = (report.report_index, json.as_deref()) {
                let _ = writeln!(std::io::stderr(), "report: {}", index.display());
            }
            Ok(())
        }
        Command::Example { name } => out(commands::example_toml(name)),
        Command::Serve { config, port } => serve::run_serve(
            &ServeRequest {
                config: config.as_deref(),
                port,
            },
            &mut |url| out(&format!("{url}\n")),
        ),
        Command::Simulate {
            config,
            json,
            csv,
            fs_hz,
            duration_s,
            kappas,
            member,
            quiet,
        } => commands::run_simulate_with_progress(
            &SimulateRequest {
                config: config.as_deref(),
                json: json.as_deref(),
                csv_dir: csv.as_deref(),
                fs_hz,
                duration_s,
                kappas,
                member,
                text: Text::Printed,
            },
            &Bar::cases(quiet),
        )
        .map(drop),
        Command::Export {
            config,
            fs_hz,
            out: out_dir,
            discretisation,
            prewarp_hz,
            controller,
            format,
            precision,
            prefix,
            safe_output,
            reset_band,
            pm_tolerance_deg,
            allow_outside_band,
            quiet,
        } => commands::run_export(
            &ExportRequest {
                config: config.as_deref(),
                out_dir: &out_dir,
                fs_hz,
                discretisation,
                prewarp_hz,
                controller,
                formats: format,
                precision,
                prefix: &prefix,
                safe_output,
                reset_band,
                pm_tolerance_deg,
                allow_outside_band,
                text: Text::Printed,
            },
            &Bar::new(quiet),
        )
        .map(drop),
        Command::Hosidf {
            fr_hz,
            gamma,
            element,
            zeta,
            harmonics,
            f_min_hz,
            f_max_hz,
            points,
            json,
        } => commands::run_hosidf(&HosidfRequest {
            element,
            fr_hz,
            gamma,
            zeta,
            harmonics,
            f_min_hz,
            f_max_hz,
            points,
            json: &json,
        }),
        Command::Analyze {
            config,
            csv,
            f_min_hz,
            f_max_hz,
            points,
            harmonics,
            samples_per_period,
            exact,
        } => commands::run_analyze(&AnalyzeRequest {
            config: config.as_deref(),
            csv_dir: &csv,
            settings: AnalyzeSettings {
                f_min_hz,
                f_max_hz,
                points,
                harmonics,
                samples_per_period,
                exact,
            },
            text: Text::Printed,
        })
        .map(drop),
        Command::Verify {
            config,
            hysteresis,
            travels_v,
            compensated,
            compensator,
            sine_hz,
            no_recommend,
            member,
            json,
            report,
            quiet,
        } => commands::run_verify(
            &VerifyRequest {
                config: config.as_deref(),
                model: &hysteresis,
                travels_v,
                compensated,
                compensator: compensator.as_deref(),
                sine_hz,
                no_recommend,
                member,
                json: json.as_deref(),
                report_dir: report.as_deref(),
                text: Text::Printed,
            },
            &Bar::cases(quiet),
        )
        .map(drop),
        Command::Hysteresis { command } => {
            match command {
                HysteresisCommand::Fit {
                    loops,
                    model,
                    plays,
                    out,
                    json,
                } => commands::run_hysteresis_fit_to(
                    &loops,
                    model,
                    plays,
                    out.as_deref(),
                    json.as_deref(),
                    Text::Printed,
                )
                .map(drop)?,
                HysteresisCommand::Steps {
                    model,
                    config,
                    travels_v,
                    compensated,
                    json,
                } => commands::run_hysteresis_steps(
                    &model,
                    config.as_deref(),
                    travels_v.as_deref(),
                    compensated,
                    json.as_deref(),
                    Text::Printed,
                )
                .map(drop)?,
                HysteresisCommand::Gain {
                    model,
                    amplitudes_v,
                    offset_v,
                    compensated,
                    json,
                } => commands::run_hysteresis_gain_to(
                    &model,
                    &amplitudes_v,
                    offset_v,
                    compensated,
                    json.as_deref(),
                    Text::Printed,
                )
                .map(drop)?,
            };
            Ok(())
        }
    }
}
