//! The report's text and its verdicts: the metric tables as rows, and one
//! function per claim of the paper that writes its section and returns its
//! verdict as a value.

use super::{Results, SCENARIOS, SWEEP_DURATION_S};
use crate::report::stats::{Estimate, estimate};
use crate::report::tables::{Row, Verdict, markdown};
use scentswarm_model::controller::ControllerKind;
use scentswarm_records::metrics::Summary;
use serde::Serialize;
use std::fmt::Write as _;

/// A metric of the table: name, unit, extractor.
type Metric = (&'static str, &'static str, fn(&Summary) -> Option<f64>);

const METRICS: [Metric; 14] = [
    ("success rate", "%", |s| {
        Some(if s.success { 100.0 } else { 0.0 })
    }),
    ("collisions (pairs)", "", |s| Some(s.collisions as f64)),
    ("min separation", "m", |s| s.min_separation_m),
    ("mean final distance", "m", |s| {
        Some(s.mean_final_distance_m)
    }),
    ("max final distance", "m", |s| Some(s.max_final_distance_m)),
    ("mean time to 2 m", "s", |s| s.mean_time_to_2m_s),
    ("vehicles within 2 m", "", |s| Some(s.arrived as f64)),
    ("mean abs Δu per sample", "m/s", |s| {
        Some(s.mean_abs_du_m_s)
    }),
    ("turn per metre", "rad/m", |s| Some(s.turn_per_metre_rad_m)),
    ("approach: mean abs Δu per sample", "m/s", |s| {
        Some(s.approach_mean_abs_du_m_s)
    }),
    ("approach: turn per metre", "rad/m", |s| {
        Some(s.approach_turn_per_metre_rad_m)
    }),
    ("path length / initial distance", "", |s| Some(s.path_ratio)),
    ("overshoot (mean)", "m", |s| Some(s.mean_overshoot_m)),
    ("RMS distance after arrival", "m", |s| {
        s.mean_rms_after_arrival_m
    }),
];

fn fmt_est(e: &Estimate) -> String {
    if e.n == 0 {
        return "—".into();
    }
    let digits = if e.mean.abs() >= 100.0 {
        1
    } else if e.mean.abs() >= 1.0 {
        3
    } else {
        4
    };
    if e.half_width.is_nan() {
        format!("{:.*} (n={})", digits, e.mean, e.n)
    } else {
        format!("{:.*} ± {:.*}", digits, e.mean, digits, e.half_width)
    }
}

fn fmt_interval(e: &Estimate) -> String {
    format!("{:.4} [{:.4}, {:.4}]", e.mean, e.low(), e.high())
}

const C_EXACT: ControllerKind = ControllerKind::Exact;
const C_FUZZY: ControllerKind = ControllerKind::Fuzzy;
const C_KALMAN: ControllerKind = ControllerKind::Kalman;
const C_FIXED: ControllerKind = ControllerKind::FuzzyFixed;

fn du(s: &Summary) -> Option<f64> {
    Some(s.mean_abs_du_m_s)
}
fn turn(s: &Summary) -> Option<f64> {
    Some(s.turn_per_metre_rad_m)
}
fn approach_du(s: &Summary) -> Option<f64> {
    Some(s.approach_mean_abs_du_m_s)
}
fn approach_turn(s: &Summary) -> Option<f64> {
    Some(s.approach_turn_per_metre_rad_m)
}
fn overshoot(s: &Summary) -> Option<f64> {
    Some(s.mean_overshoot_m)
}

/// How a paired difference a − b reads: lower, higher, or no clear difference.
fn reading(e: &Estimate) -> &'static str {
    if e.high() < 0.0 {
        "lower"
    } else if e.low() > 0.0 {
        "higher"
    } else {
        "not clearly different"
    }
}

/// "mean |Δu| lower, turn per metre not clearly different" for a pair of smoothness differences.
fn smoothness_reading(pair: &[Estimate; 2]) -> String {
    format!(
        "mean |Δu| {}, turn per metre {}",
        reading(&pair[0]),
        reading(&pair[1])
    )
}

/// One metric of one scenario, per controller: a line of the report's tables
/// and of `results.csv`.
#[derive(Debug, Clone, Serialize)]
pub(super) struct MetricRow {
    scenario: &'static str,
    metric: &'static str,
    unit: &'static str,
    seeds: usize,
    exact_mean: f64,
    exact_ci95: f64,
    fuzzy_mean: f64,
    fuzzy_ci95: f64,
    kalman_mean: f64,
    kalman_ci95: f64,
    fuzzy_fixed_mean: f64,
    fuzzy_fixed_ci95: f64,
    #[serde(skip)]
    estimates: [Estimate; 4],
}

impl Row for MetricRow {
    const TITLES: &'static [&'static str] = &["metric", "exact", "fuzzy", "kalman", "fuzzy-fixed"];
    fn cells(&self) -> Vec<String> {
        let label = if self.unit.is_empty() {
            self.metric.to_string()
        } else {
            format!("{} ({})", self.metric, self.unit)
        };
        let mut cells = vec![label];
        cells.extend(self.estimates.iter().map(fmt_est));
        cells
    }
}

/// Every metric of every scenario, per controller.
pub(super) fn metric_rows(r: &Results) -> Vec<MetricRow> {
    let mut rows = Vec::new();
    for scen in SCENARIOS {
        for (metric, unit, f) in METRICS {
            let estimates = ControllerKind::BUILT_IN.map(|c| estimate(&r.values(scen, c, &f)));
            rows.push(MetricRow {
                scenario: scen,
                metric,
                unit,
                seeds: estimates[0].n,
                exact_mean: estimates[0].mean,
                exact_ci95: estimates[0].half_width,
                fuzzy_mean: estimates[1].mean,
                fuzzy_ci95: estimates[1].half_width,
                kalman_mean: estimates[2].mean,
                kalman_ci95: estimates[2].half_width,
                fuzzy_fixed_mean: estimates[3].mean,
                fuzzy_fixed_ci95: estimates[3].half_width,
                estimates,
            });
        }
    }
    rows
}

/// The whole report, and its verdicts in the order it gives them.
pub(super) fn report_text(r: &Results, figures: &[(&str, &str)]) -> (String, Vec<Verdict>) {
    let mut o = String::new();
    let n = r.seeds;
    let _ = writeln!(o, "# scentswarm: the paper's results reproduced\n");
    let _ = writeln!(
        o,
        "Driessen, Feddema and Kwok (1998), *Decentralized Fuzzy Control of Multiple Nonholonomic \
         Vehicles*. Every run below uses the paper's noise (uniform ±90° on the goal bearing, ±9° on \
         the neighbour bearing, ±0.4 m on the range), a 1 s sample period with a zero-order hold, \
         and the paper's parameters (a = R = 0.58 m, k = 0.1136 m/s, c2 = 10 m³, v_max = 0.45 m/s). \
         {n} seeds per scenario and controller (seeds 1 to {n}); ± is the half-width of the 95% \
         confidence interval of the mean (Student's t). Comparisons pair runs with the same seed. \
         The tables are also in `results.csv`, the verdicts in `verdicts.json`; seed 1 of each scenario and controller is in `runs/` (`scentswarm view runs/multi-fuzzy`).\n"
    );
    let _ = writeln!(
        o,
        "Regenerate with `scentswarm reproduce --seeds {n} --out DIR`.\n"
    );
    let rows = metric_rows(r);
    for scen in SCENARIOS {
        let title = if scen == "single" {
            "`single`: one vehicle from C = (−35, −15), θ = 90°, 1000 s (paper figs. 7–8)"
        } else {
            "`multi`: ten vehicles in two rows of five around (−20, −20), 780 s (paper figs. 4–6)"
        };
        let mine: Vec<MetricRow> = rows
            .iter()
            .filter(|x| x.scenario == scen)
            .cloned()
            .collect();
        let _ = writeln!(o, "## {title}\n\n{}", markdown(&mine));
    }
    let _ = writeln!(o, "## The paper's claims\n");
    let mut verdicts = vec![claim1(r, &mut o, C_FUZZY, "1")];
    let _ = writeln!(
        o,
        "Smoothness is measured two ways: over the whole run (docs/model.md §4), and over the \
         approach only (the samples before each vehicle first comes within 2 m of the goal). Once \
         there, every controller dithers around the goal under ±90° noise, and that phase fills \
         most of the run, so the whole-run figures mostly measure the dithering.\n"
    );
    verdicts.extend(claim2(r, &mut o, C_FUZZY, "2"));
    verdicts.extend(claim3(r, &mut o));
    verdicts.push(claim4(r, &mut o, C_FUZZY, "4"));
    verdicts.push(claim5(r, &mut o));
    verdicts.extend(quantised(r, &mut o, &verdicts));
    let _ = writeln!(o, "## Figures\n");
    for (file, caption) in figures {
        let _ = writeln!(
            o,
            "**{caption}** (`{file}.svg`, `{file}.png`)\n\n![{caption}]({file}.svg)\n"
        );
    }
    (o, verdicts)
}

/// Writes `v`'s line into the report and returns it.
fn verdict_into(o: &mut String, v: Verdict) -> Verdict {
    let _ = writeln!(o, "{}\n", v.line());
    v
}

/// Claims 1, 2 and 4 again with `fuzzy-fixed` (the exported 8-bit C, inputs
/// quantised to bytes) in place of `fuzzy`, and whether any verdict changes.
fn quantised(r: &Results, o: &mut String, paper: &[Verdict]) -> Vec<Verdict> {
    let _ = writeln!(
        o,
        "## The claims on the 8-bit controller\n\n\
         Claims 1, 2 and 4 again, with `fuzzy-fixed` in place of `fuzzy`: the exported \
         fixed-point C (what a vehicle on a simulated ATmega328P runs, `scentswarm up --avr`), \
         with the bearings quantised to 1.4° and the range to 1/16 m, and wheel speeds in whole \
         mm/s. Per-seed difference fuzzy-fixed − fuzzy on `multi`, mean [95% CI]: mean |Δu| {} m/s, \
         turn per metre {} rad/m; approach: mean |Δu| {} m/s, turn per metre {} rad/m.\n",
        fmt_interval(&r.paired("multi", C_FIXED, C_FUZZY, &du)),
        fmt_interval(&r.paired("multi", C_FIXED, C_FUZZY, &turn)),
        fmt_interval(&r.paired("multi", C_FIXED, C_FUZZY, &approach_du)),
        fmt_interval(&r.paired("multi", C_FIXED, C_FUZZY, &approach_turn)),
    );
    let mut v = vec![claim1(r, o, C_FIXED, "1 (fuzzy-fixed)")];
    v.extend(claim2(r, o, C_FIXED, "2 (fuzzy-fixed)"));
    v.push(claim4(r, o, C_FIXED, "4 (fuzzy-fixed)"));
    let changed: Vec<String> = v
        .iter()
        .filter_map(|q| {
            let id = q.claim.replace(" (fuzzy-fixed)", "");
            let p = paper.iter().find(|p| p.claim == id)?;
            (p.holds != q.holds).then(|| format!("claim {id}"))
        })
        .collect();
    let _ = writeln!(
        o,
        "{}
",
        if changed.is_empty() {
            "Quantisation changes no verdict.".to_string()
        } else {
            format!(
                "Quantisation changes the verdict of {}: see the intervals above, against the \
                 paper's controller's in its section.",
                changed.join(", ")
            )
        }
    );
    v
}

/// Claim 1: both controllers converge without collisions.
fn claim1(r: &Results, o: &mut String, fuzzy: ControllerKind, id: &str) -> Verdict {
    let n = r.seeds;
    let count = |scen: &str, c, f: &dyn Fn(&Summary) -> f64| {
        r.values(scen, c, &|s: &Summary| Some(f(s)))
            .iter()
            .sum::<f64>() as u32
    };
    let success = |scen: &str, c| count(scen, c, &|s| if s.success { 1.0 } else { 0.0 });
    let collisions = |scen: &str, c| count(scen, c, &|s| s.collisions as f64);
    let _ = writeln!(
        o,
        "### {id}. Both the exact and the {fuzzy} controller converge without collisions under the paper's noise and a 1 s hold\n"
    );
    for scen in SCENARIOS {
        for c in [C_EXACT, fuzzy] {
            let fin = estimate(&r.values(scen, c, &|s: &Summary| Some(s.mean_final_distance_m)));
            let init = estimate(&r.values(scen, c, &|s: &Summary| Some(s.mean_initial_distance_m)));
            let _ = writeln!(
                o,
                "- `{scen}`, {c}: success in {}/{n} seeds, {} colliding pairs in all, mean final \
                 distance {} m against a bound of {:.3} m (25% of the mean initial {:.3} m)",
                success(scen, c),
                collisions(scen, c),
                fmt_est(&fin),
                0.25 * init.mean,
                init.mean
            );
        }
    }
    let _ = writeln!(o);
    let holds = [C_EXACT, fuzzy]
        .iter()
        .all(|&c| success("multi", c) == n && success("single", c) == n);
    verdict_into(o, Verdict::new(id, holds, ""))
}

/// Claim 2: fuzzy paths are smoother than exact ones (judged on `multi`).
fn claim2(r: &Results, o: &mut String, fuzzy: ControllerKind, id: &str) -> [Verdict; 2] {
    let _ = writeln!(
        o,
        "### {id}. The {fuzzy} controller's paths are smoother than the exact controller's\n\n\
         Per-seed difference {fuzzy} − exact (negative = {fuzzy} smoother), mean [95% CI]:\n"
    );
    let mut judged = None;
    for scen in SCENARIOS {
        let run = [
            r.paired(scen, fuzzy, C_EXACT, &du),
            r.paired(scen, fuzzy, C_EXACT, &turn),
        ];
        let app = [
            r.paired(scen, fuzzy, C_EXACT, &approach_du),
            r.paired(scen, fuzzy, C_EXACT, &approach_turn),
        ];
        let _ = writeln!(
            o,
            "- `{scen}`, whole run: mean |Δu| {} m/s; turn per metre {} rad/m\n- `{scen}`, approach: \
             mean |Δu| {} m/s; turn per metre {} rad/m",
            fmt_interval(&run[0]),
            fmt_interval(&run[1]),
            fmt_interval(&app[0]),
            fmt_interval(&app[1])
        );
        if scen == "multi" {
            judged = Some((run, app));
        }
    }
    let _ = writeln!(
        o,
        "\nJudged on `multi` (the paper's figs. 4–5): both intervals must lie below zero.\n"
    );
    let Some((run, app)) = judged else {
        unreachable!("multi is one of the scenarios")
    };
    smoother(o, id, fuzzy.name(), &run, &app)
}

/// The verdicts of a smoothness claim (whole run, approach): holds where both
/// paired differences' intervals lie below zero.
fn smoother(
    o: &mut String,
    claim: &str,
    who: &str,
    run: &[Estimate; 2],
    app: &[Estimate; 2],
) -> [Verdict; 2] {
    let below = |e: &[Estimate; 2]| e.iter().all(|e| e.high() < 0.0);
    [("whole run", run), ("approach", app)].map(|(part, e)| {
        let v = Verdict::new(
            &format!("{claim}, {part}"),
            below(e),
            format!("{who}: {}", smoothness_reading(e)),
        );
        verdict_into(o, v)
    })
}

/// Claim 3: Kalman paths are smoother than exact ones (on `single`).
fn claim3(r: &Results, o: &mut String) -> [Verdict; 2] {
    let _ = writeln!(
        o,
        "### 3. The Kalman controller is smoother than the exact controller\n"
    );
    let run = [
        r.paired("single", C_KALMAN, C_EXACT, &du),
        r.paired("single", C_KALMAN, C_EXACT, &turn),
    ];
    let app = [
        r.paired("single", C_KALMAN, C_EXACT, &approach_du),
        r.paired("single", C_KALMAN, C_EXACT, &approach_turn),
    ];
    let _ = writeln!(
        o,
        "Per-seed difference kalman − exact on `single` (the paper's figs. 7–8), mean [95% CI]:\n\n\
         - whole run: mean |Δu| {} m/s; turn per metre {} rad/m\n- approach: mean |Δu| {} m/s; \
         turn per metre {} rad/m\n\nBoth intervals must lie below zero.\n",
        fmt_interval(&run[0]),
        fmt_interval(&run[1]),
        fmt_interval(&app[0]),
        fmt_interval(&app[1]),
    );
    smoother(o, "3", "kalman", &run, &app)
}

/// Claim 4: the Kalman controller overshoots, the fuzzy one does not or less.
fn claim4(r: &Results, o: &mut String, fuzzy: ControllerKind, id: &str) -> Verdict {
    let ov_k = estimate(&r.values("single", C_KALMAN, &overshoot));
    let ov_f = estimate(&r.values("single", fuzzy, &overshoot));
    let ov_e = estimate(&r.values("single", C_EXACT, &overshoot));
    let d_fk = r.paired("single", fuzzy, C_KALMAN, &overshoot);
    let _ = writeln!(
        o,
        "### {id}. The Kalman controller overshoots the goal; the {fuzzy} one does not, or less\n\n\
         Overshoot = max over t of (P(t) − g)·d̂₀, d̂₀ the unit vector from P(0) to the goal \
         (positive: P went past the goal along its line of approach). On `single`: kalman {} m, \
         {fuzzy} {} m, exact {} m; per-seed {fuzzy} − kalman {} m. The claim needs the Kalman \
         overshoot's interval above zero and the difference's below zero.\n",
        fmt_est(&ov_k),
        fmt_est(&ov_f),
        fmt_est(&ov_e),
        fmt_interval(&d_fk),
    );
    verdict_into(
        o,
        Verdict::new(id, ov_k.low() > 0.0 && d_fk.high() < 0.0, ""),
    )
}

/// Claim 5: the stability lemma's bound on a constant bearing bias.
fn claim5(r: &Results, o: &mut String) -> Verdict {
    let expected = |b: f64| {
        if b < 90.0 {
            "converges"
        } else if b > 90.0 {
            "diverges"
        } else {
            "boundary"
        }
    };
    let _ = writeln!(
        o,
        "### 5. Stability lemma: a constant bearing bias b converges iff |b| < 90°\n\n\
         Single vehicle, exact controller, no noise, goal bearing biased by b, {SWEEP_DURATION_S} s. \
         Converged: final/initial distance < 0.25; diverged: > 1.\n\n\
         | bias (°) | final / initial distance | expected |\n|---|---|---|"
    );
    for &(b, ratio) in &r.sweep {
        let _ = writeln!(o, "| {b} | {ratio:.4} | {} |", expected(b));
    }
    let _ = writeln!(o);
    let holds = r.sweep.iter().all(|&(b, ratio)| match expected(b) {
        "converges" => ratio < 0.25,
        "diverges" => ratio > 1.0,
        _ => true,
    });
    verdict_into(o, Verdict::new("5", holds, ""))
}
