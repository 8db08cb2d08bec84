//! The hysteresis commands, the κ interval from loops, and the closed loop with the
//! hysteretic stage (docs/method.md §8). Data: the SYNTHETIC loops in `data/` (see data/README.md),
//! checked against their generating models `data/*_true.json` and the numbers the README
//! publishes for them. Run with `--nocapture` to see the measured numbers.

use std::path::{Path, PathBuf};

use resetshape::closed_loop::reset_loop::ResetLoop;
use resetshape::hysteresis::equivalent_gain::first_harmonic;
use resetshape::hysteresis::uncertainty::loading_curve;
use resetshape_app::files::load_loops;

/// κ from the loops in `path` (the configuration's `from = "hysteresis"`).
fn kappa_from_hysteresis(
    path: &Path,
    ranges_v: &[f64],
    offset_v: f64,
    compensated: bool,
    model: ModelKind,
) -> resetshape::Result<resetshape::hysteresis::KappaFromHysteresis> {
    resetshape::hysteresis::kappa_from_loops(
        &load_loops(path)?,
        ranges_v,
        offset_v,
        compensated,
        model,
    )
}
use resetshape::hysteresis::{
    equivalent_gain, fit_pi, pi_with_kappa_max, Compensation, FitSettings, FittedModel, Hysteresis,
    InverseCompensator, ModelKind, PiFitOptions, PiModel,
};
use resetshape::lti::statespace::StateSpace;
use resetshape::progress::NoProgress;
use resetshape::simulation::{simulate_sampled, Metrics, Reference};
use resetshape::simulation::{travel_range_steps, TravelRangeOptions};
use resetshape::Error;
use resetshape_app::config::Config;
use resetshape_app::design::design;
use resetshape_app::hysteresis_fit::{fit_command, fit_command_with, gain_command, load_model};
use resetshape_app::hysteresis_steps::{cglp_loop, cglp_loop_split};

/// The paper's CgLp loop as designed from the built-in P-621 configuration: whole, and
/// split into the mechanics loop and the amplifier `Pe` in front of the hysteresis.
fn p621_cglp_loops() -> (ResetLoop, ResetLoop, StateSpace) {
    let problem = Config::p621().problem(Path::new(".")).unwrap();
    let report = design(&problem, &NoProgress).unwrap();
    let lp = cglp_loop(&problem, &report).unwrap();
    let (mech, pe) = cglp_loop_split(&problem, &report).unwrap();
    (lp, mech, pe.expect("the piezo plant has the amplifier Pe"))
}

/// Noise standard deviation of the synthetic loops (µm), data/README.md.
const NOISE_UM: f64 = 0.05;
/// Travel ranges of the synthetic loops (V), data/README.md.
const RANGES_V: [f64; 5] = [1.0, 2.5, 5.0, 7.5, 10.0];
const AMPLITUDES_V: [f64; 5] = [0.5, 1.25, 2.5, 3.75, 5.0];
/// Equivalent gains of the PI truth published in data/README.md (µm/V, 3 digits).
const README_PI_GAINS: [f64; 5] = [3.34, 5.31, 7.71, 9.37, 10.53];
/// The κ̄ the PI truth was scaled to (data/README.md: "215 %" read as κ̄ = 3.15).
const README_PI_KAPPA: f64 = 3.15;
/// The design's interval (Table 1, docs/method.md §1).
const KAPPA_MAX: f64 = 1.6165;

use crate::common::{data, truth_bouc_wen, truth_pi};

/// A fresh scratch directory under the target dir (no tempfile dependency).
fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("resetshape-hyst-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn floats(v: &serde_json::Value, key: &str) -> Vec<f64> {
    v[key]
        .as_array()
        .unwrap_or_else(|| panic!("`{key}` missing in {v}"))
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn fit_and_gain_commands_recover_the_pi_truth() {
    // References: the noise level σ = 0.05 µm of the data (a correct fit reaches it), the
    // equivalent gains of the generating PI model (data/p621_synthetic_pi_true.json, and the
    // README's published 3.34 … 10.53 µm/V, κ̄ = 3.15), and PI∘PI⁻¹ = identity (Krejčí &
    // Kuhnen 2001), which makes the compensated gain constant. Tolerances: fitted gains
    // within 1.5 % of the truth's (the fit's thresholds 0.25·i V are not the truth's), the
    // README's 3-digit numbers within 0.2 %, compensated κ̄ − 1 ≤ 1e-6.
    let dir = scratch("fit-pi");
    let out = dir.join("pi.json");
    let report = fit_command(&data("p621_synthetic_loops.csv"), ModelKind::Pi, Some(&out)).unwrap();
    println!(
        "PI fit: rms {:.4} µm, max {:.4} µm",
        report["rms_error_um"], report["max_error_um"]
    );
    assert_eq!(report["model"], "prandtl_ishlinskii");
    assert_eq!(report["loops"].as_array().unwrap().len(), 5);
    assert!(report["rms_error_um"].as_f64().unwrap() <= 1.5 * NOISE_UM);
    assert!(report["max_error_um"].as_f64().unwrap() <= 6.0 * NOISE_UM);
    let saved: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(saved["family"], "prandtl_ishlinskii");

    let g = gain_command(&out, &AMPLITUDES_V, 0.0, false).unwrap();
    let mut truth = truth_pi();
    let t = equivalent_gain(&mut truth, &AMPLITUDES_V, 0.0, Compensation::None).unwrap();
    let gains = floats(&g, "gain_um_per_v");
    let lags = floats(&g, "phase_lag_deg");
    for i in 0..5 {
        println!(
            "A = {:.2} V: fitted {:.4} µm/V lag {:.2}°, truth {:.4} µm/V lag {:.2}°, README {}",
            AMPLITUDES_V[i],
            gains[i],
            lags[i],
            t.gain_um_per_v[i],
            t.phase_lag_deg[i],
            README_PI_GAINS[i]
        );
        assert!(rel(gains[i], t.gain_um_per_v[i]) <= 0.015);
        assert!((lags[i] - t.phase_lag_deg[i]).abs() <= 1.0);
        assert!(rel(t.gain_um_per_v[i], README_PI_GAINS[i]) <= 2e-3);
    }
    let kappa = g["kappa_max"].as_f64().unwrap();
    println!("κ̄ fitted {kappa:.4}, truth {:.4}", t.kappa_max);
    assert!(rel(kappa, README_PI_KAPPA) <= 0.02);
    assert!(rel(t.kappa_max, README_PI_KAPPA) <= 1e-3);

    let c = gain_command(&out, &AMPLITUDES_V, 0.0, true).unwrap();
    let kc = c["kappa_max"].as_f64().unwrap();
    let gn = c["nominal_gain_um_per_v"].as_f64().unwrap();
    println!(
        "compensated by its own inverse: κ̄ − 1 = {:.2e}, g_n = {gn:.4}",
        kc - 1.0
    );
    assert!(kc - 1.0 <= 1e-6);
    assert!(rel(gn, gains[0]) <= 1e-9);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn fit_and_gain_commands_recover_the_bouc_wen_truth() {
    // Reference: the generating Bouc–Wen model (data/p621_synthetic_bouc_wen_true.json:
    // a = 15.603, A = 9.362 µm/V, β = 0.25, γ = 0.05 /V) and the README's equivalent gain
    // 6.41 … 10.71 µm/V, κ̄ = 1.67. Tolerances: a, A within 3 %, β + γ within 5 % (β and γ
    // separately are less well determined by unipolar loops: within 0.03 /V), gains
    // within 1 % of the truth's.
    let dir = scratch("fit-bw");
    let out = dir.join("bw.json");
    let report = fit_command(
        &data("p621_synthetic_bouc_wen.csv"),
        ModelKind::BoucWen,
        Some(&out),
    )
    .unwrap();
    println!("Bouc-Wen fit: rms {:.4} µm", report["rms_error_um"]);
    assert_eq!(report["model"], "bouc_wen");
    assert!(report["rms_error_um"].as_f64().unwrap() <= 1.5 * NOISE_UM);
    let FittedModel::BoucWen(fitted) = load_model(&out).unwrap() else {
        panic!("saved model is not Bouc-Wen")
    };
    let truth = truth_bouc_wen();
    let (f, t) = (fitted.parameters(), truth.parameters());
    println!(
        "a {:.4}/{:.4}, A {:.4}/{:.4}, β {:.4}/{:.4}, γ {:.4}/{:.4} (fitted/truth)",
        f.linear_gain,
        t.linear_gain,
        f.hysteretic_gain,
        t.hysteretic_gain,
        f.beta,
        t.beta,
        f.gamma,
        t.gamma
    );
    assert!(rel(f.linear_gain, t.linear_gain) <= 0.03);
    assert!(rel(f.hysteretic_gain, t.hysteretic_gain) <= 0.03);
    assert!(rel(f.beta + f.gamma, t.beta + t.gamma) <= 0.05);
    assert!((f.beta - t.beta).abs() <= 0.03 && (f.gamma - t.gamma).abs() <= 0.03);

    let g = gain_command(&out, &AMPLITUDES_V, 2.5, false).unwrap();
    let mut tm = truth.clone();
    let tg = equivalent_gain(&mut tm, &AMPLITUDES_V, 2.5, Compensation::None).unwrap();
    let gains = floats(&g, "gain_um_per_v");
    println!("gains fitted {gains:.4?}, truth {:.4?}", tg.gain_um_per_v);
    for (g, t) in gains.iter().zip(&tg.gain_um_per_v) {
        assert!(rel(*g, *t) <= 0.01);
    }
    assert!(
        (tg.gain_um_per_v[0] - 6.41).abs() <= 0.1 && (tg.gain_um_per_v[4] - 10.71).abs() <= 0.1
    );
    assert!((g["kappa_max"].as_f64().unwrap() - 1.67).abs() <= 0.03);
    let _ = std::fs::remove_dir_all(&dir);
}

/// κ̄ of the TRUE stage behind the fitted PI inverse, `stage ∘ Ĥ⁻¹(g_n·)`, at the command
/// amplitudes the estimate reports (g_n recovered from them: `φ̂(A_0)/B_0`).
fn exact_residual(
    stage: &mut dyn Hysteresis,
    fit: &PiModel,
    stage_amplitudes: &[f64],
    commands: &[f64],
    offset: f64,
) -> f64 {
    let g_n = loading_curve(fit, stage_amplitudes[0]) / commands[0];
    let mut comp = InverseCompensator::new(fit, g_n).unwrap();
    let gains: Vec<f64> = commands
        .iter()
        .map(|&b| {
            stage.reset();
            comp.reset();
            first_harmonic(&mut |u| stage.step(comp.step(u)), b, offset)
                .unwrap()
                .norm()
        })
        .collect();
    let max = gains.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let min = gains.iter().cloned().fold(f64::INFINITY, f64::min);
    max / min
}

#[test]
fn kappa_from_hysteresis_uncompensated_and_compensated() {
    // References: the README's κ̄ = 3.15 (PI data) and 1.67 (Bouc–Wen data) uncompensated;
    // compensated, the exact residual of the TRUE stage behind the fitted PI inverse at
    // the same stage motion, computed from the generating models. Tolerances on κ̄ below.
    let pi_csv = data("p621_synthetic_loops.csv");
    let bw_csv = data("p621_synthetic_bouc_wen.csv");

    let u = kappa_from_hysteresis(&pi_csv, &RANGES_V, 0.0, false, ModelKind::Pi).unwrap();
    println!(
        "PI data, uncompensated: κ = {:.4?}, κ̄ = {:.4}, nominal {:.4} µm/V",
        u.kappas, u.kappa_max, u.nominal_gain_um_per_v
    );
    assert!(rel(u.kappa_max, README_PI_KAPPA) <= 0.02);
    assert_eq!(u.kappas[0], 1.0);
    assert!(u.kappas.windows(2).all(|w| w[1] > w[0]));
    // Reference: a PI model's small-signal gain is its linear weight w0 (plays with r > A
    // do not move), so small_signal_kappa = w0 / nominal gain in closed form. (The truth's
    // is 1.781/3.342 = 0.533; the 20-play fit cannot resolve plays below 0.25 V.)
    let (fit, _) = fit_pi(&load_loops(&pi_csv).unwrap(), &PiFitOptions::default()).unwrap();
    let ss = u.small_signal_kappa.unwrap();
    let closed = fit.parameters().linear_weight / u.nominal_gain_um_per_v;
    println!(
        "small-signal κ {ss:.4}, closed form w0/g_min {closed:.4}, truth {:.4}",
        1.7812 / 3.3421
    );
    assert!(ss < 1.0 && (ss - closed).abs() <= 1e-3);

    let loops = load_loops(&pi_csv).unwrap();
    let (fit, _) = fit_pi(&loops, &PiFitOptions::default()).unwrap();
    let c = kappa_from_hysteresis(&pi_csv, &RANGES_V, 0.0, true, ModelKind::Pi).unwrap();
    let exact = exact_residual(
        &mut truth_pi(),
        &fit,
        &c.amplitudes_v,
        c.command_amplitudes_v.as_ref().unwrap(),
        0.0,
    );
    println!(
        "PI data, PI-compensated: κ = {:.4?}, κ̄ = {:.4}; exact residual of the truth κ̄ = {:.4}",
        c.kappas, c.kappa_max, exact
    );
    assert!((c.kappa_max - exact).abs() <= 0.01);
    assert!(c.kappa_max < 1.05);

    let ub = kappa_from_hysteresis(&bw_csv, &RANGES_V, 2.5, false, ModelKind::BoucWen).unwrap();
    println!("BW data, uncompensated (BW fit): κ̄ = {:.4}", ub.kappa_max);
    assert!((ub.kappa_max - 1.67).abs() <= 0.03);

    let bw_loops = load_loops(&bw_csv).unwrap();
    let (bw_pi_fit, _) = fit_pi(&bw_loops, &PiFitOptions::default()).unwrap();
    let on_data = kappa_from_hysteresis(&bw_csv, &RANGES_V, 2.5, true, ModelKind::Pi).unwrap();
    let on_model =
        kappa_from_hysteresis(&bw_csv, &RANGES_V, 2.5, true, ModelKind::BoucWen).unwrap();
    let exact_bw = exact_residual(
        &mut truth_bouc_wen(),
        &bw_pi_fit,
        &on_data.amplitudes_v,
        on_data.command_amplitudes_v.as_ref().unwrap(),
        2.5,
    );
    println!(
        "BW data, PI-compensated: κ̄ from the loops {:.4} (κ {:.4?}), from the BW fit {:.4} (κ {:.4?}), exact {:.4}",
        on_data.kappa_max, on_data.kappas, on_model.kappa_max, on_model.kappas, exact_bw
    );
    // the loop-based estimate is first order in the model error, which here reaches a
    // factor ~2 at the smallest range: 3 % of κ̄; the model-against-model one is exact up
    // to the Bouc–Wen fit's error: 0.01
    assert!(rel(on_data.kappa_max, exact_bw) <= 0.03);
    assert!((on_model.kappa_max - exact_bw).abs() <= 0.01);
    // the exact residual is *larger* than the uncompensated κ̄ (the default PI fit is poor
    // on small Bouc–Wen loops); the estimate must tell the same
    assert_eq!(on_data.kappa_max > ub.kappa_max, exact_bw > ub.kappa_max);
}

#[test]
fn malformed_inputs_give_clear_errors() {
    // Reference: the error contract (src/error.rs) — every message names the field.
    let dir = scratch("bad");
    let model = dir.join("m.json");
    fit_command(
        &data("p621_synthetic_loops.csv"),
        ModelKind::Pi,
        Some(&model),
    )
    .unwrap();
    let msg = |e: Error| e.to_string();
    for (amps, field) in [
        (vec![], "amplitudes_v"),
        (vec![1.0, -2.0], "amplitudes_v[1]"),
        (vec![f64::NAN], "amplitudes_v[0]"),
        (vec![f64::INFINITY], "amplitudes_v[0]"),
    ] {
        let e = msg(gain_command(&model, &amps, 0.0, false).unwrap_err());
        println!("{e}");
        assert!(e.contains(&format!("`{field}`")), "{e}");
    }
    let e = msg(gain_command(&model, &[1.0], f64::NAN, false).unwrap_err());
    assert!(e.contains("offset_v"), "{e}");

    // a model file of the wrong family / not a model / Bouc–Wen with compensation
    let bad = dir.join("bad.json");
    std::fs::write(&bad, r#"{"family": "preisach", "parameters": {}}"#).unwrap();
    let e = msg(gain_command(&bad, &[1.0], 0.0, false).unwrap_err());
    println!("{e}");
    assert!(e.contains("bad.json") && e.contains("family"), "{e}");
    std::fs::write(
        &bad,
        r#"{"family": "prandtl_ishlinskii", "parameters": {"thresholds": [-1]}}"#,
    )
    .unwrap();
    assert!(gain_command(&bad, &[1.0], 0.0, false).is_err());
    let bw = dir.join("bw.json");
    fit_command(
        &data("p621_synthetic_bouc_wen.csv"),
        ModelKind::BoucWen,
        Some(&bw),
    )
    .unwrap();
    let e = msg(gain_command(&bw, &[1.0], 0.0, true).unwrap_err());
    println!("{e}");
    assert!(e.contains("`compensated`") && e.contains("bouc_wen"), "{e}");

    // a failed fit must not destroy an existing model file, nor leave temporary files
    let csv = dir.join("broken.csv");
    std::fs::write(&csv, "t_s,u_v,y_um\n0,0,0\n1,abc,2\n").unwrap();
    let before = std::fs::read_to_string(&model).unwrap();
    let e = msg(fit_command(&csv, ModelKind::Pi, Some(&model)).unwrap_err());
    println!("{e}");
    assert!(e.contains("line 3") && e.contains("u_v"), "{e}");
    assert_eq!(std::fs::read_to_string(&model).unwrap(), before);
    let constant: String = (0..50).map(|k| format!("{k},1,{k}\n")).collect();
    std::fs::write(&csv, format!("t_s,u_v,y_um\n{constant}")).unwrap();
    let e = msg(fit_command(&csv, ModelKind::Pi, Some(&model)).unwrap_err());
    println!("{e}");
    assert!(e.contains("constant"), "{e}");
    assert_eq!(std::fs::read_to_string(&model).unwrap(), before);
    let e = msg(fit_command(
        &data("p621_synthetic_loops.csv"),
        ModelKind::Pi,
        Some(&dir.join("no/such/dir/m.json")),
    )
    .unwrap_err());
    println!("{e}");
    assert!(e.contains("no/such/dir/m.json"), "{e}");
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".tmp-"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");

    // fitting options are validated, and a rejected fit leaves the model file intact
    let settings = FitSettings {
        pi: PiFitOptions::with_plays(0),
        ..FitSettings::default()
    };
    let e = msg(fit_command_with(
        &data("p621_synthetic_loops.csv"),
        ModelKind::Pi,
        &settings,
        Some(&model),
    )
    .unwrap_err());
    println!("{e}");
    assert!(e.contains("`n_thresholds`"), "{e}");
    assert_eq!(std::fs::read_to_string(&model).unwrap(), before);

    // κ from data that cannot support the request
    let pi_csv = data("p621_synthetic_loops.csv");
    let e =
        msg(kappa_from_hysteresis(&pi_csv, &[1.0, 20.0], 0.0, false, ModelKind::Pi).unwrap_err());
    println!("{e}");
    assert!(
        e.contains("`ranges_v[1]`") && e.contains("cannot support"),
        "{e}"
    );
    let e = msg(kappa_from_hysteresis(&pi_csv, &[5.0], 0.0, false, ModelKind::Pi).unwrap_err());
    assert!(e.contains("`ranges_v`") && e.contains("two"), "{e}");
    let e = msg(kappa_from_hysteresis(&pi_csv, &[1.0, 3.0], 0.0, true, ModelKind::Pi).unwrap_err());
    println!("{e}");
    assert!(
        e.contains("`ranges_v[1]`") && e.contains("no measured loop"),
        "{e}"
    );
    let e =
        msg(kappa_from_hysteresis(&pi_csv, &[1.0, 0.0], 0.0, false, ModelKind::Pi).unwrap_err());
    assert!(e.contains("`ranges_v[1]`"), "{e}");
    let e = msg(kappa_from_hysteresis(
        Path::new("/nonexistent.csv"),
        &RANGES_V,
        0.0,
        false,
        ModelKind::Pi,
    )
    .unwrap_err());
    assert!(e.contains("/nonexistent.csv"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn cglp_with_hysteretic_stage_at_small_and_full_travel() {
    // Acceptance (docs/method.md §8): the paper's CgLp loop (Config::p621(), sampled at 1 MHz) with
    // the hysteresis between amplifier Pe and mechanics Pm, steps from 0.5 V to 10 V of
    // travel. References: the paper's overshoot band (CgLp 10–13 %, docs/method.md §7; asserted
    // ≤ 13.5 % as in tests/simulation.rs) and the same loop with a fixed linear plant at
    // κ = 1 (docs/method.md §7: 10.2 %, rise 0.62 ms), which an exactly compensated stage must
    // reproduce: asserted within 1 point and 0.05 ms for the fine compensator.
    let (lp, mech, pe) = p621_cglp_loops();
    let opts = TravelRangeOptions::default();
    let linear = |kappa: f64| {
        let r = Reference::Step { amplitude: 1.0 };
        let t = simulate_sampled(&lp.with_plant_gain(kappa), &r, &opts.sampled, None).unwrap();
        Metrics::of(&t, &r, None).unwrap()
    };
    let (l1, lk) = (linear(1.0), linear(KAPPA_MAX));
    println!(
        "fixed linear plant: κ=1 OS {:.2} % rise {:.3} ms; κ=κ̄ OS {:.2} % rise {:.3} ms",
        l1.overshoot_pct.unwrap(),
        l1.rise_time_s.unwrap() * 1e3,
        lk.overshoot_pct.unwrap(),
        lk.rise_time_s.unwrap() * 1e3
    );
    let travels = [0.5, 1.0, 2.0, 5.0, 10.0];
    let loops = load_loops(data("p621_synthetic_loops.csv")).unwrap();
    let truth = truth_pi();
    // (a) the stage, with a 20-play PI fit (0.25 V, the former default) as compensator
    let (fit20, _) = fit_pi(&loops, &PiFitOptions::with_plays(20)).unwrap();
    let default = travel_range_steps(
        &mech,
        Some(&pe),
        &FittedModel::Pi(truth.clone()),
        Some(&fit20),
        &travels,
        &opts,
    )
    .unwrap();
    // (b) a fine PI fit (80 plays on 0.0625 V, the truth's smallest threshold) compensating
    let fine_opts = PiFitOptions::with_plays(80);
    let (fit80, _) = fit_pi(&loops, &fine_opts).unwrap();
    let fine: Vec<_> = travel_range_steps(
        &mech,
        Some(&pe),
        &FittedModel::Pi(truth.clone()),
        Some(&fit80),
        &travels,
        &opts,
    )
    .unwrap()
    .into_iter()
    .filter(|s| s.compensated)
    .collect();
    // (c) a residual hysteresis spanning exactly the design's κ ∈ [1, 1.6165], small
    //     motions included (truth's plays scaled), without compensator
    let mut amps = vec![1e-3 * 0.25];
    amps.extend(travels.iter().map(|t| t / 2.0));
    let residual = pi_with_kappa_max(&truth, &amps, 0.0, KAPPA_MAX).unwrap();
    let res = travel_range_steps(
        &mech,
        Some(&pe),
        &FittedModel::Pi(residual),
        None,
        &travels,
        &opts,
    )
    .unwrap();
    // (d) the Bouc–Wen stage (the other family) behind a 20-play PI inverse fitted to its
    //     loops (a fine fit there gives w0 = 0, not invertible)
    let bw_loops = load_loops(data("p621_synthetic_bouc_wen.csv")).unwrap();
    let (bw_fit, _) = fit_pi(&bw_loops, &PiFitOptions::with_plays(20)).unwrap();
    let bw: Vec<_> = travel_range_steps(
        &mech,
        Some(&pe),
        &FittedModel::BoucWen(truth_bouc_wen()),
        Some(&bw_fit),
        &travels,
        &opts,
    )
    .unwrap();

    println!("stage / compensator        travel  κ̄ chain  secant κ  r µm     OS %     rise ms  settle ms  resets");
    let rows: Vec<(&str, &_)> = default
        .iter()
        .map(|s| {
            (
                if s.compensated {
                    "PI / 20-play inverse"
                } else {
                    "PI / none"
                },
                s,
            )
        })
        .chain(fine.iter().map(|s| ("PI / 80-play inverse", s)))
        .chain(res.iter().map(|s| ("PI κ̄=1.6165 / none", s)))
        .chain(bw.iter().map(|s| {
            (
                if s.compensated {
                    "BW / 20-play inverse"
                } else {
                    "BW / none"
                },
                s,
            )
        }))
        .collect();
    for (name, s) in &rows {
        let m = &s.metrics;
        println!(
            "{name:<26} {:5.1}  {:8.4}  {:8.4}  {:7.3}  {:7.2}  {:7.3}  {:9.3}  {:6}",
            s.travel_v,
            s.kappa_max,
            s.secant_kappa,
            s.reference_um,
            m.overshoot_pct.unwrap_or(f64::NAN),
            m.rise_time_s.unwrap_or(f64::NAN) * 1e3,
            m.settling_time_s.unwrap_or(f64::NAN) * 1e3,
            m.resets
        );
    }
    let os = |s: &resetshape::simulation::TravelRangeStep| s.metrics.overshoot_pct.unwrap();
    for (f, r) in fine.iter().zip(&res) {
        assert!(
            os(f) <= 13.5,
            "fine compensator, travel {}: {}",
            f.travel_v,
            os(f)
        );
        assert!((os(f) - l1.overshoot_pct.unwrap()).abs() <= 1.0);
        assert!((f.metrics.rise_time_s.unwrap() - l1.rise_time_s.unwrap()).abs() <= 0.05e-3);
        // the residual hysteresis is worse than a good compensator at every travel
        assert!(os(r) > os(f));
    }
    for s in default
        .iter()
        .filter(|s| s.compensated && s.travel_v >= 1.0)
    {
        assert!(
            os(s) <= 13.5,
            "default compensator, travel {}: {}",
            s.travel_v,
            os(s)
        );
    }
}

#[test]
fn split_operator_with_a_linear_stage_reproduces_the_linear_loop() {
    // Reference: the sampled simulator on the unsplit linear plant Pe·Pm (exact ZOH
    // propagation). A linear "hysteresis" (w0 = 2 µm/V, no plays) normalised to gain 1,
    // with Pe inside the operator, may differ only by the half-sample hold of Pe's output
    // (0.5 µs at 1 MHz against a 0.62 ms rise): overshoot within 0.05 points, rise time
    // within 1 µs, and the reference P(0)·1 V = Ke·Km = 4.986 µm.
    use resetshape::hysteresis::prandtl_ishlinskii::PiParameters;
    use resetshape::hysteresis::SignalUnit;
    let (lp, mech, pe) = p621_cglp_loops();
    let linear_stage = PiModel::new(PiParameters {
        thresholds: vec![1.0],
        weights: vec![0.0],
        linear_weight: 2.0,
        input_offset: 0.0,
        output_offset: 0.0,
        input_unit: SignalUnit::Volt,
        output_unit: SignalUnit::Micrometre,
    })
    .unwrap();
    let opts = TravelRangeOptions::default();
    let s = travel_range_steps(
        &mech,
        Some(&pe),
        &FittedModel::Pi(linear_stage),
        None,
        &[1.0],
        &opts,
    )
    .unwrap();
    let r = Reference::Step { amplitude: 1.0 };
    let t = simulate_sampled(&lp, &r, &opts.sampled, None).unwrap();
    let m = Metrics::of(&t, &r, None).unwrap();
    println!(
        "split linear stage: OS {:.4} % rise {:.4} ms r {:.4} µm; unsplit OS {:.4} % rise {:.4} ms",
        s[0].metrics.overshoot_pct.unwrap(),
        s[0].metrics.rise_time_s.unwrap() * 1e3,
        s[0].reference_um,
        m.overshoot_pct.unwrap(),
        m.rise_time_s.unwrap() * 1e3
    );
    assert!((s[0].reference_um - 10.0 * 0.4986).abs() <= 1e-9);
    assert!((s[0].metrics.overshoot_pct.unwrap() - m.overshoot_pct.unwrap()).abs() <= 0.05);
    assert!((s[0].metrics.rise_time_s.unwrap() - m.rise_time_s.unwrap()).abs() <= 1e-6);
}

/// Issue 24, item 6: the loop split where the hysteretic stage acts keeps the shaped CgLp's
/// trigger filter. Before the fix `split_at_stage` rebuilt the loop without it, so
/// `verify` and `hysteresis steps` ran another controller than the one whose κ band they
/// compare against: on `example p621-shaped` with a compensated fitted PI stage (κ̄ = 1 up
/// to numerics, so every response must lie in the design's own band) the CgLp's step
/// overshoot was 9.92 %, outside its promised 6.88–9.46 %.
#[test]
fn the_loop_split_at_the_stage_keeps_the_trigger_filter() {
    let config =
        Config::from_toml(resetshape_app::config::P621_SHAPED_TOML, "p621-shaped").unwrap();
    let problem = config.problem(Path::new(".")).unwrap();
    let report = design(&problem, &NoProgress).unwrap();
    let whole = cglp_loop(&problem, &report).unwrap();
    assert!(
        whole.trigger.is_some(),
        "the shaped example has a trigger filter"
    );
    let (mech, _) = cglp_loop_split(&problem, &report).unwrap();
    assert_eq!(mech.trigger, whole.trigger);
    assert_eq!(mech.factors, whole.factors);

    // The reproducer of the issue, as a user runs it.
    let dir = tempfile::tempdir().unwrap();
    let bin = env!("CARGO_BIN_EXE_resetshape");
    let run = |args: &[&str]| {
        let out = std::process::Command::new(bin)
            .args(args)
            .current_dir(dir.path())
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        out
    };
    std::fs::write(
        dir.path().join("s.toml"),
        run(&["example", "p621-shaped"]).stdout,
    )
    .unwrap();
    let loops = data("p621_synthetic_loops.csv");
    run(&[
        "hysteresis",
        "fit",
        loops.to_str().unwrap(),
        "--out",
        "pi.json",
    ]);
    run(&[
        "verify",
        "s.toml",
        "--hysteresis",
        "pi.json",
        "--compensated",
        "--travels-v",
        "1",
        "--no-recommend",
        "--json",
        "v.json",
    ]);
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("v.json")).unwrap()).unwrap();
    let step = v["cases"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["controller"] == "cglp" && c["reference"] == "step")
        .expect("the CgLp step case");
    let os = step["overshoot_pct"].as_f64().unwrap();
    let band = &step["promised_overshoot_pct"];
    let (lo, hi) = (band[0].as_f64().unwrap(), band[1].as_f64().unwrap());
    assert!(
        lo <= os && os <= hi,
        "CgLp step overshoot {os} % outside its promise {lo}–{hi} %"
    );
    assert_eq!(v["all_within_promise"], true, "{v}");
}
