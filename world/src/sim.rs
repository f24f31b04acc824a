//! The in-process simulation: the [`Stepper`] with every vehicle's controller
//! run in this process ([`InProcess`], or [`Faulty`] when the scenario has
//! faults). A lockstep distributed run produces the same trajectory bit for bit.

use crate::engine::World;
use crate::inprocess::{Faulty, InProcess};
use crate::record::Recorder;
use crate::stepper::Stepper;
use scentswarm_model::controller::VehicleController;
use scentswarm_model::scenario::Scenario;
use scentswarm_protocol::FaultCounters;
use scentswarm_records::RunMetrics;
use std::io;

#[derive(Debug)]
enum Agents {
    Clean(Box<InProcess>),
    Faulty(Box<Faulty>),
}

/// A scenario run with in-process controllers.
#[derive(Debug)]
pub struct Simulation {
    stepper: Stepper,
    agents: Agents,
}

impl Simulation {
    /// A simulation at t = 0.
    pub fn new(s: &Scenario) -> Self {
        let agents = if s.faults.is_empty() {
            Agents::Clean(Box::new(InProcess::new(s)))
        } else {
            Agents::Faulty(Box::new(Faulty::new(s)))
        };
        Self {
            stepper: Stepper::new(s),
            agents,
        }
    }

    /// The world.
    pub fn world(&self) -> &World {
        self.stepper.world()
    }

    /// Each vehicle's controller state (none for an external one).
    pub fn controllers(&self) -> &[Option<VehicleController>] {
        match &self.agents {
            Agents::Clean(a) => a.controllers(),
            Agents::Faulty(a) => a.controllers(),
        }
    }

    /// What the scenario's faults did so far (`None` without faults).
    pub fn fault_counters(&self) -> Option<FaultCounters> {
        match &self.agents {
            Agents::Clean(_) => None,
            Agents::Faulty(a) => Some(a.counters()),
        }
    }

    /// One whole sample (sense, control, record, advance).
    pub fn step(&mut self, recorder: &mut dyn Recorder) -> io::Result<()> {
        match &mut self.agents {
            Agents::Clean(a) => self.stepper.step(a.as_mut(), recorder),
            Agents::Faulty(a) => self.stepper.step(a.as_mut(), recorder),
        }
    }

    /// Runs every sample k = 0..=K (the last one is sensed and recorded, not applied),
    /// reporting each to `recorder` and the progress (k, K) to `progress`.
    pub fn run(
        &mut self,
        recorder: &mut dyn Recorder,
        progress: &mut dyn FnMut(u64, u64),
    ) -> io::Result<RunMetrics> {
        let (metrics, _) = self.run_while(recorder, &mut |k, last| {
            progress(k, last);
            true
        })?;
        Ok(metrics)
    }

    /// [`Simulation::run`], asking `go_on(k, K)` after each sample whether to
    /// go on. A run it stops ends with `run_interrupted`, as an interrupted
    /// world's does; the flag says whether it was stopped so.
    pub fn run_while(
        &mut self,
        recorder: &mut dyn Recorder,
        go_on: &mut dyn FnMut(u64, u64) -> bool,
    ) -> io::Result<(RunMetrics, bool)> {
        self.stepper.start(recorder, false)?;
        while !self.stepper.is_done() {
            let k = self.stepper.next_tick();
            self.step(recorder)?;
            if !go_on(k, self.stepper.last_tick()) {
                return Ok((self.stepper.end(recorder, true)?, true));
            }
        }
        Ok((self.stepper.end(recorder, false)?, false))
    }
}
