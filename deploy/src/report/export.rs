//! `scentswarm export`: the fuzzy controller for MATLAB/Octave (.fis), fuzzylite
//! (.fll) or an 8-bit microcontroller (fixed-point C); or a run directory as
//! MCAP for Foxglove, Lichtblick and Rerun.

use crate::args::AndArg;
use crate::avr::write_c;
use anyhow::{Context, bail};
use clap::{Args, ValueEnum};
use scentswarm_model::VehicleParams;
use scentswarm_model::controller::fuzzy_c;
use scentswarm_model::controller::fuzzy_export::{to_fis, to_fll};
use scentswarm_model::controller::{AndMethod, ExactController, FuzzyController};
use scentswarm_records::RunDir;
use scentswarm_records::mcap::{Compression, export as export_mcap};
use std::io::Write;
use std::path::PathBuf;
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
    /// A run directory's records as MCAP (Foxglove's schemas): `RUNDIR/run.mcap`, or `--out FILE`.
    Mcap,
    /// The fixed-point controller as a complete ATmega328P program: `firmware.elf`
    /// and its simulator `scentswarm-simavr` (for `agent --avr`) in the `--out`
    /// directory, with the C sources (needs gcc-avr, avr-libc, libsimavr-dev).
    AvrFirmware,
}

/// Chunk compression of an MCAP export.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum CompressionArg {
    /// Uncompressed chunks.
    None,
    /// LZ4: files about 40% larger than zstd's, and no faster to write here
    /// (docs/measurements.md, "run.mcap").
    Lz4,
    /// Zstandard at level 1 (the default; what runs write).
    Zstd,
}

impl From<CompressionArg> for Compression {
    fn from(c: CompressionArg) -> Self {
        match c {
            CompressionArg::None => Compression::None,
            CompressionArg::Lz4 => Compression::Lz4,
            CompressionArg::Zstd => Compression::Zstd,
        }
    }
}

/// `scentswarm export`.
#[derive(Debug, Args)]
pub struct ExportArgs {
    /// File format.
    #[arg(long, value_enum)]
    pub format: ExportFormat,
    /// The run directory to export (`--format mcap` only).
    pub run_dir: Option<PathBuf>,
    /// Output file (stdout when absent); for `--format c`, the directory to write both files into (required);
    /// for `--format mcap`, the file (default RUNDIR/run.mcap).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Chunk compression (`--format mcap` only).
    #[arg(long, value_enum, default_value_t = CompressionArg::Zstd)]
    pub compression: CompressionArg,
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

/// `export --format mcap RUNDIR`.
fn mcap(a: &ExportArgs) -> anyhow::Result<ExitCode> {
    let Some(dir) = &a.run_dir else {
        bail!(
            "--format mcap exports a run directory: scentswarm export --format mcap RUNDIR [--out FILE]"
        );
    };
    let out = a.out.clone().unwrap_or_else(|| RunDir::new(dir).mcap());
    let started = std::time::Instant::now();
    let samples = export_mcap(dir, &out, a.compression.into())?;
    let bytes = std::fs::metadata(&out).map(|m| m.len()).unwrap_or(0);
    eprintln!(
        "{samples} samples, {:.1} MB, in {:.1} s",
        bytes as f64 / 1e6,
        started.elapsed().as_secs_f64()
    );
    println!("{}", out.display());
    Ok(ExitCode::SUCCESS)
}

/// `export --format avr-firmware --out DIR`.
fn avr_firmware(a: &ExportArgs) -> anyhow::Result<ExitCode> {
    let Some(dir) = &a.out else {
        bail!("--format avr-firmware builds into a directory: give it with --out DIR");
    };
    if a.and != AndArg::Prod {
        bail!(
            "--format avr-firmware implements product AND only (trilinear interpolation); got --and min"
        );
    }
    eprintln!("building the firmware with avr-gcc and its simulator with libsimavr ...");
    let fw = crate::avr::build_firmware(dir)?;
    let (text, data, bss) = fw.controller;
    eprintln!(
        "ATmega328P at 16 MHz, USART0 at {} baud 8N1: {} B of flash (of 32 768) and {} B of static RAM (of 2 048) \
         in all; the controller alone {} B of flash, {} B of RAM",
        scentswarm_model::serial::BAUD,
        fw.flash_bytes(),
        fw.ram_bytes(),
        text + data,
        data + bss
    );
    println!("{}", fw.elf.display());
    println!("{}", fw.simulator.display());
    Ok(ExitCode::SUCCESS)
}

/// Runs `export`.
pub fn run(a: &ExportArgs) -> anyhow::Result<ExitCode> {
    if a.format != ExportFormat::Mcap
        && let Some(dir) = &a.run_dir
    {
        let format = a.format.to_possible_value();
        bail!(
            "{}: only --format mcap takes a run directory (--format {} exports the fuzzy controller)",
            dir.display(),
            format.as_ref().map_or("?", |v| v.get_name())
        );
    }
    let (fuzzy, params) = controller(a.and.into());
    let text = match a.format {
        ExportFormat::Fis => to_fis(&fuzzy, params.v_max_m_s),
        ExportFormat::Fll => to_fll(&fuzzy, params.v_max_m_s),
        ExportFormat::Mcap => return mcap(a),
        ExportFormat::AvrFirmware => return avr_firmware(a),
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
