//! Closed-loop frequency analysis of the paper's CgLp loop (docs/method.md §5, eq. 17–18) against
//! the event-located hybrid simulation (docs/method.md §7) under sine references.
//!
//! References: `simulation::simulate_exact` (time stepping with exact matrix-exponential
//! flow and located resets) in steady state, analysed by `SteadyStateHarmonics`. Compared:
//! - the HOSIDF closed loop `pseudo_sensitivity::closed_loop` (𝒮1, |𝒮∞|), an
//!   approximation (fed-back harmonics assumed not to move the reset instants);
//! - the exact periodic steady state `closed_loop_hosidf::closed_loop_exact` (two resets
//!   per period), which must agree with the simulation to the simulation's accuracy.
//!
//! Run with `--nocapture` for the table.

use std::f64::consts::PI;
use std::path::Path;

use resetshape::closed_loop::pseudo_sensitivity::{closed_loop, ClosedLoopPoint, HarmonicSettings};
use resetshape::closed_loop::reset_loop::ResetLoop;
use resetshape::closed_loop::steady_state::{
    closed_loop_exact, closed_loop_exact_chain, periodic_steady_state,
};
use resetshape::design::proposition1::proposition1;
use resetshape::reset::hosidf::Workspace;
use resetshape::simulation::{simulate_exact, ExactOptions, Reference, SteadyStateHarmonics};
use resetshape_app::config::{CglpRequest, Config};

const FREQS_HZ: [f64; 8] = [10.0, 30.0, 100.0, 200.0, 300.0, 500.0, 700.0, 1000.0];
/// Settling time before the analysed periods (s) and analysed periods.
const SETTLE_S: f64 = 0.06;
const PERIODS: usize = 10;
/// Output samples per period of the simulation.
const SAMPLES_PER_PERIOD: f64 = 8000.0;

struct Row {
    f: f64,
    kappa: f64,
    e1_sim: num_complex::Complex64,
    peak_sim: f64,
    hosidf: ClosedLoopPoint,
    exact: Option<ClosedLoopPoint>,
    resets_per_period: usize,
    /// Reset phase ωt0 mod π (degrees): simulated (last reset), exact method, and the
    /// HOSIDF assumption (zero crossing of the first harmonic of the reset input).
    phase_sim_deg: f64,
    phase_exact_deg: Option<f64>,
    phase_hosidf_deg: f64,
}

fn rows() -> Vec<Row> {
    let p = Config::p621().problem(Path::new(".")).unwrap();
    let Some(CglpRequest::Fixed { cglp, .. }) = &p.cglp else {
        panic!("p621 has a fixed CgLp")
    };
    let controller = cglp.chain().unwrap().then(&p.linear);
    let chain = controller.then(&p.plant);
    let kp = proposition1(&chain, &p.requirements, &p.analysis)
        .unwrap()
        .sweep
        .kp;
    let base = ResetLoop::from_chains(kp, &controller, &p.plant).unwrap();
    let settings = HarmonicSettings::new(21, 1024).unwrap();
    let mut cases = Vec::new();
    for kappa in [1.0, p.requirements.kappa_max()] {
        for f in FREQS_HZ {
            cases.push((kappa, f));
        }
    }
    // The cases are independent: two threads (the machine has two cores).
    let run = |&(kappa, f): &(f64, f64)| -> Row {
        let lp = base.with_plant_gain(kappa);
        let w = 2.0 * PI * f;
        let t_end = SETTLE_S + PERIODS as f64 / f;
        let tr = simulate_exact(
            &lp,
            &Reference::Sine {
                amplitude: 1.0,
                f_hz: f,
            },
            &ExactOptions::new(t_end, 1.0 / (f * SAMPLES_PER_PERIOD)),
        )
        .unwrap();
        let h = SteadyStateHarmonics::of(&tr, f, 1, PERIODS / 2).unwrap();
        let i0 = tr.t_s.partition_point(|&t| t < t_end - 1.0 / f);
        let peak_sim = tr.e[i0..].iter().fold(0.0_f64, |m, x| m.max(x.abs()));
        let resets_per_period = tr
            .reset_times_s
            .iter()
            .filter(|&&t| t > t_end - 1.0 / f)
            .count();
        let mut ws = Workspace::default();
        let hosidf = closed_loop(&chain, kp * kappa, w, &settings, &mut ws).unwrap();
        let exact = closed_loop_exact(&lp, w, &settings).ok();
        let phase_exact_deg = periodic_steady_state(&lp, w, &settings)
            .ok()
            .and_then(|p| p.reset_phase)
            .map(f64::to_degrees);
        let (pre, _, _) = chain.split_at_reset().unwrap().unwrap();
        let v1 = pre.response(w) * kp * hosidf.s1;
        let phase_hosidf_deg = (-v1.arg()).rem_euclid(PI).to_degrees();
        let phase_sim_deg = (w * tr.reset_times_s.last().unwrap())
            .rem_euclid(PI)
            .to_degrees();
        Row {
            f,
            kappa,
            e1_sim: h.e[0].phasor(),
            peak_sim,
            hosidf,
            exact,
            resets_per_period,
            phase_sim_deg,
            phase_exact_deg,
            phase_hosidf_deg,
        }
    };
    let (a, b) = cases.split_at(cases.len() / 2);
    std::thread::scope(|s| {
        let ha = s.spawn(|| a.iter().map(run).collect::<Vec<_>>());
        let mut out: Vec<Row> = b.iter().map(run).collect();
        let mut first = ha.join().unwrap();
        first.append(&mut out);
        first
    })
}

/// Mod-π angle difference in degrees, in [0, 90].
fn phase_gap(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(180.0);
    d.min(180.0 - d)
}

/// (κ, f) where the HOSIDF 𝒮1 misses the simulated first harmonic by more than 2 %:
/// κ̄ near its cross-over (fc(κ̄) ≈ 441 Hz) and just below it, where |S_bl(3jω)| is large
/// and the fed-back third harmonic moves the reset instants (see the phase columns).
const S1_EXCEPTIONS: [(f64, f64); 2] = [(1.6165, 200.0), (1.6165, 300.0)];

#[test]
fn cglp_closed_loop_against_simulation() {
    // Reference: `simulate_exact` steady state (module doc). Asserted:
    // (1) HOSIDF 𝒮1 within 2 % of the simulated first harmonic of e, except the two
    //     cases of S1_EXCEPTIONS (within 5 % there, so that a regression shows);
    // (2) HOSIDF |𝒮∞| within 5 % of the simulated peak of |e|;
    // (3) the exact method wherever the simulation has two resets per period: 𝒮1 and the
    //     peak within 1e-6 (relative), reset phase within 1e-4 degrees.
    let rows = rows();
    println!(
        "{:>5} {:>6} {:>3} | {:>8} {:>8} {:>6} | {:>8} {:>8} {:>6} {:>8} | {:>8} {:>8} | {:>7} {:>7} {:>7}",
        "f Hz",
        "kappa",
        "rst",
        "|e1|sim",
        "|S1|HOS",
        "dev%",
        "peak sim",
        "Sinf HOS",
        "dev%",
        "Sinf ex",
        "e1 ex",
        "pk ex",
        "th sim",
        "th ex",
        "th HOS"
    );
    let mut worst_s1 = (0.0f64, 0.0, 0.0);
    let mut worst_sinf = (0.0f64, 0.0, 0.0);
    let mut worst_exact = 0.0f64;
    for r in &rows {
        let dev_s1 = (r.hosidf.s1 - r.e1_sim).norm() / r.e1_sim.norm();
        let dev_sinf = (r.hosidf.sinf_abs - r.peak_sim) / r.peak_sim;
        if dev_s1 > worst_s1.0 {
            worst_s1 = (dev_s1, r.f, r.kappa);
        }
        if dev_sinf.abs() > worst_sinf.0.abs() {
            worst_sinf = (dev_sinf, r.f, r.kappa);
        }
        let (ex_peak, ex_e1, ex_pk) = match &r.exact {
            Some(x) => {
                let d1 = (x.s1 - r.e1_sim).norm() / r.e1_sim.norm();
                let dp = (x.sinf_abs - r.peak_sim).abs() / r.peak_sim;
                worst_exact = worst_exact.max(d1).max(dp);
                (
                    format!("{:8.5}", x.sinf_abs),
                    format!("{d1:8.1e}"),
                    format!("{dp:8.1e}"),
                )
            }
            None => ("    none".into(), "       -".into(), "       -".into()),
        };
        println!(
            "{:5.0} {:6.4} {:>3} | {:8.5} {:8.5} {:6.3} | {:8.5} {:8.5} {:6.3} {} | {} {} | {:7.3} {:>7} {:7.3}",
            r.f,
            r.kappa,
            r.resets_per_period,
            r.e1_sim.norm(),
            r.hosidf.s1.norm(),
            100.0 * dev_s1,
            r.peak_sim,
            r.hosidf.sinf_abs,
            100.0 * dev_sinf,
            ex_peak,
            ex_e1,
            ex_pk,
            r.phase_sim_deg,
            r.phase_exact_deg
                .map_or("-".to_string(), |p| format!("{p:7.3}")),
            r.phase_hosidf_deg
        );
    }
    println!(
        "largest HOSIDF deviations: 𝒮1 {:.3} % ({} Hz, κ = {}), |𝒮∞| {:.3} % ({} Hz, κ = {}); \
         exact method vs simulation: {:.2e} (the simulation's own error: piecewise-linear \
         Fourier integral, 1 − sinc² ≈ (2π/8000)²/12 = 5.1e-8)",
        100.0 * worst_s1.0,
        worst_s1.1,
        worst_s1.2,
        100.0 * worst_sinf.0,
        worst_sinf.1,
        worst_sinf.2,
        worst_exact
    );
    for r in &rows {
        let what = format!("{} Hz, κ = {}", r.f, r.kappa);
        let dev_s1 = (r.hosidf.s1 - r.e1_sim).norm() / r.e1_sim.norm();
        let exception = S1_EXCEPTIONS
            .iter()
            .any(|&(k, f)| (k - r.kappa).abs() < 1e-9 && f == r.f);
        let tol = if exception { 0.05 } else { 0.02 };
        assert!(dev_s1 < tol, "{what}: HOSIDF 𝒮1 off by {dev_s1}");
        let dev_sinf = (r.hosidf.sinf_abs - r.peak_sim).abs() / r.peak_sim;
        assert!(dev_sinf < 0.05, "{what}: HOSIDF |𝒮∞| off by {dev_sinf}");
        if r.resets_per_period == 2 {
            let x = r
                .exact
                .as_ref()
                .unwrap_or_else(|| panic!("{what}: exact method refused a 2-reset case"));
            assert!(
                (x.s1 - r.e1_sim).norm() < 1e-6 * r.e1_sim.norm(),
                "{what}: exact 𝒮1"
            );
            assert!(
                (x.sinf_abs - r.peak_sim).abs() < 1e-6 * r.peak_sim,
                "{what}: exact peak"
            );
            let th = r.phase_exact_deg.unwrap();
            assert!(
                phase_gap(th, r.phase_sim_deg) < 1e-4,
                "{what}: reset phase {th} vs {}",
                r.phase_sim_deg
            );
        }
    }
}

/// The paper's loop pieces: (controller chain, plant chain, KP, κ̄).
fn p621_loop() -> (
    resetshape::closed_loop::block::Chain,
    resetshape::closed_loop::block::Chain,
    f64,
    f64,
) {
    let p = Config::p621().problem(Path::new(".")).unwrap();
    let Some(CglpRequest::Fixed { cglp, .. }) = &p.cglp else {
        panic!("p621 has a fixed CgLp")
    };
    let controller = cglp.chain().unwrap().then(&p.linear);
    let kp = proposition1(&controller.then(&p.plant), &p.requirements, &p.analysis)
        .unwrap()
        .sweep
        .kp;
    (controller, p.plant.clone(), kp, p.requirements.kappa_max())
}

#[test]
fn lure_form_reproduces_the_series_hosidf_closed_loop() {
    // Reference: van Eijk, Kostić, HosseinNia (L-CSS 2025) Lur'e-form formulas, as
    // transcribed in `closed_loop_lure`, against the crate's series-loop implementation
    // `pseudo_sensitivity::closed_loop` (written from the paper's eq. 17 independently):
    // the two must coincide for the CgLp loop, and for a loop with the lead moved in front
    // of the FORE (reset element not first: exercises the (pre/|pre|)ⁿ⁻¹ factor).
    use resetshape::closed_loop::block::{Block, Chain};
    use resetshape::closed_loop::steady_state::{closed_loop_lure, lure_of_chain};
    let p = Config::p621().problem(Path::new(".")).unwrap();
    let Some(CglpRequest::Fixed { cglp, .. }) = &p.cglp else {
        panic!()
    };
    let (controller, plant, kp, kappa_max) = p621_loop();
    let lead_first = Chain::new(vec![
        cglp.lead().unwrap(),
        Block::Reset(cglp.fore().unwrap()),
    ])
    .then(&p.linear);
    let settings = HarmonicSettings::default();
    let mut ws = Workspace::default();
    let mut worst = 0.0f64;
    for ctrl in [&controller, &lead_first] {
        let chain = ctrl.then(&plant);
        for kappa in [1.0, kappa_max] {
            let (reset, g, wmax) = lure_of_chain(&chain, kp * kappa).unwrap();
            for i in 0..60 {
                let f = 5.0 * 1000.0f64.powf(i as f64 / 59.0);
                let w = 2.0 * PI * f;
                let a = closed_loop(&chain, kp * kappa, w, &settings, &mut ws).unwrap();
                let b = closed_loop_lure(&reset, &g, w, wmax, &settings, &mut ws).unwrap();
                assert_eq!(a.s_odd.len(), b.s_odd.len());
                for (x, y) in a.s_odd.iter().zip(&b.s_odd) {
                    worst = worst.max((x - y).norm() / a.s1.norm());
                }
                worst = worst.max((a.sinf_abs - b.sinf_abs).abs() / a.sinf_abs);
                worst = worst.max((a.tinf_abs - b.tinf_abs).abs() / a.tinf_abs);
            }
        }
    }
    println!("Lur'e form vs series closed_loop: largest relative difference {worst:.2e}");
    assert!(worst < 1e-10, "{worst}");
}

#[test]
fn exact_against_hosidf_pseudo_sensitivity_scan() {
    // Reference for the refusals: `simulate_exact` shows more than two resets per period
    // where the exact method refuses. Reported: the largest |𝒮∞| and 𝒮1 differences
    // (dB) between the HOSIDF approximation and the exact periodic steady state,
    // 1 Hz … 3 kHz, κ = 1 and κ̄. Asserted: HOSIDF |𝒮∞| within 0.5 dB of the exact one
    // (the order of the deviations found against the simulation above).
    let (controller, plant, kp, kappa_max) = p621_loop();
    let chain = controller.then(&plant);
    let base = ResetLoop::from_chains(kp, &controller, &plant).unwrap();
    let settings = HarmonicSettings::default();
    let mut ws = Workspace::default();
    let db = |x: f64| 20.0 * x.log10();
    let mut worst_inf = (0.0f64, 0.0, 0.0);
    let mut worst_s1 = (0.0f64, 0.0, 0.0);
    let mut refused = Vec::new();
    // Peak over frequency of |𝒮∞| (HOSIDF, exact) per κ, and the exact max |𝒮∞|/|𝒮1|
    // below fm = 747 Hz (paper §5: "almost the same up to about fm").
    let mut peaks = Vec::new();
    let mut slowest = (0.0f64, 0.0, 0.0);
    let mut ratio_below_fm = (0.0f64, 0.0, 0.0);
    let t0 = std::time::Instant::now();
    let mut count = 0;
    for kappa in [1.0, kappa_max] {
        let lp = base.with_plant_gain(kappa);
        let mut peak = (0.0f64, 0.0, 0.0f64, 0.0);
        for i in 0..150 {
            let f = 3000.0f64.powf(i as f64 / 149.0);
            let w = 2.0 * PI * f;
            let h = closed_loop(&chain, kp * kappa, w, &settings, &mut ws).unwrap();
            match closed_loop_exact(&lp, w, &settings) {
                Ok(x) => {
                    count += 1;
                    let m = periodic_steady_state(&lp, w, &settings).unwrap().multiplier;
                    if m > slowest.0 {
                        slowest = (m, f, kappa);
                    }
                    if i % 30 == 0 {
                        // The chain entry point (plant folded into `post`, another
                        // realisation of the same loop) must give the same steady state.
                        let c = closed_loop_exact_chain(&chain, kp * kappa, w, &settings).unwrap();
                        assert!((c.s1 - x.s1).norm() < 1e-9 * x.s1.norm(), "{f} Hz");
                        assert!(
                            (c.sinf_abs - x.sinf_abs).abs() < 1e-9 * x.sinf_abs,
                            "{f} Hz"
                        );
                    }
                    let d = db(h.sinf_abs) - db(x.sinf_abs);
                    if d.abs() > worst_inf.0.abs() {
                        worst_inf = (d, f, kappa);
                    }
                    let d1 = db(h.s1.norm()) - db(x.s1.norm());
                    if d1.abs() > worst_s1.0.abs() {
                        worst_s1 = (d1, f, kappa);
                    }
                    if h.sinf_abs > peak.0 {
                        (peak.0, peak.1) = (h.sinf_abs, f);
                    }
                    if x.sinf_abs > peak.2 {
                        (peak.2, peak.3) = (x.sinf_abs, f);
                    }
                    let r = db(x.sinf_abs) - db(x.s1.norm());
                    if f <= 747.0 && r.abs() > ratio_below_fm.0.abs() {
                        ratio_below_fm = (r, f, kappa);
                    }
                }
                Err(_) => refused.push((f, kappa)),
            }
        }
        peaks.push((kappa, peak));
    }
    for (kappa, p) in &peaks {
        println!(
            "κ = {kappa}: max_f |𝒮∞| HOSIDF {:.3} dB at {:.1} Hz, exact {:.3} dB at {:.1} Hz",
            db(p.0),
            p.1,
            db(p.2),
            p.3
        );
    }
    println!(
        "largest orbit multiplier (per half period): {:.4} at {:.1} Hz (κ = {})",
        slowest.0, slowest.1, slowest.2
    );
    println!(
        "exact |𝒮∞|/|𝒮1| below fm: largest {:.3} dB at {:.1} Hz (κ = {})",
        ratio_below_fm.0, ratio_below_fm.1, ratio_below_fm.2
    );
    let per_point = t0.elapsed().as_secs_f64() / 300.0;
    println!(
        "HOSIDF − exact: |𝒮∞| {:.3} dB at {:.1} Hz (κ = {}), |𝒮1| {:.3} dB at {:.1} Hz (κ = {}); \
         {count} points solved, refused (more than two resets per period): {refused:?}; \
         {:.2} ms per point (HOSIDF + exact)",
        worst_inf.0,
        worst_inf.1,
        worst_inf.2,
        worst_s1.0,
        worst_s1.1,
        worst_s1.2,
        per_point * 1e3
    );
    for &(f, kappa) in refused.iter().take(2) {
        let t_end = SETTLE_S + PERIODS as f64 / f;
        let tr = simulate_exact(
            &base.with_plant_gain(kappa),
            &Reference::Sine {
                amplitude: 1.0,
                f_hz: f,
            },
            &ExactOptions::new(t_end, 1.0 / (f * 2000.0)),
        )
        .unwrap();
        let n = tr
            .reset_times_s
            .iter()
            .filter(|&&t| t > t_end - 1.0 / f)
            .count();
        println!("refused {f:.1} Hz κ = {kappa}: simulation has {n} resets in the last period");
        assert!(
            n > 2,
            "{f} Hz κ = {kappa}: refused but simulation has {n} resets"
        );
    }
    assert!(worst_inf.0.abs() < 0.5, "{worst_inf:?}");
}
