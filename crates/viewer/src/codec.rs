//! Producing the second clip of a comparison with the codec.

use mocap_codec::{Decoder, Encoder, Report, Settings};
use mocap_io::clip::Clip;

use crate::error::Result;

/// `original` encoded at `t_l` (with `t_U = t_u_ratio * t_L` and the
/// default primitive database) and decoded again, with the encoder's report.
pub fn roundtrip(original: &Clip, t_l: f64, t_u_ratio: f64) -> Result<(Clip, Report)> {
    let db = mocap_codec::default_database()?;
    let settings = Settings {
        t_u_ratio,
        ..Settings::with_t_l(t_l)
    };
    let enc = Encoder::new(Some(&db), settings)?.encode(&original.skeleton, &original.motion)?;
    let clip = decode(original, &enc.bytes)?;
    Ok((clip, enc.report))
}

/// Decodes an `.mcz` stream of `original` (its skeleton is used when the
/// stream does not embed one; the default database when the stream needs it).
pub fn decode(original: &Clip, mcz: &[u8]) -> Result<Clip> {
    let db = mocap_codec::default_database()?;
    let dec = Decoder::new(Some(&db)).decode(mcz, Some(&original.skeleton))?;
    Ok(Clip {
        format: original.format,
        skeleton: dec.skeleton,
        motion: dec.motion,
        warnings: Vec::new(),
    })
}
