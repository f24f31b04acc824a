//! An agent binary in a few lines: the standard flags ([`AgentArgs`]), the
//! session, Ctrl-C, and one sentence on failure. The `agent` binary is this
//! with the built-in controllers; a user's crate passes its own:
//!
//! ```no_run
//! use scentswarm_agent::{Controller, Measurement, WheelSpeeds};
//!
//! struct Straight;
//! impl Controller for Straight {
//!     fn command(&mut self, _m: &Measurement) -> WheelSpeeds {
//!         WheelSpeeds::new(0.1, 0.1)
//!     }
//! }
//!
//! fn main() -> std::process::ExitCode {
//!     scentswarm_agent::main("rust straight 0.1.0", |_spawn| Ok(Straight))
//! }
//! ```

use crate::node::{self, AgentOptions};
use crate::ros2::{DriveInbox, Ros2Drive, Ros2Options};
use clap::{Args, Parser};
use scentswarm_model::controller::{Controller, ControllerKind};
use scentswarm_model::scenario::VehicleId;
use scentswarm_net::session::{self, ClientOptions};
use scentswarm_net::{runtime, shutdown_signal};
use scentswarm_protocol::keys::RunName;
use scentswarm_protocol::ros2::Ros2Args;
use scentswarm_protocol::spawn::SpawnRecord;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;

/// The flags every agent takes, ours or anyone's that follows PROTOCOL.md
/// (the Python agent takes the same): parsed and rendered here, the one
/// place that spells them.
#[derive(Debug, Clone, PartialEq, Args)]
pub struct AgentArgs {
    /// The run (the `{run}` of every key).
    #[arg(long)]
    pub run: RunName,
    /// The vehicle id.
    #[arg(long)]
    pub id: u32,
    /// A router to connect to (repeatable).
    #[arg(long, default_value = session::DEFAULT_ENDPOINT)]
    pub connect: Vec<String>,
    /// A Zenoh JSON5 configuration file (in a secure run: this agent's credentials).
    #[arg(long)]
    pub zenoh_config: Option<PathBuf>,
    /// How long to wait for the router at start, s (0: for ever). Once connected,
    /// the agent rides out router restarts whatever this is.
    #[arg(long, default_value_t = DEFAULT_CONNECT_TIMEOUT_S, value_parser = clap::value_parser!(u64).range(0..=86_400))]
    pub connect_timeout_s: u64,
    /// ROS 2 over rmw_zenoh (our Rust agents only; the Python agent is no ROS 2 node).
    #[command(flatten)]
    pub ros2: Ros2Args,
}

impl AgentArgs {
    /// Vehicle `id` of run `run` on the router at `connect`, every other flag at its default.
    pub fn new(run: RunName, id: u32, connect: impl Into<String>) -> Self {
        Self {
            run,
            id,
            connect: vec![connect.into()],
            zenoh_config: None,
            connect_timeout_s: DEFAULT_CONNECT_TIMEOUT_S,
            ros2: Ros2Args::default(),
        }
    }

    /// The flags that parse back into these arguments; a wait for the router
    /// and ROS 2 at their defaults are left out (so the same line starts the
    /// Python agent).
    pub fn to_args(&self) -> Vec<String> {
        let mut v = vec![
            "--run".to_string(),
            self.run.to_string(),
            "--id".into(),
            self.id.to_string(),
        ];
        for c in &self.connect {
            v.extend(["--connect".into(), c.clone()]);
        }
        if let Some(f) = &self.zenoh_config {
            v.extend(["--zenoh-config".into(), f.to_string_lossy().into_owned()]);
        }
        if self.connect_timeout_s != DEFAULT_CONNECT_TIMEOUT_S {
            v.extend([
                "--connect-timeout-s".into(),
                self.connect_timeout_s.to_string(),
            ]);
        }
        if self.ros2 != Ros2Args::default() {
            v.extend(self.ros2.to_args());
        }
        v
    }
}

impl AgentArgs {
    /// The command line of the Python agent (`python -m scentswarm_agent`)
    /// for this vehicle with the built-in `controller`: the same flags, its
    /// controller named, the wait for the router left to its default.
    pub fn python_args(&self, controller: ControllerKind) -> Vec<String> {
        let mut v: Vec<String> = ["-m", "scentswarm_agent"].map(String::from).to_vec();
        v.extend(
            Self {
                connect_timeout_s: DEFAULT_CONNECT_TIMEOUT_S,
                ros2: Ros2Args::default(),
                ..self.clone()
            }
            .to_args(),
        );
        v.extend(["--controller".into(), controller.name().into()]);
        v
    }
}

/// How long an agent waits for its router at start by default, s.
pub const DEFAULT_CONNECT_TIMEOUT_S: u64 = 60;

/// The `agent` binary's flags: every agent's, and the chip's.
#[derive(Debug, Clone, PartialEq, Args)]
pub struct BuiltInArgs {
    /// Every agent's flags.
    #[command(flatten)]
    pub agent: AgentArgs,
    /// Run the controller on a simulated ATmega328P: this firmware (ELF, from
    /// `scentswarm export --format avr-firmware`) under simavr. The vehicle's
    /// controller in the scenario must be fuzzy-fixed (`scentswarm up --avr IDS`
    /// sets it).
    #[arg(long, id = "firmware", value_name = "FIRMWARE.elf")]
    pub avr: Option<PathBuf>,
    /// The chip simulator (default: scentswarm-simavr beside the firmware).
    #[arg(long, value_name = "PATH", requires = "firmware")]
    pub simavr: Option<PathBuf>,
    /// Leave the vehicle to whatever ROS 2 node publishes
    /// /vehicle_{id}/cmd_vel (geometry_msgs/msg/Twist): each Sense is
    /// published on /vehicle_{id}/sense and answered with the Twist that
    /// comes back.
    #[arg(long, conflicts_with = "firmware")]
    pub ros2_drive: bool,
    /// With --ros2-drive: how long to wait for each Sense's Twist, ms, before
    /// holding the last one.
    #[arg(long, default_value_t = DEFAULT_ROS2_WAIT_MS, requires = "ros2_drive",
          value_parser = clap::value_parser!(u64).range(1..=60_000))]
    pub ros2_wait_ms: u64,
    /// With --ros2-drive: samples the last Twist is held when none comes,
    /// before the vehicle stops (the scenario's failsafe default).
    #[arg(long, default_value_t = DEFAULT_ROS2_HOLD_SAMPLES, requires = "ros2_drive",
          value_parser = clap::value_parser!(u32).range(0..=1000))]
    pub ros2_hold_samples: u32,
}

/// `--ros2-wait-ms`'s default.
pub const DEFAULT_ROS2_WAIT_MS: u64 = 250;
/// `--ros2-hold-samples`' default.
pub const DEFAULT_ROS2_HOLD_SAMPLES: u32 = 3;

impl BuiltInArgs {
    /// `agent` with the built-in controller: no chip, not driven by ROS 2.
    pub fn new(agent: AgentArgs) -> Self {
        Self {
            agent,
            avr: None,
            simavr: None,
            ros2_drive: false,
            ros2_wait_ms: DEFAULT_ROS2_WAIT_MS,
            ros2_hold_samples: DEFAULT_ROS2_HOLD_SAMPLES,
        }
    }

    /// The flags that parse back into these arguments.
    pub fn to_args(&self) -> Vec<String> {
        let mut v = self.agent.to_args();
        if let Some(f) = &self.avr {
            v.extend(["--avr".into(), f.to_string_lossy().into_owned()]);
        }
        if let Some(f) = &self.simavr {
            v.extend(["--simavr".into(), f.to_string_lossy().into_owned()]);
        }
        if self.ros2_drive {
            v.extend([
                "--ros2-drive".into(),
                "--ros2-wait-ms".into(),
                self.ros2_wait_ms.to_string(),
                "--ros2-hold-samples".into(),
                self.ros2_hold_samples.to_string(),
            ]);
        }
        v
    }
}

/// The `agent` binary: one vehicle with a built-in controller.
#[derive(Debug, Parser)]
#[command(name = "agent", version)]
pub struct BuiltInCommand {
    /// Its flags.
    #[command(flatten)]
    pub args: BuiltInArgs,
}

#[derive(Debug, Parser)]
#[command(about = "One vehicle of a scentswarm run, with a controller of its own")]
struct UserArgs {
    #[command(flatten)]
    agent: AgentArgs,
}

/// What the agent does once its session is open.
pub enum Mode<F> {
    /// Drive the vehicle with the controller `F` builds from the spawn record.
    Drive(F),
    /// Benchmark only: echo every Sense back, with no model.
    Echo,
}

/// Runs an agent with these flags until Ctrl-C (SIGINT or SIGTERM) or an error.
pub fn run<C: Controller>(
    args: &AgentArgs,
    implementation: &str,
    mode: Mode<impl FnOnce(&SpawnRecord) -> anyhow::Result<C>>,
) -> anyhow::Result<()> {
    run_with(args, implementation, mode, None)
}

/// [`run`], driven by a ROS 2 node through `drive` if given.
fn run_with<C: Controller>(
    args: &AgentArgs,
    implementation: &str,
    mode: Mode<impl FnOnce(&SpawnRecord) -> anyhow::Result<C>>,
    inbox: Option<Arc<DriveInbox>>,
) -> anyhow::Result<()> {
    anyhow::ensure!(
        inbox.is_none() || args.ros2.ros2,
        "--ros2-drive needs the agent to be a ROS 2 node: drop --ros2 off"
    );
    runtime::check_zenoh_runtime_env()?;
    let opts = ClientOptions {
        connect: args.connect.clone(),
        config_file: args.zenoh_config.clone(),
        open_timeout: (args.connect_timeout_s > 0)
            .then(|| std::time::Duration::from_secs(args.connect_timeout_s)),
    };
    let o = AgentOptions {
        run: args.run.clone(),
        id: VehicleId(args.id),
        implementation: implementation.to_string(),
        ros2: args.ros2.domain().map(|domain| Ros2Options {
            domain,
            drive: inbox,
        }),
    };
    // On Zenoh's own runtime: the agent's two threads are this one and Zenoh's worker.
    runtime::block_on_zenoh(async {
        match mode {
            Mode::Drive(make) => node::run(o, &opts, shutdown_signal(), make).await,
            Mode::Echo => {
                let session = session::open_client(&opts).await?;
                let r = node::echo(o, session.clone(), shutdown_signal()).await;
                let _ = session.close().await;
                r
            }
        }
    })
}

/// Runs the `agent` binary with these flags: the built-in controller the
/// spawn record names, or (`--avr`) the fixed-point fuzzy controller on a
/// simulated chip, whose reply packets `corrupt` (N, byte, bit) spoils from
/// the N-th Sense on (for tests of the serial link; `None` in the binary).
pub fn run_built_in(args: &BuiltInArgs, corrupt: Option<(u64, u8, u8)>) -> anyhow::Result<()> {
    use crate::chip::{ChipController, ChipOptions};
    if args.ros2_drive {
        let inbox = Arc::new(DriveInbox::default());
        let (wait, hold) = (
            std::time::Duration::from_millis(args.ros2_wait_ms),
            args.ros2_hold_samples,
        );
        let controller = Ros2Drive::new(Arc::clone(&inbox), wait, hold);
        let implementation = format!(
            "ros2 /vehicle_{}/cmd_vel via {}",
            args.agent.id,
            node::built_in_implementation()
        );
        return run_with(
            &args.agent,
            &implementation,
            Mode::Drive(move |_: &SpawnRecord| Ok(controller)),
            Some(inbox),
        );
    }
    let Some(firmware) = &args.avr else {
        return run(
            &args.agent,
            &node::built_in_implementation(),
            Mode::Drive(node::built_in),
        );
    };
    let o = ChipOptions {
        firmware: firmware.clone(),
        simulator: args.simavr.clone(),
    };
    let implementation = format!(
        "avr atmega328p {} via {}",
        firmware.display(),
        node::built_in_implementation()
    );
    run(
        &args.agent,
        &implementation,
        Mode::Drive(move |spawn: &_| ChipController::start(&o, spawn, corrupt)),
    )
}

/// The whole `main` of a user's agent binary: parses [`AgentArgs`], drives the
/// vehicle with the controller `make` builds from the spawn record, reports as
/// `implementation` (language, program, version) in its state, and exits
/// non-zero with one sentence if anything fails.
pub fn main<C: Controller>(
    implementation: &str,
    make: impl FnOnce(&SpawnRecord) -> anyhow::Result<C>,
) -> ExitCode {
    let args = UserArgs::parse();
    scentswarm_net::logging::init("warn,scentswarm_agent=info");
    match run(&args.agent, implementation, Mode::Drive(make)) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("agent {}: {e:#}", args.agent.id);
            ExitCode::FAILURE
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rendered_flags_parse_back_to_the_same_arguments() {
        let parse = |v: Vec<String>| {
            BuiltInCommand::try_parse_from(std::iter::once("agent".to_string()).chain(v))
                .unwrap_or_else(|e| panic!("{e}"))
                .args
        };
        let plain = BuiltInArgs::new(AgentArgs::new(
            "r".parse().expect("name"),
            3,
            "tcp/127.0.0.1:7447",
        ));
        let mut driven = plain.clone();
        driven.ros2_drive = true;
        driven.ros2_wait_ms = 40;
        driven.agent.ros2.ros2_domain = 9;
        let mut all = plain.clone();
        all.agent.connect.push("udp/127.0.0.1:9".into());
        all.agent.zenoh_config = Some("agent-3.json5".into());
        all.agent.connect_timeout_s = 0;
        all.avr = Some("fw dir/firmware.elf".into());
        all.simavr = Some("sim".into());
        all.agent.ros2.ros2 = false;
        for a in [plain, all, driven] {
            assert_eq!(parse(a.to_args()), a);
        }
    }
}
