//! `scentswarm host`: one machine's share of a swarm that spans several. It
//! runs a Zenoh router for this machine, linked to the world's router (and to
//! any other host's: Zenoh routes between them), starts one agent process per
//! vehicle of `--ids` on that router, restarts an agent that dies as `up`
//! does, and claims its vehicles with liveliness tokens, so that two hosts
//! given the same vehicle find out. It ends on SIGINT, SIGTERM or SIGHUP
//! (exit code 130), or when the world says the run finished (0); its agents
//! end with it, even when it is killed (their lifeline). `up` is the one-machine case of the same
//! picture.

use crate::launch::children::Launch;
use crate::launch::joined::AliveCount;
use crate::launch::procs;
use crate::launch::share::{IdSet, Share, Vehicles, parse_ids, span};
use crate::launch::supervise::{RestartPolicy, Supervisor};
use crate::ui::say;
use anyhow::{Context, bail};
use clap::Args;
use scentswarm_agent::cli::{AgentArgs, BuiltInArgs};
use scentswarm_model::scenario::VehicleId;
use scentswarm_net::query::get_one;
use scentswarm_net::router;
use scentswarm_net::runtime::{self, LEAN_ZENOH_RUNTIME};
use scentswarm_net::session::{self, ClientOptions};
use scentswarm_net::shutdown::INTERRUPTED;
use scentswarm_protocol::keys::{self, RunName};
use scentswarm_protocol::{Phase, WorldState};
use scentswarm_records::RunDir;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};

/// `scentswarm host`.
#[derive(Debug, Clone, Args)]
#[command(group(clap::ArgGroup::new("vehicles").required(true).args(["ids", "share", "share_index"])))]
pub struct HostArgs {
    /// The vehicles whose agents run on this host: ids and ranges, e.g. 0-49
    /// or 0,3,8-11.
    #[arg(long, value_parser = parse_ids)]
    pub ids: Option<IdSet>,
    /// This host's share of the run's vehicles, SLOT of K (from 1, as Docker
    /// Swarm's {{.Task.Slot}}): every K-th vehicle in id order from the
    /// SLOT-th. K hosts given 1/K to K/K take every vehicle once.
    #[arg(long, env = "SCENTSWARM_HOST_SHARE", value_parser = Share::parse_slot)]
    pub share: Option<Share>,
    /// The same share counted from 0, INDEX of K (a Kubernetes StatefulSet's
    /// pod index).
    #[arg(long, value_parser = Share::parse_index)]
    pub share_index: Option<Share>,
    /// The run (the `{run}` of every key).
    #[arg(long, default_value = "demo")]
    pub run: RunName,
    /// The world's router, and other hosts' routers to link to (repeatable).
    #[arg(long, required = true)]
    pub connect: Vec<String>,
    /// Where this host's router listens: its agents connect here, and other
    /// hosts may link to it (repeatable).
    #[arg(long, default_value = "tcp/127.0.0.1:7448")]
    pub router_listen: Vec<String>,
    /// This host's name in `scentswarm status` and in its claims (default:
    /// the machine's host name).
    #[arg(long)]
    pub name: Option<RunName>,
    /// Directory of the agents' logs (DIR/logs/agent-ID.log; default
    /// host-NAME).
    #[arg(long)]
    pub dir: Option<PathBuf>,
    /// When to restart an agent that exits.
    #[arg(long, value_enum, default_value_t = RestartPolicy::OnFailure)]
    pub restart: RestartPolicy,
    /// How long to wait for the world to answer, s.
    #[arg(long, default_value_t = 60, value_parser = clap::value_parser!(u64).range(1..=86_400))]
    pub world_timeout_s: u64,
    /// A Zenoh JSON5 configuration for this host's router (in a secure run:
    /// `NAME.json5` of `scentswarm secure --host NAME=IDS`, its credentials
    /// on the world's router, whose access rules let it carry only its own
    /// vehicles' messages; keep --router-listen on loopback then).
    #[arg(long)]
    pub zenoh_config: Option<PathBuf>,
}

impl HostArgs {
    /// The vehicles this host is given (clap asks for exactly one of the three).
    fn vehicles(&self) -> Vehicles {
        match (&self.ids, self.share.or(self.share_index)) {
            (Some(ids), _) => Vehicles::Ids(ids.clone()),
            (None, Some(share)) => Vehicles::Share(share),
            (None, None) => Vehicles::Ids(IdSet::new()),
        }
    }
}

/// This host's name: `--name`, else the machine's host name made into a run
/// name's characters.
fn host_name(a: &HostArgs) -> anyhow::Result<RunName> {
    if let Some(n) = &a.name {
        return Ok(n.clone());
    }
    let h: String = scentswarm_net::host_name()
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '_' || c == '-' {
                c
            } else {
                '-'
            }
        })
        .take(64)
        .collect();
    h.parse()
        .map_err(|_| anyhow::anyhow!("this machine has no host name: give --name"))
}

/// Waits for the world's state through this host's router: the world must
/// answer within the timeout, or the host stops with one sentence.
async fn wait_world(
    s: &zenoh::Session,
    a: &HostArgs,
    stop: &mut std::pin::Pin<&mut impl Future<Output = ()>>,
) -> anyhow::Result<Option<WorldState>> {
    let until = Instant::now() + Duration::from_secs(a.world_timeout_s);
    let key = keys::world_state(&a.run);
    loop {
        let asked = get_one::<WorldState>(s, &key, Duration::from_secs(1));
        tokio::select! {
            r = asked => if let Some(w) = r? { return Ok(Some(w)) },
            () = stop.as_mut() => return Ok(None),
        }
        if Instant::now() >= until {
            bail!(
                "no world answers on {key} through {} within {} s: is the world of run '{}' up, and can this machine reach it?",
                a.connect.join(", "),
                a.world_timeout_s,
                a.run
            );
        }
        tokio::time::sleep(Duration::from_millis(250)).await;
    }
}

/// The ids this host runs: refused in one sentence if one is no vehicle of
/// the run, or if its share has none.
fn resolve_ids(a: &HostArgs, w: &WorldState) -> anyhow::Result<IdSet> {
    let run: IdSet = w.vehicles.iter().map(|v| v.pose.id).collect();
    a.vehicles()
        .resolve(a.run.as_str(), &run)
        .map_err(|e| anyhow::anyhow!(e))
}

/// The vehicles of ours that another host claims, and which host.
async fn claimed_elsewhere(
    s: &zenoh::Session,
    a: &HostArgs,
    ids: &IdSet,
    me: &RunName,
) -> anyhow::Result<Vec<(u32, String)>> {
    let key = keys::host_claim_all(&a.run);
    let replies = s
        .liveliness()
        .get(&key)
        .timeout(Duration::from_secs(2))
        .await
        .map_err(|e| anyhow::anyhow!("query {key}: {e}"))?;
    let mut clash = Vec::new();
    while let Ok(r) = replies.recv_async().await {
        if let Ok(sample) = r.result()
            && let Some((id, host)) = keys::host_claim_of(sample.key_expr().as_str(), &a.run)
            && host != me.as_str()
            && ids.contains(&id.0)
        {
            clash.push((id.0, host));
        }
    }
    clash.sort();
    Ok(clash)
}

/// Fails with one sentence if another host runs one of these vehicles.
async fn check_claims(
    s: &zenoh::Session,
    a: &HostArgs,
    ids: &IdSet,
    me: &RunName,
) -> anyhow::Result<()> {
    let clash = claimed_elsewhere(s, a, ids, me).await?;
    if let Some((id, host)) = clash.first() {
        bail!(
            "vehicle {id} is claimed by host '{host}' already ({} of this host's vehicles are); give each host its own vehicles (--ids), or each its own slot of the same count (--share)",
            clash.len()
        );
    }
    Ok(())
}

/// How to start (and restart) the agent of a vehicle, on this host's router.
fn agent_spawner(
    a: &HostArgs,
    endpoint: String,
    credentials: Option<PathBuf>,
    dir: &Path,
) -> anyhow::Result<crate::launch::supervise::Spawner> {
    let zr = std::env::var("ZENOH_RUNTIME").unwrap_or_else(|_| LEAN_ZENOH_RUNTIME.to_string());
    runtime::check_zenoh_runtime(&zr)?;
    let bin = procs::beside("agent")?;
    let (run, dir) = (a.run.clone(), RunDir::new(dir));
    Ok(Box::new(move |id: VehicleId| {
        let mut agent = AgentArgs::new(run.clone(), id.0, endpoint.clone());
        agent.zenoh_config.clone_from(&credentials);
        let args = BuiltInArgs::new(agent);
        procs::spawn(
            &bin,
            &args.to_args(),
            &[("ZENOH_RUNTIME", &zr)],
            Some(&dir.agent_log(id.0)),
        )
    }))
}

/// Where this host writes its local sessions' credentials (in `--dir`).
const LOCAL_CREDENTIALS: &str = "local-client.json5";

/// The client configuration of this host's own sessions (its agents' and its
/// own) on its router: none, unless the router's configuration has
/// credentials (a secure run), in which case they present the same ones,
/// written to `DIR/local-client.json5` (mode 0600).
fn local_credentials(a: &HostArgs, dir: &Path) -> anyhow::Result<Option<PathBuf>> {
    let Some(file) = &a.zenoh_config else {
        return Ok(None);
    };
    let config = session::load_config(file)?;
    let get = |key: &str| -> Option<String> {
        let v = config.get_json(key).ok()?;
        serde_json::from_str::<Option<String>>(&v).ok().flatten()
    };
    let (Some(user), Some(password)) = (
        get("transport/auth/usrpwd/user"),
        get("transport/auth/usrpwd/password"),
    ) else {
        return Ok(None);
    };
    // The endpoint is the agents' --connect (local_endpoint).
    let client = session::credentials_config(&user, &password, &[]);
    let path = dir.join(LOCAL_CREDENTIALS);
    session::write_private(&path, &serde_json::to_string_pretty(&client)?)?;
    Ok(Some(path))
}

/// The endpoint this host's agents connect to: the router's first, on
/// loopback when it listens on every address.
fn local_endpoint(a: &HostArgs) -> String {
    a.router_listen
        .first()
        .map_or(session::DEFAULT_ENDPOINT, String::as_str)
        .replace("0.0.0.0", "127.0.0.1")
        .replace("[::]", "[::1]")
}

/// Runs the agents until the run finishes or `stop` fires. The world's
/// last word (its final state, put once as it ends) says so; asking twice a
/// second covers a host that missed it while the world still answers.
async fn keep(
    a: &HostArgs,
    ids: &IdSet,
    s: &zenoh::Session,
    agents: &mut Supervisor,
    stop: &mut std::pin::Pin<&mut impl Future<Output = ()>>,
) -> anyhow::Result<ExitCode> {
    use std::sync::atomic::{AtomicBool, Ordering};
    let key = keys::world_state(&a.run);
    let said = std::sync::Arc::new(AtomicBool::new(false));
    let heard = std::sync::Arc::clone(&said);
    let _last_word = s
        .declare_subscriber(&key)
        .callback(move |sample| {
            // Anything else on the key (not a state, another phase) is ignored.
            if serde_json::from_slice::<WorldState>(&sample.payload().to_bytes())
                .is_ok_and(|w| w.phase == Phase::Finished)
            {
                heard.store(true, Ordering::Relaxed);
            }
        })
        .await
        .map_err(|e| anyhow::anyhow!("cannot subscribe to {key}: {e}"))?;
    let mut asked = Instant::now();
    // This host's agents alive, for the start-up waves.
    let alive = AliveCount::declare(s, &a.run, Some(ids.clone())).await?;
    loop {
        if agents.unstarted() > 0 {
            agents.start_more(alive.count())?;
        }
        for line in agents.poll() {
            say(&format!("host: {line}"));
        }
        let mut finished = said.load(Ordering::Relaxed);
        if !finished && asked.elapsed() >= Duration::from_millis(500) {
            asked = Instant::now();
            finished = get_one::<WorldState>(
                s,
                &keys::world_state_without_vehicles(&a.run),
                Duration::from_millis(400),
            )
            .await
            .is_ok_and(|w| w.is_some_and(|w| w.phase == Phase::Finished));
        }
        if finished {
            say(&format!(
                "host: run '{}' finished; stopping its agents",
                a.run
            ));
            return Ok(ExitCode::SUCCESS);
        }
        tokio::select! {
            () = stop.as_mut() => {
                say(&format!("host: stopping the agents of run '{}'", a.run));
                return Ok(ExitCode::from(INTERRUPTED));
            }
            () = tokio::time::sleep(Duration::from_millis(250)) => {}
        }
    }
}

/// Runs `host` until the run finishes or `shutdown` resolves (the binary
/// passes [`scentswarm_net::shutdown_signal`]: Ctrl-C, SIGTERM, SIGHUP);
/// then its agents are stopped, and the exit code is 0 for a finished run,
/// 130 for a host stopped early.
pub fn run(a: &HostArgs, shutdown: impl Future<Output = ()>) -> anyhow::Result<ExitCode> {
    anyhow::ensure!(
        !a.ids.as_ref().is_some_and(IdSet::is_empty),
        "--ids: no vehicles given"
    );
    let me = host_name(a)?;
    let dir = a
        .dir
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("host-{me}")));
    std::fs::create_dir_all(RunDir::new(&dir).logs())
        .with_context(|| format!("cannot create {}", dir.display()))?;
    runtime::raise_open_file_limit();
    scentswarm_net::runtime::check_zenoh_runtime_env()?;
    let credentials = local_credentials(a, &dir)?;
    let spawn = agent_spawner(a, local_endpoint(a), credentials.clone(), &dir)?;
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()?;
    rt.block_on(async {
        let r = router::start_router(&a.router_listen, &a.connect, None, a.zenoh_config.as_ref())
            .await?;
        let session = session::open_client(&ClientOptions {
            connect: vec![local_endpoint(a)],
            config_file: credentials,
            open_timeout: Some(Duration::from_secs(5)),
        })
        .await;
        let out = match session {
            Ok(s) => {
                let out = serve(a, &me, &s, spawn, &dir, shutdown).await;
                let _ = s.close().await;
                out
            }
            Err(e) => Err(e),
        };
        r.close().await;
        out
    })
}

/// The host's life once its router runs: the world found, the ids checked and
/// claimed, the agents started and kept.
async fn serve(
    a: &HostArgs,
    me: &RunName,
    s: &zenoh::Session,
    spawn: crate::launch::supervise::Spawner,
    dir: &Path,
    stop: impl Future<Output = ()>,
) -> anyhow::Result<ExitCode> {
    tokio::pin!(stop);
    let Some(world) = wait_world(s, a, &mut stop).await? else {
        return Ok(ExitCode::from(INTERRUPTED));
    };
    let mine = resolve_ids(a, &world)?;
    check_claims(s, a, &mine, me).await?;
    let mut tokens = Vec::with_capacity(mine.len());
    for &id in &mine {
        let key = keys::host_claim(&a.run, VehicleId(id), me);
        tokens.push(
            s.liveliness()
                .declare_token(&key)
                .await
                .map_err(|e| anyhow::anyhow!("cannot declare {key}: {e}"))?,
        );
    }
    // Two hosts that started together each saw no claim: look again.
    tokio::time::sleep(Duration::from_millis(500)).await;
    check_claims(s, a, &mine, me).await?;
    let ids: Vec<VehicleId> = mine.iter().map(|&i| VehicleId(i)).collect();
    // Owns the agents from here on: any return below stops them.
    let mut launch = Launch::default();
    let agents = launch
        .agents
        .insert(Supervisor::start(a.restart, &ids, spawn)?);
    eprintln!(
        "host '{me}': agents of vehicles {} of run '{}' on the router at {} (linked to {}); logs in {}",
        span(&mine),
        a.run,
        a.router_listen.join(", "),
        a.connect.join(", "),
        RunDir::new(dir).logs().display()
    );
    let code = keep(a, &mine, s, agents, &mut stop).await;
    launch.stop_agents(Duration::from_secs(5));
    for t in tokens {
        let _ = t.undeclare().await;
    }
    code
}
