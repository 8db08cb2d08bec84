//! Blocks and chains: one representation for every element of a loop (STYLE: a loop is a
//! chain of blocks; frequency responses are evaluated from the chain where needed).
//!
//! A block is a rational model, a measured FRF, or the ideal complex-order element. Each
//! knows its frequency response, its continuous phase (low-frequency branch), the range of
//! frequencies where it is defined, and — when it is rational — its state-space realisation.

use num_complex::Complex64;

use crate::complex_order::ComplexOrder;
use crate::error::{Error, Result};
use crate::frf::Frf;
use crate::statespace::StateSpace;
use crate::transfer_function::TransferFunction;

#[derive(Debug, Clone)]
pub enum Block {
    /// A rational transfer function (plants, PI, notch, lead, low-pass, `tf`).
    Rational { name: String, tf: TransferFunction },
    /// Sampled frequency-response data.
    Measured(Frf),
    /// The ideal complex-order element of eq. (10).
    ComplexOrder(ComplexOrder),
}

impl Block {
    pub fn rational(name: &str, tf: TransferFunction) -> Self {
        Block::Rational {
            name: name.to_string(),
            tf,
        }
    }

    pub fn name(&self) -> &str {
        match self {
            Block::Rational { name, .. } => name,
            Block::Measured(f) => &f.name,
            Block::ComplexOrder(_) => "complex-order",
        }
    }

    /// Frequency response at `omega` (rad/s). Inside [`Self::omega_range`] only.
    pub fn response(&self, omega: f64) -> Complex64 {
        match self {
            Block::Rational { tf, .. } => tf.response(omega),
            Block::Measured(f) => f.response(omega),
            Block::ComplexOrder(c) => c.response(omega),
        }
    }

    /// Phase (rad) on the continuous low-frequency branch, used to anchor unwrapping.
    pub fn continuous_phase(&self, omega: f64) -> f64 {
        match self {
            Block::Rational { tf, .. } => tf.continuous_phase(omega),
            Block::Measured(f) => f.phase(omega),
            Block::ComplexOrder(c) => c.phase(omega),
        }
    }

    /// Range of ω (rad/s) where the block has a response.
    pub fn omega_range(&self) -> (f64, f64) {
        match self {
            Block::Measured(f) => f.omega_range(),
            _ => (0.0, f64::INFINITY),
        }
    }

    /// State-space realisation, when the block has one.
    pub fn realize(&self) -> Result<StateSpace> {
        match self {
            Block::Rational { tf, .. } => Ok(tf.realize()),
            Block::Measured(f) => Err(Error::Model {
                block: f.name.clone(),
                reason: "measured FRF data has no state-space realisation; \
                         time-domain simulation needs a rational model"
                    .into(),
            }),
            Block::ComplexOrder(_) => Err(Error::Model {
                block: "complex-order".into(),
                reason: "the ideal complex-order element is not causal and has no realisation"
                    .into(),
            }),
        }
    }
}

/// A series connection of blocks: the response is the product, the phase the sum.
#[derive(Debug, Clone, Default)]
pub struct Chain {
    pub blocks: Vec<Block>,
}

impl Chain {
    pub fn new(blocks: Vec<Block>) -> Self {
        Self { blocks }
    }

    /// `self` followed by `other`.
    pub fn then(&self, other: &Chain) -> Chain {
        let mut blocks = self.blocks.clone();
        blocks.extend(other.blocks.iter().cloned());
        Chain { blocks }
    }

    pub fn with(&self, block: Block) -> Chain {
        let mut blocks = self.blocks.clone();
        blocks.push(block);
        Chain { blocks }
    }

    pub fn response(&self, omega: f64) -> Complex64 {
        self.blocks
            .iter()
            .fold(Complex64::new(1.0, 0.0), |acc, b| acc * b.response(omega))
    }

    pub fn continuous_phase(&self, omega: f64) -> f64 {
        self.blocks.iter().map(|b| b.continuous_phase(omega)).sum()
    }

    /// Intersection of the blocks' ranges (rad/s).
    pub fn omega_range(&self) -> (f64, f64) {
        self.blocks
            .iter()
            .map(Block::omega_range)
            .fold((0.0, f64::INFINITY), |(lo, hi), (a, b)| {
                (lo.max(a), hi.min(b))
            })
    }

    /// Checks that `[omega_min, omega_max]` lies where every block has data.
    pub fn check_range(&self, omega_min: f64, omega_max: f64) -> Result<()> {
        for b in &self.blocks {
            let (lo, hi) = b.omega_range();
            let hz = |w: f64| w / (2.0 * std::f64::consts::PI);
            for w in [omega_min, omega_max] {
                if w < lo * (1.0 - 1e-12) || w > hi * (1.0 + 1e-12) {
                    return Err(Error::OutOfRange {
                        block: b.name().to_string(),
                        f_hz: hz(w),
                        min_hz: hz(lo),
                        max_hz: hz(hi),
                    });
                }
            }
        }
        Ok(())
    }

    /// Series realisation of every block, in chain order.
    pub fn realize(&self) -> Result<StateSpace> {
        let mut ss = StateSpace::gain(1.0);
        for b in &self.blocks {
            ss = ss.series(&b.realize()?);
        }
        Ok(ss)
    }
}
