//! `scentswarm`: run, reproduce, evaluate, export and benchmark the swarm.

use clap::Parser;
use scentswarm_deploy::cli::Cli;
use std::process::ExitCode;

fn main() -> ExitCode {
    let cli = Cli::parse();
    match scentswarm_deploy::run(cli) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("scentswarm: {e:#}");
            ExitCode::FAILURE
        }
    }
}
