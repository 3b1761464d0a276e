//! The thin Python shell around vibrobox-core: one `Engine` class, numpy conversion, error
//! mapping, and the GIL released while events run. The ergonomics live in the Python package
//! (`vibrobox.Simulation`); this layer stays dumb on purpose.

use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1};
use pyo3::create_exception;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyList};
use std::panic::{catch_unwind, AssertUnwindSafe};
use vibrobox_core::{schema, EngineConfig, Error, FieldTable, Frame, Restitution};

create_exception!(
    _core,
    ConfigError,
    PyValueError,
    "A configuration value is invalid; the message names the field. Attributes: key (the engine config field, e.g. diameter or pair_law.r0; vibrobox.config.engine_keys maps it to the user's dotted key), value (as given), allowed (what is allowed instead), all str."
);
create_exception!(
    _core,
    EngineError,
    PyRuntimeError,
    "The engine failed: stall (watchdog), invariant violation, refused checkpoint, or internal error."
);
create_exception!(
    _core,
    CheckpointError,
    EngineError,
    "A checkpoint was refused: not a checkpoint, another format or version, damaged, or inconsistent."
);
create_exception!(
    _core,
    StallError,
    EngineError,
    "Events kept happening without simulated time advancing (the watchdog). Attributes: time [s], events (int), window [s], contact_time (the run's t_c [s], 0 when the TC model is off)."
);
create_exception!(
    _core,
    InternalError,
    EngineError,
    "A bug in vibrobox-core (a Rust panic caught at the boundary); the engine cannot be used further."
);

/// The Python exception for an engine error: its class says what went wrong, its attributes
/// carry the data, its message is the engine's own text.
fn to_py(e: Error) -> PyErr {
    let msg = e.to_string();
    Python::attach(|py| {
        let (err, attrs): (PyErr, Vec<(&str, Py<PyAny>)>) = match e {
            Error::Config { key, value, allowed } => (
                ConfigError::new_err(msg),
                vec![
                    ("key", key.into_pyobject(py)?.into_any().unbind()),
                    ("value", value.into_pyobject(py)?.into_any().unbind()),
                    ("allowed", allowed.into_pyobject(py)?.into_any().unbind()),
                ],
            ),
            Error::Stall { time, events, window, contact_time } => (
                StallError::new_err(msg),
                vec![
                    ("time", time.into_pyobject(py)?.into_any().unbind()),
                    ("events", events.into_pyobject(py)?.into_any().unbind()),
                    ("window", window.into_pyobject(py)?.into_any().unbind()),
                    ("contact_time", contact_time.into_pyobject(py)?.into_any().unbind()),
                ],
            ),
            Error::Checkpoint(_) => (CheckpointError::new_err(msg), vec![]),
            Error::Invariant { .. } => (EngineError::new_err(msg), vec![]),
        };
        let value = err.value(py);
        for (k, v) in attrs {
            value.setattr(k, v)?;
        }
        Ok::<PyErr, PyErr>(err)
    })
    .unwrap_or_else(|e| e)
}

fn panic_message(p: Box<dyn std::any::Any + Send>) -> String {
    p.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".into())
}

/// Runs `f`, turning a Rust panic into an `InternalError` (a panic never crosses into Python).
fn guarded<T>(poisoned: &mut bool, f: impl FnOnce() -> Result<T, Error>) -> PyResult<T> {
    if *poisoned {
        return Err(EngineError::new_err("the engine failed earlier and its state cannot be trusted; start a new one"));
    }
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(r) => r.map_err(to_py),
        Err(p) => {
            *poisoned = true;
            Err(InternalError::new_err(format!("internal error in vibrobox-core: {}", panic_message(p))))
        }
    }
}

/// The engine of either dimension: disks (2D) or spheres (3D), as the config says.
enum AnyEngine {
    Disks(vibrobox_core::Engine),
    Spheres(vibrobox_core::Engine3d),
}

/// `on!(engine, e => expr)`: `expr` with `e` bound to the engine of whichever dimension it is.
macro_rules! on {
    ($engine:expr, $e:ident => $body:expr) => {
        match $engine {
            AnyEngine::Disks($e) => $body,
            AnyEngine::Spheres($e) => $body,
        }
    };
}

impl AnyEngine {
    fn new(cfg: EngineConfig) -> Result<Self, Error> {
        Ok(match cfg.dimensions {
            3 => AnyEngine::Spheres(vibrobox_core::Engine3d::new_3d(cfg)?),
            _ => AnyEngine::Disks(vibrobox_core::Engine::new(cfg)?),
        })
    }

    fn from_frame(cfg: EngineConfig, start: &Frame) -> Result<Self, Error> {
        Ok(match cfg.dimensions {
            3 => AnyEngine::Spheres(vibrobox_core::Engine3d::from_frame(cfg, start)?),
            _ => AnyEngine::Disks(vibrobox_core::Engine::from_frame(cfg, start)?),
        })
    }

    fn load_checkpoint(data: &[u8]) -> Result<Self, Error> {
        Ok(match vibrobox_core::checkpoint::raw::dimensions(data)? {
            3 => AnyEngine::Spheres(vibrobox_core::Engine3d::load_checkpoint(data)?),
            _ => AnyEngine::Disks(vibrobox_core::Engine::load_checkpoint(data)?),
        })
    }
}

/// The event-driven engine. Construct it from the resolved engine config as JSON.
#[pyclass(module = "vibrobox._core")]
struct Engine {
    inner: AnyEngine,
    poisoned: bool,
}

fn frame_dict<'py>(py: Python<'py>, f: &Frame) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("time", f.time)?;
    d.set_item("piston_z", f.piston_z)?;
    d.set_item("x", PyArray1::from_slice(py, &f.x))?;
    d.set_item("z", PyArray1::from_slice(py, &f.z))?;
    d.set_item("vx", PyArray1::from_slice(py, &f.vx))?;
    d.set_item("vz", PyArray1::from_slice(py, &f.vz))?;
    if !f.y.is_empty() {
        // 3D: y, vy and the ω vector per sphere, shape (N, 3).
        d.set_item("y", PyArray1::from_slice(py, &f.y))?;
        d.set_item("vy", PyArray1::from_slice(py, &f.vy))?;
        d.set_item("omega", PyArray1::from_slice(py, &f.omega).reshape([f.x.len(), 3])?)?;
    } else {
        d.set_item("omega", PyArray1::from_slice(py, &f.omega))?;
    }
    Ok(d)
}

fn columns_dict<'py>(py: Python<'py>, t: &FieldTable) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (name, values) in &t.columns {
        d.set_item(name, PyArray1::from_slice(py, values))?;
    }
    Ok(d)
}

#[pymethods]
impl Engine {
    #[new]
    fn new(config_json: &str) -> PyResult<Self> {
        let mut poisoned = false;
        let inner = guarded(&mut poisoned, || {
            let cfg = EngineConfig::from_json(config_json)?;
            cfg.preflight_memory()?;
            AnyEngine::new(cfg)
        })?;
        Ok(Engine { inner, poisoned })
    }

    /// A new engine at t = 0 whose particles start in `state`: a dict of 1-D float arrays `x`,
    /// `z`, `vx`, `vz`, `omega` (3D: also `y`, `vy`, and `omega` the N × 3 components
    /// flattened), such as a run's last snapshot. Every value is verified first (a ConfigError
    /// on `initial_state` says what is wrong).
    #[staticmethod]
    fn from_state(config_json: &str, state: &Bound<'_, PyDict>) -> PyResult<Self> {
        let column = |name: &str| -> PyResult<Vec<f64>> {
            match state.get_item(name)? {
                Some(v) => v.extract::<Vec<f64>>(),
                None => Ok(Vec::new()),
            }
        };
        let frame = Frame {
            time: 0.0,
            piston_z: 0.0,
            x: column("x")?,
            y: column("y")?,
            z: column("z")?,
            vx: column("vx")?,
            vy: column("vy")?,
            vz: column("vz")?,
            omega: column("omega")?,
        };
        let mut poisoned = false;
        let inner = guarded(&mut poisoned, || {
            let cfg = EngineConfig::from_json(config_json)?;
            cfg.preflight_memory()?;
            AnyEngine::from_frame(cfg, &frame)
        })?;
        Ok(Engine { inner, poisoned })
    }

    /// Processes events with time <= `until` [s], at most `max_events` of them; True when the
    /// clock reached `until`. The GIL is released meanwhile.
    fn advance(&mut self, py: Python<'_>, until: f64, max_events: u64) -> PyResult<bool> {
        let Engine { inner, poisoned } = self;
        py.detach(|| guarded(poisoned, || on!(inner, e => e.advance(until, max_events))))
    }

    /// Simulated time [s]; t = 0 is the piston's lowest point.
    #[getter]
    fn time(&self) -> f64 {
        on!(&self.inner, e => e.time())
    }

    /// End of the measurement, warm-up + measurement [s].
    #[getter]
    fn end_time(&self) -> f64 {
        on!(&self.inner, e => e.end_time())
    }

    /// Event counts since t = 0 (ints), named as in `observables()`, table "counters".
    fn counters<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (k, v) in on!(&self.inner, e => e.counter_values()) {
            d.set_item(k, v)?;
        }
        Ok(d)
    }

    /// Time averages with standard errors (`_err` twins) and the run's counters, named as in
    /// `observables()`, table "summary": counts are ints, everything else float.
    fn summary<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (k, v) in on!(&self.inner, e => e.summary()) {
            if schema::summary_kind(&k) == Some(schema::Kind::Count) {
                d.set_item(k, v as u64)?;
            } else {
                d.set_item(k, v)?;
            }
        }
        Ok(d)
    }

    /// Equal-length numpy columns, one row per sample (warm-up included).
    fn timeseries<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = on!(&self.inner, e => e.timeseries());
        let d = PyDict::new(py);
        d.set_item("time", PyArray1::from_slice(py, &s.time))?;
        d.set_item("piston_phase", PyArray1::from_slice(py, &s.piston_phase))?;
        d.set_item("piston_z", PyArray1::from_slice(py, &s.piston_z))?;
        d.set_item("kinetic_energy", PyArray1::from_slice(py, &s.kinetic_energy))?;
        d.set_item("rotational_energy", PyArray1::from_slice(py, &s.rotational_energy))?;
        d.set_item("potential_energy", PyArray1::from_slice(py, &s.potential_energy))?;
        d.set_item("pair_collisions", PyArray1::from_slice(py, &s.pair_collisions))?;
        d.set_item("lid_momentum", PyArray1::from_slice(py, &s.lid_momentum))?;
        d.set_item("piston_momentum", PyArray1::from_slice(py, &s.piston_momentum))?;
        d.set_item("measuring", PyArray1::from_slice(py, &s.measuring))?;
        Ok(d)
    }

    /// Height profiles: time-averaged (1-D) and phase-resolved (2-D, [phase, bin]).
    fn profiles<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let p = on!(&self.inner, e => e.profiles());
        let d = PyDict::new(py);
        let bins = p.z.len();
        let rows = p.phase.len();
        let as_2d = |v: &[f64]| -> PyResult<Bound<'py, PyArray2<f64>>> {
            let rows_v: Vec<Vec<f64>> = if rows == 0 { vec![] } else { v.chunks(bins).map(|c| c.to_vec()).collect() };
            if rows == 0 {
                return Ok(PyArray2::zeros(py, [0, bins], false));
            }
            PyArray2::from_vec2(py, &rows_v).map_err(|e| EngineError::new_err(e.to_string()))
        };
        d.set_item("z", PyArray1::from_slice(py, &p.z))?;
        d.set_item("density", PyArray1::from_slice(py, &p.density))?;
        d.set_item("kinetic_energy", PyArray1::from_slice(py, &p.kinetic_energy))?;
        d.set_item("phase", PyArray1::from_slice(py, &p.phase))?;
        d.set_item("phase_density", as_2d(&p.phase_density)?)?;
        d.set_item("phase_kinetic_energy", as_2d(&p.phase_kinetic_energy)?)?;
        // Mixtures: [species][bin], flat (empty for one species).
        d.set_item("species_density", PyArray1::from_slice(py, &p.species_density))?;
        d.set_item("species_kinetic_energy", PyArray1::from_slice(py, &p.species_kinetic_energy))?;
        Ok(d)
    }

    /// The current state: x, z, vx, vz, omega (numpy) and time, piston_z.
    fn snapshot<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        frame_dict(py, &on!(&self.inner, e => e.frame()))
    }

    /// The snapshots recorded at the requested times.
    fn snapshots<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let l = PyList::empty(py);
        for f in on!(&self.inner, e => e.frames()) {
            l.append(frame_dict(py, f)?)?;
        }
        Ok(l)
    }

    /// The velocity histograms as long-form columns (numpy; `component` a list of str), or None
    /// when the config does not ask for them.
    fn velocities<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let Some(t) = on!(&self.inner, e => e.velocity_table()) else { return Ok(None) };
        let d = PyDict::new(py);
        d.set_item("band", PyArray1::from_slice(py, &t.band))?;
        d.set_item("z_min", PyArray1::from_slice(py, &t.z_min))?;
        d.set_item("z_max", PyArray1::from_slice(py, &t.z_max))?;
        d.set_item("component", PyList::new(py, &t.component)?)?;
        d.set_item("v_lo", PyArray1::from_slice(py, &t.v_lo))?;
        d.set_item("v_hi", PyArray1::from_slice(py, &t.v_hi))?;
        d.set_item("v", PyArray1::from_slice(py, &t.v))?;
        d.set_item("density", PyArray1::from_slice(py, &t.density))?;
        d.set_item("count", PyArray1::from_slice(py, &t.count))?;
        d.set_item("samples", PyArray1::from_slice(py, &t.samples))?;
        d.set_item("outside", PyArray1::from_slice(py, &t.outside))?;
        d.set_item("mean", PyArray1::from_slice(py, &t.mean))?;
        d.set_item("variance", PyArray1::from_slice(py, &t.variance))?;
        d.set_item("kurtosis", PyArray1::from_slice(py, &t.kurtosis))?;
        Ok(Some(d))
    }

    /// The coarse-grained fields, time-averaged with `_err` columns, as numpy columns in
    /// order, or None when the config does not ask for them.
    fn fields<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        on!(&self.inner, e => e.field_table()).map(|t| columns_dict(py, &t)).transpose()
    }

    /// The coarse-grained fields by piston phase (no rows without phase bins), or None when
    /// the config does not ask for them.
    fn fields_phase<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        on!(&self.inner, e => e.field_phase_table()).map(|t| columns_dict(py, &t)).transpose()
    }

    /// Verifies the invariants (overlaps, containment, calendar); raises EngineError if broken.
    fn check(&mut self) -> PyResult<()> {
        let Engine { inner, poisoned } = self;
        guarded(poisoned, || on!(inner, e => e.check()))
    }

    /// Bytes of memory held by the engine.
    fn memory_bytes(&self) -> usize {
        on!(&self.inner, e => e.memory_bytes())
    }

    /// Heap memory held by the engine, by part (particles, stamps, slots, grid, calendar,
    /// measurement, observers, frames) [bytes].
    fn heap_bytes<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (name, bytes) in on!(&self.inner, e => e.heap_bytes()).parts() {
            d.set_item(name, bytes)?;
        }
        Ok(d)
    }

    /// The whole engine state as checkpoint bytes (versioned; see `load_checkpoint`).
    fn save_checkpoint<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyBytes>> {
        let Engine { inner, poisoned } = self;
        let bytes = guarded(poisoned, || on!(inner, e => e.save_checkpoint()))?;
        Ok(PyBytes::new(py, &bytes))
    }

    /// An engine continuing exactly from checkpoint bytes, after its checksum and a structural
    /// validation of the whole state; anything else (another format or version, damage, an
    /// inconsistent state) is refused with a CheckpointError saying what is wrong.
    #[staticmethod]
    fn load_checkpoint(data: &[u8]) -> PyResult<Self> {
        let mut poisoned = false;
        let inner = guarded(&mut poisoned, || AnyEngine::load_checkpoint(data))?;
        Ok(Engine { inner, poisoned })
    }

    /// The resolved engine config, as JSON.
    fn config_json(&self) -> String {
        serde_json::to_string(on!(&self.inner, e => e.config())).expect("the config serialises")
    }
}

/// The engine's own restitution coefficient r(v) of a law, at each impact speed [m/s].
///
/// `law_json` is the JSON of the engine's `Restitution` form, one of
/// `{"law": "constant", "restitution": r}` (r in (0, 1]) or
/// `{"law": "mcnamara-falcon", "r0": r0, "v0": v0}` (r0 in (0, 1], v0 > 0 in m/s; paper Eq. (1)).
/// Returns a float64 array of r, one per speed. A malformed or out-of-range law raises
/// `ConfigError`.
#[pyfunction]
fn restitution<'py>(py: Python<'py>, law_json: &str, speeds: PyReadonlyArray1<'py, f64>) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let law: Restitution =
        serde_json::from_str(law_json).map_err(|e| to_py(Error::config("law", law_json, &format!("not a restitution law: {e}"))))?;
    law.validate("law").map_err(to_py)?;
    let r: Vec<f64> = speeds.as_array().iter().map(|&v| law.coefficient(v)).collect();
    Ok(PyArray1::from_vec(py, r))
}

/// Every summary value and counter the engine reports: dicts with keys name, kind ("mean",
/// "count" or "value"; a mean has an `_err` twin in the summary), unit (SI, "" if
/// dimensionless), description and table ("summary" or "counters").
#[pyfunction]
fn observables(py: Python<'_>) -> PyResult<Bound<'_, PyList>> {
    let l = PyList::empty(py);
    for o in schema::OBSERVABLES {
        let d = PyDict::new(py);
        d.set_item("name", o.name)?;
        d.set_item("kind", o.kind.as_str())?;
        d.set_item("unit", o.unit)?;
        d.set_item("description", o.description)?;
        d.set_item("table", o.table.as_str())?;
        l.append(d)?;
    }
    Ok(l)
}

/// The rough upper bound of the memory a run of this engine config (JSON) will hold [bytes];
/// raises ConfigError for an invalid config.
#[pyfunction]
fn memory_estimate(config_json: &str) -> PyResult<u64> {
    let cfg = EngineConfig::from_json(config_json).map_err(to_py)?;
    Ok(cfg.memory_estimate_bytes().ceil() as u64)
}

/// The numeric bounds the engine enforces, per engine config field: {field: {"min", "min_inclusive",
/// "max", "max_inclusive", "unit"}} (inf where unbounded; finite values are required).
#[pyfunction]
fn limits(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let out = PyDict::new(py);
    for l in vibrobox_core::LIMITS {
        let d = PyDict::new(py);
        d.set_item("min", l.min)?;
        d.set_item("min_inclusive", l.min_inclusive)?;
        d.set_item("max", l.max)?;
        d.set_item("max_inclusive", l.max_inclusive)?;
        d.set_item("unit", l.unit)?;
        out.set_item(l.field, d)?;
    }
    Ok(out)
}

/// vibrobox's compiled engine.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("ConfigError", m.py().get_type::<ConfigError>())?;
    m.add("EngineError", m.py().get_type::<EngineError>())?;
    m.add("CheckpointError", m.py().get_type::<CheckpointError>())?;
    m.add("StallError", m.py().get_type::<StallError>())?;
    m.add("InternalError", m.py().get_type::<InternalError>())?;
    m.add("PanicException", m.py().get_type::<pyo3::panic::PanicException>())?;
    m.add_class::<Engine>()?;
    m.add_function(wrap_pyfunction!(restitution, m)?)?;
    m.add_function(wrap_pyfunction!(observables, m)?)?;
    m.add_function(wrap_pyfunction!(memory_estimate, m)?)?;
    m.add_function(wrap_pyfunction!(limits, m)?)?;
    Ok(())
}
