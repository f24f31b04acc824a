//! A vehicle whose controller runs on a simulated ATmega328P: the firmware
//! (`scentswarm export --format avr-firmware`) under simavr, behind the
//! `scentswarm-simavr` bridge (`deploy/avr/simavr_bridge.c`), which wires the
//! chip's USART0 to a pipe.
//!
//! Each Sense is quantised as the C interface defines it
//! ([`FixedInputs::quantise`]), framed ([`scentswarm_model::serial`]), sent
//! over the simulated serial link, and the chip's reply, once its start byte,
//! CRC, sequence number and status check out, becomes the Cmd. A reply that
//! fails a check, or no reply in time, is counted and the request sent once
//! more; if that fails too, the agent sends nothing for the tick and the
//! world's failsafe holds, then stops, the vehicle. A chip is never trusted
//! with a garbled packet.

use anyhow::{Context, bail};
use scentswarm_model::controller::fuzzy_c::FixedInputs;
use scentswarm_model::controller::fuzzy_fixed::wheel_speeds;
use scentswarm_model::controller::{Controller, ControllerKind, FuzzyFixed};
use scentswarm_model::serial::{self, BAUD, CLOCK_HZ, SerialError};
use scentswarm_model::{Measurement, WheelSpeeds};
use scentswarm_protocol::ChipReport;
use scentswarm_protocol::spawn::SpawnRecord;
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, ChildStdout, Command, Stdio};

/// The bridge's file name, which the export writes beside the firmware.
pub const SIMULATOR: &str = "scentswarm-simavr";

/// Where the chip comes from.
#[derive(Debug, Clone)]
pub struct ChipOptions {
    /// The firmware (ELF).
    pub firmware: PathBuf,
    /// The bridge; [`SIMULATOR`] beside the firmware when absent.
    pub simulator: Option<PathBuf>,
}

impl ChipOptions {
    /// The bridge to run.
    pub fn simulator(&self) -> PathBuf {
        self.simulator.clone().unwrap_or_else(|| {
            self.firmware
                .parent()
                .unwrap_or(Path::new("."))
                .join(SIMULATOR)
        })
    }
}

/// One request's round trip through the bridge.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Exchange {
    /// The reply's bytes as they came off the wire (maybe fewer than a packet).
    pub reply: Vec<u8>,
    /// Cycles of the controller call (0 if the chip did not call it).
    pub call_cycles: u64,
    /// Cycles from the first request byte in to the last reply byte out.
    pub uart_cycles: u64,
    /// The chip did not send a whole reply in time.
    pub timed_out: bool,
}

/// Why one call on the chip gave no wheel speeds.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum CallError {
    /// The reply failed a check.
    #[error("bad reply packet: {0}")]
    Serial(#[from] SerialError),
    /// No whole reply in time.
    #[error("no reply within 200 000 cycles ({0} bytes came)")]
    Timeout(usize),
}

/// A running simulated chip.
pub struct Chip {
    child: Child,
    stdin: ChildStdin,
    stdout: BufReader<ChildStdout>,
    seq: u8,
    firmware: PathBuf,
}

impl Chip {
    /// Starts the bridge on the firmware and waits until the chip listens.
    pub fn start(o: &ChipOptions) -> anyhow::Result<Self> {
        let sim = o.simulator();
        if !o.firmware.is_file() {
            bail!(
                "--avr {}: no such firmware (build it with `scentswarm export --format avr-firmware --out DIR`)",
                o.firmware.display()
            );
        }
        let mut child = Command::new(&sim)
            .arg(&o.firmware)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .with_context(|| {
                format!(
                    "cannot run the chip simulator {} (`scentswarm export --format avr-firmware` \
                     builds it beside the firmware; --simavr names another)",
                    sim.display()
                )
            })?;
        let (Some(stdin), Some(stdout)) = (child.stdin.take(), child.stdout.take()) else {
            bail!("the chip simulator's pipes did not open");
        };
        let mut chip = Self {
            child,
            stdin,
            stdout: BufReader::new(stdout),
            seq: 0,
            firmware: o.firmware.clone(),
        };
        let line = chip.read_line()?;
        if !line.starts_with("ready ") {
            bail!("the chip simulator said '{line}' where 'ready' was expected");
        }
        Ok(chip)
    }

    fn read_line(&mut self) -> anyhow::Result<String> {
        let mut line = String::new();
        let n = self
            .stdout
            .read_line(&mut line)
            .context("reading the chip simulator")?;
        if n == 0 {
            let status = self.child.wait().map(|s| s.to_string()).unwrap_or_default();
            bail!("the chip simulator stopped ({status}); its messages are above");
        }
        Ok(line.trim_end().to_string())
    }

    /// Sends one packet's bytes and reads what came back.
    pub fn exchange(&mut self, packet: &[u8]) -> anyhow::Result<Exchange> {
        let hex: String = packet.iter().map(|b| format!("{b:02x}")).collect();
        writeln!(self.stdin, "{hex}").context("writing to the chip simulator")?;
        self.stdin
            .flush()
            .context("writing to the chip simulator")?;
        let line = self.read_line()?;
        parse_exchange(&line).with_context(|| format!("the chip simulator answered '{line}'"))
    }

    /// From now on, the bridge flips bit `bit` of byte `byte` of every reply on
    /// its way from the chip (tests: a corrupted wire).
    pub fn corrupt_replies(&mut self, byte: u8, bit: u8) -> anyhow::Result<()> {
        writeln!(self.stdin, "flip {byte} {bit}").context("writing to the chip simulator")?;
        self.stdin
            .flush()
            .context("writing to the chip simulator")?;
        match self.read_line()?.as_str() {
            "ok" => Ok(()),
            other => bail!("the chip simulator refused to flip bits: {other}"),
        }
    }

    /// One controller call: the request packet out, the reply checked.
    pub fn call(
        &mut self,
        x: FixedInputs,
    ) -> anyhow::Result<(Exchange, Result<[i16; 2], CallError>)> {
        self.seq = self.seq.wrapping_add(1);
        let e = self.exchange(&serial::request(self.seq, x))?;
        let r = if e.timed_out {
            Err(CallError::Timeout(e.reply.len()))
        } else {
            serial::decode_reply(&e.reply, self.seq).map_err(CallError::from)
        };
        Ok((e, r))
    }

    /// The firmware it runs.
    pub fn firmware(&self) -> &Path {
        &self.firmware
    }
}

impl Drop for Chip {
    fn drop(&mut self) {
        // The bridge ends at the end of its stdin; it is ours, so it is ended.
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn parse_exchange(line: &str) -> anyhow::Result<Exchange> {
    let f: Vec<&str> = line.split_whitespace().collect();
    let bytes = |h: &str| -> anyhow::Result<Vec<u8>> {
        if h == "-" {
            return Ok(Vec::new());
        }
        (0..h.len())
            .step_by(2)
            .map(|i| {
                h.get(i..i + 2)
                    .and_then(|d| u8::from_str_radix(d, 16).ok())
                    .context("bad hex")
            })
            .collect()
    };
    match f.as_slice() {
        ["reply", hex, call, uart] => Ok(Exchange {
            reply: bytes(hex)?,
            call_cycles: call.parse()?,
            uart_cycles: uart.parse()?,
            timed_out: false,
        }),
        ["timeout", hex, uart] => Ok(Exchange {
            reply: bytes(hex)?,
            call_cycles: 0,
            uart_cycles: uart.parse()?,
            timed_out: true,
        }),
        _ => bail!("not a reply line"),
    }
}

fn cycles_to_us(c: u64) -> f64 {
    c as f64 * 1e6 / CLOCK_HZ as f64
}

/// The controller of a vehicle on a chip, with the link's counters.
pub struct ChipController {
    chip: Chip,
    report: ChipReport,
    /// Corrupt every reply from the n-th Sense on (n, byte, bit): tests only.
    corrupt_from: Option<(u64, u8, u8)>,
    /// Senses taken.
    senses: u64,
}

/// The grid points and a few others, on which the chip must agree with the
/// twin before it drives anything.
fn self_test_inputs() -> Vec<FixedInputs> {
    let mut v = Vec::new();
    for g in (0..=255u8).step_by(32) {
        for n in (0..=255u8).step_by(64) {
            for r in [0u8, 24, 40, 48, 100, 160, 200, 255] {
                v.push(FixedInputs {
                    goal_bearing: g,
                    neighbour_bearing: n,
                    neighbour_range: r,
                });
            }
        }
    }
    v
}

impl ChipController {
    /// Starts the chip for the vehicle of `spawn` (whose controller must be
    /// `fuzzy-fixed`) and checks that its firmware computes what the twin
    /// computes for the run's parameters.
    pub fn start(
        o: &ChipOptions,
        spawn: &SpawnRecord,
        corrupt_from: Option<(u64, u8, u8)>,
    ) -> anyhow::Result<Self> {
        if spawn.controller != ControllerKind::FuzzyFixed {
            bail!(
                "vehicle {}'s spawn record names {}, but a chip runs fuzzy-fixed: start the run with \
                 `scentswarm up --avr {}`, or name fuzzy-fixed for it in the scenario",
                spawn.id,
                spawn.controller,
                spawn.id
            );
        }
        let (law, _) = spawn
            .controller()
            .context("the spawn record's controller")?;
        let twin: FuzzyFixed = law
            .fuzzy_fixed()
            .map_err(|e| anyhow::anyhow!("the run's parameters have no fixed-point table: {e}"))?
            .clone();
        let mut chip = Chip::start(o)?;
        let inputs = self_test_inputs();
        for x in &inputs {
            let (_, r) = chip.call(*x)?;
            let got = r.with_context(|| format!("self-test at {x:?}"))?;
            let want = twin.evaluate(*x);
            if got != want {
                bail!(
                    "the firmware {} computes {got:?} mm/s at {x:?} where fuzzy-fixed with this run's \
                     parameters computes {want:?}: it was built for other parameters \
                     (`scentswarm export --format avr-firmware` builds it for the defaults)",
                    o.firmware.display()
                );
            }
        }
        tracing::info!(
            "vehicle {}: the chip ({}) agrees with fuzzy-fixed on {} self-test inputs",
            spawn.id,
            o.firmware.display(),
            inputs.len()
        );
        let report = ChipReport {
            mcu: "atmega328p".into(),
            clock_hz: CLOCK_HZ,
            baud: BAUD,
            firmware: o.firmware.display().to_string(),
            ..ChipReport::default()
        };
        Ok(Self {
            chip,
            report,
            corrupt_from,
            senses: 0,
        })
    }

    /// One attempt: the wheel speeds, or why not (counted).
    fn attempt(&mut self, x: FixedInputs) -> Option<[i16; 2]> {
        let (e, r) = match self.chip.call(x) {
            Ok(v) => v,
            Err(e) => {
                // The bridge itself failed: nothing more will come from it.
                tracing::error!("{e:#}");
                self.report.last_error = Some(format!("{e:#}"));
                self.report.timeouts += 1;
                return None;
            }
        };
        let r_ = &mut self.report;
        match r {
            Ok(u) => {
                r_.answers += 1;
                r_.cycles_last = e.call_cycles;
                r_.cycles_min = if r_.answers == 1 {
                    e.call_cycles
                } else {
                    r_.cycles_min.min(e.call_cycles)
                };
                r_.cycles_max = r_.cycles_max.max(e.call_cycles);
                r_.uart_us_last = cycles_to_us(e.uart_cycles);
                r_.uart_us_max = r_.uart_us_max.max(r_.uart_us_last);
                Some(u)
            }
            Err(err) => {
                match err {
                    CallError::Timeout(_) => r_.timeouts += 1,
                    CallError::Serial(_) => r_.frame_errors += 1,
                }
                tracing::warn!("chip: {err}");
                r_.last_error = Some(err.to_string());
                None
            }
        }
    }
}

impl Controller for ChipController {
    /// Never used by the agent (which calls `try_command`): a vehicle the
    /// chip cannot answer for is stopped.
    fn command(&mut self, m: &Measurement) -> WheelSpeeds {
        self.try_command(m).unwrap_or_default()
    }

    fn try_command(&mut self, m: &Measurement) -> Option<WheelSpeeds> {
        self.senses += 1;
        if let Some((from, byte, bit)) = self.corrupt_from
            && self.senses >= from
        {
            if let Err(e) = self.chip.corrupt_replies(byte, bit) {
                tracing::error!("{e:#}");
            }
            self.corrupt_from = None;
            tracing::warn!(
                "the chip's replies are corrupted from Sense {from} on (a test's wire fault)"
            );
        }
        let x = FixedInputs::quantise(m);
        let first = self.attempt(x);
        let u = match first {
            Some(u) => Some(u),
            None => {
                self.report.retries += 1;
                self.attempt(x)
            }
        };
        u.map(wheel_speeds)
    }

    fn chip(&self) -> Option<ChipReport> {
        Some(self.report.clone())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bridge_lines_parse() {
        let e = parse_exchange("reply 5a0000c1ff2500bd 1338 41089").expect("parses");
        assert_eq!(e.reply.len(), 8);
        assert_eq!(
            (e.call_cycles, e.uart_cycles, e.timed_out),
            (1338, 41089, false)
        );
        let t = parse_exchange("timeout - 200000").expect("parses");
        assert!(t.timed_out && t.reply.is_empty());
        assert!(parse_exchange("reply zz 1 2").is_err());
        assert!(parse_exchange("ready atmega328p 16000000").is_err());
    }
}
