//! A run directory read back: `scenario.toml`, every sample of `trajectory.csv`
//! as a [`Frame`] and every line of `events.jsonl`, put in one order by a
//! [`Timeline`] that also gives each vehicle its link status at each sample
//! (gone between its agent's leaving and joining, stale between a stale stop
//! and a resume, cut in a sample where a partition dropped its messages).
//!
//! The web view's replay and run.mcap (written live or exported later) read a
//! run through this one path. It works on finished and interrupted runs alike:
//! a row or a sample cut short at the end of the records is left out.

use crate::events::Event;
use anyhow::{Context, bail};
use scentswarm_model::faults::DropReason;
use scentswarm_model::scenario::{Scenario, file};
use scentswarm_model::sensing::{Measurement, NeighbourContact};
use scentswarm_protocol::{Frame, FrameVehicle, Scene, VehicleStatus};
use std::collections::{HashMap, HashSet, VecDeque};
use std::path::Path;

/// Header of trajectory.csv.
pub const TRAJECTORY_HEADER: &str =
    "t,id,x_c,y_c,theta,x_p,y_p,u1,u2,phi,range,alpha,sense_lost,cmd_lost";

/// What a timeline hands on, in the run's order.
#[derive(Debug, Clone, PartialEq)]
pub enum Item {
    /// Line `line` (from 1) of events.jsonl.
    Event {
        /// Its line in events.jsonl, from 1.
        line: usize,
        /// The event.
        event: Event,
    },
    /// One sample, with every vehicle's status set.
    Frame(Frame),
}

/// Puts a run's events and samples in one order, the same whether they come
/// live from a run or are read back from its records: each sample after every
/// event up to its time, and each vehicle's status in it from those events.
///
/// It holds one sample back: an event of time ≤ t_k recorded after sample k
/// (an agent's leaving noticed between samples) still comes before it.
#[derive(Debug, Default)]
pub struct Timeline {
    pending: VecDeque<(usize, Event)>,
    held: Option<Frame>,
    lines: usize,
    period: f64,
    gone: HashSet<u32>,
    stale: HashSet<u32>,
    cut: HashMap<u64, Vec<u32>>,
}

impl Timeline {
    /// A timeline for a run with sample period `period` s.
    pub fn new(period: f64) -> Self {
        Self {
            period,
            ..Self::default()
        }
    }

    /// Takes the run's next event (the next line of events.jsonl).
    pub fn event(&mut self, event: Event) {
        self.lines += 1;
        self.pending.push_back((self.lines, event));
    }

    /// Takes the run's next sample; hands on the previous one and the events before it.
    pub fn frame(&mut self, frame: Frame, out: &mut impl FnMut(Item)) {
        if let Some(prev) = self.held.replace(frame) {
            self.release(prev, out);
        }
    }

    /// Hands on the sample held back and every event left.
    pub fn finish(mut self, out: &mut impl FnMut(Item)) {
        if let Some(prev) = self.held.take() {
            self.release(prev, out);
        }
        while let Some((line, event)) = self.pending.pop_front() {
            self.note(&event);
            out(Item::Event { line, event });
        }
    }

    fn release(&mut self, mut f: Frame, out: &mut impl FnMut(Item)) {
        while self.pending.front().is_some_and(|(_, e)| e.t() <= f.t) {
            let Some((line, event)) = self.pending.pop_front() else {
                break;
            };
            self.note(&event);
            out(Item::Event { line, event });
        }
        let cut = self.cut.remove(&f.tick).unwrap_or_default();
        for v in &mut f.vehicles {
            v.status = if self.gone.contains(&v.id) {
                VehicleStatus::Gone
            } else if cut.contains(&v.id) {
                VehicleStatus::Cut
            } else if self.stale.contains(&v.id) {
                VehicleStatus::Stale
            } else {
                VehicleStatus::Running
            };
        }
        out(Item::Frame(f));
    }

    fn note(&mut self, event: &Event) {
        match event {
            Event::StaleStop { id, .. } => {
                self.stale.insert(id.0);
            }
            Event::Resumed { id, .. } => {
                self.stale.remove(&id.0);
            }
            Event::AgentLeft { id, .. } => {
                self.gone.insert(id.0);
            }
            Event::AgentJoined { id, .. } => {
                self.gone.remove(&id.0);
            }
            Event::MessageDropped {
                t,
                id,
                reason: DropReason::Partition,
                ..
            } => {
                let tick = (t / self.period).round() as u64;
                let ids = self.cut.entry(tick).or_default();
                if !ids.contains(&id.0) {
                    ids.push(id.0);
                }
            }
            _ => {}
        }
    }
}

/// A run directory's records, read back.
#[derive(Debug, Clone)]
pub struct RunRecords {
    /// The resolved scenario.
    pub scenario: Scenario,
    /// scenario.toml as it is on disk.
    pub scenario_toml: String,
    /// What a viewer needs to draw the run.
    pub scene: Scene,
    /// Every whole sample of trajectory.csv, in order (statuses not yet set:
    /// a [`Timeline`] sets them).
    pub frames: Vec<Frame>,
    /// Every event of events.jsonl (none when it has none).
    pub events: Vec<Event>,
}

/// A run directory's scenario, with its samples read as they are needed: a
/// week-long run is streamed through a [`Timeline`] in the memory of one
/// sample (and its events).
#[derive(Debug, Clone)]
pub struct RunStream {
    /// The resolved scenario.
    pub scenario: Scenario,
    /// scenario.toml as it is on disk.
    pub scenario_toml: String,
    /// What a viewer needs to draw the run.
    pub scene: Scene,
    dir: std::path::PathBuf,
    /// Bytes of trajectory.csv and events.jsonl to read (a resumed run reads
    /// what its checkpoint kept, not what the world appends meanwhile).
    lengths: Option<(u64, u64)>,
}

impl RunStream {
    /// Opens run directory `dir`; the error names what is missing or malformed.
    pub fn open(dir: &Path) -> anyhow::Result<Self> {
        if !dir.is_dir() {
            bail!("{}: no such run directory", dir.display());
        }
        for name in ["trajectory.csv", "scenario.toml"] {
            if !dir.join(name).is_file() {
                bail!(
                    "{} has no {name}: it is not a run directory (sim, up and world write one)",
                    dir.display()
                );
            }
        }
        let scenario_path = dir.join("scenario.toml");
        let scenario_toml = std::fs::read_to_string(&scenario_path)
            .with_context(|| format!("cannot read {}", scenario_path.display()))?;
        let scenario = file::load(&scenario_path)
            .with_context(|| format!("cannot read {}", scenario_path.display()))?;
        let scene = Scene::of(&scenario);
        Ok(Self {
            scenario,
            scenario_toml,
            scene,
            dir: dir.to_path_buf(),
            lengths: None,
        })
    }

    /// [`RunStream::open`], reading only the first `csv_len` bytes of
    /// trajectory.csv and `events_len` of events.jsonl.
    pub fn open_upto(dir: &Path, csv_len: u64, events_len: u64) -> anyhow::Result<Self> {
        Ok(Self {
            lengths: Some((csv_len, events_len)),
            ..Self::open(dir)?
        })
    }

    /// Feeds every sample and event into `timeline` as [`RunRecords::feed`]
    /// does, one sample at a time; returns the samples fed.
    pub fn feed(&self, timeline: &mut Timeline, out: &mut impl FnMut(Item)) -> anyhow::Result<u64> {
        let (csv_len, events_len) = self.lengths.unwrap_or((u64::MAX, u64::MAX));
        let mut events = read_events(&self.dir, events_len)?.into_iter().peekable();
        let mut samples = 0;
        for_each_frame(&self.dir, &self.scene, csv_len, |f| {
            while let Some(e) = events.next_if(|e| e.t() <= f.t) {
                timeline.event(e);
            }
            samples += 1;
            timeline.frame(f, out);
        })?;
        for e in events {
            timeline.event(e);
        }
        Ok(samples)
    }
}

impl RunRecords {
    /// Reads run directory `dir`; the error names what is missing or malformed.
    pub fn read(dir: &Path) -> anyhow::Result<Self> {
        let head = RunStream::open(dir)?;
        let mut frames = Vec::new();
        for_each_frame(dir, &head.scene, u64::MAX, |f| frames.push(f))?;
        let events = read_events(dir, u64::MAX)?;
        Ok(Self {
            scenario: head.scenario,
            scenario_toml: head.scenario_toml,
            scene: head.scene,
            frames,
            events,
        })
    }

    /// Everything in the run's order through a fresh [`Timeline`]: each event
    /// just before the first sample at or after its time.
    pub fn replay(self, out: &mut impl FnMut(Item)) {
        let mut timeline = Timeline::new(self.scene.sample_period_s);
        self.feed(&mut timeline, out);
        timeline.finish(out);
    }

    /// Feeds every record into `timeline` (which goes on taking a run's live
    /// samples after them: a resumed run).
    pub fn feed(self, timeline: &mut Timeline, out: &mut impl FnMut(Item)) {
        let mut events = self.events.into_iter().peekable();
        for f in self.frames {
            while let Some(e) = events.next_if(|e| e.t() <= f.t) {
                timeline.event(e);
            }
            timeline.frame(f, out);
        }
        for e in events {
            timeline.event(e);
        }
    }
}

/// The events of `dir` in the first `len` bytes of events.jsonl (none when it
/// has no events.jsonl).
fn read_events(dir: &Path, len: u64) -> anyhow::Result<Vec<Event>> {
    use std::io::Read;
    let path = dir.join("events.jsonl");
    let mut text = String::new();
    let Ok(file) = std::fs::File::open(&path) else {
        return Ok(Vec::new());
    };
    file.take(len)
        .read_to_string(&mut text)
        .with_context(|| format!("cannot read {}", path.display()))?;
    let count = text.lines().count();
    let mut events = Vec::new();
    for (n, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        match serde_json::from_str(line) {
            Ok(e) => events.push(e),
            // The last line of an interrupted run may be cut short.
            Err(_) if n + 1 == count => break,
            Err(e) => bail!("{} line {}: not an event: {e}", path.display(), n + 1),
        }
    }
    Ok(events)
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

/// A vehicle's row (its neighbour not yet found, its status running) and its time.
fn vehicle_row(rec: &csv::StringRecord, row: usize) -> anyhow::Result<(f64, FrameVehicle)> {
    let id = rec.get(1).unwrap_or("");
    let contact = match (opt(rec, 10, row)?, opt(rec, 11, row)?) {
        (Some(range_m), Some(bearing)) => Some(NeighbourContact { range_m, bearing }),
        _ => None,
    };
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
        sense: Measurement {
            goal_bearing: num(rec, 9, row)?,
            contact,
        },
        status: VehicleStatus::Running,
        sense_lost: num(rec, 12, row)? != 0.0,
        cmd_lost: num(rec, 13, row)? != 0.0,
    };
    Ok((num(rec, 0, row)?, v))
}

/// A reader of trajectory.csv at `path` past its header, which it checks;
/// `flexible` lets rows have any number of fields (for a checker to judge).
pub(crate) fn open_trajectory(
    path: &Path,
    flexible: bool,
    len: u64,
) -> anyhow::Result<csv::Reader<std::io::Take<std::fs::File>>> {
    use std::io::Read;
    let file =
        std::fs::File::open(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut reader = csv::ReaderBuilder::new()
        .flexible(flexible)
        .from_reader(file.take(len));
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

/// Hands on the whole samples of trajectory.csv in order, each vehicle's
/// sensed neighbour found, holding one sample at a time.
fn for_each_frame(
    dir: &Path,
    scene: &Scene,
    len: u64,
    mut each: impl FnMut(Frame),
) -> anyhow::Result<()> {
    let path = dir.join("trajectory.csv");
    let mut reader = open_trajectory(&path, false, len)?;
    let n = scene.ids.len();
    let mut current: Option<Frame> = None;
    let (mut whole, mut rows) = (0u64, 0u64);
    let mut rec = csv::StringRecord::new();
    let mut row = 1;
    let mut emit = |mut f: Frame, each: &mut dyn FnMut(Frame)| {
        set_neighbours(&mut f);
        whole += 1;
        each(f);
    };
    // An interrupted run's last row may be cut short: stop there.
    while let Ok(true) = reader.read_record(&mut rec) {
        row += 1;
        if rec.len() != 14 {
            break;
        }
        let (t, v) = vehicle_row(&rec, row)?;
        rows += 1;
        match &mut current {
            Some(f) if f.t == t => f.vehicles.push(v),
            _ => {
                let next = Frame {
                    tick: (t / scene.sample_period_s).round() as u64,
                    t,
                    vehicles: vec![v],
                };
                if let Some(done) = current.replace(next) {
                    emit(done, &mut each);
                }
            }
        }
    }
    // A sample cut short at the end of an interrupted run is left out.
    if let Some(last) = current.filter(|f| f.vehicles.len() == n) {
        emit(last, &mut each);
    }
    if rows == 0 {
        bail!("{} holds no samples", path.display());
    }
    if whole == 0 {
        bail!(
            "{} holds no whole sample of the scenario's {n} vehicles",
            path.display()
        );
    }
    Ok(())
}

/// The neighbour each vehicle sensed: the nearest controlled point (lowest id
/// on a tie, spec §2), for vehicles whose row has a contact. Points sorted by
/// x: each search stops once the x distance alone exceeds the best so far.
pub fn set_neighbours(f: &mut Frame) {
    let mut order: Vec<usize> = (0..f.vehicles.len()).collect();
    order.sort_by(|&a, &b| f.vehicles[a].x_p.total_cmp(&f.vehicles[b].x_p));
    let found: Vec<Option<u32>> = (0..order.len())
        .map(|k| {
            let v = &f.vehicles[order[k]];
            v.sense.contact?;
            let mut best: Option<(f64, u32)> = None;
            let mut consider = |j: usize| {
                let w = &f.vehicles[j];
                let d2 = (w.x_p - v.x_p).powi(2) + (w.y_p - v.y_p).powi(2);
                if best.is_none_or(|(b, id)| d2 < b || (d2 == b && w.id < id)) {
                    best = Some((d2, w.id));
                }
                let dx = w.x_p - v.x_p;
                best.is_some_and(|(b, _)| dx * dx > b)
            };
            for &j in &order[k + 1..] {
                if consider(j) {
                    break;
                }
            }
            for &j in order[..k].iter().rev() {
                if consider(j) {
                    break;
                }
            }
            best.map(|b| b.1)
        })
        .collect();
    for (k, n) in found.into_iter().enumerate() {
        f.vehicles[order[k]].neighbour = n;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use scentswarm_model::scenario::VehicleId;

    fn frame(tick: u64, xs: &[f64]) -> Frame {
        Frame {
            tick,
            t: tick as f64,
            vehicles: xs
                .iter()
                .enumerate()
                .map(|(id, &x)| FrameVehicle {
                    id: id as u32,
                    x_c: x,
                    y_c: 0.0,
                    theta: 0.0,
                    x_p: x,
                    y_p: 0.0,
                    u: [0.0; 2],
                    neighbour: None,
                    sense: Measurement {
                        goal_bearing: 0.0,
                        contact: Some(NeighbourContact {
                            range_m: 1.0,
                            bearing: 0.0,
                        }),
                    },
                    status: VehicleStatus::Running,
                    sense_lost: false,
                    cmd_lost: false,
                })
                .collect(),
        }
    }

    fn statuses(items: &[Item]) -> Vec<Vec<VehicleStatus>> {
        items
            .iter()
            .filter_map(|i| match i {
                Item::Frame(f) => Some(f.vehicles.iter().map(|v| v.status).collect()),
                Item::Event { .. } => None,
            })
            .collect()
    }

    #[test]
    fn statuses_follow_the_events_and_a_late_event_still_comes_first() {
        let id = |n| VehicleId(n);
        let mut tl = Timeline::new(1.0);
        let mut items = Vec::new();
        let mut out = |i| items.push(i);
        tl.frame(frame(0, &[0.0, 5.0]), &mut out);
        tl.event(Event::StaleStop { t: 1.0, id: id(0) });
        tl.frame(frame(1, &[0.0, 5.0]), &mut out);
        tl.frame(frame(2, &[0.0, 5.0]), &mut out);
        // Recorded after sample 2 but of its time: it still applies to sample 2.
        tl.event(Event::AgentLeft { t: 2.0, id: id(1) });
        tl.event(Event::Resumed { t: 3.0, id: id(0) });
        tl.frame(frame(3, &[0.0, 5.0]), &mut out);
        tl.event(Event::AgentJoined { t: 4.0, id: id(1) });
        tl.event(Event::MessageDropped {
            t: 4.0,
            id: id(0),
            link: scentswarm_model::faults::Link::Sense,
            reason: DropReason::Partition,
            fault: 0,
        });
        tl.frame(frame(4, &[0.0, 5.0]), &mut out);
        tl.frame(frame(5, &[0.0, 5.0]), &mut out);
        tl.finish(&mut out);
        use VehicleStatus::*;
        assert_eq!(
            statuses(&items),
            vec![
                vec![Running, Running],
                vec![Stale, Running],
                vec![Stale, Gone],
                vec![Running, Gone],
                vec![Cut, Running],
                vec![Running, Running],
            ]
        );
        let lines: Vec<usize> = items
            .iter()
            .filter_map(|i| match i {
                Item::Event { line, .. } => Some(*line),
                Item::Frame(_) => None,
            })
            .collect();
        assert_eq!(lines, vec![1, 2, 3, 4, 5]);
    }

    #[test]
    fn a_contact_gets_the_nearest_neighbour_lowest_id_on_a_tie() {
        let mut f = frame(0, &[0.0, 1.0, 2.0]);
        set_neighbours(&mut f);
        let n: Vec<Option<u32>> = f.vehicles.iter().map(|v| v.neighbour).collect();
        assert_eq!(n, vec![Some(1), Some(0), Some(1)]);
        let mut g = frame(0, &[0.0, 1.0]);
        g.vehicles[0].sense.contact = None;
        set_neighbours(&mut g);
        assert_eq!(g.vehicles[0].neighbour, None);
        assert_eq!(g.vehicles[1].neighbour, Some(0));
    }

    #[test]
    fn the_windowed_search_agrees_with_every_pair() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for n in [2, 3, 17, 200] {
            let mut f = frame(0, &vec![0.0; n]);
            for v in &mut f.vehicles {
                v.x_p = rng.random_range(0.0..30.0);
                v.y_p = rng.random_range(0.0..30.0);
            }
            set_neighbours(&mut f);
            for v in &f.vehicles {
                let best = f
                    .vehicles
                    .iter()
                    .filter(|w| w.id != v.id)
                    .map(|w| ((w.x_p - v.x_p).powi(2) + (w.y_p - v.y_p).powi(2), w.id))
                    .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)))
                    .map(|b| b.1);
                assert_eq!(v.neighbour, best, "n = {n}, vehicle {}", v.id);
            }
        }
    }
}
