//! The world's checkpoint: everything needed to go on after the world process is
//! killed, written after every sample (bincode with fixed-width integers).
//!
//! It is written in turn into two slots, `checkpoint.bin` and
//! `checkpoint-b.bin`, each opened once and overwritten in place: a frame of
//! magic, sequence number, length and CRC-32, then the checkpoint. A crash in
//! the middle of a write leaves that slot's frame torn (its CRC does not match)
//! and the other slot whole, one sample older: the same as the old checkpoint
//! before a rename. Before, each sample created a temporary file and renamed
//! it over the old one; on ext4 that rename alone took 0.3–0.4 ms, half of
//! what the world added to a 10-agent lockstep tick (docs/measurements.md).
//!
//! Its size does not grow with the run: the paths for the picture are read back
//! from `trajectory.csv` on resume, and round-trip times are this process's
//! own (a resumed world measures its own).
//!
//! `world --resume DIR` reads the newer whole slot, cuts trajectory.csv and
//! events.jsonl back to the lengths it recorded (rows written after it are
//! written again), and goes on from the next sample: the trajectory has every
//! sample once, and the metrics, kept in the world, cover the whole run.

use crate::faulty::FaultyLinks;
use crate::intake::IntakeRecord;
use crate::stepper::Stepper;
use anyhow::{Context, bail};
use scentswarm_records::RunDir;
use serde::{Deserialize, Serialize};
use std::fs::File;
use std::os::unix::fs::FileExt;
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

    /// Writes it into the older of `slots` (encoded into the slots' own
    /// buffer: nothing is allocated per sample).
    pub(crate) fn write(&self, slots: &mut Slots) -> anyhow::Result<()> {
        slots.write_with(|buf| {
            bincode::serde::encode_into_std_write((CHECKPOINT_VERSION, self), buf, config())
                .map(drop)
                .map_err(|e| anyhow::anyhow!("cannot encode the checkpoint: {e}"))
        })
    }
}

/// The frame before a checkpoint in its slot.
const MAGIC: &[u8; 4] = b"SSCK";
/// Magic, sequence number (u64), length (u64), CRC-32 of the checkpoint (u32).
const FRAME: usize = 4 + 8 + 8 + 4;

/// The checkpoint's two slots, open for writing, and which one is next.
#[derive(Debug)]
pub(crate) struct Slots {
    files: [File; 2],
    paths: [PathBuf; 2],
    /// Sequence number of the next write (its slot: `next % 2`).
    next: u64,
    buf: Vec<u8>,
}

impl Slots {
    /// The slots of run directory `dir`: emptied for a fresh run, or (`resume`)
    /// going on after the newer whole one.
    pub(crate) fn open(dir: &Path, resume: bool) -> anyhow::Result<Self> {
        let paths = RunDir::new(dir).checkpoint_slots();
        let open = |p: &PathBuf| {
            File::options()
                .read(true)
                .write(true)
                .create(true)
                .truncate(!resume)
                .open(p)
                .with_context(|| format!("cannot open the checkpoint {}", p.display()))
        };
        let files = [open(&paths[0])?, open(&paths[1])?];
        let next = if resume {
            paths
                .iter()
                .filter_map(|p| read_slot(p).ok().map(|(seq, _)| seq + 1))
                .max()
                .unwrap_or(0)
        } else {
            0
        };
        Ok(Self {
            files,
            paths,
            next,
            buf: Vec::new(),
        })
    }

    /// Writes what `fill` appends, in a frame, over the older slot.
    fn write_with(
        &mut self,
        fill: impl FnOnce(&mut Vec<u8>) -> anyhow::Result<()>,
    ) -> anyhow::Result<()> {
        let slot = (self.next % 2) as usize;
        self.buf.clear();
        self.buf.resize(FRAME, 0);
        fill(&mut self.buf)?;
        let len = (self.buf.len() - FRAME) as u64;
        let crc = crc32fast::hash(&self.buf[FRAME..]);
        self.buf[..4].copy_from_slice(MAGIC);
        self.buf[4..12].copy_from_slice(&self.next.to_le_bytes());
        self.buf[12..20].copy_from_slice(&len.to_le_bytes());
        self.buf[20..24].copy_from_slice(&crc.to_le_bytes());
        self.files[slot]
            .write_all_at(&self.buf, 0)
            .with_context(|| {
                format!("cannot write the checkpoint {}", self.paths[slot].display())
            })?;
        self.next += 1;
        Ok(())
    }

    #[cfg(test)]
    fn write(&mut self, payload: &[u8]) -> anyhow::Result<()> {
        self.write_with(|buf| {
            buf.extend_from_slice(payload);
            Ok(())
        })
    }
}

/// A slot's sequence number and checkpoint bytes, if its frame is whole.
fn read_slot(path: &Path) -> anyhow::Result<(u64, Vec<u8>)> {
    let mut bytes =
        std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    let torn = || anyhow::anyhow!("{}: no whole checkpoint in it", path.display());
    if bytes.len() < FRAME || &bytes[..4] != MAGIC {
        return Err(torn());
    }
    let word = |at: usize| u64::from_le_bytes(bytes[at..at + 8].try_into().unwrap_or_default());
    let (seq, len) = (word(4), word(12));
    let crc = u32::from_le_bytes(bytes[20..24].try_into().unwrap_or_default());
    let end = usize::try_from(len).ok().and_then(|l| l.checked_add(FRAME));
    match end {
        Some(end) if end <= bytes.len() && crc32fast::hash(&bytes[FRAME..end]) == crc => {
            bytes.truncate(end);
            bytes.drain(..FRAME);
            Ok((seq, bytes))
        }
        _ => Err(torn()),
    }
}

impl Checkpoint {
    /// Reads the checkpoint of run directory `dir`: the newer of its two
    /// slots whose frame is whole.
    pub fn read(dir: &Path) -> anyhow::Result<Self> {
        let paths = RunDir::new(dir).checkpoint_slots();
        let mut why = Vec::new();
        let mut best: Option<(u64, Vec<u8>, &PathBuf)> = None;
        for p in &paths {
            match read_slot(p) {
                Ok((seq, bytes)) if best.as_ref().is_none_or(|(s, _, _)| seq > *s) => {
                    best = Some((seq, bytes, p));
                }
                Ok(_) => {}
                Err(e) => why.push(format!("{e:#}")),
            }
        }
        let Some((_, bytes, path)) = best else {
            bail!(
                "no checkpoint in {} (is it the directory of a world run?): {}",
                dir.display(),
                why.join("; ")
            );
        };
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_newer_whole_slot_is_read_and_a_torn_one_is_passed_over() {
        let dir = tempfile::tempdir().expect("tmp");
        let mut slots = Slots::open(dir.path(), false).expect("open");
        for payload in [b"first".as_slice(), b"second", b"third"] {
            slots.write(payload).expect("write");
        }
        let [a, b] = RunDir::new(dir.path()).checkpoint_slots();
        assert_eq!(read_slot(&a).expect("a"), (2, b"third".to_vec()));
        assert_eq!(read_slot(&b).expect("b"), (1, b"second".to_vec()));
        // A write cut short: slot a's frame is torn, slot b still whole.
        let whole = std::fs::read(&a).expect("read");
        std::fs::write(&a, &whole[..whole.len() - 2]).expect("tear");
        assert!(read_slot(&a).is_err());
        let mut again = Slots::open(dir.path(), true).expect("resume");
        assert_eq!(again.next, 2, "goes on after the newer whole slot");
        again.write(b"fourth, longer than the rest").expect("write");
        assert_eq!(read_slot(&a).expect("a").0, 2);
        // A fresh run in the same directory empties both.
        let fresh = Slots::open(dir.path(), false).expect("fresh");
        assert_eq!(fresh.next, 0);
        assert!(read_slot(&a).is_err() && read_slot(&b).is_err());
    }
}
