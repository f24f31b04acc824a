//! `fuzzy-fixed`: the exported fixed-point C controller ([`super::fuzzy_c`]),
//! computed in Rust bit for bit, so a vehicle whose controller runs on a chip
//! can also run in process.
//!
//! A measurement is quantised exactly as the C interface defines its inputs
//! ([`FixedInputs::quantise`]): bearings as binary angles (256 = 360°, rounded
//! to the nearest), range as metres × 16 (rounded, at most 254), and 255 for
//! no neighbour in range. The C function's integer arithmetic is repeated
//! step by step below, with C's truncating casts written as `as u16` and
//! wrapping operations; a test in `deploy/tests` checks all 2^24 inputs against
//! the host build of the exported C.

use super::fuzzy::FuzzyController;
use super::fuzzy_c::{CExportError, FixedInputs, FixedTable, NO_NEIGHBOUR, range_peaks};
use crate::kinematics::WheelSpeeds;
use crate::sensing::Measurement;
use std::f64::consts::TAU;

/// Biased interpolated values: (u in mm/s) × 32 + this.
const BIAS: u32 = 16384;

/// The fixed-point controller: the C function's table and arithmetic.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FuzzyFixed {
    table: FixedTable,
    peaks: [u8; 3],
}

impl FuzzyFixed {
    /// The controller for `fuzzy`'s consequents; an error when the C table
    /// cannot hold them (a wheel speed of 512 mm/s or more).
    pub fn new(fuzzy: &FuzzyController) -> Result<Self, CExportError> {
        Ok(Self {
            table: FixedTable::new(fuzzy)?,
            peaks: range_peaks(),
        })
    }

    /// The controller for these vehicle parameters (the C export's, with the
    /// defaults).
    pub fn for_params(params: crate::params::VehicleParams) -> Result<Self, CExportError> {
        let exact = super::ExactController::new(params);
        Self::new(&FuzzyController::new(&exact, super::AndMethod::Prod))
    }

    /// The table it computes with (the one the C export prints).
    pub fn table(&self) -> &FixedTable {
        &self.table
    }

    /// `ss_fuzzy` of the exported C: (u1, u2) in mm/s.
    pub fn evaluate(&self, x: FixedInputs) -> [i16; 2] {
        let [small, medium, gone] = self.peaks;
        let (mut r, mut nb) = (x.neighbour_range, x.neighbour_bearing);
        if r == NO_NEIGHBOUR {
            r = gone;
            nb = 0;
        }
        r = r.clamp(small, gone);
        let (lo, w): (usize, u16) = if r < medium {
            (0, (u32::from(r - small) * self.table.w_small) as u16)
        } else if r == medium {
            (1, 0)
        } else {
            (2, (u32::from(gone - r) * self.table.w_gone) as u16)
        };
        let g_bearing = x.goal_bearing;
        let gf = (g_bearing & 63) << 2;
        let nf = (nb & 63) << 2;
        let n0 = usize::from(nb >> 6);
        let n1 = (n0 + 1) & 3;
        let mut g = [[0u16; 2]; 2];
        for (a, corner) in g.iter_mut().enumerate() {
            let cells = &self.table.cells[(usize::from(g_bearing >> 6) + a) & 3];
            for (wheel, out) in corner.iter_mut().enumerate() {
                let v0 = lerp_range(cells[n0][lo][wheel], cells[n0][1][wheel], w);
                let v1 = lerp_range(cells[n1][lo][wheel], cells[n1][1][wheel], w);
                *out = lerp_bearing(v0, v1, nf);
            }
        }
        let out = |u: u16| ((u32::from(u) + 16) >> 5) as i16 - (BIAS >> 5) as i16;
        [
            out(lerp_bearing(g[0][0], g[1][0], gf)),
            out(lerp_bearing(g[0][1], g[1][1], gf)),
        ]
    }

    /// Wheel speeds for a measurement: quantised, evaluated, mm/s → m/s.
    pub fn command(&self, m: &Measurement) -> WheelSpeeds {
        wheel_speeds(self.evaluate(FixedInputs::quantise(m)))
    }
}

/// The C function's outputs (mm/s) as wheel speeds in m/s.
pub fn wheel_speeds(u_mm_s: [i16; 2]) -> WheelSpeeds {
    WheelSpeeds {
        left: f64::from(u_mm_s[0]) / 1000.0,
        right: f64::from(u_mm_s[1]) / 1000.0,
    }
}

/// `ss_lerp_range`: a + (b − a) w / 65536 in units twice as fine, rounded down.
fn lerp_range(a: u16, b: u16, w: u16) -> u16 {
    let base = a.wrapping_shl(1);
    let step = |d: u16| ((u32::from(d.wrapping_shl(1)) * u32::from(w)) >> 16) as u16;
    if b >= a {
        base.wrapping_add(step(b - a))
    } else {
        base.wrapping_sub(step(a - b))
    }
}

/// `ss_lerp_bearing`: a + (b − a) f4 / 256, rounded to the nearest unit.
fn lerp_bearing(a: u16, b: u16, f4: u8) -> u16 {
    let step = |d: u16| ((u32::from(d) * u32::from(f4) + 128) >> 8) as u16;
    if b >= a {
        a.wrapping_add(step(b - a))
    } else {
        a.wrapping_sub(step(a - b))
    }
}

/// A bearing in radians as a binary angle (256 = 360°), rounded to the nearest.
pub fn binary_angle(rad: f64) -> u8 {
    let turns = crate::angle::wrap_two_pi(rad) / TAU * 256.0;
    (turns.round() as u32 % 256) as u8
}

impl FixedInputs {
    /// A measurement as the C function's inputs: binary angles, range × 16
    /// rounded (at most 254), [`NO_NEIGHBOUR`] when no neighbour is in range.
    pub fn quantise(m: &Measurement) -> Self {
        match m.contact {
            Some(c) => Self {
                goal_bearing: binary_angle(m.goal_bearing),
                neighbour_bearing: binary_angle(c.bearing),
                neighbour_range: (c.range_m * super::fuzzy_c::RANGE_STEPS_PER_M)
                    .round()
                    .clamp(0.0, f64::from(NO_NEIGHBOUR - 1)) as u8,
            },
            None => Self {
                goal_bearing: binary_angle(m.goal_bearing),
                neighbour_bearing: 0,
                neighbour_range: NO_NEIGHBOUR,
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controller::{AndMethod, ExactController};
    use crate::params::VehicleParams;
    use crate::sensing::NeighbourContact;

    fn twin() -> FuzzyFixed {
        FuzzyFixed::for_params(VehicleParams::default()).expect("the default table fits")
    }

    #[test]
    fn grid_points_give_the_table_to_the_nearest_mm_s() {
        let f = twin();
        let fuzzy = FuzzyController::new(
            &ExactController::new(VehicleParams::default()),
            AndMethod::Prod,
        );
        for i in 0..4u8 {
            for j in 0..4u8 {
                for (l, r) in [24u8, 48, 160].into_iter().enumerate() {
                    let x = FixedInputs {
                        goal_bearing: i * 64,
                        neighbour_bearing: j * 64,
                        neighbour_range: r,
                    };
                    let w = fuzzy.consequent(usize::from(i), usize::from(j), l);
                    let u = f.evaluate(x);
                    // The table's 1/16 mm/s, then whole mm/s out.
                    let bound = 0.5 + 1.0 / 32.0 + 1e-9;
                    assert!((f64::from(u[0]) - w.left * 1000.0).abs() <= bound, "{x:?}");
                    assert!((f64::from(u[1]) - w.right * 1000.0).abs() <= bound, "{x:?}");
                }
            }
        }
    }

    #[test]
    fn quantisation_rounds_and_wraps() {
        let m = Measurement {
            goal_bearing: TAU - 1e-4,
            contact: Some(NeighbourContact {
                range_m: 2.97,
                bearing: std::f64::consts::FRAC_PI_2,
            }),
        };
        let x = FixedInputs::quantise(&m);
        assert_eq!(
            (x.goal_bearing, x.neighbour_bearing, x.neighbour_range),
            (0, 64, 48)
        );
        let far = Measurement {
            contact: Some(NeighbourContact {
                range_m: 40.0,
                bearing: 1.0,
            }),
            ..m
        };
        assert_eq!(FixedInputs::quantise(&far).neighbour_range, 254);
        let none = Measurement { contact: None, ..m };
        assert_eq!(FixedInputs::quantise(&none).neighbour_range, NO_NEIGHBOUR);
    }

    #[test]
    fn no_neighbour_reads_as_ten_metres_ahead() {
        let f = twin();
        for g in [0u8, 17, 64, 200] {
            let none = FixedInputs {
                goal_bearing: g,
                neighbour_bearing: 99,
                neighbour_range: NO_NEIGHBOUR,
            };
            let far_ahead = FixedInputs {
                neighbour_bearing: 0,
                neighbour_range: 160,
                ..none
            };
            assert_eq!(f.evaluate(none), f.evaluate(far_ahead));
        }
    }
}
