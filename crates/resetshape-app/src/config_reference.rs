//! The configuration reference: every table and key of the TOML schema ([`crate::config`])
//! with its unit, default, bound and meaning, as one description ([`keys`]) from which
//! `docs/config.md` is generated ([`markdown`]). The defaults and bounds are read from the
//! constants the parser and the method use ([`crate::config::defaults`],
//! [`resetshape::limits`], [`proposition1`]), so the reference cannot drift from them; the
//! test `config_reference` checks that the schema accepts exactly the keys listed here.
//!
//! Regenerate: `cargo run -p resetshape-app --example config_reference > docs/config.md`
//! (or `RESETSHAPE_BLESS=1 cargo test --test it config_reference`).

use resetshape::design::accuracy::{OVERSHOOT_KAPPA_POINTS, STEP_HORIZON_S};
use resetshape::design::objective::{
    MAX_SHAPING_RATIO, PAPER_FF_MAX_HZ, PAPER_GAMMA_MIN, PAPER_NU,
};
use resetshape::design::proposition1;
use resetshape::limits::{
    MAX_AMPLITUDE, MAX_AMPLITUDE_LIST, MAX_CONTROLLER_STEPS, MAX_DAMPING, MAX_DELAY_S,
    MAX_FREQUENCY_HZ, MAX_FRF_SAMPLES, MAX_GAIN, MAX_GRID_POINTS, MAX_KAPPA, MAX_KAPPA_POINTS,
    MAX_LINEAR_BLOCKS, MAX_LOOP_ORDER, MAX_MULTISINE_COMPONENTS, MAX_RESET_ORDER,
    MAX_SAMPLES_PER_CASE, MAX_SAMPLING_RATE_HZ, MAX_SIMULATION_LIST, MIN_AMPLITUDE,
    MIN_FREQUENCY_HZ, MIN_GAIN,
};

use crate::block_spec::MAX_LABEL_CHARS;
use crate::config::defaults;
use resetshape::simulation::discrete::NO_PREWARP_HZ;

/// One key of the configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct KeyDoc {
    /// The table the key is written in: `plant`, `linear` (each `[[linear]]`),
    /// `simulation.references` (each `[[simulation.references]]`),
    /// `simulation.references.components` (each component of a `multi_sine`), …
    pub table: &'static str,
    /// The `kind` of a tagged table the key belongs to (`lead` of `[[linear]]`).
    pub kind: Option<&'static str>,
    pub key: &'static str,
    /// `–` for a number without unit.
    pub unit: &'static str,
    /// `None`: the key is required.
    pub default: Option<String>,
    /// The values accepted.
    pub bound: String,
    pub meaning: &'static str,
    /// A valid TOML value of the key (the tests set each key alone to it).
    pub example: &'static str,
}

/// One table (or kind of a tagged table) of the configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct TableDoc {
    pub table: &'static str,
    pub kind: Option<&'static str>,
    /// How the table is written (`[[linear]]` with `kind = "lead"`).
    pub header: String,
    pub meaning: String,
}

fn freq() -> String {
    format!("[{MIN_FREQUENCY_HZ:e}, {MAX_FREQUENCY_HZ:e}] Hz")
}

fn gain() -> String {
    format!("[{MIN_GAIN:e}, {MAX_GAIN:e}]")
}

fn damping(open: bool) -> String {
    format!("{}0, {MAX_DAMPING:e}]", if open { "(" } else { "[" })
}

/// A [`KeyDoc`] of the table `(table, kind)`.
fn key(
    (table, kind): (&'static str, Option<&'static str>),
    key: &'static str,
    unit: &'static str,
    default: Option<String>,
    bound: String,
    meaning: &'static str,
    example: &'static str,
) -> KeyDoc {
    KeyDoc {
        table,
        kind,
        key,
        unit,
        default,
        bound,
        meaning,
        example,
    }
}

/// The keys of the block kinds a `[plant]` and a `[[linear]]` share (`piezo`, `tf`, `frf`,
/// `mass`, `zpk`, `ss`).
fn model_blocks(table: &'static str) -> Vec<KeyDoc> {
    let piezo = Some("piezo");
    let tf = Some("tf");
    let frf = Some("frf");
    let (mass, zpk, ss) = (Some("mass"), Some("zpk"), Some("ss"));
    vec![
        key((table, piezo), "ke", "–", None, gain(), "amplifier gain of Pe = ke/(s/ωe + 1), eq. (1)", "10.0"),
        key((table, piezo), "fe_hz", "Hz", None, freq(), "electrical corner frequency fe = ωe/2π", "935.0"),
        key((table, piezo), "km", "µm/V", None, gain(), "mechanical DC gain of Pm = km/(s²/ωm² + 2ζm s/ωm + 1)", "0.4986"),
        key((table, piezo), "fm_hz", "Hz", None, freq(), "mechanical resonance fm = ωm/2π", "747.0"),
        key((table, piezo), "zeta_m", "–", None, damping(true), "damping ratio ζm of the resonance (an undamped mode is refused)", "0.0089"),
        key((table, tf), "num", "–", None,
            format!("1 to {} finite coefficients (the loop-order limit {MAX_LOOP_ORDER}); the zeros must be computable", MAX_LOOP_ORDER + 1),
            "numerator coefficients, highest power of s first; s = jω with ω in rad/s", "[1.0]"),
        key((table, tf), "den", "–", None,
            format!("1 to {} finite coefficients, degree ≥ that of num (proper); every pole stable and below 2π·{MAX_FREQUENCY_HZ:e} Hz", MAX_LOOP_ORDER + 1),
            "denominator coefficients, highest power of s first (s in rad/s): `[1e-3, 1.0]` is 1/(s/1000 + 1), a pole at 1000 rad/s", "[1e-3, 1.0]"),
        key((table, tf), "name", "–", Some(format!("\"{}\"", defaults::TF_NAME)), format!("1 to {MAX_LABEL_CHARS} characters, no control characters, not a spelling of NaN, inf or null"),
            "the block's name in the report and in errors", "\"stage\""),
        key((table, frf), "path", "path", None,
            format!("a regular file of at most {MAX_FRF_SAMPLES} points: comment lines (# ! * %), a header naming the columns (or `columns`), rows separated by , ; tab or spaces (docs/guide.md, \"Measured FRFs\")"),
            "measured frequency response, relative to the configuration's folder (`csv` is accepted for it); the analysis grid stays inside its frequency range; the frequency-domain results use the data, the methods that need a state space (simulations, two-resets check, H_β LMI, `export`, `verify`) its fitted model (`fit_order`)",
            "\"frf.csv\""),
        key((table, frf), "columns", "–", Some("the file's header".into()),
            "names in file order, each one of f_hz, f_rad_s, re, im, mag, mag_db, phase_deg, phase_rad, coherence, set, skip; one frequency and re + im or a magnitude + a phase".into(),
            "what each column of the file holds, overriding its header (needed for a file without a recognised header)",
            "[\"f_hz\", \"mag_db\", \"phase_deg\"]"),
        key((table, frf), "decimal", "–", Some("\".\"".into()), "\".\" or \",\"".into(),
            "the decimal mark of the file's numbers; with \",\" the fields are separated by ; tab or spaces",
            "\",\""),
        key((table, frf), "min_coherence", "–", Some("none (every row kept)".into()), "[0, 1]; needs a coherence column".into(),
            "rows whose coherence is below it are dropped (and counted in the output)",
            "0.8"),
        key((table, frf), "fit_order", "–", Some("\"auto\"".into()),
            format!("\"auto\" or an integer in 1 ..= {MAX_LOOP_ORDER}, below the number of samples"),
            // Built from the method's constants (one place for each), leaked once: the
            // reference is made a few times per process.
            Box::leak(format!("poles of the rational model fitted to the data (vector fitting: stable poles, relative error weighted); \"auto\": the smallest order whose RMS error none of the next {} orders improves by {} %, or one below {} %", resetshape::lti::vector_fit::AUTO_LOOKAHEAD, 100.0 * resetshape::lti::vector_fit::AUTO_MIN_IMPROVEMENT, resetshape::lti::vector_fit::AUTO_TARGET_RMS_PCT).into_boxed_str()),
            "6"),
        key((table, frf), "fit_delay_s", "s", Some("0".into()), "finite, ≥ 0".into(),
            "input delay contained in the data: removed before the fit, a separate term e^{−s·fit_delay_s} of the model (not `delay_s`, which adds a delay after the block)",
            "1e-4"),
        key((table, mass), "m", "kg", None, gain(), "mass m of 1/(m s² + c s + k) (the plant's own units: the output per input unit over s²)", "0.5"),
        key((table, mass), "c", "N·s/m", Some("0".into()), format!("[0, {MAX_GAIN:e}]"), "damping c", "0.1"),
        key((table, mass), "k", "N/m", Some("0".into()), format!("[0, {MAX_GAIN:e}]"), "stiffness k (0 with c = 0: a pure mass, a double integrator)", "10.0"),
        key((table, zpk), "zeros", "Hz", Some("[] (none)".into()),
            format!("roots s/2π, |root| ≤ {MAX_FREQUENCY_HZ:e} Hz, at most as many as poles"),
            "zeros in Hz: a number is a real root (a zero at −50 Hz is `-50`), a pair `[re, im]` the complex pair re ± j·|im|, written once", "[-50.0]"),
        key((table, zpk), "poles", "Hz", None,
            format!("roots s/2π in the closed left half-plane, |root| ≤ {MAX_FREQUENCY_HZ:e} Hz"),
            "poles in Hz, written as the zeros (a stable pole at 100 Hz is `-100`; a lightly damped pair at 747 Hz `[-6.6, 747.0]`)", "[-100.0, [-6.6, 747.0]]"),
        key((table, zpk), "k", "–", None, gain(),
            "gain of k·Π(s − zᵢ)/Π(s − pᵢ) with the roots in rad/s (python-control's and MATLAB's zpk gain)", "1.0"),
        key((table, ss), "a", "–", None, format!("n×n, finite, stable, n ≤ {MAX_LOOP_ORDER}"), "state matrix A (rows as arrays), s in rad/s", "[[0.0, 1.0], [-100.0, -1.0]]"),
        key((table, ss), "b", "–", None, "n×1".into(), "input matrix B, one row per state: `[[b1], [b2]]`", "[[0.0], [1.0]]"),
        key((table, ss), "c", "–", None, "1×n".into(), "output matrix C: `[[c1, c2]]`", "[[1.0, 0.0]]"),
        key((table, ss), "d", "–", Some("[[0.0]]".into()), "1×1".into(), "feedthrough D", "[[0.0]]"),
    ]
}

/// `delay_s` of every block kind, plant or controller.
fn delay_keys() -> Vec<KeyDoc> {
    tables()
        .into_iter()
        .filter(|t| (t.table == "plant" || t.table == "linear") && t.kind != Some("frf_set"))
        .map(|t| {
            if t.kind == Some("frf") {
                return key((t.table, t.kind), "delay_s", "s", Some("none".into()),
                    format!("[0, {MAX_DELAY_S}] s, or \"estimate\"; the loop's total at most {MAX_DELAY_S} s"),
                    "time delay e^(−s·delay_s) after the block, as for every block; \"estimate\": the delay read off the data's high-frequency phase (a − ωτ + c/ω fit, docs/guide.md) is split off the data as its own block (the loop's response is unchanged)",
                    "\"estimate\"");
            }
            key((t.table, t.kind), "delay_s", "s", Some("none".into()),
                format!("[0, {MAX_DELAY_S}] s, and the loop's total at most {MAX_DELAY_S} s"),
                "time delay e^(−s·delay_s) after the block: exact in the frequency domain and in both simulations (sampled and exact); the exact steady state and the H_β LMI refuse a delayed loop (θ_N still certifies)",
                "2e-4")
        })
        .collect()
}

/// Every key the configuration accepts, table by table, in the order of `docs/config.md`.
pub fn keys() -> Vec<KeyDoc> {
    let mut v = model_blocks("plant");
    let set = ("plant", Some("frf_set"));
    v.extend([
        key(set, "paths", "path", None,
            "one or more files, each as `path` of kind frf; a file with a `set` column gives one member per label".into(),
            "the measured FRFs of the set, relative to the configuration's folder; the analysis grid must lie inside every member's range",
            "[\"a.csv\", \"b.csv\"]"),
        key(set, "columns", "–", Some("each file's header".into()),
            "as `columns` of kind frf".into(),
            "what each column holds, for every file of the set",
            "[\"f_hz\", \"mag_db\", \"phase_deg\"]"),
        key(set, "decimal", "–", Some("\".\"".into()), "\".\" or \",\"".into(),
            "the decimal mark of the files' numbers", "\",\""),
        key(set, "min_coherence", "–", Some("none (every row kept)".into()), "[0, 1]; needs a coherence column".into(),
            "rows whose coherence is below it are dropped (and counted)", "0.8"),
        key(set, "delay_s", "s", Some("none".into()),
            format!("[0, {MAX_DELAY_S}] s, or \"estimate\"; the loop's total at most {MAX_DELAY_S} s"),
            "as `delay_s` of kind frf, for every member: a delay after each member, or (\"estimate\") each member's own delay read off its high-frequency phase and split off its data",
            "\"estimate\""),
        key(set, "fit_order", "–", Some("\"auto\"".into()),
            format!("as `fit_order` of kind frf (\"auto\" or 1 ..= {MAX_LOOP_ORDER})"),
            "poles of the model fitted to every member (each member its own fit, weighted by its coherence)",
            "8"),
        key(set, "fit_delay_s", "s", Some("0".into()), "finite, ≥ 0".into(),
            "as `fit_delay_s` of kind frf: the input delay contained in every member's data, a separate term of each fit",
            "1e-4"),
    ]);
    let u = "uncertainty";
    v.extend([
        key((u, None), "kappa_max", "–", Some("required unless from = \"hysteresis\"".into()),
            format!("[1, {MAX_KAPPA}]"),
            "κ̄: the plant's gain is κ·P with κ ∈ [1, κ̄] (the DC-gain variation left after compensation)", "1.6165"),
        key((u, None), "from", "–", Some("none (kappa_max given)".into()), "\"hysteresis\"; not with kappa_max".into(),
            "read κ̄ off measured hysteresis loops (docs/method.md §8)", "\"hysteresis\""),
        key((u, None), "loops_csv", "path", Some("required with from".into()),
            "a regular file with columns t_s,u_v,y_um and an optional range column".into(),
            "measured loops, relative to the configuration's folder", "\"loops.csv\""),
        key((u, None), "ranges_v", "V", Some("required with from".into()),
            format!("1 to {MAX_AMPLITUDE_LIST} travels, each {MIN_AMPLITUDE:e} ≤ |r| ≤ {MAX_AMPLITUDE:e}"),
            "travel ranges (peak-to-peak input) over which κ is taken", "[1.0, 5.0, 10.0]"),
        key((u, None), "offset_v", "V", Some(format!("{}", defaults::OFFSET_V)), "finite".into(),
            "input offset of the loops' sines", "0.5"),
        key((u, None), "compensated", "–", Some(format!("{}", defaults::COMPENSATED)), "true or false".into(),
            "κ̄ of what an inverse-model compensator in front leaves (false: of the bare stage)", "false"),
        key((u, None), "model", "–", Some("\"pi\"".into()), "\"pi\" or \"bouc_wen\"".into(),
            "the hysteresis model fitted to the loops (Prandtl–Ishlinskii or Bouc–Wen)", "\"bouc_wen\""),
    ]);
    let r = "requirements";
    v.extend([
        key(
            (r, None),
            "pm_min_deg",
            "deg",
            None,
            "(0, 180), below pm_max_deg".into(),
            "φm: the phase margin must stay at or above it for every κ ∈ [1, κ̄]",
            "60.0",
        ),
        key(
            (r, None),
            "pm_max_deg",
            "deg",
            None,
            "(0, 180), above pm_min_deg".into(),
            "φM: the phase margin must stay at or below it for every κ",
            "71.0",
        ),
    ]);
    let l = "linear";
    v.extend(model_blocks(l));
    let (pi2, pi, notch, lead, lowpass, gain_kind) = (
        Some("pi2"),
        Some("pi"),
        Some("notch"),
        Some("lead"),
        Some("lowpass"),
        Some("gain"),
    );
    v.extend([
        key(
            (l, pi2),
            "fi_hz",
            "Hz",
            None,
            freq(),
            "first integrator corner of (1 + ωi/s)(1 + ωi'/s)",
            "300.0",
        ),
        key(
            (l, pi2),
            "fi2_hz",
            "Hz",
            None,
            freq(),
            "second integrator corner ωi'/2π",
            "40.0",
        ),
        key(
            (l, pi),
            "fi_hz",
            "Hz",
            None,
            freq(),
            "integrator corner of (1 + ωi/s)",
            "50.0",
        ),
        key(
            (l, notch),
            "f_hz",
            "Hz",
            None,
            freq(),
            "centre of (s²/ω² + 2ζn s/ω + 1)/(s²/ω² + 2ζd s/ω + 1)",
            "747.0",
        ),
        key(
            (l, notch),
            "zeta_num",
            "–",
            None,
            damping(false),
            "ζn, the damping of the zeros (the mode it cancels)",
            "0.0089",
        ),
        key(
            (l, notch),
            "zeta_den",
            "–",
            None,
            damping(true),
            "ζd, the damping of the poles that replace it",
            "1.0",
        ),
        key(
            (l, lead),
            "f_zero_hz",
            "Hz",
            None,
            freq(),
            "zero of (s/ωz + 1)/(s/ωp + 1)",
            "100.0",
        ),
        key(
            (l, lead),
            "f_pole_hz",
            "Hz",
            None,
            freq(),
            "pole ωp/2π (above the zero for a lead, below for a lag)",
            "1000.0",
        ),
        key(
            (l, lowpass),
            "f_hz",
            "Hz",
            None,
            freq(),
            "corner of 1/(s/ω + 1), or of 1/(s²/ω² + 2ζ s/ω + 1) with zeta",
            "5000.0",
        ),
        key(
            (l, lowpass),
            "zeta",
            "–",
            Some("none: first order".into()),
            damping(true),
            "damping of a second-order low-pass",
            "0.7",
        ),
        key(
            (l, gain_kind),
            "k",
            "–",
            None,
            format!("{MIN_GAIN:e} ≤ |k| ≤ {MAX_GAIN:e}, either sign"),
            "a constant factor (−1 inverts the sign)",
            "2.0",
        ),
    ]);
    let a = "analysis";
    v.extend([
        key((a, None), "f_min_hz", "Hz", Some(format!("{} Hz, or the lower end the FRF data share", proposition1::DEFAULT_F_MIN_HZ)),
            format!("{}, below f_max_hz", freq()), "lower end of the log frequency grid of every analysis", "0.5"),
        key((a, None), "f_max_hz", "Hz", Some(format!("{:e} Hz, or the upper end the FRF data share", proposition1::DEFAULT_F_MAX_HZ)),
            format!("{}, above f_min_hz", freq()), "upper end of the grid", "2e5"),
        key((a, None), "points", "–", Some(format!("{}", proposition1::DEFAULT_POINTS)), format!("[2, {MAX_GRID_POINTS}]"),
            "frequencies of the grid (log spaced)", "10000"),
        key((a, None), "kappa_points", "–", Some(format!("{}", proposition1::DEFAULT_KAPPA_POINTS)), format!("odd, [3, {MAX_KAPPA_POINTS}]"),
            "κ values over [1, κ̄] of the phase-margin sweep (Simpson's rule for the mean bandwidth)", "101"),
    ]);
    let c = "cglp";
    v.extend([
        key((c, None), "mode", "–", Some("\"fixed\"".into()), "\"fixed\" or \"optimize\"".into(),
            "fixed: the parameters below are given; optimize: tuned (fc(1) maximised under the phase-margin band over κ)", "\"optimize\""),
        key((c, None), "fr_hz", "Hz", Some("required in fixed mode".into()), freq(), "fixed: the FORE's corner fr (eq. 16)", "324.0"),
        key((c, None), "ff_hz", "Hz", Some("required in fixed mode".into()), format!("{}, above α·fr_hz", freq()), "fixed: the lead's pole ff", "4206.0"),
        key((c, None), "gamma", "–", Some("required in fixed mode".into()), "[−1, 1]".into(), "fixed: the reset factor γ", "0.3"),
        key((c, None), "alpha", "–", Some("√(1 + θ∞²), θ∞ = 4(1−γ)/(π(1+γ))".into()), format!("≥ 1, α·fr_hz ≤ {MAX_FREQUENCY_HZ:e} Hz"),
            "fixed: the lead's zero is at α·fr (the correction of the FORE's SIDF gain)", "1.2"),
        key((c, None), "kp", "–", Some("Proposition 1 on the SIDF loop".into()), gain(), "fixed: the loop gain 𝒦P", "0.1645"),
        key((c, None), "shaping_f_zero_hz", "Hz", Some("none (no shaping filter)".into()), format!("{}; with shaping_f_pole_hz", freq()),
            "fixed: zero of the reset-trigger filter C_s = (s/ωz + 1)/(s/ωp + 1); the FORE resets when C_s·e crosses zero", "300.0"),
        key((c, None), "shaping_f_pole_hz", "Hz", Some("none".into()), format!("{}; with shaping_f_zero_hz", freq()), "fixed: pole of C_s", "1500.0"),
        key((c, None), "method", "–", Some("\"exact\"".into()), "\"exact\" or \"paper\"".into(),
            "optimize: exact = Proposition 1 on the SIDF loop with the PM checked over κ; paper = eq. (18)–(19)", "\"paper\""),
        key((c, None), "objective", "–", Some("\"fc_nominal\"".into()), "\"fc_nominal\" or \"fc_mean\" (fc_mean: exact method only)".into(),
            "optimize: maximise fc(1) or the mean of fc over κ", "\"fc_mean\""),
        key((c, None), "gamma_min", "–", Some(format!("{PAPER_GAMMA_MIN}")), "[−1, 1)".into(), "optimize: γ ∈ [gamma_min, 1]", "0.2"),
        key((c, None), "nu", "–", Some(format!("1/13 = {PAPER_NU:.6}")), "(0, 1)".into(), "optimize: fr > nu·ff", "0.1"),
        key((c, None), "ff_max_hz", "Hz", Some(format!("{PAPER_FF_MAX_HZ} Hz")), freq(), "optimize: ff < ff_max_hz", "6000.0"),
        key((c, None), "ff_min_hz", "Hz", Some("ff_max_hz / 100".into()), format!("{}, below ff_max_hz", freq()), "optimize: ff > ff_min_hz", "100.0"),
        key((c, None), "max_h3_to_h1_db", "dB", Some("none (no limit)".into()), "finite".into(),
            "optimize: |𝓛3|/|𝓛1| ≤ this below nonlinearity_below_hz (the third harmonic of the loop)", "-20.0"),
        key((c, None), "nonlinearity_below_hz", "Hz", Some("the candidate's own fc(κ̄)".into()), format!("{}; needs max_h3_to_h1_db", freq()),
            "optimize: where the harmonic limit applies", "300.0"),
        key((c, None), "shaping", "–", Some("none (no trigger filter)".into()), "\"lead\"".into(),
            "optimize: tune a lead C_s in the reset trigger with the CgLp, certified (two resets per period, H_β at every κ)", "\"lead\""),
        key((c, None), "shaping_f_min_hz", "Hz", Some(format!("{} Hz", defaults::SHAPING_F_MIN_HZ)), format!("{}, below shaping_f_max_hz; needs shaping", freq()),
            "optimize: lowest zero of the shaping lead", "200.0"),
        key((c, None), "shaping_f_max_hz", "Hz", Some("ff_max_hz".into()), format!("{}; needs shaping", freq()),
            "optimize: highest zero of the shaping lead", "5000.0"),
        key((c, None), "shaping_ratio_max", "–", Some(format!("{}", defaults::SHAPING_RATIO_MAX)), format!("(1, {MAX_SHAPING_RATIO}]; needs shaping"),
            "optimize: largest pole/zero ratio of the shaping lead", "20.0"),
        key((c, None), "resets_f_min_hz", "Hz", Some("the analysis grid's lower end; not required when df_error_max_pct is given".into()), format!("{}; needs shaping", freq()),
            "optimize: two resets per period are required for sines from here up to fc(1)", "100.0"),
        key((c, None), "df_error_max_pct", "%", Some("none (no bound)".into()), "(0, 100]; exact method, a state-space loop".into(),
            "optimize: the largest describing-function prediction error (|e1| vs |𝒮1|·A, peak vs |𝒮∞|·A, exact periodic orbit) over the analysis grid's lower end … fc(κ̄), at κ = 1 and κ̄", "10.0"),
        key((c, None), "overshoot_max_pct", "%", Some("none (no bound)".into()),
            format!("[0, 100]; exact method, a state-space loop; checked at {OVERSHOOT_KAPPA_POINTS} κ evenly spaced over [1, κ̄], a {STEP_HORIZON_S} s unit step"),
            "optimize: the largest exact (event-located) step overshoot at every κ of that grid", "9.3"),
    ]);
    let prewarp_default = || {
        format!(
            "the controller's most lightly damped pole or zero pair (ζ < {}) below fs/2, else none",
            resetshape::simulation::prewarp::PREWARP_DAMPING
        )
    };
    let s = "simulation";
    v.extend([
        key((s, None), "duration_s", "s", Some(format!("{}", defaults::DURATION_S)), "> 0".into(), "simulated time per case", "0.05"),
        key((s, None), "dt_s", "s", Some(format!("{:e}", defaults::DT_S)),
            format!("> 0, below duration_s; duration_s/dt_s ≤ {MAX_SAMPLES_PER_CASE:e}"),
            "output step (resets are located exactly, not on this grid)", "2e-6"),
        key((s, None), "kappas", "–", Some(format!(
            "[1, {}, κ̄] ((1 + κ̄)/2 in the middle when κ̄ ≤ {})", defaults::MIDDLE_KAPPA, defaults::MIDDLE_KAPPA)),
            format!("1 to {MAX_SIMULATION_LIST} distinct values in (0, {MAX_KAPPA}]; outside [1, κ̄] a warning"),
            "plant-gain factors κ to simulate", "[1.0, 1.5]"),
        key((s, None), "references", "–", Some(format!(
            "a step of {a} and a sine of {a} at {f} Hz", a = defaults::REFERENCE_AMPLITUDE, f = defaults::SINE_F_HZ)),
            format!("at most {MAX_SIMULATION_LIST} tables [[simulation.references]]"), "the references, below", "[{kind = \"step\", amplitude = 2.0}]"),
        key((s, None), "fs_hz", "Hz", Some("none: the exact continuous simulator".into()),
            format!("(0, {MAX_SAMPLING_RATE_HZ:e}]; fs_hz·duration_s ≤ {MAX_CONTROLLER_STEPS:e}; at least 10 samples per period of the highest cross-over"),
            "run the sampled digital controller at this rate", "50000.0"),
        key((s, None), "discretisation", "–", Some("\"tustin\"".into()), "\"tustin\" or \"zoh\"".into(), "discretisation of the sampled controller", "\"zoh\""),
        key((s, None), "prewarp_hz", "Hz", Some(prewarp_default()), format!("{}, or {NO_PREWARP_HZ}", freq()), "Tustin pre-warping frequency; 0: plain Tustin, no pre-warping (as `--prewarp-hz 0`)", "747.0"),
        key((s, None), "computational_delay", "–", Some(format!("{}", defaults::COMPUTATIONAL_DELAY)), "true or false".into(), "one sample of delay in the sampled controller", "true"),
        key((s, None), "saturation_e712", "–", Some(format!("{}", defaults::SATURATION_E712)), "true or false".into(), "clip the actuator command to the E712's −3 … 13.5 V", "true"),
        key((s, None), "member", "–", Some("the member that binds the set's robust linear design".into()), "1 … the number of members; only with `[plant] kind = \"frf_set\"`".into(), "on a set of measured plants, the member whose fitted model is simulated, at the set's gains (`--member` overrides it)", "5"),
    ]);
    let i = "implementation";
    let not_both = "; not also in [simulation]";
    v.extend([
        key((i, None), "fs_hz", "Hz", None,
            format!("(0, {MAX_SAMPLING_RATE_HZ:e}]; at least 10 samples per period of the highest cross-over"),
            "the target's sampling rate: the design, simulate and export are for it", "20000.0"),
        key((i, None), "computational_delay", "–", Some(format!("{}", defaults::COMPUTATIONAL_DELAY)), format!("true or false{not_both}"),
            "one sample of computational delay on the target (the command is written at the next tick)", "true"),
        key((i, None), "discretisation", "–", Some("\"tustin\"".into()), format!("\"tustin\" or \"zoh\"{not_both}"), "discretisation of the target's controller", "\"tustin\""),
        key((i, None), "prewarp_hz", "Hz", Some(prewarp_default()), format!("{}, or {NO_PREWARP_HZ}{not_both}", freq()), "Tustin pre-warping frequency; 0: plain Tustin, no pre-warping (as `--prewarp-hz 0`)", "747.0"),
        key((i, None), "saturation_e712", "–", Some(format!("{}", defaults::SATURATION_E712)), format!("true or false{not_both}"), "clip the command to the E712's −3 … 13.5 V", "true"),
    ]);
    let refs = "simulation.references";
    let amp = || format!("{MIN_AMPLITUDE:e} ≤ |a| ≤ {MAX_AMPLITUDE:e}");
    v.extend([
        key(
            (refs, Some("step")),
            "amplitude",
            "output unit",
            None,
            amp(),
            "step height (µm for the piezo plant)",
            "1.0",
        ),
        key(
            (refs, Some("sine")),
            "amplitude",
            "output unit",
            None,
            amp(),
            "amplitude of A·sin(2πft)",
            "1.0",
        ),
        key(
            (refs, Some("sine")),
            "f_hz",
            "Hz",
            None,
            format!("{}, at most the Nyquist frequency 1/(2·dt_s)", freq()),
            "frequency of the sine",
            "100.0",
        ),
        key(
            (refs, Some("multi_sine")),
            "components",
            "–",
            None,
            format!("1 to {MAX_MULTISINE_COMPONENTS} components"),
            "a sum of sines Σ A·sin(2πft + φ), each a table {amplitude, f_hz, phase_deg}",
            "[{amplitude = 1.0, f_hz = 50.0}]",
        ),
        key(
            (refs, Some("csv")),
            "path",
            "path",
            None,
            "a regular file with columns t_s,r".into(),
            "a tabulated reference, relative to the configuration's folder",
            "\"reference.csv\"",
        ),
    ]);
    let comp = "simulation.references.components";
    v.extend([
        key(
            (comp, None),
            "amplitude",
            "output unit",
            None,
            format!("|a| ≤ {MAX_AMPLITUDE:e}"),
            "A of this sine",
            "0.5",
        ),
        key(
            (comp, None),
            "f_hz",
            "Hz",
            None,
            format!("{}, at most 1/(2·dt_s)", freq()),
            "f of this sine",
            "200.0",
        ),
        key(
            (comp, None),
            "phase_deg",
            "deg",
            Some("0".into()),
            "finite".into(),
            "φ of this sine",
            "90.0",
        ),
    ]);
    v.extend(delay_keys());
    v.extend(reset_keys(&v));
    v
}

/// The `[reset]` lists of blocks: each takes the `[[linear]]` kinds.
const RESET_LISTS: [(&str, &str); 3] = [
    ("reset.pre", "C_pre: a block between the error e and the reset element's input v"),
    ("reset.trigger", "C_s: a block of the reset-trigger filter (R resets when C_s·v crosses zero); rational, no delay"),
    ("reset.parallel", "C_par: a block of the linear path from v added to R's output; rational, no delay, no unstable pole"),
];

/// The keys of `[reset]` (the general reset controller, [`crate::reset_config`]) and of its
/// block lists (those of `[[linear]]`, from `linear`).
fn reset_keys(linear: &[KeyDoc]) -> Vec<KeyDoc> {
    let r = "reset";
    let fr = "required with fore, gfore, sore";
    let ss = "required with state_space";
    let mut v = vec![
        key((r, None), "element", "–", None, "\"fore\", \"gfore\", \"clegg\", \"sore\" or \"state_space\"".into(),
            "the reset element R: a FORE 1/(s/ωr + 1), a GFORE of `order` lags, the Clegg integrator 1/s, a SORE ωr²/(s² + 2ζωr s + ωr²), or any element from its matrices", "\"clegg\""),
        key((r, None), "gamma", "–", Some("required (state_space: or a_rho)".into()), "[−1, 1]".into(),
            "the reset factor: A_ρ = γ I (0: full reset, 1: none)", "0.0"),
        key((r, None), "fr_hz", "Hz", Some(fr.into()), freq(), "the corner ωr/2π of fore, gfore, sore", "324.0"),
        key((r, None), "zeta", "–", Some("required with sore".into()), damping(true), "the SORE's damping ζ", "0.7"),
        key((r, None), "order", "–", Some("1".into()), format!("1 … {MAX_RESET_ORDER}"), "gfore: the number of identical lags, all reset", "2"),
        key((r, None), "a_r", "–", Some(ss.into()), format!("n×n, finite, n ≤ {MAX_RESET_ORDER}"), "state_space: A_R (rows as arrays), s in rad/s", "[[-100.0]]"),
        key((r, None), "b_r", "–", Some(ss.into()), "n×1".into(), "state_space: B_R, `[[b1], [b2]]`", "[[100.0]]"),
        key((r, None), "c_r", "–", Some(ss.into()), "1×n".into(), "state_space: C_R, `[[c1, c2]]`", "[[1.0]]"),
        key((r, None), "d_r", "–", Some("0".into()), "finite".into(), "state_space: D_R", "0.0"),
        key((r, None), "a_rho", "–", Some("γ I".into()), "n×n, every |eigenvalue| ≤ 1; not with gamma".into(),
            "state_space: the reset map x⁺ = A_ρ x (an identity row: that state is not reset, a partial reset)", "[[0.0]]"),
        key((r, None), "kp", "–", Some("Proposition 1 on the SIDF loop".into()), gain(), "the loop gain 𝒦P", "0.17"),
    ];
    for (list, meaning) in RESET_LISTS {
        let name = &list["reset.".len()..];
        v.push(key(
            (r, None),
            name,
            "–",
            Some("none".into()),
            "blocks of the [[linear]] kinds; an empty table is no block".into(),
            meaning,
            "[{ kind = \"gain\", k = 1.0 }]",
        ));
        v.extend(
            linear
                .iter()
                .filter(|k| k.table == "linear")
                .map(|k| KeyDoc {
                    table: list,
                    ..k.clone()
                }),
        );
    }
    v
}

/// The tables of the configuration, in the order of `docs/config.md`, each with how it is
/// written and what it is.
pub fn tables() -> Vec<TableDoc> {
    let t = |table, kind: Option<&'static str>, header: &str, meaning: &str| TableDoc {
        table,
        kind,
        header: header.to_string(),
        meaning: meaning.to_string(),
    };
    let mut v = vec![
        t("plant", Some("piezo"), "[plant] kind = \"piezo\"", "The paper's piezo stage P = Pe·Pm, eq. (1) (required: one `[plant]` of kind piezo, tf, frf, frf_set, mass, zpk or ss)."),
        t("plant", Some("tf"), "[plant] kind = \"tf\"", "A rational transfer function num(s)/den(s) of your own: coefficients highest power of s first, s = jω in rad/s (`resetshape example tf`)."),
        t("plant", Some("frf"), "[plant] kind = \"frf\"", "A measured frequency response (`resetshape example frf`): the frequency-domain results on the data, the time-domain and LMI ones on its fitted model (`fit_order`)."),
        t("plant", Some("frf_set"), "[plant] kind = \"frf_set\"", "A set of measured frequency responses, each one plant instance (one per drive amplitude, say): Proposition 1 over the members, the binding member and the κ interval of their low-frequency gains (JSON `frf_set`); the CgLp over the members, each member's fitted model (coherence-weighted) and its stability verdicts (JSON `frf_set_methods`); the exact tuner scores every member; the other sections are the design on the first member. Each file is read as a `kind = \"frf\"` file (docs/guide.md, \"Measured FRFs\")."),
        t("plant", Some("mass"), "[plant] kind = \"mass\"", "A mass–spring–damper 1/(m s² + c s + k): a motion stage."),
        t("plant", Some("zpk"), "[plant] kind = \"zpk\"", "Zeros, poles (in Hz) and a gain."),
        t("plant", Some("ss"), "[plant] kind = \"ss\"", "A SISO state-space model ẋ = A x + B u, y = C x + D u."),
        t("uncertainty", None, "[uncertainty]", "The gain uncertainty κ ∈ [1, κ̄] (required)."),
        t("requirements", None, "[requirements]", "The phase-margin band every κ must meet (required)."),
        t("linear", Some("piezo"), "[[linear]] kind = \"piezo\"", &format!(
            "The linear controller is a list of `[[linear]]` blocks in loop order (optional; at \
             most {MAX_LINEAR_BLOCKS} blocks, the loop's order with the CgLp at most \
             {MAX_LOOP_ORDER}). A piezo block, as the plant's.")),
        t("linear", Some("tf"), "[[linear]] kind = \"tf\"", "A rational block (as the plant's)."),
        t("linear", Some("frf"), "[[linear]] kind = \"frf\"", "A measured block (as the plant's)."),
        t("linear", Some("mass"), "[[linear]] kind = \"mass\"", "A mass–spring–damper block (as the plant's)."),
        t("linear", Some("zpk"), "[[linear]] kind = \"zpk\"", "A zero–pole–gain block (as the plant's)."),
        t("linear", Some("ss"), "[[linear]] kind = \"ss\"", "A state-space block (as the plant's)."),
        t("linear", Some("pi2"), "[[linear]] kind = \"pi2\"", "Double PI (1 + ωi/s)(1 + ωi'/s)."),
        t("linear", Some("pi"), "[[linear]] kind = \"pi\"", "PI (1 + ωi/s)."),
        t("linear", Some("notch"), "[[linear]] kind = \"notch\"", "Notch: replaces a resonance by a better damped pair."),
        t("linear", Some("lead"), "[[linear]] kind = \"lead\"", "Lead (or lag) (s/ωz + 1)/(s/ωp + 1)."),
        t("linear", Some("lowpass"), "[[linear]] kind = \"lowpass\"", "Low-pass, first or second order."),
        t("linear", Some("gain"), "[[linear]] kind = \"gain\"", "A constant gain."),
        t("analysis", None, "[analysis]", "Numerical settings of every frequency-domain analysis (optional)."),
        t("cglp", None, "[cglp]", "The CgLp reset element (FORE + lead, docs/method.md §5–6), after 𝒦P and before the linear blocks (optional: without it only the linear design is made). Keys marked fixed are for `mode = \"fixed\"`, keys marked optimize for `mode = \"optimize\"`; a key of the other mode is an error."),
        t("reset", None, "[reset]", "The general reset controller (docs/method.md §7; optional, not with `[cglp]`): u = C_linear(𝒦P·(R(v) + C_par(v))), v = C_pre(e), R resetting when C_s·v crosses zero; the `[[linear]]` blocks are C_linear. `[cglp]` is its shorthand for the paper's CgLp (a FORE with the lead first in C_linear). Keys an element does not use are errors (`resetshape example mass-pci | mass-clegg | p621-sore | mass-shaped-ci`)."),
        t("simulation", None, "[simulation]", "`resetshape simulate` (optional; every key has a default)."),
        t("implementation", None, "[implementation]", "The target the design is for (optional): with it `design` also gives KP (Proposition 1) and the margins of the loop the target runs (sampled controller, DAC hold, computational delay), `simulate` and `export` run and write that design, and its keys are the defaults of `[simulation]`'s sampled keys and of `export`'s flags."),
        t("simulation.references", Some("step"), "[[simulation.references]] kind = \"step\"", "A step."),
        t("simulation.references", Some("sine"), "[[simulation.references]] kind = \"sine\"", "A sine."),
        t("simulation.references", Some("multi_sine"), "[[simulation.references]] kind = \"multi_sine\"", "A sum of sines."),
        t("simulation.references", Some("csv"), "[[simulation.references]] kind = \"csv\"", "A tabulated reference (linear interpolation between rows)."),
        t("simulation.references.components", None, "components = [{…}, …] of a multi_sine", "One sine of a multi-sine."),
    ];
    let linear: Vec<TableDoc> = v.iter().filter(|t| t.table == "linear").cloned().collect();
    for (list, meaning) in RESET_LISTS {
        for l in &linear {
            let kind = l.kind.unwrap_or_default();
            v.push(t(
                list,
                l.kind,
                &format!("[[{list}]] kind = \"{kind}\""),
                &format!("{meaning} (a {kind} block, as in `[[linear]]`)."),
            ));
        }
    }
    v
}

/// A table cell: `|` escaped, so that `|k|` stays in its column.
fn cell(text: &str) -> String {
    text.replace('|', "\\|")
}

/// `docs/config.md`: the reference, generated from [`tables`] and [`keys`].
pub fn markdown() -> String {
    let mut o = String::new();
    o.push_str(
        "# Configuration reference\n\n\
         <!-- Generated from crates/resetshape-app/src/config_reference.rs; do not edit.\n     \
         Regenerate: cargo run -p resetshape-app --example config_reference > docs/config.md\n     \
         (or RESETSHAPE_BLESS=1 cargo test --test it config_reference). -->\n\n\
         Every table and key `resetshape` reads from a TOML configuration. Unknown keys are \
         errors, so are `nan` and `inf`. Frequencies are in Hz in every key (`_hz`), phases in \
         degrees (`_deg`); inside a `tf` block the variable is s = jω with ω in rad/s. \
         Relative paths are relative to the configuration's folder. Templates: `resetshape example p621 | p621-tuned | \
         p621-shaped | p621-shaped-df | p621-target | tf | frf | mass-pci | mass-clegg | p621-sore | mass-shaped-ci`.\n",
    );
    let keys = keys();
    for t in tables() {
        o.push_str(&format!("\n## `{}`\n\n{}\n", t.header, t.meaning));
        o.push_str("\n| key | unit | default | bound | meaning |\n|---|---|---|---|---|\n");
        for k in keys
            .iter()
            .filter(|k| k.table == t.table && k.kind == t.kind)
        {
            o.push_str(&format!(
                "| `{}` | {} | {} | {} | {} |\n",
                k.key,
                cell(k.unit),
                cell(k.default.as_deref().unwrap_or("**required**")),
                cell(&k.bound),
                cell(k.meaning)
            ));
        }
    }
    o
}
