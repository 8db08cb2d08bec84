//! The PI fit's automatic number of plays (docs/method.md §8, "How many plays"): on
//! generated Prandtl–Ishlinskii stages, the default fit's slope bounds against the
//! generating model's closed form, and the warnings for amplitudes below a model's
//! resolution. Provenance: tests/reference/README.md. Run with `--nocapture` to see the
//! measured deviations (the default fit and, for comparison, the former fixed 20 plays).

use std::process::Command;

use resetshape::hysteresis::prandtl_ishlinskii::PiParameters;
use resetshape::hysteresis::{
    fit_pi, model_slope_bounds, FittedModel, Hysteresis, MeasuredLoop, PiFitOptions, PiModel,
};

use crate::common::{data, pi, truth_pi};
use resetshape_app::files::load_loops;

/// Acceptance tolerance of the issue: slope bounds and `kappa_max_slope` of the default
/// fit within 3 % of the generating model's.
const SLOPE_TOLERANCE: f64 = 0.03;

/// The loops of `ranges_v` as data/README.md makes them: `u = (range/2)(1 − cos 2πk/400)`,
/// two periods from rest at 0 V, simulated exactly with the generating model, plus
/// Gaussian noise of standard deviation `noise` times the largest loop's peak-to-peak
/// (xorshift64 + Box–Muller, fixed seed).
fn loops_of(model: &PiModel, ranges_v: &[f64], noise: f64) -> Vec<MeasuredLoop> {
    let top = ranges_v.iter().cloned().fold(0.0, f64::max);
    let mut m = model.clone();
    m.reset();
    let y = m.simulate(&[0.0, top]);
    let noise_um = noise * (y[1] - y[0]).abs();
    let mut seed = 0x9E37_79B9_7F4A_7C15u64;
    let mut uniform = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        ((seed >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    };
    ranges_v
        .iter()
        .map(|&range| {
            let k = 0..=800;
            let u_v: Vec<f64> = k
                .clone()
                .map(|k| {
                    0.5 * range * (1.0 - (2.0 * std::f64::consts::PI * k as f64 / 400.0).cos())
                })
                .collect();
            let mut m = model.clone();
            m.reset();
            let y_um = m
                .simulate(&u_v)
                .into_iter()
                .map(|y| {
                    let (a, b) = (uniform(), uniform());
                    y + noise_um * (-2.0 * a.ln()).sqrt() * (2.0 * std::f64::consts::PI * b).cos()
                })
                .collect();
            MeasuredLoop {
                range: format!("{range}V"),
                t_s: k.map(|k| k as f64 / 400.0).collect(),
                u_v,
                y_um,
            }
        })
        .collect()
}

/// The closed form of the generating model (non-negative weights): along the loop of
/// amplitude `A` the least slope is `w0` and the largest `w0 + Σ_{r_i < A} w_i`
/// (`hysteresis::slopes`, Masing's rule).
fn closed_form(p: &PiParameters, a: f64) -> (f64, f64) {
    let sum: f64 = p
        .thresholds
        .iter()
        .zip(&p.weights)
        .filter(|(r, _)| **r < a)
        .map(|(_, w)| w)
        .sum();
    (p.linear_weight, p.linear_weight + sum)
}

struct Stage {
    name: &'static str,
    truth: PiModel,
    loops: Vec<MeasuredLoop>,
    /// The loops' amplitudes and the other amplitudes asked about (V).
    amplitudes_v: Vec<f64>,
}

fn stages() -> Vec<Stage> {
    // (1) the issue's layout: 30 plays up to 59.3 V (off any fitting grid), weights
    //     ∝ e^{−r/25 V}, loops of 10–100 V
    let r1: Vec<f64> = (1..=30).map(|k| 2.0 * k as f64 - 0.74).collect();
    let w1: Vec<f64> = r1.iter().map(|r| 0.06 * (-r / 25.0).exp()).collect();
    let issue = pi(r1, w1, 0.3);
    let ranges = [10.0, 25.0, 50.0, 75.0, 100.0];
    let asked = vec![5.0, 7.5, 12.5, 20.0, 25.0, 37.5, 45.0, 50.0];
    // (2) thresholds clustered at small amplitudes, r_k = 60 ((k+2)/27)² from 0.74 V,
    //     weights falling
    let r2: Vec<f64> = (1..=25)
        .map(|k| 60.0 * ((k + 2) as f64 / 27.0).powi(2))
        .collect();
    let w2: Vec<f64> = (0..25)
        .map(|k| 0.05 * (1.0 - 0.8 * k as f64 / 24.0))
        .collect();
    let clustered = pi(r2, w2, 0.5);
    let ranges2 = [10.0, 20.0, 40.0, 70.0, 100.0];
    let asked2 = vec![5.0, 7.0, 10.0, 15.0, 20.0, 35.0, 50.0];
    // (3) six large, uneven plays
    let few = pi(
        vec![3.1, 8.7, 17.3, 29.9, 41.2, 55.5],
        vec![0.4, 0.25, 0.3, 0.15, 0.2, 0.1],
        0.35,
    );
    let noise = 0.0005; // 0.05 % of the largest loop's peak-to-peak, as data/ (0.05 of 100 µm)
    vec![
        Stage {
            name: "issue layout, exact",
            loops: loops_of(&issue, &ranges, 0.0),
            truth: issue.clone(),
            amplitudes_v: asked.clone(),
        },
        Stage {
            name: "issue layout, noise",
            loops: loops_of(&issue, &ranges, noise),
            truth: issue,
            amplitudes_v: asked.clone(),
        },
        Stage {
            name: "clustered, exact",
            loops: loops_of(&clustered, &ranges2, 0.0),
            truth: clustered,
            amplitudes_v: asked2,
        },
        Stage {
            name: "six plays, exact",
            loops: loops_of(&few, &ranges, 0.0),
            truth: few,
            amplitudes_v: asked,
        },
        Stage {
            name: "data/ P-621 (noise 0.05 um)",
            loops: load_loops(data("p621_synthetic_loops.csv")).unwrap(),
            truth: truth_pi(),
            amplitudes_v: vec![0.5, 0.75, 1.25, 2.0, 2.5, 3.75, 5.0],
        },
    ]
}

/// The weight of the generating model's plays within one fit gap `h` of the amplitude `a`
/// (`|r − a| < h`): the fit cannot tell on which side of `a` such a play lies (it splits
/// it between the grid points around it), so the largest slope at `a` is uncertain by up
/// to that weight (docs/method.md §8, "How many plays").
fn straddling_weight(p: &PiParameters, a: f64, h: f64) -> f64 {
    p.thresholds
        .iter()
        .zip(&p.weights)
        .filter(|(r, _)| (**r - a).abs() < h)
        .map(|(_, w)| w)
        .sum()
}

/// Worst relative deviation of the fit's slope bounds from the closed form over the
/// amplitudes, beyond the allowance for the plays within a gap `h` of each amplitude
/// ([`straddling_weight`], relative to the reference slope; 0 at amplitudes with no such
/// play), with the amplitude; and the relative deviation of `kappa_max_slope`.
fn deviations(fit: &PiModel, s: &Stage, h: f64) -> (f64, f64, f64) {
    let b = model_slope_bounds(&mut FittedModel::Pi(fit.clone()), &s.amplitudes_v, 0.0).unwrap();
    let p = s.truth.parameters();
    let mut worst: f64 = 0.0;
    let mut at = 0.0;
    let (mut hi_max, mut lo_min) = (f64::NEG_INFINITY, f64::INFINITY);
    for (i, &a) in s.amplitudes_v.iter().enumerate() {
        let (lo, hi) = closed_form(p, a);
        hi_max = hi_max.max(hi);
        lo_min = lo_min.min(lo);
        let straddle = straddling_weight(p, a, h);
        for (got, want, allowance) in [
            (b.slope_min_um_per_v[i], lo, 0.0),
            (b.slope_max_um_per_v[i], hi, straddle / hi),
        ] {
            let d = (got - want).abs() / want - allowance;
            if d > worst {
                worst = d;
                at = a;
            }
        }
    }
    let kappa = hi_max / lo_min;
    (worst, at, (b.kappa_max_slope - kappa).abs() / kappa)
}

#[test]
fn default_pi_fit_resolves_the_slope_bounds_of_generated_stages() {
    // Reference: the generating models' closed-form slope bounds (above) at every loop
    // amplitude and at the amplitudes asked about; tolerance SLOPE_TOLERANCE (the issue's),
    // beyond the weight of the stage's plays within one fit gap of the amplitude (which
    // no grid of that spacing places on the right side; `straddling_weight`).
    let mut worst_all: (f64, f64) = (0.0, 0.0);
    let mut failures = Vec::new();
    for s in stages() {
        let (fit, report) = fit_pi(&s.loops, &PiFitOptions::default()).unwrap();
        let (twenty, _) = fit_pi(&s.loops, &PiFitOptions::with_plays(20)).unwrap();
        let grid = report.play_grid.as_ref().unwrap();
        let h = grid.threshold_spacing_v;
        let (d, at, dk) = deviations(&fit, &s, h);
        let (d0, at0, _) = deviations(&fit, &s, 0.0);
        let (d20, at20, dk20) = deviations(&twenty, &s, 0.0);
        println!(
            "{:<28} without the allowance for plays within {h} V of an amplitude: worst {:.2} % at {at0} V",
            s.name,
            100.0 * d0
        );
        println!(
            "{:<28} default {} plays ({:.4} V apart, resolution {:.4} V): slopes worst {:.2} % at {} V, kappa_max_slope {:.2} % | 20 plays: worst {:.2} % at {} V, kappa_max_slope {:.2} %",
            s.name,
            grid.plays,
            grid.threshold_spacing_v,
            grid.resolution_v,
            100.0 * d,
            at,
            100.0 * dk,
            100.0 * d20,
            at20,
            100.0 * dk20
        );
        assert_eq!(grid.chosen, "automatic");
        assert!(report.warnings.is_empty(), "{:?}", report.warnings);
        // every amplitude asked about is resolved by the chosen grid
        let smallest = s.amplitudes_v.iter().cloned().fold(f64::INFINITY, f64::min);
        assert!(grid.resolution_v <= smallest * (1.0 + 1e-9), "{}", s.name);
        assert!(fit
            .resolution_warning(&s.amplitudes_v, "amplitudes")
            .is_none());
        if d > SLOPE_TOLERANCE || dk > SLOPE_TOLERANCE {
            failures.push(format!(
                "{}: slopes {d} at {at} V, kappa_max_slope {dk}",
                s.name
            ));
        }
        worst_all = (worst_all.0.max(d), worst_all.1.max(dk));
    }
    assert!(failures.is_empty(), "{failures:?}");
    println!(
        "worst over the stages: slopes {:.2} %, kappa_max_slope {:.2} %",
        100.0 * worst_all.0,
        100.0 * worst_all.1
    );
}

#[test]
fn an_amplitude_asked_below_the_data_is_resolved_when_the_fit_is_told() {
    // Reference: the closed form again. The issue-layout stage asked at 2 V, below the
    // default fit's resolution (2.5 V, half its smallest loop amplitude 5 V): the default
    // fit warns there, a fit told the amplitude (resolve_amplitude_v, as `[uncertainty]`
    // tells it the half ranges) resolves it.
    let s = &stages()[0];
    let (fit, _) = fit_pi(&s.loops, &PiFitOptions::default()).unwrap();
    let w = fit.resolution_warning(&[2.0, 5.0], "amplitudes").unwrap();
    assert!(w.contains("amplitudes 2 V lie below"), "{w}");
    let told = PiFitOptions {
        resolve_amplitude_v: Some(2.0),
        ..PiFitOptions::default()
    };
    let (fit, report) = fit_pi(&s.loops, &told).unwrap();
    let grid = report.play_grid.unwrap();
    assert!(grid.resolution_v <= 2.0 * (1.0 + 1e-9), "{grid:?}");
    let b = model_slope_bounds(&mut FittedModel::Pi(fit), &[2.0], 0.0).unwrap();
    let (lo, hi) = closed_form(s.truth.parameters(), 2.0);
    println!(
        "told 2 V: {} plays, slopes {:.4} .. {:.4} against {lo:.4} .. {hi:.4}",
        grid.plays, b.slope_min_um_per_v[0], b.slope_max_um_per_v[0]
    );
    assert!((b.slope_max_um_per_v[0] - hi).abs() / hi <= SLOPE_TOLERANCE);
    assert!((b.slope_min_um_per_v[0] - lo).abs() / lo <= SLOPE_TOLERANCE);
}

#[test]
fn a_coarse_explicit_plays_warns_and_too_much_work_is_refused() {
    // Reference: the resolution rule in closed form: 10 plays up to 5 V are 0.5 V apart,
    // so they resolve amplitudes from 8 × 0.5 = 4 V; the smallest loop amplitude is 0.5 V.
    let dir = tempfile::tempdir().unwrap();
    let bin = env!("CARGO_BIN_EXE_resetshape");
    let run = |args: &[&str]| {
        Command::new(bin)
            .args(args)
            .current_dir(dir.path())
            .output()
            .unwrap()
    };
    let loops = data("p621_synthetic_loops.csv");
    let loops = loops.to_str().unwrap();
    let out = run(&[
        "hysteresis",
        "fit",
        loops,
        "--plays",
        "10",
        "--out",
        "pi10.json",
        "--json",
        "fit.json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    println!("{stderr}");
    assert!(
        stderr.contains("warning:") && stderr.contains("10 plays"),
        "{stderr}"
    );
    let fit: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("fit.json")).unwrap())
            .unwrap();
    assert_eq!(fit["play_grid"]["plays"], 10);
    assert_eq!(fit["play_grid"]["chosen"], "explicit");
    assert!((fit["play_grid"]["resolution_v"].as_f64().unwrap() - 4.0).abs() < 1e-9);
    assert_eq!(fit["warnings"].as_array().unwrap().len(), 1);
    let out = run(&[
        "hysteresis",
        "gain",
        "pi10.json",
        "--amplitudes-v",
        "0.5,5",
        "--json",
        "-",
    ]);
    assert!(out.status.success());
    let g: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let w = g["warnings"].as_array().unwrap();
    assert_eq!(w.len(), 1, "{g}");
    let w = w[0].as_str().unwrap();
    assert!(w.contains("0.5 V") && w.contains("--plays"), "{w}");
    assert!(String::from_utf8_lossy(&out.stderr).contains("warning:"));

    // the default fit: automatic, 160 plays 0.03125 V apart resolving from 0.25 V: no warning
    // at 0.5 V, one at 0.2 V
    let out = run(&[
        "hysteresis",
        "fit",
        loops,
        "--out",
        "pi.json",
        "--json",
        "fit.json",
    ]);
    assert!(out.status.success());
    let fit: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("fit.json")).unwrap())
            .unwrap();
    println!("{}", fit["play_grid"]);
    // 160 plays up to 5 V and 7 first-loading plays 0.625 V apart up to 9.375 V
    assert_eq!(fit["play_grid"]["plays"], 167);
    assert_eq!(fit["play_grid"]["first_loading_plays"], 7);
    assert_eq!(fit["play_grid"]["threshold_spacing_v"], 0.03125);
    assert_eq!(fit["warnings"], serde_json::json!([]));
    let g: serde_json::Value = serde_json::from_slice(
        &run(&[
            "hysteresis",
            "gain",
            "pi.json",
            "--amplitudes-v",
            "0.5,5",
            "--json",
            "-",
        ])
        .stdout,
    )
    .unwrap();
    assert_eq!(g["warnings"], serde_json::json!([]));
    let g: serde_json::Value = serde_json::from_slice(
        &run(&[
            "hysteresis",
            "gain",
            "pi.json",
            "--amplitudes-v",
            "0.2",
            "--json",
            "-",
        ])
        .stdout,
    )
    .unwrap();
    assert_eq!(g["warnings"].as_array().unwrap().len(), 1, "{g}");
    // a Bouc–Wen model has no thresholds: no warning, and the array is still there
    let g: serde_json::Value = serde_json::from_slice(
        &run(&[
            "hysteresis",
            "gain",
            data("p621_synthetic_bouc_wen_true.json").to_str().unwrap(),
            "--amplitudes-v",
            "0.25",
            "--json",
            "-",
        ])
        .stdout,
    )
    .unwrap();
    assert_eq!(g["warnings"], serde_json::json!([]));

    // --plays beyond the work bound (samples × plays², limits.rs) is refused before any
    // work, naming --plays: 40 000 samples allow sqrt(5e9 / 40 000) = 353 plays
    let mut csv = String::from("t_s,u_v,y_um\n");
    for k in 0..40_000 {
        let u = 5.0 * (1.0 - (k as f64 * 0.01).cos());
        csv.push_str(&format!("{},{u},{}\n", k as f64 * 1e-3, 2.0 * u));
    }
    std::fs::write(dir.path().join("big.csv"), csv).unwrap();
    let out = run(&["hysteresis", "fit", "big.csv", "--plays", "400"]);
    let e = String::from_utf8_lossy(&out.stderr);
    println!("{e}");
    assert!(
        !out.status.success() && e.contains("--plays") && e.contains("353"),
        "{e}"
    );
    assert!(!e.contains("panicked"), "{e}");
}
