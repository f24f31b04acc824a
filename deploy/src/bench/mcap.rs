//! `scentswarm bench mcap`: what writing the records, and run.mcap among
//! them, costs a `sim` run.
//!
//! The same run (`random`, N vehicles, 600 samples by default) is run with no
//! records at all, then recorded into a fresh directory without run.mcap and
//! with it under each compression, in rotation for several rounds; the median
//! wall time of each (the run, its records, pictures and run.mcap all
//! finished), what run.mcap adds (the median and the range over the rounds of
//! each round's own ratio, so a slow moment of a shared machine weighs on both
//! sides of it), run.mcap's size per vehicle-sample, and every record against
//! none are printed, then what `export --format mcap` takes to write the same
//! file from the records.

use crate::ui::progress_bar;
use anyhow::Context;
use scentswarm_model::controller::ControllerKind;
use scentswarm_model::scenario::{Overrides, Scenario, builtin};
use scentswarm_records::RunDir;
use scentswarm_records::RunRecorder;
use scentswarm_records::mcap::{Compression, DEFAULT_COMPRESSION, export};
use scentswarm_world::Simulation;
use scentswarm_world::record::NullRecorder;
use std::path::Path;
use std::time::Instant;

/// What a timed run writes.
#[derive(Debug, Clone, Copy)]
enum Writes {
    /// Nothing at all: the simulation alone.
    Nothing,
    /// Every record, run.mcap under this compression or not at all.
    Records(Option<Compression>),
}

/// The variants timed: no records, every record but run.mcap, then run.mcap
/// under each compression.
const VARIANTS: [(&str, Writes); 5] = [
    ("no records", Writes::Nothing),
    ("without run.mcap", Writes::Records(None)),
    ("zstd 1 (default)", Writes::Records(Some(Compression::Zstd))),
    ("lz4", Writes::Records(Some(Compression::Lz4))),
    ("uncompressed", Writes::Records(Some(Compression::None))),
];

/// One run, recorded into `dir` as `writes` says; its wall time, s.
fn record(s: &Scenario, dir: &Path, writes: Writes) -> anyhow::Result<f64> {
    let _ = std::fs::remove_dir_all(dir);
    let start = Instant::now();
    let Writes::Records(mcap) = writes else {
        Simulation::new(s).run(&mut NullRecorder, &mut |_, _| {})?;
        return Ok(start.elapsed().as_secs_f64());
    };
    let mut rec = RunRecorder::create_with(dir, s, mcap)?;
    let mut sim = Simulation::new(s);
    let metrics = sim.run(&mut rec, &mut |_, _| {})?;
    rec.finish(&metrics, "bench", s.goal)?;
    Ok(start.elapsed().as_secs_f64())
}

fn median(mut xs: Vec<f64>) -> f64 {
    xs.sort_by(f64::total_cmp);
    xs[xs.len() / 2]
}

/// Each round's `a` over its `b`, less one: the median and the range, as
/// `+M% (L to H)`.
fn added(a: &[f64], b: &[f64]) -> String {
    let mut r: Vec<f64> = a
        .iter()
        .zip(b)
        .map(|(a, b)| (a / b - 1.0) * 100.0)
        .collect();
    r.sort_by(f64::total_cmp);
    match (r.first(), r.last()) {
        (Some(lo), Some(hi)) => format!("{:+.0}% ({lo:+.0} to {hi:+.0})", median(r.clone())),
        _ => "—".to_string(),
    }
}

/// Runs the benchmark: `n` vehicles, `samples` samples, `rounds` rounds.
pub fn run(n: u32, samples: u64, rounds: usize, controller: ControllerKind) -> anyhow::Result<()> {
    let mut s = builtin::random(n).with_context(|| format!("random scenario with {n} vehicles"))?;
    s.apply(&Overrides {
        controller: Some(controller),
        duration_s: Some(samples as f64 * s.sample_period_s),
        ..Overrides::default()
    })?;
    let tmp = tempfile::tempdir().context("cannot make a temporary directory")?;
    let dir = tmp.path().join("run");
    let mut times = vec![Vec::new(); VARIANTS.len()];
    let mut sizes = vec![0u64; VARIANTS.len()];
    let bar = progress_bar((rounds * VARIANTS.len()) as u64, "runs");
    for _ in 0..rounds {
        for (k, (_, c)) in VARIANTS.iter().enumerate() {
            times[k].push(record(&s, &dir, *c)?);
            sizes[k] = std::fs::metadata(RunDir::new(&dir).mcap()).map_or(0, |m| m.len());
            bar.inc(1);
        }
    }
    bar.finish_and_clear();
    let vs = f64::from(n) * (s.sample_count() + 1) as f64;
    let nothing = median(times[0].clone());
    println!(
        "\nrun.mcap of a sim run: random, {n} vehicles, {} samples, {controller} controller; median of {rounds} rounds",
        s.sample_count() + 1
    );
    println!(
        "  {:<18} {:>8} {:>22} {:>9} {:>14}",
        "", "wall s", "added (range)", "MB", "B/vehicle-sample"
    );
    for (k, (name, c)) in VARIANTS.iter().enumerate() {
        let t = median(times[k].clone());
        let (added, mb, per) = match c {
            Writes::Nothing | Writes::Records(None) => {
                ("—".to_string(), "—".to_string(), "—".to_string())
            }
            Writes::Records(Some(_)) => (
                added(&times[k], &times[1]),
                format!("{:.1}", sizes[k] as f64 / 1e6),
                format!("{:.1}", sizes[k] as f64 / vs),
            ),
        };
        println!("  {name:<18} {t:>8.2} {added:>22} {mb:>9} {per:>14}");
    }
    let every: Vec<f64> = times[2].iter().zip(&times[0]).map(|(a, b)| a / b).collect();
    println!(
        "  every record (run.mcap zstd) against none: {:.2}× (the median of each round's; {:.2}× of the medians)",
        median(every),
        median(times[2].clone()) / nothing
    );
    // The same file from the records afterwards (the run directory of the last variant).
    let out = tmp.path().join("export.mcap");
    let start = Instant::now();
    export(&dir, &out, DEFAULT_COMPRESSION)?;
    println!(
        "  export --format mcap (zstd) from the records: {:.2} s",
        start.elapsed().as_secs_f64()
    );
    Ok(())
}
