//! `resetshape._resetshape`: the extension module under the Python package `resetshape`.
//!
//! A thin layer over the library's application functions (`resetshape_app::commands`,
//! the same ones the CLI calls): every function takes the configuration as TOML text
//! (with the folder its relative paths resolve against), runs the job with the GIL
//! released, and returns what the CLI writes — JSON text, CSV text, or raw `f64` arrays as
//! little-endian bytes for numpy. The Python part of the package (`resetshape/*.py`)
//! turns these into objects, dicts and numpy arrays; no numerics are done there.
//!
//! No panic reaches Python: each job runs under `catch_unwind` and a panic becomes a
//! `RuntimeError`. Library errors become `ValueError` (bad input; `.field` names the
//! offending key for an invalid value), `OSError`/`FileNotFoundError` (I/O) or
//! `RuntimeError` (a numerical procedure that did not converge).

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;
use std::sync::Mutex;

use pyo3::exceptions::{PyFileNotFoundError, PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyBytes;

use resetshape::closed_loop::block::Block;
use resetshape::error::{Error, FieldPath};
use resetshape::progress::{NoProgress, Progress};
use resetshape_app::choice::{Choice, DiscretisationKind};
use resetshape_app::commands::{
    self, AnalyzeSettings, ConfigSource, ElementKind, Example, ExportFormat, ExportRequest,
    ExportedLoop, HosidfRequest, SimulateRequest,
};
use resetshape_app::config::CglpRequest;
use resetshape_app::design::{attach_tuned_for_comparison, design_with, Scope};
use resetshape_app::output::Text;

// ---------------------------------------------------------------------------------------
// Errors, panics, the GIL

fn to_py(py: Python<'_>, e: Error) -> PyErr {
    match e {
        Error::InvalidParameter { ref field, .. } => {
            // The field as Python names it: an argument as its keyword, a key as the key.
            let err = PyValueError::new_err(e.message_with(&FieldPath::keyword));
            let _ = err.value(py).setattr("field", field.keyword());
            err
        }
        Error::Io { ref source, .. } => {
            if source.kind() == std::io::ErrorKind::NotFound {
                PyFileNotFoundError::new_err(e.to_string())
            } else {
                PyOSError::new_err(e.to_string())
            }
        }
        Error::Numerics(_) => PyRuntimeError::new_err(e.to_string()),
        other => {
            let err = PyValueError::new_err(other.to_string());
            let _ = err.value(py).setattr("field", py.None());
            err
        }
    }
}

fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "(no message)".to_string()
    }
}

/// Runs `job` with the GIL released; a library error becomes a Python exception, a
/// panic a `RuntimeError`.
fn run<T, F>(py: Python<'_>, job: F) -> PyResult<T>
where
    T: Send,
    F: FnOnce() -> resetshape::Result<T> + Send,
{
    match py.allow_threads(|| catch_unwind(AssertUnwindSafe(job))) {
        Ok(Ok(v)) => Ok(v),
        Ok(Err(e)) => Err(to_py(py, e)),
        Err(payload) => Err(PyRuntimeError::new_err(format!(
            "resetshape: internal error (a bug; please report it): {}",
            panic_message(payload.as_ref())
        ))),
    }
}

/// `value` as compact JSON, refused with a `null` in it like every output of the command
/// line ([`commands::checked_json`]).
fn json_text<T: serde::Serialize>(value: &T) -> resetshape::Result<String> {
    serde_json::to_string(&commands::checked_json(value)?)
        .map_err(|e| Error::Numerics(format!("cannot serialise the results as JSON: {e}")))
}

fn f64_bytes<'py>(py: Python<'py>, x: &[f64]) -> Bound<'py, PyBytes> {
    let mut b = Vec::with_capacity(8 * x.len());
    for v in x {
        b.extend_from_slice(&v.to_le_bytes());
    }
    PyBytes::new(py, &b)
}

// ---------------------------------------------------------------------------------------
// Progress

#[derive(Default)]
struct ProgressState {
    stage: String,
    done: u64,
    total: u64,
    /// The first exception the callback raised; it is re-raised when the job ends (the
    /// callback is not called again).
    error: Option<PyErr>,
}

/// The library's [`Progress`] as calls of a Python callable `callback(stage, done, total)`,
/// made with the GIL reacquired (from whichever thread reports).
struct PyProgress {
    callback: Py<PyAny>,
    state: Mutex<ProgressState>,
}

impl PyProgress {
    fn new(callback: Py<PyAny>) -> Self {
        Self {
            callback,
            state: Mutex::new(ProgressState::default()),
        }
    }

    fn update(&self, f: impl FnOnce(&mut ProgressState)) {
        let (stage, done, total) = {
            let mut st = self.state.lock().unwrap_or_else(|e| e.into_inner());
            if st.error.is_some() {
                return;
            }
            f(&mut st);
            (st.stage.clone(), st.done, st.total)
        };
        // The state lock is not held while waiting for the GIL.
        let result = Python::with_gil(|py| {
            self.callback
                .call1(py, (stage, done, total))
                .and_then(|_| py.check_signals())
        });
        if let Err(e) = result {
            let mut st = self.state.lock().unwrap_or_else(|e| e.into_inner());
            st.error.get_or_insert(e);
        }
    }

    /// The callback's exception, if it raised one.
    fn take_error(&self) -> Option<PyErr> {
        self.state
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .error
            .take()
    }
}

impl Progress for PyProgress {
    fn start(&self, total: u64) {
        self.update(|s| {
            s.total = total;
            s.done = 0;
        });
    }
    fn stage(&self, name: &str) {
        self.update(|s| s.stage = name.to_string());
    }
    fn advance(&self, n: u64) {
        self.update(|s| s.done = s.done.saturating_add(n));
    }
    fn finish(&self) {
        self.update(|s| s.done = s.total.max(s.done));
    }
}

/// Runs `job` with the progress of `callback` (or none), re-raising the callback's error.
fn with_progress<T, F>(py: Python<'_>, callback: Option<Py<PyAny>>, job: F) -> PyResult<T>
where
    T: Send,
    F: FnOnce(&dyn Progress) -> resetshape::Result<T> + Send,
{
    let progress = callback.map(PyProgress::new);
    let out = run(py, || match &progress {
        Some(p) => job(p),
        None => job(&NoProgress),
    });
    if let Some(e) = progress.as_ref().and_then(PyProgress::take_error) {
        return Err(e);
    }
    out
}

fn source<'a>(toml: &'a str, origin: &'a str, base_dir: &'a str) -> ConfigSource<'a> {
    ConfigSource::Text {
        text: toml,
        origin,
        base_dir: Path::new(base_dir),
    }
}

// ---------------------------------------------------------------------------------------
// Configuration

/// The TOML text of a built-in configuration (`p621`, `p621-tuned`), as
/// `resetshape example NAME` prints it.
#[pyfunction]
fn example_toml(py: Python<'_>, name: &str) -> PyResult<&'static str> {
    let e = choice::<Example>(py, "name", name)?;
    Ok(commands::example_toml(e))
}

/// Validates the configuration (every check of the CLI); raises on the first error.
#[pyfunction]
fn validate(py: Python<'_>, toml: &str, origin: &str, base_dir: &str) -> PyResult<()> {
    run(py, || {
        commands::load_from(&source(toml, origin, base_dir)).map(|_| ())
    })
}

/// The TOML text as JSON (the same tables and keys; for `Problem.to_dict`).
#[pyfunction]
fn toml_to_json(py: Python<'_>, toml: &str, origin: &str) -> PyResult<String> {
    run(py, || {
        resetshape_app::config::Config::from_toml(toml, origin)?;
        let v: toml::Value = toml::from_str(toml).map_err(|e| Error::Config {
            path: origin.to_string(),
            message: e.to_string(),
        })?;
        json_text(&v)
    })
}

/// JSON text of a configuration dict as TOML text (for `Problem.from_dict`).
#[pyfunction]
fn json_to_toml(py: Python<'_>, json: &str, origin: &str) -> PyResult<String> {
    run(py, || {
        let err = |message: String| Error::Config {
            path: origin.to_string(),
            message,
        };
        let v: serde_json::Value =
            serde_json::from_str(json).map_err(|e| err(format!("not a configuration: {e}")))?;
        if !v.is_object() {
            return Err(err("the configuration must be a dict of sections".into()));
        }
        toml::to_string(&v).map_err(|e| err(format!("cannot be written as TOML: {e}")))
    })
}

/// A rational block as `(name, num, den)`; a measured one as `(name, None, None)`.
type BlockData = (String, Option<Vec<f64>>, Option<Vec<f64>>);

fn block_data(b: &Block) -> BlockData {
    match b {
        Block::Rational { name, tf } => (
            name.to_string(),
            Some(tf.num().to_vec()),
            Some(tf.den().to_vec()),
        ),
        other => (other.name().to_string(), None, None),
    }
}

/// The plant's and the linear controller's blocks, in loop order.
#[pyfunction]
fn blocks(
    py: Python<'_>,
    toml: &str,
    origin: &str,
    base_dir: &str,
) -> PyResult<(Vec<BlockData>, Vec<BlockData>)> {
    run(py, || {
        let (_, p, _) = commands::load_from(&source(toml, origin, base_dir))?;
        Ok((
            p.plant.blocks.iter().map(block_data).collect(),
            p.linear.blocks.iter().map(block_data).collect(),
        ))
    })
}

type Matrix = Vec<Vec<f64>>;

/// The CgLp's linear parts: the FORE's base-linear state space `(A_R, B_R, C_R, D_R)` and
/// reset map `A_ρ`, and the lead `C_L` as `(num, den)`.
#[pyfunction]
#[allow(clippy::type_complexity)]
fn cglp_parts(
    py: Python<'_>,
    fr_hz: f64,
    ff_hz: f64,
    gamma: f64,
    alpha: f64,
) -> PyResult<(
    (Matrix, Vec<f64>, Vec<f64>, f64, Matrix),
    (Vec<f64>, Vec<f64>),
)> {
    run(py, || {
        let c = resetshape::design::cglp::Cglp::new(fr_hz, ff_hz, gamma, Some(alpha))?;
        let f = c.fore()?;
        let mat = |m: &nalgebra::DMatrix<f64>| -> Matrix {
            (0..m.nrows())
                .map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect())
                .collect()
        };
        let fore = (
            mat(f.a_r()),
            f.b_r().iter().copied().collect(),
            f.c_r().iter().copied().collect(),
            f.d_r(),
            mat(f.a_rho()),
        );
        let lead = match c.lead()? {
            Block::Rational { tf, .. } => (tf.num().to_vec(), tf.den().to_vec()),
            _ => unreachable!("the lead is rational"),
        };
        Ok((fore, lead))
    })
}

// ---------------------------------------------------------------------------------------
// The jobs

/// `resetshape design`: `(json, text)` — the JSON of `design --json` and the tables the
/// command prints. `tuned_comparison`: also the tool's own tuned CgLp beside a fixed one
/// (what the CLI adds when it writes the report).
#[pyfunction]
#[pyo3(signature = (toml, origin, base_dir, tuned_comparison, progress=None))]
fn design(
    py: Python<'_>,
    toml: &str,
    origin: &str,
    base_dir: &str,
    tuned_comparison: bool,
    progress: Option<Py<PyAny>>,
) -> PyResult<(String, String)> {
    with_progress(py, progress, |p| {
        let (_, problem, _) = commands::load_from(&source(toml, origin, base_dir))?;
        let mut report = resetshape_app::design::design(&problem, p)?;
        if tuned_comparison && matches!(problem.cglp, Some(CglpRequest::Fixed { .. })) {
            attach_tuned_for_comparison(&problem, &mut report, p);
        }
        Ok((
            json_text(&report)?,
            resetshape_app::text::design_text(&report),
        ))
    })
}

/// One simulated case's traces: file name of `simulate --csv`, then t_s, r, y, e, u, v and
/// the reset instants, each as little-endian f64 bytes.
type Traces<'py> = (
    String,
    Bound<'py, PyBytes>,
    Bound<'py, PyBytes>,
    Bound<'py, PyBytes>,
    Bound<'py, PyBytes>,
    Bound<'py, PyBytes>,
    Bound<'py, PyBytes>,
    Bound<'py, PyBytes>,
);

/// `resetshape simulate`: `(json, text, traces)` — the JSON of `simulate --json`, the
/// printed summary, and the traces of every case (in the JSON's order).
#[pyfunction]
#[pyo3(signature = (toml, origin, base_dir, fs_hz=None))]
fn simulate<'py>(
    py: Python<'py>,
    toml: &str,
    origin: &str,
    base_dir: &str,
    fs_hz: Option<f64>,
) -> PyResult<(String, String, Vec<Traces<'py>>)> {
    let cmp = run(py, || {
        let request = SimulateRequest {
            config: None,
            json: None,
            csv_dir: None,
            fs_hz,
            text: Text::Returned,
            ..Default::default()
        };
        commands::run_simulate_from(&request, &source(toml, origin, base_dir))
    })?;
    let json = run(py, || json_text(&cmp))?;
    let traces = cmp
        .cases
        .iter()
        .map(|c| {
            let t = &c.trajectory;
            (
                commands::trace_file_name(c),
                f64_bytes(py, &t.t_s),
                f64_bytes(py, &t.r),
                f64_bytes(py, &t.y),
                f64_bytes(py, &t.e),
                f64_bytes(py, &t.u),
                f64_bytes(py, &t.v),
                f64_bytes(py, &t.reset_times_s),
            )
        })
        .collect();
    Ok((json, resetshape_app::text::simulate_text(&cmp), traces))
}

/// `([(file name, CSV text)], f_min_hz, f_max_hz)`.
type AnalyzeOut = (Vec<(String, String)>, f64, f64);

/// `resetshape analyze`: `([(file name, CSV text)], f_min_hz, f_max_hz)`, the files the
/// command writes into `--csv DIR`.
#[pyfunction]
#[pyo3(signature = (toml, origin, base_dir, f_min_hz, f_max_hz, points, harmonics, samples_per_period, exact))]
#[allow(clippy::too_many_arguments)]
fn analyze(
    py: Python<'_>,
    toml: &str,
    origin: &str,
    base_dir: &str,
    f_min_hz: Option<f64>,
    f_max_hz: Option<f64>,
    points: usize,
    harmonics: usize,
    samples_per_period: usize,
    exact: bool,
) -> PyResult<AnalyzeOut> {
    run(py, || {
        let (_, problem, _) = commands::load_from(&source(toml, origin, base_dir))?;
        let t = commands::analyze_tables(
            &problem,
            &AnalyzeSettings {
                f_min_hz,
                f_max_hz,
                points,
                harmonics,
                samples_per_period,
                exact,
            },
        )?;
        Ok((
            t.files
                .into_iter()
                .map(|(n, s)| (n.to_string(), s))
                .collect(),
            t.f_min_hz,
            t.f_max_hz,
        ))
    })
}

/// `resetshape hosidf`: the JSON the command writes.
#[pyfunction]
#[allow(clippy::too_many_arguments)]
fn hosidf(
    py: Python<'_>,
    element: &str,
    fr_hz: f64,
    gamma: f64,
    zeta: f64,
    harmonics: usize,
    f_min_hz: f64,
    f_max_hz: f64,
    points: usize,
) -> PyResult<String> {
    let element = choice::<ElementKind>(py, "element", element)?;
    run(py, || {
        commands::hosidf_value(&HosidfRequest {
            element,
            fr_hz,
            gamma,
            zeta,
            harmonics,
            f_min_hz,
            f_max_hz,
            points,
            json: "-",
        })
        .and_then(|v| json_text(&v))
    })
}

/// `value` as one of the names of `T` ([`Choice`]); the error names the keyword `field`.
fn choice<T: Choice>(py: Python<'_>, field: &str, value: &str) -> PyResult<T> {
    T::parse(field, value).map_err(|e| {
        let err = PyValueError::new_err(e.to_string());
        let _ = err.value(py).setattr("field", field);
        err
    })
}

/// `resetshape export`: writes the controller files into `out_dir`; returns `(json, text,
/// files)`: the JSON of `sampled_loop.json`, the printed summary and the written paths.
#[pyfunction]
#[pyo3(signature = (toml, origin, base_dir, out_dir, fs_hz, discretization, prewarp_hz, controller, formats, precision, prefix, reset_band, pm_tolerance_deg, allow_outside_band=false, progress=None))]
#[allow(clippy::too_many_arguments)]
fn export(
    py: Python<'_>,
    toml: &str,
    origin: &str,
    base_dir: &str,
    out_dir: &str,
    fs_hz: f64,
    discretization: Option<&str>,
    prewarp_hz: Option<f64>,
    controller: &str,
    formats: Vec<String>,
    precision: &str,
    prefix: &str,
    reset_band: f64,
    pm_tolerance_deg: f64,
    allow_outside_band: bool,
    progress: Option<Py<PyAny>>,
) -> PyResult<(String, String, Vec<String>)> {
    let discretisation = discretization
        .map(|d| choice::<DiscretisationKind>(py, "discretization", d))
        .transpose()?;
    let controller = choice::<ExportedLoop>(py, "controller", controller)?;
    let formats = formats
        .iter()
        .map(|f| choice::<ExportFormat>(py, "formats", f))
        .collect::<PyResult<Vec<_>>>()?;
    let precision = choice::<resetshape::export::Precision>(py, "precision", precision)?;
    with_progress(py, progress, |p| {
        let request = ExportRequest {
            config: None,
            out_dir: Path::new(out_dir),
            fs_hz: Some(fs_hz),
            discretisation,
            prewarp_hz,
            controller,
            formats: Some(formats),
            precision,
            prefix,
            safe_output: None,
            reset_band,
            pm_tolerance_deg,
            allow_outside_band,
            text: Text::Returned,
        };
        let o = commands::run_export_from(&request, &source(toml, origin, base_dir), p)?;
        Ok((
            json_text(&o)?,
            resetshape_app::text::export_text(&o),
            o.files.iter().map(|f| f.display().to_string()).collect(),
        ))
    })
}

fn model_kind(py: Python<'_>, model: &str) -> PyResult<resetshape::hysteresis::ModelKind> {
    choice(py, "model", model)
}

/// `resetshape hysteresis fit`: the report as JSON text; the model is written to
/// `out_model` when given.
#[pyfunction]
#[pyo3(signature = (loops_csv, model, out_model=None))]
fn hysteresis_fit(
    py: Python<'_>,
    loops_csv: &str,
    model: &str,
    out_model: Option<&str>,
) -> PyResult<String> {
    let kind = model_kind(py, model)?;
    run(py, || {
        let (report, _) = commands::run_hysteresis_fit_to(
            Path::new(loops_csv),
            kind,
            None,
            out_model.map(Path::new),
            None,
            Text::Returned,
        )?;
        json_text(&report)
    })
}

/// `resetshape hysteresis gain`: the JSON the command writes.
#[pyfunction]
fn hysteresis_gain(
    py: Python<'_>,
    model_json: &str,
    amplitudes_v: Vec<f64>,
    offset_v: f64,
    compensated: bool,
) -> PyResult<String> {
    run(py, || {
        commands::run_hysteresis_gain(Path::new(model_json), &amplitudes_v, offset_v, compensated)
            .and_then(|v| json_text(&v))
    })
}

/// `resetshape hysteresis steps`: the JSON the command writes.
#[pyfunction]
fn hysteresis_steps(
    py: Python<'_>,
    model_json: &str,
    toml: &str,
    origin: &str,
    base_dir: &str,
    travels_v: Vec<f64>,
    compensated: bool,
) -> PyResult<String> {
    run(py, || {
        let stage = resetshape_app::hysteresis_fit::load_model(Path::new(model_json))?;
        let (_, problem, _) = commands::load_from(&source(toml, origin, base_dir))?;
        let report = design_with(&problem, Scope::Loops, &NoProgress)?;
        let steps = resetshape_app::hysteresis_steps::hysteresis_steps(
            &problem,
            &report,
            &stage,
            compensated,
            &travels_v,
        )?;
        json_text(&steps)
    })
}

/// `resetshape verify`: the JSON `verify --json` writes.
#[pyfunction]
#[pyo3(signature = (model_json, toml, origin, base_dir, travels_v=None, compensated=false, compensator=None, sine_hz=None, recommend=true))]
#[allow(clippy::too_many_arguments)]
fn verify(
    py: Python<'_>,
    model_json: &str,
    toml: &str,
    origin: &str,
    base_dir: &str,
    travels_v: Option<Vec<f64>>,
    compensated: bool,
    compensator: Option<&str>,
    sine_hz: Option<f64>,
    recommend: bool,
) -> PyResult<String> {
    run(py, || {
        let request = commands::VerifyRequest {
            config: None,
            model: Path::new(model_json),
            travels_v,
            compensated,
            compensator: compensator.map(Path::new),
            sine_hz,
            no_recommend: !recommend,
            member: None,
            json: None,
            report_dir: None,
            text: Text::Returned,
        };
        let (v, _) =
            commands::run_verify_from(&request, &source(toml, origin, base_dir), &NoProgress)?;
        json_text(&v)
    })
}

/// Raises the panic of a Rust job as Python sees it (for the tests of the panic guard).
#[pyfunction]
fn _panic_for_tests(py: Python<'_>) -> PyResult<()> {
    run(py, || -> resetshape::Result<()> {
        panic!("a deliberate panic")
    })
}

/// The defaults of the jobs' arguments, as JSON text: the constants of the requests the
/// command line reads too, so that a Python default and a flag's default are one value.
#[pyfunction]
fn defaults() -> String {
    use resetshape_app::hysteresis_steps::DEFAULT_TRAVELS_V;
    use resetshape_app::verify::DEFAULT_TRAVELS_V as VERIFY_TRAVELS_V;
    let h = HosidfRequest::DEFAULT;
    let a = AnalyzeSettings::DEFAULT;
    serde_json::json!({
        "hosidf": {
            "element": h.element.name(),
            "fr_hz": h.fr_hz,
            "gamma": h.gamma,
            "zeta": h.zeta,
            "harmonics": h.harmonics,
            "f_min_hz": h.f_min_hz,
            "f_max_hz": h.f_max_hz,
            "points": h.points,
        },
        "analyze": {
            "points": a.points,
            "harmonics": a.harmonics,
            "samples_per_period": a.samples_per_period,
            "exact": a.exact,
        },
        "export": {
            "controller": ExportRequest::DEFAULT_CONTROLLER.name().replace('-', "_"),
            "formats": ExportRequest::DEFAULT_FORMATS.iter().map(|f| f.name()).collect::<Vec<_>>(),
            "precision": ExportRequest::DEFAULT_PRECISION.name(),
            "prefix": ExportRequest::DEFAULT_PREFIX,
            "reset_band": ExportRequest::DEFAULT_RESET_BAND,
            "pm_tolerance_deg": ExportRequest::DEFAULT_PM_TOLERANCE_DEG,
        },
        "hysteresis_steps": { "travels_v": DEFAULT_TRAVELS_V },
        "verify": { "travels_v": VERIFY_TRAVELS_V },
    })
    .to_string()
}

// ---------------------------------------------------------------------------------------
// The designer

/// A running `resetshape serve` (the same server, on a thread of this process):
/// `url` is the line the command prints; `shutdown()` stops it and frees the port.
#[pyclass(module = "resetshape._resetshape")]
struct Designer {
    #[pyo3(get)]
    url: String,
    stop: resetshape_app::serve::Stop,
    thread: Mutex<Option<std::thread::JoinHandle<resetshape::Result<()>>>>,
}

#[pymethods]
impl Designer {
    /// Stops the server (the jobs running finish first); a second call does nothing.
    fn shutdown(&self, py: Python<'_>) -> PyResult<()> {
        let handle = self.thread.lock().ok().and_then(|mut t| t.take());
        if let Some(h) = handle {
            self.stop.stop();
            return match py.allow_threads(|| h.join()) {
                Ok(r) => r.map_err(|e| to_py(py, e)),
                Err(p) => Err(PyRuntimeError::new_err(format!(
                    "resetshape: internal error (a bug; please report it): {}",
                    panic_message(p.as_ref())
                ))),
            };
        }
        Ok(())
    }

    /// Whether the server still runs.
    #[getter]
    fn running(&self) -> bool {
        self.thread
            .lock()
            .map(|t| t.as_ref().is_some_and(|h| !h.is_finished()))
            .unwrap_or(false)
    }
}

impl Drop for Designer {
    fn drop(&mut self) {
        if let Ok(mut t) = self.thread.lock() {
            if let Some(h) = t.take() {
                self.stop.stop();
                let _ = h.join();
            }
        }
    }
}

/// `resetshape serve`: the designer on the configuration `toml`, on 127.0.0.1:`port`
/// (0: a free one), served by a thread of this process until `shutdown()`.
#[pyfunction]
#[pyo3(signature = (toml, origin, base_dir, port=0))]
fn serve(
    py: Python<'_>,
    toml: &str,
    origin: &str,
    base_dir: &str,
    port: u16,
) -> PyResult<Designer> {
    let server = run(py, || {
        let session = resetshape_app::serve::designer::Session::from_text(
            toml.to_string(),
            origin.to_string(),
            base_dir.into(),
        )?;
        resetshape_app::serve::Server::bind_session(session, port)
    })?;
    let url = server.url();
    let stop = server.stop_handle();
    let thread = std::thread::Builder::new()
        .name("resetshape-serve".into())
        .spawn(move || server.run())
        .map_err(|e| PyOSError::new_err(format!("resetshape: cannot start the server: {e}")))?;
    Ok(Designer {
        url,
        stop,
        thread: Mutex::new(Some(thread)),
    })
}

#[pymodule]
fn _resetshape(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(defaults, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_function(wrap_pyfunction!(example_toml, m)?)?;
    m.add_function(wrap_pyfunction!(validate, m)?)?;
    m.add_function(wrap_pyfunction!(toml_to_json, m)?)?;
    m.add_function(wrap_pyfunction!(json_to_toml, m)?)?;
    m.add_function(wrap_pyfunction!(blocks, m)?)?;
    m.add_function(wrap_pyfunction!(cglp_parts, m)?)?;
    m.add_function(wrap_pyfunction!(design, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(analyze, m)?)?;
    m.add_function(wrap_pyfunction!(hosidf, m)?)?;
    m.add_function(wrap_pyfunction!(export, m)?)?;
    m.add_function(wrap_pyfunction!(hysteresis_fit, m)?)?;
    m.add_function(wrap_pyfunction!(hysteresis_gain, m)?)?;
    m.add_function(wrap_pyfunction!(hysteresis_steps, m)?)?;
    m.add_function(wrap_pyfunction!(verify, m)?)?;
    m.add_function(wrap_pyfunction!(serve, m)?)?;
    m.add_class::<Designer>()?;
    m.add_function(wrap_pyfunction!(_panic_for_tests, m)?)?;
    Ok(())
}
