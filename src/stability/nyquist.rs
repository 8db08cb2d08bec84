//! placeholder
use crate::error::Result;
pub struct NyquistReport;
pub fn nyquist_stable() -> Result<NyquistReport> { Ok(NyquistReport) }
