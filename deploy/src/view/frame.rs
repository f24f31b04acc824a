//! What the page gets for one sample, the same live and in replay: a compact
//! [`ViewFrame`] built from the world's [`Frame`] (or from a run directory's
//! rows), with the swarm's metrics for the plots and the pairs that came close,
//! computed once here rather than in every page.

use scentswarm_common::protocol::{Frame, Scene, VehicleStatus};
use serde::Serialize;

/// One vehicle, as an array: `[id, x_c, y_c, theta, x_p, y_p, status, neighbour,
/// u1, u2, lost]`. Status: 0 running, 1 stale, 2 gone, 3 cut. Neighbour: its id,
/// or -1 when none was sensed. Lost: bit 0 the Sense, bit 1 the Cmd.
pub type ViewVehicle = (u32, f64, f64, f64, f64, f64, u8, i64, f64, f64, u8);

/// What a vehicle measured, in replay: `[phi, range, alpha]` (range and alpha
/// null without a neighbour in range).
pub type ViewSense = (f64, Option<f64>, Option<f64>);

/// Two vehicles closer than [`near_miss_m`]: `[a, b, x, y, d]`, the midpoint of
/// their centres and their distance (a collision when `d` < two body radii).
pub type Close = (u32, u32, f64, f64, f64);

/// One sample, as the page draws it.
#[derive(Debug, Clone, Serialize)]
pub struct ViewFrame {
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
    /// What each vehicle measured (replay only: the world does not publish it).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sense: Option<Vec<ViewSense>>,
}

/// Distance between centres below which two vehicles count as a near miss:
/// two body diameters.
pub fn near_miss_m(scene: &Scene) -> f64 {
    4.0 * scene.params.body_radius_m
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

impl ViewFrame {
    /// The page's frame of `f`.
    pub fn of(f: &Frame, scene: &Scene) -> Self {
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
        let (min_separation, close) = closeness(&v, near_miss_m(scene));
        Self {
            tick: f.tick,
            t: f.t,
            v,
            mean_goal_distance,
            min_separation,
            lost,
            close,
            sense: None,
        }
    }
}

/// The smallest centre distance and the pairs nearer than `near`. Vehicles are
/// sorted by x so that only pairs within `near` in x are compared for closeness;
/// the minimum still looks at every pair it must (it shrinks the window as it goes).
fn closeness(v: &[ViewVehicle], near: f64) -> (Option<f64>, Vec<Close>) {
    let mut order: Vec<usize> = (0..v.len()).collect();
    order.sort_by(|&a, &b| v[a].1.total_cmp(&v[b].1));
    let mut best = f64::INFINITY;
    let mut close = Vec::new();
    for (k, &i) in order.iter().enumerate() {
        for &j in &order[k + 1..] {
            let dx = v[j].1 - v[i].1;
            if dx > best.max(near) {
                break;
            }
            let d = dx.hypot(v[j].2 - v[i].2);
            best = best.min(d);
            if d < near {
                let (a, b) = (v[i].0.min(v[j].0), v[i].0.max(v[j].0));
                close.push((a, b, (v[i].1 + v[j].1) / 2.0, (v[i].2 + v[j].2) / 2.0, d));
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

    fn vehicle(id: u32, x: f64, y: f64) -> ViewVehicle {
        (id, x, y, 0.0, x, y, 0, -1, 0.0, 0.0, 0)
    }

    #[test]
    fn closeness_agrees_with_every_pair() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for n in [0, 1, 2, 5, 60] {
            let v: Vec<ViewVehicle> = (0..n)
                .map(|i| vehicle(i, rng.random_range(0.0..20.0), rng.random_range(0.0..20.0)))
                .collect();
            let (min, close) = closeness(&v, 1.4);
            let mut brute_min = f64::INFINITY;
            let mut brute_close = Vec::new();
            for i in 0..v.len() {
                for j in i + 1..v.len() {
                    let d = (v[j].1 - v[i].1).hypot(v[j].2 - v[i].2);
                    brute_min = brute_min.min(d);
                    if d < 1.4 {
                        brute_close.push((v[i].0, v[j].0));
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
