//! The world's clocks (model.md §5): lockstep waits, up to a deadline, for every
//! live agent's answer to each tick; realtime takes one sample per T of wall
//! time divided by a speed factor.

use super::shared::{Shared, lock};
use scentswarm_protocol::ClockKind;
use std::future::Future;
use std::pin::Pin;
use std::time::{Duration, Instant};

/// How the world's clock advances.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Clock {
    /// Wait, up to `deadline`, for every live agent's answer to each tick.
    Lockstep {
        /// Longest wait for one tick's answers.
        deadline: Duration,
    },
    /// One sample per T of wall time divided by `speed`; a command takes effect
    /// from the first advance after it arrives.
    Realtime {
        /// Simulated seconds per wall-clock second.
        speed: f64,
    },
}

/// Whether a wait ran its course or the shutdown signal came first.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Waited {
    /// Go on with the sample.
    Done,
    /// Stop the run.
    Shutdown,
}

impl Clock {
    /// Its kind, as the world's state reports it.
    pub fn kind(&self) -> ClockKind {
        match self {
            Clock::Lockstep { .. } => ClockKind::Lockstep,
            Clock::Realtime { .. } => ClockKind::Realtime,
        }
    }

    /// The wall-clock instant a realtime run that is at sample `next` would have
    /// started (so a resumed run keeps its pace); now for lockstep.
    pub(crate) fn origin(&self, period: Duration, next: u64) -> Instant {
        match *self {
            Clock::Realtime { speed } => Instant::now()
                .checked_sub(period.div_f64(speed) * u32::try_from(next).unwrap_or(u32::MAX))
                .unwrap_or_else(Instant::now),
            Clock::Lockstep { .. } => Instant::now(),
        }
    }

    /// Waits for sample `k`'s answers: every live agent's (lockstep) or the end
    /// of its slot after `origin` (realtime).
    pub(crate) async fn wait(
        &self,
        shared: &Shared,
        k: u64,
        origin: Instant,
        period: Duration,
        mut shutdown: Pin<&mut impl Future<Output = ()>>,
    ) -> Waited {
        match *self {
            Clock::Lockstep { deadline } => {
                let until = tokio::time::Instant::now() + deadline;
                loop {
                    if lock(&shared.intake).all_alive_answered() {
                        return Waited::Done;
                    }
                    tokio::select! {
                        () = shared.notify.notified() => {}
                        () = tokio::time::sleep_until(until) => return Waited::Done,
                        () = &mut shutdown => return Waited::Shutdown,
                    }
                }
            }
            Clock::Realtime { speed } => {
                let slot_end =
                    origin + period.div_f64(speed) * u32::try_from(k + 1).unwrap_or(u32::MAX);
                tokio::select! {
                    () = tokio::time::sleep_until(tokio::time::Instant::from_std(slot_end)) => Waited::Done,
                    () = &mut shutdown => Waited::Shutdown,
                }
            }
        }
    }
}

/// Waits up to `timeout` for all `n` agents to be alive.
pub(crate) async fn wait_for_agents(
    shared: &Shared,
    n: usize,
    timeout: Duration,
    mut shutdown: Pin<&mut impl Future<Output = ()>>,
) -> Waited {
    let until = tokio::time::Instant::now() + timeout;
    loop {
        let alive = lock(&shared.intake).alive_count();
        if alive == n {
            return Waited::Done;
        }
        tokio::select! {
            () = shared.notify.notified() => {}
            () = tokio::time::sleep_until(until) => {
                tracing::warn!("{alive} of {n} agents joined within {timeout:?}; starting without the others");
                return Waited::Done;
            }
            () = &mut shutdown => return Waited::Shutdown,
        }
    }
}
