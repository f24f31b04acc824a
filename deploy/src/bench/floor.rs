//! `scentswarm bench distributed`'s table: at each N, the swarm, the bare Zenoh
//! echo (both in [`crate::bench::distributed`]) and the raw-socket floor, one
//! after the other in one run. The floor is what this machine can do for a
//! lockstep tick of the same shape with no Zenoh at all: a hub (this process,
//! one thread, epoll through `mio`) and N `agent --raw-echo` processes over TCP
//! loopback with `TCP_NODELAY`; every tick the hub writes 64 bytes to each
//! child and waits until every child has sent them back.

use crate::bench::agent::BenchAgentArgs;
use crate::bench::distributed::{Figures, bare_echo, protocol};
use crate::launch::procs;
use crate::launch::procs::Process;
use anyhow::{Context, bail};
use mio::net::TcpStream;
use mio::{Events, Interest, Poll, Token};
use scentswarm_agent::cli::{AgentArgs, BuiltInArgs};
use scentswarm_agent::node::RAW_MESSAGE;
use scentswarm_net::session::DEFAULT_ENDPOINT;
use scentswarm_protocol::keys::RunName;
use std::io::{ErrorKind, Read, Write};
use std::time::{Duration, Instant};

/// How long the children have to connect, and a tick to complete.
const CONNECT_WITHIN: Duration = Duration::from_secs(120);
const TICK_WITHIN: Duration = Duration::from_secs(10);

/// Accepts `n` children on `listener`, failing if one of them exits first or
/// they are not all connected within [`CONNECT_WITHIN`].
fn accept_all(
    listener: &std::net::TcpListener,
    children: &mut [Process],
) -> anyhow::Result<Vec<TcpStream>> {
    listener.set_nonblocking(true)?;
    let until = Instant::now() + CONNECT_WITHIN;
    let mut streams = Vec::with_capacity(children.len());
    while streams.len() < children.len() {
        match listener.accept() {
            Ok((s, _)) => {
                s.set_nodelay(true)?;
                s.set_nonblocking(true)?;
                streams.push(TcpStream::from_std(s));
            }
            Err(e) if e.kind() == ErrorKind::WouldBlock => {
                for c in children.iter_mut() {
                    if let Some(st) = c.try_wait()? {
                        bail!("a raw-echo child exited before connecting ({st})");
                    }
                }
                if Instant::now() > until {
                    bail!(
                        "only {} of {} raw-echo children connected within {CONNECT_WITHIN:?}",
                        streams.len(),
                        children.len()
                    );
                }
                std::thread::sleep(Duration::from_millis(5));
            }
            Err(e) => return Err(e).context("accepting a raw-echo child"),
        }
    }
    Ok(streams)
}

/// Writes all of `buf` to a non-blocking stream (64 bytes fit in any socket
/// buffer the child keeps draining, so this rarely loops).
fn write_all(stream: &mut TcpStream, buf: &[u8]) -> anyhow::Result<()> {
    let mut done = 0;
    while done < buf.len() {
        match stream.write(&buf[done..]) {
            Ok(0) => bail!("a raw-echo child hung up"),
            Ok(k) => done += k,
            Err(e) if e.kind() == ErrorKind::WouldBlock => std::thread::yield_now(),
            Err(e) if e.kind() == ErrorKind::Interrupted => {}
            Err(e) => return Err(e).context("writing to a raw-echo child"),
        }
    }
    Ok(())
}

/// One tick: `payload` to every child, then every reply in (checked to carry
/// this tick's number).
fn tick(
    poll: &mut Poll,
    events: &mut Events,
    streams: &mut [TcpStream],
    got: &mut [usize],
    payload: &[u8; RAW_MESSAGE],
) -> anyhow::Result<()> {
    got.fill(0);
    for s in streams.iter_mut() {
        write_all(s, payload)?;
    }
    let mut missing = streams.len();
    let mut buf = [0u8; RAW_MESSAGE];
    while missing > 0 {
        poll.poll(events, Some(TICK_WITHIN))?;
        if events.is_empty() {
            bail!("{missing} raw-echo children did not answer within {TICK_WITHIN:?}");
        }
        for ev in events.iter() {
            let i = ev.token().0;
            // Edge-triggered: read until this tick's message is whole or nothing is left.
            while got[i] < RAW_MESSAGE {
                match streams[i].read(&mut buf[got[i]..]) {
                    Ok(0) => bail!("raw-echo child {i} hung up"),
                    Ok(k) => {
                        got[i] += k;
                        if got[i] == RAW_MESSAGE {
                            anyhow::ensure!(
                                buf[..8] == payload[..8],
                                "raw-echo child {i} answered another tick"
                            );
                            missing -= 1;
                        }
                    }
                    Err(e) if e.kind() == ErrorKind::WouldBlock => break,
                    Err(e) if e.kind() == ErrorKind::Interrupted => {}
                    Err(e) => return Err(e).context("reading from a raw-echo child"),
                }
            }
        }
    }
    Ok(())
}

/// The floor with N children for `ticks` ticks (after 10 warm-up ticks).
pub fn raw_floor(n: u32, ticks: u32) -> anyhow::Result<Figures> {
    let listener = std::net::TcpListener::bind("127.0.0.1:0").context("the raw hub's socket")?;
    let hub = listener.local_addr()?;
    let agent = procs::beside("bench-agent")?;
    let run: RunName = "raw".parse().context("run name")?;
    let mut children = (0..n)
        .map(|id| {
            let child = BuiltInArgs::new(AgentArgs::new(run.clone(), id, DEFAULT_ENDPOINT));
            procs::spawn(
                &agent,
                &BenchAgentArgs::raw(child, hub).to_args(),
                &[],
                None,
            )
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    let result = (|| {
        let mut streams = accept_all(&listener, &mut children)?;
        let mut poll = Poll::new()?;
        for (i, s) in streams.iter_mut().enumerate() {
            poll.registry().register(s, Token(i), Interest::READABLE)?;
        }
        let mut events = Events::with_capacity(1024);
        let mut got = vec![0; streams.len()];
        let (mut rtts, mut memory) = (Vec::new(), procs::Memory::default());
        let (mut started, mut cpu) = (Instant::now(), procs::CpuWindow::default());
        for k in 0..u64::from(ticks + 10) {
            if k == 10 {
                started = Instant::now();
                cpu = procs::CpuWindow::read(&children);
            }
            let mut payload = [0u8; RAW_MESSAGE];
            payload[..8].copy_from_slice(&k.to_le_bytes());
            let t0 = Instant::now();
            tick(&mut poll, &mut events, &mut streams, &mut got, &payload)
                .with_context(|| format!("raw floor, tick {k}"))?;
            if k >= 10 {
                rtts.push(t0.elapsed().as_secs_f64() * 1e3);
            }
            if k % 20 == 0 {
                memory.sample_children(None, &children);
            }
        }
        Ok(Figures::of(rtts, ticks, started, memory, (&cpu, &children)))
    })();
    // Closing the streams ends the children (they exit at end of file).
    procs::stop_all(&mut children, Duration::from_secs(2));
    result
}

/// The release binaries' sizes, beside this one (what each process start
/// and each container image carries).
pub fn binary_sizes() -> String {
    ["scentswarm", "world", "agent"]
        .iter()
        .map(
            |b| match procs::beside(b).and_then(|p| Ok(std::fs::metadata(p)?.len())) {
                Ok(bytes) => format!("{b} {:.1} MB", bytes as f64 / 1e6),
                Err(_) => format!("{b} (not found)"),
            },
        )
        .collect::<Vec<_>>()
        .join(", ")
}

/// One size's three measurements, as `--json` prints them.
fn json_line(n: u32, ours: &Figures, echo: &Figures, raw: &Figures) -> serde_json::Value {
    serde_json::json!({
        "agents": n,
        "protocol_ticks_per_s": ours.ticks_per_s,
        "protocol_p50_ms": ours.p50_ms,
        "protocol_p99_ms": ours.p99_ms,
        "echo_ticks_per_s": echo.ticks_per_s,
        "echo_p50_ms": echo.p50_ms,
        "echo_p99_ms": echo.p99_ms,
        "protocol_of_echo": ours.ticks_per_s / echo.ticks_per_s,
        "agents_start_to_first_tick_ms": ours.first_tick_ms,
        "raw_ticks_per_s": raw.ticks_per_s,
        "raw_p50_ms": raw.p50_ms,
        "raw_p99_ms": raw.p99_ms,
        "agent_pss_mean_mb": ours.memory.agent_mean_mb,
        "agent_pss_max_mb": ours.memory.agent_max_mb,
        "world_pss_mb": ours.memory.world_mb,
        "total_pss_mb": ours.memory.total_mb,
        "raw_child_pss_mean_mb": raw.memory.agent_mean_mb,
        "world_cpu_us_per_tick": ours.cpu_us_per_tick.0,
        "echo_hub_cpu_us_per_tick": echo.cpu_us_per_tick.0,
        "echo_agent_cpu_us_per_tick": echo.cpu_us_per_tick.1,
        "raw_hub_cpu_us_per_tick": raw.cpu_us_per_tick.0,
        "raw_child_cpu_us_per_tick": raw.cpu_us_per_tick.1,
    })
}

/// Runs the distributed benchmark at each size: the swarm, the bare Zenoh
/// echo and the raw-socket floor one after the other, so the three stand side
/// by side in one run. With `json`, one object per size on stdout instead of the
/// table.
pub fn run(agents: &[u32], ticks: u32, json: bool) -> anyhow::Result<()> {
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()?;
    if !json {
        println!(
            "distributed lockstep: world + N agent processes vs a bare Zenoh echo vs the raw-socket floor (no Zenoh: one hub, TCP loopback, epoll), {ticks} ticks each"
        );
        println!(
            "  {:>5} | {:>19} | {:>19} | {:>19} | {:>25} | {:>6} | {:>8} | {:>13} | {:>10} | {:>10} | {:>36}",
            "N",
            "protocol p50/p99 ms",
            "echo p50/p99 ms",
            "raw p50/p99 ms",
            "ticks/s protocol/echo/raw",
            "÷ echo",
            "of floor",
            "start→tick ms",
            "agent PSS",
            "world, all",
            "CPU µs/tick world / echo / raw"
        );
    }
    for &n in agents {
        let raw = raw_floor(n, ticks)?;
        let echo = rt.block_on(bare_echo(n, ticks))?;
        let ours = protocol(n, ticks)?;
        if json {
            println!("{}", json_line(n, &ours, &echo, &raw));
            continue;
        }
        println!(
            "  {:>5} | {:>8.2} / {:>8.2} | {:>8.2} / {:>8.2} | {:>8.3} / {:>8.3} | {:>7.1} / {:>7.1} / {:>7.0} | {:>5.2}× | {:>7.2}× | {:>13.0} | {:.1} MB (max {:.1}) | {:.0} MB, {:.0} MB | {:>6.0} / {:>6.0} + {:>4.0} / {:>4.0} + {:>3.0}",
            n,
            ours.p50_ms,
            ours.p99_ms,
            echo.p50_ms,
            echo.p99_ms,
            raw.p50_ms,
            raw.p99_ms,
            ours.ticks_per_s,
            echo.ticks_per_s,
            raw.ticks_per_s,
            ours.ticks_per_s / echo.ticks_per_s,
            ours.ticks_per_s / raw.ticks_per_s,
            ours.first_tick_ms,
            ours.memory.agent_mean_mb,
            ours.memory.agent_max_mb,
            ours.memory.world_mb,
            ours.memory.total_mb,
            ours.cpu_us_per_tick.0,
            echo.cpu_us_per_tick.0,
            echo.cpu_us_per_tick.1,
            raw.cpu_us_per_tick.0,
            raw.cpu_us_per_tick.1,
        );
    }
    if !json {
        println!(
            "  (÷ echo = protocol ticks/s ÷ echo ticks/s, target ≥ 0.85; of floor = protocol ticks/s ÷ raw ticks/s, targets ≥ 1/4 at N = 10, ≥ 1/3 at 100, 500 and 1 000;
  start→tick: from starting the N agent processes to the world's first sample with every answer in; agent PSS: an agent's proportional set size (its shared binary split among the agents), the mean and the largest; world, all: the world's PSS and that of the world and every agent together;
  CPU µs/tick: the world's (its model, records and Zenoh router), the echo hub's (its router and session) + one agent's, the raw hub's + one child's, time on the CPU over the timed ticks; the world's less the echo hub's is the world's own share of a tick)"
        );
        println!("  binaries: {}", binary_sizes());
    }
    Ok(())
}
