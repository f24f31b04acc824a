//! The 75-rule zero-order Sugeno fuzzy controller (paper §4, model.md §3).
//!
//! Inputs: goal bearing φ̃ and neighbour bearing α̃ on `[0°, 360°)`, each with the
//! five triangular terms Forward1, Left, Behind, Right, Forward2 (peaks at 0, 90,
//! 180, 270, 360 degrees); neighbour range r̃ clamped to `[1.5, 10]` m with terms
//! Small, Medium, Gone (peaks 1.5, 3, 10 m). No contact reads as r̃ = 10, α̃ = 0.
//! Rule (i, j, l) outputs the saturated exact controller's wheel speeds at the
//! grid point (φ_i, α_j, r_l) with a contact present.
//!
//! [`FuzzyController::evaluate_rules`] is the general rule evaluation, product or
//! min AND, weighted-average defuzzification. With product AND the memberships of
//! each input sum to one, so the output is trilinear interpolation of the table:
//! [`FuzzyController::evaluate_fast`] computes it from the 8 corners of one cell.

use super::exact::ExactController;
use crate::kinematics::WheelSpeeds;
use crate::sensing::{Measurement, NeighbourContact};
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// Conjunction used to combine the three memberships of a rule.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum AndMethod {
    /// Algebraic product (the default; equals trilinear interpolation).
    #[default]
    Prod,
    /// Minimum.
    Min,
}

impl fmt::Display for AndMethod {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            AndMethod::Prod => "prod",
            AndMethod::Min => "min",
        })
    }
}

impl FromStr for AndMethod {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "prod" => Ok(AndMethod::Prod),
            "min" => Ok(AndMethod::Min),
            other => Err(format!(
                "unknown AND method '{other}' (expected prod or min)"
            )),
        }
    }
}

/// A triangular membership function with feet `a`, `c` and peak `b`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Triangle {
    /// The term's name, as exported to .fis and .fll files.
    pub name: &'static str,
    /// Left foot.
    pub a: f64,
    /// Peak.
    pub b: f64,
    /// Right foot.
    pub c: f64,
}

impl Triangle {
    /// Membership of `x`: rises from `a` to 1 at `b`, falls to 0 at `c`.
    pub fn membership(&self, x: f64) -> f64 {
        if x <= self.a || x >= self.c {
            0.0
        } else if x <= self.b {
            (x - self.a) / (self.b - self.a)
        } else {
            (self.c - x) / (self.c - self.b)
        }
    }
}

/// Peaks of the bearing terms, degrees.
pub const BEARING_PEAKS_DEG: [f64; 5] = [0.0, 90.0, 180.0, 270.0, 360.0];
/// Peaks of the range terms, metres.
pub const RANGE_PEAKS_M: [f64; 3] = [1.5, 3.0, 10.0];
/// Smallest range the fuzzy controller distinguishes, metres.
pub const RANGE_MIN_M: f64 = 1.5;
/// Largest range the fuzzy controller distinguishes, metres ("Gone").
pub const RANGE_MAX_M: f64 = 10.0;

/// The five bearing terms, with outer feet beyond `[0, 360]`.
pub const BEARING_TERMS: [Triangle; 5] = [
    Triangle {
        name: "Forward1",
        a: -90.0,
        b: 0.0,
        c: 90.0,
    },
    Triangle {
        name: "Left",
        a: 0.0,
        b: 90.0,
        c: 180.0,
    },
    Triangle {
        name: "Behind",
        a: 90.0,
        b: 180.0,
        c: 270.0,
    },
    Triangle {
        name: "Right",
        a: 180.0,
        b: 270.0,
        c: 360.0,
    },
    Triangle {
        name: "Forward2",
        a: 270.0,
        b: 360.0,
        c: 450.0,
    },
];

/// The three range terms, with outer feet beyond `[1.5, 10]`.
pub const RANGE_TERMS: [Triangle; 3] = [
    Triangle {
        name: "Small",
        a: 0.0,
        b: 1.5,
        c: 3.0,
    },
    Triangle {
        name: "Medium",
        a: 1.5,
        b: 3.0,
        c: 10.0,
    },
    Triangle {
        name: "Gone",
        a: 3.0,
        b: 10.0,
        c: 17.0,
    },
];

/// Number of rules: 5 goal-bearing terms × 5 neighbour-bearing terms × 3 range terms.
pub const RULE_COUNT: usize = 75;

/// Inputs in the fuzzy controller's own domain.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FuzzyInputs {
    /// Goal bearing, degrees in `[0, 360]`.
    pub goal_bearing_deg: f64,
    /// Neighbour bearing, degrees in `[0, 360]`.
    pub neighbour_bearing_deg: f64,
    /// Neighbour range, metres in `[1.5, 10]`.
    pub neighbour_range_m: f64,
}

impl FuzzyInputs {
    /// Maps degrees into the fuzzy domain: bearings wrapped to `[0°, 360°)`, range
    /// clamped to `[1.5, 10]` m; `None` (no neighbour in range) reads as (α 0°, r 10 m).
    pub fn from_degrees(goal_bearing_deg: f64, contact: Option<(f64, f64)>) -> Self {
        let wrap = |d: f64| {
            let w = d.rem_euclid(360.0);
            if w >= 360.0 { 0.0 } else { w }
        };
        let (r, alpha) = contact.unwrap_or((RANGE_MAX_M, 0.0));
        Self {
            goal_bearing_deg: wrap(goal_bearing_deg),
            neighbour_bearing_deg: wrap(alpha),
            neighbour_range_m: r.clamp(RANGE_MIN_M, RANGE_MAX_M),
        }
    }

    /// Maps radians and an optional contact into the fuzzy domain: bearings wrapped
    /// to `[0°, 360°)`, range clamped to `[1.5, 10]` m, no contact as (α 0°, r 10 m).
    pub fn from_measurement(goal_bearing: f64, contact: Option<NeighbourContact>) -> Self {
        let deg = |rad: f64| crate::angle::wrap_two_pi(rad).to_degrees().min(360.0);
        match contact {
            Some(c) => Self {
                goal_bearing_deg: deg(goal_bearing),
                neighbour_bearing_deg: deg(c.bearing),
                neighbour_range_m: c.range_m.clamp(RANGE_MIN_M, RANGE_MAX_M),
            },
            None => Self {
                goal_bearing_deg: deg(goal_bearing),
                neighbour_bearing_deg: 0.0,
                neighbour_range_m: RANGE_MAX_M,
            },
        }
    }
}

/// The fuzzy controller: a 75-entry table of crisp consequents (u1, u2).
#[derive(Debug, Clone, PartialEq)]
pub struct FuzzyController {
    and: AndMethod,
    /// Consequents (u1, u2) by [φ term][α term][r term], so one cell's corners sit together.
    table: [[[[f64; 2]; 3]; 5]; 5],
}

impl FuzzyController {
    /// Builds the rule table from the saturated exact controller at the 75 grid points.
    pub fn new(exact: &ExactController, and: AndMethod) -> Self {
        let mut table = [[[[0.0; 2]; 3]; 5]; 5];
        for (i, phi) in BEARING_PEAKS_DEG.iter().enumerate() {
            for (j, alpha) in BEARING_PEAKS_DEG.iter().enumerate() {
                for (l, r) in RANGE_PEAKS_M.iter().enumerate() {
                    let contact = NeighbourContact {
                        range_m: *r,
                        bearing: alpha.to_radians(),
                    };
                    let w = exact.command(phi.to_radians(), Some(contact));
                    table[i][j][l] = [w.left, w.right];
                }
            }
        }
        Self { and, table }
    }

    /// The AND method in use.
    pub fn and_method(&self) -> AndMethod {
        self.and
    }

    /// The consequent (u1, u2) of rule (i, j, l).
    pub fn consequent(&self, i: usize, j: usize, l: usize) -> WheelSpeeds {
        let [left, right] = self.table[i][j][l];
        WheelSpeeds::new(left, right)
    }

    /// Wheel speeds for one measurement (fast path with product AND, rules with min).
    pub fn command(&self, m: &Measurement) -> WheelSpeeds {
        self.evaluate(&FuzzyInputs::from_measurement(m.goal_bearing, m.contact))
    }

    /// Wheel speeds for inputs in the fuzzy domain (fast path with product AND, rules with min).
    pub fn evaluate(&self, inputs: &FuzzyInputs) -> WheelSpeeds {
        let inputs = *inputs;
        match self.and {
            AndMethod::Prod => self.evaluate_fast(&inputs),
            AndMethod::Min => self.evaluate_rules(&inputs),
        }
    }

    /// General Sugeno evaluation: every one of the 75 rules fires with weight
    /// AND(μ_i(φ), μ_j(α), μ_l(r)); the output is Σ w·z / Σ w.
    pub fn evaluate_rules(&self, x: &FuzzyInputs) -> WheelSpeeds {
        let mu_phi = BEARING_TERMS.map(|t| t.membership(x.goal_bearing_deg));
        let mu_alpha = BEARING_TERMS.map(|t| t.membership(x.neighbour_bearing_deg));
        let mu_r = RANGE_TERMS.map(|t| t.membership(x.neighbour_range_m));
        let (mut sum_w, mut sum_l, mut sum_r) = (0.0, 0.0, 0.0);
        for (i, &a) in mu_phi.iter().enumerate() {
            for (j, &b) in mu_alpha.iter().enumerate() {
                for (l, &c) in mu_r.iter().enumerate() {
                    let w = match self.and {
                        AndMethod::Prod => a * b * c,
                        AndMethod::Min => a.min(b).min(c),
                    };
                    let [left, right] = self.table[i][j][l];
                    sum_w += w;
                    sum_l += w * left;
                    sum_r += w * right;
                }
            }
        }
        if sum_w > 0.0 {
            WheelSpeeds::new(sum_l / sum_w, sum_r / sum_w)
        } else {
            // Only reachable with inputs outside the documented domain.
            WheelSpeeds::STOP
        }
    }

    /// Product-AND evaluation as trilinear interpolation over one grid cell.
    ///
    /// Agrees with [`FuzzyController::evaluate_rules`] under product AND to 1e-12
    /// (a property test checks it); the AND method set on the controller is ignored.
    pub fn evaluate_fast(&self, x: &FuzzyInputs) -> WheelSpeeds {
        let (i, ti) = bearing_cell(x.goal_bearing_deg);
        let (j, tj) = bearing_cell(x.neighbour_bearing_deg);
        let (l, tl) = range_cell(x.neighbour_range_m);
        let lerp =
            |a: [f64; 2], b: [f64; 2], t: f64| [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])];
        // Along r, then α, then φ: seven two-wide interpolations.
        let edge = |row: &[[[f64; 2]; 3]; 5], dj: usize| {
            let cell = &row[j + dj];
            lerp(cell[l], cell[l + 1], tl)
        };
        let near = &self.table[i];
        let far = &self.table[i + 1];
        let a = lerp(edge(near, 0), edge(near, 1), tj);
        let b = lerp(edge(far, 0), edge(far, 1), tj);
        let [left, right] = lerp(a, b, ti);
        WheelSpeeds::new(left, right)
    }
}

/// Cell index (0..=3) and fraction within it of a bearing in degrees.
fn bearing_cell(deg: f64) -> (usize, f64) {
    // A multiply, not a divide: within an ulp, far inside the 1e-12 agreement.
    let s = (deg * (1.0 / 90.0)).clamp(0.0, 4.0);
    // Truncation is the floor here: s is non-negative.
    let i = (s as usize).min(3);
    (i, s - i as f64)
}

/// Cell index (0 or 1) and fraction within it of a clamped range in metres.
fn range_cell(r: f64) -> (usize, f64) {
    let r = r.clamp(RANGE_MIN_M, RANGE_MAX_M);
    const INV_SMALL_MEDIUM: f64 = 1.0 / (RANGE_PEAKS_M[1] - RANGE_PEAKS_M[0]);
    const INV_MEDIUM_GONE: f64 = 1.0 / (RANGE_PEAKS_M[2] - RANGE_PEAKS_M[1]);
    if r < RANGE_PEAKS_M[1] {
        (0, (r - RANGE_PEAKS_M[0]) * INV_SMALL_MEDIUM)
    } else {
        (1, (r - RANGE_PEAKS_M[1]) * INV_MEDIUM_GONE)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::VehicleParams;
    use proptest::prelude::*;

    fn controllers(and: AndMethod) -> (ExactController, FuzzyController) {
        let exact = ExactController::new(VehicleParams::default());
        let fuzzy = FuzzyController::new(&exact, and);
        (exact, fuzzy)
    }

    #[test]
    fn fuzzy_equals_exact_at_all_75_grid_points() {
        let (exact, fuzzy) = controllers(AndMethod::Prod);
        let (_, fuzzy_min) = controllers(AndMethod::Min);
        let mut checked = 0;
        for phi in BEARING_PEAKS_DEG {
            for alpha in BEARING_PEAKS_DEG {
                for r in RANGE_PEAKS_M {
                    let x = FuzzyInputs {
                        goal_bearing_deg: phi,
                        neighbour_bearing_deg: alpha,
                        neighbour_range_m: r,
                    };
                    let contact = NeighbourContact {
                        range_m: r,
                        bearing: alpha.to_radians(),
                    };
                    let want = exact.command(phi.to_radians(), Some(contact));
                    for got in [
                        fuzzy.evaluate_rules(&x),
                        fuzzy.evaluate_fast(&x),
                        fuzzy_min.evaluate_rules(&x),
                    ] {
                        assert!((got.left - want.left).abs() < 1e-15, "{phi} {alpha} {r}");
                        assert!((got.right - want.right).abs() < 1e-15, "{phi} {alpha} {r}");
                    }
                    checked += 1;
                }
            }
        }
        assert_eq!(checked, RULE_COUNT);
    }

    #[test]
    fn the_papers_k_needs_saturation_at_one_corner() {
        // Goal ahead, neighbour behind at 1.5 m: k(1 + c2/1.5³) = 0.45019 > v_max.
        let (exact, _) = controllers(AndMethod::Prod);
        let contact = NeighbourContact {
            range_m: 1.5,
            bearing: std::f64::consts::PI,
        };
        assert!(exact.unsaturated(0.0, Some(contact)).max_abs() > 0.45);
        assert!(exact.command(0.0, Some(contact)).max_abs() <= 0.45);
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(2000))]

        #[test]
        fn fast_path_agrees_with_rules(
            phi in 0.0..=360.0f64, alpha in 0.0..=360.0f64, r in 1.5..=10.0f64,
        ) {
            let (_, fuzzy) = controllers(AndMethod::Prod);
            let x = FuzzyInputs { goal_bearing_deg: phi, neighbour_bearing_deg: alpha, neighbour_range_m: r };
            let a = fuzzy.evaluate_rules(&x);
            let b = fuzzy.evaluate_fast(&x);
            prop_assert!((a.left - b.left).abs() <= 1e-12);
            prop_assert!((a.right - b.right).abs() <= 1e-12);
        }

        #[test]
        fn fuzzy_never_exceeds_v_max(
            phi in -10.0..10.0f64, alpha in -10.0..10.0f64, r in 0.0..30.0f64,
            has in any::<bool>(), min in any::<bool>(),
        ) {
            let (_, fuzzy) = controllers(if min { AndMethod::Min } else { AndMethod::Prod });
            let contact = has.then_some(NeighbourContact { range_m: r, bearing: alpha });
            let w = fuzzy.command(&Measurement { goal_bearing: phi, contact });
            prop_assert!(w.max_abs() <= 0.45 * (1.0 + 1e-15));
        }
    }
}
