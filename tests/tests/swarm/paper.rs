//! The paper's laws, checked on whole simulations: the stability lemma's bias
//! sweep, convergence without collisions, and bit-for-bit determinism.

use scentswarm_cli::report::reproduce::bias_scenario;
use scentswarm_model::controller::ControllerKind;
use scentswarm_model::noise::NoiseModel;
use scentswarm_model::scenario::{Overrides, Scenario, builtin};
use scentswarm_records::RunMetrics;
use scentswarm_records::TrajectoryCsv;
use scentswarm_world::Simulation;
use scentswarm_world::record::NullRecorder;

fn run(s: &Scenario) -> RunMetrics {
    Simulation::new(s)
        .run(&mut NullRecorder, &mut |_, _| {})
        .expect("no recorder errors")
}

fn ratio(m: &RunMetrics) -> f64 {
    m.summary.mean_final_distance_m / m.summary.mean_initial_distance_m
}

#[test]
fn a_bearing_bias_below_ninety_degrees_converges_and_above_diverges() {
    for (bias, converges) in [
        (85.0, true),
        (-85.0, true),
        (95.0, false),
        (-95.0, false),
        (0.0, true),
        (120.0, false),
    ] {
        let r = ratio(&run(&bias_scenario(bias).expect("valid")));
        if converges {
            assert!(r < 0.05, "bias {bias}°: final/initial {r} should converge");
        } else {
            assert!(r > 1.5, "bias {bias}°: final/initial {r} should diverge");
        }
    }
}

#[test]
fn exact_and_fuzzy_converge_without_collisions_in_multi() {
    for controller in [ControllerKind::Exact, ControllerKind::Fuzzy] {
        for seed in 1..=3 {
            let mut s = builtin::multi();
            s.apply(&Overrides {
                controller: Some(controller),
                seed: Some(seed),
                ..Overrides::default()
            })
            .expect("valid");
            let m = run(&s).summary;
            assert_eq!(m.collisions, 0, "{controller} seed {seed}");
            assert!(m.success, "{controller} seed {seed}: {m:?}");
        }
    }
}

#[test]
fn every_controller_reaches_the_goal_without_noise() {
    for controller in ControllerKind::PAPER {
        let mut s = builtin::single();
        s.apply(&Overrides {
            controller: Some(controller),
            noise: Some(NoiseModel::NONE),
            ..Overrides::default()
        })
        .expect("valid");
        let m = run(&s).summary;
        assert!(
            m.mean_final_distance_m < 0.5,
            "{controller}: {}",
            m.mean_final_distance_m
        );
        assert_eq!(m.arrived, 1, "{controller}");
    }
}

fn trajectory_bytes(s: &Scenario) -> Vec<u8> {
    let mut csv = TrajectoryCsv::new(Vec::new()).expect("header");
    Simulation::new(s)
        .run(&mut csv, &mut |_, _| {})
        .expect("in memory");
    csv.into_inner().expect("in memory")
}

#[test]
fn same_scenario_and_seed_replay_bit_for_bit() {
    for name in ["single", "multi", "ring", "random"] {
        let mut s = builtin::by_name(name).expect("built-in").expect("valid");
        s.apply(&Overrides {
            duration_s: Some(120.0),
            ..Overrides::default()
        })
        .expect("valid");
        for controller in ControllerKind::PAPER {
            let mut c = s.clone();
            c.apply(&Overrides {
                controller: Some(controller),
                ..Overrides::default()
            })
            .expect("valid");
            assert!(
                trajectory_bytes(&c) == trajectory_bytes(&c),
                "{name} {controller}"
            );
        }
    }
}

#[test]
fn a_vehicles_noise_does_not_depend_on_the_others() {
    // Vehicle 0 of `multi` sees the same goal-bearing noise whether or not the
    // other nine exist: its noise stream is its own.
    let full = builtin::multi();
    let mut alone = full.clone();
    alone.vehicles.truncate(1);
    let first_phi = |s: &Scenario| {
        let mut sim = Simulation::new(s);
        sim.step(&mut NullRecorder).expect("step");
        sim.world().measurements()[0].goal_bearing
    };
    // Measurements are of the sample just taken, before the step advanced: compare
    // the measured bearing minus the true one, which is the noise itself.
    let truth = |s: &Scenario| {
        let v = s.vehicles[0].pose;
        scentswarm_model::sensing::goal_bearing(&v, v.point_p(s.params.a_m), s.goal)
    };
    let noise_full = first_phi(&full) - truth(&full);
    let noise_alone = first_phi(&alone) - truth(&alone);
    assert_eq!(noise_full.to_bits(), noise_alone.to_bits());
}
