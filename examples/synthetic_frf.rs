//! Generates the SYNTHETIC measured FRF `data/p621_frf_noisy.csv` (see `data/README.md`):
//! the paper's P-621 plant `P = Pe·Pm` (eq. 1, Table 1) sampled at 800 log-spaced
//! frequencies from 5 Hz to 8 kHz, each sample multiplied by `1 + 0.01·(n₁ + j n₂)/√2`
//! with `n₁, n₂` independent standard normal deviates: complex noise of 1 % RMS relative to
//! `|P|`, as a swept-sine measurement of moderate quality has.
//!
//! Run: `cargo run --release --example synthetic_frf`. Deterministic (fixed seed).

use std::fmt::Write as _;

use resetshape::lti::elements::{piezo_electrical, piezo_mechanical};
use resetshape::lti::frequency::rad_s;

const POINTS: usize = 800;
const F_LO_HZ: f64 = 5.0;
const F_HI_HZ: f64 = 8000.0;
/// RMS of the relative complex noise.
const NOISE: f64 = 0.01;
const SEED: u64 = 0x5eed_f00d_2026;

#[path = "../tests/it/splitmix.rs"]
mod splitmix;
use splitmix::Rng;

fn main() {
    let pe = piezo_electrical(10.0, 935.0).expect("Table 1 values");
    let pm = piezo_mechanical(0.4986, 747.0, 0.0089).expect("Table 1 values");
    let mut rng = Rng(SEED);
    let mut csv = String::from(
        "# SYNTHETIC: the paper's P-621 plant (eq. 1, Table 1) with 1 % RMS complex noise;\n\
         # written by `cargo run --release --example synthetic_frf` (data/README.md)\n\
         f_hz,re,im\n",
    );
    for i in 0..POINTS {
        let f = F_LO_HZ * (F_HI_HZ / F_LO_HZ).powf(i as f64 / (POINTS - 1) as f64);
        let w = rad_s(f);
        let (n1, n2) = rng.normal_pair();
        let g = pe.response(w)
            * pm.response(w)
            * num_complex::Complex64::new(1.0 + NOISE * n1 / 2f64.sqrt(), NOISE * n2 / 2f64.sqrt());
        writeln!(csv, "{f:.6},{:.9e},{:.9e}", g.re, g.im).expect("write to a String");
    }
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("data/p621_frf_noisy.csv");
    std::fs::write(&path, csv).expect("write data/p621_frf_noisy.csv");
    println!("wrote {}", path.display());
}
