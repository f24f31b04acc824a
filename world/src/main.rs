//! `world`: ground truth, sensing, the zero-order hold and the records of one
//! distributed run; by default it is also the Zenoh router the agents connect to.

use clap::Parser;
use scentswarm_net::router::{self, Network};
use scentswarm_net::session::ClientOptions;
use scentswarm_protocol::keys::RunName;
use scentswarm_records::RunDir;
use scentswarm_world::cli::{WorldArgs, WorldCommand};
use scentswarm_world::node::checkpoint::Checkpoint;
use scentswarm_world::node::{self, Outcome, WorldOptions};
use scentswarm_world::scenario_args;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

/// `--or-resume`: the run directory to go on with, if `--out` holds the
/// checkpoint of a run that has not finished; a finished one is an error (its
/// records would be written over).
fn resume_dir(args: &WorldArgs) -> anyhow::Result<Option<PathBuf>> {
    let (true, Some(out)) = (args.or_resume, &args.out) else {
        return Ok(args.resume.clone());
    };
    let dir = RunDir::new(out);
    if !dir.checkpoint_slots().iter().any(|p| p.is_file()) {
        return Ok(None);
    }
    anyhow::ensure!(
        !dir.metrics().is_file(),
        "--or-resume: {} holds a run that finished (its metrics.json is written); \
         give another --out, or remove it to start again",
        out.display()
    );
    Ok(Some(out.clone()))
}

fn run(args: WorldArgs) -> anyhow::Result<ExitCode> {
    let (scenario, run_name, out, resume) = match &resume_dir(&args)? {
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
    anyhow::ensure!(
        scenario.vehicles.len() <= scentswarm_model::scenario::MAX_PROCESS_VEHICLES,
        "{} vehicles is more than a run over processes can have ({}: one router session \
         each); run it in process with `scentswarm sim`",
        scenario.vehicles.len(),
        scentswarm_model::scenario::MAX_PROCESS_VEHICLES
    );
    let clock = args.clock()?;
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
            ros2: args.ros2.domain(),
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
    let args = WorldCommand::parse().args;
    scentswarm_net::logging::init("warn,scentswarm_world=info");
    match run(args) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("world: {e:#}");
            ExitCode::FAILURE
        }
    }
}
