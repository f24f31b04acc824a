//! An agent binary in a few lines: the standard flags ([`AgentArgs`]), the
//! session, Ctrl-C, and one sentence on failure. The `agent` binary is this
//! with the built-in controllers; a user's crate passes its own:
//!
//! ```no_run
//! use scentswarm_agent::{Controller, Measurement, WheelSpeeds};
//!
//! struct Straight;
//! impl Controller for Straight {
//!     fn command(&mut self, _m: &Measurement) -> WheelSpeeds {
//!         WheelSpeeds::new(0.1, 0.1)
//!     }
//! }
//!
//! fn main() -> std::process::ExitCode {
//!     scentswarm_agent::main("rust straight 0.1.0", |_spawn| Ok(Straight))
//! }
//! ```

use crate::node::{self, AgentOptions};
use clap::{Args, Parser};
use scentswarm_model::controller::Controller;
use scentswarm_model::scenario::VehicleId;
use scentswarm_net::session::{self, ClientOptions};
use scentswarm_net::{runtime, shutdown_signal};
use scentswarm_protocol::keys::RunName;
use scentswarm_protocol::spawn::SpawnRecord;
use std::path::PathBuf;
use std::process::ExitCode;

/// The flags every agent takes.
#[derive(Debug, Clone, Args)]
pub struct AgentArgs {
    /// The run (the `{run}` of every key).
    #[arg(long)]
    pub run: RunName,
    /// The vehicle id.
    #[arg(long)]
    pub id: u32,
    /// A router to connect to (repeatable).
    #[arg(long, default_value = session::DEFAULT_ENDPOINT)]
    pub connect: Vec<String>,
    /// A Zenoh JSON5 configuration file (in a secure run: this agent's credentials).
    #[arg(long)]
    pub zenoh_config: Option<PathBuf>,
    /// How long to wait for the router at start, s (0: for ever). Once connected,
    /// the agent rides out router restarts whatever this is.
    #[arg(long, default_value_t = 60, value_parser = clap::value_parser!(u64).range(0..=86_400))]
    pub connect_timeout_s: u64,
}

#[derive(Debug, Parser)]
#[command(about = "One vehicle of a scentswarm run, with a controller of its own")]
struct UserArgs {
    #[command(flatten)]
    agent: AgentArgs,
}

/// What the agent does once its session is open.
pub enum Mode<F> {
    /// Drive the vehicle with the controller `F` builds from the spawn record.
    Drive(F),
    /// Benchmark only: echo every Sense back, with no model.
    Echo,
}

/// Runs an agent with these flags until Ctrl-C (SIGINT or SIGTERM) or an error.
pub fn run<C: Controller>(
    args: &AgentArgs,
    implementation: &str,
    mode: Mode<impl FnOnce(&SpawnRecord) -> anyhow::Result<C>>,
) -> anyhow::Result<()> {
    runtime::check_zenoh_runtime_env()?;
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(1)
        .enable_all()
        .build()
        .map_err(|e| anyhow::anyhow!("cannot start the async runtime: {e}"))?;
    rt.block_on(async {
        let opts = ClientOptions {
            connect: args.connect.clone(),
            config_file: args.zenoh_config.clone(),
            open_timeout: (args.connect_timeout_s > 0)
                .then(|| std::time::Duration::from_secs(args.connect_timeout_s)),
        };
        let mut session = session::open_client(&opts).await?;
        let o = AgentOptions {
            run: args.run.clone(),
            id: VehicleId(args.id),
            implementation: implementation.to_string(),
        };
        let r = match mode {
            Mode::Drive(make) => drive(o, &mut session, &opts, make).await,
            Mode::Echo => node::echo(o, session.clone(), shutdown_signal()).await,
        };
        let _ = session.close().await;
        r
    })
}

/// Drives the vehicle until shutdown; a session gone deaf (the world ticks on,
/// nothing reaches the agent) is closed and a new one opened, keeping the
/// controller and its state.
async fn drive<C: Controller>(
    o: AgentOptions,
    session: &mut zenoh::Session,
    opts: &ClientOptions,
    make: impl FnOnce(&SpawnRecord) -> anyhow::Result<C>,
) -> anyhow::Result<()> {
    let shutdown = shutdown_signal();
    tokio::pin!(shutdown);
    let Some(mut agent) = node::Agent::start(o, session, &mut shutdown, make).await? else {
        return Ok(());
    };
    while agent.drive(session, &mut shutdown).await? == node::Ended::Deaf {
        let _ = session.close().await;
        *session = tokio::select! {
            s = session::open_client(opts) => s?,
            () = &mut shutdown => break,
        };
    }
    agent.stop();
    Ok(())
}

/// The whole `main` of a user's agent binary: parses [`AgentArgs`], drives the
/// vehicle with the controller `make` builds from the spawn record, reports as
/// `implementation` (language, program, version) in its state, and exits
/// non-zero with one sentence if anything fails.
pub fn main<C: Controller>(
    implementation: &str,
    make: impl FnOnce(&SpawnRecord) -> anyhow::Result<C>,
) -> ExitCode {
    let args = UserArgs::parse();
    scentswarm_net::logging::init("warn,scentswarm_agent=info");
    match run(&args.agent, implementation, Mode::Drive(make)) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("agent {}: {e:#}", args.agent.id);
            ExitCode::FAILURE
        }
    }
}
