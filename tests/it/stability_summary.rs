//! Stability summary of designed loops (src/stability/summary.rs) against independent
//! references: closed-loop poles and the state-space LMI for the verdicts, sampled-data
//! simulation for a certified design, the rational model for its sampled FRF, and the
//! exact hybrid simulation for σ₂.

use std::path::Path;
use std::time::Instant;

use num_complex::Complex64;
use resetshape::closed_loop::block::{Block, Chain};
use resetshape::closed_loop::pseudo_sensitivity::HarmonicSettings;
use resetshape::closed_loop::reset_loop::ResetLoop;
use resetshape::lti::frequency::FrequencyGrid;
use resetshape::lti::frf::Frf;
use resetshape::simulation::{
    harmonics, simulate_exact, simulate_sampled, ExactOptions, Outcome, Reference, SampledOptions,
    SteadyStateHarmonics,
};
use resetshape::stability::summary::BaseLinearMethod;
use resetshape::stability::{nonlinearity, stability_summary};
use resetshape_app::config::{CglpRequest, Config, Problem};

/// The paper's Table 2: the CgLp gain (tests/reference/README.md).
const KP_CGLP: f64 = 0.1645;
/// docs/method.md §3: the robust linear KP* (Table 2: 0.1303).
const KP_LINEAR: f64 = 0.13027;
const KAPPA_MAX: f64 = 1.6165;

fn p621() -> Problem {
    Config::p621().problem(Path::new(".")).unwrap()
}

/// The paper's CgLp controller chain [FORE, lead, C_PI, C_N] (docs/method.md §5–7).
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
    // References: (i) base-linear verdicts against docs/method.md §6 (PM 69°/60° at κ = 1/κ̄ ⇒ a
    // stable loop at every κ; the poles are the test's own computation, so we also require
    // the lightly damped notch-cancelled mode −ξm·ωm ± jωm√(1−ξm²), ωm = 2π·747 Hz, to be the
    // worst pole: it is independent of κ); (ii) the frequency-domain H_β (θ_N) verdict must
    // agree with the state-space LMI where both are computed (KYP lemma, one reset state);
    // (iii) fc(1) ≈ 269 Hz (Table 2; docs/method.md §6).
    let p = p621();
    let c = cglp_controller(&p);
    let ks = kappas(21);
    let t = Instant::now();
    let s = stability_summary(&p.plant, &c, KP_CGLP, &ks, &grid()).unwrap();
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
    // The mode is the same at every κ, so which κ holds the "worst" copy is rounding noise
    // (1e-10 relative between κ values); the tie rule (POLE_TIE_REL) reports the least κ.
    assert_eq!(wp.kappa, 1.0, "{wp:?}");
    assert_eq!(s.h_beta_kappas, vec![1.0, ks[10], KAPPA_MAX]);
    // The paper's CgLp is certified by both forms of the H_β condition: the LMI's solution
    // is a certificate checked apart from the solver (its matrices' eigenvalues, in
    // stability::h_beta), and θ_N agrees with it where both run (KYP lemma, checked below).
    assert_eq!(s.h_beta_feasible, Some(true));
    assert_eq!(s.theta_n_certified, Some(true));
    for k in &s.per_kappa {
        assert_eq!(k.theta_n_certified, Some(true), "κ = {}", k.kappa);
        assert_eq!(k.base_linear_method, BaseLinearMethod::Poles);
        if let Some(h) = k.h_beta_feasible {
            assert_eq!(Some(h), k.theta_n_certified, "κ = {}", k.kappa);
        }
    }
    assert!((s.fc1_hz.unwrap() - 269.0).abs() < 1.0, "{:?}", s.fc1_hz);
    // (iv) fc(1), σ₂ and the reset-instant shift against `closed_form_nonlinearity`: the
    // same quantities from the FORE closed forms (paper eq. 16, 17) and eq. (17b) written
    // out here, on the summary's grid below fc(1) at κ = 1, 21 harmonics. Tolerances:
    // fc(1) 1e-8 relative (two root finders on the same |𝓛1| = 1); σ₂ 1e-8 relative and
    // the same grid frequency for its maximum (Thm 3.1 and the closed forms agree to 1e-10,
    // see hosidf.rs); the shift 1e-6° (crossings found by Newton here, by sampling and
    // bisection in the library).
    let r = closed_form_nonlinearity(KP_CGLP);
    println!(
        "closed forms: fc(1) {:.6} Hz, σ₂ max {:.6} % at {:.3} Hz, reset shift max {:.6}°",
        r.fc1_hz, r.sigma2_max_pct, r.sigma2_max_f_hz, r.reset_shift_max_deg
    );
    assert!((s.fc1_hz.unwrap() / r.fc1_hz - 1.0).abs() < 1e-8);
    assert!((s.sigma2_max_pct.unwrap() / r.sigma2_max_pct - 1.0).abs() < 1e-8);
    assert_eq!(s.sigma2_max_f_hz.unwrap(), r.sigma2_max_f_hz);
    assert!((s.reset_shift_max_deg.unwrap() - r.reset_shift_max_deg).abs() < 1e-6);
    // Run time is not asserted here (the tests share two cores); the design report's 2 s
    // budget, of which this summary is a part, is measured by `benches/design.rs`.
}

/// fc(1), max σ₂ and max reset-instant shift of the paper's CgLp loop at κ = 1 with gain
/// `kp`, computed here from closed forms only: 𝓛1 = kp·R1·C_L·L̂ and, for odd n ≥ 3,
/// 𝒮n = −S_bl(jnω)·kp·Rn·C_L(jnω)·L̂(jnω)·𝒮1ⁿ/|𝒮1|ⁿ⁻¹ (paper eq. 17b; the FORE is
/// first, so the reset input is the error), S_bl = 1/(1 + kp·C_L·L̂/(s/ωr + 1)), with
/// R1, Rn the FORE's eq. (16), (17), C_L = (s/(α ωr) + 1)/(s/ωf + 1), α = sqrt(1 + θ∞²),
/// and L̂ = Ke·Km/(1 + s/ωe)·(1 + ωi/s)(1 + ωi'/s)/((s/ωm)² + 2ξN s/ωm + 1) (the notch
/// cancels the resonance exactly). σ₂ = 100·sqrt(Σ|𝒮n|²)/|𝒮1| (n = 3 … 21); the shift is
/// the distance from each zero crossing −∠𝒮1 + kπ of the first harmonic to the crossing of
/// Σ|𝒮n| sin(nθ + ∠𝒮n) that Newton's method reaches from it. Frequencies: the grid
/// points of `grid()` below fc(1), fc(1) by bisection on ln|𝓛1|.
struct ClosedFormNonlinearity {
    fc1_hz: f64,
    sigma2_max_pct: f64,
    sigma2_max_f_hz: f64,
    reset_shift_max_deg: f64,
}

fn closed_form_nonlinearity(kp: f64) -> ClosedFormNonlinearity {
    use resetshape::reset::hosidf::{fore_hosidf_closed_form, fore_sidf_closed_form};
    use std::f64::consts::{PI, TAU};
    let (wr, wf, gamma) = (TAU * 324.0, TAU * 4206.0, 0.3);
    let theta_inf = 4.0 * (1.0 - gamma) / (PI * (1.0 + gamma));
    let alpha = (1.0 + theta_inf * theta_inf).sqrt();
    let (we, wm, wi, wi2) = (TAU * 935.0, TAU * 747.0, TAU * 300.0, TAU * 40.0);
    let lead = |w: f64| {
        let s = Complex64::new(0.0, w);
        (s / (alpha * wr) + 1.0) / (s / wf + 1.0)
    };
    let shape = |w: f64| {
        let s = Complex64::new(0.0, w);
        10.0 * 0.4986 / (1.0 + s / we) * (1.0 + wi / s) * (1.0 + wi2 / s)
            / ((s / wm).powi(2) + 2.0 * s / wm + 1.0)
    };
    let l1 = |w: f64| kp * fore_sidf_closed_form(w, wr, gamma) * lead(w) * shape(w);
    let (mut lo, mut hi) = (TAU * 100.0, TAU * 1000.0);
    assert!(l1(lo).norm() > 1.0 && l1(hi).norm() < 1.0);
    for _ in 0..200 {
        let mid = (lo * hi).sqrt();
        if l1(mid).norm() > 1.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let fc1_hz = (lo * hi).sqrt() / TAU;
    let mut out = ClosedFormNonlinearity {
        fc1_hz,
        sigma2_max_pct: f64::NEG_INFINITY,
        sigma2_max_f_hz: f64::NAN,
        reset_shift_max_deg: 0.0,
    };
    for &w in grid().omega().iter().filter(|&&w| w / TAU < fc1_hz) {
        let s1 = 1.0 / (1.0 + l1(w));
        let mut s_odd = vec![s1];
        for n in (3..=21).step_by(2) {
            let wn = n as f64 * w;
            let rest = kp * lead(wn) * shape(wn);
            let s_bl = 1.0 / (1.0 + rest / Complex64::new(1.0, wn / wr));
            let ln = fore_hosidf_closed_form(w, wr, gamma, n) * rest;
            s_odd.push(-s_bl * ln * s1.powi(n as i32) / s1.norm().powi(n as i32 - 1));
        }
        let hi: f64 = s_odd[1..].iter().map(|x| x.norm_sqr()).sum();
        let sigma2 = 100.0 * hi.sqrt() / s1.norm();
        if sigma2 > out.sigma2_max_pct {
            out.sigma2_max_pct = sigma2;
            out.sigma2_max_f_hz = w / TAU;
        }
        // v(θ) = Im Σ 𝒮n e^{jnθ} and its derivative.
        let v = |t: f64| -> (f64, f64) {
            s_odd.iter().enumerate().fold((0.0, 0.0), |(a, b), (i, c)| {
                let n = (2 * i + 1) as f64;
                let z = c * Complex64::from_polar(1.0, n * t);
                (a + z.im, b + n * z.re)
            })
        };
        for k in 0..2 {
            let t1 = -s1.arg() + k as f64 * PI;
            let mut t = t1;
            for _ in 0..50 {
                let (f, df) = v(t);
                t -= f / df;
            }
            assert!(
                v(t).0.abs() < 1e-12,
                "{} Hz: Newton did not converge",
                w / TAU
            );
            out.reset_shift_max_deg = out.reset_shift_max_deg.max((t - t1).abs().to_degrees());
        }
    }
    out
}

#[test]
fn linear_controller_has_no_reset_verdicts() {
    // Reference: docs/method.md §3 robust linear design (PM 70°/60°) ⇒ stable; no reset element ⇒
    // H_β, θ_N, σ₂ do not apply.
    let p = p621();
    let s = stability_summary(&p.plant, &p.linear, KP_LINEAR, &kappas(11), &grid()).unwrap();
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
    let model = stability_summary(&p.plant, &c, KP_CGLP, &ks, &grid()).unwrap();
    let frf = stability_summary(&q.plant, &c, KP_CGLP, &ks, &grid()).unwrap();
    assert_eq!(frf.h_beta_feasible, None);
    assert!(frf.worst_pole.is_none());
    assert_eq!(frf.theta_n_certified, model.theta_n_certified);
    assert_eq!(frf.base_linear_stable, model.base_linear_stable);
    for (a, b) in model.per_kappa.iter().zip(&frf.per_kappa) {
        assert_eq!(b.base_linear_method, BaseLinearMethod::Nyquist);
        assert_eq!(a.theta_n_certified, b.theta_n_certified);
        let d = (a.theta_n_spread_deg.unwrap() - b.theta_n_spread_deg.unwrap()).abs();
        assert!(d < 0.05, "κ {}: spread differs by {d}°", a.kappa);
    }
    assert!((frf.sigma2_max_pct.unwrap() - model.sigma2_max_pct.unwrap()).abs() < 0.05);
    // A destabilised gain (×10): Nyquist on the FRF must agree with the model's poles.
    let bad_m = stability_summary(&p.plant, &c, 10.0 * KP_CGLP, &[1.0], &grid()).unwrap();
    let bad_f = stability_summary(&q.plant, &c, 10.0 * KP_CGLP, &[1.0], &grid()).unwrap();
    assert!(!bad_m.base_linear_stable, "×10 gain should destabilise");
    assert_eq!(bad_f.base_linear_stable, bad_m.base_linear_stable);
    assert_eq!(bad_f.theta_n_certified, Some(false));
}

#[test]
fn certified_design_stays_bounded_with_random_steps() {
    // A loop certified by H_β and θ_N, run as the sampled digital controller it is deployed
    // as (50 kHz, Tustin, the E712 of docs/method.md §7) for 10 s of pseudo-random steps
    // (new level in [−1, 1] µm every 5 ms, 20 µs ramps) at κ = 1 and κ̄, must complete
    // without divergence and follow the continuous-time loop. Reference: the exact
    // event-located hybrid simulation (`simulate_exact`, continuous-time controller, a
    // different algorithm) of the same 10 s, recorded on the same 20 µs grid. Tolerances:
    // max|e| 1 % — it is set by the largest jump of the reference, seen by both at the end
    // of its 20 µs ramp, where y has barely moved; max|y| 5 % — the 50 kHz controller acts
    // like a 10 µs delay (command hold) plus resets up to 20 µs late, which raises the
    // step overshoot at κ̄ from 12.7 % to 14.8 % (a continuous-time scratch computation of
    // the same loop with that delay and late resets, tests/reference/README.md), i.e. up
    // to 0.04 on a 2 µm step against max|y| ≈ 1.2: 3.5 %.
    let p = p621();
    let c = cglp_controller(&p);
    let s = stability_summary(&p.plant, &c, KP_CGLP, &[1.0, KAPPA_MAX], &grid()).unwrap();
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
        let exact = simulate_exact(
            &base.with_plant_gain(kappa),
            &reference,
            &ExactOptions::new(10.0, 20e-6),
        )
        .unwrap();
        let ymax_exact = exact.y.iter().fold(0.0f64, |m, y| m.max(y.abs()));
        let emax_exact = exact.e.iter().fold(0.0f64, |m, e| m.max(e.abs()));
        println!(
            "κ {kappa}: exact simulation {:?}, {} resets, max|y| {ymax_exact:.4}, max|e| {emax_exact:.4}",
            exact.outcome,
            exact.reset_times_s.len()
        );
        assert_eq!(traj.outcome, Outcome::Completed);
        assert_eq!(exact.outcome, Outcome::Completed);
        assert!(traj.t_s.len() >= 500_000);
        assert!(
            (ymax / ymax_exact - 1.0).abs() < 0.05,
            "max|y| {ymax} vs exact {ymax_exact}"
        );
        assert!(
            (emax / emax_exact - 1.0).abs() < 0.01,
            "max|e| {emax} vs exact {emax_exact}"
        );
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
    let g = FrequencyGrid::from_rad_s(fs.iter().map(|f| 2.0 * std::f64::consts::PI * f).collect())
        .unwrap();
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
