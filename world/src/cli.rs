//! The `world` binary's command line, in one place: [`WorldArgs`] parses the
//! flags (the binary's `main`) and renders them ([`WorldArgs::to_args`]: `up`,
//! the benches and anything else that starts a world), so a flag is spelled
//! once and a launcher cannot drift from the parser.

use crate::node::Clock;
use crate::scenario_args::{ScenarioArgs, value_name};
use clap::{Args, Parser};
use scentswarm_net::session::DEFAULT_ENDPOINT;
use scentswarm_protocol::ClockKind;
use scentswarm_protocol::keys::RunName;
use scentswarm_protocol::ros2::Ros2Args;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::time::Duration;

/// The world of a scentswarm run: publishes every vehicle's Sense, applies the Cmds.
#[derive(Debug, Parser)]
#[command(name = "world", version)]
pub struct WorldCommand {
    /// Its flags.
    #[command(flatten)]
    pub args: WorldArgs,
}

/// The world's flags.
#[derive(Debug, Clone, PartialEq, Args)]
pub struct WorldArgs {
    /// The scenario.
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Run name: the `{run}` of every key.
    #[arg(long, default_value = "demo")]
    pub run: RunName,
    /// Run directory to write.
    #[arg(long, required_unless_present = "resume")]
    pub out: Option<PathBuf>,
    /// Go on with the killed run of this run directory from its checkpoint (the
    /// scenario, run name and records come from there).
    #[arg(long, conflicts_with = "out")]
    pub resume: Option<PathBuf>,
    /// With --out: if that directory holds the checkpoint of a run that has
    /// not finished, go on with it (as --resume DIR would) instead of starting
    /// afresh. For a world that something else starts again with the same
    /// flags after a crash: Docker's restart policy, systemd.
    #[arg(long, requires = "out")]
    pub or_resume: bool,
    /// Clock.
    #[arg(long, value_enum, default_value_t = ClockKind::Lockstep)]
    pub clock: ClockKind,
    /// Speed factor of the realtime clock (simulated seconds per second).
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    pub speed: f64,
    /// Longest wait for one lockstep tick's answers, ms.
    #[arg(long, default_value_t = 2000, value_parser = clap::value_parser!(u64).range(1..=600_000))]
    pub deadline_ms: u64,
    /// How long to wait for every agent before the first sample, s.
    #[arg(long, default_value_t = 60, value_parser = clap::value_parser!(u64).range(0..=86_400))]
    pub join_timeout_s: u64,
    /// Endpoints the embedded router listens on.
    #[arg(long, default_value = DEFAULT_ENDPOINT)]
    pub listen: Vec<String>,
    /// Join these routers as a client instead of being the router.
    #[arg(long)]
    pub connect: Vec<String>,
    /// A Zenoh JSON5 configuration file: the embedded router's, or the world's
    /// own client configuration with --connect.
    #[arg(long)]
    pub zenoh_config: Option<PathBuf>,
    /// The Zenoh client configuration of the world's own session on its embedded
    /// router (in a secure run: its credentials).
    #[arg(long)]
    pub session_config: Option<PathBuf>,
    /// Serve Zenoh's REST API on this address (embedded router only), e.g. 127.0.0.1:8000.
    #[arg(long)]
    pub rest: Option<SocketAddr>,
    /// ROS 2 over rmw_zenoh.
    #[command(flatten)]
    pub ros2: Ros2Args,
}

impl WorldArgs {
    /// A fresh run of `scenario` named `run`, written to `out`, with every
    /// other flag at its default.
    pub fn fresh(scenario: ScenarioArgs, run: RunName, out: PathBuf) -> Self {
        Self {
            scenario,
            run,
            out: Some(out),
            resume: None,
            or_resume: false,
            clock: ClockKind::Lockstep,
            speed: 1.0,
            deadline_ms: 2000,
            join_timeout_s: 60,
            listen: vec![DEFAULT_ENDPOINT.to_string()],
            connect: Vec::new(),
            zenoh_config: None,
            session_config: None,
            rest: None,
            ros2: Ros2Args::default(),
        }
    }

    /// These flags going on with the killed run in their run directory
    /// (`--resume DIR`: the scenario, run name and records come from there).
    pub fn resumed(&self) -> Self {
        Self {
            out: None,
            resume: self.out.clone().or_else(|| self.resume.clone()),
            or_resume: false,
            ..self.clone()
        }
    }

    /// The flags that parse back into these arguments. A resumed run gives
    /// no scenario flags: they come from its checkpoint.
    pub fn to_args(&self) -> Vec<String> {
        let path = |p: &PathBuf| p.to_string_lossy().into_owned();
        let mut v = Vec::new();
        match &self.resume {
            Some(dir) => v.extend(["--resume".into(), path(dir)]),
            None => v.extend(self.scenario.to_args()),
        }
        v.extend(["--run".into(), self.run.to_string()]);
        if let Some(out) = &self.out {
            v.extend(["--out".into(), path(out)]);
        }
        if self.or_resume {
            v.push("--or-resume".into());
        }
        v.extend([
            "--clock".into(),
            value_name(self.clock),
            "--speed".into(),
            self.speed.to_string(),
            "--deadline-ms".into(),
            self.deadline_ms.to_string(),
            "--join-timeout-s".into(),
            self.join_timeout_s.to_string(),
        ]);
        for l in &self.listen {
            v.extend(["--listen".into(), l.clone()]);
        }
        for c in &self.connect {
            v.extend(["--connect".into(), c.clone()]);
        }
        if let Some(f) = &self.zenoh_config {
            v.extend(["--zenoh-config".into(), path(f)]);
        }
        if let Some(f) = &self.session_config {
            v.extend(["--session-config".into(), path(f)]);
        }
        if let Some(r) = self.rest {
            v.extend(["--rest".into(), r.to_string()]);
        }
        v.extend(self.ros2.to_args());
        v
    }

    /// The clock the flags ask for; the error names a bad `--speed`.
    pub fn clock(&self) -> anyhow::Result<Clock> {
        Ok(match self.clock {
            ClockKind::Lockstep => Clock::Lockstep {
                deadline: Duration::from_millis(self.deadline_ms),
            },
            ClockKind::Realtime => {
                anyhow::ensure!(
                    self.speed.is_finite() && self.speed > 0.0 && self.speed <= 1e6,
                    "--speed must be greater than 0 and at most 1000000, got {}",
                    self.speed
                );
                Clock::Realtime { speed: self.speed }
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario_args::NoiseArg;
    use scentswarm_model::controller::ControllerKind;

    fn parse(args: &[String]) -> WorldArgs {
        let argv = std::iter::once("world".to_string()).chain(args.iter().cloned());
        WorldCommand::try_parse_from(argv)
            .unwrap_or_else(|e| panic!("{args:?}: {e}"))
            .args
    }

    #[test]
    fn rendered_flags_parse_back_to_the_same_arguments() {
        let run: RunName = "r1".parse().expect("a run name");
        let plain = WorldArgs::fresh(ScenarioArgs::named("multi"), run.clone(), "out".into());
        let mut all = WorldArgs::fresh(
            ScenarioArgs {
                scenario: "ring".into(),
                controller: Some(ControllerKind::FuzzyFixed),
                agents: Some(7),
                seed: Some(9),
                noise: Some(NoiseArg::None),
                duration: Some(12.5),
            },
            run,
            "dir with space".into(),
        );
        all.clock = ClockKind::Realtime;
        all.speed = 2.5;
        all.deadline_ms = 40;
        all.join_timeout_s = 0;
        all.listen = vec!["tcp/127.0.0.1:1".into(), "udp/127.0.0.1:2".into()];
        all.zenoh_config = Some("r.json5".into());
        all.session_config = Some("s.json5".into());
        all.rest = Some("127.0.0.1:8000".parse().expect("addr"));
        all.or_resume = true;
        all.ros2 = Ros2Args {
            ros2: false,
            ros2_domain: 7,
        };
        for a in [plain, all] {
            assert_eq!(parse(&a.to_args()), a);
            let resumed = a.resumed();
            let back = parse(&resumed.to_args());
            assert_eq!(back.resume, a.out);
            assert_eq!((back.clock, back.listen), (a.clock, a.listen.clone()));
        }
        let mut client = WorldArgs::fresh(
            ScenarioArgs::named("single"),
            "c".parse().expect("name"),
            "o".into(),
        );
        client.connect = vec!["tcp/10.0.0.1:7447".into()];
        assert_eq!(parse(&client.to_args()), client);
    }
}
