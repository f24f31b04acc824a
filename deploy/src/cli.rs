//! Command-line flags.

use clap::{Args, Parser, Subcommand, ValueEnum};
use scentswarm_common::controller::AndMethod;
pub use scentswarm_world::scenario_args::{ControllerArg, NoiseArg, ScenarioArgs};
use std::path::PathBuf;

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
    Up(crate::up::UpArgs),
    /// Show the live state of a run (world and agents).
    Status(crate::status::StatusArgs),
    /// Run a Zenoh router (with the REST plugin if asked) for worlds that --connect.
    Router(crate::router::RouterArgs),
    /// Run a scenario in process and write its run directory.
    Sim(SimArgs),
    /// Reproduce the paper's results over many seeds and write REPORT.md with figures.
    Reproduce(ReproduceArgs),
    /// Evaluate a controller on CSV rows `phi_deg,alpha_deg,r_m` from stdin.
    Eval(EvalArgs),
    /// Write the fuzzy controller as a MATLAB/Octave .fis or fuzzylite .fll file.
    Export(ExportArgs),
    /// Add, clear or list a running world's network faults (over ctl/faults).
    Fault(crate::fault::FaultArgs),
    /// Sweep a fault's level over seeds, in process: a table and plots.
    Sweep(crate::sweep::SweepArgs),
    /// Write credentials and access-control rules for a secure run on routers and machines set up by hand.
    Secure(crate::secure::SecureArgs),
    /// Measure controller and simulation speed.
    Bench(BenchArgs),
    /// Check a scenario file and print what it resolves to.
    Validate(ValidateArgs),
}

/// Fuzzy AND method (for flags).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, Default)]
pub enum AndArg {
    /// Algebraic product (trilinear interpolation).
    #[default]
    Prod,
    /// Minimum.
    Min,
}

impl From<AndArg> for AndMethod {
    fn from(a: AndArg) -> Self {
        match a {
            AndArg::Prod => AndMethod::Prod,
            AndArg::Min => AndMethod::Min,
        }
    }
}

/// `scentswarm sim`.
#[derive(Debug, Args)]
pub struct SimArgs {
    /// The scenario.
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Run directory to write (created if missing).
    #[arg(long)]
    pub out: PathBuf,
}

/// `scentswarm reproduce`.
#[derive(Debug, Args)]
pub struct ReproduceArgs {
    /// Seeds per scenario and controller.
    #[arg(long, default_value_t = 100, value_parser = clap::value_parser!(u32).range(2..=100_000))]
    pub seeds: u32,
    /// Directory for REPORT.md and the figures.
    #[arg(long)]
    pub out: PathBuf,
}

/// `scentswarm eval`.
#[derive(Debug, Args)]
pub struct EvalArgs {
    /// Controller to evaluate.
    #[arg(long, value_enum)]
    pub controller: EvalController,
    /// AND method of the fuzzy controller.
    #[arg(long = "and", value_enum, default_value_t = AndArg::Prod)]
    pub and: AndArg,
}

/// Controllers `eval` can run (the Kalman controller has state and needs a trajectory).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum EvalController {
    /// Exact potential field.
    Exact,
    /// 75-rule Sugeno fuzzy.
    Fuzzy,
}

/// Export formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ExportFormat {
    /// MATLAB/Octave Fuzzy Logic Toolbox file.
    Fis,
    /// fuzzylite language file.
    Fll,
    /// Fixed-point C99 for 8-bit microcontrollers: `scentswarm_fuzzy.h` and `.c` in the `--out` directory.
    C,
}

/// `scentswarm export`.
#[derive(Debug, Args)]
pub struct ExportArgs {
    /// File format.
    #[arg(long, value_enum)]
    pub format: ExportFormat,
    /// Output file (stdout when absent); for `--format c`, the directory to write both files into (required).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// AND method of the exported system.
    #[arg(long = "and", value_enum, default_value_t = AndArg::Prod)]
    pub and: AndArg,
}

/// What to benchmark.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum BenchTarget {
    /// Nanoseconds per controller evaluation.
    Controllers,
    /// Vehicle-samples per second of the in-process simulation, against N.
    Sim,
    /// The world and agent processes over Zenoh against a bare Zenoh echo.
    Distributed,
    /// The world's lockstep tick under a flood of commands on one vehicle's key (--flood-rate).
    Flood,
    /// The fixed-point C controller on a simulated ATmega328P (needs gcc-avr, avr-libc, libsimavr-dev).
    Avr,
    /// Controllers and simulation (not distributed, not AVR).
    All,
}

/// `scentswarm bench`.
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// What to measure.
    #[arg(value_enum, default_value_t = BenchTarget::All)]
    pub target: BenchTarget,
    /// Swarm sizes for the simulation benchmark.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "10,100,1000,10000,100000"
    )]
    pub agents: Vec<u32>,
    /// Samples timed per run (after 5 warm-up samples); runs repeat until 2 million vehicle-samples are timed.
    #[arg(long, default_value_t = 40, value_parser = clap::value_parser!(u64).range(1..))]
    pub samples: u64,
    /// Controller of the simulated vehicles.
    #[arg(long, value_enum, default_value_t = ControllerArg::Fuzzy)]
    pub controller: ControllerArg,
    /// Ticks per swarm size for `distributed` (after 10 warm-up ticks).
    #[arg(long, default_value_t = 200, value_parser = clap::value_parser!(u32).range(10..=100_000))]
    pub ticks: u32,
    /// Messages per second of the `flood` benchmark.
    #[arg(long, default_value_t = 10_000, value_parser = clap::value_parser!(u32).range(1..=1_000_000))]
    pub flood_rate: u32,
    /// Random inputs for `avr`, beside the 75 grid points and the 256 range bytes.
    #[arg(long, default_value_t = 4000, value_parser = clap::value_parser!(u64).range(1..=1_000_000))]
    pub avr_inputs: u64,
    /// Seed of `avr`'s random inputs.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Directory that keeps `avr`'s artefacts (C files, firmware, inputs, outputs, report.json); a temporary one otherwise.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

pub use scentswarm_world::scenario_args::ValidateArgs;
