//! The text the commands print: plain tables for a terminal, computed from the results
//! (no computation here).

use std::fmt::Write;

use crate::design::DesignReport;
use crate::time_response::Comparison;
use resetshape::design::proposition1::{pm_text, KappaSweep, PM_TOL_DEG};
use resetshape::error::short;
use resetshape::stability::summary::StabilitySummary;

/// `writeln!` into a `String` (which cannot fail).
macro_rules! out {
    ($o:expr) => {
        let _ = writeln!($o);
    };
    ($o:expr, $($arg:tt)*) => {
        let _ = writeln!($o, $($arg)*);
    };
}

/// What was read from each measured FRF: its summary line, the delay estimate, and the
/// delay split off with `delay_s = "estimate"`.
pub fn frf_import_text(measured: &[crate::config::MeasuredInput]) -> String {
    let mut o = String::new();
    for m in measured {
        out!(o, "{} ({}): {}", m.block, m.path, m.summary);
        match &m.delay_estimate {
            Some(d) => {
                out!(
                    o,
                    "  estimated delay {:.2} µs (phase fit a − ωτ + c/ω over {}–{}, {} points, rms {:.2}°){}",
                    d.delay_s * 1e6,
                    resetshape::lti::frf_import::hz_text(d.f_lo_hz),
                    resetshape::lti::frf_import::hz_text(d.f_hi_hz),
                    d.samples,
                    d.rms_residual_deg,
                    match m.delay_split_s {
                        Some(t) => format!("; split off as delay_s = {:.2} µs", t * 1e6),
                        None => String::new(),
                    }
                );
            }
            None => {
                out!(
                    o,
                    "  no delay estimate: fewer than {} samples",
                    resetshape::lti::frf_delay::MIN_WINDOW_SAMPLES
                );
            }
        }
    }
    o
}

fn stability_line(o: &mut String, s: &Option<StabilitySummary>) {
    let Some(s) = s else {
        out!(o, "  stability                  not evaluated");
        return;
    };
    let yn = |b: Option<bool>| match b {
        Some(true) => "yes",
        Some(false) => "NO",
        None => "n/a",
    };
    out!(
        o,
        "  stability over κ           base-linear stable {}, H_β LMI {}, frequency-domain H_β (θ_N) {}{}",
        yn(Some(s.base_linear_stable)),
        yn(s.h_beta_feasible),
        yn(s.theta_n_certified),
        s.sigma2_max_pct
            .map(|v| format!(", σ₂ ≤ {v:.2} % below fc(1)"))
            .unwrap_or_default()
    );
}

/// `min .. max` of the PM over κ, the end that breaks the band (if one does) with the
/// digits that show it ([`pm_text`]).
pub fn pm_range(s: &KappaSweep) -> String {
    let end = |pm: f64, requirement: &str| match &s.worst_violation {
        Some(v) if v.requirement == requirement => pm_text(pm, v.bound_deg),
        _ => format!("{pm:.2}"),
    };
    format!(
        "{:>9} .. {}",
        end(s.pm_deg_min_over_kappa, "pm_min_deg"),
        end(s.pm_deg_max_over_kappa, "pm_max_deg")
    )
}

/// The robustness verdict with what decides it: the tolerance when robust, the worst
/// violation (requirement, κ, frequency, amount) when not.
fn verdict(s: &KappaSweep) -> String {
    match (&s.worst_violation, s.robust) {
        (_, true) => format!(
            "yes (every PM within the band to {PM_TOL_DEG:e}° at {} κ points)",
            s.points.len()
        ),
        (Some(v), false) => format!("NO: {}", v.text()),
        (None, false) => "NO".into(),
    }
}

/// The text `resetshape design` prints: Table 2 of the paper for this problem, with the
/// stability verdicts of every loop.
/// Proposition 1 over a set of measured plants: the gain, the binding member, each
/// member's band and margins over κ.
pub fn frf_set_text(set: &resetshape::design::frf_set::SetDesign) -> String {
    set_design_text("Robust linear design", set)
}

/// [`frf_set_text`] under `title` (the linear loop, the CgLp).
fn set_design_text(title: &str, set: &resetshape::design::frf_set::SetDesign) -> String {
    let mut o = String::new();
    out!(
        o,
        "{title} over the set of {} measured plants",
        set.members.len()
    );
    out!(
        o,
        "  KP = min over members of KP*  {:.5} (binding: member {}, {})",
        set.kp,
        set.binding_member + 1,
        set.binding_name
    );
    out!(
        o,
        "  κ interval of the members' low-frequency gains  [1, {:.4}]",
        set.kappa_interval_low_frequency[1]
    );
    for (i, m) in set.members.iter().enumerate() {
        out!(
            o,
            "  member {} {:<28} band {:8.3} .. {:8.3} Hz  KP* {:.5}  fc {:7.2} .. {:7.2} Hz  PM {} deg  {}",
            i + 1,
            m.name,
            m.f_b_hz,
            m.f_upper_hz,
            m.kp_star,
            m.sweep.fc_hz.nominal,
            m.sweep.fc_hz.worst,
            pm_range(&m.sweep),
            if m.sweep.robust { "robust" } else { "NOT robust" }
        );
    }
    out!(
        o,
        "  robust over every member × κ  {}",
        if set.robust { "yes" } else { "no" }
    );
    o
}

/// Why the tuner over a set found no CgLp: its reason, and where the CgLp tuned on the
/// first member alone leaves the set's band (which member, which κ, by how much).
pub fn set_tuning_failure_text(f: &crate::design::SetTuningFailure) -> String {
    let mut o = String::new();
    out!(
        o,
        "CgLp tuning over the set: no feasible CgLp (the CgLp sections are left out)"
    );
    out!(o, "  tuner                      {}", f.reason);
    if let Some(c) = &f.first_member_cglp {
        out!(
            o,
            "  tuned on member 1 alone    fr {:.1} Hz, ff {:.1} Hz, γ {:.3}",
            c.fr_hz(),
            c.ff_hz(),
            c.gamma()
        );
    }
    if let Some(set) = &f.over_set {
        out!(
            o,
            "  that CgLp over the set     KP {:.5} (binding: member {}, {}), robust over every member × κ {}",
            set.kp,
            set.binding_member + 1,
            set.binding_name,
            if set.robust { "yes" } else { "no" }
        );
    }
    if let (Some(i), Some(name), Some(v)) =
        (f.worst_member, &f.worst_member_name, &f.worst_violation)
    {
        out!(
            o,
            "  worst member               member {} ({name}): {}",
            i + 1,
            v.text()
        );
    }
    if let Some(e) = &f.diagnosis_error {
        out!(o, "  diagnosis                  not available: {e}");
    }
    o
}

/// The other methods over the set's members: the CgLp over the set, each member's fitted
/// model and stability verdicts, the verdict over every member.
pub fn frf_set_methods_text(m: &crate::design::SetMethods) -> String {
    let mut o = String::new();
    if let Some(c) = &m.cglp {
        o.push_str(&set_design_text("CgLp (SIDF)", c));
    }
    let yn = |b: Option<bool>| match b {
        Some(true) => "yes",
        Some(false) => "NO",
        None => "n/a",
    };
    for (i, x) in m.members.iter().enumerate() {
        let model = match &x.model {
            Some(f) => format!(
                "model order {}, RMS error {:.2} % (max {:.2} %)",
                f.order, f.rms_error_pct, f.max_error_pct
            ),
            None => "no model".into(),
        };
        let lin = x.linear_stability.as_ref().map(|s| s.base_linear_stable);
        let cglp = x.cglp_stability.as_ref().map(|s| {
            s.base_linear_stable
                && (s.h_beta_feasible == Some(true) || s.theta_n_certified == Some(true))
        });
        out!(
            o,
            "  member {} {:<28} {model}; linear base-linear stable {}, CgLp H_β certified {}",
            i + 1,
            x.name,
            yn(lin),
            yn(cglp)
        );
    }
    out!(
        o,
        "  certified stable for every member × κ  {}",
        match (m.certified_for_every_member, m.first_uncertified_member) {
            (Some(true), _) => "yes".to_string(),
            (Some(false), Some(i)) => format!("NO (member {} first)", i + 1),
            (Some(false), None) => "NO".to_string(),
            (None, _) => "not evaluated".to_string(),
        }
    );
    out!(
        o,
        "  the sections below are the design on the first member (the exact and the shaped tuner score every member; simulate, export and verify run the set)"
    );
    o
}

pub fn design_text(r: &DesignReport) -> String {
    let mut o = String::new();
    if !r.frf_import.is_empty() {
        o.push_str(&frf_import_text(&r.frf_import));
        out!(o);
    }
    if let Some(m) = &r.plant_model {
        out!(o, "{}", plant_model_line(m));
        out!(o);
    }
    if let Some(set) = &r.frf_set {
        o.push_str(&frf_set_text(set));
        out!(o);
    }
    if let Some(m) = &r.frf_set_methods {
        o.push_str(&frf_set_methods_text(m));
        out!(o);
    }
    if let Some(f) = &r.cglp_tuning_failure {
        o.push_str(&set_tuning_failure_text(f));
        out!(o);
    }
    if let Some(h) = &r.uncertainty_from_hysteresis {
        out!(
            o,
            "κ̄ from hysteresis loops: {:.4} ({} fit, {}compensated; gains {} µm/V over ranges {:?} V)",
            h.kappa_max,
            h.model,
            if h.compensated { "" } else { "un" },
            h.gains_um_per_v.iter().map(|g| format!("{g:.3}")).collect::<Vec<_>>().join(", "),
            h.ranges_v
        );
        out!(o);
    }
    let l = &r.linear;
    out!(o, "Robust linear design (Proposition 1)");
    out!(
        o,
        "  phase band [fb, fB]        {:9.3} .. {:.3} Hz",
        l.f_b_hz,
        l.f_upper_hz
    );
    out!(o, "  κ bound, eq. (7)           {:9.4}", l.kappa_bound);
    out!(o, "  KP*, eq. (8)               {:9.5}", l.sweep.kp);
    out!(
        o,
        "  fc at κ = 1 / κ̄            {:9.2} / {:.2} Hz",
        l.sweep.fc_hz.nominal,
        l.sweep.fc_hz.worst
    );
    out!(
        o,
        "  PM at κ = 1 / κ̄            {:9.2} / {:.2} deg",
        l.sweep.pm_deg.nominal,
        l.sweep.pm_deg.worst
    );
    out!(
        o,
        "  PM over κ ∈ [1, κ̄]         {} deg ({} κ points)",
        pm_range(&l.sweep),
        l.sweep.points.len()
    );
    out!(
        o,
        "  mean bandwidth f̄c          {:9.2} Hz  (mean of fc over κ, not eq. 4's ratio)",
        l.sweep.fc_mean_hz
    );
    out!(o, "  robust over the κ grid     {}", verdict(&l.sweep));
    stability_line(&mut o, &l.stability);
    if let Some(m) = &l.sweep.multiple_crossovers {
        out!(o, "  warning: {}", m.warning);
    }
    // Assumption 1 is the paper's sufficient condition on the phase band, not the
    // verdict: the κ grid above decides robustness, and says so beside these notes.
    for v in &l.assumption1.violations {
        out!(
            o,
            "  note: Assumption 1 (sufficient, not necessary) does not hold: {v}{}",
            if l.sweep.robust {
                "; the cross-overs over the κ grid still meet the band (robust above)"
            } else {
                ""
            }
        );
    }
    let pct = |a: f64, b: f64| 100.0 * (a / b - 1.0);
    let print_sweep =
        |o: &mut String, title: &str, s: &KappaSweep, stability: &Option<StabilitySummary>| {
            out!(o, "{title}");
            out!(o, "  KP                         {:9.5}", s.kp);
            out!(
                o,
                "  fc at κ = 1 / κ̄            {:9.2} / {:.2} Hz   ({:+.1} % / {:+.1} % vs linear)",
                s.fc_hz.nominal,
                s.fc_hz.worst,
                pct(s.fc_hz.nominal, l.sweep.fc_hz.nominal),
                pct(s.fc_hz.worst, l.sweep.fc_hz.worst)
            );
            out!(
                o,
                "  PM at κ = 1 / κ̄            {:9.2} / {:.2} deg",
                s.pm_deg.nominal,
                s.pm_deg.worst
            );
            out!(o, "  PM over κ ∈ [1, κ̄]         {} deg", pm_range(s));
            out!(
                o,
                "  mean bandwidth f̄c          {:9.2} Hz   ({:+.1} % vs linear)",
                s.fc_mean_hz,
                pct(s.fc_mean_hz, l.sweep.fc_mean_hz)
            );
            out!(o, "  robust over the κ grid     {}", verdict(s));
            stability_line(o, stability);
            if let Some(m) = &s.multiple_crossovers {
                out!(o, "  warning: {}", m.warning);
            }
        };
    for (title, c) in [
        ("CgLp", &r.cglp),
        (
            "CgLp by the paper's method (eq. 18-19)",
            &r.cglp_paper_method,
        ),
        (
            "CgLp tuned by resetshape (exact method, paper's settings γm 0.3, ν 1/13, 𝒻M 7 kHz)",
            &r.cglp_tuned_for_comparison,
        ),
    ] {
        if let Some(c) = c {
            out!(o);
            print_sweep(
                &mut o,
                &format!(
                    "{title}: fr {:.1} Hz, ff {:.1} Hz, γ {:.3}, α {:.4} (KP from {})",
                    c.params.fr_hz(),
                    c.params.ff_hz(),
                    c.params.gamma(),
                    c.params.alpha(),
                    c.kp_from
                ),
                &c.sweep,
                &c.stability,
            );
            if let Some(sd) = &c.sidf {
                out!(
                    o,
                    "  SIDF of the CgLp            lead ≤ {:.2}° (at {:.0} Hz), {:.2}° / {:.2}° at fc(1) / fc(κ̄); gain {:.2} … {:.2} dB below ff",
                    sd.max_phase_lead_deg,
                    sd.max_phase_lead_f_hz,
                    sd.phase_lead_at_fc_deg.nominal,
                    sd.phase_lead_at_fc_deg.worst,
                    sd.gain_db_min,
                    sd.gain_db_max
                );
            }
            if let Some(f) = c.params.shaping() {
                out!(
                    o,
                    "  shaping filter C_s         (s/ωz + 1)/(s/ωp + 1) in the reset trigger, f_zero {:.1} Hz, f_pole {:.1} Hz",
                    f.f_zero_hz,
                    f.f_pole_hz
                );
            }
            if let Some(f) = &c.shape_from_fit {
                out!(o, "  from the fitted model      {}", shape_from_fit_text(f));
            }
            if let Some(k) = &c.constraints {
                out!(o, "  certified                  {}", certificate_text(k));
            }
            if let Some(a) = &c.accuracy {
                out!(
                    o,
                    "  accuracy bounds            {}",
                    crate::df_text::accuracy_text(a)
                );
            }
            if let Some(d) = &c.df_prediction {
                out!(
                    o,
                    "  DF prediction              {}",
                    crate::df_text::df_prediction_text(d)
                );
            }
            if let (Some(a), Some(n)) = (&c.active_constraints, c.evaluations) {
                out!(
                    o,
                    "  active constraints         {}",
                    if a.is_empty() {
                        "none".into()
                    } else {
                        a.join(", ")
                    }
                );
                out!(o, "  evaluations                {n}");
                if let Some(sr) = &c.search {
                    let gap = if sr.basins_hz.len() > 1 {
                        format!(", the next {:.3} % lower", sr.gap_to_second_pct)
                    } else {
                        String::new()
                    };
                    out!(
                        o,
                        "  search                     {} starts, {} distinct optima{gap}",
                        sr.starts,
                        sr.basins_hz.len()
                    );
                }
            }
        }
    }
    if let Some(c) = &r.reset {
        out!(o);
        print_sweep(
            &mut o,
            &format!(
                "Reset loop [reset]: {} (KP from {})",
                reset_loop_text(&c.params),
                c.kp_from
            ),
            &c.sweep,
            &c.stability,
        );
        if let Some(sd) = &c.sidf {
            out!(
                o,
                "  resets add to the SIDF     phase ≤ {:.2}° (at {:.0} Hz), {:.2}° / {:.2}° at fc(1) / fc(κ̄); gain {:.2} … {:.2} dB",
                sd.max_phase_lead_deg,
                sd.max_phase_lead_f_hz,
                sd.phase_lead_at_fc_deg.nominal,
                sd.phase_lead_at_fc_deg.worst,
                sd.gain_db_min,
                sd.gain_db_max
            );
        }
        if let Some(d) = &c.df_prediction {
            out!(
                o,
                "  DF prediction              {}",
                crate::df_text::df_prediction_text(d)
            );
        }
    }
    if let Some(n) = &r.nonrobust_linear {
        out!(o);
        print_sweep(
            &mut o,
            &format!(
                "Non-robust linear (KP puts fc(1) at the {}'s)",
                match (&r.cglp, &r.reset) {
                    (None, Some(_)) => "reset loop",
                    _ => "CgLp",
                }
            ),
            n,
            &n.stability,
        );
    }
    if let Some(c) = &r.complex_order {
        out!(o);
        out!(
            o,
            "Ideal complex-order element, Theorem 1 (best γ̃ {:.3}, f̃r {:.1} Hz)",
            c.best.gamma,
            c.best.fr_hz
        );
        out!(
            o,
            "  fc at κ = 1 / κ̄            {:9.2} / {:.2} Hz, mean {:.2} Hz",
            c.best.fc_hz.nominal,
            c.best.fc_hz.worst,
            c.best.fc_mean_hz
        );
        if let Some(a) = &c.at_cglp {
            out!(
                o,
                "  at the CgLp's γ, fr        {:9.2} / {:.2} Hz, mean {:.2} Hz{}",
                a.fc_hz.nominal,
                a.fc_hz.worst,
                a.fc_mean_hz,
                if a.robust { "" } else { " (not robust)" }
            );
        }
    }
    if let Some(t) = &r.implementation {
        implementation_text(&mut o, t);
    }
    o.push_str(&crate::hint_text::proposal_and_hints(r));
    if !r.omitted.is_empty() {
        out!(o);
        for m in &r.omitted {
            out!(o, "not computed: {}: {}", m.what, m.why);
        }
    }
    o
}

/// `design`'s section on the target: each loop's KP and margins as the target runs it,
/// beside the continuous design above.
fn implementation_text(o: &mut String, t: &crate::target::ImplementationReport) {
    out!(o);
    out!(
        o,
        "Designed for the target ([implementation]: {} Hz, {}, computational delay {}, E712 saturation {})",
        t.fs_hz,
        t.discretisation,
        if t.computational_delay { "one sample" } else { "none" },
        if t.saturation_e712 { "yes" } else { "no" }
    );
    let mut prewarp = None;
    for (name, l) in [
        ("robust linear", Some(&t.linear)),
        ("CgLp", t.cglp.as_ref()),
        ("reset", t.reset.as_ref()),
    ] {
        let Some(l) = l else { continue };
        out!(
            o,
            "  {name:<14} KP {:.6} ({}), fc {:.2} / {:.2} Hz, PM over κ {:.2}–{:.2} deg, robust {}",
            l.sweep.kp,
            if l.kp_from == "config" {
                "configured"
            } else {
                "Proposition 1 on the sampled loop"
            },
            l.sweep.fc_hz.nominal,
            l.sweep.fc_hz.worst,
            l.sweep.pm_deg_min_over_kappa,
            l.sweep.pm_deg_max_over_kappa,
            verdict(&l.sweep)
        );
        if let Some(c) = &l.tuned_for_target {
            out!(
                o,
                "  {:<14} tuned on the sampled loop: γ {}, fr {:.4} Hz, ff {:.4} Hz (the continuous tuning is above)",
                "",
                c.gamma(),
                c.fr_hz(),
                c.ff_hz()
            );
        }
        if l.prewarp_default {
            prewarp = l.prewarp_hz;
        }
    }
    if let Some(f) = prewarp {
        out!(o, "  {}", default_prewarp_text(f));
    }
    if t.linear.prewarp_hz == Some(resetshape::simulation::discrete::NO_PREWARP_HZ) {
        out!(o, "  {}", PLAIN_TUSTIN_TEXT);
    }
}

/// The general reset loop in one line: the element with its parameters and the blocks
/// around it (`C_pre`, `C_s`, `C_par` by kind).
/// The reset element of a `[reset]` loop as titles and captions name it: `Clegg`, `SORE`,
/// `FORE`, `GFORE`, or `reset controller` for one given by its matrices.
pub fn reset_element_name(kind: crate::reset_config::ResetElementKind) -> &'static str {
    use crate::reset_config::ResetElementKind as K;
    match kind {
        K::Fore => "FORE",
        K::Gfore => "GFORE",
        K::Clegg => "Clegg",
        K::Sore => "SORE",
        K::StateSpace => "reset controller",
    }
}

/// The reset loop of `r` as text names it: `CgLp` for `[cglp]`, the element of a
/// `[reset]` loop ([`reset_element_name`]).
pub fn reset_loop_name(r: &DesignReport) -> &'static str {
    match (&r.cglp, &r.reset) {
        (None, Some(d)) => reset_element_name(d.params.element),
        _ => "CgLp",
    }
}

pub fn reset_loop_text(p: &crate::reset_config::ResetSpec) -> String {
    let mut parts = vec![format!("element {}", p.element.as_str())];
    for (k, v) in [("fr", p.fr_hz), ("ζ", p.zeta), ("γ", p.gamma)] {
        if let Some(v) = v {
            parts.push(format!(
                "{k} {}{}",
                short(v),
                if k == "fr" { " Hz" } else { "" }
            ));
        }
    }
    if let Some(n) = p.order {
        parts.push(format!("order {n}"));
    }
    let kinds = |l: &[crate::config::BlockSpec]| -> String {
        l.iter()
            .map(crate::config::BlockSpec::kind_name)
            .collect::<Vec<_>>()
            .join("·")
    };
    for (name, l) in [
        ("pre", &p.pre),
        ("trigger C_s", &p.trigger),
        ("parallel", &p.parallel),
    ] {
        if !l.is_empty() {
            parts.push(format!("{name} {}", kinds(l)));
        }
    }
    parts.join(", ")
}

/// The verdict of a shaped CgLp's constraints: what was certified, or which checks fail.
fn certificate_text(k: &resetshape::design::shaped_tuning::ShapedConstraints) -> String {
    if !k.certified {
        return format!("NO: {}", k.failures().join("; "));
    }
    let resets = match k.two_resets_f_hz {
        Some([lo, hi]) => format!(
            "two resets per period for sines over {lo:.1}–{hi:.1} Hz at κ = 1 and κ̄ ({} \
             frequencies), ",
            k.two_resets_frequencies
        ),
        None => String::new(),
    };
    let accuracy = if k.accuracy.is_some() {
        ", the accuracy bounds"
    } else {
        ""
    };
    format!(
        "yes: {resets}frequency-domain H_β with C_s at {} κ points{}, H_β LMI at κ = 1, the \
         middle and κ̄{accuracy}",
        k.certificate_kappa_points,
        k.certificate_margin_min
            .map(|m| format!(" (least θ_N margin {m:.4})"))
            .unwrap_or_default()
    )
}

/// The table `resetshape simulate` prints: metrics per controller, κ and reference, with
/// the describing-function check of each sine case.
pub fn simulate_text(cmp: &Comparison) -> String {
    let mut o = String::new();
    if let Some(m) = &cmp.member {
        out!(
            o,
            "plant: member {} of {} ({}){}, its fitted model at the set's gains; another member: --member N or [simulation] member",
            m.member,
            m.members,
            m.name,
            match (m.binding, m.chosen) {
                (true, false) => ", the member that binds the set (the default)",
                (true, true) => ", the member that binds the set",
                (false, _) => "",
            }
        );
    }
    if let Some(m) = &cmp.plant_model {
        out!(o, "{}", plant_model_line(m));
    }
    out!(
        o,
        "Time-domain comparison ({} simulation{}, {} s)",
        cmp.method,
        cmp.fs_hz.map(|f| format!(" at {f} Hz")).unwrap_or_default(),
        cmp.duration_s
    );
    out!(
        o,
        "{:<17} {:>7} {:<22} {:>9} {:>9} {:>9} {:>10} {:>6}",
        "controller",
        "κ",
        "reference",
        "OS %",
        "rise ms",
        "settle ms",
        "IAE",
        "resets"
    );
    let opt = |x: Option<f64>, k: f64| x.map(|v| format!("{:.3}", v * k)).unwrap_or("–".into());
    for c in &cmp.cases {
        out!(
            o,
            "{:<17} {:>7.4} {:<22} {:>9} {:>9} {:>9} {:>10} {:>6}{}",
            c.controller,
            c.kappa,
            c.reference,
            opt(c.overshoot_pct, 1.0),
            opt(c.rise_time_s, 1e3),
            opt(c.settling_time_s, 1e3),
            c.iae.map(|v| format!("{v:.3e}")).unwrap_or("–".into()),
            c.resets,
            match c.outcome {
                resetshape::simulation::Outcome::Completed => String::new(),
                resetshape::simulation::Outcome::Unstable { t_s } =>
                    format!("  UNSTABLE at {t_s:.4} s"),
            }
        );
        if let Some(d) = c.df_check {
            out!(
                o,
                "{:>49} DF check: |e1| vs |S1|·A {:+.2} % and peak |e| vs |S∞|·A {:+.2} % \
                 (last {} period{}), {}",
                "",
                100.0 * d.first_harmonic_rel_dev,
                100.0 * d.peak_rel_dev,
                d.periods,
                if d.periods == 1 { "" } else { "s" },
                resets_per_period_text(&d)
            );
        }
        if let Some(d) = &c.divergence {
            out!(o, "{:>49} {}", "", d.note);
        }
    }
    out!(
        o,
        "resets: over the whole run, start-up included; per period in the steady state: the \
         DF check lines"
    );
    if cmp.designed_for_target {
        let reset = if cmp.cases.iter().any(|c| c.controller == "reset") {
            "reset loop"
        } else {
            "CgLp"
        };
        out!(
            o,
            "KP of the robust linear loop and the {reset} designed for this target \
             ([implementation]): Proposition 1 on the sampled loop"
        );
    }
    if let Some(f) = cmp.default_prewarp_hz {
        out!(o, "{}", default_prewarp_text(f));
    }
    if cmp.plain_tustin {
        out!(o, "{PLAIN_TUSTIN_TEXT}");
    }
    for k in &cmp.kappas_outside {
        out!(o, "warning: {}", kappa_outside_text(k));
    }
    o
}

/// The steady state's resets per period of a DF check, where the count comes from, and
/// what the simulated window counted when it differs (a start-up transient not yet
/// decayed).
fn resets_per_period_text(d: &crate::time_response::DfCheck) -> String {
    use crate::time_response::ResetsSource;
    let source = match d.resets_source {
        ResetsSource::PeriodicOrbit => "periodic steady state".to_string(),
        ResetsSource::SimulatedWindow => format!(
            "counted in the last {} period{}: no two-resets periodic orbit here",
            d.periods,
            if d.periods == 1 { "" } else { "s" }
        ),
    };
    let window = if d.resets_source == ResetsSource::PeriodicOrbit
        && d.window_resets_per_period != d.resets_per_period
    {
        format!(
            "; {} in the run's last {}: a start-up transient",
            d.window_resets_per_period,
            if d.periods == 1 {
                "period".to_string()
            } else {
                format!("{} periods", d.periods)
            }
        )
    } else {
        String::new()
    };
    format!(
        "{} resets per period ({source}{window}){}",
        d.resets_per_period,
        if d.resets_per_period > 2.0 {
            ": more than the two the describing functions assume"
        } else {
            ""
        }
    )
}

/// The warning for a simulated κ outside the design's interval.
pub fn kappa_outside_text(k: &crate::config::KappaOutside) -> String {
    format!(
        "simulation.kappas[{}] = {} lies outside the design's κ interval [1, {}] \
         (uncertainty.kappa_max): it is simulated, but the design promises nothing there",
        k.index,
        resetshape::error::short(k.kappa),
        resetshape::error::short(k.kappa_max)
    )
}

/// What `resetshape export` prints: the files, the phase lost at the cross-overs, the
/// sampled loop's PM band over κ (with the warning when a κ leaves the band) and the
/// lowest sampling rate that keeps the band.
pub fn export_text(o: &crate::commands::ExportOutcome) -> String {
    let mut s = String::new();
    let c = &o.sampled_loop;
    out!(s, "exported {}: {}", o.design, o.description);
    if let Some(m) = &o.plant_model {
        out!(s, "{}", plant_model_line(m));
    }
    for f in &o.files {
        out!(s, "  wrote {}", f.display());
    }
    out!(
        s,
        "sampled at {} Hz (loop analysed up to {:.0} Hz):",
        c.fs_hz,
        c.f_max_hz
    );
    if o.designed_for_target {
        out!(
            s,
            "  designed for this target ([implementation]): KP {:.6} from Proposition 1 on the sampled loop (continuous design {:.6})",
            o.sampled_loop_kp,
            o.continuous_kp
        );
    }
    if let Some(f) = o.default_prewarp_hz {
        out!(s, "  {}", default_prewarp_text(f));
    }
    if o.plain_tustin {
        out!(s, "  {PLAIN_TUSTIN_TEXT}");
    }
    if let Some(b) = o.binding_member {
        out!(
            s,
            "  on every member of the set at the set's KP {:.6}; the lines below are member {}'s, the binding one",
            o.sampled_loop_kp,
            b + 1
        );
        for (i, m) in o.members.iter().enumerate() {
            out!(
                s,
                "    member {} {:<28} PM {:.2} … {:.2} deg over κ, {}",
                i + 1,
                m.name,
                m.pm_deg_min_over_kappa,
                m.pm_deg_max_over_kappa,
                if !m.stable {
                    "UNSTABLE"
                } else if m.robust {
                    "inside the band"
                } else {
                    "outside the band"
                }
            );
        }
    }
    for p in &c.phase_loss {
        out!(
            s,
            "  at {:<6} {:>8.2} Hz  controller {:+.3} dB, phase lost {:.3}° (delay {:.3}°), DAC hold {:.3}°, loop {:.3}°",
            p.at,
            p.f_hz,
            p.controller_gain_change_db,
            p.controller_phase_loss_deg,
            p.delay_phase_loss_deg,
            p.hold_phase_loss_deg,
            p.loop_phase_loss_deg
        );
    }
    out!(
        s,
        "  sampled-loop PM over κ     {:.2}–{:.2}° (continuous {:.2}–{:.2}°, band {}–{}°); fc {:.1} / {:.1} Hz",
        c.pm_deg_min_over_kappa,
        c.pm_deg_max_over_kappa,
        o.continuous_pm_deg.0,
        o.continuous_pm_deg.1,
        o.pm_band_deg.0,
        o.pm_band_deg.1,
        c.fc_hz.nominal,
        c.fc_hz.worst
    );
    if let Some(w) = &c.warning {
        out!(s, "warning: {w}");
    }
    if let Some(why) = &o.unsafe_reason {
        out!(
            s,
            "warning: written with --allow-outside-band although the controller is not safe: {why}"
        );
    }
    match o.lowest_fs_hz {
        Some(f) => {
            out!(
                s,
                "  lowest fs keeping the band {:.0} Hz (tolerance {}°)",
                f,
                c.pm_tolerance_deg
            );
        }
        None => {
            out!(
            s,
            "  lowest fs keeping the band none up to {} Hz (tolerance {}°): the continuous design is at the edge of its band; see --pm-tolerance-deg",
                resetshape::export::sampled_loop::FS_SEARCH_MAX_HZ,
                c.pm_tolerance_deg
            );
        }
    }
    s
}

/// A number of a JSON report as `{:.prec$}`, `–` when absent.
fn json_num(v: &serde_json::Value, prec: usize) -> String {
    v.as_f64()
        .map_or_else(|| "–".to_string(), |x| format!("{x:.prec$}"))
}

/// The model family of a hysteresis report (`prandtl_ishlinskii`) as a person reads it.
fn family_name(v: &serde_json::Value) -> &str {
    match v["model"].as_str() {
        Some("prandtl_ishlinskii") => "Prandtl–Ishlinskii",
        Some("bouc_wen") => "Bouc–Wen",
        Some(other) => other,
        None => "hysteresis",
    }
}

/// What `resetshape hysteresis fit` prints: the overall errors, one line per loop, and
/// where the model went (the play grid and the warnings go to standard error,
/// [`crate::hysteresis_fit::print_notes`]). `v` is the fit's JSON
/// ([`crate::hysteresis_fit::fit_command`]).
pub fn hysteresis_fit_text(v: &serde_json::Value) -> String {
    let mut o = String::new();
    out!(
        o,
        "{} fit ({} parameters): RMS error {} µm, largest {} µm (model − measured)",
        family_name(v),
        v["parameters"],
        json_num(&v["rms_error_um"], 4),
        json_num(&v["max_error_um"], 4)
    );
    out!(
        o,
        "{:<10} {:>8} {:>16} {:>9} {:>9} {:>7} {:>7}",
        "range",
        "samples",
        "peak-to-peak µm",
        "RMS µm",
        "max µm",
        "RMS %",
        "max %"
    );
    for l in v["loops"].as_array().into_iter().flatten() {
        out!(
            o,
            "{:<10} {:>8} {:>16} {:>9} {:>9} {:>7} {:>7}",
            l["range"].as_str().unwrap_or("–"),
            l["samples"].as_u64().unwrap_or(0),
            json_num(&l["peak_to_peak_um"], 3),
            json_num(&l["rms_error_um"], 4),
            json_num(&l["max_error_um"], 4),
            json_num(&l["rms_error_pct"], 2),
            json_num(&l["max_error_pct"], 2)
        );
    }
    match v["out_model"].as_str() {
        Some(p) => {
            out!(o, "model written to {p}");
        }
        None => {
            out!(o, "model not saved (--out MODEL.json saves it)");
        }
    }
    o
}

/// What `resetshape hysteresis gain` prints: gain and phase lag per amplitude, the slope
/// bounds, and the two κ̄. `v` is the gain's JSON ([`crate::hysteresis_fit::gain_command`]).
pub fn hysteresis_gain_text(v: &serde_json::Value) -> String {
    let mut o = String::new();
    let compensated = v["compensated"].as_bool() == Some(true);
    out!(
        o,
        "Equivalent gain of the {} model for u = offset + A·sin ωt{}",
        family_name(v),
        if compensated {
            ", behind its own inverse"
        } else {
            ""
        }
    );
    out!(
        o,
        "{:>10} {:>12} {:>14} {:>16} {:>16}",
        "A V",
        "gain µm/V",
        "phase lag deg",
        "slope min µm/V",
        "slope max µm/V"
    );
    let column = |key: &str| v[key].as_array().cloned().unwrap_or_default();
    let (gain, lag, lo, hi) = (
        column("gain_um_per_v"),
        column("phase_lag_deg"),
        column("slope_min_um_per_v"),
        column("slope_max_um_per_v"),
    );
    let at = |c: &[serde_json::Value], i: usize, prec: usize| {
        c.get(i).map_or("–".to_string(), |x| json_num(x, prec))
    };
    for (i, a) in column("amplitudes_v").iter().enumerate() {
        out!(
            o,
            "{:>10} {:>12} {:>14} {:>16} {:>16}",
            json_num(a, 4),
            at(&gain, i, 4),
            at(&lag, i, 2),
            at(&lo, i, 4),
            at(&hi, i, 4)
        );
    }
    out!(
        o,
        "κ̄ = max/min gain {}; from the slopes (largest / least over all amplitudes) {}",
        json_num(&v["kappa_max"], 4),
        json_num(&v["kappa_max_slope"], 4)
    );
    if let Some(g) = v["nominal_gain_um_per_v"].as_f64() {
        out!(o, "nominal gain of the inverse {g:.4} µm/V");
    }
    if let Some(r) = v["resolution_v"].as_f64() {
        out!(o, "the PI model resolves amplitudes from {r:.4} V");
    }
    o
}

/// What `resetshape hysteresis steps` prints: one line per travel and compensation, the
/// step metrics (`–` where undefined, with the reasons below) and κ̄ of the stage chain.
/// `loop_name`: the stepped loop as [`reset_loop_name`] names it.
pub fn hysteresis_steps_text(
    steps: &[crate::hysteresis_steps::HysteresisStep],
    loop_name: &str,
) -> String {
    let mut o = String::new();
    out!(
        o,
        "Step responses of the {loop_name} loop with the hysteretic stage (travel at the stage input)"
    );
    out!(
        o,
        "{:>8} {:<11} {:>12} {:>8} {:>8} {:>9} {:>9} {:>10} {:>6}",
        "travel V",
        "compensated",
        "reference µm",
        "secant κ",
        "OS %",
        "rise ms",
        "settle ms",
        "IAE",
        "resets"
    );
    let opt = |x: Option<f64>, k: f64| x.map_or("–".to_string(), |v| format!("{:.3}", v * k));
    let mut reasons: Vec<String> = Vec::new();
    for s in steps {
        let (r, m) = (&s.run, &s.run.metrics);
        out!(
            o,
            "{:>8.3} {:<11} {:>12.4} {:>8.4} {:>8} {:>9} {:>9} {:>10.3e} {:>6}",
            r.travel_v,
            if r.compensated { "yes" } else { "no" },
            r.reference_um,
            r.secant_kappa,
            opt(m.overshoot_pct, 1.0),
            opt(m.rise_time_s, 1e3),
            opt(m.settling_time_s, 1e3),
            m.iae,
            m.resets
        );
        for field in ["overshoot_pct", "rise_time_s", "settling_time_s"] {
            if let Some(why) = s.undefined.reason(field) {
                let line = format!("{field}: {why}");
                if !reasons.contains(&line) {
                    reasons.push(line);
                }
            }
        }
    }
    for c in [false, true] {
        if let Some(s) = steps.iter().find(|s| s.run.compensated == c) {
            out!(
                o,
                "κ̄ of the stage chain{}: {:.4}",
                if c { " behind its inverse" } else { "" },
                s.run.kappa_max
            );
        }
    }
    for r in reasons {
        out!(o, "–  {r}");
    }
    o
}

/// Why `export` refused (`why`: [`resetshape::export::sampled_loop::unsafe_reason`]), the
/// lowest rate that keeps the band, and the ways out.
pub fn export_refusal(
    why: &str,
    lowest_fs_hz: Option<f64>,
    for_target: bool,
    target_lowest_fs_hz: Option<f64>,
) -> String {
    let lowest = match lowest_fs_hz {
        Some(f) => format!(
            "the lowest sampling rate that keeps the band (same discretisation and delay) is {f:.0} Hz"
        ),
        None => format!(
            "no sampling rate up to {} Hz keeps the band with this KP",
            resetshape::export::sampled_loop::FS_SEARCH_MAX_HZ
        ),
    };
    let design = match (for_target, target_lowest_fs_hz) {
        (true, _) => String::new(),
        (false, Some(f)) => format!(
            "; the design is for the continuous loop: designed for the target (state it in \
             [implementation]: fs_hz, computational_delay, …) the band holds from {f:.0} Hz"
        ),
        (false, None) => "; the design is for the continuous loop, and no design for the target \
                          keeps the band either"
            .to_string(),
    };
    format!(
        "the controller is not safe to export: {why}; {lowest}{design}. Nothing was written; \
         --allow-outside-band writes it anyway"
    )
}

/// Tustin without pre-warping, as the user asked (`prewarp_hz = 0`).
pub const PLAIN_TUSTIN_TEXT: &str =
    "plain Tustin: no pre-warping (prewarp_hz = 0 / --prewarp-hz 0); a notch moves off its frequency";

/// The line that says Tustin was pre-warped by default, at `f_hz`; `0` turns it off.
pub fn default_prewarp_text(f_hz: f64) -> String {
    format!(
        "Tustin pre-warped at {f_hz:.1} Hz, the controller's most lightly damped pair (ζ < {}), by default; --prewarp-hz or prewarp_hz sets another (0: plain Tustin)",
        resetshape::simulation::prewarp::PREWARP_DAMPING
    )
}

/// Which parts of a shaped CgLp on measured data came from the fitted model: `shape searched
/// on the fitted model (order 6, error 0.31 % at cglp fc(1) 282.1 Hz, …); KP and margins on
/// the data`.
pub fn shape_from_fit_text(f: &crate::design::ShapeFromFit) -> String {
    use resetshape::design::tuning::KpOnDataReport;
    let at: Vec<String> = f
        .error_at_fc
        .iter()
        .map(|e| format!("{:.2} % at {} {:.1} Hz", e.error_pct, e.at, e.fc_hz))
        .collect();
    let fit = if at.is_empty() {
        format!("order {}", f.fit_order)
    } else {
        format!("order {}, error {}", f.fit_order, at.join(", "))
    };
    match &f.kp {
        KpOnDataReport::Fit => format!(
            "shape and KP from the fitted model ({fit}); margins on the data, which keep the band at that KP"
        ),
        KpOnDataReport::Data { kp_fit, change_pct } => format!(
            "shape searched on the fitted model ({fit}); KP and margins on the data (the fit's KP {kp_fit:.5} leaves the data's band: KP {change_pct:+.3} %, the nearest the data admit)"
        ),
        KpOnDataReport::NotRobustOnData => format!(
            "shape and KP from the fitted model ({fit}); margins on the data: not robust on the data (no KP within ±{:.0} % of the fit's keeps the data's band)",
            100.0 * resetshape::design::tuning::KP_SCAN_RANGE
        ),
    }
}

/// One line saying that a method used the model fitted to a measured plant, and how well
/// it fits: `plant model: fitted to stage.csv, order 3, RMS error 0.99 % (max 3.1 %); at linear fc(1) 220 Hz 0.8 %, …`.
pub fn plant_model_line(m: &resetshape::lti::vector_fit::ModelUse) -> String {
    let mut s = format!(
        "plant model: fitted to {} (vector fitting), order {}, RMS error {:.2} % (max {:.2} %)",
        m.block, m.order, m.rms_error_pct, m.max_error_pct
    );
    if m.delay_s > 0.0 {
        s.push_str(&format!(
            ", input delay {} s",
            resetshape::error::short(m.delay_s)
        ));
    }
    if !m.error_at_fc.is_empty() {
        let at: Vec<String> = m
            .error_at_fc
            .iter()
            .map(|e| format!("{} {:.1} Hz {:.2} %", e.at, e.fc_hz, e.error_pct))
            .collect();
        s.push_str(&format!("; error at {}", at.join(", ")));
    }
    s.push_str("; the time-domain and LMI results use it, the frequency-domain ones the data");
    s
}
