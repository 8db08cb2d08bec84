//! The designer's update job (`resetshape serve`, issue 31) on the paper's P-621 CgLp loop
//! (the built-in configuration, a fixed CgLp with 𝒦P from Proposition 1): one change of γ
//! recomputed, as the page asks for it.
//! - `update`: what the page runs after every edit (`Stage::Page`, issue 31's list): the
//!   loops, PM and fc over κ, |𝒮1|/|𝒮∞|, the stability verdicts (base-linear, θ_N, the H_β
//!   LMI, σ₂), the two-resets margin over frequency, the exact step and sine responses of
//!   the CgLp at κ = 1 and κ̄, the key numbers and the figures as SVG (target ≤ 50 ms);
//! - `update_fast`: its first part alone (`Stage::Fast`: loops, key numbers and the
//!   frequency-domain figures), as before;
//! - `report`: the on-request stage (`Stage::Full`, the page's "DF prediction & report"
//!   button): everything `design --report` computes (the DF prediction, Theorem 1, every
//!   controller simulated, every figure and table);
//! - `tune`: the Tune button (the exact tuner, then the fixed configuration).

use criterion::{criterion_group, criterion_main, Criterion};
use resetshape::progress::NoProgress;
use resetshape_app::serve::designer::{apply_edits, Session, Stage};

fn bench_update(c: &mut Criterion) {
    let session = Session::new(None).unwrap();
    let text = session.start_text(&NoProgress).unwrap();
    // The parts of one update, as the page's status line shows them.
    for stage in [Stage::Fast, Stage::Page, Stage::Full] {
        let u = session
            .update(&text, stage, &|| false, &NoProgress)
            .unwrap()
            .unwrap();
        eprintln!("{stage:?}: {:?} {:?}", u.timing_ms, u.parallel_ms);
    }
    let mut g = c.benchmark_group("serve");
    g.sample_size(10);
    let mut gamma = 0.30;
    let mut edited = || {
        // A different γ on every iteration: nothing is cached between changes.
        gamma = if gamma > 0.5 { 0.30 } else { gamma + 0.001 };
        apply_edits(&text, "p621", &[("cglp.gamma".into(), format!("{gamma}"))]).unwrap()
    };
    for (name, stage) in [
        ("update", Stage::Page),
        ("update_fast", Stage::Fast),
        ("report", Stage::Full),
    ] {
        g.bench_function(name, |b| {
            b.iter(|| {
                session
                    .update(&edited(), stage, &|| false, &NoProgress)
                    .unwrap()
                    .unwrap()
            })
        });
    }
    g.bench_function("tune", |b| {
        b.iter(|| session.tune(&text, &NoProgress).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench_update);
criterion_main!(benches);
