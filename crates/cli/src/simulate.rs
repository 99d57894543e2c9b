//! `mocap simulate-loss`: drops and damages packets of a packet file, as a
//! lossy channel would, reproducibly for a seed.

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use clap::Args;
use mocap_codec::stream::PacketKind;

use crate::common::{self, num, percent};
use crate::decode::read_stream;
use crate::packets::{self, Item};

/// Options of `mocap simulate-loss`.
#[derive(Args, Debug)]
pub(crate) struct SimulateArgs {
    /// Input packet file (`mocap encode --stream`).
    input: PathBuf,
    /// Output packet file.
    #[arg(short, long, value_name = "OUT")]
    output: PathBuf,
    /// Probability of dropping each segment packet (0..=1).
    #[arg(long, value_name = "P")]
    loss: f64,
    /// Seed of the loss pattern: the same seed and input give the same output.
    #[arg(long, value_name = "N")]
    seed: u64,
    /// Probability that a packet not dropped gets one random byte flipped
    /// (0..=1).
    #[arg(long, value_name = "P2", default_value_t = 0.0)]
    flip: f64,
    /// Also drop and damage header and end packets (by default only segment
    /// packets are).
    #[arg(long)]
    drop_all_kinds: bool,
}

/// SplitMix64: small, fast, and the same sequence on every platform.
pub(crate) struct SplitMix(pub(crate) u64);

impl SplitMix {
    /// The next 64 random bits.
    pub(crate) fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1), from the top 53 bits.
    pub(crate) fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Rejects a value that is not a probability.
pub(crate) fn check_probability(name: &str, p: f64) -> Result<()> {
    if !(p.is_finite() && (0.0..=1.0).contains(&p)) {
        bail!("{name} must be a probability in 0..=1, got {p}");
    }
    Ok(())
}

/// What a packet covers, for the lists.
fn describe(p: &Item, groups: bool) -> String {
    match p.kind {
        PacketKind::Segment if groups => format!(
            "frames {}..{} joints {}..{}",
            p.frames.start, p.frames.end, p.joints.start, p.joints.end
        ),
        PacketKind::Segment => format!("{}..{}", p.frames.start, p.frames.end),
        PacketKind::Header => format!("header (seq {})", p.seq),
        PacketKind::End => format!("end (seq {})", p.seq),
        PacketKind::Redundant => format!("redundant copy (seq {})", p.seq),
        _ => format!("packet seq {}", p.seq),
    }
}

/// Counts by kind: `2 header, 60 segment, 1 end`.
fn kinds<'a>(items: impl Iterator<Item = &'a Item>) -> String {
    let (mut h, mut s, mut e, mut r) = (0, 0, 0, 0);
    for p in items {
        match p.kind {
            PacketKind::Header => h += 1,
            PacketKind::Segment => s += 1,
            PacketKind::End => e += 1,
            PacketKind::Redundant => r += 1,
            _ => {}
        }
    }
    let copies = if r > 0 {
        format!(", {r} redundant")
    } else {
        String::new()
    };
    format!("{h} header, {s} segment, {e} end{copies}")
}

pub(crate) fn run(a: &SimulateArgs) -> Result<()> {
    check_probability("--loss", a.loss)?;
    check_probability("--flip", a.flip)?;
    let bytes = read_stream(&a.input)?;
    if !packets::is_packet_file(&bytes) {
        bail!(
            "{} is not a packet file (written by `mocap encode --stream`)",
            a.input.display()
        );
    }
    let scan = packets::scan(&bytes);
    // Several joint groups per period: the lists name the joints too.
    let groups = {
        let mut g: Vec<_> = scan
            .packets
            .iter()
            .filter(|p| p.kind == PacketKind::Segment)
            .map(|p| (p.joints.start, p.joints.end))
            .collect();
        g.sort_unstable();
        g.dedup();
        g.len() > 1
    };
    let mut rng = SplitMix(a.seed);
    let mut out: Vec<u8> = Vec::with_capacity(bytes.len());
    let (mut dropped, mut flipped, mut kept) = (Vec::new(), Vec::new(), Vec::new());
    let mut eligible = 0usize;
    // Packets and damaged stretches in file order; damage already present is
    // passed through untouched.
    let mut damaged = scan.damaged.iter().peekable();
    for p in &scan.packets {
        while let Some(d) = damaged.next_if(|d| d.at.start < p.at.start) {
            out.extend_from_slice(bytes.get(d.at.clone()).unwrap_or(&[]));
        }
        let raw = bytes.get(p.at.clone()).unwrap_or(&[]);
        // Redundant copies are lost like the packets they copy.
        let data = matches!(p.kind, PacketKind::Segment | PacketKind::Redundant);
        if !(a.drop_all_kinds || data) {
            out.extend_from_slice(raw);
            kept.push(p);
            continue;
        }
        eligible += 1;
        // Four draws per packet whatever happens, so the dropped set of a
        // seed does not depend on --flip.
        let (u_drop, u_flip, pos, xor) = (rng.unit(), rng.unit(), rng.next(), rng.next());
        if u_drop < a.loss {
            dropped.push(p);
            continue;
        }
        kept.push(p);
        let start = out.len();
        out.extend_from_slice(raw);
        if u_flip < a.flip && !raw.is_empty() {
            let at = (pos % raw.len() as u64) as usize;
            // 1..=255: the byte always changes.
            let mask = 1 + (xor % 255) as u8;
            if let Some(b) = out.get_mut(start + at) {
                *b ^= mask;
            }
            flipped.push((p, at));
        }
    }
    for d in damaged {
        out.extend_from_slice(bytes.get(d.at.clone()).unwrap_or(&[]));
    }
    std::fs::write(&a.output, &out)
        .with_context(|| format!("cannot write {}", a.output.display()))?;

    let passed = if scan.damaged.is_empty() {
        String::new()
    } else {
        format!(
            "; {} damaged stretches passed through unchanged",
            scan.damaged.len()
        )
    };
    println!(
        "input:     {}: {} ({}), {} B{passed}",
        a.input.display(),
        common::plural(scan.packets.len(), "packet"),
        kinds(scan.packets.iter()),
        bytes.len()
    );
    let which = if a.drop_all_kinds {
        "every packet"
    } else {
        "each segment packet (and redundant copy; header and end packets kept)"
    };
    println!(
        "channel:   loss {} for {which}, flip {} of the rest, seed {}",
        num(a.loss),
        num(a.flip),
        a.seed
    );
    let list: Vec<String> = dropped.iter().map(|p| describe(p, groups)).collect();
    let copies = scan.packets.iter().any(|p| p.kind == PacketKind::Redundant);
    let what = match (a.drop_all_kinds, copies) {
        (true, _) => "packets",
        (false, false) => "segment packets",
        (false, true) => "segment packets and redundant copies",
    };
    let ranges = if groups { "" } else { " frames" };
    println!(
        "dropped:   {} of {eligible} {what} ({}){}",
        dropped.len(),
        percent(dropped.len() as f64, eligible as f64),
        if list.is_empty() {
            String::new()
        } else {
            format!(",{ranges} {}", packets::list(&list, 10))
        }
    );
    let list: Vec<String> = flipped
        .iter()
        .map(|(p, at)| format!("{} at byte {at}", describe(p, groups)))
        .collect();
    println!(
        "damaged:   {} (one byte flipped in each){}",
        common::plural(flipped.len(), "packet"),
        if list.is_empty() {
            String::new()
        } else {
            format!(",{ranges} {}", packets::list(&list, 10))
        }
    );
    println!(
        "output:    {}: {} ({}), {} B",
        a.output.display(),
        common::plural(kept.len(), "packet"),
        kinds(kept.iter().copied()),
        out.len()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::SplitMix;

    #[test]
    fn splitmix_matches_the_reference_sequence() {
        // First outputs of the reference SplitMix64 for seed 0.
        let mut r = SplitMix(0);
        assert_eq!(r.next(), 0xE220_A839_7B1D_CDAF);
        assert_eq!(r.next(), 0x6E78_9E6A_A1B9_65F4);
        let u = SplitMix(7).unit();
        assert!((0.0..1.0).contains(&u));
    }
}
