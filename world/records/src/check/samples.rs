//! trajectory.csv read row by row into one slot per vehicle per sample, with
//! every missing, repeated, misplaced or malformed row a violation. The
//! checker reads the records on its own, by column position, on purpose: it
//! shares no reading code with the writer it judges, only the format's
//! header.

use super::Found;
use crate::rundir::RunDir;
use crate::trajectory::{TRAJECTORY_COLUMNS, TRAJECTORY_HEADER};
use anyhow::{Context, bail};
use scentswarm_model::WheelSpeeds;
use scentswarm_model::kinematics::Pose;
use scentswarm_model::scenario::Scenario;
use std::collections::HashMap;
use std::path::Path;

/// One vehicle at one sample, as trajectory.csv recorded it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Row {
    /// Its line in trajectory.csv (the header is line 1).
    pub line: usize,
    /// The true pose.
    pub pose: Pose,
    /// The controlled point P.
    pub p: (f64, f64),
    /// The command held over the coming interval.
    pub u: WheelSpeeds,
    /// This sample's Sense was lost.
    pub sense_lost: bool,
    /// This sample's Cmd was lost.
    pub cmd_lost: bool,
}

/// Every row in its slot: `slots[k][i]` is vehicle `i` (scenario order) at sample `k`.
#[derive(Debug, Default)]
pub(crate) struct Table {
    pub slots: Vec<Vec<Option<Row>>>,
    /// Each vehicle id's index in scenario order.
    index: HashMap<u32, usize>,
}

impl Table {
    /// The scenario-order index of vehicle `id`, if it is in the scenario.
    pub fn index_of(&self, id: u32) -> Option<usize> {
        self.index.get(&id).copied()
    }

    /// Samples held (the last sample's index + 1).
    pub fn ticks(&self) -> u64 {
        self.slots.len() as u64
    }

    /// Each sample k with the next, for every vehicle recorded at both.
    pub fn intervals(&self) -> impl Iterator<Item = (usize, &[Option<Row>], &[Option<Row>])> {
        self.slots
            .windows(2)
            .enumerate()
            .map(|(k, w)| (k, w[0].as_slice(), w[1].as_slice()))
    }

    /// Every row recorded.
    pub fn rows(&self) -> impl Iterator<Item = (usize, &Row)> {
        self.slots
            .iter()
            .flat_map(|s| s.iter().enumerate())
            .filter_map(|(i, r)| r.as_ref().map(|r| (i, r)))
    }
}

fn field(rec: &csv::StringRecord, i: usize, line: usize) -> Result<f64, String> {
    let s = rec.get(i).unwrap_or("");
    match s.parse::<f64>() {
        Ok(x) if x.is_finite() => Ok(x),
        _ => Err(format!(
            "trajectory.csv line {line}, column {}: '{s}' is not a finite number",
            i + 1
        )),
    }
}

/// A row's tick, vehicle id and contents.
fn parse(rec: &csv::StringRecord, line: usize, period: f64) -> Result<(u64, u32, Row), String> {
    if rec.len() != TRAJECTORY_COLUMNS {
        return Err(format!(
            "trajectory.csv line {line} has {} fields, not {TRAJECTORY_COLUMNS}",
            rec.len()
        ));
    }
    let t = field(rec, 0, line)?;
    let k = (t / period).round();
    if t < 0.0 || (t - k * period).abs() > 1e-9 * period.max(t) {
        return Err(format!(
            "trajectory.csv line {line}: t = {t} s is not a sample time (a multiple of {period} s)"
        ));
    }
    let id_text = rec.get(1).unwrap_or("");
    let id: u32 = id_text
        .parse()
        .map_err(|_| format!("trajectory.csv line {line}: '{id_text}' is not a vehicle id"))?;
    let f = |i| field(rec, i, line);
    let flag = |i| f(i).map(|x| x != 0.0);
    let row = Row {
        line,
        pose: Pose {
            x_c: f(2)?,
            y_c: f(3)?,
            theta: f(4)?,
        },
        p: (f(5)?, f(6)?),
        u: WheelSpeeds::new(f(7)?, f(8)?),
        sense_lost: flag(12)?,
        cmd_lost: flag(13)?,
    };
    Ok((k as u64, id, row))
}

/// A reader of trajectory.csv at `path` past its header, which it checks;
/// rows may have any number of fields (each is judged).
fn open(path: &Path) -> anyhow::Result<csv::Reader<std::fs::File>> {
    let file =
        std::fs::File::open(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut reader = csv::ReaderBuilder::new().flexible(true).from_reader(file);
    let header = reader
        .headers()
        .with_context(|| format!("cannot read {}", path.display()))?;
    if header.iter().collect::<Vec<_>>().join(",") != TRAJECTORY_HEADER {
        bail!(
            "{}: the header is not trajectory.csv's ({TRAJECTORY_HEADER})",
            path.display()
        );
    }
    Ok(reader)
}

/// Reads `dir`'s trajectory.csv. `finished` is the sample count that
/// run_finished gives: the table then holds exactly that many samples.
pub(crate) fn read(
    dir: &Path,
    scenario: &Scenario,
    finished: Option<u64>,
    found: &mut Found,
) -> anyhow::Result<Table> {
    let path = RunDir::new(dir).trajectory();
    let mut reader = open(&path)?;
    let mut table = Table {
        slots: Vec::new(),
        index: scenario
            .vehicles
            .iter()
            .enumerate()
            .map(|(i, v)| (v.id.0, i))
            .collect(),
    };
    let n = table.index.len();
    let mut latest = 0u64;
    let mut rec = csv::StringRecord::new();
    let mut line = 1;
    loop {
        match reader.read_record(&mut rec) {
            Ok(true) => {}
            Ok(false) => break,
            Err(e) => {
                found.add(format!("trajectory.csv after line {line}: {e}"));
                break;
            }
        }
        line += 1;
        let (k, id, row) = match parse(&rec, line, scenario.sample_period_s) {
            Ok(r) => r,
            Err(what) => {
                found.add(what);
                continue;
            }
        };
        let Some(i) = table.index_of(id) else {
            found.add(format!(
                "trajectory.csv line {line}: vehicle {id} is not in the scenario"
            ));
            continue;
        };
        if k < latest {
            found.add(format!(
                "trajectory.csv line {line}: vehicle {id}'s sample {k} comes after sample {latest} (out of order)"
            ));
        }
        latest = latest.max(k);
        if table.slots.len() <= k as usize {
            table.slots.resize(k as usize + 1, vec![None; n]);
        }
        match &table.slots[k as usize][i] {
            Some(first) => found.add(format!(
                "vehicle {id} has sample {k} twice (trajectory.csv lines {} and {line})",
                first.line
            )),
            None => table.slots[k as usize][i] = Some(row),
        }
    }
    judge_complete(&table, scenario, finished, found);
    Ok(table)
}

/// Every slot up to the run's last sample filled; nothing after it.
fn judge_complete(table: &Table, scenario: &Scenario, finished: Option<u64>, found: &mut Found) {
    let held = table.ticks();
    let want = finished.unwrap_or(held);
    if held > want {
        found.add(format!(
            "trajectory.csv holds {held} samples but run_finished says {want}"
        ));
    }
    for (k, slot) in table.slots.iter().enumerate().take(want as usize) {
        let missing: Vec<String> = scenario
            .vehicles
            .iter()
            .zip(slot)
            .filter(|(_, r)| r.is_none())
            .map(|(v, _)| v.id.to_string())
            .collect();
        match missing.len() {
            0 => {}
            m if m == slot.len() => found.add(format!("sample {k} is missing for every vehicle")),
            _ => found.add(format!(
                "sample {k} is missing for vehicle{} {}",
                if missing.len() == 1 { "" } else { "s" },
                missing.join(", ")
            )),
        }
    }
    if want > held {
        found.add(format!(
            "samples {held} to {} are missing for every vehicle (run_finished says {want} samples)",
            want - 1
        ));
    }
}
