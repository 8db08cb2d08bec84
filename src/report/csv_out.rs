//! The data behind a figure as CSV, in long format (issue "design --report").
//!
//! One row per sample: `panel,kind,label,x,y`, where `kind` is `series`, `band_lower`,
//! `band_upper`, `hline` (y = its value, x empty) or `vline` (x = its value, y empty,
//! panel empty). Long format was chosen over one column per curve because curves of one
//! panel need not share an x grid. Numbers are written with Rust's shortest round-trip
//! formatting (`{}` on `f64`), so parsing a cell with `str::parse::<f64>` gives back the
//! exact value; non-finite samples appear as `NaN`, `inf`, `-inf`.

use std::path::Path;

use crate::error::{Error, Result};
use crate::report::figure::Figure;

pub const HEADER: [&str; 5] = ["panel", "kind", "label", "x", "y"];

fn num(v: f64) -> String {
    format!("{v}")
}

/// The CSV text of `fig`'s data (header first, RFC 4180 quoting of labels).
pub fn figure_csv(fig: &Figure) -> Result<String> {
    fig.validate()?;
    let csv_err = |e: csv::Error| Error::Numerics(format!("CSV writing failed: {e}"));
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(HEADER).map_err(csv_err)?;
    for (p, panel) in fig.panels.iter().enumerate() {
        let ps = p.to_string();
        for s in &panel.series {
            for (x, y) in s.x.iter().zip(&s.y) {
                w.write_record([&ps, "series", &s.label, &num(*x), &num(*y)])
                    .map_err(csv_err)?;
            }
        }
        for b in &panel.bands {
            for (kind, ys) in [("band_lower", &b.y_lo), ("band_upper", &b.y_hi)] {
                for (x, y) in b.x.iter().zip(ys) {
                    w.write_record([&ps, kind, &b.label, &num(*x), &num(*y)])
                        .map_err(csv_err)?;
                }
            }
        }
        for h in &panel.hlines {
            w.write_record([&ps, "hline", &h.label, "", &num(h.value)])
                .map_err(csv_err)?;
        }
    }
    for v in &fig.vlines {
        w.write_record(["", "vline", &v.label, &num(v.value), ""])
            .map_err(csv_err)?;
    }
    let bytes = w
        .into_inner()
        .map_err(|e| Error::Numerics(format!("CSV writing failed: {e}")))?;
    String::from_utf8(bytes).map_err(|e| Error::Numerics(format!("CSV is not UTF-8: {e}")))
}

/// Writes [`figure_csv`] to `path`.
pub fn write_figure_csv(fig: &Figure, path: &Path) -> Result<()> {
    std::fs::write(path, figure_csv(fig)?).map_err(|source| Error::Io {
        path: path.display().to_string(),
        source,
    })
}
