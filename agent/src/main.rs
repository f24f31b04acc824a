//! `agent`: one vehicle's controller process, with the built-in controllers.

use clap::Parser;
use scentswarm_agent::cli::{self, AgentArgs, Mode};
use scentswarm_agent::node;
use std::process::ExitCode;

/// One vehicle of a scentswarm run: answers the world's Sense with its controller's Cmd.
#[derive(Debug, Parser)]
#[command(name = "agent", version)]
struct Args {
    #[command(flatten)]
    agent: AgentArgs,
    /// Benchmark only: echo every Sense back as the Cmd, with no model.
    #[arg(long, hide = true)]
    echo: bool,
}

fn main() -> ExitCode {
    let args = Args::parse();
    scentswarm_net::logging::init("warn,scentswarm_agent=info");
    let mode = if args.echo {
        Mode::Echo
    } else {
        Mode::Drive(node::built_in)
    };
    match cli::run(&args.agent, &node::built_in_implementation(), mode) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("agent {}: {e:#}", args.agent.id);
            ExitCode::FAILURE
        }
    }
}
