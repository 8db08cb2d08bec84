//! Placeholder: the reset-element struct only, so that `simulation` compiles on its own
//! branch. Replaced at merge by the real `reset` module.

use nalgebra::{DMatrix, DVector, RowDVector};

/// A reset element `(A_R, B_R, C_R, D_R, A_ρ)` (SPEC §5).
#[derive(Debug, Clone, PartialEq)]
pub struct ResetElement {
    pub name: String,
    pub a_r: DMatrix<f64>,
    pub b_r: DVector<f64>,
    pub c_r: RowDVector<f64>,
    pub d_r: f64,
    pub a_rho: DMatrix<f64>,
}
