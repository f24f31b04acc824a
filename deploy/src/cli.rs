//! The command line: one subcommand per module, each module owning its flags.

use clap::{Parser, Subcommand};

/// Decentralised fuzzy control of nonholonomic vehicles (Driessen, Feddema, Kwok 1998).
#[derive(Debug, Parser)]
#[command(name = "scentswarm", version, about)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The commands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run a scenario as a world process and one agent process per vehicle, over Zenoh.
    Up(crate::launch::up::UpArgs),
    /// Run one machine's share of a swarm over several: a router linked to the world's, and the agents of its vehicles (--ids, or --share of the run's).
    Host(crate::launch::host::HostArgs),
    /// Watch a live run, or replay a run directory, in the browser.
    View(crate::live::view::ViewArgs),
    /// Show the live state of a run (world and agents).
    Status(crate::live::status::StatusArgs),
    /// Run a Zenoh router (with the REST plugin if asked) for worlds that --connect.
    Router(crate::launch::router::RouterArgs),
    /// Run a scenario in process and write its run directory.
    Sim(crate::launch::sim::SimArgs),
    /// Reproduce the paper's results over many seeds and write REPORT.md with figures.
    Reproduce(crate::report::reproduce::ReproduceArgs),
    /// Evaluate a controller on CSV rows `phi_deg,alpha_deg,r_m` from stdin.
    Eval(crate::report::eval::EvalArgs),
    /// Write the fuzzy controller as a MATLAB/Octave .fis or fuzzylite .fll file.
    Export(crate::report::export::ExportArgs),
    /// Add, clear or list a running world's network faults (over ctl/faults).
    Fault(crate::live::fault::FaultArgs),
    /// Sweep a fault's level over seeds, in process: a table and plots.
    Sweep(crate::report::sweep::SweepArgs),
    /// Write credentials and access-control rules for a secure run on routers and machines set up by hand.
    Secure(crate::launch::secure::SecureArgs),
    /// Measure controller and simulation speed.
    Bench(crate::bench::BenchArgs),
    /// Judge a run directory's history: every sample once, exact transitions, every collision reported, counters, faults.
    Check(crate::report::check::CheckArgs),
    /// Check a scenario file and print what it resolves to.
    Validate(scentswarm_world::scenario_args::ValidateArgs),
}
