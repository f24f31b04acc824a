//! `scentswarm sim`: run a scenario in process, with a progress bar, into a run directory.

use crate::ui::{progress_bar, summary_text};
use anyhow::Context;
use clap::Args;
use scentswarm_records::RunRecorder;
use scentswarm_world::Simulation;
use scentswarm_world::scenario_args::{self, ScenarioArgs};
use std::path::PathBuf;
use std::process::ExitCode;

/// `scentswarm sim`.
#[derive(Debug, Args)]
pub struct SimArgs {
    /// The scenario.
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Run directory to write (created if missing).
    #[arg(long)]
    pub out: PathBuf,
    /// Threads that sense, control and move the vehicles (default: one per
    /// core this process may use, each kept on its core). From 4 096 vehicles
    /// on the work is spread over them; the run is the same bit for bit
    /// whatever this is.
    #[arg(long, value_parser = clap::value_parser!(u16).range(1..=1024))]
    pub threads: Option<u16>,
}

/// Runs `sim`.
pub fn run(a: &SimArgs) -> anyhow::Result<ExitCode> {
    let scenario = scenario_args::resolve(&a.scenario)?;
    let pool = scentswarm_world::parallel::pool(a.threads.map_or(0, usize::from))
        .context("cannot start the simulation's threads (--threads)")?;
    let external: Vec<String> = scenario
        .vehicles
        .iter()
        .filter(|v| !v.controller.is_built_in())
        .map(|v| v.id.to_string())
        .collect();
    if !external.is_empty() {
        eprintln!(
            "vehicles {} have an external controller: in process nobody drives them, so the failsafe keeps them where they are (run the scenario with `scentswarm up` and your own agents)",
            external.join(", ")
        );
    }
    let mut recorder = RunRecorder::create(&a.out, &scenario)
        .with_context(|| format!("cannot write the run directory {}", a.out.display()))?;
    let bar = progress_bar(scenario.sample_count() + 1, "samples");
    // On a thread of the pool, so the forks of a sample are its own jobs
    // rather than jobs sent in from outside, each waited for asleep.
    let metrics = pool
        .install(|| {
            Simulation::new(&scenario).run(&mut recorder, &mut |k, _| {
                if k % 16 == 0 {
                    bar.set_position(k + 1);
                }
            })
        })
        .with_context(|| format!("writing {}", a.out.display()))?;
    bar.finish_and_clear();
    let title = RunRecorder::title(&scenario);
    recorder.finish(&metrics, &title, scenario.goal)?;
    print!("{}", summary_text(&metrics));
    println!("run directory: {}", a.out.display());
    Ok(ExitCode::SUCCESS)
}
