//! The paper's stability lemma (§4, model.md §3).
//!
//! The controller inverts the input matrix of P's dynamics at the *estimated*
//! heading θ̂ while the vehicle moves with the true heading θ₀. With W = [I₂ 0],
//! the closed loop is Δṗ = W·B(θ₀)·[W·B(θ̂)]⁻¹·Δp (eq. 4.6), and that matrix is a
//! rotation by θ₀ − θ̂: positive definite, so convergent, iff |θ̂ − θ₀| < 90°.
//! A constant bias b on the goal bearing acts the same way, so it converges iff |b| < 90°.

use nalgebra::Matrix2;

/// W·B(θ): the 2×2 map from wheel speeds (u1, u2) to the world-frame velocity of P
/// (eq. 3.3 rotated into the world frame; the paper's eq. 4.3 with our R convention).
pub fn point_input_matrix(theta: f64, a_m: f64, wheel_base_m: f64) -> Matrix2<f64> {
    let (s, c) = crate::math::sin_cos(theta);
    let rot = Matrix2::new(c, -s, s, c);
    let body = Matrix2::new(0.5, 0.5, -a_m / wheel_base_m, a_m / wheel_base_m);
    rot * body
}

/// W·B(θ₀)·[W·B(θ̂)]⁻¹, or `None` if W·B is singular (never for a, R > 0).
pub fn lemma_matrix(
    theta_true: f64,
    theta_estimate: f64,
    a_m: f64,
    wheel_base_m: f64,
) -> Option<Matrix2<f64>> {
    let inv = point_input_matrix(theta_estimate, a_m, wheel_base_m).try_inverse()?;
    Some(point_input_matrix(theta_true, a_m, wheel_base_m) * inv)
}

/// Whether xᵀMx > 0 for every x ≠ 0, i.e. the symmetric part of M is positive definite.
pub fn is_positive_definite(m: &Matrix2<f64>) -> bool {
    let sym = (m + m.transpose()) * 0.5;
    sym[(0, 0)] > 0.0 && sym.determinant() > 0.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::angle::wrap_pi;
    use proptest::prelude::*;
    use std::f64::consts::FRAC_PI_2;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(2000))]

        #[test]
        fn lemma_matrix_is_the_rotation_by_the_heading_error(
            t0 in -10.0..10.0f64, th in -10.0..10.0f64, a in 0.1..2.0f64, r in 0.1..2.0f64,
        ) {
            let m = lemma_matrix(t0, th, a, r).expect("W·B is invertible");
            let (s, c) = (t0 - th).sin_cos();
            let rot = Matrix2::new(c, -s, s, c);
            prop_assert!((m - rot).abs().max() < 1e-9);
        }

        #[test]
        fn positive_definite_iff_error_below_ninety_degrees(
            t0 in -10.0..10.0f64, th in -10.0..10.0f64,
        ) {
            let err = wrap_pi(th - t0).abs();
            prop_assume!((err - FRAC_PI_2).abs() > 1e-9);
            let m = lemma_matrix(t0, th, 0.58, 0.58).expect("W·B is invertible");
            prop_assert_eq!(is_positive_definite(&m), err < FRAC_PI_2);
        }
    }

    #[test]
    fn boundary_cases() {
        let pd = |deg: f64| {
            is_positive_definite(
                &lemma_matrix(0.0, deg.to_radians(), 0.58, 0.58).expect("invertible"),
            )
        };
        assert!(pd(0.0) && pd(89.0) && pd(-89.0));
        assert!(!pd(91.0) && !pd(-91.0) && !pd(180.0));
    }
}
