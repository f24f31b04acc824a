//! Command-line flags.

use clap::{Args, Parser, Subcommand, ValueEnum};
use scentswarm_common::controller::{AndMethod, ControllerKind};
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
    /// Run a scenario in process and write its run directory.
    Sim(SimArgs),
    /// Reproduce the paper's results over many seeds and write REPORT.md with figures.
    Reproduce(ReproduceArgs),
    /// Evaluate a controller on CSV rows `phi_deg,alpha_deg,r_m` from stdin.
    Eval(EvalArgs),
    /// Write the fuzzy controller as a MATLAB/Octave .fis or fuzzylite .fll file.
    Export(ExportArgs),
    /// Measure controller and simulation speed.
    Bench(BenchArgs),
    /// Check a scenario file and print what it resolves to.
    Validate(ValidateArgs),
}

/// Which controller (for flags).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ControllerArg {
    /// Exact potential field (paper §3).
    Exact,
    /// 75-rule Sugeno fuzzy (paper §4).
    Fuzzy,
    /// Exact law on an EKF estimate (paper §7).
    Kalman,
}

impl From<ControllerArg> for ControllerKind {
    fn from(c: ControllerArg) -> Self {
        match c {
            ControllerArg::Exact => ControllerKind::Exact,
            ControllerArg::Fuzzy => ControllerKind::Fuzzy,
            ControllerArg::Kalman => ControllerKind::Kalman,
        }
    }
}

/// Noise presets.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum NoiseArg {
    /// Uniform ±90° on the goal bearing, ±9° on the neighbour bearing, ±0.4 m on range.
    Paper,
    /// Ground-truth measurements.
    None,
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

/// Picks a scenario and adjusts it.
#[derive(Debug, Clone, Args)]
pub struct ScenarioArgs {
    /// A built-in scenario (single, multi, ring, random) or a scenario TOML file.
    #[arg(long, default_value = "multi")]
    pub scenario: String,
    /// Run every vehicle with this controller.
    #[arg(long, value_enum)]
    pub controller: Option<ControllerArg>,
    /// Number of vehicles (ring, random, or a file with a `[layout]`).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=1_000_000))]
    pub agents: Option<u32>,
    /// Seed of the noise (and of the random layout).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Noise preset.
    #[arg(long, value_enum)]
    pub noise: Option<NoiseArg>,
    /// Simulated duration in seconds (a whole number of sample periods).
    #[arg(long)]
    pub duration: Option<f64>,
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
}

/// `scentswarm export`.
#[derive(Debug, Args)]
pub struct ExportArgs {
    /// File format.
    #[arg(long, value_enum)]
    pub format: ExportFormat,
    /// Output file (stdout when absent).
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
    /// Both.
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
}

/// `scentswarm validate`.
#[derive(Debug, Args)]
pub struct ValidateArgs {
    /// Scenario files to check.
    #[arg(required = true)]
    pub files: Vec<PathBuf>,
}
