//! Runtime for reset (CgLp) controllers exported by `resetshape export --format rust`:
//! `no_std`, no allocation, no floating-point library call.
//!
//! The exported file holds the coefficients as `const`/`static` items and a
//! [`Design`] named `DESIGN`; an embedded program depends on this crate, includes the
//! file and calls [`Controller::step`] once per sample:
//!
//! ```text
//! include!("controller.rs"); // generated: DESIGN, ORDER, SECTIONS, Controller
//! let mut c = Controller::new(&DESIGN).unwrap();
//! loop { let u = c.step(r - y); /* write u to the DAC */ }
//! ```
//!
//! Controller (the order of operations of the resetshape sampled simulator): the linear
//! blocks `pre` (e → v), an optional `trigger` filter (v → s) and `post` (w → u) are a gain
//! and a cascade of second-order [`Sections`] in transposed direct form II; the reset
//! element (v → w) is a state-space [`Block`] `x_k = Φ x_{k−1} + Γ₀ in_{k−1} + Γ₁ in_k`,
//! `out_k = C x_k + D in_k` whose state is reset by `A_ρ`; the reset map is applied when
//! the trigger signal lies outside `[−δ, δ]` with the opposite sign of its last sample
//! outside it; then the saturation and the optional one-sample delay.
#![no_std]

use core::ops::{Add, Mul, Neg, Sub};

/// The arithmetic the controller runs in (`f64` or `f32`).
pub trait Real:
    Copy
    + PartialOrd
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Neg<Output = Self>
{
    const ZERO: Self;
}

impl Real for f64 {
    const ZERO: Self = 0.0;
}

impl Real for f32 {
    const ZERO: Self = 0.0;
}

/// The reset element's discrete state-space block of order `n`: `phi` is Φ row by row (`n·n`), `gamma0`, `gamma1`,
/// `c` have `n` entries.
#[derive(Debug, Clone, Copy)]
pub struct Block<'a, T> {
    pub n: usize,
    pub phi: &'a [T],
    pub gamma0: &'a [T],
    pub gamma1: &'a [T],
    pub c: &'a [T],
    pub d: T,
}

impl<T: Real> Block<'_, T> {
    fn check(&self, capacity: usize) -> Result<(), Error> {
        if self.n > capacity {
            return Err(Error::OrderAboveCapacity {
                order: self.n,
                capacity,
            });
        }
        let n = self.n;
        if self.phi.len() != n * n
            || self.gamma0.len() != n
            || self.gamma1.len() != n
            || self.c.len() != n
        {
            return Err(Error::DimensionMismatch);
        }
        Ok(())
    }
}

/// A second-order section `H(z) = (b0 + b1 z⁻¹ + b2 z⁻²)/(1 + a1 z⁻¹ + a2 z⁻²)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Biquad<T> {
    pub b0: T,
    pub b1: T,
    pub b2: T,
    pub a1: T,
    pub a2: T,
}

/// A rational linear block: `out = sections(gain · in)`, each section in transposed
/// direct form II (states `s1, s2`, zero initially): `y = b0·x + s1`,
/// `s1 ← b1·x − a1·y + s2`, `s2 ← b2·x − a2·y`; a section's output is the next one's input.
#[derive(Debug, Clone, Copy)]
pub struct Sections<'a, T> {
    pub gain: T,
    pub sections: &'a [Biquad<T>],
}

impl<T: Real> Sections<'_, T> {
    fn check(&self, capacity: usize) -> Result<(), Error> {
        if self.sections.len() > capacity {
            return Err(Error::SectionsAboveCapacity {
                sections: self.sections.len(),
                capacity,
            });
        }
        Ok(())
    }

    /// One sample through the cascade with states `st`.
    fn step(&self, st: &mut [[T; 2]], input: T) -> T {
        let mut x = self.gain * input;
        for (s, st) in self.sections.iter().zip(st.iter_mut()) {
            let y = s.b0 * x + st[0];
            st[0] = s.b1 * x - s.a1 * y + st[1];
            st[1] = s.b2 * x - s.a2 * y;
            x = y;
        }
        x
    }
}

/// Output saturation `[min, max]`.
#[derive(Debug, Clone, Copy)]
pub struct Saturation<T> {
    pub min: T,
    pub max: T,
}

/// An exported controller's coefficients.
#[derive(Debug, Clone, Copy)]
pub struct Design<'a, T> {
    pub pre: Sections<'a, T>,
    pub reset: Block<'a, T>,
    /// `A_ρ` row by row (`reset.n²` entries); `None` for a linear controller.
    pub a_rho: Option<&'a [T]>,
    pub trigger: Option<Sections<'a, T>>,
    pub post: Sections<'a, T>,
    pub saturation: Option<Saturation<T>>,
    pub computational_delay: bool,
    /// δ ≥ 0: trigger samples with `|s| ≤ δ` count as zero.
    pub reset_band: T,
    /// Sampling rate the coefficients were computed for (Hz).
    pub fs_hz: f64,
}

/// Why a [`Design`] cannot run in a [`Controller`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Error {
    /// The reset block has more states than the controller's capacity `N`.
    OrderAboveCapacity { order: usize, capacity: usize },
    /// A linear block has more sections than the controller's capacity `S`.
    SectionsAboveCapacity { sections: usize, capacity: usize },
    /// A coefficient slice has the wrong length.
    DimensionMismatch,
}

#[derive(Debug, Clone, Copy)]
struct State<T, const N: usize> {
    x: [T; N],
    last_in: T,
}

impl<T: Real, const N: usize> State<T, N> {
    const fn zero() -> Self {
        Self {
            x: [T::ZERO; N],
            last_in: T::ZERO,
        }
    }

    /// `x ← Φ x + Γ₀ in_prev + Γ₁ in` (dot products in four partial sums, as the
    /// resetshape simulator).
    fn advance(&mut self, b: &Block<'_, T>, input: T) {
        let n = b.n;
        let mut next = [T::ZERO; N];
        for (i, out) in next.iter_mut().enumerate().take(n) {
            let row = &b.phi[i * n..(i + 1) * n];
            let mut acc = [T::ZERO; 4];
            let mut j = 0;
            while j + 4 <= n {
                for (k, a) in acc.iter_mut().enumerate() {
                    *a = *a + row[j + k] * self.x[j + k];
                }
                j += 4;
            }
            let mut tail = T::ZERO;
            while j < n {
                tail = tail + row[j] * self.x[j];
                j += 1;
            }
            let mut s = acc[0] + acc[1] + acc[2] + acc[3] + tail;
            s = self.last_in * b.gamma0[i] + s;
            s = input * b.gamma1[i] + s;
            *out = s;
        }
        self.x[..n].copy_from_slice(&next[..n]);
        self.last_in = input;
    }

    fn output(&self, b: &Block<'_, T>, input: T) -> T {
        let mut acc = T::ZERO;
        for i in 0..b.n {
            acc = acc + b.c[i] * self.x[i];
        }
        acc + b.d * input
    }
}

/// What one step computed (for logging and tests).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Output<T> {
    /// The command to send: `u_k`, or `u_(k−1)` with the computational delay.
    pub command: T,
    /// `u_k` after saturation, before the delay.
    pub u: T,
    /// Whether the reset map was applied at this sample.
    pub reset: bool,
}

/// A running controller with room for `N` reset-element states and `S` sections per
/// linear block.
#[derive(Debug, Clone)]
pub struct Controller<'a, T, const N: usize, const S: usize> {
    design: &'a Design<'a, T>,
    pre: [[T; 2]; S],
    reset: State<T, N>,
    trigger: [[T; 2]; S],
    post: [[T; 2]; S],
    sign_prev: i8,
    u_pending: T,
}

impl<'a, T: Real, const N: usize, const S: usize> Controller<'a, T, N, S> {
    /// A controller at the zero initial state.
    ///
    /// # Errors
    /// A reset block of order above `N`, a linear block of more than `S` sections, or a
    /// coefficient slice of the wrong length.
    pub fn new(design: &'a Design<'a, T>) -> Result<Self, Error> {
        design.pre.check(S)?;
        design.reset.check(N)?;
        design.post.check(S)?;
        if let Some(t) = &design.trigger {
            t.check(S)?;
        }
        if let Some(ar) = design.a_rho {
            if ar.len() != design.reset.n * design.reset.n {
                return Err(Error::DimensionMismatch);
            }
        }
        Ok(Self {
            design,
            pre: [[T::ZERO; 2]; S],
            reset: State::zero(),
            trigger: [[T::ZERO; 2]; S],
            post: [[T::ZERO; 2]; S],
            sign_prev: 0,
            u_pending: T::ZERO,
        })
    }

    /// Back to the zero initial state.
    pub fn reset(&mut self) {
        self.pre = [[T::ZERO; 2]; S];
        self.reset = State::zero();
        self.trigger = [[T::ZERO; 2]; S];
        self.post = [[T::ZERO; 2]; S];
        self.sign_prev = 0;
        self.u_pending = T::ZERO;
    }

    /// One sample: error `e` in, actuator command out.
    pub fn step(&mut self, e: T) -> T {
        self.step_detail(e).command
    }

    /// One sample, with the undelayed output and the reset flag.
    pub fn step_detail(&mut self, e: T) -> Output<T> {
        let d = self.design;
        let v = d.pre.step(&mut self.pre, e);
        self.reset.advance(&d.reset, v);
        let s = match &d.trigger {
            Some(tb) => tb.step(&mut self.trigger, v),
            None => v,
        };
        let band = d.reset_band;
        let sv: i8 = if s > band {
            1
        } else if s < -band {
            -1
        } else {
            0
        };
        let mut reset = false;
        if sv != 0 {
            if self.sign_prev != 0 && sv != self.sign_prev {
                if let Some(ar) = d.a_rho {
                    let n = d.reset.n;
                    let mut xr = [T::ZERO; N];
                    for (i, out) in xr.iter_mut().enumerate().take(n) {
                        let mut acc = T::ZERO;
                        for j in 0..n {
                            acc = acc + ar[i * n + j] * self.reset.x[j];
                        }
                        *out = acc;
                    }
                    self.reset.x[..n].copy_from_slice(&xr[..n]);
                    reset = true;
                }
            }
            self.sign_prev = sv;
        }
        let w = self.reset.output(&d.reset, v);
        let mut u = d.post.step(&mut self.post, w);
        if let Some(sat) = d.saturation {
            if u < sat.min {
                u = sat.min;
            }
            if u > sat.max {
                u = sat.max;
            }
        }
        let command = if d.computational_delay {
            core::mem::replace(&mut self.u_pending, u)
        } else {
            u
        };
        Output { command, u, reset }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// (s+2)/(s+3) by Tustin at T = 0.1 as one first-order section (hand-derived):
    /// H(z) = (22/23 − (18/23) z⁻¹)/(1 − (17/23) z⁻¹).
    const LEAD: [Biquad<f64>; 1] = [Biquad {
        b0: 22.0 / 23.0,
        b1: -18.0 / 23.0,
        b2: 0.0,
        a1: -17.0 / 23.0,
        a2: 0.0,
    }];

    fn gain(k: f64) -> Sections<'static, f64> {
        Sections {
            gain: k,
            sections: &[],
        }
    }

    fn unit_block() -> Block<'static, f64> {
        Block {
            n: 0,
            phi: &[],
            gamma0: &[],
            gamma1: &[],
            c: &[],
            d: 1.0,
        }
    }

    fn linear(post: Sections<'static, f64>) -> Design<'static, f64> {
        Design {
            pre: gain(1.0),
            reset: unit_block(),
            a_rho: None,
            trigger: None,
            post,
            saturation: None,
            computational_delay: false,
            reset_band: 0.0,
            fs_hz: 10.0,
        }
    }

    #[test]
    fn first_order_section_is_the_bilinear_difference_equation() {
        // Reference: the difference equation y_k = (17/23) y_(k−1) + (22/23) u_k −
        // (18/23) u_(k−1) of the Tustin transform of (s+2)/(s+3), T = 0.1, times 2.
        let design = linear(Sections {
            gain: 2.0,
            sections: &LEAD,
        });
        let mut c: Controller<'_, f64, 0, 1> = Controller::new(&design).unwrap();
        let (mut y_prev, mut u_prev) = (0.0, 0.0);
        for k in 0..30 {
            let u = (k as f64 * 0.7).cos();
            let y = c.step(u);
            let expect = 17.0 / 23.0 * y_prev + 2.0 * (22.0 / 23.0 * u - 18.0 / 23.0 * u_prev);
            assert!((y - expect).abs() < 1e-12, "k={k}: {y} vs {expect}");
            (y_prev, u_prev) = (y, u);
        }
    }

    #[test]
    fn cascade_of_two_sections_is_the_product_difference_equation() {
        // Reference: the two sections multiplied out by hand into one fourth-order direct
        // form, H = (1 + 0.5 z⁻¹)(1 − z⁻¹ + 0.25 z⁻²) / ((1 − 0.9 z⁻¹)(1 − 1.2 z⁻¹ + 0.5 z⁻²))
        // = (1 − 0.5 z⁻¹ − 0.25 z⁻² + 0.125 z⁻³) / (1 − 2.1 z⁻¹ + 1.58 z⁻² − 0.45 z⁻³).
        const SOS: [Biquad<f64>; 2] = [
            Biquad {
                b0: 1.0,
                b1: 0.5,
                b2: 0.0,
                a1: -0.9,
                a2: 0.0,
            },
            Biquad {
                b0: 1.0,
                b1: -1.0,
                b2: 0.25,
                a1: -1.2,
                a2: 0.5,
            },
        ];
        let design = linear(Sections {
            gain: 1.0,
            sections: &SOS,
        });
        let mut c: Controller<'_, f64, 0, 2> = Controller::new(&design).unwrap();
        let (b, a) = ([1.0, -0.5, -0.25, 0.125], [1.0, -2.1, 1.58, -0.45]);
        let (mut u, mut y) = ([0.0f64; 4], [0.0f64; 4]);
        for k in 0..60 {
            let uk = (k as f64 * 0.31).sin() + 0.2;
            u = [uk, u[0], u[1], u[2]];
            let yk = (0..4).map(|i| b[i] * u[i]).sum::<f64>()
                - (1..4).map(|i| a[i] * y[i - 1]).sum::<f64>();
            y = [yk, y[0], y[1], y[2]];
            let got = c.step(uk);
            assert!(
                (got - yk).abs() < 1e-11 * yk.abs().max(1.0),
                "k={k}: {got} vs {yk}"
            );
        }
    }

    /// A Clegg-like integrator x_k = x_(k−1) + 0.5 (v_(k−1) + v_k), w = x, reset to
    /// zero (A_ρ = 0): the reset instants and values follow by hand.
    #[test]
    fn reset_rule_band_saturation_and_delay() {
        const ONE: [f64; 1] = [1.0];
        const HALF: [f64; 1] = [0.5];
        const ZERO: [f64; 1] = [0.0];
        let integ = Block {
            n: 1,
            phi: &ONE,
            gamma0: &HALF,
            gamma1: &HALF,
            c: &ONE,
            d: 0.0,
        };
        let mut design = Design {
            pre: gain(1.0),
            reset: integ,
            a_rho: Some(&ZERO),
            trigger: None,
            post: gain(1.0),
            saturation: None,
            computational_delay: false,
            reset_band: 0.0,
            fs_hz: 1.0,
        };
        let e = [1.0, 1.0, -1.0, -1.0, 0.05, 1.0];
        // x: 0.5, 1.5, 1.5 → sign change at k=2: reset → 0; −1; −1.475 → 0.05 > 0 is a
        // sign change: reset → 0; then 0.5·(0.05 + 1) = 0.525.
        let expect = [0.5, 1.5, 0.0, -1.0, 0.0, 0.525];
        let resets = [false, false, true, false, true, false];
        let mut c: Controller<'_, f64, 1, 0> = Controller::new(&design).unwrap();
        for k in 0..e.len() {
            let o = c.step_detail(e[k]);
            assert!((o.u - expect[k]).abs() < 1e-15, "k={k}: {}", o.u);
            assert_eq!(o.reset, resets[k], "k={k}");
        }
        // With the band δ = 0.1 the sample 0.05 counts as zero: no reset at k=4
        // (x = −1 + 0.5·(−1 + 0.05) = −1.475); the sign change at k=5 resets to 0.
        design.reset_band = 0.1;
        let mut c: Controller<'_, f64, 1, 0> = Controller::new(&design).unwrap();
        let expect_band = [0.5, 1.5, 0.0, -1.0, -1.475, 0.0];
        for k in 0..e.len() {
            let o = c.step_detail(e[k]);
            assert!((o.u - expect_band[k]).abs() < 1e-15, "k={k}: {}", o.u);
        }
        // Saturation [−0.2, 1] and the one-sample delay: the command is the clamped
        // output of the previous sample.
        design.reset_band = 0.0;
        design.saturation = Some(Saturation {
            min: -0.2,
            max: 1.0,
        });
        design.computational_delay = true;
        let mut c: Controller<'_, f64, 1, 0> = Controller::new(&design).unwrap();
        let clamped = [0.5, 1.0, 0.0, -0.2, 0.0, 0.525];
        let mut prev = 0.0;
        for k in 0..e.len() {
            let o = c.step_detail(e[k]);
            assert!((o.u - clamped[k]).abs() < 1e-15, "k={k}: {}", o.u);
            assert_eq!(o.command, prev, "k={k}");
            prev = o.u;
        }
        c.reset();
        assert_eq!(c.step(1.0), 0.0);
    }

    #[test]
    fn rejects_a_design_above_capacity_or_malformed() {
        let design = linear(Sections {
            gain: 1.0,
            sections: &LEAD,
        });
        assert_eq!(
            Controller::<'_, f64, 0, 0>::new(&design).err(),
            Some(Error::SectionsAboveCapacity {
                sections: 1,
                capacity: 0
            })
        );
        const ONE: [f64; 1] = [1.0];
        let mut bad = design;
        bad.reset = Block {
            n: 1,
            phi: &ONE,
            gamma0: &ONE,
            gamma1: &ONE,
            c: &ONE,
            d: 0.0,
        };
        assert_eq!(
            Controller::<'_, f64, 0, 1>::new(&bad).err(),
            Some(Error::OrderAboveCapacity {
                order: 1,
                capacity: 0
            })
        );
        bad.reset.c = &[];
        assert_eq!(
            Controller::<'_, f64, 1, 1>::new(&bad).err(),
            Some(Error::DimensionMismatch)
        );
    }
}
