//! The `design` job: every design the tool makes for one [`Problem`], gathered for output.

use serde::Serialize;

use crate::config::Problem;
use crate::error::Result;
use crate::robust_design::{proposition1, RobustDesign};

/// Everything `resetshape design` reports (serialised as its JSON).
#[derive(Debug, Clone, Serialize)]
pub struct DesignReport {
    /// The robust linear design of Proposition 1 on `C·P`.
    pub linear: RobustDesign,
}

pub fn design(problem: &Problem) -> Result<DesignReport> {
    let linear = proposition1(
        &problem.linear_shape(),
        &problem.requirements,
        &problem.analysis,
    )?;
    Ok(DesignReport { linear })
}
