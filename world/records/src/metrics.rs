//! What metrics.json holds (model.md §4): the swarm's figures ([`Summary`]) and
//! each vehicle's ([`VehicleMetrics`]). The world accumulates them as it steps.

pub use scentswarm_protocol::Summary;
use serde::{Deserialize, Serialize};

/// Distance from the goal that counts as arrived, metres.
pub const ARRIVAL_RADIUS_M: f64 = 2.0;
/// Success needs the mean final distance to be at most this share of the mean initial one.
pub const SUCCESS_DISTANCE_RATIO: f64 = 0.25;

/// Per-vehicle figures.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VehicleMetrics {
    /// Distance of P to the goal at t = 0, m.
    pub initial_distance_m: f64,
    /// Distance of P to the goal at the end, m.
    pub final_distance_m: f64,
    /// First sample time with P within 2 m of the goal, s.
    pub time_to_2m_s: Option<f64>,
    /// Length of P's path (chords between samples), m.
    pub path_length_m: f64,
    /// Total |Δθ| over the run, rad.
    pub total_turn_rad: f64,
    /// Mean over samples of ½(|Δu1| + |Δu2|), m/s.
    pub mean_abs_du_m_s: f64,
    /// Mean ½(|Δu1| + |Δu2|) over the samples before first arrival (the whole run if none), m/s.
    pub approach_mean_abs_du_m_s: f64,
    /// |Δθ| per metre of P's path before first arrival (the whole run if none), rad/m.
    pub approach_turn_per_metre_rad_m: f64,
    /// max over t of (P(t) − g)·d̂₀, d̂₀ the unit vector from P(0) to the goal, m.
    pub overshoot_m: f64,
    /// RMS distance to the goal from first arrival on, m.
    pub rms_after_arrival_m: Option<f64>,
    /// Samples lost on the way to the vehicle.
    pub lost_samples: u64,
    /// Commands lost on the way to the world.
    pub lost_commands: u64,
    /// Times the world stopped the vehicle for want of commands.
    pub stale_stops: u64,
}

/// What metrics.json holds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunMetrics {
    /// Swarm-wide figures.
    pub summary: Summary,
    /// Per-vehicle figures, in scenario order, with ids.
    pub vehicles: Vec<(u32, VehicleMetrics)>,
}
