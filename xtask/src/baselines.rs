//! Lossless baselines on the same clips: `xz -9` (liblzma preset 9, CRC64
//! check, as the `xz` tool) and `zstd -19`, each of the raw DOF stream
//! (frame-major little-endian `f32`, the codec's denominator) and of the AMC
//! text file. Every output is decompressed and compared with its input.

use std::io::{Read, Write};

use anyhow::{ensure, Result};
use mocap_io::Motion;

/// Compressed sizes in bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Baselines {
    /// xz -9 of the raw `f32` stream.
    pub xz_raw: usize,
    /// zstd -19 of the raw `f32` stream.
    pub zstd_raw: usize,
    /// xz -9 of the AMC text.
    pub xz_amc: usize,
    /// zstd -19 of the AMC text.
    pub zstd_amc: usize,
}

/// The raw DOF stream: every value as a little-endian `f32`, frame-major.
pub fn raw_f32(motion: &Motion) -> Vec<u8> {
    motion
        .values
        .iter()
        .flat_map(|v| (*v as f32).to_le_bytes())
        .collect()
}

/// `xz -9` of `data`, checked by decompression.
pub fn xz9(data: &[u8]) -> Result<usize> {
    let mut enc = liblzma::write::XzEncoder::new(Vec::new(), 9);
    enc.write_all(data)?;
    let out = enc.finish()?;
    let mut back = Vec::with_capacity(data.len());
    liblzma::read::XzDecoder::new(out.as_slice()).read_to_end(&mut back)?;
    ensure!(back == data, "xz round trip differs");
    Ok(out.len())
}

/// `zstd -19` of `data`, checked by decompression.
pub fn zstd19(data: &[u8]) -> Result<usize> {
    let out = zstd::bulk::compress(data, 19)?;
    let back = zstd::bulk::decompress(&out, data.len())?;
    ensure!(back == data, "zstd round trip differs");
    Ok(out.len())
}

/// All four baselines of a clip.
pub fn measure(motion: &Motion, amc_text: &[u8]) -> Result<Baselines> {
    let raw = raw_f32(motion);
    Ok(Baselines {
        xz_raw: xz9(&raw)?,
        zstd_raw: zstd19(&raw)?,
        xz_amc: xz9(amc_text)?,
        zstd_amc: zstd19(amc_text)?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn compressors_shrink_redundant_data() {
        let data: Vec<u8> = (0..20_000u32).map(|i| (i % 7) as u8).collect();
        let (x, z) = (xz9(&data).unwrap(), zstd19(&data).unwrap());
        assert!(x < data.len() / 20 && z < data.len() / 20, "{x} {z}");
    }

    #[test]
    fn raw_stream_is_four_bytes_per_value() {
        let mut m = Motion::new(2, 30.0, mocap_io::AngleUnit::Degrees);
        m.push_frame(&[1.0, -2.5]).unwrap();
        let raw = raw_f32(&m);
        assert_eq!(raw.len() as u64, m.raw_bytes());
        assert_eq!(&raw[4..], &(-2.5f32).to_le_bytes());
    }
}
