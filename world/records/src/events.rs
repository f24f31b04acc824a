//! The run's log, as written to `events.jsonl`: one JSON object a line, tagged
//! by `event`. The world's own events (collisions, the failsafe's stops) and
//! the boundary's (faults, agents joining and leaving, messages dropped) share
//! this one enum because they share one file; neither side knows the other.

use scentswarm_model::faults::{DropReason, FaultKind, Link};
use scentswarm_model::scenario::VehicleId;
use serde::{Deserialize, Serialize};

/// Something that happened during a run, as written to events.jsonl.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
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
    /// An agent's liveliness token appeared.
    AgentJoined {
        /// Simulated time, s.
        t: f64,
        /// The vehicle.
        id: VehicleId,
    },
    /// An agent's liveliness token went away.
    AgentLeft {
        /// Simulated time, s.
        t: f64,
        /// The vehicle.
        id: VehicleId,
    },
    /// The world stopped a vehicle after `cmd_timeout` samples without a command.
    StaleStop {
        /// Simulated time, s.
        t: f64,
        /// The vehicle.
        id: VehicleId,
    },
    /// A stopped vehicle got a command again.
    Resumed {
        /// Simulated time, s.
        t: f64,
        /// The vehicle.
        id: VehicleId,
    },
    /// A fault came into force.
    FaultStarted {
        /// Simulated time, s.
        t: f64,
        /// Its index in the scenario's faults.
        fault: usize,
        /// Its kind.
        kind: FaultKind,
    },
    /// A fault ended.
    FaultEnded {
        /// Simulated time, s.
        t: f64,
        /// Its index in the scenario's faults.
        fault: usize,
        /// Its kind.
        kind: FaultKind,
    },
    /// A fault kept a message from its receiver.
    MessageDropped {
        /// Simulated time, s.
        t: f64,
        /// The vehicle.
        id: VehicleId,
        /// Which message.
        link: Link,
        /// Why.
        reason: DropReason,
        /// Index of the fault.
        fault: usize,
    },
    /// A killed world went on from its checkpoint.
    RunResumed {
        /// Simulated time, s.
        t: f64,
        /// The sample it went on from.
        tick: u64,
    },
    /// The run was interrupted before its end.
    RunInterrupted {
        /// Simulated time, s.
        t: f64,
    },
    /// The run ended.
    RunFinished {
        /// Simulated time, s.
        t: f64,
        /// Samples taken.
        samples: u64,
    },
}

/// How much an event matters to someone watching the run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Severity {
    /// A message a fault kept back: routine under a lossy fault.
    Debug,
    /// The run's course: start, end, agents, faults.
    Info,
    /// Something went wrong for a vehicle: a stop, a lost agent.
    Warning,
    /// Two vehicles touched.
    Error,
}

impl Event {
    /// Simulated time of the event, s.
    pub fn t(&self) -> f64 {
        match self {
            Event::RunStarted { t, .. }
            | Event::Collision { t, .. }
            | Event::AgentJoined { t, .. }
            | Event::AgentLeft { t, .. }
            | Event::StaleStop { t, .. }
            | Event::Resumed { t, .. }
            | Event::FaultStarted { t, .. }
            | Event::FaultEnded { t, .. }
            | Event::MessageDropped { t, .. }
            | Event::RunResumed { t, .. }
            | Event::RunInterrupted { t }
            | Event::RunFinished { t, .. } => *t,
        }
    }

    /// Its kind (the `event` tag of events.jsonl), how much it matters, and one
    /// lower-case line for a person.
    pub fn describe(&self) -> (&'static str, Severity, String) {
        use Severity::{Debug, Error, Info, Warning};
        match self {
            Event::RunStarted {
                scenario,
                seed,
                vehicles,
                ..
            } => (
                "run_started",
                Info,
                format!("run of {scenario} started: {vehicles} vehicles, seed {seed}"),
            ),
            Event::Collision { a, b, .. } => ("collision", Error, format!("collision {a}–{b}")),
            Event::AgentJoined { id, .. } => ("agent_joined", Info, format!("agent {id} joined")),
            Event::AgentLeft { id, .. } => ("agent_left", Warning, format!("agent {id} left")),
            Event::StaleStop { id, .. } => (
                "stale_stop",
                Warning,
                format!("vehicle {id} stopped (stale)"),
            ),
            Event::Resumed { id, .. } => ("resumed", Info, format!("vehicle {id} resumed")),
            Event::FaultStarted { fault, kind, .. } => (
                "fault_started",
                Info,
                format!("fault {fault} ({kind:?}) started").to_lowercase(),
            ),
            Event::FaultEnded { fault, kind, .. } => (
                "fault_ended",
                Info,
                format!("fault {fault} ({kind:?}) ended").to_lowercase(),
            ),
            Event::MessageDropped {
                id,
                link,
                reason,
                fault,
                ..
            } => (
                "message_dropped",
                Debug,
                format!("{link:?} of vehicle {id} dropped ({reason:?}, fault {fault})")
                    .to_lowercase(),
            ),
            Event::RunResumed { tick, .. } => (
                "run_resumed",
                Warning,
                format!("world resumed from sample {tick}"),
            ),
            Event::RunInterrupted { .. } => ("run_interrupted", Warning, "run interrupted".into()),
            Event::RunFinished { samples, .. } => (
                "run_finished",
                Info,
                format!("run finished after {samples} samples"),
            ),
        }
    }
}

/// Hands every event of events.jsonl at `path`, in its first `len` bytes
/// (`u64::MAX`: all), to `each` with its line (from 1), holding one line at a
/// time; returns the events read. No file is no events. A last line that is
/// not an event (an interrupted run's, cut short) ends the log; any other is
/// an error naming its line.
pub fn for_each(
    path: &std::path::Path,
    len: u64,
    mut each: impl FnMut(usize, Event),
) -> anyhow::Result<usize> {
    use anyhow::Context;
    use std::io::{BufRead, Read};
    let Ok(file) = std::fs::File::open(path) else {
        return Ok(0);
    };
    let (mut read, mut line_no) = (0, 0);
    let mut bad: Option<(usize, serde_json::Error)> = None;
    for line in std::io::BufReader::new(file.take(len)).lines() {
        let line = line.with_context(|| format!("cannot read {}", path.display()))?;
        line_no += 1;
        if line.trim().is_empty() {
            continue;
        }
        if let Some((n, e)) = bad.take() {
            anyhow::bail!("{} line {n}: not an event: {e}", path.display());
        }
        match serde_json::from_str(&line) {
            Ok(e) => {
                read += 1;
                each(line_no, e);
            }
            Err(e) => bad = Some((line_no, e)),
        }
    }
    Ok(read)
}

/// Every event of events.jsonl at `path` in its first `len` bytes, as [`for_each`] reads them.
pub fn read(path: &std::path::Path, len: u64) -> anyhow::Result<Vec<Event>> {
    let mut events = Vec::new();
    for_each(path, len, |_, e| events.push(e))?;
    Ok(events)
}
