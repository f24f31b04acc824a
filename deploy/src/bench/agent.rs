//! `bench-agent`: an agent for benches and tests, kept out of the production
//! `agent` binary. It takes the agent's flags ([`BuiltInArgs`]) and one mode:
//! `--echo` (every Sense back as the Cmd, no model: the bare Zenoh echo of
//! `bench distributed`), `--raw-echo HUB` (the raw-socket floor's child: no
//! Zenoh at all) or `--avr-corrupt-from N:BYTE:BIT` (a chip agent whose reply
//! frames are spoiled from the N-th Sense on: the serial link's test).

use clap::{Args, Parser};
use scentswarm_agent::cli::{self, BuiltInArgs, Mode};
use scentswarm_agent::node;
use scentswarm_model::controller::Controller;
use std::net::SocketAddr;

/// An agent for benches and tests: an echo, the raw floor's child, or a chip with a corrupted wire.
#[derive(Debug, Parser)]
#[command(name = "bench-agent", version)]
pub struct BenchAgentCommand {
    /// Its flags.
    #[command(flatten)]
    pub args: BenchAgentArgs,
}

/// `bench-agent`'s flags: the agent's and the mode's.
#[derive(Debug, Clone, PartialEq, Args)]
pub struct BenchAgentArgs {
    /// The agent's flags.
    #[command(flatten)]
    pub agent: BuiltInArgs,
    /// Echo every Sense back as the Cmd, with no model.
    #[arg(long, conflicts_with = "firmware")]
    pub echo: bool,
    /// The raw-socket floor's child: connect to the hub at HOST:PORT over plain
    /// TCP and send every 64-byte message back; no Zenoh.
    #[arg(long, value_name = "HOST:PORT", conflicts_with_all = ["firmware", "echo"])]
    pub raw_echo: Option<SocketAddr>,
    /// From the N-th Sense on, flip bit BIT of byte BYTE of every reply packet
    /// on the simulated wire (needs --avr).
    #[arg(long, value_name = "N:BYTE:BIT", requires = "firmware", value_parser = parse_corrupt)]
    pub avr_corrupt_from: Option<(u64, u8, u8)>,
}

impl BenchAgentArgs {
    /// An echo agent with these agent flags.
    pub fn echo(agent: BuiltInArgs) -> Self {
        Self {
            agent,
            echo: true,
            raw_echo: None,
            avr_corrupt_from: None,
        }
    }

    /// The raw floor's child `agent.id`, talking to the hub at `hub`.
    pub fn raw(agent: BuiltInArgs, hub: SocketAddr) -> Self {
        Self {
            raw_echo: Some(hub),
            echo: false,
            ..Self::echo(agent)
        }
    }

    /// The flags that parse back into these arguments.
    pub fn to_args(&self) -> Vec<String> {
        let mut v = self.agent.to_args();
        if self.echo {
            v.push("--echo".into());
        }
        if let Some(hub) = self.raw_echo {
            v.extend(["--raw-echo".into(), hub.to_string()]);
        }
        if let Some((n, byte, bit)) = self.avr_corrupt_from {
            v.extend(["--avr-corrupt-from".into(), format!("{n}:{byte}:{bit}")]);
        }
        v
    }
}

fn parse_corrupt(s: &str) -> Result<(u64, u8, u8), String> {
    let f: Vec<&str> = s.split(':').collect();
    let bad = || format!("'{s}': expected N:BYTE:BIT, such as 5:3:0 (N ≥ 1, BYTE < 8, BIT < 8)");
    let [n, byte, bit] = f.as_slice() else {
        return Err(bad());
    };
    let (n, byte, bit) = (
        n.parse::<u64>().map_err(|_| bad())?,
        byte.parse::<u8>().map_err(|_| bad())?,
        bit.parse::<u8>().map_err(|_| bad())?,
    );
    if n == 0 || byte >= 8 || bit >= 8 {
        return Err(bad());
    }
    Ok((n, byte, bit))
}

/// Runs `bench-agent` with these flags.
pub fn run(a: &BenchAgentArgs) -> anyhow::Result<()> {
    if let Some(hub) = a.raw_echo {
        return node::raw_echo(hub);
    }
    if a.echo {
        return cli::run::<Box<dyn Controller>>(
            &a.agent.agent,
            &node::built_in_implementation(),
            Mode::Echo::<fn(&_) -> _>,
        );
    }
    cli::run_built_in(&a.agent, a.avr_corrupt_from)
}

#[cfg(test)]
mod tests {
    use super::*;
    use scentswarm_agent::cli::AgentArgs;

    #[test]
    fn rendered_flags_parse_back_to_the_same_arguments() {
        let parse = |v: Vec<String>| {
            BenchAgentCommand::try_parse_from(std::iter::once("bench-agent".to_string()).chain(v))
                .unwrap_or_else(|e| panic!("{e}"))
                .args
        };
        let agent = BuiltInArgs::new(AgentArgs::new(
            "bench".parse().expect("name"),
            4,
            "tcp/127.0.0.1:7",
        ));
        let mut chip = BenchAgentArgs::echo(agent.clone());
        chip.echo = false;
        chip.agent.avr = Some("firmware.elf".into());
        chip.avr_corrupt_from = Some((10, 4, 2));
        let hub = "127.0.0.1:9".parse().expect("addr");
        for a in [
            BenchAgentArgs::echo(agent.clone()),
            BenchAgentArgs::raw(agent, hub),
            chip,
        ] {
            assert_eq!(parse(a.to_args()), a);
        }
        assert!(parse_corrupt("0:1:1").is_err() && parse_corrupt("1:8:0").is_err());
    }
}
