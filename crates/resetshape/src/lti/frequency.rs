//! Frequency units and grids: users give Hz, the numerics work in rad/s.

use std::f64::consts::PI;

use crate::error::{invalid, Result};

/// Hz from rad/s.
pub fn hz(omega: f64) -> f64 {
    omega / (2.0 * PI)
}

/// rad/s from Hz.
pub fn rad_s(f_hz: f64) -> f64 {
    2.0 * PI * f_hz
}

/// A frequency grid in rad/s: finite, positive, strictly increasing, at least one point.
/// Built log-spaced ([`FrequencyGrid::log_hz`]), from given frequencies
/// ([`FrequencyGrid::from_rad_s`]), or with points added ([`FrequencyGrid::with_points`]);
/// the points are read through [`FrequencyGrid::omega`], so no grid breaks the invariant.
#[derive(Debug, Clone, PartialEq)]
pub struct FrequencyGrid {
    omega: Vec<f64>,
}

impl FrequencyGrid {
    pub fn log_hz(f_min_hz: f64, f_max_hz: f64, points: usize) -> Result<Self> {
        crate::limits::frequency_hz("f_min_hz", f_min_hz)?;
        crate::limits::frequency_hz("f_max_hz", f_max_hz)?;
        if f_max_hz <= f_min_hz {
            return Err(invalid(
                "f_max_hz",
                format!("must exceed f_min_hz = {f_min_hz}, got {f_max_hz}"),
            ));
        }
        crate::limits::count("points", points, 2, crate::limits::MAX_GRID_POINTS)?;
        let r = (f_max_hz / f_min_hz).ln();
        let omega = (0..points)
            .map(|i| rad_s(f_min_hz * (r * i as f64 / (points - 1) as f64).exp()))
            .collect();
        Ok(Self { omega })
    }

    /// The grid of the frequencies `omega` (rad/s) as given.
    ///
    /// # Errors
    /// An empty list, or one not finite, positive and strictly increasing.
    pub fn from_rad_s(omega: Vec<f64>) -> Result<Self> {
        if omega.is_empty() {
            return Err(invalid("omega", "needs at least one frequency"));
        }
        for (i, w) in omega.iter().enumerate() {
            if !(w.is_finite() && *w > 0.0) {
                return Err(invalid(
                    format!("omega[{i}]"),
                    format!("must be a finite frequency > 0 rad/s, got {w}"),
                ));
            }
            if i > 0 && *w <= omega[i - 1] {
                return Err(invalid(
                    format!("omega[{i}]"),
                    format!("must exceed the one before it ({}), got {w}", omega[i - 1]),
                ));
            }
        }
        Ok(Self { omega })
    }

    /// The grid with the points `extra` (rad/s) added, sorted, duplicates once; extra
    /// points that are not finite and positive are left out.
    pub fn with_points(mut self, extra: impl IntoIterator<Item = f64>) -> Self {
        self.omega
            .extend(extra.into_iter().filter(|w| w.is_finite() && *w > 0.0));
        self.omega.sort_by(f64::total_cmp);
        self.omega.dedup();
        self
    }

    /// The grid's frequencies (rad/s), increasing.
    pub fn omega(&self) -> &[f64] {
        &self.omega
    }

    pub fn f_hz(&self) -> Vec<f64> {
        self.omega.iter().map(|&w| hz(w)).collect()
    }
}
