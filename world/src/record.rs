//! What the sample loop hands each sample and event to: a [`Recorder`]. The
//! run directory's writers ([`scentswarm_records::Sink`]s: the whole
//! [`RunRecorder`](scentswarm_records::RunRecorder), trajectory.csv alone,
//! the paths) take the sample as the records hold it; the world process's
//! live publisher takes the world itself.

use crate::engine::World;
use scentswarm_records::{Event, Sink};
use std::io;

/// Receives every sample and event of a run.
pub trait Recorder {
    /// Called once per sample, after the commands for it are held.
    fn sample(&mut self, world: &World) -> io::Result<()>;
    /// Called for every event.
    fn event(&mut self, event: &Event) -> io::Result<()>;
}

impl<S: Sink> Recorder for S {
    fn sample(&mut self, world: &World) -> io::Result<()> {
        Sink::sample(self, &world.sample())
    }
    fn event(&mut self, event: &Event) -> io::Result<()> {
        Sink::event(self, event)
    }
}

/// Hands everything to two recorders, the first first.
pub struct Both<'a>(pub &'a mut dyn Recorder, pub &'a mut dyn Recorder);

impl Recorder for Both<'_> {
    fn sample(&mut self, world: &World) -> io::Result<()> {
        self.0.sample(world)?;
        self.1.sample(world)
    }
    fn event(&mut self, event: &Event) -> io::Result<()> {
        self.0.event(event)?;
        self.1.event(event)
    }
}

/// Records nothing (benchmarks, sweeps).
#[derive(Debug, Default)]
pub struct NullRecorder;

impl Recorder for NullRecorder {
    fn sample(&mut self, _: &World) -> io::Result<()> {
        Ok(())
    }
    fn event(&mut self, _: &Event) -> io::Result<()> {
        Ok(())
    }
}
