//! A run directory read back: `scenario.toml`, every sample of `trajectory.csv`
//! as a [`SwarmFrame`] and every line of `events.jsonl`, fed through a
//! [`Timeline`]. It works on finished and interrupted runs alike: a row or a
//! sample cut short at the end of the records is left out.

use crate::events::{self, Event};
use crate::rundir::{self, RunDir};
use crate::timeline::{Item, Timeline};
use crate::trajectory::{Line, TrajectoryReader, TrajectoryRow};
use anyhow::{Context, bail};
use scentswarm_model::scenario::{Scenario, file};
use scentswarm_model::sensing::{Measurement, NeighbourContact};
use scentswarm_protocol::{Scene, SwarmFrame, SwarmVehicle, VehicleStatus};
use std::path::Path;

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
    pub frames: Vec<SwarmFrame>,
    /// Every event of events.jsonl (none when it has none).
    pub events: Vec<Event>,
}

/// A run directory's scenario, with its samples read as they are needed: a
/// week-long run is streamed through a [`Timeline`] in the memory of one
/// sample (and its events).
#[derive(Debug, Clone)]
pub(crate) struct RunStream {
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
        let run = RunDir::new(dir);
        run.require(&[rundir::TRAJECTORY, rundir::SCENARIO])?;
        let scenario_path = run.scenario();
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
    pub(crate) fn open_upto(dir: &Path, csv_len: u64, events_len: u64) -> anyhow::Result<Self> {
        Ok(Self {
            lengths: Some((csv_len, events_len)),
            ..Self::open(dir)?
        })
    }

    /// Feeds every sample and event into `timeline` as [`RunRecords::feed`]
    /// does, one sample at a time; returns the samples fed.
    pub fn feed(&self, timeline: &mut Timeline, out: &mut impl FnMut(Item)) -> anyhow::Result<u64> {
        let (csv_len, events_len) = self.lengths.unwrap_or((u64::MAX, u64::MAX));
        let mut events = events::read(&RunDir::new(&self.dir).events(), events_len)?
            .into_iter()
            .peekable();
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
        let events = events::read(&RunDir::new(dir).events(), u64::MAX)?;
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

/// A trajectory row as a frame's vehicle (its neighbour not yet found, its status running).
fn frame_vehicle(r: &TrajectoryRow) -> SwarmVehicle {
    let contact = match (r.range, r.alpha) {
        (Some(range_m), Some(bearing)) => Some(NeighbourContact { range_m, bearing }),
        _ => None,
    };
    SwarmVehicle {
        id: r.id,
        x_c: r.x_c,
        y_c: r.y_c,
        theta: r.theta,
        x_p: r.x_p,
        y_p: r.y_p,
        u: [r.u1, r.u2],
        neighbour: None,
        sense: Measurement {
            goal_bearing: r.phi,
            contact,
        },
        status: VehicleStatus::Running,
        sense_lost: r.sense_lost,
        cmd_lost: r.cmd_lost,
    }
}

/// Hands on the whole samples of trajectory.csv in order, each vehicle's
/// sensed neighbour found, holding one sample at a time.
fn for_each_frame(
    dir: &Path,
    scene: &Scene,
    len: u64,
    mut each: impl FnMut(SwarmFrame),
) -> anyhow::Result<()> {
    let path = RunDir::new(dir).trajectory();
    let mut reader = TrajectoryReader::open(&path, len)?;
    let n = scene.ids.len();
    let mut current: Option<SwarmFrame> = None;
    let (mut whole, mut rows) = (0u64, 0u64);
    let mut emit = |mut f: SwarmFrame, each: &mut dyn FnMut(SwarmFrame)| {
        set_neighbours(&mut f);
        whole += 1;
        each(f);
    };
    // An interrupted run's last row may be cut short: stop there.
    while let Some(line) = reader.next_line() {
        let Line::Row(r) = line? else { break };
        rows += 1;
        let v = frame_vehicle(&r);
        match &mut current {
            Some(f) if f.t == r.t => f.vehicles.push(v),
            _ => {
                let next = SwarmFrame {
                    tick: (r.t / scene.sample_period_s).round() as u64,
                    t: r.t,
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
/// on a tie, model.md §2), for vehicles whose row has a contact. Points sorted by
/// x: each search stops once the x distance alone exceeds the best so far.
pub(crate) fn set_neighbours(f: &mut SwarmFrame) {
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

    fn frame(tick: u64, xs: &[f64]) -> SwarmFrame {
        SwarmFrame {
            tick,
            t: tick as f64,
            vehicles: xs
                .iter()
                .enumerate()
                .map(|(id, &x)| SwarmVehicle {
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
