//! Controller export (`resetshape export`): the designed controller `e → u` as the
//! sampled simulator runs it ([`crate::simulation::discrete::DiscreteController`]),
//! rendered as C99 ([`c`]), as Rust source for the `no_std` runtime crate
//! `resetshape-runtime` ([`rust`]) and as JSON ([`json`]); and what sampling does to the
//! design ([`sampled_loop`]: phase lost at the cross-overs, phase margins of the sampled
//! loop over κ, the lowest sampling rate that keeps the robustness band).
//!
//! The three renderings are of one discrete controller: the same linear blocks (pre,
//! optional trigger filter, post) as a gain and second-order sections in transposed direct
//! form II, the same reset element `x_k = Φ x_{k−1} + Γ₀ in_{k−1} + Γ₁ in_k`,
//! `out_k = C x_k + D in_k` with the same reset rule and reset map `A_ρ`, the same
//! saturation and computational delay, evaluated in the same order of operations as the
//! simulator, so a compiled export reproduces `simulate --fs-hz` sample for sample.

pub mod c;
pub mod json;
pub mod rust;
pub mod sampled_loop;

use crate::error::{invalid, Result};
use crate::simulation::discrete::{DiscreteController, Discretisation};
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

/// What the generated files say about where they come from.
#[derive(Debug, Clone, PartialEq)]
pub struct Meta {
    /// Which designed loop (`cglp`, `robust_linear`, `cglp_tuned`).
    pub design: String,
    /// A one-line description of the design (parameters), for the comment block.
    pub description: String,
    /// Identifier prefix of the C functions and types.
    pub prefix: String,
    pub precision: Precision,
    pub tool_version: String,
}

impl Meta {
    /// Checks that `prefix` is a C identifier (`field` names the option in errors).
    ///
    /// # Errors
    /// An empty prefix, or one with characters other than ASCII letters, digits and `_`,
    /// or starting with a digit.
    pub fn validate_prefix(prefix: &str, field: &str) -> Result<()> {
        let ok = !prefix.is_empty()
            && prefix
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_')
            && !prefix.starts_with(|c: char| c.is_ascii_digit());
        if ok {
            Ok(())
        } else {
            Err(invalid(
                field,
                format!("`{prefix}` is not a C identifier (letters, digits, `_`, not starting with a digit)"),
            ))
        }
    }
}

/// The discretisation as text (`tustin`, `tustin prewarped at 700 Hz`, `zoh`).
pub fn discretisation_text(d: Discretisation) -> String {
    match d {
        Discretisation::Zoh => "zoh (zero-order hold on each block input)".into(),
        Discretisation::Tustin { prewarp_hz: None } => "tustin (bilinear)".into(),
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
