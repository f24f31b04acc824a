//! Seeded measurement noise (model.md §2).
//!
//! Each vehicle has its own xoshiro256++ generator, seeded with 256 bits drawn
//! from ChaCha8 keyed by the scenario seed on the stream numbered by the vehicle
//! id. Every sample draws exactly three numbers per vehicle, in a fixed order,
//! whether or not a neighbour is in range, so one vehicle's noise never depends
//! on how many vehicles there are, in which order they are processed, or how they
//! are spread over processes. (A generator of 32 bytes, not ChaCha's 300, keeps a
//! hundred thousand vehicles' noise in cache.)

use crate::angle::wrap_two_pi;
use crate::sensing::{Measurement, NeighbourContact};
use rand::{Rng, RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};

/// Shape of the noise distribution.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum NoiseDistribution {
    /// Uniform on `[−w, +w]`: the numbers in [`NoiseModel`] are half-widths (the paper's model).
    Uniform,
    /// Normal with mean 0: the numbers in [`NoiseModel`] are standard deviations.
    Gaussian,
}

/// Measurement noise added by the world to every sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NoiseModel {
    /// Uniform (half-widths) or Gaussian (standard deviations).
    pub distribution: NoiseDistribution,
    /// Noise on the goal bearing φ, degrees (paper: ±90).
    #[serde(deserialize_with = "crate::scenario::validate::non_negative")]
    pub goal_bearing_deg: f64,
    /// Noise on the neighbour bearing α, degrees (paper: ±9).
    #[serde(deserialize_with = "crate::scenario::validate::non_negative")]
    pub neighbour_bearing_deg: f64,
    /// Noise on the neighbour range r, metres (paper: ±0.4).
    #[serde(deserialize_with = "crate::scenario::validate::non_negative")]
    pub neighbour_range_m: f64,
    /// A constant bias added to every goal bearing, degrees (0; used to test the stability lemma).
    #[serde(deserialize_with = "crate::scenario::validate::finite")]
    pub goal_bias_deg: f64,
}

impl NoiseModel {
    /// The paper's noise: uniform ±90° on φ, ±9° on α, ±0.4 m on r.
    pub const PAPER: NoiseModel = NoiseModel {
        distribution: NoiseDistribution::Uniform,
        goal_bearing_deg: 90.0,
        neighbour_bearing_deg: 9.0,
        neighbour_range_m: 0.4,
        goal_bias_deg: 0.0,
    };

    /// No noise and no bias: measurements are ground truth.
    pub const NONE: NoiseModel = NoiseModel {
        distribution: NoiseDistribution::Uniform,
        goal_bearing_deg: 0.0,
        neighbour_bearing_deg: 0.0,
        neighbour_range_m: 0.0,
        goal_bias_deg: 0.0,
    };
}

impl Default for NoiseModel {
    fn default() -> Self {
        Self::PAPER
    }
}

/// Smallest range a noisy measurement may report, metres (model.md §2).
pub const MIN_RANGE_M: f64 = 0.01;

/// One vehicle's noise generator.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct NoiseStream {
    rng: Xoshiro256PlusPlus,
}

impl NoiseStream {
    /// The stream of vehicle `vehicle_id` under scenario seed `seed`.
    pub fn new(seed: u64, vehicle_id: u32) -> Self {
        let mut keyed = ChaCha8Rng::seed_from_u64(seed);
        keyed.set_stream(u64::from(vehicle_id));
        let mut state = [0u8; 32];
        keyed.fill_bytes(&mut state);
        Self {
            rng: Xoshiro256PlusPlus::from_seed(state),
        }
    }

    fn draw(&mut self, distribution: NoiseDistribution, scale: f64) -> f64 {
        match distribution {
            NoiseDistribution::Uniform => scale * (2.0 * self.rng.random::<f64>() - 1.0),
            NoiseDistribution::Gaussian => scale * self.rng.sample::<f64, _>(StandardNormal),
        }
    }

    /// Adds this sample's noise to a true measurement.
    ///
    /// Always draws φ, α and r noise in that order, even without a contact.
    pub fn corrupt(&mut self, model: &NoiseModel, truth: &Measurement) -> Measurement {
        let d = model.distribution;
        let phi_noise = self.draw(d, model.goal_bearing_deg.to_radians());
        let alpha_noise = self.draw(d, model.neighbour_bearing_deg.to_radians());
        let range_noise = self.draw(d, model.neighbour_range_m);
        Measurement {
            goal_bearing: wrap_two_pi(
                truth.goal_bearing + model.goal_bias_deg.to_radians() + phi_noise,
            ),
            contact: truth.contact.map(|c| NeighbourContact {
                range_m: (c.range_m + range_noise).max(MIN_RANGE_M),
                bearing: wrap_two_pi(c.bearing + alpha_noise),
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn truth() -> Measurement {
        Measurement {
            goal_bearing: 1.0,
            contact: Some(NeighbourContact {
                range_m: 0.2,
                bearing: 0.1,
            }),
        }
    }

    #[test]
    fn uniform_noise_stays_within_bounds() {
        let mut s = NoiseStream::new(7, 3);
        for _ in 0..10_000 {
            let m = s.corrupt(&NoiseModel::PAPER, &truth());
            let c = m.contact.expect("contact kept");
            assert!(c.range_m >= MIN_RANGE_M && c.range_m <= 0.6 + 1e-12);
            let dphi = crate::angle::wrap_pi(m.goal_bearing - 1.0);
            assert!(dphi.abs() <= std::f64::consts::FRAC_PI_2 + 1e-12);
        }
    }

    #[test]
    fn streams_are_per_vehicle_and_reproducible() {
        let mut a = NoiseStream::new(1, 0);
        let mut b = NoiseStream::new(1, 0);
        let mut other = NoiseStream::new(1, 1);
        let x = a.corrupt(&NoiseModel::PAPER, &truth());
        assert_eq!(x, b.corrupt(&NoiseModel::PAPER, &truth()));
        assert_ne!(x, other.corrupt(&NoiseModel::PAPER, &truth()));
    }

    #[test]
    fn contact_or_not_draws_the_same_amount() {
        let mut with = NoiseStream::new(5, 2);
        let mut without = NoiseStream::new(5, 2);
        let none = Measurement {
            goal_bearing: 1.0,
            contact: None,
        };
        with.corrupt(&NoiseModel::PAPER, &truth());
        without.corrupt(&NoiseModel::PAPER, &none);
        assert_eq!(with, without);
    }

    #[test]
    fn no_noise_is_identity() {
        let mut s = NoiseStream::new(9, 9);
        let m = s.corrupt(&NoiseModel::NONE, &truth());
        assert_eq!(m, truth());
    }
}
