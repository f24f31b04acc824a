//! Credentials and access control for a secure run: one user name and random
//! password per identity (world, each agent, operator, observer), a router
//! configuration with Zenoh's user/password authentication and access-control
//! rules ([`scentswarm_protocol::access`]), and one Zenoh client configuration per
//! identity. Files holding a password are written with mode 0600 in a 0700
//! directory; no password is ever printed or logged.
//!
//! `scentswarm up --secure` writes them into `DIR/secure/`; `scentswarm secure`
//! writes them anywhere, for routers and machines set up by hand
//! (`deploy/secure/README.md`).

use anyhow::Context;
use clap::Args;
use rand::RngExt;
use scentswarm_model::scenario::VehicleId;
use scentswarm_protocol::access::{Identity, access_control};
use scentswarm_protocol::keys::RunName;
use scentswarm_world::scenario_args::{self, ScenarioArgs};
use serde_json::json;
use std::fmt::Write as _;
use std::io::Write as _;
use std::os::unix::fs::{OpenOptionsExt, PermissionsExt};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// File of `user:password` lines the router checks clients against.
pub const DICTIONARY_FILE: &str = "users.txt";
/// The router's configuration (authentication and access control).
pub const ROUTER_CONFIG_FILE: &str = "router.json5";

/// Where a secure run's files are.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SecureFiles {
    /// The directory (mode 0700).
    pub dir: PathBuf,
}

impl SecureFiles {
    /// The router's configuration.
    pub fn router_config(&self) -> PathBuf {
        self.dir.join(ROUTER_CONFIG_FILE)
    }

    /// The client configuration of one identity (`world.json5`, `agent-3.json5`, ...).
    pub fn client_config(&self, who: Identity) -> PathBuf {
        self.dir.join(format!("{}.json5", who.user()))
    }
}

/// 128 random bits from the operating system's generator, as hex.
fn password() -> String {
    let bytes: [u8; 16] = rand::rng().random();
    bytes.iter().fold(String::new(), |mut s, b| {
        let _ = write!(s, "{b:02x}");
        s
    })
}

/// Writes `text` to `path` readable and writable by the owner only, whatever
/// the file's mode was before.
pub fn write_private(path: &Path, text: &str) -> anyhow::Result<()> {
    let mut f = std::fs::OpenOptions::new()
        .write(true)
        .create(true)
        .truncate(true)
        .mode(0o600)
        .open(path)
        .with_context(|| format!("cannot write {}", path.display()))?;
    f.set_permissions(std::fs::Permissions::from_mode(0o600))
        .with_context(|| format!("cannot make {} private", path.display()))?;
    f.write_all(text.as_bytes())
        .with_context(|| format!("cannot write {}", path.display()))
}

/// Generates every file of a secure run in `dir`: the router listens on
/// `listen`, clients connect to `connect`.
pub fn write(
    dir: &Path,
    run: &RunName,
    ids: &[VehicleId],
    listen: &[String],
    connect: &[String],
) -> anyhow::Result<SecureFiles> {
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create the directory {}", dir.display()))?;
    std::fs::set_permissions(dir, std::fs::Permissions::from_mode(0o700))
        .with_context(|| format!("cannot make {} private", dir.display()))?;
    let dir = dir
        .canonicalize()
        .with_context(|| format!("cannot resolve {}", dir.display()))?;
    let files = SecureFiles { dir: dir.clone() };

    let mut dictionary = String::new();
    for who in Identity::all(ids) {
        let (user, password) = (who.user(), password());
        let _ = writeln!(dictionary, "{user}:{password}");
        let client = json!({
            "mode": "client",
            "connect": {
                "endpoints": connect,
                "retry": {"period_init_ms": 500, "period_max_ms": 1000, "period_increase_factor": 2},
            },
            "scouting": {"multicast": {"enabled": false}},
            "transport": {"auth": {"usrpwd": {"user": user, "password": password}}},
        });
        write_private(
            &files.client_config(who),
            &serde_json::to_string_pretty(&client)?,
        )?;
    }
    let dictionary_path = dir.join(DICTIONARY_FILE);
    write_private(&dictionary_path, &dictionary)?;
    let router = json!({
        "mode": "router",
        "listen": {"endpoints": listen},
        "scouting": {"multicast": {"enabled": false}},
        "transport": {"auth": {"usrpwd": {
            "dictionary_file": dictionary_path.to_str().context("the directory's path is not UTF-8")?,
        }}},
        "access_control": access_control(run, ids),
    });
    write_private(
        &files.router_config(),
        &serde_json::to_string_pretty(&router)?,
    )?;
    Ok(files)
}

/// `scentswarm secure`.
#[derive(Debug, Args)]
pub struct SecureArgs {
    /// The scenario whose vehicles get an identity each.
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Run name: the `{run}` the rules cover.
    #[arg(long, default_value = "demo")]
    pub run: RunName,
    /// Endpoint the router listens on (repeatable).
    #[arg(long, default_value = "tcp/0.0.0.0:7447")]
    pub listen: Vec<String>,
    /// Endpoint the clients connect to (repeatable), e.g. tcp/192.0.2.10:7447.
    #[arg(long, required = true)]
    pub connect: Vec<String>,
    /// Directory to write (created with mode 0700).
    #[arg(long)]
    pub out: PathBuf,
}

/// Runs `secure`.
pub fn run(a: &SecureArgs) -> anyhow::Result<ExitCode> {
    let scenario = scenario_args::resolve(&a.scenario)?;
    let ids: Vec<VehicleId> = scenario.vehicles.iter().map(|v| v.id).collect();
    let files = write(&a.out, &a.run, &ids, &a.listen, &a.connect)?;
    println!(
        "router: {} (zenohd -c FILE, or scentswarm router --zenoh-config FILE)",
        files.router_config().display()
    );
    println!(
        "world:  world --connect ... --zenoh-config {}",
        files.client_config(Identity::World).display()
    );
    println!(
        "agents: agent --id N --zenoh-config {}",
        files.dir.join("agent-N.json5").display()
    );
    println!(
        "people: {} (faults) and {} (read only)",
        files.client_config(Identity::Operator).display(),
        files.client_config(Identity::Observer).display()
    );
    Ok(ExitCode::SUCCESS)
}
