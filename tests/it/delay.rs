//! Loops with a time delay (`delay_s`) and the plant kinds `mass`, `zpk`, `ss` (issue 27,
//! items 2 and 3). References: python-control on frequency-response data built with
//! `e^{−jωτ}` and scipy's brentq on the closed form (margins, closed loop;
//! `tests/reference/delayed_loop.py`), scipy's `cont2discrete` with the delay split into
//! whole samples and a fraction (the held plant and the sampled loop's margins;
//! `sampled_margins.py`), a fixed-step integration with a delay line written here (the
//! sampled simulation), and the closed form of each plant kind.

use std::path::Path;

use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;
use resetshape::closed_loop::block::{Block, Chain};
use resetshape::closed_loop::margins::SampledResponse;
use resetshape::closed_loop::pseudo_sensitivity::{closed_loop, HarmonicSettings};
use resetshape::closed_loop::reset_loop::ResetLoop;
use resetshape::design::proposition1::proposition1;
use resetshape::lti::delay::{DelayedZoh, TimeDelay};
use resetshape::lti::frequency::FrequencyGrid;
use resetshape::lti::statespace::StateSpace;
use resetshape::lti::transfer_function::TransferFunction;
use resetshape::reset::hosidf::Workspace;
use resetshape::simulation::discrete::{ControllerOptions, Discretisation};
use resetshape::simulation::reference::Reference;
use resetshape::simulation::sampled::{simulate_sampled, SampledOptions};
use resetshape_app::config::{Config, Problem};

use crate::common::run_reference;

/// A pure mass 1/(m s²) behind a PI and a lead, with the plant delay `tau_s`.
fn mass_loop(tau_s: f64) -> String {
    format!(
        r#"
[plant]
kind = "mass"
m = 0.5
delay_s = {tau_s:e}
[uncertainty]
kappa_max = 1.3
[requirements]
pm_min_deg = 20.0
pm_max_deg = 40.0
[[linear]]
kind = "pi"
fi_hz = 5.0
[[linear]]
kind = "lead"
f_zero_hz = 20.0
f_pole_hz = 400.0
"#
    )
}

fn problem(toml: &str) -> Problem {
    Config::from_toml(toml, "test")
        .unwrap()
        .problem(Path::new("."))
        .unwrap()
}

fn error(toml: &str) -> String {
    match Config::from_toml(toml, "test").and_then(|c| c.problem(Path::new("."))) {
        Ok(_) => panic!("accepted:\n{toml}"),
        Err(e) => e.to_string(),
    }
}

/// The rational part of a chain as one transfer function (for the reference scripts).
fn rational_product(chain: &Chain) -> TransferFunction {
    chain
        .without_delays()
        .rational_factors()
        .unwrap()
        .iter()
        .fold(TransferFunction::gain("1", 1.0).unwrap(), |acc, f| {
            acc.series(f, "L").unwrap()
        })
}

#[test]
#[cfg_attr(
    not(resetshape_python),
    ignore = "needs the reference Python (numpy, scipy, python-control): set RESETSHAPE_PYTHON or create .venv as .ci/run does"
)]
fn delayed_mass_design_margins_and_closed_loop_match_python_control() {
    for tau in [2e-4, 5e-4, 1e-3] {
        let p = problem(&mass_loop(tau));
        let shape = p.linear_shape();
        assert_eq!(shape.delay_s(), tau);
        let d = proposition1(&shape, &p.requirements, &p.analysis).unwrap();
        let kbar = p.requirements.kappa_max();
        let l = rational_product(&shape);
        let omega_cl = [2.0 * std::f64::consts::PI * 10.0, 600.0, 2000.0, 9000.0];
        let input = serde_json::json!({
            "num": l.num().iter().map(|x| x * d.sweep.kp).collect::<Vec<_>>(),
            "den": l.den(),
            "tau_s": tau,
            "kappas": [1.0, kbar],
            "f_min_hz": 1.0, "f_max_hz": 1e5, "points": 20000,
            "omega_cl": omega_cl,
        });
        let r = run_reference("delayed_loop.py", &input);
        // A grid of 60 points over five decades: the delay turns the phase by up to
        // 6 rad between neighbours at 100 kHz; the margins must not depend on it.
        let coarse = FrequencyGrid::log_hz(1.0, 1e5, 60).unwrap();
        let resp = SampledResponse::new(&shape, &coarse).unwrap();
        for (i, (kappa, fc, pm)) in [
            (1.0, d.sweep.fc_hz.nominal, d.sweep.pm_deg.nominal),
            (kbar, d.sweep.fc_hz.worst, d.sweep.pm_deg.worst),
        ]
        .into_iter()
        .enumerate()
        {
            let res = &r["results"][i];
            let f = |k: &str| res[k].as_f64().unwrap();
            let w_ref = f("wcp");
            let fc_ref = w_ref / (2.0 * std::f64::consts::PI);
            eprintln!(
                "τ {tau}: κ {kappa}: fc {fc} vs {fc_ref} (frd {}), PM {pm} vs {} (frd {})",
                f("frd_wcp") / (2.0 * std::f64::consts::PI),
                f("pm_deg"),
                f("frd_pm_deg")
            );
            // Tolerances: brentq on the closed form and our Brent refinement both stop
            // at ~1e-12 relative in ω; python-control's FRD margin interpolates its
            // 20000-point grid (measured agreement < 1e-9).
            assert!((fc / fc_ref - 1.0).abs() < 1e-9, "fc {fc} vs {fc_ref}");
            assert!(
                (pm - f("pm_deg")).abs() < 1e-7,
                "PM {pm} vs {}",
                f("pm_deg")
            );
            assert!((f("frd_wcp") / w_ref - 1.0).abs() < 1e-6);
            assert!((pm - f("frd_pm_deg")).abs() < 1e-4);
            // The same cross-over from the coarse grid.
            let x = resp.gain_crossovers(&shape, d.sweep.kp * kappa).unwrap();
            let last = x.iter().rfind(|c| c.decreasing).unwrap();
            assert!((last.omega / w_ref - 1.0).abs() < 1e-9, "coarse {last:?}");
            assert!((last.pm_deg - f("pm_deg")).abs() < 1e-7, "coarse {last:?}");
            // The closed loop T = L/(1 + L) (𝒯1 of a linear loop).
            for (j, &w) in omega_cl.iter().enumerate() {
                let t = closed_loop(
                    &shape,
                    d.sweep.kp * kappa,
                    w,
                    &HarmonicSettings::default(),
                    &mut Workspace::default(),
                )
                .unwrap()
                .t1;
                let t_ref = Complex64::new(
                    res["t_re"][j].as_f64().unwrap(),
                    res["t_im"][j].as_f64().unwrap(),
                );
                assert!(
                    (t - t_ref).norm() < 1e-12 * t_ref.norm(),
                    "T({w}) {t} vs {t_ref}"
                );
            }
        }
    }
}

fn ss_json(ss: &StateSpace) -> serde_json::Value {
    let n = ss.order();
    serde_json::json!({
        "a": (0..n).map(|i| (0..n).map(|j| ss.a[(i, j)]).collect::<Vec<f64>>()).collect::<Vec<_>>(),
        "b": ss.b.iter().copied().collect::<Vec<f64>>(),
        "c": ss.c.iter().copied().collect::<Vec<f64>>(),
        "d": ss.d,
    })
}

/// The held, delayed plant and the sampled loop's margins of `export` on the delayed
/// mass loop against scipy's `cont2discrete` (the delay split into whole samples and a
/// fraction) and brentq: at 20 kHz, with τ = 4.6 samples and τ = 4 samples exactly.
#[test]
#[cfg_attr(
    not(resetshape_python),
    ignore = "needs the reference Python (numpy, scipy, python-control): set RESETSHAPE_PYTHON or create .venv as .ci/run does"
)]
fn delayed_sampled_loop_matches_scipy_cont2discrete() {
    use resetshape::export::sampled_loop::{sampled_loop, DesignedLoop};
    let fs = 20_000.0;
    for (tau, whole) in [(2.3e-4, 4), (2e-4, 4)] {
        let p = problem(&mass_loop(tau));
        let shape = p.linear_shape();
        let d = proposition1(&shape, &p.requirements, &p.analysis).unwrap();
        let sys = ResetLoop::from_chains(d.sweep.kp, &p.linear, &p.plant).unwrap();
        assert_eq!(sys.plant_delay_s, tau);
        let lp = DesignedLoop {
            shape: &shape,
            kp: d.sweep.kp,
            system: &sys,
            requirements: &p.requirements,
            analysis: &p.analysis,
            fc_hz: d.sweep.fc_hz,
        };
        for disc in [
            Discretisation::Zoh,
            Discretisation::Tustin { prewarp_hz: None },
        ] {
            let opts = ControllerOptions {
                fs_hz: fs,
                discretisation: disc,
                saturation: None,
                computational_delay: false,
                reset_band: 0.0,
            };
            let ours = sampled_loop(&lp, opts, 0.0).unwrap();
            let input = serde_json::json!({
                "controller": [ss_json(&sys.pre), ss_json(&sys.reset_base()), ss_json(&sys.post)],
                "plant": ss_json(&sys.plant),
                "plant_delay_s": tau,
                "fs_hz": fs,
                "method": if disc == Discretisation::Zoh { "zoh" } else { "tustin" },
                "prewarp_hz": null,
                "delay": false,
                "kappas": [1.0, p.requirements.kappa_max()],
                "f_min_hz": 1.0,
                "f_max_hz": 0.45 * fs,
                "points": 20000,
            });
            let r = run_reference("sampled_margins.py", &input);
            // The held plant: Φ, Γ₀, Γ₁ and d, to rounding.
            let z = DelayedZoh::new(
                &sys.plant,
                1.0 / fs,
                TimeDelay::new("delay_s", tau).unwrap(),
            );
            let zr = &r["plant_zoh"];
            assert_eq!(z.whole_samples, whole);
            assert_eq!(zr["whole_samples"].as_u64().unwrap() as usize, whole);
            let n = sys.plant.order();
            let close = |a: f64, b: f64, scale: f64| (a - b).abs() <= 1e-12 * scale;
            for i in 0..n {
                for j in 0..n {
                    let v = zr["phi"][i][j].as_f64().unwrap();
                    assert!(
                        close(z.phi[(i, j)], v, 1.0),
                        "Φ[{i}][{j}] {} vs {v}",
                        z.phi[(i, j)]
                    );
                }
                let scale = 1.0 / fs;
                for (ours, key) in [(&z.gamma0, "gamma0"), (&z.gamma1, "gamma1")] {
                    let v = zr[key][i].as_f64().unwrap();
                    assert!(close(ours[i], v, scale), "{key}[{i}] {} vs {v}", ours[i]);
                }
            }
            // The margins: fc(1), fc(κ̄) (highest decreasing cross-over) and the least PM.
            for (i, (fc, pm)) in [
                (ours.fc_hz.nominal, ours.pm_deg.nominal),
                (ours.fc_hz.worst, ours.pm_deg.worst),
            ]
            .into_iter()
            .enumerate()
            {
                let (fc_ref, pm_ref) = crate::common::sweep_fc_and_least_pm(&r["results"][i]);
                eprintln!("τ {tau} {disc:?}: fc {fc} vs {fc_ref}, PM {pm} vs {pm_ref}");
                // Tolerances of `export::sampled_loop_margins_match_python_control`: the
                // sampling factor is interpolated in ln ω between the analysis grid's
                // points (no resonance here: measured < 1e-7 relative).
                assert!((fc - fc_ref).abs() < 1e-5 * fc_ref, "fc {fc} vs {fc_ref}");
                assert!((pm - pm_ref).abs() < 5e-3, "PM {pm} vs {pm_ref}");
            }
        }
    }
}

/// The sampled simulation of a delayed linear loop against a fine fixed-step integration
/// written here: a proportional digital controller `u_k = K (r − y_k)` (exact under any
/// discretisation), held, delayed by τ through a line of past commands, driving the
/// damped plant `ω0²/(s² + 2ζω0 s + ω0²)`, integrated by RK4 with a step that divides both
/// the sample period and the fraction of the delay (so the input is constant on each step).
#[test]
fn sampled_simulation_of_a_delayed_loop_matches_a_fine_integration() {
    let (w0, zeta, kp) = (2.0 * std::f64::consts::PI * 50.0, 0.3, 0.8);
    let fs = 10_000.0;
    let t = 1.0 / fs;
    let steps_per_sample = 100;
    let delay_steps = 235; // τ = 2.35 samples
    let tau = delay_steps as f64 * t / steps_per_sample as f64;
    let plant = TransferFunction::new("P", &[w0 * w0], &[1.0, 2.0 * zeta * w0, w0 * w0])
        .unwrap()
        .realize();
    let mut lp = ResetLoop::new(
        StateSpace::gain(kp),
        None,
        StateSpace::gain(1.0),
        plant.clone(),
    )
    .unwrap();
    lp.plant_delay_s = tau;
    let step = Reference::Step { amplitude: 1.0 };
    let mut opts = SampledOptions::new(fs, 0.05);
    opts.discretisation = Discretisation::Zoh;
    let tr = simulate_sampled(&lp, &step, &opts, None).unwrap();

    // Reference: RK4 on ẋ = A x + B u(t − τ), with u the held commands.
    let h = t / steps_per_sample as f64;
    let f = |x: &DVector<f64>, u: f64| &plant.a * x + &plant.b * u;
    let mut x = DVector::zeros(plant.order());
    let mut commands: Vec<f64> = Vec::new();
    let mut worst: f64 = 0.0;
    for (k, &y) in tr.y.iter().enumerate() {
        let y_ref = (&plant.c * &x)[0];
        worst = worst.max((y - y_ref).abs());
        commands.push(kp * (1.0 - y_ref));
        for i in k * steps_per_sample..(k + 1) * steps_per_sample {
            // The delay line: the command applied on step i was issued at sample
            // ⌊(i − delay_steps)/steps_per_sample⌋, zero before the first.
            let u = if i >= delay_steps {
                commands[(i - delay_steps) / steps_per_sample]
            } else {
                0.0
            };
            let k1 = f(&x, u);
            let k2 = f(&(&x + &k1 * (h / 2.0)), u);
            let k3 = f(&(&x + &k2 * (h / 2.0)), u);
            let k4 = f(&(&x + &k3 * h), u);
            x += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
        }
    }
    // The loop is stable and overshoots (a meaningful trajectory), and agrees with the
    // integration to its truncation error (ω0·h = 3e-4: RK4's local error ~1e-18).
    let peak = tr.y.iter().copied().fold(0.0, f64::max);
    let last = *tr.y.last().unwrap();
    assert!(
        peak > 1.05 * last && (last - kp / (1.0 + kp)).abs() < 1e-3,
        "peak {peak}, final {last}"
    );
    assert!(worst < 1e-12, "largest difference {worst}");
    // Without the delay the trajectory differs (the delay is not dropped).
    lp.plant_delay_s = 0.0;
    let undelayed = simulate_sampled(&lp, &step, &opts, None).unwrap();
    assert!(undelayed
        .y
        .iter()
        .zip(&tr.y)
        .any(|(a, b)| (a - b).abs() > 1e-2));
}

/// Each plant kind against its closed form, and `mass`, `zpk`, `ss` against their `tf`
/// equivalents, to 1e-12 relative; with `delay_s`, times `e^{−jωτ}`.
#[test]
fn mass_zpk_and_ss_plants_equal_their_transfer_functions() {
    let two_pi = 2.0 * std::f64::consts::PI;
    let omegas: Vec<f64> = [0.3, 7.0, 95.0, 747.0, 3e3, 4e4]
        .iter()
        .map(|f| two_pi * f)
        .collect();
    let plant_of = |toml: &str| {
        problem(&format!("{toml}\n[uncertainty]\nkappa_max = 1.3\n[requirements]\npm_min_deg = 20.0\npm_max_deg = 40.0\n[[linear]]\nkind = \"pi\"\nfi_hz = 5.0\n")).plant
    };
    let check = |chain: &Chain, reference: &dyn Fn(Complex64) -> Complex64, what: &str| {
        for &w in &omegas {
            let (ours, exact) = (chain.response(w), reference(Complex64::new(0.0, w)));
            assert!(
                (ours - exact).norm() <= 1e-12 * exact.norm(),
                "{what} at {w} rad/s: {ours} vs {exact}"
            );
        }
    };
    // mass: 1/(m s² + c s + k), and the tf [1], [m, c, k].
    let (m, c, k) = (0.2, 35.0, 4.4e6);
    let mass = plant_of(&format!(
        "[plant]\nkind = \"mass\"\nm = {m}\nc = {c}\nk = {k}\n"
    ));
    check(&mass, &|s| 1.0 / (m * s * s + c * s + k), "mass");
    let tf = plant_of(&format!(
        "[plant]\nkind = \"tf\"\nnum = [1.0]\nden = [{m}, {c}, {k}]\n"
    ));
    check(&mass, &|s| tf.response(s.im), "mass vs tf");
    let pure = plant_of("[plant]\nkind = \"mass\"\nm = 0.5\n");
    check(&pure, &|s| 1.0 / (0.5 * s * s), "pure mass");
    // zpk: k·Π(s − 2π z)/Π(s − 2π p), roots in Hz, a pair written once.
    let zpk = plant_of(
        "[plant]\nkind = \"zpk\"\nzeros = [-40.0, [-60.0, 700.0]]\npoles = [-5.0, [-8.0, 300.0], [-20.0, 1000.0], -3000.0]\nk = 2.5e10\n",
    );
    let zeros = [
        Complex64::new(-40.0, 0.0),
        Complex64::new(-60.0, 700.0),
        Complex64::new(-60.0, -700.0),
    ];
    let poles = [
        Complex64::new(-5.0, 0.0),
        Complex64::new(-8.0, 300.0),
        Complex64::new(-8.0, -300.0),
        Complex64::new(-20.0, 1000.0),
        Complex64::new(-20.0, -1000.0),
        Complex64::new(-3000.0, 0.0),
    ];
    let zpk_exact = |s: Complex64| {
        let num: Complex64 = zeros.iter().map(|z| s - two_pi * z).product();
        let den: Complex64 = poles.iter().map(|p| s - two_pi * p).product();
        2.5e10 * num / den
    };
    check(&zpk, &zpk_exact, "zpk");
    // ss: C (sI − A)⁻¹ B + D by a complex linear solve, a different algorithm from the
    // block's (characteristic polynomials from eigenvalues, Horner).
    let a = [[0.0, 1.0, 0.0], [-2.0e5, -90.0, 3.0e2], [0.0, 0.0, -5.0e3]];
    let (b, cc, d) = ([0.0, 0.0, 5.0e3], [1.0e4, 2.0, 0.0], 0.0);
    let ss = plant_of(
        "[plant]\nkind = \"ss\"\na = [[0.0, 1.0, 0.0], [-2.0e5, -90.0, 3.0e2], [0.0, 0.0, -5.0e3]]\nb = [[0.0], [0.0], [5.0e3]]\nc = [[1.0e4, 2.0, 0.0]]\n",
    );
    let ss_exact = |s: Complex64| {
        let m = DMatrix::<Complex64>::from_fn(3, 3, |i, j| {
            let diag = if i == j { s } else { Complex64::new(0.0, 0.0) };
            diag - a[i][j]
        });
        let x = m
            .lu()
            .solve(&DVector::from_fn(3, |i, _| Complex64::new(b[i], 0.0)))
            .unwrap();
        (0..3).map(|i| x[i] * cc[i]).sum::<Complex64>() + d
    };
    check(&ss, &ss_exact, "ss");
    // Every kind with a delay: the same times e^{−jωτ}, as one more block.
    for (toml, exact) in [
        (format!("[plant]\nkind = \"mass\"\nm = {m}\nc = {c}\nk = {k}\ndelay_s = 4e-4\n"), &(|s: Complex64| 1.0 / (m * s * s + c * s + k)) as &dyn Fn(Complex64) -> Complex64),
        ("[plant]\nkind = \"zpk\"\nzeros = [-40.0, [-60.0, 700.0]]\npoles = [-5.0, [-8.0, 300.0], [-20.0, 1000.0], -3000.0]\nk = 2.5e10\ndelay_s = 4e-4\n".into(), &zpk_exact),
        ("[plant]\nkind = \"ss\"\na = [[0.0, 1.0, 0.0], [-2.0e5, -90.0, 3.0e2], [0.0, 0.0, -5.0e3]]\nb = [[0.0], [0.0], [5.0e3]]\nc = [[1.0e4, 2.0, 0.0]]\ndelay_s = 4e-4\n".into(), &ss_exact),
    ] {
        let delayed = plant_of(&toml);
        assert!(matches!(delayed.blocks.last(), Some(Block::Delay(_))));
        check(&delayed, &|s| exact(s) * (-s * 4e-4).exp(), &toml);
    }
}

/// What cannot take a delay says so, naming the key: the closed-loop flow (so the exact
/// periodic steady state and the poles), and the H_β LMI of the stability summary ("n/a:
/// delay — see θ_N"); the exact simulation takes it (`simulation::delayed`, checked in
/// `delayed_exact`); bad values of the new keys are errors naming them.
#[test]
fn a_delay_is_refused_where_it_cannot_be_taken_and_bad_keys_are_named() {
    use resetshape::simulation::hybrid::{simulate_exact, ExactOptions};
    let p = problem(
        &(mass_loop(3e-4)
            + "[cglp]\nmode = \"fixed\"\nfr_hz = 60.0\nff_hz = 2000.0\ngamma = 0.3\n"),
    );
    let lp = ResetLoop::from_chains(1e5, &p.linear, &p.plant).unwrap();
    let err = lp.closed_loop().unwrap_err().to_string();
    assert!(
        err.contains("delay_s") && err.contains("exact periodic steady state"),
        "{err}"
    );
    let run = simulate_exact(
        &lp,
        &Reference::Step { amplitude: 1.0 },
        &ExactOptions::new(0.01, 1e-5),
    )
    .unwrap();
    assert_eq!(run.y.len(), 1001);
    let report = resetshape_app::design::design(&p, &resetshape::progress::NoProgress).unwrap();
    let json = serde_json::to_string(&report).unwrap();
    assert!(
        json.contains("n/a: delay — see θ_N"),
        "no n/a verdict in the design's JSON"
    );
    assert!(json.contains("\"base_linear_method\":\"nyquist\""));

    for (toml, key) in [
        (
            "[plant]\nkind = \"mass\"\nm = 1.0\ndelay_s = -1e-3\n",
            "plant.delay_s",
        ),
        (
            "[plant]\nkind = \"mass\"\nm = 1.0\ndelay_s = 0.5\n",
            "plant.delay_s",
        ),
        ("[plant]\nkind = \"mass\"\nm = -1.0\n", "plant.m"),
        (
            "[plant]\nkind = \"zpk\"\npoles = [100.0]\nk = 1.0\n",
            "plant.poles",
        ),
        (
            "[plant]\nkind = \"zpk\"\nzeros = [-1.0, -2.0]\npoles = [-3.0]\nk = 1.0\n",
            "plant.zeros",
        ),
        (
            "[plant]\nkind = \"ss\"\na = [[-1.0]]\nb = [[1.0], [2.0]]\nc = [[1.0]]\n",
            "plant.b",
        ),
        (
            "[plant]\nkind = \"zpk\"\npoles = [[-1.0, 2.0, 3.0]]\nk = 1.0\n",
            "plant.poles",
        ),
    ] {
        let text = format!("{toml}[uncertainty]\nkappa_max = 1.3\n[requirements]\npm_min_deg = 20.0\npm_max_deg = 40.0\n[[linear]]\nkind = \"gain\"\nk = 1.0\ndelay_s = 1e-4\n");
        let e = error(&text);
        assert!(e.contains(key), "{key}: {e}");
    }
    let e = error(&mass_loop(1e-4).replace("fi_hz = 5.0", "fi_hz = 5.0\ndelay_s = nan"));
    assert!(e.contains("linear[0].delay_s"), "{e}");
}
