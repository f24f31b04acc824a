//! The soak: `scentswarm up` with 50 agents at realtime ×50 under the combined
//! nemesis (agents and the world killed, partitions, loss bursts, delays) for
//! `SCENTSWARM_SOAK_MINUTES` minutes of wall time (5 by default; CI runs it).
//! The run must complete and pass the checker, and the world's and the
//! agents' memory, open file descriptors and the checkpoint's size must not
//! grow after the first minute. The figures are printed every 30 s and at the
//! end, with the collisions beside those of the same scenario run in process
//! without faults (a crowd of 50 at the goal for hours touches now and then
//! even without faults: the paper's controllers are not collision-free there).

use crate::support::{LEAN, bin, free_port, run_name};
use std::path::Path;
use std::time::{Duration, Instant};

/// A process's resident memory, bytes, and its open file descriptors.
fn usage(pid: u32) -> Option<(u64, usize)> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let kb: u64 = status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))?
        .trim()
        .trim_end_matches("kB")
        .trim()
        .parse()
        .ok()?;
    let fds = std::fs::read_dir(format!("/proc/{pid}/fd")).ok()?.count();
    Some((kb * 1024, fds))
}

/// The children of `parent`: (pid, whether it is the world).
fn children(parent: u32) -> Vec<(u32, bool)> {
    let Ok(dir) = std::fs::read_dir("/proc") else {
        return Vec::new();
    };
    dir.filter_map(|e| {
        let pid: u32 = e.ok()?.file_name().to_str()?.parse().ok()?;
        let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
        // The fields after the command's closing parenthesis: state, ppid, ...
        let ppid: u32 = stat
            .rsplit_once(')')?
            .1
            .split_whitespace()
            .nth(1)?
            .parse()
            .ok()?;
        (ppid == parent).then_some(())?;
        let cmd = std::fs::read(format!("/proc/{pid}/cmdline")).ok()?;
        let exe = cmd.split(|&b| b == 0).next()?;
        Some((pid, exe.ends_with(b"/world")))
    })
    .collect()
}

/// One reading of the swarm's resources.
#[derive(Debug, Clone, Copy, Default)]
struct Reading {
    at_s: f64,
    world_rss: u64,
    world_fds: usize,
    agents: usize,
    agents_rss: u64,
    agents_fds: usize,
    checkpoint: u64,
}

fn read(up: u32, out: &Path, at_s: f64) -> Reading {
    let mut r = Reading {
        at_s,
        checkpoint: std::fs::metadata(out.join("checkpoint.bin")).map_or(0, |m| m.len()),
        ..Reading::default()
    };
    for (pid, world) in children(up) {
        let Some((rss, fds)) = usage(pid) else {
            continue;
        };
        if world {
            (r.world_rss, r.world_fds) = (rss, fds);
        } else {
            r.agents += 1;
            r.agents_rss += rss;
            r.agents_fds += fds;
        }
    }
    r
}

fn mb(b: u64) -> f64 {
    b as f64 / 1e6
}

fn show(r: &Reading) -> String {
    format!(
        "t {:>5.0} s: world {:.1} MB, {} fds | {} agents {:.1} MB ({:.1} MB each), {} fds | checkpoint {} B",
        r.at_s,
        mb(r.world_rss),
        r.world_fds,
        r.agents,
        mb(r.agents_rss),
        mb(r.agents_rss) / r.agents.max(1) as f64,
        r.agents_fds,
        r.checkpoint
    )
}

/// The largest of each figure over `readings` (only those with every agent running).
fn peak<'a>(readings: impl Iterator<Item = &'a Reading>) -> Reading {
    readings.fold(Reading::default(), |p, r| Reading {
        at_s: r.at_s,
        world_rss: p.world_rss.max(r.world_rss),
        world_fds: p.world_fds.max(r.world_fds),
        agents: p.agents.max(r.agents),
        agents_rss: p.agents_rss.max(r.agents_rss),
        agents_fds: p.agents_fds.max(r.agents_fds),
        checkpoint: p.checkpoint.max(r.checkpoint),
    })
}

const AGENTS: usize = 50;
const SPEED: f64 = 50.0;

#[test]
#[ignore = "a soak of 5 minutes (SCENTSWARM_SOAK_MINUTES): .ci/run runs it"]
fn a_combined_nemesis_for_minutes_leaves_a_checked_run_and_nothing_grows() {
    let minutes: f64 = std::env::var("SCENTSWARM_SOAK_MINUTES")
        .ok()
        .map_or(5.0, |m| {
            m.parse().expect("SCENTSWARM_SOAK_MINUTES: minutes")
        });
    let duration_s = (minutes * 60.0 * SPEED).round();
    let dir = tempfile::tempdir().expect("tmp");
    let out = dir.path().join("run");
    let scenario = dir.path().join("soak.toml");
    std::fs::write(
        &scenario,
        format!(
            "name = \"soak\"\nseed = 1\nduration_s = {duration_s}\ncontroller = \"fuzzy\"\nfailsafe = \"clearance\"\n\n[layout]\nkind = \"random\"\ncount = {AGENTS}\n"
        ),
    )
    .expect("the scenario");
    let port = free_port().to_string();
    let mut up = std::process::Command::new(bin("scentswarm"))
        .args(["up", "--scenario", scenario.to_str().expect("utf-8")])
        .args(["--clock", "realtime", "--speed", &SPEED.to_string()])
        .args(["--port", &port, "--rest", "none", "--view", "none"])
        .args(["--run", &run_name("soak")])
        .args([
            "--chaos",
            "kill-agents=20s,kill-world=45s,partition=15s,loss=20s,delay=25s",
            "--count",
            "3",
        ])
        .args(["--out", out.to_str().expect("utf-8")])
        .env("ZENOH_RUNTIME", LEAN)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("scentswarm up");
    let started = Instant::now();
    // The duration, the time the world was down (about a second a resume), and
    // the end of the run: run.mcap and `check` over all the records (9 million
    // rows after an hour, minutes in debug builds).
    let limit = Duration::from_secs_f64(minutes * 60.0 * 1.15 + 300.0);
    let mut readings = Vec::new();
    let status = loop {
        if let Some(st) = up.try_wait().expect("wait") {
            break st;
        }
        if started.elapsed() >= limit {
            // Stop the swarm before failing: nothing of it outlives the test.
            if let Ok(pid) = i32::try_from(up.id()) {
                let _ = nix::sys::signal::kill(
                    nix::unistd::Pid::from_raw(pid),
                    nix::sys::signal::Signal::SIGTERM,
                );
            }
            let _ = up.wait();
            panic!("the soak did not end within {limit:?}");
        }
        std::thread::sleep(Duration::from_secs(2));
        // The world writes metrics.json as the run ends, then run.mcap and the
        // pictures from the whole records: that is not the run's own memory.
        if out.join("metrics.json").exists() {
            continue;
        }
        let r = read(up.id(), &out, started.elapsed().as_secs_f64());
        if readings.len() % 15 == 0 {
            eprintln!("soak {}", show(&r));
        }
        readings.push(r);
    };
    let output = up.wait_with_output().expect("output");
    let (stdout, stderr) = (
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr),
    );
    let log = std::fs::read_to_string(out.join("logs/supervisor.log")).unwrap_or_default();
    assert!(status.success(), "{stdout}\n{stderr}\n{log}");
    assert!(stdout.contains("every check passed"), "{stdout}");
    let kills = |what: &str| log.matches(what).count();
    eprintln!(
        "soak: {} agent kills, {} world kills, {} partitions, {} loss bursts, {} delays over {minutes} min",
        kills("chaos: killed agents"),
        kills("chaos: killed the world"),
        kills("chaos: partition"),
        kills("chaos: loss"),
        kills("chaos: delay")
    );
    assert!(
        kills("chaos: killed the world") >= 2 && kills("chaos: partition") >= 2,
        "the nemesis did not strike: {log}"
    );
    // Every agent running: a reading taken just after a kill or while the world
    // was down says less, not more.
    let whole: Vec<&Reading> = readings
        .iter()
        .filter(|r| r.agents == AGENTS && r.world_rss > 0)
        .collect();
    let first = peak(
        whole
            .iter()
            .copied()
            .filter(|r| (60.0..120.0).contains(&r.at_s)),
    );
    let end_s = readings.last().map_or(0.0, |r| r.at_s);
    let last = peak(whole.iter().copied().filter(|r| r.at_s >= end_s - 60.0));
    eprintln!("soak peak in minute 2:    {}", show(&first));
    eprintln!("soak peak in the last minute: {}", show(&last));
    let metrics: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("metrics.json")).expect("metrics.json"),
    )
    .expect("json");
    let baseline = {
        let s = scentswarm_model::scenario::file::load(&scenario).expect("the scenario");
        scentswarm_world::Simulation::new(&s)
            .run(&mut scentswarm_world::record::NullRecorder, &mut |_, _| {})
            .expect("in process")
            .summary
            .collisions
    };
    eprintln!(
        "soak collisions: {} pairs under the nemesis (every one in events.jsonl: check passed), {baseline} pairs without faults in process",
        metrics["summary"]["collisions"]
    );
    assert!(
        first.agents == AGENTS && last.agents == AGENTS,
        "readings with every agent up"
    );
    let grew = |a: u64, b: u64, slack: u64| b > a + a / 5 + slack;
    assert!(
        !grew(first.world_rss, last.world_rss, 4_000_000),
        "the world's memory grew: {} → {}",
        show(&first),
        show(&last)
    );
    assert!(
        !grew(first.agents_rss, last.agents_rss, 20_000_000),
        "the agents' memory grew: {} → {}",
        show(&first),
        show(&last)
    );
    assert!(
        last.world_fds <= first.world_fds + 8 && last.agents_fds <= first.agents_fds + 8,
        "file descriptors grew: {} → {}",
        show(&first),
        show(&last)
    );
    assert!(
        last.checkpoint <= first.checkpoint + 4096,
        "the checkpoint grew: {} → {}",
        show(&first),
        show(&last)
    );
}
