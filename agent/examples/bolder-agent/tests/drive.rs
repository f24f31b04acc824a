//! The example controller crate drives a vehicle: a lockstep `multi` run where
//! vehicle 4 is `bolder-agent` and the others are the built-in `agent`.

use scentswarm_testkit::{Proc, bin, events, free_port, wait_for};
use std::path::PathBuf;
use std::time::Duration;

#[test]
fn bolder_agent_drives_vehicle_4_in_a_lockstep_run() {
    let dir = tempfile::tempdir().expect("tmp");
    let port = free_port();
    let (listen, run) = (format!("tcp/127.0.0.1:{port}"), format!("bolder{port}"));
    let out = dir.path().join("run");
    let mut world = Proc::start(
        &bin("world"),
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
        Some(&dir.path().join("world.log")),
    );
    let mut agents = Vec::new();
    for id in 0..10 {
        let program: PathBuf = if id == 4 {
            env!("CARGO_BIN_EXE_bolder-agent").into()
        } else {
            bin("agent")
        };
        let log = dir.path().join(format!("agent-{id}.log"));
        agents.push(Proc::start(
            &program,
            &["--run", &run, "--id", &id.to_string(), "--connect", &listen],
            Some(&log),
        ));
    }
    let status = wait_for("the run's end", Duration::from_secs(180), || {
        world.child.try_wait().expect("world")
    });
    let log = |name: &str| std::fs::read_to_string(dir.path().join(name)).unwrap_or_default();
    assert!(status.success(), "world: {status}\n{}", log("world.log"));
    assert!(
        log("agent-4.log").contains("runs rust bolder-agent 0.1.0"),
        "vehicle 4 was not driven by bolder-agent:\n{}",
        log("agent-4.log")
    );
    // Vehicle 4 answered every sample: no stale stop, and it moved.
    let events = events(&out);
    assert!(
        events.iter().all(|e| e["event"] != "stale_stop"),
        "{events:?}"
    );
    assert!(
        events.iter().any(|e| e["event"] == "run_started"),
        "no run_started in {events:?}"
    );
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
