//! The error type of the library: every failure a user can cause names what was wrong.

use std::fmt;

use thiserror::Error;

/// One step of a [`FieldPath`]: a key, or an entry of a list.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Segment {
    Key(String),
    Index(usize),
}

/// Who named the field: a key of the user's configuration (or of a model or data file), or
/// an argument of a job — a flag on the command line, a keyword in Python.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Origin {
    Key,
    Argument,
}

/// The typed path of a value the user gave (`linear[0].f_hz`, the argument `travels_v[2]`).
/// The method names the fields of its own inputs; the application prefixes the section
/// they came from ([`Error::within`]) or marks them as a job's arguments
/// ([`Error::as_argument`]); each shell renders the path its own way: [`FieldPath::key`]
/// (the configuration), [`FieldPath::flag`] (the command line), [`FieldPath::keyword`]
/// (Python). A file's line, when the configuration layer found it, is kept beside.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FieldPath {
    origin: Origin,
    segments: Vec<Segment>,
    /// `(file or origin name, 1-based line)` of the key in the user's file.
    location: Option<(String, usize)>,
}

impl FieldPath {
    /// Parses `a.b[2].c` (a key path); a leading `--` marks an argument (`--travels-v[1]`
    /// is the argument `travels_v[1]`).
    pub fn parse(text: &str) -> Self {
        let (origin, body) = match text.strip_prefix("--") {
            Some(flag) => (Origin::Argument, flag.replace('-', "_")),
            None => (Origin::Key, text.to_string()),
        };
        let mut segments = Vec::new();
        for part in body.split('.') {
            let (name, mut rest) = part.split_at(part.find('[').unwrap_or(part.len()));
            if !name.is_empty() {
                segments.push(Segment::Key(name.to_string()));
            }
            while let Some(open) = rest.strip_prefix('[') {
                let close = open.find(']').unwrap_or(open.len());
                match open[..close].parse::<usize>() {
                    Ok(i) => segments.push(Segment::Index(i)),
                    Err(_) => segments.push(Segment::Key(format!("[{}]", &open[..close]))),
                }
                rest = open.get(close + 1..).unwrap_or("");
            }
        }
        Self {
            origin,
            segments,
            location: None,
        }
    }

    pub fn origin(&self) -> Origin {
        self.origin
    }

    pub fn segments(&self) -> &[Segment] {
        &self.segments
    }

    /// The path's line in the user's file, if the configuration layer found it.
    pub fn location(&self) -> Option<(&str, usize)> {
        self.location.as_ref().map(|(f, l)| (f.as_str(), *l))
    }

    /// The same path, located at `line` of `file`.
    pub fn at(mut self, file: &str, line: usize) -> Self {
        self.location = Some((file.to_string(), line));
        self
    }

    /// The path as a key: `linear[0].f_hz`, `travels_v[2]`.
    pub fn key(&self) -> String {
        let mut out = String::new();
        for s in &self.segments {
            match s {
                Segment::Key(k) => {
                    if !out.is_empty() {
                        out.push('.');
                    }
                    out.push_str(k);
                }
                Segment::Index(i) => out.push_str(&format!("[{i}]")),
            }
        }
        out
    }

    /// The path as the command line names it: an argument as its flag (`--travels-v[2]`),
    /// a key as the key, with its line when known (`linear[0].f_hz` (c.toml line 23)).
    pub fn flag(&self) -> String {
        match self.origin {
            Origin::Argument => format!("--{}", self.key().replace('_', "-")),
            Origin::Key => self.key(),
        }
    }

    /// The path as Python names it: an argument as its keyword (`travels_v[2]`), a key as
    /// the key.
    pub fn keyword(&self) -> String {
        self.key()
    }

    /// The path with `prefix` (a key path) in front, as an argument if `prefix` is one.
    pub fn within(mut self, prefix: &str) -> Self {
        let p = FieldPath::parse(prefix);
        let mut segments = p.segments;
        segments.append(&mut self.segments);
        self.segments = segments;
        if p.origin == Origin::Argument {
            self.origin = Origin::Argument;
        }
        self
    }

    /// The same path named by the job's argument.
    pub fn as_argument(mut self) -> Self {
        self.origin = Origin::Argument;
        self
    }

    /// The path with its first key `from` renamed `to` (an entry keeps its index).
    pub fn renamed(mut self, from: &str, to: &str) -> Self {
        if let Some(Segment::Key(k)) = self.segments.first_mut() {
            if k == from {
                *k = to.to_string();
            }
        }
        self
    }

    /// Whether the path is exactly `key` (a key path, `a.b[1]`), whatever its origin.
    pub fn is(&self, key: &str) -> bool {
        self.segments == FieldPath::parse(key).segments
    }
}

/// The command line's rendering ([`FieldPath::flag`]): a key as the key, an argument as its
/// flag. Python renders with [`FieldPath::keyword`] ([`Error::message_with`]).
impl fmt::Display for FieldPath {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.flag())
    }
}

impl From<&str> for FieldPath {
    fn from(s: &str) -> Self {
        FieldPath::parse(s)
    }
}

impl From<String> for FieldPath {
    fn from(s: String) -> Self {
        FieldPath::parse(&s)
    }
}

impl From<&String> for FieldPath {
    fn from(s: &String) -> Self {
        FieldPath::parse(s)
    }
}

/// All recoverable failures of resetshape. User input never panics; it ends here.
#[derive(Debug, Error)]
pub enum Error {
    /// A configuration or argument value is out of its domain; `field` is its typed path
    /// (`linear[0].fi_hz`), which each shell renders its own way ([`Error::message_with`]).
    #[error("invalid value for `{field}`{}: {reason}", at_line(field))]
    InvalidParameter { field: FieldPath, reason: String },

    /// The TOML could not be parsed (syntax, unknown key, wrong type).
    #[error("config {path}: {message}")]
    Config { path: String, message: String },

    /// A model is not usable for the requested analysis (unstable, improper, …).
    #[error("model `{block}`: {reason}")]
    Model { block: String, reason: String },

    /// A frequency response was requested outside the range of measured data.
    #[error(
        "frequency {f_hz} Hz is outside the data range [{min_hz}, {max_hz}] Hz of `{block}` \
         (measured data is not extrapolated: choose a frequency range inside it)"
    )]
    OutOfRange {
        block: String,
        f_hz: f64,
        min_hz: f64,
        max_hz: f64,
    },

    /// A design method's preconditions fail (e.g. Assumption 1 of the paper).
    #[error("design: {0}")]
    Design(String),

    /// A numerical procedure did not reach its tolerance.
    #[error("numerics: {0}")]
    Numerics(String),

    /// A data file (CSV) is malformed.
    #[error("{path}: {reason}")]
    Data { path: String, reason: String },

    #[error("{path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
}

pub type Result<T> = std::result::Result<T, Error>;

/// ` (FILE line N)` when the path's line is known.
fn at_line(field: &FieldPath) -> String {
    match field.location() {
        Some((file, line)) => format!(" ({file} line {line})"),
        None => String::new(),
    }
}

impl Error {
    /// The message with the field rendered by `name` (the command line passes
    /// [`FieldPath::flag`], Python [`FieldPath::keyword`]).
    pub fn message_with(&self, name: &dyn Fn(&FieldPath) -> String) -> String {
        match self {
            Error::InvalidParameter { field, reason } => {
                format!(
                    "invalid value for `{}`{}: {reason}",
                    name(field),
                    at_line(field)
                )
            }
            other => other.to_string(),
        }
    }

    /// The field of an [`Error::InvalidParameter`].
    pub fn field(&self) -> Option<&FieldPath> {
        match self {
            Error::InvalidParameter { field, .. } => Some(field),
            _ => None,
        }
    }

    /// The same error with its field named as an argument of the job (a flag, a keyword):
    /// for the checks a job makes of its own arguments. Other errors pass unchanged.
    pub fn as_argument(self) -> Error {
        match self {
            Error::InvalidParameter { field, reason } => Error::InvalidParameter {
                field: field.as_argument(),
                reason,
            },
            other => other,
        }
    }

    /// [`Error::as_argument`] when the field's first key is one of `arguments` (the job's
    /// own argument names), else unchanged: for a job whose method checks its arguments
    /// beside other values.
    pub fn argument_if(self, arguments: &[&str]) -> Error {
        match &self {
            Error::InvalidParameter { field, .. } => match field.segments().first() {
                Some(Segment::Key(k)) if arguments.contains(&k.as_str()) => self.as_argument(),
                _ => self,
            },
            _ => self,
        }
    }

    /// The field of an [`Error::InvalidParameter`] prefixed with the key path `prefix`
    /// (`gamma_min` → `cglp.gamma_min`); every other error unchanged (unlike
    /// [`Error::within`], a model's name is not touched). For the application, which knows
    /// the section a method's input came from.
    pub fn key_within(self, prefix: &str) -> Error {
        match self {
            Error::InvalidParameter { field, reason } => Error::InvalidParameter {
                field: field.within(prefix),
                reason,
            },
            other => other,
        }
    }

    /// The same error with its field's first key `from` renamed `to`.
    pub fn renamed(self, from: &str, to: &str) -> Error {
        match self {
            Error::InvalidParameter { field, reason } => Error::InvalidParameter {
                field: field.renamed(from, to),
                reason,
            },
            other => other,
        }
    }
}

/// Shorthand for an [`Error::InvalidParameter`].
pub fn invalid(field: impl Into<FieldPath>, reason: impl Into<String>) -> Error {
    Error::InvalidParameter {
        field: field.into(),
        reason: reason.into(),
    }
}

/// `x` as a user reads it: scientific notation when very large or small (`1e308`, not
/// 309 digits).
pub fn short(x: f64) -> String {
    if x != 0.0 && x.is_finite() && !(1e-4..1e7).contains(&x.abs()) {
        // Five significant digits, trailing zeros dropped: 1.2965e149, 1e308.
        let s = format!("{x:.4e}");
        let (mantissa, exponent) = s.split_once('e').expect("`e` format has an exponent");
        let mantissa = mantissa.trim_end_matches('0').trim_end_matches('.');
        format!("{mantissa}e{exponent}")
    } else {
        // Ten significant digits: 100000.00000000001 prints as 100000.
        let rounded: f64 = format!("{x:.9e}").parse().unwrap_or(x);
        format!("{rounded}")
    }
}

/// `Ok(x)` when `x` is finite and strictly positive, else an error naming `field`.
pub fn positive(field: &str, x: f64) -> Result<f64> {
    if x.is_finite() && x > 0.0 {
        Ok(x)
    } else {
        Err(invalid(
            field,
            format!("must be a finite number > 0, got {}", short(x)),
        ))
    }
}

/// `Ok(x)` when `x` is finite and ≥ 0.
pub fn non_negative(field: &str, x: f64) -> Result<f64> {
    if x.is_finite() && x >= 0.0 {
        Ok(x)
    } else {
        Err(invalid(
            field,
            format!("must be a finite number >= 0, got {}", short(x)),
        ))
    }
}

/// `Ok(x)` when `x` is finite.
pub fn finite(field: &str, x: f64) -> Result<f64> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(invalid(
            field,
            format!("must be a finite number, got {}", short(x)),
        ))
    }
}

/// `Ok(γ)` when `γ` is a reset factor, `γ ∈ [−1, 1]` (the reset elements' `A_ρ` and the
/// complex-order element's `γ̃`), else an error naming `field`.
pub fn reset_factor(field: &str, gamma: f64) -> Result<f64> {
    if gamma.is_finite() && (-1.0..=1.0).contains(&gamma) {
        Ok(gamma)
    } else {
        Err(invalid(field, format!("must lie in [-1, 1], got {gamma}")))
    }
}

impl Error {
    /// Prefixes the field path of an [`Error::InvalidParameter`] (`fi_hz` → `linear[0].fi_hz`)
    /// and the block name of an [`Error::Model`]; other errors pass through.
    pub fn within(self, prefix: &str) -> Error {
        match self {
            Error::InvalidParameter { field, reason } => Error::InvalidParameter {
                field: field.within(prefix),
                reason,
            },
            Error::Model { block, reason } => Error::Model {
                block: format!("{prefix} ({block})"),
                reason,
            },
            other => other,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_path_renders_for_each_shell() {
        let p = FieldPath::parse("linear[0].f_hz");
        assert_eq!(p.segments().len(), 3);
        assert_eq!(p.key(), "linear[0].f_hz");
        assert_eq!(p.flag(), "linear[0].f_hz");
        assert_eq!(p.keyword(), "linear[0].f_hz");
        let a = FieldPath::parse("travels_v[2]").as_argument();
        assert_eq!(a.flag(), "--travels-v[2]");
        assert_eq!(a.keyword(), "travels_v[2]");
        assert_eq!(FieldPath::parse("--prewarp-hz").keyword(), "prewarp_hz");
        assert_eq!(
            FieldPath::parse("fi_hz").within("linear[1]").key(),
            "linear[1].fi_hz"
        );
        assert_eq!(
            FieldPath::parse("amplitudes_v[1]")
                .renamed("amplitudes_v", "travels_v")
                .key(),
            "travels_v[1]"
        );
        let e = invalid("simulation.fs_hz", "r");
        let located = match e {
            Error::InvalidParameter { field, reason } => Error::InvalidParameter {
                field: field.at("c.toml", 7),
                reason,
            },
            _ => unreachable!(),
        };
        assert_eq!(
            located.to_string(),
            "invalid value for `simulation.fs_hz` (c.toml line 7): r"
        );
        let e = invalid("fs_hz", "r").as_argument();
        assert_eq!(
            e.message_with(&FieldPath::flag),
            "invalid value for `--fs-hz`: r"
        );
        assert_eq!(
            e.message_with(&FieldPath::keyword),
            "invalid value for `fs_hz`: r"
        );
    }
}
