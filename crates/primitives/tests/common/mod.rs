//! Shared helpers: a small seeded generator and synthetic segments.
#![allow(dead_code)]

use glam::{DQuat, DVec3};

/// SplitMix64, for reproducible test data.
pub struct Rng(pub u64);

impl Rng {
    pub fn u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [-1, 1).
    pub fn sym(&mut self) -> f64 {
        (self.u64() >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
    pub fn below(&mut self, n: usize) -> usize {
        (self.u64() % n as u64) as usize
    }
    pub fn unit_vec(&mut self) -> DVec3 {
        loop {
            let v = DVec3::new(self.sym(), self.sym(), self.sym());
            let l = v.length();
            if l > 0.1 && l <= 1.0 {
                return v / l;
            }
        }
    }
    pub fn quat(&mut self) -> DQuat {
        loop {
            let q = DQuat::from_xyzw(self.sym(), self.sym(), self.sym(), self.sym());
            let l = q.length();
            if l > 0.1 && l <= 1.0 {
                return q * (1.0 / l);
            }
        }
    }
    /// A smooth random segment: a start rotation turning at a constant rate.
    pub fn smooth_segment(&mut self, n: usize) -> Vec<DQuat> {
        let start = self.quat();
        let axis = self.unit_vec();
        let rate = 0.1 * self.sym();
        (0..n)
            .map(|f| (DQuat::from_axis_angle(axis, rate * f as f64) * start).normalize())
            .collect()
    }
    /// `base` with every frame rotated by at most `eps` radians, signs flipped at random.
    pub fn perturb(&mut self, base: &[DQuat], eps: f64) -> Vec<DQuat> {
        base.iter()
            .map(|&q| {
                let r = DQuat::from_axis_angle(self.unit_vec(), eps * 0.5 * (self.sym() + 1.0));
                let p = (r * q).normalize();
                if self.u64() & 1 == 1 {
                    -p
                } else {
                    p
                }
            })
            .collect()
    }
}
