//! `bench-agent`: the agent of benches and tests (an echo, the raw-socket
//! floor's child, a chip with a corrupted wire), beside the production
//! `agent`. Its flags are [`scentswarm_cli::bench::agent::BenchAgentArgs`].

use clap::Parser;
use scentswarm_cli::bench::agent::{BenchAgentCommand, run};
use std::process::ExitCode;

fn main() -> ExitCode {
    let args = BenchAgentCommand::parse().args;
    scentswarm_net::logging::init("warn,scentswarm_agent=info");
    match run(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("bench-agent {}: {e:#}", args.agent.agent.id);
            ExitCode::FAILURE
        }
    }
}
