//! The world's boundary under network faults, for the in-process simulation:
//! each vehicle's Senses and Cmds pass through the [`FaultInjector`] (lost,
//! delayed, duplicated, corrupted or cut off), and the world keeps the
//! zero-order hold and the `cmd_timeout` failsafe exactly as the world process
//! does with real agents (see [`scentswarm_common::faults`] for the semantics).

use crate::engine::{Event, LinkLoss, World};
use scentswarm_common::controller::{ControlLaw, VehicleController};
use scentswarm_common::faults::{DropReason, Fate, FaultInjector, Link, Transition};
use scentswarm_common::scenario::{Scenario, VehicleId};
use scentswarm_common::{Measurement, WheelSpeeds};
use serde::{Deserialize, Serialize};

/// What the faults did, over the whole run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct FaultCounters {
    /// Senses that never arrived.
    pub sense_dropped: u64,
    /// Cmds that never arrived.
    pub cmd_dropped: u64,
    /// Of the dropped messages, those corrupted (rejected by the decoder).
    pub corrupted: u64,
    /// Messages that arrived late.
    pub delayed: u64,
    /// Messages that arrived twice (the copy is rejected).
    pub duplicated: u64,
    /// Senses the agent did not run its controller on: older than, or the same
    /// tick as, the last it took (the same tick is answered again with the same Cmd).
    pub stale_senses: u64,
    /// Cmds the world ignored because it had applied a newer one.
    pub stale_cmds: u64,
}

impl FaultCounters {
    /// Counts one message's fate; a drop is also an event.
    pub fn record(&mut self, link: Link, fate: Fate, t: f64, id: VehicleId) -> Option<Event> {
        match fate {
            Fate::Drop { reason, fault } => {
                match link {
                    Link::Sense => self.sense_dropped += 1,
                    Link::Cmd => self.cmd_dropped += 1,
                }
                self.corrupted += u64::from(reason == DropReason::Corrupt);
                Some(Event::MessageDropped {
                    t,
                    id,
                    link,
                    reason,
                    fault,
                })
            }
            Fate::Deliver { delay, copies } => {
                self.delayed += u64::from(delay > 0);
                self.duplicated += u64::from(copies > 1);
                None
            }
        }
    }
}

/// The event of a fault starting or ending at time `t`.
pub fn transition_event(tr: Transition, t: f64) -> Event {
    let (fault, kind) = (tr.fault, tr.kind);
    if tr.starts {
        Event::FaultStarted { t, fault, kind }
    } else {
        Event::FaultEnded { t, fault, kind }
    }
}

/// A message in flight: (sample it arrives at, sample it belongs to, payload).
pub(crate) type InFlight<T> = Vec<(u64, u64, T)>;

/// Every vehicle's links and failsafe state.
#[derive(Debug, Clone)]
pub struct FaultyLinks {
    injector: FaultInjector,
    timeout: u32,
    senses: Vec<InFlight<Measurement>>,
    cmds: Vec<InFlight<WheelSpeeds>>,
    agent_last: Vec<Option<u64>>,
    agent_cmd: Vec<WheelSpeeds>,
    applied_last: Vec<Option<u64>>,
    missing: Vec<u32>,
    stale: Vec<bool>,
    sense_lost: Vec<bool>,
    counters: FaultCounters,
}

/// Takes the messages due by `now`, in the order of the samples they belong to.
pub(crate) fn due<T: Clone>(queue: &mut InFlight<T>, now: u64) -> Vec<(u64, T)> {
    let mut out: Vec<(u64, T)> = queue
        .iter()
        .filter(|(at, _, _)| *at <= now)
        .map(|(_, tick, m)| (*tick, m.clone()))
        .collect();
    queue.retain(|(at, _, _)| *at > now);
    out.sort_by_key(|(tick, _)| *tick);
    out
}

impl FaultyLinks {
    /// The links of a scenario's vehicles, or `None` when it has no faults.
    pub fn new(s: &Scenario) -> Option<Self> {
        if s.faults.is_empty() {
            return None;
        }
        let ids: Vec<u32> = s.vehicles.iter().map(|v| v.id.0).collect();
        let n = ids.len();
        Some(Self {
            injector: FaultInjector::new(&s.faults, &ids, s.sample_period_s, s.seed),
            timeout: s.cmd_timeout_samples,
            senses: vec![Vec::new(); n],
            cmds: vec![Vec::new(); n],
            agent_last: vec![None; n],
            agent_cmd: vec![WheelSpeeds::STOP; n],
            applied_last: vec![None; n],
            missing: vec![0; n],
            stale: vec![false; n],
            sense_lost: vec![false; n],
            counters: FaultCounters::default(),
        })
    }

    /// What the faults did so far.
    pub fn counters(&self) -> FaultCounters {
        self.counters
    }

    /// One sample: sense every vehicle, pass the Senses through the faults, run
    /// each agent's controller on what reaches it, pass the Cmds back, and hold
    /// the newest command that arrived (or apply the failsafe).
    pub fn control(
        &mut self,
        world: &mut World,
        law: &ControlLaw,
        controllers: &mut [VehicleController],
        on_event: &mut dyn FnMut(Event),
    ) {
        let k = world.tick();
        let t = world.time_s();
        let ids = world.ids().to_vec();
        for tr in self.injector.transitions(k) {
            on_event(transition_event(tr, t));
        }
        let mut events = Vec::new();
        world.sense_and_control(|i, m| {
            let fate = self.injector.fate(Link::Sense, i, k);
            events.extend(self.counters.record(Link::Sense, fate, t, ids[i]));
            self.sense_lost[i] = true;
            if let Fate::Deliver { delay, copies } = fate {
                for _ in 0..copies {
                    self.senses[i].push((k + u64::from(delay), k, *m));
                }
            }
            for (tick, m) in due(&mut self.senses[i], k) {
                if tick == k {
                    self.sense_lost[i] = false;
                }
                if self.agent_last[i].is_some_and(|last| tick < last) {
                    self.counters.stale_senses += 1;
                    continue;
                }
                let u = if self.agent_last[i] == Some(tick) {
                    // The agent answers a repeated Sense with the same Cmd again.
                    self.counters.stale_senses += 1;
                    self.agent_cmd[i]
                } else {
                    self.agent_last[i] = Some(tick);
                    let u = law.command(&mut controllers[i], &m);
                    self.agent_cmd[i] = u;
                    u
                };
                let fate = self.injector.fate(Link::Cmd, i, k);
                events.extend(self.counters.record(Link::Cmd, fate, t, ids[i]));
                if let Fate::Deliver { delay, copies } = fate {
                    for _ in 0..copies {
                        self.cmds[i].push((k + u64::from(delay), tick, u));
                    }
                }
            }
            None
        });
        for e in events {
            on_event(e);
        }
        for (i, &id) in ids.iter().enumerate() {
            let mut newest = None;
            for (tick, u) in due(&mut self.cmds[i], k) {
                if self.applied_last[i].is_some_and(|last| tick <= last) {
                    self.counters.stale_cmds += 1;
                } else {
                    self.applied_last[i] = Some(tick);
                    newest = Some(u);
                }
            }
            let mut stopped_now = false;
            match newest {
                Some(u) => {
                    self.missing[i] = 0;
                    if self.stale[i] {
                        self.stale[i] = false;
                        on_event(Event::Resumed { t, id });
                    }
                    world.hold(i, u);
                }
                None => {
                    self.missing[i] += 1;
                    if self.missing[i] >= self.timeout && !self.stale[i] {
                        self.stale[i] = true;
                        stopped_now = true;
                        world.hold(i, WheelSpeeds::STOP);
                        on_event(Event::StaleStop { t, id });
                    }
                }
            }
            let loss = LinkLoss {
                sample: self.sense_lost[i],
                command: newest.is_none(),
            };
            if loss.sample || loss.command {
                world.mark_lost(i, loss, stopped_now);
            }
        }
    }
}
