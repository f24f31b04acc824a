//! One compact frame per sample for the whole swarm, on `swarm/{run}/world/frame`
//! (published only while someone subscribes): what a live view draws, so a
//! viewer of 500 vehicles gets one message a sample instead of 500.

use scentswarm_model::controller::ControllerKind;
use scentswarm_model::kinematics::Point;
use scentswarm_model::params::VehicleParams;
use scentswarm_model::scenario::Scenario;
use scentswarm_model::sensing::Measurement;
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
pub struct SwarmVehicle {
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
    /// What it measured this sample (with the noise, as sent in its Sense).
    pub sense: Measurement,
    /// Its link's status.
    pub status: VehicleStatus,
    /// This sample's Sense was lost on its way.
    pub sense_lost: bool,
    /// No command arrived for this sample (the held one was applied).
    pub cmd_lost: bool,
}

/// The whole swarm at one sample.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SwarmFrame {
    /// Sample index.
    pub tick: u64,
    /// Simulated time, s.
    pub t: f64,
    /// Every vehicle, in scenario order.
    pub vehicles: Vec<SwarmVehicle>,
}

/// Two vehicles closer than [`near_miss_m`]: `(a, b, x, y, d)`, the midpoint of
/// their centres and their distance (a collision when `d` < two body radii).
pub type Close = (u32, u32, f64, f64, f64);

/// Distance between centres below which two vehicles count as a near miss:
/// two body diameters.
pub fn near_miss_m(scene: &Scene) -> f64 {
    4.0 * scene.params.body_radius_m
}

/// The swarm's metrics at one sample: what the web view plots and what
/// `/metrics` of run.mcap carries.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SwarmMetrics {
    /// Mean distance of the points P to the goal, m.
    pub mean_goal_distance: f64,
    /// Smallest distance between two axle centres, m (none with one vehicle).
    pub min_separation: Option<f64>,
    /// Messages lost this sample (Senses and Cmds).
    pub lost: u32,
    /// The pairs nearer than [`near_miss_m`], by ids.
    pub close: Vec<Close>,
}

impl SwarmMetrics {
    /// The metrics of `f`.
    pub fn of(f: &SwarmFrame, scene: &Scene) -> Self {
        let n = f.vehicles.len().max(1) as f64;
        let mean_goal_distance = f
            .vehicles
            .iter()
            .map(|x| (x.x_p - scene.goal.x).hypot(x.y_p - scene.goal.y))
            .sum::<f64>()
            / n;
        let lost = f
            .vehicles
            .iter()
            .map(|x| u32::from(x.sense_lost) + u32::from(x.cmd_lost))
            .sum();
        let (min_separation, close) = closeness(&f.vehicles, near_miss_m(scene));
        Self {
            mean_goal_distance,
            min_separation,
            lost,
            close,
        }
    }
}

/// The smallest centre distance and the pairs nearer than `near`. Vehicles are
/// sorted by x so that only pairs within `near` in x are compared for closeness;
/// the minimum still looks at every pair it must (it shrinks the window as it goes).
fn closeness(v: &[SwarmVehicle], near: f64) -> (Option<f64>, Vec<Close>) {
    let mut order: Vec<usize> = (0..v.len()).collect();
    order.sort_by(|&a, &b| v[a].x_c.total_cmp(&v[b].x_c));
    let mut best = f64::INFINITY;
    let mut close = Vec::new();
    for (k, &i) in order.iter().enumerate() {
        for &j in &order[k + 1..] {
            let dx = v[j].x_c - v[i].x_c;
            if dx > best.max(near) {
                break;
            }
            let dy = v[j].y_c - v[i].y_c;
            // A pair farther than both bounds changes neither the minimum
            // nor the close pairs: its squared distance (within a few ulps
            // of the true one, far inside the margin) says so without the
            // hypot, which most pairs of a crowded swarm would cost.
            let bound = best.max(near);
            if dx * dx + dy * dy > bound * bound * (1.0 + 1e-9) {
                continue;
            }
            let d = dx.hypot(dy);
            best = best.min(d);
            if d < near {
                let (a, b) = (v[i].id.min(v[j].id), v[i].id.max(v[j].id));
                let mid = ((v[i].x_c + v[j].x_c) / 2.0, (v[i].y_c + v[j].y_c) / 2.0);
                close.push((a, b, mid.0, mid.1, d));
            }
        }
    }
    close.sort_by_key(|c| (c.0, c.1));
    ((v.len() > 1).then_some(best), close)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    fn vehicle(id: u32, x: f64, y: f64) -> SwarmVehicle {
        SwarmVehicle {
            id,
            x_c: x,
            y_c: y,
            theta: 0.0,
            x_p: x,
            y_p: y,
            u: [0.0, 0.0],
            neighbour: None,
            sense: Measurement {
                goal_bearing: 0.0,
                contact: None,
            },
            status: VehicleStatus::Running,
            sense_lost: false,
            cmd_lost: false,
        }
    }

    #[test]
    fn closeness_agrees_with_every_pair() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        // Spread out, and crowded: 400 in 6 m by 6 m, where most pairs in
        // the sweep's window are skipped by their squared distance.
        for (n, side) in [
            (0, 20.0),
            (1, 20.0),
            (2, 20.0),
            (5, 20.0),
            (60, 20.0),
            (400, 6.0),
        ] {
            let v: Vec<SwarmVehicle> = (0..n)
                .map(|i| vehicle(i, rng.random_range(0.0..side), rng.random_range(0.0..side)))
                .collect();
            let (min, close) = closeness(&v, 1.4);
            let mut brute_min = f64::INFINITY;
            let mut brute_close = Vec::new();
            for i in 0..v.len() {
                for j in i + 1..v.len() {
                    let d = (v[j].x_c - v[i].x_c).hypot(v[j].y_c - v[i].y_c);
                    brute_min = brute_min.min(d);
                    if d < 1.4 {
                        brute_close.push((v[i].id, v[j].id));
                    }
                }
            }
            assert_eq!(min, (n > 1).then_some(brute_min), "n = {n}");
            let pairs: Vec<(u32, u32)> = close.iter().map(|c| (c.0, c.1)).collect();
            brute_close.sort_unstable();
            assert_eq!(pairs, brute_close, "n = {n}");
        }
    }
}
