//! The shaped tuner on measured P-621 FRFs (issue 30, item 3): its search through the
//! data's fitted model reaches the result it has on the rational model.

use super::frf_family::{Member, Plant};
use resetshape::closed_loop::block::{Block, Chain};
use resetshape::design::tuning::KpOnDataReport;
use resetshape::lti::vector_fit::{fit, FitOptions};
use resetshape::progress::NoProgress;
use resetshape_app::config::{Config, Problem, P621_SHAPED_TOML};
use std::path::Path;
use std::time::Instant;

/// `configs/p621_shaped.toml` with its plant replaced by `plant_toml` (a `[plant]` table).
fn shaped_on(plant_toml: &str) -> Problem {
    let text = P621_SHAPED_TOML;
    let start = text.find("[plant]").unwrap();
    let end = text.find("[uncertainty]").unwrap();
    let text = format!("{}{}\n{}", &text[..start], plant_toml, &text[end..]);
    Config::from_toml(&text, "p621-shaped-frf")
        .unwrap()
        .problem(Path::new(env!("CARGO_MANIFEST_DIR")))
        .unwrap()
}

/// The shaped problem on the noisy FRF of `data/`.
fn shaped_on_data() -> Problem {
    shaped_on("[plant]\nkind = \"frf\"\npath = \"data/p621_frf_noisy.csv\"\n")
}

/// The shaped problem on a family member's FRF (its fit attached as the app does).
fn shaped_on_member(m: &Member) -> Problem {
    let mut p = shaped_on_data();
    let Block::Measured(frf) = m.problem().plant.blocks.remove(0) else {
        panic!("a measured member")
    };
    let model = fit(&frf, &FitOptions::default()).unwrap();
    eprintln!(
        "  fit order {}, RMS {:.3} %",
        model.order(),
        model.rms_error_pct()
    );
    p.plant = Chain::new(vec![Block::Measured(frf.with_model(model))]);
    p
}

/// `(fc(1) Hz, γ, seconds)` of the shaped design of `p`.
fn shaped_fc1(p: &Problem) -> (f64, f64, f64) {
    let t = Instant::now();
    let r = resetshape_app::design::design(p, &NoProgress).unwrap();
    let s = t.elapsed().as_secs_f64();
    let c = r.cglp.as_ref().unwrap();
    eprintln!(
        "  PM over κ {:.3}–{:.3}°, robust {}",
        c.sweep.pm_deg_min_over_kappa, c.sweep.pm_deg_max_over_kappa, c.sweep.robust
    );
    if let Some(f) = &c.shape_from_fit {
        eprintln!("  {}", resetshape_app::text::shape_from_fit_text(f));
        // KP on the data: the design shown keeps the data's band wherever the data
        // admit a KP near the fit's.
        if f.kp != KpOnDataReport::NotRobustOnData {
            assert!(c.sweep.robust, "{:?}", c.sweep.worst_violation);
        }
    }
    (c.sweep.fc_hz.nominal, c.params.gamma(), s)
}

/// The bound: the shaped tuner on a measured FRF within 1 % of its result on the
/// rational model.
const GAP_PCT: f64 = 1.0;

#[test]
fn shaped_tuner_on_noisy_frfs_reaches_its_model_result() {
    // Reference: the shaped tuner on the rational P-621 model (configs/p621_shaped.toml),
    // a different plant input. Members: the noisy FRF of data/ (800 points) and six draws
    // of 1 % noise at 800 and 1500 points (tests/it/frf_family.rs, seeded). The worst gap
    // is reported and bounded, not the best.
    let model = shaped_on(
        "[plant]\nkind = \"piezo\"\nke = 10.0\nfe_hz = 935.0\nkm = 0.4986\nfm_hz = 747.0\nzeta_m = 0.0089\n",
    );
    let (f0, g0, s0) = shaped_fc1(&model);
    eprintln!("model: fc(1) {f0:.3} Hz, gamma {g0:.4}, {s0:.1} s");
    // CI runs two draws: 800 points draw 0 (+0.362 %, the one whose KP the data move,
    // −0.164 %) and 1500 points draw 1 (+0.693 %, the worst of the full run: docs/method.md
    // §6.1); the noisy FRF of data/ is the vector_fit test's. RESETSHAPE_SHAPED_FIT_ALL=1
    // runs the FRF and all six draws (about 3 min).
    let all = std::env::var_os("RESETSHAPE_SHAPED_FIT_ALL").is_some();
    let mut members = Vec::new();
    if all {
        members.push(("data/p621_frf_noisy.csv".to_string(), shaped_on_data()));
    }
    for points in [800, 1500] {
        for draw in 0..3 {
            if !all && (points, draw) != (800, 0) && (points, draw) != (1500, 1) {
                continue;
            }
            let m = Member {
                plant: Plant::P621,
                points,
                noise: 0.01,
                draw,
            };
            members.push((
                format!("{points} points, draw {draw}"),
                shaped_on_member(&m),
            ));
        }
    }
    let mut worst: f64 = 0.0;
    for (name, p) in &members {
        let (f, g, s) = shaped_fc1(p);
        let gap = 100.0 * (f / f0 - 1.0);
        eprintln!("{name}: fc(1) {f:.3} Hz, gamma {g:.4}, {s:.1} s, gap {gap:+.3} %");
        worst = worst.max(gap.abs());
    }
    eprintln!("worst |gap| {worst:.3} % over {} members", members.len());
    assert!(worst <= GAP_PCT, "worst gap {worst:.3} % > {GAP_PCT} %");
}

#[test]
fn shaped_tuner_over_a_duplicated_member_is_the_single_plant_shaped_tuner() {
    // Reference: the single-plant shaped tuner (`kind = "frf"`, no members) on the noisy
    // FRF of data/. A set of that file twice scores every candidate over both members'
    // fitted loops (`Search::with_members`); with identical members the set's KP is the
    // member's KP* and every check the single plant's, so the optimum must be the same
    // point (to 1e-12 relative).
    let one = shaped_on_data();
    let two = shaped_on(
        "[plant]\nkind = \"frf_set\"\npaths = [\"data/p621_frf_noisy.csv\", \"data/p621_frf_noisy.csv\"]\n",
    );
    assert_eq!(two.plant_set.len(), 2);
    let got: Vec<[f64; 4]> = [one, two]
        .iter()
        .map(|p| {
            let r = resetshape_app::design::design(p, &NoProgress).unwrap();
            let c = r.cglp.unwrap();
            [
                c.params.gamma(),
                c.params.fr_hz(),
                c.params.ff_hz(),
                c.sweep.kp,
            ]
        })
        .collect();
    eprintln!("single {:?}, set of two {:?}", got[0], got[1]);
    for (a, b) in got[0].iter().zip(&got[1]) {
        assert!((a - b).abs() <= 1e-12 * a.abs(), "{a} vs {b}");
    }
}
