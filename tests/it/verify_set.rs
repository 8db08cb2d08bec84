//! `verify` on a set of measured plants (issue 30): the cases run on every member's fitted
//! model at the set's gains, each case names its member, the verdict is over all of them.

use resetshape_app::config::Config;
use resetshape_app::verify::OVERSHOOT_TOLERANCE_PCT;
use std::path::Path;

const SET_TOML: &str = include_str!("../../configs/p621_frf_set.toml");

/// Largest overshoot change (percentage points) the PI compensator's residual leaves in a
/// compensated step at 1 V against the same loop without the stage at κ = 1 (its promised
/// band): measured at most 1.1e-10 points over the five members × three controllers (the
/// stage is data/p621_synthetic_pi_true.json and its inverse compensates it: exact up to
/// rounding).
const COMPENSATOR_RESIDUAL_PCT: f64 = 1e-9;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

use crate::common::resetshape_in_repository as resetshape;

fn has_null(v: &serde_json::Value) -> bool {
    match v {
        serde_json::Value::Null => true,
        serde_json::Value::Array(a) => a.iter().any(has_null),
        serde_json::Value::Object(o) => o.values().any(has_null),
        _ => false,
    }
}

const VERIFY: [&str; 10] = [
    "verify",
    "configs/p621_frf_set.toml",
    "--hysteresis",
    "data/p621_synthetic_pi_true.json",
    "--compensated",
    "--travels-v",
    "1",
    "--no-recommend",
    "--json",
    "-",
];

#[test]
#[cfg_attr(
    not(resetshape_python),
    ignore = "needs the reference Python (numpy, scipy, python-control): set RESETSHAPE_PYTHON or create .venv as .ci/run does"
)]
fn verify_on_a_set_runs_every_member_at_the_sets_gain() {
    // Reference: python-control's step response of the robust linear loop KP·C·P_fit at the
    // set's KP, P_fit each member's fitted model (tests/reference/frf_set_member_step.py),
    // sampled as verify's simulator is (KP·C by Tustin at 1 MHz, P_fit by ZOH) over its 20 ms. The stage sits behind its PI inverse, so the
    // loop is the linear one up to the compensator's residual: tolerance
    // OVERSHOOT_TOLERANCE_PCT (the split hold) plus COMPENSATOR_RESIDUAL_PCT.
    let p = Config::from_toml(SET_TOML, "p621-frf-set")
        .unwrap()
        .problem(&root().join("configs"))
        .unwrap();
    let design = {
        let out = resetshape(&["design", "configs/p621_frf_set.toml", "--json", "-"]);
        assert!(out.status.success());
        serde_json::from_slice::<serde_json::Value>(&out.stdout).unwrap()
    };
    let kp = design["frf_set"]["kp"].as_f64().unwrap();
    let out = resetshape(&[&VERIFY[..], &["--quiet"]].concat());
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(!has_null(&v), "a null in {v:#}");
    let cases = v["cases"].as_array().unwrap();
    let n = p.plant_set.len();
    assert_eq!(v["members"], serde_json::json!((1..=n).collect::<Vec<_>>()));
    for m in 1..=n {
        assert!(
            cases.iter().any(|c| c["member"] == m),
            "no case on member {m}"
        );
    }
    assert!(cases.iter().all(|c| c["member"].is_u64()));
    // The verdict is over every member's cases.
    let all = cases.iter().all(|c| c["within_promise"] == true);
    assert_eq!(v["all_within_promise"].as_bool().unwrap(), all);
    let worst = &v["worst_case"];
    assert!(
        worst["member"].is_u64() && worst["controller"].is_string(),
        "{worst}"
    );
    for (index, (name, chain)) in p.plant_set.iter().enumerate() {
        let case = cases
            .iter()
            .find(|c| {
                c["member"] == index + 1
                    && c["controller"] == "robust_linear"
                    && c["reference"] == "step"
            })
            .expect("the robust linear step");
        let ours = case["overshoot_pct"].as_f64().unwrap();
        let unstaged = case["promised_overshoot_pct"][1].as_f64().unwrap();
        assert!(
            (ours - unstaged).abs() <= COMPENSATOR_RESIDUAL_PCT,
            "member {}: compensator residual {} points",
            index + 1,
            ours - unstaged
        );
        let (_, model) = chain.fitted_models().next().unwrap();
        let input = serde_json::json!({
            "kp": kp,
            "pi2": {"fi_hz": 300.0, "fi2_hz": 40.0},
            "notch": {"f_hz": 747.0, "zeta_num": 0.0089, "zeta_den": 1.0},
            "poles": model.terms().iter().map(|t| [t.pole.re, t.pole.im]).collect::<Vec<_>>(),
            "residues": model.terms().iter().map(|t| [t.residue.re, t.residue.im]).collect::<Vec<_>>(),
            "duration_s": 20e-3,
            "dt_s": 1e-6,
            "sampled_fs_hz": 1e6,
        });
        let reference = crate::common::run_reference("frf_set_member_step.py", &input);
        let r = reference["overshoot_pct"].as_f64().unwrap();
        eprintln!(
            "member {} ({name}): verify's compensated step OS {ours:.6} % vs python-control {r:.6} % \
             ({:+.1e} points)",
            index + 1,
            ours - r
        );
        assert!(
            (ours - r).abs() <= OVERSHOOT_TOLERANCE_PCT + COMPENSATOR_RESIDUAL_PCT,
            "member {}: {ours} vs {r}",
            index + 1
        );
    }
}

#[test]
fn verify_on_a_set_takes_one_member_and_refuses_one_out_of_range() {
    let out = resetshape(&[&VERIFY[..], &["--member", "9", "--quiet"]].concat());
    assert!(!out.status.success());
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(e.contains("--member") && e.contains("1 to 5"), "{e}");
    let out = resetshape(&[
        "verify",
        "--hysteresis",
        "data/p621_synthetic_pi_true.json",
        "--member",
        "1",
        "--quiet",
    ]);
    assert!(!out.status.success());
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(e.contains("--member") && e.contains("not a set"), "{e}");
}
