//! events.jsonl's run markers and faults, and metrics.json's counters against
//! what the records show.

use super::samples::Table;
use super::{Found, Lined};
use crate::events::Event;
use crate::rundir::RunDir;
use scentswarm_model::scenario::Scenario;
use serde_json::Value;
use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// Every event of `dir`'s events.jsonl with its line; an unreadable line is a violation.
pub(crate) fn read_events(dir: &Path, found: &mut Found) -> Vec<Lined> {
    let path = RunDir::new(dir).events();
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) => {
            found.add(format!("cannot read events.jsonl: {e}"));
            return Vec::new();
        }
    };
    let mut events = Vec::new();
    for (n, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        match serde_json::from_str::<Event>(line) {
            Ok(e) => events.push((n + 1, e)),
            Err(e) => found.add(format!("events.jsonl line {}: not an event: {e}", n + 1)),
        }
    }
    events
}

/// run_started first and matching the scenario, run_finished last: returns the
/// sample count run_finished gives (none when the run did not finish).
pub(crate) fn judge_run_events(s: &Scenario, events: &[Lined], found: &mut Found) -> Option<u64> {
    match events.first() {
        Some((_, Event::RunStarted { seed, vehicles, .. })) => {
            if *seed != s.seed || *vehicles != s.vehicles.len() {
                found.add(format!(
                    "events.jsonl line 1: run_started has seed {seed} and {vehicles} vehicles, scenario.toml seed {} and {} vehicles",
                    s.seed,
                    s.vehicles.len()
                ));
            }
        }
        _ => found.add("events.jsonl does not begin with run_started".into()),
    }
    let mut finished = None;
    for (line, e) in events {
        match e {
            Event::RunFinished { samples, .. } => {
                if finished.is_some() {
                    found.add(format!("events.jsonl line {line}: a second run_finished"));
                }
                finished = Some(*samples);
            }
            Event::RunInterrupted { t } => found.add(format!(
                "events.jsonl line {line}: the run was interrupted at t = {t} s"
            )),
            _ if finished.is_some() => {
                found.add(format!(
                    "events.jsonl line {line}: an event after run_finished"
                ));
            }
            _ => {}
        }
    }
    if finished.is_none() {
        found.add(
            "events.jsonl has no run_finished: the run did not end (killed, interrupted or still going)"
                .into(),
        );
    }
    finished
}

/// What the records show for one vehicle, or for the whole run.
#[derive(Debug, Default, Clone, Copy, PartialEq)]
struct Counts {
    lost_samples: u64,
    lost_commands: u64,
    stale_stops: u64,
}

impl Counts {
    fn compare(&self, json: &Value, whose: &str, found: &mut Found) {
        for (name, want) in [
            ("lost_samples", self.lost_samples),
            ("lost_commands", self.lost_commands),
            ("stale_stops", self.stale_stops),
        ] {
            let got = json.get(name).and_then(Value::as_u64);
            if got != Some(want) {
                found.add(format!(
                    "metrics.json {whose} {name} is {}, the records show {want}",
                    got.map_or("missing".into(), |g| g.to_string())
                ));
            }
        }
    }
}

/// metrics.json's loss, stop and collision counters against trajectory.csv and events.jsonl.
pub(crate) fn judge_metrics(
    dir: &Path,
    s: &Scenario,
    table: &Table,
    events: &[Lined],
    found: &mut Found,
) {
    let path = RunDir::new(dir).metrics();
    let json: Value = match std::fs::read_to_string(&path)
        .map_err(|e| e.to_string())
        .and_then(|t| serde_json::from_str(&t).map_err(|e| e.to_string()))
    {
        Ok(v) => v,
        Err(e) => return found.add(format!("cannot read metrics.json: {e}")),
    };
    let mut each = vec![Counts::default(); s.vehicles.len()];
    for (i, r) in table.rows() {
        each[i].lost_samples += u64::from(r.sense_lost);
        each[i].lost_commands += u64::from(r.cmd_lost);
    }
    let (mut collisions, mut pairs) = (0u64, BTreeSet::new());
    for (_, e) in events {
        match e {
            Event::StaleStop { id, .. } => {
                if let Some(i) = table.index_of(id.0) {
                    each[i].stale_stops += 1;
                }
            }
            Event::Collision { a, b, .. } => {
                collisions += 1;
                pairs.insert((a.0.min(b.0), a.0.max(b.0)));
            }
            _ => {}
        }
    }
    let total = each.iter().fold(Counts::default(), |t, c| Counts {
        lost_samples: t.lost_samples + c.lost_samples,
        lost_commands: t.lost_commands + c.lost_commands,
        stale_stops: t.stale_stops + c.stale_stops,
    });
    let summary = &json["summary"];
    total.compare(summary, "summary", found);
    for (name, want) in [
        ("collision_events", collisions),
        ("collisions", pairs.len() as u64),
        ("vehicles", s.vehicles.len() as u64),
    ] {
        let got = summary.get(name).and_then(Value::as_u64);
        if got != Some(want) {
            found.add(format!(
                "metrics.json summary {name} is {}, the records show {want}",
                got.map_or("missing".into(), |g| g.to_string())
            ));
        }
    }
    let listed: BTreeMap<u64, &Value> = json["vehicles"]
        .as_array()
        .into_iter()
        .flatten()
        .filter_map(|pair| Some((pair.get(0)?.as_u64()?, pair.get(1)?)))
        .collect();
    for (v, counts) in s.vehicles.iter().zip(&each) {
        match listed.get(&u64::from(v.id.0)) {
            Some(json) => counts.compare(json, &format!("vehicle {}", v.id), found),
            None => found.add(format!("metrics.json has no entry for vehicle {}", v.id)),
        }
    }
}

/// Every fault_started ends in a fault_ended of the same fault, or is still in
/// force when the run finishes; nothing ends that did not start.
pub(crate) fn judge_faults(events: &[Lined], finished: bool, found: &mut Found) {
    let mut open: BTreeMap<usize, (usize, f64)> = BTreeMap::new();
    for (line, e) in events {
        match e {
            Event::FaultStarted { t, fault, .. } => {
                if let Some((first, _)) = open.insert(*fault, (*line, *t)) {
                    found.add(format!(
                        "events.jsonl line {line}: fault {fault} started again without ending (it started on line {first})"
                    ));
                }
            }
            Event::FaultEnded { fault, .. } if open.remove(fault).is_none() => {
                found.add(format!(
                    "events.jsonl line {line}: fault {fault} ended without having started"
                ));
            }
            _ => {}
        }
    }
    if !finished {
        for (fault, (line, t)) in open {
            found.add(format!(
                "fault {fault} started at t = {t} s (events.jsonl line {line}) and neither ended nor saw the run's end"
            ));
        }
    }
}
