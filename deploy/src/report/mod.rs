//! Reports: `reproduce` (the paper's experiments over many seeds), `sweep`
//! (the swarm against packet loss), `check` (a run judged from its records),
//! `export` (the controller for other tools, a run as run.mcap) and `eval`
//! (a controller as a CSV filter), with the statistics, the verdicts that
//! settle over rounds of seeds and the tables they share.

pub mod check;
pub mod eval;
pub mod export;
pub mod reproduce;
pub mod sequential;
pub mod stats;
pub mod sweep;
pub mod tables;
