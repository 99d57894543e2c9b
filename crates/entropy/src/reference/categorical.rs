//! Small-alphabet categorical streams (e.g. primitive ids), with an embedded or external model.

use crate::bytes::{write_varint, Reader};
use crate::categorical::check_alphabet;
use crate::model::{
    coder_exhausted, read_alphabet, read_count_table, read_payload, write_count_table,
    write_payload, Ans, CodingModel,
};
use crate::{CategoricalModel, Error, Limits, Result, StreamKind};

use super::{counts_to_store, read_stream_header, write_stream_header};

#[derive(Debug, Clone)]
enum EncoderModelSource {
    /// Model derived from the pushed symbols at `finish`, stored in the header.
    Embedded { counts: Vec<u64> },
    /// Caller-supplied model; only its fingerprint goes into the stream.
    External(CategoricalModel),
}

/// Encoder for one categorical stream: push any number of symbols (from any number of
/// segments), then call [`finish`](Self::finish) once to get the whole stream.
///
/// Symbols are buffered and coded in reverse at the end, because ANS is last-in first-out;
/// the decoder therefore returns them in push order.
///
/// Reference code (feature `reference-coders`): the codec codes its symbols in a mixed
/// stream ([`MixedEncoder`](crate::MixedEncoder)).
///
/// ```
/// use mocap_entropy::{CategoricalDecoder, CategoricalEncoder, Limits};
///
/// # fn main() -> mocap_entropy::Result<()> {
/// // One categorical stream for all segments' primitive ids.
/// let mut ids = CategoricalEncoder::new(16)?;
/// for segment in [[3u32, 3, 7], [3, 1, 3]] {
///     ids.extend_from_slice(&segment)?;
/// }
/// let id_bytes = ids.finish()?;
///
/// let mut dec = CategoricalDecoder::new(&id_bytes, &Limits::default())?;
/// assert_eq!(dec.next_symbol()?, Some(3));
/// let mut rest = Vec::new();
/// dec.decode_n(5, &mut rest)?;
/// assert_eq!(rest, [3, 7, 3, 1, 3]);
/// assert_eq!(dec.next_symbol()?, None);
/// assert_eq!(dec.finish()?, id_bytes.len());
/// # Ok(())
/// # }
/// ```
#[derive(Debug, Clone)]
pub struct CategoricalEncoder {
    alphabet_size: u32,
    source: EncoderModelSource,
    symbols: Vec<u32>,
}

impl CategoricalEncoder {
    /// Encoder whose model is built from the data and embedded in the stream header.
    ///
    /// `alphabet_size` must be in `1..=MAX_ALPHABET`.
    pub fn new(alphabet_size: u32) -> Result<Self> {
        check_alphabet(alphabet_size)?;
        Ok(Self {
            alphabet_size,
            source: EncoderModelSource::Embedded {
                counts: vec![0; alphabet_size as usize],
            },
            symbols: Vec::new(),
        })
    }

    /// Encoder using an external model; the decoder must be given the same model
    /// ([`CategoricalDecoder::with_model`]).
    pub fn with_model(model: CategoricalModel) -> Self {
        Self {
            alphabet_size: model.alphabet_size(),
            source: EncoderModelSource::External(model),
            symbols: Vec::new(),
        }
    }

    /// Size of the alphabet symbols must lie in.
    pub fn alphabet_size(&self) -> u32 {
        self.alphabet_size
    }

    /// Number of symbols pushed so far.
    pub fn len(&self) -> usize {
        self.symbols.len()
    }

    /// True if no symbol has been pushed.
    pub fn is_empty(&self) -> bool {
        self.symbols.is_empty()
    }

    /// Appends one symbol.
    ///
    /// Fails with [`Error::SymbolOutOfRange`] outside the alphabet, or
    /// [`Error::SymbolNotInModel`] for a zero-frequency symbol of an external model.
    pub fn push(&mut self, symbol: u32) -> Result<()> {
        match &mut self.source {
            EncoderModelSource::Embedded { counts } => {
                let slot = counts
                    .get_mut(symbol as usize)
                    .ok_or(Error::SymbolOutOfRange {
                        symbol,
                        alphabet_size: self.alphabet_size,
                    })?;
                *slot += 1;
            }
            EncoderModelSource::External(model) => {
                if symbol >= self.alphabet_size {
                    return Err(Error::SymbolOutOfRange {
                        symbol,
                        alphabet_size: self.alphabet_size,
                    });
                }
                if !model.coding().contains(symbol) {
                    return Err(Error::SymbolNotInModel(symbol));
                }
            }
        }
        self.symbols.push(symbol);
        Ok(())
    }

    /// Appends every symbol of `symbols`; stops at the first invalid one (earlier ones stay).
    pub fn extend_from_slice(&mut self, symbols: &[u32]) -> Result<()> {
        self.symbols.reserve(symbols.len());
        symbols.iter().try_for_each(|&s| self.push(s))
    }

    /// Encodes the stream and returns its bytes.
    pub fn finish(self) -> Result<Vec<u8>> {
        let mut out = Vec::new();
        self.finish_into(&mut out)?;
        Ok(out)
    }

    /// Encodes the stream and appends its bytes to `out` (e.g. a container buffer).
    pub fn finish_into(self, out: &mut Vec<u8>) -> Result<()> {
        let n = self.symbols.len() as u64;
        match self.source {
            EncoderModelSource::Embedded { counts } => {
                write_stream_header(out, StreamKind::Categorical, n);
                write_varint(out, u64::from(self.alphabet_size));
                if n == 0 {
                    return Ok(());
                }
                let stored = counts_to_store(&counts, n)?;
                write_count_table(out, &stored);
                let model = CodingModel::from_counts(&stored)?;
                encode_symbols(&model, &self.symbols, out)
            }
            EncoderModelSource::External(model) => {
                write_stream_header(out, StreamKind::CategoricalExternal, n);
                out.extend_from_slice(&model.fingerprint().to_le_bytes());
                if n == 0 {
                    return Ok(());
                }
                encode_symbols(model.coding(), &self.symbols, out)
            }
        }
    }
}

fn encode_symbols(model: &CodingModel, symbols: &[u32], out: &mut Vec<u8>) -> Result<()> {
    let mut coder = Ans::new();
    // Reverse order: ANS is a stack, and the decoder must see the first symbol first.
    for &s in symbols.iter().rev() {
        model.encode(&mut coder, s)?;
    }
    write_payload(out, coder)
}

/// Pull-style decoder for a categorical stream.
#[derive(Debug, Clone)]
pub struct CategoricalDecoder {
    model: CodingModel,
    coder: Ans,
    remaining: u64,
    total: u64,
    encoded_len: usize,
}

impl CategoricalDecoder {
    /// Opens a stream that embeds its own model (written by [`CategoricalEncoder::new`]).
    ///
    /// `bytes` may continue past the stream; [`encoded_len`](Self::encoded_len) tells where it
    /// ends. A stream that needs an external model gives [`Error::WrongStreamKind`].
    pub fn new(bytes: &[u8], limits: &Limits) -> Result<Self> {
        Self::open(bytes, None, limits)
    }

    /// Opens a stream encoded with the external `model` (by [`CategoricalEncoder::with_model`]).
    ///
    /// Gives [`Error::ModelMismatch`] if the stream was coded with a different model and
    /// [`Error::WrongStreamKind`] if the stream embeds its own model.
    pub fn with_model(bytes: &[u8], model: &CategoricalModel, limits: &Limits) -> Result<Self> {
        Self::open(bytes, Some(model), limits)
    }

    fn open(bytes: &[u8], external: Option<&CategoricalModel>, limits: &Limits) -> Result<Self> {
        let mut r = Reader::new(bytes);
        let expected = if external.is_some() {
            StreamKind::CategoricalExternal
        } else {
            StreamKind::Categorical
        };
        let n = read_stream_header(&mut r, expected, limits)?;
        let model = match external {
            Some(model) => {
                let found = r.u32_le("model fingerprint")?;
                let expected = model.fingerprint();
                if found != expected {
                    return Err(Error::ModelMismatch { found, expected });
                }
                model.coding().clone()
            }
            None => {
                let k = read_alphabet(&mut r, limits)?;
                let counts = if n == 0 {
                    // No table is stored; a placeholder model keeps the alphabet size visible.
                    let mut counts = vec![0u64; k];
                    if let Some(first) = counts.first_mut() {
                        *first = 1;
                    }
                    counts
                } else {
                    read_count_table(&mut r, k, false)?
                };
                CodingModel::from_counts(&counts)?
            }
        };
        let coder = if n == 0 {
            Ans::new()
        } else {
            read_payload(&mut r, limits)?
        };
        Ok(Self {
            model,
            coder,
            remaining: n,
            total: n,
            encoded_len: r.position(),
        })
    }

    /// Size of the alphabet.
    pub fn alphabet_size(&self) -> u32 {
        self.model.alphabet_size()
    }

    /// Total number of symbols in the stream.
    pub fn len(&self) -> u64 {
        self.total
    }

    /// True if the stream holds no symbols.
    pub fn is_empty(&self) -> bool {
        self.total == 0
    }

    /// Number of symbols not yet decoded.
    pub fn remaining(&self) -> u64 {
        self.remaining
    }

    /// Number of bytes the stream occupies at the start of the input.
    pub fn encoded_len(&self) -> usize {
        self.encoded_len
    }

    /// Decodes the next symbol, or returns `Ok(None)` once all symbols were read.
    pub fn next_symbol(&mut self) -> Result<Option<u32>> {
        if self.remaining == 0 {
            return Ok(None);
        }
        let s = self.model.decode(&mut self.coder)?;
        self.remaining -= 1;
        Ok(Some(s))
    }

    /// Decodes `n` symbols and appends them to `out`; fails with [`Error::EndOfStream`]
    /// (decoding nothing) if fewer than `n` remain.
    pub fn decode_n(&mut self, n: usize, out: &mut Vec<u32>) -> Result<()> {
        self.check_available(n)?;
        out.reserve(n);
        for _ in 0..n {
            out.push(self.model.decode(&mut self.coder)?);
            self.remaining -= 1;
        }
        Ok(())
    }

    /// Fills `out` with the next `out.len()` symbols; fails with [`Error::EndOfStream`]
    /// (decoding nothing) if fewer remain.
    pub fn decode_into(&mut self, out: &mut [u32]) -> Result<()> {
        self.check_available(out.len())?;
        for slot in out.iter_mut() {
            *slot = self.model.decode(&mut self.coder)?;
            self.remaining -= 1;
        }
        Ok(())
    }

    fn check_available(&self, n: usize) -> Result<()> {
        if n as u64 > self.remaining {
            return Err(Error::EndOfStream {
                requested: n as u64,
                remaining: self.remaining,
            });
        }
        Ok(())
    }

    /// Checks that every symbol was read and that the payload was consumed exactly, which
    /// catches many (not all) corruptions; returns [`encoded_len`](Self::encoded_len).
    pub fn finish(self) -> Result<usize> {
        if self.remaining > 0 {
            return Err(Error::Incomplete {
                remaining: self.remaining,
            });
        }
        if !coder_exhausted(&self.coder) {
            return Err(Error::Malformed("entropy payload has data left over"));
        }
        Ok(self.encoded_len)
    }
}
