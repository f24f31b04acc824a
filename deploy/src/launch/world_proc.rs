//! The world process of `scentswarm up` under supervision: a world that dies
//! (a crash, an OOM kill, the nemesis's SIGKILL) is started again with
//! `world --resume DIR`, which goes on from its last checkpoint (written every
//! sample), under the same `--restart` policy as the agents. The agents ride
//! it out: their sessions reconnect to the resumed world's router, and the
//! resumed world waits for them before its first sample.
//!
//! A world that keeps dying before its checkpoint moves on is a crash loop:
//! after [`MAX_QUICK_FAILURES`] such deaths in a row `up` gives up and says so.

use crate::launch::procs::Process;
use crate::launch::supervise::RestartPolicy;
use nix::sys::signal::{Signal, kill};
use nix::unistd::Pid;
use scentswarm_records::RunDir;
use scentswarm_world::node::checkpoint::Checkpoint;
use std::path::PathBuf;
use std::process::{Child, ExitStatus};
use std::time::{Duration, Instant};

/// Deaths in a row without the checkpoint moving on before `up` gives up.
pub const MAX_QUICK_FAILURES: u32 = 5;

/// Starts the world: afresh (`false`) or resumed from its checkpoint (`true`).
pub type WorldSpawner = Box<dyn FnMut(bool) -> anyhow::Result<Process>>;

/// What [`SupervisedWorld::poll`] saw.
#[derive(Debug)]
pub enum WorldPoll {
    /// The world runs (perhaps just restarted); what happened, one sentence each.
    Running(Vec<String>),
    /// The world ended for good with this status (and why, when it was not its own end).
    Ended(ExitStatus, Option<String>),
}

/// The supervised world; dropping it stops the world process running then.
pub struct SupervisedWorld {
    policy: RestartPolicy,
    child: Process,
    spawn: WorldSpawner,
    dir: PathBuf,
    /// When the world last died, and the checkpoint's sample then.
    down: Option<(Instant, u64)>,
    /// The checkpoint's sample at the last death.
    last_tick: Option<u64>,
    quick_failures: u32,
    restarts: u32,
}

impl std::fmt::Debug for SupervisedWorld {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SupervisedWorld")
            .field("policy", &self.policy)
            .field("restarts", &self.restarts)
            .finish_non_exhaustive()
    }
}

impl SupervisedWorld {
    /// Supervises `child`, the world of run directory `dir`.
    pub fn new(policy: RestartPolicy, child: Process, spawn: WorldSpawner, dir: PathBuf) -> Self {
        Self {
            policy,
            child,
            spawn,
            dir,
            down: None,
            last_tick: None,
            quick_failures: 0,
            restarts: 0,
        }
    }

    /// The world process now.
    pub fn child(&mut self) -> &mut Child {
        &mut self.child
    }

    /// Times the world was resumed.
    pub fn restarts(&self) -> u32 {
        self.restarts
    }

    /// Kills the world with SIGKILL (the nemesis); whether a signal was sent.
    pub fn kill(&mut self) -> bool {
        i32::try_from(self.child.id())
            .is_ok_and(|pid| kill(Pid::from_raw(pid), Signal::SIGKILL).is_ok())
    }

    /// The world answered at sample `now`: once a resumed world has gone past
    /// its checkpoint, how long the run was without a world, once per death.
    pub fn answered(&mut self, now: u64) -> Option<String> {
        let &(since, tick) = self.down.as_ref()?;
        if now <= tick {
            return None;
        }
        self.down = None;
        Some(format!(
            "world resumed from its checkpoint at sample {tick}: {:.1} s without a world going on",
            since.elapsed().as_secs_f64()
        ))
    }

    /// Whether the world runs and has gone past its last checkpoint since it
    /// was last resumed (the nemesis kills it only then).
    pub fn is_going(&self) -> bool {
        self.down.is_none()
    }

    /// The checkpoint's next sample, if it can be read.
    fn checkpoint_tick(&self) -> Option<u64> {
        if !RunDir::new(&self.dir).checkpoint().is_file() {
            return None;
        }
        Checkpoint::read(&self.dir)
            .ok()
            .map(|c| c.stepper.next_tick())
    }

    /// Reaps a world that exited and resumes it as the policy says.
    pub fn poll(&mut self) -> anyhow::Result<WorldPoll> {
        let Some(status) = self.child.try_wait()? else {
            return Ok(WorldPoll::Running(Vec::new()));
        };
        // Its own end, or Ctrl-C: not a failure to recover from.
        if status.success() || status.code() == Some(130) {
            return Ok(WorldPoll::Ended(status, None));
        }
        let restart = match self.policy {
            RestartPolicy::Never => false,
            RestartPolicy::OnFailure | RestartPolicy::Always => true,
        };
        if !restart {
            return Ok(WorldPoll::Ended(status, None));
        }
        let Some(tick) = self.checkpoint_tick() else {
            return Ok(WorldPoll::Ended(
                status,
                Some("it left no checkpoint to resume from".into()),
            ));
        };
        if self.last_tick.is_some_and(|t| t >= tick) {
            self.quick_failures += 1;
        } else {
            self.quick_failures = 0;
        }
        if self.quick_failures >= MAX_QUICK_FAILURES {
            return Ok(WorldPoll::Ended(
                status,
                Some(format!(
                    "it died {MAX_QUICK_FAILURES} times in a row without getting past sample {tick}"
                )),
            ));
        }
        self.last_tick = Some(tick);
        self.child = (self.spawn)(true)?;
        self.restarts += 1;
        self.down.get_or_insert((Instant::now(), tick));
        Ok(WorldPoll::Running(vec![format!(
            "world exited ({status}); resuming it from its checkpoint at sample {tick} (restart {})",
            self.restarts
        )]))
    }

    /// Stops the world (SIGTERM, then SIGKILL after `grace`).
    pub fn stop(&mut self, grace: Duration) -> Option<ExitStatus> {
        crate::launch::procs::stop(&mut self.child, grace)
    }
}
