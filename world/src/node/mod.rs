//! The world as a Zenoh process (spec §5): serves spawn records, publishes each
//! vehicle's Sense every sample, takes Cmds, applies the zero-order hold and the
//! `cmd_timeout` failsafe, publishes poses, answers `world/state`, watches the
//! agents' liveliness, and records the run like `scentswarm sim`.
//!
//! The physics is [`crate::World`]'s; this module is only the adapter to the network.

pub mod boundary;
pub mod checkpoint;
pub mod inbox;
pub mod router;
pub mod state;

use crate::engine::{Event, LinkLoss, World};
use crate::metrics::RunMetrics;
use crate::record::{Recorder, RunRecorder};
use anyhow::Context;
use boundary::{NodeFaults, Outgoing};
use inbox::{Inbox, Verdict};
use scentswarm_common::WheelSpeeds;
use scentswarm_common::faults::FaultSpec;
use scentswarm_common::keys::{self, RunName};
use scentswarm_common::scenario::{Scenario, VehicleId};
use scentswarm_common::spawn::SpawnRecord;
use scentswarm_common::wire::{self, Sense, WIRE_VERSION};
use state::{PoseJson, Timing, VehicleJson, WorldStateJson, percentile};
use std::future::Future;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tokio::sync::Notify;
use zenoh::Wait;
use zenoh::bytes::Encoding;
use zenoh::sample::SampleKind;

/// Longest age of the `world/state` answer while a run is going, wall time.
pub const STATE_REFRESH: Duration = Duration::from_millis(100);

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

impl Clock {
    fn name(&self) -> &'static str {
        match self {
            Clock::Lockstep { .. } => "lockstep",
            Clock::Realtime { .. } => "realtime",
        }
    }
}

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
    pub resume: Option<checkpoint::Checkpoint>,
}

/// How a run ended.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// Every sample was taken.
    Complete(RunMetrics),
    /// Stopped early by the shutdown signal; records cover the samples taken.
    Interrupted(RunMetrics),
}

/// What the callbacks share with the loop.
struct Shared {
    inbox: Mutex<Inbox>,
    notify: Notify,
    state: Mutex<Option<Vec<u8>>>,
    liveliness: Mutex<Vec<(VehicleId, bool)>>,
    fault_requests: AtomicU64,
    /// The faults in force (locked before `inbox` wherever both are held).
    faults: Mutex<Option<NodeFaults>>,
    /// A fault list put on `ctl/faults`, installed at the next sample.
    fault_puts: Mutex<Option<Vec<FaultSpec>>>,
    fault_profiles: AtomicU64,
}

/// The body of a put on `ctl/faults`: the whole list of faults, times in
/// simulated seconds from the run's start.
#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct FaultProfile {
    faults: Vec<FaultSpec>,
}

/// A put on `ctl/faults`, checked against the run's vehicles.
fn parse_profile(bytes: &[u8], ids: &[u32]) -> Result<Vec<FaultSpec>, String> {
    let p: FaultProfile =
        serde_json::from_slice(bytes).map_err(|e| format!("not a fault list: {e}"))?;
    for (n, f) in p.faults.iter().enumerate() {
        f.validate(ids)
            .map_err(|(field, m)| format!("faults[{n}].{field}: {m}"))?;
    }
    Ok(p.faults)
}

fn lock<T>(m: &Mutex<T>) -> anyhow::Result<std::sync::MutexGuard<'_, T>> {
    m.lock()
        .map_err(|_| anyhow::anyhow!("a Zenoh callback panicked while holding the world's state"))
}

/// Runs the world until the scenario's end or `shutdown`.
pub async fn run(
    o: WorldOptions,
    session: zenoh::Session,
    shutdown: impl Future<Output = ()>,
) -> anyhow::Result<Outcome> {
    tokio::pin!(shutdown);
    let s = &o.scenario;
    let run = &o.run;
    let ids: Vec<u32> = s.vehicles.iter().map(|v| v.id.0).collect();
    let accept_late = matches!(o.clock, Clock::Realtime { .. });
    let shared = Arc::new(Shared {
        inbox: Mutex::new(Inbox::new(
            run.clone(),
            &ids,
            s.params.v_max_m_s,
            accept_late,
        )),
        notify: Notify::new(),
        state: Mutex::new(None),
        liveliness: Mutex::new(Vec::new()),
        fault_requests: AtomicU64::new(0),
        faults: Mutex::new(
            (!s.faults.is_empty())
                .then(|| NodeFaults::new(s.faults.clone(), &ids, s.sample_period_s, s.seed)),
        ),
        fault_puts: Mutex::new(None),
        fault_profiles: AtomicU64::new(0),
    });
    if !s.faults.is_empty() {
        lock(&shared.inbox)?.under_faults();
    }
    let mut recorder = match &o.resume {
        None => RunRecorder::create(&o.out, s),
        Some(c) => RunRecorder::resume(&o.out, c.csv_len, c.events_len, c.paths.clone()),
    }
    .with_context(|| format!("cannot write the run directory {}", o.out.display()))?;
    let scenario_toml = scentswarm_common::scenario::file::to_toml(s);
    let z = |what: String| move |e: zenoh::Error| anyhow::anyhow!("{what}: {e}");

    // Spawn records, for exact keys and wildcards alike (each reply on its own key).
    let spawn_records: Vec<(String, Vec<u8>)> = s
        .vehicles
        .iter()
        .filter_map(|v| SpawnRecord::of(s, v.id))
        .map(|r| {
            (
                keys::world_spawn(run, r.id),
                serde_json::to_vec(&r).unwrap_or_default(),
            )
        })
        .collect();
    let _spawn = session
        .declare_queryable(keys::world_spawn_all(run))
        .callback(move |query| {
            for (key, json) in &spawn_records {
                let Ok(ke) = zenoh::key_expr::KeyExpr::new(key.as_str()) else {
                    continue;
                };
                if query.key_expr().intersects(&ke) {
                    let _ = query
                        .reply(key, json.clone())
                        .encoding(Encoding::APPLICATION_JSON)
                        .wait();
                }
            }
        })
        .await
        .map_err(z("declare the spawn queryable".into()))?;

    let state_key = keys::world_state(run);
    let sh = Arc::clone(&shared);
    let reply_key = state_key.clone();
    let _state = session
        .declare_queryable(&state_key)
        .callback(move |query| {
            let json = sh.state.lock().ok().and_then(|s| s.clone());
            if let Some(json) = json {
                let _ = query
                    .reply(&reply_key, json)
                    .encoding(Encoding::APPLICATION_JSON)
                    .wait();
            }
        })
        .await
        .map_err(z(format!("declare {state_key}")))?;

    let sh = Arc::clone(&shared);
    let cmd_run = run.clone();
    let period_s = s.sample_period_s;
    let _commands = session
        .declare_subscriber(keys::cmd_all(run))
        .callback(move |sample| {
            let payload = sample.payload().to_bytes();
            let key = sample.key_expr().as_str();
            let (Ok(mut faults), Ok(mut inbox)) = (sh.faults.lock(), sh.inbox.lock()) else {
                return;
            };
            let target = keys::id_of(key, &cmd_run, "cmd").and_then(|id| inbox.index(id.0));
            match (faults.as_mut(), target) {
                (Some(nf), Some(i)) => {
                    let tick = inbox.tick();
                    let arrival = nf.cmd(i, tick, tick as f64 * period_s, &payload);
                    for p in &arrival.offer {
                        inbox.offer(key, p);
                    }
                    if arrival.answered {
                        inbox.mark_answered(i);
                    }
                    if inbox.all_alive_answered() {
                        sh.notify.notify_one();
                    }
                }
                _ => {
                    let verdict = inbox.offer(key, &payload);
                    if verdict == Verdict::Fresh && inbox.all_alive_answered() {
                        sh.notify.notify_one();
                    }
                }
            }
        })
        .await
        .map_err(z("subscribe to commands".into()))?;

    // ctl/faults: a put sets the whole fault list (installed at the next
    // sample); a bad one is refused, logged and counted. A get reads it.
    let sh = Arc::clone(&shared);
    let fault_ids = ids.clone();
    let _fault_puts = session
        .declare_subscriber(keys::ctl_faults(run))
        .callback(
            move |sample| match parse_profile(&sample.payload().to_bytes(), &fault_ids) {
                Ok(list) => {
                    if let Ok(mut p) = sh.fault_puts.lock() {
                        *p = Some(list);
                    }
                }
                Err(why) => {
                    sh.fault_requests.fetch_add(1, Ordering::Relaxed);
                    tracing::warn!("{}: refused: {why}", sample.key_expr());
                }
            },
        )
        .await
        .map_err(z("subscribe to ctl/faults".into()))?;
    let faults_key = keys::ctl_faults(run);
    let reply_key = faults_key.clone();
    let sh = Arc::clone(&shared);
    let _fault_gets = session
        .declare_queryable(&faults_key)
        .callback(move |query| {
            let json = sh.faults.lock().ok().map(|f| {
                let tick = sh.inbox.lock().map_or(0, |i| i.tick());
                let list = f.as_ref().map(|nf| nf.list(tick)).unwrap_or_default();
                serde_json::json!({ "tick": tick, "faults": list })
            });
            if let Some(json) = json {
                let _ = query
                    .reply(&reply_key, json.to_string())
                    .encoding(Encoding::APPLICATION_JSON)
                    .wait();
            }
        })
        .await
        .map_err(z(format!("declare {faults_key}")))?;

    let sh = Arc::clone(&shared);
    let alive_run = run.clone();
    let _alive = session
        .liveliness()
        .declare_subscriber(keys::alive_all(run))
        .history(true)
        .callback(move |sample| {
            let Some(id) = keys::id_of(sample.key_expr().as_str(), &alive_run, "alive") else {
                return;
            };
            let up = sample.kind() == SampleKind::Put;
            if let Ok(mut inbox) = sh.inbox.lock()
                && let Some(i) = inbox.index(id.0)
            {
                inbox.set_alive(i, up);
                if let Ok(mut l) = sh.liveliness.lock() {
                    l.push((id, up));
                }
            }
            sh.notify.notify_one();
        })
        .await
        .map_err(z("watch liveliness".into()))?;

    let mut sense_pubs = Vec::with_capacity(ids.len());
    let mut pose_pubs = Vec::with_capacity(ids.len());
    for v in &s.vehicles {
        sense_pubs.push(
            session
                .declare_publisher(keys::sense(run, v.id))
                .await
                .map_err(z("declare a Sense publisher".into()))?,
        );
        let publisher = session
            .declare_publisher(keys::world_pose(run, v.id))
            .encoding(Encoding::APPLICATION_JSON)
            .await
            .map_err(z("declare a pose publisher".into()))?;
        // Poses are built and routed only while someone subscribes to them: with
        // 500 vehicles that is a third of the router's work per tick saved.
        let watched = Arc::new(AtomicBool::new(false));
        let w = Arc::clone(&watched);
        publisher
            .matching_listener()
            .callback(move |m| w.store(m.matching(), Ordering::Relaxed))
            .background()
            .await
            .map_err(z("watch pose subscribers".into()))?;
        pose_pubs.push((publisher, watched));
    }

    let mut world = World::new(s);
    let samples = s.sample_count();
    let mut stale = vec![false; ids.len()];
    let mut missing = vec![0u32; ids.len()];
    let mut sense_late = vec![false; ids.len()];
    let mut rtts: Vec<f64> = Vec::new();
    let mut first_tick = 0;
    if let Some(c) = o.resume.clone() {
        anyhow::ensure!(
            c.world.ids().len() == ids.len() && c.stale.len() == ids.len(),
            "the checkpoint does not match the scenario"
        );
        world = c.world;
        stale = c.stale;
        missing = c.missing;
        rtts = c.rtts;
        first_tick = c.next_tick;
        lock(&shared.inbox)?.restore(c.inbox);
        *lock(&shared.faults)? = c.faults;
        shared
            .fault_profiles
            .store(c.fault_profiles, Ordering::Relaxed);
    }
    // The JSON state is rebuilt at most every STATE_REFRESH (and on every phase
    // change), not every tick: queries come a few times a second at most.
    let mut last_state: Option<(Instant, &'static str)> = None;
    let mut publish_state = |world: &World,
                             phase: &'static str,
                             stale: &[bool],
                             rtts: &[f64],
                             started: Instant|
     -> anyhow::Result<()> {
        if let Some((at, was)) = last_state
            && was == phase
            && at.elapsed() < STATE_REFRESH
        {
            return Ok(());
        }
        last_state = Some((Instant::now(), phase));
        let (fault_list, fault_counters) = match lock(&shared.faults)?.as_ref() {
            Some(nf) => (nf.list(world.tick()), Some(nf.counters())),
            None => (Vec::new(), None),
        };
        let inbox = lock(&shared.inbox)?;
        let st = WorldStateJson {
            run: run.to_string(),
            scenario: s.name.clone(),
            clock: o.clock.name().into(),
            tick: world.tick(),
            last_tick: samples,
            t: world.time_s(),
            phase,
            agents_alive: inbox.alive_count(),
            metrics: world.metrics().finish(&ids).summary,
            faults: fault_list,
            fault_counters,
            unknown_commands: inbox.unknown,
            fault_requests_rejected: shared.fault_requests.load(Ordering::Relaxed),
            timing: timing(rtts, started, world.tick()),
            vehicles: (0..ids.len())
                .map(|i| VehicleJson {
                    pose: pose_json(world, i),
                    u1: world.held()[i].left,
                    u2: world.held()[i].right,
                    alive: inbox.is_alive(i),
                    stale: stale[i],
                    link: inbox.counters[i],
                })
                .collect(),
        };
        drop(inbox);
        *lock(&shared.state)? = Some(serde_json::to_vec(&st)?);
        Ok(())
    };

    // Wait for the agents.
    let started = Instant::now();
    publish_state(&world, "waiting", &stale, &rtts, started)?;
    let join_deadline = tokio::time::Instant::now() + o.join_timeout;
    loop {
        let alive = lock(&shared.inbox)?.alive_count();
        if alive == ids.len() {
            break;
        }
        tokio::select! {
            () = shared.notify.notified() => {}
            () = tokio::time::sleep_until(join_deadline) => {
                tracing::warn!("{alive} of {} agents joined within {:?}; starting without the others", ids.len(), o.join_timeout);
                break;
            }
            () = &mut shutdown => {
                let m = finish(recorder, &world, &ids, s, true)?;
                return Ok(Outcome::Interrupted(m));
            }
        }
    }
    tracing::info!(
        "run {run}: {} samples of {} vehicles, {} clock",
        samples + 1,
        ids.len(),
        o.clock.name()
    );
    if o.resume.is_some() {
        recorder.event(&Event::RunResumed {
            t: world.time_s(),
            tick: first_tick,
        })?;
    } else {
        recorder.event(&Event::RunStarted {
            t: 0.0,
            scenario: s.name.clone(),
            seed: s.seed,
            vehicles: ids.len(),
        })?;
    }

    let period = Duration::from_secs_f64(s.sample_period_s);
    // A resumed realtime run keeps its pace from the sample it resumes at.
    let started = match o.clock {
        Clock::Realtime { speed } => Instant::now()
            .checked_sub(period.div_f64(speed) * u32::try_from(first_tick).unwrap_or(u32::MAX))
            .unwrap_or_else(Instant::now),
        Clock::Lockstep { .. } => Instant::now(),
    };
    let mut interrupted = false;
    for k in first_tick..=samples {
        drain_liveliness(&shared, &world, &mut recorder)?;
        lock(&shared.inbox)?.begin_tick(k);
        world.sense();
        let t = world.time_s();
        let tick_start = Instant::now();
        {
            let pending = lock(&shared.fault_puts)?.take();
            let mut faults = lock(&shared.faults)?;
            let mut inbox = lock(&shared.inbox)?;
            if let Some(list) = pending {
                let epoch = shared.fault_profiles.fetch_add(1, Ordering::Relaxed) + 1;
                tracing::info!("ctl/faults: {} faults from t = {t} s", list.len());
                match faults.as_mut() {
                    Some(nf) => nf.replace(list, s.sample_period_s, epoch),
                    None => {
                        *faults = Some(NodeFaults::new(
                            list,
                            &ids,
                            s.sample_period_s,
                            s.seed ^ epoch,
                        ));
                    }
                }
                inbox.under_faults();
            }
            if let Some(nf) = faults.as_mut() {
                nf.begin_tick(k, t);
                for (i, &id) in ids.iter().enumerate() {
                    for p in nf.due_cmds(i, k) {
                        inbox.offer(&keys::cmd(run, VehicleId(id)), &p);
                    }
                }
            }
            for (i, m) in world.measurements().iter().enumerate() {
                let msg = Sense {
                    version: WIRE_VERSION,
                    id: ids[i],
                    tick: k,
                    t,
                    goal_bearing: m.goal_bearing,
                    contact: m.contact.map(|c| (c.range_m, c.bearing)),
                };
                let encoded = wire::encode(&msg);
                let out = match faults.as_mut() {
                    Some(nf) => nf.sense(i, k, t, encoded),
                    None => Outgoing {
                        publish: vec![encoded],
                        answers: 1,
                        on_time: true,
                    },
                };
                inbox.set_expected(i, out.answers);
                sense_late[i] = !out.on_time;
                for p in out.publish {
                    inbox.counters[i].sense_sent += 1;
                    drop_err(sense_pubs[i].put(p).wait());
                }
            }
        }
        // Collect the answers.
        match o.clock {
            Clock::Lockstep { deadline } => {
                let until = tokio::time::Instant::now() + deadline;
                loop {
                    if lock(&shared.inbox)?.all_alive_answered() {
                        break;
                    }
                    tokio::select! {
                        () = shared.notify.notified() => {}
                        () = tokio::time::sleep_until(until) => break,
                        () = &mut shutdown => { interrupted = true; break; }
                    }
                }
                rtts.push(tick_start.elapsed().as_secs_f64() * 1e3);
            }
            Clock::Realtime { speed } => {
                let slot_end =
                    started + period.div_f64(speed) * u32::try_from(k + 1).unwrap_or(u32::MAX);
                tokio::select! {
                    () = tokio::time::sleep_until(tokio::time::Instant::from_std(slot_end)) => {}
                    () = &mut shutdown => interrupted = true,
                }
            }
        }
        if interrupted {
            break;
        }
        // Apply the hold and the failsafe.
        let (commands, alive): (Vec<Option<WheelSpeeds>>, Vec<bool>) = {
            let mut inbox = lock(&shared.inbox)?;
            let c = inbox.take();
            let a = (0..ids.len()).map(|i| inbox.is_alive(i)).collect();
            (c, a)
        };
        let mut events = match lock(&shared.faults)?.as_mut() {
            Some(nf) => nf.take_events(),
            None => Vec::new(),
        };
        for i in 0..ids.len() {
            let mut loss = LinkLoss {
                sample: !alive[i] || sense_late[i],
                command: false,
            };
            let mut stopped_now = false;
            match commands[i] {
                Some(u) => {
                    missing[i] = 0;
                    if stale[i] {
                        stale[i] = false;
                        events.push(Event::Resumed {
                            t,
                            id: VehicleId(ids[i]),
                        });
                    }
                    world.hold(i, u);
                }
                None => {
                    loss.command = true;
                    missing[i] += 1;
                    if missing[i] >= s.cmd_timeout_samples && !stale[i] {
                        stale[i] = true;
                        stopped_now = true;
                        world.hold(i, WheelSpeeds::STOP);
                        events.push(Event::StaleStop {
                            t,
                            id: VehicleId(ids[i]),
                        });
                    }
                }
            }
            if loss.sample || loss.command {
                let mut inbox = lock(&shared.inbox)?;
                inbox.counters[i].cmd_lost += u64::from(loss.command);
                inbox.counters[i].stale_stops += u64::from(stopped_now);
                drop(inbox);
                world.mark_lost(i, loss, stopped_now);
            }
        }
        for e in &events {
            recorder.event(e)?;
        }
        recorder.sample(&world)?;
        for (i, (p, watched)) in pose_pubs.iter().enumerate() {
            if watched.load(Ordering::Relaxed) {
                drop_err(p.put(serde_json::to_vec(&pose_json(&world, i))?).wait());
            }
        }
        if k < samples {
            let mut physics_events = Vec::new();
            world.advance(&mut |e| physics_events.push(e));
            for e in &physics_events {
                recorder.event(e)?;
            }
            let (csv_len, events_len) = recorder.flush()?;
            let inbox = lock(&shared.inbox)?.snapshot();
            let faults = lock(&shared.faults)?;
            checkpoint::CheckpointRef {
                run: run.as_str(),
                scenario_toml: &scenario_toml,
                next_tick: k + 1,
                world: &world,
                stale: &stale,
                missing: &missing,
                inbox: &inbox,
                faults: faults.as_ref(),
                fault_profiles: shared.fault_profiles.load(Ordering::Relaxed),
                rtts: &rtts,
                paths: &recorder.paths,
                csv_len,
                events_len,
            }
            .write(&o.out)?;
        }
        publish_state(&world, "running", &stale, &rtts, started)?;
    }
    drain_liveliness(&shared, &world, &mut recorder)?;
    publish_state(&world, "finished", &stale, &rtts, started)?;
    write_timing(&o.out, &rtts, started, world.tick())?;
    let metrics = finish(recorder, &world, &ids, s, interrupted)?;
    Ok(if interrupted {
        Outcome::Interrupted(metrics)
    } else {
        Outcome::Complete(metrics)
    })
}

fn drop_err(r: zenoh::Result<()>) {
    if let Err(e) = r {
        tracing::warn!("publish: {e}");
    }
}

fn pose_json(world: &World, i: usize) -> PoseJson {
    let pose = world.poses()[i];
    let p = world.points()[i];
    PoseJson {
        id: world.ids()[i].0,
        tick: world.tick(),
        t: world.time_s(),
        x_c: pose.x_c,
        y_c: pose.y_c,
        theta: pose.theta,
        x_p: p.x,
        y_p: p.y,
    }
}

fn drain_liveliness(
    shared: &Shared,
    world: &World,
    recorder: &mut RunRecorder,
) -> anyhow::Result<()> {
    let changes: Vec<(VehicleId, bool)> = std::mem::take(&mut *lock(&shared.liveliness)?);
    for (id, up) in changes {
        let t = world.time_s();
        let e = if up {
            Event::AgentJoined { t, id }
        } else {
            Event::AgentLeft { t, id }
        };
        tracing::info!("{e:?}");
        recorder.event(&e)?;
    }
    Ok(())
}

/// Round-trip percentiles so far and ticks per second of wall time since `started`.
fn timing(rtts: &[f64], started: Instant, ticks: u64) -> Timing {
    let mut sorted = rtts.to_vec();
    sorted.sort_by(f64::total_cmp);
    let elapsed = started.elapsed().as_secs_f64();
    Timing {
        ticks: rtts.len() as u64,
        p50_ms: percentile(&sorted, 50.0),
        p99_ms: percentile(&sorted, 99.0),
        ticks_per_s: if elapsed > 0.0 {
            ticks as f64 / elapsed
        } else {
            0.0
        },
    }
}

fn write_timing(
    out: &std::path::Path,
    rtts: &[f64],
    started: Instant,
    ticks: u64,
) -> anyhow::Result<()> {
    let t = timing(rtts, started, ticks);
    let path = out.join("timing.json");
    std::fs::write(&path, serde_json::to_string_pretty(&t)? + "\n")
        .with_context(|| format!("cannot write {}", path.display()))
}

fn finish(
    mut recorder: RunRecorder,
    world: &World,
    ids: &[u32],
    s: &Scenario,
    interrupted: bool,
) -> anyhow::Result<RunMetrics> {
    let t = world.time_s();
    if interrupted {
        recorder.event(&Event::RunInterrupted { t })?;
    } else {
        recorder.event(&Event::RunFinished {
            t,
            samples: world.tick() + 1,
        })?;
    }
    let metrics = world.metrics().finish(ids);
    let title = format!("{} — seed {} (distributed)", s.name, s.seed);
    recorder.finish(&metrics, &title, s.goal)?;
    Ok(metrics)
}
