//! The faulty links between the world and its vehicles' agents (model.md §6):
//! every Sense the world sends and every Cmd it receives passes through the
//! [`FaultInjector`], which decides its fate (lost, delayed, duplicated,
//! corrupted or cut off), with the same draws in the same order per vehicle
//! whether the agents are processes or run in process. So a faulty lockstep
//! run over processes gives the simulation's trajectory, by construction.
//!
//! Corruption is real: the bytes are flipped (positions drawn from a generator
//! of their own, so the fault streams stay aligned) and the receiver's strict
//! decoder rejects them by their checksum.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use scentswarm_model::faults::{
    DropReason, Fate, FaultFields, FaultInjector, FaultSpec, Link, Transition,
};
use scentswarm_model::scenario::VehicleId;
use scentswarm_protocol::{FaultCounters, FaultEntry, Freshness, TickGate};
use scentswarm_records::Event;
use serde::{Deserialize, Serialize};

/// A message in flight: (sample it arrives at, sample it belongs to, payload).
type InFlight = Vec<(u64, u64, Vec<u8>)>;

/// Takes the messages due by `now`, in the order of the samples they belong to.
fn due(queue: &mut InFlight, now: u64) -> Vec<(u64, Vec<u8>)> {
    let mut out: Vec<(u64, Vec<u8>)> = Vec::new();
    queue.retain_mut(|(at, tick, m)| {
        if *at <= now {
            out.push((*tick, std::mem::take(m)));
            false
        } else {
            true
        }
    });
    out.sort_by_key(|(tick, _)| *tick);
    out
}

/// The event of a fault starting or ending at time `t`.
fn transition_event(tr: Transition, t: f64) -> Event {
    let (fault, kind) = (tr.fault, tr.kind);
    if tr.starts {
        Event::FaultStarted { t, fault, kind }
    } else {
        Event::FaultEnded { t, fault, kind }
    }
}

/// The faults of a run and the messages they hold back (serialisable, for
/// the world's checkpoints).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct FaultyLinks {
    specs: Vec<FaultSpec>,
    injector: FaultInjector,
    seed: u64,
    senses: Vec<InFlight>,
    cmds: Vec<InFlight>,
    /// What each agent took last, as the world foresees it (it answers what is newer).
    agents: Vec<TickGate>,
    counters: FaultCounters,
    #[serde(skip)]
    events: Vec<Event>,
    ids: Vec<u32>,
}

/// What to publish for one vehicle's Sense.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Outgoing {
    /// Payloads to publish now, in order (delayed ones included).
    pub publish: Vec<Vec<u8>>,
    /// Senses not older than the last its agent took that reach it now: its
    /// answers owed (a repeat of the last tick is answered with the same Cmd).
    pub answers: u32,
    /// This sample's own Sense reaches it now.
    pub on_time: bool,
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

impl FaultyLinks {
    /// Faults on vehicles `ids` (scenario order); `period_s` turns seconds into samples.
    pub fn new(specs: Vec<FaultSpec>, ids: &[u32], period_s: f64, seed: u64) -> Self {
        let n = ids.len();
        Self {
            injector: FaultInjector::new(&specs, ids, period_s, seed),
            specs,
            seed,
            senses: vec![Vec::new(); n],
            cmds: vec![Vec::new(); n],
            agents: vec![TickGate::default(); n],
            counters: FaultCounters::default(),
            events: Vec::new(),
            ids: ids.to_vec(),
        }
    }

    /// Replaces the faults (a put on `ctl/faults`) before sample `tick` (at
    /// time `t`); messages in flight stay in flight. A fault in force that the
    /// new list drops or changes ends now, and one of the new list already in
    /// force starts now, so every start in events.jsonl has its end.
    pub fn replace(&mut self, specs: Vec<FaultSpec>, period_s: f64, epoch: u64, tick: u64, t: f64) {
        let injector = FaultInjector::new(&specs, &self.ids, period_s, self.seed ^ epoch);
        let (before, after) = (
            self.injector.running_before(tick),
            injector.running_before(tick),
        );
        let same = |k: usize| self.specs.get(k) == specs.get(k);
        for &fault in before.iter().filter(|&&k| !(after.contains(&k) && same(k))) {
            let kind = self.specs[fault].effect.kind();
            self.events.push(Event::FaultEnded { t, fault, kind });
        }
        for &fault in after.iter().filter(|&&k| !(before.contains(&k) && same(k))) {
            let kind = specs[fault].effect.kind();
            self.events.push(Event::FaultStarted { t, fault, kind });
        }
        self.injector = injector;
        self.specs = specs;
    }

    /// The faults, with whether each is in force at `tick`.
    pub fn list(&self, tick: u64) -> Vec<FaultEntry> {
        let active = self.injector.active(tick);
        self.specs
            .iter()
            .enumerate()
            .map(|(index, spec)| FaultEntry {
                index,
                active: active.contains(&index),
                fault: FaultFields::from(spec.clone()),
            })
            .collect()
    }

    /// Whether a partition cuts vehicle `i` off at `tick`.
    pub fn cuts_off(&self, i: usize, tick: u64) -> bool {
        self.injector.cuts_off(i, tick)
    }

    /// What the faults did so far.
    pub fn counters(&self) -> FaultCounters {
        self.counters
    }

    /// Events since the last call (drops, starts and ends).
    pub(crate) fn take_events(&mut self) -> Vec<Event> {
        std::mem::take(&mut self.events)
    }

    /// Counts one message's fate; a drop is also an event.
    fn note(&mut self, link: Link, fate: Fate, t: f64, i: usize) {
        self.counters.count(link, fate);
        if let Fate::Drop { reason, fault } = fate {
            self.events.push(Event::MessageDropped {
                t,
                id: VehicleId(self.ids[i]),
                link,
                reason,
                fault,
            });
        }
    }

    /// Starts sample `tick` (at time `t`): faults that start or end now.
    pub fn begin_tick(&mut self, tick: u64, t: f64) {
        for tr in self.injector.transitions(tick) {
            self.events.push(transition_event(tr, t));
        }
    }

    /// Vehicle `i`'s Sense for `tick`, encoded: what to publish now.
    pub(crate) fn sense(&mut self, i: usize, tick: u64, t: f64, encoded: Vec<u8>) -> Outgoing {
        let fate = self.injector.fate(Link::Sense, i, tick);
        self.note(Link::Sense, fate, t, i);
        let mut out = Vec::new();
        match fate {
            Fate::Drop {
                reason: DropReason::Corrupt,
                fault,
            } => {
                let mut b = encoded;
                let bits = self.injector.corrupt_bits(fault);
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
            match self.agents[i].offer(sense_tick) {
                Freshness::Older => self.counters.stale_senses += 1,
                Freshness::Same => {
                    // Answered again with the agent's last Cmd.
                    self.counters.stale_senses += 1;
                    answers += 1;
                }
                Freshness::Newer => answers += 1,
            }
            out.push(b);
        }
        Outgoing {
            publish: out,
            answers,
            on_time,
        }
    }

    /// A command for vehicle `i` arrived during sample `tick`: what reaches the
    /// world now (none, one, two copies, or corrupted bytes; delayed ones later,
    /// from `FaultyLinks::due_cmds`).
    pub fn cmd(&mut self, i: usize, tick: u64, t: f64, payload: &[u8]) -> Vec<Vec<u8>> {
        let fate = self.injector.fate(Link::Cmd, i, tick);
        self.note(Link::Cmd, fate, t, i);
        match fate {
            Fate::Drop {
                reason: DropReason::Corrupt,
                fault,
            } => {
                let mut b = payload.to_vec();
                let bits = self.injector.corrupt_bits(fault);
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
        }
    }

    /// Delayed commands of vehicle `i` due at `tick`, oldest first.
    pub(crate) fn due_cmds(&mut self, i: usize, tick: u64) -> Vec<Vec<u8>> {
        due(&mut self.cmds[i], tick)
            .into_iter()
            .map(|(_, b)| b)
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use scentswarm_model::faults::FaultKind;
    use scentswarm_model::scenario::file;

    fn specs(faults: &str) -> Vec<FaultSpec> {
        let text = format!(
            "name = \"f\"\nseed = 1\nduration_s = 100\n[layout]\nkind = \"ring\"\ncount = 2\nradius_m = 5\n{faults}"
        );
        file::parse("f.toml", &text, "f")
            .expect("a scenario")
            .faults
    }

    /// (started?, fault, kind) of each start and end, in order.
    fn transitions(links: &mut FaultyLinks) -> Vec<(bool, usize, FaultKind)> {
        links
            .take_events()
            .into_iter()
            .filter_map(|e| match e {
                Event::FaultStarted { fault, kind, .. } => Some((true, fault, kind)),
                Event::FaultEnded { fault, kind, .. } => Some((false, fault, kind)),
                _ => None,
            })
            .collect()
    }

    #[test]
    fn a_replaced_list_ends_what_it_drops_and_starts_what_is_already_in_force() {
        let partition = "[[faults]]\nkind = \"partition\"\nids = [0]\n";
        let loss = "[[faults]]\nkind = \"loss\"\nprobability = 0.5\n";
        let mut links = FaultyLinks::new(specs(&format!("{partition}{loss}")), &[0, 1], 1.0, 7);
        for k in 0..5 {
            links.begin_tick(k, k as f64);
        }
        use FaultKind::{Loss, Partition};
        assert_eq!(
            transitions(&mut links),
            [(true, 0, Partition), (true, 1, Loss)]
        );
        // The same list again (what `fault add` puts, plus its new fault) changes nothing.
        links.replace(specs(&format!("{partition}{loss}")), 1.0, 1, 5, 5.0);
        assert_eq!(transitions(&mut links), []);
        // The loss alone: the partition ends, and the loss, now fault 0, starts.
        links.replace(specs(loss), 1.0, 2, 6, 6.0);
        assert_eq!(
            transitions(&mut links),
            [(false, 0, Partition), (false, 1, Loss), (true, 0, Loss)]
        );
        // Cleared: the loss ends.
        links.replace(Vec::new(), 1.0, 3, 7, 7.0);
        assert_eq!(transitions(&mut links), [(false, 0, Loss)]);
    }
}
