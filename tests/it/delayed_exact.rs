//! The exact (event-located) simulation of a loop with a time delay (issue 27 item 2,
//! `simulation::delayed`). References: a fine fixed-step RK4 integration with a delay line
//! written here (a delayed linear loop), the sampled simulator at rising rates (the
//! delayed examples `mass-pci` and `mass-clegg`: their difference falls as `1/fs`), and
//! the undelayed exact simulation (the limit `τ → 0`, approached as `τ`).

use std::path::Path;

use nalgebra::DVector;
use resetshape::closed_loop::reset_loop::ResetLoop;
use resetshape::lti::statespace::StateSpace;
use resetshape::lti::transfer_function::TransferFunction;
use resetshape::progress::NoProgress;
use resetshape::reset::ResetElement;
use resetshape::simulation::reference::Reference;
use resetshape::simulation::sampled::{simulate_sampled, SampledOptions};
use resetshape::simulation::{simulate_exact, ExactOptions, Outcome, Trajectory};
use resetshape_app::config::{Config, Problem};
use resetshape_app::design::{design_with, Scope};

const TWO_PI: f64 = 2.0 * std::f64::consts::PI;

fn tf(num: &[f64], den: &[f64]) -> StateSpace {
    TransferFunction::new("t", num, den).unwrap().realize()
}

/// A lead `0.8 (s/ωz + 1)/(s/ωp + 1)` (direct feedthrough: `u` jumps at a step), a
/// low-pass after it, around a damped resonance, delayed by τ = 2.35e-4 s.
fn delayed_linear_loop(reset: Option<ResetElement>) -> (ResetLoop, StateSpace, StateSpace) {
    let (wz, wp, wl) = (TWO_PI * 100.0, TWO_PI * 400.0, TWO_PI * 2000.0);
    let pre = tf(&[0.8 / wz, 0.8], &[1.0 / wp, 1.0]);
    let post = tf(&[1.0], &[1.0 / wl, 1.0]);
    let (w0, zeta) = (TWO_PI * 50.0, 0.3);
    let plant = tf(&[w0 * w0], &[1.0, 2.0 * zeta * w0, w0 * w0]);
    let mut lp = ResetLoop::new(pre.clone(), reset, post.clone(), plant.clone()).unwrap();
    lp.plant_delay_s = 2.35e-4;
    (lp, pre.series(&post), plant)
}

/// Reference: RK4 on `ẋ_c = A_c x_c + B_c e`, `ẋ_p = A_p x_p + B_p u(t − τ)`,
/// `e = r − C_p x_p`, with τ = `n_delay` steps `h`: the delay line holds `u` at the steps,
/// its midpoints by the four-point cubic (one-sided next to the start, where `u` jumps
/// from the zero history). Returns `y` every `every` steps.
fn rk4_with_delay_line(
    controller: &StateSpace,
    plant: &StateSpace,
    r: f64,
    h: f64,
    n_delay: usize,
    n_steps: usize,
    every: usize,
) -> Vec<f64> {
    let (nc, np) = (controller.order(), plant.order());
    let f = |x: &DVector<f64>, p: f64| {
        let xc = x.rows(0, nc).into_owned();
        let xp = x.rows(nc, np).into_owned();
        let e = r - (&plant.c * &xp)[0];
        let mut d = DVector::zeros(nc + np);
        d.rows_mut(0, nc)
            .copy_from(&(&controller.a * &xc + &controller.b * e));
        d.rows_mut(nc, np)
            .copy_from(&(&plant.a * &xp + &plant.b * p));
        d
    };
    let u_of = |x: &DVector<f64>| {
        let e = r - (&plant.c * x.rows(nc, np))[0];
        (&controller.c * x.rows(0, nc))[0] + controller.d * e
    };
    let mut x = DVector::zeros(nc + np);
    let mut line = vec![u_of(&x)];
    let mut out = vec![0.0];
    let at = |line: &[f64], i: isize| if i < 0 { 0.0 } else { line[i as usize] };
    for k in 0..n_steps {
        let i = k as isize - n_delay as isize;
        let mid = if i < 0 {
            0.0
        } else if i == 0 {
            (5.0 * line[0] + 15.0 * line[1] - 5.0 * line[2] + line[3]) / 16.0
        } else {
            (-at(&line, i - 1) + 9.0 * at(&line, i) + 9.0 * at(&line, i + 1) - at(&line, i + 2))
                / 16.0
        };
        let (p0, p1) = (at(&line, i), at(&line, i + 1));
        let k1 = f(&x, p0);
        let k2 = f(&(&x + &k1 * (h / 2.0)), mid);
        let k3 = f(&(&x + &k2 * (h / 2.0)), mid);
        let k4 = f(&(&x + &k3 * h), p1);
        x += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
        line.push(u_of(&x));
        if (k + 1) % every == 0 {
            out.push((&plant.c * x.rows(nc, np))[0]);
        }
    }
    out
}

fn worst_difference(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

#[test]
fn a_delayed_linear_loop_matches_a_fine_integration_with_a_delay_line() {
    let (lp, controller, plant) = delayed_linear_loop(None);
    let (t_end, dt) = (0.03, 1e-5);
    let step = Reference::Step { amplitude: 1.0 };
    let exact = simulate_exact(&lp, &step, &ExactOptions::new(t_end, dt)).unwrap();
    assert_eq!(exact.outcome, Outcome::Completed);
    // τ = 2350 steps of 1e-7 s; ω·h ≤ 2π·2 kHz·1e-7 = 1.3e-3: RK4's error ~1e-12.
    let reference = rk4_with_delay_line(&controller, &plant, 1.0, 1e-7, 2350, 300_000, 100);
    let worst = worst_difference(&exact.y, &reference);
    // A meaningful trajectory: the delayed loop overshoots, and the delay is not dropped.
    let peak = exact.y.iter().copied().fold(0.0, f64::max);
    assert!(peak > 1.1 * 0.8 / 1.8, "peak {peak}");
    assert!(exact.y[..23].iter().all(|&y| y == 0.0) && exact.y[25] > 0.0);
    eprintln!("delayed linear loop: largest |Δy| {worst:.3e} (peak {peak:.4})");
    // The history's quintic Hermite error bound h⁶/46080·max|u⁽⁶⁾| at h ≤ 0.2/ρ.
    assert!(worst < 1e-9, "largest difference {worst}");
}

#[test]
fn a_reset_element_that_resets_to_itself_is_the_linear_loop() {
    // Reference: a FORE with γ = 1 (A_ρ = 1) is its base-linear system (the linear loop
    // with the FORE's low-pass in the chain); its resets are located but change nothing.
    let fore = ResetElement::fore(300.0, 1.0).unwrap();
    let (lp, _, _) = delayed_linear_loop(Some(fore.clone()));
    let (linear, _, _) = delayed_linear_loop(None);
    let linear = ResetLoop {
        post: fore.base_linear().series(&linear.post),
        ..linear
    };
    let sine = Reference::Sine {
        amplitude: 1.0,
        f_hz: 30.0,
    };
    let opts = ExactOptions::new(0.1, 1e-5);
    let (a, b) = (
        simulate_exact(&lp, &sine, &opts).unwrap(),
        simulate_exact(&linear, &sine, &opts).unwrap(),
    );
    assert!(
        a.reset_times_s.len() >= 5,
        "{} resets",
        a.reset_times_s.len()
    );
    let worst = worst_difference(&a.y, &b.y);
    assert!(worst < 1e-12, "{worst}");
}

fn problem(toml: &str) -> Problem {
    Config::from_toml(toml, "test")
        .unwrap()
        .problem(Path::new("."))
        .unwrap()
}

/// The designed reset loop of a built-in example.
fn example_loop(toml: &str) -> ResetLoop {
    let p = problem(toml);
    let r = design_with(&p, Scope::Loops, &NoProgress).unwrap();
    let c = resetshape_app::time_response::controllers(&p, &r)
        .unwrap()
        .into_iter()
        .find(|c| c.name == "reset")
        .unwrap();
    ResetLoop::from_chains(c.kp, &c.chain, &p.plant).unwrap()
}

/// Resets per period over the last `periods` periods before `t_end` (s).
fn resets_per_period(t: &Trajectory, f_hz: f64, t_end: f64, periods: f64) -> f64 {
    let from = t_end - periods / f_hz;
    t.reset_times_s.iter().filter(|&&s| s >= from).count() as f64 / periods
}

#[test]
fn the_delayed_examples_simulated_exactly_are_the_limit_of_the_sampled_simulation() {
    for (name, toml) in [
        ("mass-pci", resetshape_app::reset_config::MASS_PCI_TOML),
        ("mass-clegg", resetshape_app::reset_config::MASS_CLEGG_TOML),
    ] {
        let lp = example_loop(toml);
        assert!(lp.plant_delay_s > 0.0);
        // Horizons past the transient (the integrators' corners are 5–12.5 Hz); resets
        // counted over the last 3 and 10 periods.
        for (f_hz, t_end, periods) in [(20.0, 0.4, 3.0), (100.0, 0.2, 10.0)] {
            let sine = Reference::Sine {
                amplitude: 1.0,
                f_hz,
            };
            let clock = std::time::Instant::now();
            let exact = simulate_exact(&lp, &sine, &ExactOptions::new(t_end, 1e-5)).unwrap();
            let took = clock.elapsed().as_secs_f64();
            assert_eq!(exact.outcome, Outcome::Completed);
            // Reference: the sampled simulator (exact discrete delay, Tustin controller)
            // at 100 kHz and 1 MHz, on the exact simulation's grid (every 10th and 100th
            // sample).
            let diff = |fs: f64| {
                let s =
                    simulate_sampled(&lp, &sine, &SampledOptions::new(fs, t_end), None).unwrap();
                let every = (fs * 1e-5).round() as usize;
                let y: Vec<f64> = s.y.iter().step_by(every).copied().collect();
                (
                    worst_difference(&exact.y, &y[..exact.y.len()]),
                    resets_per_period(&s, f_hz, t_end, periods),
                )
            };
            let ((d1, _), (d2, per_sampled)) = (diff(1e5), diff(1e6));
            let per = resets_per_period(&exact, f_hz, t_end, periods);
            // The 1 MHz controller resets at the sample after each crossing: as often.
            assert_eq!(per, per_sampled);
            eprintln!(
                "{name} {f_hz} Hz: resets/period {per}, |Δy| vs sampled 100 kHz {d1:.3e}, \
                 1 MHz {d2:.3e} (ratio {:.2}), exact run {took:.3} s",
                d1 / d2
            );
            // The sampled loop converges as 1/fs (the hold's half-sample lag): ×10 in fs,
            // about ×10 in the difference.
            assert!(d1 / d2 > 5.0 && d1 / d2 < 20.0, "{d1} {d2}");
            assert!(d2 < 1e-2, "{d2}");
            assert!(per >= 1.0, "{per}");
        }
    }
}

#[test]
fn the_delay_going_to_zero_gives_the_undelayed_exact_simulation() {
    let lp0 = example_loop(resetshape_app::reset_config::MASS_CLEGG_TOML);
    let undelayed = ResetLoop {
        plant_delay_s: 0.0,
        ..lp0.clone()
    };
    let sine = Reference::Sine {
        amplitude: 1.0,
        f_hz: 20.0,
    };
    let opts = ExactOptions::new(0.1, 1e-5);
    let reference = simulate_exact(&undelayed, &sine, &opts).unwrap();
    let diff = |tau: f64| {
        let lp = ResetLoop {
            plant_delay_s: tau,
            ..lp0.clone()
        };
        let t = simulate_exact(&lp, &sine, &opts).unwrap();
        assert_eq!(t.reset_times_s.len(), reference.reset_times_s.len());
        worst_difference(&t.y, &reference.y)
    };
    let (d1, d2) = (diff(1e-6), diff(1e-7));
    eprintln!("τ → 0: |Δy| at τ = 1e-6 s {d1:.3e}, 1e-7 s {d2:.3e}");
    // First order in τ: ×10 smaller delay, ×10 smaller difference.
    assert!(d1 / d2 > 8.0 && d1 / d2 < 12.0, "{d1} {d2}");
}
