//! The search's CgLp on its frequency grid, in scalars: `ln|𝒞1(jω)|` and `∠𝒞1(jω)` of a
//! one-state reset element followed by first-order rational blocks (the unshaped CgLp: a
//! FORE and a lead), with one exponential, one logarithm, one arc tangent and one division
//! per frequency, four frequencies at a time in SIMD lanes. The tuners sample thousands of
//! candidates at every frequency of a measured FRF (docs/method.md §6), and this is the
//! inner loop of all of them; the value is the SIDF of Theorem 3.1 that
//! [`crate::closed_loop::block::Block::try_response`] gives, rearranged (the unit test
//! checks it against that path).
//!
//! With `a = A_R`, `b = B_R`, `c = C_R`, `ρ = A_ρ`, `d = D_R`, `e = e^{πa/ω}`,
//! `λ = ω² + a²`, `q = 1 + ρe` and `T = (2/π)(1 − ρ) b ω² (1 + e)`, the SIDF of
//! `crate::reset::hosidf` is `H1 = c(θ_b ω − ab)/λ + d − j c(bω + aθ_b)/λ` with
//! `θ_b = T/(λq)`; with the positive scale `s = λ²q`,
//! `s·H1 = c(Tω − abqλ) + d·s − j·c(bωqλ + aT)` has the argument of `H1` and
//! `|H1| = |s·H1|/s`. A first-order block
//! `N(jω)/D(jω)` has the argument of `N·conj(D)` and the magnitude `|N·conj(D)|/|D|²`.
//! The product of all of them, `P`, then gives `ln|𝒞1| = ½ ln(|P|²/(s·Π|D|²)²)` and
//! `∠𝒞1 = atan2(P)`.

use std::f64::consts::PI;

use wide::f64x4;

use crate::closed_loop::block::Block;

/// The frequencies [`SampledCglp::log_polar`] evaluates together.
pub(crate) const LANES: usize = 4;

/// A first-order block `(n1·s + n0)/(d1·s + d0)`.
#[derive(Debug, Clone, Copy)]
struct FirstOrder {
    n1: f64,
    n0: f64,
    d1: f64,
    d0: f64,
}

/// The CgLp's blocks in the scalars of the module's formula.
#[derive(Debug, Clone)]
pub(crate) struct SampledCglp {
    a: f64,
    b: f64,
    c: f64,
    rho: f64,
    d: f64,
    /// `(2/π)(1 − ρ) b`.
    k: f64,
    after: Vec<FirstOrder>,
}

impl SampledCglp {
    /// `None` unless `blocks` are a one-state reset element followed by rational blocks
    /// of order at most one (the caller then takes the general path).
    pub(crate) fn new(blocks: &[Block]) -> Option<Self> {
        let (first, rest) = blocks.split_first()?;
        let Block::Reset(r) = first else {
            return None;
        };
        let [a, b, c, rho, d] = r.first_order_scalars()?;
        let after = rest
            .iter()
            .map(|blk| match blk {
                Block::Rational { tf, .. } => match (tf.num(), tf.den()) {
                    (&[n0], &[d1, d0]) => Some(FirstOrder {
                        n1: 0.0,
                        n0,
                        d1,
                        d0,
                    }),
                    (&[n1, n0], &[d1, d0]) => Some(FirstOrder { n1, n0, d1, d0 }),
                    (&[n0], &[d0]) => Some(FirstOrder {
                        n1: 0.0,
                        n0,
                        d1: 0.0,
                        d0,
                    }),
                    _ => None,
                },
                _ => None,
            })
            .collect::<Option<Vec<FirstOrder>>>()?;
        Some(Self {
            a,
            b,
            c,
            rho,
            d,
            k: 2.0 / PI * (1.0 - rho) * b,
            after,
        })
    }

    /// `(ln|𝒞1(jω)|, ∠𝒞1(jω))` (the angle in (−π, π]) at the [`LANES`] frequencies
    /// `omega` (rad/s) together, with `pi_over_omega = π/ω` given (a grid's, computed
    /// once): the formula of the module in [`wide::f64x4`] lanes, the logarithm, arc
    /// tangent and exponential by `wide`'s polynomials (within about one unit in the last
    /// place of the C library's; the unit test checks the values against the general
    /// path). A lane is `None` where the SIDF's steady state may not exist (`|ρe| ≥ 1`, as
    /// [`crate::reset::ResetElement::sidf`] has it) or a value is not finite (also where
    /// `|𝒞1|²` is subnormal, which `wide`'s logarithm does not resolve): the general path
    /// then gives the value or the error.
    pub(crate) fn log_polar(
        &self,
        omega: [f64; LANES],
        pi_over_omega: [f64; LANES],
    ) -> [Option<(f64, f64)>; LANES] {
        let (a, b, c, rho) = (
            f64x4::splat(self.a),
            f64x4::splat(self.b),
            f64x4::splat(self.c),
            f64x4::splat(self.rho),
        );
        let w = f64x4::from(omega);
        let e = (a * f64x4::from(pi_over_omega)).exp();
        let w2 = w * w;
        let lambda = w2 + a * a;
        let q = f64x4::ONE + rho * e;
        let t = f64x4::splat(self.k) * w2 * (f64x4::ONE + e);
        let s = lambda * lambda * q;
        // s·H1 = c(Tω − abqλ) + dλ²q − j c(bωqλ + aT).
        let mut re = c * (t * w - a * b * q * lambda) + f64x4::splat(self.d) * s;
        let mut im = -c * (b * w * q * lambda + a * t);
        let mut scale = s;
        for f in &self.after {
            // N·conj(D) with N = n0 + j n1 ω, D = d0 + j d1 ω.
            let (nr, ni) = (f64x4::splat(f.n0), f64x4::splat(f.n1) * w);
            let (dr, di) = (f64x4::splat(f.d0), f64x4::splat(f.d1) * w);
            let (pr, pi) = (nr * dr + ni * di, ni * dr - nr * di);
            (re, im) = (re * pr - im * pi, re * pi + im * pr);
            scale *= dr * dr + di * di;
        }
        let ratio = (re * re + im * im) / (scale * scale);
        let ln_mag = (f64x4::HALF * ratio.ln()).to_array();
        let phase = im.atan2(re).to_array();
        let (e, lambda) = (e.to_array(), lambda.to_array());
        std::array::from_fn(|i| {
            let steady = omega[i].is_finite()
                && omega[i] > 0.0
                && e[i].is_finite()
                && (self.rho * e[i]).abs() < 1.0
                && lambda[i] > 0.0;
            (steady && ln_mag[i].is_finite() && phase[i].is_finite())
                .then_some((ln_mag[i], phase[i]))
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::design::cglp::Cglp;

    /// Reference: the general path, `Block::try_response` of the CgLp's chain (Theorem 3.1
    /// through `ResetElement::sidf`, the lead by Horner's rule), on CgLps across the
    /// tuner's box (γ from −0.9 to 0.9, fr from 1 Hz to 5 kHz, ff/fr from 1.5 to 200) at
    /// frequencies from 0.01 Hz to 1 MHz: the same ln-magnitude and angle to 1e-12
    /// (absolute, in neper and rad; the values are of order 1).
    #[test]
    fn scalars_match_the_chain() {
        for gamma in [-0.9, -0.3, 0.0, 0.3, 0.6, 0.9] {
            for fr in [1.0, 37.0, 324.0, 5000.0] {
                for ratio in [1.5, 13.0, 200.0] {
                    let chain = Cglp::new(fr, ratio * fr, gamma, None)
                        .unwrap()
                        .chain()
                        .unwrap();
                    let k = SampledCglp::new(&chain.blocks).expect("an unshaped CgLp");
                    for i in (0..400).step_by(LANES) {
                        let f: [f64; LANES] = std::array::from_fn(|l| {
                            10f64.powf(-2.0 + 8.0 * (i + l) as f64 / 399.0)
                        });
                        let w = f.map(|f| 2.0 * PI * f);
                        let lanes = k.log_polar(w, w.map(|w| PI / w));
                        for l in 0..LANES {
                            let r = chain
                                .blocks
                                .iter()
                                .map(|b| b.try_response(w[l]).unwrap())
                                .product::<num_complex::Complex64>();
                            let (lm, ph) = lanes[l].expect("a steady state");
                            let d = (lm - r.norm().ln()).abs().max((ph - r.arg()).abs());
                            let f = f[l];
                            assert!(d < 1e-12, "γ {gamma} fr {fr} ratio {ratio} f {f}: {d:e}");
                        }
                    }
                }
            }
        }
    }

    /// A shaped reset element or a block of higher order has no scalar form.
    #[test]
    fn other_chains_take_the_general_path() {
        let shaped = Cglp::new(324.0, 4212.0, 0.3, None)
            .unwrap()
            .with_shaping(200.0, 400.0)
            .unwrap()
            .chain()
            .unwrap();
        assert!(SampledCglp::new(&shaped.blocks).is_none());
        let mut chain = Cglp::new(324.0, 4212.0, 0.3, None)
            .unwrap()
            .chain()
            .unwrap();
        chain.blocks.reverse();
        assert!(SampledCglp::new(&chain.blocks).is_none());
    }
}
