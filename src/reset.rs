//! Reset elements in general state-space form (SPEC §5).
//!
//! Placeholder: only the public struct, so that the `stability` branch compiles; the real
//! module (written in the `reset` branch) replaces this file at merge.

use nalgebra::{DMatrix, DVector, RowDVector};

/// A reset element `(A_R, B_R, C_R, D_R, A_ρ)`: `ẋ = A_R x + B_R e`, `x⁺ = A_ρ x` when
/// `e = 0`, `u = C_R x + D_R e` (SPEC §5).
#[derive(Debug, Clone, PartialEq)]
pub struct ResetElement {
    pub name: String,
    pub a_r: DMatrix<f64>,
    pub b_r: DVector<f64>,
    pub c_r: RowDVector<f64>,
    pub d_r: f64,
    pub a_rho: DMatrix<f64>,
}
