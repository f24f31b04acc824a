//! What a controller sees and the built-in controllers, for Python: the
//! [`PyMeasurement`] every controller is called with (the Python agent's
//! `Measurement`: `goal_bearing`, `contact`), and [`PyBuiltIn`], a built-in
//! controller as a Python callable made from a spawn record.

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use scentswarm_model::controller::{ControlLaw, ControllerKind, VehicleController};
use scentswarm_model::scenario::VehicleId;
use scentswarm_model::{Measurement, NeighbourContact};
use scentswarm_protocol::SpawnRecord;

/// What a vehicle measured at one sample: `goal_bearing` (rad, in [0, 2π),
/// with the noise) and `contact`, the nearest neighbour in range as
/// `(range m, bearing rad)`, or None.
#[pyclass(module = "scentswarm", name = "Measurement", frozen, get_all, eq)]
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct PyMeasurement {
    goal_bearing: f64,
    contact: Option<(f64, f64)>,
}

impl PyMeasurement {
    /// The Python form of `m`.
    pub(crate) fn of(m: &Measurement) -> Self {
        Self {
            goal_bearing: m.goal_bearing,
            contact: m.contact.map(|c| (c.range_m, c.bearing)),
        }
    }

    fn model(&self) -> Measurement {
        Measurement {
            goal_bearing: self.goal_bearing,
            contact: self
                .contact
                .map(|(range_m, bearing)| NeighbourContact { range_m, bearing }),
        }
    }
}

#[pymethods]
impl PyMeasurement {
    #[new]
    #[pyo3(signature = (goal_bearing, contact=None))]
    fn new(goal_bearing: f64, contact: Option<(f64, f64)>) -> Self {
        Self {
            goal_bearing,
            contact,
        }
    }

    fn __repr__(&self) -> String {
        let contact = self
            .contact
            .map_or_else(|| "None".into(), |(r, a)| format!("({r:?}, {a:?})"));
        format!(
            "Measurement(goal_bearing={:?}, contact={contact})",
            self.goal_bearing
        )
    }
}

/// A built-in controller of one vehicle, made from its spawn record: called
/// with a Measurement, it returns the wheel speeds (u1, u2), m/s, exactly as
/// the built-in agent computes them (the Kalman controller keeps its filter
/// between calls).
#[pyclass(module = "scentswarm", name = "BuiltInController")]
#[derive(Debug)]
pub(crate) struct PyBuiltIn {
    law: ControlLaw,
    state: VehicleController,
    kind: ControllerKind,
}

#[pymethods]
impl PyBuiltIn {
    /// `kind` (exact, fuzzy, kalman, fuzzy-fixed) for the vehicle of
    /// `spawn_record`, the world's JSON for it.
    #[new]
    fn new(spawn_record: &str, kind: &str) -> PyResult<Self> {
        let kind: ControllerKind = kind.parse().map_err(PyValueError::new_err)?;
        let id = serde_json::from_str::<serde_json::Value>(spawn_record)
            .ok()
            .and_then(|v| v.get("id").and_then(serde_json::Value::as_u64))
            .and_then(|id| u32::try_from(id).ok())
            .ok_or_else(|| PyValueError::new_err("the spawn record has no vehicle id"))?;
        let mut record = SpawnRecord::decode(spawn_record.as_bytes(), VehicleId(id))
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        record.controller = kind;
        let (law, state) = record
            .controller()
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        Ok(Self { law, state, kind })
    }

    fn __call__(&mut self, m: PyRef<'_, PyMeasurement>) -> (f64, f64) {
        let u = self.law.command(&mut self.state, &m.model());
        (u.left, u.right)
    }

    fn __repr__(&self) -> String {
        format!("BuiltInController({:?})", self.kind.name())
    }
}
