//! `agent`: one vehicle's controller process.

use clap::Parser;
use scentswarm_agent::node::{self, AgentOptions};
use scentswarm_common::keys::RunName;
use scentswarm_common::scenario::VehicleId;
use scentswarm_net::session::{self, ClientOptions};
use scentswarm_net::{runtime, shutdown_signal};
use std::path::PathBuf;
use std::process::ExitCode;

/// One vehicle of a scentswarm run: answers the world's Sense with its controller's Cmd.
#[derive(Debug, Parser)]
#[command(name = "agent", version)]
struct Args {
    /// The run (the `{run}` of every key).
    #[arg(long)]
    run: RunName,
    /// The vehicle id.
    #[arg(long)]
    id: u32,
    /// A router to connect to (repeatable).
    #[arg(long, default_value = session::DEFAULT_ENDPOINT)]
    connect: Vec<String>,
    /// A Zenoh JSON5 configuration file (in a secure run: this agent's credentials).
    #[arg(long)]
    zenoh_config: Option<PathBuf>,
    /// How long to wait for the router at start, s (0: for ever). Once connected,
    /// the agent rides out router restarts whatever this is.
    #[arg(long, default_value_t = 60, value_parser = clap::value_parser!(u64).range(0..=86_400))]
    connect_timeout_s: u64,
    /// Benchmark only: echo every Sense back as the Cmd, with no model.
    #[arg(long, hide = true)]
    echo: bool,
}

fn main() -> ExitCode {
    let args = Args::parse();
    scentswarm_net::logging::init("warn,scentswarm_agent=info");
    if let Err(e) = runtime::check_zenoh_runtime_env() {
        eprintln!("agent: {e:#}");
        return ExitCode::FAILURE;
    }
    let runtime = match tokio::runtime::Builder::new_multi_thread()
        .worker_threads(1)
        .enable_all()
        .build()
    {
        Ok(rt) => rt,
        Err(e) => {
            eprintln!("agent: cannot start the async runtime: {e}");
            return ExitCode::FAILURE;
        }
    };
    let result = runtime.block_on(async {
        let opts = ClientOptions {
            connect: args.connect.clone(),
            config_file: args.zenoh_config.clone(),
            open_timeout: (args.connect_timeout_s > 0)
                .then(|| std::time::Duration::from_secs(args.connect_timeout_s)),
        };
        let session = session::open_client(&opts).await?;
        let o = AgentOptions {
            run: args.run.clone(),
            id: VehicleId(args.id),
        };
        let r = if args.echo {
            node::echo(o, session.clone(), shutdown_signal()).await
        } else {
            node::run(o, session.clone(), shutdown_signal()).await
        };
        let _ = session.close().await;
        r
    });
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("agent {}: {e:#}", args.id);
            ExitCode::FAILURE
        }
    }
}
