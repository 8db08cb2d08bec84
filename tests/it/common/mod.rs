//! Shared test helpers: the test-only reference Python (python-control, scipy), the
//! browser, and the synthetic data of `data/` with its generating operators.
#![allow(dead_code)]

use std::io::Write;
use std::path::PathBuf;
use std::process::{Command, Stdio};

/// The reference interpreter: `RESETSHAPE_PYTHON`, else `<crate>/.venv/bin/python`
/// (made by `.ci/run`). Tests that call it are marked
/// `#[cfg_attr(not(resetshape_python), ignore = ...)]` (see `build.rs`), so they run only
/// where it was found when the tests were built, or under CI, where its absence is a
/// failure.
pub fn reference_python() -> PathBuf {
    let p = std::env::var_os("RESETSHAPE_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(".venv/bin/python"));
    assert!(
        p.exists(),
        "reference python not found at {} (set RESETSHAPE_PYTHON, or run .ci/run)",
        p.display()
    );
    p
}

/// Runs `tests/reference/<script>` with `input` (JSON) on stdin; returns parsed stdout.
pub fn run_reference(script: &str, input: &serde_json::Value) -> serde_json::Value {
    let py = reference_python();
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/reference")
        .join(script);
    let mut child = Command::new(py)
        .arg(path)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("reference python starts");
    child
        .stdin
        .take()
        .unwrap()
        .write_all(input.to_string().as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "reference script {script} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("reference output is JSON")
}

/// Headless Chromium on `PATH`. Tests that call it are marked
/// `#[cfg_attr(not(resetshape_chromium), ignore = ...)]` (see `build.rs`).
pub fn chromium() -> &'static str {
    ["chromium", "chromium-browser", "google-chrome"]
        .into_iter()
        .find(|b| {
            Command::new(b)
                .arg("--version")
                .output()
                .is_ok_and(|o| o.status.success())
        })
        .expect("chromium is not installed (apt-get install -y chromium)")
}

/// Headless Chromium with a profile of its own at `profile`, nothing fetched or synced.
fn headless(browser: &str, profile: &std::path::Path) -> Command {
    let mut c = Command::new(browser);
    c.args([
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--no-first-run",
    ])
    .arg(format!("--user-data-dir={}", profile.display()));
    c
}

/// Screenshot of `page` (an HTML file) by headless Chromium into `png`.
pub fn screenshot(browser: &str, page: &std::path::Path, png: &std::path::Path, size: (u32, u32)) {
    let out = headless(browser, &png.with_extension("profile"))
        .arg("--hide-scrollbars")
        .arg(format!("--screenshot={}", png.display()))
        .arg(format!("--window-size={},{}", size.0, size.1))
        .arg(format!("file://{}", page.display()))
        .output()
        .expect("chromium runs");
    assert!(
        png.is_file(),
        "no screenshot: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// A file of `data/`.
pub fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("data")
        .join(name)
}

/// The Prandtl–Ishlinskii operator that generated `data/p621_synthetic_loops.csv`.
pub fn truth_pi() -> resetshape::hysteresis::PiModel {
    serde_json::from_str(&std::fs::read_to_string(data("p621_synthetic_pi_true.json")).unwrap())
        .unwrap()
}

/// The Bouc–Wen operator that generated `data/p621_synthetic_bouc_wen.csv`.
pub fn truth_bouc_wen() -> resetshape::hysteresis::BoucWenModel {
    serde_json::from_str(
        &std::fs::read_to_string(data("p621_synthetic_bouc_wen_true.json")).unwrap(),
    )
    .unwrap()
}

/// The DOM of `page` after Chromium has laid it out and run its scripts
/// (`--dump-dom`, with a virtual-time budget so that the scripts finish).
pub fn dump_dom(browser: &str, page: &std::path::Path) -> String {
    let out = headless(browser, &page.with_extension("profile"))
        .args(["--virtual-time-budget=5000", "--dump-dom"])
        .arg(format!("file://{}", page.display()))
        .output()
        .expect("chromium runs");
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// A PI model (V → µm, no offsets) with `thresholds`, `weights` and linear weight `w0`.
pub fn pi(thresholds: Vec<f64>, weights: Vec<f64>, w0: f64) -> resetshape::hysteresis::PiModel {
    use resetshape::hysteresis::prandtl_ishlinskii::PiParameters;
    use resetshape::hysteresis::SignalUnit;
    resetshape::hysteresis::PiModel::new(PiParameters {
        thresholds,
        weights,
        linear_weight: w0,
        input_offset: 0.0,
        output_offset: 0.0,
        input_unit: SignalUnit::Volt,
        output_unit: SignalUnit::Micrometre,
    })
    .unwrap()
}

/// From a reference script's result (`fc_hz`, `pm_deg`, `decreasing` over every
/// cross-over): the highest decreasing cross-over and the least phase margin — what the
/// tool's κ sweep reports as fc and PM.
pub fn sweep_fc_and_least_pm(res: &serde_json::Value) -> (f64, f64) {
    let fcs: Vec<f64> = serde_json::from_value(res["fc_hz"].clone()).unwrap();
    let pms: Vec<f64> = serde_json::from_value(res["pm_deg"].clone()).unwrap();
    let dec: Vec<bool> = serde_json::from_value(res["decreasing"].clone()).unwrap();
    let fc = fcs
        .iter()
        .zip(&dec)
        .filter(|(_, &d)| d)
        .map(|(&f, _)| f)
        .next_back()
        .expect("a decreasing cross-over");
    (fc, pms.iter().copied().fold(f64::INFINITY, f64::min))
}

/// The members of `configs/p621_frf_set.toml` (files in `data/`), in its order.
pub const P621_SET_FILES: [&str; 5] = [
    "p621_set_1_0.5V.csv",
    "p621_set_2_1.25V.frd",
    "p621_set_3_2.5V.txt",
    "p621_set_4_3.75V.csv",
    "p621_set_5_5V.frd",
];

/// `resetshape ARGS` run in the repository's root (relative paths as in its docs).
pub fn resetshape_in_repository(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_resetshape"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap()
}
