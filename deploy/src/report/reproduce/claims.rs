//! The report's text and its verdicts: the metric tables as rows, and one
//! function per claim of the paper that writes its section and returns its
//! verdict as a value, judged as [`crate::report::sequential`] says.

use super::{Results, SCENARIOS, SWEEP_DURATION_S};
use crate::report::sequential::{ALPHA, Method, Outcome, Side, combine, read};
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

/// A difference smaller than these is no difference that matters
/// (docs/model.md §4 says why): mean |Δu| per sample, m/s.
pub(super) const MARGIN_DU_M_S: f64 = 0.0002;
/// Turn per metre, rad/m.
pub(super) const MARGIN_TURN_RAD_M: f64 = 0.002;
/// Overshoot, m.
pub(super) const MARGIN_OVERSHOOT_M: f64 = 0.001;

/// One claim's section of the report and its verdict.
pub(super) struct Section {
    /// The verdict.
    pub verdict: Verdict,
    /// The section's Markdown.
    pub text: String,
}

/// How a report judges its claims: the method, and the name verdicts.json gives it.
#[derive(Debug, Clone, Copy)]
pub(super) struct Judging {
    pub method: Method,
}

impl Judging {
    fn label(self) -> &'static str {
        match self.method {
            Method::Sequential => "sequential",
            Method::Fixed => "fixed",
        }
    }
}

/// One metric a claim is judged on: the per-seed values, the claimed side
/// of zero and the margin inside which a difference does not matter.
struct Test<'a> {
    what: &'a str,
    unit: &'a str,
    values: Vec<f64>,
    side: Side,
    margin: f64,
}

/// Judges `tests` together as one claim (each interval at α/k, so the claim
/// errs with probability at most α): the outcome, each test's interval in
/// words, and the seeds used.
fn judge(j: Judging, tests: &[Test<'_>]) -> (Outcome, Vec<String>, u32) {
    let alpha = ALPHA / tests.len() as f64;
    let mut readings = Vec::new();
    let mut texts = Vec::new();
    let mut seeds = 0;
    for t in tests {
        let e = j.method.interval(&t.values, alpha);
        readings.push(read(&e, t.side, t.margin));
        seeds = seeds.max(e.n as u32);
        texts.push(format!("{} {} {}", t.what, fmt_interval(&e), t.unit));
    }
    (combine(&readings), texts, seeds)
}

/// The sentence that says how a report's intervals are made.
fn interval_words(j: Judging, k: usize) -> String {
    let level = 100.0 * (1.0 - ALPHA / k as f64);
    match j.method {
        Method::Sequential => {
            format!("mean [{level:.1}% confidence sequence, valid over every round of seeds]")
        }
        Method::Fixed => format!("mean [{level:.1}% CI, Student's t]"),
    }
}

/// The whole report, and its verdicts in the order it gives them. Each
/// claim's section is written from `at(claim)`: the results up to the seeds
/// it settled with.
pub(super) fn report_text(
    r: &Results,
    at: &dyn Fn(&str) -> Results,
    j: Judging,
    figures: &[(&str, &str)],
) -> (String, Vec<Verdict>) {
    let mut o = String::new();
    let n = r.seeds;
    let _ = writeln!(o, "# scentswarm: the paper's results reproduced\n");
    let seeds_words = match j.method {
        Method::Sequential => format!(
            "Seeds are run in rounds (seeds 1 to {n} in all here) and added for any claim not yet \
             settled; each verdict says how many seeds it took, and its intervals are confidence \
             sequences, valid however many rounds were looked at (docs/model.md §4)."
        ),
        Method::Fixed => format!(
            "This is a fixed-N report: {n} seeds per scenario and controller (seeds 1 to {n}), \
             chosen beforehand (`--seeds {n}`); a verdict its intervals do not settle is \
             undecided at {n} seeds."
        ),
    };
    let _ = writeln!(
        o,
        "Driessen, Feddema and Kwok (1998), *Decentralized Fuzzy Control of Multiple Nonholonomic \
         Vehicles*. Every run below uses the paper's noise (uniform ±90° on the goal bearing, ±9° on \
         the neighbour bearing, ±0.4 m on the range), a 1 s sample period with a zero-order hold, \
         and the paper's parameters (a = R = 0.58 m, k = 0.1136 m/s, c2 = 10 m³, v_max = 0.45 m/s). \
         {seeds_words} In the tables, ± is the half-width of the 95% confidence interval of the \
         mean over all {n} seeds (Student's t). Comparisons pair runs with the same seed. \
         The tables are also in `results.csv`, the verdicts in `verdicts.json`; seed 1 of each \
         scenario and controller is in `runs/` (`scentswarm view runs/multi-fuzzy`).\n"
    );
    let again = match j.method {
        Method::Sequential => "`scentswarm reproduce --out DIR`".to_string(),
        Method::Fixed => format!("`scentswarm reproduce --seeds {n} --out DIR`"),
    };
    let _ = writeln!(o, "Regenerate with {again}.\n");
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
    let mut sections = vec![claim1(&at("1"), j, C_FUZZY, "1")];
    let mut smoothness = String::new();
    let _ = writeln!(
        smoothness,
        "Smoothness is measured two ways: over the whole run (docs/model.md §4), and over the \
         approach only (the samples before each vehicle first comes within 2 m of the goal). Once \
         there, every controller dithers around the goal under ±90° noise, and that phase fills \
         most of the run, so the whole-run figures mostly measure the dithering. A difference \
         inside ±{MARGIN_DU_M_S} m/s (mean |Δu|), ±{MARGIN_TURN_RAD_M} rad/m (turn per metre) or \
         ±{MARGIN_OVERSHOOT_M} m (overshoot) is no difference that matters.\n"
    );
    for part in [Part::WholeRun, Part::Approach] {
        let id = format!("2, {}", part.name());
        sections.push(claim2(&at(&id), j, C_FUZZY, &id, part));
    }
    for part in [Part::WholeRun, Part::Approach] {
        let id = format!("3, {}", part.name());
        sections.push(claim3(&at(&id), j, &id, part));
    }
    sections.push(claim4(&at("4"), j, C_FUZZY, "4"));
    sections.push(claim5(r, j));
    let mut verdicts = Vec::new();
    for (k, s) in sections.into_iter().enumerate() {
        if k == 1 {
            o.push_str(&smoothness);
        }
        o.push_str(&s.text);
        let _ = writeln!(o, "{}\n", s.verdict.line());
        verdicts.push(s.verdict);
    }
    let paper: Vec<Verdict> = verdicts.clone();
    let quantised = quantised(r, at, j, &mut o, &paper);
    verdicts.extend(quantised);
    let _ = writeln!(o, "## Figures\n");
    for (file, caption) in figures {
        let _ = writeln!(
            o,
            "**{caption}** (`{file}.svg`, `{file}.png`)\n\n![{caption}]({file}.svg)\n"
        );
    }
    (o, verdicts)
}

/// Every claim's verdict on results `r` (without the report's text), by claim id.
pub(super) fn verdicts(r: &Results, j: Judging) -> Vec<Verdict> {
    let mut v = vec![claim1(r, j, C_FUZZY, "1").verdict];
    for part in [Part::WholeRun, Part::Approach] {
        v.push(claim2(r, j, C_FUZZY, &format!("2, {}", part.name()), part).verdict);
        v.push(claim3(r, j, &format!("3, {}", part.name()), part).verdict);
    }
    v.push(claim4(r, j, C_FUZZY, "4").verdict);
    v.push(claim1(r, j, C_FIXED, "1 (fuzzy-fixed)").verdict);
    for part in [Part::WholeRun, Part::Approach] {
        let id = format!("2 (fuzzy-fixed), {}", part.name());
        v.push(claim2(r, j, C_FIXED, &id, part).verdict);
    }
    v.push(claim4(r, j, C_FIXED, "4 (fuzzy-fixed)").verdict);
    v
}

/// Claims 1, 2 and 4 again with `fuzzy-fixed` (the exported 8-bit C, inputs
/// quantised to bytes) in place of `fuzzy`, and whether any verdict changes.
fn quantised(
    r: &Results,
    at: &dyn Fn(&str) -> Results,
    j: Judging,
    o: &mut String,
    paper: &[Verdict],
) -> Vec<Verdict> {
    let _ = writeln!(
        o,
        "## The claims on the 8-bit controller\n\n\
         Claims 1, 2 and 4 again, with `fuzzy-fixed` in place of `fuzzy`: the exported \
         fixed-point C (what a vehicle on a simulated ATmega328P runs, `scentswarm up --avr`), \
         with the bearings quantised to 1.4° and the range to 1/16 m, and wheel speeds in whole \
         mm/s. Per-seed difference fuzzy-fixed − fuzzy on `multi` over all {} seeds, mean [95% \
         CI]: mean |Δu| {} m/s, turn per metre {} rad/m; approach: mean |Δu| {} m/s, turn per \
         metre {} rad/m.\n",
        r.seeds,
        fmt_interval(&r.paired("multi", C_FIXED, C_FUZZY, &du)),
        fmt_interval(&r.paired("multi", C_FIXED, C_FUZZY, &turn)),
        fmt_interval(&r.paired("multi", C_FIXED, C_FUZZY, &approach_du)),
        fmt_interval(&r.paired("multi", C_FIXED, C_FUZZY, &approach_turn)),
    );
    let mut sections = vec![claim1(
        &at("1 (fuzzy-fixed)"),
        j,
        C_FIXED,
        "1 (fuzzy-fixed)",
    )];
    for part in [Part::WholeRun, Part::Approach] {
        let id = format!("2 (fuzzy-fixed), {}", part.name());
        sections.push(claim2(&at(&id), j, C_FIXED, &id, part));
    }
    sections.push(claim4(
        &at("4 (fuzzy-fixed)"),
        j,
        C_FIXED,
        "4 (fuzzy-fixed)",
    ));
    let mut v = Vec::new();
    for s in sections {
        o.push_str(&s.text);
        let _ = writeln!(o, "{}\n", s.verdict.line());
        v.push(s.verdict);
    }
    let changed: Vec<String> = v
        .iter()
        .filter_map(|q| {
            let id = q.claim.replace(" (fuzzy-fixed)", "");
            let p = paper.iter().find(|p| p.claim == id)?;
            (p.outcome != q.outcome).then(|| format!("claim {id}"))
        })
        .collect();
    let _ = writeln!(
        o,
        "{}\n",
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

/// Claim 1: both controllers converge without collisions (in every seed: a
/// claim about each run, which one failing seed contradicts).
fn claim1(r: &Results, j: Judging, fuzzy: ControllerKind, id: &str) -> Section {
    let n = r.seeds;
    let count = |scen: &str, c, f: &dyn Fn(&Summary) -> f64| {
        r.values(scen, c, &|s: &Summary| Some(f(s)))
            .iter()
            .sum::<f64>() as u32
    };
    let success = |scen: &str, c| count(scen, c, &|s| if s.success { 1.0 } else { 0.0 });
    let collisions = |scen: &str, c| count(scen, c, &|s| s.collisions as f64);
    let mut o = String::new();
    let _ = writeln!(
        o,
        "### {id}. Both the exact and the {fuzzy} controller converge without collisions under the paper's noise and a 1 s hold\n\n\
         A claim about every run: it holds while every seed succeeds, and one that fails contradicts it.\n"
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
    let outcome = if holds {
        Outcome::Holds
    } else {
        Outcome::Contradicted
    };
    Section {
        verdict: Verdict::settled(id, outcome, Some(n), j.label(), ""),
        text: o,
    }
}

/// A part of a run that smoothness is measured over.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Part {
    WholeRun,
    Approach,
}

impl Part {
    fn name(self) -> &'static str {
        match self {
            Part::WholeRun => "whole run",
            Part::Approach => "approach",
        }
    }

    /// Its two smoothness metrics: mean |Δu| and turn per metre.
    fn metrics(self) -> [fn(&Summary) -> Option<f64>; 2] {
        match self {
            Part::WholeRun => [du, turn],
            Part::Approach => [approach_du, approach_turn],
        }
    }
}

/// The claim that `who`'s paths are smoother than exact's on `scen` over
/// `part`: both paired differences below zero.
fn smoother(
    r: &Results,
    j: Judging,
    scen: &'static str,
    who: ControllerKind,
    part: Part,
) -> (Outcome, Vec<String>, u32) {
    let [d, t] = part.metrics();
    judge(
        j,
        &[
            Test {
                what: "mean |Δu|",
                unit: "m/s",
                values: r.diffs(scen, who, C_EXACT, &d),
                side: Side::Below,
                margin: MARGIN_DU_M_S,
            },
            Test {
                what: "turn per metre",
                unit: "rad/m",
                values: r.diffs(scen, who, C_EXACT, &t),
                side: Side::Below,
                margin: MARGIN_TURN_RAD_M,
            },
        ],
    )
}

/// Claim 2: fuzzy paths are smoother than exact ones (judged on `multi`).
fn claim2(r: &Results, j: Judging, fuzzy: ControllerKind, id: &str, part: Part) -> Section {
    let mut o = String::new();
    let _ = writeln!(
        o,
        "### {id}. The {fuzzy} controller's paths are smoother than the exact controller's ({})\n\n\
         Per-seed difference {fuzzy} − exact (negative = {fuzzy} smoother), {}:\n",
        part.name(),
        interval_words(j, 2)
    );
    let mut judged = None;
    for scen in SCENARIOS {
        let (outcome, texts, seeds) = smoother(r, j, scen, fuzzy, part);
        let _ = writeln!(o, "- `{scen}`: {}", texts.join("; "));
        if scen == "multi" {
            judged = Some((outcome, texts, seeds));
        }
    }
    let Some((outcome, texts, seeds)) = judged else {
        unreachable!("multi is one of the scenarios")
    };
    let _ = writeln!(
        o,
        "\nJudged on `multi` (the paper's figs. 4–5): both intervals must lie below zero.\n"
    );
    Section {
        verdict: Verdict::settled(
            id,
            outcome,
            Some(seeds),
            j.label(),
            format!("{}: {}", fuzzy.name(), texts.join(", ")),
        ),
        text: o,
    }
}

/// Claim 3: Kalman paths are smoother than exact ones (on `single`).
fn claim3(r: &Results, j: Judging, id: &str, part: Part) -> Section {
    let (outcome, texts, seeds) = smoother(r, j, "single", C_KALMAN, part);
    let mut o = String::new();
    let _ = writeln!(
        o,
        "### {id}. The Kalman controller is smoother than the exact controller ({})\n\n\
         Per-seed difference kalman − exact on `single` (the paper's figs. 7–8), {}: {}. Both \
         intervals must lie below zero.\n",
        part.name(),
        interval_words(j, 2),
        texts.join("; ")
    );
    Section {
        verdict: Verdict::settled(
            id,
            outcome,
            Some(seeds),
            j.label(),
            format!("kalman: {}", texts.join(", ")),
        ),
        text: o,
    }
}

/// Claim 4: the Kalman controller overshoots, the fuzzy one does not or less.
fn claim4(r: &Results, j: Judging, fuzzy: ControllerKind, id: &str) -> Section {
    let ov_k = estimate(&r.values("single", C_KALMAN, &overshoot));
    let ov_f = estimate(&r.values("single", fuzzy, &overshoot));
    let ov_e = estimate(&r.values("single", C_EXACT, &overshoot));
    let (outcome, texts, seeds) = judge(
        j,
        &[
            Test {
                what: "kalman's overshoot",
                unit: "m",
                values: r.values("single", C_KALMAN, &overshoot),
                side: Side::Above,
                margin: MARGIN_OVERSHOOT_M,
            },
            Test {
                what: &format!("{fuzzy} − kalman"),
                unit: "m",
                values: r.diffs("single", fuzzy, C_KALMAN, &overshoot),
                side: Side::Below,
                margin: MARGIN_OVERSHOOT_M,
            },
        ],
    );
    let mut o = String::new();
    let _ = writeln!(
        o,
        "### {id}. The Kalman controller overshoots the goal; the {fuzzy} one does not, or less\n\n\
         Overshoot = max over t of (P(t) − g)·d̂₀, d̂₀ the unit vector from P(0) to the goal \
         (positive: P went past the goal along its line of approach). On `single` (95% CI): \
         kalman {} m, {fuzzy} {} m, exact {} m. Judged, {}: {}. The claim needs the Kalman \
         overshoot above zero and the difference below zero.\n",
        fmt_est(&ov_k),
        fmt_est(&ov_f),
        fmt_est(&ov_e),
        interval_words(j, 2),
        texts.join("; "),
    );
    Section {
        verdict: Verdict::settled(id, outcome, Some(seeds), j.label(), ""),
        text: o,
    }
}

/// Claim 5: the stability lemma's bound on a constant bearing bias (no
/// noise: decided by the sweep, whatever the seeds).
fn claim5(r: &Results, j: Judging) -> Section {
    let expected = |b: f64| {
        if b < 90.0 {
            "converges"
        } else if b > 90.0 {
            "diverges"
        } else {
            "boundary"
        }
    };
    let mut o = String::new();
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
    let outcome = if holds {
        Outcome::Holds
    } else {
        Outcome::Contradicted
    };
    Section {
        verdict: Verdict::settled("5", outcome, None, j.label(), ""),
        text: o,
    }
}
