//! Quantities a result leaves undefined, with the reason.
//!
//! No output prints `null`, NaN or infinity where a number belongs: a quantity that does not
//! exist for a case (the overshoot of a sine response, the H_β certificate of a linear loop)
//! is left out of its object and named, with the reason, in the object's `undefined` map:
//! `"undefined": {"overshoot_pct": "a sine reference has no step response"}`. A defined
//! quantity is always a finite number.

use std::collections::BTreeMap;

use serde::Serialize;

/// Field name → why it is undefined. Serialised as a JSON object; omitted when empty
/// (`#[serde(skip_serializing_if = "Undefined::is_empty")]`).
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize)]
#[serde(transparent)]
pub struct Undefined(BTreeMap<&'static str, String>);

impl Undefined {
    /// Records that `field` is undefined because of `reason`.
    pub fn note(&mut self, field: &'static str, reason: impl Into<String>) {
        self.0.insert(field, reason.into());
    }

    /// Records `reason` for `field` when `value` is `None`; passes `value` through.
    pub fn unless<T>(
        &mut self,
        field: &'static str,
        value: Option<T>,
        reason: impl FnOnce() -> String,
    ) -> Option<T> {
        if value.is_none() {
            self.note(field, reason());
        }
        value
    }

    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    /// Why `field` is undefined, if it is.
    pub fn reason(&self, field: &str) -> Option<&str> {
        self.0.get(field).map(String::as_str)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn serialises_as_a_map_of_reasons() {
        let mut u = Undefined::default();
        assert!(u.is_empty());
        let v: Option<f64> = u.unless("overshoot_pct", None, || "a sine reference".into());
        assert_eq!(v, None);
        assert_eq!(u.unless("iae", Some(1.0), || unreachable!()), Some(1.0));
        assert_eq!(
            serde_json::to_string(&u).unwrap(),
            r#"{"overshoot_pct":"a sine reference"}"#
        );
        assert_eq!(u.reason("overshoot_pct"), Some("a sine reference"));
    }
}
