//! `scentswarm reproduce`: the paper's experiments over many seeds, with a
//! report that gives every metric as a mean and 95% confidence interval per
//! controller, a verdict on each of the paper's claims, and the figures.
//!
//! Runs: `single` (1000 s) and `multi` (780 s) for the exact, fuzzy and Kalman
//! controllers under the paper's noise and a 1 s hold, seeds 1..=N. Comparisons
//! between controllers pair runs of the same seed (same start, same noise draws).

use crate::stats::{Estimate, estimate};
use crate::ui::progress_bar;
use anyhow::Context;
use clap::Args;
use plotters::style::RGBColor;
use rayon::prelude::*;
use scentswarm_common::controller::ControllerKind;
use scentswarm_common::controller::fuzzy::{BEARING_TERMS, RANGE_TERMS, Triangle};
use scentswarm_common::noise::NoiseModel;
use scentswarm_common::scenario::{Overrides, Scenario, builtin};
use scentswarm_world::metrics::Summary;
use scentswarm_world::plot::{self, Chart, Mark, Series};
use scentswarm_world::record::{NullRecorder, PathHistory, Recorder};
use scentswarm_world::{RunMetrics, Simulation};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;
use std::path::PathBuf;
use std::process::ExitCode;

/// `scentswarm reproduce`.
#[derive(Debug, Args)]
pub struct ReproduceArgs {
    /// Seeds per scenario and controller.
    #[arg(long, default_value_t = 100, value_parser = clap::value_parser!(u32).range(2..=100_000))]
    pub seeds: u32,
    /// Directory for REPORT.md and the figures.
    #[arg(long)]
    pub out: PathBuf,
}

/// The scenarios of the paper.
const SCENARIOS: [&str; 2] = ["single", "multi"];
/// Bias angles of the stability sweep, degrees.
const BIASES_DEG: [f64; 30] = [
    0.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 70.0, 75.0, 80.0, 82.0, 84.0, 85.0, 86.0, 87.0, 88.0,
    89.0, 90.0, 91.0, 92.0, 93.0, 94.0, 95.0, 96.0, 98.0, 100.0, 105.0, 110.0, 115.0, 120.0,
];
/// Length of each bias-sweep run, seconds.
const SWEEP_DURATION_S: f64 = 20_000.0;

fn scenario(name: &str, controller: ControllerKind, seed: u64) -> anyhow::Result<Scenario> {
    let mut s = match name {
        "single" => builtin::single(),
        _ => builtin::multi(),
    };
    s.apply(&Overrides {
        controller: Some(controller),
        seed: Some(seed),
        ..Overrides::default()
    })?;
    Ok(s)
}

fn run_one(s: &Scenario, keep_paths: bool) -> anyhow::Result<(RunMetrics, Option<PathHistory>)> {
    let mut sim = Simulation::new(s);
    if keep_paths {
        let mut paths = PathHistory::new(usize::MAX);
        let m = sim.run(&mut paths, &mut |_, _| {})?;
        Ok((m, Some(paths)))
    } else {
        let m = sim.run(&mut NullRecorder as &mut dyn Recorder, &mut |_, _| {})?;
        Ok((m, None))
    }
}

/// Results of one scenario and controller, by seed.
type Runs = BTreeMap<u64, Summary>;

struct Results {
    seeds: u32,
    runs: BTreeMap<(&'static str, ControllerKind), Runs>,
    paths: BTreeMap<(&'static str, ControllerKind), PathHistory>,
    sweep: Vec<(f64, f64)>,
}

impl Results {
    fn values(
        &self,
        scen: &str,
        c: ControllerKind,
        f: &dyn Fn(&Summary) -> Option<f64>,
    ) -> Vec<f64> {
        self.runs
            .iter()
            .filter(|((s, k), _)| *s == scen && *k == c)
            .flat_map(|(_, r)| r.values().filter_map(f))
            .collect()
    }

    /// Per-seed differences a − b of a metric, over seeds where both have it.
    fn paired(
        &self,
        scen: &'static str,
        a: ControllerKind,
        b: ControllerKind,
        f: &dyn Fn(&Summary) -> Option<f64>,
    ) -> Estimate {
        let (ra, rb) = (&self.runs[&(scen, a)], &self.runs[&(scen, b)]);
        let diffs: Vec<f64> = ra
            .iter()
            .filter_map(|(seed, sa)| Some(f(sa)? - f(rb.get(seed)?)?))
            .collect();
        estimate(&diffs)
    }
}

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

/// Runs `reproduce`.
pub fn run(a: &ReproduceArgs) -> anyhow::Result<ExitCode> {
    std::fs::create_dir_all(&a.out)
        .with_context(|| format!("cannot create the report directory {}", a.out.display()))?;
    let mut jobs = Vec::new();
    for scen in SCENARIOS {
        for c in ControllerKind::ALL {
            for seed in 1..=u64::from(a.seeds) {
                jobs.push((scen, c, seed));
            }
        }
    }
    let bar = progress_bar((jobs.len() + BIASES_DEG.len()) as u64, "runs");
    let done: Vec<_> = jobs
        .par_iter()
        .map(|&(scen, c, seed)| {
            let s = scenario(scen, c, seed)?;
            let (m, paths) = run_one(&s, seed == 1)?;
            bar.inc(1);
            Ok::<_, anyhow::Error>((scen, c, seed, m.summary, paths))
        })
        .collect::<Result<_, _>>()?;
    let sweep: Vec<(f64, f64)> = BIASES_DEG
        .par_iter()
        .map(|&b| {
            let (m, _) = run_one(&bias_scenario(b)?, false)?;
            bar.inc(1);
            let s = m.summary;
            Ok::<_, anyhow::Error>((b, s.mean_final_distance_m / s.mean_initial_distance_m))
        })
        .collect::<Result<_, _>>()?;
    bar.finish_and_clear();

    let mut results = Results {
        seeds: a.seeds,
        runs: BTreeMap::new(),
        paths: BTreeMap::new(),
        sweep,
    };
    for (scen, c, seed, summary, paths) in done {
        results
            .runs
            .entry((scen, c))
            .or_default()
            .insert(seed, summary);
        if let Some(p) = paths {
            results.paths.insert((scen, c), p);
        }
    }
    let figures = write_figures(&a.out, &results)?;
    let report = report_text(&results, &figures);
    let path = a.out.join("REPORT.md");
    std::fs::write(&path, &report).with_context(|| format!("cannot write {}", path.display()))?;
    println!("{}", verdict_lines(&report));
    println!("report: {}", path.display());
    Ok(ExitCode::SUCCESS)
}

/// The single-vehicle scenario with the exact controller, no noise and a constant goal-bearing bias.
pub fn bias_scenario(bias_deg: f64) -> anyhow::Result<Scenario> {
    let mut s = builtin::single();
    s.apply(&Overrides {
        controller: Some(ControllerKind::Exact),
        noise: Some(NoiseModel {
            goal_bias_deg: bias_deg,
            ..NoiseModel::NONE
        }),
        duration_s: Some(SWEEP_DURATION_S),
        ..Overrides::default()
    })?;
    Ok(s)
}

fn verdict_lines(report: &str) -> String {
    report
        .lines()
        .filter(|l| l.starts_with("**Verdict"))
        .collect::<Vec<_>>()
        .join("\n")
}

// ---------------------------------------------------------------- report text

const C_EXACT: ControllerKind = ControllerKind::Exact;
const C_FUZZY: ControllerKind = ControllerKind::Fuzzy;
const C_KALMAN: ControllerKind = ControllerKind::Kalman;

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

fn verdict(holds: bool) -> &'static str {
    if holds { "holds" } else { "does not hold" }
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

fn report_text(r: &Results, figures: &[(&str, &str)]) -> String {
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
         confidence interval of the mean (Student's t). Comparisons pair runs with the same seed.\n"
    );
    let _ = writeln!(
        o,
        "Regenerate with `scentswarm reproduce --seeds {n} --out DIR`.\n"
    );

    for scen in SCENARIOS {
        let title = if scen == "single" {
            "`single`: one vehicle from C = (−35, −15), θ = 90°, 1000 s (paper figs. 7–8)"
        } else {
            "`multi`: ten vehicles in two rows of five around (−20, −20), 780 s (paper figs. 4–6)"
        };
        let _ = writeln!(o, "## {title}\n");
        let _ = writeln!(o, "| metric | exact | fuzzy | kalman |\n|---|---|---|---|");
        for (name, unit, f) in METRICS {
            let cells: Vec<String> = ControllerKind::ALL
                .iter()
                .map(|&c| fmt_est(&estimate(&r.values(scen, c, &f))))
                .collect();
            let label = if unit.is_empty() {
                name.to_string()
            } else {
                format!("{name} ({unit})")
            };
            let _ = writeln!(
                o,
                "| {label} | {} | {} | {} |",
                cells[0], cells[1], cells[2]
            );
        }
        let _ = writeln!(o);
    }

    let _ = writeln!(o, "## The paper's claims\n");
    // Claim 1.
    let success = |scen: &str, c| {
        r.values(scen, c, &|s: &Summary| {
            Some(if s.success { 1.0 } else { 0.0 })
        })
        .iter()
        .sum::<f64>() as u32
    };
    let collisions = |scen: &str, c| {
        r.values(scen, c, &|s: &Summary| Some(s.collisions as f64))
            .iter()
            .sum::<f64>() as u32
    };
    let ok1 = [C_EXACT, C_FUZZY]
        .iter()
        .all(|&c| success("multi", c) == n && success("single", c) == n);
    let _ = writeln!(
        o,
        "### 1. Both the exact and the fuzzy controller converge without collisions under the paper's noise and a 1 s hold\n"
    );
    for scen in SCENARIOS {
        for c in [C_EXACT, C_FUZZY] {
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
    let _ = writeln!(o, "\n**Verdict (claim 1): {}.**\n", verdict(ok1));

    let _ = writeln!(
        o,
        "Smoothness is measured two ways: over the whole run (the spec's metrics), and over the \
         approach only (the samples before each vehicle first comes within 2 m of the goal). Once \
         there, every controller dithers around the goal under ±90° noise, and that phase fills \
         most of the run, so the whole-run figures mostly measure the dithering.\n"
    );
    // Claim 2.
    let _ = writeln!(
        o,
        "### 2. The fuzzy controller's paths are smoother than the exact controller's\n"
    );
    let _ = writeln!(
        o,
        "Per-seed difference fuzzy − exact (negative = fuzzy smoother), mean [95% CI]:\n"
    );
    let (mut ok2_run, mut ok2_approach) = (true, true);
    let (mut why_run, mut why_approach) = (String::new(), String::new());
    for scen in SCENARIOS {
        let run = [
            r.paired(scen, C_FUZZY, C_EXACT, &du),
            r.paired(scen, C_FUZZY, C_EXACT, &turn),
        ];
        let app = [
            r.paired(scen, C_FUZZY, C_EXACT, &approach_du),
            r.paired(scen, C_FUZZY, C_EXACT, &approach_turn),
        ];
        if scen == "multi" {
            ok2_run = run.iter().all(|e| e.high() < 0.0);
            ok2_approach = app.iter().all(|e| e.high() < 0.0);
            why_run = smoothness_reading(&run);
            why_approach = smoothness_reading(&app);
        }
        let _ = writeln!(
            o,
            "- `{scen}`, whole run: mean |Δu| {} m/s; turn per metre {} rad/m\n- `{scen}`, approach: \
             mean |Δu| {} m/s; turn per metre {} rad/m",
            fmt_interval(&run[0]),
            fmt_interval(&run[1]),
            fmt_interval(&app[0]),
            fmt_interval(&app[1])
        );
    }
    let _ = writeln!(
        o,
        "\nJudged on `multi` (the paper's figs. 4–5): both intervals must lie below zero.\n\n\
         **Verdict (claim 2, whole run): {}** (fuzzy: {why_run}).\n\n\
         **Verdict (claim 2, approach): {}** (fuzzy: {why_approach}).\n",
        verdict(ok2_run),
        verdict(ok2_approach)
    );

    // Claim 3.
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
    let ok3_run = run.iter().all(|e| e.high() < 0.0);
    let ok3_approach = app.iter().all(|e| e.high() < 0.0);
    let _ = writeln!(
        o,
        "Per-seed difference kalman − exact on `single` (the paper's figs. 7–8), mean [95% CI]:\n\n\
         - whole run: mean |Δu| {} m/s; turn per metre {} rad/m\n- approach: mean |Δu| {} m/s; \
         turn per metre {} rad/m\n\nBoth intervals must lie below zero.\n\n\
         **Verdict (claim 3, whole run): {}** (kalman: {}).\n\n\
         **Verdict (claim 3, approach): {}** (kalman: {}).\n",
        fmt_interval(&run[0]),
        fmt_interval(&run[1]),
        fmt_interval(&app[0]),
        fmt_interval(&app[1]),
        verdict(ok3_run),
        smoothness_reading(&run),
        verdict(ok3_approach),
        smoothness_reading(&app)
    );

    // Claim 4.
    let _ = writeln!(
        o,
        "### 4. The Kalman controller overshoots the goal; the fuzzy one does not, or less\n"
    );
    let ov_k = estimate(&r.values("single", C_KALMAN, &overshoot));
    let ov_f = estimate(&r.values("single", C_FUZZY, &overshoot));
    let ov_e = estimate(&r.values("single", C_EXACT, &overshoot));
    let d_fk = r.paired("single", C_FUZZY, C_KALMAN, &overshoot);
    let ok4 = ov_k.low() > 0.0 && d_fk.high() < 0.0;
    let _ = writeln!(
        o,
        "Overshoot = max over t of (P(t) − g)·d̂₀, d̂₀ the unit vector from P(0) to the goal \
         (positive: P went past the goal along its line of approach). On `single`: kalman {} m, \
         fuzzy {} m, exact {} m; per-seed fuzzy − kalman {} m. The claim needs the Kalman \
         overshoot's interval above zero and the difference's below zero.\n\n**Verdict (claim 4): {}.**\n",
        fmt_est(&ov_k),
        fmt_est(&ov_f),
        fmt_est(&ov_e),
        fmt_interval(&d_fk),
        verdict(ok4)
    );

    // Claim 5.
    let _ = writeln!(
        o,
        "### 5. Stability lemma: a constant bearing bias b converges iff |b| < 90°\n"
    );
    let conv = |b: f64, ratio: f64| {
        if b < 90.0 {
            ratio < 0.25
        } else if b > 90.0 {
            ratio > 1.0
        } else {
            true
        }
    };
    let ok5 = r.sweep.iter().all(|&(b, ratio)| conv(b, ratio));
    let _ = writeln!(
        o,
        "Single vehicle, exact controller, no noise, goal bearing biased by b, {SWEEP_DURATION_S} s. \
         Converged: final/initial distance < 0.25; diverged: > 1.\n"
    );
    let _ = writeln!(
        o,
        "| bias (°) | final / initial distance | expected |\n|---|---|---|"
    );
    for &(b, ratio) in &r.sweep {
        let expect = if b < 90.0 {
            "converges"
        } else if b > 90.0 {
            "diverges"
        } else {
            "boundary"
        };
        let _ = writeln!(o, "| {b} | {ratio:.4} | {expect} |");
    }
    let _ = writeln!(o, "\n**Verdict (claim 5): {}.**\n", verdict(ok5));

    let _ = writeln!(o, "## Figures\n");
    for (file, caption) in figures {
        let _ = writeln!(
            o,
            "**{caption}** (`{file}.svg`, `{file}.png`)\n\n![{caption}]({file}.svg)\n"
        );
    }
    o
}

// ---------------------------------------------------------------- figures

const EXACT_RGB: RGBColor = RGBColor(200, 40, 40);
const FUZZY_RGB: RGBColor = RGBColor(30, 90, 200);
const KALMAN_RGB: RGBColor = RGBColor(20, 150, 60);

fn color_of(c: ControllerKind) -> RGBColor {
    match c {
        ControllerKind::Exact => EXACT_RGB,
        ControllerKind::Fuzzy => FUZZY_RGB,
        ControllerKind::Kalman => KALMAN_RGB,
    }
}

/// Paths of several controllers in one chart, one colour per controller.
fn compare_paths(
    title: &str,
    runs: &[(ControllerKind, &PathHistory)],
    window: Option<f64>,
) -> Chart {
    let mut chart = Chart::new(title, "x (m)", "y (m)");
    for (c, hist) in runs {
        for (k, (_, path)) in hist.paths.iter().enumerate() {
            chart.series.push(Series {
                label: (k == 0).then(|| c.to_string()),
                points: path.iter().map(|p| (p.x, p.y)).collect(),
                color: color_of(*c),
                mark: Mark::Line,
            });
        }
    }
    chart.series.push(Series {
        label: Some("goal".into()),
        points: vec![(0.0, 0.0)],
        color: RGBColor(0, 0, 0),
        mark: Mark::Cross(8),
    });
    chart.fit_equal_aspect(2.0);
    if let Some(half) = window {
        let aspect = f64::from(chart.size.1 - 110) / f64::from(chart.size.0 - 90);
        chart.x_range = (-half, half);
        chart.y_range = (-half * aspect, half * aspect);
    }
    chart
}

fn membership_chart(title: &str, x_label: &str, terms: &[Triangle], range: (f64, f64)) -> Chart {
    let palette = [
        EXACT_RGB,
        FUZZY_RGB,
        KALMAN_RGB,
        RGBColor(150, 60, 170),
        RGBColor(230, 140, 20),
    ];
    let mut chart = Chart::new(title, x_label, "membership");
    for (k, t) in terms.iter().enumerate() {
        let points = (0..=600)
            .map(|i| {
                let x = range.0 + (range.1 - range.0) * f64::from(i) / 600.0;
                (x, t.membership(x))
            })
            .collect();
        chart.series.push(Series {
            label: Some(t.name.to_string()),
            points,
            color: palette[k % palette.len()],
            mark: Mark::Line,
        });
    }
    chart.x_range = range;
    chart.y_range = (0.0, 1.15);
    chart
}

fn write_figures(out: &Path, r: &Results) -> anyhow::Result<Vec<(&'static str, &'static str)>> {
    let p = |scen: &'static str, c| {
        r.paths
            .get(&(scen, c))
            .with_context(|| format!("no paths kept for {scen} {c}"))
    };
    let single = [
        (C_EXACT, p("single", C_EXACT)?),
        (C_KALMAN, p("single", C_KALMAN)?),
        (C_FUZZY, p("single", C_FUZZY)?),
    ];
    let mut figs: Vec<(&'static str, &'static str, Chart)> = vec![
        (
            "fig2_membership_range",
            "Fig. 2: membership functions of the neighbour range (input clamped to [1.5, 10] m)",
            membership_chart("Neighbour range r̃", "range (m)", &RANGE_TERMS, (0.0, 12.0)),
        ),
        (
            "fig3_membership_bearing",
            "Fig. 3: membership functions of the goal and neighbour bearings",
            membership_chart(
                "Goal and neighbour bearings φ̃, α̃",
                "bearing (degrees)",
                &BEARING_TERMS,
                (0.0, 360.0),
            ),
        ),
        (
            "fig4_multi_exact",
            "Fig. 4: ten vehicles, exact controller, paper noise, 1 s hold (seed 1)",
            compare_paths(
                "multi, exact controller (seed 1)",
                &[(C_EXACT, p("multi", C_EXACT)?)],
                None,
            ),
        ),
        (
            "fig5_multi_fuzzy",
            "Fig. 5: ten vehicles, fuzzy controller, paper noise, 1 s hold (seed 1)",
            compare_paths(
                "multi, fuzzy controller (seed 1)",
                &[(C_FUZZY, p("multi", C_FUZZY)?)],
                None,
            ),
        ),
        (
            "fig6_multi_closeup",
            "Fig. 6: close-up of figs. 4 and 5 near the goal",
            compare_paths(
                "multi near the goal: exact and fuzzy (seed 1)",
                &[
                    (C_EXACT, p("multi", C_EXACT)?),
                    (C_FUZZY, p("multi", C_FUZZY)?),
                ],
                Some(9.0),
            ),
        ),
        (
            "fig7_8_single",
            "Figs. 7–8: one vehicle, exact, Kalman and fuzzy controllers, paper noise, 1 s hold (seed 1)",
            compare_paths("single: exact, kalman and fuzzy (seed 1)", &single, None),
        ),
        (
            "fig7_8_single_closeup",
            "Figs. 7–8, close-up near the goal",
            compare_paths("single near the goal (seed 1)", &single, Some(6.0)),
        ),
    ];
    let mut sweep = Chart::new(
        "Constant goal-bearing bias: final / initial distance after 20000 s",
        "bias (degrees)",
        "log10(final distance / initial distance)",
    );
    sweep.legend_at = plotters::chart::SeriesLabelPosition::UpperLeft;
    let pts: Vec<(f64, f64)> = r
        .sweep
        .iter()
        .map(|&(b, ratio)| (b, ratio.log10()))
        .collect();
    sweep.series.push(Series {
        label: Some("exact controller, no noise".into()),
        points: pts.clone(),
        color: EXACT_RGB,
        mark: Mark::Line,
    });
    sweep.series.push(Series {
        label: None,
        points: pts,
        color: EXACT_RGB,
        mark: Mark::Dot(3),
    });
    sweep.series.push(Series {
        label: Some("90° (lemma's bound)".into()),
        points: vec![(90.0, -3.5), (90.0, 2.0)],
        color: RGBColor(0, 0, 0),
        mark: Mark::Line,
    });
    sweep.x_range = (0.0, 120.0);
    sweep.y_range = (-3.5, 2.0);
    sweep.series.push(Series {
        label: Some("converged (ratio 0.25)".into()),
        points: vec![(0.0, 0.25f64.log10()), (120.0, 0.25f64.log10())],
        color: RGBColor(150, 150, 150),
        mark: Mark::Line,
    });
    figs.push((
        "bias_sweep",
        "Stability lemma: convergence below 90° of bias, divergence above",
        sweep,
    ));

    for (file, _, chart) in &figs {
        plot::write_chart(&out.join(file), chart)?;
    }
    Ok(figs.into_iter().map(|(f, c, _)| (f, c)).collect())
}
