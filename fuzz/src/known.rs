//! The findings, each as a fixed case: the CI test runs every one and fails while any still
//! finds something (they are to be fixed before this branch merges). A case's label says
//! what it was found as (`K` known before the fuzz targets, `F` found by them);
//! `docs/fuzzing.md` lists them with what was observed and what is expected.

use crate::run::{Case, Entry, Naming, Role};
use crate::targets::{Corpus, VERIFY_1V};

/// The words of `line` as arguments (no argument of these cases holds a space).
fn args(line: &str) -> Vec<&str> {
    line.split_whitespace().collect()
}

/// `hysteresis gain` of the case's model at 1 V, JSON to a file.
const GAIN_1V: [&str; 7] = [
    "hysteresis",
    "gain",
    "model/m.json",
    "--amplitudes-v",
    "1",
    "--json",
    "out.json",
];

/// `export` of the case's configuration at 20 kHz into `ctrl`, then `extra`.
fn export_args<'a>(extra: &[&'a str]) -> Vec<&'a str> {
    let mut v = vec!["export", "cfg/c.toml", "--fs-hz", "20000", "--out", "ctrl"];
    v.extend_from_slice(extra);
    v
}

fn config(c: &Corpus, name: &str) -> String {
    c.configs
        .iter()
        .find(|(n, _)| n == name)
        .unwrap_or_else(|| panic!("no configuration {name}"))
        .1
        .clone()
}

/// The case with `cfg/c.toml` = `text`, the fitted PI model and the data files.
fn with_config(c: &Corpus, label: &str, args: &[&str], text: String) -> Case {
    Case::new("known", label, args)
        .with(Entry::file("cfg/c.toml", text, Role::Input))
        .with(Entry::file(
            "model/pi.json",
            c.models[0].1.clone(),
            Role::Input,
        ))
        .with(Entry::file(
            "data/p621_frf_noisy.csv",
            c.frf.clone(),
            Role::Input,
        ))
        .with(Entry::file(
            "data/p621_synthetic_loops.csv",
            c.loops.clone(),
            Role::Input,
        ))
}

/// `text` with its one `from` replaced by `to` (a case whose edit missed would test nothing).
fn replaced(text: &str, from: &str, to: &str) -> String {
    assert_eq!(
        text.matches(from).count(),
        1,
        "`{from}` once in the configuration"
    );
    text.replace(from, to)
}

fn names(case: Case, names: &[&str]) -> Case {
    case.names(names, None)
}

/// The FRF configuration of the data target on `csv` (a path relative to `cfg/`).
fn frf_config(c: &Corpus, csv: &str) -> String {
    let base = config(c, "p621");
    let start = base.find("[plant]").unwrap();
    let end = base.find("[uncertainty]").unwrap();
    format!(
        "{}[plant]\nkind = \"frf\"\ncsv = \"{csv}\"\n\n{}",
        &base[..start],
        &base[end..]
    )
}

/// The FRF data with every line transformed by `f` (header and comments kept).
fn frf_rows(c: &Corpus, f: impl Fn(f64, f64, f64) -> String) -> String {
    let text = String::from_utf8_lossy(&c.frf).into_owned();
    let mut out = String::new();
    for line in text.lines() {
        let v: Vec<f64> = line.split(',').filter_map(|s| s.parse().ok()).collect();
        if v.len() == 3 && line.starts_with(|ch: char| ch.is_ascii_digit()) {
            out.push_str(&f(v[0], v[1], v[2]));
        } else {
            out.push_str(line);
        }
        out.push('\n');
    }
    out
}

/// The loops with `u_v` and `y_um` transformed.
fn loops_rows(c: &Corpus, f: impl Fn(f64, f64) -> (f64, f64)) -> String {
    let text = String::from_utf8_lossy(&c.loops).into_owned();
    let mut out = String::new();
    for (i, line) in text.lines().enumerate() {
        let fields: Vec<&str> = line.split(',').collect();
        match (i, fields.as_slice()) {
            (0, _) => out.push_str(line),
            (_, &[t, u, y, range]) => {
                let (u, y) = f(u.parse().unwrap(), y.parse().unwrap());
                out.push_str(&format!("{t},{u:e},{y:e},{range}"));
            }
            _ => out.push_str(line),
        }
        out.push('\n');
    }
    out
}

fn model_case(label: &str, args: &[&str], model: serde_json::Value) -> Case {
    Case::new("known", label, args).with(Entry::file(
        "model/m.json",
        serde_json::to_string_pretty(&model).unwrap(),
        Role::Input,
    ))
}

fn bw_true(c: &Corpus) -> serde_json::Value {
    serde_json::from_str(&c.models[3].1).unwrap()
}

/// Every finding as a case.
pub fn cases(c: &Corpus) -> Vec<Case> {
    let p621 = config(c, "p621");
    let d = |s: &str| s.to_string();
    let mut v = Vec::new();
    let design = ["design", "cfg/c.toml", "--json", "out.json", "--quiet"];

    // ---- known before the fuzz targets (the brief's list), confirmed by them
    v.push(
        with_config(
            c,
            "K1 deleting plant.fe_hz blames another key",
            &design,
            p621.replace("fe_hz = 935.0", ""),
        )
        .names(&["plant.fe_hz"], Some("plant")),
    );
    v.push(names(
        with_config(
            c,
            "K2 linear[0].kind = 1 named as `linear[0]: invalid type` (not the key kind)",
            &design,
            p621.replacen("kind = \"pi2\"", "kind = 1", 1),
        ),
        &["linear[0].kind"],
    ));
    v.push(names(
        with_config(
            c,
            "K3 hysteresis steps --travels-v 1e-9 blames amplitudes_v[0]",
            &args("hysteresis steps model/pi.json --travels-v 1e-9 --json out.json"),
            p621.clone(),
        ),
        &["--travels-v"],
    ));
    v.push(names(
        with_config(
            c,
            "K4 verify --travels-v 1e12 blames reference.amplitude",
            &args("verify cfg/c.toml --hysteresis model/pi.json --travels-v 1e12 --no-recommend --json out.json"),
            p621.clone(),
        ),
        &["--travels-v"],
    ));
    v.push(names(
        with_config(
            c,
            "K5 an FRF frequency above 1e9 Hz blamed on analysis.f_max_hz",
            &design,
            frf_config(c, "../data/f.csv"),
        )
        .with(Entry::file(
            "data/f.csv",
            frf_rows(c, |f, re, im| {
                if f > 7999.0 {
                    format!("{f},{re:e},{im:e}\n2e9,{re:e},{im:e}")
                } else {
                    format!("{f},{re:e},{im:e}")
                }
            }),
            Role::Input,
        ))
        .refuse("an FRF frequency of 2e9 Hz"),
        &["f.csv"],
    ));
    v.push(names(
        with_config(
            c,
            "K6 export --fs-hz 1e-300 answered by an eigenvalue message",
            &["export", "cfg/c.toml", "--fs-hz", "1e-300", "--out", "ctrl"],
            p621.clone(),
        ),
        &["--fs-hz"],
    ));
    let mut cr = with_config(
        c,
        "K7 CR-only line endings of an FRF refused",
        &design,
        frf_config(c, "../data/f.csv"),
    )
    .with(Entry::file(
        "data/f.csv",
        frf_rows(c, |f, re, im| format!("{f},{re:e},{im:e}")).replace('\n', "\r"),
        Role::Input,
    ));
    cr.must_accept = Some(d("CR-only line endings"));
    v.push(cr);
    let mut ws = with_config(
        c,
        "K8 a whitespace-only line in an FRF refused",
        &design,
        frf_config(c, "../data/f.csv"),
    )
    .with(Entry::file(
        "data/f.csv",
        frf_rows(c, |f, re, im| {
            if (f - 100.0).abs() < 2.0 {
                format!("{f},{re:e},{im:e}\n  \t")
            } else {
                format!("{f},{re:e},{im:e}")
            }
        }),
        Role::Input,
    ));
    ws.must_accept = Some(d("a whitespace-only line"));
    v.push(ws);
    v.push(
        Case::new(
            "known",
            "K9 Bouc–Wen fit of a constant output: null *_error_pct",
            &args("hysteresis fit loops.csv --model bouc-wen --json out.json"),
        )
        .with(Entry::file(
            "loops.csv",
            loops_rows(c, |u, _| (u, 1.0)),
            Role::Input,
        )),
    );
    v.push(with_config(
        c,
        "K10 small_signal_kappa null for configs/p621_hysteresis.toml",
        &design,
        config(c, "p621_hysteresis"),
    ));
    v.push(with_config(
        c,
        "K11 export --precision f32 --reset-band 1e39 writes inff",
        &export_args(&["--precision", "f32", "--reset-band", "1e39"]),
        p621.clone(),
    ));
    for k in ["1e-308", "1e13"] {
        v.push(names(
            with_config(
                c,
                &format!("K12 a gain block k = {k} accepted"),
                &design,
                p621.replacen(
                    "[[linear]]",
                    &format!("[[linear]]\nkind = \"gain\"\nk = {k}\n\n[[linear]]"),
                    1,
                ),
            )
            .refuse(format!("k = {k} outside [1e-12, 1e12]")),
            &["linear[0].k"],
        ));
    }
    let mut m = serde_json::from_str::<serde_json::Value>(&c.models[0].1).unwrap();
    m["parameters"]["output_offset"] = serde_json::json!(1e300);
    v.push(names(
        model_case("K13 model output_offset 1e300 accepted", &GAIN_1V, m)
            .refuse("output_offset 1e300"),
        &["output_offset"],
    ));
    v.push(
        Case::new(
            "known",
            "K14 loops scaled by 1e150 accepted (outputs ~1e150)",
            &["hysteresis", "fit", "loops.csv", "--json", "out.json"],
        )
        .with(Entry::file(
            "loops.csv",
            loops_rows(c, |u, y| (u, y * 1e150)),
            Role::Input,
        ))
        .refuse("y_um beyond 1e12"),
    );
    v.push(names(
        with_config(
            c,
            "K15 export --pm-tolerance-deg 1e308 accepted",
            &export_args(&["--pm-tolerance-deg", "1e308"]),
            p621.clone(),
        )
        .refuse("a tolerance of 1e308 degrees"),
        &["--pm-tolerance-deg"],
    ));
    v.push(names(
        with_config(
            c,
            "K16 export --prewarp-hz 1e-300 not refused by its flag",
            &export_args(&["--prewarp-hz", "1e-300"]),
            p621.clone(),
        )
        .refuse("a frequency below 1e-6 Hz"),
        &["--prewarp-hz"],
    ));
    let comps: Vec<String> = (0..100_000)
        .map(|i| format!("{{amplitude = 1e-3, f_hz = {}}}", 10 + i % 50))
        .collect();
    v.push(
        with_config(
            c,
            "K17 a multi_sine of 100 000 components not bounded",
            &["simulate", "cfg/c.toml", "--json", "out.json"],
            format!(
                "{}\n[[simulation.references]]\nkind = \"multi_sine\"\ncomponents = [{}]\n",
                p621,
                comps.join(", ")
            ),
        )
        .refuse("100 000 components"),
    );
    v.push(names(
        with_config(
            c,
            "K18 cglp.alpha = 1e308 blamed on ff_hz",
            &design,
            p621.replace("# alpha = … ", "alpha = 1e308 #"),
        ),
        &["cglp.alpha"],
    ));
    v.push(
        with_config(
            c,
            "K19 an FRF csv = /dev/zero read",
            &design,
            frf_config(c, "/dev/zero"),
        )
        .refuse("a device as the FRF"),
    );
    v.push(
        with_config(
            c,
            "K20 an FRF csv that is a FIFO opened",
            &design,
            frf_config(c, "../data/fifo.csv"),
        )
        .with(Entry::Fifo {
            path: d("data/fifo.csv"),
        })
        .refuse("a FIFO as the FRF"),
    );
    let plays = 100_000;
    let pi = serde_json::json!({
        "family": "prandtl_ishlinskii",
        "parameters": {
            "thresholds": (0..plays).map(|i| 1e-4 * i as f64).collect::<Vec<_>>(),
            "weights": vec![1e-3; plays],
            "input_offset": 0.0, "output_offset": 0.0, "input_unit": "V", "output_unit": "um"
        }
    });
    v.push(
        model_case(
            "K21 a PI model of 100 000 plays not bounded",
            &args("hysteresis steps model/m.json --travels-v 1 --json out.json"),
            pi,
        )
        .refuse("100 000 plays (fit allows 1 000)"),
    );
    let mut bw = bw_true(c);
    bw["beta"] = serde_json::json!(1e300);
    v.push(
        model_case("K22 Bouc–Wen beta = 1e300 not bounded", &VERIFY_1V, bw).refuse("beta 1e300"),
    );
    let mut rows = String::from("f_hz,re,im\n");
    for i in 0..3_000_000u64 {
        rows.push_str(&format!("{},1,0\n", 1 + i));
    }
    v.push(
        with_config(
            c,
            "K23 an FRF of 3 million rows",
            &design,
            frf_config(c, "../data/f.csv"),
        )
        .with(Entry::file("data/f.csv", rows, Role::Input)),
    );
    let gains = "[[linear]]\nkind = \"gain\"\nk = 1.0\n\n".repeat(10_000);
    v.push(with_config(
        c,
        "K24 10 000 [[linear]] gain blocks",
        &design,
        p621.replacen("[[linear]]", &format!("{gains}[[linear]]"), 1),
    ));
    v.push(
        with_config(
            c,
            "K25 FRF magnitudes 1e-150 give KP 1e149",
            &design,
            frf_config(c, "../data/f.csv"),
        )
        .with(Entry::file(
            "data/f.csv",
            frf_rows(c, |f, re, im| {
                format!("{f},{:e},{:e}", re * 1e-150, im * 1e-150)
            }),
            Role::Input,
        )),
    );
    v.push(names(
        with_config(
            c,
            "K26 export --reset-band 1e308 accepted",
            &export_args(&["--reset-band", "1e308"]),
            p621.clone(),
        )
        .refuse("a reset band of 1e308"),
        &["--reset-band"],
    ));
    v.push(with_config(
        c,
        "K27 \"warning\": null in sampled_loop.json with --pm-tolerance-deg 2",
        &export_args(&["--pm-tolerance-deg", "2"]),
        p621.clone(),
    ));
    v.push(with_config(
        c,
        "K27b \"warning\": null in sampled_loop.json with --pm-tolerance-deg 65",
        &export_args(&["--pm-tolerance-deg", "65"]),
        p621.clone(),
    ));
    v.push(with_config(
        c,
        "K28 NaN in pseudo-sensitivity.csv of the report (configs/p621_tuned.toml unmutated)",
        &["design", "cfg/c.toml", "--report", "rep", "--quiet"],
        config(c, "p621_tuned"),
    ));

    // ---- found by the fuzz targets
    v.push(
        Case::new(
            "known",
            "F1 hysteresis fit panics (SVD of an empty matrix) on loops with u_v × 1e300",
            &["hysteresis", "fit", "loops.csv", "--json", "out.json"],
        )
        .with(Entry::file(
            "loops.csv",
            loops_rows(c, |u, y| (u * 1e300, y)),
            Role::Input,
        )),
    );
    v.push(with_config(
        c,
        "F2 hysteresis steps writes settling_time_s: null (fitted PI model, unmutated)",
        &args("hysteresis steps model/pi.json --travels-v 1 --json out.json"),
        p621.clone(),
    ));
    v.push(
        with_config(
            c,
            "F3 simulation.references[1].f_hz blamed as simulation.references[1].reference.f_hz",
            &["simulate", "cfg/c.toml", "--json", "out.json"],
            p621.replace("f_hz = 100.0", "f_hz = 2e9"),
        )
        .names(
            &["simulation.references[1].f_hz"],
            Some("simulation.references[1]"),
        ),
    );
    v.push(names(
        with_config(
            c,
            "F4a analyze --f-min-hz 1e7 blames --f-max-hz (not given)",
            &args("analyze cfg/c.toml --csv curves --f-min-hz 1e7"),
            p621.clone(),
        ),
        &["--f-min-hz"],
    ));
    let mut f4b = with_config(
        c,
        "F4b analyze --points 100000 blames --samples-per-period (not given)",
        &args("analyze cfg/c.toml --csv curves --points 100000"),
        p621.clone(),
    );
    f4b.naming = Some(Naming {
        names: vec![d("--points")],
        parent: None,
        only_when: None,
        leaf: None,
    });
    // the message names the product; it must not blame only a flag the user did not give
    v.push(f4b);
    let mut bw = bw_true(c);
    bw.as_object_mut().unwrap().remove("beta");
    v.push(names(
        model_case(
            "F5a a bare Bouc–Wen model without beta: `missing field family`",
            &GAIN_1V,
            bw,
        ),
        &["beta"],
    ));
    let mut bw = bw_true(c);
    bw["exponent"] = serde_json::json!(-1.0);
    v.push(names(
        model_case(
            "F5b a bare Bouc–Wen model with exponent -1: `missing field family`",
            &GAIN_1V,
            bw,
        ),
        &["exponent"],
    ));
    v.push(names(
        Case::new(
            "known",
            "F6 hosidf --zeta NaN accepted (FORE element)",
            &args("hosidf --zeta NaN --points 5 --json out.json"),
        )
        .refuse("a NaN damping"),
        &["--zeta"],
    ));
    v.push(with_config(
        c,
        "F7 hysteresis steps --travels-v 1e9 writes ise 1.2e16",
        &args("hysteresis steps model/pi.json --travels-v 1e9 --json out.json"),
        p621.clone(),
    ));
    let mut bw = bw_true(c);
    bw["hysteretic_gain"] = serde_json::json!(-8.7e17);
    v.push(names(
        model_case("F8 Bouc–Wen hysteretic_gain -8.7e17 accepted", &GAIN_1V, bw)
            .refuse("a gain beyond 1e12"),
        &["hysteretic_gain"],
    ));
    let mut bw: serde_json::Value = serde_json::from_str(&c.models[1].1).unwrap();
    bw["parameters"]["gamma"] = serde_json::json!(1e7);
    v.push(model_case(
        "F9 verify with a Bouc–Wen gamma = 1e7 runs past the timeout",
        &VERIFY_1V,
        bw,
    ));
    v.push(names(
        with_config(
            c,
            "F10 --csv under a regular file: `plain: File exists`",
            &args("analyze cfg/c.toml --points 100 --csv plain/out"),
            p621.clone(),
        )
        .with(Entry::file("plain", "a regular file\n", Role::User)),
        &["--csv", "plain/out"],
    ));
    v.push(names(
        with_config(
            c,
            "F12 hysteresis gain --offset-v 1e12 --compensated: a slope message naming no flag",
            &args("hysteresis gain model/pi.json --amplitudes-v 1,5 --json out.json --offset-v=1e12 --compensated"),
            p621.clone(),
        ),
        &["--offset-v"],
    ));
    let mut pi: serde_json::Value = serde_json::from_str(&c.models[0].1).unwrap();
    pi["bogus_key"] = serde_json::json!(1.0);
    v.push(names(
        model_case("F13 an unknown key in a model file accepted", &GAIN_1V, pi)
            .refuse("an unknown key (configurations refuse them)"),
        &["bogus_key"],
    ));
    let mut pi = serde_json::from_str::<serde_json::Value>(&c.models[0].1).unwrap();
    pi["parameters"]["weights"][3] = serde_json::json!(1e300);
    v.push(names(
        model_case("F8b a PI weight of 1e300 accepted", &GAIN_1V, pi)
            .refuse("a weight beyond 1e12"),
        &["weights"],
    ));
    let mut f11 = Case::new(
        "known",
        "F11 design --report of configs/p621_frf_noisy.toml refused (1 Hz outside the data)",
        &["design", "cfg/c.toml", "--report", "rep", "--quiet"],
    )
    .with(Entry::file(
        "cfg/c.toml",
        config(c, "p621_frf_noisy"),
        Role::Input,
    ))
    .with(Entry::file(
        "data/p621_frf_noisy.csv",
        c.frf.clone(),
        Role::Input,
    ));
    f11.must_accept = Some(d("the repository's own FRF configuration"));
    v.push(f11);
    v.push(names(
        with_config(
            c,
            "F14 export --discretization TUSTIN refused naming only --discretisation",
            &export_args(&["--discretization", "TUSTIN"]),
            config(c, "p621"),
        ),
        &["--discretization"],
    ));
    let hysteresis = config(c, "p621_hysteresis");
    v.push(with_config(
        c,
        "F15 design of an overdamped P-621 (zeta_m = 2) with the report: past 20 s",
        &args("design cfg/c.toml --report rep"),
        replaced(&hysteresis, "zeta_m = 0.0089 ", "zeta_m = 2.0 "),
    ));
    v.push(with_config(
        c,
        "F16 design with the CgLp's lead pole at 10 MHz: 11.4 s",
        &args("design cfg/c.toml --json design.json"),
        replaced(&hysteresis, "ff_hz = 4206.0 ", "ff_hz = 1e7 "),
    ));
    let mut bw = bw_true(c);
    bw["exponent"] = serde_json::json!(2.0);
    v.push(names(
        model_case(
            "F17 hysteresis gain of a Bouc–Wen model with exponent 2: kappa_max_slope 4.2e13",
            &args("hysteresis gain model/m.json --amplitudes-v 1,5 --json out.json"),
            bw,
        )
        .refuse("a κ beyond 1000 from a nearly flat branch"),
        &["model/m.json"],
    ));
    v.push(names(
        with_config(
            c,
            "F18 export --prewarp-hz -0e0 accepted, `prewarp_hz: -0.0` written",
            &export_args(&["--prewarp-hz=-0e0"]),
            config(c, "p621_target"),
        )
        .refuse("a negative zero"),
        &["--prewarp-hz"],
    ));
    let voice_coil = config(c, "voice_coil_tf");
    let den_line = voice_coil
        .lines()
        .find(|l| l.starts_with("den = ["))
        .expect("the voice coil's den");
    let first = den_line["den = [".len()..]
        .split(',')
        .next()
        .unwrap()
        .trim();
    let long = format!("den = [{}]", vec![first; 20_000].join(", "));
    v.push(names(
        with_config(
            c,
            "F19 a tf plant with 20 000 den coefficients: abort allocating 3.2 GB",
            &args("design cfg/c.toml --json out.json"),
            replaced(&voice_coil, den_line, &long),
        )
        .refuse("a degree beyond the loop-order limit"),
        &["plant.den"],
    ));
    v.push(names(
        with_config(
            c,
            "F20 a tf plant named \"NaN\" accepted: the report prints `NaN`",
            &args("design cfg/c.toml --report rep"),
            replaced(&voice_coil, "name = \"voice_coil\"", "name = \"NaN\""),
        )
        .refuse("a label that reads as a failed number"),
        &["plant.name"],
    ));
    let before_simulation = p621.split("[simulation]").next().unwrap();
    v.push(names(
        with_config(
            c,
            "F22 simulation = [1.0] accepted as [simulation] duration_s = 1.0",
            &args("design cfg/c.toml --json design.json"),
            format!("simulation = [1.0]\n{before_simulation}"),
        )
        .refuse("a list where a table belongs"),
        &["simulation"],
    ));
    let bw = bw_true(c);
    // In the order of the model's fields (a map's own order is alphabetical).
    let values: Vec<serde_json::Value> = [
        "linear_gain",
        "hysteretic_gain",
        "beta",
        "gamma",
        "exponent",
        "input_offset",
        "output_offset",
        "input_unit",
        "output_unit",
    ]
    .iter()
    .map(|k| bw[*k].clone())
    .collect();
    v.push(names(
        model_case(
            "F23 a wrapped Bouc–Wen model whose parameters are a list, read field by field",
            &GAIN_1V,
            serde_json::json!({"family": "bouc_wen", "parameters": values}),
        )
        .refuse("a list where the parameters' object belongs"),
        &["parameters"],
    ));
    v.push(with_config(
        c,
        "F24 simulate with a 1e9 µm sine: ise 6.4e15 in sim.json",
        &args("simulate cfg/c.toml --json sim.json --csv traces"),
        replaced(
            &config(c, "p621_target"),
            "kind = \"sine\"\namplitude = 1.0\n",
            "kind = \"sine\"\namplitude = 1.0000001e9\n",
        ),
    ));
    v
}
