//! The FRF importer (issue 30 items 1, 4): the formats instruments write, read back equal
//! to the same FRF written as `f_hz,re,im`; unit conversions against rows computed by
//! hand; the errors that name the row or the `columns` key; the delay estimated from the
//! high-frequency phase against the known delay of synthetic FRFs.

use num_complex::Complex64;
use resetshape::lti::frf::Frf;
use resetshape::lti::frf_delay::estimate_delay;
use resetshape::lti::frf_import::{import, import_one, Column, DecimalMark, ImportOptions};
use std::f64::consts::PI;
use std::path::Path;
use std::process::Command;

/// SplitMix64 normal deviates (Box–Muller), seeded: reproducible noise.
struct Rng(u64);

impl Rng {
    fn next_f64(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }

    fn normal_pair(&mut self) -> (f64, f64) {
        let (u, v) = (1.0 - self.next_f64(), self.next_f64());
        let r = (-2.0 * u.ln()).sqrt();
        (r * (2.0 * PI * v).cos(), r * (2.0 * PI * v).sin())
    }
}

/// The paper's P-621 plant, eq. (1) with Table 1's values, written out (not the crate's).
fn p621(s: Complex64) -> Complex64 {
    let we = 2.0 * PI * 935.0;
    let wm = 2.0 * PI * 747.0;
    10.0 * we / (s + we) * 0.4986 * wm * wm / (s * s + 2.0 * 0.0089 * wm * s + wm * wm)
}

/// The voice-coil stage of tests/it/frf_family.rs (its coefficients, highest power first).
fn voice_coil(s: Complex64) -> Complex64 {
    let den = [
        0.2,
        6410.859632621476,
        53360797.86715818,
        1550865815193.96,
        15720112892885.797,
        3917051965251602.0,
    ];
    let d = den
        .iter()
        .fold(Complex64::new(0.0, 0.0), |acc, &c| acc * s + c);
    77515691700749.55 / d
}

fn log_grid(f_lo: f64, f_hi: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|k| f_lo * (f_hi / f_lo).powf(k as f64 / (n - 1) as f64))
        .collect()
}

/// Each set member as read by the importer, `{omega, re, im}` for the Python references.
fn set_members_json(root: &Path) -> Vec<serde_json::Value> {
    crate::common::P621_SET_FILES
        .iter()
        .map(|f| {
            let text = std::fs::read_to_string(root.join("data").join(f)).unwrap();
            let frf = read(&text, f, &ImportOptions::default());
            let w: Vec<f64> = frf.omega().collect();
            let g: Vec<Complex64> = w.iter().map(|&w| frf.response(w)).collect();
            serde_json::json!({
                "omega": w,
                "re": g.iter().map(|x| x.re).collect::<Vec<_>>(),
                "im": g.iter().map(|x| x.im).collect::<Vec<_>>(),
            })
        })
        .collect()
}

fn read(text: &str, name: &str, options: &ImportOptions) -> Frf {
    import_one(text, name, options)
        .unwrap_or_else(|e| panic!("{name}: {e}"))
        .frf
}

#[test]
fn frf_import_every_format_reads_back_the_f_hz_re_im_file() {
    // Reference: the same samples written as `f_hz,re,im` (the format of before), read by
    // the same importer; the other files print 10 significant digits, so they agree to
    // about 1e-9 relative (tolerance 1e-8).
    let f = log_grid(5.0, 8000.0, 120);
    let g: Vec<Complex64> = f
        .iter()
        .map(|&f| p621(Complex64::new(0.0, 2.0 * PI * f)))
        .collect();
    let mut unwrapped = Vec::new();
    for v in &g {
        let p = v.arg();
        unwrapped.push(match unwrapped.last() {
            None => p,
            Some(&prev) => resetshape::lti::frf::unwrap_near(p, prev),
        });
    }
    let rows = |fmt: &dyn Fn(usize) -> String| -> String {
        (0..f.len()).map(|i| fmt(i) + "\n").collect::<String>()
    };
    let db = |i: usize| 20.0 * g[i].norm().log10();
    let plain = format!(
        "f_hz,re,im\n{}",
        rows(&|i| format!("{:.17e},{:.17e},{:.17e}", f[i], g[i].re, g[i].im))
    );
    let reference = read(&plain, "ref.csv", &ImportOptions::default());
    let comma = |x: String| x.replace('.', ",");
    let formats: Vec<(&str, String, ImportOptions)> = vec![
        (
            "keysight.csv",
            format!(
                "# Keysight E5061B\n# Trace 1\nFrequency (Hz), Gain (dB), Phase (deg)\n{}",
                rows(&|i| format!(
                    "{:.9e}, {:.9e}, {:.9e}",
                    f[i],
                    db(i),
                    unwrapped[i].to_degrees()
                ))
            ),
            ImportOptions::default(),
        ),
        (
            "python_control_issue_61.csv",
            format!(
                "Frequency (Hz),Phase (deg),Gain (dB)\n{}",
                rows(&|i| format!(
                    "{:.9e},{:.9e},{:.9e}",
                    f[i],
                    unwrapped[i].to_degrees(),
                    db(i)
                ))
            ),
            ImportOptions::default(),
        ),
        (
            "copper_mountain.csv",
            format!(
                "! Copper Mountain S2VNA\n! decimal commas\nPhase(deg);Freq[Hz];Mag(dB)\n{}",
                rows(&|i| comma(format!(
                    "{:.9e};{:.9e};{:.9e}",
                    unwrapped[i].to_degrees(),
                    f[i],
                    db(i)
                )))
            ),
            ImportOptions {
                decimal: DecimalMark::Comma,
                ..Default::default()
            },
        ),
        (
            "speaker.frd",
            format!(
                "* REW export\n* Freq(Hz) SPL(dB) Phase(degrees)\n{}",
                rows(&|i| format!(
                    "{:.9e}  {:.9e}  {:.9e}",
                    f[i],
                    db(i),
                    unwrapped[i].to_degrees()
                ))
            ),
            ImportOptions::default(),
        ),
        (
            "headerless.frd",
            format!(
                "* no header: the .frd convention f, dB, deg\n{}",
                rows(&|i| format!(
                    "{:.9e} {:.9e} {:.9e}",
                    f[i],
                    db(i),
                    unwrapped[i].to_degrees()
                ))
            ),
            ImportOptions::default(),
        ),
        (
            "matlab.txt",
            format!(
                "% writematrix([w abs(H) angle(H) coh])\n{}",
                rows(&|i| format!(
                    "{:.9e}\t{:.9e}\t{:.9e}\t1",
                    2.0 * PI * f[i],
                    g[i].norm(),
                    g[i].arg()
                ))
            ),
            ImportOptions {
                columns: Some(vec![
                    Column::FRadS,
                    Column::Mag,
                    Column::PhaseRad,
                    Column::Coherence,
                ]),
                ..Default::default()
            },
        ),
        (
            "re_im_last.csv",
            format!(
                "\"Imag\";\"Real\";\"Frequency (rad/s)\"\n{}",
                rows(&|i| format!("{:.9e};{:.9e};{:.9e}", g[i].im, g[i].re, 2.0 * PI * f[i]))
            ),
            ImportOptions::default(),
        ),
    ];
    for (name, text, options) in &formats {
        let got = read(text, name, options);
        let w: Vec<f64> = got.omega().collect();
        let w_ref: Vec<f64> = reference.omega().collect();
        assert_eq!(w.len(), w_ref.len(), "{name}");
        for (a, b) in w.iter().zip(&w_ref) {
            assert!((a / b - 1.0).abs() < 1e-8, "{name}: ω {a} vs {b}");
            let (ga, gb) = (got.response(*a), reference.response(*b));
            assert!(
                (ga - gb).norm() / gb.norm() < 1e-8,
                "{name}: {ga} vs {gb} at {a} rad/s"
            );
            // The phase is unwrapped the same way (no 2π jump between the two).
            assert!((got.phase(*a) - reference.phase(*b)).abs() < 1e-8, "{name}");
        }
    }
}

#[test]
fn frf_import_unit_conversions_against_rows_by_hand() {
    // Reference: by hand. 20 dB, −90° is −10j; |G| 2 at π/2 rad is 2j; 2π rad/s is 1 Hz;
    // "1,5" with decimal = "," is 1.5.
    let c = |re: f64, im: f64| Complex64::new(re, im);
    let one = |text: &str, options: &ImportOptions| import_one(text, "t.csv", options).unwrap();
    let a = one(
        "Freq [Hz], Mag(dB), Phase (deg)\n1, 20, -90\n10, 0, 180\n",
        &ImportOptions::default(),
    );
    assert!((a.frf.response(2.0 * PI) - c(0.0, -10.0)).norm() < 1e-12);
    assert!((a.frf.response(20.0 * PI) - c(-1.0, 0.0)).norm() < 1e-12);
    // The phase is unwrapped: 180° after −90° is −180°, not +180°.
    assert!((a.frf.phase(20.0 * PI) + PI).abs() < 1e-12);
    let b = one(
        "omega, magnitude, phase_rad\n6.283185307179586, 2, 1.5707963267948966\n62.83185307179586, 1, 0\n",
        &ImportOptions::default(),
    );
    assert_eq!(b.summary.f_min_hz, 1.0);
    assert!((b.frf.response(2.0 * PI) - c(0.0, 2.0)).norm() < 1e-12);
    let d = one(
        "f_hz;re;im\n1,5;0,25;-0,5\n3;1;0\n",
        &ImportOptions {
            decimal: DecimalMark::Comma,
            ..Default::default()
        },
    );
    assert_eq!(d.summary.f_min_hz, 1.5);
    assert!((d.frf.response(3.0 * PI) - c(0.25, -0.5)).norm() < 1e-12);
    // The summary says what was understood.
    assert_eq!(
        a.summary.line(),
        "read 2 points, 1 Hz–10 Hz, columns f_hz, mag_db, phase_deg (header line 1)"
    );
}

#[test]
fn frf_import_coherence_drops_and_sets() {
    // Reference: the rows written. Coherence 0.5 and 0.7 are below 0.8: two of five dropped.
    let text = "f_hz,re,im,coherence\n1,1,0,0.9\n2,1,0,0.5\n3,1,0,0.95\n4,1,0,0.7\n5,1,0,1\n";
    let options = ImportOptions {
        min_coherence: Some(0.8),
        ..Default::default()
    };
    let got = import_one(text, "c.csv", &options).unwrap();
    assert_eq!(
        (got.summary.points, got.summary.dropped_low_coherence),
        (3, 2)
    );
    assert!(got
        .summary
        .line()
        .ends_with("; 2 dropped for coherence < 0.8"));
    // A set column: two members, in the order they first appear, each increasing.
    let text = "set,f_hz,mag,phase_deg\nlow,1,1,0\nhigh,1,2,0\nlow,2,1,-10\nhigh,2,2,-10\n";
    let all = import(text, "s.csv", &ImportOptions::default()).unwrap();
    assert_eq!(all.len(), 2);
    assert_eq!(all[0].summary.member.as_deref(), Some("low"));
    assert!((all[1].frf.response(2.0 * PI).norm() - 2.0).abs() < 1e-12);
    let e = import_one(text, "s.csv", &ImportOptions::default()).unwrap_err();
    assert!(e.to_string().contains("frf_set"), "{e}");
}

#[test]
fn frf_import_errors_name_the_row_or_the_columns_key() {
    let err = |text: &str, options: &ImportOptions| -> String {
        import(text, "m.csv", options).unwrap_err().to_string()
    };
    let d = ImportOptions::default();
    for (text, needles) in [
        (
            "Trace 2, Level\n1, 2\n",
            &["m.csv", "line 1", "`Trace 2`", "`columns`"][..],
        ),
        (
            "# bare numbers\n1 2 3\n",
            &["line 2", "3 numbers", "`columns`"][..],
        ),
        (
            "f_hz,re,im\n1,1,0\n2,1,0\n2,1,0\n",
            &["line 4", "line 3", "duplicate"][..],
        ),
        (
            "f_hz,re,im\n1,1,0\n3,1,0\n2,1,0\n",
            &["line 4", "increase strictly"][..],
        ),
        (
            "f_hz,re,im\n1,1,0\n2,NaN,0\n",
            &["line 3", "re must be finite"][..],
        ),
        ("f_hz,re,im\n1,1,0\n2,,0\n", &["line 3", "re is empty"][..]),
        ("f_hz,re,im\n1,1,0\n2,1\n", &["line 3", "2 fields"][..]),
        ("f_hz;re;im\n1;1,5;0\n", &["line 2", "decimal = \",\""][..]),
        ("f_hz,re,mag_db\n1,1,0\n", &["re and im", "f_hz,re,im"][..]),
        (
            "f_hz,re,im,coherence\n1,1,0,1.5\n",
            &["line 2", "[0, 1]"][..],
        ),
        (
            "Phase, Frequency (Hz), Gain (dB)\n1,2,3\n",
            &["`Phase`", "`columns`"][..],
        ),
    ] {
        let e = err(text, &d);
        for n in needles {
            assert!(e.contains(n), "`{e}` lacks `{n}` (file {text:?})");
        }
    }
    let e = err(
        "f_hz,re,im\n1,1,0\n2,1,0\n",
        &ImportOptions {
            min_coherence: Some(0.5),
            ..Default::default()
        },
    );
    assert!(e.contains("no coherence"), "{e}");
}

#[test]
fn frf_import_delay_estimate_within_its_bound() {
    // Reference: the known delay of synthetic FRFs (several plants, delays 0–200 µs, noise
    // 0 and 1 % RMS complex). Bound (lti::frf_delay): |τ̂ − τ| ≤ 0.3/(2π f_max), the phase
    // error at the top of the band of the model a + c/ω for the delay-free phase.
    type Plant = fn(Complex64) -> Complex64;
    let mass: Plant = |s| 1.0 / (s * s);
    let lowpass: Plant = |s| (1.0 + s / (2.0 * PI * 200.0)).powi(-3);
    let plants: [(&str, Plant, f64, f64); 5] = [
        ("P-621 to 8 kHz", p621, 5.0, 8000.0),
        ("P-621 to 2 kHz", p621, 5.0, 2000.0),
        ("voice coil", voice_coil, 2.0, 8000.0),
        ("mass", mass, 1.0, 1000.0),
        ("third-order low-pass", lowpass, 1.0, 1e4),
    ];
    let mut rng = Rng(0xde1a7);
    let mut worst: f64 = 0.0;
    for (name, plant, f_lo, f_hi) in plants {
        let f = log_grid(f_lo, f_hi, 800);
        for tau in [0.0, 10e-6, 50e-6, 200e-6] {
            for sigma in [0.0, 0.01] {
                let g: Vec<Complex64> = f
                    .iter()
                    .map(|&f| {
                        let s = Complex64::new(0.0, 2.0 * PI * f);
                        let (n1, n2) = rng.normal_pair();
                        plant(s)
                            * (-s * tau).exp()
                            * Complex64::new(
                                1.0 + sigma * n1 / 2f64.sqrt(),
                                sigma * n2 / 2f64.sqrt(),
                            )
                    })
                    .collect();
                let frf = Frf::new(name, &f, &g).unwrap();
                let e = estimate_delay(&frf).unwrap_or_else(|| panic!("{name}: no estimate"));
                let bound = 0.3 / (2.0 * PI * f_hi);
                let err = e.delay_s - tau;
                worst = worst.max(err.abs() / bound);
                assert!(
                    err.abs() <= bound,
                    "{name}, τ {tau}, σ {sigma}: τ̂ {} (error {:.3} µs, bound {:.3} µs)",
                    e.delay_s,
                    err * 1e6,
                    bound * 1e6
                );
            }
        }
    }
    eprintln!("delay estimate: worst error {:.2} of the bound", worst);
}

fn resetshape(args: &[&str], dir: &Path) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_resetshape"))
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap()
}

/// The Keysight-style file of the guide: `#` header lines, Hz/dB/deg, no column map.
fn keysight_file(tau_s: f64) -> String {
    let mut s = String::from(
        "# Agilent/Keysight network analyzer export\n# SYNTHETIC: the P-621 plant\n\
         Frequency (Hz), Gain (dB), Phase (deg)\n",
    );
    let mut prev: Option<f64> = None;
    for f in log_grid(5.0, 8000.0, 801) {
        let s_ = Complex64::new(0.0, 2.0 * PI * f);
        let g = p621(s_) * (-s_ * tau_s).exp();
        let p = match prev {
            None => g.arg(),
            Some(q) => resetshape::lti::frf::unwrap_near(g.arg(), q),
        };
        prev = Some(p);
        s.push_str(&format!(
            "{f:.6}, {:.6}, {:.5}\n",
            20.0 * g.norm().log10(),
            p.to_degrees()
        ));
    }
    s
}

fn frf_config(dir: &Path, data: &str, extra: &str) -> String {
    let base = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/p621_frf.toml"),
    )
    .unwrap();
    let start = base.find("[plant]").unwrap();
    let end = base.find("[uncertainty]").unwrap();
    let toml = format!(
        "{}[plant]\nkind = \"frf\"\npath = \"{data}\"\n{extra}\n{}",
        &base[..start],
        &base[end..]
    );
    std::fs::write(dir.join("c.toml"), toml).unwrap();
    "c.toml".into()
}

#[test]
fn frf_import_design_on_a_keysight_file_without_a_column_map() {
    // Acceptance (issue 30): `resetshape design` on an Hz/dB/deg file with a `#` header.
    // Reference: the same plant written as `f_hz,re,im` (the format of before): the same
    // KP to 1e-6 (the Keysight file prints 6 decimals of dB and 5 of degrees).
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    std::fs::write(d.join("stage.csv"), keysight_file(0.0)).unwrap();
    let cfg = frf_config(d, "stage.csv", "");
    let out = resetshape(&["design", &cfg], d);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        text.contains(
            "read 801 points, 5 Hz–8 kHz, columns f_hz, mag_db, phase_deg (header line 3)"
        ),
        "{text}"
    );
    let mut plain = String::from("f_hz,re,im\n");
    for f in log_grid(5.0, 8000.0, 801) {
        let g = p621(Complex64::new(0.0, 2.0 * PI * f));
        plain.push_str(&format!("{f:.6},{:.17e},{:.17e}\n", g.re, g.im));
    }
    std::fs::write(d.join("plain.csv"), plain).unwrap();
    let kp = |cfg: &str| -> f64 {
        let out = resetshape(&["design", cfg, "--json", "-"], d);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        v["linear"]["kp"].as_f64().unwrap()
    };
    let k_keysight = kp(&cfg);
    let cfg_plain = frf_config(d, "plain.csv", "");
    let k_plain = kp(&cfg_plain);
    assert!(
        (k_keysight / k_plain - 1.0).abs() < 1e-6,
        "{k_keysight} vs {k_plain}"
    );
}

#[test]
fn frf_import_delay_estimate_splits_the_delay_off_the_data() {
    // Reference: the known 50 µs delay of the synthetic file (bound of the estimate test:
    // 0.3/(2π·8 kHz) = 6 µs); the loop's response is unchanged, so KP is that of the
    // data as is (to the interpolation of the phase, 1e-4).
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    std::fs::write(d.join("stage.csv"), keysight_file(50e-6)).unwrap();
    let json = |cfg: &str| -> serde_json::Value {
        let out = resetshape(&["design", cfg, "--json", "-"], d);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        serde_json::from_slice(&out.stdout).unwrap()
    };
    let cfg = frf_config(d, "stage.csv", "");
    let as_is = json(&cfg);
    let cfg = frf_config(d, "stage.csv", "delay_s = \"estimate\"");
    let split = json(&cfg);
    let imp = &split["frf_import"][0];
    let tau = imp["delay_split_s"].as_f64().unwrap();
    assert!((tau - 50e-6).abs() < 6e-6, "{tau}");
    assert_eq!(imp["delay_estimate"]["delay_s"].as_f64().unwrap(), tau);
    let k = |v: &serde_json::Value| v["linear"]["kp"].as_f64().unwrap();
    assert!(
        (k(&split) / k(&as_is) - 1.0).abs() < 1e-4,
        "{} vs {}",
        k(&split),
        k(&as_is)
    );
    // A column name that is not one: the key as written.
    let cfg = frf_config(
        d,
        "stage.csv",
        "columns = [\"f_hz\", \"gain_db\", \"phase_deg\"]",
    );
    let out = resetshape(&["design", &cfg], d);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("plant.columns[1]"),
        "{err}"
    );
}

#[test]
#[cfg_attr(
    not(resetshape_python),
    ignore = "needs the reference Python (numpy, scipy, python-control): set RESETSHAPE_PYTHON or create .venv as .ci/run does"
)]
fn frf_set_design_member_margins_against_python_control() {
    // Reference: python-control's `margin` of each member's loop KP·C·P_m (C written out
    // in tests/reference/frf_set_margins.py, P_m the member's samples) at the set's KP.
    // Tolerance: 0.5 % in fc and 0.3° in PM, the difference between python-control's
    // interpolation of the samples and the design's (ln|G| and phase linear in ln ω on
    // the analysis grid) near a cross-over; members with more than one cross-over
    // (noise near |L| = 1) are compared by their worst margin, which is what both report.
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let out = resetshape(
        &["design", "configs/p621_frf_set.toml", "--json", "-"],
        root,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let set = &v["frf_set"];
    let kp = set["kp"].as_f64().unwrap();
    let members = set_members_json(root);
    let input = serde_json::json!({
        "kp": kp,
        "pi2": {"fi_hz": 300.0, "fi2_hz": 40.0},
        "notch": {"f_hz": 747.0, "zeta_num": 0.0089, "zeta_den": 1.0},
        "members": members,
    });
    let reference = crate::common::run_reference("frf_set_margins.py", &input);
    for (i, m) in set["members"].as_array().unwrap().iter().enumerate() {
        let r = &reference["results"][i];
        let pm = m["sweep"]["pm_deg"]["nominal"].as_f64().unwrap();
        let pm_ref = r["pm_deg"].as_f64().unwrap();
        eprintln!(
            "member {}: PM {pm:.3} vs {pm_ref:.3} deg, fc {:.3} vs {:.3} Hz",
            i + 1,
            m["sweep"]["fc_hz"]["nominal"].as_f64().unwrap(),
            r["wcp_hz"].as_f64().unwrap()
        );
        assert!(
            (pm - pm_ref).abs() < 0.3,
            "member {}: PM {pm} vs {pm_ref}",
            i + 1
        );
    }
    // The binding member is the one of least KP*, and KP is its KP*.
    let kp_star: Vec<f64> = set["members"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["kp_star"].as_f64().unwrap())
        .collect();
    let least = kp_star.iter().cloned().fold(f64::INFINITY, f64::min);
    let b = set["binding_member"].as_u64().unwrap() as usize;
    assert_eq!(kp_star[b], least);
    assert_eq!(kp, least);
}

#[test]
fn coherence_weighted_fit_is_closer_to_the_true_plant() {
    // Reference: the P-621 plant of eq. (1) (written out above), sampled at 300 points
    // 5 Hz–5 kHz with complex relative noise whose standard deviation follows the H1
    // estimate's, 0.02·sqrt((1 − γ²)/γ²) (Bendat & Piersol eq. 9.90): γ² = 0.995 on most
    // points, 0.2 on every third, so those carry 15 times the noise. The file is read by
    // the importer (its coherence column), weighted by `coherence_weights`, fitted with the
    // plant's own order 3, and both fits are compared with the true plant on the samples.
    use resetshape::lti::vector_fit::{coherence_weights, fit, FitOptions, FitOrder};
    let f = log_grid(5.0, 5000.0, 300);
    let mut rng = Rng(30);
    let mut text = String::from("f_hz,re,im,coherence\n");
    for (k, &fk) in f.iter().enumerate() {
        let gamma2: f64 = if k % 3 == 0 { 0.2 } else { 0.995 };
        let sigma = 0.02 * ((1.0 - gamma2) / gamma2).sqrt();
        let (a, b) = rng.normal_pair();
        let g = p621(Complex64::new(0.0, 2.0 * PI * fk));
        let y = g * (Complex64::new(1.0, 0.0) + Complex64::new(a, b) * (sigma / 2f64.sqrt()));
        text.push_str(&format!("{fk:.9},{:.12e},{:.12e},{gamma2}\n", y.re, y.im));
    }
    let got = import_one(&text, "noisy.csv", &ImportOptions::default()).unwrap();
    let coherence = got
        .coherence
        .as_deref()
        .expect("the file has a coherence column");
    assert_eq!(coherence.len(), f.len());
    let fixed = |weights| FitOptions {
        order: FitOrder::Fixed(3),
        weights,
        ..FitOptions::default()
    };
    let unweighted = fit(&got.frf, &fixed(None)).unwrap();
    let weighted = fit(&got.frf, &fixed(Some(coherence_weights(coherence)))).unwrap();
    // The app's `kind = "frf"` path passes the same weights.
    let spec = resetshape_app::config::FrfSpec::default();
    assert_eq!(
        spec.fit_options(Some(coherence)).weights,
        Some(coherence_weights(coherence))
    );
    let rms_to_truth = |m: &resetshape::lti::vector_fit::FittedModel| {
        let e2: f64 = f
            .iter()
            .map(|&fk| {
                let s = Complex64::new(0.0, 2.0 * PI * fk);
                let g = p621(s);
                ((m.response(s.im) - g).norm() / g.norm()).powi(2)
            })
            .sum();
        100.0 * (e2 / f.len() as f64).sqrt()
    };
    let (e_w, e_u) = (rms_to_truth(&weighted), rms_to_truth(&unweighted));
    eprintln!("RMS error to the true plant: weighted {e_w:.4} %, unweighted {e_u:.4} %");
    // Weighting by inverse variance must at least halve the error to the truth.
    assert!(e_w < 0.5 * e_u, "weighted {e_w} % vs unweighted {e_u} %");
}

#[test]
#[cfg_attr(
    not(resetshape_python),
    ignore = "needs the reference Python (numpy, scipy, python-control): set RESETSHAPE_PYTHON or create .venv as .ci/run does"
)]
fn frf_set_cglp_member_margins_against_python_control() {
    // Reference: tests/reference/frf_set_cglp_margins.py — python-control's `margin` of
    // each member's SIDF loop KP·𝒞1·C·P_m at the set's CgLp KP (𝒞1 the closed form of
    // eq. 16, C written out, P_m the member's samples), and each member's eq. (8) gain
    // KP*_m from its own band edge (linear interpolation of the samples in ln ω), whose
    // least names the binding member. Tolerances: 0.3° in PM and 0.5 % in fc as in
    // `frf_set_design_member_margins_against_python_control` (interpolation of the samples
    // near the cross-over), 0.5 % in KP*.
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let out = resetshape(
        &["design", "configs/p621_frf_set.toml", "--json", "-"],
        root,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let set = &v["frf_set_methods"]["cglp"];
    let kp = set["kp"].as_f64().unwrap();
    let members = set_members_json(root);
    let input = serde_json::json!({
        "kp": kp,
        "pm_min_deg": 48.0,
        "kappa_max": 1.0,
        "pi2": {"fi_hz": 300.0, "fi2_hz": 40.0},
        "notch": {"f_hz": 747.0, "zeta_num": 0.0089, "zeta_den": 1.0},
        "cglp": {"fr_hz": 324.0, "ff_hz": 4206.0, "gamma": 0.3},
        "members": members,
    });
    let reference = crate::common::run_reference("frf_set_cglp_margins.py", &input);
    let ours = set["members"].as_array().unwrap();
    assert_eq!(ours.len(), 5);
    for (i, m) in ours.iter().enumerate() {
        let r = &reference["results"][i];
        let (pm, pm_ref) = (
            m["sweep"]["pm_deg"]["nominal"].as_f64().unwrap(),
            r["pm_deg"].as_f64().unwrap(),
        );
        let (fc, fc_ref) = (
            m["sweep"]["fc_hz"]["nominal"].as_f64().unwrap(),
            r["wcp_hz"].as_f64().unwrap(),
        );
        let (ks, ks_ref) = (
            m["kp_star"].as_f64().unwrap(),
            r["kp_star"].as_f64().unwrap(),
        );
        eprintln!(
            "member {}: PM {pm:.3} vs {pm_ref:.3} deg, fc {fc:.3} vs {fc_ref:.3} Hz, KP* {ks:.5} vs {ks_ref:.5}",
            i + 1
        );
        assert!(
            (pm - pm_ref).abs() < 0.3,
            "member {}: PM {pm} vs {pm_ref}",
            i + 1
        );
        assert!(
            (ks - ks_ref).abs() < 5e-3 * ks_ref,
            "member {}: KP* {ks} vs {ks_ref}",
            i + 1
        );
        // fc is the highest cross-over; python-control's wcp is the one of least margin,
        // the same cross-over unless the member crosses more than once.
        if m["sweep"].get("multiple_crossovers").is_none() {
            assert!(
                (fc - fc_ref).abs() < 5e-3 * fc_ref,
                "member {}: fc {fc} vs {fc_ref}",
                i + 1
            );
        }
    }
    let b = set["binding_member"].as_u64().unwrap();
    assert_eq!(b, reference["binding"].as_u64().unwrap());
    // The set's CgLp verdict is every member's (κ̄ = 1: the set carries the variation).
    let all = ours.iter().all(|m| m["sweep"]["robust"].as_bool().unwrap());
    assert_eq!(set["robust"].as_bool().unwrap(), all);
    // Every member has its own fitted model, named after its file, and its own verdicts;
    // the set's certificate is the conjunction of the members'.
    let methods = v["frf_set_methods"]["members"].as_array().unwrap();
    let mut every = true;
    for (m, f) in methods.iter().zip([
        "p621_set_1",
        "p621_set_2",
        "p621_set_3",
        "p621_set_4",
        "p621_set_5",
    ]) {
        assert!(m["name"].as_str().unwrap().starts_with(f), "{m}");
        assert!(m["model"]["block"].as_str().unwrap().contains(f), "{m}");
        assert!(m["model"]["rms_error_pct"].as_f64().unwrap().is_finite());
        let lin = m["linear_stability"]["base_linear_stable"]
            .as_bool()
            .unwrap();
        let c = &m["cglp_stability"];
        let cert = c["h_beta_feasible"].as_bool() == Some(true)
            || c["theta_n_certified"].as_bool() == Some(true);
        every &= lin && c["base_linear_stable"].as_bool().unwrap() && cert;
    }
    assert_eq!(
        v["frf_set_methods"]["certified_for_every_member"].as_bool(),
        Some(every)
    );
}

#[test]
fn set_tuner_over_a_duplicated_member_is_the_single_plant_tuner() {
    // Reference: the single-plant exact tuner (`kind = "frf"`, the code path without
    // members) on the same file. A set whose two members are that file scores every
    // candidate over both (`Search::with_members`); with identical members the set's KP
    // is the member's KP* and every check is the single plant's, so the optimum must be
    // the same point of the search (to 1e-12 relative).
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let data = root.join("data/p621_set_1_0.5V.csv");
    let dir = tempfile::tempdir().unwrap();
    let rest = "[uncertainty]\nkappa_max = 1.0\n[requirements]\npm_min_deg = 48.0\n\
                pm_max_deg = 61.0\n[[linear]]\nkind = \"pi2\"\nfi_hz = 300.0\nfi2_hz = 40.0\n\
                [[linear]]\nkind = \"notch\"\nf_hz = 747.0\nzeta_num = 0.0089\nzeta_den = 1.0\n\
                [cglp]\nmode = \"optimize\"\n";
    let d = data.display();
    let configs = [
        (
            "one.toml",
            format!("[plant]\nkind = \"frf\"\npath = \"{d}\"\n{rest}"),
        ),
        (
            "set.toml",
            format!("[plant]\nkind = \"frf_set\"\npaths = [\"{d}\", \"{d}\"]\n{rest}"),
        ),
    ];
    let mut got = Vec::new();
    for (name, text) in &configs {
        let path = dir.path().join(name);
        std::fs::write(&path, text).unwrap();
        let out = resetshape(&["design", path.to_str().unwrap(), "--json", "-"], root);
        assert!(
            out.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let c = &v["cglp"];
        got.push(["gamma", "fr_hz", "ff_hz", "kp"].map(|k| c[k].as_f64().unwrap()));
    }
    eprintln!("single {:?}, set of two {:?}", got[0], got[1]);
    for (a, b) in got[0].iter().zip(&got[1]) {
        assert!((a - b).abs() <= 1e-12 * a.abs(), "{a} vs {b}");
    }
}

#[test]
#[cfg_attr(
    not(resetshape_python),
    ignore = "needs the reference Python (numpy, scipy, python-control): set RESETSHAPE_PYTHON or create .venv as .ci/run does"
)]
fn set_tuner_without_a_feasible_cglp_reports_the_rest_and_the_reason() {
    // configs/p621_frf_set.toml with the exact tuner on: no CgLp keeps the 5 V member in
    // the band, so the design reports the robust linear design and the set's sections
    // without a CgLp, exits 0 as a fixed design that is not robust does, and names the
    // member, the κ and the margin that fail for the CgLp tuned on member 1 alone.
    // Reference: python-control's `margin` of each member's SIDF loop at that CgLp and
    // the set's KP (tests/reference/frf_set_cglp_margins.py): the worst member is the one
    // whose margin leaves [φm, φM] by the most, and its margin agrees within 0.3° (the
    // interpolation of the samples near the cross-over, as in
    // frf_set_cglp_member_margins_against_python_control).
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let set = std::fs::read_to_string(root.join("configs/p621_frf_set.toml")).unwrap();
    let cut = set.find("[cglp]").unwrap();
    let text = format!(
        "{}[cglp]\nmode = \"optimize\"\n",
        set[..cut].replace("../data/", &format!("{}/data/", root.display()))
    );
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("set_tuned.toml");
    std::fs::write(&path, text).unwrap();
    let out = resetshape(&["design", path.to_str().unwrap(), "--json", "-"], root);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(v.get("cglp").is_none(), "no tuned CgLp");
    assert!(v["linear"]["kp"].as_f64().unwrap() > 0.0);
    assert!(v["frf_set"]["kp"].as_f64().unwrap() > 0.0);
    let f = &v["cglp_tuning_failure"];
    assert!(f["reason"].as_str().unwrap().contains("no CgLp"), "{f}");
    let c = &f["first_member_cglp"];
    let kp = f["over_set"]["kp"].as_f64().unwrap();
    let members = set_members_json(root);
    let input = serde_json::json!({
        "kp": kp,
        "pm_min_deg": 48.0,
        "kappa_max": 1.0,
        "pi2": {"fi_hz": 300.0, "fi2_hz": 40.0},
        "notch": {"f_hz": 747.0, "zeta_num": 0.0089, "zeta_den": 1.0},
        "cglp": {"fr_hz": c["fr_hz"], "ff_hz": c["ff_hz"], "gamma": c["gamma"]},
        "members": members,
    });
    let reference = crate::common::run_reference("frf_set_cglp_margins.py", &input);
    let pm_ref: Vec<f64> = reference["results"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["pm_deg"].as_f64().unwrap())
        .collect();
    eprintln!("reference PM per member {pm_ref:?}");
    // The member that leaves the band [φm, φM] = [48°, 61°] by the most.
    let outside = |pm: f64| (48.0 - pm).max(pm - 61.0);
    let text =
        String::from_utf8_lossy(&resetshape(&["design", path.to_str().unwrap()], root).stdout)
            .into_owned();
    assert!(
        text.contains("CgLp tuning over the set: no feasible CgLp"),
        "{text}"
    );
    if f.get("worst_member").is_none() {
        // The CgLp tuned on member 1 alone keeps every member in the band (the tuner with
        // the edge scan lands there; the set's search still reports none: a known defect,
        // docs/method.md §6, "Feasible islands"): python-control must agree, within the 0.3° of the
        // interpolation.
        for (m, pm) in pm_ref.iter().enumerate() {
            assert!(outside(*pm) < 0.3, "member {m}: {pm}");
        }
        return;
    }
    let worst = (0..pm_ref.len())
        .max_by(|&a, &b| outside(pm_ref[a]).total_cmp(&outside(pm_ref[b])))
        .unwrap();
    assert!(
        outside(pm_ref[worst]) > 0.0,
        "the reference finds a member outside the band"
    );
    assert_eq!(f["worst_member"].as_u64().unwrap() as usize, worst);
    let viol = &f["worst_violation"];
    assert_eq!(viol["kappa"].as_f64().unwrap(), 1.0);
    let pm = viol["pm_deg"].as_f64().unwrap();
    assert!(
        (pm - pm_ref[worst]).abs() < 0.3,
        "{pm} vs {}",
        pm_ref[worst]
    );
    assert!((viol["by_deg"].as_f64().unwrap() - outside(pm)).abs() < 1e-9);
    // The text says the same.
    assert!(
        text.contains(&format!("worst member               member {}", worst + 1)),
        "{text}"
    );
}

#[test]
#[cfg_attr(
    not(resetshape_python),
    ignore = "needs the reference Python (numpy, scipy, python-control): set RESETSHAPE_PYTHON or create .venv as .ci/run does"
)]
fn export_on_a_set_checks_every_member_and_names_the_binding_one() {
    // Reference: python-control's `margin` of each member's loop KP·C·P_m at the exported
    // KP (tests/reference/frf_set_margins.py, P_m the member's samples). At fs = 1 MHz the
    // sampled loop loses at most ω_c·(T/2 + T) = 0.24° at fc ≤ 440 Hz (the hold and one
    // sample of computational delay), on top of the 0.3° of the continuous comparison
    // (frf_set_design_member_margins_against_python_control): tolerance 0.55°. The binding
    // member is the one whose margin is nearest (or farthest outside) the band's edge.
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("out");
    let args = |allow: bool| {
        let mut a = vec![
            "export".to_string(),
            "configs/p621_frf_set.toml".into(),
            "--fs-hz".into(),
            "1e6".into(),
            "--controller".into(),
            "robust-linear".into(),
            "--out".into(),
            out_dir.display().to_string(),
        ];
        if allow {
            a.push("--allow-outside-band".into());
        }
        a
    };
    let refused = resetshape(
        &args(false).iter().map(|s| s.as_str()).collect::<Vec<_>>(),
        root,
    );
    assert!(!refused.status.success());
    let e = String::from_utf8_lossy(&refused.stderr);
    assert!(e.contains("member 5 of the set"), "{e}");
    let out = resetshape(
        &args(true).iter().map(|s| s.as_str()).collect::<Vec<_>>(),
        root,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("sampled_loop.json")).unwrap())
            .unwrap();
    let kp = v["kp"].as_f64().unwrap();
    let members = set_members_json(root);
    let input = serde_json::json!({
        "kp": kp,
        "pi2": {"fi_hz": 300.0, "fi2_hz": 40.0},
        "notch": {"f_hz": 747.0, "zeta_num": 0.0089, "zeta_den": 1.0},
        "members": members,
    });
    let reference = crate::common::run_reference("frf_set_margins.py", &input);
    let ours = v["members"].as_array().unwrap();
    assert_eq!(ours.len(), 5);
    let mut pm_ref = Vec::new();
    for (i, m) in ours.iter().enumerate() {
        let pm = m["pm_deg"]["nominal"].as_f64().unwrap();
        let r = reference["results"][i]["pm_deg"].as_f64().unwrap();
        eprintln!(
            "member {}: sampled PM {pm:.3} vs python-control {r:.3} deg",
            i + 1
        );
        assert!((pm - r).abs() < 0.55, "member {}: {pm} vs {r}", i + 1);
        pm_ref.push(r);
    }
    let margin = |pm: f64| (pm - 48.0).min(61.0 - pm);
    let least = (0..5)
        .min_by(|&a, &b| margin(pm_ref[a]).total_cmp(&margin(pm_ref[b])))
        .unwrap();
    assert_eq!(v["binding_member"].as_u64().unwrap() as usize, least);
    assert!(v["unsafe_reason"]
        .as_str()
        .unwrap()
        .contains(&format!("member {}", least + 1)));
}
