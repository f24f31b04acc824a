//! One fault as the code uses it ([`FaultSpec`]) and as files and JSON spell it
//! ([`FaultFields`]); the conversion between them is the fault's whole check.

use serde::{Deserialize, Serialize};

/// What a fault does.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FaultKind {
    /// Each message is lost with `probability`.
    Loss,
    /// Gilbert–Elliott: per message the link goes bad with `p`, good again with
    /// `r`; messages are lost with `loss_bad` (1) in the bad state and
    /// `loss_good` (0) in the good one.
    Burst,
    /// Each message arrives `samples` late, plus a uniform 0..=`jitter_samples`.
    Delay,
    /// Each message arrives twice with `probability`.
    Duplicate,
    /// Each message has `bits` (1) random bits flipped with `probability`.
    Corrupt,
    /// The target vehicles are cut off.
    Partition,
}

/// Parses a lower-case name the way a scenario file spells it.
fn parse_name<T: serde::de::DeserializeOwned>(
    s: &str,
    what: &str,
    names: &str,
) -> Result<T, String> {
    serde_json::from_value(serde_json::Value::String(s.to_string()))
        .map_err(|_| format!("no {what} '{s}' ({names})"))
}

impl std::str::FromStr for FaultKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        parse_name(
            s,
            "fault kind",
            "loss, burst, delay, duplicate, corrupt, partition",
        )
    }
}

impl std::str::FromStr for Direction {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        parse_name(s, "direction", "sense, cmd, both")
    }
}

/// Which messages a fault touches.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Direction {
    /// World → agent.
    Sense,
    /// Agent → world.
    Cmd,
    /// Both.
    #[default]
    Both,
}

impl Direction {
    /// Whether messages on `d` are touched.
    pub fn covers(self, d: Link) -> bool {
        matches!(
            (self, d),
            (Direction::Both, _) | (Direction::Sense, Link::Sense) | (Direction::Cmd, Link::Cmd)
        )
    }
}

/// The direction of one message.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Link {
    /// A Sense, world → agent.
    Sense,
    /// A Cmd, agent → world.
    Cmd,
}

impl Link {
    /// 0 for Sense, 1 for Cmd.
    pub fn index(self) -> usize {
        match self {
            Link::Sense => 0,
            Link::Cmd => 1,
        }
    }
}

/// A probability, in [0, 1].
#[derive(Debug, Clone, Copy, PartialEq, PartialOrd, Serialize, Deserialize)]
pub struct Probability(f64);

impl Probability {
    /// Never.
    pub const ZERO: Probability = Probability(0.0);
    /// Always.
    pub const ONE: Probability = Probability(1.0);

    /// `x` if it is in [0, 1].
    pub fn new(x: f64) -> Option<Self> {
        (0.0..=1.0).contains(&x).then_some(Self(x))
    }

    /// The value.
    pub fn get(self) -> f64 {
        self.0
    }
}

/// What a fault does to each message it touches, with only its own parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Effect {
    /// Lost with `probability`.
    Loss {
        /// Per message.
        probability: Probability,
    },
    /// Gilbert–Elliott: per message the link goes bad with `p` and good again
    /// with `r` (> 0); lost with `loss_bad` in the bad state, `loss_good` in the good.
    Burst {
        /// Good → bad, per message.
        p: Probability,
        /// Bad → good, per message (greater than 0: a bad state ends).
        r: Probability,
        /// Loss in the bad state (default 1).
        loss_bad: Probability,
        /// Loss in the good state (default 0).
        loss_good: Probability,
    },
    /// Arrives `samples` (1 to 1000) late, plus a uniform 0..=`jitter_samples` (at most 1000).
    Delay {
        /// Samples late.
        samples: u32,
        /// Extra samples late, uniform.
        jitter_samples: u32,
    },
    /// Arrives twice with `probability`.
    Duplicate {
        /// Per message.
        probability: Probability,
    },
    /// Has `bits` (1 to 64) random bits flipped with `probability`.
    Corrupt {
        /// Per message.
        probability: Probability,
        /// Bits flipped.
        bits: u32,
    },
    /// Never arrives: the vehicle is cut off.
    Partition,
}

impl Effect {
    /// Its kind.
    pub fn kind(&self) -> FaultKind {
        match self {
            Effect::Loss { .. } => FaultKind::Loss,
            Effect::Burst { .. } => FaultKind::Burst,
            Effect::Delay { .. } => FaultKind::Delay,
            Effect::Duplicate { .. } => FaultKind::Duplicate,
            Effect::Corrupt { .. } => FaultKind::Corrupt,
            Effect::Partition => FaultKind::Partition,
        }
    }
}

/// Which vehicles a fault touches.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Target {
    /// Every vehicle.
    All,
    /// These vehicle ids (at least one).
    Ids(Vec<u32>),
    /// This share of the vehicles, in (0, 1], picked from the seed.
    Fraction(f64),
}

/// When a fault is in force.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Window {
    /// Start, simulated seconds from the run's start (finite, ≥ 0).
    pub start_s: f64,
    /// Length, seconds (finite, > 0); to the end of the run when absent.
    pub duration_s: Option<f64>,
}

impl Window {
    /// From the start of the run to its end.
    pub const WHOLE_RUN: Window = Window {
        start_s: 0.0,
        duration_s: None,
    };
}

/// One fault: what it does, to which messages of which vehicles, and when.
///
/// Its serde form is structural, for the world's checkpoints; files and JSON
/// spell a fault as [`FaultFields`] and come in through `TryFrom`, its checks.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FaultSpec {
    /// What it does.
    pub effect: Effect,
    /// Which messages.
    pub direction: Direction,
    /// Which vehicles.
    pub target: Target,
    /// When.
    pub window: Window,
}

/// Why a fault is refused: the field, and what is wrong with it.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{field}: {message}")]
pub struct FaultError {
    /// The field as files spell it (`probability`, `ids`, ...).
    pub field: &'static str,
    /// What is wrong.
    pub message: String,
}

fn err<T>(field: &'static str, message: impl Into<String>) -> Result<T, FaultError> {
    Err(FaultError {
        field,
        message: message.into(),
    })
}

impl FaultSpec {
    /// A fault with this effect on both directions of every vehicle, for the whole run.
    pub fn new(effect: Effect) -> Self {
        Self {
            effect,
            direction: Direction::Both,
            target: Target::All,
            window: Window::WHOLE_RUN,
        }
    }

    /// Independent loss with probability `q`.
    pub fn loss(q: f64) -> Result<Self, FaultError> {
        Ok(Self::new(Effect::Loss {
            probability: probability("probability", q)?,
        }))
    }

    /// Gilbert–Elliott loss whose long-run share is `q` (in [0, 1)), bad bursts
    /// lasting `1 / r` messages on average (all lost) and no loss in the good state.
    pub fn burst_with_mean(q: f64, r: f64) -> Result<Self, FaultError> {
        let p = if q >= 1.0 { 1.0 } else { q * r / (1.0 - q) }.min(1.0);
        FaultFields {
            p: Some(p),
            r: Some(r),
            ..FaultFields::of(FaultKind::Burst)
        }
        .try_into()
    }

    /// Its kind.
    pub fn kind(&self) -> FaultKind {
        self.effect.kind()
    }

    /// Checks that every id it targets is one of the run's `ids`.
    pub fn check_ids(&self, ids: &[u32]) -> Result<(), FaultError> {
        match &self.target {
            Target::Ids(list) => match list.iter().find(|id| !ids.contains(id)) {
                Some(bad) => err("ids", format!("no vehicle has id {bad}")),
                None => Ok(()),
            },
            _ => Ok(()),
        }
    }
}

/// One fault as a scenario's `[[faults]]` table or a JSON fault list spells it:
/// flat, each parameter optional. [`FaultSpec::try_from`] checks it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultFields {
    /// What it does.
    pub kind: FaultKind,
    /// Which messages (`both`).
    #[serde(default)]
    pub direction: Direction,
    /// Only these vehicles (default: all).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ids: Option<Vec<u32>>,
    /// Only this share of the vehicles, chosen at random from the seed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fraction: Option<f64>,
    /// When it starts, simulated seconds (0).
    #[serde(default)]
    pub start_s: f64,
    /// How long it lasts, seconds (to the end of the run when absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub duration_s: Option<f64>,
    /// Loss, duplicate, corrupt: probability per message.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub probability: Option<f64>,
    /// Burst: probability per message of going from good to bad.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub p: Option<f64>,
    /// Burst: probability per message of going from bad to good.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub r: Option<f64>,
    /// Burst: loss in the bad state (1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub loss_bad: Option<f64>,
    /// Burst: loss in the good state (0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub loss_good: Option<f64>,
    /// Delay: samples.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub samples: Option<u32>,
    /// Delay: extra samples, uniform in 0..=jitter (0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub jitter_samples: Option<u32>,
    /// Corrupt: bits flipped per corrupted message (1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bits: Option<u32>,
}

impl FaultFields {
    /// A fault of this kind with no parameters given.
    pub fn of(kind: FaultKind) -> Self {
        Self {
            kind,
            direction: Direction::Both,
            ids: None,
            fraction: None,
            start_s: 0.0,
            duration_s: None,
            probability: None,
            p: None,
            r: None,
            loss_bad: None,
            loss_good: None,
            samples: None,
            jitter_samples: None,
            bits: None,
        }
    }

    fn kind_name(&self) -> &'static str {
        match self.kind {
            FaultKind::Loss => "loss",
            FaultKind::Burst => "burst",
            FaultKind::Delay => "delay",
            FaultKind::Duplicate => "duplicate",
            FaultKind::Corrupt => "corrupt",
            FaultKind::Partition => "partition",
        }
    }

    /// A parameter this kind needs.
    fn needed<T>(&self, name: &'static str, v: Option<T>) -> Result<T, FaultError> {
        v.map_or_else(
            || err(name, format!("a {} fault needs {name}", self.kind_name())),
            Ok,
        )
    }

    /// Refuses every parameter that is given but not in `allowed`.
    fn only(&self, allowed: &[&str]) -> Result<(), FaultError> {
        let given = [
            ("probability", self.probability.is_some()),
            ("p", self.p.is_some()),
            ("r", self.r.is_some()),
            ("loss_bad", self.loss_bad.is_some()),
            ("loss_good", self.loss_good.is_some()),
            ("samples", self.samples.is_some()),
            ("jitter_samples", self.jitter_samples.is_some()),
            ("bits", self.bits.is_some()),
        ];
        match given
            .iter()
            .find(|(name, present)| *present && !allowed.contains(name))
        {
            Some((name, _)) => err(
                name,
                format!("does not apply to a {} fault", self.kind_name()),
            ),
            None => Ok(()),
        }
    }

    fn effect(&self) -> Result<Effect, FaultError> {
        let prob = |name, v: Option<f64>, default: Probability| match v {
            None => Ok(default),
            Some(x) => probability(name, x),
        };
        Ok(match self.kind {
            FaultKind::Loss | FaultKind::Duplicate | FaultKind::Corrupt => {
                let probability =
                    probability("probability", self.needed("probability", self.probability)?)?;
                match self.kind {
                    FaultKind::Loss => {
                        self.only(&["probability"])?;
                        Effect::Loss { probability }
                    }
                    FaultKind::Duplicate => {
                        self.only(&["probability"])?;
                        Effect::Duplicate { probability }
                    }
                    _ => {
                        self.only(&["probability", "bits"])?;
                        let bits = self.bits.unwrap_or(1);
                        if !(1..=64).contains(&bits) {
                            return err("bits", "must be 1 to 64");
                        }
                        Effect::Corrupt { probability, bits }
                    }
                }
            }
            FaultKind::Burst => {
                self.only(&["p", "r", "loss_bad", "loss_good"])?;
                let p = probability("p", self.needed("p", self.p)?)?;
                let r = probability("r", self.needed("r", self.r)?)?;
                if r.get() == 0.0 {
                    return err("r", "must be greater than 0 (a bad state must end)");
                }
                Effect::Burst {
                    p,
                    r,
                    loss_bad: prob("loss_bad", self.loss_bad, Probability::ONE)?,
                    loss_good: prob("loss_good", self.loss_good, Probability::ZERO)?,
                }
            }
            FaultKind::Delay => {
                self.only(&["samples", "jitter_samples"])?;
                let samples = self.needed("samples", self.samples)?;
                match samples {
                    0 => return err("samples", "must be at least 1"),
                    s if s > 1000 => return err("samples", format!("at most 1000, got {s}")),
                    _ => {}
                }
                let jitter_samples = self.jitter_samples.unwrap_or(0);
                if jitter_samples > 1000 {
                    return err("jitter_samples", "at most 1000");
                }
                Effect::Delay {
                    samples,
                    jitter_samples,
                }
            }
            FaultKind::Partition => {
                self.only(&[])?;
                Effect::Partition
            }
        })
    }

    fn target(&self) -> Result<Target, FaultError> {
        match (&self.ids, self.fraction) {
            (Some(_), Some(_)) => err("fraction", "give ids or fraction, not both"),
            (Some(v), None) if v.is_empty() => err("ids", "must list at least one vehicle"),
            (Some(v), None) if v.len() > super::MAX_IDS_PER_FAULT => err(
                "ids",
                format!(
                    "{} ids is more than the limit of {}",
                    v.len(),
                    super::MAX_IDS_PER_FAULT
                ),
            ),
            (Some(v), None) => Ok(Target::Ids(v.clone())),
            (None, Some(f)) if !(f > 0.0 && f <= 1.0) => {
                err("fraction", format!("must be in (0, 1], got {f}"))
            }
            (None, Some(f)) => Ok(Target::Fraction(f)),
            (None, None) => Ok(Target::All),
        }
    }

    fn window(&self) -> Result<Window, FaultError> {
        if !(self.start_s.is_finite() && self.start_s >= 0.0) {
            return err(
                "start_s",
                format!("must be 0 or more, got {}", self.start_s),
            );
        }
        if let Some(d) = self.duration_s
            && !(d.is_finite() && d > 0.0)
        {
            return err("duration_s", format!("must be greater than 0, got {d}"));
        }
        Ok(Window {
            start_s: self.start_s,
            duration_s: self.duration_s,
        })
    }
}

fn probability(field: &'static str, x: f64) -> Result<Probability, FaultError> {
    Probability::new(x).map_or_else(
        || err(field, format!("must be a probability in [0, 1], got {x}")),
        Ok,
    )
}

impl TryFrom<FaultFields> for FaultSpec {
    type Error = FaultError;
    fn try_from(f: FaultFields) -> Result<Self, FaultError> {
        Ok(FaultSpec {
            effect: f.effect()?,
            direction: f.direction,
            target: f.target()?,
            window: f.window()?,
        })
    }
}

impl From<FaultSpec> for FaultFields {
    fn from(s: FaultSpec) -> Self {
        let mut f = FaultFields::of(s.kind());
        f.direction = s.direction;
        match s.target {
            Target::All => {}
            Target::Ids(v) => f.ids = Some(v),
            Target::Fraction(x) => f.fraction = Some(x),
        }
        f.start_s = s.window.start_s;
        f.duration_s = s.window.duration_s;
        match s.effect {
            Effect::Loss { probability } | Effect::Duplicate { probability } => {
                f.probability = Some(probability.get());
            }
            Effect::Corrupt { probability, bits } => {
                f.probability = Some(probability.get());
                f.bits = Some(bits);
            }
            Effect::Burst {
                p,
                r,
                loss_bad,
                loss_good,
            } => {
                f.p = Some(p.get());
                f.r = Some(r.get());
                f.loss_bad = Some(loss_bad.get());
                f.loss_good = Some(loss_good.get());
            }
            Effect::Delay {
                samples,
                jitter_samples,
            } => {
                f.samples = Some(samples);
                f.jitter_samples = Some(jitter_samples);
            }
            Effect::Partition => {}
        }
        f
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kinds_and_directions_parse_as_files_spell_them() {
        assert_eq!("partition".parse::<FaultKind>(), Ok(FaultKind::Partition));
        assert_eq!("cmd".parse::<Direction>(), Ok(Direction::Cmd));
        let e = "meteor".parse::<FaultKind>().expect_err("no such kind");
        assert!(e.contains("'meteor'") && e.contains("burst"), "{e}");
    }

    #[test]
    fn bad_faults_name_the_field() {
        let err = |f: FaultFields| FaultSpec::try_from(f).expect_err("invalid").field;
        assert_eq!(err(FaultFields::of(FaultKind::Loss)), "probability");
        assert_eq!(
            err(FaultFields {
                probability: Some(1.5),
                ..FaultFields::of(FaultKind::Loss)
            }),
            "probability"
        );
        assert_eq!(err(FaultFields::of(FaultKind::Delay)), "samples");
        assert_eq!(
            err(FaultFields {
                probability: Some(0.1),
                samples: Some(3),
                ..FaultFields::of(FaultKind::Loss)
            }),
            "samples"
        );
        assert_eq!(
            err(FaultFields {
                ids: Some(vec![1]),
                fraction: Some(0.5),
                ..FaultFields::of(FaultKind::Partition)
            }),
            "fraction"
        );
        assert_eq!(
            err(FaultFields {
                p: Some(0.1),
                r: Some(0.0),
                ..FaultFields::of(FaultKind::Burst)
            }),
            "r"
        );
        let cut = FaultSpec {
            target: Target::Ids(vec![42]),
            ..FaultSpec::new(Effect::Partition)
        };
        assert_eq!(cut.check_ids(&[0, 1]).expect_err("no 42").field, "ids");
        assert!(FaultSpec::burst_with_mean(0.6, 0.25).is_ok());
    }

    #[test]
    fn defaults_are_filled_and_the_flat_form_round_trips() {
        let parse = |json: &str| {
            serde_json::from_str::<FaultFields>(json)
                .map_err(|e| e.to_string())
                .and_then(|f| FaultSpec::try_from(f).map_err(|e| e.to_string()))
        };
        let f = parse(r#"{"kind":"corrupt","probability":0.5}"#).expect("valid");
        assert_eq!(
            f.effect,
            Effect::Corrupt {
                probability: Probability(0.5),
                bits: 1
            }
        );
        let json = serde_json::to_string(&FaultFields::from(f.clone())).expect("json");
        assert_eq!(parse(&json), Ok(f));
        let e = parse(r#"{"kind":"loss"}"#).expect_err("no probability");
        assert!(e.contains("probability"), "{e}");
        assert!(parse(r#"{"kind":"loss","probability":0.1,"colour":1}"#).is_err());
    }
}
