//! The scentswarm model, after Driessen, Feddema and Kwok, "Decentralized Fuzzy
//! Control of Multiple Nonholonomic Vehicles" (Sandia, 1998).
//!
//! Everything here is pure and synchronous: no network, no async runtime, no wall
//! clock. Simulation time comes in as an argument. The world process, the agent
//! processes and the in-process simulator all build on these types, so a vehicle
//! behaves the same wherever it is computed.
//!
//! - [`kinematics`]: the differential-drive vehicle and its exact transition.
//! - [`sensing`]: what a vehicle measures (goal bearing, nearest neighbour).
//! - [`noise`]: seeded measurement noise, one independent stream per vehicle.
//! - [`controller`]: the exact, fuzzy and Kalman controllers.
//! - [`scenario`]: scenario files and the built-in scenarios.
//! - [`stability`]: the paper's stability lemma, as a computable matrix.
//! - [`faults`]: the network faults and each message's fate under them.
//! - [`serial`]: the bytes between a vehicle's host and the chip that runs its
//!   fixed-point controller.
//!
//! What crosses the network (keys, the wire format, the JSON messages) is the
//! protocol's, in `scentswarm-protocol`.

pub mod angle;
pub mod controller;
pub mod faults;
pub mod kinematics;
pub mod math;
pub mod noise;
pub mod params;
pub mod scenario;
pub mod sensing;
pub mod serial;
pub mod stability;

pub use kinematics::{Point, Pose, WheelSpeeds};
pub use params::VehicleParams;
pub use sensing::{Measurement, NeighbourContact};
