//! Agents that never joined a run. `up` names them, with the last line of each
//! one's log (the reason it gave, if it gave one), and refuses to call such a
//! run a success: a swarm missing vehicles is not the swarm the user asked for.

use anyhow::bail;
use scentswarm_model::scenario::VehicleId;
use scentswarm_protocol::{Phase, WorldState};
use scentswarm_records::{Event, events, rundir};
use std::collections::BTreeSet;
use std::path::Path;

/// Most ids listed in one sentence; the rest are counted.
const LISTED: usize = 20;

/// The ids in `ids` that have no `agent_joined` line in `events.jsonl`.
pub fn never_joined(events: &Path, ids: &[VehicleId]) -> anyhow::Result<Vec<VehicleId>> {
    if !events.is_file() {
        bail!("cannot read {}: no such file", events.display());
    }
    let mut joined = BTreeSet::new();
    events::for_each(events, u64::MAX, |_, e| {
        if let Event::AgentJoined { id, .. } = e {
            joined.insert(id);
        }
    })?;
    Ok(ids
        .iter()
        .copied()
        .filter(|id| !joined.contains(id))
        .collect())
}

/// `ids` as a short list: "993, 996" or "1, 2, ... and 80 more".
pub fn list(ids: &[VehicleId]) -> String {
    let shown: Vec<String> = ids.iter().take(LISTED).map(|i| i.0.to_string()).collect();
    match ids.len().checked_sub(LISTED) {
        Some(more) if more > 0 => format!("{} and {more} more", shown.join(", ")),
        _ => shown.join(", "),
    }
}

/// The last non-empty line of an agent's log: the reason it gave, if any.
pub fn last_word(log: &Path) -> String {
    match std::fs::read_to_string(log) {
        Ok(text) => text
            .lines()
            .rev()
            .find(|l| !l.trim().is_empty())
            .map_or_else(|| "its log is empty".to_string(), |l| l.trim().to_string()),
        Err(_) => format!("no log at {}", log.display()),
    }
}

/// One sentence per agent that never joined (at most 20), naming its log.
pub fn explain(logs: &Path, ids: &[VehicleId]) -> String {
    let mut text = format!(
        "{} of the run's agents never joined: {}",
        ids.len(),
        list(ids)
    );
    for id in ids.iter().take(LISTED) {
        let log = logs.join(rundir::agent_log_name(id.0));
        text.push_str(&format!("\n  agent {}: {}", id.0, last_word(&log)));
    }
    text
}

/// Says once, when the world starts sampling without every agent, which are missing.
#[derive(Debug, Default)]
pub struct StartWatch {
    said: bool,
}

impl StartWatch {
    /// A line to show if this state is the first one sampling without every agent.
    pub fn look(&mut self, state: &WorldState) -> Option<String> {
        if self.said || state.phase == Phase::Waiting {
            return None;
        }
        self.said = true;
        let missing: Vec<VehicleId> = state
            .vehicles
            .iter()
            .filter(|v| !v.alive)
            .map(|v| VehicleId(v.pose.id))
            .collect();
        (!missing.is_empty()).then(|| {
            format!(
                "the world started without {} of its {} agents (join timeout): {}",
                missing.len(),
                state.vehicles.len(),
                list(&missing)
            )
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_without_an_agent_joined_line_are_named() {
        let dir = tempfile::tempdir().expect("tmp");
        let events = dir.path().join("events.jsonl");
        std::fs::write(
            &events,
            "{\"t\":0.0,\"event\":\"agent_joined\",\"id\":0}\n{\"t\":0.0,\"event\":\"message_dropped\",\"id\":1,\"link\":\"sense\",\"reason\":\"loss\",\"fault\":0}\n{\"t\":2.0,\"event\":\"agent_joined\",\"id\":2}\n",
        )
        .expect("write");
        let ids: Vec<VehicleId> = (0..4).map(VehicleId).collect();
        let missing = never_joined(&events, &ids).expect("read");
        assert_eq!(missing, vec![VehicleId(1), VehicleId(3)]);
        std::fs::write(
            dir.path().join("agent-1.log"),
            "starting\nReceived a close message (reason INVALID)\n\n",
        )
        .expect("log");
        let text = explain(dir.path(), &missing);
        assert!(
            text.starts_with("2 of the run's agents never joined: 1, 3"),
            "{text}"
        );
        assert!(
            text.contains("agent 1: Received a close message (reason INVALID)"),
            "{text}"
        );
        assert!(text.contains("agent 3: no log at"), "{text}");
    }

    #[test]
    fn long_lists_are_cut_and_counted() {
        let ids: Vec<VehicleId> = (0..25).map(VehicleId).collect();
        assert!(list(&ids).ends_with("19 and 5 more"), "{}", list(&ids));
    }
}
