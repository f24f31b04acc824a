//! Starting and stopping the `world` and `agent` processes that sit beside the
//! `scentswarm` binary: spawn with logs, SIGTERM then SIGKILL, read their memory.

use anyhow::{Context, bail};
use nix::sys::signal::{Signal, kill};
use nix::unistd::Pid;
use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// Path of a binary installed beside this one (`target/release/world`, …).
pub fn beside(name: &str) -> anyhow::Result<PathBuf> {
    let me = std::env::current_exe().context("cannot find the scentswarm binary's own path")?;
    let dir = me
        .parent()
        .context("the scentswarm binary has no directory")?;
    // Integration tests run from target/<profile>/deps: the binaries are one up.
    for d in [dir, dir.parent().unwrap_or(dir)] {
        let p = d.join(name);
        if p.is_file() {
            return Ok(p);
        }
    }
    bail!(
        "cannot find the `{name}` binary beside {} (build the whole workspace: cargo build --release)",
        me.display()
    )
}

/// Where a child's stdout and stderr go: appended to the log, so a restarted
/// process keeps its earlier lines.
fn log_to(path: Option<&Path>) -> anyhow::Result<(Stdio, Stdio)> {
    match path {
        Some(p) => {
            let f = File::options()
                .create(true)
                .append(true)
                .open(p)
                .with_context(|| format!("cannot create the log {}", p.display()))?;
            let g = f
                .try_clone()
                .with_context(|| format!("cannot share the log {}", p.display()))?;
            Ok((Stdio::from(f), Stdio::from(g)))
        }
        None => Ok((Stdio::null(), Stdio::null())),
    }
}

/// Starts `program args…` with its output in `log` (or discarded), stdin closed.
pub fn spawn(
    program: &Path,
    args: &[String],
    env: &[(&str, &str)],
    log: Option<&Path>,
) -> anyhow::Result<Child> {
    let (out, err) = log_to(log)?;
    let mut cmd = Command::new(program);
    cmd.args(args).stdin(Stdio::null()).stdout(out).stderr(err);
    for (k, v) in env {
        cmd.env(k, v);
    }
    cmd.spawn()
        .with_context(|| format!("cannot start {}", program.display()))
}

/// Asks a child to stop with SIGTERM, waits up to `grace`, then kills it.
/// Returns its exit status if it ended by itself.
pub fn stop(child: &mut Child, grace: Duration) -> Option<std::process::ExitStatus> {
    if let Ok(Some(st)) = child.try_wait() {
        return Some(st);
    }
    if let Ok(pid) = i32::try_from(child.id()) {
        let _ = kill(Pid::from_raw(pid), Signal::SIGTERM);
    }
    let until = Instant::now() + grace;
    while Instant::now() < until {
        if let Ok(Some(st)) = child.try_wait() {
            return Some(st);
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let _ = child.kill();
    child.wait().ok()
}

/// Stops many children: SIGTERM to all first, then waits for each.
pub fn stop_all(children: &mut [Child], grace: Duration) {
    for c in children.iter() {
        if let Ok(pid) = i32::try_from(c.id()) {
            let _ = kill(Pid::from_raw(pid), Signal::SIGTERM);
        }
    }
    for c in children.iter_mut() {
        stop(c, grace);
    }
}

/// Resident memory of a process, kB, from /proc.
pub fn rss_kb(pid: u32) -> Option<u64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.split_whitespace().next())
        .and_then(|v| v.parse().ok())
}

/// A TCP port on loopback that nothing listens on right now.
pub fn free_port() -> anyhow::Result<u16> {
    let l = std::net::TcpListener::bind("127.0.0.1:0")
        .context("cannot find a free port on 127.0.0.1")?;
    Ok(l.local_addr().context("local address")?.port())
}
