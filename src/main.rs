//! `resetshape` command line: parses arguments, calls the library, prints.

use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use resetshape::config::{Config, P621_TOML, P621_TUNED_TOML};
use resetshape::design::{design, DesignReport};
use resetshape::error::{Error, Result};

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
    /// Robust linear design (Proposition 1) and, when configured, the CgLp design.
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
        /// Write the HTML report (figures as SVG/PNG, data as CSV) into DIR.
        /// Default without CONFIG: ./resetshape-report
        #[arg(long, value_name = "DIR")]
        report: Option<PathBuf>,
    },
    /// Describing functions (SIDF/HOSIDF) of a reset element on a log grid, as JSON.
    Hosidf {
        /// Corner frequency of the element (Hz); not used by `clegg`.
        #[arg(long, default_value_t = 324.0)]
        fr_hz: f64,
        /// Reset factor γ ∈ [−1, 1].
        #[arg(long, default_value_t = 0.3, allow_negative_numbers = true)]
        gamma: f64,
        /// fore (= gfore), clegg, sore.
        #[arg(long, default_value = "fore")]
        element: String,
        /// Damping of the SORE.
        #[arg(long, default_value_t = 0.7)]
        zeta: f64,
        /// Highest harmonic (odd ones are listed; even ones are zero).
        #[arg(long, default_value_t = 7)]
        harmonics: usize,
        #[arg(long, default_value_t = 1.0)]
        f_min_hz: f64,
        #[arg(long, default_value_t = 10000.0)]
        f_max_hz: f64,
        #[arg(long, default_value_t = 200)]
        points: usize,
        /// Output path, or `-` for standard output.
        #[arg(long, value_name = "PATH|-", default_value = "-")]
        json: String,
    },
    /// Frequency-domain curves (open loop, 𝒮1/𝒮∞/𝒯1/𝒯∞, HOSIDF) as CSV files in DIR.
    Analyze {
        config: Option<PathBuf>,
        #[arg(long, value_name = "DIR")]
        csv: PathBuf,
        #[arg(long, default_value_t = 1.0)]
        f_min_hz: f64,
        #[arg(long, default_value_t = 10000.0)]
        f_max_hz: f64,
        #[arg(long, default_value_t = 1000)]
        points: usize,
        /// Highest harmonic in the pseudo-sensitivity (odd).
        #[arg(long, default_value_t = 21)]
        harmonics: usize,
        /// Time samples per period for the maximum of 𝒮∞.
        #[arg(long, default_value_t = 256)]
        samples_per_period: usize,
        /// Also write `exact_closed_loop.csv`: the CgLp loop's exact periodic steady state
        /// (two resets per period) at every frequency — slower (a few ms per point).
        #[arg(long)]
        exact: bool,
    },
    /// Time-domain comparison (docs/method.md §7): robust linear, CgLp and non-robust linear loops
    /// over κ and the references of `[simulation]` (default: unit step and 100 Hz sine,
    /// κ ∈ {1, 1.3, κ̄}, exact event-located simulation).
    Simulate {
        config: Option<PathBuf>,
        #[arg(long, value_name = "PATH|-")]
        json: Option<String>,
        /// Write the traces (t_s, r, y, e, u) of every case as CSV files into DIR.
        #[arg(long, value_name = "DIR")]
        csv: Option<PathBuf>,
        /// Override `[simulation] fs_hz`: run the sampled digital controller at this rate.
        #[arg(long)]
        fs_hz: Option<f64>,
    },
    /// Hysteresis models of measured loops (docs/method.md §8): fit, and equivalent gain per range.
    Hysteresis {
        #[command(subcommand)]
        command: HysteresisCommand,
    },
    /// Print a built-in configuration as TOML.
    Example {
        /// Name of the example: p621.
        name: String,
    },
}

#[derive(Subcommand)]
enum HysteresisCommand {
    /// Fit a model to loops (CSV with header `t_s,u_v,y_um`, optional `range` column).
    Fit {
        loops: PathBuf,
        /// `pi` (Prandtl–Ishlinskii, invertible) or `bouc-wen`.
        #[arg(long, default_value = "pi")]
        model: String,
        /// Write the fitted model as JSON (for `hysteresis gain`).
        #[arg(long, value_name = "MODEL.json")]
        out: Option<PathBuf>,
        #[arg(long, value_name = "PATH|-")]
        json: Option<String>,
    },
    /// Step responses of the paper's CgLp loop with the hysteretic stage MODEL at the
    /// actuator, for several travels (the paper's "references with different amplitudes").
    Steps {
        model: PathBuf,
        /// Step sizes at the hysteresis input (V), comma separated.
        #[arg(long, value_delimiter = ',', default_value = "0.5,1,2,5,10")]
        travels_v: Vec<f64>,
        /// Also with the model's PI inverse as compensator in front.
        #[arg(long)]
        compensated: bool,
        #[arg(long, value_name = "PATH|-")]
        json: Option<String>,
    },
    /// First-harmonic gain and phase lag for inputs `offset + A·sin(ωt)`, and κ̄.
    Gain {
        model: PathBuf,
        /// Amplitudes A in V, comma separated.
        #[arg(
            long,
            value_delimiter = ',',
            required = true,
            allow_negative_numbers = true
        )]
        amplitudes_v: Vec<f64>,
        #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
        offset_v: f64,
        /// With the model's own inverse in front (what an inverse compensator leaves).
        #[arg(long)]
        compensated: bool,
        #[arg(long, value_name = "PATH|-")]
        json: Option<String>,
    },
}

fn run_hysteresis(cmd: HysteresisCommand) -> Result<()> {
    use resetshape::hysteresis::{fit_command, gain_command, ModelKind};
    let (value, json) = match cmd {
        HysteresisCommand::Fit {
            loops,
            model,
            out,
            json,
        } => {
            let kind = match model.as_str() {
                "pi" => ModelKind::Pi,
                "bouc-wen" | "bouc_wen" => ModelKind::BoucWen,
                other => {
                    return Err(Error::InvalidParameter {
                        field: "model".into(),
                        reason: format!("unknown model `{other}`; use pi or bouc-wen"),
                    })
                }
            };
            (fit_command(&loops, kind, out.as_deref())?, json)
        }
        HysteresisCommand::Steps {
            model,
            travels_v,
            compensated,
            json,
        } => {
            use resetshape::hysteresis::{
                p621_cglp_loop_split, travel_range_steps, FittedModel, TravelRangeOptions,
            };
            let stage = FittedModel::load(&model)?;
            let comp = match (&stage, compensated) {
                (FittedModel::Pi(pi), true) => Some(pi.clone()),
                (_, false) => None,
                (_, true) => {
                    return Err(Error::InvalidParameter {
                        field: "compensated".into(),
                        reason: "only a Prandtl–Ishlinskii model has an analytic inverse".into(),
                    })
                }
            };
            let (lp, pe) = p621_cglp_loop_split()?;
            let steps = travel_range_steps(
                &lp,
                Some(&pe),
                &stage,
                comp.as_ref(),
                &travels_v,
                &TravelRangeOptions::default(),
            )?;
            (serde_json::to_value(&steps).expect("serialises"), json)
        }
        HysteresisCommand::Gain {
            model,
            amplitudes_v,
            offset_v,
            compensated,
            json,
        } => (
            gain_command(&model, &amplitudes_v, offset_v, compensated)?,
            json,
        ),
    };
    let text = serde_json::to_string_pretty(&value).expect("serialises");
    match json {
        Some(path) => write_output(&path, &text),
        None => {
            println!("{text}");
            Ok(())
        }
    }
}

fn main() -> ExitCode {
    // Die quietly on a closed pipe (`resetshape simulate | head`) instead of panicking.
    #[cfg(unix)]
    // SAFETY: restoring the default disposition of SIGPIPE before any thread exists.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = Cli::parse();
    let result = match cli.command.unwrap_or(Command::Design {
        config: None,
        json: None,
        quiet: false,
        report: None,
    }) {
        Command::Design {
            config,
            json,
            quiet,
            report,
        } => {
            let report = report.or_else(|| config.is_none().then(|| "resetshape-report".into()));
            run_design(config.as_deref(), json.as_deref(), quiet, report.as_deref())
        }
        Command::Example { name } => run_example(&name),
        Command::Hysteresis { command } => run_hysteresis(command),
        Command::Simulate {
            config,
            json,
            csv,
            fs_hz,
        } => run_simulate(config.as_deref(), json.as_deref(), csv.as_deref(), fs_hz),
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
        } => run_hosidf(
            &element, fr_hz, gamma, zeta, harmonics, f_min_hz, f_max_hz, points, &json,
        ),
        Command::Analyze {
            config,
            csv,
            f_min_hz,
            f_max_hz,
            points,
            harmonics,
            samples_per_period,
            exact,
        } => run_analyze(
            config.as_deref(),
            &csv,
            (f_min_hz, f_max_hz, points),
            harmonics,
            samples_per_period,
            exact,
        ),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run_example(name: &str) -> Result<()> {
    match name {
        "p621" => {
            print!("{P621_TOML}");
            Ok(())
        }
        "p621-tuned" => {
            print!("{P621_TUNED_TOML}");
            Ok(())
        }
        other => Err(Error::InvalidParameter {
            field: "name".into(),
            reason: format!("unknown example `{other}`; available: p621, p621-tuned"),
        }),
    }
}

fn load(config: Option<&Path>) -> Result<(Config, PathBuf)> {
    match config {
        None => Ok((Config::p621(), PathBuf::from("."))),
        Some(p) => {
            let base = p.parent().map(Path::to_path_buf).unwrap_or_default();
            Ok((Config::from_file(p)?, base))
        }
    }
}

/// Writes `text` to `path` atomically (temporary file, then rename), or to stdout for `-`,
/// so that a failed run never leaves a half-written or truncated file behind.
fn write_output(path: &str, text: &str) -> Result<()> {
    if path == "-" {
        let mut out = std::io::stdout().lock();
        return writeln!(out, "{text}").map_err(|source| Error::Io {
            path: "stdout".into(),
            source,
        });
    }
    let target = Path::new(path);
    let tmp = target.with_extension("tmp-resetshape");
    let io = |source| Error::Io {
        path: path.to_string(),
        source,
    };
    std::fs::write(&tmp, text).map_err(io)?;
    std::fs::rename(&tmp, target).map_err(io)
}

/// A progress bar on a terminal (stderr), hidden when quiet or not a terminal.
fn progress_bar(quiet: bool) -> ProgressBar {
    if quiet || !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::new(0);
    pb.set_style(
        ProgressStyle::with_template("{msg:>18} [{bar:40}] {pos}/{len} evaluations")
            .expect("valid template")
            .progress_chars("=> "),
    );
    pb
}

fn run_design(
    config: Option<&Path>,
    json: Option<&str>,
    quiet: bool,
    report_dir: Option<&Path>,
) -> Result<()> {
    let (cfg, base) = load(config)?;
    let problem = cfg.problem(&base)?;
    let stage = |s: &str| {
        if !quiet && std::io::stderr().is_terminal() {
            eprintln!("resetshape: {s}");
        }
    };
    stage("designing");
    let mut report = design(&problem, &progress_bar(quiet))?;
    // Beside a fixed CgLp, the report shows the tool's own tuned design.
    if report_dir.is_some()
        && matches!(
            problem.cglp,
            Some(resetshape::config::CglpRequest::Fixed { .. })
        )
    {
        stage("tuning a CgLp for comparison");
        report.cglp_tuned_for_comparison =
            resetshape::design::tuned_for_comparison(&problem, &report, &progress_bar(quiet));
    }
    let index = match report_dir {
        Some(dir) => {
            stage("writing the report");
            let rep = resetshape::report::design_report::build(
                &cfg,
                &problem,
                &report,
                report.cglp_tuned_for_comparison.as_ref(),
            )?;
            Some(resetshape::report::html::write_report(&rep, dir)?)
        }
        None => None,
    };
    if let Some(path) = json {
        let text = serde_json::to_string_pretty(&report).expect("report serialises");
        write_output(path, &text)?;
    }
    if json != Some("-") {
        print_report(&report);
    }
    if let Some(index) = index {
        if json == Some("-") {
            eprintln!("report: {}", index.display());
        } else {
            println!();
            println!("report: {}", index.display());
        }
    }
    Ok(())
}

fn print_stability(s: &Option<resetshape::stability::summary::StabilitySummary>) {
    let Some(s) = s else {
        println!("  stability                  not evaluated");
        return;
    };
    let yn = |b: Option<bool>| match b {
        Some(true) => "yes",
        Some(false) => "NO",
        None => "n/a",
    };
    println!(
        "  stability over κ           base-linear stable {}, H_β LMI {}, frequency-domain H_β (θ_N) {}{}",
        yn(Some(s.base_linear_stable)),
        yn(s.h_beta_feasible),
        yn(s.theta_n_certified),
        s.sigma2_max_pct
            .map(|v| format!(", σ₂ ≤ {v:.2} % below fc(1)"))
            .unwrap_or_default()
    );
}

fn print_report(r: &DesignReport) {
    if let Some(h) = &r.uncertainty_from_hysteresis {
        println!(
            "κ̄ from hysteresis loops: {:.4} ({} fit, {}compensated; gains {} µm/V over ranges {:?} V)",
            h.kappa_max,
            h.model,
            if h.compensated { "" } else { "un" },
            h.gains_um_per_v.iter().map(|g| format!("{g:.3}")).collect::<Vec<_>>().join(", "),
            h.ranges_v
        );
        println!();
    }
    let l = &r.linear;
    println!("Robust linear design (Proposition 1)");
    println!(
        "  phase band [fb, fB]        {:9.3} .. {:.3} Hz",
        l.f_b_hz, l.f_upper_hz
    );
    println!("  κ bound, eq. (7)           {:9.4}", l.kappa_bound);
    println!("  KP*, eq. (8)               {:9.5}", l.sweep.kp);
    println!(
        "  fc at κ = 1 / κ̄            {:9.2} / {:.2} Hz",
        l.sweep.fc_hz.nominal, l.sweep.fc_hz.worst
    );
    println!(
        "  PM at κ = 1 / κ̄            {:9.2} / {:.2} deg",
        l.sweep.pm_deg.nominal, l.sweep.pm_deg.worst
    );
    println!(
        "  PM over κ ∈ [1, κ̄]         {:9.2} .. {:.2} deg ({} κ points)",
        l.sweep.pm_deg_min_over_kappa,
        l.sweep.pm_deg_max_over_kappa,
        l.sweep.points.len()
    );
    println!(
        "  mean bandwidth f̄c          {:9.2} Hz  (mean of fc over κ, not eq. 4's ratio)",
        l.sweep.fc_mean_hz
    );
    println!(
        "  robust over the κ grid     {}",
        if l.sweep.robust { "yes" } else { "NO" }
    );
    print_stability(&l.sweep.stability);
    for v in &l.assumption1.violations {
        println!("  warning: Assumption 1: {v}");
    }
    let pct = |a: f64, b: f64| 100.0 * (a / b - 1.0);
    let print_sweep = |title: &str, s: &resetshape::robust_design::KappaSweep| {
        println!("{title}");
        println!("  KP                         {:9.5}", s.kp);
        println!(
            "  fc at κ = 1 / κ̄            {:9.2} / {:.2} Hz   ({:+.1} % / {:+.1} % vs linear)",
            s.fc_hz.nominal,
            s.fc_hz.worst,
            pct(s.fc_hz.nominal, l.sweep.fc_hz.nominal),
            pct(s.fc_hz.worst, l.sweep.fc_hz.worst)
        );
        println!(
            "  PM at κ = 1 / κ̄            {:9.2} / {:.2} deg",
            s.pm_deg.nominal, s.pm_deg.worst
        );
        println!(
            "  PM over κ ∈ [1, κ̄]         {:9.2} .. {:.2} deg",
            s.pm_deg_min_over_kappa, s.pm_deg_max_over_kappa
        );
        println!(
            "  mean bandwidth f̄c          {:9.2} Hz   ({:+.1} % vs linear)",
            s.fc_mean_hz,
            pct(s.fc_mean_hz, l.sweep.fc_mean_hz)
        );
        println!(
            "  robust over the κ grid     {}",
            if s.robust { "yes" } else { "NO" }
        );
        print_stability(&s.stability);
    };
    for (title, c) in [
        ("CgLp", &r.cglp),
        (
            "CgLp by the paper's method (eq. 18-19)",
            &r.cglp_paper_method,
        ),
        (
            "CgLp tuned by resetshape (exact method, paper's settings γm 0.3, ν 1/13, 𝒻M 7 kHz)",
            &r.cglp_tuned_for_comparison,
        ),
    ] {
        if let Some(c) = c {
            println!();
            print_sweep(
                &format!(
                    "{title}: fr {:.1} Hz, ff {:.1} Hz, γ {:.3}, α {:.4} (KP from {})",
                    c.params.fr_hz, c.params.ff_hz, c.params.gamma, c.params.alpha, c.kp_from
                ),
                &c.sweep,
            );
            if let Some(sd) = &c.sidf {
                println!(
                    "  SIDF of the CgLp            lead ≤ {:.2}° (at {:.0} Hz), {:.2}° / {:.2}° at fc(1) / fc(κ̄); gain {:.2} … {:.2} dB below ff",
                    sd.max_phase_lead_deg,
                    sd.max_phase_lead_f_hz,
                    sd.phase_lead_at_fc_deg.nominal,
                    sd.phase_lead_at_fc_deg.worst,
                    sd.gain_db_min,
                    sd.gain_db_max
                );
            }
            if let (Some(a), Some(n)) = (&c.active_constraints, c.evaluations) {
                println!(
                    "  active constraints         {}",
                    if a.is_empty() {
                        "none".into()
                    } else {
                        a.join(", ")
                    }
                );
                println!("  evaluations                {n}");
            }
        }
    }
    if let Some(n) = &r.nonrobust_linear {
        println!();
        print_sweep("Non-robust linear (KP puts fc(1) at the CgLp's)", n);
    }
    if let Some(c) = &r.complex_order {
        println!();
        println!(
            "Ideal complex-order element, Theorem 1 (best γ̃ {:.3}, f̃r {:.1} Hz)",
            c.best.gamma, c.best.fr_hz
        );
        println!(
            "  fc at κ = 1 / κ̄            {:9.2} / {:.2} Hz, mean {:.2} Hz",
            c.best.fc_hz.nominal, c.best.fc_hz.worst, c.best.fc_mean_hz
        );
        if let Some(a) = &c.at_cglp {
            println!(
                "  at the CgLp's γ, fr        {:9.2} / {:.2} Hz, mean {:.2} Hz{}",
                a.fc_hz.nominal,
                a.fc_hz.worst,
                a.fc_mean_hz,
                if a.robust { "" } else { " (not robust)" }
            );
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn run_hosidf(
    element: &str,
    fr_hz: f64,
    gamma: f64,
    zeta: f64,
    harmonics: usize,
    f_min_hz: f64,
    f_max_hz: f64,
    points: usize,
    json: &str,
) -> Result<()> {
    use resetshape::reset::ResetElement;
    let el = match element {
        "fore" | "gfore" => ResetElement::fore(fr_hz, gamma)?,
        "clegg" => ResetElement::clegg(),
        "sore" => ResetElement::sore(fr_hz, zeta, gamma)?,
        other => {
            return Err(Error::InvalidParameter {
                field: "element".into(),
                reason: format!("unknown element `{other}`; available: fore, gfore, clegg, sore"),
            })
        }
    };
    if harmonics == 0 {
        return Err(Error::InvalidParameter {
            field: "harmonics".into(),
            reason: "must be >= 1".into(),
        });
    }
    let grid = resetshape::margins::FrequencyGrid::log_hz(f_min_hz, f_max_hz, points)?;
    let mut re = vec![Vec::new(); harmonics];
    let mut im = vec![Vec::new(); harmonics];
    for &w in &grid.omega {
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
        "element": el.name,
        "f_hz": grid.f_hz(),
        "harmonics": list,
        "note": "odd harmonics only; even harmonics of a zero-crossing reset element are zero",
    });
    write_output(json, &serde_json::to_string(&out).expect("serialises"))
}

fn run_analyze(
    config: Option<&Path>,
    dir: &Path,
    (f_min_hz, f_max_hz, points): (f64, f64, usize),
    harmonics: usize,
    samples_per_period: usize,
    exact: bool,
) -> Result<()> {
    use resetshape::curves::{
        closed_loop_csv, exact_closed_loop_csv, hosidf_csv, open_loop_csv, NamedLoop,
    };
    let (cfg, base) = load(config)?;
    let problem = cfg.problem(&base)?;
    let report = design(&problem, &ProgressBar::hidden())?;
    let grid = resetshape::margins::FrequencyGrid::log_hz(f_min_hz, f_max_hz, points)?;
    let settings =
        resetshape::pseudo_sensitivity::HarmonicSettings::new(harmonics, samples_per_period)?;
    let shape = problem.linear_shape();
    let mut loops = vec![NamedLoop {
        name: "robust_linear",
        chain: shape.clone(),
        kp: report.linear.sweep.kp,
    }];
    let mut files: Vec<(&str, String)> = Vec::new();
    if let Some(c) = &report.cglp {
        loops.push(NamedLoop {
            name: "cglp",
            chain: c.chain(&shape)?,
            kp: c.sweep.kp,
        });
        files.push((
            "hosidf.csv",
            hosidf_csv(&c.params.fore()?, &grid, harmonics)?,
        ));
    }
    if let Some(n) = &report.nonrobust_linear {
        loops.push(NamedLoop {
            name: "nonrobust_linear",
            chain: shape.clone(),
            kp: n.kp,
        });
    }
    let kappas = [1.0, problem.requirements.kappa_max];
    files.push(("open_loop.csv", open_loop_csv(&loops, &kappas, &grid)?));
    let (sens, pseudo) = closed_loop_csv(&loops, &kappas, &grid, &settings)?;
    if exact {
        files.push((
            "exact_closed_loop.csv",
            exact_closed_loop_csv(&loops, &kappas, &grid, &settings)?,
        ));
    }
    files.push(("sensitivity.csv", sens));
    files.push(("pseudo_sensitivity.csv", pseudo));
    // Everything is computed before anything is written.
    std::fs::create_dir_all(dir).map_err(|source| Error::Io {
        path: dir.display().to_string(),
        source,
    })?;
    for (name, text) in &files {
        write_output(&dir.join(name).display().to_string(), text)?;
    }
    println!(
        "wrote {} files to {} ({} points, {:.0}–{:.0} Hz, κ = 1 and {}, harmonics up to {}, {} samples per period)",
        files.len(),
        dir.display(),
        points,
        f_min_hz,
        f_max_hz,
        problem.requirements.kappa_max,
        harmonics,
        samples_per_period
    );
    Ok(())
}

fn run_simulate(
    config: Option<&Path>,
    json: Option<&str>,
    csv: Option<&Path>,
    fs_hz: Option<f64>,
) -> Result<()> {
    let (cfg, base) = load(config)?;
    let mut problem = cfg.problem(&base)?;
    if let Some(fs) = fs_hz {
        problem.simulation.fs_hz = Some(fs);
        problem.simulation.validate(&base)?;
    }
    let report = design(&problem, &ProgressBar::hidden())?;
    let cmp = resetshape::time_response::compare(&problem, &report, &problem.simulation)?;
    if let Some(dir) = csv {
        std::fs::create_dir_all(dir).map_err(|source| Error::Io {
            path: dir.display().to_string(),
            source,
        })?;
        for c in &cmp.cases {
            let name: String = format!("{}_k{}_{}", c.controller, c.kappa, c.reference)
                .chars()
                .map(|ch| {
                    if ch.is_ascii_alphanumeric() || ch == '.' || ch == '_' {
                        ch
                    } else {
                        '_'
                    }
                })
                .collect();
            let path = dir.join(format!("{name}.csv"));
            write_output(
                &path.display().to_string(),
                &resetshape::time_response::trace_csv(&c.trajectory),
            )?;
        }
    }
    if let Some(path) = json {
        write_output(
            path,
            &serde_json::to_string_pretty(&cmp).expect("serialises"),
        )?;
        if path == "-" {
            return Ok(());
        }
    }
    println!(
        "Time-domain comparison ({} simulation{}, {} s)",
        cmp.method,
        cmp.fs_hz.map(|f| format!(" at {f} Hz")).unwrap_or_default(),
        cmp.duration_s
    );
    println!(
        "{:<17} {:>7} {:<22} {:>9} {:>9} {:>9} {:>10} {:>6}",
        "controller", "κ", "reference", "OS %", "rise ms", "settle ms", "IAE", "resets"
    );
    let opt = |x: Option<f64>, k: f64| x.map(|v| format!("{:.3}", v * k)).unwrap_or("–".into());
    for c in &cmp.cases {
        println!(
            "{:<17} {:>7.4} {:<22} {:>9} {:>9} {:>9} {:>10} {:>6}{}",
            c.controller,
            c.kappa,
            c.reference,
            opt(c.overshoot_pct, 1.0),
            opt(c.rise_time_s, 1e3),
            opt(c.settling_time_s, 1e3),
            c.iae.map(|v| format!("{v:.3e}")).unwrap_or("–".into()),
            c.resets,
            match c.outcome {
                resetshape::simulation::Outcome::Completed => String::new(),
                resetshape::simulation::Outcome::Unstable { t_s } =>
                    format!("  UNSTABLE at {t_s:.4} s"),
            }
        );
        if let Some(d) = c.df_check {
            println!(
                "{:>49} DF check: |e1| vs |S1|·A {:+.2} %, peak |e| vs |S∞|·A {:+.2} % ({} periods)",
                "",
                100.0 * d.first_harmonic_rel_dev,
                100.0 * d.peak_rel_dev,
                d.periods
            );
        }
    }
    Ok(())
}
