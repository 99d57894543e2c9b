//! Biovision hierarchy (`.bvh`) reading and writing.
//!
//! A BVH file is a `HIERARCHY` section (one `ROOT` with nested `JOINT`s and
//! `End Site`s, each with an `OFFSET` and the joints with `CHANNELS`) followed
//! by a `MOTION` section (`Frames:`, `Frame Time:` and one line of channel
//! values per frame). It maps onto the shared model as follows:
//!
//! - [`Skeleton`]: `convention` [`Convention::Bvh`], `units` the default
//!   (BVH states no length unit), no name, no ASF data. Joints are in
//!   depth-first pre-order as they appear in the file (root = 0); `offset` is
//!   the `OFFSET`, `channels` the `CHANNELS` in listed order, `axis` identity
//!   and `tip` the `End Site` offset.
//! - [`Motion`]: `fps = 1 / frame_time`, `frame_time` exactly as read,
//!   angles in degrees, `channels` the total channel count and `values`
//!   frame-major in joint order.
//!
//! # Accepted syntax
//!
//! Keywords and channel names match ASCII case-insensitively. Tokens may be
//! separated by any blanks; LF, CRLF and lone CR line ends may be mixed;
//! blank lines are skipped anywhere and a leading byte-order mark is
//! ignored. The hierarchy is read as a token stream, so braces may share a
//! line with keywords (`ROOT Hips {`, `End Site { OFFSET 0 0 1 }`). A joint
//! name is the rest of its line up to a `{` token, trimmed; it may contain
//! blanks and `:`. `OFFSET` and `CHANNELS` (0 to 6 distinct channels in any
//! order, on any joint) are both required, in either order, before the
//! joint's first child or `End Site`. In the motion section each frame is
//! exactly one line.
//!
//! # Policies
//!
//! - More data lines than `Frames:` declares: the declared count is kept;
//!   the surplus lines must still be well-formed frame lines, and one
//!   [`Warning`] names how many were ignored and where they start.
//! - Fewer data lines than declared: a parse error at the end of the file.
//! - A frame line with the wrong number of values: a parse error at the first
//!   extra value, or at the end of a short line.
//! - `Frames: 0`: accepted, giving an empty motion.
//! - A second `ROOT` after the first one closes: [`Error::Unsupported`].
//! - A joint with several `End Site`s keeps the first one and warns. An
//!   `End Site` on a joint that also has child joints is dropped with a
//!   warning: [`write()`] cannot express such a tip (see below), and dropping it
//!   on input keeps `parse(write(x)) == x`.
//! - Duplicate joint names, repeated channels within a joint, a
//!   non-positive `Frame Time` and non-finite numbers are parse errors.
//! - Frames declared with no channels at all cannot be represented by
//!   [`Motion`] (its frame count is `values / channels`):
//!   [`Error::Unsupported`].
//! - [`Limits`]: `max_joints` and `max_channels` are checked while the
//!   hierarchy is read; the declared frame count is checked against
//!   `max_frames`, and frames x channels against `max_values`, before any
//!   storage for values is reserved. The reservation is further capped by
//!   what the remaining text could hold, so a short file declaring many
//!   frames allocates little before it is found truncated.
//!
//! # Writing
//!
//! [`write()`] emits the standard layout (tab indentation, canonical channel
//! names, LF line ends). It accepts joints in any parent-before-child order:
//! the hierarchy is written depth-first from the root, visiting children in
//! joint-index order, and each frame's values follow that written joint
//! order. A tip is written as an `End Site` only on a joint without children;
//! a tip on a joint with children has no place in BVH and is dropped. Fields
//! BVH cannot hold (skeleton name, units, ASF data, the AMC frame number and
//! header) are not written; a non-identity joint `axis` is rejected.
//! Numbers are written with [`fmt_f64`], so reading
//! the output back gives bit-identical values.
//!
//! # Example
//!
//! ```
//! use mocap_io::{bvh, Limits};
//!
//! let text = "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  CHANNELS 6 Xposition Yposition \
//!             Zposition Zrotation Xrotation Yrotation\n  JOINT Spine\n  {\n    OFFSET 0 5 0\n    \
//!             CHANNELS 3 Zrotation Xrotation Yrotation\n    End Site\n    {\n      OFFSET 0 4 0\n    \
//!             }\n  }\n}\nMOTION\nFrames: 2\nFrame Time: .0333333\n\
//!             0 90 0 0 0 0 10 0 0\n1 90 0 0 0 0 20 0 0\n";
//! let parsed = bvh::parse_str(text, &Limits::default())?;
//! assert_eq!(parsed.skeleton.joints.len(), 2);
//! assert_eq!(parsed.motion.channels, 9);
//! assert_eq!(parsed.motion.frame_count(), 2);
//! assert!(parsed.warnings.is_empty());
//!
//! let written = bvh::write(&parsed.skeleton, &parsed.motion)?;
//! let again = bvh::parse_str(&written, &Limits::default())?;
//! assert_eq!(again.skeleton, parsed.skeleton);
//! assert_eq!(again.motion, parsed.motion);
//! # Ok::<(), mocap_io::Error>(())
//! ```

use std::collections::BTreeSet;
use std::path::Path;

use glam::{DQuat, DVec3};

use crate::error::{Error, Format, Limits, Result, Warning};
use crate::model::{AngleUnit, Axis, Channel, Convention, Joint, Motion, Skeleton, Units};
use crate::text::{self, fmt_f64, Line, Token};

const FORMAT: Format = Format::Bvh;

/// Most channels a BVH joint can have (three translations, three rotations).
const MAX_JOINT_CHANNELS: usize = 6;

/// Canonical BVH channel names.
const CHANNEL_NAMES: [(&str, Channel); 6] = [
    ("Xposition", Channel::Translation(Axis::X)),
    ("Yposition", Channel::Translation(Axis::Y)),
    ("Zposition", Channel::Translation(Axis::Z)),
    ("Xrotation", Channel::Rotation(Axis::X)),
    ("Yrotation", Channel::Rotation(Axis::Y)),
    ("Zrotation", Channel::Rotation(Axis::Z)),
];

/// A parsed BVH file.
#[derive(Debug, Clone, PartialEq)]
pub struct Bvh {
    /// The hierarchy.
    pub skeleton: Skeleton,
    /// The motion section.
    pub motion: Motion,
    /// Oddities the parser accepted (see the module policies).
    pub warnings: Vec<Warning>,
}

/// Reads and parses a BVH file, refusing files larger than
/// `limits.max_bytes`. Parse and I/O errors carry the path.
pub fn read(path: impl AsRef<Path>, limits: &Limits) -> Result<Bvh> {
    let path = path.as_ref();
    let bytes = crate::asf::read_limited(path, limits)?;
    let text = text::decode_utf8(&bytes, FORMAT).map_err(|e| e.with_path(path))?;
    parse_str(text, limits).map_err(|e| e.with_path(path))
}

/// Parses BVH text.
pub fn parse_str(text: &str, limits: &Limits) -> Result<Bvh> {
    let mut sc = Scanner::new(text);
    let mut warnings = Vec::new();
    let joints = parse_hierarchy(&mut sc, limits, &mut warnings)?;
    let channels = joints.iter().map(|j| j.channels.len()).sum();
    let motion = parse_motion(&mut sc, text.len(), channels, limits, &mut warnings)?;
    let skeleton = Skeleton {
        name: None,
        convention: Convention::Bvh,
        units: Units::default(),
        joints,
        asf: None,
    };
    Ok(Bvh {
        skeleton,
        motion,
        warnings,
    })
}

/// Writes a skeleton and its motion as BVH text.
///
/// Errors: [`Error::InvalidArgument`] when the skeleton's convention is not
/// [`Convention::Bvh`], a joint name cannot be written (empty, surrounding
/// blanks, a line break or a `{` token), a joint has a non-identity axis, a
/// number is not finite or the frame time is not positive;
/// [`Error::Mismatch`] when the skeleton is structurally invalid (see
/// [`Skeleton::validate`]), repeats a channel, or the motion does not fit it.
pub fn write(skeleton: &Skeleton, motion: &Motion) -> Result<String> {
    check_writable(skeleton, motion)?;
    let joints = &skeleton.joints;
    let children = skeleton.children();
    let offsets = skeleton.channel_offsets();
    let frames = motion.frame_count();

    // Rough size: hierarchy lines plus about 10 bytes per value.
    let mut out = String::with_capacity(joints.len() * 96 + motion.values.len() * 10 + 64);
    out.push_str("HIERARCHY\n");
    let mut order = Vec::with_capacity(joints.len());
    // Iterative depth-first walk so deep chains cannot overflow the stack;
    // each entry is (joint, index of its next child to visit).
    let mut stack: Vec<(usize, usize)> = Vec::new();
    write_joint_open(&mut out, skeleton, 0, 0);
    order.push(0);
    stack.push((0, 0));
    while let Some(&(j, next)) = stack.last() {
        let depth = stack.len() - 1;
        let kids = children.get(j).map_or(&[][..], Vec::as_slice);
        if let Some(&c) = kids.get(next) {
            if let Some(top) = stack.last_mut() {
                top.1 += 1;
            }
            write_joint_open(&mut out, skeleton, c, depth + 1);
            order.push(c);
            stack.push((c, 0));
        } else {
            if kids.is_empty() {
                if let Some(tip) = joints.get(j).and_then(|jt| jt.tip) {
                    indent(&mut out, depth + 1);
                    out.push_str("End Site\n");
                    indent(&mut out, depth + 1);
                    out.push_str("{\n");
                    indent(&mut out, depth + 2);
                    push_offset(&mut out, tip);
                    indent(&mut out, depth + 1);
                    out.push_str("}\n");
                }
            }
            indent(&mut out, depth);
            out.push_str("}\n");
            stack.pop();
        }
    }

    out.push_str("MOTION\n");
    out.push_str(&format!("Frames: {frames}\n"));
    out.push_str("Frame Time: ");
    out.push_str(&fmt_f64(motion.frame_time));
    out.push('\n');
    for f in 0..frames {
        let Some(frame) = motion.frame(f) else {
            break;
        };
        let mut first = true;
        for &j in &order {
            let (Some(&start), Some(joint)) = (offsets.get(j), joints.get(j)) else {
                continue;
            };
            let Some(vals) = frame.get(start..start + joint.channels.len()) else {
                continue;
            };
            for &v in vals {
                if !first {
                    out.push(' ');
                }
                first = false;
                out.push_str(&fmt_f64(v));
            }
        }
        out.push('\n');
    }
    Ok(out)
}

// ---------------------------------------------------------------------------
// Reading

/// Hands out tokens across lines for the hierarchy, and whole lines for the
/// motion section.
struct Scanner<'a> {
    lines: Box<dyn Iterator<Item = Line<'a>> + 'a>,
    /// The line the buffered tokens came from.
    line: Option<Line<'a>>,
    toks: Vec<Token<'a>>,
    pos: usize,
    /// Last line taken from `lines`, for end-of-file positions.
    last: Option<Line<'a>>,
    ends_with_newline: bool,
}

impl<'a> Scanner<'a> {
    fn new(text: &'a str) -> Self {
        Scanner {
            lines: Box::new(text::lines(text)),
            line: None,
            toks: Vec::new(),
            pos: 0,
            last: None,
            ends_with_newline: text.ends_with(['\n', '\r']),
        }
    }

    fn next_line(&mut self) -> Option<Line<'a>> {
        let l = self.lines.next();
        if l.is_some() {
            self.last = l;
        }
        l
    }

    fn next_nonblank_line(&mut self) -> Option<Line<'a>> {
        loop {
            let l = self.next_line()?;
            if !l.is_blank() {
                return Some(l);
            }
        }
    }

    fn next_token(&mut self) -> Option<Token<'a>> {
        loop {
            if let Some(t) = self.toks.get(self.pos) {
                self.pos += 1;
                return Some(*t);
            }
            let line = self.next_line()?;
            self.toks.clear();
            self.toks.extend(line.tokens());
            self.pos = 0;
            self.line = Some(line);
        }
    }

    /// The next token when it is on the current line.
    fn token_on_line(&mut self) -> Option<Token<'a>> {
        let t = self.toks.get(self.pos).copied();
        if t.is_some() {
            self.pos += 1;
        }
        t
    }

    /// The rest of the current line up to a `{` token, trimmed, and the
    /// position of its first character; `None` when nothing is left.
    fn name(&mut self) -> Option<(&'a str, Token<'a>)> {
        let line = self.line?;
        let rest = self.toks.get(self.pos..)?;
        let k = rest
            .iter()
            .position(|t| t.text == "{")
            .unwrap_or(rest.len());
        let first = *rest.first()?;
        let last = *rest.get(k.checked_sub(1)?)?;
        let start = byte_offset(line.text, first.text);
        let end = byte_offset(line.text, last.text) + last.text.len();
        self.pos += k;
        line.text.get(start..end).map(|s| (s, first))
    }

    /// Line and column just past the end of the text.
    fn eof_position(&self) -> (usize, usize) {
        match self.last {
            None => (1, 1),
            Some(l) if self.ends_with_newline => (l.number + 1, 1),
            Some(l) => (l.number, l.text.chars().count() + 1),
        }
    }

    fn eof_error(&self, message: impl Into<String>) -> Error {
        let (line, column) = self.eof_position();
        text::parse_error(FORMAT, line, column, message)
    }

    fn expect(&mut self, what: &str) -> Result<Token<'a>> {
        match self.next_token() {
            Some(t) => Ok(t),
            None => Err(self.eof_error(format!("unexpected end of file, expected {what}"))),
        }
    }
}

/// Byte offset of `part` within `whole`; `part` is a subslice of `whole`.
fn byte_offset(whole: &str, part: &str) -> usize {
    (part.as_ptr() as usize).wrapping_sub(whole.as_ptr() as usize)
}

fn is_kw(t: &Token<'_>, kw: &str) -> bool {
    t.text.eq_ignore_ascii_case(kw)
}

fn err_at(t: &Token<'_>, message: impl Into<String>) -> Error {
    text::token_error(FORMAT, t, message)
}

fn warn(warnings: &mut Vec<Warning>, line: usize, message: String) {
    warnings.push(Warning {
        format: FORMAT,
        line,
        message,
    });
}

/// State of a joint whose `{` is open.
struct Open {
    joint: usize,
    line: usize,
    has_offset: bool,
    has_channels: bool,
    /// A child joint or an `End Site` was seen.
    has_block: bool,
    has_children: bool,
    end_site: Option<(DVec3, usize)>,
}

impl Open {
    fn new(joint: usize, line: usize) -> Self {
        Open {
            joint,
            line,
            has_offset: false,
            has_channels: false,
            has_block: false,
            has_children: false,
            end_site: None,
        }
    }
}

fn parse_hierarchy<'a>(
    sc: &mut Scanner<'a>,
    limits: &Limits,
    warnings: &mut Vec<Warning>,
) -> Result<Vec<Joint>> {
    let t = sc.expect("`HIERARCHY`")?;
    let first = t.text.strip_prefix('\u{feff}').unwrap_or(t.text);
    if !first.eq_ignore_ascii_case("HIERARCHY") {
        return Err(err_at(
            &t,
            format!("expected `HIERARCHY`, found `{}`", t.text),
        ));
    }
    let t = sc.expect("`ROOT`")?;
    if !is_kw(&t, "ROOT") {
        return Err(err_at(&t, format!("expected `ROOT`, found `{}`", t.text)));
    }

    let mut joints: Vec<Joint> = Vec::new();
    let mut names: BTreeSet<&'a str> = BTreeSet::new();
    let mut total_channels = 0usize;
    let mut stack: Vec<Open> = Vec::new();

    open_joint(sc, &t, None, limits, &mut joints, &mut names)?;
    stack.push(Open::new(0, t.line));

    while let Some(top) = stack.last_mut() {
        let name_of =
            |joints: &[Joint], i: usize| joints.get(i).map(|j| j.name.clone()).unwrap_or_default();
        let Some(t) = sc.next_token() else {
            return Err(sc.eof_error(format!(
                "unexpected end of file: joint `{}` (line {}) is not closed",
                name_of(&joints, top.joint),
                top.line
            )));
        };
        if is_kw(&t, "OFFSET") {
            if top.has_offset {
                return Err(err_at(&t, "second OFFSET in a joint"));
            }
            if top.has_block {
                return Err(err_at(&t, "OFFSET after a child joint or End Site"));
            }
            let v = parse_vec3(sc)?;
            if let Some(j) = joints.get_mut(top.joint) {
                j.offset = v;
            }
            top.has_offset = true;
        } else if is_kw(&t, "CHANNELS") {
            if top.has_channels {
                return Err(err_at(&t, "second CHANNELS in a joint"));
            }
            if top.has_block {
                return Err(err_at(&t, "CHANNELS after a child joint or End Site"));
            }
            let chans = parse_channels(sc, &mut total_channels, limits)?;
            if let Some(j) = joints.get_mut(top.joint) {
                j.channels = chans;
            }
            top.has_channels = true;
        } else if is_kw(&t, "JOINT") {
            require_header(top, &joints, &t)?;
            top.has_block = true;
            top.has_children = true;
            let parent = top.joint;
            let idx = open_joint(sc, &t, Some(parent), limits, &mut joints, &mut names)?;
            stack.push(Open::new(idx, t.line));
        } else if is_kw(&t, "End") {
            let site = sc.expect("`Site`")?;
            if !is_kw(&site, "Site") {
                return Err(err_at(
                    &site,
                    format!("expected `Site` after `End`, found `{}`", site.text),
                ));
            }
            require_header(top, &joints, &t)?;
            top.has_block = true;
            let tip = parse_end_site(sc)?;
            match top.end_site {
                None => top.end_site = Some((tip, t.line)),
                Some((_, first_line)) => warn(
                    warnings,
                    t.line,
                    format!(
                        "joint `{}` has more than one End Site; the first (line {first_line}) is kept",
                        name_of(&joints, top.joint)
                    ),
                ),
            }
        } else if t.text == "}" {
            require_header(top, &joints, &t)?;
            let (joint, has_children, end_site) = (top.joint, top.has_children, top.end_site);
            if let Some((tip, line)) = end_site {
                if has_children {
                    warn(
                        warnings,
                        line,
                        format!(
                            "End Site of joint `{}` dropped: the joint has child joints, \
                             and a tip is only kept on a joint without children",
                            name_of(&joints, joint)
                        ),
                    );
                } else if let Some(j) = joints.get_mut(joint) {
                    j.tip = Some(tip);
                }
            }
            stack.pop();
        } else {
            return Err(err_at(
                &t,
                format!(
                    "expected OFFSET, CHANNELS, JOINT, End Site or `}}` in joint `{}` (line {}), found `{}`",
                    name_of(&joints, top.joint),
                    top.line,
                    t.text
                ),
            ));
        }
    }

    let t = sc.expect("`MOTION`")?;
    if is_kw(&t, "ROOT") {
        return Err(Error::Unsupported {
            format: FORMAT,
            message: format!(
                "second ROOT at line {}, column {}: only single-rooted hierarchies are supported",
                t.line, t.column
            ),
        });
    }
    if !is_kw(&t, "MOTION") {
        return Err(err_at(
            &t,
            format!("expected `MOTION` after the hierarchy, found `{}`", t.text),
        ));
    }
    if let Some(extra) = sc.token_on_line() {
        return Err(err_at(
            &extra,
            format!("unexpected `{}` after `MOTION`", extra.text),
        ));
    }
    Ok(joints)
}

/// OFFSET and CHANNELS must both precede a joint's children and its end.
fn require_header(top: &Open, joints: &[Joint], t: &Token<'_>) -> Result<()> {
    let name = joints.get(top.joint).map_or("", |j| j.name.as_str());
    let missing = match (top.has_offset, top.has_channels) {
        (true, true) => return Ok(()),
        (false, true) => "OFFSET",
        (true, false) => "CHANNELS",
        (false, false) => "OFFSET and CHANNELS",
    };
    Err(err_at(
        t,
        format!(
            "joint `{name}` (line {}) has no {missing} before `{}`",
            top.line, t.text
        ),
    ))
}

/// Reads a joint name and its `{`, and appends the joint.
fn open_joint<'a>(
    sc: &mut Scanner<'a>,
    kw: &Token<'a>,
    parent: Option<usize>,
    limits: &Limits,
    joints: &mut Vec<Joint>,
    names: &mut BTreeSet<&'a str>,
) -> Result<usize> {
    let Some((name, at)) = sc.name() else {
        return Err(err_at(kw, format!("`{}` without a joint name", kw.text)));
    };
    if !names.insert(name) {
        return Err(err_at(&at, format!("duplicate joint name `{name}`")));
    }
    Limits::check("joints", joints.len() + 1, limits.max_joints)?;
    let brace = sc.expect("`{`")?;
    if brace.text != "{" {
        return Err(err_at(
            &brace,
            format!("expected `{{` after joint `{name}`, found `{}`", brace.text),
        ));
    }
    joints.push(Joint::new(name, parent, DVec3::ZERO));
    Ok(joints.len() - 1)
}

fn parse_number(sc: &mut Scanner<'_>, what: &str) -> Result<f64> {
    let t = sc.expect(what)?;
    text::parse_f64(FORMAT, &t)
}

fn parse_vec3(sc: &mut Scanner<'_>) -> Result<DVec3> {
    let x = parse_number(sc, "an OFFSET value")?;
    let y = parse_number(sc, "an OFFSET value")?;
    let z = parse_number(sc, "an OFFSET value")?;
    Ok(DVec3::new(x, y, z))
}

fn parse_channels(
    sc: &mut Scanner<'_>,
    total: &mut usize,
    limits: &Limits,
) -> Result<Vec<Channel>> {
    let t = sc.expect("a channel count")?;
    let n = match t.text.parse::<usize>() {
        Ok(n) if n <= MAX_JOINT_CHANNELS => n,
        _ => {
            return Err(err_at(
                &t,
                format!("expected a channel count from 0 to 6, found `{}`", t.text),
            ))
        }
    };
    *total += n;
    Limits::check("channels", *total, limits.max_channels)?;
    let mut chans = Vec::with_capacity(n);
    for _ in 0..n {
        let t = sc.expect("a channel name")?;
        let Some(c) = CHANNEL_NAMES
            .iter()
            .find(|(name, _)| t.text.eq_ignore_ascii_case(name))
            .map(|(_, c)| *c)
        else {
            return Err(err_at(
                &t,
                format!(
                    "expected a channel name (Xposition .. Zrotation), found `{}`",
                    t.text
                ),
            ));
        };
        if chans.contains(&c) {
            return Err(err_at(&t, format!("repeated channel `{}`", t.text)));
        }
        chans.push(c);
    }
    Ok(chans)
}

/// Parses `{ OFFSET x y z }` after `End Site`.
fn parse_end_site(sc: &mut Scanner<'_>) -> Result<DVec3> {
    let t = sc.expect("`{`")?;
    if t.text != "{" {
        return Err(err_at(
            &t,
            format!("expected `{{` after End Site, found `{}`", t.text),
        ));
    }
    let t = sc.expect("`OFFSET`")?;
    if !is_kw(&t, "OFFSET") {
        return Err(err_at(
            &t,
            format!("expected `OFFSET` in End Site, found `{}`", t.text),
        ));
    }
    let v = parse_vec3(sc)?;
    let t = sc.expect("`}`")?;
    if t.text != "}" {
        return Err(err_at(
            &t,
            format!("expected `}}` closing End Site, found `{}`", t.text),
        ));
    }
    Ok(v)
}

/// The value of a `Key: value` header line whose key is `key` (ending in
/// `:`), accepting the value glued to the key.
fn header_value<'a>(toks: &mut impl Iterator<Item = Token<'a>>, key: &str) -> Option<Token<'a>> {
    let t = toks.next()?;
    if t.text.eq_ignore_ascii_case(key) {
        return toks.next();
    }
    let head = t.text.get(..key.len())?;
    if head.eq_ignore_ascii_case(key) {
        let rest = t.text.get(key.len()..)?;
        return Some(Token {
            text: rest,
            line: t.line,
            column: t.column + key.chars().count(),
        });
    }
    None
}

fn parse_motion(
    sc: &mut Scanner<'_>,
    text_len: usize,
    channels: usize,
    limits: &Limits,
    warnings: &mut Vec<Warning>,
) -> Result<Motion> {
    // Frames: N
    let Some(line) = sc.next_nonblank_line() else {
        return Err(sc.eof_error("unexpected end of file, expected `Frames:`"));
    };
    let mut toks = line.tokens();
    let Some(t) = header_value(&mut toks, "Frames:") else {
        return Err(text::parse_error(
            FORMAT,
            line.number,
            line.first_column(),
            "expected `Frames: <count>`",
        ));
    };
    let declared: u64 = match t.text.parse::<u64>() {
        Ok(n) => n,
        // All digits but too large for u64: certainly over any limit.
        Err(_) if !t.text.is_empty() && t.text.bytes().all(|b| b.is_ascii_digit()) => u64::MAX,
        Err(_) => {
            return Err(err_at(
                &t,
                format!("expected a non-negative frame count, found `{}`", t.text),
            ))
        }
    };
    if let Some(extra) = toks.next() {
        return Err(err_at(
            &extra,
            format!("unexpected `{}` after the frame count", extra.text),
        ));
    }
    let frames = match usize::try_from(declared) {
        Ok(n) if n <= limits.max_frames => n,
        _ => {
            return Err(Error::LimitExceeded {
                what: "frames",
                limit: limits.max_frames as u64,
                found: declared,
            })
        }
    };
    let total = match frames.checked_mul(channels) {
        Some(v) => v,
        None => {
            return Err(Error::LimitExceeded {
                what: "values",
                limit: limits.max_values as u64,
                found: u64::MAX,
            })
        }
    };
    Limits::check("values", total, limits.max_values)?;
    if channels == 0 && frames > 0 {
        return Err(Error::Unsupported {
            format: FORMAT,
            message: format!(
                "{frames} frames declared at line {} but the hierarchy has no channels",
                line.number
            ),
        });
    }

    // Frame Time: t
    let Some(line) = sc.next_nonblank_line() else {
        return Err(sc.eof_error("unexpected end of file, expected `Frame Time:`"));
    };
    let mut toks = line.tokens();
    let t = match toks.next() {
        Some(w) if is_kw(&w, "Frame") => header_value(&mut toks, "Time:"),
        _ => None,
    };
    let Some(t) = t else {
        return Err(text::parse_error(
            FORMAT,
            line.number,
            line.first_column(),
            "expected `Frame Time: <seconds>`",
        ));
    };
    let frame_time = text::parse_f64(FORMAT, &t)?;
    let fps = 1.0 / frame_time;
    if !(frame_time > 0.0 && fps.is_finite()) {
        return Err(err_at(
            &t,
            format!("frame time must be positive, found `{}`", t.text),
        ));
    }
    if let Some(extra) = toks.next() {
        return Err(err_at(
            &extra,
            format!("unexpected `{}` after the frame time", extra.text),
        ));
    }

    // Frame lines. Every value takes at least two bytes of text (a digit and
    // a separator), which bounds the reservation for short hostile files.
    let mut values = Vec::new();
    values.reserve_exact(total.min(text_len / 2 + 1));
    for f in 0..frames {
        let Some(line) = sc.next_nonblank_line() else {
            return Err(sc.eof_error(format!(
                "motion truncated: {f} of {frames} declared frames present"
            )));
        };
        parse_frame_line(&line, channels, f, &mut values)?;
    }

    // Surplus lines: checked as frames, then ignored.
    let mut surplus = 0usize;
    let mut first_surplus = 0usize;
    let mut scratch = Vec::with_capacity(channels);
    while let Some(line) = sc.next_nonblank_line() {
        scratch.clear();
        parse_frame_line(&line, channels, frames + surplus, &mut scratch)?;
        if surplus == 0 {
            first_surplus = line.number;
        }
        surplus += 1;
    }
    if surplus > 0 {
        warn(
            warnings,
            first_surplus,
            format!(
                "{surplus} data line(s) after the {frames} declared frames ignored (from line {first_surplus})"
            ),
        );
    }

    let mut motion = Motion::new(channels, fps, AngleUnit::Degrees);
    motion.frame_time = frame_time;
    motion.values = values;
    Ok(motion)
}

/// Parses one frame line of exactly `channels` values onto `out`.
fn parse_frame_line(
    line: &Line<'_>,
    channels: usize,
    frame: usize,
    out: &mut Vec<f64>,
) -> Result<()> {
    let mut count = 0usize;
    let mut first_extra: Option<Token<'_>> = None;
    for t in line.tokens() {
        if count < channels {
            out.push(text::parse_f64(FORMAT, &t)?);
        } else if first_extra.is_none() {
            first_extra = Some(t);
        }
        count += 1;
    }
    if count == channels {
        return Ok(());
    }
    let message = format!(
        "frame {} has {count} values, expected {channels}",
        frame + 1
    );
    Err(match first_extra {
        Some(t) => err_at(&t, message),
        None => text::parse_error(
            FORMAT,
            line.number,
            line.text.trim_end().chars().count() + 1,
            message,
        ),
    })
}

// ---------------------------------------------------------------------------
// Writing

fn invalid(message: String) -> Error {
    Error::InvalidArgument(message)
}

fn check_writable(skeleton: &Skeleton, motion: &Motion) -> Result<()> {
    if skeleton.convention != Convention::Bvh {
        return Err(invalid(format!(
            "skeleton uses the {:?} rotation convention; BVH needs Convention::Bvh",
            skeleton.convention
        )));
    }
    skeleton.validate()?;
    for j in &skeleton.joints {
        let name = j.name.as_str();
        // The reader takes the rest of the line up to a `{` token, trimmed.
        if name.is_empty()
            || name.trim() != name
            || name.contains(['\n', '\r'])
            || name.split_whitespace().any(|t| t == "{")
        {
            return Err(invalid(format!(
                "joint name `{name}` cannot be written in BVH"
            )));
        }
        if j.channels.len() > MAX_JOINT_CHANNELS {
            return Err(Error::Mismatch(format!(
                "joint `{name}` has {} channels, BVH allows at most 6",
                j.channels.len()
            )));
        }
        for (k, c) in j.channels.iter().enumerate() {
            if j.channels.get(..k).is_some_and(|s| s.contains(c)) {
                return Err(Error::Mismatch(format!("joint `{name}` repeats a channel")));
            }
        }
        if j.axis != DQuat::IDENTITY && j.axis != -DQuat::IDENTITY {
            return Err(invalid(format!(
                "joint `{name}` has a non-identity axis, which BVH cannot express"
            )));
        }
        let tip_ok = j.tip.map_or(true, |t| t.is_finite());
        if !j.offset.is_finite() || !tip_ok {
            return Err(invalid(format!(
                "joint `{name}` has a non-finite offset or tip"
            )));
        }
    }
    let channels = skeleton.channel_count();
    if motion.channels != channels {
        return Err(Error::Mismatch(format!(
            "motion has {} channels per frame, skeleton has {channels}",
            motion.channels
        )));
    }
    let whole_frames = match channels {
        0 => motion.values.is_empty(),
        c => motion.values.len() % c == 0,
    };
    if !whole_frames {
        return Err(Error::Mismatch(format!(
            "{} values are not a whole number of {channels}-value frames",
            motion.values.len()
        )));
    }
    let ft = motion.frame_time;
    if !(ft.is_finite() && ft > 0.0 && (1.0 / ft).is_finite()) {
        return Err(invalid(format!("frame time {ft} is not a positive number")));
    }
    if let Some(i) = motion.values.iter().position(|v| !v.is_finite()) {
        return Err(invalid(format!(
            "value {i} (frame {}) is not finite",
            i / channels.max(1) + 1
        )));
    }
    Ok(())
}

fn indent(out: &mut String, depth: usize) {
    for _ in 0..depth {
        out.push('\t');
    }
}

fn push_offset(out: &mut String, v: DVec3) {
    out.push_str("OFFSET ");
    out.push_str(&fmt_f64(v.x));
    out.push(' ');
    out.push_str(&fmt_f64(v.y));
    out.push(' ');
    out.push_str(&fmt_f64(v.z));
    out.push('\n');
}

fn channel_name(c: Channel) -> &'static str {
    CHANNEL_NAMES
        .iter()
        .find(|(_, k)| *k == c)
        .map_or("", |(n, _)| n)
}

fn write_joint_open(out: &mut String, skeleton: &Skeleton, j: usize, depth: usize) {
    let Some(joint) = skeleton.joints.get(j) else {
        return;
    };
    indent(out, depth);
    out.push_str(if depth == 0 { "ROOT " } else { "JOINT " });
    out.push_str(&joint.name);
    out.push('\n');
    indent(out, depth);
    out.push_str("{\n");
    indent(out, depth + 1);
    push_offset(out, joint.offset);
    indent(out, depth + 1);
    out.push_str("CHANNELS ");
    out.push_str(&joint.channels.len().to_string());
    for c in &joint.channels {
        out.push(' ');
        out.push_str(channel_name(*c));
    }
    out.push('\n');
}
