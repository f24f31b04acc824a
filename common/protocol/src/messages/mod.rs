//! The protocol's JSON half, typed: every message that crosses Zenoh as JSON
//! (the world's state and frame, an agent's state, the fault list got and put,
//! the spawn record), built by its publisher and read back by `status`,
//! `fault`, `up`, the viewers and the tests through the same types. The binary
//! half (Sense and Cmd) is [`crate::wire`]; every key is [`crate::keys`].

mod agent;
mod faults;
mod frame;
mod world;

pub use agent::{
    AgentCounters, AgentState, CmdReport, DriveReport, EkfState, Ros2Report, SenseReport,
};
pub use faults::{
    FaultEntry, FaultList, FaultProfile, MAX_FAULT_PUT_BYTES, MAX_FAULTS, MAX_IDS_PER_FAULT,
    ProfileError, check_sizes,
};
pub use frame::{Close, Scene, SwarmFrame, SwarmMetrics, SwarmVehicle, VehicleStatus, near_miss_m};
pub use scentswarm_model::controller::ChipReport;
pub use world::{
    ClockKind, FaultCounters, LinkCounters, Phase, PoseReport, Summary, Timing, VehicleReport,
    WorldState,
};
