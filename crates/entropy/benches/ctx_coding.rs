//! Context-channel coding speed on codec-like blocks: 32 frames x 3 channels in a 4-level
//! wavelet subband layout (5 classes, stride 3), mostly zeros with small Laplacian-like
//! values, coded with trained models in the bare framing.

use divan::counter::ItemsCount;
use divan::Bencher;
use mocap_entropy::{CtxChannel, CtxModelSet, CtxTrainer, Limits, MixedDecoder, MixedEncoder};

fn main() {
    divan::main();
}

/// Blocks in all.
const BLOCKS: usize = 1536;
/// Blocks per bare stream (one packet of the codec holds a few to a few dozen).
const PACKET_BLOCKS: [usize; 3] = [1, 4, 24];
const FRAMES: usize = 32;
const STRIDE: u8 = 3;

struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    fn laplace(&mut self, scale: f64) -> i32 {
        let u = ((self.next() >> 11) + 1) as f64 / (1u64 << 53) as f64;
        let m = (-u.ln() * scale).round() as i32;
        if self.next() & 1 == 0 {
            m
        } else {
            -m
        }
    }
}

/// Approximation (2 frames, class 0), then detail levels 4, 3, 2, 1 (classes 1..4) of 2, 4,
/// 8 and 16 frames, frame-major with 3 channels per frame.
fn classes() -> Vec<u8> {
    let frames = [(0u8, 2usize), (1, 2), (2, 4), (3, 8), (4, 16)];
    let per_frame: Vec<u8> = frames
        .iter()
        .flat_map(|&(c, n)| std::iter::repeat(c).take(n))
        .collect();
    assert_eq!(per_frame.len(), FRAMES);
    per_frame
        .iter()
        .flat_map(|&c| std::iter::repeat(c).take(usize::from(STRIDE)))
        .collect()
}

fn block(rng: &mut Rng, classes: &[u8]) -> Vec<i32> {
    classes
        .iter()
        .map(|&c| rng.laplace([1.5, 0.6, 0.4, 0.25, 0.12][usize::from(c)]))
        .collect()
}

struct Fixture {
    classes: Vec<u8>,
    models: CtxModelSet,
    packets: Vec<Vec<Vec<i32>>>,
    encoded: Vec<Vec<u8>>,
}

impl Fixture {
    fn blocks(&self) -> u64 {
        self.packets.iter().map(|p| p.len() as u64).sum()
    }
}

fn encoder(models: &CtxModelSet) -> (MixedEncoder, CtxChannel) {
    let mut enc = MixedEncoder::new();
    let ch = enc.add_external_ctx_channel(models.clone()).unwrap();
    (enc, ch)
}

fn encode_packet(models: &CtxModelSet, classes: &[u8], blocks: &[Vec<i32>]) -> Vec<u8> {
    let (mut enc, ch) = encoder(models);
    for b in blocks {
        enc.push_coeffs_ctx(ch, b, classes).unwrap();
    }
    enc.finish_bare().unwrap()
}

fn fixture(packet_blocks: usize) -> Fixture {
    let classes = classes();
    let mut rng = Rng(7);
    let mut trainer = CtxTrainer::new(5, STRIDE).unwrap();
    for _ in 0..2000 {
        trainer
            .observe(&block(&mut rng, &classes), &classes)
            .unwrap();
    }
    let models = trainer.build().unwrap();
    let blocks: Vec<Vec<i32>> = (0..BLOCKS).map(|_| block(&mut rng, &classes)).collect();
    let packets: Vec<Vec<Vec<i32>>> = blocks.chunks(packet_blocks).map(<[_]>::to_vec).collect();
    let encoded = packets
        .iter()
        .map(|p| encode_packet(&models, &classes, p))
        .collect();
    Fixture {
        classes,
        models,
        packets,
        encoded,
    }
}

/// Decodes every packet, each with its own decoder as the codec's packet decoder does.
#[divan::bench(args = PACKET_BLOCKS)]
fn decode(bencher: Bencher, packet_blocks: usize) {
    let f = fixture(packet_blocks);
    let mut dec_layout = MixedEncoder::new();
    let ch = dec_layout
        .add_external_ctx_channel(f.models.clone())
        .unwrap();
    let layout = dec_layout.layout().clone();
    let limits = Limits::default();
    let mut out = Vec::with_capacity(FRAMES * usize::from(STRIDE));
    bencher
        .counter(ItemsCount::new(f.blocks()))
        .bench_local(|| {
            let mut nonzero = 0usize;
            for (bytes, p) in f.encoded.iter().zip(&f.packets) {
                let mut dec = MixedDecoder::new_bare(bytes, &layout, &limits).unwrap();
                for _ in p {
                    out.clear();
                    dec.next_coeffs_ctx(ch, &f.classes, &mut out).unwrap();
                    nonzero += out.iter().filter(|&&v| v != 0).count();
                }
                dec.finish().unwrap();
            }
            divan::black_box(nonzero)
        });
}

/// Encodes every packet in the bare framing.
#[divan::bench(args = PACKET_BLOCKS)]
fn encode(bencher: Bencher, packet_blocks: usize) {
    let f = fixture(packet_blocks);
    let mut out = Vec::new();
    bencher
        .counter(ItemsCount::new(f.blocks()))
        .bench_local(|| {
            let mut len = 0usize;
            for p in &f.packets {
                let (mut enc, ch) = encoder(&f.models);
                for b in p {
                    enc.push_coeffs_ctx(ch, b, &f.classes).unwrap();
                }
                out.clear();
                enc.finish_bare_into(&mut out).unwrap();
                len += out.len();
            }
            divan::black_box(len)
        });
}

/// Gathers training counts over every block.
#[divan::bench]
fn train(bencher: Bencher) {
    let f = fixture(BLOCKS);
    bencher
        .counter(ItemsCount::new(f.blocks()))
        .bench_local(|| {
            let mut t = CtxTrainer::new(5, STRIDE).unwrap();
            for p in &f.packets {
                for b in p {
                    t.observe(b, &f.classes).unwrap();
                }
            }
            divan::black_box(t.observed_values())
        });
}
