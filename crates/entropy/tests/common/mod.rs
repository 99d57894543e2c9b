//! The deterministic test RNG shared by the integration tests.

// Each test crate uses its own subset of the helpers.
#![allow(dead_code)]

/// Xorshift64: fixed sequences on every platform, without a dependency. The state must be
/// nonzero.
pub struct XorShift(pub u64);

impl XorShift {
    /// A generator for any `seed` (the state is made odd, hence nonzero).
    pub fn new(seed: u64) -> Self {
        Self(seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1)
    }

    /// The next 64 random bits.
    pub fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }

    /// Uniform-ish in `0..n` (`0` for `n = 0`).
    pub fn below(&mut self, n: u64) -> u64 {
        self.next() % n.max(1)
    }

    /// Draws from a distribution given by integer weights.
    pub fn pick(&mut self, weights: &[u64]) -> usize {
        let total: u64 = weights.iter().sum();
        let mut x = self.next() % total;
        for (i, &w) in weights.iter().enumerate() {
            if x < w {
                return i;
            }
            x -= w;
        }
        weights.len() - 1
    }

    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in (0, 1], safe to take the logarithm of.
    pub fn unit_nonzero(&mut self) -> f64 {
        ((self.next() >> 11) + 1) as f64 / (1u64 << 53) as f64
    }

    /// Roughly standard normal (sum of uniforms).
    pub fn normal(&mut self) -> f64 {
        (0..4).map(|_| self.unit()).sum::<f64>() * 3f64.sqrt() - 2.0 * 3f64.sqrt()
    }

    /// Laplacian with the given mean magnitude, rounded to an integer.
    pub fn laplace(&mut self, scale: f64) -> i32 {
        let m = (-self.unit_nonzero().ln() * scale).round() as i32;
        if self.below(2) == 0 {
            m
        } else {
            -m
        }
    }

    /// Geometric-ish small value: 0 most often.
    pub fn small(&mut self) -> u32 {
        (self.next().trailing_zeros() / 2).min(31)
    }
}
