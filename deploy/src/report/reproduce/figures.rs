//! The report's figures: the membership functions (figs. 2–3), the paths of
//! `multi` and `single` per controller (figs. 4–8, seed 1) and the bias sweep.

use super::Results;
use anyhow::Context;
use plotters::style::RGBColor;
use scentswarm_model::controller::ControllerKind;
use scentswarm_model::controller::fuzzy::{BEARING_TERMS, RANGE_TERMS, Triangle};
use scentswarm_records::PathHistory;
use scentswarm_records::pictures::{self, Chart, Mark, Series};
use std::path::Path;

const C_EXACT: ControllerKind = ControllerKind::Exact;
const C_FUZZY: ControllerKind = ControllerKind::Fuzzy;
const C_KALMAN: ControllerKind = ControllerKind::Kalman;

const EXACT_RGB: RGBColor = RGBColor(200, 40, 40);
const FUZZY_RGB: RGBColor = RGBColor(30, 90, 200);
const KALMAN_RGB: RGBColor = RGBColor(20, 150, 60);
const FIXED_RGB: RGBColor = RGBColor(130, 50, 170);

fn color_of(c: ControllerKind) -> RGBColor {
    match c {
        ControllerKind::Exact => EXACT_RGB,
        ControllerKind::Fuzzy => FUZZY_RGB,
        ControllerKind::Kalman => KALMAN_RGB,
        ControllerKind::FuzzyFixed => FIXED_RGB,
        ControllerKind::External => RGBColor(120, 120, 120),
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

pub(super) fn write_figures(
    out: &Path,
    r: &Results,
) -> anyhow::Result<Vec<(&'static str, &'static str)>> {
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
        pictures::write_chart(&out.join(file), chart)?;
    }
    Ok(figs.into_iter().map(|(f, c, _)| (f, c)).collect())
}
