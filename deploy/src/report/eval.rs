//! `scentswarm eval`: a controller as a CSV filter, for cross-checks with other tools.
//!
//! Input (stdin): header `phi_deg,alpha_deg,r_m`, one row per evaluation; an empty
//! `r_m` means no neighbour in range. Output (stdout): `u1,u2` in m/s, shortest
//! round-trip form. A bad row stops with an error naming its line; nothing after
//! it is written.

use crate::args::AndArg;
use anyhow::{Context, bail};
use clap::{Args, ValueEnum};
use scentswarm_model::controller::fuzzy::FuzzyInputs;
use scentswarm_model::controller::{ExactController, FuzzyController};
use scentswarm_model::{NeighbourContact, VehicleParams, WheelSpeeds};
use std::io::{self, BufWriter, Read, Write};
use std::process::ExitCode;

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

/// The controller `eval` runs.
enum Evaluator {
    Exact(ExactController),
    Fuzzy(Box<FuzzyController>),
}

impl Evaluator {
    fn eval(&self, phi_deg: f64, contact: Option<(f64, f64)>) -> WheelSpeeds {
        match self {
            Evaluator::Exact(c) => c.command(
                phi_deg.to_radians(),
                contact.map(|(r, a)| NeighbourContact {
                    range_m: r,
                    bearing: a.to_radians(),
                }),
            ),
            Evaluator::Fuzzy(f) => f.evaluate(&FuzzyInputs::from_degrees(phi_deg, contact)),
        }
    }
}

fn number(field: &str, raw: &str, line: u64, name: &str) -> anyhow::Result<f64> {
    let v: f64 = raw
        .trim()
        .parse()
        .map_err(|_| anyhow::anyhow!("line {line}: {name}: '{field}' is not a number"))?;
    if !v.is_finite() {
        bail!("line {line}: {name}: must be finite, got '{field}'");
    }
    Ok(v)
}

/// Evaluates every row of `input` into `output`.
pub fn eval_csv(args: &EvalArgs, input: impl Read, output: impl Write) -> anyhow::Result<()> {
    let exact = ExactController::new(VehicleParams::default());
    let evaluator = match args.controller {
        EvalController::Exact => Evaluator::Exact(exact),
        EvalController::Fuzzy => {
            Evaluator::Fuzzy(Box::new(FuzzyController::new(&exact, args.and.into())))
        }
    };
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(true)
        .from_reader(input);
    let header = reader
        .headers()
        .context("line 1: cannot read the header")?
        .clone();
    let names: Vec<&str> = header.iter().map(str::trim).collect();
    if names != ["phi_deg", "alpha_deg", "r_m"] {
        bail!(
            "line 1: the header must be 'phi_deg,alpha_deg,r_m', got '{}'",
            names.join(",")
        );
    }
    let mut out = BufWriter::new(output);
    writeln!(out, "u1,u2")?;
    for record in reader.records() {
        let record = record.map_err(|e| {
            let line = e.position().map_or(0, |p| p.line());
            anyhow::anyhow!("line {line}: {e}")
        })?;
        let line = record.position().map_or(0, |p| p.line());
        let phi = number(&record[0], &record[0], line, "phi_deg")?;
        let r_raw = record[2].trim();
        let contact = if r_raw.is_empty() {
            None
        } else {
            let r = number(r_raw, r_raw, line, "r_m")?;
            if r <= 0.0 {
                bail!("line {line}: r_m: must be greater than 0, got {r}");
            }
            let alpha = number(&record[1], &record[1], line, "alpha_deg")?;
            Some((r, alpha))
        };
        let u = evaluator.eval(phi, contact);
        writeln!(out, "{},{}", u.left, u.right)?;
    }
    out.flush()?;
    Ok(())
}

/// Runs `eval` on stdin and stdout.
pub fn run(a: &EvalArgs) -> anyhow::Result<ExitCode> {
    eval_csv(a, io::stdin().lock(), io::stdout().lock())?;
    Ok(ExitCode::SUCCESS)
}
