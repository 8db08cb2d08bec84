//! Benchmarks of the frequency-domain design jobs on the paper's P-621 problem.
//! - Proposition 1 on the default 20 000-point grid with 201 κ points (target < 5 ms);
//! - pseudo-sensitivity of the paper's CgLp loop on 2 500 frequencies, 21 harmonics
//!   (target < 100 ms);
//! - the full exact CgLp tuning (target < 1 s on 2 cores);
//! - the whole default design report (target < 2 s);
//! - the exact tuning on a few members of the noisy-FRF families (tests/it/frf_family.rs;
//!   the whole family with its gaps: `cargo run --release --example search_family`).

#[path = "../tests/it/frf_family.rs"]
mod frf_family;

use criterion::{criterion_group, criterion_main, Criterion};
use resetshape::closed_loop::pseudo_sensitivity::{closed_loop, HarmonicSettings};
use resetshape::design::cglp::Cglp;
use resetshape::design::proposition1::proposition1;
use resetshape::design::tuning::tune;
use resetshape::lti::frequency::FrequencyGrid;
use resetshape::progress::NoProgress;
use resetshape::reset::hosidf::Workspace;
use resetshape_app::config::{Config, P621_TUNED_TOML};
use std::path::Path;

fn bench_proposition1(c: &mut Criterion) {
    let p = Config::p621().problem(Path::new(".")).unwrap();
    let shape = p.linear_shape();
    c.bench_function("proposition1_p621_20k_grid", |b| {
        b.iter(|| proposition1(&shape, &p.requirements, &p.analysis).unwrap())
    });
}

fn bench_pseudo_sensitivity(c: &mut Criterion) {
    let p = Config::p621().problem(Path::new(".")).unwrap();
    let chain = Cglp::new(324.0, 4206.0, 0.3, None)
        .unwrap()
        .chain()
        .unwrap()
        .then(&p.linear_shape());
    let grid = FrequencyGrid::log_hz(1.0, 1e4, 2500).unwrap();
    let settings = HarmonicSettings::default();
    c.bench_function("pseudo_sensitivity_2500f_21h", |b| {
        let mut ws = Workspace::default();
        b.iter(|| {
            grid.omega()
                .iter()
                .map(|&w| {
                    closed_loop(&chain, 0.1645, w, &settings, &mut ws)
                        .unwrap()
                        .sinf_abs
                })
                .sum::<f64>()
        })
    });
}

fn bench_tuning(c: &mut Criterion) {
    let p = Config::from_toml(P621_TUNED_TOML, "tuned")
        .unwrap()
        .problem(Path::new("."))
        .unwrap();
    let (shape, settings, fc) = frf_family::setup(&p);
    let mut g = c.benchmark_group("tuning");
    g.sample_size(10);
    g.bench_function("cglp_exact_tuning_p621", |b| {
        b.iter(|| frf_family::tune_with(&p, &shape, &settings, fc))
    });
    let paper = settings.paper_method();
    g.bench_function("cglp_paper_method_tuning_p621", |b| {
        b.iter(|| {
            tune(
                &shape,
                &p.requirements,
                &p.analysis,
                &paper,
                fc,
                &NoProgress,
            )
            .unwrap()
        })
    });
    // P-621 as a measured FRF with 1 % noise (data/p621_frf_noisy.csv).
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let noisy = Config::from_file(&root.join("configs/p621_frf_noisy.toml"))
        .unwrap()
        .problem(&root.join("configs"))
        .unwrap();
    let noisy_shape = noisy.linear_shape();
    let lin = proposition1(&noisy_shape, &noisy.requirements, &noisy.analysis).unwrap();
    let noisy_fc = (lin.sweep.fc_hz.nominal, lin.sweep.fc_hz.worst);
    g.bench_function("cglp_exact_tuning_noisy_frf", |b| {
        b.iter(|| {
            tune(
                &noisy_shape,
                &noisy.requirements,
                &noisy.analysis,
                &settings,
                noisy_fc,
                &NoProgress,
            )
            .unwrap()
        })
    });
    g.finish();
}

/// The exact tuner on members of the noisy-FRF families (P-621 and the voice-coil stage,
/// draws where the multi-start alone stopped short of the exhaustive optimum, one where it
/// did not, and one at 3 000 points, the family's largest size).
fn bench_family(c: &mut Criterion) {
    use frf_family::{setup, Member, Plant};
    let mut g = c.benchmark_group("family");
    g.sample_size(10);
    for (plant, points, noise, draw) in [
        (Plant::P621, 800, 0.01, 0),
        (Plant::P621, 800, 0.02, 0),
        (Plant::P621, 1500, 0.02, 0),
        (Plant::VoiceCoil, 800, 0.01, 1),
        (Plant::P621, 3000, 0.01, 0),
    ] {
        let p = Member::of(plant, points, noise, draw).problem();
        let (shape, settings, fc) = setup(&p);
        let name = format!(
            "exact_tuning_{}_{points}pts_{}pct_draw{draw}",
            plant.name().replace(['-', ' '], ""),
            100.0 * noise
        );
        g.bench_function(name, |b| {
            b.iter(|| frf_family::tune_with(&p, &shape, &settings, fc))
        });
    }
    g.finish();
}

/// The whole default `resetshape design`: designs, the comparison tuning, stability,
/// simulations, figures and the written report (issue target: under 2 s).
fn bench_report(c: &mut Criterion) {
    let cfg = Config::p621();
    let p = cfg.problem(Path::new(".")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let mut g = c.benchmark_group("report");
    g.sample_size(10);
    g.bench_function("design_report_p621", |b| {
        b.iter(|| {
            let r = resetshape_app::design::design(&p, &NoProgress).unwrap();
            let (t, _) = resetshape_app::design::tuned_for_comparison(&p, &r, &NoProgress).unwrap();
            let echo = resetshape_app::report::design_report::ConfigEcho {
                origin: "built-in p621",
                text: resetshape_app::config::P621_TOML,
            };
            let rep = resetshape_app::report::design_report::build(&cfg, &p, &r, Some(&t), &echo)
                .unwrap();
            resetshape_app::report::html::write_report(&rep, &dir.path().join("rep")).unwrap()
        })
    });
    g.finish();
}

criterion_group!(
    benches,
    bench_proposition1,
    bench_pseudo_sensitivity,
    bench_tuning,
    bench_family,
    bench_report
);
criterion_main!(benches);
