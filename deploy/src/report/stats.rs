//! Summary statistics over seeds: mean and 95% confidence interval (Student's t).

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
    let n = xs.len();
    let mean = mean(xs);
    if n == 0 {
        return Estimate {
            mean,
            half_width: f64::NAN,
            n,
        };
    }
    if n < 2 {
        return Estimate {
            mean,
            half_width: f64::NAN,
            n,
        };
    }
    let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
    let t = StudentsT::new(0.0, 1.0, (n - 1) as f64)
        .map(|d| d.inverse_cdf(0.975))
        .unwrap_or(f64::NAN);
    Estimate {
        mean,
        half_width: t * (var / n as f64).sqrt(),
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
}
