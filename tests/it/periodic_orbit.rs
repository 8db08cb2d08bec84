//! The exact periodic orbit with any number of resets per period
//! (`closed_loop::periodic_orbit`), against two independent references: the event-located
//! hybrid simulator run for many periods (a time-stepping algorithm; agreement to 1e-6
//! relative once the transient has died out), and the closed-form two-resets steady state
//! (`closed_loop::steady_state`, linear algebra without time stepping; 1e-9) where its
//! hypothesis holds. Loops: the paper's CgLp on P-621, the same CgLp with a 1000/3000 Hz
//! lead in its reset trigger (6 resets per period at 5–150 Hz), and a FORE loop of its own.

use nalgebra::{DMatrix, DVector, RowDVector};
use resetshape::closed_loop::periodic_orbit::{periodic_orbit, OrbitSettings, PeriodicOrbit};
use resetshape::closed_loop::pseudo_sensitivity::HarmonicSettings;
use resetshape::closed_loop::steady_state::periodic_steady_state;
use resetshape::lti::statespace::StateSpace;
use resetshape::progress::NoProgress;
use resetshape::reset::ResetElement;
use resetshape::simulation::{simulate_exact, ExactOptions, Reference, ResetLoop};
use resetshape_app::config::{Config, P621_TOML};
use resetshape_app::design::{design_with, Scope};
use resetshape_app::time_response::controllers;
use std::f64::consts::PI;
use std::path::Path;

/// The CgLp loop of a configuration text at plant gain `kappa`, and κ̄.
pub fn cglp_loop(text: &str, kappa_of: impl Fn(f64) -> f64) -> ResetLoop {
    let p = Config::from_toml(text, "test")
        .unwrap()
        .problem(Path::new("."))
        .unwrap();
    let r = design_with(&p, Scope::Loops, &NoProgress).unwrap();
    let c = controllers(&p, &r)
        .unwrap()
        .into_iter()
        .find(|c| c.name == "cglp")
        .unwrap();
    ResetLoop::from_chains(c.kp, &c.chain, &p.plant)
        .unwrap()
        .with_plant_gain(kappa_of(p.requirements.kappa_max()))
}

/// The paper's CgLp with the issue's 1000/3000 Hz lead in its reset trigger.
pub fn shaped_toml() -> String {
    P621_TOML.replacen(
        "gamma = 0.3",
        "gamma = 0.3\nshaping_f_zero_hz = 1000.0\nshaping_f_pole_hz = 3000.0",
        1,
    )
}

/// e → 2·FORE(50 Hz, γ = 0.2) → 30/(s + 10): pairs of close resets at low frequency.
fn own_loop() -> ResetLoop {
    ResetLoop::new(
        StateSpace::gain(2.0),
        Some(ResetElement::fore(50.0, 0.2).unwrap()),
        StateSpace::gain(1.0),
        StateSpace::new(
            DMatrix::from_element(1, 1, -10.0),
            DVector::from_element(1, 10.0),
            RowDVector::from_element(1, 30.0),
            0.0,
        )
        .unwrap(),
    )
    .unwrap()
}

fn orbit(lp: &ResetLoop, f_hz: f64) -> PeriodicOrbit {
    let t = std::time::Instant::now();
    let o = periodic_orbit(lp, 2.0 * PI * f_hz, &OrbitSettings::default()).unwrap();
    eprintln!(
        "{f_hz} Hz: {} resets, |e1| {:.9}, peak {:.9}, multiplier {:.4}, {} iterations, \
         residual {:.1e}, {} steps, {:.1} ms",
        o.resets_per_period(),
        o.e1().norm(),
        o.e_peak,
        o.multiplier,
        o.iterations,
        o.residual,
        o.steps_per_period,
        t.elapsed().as_secs_f64() * 1e3
    );
    o
}

/// The simulated steady state (last period after `periods`): first harmonic, peak of
/// `|e|`, resets in the last period.
fn simulated(lp: &ResetLoop, f_hz: f64, periods: usize) -> (f64, f64, usize) {
    let t_end = periods as f64 / f_hz;
    let tr = simulate_exact(
        lp,
        &Reference::Sine {
            amplitude: 1.0,
            f_hz,
        },
        &ExactOptions::new(t_end, 1.0 / (f_hz * 20000.0)),
    )
    .unwrap();
    let h = resetshape::simulation::SteadyStateHarmonics::of(&tr, f_hz, 1, 1).unwrap();
    let t0 = t_end - 1.0 / f_hz;
    let i0 = tr.t_s.partition_point(|&t| t < t0);
    let peak = tr.e[i0..].iter().fold(0.0_f64, |m, x| m.max(x.abs()));
    let resets = tr.reset_times_s.iter().filter(|&&t| t > t0).count();
    (h.e[0].amplitude, peak, resets)
}

fn check_against_simulation(name: &str, lp: &ResetLoop, cases: &[(f64, usize)]) {
    for &(f, periods) in cases {
        let o = orbit(lp, f);
        let (e1, peak, resets) = simulated(lp, f, periods);
        let (d1, dp) = (e1 / o.e1().norm() - 1.0, peak / o.e_peak - 1.0);
        eprintln!("{name} {f} Hz: simulated {resets} resets, |e1| {d1:+.2e}, peak {dp:+.2e}");
        assert_eq!(resets, o.resets_per_period(), "{name} {f} Hz");
        assert!(d1.abs() < 1e-6, "{name} {f} Hz: first harmonic {d1:e}");
        assert!(dp.abs() < 1e-6, "{name} {f} Hz: peak {dp:e}");
    }
}

#[test]
fn orbit_matches_long_exact_simulation_on_the_papers_cglp() {
    let lp = cglp_loop(P621_TOML, |k| k);
    check_against_simulation("paper κ̄", &lp, &[(20.0, 12), (250.0, 60), (330.0, 60)]);
}

#[test]
fn orbit_matches_long_exact_simulation_on_the_shaped_cglp() {
    let lp = cglp_loop(&shaped_toml(), |_| 1.0);
    check_against_simulation("shaped κ = 1", &lp, &[(5.0, 6), (50.0, 20), (150.0, 40)]);
    let lp = cglp_loop(&shaped_toml(), |k| k);
    check_against_simulation("shaped κ̄", &lp, &[(100.0, 30), (250.0, 60), (330.0, 60)]);
}

#[test]
fn orbit_matches_long_exact_simulation_on_a_fore_loop() {
    check_against_simulation("own", &own_loop(), &[(3.0, 12), (40.0, 60), (200.0, 200)]);
}

#[test]
fn orbit_equals_the_two_resets_steady_state_where_it_applies() {
    let settings = HarmonicSettings::default();
    let loops = [
        ("paper κ = 1", cglp_loop(P621_TOML, |_| 1.0)),
        ("paper κ̄", cglp_loop(P621_TOML, |k| k)),
        ("shaped κ̄", cglp_loop(&shaped_toml(), |k| k)),
        ("own", own_loop()),
    ];
    let mut compared = 0;
    for (name, lp) in &loops {
        for f in [20.0, 80.0, 250.0, 330.0, 600.0] {
            let Ok(two) = periodic_steady_state(lp, 2.0 * PI * f, &settings) else {
                continue;
            };
            let o = orbit(lp, f);
            assert_eq!(o.resets_per_period(), 2, "{name} {f} Hz");
            let d1 = (o.e1() - two.e_odd[0]).norm() / two.e_odd[0].norm();
            let dp = (o.e_peak - two.e_peak).abs() / two.e_peak;
            let th = two.reset_phase.unwrap();
            let dth = o
                .reset_phases
                .iter()
                .map(|p| {
                    let d = (p - th).rem_euclid(PI);
                    d.min(PI - d)
                })
                .fold(0.0_f64, f64::max);
            eprintln!("{name} {f} Hz: e1 {d1:.1e}, peak {dp:.1e}, reset phase {dth:.1e}");
            assert!(d1 < 1e-9 && dp < 1e-9 && dth < 1e-9, "{name} {f} Hz");
            compared += 1;
        }
    }
    assert!(compared >= 8, "{compared} compared");
}

#[test]
fn the_shaped_cglp_resets_six_times_per_period_from_5_to_150_hz() {
    // The issue's count (its simulation): 6 resets per period on sines of 5–150 Hz.
    for kappa in ["1", "κ̄"] {
        let lp = cglp_loop(&shaped_toml(), |k| if kappa == "1" { 1.0 } else { k });
        orbit(&lp, 1.0);
        for f in [5.0, 10.0, 30.0, 100.0, 150.0] {
            let o = orbit(&lp, f);
            eprintln!("κ = {kappa}, {f} Hz: {} resets", o.resets_per_period());
            assert_eq!(o.resets_per_period(), 6, "κ = {kappa}, {f} Hz");
        }
    }
}

/// The prediction error of the CgLp of `text` at plant gain κ (`kappa_max`: κ̄) and `f_hz`.
fn df_point(
    text: &str,
    kappa_max: bool,
    f_hz: f64,
) -> resetshape::closed_loop::df_prediction::DfPoint {
    let p = Config::from_toml(text, "test")
        .unwrap()
        .problem(Path::new("."))
        .unwrap();
    let r = design_with(&p, Scope::Loops, &NoProgress).unwrap();
    let c = r.cglp.as_ref().unwrap();
    let controller = c.params.chain().unwrap().then(&p.linear);
    let kappa = if kappa_max {
        p.requirements.kappa_max()
    } else {
        1.0
    };
    let d = resetshape::closed_loop::df_prediction::df_prediction_at(
        &controller,
        &p.plant,
        c.sweep.kp,
        kappa,
        f_hz,
    )
    .unwrap();
    eprintln!(
        "κ {kappa} {f_hz} Hz: first harmonic {:+.2} %, peak {:+.2} %, {} resets",
        100.0 * d.first_harmonic_rel_dev,
        100.0 * d.peak_rel_dev,
        d.resets_per_period
    );
    d
}

#[test]
fn prediction_error_reproduces_the_issues_simulation() {
    // Reference: the issue's independent simulation (issue 28). The shaped CgLp (fc(1)
    // 324.1 Hz): peak error +6.6 % at 250 Hz and +10.7 % at 330 Hz at κ̄, against +5.1 %
    // and +2.0 % for the paper's unshaped CgLp; ±0.3 points. Resets per period: the issue
    // says two near the cross-over; the orbit (and the long simulation of
    // `orbit_matches_long_exact_simulation_on_the_shaped_cglp`) has 6 at 250 Hz, 2 at 330 Hz.
    for (text, f, want, resets) in [
        (shaped_toml(), 250.0, 6.6, 6),
        (shaped_toml(), 330.0, 10.7, 2),
        (P621_TOML.to_string(), 250.0, 5.1, 2),
        (P621_TOML.to_string(), 330.0, 2.0, 2),
    ] {
        let d = df_point(&text, true, f);
        assert_eq!(d.resets_per_period, resets, "{f} Hz");
        assert!(
            (100.0 * d.peak_rel_dev - want).abs() <= 0.3,
            "{f} Hz: {:+.2} % vs {want} %",
            100.0 * d.peak_rel_dev
        );
    }
    // With 6 resets per period at 5–150 Hz the first harmonic is within 0.0–0.9 % of
    // |𝒮1|·A and the peak within 0.0–0.6 % of |𝒮∞|·A (the issue's one-decimal figures:
    // bounds 0.95 % and 0.65 %).
    for kappa_max in [false, true] {
        for f in [5.0, 20.0, 60.0, 150.0] {
            let d = df_point(&shaped_toml(), kappa_max, f);
            assert_eq!(d.resets_per_period, 6, "{f} Hz");
            assert!(d.first_harmonic_rel_dev.abs() < 0.0095, "{f} Hz: {d:?}");
            assert!(d.peak_rel_dev.abs() < 0.0065, "{f} Hz: {d:?}");
        }
    }
}

#[test]
fn design_reports_the_prediction_error_of_the_cglp() {
    // `design` on the shaped CgLp: the JSON curve `cglp.df_prediction` (κ = 1 and κ̄, 40
    // frequencies each from the analysis grid's 1 Hz to fc(κ̄)), no null, every point also
    // given by `df_prediction_at` (the same orbit, one point at a time), and the text line
    // naming the largest deviation of the curve.
    let p = Config::from_toml(&shaped_toml(), "shaped")
        .unwrap()
        .problem(Path::new("."))
        .unwrap();
    let loops = design_with(&p, Scope::Loops, &NoProgress).unwrap();
    let c = loops.cglp.as_ref().unwrap();
    let t = std::time::Instant::now();
    let d = resetshape_app::design::cglp_df_prediction(&p, c, &NoProgress).unwrap();
    eprintln!(
        "df_prediction: {} points in {:.2} s, worst {:?}, resets {:?}",
        d.f_hz.len(),
        t.elapsed().as_secs_f64(),
        d.worst(),
        d.resets_range()
    );
    assert!(d.undefined.is_empty(), "{:?}", d.undefined);
    // 80 grid points and at most 4 refined ones (the largest deviation of each kind per κ).
    let n = d.f_hz.len();
    assert!((80..=84).contains(&n), "{n}");
    assert!((d.f_hz[0] - 1.0).abs() < 1e-9);
    assert!((d.f_hz[n - 1] - c.sweep.fc_hz.worst).abs() < 1e-9 * c.sweep.fc_hz.worst);
    let controller = c.params.chain().unwrap().then(&p.linear);
    let w = d.worst().unwrap();
    let i_worst = (0..n)
        .find(|&i| d.f_hz[i] == w.f_hz && d.kappa[i] == w.kappa)
        .unwrap();
    for i in [0, 30, n - 1, i_worst] {
        let q = resetshape::closed_loop::df_prediction::df_prediction_at(
            &controller,
            &p.plant,
            c.sweep.kp,
            d.kappa[i],
            d.f_hz[i],
        )
        .unwrap();
        assert_eq!(q.peak_rel_dev, d.peak_rel_dev[i]);
        assert_eq!(q.resets_per_period, d.resets_per_period[i]);
    }
    let mut with = c.clone();
    with.df_prediction = Some(d.clone());
    let json = serde_json::to_value(&with).unwrap();
    let curve = &json["df_prediction"];
    for key in [
        "f_hz",
        "kappa",
        "first_harmonic_rel_dev",
        "peak_rel_dev",
        "resets_per_period",
    ] {
        let a = curve[key].as_array().unwrap();
        assert_eq!(a.len(), n, "{key}");
        assert!(a.iter().all(|v| v.is_number()), "{key}");
    }
    let line = resetshape_app::df_text::df_prediction_text(&d);
    eprintln!("{line}");
    assert!(
        line.contains(&format!("{:+.1} %", 100.0 * w.rel_dev)),
        "{line}"
    );
    // The worst point is the largest deviation of the JSON arrays.
    let largest = ["first_harmonic_rel_dev", "peak_rel_dev"]
        .iter()
        .flat_map(|k| {
            curve[k]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_f64().unwrap())
        })
        .fold(0.0_f64, |m, v| if v.abs() > m.abs() { v } else { m });
    assert_eq!(largest, w.rel_dev);
    assert!(line.contains("resets per period 2–6"), "{line}");
}

#[test]
fn an_orbit_that_does_not_exist_is_an_error_and_an_undefined_point() {
    // Positive feedback (gain −2) on the FORE loop: its base-linear closed loop has the pole
    // −10 + 600 > 0 (closed form of 1 + L = 0 at low frequency), so no orbit attracts:
    // Newton either finds the repelling orbit (multiplier > 1) or does not converge.
    use resetshape::closed_loop::block::{Block, Chain};
    use resetshape::closed_loop::df_prediction::df_prediction;
    use resetshape::lti::transfer_function::TransferFunction;
    let controller = Chain::new(vec![Block::Reset(ResetElement::fore(50.0, 0.2).unwrap())]);
    let p = TransferFunction::new("P", &[300.0], &[1.0, 10.0]).unwrap();
    let plant = Chain::new(vec![Block::rational("P", p)]);
    let d = df_prediction(
        &controller,
        &plant,
        -2.0,
        &[1.0],
        10.0,
        100.0,
        3,
        &NoProgress,
    )
    .unwrap();
    assert!(d.f_hz.is_empty() && d.worst().is_none());
    assert_eq!(d.undefined.len(), 3, "{:?}", d.undefined);
    assert!(
        d.undefined
            .values()
            .all(|why| why.contains("does not attract") || why.contains("did not converge")),
        "{:?}",
        d.undefined
    );
    let line = resetshape_app::df_text::df_prediction_text(&d);
    assert!(
        line.contains("3 points without a periodic orbit, e.g. kappa="),
        "{line}"
    );
    // A bounded iteration count that is too small says so.
    let lp = cglp_loop(P621_TOML, |k| k);
    let few = OrbitSettings {
        max_iterations: 0,
        ..OrbitSettings::default()
    };
    let e = periodic_orbit(&lp, 2.0 * PI * 330.0, &few)
        .unwrap_err()
        .to_string();
    assert!(e.contains("did not converge in 0 iterations"), "{e}");
    // Bad input names the argument.
    let e = periodic_orbit(&lp, -1.0, &OrbitSettings::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("omega"), "{e}");
}

/// A pass of the period map stops at `max_resets_per_period` resets with the reason. The
/// paper's CgLp at 100 Hz resets twice per period: a bound of 1 stops it, the default
/// (`ORBIT_MAX_RESETS`) does not. With the P-621's resonance overdamped (ζm = 2 instead of
/// 0.0089, a fuzzed configuration whose design took 20 s) the loop at κ̄ and 1 Hz chatters:
/// the exact simulator (an independent integrator) resets more than `ORBIT_MAX_RESETS`
/// times in its first period, and the orbit is refused as chattering instead of being
/// iterated over thousands of resets per pass.
#[test]
fn a_chattering_loop_is_refused_at_the_reset_bound() {
    use resetshape::closed_loop::periodic_orbit::ORBIT_MAX_RESETS;
    let lp = cglp_loop(P621_TOML, |k| k);
    let w = 2.0 * PI * 100.0;
    assert_eq!(orbit(&lp, 100.0).resets_per_period(), 2);
    let one = OrbitSettings {
        max_resets_per_period: 1,
        ..OrbitSettings::default()
    };
    let e = periodic_orbit(&lp, w, &one).unwrap_err().to_string();
    assert!(
        e.contains("chatters: more than 1 resets in one period"),
        "{e}"
    );

    let overdamped = P621_TOML.replacen("zeta_m = 0.0089 ", "zeta_m = 2.0 ", 1);
    assert_ne!(overdamped, P621_TOML);
    let lp = cglp_loop(&overdamped, |k| k);
    let tr = simulate_exact(
        &lp,
        &Reference::Sine {
            amplitude: 1.0,
            f_hz: 1.0,
        },
        &ExactOptions::new(1.0, 1e-5),
    )
    .unwrap();
    eprintln!(
        "simulated: {} resets in the first period",
        tr.reset_times_s.len()
    );
    assert!(tr.reset_times_s.len() > ORBIT_MAX_RESETS);
    let t = std::time::Instant::now();
    let e = periodic_orbit(&lp, 2.0 * PI, &OrbitSettings::default())
        .unwrap_err()
        .to_string();
    eprintln!("{e} ({:.0} ms)", t.elapsed().as_secs_f64() * 1e3);
    assert!(
        e.contains(&format!("chatters: more than {ORBIT_MAX_RESETS} resets")),
        "{e}"
    );
}
