//! Who may do what on a run's key space: the identities of a secure run and the
//! Zenoh access-control rules that confine each one (Zenoh's own `access_control`
//! configuration, enforced by the router on every message in and out).
//!
//! - `world`: publishes every Sense and pose, takes every Cmd, serves the world's
//!   queryables and `ctl/faults`, watches liveliness.
//! - `agent-{id}`: subscribes to its own `sense/{id}`, asks its own spawn record,
//!   publishes its own `cmd/{id}`, serves its own state and holds its own token.
//! - `operator`: everything the observer may, and puts on `ctl/faults`.
//! - `observer`: read only: gets `world/state`, `agent/*/state`, `ctl/faults`,
//!   subscribes to poses and liveliness.
//!
//! Every rule allows; anything not allowed is denied (`default_permission: deny`).
//! Each allowed message needs two rules: ingress at the sender's face and egress
//! at the receiver's.

use crate::keys::{self, RunName};
use scentswarm_model::scenario::VehicleId;
use serde::Serialize;

/// One party of a secure run, authenticated by its user name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Identity {
    /// The world process.
    World,
    /// The agent of one vehicle.
    Agent(VehicleId),
    /// A person who may change faults.
    Operator,
    /// A person or tool that may only look.
    Observer,
}

impl Identity {
    /// The Zenoh user name: `world`, `agent-{id}`, `operator`, `observer`.
    pub fn user(&self) -> String {
        match self {
            Identity::World => "world".into(),
            Identity::Agent(id) => format!("agent-{id}"),
            Identity::Operator => "operator".into(),
            Identity::Observer => "observer".into(),
        }
    }

    /// Every identity of a run with these vehicles: world, agents, operator, observer.
    pub fn all(ids: &[VehicleId]) -> Vec<Identity> {
        let mut v = vec![Identity::World];
        v.extend(ids.iter().map(|&id| Identity::Agent(id)));
        v.extend([Identity::Operator, Identity::Observer]);
        v
    }
}

/// Zenoh's `access_control` configuration object.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AccessControl {
    /// Always true.
    pub enabled: bool,
    /// Always `deny`.
    pub default_permission: &'static str,
    /// What is allowed.
    pub rules: Vec<Rule>,
    /// Who is who (by user name).
    pub subjects: Vec<Subject>,
    /// Which rules apply to whom.
    pub policies: Vec<Policy>,
}

/// One allow rule.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Rule {
    /// Unique id.
    pub id: String,
    /// Message kinds (`put`, `declare_subscriber`, `query`, `reply`, ...).
    pub messages: Vec<&'static str>,
    /// `ingress` (into the router from the subject) or `egress` (out to it).
    pub flows: Vec<&'static str>,
    /// Always `allow`.
    pub permission: &'static str,
    /// Key expressions the rule covers.
    pub key_exprs: Vec<String>,
}

/// One subject: the transports authenticated as these user names.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Subject {
    /// Unique id.
    pub id: String,
    /// User names (usrpwd authentication).
    pub usernames: Vec<String>,
}

/// Rules applied to subjects.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Policy {
    /// Rule ids.
    pub rules: Vec<String>,
    /// Subject ids.
    pub subjects: Vec<String>,
}

const IN: &str = "ingress";
const EG: &str = "egress";

/// The rules of one identity, as (flow, messages, keys).
fn grants(run: &RunName, who: Identity) -> Vec<(&'static str, Vec<&'static str>, Vec<String>)> {
    let r = run;
    let state = keys::world_state(r);
    let faults = keys::ctl_faults(r);
    let agents = keys::agent_state_all(r);
    let poses = keys::world_pose_all(r);
    let frame = keys::world_frame(r);
    let alive = keys::alive_all(r);
    let observer = vec![
        (
            IN,
            vec!["query"],
            vec![state.clone(), agents.clone(), faults.clone()],
        ),
        (
            IN,
            vec!["declare_subscriber"],
            vec![poses.clone(), frame.clone()],
        ),
        (
            IN,
            vec!["declare_liveliness_subscriber", "liveliness_query"],
            vec![alive.clone()],
        ),
        (
            EG,
            vec!["reply", "declare_queryable"],
            vec![state.clone(), agents.clone(), faults.clone()],
        ),
        (EG, vec!["put"], vec![poses.clone(), frame.clone()]),
        (EG, vec!["liveliness_token"], vec![alive.clone()]),
    ];
    match who {
        Identity::World => vec![
            (
                IN,
                vec!["put"],
                vec![
                    keys::sense_all(r),
                    poses.clone(),
                    frame.clone(),
                    state.clone(),
                ],
            ),
            (
                IN,
                vec!["declare_subscriber"],
                vec![keys::cmd_all(r), faults.clone()],
            ),
            (
                IN,
                vec!["declare_queryable", "reply"],
                vec![state.clone(), keys::world_spawn_all(r), faults.clone()],
            ),
            (
                IN,
                vec!["declare_liveliness_subscriber", "liveliness_query"],
                vec![alive.clone()],
            ),
            (EG, vec!["put"], vec![keys::cmd_all(r), faults.clone()]),
            (
                EG,
                vec!["query"],
                vec![state, keys::world_spawn_all(r), faults],
            ),
            (
                EG,
                vec!["declare_subscriber"],
                vec![keys::sense_all(r), poses, frame],
            ),
            (EG, vec!["liveliness_token"], vec![alive]),
        ],
        Identity::Agent(id) => {
            let sense = keys::sense(r, id);
            let cmd = keys::cmd(r, id);
            let spawn = keys::world_spawn(r, id);
            let own = keys::agent_state(r, id);
            vec![
                (IN, vec!["declare_subscriber"], vec![sense.clone()]),
                (IN, vec!["put"], vec![cmd.clone()]),
                (IN, vec!["query"], vec![spawn.clone()]),
                (IN, vec!["declare_queryable", "reply"], vec![own.clone()]),
                (IN, vec!["liveliness_token"], vec![keys::alive(r, id)]),
                (EG, vec!["put"], vec![sense]),
                (EG, vec!["reply"], vec![spawn]),
                // Queries and the world's declarations arrive as wildcards: the
                // agent still answers only on its own key (ingress above).
                (EG, vec!["query"], vec![keys::agent_state_all(r)]),
                (EG, vec!["declare_subscriber"], vec![keys::cmd_all(r)]),
                (
                    EG,
                    vec!["declare_queryable"],
                    vec![keys::world_spawn_all(r)],
                ),
            ]
        }
        Identity::Operator => {
            let mut v = observer;
            v.push((IN, vec!["put"], vec![faults.clone()]));
            v.push((EG, vec!["declare_subscriber"], vec![faults]));
            v
        }
        Identity::Observer => observer,
    }
}

/// The rules of a host of a swarm over several machines (`scentswarm
/// host`): its router links to the world's as user `name`, carrying its
/// agents' messages, so it may do what each of its agents may, and hold and
/// read the hosts' claims and the world's state (its own session's).
fn host_grants(
    run: &RunName,
    name: &RunName,
    ids: &[VehicleId],
) -> Vec<(&'static str, Vec<&'static str>, Vec<String>)> {
    let (claims, state) = (keys::host_claim_all(run), keys::world_state(run));
    let mut v: Vec<_> = ids
        .iter()
        .flat_map(|&id| grants(run, Identity::Agent(id)))
        .collect();
    v.extend([
        (
            IN,
            vec!["liveliness_token"],
            ids.iter()
                .map(|&id| keys::host_claim(run, id, name))
                .collect(),
        ),
        (
            IN,
            vec!["liveliness_query", "declare_liveliness_subscriber"],
            vec![claims.clone()],
        ),
        (IN, vec!["query", "declare_subscriber"], vec![state.clone()]),
        (EG, vec!["liveliness_token"], vec![claims]),
        (EG, vec!["reply", "declare_queryable", "put"], vec![state]),
    ]);
    v
}

/// The ROS 2 rules of one identity: see [`add_ros2`].
fn ros2_grants(
    domain: u32,
    ids: &[VehicleId],
    who: Identity,
) -> Vec<(&'static str, Vec<&'static str>, Vec<String>)> {
    let d = domain;
    let graph = format!("@ros2_lv/{d}/**");
    let topics = vec![format!("{d}/**")];
    let goal_cache = format!("{d}/goal/*/*/@adv/**");
    let node_tokens = |node: &str| {
        vec![
            format!("@ros2_lv/{d}/*/*/*/NN/%/%/{node}"),
            format!("@ros2_lv/{d}/*/*/*/*/%/%/{node}/**"),
        ]
    };
    match who {
        Identity::World => vec![
            (
                IN,
                vec!["put"],
                [
                    format!("{d}/clock/**"),
                    format!("{d}/tf/**"),
                    format!("{d}/goal/**"),
                ]
                .into_iter()
                .chain(ids.iter().map(|id| format!("{d}/vehicle_{id}/odom/**")))
                .collect(),
            ),
            (IN, vec!["liveliness_token"], {
                let mut v = node_tokens(crate::ros2::WORLD_NODE);
                v.push(goal_cache.clone());
                v
            }),
            (
                IN,
                vec!["declare_queryable", "reply"],
                vec![goal_cache.clone()],
            ),
            (EG, vec!["query"], vec![goal_cache]),
            (EG, vec!["declare_subscriber"], topics),
        ],
        Identity::Agent(id) => {
            let own = |leaf: &str| format!("{d}/vehicle_{id}/{leaf}/**");
            vec![
                (IN, vec!["put"], vec![own("sense"), own("cmd_vel")]),
                (
                    IN,
                    vec!["declare_subscriber"],
                    vec![own("sense"), own("cmd_vel")],
                ),
                (
                    IN,
                    vec![
                        "liveliness_token",
                        "declare_liveliness_subscriber",
                        "liveliness_query",
                    ],
                    vec![graph.clone()],
                ),
                (EG, vec!["put"], vec![own("sense"), own("cmd_vel")]),
                (
                    EG,
                    vec!["declare_subscriber"],
                    vec![own("sense"), own("cmd_vel")],
                ),
                (EG, vec!["liveliness_token"], vec![graph]),
            ]
        }
        Identity::Operator | Identity::Observer => vec![
            (IN, vec!["declare_subscriber"], topics.clone()),
            (
                IN,
                vec!["declare_liveliness_subscriber", "liveliness_query"],
                vec![graph.clone()],
            ),
            (EG, vec!["put"], topics),
            (EG, vec!["liveliness_token"], vec![graph]),
            (IN, vec!["query"], vec![format!("{d}/goal/*/*/@adv/**")]),
            (
                EG,
                vec!["reply", "declare_queryable"],
                vec![format!("{d}/goal/*/*/@adv/**")],
            ),
        ],
    }
}

/// Adds the ROS 2 rules (rmw_zenoh's keys on `domain`) of every identity to
/// `ac`, each identity's as a policy of its own:
///
/// - the world publishes `/clock`, `/tf`, `/goal` (latched: its cache answers
///   late joiners) and every `/vehicle_{id}/odom`, and holds its node's tokens;
/// - agent `id` publishes its own `sense` and `cmd_vel`, subscribes to its
///   own `cmd_vel` (a vehicle driven by a ROS 2 node: that node uses the
///   agent's credentials), and holds its node's tokens; it may watch the
///   graph's tokens (it waits for its driver's);
/// - the operator and the observer read every topic and the graph, as
///   `ros2 topic echo`, rviz2 and `ros2 bag record` do.
///
/// A liveliness token only describes the graph; those of a driver (any node
/// name) cannot be confined to its vehicle, so agents may declare any under
/// `@ros2_lv/{domain}`. Samples are confined.
pub fn add_ros2(ac: &mut AccessControl, domain: u32, ids: &[VehicleId]) {
    for who in Identity::all(ids) {
        let user = who.user();
        add_rules(
            ac,
            &user,
            &format!("{user}-ros2"),
            ros2_grants(domain, ids, who),
        );
    }
}

/// Refuses a host name that is another identity's user name.
pub fn check_host_name(name: &RunName, ids: &[VehicleId]) -> Result<(), String> {
    if Identity::all(ids)
        .iter()
        .any(|who| who.user() == name.as_str())
    {
        return Err(format!(
            "host name '{name}' is the user name of another identity of the run; choose another"
        ));
    }
    Ok(())
}

/// Adds `grants` as rules `{prefix}-{k}` and a policy applying them to
/// subject `user`.
fn add_rules(
    ac: &mut AccessControl,
    user: &str,
    prefix: &str,
    grants: Vec<(&'static str, Vec<&'static str>, Vec<String>)>,
) {
    let mut rule_ids = Vec::new();
    for (k, (flow, messages, key_exprs)) in grants.into_iter().enumerate() {
        let id = format!("{prefix}-{k}");
        rule_ids.push(id.clone());
        ac.rules.push(Rule {
            id,
            messages,
            flows: vec![flow],
            permission: "allow",
            key_exprs,
        });
    }
    ac.policies.push(Policy {
        rules: rule_ids,
        subjects: vec![user.to_string()],
    });
}

/// Adds one rule set, subject and policy for user `user`.
fn add_policy(
    ac: &mut AccessControl,
    user: &str,
    grants: Vec<(&'static str, Vec<&'static str>, Vec<String>)>,
) {
    ac.subjects.push(Subject {
        id: user.to_string(),
        usernames: vec![user.to_string()],
    });
    add_rules(ac, user, user, grants);
}

/// The access-control configuration of a run with these vehicles, and these
/// hosts (name and vehicles) linking their routers to the world's.
pub fn access_control_with_hosts(
    run: &RunName,
    ids: &[VehicleId],
    hosts: &[(RunName, Vec<VehicleId>)],
) -> AccessControl {
    let mut ac = access_control(run, ids);
    for (name, own) in hosts {
        add_policy(&mut ac, name.as_str(), host_grants(run, name, own));
    }
    ac
}

/// The access-control configuration of a run with these vehicles.
pub fn access_control(run: &RunName, ids: &[VehicleId]) -> AccessControl {
    let mut ac = AccessControl {
        enabled: true,
        default_permission: "deny",
        rules: Vec::new(),
        subjects: Vec::new(),
        policies: Vec::new(),
    };
    for who in Identity::all(ids) {
        add_policy(&mut ac, &who.user(), grants(run, who));
    }
    ac
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run() -> RunName {
        "demo".parse().expect("run name")
    }

    fn allowed(ac: &AccessControl, user: &str, flow: &str, message: &str) -> Vec<String> {
        let rules: Vec<&String> = ac
            .policies
            .iter()
            .filter(|p| p.subjects == [user])
            .flat_map(|p| &p.rules)
            .collect();
        assert!(!rules.is_empty(), "a policy for {user}");
        ac.rules
            .iter()
            .filter(|r| rules.contains(&&r.id))
            .filter(|r| r.flows.contains(&flow) && r.messages.contains(&message))
            .flat_map(|r| r.key_exprs.clone())
            .collect()
    }

    #[test]
    fn an_agent_may_only_touch_its_own_keys() {
        let ac = access_control(&run(), &[VehicleId(2), VehicleId(3)]);
        assert_eq!(allowed(&ac, "agent-2", IN, "put"), ["swarm/demo/cmd/2"]);
        assert_eq!(
            allowed(&ac, "agent-2", IN, "declare_subscriber"),
            ["swarm/demo/sense/2"]
        );
        assert_eq!(
            allowed(&ac, "agent-2", IN, "query"),
            ["swarm/demo/world/spawn/2"]
        );
        for (flow, message) in [(IN, "put"), (IN, "declare_subscriber"), (EG, "put")] {
            let keys = allowed(&ac, "agent-2", flow, message);
            assert!(
                keys.iter().all(|k| !k.contains('*') && !k.ends_with('3')),
                "{keys:?}"
            );
        }
    }

    #[test]
    fn only_the_world_publishes_sense_and_only_the_operator_puts_faults() {
        let ac = access_control(&run(), &[VehicleId(0)]);
        for user in ["agent-0", "operator", "observer"] {
            let puts = allowed(&ac, user, IN, "put");
            assert!(
                puts.iter()
                    .all(|k| !k.contains("/sense/") && !k.contains("/pose/"))
            );
        }
        assert_eq!(
            allowed(&ac, "operator", IN, "put"),
            ["swarm/demo/ctl/faults"]
        );
        assert!(allowed(&ac, "observer", IN, "put").is_empty());
        assert!(allowed(&ac, "world", IN, "put").contains(&"swarm/demo/sense/*".to_string()));
    }

    #[test]
    fn a_host_may_touch_only_its_own_vehicles_keys() {
        let ids: Vec<VehicleId> = (0..8).map(VehicleId).collect();
        let a: RunName = "host-a".parse().expect("name");
        let ac = access_control_with_hosts(&run(), &ids, &[(a, ids[..4].to_vec())]);
        let puts = allowed(&ac, "host-a", IN, "put");
        assert_eq!(
            puts,
            (0..4)
                .map(|i| format!("swarm/demo/cmd/{i}"))
                .collect::<Vec<_>>()
        );
        let tokens = allowed(&ac, "host-a", IN, "liveliness_token");
        assert!(
            tokens.contains(&"swarm/demo/host/3/host-a".to_string()),
            "{tokens:?}"
        );
        assert!(
            tokens.iter().all(|k| !k.contains('*') && !k.contains("/4")),
            "{tokens:?}"
        );
        assert!(check_host_name(&"agent-3".parse().expect("name"), &ids).is_err());
        assert!(check_host_name(&"world".parse().expect("name"), &ids).is_err());
        assert!(check_host_name(&"host-b".parse().expect("name"), &ids).is_ok());
    }

    #[test]
    fn in_ros_2_an_agent_publishes_only_its_own_vehicles_topics() {
        let ids = [VehicleId(2), VehicleId(3)];
        let mut ac = access_control(&run(), &ids);
        add_ros2(&mut ac, 7, &ids);
        let ros = |user: &str, flow, message| -> Vec<String> {
            allowed(&ac, user, flow, message)
                .into_iter()
                .filter(|k| k.starts_with('7'))
                .collect()
        };
        assert_eq!(
            ros("agent-2", IN, "put"),
            ["7/vehicle_2/sense/**", "7/vehicle_2/cmd_vel/**"]
        );
        assert_eq!(
            ros("agent-2", EG, "put"),
            ["7/vehicle_2/sense/**", "7/vehicle_2/cmd_vel/**"]
        );
        assert!(ros("observer", IN, "put").is_empty());
        assert!(
            ros("world", IN, "put").contains(&"7/vehicle_3/odom/**".to_string())
                && !ros("world", IN, "put")
                    .iter()
                    .any(|k| k.contains("cmd_vel"))
        );
    }

    #[test]
    fn every_identity_has_one_subject_and_policy() {
        let ids: Vec<VehicleId> = (0..10).map(VehicleId).collect();
        let ac = access_control(&run(), &ids);
        assert_eq!(ac.subjects.len(), 13);
        assert_eq!(ac.policies.len(), 13);
        let mut rule_ids: Vec<&str> = ac.rules.iter().map(|r| r.id.as_str()).collect();
        rule_ids.sort_unstable();
        rule_ids.dedup();
        assert_eq!(rule_ids.len(), ac.rules.len(), "rule ids are unique");
    }
}
