//! What the commands show a person: progress bars and a run's summary.

use indicatif::{ProgressBar, ProgressState, ProgressStyle};
use scentswarm_records::RunMetrics;
use scentswarm_records::metrics::Summary;

/// A progress bar over the samples of a run (hidden when stderr is not a terminal).
pub fn progress_bar(total: u64, what: &str) -> ProgressBar {
    let bar = ProgressBar::new(total);
    bar.set_style(
        ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} {rate} eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            // indicatif's own {per_sec} prints four decimals ("8.9033/s").
            .with_key("rate", |s: &ProgressState, w: &mut dyn std::fmt::Write| {
                let _ = write!(w, "{:.1}/s", s.per_sec());
            })
            .progress_chars("=> "),
    );
    bar.set_message(what.to_string());
    bar
}

fn opt(v: Option<f64>, unit: &str) -> String {
    v.map_or_else(|| "—".to_string(), |x| format!("{x:.2} {unit}"))
}

/// A short human-readable summary of a run.
pub fn summary_text(m: &RunMetrics) -> String {
    let s: &Summary = &m.summary;
    format!(
        "vehicles             {}\n\
         simulated            {:.0} s\n\
         distance to goal     {:.2} m mean, {:.2} m max (started at {:.2} m mean)\n\
         within 2 m           {} of {} (mean time {}, all by {})\n\
         min separation       {}\n\
         collisions           {} pairs ({} contacts)\n\
         smoothness           mean |Δu| {:.4} m/s, {:.3} rad turned per metre, path ratio {:.2}\n\
         overshoot            {:.2} m mean, {:.2} m max; RMS after arrival {}\n\
         success              {}\n",
        s.vehicles,
        s.duration_s,
        s.mean_final_distance_m,
        s.max_final_distance_m,
        s.mean_initial_distance_m,
        s.arrived,
        s.vehicles,
        opt(s.mean_time_to_2m_s, "s"),
        opt(s.max_time_to_2m_s, "s"),
        opt(s.min_separation_m, "m"),
        s.collisions,
        s.collision_events,
        s.mean_abs_du_m_s,
        s.turn_per_metre_rad_m,
        s.path_ratio,
        s.mean_overshoot_m,
        s.max_overshoot_m,
        opt(s.mean_rms_after_arrival_m, "m"),
        if s.success { "yes" } else { "no" },
    )
}
