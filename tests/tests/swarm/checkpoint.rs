//! Two rules of the model that the stepper must keep: sensing ties go to the
//! lowest id (model.md §2), and the world's checkpoint does not grow with the run.

use scentswarm_model::Pose;
use scentswarm_model::controller::ControllerKind;
use scentswarm_model::noise::NoiseModel;
use scentswarm_model::scenario::{Overrides, Scenario, VehicleId, VehicleSpec, builtin};
use scentswarm_protocol::keys::RunName;
use scentswarm_world::World;
use scentswarm_world::faulty::FaultyLinks;
use scentswarm_world::inprocess::InProcess;
use scentswarm_world::intake::CommandIntake;
use scentswarm_world::node::checkpoint::{Checkpoint, NodeRecord};
use scentswarm_world::record::NullRecorder;
use scentswarm_world::stepper::Stepper;

/// A vehicle at C = (x, y) facing east.
fn at(id: u32, x: f64, y: f64) -> VehicleSpec {
    VehicleSpec {
        id: VehicleId(id),
        pose: Pose {
            x_c: x,
            y_c: y,
            theta: 0.0,
        },
        controller: ControllerKind::Exact,
    }
}

/// Vehicle 0 between two others exactly 3 m north and south of it (the same x,
/// so |P_j − P_i| is exactly 3 for both); returns the id vehicle 0 senses and
/// the bearing it measures.
fn sensed_by_the_middle(north: u32, south: u32) -> (u32, f64) {
    let mut s = builtin::single();
    s.noise = NoiseModel::NONE;
    s.vehicles = vec![at(0, 0.0, 0.0), at(north, 0.0, 3.0), at(south, 0.0, -3.0)];
    let mut w = World::new(&s);
    let contact = w.sense()[0].contact.expect("both within range");
    assert_eq!(contact.range_m, 3.0, "an exact tie");
    let j = w.neighbour(0).expect("a neighbour");
    (w.ids()[j].0, contact.bearing)
}

#[test]
fn sensing_ties_go_to_the_lowest_id() {
    use std::f64::consts::FRAC_PI_2;
    // The grid visits the southern vehicle first (cells row by row, south to
    // north), so "first found" would pick it; the rule picks the lower id.
    let (id, bearing) = sensed_by_the_middle(1, 2);
    assert_eq!(id, 1, "north has the lower id");
    assert!(
        (bearing - FRAC_PI_2).abs() < 1e-12,
        "north is 90° left: {bearing}"
    );
    let (id, bearing) = sensed_by_the_middle(2, 1);
    assert_eq!(id, 1, "south has the lower id");
    assert!(
        (bearing - 3.0 * FRAC_PI_2).abs() < 1e-12,
        "south is 90° right (270°): {bearing}"
    );
}

/// The encoded checkpoint of 100 vehicles of `random` after `samples` samples,
/// and how many pairs of vehicles have collided by then.
fn checkpoint_bytes(samples: u64) -> (usize, usize) {
    let mut s: Scenario = builtin::random(100).expect("random scenario");
    s.apply(&Overrides {
        duration_s: Some(20_000.0),
        ..Overrides::default()
    })
    .expect("duration");
    let (mut stepper, mut agents) = (Stepper::new(&s), InProcess::new(&s));
    for _ in 0..samples {
        stepper.step(&mut agents, &mut NullRecorder).expect("step");
    }
    assert_eq!(stepper.next_tick(), samples);
    let pairs = stepper.metrics().summary.collisions;
    let ids: Vec<u32> = s.vehicles.iter().map(|v| v.id.0).collect();
    let run: RunName = "ckpt".parse().expect("run name");
    let intake = CommandIntake::new(run.clone(), &ids, s.params.v_max_m_s, false);
    let toml = scentswarm_model::scenario::file::to_toml(&s);
    let bytes = Checkpoint {
        run: run.as_str(),
        scenario_toml: toml.as_str(),
        stepper: &stepper,
        node: NodeRecord {
            intake: &intake.record,
            faults: &None::<FaultyLinks>,
            fault_profiles: 0,
        },
        csv_len: 0,
        events_len: 0,
    }
    .encode()
    .expect("encode");
    (bytes.len(), pairs)
}

/// Nothing in the checkpoint grows with the number of samples: not the paths
/// (read back from trajectory.csv on resume), not the round trips (each world
/// process measures its own), not a vehicle's arrival (a fixed-size field). The
/// one thing that grows is the set of pairs that ever collided (8 bytes a pair,
/// at most N(N−1)/2): the metrics count distinct colliding pairs.
#[test]
fn the_checkpoint_does_not_grow_with_the_run() {
    let ((short, pairs_short), (long, pairs_long)) =
        (checkpoint_bytes(100), checkpoint_bytes(10_000));
    eprintln!(
        "checkpoint of 100 vehicles: {short} B after 100 samples ({pairs_short} colliding pairs), \
         {long} B after 10 000 ({pairs_long} pairs)"
    );
    assert_eq!(long - 8 * pairs_long, short - 8 * pairs_short);
}
