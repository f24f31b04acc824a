//! The example controller crate drives a vehicle: a lockstep `multi` run where
//! vehicle 4 is `bolder-agent` and the others are the built-in `agent`.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// A binary built beside this test's (`target/<profile>/`).
fn beside(name: &str) -> PathBuf {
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

fn start(bin: &Path, args: &[&str], log: &Path) -> Child {
    let out = std::fs::File::create(log).expect("log");
    Command::new(bin)
        .args(args)
        .stdout(Stdio::null())
        .stderr(out)
        .spawn()
        .expect("starts")
}

struct Procs(Vec<Child>);

impl Drop for Procs {
    fn drop(&mut self) {
        for c in &mut self.0 {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

#[test]
fn bolder_agent_drives_vehicle_4_in_a_lockstep_run() {
    let dir = tempfile::tempdir().expect("tmp");
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .expect("port")
        .port();
    let (listen, run) = (format!("tcp/127.0.0.1:{port}"), format!("bolder{port}"));
    let out = dir.path().join("run");
    let mut world = start(
        &beside("world"),
        &[
            "--run",
            &run,
            "--listen",
            &listen,
            "--out",
            out.to_str().expect("utf-8"),
            "--scenario",
            "multi",
            "--controller",
            "exact",
            "--clock",
            "lockstep",
            "--duration",
            "200",
        ],
        &dir.path().join("world.log"),
    );
    let mut agents = Procs(Vec::new());
    for id in 0..10 {
        let bin = if id == 4 {
            env!("CARGO_BIN_EXE_bolder-agent").into()
        } else {
            beside("agent")
        };
        let log = dir.path().join(format!("agent-{id}.log"));
        agents.0.push(start(
            &bin,
            &["--run", &run, "--id", &id.to_string(), "--connect", &listen],
            &log,
        ));
    }
    let started = Instant::now();
    let status = loop {
        if let Some(s) = world.try_wait().expect("world") {
            break s;
        }
        assert!(
            started.elapsed() < Duration::from_secs(180),
            "the run did not end"
        );
        std::thread::sleep(Duration::from_millis(100));
    };
    let log = |name: &str| std::fs::read_to_string(dir.path().join(name)).unwrap_or_default();
    assert!(status.success(), "world: {status}\n{}", log("world.log"));
    assert!(
        log("agent-4.log").contains("runs rust bolder-agent 0.1.0"),
        "vehicle 4 was not driven by bolder-agent:\n{}",
        log("agent-4.log")
    );
    // Vehicle 4 answered every sample: no stale stop, and it moved.
    let events = std::fs::read_to_string(out.join("events.jsonl")).expect("events");
    assert!(!events.contains("\"stale_stop\""), "{events}");
    let rows = std::fs::read_to_string(out.join("trajectory.csv")).expect("trajectory");
    let of4: Vec<(f64, f64)> = rows
        .lines()
        .skip(1)
        .filter(|l| l.split(',').nth(1) == Some("4"))
        .map(|l| {
            let f: Vec<f64> = l
                .split(',')
                .skip(2)
                .take(2)
                .map(|x| x.parse().expect("number"))
                .collect();
            (f[0], f[1])
        })
        .collect();
    assert_eq!(of4.len(), 201);
    let moved = (of4[200].0 - of4[0].0).hypot(of4[200].1 - of4[0].1);
    assert!(moved > 5.0, "vehicle 4 moved only {moved} m");
}
