//! Each message's fate under a run's faults.

use super::spec::{Effect, FaultKind, FaultSpec, Link, Target};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};

/// Why a message did not arrive.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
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
                let start_tick = tick_of(f.window.start_s);
                let end_tick = f
                    .window
                    .duration_s
                    .map(|d| tick_of(f.window.start_s + d).max(start_tick + 1));
                let targets = match &f.target {
                    Target::Ids(list) => ids.iter().map(|id| list.contains(id)).collect(),
                    Target::Fraction(frac) => {
                        let mut pick = ChaCha8Rng::seed_from_u64(seed ^ FAULT_SALT);
                        pick.set_stream(1 << 32 | k as u64);
                        ids.iter().map(|_| pick.random::<f64>() < *frac).collect()
                    }
                    Target::All => vec![true; ids.len()],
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
                    kind: f.spec.kind(),
                    starts: true,
                });
            }
            if f.end_tick == Some(tick) {
                v.push(Transition {
                    fault,
                    kind: f.spec.kind(),
                    starts: false,
                });
            }
        }
        v
    }

    /// Indices of the faults that began before sample `tick` and had not yet
    /// ended by it: those whose start, and not yet whose end, sample `tick`'s
    /// transitions follow.
    pub fn running_before(&self, tick: u64) -> Vec<usize> {
        (0..self.faults.len())
            .filter(|&k| {
                let f = &self.faults[k];
                f.start_tick < tick && f.end_tick.is_none_or(|e| e >= tick)
            })
            .collect()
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
            let dropped = match f.spec.effect {
                Effect::Partition => Some(DropReason::Partition),
                Effect::Loss { probability } => (u < probability.get()).then_some(DropReason::Loss),
                Effect::Corrupt { probability, .. } => {
                    (u < probability.get()).then_some(DropReason::Corrupt)
                }
                Effect::Burst {
                    p,
                    r,
                    loss_bad,
                    loss_good,
                } => {
                    let state = &mut self.bad[(k * self.vehicles + i) * 2 + link.index()];
                    *state = if *state { u >= r.get() } else { u < p.get() };
                    let q = if *state { loss_bad } else { loss_good };
                    (w < q.get()).then_some(DropReason::Burst)
                }
                Effect::Duplicate { .. } | Effect::Delay { .. } => None,
            };
            match (&mut fate, dropped) {
                (Fate::Deliver { .. }, Some(reason)) => fate = Fate::Drop { reason, fault: k },
                (Fate::Deliver { delay, copies }, None) => match f.spec.effect {
                    Effect::Duplicate { probability } if u < probability.get() => *copies = 2,
                    Effect::Delay {
                        samples,
                        jitter_samples,
                    } => {
                        *delay += samples
                            + (w * f64::from(jitter_samples + 1))
                                .floor()
                                .min(f64::from(jitter_samples))
                                as u32;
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

    /// Bits a corrupting fault flips (1 for any other fault).
    pub fn corrupt_bits(&self, k: usize) -> u32 {
        match self.faults[k].spec.effect {
            Effect::Corrupt { bits, .. } => bits,
            _ => 1,
        }
    }

    /// Whether an active partition cuts vehicle `i` off (both ways) at `tick`.
    pub fn cuts_off(&self, i: usize, tick: u64) -> bool {
        (0..self.faults.len()).any(|k| {
            let f = &self.faults[k];
            f.spec.kind() == FaultKind::Partition && f.targets[i] && self.in_force(k, tick)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::faults::{Direction, Window};

    fn ids() -> Vec<u32> {
        (0..10).collect()
    }

    #[test]
    fn loss_rate_and_determinism() {
        let f = [FaultSpec::loss(0.3).expect("valid")];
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
        let f = [FaultSpec::burst_with_mean(0.3, 0.25).expect("valid")];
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
            target: Target::Ids(vec![2, 5]),
            direction: Direction::Sense,
            window: Window {
                start_s: 10.0,
                duration_s: Some(5.0),
            },
            ..FaultSpec::new(Effect::Partition)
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
            target: Target::Fraction(0.5),
            ..FaultSpec::new(Effect::Partition)
        };
        let ids: Vec<u32> = (0..1000).collect();
        let a = FaultInjector::new(std::slice::from_ref(&f), &ids, 1.0, 3);
        let n = a.faults[0].targets.iter().filter(|t| **t).count();
        assert!((400..600).contains(&n), "{n}");
        let b = FaultInjector::new(&[f], &ids, 1.0, 3);
        assert_eq!(a.faults[0].targets, b.faults[0].targets);
    }
}
