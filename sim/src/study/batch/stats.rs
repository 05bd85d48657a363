//! Sample statistics for batch summaries: mean, sample standard deviation and the Student t
//! confidence interval of the mean.
//!
//! The t quantile is computed exactly (to floating-point precision) from the closed-form
//! distribution function of Student's t for an integer number of degrees of freedom,
//! Abramowitz & Stegun, *Handbook of Mathematical Functions*, eqs. 26.7.3 (odd ν) and 26.7.4
//! (even ν), inverted by bisection. No tables, no approximations.

use std::f64::consts::FRAC_PI_2;

/// Mean, spread and confidence interval of a sample, in the sample's own unit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stats {
    /// Sample size.
    pub n: usize,
    /// Arithmetic mean.
    pub mean: f64,
    /// Sample standard deviation (divisor n − 1); `None` for n = 1.
    pub std: Option<f64>,
    /// Half-width of the two-sided 95 % confidence interval of the mean,
    /// t(0.975, n − 1) · std / √n; `None` for n = 1.
    pub ci95_half_width: Option<f64>,
}

impl Stats {
    /// Statistics of `xs`, summed in the given order (so the result depends only on the
    /// values and their order, never on threads); `None` for an empty sample.
    pub fn of(xs: &[f64]) -> Option<Self> {
        let n = xs.len();
        if n == 0 {
            return None;
        }
        let mean = xs.iter().sum::<f64>() / n as f64;
        if n == 1 {
            return Some(Self {
                n,
                mean,
                std: None,
                ci95_half_width: None,
            });
        }
        // Two-pass variance: no cancellation when the spread is small against the mean.
        let ss: f64 = xs.iter().map(|x| (x - mean) * (x - mean)).sum();
        let std = (ss / (n - 1) as f64).sqrt();
        let df = u32::try_from(n - 1).unwrap_or(u32::MAX);
        let half = student_t_two_sided(0.95, df) * std / (n as f64).sqrt();
        Some(Self {
            n,
            mean,
            std: Some(std),
            ci95_half_width: Some(half),
        })
    }

    /// The 95 % confidence interval of the mean, `(low, high)`; `None` for n = 1.
    pub fn ci95(&self) -> Option<(f64, f64)> {
        self.ci95_half_width.map(|h| (self.mean - h, self.mean + h))
    }

    /// [`Stats::ci95`] for a quantity that cannot be negative (an RMSE, an energy): the part
    /// of the interval below 0 cut off. The mean lies in [0, ∞), so the cut interval covers
    /// it whenever the whole one does: still at least 95 %.
    pub fn ci95_of_non_negative(&self) -> Option<(f64, f64)> {
        self.ci95().map(|(low, high)| (low.max(0.0), high))
    }
}

/// The two-sided Student t critical value: the t with P(|T| < t) = `confidence` for `df`
/// degrees of freedom (for example 12.706 for 0.95 and df = 1; 1.960 as df → ∞).
/// `confidence` outside (0, 1) or `df` = 0 give NaN.
pub fn student_t_two_sided(confidence: f64, df: u32) -> f64 {
    if df == 0 || !(confidence > 0.0 && confidence < 1.0) {
        return f64::NAN;
    }
    // A(t | ν) is increasing in θ = atan(t / √ν) ∈ [0, π/2): bisect on θ, a bounded interval.
    let (mut lo, mut hi) = (0.0_f64, FRAC_PI_2);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if central_probability(mid, df) < confidence {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    f64::from(df).sqrt() * (0.5 * (lo + hi)).tan()
}

/// A(t | ν) = P(|T| < t) for Student's t with ν = `df` degrees of freedom, as a function of
/// θ = atan(t / √ν): Abramowitz & Stegun 26.7.3 (ν odd) and 26.7.4 (ν even).
fn central_probability(theta: f64, df: u32) -> f64 {
    let (s, c) = theta.sin_cos();
    let c2 = c * c;
    if df % 2 == 1 {
        // (2/π) [θ + sinθ (cosθ + (2/3) cos³θ + … + (2·4⋯(ν−3))/(1·3⋯(ν−2)) cos^(ν−2)θ)]
        let mut sum = 0.0;
        if df > 1 {
            let mut term = c;
            sum = term;
            for k in 1..=(df - 3) / 2 {
                let k = f64::from(k);
                term *= 2.0 * k / (2.0 * k + 1.0) * c2;
                sum += term;
            }
        }
        (theta + s * sum) / FRAC_PI_2
    } else {
        // sinθ [1 + (1/2) cos²θ + (1·3)/(2·4) cos⁴θ + … + (1·3⋯(ν−3))/(2·4⋯(ν−2)) cos^(ν−2)θ]
        let mut term = 1.0;
        let mut sum = term;
        for k in 1..=(df - 2) / 2 {
            let k = f64::from(k);
            term *= (2.0 * k - 1.0) / (2.0 * k) * c2;
            sum += term;
        }
        s * sum
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two-sided 95 % critical values t(0.975, ν) from the standard printed tables
    /// (e.g. NIST/SEMATECH e-Handbook, table 1.3.6.7.2), 3 decimals.
    #[test]
    fn t_quantile_matches_printed_table() {
        let table = [
            (1, 12.706),
            (2, 4.303),
            (3, 3.182),
            (4, 2.776),
            (5, 2.571),
            (9, 2.262),
            (10, 2.228),
            (19, 2.093),
            (29, 2.045),
            (30, 2.042),
            (100, 1.984),
        ];
        for (df, t) in table {
            let got = student_t_two_sided(0.95, df);
            assert!((got - t).abs() < 6e-4, "df {df}: {got} vs table {t}");
        }
    }

    #[test]
    fn t_quantile_closed_forms_for_one_and_two_degrees_of_freedom() {
        // ν = 1 is the Cauchy distribution: t = tan(π p / 2).
        let cauchy = (0.95 * FRAC_PI_2).tan();
        assert!((student_t_two_sided(0.95, 1) - cauchy).abs() < 1e-9);
        // ν = 2: P(|T| < t) = t / √(2 + t²)  ⇒  t = √(2 p² / (1 − p²)).
        let p: f64 = 0.9;
        let two = (2.0 * p * p / (1.0 - p * p)).sqrt();
        assert!((student_t_two_sided(p, 2) - two).abs() < 1e-9);
    }

    #[test]
    fn t_quantile_tends_to_the_normal_quantile() {
        // z(0.975) = 1.959964 (normal distribution); t(0.975, 10⁴) = 1.960201.
        let t = student_t_two_sided(0.95, 10_000);
        assert!((t - 1.960_201).abs() < 1e-5, "{t}");
    }

    #[test]
    fn t_quantile_rejects_meaningless_arguments() {
        assert!(student_t_two_sided(0.95, 0).is_nan());
        assert!(student_t_two_sided(1.0, 5).is_nan());
        assert!(student_t_two_sided(0.0, 5).is_nan());
    }

    #[test]
    fn stats_of_a_small_sample_by_hand() {
        // 2, 4, 4, 4, 5, 5, 7, 9: mean 5, Σ(x − 5)² = 32, s = √(32/7) = 2.13809,
        // t(0.975, 7) = 2.365 (table) ⇒ half-width 2.365 · 2.13809 / √8 = 1.7878.
        let s = Stats::of(&[2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0]).unwrap();
        assert_eq!(s.n, 8);
        assert!((s.mean - 5.0).abs() < 1e-12);
        assert!((s.std.unwrap() - 2.138_090).abs() < 1e-6);
        let (lo, hi) = s.ci95().unwrap();
        assert!((hi - lo - 2.0 * 1.7878).abs() < 2e-3, "{lo} {hi}");
    }

    /// Two RMSEs of 1 and 20 cm: mean 10.5 cm, s = 13.435 cm, t(0.975, 1) = 12.706 ⇒
    /// half-width 120.71 cm, an interval from −110.2 cm, which the non-negative one starts at 0.
    #[test]
    fn an_interval_of_a_non_negative_quantity_stops_at_zero() {
        let s = Stats::of(&[0.01, 0.20]).unwrap();
        let (lo, hi) = s.ci95().unwrap();
        assert!(
            (lo + 1.1021).abs() < 1e-3 && (hi - 1.3121).abs() < 1e-3,
            "{lo} {hi}"
        );
        assert_eq!(s.ci95_of_non_negative(), Some((0.0, hi)));
        let tight = Stats::of(&[0.10, 0.11]).unwrap();
        assert_eq!(tight.ci95_of_non_negative(), tight.ci95());
    }

    #[test]
    fn stats_of_one_value_have_no_spread() {
        let s = Stats::of(&[0.25]).unwrap();
        assert_eq!((s.n, s.mean, s.std, s.ci95()), (1, 0.25, None, None));
        assert!(Stats::of(&[]).is_none());
    }
}
