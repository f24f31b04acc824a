//! Scenarios (model.md §4): the goal, the vehicles, the run's duration and sample
//! period, parameters, noise and seed.
//!
//! A [`Scenario`] is always valid: it is built by a built-in ([`builtin`]) or read
//! from a TOML file ([`mod@file`]), and every change through [`Scenario::apply`] is
//! checked before it takes effect.

pub mod builtin;
mod error;
pub mod file;
pub mod validate;

use crate::controller::{AndMethod, ControllerKind, KalmanConfig};
use crate::kinematics::{Point, Pose};
use crate::noise::NoiseModel;
use crate::params::VehicleParams;
use serde::{Deserialize, Serialize};
use std::fmt;

pub use error::ScenarioError;

/// A vehicle's identity: unique within a run, stable across processes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(transparent)]
pub struct VehicleId(pub u32);

impl fmt::Display for VehicleId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.0)
    }
}

/// One vehicle's starting state and controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VehicleSpec {
    /// Its id.
    pub id: VehicleId,
    /// Pose at t = 0.
    pub pose: Pose,
    /// Which controller it runs.
    pub controller: ControllerKind,
}

/// A generated arrangement of vehicles, kept so `--agents` and `--seed` can regenerate it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Layout {
    /// `count` vehicles evenly on a circle of `radius_m` around the goal, facing it.
    Ring {
        /// How many vehicles.
        count: u32,
        /// Circle radius, metres (30).
        radius_m: f64,
    },
    /// `count` vehicles uniform in a square of side `side_m` (random headings, at
    /// least 1.5 m apart), placed from the scenario seed.
    Random {
        /// How many vehicles.
        count: u32,
        /// Side of the square, metres; 0 means 6·√count (at least 20).
        side_m: f64,
    },
}

/// What the world does with a vehicle whose command did not come this sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum FailsafePolicy {
    /// Spec §5: hold the last command; after `cmd_timeout_samples` samples
    /// without one, stop the vehicle and flag it stale.
    #[default]
    HoldThenStop,
    /// Hold the last command only as far as the vehicle's own range sensor
    /// leaves room this sample: the vehicle may travel at most half the
    /// clearance its latest (noisy) range measurement guarantees, less the
    /// noise's bound, so that two vehicles that both hold cannot meet. A command
    /// that would go further is scaled down along the same arc (to a stop when
    /// there is no room); after `max_hold_samples` samples without a command
    /// the vehicle stops and is flagged stale. `cmd_timeout_samples` is not used.
    Clearance {
        /// Samples without a command after which the vehicle stops (10).
        max_hold_samples: u32,
    },
}

impl FailsafePolicy {
    /// The policy's name in scenario files.
    pub fn name(&self) -> &'static str {
        match self {
            FailsafePolicy::HoldThenStop => "hold-then-stop",
            FailsafePolicy::Clearance { .. } => "clearance",
        }
    }
}

/// A complete, validated scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// Name, used in reports.
    pub name: String,
    /// Seed of the noise streams (and of the random layout).
    pub seed: u64,
    /// Simulated duration, seconds; a whole number of sample periods.
    pub duration_s: f64,
    /// Sample period T, seconds.
    pub sample_period_s: f64,
    /// The scent source.
    pub goal: Point,
    /// Vehicle parameters.
    pub params: VehicleParams,
    /// AND method of the fuzzy controller.
    pub fuzzy_and: AndMethod,
    /// Measurement noise.
    pub noise: NoiseModel,
    /// EKF tuning of Kalman vehicles.
    pub kalman: KalmanConfig,
    /// Samples without a command after which the world stops a vehicle (3).
    pub cmd_timeout_samples: u32,
    /// What the world does with a vehicle whose command did not come.
    pub failsafe: FailsafePolicy,
    /// Controller of generated vehicles.
    pub default_controller: ControllerKind,
    /// The generator of `vehicles`, if they were generated.
    pub layout: Option<Layout>,
    /// The vehicles, with unique ids.
    pub vehicles: Vec<VehicleSpec>,
    /// Network faults between the world and the agents (model.md §6).
    pub faults: Vec<crate::faults::FaultSpec>,
}

/// Changes requested on the command line, checked and applied together.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Overrides {
    /// Run every vehicle with this controller.
    pub controller: Option<ControllerKind>,
    /// Regenerate the layout with this many vehicles.
    pub agents: Option<u32>,
    /// Use this seed.
    pub seed: Option<u64>,
    /// Use this noise model.
    pub noise: Option<NoiseModel>,
    /// Run for this many seconds.
    pub duration_s: Option<f64>,
}

/// Most vehicles a scenario may hold.
pub const MAX_VEHICLES: u32 = 1_000_000;
/// Longest run, in samples.
pub const MAX_SAMPLES: u64 = 100_000_000;
/// Largest scenario file read, bytes (a million listed vehicles fit).
pub const MAX_FILE_BYTES: u64 = 128 * 1024 * 1024;
/// Most vehicles of a run over processes: one agent each, one router
/// session each (the world's router admits 65 536); bigger swarms run in
/// process (`scentswarm sim`).
pub const MAX_PROCESS_VEHICLES: usize = 65_536;

impl Scenario {
    /// Number of control samples: duration / T.
    pub fn sample_count(&self) -> u64 {
        (self.duration_s / self.sample_period_s).round() as u64
    }

    /// The vehicle's pose in a frame with the goal at the origin (the EKF's frame).
    pub fn pose_relative_to_goal(&self, pose: &Pose) -> Pose {
        Pose {
            x_c: pose.x_c - self.goal.x,
            y_c: pose.y_c - self.goal.y,
            theta: pose.theta,
        }
    }

    /// Applies command-line overrides, all or nothing.
    pub fn apply(&mut self, o: &Overrides) -> Result<(), ScenarioError> {
        let mut next = self.clone();
        if let Some(seed) = o.seed {
            next.seed = seed;
        }
        if let Some(d) = o.duration_s {
            next.duration_s = d;
        }
        if let Some(noise) = o.noise {
            next.noise = noise;
        }
        if let Some(c) = o.controller {
            next.default_controller = c;
        }
        if let Some(n) = o.agents {
            match next.layout.as_mut() {
                Some(Layout::Ring { count, .. } | Layout::Random { count, .. }) => *count = n,
                None => {
                    return Err(ScenarioError::Override {
                        field: "agents".into(),
                        message: format!(
                            "scenario '{}' has a fixed list of {} vehicles; a vehicle count \
                             applies to ring, random and files with a [layout]",
                            self.name,
                            self.vehicles.len()
                        ),
                    });
                }
            }
        }
        if let Some(layout) = next.layout {
            next.vehicles = builtin::generate(&layout, &next)?;
        }
        if let Some(c) = o.controller {
            for v in &mut next.vehicles {
                v.controller = c;
            }
        }
        next.check_timing("duration_s")?;
        next.check_fuzzy_fixed()
            .map_err(|message| ScenarioError::Override {
                field: "controller".into(),
                message,
            })?;
        *self = next;
        Ok(())
    }

    /// A vehicle on `fuzzy-fixed` needs parameters whose wheel speeds fit the
    /// fixed-point table (|u| < 512 mm/s).
    pub fn check_fuzzy_fixed(&self) -> Result<(), String> {
        use crate::controller::{ControllerKind, FuzzyFixed};
        let Some(v) = self
            .vehicles
            .iter()
            .find(|v| v.controller == ControllerKind::FuzzyFixed)
        else {
            return Ok(());
        };
        FuzzyFixed::for_params(self.params)
            .map(|_| ())
            .map_err(|e| format!("vehicle {} runs fuzzy-fixed, but {e}", v.id.0))
    }

    /// Duration and sample period fit together and within limits.
    pub(crate) fn check_timing(&self, field: &str) -> Result<(), ScenarioError> {
        let bad = |message: String| ScenarioError::Override {
            field: field.to_string(),
            message,
        };
        if !(self.duration_s.is_finite() && self.duration_s > 0.0) {
            return Err(bad(format!(
                "duration must be greater than 0 s, got {}",
                self.duration_s
            )));
        }
        let samples = self.duration_s / self.sample_period_s;
        if (samples - samples.round()).abs() > 1e-9 * samples.max(1.0) {
            return Err(bad(format!(
                "duration {} s is not a whole number of sample periods ({} s)",
                self.duration_s, self.sample_period_s
            )));
        }
        if samples.round() as u64 > MAX_SAMPLES {
            return Err(bad(format!(
                "{samples} samples is more than the limit of {MAX_SAMPLES}"
            )));
        }
        Ok(())
    }
}
