//! Producing the second clip of a comparison with the codec.

use mocap_codec::primitives::Database;
use mocap_codec::{Decoder, Encoder, Report, Settings};
use mocap_io::clip::Clip;

use crate::error::Result;

/// `original` encoded at `t_l` (with `t_U = t_u_ratio * t_L` and the
/// default primitive database) and decoded again, with the encoder's report.
pub fn roundtrip(original: &Clip, t_l: f64, t_u_ratio: f64) -> Result<(Clip, Report)> {
    let db = mocap_codec::default_database()?;
    let settings = Settings::default().with_t_l(t_l).with_t_u_ratio(t_u_ratio);
    roundtrip_with(original, Some(&db), settings)
}

/// `original` encoded with `settings` and `db` and decoded again with the
/// same database, with the encoder's report.
pub fn roundtrip_with(
    original: &Clip,
    db: Option<&Database>,
    settings: Settings,
) -> Result<(Clip, Report)> {
    let enc = Encoder::new(db, settings)?.encode(&original.skeleton, &original.motion)?;
    let clip = decode_with(original, db, &enc.bytes)?;
    Ok((clip, enc.report))
}

/// Decodes an `.mcz` stream of `original` (its skeleton is used when the
/// stream does not embed one; the default database when the stream needs it).
pub fn decode(original: &Clip, mcz: &[u8]) -> Result<Clip> {
    let db = mocap_codec::default_database()?;
    decode_with(original, Some(&db), mcz)
}

/// Decodes an `.mcz` stream of `original` with `db` (its skeleton is used
/// when the stream does not embed one).
pub fn decode_with(original: &Clip, db: Option<&Database>, mcz: &[u8]) -> Result<Clip> {
    let dec = Decoder::new(db).decode(mcz, Some(&original.skeleton))?;
    Ok(Clip {
        format: original.format,
        skeleton: dec.skeleton,
        motion: dec.motion,
        warnings: Vec::new(),
    })
}
