//! Starting and stopping the `world` and `agent` processes that sit beside the
//! `scentswarm` binary: each started as a [`Process`] this launcher owns (its
//! log, its lifeline, stopped when dropped), SIGTERM then SIGKILL, their memory
//! and CPU read from /proc.

use anyhow::{Context, bail};
use nix::sys::signal::{Signal, kill};
use nix::unistd::Pid;
use scentswarm_net::lifeline;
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

/// How long a [`Process`] dropped while running is given to stop after
/// SIGTERM before it is killed.
pub const DROP_GRACE: Duration = Duration::from_secs(5);

/// A child process this launcher owns. It holds the launcher's lifeline, so
/// it stops by itself when the launcher's process ends however it ends (even
/// by SIGKILL); and dropping it stops it (SIGTERM, then SIGKILL after
/// [`DROP_GRACE`]), so no early return leaves it running. It derefs to the
/// [`Child`] for its pid and status.
#[derive(Debug)]
pub struct Process {
    child: Child,
}

impl std::ops::Deref for Process {
    type Target = Child;
    fn deref(&self) -> &Child {
        &self.child
    }
}

impl std::ops::DerefMut for Process {
    fn deref_mut(&mut self) -> &mut Child {
        &mut self.child
    }
}

impl Drop for Process {
    fn drop(&mut self) {
        stop(self, DROP_GRACE);
    }
}

/// Starts `program args…` with its output in `log` (or discarded), holding
/// this launcher's lifeline on its standard input.
pub fn spawn(
    program: &Path,
    args: &[String],
    env: &[(&str, &str)],
    log: Option<&Path>,
) -> anyhow::Result<Process> {
    let (out, err) = log_to(log)?;
    let mut cmd = Command::new(program);
    cmd.args(args).stdout(out).stderr(err);
    lifeline::hand_to(&mut cmd).context("cannot hand a child its lifeline")?;
    for (k, v) in env {
        cmd.env(k, v);
    }
    let child = cmd
        .spawn()
        .with_context(|| format!("cannot start {}", program.display()))?;
    Ok(Process { child })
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

/// Stops many children: SIGTERM to all first, then waits up to `grace` for
/// them all together, and kills those still running.
pub fn stop_all(children: &mut [Process], grace: Duration) {
    for c in children.iter_mut() {
        if let Ok(None) = c.try_wait()
            && let Ok(pid) = i32::try_from(c.id())
        {
            let _ = kill(Pid::from_raw(pid), Signal::SIGTERM);
        }
    }
    let until = Instant::now() + grace;
    loop {
        let mut running = 0;
        for c in children.iter_mut() {
            if let Ok(None) = c.try_wait() {
                running += 1;
            }
        }
        if running == 0 || Instant::now() >= until {
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    for c in children.iter_mut() {
        if let Ok(None) = c.try_wait() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// CPU time a process has used so far (all its threads now alive), s: the
/// nanoseconds on the CPU that /proc/PID/task/*/schedstat counts, or, where
/// the kernel keeps no schedstat, /proc/PID/stat's user and system time (in
/// clock ticks of 10 ms, too coarse for a short window).
pub fn cpu_s(pid: u32) -> Option<f64> {
    let tasks = std::fs::read_dir(format!("/proc/{pid}/task")).ok()?;
    let mut ns = 0u64;
    let mut read_any = false;
    for t in tasks.flatten() {
        let Ok(stat) = std::fs::read_to_string(t.path().join("schedstat")) else {
            continue;
        };
        if let Some(v) = stat
            .split_whitespace()
            .next()
            .and_then(|v| v.parse::<u64>().ok())
        {
            ns += v;
            read_any = true;
        }
    }
    if read_any {
        return Some(ns as f64 * 1e-9);
    }
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // After the command's closing parenthesis come fields 3 (the state) on;
    // utime and stime are fields 14 and 15.
    let fields: Vec<&str> = stat
        .get(stat.rfind(')')? + 1..)?
        .split_whitespace()
        .collect();
    let ticks: u64 = fields.get(11)?.parse::<u64>().ok()? + fields.get(12)?.parse::<u64>().ok()?;
    let per_s = nix::unistd::sysconf(nix::unistd::SysconfVar::CLK_TCK)
        .ok()
        .flatten()
        .filter(|&t| t > 0)?;
    Some(ticks as f64 / per_s as f64)
}

/// CPU time spent over a window of ticks: by this process (the hub) and by
/// its agents, read at the window's start and end.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CpuWindow {
    hub_s: f64,
    /// Each agent's, in order (NaN where unread).
    agents_s: Vec<f64>,
}

impl CpuWindow {
    /// The CPU time used so far by this process and by `agents`.
    pub fn read(agents: &[Process]) -> Self {
        Self {
            hub_s: scentswarm_world::node::state::own_cpu_s().unwrap_or(f64::NAN),
            agents_s: agents
                .iter()
                .map(|c| cpu_s(c.id()).unwrap_or(f64::NAN))
                .collect(),
        }
    }

    /// Microseconds of CPU per tick from `start` to `self` over `ticks`
    /// ticks: the hub's, and one agent's on average. NaN where a figure
    /// could not be read, or went down (an agent's thread that ended took
    /// its time with it).
    pub fn per_tick_us(&self, start: &Self, ticks: u32) -> (f64, f64) {
        let per = |s: f64| {
            if s >= 0.0 {
                s * 1e6 / f64::from(ticks.max(1))
            } else {
                f64::NAN
            }
        };
        let agents = if self.agents_s.is_empty() || self.agents_s.len() != start.agents_s.len() {
            f64::NAN
        } else {
            let spent: Vec<f64> = self
                .agents_s
                .iter()
                .zip(&start.agents_s)
                .map(|(b, a)| per(b - a))
                .collect();
            spent.iter().sum::<f64>() / spent.len() as f64
        };
        (per(self.hub_s - start.hub_s), agents)
    }
}

/// A loopback port reserved for this process (no other process of ours
/// takes it, and the kernel never hands it out): [`scentswarm_net::ports`].
pub fn free_port() -> anyhow::Result<u16> {
    scentswarm_net::ports::reserve()
}

/// A process's memory, kB, from /proc/PID/smaps_rollup.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct MemoryOf {
    /// Its proportional set size: each page it maps divided among the
    /// processes that map it (the agents' shared binary counted once over all
    /// of them), so that the processes' PSS add up to the memory they use.
    pub pss_kb: u64,
    /// Its private pages (clean and dirty): what one more such process costs.
    pub private_kb: u64,
}

/// [`MemoryOf`] process `pid`, if it still runs and may be read.
pub fn memory_of(pid: u32) -> Option<MemoryOf> {
    let text = std::fs::read_to_string(format!("/proc/{pid}/smaps_rollup")).ok()?;
    let kb = |key: &str| -> Option<u64> {
        text.lines()
            .find_map(|l| l.strip_prefix(key))
            .and_then(|v| v.split_whitespace().next())
            .and_then(|v| v.parse().ok())
    };
    Some(MemoryOf {
        pss_kb: kb("Pss:")?,
        private_kb: kb("Private_Clean:")? + kb("Private_Dirty:")?,
    })
}

/// Agents read at each [`Memory::sample`] at most: reading smaps_rollup
/// walks a process's mappings, too much to do for ten thousand agents
/// every two seconds. The readings rotate over the agents.
pub const MEMORY_SAMPLE: usize = 256;

/// The largest memory seen of a run's processes, MB, as proportional set
/// sizes (PSS: see [`MemoryOf`]): the world's, the agents' (the mean of one
/// reading and the largest one agent, with the mean of their private pages),
/// and all of them together.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Memory {
    /// The world process.
    pub world_mb: f64,
    /// The agents' mean, at the reading where it was largest.
    pub agent_mean_mb: f64,
    /// The largest one agent.
    pub agent_max_mb: f64,
    /// The agents' private memory, mean, at the reading where it was largest.
    pub agent_private_mb: f64,
    /// The world and every agent together (the agents read at a reading
    /// standing for all of them when there are more than [`MEMORY_SAMPLE`]).
    pub total_mb: f64,
    /// Agents read at the latest reading, and running then.
    pub read: (usize, usize),
    readings: usize,
}

impl Memory {
    /// Reads the world's and (up to [`MEMORY_SAMPLE`] of) the agents' memory
    /// now, a process that has just exited left out, and keeps each figure's
    /// largest.
    pub fn sample(&mut self, world: Option<u32>, agents: impl IntoIterator<Item = u32>) {
        let mb = |kb: u64| kb as f64 / 1024.0;
        let pids: Vec<u32> = agents.into_iter().collect();
        let step = pids.len().div_ceil(MEMORY_SAMPLE).max(1);
        let offset = self.readings % step;
        self.readings += 1;
        let read: Vec<MemoryOf> = pids
            .iter()
            .skip(offset)
            .step_by(step)
            .filter_map(|&p| memory_of(p))
            .collect();
        let w = world.and_then(memory_of).map_or(0, |m| m.pss_kb);
        self.world_mb = self.world_mb.max(mb(w));
        self.read = (read.len(), pids.len());
        if read.is_empty() {
            self.total_mb = self.total_mb.max(mb(w));
            return;
        }
        let n = read.len() as f64;
        let mean = mb(read.iter().map(|m| m.pss_kb).sum::<u64>()) / n;
        let private = mb(read.iter().map(|m| m.private_kb).sum::<u64>()) / n;
        let largest = read.iter().map(|m| m.pss_kb).max().unwrap_or(0);
        self.agent_mean_mb = self.agent_mean_mb.max(mean);
        self.agent_private_mb = self.agent_private_mb.max(private);
        self.agent_max_mb = self.agent_max_mb.max(mb(largest));
        self.total_mb = self.total_mb.max(mb(w) + mean * pids.len() as f64);
    }

    /// [`Memory::sample`] of child processes.
    pub fn sample_children(&mut self, world: Option<&Process>, agents: &[Process]) {
        self.sample(world.map(|w| w.id()), agents.iter().map(|a| a.id()));
    }

    /// One line for a summary.
    pub fn line(&self) -> String {
        let (read, of) = self.read;
        let sampled = if read < of {
            format!("; {read} of {of} agents read each time")
        } else {
            String::new()
        };
        format!(
            "memory at its largest (PSS: shared pages split among the processes): world {:.1} MB, \
             agents {:.1} MB each (largest {:.1} MB; {:.1} MB of it private), {:.1} MB in all{sampled}",
            self.world_mb,
            self.agent_mean_mb,
            self.agent_max_mb,
            self.agent_private_mb,
            self.total_mb
        )
    }
}

#[cfg(test)]
mod tests {
    use super::Memory;

    #[test]
    fn memory_keeps_each_figures_largest_and_counts_this_process() {
        let me = std::process::id();
        let mut m = Memory::default();
        m.sample(Some(me), [me, me]);
        let one = super::memory_of(me).expect("this process's memory");
        assert!(one.pss_kb > 0 && one.private_kb > 0, "{one:?}");
        let one = one.pss_kb as f64 / 1024.0;
        assert!(
            m.world_mb > 0.5 * one && m.world_mb < 2.0 * one,
            "{m:?} vs {one}"
        );
        assert!((m.agent_mean_mb - m.agent_max_mb).abs() < 1.0, "{m:?}");
        assert!(
            m.agent_private_mb > 0.0 && m.agent_private_mb <= m.agent_max_mb + 1.0,
            "{m:?}"
        );
        assert!(m.total_mb >= 2.5 * m.world_mb.min(m.agent_mean_mb), "{m:?}");
        assert_eq!(m.read, (2, 2));
        let before = m;
        // A process that is gone is left out and lowers nothing.
        m.sample(None, [u32::MAX]);
        assert_eq!(
            (m.world_mb, m.agent_mean_mb, m.total_mb),
            (before.world_mb, before.agent_mean_mb, before.total_mb)
        );
        assert!(
            m.line().contains("MB in all") && m.line().contains("PSS"),
            "{}",
            m.line()
        );
    }

    #[test]
    fn many_agents_are_read_in_a_rotating_sample_that_stands_for_all() {
        let me = std::process::id();
        let mut m = Memory::default();
        let many = vec![me; 3 * super::MEMORY_SAMPLE];
        m.sample(None, many.iter().copied());
        assert_eq!(m.read, (super::MEMORY_SAMPLE, many.len()));
        assert!(
            m.total_mb > 0.9 * m.agent_mean_mb * many.len() as f64,
            "the sample stands for every agent: {m:?}"
        );
        assert!(m.line().contains("256 of 768 agents read"), "{}", m.line());
    }

    #[test]
    fn cpu_time_grows_with_work_and_is_read_per_tick() {
        let me = std::process::id();
        let before = super::CpuWindow::read(&[]);
        let t0 = super::cpu_s(me).expect("this process's CPU time");
        let spin = std::time::Instant::now();
        let mut x = 0u64;
        while spin.elapsed() < std::time::Duration::from_millis(300) {
            x = std::hint::black_box(x.wrapping_mul(31).wrapping_add(7));
        }
        let t1 = super::cpu_s(me).expect("this process's CPU time");
        assert!(t1 - t0 > 0.1, "{t0} then {t1}");
        let after = super::CpuWindow::read(&[]);
        let (hub, agent) = after.per_tick_us(&before, 10);
        assert!(hub > 1e4, "{hub} µs a tick");
        assert!(
            before.per_tick_us(&after, 10).0.is_nan(),
            "time does not go back"
        );
        assert!(agent.is_nan(), "no agents were read");
        assert_eq!(super::cpu_s(u32::MAX), None);
    }
}
