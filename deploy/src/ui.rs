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

/// Writes `line` to stderr, and never fails: after SIGHUP the terminal may
/// be gone, and a launcher stopping its run must not panic on a message
/// (`eprintln!` does).
pub fn say(line: &str) {
    use std::io::Write;
    let _ = writeln!(std::io::stderr().lock(), "{line}");
}

fn opt(v: Option<f64>, unit: &str) -> String {
    v.map_or_else(|| "—".to_string(), |x| format!("{x:.2} {unit}"))
}

/// How far the vehicles that went past the goal went (the metric itself,
/// docs/model.md §3, is negative for a vehicle that stopped short: a mean
/// over all of them would read as a negative overshoot).
fn overshoot_text(overshoots: &[f64]) -> String {
    let past: Vec<f64> = overshoots.iter().copied().filter(|o| *o > 0.0).collect();
    if past.is_empty() {
        return format!("none went past the goal (0 of {})", overshoots.len());
    }
    let mean = past.iter().sum::<f64>() / past.len() as f64;
    let max = past.iter().copied().fold(0.0, f64::max);
    format!(
        "{mean:.2} m mean, {max:.2} m max, of the {} of {} that went past the goal",
        past.len(),
        overshoots.len()
    )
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
         links                {} samples and {} commands lost, {} stale stops\n\
         smoothness           mean |Δu| {:.4} m/s, {:.3} rad turned per metre, path ratio {:.2}\n\
         overshoot            {}; RMS after arrival {}\n\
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
        s.lost_samples,
        s.lost_commands,
        s.stale_stops,
        s.mean_abs_du_m_s,
        s.turn_per_metre_rad_m,
        s.path_ratio,
        overshoot_text(
            &m.vehicles
                .iter()
                .map(|(_, v)| v.overshoot_m)
                .collect::<Vec<_>>()
        ),
        opt(s.mean_rms_after_arrival_m, "m"),
        if s.success { "yes" } else { "no" },
    )
}

#[cfg(test)]
mod tests {
    use super::overshoot_text;

    #[test]
    fn overshoot_counts_only_the_vehicles_that_went_past_the_goal() {
        assert_eq!(
            overshoot_text(&[-21.6, -3.0]),
            "none went past the goal (0 of 2)"
        );
        assert_eq!(
            overshoot_text(&[-5.0, 0.5, 1.5]),
            "1.00 m mean, 1.50 m max, of the 2 of 3 that went past the goal"
        );
    }
}
