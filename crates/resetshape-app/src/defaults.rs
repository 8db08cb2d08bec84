//! The defaults of the configuration's optional keys that the parser fills in itself (the
//! method's own defaults live with the method: [`resetshape::design::proposition1::DEFAULT_POINTS`],
//! [`resetshape::design::objective::PAPER_GAMMA_MIN`], …). The parser and the reference (`docs/config.md`,
//! [`crate::config_reference`]) read them from here.

/// `[simulation] duration_s` (s).
pub const DURATION_S: f64 = 0.03;
/// `[simulation] dt_s` (s): the output step.
pub const DT_S: f64 = 1e-6;
/// The middle κ of the default `[simulation] kappas` when it lies inside `(1, κ̄)`: the
/// paper's time-domain comparison runs κ = 1, 1.3 and κ̄ (Sebghati & HosseinNia, §5).
pub const MIDDLE_KAPPA: f64 = 1.3;
/// The default references: a step and a sine of this amplitude …
pub const REFERENCE_AMPLITUDE: f64 = 1.0;
/// … the sine at this frequency (Hz).
pub const SINE_F_HZ: f64 = 100.0;
/// `[cglp] shaping_f_min_hz` (Hz): the lower end of the shaping lead's zero.
pub const SHAPING_F_MIN_HZ: f64 = 100.0;
/// `[cglp] shaping_ratio_max`: the largest pole/zero ratio of the shaping lead.
pub const SHAPING_RATIO_MAX: f64 = 10.0;
/// `[uncertainty] offset_v` (V).
pub const OFFSET_V: f64 = 0.0;
/// `[uncertainty] compensated`.
pub const COMPENSATED: bool = true;
/// `name` of a `tf` block.
pub const TF_NAME: &str = "tf";
/// `computational_delay` of `[simulation]` and `[implementation]`: none.
pub const COMPUTATIONAL_DELAY: bool = false;
/// `saturation_e712` of `[simulation]` and `[implementation]`: no clamp.
pub const SATURATION_E712: bool = false;

/// The default `[simulation] kappas` for κ̄ = `kappa_max`: 1, [`MIDDLE_KAPPA`] (the
/// midpoint `(1 + κ̄)/2` when κ̄ ≤ 1.3) and κ̄, each once.
pub fn kappas(kappa_max: f64) -> Vec<f64> {
    let middle = if MIDDLE_KAPPA < kappa_max {
        MIDDLE_KAPPA
    } else {
        0.5 * (1.0 + kappa_max)
    };
    let mut k = vec![1.0];
    for x in [middle, kappa_max] {
        if !k.contains(&x) {
            k.push(x);
        }
    }
    k
}
