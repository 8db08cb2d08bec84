//! The data behind a figure as CSV, in long format (issue "design --report").
//!
//! One row per sample: `panel,kind,label,x,y`, where `kind` is `series`, `band_lower`,
//! `band_upper`, `hline` (y = its value, x empty) or `vline` (x = its value, y empty,
//! panel empty). Long format was chosen over one column per curve because curves of one
//! panel need not share an x grid. Numbers are written with Rust's shortest round-trip
//! formatting (`{}` on `f64`), so parsing a cell with `str::parse::<f64>` gives back the
//! exact value. A sample that does not exist (a gap in the curve: a NaN or an infinity
//! in the figure's data) is an empty `y` field, as in the `analyze` tables: no CSV holds
//! `NaN` or `inf`.

use crate::report::figure::Figure;
use resetshape::error::{Error, Result};

pub const HEADER: [&str; 5] = ["panel", "kind", "label", "x", "y"];

fn num(v: f64) -> String {
    if v.is_finite() {
        format!("{v}")
    } else {
        String::new()
    }
}

/// A CSV table written with the `csv` crate (quoting where a field needs it).
pub(crate) struct CsvText(csv::Writer<Vec<u8>>);

impl CsvText {
    pub(crate) fn new(header: &[&str]) -> Result<Self> {
        let mut t = Self(csv::Writer::from_writer(Vec::new()));
        t.row(header)?;
        Ok(t)
    }

    pub(crate) fn row<S: AsRef<[u8]>>(&mut self, fields: &[S]) -> Result<()> {
        self.0.write_record(fields).map_err(csv_error)
    }

    pub(crate) fn finish(self) -> Result<String> {
        let bytes = self
            .0
            .into_inner()
            .map_err(|e| Error::Numerics(format!("cannot write CSV: {e}")))?;
        String::from_utf8(bytes).map_err(|e| Error::Numerics(format!("cannot write CSV: {e}")))
    }
}

fn csv_error(e: csv::Error) -> Error {
    Error::Numerics(format!("cannot write CSV: {e}"))
}

/// The CSV text of `fig`'s data (header first, RFC 4180 quoting of labels).
pub fn figure_csv(fig: &Figure) -> Result<String> {
    fig.validate()?;
    let mut w = CsvText::new(&HEADER)?;
    for (p, panel) in fig.panels.iter().enumerate() {
        let ps = p.to_string();
        for s in &panel.series {
            for (x, y) in s.x.iter().zip(&s.y) {
                w.row(&[&ps, "series", &s.label, &num(*x), &num(*y)])?;
            }
        }
        for b in &panel.bands {
            for (kind, ys) in [("band_lower", &b.y_lo), ("band_upper", &b.y_hi)] {
                for (x, y) in b.x.iter().zip(ys) {
                    w.row(&[&ps, kind, &b.label, &num(*x), &num(*y)])?;
                }
            }
        }
        for h in &panel.hlines {
            w.row(&[&ps, "hline", &h.label, "", &num(h.value)])?;
        }
    }
    for v in &fig.vlines {
        w.row(&["", "vline", &v.label, &num(v.value), ""])?;
    }
    w.finish()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::figure::{Band, LineStyle, Panel, Quantity, RefLine, Series};

    #[test]
    fn csv_re_reads_to_the_same_bits() {
        // Reference: an independent CSV reader (the csv crate) and `str::parse::<f64>`,
        // compared bit for bit with values that stress shortest round-trip formatting.
        let tricky = vec![
            1.0 / 3.0,
            0.1 + 0.2,
            5e-324,
            -1e-300,
            f64::MAX,
            -0.0,
            123456789.12345679,
            f64::NAN,
            f64::INFINITY,
        ];
        let x: Vec<f64> = (1..=tricky.len()).map(|i| i as f64 * 1.1).collect();
        let mut p = Panel::new("y", Quantity::Generic);
        p.series.push(Series::new(
            "a, \"quoted\" label",
            x.clone(),
            tricky.clone(),
        ));
        p.bands.push(Band {
            label: "band".into(),
            x: x.clone(),
            y_lo: tricky.iter().map(|v| v * 0.5).collect(),
            y_hi: tricky.iter().map(|v| v * 2.0).collect(),
            color: 0,
        });
        p.hlines
            .push(RefLine::new("h", -180.0 + 60.0, LineStyle::Dashed, 1));
        let mut f = Figure::new("csv", "csv", "x", false);
        f.panels.push(p);
        f.vlines
            .push(RefLine::new("v", 2.0f64.sqrt(), LineStyle::Dotted, 2));
        let text = figure_csv(&f).unwrap();
        let mut r = csv::Reader::from_reader(text.as_bytes());
        assert_eq!(r.headers().unwrap(), HEADER.as_slice());
        let rows: Vec<csv::StringRecord> = r.records().map(|r| r.unwrap()).collect();
        assert_eq!(rows.len(), 3 * tricky.len() + 2);
        // An empty field is a sample that does not exist (NaN and infinities alike).
        let parse = |s: &str| {
            if s.is_empty() {
                f64::NAN
            } else {
                s.parse::<f64>().unwrap()
            }
        };
        let same = |a: f64, b: f64| a.to_bits() == b.to_bits() || (a.is_nan() && !b.is_finite());
        let expect: Vec<(&str, &Vec<f64>)> = vec![
            ("series", &f.panels[0].series[0].y),
            ("band_lower", &f.panels[0].bands[0].y_lo),
            ("band_upper", &f.panels[0].bands[0].y_hi),
        ];
        for (k, (kind, ys)) in expect.iter().enumerate() {
            for i in 0..tricky.len() {
                let row = &rows[k * tricky.len() + i];
                assert_eq!(&row[0], "0");
                assert_eq!(&row[1], *kind);
                assert!(same(parse(&row[3]), x[i]), "x {}", &row[3]);
                assert!(
                    same(parse(&row[4]), ys[i]),
                    "{kind}[{i}]: {} vs {}",
                    &row[4],
                    ys[i]
                );
            }
        }
        assert_eq!(&rows[0][2], "a, \"quoted\" label");
        let h = &rows[3 * tricky.len()];
        assert_eq!((&h[1], &h[3], parse(&h[4])), ("hline", "", -120.0));
        let v = &rows[3 * tricky.len() + 1];
        assert_eq!((&v[0], &v[1], &v[4]), ("", "vline", ""));
        assert!(same(parse(&v[3]), 2.0f64.sqrt()));
    }
}
