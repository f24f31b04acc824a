//! What an agent answers on `swarm/{run}/agent/{id}/state`.

use crate::wire::{Cmd, Sense};
use scentswarm_model::controller::{ChipReport, ControllerKind};
use serde::{Deserialize, Serialize};

/// Message counters of one agent.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct AgentCounters {
    /// Sense messages received (valid or not).
    pub received: u64,
    /// Rejected by the strict decoder, for another id, or with impossible values.
    pub rejected: u64,
    /// A tick not newer than the last one answered (duplicates, reordering).
    pub out_of_order: u64,
    /// Senses for the tick last answered (a restarted world asks again): the
    /// same Cmd was sent again, the controller not run twice.
    pub replayed: u64,
    /// Commands sent.
    pub answered: u64,
    /// Fresh Senses the controller had no trustworthy answer for (a chip
    /// whose replies failed their checks twice): nothing was sent, and the
    /// world's failsafe acted.
    #[serde(default)]
    pub unanswered: u64,
}

/// The EKF's state, for Kalman agents.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EkfState {
    /// x̂ = (x_c, y_c, θ) relative to the goal.
    pub estimate: [f64; 3],
    /// P, row by row.
    pub covariance: [[f64; 3]; 3],
}

/// The whole JSON state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AgentState {
    /// Run name.
    pub run: String,
    /// Vehicle id.
    pub id: u32,
    /// Controller (the spawn record's).
    pub controller: ControllerKind,
    /// What answers for the vehicle: language, program and version, such as
    /// `rust scentswarm-agent 0.1.0` (empty from agents older than the field).
    #[serde(default)]
    pub implementation: String,
    /// The machine (host name) the agent runs on: `scentswarm status` shows
    /// it, so a swarm spread over hosts says which runs where (empty from
    /// agents older than the field).
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub host: String,
    /// The last Sense applied.
    pub last_sense: Option<SenseReport>,
    /// The last Cmd sent.
    pub last_cmd: Option<CmdReport>,
    /// EKF estimate and covariance (Kalman agents only).
    pub ekf: Option<EkfState>,
    /// Counters.
    pub counters: AgentCounters,
    /// The chip that computes the commands (`agent --avr` only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub chip: Option<ChipReport>,
    /// The agent's ROS 2 node, if it is one (absent from agents older than
    /// the field, and from those started with `--ros2 off`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ros2: Option<Ros2Report>,
}

/// An agent's part in the ROS 2 graph.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Ros2Report {
    /// Its domain.
    pub domain: u32,
    /// Its node name (`vehicle_{id}`).
    pub node: String,
    /// Who controls the vehicle: `controller` (the spawn record's; the
    /// agent publishes what it sent on `cmd_vel`) or `ros2-drive` (whatever
    /// ROS 2 node publishes `/vehicle_{id}/cmd_vel`).
    pub mode: String,
    /// In `ros2-drive` mode: what came in on `cmd_vel` and what was done with it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub drive: Option<DriveReport>,
}

/// What a vehicle driven by a ROS 2 node did with the Twists it got.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct DriveReport {
    /// `waiting` (no Twist yet: the vehicle stands), `driven` (the last
    /// answer was a Twist received for it), `holding` (no new Twist: the last
    /// one held) or `stopped` (none for longer than the hold).
    pub state: String,
    /// Twists received and applied.
    pub twists: u64,
    /// Messages on `cmd_vel` refused (truncated or foreign CDR, NaN or huge
    /// speeds): counted, never applied.
    pub refused: u64,
    /// Why the last refused one was.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub last_refusal: Option<String>,
    /// Answers that held the last Twist, and that stopped the vehicle.
    pub held: u64,
    /// Answers that stopped the vehicle.
    pub stopped: u64,
}

/// A Sense, as JSON.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SenseReport {
    /// Sample index.
    pub tick: u64,
    /// Simulated time, s.
    pub t: f64,
    /// φ̃, rad.
    pub goal_bearing: f64,
    /// r̃, m (none: no neighbour in range).
    pub range_m: Option<f64>,
    /// α̃, rad.
    pub neighbour_bearing: Option<f64>,
}

impl From<&Sense> for SenseReport {
    fn from(s: &Sense) -> Self {
        Self {
            tick: s.tick,
            t: s.t,
            goal_bearing: s.goal_bearing,
            range_m: s.contact.map(|c| c.0),
            neighbour_bearing: s.contact.map(|c| c.1),
        }
    }
}

/// A Cmd, as JSON.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CmdReport {
    /// The tick it answers.
    pub tick: u64,
    /// u1, m/s.
    pub u1: f64,
    /// u2, m/s.
    pub u2: f64,
}

impl From<&Cmd> for CmdReport {
    fn from(c: &Cmd) -> Self {
        Self {
            tick: c.tick,
            u1: c.u1,
            u2: c.u2,
        }
    }
}
