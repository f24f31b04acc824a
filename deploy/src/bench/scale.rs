//! `scentswarm bench scale`: `scentswarm up` in realtime at the paper's 1 s
//! sample with thousands of agent processes, one size after another, and
//! what each run cost: start → all joined, memory (PSS and private pages) per
//! agent and in all, CPU per sample of the world and of the agents once the
//! run has settled, stale stops and lost commands, whether `scentswarm check`
//! passed, and the machine's limits the size met.

use crate::launch::capacity::Capacity;
use crate::launch::procs::{self, Memory};
use crate::launch::up::headless_realtime_args;
use anyhow::Context;
use scentswarm_net::query::get_one;
use scentswarm_net::session::{self, ClientOptions};
use scentswarm_protocol::keys::{self, RunName, StateVehicles};
use scentswarm_protocol::{Phase, WorldState};
use scentswarm_records::RunDir;
use scentswarm_world::scenario_args::ScenarioArgs;
use std::path::{Path, PathBuf};
use std::process::{Child, Command};
use std::time::{Duration, Instant};

/// Samples left out of the CPU window at the run's start (its agents' first
/// Senses, the router's routes built), and half as many at its end: this
/// many, or a quarter of a shorter run.
const SETTLE_SAMPLES: u64 = 10;

/// The samples left out at the start of a run of `duration_s` samples.
fn settle_samples(duration_s: u64) -> u64 {
    SETTLE_SAMPLES.min(duration_s / 4).max(1)
}

/// One run's figures.
#[derive(Debug, Clone, Default)]
struct Row {
    agents: u32,
    /// From starting `up` to the world's first sample, s (none: it never sampled).
    joined_s: Option<f64>,
    /// The world's and the agents' memory at its largest.
    memory: Memory,
    /// CPU per sample over the settled window, ms: the world's, and the
    /// agents' in all.
    cpu_ms: Option<(f64, f64)>,
    /// Whether that window has reached its end.
    window_closed: bool,
    stale_stops: u64,
    lost_commands: u64,
    /// `scentswarm check` on the run directory.
    checked: Option<bool>,
    /// What ended the run, when it did not end well.
    failure: Option<String>,
}

/// The processes below `up`: the world's pid and the agents'.
fn processes_below(up: u32) -> (Option<u32>, Vec<u32>) {
    let mut world = None;
    let mut agents = Vec::new();
    let mut stack = vec![up];
    while let Some(p) = stack.pop() {
        let Ok(text) = std::fs::read_to_string(format!("/proc/{p}/task/{p}/children")) else {
            continue;
        };
        for c in text
            .split_whitespace()
            .filter_map(|c| c.parse::<u32>().ok())
        {
            match std::fs::read_to_string(format!("/proc/{c}/comm")).as_deref() {
                Ok("world\n") => world = Some(c),
                Ok("agent\n") => agents.push(c),
                _ => {}
            }
            stack.push(c);
        }
    }
    (world, agents)
}

/// The CPU time so far of the world and of the agents in all, s.
fn cpu_now(world: Option<u32>, agents: &[u32]) -> (f64, f64) {
    let w = world.and_then(procs::cpu_s).unwrap_or(f64::NAN);
    (w, agents.iter().filter_map(|&a| procs::cpu_s(a)).sum())
}

/// `scentswarm up` for this size, its output in `log`.
fn start_up(
    n: u32,
    duration_s: u64,
    port: u16,
    run: &RunName,
    out: &Path,
    log: &Path,
) -> anyhow::Result<Child> {
    let file = std::fs::File::create(log).with_context(|| format!("create {}", log.display()))?;
    let scenario = ScenarioArgs {
        agents: Some(n),
        duration: Some(duration_s as f64),
        ..ScenarioArgs::named("random")
    };
    let mut up = Command::new(procs::beside("scentswarm")?);
    // It ends when this bench does, however the bench ends (its lifeline).
    scentswarm_net::lifeline::hand_to(&mut up).context("the run's lifeline")?;
    up.args(headless_realtime_args(&scenario, 1.0, port, run, out))
        .stdout(file.try_clone()?)
        .stderr(file)
        .spawn()
        .context("start scentswarm up")
}

/// What `up`'s run printed last (its error, when it failed).
fn last_lines(log: &Path, n: usize) -> String {
    let text = std::fs::read_to_string(log).unwrap_or_default();
    let lines: Vec<&str> = text.lines().collect();
    lines[lines.len().saturating_sub(n)..].join("\n")
}

/// Runs one size and watches it to its end.
async fn run_one(n: u32, duration_s: u64, dir: &Path) -> anyhow::Result<Row> {
    let port = procs::free_port()?;
    let run: RunName = format!("scale-{n}").parse()?;
    let out = dir.join(format!("run-{n}"));
    let log = dir.join(format!("up-{n}.log"));
    let started = Instant::now();
    let mut up = start_up(n, duration_s, port, &run, &out, &log)?;
    let observer = session::open_client(&ClientOptions {
        connect: vec![format!("tcp/127.0.0.1:{port}")],
        open_timeout: Some(Duration::from_secs(60)),
        ..ClientOptions::default()
    })
    .await?;
    let key = keys::world_state_with(&run, &StateVehicles::None);
    let mut row = Row {
        agents: n,
        ..Row::default()
    };
    let mut window: Option<(u64, (f64, f64))> = None;
    let mut last_memory = Instant::now() - Duration::from_secs(60);
    let status = loop {
        if let Some(status) = up.try_wait()? {
            break status;
        }
        if last_memory.elapsed() >= Duration::from_secs(5) {
            let (world, agents) = processes_below(up.id());
            row.memory.sample(world, agents);
            last_memory = Instant::now();
        }
        if let Ok(Some(s)) = get_one::<WorldState>(&observer, &key, Duration::from_secs(2)).await {
            if s.phase != Phase::Waiting && row.joined_s.is_none() {
                row.joined_s = Some(started.elapsed().as_secs_f64());
            }
            settle(&mut row, &mut window, &s, duration_s, || {
                let (world, agents) = processes_below(up.id());
                cpu_now(world, &agents)
            });
        }
        tokio::time::sleep(Duration::from_secs(1)).await;
    };
    let _ = observer.close().await;
    if !status.success() {
        row.failure = Some(format!("up failed ({status}): {}", last_lines(&log, 3)));
        return Ok(row);
    }
    let dir = RunDir::new(&out);
    let m = dir.read_metrics()?;
    row.stale_stops = m.summary.stale_stops;
    row.lost_commands = m.summary.lost_commands;
    row.checked = Some(scentswarm_records::check::check(&out)?.passed());
    Ok(row)
}

/// Opens the CPU window once the run has settled, and moves its end along
/// with each reading over the run's last samples until near its end. The
/// CPU (`cpu`, every agent's threads read: work on the machine measured) is
/// read only for those readings.
fn settle(
    row: &mut Row,
    window: &mut Option<(u64, (f64, f64))>,
    s: &WorldState,
    duration_s: u64,
    cpu: impl FnOnce() -> (f64, f64),
) {
    if s.phase != Phase::Running || row.window_closed {
        return;
    }
    let settle = settle_samples(duration_s);
    match *window {
        None if s.tick >= settle => *window = Some((s.tick, cpu())),
        Some((k0, (w0, a0))) if s.tick > k0 && s.tick + settle >= duration_s => {
            let samples = s.tick - k0;
            let per = |x: f64| x * 1e3 / samples as f64;
            let (w, a) = cpu();
            row.cpu_ms = Some((per(w - w0), per(a - a0)));
            row.window_closed = s.tick + settle / 2 >= duration_s;
        }
        _ => {}
    }
}

fn print_row(r: &Row) {
    let or_dash = |x: Option<String>| x.unwrap_or_else(|| "—".into());
    let m = &r.memory;
    println!(
        "  {:>6} | {:>11} | {:>6.0} MB | {:>4.2} / {:>4.2} MB | {:>8.0} MB | {:>16} | {:>17} | {:>11} | {:>13} | {}",
        r.agents,
        or_dash(r.joined_s.map(|s| format!("{s:.1} s"))),
        m.world_mb,
        m.agent_mean_mb,
        m.agent_private_mb,
        m.total_mb,
        or_dash(
            r.cpu_ms
                .map(|(w, _)| format!("{w:.0} ms ({:.0} µs/v)", w * 1e3 / f64::from(r.agents)))
        ),
        or_dash(
            r.cpu_ms
                .map(|(_, a)| format!("{:.0} µs each", a * 1e3 / f64::from(r.agents)))
        ),
        r.stale_stops,
        r.lost_commands,
        match (&r.failure, r.checked) {
            (Some(f), _) => f.clone(),
            (None, Some(true)) => "passed".into(),
            (None, Some(false)) => "FAILED".into(),
            (None, None) => "—".into(),
        }
    );
}

/// `scentswarm bench scale`: realtime `up` runs at each size of `sizes`,
/// `duration_s` simulated seconds each, the run directories in `keep` (a
/// temporary directory otherwise).
pub fn run(sizes: &[u32], duration_s: u64, keep: Option<&PathBuf>) -> anyhow::Result<()> {
    let capacity = Capacity::of_this_machine();
    println!(
        "scale: scentswarm up --scenario random --clock realtime --speed 1 --duration {duration_s} at each N, one after another; CPU per sample from sample {SETTLE_SAMPLES} to {SETTLE_SAMPLES} / 2 before the end"
    );
    let binding = capacity.binding();
    println!(
        "  this machine holds about {} agent processes: {}",
        binding.agents, binding.says
    );
    println!(
        "  {:>6} | {:>11} | {:>9} | {:>15} | {:>11} | {:>16} | {:>17} | {:>11} | {:>13} | check",
        "N",
        "all joined",
        "world PSS",
        "agent PSS / priv",
        "all PSS",
        "world CPU/sample",
        "agents CPU/sample",
        "stale stops",
        "lost commands"
    );
    let temp = tempfile::Builder::new()
        .prefix("scentswarm-scale-")
        .tempdir()?;
    let dir = keep.map_or_else(|| temp.path().to_path_buf(), Clone::clone);
    std::fs::create_dir_all(&dir)?;
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(1)
        .enable_all()
        .build()?;
    for &n in sizes {
        let row = match capacity.check(n as usize, false) {
            Err(e) => Row {
                agents: n,
                failure: Some(format!("refused: {e:#}")),
                ..Row::default()
            },
            Ok(()) => rt.block_on(run_one(n, duration_s, &dir))?,
        };
        print_row(&row);
    }
    println!(
        "  (all joined: from starting up to the world's first sample; PSS: each shared page split among the processes mapping it, private: an agent's own pages; CPU: every thread's time on the CPU (schedstat) over {} settled samples or more; the runs' directories and up's output: {})",
        SETTLE_SAMPLES,
        if keep.is_some() {
            dir.display().to_string()
        } else {
            "removed (--out DIR keeps them)".into()
        }
    );
    Ok(())
}
