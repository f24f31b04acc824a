//! `agent`: one vehicle's controller process, with the built-in controllers,
//! or with the fixed-point fuzzy controller on a simulated ATmega328P (`--avr`).

use clap::Parser;
use scentswarm_agent::chip::{ChipController, ChipOptions};
use scentswarm_agent::cli::{self, AgentArgs, Mode};
use scentswarm_agent::node;
use scentswarm_model::controller::Controller;
use std::path::PathBuf;
use std::process::ExitCode;

/// One vehicle of a scentswarm run: answers the world's Sense with its controller's Cmd.
#[derive(Debug, Parser)]
#[command(name = "agent", version)]
struct Args {
    #[command(flatten)]
    agent: AgentArgs,
    /// Run the controller on a simulated ATmega328P: this firmware (ELF, from
    /// `scentswarm export --format avr-firmware`) under simavr. The vehicle's
    /// controller in the scenario must be fuzzy-fixed (`scentswarm up --avr IDS`
    /// sets it).
    #[arg(long, value_name = "FIRMWARE.elf")]
    avr: Option<PathBuf>,
    /// The chip simulator (default: scentswarm-simavr beside the firmware).
    #[arg(long, value_name = "PATH", requires = "avr")]
    simavr: Option<PathBuf>,
    /// Tests only: from the N-th Sense on, flip bit BIT of byte BYTE of every
    /// reply frame on the simulated wire.
    #[arg(long, value_name = "N:BYTE:BIT", hide = true, requires = "avr", value_parser = parse_corrupt)]
    avr_corrupt_from: Option<(u64, u8, u8)>,
    /// Benchmark only: echo every Sense back as the Cmd, with no model.
    #[arg(long, hide = true, conflicts_with = "avr")]
    echo: bool,
    /// Benchmark only: the raw-socket floor's child. Connect to the hub at
    /// HOST:PORT over plain TCP and send every 64-byte message back; no Zenoh.
    #[arg(long, hide = true, value_name = "HOST:PORT", conflicts_with_all = ["avr", "echo"])]
    raw_echo: Option<std::net::SocketAddr>,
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

fn main() -> ExitCode {
    let args = Args::parse();
    scentswarm_net::logging::init("warn,scentswarm_agent=info");
    let r = if let Some(hub) = args.raw_echo {
        node::raw_echo(hub)
    } else if args.echo {
        cli::run::<Box<dyn Controller>>(
            &args.agent,
            &node::built_in_implementation(),
            Mode::Echo::<fn(&_) -> _>,
        )
    } else if let Some(firmware) = &args.avr {
        let o = ChipOptions {
            firmware: firmware.clone(),
            simulator: args.simavr.clone(),
        };
        let implementation = format!(
            "avr atmega328p {} via {}",
            firmware.display(),
            node::built_in_implementation()
        );
        let corrupt = args.avr_corrupt_from;
        cli::run(
            &args.agent,
            &implementation,
            Mode::Drive(move |spawn: &_| ChipController::start(&o, spawn, corrupt)),
        )
    } else {
        cli::run(
            &args.agent,
            &node::built_in_implementation(),
            Mode::Drive(node::built_in),
        )
    };
    match r {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("agent {}: {e:#}", args.agent.id);
            ExitCode::FAILURE
        }
    }
}
