//! A Twist and the two wheel speeds: v = ½(u1 + u2), ω = (u2 − u1)/R, and
//! back, u1 = v − ωR/2, u2 = v + ωR/2, with R the paper's wheel base.

use super::msg::{Twist, Vector3};
use scentswarm_model::kinematics::WheelSpeeds;

/// The Twist of wheel speeds `w`: forward speed on `linear.x`, yaw rate on
/// `angular.z`.
pub fn twist_of(w: WheelSpeeds, wheel_base_m: f64) -> Twist {
    let (v, omega) = w.unicycle(wheel_base_m);
    Twist {
        linear: Vector3 {
            x: v,
            ..Vector3::default()
        },
        angular: Vector3 {
            z: omega,
            ..Vector3::default()
        },
    }
}

/// Why a received Twist is not applied.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TwistRefusal {
    /// A component is NaN or infinite.
    #[error("a Twist with a component that is not a finite number")]
    NotFinite,
    /// A wheel would turn faster than any command could mean.
    #[error("a Twist asking a wheel for {0:.3e} m/s, more than {HUGE}× the vehicle's top speed")]
    Huge(f64),
}

/// How many times `v_max` a wheel speed may be before the Twist is refused
/// rather than clamped.
pub const HUGE: f64 = 100.0;

/// The wheel speeds a Twist asks for (its lateral and roll/pitch components
/// mean nothing to a differential drive and are ignored), not yet clamped to
/// `v_max`: the world clamps every command alike.
pub fn wheels_of(t: &Twist, wheel_base_m: f64, v_max: f64) -> Result<WheelSpeeds, TwistRefusal> {
    let all = [
        t.linear.x,
        t.linear.y,
        t.linear.z,
        t.angular.x,
        t.angular.y,
        t.angular.z,
    ];
    if all.iter().any(|c| !c.is_finite()) {
        return Err(TwistRefusal::NotFinite);
    }
    let half_turn = 0.5 * t.angular.z * wheel_base_m;
    let w = WheelSpeeds::new(t.linear.x - half_turn, t.linear.x + half_turn);
    if !w.max_abs().is_finite() || w.max_abs() > HUGE * v_max {
        return Err(TwistRefusal::Huge(w.max_abs()));
    }
    Ok(w)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wheels_to_twist_and_back() {
        let w = WheelSpeeds::new(0.031, -0.012);
        let t = twist_of(w, 0.38);
        let back = wheels_of(&t, 0.38, 0.05).expect("a sane twist");
        assert!((back.left - w.left).abs() < 1e-15);
        assert!((back.right - w.right).abs() < 1e-15);
    }

    #[test]
    fn nan_and_huge_twists_are_refused() {
        let mut t = Twist::default();
        t.angular.x = f64::NAN;
        assert_eq!(wheels_of(&t, 0.38, 0.05), Err(TwistRefusal::NotFinite));
        let mut t = Twist::default();
        t.linear.x = 1e300;
        t.angular.z = 1e300;
        assert!(matches!(
            wheels_of(&t, 0.38, 0.05),
            Err(TwistRefusal::Huge(_))
        ));
        t.linear.x = 6.0;
        t.angular.z = 0.0;
        assert!(matches!(
            wheels_of(&t, 0.38, 0.05),
            Err(TwistRefusal::Huge(_))
        ));
        t.linear.x = 0.2; // too fast, but a command: clamped by the world
        assert!(wheels_of(&t, 0.38, 0.05).is_ok());
    }
}
