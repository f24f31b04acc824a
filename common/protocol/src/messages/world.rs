//! What the world answers on `swarm/{run}/world/state` and publishes on
//! `swarm/{run}/world/pose/{id}`.

use crate::FaultEntry;
use scentswarm_model::faults::{Fate, Link};
use serde::{Deserialize, Serialize};

/// Swarm-wide figures.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Number of vehicles.
    pub vehicles: usize,
    /// Simulated time covered, s.
    pub duration_s: f64,
    /// Mean initial distance of P to the goal, m.
    pub mean_initial_distance_m: f64,
    /// Mean final distance of P to the goal, m.
    pub mean_final_distance_m: f64,
    /// Largest final distance, m.
    pub max_final_distance_m: f64,
    /// Vehicles that came within 2 m of the goal.
    pub arrived: usize,
    /// Mean time to within 2 m over those that arrived, s.
    pub mean_time_to_2m_s: Option<f64>,
    /// Time until every vehicle had been within 2 m, s (none if some never were).
    pub max_time_to_2m_s: Option<f64>,
    /// Least distance between two centres (checked every 0.05 s for close pairs), m.
    pub min_separation_m: Option<f64>,
    /// Pairs whose body discs overlapped at some time.
    pub collisions: usize,
    /// Times two discs began to overlap.
    pub collision_events: u64,
    /// Mean over vehicles and samples of ½(|Δu1| + |Δu2|), m/s.
    pub mean_abs_du_m_s: f64,
    /// Total |Δθ| per metre travelled by P, over the swarm, rad/m.
    pub turn_per_metre_rad_m: f64,
    /// Mean ½(|Δu1| + |Δu2|) over samples before each vehicle's first arrival, m/s.
    pub approach_mean_abs_du_m_s: f64,
    /// |Δθ| per metre of P's path before each vehicle's first arrival, rad/m.
    pub approach_turn_per_metre_rad_m: f64,
    /// Mean over vehicles of path length / initial distance.
    pub path_ratio: f64,
    /// Mean over vehicles of the overshoot, m.
    pub mean_overshoot_m: f64,
    /// Largest overshoot, m.
    pub max_overshoot_m: f64,
    /// Mean over arrived vehicles of the RMS distance after first arrival, m.
    pub mean_rms_after_arrival_m: Option<f64>,
    /// Samples lost on the way to vehicles.
    pub lost_samples: u64,
    /// Commands lost on the way to the world.
    pub lost_commands: u64,
    /// Vehicles stopped for want of commands.
    pub stale_stops: u64,
    /// No collision and mean final distance ≤ 25% of mean initial distance.
    pub success: bool,
}

/// Counters of one vehicle's link.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct LinkCounters {
    /// Sense messages published to it.
    pub sense_sent: u64,
    /// Cmd messages that arrived (valid or not).
    pub cmd_received: u64,
    /// Cmd messages accepted.
    pub cmd_accepted: u64,
    /// Rejected by the decoder or for the wrong id or a tick from the future.
    pub cmd_rejected: u64,
    /// For a tick the world had already passed.
    pub cmd_late: u64,
    /// For a tick already answered.
    pub cmd_duplicate: u64,
    /// With a wheel speed beyond v_max (clamped, then accepted).
    pub cmd_clamped: u64,
    /// Samples with no accepted command by the deadline.
    pub cmd_lost: u64,
    /// Times the vehicle was stopped for want of commands.
    pub stale_stops: u64,
}

/// What the faults did, over the whole run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct FaultCounters {
    /// Senses that never arrived.
    pub sense_dropped: u64,
    /// Cmds that never arrived.
    pub cmd_dropped: u64,
    /// Of the dropped messages, those corrupted (rejected by the decoder).
    pub corrupted: u64,
    /// Messages that arrived late.
    pub delayed: u64,
    /// Messages that arrived twice (the copy is rejected).
    pub duplicated: u64,
    /// Senses the agent did not run its controller on: older than, or the same
    /// tick as, the last it took (the same tick is answered again with the same Cmd).
    pub stale_senses: u64,
    /// Cmds the world ignored because it had applied a newer one.
    pub stale_cmds: u64,
}

impl FaultCounters {
    /// Counts one message's fate on `link`.
    pub fn count(&mut self, link: Link, fate: Fate) {
        match fate {
            Fate::Drop { reason, .. } => {
                match link {
                    Link::Sense => self.sense_dropped += 1,
                    Link::Cmd => self.cmd_dropped += 1,
                }
                self.corrupted +=
                    u64::from(reason == scentswarm_model::faults::DropReason::Corrupt);
            }
            Fate::Deliver { delay, copies } => {
                self.delayed += u64::from(delay > 0);
                self.duplicated += u64::from(copies > 1);
            }
        }
    }
}

/// One vehicle's pose, as published every sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PoseReport {
    /// Vehicle id.
    pub id: u32,
    /// Sample index.
    pub tick: u64,
    /// Simulated time, s.
    pub t: f64,
    /// Axle centre x, m.
    pub x_c: f64,
    /// Axle centre y, m.
    pub y_c: f64,
    /// Heading, rad.
    pub theta: f64,
    /// Controlled point x, m.
    pub x_p: f64,
    /// Controlled point y, m.
    pub y_p: f64,
}

/// One vehicle in the world's state.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct VehicleReport {
    /// Pose.
    #[serde(flatten)]
    pub pose: PoseReport,
    /// Command held, left wheel, m/s.
    pub u1: f64,
    /// Command held, right wheel, m/s.
    pub u2: f64,
    /// Its agent's liveliness token is present.
    pub alive: bool,
    /// Stopped for want of commands.
    pub stale: bool,
    /// Link counters.
    pub link: LinkCounters,
}

/// Lockstep round-trip times so far (publishing the Senses to the last Cmd), ms.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct Timing {
    /// Samples this world process has taken since its samples began, in
    /// lockstep or realtime (the percentiles below are of lockstep ticks'
    /// round trips only, 0 in realtime).
    pub ticks: u64,
    /// Median, ms.
    pub p50_ms: f64,
    /// 99th percentile, ms.
    pub p99_ms: f64,
    /// Ticks per second of wall time so far.
    pub ticks_per_s: f64,
    /// When this world process's first sample ended (its answers all in, in
    /// lockstep), milliseconds since the Unix epoch: what the agents' start
    /// is timed against (`scentswarm bench distributed`).
    #[serde(default)]
    pub first_tick_unix_ms: Option<u64>,
    /// The world process's time on the CPU per sample since the samples
    /// began, µs (every thread: the model, the records, Zenoh's routing and
    /// sockets): what `scentswarm bench distributed` sets beside the bare
    /// echo's hub to show the world's own share of a tick.
    #[serde(default)]
    pub cpu_us_per_tick: Option<f64>,
}

/// Where a run is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Phase {
    /// Waiting for the agents to join.
    Waiting,
    /// Taking samples.
    Running,
    /// Done (every sample, or interrupted).
    Finished,
}

impl Phase {
    /// As the JSON spells it.
    pub fn name(self) -> &'static str {
        match self {
            Phase::Waiting => "waiting",
            Phase::Running => "running",
            Phase::Finished => "finished",
        }
    }
}

/// The world's clock (`--clock` on the command line).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum ClockKind {
    /// The world waits for every live agent's answer to each tick (up to a deadline).
    Lockstep,
    /// One sample per sample period of wall time, divided by the speed factor.
    Realtime,
}

impl ClockKind {
    /// As the command line spells it.
    pub fn name(self) -> &'static str {
        match self {
            ClockKind::Lockstep => "lockstep",
            ClockKind::Realtime => "realtime",
        }
    }
}

/// The world's state: the answer on `swarm/{run}/world/state`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WorldState {
    /// Run name.
    pub run: String,
    /// Scenario name.
    pub scenario: String,
    /// What a viewer needs to draw the run (goal, parameters, controllers).
    pub scene: super::Scene,
    /// The clock.
    pub clock: ClockKind,
    /// Current sample index.
    pub tick: u64,
    /// Last sample index of the run.
    pub last_tick: u64,
    /// Simulated time, s.
    pub t: f64,
    /// Where the run is.
    pub phase: Phase,
    /// Live agents.
    pub agents_alive: usize,
    /// Metrics so far.
    pub metrics: Summary,
    /// The faults (from the scenario or `ctl/faults`), each marked active or not.
    pub faults: Vec<FaultEntry>,
    /// What the faults did so far (absent without faults).
    pub fault_counters: Option<FaultCounters>,
    /// Messages on cmd keys of no vehicle of this run.
    pub unknown_commands: u64,
    /// Puts on `ctl/faults` refused (malformed, invalid or too large; each is logged).
    pub fault_requests_rejected: u64,
    /// Why the last refused put was refused, in one sentence.
    #[serde(default)]
    pub fault_request_refused: Option<String>,
    /// Round-trip times.
    pub timing: Timing,
    /// Every vehicle, in scenario order.
    pub vehicles: Vec<VehicleReport>,
}
