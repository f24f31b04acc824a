//! `scentswarm._native`: the engine of `scentswarm sim` as a CPython
//! extension (the `scentswarm` package, world/python, wraps it): scenarios
//! with the command line's checks and error sentences, the in-process
//! simulation with the GIL released, its run as NumPy arrays and as a run
//! directory byte for byte the one `scentswarm sim` writes, controllers
//! written in Python, and the fuzzy controller's exports.

mod columns;
mod controllers;
mod hooked;
mod run;

use anyhow::Context as _;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use scentswarm_model::VehicleParams;
use scentswarm_model::controller::ControllerKind;
use scentswarm_model::controller::fuzzy_export::{to_fis, to_fll};
use scentswarm_model::controller::{AndMethod, ExactController, FuzzyController, fuzzy_c};
use scentswarm_model::scenario::{Scenario, builtin, file};
use scentswarm_protocol::SpawnRecord;
use scentswarm_world::scenario_args::{self, NoiseArg, ScenarioArgs};
use std::path::PathBuf;

/// A Python `ValueError` carrying `e`'s whole chain, as the command line
/// prints it after `scentswarm: `.
fn value_error(e: &anyhow::Error) -> PyErr {
    PyValueError::new_err(format!("{e:#}"))
}

/// The changes a scenario takes from Python, named as the keywords are
/// (the command line's flags without their dashes).
#[derive(Debug, Default, Clone)]
struct Changes<'a> {
    controller: Option<&'a str>,
    agents: Option<u32>,
    seed: Option<u64>,
    noise: Option<&'a str>,
    duration: Option<f64>,
}

impl Changes<'_> {
    /// The command line's arguments for these changes to scenario `name`.
    fn args(&self, name: &str) -> anyhow::Result<ScenarioArgs> {
        let controller = self
            .controller
            .map(|c| {
                c.parse::<ControllerKind>()
                    .map_err(|e| anyhow::anyhow!("controller='{c}': {e}"))
            })
            .transpose()?;
        let noise = self
            .noise
            .map(|n| match n {
                "paper" => Ok(NoiseArg::Paper),
                "none" => Ok(NoiseArg::None),
                other => Err(anyhow::anyhow!(
                    "noise='{other}': no such noise preset (paper, none)"
                )),
            })
            .transpose()?;
        if let Some(n) = self.agents
            && !(1..=1_000_000).contains(&n)
        {
            anyhow::bail!("agents={n}: a swarm has from 1 to 1000000 vehicles");
        }
        Ok(ScenarioArgs {
            scenario: name.to_string(),
            controller,
            agents: self.agents,
            seed: self.seed,
            noise,
            duration: self.duration,
        })
    }
}

/// A complete, checked scenario: a built-in one or a TOML file, with the
/// command line's changes (`controller`, `agents`, `seed`, `noise`,
/// `duration`) applied and checked as `scentswarm sim` checks them.
#[pyclass(module = "scentswarm", name = "Scenario", frozen)]
#[derive(Debug, Clone)]
struct PyScenario {
    inner: Scenario,
}

impl PyScenario {
    /// Scenario `base` (named `name` as the command line's `--scenario`)
    /// with `changes`, or the ValueError of the first thing wrong.
    fn changed(base: anyhow::Result<Scenario>, name: &str, changes: &Changes) -> PyResult<Self> {
        base.and_then(|s| scenario_args::adjust(s, &changes.args(name)?))
            .map(|inner| Self { inner })
            .map_err(|e| value_error(&e))
    }
}

#[pymethods]
impl PyScenario {
    /// A built-in scenario (single, multi, ring, random), changed as asked.
    #[staticmethod]
    #[pyo3(signature = (name, *, controller=None, agents=None, seed=None, noise=None, duration=None))]
    fn builtin(
        name: &str,
        controller: Option<&str>,
        agents: Option<u32>,
        seed: Option<u64>,
        noise: Option<&str>,
        duration: Option<f64>,
    ) -> PyResult<Self> {
        let changes = Changes {
            controller,
            agents,
            seed,
            noise,
            duration,
        };
        let s = builtin::by_name(name).with_context(|| {
            format!(
                "'{name}': no such built-in scenario ({})",
                builtin::NAMES.join(", ")
            )
        });
        Self::changed(s.and_then(|s| Ok(s?)), name, &changes)
    }

    /// A scenario TOML file, changed as asked; a bad file raises ValueError
    /// with the file, line and field, as `scentswarm validate` says it.
    #[staticmethod]
    #[pyo3(signature = (path, *, controller=None, agents=None, seed=None, noise=None, duration=None))]
    fn load(
        path: PathBuf,
        controller: Option<&str>,
        agents: Option<u32>,
        seed: Option<u64>,
        noise: Option<&str>,
        duration: Option<f64>,
    ) -> PyResult<Self> {
        let changes = Changes {
            controller,
            agents,
            seed,
            noise,
            duration,
        };
        let name = path.display().to_string();
        Self::changed(file::load(&path).map_err(Into::into), &name, &changes)
    }

    /// This scenario with another seed, duration or noise (what `sim`'s
    /// keywords change), checked again.
    #[pyo3(signature = (*, seed=None, noise=None, duration=None))]
    fn adjusted(
        &self,
        seed: Option<u64>,
        noise: Option<&str>,
        duration: Option<f64>,
    ) -> PyResult<Self> {
        let changes = Changes {
            seed,
            noise,
            duration,
            ..Changes::default()
        };
        changes
            .args(&self.inner.name)
            .and_then(|a| scenario_args::adjust(self.inner.clone(), &a))
            .map(|inner| Self { inner })
            .map_err(|e| value_error(&e))
    }

    /// Its name.
    #[getter]
    fn name(&self) -> &str {
        &self.inner.name
    }

    /// The seed of its noise (and of a random layout).
    #[getter]
    fn seed(&self) -> u64 {
        self.inner.seed
    }

    /// Simulated duration, s.
    #[getter]
    fn duration_s(&self) -> f64 {
        self.inner.duration_s
    }

    /// Sample period T, s.
    #[getter]
    fn sample_period_s(&self) -> f64 {
        self.inner.sample_period_s
    }

    /// The scent source (x, y), m.
    #[getter]
    fn goal(&self) -> (f64, f64) {
        (self.inner.goal.x, self.inner.goal.y)
    }

    /// The vehicles' ids, in scenario order.
    #[getter]
    fn ids(&self) -> Vec<u32> {
        self.inner.vehicles.iter().map(|v| v.id.0).collect()
    }

    /// Each vehicle's controller, by id.
    #[getter]
    fn controllers(&self) -> Vec<(u32, &'static str)> {
        let v = &self.inner.vehicles;
        v.iter().map(|v| (v.id.0, v.controller.name())).collect()
    }

    /// Whether the scenario has network faults.
    #[getter]
    fn has_faults(&self) -> bool {
        !self.inner.faults.is_empty()
    }

    /// The resolved scenario as TOML (the run directory's scenario.toml).
    fn to_toml(&self) -> String {
        file::to_toml(&self.inner)
    }

    /// The spawn record of vehicle `id` (PROTOCOL.md §4), as the world serves it.
    fn spawn_record(&self, id: u32) -> PyResult<String> {
        let r = SpawnRecord::of(&self.inner, scentswarm_model::scenario::VehicleId(id))
            .ok_or_else(|| PyValueError::new_err(format!("the scenario has no vehicle {id}")))?;
        serde_json::to_string(&r).map_err(|e| PyValueError::new_err(e.to_string()))
    }

    fn __len__(&self) -> usize {
        self.inner.vehicles.len()
    }

    fn __repr__(&self) -> String {
        let s = &self.inner;
        format!(
            "Scenario({:?}: {} vehicles, {} samples of {} s, seed {})",
            s.name,
            s.vehicles.len(),
            s.sample_count(),
            s.sample_period_s,
            s.seed
        )
    }
}

/// The fuzzy controller with the default parameters and AND `and`.
fn fuzzy(and: &str) -> PyResult<(FuzzyController, VehicleParams)> {
    let and: AndMethod = and.parse().map_err(PyValueError::new_err)?;
    let params = VehicleParams::default();
    Ok((
        FuzzyController::new(&ExactController::new(params), and),
        params,
    ))
}

/// The fuzzy controller as a MATLAB/Octave `.fis` file (`scentswarm export --format fis`).
#[pyfunction]
#[pyo3(signature = (and_method="prod"))]
fn export_fis(and_method: &str) -> PyResult<String> {
    let (f, p) = fuzzy(and_method)?;
    Ok(to_fis(&f, p.v_max_m_s))
}

/// The fuzzy controller as a fuzzylite `.fll` file (`scentswarm export --format fll`).
#[pyfunction]
#[pyo3(signature = (and_method="prod"))]
fn export_fll(and_method: &str) -> PyResult<String> {
    let (f, p) = fuzzy(and_method)?;
    Ok(to_fll(&f, p.v_max_m_s))
}

/// The fixed-point C99 controller (`scentswarm export --format c`): {file name: text}.
#[pyfunction]
#[pyo3(signature = (and_method="prod"))]
fn export_c<'py>(py: Python<'py>, and_method: &str) -> PyResult<Bound<'py, PyDict>> {
    let (f, p) = fuzzy(and_method)?;
    let c = fuzzy_c::to_c(&f, p.v_max_m_s).map_err(|e| PyValueError::new_err(e.to_string()))?;
    let d = PyDict::new(py);
    d.set_item(fuzzy_c::HEADER_FILE, c.header)?;
    d.set_item(fuzzy_c::SOURCE_FILE, c.source)?;
    Ok(d)
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("WIRE_VERSION", scentswarm_protocol::wire::WIRE_VERSION)?;
    m.add(
        "TRAJECTORY_HEADER",
        scentswarm_records::trajectory::TRAJECTORY_HEADER,
    )?;
    m.add_class::<PyScenario>()?;
    m.add_class::<run::PyRun>()?;
    m.add_class::<controllers::PyMeasurement>()?;
    m.add_class::<controllers::PyBuiltIn>()?;
    m.add_function(wrap_pyfunction!(run::run, m)?)?;
    m.add_function(wrap_pyfunction!(run::time_rust, m)?)?;
    m.add_function(wrap_pyfunction!(export_fis, m)?)?;
    m.add_function(wrap_pyfunction!(export_fll, m)?)?;
    m.add_function(wrap_pyfunction!(export_c, m)?)?;
    Ok(())
}
