//! Launching: what starts a swarm and keeps it going. `up` (a whole run on
//! this machine: the world and one agent per vehicle, supervised, with its
//! nemesis), `host` (one machine's share of a swarm over several), `sim` (the same run in process), `router` (a Zenoh router on its
//! own) and `secure` (credentials and access rules for machines set up by
//! hand); the supervisors of agents and of the world, and the processes'
//! plumbing.

pub mod capacity;
pub mod children;
pub mod host;
pub mod joined;
pub mod nemesis;
pub mod procs;
pub mod router;
pub mod secure;
pub mod share;
pub mod sim;
pub mod supervise;
pub mod up;
pub mod world_proc;
