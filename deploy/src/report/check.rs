//! `scentswarm check RUNDIR`: judges a run directory's history (see
//! [`scentswarm_records::check`]) and exits non-zero with one line per violation.

use clap::Args;
use scentswarm_records::check::{self, Verdict};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// `scentswarm check`.
#[derive(Debug, Args)]
pub struct CheckArgs {
    /// The run directory (written by sim, up or world).
    pub rundir: PathBuf,
}

/// Runs `check`.
pub fn run(a: &CheckArgs) -> anyhow::Result<ExitCode> {
    let verdict = check::check(&a.rundir)?;
    for line in verdict.lines() {
        println!("{line}");
    }
    println!("{}", summary(&a.rundir, &verdict));
    Ok(if verdict.passed() {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}

/// One line: what was checked and how it went.
pub fn summary(dir: &Path, v: &Verdict) -> String {
    let what = format!(
        "{}: {} vehicles × {} samples, {} contact{}",
        dir.display(),
        v.vehicles,
        v.samples,
        v.contacts,
        if v.contacts == 1 { "" } else { "s" }
    );
    if v.passed() {
        format!("{what}: every check passed (samples, transitions, collisions, metrics, faults)")
    } else {
        format!(
            "{what}: {} violation{}",
            v.violations.len(),
            if v.violations.len() == 1 { "" } else { "s" }
        )
    }
}
