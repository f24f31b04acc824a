//! `scentswarm export`: the fuzzy controller for MATLAB/Octave (.fis), fuzzylite
//! (.fll) or an 8-bit microcontroller (fixed-point C).

use crate::args::AndArg;
use anyhow::{Context, bail};
use clap::{Args, ValueEnum};
use scentswarm_common::VehicleParams;
use scentswarm_common::controller::fuzzy_c::{self, CExport};
use scentswarm_common::controller::fuzzy_export::{to_fis, to_fll};
use scentswarm_common::controller::{AndMethod, ExactController, FuzzyController};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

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

/// The fuzzy controller with the default parameters and the given AND.
fn controller(and: AndMethod) -> (FuzzyController, VehicleParams) {
    let params = VehicleParams::default();
    (
        FuzzyController::new(&ExactController::new(params), and),
        params,
    )
}

/// The default controller as fixed-point C.
pub fn c_export() -> anyhow::Result<CExport> {
    let (fuzzy, params) = controller(AndMethod::Prod);
    Ok(fuzzy_c::to_c(&fuzzy, params.v_max_m_s)?)
}

/// Writes the C header and source into `dir` (created if missing); returns their paths.
pub fn write_c(c: &CExport, dir: &Path) -> anyhow::Result<[PathBuf; 2]> {
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create the directory {}", dir.display()))?;
    let header = dir.join(fuzzy_c::HEADER_FILE);
    let source = dir.join(fuzzy_c::SOURCE_FILE);
    for (path, text) in [(&header, &c.header), (&source, &c.source)] {
        std::fs::write(path, text).with_context(|| format!("cannot write {}", path.display()))?;
    }
    Ok([header, source])
}

/// Runs `export`.
pub fn run(a: &ExportArgs) -> anyhow::Result<ExitCode> {
    let (fuzzy, params) = controller(a.and.into());
    let text = match a.format {
        ExportFormat::Fis => to_fis(&fuzzy, params.v_max_m_s),
        ExportFormat::Fll => to_fll(&fuzzy, params.v_max_m_s),
        ExportFormat::C => {
            let Some(dir) = &a.out else {
                bail!("--format c writes two files: give the directory with --out DIR");
            };
            let c = fuzzy_c::to_c(&fuzzy, params.v_max_m_s)?;
            for path in write_c(&c, dir)? {
                println!("{}", path.display());
            }
            return Ok(ExitCode::SUCCESS);
        }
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
