//! Helpers of the unit tests.

/// A xorshift generator: reproducible inputs without a dependency.
pub(crate) struct XorShift(pub(crate) u64);

impl XorShift {
    /// A value in `0..m`.
    pub(crate) fn below(&mut self, m: u64) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0 % m
    }
}

/// The bits of every value, to compare results exactly.
pub(crate) fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}
