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

/// A log-spaced frequency grid `f_min·(f_max/f_min)^(i/(n−1))`, stored in rad/s.
#[derive(Debug, Clone, PartialEq)]
pub struct FrequencyGrid {
    pub omega: Vec<f64>,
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

    pub fn f_hz(&self) -> Vec<f64> {
        self.omega.iter().map(|&w| hz(w)).collect()
    }
}
