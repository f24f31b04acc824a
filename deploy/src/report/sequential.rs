//! Verdicts that settle: how a claim about per-seed differences is judged,
//! with seeds added in rounds until it is decided.
//!
//! A claim says a difference lies on one side of zero ("fuzzy − exact is
//! lower"). Its interval is either a confidence sequence ([`Method::Sequential`],
//! valid however many rounds are looked at) or, with `--seeds N`, the fixed-N
//! Student's t interval ([`Method::Fixed`]); a claim over k metrics gives each
//! interval the level α/k (Bonferroni), so the claim's verdict errs with
//! probability at most α. Each metric reads as on the claimed side, on the
//! opposite side, inside its equivalence margin (no difference that matters,
//! `docs/model.md` §4), or open; the claim then holds (every metric on the
//! claimed side), does not hold (one opposite, or one inside its margin), or
//! is undecided.

use crate::report::stats::{Estimate, confidence_sequence, estimate_at};
use serde::Serialize;

/// The error rate each verdict is held to.
pub const ALPHA: f64 = 0.05;

/// The sample size the confidence sequence is narrowest near.
pub const TUNED_FOR_SEEDS: f64 = 1000.0;

/// How a claim's intervals are made.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Method {
    /// Seeds added in rounds: a confidence sequence, valid at every look.
    Sequential,
    /// A fixed number of seeds chosen beforehand: Student's t interval.
    Fixed,
}

impl Method {
    /// The interval of the mean of `xs` at level 1 − `alpha`.
    pub fn interval(self, xs: &[f64], alpha: f64) -> Estimate {
        match self {
            Method::Sequential => confidence_sequence(xs, alpha, TUNED_FOR_SEEDS),
            Method::Fixed => estimate_at(xs, alpha),
        }
    }
}

/// Which side of zero a claim puts a difference on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// Below zero (a − b lower: "smoother", "overshoots less").
    Below,
    /// Above zero ("overshoots").
    Above,
}

/// What one metric's interval says of the claim.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reading {
    /// On the claimed side of zero.
    Claimed,
    /// On the other side.
    Opposite,
    /// Around zero and inside the margin: no difference that matters.
    Absent,
    /// Not yet any of these.
    Open,
}

/// What `e` says of a difference claimed on `side`, with equivalence margin `margin`.
pub fn read(e: &Estimate, side: Side, margin: f64) -> Reading {
    let (lo, hi) = (e.low(), e.high());
    if lo.is_nan() || hi.is_nan() {
        return Reading::Open;
    }
    let (claimed, opposite) = match side {
        Side::Below => (hi < 0.0, lo > 0.0),
        Side::Above => (lo > 0.0, hi < 0.0),
    };
    if claimed {
        Reading::Claimed
    } else if opposite {
        Reading::Opposite
    } else if lo > -margin && hi < margin {
        Reading::Absent
    } else {
        Reading::Open
    }
}

/// A claim's verdict.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// Every metric on the claimed side.
    Holds,
    /// Contradicted: a metric on the other side of zero (or, for a claim
    /// about every seed, a seed that breaks it).
    Contradicted,
    /// A metric inside its margin: no difference that matters.
    Absent,
    /// Not decided with the seeds run.
    Undecided,
}

impl Outcome {
    /// Whether the claim is decided (holds or does not hold).
    pub fn is_decided(self) -> bool {
        self != Outcome::Undecided
    }

    /// The verdict in words.
    pub fn words(self) -> &'static str {
        match self {
            Outcome::Holds => "holds",
            Outcome::Contradicted => "does not hold (contradicted)",
            Outcome::Absent => "does not hold (no difference that matters)",
            Outcome::Undecided => "undecided",
        }
    }
}

/// The verdict of a claim whose metrics read `readings`.
pub fn combine(readings: &[Reading]) -> Outcome {
    if readings.contains(&Reading::Opposite) {
        Outcome::Contradicted
    } else if readings.contains(&Reading::Absent) {
        Outcome::Absent
    } else if readings.iter().all(|&r| r == Reading::Claimed) {
        Outcome::Holds
    } else {
        Outcome::Undecided
    }
}

/// The seed counts of the rounds: `first`, then doubling, up to `max`.
pub fn rounds(first: u32, max: u32) -> Vec<u32> {
    let mut v = vec![first.min(max)];
    while let Some(&n) = v.last() {
        if n >= max {
            break;
        }
        v.push(n.saturating_mul(2).min(max));
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    /// One claim on a metric whose per-seed differences are normal with this
    /// mean and standard deviation 1, judged in rounds: its outcome and the
    /// seeds it took.
    fn settle(mean: f64, margin: f64, seed: u64, max: u32) -> (Outcome, u32) {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let normal = Normal::new(mean, 1.0).expect("a normal");
        let mut xs = Vec::new();
        let mut last = (Outcome::Undecided, 0);
        for n in rounds(100, max) {
            while xs.len() < n as usize {
                xs.push(normal.sample(&mut rng));
            }
            let e = Method::Sequential.interval(&xs, ALPHA);
            last = (combine(&[read(&e, Side::Below, margin)]), n);
            if last.0.is_decided() {
                break;
            }
        }
        last
    }

    #[test]
    fn the_rounds_stop_where_the_effect_says() {
        // A large effect settles at the first round.
        for seed in 0..20 {
            assert_eq!(
                settle(-1.0, 0.05, seed, 6400),
                (Outcome::Holds, 100),
                "seed {seed}"
            );
        }
        // A small one later: an effect of 0.15 standard deviations needs
        // 400 to 1600 seeds (the interval at 100 seeds is ±0.39 of them).
        let small: Vec<(Outcome, u32)> = (0..20)
            .map(|seed| settle(-0.15, 0.05, seed, 6400))
            .collect();
        assert!(small.iter().all(|&(o, _)| o == Outcome::Holds), "{small:?}");
        assert!(
            small.iter().all(|&(_, n)| (400..=1600).contains(&n)),
            "{small:?}"
        );
        // None: inside a margin of 0.1 once the interval is that narrow, and
        // undecided to the cap without a margin.
        let none: Vec<(Outcome, u32)> = (0..20).map(|seed| settle(0.0, 0.1, seed, 6400)).collect();
        assert!(
            none.iter().all(|&(o, n)| o == Outcome::Absent && n >= 800),
            "{none:?}"
        );
        assert_eq!(settle(0.0, 0.0, 3, 1600), (Outcome::Undecided, 1600));
        // Contradicted: the difference is above zero.
        assert_eq!(settle(0.5, 0.05, 1, 6400).0, Outcome::Contradicted);
    }

    #[test]
    fn the_error_rate_over_many_runs_stays_within_alpha() {
        // No true difference: holding, or the opposite, is an error, however
        // many rounds were looked at.
        let reps = 1000;
        let errors = (0..reps)
            .filter(|&seed| {
                let (o, _) = settle(0.0, 0.02, 10_000 + seed, 3200);
                matches!(o, Outcome::Holds | Outcome::Contradicted)
            })
            .count();
        let rate = errors as f64 / reps as f64;
        assert!(rate <= ALPHA, "{errors} errors in {reps}");
        // The fixed-N interval looked at after every round would not stay
        // within it: the reason for the confidence sequence.
        let naive = (0..reps)
            .filter(|&seed| {
                let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(10_000 + seed);
                let normal = Normal::new(0.0, 1.0).expect("a normal");
                let xs: Vec<f64> = (0..3200).map(|_| normal.sample(&mut rng)).collect();
                rounds(100, 3200).iter().any(|&n| {
                    let e = Method::Fixed.interval(&xs[..n as usize], ALPHA);
                    e.high() < 0.0 || e.low() > 0.0
                })
            })
            .count();
        assert!(
            naive > errors && naive as f64 / reps as f64 > ALPHA,
            "{naive} naive errors"
        );
    }

    #[test]
    fn readings_and_rounds() {
        let e = |mean: f64, half_width: f64| Estimate {
            mean,
            half_width,
            n: 100,
        };
        assert_eq!(read(&e(-1.0, 0.5), Side::Below, 0.1), Reading::Claimed);
        assert_eq!(read(&e(-1.0, 0.5), Side::Above, 0.1), Reading::Opposite);
        assert_eq!(read(&e(0.01, 0.05), Side::Below, 0.1), Reading::Absent);
        assert_eq!(read(&e(0.0, 0.5), Side::Below, 0.1), Reading::Open);
        assert_eq!(read(&e(0.0, f64::NAN), Side::Below, 0.1), Reading::Open);
        use Reading::{Absent, Claimed, Open, Opposite};
        assert_eq!(combine(&[Claimed, Claimed]), Outcome::Holds);
        assert_eq!(combine(&[Claimed, Absent]), Outcome::Absent);
        assert_eq!(combine(&[Open, Opposite]), Outcome::Contradicted);
        assert_eq!(combine(&[Claimed, Open]), Outcome::Undecided);
        assert_eq!(rounds(100, 1000), vec![100, 200, 400, 800, 1000]);
        assert_eq!(rounds(100, 100), vec![100]);
        assert_eq!(rounds(500, 100), vec![100]);
    }
}
