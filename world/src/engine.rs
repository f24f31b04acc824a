//! The world's physics and sensing step.
//!
//! Each sample k: [`World::sense`] measures every vehicle at t = kT (nearest
//! neighbour by a spatial grid, ties to the lowest id, then the vehicle's own
//! noise stream); `World::apply` takes what arrived for each vehicle and keeps
//! the zero-order hold and its failsafe; [`World::advance`] moves every vehicle
//! along its exact arc for T under the held command, checking close pairs for
//! contact every 0.05 s on the way. `World::sense_answer_apply` takes the
//! first two in one pass, handing each measurement to whatever answers it
//! (the in-process controllers) as soon as it is taken.
//!
//! The world knows nothing of controllers or the network: commands reach it
//! through [`crate::stepper`]'s boundaries.

use crate::failsafe::{Arrival, Failsafe, Lanes, Miss};
use crate::grid::SpatialGrid;
use crate::metrics::MetricsAccumulator;
use scentswarm_model::kinematics::Heading;
use scentswarm_model::kinematics::transition_from;
use scentswarm_model::noise::NoiseStream;
use scentswarm_model::scenario::{Scenario, VehicleId};
use scentswarm_model::sensing::contact_with;
use scentswarm_model::{Measurement, Point, Pose, VehicleParams, WheelSpeeds};
use scentswarm_records::sample::NO_NEIGHBOUR;
use scentswarm_records::{Event, LinkLoss, SampleRef};
use serde::{Deserialize, Serialize};
use std::collections::HashSet;

use scentswarm_model::params::CONTACT_CHECK_INTERVAL_S;

/// Ground truth and sensing for every vehicle of a run (serialisable whole, for
/// the world's checkpoints; the grid and the close pairs are rebuilt each sample).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct World {
    params: VehicleParams,
    goal: Point,
    sample_period_s: f64,
    noise_model: scentswarm_model::noise::NoiseModel,
    ids: Vec<VehicleId>,
    poses: Vec<Pose>,
    headings: Vec<Heading>,
    points: Vec<Point>,
    held: Vec<WheelSpeeds>,
    noise: Vec<NoiseStream>,
    /// This sample's measurements (taken again at the next sample's sensing,
    /// so a checkpoint, written between samples, leaves them out).
    #[serde(skip)]
    measurements: Vec<Measurement>,
    /// Index of the neighbour each vehicle sensed this sample (ground truth),
    /// [`NO_NEIGHBOUR`] for none (4 bytes a vehicle: this is written for every
    /// vehicle every sample).
    #[serde(skip)]
    neighbours: Vec<u32>,
    failsafe: Failsafe,
    #[serde(skip)]
    grid: SpatialGrid,
    #[serde(skip)]
    close_pairs: Vec<(u32, u32)>,
    /// The points' smallest and largest coordinates, when the last advance
    /// took them on its way (the grid finds them itself otherwise).
    #[serde(skip)]
    bounds: Option<(Point, Point)>,
    overlapping: HashSet<(u32, u32)>,
    metrics: MetricsAccumulator,
    lost: Vec<LinkLoss>,
    tick: u64,
    sensed: bool,
}

/// Whether point j, at squared distance `d2`, beats the best so far (squared
/// distance, point, index): nearer wins; at the same distance, the lower id
/// (model.md §2), so any implementation senses the same neighbour.
fn nearer(ids: &[VehicleId], d2: f64, j: usize, best: &(f64, Point, usize)) -> bool {
    d2 < best.0 || (d2 == best.0 && ids[j].0 < ids[best.2].0)
}

/// A run of consecutive vehicles' share of one advance: their poses,
/// headings, points P and figures, which move, and the commands they hold.
struct Moving<'a> {
    poses: &'a mut [Pose],
    headings: &'a mut [Heading],
    points: &'a mut [Point],
    figures: &'a mut [crate::metrics::VehicleAcc],
    held: &'a [WheelSpeeds],
}

/// When a sample's commands are applied: its time and the wheels' limit.
#[derive(Clone, Copy)]
struct Now {
    /// The sample's time, s.
    t: f64,
    /// The fastest a wheel may turn, m/s.
    v_max: f64,
}

/// This sample's sensing limits, from the grid just built.
#[derive(Clone, Copy)]
struct Limits {
    goal: Point,
    range2: f64,
    cell: f64,
    pair_limit: f64,
    p_limit2: f64,
}

/// What sensing reads: the poses, the grid and this sample's limits.
struct Probe<'a> {
    ids: &'a [VehicleId],
    points: &'a [Point],
    poses: &'a [Pose],
    headings: &'a [Heading],
    grid: &'a SpatialGrid,
    noise_model: &'a scentswarm_model::noise::NoiseModel,
    limits: Limits,
}

/// Each vehicle's answerer, where its answer goes, and how it answers.
type Answering<'a, A, F> = (&'a mut [A], &'a mut [Arrival], &'a F);

/// The first `len` items of `rest` (fewer if it is shorter), leaving the others in it.
fn cut<'a, T>(rest: &mut &'a mut [T], len: usize) -> &'a mut [T] {
    let all = std::mem::take(rest);
    let (head, tail) = all.split_at_mut(len.min(all.len()));
    *rest = tail;
    head
}

/// One chunk's share of `World::sense_answer_apply`: its vehicles' noise,
/// measurements, neighbours, answerers and arrivals, and what applying changes.
struct Chunk<'a, A> {
    first: usize,
    /// Where its close pairs go (the first chunk reuses the last sample's vector).
    close_pairs: Vec<(u32, u32)>,
    noise: &'a mut [NoiseStream],
    measurements: &'a mut [Measurement],
    neighbours: &'a mut [u32],
    answerers: &'a mut [A],
    arrivals: &'a mut [Arrival],
    ids: &'a [VehicleId],
    held: &'a mut [WheelSpeeds],
    lost: &'a mut [LinkLoss],
    figures: &'a mut [crate::metrics::VehicleAcc],
    failsafe: Lanes<'a>,
}

impl<A> Chunk<'_, A> {
    /// Senses this chunk's vehicles; given `answer`, hands each measurement
    /// to its answerer and applies what comes back `now`. Returns what
    /// sensing gave and the events, in order.
    fn run<F>(self, probe: &Probe<'_>, answer: Option<&F>, now: Now) -> (Sensed, Vec<Event>)
    where
        F: Fn(&mut A, &Measurement) -> Arrival,
    {
        let mut out = Sensed {
            close_pairs: self.close_pairs,
            instant_min: f64::INFINITY,
        };
        out.close_pairs.clear();
        probe.measure(
            self.first,
            self.noise,
            self.measurements,
            self.neighbours,
            &mut out,
        );
        self.lost.fill(LinkLoss::default());
        let mut events = Vec::new();
        let Some(answer) = answer else {
            return (out, events);
        };
        let each = self.answerers.iter_mut().zip(&*self.measurements);
        for ((a, m), arrival) in each.zip(&mut *self.arrivals) {
            *arrival = answer(a, m);
        }
        Applying {
            ids: self.ids,
            arrivals: self.arrivals,
            measurements: self.measurements,
            held: self.held,
            lost: self.lost,
            figures: self.figures,
            failsafe: self.failsafe,
        }
        .apply(now, &mut |e| events.push(e));
        (out, events)
    }
}

/// What sensing a run of vehicles gives besides their measurements and
/// neighbours: the pairs close enough to check along their arcs, and the
/// smallest distance between centres seen.
struct Sensed {
    close_pairs: Vec<(u32, u32)>,
    instant_min: f64,
}

impl Probe<'_> {
    /// Measures vehicles `first..first + noise.len()` (whose noise streams
    /// `noise` are) into `measurements` and `neighbours`, as long as `noise`,
    /// and appends their close pairs to `out`.
    fn measure(
        &self,
        first: usize,
        noise: &mut [NoiseStream],
        measurements: &mut [Measurement],
        neighbours: &mut [u32],
        out: &mut Sensed,
    ) {
        let (entries, sorted) = self.grid.sorted();
        let each = noise.iter_mut().zip(measurements).zip(neighbours);
        for (i, ((stream, measured), neighbour)) in (first..).zip(each) {
            let pi = self.points[i];
            let mut best = (f64::INFINITY, pi, i);
            for run in self.grid.near_runs(i) {
                for k in run {
                    let j = entries[k] as usize;
                    let d2 = pi.distance_squared(sorted[k]);
                    if j == i {
                        continue;
                    }
                    if nearer(self.ids, d2, j, &best) {
                        best = (d2, sorted[k], j);
                    }
                    if d2 < self.limits.p_limit2 && j > i {
                        let dc = self.poses[i].centre().distance(self.poses[j].centre());
                        out.instant_min = out.instant_min.min(dc);
                        if dc < self.limits.pair_limit {
                            out.close_pairs.push((i as u32, j as u32));
                        }
                    }
                }
            }
            if best.0 > self.limits.cell * self.limits.cell {
                self.grid.for_each_in_outer_ring(i, |j, pj| {
                    let d2 = pi.distance_squared(pj);
                    if nearer(self.ids, d2, j, &best) {
                        best = (d2, pj, j);
                    }
                });
            }
            let h = self.headings[i];
            let in_range = best.0 <= self.limits.range2;
            let truth = Measurement {
                goal_bearing: h.bearing(pi, self.limits.goal),
                contact: in_range.then(|| contact_with(h, pi, best.1)),
            };
            *neighbour = if in_range {
                best.2 as u32
            } else {
                NO_NEIGHBOUR
            };
            *measured = stream.corrupt(self.noise_model, &truth);
        }
    }
}

/// A run of consecutive vehicles' share of applying this sample's commands:
/// what arrived and what they measured, and the holds, losses, figures and
/// failsafe that change.
struct Applying<'a> {
    ids: &'a [VehicleId],
    arrivals: &'a [Arrival],
    measurements: &'a [Measurement],
    held: &'a mut [WheelSpeeds],
    lost: &'a mut [LinkLoss],
    figures: &'a mut [crate::metrics::VehicleAcc],
    failsafe: Lanes<'a>,
}

impl Applying<'_> {
    /// `World::apply` for this run's vehicles, `now`.
    fn apply(mut self, now: Now, on_event: &mut dyn FnMut(Event)) {
        let Now { t, v_max } = now;
        for (i, (a, m)) in self.arrivals.iter().zip(self.measurements).enumerate() {
            let id = self.ids[i];
            let mut stopped_now = false;
            match a.command {
                Some(u) => {
                    // Whoever sent it, no wheel turns faster than v_max (the
                    // world process's intake has clamped and counted it already).
                    let u = u.clamped(v_max).unwrap_or(u);
                    if self.failsafe.heard(i, u) {
                        on_event(Event::Resumed { t, id });
                    }
                    self.held[i] = if a.late { self.failsafe.late(u, m) } else { u };
                }
                None => match self.failsafe.missed(i, m) {
                    Miss::Hold => {}
                    Miss::Stop => {
                        stopped_now = true;
                        self.held[i] = WheelSpeeds::STOP;
                        on_event(Event::StaleStop { t, id });
                    }
                    Miss::Limit(u) => self.held[i] = u,
                },
            }
            let (sample, command) = (a.sense_lost, a.command.is_none());
            if sample || command {
                self.lost[i].sample |= sample;
                self.lost[i].command |= command;
                self.figures[i].count_loss(sample, command, stopped_now);
            }
        }
    }
}

impl World {
    /// The world at t = 0 for a scenario.
    pub fn new(s: &Scenario) -> Self {
        let poses: Vec<Pose> = s.vehicles.iter().map(|v| v.pose).collect();
        let headings: Vec<Heading> = poses.iter().map(|p| Heading::of(p.theta)).collect();
        let points: Vec<Point> = poses
            .iter()
            .zip(&headings)
            .map(|(p, h)| p.point_p_with(*h, s.params.a_m))
            .collect();
        let n = poses.len();
        Self {
            params: s.params,
            goal: s.goal,
            sample_period_s: s.sample_period_s,
            noise_model: s.noise,
            ids: s.vehicles.iter().map(|v| v.id).collect(),
            metrics: MetricsAccumulator::new(&points, s.goal),
            poses,
            headings,
            points,
            held: vec![WheelSpeeds::STOP; n],
            noise: s
                .vehicles
                .iter()
                .map(|v| NoiseStream::new(s.seed, v.id.0))
                .collect(),
            measurements: Vec::with_capacity(n),
            neighbours: Vec::with_capacity(n),
            failsafe: Failsafe::for_scenario(s),
            grid: SpatialGrid::default(),
            close_pairs: Vec::new(),
            bounds: None,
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
    pub(crate) fn time_s(&self) -> f64 {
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

    /// Index of the vehicle that vehicle `i` sensed as its nearest neighbour this
    /// sample (after [`World::sense`]; ground truth, before noise), if any.
    pub fn neighbour(&self, i: usize) -> Option<usize> {
        let j = self.neighbours[i];
        (j != NO_NEIGHBOUR).then_some(j as usize)
    }

    /// Whether the failsafe has vehicle `i` stopped for want of commands.
    pub(crate) fn is_stale(&self, i: usize) -> bool {
        self.failsafe.is_stale(i)
    }

    /// This sample's link losses, per vehicle.
    pub fn losses(&self) -> &[LinkLoss] {
        &self.lost
    }

    /// This sample, borrowed column by column: what the records are written from.
    pub fn sample(&self) -> SampleRef<'_> {
        SampleRef {
            tick: self.tick(),
            t: self.time_s(),
            ids: &self.ids,
            poses: &self.poses,
            points: &self.points,
            held: &self.held,
            measurements: &self.measurements,
            neighbours: &self.neighbours,
            losses: &self.lost,
        }
    }

    /// The goal.
    pub fn goal(&self) -> Point {
        self.goal
    }

    /// Metrics so far.
    pub(crate) fn metrics(&self) -> &MetricsAccumulator {
        &self.metrics
    }

    /// Measures every vehicle at the current sample time; returns the noisy measurements.
    ///
    /// The grid's cells are half the sensing range: the nearest neighbour is looked
    /// for in the 3×3 block first (everything within one cell), and in the outer
    /// ring of the 5×5 block (everything within the range) only when the block
    /// held nothing closer than one cell.
    ///
    /// From [`crate::parallel::SPREAD_FROM_VEHICLES`] vehicles on, the vehicles are measured in
    /// chunks on the threads of the current rayon pool; each vehicle's
    /// measurement depends only on the poses and its own noise stream, and the
    /// chunks are joined in scenario order, so the result is the same bit for
    /// bit on any number of threads.
    pub fn sense(&mut self) -> &[Measurement] {
        self.sense_chunks::<(), fn(&mut (), &Measurement) -> Arrival>(None, &mut |_| {});
        &self.measurements
    }

    /// [`World::sense`], each vehicle's measurement handed to `answer` with
    /// its own answerer as soon as it is taken, and `World::apply` of what
    /// comes back, in one pass: from [`crate::parallel::SPREAD_FROM_VEHICLES`] vehicles on,
    /// chunk by chunk on the threads (one fork where the three steps take
    /// three), with the same bits as the three steps one after the other.
    pub(crate) fn sense_answer_apply<A, F>(
        &mut self,
        answerers: &mut [A],
        arrivals: &mut [Arrival],
        answer: &F,
        on_event: &mut dyn FnMut(Event),
    ) where
        A: Send,
        F: Fn(&mut A, &Measurement) -> Arrival + Sync,
    {
        let n = self.points.len();
        assert!(
            answerers.len() == n && arrivals.len() == n,
            "one answerer and one arrival per vehicle"
        );
        self.sense_chunks(Some((answerers, arrivals, answer)), on_event);
    }

    /// Builds the grid and sizes this sample's measurements: the limits
    /// sensing works within.
    fn prepare_sensing(&mut self) -> Limits {
        let range2 = self.params.sensing_range_m * self.params.sensing_range_m;
        self.grid.build(
            &self.points,
            self.bounds.take(),
            0.5 * self.params.sensing_range_m,
        );
        let cell = self.grid.cell();
        // Pairs whose centres might come closer than the closest seen so far (or
        // touch) during the coming interval get checked along their arcs. The 3×3
        // block sees every pair with |P_i − P_j| ≤ cell, so |C_i − C_j| < cell − 2a.
        let reach = 2.0 * self.params.v_max_m_s * self.sample_period_s;
        let floor = self.metrics.min_separation_m().unwrap_or(f64::INFINITY);
        let pair_limit =
            (floor.max(2.0 * self.params.body_radius_m) + reach).min(cell - 2.0 * self.params.a_m);
        let n = self.points.len();
        let blank = Measurement {
            goal_bearing: 0.0,
            contact: None,
        };
        self.measurements.resize(n, blank);
        self.neighbours.resize(n, NO_NEIGHBOUR);
        Limits {
            goal: self.goal,
            range2,
            cell,
            pair_limit,
            p_limit2: (pair_limit + 2.0 * self.params.a_m).powi(2),
        }
    }

    /// Senses every vehicle and, given answerers, answers and applies as
    /// `World::sense_answer_apply` says, in pieces of
    /// [`crate::parallel::piece_len`] vehicles (one piece, on this thread,
    /// below [`crate::parallel::SPREAD_FROM_VEHICLES`]), the close pairs and
    /// events joined in piece order.
    fn sense_chunks<A, F>(
        &mut self,
        answering: Option<Answering<'_, A, F>>,
        on_event: &mut dyn FnMut(Event),
    ) where
        A: Send,
        F: Fn(&mut A, &Measurement) -> Arrival + Sync,
    {
        let limits = self.prepare_sensing();
        let now = Now {
            t: self.time_s(),
            v_max: self.params.v_max_m_s,
        };
        let n = self.points.len();
        let probe = Probe {
            ids: &self.ids,
            points: &self.points,
            poses: &self.poses,
            headings: &self.headings,
            grid: &self.grid,
            noise_model: &self.noise_model,
            limits,
        };
        let (mut answerers, mut arrivals, answer) = match answering {
            Some((a, r, f)) => (a, r, Some(f)),
            None => (Default::default(), Default::default(), None),
        };
        let (figures, _) = self.metrics.vehicles_mut();
        let size = crate::parallel::piece_len(n);
        let (mut noise, mut measurements, mut neighbours) = (
            &mut self.noise[..],
            &mut self.measurements[..],
            &mut self.neighbours[..],
        );
        let (mut held, mut lost, mut figures) = (&mut self.held[..], &mut self.lost[..], figures);
        let mut reused = Some(std::mem::take(&mut self.close_pairs));
        let mut chunks = Vec::with_capacity(n.div_ceil(size));
        for (first, failsafe) in (0..n).step_by(size).zip(self.failsafe.chunks(size)) {
            let len = size.min(n - first);
            chunks.push(Chunk {
                first,
                close_pairs: reused.take().unwrap_or_default(),
                noise: cut(&mut noise, len),
                measurements: cut(&mut measurements, len),
                neighbours: cut(&mut neighbours, len),
                answerers: cut(&mut answerers, len),
                arrivals: cut(&mut arrivals, len),
                ids: &self.ids[first..first + len],
                held: cut(&mut held, len),
                lost: cut(&mut lost, len),
                figures: cut(&mut figures, len),
                failsafe,
            });
        }
        let parts = crate::parallel::run_pieces(chunks, |c| c.run(&probe, answer, now));
        let mut out = Sensed {
            close_pairs: reused.unwrap_or_default(),
            instant_min: f64::INFINITY,
        };
        for (k, (part, events)) in parts.into_iter().enumerate() {
            if k == 0 {
                out.close_pairs = part.close_pairs;
            } else {
                out.close_pairs.extend(part.close_pairs);
            }
            out.instant_min = out.instant_min.min(part.instant_min);
            events.into_iter().for_each(&mut *on_event);
        }
        self.finish_sensing(out);
    }

    /// Keeps what sensing gave besides the measurements.
    fn finish_sensing(&mut self, out: Sensed) {
        self.metrics.observe_separation(out.instant_min);
        self.close_pairs = out.close_pairs;
        self.sensed = true;
    }

    /// Takes what arrived for each vehicle this sample (in scenario order): holds
    /// each new command, limited to ±v_max per wheel, from now on; a vehicle
    /// without one keeps its last until the failsafe stops it (model.md §5). Losses
    /// are counted in the metrics.
    ///
    /// In pieces as sensing is (spread over the threads from
    /// [`crate::parallel::SPREAD_FROM_VEHICLES`] vehicles on): each vehicle's
    /// hold, failsafe and counters are its own, and the events are passed on
    /// in scenario order.
    pub(crate) fn apply(&mut self, arrivals: &[Arrival], on_event: &mut dyn FnMut(Event)) {
        let now = Now {
            t: self.time_s(),
            v_max: self.params.v_max_m_s,
        };
        let (figures, _) = self.metrics.vehicles_mut();
        let c = crate::parallel::piece_len(arrivals.len());
        let runs: Vec<Applying<'_>> = self
            .failsafe
            .chunks(c)
            .into_iter()
            .zip(self.held.chunks_mut(c))
            .zip(self.lost.chunks_mut(c))
            .zip(figures.chunks_mut(c))
            .zip(arrivals.chunks(c).zip(self.measurements.chunks(c)))
            .zip(self.ids.chunks(c))
            .map(
                |(((((failsafe, held), lost), figures), (arrivals, measurements)), ids)| Applying {
                    ids,
                    arrivals,
                    measurements,
                    held,
                    lost,
                    figures,
                    failsafe,
                },
            )
            .collect();
        let events = crate::parallel::run_pieces(runs, |run| {
            let mut events = Vec::new();
            run.apply(now, &mut |e| events.push(e));
            events
        });
        events.into_iter().flatten().for_each(on_event);
    }

    /// Holds `wheels` on vehicle `index` from now on (for tests of the physics).
    #[cfg(test)]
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
        self.check_contacts(on_event);
        let t_next = (self.tick + 1) as f64 * dt;
        let a = self.params.a_m;
        if !self.poses.is_empty() {
            self.metrics.set_time(t_next);
        }
        let (figures, goal) = self.metrics.vehicles_mut();
        // Each vehicle's arc, its point P and its figures are its own: in
        // pieces spread over the threads, the same bits on any number of
        // them. The new points' bounds are taken on the way, for the next
        // sample's grid (minima and maxima are exact in any order).
        let c = crate::parallel::piece_len(self.poses.len());
        let pieces: Vec<Moving<'_>> = self
            .poses
            .chunks_mut(c)
            .zip(self.headings.chunks_mut(c))
            .zip(self.points.chunks_mut(c))
            .zip(figures.chunks_mut(c))
            .zip(self.held.chunks(c))
            .map(|((((poses, headings), points), figures), held)| Moving {
                poses,
                headings,
                points,
                figures,
                held,
            })
            .collect();
        let bounds = crate::parallel::run_pieces(pieces, |m| {
            let mut bounds = crate::grid::NO_BOUNDS;
            let each = m.poses.iter_mut().zip(m.headings.iter_mut());
            let each = each.zip(m.points.iter_mut().zip(m.figures.iter_mut()));
            for (((pose, h), (p, v)), u) in each.zip(m.held) {
                let next = transition_from(pose, *h, *u, r, dt);
                let nh = Heading::of(next.theta);
                let np = next.point_p_with(nh, a);
                v.observe_interval(u, pose, &next, *p, np);
                v.observe_point(goal, t_next, np);
                (*pose, *h, *p) = (next, nh, np);
                bounds = crate::grid::widen(bounds, (np, np));
            }
            bounds
        });
        self.bounds = bounds.into_iter().reduce(crate::grid::widen);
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
        let floor = self
            .metrics
            .min_separation_m()
            .unwrap_or(f64::INFINITY)
            .max(touch);
        for &(i, j) in &self.close_pairs {
            let (i, j) = (i as usize, j as usize);
            let key = (
                self.ids[i].0.min(self.ids[j].0),
                self.ids[i].0.max(self.ids[j].0),
            );
            let mut inside = self.overlapping.contains(&key);
            // The centres move at most |v|·T each with the commands now held: skip
            // pairs that cannot touch or come closer than the closest seen so far.
            let reach = dt * (self.held[i].unicycle(r).0.abs() + self.held[j].unicycle(r).0.abs());
            let d0 = self.poses[i].centre().distance(self.poses[j].centre());
            if !inside && d0 - reach >= floor {
                pair_min = pair_min.min(d0);
                continue;
            }
            let (hi, hj) = (self.headings[i], self.headings[j]);
            for s in 0..=steps {
                let tau = dt * f64::from(s) / f64::from(steps);
                let a = transition_from(&self.poses[i], hi, self.held[i], r, tau).centre();
                let b = transition_from(&self.poses[j], hj, self.held[j], r, tau).centre();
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

#[cfg(test)]
mod tests {
    use super::*;
    use scentswarm_model::controller::ControllerKind;
    use scentswarm_model::noise::NoiseModel;
    use scentswarm_model::scenario::{VehicleSpec, builtin};

    fn two(a: Pose, b: Pose) -> Scenario {
        let mut s = builtin::single();
        s.noise = NoiseModel::NONE;
        s.vehicles = vec![
            VehicleSpec {
                id: VehicleId(0),
                pose: a,
                controller: ControllerKind::Exact,
            },
            VehicleSpec {
                id: VehicleId(1),
                pose: b,
                controller: ControllerKind::Exact,
            },
        ];
        s
    }

    #[test]
    fn head_on_collision_is_found_on_the_arc() {
        let s = two(
            Pose {
                x_c: 0.0,
                y_c: 0.0,
                theta: 0.0,
            },
            Pose {
                x_c: 3.0,
                y_c: 0.0,
                theta: std::f64::consts::PI,
            },
        );
        let mut w = World::new(&s);
        let mut events = Vec::new();
        for _ in 0..4 {
            w.sense();
            w.hold(0, WheelSpeeds::new(0.45, 0.45));
            w.hold(1, WheelSpeeds::new(0.45, 0.45));
            w.advance(&mut |e| events.push(e));
        }
        // Centres close at 0.9 m/s from 3 m; discs of 0.35 m touch at 0.7 m: t ≈ 2.556 s.
        let hits: Vec<f64> = events
            .iter()
            .filter_map(|e| {
                if let Event::Collision { t, .. } = e {
                    Some(*t)
                } else {
                    None
                }
            })
            .collect();
        assert_eq!(hits.len(), 1, "{events:?}");
        assert!(
            (hits[0] - 2.6).abs() < 1e-9,
            "first check after contact is at 2.60 s: {}",
            hits[0]
        );
        assert_eq!(w.metrics().collisions(), 1);
    }

    #[test]
    fn separation_is_checked_between_samples() {
        // Two vehicles passing each other 1.0 m apart laterally: at the samples they
        // are far apart, mid-interval they are closest.
        let s = two(
            Pose {
                x_c: -0.45,
                y_c: 0.0,
                theta: 0.0,
            },
            Pose {
                x_c: 0.45,
                y_c: 1.0,
                theta: std::f64::consts::PI,
            },
        );
        let mut w = World::new(&s);
        w.sense();
        w.hold(0, WheelSpeeds::new(0.45, 0.45));
        w.hold(1, WheelSpeeds::new(0.45, 0.45));
        w.advance(&mut |_| {});
        let min = w.metrics().min_separation_m().expect("a pair was checked");
        assert!(
            (min - 1.0).abs() < 1e-9,
            "closest approach 1.0 m at t = 0.5 s, got {min}"
        );
    }

    #[test]
    fn zero_order_hold_keeps_the_last_command() {
        let s = two(
            Pose {
                x_c: 0.0,
                y_c: 0.0,
                theta: 0.0,
            },
            Pose {
                x_c: 50.0,
                y_c: 0.0,
                theta: 0.0,
            },
        );
        let mut w = World::new(&s);
        let u = WheelSpeeds::new(0.1, 0.3);
        w.sense();
        w.hold(0, u);
        w.advance(&mut |_| {});
        w.advance(&mut |_| {});
        let r = s.params.wheel_base_m;
        let want = scentswarm_model::kinematics::transition(
            &scentswarm_model::kinematics::transition(&s.vehicles[0].pose, u, r, 1.0),
            u,
            r,
            1.0,
        );
        let got = w.poses()[0];
        assert!((got.x_c - want.x_c).abs() < 1e-12 && (got.theta - want.theta).abs() < 1e-12);
        assert_eq!(w.tick(), 2);
    }

    #[test]
    fn contact_only_within_sensing_range() {
        let near = two(
            Pose {
                x_c: 0.0,
                y_c: 0.0,
                theta: 0.0,
            },
            Pose {
                x_c: 9.0,
                y_c: 0.0,
                theta: 0.0,
            },
        );
        let far = two(
            Pose {
                x_c: 0.0,
                y_c: 0.0,
                theta: 0.0,
            },
            Pose {
                x_c: 10.5,
                y_c: 0.0,
                theta: 0.0,
            },
        );
        let c = World::new(&near).sense()[0]
            .contact
            .expect("9 m is within 10 m");
        assert!((c.range_m - 9.0).abs() < 1e-12 && c.bearing.abs() < 1e-12);
        assert!(World::new(&far).sense()[0].contact.is_none());
    }
}
