//! Progress of long computations, reported to whoever draws it. The library draws
//! nothing: the binary implements [`Progress`] with a terminal progress bar, callers that
//! do not care pass [`NoProgress`].

/// Receives progress of a long computation (e.g. the CgLp tuning). Every method has a
/// do-nothing default. Called from several threads at once.
pub trait Progress: Sync {
    /// The work has `total` steps in all.
    fn start(&self, _total: u64) {}
    /// The stage now running, in a few words ("grid search").
    fn stage(&self, _name: &str) {}
    /// `n` more steps are done.
    fn advance(&self, _n: u64) {}
    /// The work is done.
    fn finish(&self) {}
}

/// Ignores all progress.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoProgress;

impl Progress for NoProgress {}
