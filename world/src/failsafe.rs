//! The zero-order hold's failsafe (model.md §5): a vehicle keeps its last command
//! until a new one arrives; after `cmd_timeout` samples without one the world
//! stops it and flags it stale; the next command resumes it. One state machine
//! for the simulation and the world process alike.

use scentswarm_model::noise::NoiseDistribution;
use scentswarm_model::scenario::{FailsafePolicy, Scenario};
use scentswarm_model::{Measurement, WheelSpeeds};
use serde::{Deserialize, Serialize};

/// What reached the world for one vehicle in one sample.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Arrival {
    /// The newest command that arrived for this sample (checked and accepted), if any.
    pub command: Option<WheelSpeeds>,
    /// This sample's Sense did not reach the vehicle (lost, late, or no agent).
    pub sense_lost: bool,
    /// The command was computed for an earlier sample (it came late).
    pub late: bool,
}

/// What the clearance policy needs to know of the vehicles.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
struct Clearance {
    /// Subtracted from a measured range for the room between the bodies: the
    /// range noise's bound, twice a (P to C, both vehicles) and the contact
    /// distance, m.
    margin_m: f64,
    /// The range assumed when no neighbour is in range, m.
    sensing_range_m: f64,
    wheel_base_m: f64,
    period_s: f64,
}

impl Clearance {
    fn of(s: &Scenario) -> Self {
        let p = &s.params;
        let noise = match s.noise.distribution {
            NoiseDistribution::Uniform => s.noise.neighbour_range_m,
            // Not a bound: three standard deviations.
            NoiseDistribution::Gaussian => 3.0 * s.noise.neighbour_range_m,
        };
        Self {
            margin_m: noise + 2.0 * p.a_m + 2.0 * p.body_radius_m,
            sensing_range_m: p.sensing_range_m,
            wheel_base_m: p.wheel_base_m,
            period_s: s.sample_period_s,
        }
    }

    /// `u`, scaled down along its arc so that the centre travels at most
    /// half the room measurement `m` leaves.
    fn limit(&self, u: WheelSpeeds, m: &Measurement) -> WheelSpeeds {
        let range = m.contact.map_or(self.sensing_range_m, |c| c.range_m);
        let room = (0.5 * (range - self.margin_m)).max(0.0);
        let travel = u.unicycle(self.wheel_base_m).0.abs() * self.period_s;
        if travel <= room {
            u
        } else {
            let k = room / travel;
            WheelSpeeds::new(u.left * k, u.right * k)
        }
    }
}

/// What the failsafe does with a vehicle whose command did not come.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Miss {
    /// Keep holding what it holds.
    Hold,
    /// Stop it now and flag it stale (it just timed out).
    Stop,
    /// Hold this instead (the clearance policy's limit of its last command).
    Limit(WheelSpeeds),
}

/// Each vehicle's count of samples without a command, and whether it is stopped.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(crate) struct Failsafe {
    timeout: u32,
    missing: Vec<u32>,
    stale: Vec<bool>,
    /// The clearance policy, with each vehicle's last command (none: hold-then-stop).
    clearance: Option<(Clearance, Vec<WheelSpeeds>)>,
}

impl Failsafe {
    /// For `n` vehicles, stopping each after `timeout` samples without a
    /// command (model.md §5's hold-then-stop).
    pub(crate) fn new(n: usize, timeout: u32) -> Self {
        Self {
            timeout,
            missing: vec![0; n],
            stale: vec![false; n],
            clearance: None,
        }
    }

    /// The failsafe scenario `s` asks for, for its vehicles.
    pub(crate) fn for_scenario(s: &Scenario) -> Self {
        let n = s.vehicles.len();
        match s.failsafe {
            FailsafePolicy::HoldThenStop => Self::new(n, s.cmd_timeout_samples),
            FailsafePolicy::Clearance { max_hold_samples } => Self {
                clearance: Some((Clearance::of(s), vec![WheelSpeeds::STOP; n])),
                ..Self::new(n, max_hold_samples)
            },
        }
    }

    /// Whether vehicle `i` is stopped for want of commands.
    pub(crate) fn is_stale(&self, i: usize) -> bool {
        self.stale[i]
    }

    /// Every vehicle's failsafe, as one run of lanes (the tests'; the engine
    /// takes them in pieces, [`Failsafe::chunks`]).
    #[cfg(test)]
    pub(crate) fn lanes(&mut self) -> Lanes<'_> {
        Lanes {
            timeout: self.timeout,
            missing: &mut self.missing,
            stale: &mut self.stale,
            clearance: self.clearance.as_mut().map(|(c, last)| (*c, &mut last[..])),
        }
    }

    /// The vehicles' failsafes in runs of `size` lanes, in order, for threads:
    /// each vehicle's state is its own.
    pub(crate) fn chunks(&mut self, size: usize) -> Vec<Lanes<'_>> {
        let timeout = self.timeout;
        let mut lasts: Vec<Option<(Clearance, &mut [WheelSpeeds])>> = match &mut self.clearance {
            Some((c, last)) => last.chunks_mut(size).map(|l| Some((*c, l))).collect(),
            None => Vec::new(),
        };
        self.missing
            .chunks_mut(size)
            .zip(self.stale.chunks_mut(size))
            .enumerate()
            .map(|(k, (missing, stale))| Lanes {
                timeout,
                missing,
                stale,
                clearance: lasts.get_mut(k).and_then(Option::take),
            })
            .collect()
    }
}

/// The failsafe of a run of consecutive vehicles (all of them, or a chunk
/// handed to a thread), indexed from 0 within the run.
#[derive(Debug)]
pub(crate) struct Lanes<'a> {
    timeout: u32,
    missing: &'a mut [u32],
    stale: &'a mut [bool],
    clearance: Option<(Clearance, &'a mut [WheelSpeeds])>,
}

impl Lanes<'_> {
    /// Command `u` for lane `i` arrived: true if that resumes a stopped vehicle.
    #[inline]
    pub(crate) fn heard(&mut self, i: usize, u: WheelSpeeds) -> bool {
        // Written only when they change: with 10⁵ vehicles answering every
        // sample, needless stores dirty cache lines for nothing.
        if self.missing[i] != 0 {
            self.missing[i] = 0;
        }
        if let Some((_, last)) = &mut self.clearance {
            last[i] = u;
        }
        if self.stale[i] {
            self.stale[i] = false;
            return true;
        }
        false
    }

    /// What lane `i` holds of command `u` that came late (computed from an
    /// older measurement than its sensors' `m`): `u` under hold-then-stop; the
    /// clearance policy limits it as it limits a held command.
    #[inline]
    pub(crate) fn late(&self, u: WheelSpeeds, m: &Measurement) -> WheelSpeeds {
        match &self.clearance {
            Some((c, _)) => c.limit(u, m),
            None => u,
        }
    }

    /// No command for lane `i` this sample, whose own sensors measured `m`.
    #[inline]
    pub(crate) fn missed(&mut self, i: usize, m: &Measurement) -> Miss {
        self.missing[i] = self.missing[i].saturating_add(1);
        if self.stale[i] {
            return Miss::Hold;
        }
        if self.missing[i] >= self.timeout {
            self.stale[i] = true;
            return Miss::Stop;
        }
        match &self.clearance {
            Some((c, last)) => Miss::Limit(c.limit(last[i], m)),
            None => Miss::Hold,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn holds_then_stops_then_resumes() {
        let mut f = Failsafe::new(1, 3);
        let m = Measurement {
            goal_bearing: 0.0,
            contact: None,
        };
        let u = WheelSpeeds::new(0.1, 0.1);
        assert_eq!(
            [f.lanes().missed(0, &m), f.lanes().missed(0, &m)],
            [Miss::Hold; 2]
        );
        assert_eq!(
            f.lanes().missed(0, &m),
            Miss::Stop,
            "the third sample without a command stops it"
        );
        assert_eq!(f.lanes().missed(0, &m), Miss::Hold, "stopped once");
        assert!(f.is_stale(0));
        assert!(f.lanes().heard(0, u), "a command resumes it");
        assert!(!f.lanes().heard(0, u) && !f.is_stale(0));
    }

    fn seen(range_m: Option<f64>) -> Measurement {
        Measurement {
            goal_bearing: 0.0,
            contact: range_m.map(|range_m| scentswarm_model::NeighbourContact {
                range_m,
                bearing: 0.0,
            }),
        }
    }

    #[test]
    fn clearance_holds_what_the_range_leaves_room_for_and_no_more() {
        let mut s = scentswarm_model::scenario::builtin::multi();
        s.failsafe = FailsafePolicy::Clearance {
            max_hold_samples: 4,
        };
        let mut f = Failsafe::for_scenario(&s);
        // The paper's vehicles: margin 0.4 (noise) + 2·0.58 (a) + 0.7 (contact) = 2.26 m.
        let u = WheelSpeeds::new(0.3, 0.4);
        f.lanes().heard(0, u);
        // Nobody within the 10 m sensing range: room (10 − 2.26)/2 m, more than 0.35 m a sample.
        assert_eq!(f.lanes().missed(0, &seen(None)), Miss::Limit(u));
        // 3.06 m away: room 0.4 m, the 0.35 m the command goes in a sample fits.
        assert_eq!(f.lanes().missed(0, &seen(Some(3.06))), Miss::Limit(u));
        // 2.56 m away: room 0.15 m, so the command is scaled to 0.15 m along its arc.
        let Miss::Limit(w) = f.lanes().missed(0, &seen(Some(2.56))) else {
            panic!("a limit")
        };
        assert!(
            (w.unicycle(s.params.wheel_base_m).0 - 0.15).abs() < 1e-12,
            "{w:?}"
        );
        assert!(
            (w.right / w.left - u.right / u.left).abs() < 1e-12,
            "the same arc"
        );
        // The fourth sample without a command stops it, whatever the room.
        assert_eq!(f.lanes().missed(0, &seen(None)), Miss::Stop);
        assert!(f.lanes().heard(0, u), "a command resumes it");
        // Closer than the margin: no room at all.
        assert_eq!(
            f.lanes().missed(0, &seen(Some(2.0))),
            Miss::Limit(WheelSpeeds::new(0.0, 0.0))
        );
    }
}
