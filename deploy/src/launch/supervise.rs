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
    /// The last agents of `agents`, never started yet.
    unstarted: usize,
}

/// Agents started and not yet joined at most, while a swarm starts.
pub const START_WINDOW: usize = 256;

impl std::fmt::Debug for Supervisor {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Supervisor")
            .field("policy", &self.policy)
            .field("agents", &self.agents.len())
            .finish()
    }
}

impl Supervisor {
    /// Starts one agent per id, in waves: the first [`START_WINDOW`] now,
    /// the others as [`Supervisor::start_more`] is told of agents that have
    /// joined. Thousands of agents started at once would all open their
    /// sessions and ask for their spawn records in the same second, and each
    /// has a third thread for its first seconds (`kernel.pid_max` counts it).
    pub fn start(policy: RestartPolicy, ids: &[VehicleId], spawn: Spawner) -> anyhow::Result<Self> {
        let mut s = Self {
            policy,
            agents: ids
                .iter()
                .map(|&id| Agent {
                    id,
                    child: None,
                    started: Instant::now(),
                    backoff: FIRST_BACKOFF,
                    restart_at: None,
                })
                .collect(),
            spawn,
            unstarted: ids.len(),
        };
        s.start_more(0)?;
        Ok(s)
    }

    /// Starts more agents, never yet started, while fewer than
    /// [`START_WINDOW`] of those started have not joined (`joined` of them
    /// have); how many it started. A spawn that fails ends the start with its
    /// error (the agents already started are stopped when the supervisor is
    /// dropped).
    pub fn start_more(&mut self, joined: usize) -> anyhow::Result<usize> {
        let started = self.agents.len() - self.unstarted;
        let room = (joined + START_WINDOW)
            .saturating_sub(started)
            .min(self.unstarted);
        let first = started;
        for a in &mut self.agents[first..first + room] {
            a.child = Some((self.spawn)(a.id)?);
            a.started = Instant::now();
            self.unstarted -= 1;
        }
        Ok(room)
    }

    /// Agents not started yet (waiting for their wave).
    pub fn unstarted(&self) -> usize {
        self.unstarted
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
        self.unstarted = 0;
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

#[cfg(test)]
mod tests {
    use super::*;

    /// A supervisor of `n` agents that are `sleep` processes.
    fn sleepers(n: u32) -> Supervisor {
        let ids: Vec<VehicleId> = (0..n).map(VehicleId).collect();
        let spawn: Spawner =
            Box::new(|_| procs::spawn(std::path::Path::new("sleep"), &["60".into()], &[], None));
        Supervisor::start(RestartPolicy::Never, &ids, spawn).expect("sleep starts")
    }

    #[test]
    fn agents_start_in_waves_as_the_started_ones_join() {
        let n = START_WINDOW as u32 * 2 + 10;
        let mut s = sleepers(n);
        assert_eq!(s.running(), START_WINDOW, "the first wave only");
        assert_eq!(s.unstarted(), n as usize - START_WINDOW);
        // None joined yet: no more.
        assert_eq!(s.start_more(0).expect("spawns"), 0);
        // 100 joined: 100 more, so that 256 are still joining.
        assert_eq!(s.start_more(100).expect("spawns"), 100);
        assert_eq!(s.running(), START_WINDOW + 100);
        // All that can join joined: the rest start, and no more than there are.
        assert_eq!(
            s.start_more(n as usize).expect("spawns"),
            n as usize - START_WINDOW - 100
        );
        assert_eq!((s.running(), s.unstarted()), (n as usize, 0));
        assert_eq!(s.start_more(n as usize).expect("spawns"), 0);
        let pids: Vec<u32> = s.pids().collect();
        drop(s);
        // Dropped, the supervisor stopped every one of them.
        for pid in pids {
            let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap_or_default();
            assert!(
                stat.is_empty() || stat.contains(") Z"),
                "agent process {pid} still runs: {stat}"
            );
        }
    }

    #[test]
    fn a_stopped_supervisor_starts_no_more() {
        let mut s = sleepers(START_WINDOW as u32 + 5);
        s.stop_all(Duration::from_secs(2));
        assert_eq!(s.running(), 0);
        assert_eq!(s.start_more(usize::MAX / 2).expect("nothing to spawn"), 0);
    }
}
