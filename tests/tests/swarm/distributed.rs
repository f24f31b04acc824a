//! The swarm as real processes over Zenoh on loopback: one world, one agent per
//! vehicle, and a router of their own when the test needs one. Every test uses a
//! fresh run name and port.

use crate::support::*;
use nix::sys::signal::Signal;
use scentswarm_model::faults::FaultKind;
use scentswarm_model::scenario::{Overrides, VehicleId, builtin};
use scentswarm_protocol::keys::{self, RunName, StateVehicles};
use scentswarm_protocol::wire::{self, Cmd, Sense, WIRE_VERSION};
use scentswarm_records::TrajectoryCsv;
use scentswarm_world::Simulation;
use std::time::Duration;

fn world_args<'a>(run: &'a str, port: &'a str, out: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let mut v = vec!["--run", run, "--out", out, "--listen", port];
    v.extend_from_slice(extra);
    v
}

fn start_agents(
    run: &str,
    endpoint: &str,
    ids: std::ops::Range<u32>,
    dir: &std::path::Path,
) -> Vec<Proc> {
    ids.map(|id| {
        let ids = id.to_string();
        Proc::start(
            &bin("agent"),
            &["--run", run, "--id", &ids, "--connect", endpoint],
            Some(&dir.join(format!("agent{id}.log"))),
        )
    })
    .collect()
}

/// A lockstep run of `multi` with `controller` over 11 processes, against
/// `scentswarm sim` of the same scenario, byte for byte.
fn lockstep_equals_sim(controller: &str) {
    let dir = tempfile::tempdir().expect("tmp");
    let out = dir.path().join("run");
    let (run, port) = (run_name("lock"), free_port());
    let listen = format!("tcp/127.0.0.1:{port}");
    let out_s = out.to_str().expect("utf-8");
    let mut world = Proc::start(
        &bin("world"),
        &world_args(
            &run,
            &listen,
            out_s,
            &[
                "--scenario",
                "multi",
                "--controller",
                controller,
                "--clock",
                "lockstep",
            ],
        ),
        Some(&dir.path().join("world.log")),
    );
    // The world's last word: its final state, put once as it ends.
    wait_for("the world's router", Duration::from_secs(20), || {
        std::net::TcpStream::connect(("127.0.0.1", port)).ok()
    });
    let c = Client::connect(port);
    let (tx, last_word) = std::sync::mpsc::channel();
    let _sub = zenoh::Wait::wait(
        c.session
            .declare_subscriber(format!("swarm/{run}/world/state"))
            .callback(move |sample| {
                let _ = tx.send(sample.payload().to_bytes().to_vec());
            }),
    )
    .expect("subscribe");
    let _agents = start_agents(&run, &listen, 0..10, dir.path());
    let st = world.wait_exit(Duration::from_secs(120));
    assert!(
        st.success(),
        "world: {st}\n{}",
        std::fs::read_to_string(dir.path().join("world.log")).unwrap_or_default()
    );
    let said: Vec<scentswarm_protocol::WorldState> =
        std::iter::from_fn(|| last_word.recv_timeout(Duration::from_secs(2)).ok())
            .map(|b| serde_json::from_slice(&b).expect("a WorldState"))
            .collect();
    assert_eq!(said.len(), 1, "one last word, not {}", said.len());
    assert_eq!(said[0].phase, scentswarm_protocol::Phase::Finished);
    assert_eq!(said[0].tick, said[0].last_tick, "{:?}", said[0].tick);

    let mut s = builtin::multi();
    s.apply(&Overrides {
        controller: Some(controller.parse().expect("a controller")),
        ..Overrides::default()
    })
    .expect("controller");
    let mut csv = TrajectoryCsv::new(Vec::new()).expect("header");
    Simulation::new(&s)
        .run(&mut csv, &mut |_, _| {})
        .expect("in memory");
    let expected = csv.into_inner().expect("bytes");
    let got = std::fs::read(out.join("trajectory.csv")).expect("trajectory.csv");
    assert!(
        got == expected,
        "{controller}: trajectory.csv differs from scentswarm sim"
    );
    assert_checked(&out);
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).expect("metrics"))
            .expect("json");
    assert_eq!(m["summary"]["lost_commands"], 0);
    let joined = events(&out)
        .iter()
        .filter(|e| e["event"] == "agent_joined")
        .count();
    assert_eq!(joined, 10);
}

#[test]
fn a_lockstep_run_over_processes_equals_the_in_process_simulation() {
    lockstep_equals_sim("fuzzy");
}

/// The exact and Kalman laws scale wheel speeds to v_max, which can overshoot
/// it by a rounding error; the world limits every command to ±v_max, in
/// process as over the network, so these runs agree too.
#[test]
fn lockstep_equals_sim_for_the_exact_and_kalman_controllers() {
    lockstep_equals_sim("exact");
    lockstep_equals_sim("kalman");
}

#[test]
fn live_state_liveliness_and_bad_messages() {
    let dir = tempfile::tempdir().expect("tmp");
    let out = dir.path().join("run");
    let (run, port) = (run_name("live"), free_port());
    let listen = format!("tcp/127.0.0.1:{port}");
    let out_s = out.to_str().expect("utf-8");
    let mut world = Proc::start(
        &bin("world"),
        &world_args(
            &run,
            &listen,
            out_s,
            &[
                "--scenario",
                "ring",
                "--agents",
                "3",
                "--clock",
                "realtime",
                "--speed",
                "20",
                "--duration",
                "2000",
            ],
        ),
        Some(&dir.path().join("world.log")),
    );
    let mut agents = start_agents(&run, &listen, 0..3, dir.path());
    let client = Client::connect(port);
    wait_for(
        "three agents and some ticks",
        Duration::from_secs(30),
        || {
            client
                .world_state(&run)
                .filter(|s| s.agents_alive == 3 && s.tick > 10)
        },
    );

    // The world's state without its vehicles: the same answer, the list empty.
    let whole = client.world_state(&run).expect("the whole state");
    let run_name: RunName = run.parse().expect("run name");
    let replies = client.get(&keys::world_state_without_vehicles(&run_name));
    assert_eq!(replies.len(), 1, "{replies:?}");
    let brief: WorldState = serde_json::from_value(replies[0].1.clone()).expect("a WorldState");
    assert_eq!(whole.vehicles.len(), 3);
    assert!(brief.vehicles.is_empty(), "{brief:?}");
    assert_eq!((brief.run, brief.agents_alive), (whole.run, 3));
    assert!(
        brief.tick >= whole.tick,
        "{} then {}",
        whole.tick,
        brief.tick
    );

    // One vehicle's state (what an agent asks when it hears nothing), and a
    // selection that is none is refused in words.
    let only = |ids: &[u32]| {
        let v = StateVehicles::Only(ids.iter().copied().map(VehicleId).collect());
        let replies = client.get(&keys::world_state_with(&run_name, &v));
        assert_eq!(replies.len(), 1, "{replies:?}");
        let s: WorldState = serde_json::from_value(replies[0].1.clone()).expect("a WorldState");
        s.vehicles.iter().map(|v| v.pose.id).collect::<Vec<_>>()
    };
    assert_eq!(only(&[2]), [2]);
    assert_eq!(only(&[1, 99, 0]), [1, 0], "an id of no vehicle is left out");
    let refused = client.get_errors(&format!("swarm/{run}/world/state?vehicles=all"));
    assert_eq!(refused.len(), 1, "{refused:?}");
    assert!(refused[0].contains("vehicles='all'"), "{refused:?}");

    // Every agent answers on its own key, as JSON.
    let states = client.get(&format!("swarm/{run}/agent/*/state"));
    assert_eq!(states.len(), 3, "{states:?}");
    for (key, v, encoding) in &states {
        assert_eq!(key, &format!("swarm/{run}/agent/{}/state", v["id"]));
        assert!(encoding.starts_with("application/json"), "{encoding}");
        assert!(v["counters"]["answered"].as_u64() > Some(0));
        assert_eq!(v["controller"], "fuzzy");
    }
    let poses = client.get(&format!("swarm/{run}/world/spawn/*"));
    assert_eq!(poses.len(), 3, "one spawn record per vehicle");

    // The whole swarm in one frame per sample, for whoever subscribes.
    let frame = client.next_frame(&run).expect("a frame");
    let ids: Vec<u32> = frame.vehicles.iter().map(|v| v.id).collect();
    assert_eq!(ids, [0, 1, 2]);
    assert!(
        frame
            .vehicles
            .iter()
            .all(|v| v.status == VehicleStatus::Running),
        "{frame:?}"
    );

    // `scentswarm status | head -1`: a reader that goes away is not a failure,
    // and never a panic.
    let mut status = std::process::Command::new(bin("scentswarm"))
        .args(["status", "--run", &run, "--connect", &listen])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("status starts");
    drop(status.stdout.take());
    let o = status.wait_with_output().expect("status ends");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        o.status.success() && !err.contains("panicked"),
        "{}: {err}",
        o.status
    );

    // Bad messages are counted, never applied, and crash nothing.
    let cmd1 = format!("swarm/{run}/cmd/1");
    let good = |id: u32, tick: u64| {
        wire::encode(&Cmd {
            version: WIRE_VERSION,
            id,
            tick,
            u1: 0.1,
            u2: 0.1,
        })
    };
    client.put(&cmd1, vec![0xff; 30]);
    client.put(&cmd1, good(2, 1));
    client.put(&cmd1, good(1, u64::MAX));
    let mut nan = good(1, 1);
    nan[22..30].copy_from_slice(&f64::NAN.to_le_bytes());
    client.put(&cmd1, nan);
    client.put(&format!("swarm/{run}/sense/1"), vec![1, 0, 9, 9, 9]);
    client.put(
        &format!("swarm/{run}/sense/1"),
        wire::encode(&Sense {
            version: WIRE_VERSION,
            id: 2,
            tick: u64::MAX,
            t: 0.0,
            goal_bearing: 0.0,
            contact: None,
        }),
    );
    wait_for(
        "the world to count four rejected commands",
        Duration::from_secs(10),
        || {
            client
                .world_state(&run)
                .filter(|s| s.vehicles[1].link.cmd_rejected >= 4)
        },
    );
    wait_for(
        "agent 1 to count two rejected senses",
        Duration::from_secs(10),
        || {
            client
                .get(&format!("swarm/{run}/agent/1/state"))
                .into_iter()
                .find(|(_, v, _)| v["counters"]["rejected"].as_u64() >= Some(2))
        },
    );
    assert!(
        world.is_running() && agents.iter_mut().all(Proc::is_running),
        "nothing crashed"
    );

    // A killed agent's token goes; its vehicle stops after cmd_timeout.
    agents[2].signal(Signal::SIGKILL);
    wait_for(
        "vehicle 2 to be gone and stopped",
        Duration::from_secs(10),
        || {
            client
                .world_state(&run)
                .filter(|s| s.agents_alive == 2 && s.vehicles[2].stale)
        },
    );
    let frame = client.next_frame(&run).expect("a frame");
    assert_eq!(frame.vehicles[2].status, VehicleStatus::Gone, "{frame:?}");
    assert_eq!(frame.vehicles[0].status, VehicleStatus::Running);

    world.signal(Signal::SIGTERM);
    let st = world.wait_exit(Duration::from_secs(20));
    assert_eq!(st.code(), Some(130), "an interrupted run exits 130");
    let ev = events(&out);
    assert!(
        ev.iter()
            .any(|e| e["event"] == "agent_left" && e["id"] == 2),
        "{ev:?}"
    );
    assert!(
        ev.iter()
            .any(|e| e["event"] == "stale_stop" && e["id"] == 2),
        "{ev:?}"
    );
    assert!(ev.iter().any(|e| e["event"] == "run_interrupted"));
    for f in ["trajectory.csv", "metrics.json", "paths.png", "timing.json"] {
        assert!(out.join(f).is_file(), "{f} written after an interrupt");
    }
}

/// A router the swarm joins from outside: the program and its arguments.
type RouterCommand = (std::path::PathBuf, Vec<String>);

/// The world and three agents as clients of an outside router, which is
/// killed with SIGKILL mid-run and started again: nobody is lost for good.
fn survives_losing_its_router(router: impl Fn(u16) -> RouterCommand) {
    let dir = tempfile::tempdir().expect("tmp");
    let out = dir.path().join("run");
    let (run, port) = (run_name("router"), free_port());
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let (program, args) = router(port);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let mut first = Proc::start(&program, &args, Some(&dir.path().join("router1.log")));
    wait_for("the router to listen", Duration::from_secs(10), || {
        std::net::TcpStream::connect(("127.0.0.1", port)).ok()
    });
    let out_s = out.to_str().expect("utf-8");
    let mut world = Proc::start(
        &bin("world"),
        &[
            "--run",
            &run,
            "--out",
            out_s,
            "--connect",
            &endpoint,
            "--scenario",
            "ring",
            "--agents",
            "3",
            "--clock",
            "realtime",
            "--speed",
            "10",
            "--duration",
            "200",
        ],
        Some(&dir.path().join("world.log")),
    );
    let _agents = start_agents(&run, &endpoint, 0..3, dir.path());
    let client = Client::connect(port);
    wait_for("the run to get going", Duration::from_secs(30), || {
        client
            .world_state(&run)
            .filter(|s| s.agents_alive == 3 && s.tick > 20)
    });
    drop(client);

    first.signal(Signal::SIGKILL);
    first.wait_exit(Duration::from_secs(5));
    std::thread::sleep(Duration::from_secs(2));
    let _second = Proc::start(&program, &args, Some(&dir.path().join("router2.log")));

    let st = world.wait_exit(Duration::from_secs(90));
    assert!(
        st.success(),
        "world: {st}\n{}",
        std::fs::read_to_string(dir.path().join("world.log")).unwrap_or_default()
    );
    let csv = std::fs::read_to_string(out.join("trajectory.csv")).expect("csv");
    let rows: Vec<&str> = csv.lines().skip(1).collect();
    let lost = rows.iter().filter(|r| r.ends_with(",1")).count();
    assert!(lost > 0, "the outage should have cost some commands");
    let last: Vec<&&str> = rows.iter().rev().take(3).collect();
    assert!(
        last.iter().all(|r| r.ends_with(",0,0")),
        "every agent answers again at the end: {last:?}"
    );
}

#[test]
fn the_swarm_survives_losing_its_router() {
    survives_losing_its_router(|port| {
        (
            bin("scentswarm"),
            vec![
                "router".into(),
                "--listen".into(),
                format!("tcp/127.0.0.1:{port}"),
            ],
        )
    });
}

#[test]
#[ignore = "needs a Zenoh 1.10.2 router we did not write: ZENOHD=path (.ci/run gives tests/zenohd's)"]
fn the_swarm_survives_losing_an_external_zenohd() {
    let zenohd =
        std::env::var_os("ZENOHD").map_or_else(|| std::path::PathBuf::from("zenohd"), Into::into);
    let version = std::process::Command::new(&zenohd)
        .arg("--version")
        .output();
    assert!(
        version.as_ref().is_ok_and(|o| o.status.success()),
        "cannot run {} (pip install ./tests/zenohd, or cargo install zenohd --version 1.10.2; then set ZENOHD)",
        zenohd.display()
    );
    // The shipped configuration, listening on loopback only.
    let shipped = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../deploy/router.json5"
    ))
    .expect("deploy/router.json5");
    assert!(shipped.contains("tcp/0.0.0.0:7447"));
    let dir = tempfile::tempdir().expect("tmp");
    survives_losing_its_router(|port| {
        let config = dir.path().join(format!("router-{port}.json5"));
        let text = shipped.replace("tcp/0.0.0.0:7447", &format!("tcp/127.0.0.1:{port}"));
        std::fs::write(&config, text).expect("write");
        (
            zenohd.clone(),
            vec!["-c".into(), config.to_str().expect("utf-8").into()],
        )
    });
}

#[test]
fn scentswarm_up_runs_a_swarm_and_stops_it_on_interrupt() {
    let dir = tempfile::tempdir().expect("tmp");
    let out = dir.path().join("up");
    let port = free_port().to_string();
    let run = run_name("up");
    let out_s = out.to_str().expect("utf-8");
    let complete = std::process::Command::new(bin("scentswarm"))
        .args([
            "up",
            "--scenario",
            "ring",
            "--agents",
            "4",
            "--clock",
            "lockstep",
            "--duration",
            "60",
            "--port",
            &port,
            "--rest",
            "none",
            "--view",
            "none",
            "--run",
            &run,
            "--out",
            out_s,
        ])
        .output()
        .expect("scentswarm up");
    assert!(
        complete.status.success(),
        "{}",
        String::from_utf8_lossy(&complete.stderr)
    );
    let said = String::from_utf8_lossy(&complete.stdout);
    assert!(said.contains("collisions"), "{said}");
    // The world's and the agents' memory were read and reported, as PSS:
    // world, agents' mean and largest, their private part, all together.
    let memory = said
        .lines()
        .find_map(|l| {
            l.strip_prefix(
                "memory at its largest (PSS: shared pages split among the processes): world ",
            )
        })
        .unwrap_or_else(|| panic!("no memory line in\n{said}"));
    let mb: Vec<f64> = memory
        .split(" MB")
        .filter_map(|part| part.rsplit(' ').next()?.parse().ok())
        .collect();
    assert!(
        mb.len() == 5
            && [mb[0], mb[1], mb[2], mb[4]].iter().all(|&x| x > 1.0)
            && mb[3] > 0.0
            && mb[3] <= mb[2]
            && mb[4] > mb[0]
            && mb[4] > 3.0 * mb[1],
        "{memory}"
    );
    assert!(out.join("logs/world.log").is_file() && out.join("logs/agent-3.log").is_file());
    assert_eq!(
        std::fs::read_to_string(out.join("trajectory.csv"))
            .expect("csv")
            .lines()
            .count(),
        1 + 4 * 61
    );

    let out2 = dir.path().join("up2");
    let mut up = Proc::start(
        &bin("scentswarm"),
        &[
            "up",
            "--scenario",
            "ring",
            "--agents",
            "3",
            "--speed",
            "2",
            "--port",
            &port,
            "--rest",
            "none",
            "--view",
            "none",
            "--run",
            &run,
            "--out",
            out2.to_str().expect("utf-8"),
        ],
        Some(&dir.path().join("up2.log")),
    );
    let client = Client::connect(port.parse().expect("port"));
    wait_for("the realtime run to start", Duration::from_secs(30), || {
        client
            .world_state(&run)
            .filter(|s| s.phase == Phase::Running && s.tick > 2)
    });
    drop(client);
    up.signal(Signal::SIGINT);
    let st = up.wait_exit(Duration::from_secs(30));
    assert_eq!(
        st.code(),
        Some(130),
        "{}",
        std::fs::read_to_string(dir.path().join("up2.log")).unwrap_or_default()
    );
    assert!(out2.join("metrics.json").is_file());
    // No process of this run is left.
    let leftover = std::fs::read_dir("/proc")
        .expect("proc")
        .filter_map(|e| e.ok())
        .any(|e| {
            std::fs::read(e.path().join("cmdline"))
                .map(|c| String::from_utf8_lossy(&c).contains(&run))
                .unwrap_or(false)
        });
    assert!(!leftover, "processes of run {run} are still running");
}

#[test]
fn a_faulty_lockstep_run_over_processes_equals_the_in_process_simulation() {
    // Loss both ways, bursts on some commands, delayed Senses and a partition
    // (deploy/scenarios/lossy-multi.toml), plus duplicated and corrupted
    // messages: the world injects them at its boundary with the same draws as
    // the simulation, corrupted bytes are really sent, and the trajectory must
    // come out bit for bit the same.
    let dir = tempfile::tempdir().expect("tmp");
    let example = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../deploy/scenarios/lossy-multi.toml"
    );
    let mut text = std::fs::read_to_string(example).expect("example");
    text.push_str(
        "\n[[faults]]\nkind = \"duplicate\"\nprobability = 0.2\n\n[[faults]]\nkind = \"corrupt\"\nprobability = 0.1\nbits = 3\n",
    );
    let file = dir.path().join("faulty.toml");
    std::fs::write(&file, &text).expect("write");
    let scenario =
        scentswarm_model::scenario::file::load(&file).expect("the faulty scenario loads");
    let out = dir.path().join("run");
    let (run, port) = (run_name("faulty"), free_port());
    let listen = format!("tcp/127.0.0.1:{port}");
    let mut world = Proc::start(
        &bin("world"),
        &world_args(
            &run,
            &listen,
            out.to_str().expect("utf-8"),
            &[
                "--scenario",
                file.to_str().expect("utf-8"),
                "--clock",
                "lockstep",
            ],
        ),
        Some(&dir.path().join("world.log")),
    );
    let _agents = start_agents(&run, &listen, 0..10, dir.path());
    let st = world.wait_exit(Duration::from_secs(180));
    assert!(
        st.success(),
        "world: {st}\n{}",
        std::fs::read_to_string(dir.path().join("world.log")).unwrap_or_default()
    );
    let mut csv = TrajectoryCsv::new(Vec::new()).expect("header");
    let mut sim = Simulation::new(&scenario);
    sim.run(&mut csv, &mut |_, _| {}).expect("in memory");
    let expected = csv.into_inner().expect("bytes");
    let got = std::fs::read(out.join("trajectory.csv")).expect("trajectory.csv");
    assert!(
        got == expected,
        "the faulty trajectory differs from scentswarm sim"
    );
    assert_checked(&out);
    let c = sim.fault_counters().expect("faults");
    assert!(
        c.corrupted > 0 && c.duplicated > 0 && c.delayed > 0,
        "{c:?}"
    );
    let events = events(&out);
    let dropped = events
        .iter()
        .filter(|e| e["event"] == "message_dropped")
        .count() as u64;
    assert_eq!(dropped, c.sense_dropped + c.cmd_dropped);
}

#[test]
fn scentswarm_fault_adds_lists_and_clears_faults_at_run_time() {
    let dir = tempfile::tempdir().expect("tmp");
    let out = dir.path().join("run");
    let (run, port) = (run_name("fcli"), free_port());
    let listen = format!("tcp/127.0.0.1:{port}");
    let _world = Proc::start(
        &bin("world"),
        &world_args(
            &run,
            &listen,
            out.to_str().expect("utf-8"),
            &[
                "--scenario",
                "ring",
                "--agents",
                "3",
                "--clock",
                "realtime",
                "--speed",
                "20",
                "--duration",
                "3000",
            ],
        ),
        Some(&dir.path().join("world.log")),
    );
    let _agents = start_agents(&run, &listen, 0..3, dir.path());
    let client = Client::connect(port);
    wait_for("three agents", Duration::from_secs(30), || {
        client
            .world_state(&run)
            .filter(|s| s.agents_alive == 3 && s.tick > 5)
    });
    let fault = |args: &[&str]| {
        let mut a = vec!["fault"];
        a.extend_from_slice(args);
        a.extend(["--run", &run, "--connect", &listen]);
        std::process::Command::new(bin("scentswarm"))
            .args(&a)
            .output()
            .expect("runs")
    };
    let o = fault(&["list"]);
    assert!(o.status.success() && String::from_utf8_lossy(&o.stdout).contains("no faults"));
    let o = fault(&["add", "--kind", "loss", "--probability", "2"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--probability"));
    let o = fault(&["add", "--kind", "partition", "--ids", "1"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let st = wait_for(
        "vehicle 1 cut off and stopped",
        Duration::from_secs(20),
        || client.world_state(&run).filter(|s| s.vehicles[1].stale),
    );
    assert_eq!(st.faults[0].fault.kind, FaultKind::Partition);
    assert!(st.faults[0].active);
    assert!(!st.vehicles[0].stale, "only vehicle 1 is cut off");
    assert!(st.fault_counters.is_some_and(|c| c.sense_dropped > 0));
    let frame = client.next_frame(&run).expect("a frame");
    assert_eq!(frame.vehicles[1].status, VehicleStatus::Cut, "{frame:?}");
    assert_eq!(frame.vehicles[0].status, VehicleStatus::Running);
    let o = fault(&["list"]);
    assert!(String::from_utf8_lossy(&o.stdout).contains("\"partition\""));
    let o = fault(&["clear"]);
    assert!(o.status.success());
    wait_for("vehicle 1 back", Duration::from_secs(20), || {
        client
            .world_state(&run)
            .filter(|s| !s.vehicles[1].stale && s.faults.is_empty())
    });
    // A malformed put is refused and counted, never applied.
    client.put(
        &format!("swarm/{run}/ctl/faults"),
        b"{\"faults\":[{\"kind\":\"meteor\"}]}".to_vec(),
    );
    wait_for("the refusal counted", Duration::from_secs(10), || {
        client
            .world_state(&run)
            .filter(|s| s.fault_requests_rejected == 1 && s.faults.is_empty())
    });
}

#[test]
fn killed_agents_are_restarted_and_their_vehicles_stop_then_resume() {
    let dir = tempfile::tempdir().expect("tmp");
    let out = dir.path().join("run");
    let port = free_port().to_string();
    let st = std::process::Command::new(bin("scentswarm"))
        .args([
            "up",
            "--scenario",
            "ring",
            "--agents",
            "3",
            "--speed",
            "4",
            "--duration",
            "40",
        ])
        .args([
            "--port",
            &port,
            "--rest",
            "none",
            "--view",
            "none",
            "--run",
            &run_name("chaos"),
        ])
        .args([
            "--chaos",
            "kill-agents",
            "--every",
            "3s",
            "--count",
            "1",
            "--restart",
            "on-failure",
        ])
        .args(["--out", out.to_str().expect("utf-8")])
        .env("ZENOH_RUNTIME", LEAN)
        .output()
        .expect("scentswarm up");
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    let log = std::fs::read_to_string(out.join("logs/supervisor.log")).expect("supervisor.log");
    assert!(
        log.contains("killed agents") && log.contains("restarted"),
        "{log}"
    );
    let ev = events(&out);
    let at = |kind: &str, id: &serde_json::Value, after: f64| {
        ev.iter()
            .filter(|e| e["event"] == kind && &e["id"] == id)
            .filter_map(|e| e["t"].as_f64())
            .find(|t| *t >= after)
    };
    // Kills near the end may leave no time to come back: look at the first 30 s.
    let lefts: Vec<&serde_json::Value> = ev
        .iter()
        .filter(|e| e["event"] == "agent_left" && e["t"].as_f64() <= Some(30.0))
        .collect();
    assert!(
        !lefts.is_empty(),
        "the nemesis killed nobody in the first 30 s"
    );
    for l in lefts {
        let (id, t) = (&l["id"], l["t"].as_f64().expect("t"));
        let stop = at("stale_stop", id, t).expect("the vehicle stops");
        assert!(
            stop - t <= 3.0,
            "vehicle {id} stopped {} s after its agent died (cmd_timeout 3)",
            stop - t
        );
        let back = at("agent_joined", id, t).expect("the agent comes back");
        let resumed = at("resumed", id, stop).expect("the vehicle resumes");
        assert!(
            resumed >= back,
            "vehicle {id} resumed before its agent returned"
        );
    }
}

#[test]
fn up_resumes_a_world_killed_again_and_again_and_the_run_is_the_uninterrupted_one() {
    let dir = tempfile::tempdir().expect("tmp");
    let out = dir.path().join("run");
    let port = free_port().to_string();
    // Long enough for at least three kills a second apart on a fast machine:
    // 2 000 samples once took three seconds here and now take two.
    let duration = "6000";
    let st = std::process::Command::new(bin("scentswarm"))
        .args(["up", "--scenario", "multi", "--clock", "lockstep"])
        .args(["--duration", duration, "--port", &port, "--rest", "none"])
        .args(["--view", "none", "--run", &run_name("worldkill")])
        .args(["--chaos", "kill-world", "--every", "1s"])
        .args(["--out", out.to_str().expect("utf-8")])
        .env("ZENOH_RUNTIME", LEAN)
        .output()
        .expect("scentswarm up");
    let (stdout, stderr) = (
        String::from_utf8_lossy(&st.stdout),
        String::from_utf8_lossy(&st.stderr),
    );
    assert!(st.status.success(), "{stdout}\n{stderr}");
    // up ran the checker on the records.
    assert!(stdout.contains("every check passed"), "{stdout}");
    let log = std::fs::read_to_string(out.join("logs/supervisor.log")).expect("supervisor.log");
    let resumed = events(&out)
        .iter()
        .filter(|e| e["event"] == "run_resumed")
        .count();
    assert!(
        resumed >= 3,
        "the world was resumed {resumed} times:\n{log}"
    );
    // A world killed again before its first sample leaves no run_resumed (its
    // records are cut back to the checkpoint): the log has at least as many.
    assert!(
        log.matches("resuming it from its checkpoint").count() >= resumed
            && log.contains("s without a world"),
        "{log}"
    );
    // The very trajectory of an uninterrupted run (lockstep without faults = sim).
    let got = std::fs::read(out.join("trajectory.csv")).expect("trajectory.csv");
    assert!(
        got == multi_trajectory(duration.parse().expect("a number")),
        "the resumed trajectory differs from the uninterrupted one:\n{log}"
    );
    // The picture too: every resume read its paths back (on a thread of their
    // own, the samples meanwhile held) into those of the uninterrupted run.
    let sim = dir.path().join("sim");
    let o = std::process::Command::new(bin("scentswarm"))
        .args([
            "sim",
            "--scenario",
            "multi",
            "--duration",
            duration,
            "--out",
        ])
        .arg(&sim)
        .output()
        .expect("scentswarm sim");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let svg = |d: &std::path::Path| {
        std::fs::read_to_string(d.join("paths.svg"))
            .expect("paths.svg")
            .replace(" (distributed)", "")
    };
    assert!(
        svg(&out) == svg(&sim),
        "the resumed run's paths.svg differs from the uninterrupted one's"
    );
    let check = std::process::Command::new(bin("scentswarm"))
        .args(["check", out.to_str().expect("utf-8")])
        .output()
        .expect("scentswarm check");
    assert!(
        check.status.success(),
        "{}",
        String::from_utf8_lossy(&check.stdout)
    );
}

#[test]
fn a_world_killed_with_sigkill_and_resumed_leaves_a_whole_trajectory() {
    let dir = tempfile::tempdir().expect("tmp");
    let out = dir.path().join("run");
    let (run, port) = (run_name("resume"), free_port());
    let listen = format!("tcp/127.0.0.1:{port}");
    let out_s = out.to_str().expect("utf-8");
    let mut world = Proc::start(
        &bin("world"),
        &world_args(
            &run,
            &listen,
            out_s,
            &[
                "--scenario",
                "multi",
                "--duration",
                "1200",
                "--clock",
                "lockstep",
            ],
        ),
        Some(&dir.path().join("world.log")),
    );
    let _agents = start_agents(&run, &listen, 0..10, dir.path());
    let client = Client::connect(port);
    wait_for("a hundred samples", Duration::from_secs(60), || {
        client.world_state(&run).filter(|s| s.tick > 100)
    });
    world.signal(Signal::SIGKILL);
    let st = world.wait_exit(Duration::from_secs(10));
    assert!(!st.success());
    drop(client);
    let mut resumed = Proc::start(
        &bin("world"),
        &["--resume", out_s, "--listen", &listen],
        Some(&dir.path().join("world2.log")),
    );
    let st = resumed.wait_exit(Duration::from_secs(180));
    assert!(
        st.success(),
        "resumed world: {st}\n{}",
        std::fs::read_to_string(dir.path().join("world2.log")).unwrap_or_default()
    );
    // Every sample once, and the very trajectory of an uninterrupted run.
    let mut s = builtin::multi();
    s.apply(&scentswarm_model::scenario::Overrides {
        duration_s: Some(1200.0),
        ..Default::default()
    })
    .expect("overrides");
    let mut csv = TrajectoryCsv::new(Vec::new()).expect("header");
    let m = Simulation::new(&s)
        .run(&mut csv, &mut |_, _| {})
        .expect("in memory");
    let got = std::fs::read(out.join("trajectory.csv")).expect("trajectory.csv");
    assert!(
        got == csv.into_inner().expect("bytes"),
        "the resumed trajectory has gaps, repeats or differences"
    );
    assert_checked(&out);
    let metrics: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).expect("metrics"))
            .expect("json");
    assert_eq!(metrics["summary"]["duration_s"], 1200.0);
    assert_eq!(
        metrics["summary"]["mean_final_distance_m"],
        m.summary.mean_final_distance_m
    );
    let ev = events(&out);
    assert_eq!(ev.iter().filter(|e| e["event"] == "run_resumed").count(), 1);
    assert_eq!(ev.iter().filter(|e| e["event"] == "run_started").count(), 1);
    // run.mcap, written afresh by the resumed world: every sample once, and
    // the very file an export of the records gives.
    let mcap = std::fs::read(out.join("run.mcap")).expect("run.mcap");
    let mut ticks = Vec::new();
    for m in mcap::MessageStream::new(&mcap).expect("an MCAP file") {
        let m = m.expect("a whole message");
        if m.channel.topic == "/metrics" {
            let v: serde_json::Value = serde_json::from_slice(&m.data).expect("json");
            ticks.push(v["tick"].as_u64().expect("tick"));
        }
    }
    assert_eq!(
        ticks,
        (0..=1200).collect::<Vec<u64>>(),
        "samples of run.mcap"
    );
    let again = dir.path().join("again.mcap");
    scentswarm_records::mcap::export(&out, &again, scentswarm_records::mcap::DEFAULT_COMPRESSION)
        .expect("export");
    assert!(
        std::fs::read(&again).expect("export") == mcap,
        "the resumed world's run.mcap differs from an export of its records"
    );
}
