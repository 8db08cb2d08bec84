//! Controller export (`resetshape export`): the designed controller `e → u` as the
//! sampled simulator runs it ([`crate::simulation::discrete::DiscreteController`]),
//! rendered as C99 ([`c`]), as CMSIS-DSP biquad coefficient arrays of its linear blocks
//! ([`cmsis`]), as Rust source for the `no_std` runtime crate `resetshape-runtime`
//! ([`rust`]) and as JSON ([`json`]), with golden test vectors ([`vectors`]); and what
//! sampling does to the design ([`sampled_loop`]: phase lost at the cross-overs, phase
//! margins of the sampled loop over κ, the lowest sampling rate that keeps the robustness
//! band).
//!
//! The renderings are of one discrete controller: the same linear blocks (pre,
//! optional trigger filter, post) as a gain and second-order sections in transposed direct
//! form II, the same reset element `x_k = Φ x_{k−1} + Γ₀ in_{k−1} + Γ₁ in_k`,
//! `out_k = C x_k + D in_k` with the same reset rule and reset map `A_ρ`, the same
//! saturation and computational delay, the same fault handling and preset, evaluated in
//! the same order of operations as the simulator, so a compiled export reproduces
//! `simulate --fs-hz` sample for sample.
//!
//! Generated text is ASCII ([`ascii`]): Greek letters are spelled out.

pub mod c;
pub mod cmsis;
pub mod json;
pub mod rust;
pub mod sampled_loop;
pub mod vectors;

use crate::error::{invalid, Result};
use crate::simulation::discrete::{DiscreteController, Discretisation, FaultOutput};
use crate::simulation::sections::{Biquad, Sections};

/// Arithmetic of the generated code.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Precision {
    /// `double` / `f64` (the simulator's arithmetic: reproduces it to rounding).
    F64,
    /// `float` / `f32` (coefficients rounded to single precision).
    F32,
}

impl Precision {
    pub fn name(&self) -> &'static str {
        match self {
            Precision::F64 => "f64",
            Precision::F32 => "f32",
        }
    }
}

/// The prefix `export` uses by default. Its files keep the names `controller.h`,
/// `controller.c`, … ([`Prefix::file_stem`]).
pub const DEFAULT_PREFIX: &str = "resetshape";

/// The C keywords of C89 to C23 (a prefix may not be one).
const C_KEYWORDS: [&str; 55] = [
    "auto",
    "break",
    "case",
    "char",
    "const",
    "continue",
    "default",
    "do",
    "double",
    "else",
    "enum",
    "extern",
    "float",
    "for",
    "goto",
    "if",
    "inline",
    "int",
    "long",
    "register",
    "restrict",
    "return",
    "short",
    "signed",
    "sizeof",
    "static",
    "struct",
    "switch",
    "typedef",
    "union",
    "unsigned",
    "void",
    "volatile",
    "while",
    "_Alignas",
    "_Alignof",
    "_Atomic",
    "_Bool",
    "_Complex",
    "_Generic",
    "_Imaginary",
    "_Noreturn",
    "_Static_assert",
    "_Thread_local",
    "alignas",
    "alignof",
    "bool",
    "constexpr",
    "false",
    "nullptr",
    "static_assert",
    "thread_local",
    "true",
    "typeof",
    "typeof_unqual",
];

/// The longest prefix (C99 guarantees 31 significant characters of an external name).
pub const MAX_PREFIX_CHARS: usize = 31;

/// The identifier prefix of the generated code: a C identifier `[A-Za-z][A-Za-z0-9_]*` of
/// at most [`MAX_PREFIX_CHARS`] characters, not a C keyword, without `__` and not ending
/// in `_` (names with a leading underscore or a double underscore are reserved to the
/// implementation in C or C++; `ab_` would give `ab__state`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Prefix(String);

impl Prefix {
    /// Checks `prefix`; `field` names the option in errors.
    ///
    /// # Errors
    /// A prefix breaking one of the rules above, with the rule.
    ///
    /// # Example
    /// ```
    /// use resetshape::export::Prefix;
    /// assert_eq!(Prefix::new("stage", "--prefix").unwrap().file_stem(), "stage");
    /// assert_eq!(Prefix::new("resetshape", "--prefix").unwrap().file_stem(), "controller");
    /// assert!(Prefix::new("_", "--prefix").is_err());
    /// ```
    pub fn new(prefix: &str, field: &str) -> Result<Self> {
        let bad = |why: &str| Err(invalid(field, format!("`{}` {why}", ascii(prefix))));
        if !prefix.starts_with(|c: char| c.is_ascii_alphabetic()) {
            return bad("is not a C identifier prefix: it must start with an ASCII letter");
        }
        if !prefix
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_')
        {
            return bad("is not a C identifier: only ASCII letters, digits and `_`");
        }
        if prefix.len() > MAX_PREFIX_CHARS {
            return bad(&format!(
                "is too long: at most {MAX_PREFIX_CHARS} characters, got {}",
                prefix.len()
            ));
        }
        if C_KEYWORDS.contains(&prefix) {
            return bad("is a C keyword");
        }
        if prefix.contains("__") || prefix.ends_with('_') {
            return bad(
                "would give reserved names: no `__`, and no `_` at the end (the names add `_state`, `_step`)",
            );
        }
        Ok(Self(prefix.to_string()))
    }

    pub fn as_str(&self) -> &str {
        &self.0
    }

    /// The stem of the generated files' names: the prefix (`stage.h`, `stage.c`,
    /// `stage.rs`, `stage.json`, `stage_vectors.csv`, `stage_test.c`, `stage_cmsis.h`), or
    /// `controller` for [`DEFAULT_PREFIX`] (the names of earlier versions).
    pub fn file_stem(&self) -> &str {
        if self.0 == DEFAULT_PREFIX {
            "controller"
        } else {
            &self.0
        }
    }
}

impl Default for Prefix {
    fn default() -> Self {
        Self(DEFAULT_PREFIX.to_string())
    }
}

impl std::fmt::Display for Prefix {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

/// What the design was made for, for the comment block of the generated code.
#[derive(Debug, Clone)]
pub struct DesignContext {
    /// The plant model's blocks (names, in series).
    pub plant: String,
    /// κ̄: the design holds for plant gains κ ∈ [1, κ̄].
    pub kappa_max: f64,
    /// The phase-margin band of the requirements (deg).
    pub pm_band_deg: (f64, f64),
    /// The sampled-loop check at the export's rate.
    pub sampled: sampled_loop::SampledLoop,
}

/// What the generated files say about where they come from.
#[derive(Debug, Clone)]
pub struct Meta {
    /// Which designed loop (`cglp`, `robust_linear`, `cglp_tuned`).
    pub design: String,
    /// A one-line description of the design (parameters), for the comment block.
    pub description: String,
    /// Identifier prefix of the C functions and types (and the files' stem).
    pub prefix: Prefix,
    pub precision: Precision,
    pub tool_version: String,
    /// Plant, κ range and sampled margins; `None`: not stated in the files.
    pub context: Option<DesignContext>,
}

impl Meta {
    /// `<tool> <version>, design <hash>`: the string of the `<prefix>_VERSION` macro and
    /// the Rust `VERSION` constant.
    pub fn version(&self, ctrl: &DiscreteController) -> String {
        format!(
            "resetshape {}, design {:016x}",
            self.tool_version,
            design_hash(ctrl, self.precision)
        )
    }
}

/// `text` in ASCII: the Greek letters and symbols of the tool's descriptions spelled out
/// (`γ` → `gamma`), any other non-ASCII character as `?`.
pub fn ascii(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for ch in text.chars() {
        if ch.is_ascii() {
            out.push(ch);
            continue;
        }
        out.push_str(match ch {
            'α' => "alpha",
            'β' => "beta",
            'γ' => "gamma",
            'δ' => "delta",
            'ε' => "eps",
            'ζ' => "zeta",
            'κ' => "kappa",
            'λ' => "lambda",
            'µ' | 'μ' => "u",
            'π' => "pi",
            'ρ' => "rho",
            'σ' => "sigma",
            'τ' => "tau",
            'φ' => "phi",
            'ω' => "omega",
            'Γ' => "Gamma",
            'Φ' => "Phi",
            'Ω' => "Omega",
            '₀' => "0",
            '₁' => "1",
            '²' => "^2",
            '³' => "^3",
            '⁻' => "^-",
            '¹' => "1",
            '°' => " deg",
            '·' | '×' => "*",
            '−' | '–' | '—' => "-",
            '→' => "->",
            '≤' => "<=",
            '≥' => ">=",
            '±' => "+/-",
            '…' => "...",
            '‘' | '’' => "'",
            '“' | '”' => "\"",
            '̄' => "_max",
            _ => "?",
        });
    }
    out
}

/// FNV-1a (64 bit) of the controller's coefficients as the generated code holds them (in
/// `precision`) and of its options: the same design gives the same hash in every file.
pub fn design_hash(ctrl: &DiscreteController, precision: Precision) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |x: f64| {
        let x = match precision {
            Precision::F64 => x,
            Precision::F32 => f64::from(x as f32),
        };
        for b in x.to_bits().to_le_bytes() {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    };
    for b in linear_blocks(ctrl) {
        eat(b.sections.sections().len() as f64);
        eat(b.sections.gain());
        for q in b.sections.sections() {
            section_coefficients(q, precision)
                .into_iter()
                .for_each(&mut eat);
        }
    }
    let r = &ctrl.reset;
    eat(r.order() as f64);
    for x in [r.phi_row_major(), r.gamma0(), r.gamma1(), r.c()].concat() {
        eat(x);
    }
    eat(r.d());
    if let Some(ar) = &ctrl.a_rho {
        ar.iter().copied().for_each(&mut eat);
    }
    let o = &ctrl.options;
    eat(o.fs_hz);
    eat(o.reset_band);
    eat(f64::from(u8::from(o.computational_delay)));
    if let Some(sat) = o.saturation {
        eat(sat.u_min);
        eat(sat.u_max);
    }
    if let FaultOutput::Safe(u) = ctrl.fault_output() {
        eat(u);
    }
    h
}

/// The "Timing" sentence of the comment blocks: when to sample and write.
pub(crate) fn timing_text(ctrl: &DiscreteController, prefix: &str) -> String {
    if ctrl.options.computational_delay {
        format!(
            "at each tick sample y, call {prefix}_step(r - y) and write the command it returns at \
             once: it is the command computed at the previous tick (the design includes this \
             one-sample computational delay)"
        )
    } else {
        format!(
            "at each tick sample y, call {prefix}_step(r - y) and write the command it returns \
             at once, well within the sample period (the design assumes no computational delay; \
             if the command is written only at the next tick, export with \
             computational_delay = true)"
        )
    }
}

/// The comment lines (without comment markers) that describe the design: version, units,
/// rate, timing, plant and κ range, sampled margins, faults, preset, floating point.
pub(crate) fn description_lines(ctrl: &DiscreteController, meta: &Meta) -> Vec<String> {
    let o = &ctrl.options;
    let p = meta.prefix.as_str();
    let mut v = vec![
        format!(
            "Generated by resetshape {} (`resetshape export`); do not edit.",
            meta.tool_version
        ),
        format!("Version: {}.", meta.version(ctrl)),
        format!("Design: {} -- {}", meta.design, ascii(&meta.description)),
        "Units: the error e = r - y in the unit of the plant model's output y; the command u in the \
         unit of its input (the saturation limits below are in that unit)."
            .to_string(),
        format!(
            "Sampling rate: {} Hz (period {:e} s); discretisation: {}.",
            o.fs_hz,
            1.0 / o.fs_hz,
            discretisation_text(o.discretisation)
        ),
        format!(
            "Arithmetic: {}. Output saturation: {}. Computational delay: {}.",
            match meta.precision {
                Precision::F64 => "double (f64)",
                Precision::F32 => "float (f32)",
            },
            match o.saturation {
                Some(sat) => format!("[{}, {}]", sat.u_min, sat.u_max),
                None => "none".into(),
            },
            if o.computational_delay {
                "one sample"
            } else {
                "none"
            }
        ),
        format!("Timing: {}.", timing_text(ctrl, p)),
    ];
    match &meta.context {
        Some(cx) => {
            let s = &cx.sampled;
            v.push(format!(
                "Designed for the plant {} with its gain kappa in [1, {}] (phase-margin band {}-{} deg).",
                ascii(&cx.plant),
                cx.kappa_max,
                cx.pm_band_deg.0,
                cx.pm_band_deg.1
            ));
            v.push(format!(
                "Sampled loop at this rate: cross-over {:.1} Hz / {:.1} Hz and phase margin {:.2} / {:.2} deg \
                 at kappa = 1 / kappa_max; phase margin {:.2}-{:.2} deg over kappa ({}).",
                s.fc_hz.nominal,
                s.fc_hz.worst,
                s.pm_deg.nominal,
                s.pm_deg.worst,
                s.pm_deg_min_over_kappa,
                s.pm_deg_max_over_kappa,
                if s.robust {
                    "inside the band"
                } else {
                    "LEAVES the band: see sampled_loop.json"
                }
            ));
        }
        None => v.push("Plant, kappa range and sampled margins: not stated.".into()),
    }
    v.push(format!(
        "Faults: a non-finite e (or a non-finite command from an overflow) sets the fault flag; from \
         then on {p}_step returns {} and leaves the states alone, until {p}_reset or {p}_preset.",
        match ctrl.fault_output() {
            FaultOutput::Hold => "the last command it returned (0 before any)".to_string(),
            FaultOutput::Safe(u) => format!("the safe command {u}"),
        }
    ));
    if let Some(text) = anti_windup_text(ctrl) {
        v.push(text);
    }
    v.push(format!(
        "Bumpless start: {p}_preset(u0) sets the states of a constant command u0 at zero error{}.",
        if ctrl.unit_preset().is_some() {
            " (the integrator closest to the output carries u0)"
        } else {
            " -- this controller has no integrator, so only u0 = 0 is accepted"
        }
    ));
    v.push(
        "Floating point: bit-identity with `resetshape simulate --fs-hz` needs IEEE arithmetic \
         without fused multiply-add: on gcc compile with -ffp-contract=off (gcc ignores \
         #pragma STDC FP_CONTRACT, and in its GNU modes, -std=gnu99 and the default, it fuses \
         a*b+c on targets with FMA such as -march=haswell), and never with -ffast-math (it \
         also removes the fault check)."
            .to_string(),
    );
    v
}

/// The anti-windup sentence of the comment blocks (`None` without a saturation): the rule
/// of [`crate::simulation::discrete`] ("Anti-windup").
pub(crate) fn anti_windup_text(ctrl: &DiscreteController) -> Option<String> {
    ctrl.options.saturation?;
    let aw = &ctrl.anti_windup;
    let count =
        aw.pre.iter().chain(&aw.post).filter(|&&s| s != 0).count() + usize::from(aw.reset != 0);
    Some(format!(
        "Anti-windup: the state records whether the last command was clipped (saturated = +1 at \
         the upper limit, -1 at the lower, 0 inside). While it was, the {count} integrating \
         state(s) (the poles at z = 1{}) skip their update at the samples where their increment \
         would deepen the clip (conditional integration), no reset is applied, and otherwise a \
         reset that would take the command beyond a limit goes no further than that limit \
         (x <- x + lambda (A_rho x - x), lambda = clamp((limit - u0)/(u1 - u0), 0, 1)). Stable states, the reset element's included, run as \
         without a saturation.",
        if aw.reset != 0 {
            ", the reset element's integrator included"
        } else {
            ""
        }
    ))
}

/// The file names of an export with `prefix` ([`Prefix::file_stem`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FileNames {
    pub header: String,
    pub source: String,
    pub test_program: String,
    pub vectors: String,
    pub cmsis_header: String,
    pub cmsis_source: String,
    pub rust: String,
    pub json: String,
}

impl FileNames {
    pub fn of(prefix: &Prefix) -> Self {
        let s = prefix.file_stem();
        Self {
            header: format!("{s}.h"),
            source: format!("{s}.c"),
            test_program: format!("{s}_test.c"),
            vectors: format!("{s}_vectors.csv"),
            cmsis_header: format!("{s}_cmsis.h"),
            cmsis_source: format!("{s}_cmsis.c"),
            rust: format!("{s}.rs"),
            json: format!("{s}.json"),
        }
    }
}

/// The discretisation as text (`tustin`, `tustin prewarped at 700 Hz`, `zoh`).
pub fn discretisation_text(d: Discretisation) -> String {
    match d {
        Discretisation::Zoh => "zoh (zero-order hold on each block input)".into(),
        Discretisation::Tustin { prewarp_hz: None } => "tustin (bilinear)".into(),
        d if d.is_plain_tustin() => {
            "tustin (bilinear), plain: no prewarping (prewarp_hz = 0)".into()
        }
        Discretisation::Tustin {
            prewarp_hz: Some(f),
        } => format!("tustin (bilinear) prewarped at {f} Hz"),
    }
}

/// A rational linear block of the controller (gain and second-order sections) with its
/// role, in evaluation order.
pub(crate) struct NamedSections<'a> {
    pub name: &'static str,
    pub role: &'static str,
    pub sections: &'a Sections,
}

/// The role of the reset element's block.
pub(crate) const RESET_ROLE: &str =
    "the reset element's base-linear system (A_R, B_R, C_R, D_R): v -> w; \
                                     its state is reset by a_rho";

/// The linear blocks of `ctrl` in evaluation order: pre, trigger (if any), post.
pub(crate) fn linear_blocks(ctrl: &DiscreteController) -> Vec<NamedSections<'_>> {
    let mut v = vec![NamedSections {
        name: "pre",
        role: "KP and the controller blocks before the reset element: e -> v",
        sections: &ctrl.pre,
    }];
    if let Some(t) = &ctrl.trigger {
        v.push(NamedSections {
            name: "trigger",
            role: "the shaping filter C_s of the reset trigger: v -> s",
            sections: t,
        });
    }
    v.push(NamedSections {
        name: "post",
        role: "the controller blocks after the reset element: w -> u",
        sections: &ctrl.post,
    });
    v
}

/// The reset element's order (the state capacity the runtime needs).
pub fn max_order(ctrl: &DiscreteController) -> usize {
    ctrl.reset.order()
}

/// The largest number of sections of a linear block (the runtime's section capacity).
pub fn max_sections(ctrl: &DiscreteController) -> usize {
    linear_blocks(ctrl)
        .iter()
        .map(|b| b.sections.sections().len())
        .max()
        .unwrap_or(0)
}

/// The coefficients `[b0, b1, b2, a1, a2]` of a section as the generated code holds them.
///
/// In `f64`, the simulator's. In `f32`, each rounded to single precision, except in a
/// section with a real pole at `z = 1` (an integrator beside another real pole `p`:
/// `a1 = −(1 + p)`, `a2 = p`): there `a2` is rounded to a multiple of 2⁻²³ and
/// `a1 = −(1 + a2)`, both exact in single precision, so that the integrator stays at
/// `z = 1` (independent rounding would move it by about 6e-8/|1 − p| per sample, which a
/// wound-up integrator turns into a drift of the command).
pub(crate) fn section_coefficients(q: &Biquad, precision: Precision) -> [f64; 5] {
    let plain = [q.b0, q.b1, q.b2, q.a1, q.a2];
    if precision == Precision::F64 || q.a2 == 0.0 {
        return plain;
    }
    let disc = q.a1 * q.a1 - 4.0 * q.a2;
    if disc < 0.0 {
        return plain;
    }
    let r = (-q.a1 + disc.sqrt()) / 2.0;
    if (r - 1.0).abs() > 1e-12 {
        return plain;
    }
    let step = 2f64.powi(-23);
    let a2 = (q.a2 / step).round() * step;
    [q.b0, q.b1, q.b2, -(1.0 + a2), a2]
}

/// A coefficient as a literal that parses back to the same value: the shortest
/// round-trip decimal of the `f64`, or of the `f32` it rounds to.
pub(crate) fn literal(x: f64, precision: Precision) -> String {
    match precision {
        Precision::F64 => format!("{x:e}"),
        Precision::F32 => format!("{:e}", x as f32),
    }
}
