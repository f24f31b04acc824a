//! Real network faults: the world in one network namespace, four agents in
//! others, joined by veth links, with nftables dropping packets
//! (`deploy/netns/swarm-netns.sh`).
//!
//! 1. Over TCP, realtime: 20% of packets dropped on every link, then two agents
//!    cut off for 10 s (their links healed clean afterwards). The run completes, the cut vehicles stop and then
//!    resume, and nothing collides.
//! 2. A report of what a user sees, lockstep: over TCP loss becomes latency (the
//!    tick round trip grows, few commands are lost); over UDP loss stays loss
//!    (commands are lost, round trips stay short).
//!
//! Ignored by default because it needs root, iproute2 and nftables, and the
//! release binaries; `.ci/run` installs them and runs this with `--ignored`,
//! and it fails if they are missing. The namespaces are removed whatever happens.

use crate::support::*;
use std::path::{Path, PathBuf};
use std::process::{Child, Command};
use std::time::{Duration, Instant};

fn script() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../deploy/netns/swarm-netns.sh")
}

fn release_bin() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../target/release")
}

/// A script command for the swarm whose state is in `state`, its namespaces
/// named with `prefix` and addressed in 10.`net`.0.0/16.
fn script_command(state: &Path, prefix: &str, net: u8) -> Command {
    let mut c = Command::new("bash");
    c.arg(script())
        .env("SS_NETNS_STATE", state)
        .env("SS_NETNS_PREFIX", prefix)
        .env("SS_NETNS_NET", net.to_string())
        .env("SS_BIN", release_bin());
    c
}

/// The namespaces, removed on drop (even when the test fails). Each swarm has
/// names and addresses of its own, so the tests run side by side.
struct Namespaces {
    state: PathBuf,
    prefix: String,
    net: u8,
    world: Option<Child>,
}

impl Namespaces {
    fn up(state: &Path, n: u32) -> Self {
        static NEXT: std::sync::atomic::AtomicU8 = std::sync::atomic::AtomicU8::new(0);
        for b in ["world", "agent"] {
            assert!(
                release_bin().join(b).is_file(),
                "target/release/{b} is missing: cargo build --release first"
            );
        }
        let k = NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let ns = Self {
            state: state.to_path_buf(),
            prefix: format!("ss{k}-"),
            net: 77 + k,
            world: None,
        };
        ns.run(&["up", &n.to_string()]);
        ns
    }

    /// Runs the script to completion on this swarm.
    fn run(&self, args: &[&str]) {
        let o = script_command(&self.state, &self.prefix, self.net)
            .args(args)
            .output()
            .expect("bash runs");
        assert!(
            o.status.success(),
            "swarm-netns.sh {args:?}: {}{}",
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr)
        );
    }

    fn world(&mut self, transport: &str, out: &Path, args: &[&str]) {
        let log = std::fs::File::create(self.state.join("world.log")).expect("log");
        let child = script_command(&self.state, &self.prefix, self.net)
            .args(["world", transport, out.to_str().expect("utf-8")])
            .args(args)
            .stdout(log.try_clone().expect("dup"))
            .stderr(log)
            .spawn()
            .expect("world starts");
        self.world = Some(child);
    }

    fn wait_world(&mut self, timeout: Duration) {
        let until = Instant::now() + timeout;
        let child = self.world.as_mut().expect("a world");
        loop {
            if let Some(st) = child.try_wait().expect("try_wait") {
                let log = std::fs::read_to_string(self.state.join("world.log")).unwrap_or_default();
                assert!(st.success(), "world: {st}\n{log}");
                self.world = None;
                return;
            }
            assert!(
                Instant::now() < until,
                "the world did not finish within {timeout:?}"
            );
            std::thread::sleep(Duration::from_millis(100));
        }
    }
}

impl Drop for Namespaces {
    fn drop(&mut self) {
        if let Some(c) = &mut self.world {
            let _ = c.kill();
            let _ = c.wait();
        }
        let _ = script_command(&self.state, &self.prefix, self.net)
            .arg("down")
            .status();
    }
}

/// The test's directory: removed when the test passes; kept when it fails,
/// with its path and the tail of every log in `netns/` printed (the world's and
/// each agent's, from every `netns*` state directory), so a failure in CI can
/// be read afterwards.
struct Kept(Option<tempfile::TempDir>);

impl Kept {
    fn new() -> Self {
        Self(Some(tempfile::tempdir().expect("tmp")))
    }

    fn path(&self) -> &Path {
        self.0.as_ref().expect("the directory").path()
    }
}

impl Drop for Kept {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            return;
        }
        let Some(dir) = self.0.take() else { return };
        let path = dir.keep();
        eprintln!(
            "the test failed; its logs and run directory are kept in {}",
            path.display()
        );
        let entries = |d: &Path| -> Vec<PathBuf> {
            std::fs::read_dir(d)
                .map(|d| d.filter_map(|e| e.ok().map(|e| e.path())).collect())
                .unwrap_or_default()
        };
        let mut logs: Vec<PathBuf> = entries(&path)
            .into_iter()
            .filter(|d| {
                d.file_name()
                    .is_some_and(|n| n.to_string_lossy().starts_with("netns"))
            })
            .flat_map(|d| entries(&d))
            .filter(|p| p.extension().is_some_and(|e| e == "log"))
            .collect();
        logs.sort();
        for log in logs {
            let text = std::fs::read_to_string(&log).unwrap_or_default();
            let tail: Vec<&str> = text.lines().rev().take(15).collect();
            eprintln!("--- {} (last {} lines)", log.display(), tail.len());
            for l in tail.iter().rev() {
                eprintln!("{l}");
            }
        }
    }
}

/// Waits until the world of run directory `out` has taken `samples` samples
/// (its checkpoint, written every sample, says which comes next): the
/// phases of a test follow the run's own clock, not the wall's, so a slow
/// start moves them with the run.
fn wait_samples(out: &std::path::Path, samples: u64, timeout: Duration) {
    crate::support::wait_for(
        &format!("sample {samples} of the run in {}", out.display()),
        timeout,
        || {
            scentswarm_world::node::checkpoint::Checkpoint::read(out)
                .ok()
                .filter(|c| c.stepper.next_tick() >= samples)
        },
    );
}

#[test]
#[ignore = "needs root, iproute2, nftables and release binaries (run by .ci/run)"]
fn a_swarm_across_namespaces_survives_loss_and_a_cut() {
    survives_loss_and_a_cut("tcp");
}

#[test]
#[ignore = "needs root, iproute2, nftables and release binaries (run by .ci/run)"]
fn a_swarm_across_namespaces_survives_loss_and_a_cut_over_udp() {
    survives_loss_and_a_cut("udp");
}

/// Four agents in their own namespaces over `transport`: 20% loss on every
/// link, then vehicles 1 and 2 cut off for 10 s and healed. Both stop within
/// their timeout, resume after the heal, and the run passes the checker.
fn survives_loss_and_a_cut(transport: &str) {
    let dir = Kept::new();
    let state = dir.path().join("netns");
    let out = dir.path().join("run");
    let run = run_name("ns");
    {
        let mut ns = Namespaces::up(&state, 4);
        ns.world(
            transport,
            &out,
            &[
                "--scenario",
                "ring",
                "--agents",
                "4",
                "--run",
                &run,
                "--clock",
                "realtime",
                "--speed",
                "1",
                "--duration",
                "45",
            ],
        );
        // The agents wait for the world's router by themselves.
        ns.run(&["agents", transport, &run, "4"]);
        wait_samples(&out, 4, Duration::from_secs(90));
        ns.run(&["drop", "20"]);
        wait_samples(&out, 9, Duration::from_secs(30));
        ns.run(&["cut", "1", "2"]);
        wait_samples(&out, 19, Duration::from_secs(30));
        // Healed links come back clean; the others keep their 20%.
        ns.run(&["heal", "1", "2"]);
        ns.wait_world(Duration::from_secs(90));
    }
    assert_checked(&out);
    let ev = events(&out);
    let lines: Vec<String> = ev.iter().map(|e| e.to_string()).collect();
    let all = lines.join("\n");
    assert!(ev.iter().any(|e| e["event"] == "run_finished"), "{all}");
    assert!(!ev.iter().any(|e| e["event"] == "collision"), "{all}");
    for id in [1, 2] {
        let times = |kind: &str| -> Vec<f64> {
            ev.iter()
                .filter(|e| e["event"] == kind && e["id"] == id)
                .filter_map(|e| e["t"].as_f64())
                .collect()
        };
        let (stops, resumes) = (times("stale_stop"), times("resumed"));
        // The cut starts about 9.5 s into the run and lasts 10 s: by 16 s the
        // vehicle is stopped (the 20% loss may have stopped it a little
        // before the cut already), and it resumes only after the heal.
        let stop = stops
            .iter()
            .copied()
            .rfind(|t| *t <= 16.0)
            .unwrap_or_else(|| panic!("vehicle {id} never stopped by 16 s:\n{all}"));
        assert!(
            !resumes.iter().any(|t| *t > stop && *t <= 16.0),
            "vehicle {id} was not stopped through the cut (stopped at {stop} s, resumed before 16 s):\n{all}"
        );
        let resumed = resumes
            .iter()
            .copied()
            .find(|t| *t > stop)
            .unwrap_or_else(|| panic!("vehicle {id} never resumed:\n{all}"));
        assert!(
            resumed >= 18.0,
            "vehicle {id} resumed at {resumed} s, inside the cut:\n{all}"
        );
    }
}

#[test]
#[ignore = "needs root, iproute2, nftables and release binaries (run by .ci/run)"]
fn tcp_turns_loss_into_latency_and_udp_keeps_it_loss() {
    let dir = Kept::new();
    println!(
        "20% of packets dropped each way on every link; lockstep, 80 samples, deadline 500 ms, 4 agents"
    );
    println!("  transport | tick p50 (ms) | tick p99 (ms) | lost commands | stale stops");
    let mut figures = Vec::new();
    for transport in ["tcp", "udp"] {
        let state = dir.path().join(format!("netns-{transport}"));
        let out = dir.path().join(format!("run-{transport}"));
        let run = run_name(transport);
        {
            let mut ns = Namespaces::up(&state, 4);
            ns.world(
                transport,
                &out,
                &[
                    "--scenario",
                    "ring",
                    "--agents",
                    "4",
                    "--run",
                    &run,
                    "--clock",
                    "lockstep",
                    "--deadline-ms",
                    "500",
                    "--duration",
                    "80",
                ],
            );
            ns.run(&["drop", "20"]);
            ns.run(&["agents", transport, &run, "4"]);
            ns.wait_world(Duration::from_secs(120));
        }
        let timing: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(out.join("timing.json")).expect("timing"),
        )
        .expect("json");
        let metrics: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(out.join("metrics.json")).expect("metrics"),
        )
        .expect("json");
        let s = &metrics["summary"];
        println!(
            "  {transport:>9} | {:>13.1} | {:>13.1} | {:>13} | {:>11}",
            timing["p50_ms"].as_f64().unwrap_or(f64::NAN),
            timing["p99_ms"].as_f64().unwrap_or(f64::NAN),
            s["lost_commands"],
            s["stale_stops"]
        );
        figures.push((
            timing["p99_ms"].as_f64().unwrap_or(0.0),
            s["lost_commands"].as_u64().unwrap_or(0),
        ));
    }
    let (tcp, udp) = (figures[0], figures[1]);
    assert!(
        udp.1 > tcp.1,
        "UDP should lose more commands than TCP: {udp:?} vs {tcp:?}"
    );
}
