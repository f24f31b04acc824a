//! The world's Zenoh declarations: the spawn and state queryables, the command
//! subscriber, `ctl/faults` (put and get) and the agents' liveliness. Each
//! callback only decodes, checks and stores; the sample loop does the rest.

use super::shared::{Shared, lock};
use scentswarm_model::scenario::Scenario;
use scentswarm_protocol::keys::{self, RunName, StateVehicles};
use scentswarm_protocol::{FaultList, FaultProfile, SpawnRecord};
use std::collections::HashSet;
use std::sync::Arc;
use std::sync::atomic::Ordering;
use zenoh::Wait;
use zenoh::bytes::Encoding;
use zenoh::pubsub::Subscriber;
use zenoh::query::{Query, Queryable};
use zenoh::sample::{Sample, SampleKind};

/// Everything the world declared; dropping it undeclares them.
#[derive(Debug)]
pub(crate) struct Declarations {
    _spawn: Queryable<()>,
    _state: Queryable<()>,
    _commands: Vec<Subscriber<()>>,
    _fault_puts: Subscriber<()>,
    _fault_gets: Queryable<()>,
    _alive: Subscriber<()>,
}

fn failed(what: String) -> impl FnOnce(zenoh::Error) -> anyhow::Error {
    move |e| anyhow::anyhow!("{what}: {e}")
}

/// Replies `json` on `key` (a queryable's own concrete key: ZENOH-NOTES).
fn reply_json(query: &Query, key: &str, json: Vec<u8>) {
    if let Err(e) = query
        .reply(key, json)
        .encoding(Encoding::APPLICATION_JSON)
        .wait()
    {
        tracing::warn!("reply on {key}: {e}");
    }
}

/// Declares everything of run `run` of scenario `s`.
pub(crate) async fn declare(
    session: &zenoh::Session,
    run: &RunName,
    s: &Scenario,
    shared: &Arc<Shared>,
) -> anyhow::Result<Declarations> {
    Ok(Declarations {
        _spawn: spawn_records(session, run, s).await?,
        _state: state(session, run, shared).await?,
        _commands: commands(session, run, s, shared).await?,
        _fault_puts: fault_puts(session, run, s, shared).await?,
        _fault_gets: fault_gets(session, run, shared).await?,
        _alive: liveliness(session, run, shared).await?,
    })
}

/// Spawn records, for exact keys and wildcards alike (each reply on its own key).
async fn spawn_records(
    session: &zenoh::Session,
    run: &RunName,
    s: &Scenario,
) -> anyhow::Result<Queryable<()>> {
    let mut records: Vec<(String, Vec<u8>)> = Vec::with_capacity(s.vehicles.len());
    for r in s.vehicles.iter().filter_map(|v| SpawnRecord::of(s, v.id)) {
        records.push((keys::world_spawn(run, r.id), serde_json::to_vec(&r)?));
    }
    session
        .declare_queryable(keys::world_spawn_all(run))
        .callback(move |query| {
            for (key, json) in &records {
                if let Ok(ke) = zenoh::key_expr::KeyExpr::new(key.as_str())
                    && query.key_expr().intersects(&ke)
                {
                    reply_json(&query, key, json.clone());
                }
            }
        })
        .await
        .map_err(failed("declare the spawn queryable".into()))
}

async fn state(
    session: &zenoh::Session,
    run: &RunName,
    shared: &Arc<Shared>,
) -> anyhow::Result<Queryable<()>> {
    let key = keys::world_state(run);
    let (sh, reply_key) = (Arc::clone(shared), key.clone());
    session
        .declare_queryable(&key)
        .callback(move |query| {
            let asked = query.parameters().get(StateVehicles::PARAMETER);
            let selection = match StateVehicles::parse(asked) {
                Ok(s) => s,
                Err(e) => {
                    if let Err(e) = query.reply_err(e.to_string()).wait() {
                        tracing::warn!("refuse a query on {reply_key}: {e}");
                    }
                    return;
                }
            };
            let answers = lock(&sh.state).clone();
            match answers.map(|a| a.json(&selection)) {
                Some(Ok(json)) => reply_json(&query, &reply_key, json),
                Some(Err(e)) => tracing::warn!("{reply_key}: {e}"),
                None => {}
            }
        })
        .await
        .map_err(failed(format!("declare {key}")))
}

/// A command on vehicle `i`'s key (`None`: a key of no vehicle of the run):
/// through the faults (if any) into the intake; wakes the clock when every
/// live agent has answered.
fn on_command(sh: &Shared, i: Option<usize>, period_s: f64, sample: &Sample) {
    let payload = sample.payload().to_bytes();
    let mut faults = lock(&sh.faults);
    let mut intake = lock(&sh.intake);
    match (faults.as_mut(), i) {
        (Some(links), Some(i)) => {
            let t = intake.tick() as f64 * period_s;
            intake.offer_through(links, i, t, &payload);
            intake.mark_answered(i);
        }
        (None, Some(i)) => {
            intake.offer_for(i, &payload);
        }
        (_, None) => {
            intake.offer(sample.key_expr().as_str(), &payload);
        }
    }
    if intake.all_alive_answered() {
        sh.notify.notify_one();
    }
}

/// The commands: one subscriber per vehicle on its own `cmd/{id}`, and one
/// on `cmd/*` that takes only what is for no vehicle of the run (counted as
/// unknown). A key the world subscribes to exactly is a resource of the
/// router's with its route kept, so an agent's put on it is routed without a
/// search; a put that only a wildcard matches is matched afresh against the
/// router's key tree each time (at 2 000 agents that search was a third of
/// the world's time on the CPU).
async fn commands(
    session: &zenoh::Session,
    run: &RunName,
    s: &Scenario,
    shared: &Arc<Shared>,
) -> anyhow::Result<Vec<Subscriber<()>>> {
    let period_s = s.sample_period_s;
    let mut subs = Vec::with_capacity(s.vehicles.len() + 1);
    // Vehicle `i` of the scenario is lane `i` of the intake.
    for (i, v) in s.vehicles.iter().enumerate() {
        let sh = Arc::clone(shared);
        subs.push(
            session
                .declare_subscriber(keys::cmd(run, v.id))
                .callback(move |sample| on_command(&sh, Some(i), period_s, &sample))
                .await
                .map_err(failed("subscribe to commands".into()))?,
        );
    }
    // `cmd/*` hears every vehicle's commands too: it keeps only the others.
    let (sh, r) = (Arc::clone(shared), run.clone());
    let ids: HashSet<u32> = s.vehicles.iter().map(|v| v.id.0).collect();
    subs.push(
        session
            .declare_subscriber(keys::cmd_all(run))
            .callback(move |sample| {
                let known = keys::id_of(sample.key_expr().as_str(), &r, "cmd")
                    .is_some_and(|id| ids.contains(&id.0));
                if !known {
                    on_command(&sh, None, period_s, &sample);
                }
            })
            .await
            .map_err(failed("subscribe to commands".into()))?,
    );
    Ok(subs)
}

/// `ctl/faults`: a put sets the whole fault list (installed at the next
/// sample); a bad one is refused, logged and counted.
async fn fault_puts(
    session: &zenoh::Session,
    run: &RunName,
    s: &Scenario,
    shared: &Arc<Shared>,
) -> anyhow::Result<Subscriber<()>> {
    let sh = Arc::clone(shared);
    let ids: Vec<u32> = s.vehicles.iter().map(|v| v.id.0).collect();
    session
        .declare_subscriber(keys::ctl_faults(run))
        .callback(
            move |sample| match FaultProfile::decode(&sample.payload().to_bytes(), &ids) {
                Ok(list) => *lock(&sh.fault_puts) = Some(list),
                Err(why) => {
                    sh.fault_requests.fetch_add(1, Ordering::Relaxed);
                    tracing::warn!("{}: refused: {why}", sample.key_expr());
                    *lock(&sh.fault_refusal) = Some(format!("refused: {why}"));
                }
            },
        )
        .await
        .map_err(failed("subscribe to ctl/faults".into()))
}

/// A get on `ctl/faults` reads the list, each fault marked active or not.
async fn fault_gets(
    session: &zenoh::Session,
    run: &RunName,
    shared: &Arc<Shared>,
) -> anyhow::Result<Queryable<()>> {
    let key = keys::ctl_faults(run);
    let (sh, reply_key) = (Arc::clone(shared), key.clone());
    session
        .declare_queryable(&key)
        .callback(move |query| {
            let list = {
                let faults = lock(&sh.faults);
                let tick = lock(&sh.intake).tick();
                FaultList {
                    tick,
                    faults: faults.as_ref().map(|f| f.list(tick)).unwrap_or_default(),
                }
            };
            match serde_json::to_vec(&list) {
                Ok(json) => reply_json(&query, &reply_key, json),
                Err(e) => tracing::warn!("{reply_key}: {e}"),
            }
        })
        .await
        .map_err(failed(format!("declare {key}")))
}

async fn liveliness(
    session: &zenoh::Session,
    run: &RunName,
    shared: &Arc<Shared>,
) -> anyhow::Result<Subscriber<()>> {
    let (sh, r) = (Arc::clone(shared), run.clone());
    session
        .liveliness()
        .declare_subscriber(keys::alive_all(run))
        .history(true)
        .callback(move |sample| {
            let Some(id) = keys::id_of(sample.key_expr().as_str(), &r, "alive") else {
                return;
            };
            let up = sample.kind() == SampleKind::Put;
            let mut intake = lock(&sh.intake);
            if let Some(i) = intake.index(id.0) {
                intake.set_alive(i, up);
                lock(&sh.liveliness).push((id, up));
            }
            drop(intake);
            sh.notify.notify_one();
        })
        .await
        .map_err(failed("watch liveliness".into()))
}
