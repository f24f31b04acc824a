//! The Zenoh boundary: each Sense is published on `sense/{id}` (through the
//! faults, if any) as soon as the world takes it; what arrived on `cmd/*` by
//! the clock's end of the sample is handed to the stepper.

use super::shared::{Shared, lock};
use crate::engine::World;
use crate::failsafe::Arrival;
use crate::faulty::{FaultyLinks, Outgoing};
use crate::stepper::{Boundary, Exchange};
use scentswarm_model::Measurement;
use scentswarm_model::scenario::{Scenario, VehicleId};
use scentswarm_protocol::keys::{self, RunName};
use scentswarm_protocol::wire::{self, Sense};
use scentswarm_records::Event;
use std::sync::Arc;
use std::sync::atomic::Ordering;
use zenoh::Wait;
use zenoh::key_expr::KeyExpr;

/// The world's side of the network.
pub(crate) struct ZenohBoundary {
    shared: Arc<Shared>,
    ids: Vec<u32>,
    period_s: f64,
    seed: u64,
    session: zenoh::Session,
    sense_keys: Vec<KeyExpr<'static>>,
    sense_late: Vec<bool>,
}

impl std::fmt::Debug for ZenohBoundary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ZenohBoundary")
            .field("vehicles", &self.ids.len())
            .finish_non_exhaustive()
    }
}

impl ZenohBoundary {
    /// Declares the Sense key of every vehicle of `s`: keys, not publishers,
    /// for a publisher asks the router to be told of every subscriber that
    /// matches it, and the router checks every agent's declarations against
    /// every such question (GUIDE.md, "Thousands of agents").
    pub(crate) async fn new(
        session: &zenoh::Session,
        run: &RunName,
        s: &Scenario,
        shared: Arc<Shared>,
    ) -> anyhow::Result<Self> {
        let mut sense_keys = Vec::with_capacity(s.vehicles.len());
        for v in &s.vehicles {
            sense_keys.push(
                session
                    .declare_keyexpr(keys::sense(run, v.id))
                    .await
                    .map_err(|e| anyhow::anyhow!("declare the key of a Sense: {e}"))?,
            );
        }
        Ok(Self {
            shared,
            ids: s.vehicles.iter().map(|v| v.id.0).collect(),
            period_s: s.sample_period_s,
            seed: s.seed,
            session: session.clone(),
            sense_keys,
            sense_late: vec![false; s.vehicles.len()],
        })
    }

    /// Installs a fault list put on `ctl/faults` since the last sample.
    fn install_fault_put(&self, faults: &mut Option<FaultyLinks>, k: u64, t: f64) -> bool {
        let Some(list) = lock(&self.shared.fault_puts).take() else {
            return false;
        };
        let epoch = self.shared.fault_profiles.fetch_add(1, Ordering::Relaxed) + 1;
        tracing::info!("ctl/faults: {} faults from t = {t} s", list.len());
        match faults.as_mut() {
            Some(links) => links.replace(list, self.period_s, epoch, k, t),
            None => {
                // No faults so far: the list goes into an empty one, so those
                // of its faults already in force start now (epoch 0 keeps the
                // seed as it is).
                let mut links =
                    FaultyLinks::new(Vec::new(), &self.ids, self.period_s, self.seed ^ epoch);
                links.replace(list, self.period_s, 0, k, t);
                *faults = Some(links);
            }
        }
        true
    }
}

impl ZenohBoundary {
    /// Agents that joined or left since the last call, as events at time `t`.
    pub(crate) fn liveliness_events(&self, t: f64, events: &mut Vec<Event>) {
        for (id, up) in std::mem::take(&mut *lock(&self.shared.liveliness)) {
            let e = if up {
                Event::AgentJoined { t, id }
            } else {
                Event::AgentLeft { t, id }
            };
            tracing::info!("{e:?}");
            events.push(e);
        }
    }
}

impl Boundary for ZenohBoundary {
    fn begin(&mut self, k: u64, t: f64, events: &mut Vec<Event>) {
        self.liveliness_events(t, events);
        let mut faults = lock(&self.shared.faults);
        let installed = self.install_fault_put(&mut faults, k, t);
        let mut intake = lock(&self.shared.intake);
        if installed {
            intake.under_faults();
        }
        intake.begin_tick(k);
        if let Some(links) = faults.as_mut() {
            links.begin_tick(k, t);
            intake.offer_due(links);
        }
    }

    fn exchange(
        &mut self,
        world: &mut World,
        k: u64,
        t: f64,
        _: &mut [Arrival],
        _: &mut Vec<Event>,
    ) -> Exchange {
        // Each Sense goes out as soon as it is encoded.
        for (i, m) in world.sense().iter().enumerate() {
            self.publish_sense(i, k, t, m);
        }
        Exchange::Later
    }

    fn collect(&mut self, _: u64, _: f64, arrivals: &mut [Arrival], events: &mut Vec<Event>) {
        let mut faults = lock(&self.shared.faults);
        let mut intake = lock(&self.shared.intake);
        let commands = intake.take();
        for (i, (a, c)) in arrivals.iter_mut().zip(commands).enumerate() {
            a.command = c.map(|(u, _)| u);
            a.late = c.is_some_and(|(_, late)| late);
            a.sense_lost = !intake.is_alive(i) || self.sense_late[i];
        }
        if let Some(links) = faults.as_mut() {
            events.extend(links.take_events());
        }
    }
}

impl ZenohBoundary {
    /// Publishes vehicle `i`'s Sense for sample `k` (through the faults, if any).
    fn publish_sense(&mut self, i: usize, k: u64, t: f64, m: &Measurement) {
        let encoded = wire::encode(&Sense::of(self.ids[i], k, t, m));
        let out = {
            let mut faults = lock(&self.shared.faults);
            let out = match faults.as_mut() {
                Some(links) => links.sense(i, k, t, encoded),
                None => Outgoing {
                    publish: vec![encoded],
                    answers: 1,
                    on_time: true,
                },
            };
            // Owed answers are set before the Senses go out, so no answer beats them.
            let mut intake = lock(&self.shared.intake);
            intake.set_expected(i, out.answers);
            intake.record.counters[i].sense_sent += out.publish.len() as u64;
            out
        };
        self.sense_late[i] = !out.on_time;
        // Block, not Zenoh's default Drop: under Drop a Sense that finds its
        // agent's queue busy for a millisecond is thrown away, and in a burst
        // of thousands the last few hundred of a sample were (PROTOCOL.md §2).
        // At one Sense a sample a queue never stays full; a hung agent's link
        // is closed by its lease long before its socket fills.
        for p in out.publish {
            if let Err(e) = self
                .session
                .put(&self.sense_keys[i], p)
                .congestion_control(zenoh::qos::CongestionControl::Block)
                .wait()
            {
                tracing::warn!("publish the Sense of {}: {e}", VehicleId(self.ids[i]));
            }
        }
    }
}
