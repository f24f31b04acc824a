//! The transcendental functions of the model, from the pure-Rust `libm` crate.
//!
//! The platform's C library may round sin, cos or atan2 differently from one
//! version to the next; these give the same bits everywhere, so a scenario and
//! seed replay exactly on any machine.

/// sin x.
#[inline]
pub fn sin(x: f64) -> f64 {
    libm::sin(x)
}

/// cos x.
#[inline]
pub fn cos(x: f64) -> f64 {
    libm::cos(x)
}

/// (sin x, cos x).
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    libm::sincos(x)
}

/// atan2(y, x), radians in (−π, π].
#[inline]
pub fn atan2(y: f64, x: f64) -> f64 {
    libm::atan2(y, x)
}
