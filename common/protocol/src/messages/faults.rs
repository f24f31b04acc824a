//! The fault list of a running world: what a get on `swarm/{run}/ctl/faults`
//! answers ([`FaultList`]) and what a put there carries ([`FaultProfile`]).

use scentswarm_model::faults::{FaultFields, FaultSpec};
use serde::{Deserialize, Serialize};

/// One fault of the list, as the world reports it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FaultEntry {
    /// Index in the current list.
    pub index: usize,
    /// Whether it is in force now.
    pub active: bool,
    /// The fault (start and duration in simulated seconds from the run's start).
    #[serde(flatten)]
    pub fault: FaultFields,
}

/// The answer to a get on `ctl/faults`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FaultList {
    /// The world's current sample.
    pub tick: u64,
    /// Its faults.
    pub faults: Vec<FaultEntry>,
}

/// The body of a put on `ctl/faults`: the whole list of faults, times in
/// simulated seconds from the run's start.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultProfile {
    /// The faults, in the flat form files use.
    pub faults: Vec<FaultFields>,
}

/// The largest put on `ctl/faults`, bytes (a partition of 65 536 vehicles fits).
pub const MAX_FAULT_PUT_BYTES: usize = 1024 * 1024;
pub use scentswarm_model::faults::{MAX_FAULTS, MAX_IDS_PER_FAULT};

/// Why a put on `ctl/faults` is refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ProfileError {
    /// Over one of the limits; nothing of it is read further.
    #[error("{what}: {got} is more than the limit of {limit}")]
    TooLarge {
        /// What is too large.
        what: String,
        /// How large it is.
        got: usize,
        /// The limit.
        limit: usize,
    },
    /// Not a fault list at all.
    #[error("not a fault list: {0}")]
    Malformed(String),
    /// Fault `index` is invalid.
    #[error("faults[{index}].{source}")]
    Fault {
        /// Its index.
        index: usize,
        /// What is wrong.
        source: scentswarm_model::faults::FaultError,
    },
}

impl FaultProfile {
    /// A put's body for these faults.
    pub fn of(faults: &[FaultSpec]) -> Self {
        Self {
            faults: faults.iter().cloned().map(FaultFields::from).collect(),
        }
    }

    /// Decodes a put strictly, within the limits ([`MAX_FAULT_PUT_BYTES`],
    /// [`MAX_FAULTS`], [`MAX_IDS_PER_FAULT`]), and checks every fault against
    /// the run's `ids`.
    pub fn decode(bytes: &[u8], ids: &[u32]) -> Result<Vec<FaultSpec>, ProfileError> {
        if bytes.len() > MAX_FAULT_PUT_BYTES {
            return Err(ProfileError::TooLarge {
                what: "a fault list put (bytes)".into(),
                got: bytes.len(),
                limit: MAX_FAULT_PUT_BYTES,
            });
        }
        let p: FaultProfile =
            serde_json::from_slice(bytes).map_err(|e| ProfileError::Malformed(e.to_string()))?;
        check_sizes(&p.faults)?;
        p.faults
            .into_iter()
            .enumerate()
            .map(|(index, f)| {
                FaultSpec::try_from(f)
                    .and_then(|spec| spec.check_ids(ids).map(|()| spec))
                    .map_err(|source| ProfileError::Fault { index, source })
            })
            .collect()
    }
}

/// The fault list's length against [`MAX_FAULTS`] (each fault's ids are
/// held to [`MAX_IDS_PER_FAULT`] as it is checked).
pub fn check_sizes(faults: &[FaultFields]) -> Result<(), ProfileError> {
    if faults.len() > MAX_FAULTS {
        return Err(ProfileError::TooLarge {
            what: "faults (entries)".into(),
            got: faults.len(),
            limit: MAX_FAULTS,
        });
    }
    Ok(())
}

impl FaultList {
    /// The faults of the list, checked as a put would be (ids aside: the
    /// world already checked those).
    pub fn specs(&self) -> Result<Vec<FaultSpec>, ProfileError> {
        self.faults
            .iter()
            .map(|e| {
                FaultSpec::try_from(e.fault.clone()).map_err(|source| ProfileError::Fault {
                    index: e.index,
                    source,
                })
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use scentswarm_model::faults::{Effect, Target};

    #[test]
    fn puts_are_checked_and_lists_read_back() {
        let cut = FaultSpec {
            target: Target::Ids(vec![3]),
            ..FaultSpec::new(Effect::Partition)
        };
        let body = serde_json::to_vec(&FaultProfile::of(std::slice::from_ref(&cut))).expect("json");
        assert_eq!(FaultProfile::decode(&body, &[1, 3]), Ok(vec![cut.clone()]));
        let e = FaultProfile::decode(&body, &[1, 2]).expect_err("no vehicle 3");
        assert_eq!(e.to_string(), "faults[0].ids: no vehicle has id 3");
        assert!(matches!(
            FaultProfile::decode(b"{\"faults\": 3}", &[1]),
            Err(ProfileError::Malformed(_))
        ));
        let list = FaultList {
            tick: 9,
            faults: vec![FaultEntry {
                index: 0,
                active: true,
                fault: cut.clone().into(),
            }],
        };
        let back: FaultList =
            serde_json::from_str(&serde_json::to_string(&list).expect("json")).expect("parse");
        assert_eq!(back.specs(), Ok(vec![cut]));
    }

    #[test]
    fn a_list_over_its_limits_is_refused_naming_them() {
        let loss = r#"{"kind":"loss","probability":0.1}"#;
        let many = format!("{{\"faults\":[{}]}}", vec![loss; MAX_FAULTS + 1].join(","));
        let e = FaultProfile::decode(many.as_bytes(), &[0]).expect_err("too many");
        assert_eq!(
            e.to_string(),
            "faults (entries): 257 is more than the limit of 256"
        );
        let just = format!("{{\"faults\":[{}]}}", vec![loss; MAX_FAULTS].join(","));
        assert_eq!(
            FaultProfile::decode(just.as_bytes(), &[0]).map(|v| v.len()),
            Ok(MAX_FAULTS)
        );
        let huge = vec![b' '; MAX_FAULT_PUT_BYTES + 1];
        assert!(matches!(
            FaultProfile::decode(&huge, &[0]),
            Err(ProfileError::TooLarge { .. })
        ));
        let ids: Vec<String> = (0..=MAX_IDS_PER_FAULT).map(|i| i.to_string()).collect();
        let wide = format!(
            "{{\"faults\":[{{\"kind\":\"partition\",\"ids\":[{}]}}]}}",
            ids.join(",")
        );
        let e = FaultProfile::decode(wide.as_bytes(), &[0]).expect_err("too many ids");
        assert_eq!(
            e.to_string(),
            "faults[0].ids: 65537 ids is more than the limit of 65536"
        );
    }
}
