//! Bounds applied to untrusted input, for the codec and the stages it hands
//! bytes to.

/// Bounds a decoder applies to untrusted streams before allocating.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Limits {
    /// Largest container accepted.
    pub max_stream_bytes: u64,
    /// Largest frame count.
    pub max_frames: usize,
    /// Largest frames x channels.
    pub max_values: usize,
    /// Largest joint count of an embedded skeleton.
    pub max_joints: usize,
    /// Largest embedded skeleton text (inflated).
    pub max_skeleton_bytes: u64,
    /// Largest `S_M`.
    pub max_segment: usize,
    /// Largest stream packet.
    pub max_packet_bytes: usize,
    /// Longest outage (frames) a stream decoder conceals frame by frame;
    /// after a longer one it resumes at the new packet.
    pub max_gap_frames: usize,
    /// Limits handed to the entropy stage (its symbol count is further
    /// bounded per container by the frame and channel counts).
    pub entropy: mocap_entropy::Limits,
    /// Limits handed to the primitive database parser.
    pub primitives: mocap_primitives::Limits,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_stream_bytes: 1 << 30,
            max_frames: 10_000_000,
            max_values: 200_000_000,
            max_joints: 4096,
            max_skeleton_bytes: 16 << 20,
            max_segment: 1024,
            max_packet_bytes: 1 << 20,
            max_gap_frames: 4096,
            entropy: mocap_entropy::Limits::default(),
            primitives: mocap_primitives::Limits::default(),
        }
    }
}

impl Limits {
    /// Entropy limits of a container payload holding `values` channel
    /// values: a few symbols per value at most, plus the model tables.
    pub(crate) fn container_entropy(&self, values: usize) -> mocap_entropy::Limits {
        mocap_entropy::Limits {
            max_symbols: (values as u64).saturating_mul(4).saturating_add(1 << 16),
            ..self.entropy
        }
    }

    /// Parser limits of an embedded skeleton (at most 6 channels a joint).
    pub(crate) fn skeleton_io(&self) -> mocap_io::Limits {
        mocap_io::Limits {
            max_joints: self.max_joints,
            max_channels: self.max_joints.saturating_mul(6),
            ..mocap_io::Limits::default()
        }
    }

    /// Entropy limits of one stream packet of at most `s_m` frames.
    pub(crate) fn packet_entropy(&self, s_m: usize) -> mocap_entropy::Limits {
        mocap_entropy::Limits {
            max_symbols: 1 << 24,
            max_payload_bytes: (s_m as u64) << 16,
            ..self.entropy
        }
    }
}
