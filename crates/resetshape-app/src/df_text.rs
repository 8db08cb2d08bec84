//! What `design` prints about the describing functions' prediction error
//! ([`resetshape::closed_loop::df_prediction`]); no computation beyond picking the worst point.

use resetshape::closed_loop::df_prediction::{DfPrediction, DfQuantity};
use resetshape::design::accuracy::AccuracyConstraints;

/// The κ of a point as the design text names it: `κ = 1`, `κ̄` (the largest κ of the
/// curve), or its value.
fn kappa_label(kappa: f64, kappa_max: f64) -> String {
    if kappa == 1.0 {
        "κ = 1".into()
    } else if kappa == kappa_max {
        "κ̄".into()
    } else {
        format!("κ = {kappa}")
    }
}

/// One line: the worst prediction error with where it occurs, and the range of resets per
/// period, e.g. `worst +10.7 % (peak, κ̄, 330 Hz); resets per period 2–6`.
pub fn df_prediction_text(d: &DfPrediction) -> String {
    let kappa_max = d.kappa.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let mut s = match d.worst() {
        Some(w) => format!(
            "worst {:+.1} % ({}, {}, {:.0} Hz)",
            100.0 * w.rel_dev,
            match w.quantity {
                DfQuantity::Peak => "peak",
                DfQuantity::FirstHarmonic => "first harmonic",
            },
            kappa_label(w.kappa, kappa_max),
            w.f_hz
        ),
        None => "no point with a periodic orbit".into(),
    };
    if let Some((lo, hi)) = d.resets_range() {
        if lo == hi {
            s.push_str(&format!("; resets per period {lo}"));
        } else {
            s.push_str(&format!("; resets per period {lo}–{hi}"));
        }
    }
    if let Some((at, why)) = d.undefined.iter().next() {
        s.push_str(&format!(
            "; {} points without a periodic orbit, e.g. {at}: {why} (all in \
             df_prediction.undefined)",
            d.undefined.len()
        ));
    }
    s
}

/// One line on a tuning's accuracy bounds: met or not, the measured worst prediction error
/// and the step overshoot over κ against their bounds, and the optima rejected for them,
/// e.g. `met: prediction error 9.8 % ≤ 10 %; step overshoot 8.1–9.0 % ≤ 9.3 % over 5 κ`.
pub fn accuracy_text(a: &AccuracyConstraints) -> String {
    let mut parts = Vec::new();
    if let Some(b) = a.bounds.df_error_max_pct {
        match a.df_worst {
            Some(w) => parts.push(format!(
                "prediction error {:.1} % ≤ {b} % ({:.0}–{:.0} Hz, κ = 1 and κ̄)",
                100.0 * w.rel_dev.abs(),
                a.df_band_hz[0],
                a.df_band_hz[1]
            )),
            None => parts.push(format!("prediction error ≤ {b} %: not measured")),
        }
    }
    if let Some(b) = a.bounds.overshoot_max_pct {
        let lo = a
            .overshoot_pct
            .iter()
            .cloned()
            .fold(f64::INFINITY, f64::min);
        let hi = a
            .overshoot_pct
            .iter()
            .cloned()
            .fold(f64::NEG_INFINITY, f64::max);
        if a.overshoot_pct.is_empty() {
            parts.push(format!("step overshoot ≤ {b} %: not measured"));
        } else {
            parts.push(format!(
                "step overshoot {lo:.1}–{hi:.1} % ≤ {b} % over {} κ",
                a.overshoot_pct.len()
            ));
        }
    }
    let head = if a.satisfied {
        "met".to_string()
    } else {
        format!("NOT met ({})", a.detail)
    };
    let mut s = format!("{head}: {}", parts.join("; "));
    if !a.rejected_optima.is_empty() {
        s.push_str(&format!(
            "; {} better optima rejected ({})",
            a.rejected_optima.len(),
            a.rejected_optima.join("; ")
        ));
    }
    s
}
