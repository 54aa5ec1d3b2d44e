//! `dfc._dfc`: the Python package's native module, a thin conversion layer over
//! `dfc::api`. Every call converts its arguments, calls the library and
//! converts the result back; nothing of dfc is implemented here. Rust errors
//! become the exception classes of `dfc` (module docs in `dfc/__init__.py`);
//! a panic inside the library becomes `dfc.InternalError`, never an abort.

use std::collections::BTreeMap;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};

use dfc::api::{self, Diag, Error, Recorded, RunFailed, RunOptions};
use dfc::plan::{Plan as RsPlan, PortDecl};
use dfc::runtime::Simulation as RsSimulation;
use dfc::runtime::StepError;
use dfc::runtime::driver::RunError as RsRunError;
use dfc::trace::{ChannelData, ChannelKind, ChannelSource, ChannelSpec, Event, Metadata, Trace};
use dfc::world::{EventKind, World, WorldError as RsWorldError, WorldEvent};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArrayDyn, PyArrayMethods};
use pyo3::exceptions::PyException;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString, PyTuple};
use pyo3::{create_exception, intern};

create_exception!(
    _dfc,
    DfcError,
    PyException,
    "Base class of every error dfc raises."
);
create_exception!(
    _dfc,
    CheckError,
    DfcError,
    "The architecture does not check; `diagnostics` lists every problem."
);
create_exception!(
    _dfc,
    SetupError,
    DfcError,
    "A run could not start: an unknown world or scenario, ports that do not fit, a bad argument."
);
create_exception!(
    _dfc,
    RunError,
    DfcError,
    "A run stopped before its end (non-finite state, stale sensor, world failure); `run` holds what it recorded, `step` and `t` where it stopped."
);
create_exception!(
    _dfc,
    WorldError,
    RunError,
    "A world written in Python failed: `method`, `port`, `step`; the Python exception is the `__cause__`."
);
create_exception!(
    _dfc,
    TraceError,
    DfcError,
    "A trace could not be read or written."
);
create_exception!(
    _dfc,
    InternalError,
    DfcError,
    "A bug in dfc (a panic in the library); please report it with the message."
);

/// Call `f`, turning a panic into `InternalError`.
fn guard<T>(f: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(p) => {
            let what = p
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "unknown panic".into());
            Err(InternalError::new_err(format!(
                "internal error in dfc: {what}"
            )))
        }
    }
}

/// The exception for a library error.
fn error(py: Python<'_>, e: Error) -> PyErr {
    match e {
        Error::Check(d) => {
            let list = api::diags(&d);
            let err = CheckError::new_err(Error::Check(d).to_string());
            let diags: Vec<Diagnostic> = list.into_iter().map(Diagnostic).collect();
            match diags.into_pyobject(py) {
                Ok(l) => {
                    let _ = err.value(py).setattr("diagnostics", l);
                }
                Err(x) => return x,
            }
            err
        }
        Error::Trace(t) => TraceError::new_err(t.to_string()),
        other => SetupError::new_err(other.to_string()),
    }
}

/// One diagnostic of `dfc check`.
#[pyclass(frozen, module = "dfc", name = "Diagnostic")]
#[derive(Clone)]
struct Diagnostic(Diag);

#[pymethods]
impl Diagnostic {
    /// The stable code, `dfc::unknown-element`.
    #[getter]
    fn code(&self) -> &str {
        self.0.code
    }
    /// `error` or `warning`.
    #[getter]
    fn severity(&self) -> &str {
        self.0.severity
    }
    /// What is wrong.
    #[getter]
    fn message(&self) -> &str {
        &self.0.message
    }
    /// The file it is in (`None` for problems with no place).
    #[getter]
    fn file(&self) -> Option<&str> {
        self.0.file.as_deref()
    }
    /// 1-based line.
    #[getter]
    fn line(&self) -> Option<usize> {
        self.0.line
    }
    /// 1-based column.
    #[getter]
    fn column(&self) -> Option<usize> {
        self.0.column
    }
    /// The words under the primary label.
    #[getter]
    fn label(&self) -> Option<&str> {
        self.0.label.as_deref()
    }
    /// How to fix it.
    #[getter]
    fn hint(&self) -> Option<&str> {
        self.0.hint.as_deref()
    }
    /// Other places that matter: `(file, line, column, message)` each.
    #[getter]
    fn related(&self) -> Vec<(String, usize, usize, String)> {
        self.0.related.clone()
    }
    fn __repr__(&self) -> String {
        let at = match (&self.0.file, self.0.line, self.0.column) {
            (Some(f), Some(l), Some(c)) => format!(" at {f}:{l}:{c}"),
            _ => String::new(),
        };
        format!(
            "<Diagnostic {}[{}]{at}: {}>",
            self.0.severity, self.0.code, self.0.message
        )
    }
    fn __str__(&self) -> String {
        let at = match (&self.0.file, self.0.line, self.0.column) {
            (Some(f), Some(l), Some(c)) => format!("{f}:{l}:{c}: "),
            _ => String::new(),
        };
        let hint = self
            .0
            .hint
            .as_ref()
            .map(|h| format!(" (hint: {h})"))
            .unwrap_or_default();
        format!(
            "{at}{}[{}]: {}{hint}",
            self.0.severity, self.0.code, self.0.message
        )
    }
}

/// `dfc.check(path, world=None)`.
#[pyfunction]
#[pyo3(signature = (path, world=None))]
fn check(py: Python<'_>, path: PathBuf, world: Option<String>) -> PyResult<Vec<Diagnostic>> {
    guard(|| {
        let d = py
            .detach(|| api::check(&path, world.as_deref()))
            .map_err(|e| error(py, e))?;
        Ok(d.into_iter().map(Diagnostic).collect())
    })
}

/// A compiled architecture.
#[pyclass(frozen, module = "dfc", name = "Plan")]
struct Plan {
    plan: RsPlan,
    path: PathBuf,
    params: Vec<(String, f64)>,
    warnings: Vec<Diag>,
}

/// `dfc.compile(path, set=None)`.
#[pyfunction]
#[pyo3(name = "compile", signature = (path, set=None))]
fn compile_(py: Python<'_>, path: PathBuf, set: Option<BTreeMap<String, f64>>) -> PyResult<Plan> {
    guard(|| {
        let set = set.unwrap_or_default();
        let c = py
            .detach(|| api::compile(&path, &set))
            .map_err(|e| error(py, e))?;
        Ok(Plan {
            plan: c.plan,
            path,
            params: c.params.into_iter().map(|p| (p.name, p.value)).collect(),
            warnings: c.warnings,
        })
    })
}

fn port_pairs(ports: &[dfc::plan::SensorPlan]) -> Vec<(String, String)> {
    ports
        .iter()
        .map(|s| (s.name.clone(), s.unit.clone()))
        .collect()
}

#[pymethods]
impl Plan {
    /// The architecture's name.
    #[getter]
    fn name(&self) -> &str {
        &self.plan.name
    }
    /// The integration step, s.
    #[getter]
    fn dt(&self) -> f64 {
        self.plan.dt
    }
    /// The file it was compiled from.
    #[getter]
    fn path(&self) -> PathBuf {
        self.path.clone()
    }
    /// Every tunable parameter (the names of `dfc run --live`) and its value.
    #[getter]
    fn params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (k, v) in &self.params {
            d.set_item(k, v)?;
        }
        Ok(d)
    }
    /// The warnings the compile gave.
    #[getter]
    fn warnings(&self) -> Vec<Diagnostic> {
        self.warnings.iter().cloned().map(Diagnostic).collect()
    }
    /// Sensor ports: name → unit.
    #[getter]
    fn sensors(&self) -> BTreeMap<String, String> {
        port_pairs(&self.plan.sensors).into_iter().collect()
    }
    /// Motor ports: name → unit.
    #[getter]
    fn motors(&self) -> BTreeMap<String, String> {
        self.plan
            .motors
            .iter()
            .map(|m| (m.name.clone(), m.unit.clone()))
            .collect()
    }
    /// The names of the channels a run records (before the world's own).
    #[getter]
    fn channels(&self) -> Vec<String> {
        ChannelSpec::for_plan(&self.plan)
            .into_iter()
            .map(|(s, _)| s.name)
            .collect()
    }
    fn __repr__(&self) -> String {
        format!(
            "<Plan {} from {} (dt = {} s, {} nodes, {} fields, {} sensors, {} motors)>",
            self.plan.name,
            self.path.display(),
            self.plan.dt,
            self.plan.nodes.len(),
            self.plan.fields.len(),
            self.plan.sensors.len(),
            self.plan.motors.len()
        )
    }

    /// Run against a world: a name (`"catching"`, `"plane"`, `"null"`, or `"cora"`,
    /// the arm alone on its simulated bus) or an object with the World interface.
    #[pyo3(signature = (world=None, *, scenario=None, seed=0, duration=None, record=None, every=1, world_file=None))]
    #[allow(clippy::too_many_arguments)]
    fn run<'py>(
        &self,
        py: Python<'py>,
        world: Option<Bound<'py, PyAny>>,
        scenario: Option<String>,
        seed: u64,
        duration: Option<f64>,
        record: Option<Vec<String>>,
        every: u32,
        world_file: Option<PathBuf>,
    ) -> PyResult<Run> {
        guard(|| {
            let opts = RunOptions {
                scenario,
                world_file,
                seed,
                duration,
                record,
                every,
            };
            let world = match world {
                Some(w) => w,
                None => PyString::new(py, "null").into_any(),
            };
            if let Ok(name) = world.cast::<PyString>() {
                let name = name.to_string();
                let interrupted = AtomicBool::new(false);
                let plan = &self.plan;
                let r = py.detach(|| {
                    let mut w = api::open_world(&name, plan, &opts)?;
                    let ask = || {
                        let stop = Python::attach(|py| py.check_signals().is_err());
                        if stop {
                            interrupted.store(true, Ordering::Relaxed);
                        }
                        stop
                    };
                    api::run(plan, w.as_mut(), &opts, &ask)
                });
                if interrupted.load(Ordering::Relaxed) {
                    return Err(pyo3::exceptions::PyKeyboardInterrupt::new_err(
                        "interrupted",
                    ));
                }
                return finished(py, r.map_err(|e| error(py, e))?, None);
            }
            if opts.world_file.is_some() || opts.scenario.is_some() {
                return Err(SetupError::new_err(
                    "scenario and world_file choose among the worlds dfc ships: a world written in Python sets itself up",
                ));
            }
            let mut w = PyWorld::new(world.clone())?;
            let r = api::run(&self.plan, &mut w, &opts, &|| py.check_signals().is_err());
            let r = r.map_err(|e| error(py, e))?;
            finished(py, r, Some(&mut w))
        })
    }
}

/// The `Run` of a finished run, or the exception of a stopped one.
fn finished(
    py: Python<'_>,
    r: Result<Recorded, RunFailed>,
    world: Option<&mut PyWorld<'_>>,
) -> PyResult<Run> {
    let failed = match r {
        Ok(rec) => return Run::new(py, rec.trace, Some(rec.summary.steps)),
        Err(f) => f,
    };
    let step = failed.step();
    let t = failed.recorded.summary.sim_time;
    let run = Run::new(py, failed.recorded.trace, Some(step))?;
    // A Python world's own exception explains the stop best, whatever the
    // runtime noticed first (a sensor it could not fill reads as stale).
    if let Some(w) = world
        && let Some(p) = w.failure.take()
    {
        let err = WorldError::new_err(p.message.clone());
        let v = err.value(py);
        v.setattr("method", p.method)?;
        v.setattr("port", p.port)?;
        v.setattr("step", p.step)?;
        v.setattr("t", p.t)?;
        v.setattr("kind", "world")?;
        v.setattr("element", py.None())?;
        v.setattr("run", run)?;
        err.set_cause(py, p.cause);
        return Err(err);
    }
    let (kind, element) = match &failed.error {
        RsRunError::Step(StepError::NonFinite { name, .. }) => ("non-finite", Some(name.clone())),
        RsRunError::Step(StepError::StaleSensor { name, .. }) => {
            ("stale-sensor", Some(name.clone()))
        }
        RsRunError::Step(
            StepError::PatternLength { name, .. } | StepError::PatternNonFinite { name, .. },
        ) => ("bad-pattern", Some(name.clone())),
        RsRunError::World { .. } => ("world", None),
        RsRunError::Interrupted { .. } => {
            return Err(pyo3::exceptions::PyKeyboardInterrupt::new_err(
                "interrupted",
            ));
        }
    };
    let err = RunError::new_err(format!("{} (step {step})", failed.error));
    let v = err.value(py);
    v.setattr("kind", kind)?;
    v.setattr("element", element)?;
    v.setattr("step", step)?;
    v.setattr("t", t)?;
    v.setattr("run", run)?;
    Err(err)
}

/// A run's recording, or a trace read from a file.
#[pyclass(module = "dfc", name = "Run")]
struct Run {
    meta: Metadata,
    specs: Vec<ChannelSpec>,
    recorded_events: Vec<Event>,
    channels: Py<PyDict>,
    times: Py<PyDict>,
    t: Py<PyAny>,
    events: Py<PyList>,
    steps: Option<u64>,
}

fn event_dict<'py>(py: Python<'py>, e: &Event) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("t", e.t)?;
    d.set_item("source", &e.source)?;
    d.set_item("event", &e.name)?;
    d.set_item("at", e.at)?;
    d.set_item("detail", &e.detail)?;
    // A world event's typed form (a hit's speeds, b_tim, ...), as a dict.
    if let Some(k) = &e.world
        && let Ok(json) = serde_json::to_string(k)
    {
        let data = py.import("json")?.call_method1("loads", (json,))?;
        d.set_item("data", data)?;
    }
    Ok(d)
}

impl Run {
    fn new(py: Python<'_>, trace: Trace, steps: Option<u64>) -> PyResult<Run> {
        let derived = api::events(&trace);
        let events = PyList::empty(py);
        for e in &derived {
            events.append(event_dict(py, e)?)?;
        }
        let channels = PyDict::new(py);
        let times = PyDict::new(py);
        let mut specs = Vec::with_capacity(trace.channels.len());
        let mut t: Option<Bound<'_, PyAny>> = None;
        let mut first_times: Option<Vec<f64>> = None;
        for ch in trace.channels {
            let ChannelData {
                spec,
                times: ts,
                values,
            } = ch;
            let n = ts.len();
            let arr = match spec.kind {
                ChannelKind::Scalar => values.into_pyarray(py).into_any(),
                ChannelKind::Vector { len, .. } => Array2::from_shape_vec((n, len), values)
                    .map_err(|e| TraceError::new_err(format!("channel {}: {e}", spec.name)))?
                    .into_pyarray(py)
                    .into_any(),
            };
            channels.set_item(&spec.name, arr)?;
            // Channels recorded together share one time array.
            let shared = match (&first_times, &t) {
                (Some(ft), Some(tt)) if *ft == ts => tt.clone(),
                _ => {
                    let a = ts.clone().into_pyarray(py).into_any();
                    if t.is_none() {
                        first_times = Some(ts);
                        t = Some(a.clone());
                    }
                    a
                }
            };
            times.set_item(&spec.name, shared)?;
            specs.push(spec);
        }
        let t = match t {
            Some(t) => t,
            None => Vec::<f64>::new().into_pyarray(py).into_any(),
        };
        Ok(Run {
            meta: trace.metadata,
            specs,
            recorded_events: trace.events,
            channels: channels.unbind(),
            times: times.unbind(),
            t: t.unbind(),
            events: events.unbind(),
            steps,
        })
    }

    fn spec(&self, name: &str) -> PyResult<&ChannelSpec> {
        self.specs.iter().find(|s| s.name == name).ok_or_else(|| {
            let names = self.specs.iter().map(|s| s.name.as_str());
            let guess = dfc::diag::did_you_mean(name, names)
                .map(|g| format!("; did you mean `{g}`?"))
                .unwrap_or_default();
            pyo3::exceptions::PyKeyError::new_err(format!("no channel `{name}`{guess}"))
        })
    }
}

#[pymethods]
impl Run {
    /// Channel name → NumPy array: `(steps,)` for a scalar, `(steps, samples)`
    /// for a field.
    #[getter]
    fn channels(&self, py: Python<'_>) -> Py<PyDict> {
        self.channels.clone_ref(py)
    }
    /// Sample times, s (of every channel recorded with the first).
    #[getter]
    fn t(&self, py: Python<'_>) -> Py<PyAny> {
        self.t.clone_ref(py)
    }
    /// Channel name → its sample times (the same array as `t` for a run).
    #[getter]
    fn times(&self, py: Python<'_>) -> Py<PyDict> {
        self.times.clone_ref(py)
    }
    /// What `dfc events` lists: `{"t", "source", "event", "at", "detail"}` per event.
    #[getter]
    fn events(&self, py: Python<'_>) -> Py<PyList> {
        self.events.clone_ref(py)
    }
    /// The events as a pandas DataFrame (needs pandas).
    fn events_frame<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let pd = py.import("pandas")?;
        let cols = PyList::new(py, ["t", "source", "event", "at", "detail"])?;
        let kw = PyDict::new(py);
        kw.set_item("columns", cols)?;
        pd.call_method("DataFrame", (self.events.bind(py),), Some(&kw))
    }
    /// Channel name → unit (`"1"` for activations).
    #[getter]
    fn units(&self) -> BTreeMap<String, String> {
        self.specs
            .iter()
            .map(|s| (s.name.clone(), s.unit.clone()))
            .collect()
    }
    /// The positions of a field channel's samples along its dimension.
    fn positions<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyAny>> {
        let s = self.spec(name)?;
        let v: Vec<f64> = (0..s.kind.len()).map(|i| s.kind.position(i)).collect();
        Ok(v.into_pyarray(py).into_any())
    }
    /// How the run was made: architecture, world, scenario, seed, dt, dfc
    /// version, source hash, the sources.
    #[getter]
    fn metadata<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let m = &self.meta;
        let d = PyDict::new(py);
        d.set_item("architecture", &m.architecture)?;
        d.set_item("world", &m.world)?;
        d.set_item("scenario", &m.scenario)?;
        d.set_item("seed", m.seed)?;
        d.set_item("dt", m.dt)?;
        d.set_item("dfc_version", &m.dfc_version)?;
        d.set_item("source_hash", format!("{:016x}", m.source_hash))?;
        d.set_item("sources", m.sources.clone())?;
        Ok(d)
    }
    /// Steps the run took (`None` for a trace read from a file).
    #[getter]
    fn steps(&self) -> Option<u64> {
        self.steps
    }
    /// Write the run as an MCAP trace (`encoding="binary"`, the compact one of
    /// `dfc run`, or `"json"`), readable by `dfc events`, `dfc plot`, Foxglove.
    #[pyo3(signature = (path, encoding="binary"))]
    fn save(&self, py: Python<'_>, path: PathBuf, encoding: &str) -> PyResult<()> {
        guard(|| {
            let json = match encoding {
                "json" => true,
                "binary" | "protobuf" => false,
                other => {
                    return Err(pyo3::exceptions::PyValueError::new_err(format!(
                        "encoding must be \"binary\" or \"json\", not {other:?}"
                    )));
                }
            };
            let channels = self.channels.bind(py);
            let times = self.times.bind(py);
            let mut data = Vec::with_capacity(self.specs.len());
            for spec in &self.specs {
                let missing = || {
                    pyo3::exceptions::PyKeyError::new_err(format!(
                        "channel {} is gone from the run's channels or times",
                        spec.name
                    ))
                };
                let values = flat(
                    &channels.get_item(&spec.name)?.ok_or_else(missing)?,
                    &spec.name,
                )?;
                let ts = flat(
                    &times.get_item(&spec.name)?.ok_or_else(missing)?,
                    &spec.name,
                )?;
                data.push(ChannelData {
                    spec: spec.clone(),
                    times: ts,
                    values,
                });
            }
            let trace = Trace::new(self.meta.clone(), data, self.recorded_events.clone());
            let p = path.clone();
            py.detach(move || api::save(&trace, &p, json))
                .map_err(|e| error(py, e))
        })
    }
    fn __len__(&self, py: Python<'_>) -> PyResult<usize> {
        self.t.bind(py).len()
    }
    fn __repr__(&self, py: Python<'_>) -> String {
        format!(
            "<Run of {} against {} ({} channels, {} samples, {} events)>",
            self.meta.architecture,
            if self.meta.world.is_empty() {
                "?"
            } else {
                &self.meta.world
            },
            self.specs.len(),
            self.t.bind(py).len().unwrap_or(0),
            self.events.bind(py).len()
        )
    }
}

/// A NumPy array's values as `f64`, row-major.
fn flat(a: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<f64>> {
    let arr = a.cast::<PyArrayDyn<f64>>().map_err(|_| {
        pyo3::exceptions::PyTypeError::new_err(format!(
            "channel {name}: expected a NumPy array of float64"
        ))
    })?;
    let ro = arr.readonly();
    Ok(ro.as_array().iter().copied().collect())
}

/// `dfc.read_trace(path)`.
#[pyfunction]
fn read_trace(py: Python<'_>, path: PathBuf) -> PyResult<Run> {
    guard(|| {
        let trace = py.detach(|| api::read(&path)).map_err(|e| error(py, e))?;
        if let Some(t) = trace.truncated() {
            let warnings = py.import("warnings")?;
            warnings.call_method1("warn", (format!("{}: {t}", path.display()),))?;
        }
        Run::new(py, trace, None)
    })
}

/// What went wrong in a Python world, kept until the run reports it.
struct PyFailure {
    message: String,
    method: &'static str,
    port: Option<String>,
    step: u64,
    t: f64,
    cause: Option<PyErr>,
}

/// A world written in Python: an object with `ports()`, `sense(t) -> dict`,
/// `act(t, motors: dict)`, `advance(dt)` and optionally `events()`. One Python
/// call per method and step; the values go through one dict each way.
struct PyWorld<'py> {
    obj: Bound<'py, PyAny>,
    name: String,
    sensors: Vec<PortDecl>,
    motors: Vec<PortDecl>,
    sensor_keys: Vec<Bound<'py, PyString>>,
    motor_keys: Vec<Bound<'py, PyString>>,
    has_events: bool,
    duration: Option<f64>,
    t: f64,
    step: u64,
    failure: Option<PyFailure>,
}

/// Ports given as `{name: unit}` or `[(name, unit), ...]`.
fn ports_from(v: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<PortDecl>> {
    let pairs: Vec<(String, String)> = if let Ok(d) = v.cast::<PyDict>() {
        d.iter()
            .map(|(k, u)| Ok((k.extract()?, u.extract()?)))
            .collect::<PyResult<_>>()
    } else {
        v.extract()
    }
    .map_err(|_| {
        SetupError::new_err(format!(
            "ports()[\"{what}\"] must map each port name to its unit, e.g. {{\"arm.x\": \"m\"}}"
        ))
    })?;
    Ok(pairs
        .iter()
        .map(|(n, u)| PortDecl::new(n, u, "a port of a world written in Python"))
        .collect())
}

impl<'py> PyWorld<'py> {
    fn new(obj: Bound<'py, PyAny>) -> PyResult<Self> {
        let py = obj.py();
        for m in ["ports", "sense", "act", "advance"] {
            if !obj.hasattr(m)? {
                return Err(SetupError::new_err(format!(
                    "a world needs the methods ports(), sense(t), act(t, motors) and advance(dt); {} has no {m}()",
                    obj.get_type().name()?
                )));
            }
        }
        let ports = obj.call_method0(intern!(py, "ports")).map_err(|e| {
            let err = SetupError::new_err(format!("the world's ports() raised: {e}"));
            err.set_cause(py, Some(e));
            err
        })?;
        let get = |k: &str| -> PyResult<Vec<PortDecl>> {
            match ports.get_item(k) {
                Ok(v) => ports_from(&v, k),
                Err(_) => Err(SetupError::new_err(format!(
                    "ports() must return {{\"sensors\": {{name: unit}}, \"motors\": {{name: unit}}}}; it has no \"{k}\""
                ))),
            }
        };
        let sensors = get("sensors")?;
        let motors = get("motors")?;
        let duration = match obj.getattr_opt(intern!(py, "duration"))? {
            Some(d) if !d.is_none() => {
                let d = if d.is_callable() { d.call0()? } else { d };
                Some(d.extract::<f64>().map_err(|_| {
                    SetupError::new_err("the world's duration must be a number of seconds")
                })?)
            }
            _ => None,
        };
        Ok(Self {
            name: obj.get_type().name()?.to_string(),
            sensor_keys: sensors
                .iter()
                .map(|p| PyString::intern(py, &p.name))
                .collect(),
            motor_keys: motors
                .iter()
                .map(|p| PyString::intern(py, &p.name))
                .collect(),
            sensors,
            motors,
            has_events: obj.hasattr(intern!(py, "events"))?,
            duration,
            obj,
            t: 0.0,
            step: 0,
            failure: None,
        })
    }

    fn fail(
        &mut self,
        method: &'static str,
        port: Option<String>,
        message: String,
        cause: Option<PyErr>,
    ) {
        if self.failure.is_none() {
            let at = match &port {
                Some(p) => format!(" (port `{p}`)"),
                None => String::new(),
            };
            self.failure = Some(PyFailure {
                message: format!(
                    "the world's {method}() at step {} (t = {} s){at}: {message}",
                    self.step, self.t
                ),
                method,
                port,
                step: self.step,
                t: self.t,
                cause,
            });
        }
    }

    fn sense_into(
        &mut self,
        out: &mut [f64],
    ) -> Result<(), (Option<String>, String, Option<PyErr>)> {
        let py = self.obj.py();
        let v = self
            .obj
            .call_method1(intern!(py, "sense"), (self.t,))
            .map_err(|e| (None, format!("raised {e}"), Some(e)))?;
        let d = v.cast::<PyDict>().map_err(|_| {
            (
                None,
                format!(
                    "must return a dict of sensor values, returned {}",
                    v.get_type()
                        .name()
                        .map(|n| n.to_string())
                        .unwrap_or_default()
                ),
                None,
            )
        })?;
        for ((slot, key), decl) in out.iter_mut().zip(&self.sensor_keys).zip(&self.sensors) {
            let item = d
                .get_item(key)
                .map_err(|e| (Some(decl.name.clone()), format!("{e}"), Some(e)))?;
            let Some(item) = item else {
                return Err((
                    Some(decl.name.clone()),
                    "returned no value for this sensor (give float('nan') for a step without a reading)".into(),
                    None,
                ));
            };
            *slot = item.extract::<f64>().map_err(|e| {
                (
                    Some(decl.name.clone()),
                    format!("the value is not a number: {e}"),
                    Some(e),
                )
            })?;
        }
        if d.len() > self.sensors.len() {
            for k in d.keys() {
                let name: String = k.str().map(|s| s.to_string()).unwrap_or_default();
                if !self.sensors.iter().any(|p| p.name == name) {
                    return Err((
                        Some(name),
                        "returned a sensor that ports() does not declare".into(),
                        None,
                    ));
                }
            }
        }
        Ok(())
    }
}

impl World for PyWorld<'_> {
    fn name(&self) -> &str {
        &self.name
    }
    fn sensors(&self) -> &[PortDecl] {
        &self.sensors
    }
    fn motors(&self) -> &[PortDecl] {
        &self.motors
    }
    fn sense(&mut self, out: &mut [f64]) {
        if self.failure.is_some() {
            out.fill(f64::NAN);
            return;
        }
        if let Err((port, msg, cause)) = self.sense_into(out) {
            out.fill(f64::NAN);
            self.fail("sense", port, msg, cause);
        }
    }
    fn act(&mut self, motors: &[f64]) {
        if self.failure.is_some() {
            return;
        }
        let py = self.obj.py();
        let d = PyDict::new(py);
        for (k, v) in self.motor_keys.iter().zip(motors) {
            if let Err(e) = d.set_item(k, *v) {
                self.fail("act", None, format!("{e}"), Some(e));
                return;
            }
        }
        if let Err(e) = self.obj.call_method1(intern!(py, "act"), (self.t, d)) {
            self.fail("act", None, format!("raised {e}"), Some(e));
        }
    }
    fn advance(&mut self, dt: f64) -> Result<(), RsWorldError> {
        if self.failure.is_none() {
            let py = self.obj.py();
            if let Err(e) = self.obj.call_method1(intern!(py, "advance"), (dt,)) {
                self.fail("advance", None, format!("raised {e}"), Some(e));
            }
        }
        if let Some(f) = &self.failure {
            return Err(RsWorldError::failed(f.message.clone()));
        }
        self.t += dt;
        self.step += 1;
        Ok(())
    }
    fn time(&self) -> f64 {
        self.t
    }
    fn duration(&self) -> Option<f64> {
        self.duration
    }
    fn drain_events(&mut self, out: &mut Vec<WorldEvent>) {
        if !self.has_events || self.failure.is_some() {
            return;
        }
        let py = self.obj.py();
        let r = self.obj.call_method0(intern!(py, "events")).and_then(|v| {
            if v.is_none() {
                return Ok(Vec::new());
            }
            v.try_iter()?
                .map(|e| {
                    let e = e?;
                    if let Ok(s) = e.cast::<PyString>() {
                        return Ok((s.to_string(), String::new()));
                    }
                    if let Ok(d) = e.cast::<PyDict>() {
                        let name: String = d
                            .get_item("name")?
                            .ok_or_else(|| {
                                pyo3::exceptions::PyKeyError::new_err(
                                    "an event dict needs \"name\"",
                                )
                            })?
                            .extract()?;
                        let detail: String = match d.get_item("detail")? {
                            Some(x) => x.str()?.to_string(),
                            None => String::new(),
                        };
                        return Ok((name, detail));
                    }
                    let t = e.cast::<PyTuple>()?;
                    Ok((t.get_item(0)?.extract()?, t.get_item(1)?.str()?.to_string()))
                })
                .collect::<PyResult<Vec<(String, String)>>>()
        });
        match r {
            Ok(v) => {
                out.extend(v.into_iter().map(|(name, detail)| {
                    WorldEvent::new(self.t, EventKind::Other { name, detail })
                }))
            }
            Err(e) => self.fail(
                "events",
                None,
                format!(
                    "must return names, (name, detail) pairs or {{\"name\", \"detail\"}} dicts: {e}"
                ),
                Some(e),
            ),
        }
    }
}

/// A simulation stepped by the caller: `set_sensors`, `step`, `read`.
#[pyclass(module = "dfc", name = "Simulation")]
struct Simulation {
    sim: RsSimulation,
    /// Sensor values to feed on every step, in plan order (NaN: no reading).
    sensors: Vec<f64>,
    sensor_names: Vec<String>,
    channels: Vec<(ChannelSpec, ChannelSource)>,
    motor_names: Vec<String>,
}

#[pymethods]
impl Simulation {
    #[new]
    #[pyo3(signature = (plan, seed=0))]
    fn new(plan: &Plan, seed: u64) -> PyResult<Self> {
        guard(|| {
            let sim = RsSimulation::new(&plan.plan, seed)
                .map_err(|e| SetupError::new_err(e.to_string()))?;
            Ok(Self {
                sim,
                sensors: vec![f64::NAN; plan.plan.sensors.len()],
                sensor_names: plan.plan.sensors.iter().map(|s| s.name.clone()).collect(),
                channels: ChannelSpec::for_plan(&plan.plan),
                motor_names: plan.plan.motors.iter().map(|m| m.name.clone()).collect(),
            })
        })
    }
    /// Set sensor values (name → value) for the next steps; a sensor never set
    /// or set to NaN has no reading (the architecture's stale-sensor policy).
    fn set_sensors(&mut self, values: &Bound<'_, PyDict>) -> PyResult<()> {
        for (k, v) in values.iter() {
            let name: String = k.extract()?;
            let Some(i) = self.sensor_names.iter().position(|s| *s == name) else {
                let guess =
                    dfc::diag::did_you_mean(&name, self.sensor_names.iter().map(String::as_str))
                        .map(|g| format!("; did you mean `{g}`?"))
                        .unwrap_or_default();
                return Err(pyo3::exceptions::PyKeyError::new_err(format!(
                    "no sensor `{name}` in the architecture{guess} (sensors: {})",
                    self.sensor_names.join(", ")
                )));
            };
            self.sensors[i] = v.extract::<f64>().map_err(|_| {
                pyo3::exceptions::PyTypeError::new_err(format!(
                    "sensor `{name}`: the value must be a number"
                ))
            })?;
        }
        Ok(())
    }
    /// Take `n` steps with the sensor values set; returns the motor commands
    /// after the last (name → value).
    #[pyo3(signature = (n=1))]
    fn step(&mut self, py: Python<'_>, n: u64) -> PyResult<BTreeMap<String, f64>> {
        guard(|| {
            for _ in 0..n {
                let k = self.sim.steps();
                let r = self
                    .sim
                    .set_sensors(&self.sensors)
                    .and_then(|()| self.sim.step());
                if let Err(e) = r {
                    let (kind, element) = match &e {
                        StepError::NonFinite { name, .. } => ("non-finite", name.clone()),
                        StepError::StaleSensor { name, .. } => ("stale-sensor", name.clone()),
                        StepError::PatternLength { name, .. }
                        | StepError::PatternNonFinite { name, .. } => ("bad-pattern", name.clone()),
                    };
                    let err = RunError::new_err(format!("{e} (step {k})"));
                    let v = err.value(py);
                    v.setattr("kind", kind)?;
                    v.setattr("element", element)?;
                    v.setattr("step", k)?;
                    v.setattr("t", self.sim.time())?;
                    v.setattr("run", py.None())?;
                    return Err(err);
                }
            }
            Ok(self.motors())
        })
    }
    /// The motor commands now (name → value).
    fn motors(&self) -> BTreeMap<String, f64> {
        self.motor_names
            .iter()
            .cloned()
            .zip(self.sim.motors().iter().copied())
            .collect()
    }
    /// The value of a channel now: a float, or a NumPy array for a field.
    fn read<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyAny>> {
        let Some((spec, src)) = self.channels.iter().find(|(s, _)| s.name == name) else {
            let guess =
                dfc::diag::did_you_mean(name, self.channels.iter().map(|(s, _)| s.name.as_str()))
                    .map(|g| format!("; did you mean `{g}`?"))
                    .unwrap_or_default();
            return Err(pyo3::exceptions::PyKeyError::new_err(format!(
                "no element or port `{name}`{guess}"
            )));
        };
        let s = &self.sim;
        let one = |v: f64| Ok(v.into_pyobject(py)?.into_any());
        match *src {
            ChannelSource::Node(j) => one(s.node_activations()[j.index()]),
            ChannelSource::Field { offset, len, .. } => {
                debug_assert_eq!(len, spec.kind.len());
                Ok(s.field_activations()[offset..offset + len]
                    .to_vec()
                    .into_pyarray(py)
                    .into_any())
            }
            ChannelSource::Readout(j) => one(s.readouts()[j.index()]),
            ChannelSource::Timing(i, v) => one(s.timing_var(i, v)),
            ChannelSource::Sensor(j) => one(s.sensors()[j.index()]),
            ChannelSource::Motor(j) => one(s.motors()[j.index()]),
            ChannelSource::Truth(_) => Err(InternalError::new_err("no world in a Simulation")),
        }
    }
    /// Simulated time, s.
    #[getter]
    fn t(&self) -> f64 {
        self.sim.time()
    }
    /// Steps taken.
    #[getter]
    fn steps(&self) -> u64 {
        self.sim.steps()
    }
    /// The integration step, s.
    #[getter]
    fn dt(&self) -> f64 {
        self.sim.dt()
    }
}

/// `dfc.campaign(...)`: rows and summary as JSON texts (the Python wrapper
/// turns them into dicts or a DataFrame).
#[pyfunction]
#[pyo3(signature = (path, *, sequences, seed=0, inclination=None, max_seconds=600.0, jobs=None, world_file=None, scenario=None, set=None))]
#[allow(clippy::too_many_arguments)]
fn campaign(
    py: Python<'_>,
    path: Option<PathBuf>,
    sequences: u64,
    seed: u64,
    inclination: Option<f64>,
    max_seconds: f64,
    jobs: Option<usize>,
    world_file: Option<PathBuf>,
    scenario: Option<String>,
    set: Option<BTreeMap<String, f64>>,
) -> PyResult<(String, String)> {
    guard(|| {
        let plan = match &path {
            Some(p) => Some(
                py.detach(|| api::compile(p, &set.clone().unwrap_or_default()))
                    .map_err(|e| error(py, e))?
                    .plan,
            ),
            None => None,
        };
        let opts = api::CampaignOptions {
            sequences,
            seed,
            inclination,
            max_seconds,
            jobs: jobs.unwrap_or_else(|| {
                std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get)
            }),
            world_file,
            scenario,
        };
        let stop = AtomicBool::new(false);
        let done = AtomicBool::new(false);
        let r = py.detach(|| {
            std::thread::scope(|s| {
                // Ctrl-C: ask Python for signals while the workers run.
                s.spawn(|| {
                    while !done.load(Ordering::Relaxed) {
                        std::thread::sleep(std::time::Duration::from_millis(100));
                        if Python::attach(|py| py.check_signals().is_err()) {
                            stop.store(true, Ordering::Relaxed);
                            break;
                        }
                    }
                });
                let r = api::campaign(plan.as_ref(), &opts, &stop);
                done.store(true, Ordering::Relaxed);
                r
            })
        });
        if stop.load(Ordering::Relaxed) {
            return Err(pyo3::exceptions::PyKeyboardInterrupt::new_err(
                "campaign interrupted",
            ));
        }
        let r = r.map_err(|e| error(py, e))?;
        let rows = serde_json::to_string(&r.sequences)
            .map_err(|e| InternalError::new_err(e.to_string()))?;
        let summary =
            serde_json::to_string(&r.summary).map_err(|e| InternalError::new_err(e.to_string()))?;
        Ok((rows, summary))
    })
}

/// The native module.
#[pymodule]
fn _dfc(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("DfcError", py.get_type::<DfcError>())?;
    m.add("CheckError", py.get_type::<CheckError>())?;
    m.add("SetupError", py.get_type::<SetupError>())?;
    m.add("RunError", py.get_type::<RunError>())?;
    m.add("WorldError", py.get_type::<WorldError>())?;
    m.add("TraceError", py.get_type::<TraceError>())?;
    m.add("InternalError", py.get_type::<InternalError>())?;
    m.add_class::<Diagnostic>()?;
    m.add_class::<Plan>()?;
    m.add_class::<Run>()?;
    m.add_class::<Simulation>()?;
    m.add_function(wrap_pyfunction!(check, m)?)?;
    m.add_function(wrap_pyfunction!(compile_, m)?)?;
    m.add_function(wrap_pyfunction!(read_trace, m)?)?;
    m.add_function(wrap_pyfunction!(campaign, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
