//! A run directory read back for the page: `scenario.toml` for the scene,
//! `trajectory.csv` for every sample, `events.jsonl` for the timeline and for
//! each vehicle's status (gone between its agent's leaving and joining, stale
//! between a stale stop and a resume, cut in a sample where a partition dropped
//! its messages). Works on finished and interrupted runs alike: whatever samples
//! are on disk are shown.

use super::page_sample::PageSample;
use scentswarm_protocol::{Scene, SwarmFrame};
use scentswarm_records::Event;
use scentswarm_records::replay::RunRecords;
use scentswarm_records::timeline::Item;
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
    frames: Vec<SwarmFrame>,
    /// The timeline's marks.
    pub marks: Vec<Mark>,
    /// The plots' data.
    pub series: Series,
}

fn mark(event: &Event) -> Option<Mark> {
    let kind = match event {
        Event::Collision { .. } => "collision",
        Event::StaleStop { .. } => "stale",
        Event::Resumed { .. } => "resumed",
        Event::AgentJoined { .. } => "joined",
        Event::AgentLeft { .. } => "left",
        Event::FaultStarted { .. } => "fault_started",
        Event::FaultEnded { .. } => "fault_ended",
        Event::RunResumed { .. } => "run_resumed",
        Event::RunInterrupted { .. } => "interrupted",
        _ => return None,
    };
    let fault = match event {
        Event::FaultStarted { fault, .. } | Event::FaultEnded { fault, .. } => Some(*fault),
        _ => None,
    };
    Some(Mark {
        t: event.t(),
        kind,
        text: event.describe().2,
        fault,
    })
}

impl Replay {
    /// Reads run directory `dir`; the error names what is missing or malformed.
    pub fn load(dir: &Path) -> anyhow::Result<Self> {
        let records = RunRecords::read(dir)?;
        let scene = records.scene.clone();
        let (mut frames, mut marks) = (Vec::new(), Vec::new());
        records.replay(&mut |item| match item {
            Item::Sample(f) => frames.push(f),
            Item::Event { event, .. } => marks.extend(mark(&event)),
        });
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
    pub fn frames(&self, from: usize, count: usize) -> Vec<PageSample> {
        let end = from.saturating_add(count).min(self.frames.len());
        (from.min(end)..end)
            .map(|k| PageSample::of(&self.frames[k], &self.scene))
            .collect()
    }
}

/// The plots' data of every sample.
fn series(frames: &[SwarmFrame], scene: &Scene) -> Series {
    let mut s = Series::default();
    // Pairs close in the previous sample → their entry in `s.close`.
    let mut open: HashMap<(u32, u32), usize> = HashMap::new();
    for f in frames {
        let v = PageSample::of(f, scene);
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
