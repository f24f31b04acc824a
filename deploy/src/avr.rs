//! The exported fixed-point C controller on a simulated ATmega328P: the
//! firmware and its simulator (`scentswarm export --format avr-firmware`), and
//! `scentswarm bench avr`, which checks it against the floating-point controller.
//!
//! The firmware is the exported C with `deploy/avr/firmware.c` (a USART driver
//! and the request/reply loop of [`scentswarm_model::serial`]), built with
//! `avr-gcc` for the ATmega328P at 16 MHz. The simulator is
//! `deploy/avr/simavr_bridge.c` on libsimavr, built with the host's C compiler:
//! it wires the chip's USART0 to a pipe (`agent --avr` and this bench drive it
//! through [`scentswarm_agent::chip::Chip`]). The bench sends the 75 grid points,
//! edge cases and seeded random inputs over the simulated serial link, and
//! compares every output with `scentswarm eval --controller fuzzy` (the same
//! code, in process) at the same quantised inputs. It also builds the C for the
//! host and checks all 2^24 inputs there, and that the AVR and the host agree
//! bit for bit. Flash and RAM come from `avr-size` on the controller's object
//! file and on the whole firmware.

use crate::args::AndArg;
use crate::report::eval::{EvalArgs, EvalController, eval_csv};
use anyhow::{Context, bail, ensure};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use scentswarm_model::VehicleParams;
use scentswarm_model::controller::fuzzy::RANGE_PEAKS_M;
use scentswarm_model::controller::fuzzy_c::{self, CExport, FixedInputs, RANGE_STEPS_PER_M};
use scentswarm_model::controller::{AndMethod, ExactController, FuzzyController};
use serde::Serialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

/// The firmware's main program, built for the ATmega328P.
const FIRMWARE_C: &str = include_str!("../avr/firmware.c");
/// The libsimavr bridge, built for the host.
const BRIDGE_C: &str = include_str!("../avr/simavr_bridge.c");
/// The exhaustive host harness.
const HOST_ALL_C: &str = include_str!("../avr/host_all.c");

/// Bars the issue sets.
pub const MAX_ERROR_MM_S: f64 = 2.0;
/// Cycles per call, at most.
pub const MAX_CYCLES: u64 = 2000;
/// Flash (code plus tables) of the controller object, bytes.
pub const MAX_FLASH_BYTES: u64 = 1024;
/// Static RAM of the controller object, bytes.
pub const MAX_RAM_BYTES: u64 = 32;

/// Compiler flags for the controller on both targets: strict C99, no warning left.
const C_FLAGS: [&str; 6] = [
    "-std=c99",
    "-Os",
    "-Wall",
    "-Wextra",
    "-pedantic",
    "-Werror",
];
/// The MCU.
const MCU: &str = "-mmcu=atmega328p";

/// What `bench avr` measured.
#[derive(Debug, Clone, Serialize)]
pub struct AvrReport {
    /// Calls run on the simulated MCU.
    pub calls: usize,
    /// Of which random.
    pub random_calls: usize,
    /// Seed of the random inputs.
    pub seed: u64,
    /// Largest |AVR − floating point| over all calls and both wheels, mm/s.
    pub max_error_mm_s: f64,
    /// The same over the 75 grid points, mm/s.
    pub grid_max_error_mm_s: f64,
    /// Largest |host C − floating point| over all 2^24 inputs, mm/s.
    pub host_max_error_mm_s: f64,
    /// Whether the AVR and the host C gave the same outputs on every call.
    pub avr_equals_host: bool,
    /// Cycles per call (from just before the call to just after it): minimum.
    pub cycles_min: u64,
    /// Median.
    pub cycles_median: u64,
    /// Maximum.
    pub cycles_max: u64,
    /// `avr-size` of the object: text (code and PROGMEM tables), bytes.
    pub text_bytes: u64,
    /// `avr-size`: initialised data, bytes.
    pub data_bytes: u64,
    /// `avr-size`: zeroed data, bytes.
    pub bss_bytes: u64,
    /// Flash: text + data.
    pub flash_bytes: u64,
    /// Static RAM: data + bss.
    pub ram_bytes: u64,
    /// Stack frames of the object's functions together (`-fstack-usage`), bytes;
    /// return addresses (2 bytes per call level) come on top.
    pub stack_frame_bytes: u64,
    /// Library routines the object calls, with their size in the linked firmware.
    pub helpers: Vec<(String, u64)>,
    /// The whole firmware (controller, USART driver, frame loop, C runtime):
    /// flash (text + data), bytes.
    pub firmware_flash_bytes: u64,
    /// The whole firmware's static RAM (data + bss), bytes.
    pub firmware_ram_bytes: u64,
    /// Serial round trip per call (first request byte in, last reply byte
    /// out), µs of the chip's time: median.
    pub uart_us_median: f64,
    /// Simulated cycles over all calls (serial time included).
    pub simulated_cycles: u64,
    /// Wall-clock nanoseconds per simulated cycle (simavr's cost, pipes included).
    pub simavr_ns_per_cycle: f64,
}

impl AvrReport {
    /// The bars that fail, as sentences (empty when all hold).
    pub fn failures(&self) -> Vec<String> {
        let mut f = Vec::new();
        if self.max_error_mm_s > MAX_ERROR_MM_S || self.host_max_error_mm_s > MAX_ERROR_MM_S {
            f.push(format!(
                "error {:.3} mm/s on the AVR, {:.3} on the host: more than {MAX_ERROR_MM_S}",
                self.max_error_mm_s, self.host_max_error_mm_s
            ));
        }
        if self.cycles_max > MAX_CYCLES {
            f.push(format!(
                "{} cycles per call: more than {MAX_CYCLES}",
                self.cycles_max
            ));
        }
        if self.flash_bytes > MAX_FLASH_BYTES {
            f.push(format!(
                "{} bytes of flash: more than {MAX_FLASH_BYTES}",
                self.flash_bytes
            ));
        }
        if self.ram_bytes > MAX_RAM_BYTES {
            f.push(format!(
                "{} bytes of RAM: more than {MAX_RAM_BYTES}",
                self.ram_bytes
            ));
        }
        if !self.avr_equals_host {
            f.push("the AVR and the host C disagree".into());
        }
        f
    }
}

/// The default controller as fixed-point C.
pub fn c_export() -> anyhow::Result<CExport> {
    Ok(fuzzy_c::to_c(
        &float_controller(),
        VehicleParams::default().v_max_m_s,
    )?)
}

/// Writes the C header and source into `dir` (created if missing); returns their paths.
pub fn write_c(c: &CExport, dir: &Path) -> anyhow::Result<[PathBuf; 2]> {
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create the directory {}", dir.display()))?;
    let header = dir.join(fuzzy_c::HEADER_FILE);
    let source = dir.join(fuzzy_c::SOURCE_FILE);
    for (path, text) in [(&header, &c.header), (&source, &c.source)] {
        std::fs::write(path, text).with_context(|| format!("cannot write {}", path.display()))?;
    }
    Ok([header, source])
}

/// Runs a tool, failing with a sentence that names it (and how to install it) if it
/// cannot start, and with its stderr if it fails.
fn tool(program: &str, args: &[&str], stdin: Option<&[u8]>) -> anyhow::Result<Vec<u8>> {
    let mut child = Command::new(program)
        .args(args)
        .stdin(if stdin.is_some() {
            Stdio::piped()
        } else {
            Stdio::null()
        })
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .with_context(|| {
            format!(
                "cannot run {program}: the AVR bench needs gcc, gcc-avr, avr-libc, \
                 binutils-avr, libsimavr-dev, libelf-dev and pkg-config \
                 (Debian: apt-get install gcc gcc-avr avr-libc binutils-avr \
                 libsimavr-dev libelf-dev pkg-config)"
            )
        })?;
    if let (Some(input), Some(mut pipe)) = (stdin, child.stdin.take()) {
        use std::io::Write;
        // A tool that exits early closes the pipe; its status says why.
        let _ = pipe.write_all(input);
    }
    let out = child
        .wait_with_output()
        .with_context(|| format!("waiting for {program}"))?;
    if !out.status.success() {
        bail!(
            "{program} {} failed ({}): {}",
            args.join(" "),
            out.status,
            String::from_utf8_lossy(&out.stderr).trim()
        );
    }
    Ok(out.stdout)
}

fn path_str(p: &Path) -> anyhow::Result<&str> {
    p.to_str()
        .with_context(|| format!("the path {} is not UTF-8", p.display()))
}

/// The host's C compiler: `$CC`, else `cc`.
fn host_cc() -> String {
    std::env::var("CC").unwrap_or_else(|_| "cc".into())
}

/// Exports the C files into `dir` with the harness sources beside them.
pub fn prepare(dir: &Path) -> anyhow::Result<()> {
    write_c(&c_export()?, dir)?;
    for (name, text) in [
        ("firmware.c", FIRMWARE_C),
        ("simavr_bridge.c", BRIDGE_C),
        ("host_all.c", HOST_ALL_C),
    ] {
        let path = dir.join(name);
        std::fs::write(&path, text).with_context(|| format!("cannot write {}", path.display()))?;
    }
    Ok(())
}

/// Builds the exported files for the host with no floating-point registers
/// (`-mgeneral-regs-only` on x86: any float is a compile error), runs them on all
/// 2^24 inputs and returns the outputs, indexed by `(goal << 16) | (neighbour << 8) | range`.
pub fn host_outputs(dir: &Path) -> anyhow::Result<Vec<[i16; 2]>> {
    let cc = host_cc();
    let src = path_str(dir)?;
    let object = format!("{src}/scentswarm_fuzzy.host.o");
    let mut args: Vec<&str> = C_FLAGS.to_vec();
    args.extend(["-Wconversion", "-c", "-o", &object]);
    if cfg!(target_arch = "x86_64") {
        args.push("-mgeneral-regs-only");
    }
    let source = format!("{src}/scentswarm_fuzzy.c");
    args.push(&source);
    tool(&cc, &args, None)?;
    let exe = format!("{src}/host_all");
    let harness = format!("{src}/host_all.c");
    tool(
        &cc,
        &["-std=c99", "-O2", "-I", src, "-o", &exe, &harness, &object],
        None,
    )?;
    let bytes = tool(&exe, &[], None)?;
    ensure!(
        bytes.len() == 4 << 24,
        "host_all wrote {} bytes, expected {}",
        bytes.len(),
        4 << 24
    );
    Ok(bytes
        .chunks_exact(4)
        .map(|c| {
            [
                i16::from_le_bytes([c[0], c[1]]),
                i16::from_le_bytes([c[2], c[3]]),
            ]
        })
        .collect())
}

/// Index of an input in [`host_outputs`].
pub fn host_index(x: FixedInputs) -> usize {
    (usize::from(x.goal_bearing) << 16)
        | (usize::from(x.neighbour_bearing) << 8)
        | usize::from(x.neighbour_range)
}

/// The floating-point controller (product AND, default parameters).
pub fn float_controller() -> FuzzyController {
    FuzzyController::new(
        &ExactController::new(VehicleParams::default()),
        AndMethod::Prod,
    )
}

/// The floating-point controller's wheel speeds at a quantised input, mm/s.
pub fn reference_mm_s(fuzzy: &FuzzyController, x: FixedInputs) -> [f64; 2] {
    let u = fuzzy.evaluate(&x.to_fuzzy());
    [u.left * 1000.0, u.right * 1000.0]
}

/// Largest |C − floating point| over all 2^24 inputs, mm/s.
pub fn host_max_error(outputs: &[[i16; 2]]) -> f64 {
    let fuzzy = float_controller();
    let mut worst = 0.0f64;
    for x in FixedInputs::all() {
        let want = reference_mm_s(&fuzzy, x);
        let got = outputs[host_index(x)];
        for w in 0..2 {
            worst = worst.max((f64::from(got[w]) - want[w]).abs());
        }
    }
    worst
}

/// The 75 grid points as quantised inputs (360° is the binary angle 0).
pub fn grid_inputs() -> Vec<FixedInputs> {
    let mut v = Vec::with_capacity(75);
    for i in 0..5u16 {
        for j in 0..5u16 {
            for r in RANGE_PEAKS_M {
                v.push(FixedInputs {
                    goal_bearing: (i * 64 % 256) as u8,
                    neighbour_bearing: (j * 64 % 256) as u8,
                    neighbour_range: (r * RANGE_STEPS_PER_M) as u8,
                });
            }
        }
    }
    v
}

/// Grid points, every range byte at two bearings, then `random` seeded inputs.
pub fn bench_inputs(random: usize, seed: u64) -> Vec<FixedInputs> {
    let mut v = grid_inputs();
    for r in 0..=255u8 {
        v.push(FixedInputs {
            goal_bearing: 37,
            neighbour_bearing: 201,
            neighbour_range: r,
        });
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    for _ in 0..random {
        v.push(FixedInputs {
            goal_bearing: rng.random(),
            neighbour_bearing: rng.random(),
            neighbour_range: rng.random(),
        });
    }
    v
}

/// The inputs as `scentswarm eval` reads them (degrees, metres, empty for none).
pub fn eval_csv_text(inputs: &[FixedInputs]) -> String {
    let mut s = String::from("phi_deg,alpha_deg,r_m\n");
    for x in inputs {
        let phi = x.goal_bearing_deg();
        let _ = match x.contact() {
            Some((r, alpha)) => writeln!(s, "{phi},{alpha},{r}"),
            None => writeln!(s, "{phi},0,"),
        };
    }
    s
}

/// Runs `scentswarm eval --controller fuzzy` in process on the inputs; mm/s.
fn eval_mm_s(inputs: &[FixedInputs]) -> anyhow::Result<Vec<[f64; 2]>> {
    let args = EvalArgs {
        controller: EvalController::Fuzzy,
        and: AndArg::Prod,
    };
    let mut out = Vec::new();
    eval_csv(&args, eval_csv_text(inputs).as_bytes(), &mut out)?;
    parse_eval_output(&String::from_utf8(out)?)
}

/// Parses `eval`'s `u1,u2` output (m/s) into mm/s.
pub fn parse_eval_output(text: &str) -> anyhow::Result<Vec<[f64; 2]>> {
    text.lines()
        .skip(1)
        .enumerate()
        .map(|(i, line)| {
            let (a, b) = line
                .split_once(',')
                .with_context(|| format!("eval output line {}: '{line}'", i + 2))?;
            Ok([a.parse::<f64>()? * 1000.0, b.parse::<f64>()? * 1000.0])
        })
        .collect()
}

/// One call on the simulated MCU.
#[derive(Debug, Clone, Copy)]
pub struct AvrCall {
    /// Outputs (u1, u2), mm/s.
    pub u_mm_s: [i16; 2],
    /// Cycles from just before the call to just after it.
    pub cycles: u64,
    /// Cycles of the serial round trip (first request byte in, last reply byte out).
    pub uart_cycles: u64,
}

/// `avr-size`'s (text, data, bss) of an object or ELF file.
fn avr_size(path: &str) -> anyhow::Result<(u64, u64, u64)> {
    let size = String::from_utf8(tool("avr-size", &[path], None)?)?;
    let fields: Vec<u64> = size
        .lines()
        .nth(1)
        .context("avr-size printed no sizes")?
        .split_whitespace()
        .take(3)
        .map(str::parse)
        .collect::<Result<_, _>>()
        .with_context(|| format!("cannot read avr-size's output: {size}"))?;
    ensure!(fields.len() == 3, "cannot read avr-size's output: {size}");
    Ok((fields[0], fields[1], fields[2]))
}

/// A built firmware and its simulator.
#[derive(Debug, Clone)]
pub struct Firmware {
    /// The firmware, `firmware.elf`.
    pub elf: PathBuf,
    /// The simulator bridge, `scentswarm-simavr`, beside it.
    pub simulator: PathBuf,
    /// `avr-size` of the controller's object: (text, data, bss).
    pub controller: (u64, u64, u64),
    /// `avr-size` of the whole firmware: (text, data, bss).
    pub whole: (u64, u64, u64),
}

impl Firmware {
    /// Flash of the whole firmware (text + data), bytes.
    pub fn flash_bytes(&self) -> u64 {
        self.whole.0 + self.whole.1
    }
    /// Static RAM of the whole firmware (data + bss), bytes.
    pub fn ram_bytes(&self) -> u64 {
        self.whole.1 + self.whole.2
    }
}

/// Builds the controller object and firmware for the ATmega328P and the
/// simulator for the host, in `dir` (which [`prepare`] filled).
fn build_avr(dir: &Path) -> anyhow::Result<Firmware> {
    let src = path_str(dir)?;
    let object = format!("{src}/scentswarm_fuzzy.avr.o");
    let source = format!("{src}/scentswarm_fuzzy.c");
    let mut args = vec![MCU, "-DF_CPU=16000000UL", "-fstack-usage"];
    args.extend(C_FLAGS);
    args.extend(["-c", "-o", &object, &source]);
    tool("avr-gcc", &args, None)?;
    let elf = dir.join("firmware.elf");
    let harness = format!("{src}/firmware.c");
    let mut args = vec![MCU, "-DF_CPU=16000000UL", "-I", src];
    args.extend(C_FLAGS);
    args.extend(["-o", path_str(&elf)?, &harness, &object]);
    tool("avr-gcc", &args, None)?;
    let flags = String::from_utf8(tool("pkg-config", &["--cflags", "--libs", "simavr"], None)?)?;
    let simulator = dir.join(scentswarm_agent::chip::SIMULATOR);
    let bridge = format!("{src}/simavr_bridge.c");
    let mut args = vec![
        "-std=gnu99",
        "-O2",
        "-Wall",
        "-Wextra",
        "-Werror",
        "-o",
        path_str(&simulator)?,
        &bridge,
    ];
    args.extend(flags.split_whitespace());
    args.push("-lelf");
    tool(&host_cc(), &args, None)?;
    Ok(Firmware {
        controller: avr_size(&object)?,
        whole: avr_size(path_str(&elf)?)?,
        elf,
        simulator,
    })
}

/// Exports the C files into `dir` and builds the firmware and its simulator
/// there (`scentswarm export --format avr-firmware`, `up --avr`).
pub fn build_firmware(dir: &Path) -> anyhow::Result<Firmware> {
    check_tools()?;
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    prepare(dir)?;
    build_avr(dir)
}

/// The sum of the object's stack frames from avr-gcc's `-fstack-usage` file.
fn stack_frames(dir: &Path) -> anyhow::Result<u64> {
    let path = dir.join("scentswarm_fuzzy.avr.su");
    let text = std::fs::read_to_string(&path)
        .with_context(|| format!("cannot read {}", path.display()))?;
    text.lines()
        .map(|l| {
            l.split('\t')
                .nth(1)
                .and_then(|n| n.trim().parse::<u64>().ok())
                .with_context(|| format!("cannot read '{l}' in {}", path.display()))
        })
        .sum()
}

/// Library routines the object calls, with their sizes in the linked firmware;
/// fails if any is floating point or division.
fn helpers(dir: &Path, elf: &Path) -> anyhow::Result<Vec<(String, u64)>> {
    let object = format!("{}/scentswarm_fuzzy.avr.o", path_str(dir)?);
    let undefined = String::from_utf8(tool("avr-nm", &["-u", &object], None)?)?;
    let names: Vec<String> = undefined
        .lines()
        .filter_map(|l| l.split_whitespace().last())
        .map(String::from)
        .collect();
    for n in &names {
        let forbidden = ["div", "mod", "sf", "df", "float", "fix"];
        if n.starts_with("__") && forbidden.iter().any(|f| n.contains(f)) {
            bail!("the controller calls {n}: floating point or division is not allowed");
        }
    }
    let symbols = String::from_utf8(tool("avr-nm", &["-S", path_str(elf)?], None)?)?;
    names
        .into_iter()
        .map(|n| {
            let size = symbols
                .lines()
                .find_map(|l| {
                    let f: Vec<&str> = l.split_whitespace().collect();
                    (f.len() == 4 && f[3] == n)
                        .then(|| u64::from_str_radix(f[1], 16).ok())
                        .flatten()
                })
                .with_context(|| format!("avr-nm gives no size for {n} in the firmware"))?;
            Ok((n, size))
        })
        .collect()
}

/// Runs the firmware on the inputs over its simulated serial link; also the
/// wall-clock time it took, for simavr's cost per simulated cycle.
pub fn run_avr(
    fw: &Firmware,
    inputs: &[FixedInputs],
) -> anyhow::Result<(Vec<AvrCall>, std::time::Duration)> {
    let mut chip = scentswarm_agent::chip::Chip::start(&scentswarm_agent::chip::ChipOptions {
        firmware: fw.elf.clone(),
        simulator: Some(fw.simulator.clone()),
    })?;
    let started = std::time::Instant::now();
    let calls = inputs
        .iter()
        .map(|x| {
            let (e, r) = chip.call(*x)?;
            let u = r.with_context(|| format!("the chip's reply at {x:?}"))?;
            Ok(AvrCall {
                u_mm_s: u,
                cycles: e.call_cycles,
                uart_cycles: e.uart_cycles,
            })
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    Ok((calls, started.elapsed()))
}

/// Runs the whole bench in `dir` (which keeps every artefact: the C files, the
/// firmware, `inputs.csv` in eval's format and `avr.csv` with each call's bytes,
/// outputs and cycles).
pub fn bench(dir: &Path, random: usize, seed: u64) -> anyhow::Result<AvrReport> {
    prepare(dir)?;
    let inputs = bench_inputs(random, seed);
    eprintln!("building for the ATmega328P with avr-gcc, and the simulator ...");
    let fw = build_avr(dir)?;
    let (text, data, bss) = fw.controller;
    let helpers = helpers(dir, &fw.elf)?;
    let stack_frame_bytes = stack_frames(dir)?;
    eprintln!(
        "running {} calls under simavr, over the serial link ...",
        inputs.len()
    );
    let (calls, wall) = run_avr(&fw, &inputs)?;
    let want = eval_mm_s(&inputs)?;
    eprintln!("building for the host and checking all 2^24 inputs ...");
    let host = host_outputs(dir)?;
    let host_max_error_mm_s = host_max_error(&host);

    let mut csv = String::from(
        "goal_bearing,neighbour_bearing,neighbour_range,u1_mm_s,u2_mm_s,cycles,eval_u1_mm_s,eval_u2_mm_s\n",
    );
    let (mut max_err, mut grid_err, mut same) = (0.0f64, 0.0f64, true);
    for (k, ((x, c), w)) in inputs.iter().zip(&calls).zip(&want).enumerate() {
        let e = (0..2)
            .map(|i| (f64::from(c.u_mm_s[i]) - w[i]).abs())
            .fold(0.0, f64::max);
        max_err = max_err.max(e);
        if k < 75 {
            grid_err = grid_err.max(e);
        }
        same &= host[host_index(*x)] == c.u_mm_s;
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{},{}",
            x.goal_bearing,
            x.neighbour_bearing,
            x.neighbour_range,
            c.u_mm_s[0],
            c.u_mm_s[1],
            c.cycles,
            w[0],
            w[1]
        );
    }
    let write = |name: &str, text: &str| {
        let p = dir.join(name);
        std::fs::write(&p, text).with_context(|| format!("cannot write {}", p.display()))
    };
    write("inputs.csv", &eval_csv_text(&inputs))?;
    write("avr.csv", &csv)?;
    let mut cycles: Vec<u64> = calls.iter().map(|c| c.cycles).collect();
    cycles.sort_unstable();
    let mut uart: Vec<u64> = calls.iter().map(|c| c.uart_cycles).collect();
    uart.sort_unstable();
    let simulated_cycles: u64 = uart.iter().sum();
    let report = AvrReport {
        firmware_flash_bytes: fw.flash_bytes(),
        firmware_ram_bytes: fw.ram_bytes(),
        uart_us_median: uart[uart.len() / 2] as f64 * 1e6
            / scentswarm_model::serial::CLOCK_HZ as f64,
        simulated_cycles,
        simavr_ns_per_cycle: wall.as_secs_f64() * 1e9 / simulated_cycles.max(1) as f64,
        calls: inputs.len(),
        random_calls: random,
        seed,
        max_error_mm_s: max_err,
        grid_max_error_mm_s: grid_err,
        host_max_error_mm_s,
        avr_equals_host: same,
        cycles_min: cycles[0],
        cycles_median: cycles[cycles.len() / 2],
        cycles_max: cycles[cycles.len() - 1],
        text_bytes: text,
        data_bytes: data,
        bss_bytes: bss,
        flash_bytes: text + data,
        ram_bytes: data + bss,
        stack_frame_bytes,
        helpers,
    };
    write("report.json", &serde_json::to_string_pretty(&report)?)?;
    Ok(report)
}

/// Prints the report as the bench's table.
pub fn print(r: &AvrReport, dir: &Path) {
    let bar = |ok: bool| if ok { "ok" } else { "FAILS" };
    println!("fuzzy controller as fixed-point C on an ATmega328P at 16 MHz (simavr, avr-gcc -Os)");
    println!(
        "  calls: {} (75 grid points, 256 range bytes, {} random with seed {})",
        r.calls, r.random_calls, r.seed
    );
    println!(
        "  max |error| vs scentswarm eval   {:8.3} mm/s  (grid points {:.3})   bar ≤ {MAX_ERROR_MM_S} mm/s  {}",
        r.max_error_mm_s,
        r.grid_max_error_mm_s,
        bar(r.max_error_mm_s <= MAX_ERROR_MM_S)
    );
    println!(
        "  max |error| on the host, all 2^24 inputs {:.3} mm/s; AVR = host on every call: {}",
        r.host_max_error_mm_s, r.avr_equals_host
    );
    println!(
        "  cycles per call                  min {} / median {} / max {}   bar ≤ {MAX_CYCLES}  {}  ({:.1} µs at 16 MHz)",
        r.cycles_min,
        r.cycles_median,
        r.cycles_max,
        bar(r.cycles_max <= MAX_CYCLES),
        r.cycles_max as f64 / 16.0
    );
    println!(
        "  flash (avr-size text + data)     {:8} B    bar ≤ {MAX_FLASH_BYTES} B  {}",
        r.flash_bytes,
        bar(r.flash_bytes <= MAX_FLASH_BYTES)
    );
    println!(
        "  static RAM (data + bss)          {:8} B    bar ≤ {MAX_RAM_BYTES} B  {}",
        r.ram_bytes,
        bar(r.ram_bytes <= MAX_RAM_BYTES)
    );
    println!(
        "  stack (-fstack-usage, all frames) {:7} B    plus 2 B of return address per call level",
        r.stack_frame_bytes
    );
    println!(
        "  whole firmware (USART driver, frame loop, C runtime): {} B of flash, {} B of static RAM",
        r.firmware_flash_bytes, r.firmware_ram_bytes
    );
    println!(
        "  serial round trip at {} baud: median {:.0} µs of the chip's time; simavr: {:.2} ns of wall clock per simulated cycle ({} cycles)",
        scentswarm_model::serial::BAUD,
        r.uart_us_median,
        r.simavr_ns_per_cycle,
        r.simulated_cycles
    );
    let helpers: Vec<String> = r
        .helpers
        .iter()
        .map(|(n, s)| format!("{n} ({s} B)"))
        .collect();
    println!(
        "  library routines called (not in the object's size): {}",
        if helpers.is_empty() {
            "none".into()
        } else {
            helpers.join(", ")
        }
    );
    println!("  artefacts: {}", dir.display());
    use std::io::Write as _;
    let _ = std::io::stdout().flush();
}

/// Checks the tools are there before any work, naming what is missing.
pub fn check_tools() -> anyhow::Result<()> {
    for program in ["avr-gcc", "avr-size", "avr-nm", "pkg-config"] {
        tool(program, &["--version"], None)?;
    }
    tool(&host_cc(), &["--version"], None)?;
    tool("pkg-config", &["--exists", "simavr"], None).context(
        "pkg-config cannot find simavr (Debian: apt-get install libsimavr-dev libelf-dev)",
    )?;
    Ok(())
}
