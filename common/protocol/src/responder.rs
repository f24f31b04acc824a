//! An agent's half of the protocol, without the network: what to do with the
//! bytes of each Sense that reaches it. Decoded strictly and checked (its own
//! id, a positive range); only a Sense newer than the last taken runs the
//! controller; a repeat of the last tick is answered with the same Cmd bytes
//! again; anything else is counted and dropped. The agent process and the
//! simulation's in-process agents both answer through this one type.

use crate::wire::{self, Cmd, Sense, WIRE_VERSION};
use crate::{AgentCounters, Freshness, TickGate};
use scentswarm_model::scenario::VehicleId;
use scentswarm_model::{Measurement, NeighbourContact, WheelSpeeds, angle};

/// What a Sense that arrived asks of the agent.
#[derive(Debug, Clone, PartialEq)]
pub enum Received<'a> {
    /// A new sample: run the controller on `measurement`, then [`Responder::answer`].
    Fresh {
        /// The Sense.
        sense: Sense,
        /// What it measured, angles wrapped to [0, 2π).
        measurement: Measurement,
    },
    /// The tick last answered, asked again: send these bytes (the same Cmd) again.
    Repeat(&'a [u8]),
    /// Malformed, for another vehicle, impossible, or older than the last: counted, dropped.
    Dropped,
}

/// One agent's protocol state: its id, the last tick it took, its last Cmd.
#[derive(Debug, Clone)]
pub struct Responder {
    id: VehicleId,
    gate: TickGate,
    last_cmd: Option<(Cmd, Vec<u8>)>,
    counters: AgentCounters,
}

/// Checks a decoded Sense for vehicle `id` and turns it into a measurement.
pub fn measurement_of(s: &Sense, id: VehicleId) -> Result<Measurement, &'static str> {
    if s.id != id.0 {
        return Err("for another vehicle");
    }
    let contact = match s.contact {
        Some((r, a)) if r > 0.0 => Some(NeighbourContact {
            range_m: r,
            bearing: angle::wrap_two_pi(a),
        }),
        Some(_) => return Err("range not positive"),
        None => None,
    };
    Ok(Measurement {
        goal_bearing: angle::wrap_two_pi(s.goal_bearing),
        contact,
    })
}

impl Responder {
    /// The agent of vehicle `id`, before any Sense.
    pub fn new(id: VehicleId) -> Self {
        Self {
            id,
            gate: TickGate::default(),
            last_cmd: None,
            counters: AgentCounters::default(),
        }
    }

    /// Its counters.
    pub fn counters(&self) -> AgentCounters {
        self.counters
    }

    /// The last Cmd it sent.
    pub fn last_cmd(&self) -> Option<&Cmd> {
        self.last_cmd.as_ref().map(|(c, _)| c)
    }

    /// The bytes of a Sense arrived.
    pub fn receive(&mut self, bytes: &[u8]) -> Received<'_> {
        self.counters.received += 1;
        let sense = match wire::decode::<Sense>(bytes) {
            Ok(s) => s,
            Err(_) => {
                self.counters.rejected += 1;
                return Received::Dropped;
            }
        };
        let measurement = match measurement_of(&sense, self.id) {
            Ok(m) => m,
            Err(_) => {
                self.counters.rejected += 1;
                return Received::Dropped;
            }
        };
        match self.gate.judge(sense.tick) {
            Freshness::Older => {
                self.counters.out_of_order += 1;
                Received::Dropped
            }
            Freshness::Same => {
                self.counters.replayed += 1;
                match &self.last_cmd {
                    // Only an answer to this very tick is repeated: a tick
                    // left unanswered stays unanswered.
                    Some((c, b)) if c.tick == sense.tick => Received::Repeat(b),
                    _ => Received::Dropped,
                }
            }
            Freshness::Newer => {
                self.gate.offer(sense.tick);
                Received::Fresh { sense, measurement }
            }
        }
    }

    /// The controller had no answer to the Sense just received fresh: counted,
    /// nothing sent.
    pub fn unanswered(&mut self) {
        self.counters.unanswered += 1;
    }

    /// The controller's answer `u` to `sense` (just received fresh): the Cmd's
    /// bytes to send, remembered for a repeat.
    pub fn answer(&mut self, sense: &Sense, u: WheelSpeeds) -> &[u8] {
        let cmd = Cmd {
            version: WIRE_VERSION,
            id: self.id.0,
            tick: sense.tick,
            u1: u.left,
            u2: u.right,
        };
        self.counters.answered += 1;
        let bytes = wire::encode(&cmd);
        &self.last_cmd.insert((cmd, bytes)).1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sense(id: u32, tick: u64) -> Vec<u8> {
        wire::encode(&Sense {
            version: WIRE_VERSION,
            id,
            tick,
            t: tick as f64,
            goal_bearing: 7.0,
            contact: Some((2.0, -1.0)),
        })
    }

    #[test]
    fn fresh_repeated_stale_and_foreign_senses() {
        let mut r = Responder::new(VehicleId(4));
        let Received::Fresh {
            sense: s,
            measurement,
        } = r.receive(&sense(4, 1))
        else {
            panic!("fresh");
        };
        assert!((0.0..std::f64::consts::TAU).contains(&measurement.goal_bearing));
        let sent = r.answer(&s, WheelSpeeds::new(0.1, 0.2)).to_vec();
        assert_eq!(r.receive(&sense(4, 1)), Received::Repeat(&sent));
        assert!(matches!(r.receive(&sense(4, 3)), Received::Fresh { .. }));
        assert_eq!(r.receive(&sense(4, 2)), Received::Dropped, "older");
        assert_eq!(r.receive(&sense(5, 9)), Received::Dropped, "foreign");
        let mut bad = sense(4, 9);
        bad[3] ^= 1;
        assert_eq!(r.receive(&bad), Received::Dropped, "corrupted");
        let c = r.counters();
        assert_eq!(
            (
                c.received,
                c.rejected,
                c.out_of_order,
                c.replayed,
                c.answered
            ),
            (6, 2, 1, 1, 1)
        );
    }

    #[test]
    fn impossible_ranges_are_refused() {
        let zero = Sense {
            version: WIRE_VERSION,
            id: 4,
            tick: 1,
            t: 1.0,
            goal_bearing: 0.0,
            contact: Some((0.0, 1.0)),
        };
        assert!(measurement_of(&zero, VehicleId(4)).is_err());
    }
}
