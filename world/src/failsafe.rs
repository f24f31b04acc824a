//! The zero-order hold's failsafe (spec §5): a vehicle keeps its last command
//! until a new one arrives; after `cmd_timeout` samples without one the world
//! stops it and flags it stale; the next command resumes it. One state machine
//! for the simulation and the world process alike.

use scentswarm_common::WheelSpeeds;
use serde::{Deserialize, Serialize};

/// What reached the world for one vehicle in one sample.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Arrival {
    /// The newest command that arrived for this sample (checked and accepted), if any.
    pub command: Option<WheelSpeeds>,
    /// This sample's Sense did not reach the vehicle (lost, late, or no agent).
    pub sense_lost: bool,
}

/// Each vehicle's count of samples without a command, and whether it is stopped.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Failsafe {
    timeout: u32,
    missing: Vec<u32>,
    stale: Vec<bool>,
}

impl Failsafe {
    /// For `n` vehicles, stopping each after `timeout` samples without a command.
    pub fn new(n: usize, timeout: u32) -> Self {
        Self {
            timeout,
            missing: vec![0; n],
            stale: vec![false; n],
        }
    }

    /// Whether vehicle `i` is stopped for want of commands.
    pub fn is_stale(&self, i: usize) -> bool {
        self.stale[i]
    }

    /// A command for vehicle `i` arrived: true if that resumes a stopped vehicle.
    #[inline]
    pub fn heard(&mut self, i: usize) -> bool {
        // Written only when they change: with 10⁵ vehicles answering every
        // sample, needless stores dirty cache lines for nothing.
        if self.missing[i] != 0 {
            self.missing[i] = 0;
        }
        if self.stale[i] {
            self.stale[i] = false;
            return true;
        }
        false
    }

    /// No command for vehicle `i` this sample: true if it must stop now.
    #[inline]
    pub fn missed(&mut self, i: usize) -> bool {
        self.missing[i] = self.missing[i].saturating_add(1);
        if self.missing[i] >= self.timeout && !self.stale[i] {
            self.stale[i] = true;
            return true;
        }
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn holds_then_stops_then_resumes() {
        let mut f = Failsafe::new(1, 3);
        assert!(!f.missed(0) && !f.missed(0));
        assert!(f.missed(0), "the third sample without a command stops it");
        assert!(!f.missed(0), "stopped once");
        assert!(f.is_stale(0));
        assert!(f.heard(0), "a command resumes it");
        assert!(!f.heard(0) && !f.is_stale(0));
    }
}
