//! The `scentswarm` command line: one module per command, each a function from
//! its parsed arguments to a result. `main` only parses flags and prints errors.

pub mod bench;
pub mod cli;
pub mod eval;
pub mod export;
pub mod reproduce;
pub mod sim;
pub mod stats;

use std::process::ExitCode;

/// Runs one command.
pub fn run(cli: cli::Cli) -> anyhow::Result<ExitCode> {
    match cli.command {
        cli::Command::Sim(a) => sim::run(&a),
        cli::Command::Reproduce(a) => reproduce::run(&a),
        cli::Command::Eval(a) => eval::run(&a),
        cli::Command::Export(a) => export::run(&a),
        cli::Command::Bench(a) => bench::run(&a),
        cli::Command::Validate(a) => scentswarm_world::scenario_args::validate(&a),
    }
}
