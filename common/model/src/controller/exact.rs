//! The exact potential-field controller (paper §3, eqs. 3.1–3.5).

use crate::kinematics::WheelSpeeds;
use crate::params::VehicleParams;
use crate::sensing::NeighbourContact;

/// The exact controller: attraction to the goal, 1/r³ repulsion from the nearest
/// neighbour, converted to wheel speeds through the point-P change of variables.
#[derive(Debug, Clone, PartialEq)]
pub struct ExactController {
    params: VehicleParams,
}

impl ExactController {
    /// The controller for these parameters.
    pub fn new(params: VehicleParams) -> Self {
        Self { params }
    }

    /// The parameters it was built with.
    pub fn params(&self) -> &VehicleParams {
        &self.params
    }

    /// Velocity of P in the vehicle frame (eq. 3.5):
    /// v = k(cos φ, sin φ) − \[contact\] k·c2/r³ (cos α, sin α).
    pub fn point_velocity(&self, goal_bearing: f64, contact: Option<NeighbourContact>) -> [f64; 2] {
        let p = &self.params;
        let (s, c) = crate::math::sin_cos(goal_bearing);
        let mut v = [p.k_m_s * c, p.k_m_s * s];
        if let Some(n) = contact {
            let r = n.range_m;
            let push = p.k_m_s * p.c2_m3 / (r * r * r);
            let (sa, ca) = crate::math::sin_cos(n.bearing);
            v[0] -= push * ca;
            v[1] -= push * sa;
        }
        v
    }

    /// Wheel speeds for a velocity of P (eq. 3.4): u1 = v_x − (R/2a)v_y, u2 = v_x + (R/2a)v_y.
    pub fn wheels_for(&self, v: [f64; 2]) -> WheelSpeeds {
        let lever = self.params.wheel_base_m / (2.0 * self.params.a_m);
        WheelSpeeds::new(v[0] - lever * v[1], v[0] + lever * v[1])
    }

    /// Wheel speeds before saturation.
    pub fn unsaturated(&self, goal_bearing: f64, contact: Option<NeighbourContact>) -> WheelSpeeds {
        self.wheels_for(self.point_velocity(goal_bearing, contact))
    }

    /// Wheel speeds with saturation: if either wheel would exceed v_max, both are
    /// scaled by v_max / max(|u1|, |u2|), which keeps the direction of P's motion (paper §5).
    pub fn command(&self, goal_bearing: f64, contact: Option<NeighbourContact>) -> WheelSpeeds {
        saturate(
            self.unsaturated(goal_bearing, contact),
            self.params.v_max_m_s,
        )
    }
}

/// Scales both wheels by v_max / max(|u1|, |u2|) when that exceeds v_max.
pub fn saturate(w: WheelSpeeds, v_max: f64) -> WheelSpeeds {
    let peak = w.max_abs();
    if peak > v_max {
        let s = v_max / peak;
        WheelSpeeds::new(w.left * s, w.right * s)
    } else {
        w
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn ctl() -> ExactController {
        ExactController::new(VehicleParams::default())
    }

    #[test]
    fn goal_ahead_drives_straight_at_k() {
        let w = ctl().command(0.0, None);
        assert!((w.left - 0.1136).abs() < 1e-15 && (w.right - 0.1136).abs() < 1e-15);
    }

    #[test]
    fn goal_to_the_left_turns_left() {
        let w = ctl().command(std::f64::consts::FRAC_PI_2, None);
        assert!(w.right > w.left);
    }

    #[test]
    fn close_neighbour_ahead_pushes_back() {
        let n = NeighbourContact {
            range_m: 1.0,
            bearing: 0.0,
        };
        let w = ctl().command(0.0, Some(n));
        assert!(w.left < 0.0 && w.right < 0.0);
    }

    proptest! {
        #[test]
        fn saturated_never_exceeds_v_max(
            phi in 0.0..std::f64::consts::TAU, alpha in 0.0..std::f64::consts::TAU,
            r in 0.01..20.0f64, has in any::<bool>(),
        ) {
            let contact = has.then_some(NeighbourContact { range_m: r, bearing: alpha });
            let w = ctl().command(phi, contact);
            prop_assert!(w.max_abs() <= 0.45 * (1.0 + 1e-15));
            // Scaling keeps the direction of P's velocity.
            let raw = ctl().unsaturated(phi, contact);
            prop_assert!((raw.left * w.right - raw.right * w.left).abs() <= 1e-9 * raw.max_abs().max(1.0));
        }
    }
}
