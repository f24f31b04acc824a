//! Running a scenario from Python, and the run it gives back: [`run`] (the
//! GIL released while the engine works), [`PyRun`] (arrays, events, metrics,
//! the run directory).

use crate::PyScenario;
use crate::columns::Columns;
use crate::hooked::{self, Stop};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::exceptions::{PyImportError, PyOSError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use scentswarm_model::scenario::Scenario;
use scentswarm_records::trajectory::TRAJECTORY_HEADER;
use scentswarm_records::{RunMetrics, RunRecorder, TrajectoryRow};
use scentswarm_world::Simulation;
use scentswarm_world::parallel;
use scentswarm_world::record::{NullRecorder, Recorder};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Condvar, Mutex, PoisonError};

/// The pool of `threads` threads (None: one per core), as `sim --threads` takes it.
fn pool(threads: Option<u16>) -> PyResult<rayon::ThreadPool> {
    if let Some(n) = threads
        && !(1..=1024).contains(&n)
    {
        return Err(PyValueError::new_err(format!(
            "threads={n}: from 1 to 1024 threads (as `scentswarm sim --threads`)"
        )));
    }
    parallel::pool(threads.map_or(0, usize::from))
        .map_err(|e| PyOSError::new_err(format!("cannot start the simulation's threads: {e:#}")))
}

/// Each vehicle's Python controller (by index), from `controls` {id: callable}.
fn hooks(s: &Scenario, controls: &Bound<'_, PyDict>) -> PyResult<Vec<Option<Py<PyAny>>>> {
    let mut hooks: Vec<Option<Py<PyAny>>> = s.vehicles.iter().map(|_| None).collect();
    for (id, f) in controls.iter() {
        let id: u32 = id
            .extract()
            .map_err(|_| PyValueError::new_err(format!("controllers: {id} is not a vehicle id")))?;
        let Some(i) = s.vehicles.iter().position(|v| v.id.0 == id) else {
            return Err(PyValueError::new_err(format!(
                "controllers: the scenario has no vehicle {id}"
            )));
        };
        if !f.is_callable() {
            return Err(PyValueError::new_err(format!(
                "controllers: vehicle {id}'s controller is not callable"
            )));
        }
        hooks[i] = Some(f.unbind());
    }
    Ok(hooks)
}

/// Runs `scenario` in process on `threads` threads; `controls` drive the
/// vehicles they name ({id: control(measurement) -> (u1, u2)}); with `record`
/// the run is kept for its arrays and its run directory.
#[pyfunction]
#[pyo3(signature = (scenario, *, threads=None, controls=None, record=true))]
pub(crate) fn run(
    py: Python<'_>,
    scenario: &PyScenario,
    threads: Option<u16>,
    controls: Option<&Bound<'_, PyDict>>,
    record: bool,
) -> PyResult<PyRun> {
    let s = scenario.inner.clone();
    let pool = pool(threads)?;
    let hooks = match controls {
        Some(c) if !c.is_empty() => {
            if !s.faults.is_empty() {
                return Err(PyValueError::new_err(
                    "controllers in Python run the scenario without its faults only: this scenario has [[faults]] (run it with `scentswarm up --external` and the Python agent)",
                ));
            }
            Some(hooks(&s, c)?)
        }
        _ => None,
    };
    let mut columns = record.then(Columns::default);
    let interrupted = AtomicBool::new(false);
    let done = (Mutex::new(false), Condvar::new());
    let outcome = std::thread::scope(|scope| {
        let (s, pool, interrupted, done) = (&s, &pool, &interrupted, &done);
        let columns = &mut columns;
        let worker = scope.spawn(move || {
            let mut null = NullRecorder;
            let rec: &mut (dyn Recorder + Send) = match columns {
                Some(c) => c,
                None => &mut null,
            };
            // On a thread of the pool, as `scentswarm sim` runs it.
            let outcome = pool.install(|| match hooks {
                None => built_in(s, rec, interrupted),
                Some(h) => hooked::run(s, h, rec, interrupted),
            });
            *done.0.lock().unwrap_or_else(PoisonError::into_inner) = true;
            done.1.notify_all();
            outcome
        });
        // Python handles signals on its main thread only: this thread waits
        // without the GIL and looks for Ctrl-C every SIGNALS_EVERY.
        let finished = || {
            let flag = done.0.lock().unwrap_or_else(PoisonError::into_inner);
            let (flag, _) = done
                .1
                .wait_timeout_while(flag, SIGNALS_EVERY, |f| !*f)
                .unwrap_or_else(PoisonError::into_inner);
            *flag
        };
        let mut signal = None;
        while signal.is_none() && !py.detach(finished) {
            if let Err(e) = py.check_signals() {
                interrupted.store(true, Ordering::Relaxed);
                signal = Some(e);
            }
        }
        let outcome = py.detach(|| worker.join()).unwrap_or_else(|_| {
            Err(Stop::Io(std::io::Error::other(
                "the simulation's thread failed",
            )))
        });
        match signal {
            Some(e) => Err(Stop::Python(e)),
            None => outcome,
        }
    });
    let metrics = outcome.map_err(|stop| match stop {
        Stop::Python(e) => e,
        Stop::Io(e) => PyOSError::new_err(format!("the run could not be kept: {e}")),
    })?;
    Ok(PyRun {
        scenario: s,
        metrics,
        columns,
    })
}

/// How often a run looks for Ctrl-C: often enough for a person, rarely
/// enough to cost nothing.
const SIGNALS_EVERY: std::time::Duration = std::time::Duration::from_millis(100);

/// Scenario `s` with its built-in controllers, as `scentswarm sim` runs it,
/// until it ends or `interrupted` is set.
fn built_in(
    s: &Scenario,
    rec: &mut dyn Recorder,
    interrupted: &AtomicBool,
) -> Result<RunMetrics, Stop> {
    let mut sim = Simulation::new(s);
    let go_on = &mut |_, _| !interrupted.load(Ordering::Relaxed);
    Ok(sim.run_while(rec, go_on)?.0)
}

/// Seconds that `scenario` takes in process with no records, driven from
/// Rust alone (what `scentswarm sim` does but write): the benchmark's
/// reference for the Python API's own cost.
#[pyfunction]
#[pyo3(signature = (scenario, *, threads=None))]
pub(crate) fn time_rust(
    py: Python<'_>,
    scenario: &PyScenario,
    threads: Option<u16>,
) -> PyResult<f64> {
    let pool = pool(threads)?;
    let s = &scenario.inner;
    py.detach(|| {
        pool.install(|| {
            let start = std::time::Instant::now();
            Simulation::new(s)
                .run(&mut NullRecorder, &mut |_, _| {})
                .map(|_| start.elapsed().as_secs_f64())
        })
    })
    .map_err(|e| PyOSError::new_err(e.to_string()))
}

/// A finished run: `trajectory` (trajectory.csv's columns as NumPy arrays),
/// `events` (events.jsonl as dicts), `metrics` (metrics.json as a dict), and
/// `save(dir)`, the run directory `scentswarm sim` writes.
#[pyclass(module = "scentswarm", name = "Run", frozen)]
pub(crate) struct PyRun {
    scenario: Scenario,
    metrics: RunMetrics,
    columns: Option<Columns>,
}

impl PyRun {
    fn columns(&self) -> PyResult<&Columns> {
        self.columns.as_ref().ok_or_else(|| {
            PyValueError::new_err(
                "this run was not kept (sim(..., record=False)): only its metrics are",
            )
        })
    }
}

/// The numeric columns of trajectory.csv by name (`range` and `alpha` NaN
/// where the file leaves them empty); `id` and the two flags are not.
fn numeric(name: &str) -> Option<fn(&TrajectoryRow) -> f64> {
    Some(match name {
        "t" => |r| r.t,
        "x_c" => |r| r.x_c,
        "y_c" => |r| r.y_c,
        "theta" => |r| r.theta,
        "x_p" => |r| r.x_p,
        "y_p" => |r| r.y_p,
        "u1" => |r| r.u1,
        "u2" => |r| r.u2,
        "phi" => |r| r.phi,
        "range" => |r| r.range.unwrap_or(f64::NAN),
        "alpha" => |r| r.alpha.unwrap_or(f64::NAN),
        _ => return None,
    })
}

/// One column of trajectory.csv over rows `rows`.
fn column<T: numpy::Element>(
    py: Python<'_>,
    rows: &[TrajectoryRow],
    f: impl Fn(&TrajectoryRow) -> T,
) -> Py<PyAny> {
    let v: Vec<T> = rows.iter().map(f).collect();
    PyArray1::from_vec(py, v).into_any().unbind()
}

#[pymethods]
impl PyRun {
    /// trajectory.csv as a dict of NumPy arrays, one per column (t, id, x_c,
    /// y_c, theta, x_p, y_p, u1, u2, phi, range, alpha, sense_lost, cmd_lost),
    /// one row per vehicle and sample in the file's order; `range` and `alpha`
    /// are NaN where no neighbour was in range (empty in the file).
    #[getter]
    fn trajectory<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let rows: Vec<TrajectoryRow> = self.columns()?.rows().collect();
        let d = PyDict::new(py);
        for name in TRAJECTORY_HEADER.split(',') {
            let col = match (name, numeric(name)) {
                (_, Some(f)) => column(py, &rows, f),
                ("id", _) => column(py, &rows, |r| r.id),
                ("sense_lost", _) => column(py, &rows, |r| r.sense_lost),
                ("cmd_lost", _) => column(py, &rows, |r| r.cmd_lost),
                _ => unreachable!("trajectory.csv has no column {name}"),
            };
            d.set_item(name, col)?;
        }
        Ok(d)
    }

    /// One numeric column of trajectory.csv as a (samples, vehicles) array:
    /// row k is sample k, column i the scenario's i-th vehicle (`ids`).
    fn grid<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let c = self.columns()?;
        let pick = numeric(name).ok_or_else(|| {
            PyValueError::new_err(format!(
                "grid({name:?}): not a numeric column of trajectory.csv (t, x_c, y_c, theta, x_p, y_p, u1, u2, phi, range, alpha)"
            ))
        })?;
        let v: Vec<f64> = c.rows().map(|r| pick(&r)).collect();
        let a = Array2::from_shape_vec((c.samples(), c.ids().len()), v)
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        Ok(a.into_pyarray(py))
    }

    /// The vehicles' ids, in scenario order (the columns of `grid`).
    #[getter]
    fn ids(&self) -> Vec<u32> {
        self.scenario.vehicles.iter().map(|v| v.id.0).collect()
    }

    /// The samples kept (0 when the run was not kept).
    #[getter]
    fn samples(&self) -> usize {
        self.columns.as_ref().map_or(0, Columns::samples)
    }

    /// The scenario as it ran.
    #[getter]
    fn scenario(&self) -> PyScenario {
        PyScenario {
            inner: self.scenario.clone(),
        }
    }

    /// events.jsonl as a list of dicts, in order.
    #[getter]
    fn events<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let loads = py.import("json")?.getattr("loads")?;
        let list = PyList::empty(py);
        for e in self.columns()?.events() {
            let line =
                serde_json::to_string(e).map_err(|e| PyValueError::new_err(e.to_string()))?;
            list.append(loads.call1((line,))?)?;
        }
        Ok(list)
    }

    /// metrics.json as a dict.
    #[getter]
    fn metrics<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let text = serde_json::to_string(&self.metrics)
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        py.import("json")?.getattr("loads")?.call1((text,))
    }

    /// Writes the run directory `dir` (created if missing): the files
    /// `scentswarm sim --out dir` writes for this scenario and seed, byte for
    /// byte, so `scentswarm view`, `check` and `export` read it.
    fn save(&self, py: Python<'_>, dir: PathBuf) -> PyResult<PathBuf> {
        let c = self.columns()?;
        let s = &self.scenario;
        py.detach(|| -> anyhow::Result<()> {
            let mut rec = RunRecorder::create(&dir, s)?;
            c.replay(&mut rec)?;
            rec.finish(&self.metrics, &RunRecorder::title(s), s.goal)?;
            Ok(())
        })
        .map_err(|e| {
            PyOSError::new_err(format!(
                "cannot write the run directory {}: {e:#}",
                dir.display()
            ))
        })?;
        Ok(dir)
    }

    /// trajectory as a pandas DataFrame (needs pandas).
    fn to_pandas<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let pandas = py.import("pandas").map_err(|_| {
            PyImportError::new_err("Run.to_pandas needs pandas: pip install pandas")
        })?;
        pandas.getattr("DataFrame")?.call1((self.trajectory(py)?,))
    }

    fn __repr__(&self) -> String {
        let m = &self.metrics;
        format!(
            "Run({:?}, seed {}: {} vehicles, {} samples kept; {} arrived, {} collisions)",
            self.scenario.name,
            self.scenario.seed,
            self.scenario.vehicles.len(),
            self.samples(),
            m.summary.arrived,
            m.summary.collisions
        )
    }
}
