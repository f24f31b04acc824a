//! One compact frame per sample for the whole swarm, on `swarm/{run}/world/frame`
//! (published only while someone subscribes): what a live view draws, so a
//! viewer of 500 vehicles gets one message a sample instead of 500.

use crate::controller::ControllerKind;
use crate::kinematics::Point;
use crate::params::VehicleParams;
use crate::scenario::Scenario;
use serde::{Deserialize, Serialize};

/// What stays the same for a whole run, as a viewer needs it to draw one:
/// part of `world/state`, and built from `scenario.toml` in a replay.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Scene {
    /// Scenario name.
    pub scenario: String,
    /// The goal (the scent source), m.
    pub goal: Point,
    /// Vehicle parameters (body radius, offset of P, sensing range, ...).
    pub params: VehicleParams,
    /// Sample period T, s.
    pub sample_period_s: f64,
    /// Length of the run, simulated s.
    pub duration_s: f64,
    /// Samples without a command before the failsafe stops a vehicle.
    pub cmd_timeout_samples: u32,
    /// Each vehicle's id, in scenario order.
    pub ids: Vec<u32>,
    /// Each vehicle's controller, in scenario order.
    pub controllers: Vec<ControllerKind>,
}

impl Scene {
    /// The scene of scenario `s`.
    pub fn of(s: &Scenario) -> Self {
        Self {
            scenario: s.name.clone(),
            goal: s.goal,
            params: s.params,
            sample_period_s: s.sample_period_s,
            duration_s: s.duration_s,
            cmd_timeout_samples: s.cmd_timeout_samples,
            ids: s.vehicles.iter().map(|v| v.id.0).collect(),
            controllers: s.vehicles.iter().map(|v| v.controller).collect(),
        }
    }
}

/// What the world knows of a vehicle's link.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum VehicleStatus {
    /// Its agent is alive and its commands arrive.
    Running,
    /// Stopped by the failsafe for want of commands.
    Stale,
    /// Its agent's liveliness token is gone.
    Gone,
    /// A partition fault cuts it off now.
    Cut,
}

/// One vehicle in a frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FrameVehicle {
    /// Vehicle id.
    pub id: u32,
    /// Axle centre x, m.
    pub x_c: f64,
    /// Axle centre y, m.
    pub y_c: f64,
    /// Heading, rad.
    pub theta: f64,
    /// Controlled point x, m.
    pub x_p: f64,
    /// Controlled point y, m.
    pub y_p: f64,
    /// Command held, left and right wheel, m/s.
    pub u: [f64; 2],
    /// The neighbour it sensed this sample (ground truth), if any was in range.
    pub neighbour: Option<u32>,
    /// Its link's status.
    pub status: VehicleStatus,
    /// This sample's Sense was lost on its way.
    pub sense_lost: bool,
    /// No command arrived for this sample (the held one was applied).
    pub cmd_lost: bool,
}

/// The whole swarm at one sample.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Frame {
    /// Sample index.
    pub tick: u64,
    /// Simulated time, s.
    pub t: f64,
    /// Every vehicle, in scenario order.
    pub vehicles: Vec<FrameVehicle>,
}
