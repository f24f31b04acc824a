//! The one value that owns every process a launcher (`up`, `host`) starts:
//! the world under its supervisor, the agents under theirs (each agent's chip
//! is its agent's child, and ends with it), and the live view's task. However
//! the launcher's code returns — its run's end, Ctrl-C, an error half way —
//! dropping the [`Launch`] stops them in order: the world first (SIGTERM: it
//! closes its records as on Ctrl-C), then the agents (SIGTERM to all), each
//! killed if it has not stopped within its grace; the view is told to stop and
//! its task is dropped. A launcher killed outright (SIGKILL, a crash) cannot
//! run this: its children then stop by their lifeline
//! ([`scentswarm_net::lifeline`]).

use crate::launch::procs::DROP_GRACE;
use crate::launch::supervise::Supervisor;
use crate::launch::world_proc::SupervisedWorld;
use std::process::ExitStatus;
use std::time::Duration;

/// How long the world is given after SIGTERM to close its records (run.mcap
/// and the pictures of a long run take seconds) before it is killed.
pub const WORLD_GRACE: Duration = Duration::from_secs(15);

/// The live view served beside the run: its stop signal and its task.
#[derive(Debug)]
pub struct ViewTask {
    /// Told once to stop.
    pub stop: tokio::sync::oneshot::Sender<()>,
    /// The serving task.
    pub task: tokio::task::JoinHandle<()>,
}

/// Everything a launcher started, stopped in order when dropped.
#[derive(Debug, Default)]
pub struct Launch {
    /// The world (`up`; a host has none).
    pub world: Option<SupervisedWorld>,
    /// The agents.
    pub agents: Option<Supervisor>,
    /// The live view (`up` with `--view` or `--foxglove`).
    pub view: Option<ViewTask>,
}

impl Launch {
    /// The process ids of the world and the agents running now.
    pub fn pids(&mut self) -> Vec<u32> {
        let mut v: Vec<u32> = self
            .world
            .as_mut()
            .map(|w| w.child().id())
            .into_iter()
            .collect();
        if let Some(a) = &self.agents {
            v.extend(a.pids());
        }
        v
    }

    /// Stops the world as Ctrl-C does, killing it after `grace`; its exit
    /// status (none if it had none to give, or no world was started).
    pub fn stop_world(&mut self, grace: Duration) -> Option<ExitStatus> {
        self.world.as_mut().and_then(|w| w.stop(grace))
    }

    /// Stops every agent (SIGTERM to all, SIGKILL after `grace`), restarting none.
    pub fn stop_agents(&mut self, grace: Duration) {
        if let Some(a) = &mut self.agents {
            a.stop_all(grace);
        }
    }

    /// Tells the view to stop and waits up to `grace` for it.
    pub async fn stop_view(&mut self, grace: Duration) {
        if let Some(v) = self.view.take() {
            let _ = v.stop.send(());
            let _ = tokio::time::timeout(grace, v.task).await;
        }
    }
}

impl Drop for Launch {
    fn drop(&mut self) {
        self.stop_world(WORLD_GRACE);
        self.stop_agents(DROP_GRACE);
        if let Some(v) = self.view.take() {
            let _ = v.stop.send(());
            v.task.abort();
        }
    }
}
