//! SplitMix64: a tiny, fully specified PRNG, so training results depend only on the seed and
//! not on any external crate's algorithm choices.

/// The SplitMix64 output mix (also a good 64-bit finalizer; bijective).
#[inline]
pub(crate) fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// SplitMix64 generator (Steele, Lea, Flood 2014).
#[derive(Debug, Clone)]
pub(crate) struct SplitMix64 {
    state: u64,
}

const GAMMA: u64 = 0x9E37_79B9_7F4A_7C15;

impl SplitMix64 {
    /// A stream for one joint: independent of every other joint's stream and of the order
    /// in which joints are processed.
    pub(crate) fn for_joint(seed: u64, joint: usize) -> Self {
        let j = mix64((joint as u64).wrapping_add(0x6A09_E667_F3BC_C909));
        SplitMix64 {
            state: mix64(seed ^ j),
        }
    }

    pub(crate) fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(GAMMA);
        mix64(self.state)
    }

    /// Uniform in `[0, 1)` with 53 random bits.
    pub(crate) fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform in `0..n` for `n >= 1` (Lemire's multiply-high; the tiny bias for huge `n`
    /// is irrelevant for choosing a seed segment).
    pub(crate) fn below(&mut self, n: usize) -> usize {
        ((u128::from(self.next_u64()) * n as u128) >> 64) as usize
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reference_values() {
        // First outputs of SplitMix64 seeded with 0 (state starts at 0).
        let mut r = SplitMix64 { state: 0 };
        assert_eq!(r.next_u64(), 0xE220_A839_7B1D_CDAF);
        assert_eq!(r.next_u64(), 0x6E78_9E6A_A1B9_65F4);
    }

    #[test]
    fn ranges() {
        let mut r = SplitMix64::for_joint(7, 3);
        for _ in 0..1000 {
            let x = r.next_f64();
            assert!((0.0..1.0).contains(&x));
            assert!(r.below(5) < 5);
        }
        assert_ne!(
            SplitMix64::for_joint(7, 3).next_u64(),
            SplitMix64::for_joint(7, 4).next_u64()
        );
    }
}
