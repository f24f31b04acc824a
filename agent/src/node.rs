//! The agent's life: spawn record, state queryable, link (subscriber,
//! the Cmd key, liveliness token), and the Sense → controller → Cmd loop. What
//! to do with each Sense is the protocol's [`Responder`]; this module is only
//! the adapter to Zenoh.

use crate::ros2::{AgentRos, Ros2Options};
use crate::state::ekf_of;
use scentswarm_model::controller::{BuiltIn, Controller};
use scentswarm_model::scenario::VehicleId;
use scentswarm_net::session::{self, ClientOptions};
use scentswarm_protocol::keys::{self, RunName, StateVehicles};
use scentswarm_protocol::spawn::SpawnRecord;
use scentswarm_protocol::{
    AgentState, CmdReport, Phase, Received, Responder, SenseReport, WorldState,
};
use std::future::Future;
use std::sync::{Arc, Mutex, PoisonError};
use std::time::Duration;
use zenoh::Wait;
use zenoh::bytes::Encoding;
use zenoh::qos::CongestionControl;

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
    /// Also the ROS 2 node `vehicle_{id}` (and how).
    pub ros2: Option<Ros2Options>,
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

/// How long the agent waits for the world's answer with its spawn record. A
/// world that is not there answers at once (no queryable: an empty reply);
/// one that is there but busy with thousands of agents joining answers
/// late, and asking again sooner only adds to what it is busy with.
const SPAWN_ANSWER_WITHIN: Duration = Duration::from_secs(10);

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
            .timeout(SPAWN_ANSWER_WITHIN)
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

/// The agent's side of the link: the Cmd key, the Sense subscriber, and the
/// liveliness token, declared last so the world never sees an agent that could
/// still miss a Sense (declarations travel in order over one session).
struct Link {
    cmd_key: String,
    session: zenoh::Session,
    subscriber:
        zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>,
    _token: zenoh::liveliness::LivelinessToken,
}

async fn declare_link(session: &zenoh::Session, o: &AgentOptions) -> anyhow::Result<Link> {
    // A key, neither a publisher nor a declared key expression: a publisher
    // asks the router to tell it of every subscriber that matches it, which
    // makes every agent's joining cost the router more. The world subscribes
    // to this very key, so the router keeps its route (GUIDE.md, "Thousands
    // of agents").
    let cmd_key = keys::cmd(&o.run, o.id);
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
        session: session.clone(),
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

/// How long an agent that has heard a Sense may hear none before it asks the
/// world whether it is still being spoken to.
const DEAF_AFTER: Duration = Duration::from_secs(5);
/// Senses the world may publish to the vehicle, unheard, over one second of
/// questions, before the agent counts itself deaf.
const DEAF_TICKS: u64 = 3;

/// Why [`Agent::drive`] returned.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ended {
    /// Shutdown.
    Stopped,
    /// The world goes on publishing Senses to the vehicle (or nothing answers
    /// over a connected router) but none has reached this agent for
    /// 5 s: its session no longer delivers, and the caller should
    /// open a new one.
    Deaf,
}

/// A running agent: its controller and state, kept across sessions.
pub struct Agent<C> {
    o: AgentOptions,
    controller: C,
    state: Arc<Mutex<AgentState>>,
    responder: Responder,
    params: scentswarm_model::VehicleParams,
    ros: Option<AgentRos>,
    /// Driven by a ROS 2 node that has shown up (it is waited for once).
    driven: bool,
}

/// Whether the agent's session still delivers: after [`DEAF_AFTER`] without a
/// Sense, it asks the world each second how many Senses it has published to
/// this vehicle. Senses the world's own fault layer drops are not published,
/// so a partition set with `scentswarm fault` never counts; a world that goes
/// on publishing [`DEAF_TICKS`] more that never arrive, or two questions in a
/// row unanswered over a connected router, mean the session has gone deaf.
#[derive(Debug, Default)]
struct DeafWatch {
    heard: Option<(std::time::Instant, u64)>,
    sent_then: Option<u64>,
    unanswered: u32,
}

impl DeafWatch {
    fn heard(&mut self, tick: u64) {
        *self = Self {
            heard: Some((std::time::Instant::now(), tick)),
            ..Self::default()
        };
    }

    /// True when the session has gone deaf.
    async fn check(&mut self, session: &zenoh::Session, o: &AgentOptions) -> bool {
        let Some((at, _)) = self.heard else {
            return false; // nothing heard yet: the run has not started
        };
        if at.elapsed() < DEAF_AFTER {
            return false;
        }
        // Its own vehicle only: thousands of agents may ask at once.
        let key = keys::world_state_with(&o.run, &StateVehicles::Only(vec![o.id]));
        let answer =
            scentswarm_net::query::get_one::<WorldState>(session, &key, Duration::from_secs(2))
                .await
                .ok()
                .flatten()
                .map(|w| {
                    let sent = w
                        .vehicles
                        .iter()
                        .find(|v| v.pose.id == o.id.0)
                        .map(|v| v.link.sense_sent);
                    (w.phase, sent)
                });
        let routers = if answer.is_none() {
            session.info().routers_zid().await.count()
        } else {
            0
        };
        self.judge(answer, routers)
    }

    /// The decision, given the world's answer (its phase and the Senses it
    /// published to this vehicle) or none, and the routers connected.
    fn judge(&mut self, answer: Option<(Phase, Option<u64>)>, routers: usize) -> bool {
        match answer {
            Some((phase, sent)) => {
                self.unanswered = 0;
                match (phase, sent, self.sent_then) {
                    (Phase::Running, Some(now), Some(then)) => now >= then + DEAF_TICKS,
                    (Phase::Running, Some(now), None) => {
                        self.sent_then = Some(now);
                        false
                    }
                    _ => false,
                }
            }
            None => {
                // No answer: deaf if a router is there to answer through.
                self.unanswered = if routers > 0 { self.unanswered + 1 } else { 0 };
                self.unanswered >= 2
            }
        }
    }
}

impl<C: Controller> Agent<C> {
    /// Fetches the spawn record and builds the controller; `None` if `shutdown`
    /// comes first.
    pub async fn start(
        o: AgentOptions,
        session: &zenoh::Session,
        shutdown: &mut std::pin::Pin<&mut impl Future<Output = ()>>,
        make: impl FnOnce(&SpawnRecord) -> anyhow::Result<C>,
    ) -> anyhow::Result<Option<Self>> {
        let spawn = tokio::select! {
            r = fetch_spawn(session, &o) => r?,
            () = shutdown.as_mut() => return Ok(None),
        };
        let controller = make(&spawn)?;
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
            host: scentswarm_net::host_name(),
            last_sense: None,
            last_cmd: None,
            ekf: ekf_of(&controller),
            counters: Default::default(),
            chip: controller.chip(),
            ros2: None,
        }));
        let responder = Responder::new(o.id);
        Ok(Some(Self {
            o,
            controller,
            state,
            responder,
            params: spawn.params,
            ros: None,
            driven: false,
        }))
    }

    /// Serves the vehicle on `session` until `shutdown`, or until the session
    /// has gone deaf ([`Ended::Deaf`]).
    pub async fn drive(
        &mut self,
        session: &zenoh::Session,
        shutdown: &mut std::pin::Pin<&mut impl Future<Output = ()>>,
    ) -> anyhow::Result<Ended> {
        let _queryable = serve_state(session, &self.o, &self.state).await?;
        // The ROS 2 node before the link: its Sense topic is there before
        // the world counts the agent in.
        self.ros = match &self.o.ros2 {
            Some(r) => Some(AgentRos::declare(session, self.o.id.0, r, &self.params).await?),
            None => None,
        };
        if let Some(r) = self.o.ros2.as_ref().filter(|r| r.drive.is_some())
            && !self.driven
        {
            if !crate::ros2::wait_for_driver(session, r.domain, self.o.id.0, shutdown).await? {
                return Ok(Ended::Stopped);
            }
            self.driven = true;
        }
        let link = declare_link(session, &self.o).await?;
        let mut watch = tokio::time::interval(Duration::from_secs(1));
        let mut deaf = DeafWatch::default();
        loop {
            let sample = tokio::select! {
                s = link.subscriber.recv_async() => match s {
                    Ok(s) => s,
                    Err(_) => return Ok(Ended::Stopped),
                },
                () = shutdown.as_mut() => return Ok(Ended::Stopped),
                _ = watch.tick() => {
                    if deaf.check(session, &self.o).await {
                        let (at, tick) = deaf.heard.unwrap_or((std::time::Instant::now(), 0));
                        let why = if deaf.unanswered > 0 {
                            "nothing answers its questions to the world, though a router is connected"
                        } else {
                            "the world goes on publishing them"
                        };
                        tracing::warn!(
                            "vehicle {}: no Sense for {:.0} s since tick {tick}, and {why}: its session \
                             delivers nothing, so it opens a new one",
                            self.o.id,
                            at.elapsed().as_secs_f64()
                        );
                        return Ok(Ended::Deaf);
                    }
                    continue;
                }
            };
            let bytes = sample.payload().to_bytes();
            if let Some(reply) = self.take(&bytes) {
                deaf.heard(reply.1);
                if let Some(b) = reply.0
                    && let Err(e) = link
                        .session
                        .put(&link.cmd_key, b)
                        .congestion_control(CongestionControl::Block)
                        .await
                {
                    tracing::warn!("publish {}: {e}", link.cmd_key);
                }
            }
        }
    }

    /// One Sense's bytes: what to send (if anything) and its tick, or `None`
    /// for a message dropped unread. The agent's state is kept up to date.
    fn take(&mut self, bytes: &[u8]) -> Option<(Option<Vec<u8>>, u64)> {
        let (out, fresh) = match self.responder.receive(bytes) {
            Received::Fresh { sense, measurement } => {
                if let Some(r) = &mut self.ros {
                    r.sense(&sense);
                }
                let reply = match self.controller.try_command(&measurement) {
                    Some(u) => {
                        if let Some(r) = &mut self.ros {
                            r.command(u);
                        }
                        Some(self.responder.answer(&sense, u).to_vec())
                    }
                    // No answer to vouch for: nothing is sent, the world's
                    // failsafe acts.
                    None => {
                        self.responder.unanswered();
                        None
                    }
                };
                (Some((reply, sense.tick)), Some(sense))
            }
            // Asked again for the tick last answered: the same answer again.
            Received::Repeat(b) => {
                let b = b.to_vec();
                let tick = self.responder.last_cmd().map_or(0, |c| c.tick);
                (Some((Some(b), tick)), None)
            }
            Received::Dropped => (None, None),
        };
        let mut st = self.state.lock().unwrap_or_else(PoisonError::into_inner);
        st.counters = self.responder.counters();
        if let Some(sense) = fresh {
            st.last_sense = Some(SenseReport::from(&sense));
            st.last_cmd = self.responder.last_cmd().map(CmdReport::from);
            st.ekf = ekf_of(&self.controller);
            st.chip = self.controller.chip();
            st.ros2 = self.ros.as_ref().map(AgentRos::report);
        }
        out
    }

    /// Logs what the chip counted, if there is one; then that the vehicle stops.
    pub fn stop(&self) {
        if let Some(c) = self.controller.chip() {
            tracing::info!(
                "vehicle {}'s chip: {} answers, {} frame errors, {} timeouts, {} retries; {}–{} cycles a call; \
                 the serial link at most {:.0} µs",
                self.o.id,
                c.answers,
                c.frame_errors,
                c.timeouts,
                c.retries,
                c.cycles_min,
                c.cycles_max,
                c.uart_us_max
            );
        }
        tracing::info!("vehicle {} stops", self.o.id);
    }
}

/// Runs the agent with the controller `make` builds from the spawn record,
/// on a session to `connect`, until `shutdown` resolves (the binary passes
/// [`scentswarm_net::shutdown_signal`]). The one driving loop of every agent
/// of ours: a session gone deaf (the world ticks on, nothing reaches the
/// agent) is closed and a new one opened, keeping the controller and its
/// state; a world that restarts is ridden out the same way.
pub async fn run<C: Controller>(
    o: AgentOptions,
    connect: &ClientOptions,
    shutdown: impl Future<Output = ()>,
    make: impl FnOnce(&SpawnRecord) -> anyhow::Result<C>,
) -> anyhow::Result<()> {
    tokio::pin!(shutdown);
    let mut session = tokio::select! {
        s = session::open_client(connect) => s?,
        () = &mut shutdown => return Ok(()),
    };
    let driven = drive_on(o, &mut session, connect, &mut shutdown, make).await;
    let _ = session.close().await;
    driven
}

/// [`run`]'s loop once the first session is open; `session` is the latest.
async fn drive_on<C: Controller>(
    o: AgentOptions,
    session: &mut zenoh::Session,
    connect: &ClientOptions,
    shutdown: &mut std::pin::Pin<&mut impl Future<Output = ()>>,
    make: impl FnOnce(&SpawnRecord) -> anyhow::Result<C>,
) -> anyhow::Result<()> {
    let Some(mut agent) = Agent::start(o, session, shutdown, make).await? else {
        return Ok(());
    };
    while agent.drive(session, shutdown).await? == Ended::Deaf {
        let _ = session.close().await;
        *session = tokio::select! {
            s = session::open_client(connect) => s?,
            () = shutdown.as_mut() => break,
        };
    }
    agent.stop();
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
                    if let Err(e) = link
                        .session
                        .put(&link.cmd_key, sample.payload().clone())
                        .congestion_control(CongestionControl::Block)
                        .await
                    {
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

/// Bytes of one message of the raw-socket floor, each way (as the bare echo's).
pub const RAW_MESSAGE: usize = 64;

/// The raw-socket floor's child: connects to the benchmark's hub at `hub` over
/// TCP (`TCP_NODELAY`) and sends every [`RAW_MESSAGE`]-byte message straight
/// back, with no Zenoh, no runtime and no model, until the hub hangs up.
pub fn raw_echo(hub: std::net::SocketAddr) -> anyhow::Result<()> {
    use std::io::{Read, Write};
    let mut stream = std::net::TcpStream::connect(hub)
        .map_err(|e| anyhow::anyhow!("cannot connect to the benchmark's hub at {hub}: {e}"))?;
    stream.set_nodelay(true)?;
    let mut buf = [0u8; RAW_MESSAGE];
    loop {
        match stream.read_exact(&mut buf) {
            Ok(()) => stream.write_all(&buf)?,
            Err(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => return Ok(()),
            Err(e) => return Err(e.into()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn deaf_only_when_the_world_publishes_what_never_arrives() {
        let mut w = DeafWatch::default();
        w.heard(7);
        // The world publishes nothing to it (a partition, a pause): never deaf.
        for _ in 0..10 {
            assert!(!w.judge(Some((Phase::Running, Some(8))), 1));
        }
        // It publishes two more, then a third: deaf.
        assert!(!w.judge(Some((Phase::Running, Some(10))), 1));
        assert!(w.judge(Some((Phase::Running, Some(11))), 1));
        // A finished or waiting world is not talking to it.
        let mut w = DeafWatch::default();
        assert!(!w.judge(Some((Phase::Finished, Some(8))), 1));
        assert!(!w.judge(Some((Phase::Finished, Some(80))), 1));
        // No answer: deaf on the second one if a router is connected, never without.
        let mut w = DeafWatch::default();
        assert!(!w.judge(None, 0) && !w.judge(None, 0) && !w.judge(None, 0));
        assert!(!w.judge(None, 1));
        assert!(w.judge(None, 1));
        // Hearing anything starts over.
        w.heard(9);
        assert!(!w.judge(None, 1));
    }
}
