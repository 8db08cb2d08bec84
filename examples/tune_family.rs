//! The exact tuner alone on members of the noisy-FRF family (tests/it/frf_family.rs):
//! its optimum (the search objective, Hz), where, and its wall time, one line per member —
//! to compare tuners on the same members without recomputing the exhaustive references
//! (`search_family` does both).
//!
//! Run: `cargo run --release --example tune_family DRAWS PLANT POINTS NOISE_PCT [FIRST_DRAW]`
//! (`PLANT`: p621 or voice-coil; `TUNE_FAMILY_STAGES=1` also prints each stage's wall
//! time, from the tuner's progress reports).

#[path = "../tests/it/frf_family.rs"]
mod frf_family;

use frf_family::{setup, tuned, tuned_objective, Member, Plant};
use resetshape::design::tuning::tune;
use resetshape::progress::Progress;
use std::sync::Mutex;
use std::time::Instant;

/// Records when each stage starts.
struct Stages(Mutex<Vec<(String, Instant)>>);

impl Progress for Stages {
    fn stage(&self, name: &str) {
        self.0
            .lock()
            .unwrap()
            .push((name.to_string(), Instant::now()));
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let usage = "tune_family DRAWS p621|voice-coil POINTS NOISE_PCT [FIRST_DRAW]";
    let draws: u64 = args.first().and_then(|a| a.parse().ok()).expect(usage);
    let plant = match args.get(1).map(String::as_str) {
        Some("p621") => Plant::P621,
        Some("voice-coil") => Plant::VoiceCoil,
        _ => panic!("{usage}"),
    };
    let points: usize = args.get(2).and_then(|a| a.parse().ok()).expect(usage);
    let noise_pct: f64 = args.get(3).and_then(|a| a.parse().ok()).expect(usage);
    let first: u64 = args.get(4).map_or(0, |a| a.parse().expect(usage));
    for draw in first..first + draws {
        let m = Member {
            plant,
            points,
            noise: noise_pct / 100.0,
            draw,
        };
        let p = m.problem();
        let (t, time) = tuned(&p);
        if std::env::var_os("TUNE_FAMILY_STAGES").is_some() {
            let (shape, settings, fc) = setup(&p);
            let stages = Stages(Mutex::new(Vec::new()));
            let t0 = Instant::now();
            tune(&shape, &p.requirements, &p.analysis, &settings, fc, &stages).unwrap();
            let end = Instant::now();
            let marks = stages.0.into_inner().unwrap();
            let mut last = ("setup".to_string(), t0);
            let mut line = String::new();
            for (name, at) in marks.into_iter().chain(std::iter::once(("".into(), end))) {
                line += &format!("{} {:.0} ms; ", last.0, 1e3 * (at - last.1).as_secs_f64());
                last = (name, at);
            }
            println!("  stages: {line}");
        }
        println!(
            "{} {} pts {:.1} % draw {}: tuner {:.4} Hz, {:.1} ms, {} evaluations, at (γ {:.4}, fr {:.3} Hz, ff {:.3} Hz), robust {}",
            plant.name(),
            points,
            noise_pct,
            draw,
            tuned_objective(&p, &t),
            1e3 * time.as_secs_f64(),
            t.evaluations,
            t.cglp.gamma(),
            t.cglp.fr_hz(),
            t.cglp.ff_hz(),
            t.sweep.robust
        );
    }
}
