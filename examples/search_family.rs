//! The full family of noisy measured FRFs (tests/it/frf_family.rs): for every plant
//! (P-621, a voice-coil stage), size (400, 800, 1 500, 3 000 points) and noise level
//! (0.5, 1, 2 % RMS), `DRAWS` draws (default 20); the exact tuner against the exhaustive
//! reference on each. Prints one line per member and, per family, the worst gap and the
//! mean time per design. The CI test `search_family` runs a cost-reduced family.
//!
//! Run: `cargo run --release --example search_family [DRAWS] [p621|voice-coil] [POINTS]
//! [NOISE_PCT]`
//! (`SEARCH_FAMILY_REFERENCES=FILE` keeps the exhaustive references between runs).

#[path = "../tests/it/frf_family.rs"]
mod frf_family;

use frf_family::{family, measure_with, reference, Measured, Plant, NOISE, POINTS};
use std::collections::HashMap;
use std::io::Write as _;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let draws: u64 = args
        .first()
        .map_or(20, |a| a.parse().expect("DRAWS: a count"));
    let plants: Vec<Plant> = match args.get(1).map(String::as_str) {
        None => Plant::ALL.to_vec(),
        Some("p621") => vec![Plant::P621],
        Some("voice-coil") => vec![Plant::VoiceCoil],
        Some(other) => panic!("unknown plant {other:?} (p621 or voice-coil)"),
    };
    // SEARCH_FAMILY_REFERENCES=FILE: the references computed by an earlier run (they do
    // not depend on the tuner's search, only on its objective); new ones are appended.
    let cache_path = std::env::var_os("SEARCH_FAMILY_REFERENCES");
    let mut cache: HashMap<String, (f64, (f64, f64, f64))> = HashMap::new();
    if let Some(text) = cache_path
        .as_ref()
        .and_then(|p| std::fs::read_to_string(p).ok())
    {
        for line in text.lines() {
            let v: Vec<&str> = line.split('|').collect();
            let num = |i: usize| v[i].parse::<f64>().expect("a cached number");
            cache.insert(v[0].to_string(), (num(1), (num(2), num(3), num(4))));
        }
    }
    let points_list: Vec<usize> = match args.get(2) {
        None => POINTS.to_vec(),
        Some(a) => vec![a.parse().expect("POINTS: a count")],
    };
    let noise_list: Vec<f64> = match args.get(3) {
        None => NOISE.to_vec(),
        Some(a) => vec![a.parse::<f64>().expect("NOISE: a percentage") / 100.0],
    };
    let mut summary = Vec::new();
    for &plant in &plants {
        for &points in &points_list {
            for &noise in &noise_list {
                let members = family(&[plant], &[points], &[noise], draws);
                let results: Vec<Measured> = members
                    .iter()
                    .map(|m| {
                        let key = format!("{} {} {} {}", plant.name(), points, noise, m.draw);
                        let r = measure_with(m, |p| match cache.get(&key) {
                            Some(&r) => r,
                            None => {
                                let r = reference(p);
                                cache.insert(key.clone(), r);
                                if let Some(path) = &cache_path {
                                    let mut f = std::fs::OpenOptions::new()
                                        .create(true)
                                        .append(true)
                                        .open(path)
                                        .expect("open the reference cache");
                                    writeln!(f, "{key}|{}|{}|{}|{}", r.0, r.1 .0, r.1 .1, r.1 .2)
                                        .expect("write the reference cache");
                                }
                                r
                            }
                        });
                        println!(
                            "{:10} {:5} pts {:4.1} % draw {:2}: tuner {:9.4} Hz, reference {:9.4} Hz, gap {:+.4} %, robust {}, {:.1} ms, at {:.3?} vs {:.3?}",
                            plant.name(),
                            points,
                            100.0 * noise,
                            m.draw,
                            r.tuner_hz,
                            r.reference_hz,
                            r.gap_pct,
                            r.robust,
                            1e3 * r.time.as_secs_f64(),
                            r.tuner_at,
                            r.reference_at
                        );
                        r
                    })
                    .collect();
                let worst = results
                    .iter()
                    .map(|r| r.gap_pct)
                    .fold(f64::NEG_INFINITY, f64::max);
                let mean_ms = 1e3 * results.iter().map(|r| r.time.as_secs_f64()).sum::<f64>()
                    / results.len() as f64;
                let failed = results.iter().filter(|r| r.gap_pct > 0.1).count();
                summary.push((plant, points, noise, results.len(), worst, failed, mean_ms));
            }
        }
    }
    println!("\n| plant | points | noise | draws | worst gap % | members > 0.1 % | mean time per design |");
    println!("|---|---|---|---|---|---|---|");
    for (plant, points, noise, n, worst, failed, ms) in summary {
        println!(
            "| {} | {} | {:.1} % | {} | {:.3} | {} | {:.0} ms |",
            plant.name(),
            points,
            100.0 * noise,
            n,
            worst,
            failed,
            ms
        );
    }
}
