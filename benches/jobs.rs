//! Benchmarks of the jobs a user runs, through the same library calls as the CLI (the
//! whole-process times, with start-up and output, are measured by
//! `benches/process_times.sh`):
//! - `design` of `resetshape example p621-tuned` (both tunings, Theorem 1, the stability
//!   verdicts of four loops);
//! - `simulate` and `analyze` with their defaults on the built-in P-621 problem.

use criterion::{criterion_group, criterion_main, Criterion};
use resetshape::progress::NoProgress;
use resetshape_app::commands::{
    run_analyze, run_simulate, AnalyzeRequest, AnalyzeSettings, SimulateRequest,
};
use resetshape_app::config::{Config, P621_TUNED_TOML};
use std::path::Path;

fn bench_design_optimize(c: &mut Criterion) {
    let p = Config::from_toml(P621_TUNED_TOML, "tuned")
        .unwrap()
        .problem(Path::new("."))
        .unwrap();
    let mut g = c.benchmark_group("jobs");
    g.sample_size(10);
    g.bench_function("design_p621_tuned", |b| {
        b.iter(|| resetshape_app::design::design(&p, &NoProgress).unwrap())
    });
    g.bench_function("simulate_default", |b| {
        b.iter(|| run_simulate(&SimulateRequest::default()).unwrap())
    });
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("curves");
    g.bench_function("analyze_default", |b| {
        b.iter(|| {
            run_analyze(&AnalyzeRequest {
                config: None,
                csv_dir: &csv,
                settings: AnalyzeSettings::DEFAULT,
                text: Default::default(),
            })
            .unwrap()
        })
    });
    g.finish();
}

criterion_group!(benches, bench_design_optimize);
criterion_main!(benches);
