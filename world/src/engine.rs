//! The world's physics and sensing step.
//!
//! Each sample k: [`World::sense`] measures every vehicle at t = kT (nearest
//! neighbour by a spatial grid, then the vehicle's own noise stream); the caller
//! hands commands to [`World::hold`]; [`World::advance`] moves every vehicle along
//! its exact arc for T under the held command (zero-order hold), checking close
//! pairs for contact every 0.05 s on the way.

use crate::grid::SpatialGrid;
use crate::metrics::MetricsAccumulator;
use scentswarm_common::kinematics::transition;
use scentswarm_common::noise::NoiseStream;
use scentswarm_common::scenario::{Scenario, VehicleId};
use scentswarm_common::sensing::{contact, goal_bearing};
use scentswarm_common::{Measurement, Point, Pose, VehicleParams, WheelSpeeds};
use serde::Serialize;
use std::collections::HashSet;

/// Interval at which body discs are checked along the arcs, seconds (spec §4).
pub const CONTACT_CHECK_INTERVAL_S: f64 = 0.05;

/// Something that happened during a run, as written to events.jsonl.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "event", rename_all = "snake_case")]
pub enum Event {
    /// The run began.
    RunStarted {
        /// Simulated time, s.
        t: f64,
        /// Scenario name.
        scenario: String,
        /// Scenario seed.
        seed: u64,
        /// Number of vehicles.
        vehicles: usize,
    },
    /// Two body discs began to overlap.
    Collision {
        /// Simulated time, s (to the 0.05 s check).
        t: f64,
        /// One vehicle.
        a: VehicleId,
        /// The other vehicle.
        b: VehicleId,
        /// Midpoint of the two centres, m.
        x: f64,
        /// Midpoint of the two centres, m.
        y: f64,
    },
    /// The run ended.
    RunFinished {
        /// Simulated time, s.
        t: f64,
        /// Samples taken.
        samples: u64,
    },
}

/// Ground truth and sensing for every vehicle of a run.
#[derive(Debug, Clone)]
pub struct World {
    params: VehicleParams,
    goal: Point,
    sample_period_s: f64,
    noise_model: scentswarm_common::noise::NoiseModel,
    ids: Vec<VehicleId>,
    poses: Vec<Pose>,
    points: Vec<Point>,
    held: Vec<WheelSpeeds>,
    noise: Vec<NoiseStream>,
    measurements: Vec<Measurement>,
    grid: SpatialGrid,
    close_pairs: Vec<(u32, u32)>,
    overlapping: HashSet<(u32, u32)>,
    metrics: MetricsAccumulator,
    lost: Vec<LinkLoss>,
    tick: u64,
    sensed: bool,
}

/// Whether this sample's Sense or Cmd of a vehicle was lost on the link.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct LinkLoss {
    /// The Sense did not reach the vehicle.
    pub sample: bool,
    /// No Cmd came back in time.
    pub command: bool,
}

impl World {
    /// The world at t = 0 for a scenario.
    pub fn new(s: &Scenario) -> Self {
        let poses: Vec<Pose> = s.vehicles.iter().map(|v| v.pose).collect();
        let points: Vec<Point> = poses.iter().map(|p| p.point_p(s.params.a_m)).collect();
        let n = poses.len();
        Self {
            params: s.params,
            goal: s.goal,
            sample_period_s: s.sample_period_s,
            noise_model: s.noise,
            ids: s.vehicles.iter().map(|v| v.id).collect(),
            metrics: MetricsAccumulator::new(&points, s.goal),
            poses,
            points,
            held: vec![WheelSpeeds::STOP; n],
            noise: s.vehicles.iter().map(|v| NoiseStream::new(s.seed, v.id.0)).collect(),
            measurements: Vec::with_capacity(n),
            grid: SpatialGrid::default(),
            close_pairs: Vec::new(),
            overlapping: HashSet::new(),
            lost: vec![LinkLoss::default(); n],
            tick: 0,
            sensed: false,
        }
    }

    /// Current sample index k.
    pub fn tick(&self) -> u64 {
        self.tick
    }

    /// Current simulated time kT, seconds.
    pub fn time_s(&self) -> f64 {
        self.tick as f64 * self.sample_period_s
    }

    /// Vehicle ids, in scenario order.
    pub fn ids(&self) -> &[VehicleId] {
        &self.ids
    }

    /// True poses now.
    pub fn poses(&self) -> &[Pose] {
        &self.poses
    }

    /// True controlled points P now.
    pub fn points(&self) -> &[Point] {
        &self.points
    }

    /// Commands being held.
    pub fn held(&self) -> &[WheelSpeeds] {
        &self.held
    }

    /// This sample's noisy measurements (after [`World::sense`]).
    pub fn measurements(&self) -> &[Measurement] {
        &self.measurements
    }

    /// This sample's link losses, per vehicle.
    pub fn losses(&self) -> &[LinkLoss] {
        &self.lost
    }

    /// Marks this sample's Sense or Cmd of vehicle `index` as lost, and counts it.
    pub fn mark_lost(&mut self, index: usize, loss: LinkLoss, stale_stop: bool) {
        self.lost[index].sample |= loss.sample;
        self.lost[index].command |= loss.command;
        self.metrics.count_loss(index, loss.sample, loss.command, stale_stop);
    }

    /// The goal.
    pub fn goal(&self) -> Point {
        self.goal
    }

    /// Metrics so far.
    pub fn metrics(&self) -> &MetricsAccumulator {
        &self.metrics
    }

    /// Measures every vehicle at the current sample time; returns the noisy measurements.
    pub fn sense(&mut self) -> &[Measurement] {
        let range2 = self.params.sensing_range_m * self.params.sensing_range_m;
        self.grid.build(&self.points, self.params.sensing_range_m);
        // Pairs whose centres might come closer than the closest seen so far (or
        // touch) during the coming interval get checked along their arcs.
        let reach = 2.0 * self.params.v_max_m_s * self.sample_period_s;
        let floor = self.metrics.min_separation_m().unwrap_or(f64::INFINITY);
        let pair_limit = (floor.max(2.0 * self.params.body_radius_m) + reach)
            .min(self.grid.cell() - 2.0 * self.params.a_m);
        let p_limit2 = (pair_limit + 2.0 * self.params.a_m).powi(2);
        self.close_pairs.clear();
        self.measurements.clear();
        self.lost.fill(LinkLoss::default());
        let mut instant_min = f64::INFINITY;
        for i in 0..self.points.len() {
            let pi = self.points[i];
            let mut best = (usize::MAX, f64::INFINITY);
            let (points, poses, close) = (&self.points, &self.poses, &mut self.close_pairs);
            self.grid.for_each_near(i, points, |j| {
                let d2 = pi.distance_squared(points[j]);
                if d2 < best.1 {
                    best = (j, d2);
                }
                if j > i && d2 < p_limit2 {
                    let dc = poses[i].centre().distance(poses[j].centre());
                    instant_min = instant_min.min(dc);
                    if dc < pair_limit {
                        close.push((i as u32, j as u32));
                    }
                }
            });
            let pose = &self.poses[i];
            let truth = Measurement {
                goal_bearing: goal_bearing(pose, pi, self.goal),
                contact: (best.1 <= range2).then(|| contact(pose, pi, self.points[best.0])),
            };
            self.measurements.push(self.noise[i].corrupt(&self.noise_model, &truth));
        }
        self.metrics.observe_instant(self.time_s(), &self.points, instant_min);
        self.sensed = true;
        &self.measurements
    }

    /// Sets the command that vehicle `index` holds from now on.
    pub fn hold(&mut self, index: usize, wheels: WheelSpeeds) {
        self.held[index] = wheels;
    }

    /// Moves every vehicle for one sample period under its held command.
    ///
    /// Senses first if [`World::sense`] was not called for this sample.
    pub fn advance(&mut self, on_event: &mut dyn FnMut(Event)) {
        if !self.sensed {
            self.sense();
        }
        let dt = self.sample_period_s;
        let r = self.params.wheel_base_m;
        self.metrics.observe_commands(&self.held);
        self.check_contacts(on_event);
        for i in 0..self.poses.len() {
            let next = transition(&self.poses[i], self.held[i], r, dt);
            let p = next.point_p(self.params.a_m);
            self.metrics.observe_motion(i, &self.poses[i], &next, self.points[i], p);
            self.poses[i] = next;
            self.points[i] = p;
        }
        self.tick += 1;
        self.sensed = false;
    }

    /// Checks the close pairs every 0.05 s along the coming interval.
    fn check_contacts(&mut self, on_event: &mut dyn FnMut(Event)) {
        let dt = self.sample_period_s;
        let r = self.params.wheel_base_m;
        let touch = 2.0 * self.params.body_radius_m;
        let steps = (dt / CONTACT_CHECK_INTERVAL_S - 1e-9).ceil().max(1.0) as u32;
        let t0 = self.time_s();
        let mut now_overlapping = HashSet::new();
        let mut pair_min = f64::INFINITY;
        for &(i, j) in &self.close_pairs {
            let (i, j) = (i as usize, j as usize);
            let key = (self.ids[i].0.min(self.ids[j].0), self.ids[i].0.max(self.ids[j].0));
            let mut inside = self.overlapping.contains(&key);
            for s in 0..=steps {
                let tau = dt * f64::from(s) / f64::from(steps);
                let a = transition(&self.poses[i], self.held[i], r, tau).centre();
                let b = transition(&self.poses[j], self.held[j], r, tau).centre();
                let d = a.distance(b);
                pair_min = pair_min.min(d);
                let touching = d < touch;
                if touching && !inside {
                    self.metrics.observe_collision(key);
                    on_event(Event::Collision {
                        t: t0 + tau,
                        a: VehicleId(key.0),
                        b: VehicleId(key.1),
                        x: 0.5 * (a.x + b.x),
                        y: 0.5 * (a.y + b.y),
                    });
                }
                inside = touching;
            }
            if inside {
                now_overlapping.insert(key);
            }
        }
        self.overlapping = now_overlapping;
        self.metrics.observe_separation(pair_min);
    }
}
