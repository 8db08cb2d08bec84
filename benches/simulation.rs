//! Benchmarks of the time-domain simulators on the paper's CgLp loop (docs/method.md §6, §7):
//! a 20 ms exact step (1 µs output grid) and a 1 s sampled run at 50 kHz.

use std::f64::consts::PI;

use criterion::{criterion_group, criterion_main, Criterion};
use resetshape::closed_loop::reset_loop::ResetLoop;
use resetshape::lti::statespace::StateSpace;
use resetshape::reset::ResetElement;
use resetshape::simulation::{
    simulate_exact, simulate_sampled, ExactOptions, Reference, SampledOptions,
};

fn w(f: f64) -> f64 {
    2.0 * PI * f
}

/// The library's own realisation of `num(s)/den(s)` (highest power first).
fn tf(num: &[f64], den: &[f64]) -> StateSpace {
    resetshape::lti::transfer_function::TransferFunction::new("tf", num, den)
        .unwrap()
        .realize()
}

fn cglp_loop() -> ResetLoop {
    let (wi, wi2, wm, we, wr, wf) = (w(300.0), w(40.0), w(747.0), w(935.0), w(324.0), w(4206.0));
    let gamma: f64 = 0.3;
    let th = 4.0 * (1.0 - gamma) / (PI * (1.0 + gamma));
    let alpha = (1.0 + th * th).sqrt();
    let post = tf(&[wf / (alpha * wr), wf], &[1.0, wf])
        .series(&tf(&[1.0, wi + wi2, wi * wi2], &[1.0, 0.0, 0.0]))
        .series(&tf(
            &[1.0, 2.0 * 0.0089 * wm, wm * wm],
            &[1.0, 2.0 * wm, wm * wm],
        ));
    let plant = tf(&[10.0 * we], &[1.0, we])
        .series(&tf(&[0.4986 * wm * wm], &[1.0, 2.0 * 0.0089 * wm, wm * wm]));
    let fore = ResetElement::fore(324.0, gamma).unwrap();
    ResetLoop::new(StateSpace::gain(0.1645), Some(fore), post, plant).unwrap()
}

fn bench(c: &mut Criterion) {
    let lp = cglp_loop();
    let step = Reference::Step { amplitude: 1.0 };
    let exact = ExactOptions::new(20e-3, 1e-6);
    c.bench_function("exact CgLp step 20 ms (1 µs grid)", |b| {
        b.iter(|| simulate_exact(&lp, &step, &exact).unwrap())
    });
    let sampled = SampledOptions::new(50e3, 1.0);
    c.bench_function("sampled CgLp step 1 s at 50 kHz", |b| {
        b.iter(|| simulate_sampled(&lp, &step, &sampled, None).unwrap())
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
