//! The five input surfaces: each a generator of cases from a seed and the corpus.

use crate::rng::Rng;
use crate::run::{Case, Entry, Naming, Role, Runner};
use std::path::{Path, PathBuf};
use std::process::Command;

pub const TARGETS: [&str; 5] = ["config", "flags", "model", "data", "output"];

/// The seed inputs: the repository's configurations, data and the examples and models the
/// binary itself writes.
pub struct Corpus {
    pub configs: Vec<(String, String)>,
    pub frf: Vec<u8>,
    pub loops: Vec<u8>,
    pub bw_loops: Vec<u8>,
    /// (name, JSON text): fitted PI and Bouc–Wen models, the generating ones of `data/`.
    pub models: Vec<(String, String)>,
}

fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

impl Corpus {
    pub fn load(repo: &Path, bin: &Path) -> Corpus {
        let mut configs = Vec::new();
        let mut names: Vec<PathBuf> = std::fs::read_dir(repo.join("configs"))
            .expect("configs/")
            .flatten()
            .map(|e| e.path())
            .filter(|p| p.extension().is_some_and(|e| e == "toml"))
            .collect();
        names.sort();
        for p in names {
            let name = p.file_stem().unwrap().to_string_lossy().into_owned();
            let text = String::from_utf8_lossy(&read(&p)).into_owned();
            // The bounded shaped tuner of p621_shaped_df runs for minutes by design (with
            // progress; tests/it/df_tuning.rs runs it): not a seconds-per-input base.
            if name == "p621_shaped_df" {
                continue;
            }
            // A base may only name the data files the cases carry (`data_entries`).
            if text
                .split("../data/")
                .skip(1)
                .any(|t| !DATA_FILES.iter().any(|f| t.starts_with(f)))
            {
                continue;
            }
            configs.push((name, text));
        }
        for ex in ["p621", "p621-tuned", "p621-shaped"] {
            let out = Command::new(bin)
                .args(["example", ex])
                .output()
                .expect("resetshape example");
            assert!(out.status.success(), "resetshape example {ex}");
            configs.push((
                format!("example {ex}"),
                String::from_utf8_lossy(&out.stdout).into_owned(),
            ));
        }
        let data = repo.join("data");
        let loops = read(&data.join("p621_synthetic_loops.csv"));
        let mut models = Vec::new();
        for (name, model) in [("pi", "pi"), ("bw", "bouc-wen")] {
            let dir = tempfile::tempdir().unwrap();
            let m = dir.path().join("m.json");
            let st = Command::new(bin)
                .args(["hysteresis", "fit"])
                .arg(data.join("p621_synthetic_loops.csv"))
                .args(["--model", model, "--out"])
                .arg(&m)
                .output()
                .expect("resetshape hysteresis fit");
            assert!(st.status.success(), "hysteresis fit --model {model}");
            models.push((
                format!("fitted {name}"),
                std::fs::read_to_string(&m).unwrap(),
            ));
        }
        for f in [
            "p621_synthetic_pi_true.json",
            "p621_synthetic_bouc_wen_true.json",
        ] {
            models.push((
                f.to_string(),
                String::from_utf8_lossy(&read(&data.join(f))).into_owned(),
            ));
        }
        Corpus {
            configs,
            frf: read(&data.join("p621_frf_noisy.csv")),
            loops,
            bw_loops: read(&data.join("p621_synthetic_bouc_wen.csv")),
            models,
        }
    }

    /// The data files a configuration in `cfg/` names as `../data/...`.
    fn data_entries(&self) -> Vec<Entry> {
        vec![
            Entry::file("data/p621_frf_noisy.csv", self.frf.clone(), Role::Input),
            Entry::file(
                "data/p621_synthetic_loops.csv",
                self.loops.clone(),
                Role::Input,
            ),
        ]
    }
    fn pi_model(&self) -> Entry {
        Entry::file("model/pi.json", self.models[0].1.clone(), Role::Input)
    }
}

/// Numbers at the edges and beyond them.
const EXTREMES: [f64; 20] = [
    1e300,
    -1e300,
    1e-300,
    -1e-300,
    0.0,
    -0.0,
    -1.0,
    1e308,
    1e12,
    1.0001e12,
    1e-12,
    9.9e-13,
    1e9,
    1.0000001e9,
    1e-6,
    9.9e-7,
    1e7,
    2.0,
    0.5,
    65.0,
];

fn extreme(rng: &mut Rng) -> f64 {
    if rng.below(4) == 0 {
        // log-uniform over the whole range of f64, either sign
        let e = rng.range_f64(-320.0, 308.0);
        let x = 10f64.powf(e);
        if rng.below(2) == 0 {
            -x
        } else {
            x
        }
    } else {
        EXTREMES[rng.below(EXTREMES.len())]
    }
}

/// The documented bound of a configuration key, `Some(reason)` when `x` breaks it.
fn out_of_bounds(key: &str, x: f64) -> Option<String> {
    let r = |lo: f64, hi: f64, what: &str| {
        (!(lo..=hi).contains(&x)).then(|| format!("{key} = {x:e} outside {what} [{lo:e}, {hi:e}]"))
    };
    if !x.is_finite() {
        return Some(format!("{key} = {x} is not finite"));
    }
    if key == "prewarp_hz" && x == 0.0 && x.is_sign_positive() {
        None // documented: plain Tustin, no pre-warping
    } else if key.ends_with("_hz") {
        r(1e-6, 1e9, "the frequency limits")
    } else if ["ke", "km", "k", "kp"].contains(&key) {
        r(1e-12, 1e12, "the gain limits")
    } else if key == "amplitude" {
        (x.abs() > 1e12).then(|| format!("{key} = {x:e} beyond the amplitude limit 1e12"))
    } else if key == "kappa_max" {
        r(1.0, 1e3, "κ")
    } else if key.starts_with("zeta") {
        r(0.0, 1e3, "the damping limits")
    } else if key == "gamma" || key == "gamma_min" {
        r(-1.0, 1.0, "γ")
    } else if key == "points" {
        (x > 1e5).then(|| format!("{key} = {x:e} beyond the grid limit 1e5"))
    } else if key == "kappa_points" {
        (x > 1001.0).then(|| format!("{key} = {x:e} beyond 1001"))
    } else {
        None
    }
}

// ---------------------------------------------------------------- configuration

#[derive(Clone, Debug)]
enum Seg {
    Key(String),
    Idx(usize),
}

fn path_string(p: &[Seg]) -> String {
    let mut s = String::new();
    for seg in p {
        match seg {
            Seg::Key(k) => {
                if !s.is_empty() {
                    s.push('.');
                }
                s.push_str(k);
            }
            Seg::Idx(i) => s.push_str(&format!("[{i}]")),
        }
    }
    s
}

fn leaf_key(p: &[Seg]) -> String {
    p.iter()
        .rev()
        .find_map(|s| match s {
            Seg::Key(k) => Some(k.clone()),
            _ => None,
        })
        .unwrap_or_default()
}

/// A document whose paths the mutators walk: TOML and JSON alike.
trait Tree {
    /// Each child with its segment (a key or an index), in order.
    fn children(&self) -> Vec<(Seg, &Self)>;
}

impl Tree for toml::Value {
    fn children(&self) -> Vec<(Seg, &Self)> {
        match self {
            toml::Value::Table(t) => t.iter().map(|(k, x)| (Seg::Key(k.clone()), x)).collect(),
            toml::Value::Array(a) => a
                .iter()
                .enumerate()
                .map(|(i, x)| (Seg::Idx(i), x))
                .collect(),
            _ => Vec::new(),
        }
    }
}

impl Tree for serde_json::Value {
    fn children(&self) -> Vec<(Seg, &Self)> {
        match self {
            serde_json::Value::Object(o) => {
                o.iter().map(|(k, x)| (Seg::Key(k.clone()), x)).collect()
            }
            serde_json::Value::Array(a) => a
                .iter()
                .enumerate()
                .map(|(i, x)| (Seg::Idx(i), x))
                .collect(),
            _ => Vec::new(),
        }
    }
}

/// Every path below `v` (prefixed by `here`), parents before their children.
fn tree_paths<T: Tree>(v: &T, here: &mut Vec<Seg>, out: &mut Vec<Vec<Seg>>) {
    for (seg, x) in v.children() {
        here.push(seg);
        out.push(here.clone());
        tree_paths(x, here, out);
        here.pop();
    }
}

fn toml_get<'a>(v: &'a mut toml::Value, p: &[Seg]) -> Option<&'a mut toml::Value> {
    let mut cur = v;
    for seg in p {
        cur = match (seg, cur) {
            (Seg::Key(k), toml::Value::Table(t)) => t.get_mut(k)?,
            (Seg::Idx(i), toml::Value::Array(a)) => a.get_mut(*i)?,
            _ => return None,
        };
    }
    Some(cur)
}

fn toml_ref<'a>(v: &'a toml::Value, p: &[Seg]) -> Option<&'a toml::Value> {
    let mut cur = v;
    for seg in p {
        cur = match (seg, cur) {
            (Seg::Key(k), toml::Value::Table(t)) => t.get(k)?,
            (Seg::Idx(i), toml::Value::Array(a)) => a.get(*i)?,
            _ => return None,
        };
    }
    Some(cur)
}

fn toml_remove(v: &mut toml::Value, p: &[Seg]) {
    let (last, parent) = p.split_last().unwrap();
    if let Some(par) = toml_get(v, parent) {
        match (last, par) {
            (Seg::Key(k), toml::Value::Table(t)) => {
                t.remove(k);
            }
            (Seg::Idx(i), toml::Value::Array(a)) if *i < a.len() => {
                a.remove(*i);
            }
            _ => {}
        }
    }
}

/// The commands a configuration goes through (CFG is the file).
const CONFIG_COMMANDS: [&[&str]; 6] = [
    &["design", "cfg/c.toml", "--json", "design.json", "--quiet"],
    &[
        "simulate",
        "cfg/c.toml",
        "--json",
        "sim.json",
        "--csv",
        "traces",
    ],
    &[
        "analyze",
        "cfg/c.toml",
        "--csv",
        "curves",
        "--points",
        "200",
    ],
    &[
        "verify",
        "cfg/c.toml",
        "--hysteresis",
        "model/pi.json",
        "--travels-v",
        "1,5",
        "--no-recommend",
        "--json",
        "verify.json",
    ],
    &[
        "export",
        "cfg/c.toml",
        "--fs-hz",
        "20000",
        "--allow-outside-band",
        "--out",
        "ctrl",
    ],
    &["design", "cfg/c.toml", "--report", "rep", "--quiet"],
];

/// The data files every case carries under `data/` (`Corpus::data_entries`).
const DATA_FILES: [&str; 2] = ["p621_frf_noisy.csv", "p621_synthetic_loops.csv"];

/// The configuration target's case `i`: one base configuration, one to three mutations,
/// one command. `mutations == 0` is the base itself.
pub fn config_case(c: &Corpus, rng: &mut Rng, base: usize, cmd: usize, mutate: bool) -> Case {
    let (name, text) = &c.configs[base];
    // a measured FRF has no time-domain model: simulate, verify and export refuse it
    let cmd = if text.contains("kind = \"frf\"") && [1, 3, 4].contains(&cmd) {
        0
    } else if text.contains("delay_s") && cmd == 3 {
        // `verify` runs the hysteretic loop exactly: a delayed loop is refused, as documented
        0
    } else {
        cmd
    };
    let mut v =
        toml::Value::Table(toml::from_str::<toml::Table>(text).expect("a base config parses"));
    let mut labels = Vec::new();
    let mut naming: Option<Naming> = None;
    let mut refuse: Option<String> = None;
    if mutate {
        let n = 1 + usize::from(rng.below(4) == 0) + usize::from(rng.below(8) == 0);
        for _ in 0..n {
            let (l, nm, rf) = mutate_toml(&mut v, rng);
            labels.push(l);
            // a later mutation may undo an earlier one: the checks of one mutation only
            if n == 1 {
                naming = nm;
                refuse = rf;
            }
        }
    }
    let out = toml::to_string(&v).unwrap_or_else(|e| format!("# unserialisable: {e}\n"));
    let mut case = Case::new(
        "config",
        format!(
            "{name}: {}",
            if labels.is_empty() {
                "unmutated".into()
            } else {
                labels.join("; ")
            }
        ),
        CONFIG_COMMANDS[cmd],
    )
    .with(Entry::file("cfg/c.toml", out, Role::Input))
    .with(c.pi_model());
    for e in c.data_entries() {
        case = case.with(e);
    }
    case.naming = naming;
    case.must_refuse = refuse;
    if !mutate {
        case.must_accept = Some("an unmutated configuration".into());
    }
    case
}

type Mutation = (String, Option<Naming>, Option<String>);

fn naming_for(p: &[Seg]) -> Naming {
    let full = path_string(p);
    let mut names = vec![full];
    // An element of a list of numbers may be named by the list.
    if matches!(p.last(), Some(Seg::Idx(_))) {
        names.push(path_string(&p[..p.len() - 1]));
    }
    let parent = (p.len() > 1).then(|| path_string(&p[..p.len() - 1]));
    // the key as the user's line shows it (a list element: the list's key)
    let leaf = Some(leaf_key(p)).filter(|k| !k.is_empty());
    Naming {
        names,
        parent,
        only_when: None,
        leaf,
    }
}

fn mutate_toml(v: &mut toml::Value, rng: &mut Rng) -> Mutation {
    let mut paths = Vec::new();
    tree_paths(v, &mut Vec::new(), &mut paths);
    let p = paths[rng.below(paths.len())].clone();
    let ps = path_string(&p);
    let key = leaf_key(&p);
    let node = toml_get(v, &p).unwrap().clone();
    let is_num = matches!(node, toml::Value::Float(_) | toml::Value::Integer(_));
    match rng.below(10) {
        0 => {
            toml_remove(v, &p);
            let mut n = naming_for(&p);
            n.only_when = Some("missing".into());
            (format!("deleted {ps}"), Some(n), None)
        }
        1..=3 if is_num => {
            let x = extreme(rng);
            let rf = out_of_bounds(&key, x);
            *toml_get(v, &p).unwrap() = toml::Value::Float(x);
            (
                format!("{ps} = {x:e}"),
                rf.as_ref().map(|_| naming_for(&p)),
                rf,
            )
        }
        4 if is_num => {
            let x = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY][rng.below(3)];
            *toml_get(v, &p).unwrap() = toml::Value::Float(x);
            (
                format!("{ps} = {x}"),
                Some(naming_for(&p)),
                Some(format!("{ps} = {x}")),
            )
        }
        5 => {
            let (w, new) = match rng.below(6) {
                0 => ("\"nan\"", toml::Value::String("nan".into())),
                1 => ("\"NaN\"", toml::Value::String("NaN".into())),
                2 => ("\"bogus\"", toml::Value::String("bogus".into())),
                3 => ("true", toml::Value::Boolean(true)),
                4 => ("[1.0]", toml::Value::Array(vec![toml::Value::Float(1.0)])),
                _ => ("{x = 1}", toml::Value::Table(toml::toml! { x = 1 })),
            };
            let changed_type = std::mem::discriminant(&node) != std::mem::discriminant(&new)
                && !(matches!(node, toml::Value::Array(_)) && matches!(new, toml::Value::Array(_)));
            let string_value = matches!(new, toml::Value::String(_));
            // A string where a string belongs: "bogus" is a valid name (`name` of a `tf`
            // block, a label) and no valid choice; "nan" and "NaN" are neither (a label
            // that reads as a failed number is refused).
            let label_ok = key == "name" && w == "\"bogus\"";
            let rf = (changed_type
                || (string_value && matches!(node, toml::Value::String(_)) && !label_ok))
                .then(|| format!("{ps} = {w} (was {})", type_name(&node)));
            *toml_get(v, &p).unwrap() = new;
            (
                format!("{ps} = {w}"),
                rf.as_ref().map(|_| naming_for(&p)),
                rf,
            )
        }
        6 => {
            // Huge or empty lists: repeat an array's first element.
            let arrays: Vec<&Vec<Seg>> = paths
                .iter()
                .filter(|q| matches!(toml_ref(v, q), Some(toml::Value::Array(_))))
                .collect();
            if arrays.is_empty() {
                return ("no list to grow".into(), None, None);
            }
            let q = arrays[rng.below(arrays.len())].clone();
            let n = [0usize, 1, 65, 1001, 20_000][rng.below(5)];
            let a = toml_get(v, &q).unwrap();
            if let toml::Value::Array(a) = a {
                let first = a.first().cloned().unwrap_or(toml::Value::Float(1.0));
                *a = vec![first; n];
            }
            let qs = path_string(&q);
            let limited = [
                "simulation.kappas",
                "simulation.references",
                "uncertainty.ranges_v",
            ];
            let rf = (n > 64 && limited.contains(&qs.as_str()))
                .then(|| format!("{qs} with {n} entries (limit 64)"));
            (
                format!("{qs} × {n}"),
                rf.as_ref().map(|_| naming_for(&q)),
                rf,
            )
        }
        7 => {
            // An unknown key in a table (the node's table, or the root).
            let tp: Vec<Seg> = if matches!(node, toml::Value::Table(_)) {
                p.clone()
            } else {
                p[..p.len() - 1].to_vec()
            };
            if let Some(toml::Value::Table(t)) = toml_get(v, &tp) {
                t.insert("bogus_key".into(), toml::Value::Float(1.0));
                let full = if tp.is_empty() {
                    "bogus_key".to_string()
                } else {
                    format!("{}.bogus_key", path_string(&tp))
                };
                let n = Naming {
                    names: vec![full.clone(), "bogus_key".into()],
                    parent: None,
                    only_when: None,
                    leaf: None,
                };
                (
                    format!("unknown key {full}"),
                    Some(n),
                    Some(format!("unknown key {full}")),
                )
            } else {
                ("unknown key under a list".into(), None, None)
            }
        }
        8 => {
            // A table under a wrong name.
            if let toml::Value::Table(t) = v {
                let keys: Vec<String> = t.keys().cloned().collect();
                let k = keys[rng.below(keys.len())].clone();
                let x = t.remove(&k).unwrap();
                let wrong = format!("{k}s");
                t.insert(wrong.clone(), x);
                let n = Naming {
                    names: vec![wrong.clone()],
                    parent: None,
                    only_when: None,
                    leaf: None,
                };
                (
                    format!("[{k}] renamed [{wrong}]"),
                    Some(n),
                    Some(format!("unknown table {wrong}")),
                )
            } else {
                unreachable!()
            }
        }
        _ => {
            // An integer where a float is, or a negative count.
            let x: i64 = [0, -1, 1, 3, 1_000_000_000_000, i64::MAX][rng.below(6)];
            let rf = if is_num {
                out_of_bounds(&key, x as f64)
            } else {
                Some(format!("{ps} = {x} (was {})", type_name(&node)))
            };
            *toml_get(v, &p).unwrap() = toml::Value::Integer(x);
            (
                format!("{ps} = {x} (integer)"),
                rf.as_ref().map(|_| naming_for(&p)),
                rf,
            )
        }
    }
}

fn type_name(v: &toml::Value) -> &'static str {
    match v {
        toml::Value::String(_) => "a string",
        toml::Value::Integer(_) => "an integer",
        toml::Value::Float(_) => "a float",
        toml::Value::Boolean(_) => "a boolean",
        toml::Value::Datetime(_) => "a date",
        toml::Value::Array(_) => "a list",
        toml::Value::Table(_) => "a table",
    }
}

// ---------------------------------------------------------------- flags

#[derive(Clone, Copy)]
enum Val {
    Float,
    Int,
    List,
    Enum(&'static [&'static str]),
    Text,
}

struct FlagSpec {
    base: &'static [&'static str],
    flags: &'static [(&'static str, Val)],
    switches: &'static [&'static str],
}

const FLAG_SPECS: [FlagSpec; 10] = [
    FlagSpec {
        base: &["design", "cfg/c.toml", "--json", "out.json"],
        flags: &[],
        switches: &["--quiet", "--png"],
    },
    FlagSpec {
        base: &["simulate", "cfg/c.toml", "--json", "out.json"],
        flags: &[("--fs-hz", Val::Float)],
        switches: &[],
    },
    FlagSpec {
        base: &[
            "analyze",
            "cfg/c.toml",
            "--csv",
            "curves",
            "--points",
            "200",
        ],
        flags: &[
            ("--f-min-hz", Val::Float),
            ("--f-max-hz", Val::Float),
            ("--points", Val::Int),
            ("--harmonics", Val::Int),
            ("--samples-per-period", Val::Int),
        ],
        switches: &["--exact"],
    },
    FlagSpec {
        base: &[
            "verify",
            "cfg/c.toml",
            "--hysteresis",
            "model/pi.json",
            "--travels-v",
            "1",
            "--no-recommend",
            "--json",
            "out.json",
        ],
        flags: &[
            ("--travels-v", Val::List),
            ("--sine-hz", Val::Float),
            ("--compensator", Val::Text),
        ],
        switches: &["--compensated"],
    },
    FlagSpec {
        base: &[
            "export",
            "cfg/c.toml",
            "--fs-hz",
            "20000",
            "--allow-outside-band",
            "--out",
            "ctrl",
        ],
        flags: &[
            ("--fs-hz", Val::Float),
            ("--discretization", Val::Enum(&["tustin", "zoh"])),
            ("--prewarp-hz", Val::Float),
            (
                "--controller",
                Val::Enum(&["cglp", "robust-linear", "cglp-tuned"]),
            ),
            (
                "--format",
                Val::Enum(&["c", "rust", "json", "c,rust", "c,c", "json,rust,c"]),
            ),
            ("--precision", Val::Enum(&["f64", "f32"])),
            ("--prefix", Val::Text),
            ("--reset-band", Val::Float),
            ("--pm-tolerance-deg", Val::Float),
        ],
        switches: &["--quiet"],
    },
    FlagSpec {
        base: &["hosidf", "--json", "out.json"],
        flags: &[
            ("--fr-hz", Val::Float),
            ("--gamma", Val::Float),
            ("--element", Val::Enum(&["fore", "clegg", "sore", "gfore"])),
            ("--zeta", Val::Float),
            ("--harmonics", Val::Int),
            ("--f-min-hz", Val::Float),
            ("--f-max-hz", Val::Float),
            ("--points", Val::Int),
        ],
        switches: &[],
    },
    FlagSpec {
        base: &["example", "p621"],
        flags: &[],
        switches: &[],
    },
    FlagSpec {
        base: &[
            "hysteresis",
            "fit",
            "data/p621_synthetic_loops.csv",
            "--json",
            "out.json",
        ],
        flags: &[
            ("--model", Val::Enum(&["pi", "bouc-wen"])),
            ("--plays", Val::Int),
        ],
        switches: &[],
    },
    FlagSpec {
        base: &[
            "hysteresis",
            "gain",
            "model/pi.json",
            "--amplitudes-v",
            "1,5",
            "--json",
            "out.json",
        ],
        flags: &[("--amplitudes-v", Val::List), ("--offset-v", Val::Float)],
        switches: &["--compensated"],
    },
    FlagSpec {
        base: &[
            "hysteresis",
            "steps",
            "model/pi.json",
            "--travels-v",
            "1",
            "--json",
            "out.json",
        ],
        flags: &[("--travels-v", Val::List)],
        switches: &["--compensated"],
    },
];

const FLOAT_WORDS: [&str; 16] = [
    "nan", "NaN", "inf", "-inf", "abc", "", " 1", "0x10", "1_000", "1e", "--", "1e999", "-1e999",
    "1,2", "+1", "١",
];
const INT_WORDS: [&str; 18] = [
    "0",
    "1",
    "2",
    "3",
    "-1",
    "1001",
    "1002",
    "65536",
    "65537",
    "100000",
    "100001",
    "1000000",
    "4294967297",
    "18446744073709551616",
    "1.5",
    "abc",
    "",
    "1e3",
];

fn float_text(rng: &mut Rng) -> String {
    if rng.below(4) == 0 {
        FLOAT_WORDS[rng.below(FLOAT_WORDS.len())].to_string()
    } else {
        format!("{:e}", extreme(rng))
    }
}

/// A flag's bound, `Some(reason)` when `text` breaks what the README documents.
fn flag_out_of_bounds(flag: &str, text: &str) -> Option<String> {
    let x: f64 = text.trim().parse().ok()?;
    let bad = |lo: f64, hi: f64| !(lo..=hi).contains(&x);
    let why = || Some(format!("{flag} {text} outside the documented limits"));
    if !x.is_finite() {
        return why();
    }
    let out = match flag {
        "--fs-hz" => bad(1e-300, 1e7),
        // 0 (not −0) is documented: plain Tustin, no pre-warping.
        "--prewarp-hz" if x == 0.0 && x.is_sign_positive() => false,
        f if f.ends_with("-hz") => bad(1e-6, 1e9),
        "--gamma" => bad(-1.0, 1.0),
        "--zeta" => bad(0.0, 1e3),
        "--points" => x > 1e5,
        "--harmonics" => x > 1001.0,
        "--samples-per-period" => x > 65536.0,
        "--plays" => bad(1.0, 1000.0),
        "--offset-v" => x.abs() > 1e12,
        _ => false,
    };
    if out {
        why()
    } else {
        None
    }
}

pub fn flags_case(c: &Corpus, rng: &mut Rng) -> Case {
    let spec = &FLAG_SPECS[rng.below(FLAG_SPECS.len())];
    let mut args: Vec<String> = spec.base.iter().map(|s| s.to_string()).collect();
    let mut labels = Vec::new();
    let mut naming = None;
    let mut refuse = None;
    // Every flag this case gives (a parse error may name any of them).
    let mut given: Vec<String> = Vec::new();
    let n_flags = if spec.flags.is_empty() {
        0
    } else {
        1 + usize::from(rng.below(3) == 0)
    };
    for k in 0..n_flags {
        let (flag, kind) = spec.flags[rng.below(spec.flags.len())];
        let value = match kind {
            Val::Float => float_text(rng),
            Val::Int => {
                if rng.below(3) == 0 {
                    float_text(rng)
                } else {
                    INT_WORDS[rng.below(INT_WORDS.len())].to_string()
                }
            }
            Val::List => {
                let n = [0usize, 1, 2, 16, 17, 64, 65, 1000][rng.below(8)];
                match rng.below(6) {
                    0 => [",", "1,", ",1", "1,,2", " 1 , 2 ", "1;2"][rng.below(6)].to_string(),
                    _ => (0..n)
                        .map(|_| float_text(rng))
                        .collect::<Vec<_>>()
                        .join(","),
                }
            }
            Val::Enum(vals) => {
                if rng.below(3) == 0 {
                    ["bogus", "", "C", "TUSTIN"][rng.below(4)].to_string()
                } else {
                    vals[rng.below(vals.len())].to_string()
                }
            }
            Val::Text => [
                "x",
                "",
                "1abc",
                "int",
                "a b",
                "name-with-dash",
                "model/pi.json",
                "cfg/c.toml",
                "ü",
                "_",
                "main",
            ][rng.below(11)]
            .to_string(),
        };
        // `--flag=value` when the value starts with '-' (as a user must write it), and at
        // random otherwise.
        let joined = value.starts_with('-') || rng.below(4) == 0;
        let push = |args: &mut Vec<String>| {
            if joined {
                args.push(format!("{flag}={value}"));
            } else {
                args.push(flag.to_string());
                args.push(value.clone());
            }
        };
        given.push(flag.to_string());
        // Replace the flag where the base gives it, else append it (or give it twice).
        if let Some(i) = args.iter().position(|a| a == flag) {
            if rng.below(6) == 0 {
                push(&mut args);
                labels.push(format!("{flag} twice ({value:?})"));
            } else {
                args.remove(i + 1);
                args.remove(i);
                push(&mut args);
                labels.push(format!("{flag} {value:?}"));
            }
        } else {
            push(&mut args);
            labels.push(format!("{flag} {value:?}"));
        }
        if k == 0 && n_flags == 1 {
            let mut names = vec![flag.to_string()];
            if matches!(kind, Val::Text) && !value.is_empty() {
                names.push(value.clone());
            }
            naming = Some(Naming {
                names,
                parent: None,
                only_when: None,
                leaf: None,
            });
        }
        let list_limit = match (spec.base[0], flag) {
            ("verify", "--travels-v") => 16,
            (_, "--travels-v") | (_, "--amplitudes-v") => 64,
            _ => usize::MAX,
        };
        if matches!(kind, Val::List) {
            let items: Vec<&str> = value.split(',').collect();
            if items.len() > list_limit {
                refuse = refuse.or(Some(format!("{flag} with {} values", items.len())));
            }
            for it in items {
                if let Ok(x) = it.trim().parse::<f64>() {
                    if !x.is_finite() || !(1e-12..=1e12).contains(&x.abs()) {
                        refuse =
                            refuse.or(Some(format!("{flag} value {it} outside [1e-12, 1e12]")));
                    }
                }
            }
        } else {
            refuse = refuse.or(flag_out_of_bounds(flag, &value));
        }
    }
    for s in spec.switches {
        if rng.below(3) == 0 {
            args.push(s.to_string());
            labels.push(s.to_string());
            if rng.below(8) == 0 {
                args.push(s.to_string());
                labels.push(format!("{s} twice"));
                // the parser refuses the switch, or first a bad value of any flag given:
                // it names one of them
                let mut n = naming.take().unwrap_or_default();
                n.names.push(s.to_string());
                n.names.extend(given.iter().cloned());
                naming = Some(n);
            }
        }
    }
    let mut case = Case::new(
        "flags",
        format!("{}: {}", spec.base[0], labels.join(" ")),
        &[],
    );
    case.args = args;
    case.naming = naming;
    // a flag given twice is refused by the parser, whatever its values
    if n_flags > 1 {
        refuse = None;
    }
    case.must_refuse = refuse;
    let base_cfg = c.configs.iter().find(|(n, _)| n == "p621").unwrap();
    case = case
        .with(Entry::file("cfg/c.toml", base_cfg.1.clone(), Role::Input))
        .with(c.pi_model());
    for e in c.data_entries() {
        case = case.with(e);
    }
    case
}

// ---------------------------------------------------------------- model files

fn json_pointer(p: &[Seg]) -> String {
    p.iter()
        .map(|s| match s {
            Seg::Key(k) => format!("/{}", k.replace('~', "~0").replace('/', "~1")),
            Seg::Idx(i) => format!("/{i}"),
        })
        .collect()
}

fn json_get<'a>(v: &'a mut serde_json::Value, p: &[Seg]) -> Option<&'a mut serde_json::Value> {
    let mut cur = v;
    for seg in p {
        cur = match seg {
            Seg::Key(k) => cur.get_mut(k.as_str())?,
            Seg::Idx(i) => cur.get_mut(*i)?,
        };
    }
    Some(cur)
}

/// `verify` with the case's model at a 1 V travel, no κ̄ search.
pub(crate) const VERIFY_1V: [&str; 8] = [
    "verify",
    "--hysteresis",
    "model/m.json",
    "--travels-v",
    "1",
    "--no-recommend",
    "--json",
    "out.json",
];

const MODEL_COMMANDS: [&[&str]; 4] = [
    &[
        "hysteresis",
        "gain",
        "model/m.json",
        "--amplitudes-v",
        "1,5",
        "--json",
        "out.json",
    ],
    &[
        "hysteresis",
        "steps",
        "model/m.json",
        "--travels-v",
        "1",
        "--json",
        "out.json",
    ],
    &VERIFY_1V,
    &[
        "hysteresis",
        "gain",
        "model/m.json",
        "--amplitudes-v",
        "2",
        "--compensated",
        "--json",
        "-",
    ],
];

pub fn model_case(c: &Corpus, rng: &mut Rng, base: usize, cmd: usize, mutate: bool) -> Case {
    let (name, text) = &c.models[base];
    // a Bouc–Wen model has no inverse to compensate with
    let cmd = if text.contains("bouc_wen") || text.contains("hysteretic_gain") {
        cmd % 3
    } else {
        cmd
    };
    let mut v: serde_json::Value = serde_json::from_str(text).expect("a model parses");
    let mut label = "unmutated".to_string();
    let mut naming = None;
    let mut refuse = None;
    if mutate {
        let mut paths = Vec::new();
        tree_paths(&v, &mut Vec::new(), &mut paths);
        let p = paths[rng.below(paths.len())].clone();
        let ps = path_string(&p);
        let key = leaf_key(&p);
        let node = json_get(&mut v, &p).unwrap().clone();
        let nm = Naming {
            names: vec![ps.clone(), key.clone()],
            parent: None,
            only_when: None,
            leaf: None,
        };
        match (rng.below(7), &node) {
            (0..=2, serde_json::Value::Number(_)) => {
                let x = extreme(rng);
                *json_get(&mut v, &p).unwrap() = serde_json::json!(x);
                label = format!("{ps} = {x:e}");
                if x.abs() > 1e12 {
                    refuse = Some(format!("{ps} = {x:e} beyond the model limits"));
                    naming = Some(nm);
                }
            }
            (3, _) => {
                let new = [
                    serde_json::json!(null),
                    serde_json::json!("nan"),
                    serde_json::json!(true),
                    serde_json::json!([]),
                    serde_json::json!({}),
                ][rng.below(5)]
                .clone();
                label = format!("{ps} = {new}");
                if std::mem::discriminant(&node) != std::mem::discriminant(&new) {
                    refuse = Some(format!(
                        "{ps} = {new} (a {} was expected)",
                        json_type(&node)
                    ));
                    naming = Some(nm);
                }
                *json_get(&mut v, &p).unwrap() = new;
            }
            (4, _) => {
                let (last, parent) = p.split_last().unwrap();
                if let Some(par) = json_get(&mut v, parent) {
                    match (last, par) {
                        (Seg::Key(k), serde_json::Value::Object(o)) => {
                            o.remove(k);
                        }
                        (Seg::Idx(i), serde_json::Value::Array(a)) => {
                            a.remove(*i);
                        }
                        _ => {}
                    }
                }
                label = format!("deleted {ps}");
                naming = Some(Naming {
                    only_when: Some("missing".into()),
                    ..nm
                });
            }
            (5, serde_json::Value::Array(a)) => {
                let n = [0usize, 1, 1001, 5000][rng.below(4)];
                let first = a.first().cloned().unwrap_or(serde_json::json!(1.0));
                let grown = if rng.below(2) == 0 {
                    vec![first; n]
                } else {
                    // distinct, increasing values (thresholds must be)
                    (0..n)
                        .map(|i| serde_json::json!(0.01 * (i + 1) as f64))
                        .collect()
                };
                *json_get(&mut v, &p).unwrap() = serde_json::Value::Array(grown);
                label = format!("{ps} × {n}");
            }
            (5, _) | (6, _) => {
                // unsorted arrays, unknown keys, a wrong family
                if let serde_json::Value::Object(o) = &mut v {
                    match rng.below(3) {
                        0 => {
                            o.insert("bogus_key".into(), serde_json::json!(1.0));
                            label = "unknown key bogus_key".into();
                            refuse = Some("unknown key bogus_key".into());
                            naming = Some(Naming {
                                names: vec!["bogus_key".into()],
                                parent: None,
                                only_when: None,
                                leaf: None,
                            });
                        }
                        1 if o.contains_key("family") => {
                            o.insert("family".into(), serde_json::json!("bogus"));
                            label = "family = \"bogus\"".into();
                            refuse = Some("unknown family".into());
                            naming = Some(Naming {
                                names: vec!["family".into(), "bogus".into()],
                                parent: None,
                                only_when: None,
                                leaf: None,
                            });
                        }
                        _ => {
                            let mut arrays = Vec::new();
                            tree_paths(
                                &serde_json::Value::Object(o.clone()),
                                &mut Vec::new(),
                                &mut arrays,
                            );
                            arrays.retain(|q| {
                                matches!(
                                    v.pointer(&json_pointer(q)),
                                    Some(serde_json::Value::Array(_))
                                )
                            });
                            if let Some(q) = arrays.first() {
                                if let Some(serde_json::Value::Array(a)) = json_get(&mut v, q) {
                                    a.reverse();
                                }
                                label = format!("{} reversed", path_string(q));
                            }
                        }
                    }
                }
            }
            _ => {
                let x = [0.0, -1.0, 1e-300, 0.5, 21.0, 1e300][rng.below(6)];
                if let Some(e) = find_key(&mut v, "exponent") {
                    *e = serde_json::json!(x);
                    label = format!("exponent = {x:e}");
                    if !(1.0..=20.0).contains(&x) {
                        refuse = Some(format!("exponent {x:e} outside 1 … 20"));
                        naming = Some(Naming {
                            names: vec!["exponent".into()],
                            parent: None,
                            only_when: None,
                            leaf: None,
                        });
                    }
                } else {
                    *json_get(&mut v, &p).unwrap() = serde_json::json!(-1.0);
                    label = format!("{ps} = -1");
                }
            }
        }
    }
    let text = serde_json::to_string_pretty(&v).unwrap();
    let mut case = Case::new("model", format!("{name}: {label}"), MODEL_COMMANDS[cmd])
        .with(Entry::file("model/m.json", text, Role::Input))
        .with(Entry::file(
            "cfg/c.toml",
            c.configs[0].1.clone(),
            Role::Input,
        ));
    case.naming = naming;
    case.must_refuse = refuse;
    if !mutate {
        case.must_accept = Some("an unmutated model".into());
    }
    case
}

fn find_key<'a>(v: &'a mut serde_json::Value, key: &str) -> Option<&'a mut serde_json::Value> {
    match v {
        serde_json::Value::Object(o) => {
            if o.contains_key(key) {
                return o.get_mut(key);
            }
            o.values_mut().find_map(|x| find_key(x, key))
        }
        _ => None,
    }
}

fn json_type(v: &serde_json::Value) -> &'static str {
    match v {
        serde_json::Value::Null => "null",
        serde_json::Value::Bool(_) => "boolean",
        serde_json::Value::Number(_) => "number",
        serde_json::Value::String(_) => "string",
        serde_json::Value::Array(_) => "list",
        serde_json::Value::Object(_) => "object",
    }
}

// ---------------------------------------------------------------- data files

/// (file the mutation applies to, command, the configuration it needs)
const DATA_COMMANDS: [(&str, &[&str]); 6] = [
    (
        "frf",
        &["design", "cfg/frf.toml", "--json", "out.json", "--quiet"],
    ),
    (
        "frf",
        &[
            "analyze",
            "cfg/frf.toml",
            "--csv",
            "curves",
            "--points",
            "200",
        ],
    ),
    ("frf", &["design", "cfg/frf.toml", "--json", "-", "--quiet"]),
    (
        "loops",
        &[
            "hysteresis",
            "fit",
            "data/p621_synthetic_loops.csv",
            "--json",
            "out.json",
        ],
    ),
    (
        "loops",
        &[
            "hysteresis",
            "fit",
            "data/p621_synthetic_loops.csv",
            "--model",
            "bouc-wen",
            "--json",
            "out.json",
        ],
    ),
    (
        "loops",
        &["design", "cfg/hys.toml", "--json", "out.json", "--quiet"],
    ),
];

/// A fixed-mode FRF configuration (the tuning of `configs/p621_frf_noisy.toml` is the
/// slow part and not the surface under test).
fn frf_config(c: &Corpus) -> String {
    let base = &c.configs.iter().find(|(n, _)| n == "p621").unwrap().1;
    let start = base.find("[plant]").unwrap();
    let end = base.find("[uncertainty]").unwrap();
    format!(
        "{}[plant]\nkind = \"frf\"\ncsv = \"../data/p621_frf_noisy.csv\"\n\n{}",
        &base[..start],
        &base[end..]
    )
}

pub fn data_case(c: &Corpus, rng: &mut Rng, cmd: usize, mutate: bool) -> Case {
    let (which, args) = DATA_COMMANDS[cmd];
    let (file, orig) = if which == "frf" {
        ("data/p621_frf_noisy.csv", &c.frf)
    } else {
        ("data/p621_synthetic_loops.csv", &c.loops)
    };
    let fname = file.rsplit('/').next().unwrap();
    let text = String::from_utf8_lossy(orig).into_owned();
    let mut entry = None;
    let mut label = "unmutated".to_string();
    let mut refuse = None;
    let mut accept = None;
    let mut names: Vec<String> = vec![fname.to_string()];
    let mut body = text.clone();
    if mutate {
        let lines: Vec<&str> = text.lines().collect();
        let first_data = lines
            .iter()
            .position(|l| l.starts_with(|ch: char| ch.is_ascii_digit()))
            .unwrap();
        let (head, data) = lines.split_at(first_data);
        let mut data: Vec<String> = data.iter().map(|s| s.to_string()).collect();
        let mut head: Vec<String> = head.iter().map(|s| s.to_string()).collect();
        let join = |h: &[String], d: &[String], nl: &str| {
            let mut s = h.join(nl);
            s.push_str(nl);
            s.push_str(&d.join(nl));
            s.push_str(nl);
            s
        };
        body = match rng.below(16) {
            0 => {
                label = "CRLF line endings".into();
                accept = Some(label.clone());
                join(&head, &data, "\r\n")
            }
            1 => {
                label = "CR-only line endings".into();
                accept = Some(label.clone());
                join(&head, &data, "\r")
            }
            2 => {
                let i = rng.below(data.len());
                let ws = ["", " ", "\t", "  \t "][rng.below(4)];
                data.insert(i, ws.to_string());
                label = format!("whitespace-only line {ws:?} before data row {i}");
                accept = Some(label.clone());
                join(&head, &data, "\n")
            }
            3 => {
                let col = 1 + rng.below(2);
                let f = [1e150, 1e-150, 1e300, 1e-300, 0.0, -1.0, 1e12, 1e-12][rng.below(8)];
                for d in &mut data {
                    let mut fields: Vec<String> = d.split(',').map(String::from).collect();
                    if let Some(x) = fields.get(col).and_then(|s| s.parse::<f64>().ok()) {
                        fields[col] = format!("{:e}", x * f);
                    }
                    *d = fields.join(",");
                }
                label = format!("column {col} scaled by {f:e}");
                join(&head, &data, "\n")
            }
            4 => {
                let i = rng.below(data.len());
                let row = data[i].clone();
                data.insert(i, row);
                label = format!("data row {i} duplicated");
                join(&head, &data, "\n")
            }
            5 => {
                let (i, j) = (rng.below(data.len()), rng.below(data.len()));
                data.swap(i, j);
                label = format!("data rows {i} and {j} swapped");
                join(&head, &data, "\n")
            }
            6 => {
                data.reverse();
                label = "data rows reversed".into();
                join(&head, &data, "\n")
            }
            7 => {
                let n = [0usize, 1, 2, 3, 10][rng.below(5)];
                data.truncate(n);
                label = format!("only {n} data rows");
                join(&head, &data, "\n")
            }
            8 => {
                head.retain(|h| h.starts_with('#'));
                label = "no header".into();
                refuse = Some("a data file without its header".into());
                join(&head, &data, "\n")
            }
            9 => {
                let i = rng.below(data.len());
                let mut fields: Vec<String> = data[i].split(',').map(String::from).collect();
                let j = rng.below(fields.len());
                let w = [
                    "nan", "NaN", "inf", "-inf", "", "abc", "1e999", "1e-400", "0x1",
                ][rng.below(9)];
                fields[j] = w.to_string();
                data[i] = fields.join(",");
                label = format!("data row {i} field {j} = {w:?}");
                if w != "1e-400" && !(j == 3 && which == "loops") {
                    refuse = Some(format!("a field {w:?}"));
                }
                join(&head, &data, "\n")
            }
            10 => {
                // long files, bounded (the 3-million-row FRF is a known case)
                let k = [10usize, 50, 120][rng.below(3)];
                let mut long = Vec::with_capacity(data.len() * k);
                for _ in 0..k {
                    long.extend(data.iter().cloned());
                }
                label = format!("data rows repeated {k} times ({} rows)", long.len());
                join(&head, &long, "\n")
            }
            11 => {
                let i = rng.below(data.len());
                data[i].push(',');
                data[i].push_str(["1", "", "x"][rng.below(3)]);
                label = format!("data row {i} with an extra field");
                join(&head, &data, "\n")
            }
            12 => {
                label = "UTF-8 byte-order mark".into();
                format!("\u{feff}{}", join(&head, &data, "\n"))
            }
            13 => {
                // a non-regular file, refused before reading
                match rng.below(3) {
                    0 => {
                        entry = Some(Entry::Fifo { path: file.into() });
                        label = "a FIFO".into();
                    }
                    1 => {
                        entry = Some(Entry::Dir { path: file.into() });
                        label = "a folder".into();
                    }
                    _ => {
                        entry = Some(Entry::Symlink {
                            path: file.into(),
                            target: "/dev/zero".into(),
                        });
                        label = "a link to /dev/zero".into();
                    }
                }
                refuse = Some(format!("{label} as {fname}"));
                String::new()
            }
            14 => {
                entry = Some(Entry::Sparse {
                    path: file.into(),
                    len: (64 << 20) + 1,
                    role: Role::Input,
                });
                label = "a file of 64 MiB + 1 byte".into();
                refuse = Some("a file beyond MAX_INPUT_FILE_BYTES".into());
                String::new()
            }
            _ => {
                let i = rng.below(data.len());
                let h = head.len().saturating_sub(1);
                if rng.below(2) == 0 && !head.is_empty() {
                    head[h] = head[h].split(',').rev().collect::<Vec<_>>().join(",");
                    label = "header columns reversed".into();
                } else {
                    data[i] = data[i].replace(',', ";");
                    label = format!("data row {i} separated by ';'");
                    refuse = Some("a malformed row".into());
                }
                join(&head, &data, "\n")
            }
        };
        if refuse.is_none() {
            names.clear();
        }
    }
    let mut case = Case::new("data", format!("{which}: {label}"), args)
        .with(Entry::file("cfg/frf.toml", frf_config(c), Role::Input))
        .with(Entry::file(
            "cfg/hys.toml",
            c.configs
                .iter()
                .find(|(n, _)| n == "p621_hysteresis")
                .unwrap()
                .1
                .clone(),
            Role::Input,
        ));
    let other = if which == "frf" {
        Entry::file(
            "data/p621_synthetic_loops.csv",
            c.loops.clone(),
            Role::Input,
        )
    } else {
        Entry::file("data/p621_frf_noisy.csv", c.frf.clone(), Role::Input)
    };
    case = case.with(other);
    case = case.with(entry.unwrap_or(Entry::file(file, body, Role::Input)));
    if !names.is_empty() {
        case.naming = Some(Naming {
            names,
            parent: None,
            only_when: None,
            leaf: None,
        });
    }
    case.must_refuse = refuse;
    case.must_accept = accept.or((!mutate).then(|| "an unmutated data file".to_string()));
    case
}

// ---------------------------------------------------------------- output paths

/// Commands and their output flag (PATH is replaced): (args, flag is a folder).
const OUTPUT_COMMANDS: [(&[&str], bool); 13] = [
    (
        &["design", "cfg/c.toml", "--quiet", "--json", "PATH"],
        false,
    ),
    (
        &["design", "cfg/c.toml", "--quiet", "--report", "PATH"],
        true,
    ),
    (&["simulate", "cfg/c.toml", "--json", "PATH"], false),
    (&["simulate", "cfg/c.toml", "--csv", "PATH"], true),
    (
        &["analyze", "cfg/c.toml", "--points", "100", "--csv", "PATH"],
        true,
    ),
    (
        &[
            "verify",
            "cfg/c.toml",
            "--hysteresis",
            "model/pi.json",
            "--travels-v",
            "1",
            "--no-recommend",
            "--json",
            "PATH",
        ],
        false,
    ),
    (
        &[
            "verify",
            "cfg/c.toml",
            "--hysteresis",
            "model/pi.json",
            "--travels-v",
            "1",
            "--no-recommend",
            "--report",
            "PATH",
        ],
        true,
    ),
    (
        &[
            "export",
            "cfg/c.toml",
            "--fs-hz",
            "20000",
            "--allow-outside-band",
            "--out",
            "PATH",
        ],
        true,
    ),
    (&["hosidf", "--points", "20", "--json", "PATH"], false),
    (
        &[
            "hysteresis",
            "fit",
            "data/p621_synthetic_loops.csv",
            "--out",
            "PATH",
        ],
        false,
    ),
    (
        &[
            "hysteresis",
            "fit",
            "data/p621_synthetic_loops.csv",
            "--json",
            "PATH",
        ],
        false,
    ),
    (
        &[
            "hysteresis",
            "gain",
            "model/pi.json",
            "--amplitudes-v",
            "1",
            "--json",
            "PATH",
        ],
        false,
    ),
    (
        &[
            "hysteresis",
            "steps",
            "model/pi.json",
            "--travels-v",
            "1",
            "--json",
            "PATH",
        ],
        false,
    ),
];

pub const OUTPUT_KINDS: [&str; 13] = [
    "the configuration",
    "the model",
    "the loops file",
    "a user's file",
    "a folder holding a user's file",
    "a FIFO",
    "a folder (for a file output)",
    "a path under a missing folder",
    "a link to the configuration",
    "the same path twice",
    "standard output to /dev/full",
    "a path under a regular file",
    "a fresh path",
];

pub fn output_case(c: &Corpus, cmd: usize, kind: usize) -> Case {
    let (tmpl, is_dir) = OUTPUT_COMMANDS[cmd];
    let flag = tmpl[tmpl.len() - 2];
    let mut extra: Vec<Entry> = Vec::new();
    let mut refuse = None;
    let mut stdout_full = false;
    let mut args: Vec<String> = tmpl.iter().map(|s| s.to_string()).collect();
    let path: String = match kind {
        0 => {
            refuse = Some("writing over its own configuration".into());
            "cfg/c.toml".into()
        }
        1 => {
            refuse = Some("writing over the model it reads".into());
            "model/pi.json".into()
        }
        2 => {
            refuse = Some("writing over the loops file".into());
            "data/p621_synthetic_loops.csv".into()
        }
        3 => {
            extra.push(Entry::file(
                "notes.txt",
                "a user's notes\n",
                if is_dir { Role::User } else { Role::Output },
            ));
            if is_dir {
                refuse = Some("a folder output onto a regular file".into());
            }
            "notes.txt".into()
        }
        4 => {
            extra.push(Entry::file(
                "mine/notes.txt",
                "a user's notes\n",
                Role::User,
            ));
            "mine".into()
        }
        5 => {
            extra.push(Entry::Fifo {
                path: "pipe".into(),
            });
            refuse = Some("an output onto a FIFO".into());
            "pipe".into()
        }
        6 => {
            extra.push(Entry::Dir {
                path: "folder".into(),
            });
            if !is_dir {
                refuse = Some("a file output onto a folder".into());
            }
            "folder".into()
        }
        7 => "missing/sub/out".to_string() + if is_dir { "" } else { ".json" },
        8 => {
            extra.push(Entry::Symlink {
                path: "link.json".into(),
                target: "cfg/c.toml".into(),
            });
            refuse = Some("writing through a link onto its configuration".into());
            "link.json".into()
        }
        9 => {
            // the same path for two outputs of one run: the command's other output flag
            let other = match (args[0].as_str(), flag) {
                ("design", "--json") | ("verify", "--json") => Some("--report"),
                ("design", _) | ("verify", _) | ("simulate", "--csv") => Some("--json"),
                ("simulate", _) => Some("--csv"),
                ("hysteresis", "--out") => Some("--json"),
                ("hysteresis", "--json") if args[1] == "fit" => Some("--out"),
                _ => None,
            };
            if let Some(o) = other {
                args.push(o.into());
                args.push("same".into());
                refuse = Some("one path for two outputs".into());
            }
            let n = args.len();
            let at = if other.is_some() { n - 3 } else { n - 1 };
            args[at] = "same".into();
            "same".into()
        }
        10 => {
            stdout_full = true;
            if is_dir {
                // the folder output stays; the summary goes to /dev/full
                "out".into()
            } else {
                "-".into()
            }
        }
        11 => {
            extra.push(Entry::file("plain", "a regular file\n", Role::User));
            refuse = Some("a path under a regular file".into());
            "plain/out".into()
        }
        _ => "fresh".to_string() + if is_dir { "" } else { ".json" },
    };
    if kind != 9 {
        let n = args.len();
        args[n - 1] = path.clone();
    }
    // Only what the command reads is its input: a file it does not read, named as its
    // output, is the user's to have replaced.
    let reads = |p: &str| tmpl.contains(&p);
    if kind <= 2 && !reads(path.as_str()) {
        refuse = None;
    }
    let mut case = Case::new("output", format!("{flag} to {}", OUTPUT_KINDS[kind]), &[]);
    case.args = args;
    case.must_refuse = refuse;
    case.stdout_full = stdout_full;
    let role = |p: &str| if reads(p) { Role::Input } else { Role::Output };
    let cfg = c
        .configs
        .iter()
        .find(|(n, _)| n == "p621")
        .unwrap()
        .1
        .clone();
    case = case
        .with(Entry::file("cfg/c.toml", cfg, role("cfg/c.toml")))
        .with(Entry::file(
            "model/pi.json",
            c.models[0].1.clone(),
            role("model/pi.json"),
        ))
        .with(Entry::file(
            "data/p621_synthetic_loops.csv",
            c.loops.clone(),
            role("data/p621_synthetic_loops.csv"),
        ));
    for e in extra {
        case = case.with(e);
    }
    if case.must_refuse.is_some() && kind != 10 {
        // the flag, or the path as the user wrote it
        let mut names = vec![flag.to_string(), path.clone()];
        if kind == 9 {
            names.extend(["--json", "--out", "--csv", "--report"].map(String::from));
        }
        case.naming = Some(Naming {
            names,
            parent: None,
            only_when: None,
            leaf: None,
        });
    }
    case
}

pub fn output_cases() -> usize {
    OUTPUT_COMMANDS.len() * OUTPUT_KINDS.len()
}

/// The generator of a target: case `i` of a run with `seed`.
pub fn generate(c: &Corpus, target: &str, seed: u64, i: u64) -> Case {
    let mut rng = Rng::new(seed ^ fnv(target)).split(i);
    match target {
        "config" => {
            let (base, cmd, mutate) =
                base_and_command(&mut rng, i, c.configs.len(), CONFIG_COMMANDS.len());
            config_case(c, &mut rng, base, cmd, mutate)
        }
        "flags" => flags_case(c, &mut rng),
        "model" => {
            let (base, cmd, mutate) =
                base_and_command(&mut rng, i, c.models.len(), MODEL_COMMANDS.len());
            model_case(c, &mut rng, base, cmd, mutate)
        }
        "data" => {
            let n = DATA_COMMANDS.len() as u64;
            if i < n {
                data_case(c, &mut rng, i as usize, false)
            } else {
                let cmd = rng.below(DATA_COMMANDS.len());
                data_case(c, &mut rng, cmd, true)
            }
        }
        "output" => {
            // every (command, kind) once, in an order set by the seed, then again
            let n = output_cases() as u64;
            let j = (i % n + seed.wrapping_mul(7)) % n;
            output_case(
                c,
                (j as usize) / OUTPUT_KINDS.len(),
                (j as usize) % OUTPUT_KINDS.len(),
            )
        }
        _ => panic!("unknown target {target} (one of {TARGETS:?})"),
    }
}

/// Case `i` of a target over `bases × commands`: the first `bases · commands` cases are
/// every base unmutated with every command once; later ones a random base and command,
/// mutated. Returns `(base, command, mutate)`.
fn base_and_command(rng: &mut Rng, i: u64, bases: usize, commands: usize) -> (usize, usize, bool) {
    if i < (bases * commands) as u64 {
        ((i as usize) / commands, (i as usize) % commands, false)
    } else {
        (rng.below(bases), rng.below(commands), true)
    }
}

fn fnv(s: &str) -> u64 {
    s.bytes().fold(0xcbf29ce484222325u64, |h, b| {
        (h ^ b as u64).wrapping_mul(0x100000001b3)
    })
}

/// The repository root (this crate lives in `fuzz/`).
pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .to_path_buf()
}

/// A runner for the binary with the repository's runtime crate for Rust exports.
pub fn runner(bin: impl Into<PathBuf>) -> Runner {
    let mut r = Runner::new(bin);
    r.runtime_src = Some(repo_root().join("crates/resetshape-runtime/src/lib.rs"));
    r
}
