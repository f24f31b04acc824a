//! One order for a run's events and samples, live or read back: each sample
//! after every event up to its time, and each vehicle's link status in it
//! (gone between its agent's leaving and joining, stale between a stale stop
//! and a resume, cut in a sample where a partition dropped its messages).
//! The web view's replay and run.mcap (written live or exported later) both
//! go through it.

use crate::events::Event;
use scentswarm_model::faults::DropReason;
use scentswarm_protocol::{SwarmFrame, VehicleStatus};
use std::collections::{HashMap, HashSet, VecDeque};

/// What a timeline hands on, in the run's order.
#[derive(Debug, Clone, PartialEq)]
pub enum Item {
    /// Line `line` (from 1) of events.jsonl.
    Event {
        /// Its line in events.jsonl, from 1.
        line: usize,
        /// The event.
        event: Event,
    },
    /// One sample, with every vehicle's status set.
    Sample(SwarmFrame),
}

/// Puts a run's events and samples in one order, the same whether they come
/// live from a run or are read back from its records: each sample after every
/// event up to its time, and each vehicle's status in it from those events.
///
/// It holds one sample back: an event of time ≤ t_k recorded after sample k
/// (an agent's leaving noticed between samples) still comes before it.
#[derive(Debug, Default)]
pub struct Timeline {
    pending: VecDeque<(usize, Event)>,
    held: Option<SwarmFrame>,
    lines: usize,
    period: f64,
    gone: HashSet<u32>,
    stale: HashSet<u32>,
    cut: HashMap<u64, Vec<u32>>,
}

impl Timeline {
    /// A timeline for a run with sample period `period` s.
    pub fn new(period: f64) -> Self {
        Self {
            period,
            ..Self::default()
        }
    }

    /// Takes the run's next event (the next line of events.jsonl).
    pub fn event(&mut self, event: Event) {
        self.lines += 1;
        self.pending.push_back((self.lines, event));
    }

    /// Takes the run's next sample; hands on the previous one and the events before it.
    pub fn frame(&mut self, frame: SwarmFrame, out: &mut impl FnMut(Item)) {
        if let Some(prev) = self.held.replace(frame) {
            self.release(prev, out);
        }
    }

    /// Hands on the sample held back and every event left.
    pub fn finish(mut self, out: &mut impl FnMut(Item)) {
        if let Some(prev) = self.held.take() {
            self.release(prev, out);
        }
        while let Some((line, event)) = self.pending.pop_front() {
            self.note(&event);
            out(Item::Event { line, event });
        }
    }

    fn release(&mut self, mut f: SwarmFrame, out: &mut impl FnMut(Item)) {
        while self.pending.front().is_some_and(|(_, e)| e.t() <= f.t) {
            let Some((line, event)) = self.pending.pop_front() else {
                break;
            };
            self.note(&event);
            out(Item::Event { line, event });
        }
        let cut = self.cut.remove(&f.tick).unwrap_or_default();
        for v in &mut f.vehicles {
            v.status = if self.gone.contains(&v.id) {
                VehicleStatus::Gone
            } else if cut.contains(&v.id) {
                VehicleStatus::Cut
            } else if self.stale.contains(&v.id) {
                VehicleStatus::Stale
            } else {
                VehicleStatus::Running
            };
        }
        out(Item::Sample(f));
    }

    fn note(&mut self, event: &Event) {
        match event {
            Event::StaleStop { id, .. } => {
                self.stale.insert(id.0);
            }
            Event::Resumed { id, .. } => {
                self.stale.remove(&id.0);
            }
            Event::AgentLeft { id, .. } => {
                self.gone.insert(id.0);
            }
            Event::AgentJoined { id, .. } => {
                self.gone.remove(&id.0);
            }
            Event::MessageDropped {
                t,
                id,
                reason: DropReason::Partition,
                ..
            } => {
                let tick = (t / self.period).round() as u64;
                let ids = self.cut.entry(tick).or_default();
                if !ids.contains(&id.0) {
                    ids.push(id.0);
                }
            }
            _ => {}
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use scentswarm_model::scenario::VehicleId;
    use scentswarm_model::sensing::{Measurement, NeighbourContact};
    use scentswarm_protocol::SwarmVehicle;

    fn frame(tick: u64, xs: &[f64]) -> SwarmFrame {
        SwarmFrame {
            tick,
            t: tick as f64,
            vehicles: xs
                .iter()
                .enumerate()
                .map(|(id, &x)| SwarmVehicle {
                    id: id as u32,
                    x_c: x,
                    y_c: 0.0,
                    theta: 0.0,
                    x_p: x,
                    y_p: 0.0,
                    u: [0.0; 2],
                    neighbour: None,
                    sense: Measurement {
                        goal_bearing: 0.0,
                        contact: Some(NeighbourContact {
                            range_m: 1.0,
                            bearing: 0.0,
                        }),
                    },
                    status: VehicleStatus::Running,
                    sense_lost: false,
                    cmd_lost: false,
                })
                .collect(),
        }
    }

    fn statuses(items: &[Item]) -> Vec<Vec<VehicleStatus>> {
        items
            .iter()
            .filter_map(|i| match i {
                Item::Sample(f) => Some(f.vehicles.iter().map(|v| v.status).collect()),
                Item::Event { .. } => None,
            })
            .collect()
    }

    #[test]
    fn statuses_follow_the_events_and_a_late_event_still_comes_first() {
        let id = |n| VehicleId(n);
        let mut tl = Timeline::new(1.0);
        let mut items = Vec::new();
        let mut out = |i| items.push(i);
        tl.frame(frame(0, &[0.0, 5.0]), &mut out);
        tl.event(Event::StaleStop { t: 1.0, id: id(0) });
        tl.frame(frame(1, &[0.0, 5.0]), &mut out);
        tl.frame(frame(2, &[0.0, 5.0]), &mut out);
        // Recorded after sample 2 but of its time: it still applies to sample 2.
        tl.event(Event::AgentLeft { t: 2.0, id: id(1) });
        tl.event(Event::Resumed { t: 3.0, id: id(0) });
        tl.frame(frame(3, &[0.0, 5.0]), &mut out);
        tl.event(Event::AgentJoined { t: 4.0, id: id(1) });
        tl.event(Event::MessageDropped {
            t: 4.0,
            id: id(0),
            link: scentswarm_model::faults::Link::Sense,
            reason: DropReason::Partition,
            fault: 0,
        });
        tl.frame(frame(4, &[0.0, 5.0]), &mut out);
        tl.frame(frame(5, &[0.0, 5.0]), &mut out);
        tl.finish(&mut out);
        use VehicleStatus::*;
        assert_eq!(
            statuses(&items),
            vec![
                vec![Running, Running],
                vec![Stale, Running],
                vec![Stale, Gone],
                vec![Running, Gone],
                vec![Cut, Running],
                vec![Running, Running],
            ]
        );
        let lines: Vec<usize> = items
            .iter()
            .filter_map(|i| match i {
                Item::Event { line, .. } => Some(*line),
                Item::Sample(_) => None,
            })
            .collect();
        assert_eq!(lines, vec![1, 2, 3, 4, 5]);
    }
}
