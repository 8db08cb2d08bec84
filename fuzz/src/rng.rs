//! A small deterministic generator (SplitMix64): the same seed gives the same inputs on
//! every machine, so a CI failure is reproduced by `--seed N --case I`.

#[derive(Clone, Debug)]
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Rng {
        Rng(seed)
    }
    /// The generator of case `i`: independent of how many draws earlier cases made.
    pub fn split(&self, i: u64) -> Rng {
        let mut r = Rng(self.0 ^ i.wrapping_mul(0x9E37_79B9_7F4A_7C15));
        r.next_u64();
        r
    }
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in `0..n` (`n > 0`).
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }
    pub fn range_f64(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn split_streams_are_reproducible_and_distinct() {
        let r = super::Rng::new(7);
        assert_eq!(r.split(3).next_u64(), r.split(3).next_u64());
        assert_ne!(r.split(3).next_u64(), r.split(4).next_u64());
    }
}
