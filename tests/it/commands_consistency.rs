//! The commands agree with each other and with the README's promises (issue 26, item 4
//! and failures 2, 4, 5): no `null` in any JSON, `simulate` and `design` count the same
//! resets per period, the same flags on every command that needs them (`--quiet`,
//! `--discretisation`), `simulate --duration-s/--kappas`, and a table by default for the
//! `hysteresis` commands.

use std::path::Path;
use std::process::{Command, Output};

use resetshape::closed_loop::reset_loop::ResetLoop;
use resetshape::progress::NoProgress;
use resetshape::simulation::hybrid::{simulate_exact, ExactOptions};
use resetshape::simulation::reference::Reference;
use resetshape_app::commands::{checked_json, load};
use resetshape_app::design::{design_with, Scope};

fn run_in(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_resetshape"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("binary runs")
}

/// Runs `args` in `dir`, asserts success, returns standard output.
fn ok(dir: &Path, args: &[&str]) -> String {
    let out = run_in(dir, args);
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// Runs `args` in `dir`, asserts a failure whose message names each of `needles`.
fn refused(dir: &Path, args: &[&str], needles: &[&str]) {
    let out = run_in(dir, args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{args:?} accepted: {err}");
    assert!(!err.contains("panicked"), "{args:?}: {err}");
    for n in needles {
        assert!(err.contains(n), "{args:?}: `{err}` does not name `{n}`");
    }
}

fn json(text: &str) -> serde_json::Value {
    serde_json::from_str(text).unwrap_or_else(|e| panic!("not JSON ({e}): {text}"))
}

/// The path of the first `null` in `v`, if any.
fn null_at(v: &serde_json::Value, at: &str) -> Option<String> {
    match v {
        serde_json::Value::Null => Some(at.to_string()),
        serde_json::Value::Array(a) => a
            .iter()
            .enumerate()
            .find_map(|(i, x)| null_at(x, &format!("{at}[{i}]"))),
        serde_json::Value::Object(o) => {
            o.iter().find_map(|(k, x)| null_at(x, &format!("{at}.{k}")))
        }
        _ => None,
    }
}

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// A PI model fitted to the synthetic loops (data/README.md), saved as `m.json` in `dir`.
fn fitted_model(dir: &Path) -> String {
    let loops = root().join("data/p621_synthetic_loops.csv");
    ok(
        dir,
        &[
            "hysteresis",
            "fit",
            loops.to_str().unwrap(),
            "--out",
            "m.json",
        ],
    );
    "m.json".into()
}

#[test]
fn hysteresis_steps_names_a_settling_time_that_does_not_exist_instead_of_null() {
    // The user's run: an uncompensated CgLp step that has not settled within ±2 % by the
    // end of the 20 ms run has no settling time. It is left out of `metrics` and named
    // under `undefined` with the reason; a settled step has it and no such entry.
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let m = fitted_model(d);
    let args = [
        "hysteresis",
        "steps",
        &m,
        "--travels-v",
        "0.5,1,10",
        "--compensated",
        "--json",
        "-",
    ];
    let v = json(&ok(d, &args));
    assert_eq!(null_at(&v, ""), None, "{v}");
    let steps = v.as_array().unwrap();
    assert_eq!(steps.len(), 6);
    let mut unsettled = 0;
    for s in steps {
        let m = &s["metrics"];
        let why = &s["undefined"]["settling_time_s"];
        match m.get("settling_time_s") {
            Some(t) => {
                assert!(t.as_f64().unwrap() > 0.0 && why.is_null(), "{s}");
            }
            None => {
                unsettled += 1;
                assert!(why.as_str().unwrap().contains("not settled"), "{s}");
            }
        }
    }
    // Without compensation the 0.5 V and 10 V steps do not settle in 20 ms (the run's
    // table below shows them as –).
    assert!(unsettled >= 1, "{v}");
    // The table says so too, by default.
    let text = ok(d, &args[..args.len() - 2]);
    assert!(
        text.contains("settle ms") && text.contains("not settled"),
        "{text}"
    );
}

#[test]
fn every_json_output_is_checked_for_null() {
    // The guard names the first null (a NaN serde would write as null) by its path.
    let e = checked_json(&serde_json::json!({"a": [1.0, f64::NAN]})).unwrap_err();
    assert!(e.to_string().contains("`a[1]`"), "{e}");
    assert!(checked_json(&serde_json::json!({"a": [1.0]})).is_ok());
    // The JSON of the commands the class-4 sweep of reliability.rs does not run.
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let m = fitted_model(d);
    let truth = root().join("data/p621_synthetic_pi_true.json");
    let truth = truth.to_str().unwrap();
    let runs: Vec<Vec<&str>> = vec![
        vec![
            "hysteresis",
            "steps",
            &m,
            "--travels-v",
            "0.5,10",
            "--compensated",
        ],
        vec!["hysteresis", "gain", &m, "--amplitudes-v", "0.5,5"],
        vec![
            "hysteresis",
            "gain",
            &m,
            "--amplitudes-v",
            "0.5,5",
            "--compensated",
        ],
        vec!["hysteresis", "gain", truth, "--amplitudes-v", "1e-3,5"],
        vec!["hosidf", "--element", "clegg"],
        vec![
            "verify",
            "--hysteresis",
            truth,
            "--travels-v",
            "0.5,10",
            "--quiet",
        ],
        vec![
            "simulate",
            "--kappas",
            "1",
            "--duration-s",
            "0.01",
            "--quiet",
        ],
    ];
    for args in &runs {
        let mut args = args.clone();
        if args[0] != "hosidf" {
            args.extend(["--json", "-"]);
        }
        let v = json(&ok(d, &args));
        assert_eq!(null_at(&v, ""), None, "{args:?}");
    }
}

/// Resets per period in the last `periods` periods of a long exact simulation of every
/// CgLp case of `config` under a unit sine at `f_hz`, per κ: the independent count.
fn long_run_resets(config: Option<&Path>, f_hz: f64, kappas: &[f64]) -> Vec<f64> {
    let (_, problem) = load(config).unwrap();
    let report = design_with(&problem, Scope::Loops, &NoProgress).unwrap();
    let c = report.cglp.as_ref().unwrap();
    let chain = c.params.chain().unwrap().then(&problem.linear);
    let lp = ResetLoop::from_chains(c.sweep.kp, &chain, &problem.plant).unwrap();
    let (t_end, periods) = (0.3, 10.0);
    let sine = Reference::Sine {
        amplitude: 1.0,
        f_hz,
    };
    kappas
        .iter()
        .map(|&k| {
            let t = simulate_exact(
                &lp.with_plant_gain(k),
                &sine,
                &ExactOptions::new(t_end, 1e-5),
            )
            .unwrap();
            let t0 = t_end - periods / f_hz;
            t.reset_times_s.iter().filter(|&&r| r > t0).count() as f64 / periods
        })
        .collect()
}

#[test]
fn simulate_and_design_agree_on_resets_per_period_from_the_steady_state() {
    // The user's run: `simulate configs/p621_shaped.toml` counted 4 resets per period at
    // κ̄ and 100 Hz in the last period of its 30 ms run (a start-up transient) while
    // `design` certifies two resets from 100 Hz. References: the design's certificate
    // (two resets over [100 Hz, fc(1)] at κ = 1 and κ̄) and, independently, the resets in
    // the last 10 periods of a 0.3 s exact simulation.
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let shaped = root().join("configs/p621_shaped.toml");
    let shaped = shaped.to_str().unwrap();
    let k_max = 1.6165;
    let design = json(&ok(d, &["design", shaped, "--quiet", "--json", "-"]));
    let k = &design["cglp"]["constraints"];
    assert_eq!(k["two_resets"]["satisfied"], serde_json::json!(true));
    let band = k["two_resets_f_hz"].as_array().unwrap();
    assert!(band[0].as_f64().unwrap() <= 100.0 && 100.0 <= band[1].as_f64().unwrap());
    for (config, name) in [(Some(Path::new(shaped)), "p621_shaped"), (None, "default")] {
        let mut args = vec!["simulate", "--quiet", "--json", "-"];
        if let Some(c) = config {
            args.insert(1, c.to_str().unwrap());
        }
        let sim = json(&ok(d, &args));
        let cases: Vec<&serde_json::Value> = sim["cases"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|c| c["controller"] == "cglp" && c["df_check"].is_object())
            .collect();
        assert_eq!(cases.len(), 3, "{name}");
        let kappas: Vec<f64> = cases.iter().map(|c| c["kappa"].as_f64().unwrap()).collect();
        let long = long_run_resets(config, 100.0, &kappas);
        for (c, n) in cases.iter().zip(&long) {
            let df = &c["df_check"];
            println!(
                "{name} κ {}: simulate {} ({}; window {}), 0.3 s run {n}",
                c["kappa"],
                df["resets_per_period"],
                df["resets_source"],
                df["window_resets_per_period"]
            );
            assert_eq!(df["resets_source"], "periodic_orbit", "{name}: {c}");
            assert_eq!(df["resets_per_period"].as_f64(), Some(*n), "{name}: {c}");
            let kappa = c["kappa"].as_f64().unwrap();
            if config.is_some() && (kappa == 1.0 || kappa == k_max) {
                // what the design certifies there
                assert_eq!(*n, 2.0, "{name} κ {kappa}");
            }
        }
        let text = ok(d, &args[..args.len() - 2]);
        assert!(
            !text.contains("more than the two the describing functions assume"),
            "{name}: {text}"
        );
    }
}

#[test]
fn quiet_is_accepted_by_every_command_that_draws_a_progress_bar() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let truth = root().join("data/p621_synthetic_pi_true.json");
    let truth = truth.to_str().unwrap();
    ok(
        d,
        &[
            "simulate",
            "--quiet",
            "--kappas",
            "1",
            "--duration-s",
            "0.002",
        ],
    );
    ok(
        d,
        &[
            "verify",
            "--quiet",
            "--hysteresis",
            truth,
            "--travels-v",
            "1",
            "--no-recommend",
        ],
    );
    ok(
        d,
        &[
            "export",
            "--quiet",
            "--fs-hz",
            "20000",
            "--out",
            "e",
            "--allow-outside-band",
        ],
    );
    ok(d, &["design", "--quiet", "--json", "d.json"]);
}

#[test]
fn discretisation_has_one_spelling_and_accepts_the_other() {
    // The flag `--discretisation` (as the key), `--discretization` an alias; the key
    // `discretisation`, `discretization` an alias. Reference: the same controller from
    // every spelling, and another one from the other method.
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let toml = resetshape_app::config::P621_TOML
        .replace("# discretisation = \"tustin\"", "discretization = \"zoh\"");
    assert!(toml.contains("discretization = \"zoh\""));
    std::fs::write(d.join("zoh.toml"), toml).unwrap();
    let controller = |args: &[&str], out: &str| {
        let mut a = vec![
            "export",
            "--fs-hz",
            "20000",
            "--format",
            "json",
            "--out",
            out,
            "--allow-outside-band",
        ];
        a.extend(args);
        ok(d, &a);
        std::fs::read_to_string(d.join(out).join("controller.json")).unwrap()
    };
    let british = controller(&["--discretisation", "zoh"], "a");
    assert_eq!(controller(&["--discretization", "zoh"], "b"), british);
    assert_eq!(controller(&["zoh.toml"], "c"), british);
    assert_ne!(controller(&["--discretisation", "tustin"], "t"), british);
    let help = ok(d, &["export", "--help"]);
    assert!(help.contains("--discretisation"), "{help}");
    // A bad value is refused naming the spelling the user wrote (fuzz `flags`, seed 17).
    for flag in ["--discretisation", "--discretization"] {
        let out = run_in(
            d,
            &["export", "--fs-hz", "20000", "--out", "x", flag, "TUSTIN"],
        );
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{err}");
        assert!(
            err.contains(&format!("{flag} ")) || err.contains(&format!("{flag})")),
            "{err}"
        );
        assert!(!d.join("x").exists());
    }
}

#[test]
fn simulate_overrides_duration_and_kappas_and_names_the_flags() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let v = json(&ok(
        d,
        &[
            "simulate",
            "--duration-s",
            "0.004",
            "--kappas",
            "1.2,1.5",
            "--json",
            "-",
        ],
    ));
    assert_eq!(v["duration_s"].as_f64(), Some(0.004));
    let mut kappas: Vec<f64> = v["cases"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["kappa"].as_f64().unwrap())
        .collect();
    kappas.dedup();
    kappas.sort_by(f64::total_cmp);
    kappas.dedup();
    assert_eq!(kappas, [1.2, 1.5]);
    fn sim<'a>(extra: &[&'a str]) -> Vec<&'a str> {
        [&["simulate"][..], extra].concat()
    }
    refused(d, &sim(&["--duration-s", "-1"]), &["`--duration-s`", "-1"]);
    refused(d, &sim(&["--duration-s", "0"]), &["`--duration-s`"]);
    // below the configuration's 1 µs output step
    refused(
        d,
        &sim(&["--duration-s", "1e-7"]),
        &["`--duration-s`", "dt_s"],
    );
    // more samples than one case may hold
    refused(d, &sim(&["--duration-s", "1e4"]), &["`--duration-s`"]);
    refused(
        d,
        &sim(&["--kappas", "1,1"]),
        &["`--kappas[1]`", "listed twice"],
    );
    refused(d, &sim(&["--kappas", "0.5,-2"]), &["`--kappas[1]`"]);
    refused(d, &sim(&["--kappas", "1e9"]), &["`--kappas[0]`"]);
    refused(d, &sim(&["--kappas", "x"]), &["--kappas"]);
    assert!(std::fs::read_dir(d).unwrap().next().is_none());
}

#[test]
fn hysteresis_commands_print_a_table_and_the_json_on_request() {
    // Reference: the numbers of the table are those of the JSON of the same run.
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let loops = root().join("data/p621_synthetic_loops.csv");
    let loops = loops.to_str().unwrap();
    let fit = ok(d, &["hysteresis", "fit", loops, "--out", "m.json"]);
    let report = json(&ok(d, &["hysteresis", "fit", loops, "--json", "-"]));
    assert!(
        fit.contains("RMS error") && fit.contains("model written to m.json"),
        "{fit}"
    );
    for l in report["loops"].as_array().unwrap() {
        let rms = format!("{:.4}", l["rms_error_um"].as_f64().unwrap());
        let line = fit
            .lines()
            .find(|x| x.starts_with(l["range"].as_str().unwrap()))
            .unwrap_or_else(|| panic!("no line for {l} in {fit}"));
        assert!(line.contains(&rms), "{line} vs {rms}");
    }
    // --json PATH writes the JSON and keeps the table.
    let gain = ok(
        d,
        &[
            "hysteresis",
            "gain",
            "m.json",
            "--amplitudes-v",
            "0.5,5",
            "--json",
            "g.json",
        ],
    );
    let g = json(&std::fs::read_to_string(d.join("g.json")).unwrap());
    let kappa = format!("{:.4}", g["kappa_max"].as_f64().unwrap());
    assert!(
        gain.contains(&format!("κ̄ = max/min gain {kappa}")),
        "{gain}"
    );
    let steps = ok(d, &["hysteresis", "steps", "m.json", "--travels-v", "1"]);
    assert!(
        steps.contains("travel V") && serde_json::from_str::<serde_json::Value>(&steps).is_err()
    );
}

#[test]
fn design_text_shows_the_shaping_filter_and_its_certificate() {
    // Reference: the design report's own shaping filter and constraint verdicts.
    let (_, problem) = load(Some(&root().join("configs/p621_shaped.toml"))).unwrap();
    let report = resetshape_app::design::design(&problem, &NoProgress).unwrap();
    let c = report.cglp.as_ref().unwrap();
    let f = c.params.shaping().unwrap();
    let k = c.constraints.as_ref().unwrap();
    assert!(k.certified);
    let text = resetshape_app::text::design_text(&report);
    let filter = format!("f_zero {:.1} Hz, f_pole {:.1} Hz", f.f_zero_hz, f.f_pole_hz);
    assert!(text.contains(&filter), "{text}");
    let certified = text
        .lines()
        .find(|l| l.trim_start().starts_with("certified"))
        .unwrap_or_else(|| panic!("{text}"));
    assert!(
        certified.contains("yes: two resets per period for sines over 100.0–")
            && certified.contains(&format!("at {} κ points", k.certificate_kappa_points)),
        "{certified}"
    );
}
