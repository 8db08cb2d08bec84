//! `resetshape` command line: parses arguments, calls the library, prints.

use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use std::io::Write;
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
    },
    /// Print a built-in configuration as TOML.
    Example {
        /// Name of the example: p621.
        name: String,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command.unwrap_or(Command::Design {
        config: None,
        json: None,
        quiet: false,
    }) {
        Command::Design {
            config,
            json,
            quiet,
        } => run_design(config.as_deref(), json.as_deref(), quiet),
        Command::Example { name } => run_example(&name),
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
    use std::io::IsTerminal;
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

fn run_design(config: Option<&Path>, json: Option<&str>, quiet: bool) -> Result<()> {
    let (cfg, base) = load(config)?;
    let problem = cfg.problem(&base)?;
    let report = design(&problem, &progress_bar(quiet))?;
    if let Some(path) = json {
        let text = serde_json::to_string_pretty(&report).expect("report serialises");
        write_output(path, &text)?;
        if path == "-" {
            return Ok(());
        }
    }
    print_report(&report);
    Ok(())
}

fn print_report(r: &DesignReport) {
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
    };
    for (title, c) in [
        ("CgLp", &r.cglp),
        (
            "CgLp by the paper's method (eq. 18-19)",
            &r.cglp_paper_method,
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
