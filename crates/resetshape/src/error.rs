//! The error type of the library: every failure a user can cause names what was wrong.

use thiserror::Error;

/// All recoverable failures of resetshape. User input never panics; it ends here.
#[derive(Debug, Error)]
pub enum Error {
    /// A configuration or argument value is out of its domain.
    /// `field` is the dotted path of the offending key (`linear[0].fi_hz`).
    #[error("invalid value for `{field}`: {reason}")]
    InvalidParameter { field: String, reason: String },

    /// The TOML could not be parsed (syntax, unknown key, wrong type).
    #[error("config {path}: {message}")]
    Config { path: String, message: String },

    /// A model is not usable for the requested analysis (unstable, improper, …).
    #[error("model `{block}`: {reason}")]
    Model { block: String, reason: String },

    /// A frequency response was requested outside the range of measured data.
    #[error(
        "frequency {f_hz} Hz is outside the data range [{min_hz}, {max_hz}] Hz of `{block}` \
         (measured data is not extrapolated; set [analysis] f_min_hz / f_max_hz, or the command's --f-min-hz / --f-max-hz, inside it)"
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

impl Error {
    /// The same error with a parameter named as the command-line flag that set it: when
    /// the field is one of `flags` (snake_case request fields), `points` becomes
    /// `--points`, `samples_per_period` `--samples-per-period`, and an entry of a list
    /// flag keeps its index (`travels_v[2]` becomes `--travels-v[2]`). Other errors pass
    /// unchanged.
    pub fn named_as_flag(self, flags: &[&str]) -> Error {
        match self {
            Error::InvalidParameter { field, reason } => {
                let (name, index) = field.split_at(field.find('[').unwrap_or(field.len()));
                let field = if flags.contains(&name) {
                    format!("--{}{index}", name.replace('_', "-"))
                } else {
                    field
                };
                Error::InvalidParameter { field, reason }
            }
            other => other,
        }
    }
}

/// Shorthand for an [`Error::InvalidParameter`].
pub fn invalid(field: impl Into<String>, reason: impl Into<String>) -> Error {
    Error::InvalidParameter {
        field: field.into(),
        reason: reason.into(),
    }
}

/// `x` as a user reads it: scientific notation when very large or small (`1e308`, not
/// 309 digits).
pub fn short(x: f64) -> String {
    if x != 0.0 && x.is_finite() && !(1e-4..1e7).contains(&x.abs()) {
        format!("{x:e}")
    } else {
        format!("{x}")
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
                field: format!("{prefix}.{field}"),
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
    #[test]
    fn a_flag_keeps_the_index_of_a_list_entry() {
        let named = |field: &str| {
            super::invalid(field, "r")
                .named_as_flag(&["travels_v", "sine_hz"])
                .to_string()
        };
        assert!(named("travels_v[2]").contains("`--travels-v[2]`"));
        assert!(named("sine_hz").contains("`--sine-hz`"));
        // Not one of the flags: unchanged.
        assert!(named("travels").contains("`travels`"));
        assert!(named("simulation.travels_v").contains("`simulation.travels_v`"));
    }
}
