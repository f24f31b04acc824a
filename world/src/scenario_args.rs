//! The scenario flags shared by `scentswarm sim`, `scentswarm up` and `world`,
//! and turning them into a validated scenario.

use anyhow::{Context, bail};
use clap::{Args, ValueEnum};
use scentswarm_model::controller::ControllerKind;
use scentswarm_model::noise::NoiseModel;
use scentswarm_model::scenario::{Overrides, Scenario, builtin, file};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Which controller (for flags).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ControllerArg {
    /// Exact potential field (paper §3).
    Exact,
    /// 75-rule Sugeno fuzzy (paper §4).
    Fuzzy,
    /// Exact law on an EKF estimate (paper §7).
    Kalman,
    /// The fuzzy controller as the exported 8-bit C computes it (inputs
    /// quantised to bytes, whole mm/s out): the twin of a vehicle on a chip.
    FuzzyFixed,
}

impl From<ControllerArg> for ControllerKind {
    fn from(c: ControllerArg) -> Self {
        match c {
            ControllerArg::Exact => ControllerKind::Exact,
            ControllerArg::Fuzzy => ControllerKind::Fuzzy,
            ControllerArg::Kalman => ControllerKind::Kalman,
            ControllerArg::FuzzyFixed => ControllerKind::FuzzyFixed,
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
    #[arg(long, allow_negative_numbers = true)]
    pub duration: Option<f64>,
}

/// Files for `scentswarm validate`.
#[derive(Debug, Args)]
pub struct ValidateArgs {
    /// Scenario files to check.
    #[arg(required = true)]
    pub files: Vec<PathBuf>,
}

/// A built-in name, or else a file path.
pub fn load(name_or_path: &str) -> anyhow::Result<Scenario> {
    if let Some(s) = builtin::by_name(name_or_path) {
        return Ok(s?);
    }
    let path = Path::new(name_or_path);
    if !path.exists() {
        bail!(
            "--scenario '{name_or_path}': no such built-in scenario ({}) and no such file",
            builtin::NAMES.join(", ")
        );
    }
    Ok(file::load(path)?)
}

/// The scenario the flags describe.
pub fn resolve(a: &ScenarioArgs) -> anyhow::Result<Scenario> {
    let mut s = load(&a.scenario)?;
    let overrides = Overrides {
        controller: a.controller.map(Into::into),
        agents: a.agents,
        seed: a.seed,
        noise: a.noise.map(|n| match n {
            NoiseArg::Paper => NoiseModel::PAPER,
            NoiseArg::None => NoiseModel::NONE,
        }),
        duration_s: a.duration,
    };
    s.apply(&overrides)
        .with_context(|| format!("scenario '{}'", s.name))?;
    Ok(s)
}

/// `scentswarm validate FILE…`: exit 0 when every file is valid.
pub fn validate(a: &ValidateArgs) -> anyhow::Result<ExitCode> {
    let mut bad = 0;
    for f in &a.files {
        match file::load(f) {
            Ok(s) => println!(
                "{}: ok: '{}', {} vehicles, {} samples of {} s, seed {}",
                f.display(),
                s.name,
                s.vehicles.len(),
                s.sample_count(),
                s.sample_period_s,
                s.seed
            ),
            Err(e) => {
                eprintln!("{e}");
                bad += 1;
            }
        }
    }
    Ok(if bad == 0 {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}
