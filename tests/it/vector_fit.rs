//! The fitted rational model of a measured FRF (`resetshape::lti::vector_fit`), against
//! the known plant of synthetic FRFs (P-621's eq. 1 and a two-mode voice-coil stage, exact
//! and with 1 % complex noise over several draws) and against scikit-rf's vector fitting
//! (a second implementation) on the repository's noisy P-621 FRF.

use num_complex::Complex64;
use resetshape::lti::elements::{piezo_electrical, piezo_mechanical};
use resetshape::lti::frf::Frf;
use resetshape::lti::transfer_function::TransferFunction;
use resetshape::lti::vector_fit::{fit, FitOptions, FitOrder};
use std::f64::consts::PI;

use crate::frf_family::splitmix::Rng;

fn p621() -> TransferFunction {
    piezo_electrical(10.0, 935.0)
        .unwrap()
        .series(&piezo_mechanical(0.4986, 747.0, 0.0089).unwrap(), "P")
        .unwrap()
}

/// A two-mode voice-coil stage: a rigid body on a soft flexure (8 Hz, ζ 0.05) and two
/// flexible modes (420 Hz, ζ 0.02; 1.9 kHz, ζ 0.01) in parallel, `x/F` in µm/N.
fn voice_coil() -> TransferFunction {
    let mode = |f_hz: f64, zeta: f64, gain: f64| {
        let w = 2.0 * PI * f_hz;
        (gain * w * w, [1.0, 2.0 * zeta * w, w * w])
    };
    // Sum of three second-order terms over the product of their denominators.
    let terms = [
        mode(8.0, 0.05, 50.0),
        mode(420.0, 0.02, -4.0),
        mode(1900.0, 0.01, 1.0),
    ];
    let mut den = vec![1.0];
    for (_, d) in &terms {
        den = resetshape::lti::transfer_function::polynomial_mul(&den, d);
    }
    let mut num = vec![0.0; den.len()];
    for (i, (k, _)) in terms.iter().enumerate() {
        let mut others = vec![*k];
        for (j, (_, d)) in terms.iter().enumerate() {
            if i != j {
                others = resetshape::lti::transfer_function::polynomial_mul(&others, d);
            }
        }
        let off = num.len() - others.len();
        for (a, b) in num[off..].iter_mut().zip(&others) {
            *a += b;
        }
    }
    TransferFunction::new("VC", &num, &den).unwrap()
}

fn log_grid(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| lo * (hi / lo).powf(i as f64 / (n - 1) as f64))
        .collect()
}

/// `tf` sampled on `f`, each sample times `1 + noise·(n₁ + j n₂)/√2` (as data/README.md's
/// noisy FRF).
fn sample(tf: &TransferFunction, f: &[f64], noise: f64, rng: &mut Rng) -> Frf {
    let g: Vec<Complex64> = f
        .iter()
        .map(|&f| {
            let (a, b) = rng.normal_pair();
            tf.response(2.0 * PI * f)
                * (Complex64::new(1.0, 0.0)
                    + Complex64::new(a, b) * (noise / std::f64::consts::SQRT_2))
        })
        .collect();
    Frf::new("synthetic", f, &g).unwrap()
}

/// Largest relative distance `|p − p_true|/|p_true|` from each true pole to the nearest
/// fitted one (the orders must agree).
fn worst_pole_error(fitted: &[Complex64], truth: &[Complex64]) -> f64 {
    assert_eq!(fitted.len(), truth.len(), "{fitted:?} vs {truth:?}");
    truth
        .iter()
        .map(|t| {
            fitted
                .iter()
                .map(|p| (p - t).norm() / t.norm())
                .fold(f64::INFINITY, f64::min)
        })
        .fold(0.0, f64::max)
}

#[test]
fn p621_poles_from_exact_and_noisy_data() {
    // Reference: the poles of eq. (1) with Table 1 (−2π·935 and the 747 Hz pair, ζ 0.0089).
    let truth = p621().poles().to_vec();
    let f = log_grid(5.0, 8000.0, 800);
    let exact = fit(
        &sample(&p621(), &f, 0.0, &mut Rng(1)),
        &FitOptions::default(),
    )
    .unwrap();
    assert_eq!(exact.order(), 3);
    let e = worst_pole_error(&exact.poles(), &truth);
    eprintln!(
        "P-621 exact: rms {:.2e} %, worst pole error {e:.2e}",
        exact.rms_error_pct()
    );
    assert!(e < 1e-8, "{e}");
    let mut worst: f64 = 0.0;
    for seed in 0..10 {
        let m = fit(
            &sample(&p621(), &f, 0.01, &mut Rng(1000 + seed)),
            &FitOptions::default(),
        )
        .unwrap();
        assert_eq!(m.order(), 3, "draw {seed}: {:?}", m.poles());
        // The fit error of the true order is the noise's: 1 % RMS.
        assert!(
            (0.9..1.1).contains(&m.rms_error_pct()),
            "{}",
            m.rms_error_pct()
        );
        worst = worst.max(worst_pole_error(&m.poles(), &truth));
    }
    eprintln!("P-621 1 % noise, 10 draws: worst relative pole error {worst:.2e}");
    assert!(worst < 5e-3, "{worst}");
}

#[test]
fn voice_coil_poles_from_exact_and_noisy_data() {
    // Reference: the six poles of the three modes of `voice_coil`.
    let truth = voice_coil().poles().to_vec();
    let f = log_grid(1.0, 5000.0, 600);
    let exact = fit(
        &sample(&voice_coil(), &f, 0.0, &mut Rng(2)),
        &FitOptions::default(),
    )
    .unwrap();
    assert_eq!(exact.order(), 6, "{:?}", exact.poles());
    let e = worst_pole_error(&exact.poles(), &truth);
    eprintln!(
        "voice coil exact: rms {:.2e} %, worst pole error {e:.2e}",
        exact.rms_error_pct()
    );
    assert!(e < 1e-8, "{e}");
    let mut worst: f64 = 0.0;
    for seed in 0..10 {
        let data = sample(&voice_coil(), &f, 0.01, &mut Rng(2000 + seed));
        let m = fit(&data, &FitOptions::default()).unwrap();
        assert_eq!(m.order(), 6, "draw {seed}: {:?}", m.poles());
        assert!(
            (0.9..1.1).contains(&m.rms_error_pct()),
            "{}",
            m.rms_error_pct()
        );
        worst = worst.max(worst_pole_error(&m.poles(), &truth));
    }
    eprintln!("voice coil 1 % noise, 10 draws: worst relative pole error {worst:.2e}");
    assert!(worst < 5e-3, "{worst}");
}

#[test]
fn the_repository_noisy_p621_frf() {
    // Reference: the generating plant (data/README.md): order 3, the noise's 1 % RMS error.
    let text = std::fs::read_to_string(crate::common::data("p621_frf_noisy.csv")).unwrap();
    let frf = Frf::from_csv_str(&text, "p621_frf_noisy.csv").unwrap();
    let m = fit(&frf, &FitOptions::default()).unwrap();
    let truth = p621().poles().to_vec();
    let e = worst_pole_error(&m.poles(), &truth);
    eprintln!(
        "data/p621_frf_noisy.csv: order {}, rms {:.3} %, poles {:?}, worst pole error {e:.2e}",
        m.order(),
        m.rms_error_pct(),
        m.poles()
    );
    assert_eq!(m.order(), 3);
    assert!(
        (0.9..1.1).contains(&m.rms_error_pct()),
        "{}",
        m.rms_error_pct()
    );
    assert!(e < 5e-3, "{e}");
    // A fixed higher order fits the noise a little better, never worse.
    let m5 = fit(
        &frf,
        &FitOptions {
            order: FitOrder::Fixed(5),
            ..FitOptions::default()
        },
    )
    .unwrap();
    assert!(m5.rms_error_pct() <= m.rms_error_pct() * 1.001);
}

/// The shaped example (`configs/p621_shaped.toml`) with its `[plant]` table replaced.
fn shaped_with_plant(plant: &str) -> String {
    let t = std::fs::read_to_string(
        std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("configs/p621_shaped.toml"),
    )
    .unwrap();
    let (i, j) = (t.find("[plant]").unwrap(), t.find("[uncertainty]").unwrap());
    format!("{}{plant}\n{}", &t[..i], &t[j..])
}

fn shaped_fc1_hz(toml: &str) -> (f64, resetshape_app::design::DesignReport) {
    let problem = resetshape_app::config::Config::from_toml(toml, "shaped.toml")
        .unwrap()
        .problem(&std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("configs"))
        .unwrap();
    let r = resetshape_app::design::design_with(
        &problem,
        resetshape_app::design::Scope::Loops,
        &resetshape::progress::NoProgress,
    )
    .unwrap();
    (r.cglp.as_ref().unwrap().sweep.fc_hz.nominal, r)
}

#[test]
fn shaped_tuner_through_the_fit_of_the_noisy_frf() {
    // Reference: the shaped tuner on the rational P-621 model (configs/p621_shaped.toml).
    // Through the fit (its state space as the plant) it must reach fc(1) within 1 %, and so
    // on the FRF itself (its search and KP on the fit, the margins on the data; more draws
    // in tests/it/shaped_fit.rs).
    let (fc_model, _) = shaped_fc1_hz(&shaped_with_plant(
        "[plant]\nkind = \"piezo\"\nke = 10.0\nfe_hz = 935.0\nkm = 0.4986\nfm_hz = 747.0\nzeta_m = 0.0089\n",
    ));
    let text = std::fs::read_to_string(crate::common::data("p621_frf_noisy.csv")).unwrap();
    let frf = Frf::from_csv_str(&text, "p621_frf_noisy.csv").unwrap();
    let ss = fit(&frf, &FitOptions::default())
        .unwrap()
        .state_space()
        .unwrap();
    let rows = |m: &nalgebra::DMatrix<f64>| {
        let r: Vec<String> = m
            .row_iter()
            .map(|r| {
                format!(
                    "[{}]",
                    r.iter()
                        .map(|x| format!("{x:e}"))
                        .collect::<Vec<_>>()
                        .join(", ")
                )
            })
            .collect();
        format!("[{}]", r.join(", "))
    };
    let b = nalgebra::DMatrix::from_column_slice(ss.b.len(), 1, ss.b.as_slice());
    let c = nalgebra::DMatrix::from_row_slice(1, ss.c.len(), ss.c.as_slice());
    let (fc_fit, _) = shaped_fc1_hz(&shaped_with_plant(&format!(
        "[plant]\nkind = \"ss\"\na = {}\nb = {}\nc = {}\n",
        rows(&ss.a),
        rows(&b),
        rows(&c)
    )));
    let (fc_frf, r) = shaped_fc1_hz(&shaped_with_plant(
        "[plant]\nkind = \"frf\"\ncsv = \"../data/p621_frf_noisy.csv\"\n",
    ));
    let rel = |x: f64| 100.0 * (x / fc_model - 1.0);
    eprintln!(
        "shaped fc(1): model {fc_model:.2} Hz, fit as plant {fc_fit:.2} Hz ({:+.2} %), FRF with fit {fc_frf:.2} Hz ({:+.2} %)",
        rel(fc_fit),
        rel(fc_frf)
    );
    assert!(rel(fc_fit).abs() < 1.0, "{}", rel(fc_fit));
    assert!(rel(fc_frf).abs() < 1.0, "{}", rel(fc_frf));
    // The FRF design says it used the fit, with its error at the CgLp's cross-over.
    let m = r
        .plant_model
        .as_ref()
        .expect("a measured plant reports its model");
    assert_eq!((m.kind, m.order), ("fitted", 3));
    assert!(m
        .error_at_fc
        .iter()
        .any(|e| e.at == "cglp fc(1)" && e.error_pct < 3.0));
}

#[test]
#[cfg_attr(
    not(resetshape_python),
    ignore = "needs the reference Python with scikit-rf: set RESETSHAPE_PYTHON or create .venv as .ci/run does"
)]
fn noisy_p621_fit_against_scikit_rf() {
    // Reference: scikit-rf's vector fitting (tests/reference/vector_fit.py) of the same
    // data at the same order (one real pole, one pair). Its residues are fitted on the
    // absolute error, ours on the relative one: the poles agree, and ours has the smaller
    // relative error (scikit-rf's is reported).
    let text = std::fs::read_to_string(crate::common::data("p621_frf_noisy.csv")).unwrap();
    let frf = Frf::from_csv_str(&text, "p621_frf_noisy.csv").unwrap();
    let w: Vec<f64> = frf.omega().collect();
    let g: Vec<Complex64> = w.iter().map(|&w| frf.response(w)).collect();
    let r = crate::common::run_reference(
        "vector_fit.py",
        &serde_json::json!({
            "f_hz": w.iter().map(|w| w / (2.0 * PI)).collect::<Vec<_>>(),
            "re": g.iter().map(|g| g.re).collect::<Vec<_>>(),
            "im": g.iter().map(|g| g.im).collect::<Vec<_>>(),
            "n_real": 1,
            "n_cmplx": 1,
        }),
    );
    let ours = fit(
        &frf,
        &FitOptions {
            order: FitOrder::Fixed(3),
            ..FitOptions::default()
        },
    )
    .unwrap();
    let theirs: Vec<Complex64> = r["poles"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|p| {
            let p = Complex64::new(p[0].as_f64().unwrap(), p[1].as_f64().unwrap());
            if p.im == 0.0 {
                vec![p]
            } else {
                vec![p, p.conj()]
            }
        })
        .collect();
    let e = worst_pole_error(&ours.poles(), &theirs);
    let skrf_rms = r["rms_error_pct"].as_f64().unwrap();
    eprintln!(
        "scikit-rf: poles {theirs:?}, RMS relative error {skrf_rms:.3} %; ours {:.3} %, worst pole distance {e:.2e}",
        ours.rms_error_pct()
    );
    assert!(e < 1e-3, "{e}");
    assert!(
        ours.rms_error_pct() <= skrf_rms,
        "{} > {skrf_rms}",
        ours.rms_error_pct()
    );
}
