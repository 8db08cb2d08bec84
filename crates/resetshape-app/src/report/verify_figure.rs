//! The `verify --report DIR` report: step overshoot over travel per controller, with the
//! band its κ interval promised (issue #18), and the table of the cases.

use crate::report::figure::{Band, Figure, LineStyle, Panel, Quantity, Series};
use crate::report::html::{Report, Section, Table};
use crate::verify::Verification;
use resetshape::error::Result;

/// Overshoot over travel (log axis), one panel: per controller its verified overshoot
/// (solid, markers at the travels) and its promised band (shaded, the same colour).
pub fn overshoot_figure(v: &Verification) -> Result<Figure> {
    let mut fig = Figure::new(
        "verify_overshoot",
        "Step overshoot with the hysteretic stage, against the κ-interval band",
        "travel at the stage input (V)",
        true,
    );
    let mut panel = Panel::new("overshoot (%)", Quantity::Generic);
    let mut names: Vec<&str> = Vec::new();
    for c in &v.cases {
        if !names.contains(&c.controller.as_str()) {
            names.push(&c.controller);
        }
    }
    for (i, name) in names.iter().enumerate() {
        let steps: Vec<_> = v
            .cases
            .iter()
            .filter(|c| c.controller == *name && c.reference == "step")
            .collect();
        let x: Vec<f64> = steps.iter().map(|c| c.travel_v).collect();
        let y: Vec<f64> = steps
            .iter()
            .map(|c| c.overshoot_pct.unwrap_or(f64::NAN))
            .collect();
        if let Some(b) = steps.first().and_then(|c| c.promised_overshoot_pct) {
            panel.bands.push(Band {
                label: format!("{name}: promised over κ ∈ [1, {:.4}]", v.kappa_max),
                x: x.clone(),
                y_lo: vec![b[0]; x.len()],
                y_hi: vec![b[1]; x.len()],
                color: i,
            });
        }
        panel.series.push(
            Series::new(format!("{name}: with the stage"), x, y)
                .style(LineStyle::Solid)
                .color(i),
        );
    }
    fig.panels.push(panel);
    fig.validate()?;
    Ok(fig)
}

/// The report: the verdict, the intervals, the figure and every case.
pub fn verify_report(v: &Verification) -> Result<Report> {
    let mut intervals = Table {
        caption: "κ intervals of the stage (κ = 1: its smallest gain)".into(),
        header: vec!["method".into(), "κ̄".into(), "amplitudes (V)".into()],
        rows: Vec::new(),
    };
    for i in &v.intervals {
        intervals.rows.push(vec![
            i.method.clone(),
            format!("{:.4}", i.kappa_max),
            i.amplitudes_v
                .iter()
                .map(|a| format!("{a:.4}"))
                .collect::<Vec<_>>()
                .join(", "),
        ]);
    }
    let mut cases = Table {
        caption: "cases".into(),
        header: [
            "controller",
            "travel (V)",
            "reference",
            "overshoot (%)",
            "promised (%)",
            "IAE",
            "promised IAE",
            "resets",
            "within",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect(),
        rows: Vec::new(),
    };
    for c in &v.cases {
        cases.rows.push(vec![
            c.controller.clone(),
            format!("{}", c.travel_v),
            c.reference.clone(),
            c.overshoot_pct.map_or("–".into(), |x| format!("{x:.2}")),
            c.promised_overshoot_pct
                .map_or("–".into(), |[a, b]| format!("{a:.2} … {b:.2}")),
            c.iae.map_or("diverged".into(), |x| format!("{x:.3e}")),
            format!("{:.3e} … {:.3e}", c.promised_iae[0], c.promised_iae[1]),
            c.resets.to_string(),
            if c.within_promise { "yes" } else { "NO" }.into(),
        ]);
    }
    let mut paragraphs = vec![format!(
        "Stage: {} ({}); design κ̄ = {:.4}. {}",
        v.model,
        if v.compensated {
            "behind a PI inverse"
        } else {
            "uncompensated"
        },
        v.kappa_max,
        if v.all_within_promise {
            "Every loop stays within what its κ interval promised."
        } else {
            "Some loops leave what their κ interval promised."
        }
    )];
    if let Some(r) = &v.recommended {
        paragraphs.push(format!(
            "Recommended κ̄ = {:.4} ({}): {} fc(1) {:.1} Hz against {:.1} Hz with the \
             configured interval; {} against the promised {:.2} … \
             {:.2} %. {}",
            r.kappa_max,
            if r.within_promise {
                "holds"
            } else {
                "does not hold"
            },
            match r.design.controller.as_str() {
                "reset" => "reset loop",
                "robust_linear" => "robust linear",
                _ => "CgLp",
            },
            r.design.fc_hz_at_kappa_1,
            r.paper.fc_hz_at_kappa_1,
            r.design.worst_step(),
            r.design.promised_overshoot_pct[0],
            r.design.promised_overshoot_pct[1],
            r.how
        ));
    }
    Ok(Report {
        title: "resetshape verify".into(),
        sections: vec![Section {
            heading: "Verification against the hysteretic stage".into(),
            paragraphs,
            preformatted: vec![],
            tables: vec![intervals, cases],
            figures: vec![overshoot_figure(v)?],
        }],
    })
}
