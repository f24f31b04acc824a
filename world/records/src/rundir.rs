//! The run directory: the one place that knows the names of its files, and
//! their typed reads. Every command that writes or reads a run directory
//! (`sim`, `world`, `up`, `view`, `export`, `bench`, the checker) finds its
//! files through [`RunDir`].
//!
//! | file | holds | written by |
//! |---|---|---|
//! | `scenario.toml` | the resolved scenario | [`crate::RunRecorder`] (and `up`, before the world starts) |
//! | `trajectory.csv` | one [`crate::TrajectoryRow`] per vehicle per sample | [`crate::TrajectoryCsv`] |
//! | `events.jsonl` | one [`crate::Event`] per line | [`crate::RunRecorder`] |
//! | `metrics.json` | [`crate::RunMetrics`] | [`crate::RunRecorder::finish`] |
//! | `timing.json` | the lockstep round trips ([`scentswarm_protocol::Timing`]) | the world process |
//! | `paths.svg`, `paths.png` | the picture of the paths | [`crate::RunRecorder::finish`] |
//! | `run.mcap` | the run for robotics tools | [`crate::mcap`] |
//! | `checkpoint.bin`, `checkpoint-b.bin` | what a killed world resumes from: two slots, written in turn | the world process |
//! | `logs/` | `world.log`, `agent-{id}.log`, `supervisor.log` | `up` |
//! | `secure/`, `avr/` | a secure run's credentials; the chips' firmware | `up --secure`, `up --avr` |

use crate::metrics::RunMetrics;
use anyhow::{Context, bail};
use scentswarm_protocol::Timing;
use serde::de::DeserializeOwned;
use std::path::{Path, PathBuf};

/// The resolved scenario.
pub const SCENARIO: &str = "scenario.toml";
/// Every vehicle at every sample.
pub const TRAJECTORY: &str = "trajectory.csv";
/// The run's log of events.
pub const EVENTS: &str = "events.jsonl";
/// The run's metrics.
pub const METRICS: &str = "metrics.json";
/// The world process's lockstep round-trip times.
pub const TIMING: &str = "timing.json";
/// The picture of the paths, without its extension (`.svg` and `.png`).
pub const PATHS: &str = "paths";
/// The recording for Foxglove, Lichtblick and Rerun.
pub const MCAP: &str = "run.mcap";
/// The world process's checkpoint (its first slot).
pub const CHECKPOINT: &str = "checkpoint.bin";
/// The checkpoint's second slot.
pub const CHECKPOINT_B: &str = "checkpoint-b.bin";
/// The processes' logs.
pub const LOGS: &str = "logs";
/// The world's log, in [`LOGS`].
pub const WORLD_LOG: &str = "world.log";
/// What `up`'s supervisor did, in [`LOGS`].
pub const SUPERVISOR_LOG: &str = "supervisor.log";
/// A secure run's credentials and access rules.
pub const SECURE: &str = "secure";
/// The chips' firmware and simulator.
pub const AVR: &str = "avr";

/// A run directory and the paths of its files.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RunDir {
    root: PathBuf,
}

impl RunDir {
    /// The run directory at `root` (nothing is read or created).
    pub fn new(root: impl Into<PathBuf>) -> Self {
        Self { root: root.into() }
    }

    /// The directory itself.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// `scenario.toml`.
    pub fn scenario(&self) -> PathBuf {
        self.root.join(SCENARIO)
    }

    /// `trajectory.csv`.
    pub fn trajectory(&self) -> PathBuf {
        self.root.join(TRAJECTORY)
    }

    /// `events.jsonl`.
    pub fn events(&self) -> PathBuf {
        self.root.join(EVENTS)
    }

    /// `metrics.json`.
    pub fn metrics(&self) -> PathBuf {
        self.root.join(METRICS)
    }

    /// `timing.json`.
    pub fn timing(&self) -> PathBuf {
        self.root.join(TIMING)
    }

    /// The pictures' path without extension (`paths`).
    pub fn paths_picture(&self) -> PathBuf {
        self.root.join(PATHS)
    }

    /// `run.mcap`.
    pub fn mcap(&self) -> PathBuf {
        self.root.join(MCAP)
    }

    /// `checkpoint.bin`.
    pub fn checkpoint(&self) -> PathBuf {
        self.root.join(CHECKPOINT)
    }

    /// The checkpoint's two slots, `checkpoint.bin` and `checkpoint-b.bin`.
    pub fn checkpoint_slots(&self) -> [PathBuf; 2] {
        [self.root.join(CHECKPOINT), self.root.join(CHECKPOINT_B)]
    }

    /// `logs/`.
    pub fn logs(&self) -> PathBuf {
        self.root.join(LOGS)
    }

    /// `logs/world.log`.
    pub fn world_log(&self) -> PathBuf {
        self.logs().join(WORLD_LOG)
    }

    /// `logs/agent-{id}.log`.
    pub fn agent_log(&self, id: u32) -> PathBuf {
        self.logs().join(agent_log_name(id))
    }

    /// `logs/supervisor.log`.
    pub fn supervisor_log(&self) -> PathBuf {
        self.logs().join(SUPERVISOR_LOG)
    }

    /// `secure/`.
    pub fn secure(&self) -> PathBuf {
        self.root.join(SECURE)
    }

    /// `avr/`.
    pub fn avr(&self) -> PathBuf {
        self.root.join(AVR)
    }

    /// Fails, naming what is missing, unless this is a directory holding
    /// each of `files` (names of this module).
    pub fn require(&self, files: &[&str]) -> anyhow::Result<()> {
        if !self.root.is_dir() {
            bail!("{}: no such run directory", self.root.display());
        }
        for name in files {
            if !self.root.join(name).is_file() {
                bail!(
                    "{} has no {name}: it is not a run directory (sim, up and world write one)",
                    self.root.display()
                );
            }
        }
        Ok(())
    }

    /// `metrics.json`, typed.
    pub fn read_metrics(&self) -> anyhow::Result<RunMetrics> {
        read_json(&self.metrics())
    }

    /// `timing.json`, typed.
    pub fn read_timing(&self) -> anyhow::Result<Timing> {
        read_json(&self.timing())
    }
}

/// The name of vehicle `id`'s agent log in [`LOGS`].
pub fn agent_log_name(id: u32) -> String {
    format!("agent-{id}.log")
}

/// A JSON file of the run directory as `T`; the error names the file.
fn read_json<T: DeserializeOwned>(path: &Path) -> anyhow::Result<T> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| format!("{} is malformed", path.display()))
}

/// Writes `value` as pretty JSON and a newline to `path` (metrics.json, timing.json).
pub fn write_json(path: &Path, value: &impl serde::Serialize) -> anyhow::Result<()> {
    let json = serde_json::to_string_pretty(value)?;
    std::fs::write(path, json + "\n").with_context(|| format!("cannot write {}", path.display()))
}
