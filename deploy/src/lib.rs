//! The `scentswarm` command line: one module per command, each a function from
//! its parsed arguments to a result. `main` only parses flags and prints errors.

pub mod args;
pub mod avr;
pub mod bench;
pub mod bench_distributed;
pub mod bench_floor;
pub mod bench_mcap;
pub mod check;
pub mod cli;
pub mod eval;
pub mod export;
pub mod fault;
pub mod joined;
pub mod nemesis;
pub mod procs;
pub mod report;
pub mod reproduce;
pub mod router;
pub mod secure;
pub mod sim;
pub mod stats;
pub mod status;
pub mod supervise;
pub mod sweep;
pub mod ui;
pub mod up;
pub mod view;
pub mod world_proc;

use std::process::ExitCode;

/// Runs one command.
pub fn run(cli: cli::Cli) -> anyhow::Result<ExitCode> {
    match cli.command {
        cli::Command::Sim(a) => sim::run(&a),
        cli::Command::Check(a) => check::run(&a),
        cli::Command::Reproduce(a) => reproduce::run(&a),
        cli::Command::Eval(a) => eval::run(&a),
        cli::Command::Export(a) => export::run(&a),
        cli::Command::Secure(a) => secure::run(&a),
        cli::Command::Sweep(a) => sweep::run(&a),
        cli::Command::Fault(a) => fault::run(&a),
        cli::Command::Bench(a) => bench::run(&a),
        cli::Command::Up(a) => up::run(&a),
        cli::Command::Router(a) => router::run(&a),
        cli::Command::Status(a) => status::run(&a),
        cli::Command::View(a) => view::run(&a),
        cli::Command::Validate(a) => scentswarm_world::scenario_args::validate(&a),
    }
}
