//! Helpers shared by the end-to-end tests: fixtures, scratch directories,
//! running the binary and reading numbers from its output.

// Each test crate uses its own subset.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;

pub fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures")
}

pub fn amc() -> String {
    fixtures().join("asf-amc/tiny.amc").display().to_string()
}

pub fn asf() -> String {
    fixtures().join("asf-amc/tiny.asf").display().to_string()
}

pub fn bvh() -> String {
    fixtures().join("bvh/tiny.bvh").display().to_string()
}

/// A fresh scratch directory per test.
pub struct Scratch(pub PathBuf);

impl Scratch {
    pub fn new(name: &str) -> Self {
        let d = std::env::temp_dir().join(format!("mocap-cli-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        Scratch(d)
    }
    pub fn path(&self, file: &str) -> String {
        self.0.join(file).display().to_string()
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

pub struct Run {
    pub ok: bool,
    pub out: String,
    pub err: String,
}

pub fn mocap(args: &[&str]) -> Run {
    let o = Command::new(env!("CARGO_BIN_EXE_mocap"))
        .args(args)
        .output()
        .expect("run mocap");
    Run {
        ok: o.status.success(),
        out: String::from_utf8_lossy(&o.stdout).into_owned(),
        err: String::from_utf8_lossy(&o.stderr).into_owned(),
    }
}

/// Runs a command that must succeed.
pub fn ok(args: &[&str]) -> String {
    let r = mocap(args);
    assert!(r.ok, "mocap {args:?} failed: {}", r.err);
    r.out
}

/// Runs a command that must fail with exactly one `error: ` line; returns it.
pub fn fails(args: &[&str]) -> String {
    let r = mocap(args);
    assert!(!r.ok, "mocap {args:?} succeeded: {}", r.out);
    let line = r.err.trim_end();
    assert_eq!(line.lines().count(), 1, "mocap {args:?}: {}", r.err);
    assert!(line.starts_with("error: "), "{line}");
    line.to_string()
}

/// The number right after `prefix` at the start of a line.
pub fn value(out: &str, prefix: &str) -> f64 {
    let line = out
        .lines()
        .find(|l| l.starts_with(prefix))
        .unwrap_or_else(|| panic!("no `{prefix}` in:\n{out}"));
    let tok = line[prefix.len()..]
        .split_whitespace()
        .next()
        .unwrap_or_else(|| panic!("no value in `{line}`"));
    tok.trim_end_matches(',')
        .parse()
        .unwrap_or_else(|_| panic!("bad number `{tok}` in `{line}`"))
}

/// The number right after `marker` on the line starting with `prefix`.
pub fn value_after(out: &str, prefix: &str, marker: &str) -> f64 {
    let line = out
        .lines()
        .find(|l| l.starts_with(prefix))
        .unwrap_or_else(|| panic!("no `{prefix}` in:\n{out}"));
    let rest = line
        .split_once(marker)
        .unwrap_or_else(|| panic!("no `{marker}` in `{line}`"))
        .1;
    let tok: String = rest
        .trim_start()
        .chars()
        .take_while(|c| c.is_ascii_digit() || *c == '.')
        .collect();
    tok.parse()
        .unwrap_or_else(|_| panic!("bad number after `{marker}` in `{line}`"))
}

/// A smooth synthetic clip on the tiny skeleton, `frames` long at 30 fps
/// (long enough for many stream periods, unlike the 3-frame fixture).
/// Returns the `.amc` and `.asf` paths.
pub fn synthetic_clip(s: &Scratch, frames: usize) -> (String, String) {
    let asf_path = s.path("synthetic.asf");
    std::fs::copy(asf(), &asf_path).unwrap();
    let mut text = String::from(":FULLY-SPECIFIED\n:DEGREES\n");
    let wave = |i: usize, period: f64, amp: f64, phase: f64| {
        amp * (std::f64::consts::TAU * i as f64 / period + phase).sin()
    };
    for i in 0..frames {
        let t = i as f64;
        text.push_str(&format!("{}\n", i + 1));
        text.push_str(&format!(
            "root {:.5} {:.5} {:.5} {:.5} {:.5} {:.5}\n",
            0.5 + 0.02 * t,
            17.25 + wave(i, 40.0, 0.5, 0.0),
            -3.0 + wave(i, 55.0, 0.3, 1.0),
            1.5 + wave(i, 60.0, 4.0, 0.3),
            -90.0 + wave(i, 90.0, 10.0, 0.0),
            0.25 + wave(i, 70.0, 3.0, 2.0)
        ));
        text.push_str(&format!(
            "thigh {:.5} {:.5} {:.5}\n",
            10.0 + wave(i, 30.0, 25.0, 0.0),
            -5.0 + wave(i, 45.0, 8.0, 0.5),
            3.0 + wave(i, 50.0, 5.0, 1.5)
        ));
        text.push_str(&format!("shin {:.5}\n", 30.0 + wave(i, 30.0, 25.0, 1.0)));
        text.push_str(&format!(
            "foot {:.5} {:.5}\n",
            -10.0 + wave(i, 30.0, 12.0, 2.0),
            5.0 + wave(i, 35.0, 4.0, 0.0)
        ));
        text.push_str(&format!(
            "spine {:.5} {:.5}\n",
            1.0 + wave(i, 80.0, 6.0, 0.0),
            2.0 + wave(i, 65.0, 4.0, 1.0)
        ));
    }
    let amc_path = s.path("synthetic.amc");
    std::fs::write(&amc_path, text).unwrap();
    (amc_path, asf_path)
}
