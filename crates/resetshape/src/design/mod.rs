//! The design methods of the paper, on any loop given as a chain:
//!
//! - [`proposition1`]: the robust linear design (Assumption 1, Proposition 1, eq. 6–9) and
//!   the sweep of a loop's margins over the κ interval;
//! - [`theorem1`]: the robust bandwidth of the ideal complex-order element (Theorem 1);
//! - [`cglp`]: the CgLp reset controller (FORE + lead, eq. 15–16);
//! - [`tuning`]: constrained CgLp tuning, the paper's method (eq. 18–19) and the exact one;
//! - [`proposal`]: a starting linear controller for a plant without `[[linear]]` blocks;
//! - [`hint`]: what a non-robust design needs and which parameter gives it;
//! - [`shaped_tuning`]: the CgLp tuned with a shaping filter in its reset trigger, under the
//!   two-resets and certificate constraints;
//! - [`accuracy`]: the tuners' bounds on the describing functions' measured accuracy and
//!   on the exact step overshoot.

pub mod accuracy;
pub mod accuracy_bounds;
pub mod cglp;
pub mod frf_set;
pub mod hint;
pub mod objective;
pub mod proposal;
pub mod proposition1;
mod sampled_cglp;
pub mod search;
pub mod shaped_tuning;
pub mod theorem1;
pub mod tuning;
