//! The world as a Zenoh process (model.md §5): the one [`Stepper`] driven through
//! the Zenoh boundary by a [`Clock`]. Its rooms, a file each:
//!
//! - `declare`: spawn records, `world/state`, commands, `ctl/faults` and liveliness;
//! - `boundary`: Senses out, Cmds in, through the faults if any;
//! - `clock`: lockstep and realtime waits;
//! - `live`: poses and the frame, for whoever watches;
//! - [`state`]: the `world/state` answer and round-trip times;
//! - [`checkpoint`]: what a killed world resumes from.

mod boundary;
pub mod checkpoint;
mod clock;
mod declare;
mod live;
mod ros2;
mod shared;
pub mod state;

use crate::intake::CommandIntake;
use crate::record::Both;
use crate::record::{NullRecorder, Recorder};
use crate::stepper::Stepper;
use anyhow::Context;
use boundary::ZenohBoundary;
use checkpoint::{Checkpoint, NodeRecord, Slots};
pub use clock::Clock;
use clock::Waited;
use live::LivePublisher;
use ros2::Ros2World;
use scentswarm_model::scenario::Scenario;
use scentswarm_protocol::Phase;
use scentswarm_protocol::keys::RunName;
use scentswarm_records::RunMetrics;
use scentswarm_records::{RunDir, RunRecorder, rundir};
use shared::{Shared, lock};
use state::{RoundTrips, StateBoard};
use std::future::Future;
use std::path::PathBuf;
use std::pin::Pin;
use std::sync::Arc;
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};
use tokio::sync::Notify;

use crate::faulty::FaultyLinks;

/// What the world runs.
#[derive(Debug, Clone)]
pub struct WorldOptions {
    /// The run's name.
    pub run: RunName,
    /// The scenario.
    pub scenario: Scenario,
    /// Run directory.
    pub out: PathBuf,
    /// Clock.
    pub clock: Clock,
    /// How long to wait for every agent to appear before the first sample.
    pub join_timeout: Duration,
    /// Go on from this checkpoint of a killed run instead of starting afresh.
    pub resume: Option<Checkpoint>,
    /// Also be the ROS 2 node `scentswarm_world` on this domain.
    pub ros2: Option<u32>,
}

/// How a run ended.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// Every sample was taken.
    Complete(RunMetrics),
    /// Stopped early by the shutdown signal; records cover the samples taken.
    Interrupted(RunMetrics),
}

/// The world process's parts around the stepper.
struct Node {
    options: WorldOptions,
    scenario_toml: String,
    shared: Arc<Shared>,
    boundary: ZenohBoundary,
    live: LivePublisher,
    ros2: Option<Ros2World>,
    board: StateBoard,
    trips: RoundTrips,
    slots: Slots,
}

fn new_shared(o: &WorldOptions) -> Shared {
    let s = &o.scenario;
    let ids: Vec<u32> = s.vehicles.iter().map(|v| v.id.0).collect();
    let accept_late = matches!(o.clock, Clock::Realtime { .. });
    let mut intake = CommandIntake::new(o.run.clone(), &ids, s.params.v_max_m_s, accept_late);
    if !s.faults.is_empty() {
        intake.under_faults();
    }
    Shared {
        intake: Mutex::new(intake),
        notify: Notify::new(),
        state: Mutex::new(None),
        liveliness: Mutex::new(Vec::new()),
        fault_requests: AtomicU64::new(0),
        fault_refusal: Mutex::new(None),
        faults: Mutex::new(
            (!s.faults.is_empty())
                .then(|| FaultyLinks::new(s.faults.clone(), &ids, s.sample_period_s, s.seed)),
        ),
        fault_puts: Mutex::new(None),
        fault_profiles: AtomicU64::new(0),
    }
}

/// The stepper and the run's records: fresh, or as a checkpoint left them.
fn open_records(o: &mut WorldOptions, shared: &Shared) -> anyhow::Result<(Stepper, RunRecorder)> {
    let s = &o.scenario;
    let dir = || format!("cannot write the run directory {}", o.out.display());
    let Some(c) = o.resume.take() else {
        let recorder = RunRecorder::create(&o.out, s).with_context(dir)?;
        return Ok((Stepper::new(s), recorder));
    };
    anyhow::ensure!(
        c.stepper.world().ids().len() == s.vehicles.len(),
        "the checkpoint does not match the scenario"
    );
    lock(&shared.intake).restore(c.node.intake);
    *lock(&shared.faults) = c.node.faults;
    shared
        .fault_profiles
        .store(c.node.fault_profiles, Ordering::Relaxed);
    let recorder = RunRecorder::resume(&o.out, c.csv_len, c.events_len).with_context(dir)?;
    Ok((c.stepper, recorder))
}

/// Runs the world until the scenario's end or `shutdown`.
pub async fn run(
    mut options: WorldOptions,
    session: zenoh::Session,
    shutdown: impl Future<Output = ()>,
) -> anyhow::Result<Outcome> {
    tokio::pin!(shutdown);
    let resumed = options.resume.is_some();
    let shared = Arc::new(new_shared(&options));
    let (mut stepper, mut recorder) = open_records(&mut options, &shared)?;
    let (run, s) = (&options.run, &options.scenario);
    let _declared = declare::declare(&session, run, s, &shared).await?;
    let mut node = Node {
        scenario_toml: scentswarm_model::scenario::file::to_toml(s),
        boundary: ZenohBoundary::new(&session, run, s, Arc::clone(&shared)).await?,
        live: LivePublisher::new(&session, run, s, Arc::clone(&shared)).await?,
        ros2: match options.ros2 {
            Some(domain) => Some(Ros2World::new(&session, domain, s).await?),
            None => None,
        },
        board: StateBoard::new(
            run.to_string(),
            s,
            options.clock.kind(),
            stepper.last_tick(),
        ),
        trips: RoundTrips::new(),
        slots: Slots::open(&options.out, resumed)?,
        shared,
        options,
    };
    node.publish_state(&stepper, Phase::Waiting)?;
    let n = node.options.scenario.vehicles.len();
    let joined = clock::wait_for_agents(
        &node.shared,
        n,
        node.options.join_timeout,
        shutdown.as_mut(),
    )
    .await;
    let interrupted = joined == Waited::Shutdown || {
        tracing::info!(
            "run {}: {} samples of {n} vehicles, {} clock",
            node.options.run,
            stepper.last_tick() + 1,
            node.options.clock.kind().name()
        );
        stepper.start(&mut recorder, resumed)?;
        node.sample_loop(&mut stepper, &mut recorder, shutdown.as_mut())
            .await?
    };
    let (shared, key) = (
        Arc::clone(&node.shared),
        scentswarm_protocol::keys::world_state(&node.options.run),
    );
    let outcome = node.finish(stepper, recorder, interrupted)?;
    // The last word, for those who cannot ask once the world is gone (a
    // host's agents): the final state, put once on its key.
    let last = lock(&shared.state).as_ref().map(|a| a.full.clone());
    if let Some(json) = last
        && let Err(e) = session.put(&key, json).await
    {
        tracing::warn!("put the final {key}: {e}");
    }
    Ok(outcome)
}

impl Node {
    fn publish_state(&mut self, stepper: &Stepper, phase: Phase) -> anyhow::Result<()> {
        let trips = &self.trips;
        self.board
            .publish(&self.shared, stepper.world(), phase, || trips.timing())
    }

    /// Takes samples until the last or `shutdown`; true if interrupted.
    async fn sample_loop(
        &mut self,
        stepper: &mut Stepper,
        recorder: &mut RunRecorder,
        mut shutdown: Pin<&mut impl Future<Output = ()>>,
    ) -> anyhow::Result<bool> {
        let (clock, period) = (
            self.options.clock,
            Duration::from_secs_f64(self.options.scenario.sample_period_s),
        );
        let origin = clock.origin(period, stepper.next_tick());
        self.trips.start();
        while !stepper.is_done() {
            let tick_start = Instant::now();
            let k = stepper.sense(&mut self.boundary);
            let waited = clock
                .wait(&self.shared, k, origin, period, shutdown.as_mut())
                .await;
            if waited == Waited::Shutdown {
                return Ok(true);
            }
            if let Clock::Lockstep { .. } = clock {
                self.trips.record(tick_start.elapsed());
            }
            self.trips.count_tick();
            let mut off = NullRecorder;
            let ros2: &mut dyn Recorder = match self.ros2.as_mut() {
                Some(r) => r,
                None => &mut off,
            };
            stepper.finish(
                &mut self.boundary,
                &mut Both(recorder, &mut Both(&mut self.live, ros2)),
            )?;
            if !stepper.is_done() {
                self.checkpoint(stepper, recorder)?;
            }
            self.publish_state(stepper, Phase::Running)?;
        }
        Ok(false)
    }

    /// Flushes the records and writes the checkpoint of the sample just taken.
    fn checkpoint(&mut self, stepper: &Stepper, recorder: &mut RunRecorder) -> anyhow::Result<()> {
        let (csv_len, events_len) = recorder.flush()?;
        let faults = lock(&self.shared.faults);
        let intake = lock(&self.shared.intake);
        Checkpoint {
            run: self.options.run.as_str(),
            scenario_toml: self.scenario_toml.as_str(),
            stepper,
            node: NodeRecord {
                intake: &intake.record,
                faults: &*faults,
                fault_profiles: self.shared.fault_profiles.load(Ordering::Relaxed),
            },
            csv_len,
            events_len,
        }
        .write(&mut self.slots)
    }

    /// Ends the records: the last event, metrics, pictures and timing.json.
    fn finish(
        mut self,
        stepper: Stepper,
        mut recorder: RunRecorder,
        interrupted: bool,
    ) -> anyhow::Result<Outcome> {
        self.publish_state(&stepper, Phase::Finished)?;
        rundir::write_json(
            &RunDir::new(&self.options.out).timing(),
            &self.trips.timing(),
        )?;
        let mut left = Vec::new();
        self.boundary
            .liveliness_events(stepper.world().time_s(), &mut left);
        for e in &left {
            crate::record::Recorder::event(&mut recorder, e)?;
        }
        let metrics = stepper.end(&mut recorder, interrupted)?;
        let s = &self.options.scenario;
        let title = format!("{} — seed {} (distributed)", s.name, s.seed);
        recorder.finish(&metrics, &title, s.goal)?;
        Ok(if interrupted {
            Outcome::Interrupted(metrics)
        } else {
            Outcome::Complete(metrics)
        })
    }
}
