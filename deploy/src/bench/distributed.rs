//! `scentswarm bench distributed`: lockstep tick round trips of the real swarm
//! (a `world` process and N `agent` processes) against a bare Zenoh echo with the
//! same topology, measured in the same run, so the protocol's overhead shows as
//! a ratio.
//!
//! Bare echo: this process is the router (as the world is) and publishes 64 bytes
//! on each `sense/{id}`; N `agent --echo` processes (same binary, same Zenoh
//! settings) send the bytes straight back on `cmd/{id}`; a tick ends when all N
//! answers are in. Protocol: `world --clock lockstep` on `random` with N vehicles,
//! the fuzzy controller and the paper's noise, recording everything as usual.

use crate::bench::agent::BenchAgentArgs;
use crate::launch::procs;
use crate::launch::procs::Process;
use crate::launch::supervise::START_WINDOW;
use crate::live::view::ViewArgs;
use anyhow::{Context, bail};
use scentswarm_agent::cli::{AgentArgs, BuiltInArgs};
use scentswarm_model::controller::ControllerKind;
use scentswarm_model::scenario::VehicleId;
use scentswarm_net::router::{self, Network};
use scentswarm_net::runtime::LEAN_ZENOH_RUNTIME;
use scentswarm_protocol::keys::{self, RunName};
use scentswarm_protocol::wire;
use scentswarm_records::{RunDir, rundir};
use scentswarm_world::cli::WorldArgs;
use scentswarm_world::node::state::percentile;
use scentswarm_world::scenario_args::ScenarioArgs;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::time::{Duration, Instant};
use zenoh::Wait;

/// One measurement.
#[derive(Debug, Clone, Copy, Default)]
pub struct Figures {
    /// Median round trip, ms.
    pub p50_ms: f64,
    /// 99th percentile round trip, ms.
    pub p99_ms: f64,
    /// Ticks per second, back to back.
    pub ticks_per_s: f64,
    /// The processes' resident memory at its largest.
    pub memory: procs::Memory,
    /// CPU µs per timed tick of the hub (the process that sends every tick:
    /// the swarm's world, the echo's router and session, or the raw hub) and
    /// of one agent on average; NaN where not read (the swarm's agents: their
    /// time is not split from their start).
    pub cpu_us_per_tick: (f64, f64),
    /// From starting the agent processes to the world's first sample with
    /// every answer in, ms (the swarm only; NaN elsewhere).
    pub first_tick_ms: f64,
}

impl Figures {
    /// The figures of a hub's `ticks` timed ticks, read now: their round
    /// trips (ms) and time since `started`, the processes' memory, and the CPU
    /// time of this process (the hub) and of its `children` since `cpu`.
    pub(crate) fn of(
        mut rtts: Vec<f64>,
        ticks: u32,
        started: Instant,
        memory: procs::Memory,
        (cpu, children): (&procs::CpuWindow, &[Process]),
    ) -> Self {
        let took = started.elapsed();
        let cpu_us_per_tick = procs::CpuWindow::read(children).per_tick_us(cpu, ticks);
        rtts.sort_by(f64::total_cmp);
        Figures {
            p50_ms: percentile(&rtts, 50.0),
            p99_ms: percentile(&rtts, 99.0),
            ticks_per_s: f64::from(ticks) / took.as_secs_f64(),
            memory,
            cpu_us_per_tick,
            first_tick_ms: f64::NAN,
        }
    }
}

/// Who answers for the vehicles.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Agents {
    /// Our Rust agents with the built-in controllers.
    Rust,
    /// Our Rust agents echoing every Sense back, with no model.
    Echo,
    /// The Python agent (`agent/python`), run by this interpreter.
    Python(PathBuf),
    /// Our Rust agents on the fixed-point fuzzy controller (the chips' twin).
    Twin,
    /// Our Rust agents with this firmware on a simulated ATmega328P (`--avr`).
    Chip(PathBuf),
}

impl Agents {
    /// The controller the scenario gives every vehicle.
    fn controller(&self) -> ControllerKind {
        match self {
            Agents::Twin | Agents::Chip(_) => ControllerKind::FuzzyFixed,
            _ => ControllerKind::Fuzzy,
        }
    }
}

/// Starts every agent at once (the world's bench: a few thousand at most).
fn spawn_agents(
    run: &RunName,
    n: u32,
    port: u16,
    who: &Agents,
    ros2: Ros2Bench,
) -> anyhow::Result<Vec<Process>> {
    let mut spawn = agent_spawner(run, port, who, ros2)?;
    (0..n).map(&mut spawn).collect()
}

/// How to start the agent of vehicle `id` on the router at `port`.
fn agent_spawner(
    run: &RunName,
    port: u16,
    who: &Agents,
    ros2: Ros2Bench,
) -> anyhow::Result<impl FnMut(u32) -> anyhow::Result<Process>> {
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let program = match who {
        Agents::Python(python) => python.clone(),
        Agents::Echo => procs::beside("bench-agent")?,
        _ => procs::beside("agent")?,
    };
    let (run, who) = (run.clone(), who.clone());
    Ok(move |id: u32| {
        let mut agent = BuiltInArgs {
            avr: match &who {
                Agents::Chip(elf) => Some(elf.clone()),
                _ => None,
            },
            ..BuiltInArgs::new(AgentArgs::new(run.clone(), id, endpoint.clone()))
        };
        agent.agent.ros2.ros2 = ros2 != Ros2Bench::Off;
        let args = match &who {
            Agents::Python(_) => agent.agent.python_args(ControllerKind::Fuzzy),
            Agents::Echo => BenchAgentArgs::echo(agent).to_args(),
            _ => agent.to_args(),
        };
        procs::spawn(
            &program,
            &args,
            &[("ZENOH_RUNTIME", LEAN_ZENOH_RUNTIME)],
            None,
        )
    })
}

/// Fails, saying how to install it, unless `python` can import the Python agent.
pub fn check_python_agent(python: &std::path::Path) -> anyhow::Result<()> {
    let ok = std::process::Command::new(python)
        .args(["-c", "import scentswarm_agent"])
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false);
    anyhow::ensure!(
        ok,
        "{} cannot import scentswarm_agent: install it with `{} -m pip install ./agent/python`",
        python.display(),
        python.display()
    );
    Ok(())
}

/// The bare echo with N agents for `ticks` ticks (after 10 warm-up ticks).
pub async fn bare_echo(n: u32, ticks: u32) -> anyhow::Result<Figures> {
    let port = procs::free_port()?;
    let run: RunName = format!("echo{n}").parse().context("run name")?;
    // The same topology as the world: a router in this process, our session its client.
    let ws = router::open(&Network::Embedded {
        listen: vec![format!("tcp/127.0.0.1:{port}")],
        rest: None,
        config_file: None,
        session_config: None,
    })
    .await?;
    let session = ws.session.clone();
    let echo = Arc::new(EchoAnswers::new(n));
    let (e2, r2) = (Arc::clone(&echo), run.clone());
    let _sub = session
        .declare_subscriber(keys::cmd_all(&run))
        .callback(move |s| {
            let id = keys::id_of(s.key_expr().as_str(), &r2, "cmd");
            e2.heard(id, &s.payload().to_bytes());
        })
        .await
        .map_err(|e| anyhow::anyhow!("subscribe: {e}"))?;
    let mut pubs = Vec::new();
    for id in 0..n {
        pubs.push(
            session
                .declare_publisher(keys::sense(&run, VehicleId(id)))
                // As the world's Senses: never dropped at a full queue.
                .congestion_control(zenoh::qos::CongestionControl::Block)
                .await
                .map_err(|e| anyhow::anyhow!("publisher: {e}"))?,
        );
    }
    // Each agent's liveliness token seen: how many came up, and which not.
    let up: Arc<Vec<AtomicBool>> = Arc::new((0..n).map(|_| AtomicBool::new(false)).collect());
    let (up2, r3) = (Arc::clone(&up), run.clone());
    let _alive = session
        .liveliness()
        .declare_subscriber(keys::alive_all(&run))
        .callback(move |s| {
            if s.kind() == zenoh::sample::SampleKind::Put
                && let Some(id) = keys::id_of(s.key_expr().as_str(), &r3, "alive")
                && let Some(u) = up2.get(id.0 as usize)
            {
                u.store(true, Ordering::Release);
            }
        })
        .await
        .map_err(|e| anyhow::anyhow!("liveliness: {e}"))?;
    let mut spawn = agent_spawner(&run, port, &Agents::Echo, Ros2Bench::Off)?;
    let mut agents = Vec::with_capacity(n as usize);
    let result = async {
        let until = Instant::now() + Duration::from_secs(120);
        loop {
            let alive = up.iter().filter(|u| u.load(Ordering::Acquire)).count();
            if alive >= n as usize {
                break;
            }
            if Instant::now() > until {
                bail!(
                    "only {alive} of {n} echo agents came up within 120 s; {}",
                    not_up(&up, &mut agents)
                );
            }
            // In waves, as `up` starts them: at most START_WINDOW started
            // and not yet come up.
            while agents.len() < n as usize && agents.len() < alive + START_WINDOW {
                agents.push(spawn(agents.len() as u32)?);
            }
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
        let mut rtts = Vec::new();
        let mut memory = procs::Memory::default();
        let (mut started, mut cpu) = (Instant::now(), procs::CpuWindow::default());
        for k in 0..u64::from(ticks + 10) {
            if k == 10 {
                started = Instant::now();
                cpu = procs::CpuWindow::read(&agents);
            }
            echo.answered.store(0, Ordering::Release);
            echo.tick.store(k, Ordering::Release);
            let mut payload = [0u8; 64];
            payload[..8].copy_from_slice(&k.to_le_bytes());
            let t0 = Instant::now();
            for p in &pubs {
                p.put(payload.to_vec())
                    .wait()
                    .map_err(|e| anyhow::anyhow!("put: {e}"))?;
            }
            // The first tick after the last agent joined waits for the
            // router to finish what the joining left it (the world waits
            // as long: its join timeout).
            let within = Duration::from_secs(if k == 0 { 120 } else { 10 });
            tokio::time::timeout(within, async {
                while echo.answered.load(Ordering::Acquire) < n as usize {
                    echo.done.notified().await;
                }
            })
            .await
            .map_err(|_| {
                anyhow::anyhow!(
                    "tick {k}: {} of {n} echo agents answered within {within:?}; {}",
                    echo.answered.load(Ordering::Acquire),
                    echo.unanswered(k, &mut agents)
                )
            })?;
            if k >= 10 {
                rtts.push(t0.elapsed().as_secs_f64() * 1e3);
            }
            if k % 20 == 0 {
                memory.sample_children(None, &agents);
            }
        }
        Ok(Figures::of(rtts, ticks, started, memory, (&cpu, &agents)))
    }
    .await;
    procs::stop_all(&mut agents, Duration::from_secs(5));
    drop(session);
    ws.close().await;
    result
}

/// The agents whose liveliness token never came, the first ten, each with
/// its process's state.
fn not_up(up: &[AtomicBool], agents: &mut [Process]) -> String {
    let missing: Vec<usize> = (0..up.len())
        .filter(|&i| !up[i].load(Ordering::Acquire))
        .collect();
    let first: Vec<String> = missing
        .iter()
        .take(10)
        .map(|&i| match agents.get_mut(i).map(|a| a.try_wait()) {
            None => format!("{i} (not started)"),
            Some(Ok(None)) => format!("{i} (running)"),
            Some(Ok(Some(st))) => format!("{i} (ended: {st})"),
            Some(Err(e)) => format!("{i} ({e})"),
        })
        .collect();
    format!(
        "not up: {}{}",
        first.join(", "),
        if missing.len() > 10 { ", …" } else { "" }
    )
}

/// The echo hub's count of the answers to the tick it waits for.
#[derive(Debug)]
struct EchoAnswers {
    /// The tick whose answers are counted.
    tick: AtomicU64,
    /// Answers to it so far.
    answered: AtomicUsize,
    /// Woken when every agent has answered it.
    done: tokio::sync::Notify,
    /// The tick each agent last answered (`u64::MAX`: none yet).
    last: Vec<AtomicU64>,
}

impl EchoAnswers {
    fn new(n: u32) -> Self {
        Self {
            tick: AtomicU64::new(u64::MAX),
            answered: AtomicUsize::new(0),
            done: tokio::sync::Notify::new(),
            last: (0..n).map(|_| AtomicU64::new(u64::MAX)).collect(),
        }
    }

    /// An answer from vehicle `id` (if the key named one): its first 8 bytes
    /// are the tick it answers.
    fn heard(&self, id: Option<VehicleId>, payload: &[u8]) {
        let Some(k) = payload
            .get(..8)
            .and_then(|b| b.try_into().ok())
            .map(u64::from_le_bytes)
        else {
            return;
        };
        if let Some(l) = id.and_then(|id| self.last.get(id.0 as usize)) {
            l.store(k, Ordering::Release);
        }
        if k == self.tick.load(Ordering::Acquire)
            && self.answered.fetch_add(1, Ordering::AcqRel) + 1 == self.last.len()
        {
            self.done.notify_one();
        }
    }

    /// Which agents did not answer tick `k`: the first ten ids with the
    /// tick each last answered, and how many of them still run.
    fn unanswered(&self, k: u64, agents: &mut [Process]) -> String {
        let last = |i: usize| self.last[i].load(Ordering::Acquire);
        let missing: Vec<usize> = (0..self.last.len()).filter(|&i| last(i) != k).collect();
        let running = missing
            .iter()
            .filter(|&&i| {
                agents
                    .get_mut(i)
                    .is_some_and(|a| matches!(a.try_wait(), Ok(None)))
            })
            .count();
        let first: Vec<String> = missing
            .iter()
            .take(10)
            .map(|&i| match last(i) {
                u64::MAX => format!("{i} (never)"),
                t => format!("{i} (tick {t})"),
            })
            .collect();
        format!(
            "missing {} (last answer): {}{}; {running} of the {} still run",
            missing.len(),
            first.join(", "),
            if missing.len() > 10 { ", …" } else { "" },
            missing.len()
        )
    }
}

/// What a flood did: messages sent, seconds, vehicle 0's last link counters.
pub type FloodReport = (u64, f64, serde_json::Value);

/// A confused or hostile agent: puts on `cmd/0` at `per_s` messages a second until
/// `stop`, cycling through a stale command, one for a tick far in the future and
/// 30 bytes of garbage. Returns the messages sent and vehicle 0's link counters
/// from the last `world/state` it read (every half second).
async fn flood(
    port: u16,
    run: RunName,
    per_s: u32,
    stop: Arc<AtomicBool>,
) -> anyhow::Result<(u64, serde_json::Value)> {
    let session = scentswarm_net::session::open_client(&scentswarm_net::session::ClientOptions {
        connect: vec![format!("tcp/127.0.0.1:{port}")],
        config_file: None,
        open_timeout: Some(Duration::from_secs(20)),
    })
    .await?;
    let publisher = session
        .declare_publisher(keys::cmd(&run, VehicleId(0)))
        .await
        .map_err(|e| anyhow::anyhow!("flood publisher: {e}"))?;
    let cmd = |tick| {
        wire::encode(&wire::Cmd {
            version: wire::WIRE_VERSION,
            id: 0,
            tick,
            u1: 0.45,
            u2: -0.45,
        })
    };
    let payloads = [cmd(0), cmd(u64::MAX), vec![0xA5; 30]];
    // Bursts every millisecond, as many as keep the average rate.
    let start = Instant::now();
    let mut sent = 0u64;
    let mut link = serde_json::Value::Null;
    let mut last_look = Instant::now();
    let mut tick = tokio::time::interval(Duration::from_millis(1));
    while !stop.load(Ordering::Relaxed) {
        tick.tick().await;
        if last_look.elapsed() > Duration::from_millis(500) {
            last_look = Instant::now();
            if let Ok(replies) = session.get(keys::world_state(&run)).await
                && let Ok(reply) = replies.recv_async().await
                && let Ok(sample) = reply.result()
                && let Ok(v) =
                    serde_json::from_slice::<serde_json::Value>(&sample.payload().to_bytes())
            {
                link = v["vehicles"][0]["link"].clone();
            }
        }
        let due = (start.elapsed().as_secs_f64() * f64::from(per_s)) as u64;
        while sent < due {
            let p = &payloads[(sent % 3) as usize];
            publisher
                .put(p.clone())
                .await
                .map_err(|e| anyhow::anyhow!("flood put: {e}"))?;
            sent += 1;
        }
    }
    let _ = session.close().await;
    Ok((sent, link))
}

/// The real protocol: world process and N agents, lockstep, for `ticks` samples.
pub fn protocol(n: u32, ticks: u32) -> anyhow::Result<Figures> {
    protocol_with(n, ticks, None, false).map(|(f, _)| f)
}

/// [`protocol`] with these agents answering.
pub fn protocol_by(n: u32, ticks: u32, who: &Agents) -> anyhow::Result<Figures> {
    protocol_run(n, ticks, None, false, who, Ros2Bench::On).map(|(f, _)| f)
}

/// A `scentswarm view` of run `run` on the router at `port`, serving on
/// `http`, and a reader of its page stream (as a browser's would be) until
/// `stop`. Returns the viewer process and the reader's thread (frames read).
fn attach_viewer(
    run: &RunName,
    port: u16,
    stop: &Arc<AtomicBool>,
) -> anyhow::Result<(Process, std::thread::JoinHandle<u64>)> {
    let http = procs::free_port()?;
    let mut view = ViewArgs::live(
        run.clone(),
        format!("tcp/127.0.0.1:{port}"),
        format!("127.0.0.1:{http}"),
    );
    // A token of the bench's own, so its reader gets through the guard.
    let token = format!("bench-{:016x}", rand::random::<u64>());
    view.token = Some(token.clone());
    let viewer = procs::spawn(&procs::beside("scentswarm")?, &view.to_args(), &[], None)?;
    let stop = Arc::clone(stop);
    let reader = std::thread::spawn(move || {
        use std::io::{Read, Write};
        let until = Instant::now() + Duration::from_secs(10);
        let mut stream = loop {
            match std::net::TcpStream::connect(("127.0.0.1", http)) {
                Ok(s) => break s,
                Err(_) if Instant::now() < until => std::thread::sleep(Duration::from_millis(50)),
                Err(_) => return 0,
            }
        };
        let _ = stream.set_read_timeout(Some(Duration::from_millis(200)));
        let request =
            format!("GET /api/stream?token={token} HTTP/1.1\r\nHost: 127.0.0.1:{http}\r\n\r\n");
        let _ = stream.write_all(request.as_bytes());
        // Frames seen: "event: frame" lines (a line split across two reads is
        // missed, which only undercounts).
        let (mut buf, mut frames) = (vec![0u8; 1 << 16], 0u64);
        while !stop.load(Ordering::Relaxed) {
            match stream.read(&mut buf) {
                Ok(0) => break,
                Ok(k) => {
                    frames += buf[..k]
                        .windows(12)
                        .filter(|w| *w == b"event: frame")
                        .count() as u64;
                }
                Err(_) => {}
            }
        }
        frames
    });
    Ok((viewer, reader))
}

/// [`protocol`], with a flood of `flood_per_s` messages a second on `cmd/0`
/// during the run if given; also returns the messages the flood sent and the
/// seconds it ran.
pub fn protocol_with(
    n: u32,
    ticks: u32,
    flood_per_s: Option<u32>,
    viewer: bool,
) -> anyhow::Result<(Figures, Option<FloodReport>)> {
    protocol_run(n, ticks, flood_per_s, viewer, &Agents::Rust, Ros2Bench::On)
        .map(|(f, seen)| (f, seen.flood))
}

/// The swarm as a ROS 2 graph in a benchmark run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ros2Bench {
    /// `--ros2 off` for the world and every agent.
    Off,
    /// On (the default), with no ROS 2 subscriber.
    On,
    /// On, with a subscriber to every topic of domain 0 (`ros2 bag record -a`).
    Recorded,
}

/// What watched a protocol run: the flood's report, the frames a viewer's
/// page stream carried, the samples and bytes (messages and attachments) a
/// ROS 2 recorder received.
#[derive(Debug, Default)]
struct Seen {
    flood: Option<FloodReport>,
    frames: u64,
    ros2: (u64, u64),
}

/// A ROS 2 recorder's stand-in until `stop`: a subscriber to every key of
/// domain 0, counting samples and their bytes.
fn attach_ros2_recorder(
    port: u16,
    stop: &Arc<AtomicBool>,
) -> std::thread::JoinHandle<anyhow::Result<(u64, u64)>> {
    let stop = Arc::clone(stop);
    std::thread::spawn(move || {
        let rt = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(1)
            .enable_all()
            .build()?;
        rt.block_on(async {
            let session =
                scentswarm_net::session::open_client(&scentswarm_net::session::ClientOptions {
                    connect: vec![format!("tcp/127.0.0.1:{port}")],
                    config_file: None,
                    open_timeout: Some(Duration::from_secs(20)),
                })
                .await?;
            let counts = Arc::new((AtomicU64::new(0), AtomicU64::new(0)));
            let c = Arc::clone(&counts);
            let _sub = session
                .declare_subscriber("0/**")
                .callback(move |s| {
                    let att = s.attachment().map_or(0, zenoh::bytes::ZBytes::len);
                    c.0.fetch_add(1, Ordering::Relaxed);
                    c.1.fetch_add((s.payload().len() + att) as u64, Ordering::Relaxed);
                })
                .await
                .map_err(|e| anyhow::anyhow!("the ROS 2 recorder's subscriber: {e}"))?;
            while !stop.load(Ordering::Relaxed) {
                tokio::time::sleep(Duration::from_millis(50)).await;
            }
            let _ = session.close().await;
            Ok((
                counts.0.load(Ordering::Relaxed),
                counts.1.load(Ordering::Relaxed),
            ))
        })
    })
}

/// [`protocol_with`], also returning what watched it.
fn protocol_run(
    n: u32,
    ticks: u32,
    flood_per_s: Option<u32>,
    viewer: bool,
    who: &Agents,
    ros2: Ros2Bench,
) -> anyhow::Result<(Figures, Seen)> {
    let port = procs::free_port()?;
    let run: RunName = format!("bench{n}").parse().context("run name")?;
    let dir = tempfile::tempdir().context("temporary run directory")?;
    let out = dir.path().join("run");
    let world = procs::beside("world")?;
    let scenario = ScenarioArgs {
        agents: Some(n),
        controller: Some(who.controller()),
        duration: Some(f64::from(ticks)),
        ..ScenarioArgs::named("random")
    };
    let mut world_args = WorldArgs::fresh(scenario, run.clone(), out.clone());
    world_args.listen = vec![format!("tcp/127.0.0.1:{port}")];
    world_args.join_timeout_s = 120;
    world_args.ros2.ros2 = ros2 != Ros2Bench::Off;
    let args = world_args.to_args();
    let log = dir.path().join(rundir::WORLD_LOG);
    let mut w = procs::spawn(&world, &args, &[], Some(&log))?;
    std::thread::sleep(Duration::from_millis(300));
    let stop = Arc::new(AtomicBool::new(false));
    let mut watching = if viewer {
        Some(attach_viewer(&run, port, &stop)?)
    } else {
        None
    };
    let recorder = (ros2 == Ros2Bench::Recorded).then(|| attach_ros2_recorder(port, &stop));
    let agents_started = std::time::SystemTime::now();
    let mut agents = spawn_agents(&run, n, port, who, ros2)?;
    let flooder = flood_per_s.map(|per_s| {
        let (stop, run) = (Arc::clone(&stop), run.clone());
        std::thread::spawn(move || -> anyhow::Result<FloodReport> {
            let rt = tokio::runtime::Builder::new_multi_thread()
                .worker_threads(1)
                .enable_all()
                .build()?;
            let start = Instant::now();
            let (sent, link) = rt.block_on(flood(port, run, per_s, stop))?;
            Ok((sent, start.elapsed().as_secs_f64(), link))
        })
    });
    let mut memory = procs::Memory::default();
    let status = loop {
        if let Some(st) = w.try_wait().context("waiting for the world")? {
            break st;
        }
        memory.sample_children(Some(&w), &agents);
        std::thread::sleep(Duration::from_millis(250));
    };
    stop.store(true, Ordering::Relaxed);
    let flooded = match flooder {
        Some(h) => Some(
            h.join()
                .map_err(|_| anyhow::anyhow!("the flood thread panicked"))??,
        ),
        None => None,
    };
    procs::stop_all(&mut agents, Duration::from_secs(5));
    let recorded = match recorder {
        Some(h) => h
            .join()
            .map_err(|_| anyhow::anyhow!("the ROS 2 recorder panicked"))??,
        None => (0, 0),
    };
    let mut frames = 0;
    if let Some((mut v, reader)) = watching.take() {
        procs::stop(&mut v, Duration::from_secs(5));
        frames = reader.join().unwrap_or(0);
        if frames == 0 {
            bail!("the viewer streamed no frames: it was not attached");
        }
    }
    if !status.success() {
        let tail = std::fs::read_to_string(&log).unwrap_or_default();
        bail!(
            "the world failed ({status}):\n{}",
            tail.lines().rev().take(10).collect::<Vec<_>>().join("\n")
        );
    }
    let timing = RunDir::new(&out)
        .read_timing()
        .context("the world wrote no timing.json")?;
    let figures = Figures {
        p50_ms: timing.p50_ms,
        p99_ms: timing.p99_ms,
        ticks_per_s: timing.ticks_per_s,
        memory,
        cpu_us_per_tick: (timing.cpu_us_per_tick.unwrap_or(f64::NAN), f64::NAN),
        first_tick_ms: first_tick_ms(agents_started, timing.first_tick_unix_ms),
    };
    Ok((
        figures,
        Seen {
            flood: flooded,
            frames,
            ros2: recorded,
        },
    ))
}

/// Milliseconds from `started` to the world's first answered tick (NaN if it
/// did not say when that was).
fn first_tick_ms(started: std::time::SystemTime, first_tick_unix_ms: Option<u64>) -> f64 {
    let Some(at) = first_tick_unix_ms else {
        return f64::NAN;
    };
    let from = started
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64() * 1e3);
    at as f64 - from
}

/// `bench flood`: the world's lockstep tick with and without a flood on `cmd/0`.
pub fn run_flood(n: u32, ticks: u32, per_s: u32, deadline_ms: u64) -> anyhow::Result<()> {
    println!(
        "command flood: world + {n} agents, lockstep, {ticks} ticks; a client floods cmd/0 at {per_s} msg/s (stale, future-tick and garbage commands)"
    );
    println!(
        "  {:>22} | {:>9} | {:>9} | {:>8} | {:>22}",
        "", "p50 (ms)", "p99 (ms)", "ticks/s", "flood sent"
    );
    let (quiet, _) = protocol_with(n, ticks, None, false)?;
    println!(
        "  {:>22} | {:>9.2} | {:>9.2} | {:>8.1} | {:>22}",
        "no flood", quiet.p50_ms, quiet.p99_ms, quiet.ticks_per_s, "—"
    );
    let (loud, sent) = protocol_with(n, ticks, Some(per_s), false)?;
    let (sent, secs, link) = sent.unwrap_or((0, 0.0, serde_json::Value::Null));
    println!(
        "  {:>22} | {:>9.2} | {:>9.2} | {:>8.1} | {:>9} ({:>7.0}/s)",
        format!("flood {per_s} msg/s"),
        loud.p50_ms,
        loud.p99_ms,
        loud.ticks_per_s,
        sent,
        sent as f64 / secs.max(1e-9)
    );
    println!(
        "  vehicle 0's link in world/state (last look, before the end): {} received, {} accepted, {} rejected, {} duplicate, {} late",
        link["cmd_received"],
        link["cmd_accepted"],
        link["cmd_rejected"],
        link["cmd_duplicate"],
        link["cmd_late"]
    );
    println!(
        "  tick deadline {deadline_ms} ms: p99 with the flood is {:.1}% of it",
        100.0 * loud.p99_ms / deadline_ms as f64
    );
    Ok(())
}

/// `bench view`: the world's lockstep ticks/s with N agents, without and with a
/// `scentswarm view` attached (and a page's stream read), alternating `rounds`
/// times in one run so the machine's drift falls on both alike.
pub fn run_view(n: u32, ticks: u32, rounds: u32) -> anyhow::Result<()> {
    println!(
        "a viewer's cost to the world: {n} agents, lockstep, {ticks} ticks per run, {rounds} rounds"
    );
    let (mut without, mut with) = (Vec::new(), Vec::new());
    // One warm-up run (page cache, binaries), then alternate which goes first.
    protocol_run(n, ticks.min(100), None, false, &Agents::Rust, Ros2Bench::On)?;
    for round in 1..=rounds {
        let mut pair = [0.0; 2];
        let mut seen = 0;
        let order = if round % 2 == 1 {
            [false, true]
        } else {
            [true, false]
        };
        for viewer in order {
            let (f, watched) = protocol_run(n, ticks, None, viewer, &Agents::Rust, Ros2Bench::On)?;
            let frames = watched.frames;
            pair[usize::from(viewer)] = f.ticks_per_s;
            seen = seen.max(frames);
        }
        println!(
            "  round {round}: {:>7.1} ticks/s without a viewer, {:>7.1} with (its page stream carried {seen} frames)",
            pair[0], pair[1]
        );
        without.push(pair[0]);
        with.push(pair[1]);
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
    let (a, b) = (mean(&without), mean(&with));
    println!(
        "  mean: {a:.1} without, {b:.1} with: the viewer costs {:.1}% of the ticks/s (target ≤ 5%; rounds spread {:.0}% on this machine)",
        100.0 * (1.0 - b / a),
        100.0
            * (without
                .iter()
                .chain(&with)
                .copied()
                .fold(f64::MIN, f64::max)
                - without
                    .iter()
                    .chain(&with)
                    .copied()
                    .fold(f64::MAX, f64::min))
            / a
    );
    Ok(())
}

/// `bench distributed --ros2`: the world's lockstep ticks/s with N agents
/// with ROS 2 off, on (nobody subscribing) and on with a recorder of every
/// topic (`ros2 bag record -a`), in turn, `rounds` times in one run; and the
/// bytes the recorder received per vehicle-sample.
pub fn run_ros2(n: u32, ticks: u32, rounds: u32) -> anyhow::Result<()> {
    println!(
        "the ROS 2 graph's cost to the world: {n} agents, lockstep, {ticks} ticks per run, {rounds} rounds"
    );
    let modes = [Ros2Bench::Off, Ros2Bench::On, Ros2Bench::Recorded];
    let mut rates = [Vec::new(), Vec::new(), Vec::new()];
    let mut per_sample = Vec::new();
    protocol_run(n, ticks.min(100), None, false, &Agents::Rust, Ros2Bench::On)?;
    for round in 1..=rounds {
        let mut order: Vec<usize> = (0..modes.len()).collect();
        order.rotate_left(round as usize % modes.len());
        let mut line = [0.0; 3];
        for k in order {
            let (f, seen) = protocol_run(n, ticks, None, false, &Agents::Rust, modes[k])?;
            line[k] = f.ticks_per_s;
            rates[k].push(f.ticks_per_s);
            if modes[k] == Ros2Bench::Recorded {
                let (samples, bytes) = seen.ros2;
                if samples == 0 {
                    bail!("the ROS 2 recorder received nothing: it was not attached");
                }
                let vehicle_samples = f64::from(n) * f64::from(ticks);
                per_sample.push((
                    bytes as f64 / vehicle_samples,
                    samples as f64 / vehicle_samples,
                ));
            }
        }
        println!(
            "  round {round}: {:>7.1} ticks/s off, {:>7.1} on, {:>7.1} on and recorded",
            line[0], line[1], line[2]
        );
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
    let (off, on, recorded) = (mean(&rates[0]), mean(&rates[1]), mean(&rates[2]));
    let bytes = mean(&per_sample.iter().map(|p| p.0).collect::<Vec<_>>());
    let samples = mean(&per_sample.iter().map(|p| p.1).collect::<Vec<_>>());
    println!(
        "  mean: {off:.1} off, {on:.1} on ({:+.1}%; target ≥ −10%), {recorded:.1} on and recorded ({:+.1}%)",
        100.0 * (on / off - 1.0),
        100.0 * (recorded / off - 1.0)
    );
    println!(
        "  a recorder of every topic receives {bytes:.0} bytes per vehicle-sample ({samples:.2} messages: odometry, \
         cmd_vel, sense and a share of /tf and /clock; CDR and rmw_zenoh's 33-byte attachments)"
    );
    Ok(())
}

/// Runs the comparison for each N and prints the table.
/// Python agents against Rust agents, one after the other at each size, in one run.
pub fn run_python(python: &std::path::Path, sizes: &[u32], ticks: u32) -> anyhow::Result<()> {
    check_python_agent(python)?;
    println!(
        "\nPython agents (agent/python, fuzzy) against Rust agents, lockstep, {ticks} ticks, loopback"
    );
    println!(
        "  {:>5} | {:>22} | {:>22} | {:>10} | {:>16}",
        "N",
        "Rust ticks/s (p50 ms)",
        "Python ticks/s (p50 ms)",
        "Python ÷ Rust",
        "Python agent RSS"
    );
    for &n in sizes {
        let rust = protocol_by(n, ticks, &Agents::Rust)?;
        let py = protocol_by(n, ticks, &Agents::Python(python.to_path_buf()))?;
        println!(
            "  {:>5} | {:>10.1} ({:>8.2}) | {:>10.1} ({:>9.2}) | {:>10.2} | {:>7.1} MB (max {:.1})",
            n,
            rust.ticks_per_s,
            rust.p50_ms,
            py.ticks_per_s,
            py.p50_ms,
            py.ticks_per_s / rust.ticks_per_s,
            py.memory.agent_mean_mb,
            py.memory.agent_max_mb
        );
    }
    Ok(())
}

/// Chip agents (ATmega328P under simavr) against Rust agents on their twin,
/// one after the other at each size, in one run; and simavr's cost per
/// simulated cycle on this machine, from a batch of calls.
pub fn run_chips(sizes: &[u32], ticks: u32) -> anyhow::Result<()> {
    let dir = tempfile::tempdir().context("temporary firmware directory")?;
    eprintln!("building the ATmega328P firmware and its simulator ...");
    let fw = crate::avr::build_firmware(dir.path())?;
    let inputs = crate::avr::bench_inputs(2000, 1);
    let (calls, wall) = crate::avr::run_avr(&fw, &inputs)?;
    let cycles: u64 = calls.iter().map(|c| c.uart_cycles).sum();
    println!(
        "\nChip agents (fuzzy-fixed on a simulated ATmega328P at 16 MHz, serial link at {} baud) against \
         Rust agents (fuzzy-fixed), lockstep, {ticks} ticks, loopback",
        scentswarm_model::serial::BAUD
    );
    println!(
        "  simavr: {:.2} ns of wall clock per simulated cycle ({} calls, {:.0} µs of chip time each, {:.0} µs of wall clock)",
        wall.as_secs_f64() * 1e9 / cycles.max(1) as f64,
        calls.len(),
        cycles as f64 / calls.len() as f64 / 16.0,
        wall.as_secs_f64() * 1e6 / calls.len() as f64
    );
    println!(
        "  {:>5} | {:>22} | {:>22} | {:>10} | {:>16}",
        "N", "Rust ticks/s (p50 ms)", "chip ticks/s (p50 ms)", "chip ÷ Rust", "chip agent RSS"
    );
    for &n in sizes {
        let rust = protocol_by(n, ticks, &Agents::Twin)?;
        let chip = protocol_by(n, ticks, &Agents::Chip(fw.elf.clone()))?;
        println!(
            "  {:>5} | {:>10.1} ({:>8.2}) | {:>10.1} ({:>9.2}) | {:>10.2} | {:>7.1} MB (max {:.1}), simulator not included",
            n,
            rust.ticks_per_s,
            rust.p50_ms,
            chip.ticks_per_s,
            chip.p50_ms,
            chip.ticks_per_s / rust.ticks_per_s,
            chip.memory.agent_mean_mb,
            chip.memory.agent_max_mb
        );
    }
    Ok(())
}
