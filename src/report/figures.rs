//! The design figures, built from the library's results (issue "design --report").

use crate::block::Chain;
use crate::error::Result;
use crate::margins::{FrequencyGrid, SampledResponse};
use crate::report::figure::{Band, Figure, LineStyle, Panel, Quantity, RefLine, Series};
use crate::robust_design::{Requirements, RobustDesign};

/// Bode plot of the open loop `KP·κ·L̂` of a Proposition 1 design (SPEC §3, paper eq. 6–9).
///
/// Inputs: the loop shape `L̂` (`Problem::linear_shape()`, without `KP`), its design
/// (`KP`, `fb`, `fB`, cross-overs at κ = 1 and κ̄), the requirements (κ̄, φm, φM) and the
/// frequency grid to draw on (a few hundred points suffice; the design's analysis grid
/// may be much denser).
///
/// Output: figure `bode-open-loop`, two panels over frequency in Hz (log axis):
/// magnitude in dB at κ = 1 (solid) and κ = κ̄ (dashed) with the band between them and the
/// 0 dB line; phase in degrees (κ does not change it) with the lines −180° + φm and
/// −180° + φM and the box they form over the phase band [fb, fB]. Vertical lines mark
/// fb, fB and the cross-overs fc(1), fc(κ̄).
pub fn bode_open_loop_figure(
    shape: &Chain,
    design: &RobustDesign,
    req: &Requirements,
    grid: &FrequencyGrid,
) -> Result<Figure> {
    let resp = SampledResponse::new(shape, grid)?;
    let f = grid.f_hz();
    let kp = design.sweep.kp;
    let db_nominal: Vec<f64> = resp
        .ln_mag
        .iter()
        .map(|l| 20.0 * (l.exp() * kp).log10())
        .collect();
    let db_worst: Vec<f64> = db_nominal
        .iter()
        .map(|d| d + 20.0 * req.kappa_max.log10())
        .collect();
    let phase_deg: Vec<f64> = resp.phase.iter().map(|p| p.to_degrees()).collect();
    let (lo_line, hi_line) = (-180.0 + req.pm_min_deg, -180.0 + req.pm_max_deg);
    let kb = req.kappa_max;

    let mut mag = Panel::new("magnitude (dB)", Quantity::Decibel);
    mag.series = vec![
        Series::new("κ = 1", f.clone(), db_nominal.clone()).color(0),
        Series::new(format!("κ = κ̄ = {kb}"), f.clone(), db_worst.clone())
            .style(LineStyle::Dashed)
            .color(1),
    ];
    mag.bands = vec![Band {
        label: format!("κ ∈ [1, {kb}]"),
        x: f.clone(),
        y_lo: db_nominal,
        y_hi: db_worst,
        color: 0,
    }];
    mag.hlines = vec![RefLine::new("0 dB", 0.0, LineStyle::Solid, 7)];

    let mut ph = Panel::new("phase (deg)", Quantity::Degree);
    ph.series = vec![Series::new("∠KP·κ·L̂ (any κ)", f, phase_deg).color(0)];
    ph.bands = vec![Band {
        label: "PM target over [fb, fB]".into(),
        x: vec![design.f_b_hz, design.f_upper_hz],
        y_lo: vec![lo_line; 2],
        y_hi: vec![hi_line; 2],
        color: 2,
    }];
    ph.hlines = vec![
        RefLine::new(
            format!("−180° + φm = {lo_line}°").replace("= -", "= −"),
            lo_line,
            LineStyle::Dashed,
            2,
        ),
        RefLine::new(
            format!("−180° + φM = {hi_line}°").replace("= -", "= −"),
            hi_line,
            LineStyle::Dashed,
            3,
        ),
    ];

    let mut fig = Figure::new(
        "bode-open-loop",
        "Open loop KP·κ·L̂ at the ends of the κ interval",
        "frequency (Hz)",
        true,
    );
    fig.vlines = vec![
        RefLine::new(
            format!("fb = {:.1} Hz", design.f_b_hz),
            design.f_b_hz,
            LineStyle::Dashed,
            7,
        ),
        RefLine::new(
            format!("fB = {:.1} Hz", design.f_upper_hz),
            design.f_upper_hz,
            LineStyle::Dashed,
            5,
        ),
        RefLine::new(
            format!("fc(1) = {:.1} Hz", design.sweep.fc_hz.nominal),
            design.sweep.fc_hz.nominal,
            LineStyle::Dotted,
            0,
        ),
        RefLine::new(
            format!("fc(κ̄) = {:.1} Hz", design.sweep.fc_hz.worst),
            design.sweep.fc_hz.worst,
            LineStyle::Dotted,
            1,
        ),
    ];
    fig.panels = vec![mag, ph];
    Ok(fig)
}
