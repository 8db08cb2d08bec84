//! The tuner's global search on families of noisy measured FRFs, cost-reduced for CI: P-621
//! and a voice-coil stage (tests/it/frf_family.rs), members up to 1 500 points at 0.5 to
//! 2 % noise, chosen among the first three draws of every size and noise level. It is a
//! regression test, not a random sample: the members where the multi-start with the local
//! densification alone stopped 0.14 to 14.8 % short of the exhaustive optimum and the
//! smoothed-objective stage (docs/method.md §6) reaches it, the two whose optimum is a
//! feasible island on the edge `γ = γm`, `fr = ν ff` that only the edge scan finds (voice
//! coil, 1 500 points, 1 % and 2 %, draw 0: 1.6 % above the best basin of every other
//! stage), members the densification fixed before, and one typical draw per plant. The
//! wider family is the example `search_family` (docs/search_family.md gives the measured
//! gaps); members at 3 000 points cost too much here.
//!
//! Reference: the exhaustive search of [`super::frf_family::reference_report`] on the
//! coarser CI grid (8×80×60 of the tuner's box judged by the tuner's own objective, plus
//! the edge at 32 points per spacing of the data, every feasible grid point and edge local
//! maximum within 3 % of the grid's best polished by a compass search, every distinct end
//! by rotating bases from 8 grid steps). The bound: the tuner within [`GAP_PCT`]
//! of it on every member, and the reference never beaten by more than
//! [`REFERENCE_SLACK_PCT`] (else it would be too coarse to judge).

use super::frf_family::{measure_with, reference_report, Member, Plant, REFERENCE_GRID_CI};

/// The bound on the tuner's shortfall (%).
const GAP_PCT: f64 = 0.1;
/// How far the tuner may exceed the reference (%) before the reference counts as too
/// coarse: the rounding of the two compass searches' last steps.
const REFERENCE_SLACK_PCT: f64 = 1e-3;

#[test]
fn tuner_reaches_the_exhaustive_optimum_on_noisy_frf_families() {
    let members = [
        (Plant::P621, 400, 0.02, 1),
        (Plant::P621, 800, 0.02, 0),
        (Plant::VoiceCoil, 400, 0.005, 0),
        (Plant::VoiceCoil, 800, 0.01, 1),
        (Plant::VoiceCoil, 1500, 0.01, 0),
        (Plant::VoiceCoil, 1500, 0.02, 0),
        (Plant::VoiceCoil, 1500, 0.02, 1),
    ]
    .map(|(plant, points, noise, draw)| Member {
        plant,
        points,
        noise,
        draw,
    });
    let mut worst = f64::NEG_INFINITY;
    let mut failures = Vec::new();
    for m in &members {
        let r = measure_with(m, |p| reference_report(p, REFERENCE_GRID_CI).best);
        eprintln!(
            "{} {} pts {:.1} % draw {}: tuner {:.4} Hz, reference {:.4} Hz, gap {:+.4} %, {:.0} ms",
            m.plant.name(),
            m.points,
            100.0 * m.noise,
            m.draw,
            r.tuner_hz,
            r.reference_hz,
            r.gap_pct,
            1e3 * r.time.as_secs_f64()
        );
        worst = worst.max(r.gap_pct);
        if !(r.gap_pct <= GAP_PCT && r.gap_pct >= -REFERENCE_SLACK_PCT) {
            failures.push(r);
        }
    }
    eprintln!("worst gap {worst:+.4} % over {} members", members.len());
    assert!(failures.is_empty(), "{failures:#?}");
}

/// The design the tuner returns on a noisy FRF keeps the band on the final check
/// (Proposition 1 on the analysis grid, the κ grid): before the final check sampled the
/// data's own frequencies as the search does, P-621 at 800 points, 2 %, draw 0 was
/// reported not robust, PM 58.32° at κ̄ (1.68° below φm) at 460.8 Hz, and at 1 500
/// points, 2 %, draw 0, 58.60° — the analysis grid missed the data's wiggles that the
/// search saw, so its band (and KP) differed from the one the search accepted. Reference:
/// the search objective at the tuned point, which the final `fc(1)` must equal.
#[test]
fn tuned_designs_on_noisy_frfs_keep_the_band_on_the_final_check() {
    use super::frf_family::{tuned, tuned_objective};
    for (points, draw) in [(800, 0), (1500, 0)] {
        let m = Member {
            plant: Plant::P621,
            points,
            noise: 0.02,
            draw,
        };
        let p = m.problem();
        let (t, _) = tuned(&p);
        let searched = tuned_objective(&p, &t);
        assert!(
            t.sweep.robust,
            "{points} points: {:?}",
            t.sweep.worst_violation
        );
        assert!(
            (t.sweep.fc_hz.nominal - searched).abs() <= 1e-9 * searched,
            "{points} points: final fc(1) {} against the search's {searched}",
            t.sweep.fc_hz.nominal
        );
    }
}
