//! The hybrid integer code shared by every coefficient coder: small values are their own
//! token, larger ones a token for their bit length plus raw extra bits.

/// Values below this are their own token in the hybrid integer code.
const DIRECT: u32 = 16;
const DIRECT_BITS: u32 = 4;
/// Tokens of the hybrid code for any `u32`.
#[cfg(any(test, feature = "reference-coders"))]
pub(crate) const UINT_TOKENS: u32 = 72;
/// Tokens needed for `u32` values below `2^31` (magnitude minus one).
pub(crate) const MAG_TOKENS: u32 = 70;

/// Hybrid integer code: `v < 16` is token `v` with no extra bits; otherwise, with
/// `n = floor(log2 v)`, the token is `16 + 2 (n - 4) + b` where `b` is the bit below the
/// leading one, and the remaining `n - 1` low bits are raw extra bits.
pub(crate) fn uint_split(v: u32) -> (u32, u32, u32) {
    if v < DIRECT {
        return (v, 0, 0);
    }
    let n = 31 - v.leading_zeros();
    let b = (v >> (n - 1)) & 1;
    let bits = n - 1;
    (
        DIRECT + ((n - DIRECT_BITS) << 1) + b,
        bits,
        v & ((1u32 << bits) - 1),
    )
}

/// Number of extra bits that follow `token`.
pub(crate) fn uint_extra_bits(token: u32) -> u32 {
    if token < DIRECT {
        0
    } else {
        DIRECT_BITS + ((token - DIRECT) >> 1) - 1
    }
}

/// The value of `token` with its `extra` bits (`None` beyond `u32`).
pub(crate) fn uint_join(token: u32, extra: u32) -> Option<u32> {
    if token < DIRECT {
        return Some(token);
    }
    let t = u64::from(token - DIRECT);
    let n = u64::from(DIRECT_BITS) + (t >> 1);
    if n > 31 {
        return None;
    }
    let v = (1u64 << n) | ((t & 1) << (n - 1)) | u64::from(extra);
    u32::try_from(v).ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hybrid_uint_round_trip_and_ranges() {
        let mut probes: Vec<u32> = (0..=70).collect();
        for n in 0..32 {
            let p = 1u32 << n;
            probes.extend([p, p - 1, p + 1, p | (p >> 1), p.wrapping_add(p - 1)]);
        }
        probes.push(u32::MAX);
        for v in probes {
            let (t, bits, extra) = uint_split(v);
            assert!(t < UINT_TOKENS, "token {t} for {v}");
            assert_eq!(uint_extra_bits(t), bits);
            assert!(bits == 0 || extra >> bits == 0);
            assert_eq!(uint_join(t, extra), Some(v));
            if v < 1 << 31 {
                assert!(t < MAG_TOKENS);
            }
        }
        assert_eq!(uint_split(u32::MAX).0, UINT_TOKENS - 1);
        assert_eq!(uint_split((1 << 31) - 1).0, MAG_TOKENS - 1);
    }
}
