//! What the designer's page shows as text: the key numbers of a design, in the digits
//! `resetshape design` prints them ([`crate::text::design_text`]).

use serde::Serialize;

use crate::design::DesignReport;
use crate::text::pm_range;
use crate::time_response::Comparison;
use resetshape::design::proposition1::KappaSweep;
use resetshape::stability::summary::StabilitySummary;

/// One number of the key-number table: `id` is `<loop>.<quantity>` (`cglp.fc1_hz`), the
/// page's element id and the reference design's key.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct KeyNumber {
    pub id: String,
    pub label: String,
    pub value: String,
}

fn yes_no(b: bool) -> String {
    if b { "yes" } else { "NO" }.into()
}

fn sweep_numbers(o: &mut Vec<KeyNumber>, name: &str, title: &str, s: &KappaSweep) {
    let mut push = |id: &str, label: &str, value: String| {
        o.push(KeyNumber {
            id: format!("{name}.{id}"),
            label: format!("{title}: {label}"),
            value,
        })
    };
    push("kp", "KP", format!("{:.5}", s.kp));
    push(
        "fc1_hz",
        "fc at κ = 1 (Hz)",
        format!("{:.2}", s.fc_hz.nominal),
    );
    push(
        "fc_kmax_hz",
        "fc at κ̄ (Hz)",
        format!("{:.2}", s.fc_hz.worst),
    );
    push(
        "fc_mean_hz",
        "mean fc over κ (Hz)",
        format!("{:.2}", s.fc_mean_hz),
    );
    push(
        "pm1_deg",
        "PM at κ = 1 (deg)",
        format!("{:.2}", s.pm_deg.nominal),
    );
    push(
        "pm_kmax_deg",
        "PM at κ̄ (deg)",
        format!("{:.2}", s.pm_deg.worst),
    );
    push(
        "pm_band_deg",
        "PM over κ ∈ [1, κ̄] (deg)",
        pm_range(s).trim().to_string(),
    );
    push("robust", "robust over κ", yes_no(s.robust));
}

/// The H_β LMI's cell when the stage did not solve it ([`crate::design::Scope::Verdicts`]).
pub const LMI_ON_REQUEST: &str = "with the report";

fn stability_numbers(
    o: &mut Vec<KeyNumber>,
    name: &str,
    title: &str,
    s: &StabilitySummary,
    lmi_solved: bool,
) {
    let na = |b: Option<bool>| b.map(yes_no).unwrap_or_else(|| "n/a".into());
    let mut push = |id: &str, label: &str, value: String| {
        o.push(KeyNumber {
            id: format!("{name}.{id}"),
            label: format!("{title}: {label}"),
            value,
        })
    };
    push(
        "base_linear",
        "base-linear stable over κ",
        yes_no(s.base_linear_stable),
    );
    push(
        "theta_n",
        "H_β frequency domain (θ_N)",
        na(s.theta_n_certified),
    );
    push(
        "h_beta_lmi",
        "H_β LMI",
        match lmi_solved {
            true => na(s.h_beta_feasible),
            false => LMI_ON_REQUEST.into(),
        },
    );
    push(
        "sigma2_pct",
        "σ₂ below fc(1) (%)",
        s.sigma2_max_pct
            .map(|v| format!("{v:.2}"))
            .unwrap_or_else(|| "n/a".into()),
    );
}

/// The overshoot and resets of the reset loop's exact step and sine responses at κ = 1 and
/// κ̄ (the page's [`crate::serve::designer::page_time_responses`]), in the digits of
/// `resetshape simulate`'s table (`{:.3}` %, a count). The first step and the first sine
/// reference of `[simulation]`.
fn time_numbers(o: &mut Vec<KeyNumber>, cmp: &Comparison) {
    let mut seen = Vec::new();
    for c in &cmp.cases {
        let kind = if c.reference.starts_with("step") {
            "step"
        } else if c.reference.starts_with("sine") {
            "sine"
        } else {
            continue;
        };
        let (at, at_label) = if c.kappa == 1.0 {
            ("1", "κ = 1".to_string())
        } else {
            ("_kmax", format!("κ̄ = {}", c.kappa))
        };
        if seen.contains(&(c.controller, kind, at)) {
            continue;
        }
        seen.push((c.controller, kind, at));
        let title = if c.controller == "cglp" {
            "CgLp"
        } else {
            "reset loop"
        };
        let mut push = |id: String, label: String, value: String| {
            o.push(KeyNumber {
                id: format!("{}.{id}", c.controller),
                label: format!("{title}: {label}"),
                value,
            })
        };
        if kind == "step" {
            push(
                format!("step_overshoot{at}_pct"),
                format!("step overshoot at {at_label} (%, exact)"),
                c.overshoot_pct.map_or("–".into(), |v| format!("{v:.3}")),
            );
        }
        push(
            format!("{kind}_resets{at}"),
            format!(
                "resets in the {} at {at_label} ({} s)",
                c.reference, cmp.duration_s
            ),
            c.resets.to_string(),
        );
    }
}

/// The two-resets verdict of the page: the smallest two-resets margin of the reset loop
/// over the resets-per-period figure's frequencies at κ = 1 and κ̄ (`margin_min`, `None`
/// when no frequency has a two-resets orbit) and whether it is positive.
pub fn two_resets_numbers(r: &DesignReport, margin_min: Option<f64>) -> Vec<KeyNumber> {
    let name = if r.cglp.is_some() {
        ("cglp", "CgLp")
    } else if r.reset.is_some() {
        ("reset", "reset loop")
    } else {
        return Vec::new();
    };
    vec![
        KeyNumber {
            id: format!("{}.two_resets", name.0),
            label: format!(
                "{}: two resets per period (exact steady state, κ = 1 and κ̄)",
                name.1
            ),
            value: margin_min.map_or("n/a".into(), |m| yes_no(m > 0.0)),
        },
        KeyNumber {
            id: format!("{}.two_resets_margin", name.0),
            label: format!("{}: smallest two-resets margin", name.1),
            value: margin_min.map_or("n/a".into(), |m| format!("{m:.3}")),
        },
    ]
}

/// The key numbers of `r`: the robust linear loop and the CgLp (its parameters, KP, the
/// cross-overs and margins over κ, the verdicts when the design computed them — the H_β
/// LMI's only when `lmi_solved` —) and, with the page's time responses `times`, their
/// overshoot and resets.
pub fn key_numbers(
    r: &DesignReport,
    times: Option<&Comparison>,
    lmi_solved: bool,
) -> Vec<KeyNumber> {
    let mut o = Vec::new();
    if let Some(c) = &r.cglp {
        let mut push = |id: &str, label: &str, value: String| {
            o.push(KeyNumber {
                id: format!("cglp.{id}"),
                label: format!("CgLp: {label}"),
                value,
            })
        };
        push("gamma", "γ", format!("{:.3}", c.params.gamma()));
        push("fr_hz", "fr (Hz)", format!("{:.1}", c.params.fr_hz()));
        push("ff_hz", "ff (Hz)", format!("{:.1}", c.params.ff_hz()));
        push("alpha", "α", format!("{:.4}", c.params.alpha()));
        sweep_numbers(&mut o, "cglp", "CgLp", &c.sweep);
        if let Some(s) = &c.stability {
            stability_numbers(&mut o, "cglp", "CgLp", s, lmi_solved);
        }
    }
    if let Some(t) = times {
        time_numbers(&mut o, t);
    }
    sweep_numbers(&mut o, "linear", "robust linear", &r.linear.sweep);
    if let Some(s) = &r.linear.stability {
        // A linear loop has no reset element: its LMI is never solved ("n/a" either way).
        stability_numbers(&mut o, "linear", "robust linear", s, true);
    }
    o
}
