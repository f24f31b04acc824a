//! `world`: ground truth, sensing, the zero-order hold and the records of one
//! distributed run; by default it is also the Zenoh router the agents connect to.

use clap::{Parser, ValueEnum};
use scentswarm_net::router::{self, Network};
use scentswarm_net::session::{ClientOptions, DEFAULT_ENDPOINT};
use scentswarm_protocol::keys::RunName;
use scentswarm_records::RunDir;
use scentswarm_world::node::checkpoint::Checkpoint;
use scentswarm_world::node::{self, Clock, Outcome, WorldOptions};
use scentswarm_world::scenario_args::{self, ScenarioArgs};
use std::net::SocketAddr;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum ClockArg {
    /// Wait for every live agent's answer to each tick (up to --deadline-ms).
    Lockstep,
    /// One sample per sample period of wall time, divided by --speed.
    Realtime,
}

/// The world of a scentswarm run: publishes every vehicle's Sense, applies the Cmds.
#[derive(Debug, Parser)]
#[command(name = "world", version)]
struct Args {
    #[command(flatten)]
    scenario: ScenarioArgs,
    /// Run name: the `{run}` of every key.
    #[arg(long, default_value = "demo")]
    run: RunName,
    /// Run directory to write.
    #[arg(long, required_unless_present = "resume")]
    out: Option<PathBuf>,
    /// Go on with the killed run of this run directory from its checkpoint (the
    /// scenario, run name and records come from there).
    #[arg(long, conflicts_with = "out")]
    resume: Option<PathBuf>,
    /// Clock.
    #[arg(long, value_enum, default_value_t = ClockArg::Lockstep)]
    clock: ClockArg,
    /// Speed factor of the realtime clock (simulated seconds per second).
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    speed: f64,
    /// Longest wait for one lockstep tick's answers, ms.
    #[arg(long, default_value_t = 2000, value_parser = clap::value_parser!(u64).range(1..=600_000))]
    deadline_ms: u64,
    /// How long to wait for every agent before the first sample, s.
    #[arg(long, default_value_t = 60, value_parser = clap::value_parser!(u64).range(0..=86_400))]
    join_timeout_s: u64,
    /// Endpoints the embedded router listens on.
    #[arg(long, default_value = DEFAULT_ENDPOINT)]
    listen: Vec<String>,
    /// Join these routers as a client instead of being the router.
    #[arg(long)]
    connect: Vec<String>,
    /// A Zenoh JSON5 configuration file: the embedded router's, or the world's
    /// own client configuration with --connect.
    #[arg(long)]
    zenoh_config: Option<PathBuf>,
    /// The Zenoh client configuration of the world's own session on its embedded
    /// router (in a secure run: its credentials).
    #[arg(long)]
    session_config: Option<PathBuf>,
    /// Serve Zenoh's REST API on this address (embedded router only), e.g. 127.0.0.1:8000.
    #[arg(long)]
    rest: Option<SocketAddr>,
}

fn run(args: Args) -> anyhow::Result<ExitCode> {
    let (scenario, run_name, out, resume) = match &args.resume {
        Some(dir) => {
            let c = Checkpoint::read(dir)?;
            let scenario = scentswarm_model::scenario::file::parse(
                &RunDir::new(dir).checkpoint().display().to_string(),
                &c.scenario_toml,
                "resumed",
            )?;
            let run: RunName = c.run.parse()?;
            eprintln!(
                "world: resuming run '{run}' in {} at sample {}",
                dir.display(),
                c.stepper.next_tick()
            );
            (scenario, run, dir.clone(), Some(c))
        }
        None => (
            scenario_args::resolve(&args.scenario)?,
            args.run.clone(),
            args.out.clone().unwrap_or_default(),
            None,
        ),
    };
    let clock = match args.clock {
        ClockArg::Lockstep => Clock::Lockstep {
            deadline: Duration::from_millis(args.deadline_ms),
        },
        ClockArg::Realtime => {
            anyhow::ensure!(
                args.speed.is_finite() && args.speed > 0.0 && args.speed <= 1e6,
                "--speed must be greater than 0 and at most 1000000, got {}",
                args.speed
            );
            Clock::Realtime { speed: args.speed }
        }
    };
    let network = if args.connect.is_empty() {
        Network::Embedded {
            listen: args.listen.clone(),
            rest: args.rest,
            config_file: args.zenoh_config.clone(),
            session_config: args.session_config.clone(),
        }
    } else {
        anyhow::ensure!(
            args.session_config.is_none(),
            "--session-config is for the embedded router; with --connect give the world's configuration with --zenoh-config"
        );
        anyhow::ensure!(
            args.rest.is_none(),
            "--rest needs the embedded router; it cannot be combined with --connect"
        );
        Network::Client(ClientOptions {
            connect: args.connect.clone(),
            config_file: args.zenoh_config.clone(),
            open_timeout: Some(Duration::from_secs(10)),
        })
    };
    scentswarm_net::runtime::check_zenoh_runtime_env()?;
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .map_err(|e| anyhow::anyhow!("cannot start the async runtime: {e}"))?;
    rt.block_on(async {
        let ws = router::open(&network).await?;
        let session = ws.session.clone();
        let opts = WorldOptions {
            run: run_name,
            scenario,
            out: out.clone(),
            clock,
            join_timeout: Duration::from_secs(args.join_timeout_s),
            resume,
        };
        let outcome = node::run(opts, session, scentswarm_net::shutdown_signal()).await;
        ws.close().await;
        match outcome? {
            Outcome::Complete(_) => Ok(ExitCode::SUCCESS),
            Outcome::Interrupted(_) => {
                eprintln!(
                    "world: interrupted; the run directory {} covers the samples taken",
                    out.display()
                );
                Ok(ExitCode::from(130))
            }
        }
    })
}

fn main() -> ExitCode {
    let args = Args::parse();
    scentswarm_net::logging::init("warn,scentswarm_world=info");
    match run(args) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("world: {e:#}");
            ExitCode::FAILURE
        }
    }
}
