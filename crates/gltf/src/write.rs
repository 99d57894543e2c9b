//! The `.glb` writer.

use glam::{DQuat, DVec3};
use mocap_io::rotation::euler_to_quat;
use mocap_io::{Channel, Motion, Skeleton};
use serde_json::{json, Value};

use crate::{glb, Error, Result};

/// How [`write_glb`] scales and names what it writes.
#[derive(Debug, Clone, PartialEq, Default)]
#[non_exhaustive]
pub struct WriteOptions {
    /// Centimetres per skeleton unit; `None`: the skeleton's own units (ASF
    /// `length`), else 1 (BVH files state no unit).
    pub cm_per_unit: Option<f64>,
    /// Name of the animation; `None`: `"motion"`.
    pub animation_name: Option<String>,
}

impl WriteOptions {
    /// Options with a centimetre scale.
    pub fn with_cm_per_unit(mut self, cm: Option<f64>) -> Self {
        self.cm_per_unit = cm;
        self
    }

    /// Options with an animation name.
    pub fn with_animation_name(mut self, name: Option<String>) -> Self {
        self.animation_name = name;
        self
    }
}

const ARRAY_BUFFER: u32 = 34962;
const ELEMENT_ARRAY_BUFFER: u32 = 34963;
const FLOAT: u32 = 5126;
const UNSIGNED_SHORT: u32 = 5123;
const UNSIGNED_INT: u32 = 5125;

/// Builds the binary chunk and its bufferViews/accessors.
#[derive(Default)]
struct Bin {
    data: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl Bin {
    /// Appends `bytes` as a bufferView (4-byte aligned) with one accessor on
    /// it; returns the accessor index.
    fn push(&mut self, bytes: &[u8], target: Option<u32>, mut accessor: Value) -> usize {
        while self.data.len() % 4 != 0 {
            self.data.push(0);
        }
        let mut view = json!({
            "buffer": 0,
            "byteOffset": self.data.len(),
            "byteLength": bytes.len(),
        });
        if let Some(t) = target {
            view["target"] = json!(t);
        }
        self.data.extend_from_slice(bytes);
        accessor["bufferView"] = json!(self.views.len());
        self.views.push(view);
        self.accessors.push(accessor);
        self.accessors.len() - 1
    }

    fn floats(&mut self, v: &[f32], kind: &str, target: Option<u32>, min_max: bool) -> usize {
        let n = components(kind);
        let mut bytes = Vec::with_capacity(v.len() * 4);
        for x in v {
            bytes.extend_from_slice(&x.to_le_bytes());
        }
        let mut acc = json!({
            "componentType": FLOAT,
            "count": v.len() / n,
            "type": kind,
        });
        if min_max {
            let mut lo = vec![f32::INFINITY; n];
            let mut hi = vec![f32::NEG_INFINITY; n];
            for c in v.chunks_exact(n) {
                for k in 0..n {
                    lo[k] = lo[k].min(c[k]);
                    hi[k] = hi[k].max(c[k]);
                }
            }
            acc["min"] = json!(lo);
            acc["max"] = json!(hi);
        }
        self.push(&bytes, target, acc)
    }
}

fn components(kind: &str) -> usize {
    match kind {
        "VEC3" => 3,
        "VEC4" => 4,
        "MAT4" => 16,
        _ => 1,
    }
}

/// The local rotation `C * M * C^-1` and translation of one joint at one frame.
fn local_transform(
    skel: &Skeleton,
    j: usize,
    frame: &[f64],
    off: usize,
    angle: mocap_io::AngleUnit,
) -> (DQuat, DVec3) {
    let joint = &skel.joints[j];
    let mut axes = Vec::with_capacity(3);
    let mut ang = Vec::with_capacity(3);
    let mut t = joint.offset;
    for (k, c) in joint.channels.iter().enumerate() {
        let v = frame.get(off + k).copied().unwrap_or(0.0);
        match c {
            Channel::Rotation(a) => {
                axes.push(*a);
                ang.push(angle.to_radians(v));
            }
            Channel::Translation(a) => t[a.index()] = v,
        }
    }
    let m = euler_to_quat(&axes, &ang, skel.convention);
    (joint.axis * m * joint.axis.inverse(), t)
}

fn f32s(v: DVec3, scale: f64) -> [f32; 3] {
    [
        (v.x * scale) as f32,
        (v.y * scale) as f32,
        (v.z * scale) as f32,
    ]
}

/// Writes a skeleton and its motion as binary glTF (see the crate docs for
/// the layout). Fails on an invalid skeleton, a motion that does not fit it,
/// no frames, or non-finite values.
pub fn write_glb(skel: &Skeleton, motion: &Motion, opts: &WriteOptions) -> Result<Vec<u8>> {
    skel.validate()
        .map_err(|e| Error::InvalidInput(e.to_string()))?;
    motion
        .check_fits(skel)
        .map_err(|e| Error::InvalidInput(e.to_string()))?;
    let frames = motion.frame_count();
    if frames == 0 {
        return Err(Error::InvalidInput("the motion has no frames".into()));
    }
    if motion.values.iter().any(|v| !v.is_finite()) {
        return Err(Error::InvalidInput(
            "the motion has non-finite values".into(),
        ));
    }
    let cm = opts
        .cm_per_unit
        .or_else(|| skel.units.cm_per_unit())
        .unwrap_or(1.0);
    if !(cm.is_finite() && cm > 0.0) {
        return Err(Error::InvalidInput(format!(
            "centimetres per unit must be positive, got {cm}"
        )));
    }
    let m_per_unit = cm / 100.0;
    let n = skel.joints.len();
    let children = skel.children();

    // Tip nodes: bone ends that no child joint starts at (leaf ends).
    let mut names: std::collections::BTreeSet<String> =
        skel.joints.iter().map(|j| j.name.clone()).collect();
    let mut tips: Vec<(usize, DVec3, String)> = Vec::new();
    for (j, joint) in skel.joints.iter().enumerate() {
        if let Some(tip) = joint.tip {
            if children[j].iter().any(|c| skel.joints[*c].offset == tip) {
                continue;
            }
            let mut name = format!("{}_end", joint.name);
            while names.contains(&name) {
                name.push('_');
            }
            names.insert(name.clone());
            tips.push((j, tip, name));
        }
    }
    let node_count = n + tips.len();

    // Rest (bind) pose: rotations identity, so world positions add up.
    let mut rest = vec![DVec3::ZERO; node_count];
    for (j, joint) in skel.joints.iter().enumerate() {
        rest[j] = joint.parent.map_or(DVec3::ZERO, |p| rest[p]) + joint.offset;
    }
    for (k, (j, tip, _)) in tips.iter().enumerate() {
        rest[n + k] = rest[*j] + *tip;
    }

    let mut nodes: Vec<Value> = Vec::with_capacity(node_count + 1);
    for (j, joint) in skel.joints.iter().enumerate() {
        let mut node = json!({ "name": joint.name });
        if joint.offset != DVec3::ZERO {
            node["translation"] = json!(f32s(joint.offset, m_per_unit));
        }
        let mut kids: Vec<usize> = children[j].clone();
        kids.extend(
            tips.iter()
                .enumerate()
                .filter(|(_, t)| t.0 == j)
                .map(|(k, _)| n + k),
        );
        if !kids.is_empty() {
            node["children"] = json!(kids);
        }
        nodes.push(node);
    }
    for (_, tip, name) in &tips {
        nodes.push(json!({ "name": name, "translation": f32s(*tip, m_per_unit) }));
    }

    let mut bin = Bin::default();

    // Skin: every node is a joint (tip nodes too, so viewers and tools keep
    // them as bones); inverse bind matrices undo the rest translations.
    let mut ibm = Vec::with_capacity(node_count * 16);
    for p in &rest {
        let t = f32s(-*p, m_per_unit);
        ibm.extend_from_slice(&[
            1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, t[0], t[1], t[2], 1.0,
        ]);
    }
    let ibm_acc = bin.floats(&ibm, "MAT4", None, false);

    // Mesh: an octahedral bone per segment from a joint to each child node.
    let mut pos: Vec<f32> = Vec::new();
    let mut jnt: Vec<u16> = Vec::new();
    let mut idx: Vec<u32> = Vec::new();
    let mut segments: Vec<(usize, usize)> = Vec::new();
    for (j, kids) in children.iter().enumerate() {
        segments.extend(kids.iter().map(|c| (j, *c)));
    }
    segments.extend(tips.iter().enumerate().map(|(k, t)| (t.0, n + k)));
    segments.sort_unstable();
    for (j, c) in segments {
        let a = rest[j] * m_per_unit;
        let b = rest[c] * m_per_unit;
        let v = b - a;
        let len = v.length();
        if len <= 1e-6 || j > u16::MAX as usize {
            continue;
        }
        let axis = v / len;
        let (u, w) = axis.any_orthonormal_pair();
        let r = (0.1 * len).min(0.03);
        let ring = a + v * 0.2;
        let base = (pos.len() / 3) as u32;
        let verts = [a, ring + u * r, ring + w * r, ring - u * r, ring - w * r, b];
        for p in verts {
            pos.extend_from_slice(&[p.x as f32, p.y as f32, p.z as f32]);
            jnt.extend_from_slice(&[j as u16, 0, 0, 0]);
        }
        let center = ring;
        for k in 0..4u32 {
            let r0 = 1 + k;
            let r1 = 1 + (k + 1) % 4;
            for tri in [[0, r1, r0], [5, r0, r1]] {
                // Counter-clockwise seen from outside, whatever the basis' handedness.
                let p = |i: u32| verts[i as usize];
                let nrm = (p(tri[1]) - p(tri[0])).cross(p(tri[2]) - p(tri[0]));
                let out = (p(tri[0]) + p(tri[1]) + p(tri[2])) / 3.0 - center;
                let tri = if nrm.dot(out) >= 0.0 {
                    tri
                } else {
                    [tri[0], tri[2], tri[1]]
                };
                idx.extend(tri.iter().map(|i| base + i));
            }
        }
    }
    let mesh_acc = if idx.is_empty() {
        None
    } else {
        let vcount = pos.len() / 3;
        let p_acc = bin.floats(&pos, "VEC3", Some(ARRAY_BUFFER), true);
        let jb: Vec<u8> = jnt.iter().flat_map(|x| x.to_le_bytes()).collect();
        let j_acc = bin.push(
            &jb,
            Some(ARRAY_BUFFER),
            json!({"componentType": UNSIGNED_SHORT, "count": vcount, "type": "VEC4"}),
        );
        let weights: Vec<f32> = (0..vcount).flat_map(|_| [1.0, 0.0, 0.0, 0.0]).collect();
        let w_acc = bin.floats(&weights, "VEC4", Some(ARRAY_BUFFER), false);
        let i_acc = if vcount <= u16::MAX as usize {
            let ib: Vec<u8> = idx.iter().flat_map(|x| (*x as u16).to_le_bytes()).collect();
            bin.push(
                &ib,
                Some(ELEMENT_ARRAY_BUFFER),
                json!({"componentType": UNSIGNED_SHORT, "count": idx.len(), "type": "SCALAR"}),
            )
        } else {
            let ib: Vec<u8> = idx.iter().flat_map(|x| x.to_le_bytes()).collect();
            bin.push(
                &ib,
                Some(ELEMENT_ARRAY_BUFFER),
                json!({"componentType": UNSIGNED_INT, "count": idx.len(), "type": "SCALAR"}),
            )
        };
        Some((p_acc, j_acc, w_acc, i_acc))
    };

    // Animation: one shared time accessor, LINEAR samplers.
    let times: Vec<f32> = (0..frames)
        .map(|f| (f as f64 * motion.frame_time) as f32)
        .collect();
    if times.windows(2).any(|w| w[1] <= w[0]) {
        return Err(Error::InvalidInput(
            "frame times are not strictly increasing in f32".into(),
        ));
    }
    let t_acc = bin.floats(&times, "SCALAR", None, true);
    let offsets = skel.channel_offsets();
    let mut samplers = Vec::new();
    let mut channels = Vec::new();
    for (j, joint) in skel.joints.iter().enumerate() {
        let rot = joint.rotation_dofs() > 0;
        let trn = joint.has_translation();
        if !rot && !trn {
            continue;
        }
        let mut q: Vec<f32> = Vec::with_capacity(if rot { frames * 4 } else { 0 });
        let mut t: Vec<f32> = Vec::with_capacity(if trn { frames * 3 } else { 0 });
        let mut prev = DQuat::IDENTITY;
        for f in 0..frames {
            let fr = motion.frame(f).unwrap_or(&[]);
            let (r, tr) = local_transform(skel, j, fr, offsets[j], motion.angle);
            if rot {
                let mut r = r.normalize();
                // One hemisphere along time: interpolation takes the short way.
                if r.dot(prev) < 0.0 {
                    r = -r;
                }
                prev = r;
                q.extend_from_slice(&[r.x as f32, r.y as f32, r.z as f32, r.w as f32]);
            }
            if trn {
                t.extend_from_slice(&f32s(tr, m_per_unit));
            }
        }
        for (path, data, kind) in [("rotation", &q, "VEC4"), ("translation", &t, "VEC3")] {
            if data.is_empty() {
                continue;
            }
            let out = bin.floats(data, kind, None, false);
            channels.push(json!({
                "sampler": samplers.len(),
                "target": { "node": j, "path": path },
            }));
            samplers.push(json!({ "input": t_acc, "output": out, "interpolation": "LINEAR" }));
        }
    }

    let joints: Vec<usize> = (0..node_count).collect();
    let mut scene_nodes = vec![0usize];
    let mut root = json!({
        "asset": { "version": "2.0", "generator": "mocap-codec (mocap-gltf)" },
        "scene": 0,
        "skins": [{
            "name": skel.name.clone().unwrap_or_else(|| "skeleton".into()),
            "inverseBindMatrices": ibm_acc,
            "joints": joints,
            "skeleton": 0,
        }],
    });
    if let Some((p, j, w, i)) = mesh_acc {
        scene_nodes.push(nodes.len());
        nodes.push(json!({ "name": "bones", "mesh": 0, "skin": 0 }));
        root["meshes"] = json!([{
            "name": "bones",
            "primitives": [{
                "attributes": { "POSITION": p, "JOINTS_0": j, "WEIGHTS_0": w },
                "indices": i,
                "material": 0,
            }],
        }]);
        root["materials"] = json!([{
            "name": "bone",
            "pbrMetallicRoughness": {
                "baseColorFactor": [0.8, 0.75, 0.65, 1.0],
                "metallicFactor": 0.0,
                "roughnessFactor": 0.7,
            },
        }]);
    }
    if !channels.is_empty() {
        root["animations"] = json!([{
            "name": opts.animation_name.clone().unwrap_or_else(|| "motion".into()),
            "channels": channels,
            "samplers": samplers,
        }]);
    }
    root["nodes"] = json!(nodes);
    root["scenes"] = json!([{ "nodes": scene_nodes }]);
    root["buffers"] = json!([{ "byteLength": bin.data.len() }]);
    root["bufferViews"] = json!(bin.views);
    root["accessors"] = json!(bin.accessors);
    let text = serde_json::to_vec(&root).map_err(|e| Error::InvalidInput(e.to_string()))?;
    Ok(glb::pack(&text, &bin.data))
}
