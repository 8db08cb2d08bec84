//! Stability summary of designed loops (src/stability/summary.rs) against independent
//! references: closed-loop poles and the state-space LMI for the verdicts, sampled-data
//! simulation for a certified design, the rational model for its sampled FRF, and the
//! exact hybrid simulation for σ₂.

use std::path::Path;
use std::time::Instant;

use num_complex::Complex64;
use resetshape::block::{Block, Chain};
use resetshape::config::{CglpRequest, Config, Problem};
use resetshape::frf::Frf;
use resetshape::margins::FrequencyGrid;
use resetshape::pseudo_sensitivity::HarmonicSettings;
use resetshape::simulation::{
    harmonics, simulate_exact, simulate_sampled, ExactOptions, Outcome, Reference, ResetLoop,
    SampledOptions, SteadyStateHarmonics,
};
use resetshape::stability::{nonlinearity, stability_summary};

/// SPEC Table 2: the paper's CgLp gain.
const KP_CGLP: f64 = 0.1645;
/// SPEC Table 2: the robust linear KP*.
const KP_LINEAR: f64 = 0.13027;
const KAPPA_MAX: f64 = 1.6165;

fn p621() -> Problem {
    Config::p621().problem(Path::new(".")).unwrap()
}

/// The paper's CgLp controller chain [FORE, lead, C_PI, C_N] (SPEC §5–7).
fn cglp_controller(p: &Problem) -> Chain {
    let Some(CglpRequest::Fixed { cglp, .. }) = &p.cglp else {
        panic!("p621 holds a fixed CgLp")
    };
    cglp.chain().unwrap().then(&p.linear)
}

fn kappas(n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| 1.0 + (KAPPA_MAX - 1.0) * i as f64 / (n - 1) as f64)
        .collect()
}

fn grid() -> FrequencyGrid {
    FrequencyGrid::log_hz(1.0, 1e5, 2000).unwrap()
}

/// The paper's plant sampled to a measured FRF (1 Hz … 100 kHz, 5000 log points): no
/// model is left for the analysis.
fn frf_problem(p: &Problem) -> Problem {
    let f: Vec<f64> = (0..5000)
        .map(|i| 10f64.powf(5.0 * i as f64 / 4999.0))
        .collect();
    let v: Vec<Complex64> = f
        .iter()
        .map(|&f| p.plant.response(2.0 * std::f64::consts::PI * f))
        .collect();
    let mut q = p.clone();
    q.plant = Chain::new(vec![Block::Measured(
        Frf::new("p621-sampled", &f, &v).unwrap(),
    )]);
    q
}

/// Deterministic pseudo-random numbers in [0, 1) (64-bit LCG, Knuth's MMIX constants).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64) / ((1u64 << 53) as f64)
    }
}

#[test]
fn paper_cglp_all_verdicts_over_kappa() {
    // References: (i) base-linear verdicts against SPEC §6 (PM 69°/60° at κ = 1/κ̄ ⇒ a
    // stable loop at every κ; the poles are the test's own computation, so we also require
    // the lightly damped notch-cancelled mode −ξm·ωm ± jωm√(1−ξm²), ωm = 2π·747 Hz, to be the
    // worst pole: it is independent of κ); (ii) the frequency-domain H_β (θ_N) verdict must
    // agree with the state-space LMI where both are computed (KYP lemma, one reset state);
    // (iii) fc(1) ≈ 269 Hz (SPEC Table 2, 269.2 Hz checked).
    let p = p621();
    let c = cglp_controller(&p);
    let ks = kappas(21);
    let t = Instant::now();
    let s = stability_summary(&p, &c, KP_CGLP, &ks, &grid()).unwrap();
    let dt = t.elapsed().as_secs_f64();
    println!("summary over 21 κ, 2000 frequencies: {dt:.3} s");
    println!(
        "{}",
        serde_json::to_string(&serde_json::json!({
            "base_linear_stable": s.base_linear_stable,
            "h_beta_feasible": s.h_beta_feasible,
            "theta_n_certified": s.theta_n_certified,
            "sigma2_max_pct": s.sigma2_max_pct,
            "sigma2_max_f_hz": s.sigma2_max_f_hz,
            "reset_shift_max_deg": s.reset_shift_max_deg,
            "spread": s.per_kappa.iter().map(|k| k.theta_n_spread_deg).collect::<Vec<_>>(),
        }))
        .unwrap()
    );
    assert_eq!(s.per_kappa.len(), 21);
    assert!(s.base_linear_stable);
    let wm = 2.0 * std::f64::consts::PI * 747.0;
    let wp = s.worst_pole.unwrap();
    assert!((wp.re_rad_s + 0.0089 * wm).abs() < 1e-3 * wm, "{wp:?}");
    assert!((wp.im_rad_s - wm * (1.0f64 - 0.0089 * 0.0089).sqrt()).abs() < 1e-3 * wm);
    assert_eq!(s.h_beta_kappas, vec![1.0, ks[10], KAPPA_MAX]);
    assert!(s.h_beta_feasible.is_some() && s.theta_n_certified.is_some());
    for k in &s.per_kappa {
        assert!(k.theta_n_certified.is_some() && k.base_linear_method == "poles");
        if let Some(h) = k.h_beta_feasible {
            assert_eq!(Some(h), k.theta_n_certified, "κ = {}", k.kappa);
        }
    }
    assert!((s.fc1_hz.unwrap() - 269.0).abs() < 1.0, "{:?}", s.fc1_hz);
    let s2 = s.sigma2_max_pct.unwrap();
    assert!(s2 > 0.0 && s2 < 100.0 && s.sigma2_max_f_hz.unwrap() < 269.0);
    assert!(s.reset_shift_max_deg.unwrap() >= 0.0);
    // The design report's budget is 2 s in all; measured ≈ 0.45 s alone. Loose bound here
    // because the tests of this file run in parallel on a loaded 2-core machine.
    assert!(dt < 5.0, "{dt} s");
}

#[test]
fn linear_controller_has_no_reset_verdicts() {
    // Reference: SPEC §3 robust linear design (PM 70°/60°) ⇒ stable; no reset element ⇒
    // H_β, θ_N, σ₂ do not apply.
    let p = p621();
    let s = stability_summary(&p, &p.linear, KP_LINEAR, &kappas(11), &grid()).unwrap();
    assert!(s.base_linear_stable);
    assert_eq!(s.h_beta_feasible, None);
    assert_eq!(s.theta_n_certified, None);
    assert_eq!(s.sigma2_max_pct, None);
    assert!((s.fc1_hz.unwrap() - 220.0).abs() < 1.0);
}

#[test]
fn frf_only_plant_gets_frequency_domain_verdicts() {
    // Reference: the same loop with the rational plant model (poles, LMI, θ_N on exact
    // responses). From the FRF alone: Nyquist for base-linear stability, θ_N for the reset
    // certificate, no LMI. θ_N spreads must agree with the model's to interpolation accuracy.
    let p = p621();
    let c = cglp_controller(&p);
    let q = frf_problem(&p);
    assert!(
        q.plant.realize().is_err(),
        "an FRF has no state-space model"
    );
    let ks = kappas(9);
    let model = stability_summary(&p, &c, KP_CGLP, &ks, &grid()).unwrap();
    let frf = stability_summary(&q, &c, KP_CGLP, &ks, &grid()).unwrap();
    assert_eq!(frf.h_beta_feasible, None);
    assert!(frf.worst_pole.is_none());
    assert_eq!(frf.theta_n_certified, model.theta_n_certified);
    assert_eq!(frf.base_linear_stable, model.base_linear_stable);
    for (a, b) in model.per_kappa.iter().zip(&frf.per_kappa) {
        assert_eq!(b.base_linear_method, "nyquist");
        assert_eq!(a.theta_n_certified, b.theta_n_certified);
        let d = (a.theta_n_spread_deg.unwrap() - b.theta_n_spread_deg.unwrap()).abs();
        assert!(d < 0.05, "κ {}: spread differs by {d}°", a.kappa);
    }
    assert!((frf.sigma2_max_pct.unwrap() - model.sigma2_max_pct.unwrap()).abs() < 0.05);
    // A destabilised gain (×10): Nyquist on the FRF must agree with the model's poles.
    let bad_m = stability_summary(&p, &c, 10.0 * KP_CGLP, &[1.0], &grid()).unwrap();
    let bad_f = stability_summary(&q, &c, 10.0 * KP_CGLP, &[1.0], &grid()).unwrap();
    assert!(!bad_m.base_linear_stable, "×10 gain should destabilise");
    assert_eq!(bad_f.base_linear_stable, bad_m.base_linear_stable);
    assert_eq!(bad_f.theta_n_certified, Some(false));
}

#[test]
fn certified_design_stays_bounded_with_random_steps() {
    // Reference: sampled-data time-domain simulation (50 kHz, Tustin, the E712 deployment of
    // SPEC §7), 10 s of pseudo-random steps (new level in [−1, 1] µm every 5 ms, 20 µs
    // ramps), at κ = 1 and κ̄. A loop certified by H_β and θ_N must complete without
    // divergence and keep |y| within a few times the reference (the step overshoot is
    // ~10–13 %, SPEC §7).
    let p = p621();
    let c = cglp_controller(&p);
    let s = stability_summary(&p, &c, KP_CGLP, &[1.0, KAPPA_MAX], &grid()).unwrap();
    assert_eq!(s.h_beta_feasible, Some(true));
    assert_eq!(s.theta_n_certified, Some(true));
    let mut rng = Lcg(2024);
    let (mut t_s, mut r) = (vec![0.0], vec![0.0]);
    let mut level = 0.0;
    let mut t = 0.0;
    while t < 10.0 {
        t += 5e-3;
        t_s.push(t);
        r.push(level);
        level = 2.0 * rng.next() - 1.0;
        t_s.push(t + 2e-5);
        r.push(level);
    }
    let reference = Reference::Table { t_s, r };
    let base = ResetLoop::from_chains(KP_CGLP, &c, &p.plant).unwrap();
    for kappa in [1.0, KAPPA_MAX] {
        let tt = Instant::now();
        let traj = simulate_sampled(
            &base.with_plant_gain(kappa),
            &reference,
            &SampledOptions::new(50e3, 10.0),
            None,
        )
        .unwrap();
        let ymax = traj.y.iter().fold(0.0f64, |m, y| m.max(y.abs()));
        let emax = traj.e.iter().fold(0.0f64, |m, e| m.max(e.abs()));
        println!(
            "κ {kappa}: {:?}, {} samples, {} resets, max|y| {ymax:.3}, max|e| {emax:.3} ({:.2} s)",
            traj.outcome,
            traj.t_s.len(),
            traj.reset_times_s.len(),
            tt.elapsed().as_secs_f64()
        );
        assert_eq!(traj.outcome, Outcome::Completed);
        assert!(traj.t_s.len() >= 500_000);
        assert!(ymax < 3.0 && emax < 5.0, "max|y| {ymax}, max|e| {emax}");
    }
}

/// From an exact simulation with a unit sine reference at `f_hz`:
/// `100·sqrt(Σ_n |E_n − δ_{n1} 𝒮1|²)/|𝒮1|` (how far the steady-state error, harmonics
/// 1…9, is from the first-harmonic prediction), and the largest shift (degrees) of the
/// simulated reset instants of the last `periods` periods from the zero crossings of the
/// first harmonic of the simulated reset input `v`.
fn departure_pct(p: &Problem, c: &Chain, f_hz: f64) -> (f64, f64) {
    let system = ResetLoop::from_chains(KP_CGLP, c, &p.plant).unwrap();
    let periods = 4;
    let t_end = 0.06 + periods as f64 / f_hz;
    let dt = 1.0 / (f_hz * 4000.0);
    let traj = simulate_exact(
        &system,
        &Reference::Sine {
            amplitude: 1.0,
            f_hz,
        },
        &ExactOptions::new(t_end, dt),
    )
    .unwrap();
    let h = SteadyStateHarmonics::of(&traj, f_hz, 9, periods).unwrap();
    let l1 = c.then(&p.plant).response(2.0 * std::f64::consts::PI * f_hz) * KP_CGLP;
    let s1 = 1.0 / (1.0 + l1);
    let mut acc = (h.e[0].phasor() - s1).norm_sqr();
    for e in &h.e[1..] {
        acc += e.amplitude * e.amplitude;
    }
    let v1 = harmonics(&traj.t_s, &traj.v, f_hz, 1, periods).unwrap()[0];
    let t0 = t_end - periods as f64 / f_hz;
    let w = 2.0 * std::f64::consts::PI * f_hz;
    let shift = traj
        .reset_times_s
        .iter()
        .filter(|&&t| t > t0)
        .map(|&t| {
            // v1 ∝ sin(ωt + ∠V1) is zero at ωt + ∠V1 = kπ
            let x = w * t + v1.arg();
            (x - (x / std::f64::consts::PI).round() * std::f64::consts::PI).abs()
        })
        .fold(0.0f64, f64::max);
    (100.0 * acc.sqrt() / s1.norm(), shift.to_degrees())
}

#[test]
fn sigma2_predicts_departure_from_first_harmonic() {
    // Reference: exact event-located hybrid simulation (simulate_exact) with a sine
    // reference; harmonics of the steady-state error (SteadyStateHarmonics). Where σ₂ is
    // small (10 Hz) the error is the first-harmonic prediction 𝒮1·r to within a fraction
    // of a percent; where σ₂ is large (its maximum near 200 Hz) it departs by several %.
    let p = p621();
    let c = cglp_controller(&p);
    let chain = c.then(&p.plant);
    let fs = [10.0, 200.0];
    let g = FrequencyGrid {
        omega: fs.iter().map(|f| 2.0 * std::f64::consts::PI * f).collect(),
    };
    // σ₂ over harmonics 3…9, as analysed in the simulation (at 10 Hz the harmonics grow
    // with n up to the bandwidth, so the truncation must be the same on both sides).
    let pts = nonlinearity(&chain, KP_CGLP, &g, &HarmonicSettings::new(9, 256).unwrap()).unwrap();
    let mut departures = Vec::new();
    for (q, &f) in pts.iter().zip(&fs) {
        let (d, sim_shift) = departure_pct(&p, &c, f);
        println!(
            "{:.1} Hz: σ₂ {:.3} %, simulated departure {d:.3} %, reset shift predicted {:?}°, \
             simulated {sim_shift:.3}°",
            q.f_hz, q.sigma2_pct, q.reset_shift_deg
        );
        // The reset-timing metric against the simulated reset instants: close where the
        // nonlinearity is large (200 Hz: 5.14° predicted with 9 harmonics, 5.75° simulated);
        // where it is small both are a fraction of a degree (10 Hz: 0.11° vs 0.025° — the
        // metric is an upper-side indicator there, not a precise prediction).
        let ps = q.reset_shift_deg.unwrap();
        if q.sigma2_pct > 4.0 {
            assert!(
                (ps - sim_shift).abs() < 0.25 * sim_shift,
                "{f} Hz: {ps} vs {sim_shift}"
            );
        } else {
            assert!(ps < 0.5 && sim_shift < 0.5, "{f} Hz: {ps} vs {sim_shift}");
        }
        // σ₂ is the HOSIDF estimate of exactly this departure (higher harmonics only; the
        // first-harmonic error adds to the simulated one): within 15 % + 0.02 points
        // (measured: 0.0942 vs 0.094 % at 10 Hz, 8.03 vs 8.83 % at 200 Hz).
        assert!(
            (d - q.sigma2_pct).abs() < 0.15 * q.sigma2_pct + 0.02,
            "{f} Hz: σ₂ {} vs {d}",
            q.sigma2_pct
        );
        departures.push(d);
    }
    assert!(departures[0] < 0.5, "small-σ₂ departure {}", departures[0]);
    assert!(departures[1] > 4.0, "large-σ₂ departure {}", departures[1]);
    assert!(pts[0].sigma2_pct < 0.5 && pts[1].sigma2_pct > 4.0);
}
