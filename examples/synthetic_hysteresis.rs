//! Generates the SYNTHETIC hysteresis loops in `data/` (see `data/README.md`).
//!
//! Run: `cargo run --release --example synthetic_hysteresis`. Deterministic (fixed seed).
//!
//! Stage: a stand-in for the paper's PI P-621.1CD, driven with 0–10 V at the amplifier
//! input; the largest travel range reaches about 100 µm (the stage's nominal stroke).
//! Travel ranges 1, 2.5, 5, 7.5 and 10 V, each a unipolar sine from 0 V at rest, two
//! periods at 1 Hz, 400 samples per period (`travel_range_input`), each range starting
//! from the demagnetised state.
//!
//! What is matched: the paper (Section 2.1) reads a "215 % variation in the DC gain" off
//! its loops. It calls its κ̄ = 1.6165 a "62 % uncertainty" (Conclusions), i.e. a variation
//! of x % means κ̄ = 1 + x/100; so 215 % is taken as κ̄ = max/min first-harmonic gain over
//! the travel ranges = 3.15. The play weights of the generating PI model are scaled by
//! bisection until its equivalent gain (amplitudes 0.5 … 5 V) has exactly that κ̄; then the
//! whole model is scaled so that the 10 V loop spans 100 µm peak to peak.
//!
//! Files written:
//! - `data/p621_synthetic_loops.csv`       PI model + noise
//! - `data/p621_synthetic_bouc_wen.csv`    Bouc–Wen model + noise (the other model family)
//! - `data/p621_synthetic_pi_true.json`, `data/p621_synthetic_bouc_wen_true.json`: the
//!   generating models (noise-free truth for the tests).

use std::fmt::Write as _;
use std::path::Path;

use resetshape::hysteresis::bouc_wen::BoucWenParameters;
use resetshape::hysteresis::prandtl_ishlinskii::PiParameters;
use resetshape::hysteresis::{
    equivalent_gain, travel_range_input, BoucWenModel, Compensation, Hysteresis, PiModel,
    SignalUnit,
};

/// Travel ranges (V peak to peak, from 0 V).
const RANGES_V: [f64; 5] = [1.0, 2.5, 5.0, 7.5, 10.0];
const SAMPLES_PER_PERIOD: usize = 400;
const PERIODS: usize = 2;
const FREQUENCY_HZ: f64 = 1.0;
/// Displacement sensor noise, standard deviation (µm).
const NOISE_UM: f64 = 0.05;
/// κ̄ matched by the PI data set (see the module documentation).
const TARGET_KAPPA: f64 = 3.15;
/// Peak-to-peak displacement of the 10 V loop (µm).
const FULL_STROKE_UM: f64 = 100.0;

/// xorshift64* (Vigna, "An experimental exploration of Marsaglia's xorshift generators,
/// scrambled", ACM TOMS 42(2), 2016) with Box–Muller for normal deviates.
struct Noise(u64);

impl Noise {
    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let x = self.0.wrapping_mul(0x2545_F491_4F6C_DD1D);
        ((x >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    fn normal(&mut self) -> f64 {
        let (u1, u2) = (self.uniform(), self.uniform());
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }
}

/// Generating PI model: 40 plays at r_i = (i − ½)·0.125 V (off the fitting grid i·0.25 V),
/// weights `c·exp(−r/2 V)`, linear weight 1; output later scaled to µm.
fn pi_model(c: f64) -> PiModel {
    let thresholds: Vec<f64> = (1..=40).map(|i| (i as f64 - 0.5) * 0.125).collect();
    let weights = thresholds.iter().map(|r| c * (-r / 2.0).exp()).collect();
    PiModel::new(PiParameters {
        thresholds,
        weights,
        linear_weight: 1.0,
        input_offset: 0.0,
        output_offset: 0.0,
        input_unit: SignalUnit::Volt,
        output_unit: SignalUnit::Micrometre,
    })
    .expect("valid generating model")
}

fn amplitudes() -> Vec<f64> {
    RANGES_V.iter().map(|r| r / 2.0).collect()
}

fn kappa(model: &mut PiModel) -> f64 {
    equivalent_gain(model, &amplitudes(), 5.0, Compensation::None)
        .expect("equivalent gain")
        .kappa_max
}

fn peak_to_peak(model: &mut dyn Hysteresis, range_v: f64) -> f64 {
    let y = model.simulate(&travel_range_input(
        0.0,
        range_v,
        SAMPLES_PER_PERIOD,
        PERIODS,
    ));
    let tail = &y[SAMPLES_PER_PERIOD..];
    tail.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
        - tail.iter().cloned().fold(f64::INFINITY, f64::min)
}

fn write_loops(path: &Path, model: &mut dyn Hysteresis, noise: &mut Noise) {
    let mut out = String::from("t_s,u_v,y_um,range\n");
    for range in RANGES_V {
        let u = travel_range_input(0.0, range, SAMPLES_PER_PERIOD, PERIODS);
        let y = model.simulate(&u);
        for (k, (u, y)) in u.iter().zip(&y).enumerate() {
            let t = k as f64 / (SAMPLES_PER_PERIOD as f64 * FREQUENCY_HZ);
            writeln!(
                out,
                "{t:.6},{u:.6},{:.4},{range}V",
                y + NOISE_UM * noise.normal()
            )
            .unwrap();
        }
    }
    std::fs::write(path, out).expect("write csv");
    println!("wrote {}", path.display());
}

fn main() {
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("data");
    std::fs::create_dir_all(&data).expect("create data/");

    // Bisection on the play-weight scale c for κ̄ = TARGET_KAPPA (κ̄ grows with c).
    let (mut lo, mut hi) = (0.0, 10.0);
    assert!(kappa(&mut pi_model(hi)) > TARGET_KAPPA);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if kappa(&mut pi_model(mid)) < TARGET_KAPPA {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let shape = pi_model(0.5 * (lo + hi));
    let scale = FULL_STROKE_UM / peak_to_peak(&mut shape.clone(), 10.0);
    let mut pi = shape
        .with_output_scale(scale, SignalUnit::Micrometre)
        .expect("scale");
    let g = equivalent_gain(&mut pi, &amplitudes(), 5.0, Compensation::None).expect("gain");
    println!(
        "PI truth: play weight scale c = {:.6}, output scale {scale:.6} um/V",
        0.5 * (lo + hi)
    );
    println!("PI truth: amplitudes {:?} V", g.amplitudes_v);
    println!("PI truth: gain {:.4?} um/V", g.gain_um_per_v);
    println!(
        "PI truth: phase lag {:.3?} deg, kappa_max {:.4}",
        g.phase_lag_deg, g.kappa_max
    );

    // Bouc–Wen truth (n = 1, piezo orientation): the other model family, same stroke.
    let bw_shape = BoucWenModel::new(BoucWenParameters {
        linear_gain: 1.0,
        hysteretic_gain: 0.6,
        beta: 0.25,
        gamma: 0.05,
        exponent: 1.0,
        input_offset: 0.0,
        output_offset: 0.0,
        input_unit: SignalUnit::Volt,
        output_unit: SignalUnit::Micrometre,
    })
    .expect("valid Bouc-Wen model");
    let bw_scale = FULL_STROKE_UM / peak_to_peak(&mut bw_shape.clone(), 10.0);
    let mut bw = bw_shape
        .with_output_scale(bw_scale, SignalUnit::Micrometre)
        .expect("scale");
    let gb = equivalent_gain(&mut bw, &amplitudes(), 5.0, Compensation::None).expect("gain");
    println!("Bouc-Wen truth: gain {:.4?} um/V", gb.gain_um_per_v);
    println!(
        "Bouc-Wen truth: phase lag {:.3?} deg, kappa_max {:.4}",
        gb.phase_lag_deg, gb.kappa_max
    );

    let mut noise = Noise(0x5EED_0621_2024_0001);
    write_loops(&data.join("p621_synthetic_loops.csv"), &mut pi, &mut noise);
    write_loops(
        &data.join("p621_synthetic_bouc_wen.csv"),
        &mut bw,
        &mut noise,
    );
    for (name, json) in [
        (
            "p621_synthetic_pi_true.json",
            serde_json::to_string_pretty(&pi).unwrap(),
        ),
        (
            "p621_synthetic_bouc_wen_true.json",
            serde_json::to_string_pretty(&bw).unwrap(),
        ),
    ] {
        std::fs::write(data.join(name), json + "\n").expect("write json");
        println!("wrote data/{name}");
    }
}
