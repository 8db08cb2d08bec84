//! Detects the optional test dependencies and sets a `cfg` for each, so that the tests
//! that need one show as *ignored* (with the reason) when it is missing, never as passed.
//!
//! - `resetshape_python`: a Python with numpy, scipy and python-control, taken from
//!   `RESETSHAPE_PYTHON`, else `<crate>/.venv/bin/python` (which `.ci/run` creates).
//! - `resetshape_chromium`: a headless Chromium on `PATH` (`chromium`,
//!   `chromium-browser` or `google-chrome`).
//! - `resetshape_cc`: a C compiler, `CC` or `cc` on `PATH` (the exported C controller is
//!   compiled and run by the export tests).
//!
//! Under CI (`CI` set) every cfg is set whatever is found: a missing dependency then makes
//! its tests fail instead of being ignored. The library and the binary never read them.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

fn main() {
    for cfg in ["resetshape_python", "resetshape_chromium", "resetshape_cc"] {
        println!("cargo::rustc-check-cfg=cfg({cfg})");
    }
    println!("cargo::rerun-if-changed=build.rs");
    println!("cargo::rerun-if-env-changed=RESETSHAPE_PYTHON");
    println!("cargo::rerun-if-env-changed=CI");
    println!("cargo::rerun-if-env-changed=CC");
    println!("cargo::rerun-if-env-changed=PATH");
    let ci = std::env::var_os("CI").is_some();
    let manifest = PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").expect("set by cargo"));

    let python = std::env::var_os("RESETSHAPE_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| manifest.join(".venv/bin/python"));
    // Watch the interpreter only when it exists: cargo reruns a build script whose
    // watched path is missing on every build.
    if python.exists() {
        println!("cargo::rerun-if-changed={}", python.display());
    }
    if ci || python_has_references(&python) {
        println!("cargo::rustc-cfg=resetshape_python");
    }

    if ci || find_on_path(&["chromium", "chromium-browser", "google-chrome"]).is_some() {
        println!("cargo::rustc-cfg=resetshape_chromium");
    }

    let cc_found = match std::env::var_os("CC") {
        Some(cc) => Command::new(cc)
            .arg("--version")
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .status()
            .is_ok_and(|s| s.success()),
        None => find_on_path(&["cc"]).is_some(),
    };
    if ci || cc_found {
        println!("cargo::rustc-cfg=resetshape_cc");
    }
}

fn python_has_references(python: &Path) -> bool {
    python.exists()
        && Command::new(python)
            .args(["-c", "import numpy, scipy, control"])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .status()
            .is_ok_and(|s| s.success())
}

fn find_on_path(names: &[&str]) -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    for dir in std::env::split_paths(&path) {
        for name in names {
            let candidate = dir.join(name);
            if candidate.is_file() {
                println!("cargo::rerun-if-changed={}", candidate.display());
                return Some(candidate);
            }
        }
    }
    None
}
