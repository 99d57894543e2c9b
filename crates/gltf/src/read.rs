//! The glTF reader: one skin's joints and one animation, to a BVH-convention
//! skeleton and motion.

use std::collections::{BTreeMap, BTreeSet};

use glam::{DMat4, DQuat, DVec3};
use gltf_json::accessor::{ComponentType, Type};
use gltf_json::animation::{Interpolation, Property};
use gltf_json::validation::Checked;
use mocap_io::rotation::quat_to_euler;
use mocap_io::{AngleUnit, Axis, Channel, Convention, Joint, Motion, Skeleton, Units};

use crate::{glb, Error, Limits, Result};

/// Which animation of the file to read.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub enum AnimationChoice {
    /// The first one.
    #[default]
    First,
    /// By index.
    Index(usize),
    /// By name.
    Name(String),
}

impl AnimationChoice {
    /// A number is an index, anything else a name.
    pub fn parse(s: &str) -> Self {
        match s.parse::<usize>() {
            Ok(i) => AnimationChoice::Index(i),
            Err(_) => AnimationChoice::Name(s.to_string()),
        }
    }
}

/// What [`read_glb`] reads and its bounds.
#[derive(Debug, Clone, PartialEq, Default)]
#[non_exhaustive]
pub struct ReadOptions {
    /// The animation to read.
    pub animation: AnimationChoice,
    /// Frame rate to resample at when the animation's keys are not on one
    /// uniform timeline; `None`: the finest key spacing found.
    pub fps: Option<f64>,
    /// Size bounds.
    pub limits: Limits,
}

impl ReadOptions {
    /// Options choosing an animation.
    pub fn with_animation(mut self, a: AnimationChoice) -> Self {
        self.animation = a;
        self
    }

    /// Options with a resampling frame rate.
    pub fn with_fps(mut self, fps: Option<f64>) -> Self {
        self.fps = fps;
        self
    }
}

/// A skeleton and motion read from glTF.
#[derive(Debug, Clone, PartialEq)]
pub struct GltfClip {
    /// BVH-convention skeleton, lengths in centimetres.
    pub skeleton: Skeleton,
    /// Its motion, angles in degrees.
    pub motion: Motion,
    /// Name of the animation read (or its index when unnamed).
    pub animation: String,
    /// Things the reader ignored.
    pub warnings: Vec<String>,
}

/// Extensions that change nothing this reader reads (meshes, materials,
/// textures).
const HARMLESS_EXTENSIONS: [&str; 4] = [
    "KHR_mesh_quantization",
    "KHR_texture_transform",
    "KHR_draco_mesh_compression",
    "KHR_texture_basisu",
];

/// Reads GLB bytes: the skeleton of the file's skin and one animation
/// ([`ReadOptions::animation`]).
///
/// The skin's joints must form one tree; nodes above its root (e.g. an
/// armature node) are folded into the root when their transform is a
/// rotation, translation and uniform scale. A joint leaf without animation
/// whose parent has no other joint child becomes that parent's end point
/// (like a BVH `End Site`). STEP and CUBICSPLINE samplers, and keys not on
/// one uniform timeline, are resampled at a uniform rate (the finest key
/// spacing, or [`ReadOptions::fps`]).
///
/// Refused with [`Error::Unsupported`]: files without a skin or with more
/// than one, animated morph target weights, scale on joints (static or
/// animated, other than 1), sparse accessors, buffer views compressed with
/// `EXT_meshopt_compression` (decompress first) and other required
/// extensions that affect nodes, accessors or animations.
pub fn read_glb(bytes: &[u8], opts: &ReadOptions) -> Result<GltfClip> {
    Limits::check("file size", bytes.len(), opts.limits.max_bytes as usize)?;
    let (json, bin) = glb::unpack(bytes)?;
    read_root(json, bin, opts, &mut |uri: &str| {
        Err(Error::Unsupported(format!(
            "external buffer `{uri}` referenced from a GLB"
        )))
    })
}

/// Reads glTF JSON text; `resolve` returns the bytes of a buffer's URI that
/// is not a `data:` URI.
pub fn read_gltf_json(
    json: &[u8],
    opts: &ReadOptions,
    resolve: &mut dyn FnMut(&str) -> Result<Vec<u8>>,
) -> Result<GltfClip> {
    Limits::check("file size", json.len(), opts.limits.max_bytes as usize)?;
    read_root(json, None, opts, resolve)
}

fn malformed<T>(m: impl Into<String>) -> Result<T> {
    Err(Error::Malformed(m.into()))
}

fn base64(s: &str) -> Result<Vec<u8>> {
    let mut out = Vec::with_capacity(s.len() / 4 * 3);
    let mut acc = 0u32;
    let mut bits = 0;
    for c in s.bytes() {
        let v = match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' => 62,
            b'/' => 63,
            b'=' => break,
            _ => return malformed("bad base64 in a data URI"),
        };
        acc = (acc << 6) | v as u32;
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
            acc &= (1 << bits) - 1;
        }
    }
    Ok(out)
}

/// One accessor's values as `f32`, `comps` per element.
struct Values {
    comps: usize,
    data: Vec<f32>,
}

impl Values {
    fn count(&self) -> usize {
        self.data.len() / self.comps
    }

    fn get(&self, i: usize) -> &[f32] {
        &self.data[i * self.comps..(i + 1) * self.comps]
    }
}

struct Doc<'a> {
    root: &'a gltf_json::Root,
    buffers: Vec<Vec<u8>>,
}

impl Doc<'_> {
    fn accessor(&self, idx: usize, want: Type, what: &str) -> Result<Values> {
        let a = self
            .root
            .accessors
            .get(idx)
            .ok_or_else(|| Error::Malformed(format!("{what}: no accessor {idx}")))?;
        let comps = match want {
            Type::Scalar => 1,
            Type::Vec3 => 3,
            Type::Vec4 => 4,
            _ => return malformed("internal: unexpected accessor type"),
        };
        match &a.type_ {
            Checked::Valid(t) if *t == want => {}
            _ => return malformed(format!("{what}: accessor {idx} has the wrong type")),
        }
        if a.sparse.is_some() {
            return Err(Error::Unsupported(format!("{what}: sparse accessor {idx}")));
        }
        let ct = match &a.component_type {
            Checked::Valid(c) => c.0,
            Checked::Invalid => return malformed(format!("accessor {idx}: bad componentType")),
        };
        let (size, float) = match ct {
            ComponentType::F32 => (4, true),
            ComponentType::I8 | ComponentType::U8 => (1, false),
            ComponentType::I16 | ComponentType::U16 => (2, false),
            ComponentType::U32 => (4, false),
        };
        if !float && (!a.normalized || ct == ComponentType::U32) {
            return Err(Error::Unsupported(format!(
                "{what}: accessor {idx} holds non-normalized integers"
            )));
        }
        let count = usize::try_from(a.count.0).unwrap_or(usize::MAX);
        let view_idx = a
            .buffer_view
            .ok_or_else(|| Error::Unsupported(format!("{what}: accessor {idx} has no bufferView")))?
            .value();
        let view =
            self.root.buffer_views.get(view_idx).ok_or_else(|| {
                Error::Malformed(format!("accessor {idx}: no bufferView {view_idx}"))
            })?;
        let buf = self
            .buffers
            .get(view.buffer.value())
            .ok_or_else(|| Error::Malformed(format!("bufferView {view_idx}: no buffer")))?;
        let v_off = view.byte_offset.map_or(0, |o| o.0);
        let v_len = view.byte_length.0;
        let v_end = v_off
            .checked_add(v_len)
            .filter(|e| *e <= buf.len() as u64)
            .ok_or_else(|| {
                Error::Malformed(format!("bufferView {view_idx} runs past its buffer"))
            })?;
        let view_bytes = &buf[v_off as usize..v_end as usize];
        let elem = size * comps;
        let stride = view.byte_stride.map_or(elem, |s| s.0);
        if stride < elem {
            return malformed(format!("bufferView {view_idx}: stride below element size"));
        }
        let a_off = usize::try_from(a.byte_offset.map_or(0, |o| o.0)).unwrap_or(usize::MAX);
        if count == 0 {
            return malformed(format!("{what}: accessor {idx} is empty"));
        }
        // Bounded by the buffer: no allocation from the count alone.
        let need = (count - 1)
            .checked_mul(stride)
            .and_then(|x| x.checked_add(elem))
            .and_then(|x| x.checked_add(a_off));
        if need.map_or(true, |n| n > view_bytes.len()) {
            return malformed(format!(
                "{what}: accessor {idx} ({count} elements) runs past its bufferView"
            ));
        }
        let mut data = Vec::with_capacity(count * comps);
        for i in 0..count {
            let e = &view_bytes[a_off + i * stride..a_off + i * stride + elem];
            for c in 0..comps {
                let b = &e[c * size..(c + 1) * size];
                let v = match ct {
                    ComponentType::F32 => f32::from_le_bytes([b[0], b[1], b[2], b[3]]),
                    ComponentType::I8 => (b[0] as i8 as f32 / 127.0).max(-1.0),
                    ComponentType::U8 => b[0] as f32 / 255.0,
                    ComponentType::I16 => {
                        (i16::from_le_bytes([b[0], b[1]]) as f32 / 32767.0).max(-1.0)
                    }
                    ComponentType::U16 => u16::from_le_bytes([b[0], b[1]]) as f32 / 65535.0,
                    ComponentType::U32 => 0.0,
                };
                if !v.is_finite() {
                    return malformed(format!("{what}: accessor {idx} holds a non-finite value"));
                }
                data.push(v);
            }
        }
        Ok(Values { comps, data })
    }
}

/// A node's static transform.
fn node_trs(n: &gltf_json::Node) -> (DVec3, DQuat, DVec3) {
    if let Some(m) = n.matrix {
        let m = DMat4::from_cols_array(&m.map(f64::from));
        let (s, r, t) = m.to_scale_rotation_translation();
        return (t, r, s);
    }
    let t = n.translation.map_or(DVec3::ZERO, |t| {
        DVec3::new(t[0].into(), t[1].into(), t[2].into())
    });
    let r = n.rotation.map_or(DQuat::IDENTITY, |q| {
        let [x, y, z, w] = q.0.map(f64::from);
        DQuat::from_xyzw(x, y, z, w)
    });
    let s = n.scale.map_or(DVec3::ONE, |s| {
        DVec3::new(s[0].into(), s[1].into(), s[2].into())
    });
    (t, r, s)
}

fn finite3(v: DVec3) -> bool {
    v.is_finite()
}

/// One animated property of a joint.
struct Track {
    times: std::rc::Rc<Vec<f64>>,
    values: Values,
    interp: Interpolation,
}

impl Track {
    /// The value at `t` (components in `out`): keys clamp at both ends.
    fn sample(&self, t: f64, rotation: bool, out: &mut [f64; 4]) {
        let times = &self.times;
        let n = times.len();
        let c = self.values.comps;
        let key = |i: usize| -> &[f32] {
            match self.interp {
                // Cubic spline keys are (in-tangent, value, out-tangent).
                Interpolation::CubicSpline => self.values.get(3 * i + 1),
                _ => self.values.get(i),
            }
        };
        let put = |out: &mut [f64; 4], v: &[f32]| {
            for k in 0..c {
                out[k] = v[k] as f64;
            }
        };
        let k = times.partition_point(|x| *x <= t);
        if k == 0 {
            return put(out, key(0));
        }
        if k >= n {
            return put(out, key(n - 1));
        }
        let i = k - 1;
        let (t0, t1) = (times[i], times[i + 1]);
        let u = ((t - t0) / (t1 - t0)).clamp(0.0, 1.0);
        if u == 0.0 || self.interp == Interpolation::Step {
            return put(out, key(i));
        }
        match self.interp {
            Interpolation::Linear if rotation => {
                let q = |v: &[f32]| {
                    DQuat::from_xyzw(v[0] as f64, v[1] as f64, v[2] as f64, v[3] as f64).normalize()
                };
                let r = q(key(i)).slerp(q(key(i + 1)), u);
                *out = [r.x, r.y, r.z, r.w];
            }
            Interpolation::CubicSpline => {
                let d = t1 - t0;
                let (s2, s3) = (u * u, u * u * u);
                let v0 = self.values.get(3 * i + 1);
                let b0 = self.values.get(3 * i + 2);
                let v1 = self.values.get(3 * (i + 1) + 1);
                let a1 = self.values.get(3 * (i + 1));
                for k in 0..c {
                    out[k] = (2.0 * s3 - 3.0 * s2 + 1.0) * v0[k] as f64
                        + d * (s3 - 2.0 * s2 + u) * b0[k] as f64
                        + (-2.0 * s3 + 3.0 * s2) * v1[k] as f64
                        + d * (s3 - s2) * a1[k] as f64;
                }
            }
            _ => {
                let (a, b) = (key(i), key(i + 1));
                for k in 0..c {
                    out[k] = a[k] as f64 + (b[k] as f64 - a[k] as f64) * u;
                }
            }
        }
    }
}

fn read_root(
    json: &[u8],
    bin: Option<&[u8]>,
    opts: &ReadOptions,
    resolve: &mut dyn FnMut(&str) -> Result<Vec<u8>>,
) -> Result<GltfClip> {
    let limits = &opts.limits;
    let root = gltf_json::Root::from_slice(json).map_err(|e| Error::Malformed(e.to_string()))?;
    for e in &root.extensions_required {
        if !HARMLESS_EXTENSIONS.contains(&e.as_str()) && !e.starts_with("KHR_materials_") {
            let hint = if e == "EXT_meshopt_compression" {
                " (decompress the file first)"
            } else {
                ""
            };
            return Err(Error::Unsupported(format!("required extension {e}{hint}")));
        }
    }
    Limits::check("node count", root.nodes.len(), limits.max_nodes)?;
    let mut warnings = Vec::new();

    let mut buffers = Vec::with_capacity(root.buffers.len().min(64));
    let mut bin = bin;
    for (i, b) in root.buffers.iter().enumerate() {
        let data = match b.uri.as_deref() {
            None => match (i, bin.take()) {
                (0, Some(d)) => d.to_vec(),
                _ => {
                    return Err(Error::Unsupported(format!(
                        "buffer {i} has no data (a fallback buffer of a compression extension?)"
                    )))
                }
            },
            Some(uri) if uri.starts_with("data:") => match uri.split_once(";base64,") {
                Some((_, b64)) => base64(b64)?,
                None => return Err(Error::Unsupported("data URI not in base64".into())),
            },
            Some(uri) => resolve(uri)?,
        };
        if (data.len() as u64) < b.byte_length.0 {
            return malformed(format!(
                "buffer {i} holds {} bytes, byteLength says {}",
                data.len(),
                b.byte_length.0
            ));
        }
        buffers.push(data);
    }
    let doc = Doc {
        root: &root,
        buffers,
    };

    // Scene graph: one parent per node, no cycles.
    let nn = root.nodes.len();
    let mut parent: Vec<Option<usize>> = vec![None; nn];
    for (i, n) in root.nodes.iter().enumerate() {
        for c in n.children.iter().flatten() {
            let c = c.value();
            if c >= nn || c == i {
                return malformed(format!("node {i} has a bad child {c}"));
            }
            if parent[c].replace(i).is_some() {
                return malformed(format!("node {c} has two parents"));
            }
        }
    }
    for i in 0..nn {
        let mut p = parent[i];
        let mut steps = 0;
        while let Some(q) = p {
            steps += 1;
            if steps > nn {
                return malformed("the node hierarchy has a cycle");
            }
            p = parent[q];
        }
    }

    let skin = match root.skins.as_slice() {
        [] => {
            return Err(Error::Unsupported(
                "no skin: the skeleton is read from a skin's joints".into(),
            ))
        }
        [s] => s,
        s => {
            return Err(Error::Unsupported(format!(
                "{} skins; only files with one skin are read",
                s.len()
            )))
        }
    };
    let mut is_joint = vec![false; nn];
    for j in &skin.joints {
        let j = j.value();
        if j >= nn || is_joint[j] {
            return malformed(format!("skin joint {j} is out of range or repeated"));
        }
        is_joint[j] = true;
    }
    let tops: Vec<usize> = (0..nn)
        .filter(|&i| is_joint[i] && !parent[i].is_some_and(|p| is_joint[p]))
        .collect();
    let top = match tops.as_slice() {
        [t] => *t,
        _ => {
            return Err(Error::Unsupported(format!(
                "the skin's joints form {} trees, expected one",
                tops.len()
            )))
        }
    };

    // The animation.
    let anim_idx = match &opts.animation {
        AnimationChoice::First => 0,
        AnimationChoice::Index(i) => *i,
        AnimationChoice::Name(name) => root
            .animations
            .iter()
            .position(|a| a.name.as_deref() == Some(name.as_str()))
            .ok_or_else(|| {
                let names: Vec<String> = root
                    .animations
                    .iter()
                    .enumerate()
                    .map(|(i, a)| a.name.clone().unwrap_or_else(|| i.to_string()))
                    .collect();
                Error::Unsupported(format!(
                    "no animation named `{name}` (the file has: {})",
                    names.join(", ")
                ))
            })?,
    };
    let anim = root.animations.get(anim_idx).ok_or_else(|| {
        Error::Unsupported(format!(
            "no animation {anim_idx} (the file has {})",
            root.animations.len()
        ))
    })?;
    let anim_name = anim.name.clone().unwrap_or_else(|| anim_idx.to_string());

    let mut time_cache: BTreeMap<usize, std::rc::Rc<Vec<f64>>> = BTreeMap::new();
    let mut rot_tracks: BTreeMap<usize, Track> = BTreeMap::new();
    let mut trn_tracks: BTreeMap<usize, Track> = BTreeMap::new();
    let node_name = |i: usize| {
        root.nodes[i]
            .name
            .clone()
            .unwrap_or_else(|| format!("node {i}"))
    };
    for (ci, ch) in anim.channels.iter().enumerate() {
        let node = ch.target.node.value();
        if node >= nn {
            return malformed(format!("animation channel {ci} targets no node"));
        }
        let path = match &ch.target.path {
            Checked::Valid(p) => *p,
            Checked::Invalid => return malformed(format!("animation channel {ci}: bad path")),
        };
        if path == Property::MorphTargetWeights {
            return Err(Error::Unsupported("animated morph target weights".into()));
        }
        if !is_joint[node] {
            warnings.push(format!(
                "ignored the animation of `{}`, which is not a skin joint",
                node_name(node)
            ));
            continue;
        }
        let s = anim
            .samplers
            .get(ch.sampler.value())
            .ok_or_else(|| Error::Malformed(format!("animation channel {ci}: no sampler")))?;
        let interp = match &s.interpolation {
            Checked::Valid(i) => *i,
            Checked::Invalid => return malformed(format!("channel {ci}: bad interpolation")),
        };
        let input = s.input.value();
        let times = match time_cache.get(&input) {
            Some(t) => t.clone(),
            None => {
                let v = doc.accessor(input, Type::Scalar, "animation input")?;
                let t: Vec<f64> = v.data.iter().map(|x| *x as f64).collect();
                if t.windows(2).any(|w| w[1] <= w[0]) {
                    return malformed(format!("animation input {input} is not increasing"));
                }
                let t = std::rc::Rc::new(t);
                time_cache.insert(input, t.clone());
                t
            }
        };
        let want = match path {
            Property::Rotation => Type::Vec4,
            _ => Type::Vec3,
        };
        let values = doc.accessor(s.output.value(), want, "animation output")?;
        let per_key = if interp == Interpolation::CubicSpline {
            3
        } else {
            1
        };
        if values.count() != times.len() * per_key {
            return malformed(format!(
                "channel {ci}: {} output values for {} keys",
                values.count(),
                times.len()
            ));
        }
        let track = Track {
            times,
            values,
            interp,
        };
        let slot = match path {
            Property::Rotation => &mut rot_tracks,
            Property::Translation => &mut trn_tracks,
            _ => {
                if track.values.data.iter().any(|s| (s - 1.0).abs() > 1e-5) {
                    return Err(Error::Unsupported(format!(
                        "scale animation on joint `{}`",
                        node_name(node)
                    )));
                }
                continue;
            }
        };
        if slot.insert(node, track).is_some() {
            return malformed(format!(
                "two channels animate the same property of `{}`",
                node_name(node)
            ));
        }
    }

    // Joint order: depth first from the top, children as listed.
    let joint_kids = |i: usize| -> Vec<usize> {
        root.nodes[i]
            .children
            .iter()
            .flatten()
            .map(|c| c.value())
            .filter(|c| is_joint[*c])
            .collect()
    };
    let is_tip = |i: usize| -> bool {
        i != top
            && root.nodes[i].children.as_ref().map_or(true, Vec::is_empty)
            && !rot_tracks.contains_key(&i)
            && !trn_tracks.contains_key(&i)
            && parent[i].is_some_and(|p| joint_kids(p).len() == 1)
    };
    let mut order = Vec::new();
    let mut stack = vec![top];
    while let Some(i) = stack.pop() {
        order.push(i);
        let mut kids: Vec<usize> = joint_kids(i).into_iter().filter(|c| !is_tip(*c)).collect();
        kids.reverse();
        stack.extend(kids);
    }

    // Nodes above the skeleton: folded into the root.
    let mut above = DMat4::IDENTITY;
    let mut p = parent[top];
    while let Some(q) = p {
        let (t, r, s) = node_trs(&root.nodes[q]);
        above = DMat4::from_scale_rotation_translation(s, r, t) * above;
        p = parent[q];
    }
    let (a_s, a_r, _) = above.to_scale_rotation_translation();
    let scale = a_s.x;
    if !(a_s.is_finite() && scale > 0.0)
        || (a_s.y - scale).abs() > 1e-6 * scale
        || (a_s.z - scale).abs() > 1e-6 * scale
    {
        return Err(Error::Unsupported(
            "the nodes above the skeleton scale unevenly or mirror".into(),
        ));
    }
    let a_r = a_r.normalize();
    let cm = 100.0 * scale;

    let mut index_of = vec![usize::MAX; nn];
    let mut names = BTreeSet::new();
    let mut joints: Vec<Joint> = Vec::with_capacity(order.len());
    let mut statics = Vec::with_capacity(order.len());
    const ZYX: [Axis; 3] = [Axis::Z, Axis::Y, Axis::X];
    for (k, &i) in order.iter().enumerate() {
        index_of[i] = k;
        let node = &root.nodes[i];
        let (t, r, s) = node_trs(node);
        if !(finite3(t) && finite3(s) && r.is_finite() && r.length() > 0.5) {
            return malformed(format!("node `{}` has a bad transform", node_name(i)));
        }
        if (s - DVec3::ONE).abs().max_element() > 1e-5 {
            return Err(Error::Unsupported(format!(
                "scale on joint `{}`",
                node_name(i)
            )));
        }
        let r = r.normalize();
        let mut name: String = node
            .name
            .clone()
            .unwrap_or_else(|| format!("joint{k}"))
            .chars()
            .map(|c| if c.is_whitespace() { '_' } else { c })
            .collect();
        if name.is_empty() {
            name = format!("joint{k}");
        }
        while names.contains(&name) {
            name.push('_');
        }
        names.insert(name.clone());
        let parent_k = if k == 0 {
            None
        } else {
            parent[i].map(|p| index_of[p])
        };
        let offset = if k == 0 {
            above.transform_point3(t) * 100.0
        } else {
            t * cm
        };
        let mut j = Joint::new(name, parent_k, offset);
        let animated_t = trn_tracks.contains_key(&i);
        let rotated =
            rot_tracks.contains_key(&i) || k == 0 || r.angle_between(DQuat::IDENTITY) > 1e-9;
        if k == 0 || animated_t {
            j.channels
                .extend([Axis::X, Axis::Y, Axis::Z].map(Channel::Translation));
        }
        if rotated {
            j.channels.extend(ZYX.map(Channel::Rotation));
        }
        if let Some(tip) = node
            .children
            .iter()
            .flatten()
            .map(|c| c.value())
            .find(|c| is_joint[*c] && is_tip(*c))
        {
            let (tt, _, ts) = node_trs(&root.nodes[tip]);
            if !(finite3(tt) && finite3(ts)) {
                return malformed(format!("node `{}` has a bad transform", node_name(tip)));
            }
            j.tip = Some(tt * cm);
        }
        statics.push((t, r));
        joints.push(j);
    }
    let skeleton = Skeleton {
        name: skin.name.clone(),
        convention: Convention::Bvh,
        units: Units {
            angle: AngleUnit::Degrees,
            // 2.54 units per inch: one unit is one centimetre.
            length: Some(2.54),
            mass: None,
        },
        joints,
        asf: None,
    };
    skeleton
        .validate()
        .map_err(|e| Error::Malformed(e.to_string()))?;

    // Timeline: the keys themselves when every track shares one uniform set
    // of times, else a uniform grid at the finest spacing.
    let used: Vec<&std::rc::Rc<Vec<f64>>> = order
        .iter()
        .flat_map(|i| [rot_tracks.get(i), trn_tracks.get(i)])
        .flatten()
        .map(|t| &t.times)
        .collect();
    let uniform = |t: &[f64]| -> Option<f64> {
        if t.len() < 2 {
            return None;
        }
        let dt = (t[t.len() - 1] - t[0]) / (t.len() - 1) as f64;
        let ok = t.iter().enumerate().all(|(i, x)| {
            let tol = (1e-3 * dt).max(4.0 * f32::EPSILON as f64 * x.abs());
            (x - (t[0] + i as f64 * dt)).abs() <= tol
        });
        ok.then_some(dt)
    };
    let snap = |fps: f64| {
        let r = fps.round();
        if r > 0.0 && (fps - r).abs() <= 1e-4 * fps {
            r
        } else {
            fps
        }
    };
    let shared = used
        .first()
        .filter(|f| used.iter().all(|t| t == *f))
        .map(|f| f.as_slice());
    let (sample_times, fps): (Vec<f64>, f64) = match (shared, opts.fps) {
        (Some(t), None) if uniform(t).is_some() => {
            let dt = uniform(t).unwrap_or(1.0);
            (t.to_vec(), snap(1.0 / dt))
        }
        _ => {
            let t0 = used.iter().map(|t| t[0]).fold(f64::INFINITY, f64::min);
            let t1 = used
                .iter()
                .map(|t| t[t.len() - 1])
                .fold(f64::NEG_INFINITY, f64::max);
            let fps = match opts.fps {
                Some(f) if f.is_finite() && f > 0.0 => f,
                Some(f) => return Err(Error::InvalidInput(format!("bad frame rate {f}"))),
                None => {
                    let mut best = f64::INFINITY;
                    for t in &used {
                        let mut d: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
                        if d.is_empty() {
                            continue;
                        }
                        d.sort_by(f64::total_cmp);
                        best = best.min(d[d.len() / 2]);
                    }
                    if best.is_finite() {
                        snap(1.0 / best)
                    } else {
                        30.0
                    }
                }
            };
            let span = if used.is_empty() { 0.0 } else { t1 - t0 };
            let n = (span * fps + 0.5).floor() + 1.0;
            if !(n.is_finite() && n >= 1.0) || n > limits.max_frames as f64 {
                return Err(Error::LimitExceeded {
                    what: "frame count",
                    limit: limits.max_frames as u64,
                    found: if n.is_finite() { n as u64 } else { u64::MAX },
                });
            }
            let t0 = if used.is_empty() { 0.0 } else { t0 };
            let n = n as usize;
            ((0..n).map(|k| t0 + k as f64 / fps).collect(), fps)
        }
    };
    let frames = sample_times.len();
    Limits::check("frame count", frames, limits.max_frames)?;
    let nc = skeleton.channel_count();
    Limits::check(
        "channel values",
        frames.saturating_mul(nc),
        limits.max_values,
    )?;

    let mut motion = Motion::new(nc, fps, AngleUnit::Degrees);
    motion.values = vec![0.0; frames * nc];
    let offsets = skeleton.channel_offsets();
    let mut buf = [0.0; 4];
    for (k, &i) in order.iter().enumerate() {
        let joint = &skeleton.joints[k];
        let (st, sr) = statics[k];
        let mut o = offsets[k];
        if joint.has_translation() {
            for (f, &t) in sample_times.iter().enumerate() {
                let v = match trn_tracks.get(&i) {
                    Some(tr) => {
                        tr.sample(t, false, &mut buf);
                        DVec3::new(buf[0], buf[1], buf[2])
                    }
                    None => st,
                };
                let v = if k == 0 {
                    above.transform_point3(v) * 100.0
                } else {
                    v * cm
                };
                motion.values[f * nc + o..f * nc + o + 3].copy_from_slice(&v.to_array());
            }
            o += 3;
        }
        if joint.rotation_dofs() == 3 {
            let mut prev: Option<[f64; 3]> = None;
            for (f, &t) in sample_times.iter().enumerate() {
                let q = match rot_tracks.get(&i) {
                    Some(tr) => {
                        tr.sample(t, true, &mut buf);
                        let q = DQuat::from_xyzw(buf[0], buf[1], buf[2], buf[3]);
                        if !(q.is_finite() && q.length() > 0.5) {
                            return malformed(format!(
                                "rotation of `{}` is not a unit quaternion",
                                joint.name
                            ));
                        }
                        q.normalize()
                    }
                    None => sr,
                };
                let q = if k == 0 { a_r * q } else { q };
                let mut out = [0.0; 3];
                quat_to_euler(
                    q,
                    &ZYX,
                    Convention::Bvh,
                    prev.as_ref().map(|h| &h[..]),
                    &mut out,
                );
                prev = Some(out);
                for (d, r) in motion.values[f * nc + o..f * nc + o + 3]
                    .iter_mut()
                    .zip(out)
                {
                    *d = r.to_degrees();
                }
            }
        }
    }
    Ok(GltfClip {
        skeleton,
        motion,
        animation: anim_name,
        warnings,
    })
}
