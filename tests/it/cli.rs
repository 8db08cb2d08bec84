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
    edit(resetshape::config::P621_TOML.to_string())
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
    let r1 = resetshape::hosidf::fore_sidf_closed_form(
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
            assert!(c.get(key).is_some(), "missing {key}");
        }
    }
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
        .count();
    assert_eq!(traces, 18);
    // Bad [simulation] values are named.
    rejects(
        &p621_with(|s| s.replace("dt_s = 1e-6", "dt_s = -1e-6")),
        "simulation.dt_s",
    );
    rejects(
        &p621_with(|s| s.replace("f_hz = 100.0", "f_hz = 0.0")),
        "simulation.references[1].reference.f_hz",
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
    let gains: Vec<f64> = g["gain_um_per_v"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    let kmax = g["kappa_max"].as_f64().unwrap();
    let ratio = gains.iter().cloned().fold(0.0, f64::max)
        / gains.iter().cloned().fold(f64::INFINITY, f64::min);
    assert!((kmax - ratio).abs() < 1e-12);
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
    assert!(String::from_utf8_lossy(&out.stderr).contains("amplitudes_v"));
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
    for s in steps {
        let os = s["metrics"]["overshoot_pct"].as_f64().unwrap();
        if s["compensated"].as_bool().unwrap() {
            // Compensated by its own exact inverse the stage is linear at κ = 1: the fixed-
            // plant overshoot 10.24 % (SPEC §7: 10.2 %) at every travel.
            assert!((os - 10.24).abs() < 0.1, "{os}");
        } else {
            // Uncompensated, the synthetic stage's gain varies far beyond the designed κ̄
            // and the CgLp leaves its overshoot band (measured 48–63 %).
            assert!(os > 13.5, "{os}");
        }
    }
}
