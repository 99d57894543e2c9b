//! Loss concealment measured on every shared AMC clip: error on concealed
//! joint-frames, the error jump where a gap ends and the acceleration on
//! concealed frames; every joint-frame outside the lost packets stays
//! bit-identical to batch decoding.

mod common;

use common::{
    all_shared_amc, batch_tracks, cm_per_unit, data, load_amc_file, stream_decode, stream_packets,
    Loaded, Rng,
};
use glam::DVec3;
use mocap_codec::stream::{JointStatus, Packet, PacketKind, StreamConfig};
use mocap_codec::Settings;
use mocap_io::rotation::distance;
use mocap_io::smoothness::{percentile, points_of_tracks, Q};
use mocap_io::tracks::Tracks;

/// Concealment figures of one lossy decode.
#[derive(Debug, Default, Clone, Copy)]
struct Figures {
    share: f64,
    max_d: f64,
    mean_d: f64,
    /// Largest error jump (cm) over points at a gap's end, the error taken
    /// against the batch decoding: what concealment alone adds.
    end_jump: f64,
    /// The same against the original (the smoothness metric), and what
    /// batch decoding has at the same transitions.
    end_jump_orig: f64,
    end_jump_batch: f64,
    /// p99 acceleration (cm/frame²) on frames next to concealed ones,
    /// decoded over original.
    accel_ratio: f64,
}

/// Points of frames `t - 1` and `t` of `base` with the tracks of `joints`
/// taken from `with`.
fn pose_pair(
    base: &Tracks,
    with: &Tracks,
    joints: &[usize],
    t: usize,
    cm: f64,
    skel: &mocap_io::Skeleton,
) -> Vec<Vec<DVec3>> {
    let pick = |j: usize| if joints.contains(&j) { with } else { base };
    let two = Tracks {
        frames: 2,
        fps: base.fps,
        rotations: (0..base.rotations.len())
            .map(|j| {
                pick(j).rotations[j]
                    .get(t - 1..=t)
                    .map_or_else(Vec::new, <[_]>::to_vec)
            })
            .collect(),
        translations: (0..base.translations.len())
            .map(|j| {
                pick(j).translations[j]
                    .get(t - 1..=t)
                    .map_or_else(Vec::new, <[_]>::to_vec)
            })
            .collect(),
    };
    points_of_tracks(skel, &two, cm).expect("points")
}

fn jump(a0: &[DVec3], a1: &[DVec3], b0: &[DVec3], b1: &[DVec3]) -> f64 {
    (0..a0.len())
        .map(|p| ((b1[p] - a1[p]) - (b0[p] - a0[p])).length())
        .fold(0.0, f64::max)
}

struct Clip {
    c: Loaded,
    packets: Vec<Packet>,
    reference: Tracks,
    original: Tracks,
    pts_orig: Vec<Vec<DVec3>>,
}

fn prepare(c: Loaded) -> Clip {
    prepare_with(c, 0)
}

/// [`prepare`] with redundant copies at `redundancy` times t_L (0: none).
fn prepare_with(c: Loaded, redundancy: u32) -> Clip {
    let s = Settings::stream();
    let config = StreamConfig {
        joints_per_packet: 8,
        redundancy,
        ..StreamConfig::default()
    };
    let packets = stream_packets(&c, &s, config);
    let reference = batch_tracks(&c, &s);
    let original = Tracks::from_motion(&c.skeleton, &c.motion).expect("tracks");
    let cm = cm_per_unit(&s, &c.skeleton);
    let pts_orig = points_of_tracks(&c.skeleton, &original, cm).expect("points");
    Clip {
        c,
        packets,
        reference,
        original,
        pts_orig,
    }
}

fn measure(k: &Clip, loss: f64, seed: u64) -> Figures {
    let mut rng = Rng(seed | 1);
    let kept: Vec<&Packet> = k
        .packets
        .iter()
        // Redundant copies are lost like the packets they copy.
        .filter(|p| {
            !matches!(p.kind, PacketKind::Segment | PacketKind::Redundant) || rng.unit() >= loss
        })
        .collect();
    let d = stream_decode(&kept);
    assert_eq!(d.tracks.frames, k.c.motion.frame_count(), "{}", k.c.name);
    let (mut affected, mut total, mut worst, mut sum) = (0usize, 0usize, 0.0f64, 0.0f64);
    for (j, track) in d.tracks.rotations.iter().enumerate() {
        for (f, q) in track.iter().enumerate() {
            total += 1;
            if d.status[f][j] == JointStatus::Decoded {
                assert_eq!(
                    *q, k.reference.rotations[j][f],
                    "{}: joint {j} frame {f} marked decoded differs from batch decoding",
                    k.c.name
                );
            } else {
                affected += 1;
                let e = distance(*q, k.original.rotations[j][f]);
                worst = worst.max(e);
                sum += e;
            }
        }
    }
    for (j, track) in d.tracks.translations.iter().enumerate() {
        for (f, v) in track.iter().enumerate() {
            if d.status[f][j] == JointStatus::Decoded {
                assert_eq!(*v, k.reference.translations[j][f], "{}", k.c.name);
            }
        }
    }
    let cm = cm_per_unit(&Settings::default(), &k.c.skeleton);
    let pts = points_of_tracks(&k.c.skeleton, &d.tracks, cm).expect("points");
    let concealed = |f: usize| d.status[f].contains(&JointStatus::Concealed);
    let mut fig = Figures {
        share: affected as f64 / total.max(1) as f64,
        max_d: worst,
        mean_d: sum / affected.max(1) as f64,
        ..Figures::default()
    };
    for t in 1..pts.len() {
        let ended: Vec<usize> = (0..d.status[t].len())
            .filter(|&j| {
                d.status[t - 1][j] == JointStatus::Concealed
                    && d.status[t][j] != JointStatus::Concealed
            })
            .collect();
        if ended.is_empty() {
            continue;
        }
        // Only the joints whose gap ends here move away from the original,
        // so the jump is what joining the decoded motion costs (not the
        // seams of other joints decoded on both sides).
        let (lossy, plain) = (
            pose_pair(&k.original, &d.tracks, &ended, t, cm, &k.c.skeleton),
            pose_pair(&k.original, &k.reference, &ended, t, cm, &k.c.skeleton),
        );
        let orig = pose_pair(&k.original, &k.original, &[], t, cm, &k.c.skeleton);
        fig.end_jump = fig
            .end_jump
            .max(jump(&orig[0], &orig[1], &lossy[0], &lossy[1]));
        fig.end_jump_batch = fig
            .end_jump_batch
            .max(jump(&orig[0], &orig[1], &plain[0], &plain[1]));
        fig.end_jump_orig = fig.end_jump_orig.max(jump(
            &k.pts_orig[t - 1],
            &k.pts_orig[t],
            &pts[t - 1],
            &pts[t],
        ));
    }
    let (mut acc_o, mut acc_d) = (Vec::new(), Vec::new());
    for t in 1..pts.len().saturating_sub(1) {
        if (t - 1..=t + 1).any(concealed) {
            let acc =
                |p: &[Vec<DVec3>], i: usize| (p[t + 1][i] - 2.0 * p[t][i] + p[t - 1][i]).length();
            for i in 0..pts[t].len() {
                acc_o.push(acc(&k.pts_orig, i));
                acc_d.push(acc(&pts, i));
            }
        }
    }
    let po = percentile(&mut acc_o, Q);
    fig.accel_ratio = if po > 0.0 {
        percentile(&mut acc_d, Q) / po
    } else {
        0.0
    };
    fig
}

/// Seeds per clip and loss rate: a clip loses only a few packets per run.
const SEEDS: u64 = 4;

/// The figures over [`SEEDS`] runs: shares and mean d averaged, the rest
/// the largest.
fn runs(k: &Clip, loss: f64) -> Figures {
    let mut all = Figures::default();
    for s in 0..SEEDS {
        let mut rng = Rng(0x9E37_79B9_7F4A_7C15u64.wrapping_mul(s + 1) ^ (loss * 1e4) as u64);
        let f = measure(k, loss, rng.next());
        all.share += f.share / SEEDS as f64;
        all.mean_d += f.mean_d * f.share / SEEDS as f64;
        all.max_d = all.max_d.max(f.max_d);
        all.end_jump = all.end_jump.max(f.end_jump);
        all.end_jump_orig = all.end_jump_orig.max(f.end_jump_orig);
        all.end_jump_batch = all.end_jump_batch.max(f.end_jump_batch);
        all.accel_ratio = all.accel_ratio.max(f.accel_ratio);
    }
    all.mean_d /= all.share.max(1e-12);
    all
}

#[test]
fn concealment_on_every_shared_clip() {
    let Some(data) = data() else { return };
    println!(
        "| clip | loss | joint-frames concealed | max d | mean d | gap-end jump (cm) | batch there (cm) | gap-end jump, all joints (cm) | accel p99 ratio |"
    );
    for (amc, asf) in all_shared_amc(&data) {
        let k = prepare(load_amc_file(&amc, &asf));
        for loss in [0.01, 0.05, 0.20] {
            let f = runs(&k, loss);
            if loss == 0.05 {
                // Regression guards well above today's figures (the largest
                // errors are glitches in the original data inside a gap,
                // e.g. a thumb turning by 140 degrees for a few frames; where
                // such a glitch ends at a gap's end, the jump is the
                // glitch's: 6.3 cm on 61_04, the thumb flipped over frames
                // 924-931 and a gap ending at 932, after a blended intra
                // seam's 4 frames).
                assert!(f.mean_d < 0.07, "{}: mean d {}", k.c.name, f.mean_d);
                assert!(
                    f.end_jump < 7.0,
                    "{}: gap-end jump {}",
                    k.c.name,
                    f.end_jump
                );
            }
            println!(
                "| {} | {:.0} % | {:.1} % | {:.3} | {:.4} | {:.2} | {:.2} | {:.2} | {:.2} |",
                k.c.name,
                loss * 100.0,
                f.share * 100.0,
                f.max_d,
                f.mean_d,
                f.end_jump,
                f.end_jump_batch,
                f.end_jump_orig,
                f.accel_ratio
            );
        }
    }
}

#[test]
fn redundant_copies_replace_lost_packets() {
    let Some(data) = data() else { return };
    // Copies at 5 t_L (0.05 lower body, 0.10 upper), every packet kind that
    // carries frames lost at 5 %.
    const K: u32 = 5;
    println!(
        "| clip | packets B, without / with copies | joint-frames not exact | recovered | max d recovered | max d not exact, without / with | mean d not exact, without / with | gap-end jump (cm), without / with |"
    );
    for (amc, asf) in all_shared_amc(&data) {
        let plain = prepare(load_amc_file(&amc, &asf));
        let k = prepare_with(load_amc_file(&amc, &asf), K);
        let bytes = |c: &Clip| c.packets.iter().map(|p| p.bytes.len()).sum::<usize>();
        let s = Settings::default();
        let mut recovered = (0usize, 0.0f64);
        for seed in 0..SEEDS {
            let mut rng = Rng(0x5eed_0000 + seed);
            let kept: Vec<&Packet> = k
                .packets
                .iter()
                .filter(|p| {
                    !matches!(p.kind, PacketKind::Segment | PacketKind::Redundant)
                        || rng.unit() >= 0.05
                })
                .collect();
            let d = stream_decode(&kept);
            for (j, track) in d.tracks.rotations.iter().enumerate() {
                let Some(jp) = k.c.skeleton.joints.get(j) else {
                    continue;
                };
                let bound = f64::from(K)
                    * s.thresholds.t_l
                    * match s.thresholds.body_map.group(j, &jp.name) {
                        mocap_codec::BodyGroup::Lower => 1.0,
                        mocap_codec::BodyGroup::Upper => s.thresholds.t_u_ratio,
                    };
                for (f, q) in track.iter().enumerate() {
                    if d.status[f][j] == JointStatus::Recovered {
                        let e = distance(*q, k.original.rotations[j][f]);
                        assert!(
                            e <= bound,
                            "{}: joint {j} frame {f}: d {e} above {bound}",
                            k.c.name
                        );
                        recovered.0 += 1;
                        recovered.1 = recovered.1.max(e);
                    }
                }
            }
        }
        let (f0, f) = (runs(&plain, 0.05), runs(&k, 0.05));
        println!(
            "| {} | {} / {} | {:.1} % | {} | {:.3} | {:.3} / {:.3} | {:.4} / {:.4} | {:.2} / {:.2} |",
            k.c.name,
            bytes(&plain),
            bytes(&k),
            f.share * 100.0,
            recovered.0,
            recovered.1,
            f0.max_d,
            f.max_d,
            f0.mean_d,
            f.mean_d,
            f0.end_jump,
            f.end_jump
        );
        // Where copies replace lost packets the errors are bounded by the
        // copies' bound, except on double losses and the blended frames
        // after them (concealed).
        assert!(
            f.mean_d <= f0.mean_d * 1.1,
            "{}: mean d {} against {}",
            k.c.name,
            f.mean_d,
            f0.mean_d
        );
    }
}
