//! How many agent processes this machine can hold, from what an agent
//! really costs and what the machine has, each limit read in one place:
//!
//! - memory: an agent's *private* memory (its own pages; docs/measurements.md:
//!   about 1.4 MB each, counted here as [`AGENT_PRIVATE_BYTES`]), plus one copy
//!   of the agent binary, whose pages every agent shares; not its resident
//!   size, which counts that shared binary once per agent;
//! - threads: every thread takes a process id, so `kernel.pid_max` and
//!   `kernel.threads-max` bound agents × [`AGENT_THREADS`] plus the threads
//!   already running and the start-up wave's extra ones;
//! - descriptors: the world's router holds one socket per agent, within its
//!   open-file limit (the soft limit is raised to the hard one at start);
//! - sessions: the router admits at most [`MAX_SESSIONS`].
//!
//! `up` refuses, before it starts anything, a swarm that would not fit, in one
//! sentence naming the limit that binds and what to raise.

use anyhow::bail;
use scentswarm_model::scenario::MAX_PROCESS_VEHICLES;
use scentswarm_net::router::MAX_SESSIONS;

/// What one more agent process costs in memory, bytes: its private pages
/// (1.4 MB measured, docs/measurements.md), rounded up with room for its
/// queues under load.
pub const AGENT_PRIVATE_BYTES: u64 = 2 * 1024 * 1024;
/// CPU an agent process takes for one sample at realtime, s: its Sense
/// read, its controller, its Cmd written, and the wake-ups around them
/// (`scentswarm bench scale`: 0.25–0.35 ms a sample on a 2-core machine,
/// docs/measurements.md).
pub const AGENT_CPU_S_PER_SAMPLE: f64 = 300e-6;
/// CPU the world (its model, records and Zenoh router) takes for one
/// vehicle's sample at realtime, s (the same runs: 60–80 µs).
pub const WORLD_CPU_S_PER_VEHICLE: f64 = 70e-6;
/// The share of the cores past which a realtime swarm is warned of.
const CPU_SHARE: f64 = 0.8;

/// A warning, if `agents` agent processes and their world sampled
/// `samples_per_s` times a second (realtime) need more than a safe share of
/// `cores`: then Senses and Cmds wait for the CPU and commands come late or
/// are lost. Machines differ, so this warns and does not refuse.
pub fn cpu_warning(agents: usize, samples_per_s: f64, cores: usize) -> Option<String> {
    let need = agents as f64 * (AGENT_CPU_S_PER_SAMPLE + WORLD_CPU_S_PER_VEHICLE) * samples_per_s;
    (need > CPU_SHARE * cores as f64).then(|| {
        format!(
            "warning: {agents} agents sampled {samples_per_s} times a second need about {need:.1} of \
             this machine's {cores} cores (about {:.2} ms of CPU an agent and {:.2} ms of the \
             world's a vehicle, each sample, as measured on 2 cores: docs/measurements.md); \
             expect late and lost commands, or run them in lockstep, at a lower --speed, or over \
             more machines (scentswarm host)",
            AGENT_CPU_S_PER_SAMPLE * 1e3,
            WORLD_CPU_S_PER_VEHICLE * 1e3
        )
    })
}

/// Threads of a running agent: its own and Zenoh's one worker (the lean
/// runtime, on which the agent runs its code: `block_on_zenoh`).
pub const AGENT_THREADS: u64 = 2;
/// Threads taken for a while by the agents of one start-up wave: each has a
/// third for its first seconds (a blocking thread for its connection).
const STARTING_THREADS: u64 = crate::launch::supervise::START_WINDOW as u64;
/// Descriptors the world keeps besides one per agent.
const WORLD_DESCRIPTORS: u64 = 256;
/// Threads the world, `up` and the view take besides the agents'.
const RUN_THREADS: u64 = 64;

/// What the machine has, read once.
#[derive(Debug, Clone, PartialEq)]
pub struct Capacity {
    /// Memory available (MemAvailable), bytes.
    pub memory_bytes: u64,
    /// The agent binary's size, bytes: mapped once for all the agents.
    pub binary_bytes: u64,
    /// `kernel.pid_max`: every thread takes an id below it.
    pub pid_max: Option<u64>,
    /// `kernel.threads-max`.
    pub threads_max: Option<u64>,
    /// Threads running on the machine now.
    pub threads_now: u64,
    /// The open-file limit the world gets: this process's hard limit (its
    /// soft limit is raised to it at start, and the world inherits it).
    pub descriptors: Option<u64>,
}

/// One limit, as a number of agents and the sentence that names it.
#[derive(Debug, Clone, PartialEq)]
pub struct Limit {
    /// Agents it allows.
    pub agents: u64,
    /// What it is and what to raise, as a sentence's clause.
    pub says: String,
}

impl Capacity {
    /// This machine's, now.
    pub fn of_this_machine() -> Self {
        let binary_bytes = crate::launch::procs::beside("agent")
            .ok()
            .and_then(|p| std::fs::metadata(p).ok())
            .map_or(32 << 20, |m| m.len());
        Self {
            memory_bytes: meminfo_kb("MemAvailable:").unwrap_or(0) * 1024,
            binary_bytes,
            pid_max: read_u64("/proc/sys/kernel/pid_max"),
            threads_max: read_u64("/proc/sys/kernel/threads-max"),
            threads_now: threads_running().unwrap_or(0),
            descriptors: limit(nix::sys::resource::Resource::RLIMIT_NOFILE).map(|(_, hard)| hard),
        }
    }

    /// Every limit, each as the agents it allows.
    pub fn limits(&self) -> Vec<Limit> {
        let gib = |b: u64| b as f64 / (1u64 << 30) as f64;
        let mut v = vec![Limit {
            agents: self.memory_bytes.saturating_sub(self.binary_bytes) / AGENT_PRIVATE_BYTES,
            says: format!(
                "its {:.1} GiB of available memory hold about that many at {} MiB of private memory \
                 an agent (plus one {} MB copy of the binary they share)",
                gib(self.memory_bytes),
                AGENT_PRIVATE_BYTES >> 20,
                self.binary_bytes >> 20
            ),
        }];
        let threads = |name: &str, max: u64| Limit {
            agents: max.saturating_sub(self.threads_now + RUN_THREADS + STARTING_THREADS)
                / AGENT_THREADS,
            says: format!(
                "{name} is {max}, every thread takes one, {} are running already and an agent has \
                 {AGENT_THREADS} (one more in its first seconds): raise it (sysctl -w {name}=N)",
                self.threads_now
            ),
        };
        v.extend(self.pid_max.map(|m| threads("kernel.pid_max", m)));
        v.extend(self.threads_max.map(|m| threads("kernel.threads-max", m)));
        v.extend(self.descriptors.map(|hard| Limit {
            agents: hard.saturating_sub(WORLD_DESCRIPTORS),
            says: format!(
                "the world's router holds a descriptor per agent and the open-file limit is {hard} \
                 (hard): raise the hard limit (ulimit -Hn, or LimitNOFILE= for a service)"
            ),
        }));
        v.push(Limit {
            agents: (MAX_SESSIONS as u64)
                .saturating_sub(16)
                .min(MAX_PROCESS_VEHICLES as u64),
            says: format!(
                "the world's router admits {MAX_SESSIONS} Zenoh sessions, its own and its tools' among them"
            ),
        });
        v
    }

    /// The limit that binds: the one that allows the fewest agents.
    pub fn binding(&self) -> Limit {
        self.limits()
            .into_iter()
            .min_by_key(|l| l.agents)
            .unwrap_or(Limit {
                agents: 0,
                says: "nothing is known of this machine".into(),
            })
    }

    /// The most agents it holds.
    pub fn agents(&self) -> u64 {
        self.binding().agents
    }

    /// Fails, in one sentence naming the limit that binds, unless `agents`
    /// fit (or `force`, within the router's sessions).
    pub fn check(&self, agents: usize, force: bool) -> anyhow::Result<()> {
        let n = agents as u64;
        let b = self.binding();
        let sessions = agents <= MAX_PROCESS_VEHICLES && n + 16 <= MAX_SESSIONS as u64;
        if n <= b.agents || (force && sessions) {
            return Ok(());
        }
        bail!(
            "{agents} agent processes do not fit on this machine, which holds about {} of them: {}; \
             run the scenario in process with `scentswarm sim`, or spread it over more machines \
             (`scentswarm host`){}",
            b.agents,
            b.says,
            if sessions { " (or pass --force)" } else { "" }
        )
    }
}

/// Threads (kernel scheduling entities) on the machine now, from
/// /proc/loadavg's `running/total`.
fn threads_running() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/loadavg").ok()?;
    s.split_whitespace().nth(3)?.split('/').nth(1)?.parse().ok()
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
    #[test]
    fn a_realtime_swarm_past_the_cores_is_warned_of_and_one_within_them_is_not() {
        assert_eq!(super::cpu_warning(1_000, 1.0, 2), None);
        let w = super::cpu_warning(10_000, 1.0, 2).expect("10 000 at 1 Hz on 2 cores");
        assert!(
            w.contains("need about 3.7 of this machine's 2 cores"),
            "{w}"
        );
        assert!(super::cpu_warning(10_000, 0.1, 2).is_none(), "at ×0.1");
        assert!(super::cpu_warning(2_000, 4.0, 2).is_some(), "at ×4");
    }

    use super::*;

    /// This machine as the issue measured it: 24 GiB, pid_max 32 768,
    /// 20 000 descriptors.
    fn like_here() -> Capacity {
        Capacity {
            memory_bytes: 23 << 30,
            binary_bytes: 20 << 20,
            pid_max: Some(32_768),
            threads_max: Some(192_690),
            threads_now: 400,
            descriptors: Some(20_000),
        }
    }

    #[test]
    fn ten_thousand_agents_fit_here_and_the_binding_limit_is_named() {
        let c = like_here();
        assert!(c.check(10_000, false).is_ok(), "{:?}", c.limits());
        // (23 GiB − the 20 MB binary) / 2 MiB: memory binds before pid_max's
        // (32 768 − 400 − 64 − 256) / 2 threads = 16 024.
        assert_eq!(
            c.agents(),
            ((23u64 << 30) - (20 << 20)) / AGENT_PRIVATE_BYTES
        );
        let e = c.check(12_000, false).expect_err("too many").to_string();
        assert!(
            e.starts_with(
                "12000 agent processes do not fit on this machine, which holds about 11766"
            ),
            "{e}"
        );
        assert!(e.contains("23.0 GiB of available memory"), "{e}");
        assert!(e.contains("(or pass --force)"), "{e}");
        assert!(c.check(12_000, true).is_ok(), "--force");
        let threads = Capacity {
            pid_max: Some(20_000),
            ..like_here()
        };
        assert_eq!(threads.agents(), (20_000 - 400 - 64 - 256) / 2);
        let e = threads
            .check(10_000, false)
            .expect_err("threads")
            .to_string();
        assert!(
            e.contains("kernel.pid_max is 20000") && e.contains("sysctl"),
            "{e}"
        );
    }

    #[test]
    fn each_limit_can_be_the_one_that_binds() {
        let memory = Capacity {
            memory_bytes: 4 << 30,
            ..like_here()
        };
        let e = memory.check(5_000, false).expect_err("memory").to_string();
        assert!(
            e.contains("4.0 GiB of available memory") && e.contains("2 MiB"),
            "{e}"
        );
        assert_eq!(
            memory.agents(),
            ((4u64 << 30) - (20 << 20)) / AGENT_PRIVATE_BYTES
        );
        let files = Capacity {
            descriptors: Some(4_096),
            ..like_here()
        };
        let e = files
            .check(5_000, false)
            .expect_err("descriptors")
            .to_string();
        assert!(
            e.contains("open-file limit is 4096") && e.contains("ulimit -Hn"),
            "{e}"
        );
        let big = Capacity {
            memory_bytes: 1 << 40,
            pid_max: Some(4_194_304),
            threads_max: Some(1 << 30),
            descriptors: Some(1 << 20),
            ..like_here()
        };
        let e = big.check(100_000, true).expect_err("sessions").to_string();
        assert!(e.contains("admits 65536 Zenoh sessions"), "{e}");
        assert!(
            !e.contains("--force"),
            "beyond the sessions no flag helps: {e}"
        );
    }

    #[test]
    fn this_machine_is_read() {
        let c = Capacity::of_this_machine();
        assert!(c.memory_bytes > 0 && c.threads_now > 0, "{c:?}");
        assert!(c.pid_max.is_some(), "{c:?}");
    }
}
