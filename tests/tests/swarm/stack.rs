//! The swarm on Docker Swarm: `deploy/stack.yaml` deployed for real across
//! three Docker engines of its own on this machine (`deploy/swarm/engines.sh`:
//! each engine a dockerd in its own network namespace with its own data root,
//! joined as one swarm, a manager and two workers, the image loaded on each).
//! One host task per node (`SS_HOSTS_PER_NODE=1`), each taking its share of
//! the vehicles by its slot.
//!
//! 1. Lockstep: the host tasks on three different nodes, the world's
//!    `trajectory.csv` is `sim`'s byte for byte, every host task completes
//!    on the world's last word, `check` passes.
//! 2. Realtime: REST through the manager's address, `scentswarm status`
//!    from a container on a worker over the overlay network; a worker cut
//!    off, its vehicles stop within their command timeout and the others go
//!    on; linked again (its old task goes on, or Swarm has replaced it
//!    there: the same slot, the same share), its vehicles move again; scaled
//!    to four hosts, every vehicle moves; `check` passes.
//!
//! Everything the tests start (engines, namespaces, the swarm, its networks,
//! volumes and images) is removed at their end, pass or fail. Needs root,
//! iproute2, dockerd (Debian's docker.io) and the image of
//! `deploy/container/build.sh` named in `SCENTSWARM_IMAGE` (`.ci/run` makes
//! it; without it every test here fails and says so).

use crate::support::{
    Client, WorldState, assert_checked, assert_stopped_and_resumed, event_times, events, must,
    run_name, wait_for,
};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

fn repo(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(path)
}

/// Three engines in one swarm, removed on drop (even when the test fails).
struct Engines {
    state: tempfile::TempDir,
    prefix: String,
    net: u8,
}

impl Engines {
    /// `k` engines, their namespaces named `{tag}-...`, their addresses in
    /// 10.`net`.0.0/16 (each test its own: they run side by side).
    fn up(k: u32, tag: &str, net: u8) -> Engines {
        let image = std::env::var("SCENTSWARM_IMAGE").unwrap_or_else(|_| {
            panic!(
                "SCENTSWARM_IMAGE is not set: build the image with deploy/container/build.sh \
                 (on a machine that can pull nothing, its base with make-base.sh) and name it there"
            )
        });
        let e = Engines {
            state: tempfile::Builder::new()
                .prefix("ss-engines")
                .tempdir()
                .expect("tempdir"),
            prefix: format!("{tag}-"),
            net,
        };
        let started = Instant::now();
        e.script(&["up", &k.to_string(), &image]);
        eprintln!(
            "{k} engines up in one swarm in {:.1} s",
            started.elapsed().as_secs_f64()
        );
        e
    }

    fn command(&self, args: &[&str]) -> Command {
        let mut c = Command::new("bash");
        c.arg(repo("deploy/swarm/engines.sh"))
            .args(args)
            .env("SS_ENGINES_STATE", self.state.path().join("e"))
            .env("SS_ENGINES_PREFIX", &self.prefix)
            .env("SS_ENGINES_NET", self.net.to_string());
        c
    }

    fn script(&self, args: &[&str]) -> String {
        must(&mut self.command(args))
    }

    /// `docker` against engine `i`.
    fn docker(&self, i: u32, args: &[&str]) -> String {
        let mut all = vec!["docker".to_string(), i.to_string()];
        all.extend(args.iter().map(ToString::to_string));
        let all: Vec<&str> = all.iter().map(String::as_str).collect();
        self.script(&all)
    }

    fn addr(&self, i: u32) -> String {
        self.script(&["addr", &i.to_string()])
    }
}

impl Drop for Engines {
    fn drop(&mut self) {
        let out = self.command(&["down"]).output();
        if let Ok(o) = out
            && !o.status.success()
        {
            eprintln!("engines.sh down: {}", String::from_utf8_lossy(&o.stderr));
        }
    }
}

/// deploy/stack.yaml deployed on the engines' swarm as stack `name`.
struct Stack<'a> {
    engines: &'a Engines,
    name: String,
    run: String,
    env: Vec<(String, String)>,
    router_port: u16,
}

impl<'a> Stack<'a> {
    fn deploy(engines: &'a Engines, tag: &str, vars: &[(&str, &str)]) -> Stack<'a> {
        let run = run_name(tag);
        let image = std::env::var("SCENTSWARM_IMAGE").expect("SCENTSWARM_IMAGE");
        let mut env: Vec<(String, String)> = vec![
            ("SCENTSWARM_IMAGE".into(), image),
            ("SS_RUN".into(), run.clone()),
            // The ports are the namespaces' own: any is free.
            ("SS_ROUTER_PORT".into(), "7447".into()),
            ("SS_REST_PORT".into(), "8000".into()),
            ("SS_VIEW_PORT".into(), "8080".into()),
            ("SS_HOSTS_PER_NODE".into(), "1".into()),
        ];
        env.extend(vars.iter().map(|(k, v)| ((*k).into(), (*v).into())));
        let s = Stack {
            engines,
            name: format!("s{}", run.to_lowercase()),
            run,
            env,
            router_port: 7447,
        };
        let file = repo("deploy/stack.yaml");
        let mut c = engines.command(&["docker", "1", "stack", "deploy", "--resolve-image"]);
        c.args(["never", "-c"])
            .arg(file)
            .arg(&s.name)
            .envs(s.env.iter().map(|(k, v)| (k.as_str(), v.as_str())));
        must(&mut c);
        s
    }

    /// The tasks of a service: (slot, node, current state), every one ever.
    fn tasks(&self, service: &str) -> Vec<(String, String, String)> {
        let fmt = "{{.Name}}|{{.Node}}|{{.CurrentState}}|{{.DesiredState}}";
        let out = self.engines.docker(
            1,
            &[
                "service",
                "ps",
                "--no-trunc",
                "--format",
                fmt,
                &format!("{}_{service}", self.name),
            ],
        );
        out.lines()
            .filter_map(|l| {
                let f: Vec<&str> = l.split('|').collect();
                (f.len() == 4).then(|| {
                    let slot = f[0].rsplit('.').next().unwrap_or_default().to_string();
                    (slot, f[1].to_string(), format!("{} (wants {})", f[2], f[3]))
                })
            })
            .collect()
    }

    /// The tasks meant to be running now: (slot, node, state).
    fn running(&self, service: &str) -> Vec<(String, String, String)> {
        self.tasks(service)
            .into_iter()
            .filter(|t| t.2.contains("wants Running"))
            .collect()
    }

    fn logs(&self, service: &str) -> String {
        let out = self
            .engines
            .command(&[
                "docker",
                "1",
                "service",
                "logs",
                "--raw",
                "--tail",
                "40",
                &format!("{}_{service}", self.name),
            ])
            .output()
            .expect("docker service logs");
        format!(
            "{}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        )
    }

    fn all_logs(&self) -> String {
        ["world", "host", "view"]
            .iter()
            .map(|s| format!("--- {s}: {:?}\n{}", self.tasks(s), self.logs(s)))
            .collect()
    }

    /// A Zenoh client through engine `i`'s address (the routing mesh), once
    /// the world's task runs (its container made from the image first).
    fn client_via(&self, i: u32) -> Client {
        let until = Instant::now() + Duration::from_secs(240);
        while !self
            .running("world")
            .iter()
            .any(|t| t.2.starts_with("Running"))
        {
            assert!(
                Instant::now() < until,
                "the world's task did not start within 240 s\n{}",
                self.all_logs()
            );
            std::thread::sleep(Duration::from_secs(1));
        }
        let at = format!("tcp/{}:{}", self.engines.addr(i), self.router_port);
        Client::open_at(&at, None, Duration::from_secs(30))
            .unwrap_or_else(|e| panic!("no router at {at}: {e}\n{}", self.all_logs()))
    }

    /// Waits for the world's one task to complete (exit 0, not restarted).
    fn world_complete(&self, timeout: Duration) {
        let until = Instant::now() + timeout;
        loop {
            let t = self.tasks("world");
            if t.iter().any(|t| t.2.starts_with("Complete")) {
                return;
            }
            assert!(
                Instant::now() < until,
                "the world did not complete within {timeout:?}: {t:?}\n{}",
                self.all_logs()
            );
            std::thread::sleep(Duration::from_secs(1));
        }
    }

    /// The run directory, copied out of the world's (completed) container on
    /// the manager into `to`.
    fn copy_run(&self, to: &Path) -> PathBuf {
        let id = self.engines.docker(
            1,
            &[
                "ps",
                "-aq",
                "--filter",
                &format!("label=com.docker.swarm.service.name={}_world", self.name),
            ],
        );
        let id = id
            .lines()
            .next()
            .expect("the world's container")
            .to_string();
        let from = format!("{id}:/runs/{}", self.run);
        self.engines
            .docker(1, &["cp", &from, &to.to_string_lossy()]);
        to.join(&self.run)
    }

    /// The world's state once every vehicle is alive and moving.
    fn all_alive(&self, c: &Client, timeout: Duration) -> WorldState {
        let until = Instant::now() + timeout;
        loop {
            if let Some(w) = c.world_state(&self.run)
                && w.phase == crate::support::Phase::Running
                && w.vehicles.iter().all(|v| v.alive && !v.stale)
            {
                return w;
            }
            assert!(
                Instant::now() < until,
                "not every vehicle alive within {timeout:?}\n{}",
                self.all_logs()
            );
            std::thread::sleep(Duration::from_millis(500));
        }
    }
}

/// The node of each task meant to be running: (slot, node).
fn node_of_task(s: &Stack<'_>, service: &str) -> Vec<(String, String)> {
    s.running(service)
        .into_iter()
        .map(|(slot, node, _)| (slot, node))
        .collect()
}

fn ring_trajectory(duration_s: f64) -> Vec<u8> {
    let s = scentswarm_model::scenario::builtin::ring(12).expect("ring");
    crate::support::sim_trajectory(s, duration_s)
}

#[test]
#[ignore = "needs root, iproute2, dockerd and SCENTSWARM_IMAGE (run by .ci/run)"]
fn lockstep_on_three_engines_is_sim_byte_for_byte() {
    let engines = Engines::up(3, "ssl", 213);
    let s = Stack::deploy(
        &engines,
        "stls",
        &[("SS_CLOCK", "lockstep"), ("SS_DURATION", "300")],
    );
    s.world_complete(Duration::from_secs(300));
    // The world's last word ends every host task with success: one per
    // node, on three different nodes.
    let hosts = wait_for("three host tasks complete", Duration::from_secs(60), || {
        let done: Vec<(String, String, String)> = s
            .tasks("host")
            .into_iter()
            .filter(|t| t.2.starts_with("Complete"))
            .collect();
        (done.len() == 3).then_some(done)
    });
    let nodes: std::collections::BTreeSet<&String> = hosts.iter().map(|h| &h.1).collect();
    assert_eq!(
        (hosts.len(), nodes.len()),
        (3, 3),
        "host tasks on three nodes: {hosts:?}"
    );
    let tmp = tempfile::tempdir().expect("tempdir");
    let dir = s.copy_run(tmp.path());
    let got = std::fs::read(dir.join("trajectory.csv")).expect("trajectory.csv");
    assert!(
        got == ring_trajectory(300.0),
        "trajectory.csv on Docker Swarm differs from sim ({} bytes)",
        got.len()
    );
    assert_checked(&dir);
}

#[test]
#[ignore = "needs root, iproute2, dockerd and SCENTSWARM_IMAGE (run by .ci/run)"]
fn a_node_cut_off_stops_its_vehicles_only_and_its_task_comes_back() {
    let started = Instant::now();
    let said = |what: &str| eprintln!("[{:5.1} s] {what}", started.elapsed().as_secs_f64());
    let engines = Engines::up(3, "ssr", 214);
    let s = Stack::deploy(
        &engines,
        "strt",
        &[
            ("SS_CLOCK", "realtime"),
            ("SS_SPEED", "2"),
            ("SS_DURATION", "300"),
        ],
    );
    // From this machine through the manager's address (the world's
    // host-mode ports), and from a worker over the overlay network.
    let c = s.client_via(1);
    s.all_alive(&c, Duration::from_secs(120));
    said("deployed: every vehicle alive");
    let rest = format!(
        "http://{}:8000/swarm/{}/world/state",
        engines.addr(1),
        s.run
    );
    let body = must(Command::new("curl").args(["-sf", "--max-time", "10", &rest]));
    assert!(
        body.contains("\"vehicles\""),
        "REST through the manager: {body}"
    );
    let status = engines.docker(
        3,
        &[
            "run",
            "--rm",
            "--network",
            &format!("{}_swarm", s.name),
            &std::env::var("SCENTSWARM_IMAGE").expect("SCENTSWARM_IMAGE"),
            "scentswarm",
            "status",
            "--run",
            &s.run,
            "--connect",
            "tcp/world:7447",
        ],
    );
    for h in ["host-1", "host-2", "host-3"] {
        assert!(
            status.contains(h),
            "status from node 3 names {h}:\n{status}"
        );
    }
    // A worker's host task (the manager's link carries the world's): its
    // slot's share of the 12, every third vehicle.
    let hosts = node_of_task(&s, "host");
    let manager = format!("{}n1", engines.prefix);
    let (slot, node) = hosts
        .iter()
        .find(|h| h.1 != manager)
        .unwrap_or_else(|| panic!("no host task on a worker: {hosts:?}"));
    let engine: u32 = node
        .strip_prefix(&format!("{}n", engines.prefix))
        .and_then(|i| i.parse().ok())
        .unwrap_or_else(|| panic!("task {slot} on node {node}: {hosts:?}"));
    let slot: u32 = slot.parse().expect("slot");
    let (cut, others): (Vec<u32>, Vec<u32>) = (0..12).partition(|id| id % 3 == slot - 1);
    let t_cut = c.world_state(&s.run).expect("state").t;
    engines.script(&["cut", &engine.to_string()]);
    let t_gone = c.world_state(&s.run).expect("state").t;
    let w = wait_for(
        "the cut share's vehicles stale",
        Duration::from_secs(20),
        || {
            let w = c.world_state(&s.run)?;
            cut.iter()
                .all(|&id| w.vehicles.iter().any(|v| v.pose.id == id && v.stale))
                .then_some(w)
        },
    );
    assert!(
        w.vehicles
            .iter()
            .filter(|v| others.contains(&v.pose.id))
            .all(|v| !v.stale),
        "the other nodes' vehicles go on: {:?}",
        w.vehicles
    );
    said(&format!("node {engine} cut off: its vehicles stale"));
    std::thread::sleep(Duration::from_secs(10));
    let t_back = c.world_state(&s.run).expect("state").t;
    engines.script(&["heal", &engine.to_string()]);
    s.all_alive(&c, Duration::from_secs(120));
    said(&format!(
        "node {engine} linked again: every vehicle alive; task {slot}: {:?}",
        s.tasks("host")
            .iter()
            .filter(|t| t.0 == slot.to_string())
            .collect::<Vec<_>>()
    ));
    // Scaled to four host tasks, each with its share of four.
    engines.docker(
        1,
        &[
            "service",
            "update",
            "--detach",
            "--replicas",
            "4",
            "--env-add",
            "SCENTSWARM_HOST_SHARE={{.Task.Slot}}/4",
            "--replicas-max-per-node",
            "2",
            &format!("{}_host", s.name),
        ],
    );
    wait_for("four host tasks running", Duration::from_secs(120), || {
        let r = s.running("host");
        (r.len() == 4 && r.iter().all(|t| t.2.starts_with("Running"))).then_some(())
    });
    s.all_alive(&c, Duration::from_secs(120));
    said("scaled to four host tasks: every vehicle alive");
    drop(c);
    s.world_complete(Duration::from_secs(300));
    said("the run complete");
    let tmp = tempfile::tempdir().expect("tempdir");
    let dir = s.copy_run(tmp.path());
    assert_checked(&dir);
    let ev = events(&dir);
    assert_stopped_and_resumed(&ev, &cut, (t_cut, t_gone, t_back));
    for &id in &others {
        // Until the scaling moved vehicles between hosts (each restarted
        // with its new share), the other nodes' vehicles never stopped.
        let early: Vec<f64> = event_times(&ev, "stale_stop", id)
            .into_iter()
            .filter(|t| *t < t_back)
            .collect();
        assert!(
            early.is_empty(),
            "vehicle {id} (another node's) stopped at {early:?}"
        );
    }
}
