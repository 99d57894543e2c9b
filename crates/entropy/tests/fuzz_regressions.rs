//! Inputs found by the `entropy_mixed` fuzz target (`fuzz/`), kept as
//! ordinary tests. Each input is a script (which pulls to make) followed by a
//! mixed stream for one fixed layout; these reached the table readers and the
//! block decoders behind them and must end in a typed error, never a panic or
//! a block of the wrong length.

use mocap_entropy::{
    CategoricalModel, CoeffChannel, CtxChannel, Limits, MixedDecoder, MixedLayout, ModelId,
};

/// Data-model alphabets after the external model (alphabet 4).
const ALPHABETS: [u32; 2] = [16, 300];
/// Class counts and strides of the two context channels.
const CTX: [(u8, u8); 2] = [(4, 1), (3, 3)];

fn layout() -> MixedLayout {
    let mut l = MixedLayout::new();
    l.add_external_model(CategoricalModel::from_frequencies(&[5, 3, 1, 1]).unwrap());
    for k in ALPHABETS {
        l.add_data_model(k).unwrap();
    }
    l.add_coeff_channel();
    l.add_coeff_channel();
    for (classes, stride) in CTX {
        l.add_ctx_channel_strided(classes, stride).unwrap();
    }
    l
}

enum Op {
    Symbol(u16),
    Coeffs(u16, usize),
    Ctx(u16, Vec<u8>),
}

/// The target's script format: byte 0 holds the op count (low 6 bits, at
/// most 32), then two bytes per op; the rest is the stream.
fn script(data: &[u8]) -> (Vec<Op>, &[u8]) {
    let (head, mut rest) = data.split_first().unwrap();
    let n = usize::from(head & 0x3f) % 33;
    let mut ops = Vec::new();
    for _ in 0..n {
        let [a, b, tail @ ..] = rest else { break };
        rest = tail;
        let sel = a >> 2;
        ops.push(match a % 4 {
            0 => Op::Symbol(u16::from(sel % 3)),
            1 => Op::Coeffs(
                u16::from(sel & 1),
                usize::from(*b) * (usize::from(sel >> 1) % 4 + 1),
            ),
            k => {
                let ch = usize::from(k - 2);
                let (classes, stride) = CTX[ch];
                let (len, stride) = (usize::from(*b), usize::from(stride));
                let steps = len.div_ceil(stride).max(1);
                let cls = (0..len)
                    .map(|i| {
                        if sel & 1 == 0 {
                            (sel >> 1) % classes
                        } else {
                            ((i / stride) * usize::from(classes) / steps) as u8
                        }
                    })
                    .collect();
                Op::Ctx(ch as u16, cls)
            }
        });
    }
    (ops, rest)
}

fn run(data: &[u8]) -> mocap_entropy::Result<()> {
    let (ops, stream) = script(data);
    let limits = Limits {
        max_symbols: 1 << 20,
        ..Limits::default()
    };
    let layout = layout();
    let mut dec = MixedDecoder::new(stream, &layout, &limits)?;
    let mut block = Vec::new();
    for op in &ops {
        block.clear();
        match op {
            Op::Symbol(m) => {
                dec.next(ModelId(*m))?;
            }
            Op::Coeffs(ch, n) => {
                dec.next_coeffs(CoeffChannel(*ch), *n, &mut block)?;
                assert_eq!(block.len(), *n, "coefficient block length");
            }
            Op::Ctx(ch, classes) => {
                dec.next_coeffs_ctx(CtxChannel(*ch), classes, &mut block)?;
                assert_eq!(block.len(), classes.len(), "context block length");
            }
        }
    }
    dec.finish().map(|_| ())
}

fn hex(s: &str) -> Vec<u8> {
    (0..s.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&s[i..i + 2], 16).unwrap())
        .collect()
}

/// Found reaching a context block whose table set lacks a context's model.
#[test]
fn context_block_without_its_model() {
    let r = run(&hex(
        "09d506b70a580a4b0d4d0dd31050225410471b01041d04e11322bc1ef30b480fd0f4d01a83bd3b8c\
         b47fc0d1989ef5e7244f89be00baac74fffc01dc7591944552d625133838c2e16afa7fae9b0999c0\
         5395ffe42b035525aed5b66d156846d096198f4b9972215c0eb8f0681fa77bc9ae1a9cd29d5efdd5\
         6bfb5ca11601a232471c2c6148e021720800",
    ));
    assert!(r.is_err(), "{r:?}");
}

/// Found reaching a table entry outside its alphabet.
#[test]
fn model_symbol_out_of_range() {
    let r = run(&hex(
        "09a304001c3725950e8b1820125e005c16e20d010423fb570ff319f41092b30cd837dbf8326ad184\
         4875fbaa55d6b3decfa85f1e4ad5957f2ef17752849c295d51f45f51d04ac02245def989085be2f6\
         9ef260b0d9a4ebd10ba94b9f96a85a0c2ddb6adb0ee884098d0b172e8f4a254f92c14e9818d91f5c\
         6098689a76a05aa896850200c07457e7ba80a1b6049278573291cb6924bb81f747842c6170e0c100\
         4a02",
    ));
    assert!(r.is_err(), "{r:?}");
}

/// Found reaching a run/value block whose decoded zero run overshoots it.
#[test]
fn zero_run_longer_than_block() {
    let r = run(&hex(
        "0cc2016f177e10d8230d0bfe1dde2543253a20c31ef100882101043520a10c2fef8350ea4aee75b6\
         9a46ea1c32717785a74c3f469d40ccff8ab4cd5f412a230eb72887f9d825441710d3410ffef8ceee\
         d7954f9593cee05917f5f7a20644978b2d75b0188dd8fd13820b9c0e73eb7b0ab61c613fdaad386f\
         15fa5e11989d06566ebc353bf1f2a04fa17c7552cdf60c68dd0c70544f01d6231a056a294dd2774a\
         22264a6520e9c9564b5b8d4e68b50fda97b492f8e8089bc78d1a118c880bd35f96fb640ca44b95b4\
         133a829949db166d46b082267dbc14f4f17889f7850b3e040d7455b9259447112c614cc0864e9109",
    ));
    assert!(r.is_err(), "{r:?}");
}

/// Found decoding every op of its script and failing only in `finish`, with
/// payload words left over.
#[test]
fn payload_left_over_after_all_ops() {
    let r = run(&hex(
        "095a168401d920bd26221c0103351bae25241a0104456d9bf1ddf6b304192c8c12c2ad8bc87cde90\
         e6eede50edeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeee4e1b\
         012d1fb89b173d81b3c7b82587200f16e0eef630e7eeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeee\
         eeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeeee\
         eeeeeeeeeeeeeeeeeeee8ac1f9d3477e098cb27a9ed58f096ad9a5aac279874eddd7d8935fe21707\
         58ba4c54b85056ec318bb512e035603759c214b3128da9a44c0b4746a8d4986be8834b57be14a82f\
         0eecdec4d82b5007dcb91c91119315552749a277a168b52813175a5a0d288aa2eb0454561188ef8a\
         159a199384092c610c848c4746801f040000",
    ));
    assert!(r.is_err(), "{r:?}");
}

/// Found reaching a binary (flag) table with an impossible probability.
#[test]
fn binary_model_probability_out_of_range() {
    let r = run(&hex(
        "077b27f918411bf20d11030723580601042c70cb39708b4a7da4a039e77aa8f2ff5e6507e0c16a1d\
         eb13027ac0ccba53a1109c056fbfc30b18a5107e9c16a90d383d49718328071f4324119ce8a25ee4\
         11b3c23c3d5d70f32fa84d83741f15d226ca9f9280b9b6f7d531c236a8f4db0c745a111ddc92bec1\
         ed8b48708001e6258a7d5215beab2dc48411a00c18dba2139a2c8aa288b098f1c652505e3ea5500a\
         0200545100feda117b5e20206c463aeb8ca84f9b470a2c613a36348262a012000000",
    ));
    assert!(r.is_err(), "{r:?}");
}
