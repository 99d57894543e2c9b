//! Segmentation of real CMU clips: every joint's segments partition its
//! track within the length bounds. Prints crossing counts per smoothing and
//! mean segment lengths per joint (run with `--nocapture` to see them).

use std::path::{Path, PathBuf};

use glam::DQuat;
use mocap_io::tracks::Tracks;
use mocap_io::Limits;
use mocap_segment::{angular_speed, crossings, segment, SegmentConfig, MAX_SMOOTHING_RADIUS};

struct Clip {
    name: &'static str,
    fps: f64,
    joints: Vec<(String, Vec<DQuat>)>,
}

fn load(data: &Path, subject: &str, trial: &str, fps: f64, name: &'static str) -> Clip {
    let dir: PathBuf = data.join("cmu/asf-amc").join(subject);
    let skel = mocap_io::asf::read(&dir.join(format!("{subject}.asf")), &Limits::default())
        .expect("ASF parses");
    let motion = mocap_io::amc::read(
        &dir.join(format!("{trial}.amc")),
        &skel,
        fps,
        &Limits::default(),
    )
    .expect("AMC parses");
    let tracks = Tracks::from_motion(&skel, &motion).expect("tracks");
    let joints = skel
        .joints
        .iter()
        .zip(tracks.rotations)
        .filter(|(_, r)| !r.is_empty())
        .map(|(j, r)| (j.name.clone(), r))
        .collect();
    Clip { name, fps, joints }
}

fn clips() -> Option<Vec<Clip>> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let data = mocap_test_support::for_tests(root.as_path())?;
    Some(vec![
        load(&data, "61", "61_04", 60.0, "61_04"),
        load(&data, "02", "02_02", 120.0, "02_02"),
        load(&data, "61", "61_06", 60.0, "61_06"),
        load(&data, "91", "91_04", 120.0, "91_04"),
        load(&data, "135", "135_04", 120.0, "135_04"),
    ])
}

/// Whether a joint moves at all (the CMU clavicles and fingers do not).
fn moves(track: &[DQuat]) -> bool {
    track.windows(2).any(|p| angular_speed(p[0], p[1]) > 1e-6)
}

#[test]
fn segments_partition_every_joint_within_bounds() {
    let Some(clips) = clips() else { return };
    for clip in &clips {
        println!(
            "{} ({} fps): mean segment length per joint",
            clip.name, clip.fps
        );
        println!("{:>12} {:>6} {:>6} {:>6}", "joint", "s16", "s32", "s64");
        let mut totals = [0usize; 3];
        for (name, track) in &clip.joints {
            let mut means = [0.0f64; 3];
            for (m, s_max) in [16usize, 32, 64].into_iter().enumerate() {
                let cfg = SegmentConfig::with_s_max(s_max);
                let segs = segment(track, &cfg).expect("segmentation");
                assert_eq!(segs.first().map(|s| s.start), Some(0), "{name}");
                assert_eq!(segs.last().map(|s| s.end), Some(track.len()), "{name}");
                assert!(segs.windows(2).all(|p| p[0].end == p[1].start), "{name}");
                for s in &segs {
                    assert!(
                        (cfg.s_min..=cfg.s_max).contains(&s.len()),
                        "{} {name}: segment {s:?} outside [{}, {}]",
                        clip.name,
                        cfg.s_min,
                        cfg.s_max
                    );
                }
                means[m] = track.len() as f64 / segs.len() as f64;
                totals[m] += segs.len();
            }
            println!(
                "{name:>12} {:>6.1} {:>6.1} {:>6.1}",
                means[0], means[1], means[2]
            );
        }
        let frames = clip.joints.iter().map(|(_, t)| t.len()).sum::<usize>() as f64;
        println!(
            "{:>12} {:>6.1} {:>6.1} {:>6.1}",
            "all",
            frames / totals[0] as f64,
            frames / totals[1] as f64,
            frames / totals[2] as f64
        );
        // A longer limit can only remove cuts on average.
        assert!(totals[0] >= totals[1] && totals[1] >= totals[2]);
    }
}

#[test]
fn smoothing_removes_noise_crossings() {
    let Some(clips) = clips() else { return };
    for clip in &clips {
        let moving: Vec<&Vec<DQuat>> = clip
            .joints
            .iter()
            .map(|(_, t)| t)
            .filter(|t| moves(t))
            .collect();
        let frames: usize = moving.iter().map(|t| t.len()).sum();
        let count = |cfg: &SegmentConfig, tracks: &[&Vec<DQuat>]| -> usize {
            tracks
                .iter()
                .map(|t| crossings(t, cfg).expect("crossings").len())
                .sum()
        };
        let mut line = format!(
            "{} ({} fps, {} moving joints): mean frames between crossings by radius:",
            clip.name,
            clip.fps,
            moving.len()
        );
        let mut counts = Vec::new();
        for r in 0..=MAX_SMOOTHING_RADIUS {
            let cfg = SegmentConfig {
                smoothing: r,
                ..SegmentConfig::default()
            };
            let c = count(&cfg, &moving);
            line += &format!(" r{r}={:.2}", frames as f64 / c.max(1) as f64);
            counts.push(c);
        }
        println!("{line}");
        // Each wider kernel removes crossings; raw ones are mostly noise.
        assert!(counts.windows(2).all(|p| p[1] < p[0]), "{counts:?}");
        assert!(2 * counts[0] > 3 * counts[2], "{counts:?}");

        // Dead band: constant joints only produce rounding-noise crossings.
        let still: Vec<&Vec<DQuat>> = clip
            .joints
            .iter()
            .map(|(_, t)| t)
            .filter(|t| !moves(t))
            .collect();
        let mut line = String::from("    dead band (radius 2): crossings moving/still:");
        for db in [0.0, 1e-12, 1e-9, 1e-7, 1e-6, 1e-5] {
            let cfg = SegmentConfig {
                dead_band: db,
                ..SegmentConfig::default()
            };
            line += &format!(" {db:e}={}/{}", count(&cfg, &moving), count(&cfg, &still));
        }
        println!("{line}");
        assert_eq!(count(&SegmentConfig::default(), &still), 0);
    }
}

#[test]
fn mean_length_by_s_min() {
    let Some(clips) = clips() else { return };
    for clip in &clips {
        let moving: Vec<&Vec<DQuat>> = clip
            .joints
            .iter()
            .map(|(_, t)| t)
            .filter(|t| moves(t))
            .collect();
        let frames: usize = moving.iter().map(|t| t.len()).sum();
        let mut line = format!("{} s_max 32, radius 2:", clip.name);
        for s_min in [4usize, 6, 8] {
            let cfg = SegmentConfig {
                s_min,
                ..SegmentConfig::default()
            };
            let (mut n, mut forced, mut short) = (0usize, 0usize, 0usize);
            for t in &moving {
                let segs = segment(t, &cfg).expect("segmentation");
                n += segs.len();
                forced += segs.iter().filter(|s| s.len() == cfg.s_max).count();
                short += segs.iter().filter(|s| s.len() <= 16).count();
            }
            line += &format!(
                "  s_min {s_min}: mean {:.2}, at s_max {:.2}%, <= 16 frames {:.1}%",
                frames as f64 / n as f64,
                100.0 * forced as f64 / n as f64,
                100.0 * short as f64 / n as f64
            );
            // Lengths are governed by s_min: the mean stays within a few frames.
            let mean = frames as f64 / n as f64;
            assert!(mean >= s_min as f64 && mean < s_min as f64 + 4.0, "{line}");
        }
        println!("{line}");
    }
}
