//! The spawn record: everything an agent needs to run its vehicle's controller,
//! served by the world at `swarm/{run}/world/spawn/{id}` as JSON.

use crate::wire::WIRE_VERSION;
use scentswarm_model::controller::{
    AndMethod, ControlLaw, ControllerKind, KalmanConfig, VehicleController,
};
use scentswarm_model::kinematics::Pose;
use scentswarm_model::params::VehicleParams;
use scentswarm_model::scenario::{Scenario, VehicleId};
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Why a spawn record is refused.
#[derive(Debug, Error, PartialEq)]
pub enum SpawnError {
    /// Not a spawn record (bad JSON, a missing or unknown field, a bad value).
    #[error("malformed spawn record: {0}")]
    Malformed(String),
    /// A record for another vehicle.
    #[error("spawn record is for vehicle {got}, not {want}")]
    WrongVehicle {
        /// The id in the record.
        got: VehicleId,
        /// The id asked for.
        want: VehicleId,
    },
    /// The vehicle's controller is someone else's.
    #[error(
        "vehicle {0}'s controller is external: start an agent of your own for it (PROTOCOL.md), not the built-in one"
    )]
    External(VehicleId),
    /// Another wire version.
    #[error("the world speaks wire version {got}, this agent {WIRE_VERSION}")]
    WrongVersion {
        /// The world's version.
        got: u16,
    },
}

/// What the world tells an agent about its vehicle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpawnRecord {
    /// Wire version the world speaks.
    pub wire_version: u16,
    /// The vehicle.
    pub id: VehicleId,
    /// Its controller.
    pub controller: ControllerKind,
    /// Vehicle parameters.
    pub params: VehicleParams,
    /// AND method of the fuzzy controller.
    pub fuzzy_and: AndMethod,
    /// EKF tuning.
    pub kalman: KalmanConfig,
    /// Sample period T, s.
    pub sample_period_s: f64,
    /// The EKF's prior: the vehicle's initial pose relative to the goal (before the
    /// configured prior error, which the filter adds itself).
    pub ekf_prior: Pose,
}

impl SpawnRecord {
    /// Decodes the JSON record of vehicle `id` strictly: unknown fields, bad
    /// values (parameters are checked as a scenario's are), another vehicle or
    /// another wire version are refused.
    pub fn decode(bytes: &[u8], id: VehicleId) -> Result<Self, SpawnError> {
        let r: SpawnRecord =
            serde_json::from_slice(bytes).map_err(|e| SpawnError::Malformed(e.to_string()))?;
        if r.id != id {
            return Err(SpawnError::WrongVehicle {
                got: r.id,
                want: id,
            });
        }
        if r.wire_version != WIRE_VERSION {
            return Err(SpawnError::WrongVersion {
                got: r.wire_version,
            });
        }
        Ok(r)
    }

    /// The record of vehicle `id` of a scenario, if it has one.
    pub fn of(s: &Scenario, id: VehicleId) -> Option<Self> {
        let v = s.vehicles.iter().find(|v| v.id == id)?;
        Some(Self {
            wire_version: WIRE_VERSION,
            id,
            controller: v.controller,
            params: s.params,
            fuzzy_and: s.fuzzy_and,
            kalman: s.kalman,
            sample_period_s: s.sample_period_s,
            ekf_prior: s.pose_relative_to_goal(&v.pose),
        })
    }

    /// The control law and the vehicle's fresh controller state; the error
    /// says so when the record's controller is `external` (no built-in agent
    /// runs it).
    pub fn controller(&self) -> Result<(ControlLaw, VehicleController), SpawnError> {
        let law = ControlLaw::new(
            self.params,
            self.fuzzy_and,
            self.kalman,
            self.sample_period_s,
        );
        let state = law
            .spawn(self.controller, self.ekf_prior)
            .ok_or(SpawnError::External(self.id))?;
        Ok((law, state))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use scentswarm_model::scenario::builtin;

    #[test]
    fn json_round_trips_bit_for_bit() {
        let mut s = builtin::multi();
        s.vehicles[3].pose.x_c = 0.1 + 0.2; // not exactly representable in decimal
        let r = SpawnRecord::of(&s, VehicleId(3)).expect("vehicle 3 exists");
        let json = serde_json::to_string(&r).expect("serialises");
        let back: SpawnRecord = serde_json::from_str(&json).expect("parses");
        assert_eq!(back, r);
        assert_eq!(back.ekf_prior.x_c.to_bits(), r.ekf_prior.x_c.to_bits());
        assert!(SpawnRecord::of(&s, VehicleId(99)).is_none());
    }

    /// The JSON Schema of PROTOCOL.md names every field a record has, at every
    /// level, and every controller and AND a record can carry.
    #[test]
    fn the_schema_matches_the_record() {
        use serde_json::Value;
        let schema: Value = serde_json::from_str(include_str!("../spawn-record.schema.json"))
            .expect("spawn-record.schema.json");
        fn check(record: &Value, schema: &Value, at: &str) {
            let Value::Object(fields) = record else {
                return;
            };
            let mut have: Vec<&str> = fields.keys().map(String::as_str).collect();
            let mut required: Vec<&str> = schema["required"]
                .as_array()
                .unwrap_or_else(|| panic!("{at}: no required list"))
                .iter()
                .filter_map(Value::as_str)
                .collect();
            let mut properties: Vec<&str> = schema["properties"]
                .as_object()
                .unwrap_or_else(|| panic!("{at}: no properties"))
                .keys()
                .map(String::as_str)
                .collect();
            have.sort_unstable();
            required.sort_unstable();
            properties.sort_unstable();
            assert_eq!(have, required, "{at}: required fields");
            assert_eq!(have, properties, "{at}: properties");
            assert_eq!(schema["additionalProperties"], false, "{at}");
            for (k, v) in fields {
                check(v, &schema["properties"][k], &format!("{at}.{k}"));
            }
        }
        let r = SpawnRecord::of(&builtin::multi(), VehicleId(3)).expect("vehicle 3");
        check(&serde_json::to_value(&r).expect("json"), &schema, "record");
        let names = |k: &str| -> Vec<String> {
            schema["properties"][k]["enum"]
                .as_array()
                .expect("enum")
                .iter()
                .filter_map(|v| v.as_str().map(str::to_string))
                .collect()
        };
        let mut kinds: Vec<String> = scentswarm_model::controller::ControllerKind::BUILT_IN
            .iter()
            .map(|k| k.name().to_string())
            .collect();
        kinds.push(
            scentswarm_model::controller::ControllerKind::External
                .name()
                .to_string(),
        );
        assert_eq!(names("controller"), kinds);
        assert_eq!(names("fuzzy_and"), ["prod", "min"]);
        assert_eq!(
            schema["properties"]["wire_version"]["const"],
            u64::from(WIRE_VERSION)
        );
    }
}
