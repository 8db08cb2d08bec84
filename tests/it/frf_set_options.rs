//! `[plant] kind = "frf_set"` takes the options of `kind = "frf"`, applied to every member
//! (issue 30: "each read as above (same options)").

use num_complex::Complex64;
use resetshape::lti::frf_import::{import_one, ImportOptions};
use resetshape::lti::vector_fit::{coherence_weights, fit, FitOptions, FitOrder};
use resetshape_app::config::{Config, Problem};
use std::path::Path;

const SET_TOML: &str = include_str!("../../configs/p621_frf_set.toml");

use crate::common::P621_SET_FILES as FILES;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// `configs/p621_frf_set.toml` with its own `fit_order` line dropped and `keys` added to
/// its `[plant]` table.
fn set_with(keys: &str) -> resetshape::Result<Problem> {
    let text: String = SET_TOML
        .lines()
        .filter(|l| !l.starts_with("fit_order"))
        .map(|l| {
            if l == "kind = \"frf_set\"" {
                format!("{l}\n{keys}\n")
            } else {
                format!("{l}\n")
            }
        })
        .collect();
    Config::from_toml(&text, "p621-frf-set")?.problem(&root().join("configs"))
}

/// Member `i`'s file read and fitted by the library directly, weighted by its coherence
/// as the app's `kind = "frf"` does.
fn direct_fit(i: usize, order: FitOrder) -> resetshape::lti::vector_fit::FittedModel {
    let path = root().join("data").join(FILES[i]);
    let text = std::fs::read_to_string(&path).unwrap();
    let got = import_one(&text, FILES[i], &ImportOptions::default()).unwrap();
    let options = FitOptions {
        order,
        weights: got.coherence.as_deref().map(coherence_weights),
        ..FitOptions::default()
    };
    fit(&got.frf, &options).unwrap()
}

#[test]
fn frf_set_applies_fit_order_and_delay_to_every_member() {
    // References: each member's file fitted by `vector_fit::fit` directly (the library
    // call, not the set's path) at the same order and weights, equal to 1e-12; and the
    // member's response with `delay_s` = the data times e^{−jωτ} (closed form).
    let tau = 1e-4;
    let p = set_with(&format!("fit_order = 6\ndelay_s = {tau}")).unwrap();
    assert_eq!(p.plant_set.len(), FILES.len());
    for (i, (name, chain)) in p.plant_set.iter().enumerate() {
        let (frf, model) = chain.fitted_models().next().expect("a fitted member");
        let reference = direct_fit(i, FitOrder::Fixed(6));
        assert_eq!(model.order(), 6, "{name}");
        assert!(
            (model.rms_error_pct() - reference.rms_error_pct()).abs() < 1e-12,
            "{name}: RMS {} vs {}",
            model.rms_error_pct(),
            reference.rms_error_pct()
        );
        assert!((chain.delay_s() - tau).abs() < 1e-15, "{name}");
        for w in frf.omega().step_by(97) {
            let want = frf.response(w) * Complex64::from_polar(1.0, -w * tau);
            let got = chain.response(w);
            assert!((got - want).norm() <= 1e-12 * want.norm(), "{name} at {w}");
        }
    }
}

#[test]
fn frf_set_refuses_an_unknown_key_by_name() {
    let e = set_with("fit_ordr = 6").unwrap_err().to_string();
    assert!(e.contains("fit_ordr"), "{e}");
    let e = set_with("fit_order = 0").unwrap_err().to_string();
    assert!(e.contains("fit_order"), "{e}");
}

#[test]
fn frf_set_fit_error_per_member_at_the_default_and_higher_orders() {
    // Reference: the per-member fits by `vector_fit::fit` directly. configs/p621_frf_set.toml
    // keeps the automatic order: on these synthetic members (the P-621 dynamics times a
    // complex constant, the describing function's gain and phase, which no real rational
    // model has over a band) a higher order does not fit any member better by more than
    // one percentage point of RMS error (measured: docs/guide.md, "Measured FRFs").
    let p = Config::from_toml(SET_TOML, "p621-frf-set")
        .unwrap()
        .problem(&root().join("configs"))
        .unwrap();
    for (i, (name, chain)) in p.plant_set.iter().enumerate() {
        let (_, model) = chain.fitted_models().next().unwrap();
        let auto = direct_fit(i, FitOrder::Auto);
        assert_eq!(model.order(), auto.order(), "{name}");
        assert!(
            (model.rms_error_pct() - auto.rms_error_pct()).abs() < 1e-12,
            "{name}"
        );
        let mut line = format!(
            "{name}: auto (order {}) {:.2} %;",
            auto.order(),
            auto.rms_error_pct()
        );
        for n in [6, 8, 10, 12, 16] {
            let e = direct_fit(i, FitOrder::Fixed(n)).rms_error_pct();
            line.push_str(&format!(" {n}: {e:.2} %"));
            assert!(e > auto.rms_error_pct() - 1.0, "{name}: order {n} {e} %");
        }
        eprintln!("{line}");
    }
}

use crate::common::resetshape_in_repository as resetshape;

#[test]
#[cfg_attr(
    not(resetshape_python),
    ignore = "needs the reference Python (numpy, scipy, python-control): set RESETSHAPE_PYTHON or create .venv as .ci/run does"
)]
fn simulate_on_a_set_runs_the_binding_member_at_the_sets_gain() {
    // Reference: python-control's step response of the robust linear loop KP·C·P_fit at the
    // set's KP, P_fit the binding member's fitted model (pole-residue form, from the
    // library), C written out (tests/reference/frf_set_member_step.py). Tolerance 0.01
    // percentage points of overshoot: both sample the response at the same 1 µs steps.
    let p = Config::from_toml(SET_TOML, "p621-frf-set")
        .unwrap()
        .problem(&root().join("configs"))
        .unwrap();
    let json = |extra: &[&str]| -> serde_json::Value {
        let mut args = vec![
            "simulate",
            "configs/p621_frf_set.toml",
            "--json",
            "-",
            "--kappas",
            "1",
            "--quiet",
        ];
        args.extend_from_slice(extra);
        let out = resetshape(&args);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        serde_json::from_slice(&out.stdout).unwrap()
    };
    let design = {
        let out = resetshape(&["design", "configs/p621_frf_set.toml", "--json", "-"]);
        assert!(out.status.success());
        serde_json::from_slice::<serde_json::Value>(&out.stdout).unwrap()
    };
    let kp = design["frf_set"]["kp"].as_f64().unwrap();
    let binding = design["frf_set"]["binding_member"].as_u64().unwrap() as usize;
    for (extra, index) in [(vec![], binding), (vec!["--member", "1"], 0)] {
        let v = json(&extra);
        assert_eq!(v["member"]["member"].as_u64().unwrap() as usize, index + 1);
        assert_eq!(v["member"]["binding"].as_bool().unwrap(), index == binding);
        let case = v["cases"]
            .as_array()
            .unwrap()
            .iter()
            .find(|c| c["controller"] == "robust_linear" && c["reference"] == "step 1")
            .expect("the robust linear step");
        let ours = case["overshoot_pct"].as_f64().unwrap();
        let (_, model) = p.plant_set[index].1.fitted_models().next().unwrap();
        let input = serde_json::json!({
            "kp": kp,
            "pi2": {"fi_hz": 300.0, "fi2_hz": 40.0},
            "notch": {"f_hz": 747.0, "zeta_num": 0.0089, "zeta_den": 1.0},
            "poles": model.terms().iter().map(|t| [t.pole.re, t.pole.im]).collect::<Vec<_>>(),
            "residues": model.terms().iter().map(|t| [t.residue.re, t.residue.im]).collect::<Vec<_>>(),
            "duration_s": p.simulation.duration_s,
            "dt_s": p.simulation.dt_s,
        });
        let reference = crate::common::run_reference("frf_set_member_step.py", &input);
        let r = reference["overshoot_pct"].as_f64().unwrap();
        eprintln!(
            "member {}: overshoot {ours:.4} % vs python-control {r:.4} %",
            index + 1
        );
        assert!(
            (ours - r).abs() < 0.01,
            "member {}: {ours} vs {r}",
            index + 1
        );
    }
    // A member out of range is refused by the flag's name.
    let out = resetshape(&[
        "simulate",
        "configs/p621_frf_set.toml",
        "--member",
        "9",
        "--quiet",
    ]);
    assert!(!out.status.success());
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(e.contains("--member") && e.contains("1 to 5"), "{e}");
}
