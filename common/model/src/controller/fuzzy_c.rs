//! Export of the fuzzy controller as fixed-point C99 for 8-bit microcontrollers
//! (the paper chose fuzzy control for "simple 8-bit microcontrollers", §1).
//!
//! The C function evaluates the same 75 rules as [`FuzzyController`] with product
//! AND, as trilinear interpolation of the rule table (model.md §3), in integers only:
//!
//! - bearings are binary angles (256 = 360°), so the five bearing terms peak at
//!   0, 64, 128, 192 and 256, and the interpolation weight is the low 6 bits, exact;
//! - the range is metres × 16; the three range terms peak at 24, 48 and 160, and
//!   the weight between two peaks is a Q16 number from one 8×16-bit product (no
//!   division), exact at every peak;
//! - consequents are stored in 1/16 mm/s with a bias that keeps every quantity
//!   non-negative, so no signed shift (implementation-defined in C99) is needed.
//!
//! [`FixedInputs`] maps the C function's byte inputs to the floating-point domain,
//! so the Rust controller can be evaluated "at the quantised inputs".

use super::fuzzy::{AndMethod, FuzzyController, FuzzyInputs, RANGE_PEAKS_M};
use std::fmt::Write as _;
use thiserror::Error;

/// Name of the header file the export writes.
pub const HEADER_FILE: &str = "scentswarm_fuzzy.h";
/// Name of the source file the export writes.
pub const SOURCE_FILE: &str = "scentswarm_fuzzy.c";
/// Range byte meaning "no neighbour in range".
pub const NO_NEIGHBOUR: u8 = 255;
/// Range bytes per metre.
pub const RANGE_STEPS_PER_M: f64 = 16.0;
/// Table entries per mm/s (Q4).
const TABLE_STEPS_PER_MM_S: f64 = 16.0;
/// Added to every table entry so all arithmetic is unsigned: 512 mm/s in Q4.
pub(crate) const TABLE_BIAS: i32 = 8192;

/// Why the controller cannot be exported as fixed-point C.
#[derive(Debug, Clone, Error, PartialEq)]
pub enum CExportError {
    /// Only product AND is trilinear interpolation; min AND is not.
    #[error("the C export implements product AND only (trilinear interpolation); got --and min")]
    MinAnd,
    /// A consequent does not fit the 16-bit table.
    #[error(
        "rule ({i}, {j}, {l}) has a wheel speed of {mm_s} mm/s; the C table holds |u| < 512 mm/s"
    )]
    OutOfRange {
        /// Goal-bearing term.
        i: usize,
        /// Neighbour-bearing term.
        j: usize,
        /// Range term.
        l: usize,
        /// The offending wheel speed, mm/s.
        mm_s: f64,
    },
    /// The table cannot wrap: a Forward2 cell differs from its Forward1 cell.
    #[error(
        "rule ({i}, {j}, {l}) (Forward2) differs from its Forward1 rule after rounding; the C table needs them equal"
    )]
    NotPeriodic {
        /// Goal-bearing term.
        i: usize,
        /// Neighbour-bearing term.
        j: usize,
        /// Range term.
        l: usize,
    },
}

/// Bearing term names, in table order.
const TERM_NAMES: [&str; 4] = ["Forward1", "Left", "Behind", "Right"];

/// The exported header and source, as text.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CExport {
    /// Contents of [`HEADER_FILE`].
    pub header: String,
    /// Contents of [`SOURCE_FILE`].
    pub source: String,
}

/// One call's inputs as the C function takes them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct FixedInputs {
    /// Goal bearing, binary angle (256 = 360°), counter-clockwise from the heading.
    pub goal_bearing: u8,
    /// Neighbour bearing, binary angle.
    pub neighbour_bearing: u8,
    /// Neighbour range, metres × 16; [`NO_NEIGHBOUR`] (255) means none in range.
    pub neighbour_range: u8,
}

impl FixedInputs {
    /// All 2^24 inputs: goal bearing, then neighbour bearing, then range
    /// (fastest), each 0..=255; the order of the host harness's output.
    pub fn all() -> impl Iterator<Item = FixedInputs> {
        (0..1u32 << 24).map(|k| FixedInputs {
            goal_bearing: (k >> 16) as u8,
            neighbour_bearing: (k >> 8) as u8,
            neighbour_range: k as u8,
        })
    }

    /// Goal bearing in degrees.
    pub fn goal_bearing_deg(&self) -> f64 {
        binary_angle_deg(self.goal_bearing)
    }

    /// The neighbour as (range m, bearing deg), or `None` for [`NO_NEIGHBOUR`].
    /// Range byte 0 reads as 1/64 m, the middle of its bin, so it stays a positive
    /// range; the controller clamps every range below 1.5 m to 1.5 m anyway.
    pub fn contact(&self) -> Option<(f64, f64)> {
        (self.neighbour_range != NO_NEIGHBOUR).then(|| {
            let r = if self.neighbour_range == 0 {
                0.25 / RANGE_STEPS_PER_M
            } else {
                f64::from(self.neighbour_range) / RANGE_STEPS_PER_M
            };
            (r, binary_angle_deg(self.neighbour_bearing))
        })
    }

    /// The same inputs in the fuzzy controller's floating-point domain.
    pub fn to_fuzzy(&self) -> FuzzyInputs {
        FuzzyInputs::from_degrees(self.goal_bearing_deg(), self.contact())
    }
}

fn binary_angle_deg(b: u8) -> f64 {
    f64::from(b) * (360.0 / 256.0)
}

/// Range peaks in range bytes (metres × 16): 24, 48, 160.
pub(crate) fn range_peaks() -> [u8; 3] {
    RANGE_PEAKS_M.map(|m| {
        let b = m * RANGE_STEPS_PER_M;
        debug_assert!(b.fract() == 0.0 && (0.0..255.0).contains(&b));
        b as u8
    })
}

/// The rule table as the C function holds it: each consequent in 1/16 mm/s
/// plus a bias of 8192 (512 mm/s), indexed `[goal term][neighbour term][range term][wheel]`
/// over Forward1, Left, Behind, Right (Forward2 wraps to Forward1), and the Q16
/// range weights. [`to_c`] prints it; [`super::fuzzy_fixed`] computes with it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FixedTable {
    /// Biased Q4 consequents.
    pub cells: [[[[u16; 2]; 3]; 4]; 4],
    /// Q16 membership of Medium per range byte below Medium.
    pub w_small: u32,
    /// Q16 membership of Medium per range byte above Medium.
    pub w_gone: u32,
}

impl FixedTable {
    /// The table of `fuzzy`'s consequents (they do not depend on its AND
    /// method; the C function always interpolates, which is product AND).
    pub fn new(fuzzy: &FuzzyController) -> Result<Self, CExportError> {
        let [small, medium, gone] = range_peaks();
        // Q16 weight of Medium per range byte: rounded below Medium (t ≤ 23, so the
        // product stays under 65536) and floored above it (t ≤ 112).
        let w_small = (65536.0 / f64::from(medium - small)).round() as u32;
        let w_gone = 65536 / u32::from(gone - medium);
        debug_assert!(w_small * u32::from(medium - small - 1) < 65536);
        debug_assert!(w_gone * u32::from(gone - medium) < 65536);
        let mut all = [[[[0u16; 2]; 3]; 5]; 5];
        for (i, plane) in all.iter_mut().enumerate() {
            for (j, row) in plane.iter_mut().enumerate() {
                for (l, cell) in row.iter_mut().enumerate() {
                    let w = fuzzy.consequent(i, j, l);
                    for (slot, u) in cell.iter_mut().zip([w.left, w.right]) {
                        let mm_s = u * 1000.0;
                        let q = (mm_s * TABLE_STEPS_PER_MM_S).round() as i32;
                        if q.abs() >= TABLE_BIAS {
                            return Err(CExportError::OutOfRange { i, j, l, mm_s });
                        }
                        *slot = (q + TABLE_BIAS) as u16;
                    }
                }
            }
        }
        // Forward2 (360°) must hold Forward1's (0°) cells for the index to wrap.
        for i in 0..5 {
            for l in 0..3 {
                for (a, b) in [((i, 4, l), (i, 0, l)), ((4, i, l), (0, i, l))] {
                    if all[a.0][a.1][a.2] != all[b.0][b.1][b.2] {
                        return Err(CExportError::NotPeriodic { i: a.0, j: a.1, l });
                    }
                }
            }
        }
        let mut cells = [[[[0u16; 2]; 3]; 4]; 4];
        for (i, plane) in cells.iter_mut().enumerate() {
            for (j, row) in plane.iter_mut().enumerate() {
                *row = all[i][j];
            }
        }
        Ok(Self {
            cells,
            w_small,
            w_gone,
        })
    }
}

/// The controller as fixed-point C99 (`v_max_m_s` is recorded in the comment).
pub fn to_c(fuzzy: &FuzzyController, v_max_m_s: f64) -> Result<CExport, CExportError> {
    if fuzzy.and_method() == AndMethod::Min {
        return Err(CExportError::MinAnd);
    }
    let fixed = FixedTable::new(fuzzy)?;
    let [small, medium, gone] = range_peaks();
    let (w_small, w_gone) = (fixed.w_small, fixed.w_gone);
    let cells = &fixed.cells;
    let mut table = String::new();
    for (i, plane) in cells.iter().enumerate() {
        let _ = writeln!(table, "    {{ /* goal {} */", TERM_NAMES[i]);
        for (j, row) in plane.iter().enumerate() {
            let _ = write!(table, "        {{");
            for (l, cell) in row.iter().enumerate() {
                let sep = if l < 2 { ", " } else { "" };
                let _ = write!(table, "{{{:5}u, {:5}u}}{sep}", cell[0], cell[1]);
            }
            let comma = if j < 3 { "," } else { " " };
            let _ = writeln!(table, "}}{comma} /* neighbour {} */", TERM_NAMES[j]);
        }
        table.push_str(if i < 3 { "    },\n" } else { "    }\n" });
    }

    let header = HEADER_TEMPLATE.to_string();
    let source = SOURCE_TEMPLATE
        .replace("@V_MAX@", &format!("{}", v_max_m_s * 1000.0))
        .replace("@RANGE_SMALL@", &small.to_string())
        .replace("@RANGE_MEDIUM@", &medium.to_string())
        .replace("@RANGE_GONE@", &gone.to_string())
        .replace("@W_SMALL@", &w_small.to_string())
        .replace("@W_GONE@", &w_gone.to_string())
        .replace("@TABLE@", table.trim_end());
    Ok(CExport { header, source })
}

const HEADER_TEMPLATE: &str = r#"/* scentswarm_fuzzy.h: the scentswarm fuzzy controller in fixed-point C99.
 * Generated by `scentswarm export --format c`; do not edit.
 *
 * ss_fuzzy() evaluates the 75-rule zero-order Sugeno controller of Driessen,
 * Feddema and Kwok (1998), product AND and weighted average, in integers only.
 *
 *   goal_bearing       bearing to the scent source, binary angle (256 = 360 deg),
 *                      counter-clockwise from the vehicle's heading
 *   neighbour_bearing  bearing to the nearest neighbour, binary angle
 *   neighbour_range    range to the nearest neighbour, metres x 16; clamped to
 *                      [1.5, 10] m inside; SS_FUZZY_NO_NEIGHBOUR (255) means none
 *                      in range (read as 10 m straight ahead, as in the paper)
 *   *u1_mm_s, *u2_mm_s left and right wheel speeds, mm/s
 *
 * No floating point, no division, no dynamic memory, no static RAM; the rule
 * table is in flash (PROGMEM) on AVR. */
#ifndef SCENTSWARM_FUZZY_H
#define SCENTSWARM_FUZZY_H

#include <stdint.h>

#define SS_FUZZY_NO_NEIGHBOUR 255u

#ifdef __cplusplus
extern "C" {
#endif

void ss_fuzzy(uint8_t goal_bearing, uint8_t neighbour_bearing, uint8_t neighbour_range,
              int16_t *u1_mm_s, int16_t *u2_mm_s);

#ifdef __cplusplus
}
#endif

#endif /* SCENTSWARM_FUZZY_H */
"#;

const SOURCE_TEMPLATE: &str = r#"/* scentswarm_fuzzy.c: the scentswarm fuzzy controller in fixed-point C99.
 * Generated by `scentswarm export --format c`; do not edit.
 * Consequents: the saturated exact controller (v_max = @V_MAX@ mm/s) at the 75
 * grid points. Trilinear interpolation of that table is the Sugeno system with
 * product AND. Every intermediate is unsigned: entries carry a bias of 512 mm/s. */
#include "scentswarm_fuzzy.h"

#ifdef __AVR__
#include <avr/pgmspace.h>
#define SS_TABLE_READ(p) pgm_read_word(p)
#else
#define PROGMEM
#define SS_TABLE_READ(p) (*(p))
#endif

/* Range term peaks in metres x 16: Small 1.5 m, Medium 3 m, Gone 10 m. */
#define SS_RANGE_SMALL @RANGE_SMALL@u
#define SS_RANGE_MEDIUM @RANGE_MEDIUM@u
#define SS_RANGE_GONE @RANGE_GONE@u
/* Q16 membership of Medium per range byte below and above Medium. */
#define SS_W_SMALL @W_SMALL@u
#define SS_W_GONE @W_GONE@u
/* Table entries are (u in mm/s) x 16 + 8192; interpolated values are
 * (u in mm/s) x 32 + SS_BIAS. */
#define SS_BIAS 16384u

/* [goal term][neighbour term][range term][wheel] for the terms Forward1, Left,
 * Behind, Right (0, 90, 180, 270 deg) and Small, Medium, Gone (rules 0-59).
 * Forward2 (360 deg) has the same consequents as Forward1, so its 15 + 15 + 9
 * rules read Forward1's cells: the bearing index wraps at 4. */
static const uint16_t ss_table[4][4][3][2] PROGMEM = {
@TABLE@
};

/* a + (b - a) w / 65536 in units twice as fine, rounded down. The shifts are
 * whole bytes (16 and 8 bits), which an 8-bit CPU does for free. */
static uint16_t ss_lerp_range(uint16_t a, uint16_t b, uint16_t w)
{
    uint16_t base = (uint16_t)(a << 1);
    if (b >= a) {
        return (uint16_t)(base + (uint16_t)(((uint32_t)(uint16_t)((b - a) << 1) * w) >> 16));
    }
    return (uint16_t)(base - (uint16_t)(((uint32_t)(uint16_t)((a - b) << 1) * w) >> 16));
}

/* a + (b - a) f4 / 256 (f4 = 4 x the 6-bit fraction), rounded to the nearest unit. */
static uint16_t ss_lerp_bearing(uint16_t a, uint16_t b, uint8_t f4)
{
    if (b >= a) {
        return (uint16_t)(a + (uint16_t)(((uint32_t)(uint16_t)(b - a) * f4 + 128u) >> 8));
    }
    return (uint16_t)(a - (uint16_t)(((uint32_t)(uint16_t)(a - b) * f4 + 128u) >> 8));
}

void ss_fuzzy(uint8_t goal_bearing, uint8_t neighbour_bearing, uint8_t neighbour_range,
              int16_t *u1_mm_s, int16_t *u2_mm_s)
{
    uint8_t r = neighbour_range;
    uint8_t nb = neighbour_bearing;
    uint8_t lo; /* range term the weight moves away from; Medium is the other */
    uint16_t w; /* Q16 membership of Medium */
    uint8_t gf, nf, n0, n1, a, wheel; /* gf, nf: bearing fractions x 256 */
    uint16_t g[2][2]; /* [goal corner][wheel], interpolated over range and neighbour */
    uint16_t u;

    if (r == SS_FUZZY_NO_NEIGHBOUR) {
        r = SS_RANGE_GONE;
        nb = 0;
    }
    if (r < SS_RANGE_SMALL) {
        r = SS_RANGE_SMALL;
    } else if (r > SS_RANGE_GONE) {
        r = SS_RANGE_GONE;
    }
    if (r < SS_RANGE_MEDIUM) {
        lo = 0;
        w = (uint16_t)((uint16_t)(r - SS_RANGE_SMALL) * SS_W_SMALL);
    } else if (r == SS_RANGE_MEDIUM) {
        lo = 1;
        w = 0;
    } else {
        lo = 2;
        w = (uint16_t)((uint16_t)(SS_RANGE_GONE - r) * SS_W_GONE);
    }
    gf = (uint8_t)((goal_bearing & 63u) << 2);
    nf = (uint8_t)((nb & 63u) << 2);
    n0 = nb >> 6;
    n1 = (n0 + 1u) & 3u;

    for (a = 0; a < 2; ++a) {
        const uint16_t (*cells)[3][2] = ss_table[((goal_bearing >> 6) + a) & 3u];
        for (wheel = 0; wheel < 2; ++wheel) {
            uint16_t v0 = ss_lerp_range(SS_TABLE_READ(&cells[n0][lo][wheel]),
                                        SS_TABLE_READ(&cells[n0][1][wheel]), w);
            uint16_t v1 = ss_lerp_range(SS_TABLE_READ(&cells[n1][lo][wheel]),
                                        SS_TABLE_READ(&cells[n1][1][wheel]), w);
            g[a][wheel] = ss_lerp_bearing(v0, v1, nf);
        }
    }
    u = ss_lerp_bearing(g[0][0], g[1][0], gf);
    *u1_mm_s = (int16_t)((int16_t)((u + 16u) >> 5) - (int16_t)(SS_BIAS >> 5));
    u = ss_lerp_bearing(g[0][1], g[1][1], gf);
    *u2_mm_s = (int16_t)((int16_t)((u + 16u) >> 5) - (int16_t)(SS_BIAS >> 5));
}
"#;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controller::ExactController;
    use crate::params::VehicleParams;

    fn fuzzy(and: AndMethod) -> FuzzyController {
        FuzzyController::new(&ExactController::new(VehicleParams::default()), and)
    }

    #[test]
    fn min_and_is_refused() {
        assert_eq!(
            to_c(&fuzzy(AndMethod::Min), 0.45),
            Err(CExportError::MinAnd)
        );
    }

    #[test]
    fn source_is_integer_only_and_complete() {
        let c = to_c(&fuzzy(AndMethod::Prod), 0.45).expect("exports");
        assert!(
            !c.source.contains('@'),
            "a placeholder was left in the source"
        );
        // The code without its comments: no floating point, division, remainder or heap.
        let mut code = String::new();
        let mut rest = c.source.as_str();
        while let Some(start) = rest.find("/*") {
            code.push_str(&rest[..start]);
            let end = rest[start..].find("*/").expect("comment closes");
            rest = &rest[start + end + 2..];
        }
        code.push_str(rest);
        let code: String = code
            .lines()
            .filter(|l| !l.starts_with("#include"))
            .collect();
        for word in ["float", "double", "malloc", "/", "%"] {
            assert!(!code.contains(word), "the code contains '{word}'");
        }
        assert_eq!(
            c.source.matches("u, ").count() + c.source.matches("u}").count(),
            96
        );
        assert!(c.header.contains("void ss_fuzzy(uint8_t goal_bearing"));
    }

    #[test]
    fn quantised_inputs_map_to_the_fuzzy_domain() {
        let x = FixedInputs {
            goal_bearing: 64,
            neighbour_bearing: 192,
            neighbour_range: 48,
        };
        assert_eq!(
            x.to_fuzzy(),
            FuzzyInputs::from_degrees(90.0, Some((3.0, 270.0)))
        );
        let none = FixedInputs {
            neighbour_range: NO_NEIGHBOUR,
            ..x
        };
        assert_eq!(none.contact(), None);
        let zero = FixedInputs {
            neighbour_range: 0,
            ..x
        };
        assert_eq!(zero.to_fuzzy().neighbour_range_m, 1.5);
    }
}
