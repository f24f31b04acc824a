//! Recording a run into its directory: `scenario.toml`, `trajectory.csv`,
//! `events.jsonl`, `metrics.json`, `paths.svg`, `paths.png` and `run.mcap`
//! (see [`crate::mcap`]).
//!
//! Rows and events are written as they happen, so a run that fails half way
//! leaves everything up to that point on disk.

use crate::engine::World;
use crate::error::{RecordError, io_at};
use crate::events::Event;
use crate::mcap::{Compression, DEFAULT_COMPRESSION, McapRecorder};
use crate::metrics::RunMetrics;
use crate::plot::{self, PathSet};
use scentswarm_model::Point;
use scentswarm_model::scenario::{Scenario, file::to_toml};
use scentswarm_protocol::Scene;
use serde::{Deserialize, Serialize};
use std::fs::{self, File};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

pub use crate::records::TRAJECTORY_HEADER;

/// Most vehicles drawn in paths.svg/png; larger runs draw an even subset and say so.
pub const MAX_PLOTTED_VEHICLES: usize = 500;

/// Receives every sample and event of a run.
pub trait Recorder {
    /// Called once per sample, after the commands for it are held.
    fn sample(&mut self, world: &World) -> io::Result<()>;
    /// Called for every event.
    fn event(&mut self, event: &Event) -> io::Result<()>;
}

/// Hands everything to two recorders, the first first.
pub struct Both<'a>(pub &'a mut dyn Recorder, pub &'a mut dyn Recorder);

impl Recorder for Both<'_> {
    fn sample(&mut self, world: &World) -> io::Result<()> {
        self.0.sample(world)?;
        self.1.sample(world)
    }
    fn event(&mut self, event: &Event) -> io::Result<()> {
        self.0.event(event)?;
        self.1.event(event)
    }
}

/// Records nothing (benchmarks, sweeps).
#[derive(Debug, Default)]
pub struct NullRecorder;

impl Recorder for NullRecorder {
    fn sample(&mut self, _: &World) -> io::Result<()> {
        Ok(())
    }
    fn event(&mut self, _: &Event) -> io::Result<()> {
        Ok(())
    }
}

/// Writes trajectory.csv rows: one per vehicle per sample, numbers in shortest round-trip form.
#[derive(Debug)]
pub struct TrajectoryCsv<W: Write> {
    out: W,
}

impl<W: Write> TrajectoryCsv<W> {
    /// Appends to a trajectory that already has its header.
    pub fn continuing(out: W) -> Self {
        Self { out }
    }

    /// Flushes what is buffered.
    pub fn flush(&mut self) -> io::Result<()> {
        self.out.flush()
    }

    /// Writes the header and returns the writer.
    pub fn new(mut out: W) -> io::Result<Self> {
        writeln!(out, "{TRAJECTORY_HEADER}")?;
        Ok(Self { out })
    }

    /// Flushes and returns the underlying writer.
    pub fn into_inner(mut self) -> io::Result<W> {
        self.out.flush()?;
        Ok(self.out)
    }
}

impl<W: Write> Recorder for TrajectoryCsv<W> {
    fn sample(&mut self, w: &World) -> io::Result<()> {
        let t = w.time_s();
        for i in 0..w.ids().len() {
            let (pose, p, u, m, lost) = (
                &w.poses()[i],
                w.points()[i],
                w.held()[i],
                &w.measurements()[i],
                w.losses()[i],
            );
            write!(
                self.out,
                "{t},{},{},{},{},{},{},{},{},{},",
                w.ids()[i],
                pose.x_c,
                pose.y_c,
                pose.theta,
                p.x,
                p.y,
                u.left,
                u.right,
                m.goal_bearing
            )?;
            match m.contact {
                Some(c) => write!(self.out, "{},{},", c.range_m, c.bearing)?,
                None => write!(self.out, ",,")?,
            }
            writeln!(
                self.out,
                "{},{}",
                u8::from(lost.sample),
                u8::from(lost.command)
            )?;
        }
        Ok(())
    }
    fn event(&mut self, _: &Event) -> io::Result<()> {
        Ok(())
    }
}

/// Most points a drawn path keeps: beyond, every other one goes and the path
/// keeps every second sample from then on (and so on), so that a run of a
/// week draws in bounded memory; the newest point is always kept.
pub const MAX_POINTS_PER_PATH: usize = 8192;

/// The controlled-point paths of (a subset of) the vehicles, for plots.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct PathHistory {
    stride: usize,
    total: usize,
    /// Samples seen, and every how many samples a point is kept (a power of two).
    samples: usize,
    keep_every: usize,
    /// Whether each path's last point is the newest sample's, kept only until the next.
    provisional: bool,
    /// Vehicle ids drawn, with their paths.
    pub paths: Vec<(u32, Vec<Point>)>,
    /// Where discs began to overlap.
    pub collisions: Vec<Point>,
}

impl PathHistory {
    /// Keeps at most `max_vehicles` paths, evenly spread over the vehicles.
    pub fn new(max_vehicles: usize) -> Self {
        Self {
            stride: max_vehicles.max(1),
            ..Self::default()
        }
    }

    /// The paths a run directory's records hold: trajectory.csv's rows and the
    /// collisions of events.jsonl (a resumed run rebuilds its picture's paths
    /// from there instead of carrying them in every checkpoint).
    pub fn replay(dir: &Path, max_vehicles: usize) -> Result<Self, RecordError> {
        Self::replay_upto(dir, max_vehicles, u64::MAX, u64::MAX)
    }

    /// [`PathHistory::replay`] of the first `csv_len` bytes of trajectory.csv
    /// and `events_len` of events.jsonl (a resumed run appends past them while
    /// this reads).
    pub fn replay_upto(
        dir: &Path,
        max_vehicles: usize,
        csv_len: u64,
        events_len: u64,
    ) -> Result<Self, RecordError> {
        use std::io::{BufRead, Read};
        let csv_path = dir.join("trajectory.csv");
        let csv_file = File::open(&csv_path).map_err(io_at(&csv_path))?;
        let mut rows = csv::Reader::from_reader(io::BufReader::new(csv_file.take(csv_len)));
        let mut h = Self::new(max_vehicles);
        // The first sample's rows name every vehicle, in scenario order; the
        // rows are taken a sample at a time, so memory stays bounded.
        let mut first: Vec<(u32, Point)> = Vec::new();
        let mut slot: std::collections::HashMap<u32, usize> = std::collections::HashMap::new();
        let mut sample: Vec<Point> = Vec::new();
        let mut t: Option<String> = None;
        for row in rows.records() {
            let row = row.map_err(|e| csv_error(&csv_path, e))?;
            let field = |k: usize| row.get(k).unwrap_or_default();
            let bad = || RecordError::Replay {
                path: csv_path.clone(),
                message: format!("not a trajectory row: {row:?}"),
            };
            let id: u32 = field(1).parse().map_err(|_| bad())?;
            let p = Point::new(
                field(5).parse().map_err(|_| bad())?,
                field(6).parse().map_err(|_| bad())?,
            );
            if t.as_deref() != Some(field(0)) {
                if t.is_some() {
                    h.take_sample(&mut first, &mut slot, &mut sample);
                }
                t = Some(field(0).to_string());
            }
            if h.paths.is_empty() {
                first.push((id, p));
            } else if let Some(&k) = slot.get(&id) {
                sample[k] = p;
            }
        }
        if t.is_some() {
            h.take_sample(&mut first, &mut slot, &mut sample);
        }
        let events_path = dir.join("events.jsonl");
        let events = File::open(&events_path).map_err(io_at(&events_path))?;
        for line in io::BufReader::new(events.take(events_len)).lines() {
            let line = line.map_err(io_at(&events_path))?;
            if !line.contains("\"collision\"") {
                continue;
            }
            if let Ok(Event::Collision { x, y, .. }) = serde_json::from_str(&line) {
                h.collisions.push(Point::new(x, y));
            }
        }
        Ok(h)
    }

    /// Chooses the paths to keep among vehicles `ids` (scenario order).
    fn choose(&mut self, ids: impl Iterator<Item = u32>) {
        let ids: Vec<u32> = ids.collect();
        self.total = ids.len();
        self.stride = self.total.div_ceil(self.stride).max(1);
        self.paths = ids
            .iter()
            .step_by(self.stride)
            .map(|&id| (id, Vec::new()))
            .collect();
        self.keep_every = 1;
    }

    /// Takes one sample's points of the kept paths (`point(k)` for path k).
    fn push(&mut self, point: impl Fn(usize) -> Point) {
        self.keep_every = self.keep_every.max(1);
        let keep = self.samples.is_multiple_of(self.keep_every);
        self.samples += 1;
        let provisional = self.provisional;
        for (k, (_, path)) in self.paths.iter_mut().enumerate() {
            if provisional {
                path.pop();
            }
            path.push(point(k));
        }
        self.provisional = !keep;
        if self
            .paths
            .first()
            .is_some_and(|(_, p)| p.len() > MAX_POINTS_PER_PATH)
        {
            for (_, path) in &mut self.paths {
                let newest = self.provisional.then(|| path.pop()).flatten();
                let mut n = 0;
                path.retain(|_| {
                    n += 1;
                    n % 2 == 1
                });
                path.extend(newest);
            }
            self.keep_every *= 2;
        }
    }

    /// The paths as a plot input.
    pub fn as_path_set(&self, goal: Point) -> PathSet<'_> {
        PathSet {
            paths: &self.paths,
            goal,
            collisions: &self.collisions,
            total_vehicles: self.total,
        }
    }
}

impl PathHistory {
    /// [`PathHistory::replay`]'s end of one sample: the first sample chooses the
    /// paths (from its rows in `first`); each sample's points go in.
    fn take_sample(
        &mut self,
        first: &mut Vec<(u32, Point)>,
        slot: &mut std::collections::HashMap<u32, usize>,
        sample: &mut Vec<Point>,
    ) {
        if self.paths.is_empty() {
            self.choose(first.iter().map(|(id, _)| *id));
            *slot = self
                .paths
                .iter()
                .enumerate()
                .map(|(k, (id, _))| (*id, k))
                .collect();
            *sample = vec![Point::new(0.0, 0.0); self.paths.len()];
            for (id, p) in first.drain(..) {
                if let Some(&k) = slot.get(&id) {
                    sample[k] = p;
                }
            }
        }
        let points = std::mem::take(sample);
        self.push(|k| points[k]);
        *sample = points;
    }
}

impl PathHistory {
    /// Takes one sample: every vehicle's point P, in scenario order (`ids`).
    fn take(&mut self, ids: impl Iterator<Item = u32>, points: &[Point]) {
        if self.paths.is_empty() {
            self.choose(ids);
        }
        let stride = self.stride;
        self.push(|k| points[k * stride]);
    }
}

impl Recorder for PathHistory {
    fn sample(&mut self, w: &World) -> io::Result<()> {
        self.take(w.ids().iter().map(|id| id.0), w.points());
        Ok(())
    }
    fn event(&mut self, e: &Event) -> io::Result<()> {
        if let Event::Collision { x, y, .. } = e {
            self.collisions.push(Point::new(*x, *y));
        }
        Ok(())
    }
}

/// What happened since a resumed run began reading its paths back.
#[derive(Debug)]
enum Since {
    /// Every vehicle's point P, in scenario order.
    Sample(Vec<Point>),
    Collision(Point),
}

/// The picture's paths: at hand, or being read back from the records on a
/// thread of their own (a resumed run), what comes meanwhile held until the
/// reading is done. A resume thus costs no time that grows with the run.
#[derive(Debug)]
enum Paths {
    Ready(PathHistory),
    Reading {
        reader: std::thread::JoinHandle<Result<PathHistory, RecordError>>,
        /// The vehicles' ids in scenario order (from the first sample held).
        ids: Vec<u32>,
        since: Vec<Since>,
    },
}

impl Paths {
    /// The paths, waiting for the reading if `wait`; `None` while it goes on.
    /// A reading that failed leaves the picture with the samples since the
    /// resume only (trajectory.csv stays whole), and says so in the log.
    fn settle(&mut self, wait: bool) -> Option<&mut PathHistory> {
        if let Paths::Reading { reader, .. } = self
            && (wait || reader.is_finished())
        {
            let Paths::Reading { reader, ids, since } =
                std::mem::replace(self, Paths::Ready(PathHistory::default()))
            else {
                unreachable!("matched above")
            };
            let mut h = match reader.join() {
                Ok(Ok(h)) => h,
                Ok(Err(e)) => {
                    tracing::warn!("paths.png will show only the samples since the resume: {e}");
                    PathHistory::new(MAX_PLOTTED_VEHICLES)
                }
                Err(_) => {
                    tracing::warn!(
                        "paths.png will show only the samples since the resume: its reader panicked"
                    );
                    PathHistory::new(MAX_PLOTTED_VEHICLES)
                }
            };
            for s in since {
                match s {
                    Since::Sample(points) => h.take(ids.iter().copied(), &points),
                    Since::Collision(p) => h.collisions.push(p),
                }
            }
            *self = Paths::Ready(h);
        }
        match self {
            Paths::Ready(h) => Some(h),
            Paths::Reading { .. } => None,
        }
    }
}

impl Recorder for Paths {
    fn sample(&mut self, w: &World) -> io::Result<()> {
        if let Some(h) = self.settle(false) {
            return h.sample(w);
        }
        if let Paths::Reading { ids, since, .. } = self {
            if ids.is_empty() {
                *ids = w.ids().iter().map(|id| id.0).collect();
            }
            since.push(Since::Sample(w.points().to_vec()));
        }
        Ok(())
    }
    fn event(&mut self, e: &Event) -> io::Result<()> {
        if let Some(h) = self.settle(false) {
            return h.event(e);
        }
        if let (Paths::Reading { since, .. }, Event::Collision { x, y, .. }) = (self, e) {
            since.push(Since::Collision(Point::new(*x, *y)));
        }
        Ok(())
    }
}

/// Records a whole run into a directory.
#[derive(Debug)]
pub struct RunRecorder {
    dir: PathBuf,
    csv: TrajectoryCsv<BufWriter<File>>,
    events: BufWriter<File>,
    paths: Paths,
    mcap: Option<McapRecorder>,
    /// A resumed run writes run.mcap whole from its records at the end: a
    /// rebuild at every resume would take longer, and hold more of the samples
    /// meanwhile, the longer the run.
    mcap_at_end: bool,
}

fn csv_error(path: &Path, e: csv::Error) -> RecordError {
    RecordError::Replay {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

impl RunRecorder {
    /// Creates `dir` (and parents) and writes the resolved scenario into it;
    /// run.mcap is written with the default compression.
    pub fn create(dir: &Path, scenario: &Scenario) -> Result<Self, RecordError> {
        Self::create_with(dir, scenario, Some(DEFAULT_COMPRESSION))
    }

    /// [`RunRecorder::create`] with run.mcap compressed so, or not written (`None`).
    pub fn create_with(
        dir: &Path,
        scenario: &Scenario,
        mcap: Option<Compression>,
    ) -> Result<Self, RecordError> {
        fs::create_dir_all(dir).map_err(io_at(dir))?;
        let scenario_path = dir.join("scenario.toml");
        let toml = to_toml(scenario);
        fs::write(&scenario_path, &toml).map_err(io_at(&scenario_path))?;
        let csv_path = dir.join("trajectory.csv");
        let csv_file = File::create(&csv_path).map_err(io_at(&csv_path))?;
        let csv = TrajectoryCsv::new(BufWriter::new(csv_file)).map_err(io_at(&csv_path))?;
        let events_path = dir.join("events.jsonl");
        let events = BufWriter::new(File::create(&events_path).map_err(io_at(&events_path))?);
        Ok(Self {
            dir: dir.to_path_buf(),
            csv,
            events,
            paths: Paths::Ready(PathHistory::new(MAX_PLOTTED_VEHICLES)),
            mcap: mcap.map(|c| McapRecorder::create(dir, &toml, &Scene::of(scenario), c)),
            mcap_at_end: false,
        })
    }

    /// Flushes both records and returns their lengths in bytes (trajectory.csv,
    /// events.jsonl): where a resumed run cuts them and goes on.
    pub fn flush(&mut self) -> Result<(u64, u64), RecordError> {
        let csv_path = self.dir.join("trajectory.csv");
        let events_path = self.dir.join("events.jsonl");
        self.csv.flush().map_err(io_at(&csv_path))?;
        self.events.flush().map_err(io_at(&events_path))?;
        let len = |p: &Path| fs::metadata(p).map(|m| m.len()).map_err(io_at(p));
        Ok((len(&csv_path)?, len(&events_path)?))
    }

    /// Reopens the records of `dir` to go on after a checkpoint: cuts
    /// trajectory.csv and events.jsonl back to the lengths it kept (what was
    /// written after it is written again), and appends from there; the
    /// picture's paths are read back from them on a thread of their own, and
    /// run.mcap is written from them whole when the run ends.
    pub fn resume(dir: &Path, csv_len: u64, events_len: u64) -> Result<Self, RecordError> {
        let open = |name: &str, len: u64| -> Result<File, RecordError> {
            let p = dir.join(name);
            let f = File::options().append(true).open(&p).map_err(io_at(&p))?;
            f.set_len(len).map_err(io_at(&p))?;
            Ok(f)
        };
        let csv = TrajectoryCsv::continuing(BufWriter::new(open("trajectory.csv", csv_len)?));
        let events = BufWriter::new(open("events.jsonl", events_len)?);
        Ok(Self {
            dir: dir.to_path_buf(),
            csv,
            events,
            paths: {
                let dir = dir.to_path_buf();
                Paths::Reading {
                    reader: std::thread::spawn(move || {
                        PathHistory::replay_upto(&dir, MAX_PLOTTED_VEHICLES, csv_len, events_len)
                    }),
                    ids: Vec::new(),
                    since: Vec::new(),
                }
            },
            mcap: None,
            mcap_at_end: true,
        })
    }

    /// Flushes the records and writes metrics.json, the pictures and run.mcap
    /// (its thread finishing while the pictures are drawn).
    pub fn finish(
        mut self,
        metrics: &RunMetrics,
        title: &str,
        goal: Point,
    ) -> Result<(), RecordError> {
        let paths = match self.paths.settle(true) {
            Some(h) => std::mem::take(h),
            None => PathHistory::new(MAX_PLOTTED_VEHICLES),
        };
        let csv_path = self.dir.join("trajectory.csv");
        self.csv.into_inner().map_err(io_at(&csv_path))?;
        let events_path = self.dir.join("events.jsonl");
        let mut events = self.events;
        events.flush().map_err(io_at(&events_path))?;
        let metrics_path = self.dir.join("metrics.json");
        let json = serde_json::to_string_pretty(metrics)
            .map_err(|e| io_at(&metrics_path)(io::Error::other(e)))?;
        fs::write(&metrics_path, json + "\n").map_err(io_at(&metrics_path))?;
        if self.mcap_at_end {
            let len = |p: &Path| fs::metadata(p).map(|m| m.len()).map_err(io_at(p));
            self.mcap = Some(McapRecorder::resume(
                &self.dir,
                len(&csv_path)?,
                len(&events_path)?,
            ));
        }
        let pictures = plot::paths(
            &self.dir.join("paths"),
            title,
            &paths.as_path_set(goal),
            None,
        );
        let mcap = self.mcap.map_or(Ok(()), |m| {
            m.finish().map(drop).map_err(|e| RecordError::Mcap {
                path: self.dir.join(crate::mcap::MCAP_FILE),
                message: format!("{e:#}"),
            })
        });
        pictures.and(mcap)
    }
}

impl Recorder for RunRecorder {
    fn sample(&mut self, w: &World) -> io::Result<()> {
        self.csv.sample(w)?;
        if let Some(m) = &self.mcap {
            m.sample(w);
        }
        self.paths.sample(w)
    }
    fn event(&mut self, e: &Event) -> io::Result<()> {
        self.paths.event(e)?;
        if let Some(m) = &self.mcap {
            m.event(e);
        }
        let line = serde_json::to_string(e).map_err(io::Error::other)?;
        writeln!(self.events, "{line}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_long_path_stays_bounded_keeps_its_ends_and_thins_evenly() {
        let mut h = PathHistory::new(10);
        h.choose([7, 8].into_iter());
        let n = 5 * MAX_POINTS_PER_PATH + 3;
        for i in 0..n {
            h.push(|k| Point::new(i as f64, k as f64));
        }
        let path = &h.paths[0].1;
        assert!(path.len() <= MAX_POINTS_PER_PATH + 1, "{}", path.len());
        assert!(path.len() > MAX_POINTS_PER_PATH / 2, "{}", path.len());
        assert_eq!(path[0], Point::new(0.0, 0.0), "the start");
        assert_eq!(
            *path.last().expect("points"),
            Point::new((n - 1) as f64, 0.0),
            "the newest"
        );
        // Every kept point but the newest is a multiple of one stride apart.
        let step = path[1].x - path[0].x;
        assert!(
            path[..path.len() - 1]
                .windows(2)
                .all(|w| w[1].x - w[0].x == step)
        );
        assert_eq!(h.paths[1].1.len(), path.len());
    }
}
