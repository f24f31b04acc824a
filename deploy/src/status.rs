//! `scentswarm status`: the live state of a run, from the world and every agent.

use anyhow::bail;
use clap::Args;
use scentswarm_agent::session::{self, ClientOptions, DEFAULT_ENDPOINT};
use scentswarm_common::keys::{self, RunName};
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

async fn get_all(session: &zenoh::Session, key: &str) -> anyhow::Result<Vec<serde_json::Value>> {
    let replies = session
        .get(key)
        .timeout(Duration::from_secs(2))
        .await
        .map_err(|e| anyhow::anyhow!("query {key}: {e}"))?;
    let mut out = Vec::new();
    while let Ok(r) = replies.recv_async().await {
        if let Ok(s) = r.result()
            && let Ok(v) = serde_json::from_slice(&s.payload().to_bytes())
        {
            out.push(v);
        }
    }
    Ok(out)
}

/// The client session of a command that asks a running swarm something: at
/// `connect`, with this Zenoh client configuration (credentials) if given,
/// waiting 3 s at most for the router.
pub async fn open_session(
    connect: &str,
    zenoh_config: Option<&std::path::Path>,
) -> anyhow::Result<zenoh::Session> {
    session::open_client(&ClientOptions {
        connect: vec![connect.to_string()],
        config_file: zenoh_config.map(std::path::Path::to_path_buf),
        open_timeout: Some(Duration::from_secs(3)),
    })
    .await
}

/// The world's state, or an error that names the run.
pub async fn world_state(
    session: &zenoh::Session,
    run: &RunName,
) -> anyhow::Result<serde_json::Value> {
    get_all(session, &keys::world_state(run))
        .await?
        .into_iter()
        .next()
        .ok_or_else(|| anyhow::anyhow!("no world answers for run '{run}': is it running?"))
}

fn num(v: &serde_json::Value, digits: usize) -> String {
    v.as_f64().map_or("—".into(), |x| format!("{x:.digits$}"))
}

/// Runs `status`.
pub fn run(a: &StatusArgs) -> anyhow::Result<ExitCode> {
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(1)
        .enable_all()
        .build()?;
    rt.block_on(async {
        let session = open_session(&a.connect, a.zenoh_config.as_deref()).await?;
        let world = get_all(&session, &keys::world_state(&a.run)).await?;
        let mut agents = get_all(&session, &keys::agent_state_all(&a.run)).await?;
        let _ = session.close().await;
        agents.sort_by_key(|v| v["id"].as_u64());
        let Some(w) = world.into_iter().next() else {
            bail!("no world answers on {} (is a run called '{}' up?)", keys::world_state(&a.run), a.run);
        };
        if a.json {
            println!("{}", serde_json::to_string_pretty(&serde_json::json!({ "world": w, "agents": agents }))?);
            return Ok(ExitCode::SUCCESS);
        }
        println!(
            "run {} | scenario {} | {} clock | {} | t {} s (tick {} of {}) | agents alive {}",
            w["run"].as_str().unwrap_or("?"),
            w["scenario"].as_str().unwrap_or("?"),
            w["clock"].as_str().unwrap_or("?"),
            w["phase"].as_str().unwrap_or("?"),
            num(&w["t"], 0),
            w["tick"],
            w["last_tick"],
            w["agents_alive"]
        );
        let m = &w["metrics"];
        println!(
            "mean distance {} m | min separation {} m | collisions {} | lost commands {} | stale stops {}",
            num(&m["mean_final_distance_m"], 2),
            num(&m["min_separation_m"], 2),
            m["collisions"],
            m["lost_commands"],
            m["stale_stops"]
        );
        println!(
            "{:>5} {:>10} {:>9} {:>9} {:>8} {:>8} {:>6} {:>6} {:>9} {:>9} {:>9}",
            "id", "controller", "x_p", "y_p", "u1", "u2", "alive", "stale", "cmd ok", "cmd lost", "agent rej"
        );
        for v in w["vehicles"].as_array().into_iter().flatten() {
            let id = v["id"].as_u64();
            let agent = agents.iter().find(|x| x["id"].as_u64() == id);
            // serde_json's Display ignores widths: format through strings.
            let t = |x: &serde_json::Value| x.to_string();
            println!(
                "{:>5} {:>10} {:>9} {:>9} {:>8} {:>8} {:>6} {:>6} {:>9} {:>9} {:>9}",
                t(&v["id"]),
                agent.and_then(|x| x["controller"].as_str()).unwrap_or("—"),
                num(&v["x_p"], 2),
                num(&v["y_p"], 2),
                num(&v["u1"], 3),
                num(&v["u2"], 3),
                t(&v["alive"]),
                t(&v["stale"]),
                t(&v["link"]["cmd_accepted"]),
                t(&v["link"]["cmd_lost"]),
                agent.map_or("—".to_string(), |x| x["counters"]["rejected"].to_string()),
            );
        }
        Ok(ExitCode::SUCCESS)
    })
}
