//! Network faults in the in-process simulation (model.md §6): reproducible,
//! partitions stop vehicles within `cmd_timeout` and heal, duplicates and
//! corrupted messages are counted and never applied.

use scentswarm_model::faults::{Direction, Effect, FaultSpec, Probability, Target, Window};
use scentswarm_model::scenario::{Scenario, builtin, file};
use scentswarm_records::Event;
use scentswarm_records::TrajectoryCsv;
use scentswarm_world::Simulation;
use scentswarm_world::record::Recorder;

/// Records the events beside a trajectory in memory.
struct Both {
    csv: TrajectoryCsv<Vec<u8>>,
    events: Vec<Event>,
}

impl Recorder for Both {
    fn sample(&mut self, w: &scentswarm_world::World) -> std::io::Result<()> {
        self.csv.sample(&w.sample())
    }
    fn event(&mut self, e: &Event) -> std::io::Result<()> {
        self.events.push(e.clone());
        Ok(())
    }
}

fn run(s: &Scenario) -> (Vec<u8>, Vec<Event>, Simulation) {
    let mut rec = Both {
        csv: TrajectoryCsv::new(Vec::new()).expect("header"),
        events: Vec::new(),
    };
    let mut sim = Simulation::new(s);
    sim.run(&mut rec, &mut |_, _| {}).expect("in memory");
    (rec.csv.into_inner().expect("bytes"), rec.events, sim)
}

fn with_faults(faults: Vec<FaultSpec>) -> Scenario {
    let mut s = builtin::multi();
    s.faults = faults;
    s
}

#[test]
fn a_faulty_run_is_reproducible_bit_for_bit() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../deploy/scenarios/lossy-multi.toml"
    );
    let s = file::load(std::path::Path::new(path)).expect("the shipped example loads");
    let (a, ea, sim) = run(&s);
    let (b, eb, _) = run(&s);
    assert!(a == b, "two runs of the same faulty scenario differ");
    assert_eq!(ea, eb);
    let c = sim.fault_counters().expect("faults");
    assert!(
        c.sense_dropped > 0 && c.cmd_dropped > 0 && c.delayed > 0,
        "{c:?}"
    );
    let mut other = s.clone();
    other.seed += 1;
    assert!(run(&other).0 != a, "another seed gives another run");
}

#[test]
fn a_partition_of_five_vehicles_for_60_s_stops_them_and_heals() {
    let cut = [0u32, 2, 4, 6, 8];
    let s = with_faults(vec![FaultSpec {
        target: Target::Ids(cut.to_vec()),
        window: Window {
            start_s: 100.0,
            duration_s: Some(60.0),
        },
        ..FaultSpec::new(Effect::Partition)
    }]);
    let (_, events, _) = run(&s);
    let t_of = |want: fn(&Event) -> Option<(f64, u32)>| -> Vec<(f64, u32)> {
        events.iter().filter_map(want).collect()
    };
    let stops = t_of(|e| match e {
        Event::StaleStop { t, id } => Some((*t, id.0)),
        _ => None,
    });
    let resumes = t_of(|e| match e {
        Event::Resumed { t, id } => Some((*t, id.0)),
        _ => None,
    });
    // Commands stop arriving at t = 100; the third sample without one is t = 102.
    let mut stopped: Vec<u32> = stops
        .iter()
        .map(|(t, id)| {
            assert_eq!(*t, 102.0, "vehicle {id} stopped at {t}");
            *id
        })
        .collect();
    stopped.sort_unstable();
    assert_eq!(stopped, cut);
    let mut resumed: Vec<u32> = resumes
        .iter()
        .map(|(t, id)| {
            assert_eq!(*t, 160.0, "vehicle {id} resumed at {t}");
            *id
        })
        .collect();
    resumed.sort_unstable();
    assert_eq!(resumed, cut);
    assert!(
        events
            .iter()
            .any(|e| matches!(e, Event::FaultStarted { t, .. } if *t == 100.0))
    );
    assert!(
        events
            .iter()
            .any(|e| matches!(e, Event::FaultEnded { t, .. } if *t == 160.0))
    );
}

#[test]
fn duplicates_are_counted_and_never_applied() {
    let (clean, _, _) = run(&builtin::multi());
    let dup = FaultSpec::new(Effect::Duplicate {
        probability: Probability::new(0.5).expect("a probability"),
    });
    let (got, _, sim) = run(&with_faults(vec![dup]));
    let c = sim.fault_counters().expect("faults");
    assert!(c.duplicated > 1000, "{c:?}");
    assert!(got == clean, "a duplicate changed the trajectory");
}

#[test]
fn corrupted_messages_are_counted_and_never_applied() {
    let corrupt = FaultSpec {
        direction: Direction::Cmd,
        ..FaultSpec::new(Effect::Corrupt {
            probability: Probability::new(0.2).expect("a probability"),
            bits: 1,
        })
    };
    let (got, events, sim) = run(&with_faults(vec![corrupt]));
    let c = sim.fault_counters().expect("faults");
    assert!(c.corrupted > 100 && c.corrupted == c.cmd_dropped, "{c:?}");
    let dropped = events
        .iter()
        .filter(|e| matches!(e, Event::MessageDropped { .. }))
        .count() as u64;
    assert_eq!(dropped, c.corrupted, "each one is in the events");
    let (clean, _, _) = run(&builtin::multi());
    assert!(
        got != clean,
        "a lost command is a held one: the run differs"
    );
}

/// The loss frontier the clearance failsafe holds (`scentswarm sweep loss`,
/// multi, 20 seeds): both controllers reach the goal in every run, without a
/// collision, at 40% independent loss and at 30% bursty loss (mean burst 4),
/// on both directions of every vehicle. Hold-then-stop does not (the fuzzy
/// controller: 85% and 20% success), which the last assertion keeps true so
/// that the comparison in the guide stays honest.
#[test]
fn the_clearance_failsafe_holds_the_loss_frontier_that_hold_then_stop_does_not() {
    use scentswarm_model::controller::ControllerKind;
    use scentswarm_model::scenario::{FailsafePolicy, Overrides};
    let points = [
        FaultSpec::loss(0.4).expect("a loss"),
        FaultSpec::burst_with_mean(0.3, 0.25).expect("a burst"),
    ];
    let outcome = |c: ControllerKind, failsafe: FailsafePolicy, fault: &FaultSpec| {
        let (mut successes, mut collisions) = (0, 0);
        for k in 0..20 {
            let mut s = builtin::multi();
            s.apply(&Overrides {
                controller: Some(c),
                seed: Some(1 + k),
                ..Overrides::default()
            })
            .expect("overrides");
            s.failsafe = failsafe;
            s.faults = vec![fault.clone()];
            let m = Simulation::new(&s)
                .run(&mut scentswarm_world::record::NullRecorder, &mut |_, _| {})
                .expect("in memory");
            successes += usize::from(m.summary.success);
            collisions += m.summary.collisions;
        }
        (successes, collisions)
    };
    let clearance = FailsafePolicy::Clearance {
        max_hold_samples: 10,
    };
    for c in [ControllerKind::Exact, ControllerKind::Fuzzy] {
        for f in &points {
            assert_eq!(outcome(c, clearance, f), (20, 0), "{c} under {f:?}");
        }
    }
    let (fuzzy_burst, _) = outcome(
        ControllerKind::Fuzzy,
        FailsafePolicy::HoldThenStop,
        &points[1],
    );
    assert!(
        fuzzy_burst < 20,
        "hold-then-stop holds the frontier too now: {fuzzy_burst}/20"
    );
}
