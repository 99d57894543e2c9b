//! The paper's 2AFC procedure: a two-down-one-up staircase on a grid of
//! `t_L` levels (Garcia-Perez 1998), clips alternating, the original shown
//! left or right by a seeded generator.
//!
//! Levels are integers; `t_L = level * step`. Integer levels keep the
//! procedure exact, so the page's JavaScript port (`assets/staircase.js`)
//! reproduces every trial bit for bit.
//!
//! Two correct answers in a row lower the level by one step ("harder"), one
//! wrong answer raises it. A reversal is a move opposite to the previous
//! move; its level is the one the run turned at. The run ends after
//! `reversals` reversals (or `max_trials` trials); the threshold is the mean
//! `t_L` of the last `average_last` reversals. This rule converges to the
//! level answered correctly 70.7 % of the time.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// Staircase parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Config {
    /// `t_L` of one level step (paper: 0.002).
    pub step: f64,
    /// First level (paper: 12, `t_L = 0.024`).
    pub start_level: u32,
    /// Lowest level (paper: 1, `t_L = 0.002`).
    pub floor_level: u32,
    /// Highest level, reached only after wrong answers at the start.
    pub ceiling_level: u32,
    /// Correct answers in a row that lower the level (paper: 2).
    pub down_after: u32,
    /// Reversals that end the run.
    pub reversals: u32,
    /// Reversals averaged into the threshold (paper: 3).
    pub average_last: u32,
    /// Trials that end the run even without enough reversals.
    pub max_trials: u32,
}

impl Default for Config {
    fn default() -> Self {
        Config::paper()
    }
}

impl Config {
    /// The paper's staircase: start 0.024, step 0.002, floor 0.002,
    /// threshold from the last three reversals; ten reversals and at most
    /// 120 trials end a run, and wrong answers may climb to 0.030.
    pub fn paper() -> Config {
        Config {
            step: 0.002,
            start_level: 12,
            floor_level: 1,
            ceiling_level: 15,
            down_after: 2,
            reversals: 10,
            average_last: 3,
            max_trials: 120,
        }
    }

    /// Checks ranges.
    pub fn validate(&self) -> Result<()> {
        let bad = |m: &str| Err(Error::InvalidArgument(format!("staircase: {m}")));
        if !(self.step.is_finite()
            && self.step > 0.0
            && self.step * f64::from(self.ceiling_level) <= 1.0)
        {
            return bad("step must be positive and ceiling_level * step <= 1");
        }
        if self.floor_level == 0
            || self.floor_level > self.start_level
            || self.start_level > self.ceiling_level
        {
            return bad("need 1 <= floor_level <= start_level <= ceiling_level");
        }
        if self.ceiling_level - self.floor_level > 1000 {
            return bad("at most 1000 levels");
        }
        if self.down_after == 0 || self.average_last == 0 || self.reversals < self.average_last {
            return bad("need down_after >= 1 and reversals >= average_last >= 1");
        }
        if self.max_trials == 0 || self.max_trials > 100_000 {
            return bad("max_trials must be in 1..=100000");
        }
        Ok(())
    }

    /// `t_L` of a level.
    pub fn t_l(&self, level: u32) -> f64 {
        f64::from(level) * self.step
    }

    /// Every level the run can visit, floor to ceiling.
    pub fn levels(&self) -> std::ops::RangeInclusive<u32> {
        self.floor_level..=self.ceiling_level
    }
}

/// The state of one run.
#[derive(Debug, Clone, PartialEq)]
pub struct Staircase {
    cfg: Config,
    level: u32,
    run: u32,
    last_move: i8,
    trials: u32,
    reversals: Vec<u32>,
}

/// What one answer did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Step {
    /// Level of the trial answered.
    pub level: u32,
    /// -1 down, +1 up, 0 stayed.
    pub moved: i8,
    /// Whether the move reversed the direction (at `level`).
    pub reversal: bool,
}

impl Staircase {
    /// A run at its start level.
    pub fn new(cfg: Config) -> Result<Self> {
        cfg.validate()?;
        Ok(Staircase {
            cfg,
            level: cfg.start_level,
            run: 0,
            last_move: 0,
            trials: 0,
            reversals: Vec::new(),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &Config {
        &self.cfg
    }

    /// Level of the next trial.
    pub fn level(&self) -> u32 {
        self.level
    }

    /// Trials answered.
    pub fn trials(&self) -> u32 {
        self.trials
    }

    /// Reversal levels so far.
    pub fn reversals(&self) -> &[u32] {
        &self.reversals
    }

    /// Whether the run is over.
    pub fn finished(&self) -> bool {
        self.reversals.len() >= self.cfg.reversals as usize || self.trials >= self.cfg.max_trials
    }

    /// Records an answer to the trial at [`level`](Self::level). Answers
    /// after the end are refused.
    pub fn record(&mut self, correct: bool) -> Result<Step> {
        if self.finished() {
            return Err(Error::InvalidArgument("the staircase has finished".into()));
        }
        let level = self.level;
        self.trials += 1;
        let mut dir: i8 = 0;
        if correct {
            self.run += 1;
            if self.run >= self.cfg.down_after {
                self.run = 0;
                dir = -1;
            }
        } else {
            self.run = 0;
            dir = 1;
        }
        let target = match dir {
            -1 => level.saturating_sub(1).max(self.cfg.floor_level),
            1 => level.saturating_add(1).min(self.cfg.ceiling_level),
            _ => level,
        };
        let mut moved = 0;
        let mut reversal = false;
        if target != level {
            moved = dir;
            if self.last_move != 0 && self.last_move != dir {
                reversal = true;
                self.reversals.push(level);
            }
            self.last_move = dir;
            self.level = target;
        }
        Ok(Step {
            level,
            moved,
            reversal,
        })
    }

    /// Mean level of the last `average_last` reversals, or `None` before
    /// that many.
    pub fn threshold_level(&self) -> Option<f64> {
        let k = self.cfg.average_last as usize;
        if self.reversals.len() < k {
            return None;
        }
        let tail = self.reversals.get(self.reversals.len() - k..)?;
        Some(tail.iter().map(|&l| f64::from(l)).sum::<f64>() / k as f64)
    }

    /// The threshold in `t_L`.
    pub fn threshold(&self) -> Option<f64> {
        self.threshold_level().map(|l| l * self.cfg.step)
    }
}

/// Mulberry32: a 32-bit generator whose JavaScript form (`Math.imul`) gives
/// the same sequence.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Rng(u32);

impl Rng {
    /// Seeded generator.
    pub fn new(seed: u32) -> Self {
        Rng(seed)
    }

    /// Next 32-bit value.
    pub fn next_u32(&mut self) -> u32 {
        self.0 = self.0.wrapping_add(0x6D2B_79F5);
        let a = self.0;
        let mut t = (a ^ (a >> 15)).wrapping_mul(1 | a);
        t = (t.wrapping_add((t ^ (t >> 7)).wrapping_mul(61 | t))) ^ t;
        t ^ (t >> 14)
    }

    /// Uniform in `[0, 1)`.
    pub fn next_f64(&mut self) -> f64 {
        f64::from(self.next_u32()) / 4_294_967_296.0
    }
}

/// Which side of the screen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Side {
    /// Left.
    Left,
    /// Right.
    Right,
}

/// One trial to show.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Trial {
    /// 0-based trial number.
    pub index: u32,
    /// Clip shown (clips alternate: `index % clips`).
    pub clip: u32,
    /// Level of the distorted version.
    pub level: u32,
    /// Where the original is.
    pub original: Side,
}

/// A participant's whole run: staircase, clip alternation and sides.
#[derive(Debug, Clone, PartialEq)]
pub struct Session {
    stairs: Staircase,
    rng: Rng,
    clips: u32,
    current: Option<Trial>,
}

impl Session {
    /// A run over `clips` clips with the given seed.
    pub fn new(cfg: Config, clips: u32, seed: u32) -> Result<Self> {
        if clips == 0 {
            return Err(Error::InvalidArgument(
                "a study needs at least one clip".into(),
            ));
        }
        Ok(Session {
            stairs: Staircase::new(cfg)?,
            rng: Rng::new(seed),
            clips,
            current: None,
        })
    }

    /// The staircase.
    pub fn staircase(&self) -> &Staircase {
        &self.stairs
    }

    /// The trial to show now (drawn once, then the same until answered);
    /// `None` when the run is over.
    pub fn trial(&mut self) -> Option<Trial> {
        if self.stairs.finished() {
            return None;
        }
        if self.current.is_none() {
            let index = self.stairs.trials();
            let original = if self.rng.next_u32() >> 31 == 0 {
                Side::Left
            } else {
                Side::Right
            };
            self.current = Some(Trial {
                index,
                clip: index % self.clips,
                level: self.stairs.level(),
                original,
            });
        }
        self.current
    }

    /// Answers the current trial by the side chosen; returns whether it was
    /// the original and what the staircase did.
    pub fn answer(&mut self, chosen: Side) -> Result<(bool, Step)> {
        let t = self
            .trial()
            .ok_or_else(|| Error::InvalidArgument("the session has finished".into()))?;
        let correct = chosen == t.original;
        let step = self.stairs.record(correct)?;
        self.current = None;
        Ok((correct, step))
    }
}

/// A simulated 2AFC observer: P(correct | t) = 0.5 + 0.5 * L(t), with `L`
/// a logistic in `t` of the given spread, placed so that P = 1/sqrt(2)
/// (the staircase's target, 70.7 %) at exactly `threshold`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observer {
    /// The 70.7 %-correct point in `t_L`.
    pub threshold: f64,
    /// Logistic scale in `t_L` (0: a step: always right above, chance below).
    pub spread: f64,
}

impl Observer {
    /// Probability of choosing the original at `t`.
    pub fn p_correct(&self, t: f64) -> f64 {
        if self.spread <= 0.0 {
            return if t >= self.threshold { 1.0 } else { 0.5 };
        }
        // L(threshold) = 2 / sqrt(2) - 1 = sqrt(2) - 1.
        let l0 = std::f64::consts::SQRT_2 - 1.0;
        let mid = self.threshold - self.spread * (l0 / (1.0 - l0)).ln();
        0.5 + 0.5 / (1.0 + (-(t - mid) / self.spread).exp())
    }

    /// Runs a whole session, answering with `rng`; returns the threshold.
    pub fn run(&self, cfg: Config, clips: u32, seed: u32, rng: &mut Rng) -> Result<Option<f64>> {
        let mut s = Session::new(cfg, clips, seed)?;
        while let Some(t) = s.trial() {
            let right = rng.next_f64() < self.p_correct(cfg.t_l(t.level));
            let other = match t.original {
                Side::Left => Side::Right,
                Side::Right => Side::Left,
            };
            s.answer(if right { t.original } else { other })?;
        }
        Ok(s.staircase().threshold())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mulberry32_reference_values() {
        // The first outputs of the reference JavaScript mulberry32.
        let mut r = Rng::new(1);
        let got: Vec<u32> = (0..3).map(|_| r.next_u32()).collect();
        assert_eq!(got, [2693262067, 11749833, 2265367787]);
        let mut r = Rng::new(0xdead_beef);
        assert_eq!([r.next_u32(), r.next_u32()], [4043151706, 1147597007]);
    }

    #[test]
    fn two_down_one_up_moves_and_reversals() {
        let mut s = Staircase::new(Config::paper()).unwrap();
        assert_eq!(s.level(), 12);
        assert_eq!(s.record(true).unwrap().moved, 0);
        assert_eq!(s.record(true).unwrap().moved, -1);
        assert_eq!(s.level(), 11);
        let st = s.record(false).unwrap();
        assert_eq!((st.level, st.moved, st.reversal), (11, 1, true));
        assert_eq!(s.level(), 12);
        s.record(true).unwrap();
        let st = s.record(true).unwrap();
        assert_eq!((st.moved, st.reversal), (-1, true));
        assert_eq!(s.reversals(), &[11, 12]);
        // A correct answer between wrong ones does not count towards two.
        s.record(true).unwrap();
        s.record(false).unwrap();
        assert_eq!(s.level(), 12);
    }

    #[test]
    fn floor_and_ceiling_hold() {
        let cfg = Config::paper();
        let mut s = Staircase::new(cfg).unwrap();
        for _ in 0..40 {
            s.record(true).unwrap();
        }
        assert_eq!(s.level(), cfg.floor_level);
        assert!(s.reversals().is_empty());
        let mut s = Staircase::new(cfg).unwrap();
        for _ in 0..10 {
            s.record(false).unwrap();
        }
        assert_eq!(s.level(), cfg.ceiling_level);
    }

    #[test]
    fn ends_and_refuses_more_answers() {
        let cfg = Config {
            max_trials: 5,
            ..Config::paper()
        };
        let mut s = Staircase::new(cfg).unwrap();
        for _ in 0..5 {
            s.record(false).unwrap();
        }
        assert!(s.finished());
        assert!(s.record(true).is_err());
        assert_eq!(s.threshold(), None);
    }

    #[test]
    fn invalid_configs_are_refused() {
        let p = Config::paper();
        for c in [
            Config { step: 0.0, ..p },
            Config {
                step: f64::NAN,
                ..p
            },
            Config {
                floor_level: 0,
                ..p
            },
            Config {
                start_level: 20,
                ..p
            },
            Config { reversals: 2, ..p },
            Config { down_after: 0, ..p },
            Config { max_trials: 0, ..p },
        ] {
            assert!(Staircase::new(c).is_err(), "{c:?}");
        }
    }

    #[test]
    fn step_observer_brackets_its_threshold() {
        // Right at or above 0.011, wrong below: the run comes down from 0.024
        // and then turns at 0.010 and 0.012 only.
        for seed in 0..10 {
            let mut s = Session::new(Config::paper(), 5, seed).unwrap();
            while let Some(t) = s.trial() {
                let other = match t.original {
                    Side::Left => Side::Right,
                    Side::Right => Side::Left,
                };
                s.answer(if t.level >= 6 { t.original } else { other })
                    .unwrap();
            }
            let st = s.staircase();
            assert_eq!(st.reversals(), &[5, 6, 5, 6, 5, 6, 5, 6, 5, 6]);
            assert_eq!(st.threshold_level(), Some(17.0 / 3.0));
            // 14 trials to come down, then one wrong at 0.010 or two right
            // at 0.012 per reversal.
            assert_eq!(st.trials(), 14 + 1 + 5 * 2 + 4);
        }
    }

    #[test]
    fn simulated_observers_converge_to_their_thresholds() {
        // The paper's procedure, 400 simulated participants per threshold.
        for (k, &true_t) in [0.008, 0.010, 0.012, 0.016].iter().enumerate() {
            let obs = Observer {
                threshold: true_t,
                spread: 0.0015,
            };
            let mut answers = Rng::new(1000 + k as u32);
            let runs = 400;
            let est: Vec<f64> = (0..runs)
                .map(|seed| {
                    obs.run(Config::paper(), 5, seed, &mut answers)
                        .unwrap()
                        .unwrap_or(f64::NAN)
                })
                .collect();
            let mean = est.iter().sum::<f64>() / f64::from(runs);
            let sd = (est.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / f64::from(runs)).sqrt();
            eprintln!("observer threshold {true_t}: mean estimate {mean:.5}, sd {sd:.5}");
            assert!(
                (mean - true_t).abs() < 0.001,
                "true {true_t}: mean estimate {mean}"
            );
            assert!(sd < 0.004, "true {true_t}: sd {sd}");
        }
    }

    #[test]
    fn observer_hits_the_target_probability() {
        let o = Observer {
            threshold: 0.012,
            spread: 0.002,
        };
        assert!((o.p_correct(0.012) - std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-12);
        assert!(o.p_correct(0.03) > 0.99);
        assert!(o.p_correct(0.0) < 0.6);
    }

    #[test]
    fn session_alternates_clips_and_randomizes_sides() {
        let mut s = Session::new(Config::paper(), 3, 42).unwrap();
        let mut sides = [0; 2];
        for i in 0..60 {
            let Some(t) = s.trial() else { break };
            assert_eq!(t.clip, i % 3);
            assert_eq!(s.trial(), Some(t), "a trial is stable until answered");
            sides[(t.original == Side::Right) as usize] += 1;
            s.answer(t.original).unwrap();
        }
        assert!(sides[0] > 10 && sides[1] > 10, "{sides:?}");
    }
}
