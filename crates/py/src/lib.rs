//! `webtension_cosim._core`: the co-simulation core (`webtension-core`) as the Python
//! package's native module. Python keeps what is Python's (the FMPy engine, Dask, plots, the
//! notebook API); every rule of the studies, the units, the plant contract and the coupled
//! run comes from here, so that both faces of the project follow one definition.
//!
//! Values cross as plain Python objects: numbers, strings, lists, dicts; a study is the dict
//! of `webtension_cosim.Study`'s fields. Errors are the package's exception classes
//! (`webtension_cosim.errors`), raised here with the core's message. The native engine runs
//! with the GIL released.

// The signatures here are the plain tuples and lists Python sees (a record entry, a start
// value per component): naming each in a type would hide what crosses the boundary.
#![allow(clippy::type_complexity)]

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyBytes, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use pyo3::IntoPyObjectExt;
use std::path::PathBuf;
use webtension_core::contract::{self, ContractError};
use webtension_core::md::ModelDescription;
use webtension_core::metrics::{self, Profile};
use webtension_core::pair::Pair;
use webtension_core::spec::SystemSpec as CoreSpec;
use webtension_core::study::{self, Axis, Raw, Run, Study, Val};
use webtension_core::system::{Component, Conversion, Value};
use webtension_core::{system_data, units};

/// Raises `webtension_cosim.errors.<class>(arg)` (arg: the message, or the list of problems).
fn raise_with<T>(py: Python<'_>, class: &str, arg: Py<PyAny>) -> PyResult<T> {
    let cls = py.import("webtension_cosim.errors")?.getattr(class)?;
    Err(PyErr::from_value(cls.call1((arg,))?))
}

/// Raises `webtension_cosim.errors.<class>(message)`.
fn raise<T>(py: Python<'_>, class: &str, message: impl Into<String>) -> PyResult<T> {
    raise_with(py, class, message.into().into_py_any(py)?)
}

/// Raises `webtension_cosim.errors.<class>(problems)`.
fn raise_all<T>(py: Python<'_>, class: &str, problems: Vec<String>) -> PyResult<T> {
    raise_with(py, class, problems.into_py_any(py)?)
}

fn study_error<T>(py: Python<'_>, problems: Vec<String>) -> PyResult<T> {
    raise_all(py, "StudyError", problems)
}

// ---------------------------------------------------------------------------- values

fn raw_of(v: &Bound<'_, PyAny>) -> PyResult<Raw> {
    if v.is_instance_of::<PyBool>() {
        Ok(Raw::Bool(v.extract()?))
    } else if v.is_instance_of::<PyInt>() {
        Ok(Raw::Int(v.extract()?))
    } else if v.is_instance_of::<PyFloat>() {
        Ok(Raw::Float(v.extract()?))
    } else if v.is_instance_of::<PyString>() {
        Ok(Raw::Str(v.extract()?))
    } else if let Ok(x) = v.extract::<f64>() {
        Ok(Raw::Float(x)) // numpy floats and the like
    } else {
        Err(PyValueError::new_err(format!("{v}: a value is a number, a string or a bool")))
    }
}

fn py_raw(py: Python<'_>, r: &Raw) -> PyResult<Py<PyAny>> {
    match r {
        Raw::Bool(b) => b.into_py_any(py),
        Raw::Int(i) => i.into_py_any(py),
        Raw::Float(x) => x.into_py_any(py),
        Raw::Str(s) => s.into_py_any(py),
    }
}

fn py_val(py: Python<'_>, v: &Val) -> PyResult<Py<PyAny>> {
    match v {
        Val::Real(x) => x.into_py_any(py),
        Val::Int(i) => i.into_py_any(py),
        Val::Bool(b) => b.into_py_any(py),
    }
}

fn val_of(v: &Bound<'_, PyAny>) -> PyResult<Val> {
    if v.is_instance_of::<PyBool>() {
        Ok(Val::Bool(v.extract()?))
    } else if v.is_instance_of::<PyInt>() {
        Ok(Val::Int(v.extract()?))
    } else {
        Ok(Val::Real(v.extract()?))
    }
}

fn py_value(py: Python<'_>, v: &Value) -> PyResult<Py<PyAny>> {
    match v {
        Value::Real(x) => x.into_py_any(py),
        Value::Integer(i) => i.into_py_any(py),
        Value::Boolean(b) => b.into_py_any(py),
        Value::String(s) => s.into_py_any(py),
    }
}

fn pairs_dict<'py, T>(
    py: Python<'py>,
    list: &[(String, T)],
    f: impl Fn(Python<'py>, &T) -> PyResult<Py<PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, v) in list {
        d.set_item(k, f(py, v)?)?;
    }
    Ok(d)
}

fn dict_pairs(d: &Bound<'_, PyAny>) -> PyResult<Vec<(String, Raw)>> {
    let d = d.cast::<PyDict>()?;
    d.iter().map(|(k, v)| Ok((k.extract::<String>()?, raw_of(&v)?))).collect()
}

// ---------------------------------------------------------------------------- units

/// The unit table: (name, factor, offset, base-unit exponents kg m s A K mol cd rad).
#[pyfunction]
fn units_table() -> Vec<(String, f64, f64, Vec<i32>)> {
    units::table().iter().map(|(n, u)| (n.clone(), u.factor, u.offset, u.dims.to_vec())).collect()
}

/// The SI value of `value` (a number: SI already; a string: "0.5 kgf", "1.2x", "3") for a
/// variable of unit `unit` (a name of the unit table; None: no dimension check), factors
/// applying to `base`. Raises UnitError naming the value.
#[pyfunction]
#[pyo3(signature = (value, unit=None, base=None))]
fn si(py: Python<'_>, value: &Bound<'_, PyAny>, unit: Option<&str>, base: Option<f64>) -> PyResult<f64> {
    let text = match raw_of(value)? {
        Raw::Float(x) => return Ok(x),
        Raw::Int(i) => return Ok(i as f64),
        Raw::Bool(_) => return raise(py, "UnitError", format!("{value}: a bool is not a quantity")),
        Raw::Str(s) => s,
    };
    let expected = match unit {
        Some(u) => match units::unit(u) {
            Ok(u) => Some(u),
            Err(e) => return raise(py, "UnitError", e),
        },
        None => None,
    };
    match units::parse(&text).and_then(|q| units::si_value(&q, expected, base)) {
        Ok(x) => Ok(x),
        Err(e) => raise(py, "UnitError", e),
    }
}

// ---------------------------------------------------------------------------- system data

/// crates/core/data/system.toml: the cases, connections, record set, set points, reference.
#[pyfunction]
#[pyo3(name = "system_data")]
fn system_data_of(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let d = system_data::data();
    let out = PyDict::new(py);
    let cases = PyList::empty(py);
    for c in &d.cases {
        let controller = PyDict::new(py);
        for (k, v) in &c.controller {
            let v = match v {
                system_data::CaseValue::Num(x) => x.into_py_any(py)?,
                system_data::CaseValue::Int(i) => i.into_py_any(py)?,
                system_data::CaseValue::Bool(b) => b.into_py_any(py)?,
                system_data::CaseValue::Nominal(var) => format!("plant.{var}").into_py_any(py)?,
            };
            controller.set_item(k, v)?;
        }
        cases.append((c.name.clone(), c.title.clone(), controller))?;
    }
    out.set_item("cases", cases)?;
    out.set_item("connections", d.connections.clone())?;
    out.set_item("record", d.record.clone())?;
    out.set_item("set_points_kgf", d.set_points_kgf.clone())?;
    out.set_item("load_cell_feedback", d.load_cell_feedback)?;
    let reference = PyDict::new(py);
    reference.set_item("times", d.reference.times.clone())?;
    reference.set_item("tolerance_kgf", d.reference.tolerance_kgf)?;
    reference.set_item("kgf", pairs_dict(py, &d.reference.kgf, |py, v| v.clone().into_py_any(py))?)?;
    out.set_item("reference", reference)?;
    Ok(out)
}

// ---------------------------------------------------------------------------- FMUs

fn open_md(py: Python<'_>, fmu: &str) -> PyResult<ModelDescription> {
    match Component::open("fmu", std::path::Path::new(fmu)) {
        Ok(c) => Ok(c.md),
        Err(e) => raise(py, "MasterError", e),
    }
}

fn md_dict<'py>(py: Python<'py>, md: &ModelDescription) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("model_name", &md.model_name)?;
    d.set_item("guid", &md.guid)?;
    d.set_item("fmi_version", &md.fmi_version)?;
    d.set_item("can_get_and_set_state", md.can_get_and_set_state)?;
    let vars = PyList::empty(py);
    for v in &md.variables {
        let row = PyDict::new(py);
        row.set_item("name", &v.name)?;
        row.set_item("value_reference", v.vr)?;
        row.set_item("type", v.ty.name())?;
        row.set_item("causality", &v.causality)?;
        row.set_item("variability", &v.variability)?;
        row.set_item("unit", &v.unit)?;
        row.set_item("start", &v.start)?;
        row.set_item("start_si", study::start_si(md, v).map(|x| py_val(py, &x)).transpose()?)?;
        row.set_item("min", v.min)?;
        row.set_item("max", v.max)?;
        let unit = md.declared_unit(v).map(|u| (u.name.clone(), u.factor, u.offset, u.dims.to_vec()));
        row.set_item("declared_unit", unit)?;
        vars.append(row)?;
    }
    d.set_item("variables", vars)?;
    d.set_item("feedthrough", md.feedthrough.clone())?;
    Ok(d)
}

/// How an FMU extracted in `unzipdir` logs its failures: (a pythonfmu model, the log categories
/// of failures it declares), the core's rules (`pyhost::is_pythonfmu`,
/// `ModelDescription::status_log_categories`).
#[pyfunction]
fn failure_logging(py: Python<'_>, unzipdir: &str) -> PyResult<(bool, Vec<String>)> {
    let dir = std::path::Path::new(unzipdir);
    let md = std::fs::read_to_string(dir.join("modelDescription.xml"))
        .map_err(|e| e.to_string())
        .and_then(|xml| ModelDescription::parse(&xml));
    match md {
        Ok(md) => Ok((
            webtension_core::pyhost::is_pythonfmu(&md, dir),
            md.status_log_categories().into_iter().map(String::from).collect(),
        )),
        Err(e) => raise(py, "MasterError", format!("{unzipdir}: {e}")),
    }
}

/// What the core reads of an FMU's model description (from the extraction cache).
#[pyfunction]
fn model_info<'py>(py: Python<'py>, fmu: &str) -> PyResult<Bound<'py, PyDict>> {
    let md = open_md(py, fmu)?;
    md_dict(py, &md)
}

// ---------------------------------------------------------------------------- studies

fn study_from(py: Python<'_>, d: &Bound<'_, PyDict>) -> PyResult<Study> {
    let get = |k: &str| d.get_item(k);
    let mut s = Study::default();
    if let Some(v) = get("case")? {
        s.case = v.extract()?;
    }
    if let Some(v) = get("name")? {
        s.name = v.extract()?;
    }
    if let Some(axes) = get("axes")? {
        for a in axes.try_iter()? {
            // an Axis, or its fields (name, values, low, high)
            let a = a?;
            let (name, values, low, high) = if a.is_instance_of::<PyTuple>() {
                (a.get_item(0)?, a.get_item(1)?, a.get_item(2)?, a.get_item(3)?)
            } else {
                (a.getattr("name")?, a.getattr("values")?, a.getattr("low")?, a.getattr("high")?)
            };
            let name: String = name.extract()?;
            let values: Vec<Raw> = values.try_iter()?.map(|v| raw_of(&v?)).collect::<PyResult<_>>()?;
            let range = if low.is_none() { None } else { Some((raw_of(&low)?, raw_of(&high)?)) };
            s.axes.push(Axis { name, values, range });
        }
    }
    if let Some(points) = get("points")? {
        for p in points.try_iter()? {
            s.points.push(dict_pairs(&p?)?);
        }
    }
    if let Some(v) = get("set")? {
        s.set = dict_pairs(&v)?;
    }
    if let Some(v) = get("ssv")? {
        let d = v.cast::<PyDict>()?;
        s.ssv =
            d.iter().map(|(k, v)| Ok((k.extract()?, PathBuf::from(v.str()?.to_string())))).collect::<PyResult<_>>()?;
    }
    if let Some(v) = get("samples")? {
        s.samples = v.extract()?;
    }
    if let Some(v) = get("method")? {
        s.method = v.extract()?;
    }
    if let Some(v) = get("seed")? {
        s.seed = v.extract()?;
    }
    for (k, slot) in
        [("stop_time", &mut s.stop_time), ("step_size", &mut s.step_size), ("settle_band", &mut s.settle_band)]
    {
        if let Some(v) = get(k)? {
            *slot = v.extract()?;
        }
    }
    if let Some(v) = get("record")? {
        s.record = v.try_iter()?.map(|x| x?.extract()).collect::<PyResult<_>>()?;
    }
    let path = |k: &str| -> PyResult<Option<PathBuf>> {
        match get(k)? {
            Some(v) if !v.is_none() => Ok(Some(PathBuf::from(v.str()?.to_string()))),
            _ => Ok(None),
        }
    };
    s.plant = path("plant")?;
    s.controller = path("controller")?;
    s.plant_map = path("plant_map")?;
    if let Some(v) = get("assume_no_feedthrough")? {
        s.assume_no_feedthrough = v.extract()?;
    }
    let _ = py;
    Ok(s)
}

fn study_dict<'py>(py: Python<'py>, s: &Study) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("case", &s.case)?;
    d.set_item("name", &s.name)?;
    let axes = PyList::empty(py);
    for a in &s.axes {
        let values: Vec<Py<PyAny>> = a.values.iter().map(|v| py_raw(py, v)).collect::<PyResult<_>>()?;
        let (low, high) = match &a.range {
            Some((l, h)) => (py_raw(py, l)?, py_raw(py, h)?),
            None => (py.None(), py.None()),
        };
        axes.append((a.name.clone(), PyTuple::new(py, values)?, low, high))?;
    }
    d.set_item("axes", axes)?;
    let points = PyList::empty(py);
    for p in &s.points {
        points.append(pairs_dict(py, p, |py, v| py_raw(py, v))?)?;
    }
    d.set_item("points", points)?;
    d.set_item("set", pairs_dict(py, &s.set, |py, v| py_raw(py, v))?)?;
    let ssv = PyDict::new(py);
    for (k, p) in &s.ssv {
        ssv.set_item(k, p.display().to_string())?;
    }
    d.set_item("ssv", ssv)?;
    d.set_item("samples", s.samples)?;
    d.set_item("method", &s.method)?;
    d.set_item("seed", s.seed)?;
    d.set_item("stop_time", s.stop_time)?;
    d.set_item("step_size", s.step_size)?;
    d.set_item("record", s.record.clone())?;
    d.set_item("settle_band", s.settle_band)?;
    let p = |x: &Option<PathBuf>| x.as_ref().map(|p| p.display().to_string());
    d.set_item("plant", p(&s.plant))?;
    d.set_item("controller", p(&s.controller))?;
    d.set_item("plant_map", p(&s.plant_map))?;
    d.set_item("assume_no_feedthrough", s.assume_no_feedthrough)?;
    Ok(d)
}

/// A study file (docs/studies.md, "The study file") as the dict of Study's fields; axes as
/// (name, values, low, high). Raises StudyError with every problem.
#[pyfunction]
fn load_study<'py>(py: Python<'py>, path: &str) -> PyResult<Bound<'py, PyDict>> {
    match study::load_study(std::path::Path::new(path)) {
        Ok(s) => study_dict(py, &s),
        Err(e) => study_error(py, e.messages()),
    }
}

/// The inline form (docs/studies.md, "The inline form"): `--set NAME=VALUE[,VALUE...]` and
/// `--sample NAME=LOW..HIGH` as (fixed values, axes (name, values, low, high)).
#[pyfunction]
fn inline<'py>(py: Python<'py>, sets: Vec<String>, samples: Vec<String>) -> PyResult<Bound<'py, PyTuple>> {
    let (fixed, axes) = match study::inline(&sets, &samples) {
        Ok(x) => x,
        Err(e) => return study_error(py, e.messages()),
    };
    let s = Study { set: fixed, axes, ..Study::default() };
    let d = study_dict(py, &s)?;
    PyTuple::new(py, [d.get_item("set")?.expect("set"), d.get_item("axes")?.expect("axes")])
}

/// The identity of a study's table (kept with its results, checked on resume).
#[pyfunction]
fn describe(py: Python<'_>, study: &Bound<'_, PyDict>) -> PyResult<String> {
    Ok(study::describe(&study_from(py, study)?).to_string())
}

/// The names of a study's axes, in table order.
#[pyfunction]
fn axis_names(py: Python<'_>, study: &Bound<'_, PyDict>) -> PyResult<Vec<String>> {
    Ok(study::axis_names(&study_from(py, study)?))
}

// ---------------------------------------------------------------------------- the pair

/// The pair of a study or run: the plant checked against the plant contract (PlantError with
/// every problem, FileNotFoundError for a missing file), both FMUs read (MasterError).
fn checked_pair(
    py: Python<'_>,
    plant: &str,
    controller: &str,
    plant_map: Option<&str>,
    assume: bool,
) -> PyResult<(Pair, contract::Report)> {
    use webtension_core::pair::PairError;
    let map = plant_map.map(std::path::Path::new);
    match Pair::checked(plant.as_ref(), controller.as_ref(), map, assume) {
        Ok(p) => Ok(p),
        Err(PairError::Contract(e @ (ContractError::NoSuchFile { .. } | ContractError::Unreadable { .. }))) => {
            Err(pyo3::exceptions::PyFileNotFoundError::new_err(e.to_string()))
        }
        Err(PairError::Contract(e)) => raise_all(py, "PlantError", e.to_string().lines().map(String::from).collect()),
        Err(PairError::Fmu(e)) => raise(py, "MasterError", e),
    }
}

/// `webtension-cosim check-plant`: the report of the plant `fmu` against the plant contract
/// (through the mapping file `plant_map`), with the short trial of the model alone when `trial`
/// (its start values from `controller`; skipped, and the report says so, without one).
/// Returns (meets the contract, the report's text). FileNotFoundError for a missing file.
#[pyfunction]
#[pyo3(signature = (fmu, plant_map=None, assume_no_feedthrough=false, controller=None, trial=true))]
fn check_plant(
    py: Python<'_>,
    fmu: &str,
    plant_map: Option<&str>,
    assume_no_feedthrough: bool,
    controller: Option<&str>,
    trial: bool,
) -> PyResult<(bool, String)> {
    let result = py.detach(|| {
        let mut report =
            contract::check_plant(fmu.as_ref(), plant_map.map(std::path::Path::new), assume_no_feedthrough)?;
        if report.ok() && trial {
            webtension_core::trial::run_trial(&mut report, fmu.as_ref(), controller.map(std::path::Path::new));
        }
        Ok::<_, ContractError>(report)
    });
    match result {
        Ok(report) => Ok((report.ok(), report.text())),
        Err(e) => Err(pyo3::exceptions::PyFileNotFoundError::new_err(e.to_string())),
    }
}

/// A study planned on the plant and the controller: its runs (in study order, with their ids)
/// and, for any of them, the whole coupled run as a [`SystemSpec`].
#[pyclass(module = "webtension_cosim._core", frozen)]
struct Plan {
    study: Study,
    pair: Pair,
    runs: Vec<Run>,
    /// (study dict, plant, controller, plant_map, assume_no_feedthrough): to pickle a plan
    args: Py<PyTuple>,
    /// The plant contract check's summary ("" for a plant with nothing to say).
    summary: String,
}

fn runs_list<'py>(py: Python<'py>, runs: &[Run]) -> PyResult<Bound<'py, PyList>> {
    let out = PyList::empty(py);
    for r in runs {
        let d = PyDict::new(py);
        d.set_item("index", r.index)?;
        d.set_item("run_id", &r.run_id)?;
        d.set_item("values", pairs_dict(py, &r.values, py_val)?)?;
        d.set_item("axes", pairs_dict(py, &r.axes, py_val)?)?;
        out.append(d)?;
    }
    Ok(out)
}

fn run_of(d: &Bound<'_, PyAny>) -> PyResult<Run> {
    let values = d.get_item("values")?;
    let values = values.cast::<PyDict>()?;
    Ok(Run {
        index: d.get_item("index")?.extract()?,
        run_id: d.get_item("run_id")?.extract()?,
        values: values.iter().map(|(k, v)| Ok((k.extract()?, val_of(&v)?))).collect::<PyResult<_>>()?,
        axes: Vec::new(),
    })
}

#[pymethods]
impl Plan {
    /// Plans `study` (the dict of Study's fields) on these FMUs; the plant through
    /// `plant_map` if given. Raises StudyError (every problem, naming axis and value) or
    /// PlantError (a mapping that does not fit).
    #[new]
    #[pyo3(signature = (study, plant, controller, plant_map=None, assume_no_feedthrough=false))]
    fn new(
        py: Python<'_>,
        study: &Bound<'_, PyDict>,
        plant: &str,
        controller: &str,
        plant_map: Option<&str>,
        assume_no_feedthrough: bool,
    ) -> PyResult<Plan> {
        let study = study_from(py, study)?;
        let (pair, report) = checked_pair(py, plant, controller, plant_map, assume_no_feedthrough)?;
        let summary = report.summary();
        let infos = study::Infos { plant: &pair.plant_md, controller: &pair.controller_md, coupling: &pair.coupling };
        let runs = match study::plan(&study, &infos) {
            Ok(r) => r,
            Err(e) => return study_error(py, e.messages()),
        };
        let args = PyTuple::new(
            py,
            [
                study_dict(py, &study)?.into_any(),
                plant.into_pyobject(py)?.into_any(),
                controller.into_pyobject(py)?.into_any(),
                plant_map.into_pyobject(py)?.into_any(),
                PyBool::new(py, assume_no_feedthrough).to_owned().into_any(),
            ],
        )?
        .unbind();
        Ok(Plan { study, pair, runs, args, summary })
    }

    /// Pickled as the arguments it was made from (a Dask worker plans again: cheap).
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, Py<PyTuple>)> {
        Ok((slf.get_type().into_any(), slf.get().args.clone_ref(slf.py())))
    }

    /// The study as the core read it (the dict of Study's fields).
    fn study<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        study_dict(py, &self.study)
    }

    /// The result table `out` of this plan (docs/studies.md, "The result table").
    fn store(&self, out: &str) -> ResultStore {
        let store = webtension_core::sweep::Store::new(std::path::Path::new(out), &self.study, &self.pair, &self.runs);
        ResultStore { store: std::sync::Mutex::new(store) }
    }

    /// The row of `run` from what an engine gave (docs/studies.md, "Metrics"): its trajectory
    /// (names, row-major float64 bytes: time, what the metrics need, then the study's record)
    /// and set-up time, or its error as "<kind>: <message>"; the row's wall time and worker.
    /// Returns (row dict, trajectory of the study's record as (names, bytes) or None).
    #[pyo3(signature = (run, trajectory, setup_s, wall_s, worker, error=None))]
    #[allow(clippy::too_many_arguments, clippy::type_complexity)]
    fn outcome<'py>(
        &self,
        py: Python<'py>,
        run: &Bound<'_, PyAny>,
        trajectory: Option<&Bound<'_, PyAny>>,
        setup_s: f64,
        wall_s: f64,
        worker: String,
        error: Option<String>,
    ) -> PyResult<(Bound<'py, PyDict>, Option<(Vec<String>, Bound<'py, PyBytes>)>)> {
        let mut r = run_of(run)?;
        let axes = run.get_item("axes")?;
        r.axes =
            axes.cast::<PyDict>()?.iter().map(|(k, v)| Ok((k.extract()?, val_of(&v)?))).collect::<PyResult<_>>()?;
        let result = match (error, trajectory) {
            (Some(e), _) => Err(e),
            (None, Some(t)) => Ok((trajectory_of(t)?, setup_s)),
            (None, None) => return Err(PyValueError::new_err("outcome: give a trajectory or an error")),
        };
        let profile = self.pair.profile(&self.pair.starts(&self.study.case, &r), self.study.settle_band);
        let (mut row, tr) = webtension_core::sweep::outcome(&r, result, &profile, &self.study.record);
        row.wall_s = Some(wall_s);
        row.worker = Some(worker);
        let tr = tr.map(|t| {
            let bytes: Vec<u8> = t.data.iter().flat_map(|x| x.to_le_bytes()).collect();
            (t.names, PyBytes::new(py, &bytes))
        });
        Ok((row_dict(py, &row)?, tr))
    }

    /// A native runner of this plan's runs (the core's engine), named `worker` in the rows.
    fn runner(&self, py: Python<'_>, worker: String) -> PyResult<NativeRunner> {
        let settings = webtension_core::sweep::Settings::of(&self.study, &self.pair);
        match webtension_core::sweep::Runner::new(settings, worker) {
            Ok(r) => Ok(NativeRunner { runner: std::sync::Mutex::new(SendRunner(r)) }),
            Err(e) => raise(py, "MasterError", e),
        }
    }

    /// The start values of `run` (a dict of runs()) by contract name, SI, per instance, in the
    /// order they are set: {"plant": {...}, "controller": {...}} (docs/studies.md, "What a run does").
    fn starts<'py>(&self, py: Python<'py>, run: &Bound<'_, PyAny>) -> PyResult<Bound<'py, PyDict>> {
        let s = self.pair.starts(&self.study.case, &run_of(run)?);
        let d = PyDict::new(py);
        d.set_item("plant", pairs_dict(py, &s.plant, py_val)?)?;
        d.set_item("controller", pairs_dict(py, &s.controller, py_val)?)?;
        Ok(d)
    }

    /// The runs: dicts of index, run_id, values (every value the run sets, SI) and axes.
    fn runs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        runs_list(py, &self.runs)
    }

    /// The plant as the study sees it (contract names, SI units), as model_info gives it.
    fn plant_info<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        md_dict(py, &self.pair.plant_md)
    }

    /// The controller's model description, as model_info gives it.
    fn controller_info<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        md_dict(py, &self.pair.controller_md)
    }

    /// The coupling of a mapped plant, canonical (what run ids include; "" for none).
    fn coupling(&self) -> String {
        if self.pair.coupling.is_empty() {
            return String::new();
        }
        contract::canonical(&self.pair.coupling)
    }

    /// What the plant contract check has to say about the plant ("" for nothing: our WebPlant):
    /// the conversions it couples through, warnings, notes.
    fn check_summary(&self) -> String {
        self.summary.clone()
    }

    /// The whole coupled run of `run` (a dict of runs()), recording `record` (None: the
    /// study's record after what the metrics need).
    #[pyo3(signature = (run, record=None))]
    fn spec(&self, py: Python<'_>, run: &Bound<'_, PyAny>, record: Option<Vec<String>>) -> PyResult<SystemSpec> {
        let run = run_of(run)?;
        let record = record.unwrap_or_else(|| {
            let mut r: Vec<String> = metrics::NEEDS.iter().map(|s| s.to_string()).collect();
            r.extend(self.study.record.iter().filter(|x| !r.contains(x)).cloned().collect::<Vec<_>>());
            r
        });
        let record = self.pair.available(&record);
        let times = (0.0, self.study.stop_time, self.study.step_size);
        match self.pair.spec(&self.study.case, &run, &record, times) {
            Ok(spec) => {
                let profile = self.pair.profile(&self.pair.starts(&self.study.case, &run), self.study.settle_band);
                Ok(SystemSpec { spec, profile: Some(profile) })
            }
            Err(e) => raise(py, "MasterError", e),
        }
    }
}

/// One coupled run as data (the core's `SystemSpec`): components, connections with their
/// conversions, the step loop's order, start values in each FMU's names and units, what to
/// record, the time grid; and the run's speed profile for the metrics.
#[pyclass(module = "webtension_cosim._core", frozen)]
struct SystemSpec {
    spec: CoreSpec,
    profile: Option<Profile>,
}

fn conv_tuple(c: &Conversion) -> (Option<(f64, f64)>, Option<(f64, f64)>) {
    (c.to_base, c.from_base)
}

#[pymethods]
impl SystemSpec {
    /// Runs the spec with the core's own engine (the Rust master: the same FMI calls and
    /// values as the FMPy engine, compiled), the GIL released: (names, row-major float64
    /// bytes), names "time" then the recorded ones. Raises MasterError with the FMU's message.
    fn run_native<'py>(&self, py: Python<'py>) -> PyResult<(Vec<String>, Bound<'py, PyBytes>)> {
        let spec = self.spec.clone();
        let result = py.detach(move || spec.run());
        match result {
            Ok(tr) => {
                let bytes: Vec<u8> = tr.data.iter().flat_map(|x| x.to_le_bytes()).collect();
                Ok((tr.names, PyBytes::new(py, &bytes)))
            }
            Err(e) => raise(py, "MasterError", e),
        }
    }

    /// (instance, FMU path, outputs taken as free of inputs) per component.
    #[getter]
    fn components(&self) -> Vec<(String, String, bool)> {
        self.spec.components.iter().map(|(n, p, nf)| (n.clone(), p.display().to_string(), *nf)).collect()
    }

    /// (source component, variable, destination component, variable, to_base, from_base):
    /// a value x passes as `x * f1 + o1` (to_base), then `(x - o2) / f2` (from_base); None is
    /// the identity.
    #[getter]
    #[allow(clippy::type_complexity)]
    fn links(&self) -> Vec<(usize, String, usize, String, Option<(f64, f64)>, Option<(f64, f64)>)> {
        self.spec
            .links
            .iter()
            .map(|(s, sv, d, dv, c)| {
                let (a, b) = conv_tuple(c);
                (*s, sv.clone(), *d, dv.clone(), a, b)
            })
            .collect()
    }

    /// Component indices in the order of the step loop.
    #[getter]
    fn order(&self) -> Vec<usize> {
        self.spec.order.clone()
    }

    /// Per component: [(variable, value)] to set before initialization, typed as the FMU
    /// declares it.
    #[getter]
    fn starts(&self, py: Python<'_>) -> PyResult<Vec<Vec<(String, Py<PyAny>)>>> {
        self.spec.starts.iter().map(|c| c.iter().map(|(n, v)| Ok((n.clone(), py_value(py, v)?))).collect()).collect()
    }

    /// (name, component, variable, conversion factor/offset to the name's unit or None).
    #[getter]
    #[allow(clippy::type_complexity)]
    fn record(&self) -> Vec<(String, usize, String, Option<(f64, f64)>)> {
        self.spec.record.clone()
    }

    /// (start, stop, step) \[s\].
    #[getter]
    fn times(&self) -> (f64, f64, f64) {
        (self.spec.start_time, self.spec.stop_time, self.spec.step_size)
    }

    /// The component, the model's variable and the conversion (factor, offset) to the name's
    /// unit, or None, behind `<instance>.<name>` (a mapped plant's contract name, an alias, or
    /// the model's own name). Raises MasterError naming what is unknown.
    fn resolve(&self, py: Python<'_>, name: &str) -> PyResult<(usize, String, Option<(f64, f64)>)> {
        match self.spec.resolve(name) {
            Ok(r) => Ok(r),
            Err(e) => raise(py, "MasterError", e),
        }
    }

    /// The spec with other start values (per component, the models' names and units as
    /// `starts` gives them) and another record and time grid, if given.
    #[pyo3(signature = (starts=None, record=None, times=None))]
    fn with_(
        &self,
        py: Python<'_>,
        starts: Option<Vec<Vec<(String, Bound<'_, PyAny>)>>>,
        record: Option<Vec<String>>,
        times: Option<(f64, f64, f64)>,
    ) -> PyResult<SystemSpec> {
        let mut spec = self.spec.clone();
        if let Some(starts) = starts {
            spec.starts = starts
                .into_iter()
                .map(|c| c.into_iter().map(|(n, v)| Ok((n, value_of(&v)?))).collect::<PyResult<Vec<_>>>())
                .collect::<PyResult<_>>()?;
        }
        if let Some(record) = record {
            spec.record = Vec::new();
            for r in record {
                match spec.resolve(&r) {
                    Ok((c, var, conv)) => spec.record.push((r, c, var, conv)),
                    Err(e) => return raise(py, "MasterError", e),
                }
            }
        }
        if let Some((a, b, c)) = times {
            (spec.start_time, spec.stop_time, spec.step_size) = (a, b, c);
        }
        Ok(SystemSpec { spec, profile: self.profile })
    }

    /// The speed profile and limits of the run, for the metrics (None for a spec that is not a
    /// run of a study).
    #[getter]
    fn profile<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let Some(p) = &self.profile else { return Ok(None) };
        let d = PyDict::new(py);
        for (k, v) in [
            ("t_ref", p.t_ref),
            ("u_max", p.u_max),
            ("t_hold", p.t_hold),
            ("v_final", p.v_final),
            ("accel", p.accel),
            ("band", p.band),
        ] {
            d.set_item(k, v)?;
        }
        Ok(Some(d))
    }
}

fn value_of(v: &Bound<'_, PyAny>) -> PyResult<Value> {
    Ok(if v.is_instance_of::<PyBool>() {
        Value::Boolean(v.extract()?)
    } else if v.is_instance_of::<PyInt>() {
        Value::Integer(v.extract()?)
    } else if v.is_instance_of::<PyString>() {
        Value::String(v.extract()?)
    } else {
        Value::Real(v.extract()?)
    })
}

/// Any FMUs ({instance: path}) connected by name, source output to destination input, as a
/// spec (no start values, nothing recorded): `aliases` {instance: {alias: (variable, factor,
/// offset)}} name a model's variable with a conversion to SI, `no_feedthrough` instances'
/// outputs are taken as free of their inputs. Raises MasterError for an unknown variable, an
/// output-to-output connection, an input fed twice, a non-Real connection, an algebraic loop.
#[pyfunction]
#[pyo3(signature = (fmus, connections, aliases=None, no_feedthrough=None))]
fn couple(
    py: Python<'_>,
    fmus: Vec<(String, String)>,
    connections: Vec<(String, String)>,
    aliases: Option<Vec<(String, Vec<(String, (String, f64, f64))>)>>,
    no_feedthrough: Option<Vec<String>>,
) -> PyResult<SystemSpec> {
    let fmus: Vec<(String, PathBuf)> = fmus.into_iter().map(|(n, p)| (n, PathBuf::from(p))).collect();
    let aliases: Vec<(String, contract::Aliases)> = aliases
        .unwrap_or_default()
        .into_iter()
        .map(|(inst, list)| {
            let c = list
                .into_iter()
                .map(|(alias, (name, factor, offset))| {
                    (alias, contract::Alias { name, factor, offset, unit: "", shown_unit: String::new() })
                })
                .collect();
            (inst, c)
        })
        .collect();
    let nf = no_feedthrough.unwrap_or_default();
    match CoreSpec::generic(&fmus, &connections, &aliases, &nf) {
        Ok(spec) => Ok(SystemSpec { spec, profile: None }),
        Err(e) => raise(py, "MasterError", e),
    }
}

// ---------------------------------------------------------------------------- results

use webtension_core::sweep::Row;
use webtension_core::system::Trajectory;

fn row_of(d: &Bound<'_, PyDict>) -> PyResult<Row> {
    let s = |k: &str| -> PyResult<Option<String>> {
        match d.get_item(k)? {
            Some(v) if !v.is_none() => Ok(Some(v.extract()?)),
            _ => Ok(None),
        }
    };
    let f = |k: &str| -> PyResult<Option<f64>> {
        match d.get_item(k)? {
            Some(v) if !v.is_none() => Ok(Some(v.extract()?)),
            _ => Ok(None),
        }
    };
    let mut row = Row {
        run_id: s("run_id")?.ok_or_else(|| PyValueError::new_err("a row without run_id"))?,
        run_index: d.get_item("run_index")?.map(|v| v.extract()).transpose()?.unwrap_or(-1),
        status: s("status")?.unwrap_or_default(),
        error: s("error")?,
        wall_s: f("wall_s")?,
        setup_s: f("setup_s")?,
        worker: s("worker")?,
        ..Default::default()
    };
    for (j, (m, _)) in metrics::COLUMNS.iter().enumerate() {
        row.metrics[j] = f(m)?;
    }
    if let Some(axes) = d.get_item("axes")? {
        row.axes =
            axes.cast::<PyDict>()?.iter().map(|(k, v)| Ok((k.extract()?, val_of(&v)?))).collect::<PyResult<_>>()?;
    }
    Ok(row)
}

fn row_dict<'py>(py: Python<'py>, r: &Row) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("run_id", &r.run_id)?;
    d.set_item("run_index", r.run_index)?;
    d.set_item("axes", pairs_dict(py, &r.axes, py_val)?)?;
    for (j, (m, _)) in metrics::COLUMNS.iter().enumerate() {
        d.set_item(*m, r.metrics[j])?;
    }
    d.set_item("status", &r.status)?;
    d.set_item("error", &r.error)?;
    d.set_item("wall_s", r.wall_s)?;
    d.set_item("setup_s", r.setup_s)?;
    d.set_item("worker", &r.worker)?;
    Ok(d)
}

fn trajectory_of(t: &Bound<'_, PyAny>) -> PyResult<Trajectory> {
    let (names, data): (Vec<String>, Vec<u8>) = t.extract()?;
    let data = data.chunks_exact(8).map(|b| f64::from_le_bytes(b.try_into().expect("8 bytes"))).collect();
    Ok(Trajectory { names, data })
}

/// The result table of a study (one definition of its schema, its parts and the resume
/// rule, for both masters): rows are kept, written as parts when due, consolidated at the end.
#[pyclass(module = "webtension_cosim._core")]
struct ResultStore {
    store: std::sync::Mutex<webtension_core::sweep::Store>,
}

#[pymethods]
impl ResultStore {
    /// Creates or checks the parts folder; the rows already there (dicts as `add` takes).
    /// Raises ResumeError for the folder of another study, naming what differs, and OSError
    /// for a folder or file that cannot be read or written.
    fn open<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        use webtension_core::sweep::TableError;
        let rows = match self.store.lock().expect("store").open() {
            Ok(r) => r,
            Err(e @ TableError::OtherStudy { .. }) => return raise(py, "ResumeError", e),
            Err(e) => return Err(pyo3::exceptions::PyOSError::new_err(e.to_string())),
        };
        let out = PyList::empty(py);
        for r in &rows {
            out.append(row_dict(py, r)?)?;
        }
        Ok(out)
    }

    /// Keeps a row (a dict: run_id, run_index, axes, the metric columns, status, error,
    /// wall_s, setup_s, worker) and writes its trajectory, (names, row-major float64 bytes).
    #[pyo3(signature = (row, trajectory=None))]
    fn add(&self, py: Python<'_>, row: &Bound<'_, PyDict>, trajectory: Option<&Bound<'_, PyAny>>) -> PyResult<()> {
        let row = row_of(row)?;
        let tr = trajectory.map(trajectory_of).transpose()?;
        match self.store.lock().expect("store").add(row, tr.as_ref()) {
            Ok(()) => Ok(()),
            Err(e) => raise(py, "MasterError", e),
        }
    }

    /// Whether the rows kept should be written now.
    fn due(&self, every_rows: usize, every_s: f64) -> bool {
        self.store.lock().expect("store").due(every_rows, every_s)
    }

    /// Writes the rows kept as a part.
    fn flush(&self, py: Python<'_>) -> PyResult<()> {
        match self.store.lock().expect("store").flush() {
            Ok(()) => Ok(()),
            Err(e) => raise(py, "MasterError", e),
        }
    }

    /// One row per run of `run_ids`, the last written of each, written to the table; the rows.
    fn consolidate<'py>(&self, py: Python<'py>, run_ids: Vec<String>) -> PyResult<Bound<'py, PyList>> {
        let rows = match self.store.lock().expect("store").consolidate(&run_ids) {
            Ok(r) => r,
            Err(e) => return raise(py, "MasterError", e),
        };
        let out = PyList::empty(py);
        for r in &rows {
            out.append(row_dict(py, r)?)?;
        }
        Ok(out)
    }

    /// The parts folder.
    #[getter]
    fn parts(&self) -> String {
        self.store.lock().expect("store").parts().display().to_string()
    }

    /// Rows written to parts by this store.
    #[getter]
    fn rows_written(&self) -> usize {
        self.store.lock().expect("store").rows_written
    }
}

/// The core's engine on the runs of a plan: one worker's two FMU instances, reused from run
/// to run (fmi2Reset); a failed run is a failed row and the next run starts on fresh ones.
#[pyclass(module = "webtension_cosim._core")]
struct NativeRunner {
    runner: std::sync::Mutex<SendRunner>,
}

/// A runner that may move between threads.
struct SendRunner(webtension_core::sweep::Runner);

// SAFETY: the runner's FMU instances are reached only through the Mutex of NativeRunner, so
// one call at a time, and FMI 2.0 (§2.1.4) allows the calls of an instance to come from any
// thread as long as they do not overlap; nothing else in the runner is tied to a thread.
unsafe impl Send for SendRunner {}

#[pymethods]
impl NativeRunner {
    /// Runs `run` (a dict of Plan.runs()) with the GIL released: (row dict, trajectory as
    /// (names, bytes) or None).
    #[allow(clippy::type_complexity)]
    fn run<'py>(
        &self,
        py: Python<'py>,
        run: &Bound<'_, PyAny>,
    ) -> PyResult<(Bound<'py, PyDict>, Option<(Vec<String>, Bound<'py, PyBytes>)>)> {
        let mut r = run_of(run)?;
        let axes = run.get_item("axes")?;
        r.axes =
            axes.cast::<PyDict>()?.iter().map(|(k, v)| Ok((k.extract()?, val_of(&v)?))).collect::<PyResult<_>>()?;
        let (row, tr) = py.detach(|| self.runner.lock().expect("runner").0.run(&r));
        let tr = tr.map(|t| {
            let bytes: Vec<u8> = t.data.iter().flat_map(|x| x.to_le_bytes()).collect();
            (t.names, PyBytes::new(py, &bytes))
        });
        Ok((row_dict(py, &row)?, tr))
    }
}

// ---------------------------------------------------------------------------- metrics

/// The metric columns of the result table: (name, unit), in order.
#[pyfunction]
fn metric_columns() -> Vec<(String, String)> {
    metrics::COLUMNS.iter().map(|(n, u)| (n.to_string(), u.to_string())).collect()
}

/// The metrics of one run (docs/studies.md, "Metrics") from its time, tension and voltages,
/// with the run's profile (SystemSpec.profile).
#[pyfunction]
#[pyo3(name = "metrics")]
fn run_metrics(
    time: Vec<f64>,
    tension: Vec<f64>,
    u_u: Vec<f64>,
    u_r: Vec<f64>,
    profile: &Bound<'_, PyDict>,
) -> PyResult<Vec<f64>> {
    let g = |k: &str| -> PyResult<f64> {
        profile.get_item(k)?.ok_or_else(|| PyValueError::new_err(format!("profile without {k}")))?.extract()
    };
    let p = Profile {
        t_ref: g("t_ref")?,
        u_max: g("u_max")?,
        t_hold: g("t_hold")?,
        v_final: g("v_final")?,
        accel: g("accel")?,
        band: g("band")?,
    };
    Ok(metrics::metrics(&time, &tension, &u_u, &u_r, &p).to_vec())
}

// ---------------------------------------------------------------------------- module

/// The module.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    // the FMUs' log messages (through the fmi crate's `log` records) kept per instance and
    // thread, so that the native engine's errors carry the FMU's own message
    webtension_core::log::install();
    m.add_function(wrap_pyfunction!(units_table, m)?)?;
    m.add_function(wrap_pyfunction!(failure_logging, m)?)?;
    m.add_function(wrap_pyfunction!(check_plant, m)?)?;
    m.add_function(wrap_pyfunction!(si, m)?)?;
    m.add_function(wrap_pyfunction!(system_data_of, m)?)?;
    m.add_function(wrap_pyfunction!(model_info, m)?)?;
    m.add_function(wrap_pyfunction!(load_study, m)?)?;
    m.add_function(wrap_pyfunction!(inline, m)?)?;
    m.add_function(wrap_pyfunction!(describe, m)?)?;
    m.add_function(wrap_pyfunction!(axis_names, m)?)?;
    m.add_function(wrap_pyfunction!(metric_columns, m)?)?;
    m.add_function(wrap_pyfunction!(run_metrics, m)?)?;
    m.add_function(wrap_pyfunction!(couple, m)?)?;
    m.add_class::<Plan>()?;
    m.add_class::<SystemSpec>()?;
    m.add_class::<ResultStore>()?;
    m.add_class::<NativeRunner>()?;
    Ok(())
}
