//! Summary statistics over seeds: mean and 95% confidence interval (Student's
//! t) for a fixed number of seeds, and a confidence sequence for seeds added
//! in rounds until a claim settles.

use statrs::distribution::{ContinuousCDF, StudentsT};

/// Mean and 95% confidence half-width of a sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// Sample mean.
    pub mean: f64,
    /// Half-width of the 95% confidence interval of the mean.
    pub half_width: f64,
    /// Sample size.
    pub n: usize,
}

impl Estimate {
    /// Lower end of the interval.
    pub fn low(&self) -> f64 {
        self.mean - self.half_width
    }

    /// Upper end of the interval.
    pub fn high(&self) -> f64 {
        self.mean + self.half_width
    }
}

/// Mean of `xs` (NaN when empty).
pub fn mean(xs: &[f64]) -> f64 {
    if xs.is_empty() {
        return f64::NAN;
    }
    xs.iter().sum::<f64>() / xs.len() as f64
}

/// Mean and 95% CI of `xs`; the half-width is NaN for fewer than two values.
pub fn estimate(xs: &[f64]) -> Estimate {
    estimate_at(xs, 0.05)
}

/// Mean and (1 − `alpha`) CI of `xs` (Student's t); the half-width is NaN
/// for fewer than two values.
pub fn estimate_at(xs: &[f64], alpha: f64) -> Estimate {
    let n = xs.len();
    let mean = mean(xs);
    if n < 2 {
        return Estimate {
            mean,
            half_width: f64::NAN,
            n,
        };
    }
    let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
    let t = StudentsT::new(0.0, 1.0, (n - 1) as f64)
        .map(|d| d.inverse_cdf(1.0 - alpha / 2.0))
        .unwrap_or(f64::NAN);
    Estimate {
        mean,
        half_width: t * (var / n as f64).sqrt(),
        n,
    }
}

/// A (1 − `alpha`) confidence sequence for the mean of `xs`: an interval that
/// covers the true mean at every sample size at once, so seeds may be added
/// and the interval looked at after every round without the error rate
/// growing. This is the asymptotic confidence sequence of Waudby-Smith,
/// Arbour, Sinha, Kennedy and Ramdas, "Time-uniform central limit theory and
/// asymptotic confidence sequences" (Annals of Statistics 52, 2024, Theorem
/// 2.2), with Robbins' normal-mixture boundary:
///
/// ```text
/// mean ± σ̂ · sqrt( 2(nρ² + 1) / (n²ρ²) · ln( sqrt(nρ² + 1) / α ) )
/// ```
///
/// with ρ² = (2 ln(1/α) + ln(1 + 2 ln(1/α))) / `tuned_for`, the usual choice
/// that makes the interval about narrowest at n = `tuned_for` (the authors'
/// `best_rho2_approx`; ρ changes the width, never the validity). At
/// n = `tuned_for` it is about 1.5 times the fixed-n interval. The
/// half-width is NaN for fewer than two values.
pub fn confidence_sequence(xs: &[f64], alpha: f64, tuned_for: f64) -> Estimate {
    let n = xs.len();
    let mean = mean(xs);
    if n < 2 {
        return Estimate {
            mean,
            half_width: f64::NAN,
            n,
        };
    }
    let sd = (xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt();
    let l = -2.0 * alpha.ln();
    let rho2 = (l + (l + 1.0).ln()) / tuned_for;
    let t = n as f64;
    let radius =
        (2.0 * (t * rho2 + 1.0) / (t * t * rho2) * ((t * rho2 + 1.0).sqrt() / alpha).ln()).sqrt();
    Estimate {
        mean,
        half_width: sd * radius,
        n,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_interval() {
        // n = 5, mean 3, sd √2.5, t(0.975, 4) = 2.776.
        let e = estimate(&[1.0, 2.0, 3.0, 4.0, 5.0]);
        assert!((e.mean - 3.0).abs() < 1e-12);
        assert!((e.half_width - 2.776445 * (2.5f64 / 5.0).sqrt()).abs() < 1e-5);
    }

    #[test]
    fn a_confidence_sequence_is_wider_than_the_fixed_interval_and_narrows() {
        let xs: Vec<f64> = (0..4000).map(|i| f64::from(i % 7) - 3.0).collect();
        let at = |n: usize| confidence_sequence(&xs[..n], 0.05, 1000.0);
        let fixed = estimate(&xs[..1000]);
        let ratio = at(1000).half_width / fixed.half_width;
        assert!((1.3..1.8).contains(&ratio), "{ratio}");
        assert!(at(100).half_width > at(1000).half_width);
        assert!(at(1000).half_width > at(4000).half_width);
        assert!(at(1).half_width.is_nan());
    }
}
