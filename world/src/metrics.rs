//! Run metrics (model.md §4): convergence, separation and collisions, smoothness,
//! overshoot and link losses, accumulated sample by sample into the
//! [`RunMetrics`] that metrics.json holds.

use scentswarm_model::{Point, Pose, WheelSpeeds};
use scentswarm_protocol::Summary;
use scentswarm_records::metrics::{
    ARRIVAL_RADIUS_M, RunMetrics, SUCCESS_DISTANCE_RATIO, VehicleMetrics,
};
use serde::{Deserialize, Serialize};
use std::collections::BTreeSet;

/// Smoothness sums over the samples before first arrival.
#[derive(Debug, Clone, Copy, Default, Serialize, Deserialize)]
struct Approach {
    du_sum: f64,
    du_count: u64,
    path: f64,
    turn: f64,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub(crate) struct VehicleAcc {
    initial: f64,
    current: f64,
    toward_goal: (f64, f64),
    #[serde(with = "fixed_size")]
    arrival: Option<f64>,
    path: f64,
    turn: f64,
    du_sum: f64,
    du_count: u64,
    prev_cmd: Option<WheelSpeeds>,
    approach: Approach,
    overshoot: f64,
    after_sq: f64,
    after_count: u64,
    lost_samples: u64,
    lost_commands: u64,
    stale_stops: u64,
}

/// Accumulates metrics as the world steps.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub(crate) struct MetricsAccumulator {
    goal: Point,
    vehicles: Vec<VehicleAcc>,
    #[serde(with = "fixed_size")]
    min_separation: Option<f64>,
    collided_pairs: BTreeSet<(u32, u32)>,
    collision_events: u64,
    last_t: f64,
}

/// An `Option<f64>` as a presence flag and a value, whether present or not: the
/// world's checkpoint then has the same size on the first sample as on the
/// millionth (a vehicle's arrival must not make it grow).
mod fixed_size {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    pub(super) fn serialize<S: Serializer>(v: &Option<f64>, s: S) -> Result<S::Ok, S::Error> {
        (v.is_some(), v.unwrap_or(0.0)).serialize(s)
    }

    pub(super) fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<f64>, D::Error> {
        let (present, x) = <(bool, f64)>::deserialize(d)?;
        Ok(present.then_some(x))
    }
}

impl VehicleAcc {
    /// Counts a lost sample, lost command or stale stop.
    pub(crate) fn count_loss(&mut self, sample: bool, command: bool, stale: bool) {
        self.lost_samples += u64::from(sample);
        self.lost_commands += u64::from(command);
        self.stale_stops += u64::from(stale);
    }

    /// The controlled point at sample time t (every sample).
    pub(crate) fn observe_point(&mut self, g: Point, t: f64, p: Point) {
        let d = p.distance(g);
        self.current = d;
        let proj = (p.x - g.x) * self.toward_goal.0 + (p.y - g.y) * self.toward_goal.1;
        self.overshoot = self.overshoot.max(proj);
        if self.arrival.is_none() && d <= ARRIVAL_RADIUS_M {
            self.arrival = Some(t);
        }
        if self.arrival.is_some() {
            self.after_sq += d * d;
            self.after_count += 1;
        }
    }

    /// The command held over an interval and the motion over it.
    pub(crate) fn observe_interval(
        &mut self,
        w: &WheelSpeeds,
        from: &Pose,
        to: &Pose,
        p0: Point,
        p1: Point,
    ) {
        if let Some(prev) = self.prev_cmd {
            let du = 0.5 * ((w.left - prev.left).abs() + (w.right - prev.right).abs());
            self.du_sum += du;
            self.du_count += 1;
            if self.arrival.is_none() {
                self.approach.du_sum += du;
                self.approach.du_count += 1;
            }
        }
        self.prev_cmd = Some(*w);
        let (ds, dth) = (p0.distance(p1), (to.theta - from.theta).abs());
        self.path += ds;
        self.turn += dth;
        if self.arrival.is_none() {
            self.approach.path += ds;
            self.approach.turn += dth;
        }
    }
}

/// a / b, or 0 when b is 0.
fn ratio(a: f64, b: f64) -> f64 {
    if b > 0.0 { a / b } else { 0.0 }
}

impl MetricsAccumulator {
    /// Starts accumulating from the initial controlled points (the sample at t = 0).
    pub(crate) fn new(points: &[Point], goal: Point) -> Self {
        let vehicles = points
            .iter()
            .map(|p| {
                let d = p.distance(goal);
                let toward = if d > 0.0 {
                    ((goal.x - p.x) / d, (goal.y - p.y) / d)
                } else {
                    (0.0, 0.0)
                };
                VehicleAcc {
                    initial: d,
                    current: d,
                    toward_goal: toward,
                    arrival: None,
                    path: 0.0,
                    turn: 0.0,
                    du_sum: 0.0,
                    du_count: 0,
                    prev_cmd: None,
                    approach: Approach::default(),
                    // observe_point at t = 0 raises it to the first projection, −d.
                    overshoot: f64::NEG_INFINITY,
                    after_sq: 0.0,
                    after_count: 0,
                    lost_samples: 0,
                    lost_commands: 0,
                    stale_stops: 0,
                }
            })
            .collect();
        let mut acc = Self {
            goal,
            vehicles,
            min_separation: None,
            collided_pairs: BTreeSet::new(),
            collision_events: 0,
            last_t: 0.0,
        };
        for (i, p) in points.iter().enumerate() {
            acc.observe_point(i, 0.0, *p);
        }
        acc
    }

    /// Least centre distance seen so far, m.
    pub(crate) fn min_separation_m(&self) -> Option<f64> {
        self.min_separation
    }

    /// Pairs that have collided so far.
    #[cfg(test)]
    pub(crate) fn collisions(&self) -> usize {
        self.collided_pairs.len()
    }

    pub(crate) fn observe_separation(&mut self, d: f64) {
        if d.is_finite() {
            self.min_separation = Some(self.min_separation.map_or(d, |m| m.min(d)));
        }
    }

    pub(crate) fn observe_collision(&mut self, pair: (u32, u32)) {
        self.collided_pairs.insert(pair);
        self.collision_events += 1;
    }

    /// Vehicle i's controlled point at sample time t (every vehicle, every sample).
    pub(crate) fn observe_point(&mut self, i: usize, t: f64, p: Point) {
        self.last_t = t;
        let g = self.goal;
        self.vehicles[i].observe_point(g, t, p);
    }

    /// The clock of the figures: the sample time of the points last observed.
    pub(crate) fn set_time(&mut self, t: f64) {
        self.last_t = t;
    }

    /// Each vehicle's figures, in scenario order (for updates spread over
    /// threads: each vehicle's are its own), and the goal.
    pub(crate) fn vehicles_mut(&mut self) -> (&mut [VehicleAcc], Point) {
        (&mut self.vehicles, self.goal)
    }

    /// Vehicle `i`'s commands lost and stops for want of them, so far.
    pub(crate) fn command_losses(&self, i: usize) -> (u64, u64) {
        let v = &self.vehicles[i];
        (v.lost_commands, v.stale_stops)
    }

    /// The figures so far; `ids` in scenario order.
    pub(crate) fn finish(&self, ids: &[u32]) -> RunMetrics {
        let n = self.vehicles.len();
        let per: Vec<(u32, VehicleMetrics)> = ids
            .iter()
            .zip(&self.vehicles)
            .map(|(&id, v)| {
                (
                    id,
                    VehicleMetrics {
                        initial_distance_m: v.initial,
                        final_distance_m: v.current,
                        time_to_2m_s: v.arrival,
                        path_length_m: v.path,
                        total_turn_rad: v.turn,
                        mean_abs_du_m_s: ratio(v.du_sum, v.du_count as f64),
                        approach_mean_abs_du_m_s: ratio(
                            v.approach.du_sum,
                            v.approach.du_count as f64,
                        ),
                        approach_turn_per_metre_rad_m: ratio(v.approach.turn, v.approach.path),
                        overshoot_m: v.overshoot,
                        rms_after_arrival_m: (v.after_count > 0)
                            .then(|| (v.after_sq / v.after_count as f64).sqrt()),
                        lost_samples: v.lost_samples,
                        lost_commands: v.lost_commands,
                        stale_stops: v.stale_stops,
                    },
                )
            })
            .collect();
        let mean = |f: &dyn Fn(&VehicleMetrics) -> f64| {
            if n == 0 {
                0.0
            } else {
                per.iter().map(|(_, m)| f(m)).sum::<f64>() / n as f64
            }
        };
        let max = |f: &dyn Fn(&VehicleMetrics) -> f64| {
            per.iter()
                .map(|(_, m)| f(m))
                .fold(f64::NEG_INFINITY, f64::max)
        };
        let arrivals: Vec<f64> = per.iter().filter_map(|(_, m)| m.time_to_2m_s).collect();
        let rms: Vec<f64> = per
            .iter()
            .filter_map(|(_, m)| m.rms_after_arrival_m)
            .collect();
        let sum = |f: &dyn Fn(&VehicleAcc) -> f64| self.vehicles.iter().map(f).sum::<f64>();
        let du_total: f64 = self.vehicles.iter().map(|v| v.du_sum).sum();
        let du_count: u64 = self.vehicles.iter().map(|v| v.du_count).sum();
        let path_total: f64 = self.vehicles.iter().map(|v| v.path).sum();
        let turn_total: f64 = self.vehicles.iter().map(|v| v.turn).sum();
        let mean_initial = mean(&|m| m.initial_distance_m);
        let mean_final = mean(&|m| m.final_distance_m);
        let collisions = self.collided_pairs.len();
        let summary = Summary {
            vehicles: n,
            duration_s: self.last_t,
            mean_initial_distance_m: mean_initial,
            mean_final_distance_m: mean_final,
            max_final_distance_m: max(&|m| m.final_distance_m),
            arrived: arrivals.len(),
            mean_time_to_2m_s: (!arrivals.is_empty())
                .then(|| arrivals.iter().sum::<f64>() / arrivals.len() as f64),
            max_time_to_2m_s: (arrivals.len() == n && n > 0)
                .then(|| arrivals.iter().copied().fold(0.0, f64::max)),
            min_separation_m: self.min_separation,
            collisions,
            collision_events: self.collision_events,
            mean_abs_du_m_s: ratio(du_total, du_count as f64),
            turn_per_metre_rad_m: ratio(turn_total, path_total),
            approach_mean_abs_du_m_s: ratio(
                sum(&|v| v.approach.du_sum),
                sum(&|v| v.approach.du_count as f64),
            ),
            approach_turn_per_metre_rad_m: ratio(
                sum(&|v| v.approach.turn),
                sum(&|v| v.approach.path),
            ),
            path_ratio: mean(&|m| {
                if m.initial_distance_m > 0.0 {
                    m.path_length_m / m.initial_distance_m
                } else {
                    0.0
                }
            }),
            mean_overshoot_m: mean(&|m| m.overshoot_m),
            max_overshoot_m: max(&|m| m.overshoot_m),
            mean_rms_after_arrival_m: (!rms.is_empty())
                .then(|| rms.iter().sum::<f64>() / rms.len() as f64),
            lost_samples: per.iter().map(|(_, m)| m.lost_samples).sum(),
            lost_commands: per.iter().map(|(_, m)| m.lost_commands).sum(),
            stale_stops: per.iter().map(|(_, m)| m.stale_stops).sum(),
            success: collisions == 0 && mean_final <= SUCCESS_DISTANCE_RATIO * mean_initial,
        };
        RunMetrics {
            summary,
            vehicles: per,
        }
    }
}
