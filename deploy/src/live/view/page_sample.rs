//! What the page gets for one sample, the same live and in replay: a compact
//! [`PageSample`] built from the world's [`SwarmFrame`] (or from a run directory's
//! rows), with the swarm's metrics for the plots and the pairs that came close,
//! computed once here rather than in every page.

use scentswarm_protocol::{Close, Scene, SwarmFrame, SwarmMetrics, VehicleStatus};
use serde::Serialize;

/// One vehicle, as an array: `[id, x_c, y_c, theta, x_p, y_p, status, neighbour,
/// u1, u2, lost]`. Status: 0 running, 1 stale, 2 gone, 3 cut. Neighbour: its id,
/// or -1 when none was sensed. Lost: bit 0 the Sense, bit 1 the Cmd.
pub type ViewVehicle = (u32, f64, f64, f64, f64, f64, u8, i64, f64, f64, u8);

/// What a vehicle measured: `[phi, range, alpha]` (range and alpha
/// null without a neighbour in range).
pub type ViewSense = (f64, Option<f64>, Option<f64>);

/// One sample, as the page draws it.
#[derive(Debug, Clone, Serialize)]
pub struct PageSample {
    /// Sample index.
    pub tick: u64,
    /// Simulated time, s.
    pub t: f64,
    /// Every vehicle, in scenario order.
    pub v: Vec<ViewVehicle>,
    /// Mean distance of the points P to the goal, m.
    pub mean_goal_distance: f64,
    /// Smallest distance between two axle centres, m (none with one vehicle).
    pub min_separation: Option<f64>,
    /// Messages lost this sample (Senses and Cmds).
    pub lost: u32,
    /// The pairs that came close.
    pub close: Vec<Close>,
    /// What each vehicle measured.
    pub sense: Vec<ViewSense>,
}

/// The code of a status on the page.
pub fn status_code(s: VehicleStatus) -> u8 {
    match s {
        VehicleStatus::Running => 0,
        VehicleStatus::Stale => 1,
        VehicleStatus::Gone => 2,
        VehicleStatus::Cut => 3,
    }
}

impl PageSample {
    /// The page's frame of `f`.
    pub fn of(f: &SwarmFrame, scene: &Scene) -> Self {
        let v: Vec<ViewVehicle> = f
            .vehicles
            .iter()
            .map(|x| {
                (
                    x.id,
                    x.x_c,
                    x.y_c,
                    x.theta,
                    x.x_p,
                    x.y_p,
                    status_code(x.status),
                    x.neighbour.map_or(-1, i64::from),
                    x.u[0],
                    x.u[1],
                    u8::from(x.sense_lost) | (u8::from(x.cmd_lost) << 1),
                )
            })
            .collect();
        let m = SwarmMetrics::of(f, scene);
        Self {
            tick: f.tick,
            t: f.t,
            v,
            mean_goal_distance: m.mean_goal_distance,
            min_separation: m.min_separation,
            lost: m.lost,
            close: m.close,
            sense: f
                .vehicles
                .iter()
                .map(|x| {
                    let c = x.sense.contact;
                    (
                        x.sense.goal_bearing,
                        c.map(|c| c.range_m),
                        c.map(|c| c.bearing),
                    )
                })
                .collect(),
        }
    }
}
