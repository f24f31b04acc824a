//! The key space (model.md §5). Every key expression of the system is made here and
//! nowhere else; each function's doc says the payload, who publishes and how often.
//!
//! `{run}` names a run so that several can share a router; it is a [`RunName`],
//! validated so it cannot smuggle `/`, wildcards or other key-expression syntax.

use scentswarm_model::scenario::VehicleId;
use std::fmt;
use std::str::FromStr;
use thiserror::Error;

/// Root of every key.
pub const ROOT: &str = "swarm";

/// A run's name: 1 to 64 characters from `A–Z a–z 0–9 _ -`.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct RunName(String);

/// A run name that is not one.
#[derive(Debug, Error, PartialEq, Eq)]
#[error("run name '{0}' must be 1 to 64 characters from A-Z a-z 0-9 _ -")]
pub struct BadRunName(pub String);

impl FromStr for RunName {
    type Err = BadRunName;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let ok = !s.is_empty()
            && s.len() <= 64
            && s.bytes()
                .all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'-');
        if ok {
            Ok(Self(s.to_string()))
        } else {
            Err(BadRunName(s.to_string()))
        }
    }
}

impl fmt::Display for RunName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl RunName {
    /// The name as a string.
    pub fn as_str(&self) -> &str {
        &self.0
    }
}

/// `swarm/{run}/sense/{id}`: binary [`crate::wire::Sense`], world → agent, every sample.
pub fn sense(run: &RunName, id: VehicleId) -> String {
    format!("{ROOT}/{run}/sense/{id}")
}

/// `swarm/{run}/sense/*`: every vehicle's Sense (what the world publishes).
pub fn sense_all(run: &RunName) -> String {
    format!("{ROOT}/{run}/sense/*")
}

/// `swarm/{run}/cmd/{id}`: binary [`crate::wire::Cmd`], agent → world, once per Sense.
pub fn cmd(run: &RunName, id: VehicleId) -> String {
    format!("{ROOT}/{run}/cmd/{id}")
}

/// `swarm/{run}/cmd/*`: what the world subscribes to for every agent's commands.
pub fn cmd_all(run: &RunName) -> String {
    format!("{ROOT}/{run}/cmd/*")
}

/// `swarm/{run}/world/state`: queryable on the world; JSON
/// [`crate::WorldState`] (t, tick, poses, metrics so far, faults,
/// per-link counters), on query.
pub fn world_state(run: &RunName) -> String {
    format!("{ROOT}/{run}/world/state")
}

/// Which vehicles a `world/state` answer lists: the `vehicles` parameter of
/// its selector. Without it, every vehicle (MBs at ten thousand); `none`, none
/// (a few hundred bytes however large the swarm, for those that ask often:
/// `up`'s progress, a host's waves); `ID,ID…`, just those (an agent asking
/// whether the world still speaks to it).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum StateVehicles {
    /// Every vehicle, in scenario order.
    All,
    /// None: the answer's `vehicles` is empty.
    None,
    /// These vehicles, in the order asked; ids of no vehicle are left out.
    Only(Vec<VehicleId>),
}

/// A `vehicles` parameter that is neither `none` nor a list of vehicle ids.
#[derive(Debug, Error, PartialEq, Eq)]
#[error("the parameter vehicles='{0}' must be `none` or vehicle ids separated by commas")]
pub struct BadStateVehicles(pub String);

impl StateVehicles {
    /// The selector parameter's name.
    pub const PARAMETER: &'static str = "vehicles";

    /// The selection a query's `vehicles` parameter asks for (absent: all).
    pub fn parse(value: Option<&str>) -> Result<Self, BadStateVehicles> {
        let Some(v) = value else {
            return Ok(Self::All);
        };
        if v == "none" {
            return Ok(Self::None);
        }
        v.split(',')
            .map(|id| id.parse::<u32>().map(VehicleId))
            .collect::<Result<Vec<_>, _>>()
            .map(Self::Only)
            .map_err(|_| BadStateVehicles(v.to_string()))
    }

    /// The parameter's value (none for [`StateVehicles::All`]).
    fn value(&self) -> Option<String> {
        match self {
            Self::All => None,
            Self::None => Some("none".into()),
            Self::Only(ids) => Some(
                ids.iter()
                    .map(|id| id.0.to_string())
                    .collect::<Vec<_>>()
                    .join(","),
            ),
        }
    }
}

/// The selector of run `run`'s `world/state` listing `vehicles`.
pub fn world_state_with(run: &RunName, vehicles: &StateVehicles) -> String {
    match vehicles.value() {
        None => world_state(run),
        Some(v) => format!("{}?{}={v}", world_state(run), StateVehicles::PARAMETER),
    }
}

/// `swarm/{run}/world/state?vehicles=none`: the world's state without its
/// vehicles (see [`StateVehicles`]).
pub fn world_state_without_vehicles(run: &RunName) -> String {
    world_state_with(run, &StateVehicles::None)
}

/// `swarm/{run}/world/frame`: JSON [`crate::SwarmFrame`], the whole swarm in
/// one message, world → anyone, every sample while someone subscribes.
pub fn world_frame(run: &RunName) -> String {
    format!("{ROOT}/{run}/world/frame")
}

/// `swarm/{run}/world/pose/{id}`: JSON [`crate::PoseReport`], world →
/// anyone, every sample while someone subscribes to any vehicle's pose.
pub fn world_pose(run: &RunName, id: VehicleId) -> String {
    format!("{ROOT}/{run}/world/pose/{id}")
}

/// `swarm/{run}/world/pose/*`: every vehicle's pose.
pub fn world_pose_all(run: &RunName) -> String {
    format!("{ROOT}/{run}/world/pose/*")
}

/// `swarm/{run}/world/spawn/{id}`: queryable on the world; JSON [`crate::spawn::SpawnRecord`],
/// asked once by each agent at start-up.
pub fn world_spawn(run: &RunName, id: VehicleId) -> String {
    format!("{ROOT}/{run}/world/spawn/{id}")
}

/// `swarm/{run}/world/spawn/*`: what the world's spawn queryable answers.
pub fn world_spawn_all(run: &RunName) -> String {
    format!("{ROOT}/{run}/world/spawn/*")
}

/// `swarm/{run}/agent/{id}/state`: queryable on agent `id`; JSON
/// [`crate::AgentState`] (controller, last Sense, last Cmd, EKF estimate
/// and covariance, counters), on query.
pub fn agent_state(run: &RunName, id: VehicleId) -> String {
    format!("{ROOT}/{run}/agent/{id}/state")
}

/// `swarm/{run}/agent/*/state`: every agent's state.
pub fn agent_state_all(run: &RunName) -> String {
    format!("{ROOT}/{run}/agent/*/state")
}

/// `swarm/{run}/alive/{id}`: liveliness token of agent `id`, held while it lives.
pub fn alive(run: &RunName, id: VehicleId) -> String {
    format!("{ROOT}/{run}/alive/{id}")
}

/// `swarm/{run}/alive/*`: every agent's liveliness token.
pub fn alive_all(run: &RunName) -> String {
    format!("{ROOT}/{run}/alive/*")
}

/// `swarm/{run}/host/{id}/{host}`: liveliness token of `scentswarm host`
/// named `host` (a run name's characters), held while it runs vehicle `id`'s
/// agent; two hosts that claim one vehicle see each other's token.
pub fn host_claim(run: &RunName, id: VehicleId, host: &RunName) -> String {
    format!("{ROOT}/{run}/host/{id}/{host}")
}

/// `swarm/{run}/host/*/*`: every host's claims.
pub fn host_claim_all(run: &RunName) -> String {
    format!("{ROOT}/{run}/host/*/*")
}

/// The vehicle and the host of a [`host_claim`] key.
pub fn host_claim_of(key: &str, run: &RunName) -> Option<(VehicleId, String)> {
    let (head, host) = key.rsplit_once('/')?;
    Some((id_of(head, run, "host")?, host.to_string()))
}

/// `swarm/{run}/ctl/faults`: anyone → world; a put of JSON
/// [`crate::FaultProfile`] sets the fault list, a get reads it as
/// [`crate::FaultList`].
pub fn ctl_faults(run: &RunName) -> String {
    format!("{ROOT}/{run}/ctl/faults")
}

/// The vehicle id at the end of a per-vehicle key (`…/sense/7`, `…/alive/7`), if
/// the key is `swarm/{run}/{kind}/{id}`.
pub fn id_of(key: &str, run: &RunName, kind: &str) -> Option<VehicleId> {
    let rest = key.strip_prefix(ROOT)?.strip_prefix('/')?;
    let rest = rest.strip_prefix(run.as_str())?.strip_prefix('/')?;
    let rest = rest.strip_prefix(kind)?.strip_prefix('/')?;
    // Only plain decimal digits: no sign, no leading '+', nothing after.
    if rest.is_empty() || !rest.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    rest.parse().ok().map(VehicleId)
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_state_selection_is_built_and_parsed_by_one_definition() {
        let run: RunName = "r".parse().expect("a run name");
        for v in [
            StateVehicles::All,
            StateVehicles::None,
            StateVehicles::Only(vec![VehicleId(7)]),
            StateVehicles::Only(vec![VehicleId(0), VehicleId(9999)]),
        ] {
            let selector = world_state_with(&run, &v);
            let value = selector
                .split_once('?')
                .map(|(_, p)| p.strip_prefix("vehicles=").expect("the parameter"));
            assert_eq!(StateVehicles::parse(value), Ok(v), "{selector}");
        }
        for bad in ["", "all", "1,,2", "-1", "1;2", "4294967296"] {
            assert_eq!(
                StateVehicles::parse(Some(bad)),
                Err(BadStateVehicles(bad.into()))
            );
        }
    }

    use super::*;

    fn run() -> RunName {
        "demo".parse().expect("valid")
    }

    #[test]
    fn a_host_claim_names_its_vehicle_and_host() {
        let (r, h): (RunName, RunName) = (run(), "host-a".parse().expect("valid"));
        let k = host_claim(&r, VehicleId(12), &h);
        assert_eq!(k, "swarm/demo/host/12/host-a");
        assert_eq!(
            host_claim_of(&k, &r),
            Some((VehicleId(12), "host-a".into()))
        );
        assert_eq!(host_claim_of("swarm/demo/host/x/host-a", &r), None);
        assert_eq!(host_claim_of("swarm/other/host/1/a", &r), None);
    }

    #[test]
    fn keys_follow_the_spec() {
        let r = run();
        let v = VehicleId(7);
        assert_eq!(sense(&r, v), "swarm/demo/sense/7");
        assert_eq!(cmd(&r, v), "swarm/demo/cmd/7");
        assert_eq!(world_state(&r), "swarm/demo/world/state");
        assert_eq!(world_pose(&r, v), "swarm/demo/world/pose/7");
        assert_eq!(world_spawn(&r, v), "swarm/demo/world/spawn/7");
        assert_eq!(agent_state(&r, v), "swarm/demo/agent/7/state");
        assert_eq!(alive(&r, v), "swarm/demo/alive/7");
        assert_eq!(ctl_faults(&r), "swarm/demo/ctl/faults");
    }

    #[test]
    fn ids_are_read_back_strictly() {
        let r = run();
        assert_eq!(id_of("swarm/demo/cmd/12", &r, "cmd"), Some(VehicleId(12)));
        for bad in [
            "swarm/demo/cmd/",
            "swarm/demo/cmd/+1",
            "swarm/demo/cmd/1/x",
            "swarm/other/cmd/1",
            "swarm/demo/cmd/99999999999",
        ] {
            assert_eq!(id_of(bad, &r, "cmd"), None, "{bad}");
        }
    }

    #[test]
    fn run_names_are_validated() {
        for bad in ["", "a/b", "a*", "$x", "a b", &"x".repeat(65)] {
            assert!(bad.parse::<RunName>().is_err(), "{bad}");
        }
        assert!("run-1_A".parse::<RunName>().is_ok());
    }
}
