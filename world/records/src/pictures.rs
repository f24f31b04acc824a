//! Pictures: one chart description drawn both as SVG and as PNG.
//!
//! PNG text is rendered with the Ubuntu Light font that ships inside the
//! `epaint_default_fonts` crate, so pictures look the same on every machine.

use crate::error::RecordError;
use plotters::coord::Shift;
use plotters::prelude::*;
use scentswarm_model::Point;
use std::path::Path;
use std::sync::OnceLock;

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Mark {
    /// A polyline through the points.
    Line,
    /// A filled dot of this pixel radius at each point.
    Dot(i32),
    /// A cross of this pixel size at each point.
    Cross(i32),
}

/// One series of a chart.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend text (none: not in the legend).
    pub label: Option<String>,
    /// The data.
    pub points: Vec<(f64, f64)>,
    /// Colour.
    pub color: RGBColor,
    /// How it is drawn.
    pub mark: Mark,
}

/// A chart to draw.
#[derive(Clone)]
pub struct Chart {
    /// Title.
    pub title: String,
    /// x axis label.
    pub x_label: String,
    /// y axis label.
    pub y_label: String,
    /// x range.
    pub x_range: (f64, f64),
    /// y range.
    pub y_range: (f64, f64),
    /// Series, drawn in order.
    pub series: Vec<Series>,
    /// Picture size in pixels.
    pub size: (u32, u32),
    /// Where the legend goes.
    pub legend_at: SeriesLabelPosition,
}

impl Chart {
    /// An empty chart.
    pub fn new(title: &str, x_label: &str, y_label: &str) -> Self {
        Self {
            title: title.to_string(),
            x_label: x_label.to_string(),
            y_label: y_label.to_string(),
            x_range: (0.0, 1.0),
            y_range: (0.0, 1.0),
            series: Vec::new(),
            size: (900, 700),
            legend_at: SeriesLabelPosition::UpperRight,
        }
    }

    /// Sets both ranges to cover every point with a margin, keeping one metre the
    /// same length on both axes (for maps of paths).
    pub fn fit_equal_aspect(&mut self, margin: f64) {
        let (mut lo, mut hi) = ((f64::MAX, f64::MAX), (f64::MIN, f64::MIN));
        for (x, y) in self.series.iter().flat_map(|s| s.points.iter()) {
            lo = (lo.0.min(*x), lo.1.min(*y));
            hi = (hi.0.max(*x), hi.1.max(*y));
        }
        if lo.0 > hi.0 {
            (lo, hi) = ((-1.0, -1.0), (1.0, 1.0));
        }
        let (cx, cy) = (0.5 * (lo.0 + hi.0), 0.5 * (lo.1 + hi.1));
        // Plot area is about size minus label areas; keep the data's aspect there.
        let (pw, ph) = (
            f64::from(self.size.0) - 90.0,
            f64::from(self.size.1) - 110.0,
        );
        let half_w = (0.5 * (hi.0 - lo.0) + margin).max(0.5);
        let half_h = (0.5 * (hi.1 - lo.1) + margin).max(0.5);
        let scale = (half_w / pw).max(half_h / ph);
        self.x_range = (cx - scale * pw, cx + scale * pw);
        self.y_range = (cy - scale * ph, cy + scale * ph);
    }

    /// Sets ranges to cover every point, padded by 5%.
    pub fn fit(&mut self) {
        let (mut lo, mut hi) = ((f64::MAX, f64::MAX), (f64::MIN, f64::MIN));
        for (x, y) in self.series.iter().flat_map(|s| s.points.iter()) {
            lo = (lo.0.min(*x), lo.1.min(*y));
            hi = (hi.0.max(*x), hi.1.max(*y));
        }
        let pad = |a: f64, b: f64| {
            let d = ((b - a) * 0.05).max(1e-9);
            (a - d, b + d)
        };
        self.x_range = pad(lo.0, hi.0);
        self.y_range = pad(lo.1, hi.1);
    }
}

fn register_font() {
    static DONE: OnceLock<()> = OnceLock::new();
    DONE.get_or_init(|| {
        // The font is a constant of a crate: it parses, or every picture would be wrong.
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            epaint_default_fonts::UBUNTU_LIGHT,
        );
    });
}

fn draw<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, c: &Chart) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(&c.title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(60)
        .build_cartesian_2d(c.x_range.0..c.x_range.1, c.y_range.0..c.y_range.1)
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc(&c.x_label)
        .y_desc(&c.y_label)
        .label_style(("sans-serif", 14))
        .light_line_style(WHITE.mix(0.0))
        .draw()
        .map_err(e)?;
    let mut legend = false;
    for s in &c.series {
        let color = s.color;
        let anno = match s.mark {
            Mark::Line => chart
                .draw_series(LineSeries::new(
                    s.points.iter().copied(),
                    color.stroke_width(1),
                ))
                .map_err(e)?,
            Mark::Dot(r) => chart
                .draw_series(s.points.iter().map(|p| Circle::new(*p, r, color.filled())))
                .map_err(e)?,
            Mark::Cross(r) => chart
                .draw_series(
                    s.points
                        .iter()
                        .map(|p| Cross::new(*p, r, color.stroke_width(2))),
                )
                .map_err(e)?,
        };
        if let Some(label) = &s.label {
            legend = true;
            let mark = s.mark;
            anno.label(label).legend(move |(x, y)| match mark {
                Mark::Line => PathElement::new(vec![(x, y), (x + 20, y)], color).into_dyn(),
                Mark::Dot(_) => Circle::new((x + 10, y), 4, color.filled()).into_dyn(),
                Mark::Cross(_) => Cross::new((x + 10, y), 4, color.stroke_width(2)).into_dyn(),
            });
        }
    }
    if legend {
        chart
            .configure_series_labels()
            .label_font(("sans-serif", 14))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(c.legend_at.clone())
            .draw()
            .map_err(e)?;
    }
    root.present().map_err(e)?;
    Ok(())
}

/// Draws `chart` into `base.svg` and `base.png`.
pub fn write_chart(base: &Path, chart: &Chart) -> Result<(), RecordError> {
    register_font();
    let svg = base.with_extension("svg");
    draw(SVGBackend::new(&svg, chart.size).into_drawing_area(), chart).map_err(|message| {
        RecordError::Plot {
            path: svg.clone(),
            message,
        }
    })?;
    let png = base.with_extension("png");
    draw(
        BitMapBackend::new(&png, chart.size).into_drawing_area(),
        chart,
    )
    .map_err(|message| RecordError::Plot {
        path: png.clone(),
        message,
    })?;
    Ok(())
}

/// Vehicle paths to draw.
#[derive(Debug, Clone, Copy)]
pub(crate) struct PathSet<'a> {
    /// (vehicle id, P at every sample).
    pub paths: &'a [(u32, Vec<Point>)],
    /// The goal.
    pub goal: Point,
    /// Where discs began to overlap.
    pub collisions: &'a [Point],
    /// How many vehicles the run had (more than `paths` when only a subset is drawn).
    pub total_vehicles: usize,
}

/// The chart of a set of paths: one line per vehicle, start dots, the goal, collisions.
pub(crate) fn paths_chart(title: &str, set: &PathSet<'_>) -> Chart {
    let subset = if set.paths.len() < set.total_vehicles {
        format!(
            " ({} of {} vehicles drawn)",
            set.paths.len(),
            set.total_vehicles
        )
    } else {
        String::new()
    };
    let mut chart = Chart::new(&format!("{title}{subset}"), "x (m)", "y (m)");
    let labelled = set.paths.len() <= 12;
    for (k, (id, path)) in set.paths.iter().enumerate() {
        let c = Palette99::pick(k).to_rgba();
        let color = RGBColor(c.0, c.1, c.2);
        chart.series.push(Series {
            label: labelled.then(|| format!("vehicle {id}")),
            points: path.iter().map(|p| (p.x, p.y)).collect(),
            color,
            mark: Mark::Line,
        });
    }
    chart.series.push(Series {
        label: Some("start".into()),
        points: set
            .paths
            .iter()
            .filter_map(|(_, p)| p.first())
            .map(|p| (p.x, p.y))
            .collect(),
        color: RGBColor(60, 60, 60),
        mark: Mark::Dot(3),
    });
    chart.series.push(Series {
        label: Some("goal".into()),
        points: vec![(set.goal.x, set.goal.y)],
        color: BLACK,
        mark: Mark::Cross(8),
    });
    if !set.collisions.is_empty() {
        chart.series.push(Series {
            label: Some(format!("collision ({})", set.collisions.len())),
            points: set.collisions.iter().map(|p| (p.x, p.y)).collect(),
            color: RED,
            mark: Mark::Cross(6),
        });
    }
    chart.fit_equal_aspect(2.0);
    chart
}

/// Draws paths into `base.svg` and `base.png`; `window` = (centre, half-width) zooms in.
pub(crate) fn paths(
    base: &Path,
    title: &str,
    set: &PathSet<'_>,
    window: Option<(Point, f64)>,
) -> Result<(), RecordError> {
    let mut chart = paths_chart(title, set);
    if let Some((c, half)) = window {
        let aspect = f64::from(chart.size.1 - 110) / f64::from(chart.size.0 - 90);
        chart.x_range = (c.x - half, c.x + half);
        chart.y_range = (c.y - half * aspect, c.y + half * aspect);
    }
    write_chart(base, &chart)
}
