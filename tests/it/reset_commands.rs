//! The commands on the `[reset]` examples (issue 27, the polish after the merge):
//! `design --save-config` writes `[reset] kp`, `verify` runs and judges the `[reset]` loop
//! (and refuses a mass, which has no DC gain, with the reason), the hints step the
//! `[reset]` keys, and the report names the element instead of "CgLp".
//!
//! References: for `--save-config`, Proposition 1's own defining property (the least
//! phase margin over κ equals φm at the KP it chose) and the first design's numbers,
//! which a file with that KP must reproduce bit for bit; for `verify`, the design's κ
//! band (a compensated stage is the nominal plant, so every case lies in it); for the
//! hints, an independent redesign of the TOML edited by hand to the remedy's value, whose
//! worst violation must shrink by the improvement the hint claims.

use std::path::Path;
use std::process::{Command, Output};

use crate::common::data;

fn resetshape(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_resetshape"))
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap()
}

fn ok(args: &[&str], dir: &Path) -> Output {
    let o = resetshape(args, dir);
    assert!(
        o.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// `resetshape example NAME` written to `dir/NAME.toml`.
fn example(name: &str, dir: &Path) -> String {
    let file = format!("{name}.toml");
    std::fs::write(dir.join(&file), ok(&["example", name], dir).stdout).unwrap();
    file
}

/// `design --save-config` on `name`, then `design` on the saved file: the same `[reset]`
/// numbers. Without `[implementation]` the KP is written to the last bit (`kp_from =
/// config` on the saved file); with it, `kp` is not written (a given `kp` would also be the
/// target's, whose sampled loop needs Proposition 1 of its own), and `export` of the saved
/// file must keep the source's sampled-loop band.
fn save_config_round_trip(name: &str) {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let file = example(name, d);
    ok(
        &[
            "design",
            &file,
            "--quiet",
            "--save-config",
            "saved.toml",
            "--json",
            "first.json",
        ],
        d,
    );
    let saved = std::fs::read_to_string(d.join("saved.toml")).unwrap();
    let source: toml::Value =
        toml::from_str(&std::fs::read_to_string(d.join(&file)).unwrap()).unwrap();
    let for_target = source.get("implementation").is_some();
    let first = json(&d.join("first.json"));
    let kp = first["reset"]["kp"].as_f64().unwrap();
    // The source's comment on the absent key does not stay beside a written one.
    let table: toml::Value = toml::from_str(&saved).unwrap();
    if for_target {
        assert!(table["reset"].get("kp").is_none(), "{saved}");
        assert!(
            saved.contains("kp is not written: with [implementation]"),
            "{saved}"
        );
    } else {
        assert!(
            saved.contains(&format!("kp = {kp:?}")),
            "[reset] kp written to the last bit:\n{saved}"
        );
        assert!(!saved.contains("kp omitted"), "{saved}");
        assert_eq!(table["reset"]["kp"].as_float(), Some(kp), "{saved}");
    }
    assert!(table.get("cglp").is_none(), "{saved}");
    // Proposition 1's defining property (eq. 8): its KP puts the least PM over κ at φm.
    let pm_min = saved_pm_min(&saved);
    let least = first["reset"]["pm_deg_min_over_kappa"].as_f64().unwrap();
    assert!((least - pm_min).abs() <= 1e-6, "{least} vs φm {pm_min}");

    ok(
        &["design", "saved.toml", "--quiet", "--json", "again.json"],
        d,
    );
    let again = json(&d.join("again.json"));
    for key in [
        "element",
        "gamma",
        "kp",
        "fc_hz",
        "fc_mean_hz",
        "pm_deg",
        "pm_deg_min_over_kappa",
        "pm_deg_max_over_kappa",
        "robust",
        "stability",
        "sidf",
    ] {
        assert!(!first["reset"][key].is_null(), "{name}: reset.{key}");
        assert_eq!(
            again["reset"][key], first["reset"][key],
            "{name}: reset.{key}"
        );
    }
    assert_eq!(again["linear"], first["linear"], "{name}: linear");
    assert_eq!(
        again["nonrobust_linear"], first["nonrobust_linear"],
        "{name}: nonrobust_linear"
    );
    assert_eq!(first["reset"]["kp_from"], "proposition1_sidf");
    if !for_target {
        assert_eq!(again["reset"]["kp_from"], "config");
        return;
    }
    assert_eq!(again["reset"]["kp_from"], "proposition1_sidf");
    assert_eq!(again["implementation"], first["implementation"], "{name}");
    // The saved file exports (the source does), with the source's sampled-loop band.
    for (config, out) in [(file.as_str(), "source"), ("saved.toml", "saved")] {
        ok(&["export", config, "--out", out, "--quiet"], d);
    }
    let (a, b) = (
        json(&d.join("source/sampled_loop.json")),
        json(&d.join("saved/sampled_loop.json")),
    );
    for key in ["kp", "pm_band_deg", "sampled_loop"] {
        assert_eq!(a[key], b[key], "{name}: sampled_loop.json {key}");
    }
}

fn saved_pm_min(toml_text: &str) -> f64 {
    let v: toml::Value = toml::from_str(toml_text).unwrap();
    v["requirements"]["pm_min_deg"].as_float().unwrap()
}

#[test]
fn reset_save_config_of_mass_pci_leaves_kp_to_its_target_and_the_saved_file_designs_and_exports_the_same(
) {
    save_config_round_trip("mass-pci");
}

#[test]
fn reset_save_config_writes_kp_and_the_saved_file_designs_the_same_p621_sore() {
    save_config_round_trip("p621-sore");
}

#[test]
fn reset_verify_runs_and_judges_the_reset_loop_of_p621_sore() {
    // Reference: the design's own κ band. Behind the inverse of the model it was fitted
    // from, the stage is the nominal plant up to numerics (κ̄ = 1), so every case must lie
    // within the band of fixed-κ responses the design promises.
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let file = example("p621-sore", d);
    let loops = data("p621_synthetic_loops.csv");
    ok(
        &[
            "hysteresis",
            "fit",
            loops.to_str().unwrap(),
            "--out",
            "pi.json",
        ],
        d,
    );
    let o = ok(
        &[
            "verify",
            &file,
            "--hysteresis",
            "pi.json",
            "--compensated",
            "--travels-v",
            "1",
            "--quiet",
            "--json",
            "v.json",
        ],
        d,
    );
    let text = String::from_utf8_lossy(&o.stdout);
    let v = json(&d.join("v.json"));
    let cases = v["cases"].as_array().unwrap();
    let reset: Vec<_> = cases
        .iter()
        .filter(|c| c["controller"] == "reset")
        .collect();
    assert_eq!(reset.len(), 2, "a step and a sine of the reset loop: {v}");
    assert!(reset.iter().all(|c| c["resets"].as_u64().unwrap() > 0));
    assert!(cases.iter().all(|c| c["controller"] != "cglp_tuned"));
    assert!(cases.iter().all(|c| c["within_promise"] == true), "{v}");
    // The tuning is the CgLp's: said in the JSON and the text.
    let why = v["undefined"]["cglp_tuned"].as_str().unwrap();
    assert!(why.contains("[reset]"), "{why}");
    assert!(text.contains("not verified: cglp_tuned"), "{text}");
    // The judged loop is the reset loop, with its own design's fc.
    let judged = &v["recommended"]["paper"];
    assert_eq!(judged["controller"], "reset", "{v}");
    let design: serde_json::Value =
        serde_json::from_slice(&ok(&["design", &file, "--quiet", "--json", "-"], d).stdout)
            .unwrap();
    assert_eq!(
        judged["fc_hz_at_kappa_1"], design["reset"]["fc_hz"]["nominal"],
        "{judged}"
    );
    assert!(!serde_json::to_string(&v).unwrap().contains("null"));
}

#[test]
fn reset_verify_and_hysteresis_steps_refuse_a_mass_with_the_reason() {
    // A mass has its pole at s = 0: a travel at the stage input has no position. Refused
    // before anything runs, naming the plant and the reason, not a state-space error of
    // the delay.
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let file = example("mass-pci", d);
    std::fs::write(
        d.join("pi.json"),
        std::fs::read(data("p621_synthetic_pi_true.json")).unwrap(),
    )
    .unwrap();
    for args in [
        vec!["verify", &file, "--hysteresis", "pi.json", "--quiet"],
        vec!["hysteresis", "steps", "pi.json", &file],
    ] {
        let o = resetshape(&args, d);
        assert_eq!(o.status.code(), Some(1), "{args:?}");
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(
            e.contains("plant") && e.contains("no finite DC gain") && e.contains("mass"),
            "{args:?}: {e}"
        );
        assert!(!e.contains("panicked"), "{e}");
    }
}

#[test]
fn reset_hints_step_the_reset_keys_and_their_improvement_is_real() {
    // mass-pci with a PM band too narrow for it: the [reset] design is not robust, and
    // its hint names the section's keys. Reference: the design redone from the TOML edited
    // by hand to the remedy's value (the configuration path, not the hint's own edit).
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let text = resetshape_app::reset_config::MASS_PCI_TOML
        .replace("pm_max_deg = 50.0", "pm_max_deg = 36.0");
    std::fs::write(d.join("narrow.toml"), &text).unwrap();
    let v: serde_json::Value =
        serde_json::from_slice(&ok(&["design", "narrow.toml", "--quiet", "--json", "-"], d).stdout)
            .unwrap();
    let hints = v["hints"].as_array().unwrap();
    assert!(hints.iter().all(|h| h["design"] != "cglp"));
    let h = hints
        .iter()
        .find(|h| h["design"] == "reset")
        .expect("a hint for the [reset] design");
    let remedies = h["remedies"].as_array().unwrap();
    let params: Vec<&str> = remedies
        .iter()
        .map(|m| m["parameter"].as_str().unwrap())
        .collect();
    assert!(params.iter().all(|p| !p.starts_with("cglp.")), "{params:?}");
    let m = remedies
        .iter()
        .find(|m| m["parameter"].as_str().unwrap().starts_with("reset."))
        .unwrap_or_else(|| panic!("a [reset] key among {params:?}"));
    assert_eq!(m["parameter"], "reset.parallel[0].k", "{m}");
    let to = m["to"].as_f64().unwrap();
    let deficit = |v: &serde_json::Value| {
        let r = &v["reset"];
        (35.0 - r["pm_deg_min_over_kappa"].as_f64().unwrap())
            .max(r["pm_deg_max_over_kappa"].as_f64().unwrap() - 36.0)
    };
    let edited = text.replace("k = 0.0127324", &format!("k = {to:?}"));
    assert_ne!(edited, text);
    std::fs::write(d.join("moved.toml"), &edited).unwrap();
    let moved: serde_json::Value =
        serde_json::from_slice(&ok(&["design", "moved.toml", "--quiet", "--json", "-"], d).stdout)
            .unwrap();
    let shrink = deficit(&v) - deficit(&moved);
    let claimed = m["improvement_deg"].as_f64().unwrap();
    assert!(
        (shrink - claimed).abs() <= 1e-9,
        "the redesign shrinks the violation by {shrink}°, the hint says {claimed}°"
    );
    let out =
        String::from_utf8_lossy(&ok(&["design", "narrow.toml", "--quiet"], d).stdout).to_string();
    assert!(out.contains("reset.parallel[0].k"), "{out}");
    assert!(out.contains("at the reset loop's"), "{out}");
    assert!(!out.contains("CgLp"), "{out}");
}

#[test]
fn reset_report_names_the_element_not_cglp() {
    // The titles, captions and notes of a [reset] loop name its element; the mass-pci
    // configuration (echoed in the report) does not say CgLp either.
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let file = example("mass-pci", d);
    ok(&["design", &file, "--quiet", "--report", "rep"], d);
    let html = std::fs::read_to_string(d.join("rep/index.html")).unwrap();
    assert!(!html.contains("CgLp"), "a CgLp in the [reset] report");
    for title in [
        "Clegg |S| (dB)",
        "Clegg: |S∞| (21 harmonics), SIDF |S1|, exact peak error",
        "Clegg HOSIDF: open-loop harmonics and complementary pseudo-sensitivity",
    ] {
        assert!(html.contains(title), "{title}");
    }
}

#[test]
fn reset_serve_sessions_open_the_four_examples() {
    // Reference: the design JSON of the same file (the page's numbers are those of
    // `design`), and the configuration's own keys (the page's fields name them).
    use resetshape_app::serve::designer::{Session, Stage};
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for name in ["mass-pci", "mass-clegg", "p621-sore", "mass-shaped-ci"] {
        let file = d.join(example(name, d));
        let session = Session::new(Some(&file)).unwrap();
        let text = session
            .start_text(&resetshape::progress::NoProgress)
            .unwrap();
        let update = session
            .update(
                &text,
                Stage::Fast,
                &|| false,
                &resetshape::progress::NoProgress,
            )
            .unwrap()
            .expect("not stale");
        let paths: Vec<&str> = update.fields.iter().map(|f| f.path.as_str()).collect();
        assert!(paths.contains(&"reset.gamma"), "{name}: {paths:?}");
        assert!(
            paths.iter().all(|p| !p.starts_with("cglp")),
            "{name}: {paths:?}"
        );
        let titles: Vec<&str> = update.figures.iter().map(|f| f.title.as_str()).collect();
        assert!(
            titles.iter().all(|t| !t.contains("CgLp")),
            "{name}: {titles:?}"
        );
        assert!(
            titles.iter().any(|t| t.contains("pseudo-sensitivity |S∞|")),
            "{name}: the reset loop's |S∞| figure: {titles:?}"
        );
        let saved = session
            .fixed(&text, &resetshape::progress::NoProgress)
            .unwrap();
        let table: toml::Value = toml::from_str(&saved).unwrap();
        let design: serde_json::Value = serde_json::from_slice(
            &ok(
                &["design", file.to_str().unwrap(), "--quiet", "--json", "-"],
                d,
            )
            .stdout,
        )
        .unwrap();
        let source: toml::Value = toml::from_str(&text).unwrap();
        if source.get("implementation").is_some() {
            // With a target, KP is Proposition 1's on each loop (`--save-config`'s rule):
            // not written, and the saved file designs the same KP.
            assert!(table["reset"].get("kp").is_none(), "{name}: {saved}");
            std::fs::write(d.join("saved.toml"), &saved).unwrap();
            let again: serde_json::Value = serde_json::from_slice(
                &ok(&["design", "saved.toml", "--quiet", "--json", "-"], d).stdout,
            )
            .unwrap();
            assert_eq!(again["reset"]["kp"], design["reset"]["kp"], "{name}");
        } else {
            assert_eq!(
                table["reset"]["kp"].as_float(),
                design["reset"]["kp"].as_f64(),
                "{name}: Save writes the designed KP"
            );
        }
    }
}

#[test]
fn reset_verify_reports_a_diverged_loop_as_a_broken_case_p621_sore_uncompensated() {
    // Uncompensated, the stage's incremental gain reaches κ̄ = 7.69 (its slope interval)
    // while the robust linear loop was designed for [1, 1.6165]: its steps diverge. That is
    // a case breaking its promise, with the time it diverged, not an error that hides the
    // other cases. Reference for the divergence being the loop's and not the simulator's:
    // the same loop at the fixed gain of the stage's slope interval, whose base-linear
    // closed-loop poles (simulate's divergence check, an eigenvalue computation apart from
    // the hysteretic run) have one in the right half-plane.
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let file = example("p621-sore", d);
    let model = data("p621_synthetic_pi_true.json");
    let o = ok(
        &[
            "verify",
            &file,
            "--hysteresis",
            model.to_str().unwrap(),
            "--travels-v",
            "1,10",
            "--no-recommend",
            "--quiet",
            "--json",
            "v.json",
        ],
        d,
    );
    let text = String::from_utf8_lossy(&o.stdout);
    let v = json(&d.join("v.json"));
    assert!(!serde_json::to_string(&v).unwrap().contains("null"), "{v}");
    let diverged: Vec<_> = v["cases"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|c| c["outcome"].get("Unstable").is_some())
        .collect();
    assert!(!diverged.is_empty(), "{v}");
    for c in &diverged {
        assert_eq!(c["within_promise"], false, "{c}");
        let t = c["outcome"]["Unstable"]["t_s"].as_f64().unwrap();
        assert!(t > 0.0 && t < 0.02, "{c}");
        for f in ["iae", "stage_amplitude_v"] {
            assert!(c.get(f).is_none(), "{c}");
            assert!(
                c["undefined"][f].as_str().unwrap().contains("diverged"),
                "{c}"
            );
        }
    }
    assert!(diverged.iter().any(|c| c["controller"] == "robust_linear"));
    assert!(text.contains("NO: diverged at t = "), "{text}");
    assert_eq!(v["all_within_promise"], false);
    // Every amplitude the "seen" intervals use is one a completed run produced.
    for i in v["intervals"].as_array().unwrap() {
        for a in i["amplitudes_v"].as_array().unwrap() {
            assert!(a.as_f64().unwrap() < 1e3, "{i}");
        }
    }
    let slope = v["intervals"]
        .as_array()
        .unwrap()
        .iter()
        .find(|i| i["method"] == "slope")
        .unwrap()["kappa_max"]
        .as_f64()
        .unwrap();
    let k = format!("{slope:.4}");
    ok(
        &[
            "simulate", &file, "--kappas", &k, "--quiet", "--json", "s.json",
        ],
        d,
    );
    let s = json(&d.join("s.json"));
    let lin = s["cases"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["controller"] == "robust_linear")
        .unwrap();
    assert_eq!(lin["divergence"]["confirmed"], true, "{lin}");
    assert!(
        lin["divergence"]["base_linear_max_re_rad_s"]
            .as_f64()
            .unwrap()
            > 0.0
    );
}
