//! Proposition 1 over a set of measured plants (issue 30 item 2): the loop shapes
//! `L̂_m = C·P_m` of every member (one FRF per drive amplitude, say) instead of κ-scaled
//! copies of one shape. Beyond the paper.
//!
//! Each member alone gives, by Proposition 1 (docs/method.md §2), its phase band
//! `[ω_b,m, ω_B,m]` and its `KP*_m = 1/(κ̄ |L̂_m(jω_B,m)|)` (eq. 8): the largest gain for
//! which that member's cross-over at `κ̄` stays at or below its band's upper edge. Over
//! the set the gain is
//!
//! `KP = min_m KP*_m`,
//!
//! the largest gain that keeps every member's cross-over below its upper edge; the member
//! attaining the minimum **binds**. With `κ̄ > 1` every member is scaled by `κ ∈ [1, κ̄]`
//! in addition (a set with `κ̄ = 1` carries the variation alone). Robustness is then
//! decided, as for one shape, by the κ sweep of every member at that `KP`: the band must
//! hold for every member × κ.
//!
//! The κ interval the set implies is the ratio of its members' low-frequency gains,
//! `[1, max_m |L̂_m| / min_m |L̂_m|]` at the lowest frequency of the grid (the controller
//! is common, so it is the ratio of the plants): how much of the paper's gain-only model
//! the set confirms.

use serde::Serialize;

use crate::closed_loop::block::Chain;
use crate::closed_loop::margins::SampledResponse;
use crate::design::proposition1::{band, sweep_kappa, Analysis, KappaSweep, Requirements};
use crate::error::{Error, Result};
use crate::lti::frequency::hz;

/// One member of the set at the set's gain.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MemberDesign {
    pub name: String,
    /// The member's own phase band (Hz).
    pub f_b_hz: f64,
    #[serde(rename = "f_B_hz")]
    pub f_upper_hz: f64,
    /// The member's own eq. (8) gain.
    pub kp_star: f64,
    /// `|L̂_m|` at the grid's lowest frequency over the smallest member's.
    pub low_frequency_gain_ratio: f64,
    /// Cross-overs and margins of `KP·κ·L̂_m` over κ at the set's `KP`.
    pub sweep: KappaSweep,
}

/// Proposition 1 over the set.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SetDesign {
    /// `min_m KP*_m` ([`proposition1_over_set`]) or the given gain ([`set_at_gain`]).
    pub kp: f64,
    /// Index (0-based) and name of the member whose `KP*` is the minimum.
    pub binding_member: usize,
    pub binding_name: String,
    /// Every member × κ within the phase-margin band.
    pub robust: bool,
    /// `[1, max/min]` of the members' low-frequency gains.
    pub kappa_interval_low_frequency: [f64; 2],
    pub members: Vec<MemberDesign>,
}

/// Proposition 1 over `members` (`(name, L̂_m)`) on `analysis.grid` (module doc).
///
/// # Errors
/// No member, or Assumption 1 failing for a member (named), or a member without a
/// cross-over at the set's gain.
pub fn proposition1_over_set(
    members: &[(String, Chain)],
    req: &Requirements,
    analysis: &Analysis,
) -> Result<SetDesign> {
    over_set(members, None, req, analysis)
}

/// The set at a given gain `kp` (a configured `KP`) instead of `min_m KP*_m`: every
/// member × κ swept at `kp`; the binding member is still the one of least `KP*_m` (the
/// first whose cross-over reaches its band's upper edge as the gain grows).
///
/// # Errors
/// As [`proposition1_over_set`].
pub fn set_at_gain(
    members: &[(String, Chain)],
    kp: f64,
    req: &Requirements,
    analysis: &Analysis,
) -> Result<SetDesign> {
    over_set(members, Some(kp), req, analysis)
}

fn over_set(
    members: &[(String, Chain)],
    given_kp: Option<f64>,
    req: &Requirements,
    analysis: &Analysis,
) -> Result<SetDesign> {
    if members.is_empty() {
        return Err(Error::Design(
            "a set of plants needs at least one member".into(),
        ));
    }
    let named = |name: &str, e: Error| match e {
        Error::Design(m) => Error::Design(format!("member {name}: {m}")),
        other => other,
    };
    let mut sampled = Vec::with_capacity(members.len());
    let grid = analysis.grid().omega();
    for (name, shape) in members {
        shape
            .check_range(grid[0], grid[grid.len() - 1])
            .map_err(|e| named(name, e))?;
        let resp = SampledResponse::new(shape, analysis.grid()).map_err(|e| named(name, e))?;
        let b = band(shape, &resp, req).map_err(|e| named(name, e))?;
        sampled.push((resp, b));
    }
    let (binding, kp_least) = sampled
        .iter()
        .enumerate()
        .map(|(i, (_, b))| (i, b.kp))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .expect("members is non-empty");
    let kp = given_kp.unwrap_or(kp_least);
    let w_lo = grid[0];
    let gains: Vec<f64> = members
        .iter()
        .map(|(_, s)| s.response(w_lo).norm())
        .collect();
    let g_min = gains.iter().cloned().fold(f64::INFINITY, f64::min);
    let mut out = Vec::with_capacity(members.len());
    for (((name, shape), (resp, b)), g) in members.iter().zip(&sampled).zip(&gains) {
        let sweep = sweep_kappa(shape, resp, kp, req, analysis).map_err(|e| named(name, e))?;
        out.push(MemberDesign {
            name: name.clone(),
            f_b_hz: hz(b.omega_b),
            f_upper_hz: hz(b.omega_upper),
            kp_star: b.kp,
            low_frequency_gain_ratio: g / g_min,
            sweep,
        });
    }
    let g_ratio = gains.iter().cloned().fold(0.0, f64::max) / g_min;
    Ok(SetDesign {
        kp,
        binding_member: binding,
        binding_name: members[binding].0.clone(),
        robust: out.iter().all(|m| m.sweep.robust),
        kappa_interval_low_frequency: [1.0, g_ratio],
        members: out,
    })
}
