//! A run kept in memory, column by column, exactly as the sample loop handed
//! it to its recorder: turned into NumPy arrays for Python, and handed again,
//! in the same order, to the run directory's own writer by `Run.save` (so the
//! directory is the one `scentswarm sim` writes, byte for byte).

use scentswarm_model::scenario::VehicleId;
use scentswarm_model::{Measurement, Point, Pose, WheelSpeeds};
use scentswarm_records::{Event, LinkLoss, SampleRef, Sink, TrajectoryRow};
use std::io;

/// Every sample of a run (each as long as the swarm) and every event, with
/// the number of samples before it.
#[derive(Debug, Default)]
pub(crate) struct Columns {
    ids: Vec<VehicleId>,
    ticks: Vec<u64>,
    times: Vec<f64>,
    poses: Vec<Pose>,
    points: Vec<Point>,
    held: Vec<WheelSpeeds>,
    measurements: Vec<Measurement>,
    neighbours: Vec<u32>,
    losses: Vec<LinkLoss>,
    events: Vec<(usize, Event)>,
}

impl Columns {
    /// The samples kept.
    pub(crate) fn samples(&self) -> usize {
        self.ticks.len()
    }

    /// The vehicles' ids, in scenario order.
    pub(crate) fn ids(&self) -> &[VehicleId] {
        &self.ids
    }

    /// The events, in order.
    pub(crate) fn events(&self) -> impl Iterator<Item = &Event> {
        self.events.iter().map(|(_, e)| e)
    }

    /// Sample `k` (the k-th kept) as the loop handed it.
    fn sample(&self, k: usize) -> SampleRef<'_> {
        let n = self.ids.len();
        let r = k * n..(k + 1) * n;
        SampleRef {
            tick: self.ticks[k],
            t: self.times[k],
            ids: &self.ids,
            poses: &self.poses[r.clone()],
            points: &self.points[r.clone()],
            held: &self.held[r.clone()],
            measurements: &self.measurements[r.clone()],
            neighbours: &self.neighbours[r.clone()],
            losses: &self.losses[r],
        }
    }

    /// Every row of trajectory.csv, in its order (sample by sample, each in
    /// scenario order).
    pub(crate) fn rows(&self) -> impl Iterator<Item = TrajectoryRow> + '_ {
        (0..self.samples()).flat_map(move |k| {
            let s = self.sample(k);
            (0..s.len()).map(move |i| TrajectoryRow::of(&s, i))
        })
    }

    /// Hands the run to `sink` again, sample and event in the order they came.
    pub(crate) fn replay(&self, sink: &mut dyn Sink) -> io::Result<()> {
        let mut events = self.events.iter().peekable();
        for k in 0..self.samples() {
            while let Some((_, e)) = events.next_if(|(before, _)| *before == k) {
                sink.event(e)?;
            }
            sink.sample(&self.sample(k))?;
        }
        for (_, e) in events {
            sink.event(e)?;
        }
        Ok(())
    }
}

impl Sink for Columns {
    fn sample(&mut self, s: &SampleRef<'_>) -> io::Result<()> {
        if self.ticks.is_empty() {
            self.ids = s.ids.to_vec();
        } else if s.ids != self.ids.as_slice() {
            return Err(io::Error::other("the swarm changed during the run"));
        }
        self.ticks.push(s.tick);
        self.times.push(s.t);
        self.poses.extend_from_slice(s.poses);
        self.points.extend_from_slice(s.points);
        self.held.extend_from_slice(s.held);
        self.measurements.extend_from_slice(s.measurements);
        self.neighbours.extend_from_slice(s.neighbours);
        self.losses.extend_from_slice(s.losses);
        Ok(())
    }

    fn event(&mut self, e: &Event) -> io::Result<()> {
        self.events.push((self.ticks.len(), e.clone()));
        Ok(())
    }
}
