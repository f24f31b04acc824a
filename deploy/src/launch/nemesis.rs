//! The combined nemesis of `scentswarm up --chaos` (Jepsen's lesson: faults
//! combined, on a schedule, over a long time, find what single faults do not).
//!
//! Each kind strikes on its own period (wall time), its choices drawn from one
//! seeded stream per kind: agents and the world killed with SIGKILL (the
//! supervisors bring them back), and, through the world's `ctl/faults` as
//! `scentswarm fault add` would, random subsets of vehicles partitioned, loss
//! bursts and delays, each for a random simulated duration. `--chaos-plan FILE`
//! is a schedule written by hand, in simulated seconds. Nothing strikes in the
//! run's last simulated minute (the last quarter of a run shorter than four),
//! and every network fault ends before it: the run ends healed. Faults that have ended are pruned from the world's list, so
//! a week of chaos does not grow the list, the world's state or its checkpoint.

use crate::launch::supervise::{Chaos, Supervisor};
use crate::launch::world_proc::SupervisedWorld;
use anyhow::Context;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use scentswarm_model::faults::{FaultFields, FaultKind, FaultSpec};
use scentswarm_model::scenario::Scenario;
use scentswarm_protocol::keys::RunName;
use serde::Deserialize;
use std::path::Path;
use std::time::{Duration, Instant};

/// What the nemesis can do.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ChaosKind {
    /// Kill random agents with SIGKILL (`--count` each time).
    KillAgents,
    /// Kill the world with SIGKILL (it is resumed from its checkpoint).
    KillWorld,
    /// Cut a random subset of vehicles off for a while.
    Partition,
    /// A burst of heavy loss on a random subset of vehicles.
    Loss,
    /// Delay a random subset of vehicles' messages for a while.
    Delay,
}

impl ChaosKind {
    const ALL: [(&'static str, ChaosKind); 5] = [
        ("kill-agents", ChaosKind::KillAgents),
        ("kill-world", ChaosKind::KillWorld),
        ("partition", ChaosKind::Partition),
        ("loss", ChaosKind::Loss),
        ("delay", ChaosKind::Delay),
    ];

    fn name(self) -> &'static str {
        Self::ALL
            .iter()
            .find(|(_, k)| *k == self)
            .map_or("?", |(n, _)| n)
    }
}

/// One `--chaos` entry: a kind and, if given, its own period.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ChaosArg {
    /// The kind.
    pub kind: ChaosKind,
    /// Its period (wall time); `--every` when absent.
    pub every: Option<Duration>,
}

/// Parses `KIND` or `KIND=PERIOD` (e.g. `partition=45s`).
pub fn parse_chaos(s: &str) -> anyhow::Result<ChaosArg> {
    let (name, every) = match s.split_once('=') {
        Some((n, p)) => (n, Some(crate::launch::supervise::parse_duration(p)?)),
        None => (s, None),
    };
    let kind = ChaosKind::ALL
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, k)| *k)
        .with_context(|| {
            let names: Vec<&str> = ChaosKind::ALL.iter().map(|(n, _)| *n).collect();
            format!("'{name}' is not a nemesis (one of {})", names.join(", "))
        })?;
    Ok(ChaosArg { kind, every })
}

/// One step of a hand-written plan (`--chaos-plan FILE`, TOML `[[step]]`s).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlanStep {
    /// When, simulated seconds from the run's start.
    pub at_s: f64,
    /// What.
    pub kind: ChaosKind,
    /// kill-agents: how many (random ones), unless `ids` names them.
    #[serde(default)]
    pub count: Option<usize>,
    /// The vehicles (kill-agents: whose agents; network kinds: whose links; all when absent).
    #[serde(default)]
    pub ids: Option<Vec<u32>>,
    /// Network kinds: how long, simulated seconds (10).
    #[serde(default)]
    pub duration_s: Option<f64>,
    /// loss: per message (0.7).
    #[serde(default)]
    pub probability: Option<f64>,
    /// delay: samples late (2).
    #[serde(default)]
    pub samples: Option<u32>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PlanFile {
    step: Vec<PlanStep>,
}

/// Reads a plan; the error names the file and what is wrong.
pub fn read_plan(path: &Path) -> anyhow::Result<Vec<PlanStep>> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("--chaos-plan: cannot read {}", path.display()))?;
    let plan: PlanFile =
        toml::from_str(&text).with_context(|| format!("--chaos-plan {}", path.display()))?;
    let mut steps = plan.step;
    for (n, s) in steps.iter().enumerate() {
        let bad =
            |what: &str| anyhow::anyhow!("--chaos-plan {}: step {}: {what}", path.display(), n + 1);
        if !(s.at_s.is_finite() && s.at_s >= 0.0) {
            return Err(bad("at_s must be a time ≥ 0 s"));
        }
        if s.duration_s.is_some_and(|d| !(d.is_finite() && d > 0.0)) {
            return Err(bad("duration_s must be greater than 0"));
        }
        if s.ids.as_ref().is_some_and(Vec::is_empty) {
            return Err(bad("ids must name at least one vehicle"));
        }
        if s.kind == ChaosKind::KillWorld && (s.ids.is_some() || s.count.is_some()) {
            return Err(bad("kill-world takes neither ids nor count"));
        }
    }
    steps.sort_by(|a, b| a.at_s.total_cmp(&b.at_s));
    Ok(steps)
}

/// A network fault the nemesis adds: which vehicles, for how long, and its parameters.
struct Strike {
    kind: ChaosKind,
    ids: Option<Vec<u32>>,
    duration_s: f64,
    probability: f64,
    samples: u32,
}

impl Strike {
    /// The fault from `now_s`, cut to end by `heal_by_s`; none when no time is left.
    fn spec(&self, now_s: f64, heal_by_s: f64) -> anyhow::Result<Option<FaultSpec>> {
        let duration_s = self.duration_s.min(heal_by_s - now_s);
        if duration_s < 1.0 {
            return Ok(None);
        }
        let kind = match self.kind {
            ChaosKind::Partition => FaultKind::Partition,
            ChaosKind::Loss => FaultKind::Loss,
            ChaosKind::Delay => FaultKind::Delay,
            ChaosKind::KillAgents | ChaosKind::KillWorld => return Ok(None),
        };
        let fields = FaultFields {
            ids: self.ids.clone(),
            start_s: now_s,
            duration_s: Some(duration_s),
            probability: (kind == FaultKind::Loss).then_some(self.probability),
            samples: (kind == FaultKind::Delay).then_some(self.samples),
            jitter_samples: (kind == FaultKind::Delay).then_some(1),
            ..FaultFields::of(kind)
        };
        FaultSpec::try_from(fields)
            .map(Some)
            .map_err(|e| anyhow::anyhow!("chaos {}: {}: {}", self.kind.name(), e.field, e.message))
    }
}

/// The nemesis of one run.
pub struct Nemesis {
    agents: Option<Chaos>,
    /// Per kind other than kill-agents: its period and next strike.
    timers: Vec<(ChaosKind, Duration, Instant, ChaCha8Rng)>,
    plan: Vec<PlanStep>,
    ids: Vec<u32>,
    period_s: f64,
    /// Nothing strikes from this sample on; network faults end by then.
    quiet_from_tick: u64,
}

impl std::fmt::Debug for Nemesis {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Nemesis")
            .field("kinds", &self.timers.len())
            .field("plan", &self.plan.len())
            .finish_non_exhaustive()
    }
}

impl Nemesis {
    /// The nemesis of `kinds` (each on its own period or `every`), seeded by
    /// `seed`, killing `count` agents at a time, with a hand-written `plan`.
    pub fn new(
        kinds: &[ChaosArg],
        every: Duration,
        count: usize,
        seed: u64,
        plan: Vec<PlanStep>,
        scenario: &Scenario,
    ) -> Self {
        // The run's last minute, or its last quarter when it is shorter than four.
        let quiet_s = 60.0_f64.min(0.25 * scenario.duration_s);
        let last_minute = (quiet_s / scenario.sample_period_s).round() as u64;
        let now = Instant::now();
        let agents = kinds
            .iter()
            .find(|k| k.kind == ChaosKind::KillAgents)
            .map(|k| Chaos::new(k.every.unwrap_or(every), count, seed));
        let timers = kinds
            .iter()
            .filter(|k| k.kind != ChaosKind::KillAgents)
            .enumerate()
            .map(|(n, k)| {
                let period = k.every.unwrap_or(every);
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                rng.set_stream(n as u64 + 1);
                (k.kind, period, now + period, rng)
            })
            .collect();
        Self {
            agents,
            timers,
            plan,
            ids: scenario.vehicles.iter().map(|v| v.id.0).collect(),
            period_s: scenario.sample_period_s,
            quiet_from_tick: scenario.sample_count().saturating_sub(last_minute),
        }
    }

    /// Whether the nemesis does anything at all.
    pub fn is_active(&self) -> bool {
        self.agents.is_some() || !self.timers.is_empty() || !self.plan.is_empty()
    }

    /// Whether any kind needs the world's `ctl/faults`.
    pub fn needs_faults(&self) -> bool {
        let network =
            |k: ChaosKind| matches!(k, ChaosKind::Partition | ChaosKind::Loss | ChaosKind::Delay);
        self.timers.iter().any(|t| network(t.0)) || self.plan.iter().any(|s| network(s.kind))
    }

    /// A random strike of `kind`: a subset of up to a third of the vehicles,
    /// 5 to 30 simulated seconds, heavy loss or a delay of 1 to 3 samples.
    fn random_strike(kind: ChaosKind, ids: &[u32], rng: &mut ChaCha8Rng) -> Strike {
        let n = rng.random_range(1..=(ids.len() / 3).max(1));
        let mut pool = ids.to_vec();
        let mut picked = Vec::with_capacity(n);
        for _ in 0..n {
            picked.push(pool.swap_remove(rng.random_range(0..pool.len())));
        }
        picked.sort_unstable();
        Strike {
            kind,
            ids: Some(picked),
            duration_s: rng.random_range(5.0..30.0_f64).round(),
            probability: rng.random_range(0.5..0.95),
            samples: rng.random_range(1..=3),
        }
    }

    /// Strikes when due, given the world's sample `tick` (the latest seen) and
    /// a session for `ctl/faults`; what it did, one sentence each.
    pub async fn tick(
        &mut self,
        tick: u64,
        world: &mut SupervisedWorld,
        agents: &mut Supervisor,
        faults: Option<(&zenoh::Session, &RunName)>,
    ) -> Vec<String> {
        let mut said = Vec::new();
        if tick >= self.quiet_from_tick {
            return said;
        }
        let now_s = tick as f64 * self.period_s;
        let heal_by_s = self.quiet_from_tick as f64 * self.period_s;
        let mut strikes: Vec<Strike> = Vec::new();
        if let Some(c) = &mut self.agents {
            let victims = c.tick(agents);
            if !victims.is_empty() {
                let list: Vec<String> = victims.iter().map(ToString::to_string).collect();
                said.push(format!(
                    "chaos: killed agents {} with SIGKILL",
                    list.join(", ")
                ));
            }
        }
        let now = Instant::now();
        for (kind, period, next, rng) in &mut self.timers {
            // A world is killed only once it has gone on from its last
            // resume: the nemesis must not keep a slow resume from ever ending.
            if now < *next || (*kind == ChaosKind::KillWorld && !world.is_going()) {
                continue;
            }
            *next = now + *period;
            if *kind == ChaosKind::KillWorld {
                if world.kill() {
                    said.push(format!(
                        "chaos: killed the world with SIGKILL near sample {tick}"
                    ));
                }
            } else {
                strikes.push(Self::random_strike(*kind, &self.ids, rng));
            }
        }
        while self.plan.first().is_some_and(|s| s.at_s <= now_s) {
            let s = self.plan.remove(0);
            match s.kind {
                ChaosKind::KillWorld => {
                    if world.kill() {
                        said.push(format!(
                            "chaos plan: killed the world with SIGKILL at t = {now_s} s"
                        ));
                    }
                }
                ChaosKind::KillAgents => {
                    let victims = agents.kill(
                        s.ids.as_deref(),
                        s.count.unwrap_or(1),
                        &mut ChaCha8Rng::seed_from_u64(s.at_s.to_bits()),
                    );
                    let list: Vec<String> = victims.iter().map(ToString::to_string).collect();
                    said.push(format!(
                        "chaos plan: killed agents {} with SIGKILL at t = {now_s} s",
                        list.join(", ")
                    ));
                }
                kind => strikes.push(Strike {
                    kind,
                    ids: s.ids,
                    duration_s: s.duration_s.unwrap_or(10.0),
                    probability: s.probability.unwrap_or(0.7),
                    samples: s.samples.unwrap_or(2),
                }),
            }
        }
        if let Some((session, run)) = faults {
            for strike in strikes {
                match add_fault(session, run, &strike, now_s, heal_by_s).await {
                    Ok(Some(line)) => said.push(line),
                    Ok(None) => {}
                    Err(e) => said.push(format!("chaos {}: {e:#}", strike.kind.name())),
                }
            }
        }
        said
    }
}

/// Adds `strike`'s fault to the world's list (those that have ended pruned).
async fn add_fault(
    session: &zenoh::Session,
    run: &RunName,
    strike: &Strike,
    now_s: f64,
    heal_by_s: f64,
) -> anyhow::Result<Option<String>> {
    let Some(spec) = strike.spec(now_s, heal_by_s)? else {
        return Ok(None);
    };
    let list = crate::live::fault::current(session, run).await?;
    let mut faults: Vec<FaultSpec> = list
        .specs()?
        .into_iter()
        .filter(|f| {
            f.window
                .duration_s
                .is_none_or(|d| f.window.start_s + d > now_s)
        })
        .collect();
    let what = format!(
        "chaos: {} on vehicles {} for {} s from t = {now_s} s",
        strike.kind.name(),
        strike.ids.as_ref().map_or("all".into(), |ids| {
            ids.iter()
                .map(ToString::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        }),
        spec.window.duration_s.unwrap_or_default()
    );
    faults.push(spec);
    crate::live::fault::put(session, run, &faults).await?;
    Ok(Some(what))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kinds_and_periods_parse_and_a_bad_one_is_named() {
        assert_eq!(
            parse_chaos("partition=45s").expect("parses"),
            ChaosArg {
                kind: ChaosKind::Partition,
                every: Some(Duration::from_secs(45))
            }
        );
        assert_eq!(parse_chaos("kill-world").expect("parses").every, None);
        let e = parse_chaos("kill-router").expect_err("not a kind");
        assert!(
            e.to_string().contains("'kill-router' is not a nemesis"),
            "{e}"
        );
        assert!(parse_chaos("loss=soon").is_err());
    }

    #[test]
    fn a_plan_is_read_in_time_order_and_a_bad_step_is_named() {
        let dir = tempfile::tempdir().expect("tmp");
        let path = dir.path().join("plan.toml");
        std::fs::write(
            &path,
            "[[step]]\nat_s = 90\nkind = \"kill-world\"\n\n[[step]]\nat_s = 30\nkind = \"partition\"\nids = [1, 2]\nduration_s = 20\n",
        )
        .expect("write");
        let plan = read_plan(&path).expect("a plan");
        assert_eq!(
            plan.iter().map(|s| s.kind).collect::<Vec<_>>(),
            [ChaosKind::Partition, ChaosKind::KillWorld]
        );
        std::fs::write(
            &path,
            "[[step]]\nat_s = 30\nkind = \"partition\"\nduraton_s = 20\n",
        )
        .expect("write");
        let e = format!("{:#}", read_plan(&path).expect_err("a typo"));
        assert!(e.contains("duraton_s"), "{e}");
        std::fs::write(&path, "[[step]]\nat_s = -1\nkind = \"loss\"\n").expect("write");
        let e = format!("{:#}", read_plan(&path).expect_err("negative"));
        assert!(e.contains("step 1: at_s"), "{e}");
    }

    #[test]
    fn a_strike_heals_before_the_last_minute_or_does_not_happen() {
        let s = Strike {
            kind: ChaosKind::Partition,
            ids: Some(vec![3]),
            duration_s: 30.0,
            probability: 0.7,
            samples: 2,
        };
        let f = s.spec(100.0, 110.0).expect("valid").expect("a fault");
        assert_eq!(f.window.duration_s, Some(10.0));
        assert!(s.spec(109.5, 110.0).expect("valid").is_none());
    }
}
