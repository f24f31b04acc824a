//! The test kit: what every crate's tests that start processes share, so
//! that none of them runs on luck (tests/README.md lists it with the Python
//! kit's twins).
//!
//! - [`bin`]: a binary of the workspace, built beside the test.
//! - [`free_port`]: a loopback port reserved for this test process
//!   ([`scentswarm_net::ports`]: no bind-drop-reuse race).
//! - [`run_name`]: a `{run}` no other test uses.
//! - [`Proc`]: a child that holds this test's lifeline (it ends if the test
//!   process dies) and is stopped as Ctrl-C does when dropped.
//! - [`wait_for`]: a condition polled until a deadline, never a fixed sleep.
//! - [`events`]: events.jsonl read strictly (a missing file or a bad line
//!   fails the test, so "no such event" cannot pass on an empty log).
//! - [`Pid`] and [`descendants`]: processes found by their id and start time
//!   (never by name), and whether any of them is left.

use nix::sys::signal::{Signal, kill};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::{Duration, Instant};

/// A binary of the workspace, built beside the test (cargo builds the
/// binaries of every package that has integration tests into
/// `target/<profile>/`, one up from the test's `deps/`).
pub fn bin(name: &str) -> PathBuf {
    let exe = std::env::current_exe().expect("test binary path");
    let dir = exe
        .parent()
        .and_then(Path::parent)
        .expect("target/<profile>");
    let p = dir.join(name);
    assert!(
        p.is_file(),
        "{} is missing: run `cargo build --release` or `cargo test --workspace --release`",
        p.display()
    );
    p
}

/// A loopback port reserved for this test process until it ends.
pub fn free_port() -> u16 {
    scentswarm_net::ports::reserve().expect("a loopback port")
}

/// A run name no other test uses.
pub fn run_name(tag: &str) -> String {
    static N: AtomicU32 = AtomicU32::new(0);
    format!(
        "{tag}{}x{}",
        std::process::id(),
        N.fetch_add(1, Ordering::Relaxed)
    )
}

/// The lean Zenoh runtime the launcher gives agents.
pub const LEAN: &str = scentswarm_net::runtime::LEAN_ZENOH_RUNTIME;

/// Polls `f` until it gives a value, failing after `timeout`.
pub fn wait_for<T>(what: &str, timeout: Duration, mut f: impl FnMut() -> Option<T>) -> T {
    let until = Instant::now() + timeout;
    loop {
        if let Some(v) = f() {
            return v;
        }
        assert!(
            Instant::now() < until,
            "timed out after {timeout:?} waiting for {what}"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// events.jsonl of run directory `dir`, each line a JSON value. A missing
/// file or a line that is not JSON fails the test.
pub fn events(dir: &Path) -> Vec<Value> {
    let path = dir.join("events.jsonl");
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    text.lines()
        .enumerate()
        .map(|(i, l)| {
            serde_json::from_str(l)
                .unwrap_or_else(|e| panic!("{} line {}: {e}: {l}", path.display(), i + 1))
        })
        .collect()
}

/// A child process of the test. It holds the test process's lifeline
/// ([`scentswarm_net::lifeline`]), so it ends even if the test process is
/// killed; dropped, it is stopped as Ctrl-C does, and killed only if it has
/// not stopped 10 s later (a test that fails half way must not leave an
/// `up`'s agents running).
pub struct Proc {
    /// The process.
    pub child: Child,
    /// What it is, for messages.
    pub name: String,
}

impl Proc {
    /// Starts `program args…` with its output in `log` (or discarded).
    pub fn start(program: &Path, args: &[&str], log: Option<&Path>) -> Proc {
        Self::start_with(program, args, log, &[])
    }

    /// [`Proc::start`] with these environment variables besides.
    pub fn start_with(
        program: &Path,
        args: &[&str],
        log: Option<&Path>,
        env: &[(&str, &str)],
    ) -> Proc {
        let mut cmd = Command::new(program);
        cmd.args(args).env("ZENOH_RUNTIME", LEAN);
        for (k, v) in env {
            cmd.env(k, v);
        }
        scentswarm_net::lifeline::hand_to(&mut cmd).expect("the test's lifeline");
        match log {
            Some(p) => {
                let f = std::fs::File::create(p).expect("log file");
                cmd.stdout(f.try_clone().expect("dup")).stderr(f);
            }
            None => {
                cmd.stdout(Stdio::null()).stderr(Stdio::null());
            }
        }
        let child = cmd
            .spawn()
            .unwrap_or_else(|e| panic!("start {}: {e}", program.display()));
        Proc {
            child,
            name: program.display().to_string(),
        }
    }

    /// Its process id.
    pub fn pid(&self) -> nix::unistd::Pid {
        nix::unistd::Pid::from_raw(i32::try_from(self.child.id()).expect("pid fits"))
    }

    /// Sends it `s`.
    pub fn signal(&self, s: Signal) {
        let _ = kill(self.pid(), s);
    }

    /// Waits for the process to exit, up to `timeout`.
    pub fn wait_exit(&mut self, timeout: Duration) -> ExitStatus {
        let until = Instant::now() + timeout;
        loop {
            if let Some(st) = self.child.try_wait().expect("try_wait") {
                return st;
            }
            assert!(
                Instant::now() < until,
                "{} did not exit within {timeout:?}",
                self.name
            );
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    /// Whether it still runs.
    pub fn is_running(&mut self) -> bool {
        matches!(self.child.try_wait(), Ok(None))
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        if !self.is_running() {
            return;
        }
        self.signal(Signal::SIGINT);
        let until = Instant::now() + Duration::from_secs(10);
        while self.is_running() && Instant::now() < until {
            std::thread::sleep(Duration::from_millis(20));
        }
        if self.is_running() {
            let _ = self.child.kill();
        }
        let _ = self.child.wait();
    }
}

/// One process, known by its id and its start time (so that an id the
/// kernel gives to a new process later is not taken for it).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Pid {
    /// The process id.
    pub pid: u32,
    /// Its start time, clock ticks after boot (/proc/PID/stat, field 22).
    pub started: u64,
}

/// /proc/PID/stat's fields after the command's closing parenthesis (field 3,
/// the state, first).
fn stat_fields(pid: u32) -> Option<Vec<String>> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    let rest = stat.get(stat.rfind(')')? + 1..)?;
    Some(rest.split_whitespace().map(String::from).collect())
}

impl Pid {
    /// The process `pid` now, if there is one.
    pub fn of(pid: u32) -> Option<Pid> {
        let f = stat_fields(pid)?;
        Some(Pid {
            pid,
            started: f.get(19)?.parse().ok()?,
        })
    }

    /// Whether this very process still runs (a zombie has ended: it only
    /// waits for its parent to read its status).
    pub fn is_alive(&self) -> bool {
        stat_fields(self.pid).is_some_and(|f| {
            f.get(19).and_then(|s| s.parse().ok()) == Some(self.started)
                && !matches!(f.first().map(String::as_str), Some("Z" | "X"))
        })
    }

    /// Its command line, for messages.
    pub fn command(&self) -> String {
        std::fs::read(format!("/proc/{}/cmdline", self.pid))
            .map(|b| String::from_utf8_lossy(&b).replace('\0', " "))
            .unwrap_or_default()
    }
}

/// Every process below `root` now (its children, theirs, and so on), alive.
pub fn descendants(root: u32) -> Vec<Pid> {
    let mut parent_of: Vec<(u32, u32)> = Vec::new();
    if let Ok(dir) = std::fs::read_dir("/proc") {
        for e in dir.flatten() {
            let Some(pid) = e.file_name().to_str().and_then(|s| s.parse::<u32>().ok()) else {
                continue;
            };
            if let Some(ppid) = stat_fields(pid).and_then(|f| f.get(1)?.parse().ok()) {
                parent_of.push((pid, ppid));
            }
        }
    }
    let mut found = vec![root];
    let mut i = 0;
    while i < found.len() {
        let p = found[i];
        found.extend(parent_of.iter().filter(|(_, pp)| *pp == p).map(|(c, _)| *c));
        i += 1;
    }
    found
        .into_iter()
        .skip(1)
        .filter_map(Pid::of)
        .filter(Pid::is_alive)
        .collect()
}

/// Waits up to `timeout` for every one of `procs` to end; fails naming
/// those left, with their command lines.
pub fn assert_all_gone(what: &str, procs: &[Pid], timeout: Duration) {
    let until = Instant::now() + timeout;
    loop {
        let left: Vec<&Pid> = procs.iter().filter(|p| p.is_alive()).collect();
        if left.is_empty() {
            return;
        }
        if Instant::now() >= until {
            let lines: Vec<String> = left
                .iter()
                .map(|p| format!("  {} {}", p.pid, p.command()))
                .collect();
            panic!(
                "{what}: {} of {} processes still run after {timeout:?}:\n{}",
                left.len(),
                procs.len(),
                lines.join("\n")
            );
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_child_is_found_below_its_parent_and_seen_gone_once_it_ends() {
        let mut sleeper = Command::new("sleep")
            .arg("30")
            .spawn()
            .expect("sleep starts");
        let me = std::process::id();
        let below = descendants(me);
        let it = below
            .iter()
            .find(|p| p.pid == sleeper.id())
            .copied()
            .expect("the child is below this process");
        assert!(it.is_alive());
        sleeper.kill().expect("kill");
        // Killed but not yet reaped: a zombie counts as gone.
        assert_all_gone("the sleeper", &[it], Duration::from_secs(5));
        let _ = sleeper.wait();
        // The same id with another start time is another process.
        let other = Pid {
            started: it.started + 1,
            ..it
        };
        assert!(!other.is_alive());
    }

    #[test]
    fn events_fail_on_a_missing_file_and_on_a_bad_line() {
        let dir = std::env::temp_dir().join(run_name("kit-events"));
        std::fs::create_dir_all(&dir).expect("dir");
        let missing = std::panic::catch_unwind(|| events(&dir));
        assert!(missing.is_err(), "a missing events.jsonl read as no events");
        std::fs::write(dir.join("events.jsonl"), "{\"event\":\"a\"}\nnot json\n").expect("write");
        let bad = std::panic::catch_unwind(|| events(&dir));
        assert!(bad.is_err(), "a bad line was skipped");
        std::fs::write(dir.join("events.jsonl"), "{\"event\":\"a\"}\n").expect("write");
        assert_eq!(events(&dir).len(), 1);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
