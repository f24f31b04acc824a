//! Export of the fuzzy controller as a MATLAB/Octave `.fis` file and a fuzzylite
//! `.fll` file (model.md §3), so other tools can load and evaluate the same system.
//!
//! Numbers are written in Rust's shortest round-trip form, so the files carry the
//! rule table bit for bit.

use super::fuzzy::{
    AndMethod, BEARING_TERMS, FuzzyController, RANGE_MAX_M, RANGE_MIN_M, RANGE_TERMS, Triangle,
};
use std::fmt::Write as _;

/// Name of the exported system.
pub const SYSTEM_NAME: &str = "scentswarm_fuzzy";
/// Input variable names, in order: goal bearing (deg), neighbour bearing (deg), neighbour range (m).
pub const INPUT_NAMES: [&str; 3] = ["goal_bearing", "neighbour_bearing", "neighbour_range"];
/// Output variable names, in order: u1 (left wheel, m/s), u2 (right wheel, m/s).
pub const OUTPUT_NAMES: [&str; 2] = ["u1", "u2"];

struct InputSpec {
    name: &'static str,
    range: (f64, f64),
    terms: &'static [Triangle],
}

fn inputs() -> [InputSpec; 3] {
    [
        InputSpec {
            name: INPUT_NAMES[0],
            range: (0.0, 360.0),
            terms: &BEARING_TERMS,
        },
        InputSpec {
            name: INPUT_NAMES[1],
            range: (0.0, 360.0),
            terms: &BEARING_TERMS,
        },
        InputSpec {
            name: INPUT_NAMES[2],
            range: (RANGE_MIN_M, RANGE_MAX_M),
            terms: &RANGE_TERMS,
        },
    ]
}

/// Every rule as ((i, j, l), rule number from 0), in table order.
fn rules() -> impl Iterator<Item = ([usize; 3], usize)> {
    (0..5)
        .flat_map(|i| (0..5).flat_map(move |j| (0..3).map(move |l| ([i, j, l], 0))))
        .enumerate()
        .map(|(k, (idx, _))| (idx, k))
}

fn consequent(fuzzy: &FuzzyController, idx: [usize; 3], output: usize) -> f64 {
    let w = fuzzy.consequent(idx[0], idx[1], idx[2]);
    if output == 0 { w.left } else { w.right }
}

/// The system as a MATLAB/Octave `.fis` file (Version 2.0, keys in MATLAB's order).
pub fn to_fis(fuzzy: &FuzzyController, v_max_m_s: f64) -> String {
    let and = match fuzzy.and_method() {
        AndMethod::Prod => "prod",
        AndMethod::Min => "min",
    };
    let mut s = String::new();
    // Writing to a String cannot fail.
    let _ = writeln!(s, "[System]");
    let _ = writeln!(s, "Name='{SYSTEM_NAME}'");
    let _ = writeln!(s, "Type='sugeno'");
    let _ = writeln!(s, "Version=2.0");
    let _ = writeln!(s, "NumInputs=3");
    let _ = writeln!(s, "NumOutputs=2");
    let _ = writeln!(s, "NumRules=75");
    let _ = writeln!(s, "AndMethod='{and}'");
    let _ = writeln!(s, "OrMethod='probor'");
    let _ = writeln!(s, "ImpMethod='prod'");
    let _ = writeln!(s, "AggMethod='sum'");
    let _ = writeln!(s, "DefuzzMethod='wtaver'");
    for (n, input) in inputs().iter().enumerate() {
        let _ = writeln!(s, "\n[Input{}]", n + 1);
        let _ = writeln!(s, "Name='{}'", input.name);
        let _ = writeln!(s, "Range=[{} {}]", input.range.0, input.range.1);
        let _ = writeln!(s, "NumMFs={}", input.terms.len());
        for (m, t) in input.terms.iter().enumerate() {
            let _ = writeln!(
                s,
                "MF{}='{}':'trimf',[{} {} {}]",
                m + 1,
                t.name,
                t.a,
                t.b,
                t.c
            );
        }
    }
    for (n, name) in OUTPUT_NAMES.iter().enumerate() {
        let _ = writeln!(s, "\n[Output{}]", n + 1);
        let _ = writeln!(s, "Name='{name}'");
        let _ = writeln!(s, "Range=[{} {}]", -v_max_m_s, v_max_m_s);
        let _ = writeln!(s, "NumMFs=75");
        for (idx, k) in rules() {
            let _ = writeln!(
                s,
                "MF{}='r{}':'constant',[{}]",
                k + 1,
                k + 1,
                consequent(fuzzy, idx, n)
            );
        }
    }
    let _ = writeln!(s, "\n[Rules]");
    for (idx, k) in rules() {
        let _ = writeln!(
            s,
            "{} {} {}, {} {} (1) : 1",
            idx[0] + 1,
            idx[1] + 1,
            idx[2] + 1,
            k + 1,
            k + 1
        );
    }
    s
}

/// The system as a fuzzylite `.fll` file (TakagiSugeno weighted average, no aggregation).
pub fn to_fll(fuzzy: &FuzzyController, v_max_m_s: f64) -> String {
    let conjunction = match fuzzy.and_method() {
        AndMethod::Prod => "AlgebraicProduct",
        AndMethod::Min => "Minimum",
    };
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# scentswarm: the 75-rule Sugeno controller of Driessen, Feddema and Kwok (1998)."
    );
    let _ = writeln!(
        s,
        "# Bearings in degrees on [0, 360), range in metres clamped to [1.5, 10];"
    );
    let _ = writeln!(
        s,
        "# no neighbour in range reads as neighbour_bearing 0, neighbour_range 10."
    );
    let _ = writeln!(s, "Engine: {SYSTEM_NAME}");
    for input in inputs() {
        let _ = writeln!(s, "InputVariable: {}", input.name);
        let _ = writeln!(s, "  enabled: true");
        let _ = writeln!(s, "  range: {} {}", input.range.0, input.range.1);
        let _ = writeln!(s, "  lock-range: false");
        for t in input.terms {
            let _ = writeln!(s, "  term: {} Triangle {} {} {}", t.name, t.a, t.b, t.c);
        }
    }
    for (n, name) in OUTPUT_NAMES.iter().enumerate() {
        let _ = writeln!(s, "OutputVariable: {name}");
        let _ = writeln!(s, "  enabled: true");
        let _ = writeln!(s, "  range: {} {}", -v_max_m_s, v_max_m_s);
        let _ = writeln!(s, "  lock-range: false");
        let _ = writeln!(s, "  aggregation: none");
        let _ = writeln!(s, "  defuzzifier: WeightedAverage TakagiSugeno");
        let _ = writeln!(s, "  default: nan");
        let _ = writeln!(s, "  lock-previous: false");
        for (idx, k) in rules() {
            let _ = writeln!(
                s,
                "  term: r{} Constant {}",
                k + 1,
                consequent(fuzzy, idx, n)
            );
        }
    }
    let _ = writeln!(s, "RuleBlock: rules");
    let _ = writeln!(s, "  enabled: true");
    let _ = writeln!(s, "  conjunction: {conjunction}");
    let _ = writeln!(s, "  disjunction: none");
    let _ = writeln!(s, "  implication: none");
    let _ = writeln!(s, "  activation: General");
    let ins = inputs();
    for (idx, k) in rules() {
        let _ = writeln!(
            s,
            "  rule: if {} is {} and {} is {} and {} is {} then u1 is r{} and u2 is r{}",
            ins[0].name,
            ins[0].terms[idx[0]].name,
            ins[1].name,
            ins[1].terms[idx[1]].name,
            ins[2].name,
            ins[2].terms[idx[2]].name,
            k + 1,
            k + 1
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controller::ExactController;
    use crate::params::VehicleParams;

    fn fuzzy() -> FuzzyController {
        FuzzyController::new(
            &ExactController::new(VehicleParams::default()),
            AndMethod::Prod,
        )
    }

    #[test]
    fn fis_has_matlab_sections_and_75_rules() {
        let fis = to_fis(&fuzzy(), 0.45);
        let system = fis.split("\n\n").next().unwrap_or_default();
        let keys: Vec<&str> = system
            .lines()
            .skip(1)
            .filter_map(|l| l.split('=').next())
            .collect();
        assert_eq!(
            keys,
            [
                "Name",
                "Type",
                "Version",
                "NumInputs",
                "NumOutputs",
                "NumRules",
                "AndMethod",
                "OrMethod",
                "ImpMethod",
                "AggMethod",
                "DefuzzMethod"
            ]
        );
        let rules = fis.split("[Rules]\n").nth(1).unwrap_or_default();
        assert_eq!(rules.lines().count(), 75);
        assert!(rules.lines().all(|l| l.ends_with(" (1) : 1")));
        assert!(fis.contains("MF1='Forward1':'trimf',[-90 0 90]"));
        assert!(fis.contains("MF5='Forward2':'trimf',[270 360 450]"));
    }

    #[test]
    fn fll_numbers_round_trip_the_table() {
        let f = fuzzy();
        let fll = to_fll(&f, 0.45);
        let first: f64 = fll
            .lines()
            .find_map(|l| l.strip_prefix("  term: r1 Constant "))
            .and_then(|v| v.parse().ok())
            .unwrap_or(f64::NAN);
        assert_eq!(first.to_bits(), f.consequent(0, 0, 0).left.to_bits());
        assert_eq!(
            fll.lines().filter(|l| l.starts_with("  rule: ")).count(),
            75
        );
    }
}
