//! The full family of noisy measured FRFs (tests/it/frf_family.rs): for every plant
//! (P-621, a voice-coil stage), size (400, 800, 1 500, 3 000 points) and noise level
//! (0.5, 1, 2 % RMS), `DRAWS` draws (default 20); the exact tuner against the exhaustive
//! reference on each. Prints one line per member and, per family, the worst gap and the
//! mean time per design. The CI test `search_family` runs a cost-reduced family. The
//! members run draw by draw (draw 0 of every family, then draw 1, …), one line each as it
//! ends, so a run stopped early covers every family alike.
//!
//! Run: `cargo run --release --example search_family [DRAWS] [p621|voice-coil|all] [POINTS]
//! [NOISE_PCT]`
//! (`SEARCH_FAMILY_REFERENCES=FILE` keeps the exhaustive references between runs;
//! `SEARCH_FAMILY_GRID=ci` computes them on the CI test's grid;
//! `SEARCH_FAMILY_CHECK_SHARING=1` also computes each new reference with unshared
//! polishes, `frf_family::PolishPaths::Separate`, and prints both;
//! `SEARCH_FAMILY_REFERENCES_WITHOUT_EVENTS=FILE` takes the references of an earlier run
//! without the phase-event stage and runs that stage only, `reference_with_events`, at
//! the offsets `SEARCH_FAMILY_EVENT_OFFSETS=A,B,…` (fractions of the data's spacing; by
//! default `frf_family::REFERENCE_EVENT_OFFSETS`: an earlier run's references are brought
//! up to date by the offsets it did not evaluate);
//! `SEARCH_FAMILY_FIRST_DRAW=K` runs draws K..DRAWS only).

#[path = "../tests/it/frf_family.rs"]
mod frf_family;

use frf_family::{
    measure_with, reference_report, reference_report_with, reference_with_events, Measured, Member,
    Plant, PolishPaths, NOISE, POINTS, REFERENCE_EVENT_OFFSETS, REFERENCE_GRID, REFERENCE_GRID_CI,
};
use std::collections::HashMap;
use std::io::Write as _;
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let draws: u64 = args
        .first()
        .map_or(20, |a| a.parse().expect("DRAWS: a count"));
    let plants: Vec<Plant> = match args.get(1).map(String::as_str) {
        None | Some("all") => Plant::ALL.to_vec(),
        Some("p621") => vec![Plant::P621],
        Some("voice-coil") => vec![Plant::VoiceCoil],
        Some(other) => panic!("unknown plant {other:?} (p621 or voice-coil)"),
    };
    // SEARCH_FAMILY_REFERENCES=FILE: the references computed by an earlier run (they do
    // not depend on the tuner's search, only on its objective); new ones are appended.
    let cache_path = std::env::var_os("SEARCH_FAMILY_REFERENCES");
    // SEARCH_FAMILY_GRID=ci: the references on the CI test's coarser grid (its edge scan
    // and polishes unchanged), about a tenth of the time.
    let grid = match std::env::var("SEARCH_FAMILY_GRID").as_deref() {
        Ok("ci") => REFERENCE_GRID_CI,
        Ok(other) => panic!("SEARCH_FAMILY_GRID: ci or unset, not {other:?}"),
        Err(_) => REFERENCE_GRID,
    };
    let read_cache = |path: Option<&std::ffi::OsString>| {
        let mut cache: HashMap<String, (f64, (f64, f64, f64))> = HashMap::new();
        if let Some(text) = path.and_then(|p| std::fs::read_to_string(p).ok()) {
            for line in text.lines() {
                let v: Vec<&str> = line.split('|').collect();
                let num = |i: usize| v[i].parse::<f64>().expect("a cached number");
                cache.insert(v[0].to_string(), (num(1), (num(2), num(3), num(4))));
            }
        }
        cache
    };
    let mut cache = read_cache(cache_path.as_ref());
    // SEARCH_FAMILY_REFERENCES_WITHOUT_EVENTS=FILE: references of an earlier run without
    // the phase-event stage; a member missing from SEARCH_FAMILY_REFERENCES but found
    // there runs that stage only (frf_family::reference_with_events).
    let without_events =
        read_cache(std::env::var_os("SEARCH_FAMILY_REFERENCES_WITHOUT_EVENTS").as_ref());
    let event_offsets: Vec<f64> = match std::env::var("SEARCH_FAMILY_EVENT_OFFSETS") {
        Ok(list) => list
            .split(',')
            .map(|o| {
                o.trim()
                    .parse()
                    .expect("SEARCH_FAMILY_EVENT_OFFSETS: numbers")
            })
            .collect(),
        Err(_) => REFERENCE_EVENT_OFFSETS.to_vec(),
    };
    let points_list: Vec<usize> = match args.get(2) {
        None => POINTS.to_vec(),
        Some(a) => vec![a.parse().expect("POINTS: a count")],
    };
    let noise_list: Vec<f64> = match args.get(3) {
        None => NOISE.to_vec(),
        Some(a) => vec![a.parse::<f64>().expect("NOISE: a percentage") / 100.0],
    };
    // SEARCH_FAMILY_CHECK_SHARING=1: each reference computed is also computed with the
    // polishes unshared (PolishPaths::Separate), and both values and times are printed.
    let check_sharing = std::env::var_os("SEARCH_FAMILY_CHECK_SHARING").is_some();
    // Draws outermost: a run stopped early has covered every family equally.
    let mut results: Vec<Measured> = Vec::new();
    // SEARCH_FAMILY_FIRST_DRAW=K: draws K..DRAWS only (to extend a family).
    let first: u64 = std::env::var("SEARCH_FAMILY_FIRST_DRAW")
        .map_or(0, |v| v.parse().expect("SEARCH_FAMILY_FIRST_DRAW: a count"));
    for draw in first..draws {
        for &plant in &plants {
            for &points in &points_list {
                for &noise in &noise_list {
                    let m = Member {
                        plant,
                        points,
                        noise,
                        draw,
                    };
                    let key = format!("{} {} {} {}", plant.name(), points, noise, m.draw);
                    let mut how = String::from("cached");
                    let r = measure_with(&m, |p| match cache.get(&key) {
                        Some(&r) => r,
                        None if without_events.contains_key(&key) => {
                            let t0 = Instant::now();
                            let rep = reference_with_events(
                                p,
                                grid,
                                without_events[&key],
                                &event_offsets,
                            );
                            how = format!(
                                "earlier {:.4} Hz, {} phase events, {} polished, {:.1} s",
                                without_events[&key].0,
                                rep.events,
                                rep.event_starts,
                                t0.elapsed().as_secs_f64()
                            );
                            let r = rep.best;
                            cache.insert(key.clone(), r);
                            if let Some(path) = &cache_path {
                                append_reference(path, &key, r);
                            }
                            r
                        }
                        None => {
                            let t0 = Instant::now();
                            let rep = reference_report(p, grid);
                            how = format!(
                                "grid {:.4} Hz, {} checked, {} polished, {} unpolished, \
                                 edge {} points, {} polished, {} phase events, {} polished, \
                                 {:.1} s",
                                rep.grid_best_hz,
                                rep.checked,
                                rep.polished,
                                rep.unpolished,
                                rep.edge_points,
                                rep.edge_polished,
                                rep.events,
                                rep.event_starts,
                                t0.elapsed().as_secs_f64()
                            );
                            if check_sharing {
                                // The earlier reference (every polish to its end) on the
                                // same member: sharing the paths must change no value.
                                let t1 = Instant::now();
                                let old = reference_report_with(p, grid, PolishPaths::Separate);
                                how += &format!(
                                    "; unshared polish {:.10} Hz ({:+.2e} %), {:.1} s",
                                    old.best.0,
                                    100.0 * (rep.best.0 - old.best.0) / old.best.0,
                                    t1.elapsed().as_secs_f64()
                                );
                            }
                            let r = rep.best;
                            cache.insert(key.clone(), r);
                            if let Some(path) = &cache_path {
                                append_reference(path, &key, r);
                            }
                            r
                        }
                    });
                    println!(
                        "{:10} {:5} pts {:4.1} % draw {:2}: tuner {:9.4} Hz, reference {:9.4} Hz, gap {:+.4} %, robust {}, {:.1} ms, at {:.4?} vs {:.4?}; reference: {how}",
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
                    results.push(r);
                }
            }
        }
    }
    let mut summary = Vec::new();
    for &plant in &plants {
        for &points in &points_list {
            for &noise in &noise_list {
                let cell: Vec<&Measured> = results
                    .iter()
                    .filter(|r| {
                        r.member.plant == plant
                            && r.member.points == points
                            && r.member.noise == noise
                    })
                    .collect();
                let worst = cell
                    .iter()
                    .map(|r| r.gap_pct)
                    .fold(f64::NEG_INFINITY, f64::max);
                let mean_ms = 1e3 * cell.iter().map(|r| r.time.as_secs_f64()).sum::<f64>()
                    / cell.len() as f64;
                let failed = cell.iter().filter(|r| r.gap_pct > 0.1).count();
                summary.push((plant, points, noise, cell.len(), worst, failed, mean_ms));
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

/// Appends one reference to the cache file at `path` (a later line for the same member
/// replaces an earlier one when read).
fn append_reference(path: &std::ffi::OsStr, key: &str, r: (f64, (f64, f64, f64))) {
    let mut f = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(path)
        .expect("open the reference cache");
    writeln!(f, "{key}|{}|{}|{}|{}", r.0, r.1 .0, r.1 .1, r.1 .2)
        .expect("write the reference cache");
}
