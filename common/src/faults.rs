//! Network faults at the world's boundary (spec §6), named as netem, Toxiproxy
//! and Chaos Mesh name them: loss, burst loss (Gilbert–Elliott), delay (with
//! jitter), duplicate, corrupt and partition, each with a direction (`sense`,
//! `cmd`, `both`), a target (all vehicles, a list of ids, or a random fraction),
//! a start and a duration.
//!
//! [`FaultSpec`] is what a scenario's `[[faults]]` table (or a JSON put on
//! `ctl/faults`) says; [`FaultInjector`] decides each message's fate. Every
//! decision is drawn from a generator of its own per (vehicle, direction),
//! seeded from the scenario seed and separate from the measurement noise, and
//! every active fault draws the same number of values per message whatever
//! happens to it, so a faulty run is reproducible and one vehicle's faults do
//! not depend on the others'.
//!
//! Semantics, the same in process and over the network:
//! - a dropped, partitioned or corrupted message never reaches its receiver
//!   (a corrupted one is rejected by the receiver's strict decoder);
//! - a delayed message arrives `samples` (+ up to `jitter_samples`) samples late;
//!   an agent takes a Sense only if it is newer than the last it took, and the
//!   world takes a command (even a late one) only if it is newer than the last
//!   it applied;
//! - a duplicated message arrives twice; the second copy is rejected as already
//!   seen.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};

/// What a fault does.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FaultKind {
    /// Each message is lost with `probability`.
    Loss,
    /// Gilbert–Elliott: per message the link goes bad with `p`, good again with
    /// `r`; messages are lost with `loss_bad` (1) in the bad state and
    /// `loss_good` (0) in the good one.
    Burst,
    /// Each message arrives `samples` late, plus a uniform 0..=`jitter_samples`.
    Delay,
    /// Each message arrives twice with `probability`.
    Duplicate,
    /// Each message has `bits` (1) random bits flipped with `probability`.
    Corrupt,
    /// The target vehicles are cut off.
    Partition,
}

/// Parses a lower-case name the way a scenario file spells it.
fn parse_name<T: serde::de::DeserializeOwned>(
    s: &str,
    what: &str,
    names: &str,
) -> Result<T, String> {
    serde_json::from_value(serde_json::Value::String(s.to_string()))
        .map_err(|_| format!("no {what} '{s}' ({names})"))
}

impl std::str::FromStr for FaultKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        parse_name(
            s,
            "fault kind",
            "loss, burst, delay, duplicate, corrupt, partition",
        )
    }
}

impl std::str::FromStr for Direction {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        parse_name(s, "direction", "sense, cmd, both")
    }
}

/// Which messages a fault touches.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Direction {
    /// World → agent.
    Sense,
    /// Agent → world.
    Cmd,
    /// Both.
    #[default]
    Both,
}

impl Direction {
    fn covers(self, d: Link) -> bool {
        matches!(
            (self, d),
            (Direction::Both, _) | (Direction::Sense, Link::Sense) | (Direction::Cmd, Link::Cmd)
        )
    }
}

/// The direction of one message.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Link {
    /// A Sense, world → agent.
    Sense,
    /// A Cmd, agent → world.
    Cmd,
}

impl Link {
    fn index(self) -> usize {
        match self {
            Link::Sense => 0,
            Link::Cmd => 1,
        }
    }
}

/// One fault, as written in a scenario's `[[faults]]` or put on `ctl/faults`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultSpec {
    /// What it does.
    pub kind: FaultKind,
    /// Which messages (`both`).
    #[serde(default)]
    pub direction: Direction,
    /// Only these vehicles (default: all).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ids: Option<Vec<u32>>,
    /// Only this share of the vehicles, chosen at random from the seed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fraction: Option<f64>,
    /// When it starts, simulated seconds (0).
    #[serde(default)]
    pub start_s: f64,
    /// How long it lasts, seconds (to the end of the run when absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub duration_s: Option<f64>,
    /// Loss, duplicate, corrupt: probability per message.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub probability: Option<f64>,
    /// Burst: probability per message of going from good to bad.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub p: Option<f64>,
    /// Burst: probability per message of going from bad to good.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub r: Option<f64>,
    /// Burst: loss in the bad state (1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub loss_bad: Option<f64>,
    /// Burst: loss in the good state (0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub loss_good: Option<f64>,
    /// Delay: samples.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub samples: Option<u32>,
    /// Delay: extra samples, uniform in 0..=jitter (0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub jitter_samples: Option<u32>,
    /// Corrupt: bits flipped per corrupted message (1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bits: Option<u32>,
}

impl FaultSpec {
    /// A fault of this kind on both directions of every vehicle, for the whole run.
    pub fn new(kind: FaultKind) -> Self {
        Self {
            kind,
            direction: Direction::Both,
            ids: None,
            fraction: None,
            start_s: 0.0,
            duration_s: None,
            probability: None,
            p: None,
            r: None,
            loss_bad: None,
            loss_good: None,
            samples: None,
            jitter_samples: None,
            bits: None,
        }
    }

    /// Independent loss with probability `q`.
    pub fn loss(q: f64) -> Self {
        Self {
            probability: Some(q),
            ..Self::new(FaultKind::Loss)
        }
    }

    /// Gilbert–Elliott loss whose long-run share is `q`, bad bursts lasting
    /// `1 / r` messages on average (all lost) and no loss in the good state.
    pub fn burst_with_mean(q: f64, r: f64) -> Self {
        Self {
            p: Some(if q >= 1.0 { 1.0 } else { q * r / (1.0 - q) }.min(1.0)),
            r: Some(r),
            ..Self::new(FaultKind::Burst)
        }
    }

    /// Checks the fault against the run's vehicle ids; the error names the field.
    pub fn validate(&self, ids: &[u32]) -> Result<(), (&'static str, String)> {
        let prob = |name: &'static str, v: Option<f64>, required: bool| match v {
            None if required => Err((name, format!("a {} fault needs {name}", self.kind_name()))),
            Some(x) if !(0.0..=1.0).contains(&x) => {
                Err((name, format!("must be a probability in [0, 1], got {x}")))
            }
            _ => Ok(()),
        };
        let forbid = |name: &'static str, present: bool| {
            if present {
                Err((
                    name,
                    format!("does not apply to a {} fault", self.kind_name()),
                ))
            } else {
                Ok(())
            }
        };
        let k = self.kind;
        prob(
            "probability",
            self.probability,
            matches!(
                k,
                FaultKind::Loss | FaultKind::Duplicate | FaultKind::Corrupt
            ),
        )?;
        forbid(
            "probability",
            self.probability.is_some()
                && !matches!(
                    k,
                    FaultKind::Loss | FaultKind::Duplicate | FaultKind::Corrupt
                ),
        )?;
        let burst = k == FaultKind::Burst;
        prob("p", self.p, burst)?;
        prob("r", self.r, burst)?;
        prob("loss_bad", self.loss_bad, false)?;
        prob("loss_good", self.loss_good, false)?;
        for (name, v) in [
            ("p", self.p.is_some()),
            ("r", self.r.is_some()),
            ("loss_bad", self.loss_bad.is_some()),
            ("loss_good", self.loss_good.is_some()),
        ] {
            forbid(name, v && !burst)?;
        }
        if burst && self.r == Some(0.0) {
            return Err(("r", "must be greater than 0 (a bad state must end)".into()));
        }
        let delay = k == FaultKind::Delay;
        match self.samples {
            None if delay => return Err(("samples", "a delay fault needs samples".into())),
            Some(0) if delay => return Err(("samples", "must be at least 1".into())),
            Some(s) if s > 1000 => return Err(("samples", format!("at most 1000, got {s}"))),
            _ => {}
        }
        forbid("samples", self.samples.is_some() && !delay)?;
        forbid("jitter_samples", self.jitter_samples.is_some() && !delay)?;
        if self.jitter_samples.is_some_and(|j| j > 1000) {
            return Err(("jitter_samples", "at most 1000".into()));
        }
        forbid("bits", self.bits.is_some() && k != FaultKind::Corrupt)?;
        if self.bits.is_some_and(|b| b == 0 || b > 64) {
            return Err(("bits", "must be 1 to 64".into()));
        }
        if !(self.start_s.is_finite() && self.start_s >= 0.0) {
            return Err((
                "start_s",
                format!("must be 0 or more, got {}", self.start_s),
            ));
        }
        if let Some(d) = self.duration_s
            && !(d.is_finite() && d > 0.0)
        {
            return Err(("duration_s", format!("must be greater than 0, got {d}")));
        }
        match (&self.ids, self.fraction) {
            (Some(_), Some(_)) => {
                return Err(("fraction", "give ids or fraction, not both".into()));
            }
            (Some(v), None) => {
                if v.is_empty() {
                    return Err(("ids", "must list at least one vehicle".into()));
                }
                if let Some(bad) = v.iter().find(|id| !ids.contains(id)) {
                    return Err(("ids", format!("no vehicle has id {bad}")));
                }
            }
            (None, Some(f)) if !(f > 0.0 && f <= 1.0) => {
                return Err(("fraction", format!("must be in (0, 1], got {f}")));
            }
            _ => {}
        }
        Ok(())
    }

    fn kind_name(&self) -> &'static str {
        match self.kind {
            FaultKind::Loss => "loss",
            FaultKind::Burst => "burst",
            FaultKind::Delay => "delay",
            FaultKind::Duplicate => "duplicate",
            FaultKind::Corrupt => "corrupt",
            FaultKind::Partition => "partition",
        }
    }
}

/// Why a message did not arrive.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum DropReason {
    /// Random loss.
    Loss,
    /// Loss in a Gilbert–Elliott burst.
    Burst,
    /// Bits flipped; the receiver's decoder rejects it.
    Corrupt,
    /// The vehicle is cut off.
    Partition,
}

/// What becomes of one message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fate {
    /// It arrives `delay` samples late (0: on time), `copies` times (1 or 2).
    Deliver {
        /// Samples late.
        delay: u32,
        /// How many copies arrive.
        copies: u32,
    },
    /// It never arrives; the first fault (in order) that dropped it.
    Drop {
        /// Why.
        reason: DropReason,
        /// Index of the fault.
        fault: usize,
    },
}

/// A fault starting or ending at a sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Transition {
    /// Index of the fault.
    pub fault: usize,
    /// Its kind.
    pub kind: FaultKind,
    /// True when it starts, false when it ends.
    pub starts: bool,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
struct Active {
    spec: FaultSpec,
    start_tick: u64,
    end_tick: Option<u64>,
    targets: Vec<bool>,
}

/// Decides every message's fate for a run's faults (serialisable, for checkpoints).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct FaultInjector {
    faults: Vec<Active>,
    /// One generator per (vehicle, link).
    rng: Vec<Xoshiro256PlusPlus>,
    /// Gilbert–Elliott state per (fault, vehicle, link): true = bad.
    bad: Vec<bool>,
    vehicles: usize,
}

/// Distinguishes the fault streams from the noise streams of the same seed.
const FAULT_SALT: u64 = 0xFA17_5EED_0000_0006;

impl FaultInjector {
    /// The injector for `faults` on vehicles `ids` (scenario order), sample
    /// period `period_s`, seeded from `seed`. The faults must be valid.
    pub fn new(faults: &[FaultSpec], ids: &[u32], period_s: f64, seed: u64) -> Self {
        let tick_of = |s: f64| (s / period_s - 1e-9).ceil().max(0.0) as u64;
        let faults: Vec<Active> = faults
            .iter()
            .enumerate()
            .map(|(k, f)| {
                let start_tick = tick_of(f.start_s);
                let end_tick = f
                    .duration_s
                    .map(|d| tick_of(f.start_s + d).max(start_tick + 1));
                let targets = match (&f.ids, f.fraction) {
                    (Some(list), _) => ids.iter().map(|id| list.contains(id)).collect(),
                    (None, Some(frac)) => {
                        let mut pick = ChaCha8Rng::seed_from_u64(seed ^ FAULT_SALT);
                        pick.set_stream(1 << 32 | k as u64);
                        ids.iter().map(|_| pick.random::<f64>() < frac).collect()
                    }
                    (None, None) => vec![true; ids.len()],
                };
                Active {
                    spec: f.clone(),
                    start_tick,
                    end_tick,
                    targets,
                }
            })
            .collect();
        let rng = ids
            .iter()
            .flat_map(|&id| {
                [0u64, 1].map(|link| {
                    let mut c = ChaCha8Rng::seed_from_u64(seed ^ FAULT_SALT);
                    c.set_stream(u64::from(id) << 1 | link);
                    Xoshiro256PlusPlus::from_rng(&mut c)
                })
            })
            .collect();
        let bad = vec![false; faults.len() * ids.len() * 2];
        Self {
            faults,
            rng,
            bad,
            vehicles: ids.len(),
        }
    }

    /// Faults that start or end at sample `tick`.
    pub fn transitions(&self, tick: u64) -> Vec<Transition> {
        let mut v = Vec::new();
        for (fault, f) in self.faults.iter().enumerate() {
            if f.start_tick == tick {
                v.push(Transition {
                    fault,
                    kind: f.spec.kind,
                    starts: true,
                });
            }
            if f.end_tick == Some(tick) {
                v.push(Transition {
                    fault,
                    kind: f.spec.kind,
                    starts: false,
                });
            }
        }
        v
    }

    /// Indices of the faults in force at sample `tick`.
    pub fn active(&self, tick: u64) -> Vec<usize> {
        (0..self.faults.len())
            .filter(|&k| self.in_force(k, tick))
            .collect()
    }

    fn in_force(&self, k: usize, tick: u64) -> bool {
        let f = &self.faults[k];
        tick >= f.start_tick && f.end_tick.is_none_or(|e| tick < e)
    }

    /// The fate of vehicle `i`'s message on `link` at sample `tick`.
    pub fn fate(&mut self, link: Link, i: usize, tick: u64) -> Fate {
        let mut fate = Fate::Deliver {
            delay: 0,
            copies: 1,
        };
        for k in 0..self.faults.len() {
            let f = &self.faults[k];
            if !(f.spec.direction.covers(link) && f.targets[i] && self.in_force(k, tick)) {
                continue;
            }
            let rng = &mut self.rng[2 * i + link.index()];
            // Two draws per fault and message, whatever happens.
            let (u, w): (f64, f64) = (rng.random(), rng.random());
            let dropped = match f.spec.kind {
                FaultKind::Partition => Some(DropReason::Partition),
                FaultKind::Loss => {
                    (u < f.spec.probability.unwrap_or(0.0)).then_some(DropReason::Loss)
                }
                FaultKind::Corrupt => {
                    (u < f.spec.probability.unwrap_or(0.0)).then_some(DropReason::Corrupt)
                }
                FaultKind::Burst => {
                    let state = &mut self.bad[(k * self.vehicles + i) * 2 + link.index()];
                    *state = if *state {
                        u >= f.spec.r.unwrap_or(1.0)
                    } else {
                        u < f.spec.p.unwrap_or(0.0)
                    };
                    let q = if *state {
                        f.spec.loss_bad.unwrap_or(1.0)
                    } else {
                        f.spec.loss_good.unwrap_or(0.0)
                    };
                    (w < q).then_some(DropReason::Burst)
                }
                FaultKind::Duplicate | FaultKind::Delay => None,
            };
            match (&mut fate, dropped) {
                (Fate::Deliver { .. }, Some(reason)) => fate = Fate::Drop { reason, fault: k },
                (Fate::Deliver { delay, copies }, None) => match f.spec.kind {
                    FaultKind::Duplicate if u < f.spec.probability.unwrap_or(0.0) => *copies = 2,
                    FaultKind::Delay => {
                        let jitter = f.spec.jitter_samples.unwrap_or(0);
                        *delay += f.spec.samples.unwrap_or(0)
                            + (w * f64::from(jitter + 1)).floor().min(f64::from(jitter)) as u32;
                    }
                    _ => {}
                },
                (Fate::Drop { .. }, _) => {}
            }
        }
        fate
    }

    /// The fault with this index.
    pub fn spec(&self, k: usize) -> &FaultSpec {
        &self.faults[k].spec
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ids() -> Vec<u32> {
        (0..10).collect()
    }

    #[test]
    fn loss_rate_and_determinism() {
        let f = [FaultSpec::loss(0.3)];
        let mut a = FaultInjector::new(&f, &ids(), 1.0, 7);
        let mut b = FaultInjector::new(&f, &ids(), 1.0, 7);
        let mut lost = 0;
        for tick in 0..10_000 {
            let x = a.fate(Link::Sense, 3, tick);
            assert_eq!(x, b.fate(Link::Sense, 3, tick));
            lost += u32::from(matches!(x, Fate::Drop { .. }));
        }
        let rate = f64::from(lost) / 10_000.0;
        assert!((rate - 0.3).abs() < 0.02, "{rate}");
    }

    #[test]
    fn burst_mean_and_bursts() {
        let f = [FaultSpec::burst_with_mean(0.3, 0.25)];
        let mut a = FaultInjector::new(&f, &ids(), 1.0, 1);
        let outcomes: Vec<bool> = (0..100_000)
            .map(|t| matches!(a.fate(Link::Cmd, 0, t), Fate::Drop { .. }))
            .collect();
        let rate = outcomes.iter().filter(|x| **x).count() as f64 / outcomes.len() as f64;
        assert!((rate - 0.3).abs() < 0.02, "{rate}");
        // Losses come in runs of 1/r = 4 on average.
        let runs = outcomes.windows(2).filter(|w| w[1] && !w[0]).count() as f64;
        let mean_run = rate * outcomes.len() as f64 / runs;
        assert!((mean_run - 4.0).abs() < 0.3, "{mean_run}");
    }

    #[test]
    fn windows_targets_and_directions() {
        let f = FaultSpec {
            ids: Some(vec![2, 5]),
            direction: Direction::Sense,
            start_s: 10.0,
            duration_s: Some(5.0),
            ..FaultSpec::new(FaultKind::Partition)
        };
        let mut a = FaultInjector::new(&[f], &ids(), 1.0, 1);
        let dropped =
            |a: &mut FaultInjector, link, i, t| matches!(a.fate(link, i, t), Fate::Drop { .. });
        assert!(!dropped(&mut a, Link::Sense, 2, 9));
        assert!(dropped(&mut a, Link::Sense, 2, 10));
        assert!(dropped(&mut a, Link::Sense, 5, 14));
        assert!(!dropped(&mut a, Link::Sense, 5, 15));
        assert!(!dropped(&mut a, Link::Cmd, 2, 12));
        assert!(!dropped(&mut a, Link::Sense, 3, 12));
        assert_eq!(a.transitions(10).len(), 1);
        assert!(!a.transitions(15)[0].starts);
    }

    #[test]
    fn a_fraction_picks_vehicles_from_the_seed() {
        let f = FaultSpec {
            fraction: Some(0.5),
            ..FaultSpec::new(FaultKind::Partition)
        };
        let ids: Vec<u32> = (0..1000).collect();
        let a = FaultInjector::new(std::slice::from_ref(&f), &ids, 1.0, 3);
        let n = a.faults[0].targets.iter().filter(|t| **t).count();
        assert!((400..600).contains(&n), "{n}");
        let b = FaultInjector::new(&[f], &ids, 1.0, 3);
        assert_eq!(a.faults[0].targets, b.faults[0].targets);
    }

    #[test]
    fn kinds_and_directions_parse_as_files_spell_them() {
        assert_eq!("partition".parse::<FaultKind>(), Ok(FaultKind::Partition));
        assert_eq!("cmd".parse::<Direction>(), Ok(Direction::Cmd));
        let e = "meteor".parse::<FaultKind>().expect_err("no such kind");
        assert!(e.contains("'meteor'") && e.contains("burst"), "{e}");
    }

    #[test]
    fn bad_faults_name_the_field() {
        let ids = ids();
        let err = |f: FaultSpec| f.validate(&ids).expect_err("invalid").0;
        assert_eq!(err(FaultSpec::new(FaultKind::Loss)), "probability");
        assert_eq!(err(FaultSpec::loss(1.5)), "probability");
        assert_eq!(err(FaultSpec::new(FaultKind::Delay)), "samples");
        assert_eq!(
            err(FaultSpec {
                ids: Some(vec![42]),
                ..FaultSpec::new(FaultKind::Partition)
            }),
            "ids"
        );
        assert_eq!(
            err(FaultSpec {
                samples: Some(3),
                ..FaultSpec::loss(0.1)
            }),
            "samples"
        );
        assert!(FaultSpec::burst_with_mean(0.6, 0.25).validate(&ids).is_ok());
    }
}
