//! What a vehicle measures (model.md §2): the bearing to the goal and the range and
//! bearing of its nearest neighbour, all relative to its own heading.

use crate::kinematics::{Heading, Point, Pose};
use serde::{Deserialize, Serialize};

/// The nearest other vehicle within sensing range, as this vehicle sees it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct NeighbourContact {
    /// Range |P_j − P_i|, metres.
    pub range_m: f64,
    /// Bearing of P_j from P_i in the vehicle frame, radians in `[0, 2π)`.
    pub bearing: f64,
}

/// One sample's measurements for one vehicle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Measurement {
    /// Bearing φ from P to the goal in the vehicle frame, radians in `[0, 2π)`.
    pub goal_bearing: f64,
    /// The nearest neighbour within range, if any.
    pub contact: Option<NeighbourContact>,
}

/// True bearing from P to the goal in the vehicle frame: φ = atan2(y_g − y_P, x_g − x_P) − θ.
pub fn goal_bearing(pose: &Pose, p: Point, goal: Point) -> f64 {
    Heading::of(pose.theta).bearing(p, goal)
}

/// True contact with another vehicle whose controlled point is `p_other`:
/// r = |P_j − P_i| and α = atan2(y_Pj − y_Pi, x_Pj − x_Pi) − θ_i.
pub fn contact(pose: &Pose, p: Point, p_other: Point) -> NeighbourContact {
    contact_with(Heading::of(pose.theta), p, p_other)
}

/// [`contact`] with the heading's sine and cosine already computed.
pub fn contact_with(h: Heading, p: Point, p_other: Point) -> NeighbourContact {
    NeighbourContact {
        range_m: p.distance(p_other),
        bearing: h.bearing(p, p_other),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_2;

    #[test]
    fn goal_to_the_left_reads_ninety_degrees() {
        let pose = Pose {
            x_c: 0.0,
            y_c: 0.0,
            theta: 0.0,
        };
        let p = pose.point_p(0.58);
        let phi = goal_bearing(&pose, p, Point::new(0.58, 5.0));
        assert!((phi - FRAC_PI_2).abs() < 1e-12);
    }

    #[test]
    fn rotated_bearing_equals_atan2_minus_heading() {
        for k in 0..1000 {
            let theta = -50.0 + 0.1 * f64::from(k);
            let pose = Pose {
                x_c: 1.0,
                y_c: -2.0,
                theta,
            };
            let p = pose.point_p(0.58);
            let g = Point::new(-3.0, 4.0);
            let direct = crate::angle::wrap_two_pi((g.y - p.y).atan2(g.x - p.x) - theta);
            let diff = crate::angle::wrap_pi(goal_bearing(&pose, p, g) - direct);
            assert!(diff.abs() < 1e-12, "{theta}");
        }
    }

    #[test]
    fn neighbour_behind_reads_one_eighty() {
        let pose = Pose {
            x_c: 0.0,
            y_c: 0.0,
            theta: FRAC_PI_2,
        };
        let p = pose.point_p(0.58);
        let c = contact(&pose, p, Point::new(p.x, p.y - 2.0));
        assert!((c.range_m - 2.0).abs() < 1e-12);
        assert!((c.bearing - std::f64::consts::PI).abs() < 1e-12);
    }
}
