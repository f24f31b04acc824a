//! The in-process boundaries: every vehicle's controller runs in this process.
//!
//! [`InProcess`] calls each controller directly on its measurement. [`Faulty`]
//! goes the long way, as the world process does: each Sense is encoded and
//! passes through the [`FaultyLinks`], reaches an in-process agent that answers
//! through the protocol's [`Responder`] (newer-only, repeats answered with the
//! same Cmd), and each Cmd passes back through the links into the same
//! [`CommandIntake`] the world process uses.

use crate::engine::World;
use crate::failsafe::Arrival;
use crate::faulty::FaultyLinks;
use crate::intake::CommandIntake;
use crate::stepper::{Boundary, Exchange};
use scentswarm_model::Measurement;
use scentswarm_model::controller::{ControlLaw, VehicleController};
use scentswarm_model::scenario::{Scenario, VehicleId};
use scentswarm_protocol::keys::RunName;
use scentswarm_protocol::wire::{self, Sense};
use scentswarm_protocol::{FaultCounters, Received, Responder};
use scentswarm_records::Event;

/// The control law a scenario's vehicles share.
pub fn control_law(s: &Scenario) -> ControlLaw {
    ControlLaw::new(s.params, s.fuzzy_and, s.kalman, s.sample_period_s)
}

/// Every vehicle's controller, called directly: nothing is lost. A vehicle
/// whose controller is `external` has none here: nobody answers for it, so its
/// command is never given and the failsafe holds it stopped, as in a
/// distributed run without its agent.
#[derive(Debug, Clone)]
pub struct InProcess {
    law: ControlLaw,
    controllers: Vec<Option<VehicleController>>,
}

impl InProcess {
    /// The controllers of scenario `s`'s vehicles, at t = 0.
    pub fn new(s: &Scenario) -> Self {
        let law = control_law(s);
        let controllers = s
            .vehicles
            .iter()
            .map(|v| law.spawn(v.controller, s.pose_relative_to_goal(&v.pose)))
            .collect();
        Self { law, controllers }
    }

    /// Each vehicle's controller state (none for an external one).
    pub fn controllers(&self) -> &[Option<VehicleController>] {
        &self.controllers
    }

    /// Each vehicle's answer to its measurement, one after another (the
    /// tests' way of taking a sample's steps apart).
    #[cfg(test)]
    pub(crate) fn answer_each(&mut self, measurements: &[Measurement], arrivals: &mut [Arrival]) {
        let each = self.controllers.iter_mut().zip(measurements);
        for ((c, m), a) in each.zip(arrivals) {
            *a = answer(&self.law, c, m);
        }
    }
}

/// What vehicle controller `c` answers to measurement `m` at once (nothing
/// for an external vehicle).
fn answer(law: &ControlLaw, c: &mut Option<VehicleController>, m: &Measurement) -> Arrival {
    Arrival {
        command: c.as_mut().map(|c| law.command(c, m)),
        ..Arrival::default()
    }
}

impl Boundary for InProcess {
    fn begin(&mut self, _: u64, _: f64, _: &mut Vec<Event>) {}

    fn exchange(
        &mut self,
        world: &mut World,
        _: u64,
        _: f64,
        arrivals: &mut [Arrival],
        events: &mut Vec<Event>,
    ) -> Exchange {
        // Sensing, the controllers and the hold in one pass over the vehicles.
        let law = &self.law;
        let answer = |c: &mut Option<VehicleController>, m: &Measurement| answer(law, c, m);
        world.sense_answer_apply(&mut self.controllers, arrivals, &answer, &mut |e| {
            events.push(e);
        });
        Exchange::Applied
    }

    fn collect(&mut self, _: u64, _: f64, _: &mut [Arrival], _: &mut Vec<Event>) {}
}

/// The controllers behind the scenario's faulty links.
#[derive(Debug)]
pub struct Faulty {
    agents: InProcess,
    responders: Vec<Responder>,
    ids: Vec<u32>,
    links: FaultyLinks,
    intake: CommandIntake,
    sense_late: Vec<bool>,
}

impl Faulty {
    /// Scenario `s`'s controllers behind its faults.
    pub fn new(s: &Scenario) -> Self {
        let ids: Vec<u32> = s.vehicles.iter().map(|v| v.id.0).collect();
        let run: RunName = "sim"
            .parse()
            .unwrap_or_else(|_| unreachable!("a valid name"));
        let mut intake = CommandIntake::new(run, &ids, s.params.v_max_m_s, true);
        intake.under_faults();
        intake.all_alive();
        Self {
            agents: InProcess::new(s),
            responders: ids
                .iter()
                .map(|&id| Responder::new(VehicleId(id)))
                .collect(),
            links: FaultyLinks::new(s.faults.clone(), &ids, s.sample_period_s, s.seed),
            intake,
            sense_late: vec![false; ids.len()],
            ids,
        }
    }

    /// Each vehicle's controller state.
    pub fn controllers(&self) -> &[Option<VehicleController>] {
        self.agents.controllers()
    }

    /// What the faults did so far.
    pub fn counters(&self) -> FaultCounters {
        self.links.counters()
    }
}

impl Boundary for Faulty {
    fn begin(&mut self, k: u64, t: f64, _: &mut Vec<Event>) {
        self.links.begin_tick(k, t);
        self.intake.begin_tick(k);
        self.intake.offer_due(&mut self.links);
    }

    fn exchange(
        &mut self,
        world: &mut World,
        k: u64,
        t: f64,
        _: &mut [Arrival],
        _: &mut Vec<Event>,
    ) -> Exchange {
        for (i, m) in world.sense().iter().enumerate() {
            self.deliver(i, k, t, m);
        }
        Exchange::Later
    }

    fn collect(&mut self, _: u64, _: f64, arrivals: &mut [Arrival], events: &mut Vec<Event>) {
        for ((a, c), late) in arrivals
            .iter_mut()
            .zip(self.intake.take())
            .zip(&self.sense_late)
        {
            a.command = c.map(|(u, _)| u);
            a.late = c.is_some_and(|(_, late)| late);
            a.sense_lost = *late;
        }
        events.extend(self.links.take_events());
    }
}

impl Faulty {
    /// Vehicle `i`'s measurement for sample `k`, through the links to its
    /// in-process agent and back.
    fn deliver(&mut self, i: usize, k: u64, t: f64, m: &Measurement) {
        let sense = wire::encode(&Sense::of(self.ids[i], k, t, m));
        let out = self.links.sense(i, k, t, sense);
        self.sense_late[i] = !out.on_time;
        for p in out.publish {
            let reply = match self.responders[i].receive(&p) {
                Received::Fresh { sense, measurement } => {
                    let a = &mut self.agents;
                    let Some(c) = a.controllers[i].as_mut() else {
                        continue; // external: nobody answers in process
                    };
                    let u = a.law.command(c, &measurement);
                    self.responders[i].answer(&sense, u).to_vec()
                }
                Received::Repeat(b) => b.to_vec(),
                Received::Dropped => continue,
            };
            self.intake.offer_through(&mut self.links, i, t, &reply);
        }
    }
}
