//! The Kalman controller (paper §7, model.md §3): an extended Kalman filter on the
//! vehicle's own pose relative to the goal, feeding the exact controller.
//!
//! State x = (x_c, y_c, θ) with the goal at the origin; measurement
//! y = (cos φ̃, sin φ̃), h(x) = (cos φ(x), sin φ(x)). Per sample: update with
//! eqs. 7.4–7.7, control with the exact law at φ̂ = φ(x̂) and the raw neighbour
//! contact, then predict with eqs. 7.8–7.9 through the exact transition.

use super::exact::ExactController;
use crate::kinematics::{Pose, WheelSpeeds, transition, transition_jacobians};
use crate::sensing::Measurement;
use nalgebra::{Matrix2, Matrix2x3, Matrix3, Matrix3x2, Vector2, Vector3};
use serde::{Deserialize, Serialize};

/// Tuning of the EKF. Defaults are the paper's: Λ = 10·I₂, Q = 0.1·I₂, P₀ = 10·I₃.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct KalmanConfig {
    /// Λ = this × I₂: measurement covariance of (cos φ̃, sin φ̃) (10).
    #[serde(deserialize_with = "crate::scenario::validate::positive")]
    pub measurement_var: f64,
    /// Q = this × I₂: covariance of the wheel speeds, (m/s)² (0.1).
    #[serde(deserialize_with = "crate::scenario::validate::non_negative")]
    pub input_var: f64,
    /// P₀ = this × I₃: initial state covariance (10).
    #[serde(deserialize_with = "crate::scenario::validate::positive")]
    pub initial_var: f64,
    /// Error added to the prior x̂₀ in x, metres (0).
    #[serde(deserialize_with = "crate::scenario::validate::finite")]
    pub prior_error_x_m: f64,
    /// Error added to the prior x̂₀ in y, metres (0).
    #[serde(deserialize_with = "crate::scenario::validate::finite")]
    pub prior_error_y_m: f64,
    /// Error added to the prior x̂₀ in θ, degrees (0).
    #[serde(deserialize_with = "crate::scenario::validate::finite")]
    pub prior_error_theta_deg: f64,
}

impl Default for KalmanConfig {
    fn default() -> Self {
        Self {
            measurement_var: 10.0,
            input_var: 0.1,
            initial_var: 10.0,
            prior_error_x_m: 0.0,
            prior_error_y_m: 0.0,
            prior_error_theta_deg: 0.0,
        }
    }
}

/// The EKF's state: estimate x̂ and covariance P.
#[derive(Debug, Clone, PartialEq)]
pub struct KalmanFilter {
    /// x̂ = (x_c, y_c, θ) relative to the goal.
    pub estimate: Vector3<f64>,
    /// P, the estimate's covariance.
    pub covariance: Matrix3<f64>,
}

/// φ(x) for a pose relative to the goal: bearing of the origin from P, vehicle frame.
pub fn predicted_bearing(x: &Vector3<f64>, a_m: f64) -> f64 {
    let (s, c) = crate::math::sin_cos(x[2]);
    let (px, py) = (x[0] + a_m * c, x[1] + a_m * s);
    crate::math::atan2(-py, -px) - x[2]
}

/// ∂φ/∂x at x, or `None` when P sits on the goal and the bearing is undefined.
pub fn bearing_gradient(x: &Vector3<f64>, a_m: f64) -> Option<[f64; 3]> {
    let (s, c) = crate::math::sin_cos(x[2]);
    // (dx, dy) = goal − P.
    let (dx, dy) = (-(x[0] + a_m * c), -(x[1] + a_m * s));
    let rho2 = dx * dx + dy * dy;
    if rho2 < 1e-12 {
        return None;
    }
    // φ = atan2(dy, dx) − θ; ∂/∂x_P = dy/ρ², ∂/∂y_P = −dx/ρ²; x_P, y_P depend on θ via a.
    let d_xp = dy / rho2;
    let d_yp = -dx / rho2;
    Some([d_xp, d_yp, d_xp * (-a_m * s) + d_yp * (a_m * c) - 1.0])
}

impl KalmanFilter {
    /// A filter whose prior is `initial_pose_rel_goal` plus the configured prior error.
    pub fn new(cfg: &KalmanConfig, initial_pose_rel_goal: Pose) -> Self {
        Self {
            estimate: Vector3::new(
                initial_pose_rel_goal.x_c + cfg.prior_error_x_m,
                initial_pose_rel_goal.y_c + cfg.prior_error_y_m,
                initial_pose_rel_goal.theta + cfg.prior_error_theta_deg.to_radians(),
            ),
            covariance: Matrix3::identity() * cfg.initial_var,
        }
    }

    /// The estimated pose relative to the goal.
    pub fn pose(&self) -> Pose {
        Pose {
            x_c: self.estimate[0],
            y_c: self.estimate[1],
            theta: self.estimate[2],
        }
    }

    /// Measurement update with φ̃ (eqs. 7.4–7.7).
    pub fn update(&mut self, cfg: &KalmanConfig, a_m: f64, measured_bearing: f64) {
        let Some(grad) = bearing_gradient(&self.estimate, a_m) else {
            return;
        };
        let phi = predicted_bearing(&self.estimate, a_m);
        let (sp, cp) = crate::math::sin_cos(phi);
        // H = ∂(cos φ, sin φ)/∂x = (−sin φ, cos φ)ᵀ · ∂φ/∂x.
        let g = nalgebra::RowVector3::new(grad[0], grad[1], grad[2]);
        let h: Matrix2x3<f64> = Matrix2x3::from_rows(&[g * -sp, g * cp]);
        let p = self.covariance;
        let s: Matrix2<f64> = Matrix2::identity() * cfg.measurement_var + h * p * h.transpose();
        let Some(s_inv) = s.try_inverse() else {
            return;
        };
        let k: Matrix3x2<f64> = p * h.transpose() * s_inv;
        self.covariance = (Matrix3::identity() - k * h) * p;
        let (sm, cm) = crate::math::sin_cos(measured_bearing);
        let innovation = Vector2::new(cm - cp, sm - sp);
        self.estimate += k * innovation;
    }

    /// Time update through the exact transition with the applied wheel speeds (eqs. 7.8–7.9).
    pub fn predict(&mut self, cfg: &KalmanConfig, wheel_base_m: f64, dt: f64, u: WheelSpeeds) {
        let pose = self.pose();
        let (f, g) = transition_jacobians(&pose, u, wheel_base_m, dt);
        let f = Matrix3::from_fn(|r, c| f[r][c]);
        let g = Matrix3x2::from_fn(|r, c| g[r][c]);
        let q = Matrix2::identity() * cfg.input_var;
        self.covariance = f * self.covariance * f.transpose() + g * q * g.transpose();
        let next = transition(&pose, u, wheel_base_m, dt);
        self.estimate = Vector3::new(next.x_c, next.y_c, next.theta);
    }

    /// One sample: update, control with the exact law at φ(x̂), predict.
    pub fn step(
        &mut self,
        exact: &ExactController,
        cfg: &KalmanConfig,
        dt: f64,
        m: &Measurement,
    ) -> WheelSpeeds {
        let params = *exact.params();
        self.update(cfg, params.a_m, m.goal_bearing);
        let phi_hat = crate::angle::wrap_two_pi(predicted_bearing(&self.estimate, params.a_m));
        let u = exact.command(phi_hat, m.contact);
        self.predict(cfg, params.wheel_base_m, dt, u);
        u
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::VehicleParams;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn bearing_gradient_matches_finite_differences(
            x in -40.0..40.0f64, y in -40.0..40.0f64, th in -7.0..7.0f64,
        ) {
            prop_assume!(x.hypot(y) > 2.0);
            let state = Vector3::new(x, y, th);
            let grad = bearing_gradient(&state, 0.58).expect("P is away from the goal");
            let h = 1e-6;
            for i in 0..3 {
                let mut plus = state;
                let mut minus = state;
                plus[i] += h;
                minus[i] -= h;
                let d = crate::angle::wrap_pi(predicted_bearing(&plus, 0.58) - predicted_bearing(&minus, 0.58));
                prop_assert!((d / (2.0 * h) - grad[i]).abs() < 1e-6);
            }
        }
    }

    #[test]
    fn perfect_measurements_keep_a_perfect_estimate() {
        let params = VehicleParams::default();
        let exact = ExactController::new(params);
        let cfg = KalmanConfig::default();
        let mut truth = Pose {
            x_c: -35.0,
            y_c: -15.0,
            theta: std::f64::consts::FRAC_PI_2,
        };
        let mut ekf = KalmanFilter::new(&cfg, truth);
        for _ in 0..200 {
            let p = truth.point_p(params.a_m);
            let phi = crate::sensing::goal_bearing(&truth, p, crate::Point::new(0.0, 0.0));
            let u = ekf.step(
                &exact,
                &cfg,
                1.0,
                &Measurement {
                    goal_bearing: phi,
                    contact: None,
                },
            );
            truth = transition(&truth, u, params.wheel_base_m, 1.0);
        }
        let err = (ekf.estimate[0] - truth.x_c).hypot(ekf.estimate[1] - truth.y_c);
        assert!(err < 1e-9, "estimate drifted by {err}");
    }

    #[test]
    fn covariance_stays_symmetric_and_positive() {
        let params = VehicleParams::default();
        let exact = ExactController::new(params);
        let cfg = KalmanConfig::default();
        let mut ekf = KalmanFilter::new(
            &cfg,
            Pose {
                x_c: -20.0,
                y_c: 5.0,
                theta: 0.0,
            },
        );
        for k in 0..500 {
            let m = Measurement {
                goal_bearing: (k as f64 * 0.37).rem_euclid(6.0),
                contact: None,
            };
            ekf.step(&exact, &cfg, 1.0, &m);
        }
        let p = ekf.covariance;
        assert!((p - p.transpose()).abs().max() < 1e-9 * p.abs().max().max(1.0));
        assert!(p.symmetric_eigenvalues().iter().all(|&e| e > 0.0));
    }
}
