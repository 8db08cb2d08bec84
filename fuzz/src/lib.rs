//! Fuzz targets of the `resetshape` command line, one per input surface (configuration,
//! flags, model files, data files, output paths): each generates inputs from a seed,
//! runs the built binary on every one in a fresh temporary folder, and checks what the
//! issue asks of every input — an answer within seconds (a timeout, a memory limit), exit
//! 0, 1 or 2 and never a panic or a signal, an error naming the key or flag the mutation
//! touched, no file left by a failed run and no input, FIFO or user's file replaced, and no
//! NaN, `null`, infinity or absurd value in an output; exported C and Rust must compile.
//! `docs/fuzzing.md` describes the targets and lists what they found.

pub mod known;
pub mod rng;
pub mod run;
pub mod targets;

pub use run::{run_case, Case, Finding, Kind, Outcome, Runner};
pub use targets::{generate, repo_root, runner, Corpus, TARGETS};

use std::time::{Duration, Instant};

/// A case that found something.
#[derive(Debug)]
pub struct Hit {
    pub index: u64,
    pub case: Case,
    pub outcome: Outcome,
}

/// What a run of one target tried and found.
#[derive(Debug, Default)]
pub struct Report {
    pub target: String,
    pub tried: u64,
    pub succeeded: u64,
    pub failed_cleanly: u64,
    pub hits: Vec<Hit>,
    pub elapsed: Duration,
}

/// Runs `target` from case `first` on, until `max_inputs` cases or `budget` have passed
/// (whichever comes first; every case is bounded by the runner's timeout).
#[allow(clippy::too_many_arguments)] // each is one knob of a run, named at the call
pub fn fuzz(
    r: &Runner,
    c: &Corpus,
    target: &str,
    seed: u64,
    first: u64,
    max_inputs: u64,
    budget: Duration,
    mut progress: impl FnMut(u64, &Case, &Outcome),
) -> Report {
    let start = Instant::now();
    let mut rep = Report {
        target: target.into(),
        ..Report::default()
    };
    let mut i = first;
    while rep.tried < max_inputs && start.elapsed() < budget {
        let case = generate(c, target, seed, i);
        let out = run_case(r, &case);
        rep.tried += 1;
        match out.code {
            Some(0) => rep.succeeded += 1,
            _ if out.findings.is_empty() => rep.failed_cleanly += 1,
            _ => {}
        }
        progress(i, &case, &out);
        if !out.findings.is_empty() {
            rep.hits.push(Hit {
                index: i,
                case,
                outcome: out,
            });
        }
        i += 1;
    }
    rep.elapsed = start.elapsed();
    rep
}

/// One line per finding: its class, the case and what was wrong.
pub fn describe(target: &str, seed: u64, h: &Hit) -> String {
    let mut s = String::new();
    for f in &h.outcome.findings {
        s.push_str(&format!(
            "[{}] {target} seed {seed} case {}: {}\n    {}\n    -> {}\n",
            f.kind,
            h.index,
            h.case.label,
            h.case.command(),
            f.detail
        ));
    }
    s
}
