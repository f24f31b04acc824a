//! The world's command intake: every Cmd that reaches the world, from an agent
//! process or an in-process agent behind faulty links, decoded strictly,
//! checked against the key, the vehicle and the clock, counted, and kept until
//! the world applies it (only if newer than the last applied: [`TickGate`]).
//!
//! The world process runs it in Zenoh's receive callback, so it only decodes,
//! checks and stores.

use crate::faulty::FaultyLinks;
use scentswarm_model::WheelSpeeds;
use scentswarm_protocol::keys::{self, RunName};
use scentswarm_protocol::wire::{self, Cmd};
use scentswarm_protocol::{Freshness, LinkCounters, TickGate};
use serde::{Deserialize, Serialize};
use std::cell::Cell;
use std::collections::HashMap;

/// What an intake keeps across a restart of the world (its checkpoint).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IntakeRecord {
    /// Per-vehicle counters, in scenario order.
    pub counters: Vec<LinkCounters>,
    /// The last tick applied per vehicle.
    gates: Vec<TickGate>,
    /// Messages on a cmd key of no vehicle of this run.
    pub unknown: u64,
    /// Whether faults are in play (see [`CommandIntake::under_faults`]).
    under_faults: bool,
}

/// What became of one offered message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// Accepted for the current tick.
    Fresh,
    /// Accepted, for an earlier tick (realtime only).
    Accepted,
    /// Counted and dropped; the reason.
    Dropped(&'static str),
}

/// The world's command intake.
#[derive(Debug)]
pub struct CommandIntake {
    run: RunName,
    ids: Vec<u32>,
    index_of: HashMap<u32, usize>,
    v_max: f64,
    accept_late: bool,
    tick: u64,
    /// Each vehicle's newest accepted command, and whether it was for an
    /// earlier sample than the one it arrived in.
    pending: Vec<Option<(WheelSpeeds, bool)>>,
    fresh: Vec<bool>,
    /// Under faults: answers each vehicle's agent owes this tick, and answers in hand.
    expected: Vec<u32>,
    got: Vec<u32>,
    alive: Vec<bool>,
    /// Every live agent below this index has answered the current tick:
    /// where [`CommandIntake::all_alive_answered`] goes on looking, so that
    /// a tick's commands cost a pass over the vehicles in all, not one each.
    answered_below: Cell<usize>,
    /// Counters and last ticks.
    pub record: IntakeRecord,
}

impl CommandIntake {
    /// An intake for these vehicle ids; `accept_late` keeps commands for past ticks (realtime).
    pub fn new(run: RunName, ids: &[u32], v_max: f64, accept_late: bool) -> Self {
        let n = ids.len();
        Self {
            run,
            ids: ids.to_vec(),
            index_of: ids.iter().enumerate().map(|(i, id)| (*id, i)).collect(),
            v_max,
            accept_late,
            tick: 0,
            pending: vec![None; n],
            fresh: vec![false; n],
            expected: vec![1; n],
            got: vec![0; n],
            alive: vec![false; n],
            answered_below: Cell::new(0),
            record: IntakeRecord {
                counters: vec![LinkCounters::default(); n],
                gates: vec![TickGate::default(); n],
                unknown: 0,
                under_faults: false,
            },
        }
    }

    /// Index of a vehicle id.
    pub fn index(&self, id: u32) -> Option<usize> {
        self.index_of.get(&id).copied()
    }

    /// Starts tick k: only commands for k count as fresh from now on.
    pub fn begin_tick(&mut self, k: u64) {
        self.tick = k;
        self.fresh.fill(false);
        self.expected.fill(1);
        self.got.fill(0);
        self.answered_below.set(0);
    }

    /// The current tick.
    pub fn tick(&self) -> u64 {
        self.tick
    }

    /// How many answers vehicle `i`'s agent owes this tick: one per Sense newer
    /// than any it took that reaches it now (faults drop and delay Senses).
    pub(crate) fn set_expected(&mut self, i: usize, answers: u32) {
        self.expected[i] = answers;
        self.look_again_from(i);
    }

    /// One answer of vehicle `i` arrived (a fault may hold or eat it).
    pub(crate) fn mark_answered(&mut self, i: usize) {
        self.got[i] += 1;
    }

    /// Under faults from now on: keeps commands for past ticks (faults delay them)
    /// and waits for the answers owed instead of one fresh command each.
    pub(crate) fn under_faults(&mut self) {
        self.accept_late = true;
        self.record.under_faults = true;
        self.answered_below.set(0);
    }

    /// Marks every vehicle's agent alive (in-process agents always are).
    pub(crate) fn all_alive(&mut self) {
        self.alive.fill(true);
        self.answered_below.set(0);
    }

    /// Marks a vehicle's agent alive or gone.
    pub(crate) fn set_alive(&mut self, i: usize, alive: bool) {
        self.alive[i] = alive;
        self.look_again_from(i);
    }

    /// Vehicle `i` may owe an answer again (it came alive, or owes more).
    fn look_again_from(&self, i: usize) {
        self.answered_below.set(self.answered_below.get().min(i));
    }

    /// Whether a vehicle's agent is alive.
    pub(crate) fn is_alive(&self, i: usize) -> bool {
        self.alive[i]
    }

    /// Number of live agents.
    pub(crate) fn alive_count(&self) -> usize {
        self.alive.iter().filter(|a| **a).count()
    }

    /// Whether every live agent has answered the current tick.
    pub(crate) fn all_alive_answered(&self) -> bool {
        // Within a tick an answer once in stays in, so the vehicles below
        // `answered_below` need no second look.
        let done = |i: usize| {
            !self.alive[i]
                || if self.record.under_faults {
                    self.got[i] >= self.expected[i]
                } else {
                    self.fresh[i]
                }
        };
        let mut i = self.answered_below.get();
        while i < self.alive.len() && done(i) {
            i += 1;
        }
        self.answered_below.set(i);
        i == self.alive.len()
    }

    /// Takes each vehicle's command accepted since the last call, with whether
    /// it came late (was computed for an earlier sample).
    pub fn take(&mut self) -> Vec<Option<(WheelSpeeds, bool)>> {
        std::mem::replace(&mut self.pending, vec![None; self.fresh.len()])
    }

    /// Restores what a checkpoint kept (ignored if it is for another swarm size).
    pub(crate) fn restore(&mut self, r: IntakeRecord) {
        if r.counters.len() == self.ids.len() && r.gates.len() == self.ids.len() {
            let faults = r.under_faults;
            self.record = r;
            if faults {
                self.under_faults();
            }
        }
    }

    /// Offers one message that arrived on `key`.
    pub fn offer(&mut self, key: &str, payload: &[u8]) -> Verdict {
        let Some(id) = keys::id_of(key, &self.run, "cmd") else {
            self.record.unknown += 1;
            return Verdict::Dropped("not a cmd key of this run");
        };
        let Some(i) = self.index(id.0) else {
            self.record.unknown += 1;
            return Verdict::Dropped("no such vehicle");
        };
        self.offer_for(i, payload)
    }

    /// Offers the commands the faults delayed that are due at the current
    /// tick, oldest first.
    pub(crate) fn offer_due(&mut self, links: &mut FaultyLinks) {
        for i in 0..self.ids.len() {
            for p in links.due_cmds(i, self.tick) {
                self.offer_for(i, &p);
            }
        }
    }

    /// Offers a Cmd of vehicle `i` that arrived during the current tick (at
    /// time `t`) through the faults: none, one, two copies or corrupted bytes
    /// now; a delayed one later, from [`CommandIntake::offer_due`].
    pub(crate) fn offer_through(
        &mut self,
        links: &mut FaultyLinks,
        i: usize,
        t: f64,
        payload: &[u8],
    ) {
        for p in links.cmd(i, self.tick, t, payload) {
            self.offer_for(i, &p);
        }
    }

    /// Offers one message that arrived on vehicle `i`'s cmd key.
    pub(crate) fn offer_for(&mut self, i: usize, payload: &[u8]) -> Verdict {
        let id = self.ids[i];
        let c = &mut self.record.counters[i];
        c.cmd_received += 1;
        let cmd = match wire::decode::<Cmd>(payload) {
            Ok(cmd) => cmd,
            Err(_) => {
                c.cmd_rejected += 1;
                return Verdict::Dropped("malformed");
            }
        };
        if cmd.id != id {
            c.cmd_rejected += 1;
            return Verdict::Dropped("payload is for another vehicle");
        }
        if cmd.tick > self.tick {
            c.cmd_rejected += 1;
            return Verdict::Dropped("tick from the future");
        }
        if self.record.gates[i].judge(cmd.tick) != Freshness::Newer {
            c.cmd_duplicate += 1;
            return Verdict::Dropped("tick already answered");
        }
        let fresh = cmd.tick == self.tick;
        if !fresh && !self.accept_late {
            c.cmd_late += 1;
            return Verdict::Dropped("late");
        }
        let mut u = WheelSpeeds::new(cmd.u1, cmd.u2);
        if let Some(limited) = u.clamped(self.v_max) {
            c.cmd_clamped += 1;
            u = limited;
        }
        c.cmd_accepted += 1;
        self.record.gates[i].offer(cmd.tick);
        self.pending[i] = Some((u, !fresh));
        if fresh {
            self.fresh[i] = true;
            Verdict::Fresh
        } else {
            Verdict::Accepted
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use scentswarm_protocol::wire::{Sense, WIRE_VERSION, encode};

    fn inbox(late: bool) -> CommandIntake {
        CommandIntake::new("r".parse().expect("valid"), &[4, 9], 0.45, late)
    }

    fn cmd(id: u32, tick: u64, u1: f64) -> Vec<u8> {
        encode(&Cmd {
            version: WIRE_VERSION,
            id,
            tick,
            u1,
            u2: 0.1,
        })
    }

    #[test]
    fn every_live_agent_answered_is_judged_afresh_when_one_comes_alive_or_a_tick_begins() {
        let mut b = inbox(false);
        b.set_alive(0, true);
        b.begin_tick(1);
        assert!(!b.all_alive_answered());
        assert_eq!(b.offer("swarm/r/cmd/4", &cmd(4, 1, 0.2)), Verdict::Fresh);
        assert!(b.all_alive_answered(), "vehicle 9's agent is not alive");
        b.set_alive(1, true);
        assert!(!b.all_alive_answered(), "vehicle 9's agent came alive");
        assert_eq!(b.offer("swarm/r/cmd/9", &cmd(9, 1, 0.2)), Verdict::Fresh);
        assert!(b.all_alive_answered());
        b.set_alive(0, false);
        b.set_alive(0, true);
        assert!(b.all_alive_answered(), "vehicle 4 answered this tick");
        b.begin_tick(2);
        assert!(!b.all_alive_answered());
        b.under_faults();
        b.set_expected(0, 2);
        assert_eq!(b.offer("swarm/r/cmd/4", &cmd(4, 2, 0.2)), Verdict::Fresh);
        b.mark_answered(0);
        b.mark_answered(1);
        assert!(!b.all_alive_answered(), "vehicle 4 owes two answers");
        b.mark_answered(0);
        assert!(b.all_alive_answered());
    }

    #[test]
    fn accepts_counts_and_rejects() {
        let mut b = inbox(false);
        b.begin_tick(3);
        assert_eq!(b.offer("swarm/r/cmd/4", &cmd(4, 3, 0.2)), Verdict::Fresh);
        assert_eq!(
            b.offer("swarm/r/cmd/4", &cmd(4, 3, 0.2)),
            Verdict::Dropped("tick already answered")
        );
        assert_eq!(
            b.offer("swarm/r/cmd/9", &cmd(4, 3, 0.2)),
            Verdict::Dropped("payload is for another vehicle")
        );
        assert_eq!(
            b.offer("swarm/r/cmd/9", &cmd(9, 4, 0.2)),
            Verdict::Dropped("tick from the future")
        );
        assert_eq!(
            b.offer("swarm/r/cmd/9", &cmd(9, 2, 0.2)),
            Verdict::Dropped("late")
        );
        assert_eq!(
            b.offer("swarm/r/cmd/5", &cmd(5, 3, 0.2)),
            Verdict::Dropped("no such vehicle")
        );
        let sense = encode(&Sense {
            version: WIRE_VERSION,
            id: 9,
            tick: 3,
            t: 3.0,
            goal_bearing: 0.0,
            contact: None,
        });
        assert_eq!(
            b.offer("swarm/r/cmd/9", &sense),
            Verdict::Dropped("malformed")
        );
        assert_eq!(b.offer("swarm/r/cmd/9", &cmd(9, 3, 7.0)), Verdict::Fresh);
        let taken = b.take();
        assert_eq!(taken[0], Some((WheelSpeeds::new(0.2, 0.1), false)));
        assert_eq!(
            taken[1],
            Some((WheelSpeeds::new(0.45, 0.1), false)),
            "clamped to v_max"
        );
        assert_eq!(b.record.counters[1].cmd_clamped, 1);
        assert_eq!(b.record.counters[1].cmd_rejected, 3);
        assert_eq!(b.record.counters[0].cmd_duplicate, 1);
        assert_eq!(b.record.unknown, 1);
        assert_eq!(b.take(), vec![None, None], "taken once");
    }

    #[test]
    fn realtime_keeps_late_commands_and_lockstep_waits_for_the_living() {
        let mut b = inbox(true);
        b.set_alive(0, true);
        b.begin_tick(5);
        assert!(!b.all_alive_answered());
        assert_eq!(b.offer("swarm/r/cmd/4", &cmd(4, 4, 0.1)), Verdict::Accepted);
        assert!(!b.all_alive_answered(), "a late answer is not this tick's");
        assert_eq!(b.offer("swarm/r/cmd/4", &cmd(4, 5, 0.1)), Verdict::Fresh);
        assert!(
            b.all_alive_answered(),
            "vehicle 9 has no agent, so it is not waited for"
        );
        assert_eq!(b.take()[0], Some((WheelSpeeds::new(0.1, 0.1), false)));
        b.begin_tick(7);
        assert_eq!(b.offer("swarm/r/cmd/4", &cmd(4, 6, 0.2)), Verdict::Accepted);
        assert_eq!(
            b.take()[0],
            Some((WheelSpeeds::new(0.2, 0.1), true)),
            "a command for an earlier sample is marked late"
        );
    }
}
