//! The newer-only rule (model.md §5, PROTOCOL): an agent runs its controller only on
//! a Sense newer than the last it took and answers a repeat of that tick with
//! the same Cmd; the world applies a command only if it is newer than the last
//! it applied. One type, used by the agent process, the in-process agents and
//! the world's command intake.

use serde::{Deserialize, Serialize};

/// How a tick compares with the last one taken.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Freshness {
    /// Newer than any taken (or the first): take it.
    Newer,
    /// The same tick as the last taken.
    Same,
    /// Older than the last taken.
    Older,
}

/// The last tick taken on one link.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct TickGate {
    last: Option<u64>,
}

impl TickGate {
    /// How `tick` compares with the last taken.
    pub fn judge(&self, tick: u64) -> Freshness {
        match self.last {
            None => Freshness::Newer,
            Some(last) if tick > last => Freshness::Newer,
            Some(last) if tick == last => Freshness::Same,
            Some(_) => Freshness::Older,
        }
    }

    /// Judges `tick` and, if it is newer, takes it.
    pub fn offer(&mut self, tick: u64) -> Freshness {
        let f = self.judge(tick);
        if f == Freshness::Newer {
            self.last = Some(tick);
        }
        f
    }

    /// The last tick taken.
    pub fn last(&self) -> Option<u64> {
        self.last
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_newer_ticks_are_taken() {
        let mut g = TickGate::default();
        assert_eq!(g.offer(3), Freshness::Newer);
        assert_eq!(g.offer(3), Freshness::Same);
        assert_eq!(g.offer(2), Freshness::Older);
        assert_eq!(g.last(), Some(3));
        assert_eq!(g.offer(7), Freshness::Newer);
        assert_eq!(g.judge(7), Freshness::Same);
        assert_eq!(g.last(), Some(7));
    }
}
