//! Angle helpers: wrapping into the ranges the controllers expect.

use std::f64::consts::{PI, TAU};

/// Wraps an angle in radians into `[0, 2π)`.
///
/// The fuzzy controller's bearing inputs live on `[0°, 360°)` (model.md §2).
pub fn wrap_two_pi(angle: f64) -> f64 {
    // Fast paths for the usual ranges; each is exact (Sterbenz), so they give
    // the same bits as rem_euclid.
    if (0.0..TAU).contains(&angle) {
        return angle;
    }
    if (-TAU..0.0).contains(&angle) {
        let w = angle + TAU;
        return if w >= TAU { 0.0 } else { w };
    }
    if (TAU..2.0 * TAU).contains(&angle) {
        return angle - TAU;
    }
    let wrapped = angle.rem_euclid(TAU);
    // rem_euclid can round up to exactly 2π for tiny negative inputs.
    if wrapped >= TAU { 0.0 } else { wrapped }
}

/// Wraps an angle in radians into `(-π, π]`.
pub fn wrap_pi(angle: f64) -> f64 {
    let wrapped = wrap_two_pi(angle);
    if wrapped > PI { wrapped - TAU } else { wrapped }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_two_pi_stays_in_range() {
        for raw in [
            -1e-18,
            -TAU,
            -0.5,
            0.0,
            0.5,
            TAU,
            3.0 * TAU + 1.0,
            -7.0 * PI,
        ] {
            let w = wrap_two_pi(raw);
            assert!((0.0..TAU).contains(&w), "{raw} -> {w}");
            assert!((w.sin() - raw.sin()).abs() < 1e-12 && (w.cos() - raw.cos()).abs() < 1e-12);
        }
    }

    #[test]
    fn fast_paths_equal_rem_euclid() {
        for k in -4000..4000 {
            let a = f64::from(k) * 0.00731;
            let slow = {
                let w = a.rem_euclid(TAU);
                if w >= TAU { 0.0 } else { w }
            };
            assert_eq!(wrap_two_pi(a).to_bits(), slow.to_bits(), "{a}");
        }
        assert_eq!(wrap_two_pi(-1e-300), 0.0);
    }

    #[test]
    fn wrap_pi_stays_in_range() {
        for raw in [-PI, PI, -0.1, 4.0, -4.0] {
            let w = wrap_pi(raw);
            assert!(w > -PI && w <= PI, "{raw} -> {w}");
        }
    }
}
