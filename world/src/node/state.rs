//! The world's state on `swarm/{run}/world/state` ([`WorldState`]), rebuilt at
//! most every `STATE_REFRESH` (and on every phase change) rather than every
//! tick: queries come a few times a second at most. Lockstep round trips go
//! into a histogram, so the state's percentiles cost the same on the millionth
//! tick as on the first.

use super::live::pose_report;
use super::shared::{Shared, StateAnswers, lock};
use crate::engine::World;
use hdrhistogram::Histogram;
use scentswarm_model::scenario::Scenario;
use scentswarm_protocol::{ClockKind, Phase, Scene, Timing, VehicleReport, WorldState};
use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

/// Longest age of the `world/state` answer while a run is going, wall time.
pub(crate) const STATE_REFRESH: Duration = Duration::from_millis(100);

/// p-th percentile (0–100) of a sorted sample, by nearest rank.
pub fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    let rank = ((p / 100.0) * sorted.len() as f64).ceil() as usize;
    sorted[rank.clamp(1, sorted.len()) - 1]
}

/// Round trips of this world process (a resumed world measures its own).
#[derive(Debug)]
pub(crate) struct RoundTrips {
    /// Microseconds, 1 µs to 1 h, three significant digits.
    micros: Histogram<u64>,
    started: Instant,
    /// This process's CPU time when the samples began, s.
    cpu_at_start: Option<f64>,
    ticks: u64,
    first_tick_unix_ms: Option<u64>,
}

impl RoundTrips {
    pub(crate) fn new() -> Self {
        Self {
            // 1 µs .. 1 h at 3 significant digits: the bounds are valid constants.
            micros: Histogram::new_with_bounds(1, 3_600_000_000, 3)
                .unwrap_or_else(|_| unreachable!("valid histogram bounds")),
            started: Instant::now(),
            cpu_at_start: None,
            ticks: 0,
            first_tick_unix_ms: None,
        }
    }

    /// The samples begin now (ticks per second count from here, not from
    /// before the agents joined).
    pub(crate) fn start(&mut self) {
        self.started = Instant::now();
        self.cpu_at_start = own_cpu_s();
        self.ticks = 0;
    }

    /// A lockstep tick took `d` from publishing its Senses to its last answer.
    pub(crate) fn record(&mut self, d: Duration) {
        let us = u64::try_from(d.as_micros()).unwrap_or(u64::MAX);
        self.micros.saturating_record(us.max(1));
    }

    /// A sample was taken (lockstep or realtime).
    pub(crate) fn count_tick(&mut self) {
        self.ticks += 1;
        if self.first_tick_unix_ms.is_none() {
            self.first_tick_unix_ms = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .ok()
                .and_then(|d| u64::try_from(d.as_millis()).ok());
        }
    }

    /// The figures so far.
    pub(crate) fn timing(&self) -> Timing {
        let ms = |q: f64| {
            if self.micros.is_empty() {
                0.0
            } else {
                self.micros.value_at_quantile(q) as f64 / 1e3
            }
        };
        let elapsed = self.started.elapsed().as_secs_f64();
        Timing {
            ticks: self.ticks,
            p50_ms: ms(0.5),
            p99_ms: ms(0.99),
            ticks_per_s: if elapsed > 0.0 {
                self.ticks as f64 / elapsed
            } else {
                0.0
            },
            first_tick_unix_ms: self.first_tick_unix_ms,
            cpu_us_per_tick: match (self.cpu_at_start, own_cpu_s()) {
                (Some(a), Some(b)) if self.ticks > 0 => Some((b - a) * 1e6 / self.ticks as f64),
                _ => None,
            },
        }
    }
}

/// CPU time this process has used so far, all its threads (those that have
/// ended too), s.
pub fn own_cpu_s() -> Option<f64> {
    use nix::sys::resource::{UsageWho, getrusage};
    let u = getrusage(UsageWho::RUSAGE_SELF).ok()?;
    let s = |t: nix::sys::time::TimeVal| t.tv_sec() as f64 + t.tv_usec() as f64 * 1e-6;
    Some(s(u.user_time()) + s(u.system_time()))
}

/// Builds and stores the state answer.
#[derive(Debug)]
pub(crate) struct StateBoard {
    pub(crate) run: String,
    pub(crate) scenario: String,
    pub(crate) scene: Scene,
    pub(crate) clock: ClockKind,
    pub(crate) last_tick: u64,
    last: Option<(Instant, Phase)>,
}

impl StateBoard {
    pub(crate) fn new(run: String, scenario: &Scenario, clock: ClockKind, last_tick: u64) -> Self {
        Self {
            run,
            scenario: scenario.name.clone(),
            scene: Scene::of(scenario),
            clock,
            last_tick,
            last: None,
        }
    }

    /// Rebuilds the answer, unless it is younger than `STATE_REFRESH` and of the same phase.
    pub(crate) fn publish(
        &mut self,
        shared: &Shared,
        world: &World,
        phase: Phase,
        timing: impl FnOnce() -> Timing,
    ) -> anyhow::Result<()> {
        if let Some((at, was)) = self.last
            && was == phase
            && at.elapsed() < STATE_REFRESH
        {
            return Ok(());
        }
        self.last = Some((Instant::now(), phase));
        let answers = StateAnswers::of(self.build(shared, world, phase, timing()))?;
        *lock(&shared.state) = Some(Arc::new(answers));
        Ok(())
    }

    fn build(&self, shared: &Shared, world: &World, phase: Phase, timing: Timing) -> WorldState {
        let faults = lock(&shared.faults);
        let intake = lock(&shared.intake);
        let ids: Vec<u32> = world.ids().iter().map(|id| id.0).collect();
        WorldState {
            run: self.run.clone(),
            scenario: self.scenario.clone(),
            scene: self.scene.clone(),
            clock: self.clock,
            tick: world.tick(),
            last_tick: self.last_tick,
            t: world.time_s(),
            phase,
            agents_alive: intake.alive_count(),
            metrics: world.metrics().finish(&ids).summary,
            faults: faults
                .as_ref()
                .map(|f| f.list(world.tick()))
                .unwrap_or_default(),
            fault_counters: faults.as_ref().map(|f| f.counters()),
            unknown_commands: intake.record.unknown,
            fault_requests_rejected: shared.fault_requests.load(Ordering::Relaxed),
            fault_request_refused: lock(&shared.fault_refusal).clone(),
            timing,
            vehicles: (0..ids.len())
                .map(|i| {
                    let mut link = intake.record.counters[i];
                    (link.cmd_lost, link.stale_stops) = world.metrics().command_losses(i);
                    VehicleReport {
                        pose: pose_report(world, i),
                        u1: world.held()[i].left,
                        u2: world.held()[i].right,
                        alive: intake.is_alive(i),
                        stale: world.is_stale(i),
                        link,
                    }
                })
                .collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_rank() {
        let xs: Vec<f64> = (1..=100).map(f64::from).collect();
        assert_eq!(percentile(&xs, 50.0), 50.0);
        assert_eq!(percentile(&xs, 99.0), 99.0);
        assert_eq!(percentile(&[3.0], 99.0), 3.0);
        assert_eq!(percentile(&[], 50.0), 0.0);
    }

    #[test]
    fn round_trips_give_their_percentiles() {
        let mut r = RoundTrips::new();
        for ms in 1..=100u64 {
            r.record(Duration::from_millis(ms));
            r.count_tick();
        }
        let t = r.timing();
        assert_eq!(t.ticks, 100);
        assert!((t.p50_ms - 50.0).abs() < 0.1, "{}", t.p50_ms);
        assert!((t.p99_ms - 99.0).abs() < 0.1, "{}", t.p99_ms);
    }

    #[test]
    fn realtime_samples_are_counted_though_they_have_no_round_trip() {
        let mut r = RoundTrips::new();
        r.start();
        for _ in 0..41 {
            r.count_tick();
        }
        let t = r.timing();
        assert_eq!(t.ticks, 41, "a realtime run of 41 samples took 41 ticks");
        assert!(t.p50_ms == 0.0 && t.p99_ms == 0.0, "{t:?}");
    }
}
