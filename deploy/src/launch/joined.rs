//! Agents that never joined a run. `up` names them, with the last line of each
//! one's log (the reason it gave, if it gave one), and refuses to call such a
//! run a success: a swarm missing vehicles is not the swarm the user asked for.

use anyhow::bail;
use scentswarm_model::scenario::VehicleId;
use scentswarm_protocol::keys::{self, RunName};
use scentswarm_protocol::{Phase, WorldState};
use scentswarm_records::{Event, events, rundir};
use std::collections::BTreeSet;
use std::path::Path;
use std::sync::{Arc, Mutex, PoisonError};
use std::time::Instant;
use zenoh::sample::SampleKind;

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

/// The agents alive now (among `only`, if given), counted from their
/// liveliness tokens (`alive/{id}`) as they come and go: what paces the
/// start-up waves, without asking the world (which is busy then).
pub struct AliveCount {
    ids: Arc<Mutex<BTreeSet<u32>>>,
    _subscriber: zenoh::pubsub::Subscriber<()>,
}

impl std::fmt::Debug for AliveCount {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("AliveCount")
            .field("alive", &self.count())
            .finish_non_exhaustive()
    }
}

impl AliveCount {
    /// Counts run `run`'s agents (of `only`, if given) on `session`, the
    /// tokens already there included.
    pub async fn declare(
        session: &zenoh::Session,
        run: &RunName,
        only: Option<BTreeSet<u32>>,
    ) -> anyhow::Result<Self> {
        let ids = Arc::new(Mutex::new(BTreeSet::new()));
        let (seen, r) = (Arc::clone(&ids), run.clone());
        let key = keys::alive_all(run);
        let subscriber = session
            .liveliness()
            .declare_subscriber(&key)
            .history(true)
            .callback(move |sample| {
                let Some(id) = keys::id_of(sample.key_expr().as_str(), &r, "alive") else {
                    return;
                };
                if only.as_ref().is_some_and(|o| !o.contains(&id.0)) {
                    return;
                }
                let mut set = seen.lock().unwrap_or_else(PoisonError::into_inner);
                if sample.kind() == SampleKind::Put {
                    set.insert(id.0);
                } else {
                    set.remove(&id.0);
                }
            })
            .await
            .map_err(|e| anyhow::anyhow!("cannot watch {key}: {e}"))?;
        Ok(Self {
            ids,
            _subscriber: subscriber,
        })
    }

    /// Agents alive now.
    pub fn count(&self) -> usize {
        self.ids
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .len()
    }
}

/// Says once, when the world starts sampling, how long its agents took to
/// join (from `up` starting them), or which are missing if it started
/// without them; while they join, what the progress line shows.
#[derive(Debug)]
pub struct StartWatch {
    said: bool,
    since: Instant,
}

impl Default for StartWatch {
    fn default() -> Self {
        Self {
            said: false,
            since: Instant::now(),
        }
    }
}

impl StartWatch {
    /// Whether this state is the first one sampling (true once).
    pub fn first_sample(&mut self, state: &WorldState) -> bool {
        if self.said || state.phase == Phase::Waiting {
            return false;
        }
        self.said = true;
        true
    }

    /// The line for the world's first sample: every agent joined in so many
    /// seconds.
    pub fn all_joined(&self, total: usize) -> String {
        format!(
            "all {total} agents joined in {:.1} s",
            self.since.elapsed().as_secs_f64()
        )
    }

    /// The progress line while the agents join (none once the world
    /// samples): `alive` of `total` agents hold their liveliness token.
    pub fn joining(
        &self,
        state: &WorldState,
        alive: usize,
        total: usize,
        unstarted: usize,
    ) -> Option<String> {
        (state.phase == Phase::Waiting).then(|| self.join_line(alive, total, unstarted))
    }

    /// "joining: `alive` of `total` agents in so many seconds", and how many
    /// wait for their wave.
    fn join_line(&self, alive: usize, total: usize, unstarted: usize) -> String {
        let waiting = if unstarted > 0 {
            format!(", {unstarted} waiting for their wave")
        } else {
            String::new()
        };
        format!(
            "joining: {alive} of {total} agents in {:.0} s{waiting}",
            self.since.elapsed().as_secs_f64()
        )
    }
}

/// How often a line says how the agents' joining goes (in logs/supervisor.log,
/// and above the progress bar on a terminal).
const JOIN_LINE_EVERY: std::time::Duration = std::time::Duration::from_secs(10);

/// `up`'s view of its agents joining: it paces the start-up waves by the
/// agents' liveliness tokens, and says how the joining goes and how it ended.
#[derive(Debug)]
pub struct Joining {
    alive: Option<AliveCount>,
    watch: StartWatch,
    last_line: Instant,
    total: usize,
}

impl Joining {
    /// Counts on `observer` the agents of `run`'s `total` vehicles as they
    /// join (with no session to count on, the waves are not paced: every
    /// agent starts at once).
    pub async fn new(
        observer: Option<&zenoh::Session>,
        run: &RunName,
        total: usize,
    ) -> anyhow::Result<Self> {
        let alive = match observer {
            Some(s) => Some(AliveCount::declare(s, run, None).await?),
            None => None,
        };
        Ok(Self {
            alive,
            watch: StartWatch::default(),
            last_line: Instant::now(),
            total,
        })
    }

    /// Starts the agents whose wave has come.
    pub fn pace(&self, agents: &mut crate::launch::supervise::Supervisor) -> anyhow::Result<()> {
        if agents.unstarted() > 0 {
            agents.start_more(
                self.alive
                    .as_ref()
                    .map_or(usize::MAX / 2, AliveCount::count),
            )?;
        }
        Ok(())
    }

    /// What to say when the world did not answer for its state: while the
    /// agents join (a busy world answers late), every ten seconds the count
    /// of their liveliness tokens, which needs no answer from it.
    pub fn unanswered(&mut self, unstarted: usize) -> Option<String> {
        let alive = self.alive.as_ref()?.count();
        if self.watch.said || self.last_line.elapsed() < JOIN_LINE_EVERY {
            return None;
        }
        self.last_line = Instant::now();
        Some(format!(
            "{} (the world did not answer for its state within 1 s)",
            self.watch.join_line(alive, self.total, unstarted)
        ))
    }

    /// The line for a run stopped before the world took its first sample:
    /// how many agents had joined (none if it did sample).
    pub fn stopped_while_joining(&self) -> Option<String> {
        if self.watch.said {
            return None;
        }
        let alive = self.alive.as_ref()?.count();
        Some(format!(
            "stopped while joining: {alive} of {} agents had joined in {:.0} s",
            self.total,
            self.watch.since.elapsed().as_secs_f64()
        ))
    }

    /// What to say of the world's `state` (without its vehicles): a line
    /// every ten seconds while the agents join, one when the world
    /// takes its first sample (asking `s` for its whole state once if some
    /// agent is missing); and the progress line while they join.
    pub async fn look(
        &mut self,
        s: &zenoh::Session,
        run: &RunName,
        state: &WorldState,
        unstarted: usize,
    ) -> (Vec<String>, Option<String>) {
        let total = self.total;
        let alive = self
            .alive
            .as_ref()
            .map_or(state.agents_alive, AliveCount::count);
        let progress = self.watch.joining(state, alive, total, unstarted);
        let mut said = Vec::new();
        if let Some(line) = &progress
            && self.last_line.elapsed() >= JOIN_LINE_EVERY
        {
            self.last_line = Instant::now();
            said.push(line.clone());
        }
        if self.watch.first_sample(state) {
            said.push(if state.agents_alive >= total {
                self.watch.all_joined(total)
            } else {
                // Which are missing: the whole state, once.
                let whole: Option<WorldState> = scentswarm_net::query::get_one(
                    s,
                    &keys::world_state(run),
                    std::time::Duration::from_secs(10),
                )
                .await
                .ok()
                .flatten();
                whole.map_or_else(
                    || {
                        format!(
                            "the world started with {} of its {total} agents (join timeout)",
                            state.agents_alive
                        )
                    },
                    |w| started_without(&w),
                )
            });
        }
        (said, progress)
    }
}

/// The line for a world that started sampling without some of its agents
/// (its join timeout), from its whole state.
pub fn started_without(state: &WorldState) -> String {
    let missing: Vec<VehicleId> = state
        .vehicles
        .iter()
        .filter(|v| !v.alive)
        .map(|v| VehicleId(v.pose.id))
        .collect();
    format!(
        "the world started without {} of its {} agents (join timeout): {}",
        missing.len(),
        state.vehicles.len(),
        list(&missing)
    )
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
