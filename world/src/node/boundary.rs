//! The world process's side of the network faults: every Sense it publishes and
//! every Cmd it receives passes through the same [`FaultInjector`] as in the
//! in-process simulation, with the same draws in the same order per vehicle, so
//! a faulty lockstep run over processes gives the simulation's trajectory.
//!
//! Corruption is real here: the bytes are flipped (positions drawn from a
//! generator of their own, so the fault streams stay aligned with the
//! simulation's) and the receiver's decoder rejects them by their checksum.

use crate::engine::Event;
use crate::links::{FaultCounters, InFlight, due, transition_event};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use scentswarm_common::faults::{DropReason, Fate, FaultInjector, FaultSpec, Link};
use scentswarm_common::scenario::VehicleId;
use serde::{Deserialize, Serialize};

/// A fault in `world/state` and in the reply to a get on `ctl/faults`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FaultJson {
    /// Index in the current list.
    pub index: usize,
    /// Whether it is in force now.
    pub active: bool,
    /// The fault (start and duration in simulated seconds from the run's start).
    #[serde(flatten)]
    pub spec: FaultSpec,
}

/// The faults of a running world and the messages they hold back
/// (serialisable, for checkpoints).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct NodeFaults {
    specs: Vec<FaultSpec>,
    injector: FaultInjector,
    seed: u64,
    senses: Vec<InFlight<Vec<u8>>>,
    cmds: Vec<InFlight<Vec<u8>>>,
    agent_last: Vec<Option<u64>>,
    counters: FaultCounters,
    #[serde(skip)]
    events: Vec<Event>,
    ids: Vec<u32>,
}

/// What to publish for one vehicle's Sense.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Outgoing {
    /// Payloads to publish now, in order (delayed ones included).
    pub publish: Vec<Vec<u8>>,
    /// Senses not older than the last its agent took that reach it now: its
    /// answers owed (a repeat of the last tick is answered with the same Cmd).
    pub answers: u32,
    /// This sample's own Sense reaches it now.
    pub on_time: bool,
}

/// What to do with a command that arrived.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Arrival {
    /// Payloads to offer to the inbox now (none, one, two copies, or corrupted bytes).
    pub offer: Vec<Vec<u8>>,
    /// The world has this tick's answer of the vehicle (even if a fault ate it),
    /// so lockstep need not wait for it.
    pub answered: bool,
}

/// Flips `bits` bits of `b` at positions drawn from (seed, vehicle, link, tick).
fn flip(b: &mut [u8], bits: u32, seed: u64, id: u32, link: Link, tick: u64) {
    if b.is_empty() {
        return;
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ tick.rotate_left(17) ^ 0x0C02_20F7);
    rng.set_stream(u64::from(id) << 1 | u64::from(link == Link::Cmd));
    let mut done: Vec<usize> = Vec::new();
    while done.len() < bits as usize && done.len() < b.len() * 8 {
        let at = rng.random_range(0..b.len() * 8);
        if !done.contains(&at) {
            done.push(at);
            b[at / 8] ^= 1 << (at % 8);
        }
    }
}

impl NodeFaults {
    /// Faults on vehicles `ids` (scenario order); `period_s` turns seconds into samples.
    pub fn new(specs: Vec<FaultSpec>, ids: &[u32], period_s: f64, seed: u64) -> Self {
        let n = ids.len();
        Self {
            injector: FaultInjector::new(&specs, ids, period_s, seed),
            specs,
            seed,
            senses: vec![Vec::new(); n],
            cmds: vec![Vec::new(); n],
            agent_last: vec![None; n],
            counters: FaultCounters::default(),
            events: Vec::new(),
            ids: ids.to_vec(),
        }
    }

    /// Replaces the faults (a put on `ctl/faults`); messages in flight stay in flight.
    pub fn replace(&mut self, specs: Vec<FaultSpec>, period_s: f64, epoch: u64) {
        self.injector = FaultInjector::new(&specs, &self.ids, period_s, self.seed ^ epoch);
        self.specs = specs;
    }

    /// The faults, with whether each is in force at `tick`.
    pub fn list(&self, tick: u64) -> Vec<FaultJson> {
        let active = self.injector.active(tick);
        self.specs
            .iter()
            .enumerate()
            .map(|(index, spec)| FaultJson {
                index,
                active: active.contains(&index),
                spec: spec.clone(),
            })
            .collect()
    }

    /// What the faults did so far.
    pub fn counters(&self) -> FaultCounters {
        self.counters
    }

    /// Events since the last call (drops, starts and ends).
    pub fn take_events(&mut self) -> Vec<Event> {
        std::mem::take(&mut self.events)
    }

    fn note(&mut self, link: Link, fate: Fate, t: f64, i: usize) {
        let id = VehicleId(self.ids[i]);
        self.events.extend(self.counters.record(link, fate, t, id));
    }

    /// Starts sample `tick` (at time `t`): faults that start or end now.
    pub fn begin_tick(&mut self, tick: u64, t: f64) {
        for tr in self.injector.transitions(tick) {
            self.events.push(transition_event(tr, t));
        }
    }

    /// Vehicle `i`'s Sense for `tick`, encoded: what to publish now.
    pub fn sense(&mut self, i: usize, tick: u64, t: f64, encoded: Vec<u8>) -> Outgoing {
        let fate = self.injector.fate(Link::Sense, i, tick);
        self.note(Link::Sense, fate, t, i);
        let mut out = Vec::new();
        match fate {
            Fate::Drop {
                reason: DropReason::Corrupt,
                fault,
            } => {
                let mut b = encoded;
                let bits = self.injector.spec(fault).bits.unwrap_or(1);
                flip(&mut b, bits, self.seed, self.ids[i], Link::Sense, tick);
                out.push(b);
            }
            Fate::Drop { .. } => {}
            Fate::Deliver { delay, copies } => {
                for _ in 0..copies {
                    self.senses[i].push((tick + u64::from(delay), tick, encoded.clone()));
                }
            }
        }
        let (mut answers, mut on_time) = (0, false);
        for (sense_tick, b) in due(&mut self.senses[i], tick) {
            on_time |= sense_tick == tick;
            match self.agent_last[i] {
                Some(last) if sense_tick < last => self.counters.stale_senses += 1,
                Some(last) if sense_tick == last => {
                    // Answered again with the agent's last Cmd.
                    self.counters.stale_senses += 1;
                    answers += 1;
                }
                _ => {
                    self.agent_last[i] = Some(sense_tick);
                    answers += 1;
                }
            }
            out.push(b);
        }
        Outgoing {
            publish: out,
            answers,
            on_time,
        }
    }

    /// A command for vehicle `i` arrived during sample `tick`.
    pub fn cmd(&mut self, i: usize, tick: u64, t: f64, payload: &[u8]) -> Arrival {
        let fate = self.injector.fate(Link::Cmd, i, tick);
        self.note(Link::Cmd, fate, t, i);
        let offer = match fate {
            Fate::Drop {
                reason: DropReason::Corrupt,
                fault,
            } => {
                let mut b = payload.to_vec();
                let bits = self.injector.spec(fault).bits.unwrap_or(1);
                flip(&mut b, bits, self.seed, self.ids[i], Link::Cmd, tick);
                vec![b]
            }
            Fate::Drop { .. } => Vec::new(),
            Fate::Deliver { delay: 0, copies } => vec![payload.to_vec(); copies as usize],
            Fate::Deliver { delay, copies } => {
                for _ in 0..copies {
                    self.cmds[i].push((tick + u64::from(delay), tick, payload.to_vec()));
                }
                Vec::new()
            }
        };
        Arrival {
            offer,
            answered: true,
        }
    }

    /// Delayed commands of vehicle `i` due at `tick`, oldest first.
    pub fn due_cmds(&mut self, i: usize, tick: u64) -> Vec<Vec<u8>> {
        due(&mut self.cmds[i], tick)
            .into_iter()
            .map(|(_, b)| b)
            .collect()
    }
}
