//! The controlled-point paths of a run, kept for its picture in bounded
//! memory however long the run: taken sample by sample as the run goes, or
//! read back from a run directory's records (a resumed run).

use crate::error::RecordError;
use crate::events::{self, Event};
use crate::pictures::PathSet;
use crate::rundir::RunDir;
use crate::sample::{SampleRef, Sink};
use crate::trajectory::{Line, TrajectoryReader};
use scentswarm_model::Point;
use serde::{Deserialize, Serialize};
use std::io;
use std::path::{Path, PathBuf};

/// Most points a drawn path keeps: beyond, every other one goes and the path
/// keeps every second sample from then on (and so on), so that a run of a
/// week draws in bounded memory; the newest point is always kept.
pub(crate) const MAX_POINTS_PER_PATH: usize = 8192;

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
    pub(crate) fn replay_upto(
        dir: &Path,
        max_vehicles: usize,
        csv_len: u64,
        events_len: u64,
    ) -> Result<Self, RecordError> {
        let run = RunDir::new(dir);
        let replay_error = |path: PathBuf, message: String| RecordError::Replay { path, message };
        let mut rows = TrajectoryReader::open(&run.trajectory(), csv_len)
            .map_err(|e| replay_error(e.path, e.message))?;
        let mut h = Self::new(max_vehicles);
        // The first sample's rows name every vehicle, in scenario order; the
        // rows are taken a sample at a time, so memory stays bounded.
        let mut first: Vec<(u32, Point)> = Vec::new();
        let mut slot: std::collections::HashMap<u32, usize> = std::collections::HashMap::new();
        let mut sample: Vec<Point> = Vec::new();
        let mut t: Option<f64> = None;
        while let Some(line) = rows.next_line() {
            let row = match line {
                Ok(Line::Row(r)) => r,
                Ok(Line::Short { fields }) => {
                    return Err(replay_error(
                        run.trajectory(),
                        format!("row {}: {fields} fields, not a trajectory row", rows.row()),
                    ));
                }
                Err(e) => return Err(replay_error(e.path.clone(), e.to_string())),
            };
            let p = Point::new(row.x_p, row.y_p);
            if t != Some(row.t) {
                if t.is_some() {
                    h.take_sample(&mut first, &mut slot, &mut sample);
                }
                t = Some(row.t);
            }
            if h.paths.is_empty() {
                first.push((row.id, p));
            } else if let Some(&k) = slot.get(&row.id) {
                sample[k] = p;
            }
        }
        if t.is_some() {
            h.take_sample(&mut first, &mut slot, &mut sample);
        }
        events::for_each(&run.events(), events_len, |_, e| {
            if let Event::Collision { x, y, .. } = e {
                h.collisions.push(Point::new(x, y));
            }
        })
        .map_err(|e| replay_error(run.events(), format!("{e:#}")))?;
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
    pub(crate) fn as_path_set(&self, goal: Point) -> PathSet<'_> {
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
    pub(crate) fn take(&mut self, ids: impl Iterator<Item = u32>, points: &[Point]) {
        if self.paths.is_empty() {
            self.choose(ids);
        }
        let stride = self.stride;
        self.push(|k| points[k * stride]);
    }
}

impl Sink for PathHistory {
    fn sample(&mut self, s: &SampleRef<'_>) -> io::Result<()> {
        self.take(s.ids.iter().map(|id| id.0), s.points);
        Ok(())
    }
    fn event(&mut self, e: &Event) -> io::Result<()> {
        if let Event::Collision { x, y, .. } = e {
            self.collisions.push(Point::new(*x, *y));
        }
        Ok(())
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
