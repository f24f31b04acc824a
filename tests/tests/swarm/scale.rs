//! Thousands of agent processes on this machine: `scentswarm up` at 2 000
//! agents in realtime (CI's step; ignored by default, it takes a few minutes):
//! every agent joins, the run goes its whole length, `scentswarm check`
//! passes on its records, and nothing is left running after it.

use crate::support::{
    Proc, assert_all_gone, assert_checked, bin, descendants, free_port, run_name,
};
use scentswarm_cli::launch::up::headless_realtime_args;
use scentswarm_records::RunDir;
use scentswarm_world::scenario_args::ScenarioArgs;
use std::time::{Duration, Instant};

/// Agents of CI's run.
const AGENTS: u32 = 2_000;
/// Its simulated length, s, and its speed (realtime ×2: a sample every 0.5 s).
const DURATION_S: u32 = 60;
const SPEED: u32 = 2;

#[test]
#[ignore = "2 000 agent processes for a few minutes: run by .ci/run (scale::)"]
fn two_thousand_agents_join_run_in_realtime_and_pass_the_check() {
    let dir = tempfile::tempdir().expect("tmp");
    let out = dir.path().join("run");
    let (run, port) = (run_name("scale"), free_port());
    let scenario = ScenarioArgs {
        agents: Some(AGENTS),
        duration: Some(f64::from(DURATION_S)),
        ..ScenarioArgs::named("random")
    };
    let args = headless_realtime_args(
        &scenario,
        f64::from(SPEED),
        port,
        &run.parse().expect("a run name"),
        &out,
    );
    let started = Instant::now();
    let log = dir.path().join("up.log");
    // Started as a user starts it, without the tests' one-thread Zenoh
    // runtime (`support::LEAN`): the world of thousands of agents needs its
    // router's threads, and `up` gives the agents their lean runtime itself.
    let file = std::fs::File::create(&log).expect("up's log");
    let mut cmd = std::process::Command::new(bin("scentswarm"));
    cmd.args(args)
        .env_remove("ZENOH_RUNTIME")
        .stdout(file.try_clone().expect("dup"))
        .stderr(file);
    scentswarm_net::lifeline::hand_to(&mut cmd).expect("the test's lifeline");
    let mut up = Proc {
        child: cmd.spawn().expect("start scentswarm up"),
        name: "scentswarm up".into(),
    };
    // Everything below `up`, read while it runs: what must be gone after it.
    let mut below = Vec::new();
    while up.is_running() {
        if below.len() <= AGENTS as usize {
            below = descendants(up.child.id());
        }
        assert!(
            started.elapsed() < Duration::from_secs(900),
            "up ran for 15 minutes: {}",
            std::fs::read_to_string(&log).unwrap_or_default()
        );
        std::thread::sleep(Duration::from_secs(1));
    }
    let status = up.wait_exit(Duration::ZERO);
    let said = std::fs::read_to_string(&log).expect("up's log");
    println!("{said}");
    assert!(status.success(), "up failed ({status}):\n{said}");
    assert!(
        said.contains(&format!("all {AGENTS} agents joined")),
        "up did not say that every agent joined:\n{said}"
    );
    assert!(
        below.len() > AGENTS as usize,
        "the world and {AGENTS} agents were never all running below up: {}",
        below.len()
    );
    assert_checked(&out);
    let m = RunDir::new(&out).read_metrics().expect("metrics.json");
    let s = &m.summary;
    assert_eq!(s.vehicles, AGENTS as usize);
    assert_eq!(s.duration_s, f64::from(DURATION_S));
    println!(
        "{AGENTS} agents, realtime ×{SPEED}, {DURATION_S} s: lost samples {}, lost commands {}, stale stops {}; up took {:.0} s in all",
        s.lost_samples,
        s.lost_commands,
        s.stale_stops,
        started.elapsed().as_secs_f64()
    );
    assert_all_gone(
        "the world and the agents below up",
        &below,
        Duration::from_secs(10),
    );
}

/// `scentswarm bench scale` at a size this test can afford: one row, every
/// column filled, the check passed.
#[test]
fn bench_scale_prints_a_row_per_size_with_its_figures() {
    let out = std::process::Command::new(bin("scentswarm"))
        .args(["bench", "scale", "--agents", "4,6", "--samples", "8"])
        .env("ZENOH_RUNTIME", crate::support::LEAN)
        .output()
        .expect("scentswarm bench scale");
    let said = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{said}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for n in [4, 6] {
        let row = said
            .lines()
            .find(|l| l.trim_start().starts_with(&format!("{n} |")))
            .unwrap_or_else(|| panic!("no row for {n} agents:\n{said}"));
        let cells: Vec<&str> = row.split('|').map(str::trim).collect();
        assert_eq!(cells.len(), 10, "{row}");
        assert!(cells[1].ends_with(" s"), "all joined: {row}");
        assert!(
            cells[5].contains("ms") && cells[6].contains("µs each"),
            "CPU: {row}"
        );
        assert_eq!(cells[9], "passed", "{row}");
    }
}
