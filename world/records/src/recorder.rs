//! Recording a run into its directory: `scenario.toml`, `trajectory.csv`,
//! `events.jsonl`, `metrics.json`, `paths.svg`, `paths.png` and `run.mcap`
//! (see [`crate::mcap`]), all through [`RunDir`]'s names.
//!
//! Rows and events are written as they happen, so a run that fails half way
//! leaves everything up to that point on disk.

use crate::error::{RecordError, io_at};
use crate::events::Event;
use crate::mcap::{Compression, DEFAULT_COMPRESSION, McapRecorder};
use crate::metrics::RunMetrics;
use crate::paths::PathHistory;
use crate::pictures;
use crate::rundir::{self, RunDir};
use crate::sample::{SampleRef, Sink};
use crate::trajectory::TrajectoryCsv;
use scentswarm_model::Point;
use scentswarm_model::scenario::{Scenario, file::to_toml};
use scentswarm_protocol::Scene;
use std::fs::{self, File};
use std::io::{self, BufWriter, Write};
use std::path::Path;

/// Most vehicles drawn in paths.svg/png; larger runs draw an even subset and say so.
pub(crate) const MAX_PLOTTED_VEHICLES: usize = 500;

impl<W: Write> Sink for TrajectoryCsv<W> {
    fn sample(&mut self, s: &SampleRef<'_>) -> io::Result<()> {
        TrajectoryCsv::sample(self, s)
    }
    fn event(&mut self, _: &Event) -> io::Result<()> {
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

impl Sink for Paths {
    fn sample(&mut self, w: &SampleRef<'_>) -> io::Result<()> {
        if let Some(h) = self.settle(false) {
            return h.sample(w);
        }
        if let Paths::Reading { ids, since, .. } = self {
            if ids.is_empty() {
                *ids = w.ids.iter().map(|id| id.0).collect();
            }
            since.push(Since::Sample(w.points.to_vec()));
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

/// The variable that dates a run (the reproducible-builds convention): when
/// set, a run's scenario.toml gets this time (seconds since 1970), and so
/// run.mcap's log times, which start there. Two runs of one scenario and seed
/// then write the same bytes, file for file.
pub const SOURCE_DATE_EPOCH: &str = "SOURCE_DATE_EPOCH";

/// Dates `scenario_path` by [`SOURCE_DATE_EPOCH`] if it is set; an unreadable
/// value is an error that names it (nothing is dated by a guess).
fn date_from_epoch(scenario_path: &Path) -> Result<(), RecordError> {
    let Some(value) = std::env::var_os(SOURCE_DATE_EPOCH) else {
        return Ok(());
    };
    let secs: u64 = value.to_str().and_then(|v| v.parse().ok()).ok_or_else(|| {
        io_at(scenario_path)(io::Error::other(format!(
            "{SOURCE_DATE_EPOCH}={value:?} is not a whole number of seconds since 1970"
        )))
    })?;
    let at = std::time::UNIX_EPOCH + std::time::Duration::from_secs(secs);
    File::options()
        .write(true)
        .open(scenario_path)
        .and_then(|f| f.set_modified(at))
        .map_err(io_at(scenario_path))
}

/// Records a whole run into a directory.
#[derive(Debug)]
pub struct RunRecorder {
    dir: RunDir,
    csv: TrajectoryCsv<BufWriter<File>>,
    events: BufWriter<File>,
    paths: Paths,
    mcap: Option<McapRecorder>,
    /// A resumed run writes run.mcap whole from its records at the end: a
    /// rebuild at every resume would take longer, and hold more of the samples
    /// meanwhile, the longer the run.
    mcap_at_end: bool,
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
        let run = RunDir::new(dir);
        let scenario_path = run.scenario();
        let toml = to_toml(scenario);
        fs::write(&scenario_path, &toml).map_err(io_at(&scenario_path))?;
        date_from_epoch(&scenario_path)?;
        let csv_path = run.trajectory();
        let csv_file = File::create(&csv_path).map_err(io_at(&csv_path))?;
        let csv = TrajectoryCsv::new(BufWriter::new(csv_file)).map_err(io_at(&csv_path))?;
        let events_path = run.events();
        let events = BufWriter::new(File::create(&events_path).map_err(io_at(&events_path))?);
        Ok(Self {
            dir: run,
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
        let (csv_path, events_path) = (self.dir.trajectory(), self.dir.events());
        self.csv.flush().map_err(io_at(&csv_path))?;
        self.events.flush().map_err(io_at(&events_path))?;
        // The open files' own lengths (fstat): no path to look up each sample.
        let len = |f: &File, p: &Path| f.metadata().map(|m| m.len()).map_err(io_at(p));
        Ok((
            len(self.csv.get_ref().get_ref(), &csv_path)?,
            len(self.events.get_ref(), &events_path)?,
        ))
    }

    /// Reopens the records of `dir` to go on after a checkpoint: cuts
    /// trajectory.csv and events.jsonl back to the lengths it kept (what was
    /// written after it is written again), and appends from there; the
    /// picture's paths are read back from them on a thread of their own, and
    /// run.mcap is written from them whole when the run ends.
    pub fn resume(dir: &Path, csv_len: u64, events_len: u64) -> Result<Self, RecordError> {
        let run = RunDir::new(dir);
        let open = |p: std::path::PathBuf, len: u64| -> Result<File, RecordError> {
            let f = File::options().append(true).open(&p).map_err(io_at(&p))?;
            f.set_len(len).map_err(io_at(&p))?;
            Ok(f)
        };
        let csv = TrajectoryCsv::continuing(BufWriter::new(open(run.trajectory(), csv_len)?));
        let events = BufWriter::new(open(run.events(), events_len)?);
        Ok(Self {
            dir: run,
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

    /// The title of an in-process run's picture: `NAME — seed SEED`.
    pub fn title(s: &Scenario) -> String {
        format!("{} — seed {}", s.name, s.seed)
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
        let csv_path = self.dir.trajectory();
        self.csv.into_inner().map_err(io_at(&csv_path))?;
        let events_path = self.dir.events();
        let mut events = self.events;
        events.flush().map_err(io_at(&events_path))?;
        let metrics_path = self.dir.metrics();
        rundir::write_json(&metrics_path, metrics)
            .map_err(|e| io_at(&metrics_path)(io::Error::other(format!("{e:#}"))))?;
        if self.mcap_at_end {
            let len = |p: &Path| fs::metadata(p).map(|m| m.len()).map_err(io_at(p));
            self.mcap = Some(McapRecorder::resume(
                self.dir.root(),
                len(&csv_path)?,
                len(&events_path)?,
            ));
        }
        let pictures = pictures::paths(
            &self.dir.paths_picture(),
            title,
            &paths.as_path_set(goal),
            None,
        );
        let mcap = self.mcap.map_or(Ok(()), |m| {
            m.finish().map(drop).map_err(|e| RecordError::Mcap {
                path: self.dir.mcap(),
                message: format!("{e:#}"),
            })
        });
        pictures.and(mcap)
    }
}

impl Sink for RunRecorder {
    fn sample(&mut self, w: &SampleRef<'_>) -> io::Result<()> {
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
