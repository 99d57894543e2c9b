//! Acclaim motion files (`.amc`): parsing against a [`Skeleton`] into a
//! [`Motion`] and writing one back so that `parse_str(write(m)) == m`.
//!
//! An AMC file has a header (comments and `:` keywords), then frames: a line
//! holding only the frame number, followed by one line per bone,
//! `name v1 v2 ...`, with one value per channel of the bone. Values land in
//! the frame-major layout of [`Motion::values`] in skeleton joint and channel
//! order ([`Skeleton::channel_offsets`]), whatever order the bone lines use.
//!
//! The frame rate is not stored in AMC files, so the caller passes it;
//! [`Motion::frame_time`] is set to `1 / fps`.
//!
//! # Policy
//!
//! Accepted: LF, CRLF and CR line ends, tabs, trailing blanks; header lines
//! (blank lines, `#` comments, `:FULLY-SPECIFIED` and any other `:`
//! keyword) kept verbatim in [`Motion::amc_header`], except `:DEGREES` or
//! `:RADIANS` (any letter case), which set [`Motion::angle`]; without either
//! the angle unit is degrees. After the first frame number, `#` comment lines
//! and blank lines are skipped and not kept. Bone lines in any order; a
//! 0-DOF bone listed without values. The first frame number may be any
//! unsigned integer; a file with a header and no frames is an empty motion.
//!
//! Rejected with [`Error::Parse`] at the offending token: a non-header line
//! before the first frame number; a frame number that does not follow the
//! previous one by 1; an unknown bone name; a bone listed twice in a frame;
//! too many values (at the first extra one) or too few (at the end of the
//! line); a malformed or non-finite number; the angle unit given twice. A
//! frame lacking a bone that has DOFs (including a truncated last frame) is
//! reported at that frame's number. More frames or values than [`Limits`]
//! allow is [`Error::LimitExceeded`], checked before each frame is stored. A
//! frame rate that is not finite and positive is [`Error::InvalidArgument`].
//! Nothing is accepted with a warning.
//!
//! # Example
//!
//! ```
//! use mocap_io::{amc, asf, Limits};
//!
//! let asf_text = "\
//! :root
//!   order TX TY TZ
//! :bonedata
//!   begin
//!     name a
//!     direction 0 1 0
//!     length 1
//!     axis 0 0 0 XYZ
//!     dof rz
//!   end
//! :hierarchy
//!   begin
//!     root a
//!   end
//! ";
//! // Bone lines may come in any order within a frame.
//! let amc_text = "\
//! :FULLY-SPECIFIED
//! :DEGREES
//! 1
//! a 45
//! root 1 2 3
//! 2
//! root 1 2 4
//! a 46
//! ";
//! let skel = asf::parse_str(asf_text, &Limits::default())?;
//! let motion = amc::parse_str(amc_text, &skel, 120.0, &Limits::default())?;
//! assert_eq!(motion.frame_count(), 2);
//! assert_eq!(motion.frame(0), Some(&[1.0, 2.0, 3.0, 45.0][..]));
//! let text = amc::write(&skel, &motion)?;
//! assert_eq!(amc::parse_str(&text, &skel, 120.0, &Limits::default())?, motion);
//! # Ok::<(), mocap_io::Error>(())
//! ```

use std::collections::BTreeMap;
use std::path::Path;

use crate::error::{Error, Format, Limits, Result};
use crate::model::{AngleUnit, Motion, Skeleton};
use crate::text::{self, Line, Token};

const F: Format = Format::Amc;

/// Reads and parses an AMC file for `skeleton` at `fps` frames per second.
/// At most `limits.max_bytes` are read; errors carry the path.
pub fn read(path: &Path, skeleton: &Skeleton, fps: f64, limits: &Limits) -> Result<Motion> {
    let bytes = crate::asf::read_limited(path, limits)?;
    let text = text::decode_utf8(&bytes, F).map_err(|e| e.with_path(path))?;
    parse_str(text, skeleton, fps, limits).map_err(|e| e.with_path(path))
}

fn err(tok: &Token<'_>, message: impl Into<String>) -> Error {
    text::token_error(F, tok, message)
}

/// Column just past the last non-blank character of a line.
fn end_column(line: &Line<'_>) -> usize {
    line.text.trim_end().chars().count() + 1
}

fn check_fps(fps: f64) -> Result<()> {
    if fps.is_finite() && fps > 0.0 {
        Ok(())
    } else {
        Err(Error::InvalidArgument(format!(
            "frame rate {fps} is not finite and positive"
        )))
    }
}

/// The angle unit a header keyword names, if it is `:DEGREES`/`:RADIANS`.
fn angle_keyword(word: &str) -> Option<AngleUnit> {
    if word.eq_ignore_ascii_case(":DEGREES") {
        Some(AngleUnit::Degrees)
    } else if word.eq_ignore_ascii_case(":RADIANS") {
        Some(AngleUnit::Radians)
    } else {
        None
    }
}

/// The frame being filled: its number, where the number was, which joints
/// have been given.
struct Frame<'a> {
    number: u64,
    at: Token<'a>,
    seen: Vec<bool>,
    values: Vec<f64>,
}

/// Parses AMC text for `skeleton` at `fps` frames per second.
pub fn parse_str(text: &str, skeleton: &Skeleton, fps: f64, limits: &Limits) -> Result<Motion> {
    check_fps(fps)?;
    skeleton.validate()?;
    let channels = skeleton.channel_count();
    Limits::check("channels", channels, limits.max_channels)?;
    let offsets = skeleton.channel_offsets();
    let names: BTreeMap<&str, usize> = skeleton
        .joints
        .iter()
        .enumerate()
        .map(|(i, j)| (j.name.as_str(), i))
        .collect();

    let mut motion = Motion::new(channels, fps, AngleUnit::Degrees);
    let mut angle_at: Option<usize> = None;
    let mut frame: Option<Frame<'_>> = None;
    let mut frames = 0usize;

    for line in text::lines(text) {
        let mut toks = line.tokens().peekable();
        let Some(first) = toks.next() else {
            if frame.is_none() {
                motion.amc_header.push(line.text.to_string());
            }
            continue;
        };
        if first.text.starts_with('#') {
            if frame.is_none() {
                motion.amc_header.push(line.text.to_string());
            }
            continue;
        }
        if frame.is_none() && first.text.starts_with(':') {
            match angle_keyword(first.text) {
                Some(unit) => {
                    if let Some(l) = angle_at {
                        return Err(err(&first, format!("angle unit already given at line {l}")));
                    }
                    if let Some(extra) = toks.next() {
                        return Err(err(&extra, format!("unexpected `{}`", extra.text)));
                    }
                    angle_at = Some(line.number);
                    motion.angle = unit;
                }
                None => motion.amc_header.push(line.text.to_string()),
            }
            continue;
        }
        let is_number_line = toks.peek().is_none()
            && !first.text.is_empty()
            && first.text.bytes().all(|b| b.is_ascii_digit());
        if is_number_line {
            let number: u64 = first.text.parse().map_err(|_| {
                err(
                    &first,
                    format!("frame number `{}` is too large", first.text),
                )
            })?;
            match frame.take() {
                Some(done) => {
                    let expected = done.number.checked_add(1);
                    finish_frame(done, skeleton, &mut motion)?;
                    if expected != Some(number) {
                        return Err(err(
                            &first,
                            format!(
                                "frame number {number} does not follow the previous frame {}",
                                number_text(expected)
                            ),
                        ));
                    }
                }
                None => motion.first_frame_number = number,
            }
            // Check before storing anything of this frame.
            Limits::check("frames", frames + 1, limits.max_frames)?;
            let values = (frames + 1).saturating_mul(channels);
            Limits::check("channel values", values, limits.max_values)?;
            frames += 1;
            frame = Some(Frame {
                number,
                at: first,
                seen: vec![false; skeleton.joints.len()],
                values: vec![0.0; channels],
            });
            continue;
        }
        let Some(cur) = frame.as_mut() else {
            return Err(err(
                &first,
                format!(
                    "expected a frame number before bone data, found `{}`",
                    first.text
                ),
            ));
        };
        let Some(&j) = names.get(first.text) else {
            return Err(err(&first, format!("unknown bone `{}`", first.text)));
        };
        match cur.seen.get_mut(j) {
            Some(s) if *s => {
                return Err(err(
                    &first,
                    format!("bone `{}` listed twice in frame {}", first.text, cur.number),
                ))
            }
            Some(s) => *s = true,
            None => {}
        }
        let n = skeleton.joints.get(j).map_or(0, |jt| jt.channels.len());
        let base = offsets.get(j).copied().unwrap_or(0);
        let mut k = 0usize;
        for t in toks {
            if k == n {
                return Err(err(
                    &t,
                    format!(
                        "bone `{}` takes {n} value(s); extra value `{}`",
                        first.text, t.text
                    ),
                ));
            }
            let v = text::parse_f64(F, &t)?;
            if let Some(slot) = cur.values.get_mut(base + k) {
                *slot = v;
            }
            k += 1;
        }
        if k < n {
            return Err(text::parse_error(
                F,
                line.number,
                end_column(&line),
                format!("bone `{}` takes {n} value(s), found {k}", first.text),
            ));
        }
    }
    if let Some(done) = frame {
        finish_frame(done, skeleton, &mut motion)?;
    }
    Ok(motion)
}

fn number_text(n: Option<u64>) -> String {
    match n {
        Some(next) => format!("(expected {next})"),
        None => "(the previous number is the largest possible)".into(),
    }
}

/// Checks every joint with channels was given, then stores the frame.
fn finish_frame(frame: Frame<'_>, skeleton: &Skeleton, motion: &mut Motion) -> Result<()> {
    for (j, seen) in skeleton.joints.iter().zip(&frame.seen) {
        if !*seen && !j.channels.is_empty() {
            return Err(err(
                &frame.at,
                format!("frame {} has no values for bone `{}`", frame.number, j.name),
            ));
        }
    }
    motion.values.extend_from_slice(&frame.values);
    Ok(())
}

/// Writes a motion as AMC text (LF line ends): the header lines verbatim,
/// the angle unit keyword, then every frame with its bones in skeleton joint
/// order (0-DOF joints omitted). Numbers use the shortest text that reads
/// back to the same `f64`.
///
/// Errors: [`Error::Mismatch`] when the motion does not fit the skeleton;
/// [`Error::InvalidArgument`] for a non-finite value, a header line that
/// would not read back as a header line (it must be blank or start with `#`
/// or `:`, must not be an angle keyword, and must hold no line break), a
/// joint name with channels that is empty, contains blanks or starts with
/// `#`, frame numbers past `u64::MAX`, or a motion without values (no
/// frames, or no channels) whose first frame number is not the default 1
/// (the file would have no frame to carry it). The frame rate is not
/// written.
pub fn write(skeleton: &Skeleton, motion: &Motion) -> Result<String> {
    motion.check_fits(skeleton)?;
    skeleton.validate()?;
    let channels = motion.channels;
    let frames = motion.values.len().checked_div(channels).unwrap_or(0);
    if frames * channels != motion.values.len() {
        return Err(Error::Mismatch(format!(
            "{} values are not a whole number of {channels}-value frames",
            motion.values.len()
        )));
    }
    for h in &motion.amc_header {
        let t = h.trim_start();
        let first = t.split_whitespace().next().unwrap_or("");
        let ok = !h.contains(['\n', '\r'])
            && (t.is_empty() || t.starts_with('#') || t.starts_with(':'))
            && angle_keyword(first).is_none();
        if !ok {
            return Err(Error::InvalidArgument(format!(
                "AMC header line `{h}` would not read back as a header line"
            )));
        }
    }
    let listed: Vec<(usize, &str, usize)> = skeleton
        .joints
        .iter()
        .zip(skeleton.channel_offsets())
        .filter(|(j, _)| !j.channels.is_empty())
        .map(|(j, o)| (o, j.name.as_str(), j.channels.len()))
        .collect();
    for (_, name, _) in &listed {
        if name.is_empty() || name.starts_with('#') || name.contains(char::is_whitespace) {
            return Err(Error::InvalidArgument(format!(
                "joint name `{name}` cannot be written to AMC"
            )));
        }
    }
    if let Some(i) = motion.values.iter().position(|v| !v.is_finite()) {
        return Err(Error::InvalidArgument(format!(
            "value {} of frame {} is not finite",
            i % channels.max(1),
            i / channels.max(1)
        )));
    }
    if motion.values.is_empty() && motion.first_frame_number != 1 {
        return Err(Error::InvalidArgument(format!(
            "a motion without values cannot record first frame number {}",
            motion.first_frame_number
        )));
    }
    if frames > 0 {
        let last = u64::try_from(frames - 1)
            .ok()
            .and_then(|n| motion.first_frame_number.checked_add(n));
        if last.is_none() {
            return Err(Error::InvalidArgument(
                "frame numbers would exceed u64::MAX".into(),
            ));
        }
    }

    let mut out = String::with_capacity(motion.values.len().saturating_mul(10).min(1 << 28));
    for h in &motion.amc_header {
        out.push_str(h);
        out.push('\n');
    }
    out.push_str(match motion.angle {
        AngleUnit::Degrees => ":DEGREES\n",
        AngleUnit::Radians => ":RADIANS\n",
    });
    let mut number = motion.first_frame_number;
    for f in 0..frames {
        out.push_str(&number.to_string());
        out.push('\n');
        number = number.wrapping_add(1);
        let Some(values) = motion.frame(f) else { break };
        for &(offset, name, n) in &listed {
            out.push_str(name);
            for v in values.get(offset..offset + n).unwrap_or_default() {
                out.push(' ');
                out.push_str(&text::fmt_f64(*v));
            }
            out.push('\n');
        }
    }
    Ok(out)
}
