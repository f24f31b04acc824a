//! `scentswarm up`: a whole distributed run on this machine. Starts the `world`
//! (which is also the Zenoh router, with the REST plugin) and one `agent` process
//! per vehicle, shows live progress read from `world/state`, stops everything
//! cleanly on Ctrl-C (SIGINT, SIGTERM or SIGHUP: exit code 130) or at the
//! scenario's end, and prints the summary. Every process it starts is owned by
//! one [`Launch`] and holds its lifeline, so none outlives it, however it
//! ends. Logs go to `DIR/logs/`.

use crate::launch::children::{Launch, ViewTask, WORLD_GRACE};
use crate::launch::joined::Joining;
use crate::launch::nemesis::{ChaosArg, Nemesis};
use crate::launch::procs;
use crate::launch::secure::{self, SecureFiles};
use crate::launch::supervise::{self, RestartPolicy, Supervisor};
use crate::launch::world_proc::{SupervisedWorld, WorldPoll, WorldSpawner};
use crate::live::view::Page;
use crate::ui::{progress_bar, say, summary_text};
use anyhow::{Context, bail};
use clap::Args;
use scentswarm_agent::cli::{AgentArgs, BuiltInArgs};
use scentswarm_model::controller::ControllerKind;
use scentswarm_model::scenario::file::to_toml;
use scentswarm_model::scenario::{Scenario, VehicleId};
use scentswarm_net::query::get_one;
use scentswarm_net::runtime::{self, LEAN_ZENOH_RUNTIME};
use scentswarm_net::session::{self, ClientOptions};
use scentswarm_net::shutdown::INTERRUPTED;
use scentswarm_protocol::access::Identity;
use scentswarm_protocol::keys::{self, RunName};
use scentswarm_protocol::ros2::Ros2Args;
use scentswarm_protocol::{ClockKind, Timing, WorldState};
use scentswarm_records::RunDir;
use scentswarm_world::cli::WorldArgs;
use scentswarm_world::scenario_args::{self, ScenarioArgs};
use std::path::{Path, PathBuf};
use std::process::{ExitCode, ExitStatus};
use std::time::{Duration, Instant};

/// `scentswarm up`.
#[derive(Debug, Args)]
pub struct UpArgs {
    /// The scenario (default: multi, fuzzy controller).
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Clock.
    #[arg(long, value_enum, default_value_t = ClockKind::Realtime)]
    pub clock: ClockKind,
    /// Speed factor of the realtime clock.
    #[arg(long, default_value_t = 10.0, allow_negative_numbers = true)]
    pub speed: f64,
    /// Run name: the `{run}` of every key.
    #[arg(long, default_value = "demo")]
    pub run: RunName,
    /// Run directory (default: runs/RUN-UNIXTIME).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Loopback port of the world's Zenoh router.
    #[arg(long, default_value_t = 7447)]
    pub port: u16,
    /// Address of Zenoh's REST API, or `none`.
    #[arg(long, default_value = "127.0.0.1:8000")]
    pub rest: String,
    /// Where to serve the live view in the browser, HOST:PORT (port 0: any free
    /// port), or `none`.
    #[arg(long, default_value = "127.0.0.1:8080")]
    pub view: String,
    /// The view's token, or `none` (loopback only): random by default, printed
    /// in its address; a look-only token is printed beside it.
    #[arg(long, value_name = "TOKEN|none")]
    pub view_token: Option<String>,
    /// A name the view answers to besides IP addresses and localhost (its
    /// Host header); repeatable.
    #[arg(long, value_name = "NAME")]
    pub view_host: Vec<String>,
    /// Also serve the live run to Foxglove or Lichtblick over the Foxglove
    /// WebSocket protocol, HOST:PORT (off by default).
    #[arg(long)]
    pub foxglove: Option<String>,
    /// Vehicles whose agents you start yourself (comma-separated ids; vehicles
    /// whose controller is `external` in the scenario are too): `up` starts
    /// the others, prints how to start these, and the world waits for them.
    #[arg(long, value_delimiter = ',')]
    pub external: Vec<u32>,
    /// Vehicles whose controller runs on a simulated ATmega328P (comma-separated
    /// ids, or `all`): their controller becomes fuzzy-fixed, `up` builds the
    /// firmware and its simulator into DIR/avr/ (needs gcc-avr, avr-libc,
    /// libsimavr-dev) and starts their agents with `--avr`.
    #[arg(long, value_delimiter = ',', value_name = "IDS|all")]
    pub avr: Vec<String>,
    /// Vehicles left to whatever ROS 2 node publishes /vehicle_{id}/cmd_vel
    /// (comma-separated ids): `up` starts their agents with --ros2-drive.
    #[arg(long, value_delimiter = ',', value_name = "IDS")]
    pub ros2_drive: Vec<u32>,
    /// With --ros2-drive: how long each driven agent waits for a Twist, ms
    /// (the agent's --ros2-wait-ms).
    #[arg(long, default_value_t = scentswarm_agent::cli::DEFAULT_ROS2_WAIT_MS,
          value_parser = clap::value_parser!(u64).range(1..=60_000))]
    pub ros2_wait_ms: u64,
    /// ROS 2 over rmw_zenoh: the world and the agents are ROS 2 nodes.
    #[command(flatten)]
    pub ros2: Ros2Args,
    /// Longest wait for one lockstep tick's answers, ms.
    #[arg(long, default_value_t = 2000)]
    pub deadline_ms: u64,
    /// Authenticate every process (user and password per identity, generated into
    /// DIR/secure/) and confine each to its own keys with Zenoh's access control.
    /// REST is off: it has no authentication.
    #[arg(long)]
    pub secure: bool,
    /// When to restart an agent that exits.
    #[arg(long, value_enum, default_value_t = RestartPolicy::OnFailure)]
    pub restart: RestartPolicy,
    /// Nemeses, comma-separated, each KIND or KIND=PERIOD (default period
    /// --every): `kill-agents` (--count random agents, SIGKILL), `kill-world`
    /// (SIGKILL; resumed from its checkpoint), `partition` (a random third or
    /// less of the vehicles cut off), `loss` (50–95% loss on such a subset),
    /// `delay` (1–3 samples); network faults last 5–30 simulated seconds.
    /// Nothing strikes in the run's last simulated minute.
    #[arg(long, value_delimiter = ',', value_parser = crate::launch::nemesis::parse_chaos)]
    pub chaos: Vec<ChaosArg>,
    /// A nemesis schedule written by hand: TOML `[[step]]`s with `at_s`
    /// (simulated), `kind`, and `ids`, `count`, `duration_s`, `probability`,
    /// `samples` as the kind needs.
    #[arg(long, value_name = "FILE")]
    pub chaos_plan: Option<PathBuf>,
    /// Period of the nemesis (wall time), e.g. 30s.
    #[arg(long, default_value = "30s", value_parser = supervise::parse_duration)]
    pub every: Duration,
    /// Agents the nemesis kills each time.
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u32).range(1..=100_000))]
    pub count: u32,
    /// Seed of the nemesis's choices.
    #[arg(long, default_value_t = 1)]
    pub chaos_seed: u64,
    /// Start the agents even if this machine looks too small for them.
    #[arg(long)]
    pub force: bool,
}

/// The world's flags: a fresh run, or (`resume`) the same run going on from
/// its checkpoint in the run directory.
fn world_args(a: &UpArgs, plan: &Plan, resume: bool) -> anyhow::Result<Vec<String>> {
    let scenario = ScenarioArgs::named(plan.scenario_file.to_string_lossy());
    let mut w = WorldArgs::fresh(scenario, a.run.clone(), plan.out.clone());
    w.listen = vec![format!("tcp/127.0.0.1:{}", a.port)];
    w.deadline_ms = a.deadline_ms;
    if !plan.external.is_empty() {
        // Agents started by hand may take a while: the world waits up to a day.
        w.join_timeout_s = 86_400;
    } else {
        // Thousands of agents start in waves ([`Supervisor::start`]): a
        // minute, and a second more for every 25 of them.
        w.join_timeout_s = w
            .join_timeout_s
            .max(60 + plan.scenario.vehicles.len() as u64 / 25);
    }
    w.clock = a.clock;
    w.speed = a.speed;
    w.ros2 = a.ros2;
    if let Some(f) = &plan.secure {
        w.zenoh_config = Some(f.router_config());
        w.session_config = Some(f.client_config(Identity::World));
    } else if !a.rest.eq_ignore_ascii_case("none") {
        w.rest = Some(
            a.rest
                .parse()
                .map_err(|_| anyhow::anyhow!("--rest '{}': expected HOST:PORT or none", a.rest))?,
        );
    }
    Ok(if resume { w.resumed() } else { w }.to_args())
}

/// The last lines of a log, for error messages.
fn tail(path: &Path, lines: usize) -> String {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    let v: Vec<&str> = text.lines().collect();
    v[v.len().saturating_sub(lines)..].join("\n")
}

/// Progress read from the world's state.
fn progress_line(state: &WorldState, total: usize) -> String {
    let m = &state.metrics;
    format!(
        "t {:>6.0} s | mean distance {:.2} m | min separation {} m | agents alive {} of {}",
        state.t,
        m.mean_final_distance_m,
        m.min_separation_m
            .map_or("—".to_string(), |x| format!("{x:.2}")),
        state.agents_alive,
        total
    )
}

async fn wait_port(port: u16, world: &mut std::process::Child, log: &Path) -> anyhow::Result<()> {
    let until = Instant::now() + Duration::from_secs(20);
    loop {
        if tokio::net::TcpStream::connect(("127.0.0.1", port))
            .await
            .is_ok()
        {
            return Ok(());
        }
        if let Some(st) = world.try_wait()? {
            bail!(
                "the world exited ({st}) before it was ready:\n{}",
                tail(log, 8)
            );
        }
        if Instant::now() > until {
            bail!(
                "the world's router did not start listening on 127.0.0.1:{port} within 20 s:\n{}",
                tail(log, 8)
            );
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}

/// What `up` settles before anything starts.
struct Plan {
    scenario: Scenario,
    /// The vehicles driven by a ROS 2 node.
    ros2_drive: Vec<VehicleId>,
    /// The vehicles whose agents `up` does not start.
    external: Vec<VehicleId>,
    out: PathBuf,
    logs: PathBuf,
    scenario_file: PathBuf,
    endpoint: String,
    secure: Option<SecureFiles>,
    rest_on: bool,
    world_bin: PathBuf,
    agent_bin: PathBuf,
    /// The vehicles on chips, and the firmware they run.
    avr: Option<(Vec<VehicleId>, crate::avr::Firmware)>,
}

/// A client of the run's router, with `who`'s credentials in a secure run.
fn client_of(plan: &Plan, who: Identity) -> ClientOptions {
    ClientOptions {
        connect: vec![plan.endpoint.clone()],
        config_file: plan.secure.as_ref().map(|f| f.client_config(who)),
        open_timeout: Some(Duration::from_secs(5)),
    }
}

/// The live view's listener and its guard (none with `--view none`), bound
/// before anything starts so that an address in use is one clear sentence.
fn bind_view(a: &UpArgs) -> anyhow::Result<Option<Page>> {
    if a.view.eq_ignore_ascii_case("none") {
        return Ok(None);
    }
    let l = crate::live::view::bind(&a.view, "--view")
        .map_err(|e| anyhow::anyhow!("{e:#} (or --view none)"))?;
    let guard = crate::live::view::guard_for(
        &l,
        "--view-token",
        a.view_token.as_deref(),
        &a.view_host,
        true,
    )?;
    Ok(Some(Page { listener: l, guard }))
}

/// Serves the live view on its outlets (as the operator in a secure run) until
/// `stop` fires; a view that cannot start is said and the run goes on.
fn start_view(
    a: &UpArgs,
    plan: &Plan,
    outlets: crate::live::view::Outlets,
    stop: tokio::sync::oneshot::Receiver<()>,
) -> tokio::task::JoinHandle<()> {
    let options = client_of(plan, Identity::Operator);
    let run = a.run.clone();
    tokio::spawn(async move {
        let served = match session::open_client(&options).await {
            Ok(s) => {
                let stopped = async {
                    let _ = stop.await;
                };
                let r = crate::live::view::serve_live(outlets, s.clone(), run, true, stopped).await;
                let _ = s.close().await;
                r
            }
            Err(e) => Err(e),
        };
        if let Err(e) = served {
            eprintln!("view: {e:#}; the run goes on without it");
        }
    })
}

/// The vehicles `up` leaves to agents started by hand: `--external` and the
/// scenario's `external` controllers; an id of no vehicle is an error.
fn external_ids(a: &UpArgs, s: &Scenario) -> anyhow::Result<Vec<VehicleId>> {
    for &id in &a.external {
        if !s.vehicles.iter().any(|v| v.id.0 == id) {
            bail!(
                "--external {id}: the scenario has no vehicle {id} (its ids: {})",
                s.vehicles
                    .iter()
                    .map(|v| v.id.to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            );
        }
    }
    Ok(s.vehicles
        .iter()
        .filter(|v| a.external.contains(&v.id.0) || !v.controller.is_built_in())
        .map(|v| v.id)
        .collect())
}

/// The vehicles `--avr` names (`all`: every vehicle); an id of no vehicle,
/// or one also `--external`, is an error.
fn avr_ids(a: &UpArgs, s: &Scenario) -> anyhow::Result<Vec<VehicleId>> {
    if a.avr.iter().any(|x| x.eq_ignore_ascii_case("all")) {
        if a.avr.len() > 1 {
            bail!("--avr: give `all` or ids, not both");
        }
        return Ok(s.vehicles.iter().map(|v| v.id).collect());
    }
    let mut ids = Vec::new();
    for x in &a.avr {
        let id: u32 = x
            .trim()
            .parse()
            .map_err(|_| anyhow::anyhow!("--avr '{x}': expected vehicle ids (0,3,7) or all"))?;
        if !s.vehicles.iter().any(|v| v.id.0 == id) {
            bail!("--avr {id}: the scenario has no vehicle {id}");
        }
        if a.external.contains(&id) {
            bail!("--avr {id}: vehicle {id} is also --external; a chip's agent is started by up");
        }
        ids.push(VehicleId(id));
    }
    Ok(ids)
}

/// The vehicles `--ros2-drive` names; an id of no vehicle, one also
/// `--external` or `--avr`, or ROS 2 turned off is an error.
fn ros2_drive_ids(a: &UpArgs, s: &Scenario, chips: &[VehicleId]) -> anyhow::Result<Vec<VehicleId>> {
    if !a.ros2_drive.is_empty() && !a.ros2.ros2 {
        bail!("--ros2-drive needs the swarm to be a ROS 2 graph: drop --ros2 off");
    }
    let mut ids = Vec::new();
    for &id in &a.ros2_drive {
        if !s.vehicles.iter().any(|v| v.id.0 == id) {
            bail!("--ros2-drive {id}: the scenario has no vehicle {id}");
        }
        if a.external.contains(&id) {
            bail!("--ros2-drive {id}: vehicle {id} is also --external; its agent is started by up");
        }
        if chips.contains(&VehicleId(id)) {
            bail!("--ros2-drive {id}: vehicle {id} is also --avr; a vehicle has one driver");
        }
        ids.push(VehicleId(id));
    }
    Ok(ids)
}

/// How to start the agent of external vehicle `id` by hand, in Python and in Rust.
fn external_commands(a: &UpArgs, plan: &Plan, id: VehicleId) -> [String; 2] {
    let controller = plan.scenario.vehicles.iter().find(|v| v.id == id).map_or(
        ControllerKind::Exact,
        |v| match v.controller {
            ControllerKind::Fuzzy => ControllerKind::Fuzzy,
            _ => ControllerKind::Exact,
        },
    );
    let mut agent = AgentArgs::new(a.run.clone(), id.0, plan.endpoint.clone());
    agent.ros2 = a.ros2;
    agent.zenoh_config = plan
        .secure
        .as_ref()
        .map(|f| f.client_config(Identity::Agent(id)));
    let line = |program: &[&str], args: &[String]| {
        let words = program
            .iter()
            .copied()
            .chain(args.iter().map(String::as_str));
        shlex::try_join(words).unwrap_or_else(|_| args.join(" "))
    };
    [
        line(&["python"], &agent.python_args(controller)),
        line(&[&plan.agent_bin.to_string_lossy()], &agent.to_args()),
    ]
}

/// The command line of an `up` run of `scenario` at realtime ×`speed` with
/// its router on `port`, no REST and no view, recorded in `out`: how
/// `bench scale` starts one (the one place besides the flags above that
/// spells them).
pub fn headless_realtime_args(
    scenario: &ScenarioArgs,
    speed: f64,
    port: u16,
    run: &RunName,
    out: &Path,
) -> Vec<String> {
    let mut v = vec!["up".to_string()];
    v.extend(scenario.to_args());
    v.extend(
        [
            "--clock",
            "realtime",
            "--speed",
            &speed.to_string(),
            "--rest",
            "none",
            "--view",
            "none",
            "--port",
            &port.to_string(),
            "--run",
            run.as_str(),
            "--out",
            &out.to_string_lossy(),
        ]
        .map(String::from),
    );
    v
}

/// Checks the flags, writes the run directory's scenario (and credentials),
/// and refuses a port in use, all before any process starts.
fn prepare(a: &UpArgs) -> anyhow::Result<Plan> {
    let mut scenario = scenario_args::resolve(&a.scenario)?;
    let external = external_ids(a, &scenario)?;
    // Before anything is written or started: does the swarm fit?
    let agents = scenario.vehicles.len() - external.len();
    crate::launch::capacity::Capacity::of_this_machine()
        .check(agents, a.force)
        .map_err(|e| anyhow::anyhow!("{}: {e}", a.scenario.vehicles_source()))?;
    if a.clock == ClockKind::Realtime {
        let cores = std::thread::available_parallelism().map_or(1, std::num::NonZero::get);
        let per_s = a.speed / scenario.sample_period_s;
        if let Some(w) = crate::launch::capacity::cpu_warning(agents, per_s, cores) {
            say(&w);
        }
    }
    let chips = avr_ids(a, &scenario)?;
    let ros2_drive = ros2_drive_ids(a, &scenario, &chips)?;
    for v in &mut scenario.vehicles {
        if chips.contains(&v.id) {
            v.controller = ControllerKind::FuzzyFixed;
        }
    }
    scenario
        .check_fuzzy_fixed()
        .map_err(|e| anyhow::anyhow!("--avr: {e}"))?;
    anyhow::ensure!(
        a.speed.is_finite() && a.speed > 0.0,
        "--speed must be greater than 0, got {}",
        a.speed
    );
    let out = match &a.out {
        Some(o) => o.clone(),
        None => {
            let secs = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.as_secs());
            PathBuf::from("runs").join(format!("{}-{secs}", a.run))
        }
    };
    let run_dir = RunDir::new(&out);
    anyhow::ensure!(
        out.to_str().is_some(),
        "the run directory's path {} is not UTF-8",
        out.display()
    );
    let logs = run_dir.logs();
    std::fs::create_dir_all(&logs)
        .with_context(|| format!("cannot create the run directory {}", out.display()))?;
    let scenario_file = run_dir.scenario();
    std::fs::write(&scenario_file, to_toml(&scenario))
        .with_context(|| format!("cannot write {}", scenario_file.display()))?;
    let endpoint = format!("tcp/127.0.0.1:{}", a.port);
    let secure = if a.secure {
        let ids: Vec<_> = scenario.vehicles.iter().map(|v| v.id).collect();
        Some(secure::write(
            &run_dir.secure(),
            &a.run,
            &ids,
            &[],
            std::slice::from_ref(&endpoint),
            std::slice::from_ref(&endpoint),
            a.ros2.domain(),
        )?)
    } else {
        None
    };
    // A port in use is one clear sentence, before anything starts.
    if std::net::TcpListener::bind(("127.0.0.1", a.port)).is_err() {
        bail!(
            "port {} on 127.0.0.1 is already in use (another run up?); choose another with --port",
            a.port
        );
    }
    let avr = if chips.is_empty() {
        None
    } else {
        let dir = run_dir.avr();
        eprintln!(
            "building the ATmega328P firmware and its simulator into {} ...",
            dir.display()
        );
        let fw = crate::avr::build_firmware(&dir)
            .context("--avr: cannot build the firmware and its simulator")?;
        Some((chips, fw))
    };
    Ok(Plan {
        avr,
        ros2_drive,
        external,
        rest_on: secure.is_none() && !a.rest.eq_ignore_ascii_case("none"),
        world_bin: procs::beside("world")?,
        agent_bin: procs::beside("agent")?,
        scenario,
        out,
        logs,
        scenario_file,
        endpoint,
        secure,
    })
}

/// How to start the world again from its checkpoint (its log goes on in world.log).
fn world_spawner(a: &UpArgs, plan: &Plan) -> anyhow::Result<WorldSpawner> {
    let (fresh, resumed) = (world_args(a, plan, false)?, world_args(a, plan, true)?);
    let (bin, log) = (plan.world_bin.clone(), RunDir::new(&plan.out).world_log());
    Ok(Box::new(move |resume| {
        let args = if resume { &resumed } else { &fresh };
        procs::spawn(&bin, args, &[], Some(&log))
    }))
}

/// How to start (and restart) the agent of a vehicle.
fn agent_spawner(a: &UpArgs, plan: &Plan) -> anyhow::Result<supervise::Spawner> {
    let zr = std::env::var("ZENOH_RUNTIME").unwrap_or_else(|_| LEAN_ZENOH_RUNTIME.to_string());
    runtime::check_zenoh_runtime(&zr)?;
    let agent_files: Vec<(VehicleId, Option<PathBuf>)> = plan
        .scenario
        .vehicles
        .iter()
        .map(|v| {
            let f = plan.secure.as_ref();
            (v.id, f.map(|f| f.client_config(Identity::Agent(v.id))))
        })
        .collect();
    let (run_name, run_dir, endpoint) =
        (a.run.clone(), RunDir::new(&plan.out), plan.endpoint.clone());
    let agent_bin = plan.agent_bin.clone();
    let chips = plan.avr.clone();
    let (ros2, driven, wait) = (a.ros2, plan.ros2_drive.clone(), a.ros2_wait_ms);
    Ok(Box::new(move |id| {
        let mut agent = AgentArgs::new(run_name.clone(), id.0, endpoint.clone());
        agent.ros2 = ros2;
        agent.zenoh_config = agent_files
            .iter()
            .find(|(v, _)| *v == id)
            .and_then(|(_, f)| f.clone());
        let avr = chips
            .as_ref()
            .filter(|(ids, _)| ids.contains(&id))
            .map(|(_, fw)| fw.elf.clone());
        let args = BuiltInArgs {
            avr,
            ros2_drive: driven.contains(&id),
            ros2_wait_ms: wait,
            ..BuiltInArgs::new(agent)
        };
        let log = run_dir.agent_log(id.0);
        procs::spawn(
            &agent_bin,
            &args.to_args(),
            &[("ZENOH_RUNTIME", &zr)],
            Some(&log),
        )
    }))
}

/// The lines `up` prints before the progress bar.
fn header(a: &UpArgs, plan: &Plan, agents: usize) {
    eprintln!(
        "run '{}': {agents} agents, {} clock; live state: swarm/{}/**{}",
        a.run,
        match a.clock {
            ClockKind::Lockstep => "lockstep".to_string(),
            ClockKind::Realtime => format!("realtime ×{}", a.speed),
        },
        a.run,
        if plan.rest_on {
            format!(", REST on http://{}", a.rest)
        } else {
            String::new()
        }
    );
    if let Some(f) = &plan.secure {
        eprintln!(
            "secure: users and access rules in {} (mode 0600); look with --zenoh-config {}, change faults with --zenoh-config {}",
            f.dir.display(),
            f.client_config(Identity::Observer).display(),
            f.client_config(Identity::Operator).display()
        );
    }
    if let Some(domain) = a.ros2.domain() {
        let driven: Vec<String> = plan
            .ros2_drive
            .iter()
            .map(|id| format!("/vehicle_{id}/cmd_vel"))
            .collect();
        eprintln!(
            "ROS 2 (rmw_zenoh, domain {domain}, on the same router): nodes scentswarm_world and vehicle_{{id}}; \
             RMW_IMPLEMENTATION=rmw_zenoh_cpp ros2 topic list{}",
            if driven.is_empty() {
                String::new()
            } else {
                format!("; waiting for ROS 2 nodes to publish {}", driven.join(", "))
            }
        );
    }
    if let Some((ids, fw)) = &plan.avr {
        let ids: Vec<String> = ids.iter().map(ToString::to_string).collect();
        eprintln!(
            "on simulated ATmega328P chips (fuzzy-fixed, serial link at {} baud): vehicles {}; firmware {} \
             ({} B of flash, {} B of RAM)",
            scentswarm_model::serial::BAUD,
            ids.join(", "),
            fw.elf.display(),
            fw.flash_bytes(),
            fw.ram_bytes()
        );
    }
}

/// Appends `line` to logs/supervisor.log.
fn log_line(path: &Path, line: &str) {
    let _ = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(path)
        .and_then(|mut f| std::io::Write::write_all(&mut f, format!("{line}\n").as_bytes()));
}

/// How a watched run ended.
struct Ended {
    status: ExitStatus,
    interrupted: bool,
    /// Why the supervisor gave up on the world, if it did.
    gave_up: Option<String>,
    /// The run's memory, read every two seconds.
    memory: procs::Memory,
    /// The world's pace at the latest look: samples taken per second of wall
    /// time since it (last) started, and its tick's p50 and p99.
    pace: Option<Timing>,
}

/// Watches the run until the world ends or the shutdown signal comes: resumes
/// a world that died, restarts agents, runs the nemesis, logs what the
/// supervisor did, shows progress.
async fn watch(
    a: &UpArgs,
    plan: &Plan,
    launch: &mut Launch,
    mut stopped: tokio::sync::watch::Receiver<bool>,
) -> anyhow::Result<Ended> {
    let (Some(world), Some(agents)) = (launch.world.as_mut(), launch.agents.as_mut()) else {
        bail!("up watches a run only once its world and agents are started");
    };
    let steps = match &a.chaos_plan {
        Some(f) => crate::launch::nemesis::read_plan(f)?,
        None => Vec::new(),
    };
    let mut nemesis = Nemesis::new(
        &a.chaos,
        a.every,
        a.count as usize,
        a.chaos_seed,
        steps,
        &plan.scenario,
    );
    let supervisor_log = RunDir::new(&plan.out).supervisor_log();
    let observer = session::open_client(&client_of(plan, Identity::Observer)).await;
    let total = plan.scenario.vehicles.len();
    let mut joining = Joining::new(observer.as_ref().ok(), &a.run, total).await?;
    // The nemesis changes faults as the operator does.
    let operator = if nemesis.needs_faults() {
        Some(session::open_client(&client_of(plan, Identity::Operator)).await?)
    } else {
        None
    };
    let bar = progress_bar(plan.scenario.sample_count() + 1, "samples");
    let mut tick = 0;
    let (mut memory, mut polls) = (procs::Memory::default(), 0u32);
    let mut pace = None;
    let ended = loop {
        let mut said = match world.poll()? {
            WorldPoll::Ended(status, gave_up) => {
                break Ended {
                    status,
                    interrupted: false,
                    gave_up,
                    memory,
                    pace,
                };
            }
            WorldPoll::Running(said) => said,
        };
        if polls % 8 == 0 {
            memory.sample(Some(world.child().id()), agents.pids());
        }
        polls += 1;
        tokio::select! {
            _ = stopped.wait_for(|s| *s) => {
                bar.set_message("stopping");
                if let Some(line) = joining.stopped_while_joining() {
                    say(&line);
                    log_line(&supervisor_log, &line);
                }
                let status = world.stop(WORLD_GRACE).unwrap_or_default();
                break Ended { status, interrupted: true, gave_up: None, memory, pace };
            }
            () = tokio::time::sleep(Duration::from_millis(250)) => {}
        }
        said.extend(agents.poll());
        if nemesis.is_active() {
            let faults = operator.as_ref().map(|s| (s, &a.run));
            said.extend(nemesis.tick(tick, world, agents, faults).await);
        }
        joining.pace(agents)?;
        let state = match &observer {
            Ok(s) => get_one::<WorldState>(
                s,
                &keys::world_state_without_vehicles(&a.run),
                Duration::from_millis(1000),
            )
            .await
            .ok()
            .flatten(),
            Err(_) => None,
        };
        if state.is_none() {
            said.extend(joining.unanswered(agents.unstarted()));
        }
        if let Ok(s) = &observer
            && let Some(state) = state
        {
            tick = state.tick;
            pace = Some(state.timing);
            said.extend(world.answered(state.tick));
            let (lines, progress) = joining.look(s, &a.run, &state, agents.unstarted()).await;
            said.extend(lines);
            bar.set_position(state.tick);
            bar.set_message(progress.unwrap_or_else(|| progress_line(&state, total)));
        }
        for line in said {
            // Without a terminal the bar is hidden and so is what it prints
            // above itself: the line goes to stderr as it is.
            if bar.is_hidden() {
                say(&line);
            } else {
                bar.println(&line);
            }
            log_line(&supervisor_log, &line);
        }
    };
    bar.finish_and_clear();
    if let Ok(s) = observer {
        let _ = s.close().await;
    }
    if let Some(s) = operator {
        let _ = s.close().await;
    }
    Ok(ended)
}

/// The run's pace for the summary: ticks per second of wall time and, in
/// lockstep, the tick's round trip; a run that took no tick says so.
fn pace_line(clock: ClockKind, speed: f64, p: &Timing) -> String {
    if p.ticks == 0 {
        return "pace                 no tick was taken".to_string();
    }
    let pace = match clock {
        ClockKind::Lockstep => format!(
            "pace                 {:.1} ticks/s (lockstep); a tick's round trip p50 {:.2} ms, p99 {:.2} ms",
            p.ticks_per_s, p.p50_ms, p.p99_ms
        ),
        ClockKind::Realtime => format!(
            "pace                 {:.2} ticks/s (realtime ×{speed})",
            p.ticks_per_s
        ),
    };
    match p.cpu_us_per_tick {
        Some(us) => format!("{pace}; the world {us:.0} µs on the CPU a tick"),
        None => pace,
    }
}

/// Prints the summary's lines on stdout, and keeps them in
/// logs/supervisor.log too: a terminal that was closed (SIGHUP) can no longer
/// show them, and printing to it must not fail the run.
fn print_summary(run_dir: &RunDir, lines: &[String]) {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    for line in lines {
        let _ = writeln!(out, "{line}");
    }
    let _ = out.flush();
    log_line(&run_dir.supervisor_log(), &lines.join("\n"));
}

/// The summary and the exit code, from the world's records and exit status.
fn conclude(a: &UpArgs, plan: &Plan, ended: &Ended, restarts: u32) -> anyhow::Result<ExitCode> {
    let (status, interrupted) = (ended.status, ended.interrupted);
    let run_dir = RunDir::new(&plan.out);
    let mut lines: Vec<String> = Vec::new();
    if let Ok(m) = run_dir.read_metrics() {
        lines.extend(summary_text(&m).lines().map(String::from));
    }
    // The world's own figures for the whole run when it finished, else the latest it served.
    if let Some(p) = run_dir.read_timing().ok().or(ended.pace) {
        lines.push(pace_line(a.clock, a.speed, &p));
    }
    lines.push(ended.memory.line());
    lines.push(format!("run directory: {}", plan.out.display()));
    lines.push(format!("replay it: scentswarm view {}", plan.out.display()));
    print_summary(&run_dir, &lines);
    if interrupted || status.code() == Some(i32::from(INTERRUPTED)) {
        say("interrupted: the records cover the samples taken");
        return Ok(ExitCode::from(INTERRUPTED));
    }
    if !status.success() {
        let why = ended
            .gave_up
            .as_ref()
            .map_or(String::new(), |w| format!("; not resumed: {w}"));
        bail!(
            "the world failed ({status}){why}:\n{}",
            tail(&run_dir.world_log(), 10)
        );
    }
    if restarts > 0 {
        print_summary(
            &run_dir,
            &[format!(
                "the world was resumed {restarts} times from its checkpoint (logs/supervisor.log)"
            )],
        );
    }
    // Judge the run's records as `scentswarm check` does.
    let verdict = scentswarm_records::check::check(&plan.out)?;
    for line in verdict.lines() {
        say(&line);
    }
    print_summary(
        &run_dir,
        &[crate::report::check::summary(&plan.out, &verdict)],
    );
    let ids: Vec<VehicleId> = plan.scenario.vehicles.iter().map(|v| v.id).collect();
    let missing = crate::launch::joined::never_joined(&run_dir.events(), &ids)?;
    if !missing.is_empty() {
        bail!(
            "{}
the run is not the swarm asked for (logs in {})",
            crate::launch::joined::explain(&plan.logs, &missing),
            plan.logs.display()
        );
    }
    if !verdict.passed() {
        bail!(
            "the run's records break {} of check's rules (listed above; scentswarm check {} repeats them)",
            verdict.violations.len(),
            plan.out.display()
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// Runs `up` until the run ends or `shutdown` resolves (the binary passes
/// [`scentswarm_net::shutdown_signal`]: Ctrl-C, SIGTERM, SIGHUP); then every
/// process it started is stopped, the summary printed, and the exit code is
/// 0 for a run that passed, 130 for one stopped early.
pub fn run(
    a: &UpArgs,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> anyhow::Result<ExitCode> {
    run_with(a, shutdown, &mut |_| Ok(()))
}

/// [`run`], calling `started` with the process ids of the world and the
/// agents once they all run: an error from it ends `up` there, as any error
/// of its own would (for the tests of what such an error leaves behind).
pub fn run_with(
    a: &UpArgs,
    shutdown: impl Future<Output = ()> + Send + 'static,
    started: &mut dyn FnMut(&[u32]) -> anyhow::Result<()>,
) -> anyhow::Result<ExitCode> {
    let plan = prepare(a)?;
    // A log file and pipes per agent: a thousand agents pass the usual soft limit.
    runtime::raise_open_file_limit();
    let view = bind_view(a)?;
    if let Some(Page { listener, guard }) = &view {
        let t = guard.tokens();
        eprintln!(
            "view: {} (live view of run '{}'; look only: {})",
            crate::live::view::url(listener, t.main()),
            a.run,
            crate::live::view::url(listener, t.look_only().or(t.main()))
        );
    }
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()?;
    rt.block_on(async {
        // Listened to from the start (its signal handlers in place before any
        // child runs), and awaited wherever `up` waits.
        let (stopped_tx, stopped) = tokio::sync::watch::channel(false);
        tokio::spawn(async move {
            shutdown.await;
            let _ = stopped_tx.send(true);
        });
        let foxglove = match &a.foxglove {
            Some(addr) => {
                let b = crate::live::view::bridge::Bridge::start(addr, "--foxglove").await?;
                eprintln!(
                    "foxglove: {} (open it in Foxglove or Lichtblick)",
                    b.url(addr)
                );
                Some(b)
            }
            None => None,
        };
        // Owns every process from here on: any return below stops them.
        let mut launch = Launch::default();
        let world_log = RunDir::new(&plan.out).world_log();
        let world = launch.world.insert(SupervisedWorld::new(
            a.restart,
            procs::spawn(
                &plan.world_bin,
                &world_args(a, &plan, false)?,
                &[],
                Some(&world_log),
            )?,
            world_spawner(a, &plan)?,
            plan.out.clone(),
        ));
        let mut interrupted = stopped.clone();
        tokio::select! {
            r = wait_port(a.port, world.child(), &world_log) => r?,
            _ = interrupted.wait_for(|s| *s) => {
                say("interrupted before the world was ready");
                return Ok(ExitCode::from(INTERRUPTED));
            }
        }
        let ids: Vec<_> = plan
            .scenario
            .vehicles
            .iter()
            .map(|v| v.id)
            .filter(|id| !plan.external.contains(id))
            .collect();
        launch.agents = Some(Supervisor::start(
            a.restart,
            &ids,
            agent_spawner(a, &plan)?,
        )?);
        header(a, &plan, ids.len());
        started(&launch.pids())?;
        if view.is_some() || foxglove.is_some() {
            let (stop, view_stopped) = tokio::sync::oneshot::channel();
            let outlets = crate::live::view::Outlets {
                page: view,
                foxglove,
            };
            let task = start_view(a, &plan, outlets, view_stopped);
            launch.view = Some(ViewTask { stop, task });
        }
        for &id in &plan.external {
            let [python, rust] = external_commands(a, &plan, id);
            eprintln!("waiting for vehicle {id}'s agent; start it with\n  {python}\n  or {rust}");
        }
        let ended = watch(a, &plan, &mut launch, stopped).await?;
        launch.stop_agents(Duration::from_secs(5));
        launch.stop_view(Duration::from_secs(3)).await;
        let restarts = launch.world.as_ref().map_or(0, SupervisedWorld::restarts);
        drop(launch);
        conclude(a, &plan, &ended, restarts)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_pace_of_a_run_without_a_tick_says_so_instead_of_zero_ticks_per_second() {
        let timing = |ticks| Timing {
            ticks,
            p50_ms: 0.8,
            p99_ms: 2.0,
            ticks_per_s: if ticks == 0 { 0.0 } else { 950.0 },
            first_tick_unix_ms: None,
            cpu_us_per_tick: (ticks > 0).then_some(412.4),
        };
        let none = pace_line(ClockKind::Lockstep, 1.0, &timing(0));
        assert!(none.ends_with("no tick was taken"), "{none}");
        let some = pace_line(ClockKind::Lockstep, 1.0, &timing(40));
        assert!(some.contains("950.0 ticks/s (lockstep)"), "{some}");
        assert!(
            some.ends_with("the world 412 µs on the CPU a tick"),
            "{some}"
        );
        let real = pace_line(ClockKind::Realtime, 10.0, &timing(40));
        assert!(real.contains("(realtime ×10)"), "{real}");
    }
}
