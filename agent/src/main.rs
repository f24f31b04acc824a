//! `agent`: one vehicle's controller process, with the built-in controllers,
//! or with the fixed-point fuzzy controller on a simulated ATmega328P (`--avr`).
//! Its flags are [`scentswarm_agent::cli::BuiltInArgs`].

use clap::Parser;
use scentswarm_agent::cli::{self, BuiltInCommand};
use std::process::ExitCode;

fn main() -> ExitCode {
    let args = BuiltInCommand::parse().args;
    scentswarm_net::logging::init("warn,scentswarm_agent=info");
    match cli::run_built_in(&args, None) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("agent {}: {e:#}", args.agent.id);
            ExitCode::FAILURE
        }
    }
}
