//! One compact frame per sample for the whole swarm, on `swarm/{run}/world/frame`
//! (published only while someone subscribes): what a live view draws, so a
//! viewer of 500 vehicles gets one message a sample instead of 500.

use serde::{Deserialize, Serialize};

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
