//! The command line as a user meets it: the default run, examples, and every class of bad
//! input, which must exit non-zero with a message naming the field — never a panic — and
//! must leave already written files untouched.

use std::path::Path;
use std::process::{Command, Output};

fn resetshape(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_resetshape"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("binary runs")
}

fn p621_with(edit: impl Fn(String) -> String) -> String {
    edit(resetshape_app::config::P621_TOML.to_string())
}

/// Runs `design` on `toml`; asserts failure, no panic, and that stderr names `needle`.
fn rejects(toml: &str, needle: &str) {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("c.toml"), toml).unwrap();
    std::fs::write(dir.path().join("out.json"), "previous").unwrap();
    let out = resetshape(&["design", "c.toml", "--json", "out.json"], dir.path());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "accepted a bad config ({needle})");
    assert!(!err.contains("panicked"), "panic: {err}");
    assert!(
        err.contains(needle),
        "message `{err}` does not name `{needle}`"
    );
    let kept = std::fs::read_to_string(dir.path().join("out.json")).unwrap();
    assert_eq!(kept, "previous", "a failed run overwrote its output");
}

#[test]
fn default_run_reproduces_the_paper_design_as_json() {
    let dir = tempfile::tempdir().unwrap();
    let out = resetshape(&["design", "--json", "-"], dir.path());
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let l = &v["linear"];
    for key in [
        "f_b_hz",
        "f_B_hz",
        "kappa_bound",
        "kp",
        "pm_deg_min_over_kappa",
        "fc_mean_hz",
    ] {
        assert!(l[key].is_number(), "missing linear.{key}");
    }
    // Paper Table 2: KP* = 0.1303, fc 220 / 376 Hz.
    assert!((l["kp"].as_f64().unwrap() - 0.1303).abs() < 5e-5);
    assert!((l["fc_hz"]["nominal"].as_f64().unwrap() - 220.0).abs() < 0.5);
    assert!((l["fc_hz"]["worst"].as_f64().unwrap() - 376.0).abs() < 0.5);
    assert!((l["pm_deg"]["worst"].as_f64().unwrap() - 60.0).abs() < 0.01);
}

#[test]
fn example_config_round_trips_through_design() {
    let dir = tempfile::tempdir().unwrap();
    let out = resetshape(&["example", "p621"], dir.path());
    assert!(out.status.success());
    std::fs::write(dir.path().join("p621.toml"), &out.stdout).unwrap();
    let out = resetshape(&["design", "p621.toml"], dir.path());
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("KP*"));
}

#[test]
fn unknown_key_is_named() {
    rejects(
        &p621_with(|s| s.replace("ke = 10.0", "ke = 10.0\nkee = 3")),
        "kee",
    );
    rejects(&p621_with(|s| s + "\n[bogus]\nx = 1\n"), "bogus");
}

#[test]
fn non_positive_frequencies_are_named() {
    rejects(
        &p621_with(|s| s.replace("fi_hz = 300.0", "fi_hz = -300.0")),
        "linear[0].fi_hz",
    );
    rejects(
        &p621_with(|s| s.replace("fe_hz = 935.0", "fe_hz = 0.0")),
        "plant.fe_hz",
    );
    rejects(
        &p621_with(|s| s.replace("f_hz = 747.0", "f_hz = 0")),
        "linear[1].f_hz",
    );
}

#[test]
fn non_finite_numbers_are_named() {
    rejects(
        &p621_with(|s| s.replace("km = 0.4986", "km = nan")),
        "plant.km",
    );
    rejects(
        &p621_with(|s| s.replace("fm_hz = 747.0", "fm_hz = inf")),
        "plant.fm_hz",
    );
    rejects(
        &p621_with(|s| s.replace("kappa_max = 1.6165", "kappa_max = nan")),
        "kappa_max",
    );
}

#[test]
fn kappa_below_one_and_reversed_pm_bounds_are_named() {
    rejects(
        &p621_with(|s| s.replace("kappa_max = 1.6165", "kappa_max = 0.9")),
        "uncertainty.kappa_max",
    );
    rejects(
        &p621_with(|s| s.replace("pm_min_deg = 60.0", "pm_min_deg = 75.0")),
        "requirements.pm_max_deg",
    );
    rejects(
        &p621_with(|s| s.replace("zeta_m = 0.0089", "zeta_m = -0.01")),
        "plant.zeta_m",
    );
}

#[test]
fn unstable_and_improper_models_are_rejected() {
    let tf = |num: &str, den: &str| {
        p621_with(|s| {
            let start = s.find("[plant]").unwrap();
            let end = s.find("[uncertainty]").unwrap();
            format!(
                "{}[plant]\nkind = \"tf\"\nnum = {num}\nden = {den}\n\n{}",
                &s[..start],
                &s[end..]
            )
        })
    };
    rejects(&tf("[1.0]", "[1.0, -2.0]"), "unstable");
    rejects(&tf("[1.0, 0.0, 0.0]", "[1.0, 1.0]"), "improper");
    rejects(&tf("[1.0, nan]", "[1.0, 1.0]"), "plant.num[1]");
    rejects(&tf("[]", "[1.0, 1.0]"), "plant.num");
}

#[test]
fn empty_and_malformed_files_are_rejected() {
    rejects("", "empty");
    rejects("[plant\nkind=", "TOML parse error");
    let frf = |csv: &str, needle: &str| {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("frf.csv"), csv).unwrap();
        let toml = p621_with(|s| {
            let start = s.find("[plant]").unwrap();
            let end = s.find("[uncertainty]").unwrap();
            format!(
                "{}[plant]\nkind = \"frf\"\ncsv = \"frf.csv\"\n\n{}",
                &s[..start],
                &s[end..]
            )
        });
        std::fs::write(dir.path().join("c.toml"), toml).unwrap();
        let out = resetshape(&["design", "c.toml"], dir.path());
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success() && !err.contains("panicked"), "{err}");
        assert!(err.contains(needle), "`{err}` lacks `{needle}`");
    };
    frf("", "f_hz,re,im");
    frf("f_hz,re,im\n", "no data rows");
    frf("f_hz,re,im\n1,NaN,0\n2,1,0\n", "line 2");
    frf("f_hz,re,im\n1,1,0\n2,inf,0\n", "must be finite");
    frf("f_hz,re\n1,1\n2,1\n", "f_hz,re,im");
    frf("f_hz,re,im\n2,1,0\n1,1,0\n", "increase strictly");
    let dir = tempfile::tempdir().unwrap();
    let out = resetshape(&["design", "missing.toml"], dir.path());
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("missing.toml"));
}

#[test]
fn hosidf_json_has_the_documented_grid_and_harmonics() {
    let dir = tempfile::tempdir().unwrap();
    let out = resetshape(
        &[
            "hosidf",
            "--fr-hz",
            "324",
            "--gamma",
            "0.3",
            "--harmonics",
            "5",
            "--f-min-hz",
            "10",
            "--f-max-hz",
            "1000",
            "--points",
            "3",
            "--json",
            "-",
        ],
        dir.path(),
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    // Grid A·(B/A)^(i/(K−1)): 10, 100, 1000 Hz.
    let f: Vec<f64> = v["f_hz"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    for (a, b) in f.iter().zip([10.0, 100.0, 1000.0]) {
        assert!((a / b - 1.0).abs() < 1e-12);
    }
    let h = v["harmonics"].as_array().unwrap();
    assert_eq!(
        h.iter()
            .map(|x| x["n"].as_u64().unwrap())
            .collect::<Vec<_>>(),
        [1, 3, 5]
    );
    // Independent reference: eq. (16) closed form of the FORE SIDF at 100 Hz.
    let r1 = resetshape::reset::hosidf::fore_sidf_closed_form(
        2.0 * std::f64::consts::PI * 100.0,
        2.0 * std::f64::consts::PI * 324.0,
        0.3,
    );
    assert!((h[0]["re"][1].as_f64().unwrap() - r1.re).abs() < 1e-12);
    assert!((h[0]["im"][1].as_f64().unwrap() - r1.im).abs() < 1e-12);
    let bad = resetshape(&["hosidf", "--gamma", "1.5"], dir.path());
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("gamma"));
}

#[test]
fn analyze_writes_the_four_csv_files() {
    let dir = tempfile::tempdir().unwrap();
    let out = resetshape(
        &["analyze", "--csv", "curves", "--points", "50"],
        dir.path(),
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for f in [
        "open_loop.csv",
        "sensitivity.csv",
        "hosidf.csv",
        "pseudo_sensitivity.csv",
    ] {
        let text = std::fs::read_to_string(dir.path().join("curves").join(f)).unwrap();
        assert!(text.lines().count() > 50, "{f}");
    }
    let ps = std::fs::read_to_string(dir.path().join("curves/pseudo_sensitivity.csv")).unwrap();
    assert!(ps.starts_with("controller,kappa,f_hz,s1_abs,sinf_abs,t1_abs,tinf_abs"));
    assert!(ps.contains("cglp,1.6165,"));
}

#[test]
fn simulate_json_lists_the_three_controllers() {
    let dir = tempfile::tempdir().unwrap();
    let out = resetshape(&["simulate", "--json", "-", "--csv", "traces"], dir.path());
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let cases = v["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 3 * 3 * 2);
    for c in cases {
        for key in [
            "controller",
            "kappa",
            "reference",
            "overshoot_pct",
            "rise_time_s",
            "settling_time_s",
            "iae",
            "resets",
        ] {
            // Every metric is a number or named in `undefined` with its reason.
            let defined = c.get(key).is_some_and(|x| !x.is_null());
            let explained = c["undefined"][key].as_str().is_some_and(|r| !r.is_empty());
            assert!(defined ^ explained, "{key}: {c}");
        }
    }
    assert!(!String::from_utf8_lossy(&out.stdout).contains("null"));
    let names: std::collections::BTreeSet<&str> = cases
        .iter()
        .map(|c| c["controller"].as_str().unwrap())
        .collect();
    assert_eq!(
        names.into_iter().collect::<Vec<_>>(),
        ["cglp", "nonrobust_linear", "robust_linear"]
    );
    let traces = std::fs::read_dir(dir.path().join("traces"))
        .unwrap()
        .filter(|e| e.as_ref().unwrap().path().extension() == Some("csv".as_ref()))
        .count();
    assert_eq!(traces, 18);
    // Bad [simulation] values are named.
    rejects(
        &p621_with(|s| s.replace("dt_s = 1e-6", "dt_s = -1e-6")),
        "simulation.dt_s",
    );
    rejects(
        &p621_with(|s| s.replace("f_hz = 100.0", "f_hz = 0.0")),
        "simulation.references[1].f_hz",
    );
}

#[test]
fn kappa_from_hysteresis_loops_drives_the_design() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let out = resetshape(
        &["design", "configs/p621_hysteresis.toml", "--json", "-"],
        root,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let h = &v["uncertainty_from_hysteresis"];
    // Reference: the synthetic loops were generated for κ̄ = 3.15 over these ranges
    // (data/README.md); the PI fit of the noisy loops gives it within 2 %.
    let k = h["kappa_max"].as_f64().unwrap();
    assert!((k / 3.15 - 1.0).abs() < 0.02, "{k}");
    assert!(v["linear"]["robust"].as_bool().unwrap());
    // The design used that κ̄: fc(κ̄) is the phase-band edge fB, KP = 1/(κ̄|L̂(fB)|).
    let kp_nominal = 0.13028 * 1.6165 / k;
    assert!((v["linear"]["kp"].as_f64().unwrap() / kp_nominal - 1.0).abs() < 1e-3);
    // Both sources at once, or neither, are errors naming the field.
    rejects(
        &p621_with(|s| {
            s.replace(
                "kappa_max = 1.6165",
                "kappa_max = 1.6165\nfrom = \"hysteresis\"",
            )
        }),
        "uncertainty.from",
    );
    rejects(
        &p621_with(|s| s.replace("kappa_max = 1.6165", "from = \"hysteresis\"")),
        "uncertainty.loops_csv",
    );
    rejects(
        &p621_with(|s| s.replace("kappa_max = 1.6165", "")),
        "uncertainty.kappa_max",
    );
}

#[test]
fn hysteresis_fit_and_gain_commands() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("m.json");
    let loops = root.join("data/p621_synthetic_loops.csv");
    let out = resetshape(
        &[
            "hysteresis",
            "fit",
            loops.to_str().unwrap(),
            "--out",
            model.to_str().unwrap(),
            "--json",
            "-",
        ],
        dir.path(),
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    // Noise σ = 0.05 µm in the synthetic data: the fit reaches the noise level.
    assert!(v["rms_error_um"].as_f64().unwrap() < 0.075);
    assert!(v["max_error_um"].is_number() && v["model"].is_string());
    let out = resetshape(
        &[
            "hysteresis",
            "gain",
            model.to_str().unwrap(),
            "--amplitudes-v",
            "0.5,2.5,5",
            "--json",
            "-",
        ],
        dir.path(),
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let g: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in [
        "amplitudes_v",
        "gain_um_per_v",
        "phase_lag_deg",
        "kappa_max",
    ] {
        assert!(!g[key].is_null(), "missing {key}");
    }
    let floats = |key: &str| -> Vec<f64> {
        g[key]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect()
    };
    let (gains, lags) = (floats("gain_um_per_v"), floats("phase_lag_deg"));
    let kmax = g["kappa_max"].as_f64().unwrap();
    // Reference 1: the saved model's first harmonics computed here by a PI operator
    // written from its definition (`hysteresis::PlainPi`, not `PiModel`), one settling
    // period then one period at 4096 samples (plays are periodic after one period).
    // Tolerance 1e-9 relative (same model, two implementations: summation order only).
    // Reference 2: the generating truth (data/p621_synthetic_pi_true.json) through the
    // same code: its κ̄ over 0.5 … 5 V is 3.15 by construction (data/README.md: the play
    // weights were scaled by bisection to it), and the fitted gain may differ from the
    // truth's by no more than √2·rms(y_fit − y_true)/A over that steady period (Bessel's
    // inequality for the first Fourier coefficient of the difference).
    let fitted = match resetshape_app::hysteresis_fit::load_model(&model).unwrap() {
        resetshape::hysteresis::FittedModel::Pi(m) => m.parameters().clone(),
        other => panic!("fit saved {other:?}"),
    };
    let truth: resetshape::hysteresis::prandtl_ishlinskii::PiParameters = serde_json::from_str(
        &std::fs::read_to_string(root.join("data/p621_synthetic_pi_true.json")).unwrap(),
    )
    .unwrap();
    let steady = |p: &resetshape::hysteresis::prandtl_ishlinskii::PiParameters, a: f64| {
        let mut pi = crate::hysteresis::PlainPi::new(p);
        let u: Vec<f64> = (0..4096)
            .map(|k| a * (2.0 * std::f64::consts::PI * k as f64 / 4096.0).sin())
            .collect();
        u.iter().for_each(|&x| {
            pi.step(x);
        });
        u.iter().map(|&x| pi.step(x)).collect::<Vec<f64>>()
    };
    let first_harmonic = |y: &[f64], a: f64| {
        let (mut s, mut c) = (0.0, 0.0);
        for (k, yk) in y.iter().enumerate() {
            let th = 2.0 * std::f64::consts::PI * k as f64 / 4096.0;
            s += yk * th.sin();
            c += yk * th.cos();
        }
        num_complex::Complex64::new(s, c) * (2.0 / 4096.0) / a
    };
    let amps = [0.5, 2.5, 5.0];
    let mut truth_gains = Vec::new();
    let mut own = Vec::new();
    for (i, &a) in amps.iter().enumerate() {
        let (yf, yt) = (steady(&fitted, a), steady(&truth, a));
        let (nf, nt) = (first_harmonic(&yf, a), first_harmonic(&yt, a));
        let rms = (yf
            .iter()
            .zip(&yt)
            .map(|(p, q)| (p - q).powi(2))
            .sum::<f64>()
            / 4096.0)
            .sqrt();
        let bound = 2f64.sqrt() * rms / a;
        println!(
            "A = {a} V: CLI {:.6} µm/V, reference {:.6}, truth {:.6} (|Δ| ≤ {bound:.4})",
            gains[i],
            nf.norm(),
            nt.norm()
        );
        assert!((gains[i] / nf.norm() - 1.0).abs() < 1e-9, "A = {a}");
        assert!((lags[i] + nf.arg().to_degrees()).abs() < 1e-7, "A = {a}");
        assert!(
            (gains[i] - nt.norm()).abs() <= bound * (1.0 + 1e-9),
            "A = {a}"
        );
        own.push(nf.norm());
        truth_gains.push(nt.norm());
    }
    let ratio = |v: &[f64]| {
        v.iter().cloned().fold(0.0, f64::max) / v.iter().cloned().fold(f64::INFINITY, f64::min)
    };
    assert!((kmax / ratio(&own) - 1.0).abs() < 1e-9, "{kmax}");
    assert!((ratio(&truth_gains) - 3.15).abs() < 1e-3);
    // Malformed loop files and bad amplitudes are named errors.
    let bad = dir.path().join("bad.csv");
    std::fs::write(&bad, "t_s,u_v\n0,1\n").unwrap();
    let out = resetshape(&["hysteresis", "fit", bad.to_str().unwrap()], dir.path());
    assert!(!out.status.success() && !String::from_utf8_lossy(&out.stderr).contains("panicked"));
    let out = resetshape(
        &[
            "hysteresis",
            "gain",
            model.to_str().unwrap(),
            "--amplitudes-v",
            "-1",
        ],
        dir.path(),
    );
    assert!(String::from_utf8_lossy(&out.stderr).contains("--amplitudes-v[0]"));
}

#[test]
fn hysteresis_steps_with_and_without_compensation() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("m.json");
    let loops = root.join("data/p621_synthetic_loops.csv");
    let out = resetshape(
        &[
            "hysteresis",
            "fit",
            loops.to_str().unwrap(),
            "--out",
            model.to_str().unwrap(),
            "--json",
            "fit.json",
        ],
        dir.path(),
    );
    assert!(out.status.success());
    let out = resetshape(
        &[
            "hysteresis",
            "steps",
            model.to_str().unwrap(),
            "--travels-v",
            "1,10",
            "--compensated",
            "--json",
            "-",
        ],
        dir.path(),
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let steps = v.as_array().unwrap();
    assert_eq!(steps.len(), 4);
    // Reference: `StageLoop` (below), the same loop simulated in continuous time by this
    // test. The CLI runs a 1 MHz sampled controller (Tustin), whose deviations
    // from continuous time — the command hold (0.5 µs on average) and resets on the sample
    // after the crossing (< 1 µs late) — are delays of at most one sample. Tolerance: the
    // change of the reference's overshoot when a 1 µs delay is put in front of the
    // mechanics, plus 0.05 points for the reference's own step and hold (0.1 µs).
    // Compensated by its own exact inverse the stage is linear (κ = 1 at every travel,
    // the fixed-plant 10.24 %, docs/method.md §7: 10.2 %); uncompensated the synthetic
    // stage's gain reaches several times the designed κ̄ (overshoot far outside the paper's
    // 10–13 % band).
    let fitted = match resetshape_app::hysteresis_fit::load_model(&model).unwrap() {
        resetshape::hysteresis::FittedModel::Pi(m) => m.parameters().clone(),
        other => panic!("fit saved {other:?}"),
    };
    let kp = resetshape_app::design::design(
        &resetshape_app::config::Config::p621()
            .problem(Path::new("."))
            .unwrap(),
        &resetshape::progress::NoProgress,
    )
    .unwrap()
    .cglp
    .unwrap()
    .sweep
    .kp;
    let travels = [1.0, 10.0];
    for s in steps {
        let travel = s["travel_v"].as_f64().unwrap();
        let compensated = s["compensated"].as_bool().unwrap();
        let stage = (!compensated).then_some(&fitted);
        let lp = StageLoop::new(kp, stage, &travels);
        let (os0, r) = lp.step_overshoot_pct(travel, 0.0);
        let (os1, _) = lp.step_overshoot_pct(travel, 1e-6);
        let tol = (os1 - os0).abs() + 0.05;
        let os = s["metrics"]["overshoot_pct"].as_f64().unwrap();
        println!(
            "travel {travel} V, compensated {compensated}: CLI overshoot {os:.3} %, \
             continuous-time reference {os0:.3} % (±{tol:.3}; with 1 µs delay {os1:.3} %), \
             r {:.4} µm (reference {r:.4}), κ̄ {:.4} (reference {:.4})",
            s["reference_um"].as_f64().unwrap(),
            s["kappa_max"].as_f64().unwrap(),
            lp.kappa_max
        );
        assert!((os - os0).abs() <= tol, "{os} vs {os0} ± {tol}");
        assert!((s["reference_um"].as_f64().unwrap() / r - 1.0).abs() < 1e-9);
        assert!((s["kappa_max"].as_f64().unwrap() / lp.kappa_max - 1.0).abs() < 1e-9);
    }
}

/// The paper's CgLp loop (Table 1 plant, Table 2 controller, docs/method.md §7 order)
/// `e → KP → FORE → C_L → C_PI → C_N → Pe → ke·H_n(·/ke) → Pm → y`, written out here and
/// integrated in continuous time by classical RK4 (step 0.1 µs; resets located inside a
/// step by linear interpolation of e and applied there; the stage output held over a
/// step), as an independent reference for `hysteresis steps`. `H_n(x) = (H(x) − H(0))/G`
/// is the normalised stage of `resetshape::hysteresis::actuator` (its module doc): `H`
/// the PI stage (`crate::hysteresis::PlainPi`, not `PiModel`), `G` its smallest
/// first-harmonic gain over the small-signal amplitude 10⁻³·min(travel)/2 and each
/// travel/2; `None` for a stage compensated by its own exact inverse, `H_n(x) = x`.
struct StageLoop<'a> {
    kp: f64,
    stage: Option<&'a resetshape::hysteresis::prandtl_ishlinskii::PiParameters>,
    /// `G` (µm/V) and `H(0)` from the demagnetised state.
    g: f64,
    rest: f64,
    /// max/min gain over the normalisation amplitudes.
    kappa_max: f64,
}

impl<'a> StageLoop<'a> {
    fn new(
        kp: f64,
        stage: Option<&'a resetshape::hysteresis::prandtl_ishlinskii::PiParameters>,
        travels: &[f64],
    ) -> Self {
        let Some(p) = stage else {
            return Self {
                kp,
                stage,
                g: 1.0,
                rest: 0.0,
                kappa_max: 1.0,
            };
        };
        let min = travels.iter().cloned().fold(f64::INFINITY, f64::min);
        let amps: Vec<f64> = std::iter::once(1e-3 * min / 2.0)
            .chain(travels.iter().map(|t| t / 2.0))
            .collect();
        let gains: Vec<f64> = amps
            .iter()
            .map(|&a| {
                let mut pi = crate::hysteresis::PlainPi::new(p);
                let th = |k: usize| 2.0 * std::f64::consts::PI * k as f64 / 4096.0;
                (0..4096).for_each(|k| {
                    pi.step(a * th(k).sin());
                });
                let (mut s, mut c) = (0.0, 0.0);
                for k in 0..4096 {
                    let y = pi.step(a * th(k).sin());
                    s += y * th(k).sin();
                    c += y * th(k).cos();
                }
                s.hypot(c) * 2.0 / 4096.0 / a
            })
            .collect();
        let g = gains.iter().cloned().fold(f64::INFINITY, f64::min);
        let rest = crate::hysteresis::PlainPi::new(p).step(0.0);
        Self {
            kp,
            stage,
            g,
            rest,
            kappa_max: gains.iter().cloned().fold(0.0, f64::max) / g,
        }
    }

    /// Overshoot (%) of the step to the position a steady command `travel` (V) reaches
    /// from rest, `r = Ke·Km·H_n(travel)` (µm), with an extra transport delay `delay_s`
    /// in front of the mechanics; returns `(overshoot, r)`. 20 ms from rest.
    fn step_overshoot_pct(&self, travel: f64, delay_s: f64) -> (f64, f64) {
        use std::f64::consts::TAU;
        let (ke, km, we) = (10.0, 0.4986, TAU * 935.0);
        let (wm, xi_m, xi_n) = (TAU * 747.0, 0.0089, 1.0);
        let (wr, wf, gamma) = (TAU * 324.0, TAU * 4206.0, 0.3);
        let theta_inf = 4.0 * (1.0 - gamma) / (std::f64::consts::PI * (1.0 + gamma));
        let alpha = (1.0 + theta_inf * theta_inf).sqrt();
        let (wi, wi2) = (TAU * 300.0, TAU * 40.0);
        // C_L = kl·(s + α ωr)/(s + ωf) = kl + kl(α ωr − ωf)/(s + ωf)
        let kl = wf / (alpha * wr);
        let mut pi = self.stage.map(crate::hysteresis::PlainPi::new);
        let (g, rest) = (self.g, self.rest);
        let mut hn = |x: f64| match pi.as_mut() {
            Some(pi) => (pi.step(x) - rest) / g,
            None => x,
        };
        let r = ke
            * km
            * match self.stage {
                Some(p) => (crate::hysteresis::PlainPi::new(p).step(travel) - rest) / g,
                None => travel,
            };
        let kp = self.kp;
        // x = [FORE, C_L, ∫u1, ∬u1, C_N (2), Pe, y, ẏ]
        let rhs = |x: &[f64; 9], m: f64| -> [f64; 9] {
            let v = kp * (r - x[7]);
            let u1 = kl * x[0] + kl * (alpha * wr - wf) * x[1];
            let u2 = u1 + (wi + wi2) * x[2] + wi * wi2 * x[3];
            let u3 = u2 + 2.0 * (xi_m - xi_n) * wm * x[5];
            [
                wr * (v - x[0]),
                -wf * x[1] + x[0],
                u1,
                x[2],
                x[5],
                -wm * wm * x[4] - 2.0 * xi_n * wm * x[5] + u2,
                we * (ke * u3 - x[6]),
                x[8],
                -2.0 * xi_m * wm * x[8] - wm * wm * x[7] + km * wm * wm * m,
            ]
        };
        let rk4 = |x: &[f64; 9], h: f64, m: f64| -> [f64; 9] {
            let add = |a: &[f64; 9], b: &[f64; 9], c: f64| {
                let mut o = *a;
                o.iter_mut().zip(b).for_each(|(o, b)| *o += c * b);
                o
            };
            let k1 = rhs(x, m);
            let k2 = rhs(&add(x, &k1, h / 2.0), m);
            let k3 = rhs(&add(x, &k2, h / 2.0), m);
            let k4 = rhs(&add(x, &k3, h), m);
            let mut o = *x;
            for i in 0..9 {
                o[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
            o
        };
        let h = 1e-7;
        let mut delay = std::collections::VecDeque::from(vec![0.0; (delay_s / h).round() as usize]);
        let mut x = [0.0; 9];
        let mut y_max = f64::NEG_INFINITY;
        for _ in 0..200_000 {
            delay.push_back(ke * hn(x[6] / ke));
            let m = delay.pop_front().unwrap();
            let e0 = r - x[7];
            let mut next = rk4(&x, h, m);
            let e1 = r - next[7];
            if e0 != 0.0 && e1 != 0.0 && e0.signum() != e1.signum() {
                let f = e0 / (e0 - e1);
                let mut at = rk4(&x, f * h, m);
                at[0] *= gamma;
                next = rk4(&at, (1.0 - f) * h, m);
            }
            x = next;
            y_max = y_max.max(x[7]);
        }
        (100.0 * (y_max - r) / r, r)
    }
}

/// `resetshape export --fs-hz 20000 --out ctrl` (the issue's acceptance command) on the
/// continuous design exits 1 (its sampled loop leaves the band, issue 29 item 3) and writes
/// nothing; on the design for that target (`example p621-target`) it writes the C, Rust and
/// JSON files and prints the sampled-loop check; a bad `--fs-hz` or `--format` exits
/// non-zero naming the option and writes nothing.
#[test]
fn export_writes_the_controller_and_names_bad_options() {
    let dir = tempfile::tempdir().unwrap();
    let refused = resetshape(&["export", "--fs-hz", "20000", "--out", "ctrl"], dir.path());
    let err = String::from_utf8_lossy(&refused.stderr);
    assert_eq!(refused.status.code(), Some(1), "{err}");
    assert!(err.contains("not safe to export"), "{err}");
    assert!(!dir.path().join("ctrl").exists());
    let example = resetshape(&["example", "p621-target"], dir.path());
    std::fs::write(dir.path().join("target.toml"), &example.stdout).unwrap();
    let out = resetshape(
        &["export", "target.toml", "--fs-hz", "20000", "--out", "ctrl"],
        dir.path(),
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for f in [
        "controller.h",
        "controller.c",
        "controller.rs",
        "controller.json",
        "sampled_loop.json",
    ] {
        assert!(dir.path().join("ctrl").join(f).is_file(), "{f} missing");
        assert!(text.contains(f), "{f} not listed in `{text}`");
    }
    assert!(text.contains("sampled-loop PM over κ"), "{text}");
    let j: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("ctrl/controller.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(j["fs_hz"], 20000.0);
    assert_eq!(j["reset"]["trigger_signal"], "v");
    for (args, needle) in [
        (vec!["export", "--fs-hz", "0", "--out", "bad"], "--fs-hz"),
        (
            vec![
                "export", "--fs-hz", "20000", "--out", "bad", "--format", "pdf",
            ],
            "--format",
        ),
        (
            vec![
                "export",
                "--fs-hz",
                "20000",
                "--out",
                "bad",
                "--prewarp-hz",
                "10000",
            ],
            "--prewarp-hz",
        ),
    ] {
        let o = resetshape(&args, dir.path());
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "accepted {args:?}");
        assert!(!err.contains("panicked"), "{err}");
        assert!(err.contains(needle), "`{err}` does not name {needle}");
        assert!(!dir.path().join("bad").exists(), "{args:?} wrote files");
    }
}

/// Issue 24, item 2: one bad value, the sampling rate 1e12 Hz (above the 1e7 Hz bound of
/// `limits::MAX_SAMPLING_RATE_HZ`), named the way each source of it is written: as the key
/// `simulation.fs_hz` with its file and line when it comes from the configuration, as the
/// flag `--fs-hz` when it comes from the command line (Python names it by its keyword
/// `fs_hz`: python/tests/test_errors.py). The line is counted here from the file's text.
#[test]
fn the_same_bad_value_is_named_as_a_key_with_its_line_and_as_a_flag() {
    let dir = tempfile::tempdir().unwrap();
    let text = p621_with(|s| s.replace("# fs_hz = 50000.0", "fs_hz = 1e12"));
    let line = text
        .lines()
        .position(|l| l.starts_with("fs_hz = 1e12"))
        .expect("the edited line")
        + 1;
    std::fs::write(dir.path().join("c.toml"), &text).unwrap();
    let out = resetshape(&["simulate", "c.toml"], dir.path());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        err.contains(&format!("`simulation.fs_hz` (c.toml line {line})")),
        "{err}"
    );
    let out = resetshape(&["simulate", "--fs-hz", "1e12"], dir.path());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(err.contains("`--fs-hz`:"), "{err}");
    assert!(!err.contains("simulation.fs_hz"), "{err}");
    // A list entry of a flag keeps its index; a key of a list of tables, its entry.
    let out = resetshape(&["hosidf", "--points", "1"], dir.path());
    assert!(String::from_utf8_lossy(&out.stderr).contains("`--points`"));
    let text = p621_with(|s| s.replacen("fi_hz = 300.0", "fi_hz = -3", 1));
    let line = text.lines().position(|l| l == "fi_hz = -3").unwrap() + 1;
    std::fs::write(dir.path().join("c.toml"), &text).unwrap();
    let out = resetshape(&["design", "c.toml"], dir.path());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains(&format!("`linear[0].fi_hz` (c.toml line {line})")),
        "{err}"
    );
}

/// Issue 32: `hysteresis steps MODEL CONFIG --json LOOPS` where LOOPS is the loop file the
/// configuration names overwrote that input and exited 0. The job now declares every file
/// it reads (the model, the configuration and the files it names), so the run is refused
/// and the loops keep their bytes.
#[test]
fn hysteresis_steps_never_replaces_a_file_its_configuration_reads() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::create_dir(d.join("cfg")).unwrap();
    std::fs::create_dir(d.join("data")).unwrap();
    let loops = d.join("data/p621_synthetic_loops.csv");
    std::fs::copy(crate::common::data("p621_synthetic_loops.csv"), &loops).unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    std::fs::copy(
        root.join("configs/p621_hysteresis.toml"),
        d.join("cfg/h.toml"),
    )
    .unwrap();
    let before = std::fs::read(&loops).unwrap();
    let out = resetshape(
        &[
            "hysteresis",
            "fit",
            loops.to_str().unwrap(),
            "--out",
            "m.json",
        ],
        d,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for json in [loops.to_str().unwrap(), "cfg/h.toml", "m.json"] {
        let out = resetshape(
            &[
                "hysteresis",
                "steps",
                "m.json",
                "cfg/h.toml",
                "--travels-v",
                "1",
                "--json",
                json,
            ],
            d,
        );
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{json}: {err}");
        assert!(err.contains("is an input of this run"), "{json}: {err}");
    }
    assert_eq!(
        std::fs::read(&loops).unwrap(),
        before,
        "the loops were replaced"
    );
}

/// Issue 32: a failed run removed its staged outputs but left the folders it had created
/// for them (`design --report a/b/c/rep --json nodir/x.json` left `a/b/c`).
#[test]
fn a_failed_run_leaves_no_folder_it_created() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("c.toml"), resetshape_app::config::P621_TOML).unwrap();
    for args in [
        &[
            "design",
            "c.toml",
            "--quiet",
            "--report",
            "a/b/c/rep",
            "--json",
            "nodir/x.json",
        ][..],
        &[
            "simulate",
            "c.toml",
            "--csv",
            "a/b/tr",
            "--json",
            "nodir/x.json",
        ],
    ] {
        let out = resetshape(args, d);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {err}");
        assert!(err.contains("nodir"), "{err}");
        let left: Vec<_> = std::fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        assert_eq!(left, vec!["c.toml".to_string()], "{args:?} left {left:?}");
    }
    // A folder that existed before the run stays, even when the run fails.
    std::fs::create_dir(d.join("keep")).unwrap();
    let out = resetshape(
        &[
            "simulate",
            "c.toml",
            "--csv",
            "keep/tr",
            "--json",
            "nodir/x.json",
        ],
        d,
    );
    assert_eq!(out.status.code(), Some(1));
    assert!(d.join("keep").is_dir());
    assert_eq!(std::fs::read_dir(d.join("keep")).unwrap().count(), 0);
}

/// Issue 32: the report folder's marker was believed as written, so a marker that listed a
/// file the user put there got that file deleted by the next run. Now a file counts as
/// resetshape's only if the marker records the hash of what it wrote and the file still
/// holds it: a user's file is kept even when the marker names it, and a file resetshape
/// would write again but that was changed since is not replaced (the run is refused).
#[test]
fn a_report_folder_keeps_what_resetshape_did_not_write() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("c.toml"), resetshape_app::config::P621_TOML).unwrap();
    let run = || resetshape(&["design", "c.toml", "--quiet", "--report", "r"], d);
    // A run that succeeds and leaves the user's notes as they were.
    let succeeds_keeping_notes = || {
        let out = run();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert_eq!(
            std::fs::read_to_string(d.join("r/notes.txt")).unwrap(),
            "mine"
        );
    };
    let out = run();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // A marker that names a user's file (as an old or a forged marker would).
    std::fs::write(d.join("r/notes.txt"), "mine").unwrap();
    let marker = d.join("r/.resetshape-report");
    let mut m = std::fs::read_to_string(&marker).unwrap();
    // As an older marker lists it (a bare name, no hash), and as a forged one would.
    m.push_str("notes.txt\nsensitivity.csv\t0123456789abcdef\n");
    std::fs::write(&marker, m).unwrap();
    succeeds_keeping_notes();
    // A file of the report that the user changed is not replaced.
    let index = d.join("r/index.html");
    std::fs::write(&index, "my edits").unwrap();
    let out = run();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("index.html") && err.contains("not a file resetshape wrote"),
        "{err}"
    );
    assert_eq!(std::fs::read_to_string(&index).unwrap(), "my edits");
    // A folder written by an earlier version (its marker lists bare names): its files are
    // replaced by the files of the same name, and a listed file no longer written is kept.
    std::fs::remove_file(&index).unwrap();
    let listed: Vec<String> = std::fs::read_dir(d.join("r"))
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .filter(|n| n != ".resetshape-report")
        .collect();
    std::fs::write(
        &marker,
        format!(
            "written by resetshape (files it may replace follow)\n{}\n",
            listed.join("\n")
        ),
    )
    .unwrap();
    succeeds_keeping_notes();
    assert!(std::fs::read_to_string(&index).unwrap().contains("<html"));
}

/// An operator error of `verify` and `hysteresis gain` names the model file the user gave.
/// Reference: the loops of the Bouc–Wen model of `data/` with β = 1 and exponent 2 fall
/// (dy/du < 0) along the 5 V loop of a 10 V travel; with exponent 2 alone the slopes along
/// the 1 and 5 V loops of `hysteresis gain` span κ ≈ 4e13 (least slope ≈ 4e-13 µm/V,
/// beyond κ's limit of 1 000).
#[test]
fn a_hysteresis_operator_error_names_the_model_file() {
    let dir = tempfile::tempdir().unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let text =
        std::fs::read_to_string(root.join("data/p621_synthetic_bouc_wen_true.json")).unwrap();
    let mut m: serde_json::Value = serde_json::from_str(&text).unwrap();
    m["exponent"] = serde_json::json!(2.0);
    std::fs::write(dir.path().join("flat.json"), m.to_string()).unwrap();
    m["beta"] = serde_json::json!(1.0);
    std::fs::write(dir.path().join("falling.json"), m.to_string()).unwrap();
    let config = root.join("configs/p621.toml");
    let runs: [(&[&str], &str); 2] = [
        (
            &["hysteresis", "gain", "flat.json", "--amplitudes-v", "1,5"],
            "model `flat.json (hysteresis)`: the incremental slopes along the loops span κ = ",
        ),
        (
            &[
                "verify",
                config.to_str().unwrap(),
                "--hysteresis",
                "falling.json",
                "--travels-v",
                "10",
                "--no-recommend",
            ],
            "model `falling.json (hysteresis)`: the incremental slope along the loop of \
             amplitude 5 V is not positive",
        ),
    ];
    for (args, needle) in runs {
        let out = resetshape(args, dir.path());
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            !out.status.success() && err.contains(needle),
            "{args:?}: {err}"
        );
    }
}

/// A `tf` block's `name` is a label printed in every output: a spelling of a failed
/// number (the fuzz targets' `plant.name = "NaN"` printed `NaN` into the report), an empty
/// name, a control character or more than `MAX_LABEL_CHARS` characters is refused naming
/// the key; any other word is accepted as it is.
#[test]
fn a_tf_blocks_name_is_a_label() {
    use resetshape_app::block_spec::MAX_LABEL_CHARS;
    let base = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/voice_coil_tf.toml"),
    )
    .unwrap();
    let with = |name: &str| base.replacen("name = \"voice_coil\"", &format!("name = {name}"), 1);
    assert_ne!(with("\"x\""), base);
    let long = format!("\"{}\"", "x".repeat(MAX_LABEL_CHARS + 1));
    for bad in [
        "\"NaN\"",
        "\"-inf\"",
        "\" Infinity\"",
        "\"null\"",
        "\"\"",
        "\"a\\tb\"",
        &long,
    ] {
        rejects(&with(bad), "plant.name");
    }
    for good in ["\"bogus\"", "\"nanostage\"", "\"stage 2 (µm/V)\""] {
        let p = resetshape_app::config::Config::from_toml(&with(good), "c.toml")
            .unwrap()
            .problem(Path::new("."));
        assert!(p.is_ok(), "{good}: {:?}", p.err());
    }
}

/// A file a configuration names that is refused before reading (a device, a folder) is
/// the key's error, named with the key and its line like any other bad value: an FRF that
/// is a device, a loops file that is a device, a member of an FRF set that is a folder, a
/// reference table that is a device.
#[test]
fn a_file_a_configuration_names_is_refused_by_its_key() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let read = |name: &str| std::fs::read_to_string(root.join("configs").join(name)).unwrap();
    let edit = |text: String, from: &str, to: &str| {
        assert!(text.contains(from), "{from}");
        text.replacen(from, to, 1)
    };
    let cases = [
        (
            edit(read("p621_frf.toml"), "path = \"../data/p621_frf_noisy.csv\"", "path = \"/dev/null\""),
            "`plant.path` (c.toml line 15): /dev/null: is not a regular file",
        ),
        (
            edit(
                read("p621_hysteresis.toml"),
                "loops_csv = \"../data/p621_synthetic_loops.csv\"",
                "loops_csv = \"/dev/zero\"",
            ),
            "`uncertainty.loops_csv` (c.toml line 15): /dev/zero: is not a regular file",
        ),
        (
            edit(read("p621_frf_set.toml"), "\"../data/p621_set_4_3.75V.csv\"", "\"/tmp\"")
                .replace("../data/", &format!("{}/data/", root.display())),
            "`plant.paths[3]` (c.toml line 18): /tmp: is not a regular file",
        ),
        (
            edit(
                p621_with(|t| t),
                "[[simulation.references]]\nkind = \"step\"",
                "[[simulation.references]]\nkind = \"csv\"\npath = \"/dev/zero\"\n[[simulation.references]]\nkind = \"step\"",
            ),
            "`simulation.references[0].path` (c.toml line 50): /dev/zero: is not a regular file",
        ),
    ];
    for (toml, needle) in cases {
        rejects(&toml, needle);
    }
}

/// A list where the configuration holds a table is refused with the key and its line:
/// serde fills a struct from a list too (its fields in order), so `simulation = [1.0]`
/// (a fuzzed configuration) was read as `[simulation] duration_s = 1.0`, and a `multi_sine`
/// component `[1e-3, 10.0]` as `{amplitude = 1e-3, f_hz = 10}`. Tables and lists of
/// tables as the examples write them still parse.
#[test]
fn a_list_where_a_table_belongs_is_refused() {
    use resetshape_app::config::{Config, P621_TOML};
    let at_top = format!(
        "simulation = [1.0]\n{}",
        P621_TOML.split("[simulation]").next().unwrap()
    );
    let e = Config::from_toml(&at_top, "c.toml")
        .unwrap_err()
        .to_string();
    assert!(e.contains("`simulation` (line 1): must be a table"), "{e}");
    let sine = "[[simulation.references]]\nkind = \"multi_sine\"\ncomponents = [[1e-3, 10.0]]\n";
    let nested = P621_TOML.replacen(
        "[[simulation.references]]\nkind = \"step\"",
        &format!("{sine}[[simulation.references]]\nkind = \"step\""),
        1,
    );
    assert_ne!(nested, P621_TOML);
    let e = Config::from_toml(&nested, "c.toml")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("`simulation.references[0].components[0]`") && e.contains("must be a table"),
        "{e}"
    );
    let inline = nested.replacen("[[1e-3, 10.0]]", "[{ amplitude = 1e-3, f_hz = 10.0 }]", 1);
    assert!(Config::from_toml(&inline, "c.toml").is_ok());
    for name in [
        "p621.toml",
        "p621_shaped_df.toml",
        "p621_frf_set.toml",
        "voice_coil_tf.toml",
    ] {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("configs")
            .join(name);
        assert!(Config::from_file(&path).is_ok(), "{name}");
    }
}
