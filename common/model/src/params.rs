//! Physical and control parameters of a vehicle (model.md §1, paper §5).

use serde::{Deserialize, Serialize};

/// Parameters shared by every vehicle of a run.
///
/// Defaults are the paper's section 5 values.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct VehicleParams {
    /// Forward offset `a` of the controlled point P from the wheel-axle centre C, metres (0.58).
    #[serde(deserialize_with = "crate::scenario::validate::positive")]
    pub a_m: f64,
    /// Distance `R` between the two driving wheels, metres (0.58).
    #[serde(deserialize_with = "crate::scenario::validate::positive")]
    pub wheel_base_m: f64,
    /// Attraction gain `k` of eq. 3.1, m/s (0.1136).
    #[serde(deserialize_with = "crate::scenario::validate::positive")]
    pub k_m_s: f64,
    /// Repulsion coefficient `c2` of eq. 3.2, m³ (10).
    #[serde(deserialize_with = "crate::scenario::validate::non_negative")]
    pub c2_m3: f64,
    /// Maximum speed of either wheel, m/s (0.45).
    #[serde(deserialize_with = "crate::scenario::validate::positive")]
    pub v_max_m_s: f64,
    /// Radius of the body disc around C used to count collisions, metres (0.35; not from the paper).
    #[serde(deserialize_with = "crate::scenario::validate::non_negative")]
    pub body_radius_m: f64,
    /// Range within which the nearest neighbour is sensed, metres (10, the fuzzy "Gone" distance).
    #[serde(deserialize_with = "crate::scenario::validate::positive")]
    pub sensing_range_m: f64,
}

impl Default for VehicleParams {
    fn default() -> Self {
        Self {
            a_m: 0.58,
            wheel_base_m: 0.58,
            k_m_s: 0.1136,
            c2_m3: 10.0,
            v_max_m_s: 0.45,
            body_radius_m: 0.35,
            sensing_range_m: 10.0,
        }
    }
}

/// Interval at which body discs are checked for contact along the exact
/// arcs between samples, seconds (model.md §4): the world's collision count and
/// the checker's recomputation use the same steps.
pub const CONTACT_CHECK_INTERVAL_S: f64 = 0.05;
