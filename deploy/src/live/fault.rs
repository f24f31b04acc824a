//! `scentswarm fault add|clear|list`: change a running world's faults over Zenoh
//! (a get and a put on `swarm/{run}/ctl/faults`). `add` appends one fault to the
//! world's list, starting `--start-s` seconds after the world's current time;
//! `clear` empties the list; `list` prints it.

use anyhow::bail;
use clap::{Args, Subcommand};
use scentswarm_model::faults::{Direction, FaultFields, FaultKind, FaultSpec};
use scentswarm_net::query::{get_one, open_asking};
use scentswarm_net::session::DEFAULT_ENDPOINT;
use scentswarm_protocol::keys::{self, RunName};
use scentswarm_protocol::{FaultList, FaultProfile, WorldState};
use std::io::Write;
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
    /// The fault, starting `start_s` after `now_s`; the error names the flag.
    fn spec(&self, now_s: f64) -> anyhow::Result<FaultSpec> {
        FaultSpec::try_from(FaultFields {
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
        })
        .map_err(|e| anyhow::anyhow!("--{}: {}", e.field.replace('_', "-"), e.message))
    }
}

const ASK: Duration = Duration::from_secs(3);

/// The world's fault list, or an error that names the run.
pub(crate) async fn current(session: &zenoh::Session, run: &RunName) -> anyhow::Result<FaultList> {
    let key = keys::ctl_faults(run);
    get_one(session, &key, ASK)
        .await?
        .ok_or_else(|| anyhow::anyhow!("no world answers on {key}: is run '{run}' running?"))
}

/// Runs `fault`.
pub fn run(a: &FaultArgs) -> anyhow::Result<ExitCode> {
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(1)
        .enable_all()
        .build()?;
    rt.block_on(async {
        let session = open_asking(&a.connect, a.zenoh_config.as_deref(), ASK).await?;
        let result = act(&session, a).await;
        let _ = session.close().await;
        result
    })
}

/// Puts `faults` as run `run`'s whole fault list (a put on `ctl/faults`).
pub(crate) async fn put(
    session: &zenoh::Session,
    run: &RunName,
    faults: &[FaultSpec],
) -> anyhow::Result<()> {
    let key = keys::ctl_faults(run);
    let body = serde_json::to_vec(&FaultProfile::of(faults))?;
    session
        .put(&key, body)
        .await
        .map_err(|e| anyhow::anyhow!("put {key}: {e}"))
}

/// Empties run `run`'s fault list; returns how many faults it held.
pub(crate) async fn clear(session: &zenoh::Session, run: &RunName) -> anyhow::Result<usize> {
    let list = current(session, run).await?;
    put(session, run, &[]).await?;
    Ok(list.faults.len())
}

/// Appends the fault `make(now)` to run `run`'s list, `now` being the world's
/// simulated time, and waits until the world has installed it. Returns the
/// fault's index and `now`.
pub(crate) async fn add(
    session: &zenoh::Session,
    run: &RunName,
    make: impl FnOnce(f64) -> anyhow::Result<FaultSpec>,
) -> anyhow::Result<(usize, f64)> {
    let list = current(session, run).await?;
    // Faults are in simulated seconds: start from the world's time now.
    let state: WorldState = get_one(session, &keys::world_state(run), ASK)
        .await?
        .ok_or_else(|| anyhow::anyhow!("no world answers for run '{run}': is it running?"))?;
    // Ids are checked by the world, which knows them; the rest here.
    let fault = make(state.t)?;
    let mut faults = list.specs()?;
    faults.push(fault);
    let n = faults.len();
    put(session, run, &faults).await?;
    // The world installs the list at its next sample: check it did.
    for _ in 0..40 {
        tokio::time::sleep(Duration::from_millis(100)).await;
        if current(session, run).await?.faults.len() == n {
            return Ok((n - 1, state.t));
        }
    }
    bail!("the world did not take the fault within 4 s (see its log: it names what it refused)")
}

async fn act(session: &zenoh::Session, a: &FaultArgs) -> anyhow::Result<ExitCode> {
    match &a.action {
        FaultAction::List => {
            let list = current(session, &a.run).await?;
            let mut out = std::io::stdout().lock();
            if list.faults.is_empty() {
                writeln!(out, "no faults (tick {})", list.tick)?;
            }
            for f in &list.faults {
                writeln!(out, "{}", serde_json::to_string(f)?)?;
            }
        }
        FaultAction::Clear => {
            let n = clear(session, &a.run).await?;
            println!("cleared {n} faults");
        }
        FaultAction::Add(add_args) => {
            let (i, now) = add(session, &a.run, |now| add_args.spec(now)).await?;
            println!("added fault {i} from t = {now} s");
        }
    }
    Ok(ExitCode::SUCCESS)
}
