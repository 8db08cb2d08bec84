//! The fuzz targets of `fuzz/` (docs/fuzzing.md), one per input surface, each for a
//! bounded number of inputs from a fixed seed (reproducible: `cargo run --release -p
//! resetshape-fuzz -- --target NAME --seed 1 --case I` replays case I), and every listed
//! finding (`resetshape_fuzz::known`). A test fails on any finding, naming each with its
//! reproducer: panic or signal, a run over its time (20 s here, re-timed alone), a failed run
//! that left a file or changed an input, a replaced input/FIFO/user's file, NaN, `null`,
//! infinity or an absurd number in an output, exported code that does not compile, an
//! error that does not name the key or flag the input broke, an out-of-limits input
//! accepted, a valid one refused.

use resetshape_fuzz::{describe, fuzz, known, repo_root, run_case, runner, Corpus, Hit};
use std::time::Duration;

/// The seed of the CI runs (a longer run: `--seed` of your own, `--seconds 300`).
const SEED: u64 = 1;

fn corpus() -> Corpus {
    Corpus::load(&repo_root(), env!("CARGO_BIN_EXE_resetshape").as_ref())
}

/// Runs `target` on cases `first .. first + inputs` (at most `seconds`); returns every
/// finding with its reproducer.
fn target(name: &str, first: u64, inputs: u64, seconds: u64) -> String {
    let mut r = runner(env!("CARGO_BIN_EXE_resetshape"));
    // the dev-profile binary, beside the other tests: twice the release run's bounds
    r.timeout = Duration::from_secs(40);
    r.slow = Duration::from_secs(20);
    let c = corpus();
    let rep = fuzz(
        &r,
        &c,
        name,
        SEED,
        first,
        inputs,
        Duration::from_secs(seconds),
        |_, _, _| {},
    );
    eprintln!(
        "fuzz target {name}: {} inputs in {:.1} s, {} with findings",
        rep.tried,
        rep.elapsed.as_secs_f64(),
        rep.hits.len()
    );
    if rep.hits.is_empty() {
        return String::new();
    }
    let found: String = rep.hits.iter().map(|h| describe(name, SEED, h)).collect();
    format!(
        "fuzz target {name}: {} of {} inputs found something:\n{found}",
        rep.hits.len(),
        rep.tried
    )
}

fn nothing_found(found: &[String]) {
    let all = found.concat();
    assert!(all.is_empty(), "{all}");
}

#[test]
fn fuzz_configuration_files() {
    // cases 0..48 are the eight configurations unmutated through the six commands
    nothing_found(&[
        target("config", 0, 48, 40),
        target("config", 10_000, 40, 30),
    ]);
}

#[test]
fn fuzz_command_line_flags() {
    nothing_found(&[target("flags", 0, 80, 30)]);
}

#[test]
fn fuzz_model_files() {
    nothing_found(&[target("model", 0, 50, 30)]);
}

#[test]
fn fuzz_data_files() {
    nothing_found(&[target("data", 0, 80, 30)]);
}

#[test]
fn fuzz_output_paths() {
    // every (command, kind of path) once: 13 × 13
    nothing_found(&[target("output", 0, 169, 60)]);
}

/// Every finding of `resetshape_fuzz::known`, each a fixed case, four at a time with a
/// shorter timeout (a hang is a finding after 15 s).
#[test]
fn fuzz_findings_stay_fixed() {
    let mut r = runner(env!("CARGO_BIN_EXE_resetshape"));
    r.timeout = Duration::from_secs(15);
    r.slow = Duration::from_secs(15);
    let c = corpus();
    let cases = known::cases(&c);
    let n = cases.len();
    let found: Vec<String> = std::thread::scope(|s| {
        let chunks: Vec<_> = cases
            .chunks(n.div_ceil(4).max(1))
            .map(|chunk| {
                let r = &r;
                s.spawn(move || {
                    chunk
                        .iter()
                        .enumerate()
                        .filter_map(|(i, k)| {
                            let out = run_case(r, k);
                            (!out.findings.is_empty()).then(|| {
                                describe(
                                    "known",
                                    0,
                                    &Hit {
                                        index: i as u64,
                                        case: k.clone(),
                                        outcome: out,
                                    },
                                )
                            })
                        })
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        chunks.into_iter().flat_map(|h| h.join().unwrap()).collect()
    });
    assert!(
        found.is_empty(),
        "{} of {n} listed findings still found:\n{}",
        found.len(),
        found.concat()
    );
}
