//! One sample of the whole swarm as the world holds it, borrowed column by
//! column (nothing is copied): what every record of a run is written from.

use crate::events::Event;
use scentswarm_model::scenario::VehicleId;
use scentswarm_model::{Measurement, Point, Pose, WheelSpeeds};
use scentswarm_protocol::{SwarmFrame, SwarmVehicle, VehicleStatus};
use serde::{Deserialize, Serialize};
use std::io;

/// The neighbour index of a vehicle that sensed none.
pub const NO_NEIGHBOUR: u32 = u32::MAX;

/// Whether this sample's Sense or Cmd of a vehicle was lost on the link.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct LinkLoss {
    /// The Sense did not reach the vehicle.
    pub sample: bool,
    /// No Cmd came back in time.
    pub command: bool,
}

/// Sample `tick` at time `t`: every vehicle's id, pose, point P, held
/// command, noisy measurement, sensed neighbour and link losses, in scenario
/// order (each slice as long as `ids`).
#[derive(Debug, Clone, Copy)]
pub struct SampleRef<'a> {
    /// The sample index k.
    pub tick: u64,
    /// Its time kT, s.
    pub t: f64,
    /// Vehicle ids.
    pub ids: &'a [VehicleId],
    /// True poses.
    pub poses: &'a [Pose],
    /// True controlled points P.
    pub points: &'a [Point],
    /// The commands held over the coming interval.
    pub held: &'a [WheelSpeeds],
    /// What each vehicle measured (with the noise).
    pub measurements: &'a [Measurement],
    /// The index of the vehicle each one sensed (ground truth), [`NO_NEIGHBOUR`] for none.
    pub neighbours: &'a [u32],
    /// This sample's link losses.
    pub losses: &'a [LinkLoss],
}

impl SampleRef<'_> {
    /// The number of vehicles.
    pub fn len(&self) -> usize {
        self.ids.len()
    }

    /// Whether the swarm is empty.
    pub fn is_empty(&self) -> bool {
        self.ids.is_empty()
    }

    /// The index of the vehicle that vehicle `i` sensed, if any.
    pub fn neighbour(&self, i: usize) -> Option<usize> {
        let j = self.neighbours[i];
        (j != NO_NEIGHBOUR).then_some(j as usize)
    }

    /// This sample as a frame (what `world/frame` publishes and run.mcap
    /// records), with each vehicle's link status from `status(index)`.
    pub fn frame(&self, status: impl Fn(usize) -> VehicleStatus) -> SwarmFrame {
        let vehicles = (0..self.len())
            .map(|i| {
                let (pose, p, u, lost) =
                    (self.poses[i], self.points[i], self.held[i], self.losses[i]);
                SwarmVehicle {
                    id: self.ids[i].0,
                    x_c: pose.x_c,
                    y_c: pose.y_c,
                    theta: pose.theta,
                    x_p: p.x,
                    y_p: p.y,
                    u: [u.left, u.right],
                    neighbour: self.neighbour(i).map(|j| self.ids[j].0),
                    sense: self.measurements[i],
                    status: status(i),
                    sense_lost: lost.sample,
                    cmd_lost: lost.command,
                }
            })
            .collect();
        SwarmFrame {
            tick: self.tick,
            t: self.t,
            vehicles,
        }
    }
}

/// Receives every sample and event of a run, as its records hold them.
pub trait Sink {
    /// Called once per sample, after the commands for it are held.
    fn sample(&mut self, sample: &SampleRef<'_>) -> io::Result<()>;
    /// Called for every event.
    fn event(&mut self, event: &Event) -> io::Result<()>;
}
