//! The differential-drive vehicle (model.md §1, paper eqs. 7.10–7.15).
//!
//! State: centre C = (x_c, y_c) of the wheel axle and heading θ. The controlled
//! point P sits a distance `a` ahead of C. Wheel speeds are held constant over a
//! sample period (zero-order hold), and [`transition`] moves the vehicle exactly
//! along the resulting circular arc.

use serde::{Deserialize, Serialize};

/// A point in the world frame, metres.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Point {
    /// x coordinate, metres.
    pub x: f64,
    /// y coordinate, metres.
    pub y: f64,
}

impl Point {
    /// A point from its coordinates.
    pub const fn new(x: f64, y: f64) -> Self {
        Self { x, y }
    }

    /// Euclidean distance to another point.
    ///
    /// Plain √(dx² + dy²): positions are metres, far from overflow, and libm's
    /// `hypot` costs several times more.
    pub fn distance(self, other: Point) -> f64 {
        self.distance_squared(other).sqrt()
    }

    /// Squared Euclidean distance to another point.
    pub fn distance_squared(self, other: Point) -> f64 {
        let (dx, dy) = (self.x - other.x, self.y - other.y);
        dx * dx + dy * dy
    }
}

/// Pose of a vehicle: axle centre C and heading θ.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Pose {
    /// x of the axle centre C, metres.
    pub x_c: f64,
    /// y of the axle centre C, metres.
    pub y_c: f64,
    /// Heading from the world x axis, counter-clockwise, radians (continuous, not wrapped).
    pub theta: f64,
}

impl Pose {
    /// The axle centre C.
    pub fn centre(&self) -> Point {
        Point::new(self.x_c, self.y_c)
    }

    /// The controlled point P = C + a·(cos θ, sin θ).
    pub fn point_p(&self, a_m: f64) -> Point {
        self.point_p_with(Heading::of(self.theta), a_m)
    }

    /// P, given the heading's sine and cosine already computed.
    pub fn point_p_with(&self, h: Heading, a_m: f64) -> Point {
        Point::new(self.x_c + a_m * h.cos, self.y_c + a_m * h.sin)
    }
}

/// Sine and cosine of a heading, computed once and shared by P and the bearings.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Heading {
    /// sin θ.
    pub sin: f64,
    /// cos θ.
    pub cos: f64,
}

impl Heading {
    /// The heading θ, radians.
    pub fn of(theta: f64) -> Self {
        let (sin, cos) = crate::math::sin_cos(theta);
        Self { sin, cos }
    }

    /// Bearing of `to` seen from `from` in the vehicle frame, radians in `[0, 2π)`:
    /// atan2 of the world-frame vector rotated by −θ.
    pub fn bearing(&self, from: Point, to: Point) -> f64 {
        let (dx, dy) = (to.x - from.x, to.y - from.y);
        let forward = self.cos * dx + self.sin * dy;
        let left = self.cos * dy - self.sin * dx;
        crate::angle::wrap_two_pi(crate::math::atan2(left, forward))
    }
}

/// Wheel speeds: `left` is u1 (wheel A), `right` is u2 (wheel B), m/s.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct WheelSpeeds {
    /// u1, the left wheel (A), m/s.
    pub left: f64,
    /// u2, the right wheel (B), m/s.
    pub right: f64,
}

impl WheelSpeeds {
    /// Both wheels stopped.
    pub const STOP: WheelSpeeds = WheelSpeeds {
        left: 0.0,
        right: 0.0,
    };

    /// Wheel speeds from u1 (left) and u2 (right).
    pub const fn new(left: f64, right: f64) -> Self {
        Self { left, right }
    }

    /// The larger of |u1| and |u2|.
    pub fn max_abs(&self) -> f64 {
        self.left.abs().max(self.right.abs())
    }

    /// Each wheel limited to ±`v_max`: what the world does with any command
    /// (the exact and Kalman laws' scaling can overshoot v_max by a rounding
    /// error). `None` if it was within the limit already.
    #[inline]
    pub fn clamped(&self, v_max: f64) -> Option<WheelSpeeds> {
        (self.max_abs() > v_max).then(|| {
            WheelSpeeds::new(
                self.left.clamp(-v_max, v_max),
                self.right.clamp(-v_max, v_max),
            )
        })
    }

    /// Forward speed v = ½(u1 + u2) and turn rate ω = (u2 − u1)/R.
    pub fn unicycle(&self, wheel_base_m: f64) -> (f64, f64) {
        (
            0.5 * (self.left + self.right),
            (self.right - self.left) / wheel_base_m,
        )
    }
}

/// sinc(z) = sin(z)/z with sinc(0) = 1, accurate to the last bit near 0.
pub fn sinc(z: f64) -> f64 {
    sinc_given_sin(z, crate::math::sin(z))
}

/// sinc(z) when sin(z) is already known (the transition gets it with cos(z)).
fn sinc_given_sin(z: f64, sin_z: f64) -> f64 {
    if z.abs() < 1e-4 {
        // Taylor: the next term, z⁴/120, is below 1e-18.
        1.0 - z * z / 6.0
    } else {
        sin_z / z
    }
}

/// d sinc(z) / dz, accurate near 0.
pub fn sinc_derivative(z: f64) -> f64 {
    if z.abs() < 1e-2 {
        // −z/3 + z³/30 − z⁵/840; the next term is below 1e-18 here.
        let z2 = z * z;
        z * (-1.0 / 3.0 + z2 * (1.0 / 30.0 - z2 / 840.0))
    } else {
        (z * crate::math::cos(z) - crate::math::sin(z)) / (z * z)
    }
}

/// Exact pose after holding `wheels` for `dt` seconds (eqs. 7.11–7.15 in closed form).
///
/// With v = ½(u1+u2) and ω = (u2−u1)/R:
/// θ' = θ + ωT, C' = C + vT·sinc(ωT/2)·(cos(θ + ωT/2), sin(θ + ωT/2)).
/// The sinc form has no special case at u1 = u2 and stays accurate near it.
pub fn transition(pose: &Pose, wheels: WheelSpeeds, wheel_base_m: f64, dt: f64) -> Pose {
    transition_from(pose, Heading::of(pose.theta), wheels, wheel_base_m, dt)
}

/// [`transition`] given the heading's sine and cosine (`heading` must be of `pose.theta`).
///
/// The direction θ + ωT/2 comes by angle addition, so one `sin_cos(ωT/2)` serves
/// both it and the sinc.
pub fn transition_from(
    pose: &Pose,
    heading: Heading,
    wheels: WheelSpeeds,
    wheel_base_m: f64,
    dt: f64,
) -> Pose {
    let (v, omega) = wheels.unicycle(wheel_base_m);
    let half_turn = 0.5 * omega * dt;
    let (sh, ch) = crate::math::sin_cos(half_turn);
    let chord = v * dt * sinc_given_sin(half_turn, sh);
    let c = heading.cos * ch - heading.sin * sh;
    let s = heading.sin * ch + heading.cos * sh;
    Pose {
        x_c: pose.x_c + chord * c,
        y_c: pose.y_c + chord * s,
        theta: pose.theta + omega * dt,
    }
}

/// Jacobians of [`transition`]: F = ∂f/∂(x_c, y_c, θ) (3×3) and G = ∂f/∂(u1, u2) (3×2),
/// row-major, as the EKF of paper §7 needs them (eq. 7.8).
pub fn transition_jacobians(
    pose: &Pose,
    wheels: WheelSpeeds,
    wheel_base_m: f64,
    dt: f64,
) -> ([[f64; 3]; 3], [[f64; 2]; 3]) {
    let (v, omega) = wheels.unicycle(wheel_base_m);
    let z = 0.5 * omega * dt;
    let s_z = sinc(z);
    let ds_z = sinc_derivative(z);
    let beta = pose.theta + z;
    let (sb, cb) = crate::math::sin_cos(beta);
    let chord = v * dt * s_z;

    let f = [
        [1.0, 0.0, -chord * sb],
        [0.0, 1.0, chord * cb],
        [0.0, 0.0, 1.0],
    ];

    // Partials with respect to v and ω; dz/dω = T/2.
    let dx_dv = dt * s_z * cb;
    let dy_dv = dt * s_z * sb;
    let dx_dw = v * dt * (ds_z * 0.5 * dt * cb - s_z * sb * 0.5 * dt);
    let dy_dw = v * dt * (ds_z * 0.5 * dt * sb + s_z * cb * 0.5 * dt);
    let dth_dw = dt;
    // dv/du1 = dv/du2 = 1/2; dω/du1 = −1/R, dω/du2 = 1/R.
    let inv_r = 1.0 / wheel_base_m;
    let g = [
        [0.5 * dx_dv - inv_r * dx_dw, 0.5 * dx_dv + inv_r * dx_dw],
        [0.5 * dy_dv - inv_r * dy_dw, 0.5 * dy_dv + inv_r * dy_dw],
        [-inv_r * dth_dw, inv_r * dth_dw],
    ];
    (f, g)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const R: f64 = 0.58;

    /// The ODE of eq. 7.10, integrated with classical RK4 in small steps.
    fn integrate(pose: &Pose, w: WheelSpeeds, dt: f64, steps: usize) -> Pose {
        let deriv = |p: [f64; 3]| {
            let v = 0.5 * (w.left + w.right);
            [v * p[2].cos(), v * p[2].sin(), (w.right - w.left) / R]
        };
        let mut s = [pose.x_c, pose.y_c, pose.theta];
        let h = dt / steps as f64;
        for _ in 0..steps {
            let k1 = deriv(s);
            let k2 = deriv(std::array::from_fn(|i| s[i] + 0.5 * h * k1[i]));
            let k3 = deriv(std::array::from_fn(|i| s[i] + 0.5 * h * k2[i]));
            let k4 = deriv(std::array::from_fn(|i| s[i] + h * k3[i]));
            for i in 0..3 {
                s[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
        }
        Pose {
            x_c: s[0],
            y_c: s[1],
            theta: s[2],
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]

        #[test]
        fn closed_form_matches_fine_integration(
            x in -50.0..50.0f64, y in -50.0..50.0f64, th in -7.0..7.0f64,
            u1 in -0.45..0.45f64, u2 in -0.45..0.45f64, dt in 0.01..2.0f64,
        ) {
            let pose = Pose { x_c: x, y_c: y, theta: th };
            let w = WheelSpeeds::new(u1, u2);
            let exact = transition(&pose, w, R, dt);
            let numeric = integrate(&pose, w, dt, 2000);
            prop_assert!((exact.x_c - numeric.x_c).abs() <= 1e-9);
            prop_assert!((exact.y_c - numeric.y_c).abs() <= 1e-9);
            prop_assert!((exact.theta - numeric.theta).abs() <= 1e-9);
        }

        #[test]
        fn nearly_straight_motion_is_continuous(u in -0.45..0.45f64, eps in -1e-9..1e-9f64) {
            let pose = Pose { x_c: 1.0, y_c: 2.0, theta: 0.3 };
            let straight = transition(&pose, WheelSpeeds::new(u, u), R, 1.0);
            let bent = transition(&pose, WheelSpeeds::new(u, u + eps), R, 1.0);
            prop_assert!((straight.x_c - bent.x_c).abs() < 1e-9);
            prop_assert!((straight.y_c - bent.y_c).abs() < 1e-9);
        }

        #[test]
        fn jacobians_match_finite_differences(
            th in -7.0..7.0f64, u1 in -0.45..0.45f64, u2 in -0.45..0.45f64,
        ) {
            let pose = Pose { x_c: 3.0, y_c: -4.0, theta: th };
            let w = WheelSpeeds::new(u1, u2);
            let (f, g) = transition_jacobians(&pose, w, R, 1.0);
            let h = 1e-6;
            let out = |p: &Pose, w: WheelSpeeds| {
                let n = transition(p, w, R, 1.0);
                [n.x_c, n.y_c, n.theta]
            };
            for (col, _) in f[0].iter().enumerate() {
                let mut plus = pose;
                let mut minus = pose;
                match col {
                    0 => { plus.x_c += h; minus.x_c -= h; }
                    1 => { plus.y_c += h; minus.y_c -= h; }
                    _ => { plus.theta += h; minus.theta -= h; }
                }
                let (a, b) = (out(&plus, w), out(&minus, w));
                for row in 0..3 {
                    prop_assert!(((a[row] - b[row]) / (2.0 * h) - f[row][col]).abs() < 1e-7);
                }
            }
            for (col, _) in g[0].iter().enumerate() {
                let (mut wp, mut wm) = (w, w);
                if col == 0 { wp.left += h; wm.left -= h; } else { wp.right += h; wm.right -= h; }
                let (a, b) = (out(&pose, wp), out(&pose, wm));
                for row in 0..3 {
                    prop_assert!(((a[row] - b[row]) / (2.0 * h) - g[row][col]).abs() < 1e-7);
                }
            }
        }
    }

    #[test]
    fn sinc_series_meets_direct_formula() {
        for z in [1e-4, 1e-2, 0.5] {
            let below = z * (1.0 - 1e-12);
            assert!((sinc(below) - sinc(z)).abs() < 1e-12);
            assert!((sinc_derivative(below) - sinc_derivative(z)).abs() < 1e-10);
        }
        assert_eq!(sinc(0.0), 1.0);
        assert_eq!(sinc_derivative(0.0), 0.0);
    }

    #[test]
    fn point_p_is_ahead_of_centre() {
        let pose = Pose {
            x_c: 1.0,
            y_c: 1.0,
            theta: std::f64::consts::FRAC_PI_2,
        };
        let p = pose.point_p(0.58);
        assert!((p.x - 1.0).abs() < 1e-15 && (p.y - 1.58).abs() < 1e-15);
    }
}
