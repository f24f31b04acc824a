//! `scentswarm reproduce`: the paper's experiments over many seeds, with a
//! report that gives every metric as a mean and 95% confidence interval per
//! controller, a verdict on each of the paper's claims, and the figures.
//!
//! Runs: `single` (1000 s) and `multi` (780 s) for the exact, fuzzy, Kalman
//! and fuzzy-fixed controllers under the paper's noise and a 1 s hold, seeds
//! 1..=N. Comparisons between controllers pair runs of the same seed (same
//! start, same noise draws). By default the seeds come in rounds (100, then
//! doubling) until every claim settles or `--max-seeds` is reached; each
//! verdict is written from the seeds it settled with
//! ([`crate::report::sequential`]). `--seeds N` is a fixed-N report.

mod claims;
mod figures;

use crate::report::sequential::{Method, rounds};
use claims::Judging;

use crate::report::stats::{Estimate, estimate};
use crate::report::tables as report;
use anyhow::Context;
use clap::Args;
use scentswarm_model::controller::ControllerKind;
use scentswarm_model::noise::NoiseModel;
use scentswarm_model::scenario::{Overrides, Scenario, builtin};
use scentswarm_records::RunMetrics;
use scentswarm_records::metrics::Summary;
use scentswarm_records::{PathHistory, RunRecorder};
use scentswarm_world::Simulation;
use scentswarm_world::record::{Both, NullRecorder, Recorder};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// `scentswarm reproduce`.
#[derive(Debug, Args)]
pub struct ReproduceArgs {
    /// A fixed-N report: exactly this many seeds per scenario and controller,
    /// judged once (Student's t). Without it, seeds come in rounds until every
    /// claim settles.
    #[arg(long, value_parser = clap::value_parser!(u32).range(2..=100_000), conflicts_with_all = ["first_seeds", "max_seeds"])]
    pub seeds: Option<u32>,
    /// Seeds of the first round (the rounds then double).
    #[arg(long, default_value_t = 100, value_parser = clap::value_parser!(u32).range(2..=100_000))]
    pub first_seeds: u32,
    /// Most seeds the rounds go to; a claim still open then is undecided.
    #[arg(long, default_value_t = 6400, value_parser = clap::value_parser!(u32).range(2..=100_000))]
    pub max_seeds: u32,
    /// Directory for REPORT.md and the figures.
    #[arg(long)]
    pub out: PathBuf,
}

/// The scenarios of the paper.
const SCENARIOS: [&str; 2] = ["single", "multi"];
/// Bias angles of the stability sweep, degrees.
const BIASES_DEG: [f64; 30] = [
    0.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 70.0, 75.0, 80.0, 82.0, 84.0, 85.0, 86.0, 87.0, 88.0,
    89.0, 90.0, 91.0, 92.0, 93.0, 94.0, 95.0, 96.0, 98.0, 100.0, 105.0, 110.0, 115.0, 120.0,
];
/// Length of each bias-sweep run, seconds.
const SWEEP_DURATION_S: f64 = 20_000.0;

fn scenario(name: &str, controller: ControllerKind, seed: u64) -> anyhow::Result<Scenario> {
    let mut s = match name {
        "single" => builtin::single(),
        _ => builtin::multi(),
    };
    s.apply(&Overrides {
        controller: Some(controller),
        seed: Some(seed),
        ..Overrides::default()
    })?;
    Ok(s)
}

/// Runs scenario `s`; with `keep`, also writes its run directory there (for
/// `scentswarm view`) and returns its paths (for the figures).
fn run_one(s: &Scenario, keep: Option<&Path>) -> anyhow::Result<(RunMetrics, Option<PathHistory>)> {
    let mut sim = Simulation::new(s);
    if let Some(dir) = keep {
        let mut paths = PathHistory::new(usize::MAX);
        let mut records = RunRecorder::create(dir, s)
            .with_context(|| format!("cannot write the run directory {}", dir.display()))?;
        let m = sim.run(&mut Both(&mut paths, &mut records), &mut |_, _| {})?;
        records.finish(&m, &RunRecorder::title(s), s.goal)?;
        Ok((m, Some(paths)))
    } else {
        let m = sim.run(&mut NullRecorder as &mut dyn Recorder, &mut |_, _| {})?;
        Ok((m, None))
    }
}

/// Results of one scenario and controller, by seed.
type Runs = BTreeMap<u64, Summary>;

/// Every run's summary, seed 1's paths, and the bias sweep.
struct Results {
    seeds: u32,
    runs: BTreeMap<(&'static str, ControllerKind), Runs>,
    paths: BTreeMap<(&'static str, ControllerKind), PathHistory>,
    sweep: Vec<(f64, f64)>,
}

impl Results {
    fn values(
        &self,
        scen: &str,
        c: ControllerKind,
        f: &dyn Fn(&Summary) -> Option<f64>,
    ) -> Vec<f64> {
        self.runs
            .iter()
            .filter(|((s, k), _)| *s == scen && *k == c)
            .flat_map(|(_, r)| r.values().filter_map(f))
            .collect()
    }

    /// Per-seed differences a − b of a metric, over seeds where both have it.
    fn diffs(
        &self,
        scen: &str,
        a: ControllerKind,
        b: ControllerKind,
        f: &dyn Fn(&Summary) -> Option<f64>,
    ) -> Vec<f64> {
        let (Some(ra), Some(rb)) = (self.runs.get(&(scen, a)), self.runs.get(&(scen, b))) else {
            return Vec::new();
        };
        ra.iter()
            .filter_map(|(seed, sa)| Some(f(sa)? - f(rb.get(seed)?)?))
            .collect()
    }

    /// The mean and 95% CI of the per-seed differences a − b of a metric.
    fn paired(
        &self,
        scen: &str,
        a: ControllerKind,
        b: ControllerKind,
        f: &dyn Fn(&Summary) -> Option<f64>,
    ) -> Estimate {
        estimate(&self.diffs(scen, a, b, f))
    }

    /// These results with seeds 1..=`n` only (the runs and the sweep; the
    /// paths of seed 1 stay).
    fn upto(&self, n: u32) -> Results {
        Results {
            seeds: n.min(self.seeds),
            runs: self
                .runs
                .iter()
                .map(|(k, r)| {
                    (
                        *k,
                        r.range(..=u64::from(n))
                            .map(|(s, m)| (*s, m.clone()))
                            .collect(),
                    )
                })
                .collect(),
            paths: BTreeMap::new(),
            sweep: self.sweep.clone(),
        }
    }
}

/// Runs `reproduce`.
pub fn run(a: &ReproduceArgs) -> anyhow::Result<ExitCode> {
    std::fs::create_dir_all(&a.out)
        .with_context(|| format!("cannot create the report directory {}", a.out.display()))?;
    let (judging, plan) = match a.seeds {
        Some(n) => (
            Judging {
                method: Method::Fixed,
            },
            vec![n],
        ),
        None => (
            Judging {
                method: Method::Sequential,
            },
            rounds(a.first_seeds, a.max_seeds),
        ),
    };
    let mut results = Results {
        seeds: 0,
        runs: BTreeMap::new(),
        paths: BTreeMap::new(),
        sweep: Vec::new(),
    };
    // Each claim's seeds when it settled (the last round's when it never does).
    let mut settled: BTreeMap<String, u32> = BTreeMap::new();
    for (round, &n) in plan.iter().enumerate() {
        let from = results.seeds + 1;
        add_seeds(&mut results, &a.out, from, n, round == 0)?;
        let verdicts = claims::verdicts(&results, judging);
        for v in &verdicts {
            if v.outcome.is_decided() {
                settled.entry(v.claim.clone()).or_insert(n);
            }
        }
        let open = verdicts.iter().filter(|v| !settled.contains_key(&v.claim));
        let open: Vec<&str> = open.map(|v| v.claim.as_str()).collect();
        if judging.method == Method::Sequential {
            eprintln!(
                "{n} seeds: {}",
                if open.is_empty() {
                    "every claim settled".to_string()
                } else {
                    format!("open: {}", open.join("; "))
                }
            );
        }
        if open.is_empty() {
            break;
        }
    }
    let figures = figures::write_figures(&a.out, &results)?;
    let at = |claim: &str| results.upto(settled.get(claim).copied().unwrap_or(results.seeds));
    let (text, verdicts) = claims::report_text(&results, &at, judging, &figures);
    report::write(&a.out, "REPORT.md", &text)?;
    report::write(
        &a.out,
        "results.csv",
        &report::csv(&claims::metric_rows(&results))?,
    )?;
    report::write(
        &a.out,
        "verdicts.json",
        &(serde_json::to_string_pretty(&verdicts)? + "\n"),
    )?;
    for v in &verdicts {
        println!("{}", v.line());
    }
    println!("report: {}", a.out.join("REPORT.md").display());
    Ok(ExitCode::SUCCESS)
}

/// Runs seeds `from..=to` of every scenario and controller into `results`
/// (with `first`, the bias sweep too, and seed 1 of each kept as a run
/// directory for the view).
fn add_seeds(
    results: &mut Results,
    out: &Path,
    from: u32,
    to: u32,
    first: bool,
) -> anyhow::Result<()> {
    let mut jobs = Vec::new();
    for scen in SCENARIOS {
        for c in ControllerKind::BUILT_IN {
            for seed in u64::from(from)..=u64::from(to) {
                jobs.push(Job::Run(scen, c, seed));
            }
        }
    }
    if first {
        jobs.extend(BIASES_DEG.iter().map(|&b| Job::Bias(b)));
    }
    let runs_dir = out.join("runs");
    let done = report::run_jobs(&jobs, "runs", |job| match *job {
        Job::Run(scen, c, seed) => {
            // Seed 1 of each scenario and controller is kept as a run directory.
            let keep = (seed == 1).then(|| runs_dir.join(format!("{scen}-{}", c.name())));
            let (m, paths) = run_one(&scenario(scen, c, seed)?, keep.as_deref())?;
            Ok(Done::Run(scen, c, seed, Box::new(m.summary), paths))
        }
        Job::Bias(b) => {
            let (m, _) = run_one(&bias_scenario(b)?, None)?;
            let s = m.summary;
            Ok(Done::Bias(
                b,
                s.mean_final_distance_m / s.mean_initial_distance_m,
            ))
        }
    })?;
    for d in done {
        match d {
            Done::Run(scen, c, seed, summary, paths) => {
                results
                    .runs
                    .entry((scen, c))
                    .or_default()
                    .insert(seed, *summary);
                if let Some(p) = paths {
                    results.paths.insert((scen, c), p);
                }
            }
            Done::Bias(b, ratio) => results.sweep.push((b, ratio)),
        }
    }
    results.seeds = to;
    Ok(())
}

/// One run of the report.
enum Job {
    /// A scenario, a controller and a seed.
    Run(&'static str, ControllerKind, u64),
    /// The bias sweep at this bias, degrees.
    Bias(f64),
}

/// What a job gave.
enum Done {
    Run(
        &'static str,
        ControllerKind,
        u64,
        Box<Summary>,
        Option<PathHistory>,
    ),
    Bias(f64, f64),
}

/// The single-vehicle scenario with the exact controller, no noise and a constant goal-bearing bias.
pub fn bias_scenario(bias_deg: f64) -> anyhow::Result<Scenario> {
    let mut s = builtin::single();
    s.apply(&Overrides {
        controller: Some(ControllerKind::Exact),
        noise: Some(NoiseModel {
            goal_bias_deg: bias_deg,
            ..NoiseModel::NONE
        }),
        duration_s: Some(SWEEP_DURATION_S),
        ..Overrides::default()
    })?;
    Ok(s)
}
