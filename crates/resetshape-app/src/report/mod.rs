//! `resetshape design --report DIR`: figures, their data as CSV, and a self-contained
//! HTML report.
//!
//! - [`figure`]: a typed [`Figure`](figure::Figure) (1–3 stacked panels on a shared, usually
//!   logarithmic, frequency axis) rendered to SVG and PNG;
//! - [`csv_out`]: the numbers behind a figure, re-readable exactly;
//! - [`html`]: [`Report`](html::Report) → `index.html` + one SVG/PNG/CSV per figure;
//! - [`figures`]: the design figures built from the library's results (Bode of the loop);
//! - [`design_report`]: the whole `design` report — Table 1 and 2, the time-domain table
//!   and every figure (it still evaluates the loop curves and runs the time-domain
//!   comparison it shows);
//! - [`verify_figure`]: the `verify --report` figure (overshoot over travel against the band).

pub mod csv_out;
pub mod design_report;
pub mod figure;
pub mod figures;
pub mod html;
pub mod verify_figure;

pub use figure::{
    render_png, render_svg, Band, Figure, LineStyle, Panel, Quantity, RefLine, Series,
};
pub use html::{write_report, Report, Section, Table};
