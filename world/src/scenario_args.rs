//! The scenario flags shared by `scentswarm sim`, `scentswarm up` and `world`,
//! and turning them into a validated scenario.

use anyhow::{Context, bail};
use clap::{Args, ValueEnum};
use scentswarm_model::controller::ControllerKind;
use scentswarm_model::noise::NoiseModel;
use scentswarm_model::scenario::{Overrides, Scenario, ScenarioError, builtin, file};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Noise presets.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum NoiseArg {
    /// Uniform ±90° on the goal bearing, ±9° on the neighbour bearing, ±0.4 m on range.
    Paper,
    /// Ground-truth measurements.
    None,
}

/// Picks a scenario and adjusts it: the flags `sim`, `up` and `world` share,
/// parsed and rendered here (the one place that spells them).
#[derive(Debug, Clone, PartialEq, Args)]
pub struct ScenarioArgs {
    /// A built-in scenario (single, multi, ring, random) or a scenario TOML file.
    #[arg(long, default_value = "multi")]
    pub scenario: String,
    /// Run every vehicle with this controller.
    #[arg(long, value_enum)]
    pub controller: Option<ControllerKind>,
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

impl ScenarioArgs {
    /// Just a scenario: a built-in name or a file, unchanged.
    pub fn named(scenario: impl Into<String>) -> Self {
        Self {
            scenario: scenario.into(),
            controller: None,
            agents: None,
            seed: None,
            noise: None,
            duration: None,
        }
    }

    /// The flags that parse back into these arguments.
    pub fn to_args(&self) -> Vec<String> {
        let mut v = vec!["--scenario".to_string(), self.scenario.clone()];
        if let Some(c) = self.controller {
            v.extend(["--controller".into(), c.name().into()]);
        }
        if let Some(n) = self.agents {
            v.extend(["--agents".into(), n.to_string()]);
        }
        if let Some(s) = self.seed {
            v.extend(["--seed".into(), s.to_string()]);
        }
        if let Some(n) = self.noise {
            v.extend(["--noise".into(), value_name(n)]);
        }
        if let Some(d) = self.duration {
            v.extend(["--duration".into(), d.to_string()]);
        }
        v
    }

    /// Where the number of vehicles came from, as an error names it.
    pub fn vehicles_source(&self) -> &'static str {
        if self.agents.is_some() {
            "--agents"
        } else {
            "the scenario's vehicles"
        }
    }
}

/// How the command line spells `v`.
pub fn value_name(v: impl ValueEnum) -> String {
    v.to_possible_value()
        .map(|p| p.get_name().to_string())
        .unwrap_or_default()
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
    adjust(load(&a.scenario)?, a)
}

/// Scenario `s` with the flags' changes (all but `--scenario`), checked
/// together; an error names the flag as the user typed it.
pub fn adjust(mut s: Scenario, a: &ScenarioArgs) -> anyhow::Result<Scenario> {
    let overrides = Overrides {
        controller: a.controller,
        agents: a.agents,
        seed: a.seed,
        noise: a.noise.map(|n| match n {
            NoiseArg::Paper => NoiseModel::PAPER,
            NoiseArg::None => NoiseModel::NONE,
        }),
        duration_s: a.duration,
    };
    s.apply(&overrides)
        .map_err(|e| match e {
            // The flag that set the field, as the user typed it.
            ScenarioError::Override { field, message } => ScenarioError::Override {
                field: match field.as_str() {
                    "agents" => "--agents".into(),
                    "duration_s" => "--duration".into(),
                    "controller" => "--controller".into(),
                    "seed" => "--seed".into(),
                    "noise" => "--noise".into(),
                    _ => field,
                },
                message,
            },
            other => other,
        })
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
