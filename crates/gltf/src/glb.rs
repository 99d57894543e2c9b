//! The GLB container: a 12-byte header, a JSON chunk and an optional BIN
//! chunk, each padded to 4 bytes.

use crate::{Error, Result};

const MAGIC: &[u8; 4] = b"glTF";
const JSON: u32 = 0x4E4F_534A;
const BIN: u32 = 0x004E_4942;

/// Packs JSON and binary data into GLB bytes (JSON padded with spaces, BIN
/// with zeros, as the specification asks).
pub(crate) fn pack(json: &[u8], bin: &[u8]) -> Vec<u8> {
    let jpad = (4 - json.len() % 4) % 4;
    let bpad = (4 - bin.len() % 4) % 4;
    let jlen = json.len() + jpad;
    let blen = bin.len() + bpad;
    let total = 12 + 8 + jlen + if bin.is_empty() { 0 } else { 8 + blen };
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(jlen as u32).to_le_bytes());
    out.extend_from_slice(&JSON.to_le_bytes());
    out.extend_from_slice(json);
    out.extend(std::iter::repeat(b' ').take(jpad));
    if !bin.is_empty() {
        out.extend_from_slice(&(blen as u32).to_le_bytes());
        out.extend_from_slice(&BIN.to_le_bytes());
        out.extend_from_slice(bin);
        out.extend(std::iter::repeat(0u8).take(bpad));
    }
    out
}

fn u32_at(b: &[u8], at: usize) -> Result<u32> {
    b.get(at..at + 4)
        .and_then(|s| s.try_into().ok())
        .map(u32::from_le_bytes)
        .ok_or_else(|| Error::Malformed("GLB truncated".into()))
}

/// Splits GLB bytes into the JSON chunk and the BIN chunk (if any).
pub(crate) fn unpack(b: &[u8]) -> Result<(&[u8], Option<&[u8]>)> {
    if b.len() < 12 || &b[..4] != MAGIC {
        return Err(Error::Malformed("not a GLB file (no `glTF` magic)".into()));
    }
    let version = u32_at(b, 4)?;
    if version != 2 {
        return Err(Error::Unsupported(format!("GLB version {version}")));
    }
    let length = u32_at(b, 8)? as usize;
    if length > b.len() || length < 12 {
        return Err(Error::Malformed(format!(
            "GLB header says {length} bytes, file has {}",
            b.len()
        )));
    }
    let b = &b[..length];
    let mut at = 12;
    let mut json = None;
    let mut bin = None;
    while at < b.len() {
        let len = u32_at(b, at)? as usize;
        let kind = u32_at(b, at + 4)?;
        let start = at + 8;
        let end = start
            .checked_add(len)
            .filter(|e| *e <= b.len())
            .ok_or_else(|| Error::Malformed("GLB chunk runs past the end".into()))?;
        match kind {
            JSON if json.is_none() && at == 12 => json = Some(&b[start..end]),
            BIN if bin.is_none() && json.is_some() => bin = Some(&b[start..end]),
            JSON | BIN => return Err(Error::Malformed("GLB chunks out of order".into())),
            _ => {} // unknown chunks are to be ignored
        }
        at = end;
    }
    let json = json.ok_or_else(|| Error::Malformed("GLB has no JSON chunk".into()))?;
    Ok((json, bin))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pack_unpack() {
        let g = pack(b"{\"a\":1}", &[1, 2, 3]);
        assert_eq!(g.len() % 4, 0);
        let (j, b) = unpack(&g).unwrap();
        assert_eq!(j, b"{\"a\":1} ");
        assert_eq!(b.unwrap(), &[1, 2, 3, 0]);
        for n in 0..g.len() {
            let mut h = g[..n].to_vec();
            if n >= 12 {
                h[8..12].copy_from_slice(&(n as u32).to_le_bytes());
            }
            let _ = unpack(&h);
        }
    }
}
