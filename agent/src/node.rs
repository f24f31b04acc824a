//! The agent's life: spawn record, liveliness token, state queryable, and the
//! Sense → controller → Cmd loop.

use crate::state::{AgentState, CmdJson, Counters, SenseJson, ekf_of};
use scentswarm_common::keys::{self, RunName};
use scentswarm_common::scenario::VehicleId;
use scentswarm_common::spawn::SpawnRecord;
use scentswarm_common::wire::{self, Cmd, Sense, WIRE_VERSION};
use scentswarm_common::{Measurement, NeighbourContact, angle};
use std::future::Future;
use std::sync::{Arc, Mutex};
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
}

/// Why a spawn record could not be used.
fn parse_spawn(bytes: &[u8], id: VehicleId) -> anyhow::Result<SpawnRecord> {
    Ok(SpawnRecord::decode(bytes, id)?)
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
                Ok(sample) => match parse_spawn(&sample.payload().to_bytes(), o.id) {
                    Ok(r) => return Ok(r),
                    Err(e) => tracing::warn!("{key}: {e:#}"),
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

/// Checks a decoded Sense for this vehicle and turns it into a measurement.
fn measurement_of(s: &Sense, id: VehicleId) -> Result<Measurement, &'static str> {
    if s.id != id.0 {
        return Err("for another vehicle");
    }
    let contact = match s.contact {
        Some((r, a)) if r > 0.0 => Some(NeighbourContact {
            range_m: r,
            bearing: angle::wrap_two_pi(a),
        }),
        Some(_) => return Err("range not positive"),
        None => None,
    };
    Ok(Measurement {
        goal_bearing: angle::wrap_two_pi(s.goal_bearing),
        contact,
    })
}

/// Runs the agent until `shutdown` resolves.
pub async fn run(
    o: AgentOptions,
    session: zenoh::Session,
    shutdown: impl Future<Output = ()>,
) -> anyhow::Result<()> {
    tokio::pin!(shutdown);
    let spawn = tokio::select! {
        r = fetch_spawn(&session, &o) => r?,
        () = &mut shutdown => return Ok(()),
    };
    tracing::info!("vehicle {} runs the {} controller", o.id, spawn.controller);
    let (law, mut controller) = spawn.controller();

    let state = Arc::new(Mutex::new(AgentState {
        run: o.run.to_string(),
        id: o.id.0,
        controller: spawn.controller,
        last_sense: None,
        last_cmd: None,
        ekf: ekf_of(&controller),
        counters: Counters::default(),
    }));

    let state_key = keys::agent_state(&o.run, o.id);
    let shared = Arc::clone(&state);
    let reply_key = state_key.clone();
    let _queryable = session
        .declare_queryable(&state_key)
        .callback(move |query| {
            let json = match shared.lock() {
                Ok(s) => serde_json::to_vec(&*s).unwrap_or_default(),
                Err(_) => b"{}".to_vec(),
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
        .map_err(|e| anyhow::anyhow!("declare {state_key}: {e}"))?;
    let Link {
        cmd_key,
        publisher,
        subscriber,
        _token,
    } = declare_link(&session, &o).await?;

    let mut last_tick: Option<u64> = None;
    let mut last_cmd: Option<Vec<u8>> = None;
    loop {
        let sample = tokio::select! {
            s = subscriber.recv_async() => match s {
                Ok(s) => s,
                Err(_) => break,
            },
            () = &mut shutdown => break,
        };
        // Checks and counts under the state lock; never across the publish below.
        let checked = {
            let mut st = state
                .lock()
                .map_err(|_| anyhow::anyhow!("agent state poisoned"))?;
            st.counters.received += 1;
            match wire::decode::<Sense>(&sample.payload().to_bytes()) {
                Err(e) => {
                    st.counters.rejected += 1;
                    tracing::debug!("rejected Sense: {e}");
                    None
                }
                Ok(sense) => match measurement_of(&sense, o.id) {
                    Err(why) => {
                        st.counters.rejected += 1;
                        tracing::debug!("rejected Sense for tick {}: {why}", sense.tick);
                        None
                    }
                    Ok(_) if last_tick.is_some_and(|t| sense.tick < t) => {
                        st.counters.out_of_order += 1;
                        None
                    }
                    Ok(_) if last_tick == Some(sense.tick) => {
                        st.counters.replayed += 1;
                        Some(None)
                    }
                    Ok(m) => Some(Some((sense, m))),
                },
            }
        };
        let (sense, m) = match checked {
            None => continue,
            // Asked again for the tick last answered: the same answer again.
            Some(None) => {
                if let Some(b) = &last_cmd
                    && let Err(e) = publisher.put(b.clone()).await
                {
                    tracing::warn!("publish {cmd_key}: {e}");
                }
                continue;
            }
            Some(Some(x)) => x,
        };
        last_tick = Some(sense.tick);
        let u = law.command(&mut controller, &m);
        let cmd = Cmd {
            version: WIRE_VERSION,
            id: o.id.0,
            tick: sense.tick,
            u1: u.left,
            u2: u.right,
        };
        let bytes = wire::encode(&cmd);
        last_cmd = Some(bytes.clone());
        if let Err(e) = publisher.put(bytes).await {
            tracing::warn!("publish {cmd_key}: {e}");
            continue;
        }
        let mut st = state
            .lock()
            .map_err(|_| anyhow::anyhow!("agent state poisoned"))?;
        st.counters.answered += 1;
        st.last_sense = Some(SenseJson::from(&sense));
        st.last_cmd = Some(CmdJson::from(&cmd));
        st.ekf = ekf_of(&controller);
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
    let Link {
        cmd_key,
        publisher,
        subscriber,
        _token,
    } = declare_link(&session, &o).await?;
    loop {
        tokio::select! {
            s = subscriber.recv_async() => match s {
                Ok(sample) => {
                    if let Err(e) = publisher.put(sample.payload().clone()).await {
                        tracing::warn!("publish {cmd_key}: {e}");
                    }
                }
                Err(_) => break,
            },
            () = &mut shutdown => break,
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn foreign_or_impossible_senses_are_refused() {
        let good = Sense {
            version: WIRE_VERSION,
            id: 4,
            tick: 1,
            t: 1.0,
            goal_bearing: 7.0,
            contact: Some((2.0, -1.0)),
        };
        let m = measurement_of(&good, VehicleId(4)).expect("valid");
        assert!((0.0..std::f64::consts::TAU).contains(&m.goal_bearing));
        assert!(measurement_of(&good, VehicleId(5)).is_err());
        let zero = Sense {
            contact: Some((0.0, 1.0)),
            ..good
        };
        assert!(measurement_of(&zero, VehicleId(4)).is_err());
    }

    #[test]
    fn spawn_records_are_checked() {
        let s = scentswarm_common::scenario::builtin::multi();
        let r = SpawnRecord::of(&s, VehicleId(2)).expect("exists");
        let json = serde_json::to_vec(&r).expect("json");
        assert!(parse_spawn(&json, VehicleId(2)).is_ok());
        assert!(parse_spawn(&json, VehicleId(3)).is_err());
        assert!(parse_spawn(b"{\"id\": 2}", VehicleId(2)).is_err());
    }
}
