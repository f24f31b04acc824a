//! The `scentswarm` command line: one module per command, each a function from
//! its parsed arguments to a result, grouped by what they do: [`launch`]
//! (up, sim, router, secure), [`live`] (status, fault, view), [`report`]
//! (reproduce, sweep, check, export, eval) and [`bench`](mod@bench); [`avr`] builds the
//! chips' firmware that `up`, `export` and `bench` use. `main` only parses
//! flags and prints errors.

pub mod args;
pub mod avr;
pub mod bench;
pub mod cli;
pub mod launch;
pub mod live;
pub mod report;
pub mod ui;

use std::process::ExitCode;

/// Runs one command.
pub fn run(cli: cli::Cli) -> anyhow::Result<ExitCode> {
    match cli.command {
        cli::Command::Sim(a) => launch::sim::run(&a),
        cli::Command::Check(a) => report::check::run(&a),
        cli::Command::Reproduce(a) => report::reproduce::run(&a),
        cli::Command::Eval(a) => report::eval::run(&a),
        cli::Command::Export(a) => report::export::run(&a),
        cli::Command::Secure(a) => launch::secure::run(&a),
        cli::Command::Sweep(a) => report::sweep::run(&a),
        cli::Command::Fault(a) => live::fault::run(&a),
        cli::Command::Bench(a) => bench::run(&a),
        cli::Command::Up(a) => launch::up::run(&a, scentswarm_net::shutdown_signal()),
        cli::Command::Router(a) => launch::router::run(&a),
        cli::Command::Host(a) => launch::host::run(&a, scentswarm_net::shutdown_signal()),
        cli::Command::Status(a) => live::status::run(&a),
        cli::Command::View(a) => live::view::run(&a),
        cli::Command::Validate(a) => scentswarm_world::scenario_args::validate(&a),
    }
}
