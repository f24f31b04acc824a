//! The agent's life: spawn record, state queryable, link (subscriber,
//! publisher, liveliness token), and the Sense → controller → Cmd loop. What
//! to do with each Sense is the protocol's [`Responder`]; this module is only
//! the adapter to Zenoh.

use crate::state::ekf_of;
use scentswarm_common::controller::{BuiltIn, Controller};
use scentswarm_common::keys::{self, RunName};
use scentswarm_common::protocol::{AgentState, CmdReport, Received, Responder, SenseReport};
use scentswarm_common::scenario::VehicleId;
use scentswarm_common::spawn::SpawnRecord;
use std::future::Future;
use std::sync::{Arc, Mutex, PoisonError};
use std::time::Duration;
use zenoh::Wait;
use zenoh::bytes::Encoding;

/// What the agent is.
#[derive(Debug, Clone)]
pub struct AgentOptions {
    /// The run it belongs to.
    pub run: RunName,
    /// Its vehicle.
    pub id: VehicleId,
    /// What it reports as its implementation in its state (language, program,
    /// version), such as `rust scentswarm-agent 0.1.0`.
    pub implementation: String,
}

/// The built-in agent's implementation string.
pub fn built_in_implementation() -> String {
    format!("rust scentswarm-agent {}", env!("CARGO_PKG_VERSION"))
}

/// The controller the spawn record names, built in (an error for `external`).
pub fn built_in(spawn: &SpawnRecord) -> anyhow::Result<BuiltIn> {
    let (law, state) = spawn.controller()?;
    Ok(BuiltIn::new(law, state))
}

/// Asks the world for the spawn record until it answers with a valid one.
pub async fn fetch_spawn(
    session: &zenoh::Session,
    o: &AgentOptions,
) -> anyhow::Result<SpawnRecord> {
    let key = keys::world_spawn(&o.run, o.id);
    let mut wait = Duration::from_millis(100);
    loop {
        let replies = session
            .get(&key)
            .timeout(Duration::from_secs(2))
            .await
            .map_err(|e| anyhow::anyhow!("query {key}: {e}"))?;
        while let Ok(reply) = replies.recv_async().await {
            match reply.result() {
                Ok(sample) => match SpawnRecord::decode(&sample.payload().to_bytes(), o.id) {
                    Ok(r) => return Ok(r),
                    Err(e) => tracing::warn!("{key}: {e}"),
                },
                Err(e) => tracing::warn!(
                    "{key}: the world refused: {:?}",
                    e.payload().try_to_string()
                ),
            }
        }
        tracing::info!("no spawn record at {key} yet; asking again in {wait:?}");
        tokio::time::sleep(wait).await;
        wait = (wait * 2).min(Duration::from_secs(2));
    }
}

/// The agent's side of the link: Cmd publisher, Sense subscriber, and the
/// liveliness token, declared last so the world never sees an agent that could
/// still miss a Sense (declarations travel in order over one session).
struct Link {
    cmd_key: String,
    publisher: zenoh::pubsub::Publisher<'static>,
    subscriber:
        zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>,
    _token: zenoh::liveliness::LivelinessToken,
}

async fn declare_link(session: &zenoh::Session, o: &AgentOptions) -> anyhow::Result<Link> {
    let cmd_key = keys::cmd(&o.run, o.id);
    let publisher = session
        .declare_publisher(cmd_key.clone())
        .await
        .map_err(|e| anyhow::anyhow!("publisher {cmd_key}: {e}"))?;
    let sense_key = keys::sense(&o.run, o.id);
    let subscriber = session
        .declare_subscriber(&sense_key)
        .await
        .map_err(|e| anyhow::anyhow!("subscribe {sense_key}: {e}"))?;
    let alive_key = keys::alive(&o.run, o.id);
    let token = session
        .liveliness()
        .declare_token(&alive_key)
        .await
        .map_err(|e| anyhow::anyhow!("liveliness token {alive_key}: {e}"))?;
    Ok(Link {
        cmd_key,
        publisher,
        subscriber,
        _token: token,
    })
}

/// Serves the agent's state on `agent/{id}/state`.
async fn serve_state(
    session: &zenoh::Session,
    o: &AgentOptions,
    state: &Arc<Mutex<AgentState>>,
) -> anyhow::Result<zenoh::query::Queryable<()>> {
    let key = keys::agent_state(&o.run, o.id);
    let (shared, reply_key) = (Arc::clone(state), key.clone());
    session
        .declare_queryable(&key)
        .callback(move |query| {
            let json = {
                let st = shared.lock().unwrap_or_else(PoisonError::into_inner);
                serde_json::to_vec(&*st).unwrap_or_default()
            };
            if let Err(e) = query
                .reply(&reply_key, json)
                .encoding(Encoding::APPLICATION_JSON)
                .wait()
            {
                tracing::warn!("reply on {reply_key}: {e}");
            }
        })
        .await
        .map_err(|e| anyhow::anyhow!("declare {key}: {e}"))
}

/// Runs the agent with the controller `make` builds from the spawn record,
/// until `shutdown` resolves.
pub async fn run<C: Controller>(
    o: AgentOptions,
    session: zenoh::Session,
    shutdown: impl Future<Output = ()>,
    make: impl FnOnce(&SpawnRecord) -> anyhow::Result<C>,
) -> anyhow::Result<()> {
    tokio::pin!(shutdown);
    let spawn = tokio::select! {
        r = fetch_spawn(&session, &o) => r?,
        () = &mut shutdown => return Ok(()),
    };
    let mut controller = make(&spawn)?;
    tracing::info!(
        "vehicle {} runs {} (the spawn record's controller: {})",
        o.id,
        o.implementation,
        spawn.controller
    );
    let state = Arc::new(Mutex::new(AgentState {
        run: o.run.to_string(),
        id: o.id.0,
        controller: spawn.controller,
        implementation: o.implementation.clone(),
        last_sense: None,
        last_cmd: None,
        ekf: ekf_of(&controller),
        counters: Default::default(),
        chip: controller.chip(),
    }));
    let _queryable = serve_state(&session, &o, &state).await?;
    let link = declare_link(&session, &o).await?;
    let mut responder = Responder::new(o.id);
    loop {
        let sample = tokio::select! {
            s = link.subscriber.recv_async() => match s {
                Ok(s) => s,
                Err(_) => break,
            },
            () = &mut shutdown => break,
        };
        let bytes = sample.payload().to_bytes();
        let (reply, fresh) = match responder.receive(&bytes) {
            Received::Fresh { sense, measurement } => match controller.try_command(&measurement) {
                Some(u) => (responder.answer(&sense, u).to_vec(), Some(sense)),
                None => {
                    // No answer to vouch for: nothing is sent, the world's
                    // failsafe acts.
                    responder.unanswered();
                    let mut st = state.lock().unwrap_or_else(PoisonError::into_inner);
                    st.counters = responder.counters();
                    st.last_sense = Some(SenseReport::from(&sense));
                    st.chip = controller.chip();
                    continue;
                }
            },
            // Asked again for the tick last answered: the same answer again.
            Received::Repeat(b) => (b.to_vec(), None),
            Received::Dropped => {
                state
                    .lock()
                    .unwrap_or_else(PoisonError::into_inner)
                    .counters = responder.counters();
                continue;
            }
        };
        if let Err(e) = link.publisher.put(reply).await {
            tracing::warn!("publish {}: {e}", link.cmd_key);
        }
        let mut st = state.lock().unwrap_or_else(PoisonError::into_inner);
        st.counters = responder.counters();
        if let Some(sense) = fresh {
            st.last_sense = Some(SenseReport::from(&sense));
            st.last_cmd = responder.last_cmd().map(CmdReport::from);
            st.ekf = ekf_of(&controller);
            st.chip = controller.chip();
        }
    }
    if let Some(c) = controller.chip() {
        tracing::info!(
            "vehicle {}'s chip: {} answers, {} frame errors, {} timeouts, {} retries; {}–{} cycles a call; \
             the serial link at most {:.0} µs",
            o.id,
            c.answers,
            c.frame_errors,
            c.timeouts,
            c.retries,
            c.cycles_min,
            c.cycles_max,
            c.uart_us_max
        );
    }
    tracing::info!("vehicle {} stops", o.id);
    Ok(())
}

/// The bare echo of the distributed benchmark: answers every message on
/// `sense/{id}` with the same bytes on `cmd/{id}`, with no decoding and no model,
/// so the benchmark can measure what Zenoh alone costs.
pub async fn echo(
    o: AgentOptions,
    session: zenoh::Session,
    shutdown: impl Future<Output = ()>,
) -> anyhow::Result<()> {
    tokio::pin!(shutdown);
    let link = declare_link(&session, &o).await?;
    loop {
        tokio::select! {
            s = link.subscriber.recv_async() => match s {
                Ok(sample) => {
                    if let Err(e) = link.publisher.put(sample.payload().clone()).await {
                        tracing::warn!("publish {}: {e}", link.cmd_key);
                    }
                }
                Err(_) => break,
            },
            () = &mut shutdown => break,
        }
    }
    Ok(())
}
