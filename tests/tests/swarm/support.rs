//! Helpers for tests that start real processes: binaries from the target
//! directory, free ports, fresh run names, children killed on drop, and waits
//! with timeouts instead of fixed sleeps.

#![allow(dead_code)]

use nix::sys::signal::{Signal, kill};
use nix::unistd::Pid;
pub use scentswarm_protocol::{Phase, SwarmFrame, VehicleStatus, WorldState};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::{Duration, Instant};

/// A binary of the workspace, built beside the test (cargo builds the binaries
/// of every package that has integration tests: world, agent, scentswarm).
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

/// A free TCP port on loopback.
pub fn free_port() -> u16 {
    let l = std::net::TcpListener::bind("127.0.0.1:0").expect("bind");
    l.local_addr().expect("addr").port()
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

/// Judges a finished run directory as `scentswarm check` does: every sample
/// once, exact transitions, every collision reported, counters, faults.
pub fn assert_checked(dir: &Path) {
    let v = scentswarm_records::check::check(dir).expect("the run's records read");
    assert!(
        v.passed(),
        "{} breaks check's rules:\n{}",
        dir.display(),
        v.lines().join("\n")
    );
}

/// trajectory.csv of `multi` over `duration_s` seconds, in process: what a
/// lockstep run without faults must give byte for byte.
pub fn multi_trajectory(duration_s: f64) -> Vec<u8> {
    sim_trajectory(scentswarm_model::scenario::builtin::multi(), duration_s)
}

/// trajectory.csv of scenario `s` over `duration_s` seconds, in process.
pub fn sim_trajectory(mut s: scentswarm_model::scenario::Scenario, duration_s: f64) -> Vec<u8> {
    s.apply(&scentswarm_model::scenario::Overrides {
        duration_s: Some(duration_s),
        ..Default::default()
    })
    .expect("overrides");
    let mut csv = scentswarm_records::TrajectoryCsv::new(Vec::new()).expect("header");
    scentswarm_world::Simulation::new(&s)
        .run(&mut csv, &mut |_, _| {})
        .expect("in memory");
    csv.into_inner().expect("bytes")
}

/// The lean Zenoh runtime the launcher gives agents.
pub const LEAN: &str = scentswarm_net::runtime::LEAN_ZENOH_RUNTIME;

/// A child process, killed when dropped.
pub struct Proc {
    pub child: Child,
    pub name: String,
}

impl Proc {
    pub fn start(program: &Path, args: &[&str], log: Option<&Path>) -> Proc {
        let mut cmd = Command::new(program);
        cmd.args(args)
            .stdin(Stdio::null())
            .env("ZENOH_RUNTIME", LEAN);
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

    pub fn pid(&self) -> Pid {
        Pid::from_raw(i32::try_from(self.child.id()).expect("pid fits"))
    }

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

    pub fn is_running(&mut self) -> bool {
        matches!(self.child.try_wait(), Ok(None))
    }
}

impl Drop for Proc {
    /// Stops the process as Ctrl-C does, and kills it only if it has not
    /// stopped 10 s later: a test that fails half way must not leave an
    /// `up`'s agents running (killed, `up` could not stop them).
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

/// A blocking Zenoh client for tests.
pub struct Client {
    pub rt: tokio::runtime::Runtime,
    pub session: zenoh::Session,
}

impl Client {
    pub fn connect(port: u16) -> Client {
        Client::open(port, None, Duration::from_secs(10)).expect("client session")
    }

    /// A session with this Zenoh client configuration (credentials), or the error.
    pub fn open(port: u16, config: Option<&Path>, timeout: Duration) -> anyhow::Result<Client> {
        let rt = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(1)
            .enable_all()
            .build()
            .expect("runtime");
        let opts = scentswarm_net::session::ClientOptions {
            connect: vec![format!("tcp/127.0.0.1:{port}")],
            config_file: config.map(Path::to_path_buf),
            open_timeout: Some(timeout),
        };
        let session = rt.block_on(scentswarm_net::session::open_client(&opts))?;
        Ok(Client { rt, session })
    }

    /// Every JSON reply to a query on `key`.
    pub fn get(&self, key: &str) -> Vec<(String, serde_json::Value, String)> {
        self.rt.block_on(async {
            let Ok(replies) = self.session.get(key).timeout(Duration::from_secs(2)).await else {
                return Vec::new();
            };
            let mut out = Vec::new();
            while let Ok(r) = replies.recv_async().await {
                if let Ok(s) = r.result()
                    && let Ok(v) = serde_json::from_slice(&s.payload().to_bytes())
                {
                    out.push((s.key_expr().to_string(), v, s.encoding().to_string()));
                }
            }
            out
        })
    }

    /// The world's state, if it answers, read through the protocol's type.
    pub fn world_state(&self, run: &str) -> Option<WorldState> {
        let (_, v, _) = self
            .get(&format!("swarm/{run}/world/state"))
            .into_iter()
            .next()?;
        Some(serde_json::from_value(v).expect("world/state is a WorldState"))
    }

    /// The next frame the world publishes on `world/frame` (it publishes only
    /// while someone subscribes), within 5 s.
    pub fn next_frame(&self, run: &str) -> Option<SwarmFrame> {
        self.rt.block_on(async {
            let sub = self
                .session
                .declare_subscriber(format!("swarm/{run}/world/frame"))
                .await
                .ok()?;
            let sample = tokio::time::timeout(Duration::from_secs(5), sub.recv_async())
                .await
                .ok()?
                .ok()?;
            Some(serde_json::from_slice(&sample.payload().to_bytes()).expect("a SwarmFrame"))
        })
    }

    pub fn put(&self, key: &str, bytes: Vec<u8>) {
        self.rt
            .block_on(async { self.session.put(key, bytes).await.expect("put") });
    }
}

/// events.jsonl as JSON values.
pub fn events(dir: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(dir.join("events.jsonl"))
        .unwrap_or_default()
        .lines()
        .filter_map(|l| serde_json::from_str(l).ok())
        .collect()
}
