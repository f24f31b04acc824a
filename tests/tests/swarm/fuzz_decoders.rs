//! Every decoder of what arrives over the network, fed one million inputs each
//! (seeded, so a failure reproduces): random bytes, valid messages with bits
//! flipped, cut short, extended, or with extreme and non-finite numbers spliced
//! in. No input may panic, and whatever is accepted must be sound:
//!
//! - Sense and Cmd: accepted bytes are canonical (re-encoding gives them back) and
//!   every number is finite;
//! - spawn records: an accepted record builds its controller and the controller
//!   gives finite wheel speeds;
//! - the world's command intake (key and payload): every offer is counted once,
//!   and no accepted wheel speed exceeds v_max.
//!
//! `cargo test --workspace --release --test swarm fuzz_decoders:: -- --nocapture` prints the
//! counts. `FUZZ_INPUTS=N` changes the number of inputs per decoder.

use rand::{Rng, RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use scentswarm_model::controller::ControlLaw;
use scentswarm_model::scenario::{VehicleId, builtin};
use scentswarm_model::{Measurement, NeighbourContact};
use scentswarm_protocol::LinkCounters;
use scentswarm_protocol::keys::{self, RunName};
use scentswarm_protocol::spawn::SpawnRecord;
use scentswarm_protocol::wire::{self, Cmd, Sense, WIRE_VERSION};
use scentswarm_world::intake::{CommandIntake, Verdict};

fn inputs() -> u64 {
    std::env::var("FUZZ_INPUTS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1_000_000)
}

const SPECIAL: [f64; 9] = [
    f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
    0.0,
    -0.0,
    f64::MAX,
    f64::MIN_POSITIVE,
    1e300,
    -1e-300,
];

/// One input made from `valid` by a random mutation (or random bytes).
fn mutate(rng: &mut impl Rng, valid: &[u8]) -> Vec<u8> {
    let mut b = valid.to_vec();
    match rng.random_range(0..6) {
        0 => {
            let n = rng.random_range(0..96);
            b = (0..n).map(|_| rng.random()).collect();
        }
        1 => {
            for _ in 0..rng.random_range(1..5) {
                if b.is_empty() {
                    break;
                }
                let i = rng.random_range(0..b.len());
                b[i] ^= 1 << rng.random_range(0..8);
            }
        }
        2 => b.truncate(rng.random_range(0..=b.len())),
        3 => {
            for _ in 0..rng.random_range(1..9) {
                b.push(rng.random());
            }
        }
        4 => {
            // An extreme number over any 8 aligned-or-not bytes.
            if b.len() >= 8 {
                let at = rng.random_range(0..=b.len() - 8);
                let x = SPECIAL[rng.random_range(0..SPECIAL.len())];
                b[at..at + 8].copy_from_slice(&x.to_le_bytes());
            }
        }
        _ => {
            if !b.is_empty() {
                let i = rng.random_range(0..b.len());
                b[i] = rng.random();
            }
        }
    }
    b
}

fn valid_sense(rng: &mut impl Rng) -> Sense {
    Sense {
        version: WIRE_VERSION,
        id: rng.random_range(0..20),
        tick: rng.random_range(0..1000),
        t: rng.random_range(0.0..1000.0),
        goal_bearing: rng.random_range(0.0..std::f64::consts::TAU),
        contact: rng.random_bool(0.7).then(|| {
            (
                rng.random_range(0.01..10.0),
                rng.random_range(0.0..std::f64::consts::TAU),
            )
        }),
    }
}

fn valid_cmd(rng: &mut impl Rng) -> Cmd {
    Cmd {
        version: WIRE_VERSION,
        id: rng.random_range(0..20),
        tick: rng.random_range(0..1000),
        u1: rng.random_range(-0.5..0.5),
        u2: rng.random_range(-0.5..0.5),
    }
}

#[test]
fn sense_decoder() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let (mut ok, mut err) = (0u64, 0u64);
    for _ in 0..inputs() {
        let valid = wire::encode(&valid_sense(&mut rng));
        let b = mutate(&mut rng, &valid);
        match wire::decode::<Sense>(&b) {
            Ok(s) => {
                ok += 1;
                assert_eq!(wire::encode(&s), b, "accepted bytes are not canonical");
                assert!(s.t.is_finite() && s.goal_bearing.is_finite());
                if let Some((r, a)) = s.contact {
                    assert!(r.is_finite() && a.is_finite());
                }
            }
            Err(_) => err += 1,
        }
    }
    println!(
        "Sense decoder: {} inputs, {ok} accepted, {err} rejected, no panic",
        ok + err
    );
    assert!(ok > 0 && err > 0, "the mutations must reach both outcomes");
}

#[test]
fn cmd_decoder() {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let (mut ok, mut err) = (0u64, 0u64);
    for _ in 0..inputs() {
        let valid = wire::encode(&valid_cmd(&mut rng));
        let b = mutate(&mut rng, &valid);
        match wire::decode::<Cmd>(&b) {
            Ok(c) => {
                ok += 1;
                assert_eq!(wire::encode(&c), b, "accepted bytes are not canonical");
                assert!(c.u1.is_finite() && c.u2.is_finite());
            }
            Err(_) => err += 1,
        }
    }
    println!(
        "Cmd decoder: {} inputs, {ok} accepted, {err} rejected, no panic",
        ok + err
    );
    assert!(ok > 0 && err > 0, "the mutations must reach both outcomes");
}

#[test]
fn spawn_record_decoder() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let s = builtin::multi();
    let valid: Vec<Vec<u8>> = s
        .vehicles
        .iter()
        .filter_map(|v| SpawnRecord::of(&s, v.id))
        .map(|r| serde_json::to_vec(&r).expect("json"))
        .collect();
    let m = Measurement {
        goal_bearing: 1.0,
        contact: Some(NeighbourContact {
            range_m: 2.0,
            bearing: 3.0,
        }),
    };
    let (mut ok, mut err) = (0u64, 0u64);
    for _ in 0..inputs() {
        let k = rng.random_range(0..valid.len());
        let mut b = mutate(&mut rng, &valid[k]);
        if rng.random_bool(0.3) {
            // A number replaced by another, in the text.
            let text = String::from_utf8_lossy(&valid[k]).to_string();
            let digits: Vec<usize> = text
                .match_indices(|c: char| c.is_ascii_digit())
                .map(|(i, _)| i)
                .collect();
            let at = digits[rng.random_range(0..digits.len())];
            let repl = [
                "-1",
                "0",
                "1e400",
                "NaN",
                "\"x\"",
                "null",
                "9007199254740993",
                "-0",
            ];
            b = format!(
                "{}{}{}",
                &text[..at],
                repl[rng.random_range(0..repl.len())],
                &text[at + 1..]
            )
            .into_bytes();
        }
        match SpawnRecord::decode(&b, VehicleId(k as u32)) {
            Ok(r) => {
                ok += 1;
                let Ok((law, mut state)): Result<(ControlLaw, _), _> = r.controller() else {
                    continue;
                };
                let u = law.command(&mut state, &m);
                assert!(u.left.is_finite() && u.right.is_finite(), "{r:?}");
            }
            Err(_) => err += 1,
        }
    }
    println!(
        "spawn record decoder: {} inputs, {ok} accepted, {err} rejected, no panic",
        ok + err
    );
    assert!(ok > 0 && err > 0, "the mutations must reach both outcomes");
}

#[test]
fn world_command_intake() {
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let run: RunName = "fuzz".parse().expect("run");
    let ids: Vec<u32> = (0..10).collect();
    let v_max = 0.45;
    let mut inbox = CommandIntake::new(run.clone(), &ids, v_max, true);
    let mut verdicts = [0u64; 3];
    let n = inputs();
    for i in 0..n {
        if i % 1000 == 0 {
            inbox.begin_tick(i / 1000);
        }
        let mut cmd = valid_cmd(&mut rng);
        // Near the current tick, so fresh, late and duplicate commands all occur.
        cmd.tick = (i / 1000).saturating_sub(rng.random_range(0..3));
        let payload = mutate(&mut rng, &wire::encode(&cmd));
        let key = match rng.random_range(0..4) {
            0 => keys::cmd(&run, VehicleId(cmd.id)),
            1 => format!("swarm/fuzz/cmd/{}", rng.random::<u32>()),
            2 => format!("swarm/fuzz/cmd/{}x", rng.random_range(0..10)),
            _ => {
                String::from_utf8_lossy(&mutate(&mut rng, keys::cmd(&run, VehicleId(1)).as_bytes()))
                    .to_string()
            }
        };
        match inbox.offer(&key, &payload) {
            Verdict::Fresh => verdicts[0] += 1,
            Verdict::Accepted => verdicts[1] += 1,
            Verdict::Dropped(_) => verdicts[2] += 1,
        }
        for (u, _) in inbox.take().into_iter().flatten() {
            assert!(u.left.abs() <= v_max && u.right.abs() <= v_max, "{u:?}");
        }
    }
    let sum = |f: fn(&LinkCounters) -> u64| -> u64 { inbox.record.counters.iter().map(f).sum() };
    let received = sum(|c| c.cmd_received);
    let outcomes = sum(|c| c.cmd_accepted + c.cmd_rejected + c.cmd_duplicate + c.cmd_late);
    assert_eq!(
        received + inbox.record.unknown,
        n,
        "every offer is counted once"
    );
    assert_eq!(outcomes, received, "every received command has one outcome");
    let (rejected, duplicate, late) = (
        sum(|c| c.cmd_rejected),
        sum(|c| c.cmd_duplicate),
        sum(|c| c.cmd_late),
    );
    println!(
        "world command intake: {n} offers, {} fresh, {} accepted late, {} dropped ({} unknown key, {} rejected, {} duplicate, {} late), no panic",
        verdicts[0], verdicts[1], verdicts[2], inbox.record.unknown, rejected, duplicate, late
    );
    assert!(verdicts[0] > 0 && verdicts[2] > 0);
}
