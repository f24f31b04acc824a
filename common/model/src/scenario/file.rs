//! The scenario file format (TOML).
//!
//! ```toml
//! name = "two"
//! seed = 7
//! duration_s = 600
//! sample_period_s = 1
//! controller = "fuzzy"          # for vehicles that do not name one
//! noise = "paper"               # or "none", or a [noise] table
//!
//! [[vehicles]]
//! id = 0
//! x_m = -20
//! y_m = -5
//! theta_deg = 0
//! controller = "exact"
//! ```
//!
//! Instead of `[[vehicles]]`, a `[layout]` table generates them
//! (`kind = "ring"`, `count`, `radius_m`; or `kind = "random"`, `count`, `side_m`).
//! Tables `[goal]`, `[params]`, `[noise]` and `[kalman]` are optional; every field
//! has the paper's default. Unknown fields and out-of-range values are errors
//! that name the file, the line and the field.

use super::{Layout, Scenario, ScenarioError, VehicleId, VehicleSpec, builtin};
use crate::controller::{AndMethod, ControllerKind, KalmanConfig};
use crate::kinematics::{Point, Pose};
use crate::noise::NoiseModel;
use crate::params::VehicleParams;
use serde::de::{self, Deserializer, MapAccess, Visitor};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt;
use std::path::Path;
use toml::Spanned;

/// The goal position.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GoalFile {
    /// x, metres.
    #[serde(deserialize_with = "super::validate::finite")]
    pub x_m: f64,
    /// y, metres.
    #[serde(deserialize_with = "super::validate::finite")]
    pub y_m: f64,
}

/// One `[[vehicles]]` entry.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleFile {
    /// Unique id (0 to 2³²−1).
    pub id: Spanned<u32>,
    /// x of the axle centre, metres.
    #[serde(deserialize_with = "super::validate::finite")]
    pub x_m: f64,
    /// y of the axle centre, metres.
    #[serde(deserialize_with = "super::validate::finite")]
    pub y_m: f64,
    /// Heading, degrees counter-clockwise from the x axis (0 when neither it nor
    /// `theta_rad` is given).
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "finite_opt"
    )]
    pub theta_deg: Option<f64>,
    /// Heading in radians, instead of `theta_deg`. The resolved scenario.toml uses it,
    /// so that reading the file back gives every heading bit for bit.
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "finite_opt"
    )]
    pub theta_rad: Option<Spanned<f64>>,
    /// Controller; the scenario's `controller` when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub controller: Option<ControllerKind>,
}

/// Kind of generated layout.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LayoutKind {
    /// Evenly on a circle around the goal, facing it.
    Ring,
    /// Uniform in a square, seeded.
    Random,
}

/// The `[layout]` table.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LayoutFile {
    /// `ring` or `random`.
    pub kind: LayoutKind,
    /// How many vehicles.
    #[serde(deserialize_with = "super::validate::at_least_one")]
    pub count: u32,
    /// Ring radius, metres (30; ring only).
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "positive_opt"
    )]
    pub radius_m: Option<f64>,
    /// Square side, metres (6·√count, at least 20; random only).
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "positive_opt"
    )]
    pub side_m: Option<f64>,
}

fn positive_opt<'de, D: Deserializer<'de>>(d: D) -> Result<Option<f64>, D::Error> {
    super::validate::positive(d).map(Some)
}

fn finite_opt<'de, D: Deserializer<'de>, T: FiniteValue>(d: D) -> Result<Option<T>, D::Error> {
    T::deserialize_finite(d).map(Some)
}

/// A number, possibly with its span, that must be finite.
trait FiniteValue: Sized {
    fn deserialize_finite<'de, D: Deserializer<'de>>(d: D) -> Result<Self, D::Error>;
}

impl FiniteValue for f64 {
    fn deserialize_finite<'de, D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        super::validate::finite(d)
    }
}

impl FiniteValue for Spanned<f64> {
    fn deserialize_finite<'de, D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let v = Spanned::<f64>::deserialize(d)?;
        if v.get_ref().is_finite() {
            Ok(v)
        } else {
            Err(de::Error::custom(format!(
                "must be a finite number, got {}",
                v.get_ref()
            )))
        }
    }
}

impl LayoutFile {
    fn resolve(&self) -> Result<Layout, (&'static str, String)> {
        match self.kind {
            LayoutKind::Ring => {
                if self.side_m.is_some() {
                    return Err(("layout.side_m", "applies to kind = \"random\" only".into()));
                }
                Ok(Layout::Ring {
                    count: self.count,
                    radius_m: self.radius_m.unwrap_or_else(builtin::default_ring_radius),
                })
            }
            LayoutKind::Random => {
                if self.radius_m.is_some() {
                    return Err(("layout.radius_m", "applies to kind = \"ring\" only".into()));
                }
                Ok(Layout::Random {
                    count: self.count,
                    side_m: self.side_m.unwrap_or(0.0),
                })
            }
        }
    }
}

/// `noise = "paper"`, `noise = "none"`, or a `[noise]` table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NoiseSetting(pub NoiseModel);

impl Serialize for NoiseSetting {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        self.0.serialize(s)
    }
}

impl<'de> Deserialize<'de> for NoiseSetting {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = NoiseSetting;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("\"paper\", \"none\" or a noise table")
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<NoiseSetting, E> {
                preset(v).map(NoiseSetting).ok_or_else(|| {
                    E::custom(format!(
                        "unknown noise preset '{v}' (expected paper or none)"
                    ))
                })
            }
            fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<NoiseSetting, A::Error> {
                NoiseModel::deserialize(de::value::MapAccessDeserializer::new(map))
                    .map(NoiseSetting)
            }
        }
        d.deserialize_any(V)
    }
}

/// The noise preset called `name`: `paper` or `none`.
pub fn preset(name: &str) -> Option<NoiseModel> {
    match name {
        "paper" => Some(NoiseModel::PAPER),
        "none" => Some(NoiseModel::NONE),
        _ => None,
    }
}

fn default_seed() -> u64 {
    1
}
fn default_period() -> f64 {
    1.0
}
fn default_timeout() -> u32 {
    3
}
fn default_max_hold() -> u32 {
    10
}

/// The failsafe's policy as a file names it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FailsafeName {
    /// Spec §5 (the default).
    #[default]
    HoldThenStop,
    /// Hold only as far as the vehicle's range sensor leaves room.
    Clearance,
}

impl FailsafeName {
    /// The policy of this name, with `max_hold_samples` for `clearance`.
    fn policy(self, max_hold_samples: u32) -> super::FailsafePolicy {
        match self {
            FailsafeName::HoldThenStop => super::FailsafePolicy::HoldThenStop,
            FailsafeName::Clearance => super::FailsafePolicy::Clearance { max_hold_samples },
        }
    }

    /// A policy's name and `max_hold_samples` (the default for hold-then-stop).
    fn of(p: super::FailsafePolicy) -> (Self, u32) {
        match p {
            super::FailsafePolicy::HoldThenStop => (FailsafeName::HoldThenStop, default_max_hold()),
            super::FailsafePolicy::Clearance { max_hold_samples } => {
                (FailsafeName::Clearance, max_hold_samples)
            }
        }
    }
}
fn default_noise() -> NoiseSetting {
    NoiseSetting(NoiseModel::PAPER)
}
fn default_controller() -> ControllerKind {
    ControllerKind::Fuzzy
}

/// A scenario file as written.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    /// Name (the file's stem when absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// Seed (1).
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// Duration, seconds: a whole number of sample periods.
    pub duration_s: Spanned<f64>,
    /// Sample period T, seconds (1).
    #[serde(
        default = "default_period",
        deserialize_with = "super::validate::positive"
    )]
    pub sample_period_s: f64,
    /// Controller of vehicles that do not name one (fuzzy).
    #[serde(default = "default_controller")]
    pub controller: ControllerKind,
    /// AND method of the fuzzy controller (prod).
    #[serde(default)]
    pub fuzzy_and: AndMethod,
    /// Samples without a command before the world stops a vehicle (3).
    #[serde(
        default = "default_timeout",
        deserialize_with = "super::validate::at_least_one"
    )]
    pub cmd_timeout_samples: u32,
    /// The failsafe for a vehicle whose command did not come: `hold-then-stop`
    /// (model.md §5, the default) or `clearance` (see [`super::FailsafePolicy`]).
    #[serde(default)]
    pub failsafe: FailsafeName,
    /// Samples without a command after which `clearance` stops a vehicle (10).
    #[serde(
        default = "default_max_hold",
        deserialize_with = "super::validate::at_least_one"
    )]
    pub max_hold_samples: u32,
    /// Goal position (origin).
    #[serde(default)]
    pub goal: GoalFile,
    /// Vehicle parameters (the paper's).
    #[serde(default)]
    pub params: VehicleParams,
    /// Noise (paper).
    #[serde(default = "default_noise")]
    pub noise: NoiseSetting,
    /// EKF tuning (the paper's).
    #[serde(default)]
    pub kalman: KalmanConfig,
    /// A generator for the vehicles, instead of a list.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub layout: Option<Spanned<LayoutFile>>,
    /// The vehicles.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub vehicles: Vec<VehicleFile>,
    /// Network faults, in force from their start for their duration (model.md §6).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub faults: Vec<Spanned<crate::faults::FaultFields>>,
}

/// Reads and validates a scenario file.
pub fn load(path: &Path) -> Result<Scenario, ScenarioError> {
    let file = path.display().to_string();
    let read = |source| ScenarioError::Read {
        file: file.clone(),
        source,
    };
    let len = std::fs::metadata(path).map_err(read)?.len();
    if len > super::MAX_FILE_BYTES {
        return Err(ScenarioError::invalid_at(
            &file,
            "",
            None,
            "file",
            format!(
                "{len} bytes is more than the limit of {} for a scenario file",
                super::MAX_FILE_BYTES
            ),
        ));
    }
    let text = std::fs::read_to_string(path).map_err(read)?;
    let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned());
    parse(&file, &text, stem.as_deref().unwrap_or("scenario"))
}

/// The scenario's faults, each checked against its vehicles' ids, at most
/// [`crate::faults::MAX_FAULTS`] of them.
fn faults_of(
    file: &str,
    text: &str,
    raw: &[Spanned<crate::faults::FaultFields>],
    vehicles: &[VehicleSpec],
) -> Result<Vec<crate::faults::FaultSpec>, ScenarioError> {
    if raw.len() > crate::faults::MAX_FAULTS {
        return Err(ScenarioError::invalid_at(
            file,
            text,
            None,
            "faults",
            format!(
                "{} faults is more than the limit of {}",
                raw.len(),
                crate::faults::MAX_FAULTS
            ),
        ));
    }
    let ids: Vec<u32> = vehicles.iter().map(|v| v.id.0).collect();
    raw.iter()
        .enumerate()
        .map(|(n, f)| {
            crate::faults::FaultSpec::try_from(f.get_ref().clone())
                .and_then(|spec| spec.check_ids(&ids).map(|()| spec))
                .map_err(|e| {
                    let field = format!("faults[{n}].{}", e.field);
                    ScenarioError::invalid_at(file, text, Some(f.span()), field, e.message)
                })
        })
        .collect()
}

/// Parses and validates scenario text; `file` names it in errors.
pub fn parse(file: &str, text: &str, default_name: &str) -> Result<Scenario, ScenarioError> {
    let raw: ScenarioFile =
        toml::from_str(text).map_err(|e| ScenarioError::from_toml(file, text, &e))?;
    let at = |span: std::ops::Range<usize>, field: &str, message: String| {
        ScenarioError::invalid_at(file, text, Some(span), field, message)
    };

    let mut s = Scenario {
        name: raw.name.clone().unwrap_or_else(|| default_name.to_string()),
        seed: raw.seed,
        duration_s: *raw.duration_s.get_ref(),
        sample_period_s: raw.sample_period_s,
        goal: Point::new(raw.goal.x_m, raw.goal.y_m),
        params: raw.params,
        fuzzy_and: raw.fuzzy_and,
        noise: raw.noise.0,
        kalman: raw.kalman,
        cmd_timeout_samples: raw.cmd_timeout_samples,
        failsafe: raw.failsafe.policy(raw.max_hold_samples),
        default_controller: raw.controller,
        layout: None,
        vehicles: Vec::new(),
        faults: Vec::with_capacity(raw.faults.len()),
    };
    if let Some(l) = &raw.layout {
        let layout = l.get_ref().resolve().map_err(|(f, m)| at(l.span(), f, m))?;
        s.layout = Some(layout);
    }
    if let Err(ScenarioError::Override { message, .. }) = s.check_timing("duration_s") {
        return Err(at(raw.duration_s.span(), "duration_s", message));
    }

    let layout_span = raw.layout.as_ref().map(|l| l.span()).unwrap_or(0..0);
    match (s.layout, raw.vehicles.is_empty()) {
        (Some(layout), true) => {
            s.vehicles = builtin::generate(&layout, &s).map_err(|e| match e {
                ScenarioError::Override { field, message } => {
                    at(layout_span.clone(), &field, message)
                }
                other => other,
            })?;
        }
        (Some(_), false) => {
            return Err(at(
                layout_span,
                "layout",
                "give either [layout] or [[vehicles]], not both".into(),
            ));
        }
        (None, true) => {
            return Err(ScenarioError::invalid_at(
                file,
                text,
                None,
                "vehicles",
                "the scenario has no vehicles: add [[vehicles]] entries or a [layout]",
            ));
        }
        (None, false) => {
            if raw.vehicles.len() > super::MAX_VEHICLES as usize {
                return Err(ScenarioError::invalid_at(
                    file,
                    text,
                    None,
                    "vehicles",
                    format!("more than {} vehicles", super::MAX_VEHICLES),
                ));
            }
            let mut seen: BTreeMap<u32, usize> = BTreeMap::new();
            for (n, v) in raw.vehicles.iter().enumerate() {
                let id = *v.id.get_ref();
                if let Some(first) = seen.insert(id, n) {
                    return Err(at(
                        v.id.span(),
                        &format!("vehicles[{n}].id"),
                        format!("id {id} is already used by vehicles[{first}]"),
                    ));
                }
                let theta = match (v.theta_deg, &v.theta_rad) {
                    (Some(_), Some(rad)) => {
                        return Err(at(
                            rad.span(),
                            &format!("vehicles[{n}].theta_rad"),
                            "give theta_deg or theta_rad, not both".into(),
                        ));
                    }
                    (Some(deg), None) => deg.to_radians(),
                    (None, Some(rad)) => *rad.get_ref(),
                    (None, None) => 0.0,
                };
                s.vehicles.push(VehicleSpec {
                    id: VehicleId(id),
                    pose: Pose {
                        x_c: v.x_m,
                        y_c: v.y_m,
                        theta,
                    },
                    controller: v.controller.unwrap_or(raw.controller),
                });
            }
        }
    }
    s.faults = faults_of(file, text, &raw.faults, &s.vehicles)?;
    if let Err(message) = s.check_fuzzy_fixed() {
        return Err(ScenarioError::invalid_at(
            file,
            text,
            None,
            "controller",
            message,
        ));
    }
    Ok(s)
}

/// The fully resolved scenario as TOML: every field explicit, vehicles listed
/// with headings in radians. Parsing it gives back the same scenario bit for bit.
pub fn to_toml(s: &Scenario) -> String {
    let raw = ScenarioFile {
        name: Some(s.name.clone()),
        seed: s.seed,
        duration_s: Spanned::new(0..0, s.duration_s),
        sample_period_s: s.sample_period_s,
        controller: s.default_controller,
        fuzzy_and: s.fuzzy_and,
        cmd_timeout_samples: s.cmd_timeout_samples,
        failsafe: FailsafeName::of(s.failsafe).0,
        max_hold_samples: FailsafeName::of(s.failsafe).1,
        goal: GoalFile {
            x_m: s.goal.x,
            y_m: s.goal.y,
        },
        params: s.params,
        noise: NoiseSetting(s.noise),
        kalman: s.kalman,
        layout: None,
        vehicles: s
            .vehicles
            .iter()
            .map(|v| VehicleFile {
                id: Spanned::new(0..0, v.id.0),
                x_m: v.pose.x_c,
                y_m: v.pose.y_c,
                theta_deg: None,
                theta_rad: Some(Spanned::new(0..0, v.pose.theta)),
                controller: Some(v.controller),
            })
            .collect(),
        faults: s
            .faults
            .iter()
            .map(|f| Spanned::new(0..0, f.clone().into()))
            .collect(),
    };
    // Every field is a plain number, string or table: serialising cannot fail.
    toml::to_string(&raw).unwrap_or_else(|e| format!("# cannot write the scenario: {e}\n"))
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = r#"
name = "two"
seed = 7
duration_s = 20
noise = "none"

[[vehicles]]
id = 0
x_m = -20
y_m = -5
theta_deg = 0

[[vehicles]]
id = 1
x_m = -20
y_m = 5
theta_deg = 90
controller = "kalman"
"#;

    fn err(text: &str) -> ScenarioError {
        parse("test.toml", text, "t").expect_err("must be rejected")
    }

    #[test]
    fn good_file_loads() {
        let s = parse("test.toml", GOOD, "t").expect("valid");
        assert_eq!(s.vehicles.len(), 2);
        assert_eq!(s.vehicles[1].controller, ControllerKind::Kalman);
        assert_eq!(s.vehicles[0].controller, ControllerKind::Fuzzy);
        assert_eq!(s.noise, NoiseModel::NONE);
        assert_eq!(s.sample_count(), 20);
    }

    #[test]
    fn resolved_toml_round_trips() {
        let s = parse("test.toml", GOOD, "t").expect("valid");
        let again = parse("resolved.toml", &to_toml(&s), "t").expect("resolved file is valid");
        assert_eq!(to_toml(&again), to_toml(&s));
        let multi = builtin::multi();
        assert_eq!(
            parse("m.toml", &to_toml(&multi), "m")
                .expect("valid")
                .vehicles,
            multi.vehicles
        );
    }

    fn assert_names(e: &ScenarioError, field: &str, line: usize) {
        let shown = e.to_string();
        assert!(shown.starts_with("test.toml:"), "{shown}");
        match e {
            ScenarioError::Invalid {
                field: f, line: l, ..
            } => {
                assert!(f.contains(field), "field {f} should name {field}: {shown}");
                assert_eq!(*l, line, "{shown}");
            }
            other => panic!("unexpected {other}"),
        }
    }

    #[test]
    fn every_error_names_its_field_and_line() {
        let cases: &[(&str, &str, usize)] = &[
            (
                "duration_s = 10\nbogus = 1\n[layout]\nkind = \"ring\"\ncount = 3\n",
                "bogus",
                2,
            ),
            (
                "duration_s = -5\n[layout]\nkind = \"ring\"\ncount = 3\n",
                "duration_s",
                1,
            ),
            (
                "duration_s = 10.5\n[layout]\nkind = \"ring\"\ncount = 3\n",
                "duration_s",
                1,
            ),
            (
                "duration_s = 10\nsample_period_s = 0\n[layout]\nkind = \"ring\"\ncount = 3\n",
                "sample_period_s",
                2,
            ),
            (
                "duration_s = 10\n[params]\nv_max_m_s = -1\n[layout]\nkind = \"ring\"\ncount = 3\n",
                "v_max_m_s",
                3,
            ),
            (
                "duration_s = 10\n[params]\nwheel_bas_m = 1\n[layout]\nkind = \"ring\"\ncount = 3\n",
                "params",
                3,
            ),
            (
                "duration_s = 10\nnoise = \"loud\"\n[layout]\nkind = \"ring\"\ncount = 3\n",
                "noise",
                2,
            ),
            (
                "duration_s = 10\n[noise]\ngoal_bearing_deg = -3\n[layout]\nkind = \"ring\"\ncount = 3\n",
                "goal_bearing_deg",
                3,
            ),
            (
                "duration_s = 10\ncontroller = \"pid\"\n[layout]\nkind = \"ring\"\ncount = 3\n",
                "controller",
                2,
            ),
            (
                "duration_s = 10\n[layout]\nkind = \"ring\"\ncount = 0\n",
                "count",
                4,
            ),
            (
                "duration_s = 10\n[layout]\nkind = \"spiral\"\ncount = 3\n",
                "layout.kind",
                3,
            ),
            (
                "duration_s = 10\n[layout]\nkind = \"ring\"\ncount = 3\nside_m = 4\n",
                "layout.side_m",
                2,
            ),
            (
                "duration_s = 10\n[[vehicles]]\nid = 0\nx_m = 1\ny_m = 1\n[[vehicles]]\nid = 0\nx_m = 2\ny_m = 2\n",
                "vehicles[1].id",
                7,
            ),
            (
                "duration_s = 10\n[[vehicles]]\nid = -1\nx_m = 1\ny_m = 1\n",
                "id",
                3,
            ),
            (
                "duration_s = 10\n[[vehicles]]\nid = 1\nx_m = nan\ny_m = 1\n",
                "x_m",
                4,
            ),
            (
                "duration_s = 10\n[[vehicles]]\nid = 1\ny_m = 1\n",
                "vehicles",
                2,
            ),
            (
                "duration_s = 10\n[kalman]\ninitial_var = 0\n[layout]\nkind = \"ring\"\ncount = 3\n",
                "initial_var",
                3,
            ),
            (
                "duration_s = 10\ncmd_timeout_samples = 0\n[layout]\nkind = \"ring\"\ncount = 3\n",
                "cmd_timeout_samples",
                2,
            ),
            ("duration_s = 10\n", "vehicles", 1),
            ("[layout]\nkind = \"ring\"\ncount = 3\n", "(top level)", 1),
        ];
        for (text, field, line) in cases {
            let e = err(text);
            assert_names(&e, field, *line);
        }
    }
}
