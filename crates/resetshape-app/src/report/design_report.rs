//! The design report of `resetshape design --report DIR`: the paper's Table 1 and 2 for the
//! user's configuration, the tool's tuned CgLp beside the configured one, and the figures
//! (open-loop Bode, SIDF sensitivities, pseudo-sensitivity, robustness over κ). Every
//! closed-loop curve is computed once ([`loop_curves`]) and rendered by the figures.

use crate::config::{AnalysisSpec, BlockSpec, Config, Problem};
use crate::design::{Assessed, CglpDesign, DesignReport, ResetDesign};
use crate::report::figure::{
    Band, Figure, LineStyle, Marker, Panel, Quantity, RefLine, Series, SERIES_WIDTH,
};
use crate::report::figures::bode_open_loop_figure;
use crate::report::html::{Report, Section, Table};
use resetshape::closed_loop::block::{Block, Chain};
use resetshape::closed_loop::pseudo_sensitivity::{
    closed_loop, closed_loop_at_gains, HarmonicSettings,
};
use resetshape::design::proposition1::{Ends, KappaSweep, Requirements};
use resetshape::error::Result;
use resetshape::lti::frequency::FrequencyGrid;
use resetshape::reset::hosidf::Workspace;
use resetshape::stability::summary::StabilitySummary;

/// The band of the report's figures on a model plant without `[analysis] f_min_hz /
/// f_max_hz`: 1 Hz … 10 kHz (Hz).
pub const MODEL_PLOT_BAND_HZ: (f64, f64) = (1.0, 1e4);

/// The band of the report's figures (Hz): the analysis range where it was chosen — by
/// `[analysis] f_min_hz` / `f_max_hz` (`spec`) or by measured FRF data, which is not
/// extrapolated — and [`MODEL_PLOT_BAND_HZ`] at the other ends.
pub fn plot_band_hz(problem: &Problem, spec: &AnalysisSpec) -> (f64, f64) {
    let measured = has_measured_blocks(problem);
    let (a_lo, a_hi) = (problem.analysis.f_min_hz(), problem.analysis.f_max_hz());
    let (d_lo, d_hi) = MODEL_PLOT_BAND_HZ;
    let lo = if measured || spec.f_min_hz.is_some() {
        a_lo
    } else {
        d_lo.max(a_lo)
    };
    let hi = if measured || spec.f_max_hz.is_some() {
        a_hi
    } else {
        d_hi.min(a_hi)
    };
    // One end set beyond the other's default: the analysis range as it is.
    if lo < hi {
        (lo, hi)
    } else {
        (a_lo, a_hi)
    }
}

/// Frequency grid of the report's figures: `points` over [`plot_band_hz`].
///
/// # Errors
/// A band that leaves no grid.
pub fn plot_grid(problem: &Problem, spec: &AnalysisSpec, points: usize) -> Result<FrequencyGrid> {
    let (lo, hi) = plot_band_hz(problem, spec);
    FrequencyGrid::log_hz(lo, hi, points)
}

/// The configuration a report echoes: where it came from and its TOML text as given.
#[derive(Debug, Clone, Copy)]
pub struct ConfigEcho<'a> {
    /// The file's path, or the name of a built-in configuration.
    pub origin: &'a str,
    pub text: &'a str,
}

fn f2(x: f64) -> String {
    format!("{x:.2}")
}

fn pct(a: f64, b: f64) -> String {
    format!("{:+.1} %", 100.0 * (a / b - 1.0))
}

fn db(x: f64) -> f64 {
    20.0 * x.log10()
}

/// The loops a report compares; each has its labels and colour in every table and figure.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Role {
    RobustLinear,
    /// The configured CgLp (`[cglp]`).
    Cglp,
    /// The tool's own tuned CgLp beside a configured one.
    CglpTuned,
    /// The general reset loop (`[reset]`).
    Reset,
    NonrobustLinear,
}

impl Role {
    const ALL: [Role; 5] = [
        Role::RobustLinear,
        Role::Cglp,
        Role::CglpTuned,
        Role::Reset,
        Role::NonrobustLinear,
    ];

    /// Column heading in Table 2 (and legend of the robustness figure).
    fn table_label(self) -> &'static str {
        match self {
            Role::RobustLinear => "robust linear (Prop. 1)",
            Role::Cglp => "CgLp (configured)",
            Role::CglpTuned => "CgLp tuned by resetshape (exact)",
            Role::Reset => "reset loop [reset]",
            Role::NonrobustLinear => "non-robust linear, same fc(1)",
        }
    }

    /// Legend name in the frequency-domain figures.
    fn curve_label(self) -> &'static str {
        match self {
            Role::RobustLinear => "robust linear",
            Role::Cglp => "CgLp",
            Role::CglpTuned => "CgLp tuned",
            Role::Reset => "reset loop",
            Role::NonrobustLinear => "non-robust linear",
        }
    }

    /// The controller's name in the time-domain comparison.
    fn controller(self) -> &'static str {
        match self {
            Role::RobustLinear => "robust_linear",
            Role::Cglp => "cglp",
            Role::CglpTuned => "cglp_tuned",
            Role::Reset => "reset",
            Role::NonrobustLinear => "nonrobust_linear",
        }
    }

    /// Stroke width of the role's curves: narrower in Table 2's column order, so a loop
    /// drawn over an earlier one that it equals leaves the earlier one visible.
    fn width(self) -> f64 {
        match self {
            Role::RobustLinear => 3.6,
            Role::Cglp | Role::Reset => 2.6,
            Role::CglpTuned => 1.7,
            Role::NonrobustLinear => 1.1,
        }
    }

    fn color(self) -> usize {
        match self {
            Role::RobustLinear => 0,
            Role::Cglp | Role::Reset => 1,
            Role::CglpTuned => 2,
            Role::NonrobustLinear => 3,
        }
    }
}

/// One design of the report: its role, its κ sweep, its CgLp parameters (if any) and gain.
struct Design<'a> {
    role: Role,
    sweep: &'a KappaSweep,
    cglp: Option<&'a CglpDesign>,
    /// The `[reset]` loop's design (role [`Role::Reset`]).
    reset: Option<&'a ResetDesign>,
    stability: Option<&'a StabilitySummary>,
}

impl Design<'_> {
    /// Column heading: the role's, or the shaped CgLp's when it has a trigger filter.
    fn label(&self) -> &'static str {
        match self.cglp {
            Some(c) if self.role == Role::Cglp => match (c.params.shaping(), &c.constraints) {
                (Some(_), Some(_)) => "CgLp + trigger filter C_s, tuned",
                (Some(_), None) => "CgLp + trigger filter C_s (configured)",
                // a shaped tuning that found no filter worth its constraints
                (None, Some(_)) => "CgLp tuned with the two-resets and certificate constraints",
                (None, None) => self.role.table_label(),
            },
            _ => self.role.table_label(),
        }
    }
}

/// The report's designs in Table 2's column order.
fn designs<'a>(r: &'a DesignReport, tuned: Option<&'a Assessed<CglpDesign>>) -> Vec<Design<'a>> {
    let mut v = vec![Design {
        role: Role::RobustLinear,
        sweep: &r.linear.sweep,
        cglp: None,
        reset: None,
        stability: r.linear.stability.as_ref(),
    }];
    if let Some(c) = &r.cglp {
        v.push(Design {
            role: Role::Cglp,
            sweep: &c.sweep,
            cglp: Some(c),
            reset: None,
            stability: c.stability.as_ref(),
        });
    }
    if let Some(c) = &r.reset {
        v.push(Design {
            role: Role::Reset,
            sweep: &c.sweep,
            cglp: None,
            reset: Some(c),
            stability: c.stability.as_ref(),
        });
    }
    if let Some(t) = tuned {
        v.push(Design {
            role: Role::CglpTuned,
            sweep: &t.sweep,
            cglp: Some(t),
            reset: None,
            stability: t.stability.as_ref(),
        });
    }
    if let Some(n) = &r.nonrobust_linear {
        v.push(Design {
            role: Role::NonrobustLinear,
            sweep: n,
            cglp: None,
            reset: None,
            stability: n.stability.as_ref(),
        });
    }
    v
}

/// Builds the report. `tuned` is the tool's own tuned CgLp shown beside the configured one;
/// `config` is echoed at the end with the tool's version.
pub fn build(
    cfg: &Config,
    problem: &Problem,
    r: &DesignReport,
    tuned: Option<&Assessed<CglpDesign>>,
    config: &ConfigEcho<'_>,
) -> Result<Report> {
    let req = &problem.requirements;
    let shape = problem.linear_shape();
    let grid = plot_grid(problem, &cfg.analysis, 600)?;
    let coarse = plot_grid(problem, &cfg.analysis, 60)?;
    let designs = designs(r, tuned);
    let mut t2 = table2(&designs);
    let settings = HarmonicSettings::default();
    let curves = loop_curves(&designs, &shape, req, &grid, &settings)?;

    let mut figures = vec![
        bode_open_loop_figure(&shape, &r.linear, req, &grid)?,
        sensitivity_figure(&curves, req, &grid),
    ];
    figures.extend(crate::report::figures::plant_fit_figure(&problem.plant));
    let mut gaps = Vec::new();
    if let Some(cc) = curves
        .iter()
        .find(|c| matches!(c.role, Role::Cglp | Role::Reset))
    {
        figures.push(pseudo_sensitivity_figure(
            cc, req, &grid, &coarse, &settings, &mut gaps,
        )?);
        figures.extend(hosidf_figure(cc, &grid)?);
    }
    figures.extend(hysteresis_figures(problem)?);
    figures.push(robustness_figure(&designs, req));
    let td = time_domain(problem, r, tuned, &designs)?;
    t2.rows.extend(td.overshoot_row);
    figures.extend(td.figures);

    let mut notes = vec![
        "Phase margins are checked on a dense κ grid, not only at κ = 1 and κ̄. \
         The mean bandwidth f̄c is the mean of fc(κ) over [1, κ̄] (the paper's eq. 4 \
         divides by fc(κ̄) − fc(1), which is not a frequency)."
            .to_string(),
    ];
    notes.extend(td.note);
    notes.extend(gaps);
    if let (Some(c), None, Some(d)) = (&r.complex_order, &r.cglp, &r.reset) {
        notes.push(format!(
            "Theorem 1: the best robust ideal complex-order element found with γ̃ ≥ 0.3 \
             (γ̃ = {:.3}, f̃r = {:.1} Hz) allows fc = {:.1} / {:.1} Hz, mean {:.1} Hz. It shapes \
             only the phase, so it is not an upper bound for the {} loop of [reset], whose \
             resets change the gain too.",
            c.best.gamma,
            c.best.fr_hz,
            c.best.fc_hz.nominal,
            c.best.fc_hz.worst,
            c.best.fc_mean_hz,
            crate::text::reset_element_name(d.params.element)
        ));
    } else if let Some(c) = &r.complex_order {
        notes.push(format!(
            "Theorem 1: the best robust ideal complex-order element found with γ̃ ≥ 0.3 \
             (γ̃ = {:.3}, f̃r = {:.1} Hz) allows fc = {:.1} / {:.1} Hz, mean {:.1} Hz. Without \
             the CgLp's lead it shapes only the phase, so it is not an upper bound for a CgLp.",
            c.best.gamma, c.best.fr_hz, c.best.fc_hz.nominal, c.best.fc_hz.worst, c.best.fc_mean_hz
        ));
    }
    let (lo, hi) = plot_band_hz(problem, &cfg.analysis);
    notes.push(format!(
        "The figures over frequency span {lo} … {hi} Hz: {}.",
        band_reason(problem, &cfg.analysis)
    ));
    let mut stability_notes = vec![
        "The verdicts of the design JSON's `stability` at every κ of the grid: base-linear \
         stability (closed-loop poles of a model, the Nyquist test on measured data), the \
         frequency-domain H_β certificate (θ_N, first-order reset elements), the H_β LMI \
         (models, at three κ), and σ₂ at κ = 1."
            .to_string(),
    ];
    let mut stability_figures = Vec::new();
    stability_figures.extend(stability_figure(&designs));
    let resets = resets_per_period_figure(&curves, req, &coarse, &settings);
    stability_figures.extend(resets.figure);
    stability_figures.extend(df_prediction_figure(&designs));
    stability_notes.extend(resets.note);
    Ok(Report {
        title: "resetshape — robust reset control design".into(),
        sections: vec![
            Section {
                heading: "Plant and requirements".into(),
                paragraphs: vec![],
                preformatted: vec![],
                tables: vec![table1(cfg, problem)],
                figures: vec![],
            },
            Section {
                heading: "Designs".into(),
                paragraphs: notes,
                preformatted: vec![],
                tables: std::iter::once(t2).chain(td.table).collect(),
                figures,
            },
            Section {
                heading: "Stability over κ".into(),
                paragraphs: stability_notes,
                preformatted: vec![],
                tables: vec![stability_table(&designs)],
                figures: stability_figures,
            },
            Section {
                heading: "Configuration".into(),
                paragraphs: vec![format!(
                    "Written by resetshape {} from {}:",
                    env!("CARGO_PKG_VERSION"),
                    config.origin
                )],
                preformatted: vec![config.text.to_string()],
                tables: vec![],
                figures: vec![],
            },
        ],
    })
}

/// The report's frequency-domain figures alone — the open loop's Bode plot, the SIDF
/// sensitivities, the configured CgLp's pseudo-sensitivity and HOSIDFs, and PM and fc over
/// κ — at `points` frequencies: what the designer (`resetshape serve`) redraws on every
/// change before [`build`]'s time-domain and stability parts arrive.
///
/// # Errors
/// As [`build`].
pub fn frequency_figures(
    cfg: &Config,
    problem: &Problem,
    r: &DesignReport,
    points: usize,
) -> Result<Vec<Figure>> {
    Ok(frequency_figures_and_curves(cfg, problem, r, points)?.0)
}

/// [`frequency_figures`] and the loop curves they were drawn from.
fn frequency_figures_and_curves(
    cfg: &Config,
    problem: &Problem,
    r: &DesignReport,
    points: usize,
) -> Result<(Vec<Figure>, Vec<LoopCurves>)> {
    let req = &problem.requirements;
    let shape = problem.linear_shape();
    let grid = plot_grid(problem, &cfg.analysis, points)?;
    let designs = designs(r, None);
    let settings = HarmonicSettings::default();
    let curves = loop_curves(&designs, &shape, req, &grid, &settings)?;
    let mut figures = vec![
        bode_open_loop_figure(&shape, &r.linear, req, &grid)?,
        sensitivity_figure(&curves, req, &grid),
    ];
    if let Some(cc) = curves
        .iter()
        .find(|c| matches!(c.role, Role::Cglp | Role::Reset))
    {
        figures.push(hosidf_sensitivity_figure(cc, &grid));
    }
    figures.push(robustness_figure(&designs, req));
    Ok((figures, curves))
}

/// What the designer's page draws on every change ([`page_figures`]).
pub struct PageFigures {
    pub figures: Vec<Figure>,
    /// The smallest two-resets margin of the configured reset loop (CgLp or `[reset]`)
    /// over the report's coarse grid at κ = 1 and κ̄: positive, two resets per period at
    /// every frequency of the resets-per-period figure. `None` without a reset loop or
    /// without any orbit.
    pub two_resets_margin_min: Option<f64>,
}

/// The designer's frequency-domain figures (`resetshape serve`): [`frequency_figures`] at
/// `points` frequencies and the report's resets-per-period figure on its coarse grid (the
/// page adds the step and sine responses, [`time_response_figures`]).
///
/// # Errors
/// As [`build`].
pub fn page_figures(
    cfg: &Config,
    problem: &Problem,
    r: &DesignReport,
    points: usize,
) -> Result<PageFigures> {
    let req = &problem.requirements;
    let coarse = plot_grid(problem, &cfg.analysis, 60)?;
    let settings = HarmonicSettings::default();
    let (mut figures, curves) = frequency_figures_and_curves(cfg, problem, r, points)?;
    let resets = resets_per_period_figure(&curves, req, &coarse, &settings);
    let two_resets_margin_min = resets.margin_min;
    figures.extend(resets.figure);
    Ok(PageFigures {
        figures,
        two_resets_margin_min,
    })
}

/// The configured CgLp's |𝒮1| and |𝒮∞| from the describing functions alone (no exact
/// steady state, which [`build`]'s pseudo-sensitivity figure adds), at κ = 1 and κ̄.
fn hosidf_sensitivity_figure(cc: &LoopCurves, grid: &FrequencyGrid) -> Figure {
    let f = grid.f_hz();
    let mut panel = Panel::new(format!("{} |S| (dB)", cc.name), Quantity::Decibel);
    for (i, k) in cc.at.iter().enumerate() {
        let style = kappa_style(i);
        panel.series.push(
            Series::new(format!("|S1|, κ = {}", k.kappa), f.clone(), k.s1.clone())
                .style(style)
                .color(cc.role.color())
                .width(kappa_width(i, UNDER_WIDTH)),
        );
        panel.series.push(
            Series::new(format!("|S∞|, κ = {}", k.kappa), f.clone(), k.sinf.clone())
                .style(style)
                .color(Role::NonrobustLinear.color())
                .width(kappa_width(i, SERIES_WIDTH)),
        );
    }
    let mut fig = Figure::new(
        "s1-sinf",
        format!(
            "{}: SIDF sensitivity |S1| and pseudo-sensitivity |S∞| (HOSIDF, 21 harmonics)",
            cc.name
        ),
        "frequency (Hz)",
        true,
    );
    fig.panels = vec![panel];
    fig
}

/// Whether the loop has measured FRF blocks (which are not extrapolated).
fn has_measured_blocks(problem: &Problem) -> bool {
    problem
        .plant
        .blocks
        .iter()
        .chain(&problem.linear.blocks)
        .any(|b| matches!(b, Block::Measured(_)))
}

/// Why the figures span the band they do ([`plot_band_hz`]).
fn band_reason(problem: &Problem, spec: &AnalysisSpec) -> &'static str {
    let set = spec.f_min_hz.is_some() || spec.f_max_hz.is_some();
    match (set, has_measured_blocks(problem)) {
        (true, true) => "[analysis] f_min_hz / f_max_hz where set, the FRF data's range elsewhere",
        (true, false) => "[analysis] f_min_hz / f_max_hz where set, 1 Hz … 10 kHz elsewhere",
        (false, true) => "the range of the measured FRF data (it is not extrapolated)",
        (false, false) => "the report's band for a model plant",
    }
}

/// Closed-loop curves (dB) of one loop at one κ on the report's plot grid.
struct KappaCurves {
    kappa: f64,
    l1: Vec<f64>,
    s1: Vec<f64>,
    t1: Vec<f64>,
    sinf: Vec<f64>,
    tinf: Vec<f64>,
}

/// The curves of one loop at κ = 1 and κ̄, computed once for every figure.
struct LoopCurves {
    role: Role,
    /// The loop's reset part as titles name it: `CgLp`, or a `[reset]` loop's element
    /// (`Clegg`, `SORE`, …, [`crate::text::reset_element_name`]).
    name: &'static str,
    chain: Chain,
    kp: f64,
    at: [KappaCurves; 2],
}

/// The HOSIDF closed loop ([`closed_loop`]) of every design on `grid` at κ = 1 and κ̄.
fn loop_curves(
    designs: &[Design<'_>],
    shape: &Chain,
    req: &Requirements,
    grid: &FrequencyGrid,
    settings: &HarmonicSettings,
) -> Result<Vec<LoopCurves>> {
    use rayon::prelude::*;
    let mut out = Vec::new();
    for d in designs {
        let chain = match (d.cglp, d.reset) {
            (Some(c), _) => c.chain(shape)?,
            (None, Some(r)) => r.controller.chain().then(shape),
            (None, None) => shape.clone(),
        };
        let kappas = [1.0, req.kappa_max()];
        let gains = kappas.map(|kappa| d.sweep.kp * kappa);
        // Each frequency on its own (a workspace per thread), both κ at once (κ is a
        // gain: the chain and the reset element are evaluated once per frequency): the
        // same numbers as a serial loop per κ, in less time.
        let points = grid
            .omega()
            .par_iter()
            .map_init(Workspace::default, |ws, &w| {
                closed_loop_at_gains(&chain, &gains, w, settings, ws)
            })
            .collect::<Result<Vec<_>>>()?;
        let mut at = Vec::new();
        for (i, kappa) in kappas.into_iter().enumerate() {
            let mut k = KappaCurves {
                kappa,
                l1: Vec::new(),
                s1: Vec::new(),
                t1: Vec::new(),
                sinf: Vec::new(),
                tinf: Vec::new(),
            };
            for p in points.iter().map(|at_w| &at_w[i]) {
                k.l1.push(db(p.l1.norm()));
                k.s1.push(db(p.s1.norm()));
                k.t1.push(db(p.t1.norm()));
                k.sinf.push(db(p.sinf_abs));
                k.tinf.push(db(p.tinf_abs));
            }
            at.push(k);
        }
        let at: [KappaCurves; 2] = at
            .try_into()
            .map_err(|_| resetshape::error::Error::Numerics("two κ values expected".into()))?;
        out.push(LoopCurves {
            role: d.role,
            name: match d.reset {
                Some(r) => crate::text::reset_element_name(r.params.element),
                None => "CgLp",
            },
            chain,
            kp: d.sweep.kp,
            at,
        });
    }
    Ok(out)
}

/// Stroke width (px) of a curve that another is drawn on: it shows on both sides of it.
const UNDER_WIDTH: f64 = 4.0;
/// Stroke width (px) of the exact steady state's thin line between its markers.
const EXACT_WIDTH: f64 = 0.8;

/// Stroke width of a curve at κ = 1 (`i` = 0, `base`) and κ̄ (a third narrower: drawn
/// after it, it leaves the κ = 1 curve visible where the two agree).
fn kappa_width(i: usize, base: f64) -> f64 {
    if i == 0 {
        base
    } else {
        base / 1.5
    }
}

/// Line style of the curves at κ = 1 (solid) and κ̄ (dashed).
fn kappa_style(i: usize) -> LineStyle {
    if i == 0 {
        LineStyle::Solid
    } else {
        LineStyle::Dashed
    }
}

/// SIDF open loop, sensitivity and complementary sensitivity of every loop, with κ bands.
fn sensitivity_figure(curves: &[LoopCurves], req: &Requirements, grid: &FrequencyGrid) -> Figure {
    let f = grid.f_hz();
    let mut s_panel = Panel::new("|S1| (dB)", Quantity::Decibel);
    let mut t_panel = Panel::new("|T1| (dB)", Quantity::Decibel);
    t_panel.hlines = vec![
        RefLine::new("+1 dB", 1.0, LineStyle::Dotted, 7),
        RefLine::new("−1 dB", -1.0, LineStyle::Dotted, 7),
    ];
    let mut l_panel = Panel::new("|L1| (dB)", Quantity::Decibel);
    l_panel.hlines = vec![RefLine::new("0 dB", 0.0, LineStyle::Solid, 7)];
    for c in curves {
        let (name, color, width) = (c.role.curve_label(), c.role.color(), c.role.width());
        for (i, k) in c.at.iter().enumerate() {
            let style = kappa_style(i);
            let label = format!("{name}, κ = {}", k.kappa);
            for (panel, y) in [
                (&mut l_panel, &k.l1),
                (&mut s_panel, &k.s1),
                (&mut t_panel, &k.t1),
            ] {
                panel.series.push(
                    Series::new(&label, f.clone(), y.clone())
                        .style(style)
                        .color(color)
                        .width(kappa_width(i, width)),
                );
            }
        }
        let band = |curve: fn(&KappaCurves) -> &Vec<f64>| Band {
            label: format!("{name}: κ ∈ [1, {}]", req.kappa_max()),
            x: f.clone(),
            y_lo: curve(&c.at[0]).clone(),
            y_hi: curve(&c.at[1]).clone(),
            color,
        };
        l_panel.bands.push(band(|k| &k.l1));
        s_panel.bands.push(band(|k| &k.s1));
        t_panel.bands.push(band(|k| &k.t1));
    }
    let mut sens = Figure::new(
        "sensitivity",
        "SIDF open loop, sensitivity and complementary sensitivity (band: κ ∈ [1, κ̄])",
        "frequency (Hz)",
        true,
    );
    sens.panels = vec![l_panel, s_panel, t_panel];
    sens
}

/// The configured CgLp's |𝒮∞| and |𝒮1| with the exact periodic steady state (two resets
/// per period) on a coarser grid, computed in parallel: the reference the HOSIDF
/// approximation is judged against. The second panel shows both relative to the SIDF
/// |𝒮1| (the paper's "almost the same" claim).
fn pseudo_sensitivity_figure(
    cc: &LoopCurves,
    req: &Requirements,
    grid: &FrequencyGrid,
    coarse: &FrequencyGrid,
    settings: &HarmonicSettings,
    notes: &mut Vec<String>,
) -> Result<Figure> {
    use rayon::prelude::*;
    let f = grid.f_hz();
    let mut p_panel = Panel::new(format!("{} |S| (dB)", cc.name), Quantity::Decibel);
    // |S∞| lies on |S1| where the higher harmonics are small: |S1| wide underneath,
    // |S∞| narrow on top, the exact peaks as markers on the coarse grid.
    for (i, k) in cc.at.iter().enumerate() {
        let style = kappa_style(i);
        p_panel.series.push(
            Series::new(format!("|S1|, κ = {}", k.kappa), f.clone(), k.s1.clone())
                .style(style)
                .color(1)
                .width(kappa_width(i, UNDER_WIDTH)),
        );
        p_panel.series.push(
            Series::new(format!("|S∞|, κ = {}", k.kappa), f.clone(), k.sinf.clone())
                .style(style)
                .color(4)
                .width(kappa_width(i, SERIES_WIDTH)),
        );
    }
    let mut ratio_panel = Panel::new("relative to |S1| (dB)", Quantity::Decibel);
    let chain = &cc.chain;
    let mut exact_ratios = Vec::new();
    for (i, kappa) in [1.0, req.kappa_max()].into_iter().enumerate() {
        let style = kappa_style(i);
        let k = cc.kp * kappa;
        // Where the exact two-resets steady state (or the HOSIDF point) does not exist the
        // curve has a gap; the report says where and why.
        let solved: Vec<Result<(f64, f64, f64)>> = coarse
            .omega()
            .par_iter()
            .map(|&w| {
                let a = closed_loop(chain, k, w, settings, &mut Workspace::default())?;
                let e = resetshape::closed_loop::steady_state::closed_loop_exact_chain(
                    chain, k, w, settings,
                )?;
                Ok((
                    db(e.sinf_abs),
                    db(a.sinf_abs / a.s1.norm()),
                    db(e.sinf_abs / a.s1.norm()),
                ))
            })
            .collect();
        let missing: Vec<(f64, String)> = coarse
            .f_hz()
            .into_iter()
            .zip(&solved)
            .filter_map(|(f, r)| r.as_ref().err().map(|e| (f, e.to_string())))
            .collect();
        if let (Some((f_lo, why)), Some((f_hi, _))) = (missing.first(), missing.last()) {
            notes.push(format!(
                "The exact peak error of the {} at κ = {kappa} is left out at {} of {} \
                 frequencies between {f_lo:.1} and {f_hi:.1} Hz: {why}",
                cc.name,
                missing.len(),
                solved.len()
            ));
        }
        let pts: Vec<(f64, f64, f64)> = solved
            .into_iter()
            .map(|r| r.unwrap_or((f64::NAN, f64::NAN, f64::NAN)))
            .collect();
        let fc = coarse.f_hz();
        let marker = if i == 0 {
            Marker::Circle
        } else {
            Marker::Square
        };
        let exact: Vec<f64> = pts.iter().map(|p| p.0).collect();
        let exact_ratio: Vec<f64> = pts.iter().map(|p| p.2).collect();
        // Where the exact steady state exists nowhere (a measured plant has no state-space
        // model) there is no exact curve to draw or name; the note says why.
        let exists = exact.iter().any(|v| v.is_finite());
        if exists {
            p_panel.series.push(
                Series::new(format!("exact peak |e|/A, κ = {kappa}"), fc.clone(), exact)
                    .style(style)
                    .color(2)
                    .width(EXACT_WIDTH)
                    .marker(marker),
            );
        }
        ratio_panel.series.push(
            Series::new(
                format!("|S∞|/|S1|, κ = {kappa}"),
                fc.clone(),
                pts.iter().map(|p| p.1).collect(),
            )
            .style(style)
            .color(4)
            .width(kappa_width(i, UNDER_WIDTH)),
        );
        if exists {
            exact_ratios.push(
                Series::new(format!("exact/|S1|, κ = {kappa}"), fc, exact_ratio)
                    .style(style)
                    .color(2)
                    .width(EXACT_WIDTH)
                    .marker(marker),
            );
        }
    }
    // The exact points over both HOSIDF ratios.
    ratio_panel.series.extend(exact_ratios);
    ratio_panel.hlines = vec![
        RefLine::new("±1 dB", 1.0, LineStyle::Dotted, 7),
        RefLine::new("", -1.0, LineStyle::Dotted, 7),
    ];
    let mut ps = Figure::new(
        "pseudo-sensitivity",
        format!(
            "{}: |S∞| ({} harmonics), SIDF |S1|, exact peak error",
            cc.name, settings.max_harmonic
        ),
        "frequency (Hz)",
        true,
    );
    ps.panels = vec![p_panel, ratio_panel];
    Ok(ps)
}

/// HOSIDF validation (the paper's Fig. 5): open-loop harmonics
/// `𝓛n(ω) = KP·κ·Hn(ω)·post(jnω)` and the complementary pseudo-sensitivity of the
/// configured CgLp. `None` when its chain has no reset element.
fn hosidf_figure(cc: &LoopCurves, grid: &FrequencyGrid) -> Result<Option<Figure>> {
    let f = grid.f_hz();
    let chain = &cc.chain;
    let Some((pre, reset, post)) = chain.split_at_reset()? else {
        return Ok(None);
    };
    let mut ln_panel = Panel::new("|𝓛n| (dB), κ = 1".replace('𝓛', "L"), Quantity::Decibel);
    let mut tp = Panel::new(format!("{} |T| (dB)", cc.name), Quantity::Decibel);
    for (k, n) in [1usize, 3, 5, 7].iter().enumerate() {
        let mut v = Vec::new();
        for &w in grid.omega() {
            let h = match chain.reset_trigger() {
                Some(cs) => resetshape::reset::shaped::hosidf_with_trigger(
                    reset,
                    w,
                    cs.response(w).arg(),
                    *n,
                )?[*n - 1],
                None => reset.hosidf(w, *n)?,
            };
            v.push(db((cc.kp
                * pre.response(w).norm()
                * (h * post.response(*n as f64 * w)).norm())
            .max(1e-300)));
        }
        ln_panel
            .series
            .push(Series::new(format!("n = {n}"), f.clone(), v).color(k));
    }
    for (i, k) in cc.at.iter().enumerate() {
        let style = kappa_style(i);
        // |T∞| lies on |T1| below the cross-over: |T1| wide underneath.
        tp.series.push(
            Series::new(format!("|T1|, κ = {}", k.kappa), f.clone(), k.t1.clone())
                .style(style)
                .color(1)
                .width(kappa_width(i, UNDER_WIDTH)),
        );
        tp.series.push(
            Series::new(format!("|T∞|, κ = {}", k.kappa), f.clone(), k.tinf.clone())
                .style(style)
                .color(4)
                .width(kappa_width(i, SERIES_WIDTH)),
        );
    }
    let mut fig = Figure::new(
        "hosidf",
        format!(
            "{} HOSIDF: open-loop harmonics and complementary pseudo-sensitivity",
            cc.name
        ),
        "frequency (Hz)",
        true,
    );
    fig.panels = vec![ln_panel, tp];
    Ok(Some(fig))
}

/// Table 1: the plant and the requirements.
fn table1(cfg: &Config, problem: &Problem) -> Table {
    let req = &problem.requirements;
    let mut t1 = Table {
        caption: "plant and requirements (paper Table 1)".into(),
        header: vec!["parameter".into(), "value".into(), "unit".into()],
        rows: Vec::new(),
    };
    if let BlockSpec::Piezo(p) = &cfg.plant {
        for (n, v, u) in [
            ("Ke", p.ke, ""),
            ("fe", p.fe_hz, "Hz"),
            ("Km", p.km, "µm/V"),
            ("fm", p.fm_hz, "Hz"),
            ("ξm", p.zeta_m, ""),
        ] {
            t1.rows.push(vec![n.into(), format!("{v}"), u.into()]);
        }
    } else {
        t1.rows.push(vec![
            "plant".into(),
            format!("{} block(s)", problem.plant.blocks.len()),
            "".into(),
        ]);
    }
    t1.rows
        .push(vec!["κ̄".into(), format!("{}", req.kappa_max()), "".into()]);
    t1.rows.push(vec![
        "φm".into(),
        format!("{}", req.pm_min_deg()),
        "deg".into(),
    ]);
    t1.rows.push(vec![
        "φM".into(),
        format!("{}", req.pm_max_deg()),
        "deg".into(),
    ]);
    t1
}

/// Table 2: control parameters and outcomes per design (the overshoot row is added by
/// the time domain).
fn table2(designs: &[Design<'_>]) -> Table {
    let mut t2 = Table {
        caption: "control parameters and outcomes, PM over the whole κ grid (paper Table 2)".into(),
        header: std::iter::once("".to_string())
            .chain(designs.iter().map(|d| d.label().to_string()))
            .collect(),
        rows: Vec::new(),
    };
    let lin_fc = designs[0].sweep.fc_hz;
    type Cell = fn(&KappaSweep, Option<&CglpDesign>, &Ends) -> String;
    let rows: Vec<(&str, Cell)> = vec![
        ("fr (Hz)", |_, c, _| {
            c.map_or("–".into(), |c| format!("{:.1}", c.params.fr_hz()))
        }),
        ("ff (Hz)", |_, c, _| {
            c.map_or("–".into(), |c| format!("{:.1}", c.params.ff_hz()))
        }),
        ("γ, α", |_, c, _| {
            c.map_or("–".into(), |c| {
                format!("{:.3}, {:.4}", c.params.gamma(), c.params.alpha())
            })
        }),
        ("KP (V/µm)", |s, _, _| format!("{:.4}", s.kp)),
        ("fc(1) (Hz)", |s, _, _| f2(s.fc_hz.nominal)),
        ("fc(κ̄) (Hz)", |s, _, _| f2(s.fc_hz.worst)),
        ("PM(1) (deg)", |s, _, _| f2(s.pm_deg.nominal)),
        ("PM(κ̄) (deg)", |s, _, _| f2(s.pm_deg.worst)),
        ("PM over κ (deg)", |s, _, _| {
            format!(
                "{:.2} … {:.2}",
                s.pm_deg_min_over_kappa, s.pm_deg_max_over_kappa
            )
        }),
        ("mean f̄c (Hz)", |s, _, _| f2(s.fc_mean_hz)),
        ("fc(1) vs linear", |s, _, l| pct(s.fc_hz.nominal, l.nominal)),
        ("fc(κ̄) vs linear", |s, _, l| pct(s.fc_hz.worst, l.worst)),
        (
            "robust",
            |s, _, _| if s.robust { "yes".into() } else { "no".into() },
        ),
    ];
    for (name, cell) in rows {
        t2.rows.push(
            std::iter::once(name.to_string())
                .chain(designs.iter().map(|d| cell(d.sweep, d.cglp, &lin_fc)))
                .collect(),
        );
    }
    // A trigger filter: its corners, its high-frequency gain (what it amplifies of the
    // measurement noise into the reset trigger), and the shaped tuning's constraints.
    let shaping = |d: &Design<'_>| d.cglp.and_then(|c| c.params.shaping());
    if designs.iter().any(|d| shaping(d).is_some()) {
        let row = |name: &str, f: &dyn Fn(&Design<'_>) -> String| -> Vec<String> {
            std::iter::once(name.to_string())
                .chain(designs.iter().map(f))
                .collect()
        };
        t2.rows
            .push(row("trigger filter C_s zero / pole (Hz)", &|d| {
                shaping(d).map_or("–".into(), |s| {
                    format!("{:.1} / {:.1}", s.f_zero_hz, s.f_pole_hz)
                })
            }));
        t2.rows.push(row("C_s gain at high frequency (dB)", &|d| {
            shaping(d).map_or("–".into(), |s| {
                format!("{:+.1}", db(s.f_pole_hz / s.f_zero_hz))
            })
        }));
    }
    if designs
        .iter()
        .any(|d| d.cglp.is_some_and(|c| c.constraints.is_some()))
    {
        let cell = |d: &Design<'_>| match d.cglp.and_then(|c| c.constraints.as_ref()) {
            None => "–".to_string(),
            Some(c) => {
                let v = |ok: bool| if ok { "yes" } else { "NO" };
                let resets = match (c.two_resets_f_hz, &c.two_resets) {
                    (Some([lo, hi]), Some(r)) => {
                        format!(
                            "two resets per period {lo:.0}–{hi:.0} Hz {}, ",
                            v(r.satisfied)
                        )
                    }
                    _ => String::new(),
                };
                let accuracy = c
                    .accuracy
                    .as_ref()
                    .map(|a| format!(", accuracy bounds {}", v(a.satisfied)))
                    .unwrap_or_default();
                format!(
                    "{}: {resets}H_β with C_s at {} κ {}, LMI {}{accuracy}",
                    if c.certified {
                        "certified"
                    } else {
                        "not certified"
                    },
                    c.certificate_kappa_points,
                    v(c.certificate.satisfied),
                    v(c.lmi.satisfied)
                )
            }
        };
        t2.rows.push(
            std::iter::once("shaped-tuning constraints".to_string())
                .chain(designs.iter().map(cell))
                .collect(),
        );
    }
    t2
}

/// Phase margin and cross-over of every design over the κ grid.
fn robustness_figure(designs: &[Design<'_>], req: &Requirements) -> Figure {
    let mut pm = Panel::new("phase margin (deg)", Quantity::Degree);
    pm.hlines = vec![
        RefLine::new("φm", req.pm_min_deg(), LineStyle::Dotted, 7),
        RefLine::new("φM", req.pm_max_deg(), LineStyle::Dotted, 7),
    ];
    let mut fc = Panel::new("cross-over fc (Hz)", Quantity::Generic);
    for (i, d) in designs.iter().enumerate() {
        let (name, s) = (d.label(), d.sweep);
        let k: Vec<f64> = s.points.iter().map(|p| p.kappa).collect();
        let width = d.role.width();
        pm.series.push(
            Series::new(name, k.clone(), s.points.iter().map(|p| p.pm_deg).collect())
                .color(i)
                .width(width),
        );
        fc.series.push(
            Series::new(name, k, s.points.iter().map(|p| p.fc_hz).collect())
                .color(i)
                .width(width),
        );
    }
    let mut rob = Figure::new(
        "robustness",
        "Phase margin and cross-over over the κ interval",
        "κ",
        false,
    );
    rob.panels = vec![pm, fc];
    rob
}

/// The hysteresis figures (docs/method.md §8), when κ̄ came from measured loops: the loops
/// with the fitted model, and the equivalent gain per travel range.
fn hysteresis_figures(problem: &Problem) -> Result<Vec<Figure>> {
    let mut figures = Vec::new();
    if let Some(h) = &problem.hysteresis {
        // The loops and the model the configuration's κ interval was measured with.
        let loops = &h.loops;
        let mut model = h.fitted.clone();
        let mut lp = Panel::new("displacement y (µm)", Quantity::Generic);
        for (i, l) in loops.iter().enumerate() {
            let op = model.operator_mut();
            op.reset();
            let fit = op.simulate(&l.u_v);
            lp.series.push(
                Series::new(
                    format!("measured {}", l.range),
                    l.u_v.clone(),
                    l.y_um.clone(),
                )
                .color(i),
            );
            lp.series.push(
                Series::new(format!("{} fit {}", h.model, l.range), l.u_v.clone(), fit)
                    .style(LineStyle::Dashed)
                    .color(7),
            );
        }
        let mut fig = Figure::new(
            "hysteresis-loops",
            "Hysteresis loops and the fitted model",
            "input u (V)",
            false,
        );
        fig.panels = vec![lp];
        figures.push(fig);
        let mut gp = Panel::new("equivalent gain (µm/V)", Quantity::Generic);
        gp.series.push(
            Series::new(
                "first-harmonic gain",
                h.ranges_v.clone(),
                h.gains_um_per_v.clone(),
            )
            .color(0),
        );
        let mut kp_ = Panel::new("κ = gain / min gain", Quantity::Generic);
        kp_.series.push(
            Series::new(
                format!("κ (κ̄ = {:.4})", h.kappa_max),
                h.ranges_v.clone(),
                h.kappas.clone(),
            )
            .color(1),
        );
        let mut fig = Figure::new(
            "hysteresis-gain",
            format!(
                "Equivalent gain over the travel ranges ({}compensated)",
                if h.compensated { "" } else { "un" }
            ),
            "travel range, peak to peak (V)",
            false,
        );
        fig.panels = vec![gp, kp_];
        figures.push(fig);
    }
    Ok(figures)
}

/// What the time-domain comparison adds to the report.
#[derive(Default)]
struct TimeDomain {
    /// Table 2's row of step-overshoot ranges, one cell per design.
    overshoot_row: Option<Vec<String>>,
    table: Option<Table>,
    figures: Vec<Figure>,
    /// Why there is no comparison (e.g. an FRF plant cannot be simulated).
    note: Option<String>,
}

/// The time domain (docs/method.md §7, the paper's Fig. 6): every controller of the report
/// simulated over κ; the step overshoot per design for Table 2, the metrics table, the step
/// and sine figures.
fn time_domain(
    problem: &Problem,
    r: &DesignReport,
    tuned: Option<&Assessed<CglpDesign>>,
    designs: &[Design<'_>],
) -> Result<TimeDomain> {
    let mut out = TimeDomain::default();
    let mut ctrls = crate::time_response::controllers(problem, r)?;
    if let Some(t) = tuned {
        ctrls.push(crate::time_response::Controller {
            name: Role::CglpTuned.controller(),
            chain: t.params.chain()?.then(&problem.linear),
            kp: t.sweep.kp,
        });
    }
    match crate::time_response::compare_controllers(problem, &ctrls, &problem.simulation) {
        Err(resetshape::error::Error::Model { block, reason }) => {
            out.note = Some(format!("No time-domain comparison: {block}: {reason}."));
        }
        Err(e) => return Err(e),
        Ok(cmp) => {
            // Step-overshoot range over κ per controller, for Table 2.
            let os_range = |name: &str| -> String {
                let v: Vec<f64> = cmp
                    .cases
                    .iter()
                    .filter(|c| c.controller == name)
                    .filter_map(|c| c.overshoot_pct)
                    .collect();
                if v.is_empty() {
                    return "–".into();
                }
                let lo = v.iter().cloned().fold(f64::INFINITY, f64::min);
                let hi = v.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
                format!("{lo:.1} … {hi:.1}")
            };
            let mut os_row = vec!["step overshoot over simulated κ (%)".to_string()];
            for d in designs {
                os_row.push(os_range(d.role.controller()));
            }
            out.overshoot_row = Some(os_row);
            let mut td = Table {
                caption: format!(
                "Time domain ({} simulation, {} s): step overshoot, 10–90 % rise time, sine IAE",
                cmp.method, cmp.duration_s
            ),
                header: vec![
                    "controller".into(),
                    "κ".into(),
                    "reference".into(),
                    "overshoot (%)".into(),
                    "rise (ms)".into(),
                    "IAE".into(),
                    "resets".into(),
                ],
                rows: Vec::new(),
            };
            let opt =
                |x: Option<f64>, k: f64| x.map_or("–".to_string(), |v| format!("{:.3}", v * k));
            for c in &cmp.cases {
                td.rows.push(vec![
                    c.controller.to_string(),
                    format!("{}", c.kappa),
                    c.reference.clone(),
                    opt(c.overshoot_pct, 1.0),
                    opt(c.rise_time_s, 1e3),
                    c.iae.map_or("–".into(), |v| format!("{v:.3e}")),
                    c.resets.to_string(),
                ]);
            }
            out.figures = time_response_figures(&cmp);
            out.table = Some(td);
        }
    }
    Ok(out)
}

/// The step responses and the sine's tracking error of every case of `cmp` (solid κ = 1,
/// dashed κ̄, dotted between): the report's time-domain figures, and the designer's.
pub fn time_response_figures(cmp: &crate::time_response::Comparison) -> Vec<Figure> {
    let mut figures = Vec::new();
    let mut step_panel = Panel::new("output y (µm)", Quantity::Generic);
    let mut sine_panel = Panel::new("error e (µm)", Quantity::Generic);
    let color_of = |name: &str| {
        Role::ALL
            .into_iter()
            .find(|r| r.controller() == name)
            .map_or(Role::NonrobustLinear.color(), Role::color)
    };
    // The simulated κ in order (the spec's for the report, [1, κ̄] for the designer).
    let mut kappas: Vec<f64> = Vec::new();
    for c in &cmp.cases {
        if !kappas.contains(&c.kappa) {
            kappas.push(c.kappa);
        }
    }
    for c in &cmp.cases {
        let style = match kappas.iter().position(|&k| (k - c.kappa).abs() < 1e-12) {
            Some(0) => LineStyle::Solid,
            Some(i) if i + 1 == kappas.len() => LineStyle::Dashed,
            _ => LineStyle::Dotted,
        };
        let tr = &c.trajectory;
        let stride = (tr.t_s.len() / 800).max(1);
        let t_ms: Vec<f64> = tr.t_s.iter().step_by(stride).map(|t| t * 1e3).collect();
        let label = format!(
            "{}, κ = {} (IAE {})",
            c.controller,
            c.kappa,
            c.iae.map_or("–".into(), |v| format!("{v:.2e}"))
        );
        if c.reference.starts_with("step") {
            // The first 10 ms hold the transient; the CSV keeps what is plotted.
            let n = tr.t_s.partition_point(|&t| t <= 0.01);
            let stride = (n / 800).max(1);
            let t_ms: Vec<f64> = tr.t_s[..n]
                .iter()
                .step_by(stride)
                .map(|t| t * 1e3)
                .collect();
            let y: Vec<f64> = tr.y[..n].iter().step_by(stride).copied().collect();
            step_panel.series.push(
                Series::new(label, t_ms, y)
                    .style(style)
                    .color(color_of(c.controller)),
            );
        } else if c.reference.starts_with("sine") {
            let e: Vec<f64> = tr.e.iter().step_by(stride).copied().collect();
            sine_panel.series.push(
                Series::new(label, t_ms, e)
                    .style(style)
                    .color(color_of(c.controller)),
            );
        }
    }
    for (id, title, panel) in [
        (
            "step-response",
            "Step responses over κ (solid κ = 1, dashed κ̄)",
            step_panel,
        ),
        (
            "sine-error",
            "Tracking error for the sine reference over κ",
            sine_panel,
        ),
    ] {
        if !panel.series.is_empty() {
            let mut fig = Figure::new(id, title, "time (ms)", false);
            fig.panels = vec![panel];
            figures.push(fig);
        }
    }

    figures
}

/// The quantities behind the stability verdicts over κ (the design JSON's
/// `stability.per_kappa`): the base-linear spectral abscissa `max Re λ` (models; stable
/// below 0) and the θ_N spread of the frequency-domain H_β certificate (first-order reset
/// elements; it certifies below 180°). `None` when no design has either.
fn stability_figure(designs: &[Design<'_>]) -> Option<Figure> {
    let mut abscissa = Panel::new("base-linear max Re λ (rad/s)", Quantity::Generic);
    abscissa.hlines = vec![RefLine::new(
        "Re λ = 0 (stable below)",
        0.0,
        LineStyle::Dotted,
        7,
    )];
    let mut spread = Panel::new("θ_N spread (deg)", Quantity::Degree);
    spread.hlines = vec![RefLine::new(
        "180° (θ_N certifies below)",
        180.0,
        LineStyle::Dotted,
        7,
    )];
    for d in designs {
        let Some(st) = d.stability else { continue };
        let k: Vec<f64> = st.per_kappa.iter().map(|p| p.kappa).collect();
        let of = |v: fn(&resetshape::stability::summary::KappaStability) -> Option<f64>| {
            st.per_kappa
                .iter()
                .map(|p| v(p).unwrap_or(f64::NAN))
                .collect::<Vec<f64>>()
        };
        for (panel, y) in [
            (&mut abscissa, of(|p| p.spectral_abscissa_rad_s)),
            (&mut spread, of(|p| p.theta_n_spread_deg)),
        ] {
            if y.iter().any(|v| v.is_finite()) {
                panel.series.push(
                    Series::new(d.label(), k.clone(), y)
                        .color(d.role.color())
                        .width(d.role.width()),
                );
            }
        }
    }
    let panels: Vec<Panel> = [abscissa, spread]
        .into_iter()
        .filter(|p| !p.series.is_empty())
        .collect();
    if panels.is_empty() {
        return None;
    }
    let mut fig = Figure::new(
        "stability",
        "Stability over the κ interval: base-linear poles and the θ_N certificate",
        "κ",
        false,
    );
    fig.panels = panels;
    Some(fig)
}

/// The stability verdicts of every design (the design JSON's `stability`), one column
/// per design as in Table 2.
fn stability_table(designs: &[Design<'_>]) -> Table {
    let mut t = Table {
        caption: "stability over κ: base-linear loop, H_β certificates, σ₂".into(),
        header: std::iter::once(String::new())
            .chain(designs.iter().map(|d| d.label().to_string()))
            .collect(),
        rows: Vec::new(),
    };
    type Cell = fn(&StabilitySummary) -> String;
    let rows: Vec<(&str, Cell)> = vec![
        ("base-linear stable", |s| {
            let n = s.per_kappa.len();
            let bad: Vec<f64> = s
                .per_kappa
                .iter()
                .filter(|p| !p.base_linear_stable)
                .map(|p| p.kappa)
                .collect();
            let how = match s.per_kappa.first().map(|p| p.base_linear_method) {
                Some(resetshape::stability::summary::BaseLinearMethod::Nyquist) => "Nyquist",
                _ => "poles",
            };
            match bad.first() {
                None => format!("yes at {n} of {n} κ ({how})"),
                Some(k) => format!("NO at {} of {n} κ, first κ = {k:.4} ({how})", bad.len()),
            }
        }),
        ("worst base-linear pole (rad/s)", |s| {
            s.worst_pole.map_or("–".into(), |p| {
                format!(
                    "{:.1} ± {:.1}j at κ = {:.4}",
                    p.re_rad_s,
                    p.im_rad_s.abs(),
                    p.kappa
                )
            })
        }),
        ("H_β LMI", |s| match s.h_beta_feasible {
            Some(b) => format!(
                "{} at κ = {}",
                if b { "feasible" } else { "NOT feasible" },
                s.h_beta_kappas
                    .iter()
                    .map(|k| format!("{k:.4}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
            None => match s.undefined.reason("h_beta_feasible") {
                Some(why) => format!("n/a: {why}"),
                None => "n/a".into(),
            },
        }),
        ("frequency-domain H_β (θ_N)", |s| {
            let n = s.per_kappa.len();
            match s.theta_n_certified {
                Some(true) => format!("certified at {n} of {n} κ"),
                Some(false) => {
                    let bad: Vec<&resetshape::stability::summary::KappaStability> = s
                        .per_kappa
                        .iter()
                        .filter(|p| p.theta_n_certified != Some(true))
                        .collect();
                    format!(
                        "NOT certified at {} of {n} κ, first κ = {:.4}{}",
                        bad.len(),
                        bad.first().map_or(f64::NAN, |p| p.kappa),
                        bad.first()
                            .and_then(|p| p.theta_n_note.as_deref())
                            .map(|w| format!(": {w}"))
                            .unwrap_or_default()
                    )
                }
                None => match s.undefined.reason("theta_n_certified") {
                    Some(why) => format!("n/a: {why}"),
                    None => "n/a".into(),
                },
            }
        }),
        ("θ_N spread, worst over κ (deg)", |s| {
            s.per_kappa
                .iter()
                .filter_map(|p| p.theta_n_spread_deg)
                .reduce(f64::max)
                .map_or("–".into(), |v| format!("{v:.2}"))
        }),
        ("σ₂ below fc(1), largest (%)", |s| {
            match (s.sigma2_max_pct, s.sigma2_max_f_hz) {
                (Some(v), Some(f)) => format!("{v:.2} at {f:.1} Hz"),
                (Some(v), None) => format!("{v:.2}"),
                _ => "–".into(),
            }
        }),
        ("reset-instant shift below fc(1), largest (deg)", |s| {
            s.reset_shift_max_deg
                .map_or("–".into(), |v| format!("{v:.2}"))
        }),
    ];
    for (name, cell) in rows {
        t.rows.push(
            std::iter::once(name.to_string())
                .chain(
                    designs
                        .iter()
                        .map(|d| d.stability.map_or("– (not computed)".to_string(), cell)),
                )
                .collect(),
        );
    }
    t
}

/// What the resets-per-period check adds to the report.
struct ResetsPerPeriod {
    figure: Option<Figure>,
    /// Why a CgLp has no curve (a measured plant has no state-space model).
    note: Vec<String>,
    /// The smallest finite margin of the configured reset loop (CgLp or `[reset]`).
    margin_min: Option<f64>,
}

/// Resets per period over frequency: the exact periodic steady state's two-resets margin
/// ([`two_reset_margin`](resetshape::closed_loop::steady_state::two_reset_margin), the
/// quantity the shaped tuning constrains) of every CgLp of the report at κ = 1 and κ̄ on
/// the coarse grid. Positive: the trigger keeps its sign between the resets, two resets
/// per period; zero or below: more than two.
fn resets_per_period_figure(
    curves: &[LoopCurves],
    req: &Requirements,
    coarse: &FrequencyGrid,
    settings: &HarmonicSettings,
) -> ResetsPerPeriod {
    use rayon::prelude::*;
    use resetshape::closed_loop::reset_loop::ResetLoop;
    use resetshape::closed_loop::steady_state::two_reset_margin;
    let mut out = ResetsPerPeriod {
        figure: None,
        note: Vec::new(),
        margin_min: None,
    };
    let mut panel = Panel::new("two-resets margin", Quantity::Generic);
    panel.hlines = vec![RefLine::new(
        "0: more than two resets per period below",
        0.0,
        LineStyle::Dotted,
        7,
    )];
    let f = coarse.f_hz();
    for c in curves
        .iter()
        .filter(|c| matches!(c.role, Role::Cglp | Role::CglpTuned | Role::Reset))
    {
        for (i, kappa) in [1.0, req.kappa_max()].into_iter().enumerate() {
            let lp = match ResetLoop::from_chains(c.kp * kappa, &c.chain, &Chain::default()) {
                Ok(lp) => lp,
                Err(e) => {
                    if i == 0 {
                        out.note.push(format!(
                            "No resets-per-period curve for the {}: {e}.",
                            c.role.curve_label()
                        ));
                    }
                    continue;
                }
            };
            // A frequency without a two-resets orbit (an unstable loop) is a gap.
            let m: Vec<f64> = coarse
                .omega()
                .par_iter()
                .map(|&w| two_reset_margin(&lp, w, settings).unwrap_or(f64::NAN))
                .collect();
            if m.iter().all(|v| !v.is_finite()) {
                continue;
            }
            if matches!(c.role, Role::Cglp | Role::Reset) {
                let low = m
                    .iter()
                    .copied()
                    .filter(|v| v.is_finite())
                    .fold(f64::INFINITY, f64::min);
                out.margin_min = Some(out.margin_min.map_or(low, |m: f64| m.min(low)));
            }
            panel.series.push(
                Series::new(
                    format!("{}, κ = {kappa}", c.role.curve_label()),
                    f.clone(),
                    m,
                )
                .style(kappa_style(i))
                .color(c.role.color())
                .width(kappa_width(i, c.role.width()))
                .marker(if i == 0 {
                    Marker::Circle
                } else {
                    Marker::Square
                }),
            );
        }
    }
    if !panel.series.is_empty() {
        let mut fig = Figure::new(
            "resets-per-period",
            "Resets per period of the exact steady state: two where the margin is positive",
            "frequency (Hz)",
            true,
        );
        fig.panels = vec![panel];
        out.figure = Some(fig);
    }
    out
}

/// The describing functions' prediction error over frequency (the design JSON's
/// `df_prediction` of every CgLp of the report: the exact periodic orbit, any number of
/// resets, against `|𝒮∞|·A` and `|𝒮1|·A`) at κ = 1 and κ̄, with the orbit's resets per
/// period below. No computation: the curves are the design's.
fn df_prediction_figure(designs: &[Design<'_>]) -> Option<Figure> {
    let mut peak = Panel::new("peak error (%)", Quantity::Generic);
    let mut first = Panel::new("first-harmonic error (%)", Quantity::Generic);
    let mut resets = Panel::new("resets per period", Quantity::Generic);
    for p in [&mut peak, &mut first] {
        p.hlines = vec![RefLine::new("0: the prediction", 0.0, LineStyle::Dotted, 7)];
    }
    for d in designs {
        let (Some(c), true) = (d.cglp, matches!(d.role, Role::Cglp | Role::CglpTuned)) else {
            continue;
        };
        let Some(df) = &c.df_prediction else {
            continue;
        };
        let mut kappas: Vec<f64> = df.kappa.clone();
        kappas.dedup();
        for (i, &kappa) in kappas.iter().enumerate() {
            let at: Vec<usize> = (0..df.kappa.len())
                .filter(|&j| df.kappa[j] == kappa)
                .collect();
            let x: Vec<f64> = at.iter().map(|&j| df.f_hz[j]).collect();
            let label = format!(
                "{}, κ = {}",
                if c.params.shaping().is_some() {
                    "CgLp + C_s"
                } else {
                    d.role.curve_label()
                },
                if i == 0 {
                    "1".to_string()
                } else {
                    format!("{kappa}")
                }
            );
            let series = |y: Vec<f64>| {
                Series::new(label.clone(), x.clone(), y)
                    .style(kappa_style(i))
                    .color(d.role.color())
                    .width(kappa_width(i, d.role.width()))
                    .marker(if i == 0 {
                        Marker::Circle
                    } else {
                        Marker::Square
                    })
            };
            peak.series.push(series(
                at.iter().map(|&j| 100.0 * df.peak_rel_dev[j]).collect(),
            ));
            first.series.push(series(
                at.iter()
                    .map(|&j| 100.0 * df.first_harmonic_rel_dev[j])
                    .collect(),
            ));
            resets.series.push(series(
                at.iter().map(|&j| df.resets_per_period[j] as f64).collect(),
            ));
        }
    }
    if peak.series.is_empty() {
        return None;
    }
    let mut fig = Figure::new(
        "df-prediction-error",
        "Describing-function prediction error of the exact periodic orbit (any number of \
         resets), lowest analysis frequency to fc(κ̄)",
        "frequency (Hz)",
        true,
    );
    fig.panels = vec![peak, first, resets];
    Some(fig)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::P621_TOML;
    use crate::design::design;
    use resetshape::progress::NoProgress;

    /// `y` of `s` at `x` by linear interpolation in `ln x` (NaN outside or in a gap).
    fn at(s: &Series, x: f64) -> f64 {
        let i = s.x.partition_point(|&v| v < x);
        if i == 0 || i >= s.x.len() {
            return if s.x.first() == Some(&x) {
                s.y[0]
            } else {
                f64::NAN
            };
        }
        let t = (x.ln() - s.x[i - 1].ln()) / (s.x[i].ln() - s.x[i - 1].ln());
        s.y[i - 1] + t * (s.y[i] - s.y[i - 1])
    }

    /// Issue 26, item 4: curves that lie on each other hid one another (the exact peaks on
    /// |S1| and |S∞|, |T1| under |T∞|, fB on fc(κ̄)). Reference: the geometry of the
    /// curves — of two curves of one panel that agree within 0.3 dB (or units) over three
    /// quarters of the band, the one drawn later is narrower by a third, dashed over a
    /// solid one of another colour, or marked with another shape; two vertical lines
    /// within 1 % likewise.
    #[test]
    fn curves_on_each_other_stay_visible() {
        let cfg = Config::from_toml(P621_TOML, "p621").unwrap();
        let problem = cfg.problem(std::path::Path::new(".")).unwrap();
        let r = design(&problem, &NoProgress).unwrap();
        let config = ConfigEcho {
            origin: "p621",
            text: P621_TOML,
        };
        let report = build(&cfg, &problem, &r, None, &config).unwrap();
        // The lower curve shows beside a narrower one, through the gaps of a dashed one
        // of another colour, or as markers of another shape.
        let visible_over =
            |under: (LineStyle, f64, Option<Marker>, usize),
             over: (LineStyle, f64, Option<Marker>, usize)| {
                over.1 * 1.5 <= under.1 + 1e-12
                    || (over.0 != LineStyle::Solid
                        && under.0 == LineStyle::Solid
                        && over.3 != under.3)
                    || (over.2.is_some() && under.2.is_some() && over.2 != under.2)
            };
        let mut overlapping = 0;
        // The figures over frequency (dB and degrees: 0.3 is a line width at their scales).
        for fig in report
            .sections
            .iter()
            .flat_map(|s| &s.figures)
            .filter(|f| f.x_log)
        {
            for panel in &fig.panels {
                for (i, a) in panel.series.iter().enumerate() {
                    for b in &panel.series[i + 1..] {
                        // Compared at the samples of the curve drawn on top.
                        let close =
                            b.x.iter()
                                .zip(&b.y)
                                .filter(|(&x, &y)| (at(a, x) - y).abs() < 0.3)
                                .count();
                        if close * 4 >= 3 * b.x.len() {
                            overlapping += 1;
                            assert!(
                                visible_over(
                                    (a.style, a.width, a.marker, a.color),
                                    (b.style, b.width, b.marker, b.color)
                                ),
                                "{}: `{}` hides `{}`",
                                fig.id,
                                b.label,
                                a.label
                            );
                        }
                    }
                }
            }
            for (i, a) in fig.vlines.iter().enumerate() {
                for b in &fig.vlines[i + 1..] {
                    if (a.value / b.value - 1.0).abs() < 0.01 {
                        overlapping += 1;
                        assert!(
                            visible_over(
                                (a.style, a.width, None, a.color),
                                (b.style, b.width, None, b.color)
                            ),
                            "{}: `{}` hides `{}`",
                            fig.id,
                            b.label,
                            a.label
                        );
                    }
                }
            }
        }
        // The cases of the issue are among them.
        assert!(overlapping >= 4, "{overlapping}");
    }
}
