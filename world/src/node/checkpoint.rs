//! The world's checkpoint: everything needed to go on after the world process is
//! killed, written after every sample to `DIR/checkpoint.bin` (bincode with
//! fixed-width integers; written to a temporary file and renamed over the old
//! one, so a crash leaves either the old checkpoint or the new one, never half
//! of one).
//!
//! Its size does not grow with the run: the paths for the picture are read back
//! from `trajectory.csv` on resume, and round-trip times are this process's
//! own (a resumed world measures its own).
//!
//! `world --resume DIR` reads it, cuts trajectory.csv and events.jsonl back to
//! the lengths it recorded (rows written after it are written again), and goes
//! on from the next sample: the trajectory has every sample once, and the
//! metrics, kept in the world, cover the whole run.

use crate::faulty::FaultyLinks;
use crate::intake::IntakeRecord;
use crate::stepper::Stepper;
use anyhow::{Context, bail};
use scentswarm_records::RunDir;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Format version; another version is refused.
const CHECKPOINT_VERSION: u32 = 2;

/// One checkpoint. Written with borrowed parts (`Checkpoint<&Stepper, _, &str>`:
/// nothing is copied each sample), read back owned: one list of fields.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Checkpoint<S = Stepper, N = NodeRecord, T = String> {
    /// The run name.
    pub run: T,
    /// The resolved scenario, as in the run directory's scenario.toml.
    pub scenario_toml: T,
    /// The sample loop: ground truth, noise streams, failsafe, metrics so far.
    pub stepper: S,
    /// The network side.
    pub node: N,
    /// Length of trajectory.csv after the last sample, bytes.
    pub csv_len: u64,
    /// Length of events.jsonl after the last sample, bytes.
    pub events_len: u64,
}

/// The network side of a checkpoint.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct NodeRecord<I = IntakeRecord, F = Option<FaultyLinks>> {
    /// The command intake's counters and last ticks.
    pub intake: I,
    /// The faults, their generators and the messages in flight.
    pub faults: F,
    /// Fault lists put so far.
    pub fault_profiles: u64,
}

fn config() -> impl bincode::config::Config {
    bincode::config::standard().with_fixed_int_encoding()
}

impl<S: Serialize, N: Serialize, T: Serialize> Checkpoint<S, N, T> {
    /// Encodes it (with its version first).
    pub fn encode(&self) -> anyhow::Result<Vec<u8>> {
        bincode::serde::encode_to_vec((CHECKPOINT_VERSION, self), config())
            .map_err(|e| anyhow::anyhow!("cannot encode the checkpoint: {e}"))
    }

    /// Writes it into `dir` atomically (temporary file, then rename).
    pub fn write(&self, dir: &Path) -> anyhow::Result<()> {
        let path = RunDir::new(dir).checkpoint();
        let tmp: PathBuf = path.with_extension("bin.tmp");
        std::fs::write(&tmp, self.encode()?)
            .with_context(|| format!("cannot write {}", tmp.display()))?;
        std::fs::rename(&tmp, &path)
            .with_context(|| format!("cannot move the checkpoint into {}", path.display()))
    }
}

impl Checkpoint {
    /// Reads the checkpoint of run directory `dir`.
    pub fn read(dir: &Path) -> anyhow::Result<Self> {
        let path = RunDir::new(dir).checkpoint();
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
