//! The in-process simulation: the [`World`] with every vehicle's controller run
//! in the same process, sample by sample. A lockstep distributed run without
//! faults produces the same trajectory bit for bit.

use crate::engine::{Event, World};
use crate::links::{FaultCounters, FaultyLinks};
use crate::metrics::RunMetrics;
use crate::record::Recorder;
use scentswarm_common::WheelSpeeds;
use scentswarm_common::controller::{ControlLaw, VehicleController};
use scentswarm_common::scenario::Scenario;
use std::io;

/// A scenario run with in-process controllers.
#[derive(Debug, Clone)]
pub struct Simulation {
    world: World,
    law: ControlLaw,
    controllers: Vec<VehicleController>,
    samples: u64,
    name: String,
    seed: u64,
    links: Option<FaultyLinks>,
    /// Events of the control step, handed to the recorder with the sample's.
    pending: Vec<Event>,
}

/// The control law a scenario's vehicles share.
pub fn control_law(s: &Scenario) -> ControlLaw {
    ControlLaw::new(s.params, s.fuzzy_and, s.kalman, s.sample_period_s)
}

impl Simulation {
    /// A simulation at t = 0.
    pub fn new(s: &Scenario) -> Self {
        let law = control_law(s);
        let controllers = s
            .vehicles
            .iter()
            .map(|v| law.spawn(v.controller, s.pose_relative_to_goal(&v.pose)))
            .collect();
        Self {
            world: World::new(s),
            law,
            controllers,
            samples: s.sample_count(),
            name: s.name.clone(),
            seed: s.seed,
            links: FaultyLinks::new(s),
            pending: Vec::new(),
        }
    }

    /// The world.
    pub fn world(&self) -> &World {
        &self.world
    }

    /// Each vehicle's controller state.
    pub fn controllers(&self) -> &[VehicleController] {
        &self.controllers
    }

    /// What the scenario's faults did so far (`None` without faults).
    pub fn fault_counters(&self) -> Option<FaultCounters> {
        self.links.as_ref().map(FaultyLinks::counters)
    }

    /// Senses, runs every controller and holds the commands (through the
    /// faulty links when the scenario has faults).
    fn control(&mut self, recorder: &mut dyn Recorder) -> io::Result<()> {
        let (law, controllers) = (&self.law, &mut self.controllers);
        match &mut self.links {
            None => {
                self.world.sense_and_control(|i, m| {
                    let u: WheelSpeeds = law.command(&mut controllers[i], m);
                    Some(u)
                });
            }
            Some(links) => {
                let pending = &mut self.pending;
                links.control(&mut self.world, law, controllers, &mut |e| pending.push(e));
                for e in pending.drain(..) {
                    recorder.event(&e)?;
                }
            }
        }
        Ok(())
    }

    fn advance(&mut self, recorder: &mut dyn Recorder) -> io::Result<()> {
        let mut events = Vec::new();
        self.world.advance(&mut |e| events.push(e));
        events.iter().try_for_each(|e| recorder.event(e))
    }

    /// One whole sample (sense, control, record, advance), whatever the scenario's length.
    pub fn step(&mut self, recorder: &mut dyn Recorder) -> io::Result<()> {
        self.control(recorder)?;
        recorder.sample(&self.world)?;
        self.advance(recorder)
    }

    /// Runs every sample k = 0..=K (the last one is sensed and recorded, not applied),
    /// reporting each to `recorder` and the progress (k, K) to `progress`.
    pub fn run(
        &mut self,
        recorder: &mut dyn Recorder,
        progress: &mut dyn FnMut(u64, u64),
    ) -> io::Result<RunMetrics> {
        recorder.event(&Event::RunStarted {
            t: self.world.time_s(),
            scenario: self.name.clone(),
            seed: self.seed,
            vehicles: self.world.ids().len(),
        })?;
        for k in 0..=self.samples {
            self.control(recorder)?;
            recorder.sample(&self.world)?;
            if k < self.samples {
                self.advance(recorder)?;
            }
            progress(k, self.samples);
        }
        recorder.event(&Event::RunFinished {
            t: self.world.time_s(),
            samples: self.samples + 1,
        })?;
        let ids: Vec<u32> = self.world.ids().iter().map(|id| id.0).collect();
        Ok(self.world.metrics().finish(&ids))
    }
}
