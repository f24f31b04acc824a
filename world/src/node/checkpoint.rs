//! The world's checkpoint: everything needed to go on after the world process is
//! killed, written after every sample to `DIR/checkpoint.bin` (bincode; written
//! to a temporary file and renamed over the old one, so a crash leaves either
//! the old checkpoint or the new one, never half of one).
//!
//! `world --resume DIR` reads it, cuts trajectory.csv and events.jsonl back to
//! the lengths it recorded (rows written after it are written again), and goes
//! on from the next sample: the trajectory has every sample once, and the
//! metrics, kept in the checkpoint, cover the whole run.

use super::boundary::NodeFaults;
use super::inbox::InboxSnapshot;
use crate::World;
use crate::record::PathHistory;
use anyhow::{Context, bail};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// File name of the checkpoint in the run directory.
pub const CHECKPOINT_FILE: &str = "checkpoint.bin";
/// Format version; another version is refused.
const CHECKPOINT_VERSION: u32 = 1;

/// One checkpoint.
#[derive(Debug, Clone, Deserialize)]
pub struct Checkpoint {
    /// The run name.
    pub run: String,
    /// The resolved scenario, as in the run directory's scenario.toml.
    pub scenario_toml: String,
    /// The sample to take next.
    pub next_tick: u64,
    /// Ground truth, noise streams and metrics so far.
    pub world: World,
    /// Vehicles stopped by the failsafe.
    pub stale: Vec<bool>,
    /// Samples without a command, per vehicle.
    pub missing: Vec<u32>,
    /// The command intake's counters and last ticks.
    pub inbox: InboxSnapshot,
    /// The faults, their generators and the messages in flight.
    pub faults: Option<NodeFaults>,
    /// Fault lists put so far.
    pub fault_profiles: u64,
    /// Lockstep round trips so far, ms.
    pub rtts: Vec<f64>,
    /// Paths kept for the pictures.
    pub paths: PathHistory,
    /// Length of trajectory.csv after the last sample, bytes.
    pub csv_len: u64,
    /// Length of events.jsonl after the last sample, bytes.
    pub events_len: u64,
}

fn config() -> impl bincode::config::Config {
    bincode::config::standard()
}

/// A checkpoint to write, borrowing the running world's state (nothing is
/// copied each sample). Its fields are [`Checkpoint`]'s, in the same order, so
/// what it writes reads back as a `Checkpoint`.
#[derive(Debug, Serialize)]
pub struct CheckpointRef<'a> {
    /// The run name.
    pub run: &'a str,
    /// The resolved scenario.
    pub scenario_toml: &'a str,
    /// The sample to take next.
    pub next_tick: u64,
    /// Ground truth, noise streams and metrics so far.
    pub world: &'a World,
    /// Vehicles stopped by the failsafe.
    pub stale: &'a [bool],
    /// Samples without a command, per vehicle.
    pub missing: &'a [u32],
    /// The command intake's counters and last ticks.
    pub inbox: &'a InboxSnapshot,
    /// The faults, their generators and the messages in flight.
    pub faults: Option<&'a NodeFaults>,
    /// Fault lists put so far.
    pub fault_profiles: u64,
    /// Lockstep round trips so far, ms.
    pub rtts: &'a [f64],
    /// Paths kept for the pictures.
    pub paths: &'a PathHistory,
    /// Length of trajectory.csv after the last sample, bytes.
    pub csv_len: u64,
    /// Length of events.jsonl after the last sample, bytes.
    pub events_len: u64,
}

impl CheckpointRef<'_> {
    /// Writes it into `dir` atomically (temporary file, then rename).
    pub fn write(&self, dir: &Path) -> anyhow::Result<()> {
        let path = dir.join(CHECKPOINT_FILE);
        let tmp: PathBuf = dir.join(format!("{CHECKPOINT_FILE}.tmp"));
        let bytes = bincode::serde::encode_to_vec((CHECKPOINT_VERSION, self), config())
            .map_err(|e| anyhow::anyhow!("cannot encode the checkpoint: {e}"))?;
        std::fs::write(&tmp, bytes).with_context(|| format!("cannot write {}", tmp.display()))?;
        std::fs::rename(&tmp, &path)
            .with_context(|| format!("cannot move the checkpoint into {}", path.display()))
    }
}

impl Checkpoint {
    /// Reads the checkpoint of run directory `dir`.
    pub fn read(dir: &Path) -> anyhow::Result<Self> {
        let path = dir.join(CHECKPOINT_FILE);
        let bytes = std::fs::read(&path).with_context(|| {
            format!(
                "cannot read {} (is {} the directory of a world run?)",
                path.display(),
                dir.display()
            )
        })?;
        let ((version, c), used): ((u32, Checkpoint), usize) =
            bincode::serde::decode_from_slice(&bytes, config()).map_err(|e| {
                anyhow::anyhow!("{}: not a checkpoint of this version: {e}", path.display())
            })?;
        if version != CHECKPOINT_VERSION || used != bytes.len() {
            bail!(
                "{}: checkpoint version {version} (this world reads {CHECKPOINT_VERSION})",
                path.display()
            );
        }
        Ok(c)
    }
}
