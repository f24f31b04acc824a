//! How many agent processes this machine can hold, from what an agent was
//! measured to cost (docs/measurements.md: 14.0–14.3 MB resident and three
//! threads each) and what the machine has: memory available, the process and
//! thread limits, and the world's descriptor limit (its router holds one
//! socket per agent). `up` refuses, before it starts anything, a swarm that
//! would not fit, and says how far off it is.

use anyhow::bail;
use scentswarm_model::scenario::MAX_PROCESS_VEHICLES;

/// What an agent process costs in memory, bytes (resident, rounded up from
/// the 14.0–14.3 MB measured).
pub const AGENT_RSS_BYTES: u64 = 15 * 1024 * 1024;
/// Threads of an agent on the lean runtime.
pub const AGENT_THREADS: u64 = 3;
/// Descriptors the world keeps besides one per agent.
const WORLD_DESCRIPTORS: u64 = 256;

/// What the machine can hold, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct Capacity {
    /// Memory available (MemAvailable), bytes.
    pub memory_bytes: u64,
    /// The processes a user may run and the system's thread limit, as agents.
    pub processes: Option<u64>,
    /// Agents the world's open-file limit allows.
    pub descriptors: Option<u64>,
}

impl Capacity {
    /// This machine's, now.
    pub fn of_this_machine() -> Self {
        let memory_bytes = meminfo_kb("MemAvailable:").unwrap_or(0) * 1024;
        let nproc = limit(nix::sys::resource::Resource::RLIMIT_NPROC).map(|(soft, _)| soft);
        let threads = read_u64("/proc/sys/kernel/threads-max").map(|t| t / AGENT_THREADS);
        let pids = read_u64("/proc/sys/kernel/pid_max");
        let processes = [nproc, threads, pids].into_iter().flatten().min();
        let descriptors = limit(nix::sys::resource::Resource::RLIMIT_NOFILE)
            .map(|(_, hard)| hard.saturating_sub(WORLD_DESCRIPTORS));
        Self {
            memory_bytes,
            processes,
            descriptors,
        }
    }

    /// The most agents it holds.
    pub fn agents(&self) -> u64 {
        let by_memory = self.memory_bytes / AGENT_RSS_BYTES;
        [Some(by_memory), self.processes, self.descriptors]
            .into_iter()
            .flatten()
            .min()
            .unwrap_or(by_memory)
            .min(MAX_PROCESS_VEHICLES as u64)
    }

    /// Fails, with the numbers, unless `agents` fit (or `force`).
    pub fn check(&self, agents: usize, force: bool) -> anyhow::Result<()> {
        let n = agents as u64;
        if n <= self.agents() || (force && agents <= MAX_PROCESS_VEHICLES) {
            return Ok(());
        }
        let gib = |b: u64| b as f64 / (1u64 << 30) as f64;
        let mut why = vec![format!(
            "{:.1} GiB of memory available at {} MiB an agent",
            gib(self.memory_bytes),
            AGENT_RSS_BYTES >> 20
        )];
        if let Some(p) = self.processes {
            why.push(format!("{p} processes"));
        }
        if let Some(d) = self.descriptors {
            why.push(format!("{d} descriptors for the world's router"));
        }
        let beyond = if agents > MAX_PROCESS_VEHICLES {
            format!(
                "; a distributed run has at most {MAX_PROCESS_VEHICLES} agents, whatever the machine"
            )
        } else {
            " (or pass --force)".to_string()
        };
        bail!(
            "{agents} agent processes need about {:.1} GiB, and this machine holds about {} of \
             them ({}): run the scenario in process with `scentswarm sim`, or spread it over \
             more machines{beyond}",
            gib(n * AGENT_RSS_BYTES),
            self.agents(),
            why.join(", ")
        )
    }
}

/// A resource's soft and hard limits (none when unlimited or unknown).
fn limit(r: nix::sys::resource::Resource) -> Option<(u64, u64)> {
    let (soft, hard) = nix::sys::resource::getrlimit(r).ok()?;
    let known = |v: u64| (v != nix::sys::resource::RLIM_INFINITY).then_some(v);
    Some((known(soft)?, known(hard).unwrap_or(u64::MAX)))
}

fn read_u64(path: &str) -> Option<u64> {
    std::fs::read_to_string(path).ok()?.trim().parse().ok()
}

/// A `/proc/meminfo` line's figure, kB.
fn meminfo_kb(key: &str) -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with(key))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_swarm_too_big_is_refused_with_the_numbers() {
        let c = Capacity {
            memory_bytes: 24 << 30,
            processes: Some(100_000),
            descriptors: Some(1 << 20),
        };
        assert_eq!(c.agents(), (24u64 << 30) / AGENT_RSS_BYTES);
        assert!(c.check(1000, false).is_ok());
        let e = c.check(100_000, false).expect_err("too many").to_string();
        assert!(
            e.contains("100000 agent processes") && e.contains("holds about 1638"),
            "{e}"
        );
        assert!(
            e.contains("24.0 GiB") && e.contains("scentswarm sim"),
            "{e}"
        );
        assert!(c.check(5000, true).is_ok(), "--force");
        assert!(
            c.check(100_000, true).is_err(),
            "not beyond the router's sessions"
        );
        let few = Capacity {
            processes: Some(300),
            ..c
        };
        assert_eq!(few.agents(), 300);
        assert!(Capacity::of_this_machine().memory_bytes > 0);
    }
}
