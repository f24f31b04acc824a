//! Controllers written in Python, in process: a [`Boundary`] that hands the
//! chosen vehicles' measurements to Python functions, one sample at a time,
//! and the other vehicles' to their built-in controllers.
//!
//! A Python controller sees what an agent process sees: the measurement is
//! carried by a Sense and taken back out of it as every agent does
//! (`measurement_of`, its angles wrapped), and its answer is checked and
//! limited as the world's intake limits a Cmd (clamped to v_max). So a
//! function gives the same run in process as behind `scentswarm up --external`.

use crate::controllers::PyMeasurement;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyTuple;
use scentswarm_model::controller::{ControlLaw, VehicleController};
use scentswarm_model::scenario::{Scenario, VehicleId};
use scentswarm_model::{Measurement, WheelSpeeds};
use scentswarm_protocol::measurement_of;
use scentswarm_protocol::wire::Sense;
use scentswarm_records::{Event, RunMetrics};
use scentswarm_world::World;
use scentswarm_world::inprocess::control_law;
use scentswarm_world::record::Recorder;
use scentswarm_world::stepper::{Arrival, Boundary, Exchange, Stepper};
use std::sync::atomic::{AtomicBool, Ordering};

/// Why a run from Python stopped before its end.
pub(crate) enum Stop {
    /// A controller raised, or answered what is not two finite wheel speeds.
    Python(PyErr),
    /// A record could not be kept.
    Io(std::io::Error),
}

impl From<std::io::Error> for Stop {
    fn from(e: std::io::Error) -> Self {
        Stop::Io(e)
    }
}

/// The boundary: Python functions for some vehicles, built-in controllers for
/// the others (none for an `external` vehicle nobody drives).
struct Hooked {
    law: ControlLaw,
    built_in: Vec<Option<VehicleController>>,
    hooks: Vec<Option<Py<PyAny>>>,
    ids: Vec<u32>,
    v_max: f64,
    /// The first error a controller gave; the run stops after its sample.
    error: Option<PyErr>,
}

/// Runs scenario `s` (without faults) with `hooks[i]` driving vehicle `i`
/// where given, recording into `rec`.
pub(crate) fn run(
    s: &Scenario,
    hooks: Vec<Option<Py<PyAny>>>,
    rec: &mut dyn Recorder,
    interrupted: &AtomicBool,
) -> Result<RunMetrics, Stop> {
    let law = control_law(s);
    let built_in = s
        .vehicles
        .iter()
        .zip(&hooks)
        .map(|(v, h)| match h {
            Some(_) => None,
            None => law.spawn(v.controller, s.pose_relative_to_goal(&v.pose)),
        })
        .collect();
    let mut b = Hooked {
        law,
        built_in,
        hooks,
        ids: s.vehicles.iter().map(|v| v.id.0).collect(),
        v_max: s.params.v_max_m_s,
        error: None,
    };
    let mut stepper = Stepper::new(s);
    stepper.start(rec, false)?;
    while stepper.next_tick() <= stepper.last_tick() && !interrupted.load(Ordering::Relaxed) {
        stepper.step(&mut b, rec)?;
        if let Some(e) = b.error.take() {
            return Err(Stop::Python(e));
        }
    }
    Ok(stepper.end(rec, false)?)
}

impl Hooked {
    /// Vehicle `i`'s Python controller's answer to `m` at sample `k`.
    fn ask(
        &self,
        py: Python<'_>,
        hook: &Py<PyAny>,
        i: usize,
        k: u64,
        t: f64,
        m: &Measurement,
    ) -> PyResult<WheelSpeeds> {
        let id = self.ids[i];
        let sense = Sense::of(id, k, t, m);
        let m = measurement_of(&sense, VehicleId(id))
            .map_err(|why| PyValueError::new_err(format!("vehicle {id}: {why}")))?;
        let answer = hook.call1(py, (PyMeasurement::of(&m),)).inspect_err(|e| {
            let note =
                format!("raised by the controller of vehicle {id} at sample {k} (t = {t} s)");
            let _ = e.value(py).call_method1("add_note", (note,));
        })?;
        let (u1, u2) = wheel_speeds(answer.bind(py)).map_err(|why| {
            PyValueError::new_err(format!(
                "vehicle {id} at sample {k}: its controller returned {}: {why}",
                repr(answer.bind(py))
            ))
        })?;
        let u = WheelSpeeds::new(u1, u2);
        Ok(u.clamped(self.v_max).unwrap_or(u))
    }
}

/// `x`'s repr, or what it is when it has none.
fn repr(x: &Bound<'_, PyAny>) -> String {
    x.repr()
        .map_or_else(|_| "an object without a repr".into(), |r| r.to_string())
}

/// Two finite wheel speeds (u1, u2) from a controller's answer: a tuple, or
/// anything else that unpacks into two numbers (a list, a NumPy array), as
/// the Python agent's `u1, u2 = control(m)` takes it.
fn wheel_speeds(answer: &Bound<'_, PyAny>) -> Result<(f64, f64), String> {
    let two = || "a controller returns two wheel speeds (u1, u2), m/s".to_string();
    let items: Vec<Bound<'_, PyAny>> = if let Ok(t) = answer.cast::<PyTuple>() {
        t.iter().take(3).collect()
    } else {
        let iter = answer.try_iter().map_err(|_| two())?;
        iter.take(3).collect::<PyResult<_>>().map_err(|_| two())?
    };
    let [a, b] = <[_; 2]>::try_from(items).map_err(|_| two())?;
    let number = |x: Bound<'_, PyAny>, name: &str| -> Result<f64, String> {
        let v: f64 = x.extract().map_err(|_| format!("{name} is not a number"))?;
        if v.is_finite() {
            Ok(v)
        } else {
            Err(format!("{name} = {v}: wheel speeds are finite numbers"))
        }
    };
    Ok((number(a, "u1")?, number(b, "u2")?))
}

impl Boundary for Hooked {
    fn begin(&mut self, _: u64, _: f64, _: &mut Vec<Event>) {}

    fn exchange(
        &mut self,
        world: &mut World,
        k: u64,
        t: f64,
        arrivals: &mut [Arrival],
        _: &mut Vec<Event>,
    ) -> Exchange {
        let measurements = world.sense();
        for ((a, c), m) in arrivals
            .iter_mut()
            .zip(&mut self.built_in)
            .zip(measurements)
        {
            *a = Arrival {
                command: c.as_mut().map(|c| self.law.command(c, m)),
                ..Arrival::default()
            };
        }
        // The Python controllers, in scenario order, under the GIL for the
        // whole sample (taken once a sample, not once a call).
        self.error = Python::attach(|py| {
            for (i, (hook, m)) in self.hooks.iter().zip(measurements).enumerate() {
                let Some(hook) = hook else { continue };
                match self.ask(py, hook, i, k, t, m) {
                    Ok(u) => arrivals[i].command = Some(u),
                    Err(e) => return Some(e),
                }
            }
            None
        });
        Exchange::Later
    }

    fn collect(&mut self, _: u64, _: f64, _: &mut [Arrival], _: &mut Vec<Event>) {}
}
