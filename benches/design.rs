//! Benchmark: the full Proposition-1 design of the paper's P-621 problem on the default
//! 20 000-point grid with 201 κ points (issue target: under 5 ms on one core).

use criterion::{criterion_group, criterion_main, Criterion};
use resetshape::config::Config;
use resetshape::robust_design::proposition1;
use std::path::Path;

fn bench_proposition1(c: &mut Criterion) {
    let p = Config::p621().problem(Path::new(".")).unwrap();
    let shape = p.linear_shape();
    c.bench_function("proposition1_p621_20k_grid", |b| {
        b.iter(|| proposition1(&shape, &p.requirements, &p.analysis).unwrap())
    });
}

criterion_group!(benches, bench_proposition1);
criterion_main!(benches);
