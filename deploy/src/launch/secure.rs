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
use scentswarm_net::session::{credentials_config, reconnect_retry, write_private};
use scentswarm_protocol::access::{Identity, access_control_with_hosts, check_host_name};
use scentswarm_protocol::keys::RunName;
use scentswarm_protocol::ros2::Ros2Args;
use scentswarm_world::scenario_args::{self, ScenarioArgs};
use serde_json::json;
use std::fmt::Write as _;
use std::os::unix::fs::PermissionsExt;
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

    /// The router configuration of host `name` (`NAME.json5`).
    pub fn host_config(&self, name: &RunName) -> PathBuf {
        self.dir.join(format!("{name}.json5"))
    }

    /// The dictionary of host `name`'s router (`NAME-users.txt`: its own
    /// user only), which `NAME.json5` names.
    pub fn host_users(&self, name: &RunName) -> PathBuf {
        self.dir.join(format!("{name}-users.txt"))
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

/// A host of the run (`scentswarm host`): its name and vehicles.
pub type Host = (RunName, Vec<VehicleId>);

/// The router configuration of a host: its credentials on the world's
/// router, and its own dictionary (`users`, the same one user), which its
/// agents and `scentswarm host` present on its router: Zenoh's router
/// authenticates every session it accepts once it has credentials.
fn host_router(name: &RunName, password: &str, users: &Path) -> anyhow::Result<serde_json::Value> {
    Ok(json!({
        "mode": "router",
        "connect": {"retry": reconnect_retry()},
        "scouting": {"multicast": {"enabled": false}},
        "transport": {"auth": {"usrpwd": {
            "user": name.as_str(),
            "password": password,
            "dictionary_file": users.to_str().context("the directory's path is not UTF-8")?,
        }}},
    }))
}

/// Generates every file of a secure run in `dir`: the router listens on
/// `listen`, clients connect to `connect`; each of `hosts` gets its router's
/// configuration (`NAME.json5`: its own credentials and nobody else's).
pub fn write(
    dir: &Path,
    run: &RunName,
    ids: &[VehicleId],
    hosts: &[Host],
    listen: &[String],
    connect: &[String],
    ros2: Option<u32>,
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
        let client = credentials_config(&user, &password, connect);
        write_private(
            &files.client_config(who),
            &serde_json::to_string_pretty(&client)?,
        )?;
    }
    for (name, _) in hosts {
        let pw = password();
        let _ = writeln!(dictionary, "{name}:{pw}");
        write_private(&files.host_users(name), &format!("{name}:{pw}\n"))?;
        write_private(
            &files.host_config(name),
            &serde_json::to_string_pretty(&host_router(name, &pw, &files.host_users(name))?)?,
        )?;
    }
    let dictionary_path = dir.join(DICTIONARY_FILE);
    write_private(&dictionary_path, &dictionary)?;
    let mut access = access_control_with_hosts(run, ids, hosts);
    if let Some(domain) = ros2 {
        scentswarm_protocol::access::add_ros2(&mut access, domain, ids);
    }
    let router = json!({
        "mode": "router",
        "listen": {"endpoints": listen},
        "scouting": {"multicast": {"enabled": false}},
        "transport": {"auth": {"usrpwd": {
            "dictionary_file": dictionary_path.to_str().context("the directory's path is not UTF-8")?,
        }}},
        "access_control": access,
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
    /// A host of a swarm over several machines, NAME=IDS (e.g.
    /// host-a=0-49), repeatable: the world's router lets it carry only
    /// those vehicles' messages, and NAME.json5 is its router's credentials.
    #[arg(long, value_name = "NAME=IDS", value_parser = parse_host)]
    pub host: Vec<Host>,
    /// ROS 2 over rmw_zenoh: the rules also cover the run's ROS 2 topics on this domain.
    #[command(flatten)]
    pub ros2: Ros2Args,
}

/// Parses `NAME=IDS`.
fn parse_host(s: &str) -> Result<Host, String> {
    let (name, ids) = s
        .split_once('=')
        .ok_or_else(|| format!("'{s}': expected NAME=IDS, e.g. host-a=0-49"))?;
    let name: RunName = name.parse().map_err(|e| format!("'{s}': {e}"))?;
    let ids = crate::launch::share::parse_ids(ids).map_err(|e| format!("'{s}': {e}"))?;
    Ok((name, ids.into_iter().map(VehicleId).collect()))
}

/// Refuses hosts whose vehicles are not the run's or are another host's, or
/// whose name is another identity's.
fn check_hosts(hosts: &[Host], ids: &[VehicleId]) -> anyhow::Result<()> {
    let mut owner: std::collections::BTreeMap<VehicleId, &RunName> = Default::default();
    for (name, own) in hosts {
        check_host_name(name, ids).map_err(|e| anyhow::anyhow!("--host {name}: {e}"))?;
        for id in own {
            anyhow::ensure!(
                ids.contains(id),
                "--host {name}: the scenario has no vehicle {id}"
            );
            if let Some(other) = owner.insert(*id, name) {
                anyhow::bail!("--host {name}: vehicle {id} is host {other}'s already");
            }
        }
    }
    Ok(())
}

/// Runs `secure`.
pub fn run(a: &SecureArgs) -> anyhow::Result<ExitCode> {
    let scenario = scenario_args::resolve(&a.scenario)?;
    let ids: Vec<VehicleId> = scenario.vehicles.iter().map(|v| v.id).collect();
    check_hosts(&a.host, &ids)?;
    let files = write(
        &a.out,
        &a.run,
        &ids,
        &a.host,
        &a.listen,
        &a.connect,
        a.ros2.domain(),
    )?;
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
    for (name, _) in &a.host {
        println!(
            "host:   scentswarm host --name {name} --zenoh-config {} --ids ... (its own two files only: this and {})",
            files.host_config(name).display(),
            files.host_users(name).display()
        );
    }
    println!(
        "people: {} (faults) and {} (read only)",
        files.client_config(Identity::Operator).display(),
        files.client_config(Identity::Observer).display()
    );
    Ok(ExitCode::SUCCESS)
}
