//! Issue 29 items 1–3: the design for the target (`[implementation]`), Tustin pre-warped at
//! the controller's notch by default, and `export` refusing an unsafe controller.
//!
//! References: the design for the target against the export's own sampled-loop check (a
//! second computation of the exported controller's loop) and against python-control's
//! discrete loop (`tests/reference/sampled_margins.py`: the controller's blocks sampled
//! by `control.sample_system`, the plant by ZOH, the cross-overs by brentq); the
//! pre-warping against the measurement with `--prewarp-hz 747` (5 resets).

use std::path::Path;

use resetshape::closed_loop::reset_loop::ResetLoop;
use resetshape::progress::NoProgress;
use resetshape::simulation::discrete::Discretisation;
use resetshape_app::commands::{
    run_export_from, run_simulate_from, ConfigSource, ExportFormat, ExportOutcome, ExportRequest,
    ExportedLoop, SimulateRequest,
};
use resetshape_app::config::{Config, Problem, P621_TARGET_TOML, P621_TOML, P621_TUNED_TOML};
use resetshape_app::design::design;

use crate::common::run_reference;

fn problem(toml: &str) -> Problem {
    Config::from_toml(toml, "test")
        .unwrap()
        .problem(Path::new("."))
        .unwrap()
}

fn source(text: &str) -> ConfigSource<'_> {
    ConfigSource::Text {
        text,
        origin: "test",
        base_dir: Path::new("."),
    }
}

fn request<'a>(out: &'a Path, fs_hz: Option<f64>, allow: bool) -> ExportRequest<'a> {
    ExportRequest {
        config: None,
        out_dir: out,
        fs_hz,
        discretisation: None,
        prewarp_hz: None,
        controller: ExportedLoop::Cglp,
        formats: Some(vec![ExportFormat::Json]),
        precision: resetshape::export::Precision::F64,
        prefix: "resetshape",
        safe_output: None,
        reset_band: 0.0,
        pm_tolerance_deg: 0.0,
        allow_outside_band: allow,
        text: Default::default(),
    }
}

fn export(text: &str, req: &ExportRequest<'_>) -> resetshape::Result<ExportOutcome> {
    run_export_from(req, &source(text), &NoProgress)
}

/// Acceptance of item 1: with `[implementation] fs_hz = 20000` and one sample of delay,
/// the default P-621 CgLp's export keeps the sampled PM band inside 60–71° at every κ, and
/// the band the export's check finds for the exported controller is the one `design`
/// reports for the target (the same loop computed twice: KP found by Proposition 1 on
/// `shape · F`, then `F` rebuilt from the controller realised with that KP).
#[test]
fn export_of_the_target_design_keeps_the_band_design_reports() {
    let report = design(&problem(P621_TARGET_TOML), &NoProgress).unwrap();
    let t = report.implementation.as_ref().expect("[implementation]");
    let c = t.cglp.as_ref().unwrap();
    assert_eq!(t.fs_hz, 20_000.0);
    assert!(t.computational_delay);
    assert_eq!(c.kp_from, "proposition1_sampled");
    assert!(c.prewarp_default);
    assert!((c.prewarp_hz.unwrap() - 747.0).abs() < 1e-9);
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("ctrl");
    let o = export(P621_TARGET_TOML, &request(&out, None, false)).unwrap();
    let s = &o.sampled_loop;
    eprintln!(
        "target design: KP {} (continuous {}), sampled PM {:.4}–{:.4}°, fc {:.3} / {:.3} Hz",
        o.sampled_loop_kp,
        o.continuous_kp,
        s.pm_deg_min_over_kappa,
        s.pm_deg_max_over_kappa,
        s.fc_hz.nominal,
        s.fc_hz.worst
    );
    assert!(o.designed_for_target && s.robust && o.unsafe_reason.is_none());
    assert!(s.pm_deg_min_over_kappa >= 60.0 - 1e-6 && s.pm_deg_max_over_kappa <= 71.0);
    assert_eq!(o.sampled_loop_kp, c.sweep.kp);
    // Rounding only: C_d/C of the controller realised with two KPs.
    for (a, b) in [
        (s.pm_deg_min_over_kappa, c.sweep.pm_deg_min_over_kappa),
        (s.pm_deg_max_over_kappa, c.sweep.pm_deg_max_over_kappa),
        (s.fc_hz.nominal, c.sweep.fc_hz.nominal),
        (s.fc_hz.worst, c.sweep.fc_hz.worst),
    ] {
        assert!((a - b).abs() < 1e-9 * b.abs(), "{a} vs {b}");
    }
    // The continuous design is kept beside it, unchanged (Table 2: KP 0.1645).
    let cg = report.cglp.as_ref().unwrap();
    assert!((cg.sweep.kp - 0.1645).abs() < 2e-4);
    assert!(c.sweep.kp < cg.sweep.kp);
}

/// The design for the target is the design of the sampled linear loop: the robust linear
/// loop's KP for the target at 20 kHz (Tustin pre-warped at 747 Hz, one sample of delay)
/// gives, in python-control's discrete loop, the cross-overs and margins `design` reports,
/// with PM(κ̄) = pm_min_deg = 60° (Proposition 1's edge).
#[test]
#[cfg_attr(
    not(resetshape_python),
    ignore = "needs the reference Python (numpy, scipy, python-control): set RESETSHAPE_PYTHON or create .venv as .ci/run does"
)]
fn target_design_matches_python_control_discrete_loop() {
    let p = problem(P621_TARGET_TOML);
    let report = design(&p, &NoProgress).unwrap();
    let t = report.implementation.unwrap();
    let l = &t.linear;
    let sys = ResetLoop::from_chains(l.sweep.kp, &p.linear, &p.plant).unwrap();
    let kbar = p.requirements.kappa_max();
    let input = serde_json::json!({
        "controller": [ss_json(&sys.pre), ss_json(&sys.reset_base()), ss_json(&sys.post)],
        "plant": ss_json(&sys.plant),
        "fs_hz": t.fs_hz,
        "method": "tustin",
        "prewarp_hz": l.prewarp_hz,
        "delay": true,
        "kappas": [1.0, kbar],
        "f_min_hz": 1.0,
        "f_max_hz": 0.45 * t.fs_hz,
        "points": 20000,
    });
    let r = run_reference("sampled_margins.py", &input);
    for (i, (fc, pm)) in [
        (l.sweep.fc_hz.nominal, l.sweep.pm_deg.nominal),
        (l.sweep.fc_hz.worst, l.sweep.pm_deg.worst),
    ]
    .into_iter()
    .enumerate()
    {
        let (fc_ref, pm_ref) = crate::common::sweep_fc_and_least_pm(&r["results"][i]);
        eprintln!("κ index {i}: fc {fc:.6} vs {fc_ref:.6} Hz, PM {pm:.6} vs {pm_ref:.6}°");
        // The tolerances of export.rs's sampled-margins test (F interpolated in ln ω
        // between 4000 points per decade).
        assert!((fc - fc_ref).abs() < 1e-5 * fc_ref, "fc {fc} vs {fc_ref}");
        assert!((pm - pm_ref).abs() < 5e-3, "PM {pm} vs {pm_ref}");
    }
    let (_, pm_kbar) = crate::common::sweep_fc_and_least_pm(&r["results"][1]);
    assert!((pm_kbar - 60.0).abs() < 5e-3, "PM(κ̄) {pm_kbar}");
}

fn ss_json(ss: &resetshape::lti::statespace::StateSpace) -> serde_json::Value {
    let n = ss.order();
    serde_json::json!({
        "a": (0..n).map(|i| (0..n).map(|j| ss.a[(i, j)]).collect::<Vec<f64>>()).collect::<Vec<_>>(),
        "b": ss.b.iter().copied().collect::<Vec<f64>>(),
        "c": ss.c.iter().copied().collect::<Vec<f64>>(),
        "d": ss.d,
    })
}

/// A key of `[implementation]` repeated in `[simulation]` is refused, naming it; a bad
/// value is named in its own section.
#[test]
fn implementation_keys_are_stated_once_and_named() {
    let err = |text: &str| {
        Config::from_toml(text, "test")
            .and_then(|c| c.problem(Path::new(".")))
            .unwrap_err()
            .to_string()
    };
    let twice = P621_TARGET_TOML.replace("[simulation] ", "[simulation]\nfs_hz = 10000.0\n#");
    let e = err(&twice);
    assert!(
        e.contains("simulation.fs_hz") && e.contains("implementation.fs_hz"),
        "{e}"
    );
    let bad = P621_TARGET_TOML.replace("fs_hz = 20000.0 ", "fs_hz = -5.0 ");
    let e = err(&bad);
    assert!(e.contains("implementation.fs_hz"), "{e}");
    let bad = P621_TARGET_TOML.replace("# prewarp_hz = 747.0 ", "prewarp_hz = 15000.0 #");
    let e = err(&bad);
    assert!(e.contains("prewarp_hz"), "{e}");
}

/// Item 2, the regression: plain Tustin moved the notch off the 747 Hz resonance
/// and the sampled CgLp step at 20 kHz rang at 748 Hz with 27–37 resets; pre-warped at
/// 747 Hz it reset 5 times. By default the notch now sets the pre-warping: the default
/// run resets exactly as the one pre-warped at 747 Hz by hand (5 / 7 / 12 at κ = 1 / 1.3 /
/// κ̄), at most half as often as Tustin pre-warped at 1 Hz — plain Tustin to 1e-8 at the
/// notch (tan(πf/fs)/(πf/fs) − 1 at 1 Hz), which reproduces the 27–37 resets.
#[test]
fn tustin_is_prewarped_at_the_notch_by_default() {
    let step_only = |t: &str| {
        t.replace(
            "[[simulation.references]]\nkind = \"sine\"\namplitude = 1.0\nf_hz = 100.0\n",
            "",
        )
    };
    let default = step_only(P621_TOML);
    let by_hand = default.replace("[simulation] ", "[simulation]\nprewarp_hz = 747.0\n#");
    assert!(by_hand.contains("prewarp_hz = 747.0\n"));
    let run = |text: &str| {
        run_simulate_from(
            &SimulateRequest {
                fs_hz: Some(20_000.0),
                ..Default::default()
            },
            &source(text),
        )
        .unwrap()
    };
    let plain = default.replace("[simulation] ", "[simulation]\nprewarp_hz = 1.0\n#");
    let (a, b, c) = (run(&default), run(&by_hand), run(&plain));
    assert_eq!(a.default_prewarp_hz.map(|f| f.round()), Some(747.0));
    assert_eq!(b.default_prewarp_hz, None);
    let mut n = 0;
    for ((x, y), z) in a.cases.iter().zip(&b.cases).zip(&c.cases) {
        if x.controller != "cglp" {
            continue;
        }
        eprintln!(
            "κ {}: {} resets by default, {} pre-warped at 747 Hz by hand, {} at 1 Hz",
            x.kappa, x.resets, y.resets, z.resets
        );
        assert_eq!(x.resets, y.resets, "κ {}", x.kappa);
        // The plain-Tustin count, 27–37; pre-warped, under half of it.
        assert!(
            (27..=37).contains(&z.resets),
            "κ {}: {} resets at 1 Hz",
            x.kappa,
            z.resets
        );
        assert!(
            2 * x.resets <= z.resets,
            "κ {}: {} resets",
            x.kappa,
            x.resets
        );
        n += 1;
    }
    assert_eq!(n, 3);
    // And the lightly damped pair is found where it is: the notch's zeros.
    let p = problem(P621_TOML);
    let f = resetshape::simulation::prewarp::lightly_damped_hz(&p.linear, 20_000.0).unwrap();
    assert!((f - 747.0).abs() < 1e-9, "{f}");
    let (d, defaulted) = resetshape::simulation::prewarp::with_default_prewarp(
        Discretisation::Tustin { prewarp_hz: None },
        &p.linear,
        20_000.0,
    );
    assert!(
        defaulted
            && d == Discretisation::Tustin {
                prewarp_hz: Some(f)
            }
    );
}

/// Item 3: an unstable sampled loop (ZOH at 20 kHz: PM −23.6°) and a rate below the
/// sampling-rate rule (2 kHz) are refused with exit 1's error, the κ, the PM and the
/// lowest rate, and nothing is written; with `--allow-outside-band` the files are written
/// and the outcome says why they are unsafe.
#[test]
fn export_refuses_an_unsafe_controller_unless_allowed() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("ctrl");
    let zoh = |allow| ExportRequest {
        discretisation: Some(resetshape_app::choice::DiscretisationKind::Zoh),
        ..request(&out, Some(20_000.0), allow)
    };
    let e = export(P621_TOML, &zoh(false)).unwrap_err().to_string();
    eprintln!("{e}");
    assert!(e.contains("not safe to export"), "{e}");
    assert!(e.contains("κ = 1.6165: PM -23.61°"), "{e}");
    assert!(
        e.contains("unstable") && e.contains("--allow-outside-band"),
        "{e}"
    );
    assert!(!out.exists());
    let e = export(P621_TOML, &request(&out, Some(2000.0), false))
        .unwrap_err()
        .to_string();
    eprintln!("{e}");
    assert!(
        e.contains("2000 Hz is too low") && e.contains("unstable"),
        "{e}"
    );
    assert!(!out.exists());
    // The default continuous design at 20 kHz leaves the band too (PM 55.91° at κ̄):
    // refused, with the rate from which a design for the target keeps it.
    let e = export(P621_TOML, &request(&out, Some(20_000.0), false))
        .unwrap_err()
        .to_string();
    assert!(e.contains("the band holds from"), "{e}");
    assert!(!out.exists());
    for req in [zoh(true), request(&out, Some(2000.0), true)] {
        let o = export(P621_TOML, &req).unwrap();
        assert!(o.unsafe_reason.is_some() && !o.sampled_loop.robust);
        assert!(out.join("controller.json").exists() && out.join("sampled_loop.json").exists());
        let text = resetshape_app::text::export_text(&o);
        assert!(text.contains("written with --allow-outside-band"), "{text}");
        std::fs::remove_dir_all(&out).unwrap();
    }
}

/// The exported CgLp of the default (continuous) design, realised with `kp`: the
/// controller blocks and the plant for the Python references.
fn cglp_loop_json(p: &Problem, kp: f64) -> (serde_json::Value, serde_json::Value) {
    let report = design(p, &NoProgress).unwrap();
    let chain = report
        .cglp
        .as_ref()
        .unwrap()
        .params
        .chain()
        .unwrap()
        .then(&p.linear);
    let sys = ResetLoop::from_chains(kp, &chain, &p.plant).unwrap();
    (
        serde_json::json!([
            ss_json(&sys.pre),
            ss_json(&sys.reset_base()),
            ss_json(&sys.post)
        ]),
        ss_json(&sys.plant),
    )
}

/// Item 3, the stability test: `export --fs-hz 2000` and `--discretization zoh` at 20 kHz
/// of the default design are refused as unstable, with the reason (a pole of the discrete
/// base-linear closed loop outside the unit circle), and at 20 kHz Tustin as "band lost"
/// (stable at every κ, PM 55.9° at κ̄). Reference: python-control's discrete closed loop
/// (`tests/reference/sampled_poles.py`: the controller blocks sampled by
/// `control.sample_system`, the plant by scipy's ZOH, `control.feedback`, `control.poles`)
/// at κ = 1, the grid's middle and κ̄: the same verdict and the largest pole modulus to
/// 1e-6 (eigenvalues of a loop whose resonant pair the notch nearly cancels; measured:
/// equal to the 9 decimals printed).
#[test]
#[cfg_attr(
    not(resetshape_python),
    ignore = "needs the reference Python (numpy, scipy, python-control): set RESETSHAPE_PYTHON or create .venv as .ci/run does"
)]
fn export_refuses_unstable_and_band_lost_loops_by_their_poles() {
    let p = problem(P621_TOML);
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("ctrl");
    let cases = [
        (
            Some(resetshape_app::choice::DiscretisationKind::Zoh),
            20_000.0,
            false,
        ),
        (None, 2000.0, false),
        (None, 20_000.0, true),
    ];
    for (disc, fs, stable) in cases {
        let req = |allow| ExportRequest {
            discretisation: disc,
            ..request(&out, Some(fs), allow)
        };
        let e = export(P621_TOML, &req(false)).unwrap_err().to_string();
        eprintln!("{fs} Hz {disc:?}: {e}");
        assert!(e.contains("not safe to export"), "{e}");
        if stable {
            assert!(e.contains("band lost:") && !e.contains("unstable"), "{e}");
        } else {
            assert!(
                e.contains("unstable: the sampled loop at")
                    && e.contains("outside the unit circle"),
                "{e}"
            );
        }
        assert!(!out.exists());
        let o = export(P621_TOML, &req(true)).unwrap();
        std::fs::remove_dir_all(&out).unwrap();
        let st = &o.sampled_loop.stability;
        assert_eq!(st.stable, stable);
        let n = st.points.len();
        let picked = [&st.points[0], &st.points[n / 2], &st.points[n - 1]];
        let (controller, plant) = cglp_loop_json(&p, o.sampled_loop_kp);
        let input = serde_json::json!({
            "controller": controller,
            "plant": plant,
            "fs_hz": fs,
            "method": if disc.is_some() { "zoh" } else { "tustin" },
            "prewarp_hz": o.default_prewarp_hz,
            "delay": p.simulation.computational_delay(),
            "kappas": picked.iter().map(|q| q.kappa).collect::<Vec<_>>(),
        });
        let r = run_reference("sampled_poles.py", &input);
        for (q, rr) in picked.iter().zip(r["results"].as_array().unwrap()) {
            let rho = rr["pole_modulus_max"].as_f64().unwrap();
            eprintln!(
                "  κ {:.4}: max |z| {:.9} vs python-control {rho:.9}",
                q.kappa, q.pole_modulus_max
            );
            assert_eq!(q.stable, rr["stable"].as_bool().unwrap());
            assert!((q.pole_modulus_max - rho).abs() < 1e-6, "{q:?} vs {rho}");
        }
    }
}

/// Item 2: `prewarp_hz = 0` (and `--prewarp-hz 0`) is plain Tustin, and the output says
/// so. Reference: python-control's plain Tustin loop (`sampled_margins.py` with no
/// pre-warping) for the robust linear loop at 20 kHz: fc(1), fc(κ̄) and the least PM to
/// the tolerances of `target_design_matches_python_control_discrete_loop`.
#[test]
#[cfg_attr(
    not(resetshape_python),
    ignore = "needs the reference Python (numpy, scipy, python-control): set RESETSHAPE_PYTHON or create .venv as .ci/run does"
)]
fn prewarp_zero_is_plain_tustin() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("ctrl");
    let req = ExportRequest {
        prewarp_hz: Some(0.0),
        controller: ExportedLoop::RobustLinear,
        ..request(&out, Some(20_000.0), true)
    };
    let o = export(P621_TOML, &req).unwrap();
    assert!(o.plain_tustin && o.default_prewarp_hz.is_none());
    let text = resetshape_app::text::export_text(&o);
    assert!(text.contains("plain Tustin: no pre-warping"), "{text}");
    let p = problem(P621_TOML);
    let sys = ResetLoop::from_chains(o.sampled_loop_kp, &p.linear, &p.plant).unwrap();
    let input = serde_json::json!({
        "controller": [ss_json(&sys.pre), ss_json(&sys.reset_base()), ss_json(&sys.post)],
        "plant": ss_json(&sys.plant),
        "fs_hz": 20_000.0,
        "method": "tustin",
        "prewarp_hz": null,
        "delay": p.simulation.computational_delay(),
        "kappas": [1.0, p.requirements.kappa_max()],
        "f_min_hz": 1.0,
        "f_max_hz": 9000.0,
        "points": 20000,
    });
    let r = run_reference("sampled_margins.py", &input);
    let s = &o.sampled_loop;
    for (i, (fc, pm)) in [
        (s.fc_hz.nominal, s.pm_deg.nominal),
        (s.fc_hz.worst, s.pm_deg.worst),
    ]
    .into_iter()
    .enumerate()
    {
        let (fc_ref, pm_ref) = crate::common::sweep_fc_and_least_pm(&r["results"][i]);
        eprintln!("κ index {i}: fc {fc:.6} vs {fc_ref:.6} Hz, PM {pm:.6} vs {pm_ref:.6}°");
        assert!((fc - fc_ref).abs() < 1e-5 * fc_ref, "fc {fc} vs {fc_ref}");
        assert!((pm - pm_ref).abs() < 5e-3, "PM {pm} vs {pm_ref}");
    }
    // In [implementation]: accepted, and design says plain Tustin.
    let text = P621_TARGET_TOML.replace("# prewarp_hz = 747.0 ", "prewarp_hz = 0.0 #");
    assert_ne!(text, P621_TARGET_TOML);
    let report = design(&problem(&text), &NoProgress).unwrap();
    let t = report.implementation.as_ref().unwrap();
    assert_eq!(t.linear.prewarp_hz, Some(0.0));
    assert!(!t.linear.prewarp_default);
}

/// Item 1 for the tuners: `[cglp] mode = "optimize"` with `[implementation]` (20 kHz, one
/// sample of delay) is tuned on the sampled loop, so the tuned CgLp's sampled PM band is
/// inside 60–71° at every κ, where the continuous tuning sampled at 20 kHz leaves it
/// (55.9–68.4°, the issue) and so does its KP alone redesigned for the target. References:
/// the export's sampled-loop check of the exported controller (`F` rebuilt exactly on the
/// full analysis grid from the controller realised with the exported KP; the tuner saw
/// `F` interpolated on its own 100-point grid, as a delay `(d + ½)T` times a flat factor)
/// to 1e-3° against the band (the tuner's constraint is active on both ends), and the
/// poles of the exported loop (`stability`, checked against python-control in
/// `export_refuses_unstable_and_band_lost_loops_by_their_poles`).
#[test]
fn tuned_cglp_is_tuned_on_the_sampled_loop() {
    let text = format!(
        "{P621_TUNED_TOML}\n[implementation]\nfs_hz = 20000.0\ncomputational_delay = true\n"
    );
    let report = design(&problem(&text), &NoProgress).unwrap();
    let continuous = report.cglp.as_ref().unwrap();
    let t = report.implementation.as_ref().unwrap();
    let c = t.cglp.as_ref().unwrap();
    let tuned = c.tuned_for_target.expect("re-tuned for the target");
    eprintln!(
        "continuous: γ {} fr {:.3} ff {:.3} KP {:.6} fc {:.2}/{:.2}; target: γ {} fr {:.3} ff {:.3} KP {:.6} fc {:.2}/{:.2}, PM {:.4}–{:.4}°",
        continuous.params.gamma(), continuous.params.fr_hz(), continuous.params.ff_hz(),
        continuous.sweep.kp, continuous.sweep.fc_hz.nominal, continuous.sweep.fc_hz.worst,
        tuned.gamma(), tuned.fr_hz(), tuned.ff_hz(), c.sweep.kp,
        c.sweep.fc_hz.nominal, c.sweep.fc_hz.worst,
        c.sweep.pm_deg_min_over_kappa, c.sweep.pm_deg_max_over_kappa
    );
    assert!(c.sweep.pm_deg_min_over_kappa >= 60.0 - 1e-3);
    assert!(c.sweep.pm_deg_max_over_kappa <= 71.0 + 1e-3);
    assert!((tuned.fr_hz() - continuous.params.fr_hz()).abs() > 1.0);
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("ctrl");
    let o = export(&text, &request(&out, None, false)).unwrap();
    let s = &o.sampled_loop;
    eprintln!(
        "export: KP {:.6}, sampled PM {:.4}–{:.4}°, fc {:.3}/{:.3} Hz, max |z| {:.6}",
        o.sampled_loop_kp,
        s.pm_deg_min_over_kappa,
        s.pm_deg_max_over_kappa,
        s.fc_hz.nominal,
        s.fc_hz.worst,
        s.stability.pole_modulus_max
    );
    assert!(s.robust && s.stability.stable && o.unsafe_reason.is_none());
    assert!(
        o.description.contains(&format!("{:.4} Hz", tuned.fr_hz())),
        "{}",
        o.description
    );
    assert!((o.sampled_loop_kp - c.sweep.kp).abs() < 1e-9 * c.sweep.kp);
    // The continuous tuning, sampled at 20 kHz with its continuous KP, leaves the band.
    let cont = format!("{P621_TUNED_TOML}\n[simulation]\ncomputational_delay = true\n");
    let e = export(&cont, &request(&out, Some(20_000.0), false))
        .unwrap_err()
        .to_string();
    assert!(e.contains("band lost:"), "{e}");
}

#[test]
fn a_fixed_mode_on_the_unit_circle_is_reported_not_called_unstable() {
    // Closed form: mass-clegg's Clegg integrator and its parallel PI's integrator both
    // integrate v, so their difference is constant in the base-linear loop: one pole at
    // z = 1 at every κ that no feedback moves. It is reported (marginal_fixed_modes = 1) and
    // the verdict is on the other poles; the export is not refused for it.
    let text = resetshape_app::reset_config::MASS_CLEGG_TOML;
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("ctrl");
    let o = export(text, &request(&out, None, false)).unwrap();
    let st = &o.sampled_loop.stability;
    assert!(st.stable && st.unstable_kappas.is_empty());
    for p in &st.points {
        assert_eq!(p.marginal_fixed_modes, 1, "κ = {}", p.kappa);
        assert!(p.pole_modulus_max < 1.0, "κ = {}", p.kappa);
    }
    // The P-621 CgLp has no such mode.
    let out2 = tmp.path().join("ctrl2");
    let o = export(P621_TOML, &request(&out2, Some(20_000.0), true)).unwrap();
    assert!(o
        .sampled_loop
        .stability
        .points
        .iter()
        .all(|p| p.marginal_fixed_modes == 0));
}
