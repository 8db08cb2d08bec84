//! The tuner's global search on families of noisy measured FRFs, cost-reduced for CI: P-621
//! and a voice-coil stage (tests/it/frf_family.rs), members up to 1 500 points at 0.5 to
//! 2 % noise, chosen among the first three draws of every size and noise level and the
//! 20 draws of the 800-point cells. It is a
//! regression test, not a random sample: the members where the multi-start with the local
//! densification alone stopped 0.14 to 14.8 % short of the exhaustive optimum and the
//! smoothed-objective stage (docs/method.md §6) reaches it, the two whose optimum is a
//! feasible island on the edge `γ = γm`, `fr = ν ff` that only the search along the edge
//! finds (voice coil, 1 500 points, 1 % and 2 %, draw 0: 1.6 % above the best basin of
//! every other stage), one whose island is 3.7e-4 wide in `ln ff`, opening at a phase
//! event (P-621, 800 points, 2 %, draw 16: 0.94 % above the basin a scan at 16 points per
//! spacing stopped in), two whose optimum is an island narrower than 1e-3 of the data's
//! spacing beginning at a phase event (P-621, 1 500 points, 2 %, draw 18, 273.58 Hz, and
//! the voice coil, 800 points, 2 %, draw 8, 482.89 Hz: 5.6 and 5.1 % short while the
//! event's candidates lay that far from it; `PHASE_EVENT_OFFSET`), two whose optimum is an
//! island on the edge beyond the windows around the search's centres, where the smoothed
//! objective beats the best value found (P-621, 1 500 points, 2 %, draw 8, 261.77 Hz, and
//! the voice coil, 1 500 points, 2 %, draw 14, 473.81 Hz: 23.23 and 11.79 % short until
//! the edge was also searched there; `tuning::smoothed_edge_windows`), members the
//! densification fixed before, and one typical draw per plant. The
//! wider family is the example `search_family` (docs/search_family.md gives the measured
//! gaps); members at 3 000 points cost too much here.
//!
//! Reference: the exhaustive search of [`super::frf_family::reference_report`] on the
//! coarser CI grid (8×80×60 of the tuner's box judged by the tuner's own objective, plus
//! the edge at 32 points per spacing of the data and both sides of its phase events at
//! three offsets, every feasible grid point, edge local maximum and event point within 3 %
//! of the grid's best polished by a compass search, every distinct end by rotating bases
//! from 8 grid steps), computed by the example `search_family` and cached in
//! `docs/search_family_references_ci.txt` (a member costs 1–110 s; the test
//! `cached_references_are_the_reference_of_today` recomputes two of them). The issue's
//! bound: the tuner within [`GAP_PCT`] of it on every member, and the reference never
//! beaten by more than [`REFERENCE_SLACK_PCT`] (else it would be too coarse to judge).

use super::frf_family::{measure_with, reference_report, Member, Plant, REFERENCE_GRID_CI};

/// The cached reference of a member (docs/search_family_references_ci.txt, written by
/// the example `search_family` with `SEARCH_FAMILY_GRID=ci`): its value (Hz).
fn cached_reference(m: &Member) -> f64 {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("docs/search_family_references_ci.txt");
    let text = std::fs::read_to_string(&path).expect("the cached references");
    let key = format!("{} {} {} {}", m.plant.name(), m.points, m.noise, m.draw);
    let line = text
        .lines()
        .find(|l| l.split('|').next() == Some(key.as_str()))
        .unwrap_or_else(|| panic!("{key}: not cached"));
    line.split('|').nth(1).unwrap().parse().unwrap()
}

/// The cache holds today's reference: on two members (one per plant, 400 points) the
/// reference recomputed here is the cached value to 1e-9 relative. A change of the
/// reference's code that moves its value fails here until the cache is recomputed.
#[test]
fn cached_references_are_the_reference_of_today() {
    for m in [
        Member::of(Plant::P621, 400, 0.02, 1),
        Member::of(Plant::VoiceCoil, 400, 0.005, 0),
    ] {
        let cached = cached_reference(&m);
        let now = reference_report(&m.problem(), REFERENCE_GRID_CI).best.0;
        assert!(
            (now - cached).abs() <= 1e-9 * cached,
            "{m:?}: recomputed {now} Hz, cached {cached} Hz"
        );
    }
}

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
        (Plant::P621, 800, 0.02, 16),
        (Plant::P621, 1500, 0.02, 18),
        (Plant::VoiceCoil, 800, 0.02, 8),
        (Plant::P621, 1500, 0.02, 8),
        (Plant::VoiceCoil, 1500, 0.02, 14),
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
        let r = measure_with(m, |_| (cached_reference(m), (0.0, 0.0, 0.0)));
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

/// The members of the phase-event tests, each with its number of points and the edge's
/// range in `ln ff` (±0.3 around its optimum): P-621 at 800 points, 2 %, draw 16, whose
/// optimum is an island 3.7e-4 wide in `ln ff` that opens at such an event, and the voice
/// coil at 1 500 points, 2 %, draw 0.
fn event_members() -> Vec<(usize, resetshape_app::config::Problem, (f64, f64))> {
    [
        (Plant::P621, 800, 16, 4074.81f64),
        (Plant::VoiceCoil, 1500, 0, 6535.0),
    ]
    .into_iter()
    .map(|(plant, points, draw, ff_hz)| {
        let p = Member {
            plant,
            points,
            noise: 0.02,
            draw,
        }
        .problem();
        (points, p, (ff_hz.ln() - 0.3, ff_hz.ln() + 0.3))
    })
    .collect()
}

/// The tuner's phase events (`Search::phase_events`: the loop's unwrapped phase at each
/// measured frequency, bracketed every 0.01 in `ln ff`, bisected to 1e-12) against the
/// reference's own computation (`frf_family::edge_phase_events`: the phase modulo 360° from
/// the public responses, bracketed every 0.005, bisected to 1e-13) on the edge around
/// each member's optimum: the same events, one to one, within 1e-9 in `ln ff`, on the
/// members of [`event_members`].
#[test]
fn phase_events_agree_with_an_independent_computation() {
    use super::frf_family::{edge_phase_events, with_search};
    for (points, p, range) in event_members() {
        let tuner = with_search(&p, |search, settings| {
            search.phase_events(settings.gamma_min(), 1e-9, &[range])
        });
        let reference = with_search(&p, |_, settings| edge_phase_events(&p, settings, range));
        assert!(tuner.len() > 10, "{} events", tuner.len());
        assert_eq!(tuner.len(), reference.len(), "{points} points");
        for (a, b) in tuner.iter().zip(&reference) {
            assert!((a - b).abs() <= 1e-9, "{points} points: {a} against {b}");
        }
    }
}

/// The tuner's edge candidates come from the band splits among the phase events
/// (`Search::band_split_events`: the measured frequency an extremum of the loop's phase
/// among its neighbours). Reference, counted from the public responses: the number of
/// crossings of the bound by the loop's phase (unwrapped along the measured frequencies,
/// each frequency's phase the `arg` of the CgLp's response times the data's) changes
/// between 1e-8 before and 1e-8 after an event in `ln ff` exactly when it is a split
/// (through a monotone stretch a crossing only moves to the next interval). On the members
/// of [`event_members`], events within 1e-7 of another left out; both kinds must occur.
#[test]
fn band_splits_are_the_events_where_the_bounds_crossings_change() {
    use super::frf_family::with_search;
    use resetshape::design::cglp::Cglp;
    use resetshape::lti::frf::unwrap_near;
    for (points, p, range) in event_members() {
        let (all, splits, gamma, nu) = with_search(&p, |search, settings| {
            (
                search.phase_events(settings.gamma_min(), 1e-9, &[range]),
                search.band_split_events(settings.gamma_min(), 1e-9, &[range]),
                settings.gamma_min(),
                settings.nu(),
            )
        });
        let w = p.analysis.grid().omega();
        let shape = p.linear_shape();
        let knots = shape.measured_omega(w[0], w[w.len() - 1]);
        let linear: Vec<_> = knots.iter().map(|&k| shape.response(k)).collect();
        let levels = [p.requirements.pm_min_deg(), p.requirements.pm_max_deg()]
            .map(|pm| (pm - 180.0).to_radians());
        // The crossings of each bound by the loop's phase over the measured frequencies.
        let crossings = |s: f64| -> [usize; 2] {
            let ff = s.exp();
            let c = Cglp::new(nu * ff * 1e-9f64.exp(), ff, gamma, None)
                .and_then(|c| c.chain())
                .unwrap();
            let mut phase = Vec::with_capacity(knots.len());
            for (&k, &lin) in knots.iter().zip(&linear) {
                let raw = (c.response(k) * lin).arg();
                let prev = phase.last().copied().unwrap_or(shape.continuous_phase(k));
                phase.push(unwrap_near(raw, prev));
            }
            levels.map(|level| {
                phase
                    .windows(2)
                    .filter(|p| (p[0] - level).signum() != (p[1] - level).signum())
                    .count()
            })
        };
        let (mut kept, mut dropped) = (0, 0);
        for (i, &e) in all.iter().enumerate() {
            let near = |j: usize| all.get(j).is_some_and(|&o| (o - e).abs() < 1e-7);
            if (i > 0 && near(i - 1)) || near(i + 1) {
                continue;
            }
            let changes = crossings(e - 1e-8) != crossings(e + 1e-8);
            let split = splits.contains(&e);
            assert_eq!(split, changes, "{points} points: the event at ln ff = {e}");
            if split {
                kept += 1;
            } else {
                dropped += 1;
            }
        }
        assert!(
            kept > 0 && dropped > 0,
            "{points} points: {kept} kept, {dropped} dropped"
        );
        eprintln!("{points} points: {kept} splits, {dropped} other events");
    }
}

/// Reference: the separate calls. The search along the edge takes a point's bound and its
/// check from one sampling of its loop (`Search::objective_with_bound`); on three members
/// (both plants, 400 to 1 500 points), at 300 points of the edge around the tuner's region
/// and 300 off it (γ up to 0.5, fr/(ν ff) up to 1.5, ff over 2–7 kHz), both values are
/// those of `objective_upper_bound` and `objective`, to the bit, feasible or not.
#[test]
fn one_sampling_gives_the_bound_and_the_objective_of_the_separate_calls() {
    use super::frf_family::with_search;
    for (plant, points, noise, draw) in [
        (Plant::P621, 400, 0.02, 3),
        (Plant::VoiceCoil, 1500, 0.01, 2),
        (Plant::P621, 800, 0.02, 16),
        (Plant::P621, 1500, 0.02, 18),
        (Plant::VoiceCoil, 800, 0.02, 8),
    ] {
        let p = Member::of(plant, points, noise, draw).problem();
        with_search(&p, |search, settings| {
            let (gm, nu) = (settings.gamma_min(), settings.nu());
            let (mut feasible, mut bounded) = (0, 0);
            for i in 0..600 {
                let t = f64::from(i % 300) / 299.0;
                let ff = 2000.0 * 3.5f64.powf(t);
                let (gamma, ratio) = if i < 300 {
                    (gm, 1.0)
                } else {
                    (
                        gm + 0.2 * ((7 * i) % 11) as f64 / 10.0,
                        1.0 + 0.5 * ((3 * i) % 7) as f64 / 6.0,
                    )
                };
                let fr = ratio * nu * ff;
                let (b, v) = search.objective_with_bound(gamma, fr, ff);
                let (b_ref, v_ref) = (
                    search.objective_upper_bound(gamma, fr, ff),
                    search.objective(gamma, fr, ff),
                );
                assert_eq!(
                    b.map(f64::to_bits),
                    b_ref.map(f64::to_bits),
                    "{points} pts γ {gamma} fr {fr} ff {ff}"
                );
                assert_eq!(
                    v.map(f64::to_bits),
                    v_ref.map(f64::to_bits),
                    "{points} pts γ {gamma} fr {fr} ff {ff}"
                );
                feasible += usize::from(v.is_some());
                bounded += usize::from(b.is_some() && v.is_none());
            }
            // Both kinds of point occur, so both paths are compared.
            assert!(
                feasible > 10 && bounded > 10,
                "{points} pts: {feasible} feasible, {bounded} bounded only"
            );
        });
    }
}

/// Reference: the exhaustive references of the 3 000-point members, cached in
/// `docs/search_family_references_ci.txt` by the example `search_family` (the same
/// `frf_family::reference_report` on `REFERENCE_GRID_CI` as the tests above, but with the
/// phase events at the three offsets of `frf_family::REFERENCE_EVENT_OFFSETS`;
/// docs/search_family.md). On the members at 2 % noise of both plants, draws 0–2, 4 and 14,
/// the tuner is within the 0.1 % of them. Among them: P-621, draw 1,
/// whose optimum is an island on the edge 0.73 in ln ff from the tuner's best basin, next
/// to a multi-start optimum on the edge 0.04 % below the best (4.83 % short until the edge
/// was searched around every multi-start optimum on it as well); P-621, draw 4, whose
/// optimum is an island on the edge 1.6e-6 wide in ln ff beginning at a phase event (6.10 %
/// short while the event's candidates lay 1e-3 of the data's spacing from it, outside the
/// island; `PHASE_EVENT_OFFSET` in design/tuning.rs); P-621, draw 14, whose optimum is an
/// island on the edge at ff 4.79 kHz, 0.11 in ln ff beyond the windows around the search's
/// centres, where the smoothed objective (287.7 Hz at its best on the edge) beat the best
/// value found (228.95 Hz): 8.64 % short until the edge was searched there as well
/// (`smoothed_edge_windows`).
#[test]
fn tuner_reaches_the_cached_references_at_3000_points() {
    let mut failures = Vec::new();
    for plant in [Plant::P621, Plant::VoiceCoil] {
        for draw in [0, 1, 2, 4, 14] {
            let m = Member::of(plant, 3000, 0.02, draw);
            let key = format!("{} 3000 0.02 {draw}", plant.name());
            let reference = cached_reference(&m);
            let r = measure_with(&m, |_| (reference, (0.0, 0.0, 0.0)));
            eprintln!(
                "{key}: tuner {:.4} Hz, reference {:.4} Hz, gap {:+.4} %",
                r.tuner_hz, r.reference_hz, r.gap_pct
            );
            if !(r.gap_pct <= GAP_PCT && r.gap_pct >= -REFERENCE_SLACK_PCT) {
                failures.push((key, r.tuner_hz, reference));
            }
        }
    }
    assert!(failures.is_empty(), "{failures:?}");
}
