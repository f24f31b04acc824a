//! The scentswarm world: ground truth for every vehicle, sensing with seeded noise
//! once per sample, the zero-order hold of each vehicle's last command, metrics
//! sampled along the exact arcs, and the run's records.
//!
//! [`engine::World`] knows nothing of controllers or the network: it senses,
//! applies what arrives, keeps the hold and its failsafe, and advances.
//! [`stepper::Stepper`] is the one sample loop, driven through a
//! [`stepper::Boundary`]: in process ([`inprocess`], used by [`sim::Simulation`])
//! or over Zenoh ([`node`], the world process).

#![warn(unreachable_pub)]

pub mod cli;
pub mod engine;
mod failsafe;
pub mod faulty;
mod grid;
pub mod inprocess;
pub mod intake;
mod metrics;
pub mod node;
pub mod parallel;
pub mod record;
pub mod scenario_args;
pub mod sim;
pub mod stepper;

pub use engine::World;
pub use sim::Simulation;
