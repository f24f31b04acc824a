//! One sample loop for every way a run is taken. Each sample k:
//!
//! 1. [`Boundary::begin`]: the boundary's own events (faults starting or ending,
//!    agents joining or leaving);
//! 2. [`Boundary::exchange`]: the world measures every vehicle and the
//!    boundary hands the measurements on: published (the world process, the
//!    faulty links), or answered by in-process controllers in the same pass
//!    and applied at once;
//! 3. the caller may wait here (the world process's clock);
//! 4. unless the answers were applied in step 2, [`Boundary::collect`] says
//!    what arrived for each vehicle and `World::apply` keeps the zero-order
//!    hold and the failsafe; the sample and its events are recorded; the
//!    world advances by T (not after the last).
//!
//! The boundaries: [`crate::inprocess::InProcess`] (controllers called
//! directly), [`crate::inprocess::Faulty`] (the same through the faulty
//! links) and the world process's Zenoh boundary. The simulation and the
//! processes differ only there, so "lockstep over processes equals `sim`"
//! holds by construction and stays tested.

use crate::engine::World;
pub use crate::failsafe::Arrival;
use crate::record::Recorder;
use scentswarm_model::scenario::Scenario;
use scentswarm_records::Event;
use scentswarm_records::RunMetrics;
use serde::{Deserialize, Serialize};
use std::io;

/// The world's side of the link to the vehicles' controllers, one sample at a time.
pub trait Boundary {
    /// Sample `k` (at time `t`) begins; the boundary's own events go into `events`.
    fn begin(&mut self, k: u64, t: f64, events: &mut Vec<Event>);
    /// Senses `world` for sample `k` and hands every measurement on. Either
    /// the answers come later ([`Exchange::Later`]: [`Boundary::collect`]
    /// takes them), or controllers in this process answered each measurement
    /// as it was taken and the world applied them in the same pass
    /// (`World::sense_answer_apply`; [`Exchange::Applied`], with the applied
    /// events in `events`).
    fn exchange(
        &mut self,
        world: &mut World,
        k: u64,
        t: f64,
        arrivals: &mut [Arrival],
        events: &mut Vec<Event>,
    ) -> Exchange;
    /// What reached the world for sample `k` by the end of its wait, per
    /// vehicle; drops and the like go into `events`. Called after
    /// [`Exchange::Later`] only.
    fn collect(&mut self, k: u64, t: f64, arrivals: &mut [Arrival], events: &mut Vec<Event>);
}

/// How a sample's answers reach the world.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Exchange {
    /// They arrive on their own; the stepper collects and applies them.
    #[default]
    Later,
    /// They were applied with the sensing.
    Applied,
}

/// The sample loop's state: the world and where the run is (serialisable, for
/// the world process's checkpoints).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Stepper {
    world: World,
    scenario: String,
    seed: u64,
    last_tick: u64,
    /// The next sample to take (last_tick + 1 when done).
    next: u64,
    #[serde(skip)]
    arrivals: Vec<Arrival>,
    #[serde(skip)]
    events: Vec<Event>,
    /// How this sample's answers reach the world (set by [`Stepper::sense`]).
    #[serde(skip)]
    exchanged: Exchange,
}

impl Stepper {
    /// A run of scenario `s` at t = 0.
    pub fn new(s: &Scenario) -> Self {
        Self {
            world: World::new(s),
            scenario: s.name.clone(),
            seed: s.seed,
            last_tick: s.sample_count(),
            next: 0,
            arrivals: Vec::new(),
            events: Vec::new(),
            exchanged: Exchange::Later,
        }
    }

    /// The world.
    pub fn world(&self) -> &World {
        &self.world
    }

    /// The next sample to take.
    pub fn next_tick(&self) -> u64 {
        self.next
    }

    /// The last sample of the run (samples are 0..=last).
    pub fn last_tick(&self) -> u64 {
        self.last_tick
    }

    /// Whether every sample has been taken.
    pub(crate) fn is_done(&self) -> bool {
        self.next > self.last_tick
    }

    /// Records the start of the run (or, for a resumed run, where it resumed).
    pub fn start(&mut self, rec: &mut dyn Recorder, resumed: bool) -> io::Result<()> {
        let e = if resumed {
            Event::RunResumed {
                t: self.world.time_s(),
                tick: self.next,
            }
        } else {
            Event::RunStarted {
                t: self.world.time_s(),
                scenario: self.scenario.clone(),
                seed: self.seed,
                vehicles: self.world.ids().len(),
            }
        };
        rec.event(&e)
    }

    /// Steps 1–2: begins the next sample and senses every vehicle, handing
    /// each measurement to `b`. Returns the sample's index.
    pub fn sense<B: Boundary>(&mut self, b: &mut B) -> u64 {
        let (k, t) = (self.next, self.world.time_s());
        debug_assert_eq!(k, self.world.tick());
        b.begin(k, t, &mut self.events);
        let n = self.world.ids().len();
        if self.arrivals.len() != n {
            self.arrivals.resize(n, Arrival::default());
        }
        self.exchanged = b.exchange(&mut self.world, k, t, &mut self.arrivals, &mut self.events);
        k
    }

    /// Step 4: takes what arrived, applies the hold and the failsafe, records
    /// the sample and its events, and advances (except after the last sample).
    pub fn finish<B: Boundary>(&mut self, b: &mut B, rec: &mut dyn Recorder) -> io::Result<()> {
        let (k, t) = (self.next, self.world.time_s());
        if self.exchanged == Exchange::Later {
            b.collect(k, t, &mut self.arrivals, &mut self.events);
            let events = &mut self.events;
            self.world.apply(&self.arrivals, &mut |e| events.push(e));
        }
        for e in self.events.drain(..) {
            rec.event(&e)?;
        }
        rec.sample(&self.world)?;
        if k < self.last_tick {
            let events = &mut self.events;
            self.world.advance(&mut |e| events.push(e));
            for e in self.events.drain(..) {
                rec.event(&e)?;
            }
        }
        self.next += 1;
        Ok(())
    }

    /// One whole sample with nothing to wait for in between (the pool kept
    /// [awake](crate::parallel::awake) through it when the vehicles are spread).
    pub fn step<B: Boundary>(&mut self, b: &mut B, rec: &mut dyn Recorder) -> io::Result<()> {
        let spread = crate::parallel::worth_it(self.world.ids().len());
        let mut sample = || {
            self.sense(b);
            self.finish(b, rec)
        };
        if spread {
            // Its forks follow each other closely: no thread sleeps between them.
            crate::parallel::awake(sample)
        } else {
            sample()
        }
    }

    /// Records the end of the run and returns its metrics.
    pub fn end(&self, rec: &mut dyn Recorder, interrupted: bool) -> io::Result<RunMetrics> {
        let t = self.world.time_s();
        let e = if interrupted {
            Event::RunInterrupted { t }
        } else {
            Event::RunFinished {
                t,
                samples: self.next,
            }
        };
        rec.event(&e)?;
        Ok(self.metrics())
    }

    /// The metrics so far.
    pub fn metrics(&self) -> RunMetrics {
        let ids: Vec<u32> = self.world.ids().iter().map(|id| id.0).collect();
        self.world.metrics().finish(&ids)
    }
}
