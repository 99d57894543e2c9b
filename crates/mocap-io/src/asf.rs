//! Acclaim skeleton files (`.asf`): parsing into a [`Skeleton`] and writing
//! one back so that `parse_str(write(s)) == s`.
//!
//! # Mapping to the model
//!
//! * `joints[0]` is the root, named `root`, with channels from `:root order`,
//!   `offset` = `position`, and `axis` = the `orientation` angles applied in
//!   the `:root axis` order (`XYZ` when the line is absent).
//! * Every bone becomes a joint with `offset` = its parent bone's
//!   `direction * length` (zero when the parent is the root), `tip` =
//!   `Some(direction * length)`, channels from `dof` in listed order and
//!   `axis` = the rotation `C` from `axis a b c ORDER`. Angle `i` turns about
//!   the `i`-th letter of `ORDER`, and the listed order is the order of
//!   application (Acclaim convention): `axis a b c XYZ` gives
//!   `C = Rz(c) * Ry(b) * Rx(a)`. Angles are converted with `:units angle`.
//! * Joints are ordered by a depth-first pre-order walk of `:hierarchy` from
//!   the root, children in the order they are listed, so parents precede
//!   children and the order does not depend on the order of `:bonedata`.
//! * All verbatim data (id, direction, length, axis angles and order, limits,
//!   masses, version, documentation, root fields) is kept in
//!   [`AsfBone`]/[`AsfInfo`]; comments are not kept.
//!
//! # Policy
//!
//! Accepted: LF, CRLF and CR line ends; tabs and trailing blanks; whole-line
//! `#` comments anywhere (also inside `:documentation`, where they are
//! dropped); sections in any order; `:units`, `:version`, `:name` and
//! `:documentation` absent (angles then default to degrees); any `:root`
//! field absent (no channels, `XYZ` axis order, zero position and
//! orientation); text after `:documentation` on its own line (kept as the
//! first documentation line unless it is a `#` comment); `dof` and
//! channel keywords in any letter case; `limits` pairs spread over several
//! lines or several per line, with `inf`/`-inf` bounds and optional blanks
//! inside the parentheses; a hierarchy line naming a parent without
//! children; several hierarchy lines for the same parent (children append).
//!
//! Rejected with [`Error::Parse`] (line and column of the offending token, or
//! of the end of input when something is missing): unknown section keywords
//! and unknown fields in `:units`, `:root` and bone blocks; a field or section
//! given twice; malformed or non-finite numbers (bounds in `limits` may be
//! infinite, never NaN); wrong token counts; an `axis` order that is not a
//! permutation of `XYZ`; repeated DOFs; `limits` without `dof` or with a
//! different number of pairs than DOFs; a bone block without `name`,
//! `direction`, `length` or `axis`; duplicate bone names, a bone named
//! `root`, or names starting with `#` or `:` (those cannot be written back);
//! missing `:root`, `:bonedata` or `:hierarchy`; an unclosed `begin`;
//! unknown names, the root as a child, a bone with two parents, or a bone
//! not reachable from the root in `:hierarchy`.
//!
//! Rejected otherwise: a length DOF `l` is [`Error::Unsupported`]; more
//! joints or channels than [`Limits`] allow is [`Error::LimitExceeded`].
//! Nothing is accepted with a warning.
//!
//! # Example
//!
//! ```
//! use mocap_io::{asf, Limits};
//!
//! let text = "\
//! :root
//!   order TX TY TZ RX RY RZ
//!   axis XYZ
//!   position 0 0 0
//!   orientation 0 0 0
//! :bonedata
//!   begin
//!     name spine
//!     direction 0 1 0
//!     length 2
//!     axis 0 0 0 XYZ
//!     dof rx rz
//!   end
//! :hierarchy
//!   begin
//!     root spine
//!   end
//! ";
//! let skel = asf::parse_str(text, &Limits::default())?;
//! assert_eq!(skel.joints.len(), 2);
//! assert_eq!(skel.channel_count(), 8);
//! assert_eq!(asf::parse_str(&asf::write(&skel)?, &Limits::default())?, skel);
//! # Ok::<(), mocap_io::Error>(())
//! ```

use std::collections::BTreeMap;
use std::path::Path;

use glam::DVec3;

use crate::error::{Error, Format, Limits, Result};
use crate::model::{
    AngleUnit, AsfBone, AsfInfo, Axis, Channel, Convention, Joint, Skeleton, Units,
};
use crate::rotation::euler_to_quat;
use crate::text::{self, Line, Token};

const F: Format = Format::Asf;

/// Reads and parses an ASF file. At most `limits.max_bytes` are read; errors
/// carry the path.
pub fn read(path: &Path, limits: &Limits) -> Result<Skeleton> {
    let bytes = read_limited(path, limits)?;
    let text = text::decode_utf8(&bytes, F).map_err(|e| e.with_path(path))?;
    parse_str(text, limits).map_err(|e| e.with_path(path))
}

/// Reads a whole file, refusing files larger than `limits.max_bytes` (every
/// reader of this crate, ASF, AMC and BVH, goes through here).
pub(crate) fn read_limited(path: &Path, limits: &Limits) -> Result<Vec<u8>> {
    use mocap_core::io::ReadLimitedError;
    mocap_core::io::read_limited(path, limits.max_bytes).map_err(|e| match e {
        ReadLimitedError::Io(source) => Error::Io {
            path: Some(path.to_path_buf()),
            source,
        },
        ReadLimitedError::TooLarge { limit, found } => Error::LimitExceeded {
            what: "input bytes",
            limit,
            found,
        },
    })
}

/// Content lines (not blank, not comments) with one line of look-ahead, and
/// the position just past the last non-blank line, where "missing" errors
/// are reported.
struct Cursor<'a> {
    lines: Vec<Line<'a>>,
    pos: usize,
    eof: (usize, usize),
}

impl<'a> Cursor<'a> {
    fn new(text: &'a str) -> Self {
        let mut lines = Vec::new();
        let mut eof = (1, 1);
        for line in text::lines(text) {
            if !line.is_blank() {
                eof = (line.number, end_column(&line));
            }
            if !is_comment_or_blank(&line) {
                lines.push(line);
            }
        }
        Cursor { lines, pos: 0, eof }
    }

    fn next(&mut self) -> Option<Line<'a>> {
        let l = self.lines.get(self.pos).copied();
        if l.is_some() {
            self.pos += 1;
        }
        l
    }

    /// The next line unless it starts a new `:` section.
    fn next_in_section(&mut self) -> Option<Line<'a>> {
        let l = self.lines.get(self.pos)?;
        if l.text.trim_start().starts_with(':') {
            None
        } else {
            self.next()
        }
    }

    fn eof_error(&self, message: impl Into<String>) -> Error {
        text::parse_error(F, self.eof.0, self.eof.1, message)
    }
}

fn is_comment_or_blank(line: &Line<'_>) -> bool {
    let t = line.text.trim_start();
    t.is_empty() || t.starts_with('#')
}

/// Column just past the last non-blank character of a line.
fn end_column(line: &Line<'_>) -> usize {
    line.text.trim_end().chars().count() + 1
}

/// The text of `line` after token `tok`, untrimmed.
fn rest_after<'a>(line: &Line<'a>, tok: &Token<'a>) -> &'a str {
    let start = line
        .text
        .char_indices()
        .nth(tok.column.saturating_sub(1))
        .map_or(line.text.len(), |(i, _)| i);
    line.text.get(start + tok.text.len()..).unwrap_or_default()
}

fn err(tok: &Token<'_>, message: impl Into<String>) -> Error {
    text::token_error(F, tok, message)
}

/// Checks that exactly `n` tokens follow the keyword `toks[0]`.
fn expect_args(line: &Line<'_>, toks: &[Token<'_>], n: usize) -> Result<()> {
    let Some(kw) = toks.first() else {
        return Ok(());
    };
    let found = toks.len() - 1;
    if let Some(extra) = toks.get(n + 1) {
        return Err(err(
            extra,
            format!("`{}` takes {n} value(s), found {found}", kw.text),
        ));
    }
    if found < n {
        return Err(text::parse_error(
            F,
            line.number,
            end_column(line),
            format!("`{}` takes {n} value(s), found {found}", kw.text),
        ));
    }
    Ok(())
}

fn number(tok: &Token<'_>) -> Result<f64> {
    text::parse_f64(F, tok)
}

fn numbers3(toks: &[Token<'_>]) -> Result<[f64; 3]> {
    let mut out = [0.0; 3];
    for (o, t) in out.iter_mut().zip(toks) {
        *o = number(t)?;
    }
    Ok(out)
}

/// Parses an axis order such as `XYZ` (a permutation of the three axes).
fn axis_order(tok: &Token<'_>) -> Result<[Axis; 3]> {
    let bad = || {
        err(
            tok,
            format!("expected an axis order like `XYZ`, found `{}`", tok.text),
        )
    };
    let mut out = [Axis::X; 3];
    let mut chars = tok.text.chars();
    for k in 0..3 {
        let a = chars.next().and_then(Axis::from_letter).ok_or_else(bad)?;
        if out[..k].contains(&a) {
            return Err(bad());
        }
        out[k] = a;
    }
    if chars.next().is_some() {
        return Err(bad());
    }
    Ok(out)
}

/// Parses a channel keyword (`rx`, `TY`, ...).
fn channel(tok: &Token<'_>) -> Result<Channel> {
    let t = tok.text.to_ascii_lowercase();
    let mut c = t.chars();
    let kind = c.next();
    let axis = c.next().and_then(Axis::from_letter);
    match (kind, axis, c.next()) {
        (Some('r'), Some(a), None) => Ok(Channel::Rotation(a)),
        (Some('t'), Some(a), None) => Ok(Channel::Translation(a)),
        _ if t == "l" => Err(Error::Unsupported {
            format: F,
            message: format!(
                "line {}, column {}: length DOF `{}` (bone stretching) is not supported",
                tok.line, tok.column, tok.text
            ),
        }),
        _ => Err(err(
            tok,
            format!("expected a DOF (rx ry rz tx ty tz), found `{}`", tok.text),
        )),
    }
}

/// Parses channels, rejecting a channel listed twice.
fn channels(toks: &[Token<'_>]) -> Result<Vec<Channel>> {
    let mut out: Vec<Channel> = Vec::with_capacity(toks.len().min(6));
    for t in toks {
        let c = channel(t)?;
        if out.contains(&c) {
            return Err(err(t, format!("DOF `{}` listed twice", t.text)));
        }
        out.push(c);
    }
    Ok(out)
}

/// True for names that cannot be written back unambiguously.
fn bad_name(name: &str) -> bool {
    name.is_empty()
        || name.starts_with('#')
        || name.starts_with(':')
        || name.contains(char::is_whitespace)
}

fn once<T>(slot: &Option<T>, tok: &Token<'_>) -> Result<()> {
    if slot.is_some() {
        Err(err(tok, format!("`{}` given twice", tok.text)))
    } else {
        Ok(())
    }
}

/// Where a bone was named, for errors found after the block.
#[derive(Clone, Copy)]
struct Pos {
    line: usize,
    column: usize,
}

impl Pos {
    fn of(tok: &Token<'_>) -> Self {
        Pos {
            line: tok.line,
            column: tok.column,
        }
    }

    fn error(self, message: impl Into<String>) -> Error {
        text::parse_error(F, self.line, self.column, message)
    }
}

struct RawBone {
    name: String,
    name_pos: Pos,
    bone: AsfBone,
    channels: Vec<Channel>,
}

#[derive(Default)]
struct RawRoot {
    channels: Option<Vec<Channel>>,
    axis: Option<[Axis; 3]>,
    position: Option<[f64; 3]>,
    orientation: Option<[f64; 3]>,
}

/// Parses ASF text.
pub fn parse_str(text: &str, limits: &Limits) -> Result<Skeleton> {
    let mut cur = Cursor::new(text);
    let mut version: Option<String> = None;
    let mut name: Option<String> = None;
    let mut units: Option<Units> = None;
    let mut documentation: Option<Vec<String>> = None;
    let mut root: Option<RawRoot> = None;
    let mut bones: Option<Vec<RawBone>> = None;
    let mut hierarchy: Option<Vec<Vec<Token<'_>>>> = None;
    // Channels of the root and all bones so far, for the limit check.
    let mut channel_total = 0usize;

    while let Some(line) = cur.next() {
        let toks: Vec<Token<'_>> = line.tokens().collect();
        let Some(kw) = toks.first() else { continue };
        match kw.text {
            ":version" => {
                once(&version, kw)?;
                version = Some(rest_after(&line, kw).trim().to_string());
            }
            ":name" => {
                once(&name, kw)?;
                name = Some(rest_after(&line, kw).trim().to_string());
            }
            ":units" => {
                once(&units, kw)?;
                expect_args(&line, &toks, 0)?;
                units = Some(parse_units(&mut cur)?);
            }
            ":documentation" => {
                once(&documentation, kw)?;
                let mut doc = Vec::new();
                // Text on the keyword line is documentation too, unless it
                // is a comment.
                let first = rest_after(&line, kw).trim();
                if !first.is_empty() && !first.starts_with('#') {
                    doc.push(first.to_string());
                }
                while let Some(l) = cur.next_in_section() {
                    doc.push(l.text.trim().to_string());
                }
                documentation = Some(doc);
            }
            ":root" => {
                once(&root, kw)?;
                expect_args(&line, &toks, 0)?;
                let r = parse_root(&mut cur)?;
                channel_total += r.channels.as_ref().map_or(0, Vec::len);
                Limits::check("channels", channel_total, limits.max_channels)?;
                root = Some(r);
            }
            ":bonedata" => {
                once(&bones, kw)?;
                expect_args(&line, &toks, 0)?;
                bones = Some(parse_bonedata(&mut cur, limits, &mut channel_total)?);
            }
            ":hierarchy" => {
                once(&hierarchy, kw)?;
                expect_args(&line, &toks, 0)?;
                hierarchy = Some(parse_hierarchy(&mut cur)?);
            }
            t if t.starts_with(':') => {
                return Err(err(kw, format!("unknown section keyword `{t}`")));
            }
            t => {
                return Err(err(
                    kw,
                    format!("expected a `:` section keyword, found `{t}`"),
                ));
            }
        }
    }

    let root = root.ok_or_else(|| cur.eof_error("missing `:root` section"))?;
    let bones = bones.ok_or_else(|| cur.eof_error("missing `:bonedata` section"))?;
    let hierarchy = hierarchy.ok_or_else(|| cur.eof_error("missing `:hierarchy` section"))?;
    let units = units.unwrap_or_default();

    let order = resolve_hierarchy(&bones, &hierarchy)?;

    let root_axis_order = root.axis;
    let root_position = DVec3::from_array(root.position.unwrap_or_default());
    let root_orientation = root.orientation.unwrap_or_default();
    let mut joints = Vec::with_capacity(order.len());
    let mut root_joint = Joint::new("root", None, root_position);
    root_joint.channels = root.channels.unwrap_or_default();
    root_joint.axis = axis_quat(
        &root_axis_order.unwrap_or([Axis::X, Axis::Y, Axis::Z]),
        &root_orientation,
        units.angle,
    );
    joints.push(root_joint);

    // `new_index[i]` is the joint index of bone `i` (0-based in bonedata order).
    let mut new_index = vec![0usize; bones.len()];
    for (j, &(b, _)) in order.iter().enumerate().skip(1) {
        if let Some(slot) = new_index.get_mut(b) {
            *slot = j;
        }
    }
    for &(b, parent) in order.iter().skip(1) {
        let Some(raw) = bones.get(b) else { continue };
        let (parent_joint, offset) = match parent {
            Some(p) => (
                new_index.get(p).copied().unwrap_or(0),
                bones.get(p).map_or(DVec3::ZERO, |pb| bone_vector(&pb.bone)),
            ),
            None => (0, DVec3::ZERO),
        };
        joints.push(Joint {
            name: raw.name.clone(),
            parent: Some(parent_joint),
            offset,
            channels: raw.channels.clone(),
            axis: axis_quat(&raw.bone.axis_order, &raw.bone.axis_angles, units.angle),
            tip: Some(bone_vector(&raw.bone)),
            asf: Some(raw.bone.clone()),
        });
    }

    let skeleton = Skeleton {
        name,
        convention: Convention::Acclaim,
        units,
        joints,
        asf: Some(AsfInfo {
            version,
            documentation: documentation.unwrap_or_default(),
            root_axis_order,
            root_position,
            root_orientation,
        }),
    };
    skeleton.validate()?;
    Ok(skeleton)
}

/// Recomputes the geometry [`parse_str`] derives from the ASF fields: the
/// root's offset and axis from the `:root` data, every bone's axis from its
/// `axis` angles, its tip from `direction * length`, and its offset from its
/// parent bone's vector. Lets a skeleton rebuilt from its ASF fields alone
/// (as a compact serialization carries them) equal the parsed one. Joints
/// without ASF bone data are left as they are.
pub fn rebuild_geometry(skel: &mut Skeleton) {
    let unit = skel.units.angle;
    if let (Some(info), Some(root)) = (&skel.asf, skel.joints.first_mut()) {
        root.offset = info.root_position;
        root.axis = axis_quat(
            &info.root_axis_order.unwrap_or([Axis::X, Axis::Y, Axis::Z]),
            &info.root_orientation,
            unit,
        );
    }
    let vectors: Vec<Option<DVec3>> = skel
        .joints
        .iter()
        .enumerate()
        .map(|(i, j)| {
            if i == 0 {
                None
            } else {
                j.asf.as_ref().map(bone_vector)
            }
        })
        .collect();
    for j in skel.joints.iter_mut().skip(1) {
        let Some(b) = &j.asf else { continue };
        j.axis = axis_quat(&b.axis_order, &b.axis_angles, unit);
        j.tip = Some(bone_vector(b));
        j.offset = j
            .parent
            .and_then(|p| vectors.get(p).copied().flatten())
            .unwrap_or(DVec3::ZERO);
    }
}

fn bone_vector(b: &AsfBone) -> DVec3 {
    b.direction * b.length
}

fn axis_quat(order: &[Axis; 3], angles: &[f64; 3], unit: AngleUnit) -> glam::DQuat {
    let rad = angles.map(|a| unit.to_radians(a));
    euler_to_quat(order, &rad, Convention::Acclaim)
}

fn parse_units(cur: &mut Cursor<'_>) -> Result<Units> {
    let mut mass = None;
    let mut length = None;
    let mut angle = None;
    while let Some(line) = cur.next_in_section() {
        let toks: Vec<Token<'_>> = line.tokens().collect();
        let Some(kw) = toks.first() else { continue };
        match kw.text {
            "mass" | "length" => {
                expect_args(&line, &toks, 1)?;
                let slot = if kw.text == "mass" {
                    &mut mass
                } else {
                    &mut length
                };
                once(slot, kw)?;
                *slot = toks.get(1).map(number).transpose()?;
            }
            "angle" => {
                once(&angle, kw)?;
                expect_args(&line, &toks, 1)?;
                if let Some(v) = toks.get(1) {
                    angle = Some(match v.text.to_ascii_lowercase().as_str() {
                        "deg" | "degree" | "degrees" => AngleUnit::Degrees,
                        "rad" | "radian" | "radians" => AngleUnit::Radians,
                        _ => {
                            return Err(err(
                                v,
                                format!("expected `deg` or `rad`, found `{}`", v.text),
                            ))
                        }
                    });
                }
            }
            t => return Err(err(kw, format!("unknown `:units` field `{t}`"))),
        }
    }
    Ok(Units {
        angle: angle.unwrap_or(AngleUnit::Degrees),
        length,
        mass,
    })
}

fn parse_root(cur: &mut Cursor<'_>) -> Result<RawRoot> {
    let mut r = RawRoot::default();
    while let Some(line) = cur.next_in_section() {
        let toks: Vec<Token<'_>> = line.tokens().collect();
        let Some(kw) = toks.first() else { continue };
        let args = toks.get(1..).unwrap_or_default();
        match kw.text {
            "order" => {
                once(&r.channels, kw)?;
                r.channels = Some(channels(args)?);
            }
            "axis" => {
                once(&r.axis, kw)?;
                expect_args(&line, &toks, 1)?;
                r.axis = args.first().map(axis_order).transpose()?;
            }
            "position" | "orientation" => {
                let slot = if kw.text == "position" {
                    &mut r.position
                } else {
                    &mut r.orientation
                };
                once(slot, kw)?;
                expect_args(&line, &toks, 3)?;
                *slot = Some(numbers3(args)?);
            }
            t => return Err(err(kw, format!("unknown `:root` field `{t}`"))),
        }
    }
    Ok(r)
}

fn parse_bonedata(
    cur: &mut Cursor<'_>,
    limits: &Limits,
    channel_total: &mut usize,
) -> Result<Vec<RawBone>> {
    let mut bones: Vec<RawBone> = Vec::new();
    while let Some(line) = cur.next_in_section() {
        let toks: Vec<Token<'_>> = line.tokens().collect();
        let Some(kw) = toks.first() else { continue };
        if kw.text != "begin" {
            return Err(err(
                kw,
                format!("expected `begin` of a bone block, found `{}`", kw.text),
            ));
        }
        expect_args(&line, &toks, 0)?;
        // The root is a joint too.
        Limits::check("joints", bones.len() + 2, limits.max_joints)?;
        let bone = parse_bone(cur, &line)?;
        *channel_total += bone.channels.len();
        Limits::check("channels", *channel_total, limits.max_channels)?;
        if bone.name == "root" || bones.iter().any(|b| b.name == bone.name) {
            return Err(bone
                .name_pos
                .error(format!("duplicate bone name `{}`", bone.name)));
        }
        bones.push(bone);
    }
    Ok(bones)
}

fn parse_bone(cur: &mut Cursor<'_>, begin: &Line<'_>) -> Result<RawBone> {
    let mut id: Option<String> = None;
    let mut name: Option<(String, Pos)> = None;
    let mut direction: Option<[f64; 3]> = None;
    let mut length: Option<f64> = None;
    let mut axis: Option<([f64; 3], [Axis; 3])> = None;
    let mut dofs: Option<Vec<Channel>> = None;
    let mut limits: Option<Vec<(f64, f64)>> = None;
    let mut bodymass: Option<f64> = None;
    let mut cofmass: Option<f64> = None;
    loop {
        let Some(line) = cur.next() else {
            return Err(cur.eof_error(format!(
                "unexpected end of input: bone block opened at line {} has no `end`",
                begin.number
            )));
        };
        let toks: Vec<Token<'_>> = line.tokens().collect();
        let Some(kw) = toks.first() else { continue };
        let args = toks.get(1..).unwrap_or_default();
        match kw.text {
            "end" => {
                expect_args(&line, &toks, 0)?;
                let missing = |what: &str| {
                    err(
                        kw,
                        format!("bone block opened at line {} has no `{what}`", begin.number),
                    )
                };
                let (name, name_pos) = name.ok_or_else(|| missing("name"))?;
                let direction = direction.ok_or_else(|| missing("direction"))?;
                let length = length.ok_or_else(|| missing("length"))?;
                let (axis_angles, axis_order) = axis.ok_or_else(|| missing("axis"))?;
                return Ok(RawBone {
                    name,
                    name_pos,
                    channels: dofs.unwrap_or_default(),
                    bone: AsfBone {
                        id,
                        direction: DVec3::from_array(direction),
                        length,
                        axis_angles,
                        axis_order,
                        limits: limits.unwrap_or_default(),
                        bodymass,
                        cofmass,
                    },
                });
            }
            "id" => {
                once(&id, kw)?;
                expect_args(&line, &toks, 1)?;
                id = args.first().map(|t| t.text.to_string());
            }
            "name" => {
                once(&name, kw)?;
                expect_args(&line, &toks, 1)?;
                if let Some(t) = args.first() {
                    if bad_name(t.text) {
                        return Err(err(
                            t,
                            format!("bone name `{}` may not start with `#` or `:`", t.text),
                        ));
                    }
                    name = Some((t.text.to_string(), Pos::of(t)));
                }
            }
            "direction" => {
                once(&direction, kw)?;
                expect_args(&line, &toks, 3)?;
                direction = Some(numbers3(args)?);
            }
            "length" | "bodymass" | "cofmass" => {
                let slot = match kw.text {
                    "length" => &mut length,
                    "bodymass" => &mut bodymass,
                    _ => &mut cofmass,
                };
                once(slot, kw)?;
                expect_args(&line, &toks, 1)?;
                *slot = args.first().map(number).transpose()?;
            }
            "axis" => {
                once(&axis, kw)?;
                expect_args(&line, &toks, 4)?;
                let angles = numbers3(args)?;
                let order = args.get(3).map(axis_order).transpose()?;
                axis = order.map(|o| (angles, o));
            }
            "dof" => {
                once(&dofs, kw)?;
                dofs = Some(channels(args)?);
            }
            "limits" => {
                once(&limits, kw)?;
                let n = dofs.as_ref().map_or(0, Vec::len);
                if n == 0 {
                    return Err(err(kw, "`limits` without a preceding `dof`"));
                }
                limits = Some(parse_limits(cur, &line, kw, n)?);
            }
            t if t.starts_with(':') => {
                return Err(err(
                    kw,
                    format!("bone block opened at line {} has no `end`", begin.number),
                ));
            }
            t if t.starts_with('(') => {
                return Err(err(kw, "more `limits` pairs than DOFs"));
            }
            t => return Err(err(kw, format!("unknown bone field `{t}`"))),
        }
    }
}

/// Splits a line's text (from character column `from`) into tokens with
/// `(` and `)` as tokens of their own.
fn limit_pieces<'a>(line: &Line<'a>, from_column: usize) -> Vec<Token<'a>> {
    let mut out = Vec::new();
    for tok in line.tokens().filter(|t| t.column >= from_column) {
        let mut start = 0usize;
        let mut start_col = tok.column;
        for (col, (i, ch)) in (tok.column..).zip(tok.text.char_indices()) {
            if ch == '(' || ch == ')' {
                if let Some(t) = tok.text.get(start..i).filter(|s| !s.is_empty()) {
                    out.push(Token {
                        text: t,
                        line: tok.line,
                        column: start_col,
                    });
                }
                if let Some(t) = tok.text.get(i..i + 1) {
                    out.push(Token {
                        text: t,
                        line: tok.line,
                        column: col,
                    });
                }
                start = i + 1;
                start_col = col + 1;
            }
        }
        if let Some(t) = tok.text.get(start..).filter(|s| !s.is_empty()) {
            out.push(Token {
                text: t,
                line: tok.line,
                column: start_col,
            });
        }
    }
    out
}

/// A limit bound: a number, `inf` or `-inf` (never NaN).
fn bound(tok: &Token<'_>) -> Result<f64> {
    match tok.text.parse::<f64>() {
        Ok(v) if !v.is_nan() => Ok(v),
        _ => Err(err(
            tok,
            format!("expected a limit bound, found `{}`", tok.text),
        )),
    }
}

/// Parses `n` `(min max)` pairs starting after the `limits` keyword; the
/// pairs may continue on the following lines.
fn parse_limits<'a>(
    cur: &mut Cursor<'a>,
    first: &Line<'a>,
    kw: &Token<'a>,
    n: usize,
) -> Result<Vec<(f64, f64)>> {
    let mut out: Vec<(f64, f64)> = Vec::with_capacity(n.min(6));
    // 0: expect `(`, 1: min, 2: max, 3: `)`.
    let mut state = 0u8;
    let mut min = 0.0;
    let mut max = 0.0;
    let mut pieces = limit_pieces(first, kw.column + kw.text.chars().count());
    let mut line = *first;
    loop {
        for p in &pieces {
            if out.len() == n {
                return Err(err(p, format!("more `limits` pairs than the {n} DOFs")));
            }
            match (state, p.text) {
                (0, "(") => state = 1,
                (0, _) => return Err(err(p, format!("expected `(`, found `{}`", p.text))),
                (1, _) => {
                    min = bound(p)?;
                    state = 2;
                }
                (2, _) => {
                    max = bound(p)?;
                    state = 3;
                }
                (_, ")") => {
                    out.push((min, max));
                    state = 0;
                }
                _ => return Err(err(p, format!("expected `)`, found `{}`", p.text))),
            }
        }
        if out.len() == n && state == 0 {
            return Ok(out);
        }
        // Needs more: the pairs continue on the next line.
        let Some(next) = cur.lines.get(cur.pos).copied() else {
            return Err(cur.eof_error(format!(
                "`limits` has {} of {n} pairs at end of input",
                out.len()
            )));
        };
        let Some(head) = next.tokens().next() else {
            return Err(cur.eof_error("unexpected blank line"));
        };
        let continues = if state == 0 {
            head.text.starts_with('(')
        } else {
            !head.text.starts_with(':') && head.text != "end"
        };
        if !continues {
            return Err(err(
                &head,
                format!(
                    "`limits` at line {} has {} pair(s) but the bone has {n} DOFs",
                    line.number,
                    out.len()
                ),
            ));
        }
        cur.pos += 1;
        line = next;
        pieces = limit_pieces(&next, 1);
    }
}

fn parse_hierarchy<'a>(cur: &mut Cursor<'a>) -> Result<Vec<Vec<Token<'a>>>> {
    let Some(begin) = cur.next_in_section() else {
        let message = "`:hierarchy` must start with `begin`";
        return Err(
            match cur.lines.get(cur.pos).and_then(|l| l.tokens().next()) {
                Some(t) => err(&t, message),
                None => cur.eof_error(message),
            },
        );
    };
    let toks: Vec<Token<'a>> = begin.tokens().collect();
    match toks.first() {
        Some(t) if t.text == "begin" => expect_args(&begin, &toks, 0)?,
        Some(t) => {
            return Err(err(
                t,
                format!("expected `begin` of `:hierarchy`, found `{}`", t.text),
            ))
        }
        None => {}
    }
    let mut entries = Vec::new();
    loop {
        let Some(line) = cur.next() else {
            return Err(cur.eof_error(format!(
                "unexpected end of input: `:hierarchy` `begin` at line {} has no `end`",
                begin.number
            )));
        };
        let toks: Vec<Token<'a>> = line.tokens().collect();
        match toks.first() {
            Some(t) if t.text.starts_with(':') => {
                return Err(err(t, "`:hierarchy` has no `end` before the next section"));
            }
            Some(t) if t.text == "end" && toks.len() == 1 => return Ok(entries),
            Some(_) => entries.push(toks),
            None => {}
        }
    }
}

/// Builds the joint order: `(bone index, parent bone index)` in depth-first
/// pre-order; entry 0 stands for the root (its bone index is unused).
fn resolve_hierarchy(
    bones: &[RawBone],
    entries: &[Vec<Token<'_>>],
) -> Result<Vec<(usize, Option<usize>)>> {
    // Node 0 is the root, node i + 1 is bone i.
    let mut index: BTreeMap<&str, usize> = BTreeMap::new();
    index.insert("root", 0);
    for (i, b) in bones.iter().enumerate() {
        index.insert(b.name.as_str(), i + 1);
    }
    let node_name = |n: usize| {
        if n == 0 {
            "root"
        } else {
            bones.get(n - 1).map_or("?", |b| b.name.as_str())
        }
    };
    let lookup = |t: &Token<'_>| {
        index
            .get(t.text)
            .copied()
            .ok_or_else(|| err(t, format!("unknown bone `{}` in `:hierarchy`", t.text)))
    };
    let mut children: Vec<Vec<usize>> = vec![Vec::new(); bones.len() + 1];
    let mut parent: Vec<Option<usize>> = vec![None; bones.len() + 1];
    for entry in entries {
        let Some((ptok, kids)) = entry.split_first() else {
            continue;
        };
        let p = lookup(ptok)?;
        for ctok in kids {
            let c = lookup(ctok)?;
            if c == 0 {
                return Err(err(ctok, "the root cannot be a child"));
            }
            if c == p {
                return Err(err(
                    ctok,
                    format!("bone `{}` listed as its own child", ctok.text),
                ));
            }
            if let Some(Some(old)) = parent.get(c) {
                return Err(err(
                    ctok,
                    format!(
                        "bone `{}` already has parent `{}`",
                        ctok.text,
                        node_name(*old)
                    ),
                ));
            }
            if let Some(slot) = parent.get_mut(c) {
                *slot = Some(p);
            }
            if let Some(v) = children.get_mut(p) {
                v.push(c);
            }
        }
    }
    // Every node has at most one parent and the root none, so each node is
    // pushed at most once and the walk terminates.
    let mut order = Vec::with_capacity(bones.len() + 1);
    let mut visited = vec![false; bones.len() + 1];
    let mut stack = vec![0usize];
    while let Some(n) = stack.pop() {
        if let Some(v) = visited.get_mut(n) {
            *v = true;
        }
        let parent_bone = parent
            .get(n)
            .copied()
            .flatten()
            .and_then(|p| p.checked_sub(1));
        order.push((n.saturating_sub(1), parent_bone));
        if let Some(kids) = children.get(n) {
            stack.extend(kids.iter().rev());
        }
    }
    for (i, b) in bones.iter().enumerate() {
        if !visited.get(i + 1).copied().unwrap_or(false) {
            return Err(b.name_pos.error(format!(
                "bone `{}` is not connected to the root in `:hierarchy`",
                b.name
            )));
        }
    }
    Ok(order)
}

fn channel_name(c: Channel, upper: bool) -> String {
    let s = match c {
        Channel::Rotation(a) => format!("r{}", a.letter().to_ascii_lowercase()),
        Channel::Translation(a) => format!("t{}", a.letter().to_ascii_lowercase()),
    };
    if upper {
        s.to_ascii_uppercase()
    } else {
        s
    }
}

fn order_name(o: &[Axis; 3]) -> String {
    o.iter().map(|a| a.letter()).collect()
}

fn nums(v: &[f64]) -> String {
    v.iter()
        .map(|x| text::fmt_f64(*x))
        .collect::<Vec<_>>()
        .join(" ")
}

/// Checks a free-text field is one line with no surrounding blanks.
fn check_text(what: &str, s: &str) -> Result<()> {
    if s.contains(['\n', '\r']) || s.trim() != s {
        return Err(Error::InvalidArgument(format!(
            "{what} `{s}` must be one line without leading or trailing blanks"
        )));
    }
    Ok(())
}

/// Writes a skeleton as ASF text (LF line ends).
///
/// The skeleton must be one this module can read back identically: Acclaim
/// convention, ASF data present on the skeleton and every bone, joints in
/// the depth-first order [`parse_str`] produces, and geometry (offsets, tips,
/// axis rotations) consistent with the ASF data. Names must be single tokens
/// not starting with `#` or `:`. Violations are [`Error::InvalidArgument`];
/// after rendering, the text is parsed back and a skeleton that would not
/// come back equal is [`Error::Mismatch`].
pub fn write(skel: &Skeleton) -> Result<String> {
    if skel.convention != Convention::Acclaim {
        return Err(Error::InvalidArgument(
            "ASF needs a skeleton in the Acclaim convention".into(),
        ));
    }
    let info = skel
        .asf
        .as_ref()
        .ok_or_else(|| Error::InvalidArgument("skeleton has no ASF header data".into()))?;
    let Some((root, bones)) = skel.joints.split_first() else {
        return Err(Error::InvalidArgument("skeleton has no joints".into()));
    };
    if root.name != "root" || root.parent.is_some() {
        return Err(Error::InvalidArgument(
            "the first joint of an ASF skeleton must be the parentless `root`".into(),
        ));
    }
    if let Some(v) = &info.version {
        check_text("version", v)?;
    }
    if let Some(n) = &skel.name {
        check_text("name", n)?;
    }
    for d in &info.documentation {
        check_text("documentation line", d)?;
        if d.is_empty() || d.starts_with('#') || d.starts_with(':') {
            return Err(Error::InvalidArgument(format!(
                "documentation line `{d}` must be non-empty and not start with `#` or `:`"
            )));
        }
    }

    let mut out = String::new();
    let mut line = |s: &str| {
        out.push_str(s);
        out.push('\n');
    };
    if let Some(v) = &info.version {
        line(&format!(":version {v}"));
    }
    if let Some(n) = &skel.name {
        line(&format!(":name {n}"));
    }
    line(":units");
    if let Some(m) = skel.units.mass {
        line(&format!("  mass {}", text::fmt_f64(m)));
    }
    if let Some(l) = skel.units.length {
        line(&format!("  length {}", text::fmt_f64(l)));
    }
    line(match skel.units.angle {
        AngleUnit::Degrees => "  angle deg",
        AngleUnit::Radians => "  angle rad",
    });
    if !info.documentation.is_empty() {
        line(":documentation");
        for d in &info.documentation {
            line(&format!("   {d}"));
        }
    }
    line(":root");
    if !root.channels.is_empty() {
        let names: Vec<String> = root
            .channels
            .iter()
            .map(|c| channel_name(*c, true))
            .collect();
        line(&format!("   order {}", names.join(" ")));
    }
    if let Some(o) = &info.root_axis_order {
        line(&format!("   axis {}", order_name(o)));
    }
    line(&format!(
        "   position {}",
        nums(&info.root_position.to_array())
    ));
    line(&format!("   orientation {}", nums(&info.root_orientation)));
    line(":bonedata");
    for j in bones {
        let b = j.asf.as_ref().ok_or_else(|| {
            Error::InvalidArgument(format!("joint `{}` has no ASF bone data", j.name))
        })?;
        if bad_name(&j.name) || j.name == "root" {
            return Err(Error::InvalidArgument(format!(
                "joint name `{}` cannot be written to ASF",
                j.name
            )));
        }
        if !b.limits.is_empty() && b.limits.len() != j.channels.len() {
            return Err(Error::InvalidArgument(format!(
                "joint `{}` has {} limits for {} DOFs",
                j.name,
                b.limits.len(),
                j.channels.len()
            )));
        }
        line("  begin");
        if let Some(id) = &b.id {
            if id.is_empty() || id.contains(char::is_whitespace) {
                return Err(Error::InvalidArgument(format!(
                    "bone id `{id}` of `{}` must be one token",
                    j.name
                )));
            }
            line(&format!("     id {id}"));
        }
        line(&format!("     name {}", j.name));
        line(&format!("     direction {}", nums(&b.direction.to_array())));
        line(&format!("     length {}", text::fmt_f64(b.length)));
        line(&format!(
            "     axis {} {}",
            nums(&b.axis_angles),
            order_name(&b.axis_order)
        ));
        if !j.channels.is_empty() {
            let names: Vec<String> = j.channels.iter().map(|c| channel_name(*c, false)).collect();
            line(&format!("     dof {}", names.join(" ")));
        }
        for (k, (lo, hi)) in b.limits.iter().enumerate() {
            let lead = if k == 0 { "     limits" } else { "           " };
            line(&format!(
                "{lead} ({} {})",
                text::fmt_f64(*lo),
                text::fmt_f64(*hi)
            ));
        }
        if let Some(m) = b.bodymass {
            line(&format!("     bodymass {}", text::fmt_f64(m)));
        }
        if let Some(m) = b.cofmass {
            line(&format!("     cofmass {}", text::fmt_f64(m)));
        }
        line("  end");
    }
    line(":hierarchy");
    line("  begin");
    for (j, kids) in skel.joints.iter().zip(skel.children()) {
        if kids.is_empty() {
            continue;
        }
        let names: Vec<&str> = kids
            .iter()
            .filter_map(|k| skel.joints.get(*k).map(|c| c.name.as_str()))
            .collect();
        line(&format!("    {} {}", j.name, names.join(" ")));
    }
    line("  end");

    let limits = Limits {
        max_joints: skel.joints.len(),
        max_channels: skel.channel_count(),
        ..Limits::default()
    };
    let back = parse_str(&out, &limits)
        .map_err(|e| Error::InvalidArgument(format!("skeleton cannot be written as ASF: {e}")))?;
    if back != *skel {
        return Err(Error::Mismatch(format!(
            "skeleton is not representable in ASF: {}",
            first_difference(skel, &back)
        )));
    }
    Ok(out)
}

/// Names the first field where a skeleton and its re-read copy differ.
fn first_difference(a: &Skeleton, b: &Skeleton) -> String {
    if a.joints.len() != b.joints.len() {
        return "joint count".into();
    }
    for (ja, jb) in a.joints.iter().zip(&b.joints) {
        let field = if ja.name != jb.name {
            "joint order (not the depth-first order of the hierarchy)"
        } else if ja.parent != jb.parent {
            "parent"
        } else if ja.offset != jb.offset {
            "offset (must be the parent bone's direction * length, or the root position)"
        } else if ja.channels != jb.channels {
            "channels"
        } else if ja.axis != jb.axis {
            "axis rotation (must follow from the ASF axis angles)"
        } else if ja.tip != jb.tip {
            "tip (must be direction * length)"
        } else if ja.asf != jb.asf {
            "ASF bone data"
        } else {
            continue;
        };
        return format!("joint `{}`: {field}", ja.name);
    }
    "skeleton header".into()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn limit_pieces_split_parentheses() {
        let l = text::lines("limits ( -1 2)(3 inf)").next().unwrap();
        let p: Vec<_> = limit_pieces(&l, 7)
            .iter()
            .map(|t| (t.text, t.column))
            .collect();
        assert_eq!(
            p,
            [
                ("(", 8),
                ("-1", 10),
                ("2", 13),
                (")", 14),
                ("(", 15),
                ("3", 16),
                ("inf", 18),
                (")", 21)
            ]
        );
    }

    #[test]
    fn axis_order_rejects_repeats() {
        let l = text::lines("XYX").next().unwrap();
        let t = l.tokens().next().unwrap();
        assert!(axis_order(&t).is_err());
    }
}
