//! `scentswarm status`: the live state of a run, from the world and every agent.

use anyhow::bail;
use clap::Args;
use scentswarm_net::query::{get_json, get_one, open_asking};
use scentswarm_net::session::DEFAULT_ENDPOINT;
use scentswarm_protocol::keys::{self, RunName};
use scentswarm_protocol::{AgentState, WorldState};
use std::io::{self, Write};
use std::process::ExitCode;
use std::time::Duration;

/// `scentswarm status`.
#[derive(Debug, Args)]
pub struct StatusArgs {
    /// The run.
    #[arg(long, default_value = "demo")]
    pub run: RunName,
    /// The router to ask.
    #[arg(long, default_value = DEFAULT_ENDPOINT)]
    pub connect: String,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
    /// A Zenoh client configuration (in a secure run: `DIR/secure/observer.json5`).
    #[arg(long)]
    pub zenoh_config: Option<std::path::PathBuf>,
}

/// How long a question to the swarm may take.
pub const ASK: Duration = Duration::from_secs(3);

/// The world's state, or an error that names the run.
pub async fn world_state(session: &zenoh::Session, run: &RunName) -> anyhow::Result<WorldState> {
    get_one(session, &keys::world_state(run), ASK)
        .await?
        .ok_or_else(|| {
            anyhow::anyhow!(
                "no world answers on {} (is a run called '{run}' up?)",
                keys::world_state(run)
            )
        })
}

fn num(v: Option<f64>, digits: usize) -> String {
    v.map_or("—".into(), |x| format!("{x:.digits$}"))
}

fn print_table(out: &mut impl Write, w: &WorldState, agents: &[AgentState]) -> io::Result<()> {
    writeln!(
        out,
        "run {} | scenario {} | {} clock | {} | t {:.0} s (tick {} of {}) | agents alive {}",
        w.run,
        w.scenario,
        w.clock.name(),
        w.phase.name(),
        w.t,
        w.tick,
        w.last_tick,
        w.agents_alive
    )?;
    let m = &w.metrics;
    writeln!(
        out,
        "mean distance {:.2} m | min separation {} m | collisions {} | lost commands {} | stale stops {}",
        m.mean_final_distance_m,
        num(m.min_separation_m, 2),
        m.collisions,
        m.lost_commands,
        m.stale_stops
    )?;
    writeln!(
        out,
        "{:>5} {:>11} {:>9} {:>9} {:>8} {:>8} {:>6} {:>6} {:>9} {:>9} {:>9} {:>12}  implementation",
        "id",
        "controller",
        "x_p",
        "y_p",
        "u1",
        "u2",
        "alive",
        "stale",
        "cmd ok",
        "cmd lost",
        "agent rej",
        "host",
    )?;
    for v in &w.vehicles {
        let agent = agents.iter().find(|x| x.id == v.pose.id);
        writeln!(
            out,
            "{:>5} {:>11} {:>9.2} {:>9.2} {:>8.3} {:>8.3} {:>6} {:>6} {:>9} {:>9} {:>9} {:>12}  {}{}",
            v.pose.id,
            agent.map_or("—", |x| x.controller.name()),
            v.pose.x_p,
            v.pose.y_p,
            v.u1,
            v.u2,
            v.alive,
            v.stale,
            v.link.cmd_accepted,
            v.link.cmd_lost,
            agent.map_or("—".to_string(), |x| x.counters.rejected.to_string()),
            agent.map_or("—", |x| if x.host.is_empty() { "—" } else { &x.host }),
            agent.map_or("—", |x| match x.implementation.as_str() {
                "" => "(not reported)",
                i => i,
            }),
            agent.and_then(|x| x.chip.as_ref()).map_or(String::new(), |c| format!(
                " [chip: {} answers, {} frame errors, {} timeouts, {}–{} cycles a call, {:.0} µs on the serial link]",
                c.answers, c.frame_errors, c.timeouts, c.cycles_min, c.cycles_max, c.uart_us_last
            )),
        )?;
    }
    Ok(())
}

/// Runs `status`.
pub fn run(a: &StatusArgs) -> anyhow::Result<ExitCode> {
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(1)
        .enable_all()
        .build()?;
    rt.block_on(async {
        let session = open_asking(&a.connect, a.zenoh_config.as_deref(), ASK).await?;
        let world: Option<WorldState> = get_one(&session, &keys::world_state(&a.run), ASK).await?;
        let mut agents: Vec<AgentState> = get_json(&session, &keys::agent_state_all(&a.run), ASK)
            .await?
            .into_iter()
            .map(|(_, v)| v)
            .collect();
        let _ = session.close().await;
        agents.sort_by_key(|v| v.id);
        let Some(w) = world else {
            bail!(
                "no world answers on {} (is a run called '{}' up?)",
                keys::world_state(&a.run),
                a.run
            );
        };
        let mut out = io::stdout().lock();
        if a.json {
            let json = serde_json::json!({ "world": w, "agents": agents });
            writeln!(out, "{}", serde_json::to_string_pretty(&json)?)?;
        } else {
            print_table(&mut out, &w, &agents)?;
        }
        Ok(ExitCode::SUCCESS)
    })
}
