//! Just-noticeable-difference model: how the 2AFC thresholds of a
//! population of viewers are spread, and so which share of viewers would
//! notice the distortion at a given `t_L` (their threshold lies below it).
//!
//! Thresholds are modelled as log-normal (positive and right-skewed, as the
//! paper's figures are: mean 0.012 lies nearer the minimum 0.010 than the
//! maximum 0.016).

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::fit::{nelder_mead, normal_cdf, normal_pdf};

/// Label of [`Model::paper`].
pub const PAPER_LABEL: &str = "approximation fitted to three figures reported by the paper \
(20 participants: mean t_L 0.012, min 0.010, max 0.016), not to its raw data";

/// A log-normal threshold distribution.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Model {
    /// Always `"lognormal"`.
    pub distribution: String,
    /// Mean of `ln t`.
    pub mu: f64,
    /// Standard deviation of `ln t`.
    pub sigma: f64,
    /// Participants the model was fitted from.
    pub participants: u32,
    /// Where the model comes from.
    pub label: String,
}

impl Model {
    /// A model from its parameters.
    pub fn lognormal(mu: f64, sigma: f64, participants: u32, label: &str) -> Result<Model> {
        let m = Model {
            distribution: "lognormal".into(),
            mu,
            sigma,
            participants,
            label: label.into(),
        };
        m.validate()?;
        Ok(m)
    }

    fn validate(&self) -> Result<()> {
        if self.distribution != "lognormal" {
            return Err(Error::InvalidArgument(format!(
                "unknown JND distribution `{}`",
                self.distribution
            )));
        }
        if !(self.mu.is_finite() && self.sigma.is_finite() && self.sigma > 0.0) {
            return Err(Error::InvalidArgument(
                "JND model needs finite mu and sigma > 0".into(),
            ));
        }
        Ok(())
    }

    /// The default model: fitted by [`Model::fit_summary`] to the paper's
    /// outcome. See [`PAPER_LABEL`].
    pub fn paper() -> Model {
        // The fit of (20, 0.012, 0.010, 0.016); `paper_constants_are_the_fit`
        // checks these against `fit_summary`.
        Model {
            distribution: "lognormal".into(),
            mu: PAPER_MU,
            sigma: PAPER_SIGMA,
            participants: 20,
            label: PAPER_LABEL.into(),
        }
    }

    /// Fits a model to a study's summary only: `n` participants with mean,
    /// smallest and largest threshold. Least squares on the relative misfit
    /// of the model's mean and expected smallest and largest of `n` draws.
    pub fn fit_summary(n: u32, mean: f64, min: f64, max: f64, label: &str) -> Result<Model> {
        if n < 2 || !(min > 0.0 && min <= mean && mean <= max && max.is_finite()) || min == max {
            return Err(Error::Fit(
                "need n >= 2 and 0 < min <= mean <= max with min < max".into(),
            ));
        }
        let obj = |x: &[f64; 2]| {
            let (mu, s) = (x[0], x[1].exp());
            let e = expected_stats(mu, s, n);
            ((e[0] - mean) / mean).powi(2)
                + ((e[1] - min) / min).powi(2)
                + ((e[2] - max) / max).powi(2)
        };
        let s0 = (max / min).ln() / 3.7;
        let (x, _) = nelder_mead(obj, [mean.ln(), s0.ln()], [0.05, 0.3], 2000);
        Model::lognormal(x[0], x[1].exp(), n, label)
    }

    /// Maximum-likelihood fit to individual thresholds.
    pub fn fit_thresholds(thresholds: &[f64], label: &str) -> Result<Model> {
        let logs: Vec<f64> = thresholds
            .iter()
            .filter(|t| t.is_finite() && **t > 0.0)
            .map(|t| t.ln())
            .collect();
        if logs.len() < 2 {
            return Err(Error::Fit("need at least two positive thresholds".into()));
        }
        let n = logs.len() as f64;
        let mu = logs.iter().sum::<f64>() / n;
        let var = logs.iter().map(|l| (l - mu).powi(2)).sum::<f64>() / n;
        if var <= 0.0 {
            return Err(Error::Fit("all thresholds are equal".into()));
        }
        Model::lognormal(mu, var.sqrt(), logs.len() as u32, label)
    }

    /// Share of viewers (0..1) who would notice the distortion at `t_l`.
    pub fn share_noticing(&self, t_l: f64) -> f64 {
        if t_l.is_nan() || t_l <= 0.0 {
            return 0.0;
        }
        normal_cdf((t_l.ln() - self.mu) / self.sigma)
    }

    /// The `t_L` at which a share `p` (0..1, exclusive) would notice.
    pub fn t_l_for_share(&self, p: f64) -> Option<f64> {
        if !(p > 0.0 && p < 1.0) {
            return None;
        }
        // Bisection on ln t: monotone and platform-stable.
        let (mut lo, mut hi) = (self.mu - 10.0 * self.sigma, self.mu + 10.0 * self.sigma);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if normal_cdf((mid - self.mu) / self.sigma) < p {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Some((0.5 * (lo + hi)).exp())
    }

    /// Mean threshold of the model.
    pub fn mean(&self) -> f64 {
        (self.mu + 0.5 * self.sigma * self.sigma).exp()
    }

    /// Model as JSON.
    pub fn to_json(&self) -> Result<String> {
        Ok(serde_json::to_string_pretty(self)?)
    }

    /// Parses a model written by [`Model::to_json`].
    pub fn from_json(text: &str) -> Result<Model> {
        if text.len() > 1 << 20 {
            return Err(Error::LimitExceeded {
                what: "JND model size",
                limit: 1 << 20,
                found: text.len() as u64,
            });
        }
        let m: Model = serde_json::from_str(text)?;
        m.validate()?;
        Ok(m)
    }
}

const PAPER_MU: f64 = -4.392_939_567_996_93;
const PAPER_SIGMA: f64 = 0.125_273_626_027_117_3;

/// Model mean, expected smallest and expected largest of `n` draws.
fn expected_stats(mu: f64, sigma: f64, n: u32) -> [f64; 3] {
    // Simpson's rule over z in [-8, 8].
    let steps = 1600;
    let (a, b) = (-8.0, 8.0);
    let h = (b - a) / f64::from(steps);
    let nf = f64::from(n);
    let (mut emin, mut emax) = (0.0, 0.0);
    for i in 0..=steps {
        let z = a + h * f64::from(i);
        let w = if i == 0 || i == steps {
            1.0
        } else if i % 2 == 1 {
            4.0
        } else {
            2.0
        };
        let x = (mu + sigma * z).exp();
        let (phi, cdf) = (normal_pdf(z), normal_cdf(z));
        emax += w * x * nf * phi * cdf.powf(nf - 1.0);
        emin += w * x * nf * phi * (1.0 - cdf).powf(nf - 1.0);
    }
    [
        (mu + 0.5 * sigma * sigma).exp(),
        emin * h / 3.0,
        emax * h / 3.0,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_constants_are_the_fit() {
        let f = Model::fit_summary(20, 0.012, 0.010, 0.016, PAPER_LABEL).unwrap();
        let p = Model::paper();
        assert!(
            (f.mu - p.mu).abs() < 1e-6,
            "mu {:?} sigma {:?}",
            f.mu,
            f.sigma
        );
        assert!((f.sigma - p.sigma).abs() < 1e-6, "sigma {}", f.sigma);
    }

    #[test]
    fn paper_model_reproduces_the_three_figures_roughly() {
        let m = Model::paper();
        let e = expected_stats(m.mu, m.sigma, 20);
        assert!((e[0] - 0.012).abs() < 0.001, "{e:?}");
        assert!((e[1] - 0.010).abs() < 0.001, "{e:?}");
        assert!((e[2] - 0.016).abs() < 0.0015, "{e:?}");
        // Few notice at the paper's t_L of 0.01, most at 0.016.
        assert!(m.share_noticing(0.010) < 0.2);
        assert!(m.share_noticing(0.016) > 0.9);
        let half = m.t_l_for_share(0.5).unwrap();
        assert!((m.share_noticing(half) - 0.5).abs() < 1e-6);
    }

    #[test]
    fn share_is_monotone_and_bounded() {
        let m = Model::paper();
        let mut prev = 0.0;
        for k in 1..60 {
            let s = m.share_noticing(0.0005 * f64::from(k));
            assert!((0.0..=1.0).contains(&s) && s >= prev);
            prev = s;
        }
        assert_eq!(m.share_noticing(-1.0), 0.0);
        assert_eq!(m.share_noticing(f64::NAN), 0.0);
    }

    #[test]
    fn json_round_trip_and_validation() {
        let m = Model::paper();
        assert_eq!(Model::from_json(&m.to_json().unwrap()).unwrap(), m);
        assert!(Model::from_json(
            r#"{"distribution":"gamma","mu":0,"sigma":1,"participants":1,"label":""}"#
        )
        .is_err());
        assert!(Model::from_json(
            r#"{"distribution":"lognormal","mu":0,"sigma":-1,"participants":1,"label":""}"#
        )
        .is_err());
        assert!(Model::from_json("nope").is_err());
    }

    #[test]
    fn ml_fit_of_thresholds() {
        let m = Model::fit_thresholds(&[0.01, 0.012, 0.014, 0.012], "t").unwrap();
        assert!((m.mu - 0.012f64.ln()).abs() < 0.02);
        assert!(Model::fit_thresholds(&[0.01], "t").is_err());
        assert!(Model::fit_thresholds(&[0.01, 0.01], "t").is_err());
    }
}
