//! Hysteresis models, fits and equivalent gain (docs/method.md §8). Data: the SYNTHETIC loops in
//! `data/` written by `examples/synthetic_hysteresis.rs` (truth models beside them).
//! Run with `--nocapture` to see the measured numbers.

use proptest::prelude::*;
use resetshape::hysteresis::prandtl_ishlinskii::PiParameters;
use resetshape::hysteresis::{
    equivalent_gain, fit_bouc_wen, fit_pi, parse_loops, BoucWenFitOptions, Compensation,
    Hysteresis, PiFitOptions, PiModel, SignalUnit,
};
use resetshape::Error;
use resetshape_app::files::load_loops;

/// Noise standard deviation used by the generating example (µm).
const NOISE_UM: f64 = 0.05;
const AMPLITUDES_V: [f64; 5] = [0.5, 1.25, 2.5, 3.75, 5.0];

use crate::common::{data, truth_bouc_wen, truth_pi};

fn pi(thresholds: Vec<f64>, weights: Vec<f64>, w0: f64, y_off: f64) -> PiModel {
    PiModel::new(PiParameters {
        thresholds,
        weights,
        linear_weight: w0,
        input_offset: 0.0,
        output_offset: y_off,
        input_unit: SignalUnit::Volt,
        output_unit: SignalUnit::Micrometre,
    })
    .unwrap()
}

/// A random PI model whose loading slopes stay > 0 (some weights negative), and a random
/// input sequence.
fn model_and_input() -> impl Strategy<Value = (PiModel, Vec<f64>)> {
    (
        prop::collection::vec((0.01f64..2.0, -0.3f64..1.0), 1..12),
        0.2f64..3.0,
        -20.0f64..20.0,
        prop::collection::vec(-10.0f64..10.0, 1..200),
    )
        .prop_map(|(steps, w0, y_off, u)| {
            let mut r = 0.0;
            let mut slope = w0;
            let mut thresholds = Vec::new();
            let mut weights = Vec::new();
            for (dr, w) in steps {
                r += dr;
                // keep every partial sum w0 + … + wi ≥ 0.1·w0 (Kuhnen's invertibility condition)
                let w = w.max(0.1 * w0 - slope);
                slope += w;
                thresholds.push(r);
                weights.push(w);
            }
            (pi(thresholds, weights, w0, y_off), u)
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, failure_persistence: None, ..ProptestConfig::default() })]

    // Reference: identity. PI⁻¹[PI[u]] = u exactly (Krejčí & Kuhnen 2001), and PI[PI⁻¹[y]] = y.
    #[test]
    fn pi_inverse_composed_with_model_is_identity((model, u) in model_and_input()) {
        let mut forward = model.clone();
        let mut inverse = model.inverse().unwrap();
        let y = forward.simulate(&u);
        let back = inverse.simulate(&y);
        for (a, b) in u.iter().zip(&back) {
            prop_assert!((a - b).abs() <= 1e-9 * (1.0 + a.abs()), "u = {a}, PI^-1[PI[u]] = {b}");
        }
        let again = forward.simulate(&inverse.simulate(&u));
        for (a, b) in u.iter().zip(&again) {
            prop_assert!((a - b).abs() <= 1e-9 * (1.0 + a.abs()), "y = {a}, PI[PI^-1[y]] = {b}");
        }
        // and the inverse of the inverse is the model again
        let twice = model.inverse().unwrap().inverse().unwrap();
        for (a, b) in twice.parameters().weights.iter().zip(&model.parameters().weights) {
            prop_assert!((a - b).abs() <= 1e-9 * (1.0 + b.abs()));
        }
    }
}

// Reference: the generating PI model (data/p621_synthetic_pi_true.json) and the noise level
// σ = 0.05 µm. A good fit leaves the noise: RMS error ≤ 1.5σ against the noisy data, and
// the fitted model's output is close to the noise-free truth.
#[test]
fn pi_fit_to_pi_data_reaches_the_noise_level() {
    let loops = load_loops(data("p621_synthetic_loops.csv")).unwrap();
    assert_eq!(loops.len(), 5);
    let (mut fitted, report) = fit_pi(&loops, &PiFitOptions::default()).unwrap();
    let mut truth = truth_pi();
    let mut worst_truth_rms: f64 = 0.0;
    for (l, fit) in loops.iter().zip(&report.loops) {
        let y_fit = fitted.simulate(&l.u_v);
        let y_true = truth.simulate(&l.u_v);
        let rms = (y_fit
            .iter()
            .zip(&y_true)
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            / y_fit.len() as f64)
            .sqrt();
        worst_truth_rms = worst_truth_rms.max(rms);
        println!(
            "PI fit on PI data, range {:>5}: rms {:.4} um ({:.4} %), max {:.4} um ({:.3} %), vs truth rms {:.4} um",
            fit.range, fit.rms_error_um, fit.rms_error_pct, fit.max_error_um, fit.max_error_pct, rms
        );
        assert!(
            fit.rms_error_um <= 1.5 * NOISE_UM,
            "range {}: rms {}",
            fit.range,
            fit.rms_error_um
        );
    }
    println!(
        "PI fit on PI data: overall rms {:.4} um, max {:.4} um",
        report.rms_error_um, report.max_error_um
    );
    assert!(report.rms_error_um <= 1.5 * NOISE_UM);
    assert!(
        worst_truth_rms <= NOISE_UM,
        "fitted vs truth rms {worst_truth_rms}"
    );
    // the report serialises (for --out)
    let json = serde_json::to_string(&report).unwrap();
    assert!(json.contains("rms_error_pct"));
}

// Reference: the PI data set's fit error (test above). The Bouc–Wen loops come from the
// other family, so a PI fit must be worse on them; a Bouc–Wen fit on them reaches the noise.
#[test]
fn pi_fit_to_bouc_wen_data_is_worse_than_to_pi_data() {
    let pi_loops = load_loops(data("p621_synthetic_loops.csv")).unwrap();
    let bw_loops = load_loops(data("p621_synthetic_bouc_wen.csv")).unwrap();
    let (_, on_pi) = fit_pi(&pi_loops, &PiFitOptions::default()).unwrap();
    let (_, on_bw) = fit_pi(&bw_loops, &PiFitOptions::default()).unwrap();
    let (bw_model, bw_on_bw) = fit_bouc_wen(&bw_loops, &BoucWenFitOptions::default()).unwrap();
    let (_, bw_on_pi) = fit_bouc_wen(&pi_loops, &BoucWenFitOptions::default()).unwrap();
    println!(
        "rms / max error (um): PI on PI {:.4} / {:.4}, PI on Bouc-Wen {:.4} / {:.4}, \
         Bouc-Wen on Bouc-Wen {:.4} / {:.4}, Bouc-Wen on PI {:.4} / {:.4}",
        on_pi.rms_error_um,
        on_pi.max_error_um,
        on_bw.rms_error_um,
        on_bw.max_error_um,
        bw_on_bw.rms_error_um,
        bw_on_bw.max_error_um,
        bw_on_pi.rms_error_um,
        bw_on_pi.max_error_um
    );
    for l in &on_bw.loops {
        println!(
            "PI fit on Bouc-Wen data, range {:>5}: rms {:.4} um ({:.3} %), max {:.4} um ({:.3} %)",
            l.range, l.rms_error_um, l.rms_error_pct, l.max_error_um, l.max_error_pct
        );
    }
    println!(
        "fitted Bouc-Wen: {}",
        serde_json::to_string(&bw_model).unwrap()
    );
    println!(
        "true   Bouc-Wen: {}",
        serde_json::to_string(&truth_bouc_wen()).unwrap()
    );
    assert!(on_bw.rms_error_um > 2.0 * on_pi.rms_error_um);
    assert!(
        bw_on_bw.rms_error_um <= 1.5 * NOISE_UM,
        "Bouc-Wen self-fit rms {}",
        bw_on_bw.rms_error_um
    );
}

/// Classical describing function of backlash (play) of half-width r and unit slope for
/// A > r: Slotine & Li, *Applied Nonlinear Control* (1991), §5.3 (backlash with b = r,
/// k = 1), also Gelb & Vander Velde (1968) ch. 2:
/// N(A) = (1/π)[π/2 + asin(1 − 2r/A) + 2(1 − 2r/A)√((r/A)(1 − r/A))] − j·(4r/(πA))(1 − r/A).
fn backlash_describing_function(r: f64, a: f64) -> (f64, f64) {
    let q = r / a;
    let re = (std::f64::consts::FRAC_PI_2
        + (1.0 - 2.0 * q).asin()
        + 2.0 * (1.0 - 2.0 * q) * (q * (1.0 - q)).sqrt())
        / std::f64::consts::PI;
    let im = -4.0 * q * (1.0 - q) / std::f64::consts::PI;
    (re, im)
}

// Reference: the closed-form backlash describing function above, to 1e-4.
#[test]
fn play_operator_equivalent_gain_matches_backlash_describing_function() {
    let mut play = pi(vec![1.0], vec![1.0], 0.0, 0.0);
    let amplitudes = [1.05, 1.5, 2.0, 3.0, 5.0, 20.0];
    let g = equivalent_gain(&mut play, &amplitudes, 3.0, Compensation::None).unwrap();
    for (k, &a) in amplitudes.iter().enumerate() {
        let (re, im) = backlash_describing_function(1.0, a);
        let gain = re.hypot(im);
        let lag = -im.atan2(re).to_degrees();
        println!(
            "A = {a}: gain {:.6} (closed form {gain:.6}), lag {:.4} deg ({lag:.4})",
            g.gain_um_per_v[k], g.phase_lag_deg[k]
        );
        assert!((g.gain_um_per_v[k] - gain).abs() < 1e-4, "A = {a}");
        assert!(
            (g.phase_lag_deg[k] - lag).abs() < 1e-4 * 180.0 / std::f64::consts::PI,
            "A = {a}"
        );
    }
}

// Reference: each malformed file names its problem and line.
#[test]
fn malformed_csv_gives_clear_errors() {
    let cases: [(&str, &str); 9] = [
        ("", "empty file"),
        ("\n\n", "empty file"),
        ("time,u,y\n0,0,0\n", "line 1: header must be"),
        ("t_s,u_v,y_um\n", "no data rows"),
        ("t_s,u_v,y_um\n0,0,0\n0.1\n", "line 3: expected 3 columns"),
        (
            "t_s,u_v,y_um\n0,0,0\n0.1,NaN,1\n",
            "line 3: column `u_v`: value `NaN` is not finite",
        ),
        (
            "t_s,u_v,y_um\n0,0,inf\n",
            "line 2: column `y_um`: value `inf` is not finite",
        ),
        (
            "t_s,u_v,y_um\n0,0,0\n0.2,1,1\n0.1,2,2\n",
            "line 4: time t_s = 0.1 is not greater than t_s = 0.2 on line 3",
        ),
        (
            "t_s,u_v,y_um,range\n0,0,0,a\n0,0,0,b\n1,1,1,a\n",
            "line 4: range `a` appears again",
        ),
    ];
    for (text, expected) in cases {
        match parse_loops(text, "loops.csv") {
            Err(Error::Data { path, reason }) => {
                assert_eq!(path, "loops.csv");
                assert!(
                    reason.contains(expected),
                    "{text:?}: got `{reason}`, expected `{expected}`"
                );
            }
            other => panic!("{text:?}: expected a data error, got {other:?}"),
        }
    }
    let e = parse_loops("t_s,u_v,y_um\n0,abc,0\n", "f")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("line 2") && e.contains("`abc` is not a number"),
        "{e}"
    );
    assert!(matches!(
        load_loops("/nonexistent/loops.csv"),
        Err(Error::Io { .. })
    ));
}

// Reference: the generating model's κ̄ = 3.15 (set by the example's bisection to the paper's
// 215 %) and identity: with the inverse of the fitted PI model in front of the true PI plant
// the chain would be linear (κ̄ = 1) if the fit were exact; the fit error leaves a little.
#[test]
fn equivalent_gain_kappa_with_and_without_compensation() {
    let loops = load_loops(data("p621_synthetic_loops.csv")).unwrap();
    let (fitted, _) = fit_pi(&loops, &PiFitOptions::default()).unwrap();
    let mut plant = truth_pi();
    let open = equivalent_gain(&mut plant, &AMPLITUDES_V, 5.0, Compensation::None).unwrap();
    let closed = equivalent_gain(
        &mut plant,
        &AMPLITUDES_V,
        5.0,
        Compensation::InversePi(&fitted),
    )
    .unwrap();
    println!(
        "PI plant, uncompensated: {}",
        serde_json::to_string(&open).unwrap()
    );
    println!(
        "PI plant, compensated:   {}",
        serde_json::to_string(&closed).unwrap()
    );
    println!(
        "PI plant: kappa_max uncompensated {:.4}, compensated {:.6}",
        open.kappa_max, closed.kappa_max
    );
    assert!((open.kappa_max - 3.15).abs() < 1e-3);
    assert!(
        closed.kappa_max < 1.03,
        "compensated kappa {}",
        closed.kappa_max
    );
    assert!(closed.phase_lag_deg.iter().all(|l| l.abs() < 1.0));

    let bw_loops = load_loops(data("p621_synthetic_bouc_wen.csv")).unwrap();
    let (pi_on_bw, _) = fit_pi(&bw_loops, &PiFitOptions::default()).unwrap();
    let mut bw_plant = truth_bouc_wen();
    let bw_open = equivalent_gain(&mut bw_plant, &AMPLITUDES_V, 5.0, Compensation::None).unwrap();
    let bw_closed = equivalent_gain(
        &mut bw_plant,
        &AMPLITUDES_V,
        5.0,
        Compensation::InversePi(&pi_on_bw),
    )
    .unwrap();
    println!(
        "Bouc-Wen plant: kappa_max uncompensated {:.4}, PI-compensated {:.4}, gains {:.4?}",
        bw_open.kappa_max, bw_closed.kappa_max, bw_closed.gain_um_per_v
    );
    // A PI model cannot follow the Bouc–Wen reversal slope (which depends on the
    // amplitude), so its inverse over-compensates small ranges: κ̄ is not pushed towards 1
    // here, and no bound on it is a property of the code. What is: the number itself.
    // Reference: the same chain computed independently here (`reference_gains`): the
    // Bouc–Wen truth by its closed-form n = 1 solution, the PI inverse by bisection on a
    // PI operator written from its definition, g_n from that operator's own first
    // harmonic at the smallest amplitude, each run to a periodic steady state (relative
    // change of N below 1e-13 per period). Tolerance: gains 1e-8 and κ̄ 2e-8 relative, lags
    // 1e-6°: the library integrates Bouc–Wen by RK4 (λh ≤ 0.02: local error ~(λh)⁵/120 ≈
    // 3e-11, a few hundred substeps per period) and stops at a 1e-10 change per period;
    // both use the same 4096 samples per period.
    let reference = |compensator: Option<&PiModel>| {
        reference_gains(
            truth_bouc_wen().parameters(),
            compensator,
            &AMPLITUDES_V,
            5.0,
        )
    };
    for (got, (gains, lags)) in [
        (&bw_open, reference(None)),
        (&bw_closed, reference(Some(&pi_on_bw))),
    ] {
        for i in 0..AMPLITUDES_V.len() {
            assert!(
                (got.gain_um_per_v[i] / gains[i] - 1.0).abs() < 1e-8,
                "A = {}: gain {} vs {}",
                AMPLITUDES_V[i],
                got.gain_um_per_v[i],
                gains[i]
            );
            assert!((got.phase_lag_deg[i] - lags[i]).abs() < 1e-6);
        }
        let kappa = gains.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
            / gains.iter().cloned().fold(f64::INFINITY, f64::min);
        let worst = got
            .gain_um_per_v
            .iter()
            .zip(&gains)
            .map(|(a, b)| (a / b - 1.0).abs())
            .fold(0.0f64, f64::max);
        println!(
            "independent reference: κ̄ {kappa:.6} (library {:.6}), largest gain deviation {worst:.1e}",
            got.kappa_max
        );
        assert!((got.kappa_max / kappa - 1.0).abs() < 2e-8);
    }
}

/// A Prandtl–Ishlinskii operator written out from its definition,
/// `y = y_off + w0·v + Σ wᵢ Fᵢ[v]`, `v = u − u_off`, `Fᵢ = max(v − rᵢ, min(v + rᵢ, Fᵢ⁻))`
/// (Krasnosel'skii & Pokrovskii's play), plays demagnetised at 0 — a second implementation
/// next to `PiModel` (also used by `cli.rs`).
pub(crate) struct PlainPi {
    r: Vec<f64>,
    w: Vec<f64>,
    w0: f64,
    u_off: f64,
    y_off: f64,
    plays: Vec<f64>,
}

impl PlainPi {
    pub(crate) fn new(p: &PiParameters) -> Self {
        Self {
            r: p.thresholds.clone(),
            w: p.weights.clone(),
            w0: p.linear_weight,
            u_off: p.input_offset,
            y_off: p.output_offset,
            plays: vec![0.0; p.thresholds.len()],
        }
    }

    /// Output for the next input `u`, without moving the plays.
    fn peek(&self, u: f64) -> f64 {
        let v = u - self.u_off;
        let mut y = self.y_off + self.w0 * v;
        for ((r, w), f) in self.r.iter().zip(&self.w).zip(&self.plays) {
            y += w * (v - r).max((v + r).min(*f));
        }
        y
    }

    pub(crate) fn step(&mut self, u: f64) -> f64 {
        let y = self.peek(u);
        let v = u - self.u_off;
        for (r, f) in self.r.iter().zip(self.plays.iter_mut()) {
            *f = (v - r).max((v + r).min(*f));
        }
        y
    }

    /// The inverse operator's next output: the input `u` that makes this operator's output
    /// `y` (bisection: the output is strictly increasing in `u` for an invertible model,
    /// every loading slope `w0 + … + wᵢ` > 0), then the plays move to it.
    fn invert_step(&mut self, y: f64) -> f64 {
        let (mut lo, mut hi) = (-1e4, 1e4);
        assert!(self.peek(lo) < y && self.peek(hi) > y, "bracket");
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if mid <= lo || mid >= hi {
                break;
            }
            if self.peek(mid) < y {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let u = 0.5 * (lo + hi);
        self.step(u);
        u
    }
}

/// The Bouc–Wen operator `y = y_off + a(u − u_off) − z`,
/// `dz = A du − β|du| z − γ du |z|` (n = 1) by its closed-form solution: on a monotone
/// increment `dz/du` is affine in `z` on each side of `z = 0`, so `z` relaxes
/// exponentially towards `sA/c` (`s` the direction, `c = β ± γ`), joined where `z`
/// crosses 0 — no time stepping.
struct PlainBoucWen {
    a: f64,
    big_a: f64,
    beta: f64,
    gamma: f64,
    u_off: f64,
    y_off: f64,
    z: f64,
    u_prev: f64,
}

impl PlainBoucWen {
    fn new(p: &resetshape::hysteresis::bouc_wen::BoucWenParameters) -> Self {
        assert_eq!(p.exponent, 1.0, "the closed form is for n = 1");
        Self {
            a: p.linear_gain,
            big_a: p.hysteretic_gain,
            beta: p.beta,
            gamma: p.gamma,
            u_off: p.input_offset,
            y_off: p.output_offset,
            z: 0.0,
            u_prev: p.input_offset,
        }
    }

    fn step(&mut self, u: f64) -> f64 {
        let du = u - self.u_prev;
        if du != 0.0 {
            let s = du.signum();
            let mut x = du.abs();
            let mut z = self.z;
            loop {
                let positive = if z != 0.0 { z > 0.0 } else { s > 0.0 };
                let c = if positive {
                    self.beta + s * self.gamma
                } else {
                    self.beta - s * self.gamma
                };
                let zs = s * self.big_a / c;
                let z_end = zs + (z - zs) * (-c * x).exp();
                if (positive && z_end >= 0.0) || (!positive && z_end <= 0.0) {
                    z = z_end;
                    break;
                }
                x -= ((z - zs) / (-zs)).ln() / c;
                z = 0.0;
            }
            self.z = z;
            self.u_prev = u;
        }
        self.y_off + self.a * (u - self.u_off) - self.z
    }
}

/// First-harmonic gains (µm/V) and phase lags (°) of `u → [ĝ → PI⁻¹] → Bouc–Wen → y` for
/// `u = offset + A sin θ`, each `A` of `amplitudes`, with the inverse of `compensator` fed
/// `y_off + g_n (u − u_off)` (g_n: the compensator's own gain at the smallest amplitude),
/// as `Compensation::InversePi` documents; 4096 samples per period, rectangle rule.
fn reference_gains(
    stage: &resetshape::hysteresis::bouc_wen::BoucWenParameters,
    compensator: Option<&PiModel>,
    amplitudes: &[f64],
    offset: f64,
) -> (Vec<f64>, Vec<f64>) {
    const M: usize = 4096;
    let theta = |k: usize| 2.0 * std::f64::consts::PI * k as f64 / M as f64;
    let dft = |y: &[f64], a: f64| {
        let (mut s, mut c) = (0.0, 0.0);
        for (k, yk) in y.iter().enumerate() {
            s += yk * theta(k).sin();
            c += yk * theta(k).cos();
        }
        num_complex::Complex64::new(s, c) * (2.0 / M as f64) / a
    };
    let input = |a: f64| {
        (0..M)
            .map(|k| offset + a * theta(k).sin())
            .collect::<Vec<_>>()
    };
    let a_min = amplitudes.iter().cloned().fold(f64::INFINITY, f64::min);
    // The PI operators settle after one period (the plays only remember extrema).
    let g_n = compensator.map(|p| {
        let mut pi = PlainPi::new(p.parameters());
        let u = input(a_min);
        u.iter().for_each(|&x| {
            pi.step(x);
        });
        let y: Vec<f64> = u.iter().map(|&x| pi.step(x)).collect();
        dft(&y, a_min).norm()
    });
    let mut gains = Vec::new();
    let mut lags = Vec::new();
    for &a in amplitudes {
        let u = input(a);
        // The command of the stage over one periodic period.
        let v: Vec<f64> = match (compensator, g_n) {
            (Some(p), Some(g_n)) => {
                let par = p.parameters();
                let mut inv = PlainPi::new(par);
                let target = |x: f64| par.output_offset + g_n * (x - par.input_offset);
                let mut periods: Vec<Vec<f64>> = Vec::new();
                for _ in 0..3 {
                    periods.push(u.iter().map(|&x| inv.invert_step(target(x))).collect());
                }
                for (x, y) in periods[1].iter().zip(&periods[2]) {
                    assert!(
                        (x - y).abs() <= 1e-12 * (1.0 + x.abs()),
                        "PI⁻¹ not periodic"
                    );
                }
                // The first period runs from the demagnetised state, as in the library.
                let mut first = periods[0].clone();
                first.extend_from_slice(&periods[1]);
                first
            }
            _ => u.iter().chain(&u).copied().collect(),
        };
        let (first, periodic) = v.split_at(M);
        let mut bw = PlainBoucWen::new(stage);
        first.iter().for_each(|&x| {
            bw.step(x);
        });
        let mut previous = num_complex::Complex64::new(f64::NAN, f64::NAN);
        let mut n = previous;
        for _ in 0..5000 {
            let y: Vec<f64> = periodic.iter().map(|&x| bw.step(x)).collect();
            n = dft(&y, a);
            if (n - previous).norm() <= 1e-13 * n.norm() {
                break;
            }
            previous = n;
        }
        assert!((n - previous).norm() <= 1e-13 * n.norm(), "no steady state");
        gains.push(n.norm());
        lags.push(-n.arg().to_degrees());
    }
    (gains, lags)
}

#[test]
fn a_slow_bouc_wen_loop_reaches_its_steady_state_gain() {
    // At 0.01 V the Bouc–Wen state of the synthetic data's true operator relaxes by a factor
    // of about 0.99 per period, so consecutive periods do not agree within the 200 periods
    // `equivalent_gain` waits for; it then extrapolates (Aitken's Δ²). Reference: the same
    // sampled operator run for 2500 periods (0.99^2500 ≈ 1e-11 of the initial transient)
    // and its first harmonic computed here by the same rectangle rule (4096 samples).
    let mut m = truth_bouc_wen();
    let a = 0.01;
    let g = equivalent_gain(&mut m, &[a], 0.0, Compensation::None).unwrap();
    let n = 4096;
    m.reset();
    let mut last = 0.0;
    for _ in 0..2500 {
        let (mut s1, mut c1) = (0.0, 0.0);
        for k in 0..n {
            let th = 2.0 * std::f64::consts::PI * k as f64 / n as f64;
            let (s, c) = th.sin_cos();
            let y = m.step(a * s);
            s1 += y * s;
            c1 += y * c;
        }
        last = (s1 * s1 + c1 * c1).sqrt() * 2.0 / n as f64 / a;
    }
    let got = g.gain_um_per_v[0];
    println!("Aitken {got:.12} vs 2500 periods {last:.12}");
    assert!((got - last).abs() <= 1e-9 * last, "{got} vs {last}");
}
