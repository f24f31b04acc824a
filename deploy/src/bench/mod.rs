//! `scentswarm bench`: figures for the controllers and the in-process simulation.
//!
//! Controllers: nanoseconds per evaluation over 4096 pre-drawn random inputs,
//! the median of 7 rounds. Simulation: vehicle-samples per second of the
//! `random` scenario on one thread, for each swarm size: samples 6 to 5 + `--samples`
//! of fresh runs, repeated until at least two million vehicle-samples are timed.

pub mod agent;
pub mod distributed;
pub mod floor;
pub mod hosts;
pub mod mcap;
pub mod scale;

use anyhow::Context;
use clap::{Args, ValueEnum};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use scentswarm_model::controller::fuzzy::FuzzyInputs;
use scentswarm_model::controller::{
    AndMethod, ControlLaw, ControllerKind, FuzzyController, KalmanConfig,
};
use scentswarm_model::scenario::{Overrides, Scenario, builtin};
use scentswarm_model::{Measurement, NeighbourContact, Pose, VehicleParams};
use scentswarm_world::Simulation;
use scentswarm_world::record::NullRecorder;
use std::hint::black_box;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

/// What to benchmark.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum BenchTarget {
    /// Nanoseconds per controller evaluation.
    Controllers,
    /// Vehicle-samples per second of the in-process simulation, against N.
    Sim,
    /// The world and agent processes over Zenoh against a bare Zenoh echo.
    Distributed,
    /// The world's lockstep ticks/s without and with a `scentswarm view` attached (--agents, default 100).
    View,
    /// The world's lockstep tick under a flood of commands on one vehicle's key (--flood-rate).
    Flood,
    /// Writing the records: a 1 000-vehicle (--agents), 600-sample `sim` with none, with all but run.mcap, and with run.mcap under each compression.
    Mcap,
    /// Lockstep ticks/s over 1, 2 and 3 host containers against one machine (--agents, default 30,150; --ticks, at least 1000; needs Docker and --image).
    Hosts,
    /// Realtime `up` runs of thousands of agent processes, one size after another (--agents, default 1000,2000,5000,10000; --samples, the simulated seconds of each, default 120): start → all joined, memory, CPU per sample, stale stops, check.
    Scale,
    /// The fixed-point C controller on a simulated ATmega328P (needs gcc-avr, avr-libc, libsimavr-dev).
    Avr,
    /// Controllers and simulation (not distributed, not AVR).
    All,
}

/// `scentswarm bench`.
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// What to measure.
    #[arg(value_enum, default_value_t = BenchTarget::All)]
    pub target: BenchTarget,
    /// Swarm sizes for the simulation benchmark.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "10,100,1000,10000,100000"
    )]
    pub agents: Vec<u32>,
    /// `sim`: samples timed per run (after 5 warm-up samples, default 40); runs
    /// repeat (at least 5 times) until 2 million vehicle-samples are timed, and
    /// the median run counts. `mcap`: the run's samples (default 600).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    pub samples: Option<u64>,
    /// Controller of the simulated vehicles.
    #[arg(long, value_enum, default_value_t = ControllerKind::Fuzzy)]
    pub controller: ControllerKind,
    /// Ticks per swarm size for `distributed` (after 10 warm-up ticks).
    #[arg(long, default_value_t = 200, value_parser = clap::value_parser!(u32).range(10..=100_000))]
    pub ticks: u32,
    /// Messages per second of the `flood` benchmark.
    #[arg(long, default_value_t = 10_000, value_parser = clap::value_parser!(u32).range(1..=1_000_000))]
    pub flood_rate: u32,
    /// With `distributed`: the swarm with ROS 2 off, on, and on with a
    /// recorder of every topic, in turn, at one N (default 100), instead of the table.
    #[arg(long)]
    pub ros2: bool,
    /// Random inputs for `avr`, beside the 75 grid points and the 256 range bytes.
    #[arg(long, default_value_t = 4000, value_parser = clap::value_parser!(u64).range(1..=1_000_000))]
    pub avr_inputs: u64,
    /// Seed of `avr`'s random inputs.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// `distributed`: also time the Python agent (agent/python) at N = 10 and
    /// 100 against the Rust agents, run by this Python interpreter.
    #[arg(long)]
    pub python: Option<PathBuf>,
    /// `distributed`: also time ten agents whose controller runs on a simulated
    /// ATmega328P (`agent --avr`) against ten Rust agents on its twin
    /// (needs gcc-avr, avr-libc, libsimavr-dev).
    #[arg(long)]
    pub avr: bool,
    /// `distributed`: print one JSON object per size (agents, ticks/s, p50 and
    /// p99 of the protocol, the bare echo and the raw-socket floor, agent PSS)
    /// instead of the table; the Python and chip lines are left out.
    #[arg(long)]
    pub json: bool,
    /// `hosts`: the image of deploy/container/build.sh.
    #[arg(long, default_value = "scentswarm:latest")]
    pub image: String,
    /// Directory that keeps `avr`'s artefacts (C files, firmware, inputs, outputs, report.json) or `scale`'s run directories and `up` logs; a temporary one otherwise.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

const INPUTS: usize = 4096;
/// Samples run before timing starts (the first sample checks every pair within range).
const WARM_UP_SAMPLES: u32 = 5;
/// Least work timed per swarm size.
const MIN_VEHICLE_SAMPLES: f64 = 2e6;

/// Fewest runs `bench sim` takes the median of, per swarm size and thread count.
const MIN_RUNS: usize = 5;

fn median(mut xs: Vec<f64>) -> f64 {
    xs.sort_by(f64::total_cmp);
    xs[xs.len() / 2]
}

/// Median nanoseconds per call of `f` over the inputs.
fn time_per_call<T>(inputs: &[T], mut f: impl FnMut(&T) -> f64) -> f64 {
    // Enough repetitions for about 50 ms a round.
    let mut reps = 1;
    loop {
        let start = Instant::now();
        for _ in 0..reps {
            for x in inputs {
                black_box(f(black_box(x)));
            }
        }
        if start.elapsed().as_secs_f64() > 0.05 {
            break;
        }
        reps *= 2;
    }
    let rounds = (0..7)
        .map(|_| {
            let start = Instant::now();
            for _ in 0..reps {
                for x in inputs {
                    black_box(f(black_box(x)));
                }
            }
            start.elapsed().as_secs_f64() * 1e9 / (reps * inputs.len()) as f64
        })
        .collect();
    median(rounds)
}

fn bench_controllers() {
    let mut rng = ChaCha8Rng::seed_from_u64(42);
    let fuzzy_inputs: Vec<FuzzyInputs> = (0..INPUTS)
        .map(|_| FuzzyInputs {
            goal_bearing_deg: 360.0 * rng.random::<f64>(),
            neighbour_bearing_deg: 360.0 * rng.random::<f64>(),
            neighbour_range_m: 1.5 + 8.5 * rng.random::<f64>(),
        })
        .collect();
    let measurements: Vec<Measurement> = fuzzy_inputs
        .iter()
        .map(|x| Measurement {
            goal_bearing: x.goal_bearing_deg.to_radians(),
            contact: Some(NeighbourContact {
                range_m: x.neighbour_range_m,
                bearing: x.neighbour_bearing_deg.to_radians(),
            }),
        })
        .collect();
    let params = VehicleParams::default();
    let law = ControlLaw::new(params, AndMethod::Prod, KalmanConfig::default(), 1.0);
    let fuzzy = law.fuzzy().clone();
    let fuzzy_min = FuzzyController::new(law.exact(), AndMethod::Min);
    let sum = |w: scentswarm_model::WheelSpeeds| w.left + w.right;

    println!("controller evaluation (ns per call, median of 7 rounds over {INPUTS} random inputs)");
    let fast = time_per_call(&fuzzy_inputs, |x| sum(fuzzy.evaluate_fast(x)));
    println!("  fuzzy, fast path (trilinear)       {fast:8.1} ns   target ≤ 20 ns");
    let rules = time_per_call(&fuzzy_inputs, |x| sum(fuzzy.evaluate_rules(x)));
    println!("  fuzzy, 75 rules, product AND       {rules:8.1} ns   target ≤ 1000 ns");
    let rules_min = time_per_call(&fuzzy_inputs, |x| sum(fuzzy_min.evaluate_rules(x)));
    println!("  fuzzy, 75 rules, min AND           {rules_min:8.1} ns");
    let via_measurement = time_per_call(&measurements, |m| sum(fuzzy.command(m)));
    println!("  fuzzy, from a measurement (radians){via_measurement:8.1} ns");
    let exact = time_per_call(&measurements, |m| {
        sum(law.exact().command(m.goal_bearing, m.contact))
    });
    println!("  exact                              {exact:8.1} ns");
    let pose = Pose {
        x_c: -20.0,
        y_c: -20.0,
        theta: 0.0,
    };
    if let Some(mut ekf) = law.spawn(ControllerKind::Kalman, pose) {
        let kalman = time_per_call(&measurements, |m| sum(law.command(&mut ekf, m)));
        println!("  kalman (EKF update + predict)      {kalman:8.1} ns");
    }
}

/// Nanoseconds per vehicle-sample of one fresh in-process run of `s` over a
/// window of `samples` samples, on the threads of the current pool.
fn time_sim(s: &Scenario, samples: u64) -> std::io::Result<f64> {
    let mut sim = Simulation::new(s);
    let mut rec = NullRecorder;
    for _ in 0..WARM_UP_SAMPLES {
        sim.step(&mut rec)?;
    }
    let start = Instant::now();
    for _ in 0..samples {
        sim.step(&mut rec)?;
    }
    Ok(start.elapsed().as_secs_f64() * 1e9 / (s.vehicles.len() as f64 * samples as f64))
}

/// [`time_sim`] on one thread and on `cores`, the two taking turns run by
/// run (at least [`MIN_RUNS`] each, and until enough work is timed): the
/// median of each, so a stretch in which another process on this machine
/// slows everything weighs on both sides of the speed-up alike.
fn time_sim_both(s: &Scenario, samples: u64, cores: usize) -> anyhow::Result<(f64, f64)> {
    let (one_pool, all_pool) = (
        scentswarm_world::parallel::pool(1)?,
        scentswarm_world::parallel::pool(cores)?,
    );
    let work = s.vehicles.len() as f64 * samples as f64;
    let (mut one, mut all) = (Vec::new(), Vec::new());
    while one.len() < MIN_RUNS || work * (one.len() as f64) < MIN_VEHICLE_SAMPLES {
        one.push(one_pool.install(|| time_sim(s, samples))?);
        all.push(all_pool.install(|| time_sim(s, samples))?);
    }
    Ok((median(one), median(all)))
}

fn bench_sim(a: &BenchArgs) -> anyhow::Result<()> {
    let samples = a.samples.unwrap_or(40);
    let cores = std::thread::available_parallelism().map_or(1, std::num::NonZero::get);
    println!(
        "\nin-process simulation, random scenario, {} controller, paper noise; one thread, and {cores} (spread from {} vehicles on); medians of at least {MIN_RUNS} runs each, taking turns",
        a.controller,
        scentswarm_world::parallel::SPREAD_FROM_VEHICLES
    );
    println!(
        "  {:>8}  {:>17}  {:>17}  {:>10}  {:>12}  {:>9}",
        "N",
        "vehicle-samples/s",
        "ns/vehicle-sample",
        "ms/sample",
        format!("ns, {cores} thr."),
        "speed-up"
    );
    let mut per_n = Vec::new();
    for &n in &a.agents {
        let mut s =
            builtin::random(n).with_context(|| format!("random scenario with {n} vehicles"))?;
        s.apply(&Overrides {
            controller: Some(a.controller),
            ..Overrides::default()
        })?;
        let (one, all) = time_sim_both(&s, samples, cores)?;
        println!(
            "  {:>8}  {:>17.3e}  {:>17.1}  {:>10.3}  {:>12.1}  {:>8.2}×",
            n,
            1e9 / one,
            one,
            one * f64::from(n) / 1e6,
            all,
            one / all
        );
        per_n.push((n, one));
    }
    let cost = |n: u32| per_n.iter().find(|p| p.0 == n).map(|p| p.1);
    if let (Some(k), Some(big)) = (cost(1000), cost(100_000)) {
        println!(
            "  one thread, cost at N = 100 000 ÷ cost at N = 1 000: {:.2} (target ≤ 1.3)",
            big / k
        );
    }
    println!(
        "  targets: ≥ 5e6 vehicle-samples/s at N = 100000 on one thread; ≥ 1.8× on two threads at N ≥ 10 000"
    );
    Ok(())
}

fn bench_avr(a: &BenchArgs) -> anyhow::Result<ExitCode> {
    crate::avr::check_tools()?;
    let temp;
    let dir = match &a.out {
        Some(d) => d.clone(),
        None => {
            temp = tempfile::Builder::new()
                .prefix("scentswarm-avr-")
                .tempdir()
                .context("cannot create a temporary directory")?;
            temp.path().to_path_buf()
        }
    };
    let random = usize::try_from(a.avr_inputs).context("--avr-inputs is too large")?;
    let report = crate::avr::bench(&dir, random, a.seed)?;
    crate::avr::print(&report, &dir);
    if a.out.is_none() {
        println!("  (a temporary directory, removed now: pass --out DIR to keep them)");
    }
    let failures = report.failures();
    if failures.is_empty() {
        return Ok(ExitCode::SUCCESS);
    }
    for f in failures {
        eprintln!("bar not met: {f}");
    }
    Ok(ExitCode::FAILURE)
}

/// Runs `bench`.
pub fn run(a: &BenchArgs) -> anyhow::Result<ExitCode> {
    if cfg!(debug_assertions) {
        eprintln!("warning: this is a debug build; build with --release for real figures");
    }
    if matches!(a.target, BenchTarget::Controllers | BenchTarget::All) {
        bench_controllers();
    }
    if matches!(a.target, BenchTarget::Sim | BenchTarget::All) {
        bench_sim(a)?;
    }
    if a.target == BenchTarget::Distributed && a.ros2 {
        let n = match a.agents.as_slice() {
            [n] => *n,
            _ => 100,
        };
        crate::bench::distributed::run_ros2(n, a.ticks.max(1000), 3)?;
        return Ok(ExitCode::SUCCESS);
    }
    if a.target == BenchTarget::Distributed {
        let sizes = if a.agents.is_empty() {
            vec![10, 100, 500]
        } else {
            a.agents.clone()
        };
        if let Some(python) = &a.python {
            // Fail before the long part if the Python agent is not there.
            crate::bench::distributed::check_python_agent(python)?;
        }
        if a.avr {
            crate::avr::check_tools()?;
        }
        crate::bench::floor::run(&sizes, a.ticks, a.json)?;
        if a.json {
            return Ok(ExitCode::SUCCESS);
        }
        match &a.python {
            Some(python) => crate::bench::distributed::run_python(python, &[10, 100], a.ticks)?,
            None => println!(
                "  (Python agents at N = 10 and 100: add --python PATH, an interpreter with `pip install ./agent/python`)"
            ),
        }
        if a.avr {
            crate::bench::distributed::run_chips(&[10], a.ticks)?;
        } else {
            println!("  (ten agents on simulated ATmega328P chips: add --avr)");
        }
    }
    if a.target == BenchTarget::Flood {
        let n = a
            .agents
            .first()
            .copied()
            .filter(|_| a.agents.len() == 1)
            .unwrap_or(10);
        crate::bench::distributed::run_flood(n, a.ticks.max(1000), a.flood_rate, 2000)?;
    }
    if a.target == BenchTarget::View {
        let n = match a.agents.as_slice() {
            [n] => *n,
            _ => 100,
        };
        crate::bench::distributed::run_view(n, a.ticks.max(1000), 4)?;
    }
    if a.target == BenchTarget::Mcap {
        let n = match a.agents.as_slice() {
            [n] => *n,
            _ => 1000,
        };
        let samples = a.samples.unwrap_or(600);
        crate::bench::mcap::run(n, samples, if n <= 2_000 { 5 } else { 3 }, a.controller)?;
    }
    if a.target == BenchTarget::Hosts {
        let sizes = if a.agents == [10, 100, 1000, 10_000, 100_000] {
            vec![30, 150]
        } else {
            a.agents.clone()
        };
        crate::bench::hosts::run(&a.image, &sizes, a.ticks.max(1000))?;
    }
    if a.target == BenchTarget::Scale {
        let sizes = if a.agents == [10, 100, 1000, 10_000, 100_000] {
            vec![1_000, 2_000, 5_000, 10_000]
        } else {
            a.agents.clone()
        };
        crate::bench::scale::run(&sizes, a.samples.unwrap_or(120), a.out.as_ref())?;
    }
    if a.target == BenchTarget::Avr {
        return bench_avr(a);
    }
    Ok(ExitCode::SUCCESS)
}
