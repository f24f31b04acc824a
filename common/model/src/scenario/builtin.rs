//! The built-in scenarios (model.md §4), all with the goal at the origin:
//! `single` (paper figs. 7–8), `multi` (figs. 4–6), `ring` and `random`.

use super::{Layout, Scenario, ScenarioError, VehicleId, VehicleSpec};
use crate::controller::{AndMethod, ControllerKind, KalmanConfig};
use crate::kinematics::{Point, Pose};
use crate::noise::NoiseModel;
use crate::params::VehicleParams;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::HashMap;
use std::f64::consts::{PI, TAU};

/// Names of the built-in scenarios.
pub const NAMES: [&str; 4] = ["single", "multi", "ring", "random"];

/// Default number of vehicles in `ring`.
pub const RING_DEFAULT_COUNT: u32 = 10;
/// Default number of vehicles in `random`.
pub const RANDOM_DEFAULT_COUNT: u32 = 100;
/// Least distance between centres in a random layout, metres.
pub const RANDOM_MIN_SPACING_M: f64 = 1.5;

/// Default radius of the ring layout, metres.
pub fn default_ring_radius() -> f64 {
    30.0
}

fn base(name: &str, duration_s: f64) -> Scenario {
    Scenario {
        name: name.to_string(),
        seed: 1,
        duration_s,
        sample_period_s: 1.0,
        goal: Point::new(0.0, 0.0),
        params: VehicleParams::default(),
        fuzzy_and: AndMethod::Prod,
        noise: NoiseModel::PAPER,
        kalman: KalmanConfig::default(),
        cmd_timeout_samples: 3,
        failsafe: super::FailsafePolicy::HoldThenStop,
        faults: Vec::new(),
        default_controller: ControllerKind::Fuzzy,
        layout: None,
        vehicles: Vec::new(),
    }
}

fn vehicle(id: u32, x: f64, y: f64, theta: f64, controller: ControllerKind) -> VehicleSpec {
    VehicleSpec {
        id: VehicleId(id),
        pose: Pose {
            x_c: x,
            y_c: y,
            theta,
        },
        controller,
    }
}

/// `single`: one vehicle at C = (−35, −15), θ = 90°, for 1000 s.
pub fn single() -> Scenario {
    let mut s = base("single", 1000.0);
    s.vehicles = vec![vehicle(0, -35.0, -15.0, PI / 2.0, s.default_controller)];
    s
}

/// `multi`: ten vehicles in two rows of five, 3 m apart, the block centred at
/// (−20, −20), θ = 0, for 780 s. Ids 0–4 west to east at y = −21.5, 5–9 at y = −18.5.
pub fn multi() -> Scenario {
    let mut s = base("multi", 780.0);
    s.vehicles = (0..10)
        .map(|id| {
            let col = f64::from(id % 5);
            let y = if id < 5 { -21.5 } else { -18.5 };
            vehicle(id, -26.0 + 3.0 * col, y, 0.0, s.default_controller)
        })
        .collect();
    s
}

/// `ring`: `count` vehicles evenly on a circle of radius 30 m around the goal, facing it, 600 s.
pub fn ring(count: u32) -> Result<Scenario, ScenarioError> {
    let mut s = base("ring", 600.0);
    let layout = Layout::Ring {
        count,
        radius_m: default_ring_radius(),
    };
    s.layout = Some(layout);
    s.vehicles = generate(&layout, &s)?;
    Ok(s)
}

/// `random`: `count` vehicles uniform in a square (side 6·√count m, at least 20 m)
/// whose centre is offset from the goal by (−(side/2 + 10), −(side/2 + 10)), 600 s.
/// Headings are uniform; ids run row by row in 10 m bands, south to north, west to east.
pub fn random(count: u32) -> Result<Scenario, ScenarioError> {
    let mut s = base("random", 600.0);
    let layout = Layout::Random { count, side_m: 0.0 };
    s.layout = Some(layout);
    s.vehicles = generate(&layout, &s)?;
    Ok(s)
}

/// The built-in scenario called `name`, with its default vehicle count.
pub fn by_name(name: &str) -> Option<Result<Scenario, ScenarioError>> {
    match name {
        "single" => Some(Ok(single())),
        "multi" => Some(Ok(multi())),
        "ring" => Some(ring(RING_DEFAULT_COUNT)),
        "random" => Some(random(RANDOM_DEFAULT_COUNT)),
        _ => None,
    }
}

/// Side of a random layout's square, metres.
pub fn random_side_m(count: u32, side_m: f64) -> f64 {
    if side_m > 0.0 {
        side_m
    } else {
        (6.0 * f64::from(count).sqrt()).max(20.0)
    }
}

/// The vehicles a layout produces for a scenario (its goal, seed and default controller).
pub fn generate(layout: &Layout, s: &Scenario) -> Result<Vec<VehicleSpec>, ScenarioError> {
    let controller = s.default_controller;
    match *layout {
        Layout::Ring { count, radius_m } => {
            check_count(count)?;
            let spacing = 2.0 * radius_m * (PI / f64::from(count)).sin();
            if count > 1 && spacing < 2.0 * s.params.body_radius_m {
                return Err(ScenarioError::Override {
                    field: "layout.count".into(),
                    message: format!(
                        "{count} vehicles on a {radius_m} m ring are {spacing:.3} m apart and \
                         their bodies would overlap"
                    ),
                });
            }
            Ok((0..count)
                .map(|i| {
                    let a = TAU * f64::from(i) / f64::from(count);
                    let (sa, ca) = crate::math::sin_cos(a);
                    let (x, y) = (s.goal.x + radius_m * ca, s.goal.y + radius_m * sa);
                    vehicle(i, x, y, a + PI, controller)
                })
                .collect())
        }
        Layout::Random { count, side_m } => {
            check_count(count)?;
            let side = random_side_m(count, side_m);
            let centre = Point::new(
                s.goal.x - (side / 2.0 + 10.0),
                s.goal.y - (side / 2.0 + 10.0),
            );
            place_random(count, side, centre, s.seed, controller)
        }
    }
}

fn check_count(count: u32) -> Result<(), ScenarioError> {
    if count == 0 || count > super::MAX_VEHICLES {
        return Err(ScenarioError::Override {
            field: "layout.count".into(),
            message: format!("must be between 1 and {}, got {count}", super::MAX_VEHICLES),
        });
    }
    Ok(())
}

/// Uniform placement by rejection, keeping centres at least 1.5 m apart.
fn place_random(
    count: u32,
    side: f64,
    centre: Point,
    seed: u64,
    controller: ControllerKind,
) -> Result<Vec<VehicleSpec>, ScenarioError> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    // Vehicle noise uses streams 0..2³²; the layout has its own.
    rng.set_stream(u64::MAX);
    let cell = RANDOM_MIN_SPACING_M;
    let mut occupied: HashMap<(i64, i64), Vec<Point>> = HashMap::new();
    let mut out = Vec::with_capacity(count as usize);
    let mut attempts: u64 = 0;
    let budget = 100 * u64::from(count) + 1000;
    while out.len() < count as usize {
        attempts += 1;
        if attempts > budget {
            return Err(ScenarioError::Override {
                field: "layout.side_m".into(),
                message: format!(
                    "cannot place {count} vehicles {cell} m apart in a {side} m square; \
                     make the square larger"
                ),
            });
        }
        let x = centre.x + side * (rng.random::<f64>() - 0.5);
        let y = centre.y + side * (rng.random::<f64>() - 0.5);
        let theta = TAU * rng.random::<f64>();
        let p = Point::new(x, y);
        let key = ((x / cell).floor() as i64, (y / cell).floor() as i64);
        let clear = (-1..=1).all(|dx| {
            (-1..=1).all(|dy| {
                occupied
                    .get(&(key.0 + dx, key.1 + dy))
                    .is_none_or(|pts| pts.iter().all(|q| q.distance_squared(p) >= cell * cell))
            })
        });
        if clear {
            occupied.entry(key).or_default().push(p);
            out.push(vehicle(0, x, y, theta, controller));
        }
    }
    // Number the vehicles row by row (10 m bands, south to north, each west to
    // east), as `multi` does: neighbours then have nearby ids, which also keeps
    // the world's memory access local.
    out.sort_by(|a, b| {
        let band = |v: &VehicleSpec| (v.pose.y_c / 10.0).floor();
        band(a)
            .total_cmp(&band(b))
            .then(a.pose.x_c.total_cmp(&b.pose.x_c))
    });
    for (k, v) in out.iter_mut().enumerate() {
        v.id = VehicleId(k as u32);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn multi_matches_the_spec() {
        let s = multi();
        assert_eq!(s.vehicles.len(), 10);
        let v0 = s.vehicles[0].pose;
        let v4 = s.vehicles[4].pose;
        let v9 = s.vehicles[9].pose;
        assert_eq!((v0.x_c, v0.y_c), (-26.0, -21.5));
        assert_eq!((v4.x_c, v4.y_c), (-14.0, -21.5));
        assert_eq!((v9.x_c, v9.y_c), (-14.0, -18.5));
        let mean_x: f64 = s.vehicles.iter().map(|v| v.pose.x_c).sum::<f64>() / 10.0;
        let mean_y: f64 = s.vehicles.iter().map(|v| v.pose.y_c).sum::<f64>() / 10.0;
        assert!((mean_x + 20.0).abs() < 1e-12 && (mean_y + 20.0).abs() < 1e-12);
        assert_eq!(s.sample_count(), 780);
    }

    #[test]
    fn ring_faces_the_goal() {
        let s = ring(8).expect("valid ring");
        for v in &s.vehicles {
            let towards = (-v.pose.y_c).atan2(-v.pose.x_c);
            assert!(crate::angle::wrap_pi(towards - v.pose.theta).abs() < 1e-9);
            assert!((v.pose.x_c.hypot(v.pose.y_c) - 30.0).abs() < 1e-9);
        }
    }

    #[test]
    fn random_is_seeded_and_spaced() {
        let a = random(200).expect("valid");
        let b = random(200).expect("valid");
        assert_eq!(a.vehicles, b.vehicles);
        for (i, v) in a.vehicles.iter().enumerate() {
            for w in &a.vehicles[i + 1..] {
                assert!(v.pose.centre().distance(w.pose.centre()) >= RANDOM_MIN_SPACING_M);
            }
        }
        let mut other = a.clone();
        other
            .apply(&super::super::Overrides {
                seed: Some(2),
                ..Default::default()
            })
            .expect("valid");
        assert_ne!(other.vehicles, a.vehicles);
    }

    #[test]
    fn agents_override_rejects_fixed_layouts() {
        let mut s = multi();
        let err = s
            .apply(&super::super::Overrides {
                agents: Some(5),
                ..Default::default()
            })
            .expect_err("multi is fixed");
        // The override's field; the command line names its flag (`--agents`).
        assert_eq!(err.field(), Some("agents"));
        assert_eq!(s, multi(), "nothing applied");
    }
}
