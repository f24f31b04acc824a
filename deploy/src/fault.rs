//! `scentswarm fault add|clear|list`: change a running world's faults over Zenoh
//! (a get and a put on `swarm/{run}/ctl/faults`). `add` appends one fault to the
//! world's list, starting `--start-s` seconds after the world's current time;
//! `clear` empties the list; `list` prints it.

use anyhow::{Context, bail};
use clap::{Args, Subcommand};
use scentswarm_agent::session::DEFAULT_ENDPOINT;
use scentswarm_common::faults::{Direction, FaultKind, FaultSpec};
use scentswarm_common::keys::{self, RunName};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

/// `scentswarm fault`.
#[derive(Debug, Args)]
pub struct FaultArgs {
    /// What to do.
    #[command(subcommand)]
    pub action: FaultAction,
    /// The run.
    #[arg(long, default_value = "demo", global = true)]
    pub run: RunName,
    /// The router to reach the world through.
    #[arg(long, default_value = DEFAULT_ENDPOINT, global = true)]
    pub connect: String,
    /// A Zenoh client configuration (in a secure run: `DIR/secure/operator.json5`).
    #[arg(long, global = true)]
    pub zenoh_config: Option<PathBuf>,
}

/// `fault` actions.
#[derive(Debug, Subcommand)]
pub enum FaultAction {
    /// Add a fault.
    Add(AddArgs),
    /// Remove every fault.
    Clear,
    /// Print the faults and whether each is in force.
    List,
}

/// One fault, as flags (the fields of a scenario's `[[faults]]`).
#[derive(Debug, Args)]
pub struct AddArgs {
    /// loss, burst, delay, duplicate, corrupt or partition.
    #[arg(long)]
    pub kind: FaultKind,
    /// sense, cmd or both.
    #[arg(long, default_value = "both")]
    pub direction: Direction,
    /// Only these vehicle ids.
    #[arg(long, value_delimiter = ',')]
    pub ids: Option<Vec<u32>>,
    /// Only this share of the vehicles, picked from the seed.
    #[arg(long)]
    pub fraction: Option<f64>,
    /// Seconds from now (simulated) until it starts.
    #[arg(long, default_value_t = 0.0)]
    pub start_s: f64,
    /// How long it lasts, simulated seconds (to the end when absent).
    #[arg(long)]
    pub duration_s: Option<f64>,
    /// loss, duplicate, corrupt: probability per message.
    #[arg(long)]
    pub probability: Option<f64>,
    /// burst: good → bad per message.
    #[arg(long)]
    pub p: Option<f64>,
    /// burst: bad → good per message.
    #[arg(long)]
    pub r: Option<f64>,
    /// burst: loss in the bad state (1).
    #[arg(long)]
    pub loss_bad: Option<f64>,
    /// burst: loss in the good state (0).
    #[arg(long)]
    pub loss_good: Option<f64>,
    /// delay: samples.
    #[arg(long)]
    pub samples: Option<u32>,
    /// delay: extra samples, uniform in 0..=jitter.
    #[arg(long)]
    pub jitter_samples: Option<u32>,
    /// corrupt: bits flipped (1).
    #[arg(long)]
    pub bits: Option<u32>,
}

impl AddArgs {
    fn spec(&self, now_s: f64) -> FaultSpec {
        FaultSpec {
            kind: self.kind,
            direction: self.direction,
            ids: self.ids.clone(),
            fraction: self.fraction,
            start_s: now_s + self.start_s,
            duration_s: self.duration_s,
            probability: self.probability,
            p: self.p,
            r: self.r,
            loss_bad: self.loss_bad,
            loss_good: self.loss_good,
            samples: self.samples,
            jitter_samples: self.jitter_samples,
            bits: self.bits,
        }
    }
}

/// The world's answer to a get on `ctl/faults`: its tick and its faults.
async fn current(
    session: &zenoh::Session,
    run: &RunName,
) -> anyhow::Result<(u64, Vec<serde_json::Value>)> {
    let key = keys::ctl_faults(run);
    let replies = session
        .get(&key)
        .timeout(Duration::from_secs(3))
        .await
        .map_err(|e| anyhow::anyhow!("query {key}: {e}"))?;
    let reply = replies
        .recv_async()
        .await
        .map_err(|_| anyhow::anyhow!("no world answers on {key}: is run '{run}' running?"))?;
    let sample = reply
        .result()
        .map_err(|e| anyhow::anyhow!("{key}: the world answered with an error: {e:?}"))?;
    let v: serde_json::Value =
        serde_json::from_slice(&sample.payload().to_bytes()).context("the world's fault list")?;
    let tick = v["tick"].as_u64().unwrap_or(0);
    let list = v["faults"].as_array().cloned().unwrap_or_default();
    Ok((tick, list))
}

/// The faults as the world listed them, without its bookkeeping fields.
fn specs(list: &[serde_json::Value]) -> anyhow::Result<Vec<FaultSpec>> {
    list.iter()
        .map(|f| {
            let mut f = f.clone();
            if let Some(o) = f.as_object_mut() {
                o.remove("index");
                o.remove("active");
            }
            serde_json::from_value(f).context("a fault the world listed")
        })
        .collect()
}

/// Runs `fault`.
pub fn run(a: &FaultArgs) -> anyhow::Result<ExitCode> {
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(1)
        .enable_all()
        .build()?;
    rt.block_on(async {
        let session = crate::status::open_session(&a.connect, a.zenoh_config.as_deref()).await?;
        let (tick, list) = current(&session, &a.run).await?;
        let put = |faults: Vec<FaultSpec>| {
            let body = serde_json::json!({ "faults": faults }).to_string();
            let key = keys::ctl_faults(&a.run);
            let s = session.clone();
            async move {
                s.put(&key, body)
                    .await
                    .map_err(|e| anyhow::anyhow!("put {key}: {e}"))
            }
        };
        match &a.action {
            FaultAction::List => {
                if list.is_empty() {
                    println!("no faults (tick {tick})");
                }
                for f in &list {
                    println!("{f}");
                }
            }
            FaultAction::Clear => {
                put(Vec::new()).await?;
                println!("cleared {} faults", list.len());
            }
            FaultAction::Add(add) => {
                // The world's sample period is in its state; faults are in seconds.
                let state = crate::status::world_state(&session, &a.run).await?;
                let now = state["t"].as_f64().unwrap_or(0.0);
                let fault = add.spec(now);
                // Ids are checked by the world, which knows them; the rest here.
                if let Err((field, m)) = fault.validate(fault.ids.as_deref().unwrap_or_default()) {
                    bail!("--{}: {m}", field.replace('_', "-"));
                }
                let mut faults = specs(&list)?;
                faults.push(fault);
                let n = faults.len();
                put(faults).await?;
                // The world installs the list at its next sample: check it did.
                for _ in 0..40 {
                    tokio::time::sleep(Duration::from_millis(100)).await;
                    let (_, now_list) = current(&session, &a.run).await?;
                    if now_list.len() == n {
                        println!("added fault {} from t = {now} s", n - 1);
                        let _ = session.close().await;
                        return Ok(ExitCode::SUCCESS);
                    }
                }
                bail!("the world did not take the fault within 4 s (see its log: it names what it refused)");
            }
        }
        let _ = session.close().await;
        Ok(ExitCode::SUCCESS)
    })
}
