//! Stability and nonlinearity summary of one designed controller over the κ interval
//! (docs/method.md §1, §5), for the design report.
//!
//! Per κ of the given grid:
//! * base-linear stability: closed-loop poles of the realised loop
//!   ([`crate::closed_loop::reset_loop::ResetLoop::from_chains`] with [`ResetLoop::with_plant_gain`]);
//!   for a plant that cannot be realised (measured FRF) the Nyquist test of
//!   [`super::nyquist_stable`] on `KP·κ·C_bl(jω)·P(jω)` over the frequency grid, assuming
//!   an open-loop stable plant and counting the loop's integrators from the low-frequency
//!   slope of `|L|`;
//! * the frequency-domain H_β test [`super::frequency_domain::theta_n`] (first-order reset
//!   elements; model or FRF alike);
//! * with a shaping filter `C_s` in the reset trigger, both H_β tests run on the loop
//!   augmented with `C_s` ([`super::base_linear::reset_form_triggered`],
//!   [`super::frequency_domain::theta_n_triggered`]);
//! * a loop with a time delay (`delay_s`) has no finite state: its base-linear verdict is
//!   the Nyquist test on the exact `e^{−jωτ}` response, and the LMI says `n/a: delay — see
//!   θ_N` (θ_N takes the delay exactly);
//! * the H_β / reset-surface LMI [`super::h_beta()`] (models only) at three κ values only —
//!   the first, middle and last of the grid (1, mid, κ̄ for the usual grid) — to keep the
//!   design report fast (each LMI is one Clarabel SDP of the closed-loop order).
//!
//! `σ₂` and the reset-timing shift ([`mod@super::nonlinearity`]) are evaluated at κ = 1 on the
//! grid frequencies below the first-harmonic cross-over `fc(1)`.

use num_complex::Complex64;
use serde::Serialize;

use crate::undefined::Undefined;

use crate::closed_loop::block::Chain;
use crate::closed_loop::margins::SampledResponse;
use crate::closed_loop::pseudo_sensitivity::HarmonicSettings;
use crate::closed_loop::reset_loop::ResetLoop;
use crate::error::{invalid, positive, Result};
use crate::lti::frequency::{hz, FrequencyGrid};

use super::base_linear::hurwitz_report;
use super::frequency_domain::theta_n_triggered;
use super::h_beta::{h_beta_triggered, HBetaOptions};
use super::nonlinearity::nonlinearity_with;
use super::nyquist::nyquist_stable;

/// A closed-loop pole (rad/s) and the κ at which it occurs.
/// How a base-linear stability verdict was reached (JSON: `poles`, `nyquist`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum BaseLinearMethod {
    /// Eigenvalues of the realised closed loop.
    Poles,
    /// Nyquist criterion from frequency-response samples (measured plants).
    Nyquist,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PoleAt {
    pub kappa: f64,
    pub re_rad_s: f64,
    pub im_rad_s: f64,
}

/// Verdicts at one κ.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct KappaStability {
    pub kappa: f64,
    pub base_linear_stable: bool,
    /// How the base-linear verdict was reached.
    pub base_linear_method: BaseLinearMethod,
    /// `max Re λ` of the base-linear closed loop (rad/s); `None` with Nyquist.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub spectral_abscissa_rad_s: Option<f64>,
    /// Why the base-linear verdict could not be established (Nyquist grid problems).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub base_linear_note: Option<String>,
    /// `None`: linear controller, no model, κ not among the three LMI points, or the LMI
    /// could not be set up (`h_beta_status` says why).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub h_beta_feasible: Option<bool>,
    /// Clarabel's status or why the LMI was not solved.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub h_beta_status: Option<String>,
    /// `None`: linear controller or reset element of order > 1.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub theta_n_certified: Option<bool>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub theta_n_spread_deg: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub theta_n_margin: Option<f64>,
    /// Why θ_N did not certify (its reason, or the error that stopped the test).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub theta_n_note: Option<String>,
    /// The quantities above that are undefined at this κ, with the reason.
    #[serde(skip_serializing_if = "Undefined::is_empty")]
    pub undefined: Undefined,
}

/// Summary of [`stability_summary`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StabilitySummary {
    /// Base-linear loop stable at every κ.
    pub base_linear_stable: bool,
    /// The base-linear pole with the largest real part over the κ grid (models only); of
    /// poles within [`POLE_TIE_REL`] of each other, the one at the least κ.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub worst_pole: Option<PoleAt>,
    /// H_β LMI feasible at every κ where it was solved (`h_beta_kappas`); `None` for a
    /// linear controller or a loop without a state-space model.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub h_beta_feasible: Option<bool>,
    pub h_beta_kappas: Vec<f64>,
    /// Frequency-domain H_β (θ_N) certificate, base-linear stability included, at every κ;
    /// `None` where it does not apply (linear controller, reset element of order > 1).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub theta_n_certified: Option<bool>,
    /// `fc(1)` (Hz): first cross-over of the first-harmonic loop at κ = 1.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fc1_hz: Option<f64>,
    /// Largest `σ₂` (%) on the grid below `fc(1)`, and where; `None` for a linear loop.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sigma2_max_pct: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sigma2_max_f_hz: Option<f64>,
    /// Largest reset-instant shift (degrees) below `fc(1)`; `None` for a linear loop.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reset_shift_max_deg: Option<f64>,
    pub per_kappa: Vec<KappaStability>,
    /// The quantities above that are undefined for this loop, with the reason.
    #[serde(skip_serializing_if = "Undefined::is_empty")]
    pub undefined: Undefined,
}

/// Number of open-loop integrators from the low-frequency slope of `|L|`:
/// `round(−d ln|L| / d ln ω)`, the slope fitted by least squares to the samples of the
/// lowest half decade (at least two), at least 0. A fit, not a two-point difference:
/// measured data with 1 % noise on samples 1 % apart in frequency would move a two-point
/// slope by ±1.5 and miscount the integrators (and so the Nyquist verdict).
fn integrators_from_slope(omega: &[f64], l: &[Complex64]) -> usize {
    let top = omega[0] * 10f64.sqrt();
    let n = omega.iter().take_while(|&&w| w <= top).count().max(2);
    let (x, y): (Vec<f64>, Vec<f64>) = (0..n).map(|i| (omega[i].ln(), l[i].norm().ln())).unzip();
    let (mx, my) = (
        x.iter().sum::<f64>() / n as f64,
        y.iter().sum::<f64>() / n as f64,
    );
    let sxy: f64 = x.iter().zip(&y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx) * (a - mx)).sum();
    (-sxy / sxx).round().max(0.0) as usize
}

/// Which of the summary's tests to run: the base-linear test, θ_N and `σ₂` always run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StabilityChecks {
    /// The H_β LMI at three κ (an SDP each; `h_beta_feasible` is `None` without it).
    pub lmi: bool,
    /// The reset-instant shift below fc(1) (`reset_shift_max_deg`; a zero-crossing scan
    /// of the rebuilt trigger signal at each frequency).
    pub reset_shift: bool,
}

impl StabilityChecks {
    /// Every test ([`stability_summary`]).
    pub const ALL: Self = Self {
        lmi: true,
        reset_shift: true,
    };
}

/// Stability summary of `controller` with gain `kp` on `plant` (at κ = 1) over `kappas`
/// (module doc). `f_grid` is used for the Nyquist and θ_N tests and for `σ₂`; it must lie
/// inside the frequency range of measured data. Errors: empty or non-positive κ grid,
/// invalid chains (more than one reset element), frequency responses that cannot be
/// evaluated on the grid.
pub fn stability_summary(
    plant: &Chain,
    controller: &Chain,
    kp: f64,
    kappas: &[f64],
    f_grid: &FrequencyGrid,
) -> Result<StabilitySummary> {
    stability_summary_with(plant, controller, kp, kappas, f_grid, StabilityChecks::ALL)
}

/// [`stability_summary`] running the tests `checks` selects; a test left out leaves its
/// quantities `None` with the reason "not evaluated (…)". The tests that run give the
/// numbers [`stability_summary`] gives.
///
/// # Errors
/// As [`stability_summary`].
pub fn stability_summary_with(
    plant: &Chain,
    controller: &Chain,
    kp: f64,
    kappas: &[f64],
    f_grid: &FrequencyGrid,
    checks: StabilityChecks,
) -> Result<StabilitySummary> {
    positive("kp", kp)?;
    if kappas.is_empty() {
        return Err(invalid("kappas", "needs at least one κ"));
    }
    for (i, &k) in kappas.iter().enumerate() {
        positive(&format!("kappas[{i}]"), k)?;
    }
    let w = &f_grid.omega();
    let loop_chain = controller.then(plant);
    loop_chain.check_range(w[0], w[w.len() - 1])?;
    let split = controller.split_at_reset()?;
    // A delayed loop has no finite closed loop: Nyquist and θ_N, no poles, no LMI.
    let delayed = loop_chain.realised_delay_s() > 0.0;
    let model = ResetLoop::from_chains(kp, controller, plant)
        .ok()
        .filter(|_| !delayed);
    // A measured plant's fitted model serves the LMI only: base-linear stability stays
    // the Nyquist test on the data.
    let fitted = loop_chain.fitted_models().next().is_some();
    let poles_model = model.as_ref().filter(|_| !fitted);
    let lmi_idx = {
        let mut v = vec![0, kappas.len() / 2, kappas.len() - 1];
        v.dedup();
        v
    };
    // G(jω) = KP·pre·post·P (reset element removed), at κ = 1; base-linear L(jω).
    let plant_w: Vec<Complex64> = w.iter().map(|&w| plant.response(w)).collect();
    let g1: Option<Vec<Complex64>> = split.as_ref().map(|(pre, _, post)| {
        w.iter()
            .zip(&plant_w)
            .map(|(&w, p)| kp * pre.response(w) * post.response(w) * p)
            .collect()
    });
    let l1: Vec<Complex64> = w
        .iter()
        .zip(&plant_w)
        .map(|(&w, p)| kp * controller.base_linear_response(w) * p)
        .collect();
    // With a shaping filter C_s in the reset-trigger path both certificates run on the
    // loop augmented with C_s (`reset_form_triggered`, `theta_n_triggered`).
    let trigger = controller.reset_trigger();
    let trigger_w: Option<Vec<Complex64>> =
        trigger.map(|cs| w.iter().map(|&w| cs.response(w)).collect());
    let trigger_stable = trigger.is_none_or(|cs| {
        hurwitz_report(&cs.realize().a).is_ok_and(|r| r.stable || cs.realize().order() == 0)
    });
    let mut per_kappa = Vec::with_capacity(kappas.len());
    let mut worst: Option<PoleAt> = None;
    for (i, &kappa) in kappas.iter().enumerate() {
        let base = base_linear_at(poles_model, w, &l1, kappa)?;
        if let Some(p) = base.worst_pole {
            if worst.is_none_or(|q| p.re_rad_s > q.re_rad_s + POLE_TIE_REL * q.re_rad_s.abs()) {
                worst = Some(p);
            }
        }
        let (h_ok, h_status) = if checks.lmi && lmi_idx.contains(&i) {
            h_beta_at(model.as_ref(), kappa)
        } else {
            (None, None)
        };
        let theta = match (&split, &g1) {
            (Some((_, reset, _)), Some(g1)) if reset.order() == 1 && trigger_stable => {
                let g: Vec<Complex64> = g1.iter().map(|x| x * kappa).collect();
                Some(
                    theta_n_triggered(reset, w, &g, trigger_w.as_deref())
                        .map_err(|e| e.to_string()),
                )
            }
            _ => None,
        };
        let theta_note = match &theta {
            Some(Ok(t)) if !t.certified => Some(t.reason.clone()),
            Some(Err(e)) => Some(e.clone()),
            _ => None,
        };
        let theta = theta.map(|t| t.ok());
        per_kappa.push(KappaStability {
            kappa,
            base_linear_stable: base.stable,
            base_linear_method: base.method,
            spectral_abscissa_rad_s: base.abscissa,
            base_linear_note: base.note,
            h_beta_feasible: h_ok,
            h_beta_status: h_status,
            theta_n_certified: theta
                .as_ref()
                .map(|t| t.as_ref().is_some_and(|t| t.certified) && base.stable),
            theta_n_spread_deg: theta
                .as_ref()
                .and_then(|t| t.as_ref().map(|t| t.spread_deg)),
            theta_n_margin: theta.as_ref().and_then(|t| t.as_ref().map(|t| t.margin)),
            theta_n_note: theta_note,
            undefined: Undefined::default(),
        });
    }
    let all = |f: &dyn Fn(&KappaStability) -> Option<bool>| -> Option<bool> {
        let v: Vec<bool> = per_kappa.iter().filter_map(f).collect();
        (!v.is_empty()).then(|| v.iter().all(|&b| b))
    };
    let h_beta_feasible = all(&|k| k.h_beta_feasible);
    let theta_n_certified = if per_kappa.iter().all(|k| k.theta_n_certified.is_some()) {
        all(&|k| k.theta_n_certified)
    } else {
        None
    };
    let h_beta_kappas = if h_beta_feasible.is_some() {
        lmi_idx.iter().map(|&i| kappas[i]).collect()
    } else {
        Vec::new()
    };
    // Bandwidth fc(1) of the first-harmonic loop and σ₂ below it.
    let sampled = SampledResponse::new(&loop_chain, f_grid)?;
    let fc1 = sampled
        .gain_crossovers(&loop_chain, kp)?
        .first()
        .map(|c| hz(c.omega));
    let distortion = match (&split, fc1) {
        (Some(_), Some(fc)) => distortion_below(&loop_chain, kp, w, fc, checks.reset_shift)?,
        _ => Distortion::default(),
    };
    let why = Why {
        linear: split.is_none(),
        model: model.is_some(),
        fitted,
        delayed,
        unstable_trigger: !trigger_stable,
        reset_order: split.as_ref().map_or(0, |(_, r, _)| r.order()),
        lmi_kappas: lmi_idx.iter().map(|&i| kappas[i]).collect(),
        checks,
    };
    for k in &mut per_kappa {
        why.explain_kappa(k);
    }
    let mut summary = StabilitySummary {
        base_linear_stable: per_kappa.iter().all(|k| k.base_linear_stable),
        worst_pole: worst,
        h_beta_feasible,
        h_beta_kappas,
        theta_n_certified,
        fc1_hz: fc1,
        sigma2_max_pct: distortion.sigma2_max_pct,
        sigma2_max_f_hz: distortion.sigma2_max_f_hz,
        reset_shift_max_deg: distortion.reset_shift_max_deg,
        per_kappa,
        undefined: Undefined::default(),
    };
    why.explain_summary(&mut summary);
    Ok(summary)
}

/// What the reasons for undefined quantities depend on.
struct Why {
    linear: bool,
    model: bool,
    /// The plant is measured and has a fitted model (used for the LMI only).
    fitted: bool,
    delayed: bool,
    unstable_trigger: bool,
    reset_order: usize,
    lmi_kappas: Vec<f64>,
    checks: StabilityChecks,
}

/// Why the H_β LMI is not solved for a loop with a time delay.
pub const DELAY_NO_LMI: &str =
    "n/a: delay — see θ_N (the LMI needs a finite state; the loop has a time delay `delay_s`)";

impl Why {
    /// Why a quantity of the realised closed loop is missing: `then` says what replaces it.
    fn no_model(&self, then: &str) -> String {
        if self.delayed {
            format!("no finite state (the loop has a time delay `delay_s`): {then}")
        } else if self.fitted {
            format!("measured FRF (its fitted model serves the LMI only): {then} on the data")
        } else {
            format!("no state-space model (measured FRF): {then}")
        }
    }

    fn reset_reason(&self) -> Option<String> {
        if self.linear {
            Some("linear controller: no reset element".into())
        } else if self.unstable_trigger {
            Some(
                "the reset-trigger filter C_s is not stable: the certificates need a stable C_s"
                    .into(),
            )
        } else {
            None
        }
    }

    fn explain_kappa(&self, k: &mut KappaStability) {
        let u = &mut k.undefined;
        if k.spectral_abscissa_rad_s.is_none() {
            u.note(
                "spectral_abscissa_rad_s",
                self.no_model("base-linear stability by the Nyquist test"),
            );
        }
        if k.h_beta_feasible.is_none() {
            let reason = if let Some(s) = &k.h_beta_status {
                s.clone()
            } else if let Some(r) = self.reset_reason() {
                r
            } else if self.delayed {
                DELAY_NO_LMI.into()
            } else if !self.model {
                "no state-space model (measured FRF): the LMI needs one".into()
            } else {
                let at: Vec<String> = self.lmi_kappas.iter().map(|k| format!("{k:.4}")).collect();
                format!("the LMI is solved at κ = {} only", at.join(", "))
            };
            u.note("h_beta_feasible", reason);
        }
        if k.theta_n_certified.is_none() || k.theta_n_spread_deg.is_none() {
            let reason = if let Some(r) = self.reset_reason() {
                r
            } else if self.reset_order > 1 {
                format!(
                    "the θ_N test covers first-order reset elements; this one has {} states",
                    self.reset_order
                )
            } else {
                k.theta_n_note
                    .clone()
                    .unwrap_or_else(|| "the θ_N test did not run".into())
            };
            for (f, defined) in [
                ("theta_n_certified", k.theta_n_certified.is_some()),
                ("theta_n_spread_deg", k.theta_n_spread_deg.is_some()),
                ("theta_n_margin", k.theta_n_margin.is_some()),
            ] {
                if !defined {
                    u.note(f, reason.clone());
                }
            }
        }
    }

    fn explain_summary(&self, s: &mut StabilitySummary) {
        let first = |f: &str| {
            s.per_kappa
                .iter()
                .find_map(|k| k.undefined.reason(f).map(str::to_string))
        };
        let h = first("h_beta_feasible");
        let t = first("theta_n_certified");
        let u = &mut s.undefined;
        if s.worst_pole.is_none() {
            u.note("worst_pole", self.no_model("no closed-loop poles"));
        }
        if s.h_beta_feasible.is_none() {
            u.note(
                "h_beta_feasible",
                h.unwrap_or_else(|| match self.checks.lmi {
                    true => "not evaluated".into(),
                    false => "not evaluated (the LMI was not asked for)".into(),
                }),
            );
        }
        if s.theta_n_certified.is_none() {
            u.note(
                "theta_n_certified",
                t.unwrap_or_else(|| "not certified at some κ: see per_kappa".into()),
            );
        }
        if s.fc1_hz.is_none() {
            u.note("fc1_hz", "|KP·L| does not cross 1 on the frequency grid");
        }
        let distortion = if self.linear {
            "linear loop: no higher harmonics".to_string()
        } else if s.fc1_hz.is_none() {
            "no fc(1) to look below".to_string()
        } else {
            "no grid frequency below fc(1)".to_string()
        };
        for (f, defined) in [
            ("sigma2_max_pct", s.sigma2_max_pct.is_some()),
            ("sigma2_max_f_hz", s.sigma2_max_f_hz.is_some()),
        ] {
            if !defined {
                u.note(f, distortion.clone());
            }
        }
        if s.reset_shift_max_deg.is_none() {
            let why = if !self.checks.reset_shift && s.sigma2_max_pct.is_some() {
                "not evaluated (the reset shift was not asked for)".to_string()
            } else {
                distortion
            };
            u.note("reset_shift_max_deg", why);
        }
    }
}

/// Relative difference of real parts below which two poles count as equally far right
/// for [`StabilitySummary::worst_pole`]. A pole that κ barely moves (a near pole–zero
/// cancellation, or a double pole whose eigenvalues are accurate only to about
/// `√ε·|λ| ≈ 1.5e-8·|λ|`) has the same real part at every κ up to rounding; without a
/// tie rule the reported κ would be decided by rounding noise.
pub const POLE_TIE_REL: f64 = 1e-6;

/// The base-linear verdict at one κ.
struct BaseLinearAt {
    stable: bool,
    method: BaseLinearMethod,
    abscissa: Option<f64>,
    note: Option<String>,
    worst_pole: Option<PoleAt>,
}

/// Base-linear stability at `kappa`: closed-loop poles of the realised `model`, or the
/// Nyquist test on the sampled base-linear loop `l1` (at κ = 1) when there is no model.
fn base_linear_at(
    model: Option<&ResetLoop>,
    w: &[f64],
    l1: &[Complex64],
    kappa: f64,
) -> Result<BaseLinearAt> {
    Ok(match model {
        Some(m) => {
            let cl = m.with_plant_gain(kappa).closed_loop()?;
            let rep = hurwitz_report(&cl.a)?;
            BaseLinearAt {
                stable: rep.stable,
                method: BaseLinearMethod::Poles,
                abscissa: Some(rep.spectral_abscissa),
                note: None,
                worst_pole: rep.worst_pole.map(|p| PoleAt {
                    kappa,
                    re_rad_s: p.re,
                    im_rad_s: p.im.abs(),
                }),
            }
        }
        None => {
            let l: Vec<Complex64> = l1.iter().map(|x| x * kappa).collect();
            let m = integrators_from_slope(w, &l);
            let (stable, note) = match nyquist_stable(w, &l, 0, m) {
                Ok(r) => (r.stable, None),
                Err(e) => (false, Some(e.to_string())),
            };
            BaseLinearAt {
                stable,
                method: BaseLinearMethod::Nyquist,
                abscissa: None,
                note,
                worst_pole: None,
            }
        }
    })
}

/// The H_β LMI at `kappa`: `(feasible, solver status or why not evaluated)`; `(None,
/// None)` for a linear loop or without a realised model.
fn h_beta_at(model: Option<&ResetLoop>, kappa: f64) -> (Option<bool>, Option<String>) {
    match model {
        Some(m) if m.reset.is_some() => {
            let mk = m.with_plant_gain(kappa);
            match h_beta_triggered(
                &mk.pre,
                mk.reset.as_ref().expect("checked"),
                mk.trigger.as_ref(),
                &mk.post,
                &mk.plant,
                &HBetaOptions::default(),
            ) {
                Ok(r) => (Some(r.feasible), Some(r.solver_status)),
                Err(e) => (None, Some(format!("not evaluated: {e}"))),
            }
        }
        _ => (None, None),
    }
}

/// σ₂ and the reset-instant shift of the HOSIDF closed loop below `fc_hz`.
#[derive(Default)]
struct Distortion {
    sigma2_max_pct: Option<f64>,
    sigma2_max_f_hz: Option<f64>,
    reset_shift_max_deg: Option<f64>,
}

fn distortion_below(
    loop_chain: &Chain,
    kp: f64,
    w: &[f64],
    fc_hz: f64,
    reset_shift: bool,
) -> Result<Distortion> {
    let below: Vec<f64> = w.iter().copied().filter(|&w| hz(w) < fc_hz).collect();
    if below.is_empty() {
        return Ok(Distortion::default());
    }
    let pts = nonlinearity_with(
        loop_chain,
        kp,
        &FrequencyGrid::from_rad_s(below)?,
        &HarmonicSettings::default(),
        reset_shift,
    )?;
    let best = pts
        .iter()
        .max_by(|a, b| a.sigma2_pct.total_cmp(&b.sigma2_pct))
        .expect("non-empty");
    Ok(Distortion {
        sigma2_max_pct: Some(best.sigma2_pct),
        sigma2_max_f_hz: Some(best.f_hz),
        reset_shift_max_deg: pts
            .iter()
            .filter_map(|p| p.reset_shift_deg)
            .fold(None, |m: Option<f64>, x| Some(m.map_or(x, |m| m.max(x)))),
    })
}
