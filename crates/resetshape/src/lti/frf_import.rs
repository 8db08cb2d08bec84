//! Reading a measured FRF in the formats instruments and scripts write (issue 30 item 1):
//! frequency in Hz or rad/s, the response as re/im or as magnitude (linear or dB) and
//! phase (degrees or radians), in any column order, optionally a coherence column and a
//! `set` column (one file holding several FRFs, e.g. one per drive amplitude).
//!
//! The text is read line by line (line numbers are those of the user's file):
//! - comment lines start with `#` (Keysight), `!` (Copper Mountain, Touchstone), `*` (`.frd`
//!   text files) or `%` (MATLAB); lines holding only white space are skipped;
//! - the first line whose fields are all numbers (all but one, with three or more: a `set`
//!   label) starts the data; the last line before it
//!   whose fields are all recognised column names ([`Column::recognise`], a comment line
//!   too, its comment character removed) is the header;
//! - fields are separated by tab, `;`, `,` or white space, whichever the first data row
//!   uses first in that order (`,` only when the decimal mark is `.`);
//! - without a header, the columns come from [`ImportOptions::columns`] (the `columns` key),
//!   or, for a `.frd` file (its name ends in `.frd` or its comments start with `*`), the
//!   audio convention `f_hz, mag_db, phase_deg`; any other headerless file is refused: three
//!   numbers a row could be `f, re, im` as well as `f, dB, deg`, and a guess would be silent.
//!
//! Every data row must have as many fields as there are columns, each a finite number; the
//! frequencies of each member must increase strictly. Rows whose coherence is below
//! [`ImportOptions::min_coherence`] are dropped and counted. The phase is unwrapped by
//! [`Frf::new`] (from the lowest frequency's principal value).

use num_complex::Complex64;
use std::f64::consts::PI;

use crate::data_text::clip;
use crate::error::{short, Error, Result};
use crate::limits::{MAX_FREQUENCY_HZ, MAX_FRF_SAMPLES, MIN_FREQUENCY_HZ};
use crate::lti::frf::Frf;

/// What a column of the file holds; [`Column::name`] is its name in the `columns` key.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Column {
    /// Frequency (Hz).
    FHz,
    /// Frequency (rad/s).
    FRadS,
    /// Real part of the response.
    Re,
    /// Imaginary part of the response.
    Im,
    /// Magnitude, linear (the response's own units).
    Mag,
    /// Magnitude in dB (`20 log10 |G|`).
    MagDb,
    /// Phase (degrees).
    PhaseDeg,
    /// Phase (radians).
    PhaseRad,
    /// Coherence, in [0, 1].
    Coherence,
    /// The member of a set the row belongs to (any label).
    Set,
    /// A column that is read past.
    Skip,
}

impl Column {
    /// Every column, in the order of the documentation.
    pub const ALL: [Column; 11] = [
        Column::FHz,
        Column::FRadS,
        Column::Re,
        Column::Im,
        Column::Mag,
        Column::MagDb,
        Column::PhaseDeg,
        Column::PhaseRad,
        Column::Coherence,
        Column::Set,
        Column::Skip,
    ];

    /// The name of the column in the `columns` key and in the import summary.
    pub fn name(self) -> &'static str {
        match self {
            Column::FHz => "f_hz",
            Column::FRadS => "f_rad_s",
            Column::Re => "re",
            Column::Im => "im",
            Column::Mag => "mag",
            Column::MagDb => "mag_db",
            Column::PhaseDeg => "phase_deg",
            Column::PhaseRad => "phase_rad",
            Column::Coherence => "coherence",
            Column::Set => "set",
            Column::Skip => "skip",
        }
    }

    /// The column named exactly `name` (as in the `columns` key).
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|c| c.name() == name)
    }

    /// The column a header field names, case-insensitive, the unit in brackets,
    /// parentheses, after `/` or `_` (`Frequency (Hz)`, `Freq [Hz]`, `Mag(dB)`,
    /// `Phase/deg`, `f_rad_s`); `None` when the name or its unit is not one of
    /// [`HEADER_SPELLINGS`]. A frequency without a unit is in Hz; a magnitude without a
    /// unit (or with a physical one, `Magnitude (um/V)`) is linear; a phase must say its
    /// unit.
    pub fn recognise(field: &str) -> Option<Self> {
        let lower = field.trim().trim_matches('"').trim().to_lowercase();
        if let Some(c) = Self::from_name(&lower) {
            return (c != Column::Skip).then_some(c);
        }
        let spaced: String = lower
            .chars()
            .map(|c| match c {
                '(' | ')' | '[' | ']' | '_' | '/' | '-' | ',' | ':' => ' ',
                c => c,
            })
            .collect();
        let words: Vec<&str> = spaced.split_whitespace().collect();
        let (&first, rest) = words.split_first()?;
        let unit = rest.join(" ");
        let unit = unit.trim_start_matches("part").trim();
        let quantity = HEADER_SPELLINGS
            .iter()
            .find(|(_, names)| names.contains(&first))
            .map(|(q, _)| *q)?;
        match quantity {
            Quantity::Frequency => match unit {
                "" | "hz" => Some(Column::FHz),
                "rad s" | "rad sec" | "rad per s" | "rps" => Some(Column::FRadS),
                _ => None,
            },
            Quantity::AngularFrequency => match unit {
                "" | "rad s" | "rad sec" | "rps" => Some(Column::FRadS),
                _ => None,
            },
            Quantity::Magnitude => match unit {
                "db" => Some(Column::MagDb),
                u if ANGLE_UNITS.contains(&u) || u == "hz" => None,
                _ => Some(Column::Mag),
            },
            Quantity::Phase => match unit {
                "deg" | "degree" | "degrees" | "°" => Some(Column::PhaseDeg),
                "rad" | "radian" | "radians" => Some(Column::PhaseRad),
                _ => None,
            },
            Quantity::Real => Some(Column::Re),
            Quantity::Imaginary => Some(Column::Im),
            Quantity::Coherence => (unit.is_empty()).then_some(Column::Coherence),
        }
    }
}

const ANGLE_UNITS: [&str; 7] = ["deg", "degree", "degrees", "°", "rad", "radian", "radians"];

/// The quantity a header name stands for, before its unit decides the column.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    Frequency,
    AngularFrequency,
    Magnitude,
    Phase,
    Real,
    Imaginary,
    Coherence,
}

/// The first word of a recognised header field (lower case), by quantity; the unit words
/// that follow decide the column ([`Column::recognise`]): `hz`, `rad/s` for a frequency;
/// `db` or anything else (linear) for a magnitude; `deg`/`degrees`/`°`, `rad`/`radians`
/// for a phase.
pub const HEADER_SPELLINGS: [(Quantity, &[&str]); 7] = [
    (
        Quantity::Frequency,
        &["f", "freq", "frequency", "frequencies"],
    ),
    (Quantity::AngularFrequency, &["omega", "w"]),
    (
        Quantity::Magnitude,
        &[
            "mag",
            "magnitude",
            "gain",
            "amplitude",
            "amp",
            "abs",
            "spl",
            "level",
        ],
    ),
    (Quantity::Phase, &["phase", "phi", "angle", "arg"]),
    (Quantity::Real, &["re", "real"]),
    (Quantity::Imaginary, &["im", "imag", "imaginary"]),
    (Quantity::Coherence, &["coherence", "coh"]),
];

/// The decimal mark of the numbers in the file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum DecimalMark {
    #[default]
    Point,
    /// `1,5`: fields are then separated by `;`, tab or white space.
    Comma,
}

/// How to read the file; [`Default`] reads what the header says, `.` decimals, every row.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ImportOptions {
    /// The columns in file order, overriding the header (the `columns` key).
    pub columns: Option<Vec<Column>>,
    pub decimal: DecimalMark,
    /// Rows whose coherence is below this are dropped (needs a coherence column).
    pub min_coherence: Option<f64>,
}

/// Where the column meanings came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ColumnSource {
    /// The file's header (its line).
    Header(usize),
    /// [`ImportOptions::columns`].
    Given,
    /// The `.frd` convention `f_hz, mag_db, phase_deg`.
    FrdConvention,
}

/// What the importer understood: the numbers of the import summary line.
#[derive(Debug, Clone, PartialEq)]
pub struct ImportSummary {
    /// The member's label (the `set` column's value), `None` for a file of one FRF.
    pub member: Option<String>,
    /// Points kept.
    pub points: usize,
    pub f_min_hz: f64,
    pub f_max_hz: f64,
    pub columns: Vec<Column>,
    pub source: ColumnSource,
    /// Points dropped for a coherence below `min_coherence`.
    pub dropped_low_coherence: usize,
    pub min_coherence: Option<f64>,
}

/// One FRF of the file with what was understood.
#[derive(Debug, Clone)]
pub struct ImportedFrf {
    pub frf: Frf,
    pub summary: ImportSummary,
    /// The coherence γ² of each sample of `frf` (in its order), when the file has a
    /// coherence column; the fit's weights ([`crate::lti::vector_fit::coherence_weights`]).
    pub coherence: Option<Vec<f64>>,
}

const COMMENT_MARKS: [char; 4] = ['#', '!', '*', '%'];

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Separator {
    Tab,
    Semicolon,
    Comma,
    Space,
}

impl Separator {
    fn of(line: &str, decimal: DecimalMark) -> Self {
        if line.contains('\t') {
            Separator::Tab
        } else if line.contains(';') {
            Separator::Semicolon
        } else if decimal == DecimalMark::Point && line.contains(',') {
            Separator::Comma
        } else {
            Separator::Space
        }
    }

    fn split(self, line: &str) -> Vec<&str> {
        let fields: Vec<&str> = match self {
            Separator::Tab => line.split('\t').collect(),
            Separator::Semicolon => line.split(';').collect(),
            Separator::Comma => line.split(',').collect(),
            Separator::Space => {
                return line
                    .split_whitespace()
                    .map(|f| f.trim_matches('"'))
                    .collect()
            }
        };
        let mut fields: Vec<&str> = fields
            .into_iter()
            .map(|f| f.trim().trim_matches('"').trim())
            .collect();
        // A trailing separator (`1;2;3;`) is not an empty last column.
        if fields.len() > 1 && fields.last() == Some(&"") {
            fields.pop();
        }
        fields
    }

    /// Header fields: with white space as separator, a unit in brackets joins the word
    /// before it (`Frequency (Hz) Gain (dB)` is two fields).
    fn split_header(self, line: &str) -> Vec<String> {
        if self != Separator::Space {
            return self.split(line).into_iter().map(String::from).collect();
        }
        let mut fields: Vec<String> = Vec::new();
        for word in line.split_whitespace() {
            match fields.last_mut() {
                Some(last) if word.starts_with('(') || word.starts_with('[') => {
                    last.push(' ');
                    last.push_str(word);
                }
                _ => fields.push(word.to_string()),
            }
        }
        fields
    }
}

fn comment_body(line: &str) -> Option<&str> {
    let t = line.trim_start();
    t.starts_with(COMMENT_MARKS).then(|| t[1..].trim())
}

fn parse_number(s: &str, decimal: DecimalMark) -> Option<f64> {
    match decimal {
        DecimalMark::Point => s.parse().ok(),
        DecimalMark::Comma => {
            if s.contains('.') {
                return None;
            }
            s.replace(',', ".").parse().ok()
        }
    }
}

/// The columns a header line names, if it names recognised columns only.
fn header_columns(fields: &[String]) -> Option<Vec<Column>> {
    if fields.is_empty() {
        return None;
    }
    fields
        .iter()
        .map(|f| {
            if f.trim().eq_ignore_ascii_case("set") {
                Some(Column::Set)
            } else {
                Column::recognise(f)
            }
        })
        .collect()
}

/// The complete set of columns or what is wrong with it.
fn check_columns(columns: &[Column]) -> std::result::Result<(), String> {
    let count = |c: &[Column]| columns.iter().filter(|x| c.contains(x)).count();
    let freq = count(&[Column::FHz, Column::FRadS]);
    let cart = (count(&[Column::Re]), count(&[Column::Im]));
    let polar = (
        count(&[Column::Mag, Column::MagDb]),
        count(&[Column::PhaseDeg, Column::PhaseRad]),
    );
    for c in [Column::Coherence, Column::Set] {
        if count(&[c]) > 1 {
            return Err(format!("`{}` appears more than once", c.name()));
        }
    }
    if freq != 1 {
        return Err(format!(
            "needs exactly one frequency column (f_hz or f_rad_s), has {freq}"
        ));
    }
    match (cart, polar) {
        ((1, 1), (0, 0)) | ((0, 0), (1, 1)) => Ok(()),
        _ => Err(
            "needs the response as re and im, or as one magnitude (mag or mag_db) and one \
             phase (phase_deg or phase_rad)"
                .into(),
        ),
    }
}

fn names(columns: &[Column]) -> String {
    columns
        .iter()
        .map(|c| c.name())
        .collect::<Vec<_>>()
        .join(", ")
}

/// A member being read: its rows so far.
struct Member {
    label: Option<String>,
    f_hz: Vec<f64>,
    values: Vec<Complex64>,
    /// The coherence of each kept row (empty without a coherence column).
    coherence: Vec<f64>,
    /// Frequency and line of the member's last row (kept or dropped).
    last: Option<(f64, usize)>,
    dropped: usize,
}

/// Reads every FRF of `text` (the file `name`, which names the errors): one, or one per
/// label of a `set` column in the order they first appear.
///
/// # Errors
/// [`Error::Data`] naming the file, and the line where the fault is: a header it does not
/// recognise or no header (both say what was seen and the `columns` key), an incomplete
/// set of columns, a row with a missing, empty or non-finite field, a frequency outside
/// `[MIN_FREQUENCY_HZ, MAX_FREQUENCY_HZ]` or not above the member's previous one, a
/// coherence outside [0, 1], more than [`MAX_FRF_SAMPLES`] points, no data rows.
///
/// # Example
/// ```
/// use resetshape::lti::frf_import::{import, ImportOptions, Column};
/// let text = "# Keysight E5061B\nFrequency (Hz), Gain (dB), Phase (deg)\n\
///             10, 20, -90\n100, 0, -180\n";
/// let got = import(text, "stage.csv", &ImportOptions::default()).unwrap();
/// let s = &got[0].summary;
/// assert_eq!(s.columns, [Column::FHz, Column::MagDb, Column::PhaseDeg]);
/// assert_eq!((s.points, s.f_min_hz, s.f_max_hz), (2, 10.0, 100.0));
/// let g = got[0].frf.response(2.0 * std::f64::consts::PI * 10.0);
/// assert!((g - num_complex::Complex64::new(0.0, -10.0)).norm() < 1e-12);
/// ```
pub fn import(text: &str, name: &str, options: &ImportOptions) -> Result<Vec<ImportedFrf>> {
    let err = |reason: String| Error::Data {
        path: name.to_string(),
        reason,
    };
    if let Some(m) = options.min_coherence {
        if !(0.0..=1.0).contains(&m) {
            return Err(err(format!(
                "min_coherence must lie in [0, 1], got {}",
                short(m)
            )));
        }
    }
    let decimal = options.decimal;
    let text = crate::data_text::normalised(text);
    let lines: Vec<&str> = text.split('\n').collect();

    // The first data row: a non-comment line whose fields are numbers (NaN and inf
    // included: they are refused below, with their line), all but one when there are
    // three or more (a `set` label, or a field the rows below report).
    let is_data = |line: &str| {
        let fields = Separator::of(line, decimal).split(line);
        let numbers = fields
            .iter()
            .filter(|f| parse_number(f, decimal).is_some())
            .count();
        !fields.is_empty()
            && (numbers == fields.len() || (fields.len() >= 3 && numbers + 1 == fields.len()))
    };
    let first = lines
        .iter()
        .position(|l| !l.trim().is_empty() && comment_body(l).is_none() && is_data(l));
    let Some(first) = first else {
        let seen = lines
            .iter()
            .find(|l| !l.trim().is_empty() && comment_body(l).is_none());
        return Err(err(match seen {
            None => "no data rows (a header such as `f_hz,re,im` and one row per \
                     frequency, or set `columns`)"
                .to_string(),
            Some(l) if header_columns(&Separator::of(l, decimal).split_header(l)).is_some() => {
                "no data rows".to_string()
            }
            Some(l) => format!(
                "no line of numbers; the first line that is not a comment is `{}`: \
                 expected a header such as `f_hz,re,im` or `Frequency (Hz), Gain (dB), \
                 Phase (deg)` and rows of numbers{}",
                clip(l.trim()),
                decimal_hint(l, decimal)
            ),
        }));
    };
    let sep = Separator::of(lines[first], decimal);

    // The header: the last line before the data whose fields are recognised columns.
    let mut header: Option<(usize, Vec<Column>)> = None;
    let mut unrecognised: Option<(usize, String)> = None;
    for (i, l) in lines[..first].iter().enumerate() {
        if l.trim().is_empty() {
            continue;
        }
        let body = comment_body(l).unwrap_or(l);
        let fields = sep.split_header(body);
        match header_columns(&fields) {
            Some(c) => header = Some((i + 1, c)),
            None if comment_body(l).is_none() => unrecognised = Some((i + 1, l.to_string())),
            None => {}
        }
    }
    let frd_named = name.to_lowercase().ends_with(".frd")
        || lines[..first]
            .iter()
            .any(|l| l.trim_start().starts_with('*'));
    let (columns, source) = match (&options.columns, header, unrecognised) {
        (Some(c), _, _) => (c.clone(), ColumnSource::Given),
        (None, Some((line, c)), _) => (c, ColumnSource::Header(line)),
        (None, None, Some((line, text))) => {
            let fields = sep.split_header(&text);
            let unknown: Vec<String> = fields
                .iter()
                .filter(|f| header_columns(std::slice::from_ref(f)).is_none())
                .map(|f| format!("`{}`", clip(f)))
                .collect();
            return Err(err(format!(
                "line {line}: the header `{}` has columns resetshape does not recognise \
                 ({}); name them with the `columns` key, e.g. columns = [\"f_hz\", \
                 \"mag_db\", \"phase_deg\"] (names: {}), or write the header `f_hz,re,im`",
                clip(text.trim()),
                unknown.join(", "),
                names(&Column::ALL)
            )));
        }
        (None, None, None) if frd_named => (
            vec![Column::FHz, Column::MagDb, Column::PhaseDeg],
            ColumnSource::FrdConvention,
        ),
        (None, None, None) => {
            let n = sep.split(lines[first]).len();
            return Err(err(format!(
                "line {}: a row of {n} numbers and no header naming the columns; set the \
                 `columns` key (e.g. columns = [\"f_hz\", \"re\", \"im\"] or [\"f_hz\", \
                 \"mag_db\", \"phase_deg\"]; names: {}) or add a header such as `f_hz,re,im`",
                first + 1,
                names(&Column::ALL)
            )));
        }
    };
    check_columns(&columns).map_err(|reason| {
        err(format!(
            "columns {}: {reason}, e.g. the header `f_hz,re,im`{}",
            names(&columns),
            match source {
                ColumnSource::Header(l) => format!(" (header on line {l}; or set `columns`)"),
                ColumnSource::Given => " (the `columns` key)".to_string(),
                ColumnSource::FrdConvention => String::new(),
            }
        ))
    })?;
    if options.min_coherence.is_some() && !columns.contains(&Column::Coherence) {
        return Err(err(format!(
            "min_coherence is set but the columns ({}) have no coherence",
            names(&columns)
        )));
    }
    let at = |c: Column| columns.iter().position(|&x| x == c);
    let f_col = at(Column::FHz).or(at(Column::FRadS)).expect("checked");
    let f_scale = if at(Column::FHz).is_some() {
        1.0
    } else {
        1.0 / (2.0 * PI)
    };

    let mut members: Vec<Member> = Vec::new();
    let mut kept = 0usize;
    for (i, l) in lines.iter().enumerate().skip(first) {
        let line = i + 1;
        if l.trim().is_empty() || comment_body(l).is_some() {
            continue;
        }
        let fields = sep.split(l);
        if fields.len() != columns.len() {
            return Err(err(format!(
                "line {line}: {} fields, the columns are {} ({})",
                fields.len(),
                columns.len(),
                names(&columns)
            )));
        }
        let num = |k: usize| -> Result<f64> {
            let s = fields[k];
            let what = columns[k].name();
            if s.is_empty() {
                return Err(err(format!("line {line}: {what} is empty")));
            }
            let x = parse_number(s, decimal).ok_or_else(|| {
                err(format!(
                    "line {line}: {what} `{}` is not a number{}",
                    clip(s),
                    decimal_hint(s, decimal)
                ))
            })?;
            if x.is_finite() {
                Ok(x)
            } else {
                Err(err(format!("line {line}: {what} must be finite, got {s}")))
            }
        };
        let label = at(Column::Set).map(|k| fields[k].to_string());
        if label.as_deref() == Some("") {
            return Err(err(format!("line {line}: set is empty")));
        }
        let f_hz = num(f_col)? * f_scale;
        if !(MIN_FREQUENCY_HZ..=MAX_FREQUENCY_HZ).contains(&f_hz) {
            return Err(err(format!(
                "line {line}: f_hz must be a frequency in [{MIN_FREQUENCY_HZ:e}, \
                 {MAX_FREQUENCY_HZ:e}] Hz, got {}",
                short(f_hz)
            )));
        }
        let value = response(&columns, &num)?;
        let coherence = match at(Column::Coherence) {
            Some(k) => {
                let c = num(k)?;
                if !(0.0..=1.0).contains(&c) {
                    return Err(err(format!(
                        "line {line}: coherence must lie in [0, 1], got {}",
                        fields[k]
                    )));
                }
                Some(c)
            }
            None => None,
        };
        let m = match members.iter().position(|m| m.label == label) {
            Some(m) => m,
            None => {
                members.push(Member {
                    label: label.clone(),
                    f_hz: Vec::new(),
                    values: Vec::new(),
                    coherence: Vec::new(),
                    last: None,
                    dropped: 0,
                });
                members.len() - 1
            }
        };
        let member = &mut members[m];
        if let Some((prev, prev_line)) = member.last {
            if f_hz <= prev {
                return Err(err(format!(
                    "line {line}: frequencies must increase strictly{} ({} Hz on line \
                     {prev_line}, then {} Hz){}",
                    label
                        .as_deref()
                        .map(|s| format!(" within set `{}`", clip(s)))
                        .unwrap_or_default(),
                    short(prev),
                    short(f_hz),
                    if f_hz == prev { ": a duplicate" } else { "" }
                )));
            }
        }
        member.last = Some((f_hz, line));
        if let (Some(c), Some(min)) = (coherence, options.min_coherence) {
            if c < min {
                member.dropped += 1;
                continue;
            }
        }
        if value.norm() == 0.0 {
            return Err(err(format!("line {line}: the response is exactly zero")));
        }
        if kept == MAX_FRF_SAMPLES {
            return Err(err(format!(
                "line {line}: more than {MAX_FRF_SAMPLES} samples; the design's work grows \
                 with them (docs/limits.md): resample the FRF"
            )));
        }
        kept += 1;
        member.f_hz.push(f_hz);
        member.values.push(value);
        member.coherence.extend(coherence);
    }
    members
        .into_iter()
        .map(|m| {
            let label = m.label.clone();
            let frf_name = match &label {
                Some(l) => format!("{name} [set {l}]"),
                None => name.to_string(),
            };
            if m.f_hz.len() < 2 {
                return Err(err(format!(
                    "{}{} points left{}: an FRF needs at least 2",
                    label
                        .as_deref()
                        .map(|l| format!("set `{}`: ", clip(l)))
                        .unwrap_or_default(),
                    m.f_hz.len(),
                    if m.dropped > 0 {
                        format!(
                            " after {} dropped for a coherence below min_coherence",
                            m.dropped
                        )
                    } else {
                        String::new()
                    }
                )));
            }
            let frf = Frf::new(&frf_name, &m.f_hz, &m.values).map_err(|e| match e {
                Error::Data { reason, .. } => err(reason),
                other => other,
            })?;
            Ok(ImportedFrf {
                summary: ImportSummary {
                    member: label,
                    points: m.f_hz.len(),
                    f_min_hz: m.f_hz[0],
                    f_max_hz: m.f_hz[m.f_hz.len() - 1],
                    columns: columns.clone(),
                    source,
                    dropped_low_coherence: m.dropped,
                    min_coherence: options.min_coherence,
                },
                frf,
                coherence: (!m.coherence.is_empty()).then_some(m.coherence),
            })
        })
        .collect()
}

/// The one FRF of `text` ([`import`]); a file with several members of a `set` column is
/// refused (that is a set: `kind = "frf_set"`).
///
/// # Errors
/// Those of [`import`], and a file of several members.
pub fn import_one(text: &str, name: &str, options: &ImportOptions) -> Result<ImportedFrf> {
    let mut all = import(text, name, options)?;
    if all.len() > 1 {
        return Err(Error::Data {
            path: name.to_string(),
            reason: format!(
                "the set column holds {} members; a set is read by kind = \"frf_set\"",
                all.len()
            ),
        });
    }
    Ok(all.remove(0))
}

/// The response of one row from its columns (`num(k)` is the number in column `k`).
fn response(columns: &[Column], num: &dyn Fn(usize) -> Result<f64>) -> Result<Complex64> {
    let at = |c: Column| columns.iter().position(|&x| x == c);
    if let (Some(r), Some(i)) = (at(Column::Re), at(Column::Im)) {
        return Ok(Complex64::new(num(r)?, num(i)?));
    }
    let mag = match (at(Column::Mag), at(Column::MagDb)) {
        (Some(k), _) => num(k)?,
        (_, Some(k)) => 10f64.powf(num(k)? / 20.0),
        _ => unreachable!("checked: a magnitude column"),
    };
    let phase = match (at(Column::PhaseDeg), at(Column::PhaseRad)) {
        (Some(k), _) => num(k)?.to_radians(),
        (_, Some(k)) => num(k)?,
        _ => unreachable!("checked: a phase column"),
    };
    Ok(Complex64::from_polar(mag, phase))
}

fn decimal_hint(s: &str, decimal: DecimalMark) -> &'static str {
    let comma_number = |s: &str| {
        s.split([';', '\t', ' '])
            .any(|f| f.contains(',') && f.replace(',', ".").trim().parse::<f64>().is_ok())
    };
    match decimal {
        DecimalMark::Point if comma_number(s) => " (a decimal comma? set decimal = \",\")",
        DecimalMark::Comma if s.contains('.') => {
            " (decimal = \",\" is set: numbers are written 1,5)"
        }
        _ => "",
    }
}

impl ImportSummary {
    /// `read 801 points, 1 Hz–10 kHz, columns f_hz, mag_db, phase_deg (header line 3);
    /// 12 dropped for coherence < 0.8`.
    pub fn line(&self) -> String {
        let mut s = format!(
            "read {} points, {}–{}, columns {} ({})",
            self.points,
            hz_text(self.f_min_hz),
            hz_text(self.f_max_hz),
            names(&self.columns),
            match self.source {
                ColumnSource::Header(l) => format!("header line {l}"),
                ColumnSource::Given => "the columns key".to_string(),
                ColumnSource::FrdConvention => ".frd convention".to_string(),
            }
        );
        if let Some(m) = &self.member {
            s = format!("set {m}: {s}");
        }
        if let Some(c) = self.min_coherence {
            s.push_str(&format!(
                "; {} dropped for coherence < {}",
                self.dropped_low_coherence,
                short(c)
            ));
        }
        s
    }
}

/// A frequency for a summary: `1 Hz`, `2.5 kHz`, `10 kHz` (four significant digits).
pub fn hz_text(f_hz: f64) -> String {
    let (v, unit) = if f_hz >= 1e6 {
        (f_hz / 1e6, "MHz")
    } else if f_hz >= 1e3 {
        (f_hz / 1e3, "kHz")
    } else {
        (f_hz, "Hz")
    };
    let rounded: f64 = format!("{v:.3e}").parse().unwrap_or(v);
    format!("{rounded} {unit}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_spellings_and_their_units() {
        // Reference: the spellings of instruments and scripts (issue 30), by hand.
        for (field, col) in [
            ("Frequency (Hz)", Some(Column::FHz)),
            ("Freq [Hz]", Some(Column::FHz)),
            ("freq", Some(Column::FHz)),
            ("Frequency/Hz", Some(Column::FHz)),
            ("Frequency (rad/s)", Some(Column::FRadS)),
            ("omega", Some(Column::FRadS)),
            ("f_rad_s", Some(Column::FRadS)),
            ("Mag(dB)", Some(Column::MagDb)),
            ("Gain (dB)", Some(Column::MagDb)),
            ("SPL(dB)", Some(Column::MagDb)),
            ("Magnitude", Some(Column::Mag)),
            ("Magnitude (um/V)", Some(Column::Mag)),
            ("Phase (deg)", Some(Column::PhaseDeg)),
            ("Phase(degrees)", Some(Column::PhaseDeg)),
            ("phase_rad", Some(Column::PhaseRad)),
            ("Phase", None),
            ("Real", Some(Column::Re)),
            ("Real part", Some(Column::Re)),
            ("Imag", Some(Column::Im)),
            ("IM", Some(Column::Im)),
            ("Coherence", Some(Column::Coherence)),
            ("Trace 2", None),
            ("Magnitude (deg)", None),
        ] {
            assert_eq!(Column::recognise(field), col, "{field}");
        }
    }

    #[test]
    fn whitespace_headers_keep_units_with_their_names() {
        let f = Separator::Space.split_header("Freq(Hz) Gain (dB)   Phase [deg]");
        assert_eq!(f, ["Freq(Hz)", "Gain (dB)", "Phase [deg]"]);
    }
}
