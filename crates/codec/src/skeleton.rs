//! The compact skeleton form a container embeds instead of deflated text.
//!
//! Layout (little-endian; `varint` = unsigned LEB128, `zz` = zigzag):
//!
//! ```text
//! compact: mode u8 (0 stored, 1 head deflated, 2 all deflated), then
//!   mode 0: head | lows (the rest)
//!   mode 1: head length varint | deflated head (length-prefixed) | lows (the rest)
//!   mode 2: length varint | deflated (head | lows), read as mode 0
//! head:    structure length varint | structure | tags length varint | tags
//!          | highs length varint | highs
//! ```
//!
//! Every number goes to three streams, since the text it came from is
//! decimal: the shortest decimal form `m * 10^e` of the `f64` gives a tag
//! `1 + zz(e)` (tag 0: the raw bits, 8 bytes in `lows`, for what has no such
//! form), `zz(m) >> 16` as a varint in `highs` and the low 16 bits of
//! `zz(m)` in `lows`. In the BVH form with zero tags (kind 4, what encoders
//! write) tag 1 is `+0`, tag 2 is `-0`, both with nothing in `highs` and
//! `lows`, and a decimal's tag is `3 + zz(e)`: about half the numbers of a
//! BVH hierarchy are zeros, and a `-0` (which has no decimal form) took 8
//! bytes. (The ASF form keeps plain tags: its template already leaves out
//! the zeros CMU skeletons share, and zero tags saved nothing there.) Tags and highs repeat a lot and deflate well;
//! lows are near random and are kept apart so they do not dilute the rest.
//! Decoding prints `m e e` and parses it, which gives back the same bits.
//!
//! A bone direction is a unit vector written to 6 significant digits, so one
//! component usually follows from the other two: `direction` is a code u8
//! in the structure (0: three numbers follow; `1 + 2k + s`: component `k`
//! is `sqrt(1 - a^2 - b^2)` rounded to 6 significant digits, negated when
//! `s` is 1, and only the other two numbers `a`, `b` follow). The encoder
//! uses a code only when it gives back the same bits.
//!
//! The structure stream of an ASF skeleton (container skeleton kind 2):
//!
//! ```text
//! reference fingerprint u64 (0: none; else the built-in template it matches)
//! header mask varint: bit i set = header field i differs from the reference,
//!   fields: version, name, mass, length, angle, documentation,
//!           root channels, root axis order, root position, root orientation
//!   [the set fields, in that order: optional string (varint 0 = none, else
//!    length + 1 and bytes), optional number (u8 0/1, number), angle u8,
//!    lines (count varint, strings), channels, order, 3 numbers, 3 numbers]
//! bone count varint (joints after the root)
//! field mask varint: bit f set = some bone differs from the reference bone
//!   at the same index in field f (bones past the reference's differ in all),
//!   fields: name, parent, id, direction, length, axis angles, axis order,
//!           dof, limits, bodymass, cofmass
//! for every set field: bitmap over the bones, ceil(bones / 8) bytes
//! for every bone, for every field set in its bitmap, in field order:
//!   name string | parent: joint index - 1 - parent, varint | id optional string
//!   | direction | number | axis: mask u8 (bit k: angle k differs from the
//!   reference bone's, zero without one), those numbers | order u8 | channels
//!   | limits: count varint, (min, max) numbers | optional number | optional number
//! channels: count varint, one u8 each (0-2 rotation X-Z, 3-5 translation X-Z)
//! order: u8 0-5, the axis permutations XYZ XZY YXZ YZX ZXY ZYX
//! ```
//!
//! The structure stream of a BVH skeleton (kind 3): joint count varint, then
//! per joint its name, the parent (as above, not for the root), 3 offset
//! numbers, channels, tip flag u8 and 3 tip numbers when set. Kind 4 (with
//! zero tags) puts a name code varint before each name: 0 = the name
//! follows; `k` = the name is joint `i - k`'s mirrored (`Left`/`Right`,
//! `L`/`R`, `.l`/`.r`, ... swapped, see `mirrored`), and no name follows.
//!
//! The built-in template is the CMU (VICON) layout: bone names, hierarchy,
//! DOFs, limits, axis orders and the axis angles and bone directions that
//! all subjects share; a CMU skeleton then sends its per-subject directions,
//! lengths and the few axis angles that differ. It is referenced by the
//! fingerprint of its canonical text, the way the primitive database is.
//!
//! Decoding rebuilds the skeleton, writes it back as canonical text (which
//! checks it re-parses identically) and fingerprints that text, so the
//! skeleton fingerprint is the one the text form would give. Encoding
//! decodes its own output and returns nothing unless it matches exactly;
//! the container then keeps the deflated text.

use std::sync::OnceLock;

use mocap_io::rotation::AXIS_ORDERS;
use mocap_io::{AngleUnit, AsfBone, AsfInfo, Axis, Channel, Convention, Joint, Skeleton, Units};

use crate::bytes::{ByteReader, ByteWriter};
use crate::container::{fnv1a, skeleton_text};
use crate::error::{Error, Result};
use crate::Limits;

/// Container skeleton kind of the compact ASF form.
pub const KIND_ASF: u8 = 2;
/// Container skeleton kind of the compact BVH form.
pub const KIND_BVH: u8 = 3;
/// The compact BVH form with zero tags and mirrored names (what encoders
/// write).
pub const KIND_BVH_ZEROS: u8 = 4;

/// Most DOFs (and limits) a bone may list in the compact form.
const MAX_DOFS: u64 = 6;
/// Largest decimal exponent of a number in the compact form (`f64` spans
/// about `1e-324..1e308`).
const MAX_EXPONENT: i64 = 400;
/// Largest decimal mantissa magnitude (17 significant digits).
const MAX_MANTISSA: u64 = 100_000_000_000_000_000;

fn zigzag(v: i64) -> u64 {
    ((v << 1) ^ (v >> 63)) as u64
}

fn unzigzag(u: u64) -> i64 {
    (u >> 1) as i64 ^ -((u & 1) as i64)
}

/// The shortest decimal form `(m, e)` with `x == m * 10^e`, when it is
/// exact on the way back.
fn decimal(x: f64) -> Option<(i64, i64)> {
    if !x.is_finite() || (x == 0.0 && x.is_sign_negative()) {
        return None;
    }
    let s = format!("{x:e}");
    let (mant, exp) = s.split_once('e')?;
    let exp: i64 = exp.parse().ok()?;
    let (int, frac) = mant.split_once('.').unwrap_or((mant, ""));
    let m: i64 = format!("{int}{frac}").parse().ok()?;
    let e = exp - frac.len() as i64;
    (m.unsigned_abs() < MAX_MANTISSA
        && e.abs() <= MAX_EXPONENT
        && undecimal(m, e).map(f64::to_bits) == Some(x.to_bits()))
    .then_some((m, e))
}

fn undecimal(m: i64, e: i64) -> Option<f64> {
    format!("{m}e{e}").parse().ok()
}

/// The components of `d` other than `k`, in order.
fn others(d: [f64; 3], k: usize) -> [f64; 2] {
    match k {
        0 => [d[1], d[2]],
        1 => [d[0], d[2]],
        _ => [d[0], d[1]],
    }
}

/// The magnitude of the third component of a unit vector with components
/// `a` and `b`, rounded to 6 significant digits as ASF writers print it.
fn unit_component(a: f64, b: f64) -> f64 {
    let z = (1.0 - a * a - b * b).max(0.0).sqrt();
    format!("{z:.5e}").parse().unwrap_or(z)
}

/// The writer side of the three number streams and the structure stream.
#[derive(Default)]
struct Out {
    s: ByteWriter,
    tags: ByteWriter,
    highs: ByteWriter,
    lows: Vec<u8>,
    /// Zeros as tags alone (kind 4).
    zeros: bool,
}

impl Out {
    fn with_zero_tags() -> Self {
        Out {
            zeros: true,
            ..Out::default()
        }
    }
    fn num(&mut self, x: f64) {
        if self.zeros && x == 0.0 {
            self.tags.varint(if x.is_sign_negative() { 2 } else { 1 });
            return;
        }
        let first = if self.zeros { 3 } else { 1 };
        match decimal(x) {
            Some((m, e)) => {
                let u = zigzag(m);
                self.tags.varint(first + zigzag(e));
                self.highs.varint(u >> 16);
                self.lows.extend_from_slice(&(u as u16).to_le_bytes());
            }
            None => {
                self.tags.varint(0);
                self.lows.extend_from_slice(&x.to_bits().to_le_bytes());
            }
        }
    }
    fn nums(&mut self, v: &[f64]) {
        for x in v {
            self.num(*x);
        }
    }
    /// A unit direction: one component is left out when it follows, to the
    /// 6 significant digits ASF writers print, from the other two.
    fn direction(&mut self, d: [f64; 3]) {
        for k in 0..3 {
            let [a, b] = others(d, k);
            if d[k] != 0.0 && unit_component(a, b).to_bits() == d[k].abs().to_bits() {
                self.s.u8(1 + 2 * k as u8 + u8::from(d[k] < 0.0));
                self.nums(&[a, b]);
                return;
            }
        }
        self.s.u8(0);
        self.nums(&d);
    }
    fn opt_num(&mut self, x: Option<f64>) {
        self.s.u8(u8::from(x.is_some()));
        if let Some(x) = x {
            self.num(x);
        }
    }
    fn string(&mut self, s: &str) {
        self.s.bytes(s.as_bytes());
    }
    fn opt_string(&mut self, s: Option<&str>) {
        match s {
            None => self.s.varint(0),
            Some(s) => {
                self.s.varint(s.len() as u64 + 1);
                self.s.buf.extend_from_slice(s.as_bytes());
            }
        }
    }
    fn channels(&mut self, c: &[Channel]) {
        self.s.varint(c.len() as u64);
        for ch in c {
            self.s.u8(match ch {
                Channel::Rotation(a) => a.index() as u8,
                Channel::Translation(a) => 3 + a.index() as u8,
            });
        }
    }
    fn order(&mut self, o: &[Axis; 3]) {
        self.s
            .u8(AXIS_ORDERS.iter().position(|x| x == o).unwrap_or(0) as u8);
    }
    fn finish(self) -> Vec<u8> {
        let mut head = ByteWriter::default();
        head.bytes(&self.s.buf);
        head.bytes(&self.tags.buf);
        head.bytes(&self.highs.buf);
        // The lows are near random: deflating them would only cost its
        // literal table.
        let z = miniz_oxide::deflate::compress_to_vec(&head.buf, 10);
        let mut split = ByteWriter::default();
        split.u8(1);
        split.varint(head.buf.len() as u64);
        split.bytes(&z);
        split.buf.extend_from_slice(&self.lows);
        let mut stored = ByteWriter::default();
        stored.u8(0);
        stored.buf.extend_from_slice(&head.buf);
        stored.buf.extend_from_slice(&self.lows);
        // Lows that repeat (BVH offsets often do) may deflate after all.
        let z = miniz_oxide::deflate::compress_to_vec(&stored.buf[1..], 10);
        let mut whole = ByteWriter::default();
        whole.u8(2);
        whole.varint(stored.buf.len() as u64 - 1);
        whole.buf.extend_from_slice(&z);
        [split.buf, whole.buf]
            .into_iter()
            .fold(
                stored.buf,
                |best, c| if c.len() < best.len() { c } else { best },
            )
    }
}

/// The reader side.
struct In<'a> {
    s: ByteReader<'a>,
    tags: ByteReader<'a>,
    highs: ByteReader<'a>,
    lows: ByteReader<'a>,
    max_string: u64,
    /// Zeros as tags alone (kind 4).
    zeros: bool,
}

impl<'a> In<'a> {
    /// The streams of `head`, with `lows` apart.
    fn new(head: &'a [u8], lows: &'a [u8], max_string: u64) -> Result<Self> {
        let mut r = ByteReader::new(head);
        let s = r.bytes("skeleton structure", max_string)?;
        let tags = r.bytes("skeleton number tags", max_string)?;
        let highs = r.bytes("skeleton number highs", max_string)?;
        if r.remaining() != 0 {
            return Err(Error::malformed("bytes after the compact skeleton streams"));
        }
        Ok(In {
            s: ByteReader::new(s),
            tags: ByteReader::new(tags),
            highs: ByteReader::new(highs),
            lows: ByteReader::new(lows),
            max_string,
            zeros: false,
        })
    }
    fn num(&mut self) -> Result<f64> {
        let tag = self.tags.varint("skeleton number tag")?;
        if tag == 0 {
            return Ok(f64::from_bits(self.lows.u64("skeleton number bits")?));
        }
        let first = if self.zeros {
            match tag {
                1 => return Ok(0.0),
                2 => return Ok(-0.0),
                _ => 3,
            }
        } else {
            1
        };
        let e = unzigzag(tag - first);
        let high = self
            .highs
            .bounded("skeleton number mantissa", u64::MAX >> 16)?;
        let low = self.lows.take(2, "skeleton number mantissa")?;
        let u = high << 16 | u64::from(u16::from_le_bytes([low[0], low[1]]));
        let m = unzigzag(u);
        if e.abs() > MAX_EXPONENT || m.unsigned_abs() >= MAX_MANTISSA {
            return Err(Error::malformed_at(
                "skeleton number out of range",
                format!("mantissa {m}, exponent {e}"),
            ));
        }
        undecimal(m, e).ok_or_else(|| Error::malformed("skeleton number does not parse"))
    }
    fn nums<const N: usize>(&mut self) -> Result<[f64; N]> {
        let mut v = [0.0; N];
        for x in &mut v {
            *x = self.num()?;
        }
        Ok(v)
    }
    fn direction(&mut self) -> Result<[f64; 3]> {
        let c = self.s.u8("skeleton direction code")?;
        if c > 6 {
            return Err(Error::malformed_at(
                "unknown skeleton direction code",
                format!("code {c}"),
            ));
        }
        if c == 0 {
            return self.nums();
        }
        let k = usize::from((c - 1) / 2);
        let [a, b] = self.nums()?;
        let z = unit_component(a, b);
        let z = if (c - 1) % 2 == 1 { -z } else { z };
        let mut d = [0.0; 3];
        let mut rest = [a, b].into_iter();
        for (i, x) in d.iter_mut().enumerate() {
            *x = if i == k {
                z
            } else {
                rest.next().unwrap_or(0.0)
            };
        }
        Ok(d)
    }
    fn flag(&mut self, what: &'static str) -> Result<bool> {
        match self.s.u8(what)? {
            0 => Ok(false),
            1 => Ok(true),
            v => Err(Error::malformed_at(
                "skeleton flag not 0 or 1",
                format!("{what} {v}"),
            )),
        }
    }
    fn opt_num(&mut self) -> Result<Option<f64>> {
        Ok(if self.flag("skeleton number flag")? {
            Some(self.num()?)
        } else {
            None
        })
    }
    fn utf8(b: &[u8]) -> Result<String> {
        std::str::from_utf8(b)
            .map(str::to_string)
            .map_err(|_| Error::malformed("skeleton string is not UTF-8"))
    }
    fn string(&mut self) -> Result<String> {
        Self::utf8(self.s.bytes("skeleton string", self.max_string)?)
    }
    fn opt_string(&mut self) -> Result<Option<String>> {
        let n = self.s.bounded("skeleton string", self.max_string)?;
        if n == 0 {
            return Ok(None);
        }
        let n = usize::try_from(n - 1).map_err(|_| Error::malformed("skeleton string length"))?;
        Ok(Some(Self::utf8(self.s.take(n, "skeleton string")?)?))
    }
    fn channels(&mut self) -> Result<Vec<Channel>> {
        let n = self.s.bounded("skeleton channel count", MAX_DOFS)?;
        (0..n)
            .map(|_| {
                Ok(match self.s.u8("skeleton channel")? {
                    c @ 0..=2 => Channel::Rotation(AXIS_ORDERS[0][c as usize]),
                    c @ 3..=5 => Channel::Translation(AXIS_ORDERS[0][c as usize - 3]),
                    c => {
                        return Err(Error::malformed_at(
                            "unknown skeleton channel",
                            format!("channel {c}"),
                        ))
                    }
                })
            })
            .collect()
    }
    fn order(&mut self) -> Result<[Axis; 3]> {
        let o = self.s.u8("skeleton axis order")?;
        AXIS_ORDERS
            .get(o as usize)
            .copied()
            .ok_or_else(|| Error::malformed_at("unknown skeleton axis order", format!("order {o}")))
    }
    /// Parent of joint `j`.
    fn parent(&mut self, j: usize) -> Result<usize> {
        let d = self
            .s
            .bounded("skeleton parent", j.saturating_sub(1) as u64)?;
        Ok(j - 1 - d as usize)
    }
    fn done(&self) -> Result<()> {
        let left = self.s.remaining() + self.tags.remaining() + self.highs.remaining();
        if left != 0 || self.lows.remaining() != 0 {
            return Err(Error::malformed_at(
                "bytes after the compact skeleton",
                format!("{} bytes left", left + self.lows.remaining()),
            ));
        }
        Ok(())
    }
}

/// The CMU (VICON BodyBuilder) layout: per bone its name, parent, DOFs,
/// limits, axis angles and, where all subjects share it, direction.
const CMU_BONES: [(&str, &str, &str, &str, &str, &str); 30] = [
    ("lhipjoint", "root", "", "", "0 0 0", ""),
    (
        "lfemur",
        "lhipjoint",
        "rx ry rz",
        "-160 20 -70 70 -60 70",
        "0 0 20",
        "0.34202 -0.939693 0",
    ),
    (
        "ltibia",
        "lfemur",
        "rx",
        "-10 170",
        "0 0 20",
        "0.34202 -0.939693 0",
    ),
    (
        "lfoot",
        "ltibia",
        "rx rz",
        "-45 90 -70 20",
        "-90 7.62852e-16 20",
        "",
    ),
    ("ltoes", "lfoot", "rx", "-90 20", "-90 7.62852e-16 20", ""),
    ("rhipjoint", "root", "", "", "0 0 0", ""),
    (
        "rfemur",
        "rhipjoint",
        "rx ry rz",
        "-160 20 -70 70 -70 60",
        "0 0 -20",
        "-0.34202 -0.939693 0",
    ),
    (
        "rtibia",
        "rfemur",
        "rx",
        "-10 170",
        "0 0 -20",
        "-0.34202 -0.939693 0",
    ),
    (
        "rfoot",
        "rtibia",
        "rx rz",
        "-45 90 -20 70",
        "-90 -7.62852e-16 -20",
        "",
    ),
    ("rtoes", "rfoot", "rx", "-90 20", "-90 -7.62852e-16 -20", ""),
    (
        "lowerback",
        "root",
        "rx ry rz",
        "-20 45 -30 30 -30 30",
        "0 0 0",
        "",
    ),
    (
        "upperback",
        "lowerback",
        "rx ry rz",
        "-20 45 -30 30 -30 30",
        "0 0 0",
        "",
    ),
    (
        "thorax",
        "upperback",
        "rx ry rz",
        "-20 45 -30 30 -30 30",
        "0 0 0",
        "",
    ),
    (
        "lowerneck",
        "thorax",
        "rx ry rz",
        "-20 45 -30 30 -30 30",
        "0 0 0",
        "",
    ),
    (
        "upperneck",
        "lowerneck",
        "rx ry rz",
        "-20 45 -30 30 -30 30",
        "0 0 0",
        "",
    ),
    (
        "head",
        "upperneck",
        "rx ry rz",
        "-20 45 -30 30 -30 30",
        "0 0 0",
        "",
    ),
    ("lclavicle", "thorax", "ry rz", "-20 10 0 20", "0 0 0", ""),
    (
        "lhumerus",
        "lclavicle",
        "rx ry rz",
        "-60 90 -90 90 -90 90",
        "180 -30 -90",
        "",
    ),
    ("lradius", "lhumerus", "rx", "-10 170", "180 -30 -90", ""),
    ("lwrist", "lradius", "ry", "-180 0", "0 90 90", ""),
    ("lhand", "lwrist", "rx rz", "-90 90 -45 45", "0 90 90", ""),
    ("lfingers", "lhand", "rx", "0 90", "0 90 90", ""),
    (
        "lthumb",
        "lwrist",
        "rx rz",
        "-45 45 -45 45",
        "-90 45 2.85299e-15",
        "",
    ),
    ("rclavicle", "thorax", "ry rz", "-10 20 -20 0", "0 0 0", ""),
    (
        "rhumerus",
        "rclavicle",
        "rx ry rz",
        "-90 60 -90 90 -90 90",
        "180 30 90",
        "",
    ),
    ("rradius", "rhumerus", "rx", "-10 170", "180 30 90", ""),
    ("rwrist", "rradius", "ry", "-180 0", "0 -90 -90", ""),
    ("rhand", "rwrist", "rx rz", "-90 90 -45 45", "0 -90 -90", ""),
    ("rfingers", "rhand", "rx", "0 90", "0 -90 -90", ""),
    (
        "rthumb",
        "rwrist",
        "rx rz",
        "-45 45 -45 45",
        "-90 -45 -2.85299e-15",
        "",
    ),
];

/// The ASF text of the built-in CMU template.
pub fn cmu_template_text() -> String {
    let mut t = String::from(
        ":version 1.10\n:name VICON\n:units\n  mass 1.0\n  length 0.45\n  angle deg\n\
         :documentation\n   .ast/.asf automatically generated from VICON data using\n   \
         VICON BodyBuilder and BodyLanguage model FoxedUp or BRILLIANT.MOD\n\
         :root\n   order TX TY TZ RX RY RZ\n   axis XYZ\n   position 0 0 0\n   \
         orientation 0 0 0\n:bonedata\n",
    );
    for (i, (name, _, dof, limits, axis, dir)) in CMU_BONES.iter().enumerate() {
        let dir = if dir.is_empty() { "0 1 0" } else { dir };
        t.push_str(&format!(
            "  begin\n     id {}\n     name {name}\n     direction {dir}\n     length 1\n     \
             axis {axis} XYZ\n",
            i + 1
        ));
        if !dof.is_empty() {
            t.push_str(&format!("     dof {dof}\n"));
            let l: Vec<&str> = limits.split(' ').collect();
            for (k, p) in l.chunks(2).enumerate() {
                let lead = if k == 0 { "     limits" } else { "           " };
                t.push_str(&format!("{lead} ({} {})\n", p[0], p.get(1).unwrap_or(&"0")));
            }
        }
        t.push_str("  end\n");
    }
    t.push_str(":hierarchy\n  begin\n");
    for parent in std::iter::once("root").chain(CMU_BONES.iter().map(|b| b.0)) {
        let kids: Vec<&str> = CMU_BONES
            .iter()
            .filter(|b| b.1 == parent)
            .map(|b| b.0)
            .collect();
        if !kids.is_empty() {
            t.push_str(&format!("    {parent} {}\n", kids.join(" ")));
        }
    }
    t.push_str("  end\n");
    t
}

/// The built-in CMU template and the fingerprint that references it.
pub fn cmu_template() -> Option<&'static (Skeleton, u64)> {
    static T: OnceLock<Option<(Skeleton, u64)>> = OnceLock::new();
    T.get_or_init(|| {
        let s =
            mocap_io::asf::parse_str(&cmu_template_text(), &mocap_io::Limits::default()).ok()?;
        let text = mocap_io::asf::write(&s).ok()?;
        Some((s, fnv1a(text.as_bytes())))
    })
    .as_ref()
}

/// The compact form of `skel` with its container skeleton kind, or `None`
/// when the compact form would not give back exactly `skel` (the container
/// then embeds the text).
pub fn encode(skel: &Skeleton) -> Option<(u8, Vec<u8>)> {
    let (kind, bytes) = match skel.convention {
        Convention::Acclaim => {
            // A skeleton far from the template may come out smaller alone.
            let alone = encode_asf(skel, None)?;
            let on = cmu_template().and_then(|t| encode_asf(skel, Some(t)));
            (
                KIND_ASF,
                on.filter(|b| b.len() <= alone.len()).unwrap_or(alone),
            )
        }
        Convention::Bvh => (KIND_BVH_ZEROS, encode_bvh(skel)),
    };
    let limits = Limits::default();
    let (back, fp) = decode(kind, &bytes, &limits).ok()?;
    let (_, text) = skeleton_text(skel).ok()?;
    (back == *skel && fp == fnv1a(text.as_bytes())).then_some((kind, bytes))
}

/// Inflates `z`, which must give exactly `n` bytes.
fn inflate(z: &[u8], n: usize) -> Result<Vec<u8>> {
    let v = miniz_oxide::inflate::decompress_to_vec_with_limit(z, n).map_err(|e| {
        Error::malformed_at(
            "compact skeleton does not inflate",
            format!("skeleton does not inflate: {e:?}"),
        )
    })?;
    if v.len() != n {
        return Err(Error::malformed("compact skeleton length mismatch"));
    }
    Ok(v)
}

/// Decodes a compact skeleton of container kind `kind`; returns it with the
/// fingerprint of its canonical text.
pub fn decode(kind: u8, bytes: &[u8], limits: &Limits) -> Result<(Skeleton, u64)> {
    let (&mode, rest) = bytes
        .split_first()
        .ok_or_else(|| Error::Truncated("compact skeleton: mode".into()))?;
    let whole;
    let (mode, rest) = if mode == 2 {
        let mut r = ByteReader::new(rest);
        let n = r.bounded("compact skeleton length", limits.max_skeleton_bytes)? as usize;
        whole = inflate(r.take(r.remaining(), "compact skeleton")?, n)?;
        (0, &whole[..])
    } else {
        (mode, rest)
    };
    let mut r = ByteReader::new(rest);
    let inflated;
    let (head, lows) = match mode {
        0 => {
            // The head is three length-prefixed streams; the lows follow.
            let start = r.pos();
            for what in [
                "skeleton structure",
                "skeleton number tags",
                "skeleton number highs",
            ] {
                r.bytes(what, limits.max_skeleton_bytes)?;
            }
            let end = r.pos();
            (&rest[start..end], &rest[end..])
        }
        1 => {
            let n = r.bounded("compact skeleton length", limits.max_skeleton_bytes)? as usize;
            let z = r.bytes("compact skeleton", limits.max_skeleton_bytes)?;
            inflated = inflate(z, n)?;
            (
                &inflated[..],
                r.take(r.remaining(), "skeleton number lows")?,
            )
        }
        m => {
            return Err(Error::malformed_at(
                "unknown compact skeleton mode",
                format!("mode {m}"),
            ))
        }
    };
    let mut r = In::new(head, lows, limits.max_skeleton_bytes)?;
    r.zeros = kind == KIND_BVH_ZEROS;
    let bvh = kind == KIND_BVH || kind == KIND_BVH_ZEROS;
    let mut skel = match kind {
        KIND_ASF => decode_asf(&mut r, limits)?,
        KIND_BVH | KIND_BVH_ZEROS => decode_bvh(&mut r, limits, kind == KIND_BVH_ZEROS)?,
        k => {
            return Err(Error::malformed_at(
                "unknown skeleton kind",
                format!("skeleton kind {k}"),
            ))
        }
    };
    r.done()?;
    if !bvh {
        mocap_io::asf::rebuild_geometry(&mut skel);
    }
    let invalid =
        |e: Error| Error::malformed_at("compact skeleton is not a valid skeleton", e.to_string());
    skel.validate().map_err(|e| invalid(e.into()))?;
    let (_, text) = skeleton_text(&skel).map_err(invalid)?;
    if bvh {
        // The BVH writer does not re-read its text; the decoded skeleton must
        // be the one its text parses to, as with the text form.
        let io_limits = limits.skeleton_io();
        let back = mocap_io::bvh::parse_str(&text, &io_limits)
            .map_err(|e| invalid(e.into()))?
            .skeleton;
        if back != skel {
            return Err(Error::malformed(
                "compact skeleton does not re-read identically",
            ));
        }
    }
    Ok((skel, fnv1a(text.as_bytes())))
}

const H_VERSION: u64 = 1;
const H_NAME: u64 = 1 << 1;
const H_MASS: u64 = 1 << 2;
const H_LENGTH: u64 = 1 << 3;
const H_ANGLE: u64 = 1 << 4;
const H_DOC: u64 = 1 << 5;
const H_ROOT_CHANNELS: u64 = 1 << 6;
const H_ROOT_ORDER: u64 = 1 << 7;
const H_ROOT_POSITION: u64 = 1 << 8;
const H_ROOT_ORIENTATION: u64 = 1 << 9;

const B_NAME: usize = 0;
const B_PARENT: usize = 1;
const B_ID: usize = 2;
const B_DIRECTION: usize = 3;
const B_LENGTH: usize = 4;
const B_AXIS: usize = 5;
const B_ORDER: usize = 6;
const B_DOF: usize = 7;
const B_LIMITS: usize = 8;
const B_BODYMASS: usize = 9;
const B_COFMASS: usize = 10;
const B_FIELDS: usize = 11;

/// Whether field `f` of bone joint `j` equals the reference's.
fn bone_same(f: usize, j: &Joint, b: &AsfBone, r: &Joint, rb: &AsfBone) -> bool {
    let bits = |v: &[f64], w: &[f64]| {
        v.len() == w.len() && v.iter().zip(w).all(|(x, y)| x.to_bits() == y.to_bits())
    };
    match f {
        B_NAME => j.name == r.name,
        B_PARENT => j.parent == r.parent,
        B_ID => b.id == rb.id,
        B_DIRECTION => bits(&b.direction.to_array(), &rb.direction.to_array()),
        B_LENGTH => bits(&[b.length], &[rb.length]),
        B_AXIS => bits(&b.axis_angles, &rb.axis_angles),
        B_ORDER => b.axis_order == rb.axis_order,
        B_DOF => j.channels == r.channels,
        B_LIMITS => {
            let flat = |l: &[(f64, f64)]| l.iter().flat_map(|p| [p.0, p.1]).collect::<Vec<_>>();
            bits(&flat(&b.limits), &flat(&rb.limits))
        }
        B_BODYMASS => b.bodymass.map(f64::to_bits) == rb.bodymass.map(f64::to_bits),
        B_COFMASS => b.cofmass.map(f64::to_bits) == rb.cofmass.map(f64::to_bits),
        _ => true,
    }
}

fn encode_asf(skel: &Skeleton, reference: Option<&(Skeleton, u64)>) -> Option<Vec<u8>> {
    let info = skel.asf.as_ref()?;
    let mut o = Out::default();
    o.s.u64(reference.map_or(0, |r| r.1));
    let rs = reference.map(|r| &r.0);
    let ri = rs.and_then(|r| r.asf.as_ref());
    let root = skel.joints.first()?;
    let f64s = |v: &[f64], w: &[f64]| v.iter().zip(w).all(|(x, y)| x.to_bits() == y.to_bits());
    let opt = |a: Option<f64>, b: Option<f64>| a.map(f64::to_bits) == b.map(f64::to_bits);
    let same = [
        ri.is_some_and(|r| r.version == info.version),
        rs.is_some_and(|r| r.name == skel.name),
        rs.is_some_and(|r| opt(r.units.mass, skel.units.mass)),
        rs.is_some_and(|r| opt(r.units.length, skel.units.length)),
        rs.is_some_and(|r| r.units.angle == skel.units.angle),
        ri.is_some_and(|r| r.documentation == info.documentation),
        rs.is_some_and(|r| r.joints[0].channels == root.channels),
        ri.is_some_and(|r| r.root_axis_order == info.root_axis_order),
        ri.is_some_and(|r| f64s(&r.root_position.to_array(), &info.root_position.to_array())),
        ri.is_some_and(|r| f64s(&r.root_orientation, &info.root_orientation)),
    ];
    let mask = same
        .iter()
        .enumerate()
        .filter(|(_, s)| !**s)
        .fold(0u64, |m, (i, _)| m | 1 << i);
    o.s.varint(mask);
    if mask & H_VERSION != 0 {
        o.opt_string(info.version.as_deref());
    }
    if mask & H_NAME != 0 {
        o.opt_string(skel.name.as_deref());
    }
    if mask & H_MASS != 0 {
        o.opt_num(skel.units.mass);
    }
    if mask & H_LENGTH != 0 {
        o.opt_num(skel.units.length);
    }
    if mask & H_ANGLE != 0 {
        o.s.u8(u8::from(skel.units.angle == AngleUnit::Radians));
    }
    if mask & H_DOC != 0 {
        o.s.varint(info.documentation.len() as u64);
        for d in &info.documentation {
            o.string(d);
        }
    }
    if mask & H_ROOT_CHANNELS != 0 {
        o.channels(&root.channels);
    }
    if mask & H_ROOT_ORDER != 0 {
        match &info.root_axis_order {
            None => o.s.u8(0),
            Some(a) => {
                o.s.u8(1);
                o.order(a);
            }
        }
    }
    if mask & H_ROOT_POSITION != 0 {
        o.nums(&info.root_position.to_array());
    }
    if mask & H_ROOT_ORIENTATION != 0 {
        o.nums(&info.root_orientation);
    }
    let bones = &skel.joints[1..];
    o.s.varint(bones.len() as u64);
    // differs[f][i]: field f of bone i is sent.
    let mut differs = vec![vec![false; bones.len()]; B_FIELDS];
    for (i, j) in bones.iter().enumerate() {
        let b = j.asf.as_ref()?;
        let r = rs.and_then(|r| r.joints.get(i + 1));
        for (f, d) in differs.iter_mut().enumerate() {
            d[i] = !r.is_some_and(|r| r.asf.as_ref().is_some_and(|rb| bone_same(f, j, b, r, rb)));
        }
    }
    let fmask = differs
        .iter()
        .enumerate()
        .filter(|(_, d)| d.iter().any(|x| *x))
        .fold(0u64, |m, (f, _)| m | 1 << f);
    o.s.varint(fmask);
    for d in differs.iter().filter(|d| d.iter().any(|x| *x)) {
        let mut bits = vec![0u8; bones.len().div_ceil(8)];
        for (i, x) in d.iter().enumerate() {
            if *x {
                bits[i / 8] |= 1 << (i % 8);
            }
        }
        o.s.buf.extend_from_slice(&bits);
    }
    for (i, j) in bones.iter().enumerate() {
        let b = j.asf.as_ref()?;
        let ji = i + 1;
        let ref_axis = rs
            .and_then(|r| r.joints.get(ji))
            .and_then(|r| r.asf.as_ref())
            .map_or([0.0; 3], |rb| rb.axis_angles);
        for (f, d) in differs.iter().enumerate() {
            if !d[i] {
                continue;
            }
            match f {
                B_NAME => o.string(&j.name),
                B_PARENT => o.s.varint((ji - 1 - j.parent?) as u64),
                B_ID => o.opt_string(b.id.as_deref()),
                B_DIRECTION => o.direction(b.direction.to_array()),
                B_LENGTH => o.num(b.length),
                B_AXIS => {
                    // Often only a near-zero angle differs from the template.
                    let m = (0..3)
                        .filter(|&k| b.axis_angles[k].to_bits() != ref_axis[k].to_bits())
                        .fold(0u8, |m, k| m | 1 << k);
                    o.s.u8(m);
                    for k in (0..3).filter(|k| m >> k & 1 == 1) {
                        o.num(b.axis_angles[k]);
                    }
                }
                B_ORDER => o.order(&b.axis_order),
                B_DOF => o.channels(&j.channels),
                B_LIMITS => {
                    o.s.varint(b.limits.len() as u64);
                    for (lo, hi) in &b.limits {
                        o.nums(&[*lo, *hi]);
                    }
                }
                B_BODYMASS => o.opt_num(b.bodymass),
                B_COFMASS => o.opt_num(b.cofmass),
                _ => {}
            }
        }
    }
    Some(o.finish())
}

fn decode_asf(r: &mut In<'_>, limits: &Limits) -> Result<Skeleton> {
    let fp = r.s.u64("skeleton reference")?;
    let reference = if fp == 0 {
        None
    } else {
        match cmu_template() {
            Some((t, tfp)) if *tfp == fp => Some(t),
            _ => {
                return Err(Error::Unsupported(format!(
                    "skeleton template {fp:#018x} is not built in"
                )))
            }
        }
    };
    let mask = r.s.varint("skeleton header mask")?;
    if mask >> 10 != 0 || (reference.is_none() && mask != (1 << 10) - 1) {
        return Err(Error::malformed_at(
            "skeleton header mask",
            format!("mask {mask:#x}"),
        ));
    }
    let default_info = AsfInfo::default();
    let default_skel = Skeleton {
        name: None,
        convention: Convention::Acclaim,
        units: Units::default(),
        joints: vec![Joint::new("root", None, glam::DVec3::ZERO)],
        asf: None,
    };
    let rs = reference.unwrap_or(&default_skel);
    let ri = rs.asf.as_ref().unwrap_or(&default_info);
    let mut info = ri.clone();
    let mut skel = Skeleton {
        name: rs.name.clone(),
        convention: Convention::Acclaim,
        units: rs.units.clone(),
        joints: Vec::new(),
        asf: None,
    };
    let mut root = Joint::new("root", None, glam::DVec3::ZERO);
    root.channels = rs
        .joints
        .first()
        .map(|j| j.channels.clone())
        .unwrap_or_default();
    if mask & H_VERSION != 0 {
        info.version = r.opt_string()?;
    }
    if mask & H_NAME != 0 {
        skel.name = r.opt_string()?;
    }
    if mask & H_MASS != 0 {
        skel.units.mass = r.opt_num()?;
    }
    if mask & H_LENGTH != 0 {
        skel.units.length = r.opt_num()?;
    }
    if mask & H_ANGLE != 0 {
        skel.units.angle = if r.flag("skeleton angle unit")? {
            AngleUnit::Radians
        } else {
            AngleUnit::Degrees
        };
    }
    if mask & H_DOC != 0 {
        let n =
            r.s.bounded("skeleton documentation lines", limits.max_skeleton_bytes)?;
        info.documentation = Vec::new();
        for _ in 0..n {
            info.documentation.push(r.string()?);
        }
    }
    if mask & H_ROOT_CHANNELS != 0 {
        root.channels = r.channels()?;
    }
    if mask & H_ROOT_ORDER != 0 {
        info.root_axis_order = if r.flag("skeleton root axis flag")? {
            Some(r.order()?)
        } else {
            None
        };
    }
    if mask & H_ROOT_POSITION != 0 {
        info.root_position = glam::DVec3::from_array(r.nums()?);
    }
    if mask & H_ROOT_ORIENTATION != 0 {
        info.root_orientation = r.nums()?;
    }
    let n =
        r.s.bounded("skeleton bones", limits.max_joints.saturating_sub(1) as u64)? as usize;
    let fmask = r.s.varint("skeleton field mask")?;
    if fmask >> B_FIELDS != 0 {
        return Err(Error::malformed_at(
            "skeleton field mask",
            format!("mask {fmask:#x}"),
        ));
    }
    let mut differs = vec![vec![false; n]; B_FIELDS];
    for (f, d) in differs.iter_mut().enumerate() {
        if fmask >> f & 1 == 0 {
            continue;
        }
        let bits = r.s.take(n.div_ceil(8), "skeleton field bitmap")?;
        for (i, x) in d.iter_mut().enumerate() {
            *x = bits[i / 8] >> (i % 8) & 1 == 1;
        }
    }
    skel.joints.push(root);
    for i in 0..n {
        let ji = i + 1;
        let rj = rs.joints.get(ji).filter(|j| j.asf.is_some());
        let mut j = match rj {
            Some(j) => j.clone(),
            None => {
                if differs.iter().any(|d| !d[i]) {
                    return Err(Error::malformed_at(
                        "skeleton bone refers to no reference bone",
                        format!("bone {ji}"),
                    ));
                }
                let mut j = Joint::new("", Some(0), glam::DVec3::ZERO);
                j.asf = Some(AsfBone {
                    id: None,
                    direction: glam::DVec3::ZERO,
                    length: 0.0,
                    axis_angles: [0.0; 3],
                    axis_order: AXIS_ORDERS[0],
                    limits: Vec::new(),
                    bodymass: None,
                    cofmass: None,
                });
                j
            }
        };
        let mut b = j
            .asf
            .take()
            .ok_or_else(|| Error::internal("bone without ASF data"))?;
        for (f, d) in differs.iter().enumerate() {
            if !d[i] {
                continue;
            }
            match f {
                B_NAME => j.name = r.string()?,
                B_PARENT => j.parent = Some(r.parent(ji)?),
                B_ID => b.id = r.opt_string()?,
                B_DIRECTION => b.direction = glam::DVec3::from_array(r.direction()?),
                B_LENGTH => b.length = r.num()?,
                B_AXIS => {
                    let m = r.s.u8("skeleton axis mask")?;
                    if m > 7 {
                        return Err(Error::malformed_at(
                            "skeleton axis mask",
                            format!("mask {m}"),
                        ));
                    }
                    for k in (0..3).filter(|k| m >> k & 1 == 1) {
                        b.axis_angles[k] = r.num()?;
                    }
                }
                B_ORDER => b.axis_order = r.order()?,
                B_DOF => j.channels = r.channels()?,
                B_LIMITS => {
                    let k = r.s.bounded("skeleton limits", MAX_DOFS)?;
                    b.limits = (0..k)
                        .map(|_| r.nums::<2>().map(|p| (p[0], p[1])))
                        .collect::<Result<_>>()?;
                }
                B_BODYMASS => b.bodymass = r.opt_num()?,
                B_COFMASS => b.cofmass = r.opt_num()?,
                _ => {}
            }
        }
        if !matches!(j.parent, Some(p) if p < ji) {
            return Err(Error::malformed_at(
                "skeleton parent after its child",
                format!("bone {ji}"),
            ));
        }
        j.asf = Some(b);
        skel.joints.push(j);
    }
    skel.asf = Some(info);
    Ok(skel)
}

/// The other side's name of a joint by the first rule that applies:
/// `Left`/`Right`, `left`/`right` swapped once, else a leading `L`/`R`/`l`/`r`
/// swapped, else a `_L_`/`_R_` or a trailing `.l`/`.r` swapped. `None` when no
/// rule applies.
pub(crate) fn mirrored(name: &str) -> Option<String> {
    for (a, b) in [
        ("Left", "Right"),
        ("Right", "Left"),
        ("left", "right"),
        ("right", "left"),
    ] {
        if name.contains(a) {
            return Some(name.replacen(a, b, 1));
        }
    }
    let mut c = name.chars();
    let swap = match c.next() {
        Some('L') => Some('R'),
        Some('R') => Some('L'),
        Some('l') => Some('r'),
        Some('r') => Some('l'),
        _ => None,
    };
    if let Some(first) = swap {
        return Some(std::iter::once(first).chain(c).collect());
    }
    for (a, b) in [("_L_", "_R_"), ("_R_", "_L_")] {
        if name.contains(a) {
            return Some(name.replacen(a, b, 1));
        }
    }
    for (a, b) in [(".l", ".r"), (".r", ".l")] {
        if let Some(stem) = name.strip_suffix(a) {
            return Some(format!("{stem}{b}"));
        }
    }
    None
}

fn encode_bvh(skel: &Skeleton) -> Vec<u8> {
    let mut o = Out::with_zero_tags();
    o.s.varint(skel.joints.len() as u64);
    for (i, j) in skel.joints.iter().enumerate() {
        // A name is the mirror of an earlier joint's (code: how far back)
        // or written out (code 0): left and right limbs name each other.
        let back = skel.joints[..i]
            .iter()
            .rev()
            .position(|k| mirrored(&k.name).as_deref() == Some(j.name.as_str()));
        match back {
            Some(b) => o.s.varint(b as u64 + 1),
            None => {
                o.s.varint(0);
                o.string(&j.name);
            }
        }
        if i > 0 {
            o.s.varint((i - 1).saturating_sub(j.parent.unwrap_or(0)) as u64);
        }
        o.nums(&j.offset.to_array());
        o.channels(&j.channels);
        o.s.u8(u8::from(j.tip.is_some()));
        if let Some(t) = j.tip {
            o.nums(&t.to_array());
        }
    }
    o.finish()
}

/// Decodes the BVH form; `mirrors` in kind 4, where a name may be an
/// earlier joint's mirrored.
fn decode_bvh(r: &mut In<'_>, limits: &Limits, mirrors: bool) -> Result<Skeleton> {
    let n = r.s.bounded("skeleton joints", limits.max_joints as u64)? as usize;
    let mut joints: Vec<Joint> = Vec::new();
    for i in 0..n {
        let code = if mirrors {
            r.s.bounded("skeleton name code", i as u64)? as usize
        } else {
            0
        };
        let name = if code == 0 {
            r.string()?
        } else {
            joints
                .get(i - code)
                .and_then(|k| mirrored(&k.name))
                .ok_or_else(|| Error::malformed("skeleton name mirrors a name with no mirror"))?
        };
        let parent = if i == 0 { None } else { Some(r.parent(i)?) };
        let mut j = Joint::new(name, parent, glam::DVec3::from_array(r.nums()?));
        j.channels = r.channels()?;
        if r.flag("skeleton tip flag")? {
            j.tip = Some(glam::DVec3::from_array(r.nums()?));
        }
        joints.push(j);
    }
    Ok(Skeleton {
        name: None,
        convention: Convention::Bvh,
        units: Units::default(),
        joints,
        asf: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mirrored_names_swap_sides() {
        for (a, b) in [
            ("LeftUpLeg", Some("RightUpLeg")),
            ("RightHandIndex1", Some("LeftHandIndex1")),
            ("lefttoebase", Some("righttoebase")),
            ("LHipJoint", Some("RHipJoint")),
            ("rCollar", Some("lCollar")),
            ("CC_Base_L_Thigh", Some("CC_Base_R_Thigh")),
            ("oris06.l", Some("oris06.r")),
            ("Hips", None),
            ("", None),
        ] {
            assert_eq!(mirrored(a).as_deref(), b, "{a}");
        }
    }

    #[test]
    fn bvh_zeros_and_mirrored_names_round_trip() {
        let text = "HIERARCHY\nROOT Hips\n{\n\tOFFSET 0.00000 -0.00000 0\n\t\
                    CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n\t\
                    JOINT LeftUpLeg\n\t{\n\t\tOFFSET 1.25 -0.00000 0.5\n\t\t\
                    CHANNELS 3 Zrotation Xrotation Yrotation\n\t\tEnd Site\n\t\t{\n\t\t\t\
                    OFFSET 0 -40 0\n\t\t}\n\t}\n\tJOINT RightUpLeg\n\t{\n\t\t\
                    OFFSET -1.25 -0.00000 0.5\n\t\t\
                    CHANNELS 3 Zrotation Xrotation Yrotation\n\t}\n\tJOINT Rightmost\n\t{\n\t\t\
                    OFFSET 0 1e-300 -2.5e300\n\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n\t}\n}\n\
                    MOTION\nFrames: 1\nFrame Time: 0.5\n0 0 0 0 0 0 0 0 0 0 0 0 0 0 0\n";
        let skel = mocap_io::bvh::parse_str(text, &mocap_io::Limits::default())
            .expect("parse")
            .skeleton;
        let (kind, bytes) = encode(&skel).expect("compact form");
        assert_eq!(kind, KIND_BVH_ZEROS);
        let (back, fp) = decode(kind, &bytes, &Limits::default()).expect("decode");
        assert_eq!(back, skel);
        assert!(back.joints[0].offset.y.is_sign_negative());
        let (_, text) = skeleton_text(&skel).expect("text");
        assert_eq!(fp, fnv1a(text.as_bytes()));
        // A name code pointing past the first joint, or at a name with no
        // mirror, is an error, not a panic: every truncation and byte flip too.
        for cut in 0..bytes.len() {
            assert!(
                decode(kind, &bytes[..cut], &Limits::default()).is_err(),
                "{cut}"
            );
        }
        for i in 0..bytes.len() {
            for bit in 0..8 {
                let mut b = bytes.clone();
                b[i] ^= 1 << bit;
                let _ = decode(kind, &b, &Limits::default());
            }
        }
    }

    #[test]
    fn decimal_round_trips_bits() {
        for x in [
            0.0,
            1.0,
            -90.0,
            0.566809,
            -4.48971e-11,
            7.62852e-16,
            1e300,
            5e-324,
            0.1 + 0.2,
            f64::MAX,
            f64::MIN_POSITIVE,
        ] {
            let (m, e) = decimal(x).unwrap();
            assert_eq!(undecimal(m, e).unwrap().to_bits(), x.to_bits(), "{x}");
        }
        assert!(decimal(-0.0).is_none());
        assert!(decimal(f64::NAN).is_none());
    }

    #[test]
    fn template_is_a_valid_skeleton() {
        let (t, fp) = cmu_template().unwrap();
        assert_eq!(t.joints.len(), 31);
        assert_ne!(*fp, 0);
        let (kind, bytes) = encode(t).unwrap();
        assert_eq!(kind, KIND_ASF);
        assert!(bytes.len() < 40, "{}", bytes.len());
    }
}
