//! `fjr._fjr`: the Python module's native part. Thin: every computation is `fjr_core` (the
//! closed loop, the gain checker, the CSV columns) or `fjr_sweep` (parameters, sweeps, result
//! files); this file converts to and from Python and releases the GIL around every simulation.
//! The Python package `fjr` (python/fjr/) wraps it with NumPy, pandas, tqdm, Dask and Optuna.

use fjr_core::columns::{Cell, COLUMNS};
use fjr_core::params::{ParamSources, ParamValue};
use fjr_core::sim::{self, Scenario};
use fjr_sweep::engine;
use fjr_sweep::journal::Journal as RsJournal;
use fjr_sweep::params::ParamInput;
use fjr_sweep::row;
use fjr_sweep::spec::Spec;
use pyo3::create_exception;
use pyo3::exceptions::{PyOSError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyList};
use rayon::prelude::*;
use std::path::PathBuf;

create_exception!(
    fjr,
    ParamError,
    PyValueError,
    "A bad parameter, params file or override: the message names the parameter, the value and the rule, as `fjr sim` prints it."
);
create_exception!(
    fjr,
    SpecError,
    PyValueError,
    "A bad sweep spec: the message names the field and what is wrong with it, as `fjr sweep` prints it."
);

fn param_err(e: impl std::fmt::Display) -> PyErr {
    ParamError::new_err(e.to_string())
}

/// A configuration: params files (read once) and `NODE:NAME:=VALUE` overrides, resolved and
/// validated as `fjr sim --params-file … -p …` resolves them.
#[pyclass(frozen, module = "fjr._fjr")]
struct Params {
    input: ParamInput,
    scenario: fjr_core::config::ScenarioParams,
}

impl Params {
    fn build(input: ParamInput) -> PyResult<Self> {
        let scenario = input.resolve().map_err(param_err)?;
        Ok(Self { input, scenario })
    }

    fn scenario(&self, duration: f64) -> PyResult<Scenario> {
        if !(duration.is_finite() && duration > 0.0) {
            return Err(param_err(format!(
                "--duration {duration}: must be finite and > 0"
            )));
        }
        Scenario::from_params(&self.scenario, duration).map_err(param_err)
    }
}

fn to_py<'py>(py: Python<'py>, v: &ParamValue) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        ParamValue::Bool(b) => b.into_pyobject(py)?.to_owned().into_any(),
        ParamValue::Integer(i) => i.into_pyobject(py)?.into_any(),
        ParamValue::Double(d) => d.into_pyobject(py)?.into_any(),
        ParamValue::String(s) => s.into_pyobject(py)?.into_any(),
        ParamValue::BoolArray(v) => PyList::new(py, v)?.into_any(),
        ParamValue::IntegerArray(v) => PyList::new(py, v)?.into_any(),
        ParamValue::DoubleArray(v) => PyList::new(py, v)?.into_any(),
        ParamValue::StringArray(v) => PyList::new(py, v)?.into_any(),
    })
}

#[pymethods]
impl Params {
    /// Reads params files (later ones override earlier ones) and applies `NODE:NAME:=VALUE`
    /// overrides (they beat every file).
    #[staticmethod]
    #[pyo3(signature = (files, overrides = Vec::new()))]
    fn from_files(files: Vec<PathBuf>, overrides: Vec<String>) -> PyResult<Self> {
        Self::build(ParamInput::from_paths(&files, overrides).map_err(param_err)?)
    }

    /// Like `from_files`, from (name, text) pairs already in memory.
    #[staticmethod]
    #[pyo3(signature = (texts, overrides = Vec::new()))]
    fn from_texts(texts: Vec<(String, String)>, overrides: Vec<String>) -> PyResult<Self> {
        Self::build(ParamInput {
            files: ParamSources {
                files: texts,
                overrides: Vec::new(),
            },
            overrides,
        })
    }

    /// A new configuration with more overrides (after this one's: they win).
    fn with_overrides(&self, overrides: Vec<String>) -> PyResult<Self> {
        let mut input = self.input.clone();
        input.overrides.extend(overrides);
        Self::build(input)
    }

    /// The value of `NODE:NAME` (NODE = plant or controller).
    fn get<'py>(&self, py: Python<'py>, key: &str) -> PyResult<Bound<'py, PyAny>> {
        let (node, name) = key
            .split_once(':')
            .ok_or_else(|| PyValueError::new_err(format!("{key}: expected NODE:NAME")))?;
        let set = match node {
            "plant" => &self.scenario.plant,
            "controller" => &self.scenario.controller,
            other => {
                return Err(PyValueError::new_err(format!(
                    "{key}: unknown node '{other}' (plant or controller)"
                )))
            }
        };
        let v = set
            .try_get(name)
            .ok_or_else(|| PyKeyError_new(format!("unknown parameter '{name}' of {node}")))?;
        to_py(py, v)
    }

    /// Every parameter of one node (`plant` or `controller`) as a dict name → value.
    fn node<'py>(&self, py: Python<'py>, node: &str) -> PyResult<Bound<'py, PyDict>> {
        let set = match node {
            "plant" => &self.scenario.plant,
            "controller" => &self.scenario.controller,
            other => {
                return Err(PyValueError::new_err(format!(
                    "unknown node '{other}' (plant or controller)"
                )))
            }
        };
        let d = PyDict::new(py);
        for (k, v) in set.iter() {
            d.set_item(k, to_py(py, v)?)?;
        }
        Ok(d)
    }

    /// The params files' names, in order.
    #[getter]
    fn files(&self) -> Vec<String> {
        self.input.files.files.iter().map(|f| f.0.clone()).collect()
    }

    /// The overrides, in order.
    #[getter]
    fn overrides(&self) -> Vec<String> {
        self.input.overrides.clone()
    }

    /// (name, text) of the params files.
    fn texts(&self) -> Vec<(String, String)> {
        self.input.files.files.clone()
    }
}

#[allow(non_snake_case)]
fn PyKeyError_new(m: String) -> PyErr {
    pyo3::exceptions::PyKeyError::new_err(m)
}

/// One run's columns and metrics, before they become NumPy arrays in Python.
struct RunData {
    columns: Vec<Vec<f64>>,
    mode: Vec<&'static str>,
    metrics_json: String,
    diverged: Option<(f64, String)>,
}

fn simulate_rs(sc: &Scenario, delay_periods: usize) -> RunData {
    // As `fjr sim`: the same loop, every sample kept, the same metrics function.
    let mut samples = Vec::with_capacity(sc.steps());
    let div = sim::run_delayed(sc, delay_periods, |s| samples.push(*s));
    let m = sc.metrics(&samples, div.as_ref());
    let numeric = COLUMNS.len() - 1;
    let mut columns = vec![Vec::with_capacity(samples.len()); numeric];
    let mut mode = Vec::with_capacity(samples.len());
    for s in &samples {
        for (c, col) in COLUMNS.iter().enumerate() {
            match (col.value)(s, sc) {
                Cell::Num(x) => columns[c].push(x),
                Cell::Text(t) => mode.push(t),
            }
        }
    }
    RunData {
        columns,
        mode,
        metrics_json: serde_json::to_string_pretty(&m).unwrap_or_default(),
        diverged: div.map(|d| (d.t, d.reason)),
    }
}

fn run_to_py<'py>(py: Python<'py>, r: RunData) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let names: Vec<&str> = COLUMNS.iter().map(|c| c.name).collect();
    d.set_item("names", names)?;
    let data = PyList::empty(py);
    for col in &r.columns {
        let bytes: Vec<u8> = col.iter().flat_map(|x| x.to_le_bytes()).collect();
        data.append(PyBytes::new(py, &bytes))?;
    }
    d.set_item("data", data)?;
    d.set_item("mode", r.mode)?;
    d.set_item("metrics_json", r.metrics_json)?;
    d.set_item("diverged", r.diverged)?;
    Ok(d)
}

/// Runs the closed loop of `fjr sim` (GIL released). Returns the CSV's columns (little-endian
/// f64 bytes, in column order, `mode` as strings), the metrics as JSON and the divergence.
#[pyfunction]
#[pyo3(signature = (params, duration = 12.0, delay_periods = 0))]
fn simulate<'py>(
    py: Python<'py>,
    params: &Params,
    duration: f64,
    delay_periods: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let sc = params.scenario(duration)?;
    let r = py.detach(|| simulate_rs(&sc, delay_periods));
    run_to_py(py, r)
}

/// `simulate` for many configurations on `threads` worker threads (0: every CPU), GIL released;
/// results in the order given.
#[pyfunction]
#[pyo3(signature = (params, duration = 12.0, delay_periods = 0, threads = 0))]
fn simulate_many<'py>(
    py: Python<'py>,
    params: Vec<PyRef<'py, Params>>,
    duration: f64,
    delay_periods: usize,
    threads: usize,
) -> PyResult<Vec<Bound<'py, PyDict>>> {
    let scs: Vec<Scenario> = params
        .iter()
        .map(|p| p.scenario(duration))
        .collect::<PyResult<_>>()?;
    let pool = engine::pool(threads).map_err(PyOSError::new_err)?;
    let runs: Vec<RunData> = py.detach(|| {
        pool.install(|| {
            scs.par_iter()
                .map(|sc| simulate_rs(sc, delay_periods))
                .collect()
        })
    });
    runs.into_iter().map(|r| run_to_py(py, r)).collect()
}

/// (label, statement, detail, holds).
type ConditionTuple = (String, String, String, bool);

/// The paper's stability conditions Eqs.(46), (47), (57) as `fjr check-gains` evaluates them:
/// (label, statement, detail, holds) per condition, and the CLI's report text.
#[pyfunction]
fn check_gains(params: &Params) -> PyResult<(Vec<ConditionTuple>, String)> {
    let sc = params.scenario(1.0)?;
    let conds = fjr_sweep::run::check_gains(&sc);
    let report = fjr_core::gains::report(&conds);
    Ok((
        conds
            .into_iter()
            .map(|c| (c.label, c.statement, c.detail, c.pass))
            .collect(),
        report,
    ))
}

/// A parsed, validated sweep spec.
#[pyclass(frozen, module = "fjr._fjr")]
struct SweepSpec {
    spec: Spec,
    text: String,
    base_dir: PathBuf,
}

#[pymethods]
impl SweepSpec {
    /// Parses a spec's YAML (or JSON) text; `params_files` are relative to `base_dir`.
    #[staticmethod]
    fn parse(text: String, base_dir: PathBuf) -> PyResult<Self> {
        let spec = Spec::parse(&text, &base_dir).map_err(|e| SpecError::new_err(e.to_string()))?;
        Ok(Self {
            spec,
            text,
            base_dir,
        })
    }

    /// Parses a spec as `parse` does, with the params files' texts given as (path, text) pairs
    /// instead of read from disk (what `portable` returns; a Dask worker needs no shared disk).
    #[staticmethod]
    fn parse_portable(
        text: String,
        base_dir: PathBuf,
        files: Vec<(String, String)>,
    ) -> PyResult<Self> {
        let read = |p: &std::path::Path| {
            let key = p.display().to_string();
            files
                .iter()
                .find(|(n, _)| *n == key)
                .map(|(_, t)| t.clone())
                .ok_or_else(|| std::io::Error::from(std::io::ErrorKind::NotFound))
        };
        let spec = Spec::parse_with(&text, &base_dir, &read)
            .map_err(|e| SpecError::new_err(e.to_string()))?;
        Ok(Self {
            spec,
            text,
            base_dir,
        })
    }

    /// (text, base_dir, files): everything `parse_portable` needs, files as (path, text).
    fn portable(&self) -> (String, PathBuf, Vec<(String, String)>) {
        (
            self.text.clone(),
            self.base_dir.clone(),
            self.spec.base.files.files.clone(),
        )
    }

    /// Number of runs.
    #[getter]
    fn runs(&self) -> usize {
        self.spec.runs()
    }

    /// The result table's columns.
    #[getter]
    fn header(&self) -> Vec<String> {
        row::header(&self.spec)
    }

    /// The swept parameters' keys, in order.
    #[getter]
    fn axes(&self) -> Vec<String> {
        self.spec.axes.iter().map(|a| a.key.clone()).collect()
    }

    /// The spec's text and folder (what a Dask task needs to parse it again).
    #[getter]
    fn source(&self) -> (String, PathBuf) {
        (self.text.clone(), self.base_dir.clone())
    }

    /// The fingerprint a resumed result file must carry.
    #[getter]
    fn fingerprint(&self) -> String {
        self.spec.fingerprint()
    }

    /// The duration of every run [s].
    #[getter]
    fn duration(&self) -> f64 {
        self.spec.duration
    }

    /// The axes' values of run `i`.
    fn values(&self, i: usize) -> PyResult<Vec<f64>> {
        if i >= self.spec.runs() {
            return Err(PyValueError::new_err(format!(
                "run {i}: the sweep has {} runs",
                self.spec.runs()
            )));
        }
        Ok(self.spec.values(i))
    }

    /// The overrides run `i` adds to the base configuration.
    fn overrides(&self, i: usize) -> PyResult<Vec<String>> {
        let v: Vec<Option<f64>> = self.values(i)?.into_iter().map(Some).collect();
        Ok(self.spec.overrides(&v))
    }

    /// Runs `runs` on `threads` worker threads (0: every CPU), GIL released: (run, CSV line) per
    /// run, in the order given.
    #[pyo3(signature = (runs, threads = 0))]
    fn run_lines(
        &self,
        py: Python<'_>,
        runs: Vec<usize>,
        threads: usize,
    ) -> PyResult<Vec<(usize, String)>> {
        if let Some(bad) = runs.iter().find(|&&i| i >= self.spec.runs()) {
            return Err(PyValueError::new_err(format!(
                "run {bad}: the sweep has {} runs",
                self.spec.runs()
            )));
        }
        let pool = engine::pool(threads).map_err(PyOSError::new_err)?;
        let spec = &self.spec;
        Ok(py.detach(|| {
            engine::run_rows(spec, &runs, &pool)
                .into_iter()
                .map(|r| (r.run, r.csv_line()))
                .collect()
        }))
    }
}

/// A sweep's result file, written as runs finish and resumed after an interruption
/// (`fjr_sweep::journal`).
#[pyclass(module = "fjr._fjr")]
struct Journal {
    inner: Option<RsJournal>,
}

impl Journal {
    fn get(&mut self) -> PyResult<&mut RsJournal> {
        self.inner
            .as_mut()
            .ok_or_else(|| PyValueError::new_err("the journal is finished"))
    }
}

#[pymethods]
impl Journal {
    /// Opens or resumes the result file `out` of `spec` (`out.partial` until complete).
    #[staticmethod]
    #[pyo3(signature = (out, spec, fresh = false))]
    fn open(out: PathBuf, spec: &SweepSpec, fresh: bool) -> PyResult<Self> {
        let s = &spec.spec;
        let j = RsJournal::open(
            &out,
            &s.fingerprint(),
            &row::header_line(s),
            s.runs(),
            fresh,
        )
        .map_err(|e| match e {
            fjr_sweep::journal::JournalError::Io(..) => PyOSError::new_err(e.to_string()),
            _ => SpecError::new_err(e.to_string()),
        })?;
        Ok(Self { inner: Some(j) })
    }

    /// The runs already in the file.
    fn done(&mut self) -> PyResult<Vec<usize>> {
        Ok(self.get()?.done().iter().copied().collect())
    }

    /// True when every run is in.
    #[getter]
    fn complete(&mut self) -> PyResult<bool> {
        Ok(self.get()?.complete())
    }

    /// The partial file's path.
    #[getter]
    fn partial_path(&mut self) -> PyResult<PathBuf> {
        Ok(self.get()?.partial_path().to_path_buf())
    }

    /// Appends finished runs: (run, CSV line) pairs, in one write.
    fn append(&mut self, rows: Vec<(usize, String)>) -> PyResult<()> {
        self.get()?
            .append(&rows)
            .map_err(|e| PyOSError::new_err(e.to_string()))
    }

    /// The table so far: header and rows sorted by run.
    fn sorted_text(&mut self) -> PyResult<String> {
        self.get()?
            .sorted_text()
            .map_err(|e| PyOSError::new_err(e.to_string()))
    }

    /// Writes the finished CSV (sorted) under its final name and removes the partial file.
    fn finish(&mut self) -> PyResult<PathBuf> {
        let j = self
            .inner
            .take()
            .ok_or_else(|| PyValueError::new_err("the journal is finished"))?;
        j.finish().map_err(|e| PyOSError::new_err(e.to_string()))
    }

    /// Removes the partial file (once the caller has written the table itself).
    fn discard(&mut self) -> PyResult<()> {
        let j = self
            .inner
            .take()
            .ok_or_else(|| PyValueError::new_err("the journal is finished"))?;
        j.discard().map_err(|e| PyOSError::new_err(e.to_string()))
    }
}

/// The native part of the `fjr` package.
#[pymodule]
fn _fjr(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("ParamError", py.get_type::<ParamError>())?;
    m.add("SpecError", py.get_type::<SpecError>())?;
    m.add_class::<Params>()?;
    m.add_class::<SweepSpec>()?;
    m.add_class::<Journal>()?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(simulate_many, m)?)?;
    m.add_function(wrap_pyfunction!(check_gains, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
