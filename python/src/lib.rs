//! `ascentmc._native`: the engine's entry points for the Python package (python/ascentmc).
//!
//! Thin on purpose: each function calls the library the way the command line does, with the
//! GIL released while it works; errors become Python exceptions carrying the command line's
//! messages (ValueError for a bad spec, vehicle or input, OSError for files, RuntimeError for a
//! solver or backend that fails; a panic becomes a RuntimeError, never an abort); tables go to
//! pyarrow through the Arrow C stream interface (a PyCapsule named "arrow_array_stream"), the
//! buffers handed over, not copied. The Python layer (`ascentmc/__init__.py`) shapes the API.

use arrow::ffi_stream::FFI_ArrowArrayStream;
use arrow::record_batch::{RecordBatch, RecordBatchIterator};
use ascentmc::backend::BackendChoice;
use ascentmc::campaign::definition::inputs::INPUTS;
use ascentmc::campaign::execution::manifest::{point_dir, point_label, Manifest};
use ascentmc::campaign::{CampaignError, CampaignOptions, Watch};
use ascentmc::commands::{self, error_chain};
use ascentmc::guidance::inner::Variant;
use ascentmc::output::Table;
use clap::ValueEnum;
use pyo3::exceptions::{PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyCapsule;
use std::ffi::CStr;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// The capsule name the Arrow PyCapsule interface gives a stream.
const STREAM: &CStr = c"arrow_array_stream";

/// How often a campaign in flight looks for Ctrl-C and reports its progress.
const POLL: Duration = Duration::from_millis(100);
/// How often the waiting thread looks whether the campaign's thread has ended.
const TICK: Duration = Duration::from_millis(5);

/// A table as an Arrow C stream in a capsule: pyarrow takes the buffers over.
fn stream<'py>(py: Python<'py>, t: &Table) -> PyResult<Bound<'py, PyCapsule>> {
    let b = t
        .to_record_batch()
        .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    let schema = b.schema();
    let reader = RecordBatchIterator::new(std::iter::once(Ok::<RecordBatch, _>(b)), schema);
    PyCapsule::new_with_value(py, FFI_ArrowArrayStream::new(Box::new(reader)), STREAM)
}

/// Run `f` with the GIL released; a panic in it becomes a RuntimeError.
fn detached<T: Send, F: FnOnce() -> T + Send>(py: Python<'_>, f: F) -> PyResult<T> {
    py.detach(|| catch_unwind(AssertUnwindSafe(f)))
        .map_err(panic_error)
}

/// A panic's payload as the RuntimeError it becomes.
fn panic_error(p: Box<dyn std::any::Any + Send>) -> PyErr {
    let text = p
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "a panic".into());
    PyRuntimeError::new_err(format!("ascentmc: internal error: {text}"))
}

/// Wait, the GIL released, until `worker` ends or `limit` passes (None: until it ends).
fn wait_for<T>(py: Python<'_>, worker: &std::thread::JoinHandle<T>, limit: Option<Duration>) {
    py.detach(|| {
        let t0 = Instant::now();
        while !worker.is_finished() && limit.is_none_or(|l| t0.elapsed() < l) {
            std::thread::sleep(TICK);
        }
    });
}

/// An error of the command-line layer as the exception a Python caller expects: a file that
/// cannot be read or written is an OSError, a solver or guidance failure a RuntimeError, and
/// anything else (the inputs' checks, a bad vehicle file) a ValueError; the message is the
/// command line's.
fn command_error(e: anyhow::Error) -> PyErr {
    let text = error_chain(&e);
    if e.chain()
        .any(|c| c.downcast_ref::<std::io::Error>().is_some())
    {
        PyOSError::new_err(text)
    } else if e.chain().any(|c| {
        c.downcast_ref::<ascentmc::guidance::GuidanceError>()
            .is_some()
            || c.downcast_ref::<ascentmc::ocp::start::StartError>()
                .is_some()
    }) {
        PyRuntimeError::new_err(text)
    } else {
        PyValueError::new_err(text)
    }
}

/// A campaign's error as its exception: a bad spec or option is a ValueError (its message
/// carries file:line:column and the key), a file an OSError, the rest a RuntimeError.
fn campaign_error(e: CampaignError) -> PyErr {
    let text = e.to_string();
    match e {
        CampaignError::Spec(_) | CampaignError::Usage(_) => PyValueError::new_err(text),
        CampaignError::Io { .. } => PyOSError::new_err(text),
        CampaignError::Output(ascentmc::output::OutputError::Io { .. }) => PyOSError::new_err(text),
        _ => PyRuntimeError::new_err(text),
    }
}

fn value_enum<T: ValueEnum>(what: &str, s: &str) -> PyResult<T> {
    T::from_str(s, true).map_err(|_| {
        let names: Vec<String> = T::value_variants()
            .iter()
            .filter_map(|v| v.to_possible_value().map(|p| format!("{:?}", p.get_name())))
            .collect();
        PyValueError::new_err(format!(
            "{what} = {s:?}: expected one of {}",
            names.join(", ")
        ))
    })
}

/// `reference(vehicle, variant, dt, arcs1, arcs2, iyy_scale)`: summary.json's text, the
/// trajectory and the gain schedule (as `ascentmc reference` writes them); `None` takes the
/// command line's default.
#[pyfunction]
#[pyo3(signature = (vehicle, variant, dt, arcs1, arcs2, iyy_scale))]
fn reference<'py>(
    py: Python<'py>,
    vehicle: Option<PathBuf>,
    variant: &str,
    dt: Option<f64>,
    arcs1: Option<usize>,
    arcs2: Option<usize>,
    iyy_scale: f64,
) -> PyResult<(String, Bound<'py, PyCapsule>, Bound<'py, PyCapsule>)> {
    let variant: Variant = value_enum("variant", variant)?;
    let d = ascentmc::SolveSettings::default();
    let (dt, arcs1, arcs2) = (
        dt.unwrap_or(d.dt),
        arcs1.unwrap_or(d.n1),
        arcs2.unwrap_or(d.n2),
    );
    let solved = detached(py, || {
        commands::reference::solve(vehicle.as_deref(), dt, (arcs1, arcs2), variant, iyy_scale)
    })?
    .map_err(command_error)?;
    let summary = solved.summary.to_string();
    let trajectory = solved.reference.table();
    let schedule = solved.gains.schedule.table();
    Ok((summary, stream(py, &trajectory)?, stream(py, &schedule)?))
}

/// The names `simulate` takes as inputs: the campaign's columns, values as flown.
#[pyfunction]
fn input_names() -> Vec<(&'static str, &'static str, &'static str)> {
    INPUTS
        .iter()
        .map(|i| (i.column, i.column_unit, i.column_meaning))
        .collect()
}

/// `simulate(...)`: one closed-loop run as `ascentmc simulate --json` flies it; its summary's
/// text and, where `history`, the time history.
#[pyfunction]
#[pyo3(signature = (inputs, vehicle, gains_iyy_scale, alpha_constraint, pitch_rate_reference,
    no_outer_loop, unlimited_attitude, alpha_switch_fraction, dt, step_mode, max_steps, gimbal_limit_deg, variant,
    history))]
#[allow(clippy::too_many_arguments)]
fn simulate<'py>(
    py: Python<'py>,
    inputs: Vec<(String, f64)>,
    vehicle: Option<PathBuf>,
    gains_iyy_scale: f64,
    alpha_constraint: bool,
    pitch_rate_reference: bool,
    no_outer_loop: bool,
    unlimited_attitude: bool,
    alpha_switch_fraction: Option<f64>,
    dt: Option<f64>,
    step_mode: &str,
    max_steps: Option<u32>,
    gimbal_limit_deg: Option<String>,
    variant: &str,
    history: bool,
) -> PyResult<(String, Option<Bound<'py, PyCapsule>>)> {
    let mut a = commands::simulate::SimulateArgs::default();
    for (name, v) in inputs {
        let Some(j) = INPUTS.iter().position(|i| i.column == name) else {
            let known: Vec<&str> = INPUTS.iter().map(|i| i.column).collect();
            return Err(PyValueError::new_err(format!(
                "simulate: no input named {name:?}; the inputs are {}",
                known.join(", ")
            )));
        };
        a.inputs.values.push((j, v));
    }
    a.vehicle = vehicle;
    a.gains_iyy_scale = gains_iyy_scale;
    a.alpha_constraint = alpha_constraint;
    a.pitch_rate_reference = pitch_rate_reference;
    a.no_outer_loop = no_outer_loop;
    a.unlimited_attitude = unlimited_attitude;
    a.alpha_switch_fraction = alpha_switch_fraction;
    if let Some(dt) = dt {
        a.dt = dt;
    }
    a.step_mode = value_enum("step_mode", step_mode)?;
    if let Some(n) = max_steps {
        a.max_steps = n;
    }
    if let Some(g) = gimbal_limit_deg {
        a.gimbal_limit_deg = Some(
            commands::simulate::parse_gimbal_limit(&g)
                .map_err(|m| PyValueError::new_err(format!("gimbal_limit_deg = {g}: {m}")))?,
        );
    }
    a.variant = value_enum("variant", variant)?;
    let run = detached(py, || commands::simulate::fly_one(&a, history))?.map_err(command_error)?;
    let h = match &run.history {
        Some(t) => Some(stream(py, t)?),
        None => None,
    };
    Ok((run.json.to_string(), h))
}

/// A spec given as JSON (a Python dict) as TOML text.
#[pyfunction]
fn spec_toml(json: &str) -> PyResult<String> {
    let v: serde_json::Value =
        serde_json::from_str(json).map_err(|e| PyValueError::new_err(e.to_string()))?;
    toml::to_string(&v).map_err(|e| PyValueError::new_err(format!("the spec as TOML: {e}")))
}

/// The top-level keys and tables of spec text, as a JSON list (None where the text is not
/// TOML: the campaign then says why, located).
#[pyfunction]
fn spec_keys(text: &str) -> Option<String> {
    let t: toml::Table = text.parse().ok()?;
    serde_json::to_string(&t.keys().collect::<Vec<_>>()).ok()
}

/// Where the spec of `campaign` comes from.
enum SpecSource {
    File(PathBuf),
    Text(String, PathBuf),
}

/// `campaign(path, text, origin, out, runs, backend, resume, lines, on_progress)`: run a
/// campaign from a spec file (`path`) or spec text (`text`, named `origin`), as `ascentmc
/// campaign` does. The GIL is released while it flies; every 0.1 s the calling thread gives
/// `on_progress(done, total)` the runs done and looks for Ctrl-C, which stops the campaign
/// before its next chunk (the folder is left as a kill leaves it: `resume` finishes it) and
/// raises KeyboardInterrupt. `lines`: the command line's own progress on stderr instead.
/// Returns the outcome as JSON text.
#[pyfunction]
#[pyo3(signature = (path, text, origin, out, runs, backend, resume, lines, on_progress))]
#[allow(clippy::too_many_arguments)]
fn campaign(
    py: Python<'_>,
    path: Option<PathBuf>,
    text: Option<String>,
    origin: PathBuf,
    out: Option<PathBuf>,
    runs: Option<i64>,
    backend: &str,
    resume: bool,
    lines: bool,
    on_progress: Option<Py<PyAny>>,
) -> PyResult<String> {
    let source = match (path, text) {
        (Some(p), None) => SpecSource::File(p),
        (None, Some(t)) => SpecSource::Text(t, origin),
        _ => return Err(PyValueError::new_err("campaign: a spec file or spec text")),
    };
    let runs = match runs {
        None => None,
        Some(n) if n > 0 => Some(n as usize),
        Some(n) => {
            return Err(PyValueError::new_err(format!(
                "runs = {n}: the number of runs must be positive"
            )))
        }
    };
    let watch = Arc::new(Watch::default());
    let opts = CampaignOptions {
        backend: Some(value_enum::<BackendChoice>("backend", backend)?),
        runs,
        out,
        resume,
        progress: lines,
        watch: Some(watch.clone()),
        ..CampaignOptions::default()
    };
    // A panic in the campaign's thread comes back from join() as its payload.
    let worker = std::thread::spawn(move || match &source {
        SpecSource::File(p) => ascentmc::campaign::run(p, &opts),
        SpecSource::Text(t, o) => ascentmc::campaign::run_text(t, o, &opts),
    });
    let report = |py: Python<'_>| -> PyResult<()> {
        if let Some(cb) = &on_progress {
            cb.call1(py, watch.progress())?;
        }
        Ok(())
    };
    loop {
        wait_for(py, &worker, Some(POLL));
        if worker.is_finished() {
            break;
        }
        if let Err(e) = report(py).and_then(|_| py.check_signals()) {
            // Stop the campaign, let its chunk in flight be written, and raise `e`.
            watch.stop();
            wait_for(py, &worker, None);
            let _ = worker.join();
            return Err(e);
        }
    }
    let outcome = worker
        .join()
        .map_err(panic_error)?
        .map_err(campaign_error)?;
    report(py)?;
    Ok(serde_json::json!({
        "out": outcome.out,
        "chunks_run": outcome.chunks_run,
        "chunks_skipped": outcome.chunks_skipped,
        "chunks_repaired": outcome.chunks_repaired,
        "complete": outcome.complete,
        "stopped": outcome.stopped,
        "backend": outcome.backend,
        "seconds": outcome.seconds,
    })
    .to_string())
}

/// The manifest of a campaign folder, as JSON text (a ValueError where there is none).
#[pyfunction]
fn manifest(dir: PathBuf) -> PyResult<String> {
    let m = Manifest::require(&dir).map_err(PyValueError::new_err)?;
    serde_json::to_string(&m.fields).map_err(|e| PyRuntimeError::new_err(e.to_string()))
}

/// The sweep points of a campaign folder and each point's folder (one `(None, dir)` for a
/// campaign without a sweep).
#[pyfunction]
fn points(dir: PathBuf) -> PyResult<Vec<(Option<f64>, PathBuf)>> {
    let m = Manifest::require(&dir).map_err(PyValueError::new_err)?;
    Ok(m.points()
        .into_iter()
        .map(|p| (p, point_dir(&dir, p)))
        .collect())
}

/// The verified runs of a campaign folder, one (sweep point, table) per point in run order:
/// every part checked against its record (a damaged or foreign part is a ValueError naming
/// it); missing parts are an error unless `partial`.
#[pyfunction]
fn runs<'py>(
    py: Python<'py>,
    dir: PathBuf,
    partial: bool,
) -> PyResult<Vec<(Option<f64>, Bound<'py, PyCapsule>)>> {
    let tables = detached(py, || -> Result<Vec<(Option<f64>, Table)>, String> {
        let m = Manifest::require(&dir)?;
        m.points()
            .into_iter()
            .map(|p| {
                let (t, _) = ascentmc::campaign::analysis::report::verified_runs(
                    &point_dir(&dir, p),
                    &m,
                    &point_label(p),
                    partial,
                )?;
                Ok((p, t))
            })
            .collect()
    })?
    .map_err(PyValueError::new_err)?;
    tables
        .iter()
        .map(|(p, t)| Ok((*p, stream(py, t)?)))
        .collect()
}

/// Fly run `run_id` of the campaign folder `dir` again, as `ascentmc rerun --json` does
/// (`backend`: "recorded", or "cpu" for the CPU's lane engine whatever flew it); the check's JSON text and, where `history`, the
/// time history.
#[pyfunction]
#[pyo3(signature = (dir, run_id, backend, history))]
fn rerun<'py>(
    py: Python<'py>,
    dir: PathBuf,
    run_id: i64,
    backend: &str,
    history: bool,
) -> PyResult<(String, Option<Bound<'py, PyCapsule>>)> {
    use ascentmc::campaign::execution::rerun::{rerun as fly_again, RerunEngine};
    let run_id = usize::try_from(run_id)
        .map_err(|_| PyValueError::new_err(format!("run_id = {run_id}: a run id is >= 0")))?;
    let engine: RerunEngine = value_enum("backend", backend)?;
    let r = detached(py, || fly_again(&dir, run_id, engine, history))?
        .map_err(PyValueError::new_err)?;
    let h = match &r.history {
        Some(t) => Some(stream(py, t)?),
        None => None,
    };
    Ok((r.json().to_string(), h))
}

/// Write a campaign folder's report (report.md, report.html, summary.json, figures), as
/// `ascentmc report [--partial]` does.
#[pyfunction]
fn report(py: Python<'_>, dir: PathBuf, partial: bool) -> PyResult<()> {
    detached(py, || {
        ascentmc::campaign::analysis::report::write_report(&dir, partial)
    })?
    .map_err(PyValueError::new_err)
}

/// Compare two campaign folders as `ascentmc compare` does; the folder written (compare.md,
/// compare.html, figures) and compare.md's text.
#[pyfunction]
#[pyo3(signature = (a, b, out))]
fn compare(
    py: Python<'_>,
    a: PathBuf,
    b: PathBuf,
    out: Option<PathBuf>,
) -> PyResult<(PathBuf, String)> {
    let out = out.unwrap_or_else(|| ascentmc::campaign::analysis::compare::default_out(&a, &b));
    let doc = detached(py, || {
        ascentmc::campaign::analysis::compare::compare(&a, &b, &out, false)
    })?
    .map_err(PyValueError::new_err)?;
    Ok((out, doc.markdown()))
}

/// The engine's build: version, git revision and the fingerprint of the sources that decide
/// the numbers (as the parts' provenance records them).
#[pyfunction]
fn build_info() -> (&'static str, &'static str, &'static str) {
    (
        ascentmc::build_info::VERSION,
        ascentmc::build_info::GIT_REV,
        ascentmc::build_info::BUILD_FINGERPRINT,
    )
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(reference, m)?)?;
    m.add_function(wrap_pyfunction!(input_names, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(spec_toml, m)?)?;
    m.add_function(wrap_pyfunction!(spec_keys, m)?)?;
    m.add_function(wrap_pyfunction!(campaign, m)?)?;
    m.add_function(wrap_pyfunction!(manifest, m)?)?;
    m.add_function(wrap_pyfunction!(points, m)?)?;
    m.add_function(wrap_pyfunction!(runs, m)?)?;
    m.add_function(wrap_pyfunction!(report, m)?)?;
    m.add_function(wrap_pyfunction!(rerun, m)?)?;
    m.add_function(wrap_pyfunction!(compare, m)?)?;
    m.add_function(wrap_pyfunction!(build_info, m)?)?;
    Ok(())
}
