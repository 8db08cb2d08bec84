//! `resetshape` command line: parses arguments, calls the library, prints.

use clap::{Parser, Subcommand};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use resetshape::config::{Config, P621_TOML};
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
    }) {
        Command::Design { config, json } => run_design(config.as_deref(), json.as_deref()),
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
        other => Err(Error::InvalidParameter {
            field: "name".into(),
            reason: format!("unknown example `{other}`; available: p621"),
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

fn run_design(config: Option<&Path>, json: Option<&str>) -> Result<()> {
    let (cfg, base) = load(config)?;
    let problem = cfg.problem(&base)?;
    let report = design(&problem)?;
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
}
