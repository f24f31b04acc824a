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
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Checkpoint {
    version: u32,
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

impl Checkpoint {
    /// A checkpoint of these parts.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        run: String,
        scenario_toml: String,
        next_tick: u64,
        world: World,
        stale: Vec<bool>,
        missing: Vec<u32>,
        inbox: InboxSnapshot,
        faults: Option<NodeFaults>,
        fault_profiles: u64,
        rtts: Vec<f64>,
        paths: PathHistory,
        (csv_len, events_len): (u64, u64),
    ) -> Self {
        Self {
            version: CHECKPOINT_VERSION,
            run,
            scenario_toml,
            next_tick,
            world,
            stale,
            missing,
            inbox,
            faults,
            fault_profiles,
            rtts,
            paths,
            csv_len,
            events_len,
        }
    }

    /// Writes it into `dir` atomically (temporary file, then rename).
    pub fn write(&self, dir: &Path) -> anyhow::Result<()> {
        let path = dir.join(CHECKPOINT_FILE);
        let tmp: PathBuf = dir.join(format!("{CHECKPOINT_FILE}.tmp"));
        let bytes = bincode::serde::encode_to_vec(self, config())
            .map_err(|e| anyhow::anyhow!("cannot encode the checkpoint: {e}"))?;
        std::fs::write(&tmp, bytes).with_context(|| format!("cannot write {}", tmp.display()))?;
        std::fs::rename(&tmp, &path)
            .with_context(|| format!("cannot move the checkpoint into {}", path.display()))
    }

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
        let (c, used): (Checkpoint, usize) = bincode::serde::decode_from_slice(&bytes, config())
            .map_err(|e| {
                anyhow::anyhow!("{}: not a checkpoint of this version: {e}", path.display())
            })?;
        if c.version != CHECKPOINT_VERSION || used != bytes.len() {
            bail!(
                "{}: checkpoint version {} (this world reads {CHECKPOINT_VERSION})",
                path.display(),
                c.version
            );
        }
        Ok(c)
    }
}
