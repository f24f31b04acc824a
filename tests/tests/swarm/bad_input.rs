//! Bad files, flags and networks: each gives one clear sentence on stderr and a
//! non-zero exit, never a panic or a backtrace.

use crate::support::*;
use std::process::Command;

/// Runs a binary and returns (exit code, stderr without colour codes).
fn fails(program: &str, args: &[&str]) -> (i32, String) {
    let o = Command::new(bin(program))
        .args(args)
        .env("ZENOH_RUNTIME", LEAN)
        .env_remove("RUST_LOG")
        .output()
        .expect("runs");
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    (o.status.code().unwrap_or(-1), err)
}

/// One line on stderr, naming `needle`, and a failure exit code.
fn assert_one_sentence(program: &str, args: &[&str], needle: &str) {
    let (code, err) = fails(program, args);
    assert_ne!(code, 0, "{program} {args:?} succeeded");
    assert!(
        !err.contains("panicked") && !err.contains("backtrace"),
        "{err}"
    );
    let lines: Vec<&str> = err.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "{program} {args:?} printed:\n{err}");
    assert!(
        lines[0].contains(needle),
        "{program} {args:?}: '{}' lacks '{needle}'",
        lines[0]
    );
    assert!(
        !lines[0].contains(".rs:"),
        "a source location leaked: {}",
        lines[0]
    );
}

#[test]
fn missing_and_unwritable_files() {
    let dir = tempfile::tempdir().expect("tmp");
    let missing = dir.path().join("nope.toml");
    let missing = missing.to_str().expect("utf-8");
    assert_one_sentence("scentswarm", &["validate", missing], "nope.toml");
    assert_one_sentence(
        "scentswarm",
        &["sim", "--scenario", missing, "--out", "x"],
        "nope.toml",
    );
    assert_one_sentence("world", &["--scenario", missing, "--out", "x"], "nope.toml");
    // A run directory under a regular file cannot be created, even by root.
    let file = dir.path().join("plain");
    std::fs::write(&file, "x").expect("write");
    let under = file.join("run");
    let under = under.to_str().expect("utf-8");
    assert_one_sentence(
        "scentswarm",
        &["sim", "--scenario", "single", "--out", under],
        "run directory",
    );
    let port = free_port().to_string();
    let listen = format!("tcp/127.0.0.1:{port}");
    assert_one_sentence(
        "world",
        &["--scenario", "single", "--out", under, "--listen", &listen],
        "run directory",
    );
    // A directory where a scenario file should be.
    let d = dir.path().to_str().expect("utf-8");
    assert_one_sentence("scentswarm", &["validate", d], d);
    let cfg = dir.path().join("missing.json5");
    let cfg = cfg.to_str().expect("utf-8");
    assert_one_sentence(
        "agent",
        &[
            "--run",
            "x",
            "--id",
            "0",
            "--zenoh-config",
            cfg,
            "--connect-timeout-s",
            "1",
        ],
        "missing.json5",
    );
}

#[test]
fn ports_in_use_and_routers_out_of_reach() {
    let taken = std::net::TcpListener::bind("127.0.0.1:0").expect("bind");
    let port = taken.local_addr().expect("addr").port().to_string();
    let listen = format!("tcp/127.0.0.1:{port}");
    let dir = tempfile::tempdir().expect("tmp");
    let out = dir.path().join("run");
    let out = out.to_str().expect("utf-8");
    assert_one_sentence(
        "world",
        &["--scenario", "single", "--out", out, "--listen", &listen],
        "in use",
    );
    assert_one_sentence(
        "scentswarm",
        &["up", "--port", &port, "--out", out],
        "in use",
    );
    assert_one_sentence("scentswarm", &["router", "--listen", &listen], "in use");

    // Nothing listens on a port we just freed.
    let free = free_port().to_string();
    let nowhere = format!("tcp/127.0.0.1:{free}");
    assert_one_sentence(
        "agent",
        &[
            "--run",
            "x",
            "--id",
            "0",
            "--connect",
            &nowhere,
            "--connect-timeout-s",
            "1",
        ],
        "cannot reach a Zenoh router",
    );
    assert_one_sentence(
        "scentswarm",
        &["status", "--connect", &nowhere],
        "cannot reach a Zenoh router",
    );
    assert_one_sentence(
        "world",
        &["--scenario", "single", "--out", out, "--connect", &nowhere],
        "cannot reach a Zenoh router",
    );
}

#[test]
fn bad_flags_are_refused_by_name() {
    let (code, err) = fails("agent", &["--run", "x", "--id", "minus-one"]);
    assert_eq!(code, 2);
    assert!(err.contains("--id"), "{err}");
    let (code, err) = fails("scentswarm", &["bench", "avr", "--avr-inputs", "0"]);
    assert_eq!(code, 2);
    assert!(err.contains("--avr-inputs"), "{err}");
    assert_one_sentence(
        "world",
        &[
            "--scenario",
            "single",
            "--out",
            "x",
            "--clock",
            "realtime",
            "--speed",
            "-3",
        ],
        "--speed",
    );
}

/// The ROS 2 flags: a bad switch or domain is clap's (exit 2, naming the
/// flag); a vehicle `--ros2-drive` cannot drive is one sentence from `up`,
/// before any process starts.
#[test]
fn bad_ros2_flags_are_refused_by_name() {
    for (program, args, flag) in [
        (
            "world",
            vec!["--scenario", "single", "--out", "x", "--ros2", "maybe"],
            "--ros2",
        ),
        (
            "world",
            vec!["--scenario", "single", "--out", "x", "--ros2-domain", "233"],
            "--ros2-domain",
        ),
        (
            "agent",
            vec!["--run", "x", "--id", "1", "--ros2-domain", "300"],
            "--ros2-domain",
        ),
        (
            "agent",
            vec!["--run", "x", "--id", "1", "--ros2-wait-ms", "5"],
            "--ros2-drive",
        ),
        (
            "agent",
            vec!["--run", "x", "--id", "1", "--ros2-drive", "--avr", "f.elf"],
            "--ros2-drive",
        ),
    ] {
        let (code, err) = fails(program, &args);
        assert_eq!(code, 2, "{program} {args:?}: {err}");
        assert!(
            err.contains(flag) && !err.contains("panicked"),
            "{program} {args:?}: {err}"
        );
    }
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("run");
    let out = out.to_str().expect("utf-8");
    let port = free_port().to_string();
    for (args, needle) in [
        (
            vec!["--ros2-drive", "12"],
            "--ros2-drive 12: the scenario has no vehicle 12",
        ),
        (
            vec!["--ros2-drive", "3", "--ros2", "off"],
            "--ros2-drive needs the swarm to be a ROS 2 graph",
        ),
        (
            vec!["--ros2-drive", "3", "--external", "3"],
            "vehicle 3 is also --external",
        ),
    ] {
        let mut all = vec!["up", "--scenario", "multi", "--port", &port, "--out", out];
        all.extend(args);
        assert_one_sentence("scentswarm", &all, needle);
    }
    let (code, err) = fails(
        "agent",
        &["--run", "x", "--id", "1", "--ros2-drive", "--ros2", "off"],
    );
    assert_ne!(code, 0);
    assert!(
        err.contains("--ros2-drive needs the agent to be a ROS 2 node"),
        "{err}"
    );
}

/// `scentswarm host`: bad ids, a world nobody can reach, an id the run does
/// not have and an id another host already runs: each one sentence and a
/// non-zero exit, before any agent of it starts.
#[test]
fn a_host_refuses_bad_ids_an_unreachable_world_and_another_hosts_vehicles() {
    use std::time::Duration;
    let tmp = tempfile::tempdir().expect("tempdir");
    let dir = |name: &str| tmp.path().join(name).to_string_lossy().into_owned();
    let (port, run) = (free_port(), run_name("hostbad"));
    let world_at = format!("tcp/127.0.0.1:{port}");
    let host = |ids: &'static str, name: &'static str| -> Vec<String> {
        [
            "host",
            "--ids",
            ids,
            "--name",
            name,
            "--run",
            &run,
            "--connect",
            &world_at,
            "--world-timeout-s",
            "3",
            "--dir",
            &dir(name),
        ]
        .iter()
        .map(|s| s.to_string())
        .chain([
            "--router-listen".to_string(),
            format!("tcp/127.0.0.1:{}", free_port()),
        ])
        .collect()
    };
    let check = |args: &[String], needle: &str| {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        assert_one_sentence("scentswarm", &args, needle);
    };
    let bad: Vec<String> = host("3-1", "h");
    let (code, err) = fails(
        "scentswarm",
        &bad.iter().map(String::as_str).collect::<Vec<_>>(),
    );
    assert_eq!(code, 2);
    assert!(err.contains("'3-1': the range goes down"), "{err}");
    check(&host("0-3", "h"), "no world answers");
    let world = Proc::start(
        &bin("world"),
        &[
            "--scenario",
            "ring",
            "--agents",
            "12",
            "--clock",
            "lockstep",
            "--duration",
            "100",
            "--run",
            &run,
            "--out",
            &dir("run"),
            "--listen",
            &world_at,
            "--join-timeout-s",
            "120",
        ],
        Some(&tmp.path().join("world.log")),
    );
    wait_for("the world's router", Duration::from_secs(20), || {
        std::net::TcpStream::connect(("127.0.0.1", port)).ok()
    });
    check(&host("10-12", "h"), "has no vehicle 12");
    let log = tmp.path().join("host-a.log");
    let host_a: Vec<String> = host("0-3", "host-a");
    let mut a = Proc::start(
        &bin("scentswarm"),
        &host_a.iter().map(String::as_str).collect::<Vec<_>>(),
        Some(&log),
    );
    wait_for("host-a's agents", Duration::from_secs(30), || {
        std::fs::read_to_string(&log)
            .ok()
            .filter(|t| t.contains("host 'host-a': agents of vehicles 0-3"))
    });
    check(
        &host("3-5", "host-b"),
        "vehicle 3 is claimed by host 'host-a'",
    );
    a.signal(nix::sys::signal::Signal::SIGINT);
    a.wait_exit(Duration::from_secs(15));
    drop(world);
}
