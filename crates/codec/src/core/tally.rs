//! Estimated bit costs per joint and per kind of symbol, for reports.
//!
//! The entropy stream does not attribute its bits, so they are estimated
//! from the same statistics its static models use: each symbol costs
//! `-log2(count / total)` under its model's histogram; residual coefficients
//! are costed as alternating zero-run and value tokens under their own
//! histograms (large values cost an extra `log2` of their magnitude). The
//! estimate is within a few percent of the real payload.

use std::collections::BTreeMap;

/// What a symbol encodes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum SymbolKind {
    /// Segment lengths.
    Length,
    /// Rotation segment modes.
    Mode,
    /// Primitive ids.
    Primitive,
    /// Rotation quantizer steps.
    Step,
    /// Rotation residual coefficients.
    RotationCoeffs,
    /// Translation modes and steps.
    TranslationSide,
    /// Translation residual coefficients.
    TranslationCoeffs,
}

impl SymbolKind {
    /// All kinds in report order.
    pub const ALL: [SymbolKind; 7] = [
        SymbolKind::Length,
        SymbolKind::Mode,
        SymbolKind::Primitive,
        SymbolKind::Step,
        SymbolKind::RotationCoeffs,
        SymbolKind::TranslationSide,
        SymbolKind::TranslationCoeffs,
    ];

    /// Short label.
    pub fn label(self) -> &'static str {
        match self {
            SymbolKind::Length => "segment lengths",
            SymbolKind::Mode => "segment modes",
            SymbolKind::Primitive => "primitive ids",
            SymbolKind::Step => "rotation steps",
            SymbolKind::RotationCoeffs => "rotation coefficients",
            SymbolKind::TranslationSide => "translation modes/steps",
            SymbolKind::TranslationCoeffs => "translation coefficients",
        }
    }
}

/// Model key: (0 categorical / 1 run / 2 value, model or channel id).
type Key = (u8, u32);

/// One costed symbol: joint, kind, model key, symbol, extra raw bits.
type Record = (u32, SymbolKind, Key, i64, f64);

/// Collects symbols with their joint and model.
#[derive(Debug, Default, Clone)]
pub struct Tally {
    // (model key) -> histogram; records of (joint, kind, model key, symbol)
    hist: BTreeMap<Key, BTreeMap<i64, u64>>,
    records: Vec<Record>,
}

fn bucket(v: i64) -> (i64, f64) {
    // Values beyond 16 share a bucket per octave plus raw bits.
    let a = v.unsigned_abs();
    if a < 16 {
        (v, 0.0)
    } else {
        let bits = 63 - a.leading_zeros();
        (v.signum() * (16 + i64::from(bits)), f64::from(bits - 1))
    }
}

impl Tally {
    /// Records one categorical symbol under model `model` (any stable key).
    pub fn symbol(&mut self, joint: usize, kind: SymbolKind, model: u32, symbol: u32) {
        self.add(joint, kind, (0, model), i64::from(symbol), 0.0);
    }

    fn add(&mut self, joint: usize, kind: SymbolKind, key: Key, s: i64, extra: f64) {
        *self.hist.entry(key).or_default().entry(s).or_default() += 1;
        self.records.push((joint as u32, kind, key, s, extra));
    }

    /// Records a block of coefficients on channel `channel`.
    pub fn coeffs(&mut self, joint: usize, kind: SymbolKind, channel: u32, values: &[i32]) {
        let mut run = 0i64;
        for &v in values {
            if v == 0 {
                run += 1;
                continue;
            }
            let (b, e) = bucket(run);
            self.add(joint, kind, (1, channel), b, e);
            run = 0;
            let (b, e) = bucket(i64::from(v));
            self.add(joint, kind, (2, channel), b, e);
        }
        let (b, e) = bucket(run);
        self.add(joint, kind, (1, channel), b, e);
    }

    /// Estimated bits per joint and kind: `bits[joint][kind index]`.
    pub fn bits(&self, joints: usize) -> Vec<[f64; 7]> {
        let totals: BTreeMap<Key, u64> = self
            .hist
            .iter()
            .map(|(k, h)| (*k, h.values().sum()))
            .collect();
        let mut out = vec![[0.0; 7]; joints];
        for (j, kind, key, s, extra) in &self.records {
            let c = self
                .hist
                .get(key)
                .and_then(|h| h.get(s))
                .copied()
                .unwrap_or(1);
            let n = totals.get(key).copied().unwrap_or(1);
            let bits = -mocap_core::detmath::log2((c as f64) / (n as f64)) + extra;
            let ki = SymbolKind::ALL.iter().position(|k| k == kind).unwrap_or(0);
            if let Some(row) = out.get_mut(*j as usize) {
                row[ki] += bits;
            }
        }
        out
    }
}
