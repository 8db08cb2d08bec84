//! A typed figure description, independent of any plotting library, and its SVG / PNG
//! rendering (issue "design --report").
//!
//! A [`Figure`] holds 1–3 vertically stacked [`Panel`]s sharing one x axis (a Bode plot is
//! magnitude in dB over phase in degrees). Each panel carries curves ([`Series`]), shaded
//! regions between two curves ([`Band`]) and horizontal reference lines; vertical
//! reference lines belong to the figure and cross every panel.
//!
//! Rendering is a direct SVG writer: log axes get a labelled tick at every decade and
//! unlabelled minor ticks at 2–9 × 10ᵏ; linear axes get 1-2-5 steps (dB axes steps of
//! 10/20/40 dB, degree axes multiples of 15/30/45/90°). The figure has one legend, in its own
//! column right of the plots (so it never covers a curve), with each label once however
//! many panels use it. Curves that lie on each other stay visible by their stroke: a
//! width ([`Series::width`]), a dash pattern and markers at the samples
//! ([`Series::marker`]); a curve drawn later is drawn on top. A point that cannot be drawn (NaN, ±∞,
//! or x ≤ 0 on a log axis) breaks its line. PNG output rasterises the same SVG with
//! `resvg`, using the DejaVu Sans font shipped by the `dejavu` crate (no system fonts).

use std::fmt::Write as _;
use std::path::Path;

use resetshape::error::{invalid, Error, Result};

/// How a curve or reference line is stroked.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LineStyle {
    #[default]
    Solid,
    Dashed,
    Dotted,
}

impl LineStyle {
    fn dasharray(self) -> &'static str {
        match self {
            LineStyle::Solid => "",
            LineStyle::Dashed => r#" stroke-dasharray="8 4""#,
            LineStyle::Dotted => r#" stroke-dasharray="2 3""#,
        }
    }
}

/// What a y axis shows; picks the tick steps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Quantity {
    /// 1-2-5 × 10ᵏ steps.
    #[default]
    Generic,
    /// Steps of 1, 2, 5, 10, 20, 40, 50, 100, 200 dB.
    Decibel,
    /// Steps of 5, 10, 15, 30, 45, 90, 180, 360 degrees.
    Degree,
}

/// A symbol drawn at every drawable sample of a curve (a curve on a coarse grid, or one
/// that lies on another).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Marker {
    /// An open circle.
    Circle,
    /// An open square.
    Square,
}

/// Stroke width of a curve unless set (px of the SVG).
pub const SERIES_WIDTH: f64 = 1.8;
/// Stroke width of a reference line unless set (px of the SVG).
pub const REF_WIDTH: f64 = 1.2;
/// Half the size of a marker (px of the SVG).
const MARKER_R: f64 = 3.2;

/// A curve `y(x)`; `color` indexes [`PALETTE`] (modulo its length), `width` is its stroke
/// in px ([`SERIES_WIDTH`] unless set).
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    pub label: String,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub style: LineStyle,
    pub color: usize,
    pub width: f64,
    pub marker: Option<Marker>,
}

/// The region between `y_lo(x)` and `y_hi(x)`, shaded (e.g. the magnitude over κ ∈ [1, κ̄]).
#[derive(Debug, Clone, PartialEq)]
pub struct Band {
    pub label: String,
    pub x: Vec<f64>,
    pub y_lo: Vec<f64>,
    pub y_hi: Vec<f64>,
    pub color: usize,
}

/// A labelled reference line at `value` (a y value in a panel, or an x value in a figure);
/// `width` is its stroke in px ([`REF_WIDTH`] unless set).
#[derive(Debug, Clone, PartialEq)]
pub struct RefLine {
    pub label: String,
    pub value: f64,
    pub style: LineStyle,
    pub color: usize,
    pub width: f64,
}

/// One plot area with its own y axis.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Panel {
    /// Axis label with its unit, e.g. `"|L| (dB)"`.
    pub y_label: String,
    pub quantity: Quantity,
    /// Fixed `(min, max)` of the y axis; `None` fits the data, bands and lines.
    pub y_range: Option<(f64, f64)>,
    pub series: Vec<Series>,
    pub bands: Vec<Band>,
    pub hlines: Vec<RefLine>,
}

/// A figure of 1–3 stacked panels sharing the x axis.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// File stem and HTML anchor: letters, digits, `-` and `_` only.
    pub id: String,
    pub title: String,
    /// Axis label with its unit, e.g. `"frequency (Hz)"`.
    pub x_label: String,
    pub x_log: bool,
    /// Fixed `(min, max)` of the x axis; `None` spans the data.
    pub x_range: Option<(f64, f64)>,
    pub panels: Vec<Panel>,
    pub vlines: Vec<RefLine>,
}

/// Colour cycle (Tableau 10), indexed by `color` fields.
pub const PALETTE: [&str; 10] = [
    "#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
    "#bcbd22", "#17becf",
];

/// Font family written into the SVG; the PNG rasteriser is given exactly this face.
pub const FONT_FAMILY: &str = "DejaVu Sans";

pub const MAX_PANELS: usize = 3;

fn color(i: usize) -> &'static str {
    PALETTE[i % PALETTE.len()]
}

impl Series {
    pub fn new(label: impl Into<String>, x: Vec<f64>, y: Vec<f64>) -> Self {
        Self {
            label: label.into(),
            x,
            y,
            style: LineStyle::Solid,
            color: 0,
            width: SERIES_WIDTH,
            marker: None,
        }
    }
    pub fn style(mut self, style: LineStyle) -> Self {
        self.style = style;
        self
    }
    pub fn color(mut self, color: usize) -> Self {
        self.color = color;
        self
    }
    /// Stroke width in px: a wide curve drawn first stays visible under a narrow one.
    pub fn width(mut self, width: f64) -> Self {
        self.width = width;
        self
    }
    pub fn marker(mut self, marker: Marker) -> Self {
        self.marker = Some(marker);
        self
    }
}

impl RefLine {
    pub fn new(label: impl Into<String>, value: f64, style: LineStyle, color: usize) -> Self {
        Self {
            label: label.into(),
            value,
            style,
            color,
            width: REF_WIDTH,
        }
    }
    /// Stroke width in px: a wide line drawn first stays visible under a narrow one at
    /// the same value.
    pub fn width(mut self, width: f64) -> Self {
        self.width = width;
        self
    }
}

impl Panel {
    pub fn new(y_label: impl Into<String>, quantity: Quantity) -> Self {
        Self {
            y_label: y_label.into(),
            quantity,
            ..Self::default()
        }
    }
}

impl Figure {
    pub fn new(
        id: impl Into<String>,
        title: impl Into<String>,
        x_label: impl Into<String>,
        x_log: bool,
    ) -> Self {
        Self {
            id: id.into(),
            title: title.into(),
            x_label: x_label.into(),
            x_log,
            x_range: None,
            panels: Vec::new(),
            vlines: Vec::new(),
        }
    }

    /// Checks what rendering relies on: a file-safe id, 1–3 panels, and x/y vectors of
    /// equal length in every series and band. Non-finite samples are allowed (gaps).
    pub fn validate(&self) -> Result<()> {
        let at = format!("figure `{}`", self.id);
        if self.id.is_empty()
            || !self
                .id
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
        {
            return Err(invalid(
                format!("{at}.id"),
                "must be non-empty and use only ASCII letters, digits, '-' and '_' \
                 (it names files)",
            ));
        }
        if self.panels.is_empty() || self.panels.len() > MAX_PANELS {
            return Err(invalid(
                format!("{at}.panels"),
                format!(
                    "must hold 1 to {MAX_PANELS} panels, got {}",
                    self.panels.len()
                ),
            ));
        }
        check_range(&format!("{at}.x_range"), self.x_range, self.x_log)?;
        for v in &self.vlines {
            check_width(&format!("{at}.vlines `{}`.width", v.label), v.width)?;
        }
        for (p, panel) in self.panels.iter().enumerate() {
            let pat = format!("{at}.panels[{p}]");
            check_range(&format!("{pat}.y_range"), panel.y_range, false)?;
            for h in &panel.hlines {
                check_width(&format!("{pat}.hlines `{}`.width", h.label), h.width)?;
            }
            for s in &panel.series {
                check_width(&format!("{pat}.series `{}`.width", s.label), s.width)?;
                if s.x.len() != s.y.len() {
                    return Err(invalid(
                        format!("{pat}.series `{}`", s.label),
                        format!(
                            "x has {} points but y has {}; they must be equal",
                            s.x.len(),
                            s.y.len()
                        ),
                    ));
                }
            }
            for b in &panel.bands {
                if b.x.len() != b.y_lo.len() || b.x.len() != b.y_hi.len() {
                    return Err(invalid(
                        format!("{pat}.bands `{}`", b.label),
                        format!(
                            "x, y_lo, y_hi have {}, {}, {} points; they must be equal",
                            b.x.len(),
                            b.y_lo.len(),
                            b.y_hi.len()
                        ),
                    ));
                }
            }
        }
        Ok(())
    }
}

fn check_width(field: &str, w: f64) -> Result<()> {
    if w.is_finite() && w > 0.0 {
        Ok(())
    } else {
        Err(invalid(
            field,
            format!("must be a positive stroke width, got {w}"),
        ))
    }
}

fn check_range(field: &str, r: Option<(f64, f64)>, log: bool) -> Result<()> {
    if let Some((lo, hi)) = r {
        if !(lo.is_finite() && hi.is_finite() && lo < hi && (!log || lo > 0.0)) {
            return Err(invalid(
                field,
                format!(
                    "must be finite with min < max{}, got ({lo}, {hi})",
                    if log { " and min > 0 (log axis)" } else { "" }
                ),
            ));
        }
    }
    Ok(())
}

// ---------------------------------------------------------------- axes and ticks

/// One axis tick: value and label (`None` for an unlabelled minor tick).
#[derive(Debug, Clone, PartialEq)]
pub struct Tick {
    pub value: f64,
    pub label: Option<String>,
}

/// Ticks of a log axis on `[lo, hi]` (`0 < lo < hi`): every decade labelled, 2–9 × 10ᵏ
/// unlabelled. When the range holds fewer than two decades the minor ticks are labelled
/// too, so the axis always carries numbers.
pub fn log_ticks(lo: f64, hi: f64) -> Vec<Tick> {
    let (k0, k1) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
    let inside = |v: f64| v >= lo * (1.0 - 1e-9) && v <= hi * (1.0 + 1e-9);
    let decades = (k0..=k1).filter(|&k| inside(10f64.powi(k))).count();
    let mut ticks = Vec::new();
    for k in k0..=k1 {
        for m in 1..=9 {
            let v = m as f64 * 10f64.powi(k);
            if inside(v) {
                let labelled = m == 1 || decades < 2;
                ticks.push(Tick {
                    value: v,
                    label: labelled.then(|| log_label(m, k)),
                });
            }
        }
    }
    ticks
}

/// `m·10ᵏ` as `1`, `10`, `100`, `1k`, `10k`, `100k`, `1M`, … for 1 ≤ v < 10¹², plain
/// decimals for 10⁻³ ≤ v < 1, and `m·10ᵏ` with superscripts outside that range.
fn log_label(m: u32, k: i32) -> String {
    const SI: [(i32, &str); 3] = [(9, "G"), (6, "M"), (3, "k")];
    if (0..12).contains(&k) {
        for (e, p) in SI {
            if k >= e {
                return format!("{}{p}", m as u64 * 10u64.pow((k - e) as u32));
            }
        }
        return format!("{}", m as u64 * 10u64.pow(k as u32));
    }
    if (-3..0).contains(&k) {
        return format!("{:.*}", (-k) as usize, m as f64 * 10f64.powi(k));
    }
    let sup: String = k
        .to_string()
        .chars()
        .map(|c| match c {
            '-' => '⁻',
            d => ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'][d as usize - '0' as usize],
        })
        .collect();
    if m == 1 {
        format!("10{sup}")
    } else {
        format!("{m}·10{sup}")
    }
}

/// A "nice" linear axis covering `[lo, hi]`: returns the expanded range and ticks at
/// multiples of a step from the quantity's list, aiming at 4–8 intervals.
pub fn linear_ticks(lo: f64, hi: f64, q: Quantity, expand: bool) -> ((f64, f64), Vec<Tick>) {
    let (mut lo, mut hi) = (lo, hi);
    if hi <= lo {
        let pad = if lo == 0.0 { 1.0 } else { lo.abs() * 0.1 };
        lo -= pad;
        hi += pad;
    }
    let span = hi - lo;
    let candidates: Vec<f64> = match q {
        Quantity::Degree => vec![1.0, 2.0, 5.0, 10.0, 15.0, 30.0, 45.0, 90.0, 180.0, 360.0],
        Quantity::Decibel => vec![1.0, 2.0, 5.0, 10.0, 20.0, 40.0, 50.0, 100.0, 200.0],
        Quantity::Generic => vec![],
    };
    let step = candidates
        .iter()
        .copied()
        .find(|s| span / s <= 8.0)
        .unwrap_or_else(|| {
            let raw = span / 6.0;
            let p = 10f64.powf(raw.log10().floor());
            [1.0, 2.0, 5.0, 10.0]
                .iter()
                .map(|m| m * p)
                .find(|s| span / s <= 8.0)
                .unwrap_or(10.0 * p)
        });
    if expand {
        lo = (lo / step - 1e-9).floor() * step;
        hi = (hi / step + 1e-9).ceil() * step;
    }
    let decimals = (-step.log10().floor()).max(0.0) as usize;
    let first = (lo / step - 1e-9).ceil() as i64;
    let last = (hi / step + 1e-9).floor() as i64;
    let ticks = (first..=last)
        .map(|i| {
            let v = i as f64 * step;
            let v = if v == 0.0 { 0.0 } else { v }; // no "−0"
            Tick {
                value: v,
                label: Some(format!("{v:.decimals$}").replace('-', "−")),
            }
        })
        .collect();
    ((lo, hi), ticks)
}

// ---------------------------------------------------------------- layout

const MARGIN_LEFT: f64 = 82.0;
const PLOT_W: f64 = 600.0;
const LEGEND_GAP: f64 = 22.0;
const TITLE_H: f64 = 44.0;
const PANEL_H: f64 = 250.0;
const PANEL_GAP: f64 = 20.0;
const BOTTOM_H: f64 = 62.0;
const FONT: f64 = 13.0;
const LEGEND_ROW: f64 = 20.0;
/// Rendered points farther than this outside a panel are clamped (renderers choke on
/// coordinates like 1e300; clipping hides the clamped part).
const FAR_PX: f64 = 1e5;

/// Approximate advance width of `s` in px at size `FONT` (DejaVu Sans averages ≈0.6 em).
fn text_width(s: &str) -> f64 {
    s.chars().count() as f64 * FONT * 0.62
}

fn esc(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&#39;"),
            c => o.push(c),
        }
    }
    o
}

struct XAxis {
    lo: f64,
    hi: f64,
    log: bool,
}

impl XAxis {
    fn usable(&self, x: f64) -> bool {
        x.is_finite() && (!self.log || x > 0.0)
    }
    fn frac(&self, x: f64) -> f64 {
        if self.log {
            (x.log10() - self.lo.log10()) / (self.hi.log10() - self.lo.log10())
        } else {
            (x - self.lo) / (self.hi - self.lo)
        }
    }
    fn px(&self, x: f64) -> f64 {
        (MARGIN_LEFT + self.frac(x) * PLOT_W).clamp(-FAR_PX, FAR_PX)
    }
}

struct YAxis {
    lo: f64,
    hi: f64,
    top: f64,
}

impl YAxis {
    fn px(&self, y: f64) -> f64 {
        (self.top + (self.hi - y) / (self.hi - self.lo) * PANEL_H).clamp(-FAR_PX, FAR_PX)
    }
}

fn x_axis(fig: &Figure) -> XAxis {
    if let Some((lo, hi)) = fig.x_range {
        return XAxis {
            lo,
            hi,
            log: fig.x_log,
        };
    }
    let ok = |x: f64| x.is_finite() && (!fig.x_log || x > 0.0);
    let xs = fig.panels.iter().flat_map(|p| {
        p.series
            .iter()
            .flat_map(|s| s.x.iter())
            .chain(p.bands.iter().flat_map(|b| b.x.iter()))
    });
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for &x in xs.chain(fig.vlines.iter().map(|v| &v.value)) {
        if ok(x) {
            lo = lo.min(x);
            hi = hi.max(x);
        }
    }
    if !lo.is_finite() {
        (lo, hi) = if fig.x_log { (1.0, 10.0) } else { (0.0, 1.0) };
    } else if hi <= lo {
        (lo, hi) = if fig.x_log {
            (lo / 2.0, hi * 2.0)
        } else {
            (lo - 1.0, hi + 1.0)
        };
    }
    XAxis {
        lo,
        hi,
        log: fig.x_log,
    }
}

fn y_extent(panel: &Panel, xa: &XAxis) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let mut take = |x: f64, y: f64| {
        if xa.usable(x) && x >= xa.lo && x <= xa.hi && y.is_finite() {
            lo = lo.min(y);
            hi = hi.max(y);
        }
    };
    for s in &panel.series {
        s.x.iter().zip(&s.y).for_each(|(&x, &y)| take(x, y));
    }
    for b in &panel.bands {
        for i in 0..b.x.len() {
            take(b.x[i], b.y_lo[i]);
            take(b.x[i], b.y_hi[i]);
        }
    }
    for h in &panel.hlines {
        if h.value.is_finite() {
            lo = lo.min(h.value);
            hi = hi.max(h.value);
        }
    }
    if !lo.is_finite() {
        (0.0, 1.0)
    } else {
        (lo, hi)
    }
}

/// Runs of consecutive drawable points, as pixel coordinates.
fn runs(xa: &XAxis, ya: &YAxis, x: &[f64], y: &[f64]) -> Vec<Vec<(f64, f64)>> {
    let mut out: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut cur = Vec::new();
    for (&xi, &yi) in x.iter().zip(y) {
        if xa.usable(xi) && yi.is_finite() {
            cur.push((xa.px(xi), ya.px(yi)));
        } else if !cur.is_empty() {
            out.push(std::mem::take(&mut cur));
        }
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out
}

fn path_d(pts: &[(f64, f64)], d: &mut String) {
    for (i, &(x, y)) in pts.iter().enumerate() {
        d.push(if i == 0 { 'M' } else { 'L' });
        push_fixed2(d, x);
        d.push(',');
        push_fixed2(d, y);
    }
}

/// `x` as `format!("{x:.2}")` writes it, faster: the path data of every curve is most of
/// an SVG's text (the designer renders four figures on every change). The integer
/// rounding is used only where it is certainly the same as the formatter's correctly
/// rounded decimal (not within 1e-6 of a tie, magnitude in [0.01, 1e7)); anything else
/// goes through the formatter.
fn push_fixed2(d: &mut String, x: f64) {
    let a = x.abs() * 100.0;
    let rounded = a.round();
    if !(1.0..1e9).contains(&a) || ((a - a.trunc()) - 0.5).abs() < 1e-6 {
        let _ = write!(d, "{x:.2}");
        return;
    }
    let n = rounded as u64;
    if x < 0.0 {
        d.push('-');
    }
    let _ = write!(d, "{}.{:02}", n / 100, n % 100);
}

enum Swatch {
    Line(LineStyle, usize, f64, Option<Marker>),
    Fill(usize),
}

/// The figure's one legend: every curve, band and reference line with a label, in panel
/// order, each label once (the first use decides its swatch).
fn legend_entries(fig: &Figure) -> Vec<(Swatch, &str)> {
    let mut e: Vec<(Swatch, &str)> = Vec::new();
    for panel in &fig.panels {
        e.extend(panel.series.iter().map(|s| {
            (
                Swatch::Line(s.style, s.color, s.width, s.marker),
                s.label.as_str(),
            )
        }));
        e.extend(
            panel
                .bands
                .iter()
                .map(|b| (Swatch::Fill(b.color), b.label.as_str())),
        );
        e.extend(panel.hlines.iter().map(|h| {
            (
                Swatch::Line(h.style, h.color, h.width, None),
                h.label.as_str(),
            )
        }));
    }
    e.extend(fig.vlines.iter().map(|v| {
        (
            Swatch::Line(v.style, v.color, v.width, None),
            v.label.as_str(),
        )
    }));
    let mut seen = std::collections::HashSet::new();
    e.retain(|(_, l)| !l.is_empty() && seen.insert(*l));
    e
}

/// Path data of `marker` centred at every point of `pts`.
fn marker_d(marker: Marker, pts: &[(f64, f64)], d: &mut String) {
    let r = MARKER_R;
    for (x, y) in pts {
        match marker {
            Marker::Circle => {
                let _ = write!(
                    d,
                    "M{:.2},{y:.2}a{r},{r} 0 1,0 {},0a{r},{r} 0 1,0 {},0",
                    x - r,
                    2.0 * r,
                    -2.0 * r
                );
            }
            Marker::Square => {
                let _ = write!(
                    d,
                    "M{:.2},{:.2}h{}v{}h{}Z",
                    x - r,
                    y - r,
                    2.0 * r,
                    2.0 * r,
                    -2.0 * r
                );
            }
        }
    }
}

/// The figure as a standalone SVG document (UTF-8 text). Fails only on an invalid
/// figure ([`Figure::validate`]).
pub fn render_svg(fig: &Figure) -> Result<String> {
    fig.validate()?;
    let n = fig.panels.len();
    let entries = legend_entries(fig);
    let legend_w = entries
        .iter()
        .map(|(_, l)| 44.0 + text_width(l))
        .fold(120.0, f64::max);
    let legend_h = entries.len() as f64 * LEGEND_ROW + 8.0;
    let width = (MARGIN_LEFT + PLOT_W + LEGEND_GAP + legend_w + 12.0).ceil();
    let plots_h = n as f64 * PANEL_H + (n - 1) as f64 * PANEL_GAP;
    // A legend taller than the panels makes the figure taller, never overlaps the axis.
    let height = TITLE_H + plots_h.max(legend_h) + BOTTOM_H;
    let xa = x_axis(fig);
    let x_ticks = if xa.log {
        log_ticks(xa.lo, xa.hi)
    } else {
        linear_ticks(xa.lo, xa.hi, Quantity::Generic, false).1
    };
    let id = &fig.id;
    let right = MARGIN_LEFT + PLOT_W;

    let mut s = String::new();
    let _ = write!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" viewBox="0 0 {width} {height}" font-family="{FONT_FAMILY}, sans-serif" font-size="{FONT}" role="img" aria-label="{}">"#,
        esc(&fig.title)
    );
    let _ = write!(
        s,
        r#"<rect x="0" y="0" width="{width}" height="{height}" fill="white"/><text class="title" x="{:.1}" y="28" text-anchor="middle" font-size="16" font-weight="bold">{}</text>"#,
        MARGIN_LEFT + PLOT_W / 2.0,
        esc(&fig.title)
    );
    for (p, panel) in fig.panels.iter().enumerate() {
        let top = TITLE_H + p as f64 * (PANEL_H + PANEL_GAP);
        let bottom = top + PANEL_H;
        let (ext_lo, ext_hi) = y_extent(panel, &xa);
        let ((ylo, yhi), y_ticks) = match panel.y_range {
            Some((a, b)) => linear_ticks(a, b, panel.quantity, false),
            None => linear_ticks(ext_lo, ext_hi, panel.quantity, true),
        };
        let ya = YAxis {
            lo: ylo,
            hi: yhi,
            top,
        };
        let clip = format!("clip-{id}-{p}");
        let _ = write!(
            s,
            r#"<g class="panel" id="{id}-panel-{p}"><defs><clipPath id="{clip}"><rect x="{MARGIN_LEFT}" y="{top}" width="{PLOT_W}" height="{PANEL_H}"/></clipPath></defs>"#
        );
        // Grid and ticks.
        let mut grid = String::new();
        for t in &x_ticks {
            let x = xa.px(t.value);
            let (stroke, tick_len) = if t.label.is_some() {
                ("#c8c8c8", 7.0)
            } else {
                ("#ececec", 4.0)
            };
            let _ = write!(
                grid,
                r#"<line x1="{x:.2}" y1="{top}" x2="{x:.2}" y2="{bottom}" stroke="{stroke}"/><line x1="{x:.2}" y1="{bottom}" x2="{x:.2}" y2="{:.1}" stroke="black"/>"#,
                bottom - tick_len
            );
            if p == n - 1 {
                if let Some(l) = &t.label {
                    let _ = write!(
                        grid,
                        r#"<text x="{x:.2}" y="{:.1}" text-anchor="middle">{}</text>"#,
                        bottom + 18.0,
                        esc(l)
                    );
                }
            }
        }
        for t in &y_ticks {
            let y = ya.px(t.value);
            let _ = write!(
                grid,
                r##"<line x1="{MARGIN_LEFT}" y1="{y:.2}" x2="{right}" y2="{y:.2}" stroke="#d8d8d8"/><line x1="{MARGIN_LEFT}" y1="{y:.2}" x2="{:.1}" y2="{y:.2}" stroke="black"/><text x="{:.1}" y="{:.2}" text-anchor="end">{}</text>"##,
                MARGIN_LEFT + 6.0,
                MARGIN_LEFT - 6.0,
                y + FONT * 0.35,
                esc(t.label.as_deref().unwrap_or(""))
            );
        }
        s.push_str(&grid);
        // Data, clipped to the plot area: bands under curves under reference lines.
        let _ = write!(s, r#"<g clip-path="url(#{clip})">"#);
        for b in &panel.bands {
            let lo_runs = runs_band(&xa, &ya, b);
            for run in lo_runs {
                let mut d = String::new();
                path_d(&run, &mut d);
                d.push('Z');
                let _ = write!(
                    s,
                    r#"<path class="band" d="{d}" fill="{}" fill-opacity="0.18" stroke="none"/>"#,
                    color(b.color)
                );
            }
        }
        for h in &panel.hlines {
            if h.value.is_finite() {
                let y = ya.px(h.value);
                let _ = write!(
                    s,
                    r#"<line class="hline" x1="{MARGIN_LEFT}" y1="{y:.2}" x2="{right}" y2="{y:.2}" stroke="{}" stroke-width="{}"{}/>"#,
                    color(h.color),
                    h.width,
                    h.style.dasharray()
                );
            }
        }
        for v in &fig.vlines {
            if xa.usable(v.value) {
                let x = xa.px(v.value);
                let _ = write!(
                    s,
                    r#"<line class="vline" x1="{x:.2}" y1="{top}" x2="{x:.2}" y2="{bottom}" stroke="{}" stroke-width="{}"{}/>"#,
                    color(v.color),
                    v.width,
                    v.style.dasharray()
                );
            }
        }
        for ser in &panel.series {
            let mut d = String::new();
            let mut m = String::new();
            for run in runs(&xa, &ya, &ser.x, &ser.y) {
                path_d(&run, &mut d);
                if let Some(marker) = ser.marker {
                    marker_d(marker, &run, &mut m);
                }
            }
            if !d.is_empty() {
                let _ = write!(
                    s,
                    r#"<path class="series" data-label="{}" d="{d}" fill="none" stroke="{}" stroke-width="{}" stroke-linejoin="round"{}/>"#,
                    esc(&ser.label),
                    color(ser.color),
                    ser.width,
                    ser.style.dasharray()
                );
            }
            if !m.is_empty() {
                let _ = write!(
                    s,
                    r#"<path class="markers" data-label="{}" d="{m}" fill="none" stroke="{}" stroke-width="1.2"/>"#,
                    esc(&ser.label),
                    color(ser.color)
                );
            }
        }
        s.push_str("</g>");
        // Frame and y label.
        let _ = write!(
            s,
            r#"<rect x="{MARGIN_LEFT}" y="{top}" width="{PLOT_W}" height="{PANEL_H}" fill="none" stroke="black"/><text class="y-label" transform="translate({:.1},{:.1}) rotate(-90)" text-anchor="middle">{}</text>"#,
            22.0,
            top + PANEL_H / 2.0,
            esc(&panel.y_label)
        );
        s.push_str("</g>");
    }
    // The legend, in its own column right of the plots, from the top of the first panel.
    if !entries.is_empty() {
        let (lx, top) = (right + LEGEND_GAP, TITLE_H);
        let _ = write!(
            s,
            r##"<g class="legend"><rect x="{:.1}" y="{top:.1}" width="{:.1}" height="{legend_h:.1}" fill="white" stroke="#bbbbbb"/>"##,
            lx - 6.0,
            legend_w,
        );
        for (i, (sw, label)) in entries.iter().enumerate() {
            let y = top + 14.0 + i as f64 * LEGEND_ROW;
            let _ = write!(s, r#"<g class="legend-entry" data-label="{}">"#, esc(label));
            match sw {
                Swatch::Line(st, c, w, marker) => {
                    let _ = write!(
                        s,
                        r#"<line x1="{lx:.1}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}" stroke="{}" stroke-width="{}"{}/>"#,
                        lx + 28.0,
                        color(*c),
                        w.max(1.5),
                        st.dasharray()
                    );
                    if let Some(marker) = marker {
                        let mut m = String::new();
                        marker_d(*marker, &[(lx + 14.0, y)], &mut m);
                        let _ = write!(
                            s,
                            r#"<path d="{m}" fill="none" stroke="{}" stroke-width="1.2"/>"#,
                            color(*c)
                        );
                    }
                }
                Swatch::Fill(c) => {
                    let _ = write!(
                        s,
                        r#"<rect x="{lx:.1}" y="{:.1}" width="28" height="10" fill="{}" fill-opacity="0.35"/>"#,
                        y - 5.0,
                        color(*c)
                    );
                }
            }
            let _ = write!(
                s,
                r#"<text x="{:.1}" y="{:.1}">{}</text></g>"#,
                lx + 36.0,
                y + FONT * 0.35,
                esc(label)
            );
        }
        s.push_str("</g>");
    }
    let last_bottom = TITLE_H + n as f64 * PANEL_H + (n - 1) as f64 * PANEL_GAP;
    let _ = write!(
        s,
        r#"<text class="x-label" x="{:.1}" y="{:.1}" text-anchor="middle">{}</text></svg>"#,
        MARGIN_LEFT + PLOT_W / 2.0,
        last_bottom + 46.0,
        esc(&fig.x_label)
    );
    Ok(s)
}

/// Closed outlines (upper edge forward, lower edge back) of each run where the band's
/// x, y_lo and y_hi are all drawable.
fn runs_band(xa: &XAxis, ya: &YAxis, b: &Band) -> Vec<Vec<(f64, f64)>> {
    let mut out = Vec::new();
    let mut idx: Vec<usize> = Vec::new();
    let flush = |idx: &mut Vec<usize>, out: &mut Vec<Vec<(f64, f64)>>| {
        if idx.len() >= 2 {
            let mut pts: Vec<(f64, f64)> = idx
                .iter()
                .map(|&i| (xa.px(b.x[i]), ya.px(b.y_hi[i])))
                .collect();
            pts.extend(idx.iter().rev().map(|&i| (xa.px(b.x[i]), ya.px(b.y_lo[i]))));
            out.push(pts);
        }
        idx.clear();
    };
    for i in 0..b.x.len() {
        if xa.usable(b.x[i]) && b.y_lo[i].is_finite() && b.y_hi[i].is_finite() {
            idx.push(i);
        } else {
            flush(&mut idx, &mut out);
        }
    }
    flush(&mut idx, &mut out);
    out
}

/// Rasterises `svg` (as made by [`render_svg`]) at `scale` pixels per SVG unit into PNG
/// bytes, with DejaVu Sans from the `dejavu` crate as the only font.
pub fn svg_to_png(svg: &str, scale: f32) -> Result<Vec<u8>> {
    use resvg::{tiny_skia, usvg};
    let mut opt = usvg::Options::default();
    {
        let db = opt.fontdb_mut();
        db.load_font_data(dejavu::sans::regular().to_vec());
        db.load_font_data(dejavu::sans::bold().to_vec());
        db.set_sans_serif_family(FONT_FAMILY);
    }
    let tree = usvg::Tree::from_str(svg, &opt)
        .map_err(|e| Error::Numerics(format!("SVG could not be parsed for rasterising: {e}")))?;
    let size = tree.size().to_int_size().scale_by(scale).ok_or_else(|| {
        Error::Numerics(format!(
            "SVG size {:?} × {scale} is not drawable",
            tree.size()
        ))
    })?;
    let mut pixmap = tiny_skia::Pixmap::new(size.width(), size.height()).ok_or_else(|| {
        Error::Numerics(format!(
            "cannot allocate a {}×{} image",
            size.width(),
            size.height()
        ))
    })?;
    resvg::render(
        &tree,
        tiny_skia::Transform::from_scale(scale, scale),
        &mut pixmap.as_mut(),
    );
    pixmap
        .encode_png()
        .map_err(|e| Error::Numerics(format!("PNG encoding failed: {e}")))
}

/// PNG pixels per SVG unit in [`render_png`]: 2 gives a 1900-px-wide image of a Bode plot.
pub const PNG_SCALE: f32 = 2.0;

/// Renders `fig` to a PNG file at `path` (see [`svg_to_png`]).
pub fn render_png(fig: &Figure, path: &Path) -> Result<()> {
    let png = svg_to_png(&render_svg(fig)?, PNG_SCALE)?;
    std::fs::write(path, png).map_err(|source| Error::Io {
        path: path.display().to_string(),
        source,
    })
}

#[cfg(test)]
mod tests {
    use super::push_fixed2;

    #[test]
    fn fixed_two_decimals_are_the_formatters() {
        // Reference: the standard formatter's `{:.2}` (correctly rounded), on pixel-like
        // values, ties, tiny and huge values, negatives and non-finite ones.
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let mut values = vec![
            0.0,
            -0.0,
            0.005,
            0.015,
            0.125,
            -0.125,
            2.675,
            1.005,
            -0.001,
            0.01,
            99.995,
            1e12,
            -3e15,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            1e-300,
        ];
        for _ in 0..200_000 {
            let u = (next() >> 11) as f64 / (1u64 << 53) as f64;
            values.push((u - 0.3) * 2000.0);
            values.push(((next() % 200_000) as f64 - 50_000.0) / 100.0 + 0.005);
        }
        for x in values {
            let mut d = String::new();
            push_fixed2(&mut d, x);
            assert_eq!(d, format!("{x:.2}"), "{x:e}");
        }
    }

    use super::*;

    fn labels(t: &[Tick]) -> Vec<&str> {
        t.iter().filter_map(|t| t.label.as_deref()).collect()
    }

    fn two_panel() -> Figure {
        let x: Vec<f64> = (0..=50).map(|i| 10f64.powf(i as f64 / 10.0)).collect();
        let mut y: Vec<f64> = x.iter().map(|f| -20.0 * f.log10()).collect();
        y[20] = f64::NAN; // a gap
        let mut top = Panel::new("magnitude (dB)", Quantity::Decibel);
        top.series
            .push(Series::new("plant & <ctrl>", x.clone(), y.clone()));
        top.bands.push(Band {
            label: "uncertainty".into(),
            x: x.clone(),
            y_lo: y.iter().map(|v| v - 3.0).collect(),
            y_hi: y.iter().map(|v| v + 3.0).collect(),
            color: 1,
        });
        top.hlines
            .push(RefLine::new("0 dB", 0.0, LineStyle::Solid, 7));
        let mut bottom = Panel::new("phase (deg)", Quantity::Degree);
        bottom.series.push(
            Series::new("phase", x.clone(), x.iter().map(|_| -90.0).collect())
                .style(LineStyle::Dotted),
        );
        let mut f = Figure::new("test-fig", "Test figure", "frequency (Hz)", true);
        f.vlines
            .push(RefLine::new("fb", 30.0, LineStyle::Dashed, 2));
        f.panels = vec![top, bottom];
        f
    }

    #[test]
    fn decade_ticks_are_labelled_and_minor_ticks_are_not() {
        // Reference: definition of a log axis — labels at 10^k, unlabelled 2..9·10^k.
        let t = log_ticks(1.0, 1e5);
        assert_eq!(labels(&t), ["1", "10", "100", "1k", "10k", "100k"]);
        assert_eq!(t.iter().filter(|t| t.label.is_none()).count(), 5 * 8);
        assert_eq!(labels(&log_ticks(0.01, 0.1)), ["0.01", "0.1"]);
        assert_eq!(labels(&log_ticks(1e-6, 1e-4)), ["10⁻⁶", "10⁻⁵", "10⁻⁴"]);
        assert_eq!(labels(&log_ticks(1e11, 1e13)), ["100G", "10¹²", "10¹³"]);
        assert_eq!(labels(&log_ticks(1e9, 1e11)), ["1G", "10G", "100G"]);
    }

    #[test]
    fn short_log_ranges_label_the_minor_ticks() {
        // Reference: 20–80 Hz holds no decade; the 2..8·10¹ ticks must carry numbers.
        assert_eq!(
            labels(&log_ticks(20.0, 80.0)),
            ["20", "30", "40", "50", "60", "70", "80"]
        );
    }

    #[test]
    fn degree_and_decibel_axes_use_their_steps() {
        // Reference: the step lists of `Quantity` and at most 8 intervals.
        let ((lo, hi), t) = linear_ticks(-265.0, -95.0, Quantity::Degree, true);
        assert_eq!((lo, hi), (-270.0, -90.0));
        assert_eq!(
            labels(&t),
            ["−270", "−240", "−210", "−180", "−150", "−120", "−90"]
        );
        let ((lo, hi), t) = linear_ticks(-130.0, 80.0, Quantity::Decibel, true);
        assert_eq!((lo, hi), (-160.0, 120.0));
        assert_eq!(t.len(), 8);
        let ((lo, hi), t) = linear_ticks(0.013, 0.049, Quantity::Generic, true);
        assert!(
            (lo - 0.01).abs() < 1e-12 && (hi - 0.05).abs() < 1e-12,
            "{lo} {hi}"
        );
        assert_eq!(
            labels(&t),
            ["0.010", "0.015", "0.020", "0.025", "0.030", "0.035", "0.040", "0.045", "0.050"]
        );
    }

    #[test]
    fn svg_is_xml_with_axis_and_legend_labels() {
        // Reference: an independent XML parser (roxmltree); labels are the figure's own.
        let svg = render_svg(&two_panel()).unwrap();
        let doc = roxmltree::Document::parse(&svg).expect("valid XML");
        let texts: Vec<String> = doc
            .descendants()
            .filter(|n| n.has_tag_name("text"))
            .map(|n| n.text().unwrap_or("").to_string())
            .collect();
        for want in [
            "Test figure",
            "frequency (Hz)",
            "magnitude (dB)",
            "phase (deg)",
            "plant & <ctrl>",
            "uncertainty",
            "0 dB",
            "fb",
            "1",
            "10",
            "100",
            "1k",
            "10k",
            "100k",
        ] {
            assert!(
                texts.iter().any(|t| t == want),
                "no text `{want}` in {texts:?}"
            );
        }
        // x tick labels only under the bottom panel: each decade label appears once.
        assert_eq!(texts.iter().filter(|t| *t == "1k").count(), 1);
        // The NaN at index 20 splits the first series into two sub-paths.
        let series: Vec<_> = doc
            .descendants()
            .filter(|n| n.attribute("class") == Some("series"))
            .collect();
        assert_eq!(series.len(), 2);
        assert_eq!(series[0].attribute("d").unwrap().matches('M').count(), 2);
        assert_eq!(series[1].attribute("d").unwrap().matches('M').count(), 1);
        // The vertical reference line crosses both panels.
        let vl = doc
            .descendants()
            .filter(|n| n.attribute("class") == Some("vline"))
            .count();
        assert_eq!(vl, 2);
    }

    #[test]
    fn one_legend_per_figure_names_each_label_once() {
        // Reference: the figure's own labels, counted by an independent XML parser; the
        // same curve label in three panels (one curve per panel) is one legend entry.
        let x: Vec<f64> = (1..=20).map(f64::from).collect();
        let mut f = Figure::new("legend", "legend", "f (Hz)", true);
        for p in 0..3 {
            let mut panel = Panel::new(format!("y{p}"), Quantity::Generic);
            for (i, name) in ["a", "b"].iter().enumerate() {
                panel.series.push(
                    Series::new(
                        *name,
                        x.clone(),
                        x.iter().map(|v| v * (i + p) as f64).collect(),
                    )
                    .color(i),
                );
            }
            panel
                .hlines
                .push(RefLine::new("limit", 1.0, LineStyle::Dotted, 7));
            f.panels.push(panel);
        }
        f.panels[1].series[1] = f.panels[1].series[1].clone().marker(Marker::Square);
        let svg = render_svg(&f).unwrap();
        let doc = roxmltree::Document::parse(&svg).unwrap();
        let class = |c: &str| {
            doc.descendants()
                .filter(|n| n.attribute("class") == Some(c))
                .collect::<Vec<_>>()
        };
        assert_eq!(class("legend").len(), 1);
        let entries: Vec<&str> = class("legend-entry")
            .iter()
            .map(|n| n.attribute("data-label").unwrap())
            .collect();
        assert_eq!(entries, ["a", "b", "limit"]);
        // One path per curve, each naming its curve; the markers apart from the line.
        let paths: Vec<&str> = class("series")
            .iter()
            .map(|n| n.attribute("data-label").unwrap())
            .collect();
        assert_eq!(paths, ["a", "b", "a", "b", "a", "b"]);
        let markers = class("markers");
        assert_eq!(markers.len(), 1);
        // 20 squares: one "M…Z" per sample.
        assert_eq!(markers[0].attribute("d").unwrap().matches('Z').count(), 20);
        assert_eq!(class("y-label").len(), 3);
        assert_eq!(class("x-label").len(), 1);
    }

    #[test]
    fn the_legend_grows_the_figure_instead_of_overlapping() {
        // Reference: the layout constants; 30 entries need 30·20 + 8 px below the title.
        let mut f = Figure::new("tall", "tall", "x", false);
        let mut p = Panel::new("y", Quantity::Generic);
        for i in 0..30 {
            p.series.push(Series::new(
                format!("curve {i}"),
                vec![0.0, 1.0],
                vec![0.0, i as f64],
            ));
        }
        f.panels.push(p);
        let svg = render_svg(&f).unwrap();
        let doc = roxmltree::Document::parse(&svg).unwrap();
        let h: f64 = doc
            .root_element()
            .attribute("height")
            .unwrap()
            .parse()
            .unwrap();
        assert_eq!(h, TITLE_H + 30.0 * LEGEND_ROW + 8.0 + BOTTOM_H);
        let mut bad = f.clone();
        bad.panels[0].series[3].width = 0.0;
        let e = render_svg(&bad).unwrap_err().to_string();
        assert!(e.contains("`curve 3`.width"), "{e}");
    }

    #[test]
    fn undrawable_points_do_not_panic() {
        // Reference: NaN, ±∞ and x ≤ 0 on a log axis are gaps by the module's contract.
        let mut f = Figure::new("gaps", "gaps", "f (Hz)", true);
        let mut p = Panel::new("y", Quantity::Generic);
        p.series.push(Series::new(
            "s",
            vec![-1.0, 0.0, 1.0, 2.0, f64::NAN, 4.0, 5.0],
            vec![1.0, 2.0, f64::INFINITY, 3.0, 4.0, 1e300, -1e300],
        ));
        p.series
            .push(Series::new("all nan", vec![f64::NAN; 3], vec![f64::NAN; 3]));
        f.panels.push(p);
        let svg = render_svg(&f).unwrap();
        roxmltree::Document::parse(&svg).unwrap();
        assert!(!svg.contains("NaN") && !svg.contains("inf"));
    }

    #[test]
    fn invalid_figures_are_rejected_with_the_field_named() {
        // Reference: the validation rules of `Figure::validate`.
        let mut f = two_panel();
        f.panels[0].series[0].y.pop();
        let e = render_svg(&f).unwrap_err().to_string();
        assert!(
            e.contains("plant & <ctrl>") && e.contains("51 points but y has 50"),
            "{e}"
        );
        let mut f = two_panel();
        f.id = "../evil".into();
        assert!(render_svg(&f).unwrap_err().to_string().contains(".id"));
        let mut f = two_panel();
        f.panels.clear();
        assert!(render_svg(&f).is_err());
        let mut f = two_panel();
        f.panels = vec![f.panels[0].clone(); 4];
        assert!(render_svg(&f).is_err());
        let mut f = two_panel();
        f.x_range = Some((0.0, 10.0));
        assert!(render_svg(&f).unwrap_err().to_string().contains("log axis"));
    }

    fn decode(png_bytes: &[u8]) -> (u32, u32, Vec<u8>) {
        let mut r = png::Decoder::new(std::io::Cursor::new(png_bytes))
            .read_info()
            .unwrap();
        let mut buf = vec![0; r.output_buffer_size().unwrap()];
        let info = r.next_frame(&mut buf).unwrap();
        buf.truncate(info.buffer_size());
        (info.width, info.height, buf)
    }

    #[test]
    fn png_has_the_svg_size_and_renders_text() {
        // Reference: an independent PNG decoder; if the embedded font failed to load,
        // figures differing only in their title would rasterise identically.
        let f = two_panel();
        let svg = render_svg(&f).unwrap();
        let doc = roxmltree::Document::parse(&svg).unwrap();
        let w: f64 = doc
            .root_element()
            .attribute("width")
            .unwrap()
            .parse()
            .unwrap();
        let h: f64 = doc
            .root_element()
            .attribute("height")
            .unwrap()
            .parse()
            .unwrap();
        let (pw, ph, a) = decode(&svg_to_png(&svg, 2.0).unwrap());
        assert_eq!((pw, ph), ((2.0 * w) as u32, (2.0 * h) as u32));
        assert!(a.chunks(4).any(|p| p != &a[..4]), "blank image");
        let mut g = f.clone();
        g.title = "Another title".into();
        let (_, _, b) = decode(&svg_to_png(&render_svg(&g).unwrap(), 2.0).unwrap());
        let differing = a.chunks(4).zip(b.chunks(4)).filter(|(p, q)| p != q).count();
        assert!(
            differing > 500,
            "title text not rendered ({differing} px differ)"
        );
    }
}
