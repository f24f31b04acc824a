//! Recording a run into its directory: `scenario.toml`, `trajectory.csv`,
//! `events.jsonl`, `metrics.json`, `paths.svg` and `paths.png`.
//!
//! Rows and events are written as they happen, so a run that fails half way
//! leaves everything up to that point on disk.

use crate::engine::{Event, World};
use crate::metrics::RunMetrics;
use crate::plot::{self, PathSet};
use scentswarm_common::Point;
use scentswarm_common::scenario::{Scenario, file::to_toml};
use serde::{Deserialize, Serialize};
use std::fs::{self, File};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use thiserror::Error;

/// Header of trajectory.csv.
pub const TRAJECTORY_HEADER: &str =
    "t,id,x_c,y_c,theta,x_p,y_p,u1,u2,phi,range,alpha,sense_lost,cmd_lost";

/// Most vehicles drawn in paths.svg/png; larger runs draw an even subset and say so.
pub const MAX_PLOTTED_VEHICLES: usize = 500;

/// Receives every sample and event of a run.
pub trait Recorder {
    /// Called once per sample, after the commands for it are held.
    fn sample(&mut self, world: &World) -> io::Result<()>;
    /// Called for every event.
    fn event(&mut self, event: &Event) -> io::Result<()>;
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

/// The controlled-point paths of (a subset of) the vehicles, for plots.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct PathHistory {
    stride: usize,
    total: usize,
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

impl Recorder for PathHistory {
    fn sample(&mut self, w: &World) -> io::Result<()> {
        if self.paths.is_empty() {
            self.total = w.ids().len();
            let step = self.total.div_ceil(self.stride).max(1);
            self.paths = w
                .ids()
                .iter()
                .step_by(step)
                .map(|id| (id.0, Vec::new()))
                .collect();
            self.stride = step;
        }
        for (k, (_, path)) in self.paths.iter_mut().enumerate() {
            path.push(w.points()[k * self.stride]);
        }
        Ok(())
    }
    fn event(&mut self, e: &Event) -> io::Result<()> {
        if let Event::Collision { x, y, .. } = e {
            self.collisions.push(Point::new(*x, *y));
        }
        Ok(())
    }
}

/// Why a run could not be recorded.
#[derive(Debug, Error)]
pub enum RecordError {
    /// A file of the run directory could not be written.
    #[error("{path}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: io::Error,
    },
    /// A picture could not be drawn.
    #[error("{path}: cannot draw: {message}")]
    Plot {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
}

fn io_at(path: &Path) -> impl FnOnce(io::Error) -> RecordError + '_ {
    move |source| RecordError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Records a whole run into a directory.
#[derive(Debug)]
pub struct RunRecorder {
    dir: PathBuf,
    csv: TrajectoryCsv<BufWriter<File>>,
    events: BufWriter<File>,
    /// Paths kept for the pictures.
    pub paths: PathHistory,
}

impl RunRecorder {
    /// Creates `dir` (and parents) and writes the resolved scenario into it.
    pub fn create(dir: &Path, scenario: &Scenario) -> Result<Self, RecordError> {
        fs::create_dir_all(dir).map_err(io_at(dir))?;
        let scenario_path = dir.join("scenario.toml");
        fs::write(&scenario_path, to_toml(scenario)).map_err(io_at(&scenario_path))?;
        let csv_path = dir.join("trajectory.csv");
        let csv_file = File::create(&csv_path).map_err(io_at(&csv_path))?;
        let csv = TrajectoryCsv::new(BufWriter::new(csv_file)).map_err(io_at(&csv_path))?;
        let events_path = dir.join("events.jsonl");
        let events = BufWriter::new(File::create(&events_path).map_err(io_at(&events_path))?);
        Ok(Self {
            dir: dir.to_path_buf(),
            csv,
            events,
            paths: PathHistory::new(MAX_PLOTTED_VEHICLES),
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
    /// written after it is written again) and appends from there.
    pub fn resume(
        dir: &Path,
        csv_len: u64,
        events_len: u64,
        paths: PathHistory,
    ) -> Result<Self, RecordError> {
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
            paths,
        })
    }

    /// Flushes the records and writes metrics.json and the pictures.
    pub fn finish(self, metrics: &RunMetrics, title: &str, goal: Point) -> Result<(), RecordError> {
        let csv_path = self.dir.join("trajectory.csv");
        self.csv.into_inner().map_err(io_at(&csv_path))?;
        let events_path = self.dir.join("events.jsonl");
        let mut events = self.events;
        events.flush().map_err(io_at(&events_path))?;
        let metrics_path = self.dir.join("metrics.json");
        let json = serde_json::to_string_pretty(metrics)
            .map_err(|e| io_at(&metrics_path)(io::Error::other(e)))?;
        fs::write(&metrics_path, json + "\n").map_err(io_at(&metrics_path))?;
        plot::paths(
            &self.dir.join("paths"),
            title,
            &self.paths.as_path_set(goal),
            None,
        )
    }
}

impl Recorder for RunRecorder {
    fn sample(&mut self, w: &World) -> io::Result<()> {
        self.csv.sample(w)?;
        self.paths.sample(w)
    }
    fn event(&mut self, e: &Event) -> io::Result<()> {
        self.paths.event(e)?;
        let line = serde_json::to_string(e).map_err(io::Error::other)?;
        writeln!(self.events, "{line}")
    }
}
