//! Vehicles whose controller runs on a simulated ATmega328P (`agent --avr`,
//! `up --avr`): the firmware under simavr, over its serial link, end to end.
//!
//! Ignored by default because they need gcc-avr, avr-libc and libsimavr-dev;
//! `.ci/run` installs them and runs `chip::` with `--ignored`, and the tests
//! fail if the tools are missing.

use crate::support::{Proc, bin, free_port, run_name, wait_for};
use scentswarm_model::controller::fuzzy_c::FixedInputs;
use scentswarm_model::controller::{ControllerKind, FuzzyFixed};
use scentswarm_model::scenario::builtin;
use scentswarm_model::{Measurement, NeighbourContact, VehicleParams};
use scentswarm_records::TrajectoryCsv;
use scentswarm_world::Simulation;
use std::path::Path;
use std::process::Command;
use std::time::Duration;

const NEEDS: &str = "needs gcc-avr, avr-libc, libsimavr-dev (installed by .ci/run)";

/// `scentswarm sim` of `multi` with these vehicles on fuzzy-fixed, in memory.
fn sim_with_chips(chips: &[u32]) -> Vec<u8> {
    let mut s = builtin::multi();
    for v in &mut s.vehicles {
        if chips.contains(&v.id.0) {
            v.controller = ControllerKind::FuzzyFixed;
        }
    }
    let mut csv = TrajectoryCsv::new(Vec::new()).expect("header");
    Simulation::new(&s)
        .run(&mut csv, &mut |_, _| {})
        .expect("in memory");
    csv.into_inner().expect("bytes")
}

/// `scentswarm up --clock lockstep --avr AVR` of `multi`; the run directory.
fn up_lockstep(avr: &str, dir: &Path) -> std::path::PathBuf {
    let out = dir.join("run");
    let o = Command::new(bin("scentswarm"))
        .args([
            "up",
            "--scenario",
            "multi",
            "--clock",
            "lockstep",
            "--avr",
            avr,
            "--view",
            "none",
            "--rest",
            "none",
            "--run",
            &run_name("chip"),
            "--port",
            &free_port().to_string(),
            "--out",
            out.to_str().expect("UTF-8"),
        ])
        .output()
        .expect("scentswarm up runs");
    assert!(
        o.status.success(),
        "up --avr {avr}: {}\n{}",
        o.status,
        String::from_utf8_lossy(&o.stderr)
    );
    out
}

#[test]
#[ignore = "needs gcc-avr, avr-libc, libsimavr-dev (installed by .ci/run)"]
fn a_lockstep_run_with_one_chip_equals_sim_with_vehicle_9_on_fuzzy_fixed() {
    let _ = NEEDS;
    let dir = tempfile::tempdir().expect("tmp");
    let out = up_lockstep("9", dir.path());
    let got = std::fs::read(out.join("trajectory.csv")).expect("trajectory.csv");
    assert!(
        got == sim_with_chips(&[9]),
        "vehicle 9 on the chip: trajectory.csv differs from sim with vehicle 9 on fuzzy-fixed"
    );
    // The chip's quantisation shows: the same run on the float controller differs.
    assert!(
        got != sim_with_chips(&[]),
        "the chip's run equals the float fuzzy run"
    );
    let scenario = std::fs::read_to_string(out.join("scenario.toml")).expect("scenario.toml");
    assert_eq!(scenario.matches("\"fuzzy-fixed\"").count(), 1, "{scenario}");
    let log = std::fs::read_to_string(out.join("logs/agent-9.log")).expect("agent-9.log");
    assert!(log.contains("agrees with fuzzy-fixed"), "{log}");
}

#[test]
#[ignore = "needs gcc-avr, avr-libc, libsimavr-dev (installed by .ci/run)"]
fn a_lockstep_run_all_on_chips_equals_sim_on_fuzzy_fixed() {
    let dir = tempfile::tempdir().expect("tmp");
    let out = up_lockstep("all", dir.path());
    let got = std::fs::read(out.join("trajectory.csv")).expect("trajectory.csv");
    assert!(
        got == sim_with_chips(&(0..10).collect::<Vec<_>>()),
        "all ten on chips: trajectory.csv differs from sim on fuzzy-fixed"
    );
}

/// One row of trajectory.csv, for the vehicle's commands and measurements.
struct Row {
    t: f64,
    id: u32,
    u: [f64; 2],
    m: Measurement,
    cmd_lost: bool,
}

fn rows(csv: &str) -> Vec<Row> {
    csv.lines()
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            let num = |i: usize| f[i].parse::<f64>().expect("number");
            let contact = (!f[10].is_empty()).then(|| NeighbourContact {
                range_m: num(10),
                bearing: num(11),
            });
            Row {
                t: num(0),
                id: f[1].parse().expect("id"),
                u: [num(7), num(8)],
                m: Measurement {
                    goal_bearing: num(9),
                    contact,
                },
                cmd_lost: f[13] == "1",
            }
        })
        .collect()
}

/// A bench run's figures: cycles per call, min and max.
fn bench_cycles(dir: &Path) -> (u64, u64) {
    let o = Command::new(bin("scentswarm"))
        .args(["bench", "avr", "--out", dir.to_str().expect("UTF-8")])
        .output()
        .expect("bench avr runs");
    assert!(
        o.status.success(),
        "bench avr: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let r: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("report.json")).expect("report.json"),
    )
    .expect("JSON");
    (
        r["cycles_min"].as_u64().expect("cycles_min"),
        r["cycles_max"].as_u64().expect("cycles_max"),
    )
}

/// Ten vehicles on chips in a realtime run; vehicle 9's replies are corrupted
/// on the simulated wire from its 10th Sense on. Every bad frame is caught by
/// its CRC and counted; vehicle 9 is held, then stopped by the failsafe, and
/// never driven by anything but the twin's answer to what it sensed, its last
/// good command or a stop. The others' chips count the same cycles per call
/// as the bench.
#[test]
#[ignore = "needs gcc-avr, avr-libc, libsimavr-dev (installed by .ci/run)"]
fn a_corrupted_reply_is_caught_and_the_failsafe_stops_the_vehicle() {
    let dir = tempfile::tempdir().expect("tmp");
    let fw_dir = dir.path().join("avr");
    let o = Command::new(bin("scentswarm"))
        .args(["export", "--format", "avr-firmware", "--out"])
        .arg(&fw_dir)
        .output()
        .expect("export runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let elf = fw_dir.join("firmware.elf");
    let (bench_min, bench_max) = bench_cycles(&dir.path().join("bench"));

    let out = dir.path().join("run");
    let (run, port) = (run_name("bad"), free_port());
    let listen = format!("tcp/127.0.0.1:{port}");
    let mut world = Proc::start(
        &bin("world"),
        &[
            "--run",
            &run,
            "--out",
            out.to_str().expect("UTF-8"),
            "--listen",
            &listen,
            "--scenario",
            "multi",
            "--controller",
            "fuzzy-fixed",
            "--clock",
            "realtime",
            "--speed",
            "10",
            "--duration",
            "40",
        ],
        Some(&dir.path().join("world.log")),
    );
    let elf_s = elf.to_str().expect("UTF-8");
    let _agents: Vec<Proc> = (0..10u32)
        .map(|id| {
            let ids = id.to_string();
            let mut args = vec![
                "--run",
                &run,
                "--id",
                &ids,
                "--connect",
                &listen,
                "--avr",
                elf_s,
            ];
            // Vehicle 9's agent is the bench agent, whose chip wire is corrupted.
            let program = if id == 9 {
                args.extend(["--avr-corrupt-from", "10:4:2"]);
                bin("bench-agent")
            } else {
                bin("agent")
            };
            Proc::start(
                &program,
                &args,
                Some(&dir.path().join(format!("agent{id}.log"))),
            )
        })
        .collect();

    // Late in the run, every agent's state: the chips' counters.
    let client = crate::support::Client::connect(port);
    let states = wait_for("the agents' chip counters", Duration::from_secs(30), || {
        let st = client.world_state(&run)?;
        (st.tick >= 30).then_some(())?;
        let s = client.get(&format!("swarm/{run}/agent/*/state"));
        (s.len() == 10).then_some(s)
    });
    for (_, state, _) in &states {
        let id = state["id"].as_u64().expect("id");
        let chip = &state["chip"];
        assert_eq!(chip["mcu"], "atmega328p", "{state}");
        let (lo, hi) = (
            chip["cycles_min"].as_u64().expect("min"),
            chip["cycles_max"].as_u64().expect("max"),
        );
        if id == 9 {
            assert!(
                chip["frame_errors"].as_u64().expect("frame_errors") >= 20,
                "vehicle 9: {chip}"
            );
            assert_eq!(
                chip["answers"], 9,
                "vehicle 9 answered only its first 9 Senses: {chip}"
            );
            assert!(
                chip["last_error"]
                    .as_str()
                    .expect("an error")
                    .contains("CRC"),
                "{chip}"
            );
            assert!(
                state["counters"]["unanswered"].as_u64().expect("n") >= 10,
                "{state}"
            );
        } else {
            assert_eq!(chip["frame_errors"], 0, "vehicle {id}: {chip}");
            assert!(chip["answers"].as_u64().expect("answers") >= 30, "{chip}");
        }
        println!(
            "vehicle {id}: {lo}..{hi} cycles per call live; the bench: {bench_min}..{bench_max}"
        );
        assert!(
            bench_min <= lo && hi <= bench_max,
            "vehicle {id}: {lo}..{hi} cycles live, outside the bench's {bench_min}..{bench_max}"
        );
    }
    let st = world.wait_exit(Duration::from_secs(60));
    assert!(st.success(), "world: {st}");

    let csv = std::fs::read_to_string(out.join("trajectory.csv")).expect("trajectory.csv");
    let twin = FuzzyFixed::for_params(VehicleParams::default()).expect("the table");
    let mut last = [0.0; 2];
    let mut lost_in_a_row = 0;
    let mut stopped = false;
    for r in rows(&csv).iter().filter(|r| r.id == 9) {
        let x = FixedInputs::quantise(&r.m);
        if r.cmd_lost {
            lost_in_a_row += 1;
            let held = r.u == last;
            let stop = r.u == [0.0, 0.0];
            assert!(held || stop, "t = {}: vehicle 9 driven by {:?}", r.t, r.u);
            stopped |= stop && lost_in_a_row >= 3;
        } else {
            lost_in_a_row = 0;
            let w = twin.command(&r.m);
            assert_eq!(
                r.u,
                [w.left, w.right],
                "t = {}: vehicle 9's command is not the twin's at {x:?}",
                r.t
            );
        }
        last = r.u;
    }
    assert!(stopped, "the failsafe never stopped vehicle 9");
    let events = crate::support::events(&out);
    assert!(
        events
            .iter()
            .any(|e| e["event"] == "stale_stop" && e["id"] == 9),
        "no stale_stop for vehicle 9"
    );
}

#[test]
#[ignore = "needs gcc-avr, avr-libc, libsimavr-dev (installed by .ci/run)"]
fn a_killed_up_leaves_no_agent_or_chip_behind() {
    use crate::support::{assert_all_gone, descendants};
    let dir = tempfile::tempdir().expect("tmp");
    let (run, port) = (run_name("chipkill"), free_port().to_string());
    let out = dir.path().join("run");
    let mut args = vec!["up"];
    args.extend(crate::lifecycle::LONG_RING);
    args.extend([
        "--avr",
        "all",
        "--view",
        "none",
        "--rest",
        "none",
        "--run",
        &run,
        "--port",
        &port,
        "--out",
        out.to_str().expect("UTF-8"),
    ]);
    let mut up = Proc::start(&bin("scentswarm"), &args, Some(&dir.path().join("up.log")));
    // The world, three agents and each agent's chip.
    let below = wait_for(
        "the world, 3 agents and 3 chips",
        Duration::from_secs(180),
        || {
            assert!(
                up.is_running(),
                "up exited: {}",
                std::fs::read_to_string(dir.path().join("up.log")).unwrap_or_default()
            );
            let below = descendants(up.child.id());
            (below.len() == 11).then_some(below)
        },
    );
    assert_eq!(
        below
            .iter()
            .filter(|p| p.command().contains("scentswarm-simavr"))
            .count(),
        5,
        "{:?}",
        below.iter().map(|p| p.command()).collect::<Vec<_>>()
    );
    up.signal(nix::sys::signal::Signal::SIGKILL);
    up.wait_exit(Duration::from_secs(5));
    assert_all_gone(
        "a SIGKILLed up's world, agents and chips",
        &below,
        Duration::from_secs(10),
    );
}
