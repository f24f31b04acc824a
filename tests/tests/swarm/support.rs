//! Helpers for the swarm's tests: the test kit's (binaries, reserved ports,
//! fresh run names, children that end with the test, waits with deadlines,
//! strict records, processes left behind: `scentswarm_testkit`, listed in
//! tests/README.md), and what only these tests need: a blocking Zenoh client,
//! trajectories computed in process, the run checker.

#![allow(dead_code)]

pub use scentswarm_protocol::{Phase, SwarmFrame, VehicleStatus, WorldState};
pub use scentswarm_testkit::{
    LEAN, Pid, Proc, assert_all_gone, bin, descendants, events, free_port, run_name, wait_for,
};
use std::path::Path;
use std::time::Duration;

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
        Client::open_at(&format!("tcp/127.0.0.1:{port}"), config, timeout)
    }

    /// A session on the router at `endpoint` (another machine's, say).
    pub fn open_at(
        endpoint: &str,
        config: Option<&Path>,
        timeout: Duration,
    ) -> anyhow::Result<Client> {
        let rt = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(1)
            .enable_all()
            .build()
            .expect("runtime");
        let opts = scentswarm_net::session::ClientOptions {
            connect: vec![endpoint.to_string()],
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

    /// Every error reply to a query on `key`, as text.
    pub fn get_errors(&self, key: &str) -> Vec<String> {
        self.rt.block_on(async {
            let Ok(replies) = self.session.get(key).timeout(Duration::from_secs(2)).await else {
                return Vec::new();
            };
            let mut out = Vec::new();
            while let Ok(r) = replies.recv_async().await {
                if let Err(e) = r.result() {
                    out.push(e.payload().try_to_string().unwrap_or_default().into_owned());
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

/// Runs a command to its end; its stdout, or a panic with what it printed.
pub fn must(cmd: &mut std::process::Command) -> String {
    let out = cmd
        .output()
        .unwrap_or_else(|e| panic!("cannot run {cmd:?}: {e} (is it installed?)"));
    assert!(
        out.status.success(),
        "{cmd:?} failed ({}):\n{}{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).trim().to_string()
}

/// Times (simulated s) of `kind` events of vehicle `id`.
pub fn event_times(ev: &[serde_json::Value], kind: &str, id: u32) -> Vec<f64> {
    ev.iter()
        .filter(|e| e["event"] == kind && e["id"] == id)
        .filter_map(|e| e["t"].as_f64())
        .collect()
}

/// Each of `ids`, whose link went away between simulated `t_away` and
/// `t_gone` and came back at `t_back`, stopped stale within its command
/// timeout and a sample or two of the world's own seeing (8 s: at ×2 a
/// second of wall time is two samples), and moved again, not before
/// `t_back`.
pub fn assert_stopped_and_resumed(
    ev: &[serde_json::Value],
    ids: &[u32],
    (t_away, t_gone, t_back): (f64, f64, f64),
) {
    let all: Vec<String> = ev.iter().map(ToString::to_string).collect();
    let all = all.join("\n");
    for &id in ids {
        let stop = event_times(ev, "stale_stop", id)
            .into_iter()
            .find(|t| *t >= t_away)
            .unwrap_or_else(|| panic!("vehicle {id} never stopped after {t_away} s:\n{all}"));
        assert!(
            stop <= t_gone + 8.0,
            "vehicle {id} stopped at {stop} s, its link went away at {t_away}–{t_gone} s:\n{all}"
        );
        let resumed = event_times(ev, "resumed", id)
            .into_iter()
            .find(|t| *t > stop)
            .unwrap_or_else(|| panic!("vehicle {id} never moved again:\n{all}"));
        assert!(
            resumed >= t_back,
            "vehicle {id} resumed at {resumed} s, before {t_back} s:\n{all}"
        );
    }
}
