//! The swarm across container hosts: `deploy/compose.yaml` run for real, the
//! world and three hosts (four vehicles each, each host on its own network
//! link), under Docker with docker-compose. Hosts are killed and started
//! again, cut off and linked again; the world is killed and its restart
//! policy starts it again from the checkpoint on its volume. Each test is its
//! own Compose project, named after its run, with its own ports, networks and
//! volume, all removed when it ends, pass or fail.
//!
//! Needs Docker, docker-compose and the image of
//! `deploy/container/build.sh`, named in `SCENTSWARM_IMAGE` (`.ci/run` makes
//! it; without it every test here fails and says so).

use crate::support::{
    Client, assert_checked, assert_stopped_and_resumed, bin, event_times, events, free_port, must,
    run_name,
};
use nix::sys::signal::{Signal, kill};
use nix::unistd::Pid;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

fn compose_file() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../deploy/compose.yaml")
}

fn docker(args: &[&str]) -> String {
    must(Command::new("docker").args(args))
}

/// A run of deploy/compose.yaml as its own Compose project, taken down with
/// its volume and networks when dropped.
struct Project {
    name: String,
    run: String,
    env: Vec<(String, String)>,
    /// Compose files besides deploy/compose.yaml (overrides).
    more: Vec<PathBuf>,
    router_port: u16,
    rest_port: u16,
    view_port: u16,
}

impl Project {
    /// `docker-compose up -d` with the compose file's variables set to `vars`
    /// (besides the run name, the image and free ports).
    fn up(tag: &str, vars: &[(&str, &str)]) -> Project {
        let p = Project::new(tag, vars);
        p.compose(&["up", "-d", "--no-color", "--quiet-pull"]);
        p
    }

    /// The project, not started.
    fn new(tag: &str, vars: &[(&str, &str)]) -> Project {
        let image = std::env::var("SCENTSWARM_IMAGE").unwrap_or_else(|_| {
            panic!(
                "SCENTSWARM_IMAGE is not set: build the image with deploy/container/build.sh \
                 (on a machine that can pull nothing, its base with make-base.sh) and name it there"
            )
        });
        let run = run_name(tag);
        let (router_port, rest_port, view_port) = (free_port(), free_port(), free_port());
        let mut env: Vec<(String, String)> = [
            ("SCENTSWARM_IMAGE", image),
            ("SS_RUN", run.clone()),
            ("SS_ROUTER_PORT", router_port.to_string()),
            ("SS_REST_PORT", rest_port.to_string()),
            ("SS_VIEW_PORT", view_port.to_string()),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect();
        env.extend(
            vars.iter()
                .map(|(k, v)| ((*k).to_string(), (*v).to_string())),
        );
        Project {
            name: format!("ss{}", run.to_lowercase()),
            run,
            env,
            more: Vec::new(),
            router_port,
            rest_port,
            view_port,
        }
    }

    fn compose_cmd(&self, args: &[&str]) -> Command {
        let mut c = Command::new("docker-compose");
        c.args(["-p", &self.name, "-f"]).arg(compose_file());
        for f in &self.more {
            c.arg("-f").arg(f);
        }
        c.args(args)
            .envs(self.env.iter().map(|(k, v)| (k.as_str(), v.as_str())));
        c
    }

    fn compose(&self, args: &[&str]) -> String {
        must(&mut self.compose_cmd(args))
    }

    /// The container of a service.
    fn container(&self, service: &str) -> String {
        self.compose(&["ps", "-q", service])
    }

    fn inspect(&self, service: &str, format: &str) -> String {
        docker(&["inspect", "-f", format, &self.container(service)])
    }

    /// Waits for the world to end by itself; its exit code.
    fn world_exit(&self, timeout: Duration) -> i64 {
        self.exit_of("world", timeout)
    }

    /// Waits for `service` to end by itself (and not be restarted); its exit code.
    fn exit_of(&self, service: &str, timeout: Duration) -> i64 {
        let until = Instant::now() + timeout;
        loop {
            let st = self.inspect(
                service,
                "{{.State.Status}} {{.State.Restarting}} {{.State.ExitCode}}",
            );
            let f: Vec<&str> = st.split_whitespace().collect();
            if f.first() == Some(&"exited") && f.get(1) == Some(&"false") {
                return f.get(2).and_then(|c| c.parse().ok()).unwrap_or(-1);
            }
            assert!(
                Instant::now() < until,
                "{service} did not finish within {timeout:?} ({st}):\n{}",
                self.logs()
            );
            std::thread::sleep(Duration::from_millis(250));
        }
    }

    /// The world's run directory, copied out of its volume into `to`.
    fn copy_run(&self, to: &Path) -> PathBuf {
        let from = format!("{}:/runs/{}", self.container("world"), self.run);
        docker(&["cp", &from, &to.to_string_lossy()]);
        to.join(&self.run)
    }

    fn logs(&self) -> String {
        self.compose_cmd(&["logs", "--no-color", "--tail", "30"])
            .output()
            .map(|o| String::from_utf8_lossy(&o.stdout).into_owned())
            .unwrap_or_default()
    }

    /// A Zenoh client of the world's router through its published port.
    fn client(&self) -> Client {
        Client::connect(self.router_port)
    }

    /// The world's state, once it answers with every vehicle alive.
    fn all_alive(&self, c: &Client, timeout: Duration) -> crate::support::WorldState {
        crate::support::wait_for("every vehicle alive", timeout, || {
            c.world_state(&self.run)
                .filter(|w| w.phase == crate::support::Phase::Running)
                .filter(|w| w.vehicles.iter().all(|v| v.alive && !v.stale))
        })
    }

    /// The vehicles of `ids`, stale or not, as the world says now.
    fn stale(&self, c: &Client, ids: &[u32]) -> Vec<bool> {
        let w = c.world_state(&self.run).expect("the world answers");
        ids.iter()
            .map(|&id| {
                w.vehicles
                    .iter()
                    .find(|v| v.pose.id == id)
                    .is_none_or(|v| v.stale)
            })
            .collect()
    }
}

impl Drop for Project {
    fn drop(&mut self) {
        if std::thread::panicking() {
            eprintln!("compose project {} logs:\n{}", self.name, self.logs());
        }
        let _ = self
            .compose_cmd(&["down", "-v", "--remove-orphans", "-t", "3"])
            .output();
    }
}

/// trajectory.csv of the compose file's scenario (ring, 12 vehicles) over
/// `duration_s`, in process.
fn ring_trajectory(duration_s: f64) -> Vec<u8> {
    let s = scentswarm_model::scenario::builtin::ring(12).expect("ring");
    crate::support::sim_trajectory(s, duration_s)
}

fn assert_same_trajectory(dir: &Path, duration_s: f64) {
    let got = std::fs::read(dir.join("trajectory.csv")).expect("trajectory.csv");
    let want = ring_trajectory(duration_s);
    assert!(
        got == want,
        "trajectory.csv across containers differs from sim ({} vs {} bytes)",
        got.len(),
        want.len()
    );
}

#[test]
#[ignore = "needs Docker, docker-compose and SCENTSWARM_IMAGE (run by .ci/run)"]
fn lockstep_across_three_host_containers_is_sim_byte_for_byte() {
    let p = Project::up("ctls", &[("SS_CLOCK", "lockstep"), ("SS_DURATION", "300")]);
    assert_eq!(p.world_exit(Duration::from_secs(240)), 0, "{}", p.logs());
    // The world's last word ends each host, with its agents, and success.
    for host in ["host-a", "host-b", "host-c"] {
        assert_eq!(p.exit_of(host, Duration::from_secs(20)), 0, "{}", p.logs());
    }
    let tmp = tempfile::tempdir().expect("tempdir");
    let dir = p.copy_run(tmp.path());
    assert_same_trajectory(&dir, 300.0);
    assert_checked(&dir);
}

#[test]
#[ignore = "needs Docker, docker-compose and SCENTSWARM_IMAGE (run by .ci/run)"]
fn the_world_killed_in_its_container_resumes_from_its_volume_byte_for_byte() {
    let p = Project::up("ctwk", &[("SS_CLOCK", "lockstep"), ("SS_DURATION", "4000")]);
    let c = p.client();
    crate::support::wait_for(
        "the world past sample 300",
        Duration::from_secs(120),
        || c.world_state(&p.run).filter(|w| w.tick >= 300),
    );
    // A crash, as an OOM kill is: SIGKILL to the world's process (from this
    // machine, where it has a PID of its own). `docker kill` would be a
    // manual stop, which no restart policy undoes.
    let pid: i32 = p
        .inspect("world", "{{.State.Pid}}")
        .parse()
        .expect("the world's PID");
    kill(Pid::from_raw(pid), Signal::SIGKILL).expect("SIGKILL the world");
    assert_eq!(p.world_exit(Duration::from_secs(300)), 0, "{}", p.logs());
    let restarts = p.inspect("world", "{{.RestartCount}}");
    assert_eq!(
        restarts, "1",
        "the restart policy started the world again once"
    );
    let tmp = tempfile::tempdir().expect("tempdir");
    let dir = p.copy_run(tmp.path());
    assert_same_trajectory(&dir, 4000.0);
    assert_checked(&dir);
    let log = p.compose(&["logs", "--no-color", "world"]);
    assert!(log.contains("resuming run"), "{log}");
}

/// A realtime run (×2) where host-a goes away for 10 s of wall time and comes
/// back (`away`, `back` do it): host-a's vehicles stop within their command
/// timeout and move again after it is back; the others never stop; the run
/// passes the checker.
fn host_away_and_back(
    tag: &str,
    transport: &str,
    before: impl Fn(&Project),
    away: impl Fn(&Project),
    back: impl Fn(&Project),
) {
    let p = Project::up(
        tag,
        &[
            ("SS_CLOCK", "realtime"),
            ("SS_SPEED", "2"),
            ("SS_DURATION", "120"),
            ("SS_TRANSPORT", transport),
        ],
    );
    let c = p.client();
    p.all_alive(&c, Duration::from_secs(60));
    before(&p);
    std::thread::sleep(Duration::from_secs(2));
    // The cut takes effect somewhere inside `away` (a busy Docker daemon may
    // take seconds to answer): the stop is judged from both ends.
    let t_away = c.world_state(&p.run).expect("the world answers").t;
    away(&p);
    let t_gone = c.world_state(&p.run).expect("the world answers").t;
    let gone = Instant::now();
    let a = [0, 1, 2, 3];
    crate::support::wait_for("host-a's vehicles stale", Duration::from_secs(15), || {
        p.stale(&c, &a).iter().all(|s| *s).then_some(())
    });
    assert!(
        p.stale(&c, &[4, 5, 6, 7, 8, 9, 10, 11]).iter().all(|s| !s),
        "the other hosts' vehicles go on"
    );
    std::thread::sleep(Duration::from_secs(10).saturating_sub(gone.elapsed()));
    let t_back = c.world_state(&p.run).expect("the world answers").t;
    back(&p);
    crate::support::wait_for(
        "host-a's vehicles move again",
        Duration::from_secs(40),
        || p.stale(&c, &a).iter().all(|s| !s).then_some(()),
    );
    drop(c);
    assert_eq!(p.world_exit(Duration::from_secs(120)), 0, "{}", p.logs());
    let tmp = tempfile::tempdir().expect("tempdir");
    let dir = p.copy_run(tmp.path());
    assert_checked(&dir);
    let ev = events(&dir);
    let all: Vec<String> = ev.iter().map(ToString::to_string).collect();
    let all = all.join("\n");
    assert_stopped_and_resumed(&ev, &a, (t_away, t_gone, t_back));
    for id in 4..12 {
        assert!(
            event_times(&ev, "stale_stop", id).is_empty(),
            "vehicle {id} (another host's) stopped:\n{all}"
        );
    }
}

#[test]
#[ignore = "needs Docker, docker-compose and SCENTSWARM_IMAGE (run by .ci/run)"]
fn a_host_container_killed_and_started_again_rejoins_and_the_tools_reach_the_run() {
    host_away_and_back(
        "ctkill",
        "tcp",
        tools_reach_the_run,
        |p| {
            docker(&["kill", &p.container("host-a")]);
        },
        |p| {
            docker(&["start", &p.container("host-a")]);
        },
    );
}

/// The user's tools from this machine, through the published ports:
/// `scentswarm status` (each vehicle's host), curl on REST, the view.
fn tools_reach_the_run(p: &Project) {
    let status = must(Command::new(bin("scentswarm")).args([
        "status",
        "--run",
        &p.run,
        "--connect",
        &format!("tcp/127.0.0.1:{}", p.router_port),
    ]));
    for host in ["host-a", "host-b", "host-c"] {
        assert_eq!(
            status.lines().filter(|l| l.contains(host)).count(),
            4,
            "status shows four vehicles on {host}:\n{status}"
        );
    }
    let rest = must(Command::new("curl").args([
        "-sf",
        &format!(
            "http://127.0.0.1:{}/swarm/{}/world/state",
            p.rest_port, p.run
        ),
    ]));
    assert!(rest.contains(&format!("\"run\":\"{}\"", p.run)), "{rest}");
    let log = p.compose(&["logs", "--no-color", "view"]);
    let token = log
        .split("token=")
        .nth(1)
        .and_then(|t| {
            t.split(|c: char| !c.is_ascii_alphanumeric() && c != '-' && c != '_')
                .next()
        })
        .unwrap_or_else(|| panic!("the view printed no address with its token:\n{log}"));
    let page = must(Command::new("curl").args([
        "-sf",
        &format!("http://127.0.0.1:{}/?token={token}", p.view_port),
    ]));
    assert!(
        page.contains("<html") || page.contains("<!DOCTYPE"),
        "{page}"
    );
}

fn cut_and_linked(transport: &str) {
    let net = |p: &Project| format!("{}_link-a", p.name);
    host_away_and_back(
        &format!("ctcut{transport}"),
        transport,
        |_| {},
        |p| {
            docker(&["network", "disconnect", &net(p), &p.container("host-a")]);
        },
        |p| {
            docker(&["network", "connect", &net(p), &p.container("host-a")]);
        },
    );
}

#[test]
#[ignore = "needs Docker, docker-compose and SCENTSWARM_IMAGE (run by .ci/run)"]
fn a_host_cut_off_for_10_s_rejoins_over_tcp() {
    cut_and_linked("tcp");
}

#[test]
#[ignore = "needs Docker, docker-compose and SCENTSWARM_IMAGE (run by .ci/run)"]
fn a_host_cut_off_for_10_s_rejoins_over_udp() {
    cut_and_linked("udp");
}

/// A client configuration with the credentials of host `name`'s router
/// (`NAME.json5` of `scentswarm secure`): what a host that forges commands
/// would present.
fn as_host(sec: &Path, name: &str) -> PathBuf {
    let text = std::fs::read_to_string(sec.join(format!("{name}.json5"))).expect("host file");
    let mut v: serde_json::Value = serde_json::from_str(&text).expect("JSON");
    v["mode"] = "client".into();
    let path = sec.join(format!("{name}-as-client.json5"));
    scentswarm_net::session::write_private(&path, &v.to_string()).expect("write");
    path
}

#[test]
#[ignore = "needs Docker, docker-compose and SCENTSWARM_IMAGE (run by .ci/run)"]
fn secure_across_hosts_a_host_forging_another_hosts_commands_is_refused() {
    let mut p = Project::new(
        "ctsec",
        &[("SS_CLOCK", "lockstep"), ("SS_DURATION", "3000")],
    );
    let tmp = tempfile::tempdir().expect("tempdir");
    let sec = tmp.path().join("secure");
    must(Command::new(bin("scentswarm")).args([
        "secure",
        "--scenario",
        "ring",
        "--agents",
        "12",
        "--run",
        &p.run,
        "--listen",
        "tcp/0.0.0.0:7447",
        "--connect",
        "tcp/world:7447",
        "--host",
        "host-a=0-3",
        "--host",
        "host-b=4-7",
        "--host",
        "host-c=8-11",
        "--out",
        &sec.to_string_lossy(),
    ]));
    p.env
        .push(("SS_SECURE".into(), sec.to_string_lossy().into_owned()));
    p.more
        .push(compose_file().with_file_name("compose.secure.yaml"));
    // Host-b's credentials, from this machine: before the run starts, it
    // answers each of its own vehicle 4's Senses with a forged full-speed
    // spin on host-a's vehicle 0.
    p.compose(&["up", "-d", "--no-color", "world"]);
    let intruder = crate::support::wait_for(
        "host-b's credentials admitted",
        Duration::from_secs(60),
        || {
            Client::open(
                p.router_port,
                Some(&as_host(&sec, "host-b")),
                Duration::from_secs(2),
            )
            .ok()
        },
    );
    let seen = std::sync::Arc::new(crate::security::Seen::default());
    let _subs = crate::security::start_intruder(&intruder, &p.run, (4, 0), &seen);
    p.compose(&["up", "-d", "--no-color"]);
    let observer = Client::open(
        p.router_port,
        Some(&sec.join("observer.json5")),
        Duration::from_secs(10),
    )
    .expect("the observer's session");
    let late = crate::support::wait_for("sample 2000", Duration::from_secs(120), || {
        observer.world_state(&p.run).filter(|w| w.tick >= 2000)
    });
    let link = &late.vehicles[0].link;
    assert_eq!(late.vehicles[0].pose.id, 0);
    assert_eq!(link.cmd_received, link.cmd_accepted, "{link:?}");
    assert_eq!((link.cmd_duplicate, link.cmd_rejected), (0, 0), "{link:?}");
    assert_eq!(late.unknown_commands, 0);
    drop(observer);
    assert_eq!(p.world_exit(Duration::from_secs(240)), 0, "{}", p.logs());
    // The world's last word passes the access rules to every host.
    for host in ["host-a", "host-b", "host-c"] {
        assert_eq!(p.exit_of(host, Duration::from_secs(20)), 0, "{}", p.logs());
    }
    let load = |c: &std::sync::atomic::AtomicU64| c.load(std::sync::atomic::Ordering::Relaxed);
    let (own, stolen, n) = (
        load(&seen.own_senses),
        load(&seen.stolen_senses),
        load(&seen.forged_cmds),
    );
    println!(
        "host-b's credentials: {own} Senses of vehicle 4 read, {stolen} of vehicle 0, {n} forged commands on vehicle 0 (host-a's) refused"
    );
    assert!(n > 100, "the forger did not get to act: {n} commands");
    assert_eq!(stolen, 0, "host-b read host-a's vehicle 0's Senses");
    let dir = p.copy_run(tmp.path());
    assert_same_trajectory(&dir, 3000.0);
    assert_checked(&dir);
}
