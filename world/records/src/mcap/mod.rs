//! `run.mcap`: a run for Foxglove, Lichtblick, Rerun and the `mcap` tools, with
//! the channels of [`topics`] and the resolved scenario as the
//! metadata record `scenario`.
//!
//! A run writes it as it goes ([`McapRecorder`], on a thread of its own so the
//! sample loop does not wait for encoding, and its chunks compressed on
//! another: see `mcap/file.rs`) into `run.mcap.part`,
//! renamed to `run.mcap` when the run ends or is interrupted. A world resumed
//! from its checkpoint writes it afresh: first the records on disk (cut back to
//! the checkpoint), then the samples it goes on with, so the file holds every
//! sample once. [`export`] writes it from any run directory's records; a
//! finished run's recorded file and its export are the same bytes.
//!
//! Log times are the run's start time (the modification time of its
//! scenario.toml, written when the run began) plus simulated time.

mod file;
mod scene;
pub mod topics;

use crate::events::Event;
use crate::replay::RunStream;
use crate::rundir::{self, RunDir};
use crate::sample::SampleRef;
use crate::timeline::{Item, Timeline};
use anyhow::{Context as _, anyhow, bail};
use file::McapFile;
use scentswarm_protocol::{Scene, SwarmFrame, VehicleStatus};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};
use std::thread::JoinHandle;
use std::time::UNIX_EPOCH;
use topics::Channels;

/// Compression of the file's chunks: Zstandard at level 1, chosen by
/// `scentswarm bench mcap` (on a 1 000-vehicle run it writes a file 30% smaller
/// than LZ4, in no more time: the chunk thread compresses while the encoding
/// goes on).
pub const DEFAULT_COMPRESSION: Compression = Compression::Zstd;

/// How the chunks of a file are compressed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Compression {
    /// Not compressed.
    None,
    /// LZ4 frames: about a quarter of the size.
    Lz4,
    /// Zstandard at level 1: about a fifth of the size.
    Zstd,
}

/// The run's start, Unix ns: when its scenario.toml was written.
pub(crate) fn start_ns(dir: &Path) -> anyhow::Result<u64> {
    let path = RunDir::new(dir).scenario();
    let modified = std::fs::metadata(&path)
        .and_then(|m| m.modified())
        .with_context(|| format!("cannot read the time of {}", path.display()))?;
    let since = modified.duration_since(UNIX_EPOCH).unwrap_or_default();
    Ok(u64::try_from(since.as_nanos()).unwrap_or(u64::MAX))
}

/// An MCAP file being written: our channels on run.mcap's own writer.
#[derive(Debug)]
pub(crate) struct McapLog {
    channels: Channels<McapFile>,
}

impl McapLog {
    /// Creates `path` for the run of `scene`, started at `start_ns`, and writes
    /// its metadata (`scenario`: the resolved TOML; `run`: start and times).
    pub fn create(
        path: &Path,
        scenario_toml: &str,
        scene: &Scene,
        start_ns: u64,
        compression: Compression,
    ) -> anyhow::Result<Self> {
        // A file left by a killed run is written again.
        match std::fs::remove_file(path) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                bail!("cannot replace {}: {e}", path.display())
            }
            _ => {}
        }
        let writer = format!("scentswarm {}", env!("CARGO_PKG_VERSION"));
        let mut file = McapFile::create(path, compression, &writer)
            .map_err(|e| anyhow!("cannot create {}: {e}", path.display()))?;
        let run: BTreeMap<&str, String> = [
            ("scenario", scene.scenario.clone()),
            ("vehicles", scene.ids.len().to_string()),
            ("start_unix_ns", start_ns.to_string()),
            (
                "log_time",
                "start_unix_ns + simulated time (start: when scenario.toml was written)".into(),
            ),
            ("sample_period_s", scene.sample_period_s.to_string()),
            ("writer", writer.clone()),
        ]
        .into_iter()
        .collect();
        let pairs: Vec<(&str, &str)> = run.iter().map(|(k, v)| (*k, v.as_str())).collect();
        file.metadata("scenario", &[(rundir::SCENARIO, scenario_toml)])
            .and_then(|()| file.metadata("run", &pairs))
            .map_err(|e| anyhow!("cannot write to {}: {e}", path.display()))?;
        let channels = Channels::new(file, scene, start_ns)
            .map_err(|e| anyhow!("cannot declare the channels of {}: {e:#}", path.display()))?;
        Ok(Self { channels })
    }

    /// Logs one item of a timeline.
    pub fn item(&mut self, item: &Item) {
        match item {
            Item::Event { line, event } => self.channels.event(*line, event),
            Item::Sample(f) => self.channels.frame(f),
        }
    }

    /// Writes the summary and closes the file.
    pub fn close(self, path: &Path) -> anyhow::Result<()> {
        self.channels
            .into_outlet()
            .close()
            .map_err(|e| anyhow!("cannot finish {}: {e}", path.display()))
    }
}

/// Where a file is written before it is whole: `NAME.part` beside it.
pub fn part_path(path: &Path) -> PathBuf {
    let mut name = path.file_name().unwrap_or_default().to_os_string();
    name.push(".part");
    path.with_file_name(name)
}

/// Writes the run.mcap of run directory `dir` into `out` from its records; on
/// any error nothing is left under `out`'s name (it is written beside it first).
pub fn export(dir: &Path, out: &Path, compression: Compression) -> anyhow::Result<u64> {
    let records = RunStream::open(dir)?;
    let start = start_ns(dir)?;
    let part = part_path(out);
    let result = (|| {
        let mut log = McapLog::create(
            &part,
            &records.scenario_toml,
            &records.scene,
            start,
            compression,
        )?;
        let mut timeline = Timeline::new(records.scene.sample_period_s);
        let samples = records.feed(&mut timeline, &mut |item| log.item(&item))?;
        timeline.finish(&mut |item| log.item(&item));
        log.close(&part)?;
        std::fs::rename(&part, out)
            .with_context(|| format!("cannot move {} to {}", part.display(), out.display()))?;
        Ok(samples)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&part);
    }
    result
}

enum Msg {
    Sample(SwarmFrame),
    Event(Event),
}

/// How the writer thread starts.
enum Start {
    Fresh {
        toml: String,
        scene: Scene,
        compression: Compression,
    },
    /// Read the run directory's records first (a resumed world): the first
    /// bytes of trajectory.csv and events.jsonl, as many as the checkpoint kept.
    Resume { csv_len: u64, events_len: u64 },
}

/// Writes run.mcap while a run goes: hands each sample and event to a thread
/// that keeps the timeline and the file.
#[derive(Debug)]
pub struct McapRecorder {
    dir: PathBuf,
    /// Bounded by [`QUEUED_BYTES`] of frames: where the writer keeps up (a
    /// distributed run; `sim` up to 10 000 vehicles, whose peak memory is
    /// the same with the bound as without) the queue stays short; a writer
    /// that falls further behind makes the samples wait for it instead of
    /// letting them pile up in memory. A resumed run sends nothing: its
    /// file is written from the records at the end.
    tx: Option<SyncSender<Msg>>,
    worker: Option<JoinHandle<anyhow::Result<()>>>,
}

impl McapRecorder {
    /// Starts run.mcap of the run just begun in `dir` (its scenario.toml written).
    pub fn create(
        dir: &Path,
        scenario_toml: &str,
        scene: &Scene,
        compression: Compression,
    ) -> Self {
        Self::start(
            dir,
            Start::Fresh {
                toml: scenario_toml.to_string(),
                scene: scene.clone(),
                compression,
            },
        )
    }

    /// Starts run.mcap of a run going on from its checkpoint: the records in
    /// `dir` (already cut back to it: `csv_len` bytes of trajectory.csv and
    /// `events_len` of events.jsonl, all it reads while the world appends) first.
    pub fn resume(dir: &Path, csv_len: u64, events_len: u64) -> Self {
        Self::start(
            dir,
            Start::Resume {
                csv_len,
                events_len,
            },
        )
    }

    fn start(dir: &Path, start: Start) -> Self {
        let vehicles = match &start {
            Start::Fresh { scene, .. } => scene.ids.len(),
            Start::Resume { .. } => 0,
        };
        let (tx, rx) = sync_channel(queue_bound(vehicles));
        let d = dir.to_path_buf();
        let worker = std::thread::Builder::new()
            .name(rundir::MCAP.into())
            .spawn(move || write(&d, start, &rx));
        let (tx, worker) = match worker {
            Ok(w) => (Some(tx), Some(w)),
            Err(e) => {
                tracing::warn!("run.mcap will not be written: cannot start its thread: {e}");
                (None, None)
            }
        };
        Self {
            dir: dir.to_path_buf(),
            tx,
            worker,
        }
    }

    /// Waits for the file to be whole and names it run.mcap.
    pub fn finish(mut self) -> anyhow::Result<PathBuf> {
        drop(self.tx.take());
        let Some(worker) = self.worker.take() else {
            bail!("run.mcap was not written (its thread did not start)");
        };
        worker
            .join()
            .map_err(|_| anyhow!("the thread writing run.mcap failed"))??;
        Ok(RunDir::new(&self.dir).mcap())
    }

    /// Takes the world's sample (the statuses come from the events, as in a
    /// replay, by the timeline).
    pub fn sample(&self, s: &SampleRef<'_>) {
        self.send(Msg::Sample(s.frame(|_| VehicleStatus::Running)));
    }

    /// Takes the run's next event.
    pub fn event(&self, e: &Event) {
        self.send(Msg::Event(e.clone()));
    }

    fn send(&self, msg: Msg) {
        // A writer that failed reports it at `finish`; the run goes on.
        if let Some(tx) = &self.tx {
            let _ = tx.send(msg);
        }
    }
}

/// The most a run's queued samples hold before the next one waits for the
/// writer: 256 MiB (a few thousand frames of 1 000 vehicles, a few hundred
/// of 10 000; never fewer than 16 frames).
pub const QUEUED_BYTES: usize = 256 << 20;

/// How many messages the writer's queue holds for samples of `vehicles`.
fn queue_bound(vehicles: usize) -> usize {
    let frame = std::mem::size_of::<SwarmFrame>()
        + vehicles * std::mem::size_of::<scentswarm_protocol::SwarmVehicle>();
    (QUEUED_BYTES / frame).clamp(16, 1 << 16)
}

/// The writer thread: the file from the records (on resume) and what arrives.
fn write(dir: &Path, start: Start, rx: &Receiver<Msg>) -> anyhow::Result<()> {
    let path = RunDir::new(dir).mcap();
    let part = part_path(&path);
    let start_ns = start_ns(dir)?;
    let (mut log, mut timeline) = match start {
        Start::Fresh {
            toml,
            scene,
            compression,
        } => {
            let log = McapLog::create(&part, &toml, &scene, start_ns, compression)?;
            (log, Timeline::new(scene.sample_period_s))
        }
        Start::Resume {
            csv_len,
            events_len,
        } => {
            let records = RunStream::open_upto(dir, csv_len, events_len)?;
            let mut log = McapLog::create(
                &part,
                &records.scenario_toml,
                &records.scene,
                start_ns,
                DEFAULT_COMPRESSION,
            )?;
            let mut timeline = Timeline::new(records.scene.sample_period_s);
            records.feed(&mut timeline, &mut |item| log.item(&item))?;
            (log, timeline)
        }
    };
    while let Ok(msg) = rx.recv() {
        match msg {
            Msg::Sample(f) => timeline.frame(f, &mut |item| log.item(&item)),
            Msg::Event(e) => timeline.event(e),
        }
    }
    timeline.finish(&mut |item| log.item(&item));
    log.close(&part)?;
    std::fs::rename(&part, &path)
        .with_context(|| format!("cannot move {} to {}", part.display(), path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_writers_queue_holds_at_most_its_budget_of_frames_and_never_fewer_than_sixteen() {
        let vehicle = std::mem::size_of::<scentswarm_protocol::SwarmVehicle>();
        for n in [1, 10, 200, 1_000, 10_000, 100_000, 10_000_000] {
            let bound = queue_bound(n);
            assert!(bound >= 16, "{n} vehicles: {bound}");
            assert!(
                bound == 16 || bound * n * vehicle <= QUEUED_BYTES,
                "{n} vehicles: {bound} frames exceed the budget"
            );
        }
        assert!(queue_bound(1_000) >= 1_000, "{}", queue_bound(1_000));
        assert!(queue_bound(10_000) < 500, "{}", queue_bound(10_000));
        assert_eq!(queue_bound(10_000_000), 16);
    }
}
