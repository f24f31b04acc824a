//! `scentswarm sweep loss`: the swarm against packet loss, in process (the same
//! faults as a distributed run, model.md §6). For each controller, loss model
//! (independent, or Gilbert–Elliott bursts with the same long-run loss) and loss
//! level, runs the scenario over N seeds with that loss on both directions of
//! every vehicle and reports success rate (model.md §4), collisions, minimum
//! separation, final distance and time to 2 m: a table (`SWEEP.md`, `sweep.csv`)
//! and plots.

use crate::report::stats::mean;
use crate::report::tables::{self as report, Row, csv, markdown, run_jobs};
use anyhow::{Context, bail};
use clap::{Args, Subcommand};
use scentswarm_model::controller::ControllerKind;
use scentswarm_model::faults::FaultSpec;
use scentswarm_model::scenario::{FailsafePolicy, Overrides, Scenario};
use scentswarm_records::metrics::Summary;
use scentswarm_records::pictures::{Chart, Mark, Series, write_chart};
use scentswarm_world::Simulation;
use scentswarm_world::record::NullRecorder;
use scentswarm_world::scenario_args::load;
use serde::Serialize;
use std::path::PathBuf;
use std::process::ExitCode;

/// One run of the sweep: controller, failsafe, loss model, loss level, seed offset.
type Job = (ControllerKind, FailsafePolicy, BurstArg, f64, u64);

/// `max_hold_samples` of the clearance failsafe when the scenario does not use it.
const DEFAULT_MAX_HOLD_SAMPLES: u32 = 10;

/// Mean length of a bad burst, in messages, of the `--burst on` model (1/r).
const BURST_MEAN_LENGTH: f64 = 4.0;

/// `scentswarm sweep`.
#[derive(Debug, Args)]
pub struct SweepArgs {
    /// What to sweep.
    #[command(subcommand)]
    pub what: SweepKind,
}

/// Sweeps.
#[derive(Debug, Subcommand)]
pub enum SweepKind {
    /// Packet loss on both directions of every vehicle.
    Loss(LossArgs),
}

/// `scentswarm sweep loss`.
#[derive(Debug, Args)]
pub struct LossArgs {
    /// A built-in scenario or a scenario file (its own faults are replaced).
    #[arg(long, default_value = "multi")]
    pub scenario: String,
    /// Controllers to compare.
    #[arg(long, value_enum, value_delimiter = ',', default_value = "exact,fuzzy")]
    pub controller: Vec<ControllerKind>,
    /// Loss levels (long-run share of messages lost, each direction).
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "0,0.1,0.2,0.3,0.4,0.5,0.6"
    )]
    pub levels: Vec<f64>,
    /// Loss models: off = independent loss, on = Gilbert–Elliott bursts (mean burst 4 messages) with the same long-run loss.
    #[arg(long, value_delimiter = ',', default_value = "off,on")]
    pub burst: Vec<BurstArg>,
    /// Seeds per point (the scenario's seed plus 0..N).
    #[arg(long, default_value_t = 20, value_parser = clap::value_parser!(u64).range(1..=10_000))]
    pub seeds: u64,
    /// Samples without a command before the world stops a vehicle (default: the scenario's, 3).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=1000))]
    pub cmd_timeout: Option<u32>,
    /// Failsafes to compare: `hold-then-stop` (model.md §5: hold, stop after
    /// --cmd-timeout) and `clearance` (hold only as far as the vehicle's own
    /// range measurement leaves room; stop after --max-hold).
    #[arg(
        long,
        value_enum,
        value_delimiter = ',',
        default_value = "hold-then-stop,clearance"
    )]
    pub failsafe: Vec<FailsafeArg>,
    /// Samples without a command before the clearance failsafe stops a vehicle
    /// (default: the scenario's, 10).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=1000))]
    pub max_hold: Option<u32>,
    /// Output directory.
    #[arg(long)]
    pub out: PathBuf,
}

/// A failsafe policy.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum FailsafeArg {
    /// Spec §5: hold the last command, stop after --cmd-timeout samples.
    HoldThenStop,
    /// Hold only as far as the vehicle's range sensor leaves room.
    Clearance,
}

/// Loss model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum BurstArg {
    /// Independent loss.
    Off,
    /// Gilbert–Elliott bursts.
    On,
}

/// One point of the sweep (a controller, loss model and loss level), over its seeds.
#[derive(Debug, Clone)]
struct LossPoint {
    controller: ControllerKind,
    failsafe: FailsafePolicy,
    burst: BurstArg,
    level: f64,
    runs: Vec<Summary>,
}

impl LossPoint {
    fn success_rate(&self) -> f64 {
        100.0 * self.runs.iter().filter(|s| s.success).count() as f64 / self.runs.len() as f64
    }
    fn min_separation(&self) -> f64 {
        self.runs
            .iter()
            .filter_map(|s| s.min_separation_m)
            .fold(f64::INFINITY, f64::min)
    }
    fn mean_final(&self) -> f64 {
        mean(
            &self
                .runs
                .iter()
                .map(|s| s.mean_final_distance_m)
                .collect::<Vec<_>>(),
        )
    }
    fn row(&self) -> SweepRow {
        let t: Vec<f64> = self
            .runs
            .iter()
            .filter_map(|s| s.mean_time_to_2m_s)
            .collect();
        SweepRow {
            controller: self.controller.name(),
            failsafe: self.failsafe.name(),
            loss_model: burst_name(self.burst),
            loss: self.level,
            success_pct: self.success_rate(),
            collisions: self.runs.iter().map(|s| s.collisions).sum(),
            min_separation_m: self.min_separation(),
            mean_final_distance_m: self.mean_final(),
            max_final_distance_m: self
                .runs
                .iter()
                .map(|s| s.max_final_distance_m)
                .fold(0.0, f64::max),
            time_to_2m_s: (!t.is_empty()).then(|| mean(&t)),
            stale_stops: mean(
                &self
                    .runs
                    .iter()
                    .map(|s| s.stale_stops as f64)
                    .collect::<Vec<_>>(),
            ),
        }
    }
}

/// One line of the sweep's table (`sweep.csv` and `SWEEP.md`).
#[derive(Debug, Clone, Serialize)]
struct SweepRow {
    controller: &'static str,
    failsafe: &'static str,
    loss_model: &'static str,
    loss: f64,
    success_pct: f64,
    collisions: usize,
    min_separation_m: f64,
    mean_final_distance_m: f64,
    max_final_distance_m: f64,
    time_to_2m_s: Option<f64>,
    stale_stops: f64,
}

impl Row for SweepRow {
    const TITLES: &'static [&'static str] = &[
        "controller",
        "failsafe",
        "loss model",
        "loss",
        "success",
        "collisions",
        "min separation (m)",
        "final distance mean / max (m)",
        "time to 2 m (s)",
        "stale stops per run",
    ];
    fn cells(&self) -> Vec<String> {
        vec![
            self.controller.to_string(),
            self.failsafe.to_string(),
            self.loss_model.to_string(),
            format!("{:.0}%", 100.0 * self.loss),
            format!("{:.0}%", self.success_pct),
            self.collisions.to_string(),
            format!("{:.2}", self.min_separation_m),
            format!(
                "{:.2} / {:.2}",
                self.mean_final_distance_m, self.max_final_distance_m
            ),
            self.time_to_2m_s
                .map_or("—".to_string(), |t| format!("{t:.0}")),
            format!("{:.1}", self.stale_stops),
        ]
    }
}

fn fault(burst: BurstArg, level: f64) -> anyhow::Result<Vec<FaultSpec>> {
    if level == 0.0 {
        return Ok(Vec::new());
    }
    let f = match burst {
        BurstArg::Off => FaultSpec::loss(level),
        BurstArg::On => FaultSpec::burst_with_mean(level, 1.0 / BURST_MEAN_LENGTH),
    };
    Ok(vec![
        f.map_err(|e| anyhow::anyhow!("loss level {level}: {e}"))?,
    ])
}

fn scenario_for(base: &Scenario, (c, failsafe, burst, level, k): Job) -> anyhow::Result<Scenario> {
    let mut s = base.clone();
    s.failsafe = failsafe;
    s.apply(&Overrides {
        controller: Some(c),
        seed: Some(base.seed.wrapping_add(k)),
        ..Overrides::default()
    })?;
    s.faults = fault(burst, level)?;
    Ok(s)
}

fn burst_name(b: BurstArg) -> &'static str {
    match b {
        BurstArg::Off => "independent",
        BurstArg::On => "burst",
    }
}

/// Runs `sweep`.
pub fn run(a: &SweepArgs) -> anyhow::Result<ExitCode> {
    let SweepKind::Loss(a) = &a.what;
    for &l in &a.levels {
        if !(0.0..1.0).contains(&l) {
            bail!("--levels: each level must be in [0, 1), got {l}");
        }
    }
    let mut base = load(&a.scenario)?;
    if let Some(t) = a.cmd_timeout {
        base.cmd_timeout_samples = t;
    }
    let max_hold_samples = match (a.max_hold, base.failsafe) {
        (Some(n), _) => n,
        (None, FailsafePolicy::Clearance { max_hold_samples }) => max_hold_samples,
        (None, FailsafePolicy::HoldThenStop) => DEFAULT_MAX_HOLD_SAMPLES,
    };
    std::fs::create_dir_all(&a.out)
        .with_context(|| format!("cannot create the directory {}", a.out.display()))?;
    let mut jobs: Vec<Job> = Vec::new();
    for &c in &a.controller {
        for &f in &a.failsafe {
            let f = match f {
                FailsafeArg::HoldThenStop => FailsafePolicy::HoldThenStop,
                FailsafeArg::Clearance => FailsafePolicy::Clearance { max_hold_samples },
            };
            for &b in &a.burst {
                for &l in &a.levels {
                    for k in 0..a.seeds {
                        jobs.push((c, f, b, l, k));
                    }
                }
            }
        }
    }
    let summaries = run_jobs(&jobs, "runs", |&job| {
        let s = scenario_for(&base, job)?;
        let m = Simulation::new(&s)
            .run(&mut NullRecorder, &mut |_, _| {})
            .context("in-process run")?;
        Ok(m.summary)
    })?;
    let points: Vec<LossPoint> = jobs
        .chunks(a.seeds as usize)
        .zip(summaries.chunks(a.seeds as usize))
        .map(|(j, runs)| LossPoint {
            controller: j[0].0,
            failsafe: j[0].1,
            burst: j[0].2,
            level: j[0].3,
            runs: runs.to_vec(),
        })
        .collect();
    let rows: Vec<SweepRow> = points.iter().map(LossPoint::row).collect();
    let md = format!(
        "# Loss sweep: `{}`, {} seeds per point\n\nLoss on both directions of every vehicle; burst = Gilbert–Elliott with mean bad burst {BURST_MEAN_LENGTH} messages and the same long-run loss. Success as model.md §4 defines it (no collision, mean final distance ≤ 25% of the mean initial distance). Min separation: least over the seeds. Final distance: mean over seeds of the mean, and the largest. Time to 2 m: mean over seeds of the mean over the vehicles that got there.\n\n{}",
        base.name,
        a.seeds,
        markdown(&rows)
    );
    report::write(&a.out, "SWEEP.md", &md)?;
    report::write(&a.out, "sweep.csv", &csv(&rows)?)?;
    write_plots(a, &points)?;
    print!("{md}");
    println!(
        "\nwritten: {}/SWEEP.md, sweep.csv, sweep_*.svg/png",
        a.out.display()
    );
    Ok(ExitCode::SUCCESS)
}

/// The sweep's charts: success, final distance and minimum separation against loss.
fn write_plots(a: &LossArgs, points: &[LossPoint]) -> anyhow::Result<()> {
    let palette = |c: ControllerKind, b: BurstArg| {
        use plotters::style::RGBColor;
        match (c, b) {
            (ControllerKind::Exact, BurstArg::Off) => RGBColor(200, 40, 40),
            (ControllerKind::Exact, BurstArg::On) => RGBColor(240, 140, 120),
            (ControllerKind::Fuzzy, BurstArg::Off) => RGBColor(30, 90, 200),
            (ControllerKind::Fuzzy, BurstArg::On) => RGBColor(120, 170, 240),
            (ControllerKind::Kalman, BurstArg::Off) => RGBColor(30, 150, 60),
            (ControllerKind::Kalman, BurstArg::On) => RGBColor(130, 200, 140),
            (ControllerKind::FuzzyFixed, BurstArg::Off) => RGBColor(130, 50, 170),
            (ControllerKind::FuzzyFixed, BurstArg::On) => RGBColor(190, 140, 220),
            (ControllerKind::External, _) => RGBColor(120, 120, 120),
        }
    };
    for (name, title, y, f) in [
        (
            "sweep_success",
            "success rate against loss",
            "success (%)",
            LossPoint::success_rate as fn(&LossPoint) -> f64,
        ),
        (
            "sweep_final_distance",
            "mean final distance against loss",
            "mean final distance (m)",
            LossPoint::mean_final,
        ),
        (
            "sweep_min_separation",
            "minimum separation against loss",
            "min separation (m)",
            LossPoint::min_separation,
        ),
    ] {
        let mut chart = Chart::new(title, "loss per message, each direction (%)", y);
        let mut lines: Vec<(ControllerKind, FailsafePolicy, BurstArg)> = Vec::new();
        for p in points {
            if !lines.contains(&(p.controller, p.failsafe, p.burst)) {
                lines.push((p.controller, p.failsafe, p.burst));
            }
        }
        for (c, failsafe, b) in lines {
            let pts: Vec<(f64, f64)> = points
                .iter()
                .filter(|p| p.controller == c && p.burst == b && p.failsafe == failsafe)
                .map(|p| (100.0 * p.level, f(p)))
                .collect();
            // The clearance failsafe's lines are darker, with bigger dots.
            let (color, dot) = match failsafe {
                FailsafePolicy::HoldThenStop => (palette(c, b), 3),
                FailsafePolicy::Clearance { .. } => {
                    let plotters::style::RGBColor(r, g, bl) = palette(c, b);
                    (plotters::style::RGBColor(r / 2, g / 2, bl / 2), 5)
                }
            };
            chart.series.push(Series {
                label: Some(format!("{c}, {}, {}", burst_name(b), failsafe.name())),
                points: pts.clone(),
                color,
                mark: Mark::Line,
            });
            chart.series.push(Series {
                label: None,
                points: pts,
                color,
                mark: Mark::Dot(dot),
            });
        }
        chart.fit();
        write_chart(&a.out.join(name), &chart)?;
    }
    Ok(())
}
