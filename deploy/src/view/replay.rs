//! A run directory read back for the page: `scenario.toml` for the scene,
//! `trajectory.csv` for every sample, `events.jsonl` for the timeline and for
//! each vehicle's status (gone between its agent's leaving and joining, stale
//! between a stale stop and a resume, cut in a sample where a partition dropped
//! its messages). Works on finished and interrupted runs alike: whatever samples
//! are on disk are shown.

use super::frame::{ViewFrame, ViewSense};
use anyhow::{Context, bail};
use scentswarm_common::faults::DropReason;
use scentswarm_common::protocol::{Frame, FrameVehicle, Scene, VehicleStatus};
use scentswarm_common::scenario::file;
use scentswarm_world::Event;
use serde::Serialize;
use std::collections::HashMap;
use std::path::Path;

/// One mark on the timeline.
#[derive(Debug, Clone, Serialize)]
pub struct Mark {
    /// Simulated time, s.
    pub t: f64,
    /// `collision`, `stale`, `resumed`, `joined`, `left`, `fault_started`,
    /// `fault_ended`, `run_resumed` or `interrupted`.
    pub kind: &'static str,
    /// One line for a person.
    pub text: String,
    /// The fault's index, for `fault_started` and `fault_ended`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fault: Option<usize>,
}

/// The swarm's metrics over the run, one entry per sample, for the plots.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Series {
    /// Simulated time, s.
    pub t: Vec<f64>,
    /// Mean distance of the points P to the goal, m.
    pub mean_goal_distance: Vec<f64>,
    /// Smallest centre distance, m.
    pub min_separation: Vec<Option<f64>>,
    /// Messages lost in the sample.
    pub lost: Vec<u32>,
    /// Each time two vehicles came closer than the near-miss distance:
    /// `[t, a, b, x, y, d]` at the pair's nearest approach, `t` when it began
    /// (a collision when `d` is under two body radii).
    pub close: Vec<(f64, u32, u32, f64, f64, f64)>,
}

/// A run directory in memory.
#[derive(Debug)]
pub struct Replay {
    /// The run's name (its directory's name).
    pub run: String,
    /// What the page needs to draw it.
    pub scene: Scene,
    /// Every sample on disk, in order.
    frames: Vec<Frame>,
    senses: Vec<Vec<ViewSense>>,
    /// The timeline's marks.
    pub marks: Vec<Mark>,
    /// The plots' data.
    pub series: Series,
}

/// Statuses over time, from the events.
#[derive(Debug, Default)]
struct Statuses {
    /// (t, id, status, entering): the vehicle enters (true) or leaves (false)
    /// `Stale` or `Gone` at time t.
    changes: Vec<(f64, u32, VehicleStatus, bool)>,
    /// Vehicles a partition cut off at a time.
    cut: HashMap<u64, Vec<u32>>,
}

fn mark(event: &Event) -> Option<Mark> {
    let (t, kind, text) = match event {
        Event::Collision { t, a, b, .. } => (*t, "collision", format!("collision {a}–{b}")),
        Event::StaleStop { t, id } => (*t, "stale", format!("vehicle {id} stopped (stale)")),
        Event::Resumed { t, id } => (*t, "resumed", format!("vehicle {id} resumed")),
        Event::AgentJoined { t, id } => (*t, "joined", format!("agent {id} joined")),
        Event::AgentLeft { t, id } => (*t, "left", format!("agent {id} left")),
        Event::FaultStarted { t, fault, kind } => (
            *t,
            "fault_started",
            format!("fault {fault} ({kind:?}) started"),
        ),
        Event::FaultEnded { t, fault, kind } => {
            (*t, "fault_ended", format!("fault {fault} ({kind:?}) ended"))
        }
        Event::RunResumed { t, tick } => (
            *t,
            "run_resumed",
            format!("world resumed from sample {tick}"),
        ),
        Event::RunInterrupted { t } => (*t, "interrupted", "run interrupted".to_string()),
        _ => return None,
    };
    let fault = match event {
        Event::FaultStarted { fault, .. } | Event::FaultEnded { fault, .. } => Some(*fault),
        _ => None,
    };
    Some(Mark {
        t,
        kind,
        text: text.to_lowercase(),
        fault,
    })
}

/// The events of `dir` (none when it has no events.jsonl), their marks and the statuses they imply.
fn read_events(dir: &Path, period: f64) -> anyhow::Result<(Vec<Mark>, Statuses)> {
    let path = dir.join("events.jsonl");
    let Ok(text) = std::fs::read_to_string(&path) else {
        return Ok((Vec::new(), Statuses::default()));
    };
    let (mut marks, mut st) = (Vec::new(), Statuses::default());
    for (n, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let event: Event = match serde_json::from_str(line) {
            Ok(e) => e,
            // The last line of an interrupted run may be cut short.
            Err(_) if n + 1 == text.lines().count() => break,
            Err(e) => bail!("{} line {}: not an event: {e}", path.display(), n + 1),
        };
        match &event {
            Event::StaleStop { t, id } => st.changes.push((*t, id.0, VehicleStatus::Stale, true)),
            Event::Resumed { t, id } => st.changes.push((*t, id.0, VehicleStatus::Stale, false)),
            Event::AgentLeft { t, id } => st.changes.push((*t, id.0, VehicleStatus::Gone, true)),
            Event::AgentJoined { t, id } => st.changes.push((*t, id.0, VehicleStatus::Gone, false)),
            Event::MessageDropped {
                t,
                id,
                reason: DropReason::Partition,
                ..
            } => st.cut.entry(tick_of(*t, period)).or_default().push(id.0),
            _ => {}
        }
        marks.extend(mark(&event));
    }
    st.changes.sort_by(|a, b| a.0.total_cmp(&b.0));
    Ok((marks, st))
}

fn tick_of(t: f64, period: f64) -> u64 {
    (t / period).round() as u64
}

/// A trajectory.csv field as a number; the error names the row.
fn num(rec: &csv::StringRecord, i: usize, row: usize) -> anyhow::Result<f64> {
    let s = rec.get(i).unwrap_or("");
    s.parse::<f64>().with_context(|| {
        format!(
            "trajectory.csv row {row}, column {}: '{s}' is not a number",
            i + 1
        )
    })
}

fn opt(rec: &csv::StringRecord, i: usize, row: usize) -> anyhow::Result<Option<f64>> {
    match rec.get(i) {
        Some("") | None => Ok(None),
        Some(_) => num(rec, i, row).map(Some),
    }
}

/// A vehicle's row (without status and neighbour) and what it measured.
fn vehicle_row(
    rec: &csv::StringRecord,
    row: usize,
) -> anyhow::Result<(f64, FrameVehicle, ViewSense)> {
    let id = rec.get(1).unwrap_or("");
    let v = FrameVehicle {
        id: id
            .parse()
            .with_context(|| format!("trajectory.csv row {row}: '{id}' is not a vehicle id"))?,
        x_c: num(rec, 2, row)?,
        y_c: num(rec, 3, row)?,
        theta: num(rec, 4, row)?,
        x_p: num(rec, 5, row)?,
        y_p: num(rec, 6, row)?,
        u: [num(rec, 7, row)?, num(rec, 8, row)?],
        neighbour: None,
        status: VehicleStatus::Running,
        sense_lost: num(rec, 12, row)? != 0.0,
        cmd_lost: num(rec, 13, row)? != 0.0,
    };
    let sense = (num(rec, 9, row)?, opt(rec, 10, row)?, opt(rec, 11, row)?);
    Ok((num(rec, 0, row)?, v, sense))
}

/// The samples of trajectory.csv (whose presence [`Replay::load`] checked).
fn read_trajectory(dir: &Path, period: f64) -> anyhow::Result<(Vec<Frame>, Vec<Vec<ViewSense>>)> {
    let path = dir.join("trajectory.csv");
    let mut reader =
        csv::Reader::from_path(&path).with_context(|| format!("cannot read {}", path.display()))?;
    let (mut frames, mut senses): (Vec<Frame>, Vec<Vec<ViewSense>>) = (Vec::new(), Vec::new());
    let mut rec = csv::StringRecord::new();
    let mut row = 1;
    loop {
        match reader.read_record(&mut rec) {
            Ok(false) => break,
            Ok(true) => {}
            // An interrupted run's last row may be cut short: stop there.
            Err(_) => break,
        }
        row += 1;
        if rec.len() != 14 {
            break;
        }
        let (t, v, s) = vehicle_row(&rec, row)?;
        match frames.last_mut() {
            Some(f) if f.t == t => {
                f.vehicles.push(v);
                if let Some(last) = senses.last_mut() {
                    last.push(s);
                }
            }
            _ => {
                frames.push(Frame {
                    tick: tick_of(t, period),
                    t,
                    vehicles: vec![v],
                });
                senses.push(vec![s]);
            }
        }
    }
    if frames.is_empty() {
        bail!("{} holds no samples", path.display());
    }
    // A sample cut short at the end of an interrupted run is left out.
    let n = frames[0].vehicles.len();
    while frames.last().is_some_and(|f| f.vehicles.len() != n) {
        frames.pop();
        senses.pop();
    }
    Ok((frames, senses))
}

impl Replay {
    /// Reads run directory `dir`; the error names what is missing or malformed.
    pub fn load(dir: &Path) -> anyhow::Result<Self> {
        if !dir.is_dir() {
            bail!("{}: no such run directory", dir.display());
        }
        if !dir.join("trajectory.csv").is_file() {
            bail!(
                "{} has no trajectory.csv: it is not a run directory (sim, up and world write one)",
                dir.display()
            );
        }
        let scenario_path = dir.join("scenario.toml");
        if !scenario_path.is_file() {
            bail!(
                "{} has no scenario.toml: it is not a run directory (sim, up and world write one)",
                dir.display()
            );
        }
        let scenario = file::load(&scenario_path)
            .with_context(|| format!("cannot read {}", scenario_path.display()))?;
        let scene = Scene::of(&scenario);
        let (mut frames, senses) = read_trajectory(dir, scene.sample_period_s)?;
        let (marks, statuses) = read_events(dir, scene.sample_period_s)?;
        apply_statuses(&mut frames, &statuses);
        let series = series(&frames, &scene);
        let run = dir
            .canonicalize()
            .ok()
            .and_then(|d| d.file_name().map(|n| n.to_string_lossy().into_owned()))
            .unwrap_or_else(|| dir.display().to_string());
        Ok(Self {
            run,
            scene,
            frames,
            senses,
            marks,
            series,
        })
    }

    /// How many samples it holds.
    pub fn len(&self) -> usize {
        self.frames.len()
    }

    /// Whether it holds no samples (never, once loaded).
    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }

    /// The page's frames of samples `from..from + count` (by position).
    pub fn frames(&self, from: usize, count: usize) -> Vec<ViewFrame> {
        let end = from.saturating_add(count).min(self.frames.len());
        (from.min(end)..end)
            .map(|k| {
                let mut f = self.frames[k].clone();
                set_neighbours(&mut f, &self.senses[k]);
                let mut v = ViewFrame::of(&f, &self.scene);
                v.sense = Some(self.senses[k].clone());
                v
            })
            .collect()
    }
}

/// Each vehicle's status at each sample, from the events' changes.
fn apply_statuses(frames: &mut [Frame], st: &Statuses) {
    let mut flags: HashMap<u32, (bool, bool)> = HashMap::new();
    let mut next = 0;
    for f in frames.iter_mut() {
        while next < st.changes.len() && st.changes[next].0 <= f.t {
            let (_, id, s, on) = st.changes[next];
            let e = flags.entry(id).or_default();
            if s == VehicleStatus::Gone {
                e.0 = on;
            } else {
                e.1 = on;
            }
            next += 1;
        }
        let cut = st.cut.get(&f.tick);
        for v in &mut f.vehicles {
            let (gone, stale) = flags.get(&v.id).copied().unwrap_or_default();
            v.status = if gone {
                VehicleStatus::Gone
            } else if cut.is_some_and(|c| c.contains(&v.id)) {
                VehicleStatus::Cut
            } else if stale {
                VehicleStatus::Stale
            } else {
                VehicleStatus::Running
            };
        }
    }
}

/// The neighbour each vehicle sensed: the nearest controlled point (lowest id
/// on a tie, spec §2), for vehicles whose row has a contact.
fn set_neighbours(f: &mut Frame, senses: &[ViewSense]) {
    let points: Vec<(u32, f64, f64)> = f.vehicles.iter().map(|v| (v.id, v.x_p, v.y_p)).collect();
    for (i, v) in f.vehicles.iter_mut().enumerate() {
        if senses.get(i).is_none_or(|s| s.1.is_none()) {
            continue;
        }
        let mut best: Option<(f64, u32)> = None;
        for (j, &(id, x, y)) in points.iter().enumerate() {
            if j == i {
                continue;
            }
            let d2 = (x - v.x_p).powi(2) + (y - v.y_p).powi(2);
            if best.is_none_or(|(b, bid)| d2 < b || (d2 == b && id < bid)) {
                best = Some((d2, id));
            }
        }
        v.neighbour = best.map(|b| b.1);
    }
}

/// The plots' data of every sample.
fn series(frames: &[Frame], scene: &Scene) -> Series {
    let mut s = Series::default();
    // Pairs close in the previous sample → their entry in `s.close`.
    let mut open: HashMap<(u32, u32), usize> = HashMap::new();
    for f in frames {
        let v = ViewFrame::of(f, scene);
        s.t.push(v.t);
        s.mean_goal_distance.push(v.mean_goal_distance);
        s.min_separation.push(v.min_separation);
        s.lost.push(v.lost);
        let mut now = HashMap::with_capacity(v.close.len());
        for &(a, b, x, y, d) in &v.close {
            let at = match open.get(&(a, b)) {
                Some(&i) => {
                    if d < s.close[i].5 {
                        s.close[i] = (s.close[i].0, a, b, x, y, d);
                    }
                    i
                }
                None => {
                    s.close.push((v.t, a, b, x, y, d));
                    s.close.len() - 1
                }
            };
            now.insert((a, b), at);
        }
        open = now;
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(tick: u64, ids: &[u32]) -> Frame {
        Frame {
            tick,
            t: tick as f64,
            vehicles: ids
                .iter()
                .map(|&id| FrameVehicle {
                    id,
                    x_c: 0.0,
                    y_c: 0.0,
                    theta: 0.0,
                    x_p: f64::from(id),
                    y_p: 0.0,
                    u: [0.0; 2],
                    neighbour: None,
                    status: VehicleStatus::Running,
                    sense_lost: false,
                    cmd_lost: false,
                })
                .collect(),
        }
    }

    #[test]
    fn statuses_follow_the_events() {
        let mut frames: Vec<Frame> = (0..6).map(|k| frame(k, &[0, 1])).collect();
        let st = Statuses {
            changes: vec![
                (1.0, 0, VehicleStatus::Stale, true),
                (2.0, 1, VehicleStatus::Gone, true),
                (3.0, 0, VehicleStatus::Stale, false),
                (4.0, 1, VehicleStatus::Gone, false),
            ],
            cut: HashMap::from([(5, vec![0])]),
        };
        apply_statuses(&mut frames, &st);
        let of = |k: usize, i: usize| frames[k].vehicles[i].status;
        use VehicleStatus::*;
        let want = [
            [Running, Running],
            [Stale, Running],
            [Stale, Gone],
            [Running, Gone],
            [Running, Running],
            [Cut, Running],
        ];
        for (k, w) in want.iter().enumerate() {
            assert_eq!([of(k, 0), of(k, 1)], *w, "sample {k}");
        }
    }

    #[test]
    fn a_contact_gets_the_nearest_neighbour_lowest_id_on_a_tie() {
        let mut f = frame(0, &[0, 1, 2]);
        // 0 at x=0, 1 at x=1, 2 at x=2: vehicle 1 is equally near 0 and 2.
        let senses = vec![(0.0, Some(1.0), Some(0.0)); 3];
        set_neighbours(&mut f, &senses);
        let n: Vec<Option<u32>> = f.vehicles.iter().map(|v| v.neighbour).collect();
        assert_eq!(n, vec![Some(1), Some(0), Some(1)]);
        let mut g = frame(0, &[0, 1]);
        set_neighbours(&mut g, &[(0.0, None, None), (0.0, Some(1.0), Some(0.0))]);
        assert_eq!(g.vehicles[0].neighbour, None);
    }
}
