//! The tuner's search on rough data: the P-621 problem with the plant given as a SYNTHETIC
//! measured FRF with 1 % RMS complex noise (`data/p621_frf_noisy.csv`,
//! `configs/p621_frf_noisy.toml`; generator `examples/synthetic_frf.rs`).
//!
//! Reference: an exhaustive search of the same box — a dense full-factorial grid of
//! (γ, ff, fr/(ν ff)), every point judged by the tuner's own objective, the best points
//! polished by a compass search — and the winner re-checked by Proposition 1 on the full
//! analysis grid with its 201-point κ grid (the definition of "robust" that `design`
//! prints). The bound: the tuner within 0.1 % of that reference.

use rayon::prelude::*;
use resetshape::design::cglp::Cglp;
use resetshape::design::objective::{Search, SEARCH_POINTS};
use resetshape::design::proposition1::proposition1;
use resetshape::numerics::pattern_search::compass;
use resetshape::progress::NoProgress;
use resetshape_app::config::{CglpRequest, Config};
use std::path::Path;

#[test]
fn noisy_frf_tuning_reaches_the_exhaustive_optimum() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let cfg = Config::from_file(&root.join("configs/p621_frf_noisy.toml")).unwrap();
    let p = cfg.problem(&root.join("configs")).unwrap();
    let Some(CglpRequest::Optimize(settings)) = p.cglp else {
        panic!("the config tunes the CgLp")
    };
    let (shape, _, fc) = crate::frf_family::setup(&p);
    let t = crate::frf_family::tune_with(&p, &shape, &settings, fc);
    assert!(t.sweep.robust);
    let search = Search::new(
        &shape,
        &p.requirements,
        &p.analysis,
        &settings,
        fc,
        SEARCH_POINTS,
    )
    .unwrap();
    let (n_g, n_f, n_r) = (8, 80, 60);
    let nu = settings.nu();
    let pts: Vec<(f64, f64, f64)> = (0..n_g)
        .flat_map(|i| (0..n_f).flat_map(move |j| (0..n_r).map(move |k| (i, j, k))))
        .map(|(i, j, k)| {
            let gamma =
                settings.gamma_min() + (1.0 - settings.gamma_min()) * i as f64 / (n_g - 1) as f64;
            let ff = settings.ff_min_hz()
                * (settings.ff_max_hz() / settings.ff_min_hz()).powf(j as f64 / (n_f - 1) as f64)
                * (1.0 - 1e-9);
            let fr = nu * ff * (1.0 / nu).powf(k as f64 / (n_r - 1) as f64) * (1.0 + 1e-9);
            (gamma, fr, ff)
        })
        .collect();
    let mut scored: Vec<((f64, f64, f64), f64)> = pts
        .par_iter()
        .filter_map(|&(g, fr, ff)| search.objective(g, fr, ff).map(|s| ((g, fr, ff), s)))
        .collect();
    scored.sort_by(|a, b| b.1.total_cmp(&a.1));
    // Polish the 40 best grid points by compass search from the grid step down to 1e-4 of
    // it, in the tuner's coordinates (γ, ln ff, ln(fr/(ν ff))).
    let step = [
        (1.0 - settings.gamma_min()) / (n_g - 1) as f64,
        (settings.ff_max_hz() / settings.ff_min_hz()).ln() / (n_f - 1) as f64,
        (1.0 / nu).ln() / (n_r - 1) as f64,
    ];
    let lo = [settings.gamma_min(), settings.ff_min_hz().ln(), 1e-9];
    let hi = [1.0, settings.ff_max_hz().ln() - 1e-9, (1.0 / nu).ln()];
    let f = |x: &[f64; 3]| {
        let ff = x[1].exp();
        search.objective(x[0], nu * ff * x[2].exp(), ff)
    };
    let polished: Vec<([f64; 3], f64)> = scored
        .par_iter()
        .take(40)
        .map(|&((g, fr, ff), s)| {
            let x0 = [g, ff.ln(), (fr / (nu * ff)).ln()];
            let mut n = 0;
            compass(&f, x0, s, lo, hi, step, 1e-4, &mut n)
        })
        .collect();
    let (xb, fb) = polished
        .iter()
        .copied()
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap();
    let best = ((xb[0], nu * xb[1].exp() * xb[2].exp(), xb[1].exp()), fb);
    let cglp = Cglp::new(best.0 .1, best.0 .2, best.0 .0, None).unwrap();
    let check = proposition1(
        &cglp.chain().unwrap().then(&shape),
        &p.requirements,
        &p.analysis,
    )
    .unwrap();
    eprintln!(
        "noisy FRF: tuner {:.3} Hz ({} evaluations); exhaustive grid best {:.3} Hz at {:?} (robust on the full grid: {}, fc {:.3})",
        t.sweep.fc_hz.nominal, t.evaluations, best.1, best.0, check.sweep.robust, check.sweep.fc_hz.nominal
    );
    assert!(
        check.sweep.robust,
        "the reference optimum must be robust on the full grid"
    );
    assert!(t.sweep.robust);
    assert!(
        t.sweep.fc_hz.nominal >= best.1 * (1.0 - 1e-3),
        "tuner {} vs exhaustive {}",
        t.sweep.fc_hz.nominal,
        best.1
    );
}

/// Nyquist on noisy data: the open-loop integrators are counted from the low-frequency
/// slope, fitted over half a decade (a two-point slope with 1 % noise miscounted them and
/// declared the loops unstable). Reference: the same designs on the noise-free rational
/// model, whose closed-loop poles are all in the left half-plane.
#[test]
fn loops_on_the_noisy_frf_are_stable_as_on_the_model() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let cfg = Config::from_file(&root.join("configs/p621_frf_noisy.toml")).unwrap();
    let p = cfg.problem(&root.join("configs")).unwrap();
    let r = resetshape_app::design::design(&p, &NoProgress).unwrap();
    let model = Config::from_toml(resetshape_app::config::P621_TUNED_TOML, "tuned")
        .unwrap()
        .problem(Path::new("."))
        .unwrap();
    let m = resetshape_app::design::design(&model, &NoProgress).unwrap();
    for (name, on_frf, on_model) in [
        ("linear", &r.linear.stability, &m.linear.stability),
        (
            "cglp",
            &r.cglp.as_ref().unwrap().stability,
            &m.cglp.as_ref().unwrap().stability,
        ),
    ] {
        let (f, mo) = (on_frf.as_ref().unwrap(), on_model.as_ref().unwrap());
        assert!(mo.base_linear_stable, "{name} on the model");
        assert!(mo.worst_pole.is_some_and(|p| p.re_rad_s < 0.0));
        assert!(
            f.base_linear_stable,
            "{name} on the noisy FRF: {:?}",
            f.per_kappa[0]
        );
    }
}
