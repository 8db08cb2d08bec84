//! The configuration reference (`docs/config.md`) against the schema it documents, the
//! errors that name a key, the templates, and `design --save-config`.
//!
//! References: the serde schema itself (a maximal configuration of every table and kind,
//! serialised and walked, must show exactly the documented keys; each documented key must
//! parse alone; an undocumented one must be refused), the checked-in `docs/config.md`
//! (regenerated and compared byte for byte), and for `--save-config` the tuned design's own
//! numbers (the saved fixed configuration must reproduce them bit for bit, without tuning).

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use resetshape_app::config::{
    AnalysisSpec, BlockSpec, CglpMode, CglpSpec, Config, FitOrderSpec, FrfDelay, FrfSetSpec,
    FrfSpec, GainSpec, LeadSpec, LowpassSpec, MassSpec, NotchSpec, Pi2Spec, PiSpec, PiezoSpec,
    ReferenceSpec, RequirementsSpec, RootHz, ShapingKind, SimulationSpec, SineSpec, SsSpec, TfSpec,
    UncertaintySource, UncertaintySpec, ZpkSpec,
};
use resetshape_app::config_reference::{keys, markdown, tables, KeyDoc};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// `(table, kind, key)` of a documented key.
type KeyId = (String, Option<String>, String);

fn id(k: &KeyDoc) -> KeyId {
    (
        k.table.to_string(),
        k.kind.map(str::to_string),
        k.key.to_string(),
    )
}

#[test]
fn config_reference_is_the_checked_in_docs_config_md() {
    // Reference: the file in the repository. RESETSHAPE_BLESS=1 rewrites it.
    let path = root().join("docs/config.md");
    let generated = markdown();
    if std::env::var_os("RESETSHAPE_BLESS").is_some() {
        std::fs::write(&path, &generated).unwrap();
    }
    let checked_in = std::fs::read_to_string(&path).unwrap();
    assert!(
        checked_in == generated,
        "docs/config.md is not the generated reference: regenerate it with \
         `cargo run -p resetshape-app --example config_reference > docs/config.md`"
    );
}

// ---- a maximal configuration: every table, kind and key of the schema ------------------

/// One block of every kind. The `match` has no wildcard and the struct literals no `..`:
/// a new kind or key does not compile until it is added here (and then must be documented).
fn every_block() -> Vec<BlockSpec> {
    let blocks = vec![
        BlockSpec::Piezo(PiezoSpec {
            ke: 10.0,
            fe_hz: 935.0,
            km: 0.4986,
            fm_hz: 747.0,
            zeta_m: 0.0089,
            delay_s: Some(1e-4),
        }),
        BlockSpec::Tf(TfSpec {
            num: vec![1.0],
            den: vec![1e-3, 1.0],
            name: Some("t".into()),
            delay_s: Some(1e-4),
        }),
        BlockSpec::Frf(FrfSpec {
            path: "frf.csv".into(),
            columns: Some(vec!["f_hz".into(), "mag_db".into(), "phase_deg".into()]),
            decimal: Some(",".into()),
            min_coherence: Some(0.8),
            delay_s: Some(FrfDelay::Seconds(1e-4)),
            fit_order: Some(FitOrderSpec::Fixed(6)),
            fit_delay_s: Some(1e-4),
        }),
        BlockSpec::FrfSet(FrfSetSpec {
            paths: vec!["a.csv".into()],
            columns: Some(vec!["f_hz".into(), "re".into(), "im".into()]),
            decimal: Some(".".into()),
            min_coherence: Some(0.5),
            delay_s: Some(FrfDelay::Seconds(1e-4)),
            fit_order: Some(FitOrderSpec::Fixed(6)),
            fit_delay_s: Some(1e-4),
        }),
        BlockSpec::Mass(MassSpec {
            m: 0.5,
            c: Some(0.1),
            k: Some(10.0),
            delay_s: Some(1e-4),
        }),
        BlockSpec::Zpk(ZpkSpec {
            zeros: vec![RootHz::Real(-50.0)],
            poles: vec![RootHz::Real(-100.0), RootHz::Complex([-6.6, 747.0])],
            k: 1.0,
            delay_s: Some(1e-4),
        }),
        BlockSpec::Ss(SsSpec {
            a: vec![vec![0.0, 1.0], vec![-100.0, -1.0]],
            b: vec![vec![0.0], vec![1.0]],
            c: vec![vec![1.0, 0.0]],
            d: Some(vec![vec![0.0]]),
            delay_s: Some(1e-4),
        }),
        BlockSpec::Pi2(Pi2Spec {
            fi_hz: 300.0,
            fi2_hz: 40.0,
            delay_s: Some(1e-4),
        }),
        BlockSpec::Pi(PiSpec {
            fi_hz: 50.0,
            delay_s: Some(1e-4),
        }),
        BlockSpec::Notch(NotchSpec {
            f_hz: 747.0,
            zeta_num: 0.0089,
            zeta_den: 1.0,
            delay_s: Some(1e-4),
        }),
        BlockSpec::Lead(LeadSpec {
            f_zero_hz: 100.0,
            f_pole_hz: 1000.0,
            delay_s: Some(1e-4),
        }),
        BlockSpec::Lowpass(LowpassSpec {
            f_hz: 5000.0,
            zeta: Some(0.7),
            delay_s: Some(1e-4),
        }),
        BlockSpec::Gain(GainSpec {
            k: 2.0,
            delay_s: Some(1e-4),
        }),
    ];
    for b in &blocks {
        match b {
            BlockSpec::Piezo(_)
            | BlockSpec::Tf(_)
            | BlockSpec::Frf(_)
            | BlockSpec::FrfSet(_)
            | BlockSpec::Mass(_)
            | BlockSpec::Zpk(_)
            | BlockSpec::Ss(_)
            | BlockSpec::Pi2(_)
            | BlockSpec::Pi(_)
            | BlockSpec::Notch(_)
            | BlockSpec::Lead(_)
            | BlockSpec::Lowpass(_)
            | BlockSpec::Gain(_) => {}
        }
    }
    blocks
}

fn every_reference() -> Vec<ReferenceSpec> {
    let refs = vec![
        ReferenceSpec::Step { amplitude: 1.0 },
        ReferenceSpec::Sine {
            amplitude: 1.0,
            f_hz: 100.0,
        },
        ReferenceSpec::MultiSine {
            components: vec![SineSpec {
                amplitude: 1.0,
                f_hz: 50.0,
                phase_deg: 10.0,
            }],
        },
        ReferenceSpec::Csv {
            path: "r.csv".into(),
        },
    ];
    for r in &refs {
        match r {
            ReferenceSpec::Step { .. }
            | ReferenceSpec::Sine { .. }
            | ReferenceSpec::MultiSine { .. }
            | ReferenceSpec::Csv { .. } => {}
        }
    }
    refs
}

/// Configurations that together hold every key: one per plant kind, each with every
/// linear kind, every optional key given.
fn maximal_configs() -> Vec<Config> {
    let plants: Vec<BlockSpec> = every_block()
        .into_iter()
        .filter(|b| {
            matches!(
                b,
                BlockSpec::Piezo(_)
                    | BlockSpec::Tf(_)
                    | BlockSpec::Frf(_)
                    | BlockSpec::FrfSet(_)
                    | BlockSpec::Mass(_)
                    | BlockSpec::Zpk(_)
                    | BlockSpec::Ss(_)
            )
        })
        .collect();
    plants
        .into_iter()
        .map(|plant| Config {
            plant,
            uncertainty: UncertaintySpec {
                kappa_max: Some(1.6),
                from: Some(UncertaintySource::Hysteresis),
                loops_csv: Some("l.csv".into()),
                ranges_v: Some(vec![1.0]),
                offset_v: Some(0.0),
                compensated: Some(true),
                model: Some(resetshape::hysteresis::ModelKind::Pi),
            },
            requirements: RequirementsSpec {
                pm_min_deg: 60.0,
                pm_max_deg: 71.0,
            },
            linear: controller_blocks(),
            analysis: AnalysisSpec {
                f_min_hz: Some(1.0),
                f_max_hz: Some(1e5),
                points: 100,
                kappa_points: 21,
            },
            cglp: Some(CglpSpec {
                mode: CglpMode::Optimize,
                fr_hz: Some(1.0),
                ff_hz: Some(1.0),
                gamma: Some(0.3),
                alpha: Some(1.2),
                kp: Some(0.1),
                gamma_min: Some(0.3),
                nu: Some(0.1),
                ff_max_hz: Some(7000.0),
                ff_min_hz: Some(70.0),
                method: Some(resetshape::design::tuning::Method::Exact),
                objective: Some(resetshape::design::tuning::Objective::FcNominal),
                max_h3_to_h1_db: Some(-20.0),
                nonlinearity_below_hz: Some(300.0),
                shaping_f_zero_hz: Some(100.0),
                shaping_f_pole_hz: Some(300.0),
                shaping: Some(ShapingKind::Lead),
                shaping_f_min_hz: Some(100.0),
                shaping_f_max_hz: Some(7000.0),
                shaping_ratio_max: Some(10.0),
                resets_f_min_hz: Some(100.0),
                df_error_max_pct: Some(10.0),
                overshoot_max_pct: Some(9.3),
            }),
            reset: Some(resetshape_app::reset_config::ResetSpec {
                element: resetshape_app::reset_config::ResetElementKind::StateSpace,
                gamma: Some(0.0),
                fr_hz: Some(100.0),
                zeta: Some(0.5),
                order: Some(2),
                a_r: Some(vec![vec![0.0]]),
                b_r: Some(vec![vec![1.0]]),
                c_r: Some(vec![vec![1.0]]),
                d_r: Some(0.0),
                a_rho: Some(vec![vec![0.0]]),
                kp: Some(1.0),
                pre: controller_blocks(),
                trigger: controller_blocks(),
                parallel: controller_blocks(),
            }),
            simulation: Some(SimulationSpec {
                duration_s: 0.03,
                dt_s: 1e-6,
                kappas: Some(vec![1.0]),
                references: Some(every_reference()),
                fs_hz: Some(5e4),
                discretisation: Some("zoh".into()),
                prewarp_hz: Some(100.0),
                computational_delay: Some(true),
                saturation_e712: Some(true),
                member: Some(2),
            }),
            implementation: Some(resetshape_app::config::ImplementationSpec {
                fs_hz: 2e4,
                computational_delay: Some(true),
                discretisation: Some("tustin".into()),
                prewarp_hz: Some(747.0),
                saturation_e712: Some(true),
            }),
        })
        .collect()
}

/// The block kinds a controller list takes: every kind but a set (a plant only).
fn controller_blocks() -> Vec<BlockSpec> {
    every_block()
        .into_iter()
        .filter(|b| !matches!(b, BlockSpec::FrfSet(_)))
        .collect()
}

/// Every key of `v` as `(table, kind, key)`; a list of tables is walked per entry (its
/// `kind` names the entry's keys), a list of numbers is one key.
fn walk(v: &toml::Value, table: &str, out: &mut BTreeSet<KeyId>) {
    let toml::Value::Table(t) = v else { return };
    let kind = t
        .get("kind")
        .and_then(toml::Value::as_str)
        .map(str::to_string);
    for (k, x) in t {
        if k == "kind" {
            continue;
        }
        let sub = if table.is_empty() {
            k.clone()
        } else {
            format!("{table}.{k}")
        };
        match x {
            toml::Value::Table(_) => walk(x, &sub, out),
            toml::Value::Array(items) if items.iter().all(toml::Value::is_table) => {
                if !table.is_empty() {
                    out.insert((table.to_string(), kind.clone(), k.clone()));
                }
                for item in items {
                    walk(item, &sub, out);
                }
            }
            _ => {
                out.insert((table.to_string(), kind.clone(), k.clone()));
            }
        }
    }
}

#[test]
fn config_reference_lists_exactly_the_keys_the_schema_accepts() {
    // Reference: the serde schema, through a configuration with every key of every kind.
    let mut accepted = BTreeSet::new();
    for c in maximal_configs() {
        walk(&toml::Value::try_from(&c).unwrap(), "", &mut accepted);
    }
    let documented: BTreeSet<KeyId> = keys().iter().map(id).collect();
    let missing: Vec<_> = accepted.difference(&documented).collect();
    let extra: Vec<_> = documented.difference(&accepted).collect();
    assert!(
        missing.is_empty(),
        "accepted but not documented: {missing:?}"
    );
    assert!(
        extra.is_empty(),
        "documented but not in the schema: {extra:?}"
    );
    // Every documented key belongs to a documented table, and every table has keys.
    let tables: BTreeSet<(String, Option<String>)> = tables()
        .iter()
        .map(|t| (t.table.to_string(), t.kind.map(str::to_string)))
        .collect();
    let of_keys: BTreeSet<(String, Option<String>)> = documented
        .iter()
        .map(|(t, k, _)| (t.clone(), k.clone()))
        .collect();
    assert_eq!(tables, of_keys);
}

// ---- each documented key alone parses; an undocumented one is refused ------------------

const MINIMAL: &str = "[plant]\nkind = \"piezo\"\nke = 10.0\nfe_hz = 935.0\nkm = 0.4986\n\
    fm_hz = 747.0\nzeta_m = 0.0089\n[uncertainty]\nkappa_max = 1.6165\n[requirements]\n\
    pm_min_deg = 60.0\npm_max_deg = 71.0\n";

fn value(example: &str) -> toml::Value {
    let t: toml::Table = toml::from_str(&format!("v = {example}")).unwrap();
    t["v"].clone()
}

/// The minimal configuration with the table `(table, kind)` holding its required keys and
/// `extra` (key, value); `skip` leaves one required key out.
fn with_table(
    table: &str,
    kind: Option<&str>,
    extra: Option<(&str, toml::Value)>,
    skip: Option<&str>,
) -> String {
    let mut t = toml::Table::new();
    if let Some(k) = kind {
        t.insert("kind".into(), k.into());
    }
    for k in keys()
        .iter()
        .filter(|k| k.table == table && k.kind == kind && k.default.is_none())
        .filter(|k| Some(k.key) != skip)
    {
        t.insert(k.key.into(), value(k.example));
    }
    if let Some((k, v)) = extra {
        t.insert(k.into(), v);
    }
    let mut root: toml::Table = toml::from_str(MINIMAL).unwrap();
    let t = toml::Value::Table(t);
    match table {
        "plant" => {
            root.insert("plant".into(), t);
        }
        "linear" => {
            root.insert("linear".into(), toml::Value::Array(vec![t]));
        }
        "reset.pre" | "reset.trigger" | "reset.parallel" => {
            let mut r = toml::Table::new();
            r.insert("element".into(), "clegg".into());
            r.insert(table["reset.".len()..].into(), toml::Value::Array(vec![t]));
            root.insert("reset".into(), r.into());
        }
        "simulation.references" => {
            let mut s = toml::Table::new();
            s.insert("references".into(), toml::Value::Array(vec![t]));
            root.insert("simulation".into(), s.into());
        }
        "simulation.references.components" => {
            let mut m = toml::Table::new();
            m.insert("kind".into(), "multi_sine".into());
            m.insert("components".into(), toml::Value::Array(vec![t]));
            let mut s = toml::Table::new();
            s.insert("references".into(), toml::Value::Array(vec![m.into()]));
            root.insert("simulation".into(), s.into());
        }
        other => {
            root.insert(other.to_string(), t);
        }
    }
    toml::to_string(&root).unwrap()
}

#[test]
fn config_reference_keys_parse_alone_and_others_are_refused() {
    // Reference: Config::from_toml (serde with deny_unknown_fields) on each key set alone
    // in its table with the table's required keys; without a required key, and with an
    // undocumented key, the table is refused naming that key.
    for k in keys() {
        let text = with_table(k.table, k.kind, Some((k.key, value(k.example))), None);
        if let Err(e) = Config::from_toml(&text, "c.toml") {
            panic!(
                "{}.{} ({:?}) = {}: {e}\n{text}",
                k.table, k.key, k.kind, k.example
            );
        }
        if k.default.is_none() {
            let text = with_table(k.table, k.kind, None, Some(k.key));
            let e = Config::from_toml(&text, "c.toml").unwrap_err().to_string();
            assert!(e.contains(k.key), "{}.{}: {e}", k.table, k.key);
        }
    }
    for t in tables() {
        let text = with_table(t.table, t.kind, Some(("not_a_key", 1.into())), None);
        let e = match Config::from_toml(&text, "c.toml") {
            Ok(_) => panic!(
                "{} {:?} accepts an undocumented key:\n{text}",
                t.table, t.kind
            ),
            Err(e) => e.to_string(),
        };
        assert!(e.contains("not_a_key"), "{} {:?}: {e}", t.table, t.kind);
    }
    // The reference names every default the parser fills in from the same constants.
    let d = |t: &str, k: &str| {
        keys()
            .into_iter()
            .find(|x| x.table == t && x.key == k)
            .and_then(|x| x.default)
            .unwrap()
    };
    let s = SimulationSpec::default();
    assert_eq!(d("simulation", "duration_s"), s.duration_s.to_string());
    assert_eq!(d("simulation", "dt_s"), format!("{:e}", s.dt_s));
    let a = AnalysisSpec::default();
    assert_eq!(d("analysis", "points"), a.points.to_string());
    assert_eq!(d("analysis", "kappa_points"), a.kappa_points.to_string());
}

// ---- errors that name the user's key -------------------------------------------------

fn parse_error(text: &str) -> String {
    Config::from_toml(text, "c.toml").unwrap_err().to_string()
}

#[test]
fn config_errors_name_the_missing_key_and_list_only_plant_kinds() {
    // A `[[linear]]` lead without its pole: the missing key is named, not the one given.
    let e = parse_error(&format!(
        "{MINIMAL}[[linear]]\nkind = \"lead\"\nf_zero_hz = 100.0\n"
    ));
    assert!(e.contains("`linear[0].f_pole_hz`"), "{e}");
    assert!(!e.contains("linear[0].f_zero_hz"), "{e}");
    // The same in a second block and with an integer beside it.
    let e = parse_error(&format!(
        "{MINIMAL}[[linear]]\nkind = \"pi\"\nfi_hz = 5\n[[linear]]\nkind = \"lead\"\n\
         f_pole_hz = 100.0\n"
    ));
    assert!(e.contains("`linear[1].f_zero_hz`"), "{e}");
    // A plant kind that is a controller block: refused, the list names plant kinds only.
    let plant = MINIMAL.replace(
        "kind = \"piezo\"\nke = 10.0\nfe_hz = 935.0\nkm = 0.4986\nfm_hz = 747.0\nzeta_m = 0.0089\n",
        "kind = \"lead\"\nf_zero_hz = 10.0\nf_pole_hz = 100.0\n",
    );
    let e = parse_error(&plant);
    assert!(e.contains("`plant.kind`"), "{e}");
    assert!(e.contains("`piezo`, `tf`, `frf`"), "{e}");
    let listed = &e[e.find("expected one of").unwrap()..];
    for controller in ["pi2", "notch", "lead", "lowpass", "gain"] {
        assert!(!listed.contains(&format!("`{controller}`")), "{e}");
    }
    let e = parse_error(&MINIMAL.replace("kind = \"piezo\"", "kind = \"pizo\""));
    assert!(
        e.contains("`plant.kind`") && e.contains("expected one of `piezo`, `tf`, `frf`"),
        "{e}"
    );
    assert!(!e.contains("`pi2`"), "{e}");
    // A missing key of a plant kind names it.
    let e = parse_error(&MINIMAL.replace("km = 0.4986\n", ""));
    assert!(e.contains("`plant.km`"), "{e}");
    // The linear blocks keep every kind (a tf or an FRF may be a controller block).
    let text = format!("{MINIMAL}[[linear]]\nkind = \"tf\"\nnum = [1.0]\nden = [1e-3, 1.0]\n");
    Config::from_toml(&text, "c.toml").unwrap();
}

// ---- the templates -----------------------------------------------------------------

fn resetshape(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_resetshape"))
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap()
}

fn stdout(o: &Output) -> String {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8(o.stdout.clone()).unwrap()
}

#[test]
fn config_templates_design_and_name_themselves() {
    // Reference: each template's own name in its first lines, and a design without error
    // (the FRF one reads the repository's data relative to configs/, as its comment says).
    use resetshape::progress::NoProgress;
    use resetshape_app::choice::Choice;
    use resetshape_app::commands::{example_toml, load_from, ConfigSource, Example};
    for name in Example::names() {
        let example = Example::parse("example", name).unwrap();
        let text = example_toml(example);
        let o = resetshape(&["example", name], &root());
        assert_eq!(stdout(&o), text);
        assert!(
            text.contains(&format!("`resetshape example {name}`")),
            "the template {name} does not name itself"
        );
        // Derived values are not written into the templates (they are printed by design).
        let keys: Vec<&str> = text.lines().filter(|l| !l.starts_with('#')).collect();
        assert!(
            !keys.iter().any(|l| l.starts_with("kappas")),
            "{name}: a fixed κ list"
        );
        assert!(!text.contains("alpha = 1.2"), "{name}: a derived α");
        // The bounded shaped tuner of p621-shaped-df runs for minutes: its design is
        // df_tuning::the_built_in_example_designs_it.
        if name == "p621-shaped-df" {
            continue;
        }
        let configs = root().join("configs");
        let source = ConfigSource::Text {
            text,
            origin: name,
            base_dir: &configs,
        };
        let (_, problem, _) = load_from(&source).unwrap_or_else(|e| panic!("{name}: {e}"));
        let report = resetshape_app::design::design_with(
            &problem,
            resetshape_app::design::Scope::Loops,
            &NoProgress,
        )
        .unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(
            report.cglp.is_some() || report.reset.is_some(),
            "{name}: no reset loop"
        );
    }
    // The p621 template leaves α to the design, which prints the default α of γ = 0.3,
    // √(1 + θ∞²) with θ∞ = 4·0.7/(π·1.3) (closed form): 1.2124 (the old comment said 1.2125).
    let theta = 4.0 * 0.7 / (std::f64::consts::PI * 1.3);
    let alpha = (1.0 + theta * theta).sqrt();
    assert_eq!(format!("{alpha:.4}"), "1.2124");
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("p.toml"), resetshape_app::config::P621_TOML).unwrap();
    let o = resetshape(&["design", "p.toml", "--quiet"], dir.path());
    assert!(stdout(&o).contains("α 1.2124"), "design prints another α");
}

#[test]
fn config_default_kappas_follow_kappa_max_and_outside_values_warn() {
    // Reference: the rule of the reference (1, 1.3 or the midpoint, κ̄), by hand.
    use resetshape_app::config::defaults::kappas;
    assert_eq!(kappas(1.6165), vec![1.0, 1.3, 1.6165]);
    assert_eq!(kappas(1.5), vec![1.0, 1.3, 1.5]);
    assert_eq!(kappas(1.2), vec![1.0, 1.1, 1.2]);
    assert_eq!(kappas(1.0), vec![1.0]);
    // kappa_max = 1.5 with the p621 template: simulate runs up to 1.5, not 1.6165.
    let dir = tempfile::tempdir().unwrap();
    let text = resetshape_app::config::P621_TOML.replace("kappa_max = 1.6165", "kappa_max = 1.5");
    std::fs::write(dir.path().join("c.toml"), &text).unwrap();
    let o = resetshape(&["simulate", "c.toml", "--json", "-"], dir.path());
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let mut seen: Vec<f64> = v["cases"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["kappa"].as_f64().unwrap())
        .collect();
    seen.dedup();
    seen.sort_by(f64::total_cmp);
    seen.dedup();
    assert_eq!(seen, vec![1.0, 1.3, 1.5]);
    assert!(v.get("kappas_outside").is_none());
    // A listed κ above κ̄ is simulated with a warning naming it.
    let text = text.replace(
        "duration_s = 0.03\n",
        "duration_s = 0.005\nkappas = [1.0, 1.6165]\n",
    );
    std::fs::write(dir.path().join("c.toml"), &text).unwrap();
    let o = resetshape(&["simulate", "c.toml"], dir.path());
    let out = stdout(&o);
    assert!(
        out.contains(
            "warning: simulation.kappas[1] = 1.6165 lies outside the design's κ interval [1, 1.5]"
        ),
        "{out}"
    );
}

#[test]
fn config_save_config_fixes_the_tuned_design_bit_for_bit() {
    // Reference: the tuned design's own numbers (JSON, round-trip f64): the saved fixed
    // configuration gives the same CgLp, KP, fc, PM over κ, stability and simulated cases,
    // without tuning (no evaluations, no tuner output).
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let shaped = root().join("configs/p621_shaped.toml");
    let shaped = shaped.to_str().unwrap();
    let o = resetshape(
        &[
            "design",
            shaped,
            "--quiet",
            "--save-config",
            "s_fixed.toml",
            "--json",
            "tuned.json",
        ],
        d,
    );
    assert!(stdout(&o).contains("fixed configuration: s_fixed.toml"));
    let saved = std::fs::read_to_string(d.join("s_fixed.toml")).unwrap();
    assert!(saved.contains("mode = \"fixed\""), "{saved}");
    assert!(
        saved.contains("evaluations"),
        "the comment block has the tuning's result"
    );
    assert!(
        saved.contains("# resetshape — the P-621 problem"),
        "the user's comments kept"
    );
    let o = resetshape(&["design", "s_fixed.toml", "--json", "-"], d);
    let fixed: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let tuned: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("tuned.json")).unwrap()).unwrap();
    for key in [
        "fr_hz",
        "ff_hz",
        "gamma",
        "alpha",
        "shaping",
        "kp",
        "fc_hz",
        "pm_deg",
        "pm_deg_min_over_kappa",
        "pm_deg_max_over_kappa",
        "fc_mean_hz",
        "robust",
        "stability",
        "sidf",
    ] {
        assert_eq!(fixed["cglp"][key], tuned["cglp"][key], "cglp.{key}");
        assert!(!fixed["cglp"][key].is_null(), "cglp.{key}");
    }
    assert_eq!(fixed["linear"], tuned["linear"]);
    assert_eq!(fixed["nonrobust_linear"], tuned["nonrobust_linear"]);
    assert_eq!(fixed["cglp"]["kp_from"], "config");
    assert!(fixed["cglp"].get("evaluations").is_none());
    let text = stdout(&resetshape(&["design", "s_fixed.toml"], d));
    assert!(!text.contains("evaluations"), "{text}");
    // simulate: the same cases.
    let sim = |config: &str| -> serde_json::Value {
        let text = config_with_short_run(&std::fs::read_to_string(config).unwrap());
        let name = format!(
            "short_{}",
            Path::new(config).file_name().unwrap().to_str().unwrap()
        );
        std::fs::write(d.join(&name), text).unwrap();
        serde_json::from_str(&stdout(&resetshape(&["simulate", &name, "--json", "-"], d))).unwrap()
    };
    let a = sim(shaped);
    let b = sim(d.join("s_fixed.toml").to_str().unwrap());
    let cglp = |v: &serde_json::Value| -> Vec<serde_json::Value> {
        v["cases"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|c| c["controller"] == "cglp")
            .cloned()
            .collect()
    };
    assert!(!cglp(&a).is_empty());
    assert_eq!(cglp(&a), cglp(&b));
}

/// A 5 ms simulation of `text` (the cases are compared, not their length).
fn config_with_short_run(text: &str) -> String {
    if text.contains("[simulation]") {
        text.replace("duration_s = 0.03", "duration_s = 0.005")
    } else {
        format!("{text}\n[simulation]\nduration_s = 0.005\n")
    }
}

#[test]
fn config_save_config_refuses_the_input_and_keeps_paths() {
    // Reference: the file rules (files.rs, output.rs): the input configuration is never
    // replaced, a folder is not replaced, nothing is left on failure; a relative FRF path
    // is rewritten for the saved file's folder and still names the same data.
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("c.toml"), resetshape_app::config::P621_TUNED_TOML).unwrap();
    let before = std::fs::read_to_string(d.join("c.toml")).unwrap();
    for dest in ["c.toml", "./c.toml"] {
        let o = resetshape(&["design", "c.toml", "--quiet", "--save-config", dest], d);
        assert!(!o.status.success());
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(
            e.contains("--save-config") && e.contains("input configuration"),
            "{e}"
        );
    }
    assert_eq!(std::fs::read_to_string(d.join("c.toml")).unwrap(), before);
    std::fs::create_dir(d.join("folder")).unwrap();
    let o = resetshape(
        &["design", "c.toml", "--quiet", "--save-config", "folder"],
        d,
    );
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--save-config"));
    let names: BTreeSet<String> = std::fs::read_dir(d)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, BTreeSet::from(["c.toml".into(), "folder".into()]));
    // The FRF template in configs/, saved into the temporary folder.
    let frf = root().join("configs/p621_frf.toml");
    let o = resetshape(
        &[
            "design",
            frf.to_str().unwrap(),
            "--quiet",
            "--save-config",
            "f.toml",
            "--json",
            "a.json",
        ],
        d,
    );
    stdout(&o);
    let saved = std::fs::read_to_string(d.join("f.toml")).unwrap();
    assert!(!saved.contains("csv = \"../data/"), "{saved}");
    let o = resetshape(&["design", "f.toml", "--json", "b.json"], d);
    stdout(&o);
    let read = |n: &str| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(d.join(n)).unwrap()).unwrap()
    };
    assert_eq!(
        read("a.json")["cglp"]["fc_hz"],
        read("b.json")["cglp"]["fc_hz"]
    );
}

#[test]
fn config_save_config_with_a_target_leaves_kp_to_it_and_the_saved_file_exports_the_same() {
    // Reference: the source configuration's own design and export. A `kp` written into
    // `[cglp]` would also be the target's, whose sampled loop (20 kHz, one sample of delay)
    // needs Proposition 1 of its own: with it, the saved p621-target lost its band (export
    // refused it, PM 47.93° at κ̄). The saved file must design and export as its source.
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let target = root().join("configs/p621_target.toml");
    let target = target.to_str().unwrap();
    stdout(&resetshape(
        &[
            "design",
            target,
            "--quiet",
            "--save-config",
            "t_fixed.toml",
            "--json",
            "source.json",
        ],
        d,
    ));
    let saved = std::fs::read_to_string(d.join("t_fixed.toml")).unwrap();
    let table: toml::Value = toml::from_str(&saved).unwrap();
    assert!(table["cglp"].get("kp").is_none(), "{saved}");
    assert!(saved.contains("kp is not written"), "{saved}");
    let again: serde_json::Value = serde_json::from_str(&stdout(&resetshape(
        &["design", "t_fixed.toml", "--json", "-"],
        d,
    )))
    .unwrap();
    let source: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("source.json")).unwrap()).unwrap();
    for key in ["cglp", "linear", "implementation"] {
        assert_eq!(again[key], source[key], "{key}");
    }
    for (config, out) in [(target, "a"), ("t_fixed.toml", "b")] {
        stdout(&resetshape(&["export", config, "--out", out, "--quiet"], d));
    }
    let read = |p: &str| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(d.join(p)).unwrap()).unwrap()
    };
    let (a, b) = (read("a/sampled_loop.json"), read("b/sampled_loop.json"));
    for key in ["kp", "pm_band_deg", "sampled_loop"] {
        assert_eq!(a[key], b[key], "sampled_loop.json {key}");
    }
}

#[test]
fn config_save_config_of_a_tuned_cglp_for_a_target_says_the_target_tuning_is_not_kept() {
    // A tuned CgLp with [implementation] is tuned again on the sampled loop; the fixed file
    // keeps the continuous tuning only, and its comment says so with the target's values
    // (reference: the design's JSON, implementation.cglp.tuned_for_target).
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let mut text = std::fs::read_to_string(root().join("configs/p621_tuned.toml")).unwrap();
    text.push_str("\n[implementation]\nfs_hz = 20000.0\ncomputational_delay = true\n");
    std::fs::write(d.join("tt.toml"), text).unwrap();
    stdout(&resetshape(
        &[
            "design",
            "tt.toml",
            "--quiet",
            "--save-config",
            "tt_fixed.toml",
            "--json",
            "tt.json",
        ],
        d,
    ));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("tt.json")).unwrap()).unwrap();
    let t = &v["implementation"]["cglp"]["tuned_for_target"];
    let saved = std::fs::read_to_string(d.join("tt_fixed.toml")).unwrap();
    let line = format!(
        "# Not kept: the tuning again on the target's sampled loop (fr {:.1} Hz, ff {:.1} Hz",
        t["fr_hz"].as_f64().unwrap(),
        t["ff_hz"].as_f64().unwrap()
    );
    assert!(saved.contains(&line), "{line}\n{saved}");
}
