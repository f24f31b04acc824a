//! Turning `--scenario` and its override flags into a validated scenario.

use crate::cli::{NoiseArg, ScenarioArgs, ValidateArgs};
use anyhow::{Context, bail};
use scentswarm_common::noise::NoiseModel;
use scentswarm_common::scenario::{Overrides, Scenario, builtin, file};
use std::path::Path;
use std::process::ExitCode;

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
