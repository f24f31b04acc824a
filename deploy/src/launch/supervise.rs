//! The agents of `scentswarm up` under supervision: a restart policy with
//! exponential backoff (like systemd's `Restart=` or Kubernetes'
//! `restartPolicy`), and a nemesis that kills random agents with SIGKILL on a
//! seeded schedule (Jepsen's and Chaos Mesh's "pod kill"). The world notices a
//! dead agent by its liveliness token, stops its vehicle after `cmd_timeout`,
//! and the vehicle resumes when a restarted agent answers again.

use crate::launch::procs::{self, Process};
use anyhow::Context;
use clap::ValueEnum;
use nix::sys::signal::{Signal, kill};
use nix::unistd::Pid;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use scentswarm_model::scenario::VehicleId;
use std::time::{Duration, Instant};

/// When an agent that exited is started again.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum RestartPolicy {
    /// Never.
    Never,
    /// When it failed (a non-zero exit or a signal).
    OnFailure,
    /// Whatever its exit.
    Always,
}

/// First wait before a restart; it doubles up to [`MAX_BACKOFF`].
const FIRST_BACKOFF: Duration = Duration::from_millis(500);
/// Longest wait before a restart.
const MAX_BACKOFF: Duration = Duration::from_secs(8);
/// An agent that ran this long before exiting is restarted after [`FIRST_BACKOFF`] again.
const HEALTHY_RUN: Duration = Duration::from_secs(30);

struct Agent {
    id: VehicleId,
    child: Option<Process>,
    started: Instant,
    backoff: Duration,
    restart_at: Option<Instant>,
}

/// Starts an agent process for a vehicle.
pub type Spawner = Box<dyn FnMut(VehicleId) -> anyhow::Result<Process>>;

/// The supervised agents. Dropping it stops every one of them (SIGTERM to
/// all, then SIGKILL to those still running after [`procs::DROP_GRACE`]).
pub struct Supervisor {
    policy: RestartPolicy,
    agents: Vec<Agent>,
    spawn: Spawner,
}

impl std::fmt::Debug for Supervisor {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Supervisor")
            .field("policy", &self.policy)
            .field("agents", &self.agents.len())
            .finish()
    }
}

impl Supervisor {
    /// Starts one agent per id.
    pub fn start(
        policy: RestartPolicy,
        ids: &[VehicleId],
        mut spawn: Spawner,
    ) -> anyhow::Result<Self> {
        let mut agents = Vec::with_capacity(ids.len());
        for &id in ids {
            let child = match spawn(id) {
                Ok(c) => c,
                Err(e) => {
                    let mut started = Supervisor {
                        policy,
                        agents,
                        spawn,
                    };
                    started.stop_all(Duration::from_secs(3));
                    return Err(e);
                }
            };
            agents.push(Agent {
                id,
                child: Some(child),
                started: Instant::now(),
                backoff: FIRST_BACKOFF,
                restart_at: None,
            });
        }
        Ok(Self {
            policy,
            agents,
            spawn,
        })
    }

    /// The process ids of the agents running now.
    pub fn pids(&self) -> impl Iterator<Item = u32> + '_ {
        self.agents
            .iter()
            .filter_map(|a| a.child.as_ref().map(|c| c.id()))
    }

    /// Agents running now.
    pub fn running(&self) -> usize {
        self.agents.iter().filter(|a| a.child.is_some()).count()
    }

    /// Reaps agents that exited and restarts them as the policy says; returns
    /// what happened, one sentence each.
    pub fn poll(&mut self) -> Vec<String> {
        let mut said = Vec::new();
        let now = Instant::now();
        for a in &mut self.agents {
            if let Some(child) = &mut a.child
                && let Ok(Some(status)) = child.try_wait()
            {
                a.child = None;
                let restart = match self.policy {
                    RestartPolicy::Never => false,
                    RestartPolicy::OnFailure => !status.success(),
                    RestartPolicy::Always => true,
                };
                if now.duration_since(a.started) >= HEALTHY_RUN {
                    a.backoff = FIRST_BACKOFF;
                }
                if restart {
                    a.restart_at = Some(now + a.backoff);
                    said.push(format!(
                        "agent {} exited ({status}); restarting in {:.1} s",
                        a.id,
                        a.backoff.as_secs_f64()
                    ));
                    a.backoff = (a.backoff * 2).min(MAX_BACKOFF);
                } else {
                    said.push(format!("agent {} exited ({status}); not restarted", a.id));
                }
            }
            if a.child.is_none()
                && let Some(at) = a.restart_at
                && now >= at
            {
                a.restart_at = None;
                match (self.spawn)(a.id) {
                    Ok(c) => {
                        a.child = Some(c);
                        a.started = now;
                        said.push(format!("agent {} restarted", a.id));
                    }
                    Err(e) => {
                        a.restart_at = Some(now + a.backoff);
                        said.push(format!("agent {}: {e:#}; trying again", a.id));
                    }
                }
            }
        }
        said
    }

    /// Kills `count` running agents picked by `rng` with SIGKILL; returns their ids.
    pub fn kill_random(&mut self, rng: &mut ChaCha8Rng, count: usize) -> Vec<VehicleId> {
        let mut victims = Vec::new();
        for _ in 0..count {
            let running: Vec<usize> = (0..self.agents.len())
                .filter(|&i| {
                    self.agents[i].child.is_some() && !victims.contains(&self.agents[i].id)
                })
                .collect();
            if running.is_empty() {
                break;
            }
            let i = running[rng.random_range(0..running.len())];
            if let Some(c) = &self.agents[i].child
                && let Ok(pid) = i32::try_from(c.id())
            {
                let _ = kill(Pid::from_raw(pid), Signal::SIGKILL);
                victims.push(self.agents[i].id);
            }
        }
        victims
    }

    /// Kills the running agents of `ids` with SIGKILL, or (no ids) `count`
    /// random running ones; returns their ids.
    pub fn kill(
        &mut self,
        ids: Option<&[u32]>,
        count: usize,
        rng: &mut ChaCha8Rng,
    ) -> Vec<VehicleId> {
        let Some(ids) = ids else {
            return self.kill_random(rng, count);
        };
        let mut victims = Vec::new();
        for a in &self.agents {
            if ids.contains(&a.id.0)
                && let Some(c) = &a.child
                && let Ok(pid) = i32::try_from(c.id())
                && kill(Pid::from_raw(pid), Signal::SIGKILL).is_ok()
            {
                victims.push(a.id);
            }
        }
        victims
    }

    /// Stops every agent (SIGTERM, then SIGKILL after `grace`), restarting none.
    pub fn stop_all(&mut self, grace: Duration) {
        let mut children: Vec<Process> = self
            .agents
            .iter_mut()
            .filter_map(|a| a.child.take())
            .collect();
        for a in &mut self.agents {
            a.restart_at = None;
        }
        procs::stop_all(&mut children, grace);
    }
}

impl Drop for Supervisor {
    fn drop(&mut self) {
        self.stop_all(procs::DROP_GRACE);
    }
}

/// A nemesis that kills agents on a seeded schedule.
#[derive(Debug)]
pub struct Chaos {
    every: Duration,
    count: usize,
    next: Instant,
    rng: ChaCha8Rng,
}

impl Chaos {
    /// Kills `count` agents every `every`, the first after one period.
    pub fn new(every: Duration, count: usize, seed: u64) -> Self {
        Self {
            every,
            count,
            next: Instant::now() + every,
            rng: ChaCha8Rng::seed_from_u64(seed),
        }
    }

    /// Kills when due; returns the victims.
    pub fn tick(&mut self, agents: &mut Supervisor) -> Vec<VehicleId> {
        if Instant::now() < self.next {
            return Vec::new();
        }
        self.next += self.every;
        agents.kill_random(&mut self.rng, self.count)
    }
}

/// Parses a duration like `30s`, `500ms` or `2m`.
pub fn parse_duration(s: &str) -> anyhow::Result<Duration> {
    let d = humantime::parse_duration(s)
        .with_context(|| format!("'{s}' is not a duration (say 30s, 500ms or 2m)"))?;
    anyhow::ensure!(d >= Duration::from_millis(100), "'{s}': at least 100ms");
    Ok(d)
}
