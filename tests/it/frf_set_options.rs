//! `[plant] kind = "frf_set"` takes the options of `kind = "frf"`, applied to every member
//! (issue 30: "each read as above (same options)").

use num_complex::Complex64;
use resetshape::lti::frf_import::{import_one, ImportOptions};
use resetshape::lti::vector_fit::{coherence_weights, fit, FitOptions, FitOrder};
use resetshape_app::config::{Config, Problem};
use std::path::Path;

const SET_TOML: &str = include_str!("../../configs/p621_frf_set.toml");

const FILES: [&str; 5] = [
    "p621_set_1_0.5V.csv",
    "p621_set_2_1.25V.frd",
    "p621_set_3_2.5V.txt",
    "p621_set_4_3.75V.csv",
    "p621_set_5_5V.frd",
];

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
        assert!((model.rms_error_pct() - auto.rms_error_pct()).abs() < 1e-12, "{name}");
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
