//! The physics of a recorded run redone: each pose from the previous one and
//! its held command, the failsafe's stops, and every contact along the arcs.

use super::samples::{Row, Table};
use super::{Found, Lined};
use crate::events::Event;
use scentswarm_model::kinematics::{Heading, Pose, transition_from};
use scentswarm_model::params::CONTACT_CHECK_INTERVAL_S;
use scentswarm_model::scenario::Scenario;
use std::collections::HashSet;

/// How far a recorded pose may sit from its exact transition, m (and rad).
pub(crate) const TRANSITION_TOLERANCE_M: f64 = 1e-9;

/// How far apart a recomputed contact and its reported collision may be, s.
const CONTACT_TIME_TOLERANCE_S: f64 = 1e-6;

fn next_pose(r: &Row, wheel_base_m: f64, dt: f64) -> Pose {
    transition_from(&r.pose, Heading::of(r.pose.theta), r.u, wheel_base_m, dt)
}

/// Each pose against the exact transition from the one before; P against the
/// centre; each held command against v_max.
pub(crate) fn judge_transitions(s: &Scenario, table: &Table, found: &mut Found) {
    let (dt, p) = (s.sample_period_s, &s.params);
    let id = |i: usize| s.vehicles[i].id;
    for (k, now, next) in table.intervals() {
        for (i, (a, b)) in now.iter().zip(next).enumerate() {
            let (Some(a), Some(b)) = (a, b) else { continue };
            let want = next_pose(a, p.wheel_base_m, dt);
            let off = (b.pose.x_c - want.x_c).hypot(b.pose.y_c - want.y_c);
            let turn = (b.pose.theta - want.theta).abs();
            // Every number read is finite, so the distances are too.
            if off > TRANSITION_TOLERANCE_M || turn > TRANSITION_TOLERANCE_M {
                found.add(format!(
                    "vehicle {} at sample {} (trajectory.csv line {}): the pose ({}, {}, θ {}) is {off:.3e} m and {turn:.3e} rad from where sample {k}'s pose and held command ({}, {}) m/s put it",
                    id(i),
                    k + 1,
                    b.line,
                    b.pose.x_c,
                    b.pose.y_c,
                    b.pose.theta,
                    a.u.left,
                    a.u.right
                ));
            }
        }
    }
    for (k, slot) in table.slots.iter().enumerate() {
        for (i, r) in slot.iter().enumerate() {
            let Some(r) = r else { continue };
            let want = r.pose.point_p(p.a_m);
            let off = (r.p.0 - want.x).hypot(r.p.1 - want.y);
            if off > TRANSITION_TOLERANCE_M {
                found.add(format!(
                    "vehicle {} at sample {k} (trajectory.csv line {}): P is {off:.3e} m from a = {} m ahead of the centre",
                    id(i),
                    r.line,
                    p.a_m
                ));
            }
            if r.u.max_abs() > p.v_max_m_s * (1.0 + 1e-12) {
                found.add(format!(
                    "vehicle {} at sample {k} (trajectory.csv line {}): the held command ({}, {}) m/s exceeds v_max = {} m/s",
                    id(i),
                    r.line,
                    r.u.left,
                    r.u.right,
                    p.v_max_m_s
                ));
            }
        }
    }
}

/// A vehicle the failsafe stopped holds (0, 0) from that sample until it resumes.
pub(crate) fn judge_stops(s: &Scenario, table: &Table, events: &[Lined], found: &mut Found) {
    let tick = |t: f64| (t / s.sample_period_s).round() as usize;
    for (line, e) in events {
        let Event::StaleStop { t, id } = e else {
            continue;
        };
        let Some(i) = table.index_of(id.0) else {
            found.add(format!(
                "events.jsonl line {line}: stale_stop of vehicle {id}, which is not in the scenario"
            ));
            continue;
        };
        let row = table.slots.get(tick(*t)).and_then(|slot| slot[i].as_ref());
        if let Some(r) = row.filter(|r| r.u.max_abs() != 0.0) {
            found.add(format!(
                "vehicle {id} at t = {t} s: events.jsonl line {line} says the failsafe stopped it, but trajectory.csv line {} holds ({}, {}) m/s",
                r.line, r.u.left, r.u.right
            ));
        }
    }
}

/// One pair's contacts along one interval, as the world tests them: the
/// centres at `steps + 1` points of the arcs, a contact beginning where the
/// discs start to overlap. Returns whether they overlap at the interval's end.
fn pair_contacts(
    (a, b): (&Row, &Row),
    mut inside: bool,
    (r, dt, steps, touch): (f64, f64, u32, f64),
    mut begin: impl FnMut(f64),
) -> bool {
    let (ha, hb) = (Heading::of(a.pose.theta), Heading::of(b.pose.theta));
    for s in 0..=steps {
        let tau = dt * f64::from(s) / f64::from(steps);
        let pa = transition_from(&a.pose, ha, a.u, r, tau).centre();
        let pb = transition_from(&b.pose, hb, b.u, r, tau).centre();
        let touching = pa.distance(pb) < touch;
        if touching && !inside {
            begin(tau);
        }
        inside = touching;
    }
    inside
}

/// Every contact along the arcs against events.jsonl's collisions, both ways.
/// Returns the contacts found.
pub(crate) fn judge_collisions(
    s: &Scenario,
    table: &Table,
    events: &[Lined],
    found: &mut Found,
) -> usize {
    let (dt, p) = (s.sample_period_s, &s.params);
    let touch = 2.0 * p.body_radius_m;
    let steps = (dt / CONTACT_CHECK_INTERVAL_S - 1e-9).ceil().max(1.0) as u32;
    let reach = 2.0 * p.v_max_m_s * dt;
    let ids: Vec<u32> = s.vehicles.iter().map(|v| v.id.0).collect();
    let mut reported: Vec<(usize, f64, (u32, u32), bool)> = events
        .iter()
        .filter_map(|(line, e)| match e {
            Event::Collision { t, a, b, .. } => {
                Some((*line, *t, (a.0.min(b.0), a.0.max(b.0)), false))
            }
            _ => None,
        })
        .collect();
    let mut overlapping: HashSet<(u32, u32)> = HashSet::new();
    let mut contacts = 0;
    for (k, now, _) in table.intervals() {
        let t0 = k as f64 * dt;
        let mut order: Vec<(usize, &Row)> = now
            .iter()
            .enumerate()
            .filter_map(|(i, r)| r.as_ref().map(|r| (i, r)))
            .collect();
        order.sort_by(|x, y| x.1.pose.x_c.total_cmp(&y.1.pose.x_c));
        let mut still = HashSet::new();
        for (n, &(i, a)) in order.iter().enumerate() {
            for &(j, b) in &order[n + 1..] {
                if b.pose.x_c - a.pose.x_c >= touch + reach {
                    break;
                }
                let key = (ids[i].min(ids[j]), ids[i].max(ids[j]));
                let inside = overlapping.contains(&key);
                if !inside && a.pose.centre().distance(b.pose.centre()) >= touch + reach {
                    continue;
                }
                let end = pair_contacts(
                    (a, b),
                    inside,
                    (p.wheel_base_m, dt, steps, touch),
                    |tau| {
                        contacts += 1;
                        let t = t0 + tau;
                        match reported.iter_mut().find(|c| {
                        !c.3 && c.2 == key && (c.1 - t).abs() <= CONTACT_TIME_TOLERANCE_S
                    }) {
                        Some(c) => c.3 = true,
                        None => found.add(format!(
                            "vehicles {} and {} touch at t = {t:.2} s (centres closer than {touch} m) but events.jsonl reports no collision",
                            key.0, key.1
                        )),
                    }
                    },
                );
                if end {
                    still.insert(key);
                }
            }
        }
        overlapping = still;
    }
    for (line, t, (a, b), matched) in reported {
        if !matched {
            found.add(format!(
                "events.jsonl line {line}: a collision of vehicles {a} and {b} at t = {t} s that the trajectory does not show"
            ));
        }
    }
    contacts
}
