//! Nothing left behind: every process `up` or `host` starts ends with it,
//! whatever ends it — SIGKILL (its children's lifeline), SIGHUP (its summary
//! printed, its children stopped), an error half way (the launch value
//! dropped), or the shutdown future a caller passes in. Processes are found
//! by their id and start time below the launcher, never by name.

use crate::support::{
    Client, Pid, Proc, assert_all_gone, bin, descendants, free_port, run_name, wait_for,
};
use clap::Parser;
use nix::sys::signal::Signal;
use scentswarm_cli::launch::up::{self, UpArgs};
use std::path::Path;
use std::time::Duration;

/// A five-agent `ring` run that goes on for ten simulated minutes at
/// realtime ×1: long past any of these tests (the flags `up` and `world`
/// share).
pub(crate) const LONG_RING: [&str; 10] = [
    "--scenario",
    "ring",
    "--agents",
    "5",
    "--clock",
    "realtime",
    "--speed",
    "1",
    "--duration",
    "600",
];

/// `up`'s flags for a [`LONG_RING`] run.
fn up_flags(run: &str, port: u16, out: &Path) -> Vec<String> {
    let mut v: Vec<String> = LONG_RING.map(String::from).to_vec();
    v.extend(
        [
            "--rest",
            "none",
            "--view",
            "none",
            "--run",
            run,
            "--port",
            &port.to_string(),
            "--out",
            out.to_str().expect("UTF-8"),
        ]
        .map(String::from),
    );
    v
}

/// `scentswarm up` of [`up_flags`] started, and its world and five agents
/// running with every agent joined; the launcher and what runs below it.
fn start_up(dir: &Path, tag: &str) -> (Proc, Vec<Pid>, String, u16) {
    let (run, port) = (run_name(tag), free_port());
    let mut args = vec!["up".to_string()];
    args.extend(up_flags(&run, port, &dir.join("run")));
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let mut up = Proc::start(&bin("scentswarm"), &args, Some(&dir.join("up.log")));
    let client = Client::open(port, None, Duration::from_secs(30)).expect("the world's router");
    wait_for("five agents alive", Duration::from_secs(60), || {
        assert!(up.is_running(), "up exited: {}", log(dir, "up.log"));
        client.world_state(&run).filter(|s| s.agents_alive == 5)
    });
    drop(client);
    let below = descendants(up.child.id());
    assert_eq!(below.len(), 6, "the world and five agents: {below:?}");
    (up, below, run, port)
}

fn log(dir: &Path, name: &str) -> String {
    std::fs::read_to_string(dir.join(name)).unwrap_or_default()
}

#[test]
fn a_killed_up_leaves_no_world_or_agent_within_ten_seconds() {
    let dir = tempfile::tempdir().expect("tmp");
    let (mut up, below, _, _) = start_up(dir.path(), "killup");
    up.signal(Signal::SIGKILL);
    up.wait_exit(Duration::from_secs(5));
    assert_all_gone(
        "a SIGKILLed up's world and agents",
        &below,
        Duration::from_secs(10),
    );
    // The world stopped as on Ctrl-C, not by a kill: its records are closed.
    let world = log(&dir.path().join("run").join("logs"), "world.log");
    assert!(
        world.contains("launcher that started this process is gone"),
        "{world}"
    );
    assert!(world.contains("world: interrupted"), "{world}");
}

#[test]
fn a_hung_up_up_stops_its_run_prints_its_summary_and_leaves_nothing() {
    let dir = tempfile::tempdir().expect("tmp");
    let (mut up, below, _, _) = start_up(dir.path(), "hupup");
    up.signal(Signal::SIGHUP);
    let status = up.wait_exit(Duration::from_secs(40));
    let text = log(dir.path(), "up.log");
    assert_eq!(status.code(), Some(130), "{status}: {text}");
    for line in [
        "interrupted: the records cover",
        "run directory:",
        "memory at its largest",
    ] {
        assert!(text.contains(line), "no '{line}' in up's output:\n{text}");
    }
    // up waited for each of them before it exited.
    assert_all_gone("a hung-up up's world and agents", &below, Duration::ZERO);
    // The summary is in the run directory as well, for a terminal that is gone.
    let kept = log(&dir.path().join("run").join("logs"), "supervisor.log");
    assert!(kept.contains("run directory:"), "{kept}");
}

/// A world started by hand for hosts, with five vehicles.
fn world_for_hosts(dir: &Path, run: &str, port: u16) -> Proc {
    let out = dir.join("run");
    let listen = format!("tcp/127.0.0.1:{port}");
    let mut args = LONG_RING.to_vec();
    args.extend([
        "--join-timeout-s",
        "120",
        "--run",
        run,
        "--listen",
        &listen,
        "--out",
        out.to_str().expect("UTF-8"),
    ]);
    Proc::start(&bin("world"), &args, Some(&dir.join("world.log")))
}

/// `scentswarm host` of vehicles 0-4 on the world at `port`, with its five
/// agents joined; the host and its agents.
fn start_host(dir: &Path, run: &str, port: u16, name: &str, client: &Client) -> (Proc, Vec<Pid>) {
    let (connect, listen) = (
        format!("tcp/127.0.0.1:{port}"),
        format!("tcp/127.0.0.1:{}", free_port()),
    );
    let host_dir = dir.join(name);
    let args = [
        "host",
        "--ids",
        "0-4",
        "--run",
        run,
        "--connect",
        &connect,
        "--router-listen",
        &listen,
        "--name",
        name,
        "--dir",
        host_dir.to_str().expect("UTF-8"),
    ];
    let log_name = format!("{name}.log");
    let mut host = Proc::start(&bin("scentswarm"), &args, Some(&dir.join(&log_name)));
    wait_for(
        "the host's five agents alive",
        Duration::from_secs(60),
        || {
            assert!(host.is_running(), "host exited: {}", log(dir, &log_name));
            client.world_state(run).filter(|s| s.agents_alive == 5)
        },
    );
    let below = descendants(host.child.id());
    assert_eq!(below.len(), 5, "five agents: {below:?}");
    (host, below)
}

#[test]
fn a_killed_or_hung_up_host_leaves_none_of_its_agents() {
    let dir = tempfile::tempdir().expect("tmp");
    let (run, port) = (run_name("host"), free_port());
    let _world = world_for_hosts(dir.path(), &run, port);
    let client = Client::open(port, None, Duration::from_secs(30)).expect("the world's router");

    let (mut first, below) = start_host(dir.path(), &run, port, "first", &client);
    first.signal(Signal::SIGKILL);
    first.wait_exit(Duration::from_secs(5));
    assert_all_gone("a SIGKILLed host's agents", &below, Duration::from_secs(10));
    wait_for("the world to see them go", Duration::from_secs(30), || {
        client.world_state(&run).filter(|s| s.agents_alive == 0)
    });

    let (mut second, below) = start_host(dir.path(), &run, port, "second", &client);
    second.signal(Signal::SIGHUP);
    let status = second.wait_exit(Duration::from_secs(20));
    let text = log(dir.path(), "second.log");
    assert_eq!(status.code(), Some(130), "{status}: {text}");
    assert!(text.contains("host: stopping the agents"), "{text}");
    assert_all_gone("a hung-up host's agents", &below, Duration::ZERO);
}

/// [`UpArgs`] from `up`'s flags, as the command line parses them.
fn parse_up(flags: &[String]) -> UpArgs {
    #[derive(Parser)]
    struct Up {
        #[command(flatten)]
        up: UpArgs,
    }
    Up::try_parse_from(std::iter::once("up".to_string()).chain(flags.iter().cloned()))
        .unwrap_or_else(|e| panic!("{e}"))
        .up
}

#[test]
fn an_error_after_the_agents_started_leaves_none_of_them() {
    let dir = tempfile::tempdir().expect("tmp");
    let a = parse_up(&up_flags(
        &run_name("failup"),
        free_port(),
        &dir.path().join("run"),
    ));
    let mut started = Vec::new();
    let r = up::run_with(&a, std::future::pending(), &mut |pids| {
        started = pids.iter().filter_map(|&p| Pid::of(p)).collect();
        anyhow::bail!("an error injected once the agents run")
    });
    let e = r.expect_err("up returns the injected error");
    assert!(format!("{e:#}").contains("injected"), "{e:#}");
    assert_eq!(started.len(), 6, "the world and five agents: {started:?}");
    // up returned only once each of them had stopped.
    assert_all_gone(
        "the processes of an up that failed",
        &started,
        Duration::ZERO,
    );
}

#[test]
fn up_in_process_ends_on_the_shutdown_it_is_given_and_leaves_nothing() {
    let dir = tempfile::tempdir().expect("tmp");
    let (run, port) = (run_name("stopup"), free_port());
    let a = parse_up(&up_flags(&run, port, &dir.path().join("run")));
    let (stop, stopped) = tokio::sync::oneshot::channel::<()>();
    let (pids_tx, pids_rx) = std::sync::mpsc::channel();
    let running = std::thread::spawn(move || {
        up::run_with(
            &a,
            async {
                let _ = stopped.await;
            },
            &mut |pids| {
                let _ = pids_tx.send(pids.iter().filter_map(|&p| Pid::of(p)).collect::<Vec<_>>());
                Ok(())
            },
        )
    });
    let started = pids_rx
        .recv_timeout(Duration::from_secs(60))
        .expect("up started its processes");
    let client = Client::open(port, None, Duration::from_secs(30)).expect("the world's router");
    wait_for("five agents alive", Duration::from_secs(60), || {
        client
            .world_state(&run)
            .filter(|s| s.agents_alive == 5 && s.tick >= 1)
    });
    drop(client);
    stop.send(()).expect("up listens");
    let code = running
        .join()
        .expect("up's thread")
        .expect("up ends cleanly");
    assert_eq!(
        format!("{code:?}"),
        format!("{:?}", std::process::ExitCode::from(130))
    );
    assert_all_gone(
        "the processes of an up that was stopped",
        &started,
        Duration::ZERO,
    );
}
