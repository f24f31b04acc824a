//! `scentswarm export`: the fuzzy controller for MATLAB/Octave (.fis) or fuzzylite (.fll).

use crate::cli::{ExportArgs, ExportFormat};
use anyhow::Context;
use scentswarm_common::VehicleParams;
use scentswarm_common::controller::fuzzy_export::{to_fis, to_fll};
use scentswarm_common::controller::{ExactController, FuzzyController};
use std::io::Write;
use std::process::ExitCode;

/// Runs `export`.
pub fn run(a: &ExportArgs) -> anyhow::Result<ExitCode> {
    let params = VehicleParams::default();
    let fuzzy = FuzzyController::new(&ExactController::new(params), a.and.into());
    let text = match a.format {
        ExportFormat::Fis => to_fis(&fuzzy, params.v_max_m_s),
        ExportFormat::Fll => to_fll(&fuzzy, params.v_max_m_s),
    };
    match &a.out {
        Some(path) => std::fs::write(path, text)
            .with_context(|| format!("cannot write {}", path.display()))?,
        None => std::io::stdout()
            .lock()
            .write_all(text.as_bytes())
            .context("writing to stdout")?,
    }
    Ok(ExitCode::SUCCESS)
}
