//! What the world publishes and answers as JSON: each vehicle's pose every
//! sample on `swarm/{run}/world/pose/{id}`, and the whole state on
//! `swarm/{run}/world/state`.

use super::inbox::LinkCounters;
use crate::metrics::Summary;
use serde::Serialize;

/// One vehicle's pose, as published every sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PoseJson {
    /// Vehicle id.
    pub id: u32,
    /// Sample index.
    pub tick: u64,
    /// Simulated time, s.
    pub t: f64,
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
}

/// One vehicle in the world's state.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct VehicleJson {
    /// Pose.
    #[serde(flatten)]
    pub pose: PoseJson,
    /// Command held, left wheel, m/s.
    pub u1: f64,
    /// Command held, right wheel, m/s.
    pub u2: f64,
    /// Its agent's liveliness token is present.
    pub alive: bool,
    /// Stopped for want of commands.
    pub stale: bool,
    /// Link counters.
    pub link: LinkCounters,
}

/// Lockstep round-trip times so far (publishing the Senses to the last Cmd), ms.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct Timing {
    /// Ticks measured.
    pub ticks: u64,
    /// Median, ms.
    pub p50_ms: f64,
    /// 99th percentile, ms.
    pub p99_ms: f64,
    /// Ticks per second of wall time so far.
    pub ticks_per_s: f64,
}

/// The world's state.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WorldStateJson {
    /// Run name.
    pub run: String,
    /// Scenario name.
    pub scenario: String,
    /// `lockstep` or `realtime`.
    pub clock: String,
    /// Current sample index.
    pub tick: u64,
    /// Last sample index of the run.
    pub last_tick: u64,
    /// Simulated time, s.
    pub t: f64,
    /// `waiting` for agents, `running` or `finished`.
    pub phase: &'static str,
    /// Live agents.
    pub agents_alive: usize,
    /// Metrics so far.
    pub metrics: Summary,
    /// The faults (from the scenario or `ctl/faults`), each marked active or not.
    pub faults: Vec<super::boundary::FaultJson>,
    /// What the faults did so far (absent without faults).
    pub fault_counters: Option<crate::links::FaultCounters>,
    /// Messages on cmd keys of no vehicle of this run.
    pub unknown_commands: u64,
    /// Puts on `ctl/faults` refused (malformed or invalid; each is logged).
    pub fault_requests_rejected: u64,
    /// Round-trip times.
    pub timing: Timing,
    /// Every vehicle.
    pub vehicles: Vec<VehicleJson>,
}

/// p-th percentile (0–100) of a sample, by nearest rank.
pub fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    let rank = ((p / 100.0) * sorted.len() as f64).ceil() as usize;
    sorted[rank.clamp(1, sorted.len()) - 1]
}

#[cfg(test)]
mod tests {
    use super::percentile;

    #[test]
    fn nearest_rank() {
        let xs: Vec<f64> = (1..=100).map(f64::from).collect();
        assert_eq!(percentile(&xs, 50.0), 50.0);
        assert_eq!(percentile(&xs, 99.0), 99.0);
        assert_eq!(percentile(&[3.0], 99.0), 3.0);
        assert_eq!(percentile(&[], 50.0), 0.0);
    }
}
