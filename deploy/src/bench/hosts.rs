//! `scentswarm bench hosts`: the lockstep swarm spread over 1, 2 and 3 host
//! containers (deploy/compose.yaml: the world in its container, each host a
//! Zenoh router linked to the world's and the agents of its share) against
//! the same N under one `up`-shaped run on this machine (`bench
//! distributed`'s swarm), in one run. Each container's process is read from
//! this machine (`/proc`), so the figures give each router's CPU per tick.
//!
//! Needs Docker, docker-compose and the image of deploy/container/build.sh.

use crate::launch::procs;
use anyhow::{Context, bail};
use scentswarm_net::query::get_one;
use scentswarm_protocol::WorldState;
use scentswarm_protocol::keys::{self, RunName};
use scentswarm_records::rundir;
use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

/// The compose file, as the binary carries it (a user's checkout may be elsewhere).
const COMPOSE: &str = include_str!("../../compose.yaml");

/// One measured spread.
#[derive(Debug, Clone, Default)]
struct Spread {
    ticks_per_s: f64,
    /// CPU µs per tick: the world's process (with its router), then each host's (its router).
    world_us: f64,
    hosts_us: Vec<f64>,
}

fn output(cmd: &mut Command) -> anyhow::Result<String> {
    let out = cmd.output().with_context(|| {
        format!("cannot run {cmd:?} (are Docker and docker-compose installed?)")
    })?;
    if !out.status.success() {
        bail!(
            "{cmd:?} failed ({}): {}",
            out.status,
            String::from_utf8_lossy(&out.stderr).trim()
        );
    }
    Ok(String::from_utf8_lossy(&out.stdout).trim().to_string())
}

/// A Compose project of the bench, taken down with its volume when dropped.
struct Project {
    name: String,
    file: std::path::PathBuf,
    env: Vec<(String, String)>,
}

impl Project {
    fn cmd(&self, args: &[&str]) -> Command {
        let mut c = Command::new("docker-compose");
        c.args(["-p", &self.name, "-f"])
            .arg(&self.file)
            .args(args)
            .envs(self.env.iter().map(|(k, v)| (k.as_str(), v.as_str())));
        c
    }

    fn pid(&self, service: &str) -> anyhow::Result<u32> {
        let id = output(&mut self.cmd(&["ps", "-q", service]))?;
        output(Command::new("docker").args(["inspect", "-f", "{{.State.Pid}}", &id]))?
            .parse()
            .with_context(|| format!("no process of {service}"))
    }
}

impl Drop for Project {
    fn drop(&mut self) {
        let _ = self.cmd(&["down", "-v", "-t", "3"]).output();
    }
}

/// `n` ids over `hosts` hosts, as `--ids` ranges.
fn shares(n: u32, hosts: u32) -> Vec<String> {
    (0..hosts)
        .map(|h| {
            let (lo, hi) = (n * h / hosts, n * (h + 1) / hosts);
            format!("{lo}-{}", hi - 1)
        })
        .collect()
}

/// The CPU time of the world's and each host's process now, s.
fn cpu(pids: &[u32]) -> Vec<f64> {
    pids.iter()
        .map(|&p| procs::cpu_s(p).unwrap_or(f64::NAN))
        .collect()
}

/// One run of `n` agents over `hosts` host containers, `ticks` lockstep ticks.
fn spread(image: &str, dir: &Path, n: u32, hosts: u32, ticks: u32) -> anyhow::Result<Spread> {
    let file = dir.join("compose.yaml");
    std::fs::write(&file, COMPOSE).context("cannot write the compose file")?;
    let port = procs::free_port()?;
    let run = format!("benchhosts{}x{n}x{hosts}", std::process::id());
    let mut env: Vec<(String, String)> = vec![
        ("SCENTSWARM_IMAGE".into(), image.into()),
        ("SS_RUN".into(), run.clone()),
        ("SS_SCENARIO".into(), "random".into()),
        ("SS_AGENTS".into(), n.to_string()),
        ("SS_DURATION".into(), ticks.to_string()),
        ("SS_CLOCK".into(), "lockstep".into()),
        ("SS_ROUTER_PORT".into(), port.to_string()),
        ("SS_REST_PORT".into(), procs::free_port()?.to_string()),
        ("SS_VIEW_PORT".into(), procs::free_port()?.to_string()),
    ];
    let names = ["host-a", "host-b", "host-c"];
    for (i, ids) in shares(n, hosts).into_iter().enumerate() {
        env.push((format!("SS_IDS_{}", ["A", "B", "C"][i]), ids));
    }
    let p = Project {
        name: run.clone(),
        file,
        env,
    };
    let mut services = vec!["up", "-d", "--no-color", "world"];
    services.extend(&names[..hosts as usize]);
    output(&mut p.cmd(&services))?;
    let mut pids = vec![p.pid("world")?];
    for s in &names[..hosts as usize] {
        pids.push(p.pid(s)?);
    }
    let run_name: RunName = run.parse()?;
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(1)
        .enable_all()
        .build()?;
    // (tick, CPU) once the run is going, and at the latest look.
    let (first, last) = rt
        .block_on(async {
            let s = scentswarm_net::query::open_asking(
                &format!("tcp/127.0.0.1:{port}"),
                None,
                Duration::from_secs(60),
            )
            .await?;
            let (mut first, mut last) = (None, None);
            let until = Instant::now() + Duration::from_secs(600);
            while Instant::now() < until {
                match get_one::<WorldState>(
                    &s,
                    &keys::world_state(&run_name),
                    Duration::from_secs(1),
                )
                .await
                {
                    Ok(Some(w)) if w.tick >= 10 => {
                        let now = (w.tick, cpu(&pids));
                        if first.is_none() {
                            first = Some(now.clone());
                        }
                        last = Some(now);
                    }
                    Ok(Some(_)) => {}
                    _ if first.is_some() => break,
                    _ => {}
                }
                tokio::time::sleep(Duration::from_millis(200)).await;
            }
            let _ = s.close().await;
            anyhow::Ok((first, last))
        })
        .with_context(|| {
            let logs = p.cmd(&["logs", "--no-color", "--tail", "10"]).output();
            let logs = logs.map(|o| String::from_utf8_lossy(&o.stdout).into_owned());
            format!(
                "{n} agents over {hosts} hosts:\n{}",
                logs.unwrap_or_default()
            )
        })?;
    let world = output(&mut p.cmd(&["ps", "-q", "world"]))?;
    let code = output(Command::new("docker").args(["wait", &world]))?;
    anyhow::ensure!(
        code == "0",
        "the world of {n} agents over {hosts} hosts exited with {code}"
    );
    output(Command::new("docker").args([
        "cp",
        &format!("{world}:/runs/{run}/{}", rundir::TIMING),
        &dir.to_string_lossy(),
    ]))?;
    let timing: scentswarm_protocol::Timing = serde_json::from_str(
        &std::fs::read_to_string(dir.join(rundir::TIMING)).context(rundir::TIMING)?,
    )?;
    let (Some((t0, c0)), Some((t1, c1))) = (first, last) else {
        bail!("the world of {n} agents over {hosts} hosts was never seen running");
    };
    // Two looks at least a tick apart, or no figure.
    let per = |i: usize| {
        if t1 > t0 {
            (c1[i] - c0[i]) * 1e6 / (t1 - t0) as f64
        } else {
            f64::NAN
        }
    };
    Ok(Spread {
        ticks_per_s: timing.ticks_per_s,
        world_us: per(0),
        hosts_us: (1..pids.len()).map(per).collect(),
    })
}

/// Runs the bench: for each N, one `up`-shaped run and 1, 2, 3 hosts.
pub fn run(image: &str, sizes: &[u32], ticks: u32) -> anyhow::Result<()> {
    output(Command::new("docker").args(["image", "inspect", "-f", "{{.Id}}", image]))
        .with_context(|| {
            format!(
                "no image {image}: build it with deploy/container/build.sh (--image names another)"
            )
        })?;
    let dir = tempfile::tempdir()?;
    println!(
        "lockstep ticks/s of the `random` scenario, {ticks} ticks; CPU µs per tick of the world's process (with its router) and of each host's router"
    );
    println!(
        "{:>6}  {:<22} {:>9} {:>10}  hosts' routers",
        "agents", "where", "ticks/s", "world µs"
    );
    for &n in sizes {
        let one = crate::bench::distributed::protocol(n, ticks)?;
        println!(
            "{n:>6}  {:<22} {:>9.1} {:>10}  —",
            "one machine (up)", one.ticks_per_s, "—"
        );
        for hosts in 1..=3 {
            let sub = tempfile::tempdir_in(dir.path())?;
            let s = spread(image, sub.path(), n, hosts, ticks)?;
            let routers: Vec<String> = s.hosts_us.iter().map(|u| format!("{u:.0}")).collect();
            println!(
                "{n:>6}  {:<22} {:>9.1} {:>10.0}  {}",
                format!(
                    "{hosts} host container{}",
                    if hosts == 1 { "" } else { "s" }
                ),
                s.ticks_per_s,
                s.world_us,
                routers.join(", ")
            );
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    #[test]
    fn shares_cover_every_id_once() {
        assert_eq!(super::shares(150, 1), ["0-149"]);
        assert_eq!(super::shares(150, 2), ["0-74", "75-149"]);
        assert_eq!(super::shares(30, 3), ["0-9", "10-19", "20-29"]);
        assert_eq!(super::shares(10, 3), ["0-2", "3-5", "6-9"]);
    }
}
