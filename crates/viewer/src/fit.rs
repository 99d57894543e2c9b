//! Small deterministic numerics: the normal distribution, a Nelder-Mead
//! minimizer with a fixed iteration budget, and the 2AFC psychometric fit.

use serde::Serialize;

use crate::error::{Error, Result};

/// Complementary error function (Chebyshev fit, fractional error < 1.2e-7).
pub fn erfc(x: f64) -> f64 {
    let z = x.abs();
    let t = 1.0 / (1.0 + 0.5 * z);
    let poly = -z * z - 1.265_512_23
        + t * (1.000_023_68
            + t * (0.374_091_96
                + t * (0.096_784_18
                    + t * (-0.186_288_06
                        + t * (0.278_868_07
                            + t * (-1.135_203_98
                                + t * (1.488_515_87 + t * (-0.822_152_23 + t * 0.170_872_77))))))));
    let r = t * poly.exp();
    if x >= 0.0 {
        r
    } else {
        2.0 - r
    }
}

/// Standard normal CDF.
pub fn normal_cdf(z: f64) -> f64 {
    0.5 * erfc(-z / std::f64::consts::SQRT_2)
}

/// Standard normal density.
pub fn normal_pdf(z: f64) -> f64 {
    (-0.5 * z * z).exp() / (2.0 * std::f64::consts::PI).sqrt()
}

/// Minimizes `f` from `x0` with Nelder-Mead (initial simplex steps `step`),
/// at most `iters` iterations. Returns the best point and value.
pub fn nelder_mead<const N: usize>(
    f: impl Fn(&[f64; N]) -> f64,
    x0: [f64; N],
    step: [f64; N],
    iters: usize,
) -> ([f64; N], f64) {
    let eval = |x: &[f64; N]| {
        let v = f(x);
        if v.is_nan() {
            f64::INFINITY
        } else {
            v
        }
    };
    let mut simplex: Vec<([f64; N], f64)> = Vec::with_capacity(N + 1);
    simplex.push((x0, eval(&x0)));
    for i in 0..N {
        let mut x = x0;
        x[i] += step[i];
        simplex.push((x, eval(&x)));
    }
    let comb = |a: &[f64; N], b: &[f64; N], t: f64| {
        let mut o = [0.0; N];
        for k in 0..N {
            o[k] = a[k] + t * (b[k] - a[k]);
        }
        o
    };
    for _ in 0..iters {
        simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
        let (best, worst) = (simplex[0].1, simplex[N].1);
        if (worst - best).abs() <= 1e-14 * (1.0 + best.abs()) {
            break;
        }
        let mut c = [0.0; N];
        for (x, _) in &simplex[..N] {
            for k in 0..N {
                c[k] += x[k] / N as f64;
            }
        }
        let w = simplex[N].0;
        let r = comb(&c, &w, -1.0);
        let fr = eval(&r);
        if fr < simplex[0].1 {
            let e = comb(&c, &w, -2.0);
            let fe = eval(&e);
            simplex[N] = if fe < fr { (e, fe) } else { (r, fr) };
        } else if fr < simplex[N - 1].1 {
            simplex[N] = (r, fr);
        } else {
            let (k, fk) = if fr < simplex[N].1 {
                let k = comb(&c, &r, 0.5);
                (k, eval(&k))
            } else {
                let k = comb(&c, &w, 0.5);
                (k, eval(&k))
            };
            if fk < simplex[N].1.min(fr) {
                simplex[N] = (k, fk);
            } else {
                let b = simplex[0].0;
                for s in simplex.iter_mut().skip(1) {
                    s.0 = comb(&b, &s.0, 0.5);
                    s.1 = eval(&s.0);
                }
            }
        }
    }
    simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
    simplex[0]
}

/// Lapse rate assumed by the psychometric fit: the share of answers given
/// at random even at large distortions.
pub const LAPSE: f64 = 0.02;

/// A Weibull psychometric function for 2AFC:
/// `P(correct | t) = 0.5 + (0.5 - lapse) * (1 - exp(-(t / alpha)^beta))`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Psychometric {
    /// Scale in `t_L`.
    pub alpha: f64,
    /// Slope.
    pub beta: f64,
    /// Lapse rate (fixed, [`LAPSE`]).
    pub lapse: f64,
    /// Trials fitted.
    pub trials: usize,
    /// Log-likelihood at the fit.
    pub log_likelihood: f64,
}

impl Psychometric {
    /// Probability of a correct answer at `t`.
    pub fn p_correct(&self, t: f64) -> f64 {
        weibull(t, self.alpha, self.beta, self.lapse)
    }

    /// The `t` answered correctly with probability `p` (in the open range
    /// between chance and `1 - lapse`).
    pub fn t_at(&self, p: f64) -> Option<f64> {
        let g = (p - 0.5) / (0.5 - self.lapse);
        if !(g > 0.0 && g < 1.0) {
            return None;
        }
        Some(self.alpha * (-(1.0 - g).ln()).powf(1.0 / self.beta))
    }

    /// Maximum-likelihood fit to `(t, correct)` pairs.
    pub fn fit(trials: &[(f64, bool)]) -> Result<Psychometric> {
        let usable: Vec<(f64, bool)> = trials
            .iter()
            .copied()
            .filter(|(t, _)| t.is_finite() && *t > 0.0)
            .collect();
        if usable.len() < 2 {
            return Err(Error::Fit("need at least two trials with t_L > 0".into()));
        }
        let mut ts: Vec<f64> = usable.iter().map(|p| p.0).collect();
        ts.sort_by(f64::total_cmp);
        let median = ts[ts.len() / 2];
        let nll = |x: &[f64; 2]| {
            let (a, b) = (x[0].exp(), x[1].exp());
            if b.is_nan() || b >= 50.0 {
                return f64::INFINITY;
            }
            let mut s = 0.0;
            for &(t, ok) in &usable {
                let p = weibull(t, a, b, LAPSE).clamp(1e-12, 1.0 - 1e-12);
                s -= if ok { p.ln() } else { (1.0 - p).ln() };
            }
            s
        };
        let (x, v) = nelder_mead(nll, [median.ln(), 2f64.ln()], [0.3, 0.5], 2000);
        if !v.is_finite() {
            return Err(Error::Fit("the likelihood did not converge".into()));
        }
        Ok(Psychometric {
            alpha: x[0].exp(),
            beta: x[1].exp(),
            lapse: LAPSE,
            trials: usable.len(),
            log_likelihood: -v,
        })
    }
}

fn weibull(t: f64, alpha: f64, beta: f64, lapse: f64) -> f64 {
    if t <= 0.0 {
        return 0.5;
    }
    0.5 + (0.5 - lapse) * (1.0 - (-(t / alpha).powf(beta)).exp())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::staircase::Rng;

    #[test]
    fn normal_cdf_known_values() {
        assert!((normal_cdf(0.0) - 0.5).abs() < 1e-7);
        assert!((normal_cdf(1.959_964) - 0.975).abs() < 1e-6);
        assert!((normal_cdf(-1.0) - 0.158_655_25).abs() < 1e-6);
    }

    #[test]
    fn nelder_mead_finds_a_quadratic_minimum() {
        let (x, v) = nelder_mead(
            |x: &[f64; 2]| (x[0] - 3.0).powi(2) + 10.0 * (x[1] + 1.0).powi(2),
            [0.0, 0.0],
            [1.0, 1.0],
            1000,
        );
        assert!((x[0] - 3.0).abs() < 1e-5 && (x[1] + 1.0).abs() < 1e-5 && v < 1e-9);
    }

    #[test]
    fn psychometric_fit_recovers_a_known_observer() {
        let truth = Psychometric {
            alpha: 0.012,
            beta: 3.0,
            lapse: LAPSE,
            trials: 0,
            log_likelihood: 0.0,
        };
        let mut rng = Rng::new(5);
        let mut data = Vec::new();
        for rep in 0..400 {
            let t = 0.002 * f64::from(1 + rep % 15);
            data.push((t, rng.next_f64() < truth.p_correct(t)));
        }
        let fit = Psychometric::fit(&data).unwrap();
        assert!((fit.alpha - 0.012).abs() < 0.002, "{fit:?}");
        assert!(fit.beta > 1.5 && fit.beta < 6.0, "{fit:?}");
        let t70 = fit.t_at(std::f64::consts::FRAC_1_SQRT_2).unwrap();
        let want = truth.t_at(std::f64::consts::FRAC_1_SQRT_2).unwrap();
        assert!((t70 - want).abs() < 0.002, "{t70} vs {want}");
        assert_eq!(fit, Psychometric::fit(&data).unwrap(), "deterministic");
        assert!(Psychometric::fit(&[(0.01, true)]).is_err());
    }
}
