//! `scentswarm check RUNDIR`: judges a finished run's history from its records
//! alone, as a Jepsen checker judges a history after the fact.
//!
//! What it holds a run to:
//! - every vehicle has every sample exactly once, in order, up to the sample
//!   count that `run_finished` gives (`samples.rs`);
//! - each pose follows from the previous one and the command recorded as held
//!   over the interval (the exact transition, to 1e-9 m; a failsafe stop is
//!   recorded as the held (0, 0)), P sits `a` ahead of the centre, and no
//!   wheel exceeds v_max (`physics.rs`);
//! - every contact of two bodies along the arcs is reported in events.jsonl,
//!   and every reported collision happened (`physics.rs`);
//! - metrics.json's counters equal what the records show, and every fault
//!   that started ended or was still in force at the run's end (`tally.rs`).
//!
//! The checker shares nothing with the world's run loop but the transition
//! (model.md §1) and the contact test's 0.05 s steps: it recomputes from
//! trajectory.csv, whose numbers are written in shortest round-trip form.

mod physics;
mod samples;
mod tally;

use crate::events::Event;
use crate::rundir::{self, RunDir};
use anyhow::Context;
use scentswarm_model::scenario::{Scenario, file};
use std::fmt;
use std::path::Path;

/// Most lines of one kind listed; the rest are counted in one line.
pub const MAX_LINES_PER_KIND: usize = 20;

/// One broken promise, as one line.
#[derive(Debug, Clone, PartialEq)]
pub struct Violation {
    /// Which check found it: `samples`, `transition`, `collision`, `metrics`, `faults`, `run`.
    pub kind: &'static str,
    /// What is wrong, naming the vehicle, sample, row or line.
    pub what: String,
}

impl fmt::Display for Violation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.kind, self.what)
    }
}

/// What [`check`] found.
#[derive(Debug, Clone, Default)]
pub struct Verdict {
    /// Vehicles in the scenario.
    pub vehicles: usize,
    /// Samples in trajectory.csv (distinct sample times).
    pub samples: u64,
    /// Contacts found along the arcs (each reported or a violation).
    pub contacts: usize,
    /// Every violation, in the order of the checks.
    pub violations: Vec<Violation>,
}

impl Verdict {
    /// Whether the run kept every promise.
    pub fn passed(&self) -> bool {
        self.violations.is_empty()
    }

    /// The violations as lines, at most [`MAX_LINES_PER_KIND`] of each kind
    /// and then one line saying how many more.
    pub fn lines(&self) -> Vec<String> {
        let mut out = Vec::new();
        let mut shown: Vec<(&str, usize)> = Vec::new();
        for v in &self.violations {
            let n = match shown.iter_mut().find(|(k, _)| *k == v.kind) {
                Some((_, n)) => n,
                None => {
                    shown.push((v.kind, 0));
                    &mut shown.last_mut().expect("just pushed").1
                }
            };
            *n += 1;
            if *n <= MAX_LINES_PER_KIND {
                out.push(v.to_string());
            }
        }
        for (kind, n) in shown {
            if n > MAX_LINES_PER_KIND {
                out.push(format!(
                    "{kind}: … and {} more of this kind",
                    n - MAX_LINES_PER_KIND
                ));
            }
        }
        out
    }
}

/// Collects violations of one kind.
pub(crate) struct Found<'a> {
    kind: &'static str,
    out: &'a mut Vec<Violation>,
}

impl Found<'_> {
    pub(crate) fn add(&mut self, what: String) {
        self.out.push(Violation {
            kind: self.kind,
            what,
        });
    }
}

/// Judges run directory `dir`. An error means the records cannot be read at
/// all (no such directory, no scenario); everything else is a violation.
pub fn check(dir: &Path) -> anyhow::Result<Verdict> {
    let run = RunDir::new(dir);
    run.require(&[rundir::SCENARIO])?;
    let scenario_path = run.scenario();
    let scenario: Scenario = file::load(&scenario_path)
        .with_context(|| format!("cannot read {}", scenario_path.display()))?;
    let mut violations = Vec::new();
    let events = tally::read_events(dir, &mut found("run", &mut violations));
    let finished = tally::judge_run_events(&scenario, &events, &mut found("run", &mut violations));
    let table = samples::read(
        dir,
        &scenario,
        finished,
        &mut found("samples", &mut violations),
    )?;
    physics::judge_transitions(&scenario, &table, &mut found("transition", &mut violations));
    physics::judge_stops(
        &scenario,
        &table,
        &events,
        &mut found("transition", &mut violations),
    );
    let contacts = physics::judge_collisions(
        &scenario,
        &table,
        &events,
        &mut found("collision", &mut violations),
    );
    tally::judge_metrics(
        dir,
        &scenario,
        &table,
        &events,
        &mut found("metrics", &mut violations),
    );
    tally::judge_faults(
        &events,
        finished.is_some(),
        &mut found("faults", &mut violations),
    );
    Ok(Verdict {
        vehicles: scenario.vehicles.len(),
        samples: table.ticks(),
        contacts,
        violations,
    })
}

fn found<'a>(kind: &'static str, out: &'a mut Vec<Violation>) -> Found<'a> {
    Found { kind, out }
}

/// An event's line in events.jsonl (from 1) with the event.
pub(crate) type Lined = (usize, Event);
