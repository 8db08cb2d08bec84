//! HOSIDF hot path (docs/method.md §5): harmonics n ≤ 21 on 1000 log-spaced frequencies
//! 1 Hz…10 kHz. Target: < 10 ms for the FORE (fr = 324 Hz, γ = 0.3).

use std::f64::consts::PI;
use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use resetshape::reset::ResetElement;

fn grid() -> Vec<f64> {
    (0..1000)
        .map(|i| 2.0 * PI * 10f64.powf(4.0 * i as f64 / 999.0))
        .collect()
}

fn sweep(el: &ResetElement, omegas: &[f64]) -> f64 {
    omegas
        .iter()
        .map(|&w| {
            el.harmonics(w, 21)
                .unwrap()
                .iter()
                .map(|h| h.norm())
                .sum::<f64>()
        })
        .sum()
}

fn bench(c: &mut Criterion) {
    let omegas = grid();
    let fore = ResetElement::fore(324.0, 0.3).unwrap();
    let sore = ResetElement::sore(324.0, 0.7, 0.3).unwrap();
    c.bench_function("fore_harmonics_21_x1000", |b| {
        b.iter(|| sweep(black_box(&fore), black_box(&omegas)))
    });
    c.bench_function("sore_harmonics_21_x1000", |b| {
        b.iter(|| sweep(black_box(&sore), black_box(&omegas)))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
