//! `spacehil._spacehil`: the Rust half of the Python API, over the same crates as the CLI.
//! The Python package (`spacehil/__init__.py`) wraps these functions in typed classes;
//! summaries cross as JSON (the CLI's own `--summary-json`), streams as NumPy arrays.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use numpy::PyArray1;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use spacehil_config::{ConfigError, Override, Scenario};
use spacehil_interface::{name_str, Message, MessageInfo};
use spacehil_multibody as mb;
use spacehil_recorder::in_process::{Kept, ThreadLog};
use spacehil_recorder::table::{columns, Values, Widths};
use spacehil_recorder::{Log, LogOptions};

pyo3::create_exception!(_spacehil, ScenarioError, PyValueError);
pyo3::create_exception!(_spacehil, RunError, PyRuntimeError);
pyo3::create_exception!(_spacehil, LogError, PyValueError);

/// A scenario error as `(text, file, line, key, message)`.
fn scenario_err(e: ConfigError) -> PyErr {
    ScenarioError::new_err((e.to_string(), e.file, e.line, e.key, e.message))
}

/// An error about the scenario that has no place in its file.
fn scenario_text(file: &Path, message: String) -> PyErr {
    let file = file.display().to_string();
    let text = format!("{file}: {message}");
    ScenarioError::new_err((text, file, None::<usize>, None::<String>, message))
}

/// The scenario at `path` with the overrides (JSON: dotted keys to numbers or lists of
/// numbers), the duration and the seed applied, as the CLI applies them.
fn load(
    path: &Path,
    overrides: Option<&str>,
    duration_s: Option<f64>,
    seed: Option<u64>,
) -> PyResult<Scenario> {
    let mut s = Scenario::from_file(path).map_err(scenario_err)?;
    if let Some(o) = overrides {
        let map: BTreeMap<String, Override> = serde_json::from_str(o).map_err(|e| {
            scenario_text(
                path,
                format!("overrides: expected a dict of dotted scenario keys to numbers or lists of numbers ({e})"),
            )
        })?;
        s = s.with_overrides(&map).map_err(scenario_err)?;
    }
    if let Some(d) = duration_s {
        s.set_duration_s(d)
            .map_err(|e| scenario_text(path, e.to_string()))?;
    }
    if let Some(seed) = seed {
        s.spec.run.seed = seed;
    }
    Ok(s)
}

/// What a scenario sets up, as JSON (`check`: the plant and the flight software are built
/// too, so that every check of `spacehil check` runs).
#[pyfunction]
#[pyo3(signature = (path, overrides=None, check=false))]
fn scenario_facts(path: PathBuf, overrides: Option<&str>, check: bool) -> PyResult<String> {
    let s = load(&path, overrides, None, None)?;
    let r = &s.spec.run;
    let mut facts = serde_json::json!({
        "path": s.path.display().to_string(),
        "robot": s.robot_path.display().to_string(),
        "dt_ns": r.dt_ns,
        "control_period_ns": r.control_period_ns,
        "duration_s": r.duration_s,
        "ticks": s.control_ticks(),
        "seed": r.seed,
        "contact": s.spec.contact.is_some(),
    });
    if check {
        let plant =
            spacehil_plant::Plant::new(&s).map_err(|e| scenario_text(&path, e.to_string()))?;
        spacehil_gnc::Gnc::new(&s).map_err(|e| scenario_text(&path, format!("gnc: {e}")))?;
        let m = plant.robot();
        facts["robot_name"] = m.name().into();
        facts["joints"] = m.joint_names().collect::<Vec<_>>().into();
        facts["total_mass_kg"] = m.total_mass().into();
        facts["flexible_links"] = plant
            .flex_links()
            .iter()
            .map(|l| l.name.clone())
            .collect::<Vec<_>>()
            .into();
    }
    Ok(facts.to_string())
}

/// A stream as a dict of NumPy arrays: `(n,)` for a scalar field, `(n, width)` for an
/// array (joint arrays cut to the robot's joints).
fn arrays<'py, T: Message>(
    py: Python<'py>,
    messages: &[T],
    widths: &Widths,
) -> PyResult<Bound<'py, PyDict>> {
    let info: MessageInfo = T::INFO;
    let d = PyDict::new(py);
    let n = messages.len();
    let bytes = messages.iter().map(|m| bytemuck::bytes_of(m));
    for c in columns(&info, widths, bytes) {
        let shape = |a: Bound<'py, PyAny>| -> PyResult<Bound<'py, PyAny>> {
            if c.width == 0 {
                Ok(a)
            } else {
                a.call_method1("reshape", ((n, c.width),))
            }
        };
        let a = match c.values {
            Values::F64(v) => PyArray1::from_vec(py, v).into_any(),
            Values::U64(v) => PyArray1::from_vec(py, v).into_any(),
            Values::I64(v) => PyArray1::from_vec(py, v).into_any(),
            Values::U32(v) => PyArray1::from_vec(py, v).into_any(),
        };
        d.set_item(c.name, shape(a)?)?;
    }
    if let Some(t) = d.get_item("t_ns")? {
        let t_s = t
            .call_method1("astype", ("float64",))?
            .call_method1("__mul__", (1e-9,))?;
        d.set_item("t_s", t_s)?;
    }
    Ok(d)
}

/// The streams of a run as `{topic name: {field: array}}`, plus the joint names.
fn streams<'py>(py: Python<'py>, kept: &Kept) -> PyResult<(Bound<'py, PyDict>, Vec<String>)> {
    let widths = Widths::of(kept.hello.as_ref(), kept.truths.first());
    let out = PyDict::new(py);
    out.set_item("truth", arrays(py, &kept.truths, &widths)?)?;
    out.set_item("measurement", arrays(py, &kept.measurements, &widths)?)?;
    out.set_item("command", arrays(py, &kept.commands, &widths)?)?;
    out.set_item("telemetry", arrays(py, &kept.telemetry, &widths)?)?;
    let joints = kept
        .hello
        .map(|h| {
            h.joint_names[..widths.joints]
                .iter()
                .map(|j| name_str(j))
                .collect()
        })
        .unwrap_or_default();
    Ok((out, joints))
}

/// One run in this process with the GIL released: `(summary JSON, error JSON, streams,
/// joint names, log messages)`; the error (kind, role, message) is None when the run
/// completed.
#[pyfunction]
#[pyo3(signature = (path, overrides=None, duration_s=None, seed=None, log=None, force=false))]
#[allow(clippy::type_complexity)]
fn run<'py>(
    py: Python<'py>,
    path: PathBuf,
    overrides: Option<&str>,
    duration_s: Option<f64>,
    seed: Option<u64>,
    log: Option<PathBuf>,
    force: bool,
) -> PyResult<(
    String,
    Option<String>,
    Bound<'py, PyDict>,
    Vec<String>,
    Option<u64>,
)> {
    let s = load(&path, overrides, duration_s, seed)?;
    if let Some(out) = &log {
        let mut inputs = vec![path.clone(), s.robot_path.clone()];
        inputs.extend(s.input_files());
        spacehil_runtime::output::check_output("log", out, &inputs, force)
            .map_err(|e| pyo3::exceptions::PyFileExistsError::new_err(e.to_string()))?;
    }
    let stem = path
        .file_stem()
        .map(|f| f.to_string_lossy().to_string())
        .unwrap_or_else(|| "run".into());
    let log_run_id = format!("{stem}-seed{}", s.spec.run.seed);
    let thread_log = log.map(|out| ThreadLog {
        out: Some(out),
        log_run_id,
        metadata: spacehil_recorder::writer::launcher_metadata("abort", "spacehil gnc", duration_s),
        options: LogOptions::default(),
    });
    let run_id = spacehil_runtime::fresh_run_id();
    let outcome = py
        .detach(move || {
            let mut opts = spacehil_runtime::NodeOptions::in_process(&run_id, &s);
            spacehil_runtime::run_in_process(&s, &mut opts, thread_log, true, &mut |_, _| {})
        })
        .map_err(|e| RunError::new_err(e.to_string()))?;
    let kept = outcome.kept.unwrap_or_default();
    let (streams, joints) = streams(py, &kept)?;
    let messages = match &outcome.log {
        Some(Ok(l)) => Some(l.messages),
        _ => None,
    };
    let error = outcome.error.map(|e| {
        serde_json::json!({
            "kind": e.kind, "role": e.role, "message": e.message,
            "retryable": e.kind.retryable(),
        })
        .to_string()
    });
    Ok((outcome.summary.to_json(), error, streams, joints, messages))
}

/// The streams of an MCAP log: `(streams, joint names, run metadata, summary metadata,
/// why it is truncated)`.
#[pyfunction]
#[allow(clippy::type_complexity)]
fn read_log<'py>(
    py: Python<'py>,
    path: PathBuf,
) -> PyResult<(
    Bound<'py, PyDict>,
    Vec<String>,
    BTreeMap<String, String>,
    BTreeMap<String, String>,
    Option<String>,
)> {
    let log = py
        .detach(|| Log::read(&path))
        .map_err(|e| LogError::new_err(e.to_string()))?;
    let err =
        |e: spacehil_recorder::LogError| LogError::new_err(format!("{}: {e}", path.display()));
    let kept = Kept {
        hello: log.decoded("/hello").map_err(err)?.first().copied(),
        measurements: log.decoded("/measurement").map_err(err)?,
        truths: log.decoded("/truth").map_err(err)?,
        commands: log.decoded("/command").map_err(err)?,
        telemetry: log.decoded("/telemetry").map_err(err)?,
        ..Kept::default()
    };
    if kept.hello.is_none() {
        return Err(err(spacehil_recorder::LogError::Malformed(
            "no /hello: not a spacehil log".into(),
        )));
    }
    let (streams, joints) = streams(py, &kept)?;
    let meta = |name: &str| log.metadata.get(name).cloned().unwrap_or_default();
    Ok((
        streams,
        joints,
        meta(spacehil_recorder::writer::RUN_METADATA),
        meta(spacehil_recorder::writer::SUMMARY_METADATA),
        log.truncated.clone(),
    ))
}

/// Keeps Python's own signal handlers across a campaign, which installs its own for Ctrl-C.
struct PythonSignals([libc::sighandler_t; 2]);

impl PythonSignals {
    fn save() -> Self {
        // SAFETY: reading and restoring handlers with signal(2); no memory is shared.
        unsafe {
            let int = libc::signal(libc::SIGINT, libc::SIG_DFL);
            libc::signal(libc::SIGINT, int);
            let term = libc::signal(libc::SIGTERM, libc::SIG_DFL);
            libc::signal(libc::SIGTERM, term);
            PythonSignals([int, term])
        }
    }
}

impl Drop for PythonSignals {
    fn drop(&mut self) {
        // SAFETY: as in `save`.
        unsafe {
            libc::signal(libc::SIGINT, self.0[0]);
            libc::signal(libc::SIGTERM, self.0[1]);
        }
    }
}

/// Silent: a notebook shows what the call returns.
struct Quiet;

impl spacehil_campaign::Observer for Quiet {
    fn note(&mut self, _: &str) {}
    fn progress(&mut self, _: u64, _: u64, _: u64) {}
}

/// A Monte Carlo campaign in this process (threads), with the GIL released: `(summary.json
/// text, interrupted, wall seconds)`.
#[pyfunction]
#[pyo3(signature = (path, out, runs=None, jobs=1, seed=None, duration_s=None, logs=false, restart=false))]
#[allow(clippy::too_many_arguments)]
fn montecarlo(
    py: Python<'_>,
    path: PathBuf,
    out: PathBuf,
    runs: Option<u64>,
    jobs: usize,
    seed: Option<u64>,
    duration_s: Option<f64>,
    logs: bool,
    restart: bool,
) -> PyResult<(String, bool, f64)> {
    if jobs == 0 {
        return Err(PyValueError::new_err("jobs: at least 1"));
    }
    let mut options = spacehil_campaign::Options {
        scenario: path,
        out,
        runs,
        jobs,
        seed,
        in_process: true,
        logs,
        shard: None,
        duration: duration_s,
        restart,
        exe: PathBuf::new(),
        stop: spacehil_campaign::StopToken::new(),
    };
    let done = py
        .detach(|| {
            // Ctrl-C stops this campaign (a fresh token: the next one starts afresh), then
            // Python's own handlers are back.
            let _signals = PythonSignals::save();
            options.stop = spacehil_campaign::StopToken::on_signals();
            spacehil_campaign::run(&options, &mut Quiet)
        })
        .map_err(|e| RunError::new_err(format!("{e:#}")))?;
    Ok((
        done.aggregate.summary.to_string(),
        done.interrupted,
        done.wall_s,
    ))
}

fn vector(name: &str, v: &[f64], n: usize, what: &str) -> PyResult<Vec<f64>> {
    if v.len() != n {
        return Err(PyValueError::new_err(format!(
            "{name}: expected {n} numbers ({what}), got {}",
            v.len()
        )));
    }
    if let Some(i) = v.iter().position(|x| !x.is_finite()) {
        return Err(PyValueError::new_err(format!(
            "{name}[{i}]: expected a finite number, got {}",
            v[i]
        )));
    }
    Ok(v.to_vec())
}

/// H, C, C u, forward and inverse dynamics and the momentum of the robot in `urdf` at
/// `q = [r0_I (3), quat_wxyz (4), qm (n)]`, `u = [omega_B (3), r0_dot_I (3), qm_dot (n)]`.
#[pyfunction]
#[pyo3(signature = (urdf, q, u, tau=None, udot=None))]
fn dynamics<'py>(
    py: Python<'py>,
    urdf: PathBuf,
    q: Vec<f64>,
    u: Vec<f64>,
    tau: Option<Vec<f64>>,
    udot: Option<Vec<f64>>,
) -> PyResult<Bound<'py, PyDict>> {
    let m = mb::Model::from_urdf_file(&urdf).map_err(|e| {
        ScenarioError::new_err((
            e.to_string(),
            urdf.display().to_string(),
            None::<usize>,
            None::<String>,
            e.to_string(),
        ))
    })?;
    let n = m.n_joints();
    let order = m.joint_names().collect::<Vec<_>>().join(", ");
    let q = vector("q", &q, 7 + n, &format!("r0_I, quat_wxyz, joints {order}"))?;
    let u = vector(
        "u",
        &u,
        6 + n,
        &format!("omega_B, r0_dot_I, joints {order}"),
    )?;
    let tau = vector(
        "tau",
        &tau.unwrap_or(vec![0.0; 6 + n]),
        6 + n,
        "n_B, f_I, joint efforts",
    )?;
    let udot = vector("udot", &udot.unwrap_or(vec![0.0; 6 + n]), 6 + n, "u_dot")?;
    let quat = nalgebra::Quaternion::new(q[3], q[4], q[5], q[6]);
    let norm = quat.norm();
    if (norm - 1.0).abs() > 1e-9 {
        return Err(PyValueError::new_err(format!(
            "q[3:7]: the quaternion's norm is {norm}; expected a unit quaternion (w, x, y, z)"
        )));
    }
    let config = mb::Configuration {
        base_com_inertial: nalgebra::Vector3::new(q[0], q[1], q[2]),
        rot_base_to_inertial: nalgebra::UnitQuaternion::from_quaternion(quat)
            .to_rotation_matrix()
            .into_inner(),
        joint_positions: nalgebra::DVector::from_column_slice(&q[7..]),
    };
    let mut d = mb::Data::new(&m);
    let all = mb::quantities(
        &m,
        &mut d,
        &config,
        &mb::GenVelocity::from_slice(&u),
        &mb::GenForce::from_slice(&tau),
        &mb::GenAcceleration::from_slice(&udot),
    );
    let matrix = |a: &nalgebra::DMatrix<f64>| -> PyResult<Bound<'py, PyAny>> {
        // nalgebra is column-major: the transpose's data is the matrix row by row.
        let rows = a.transpose().as_slice().to_vec();
        PyArray1::from_vec(py, rows)
            .into_any()
            .call_method1("reshape", ((a.nrows(), a.ncols()),))
    };
    let out = PyDict::new(py);
    out.set_item("joint_order", m.joint_names().collect::<Vec<_>>())?;
    out.set_item("H", matrix(&all.h)?)?;
    out.set_item("C", matrix(&all.c)?)?;
    out.set_item("C_u", PyArray1::from_vec(py, all.c_u))?;
    out.set_item("udot_fd", PyArray1::from_vec(py, all.udot_fd))?;
    out.set_item("tau_id", PyArray1::from_vec(py, all.tau_id))?;
    let mom = &all.momentum;
    out.set_item("kinetic_energy", mom.kinetic_energy)?;
    out.set_item("P", PyArray1::from_slice(py, mom.linear.as_slice()))?;
    out.set_item(
        "L",
        PyArray1::from_slice(py, mom.angular_about_origin.as_slice()),
    )?;
    out.set_item("system_com", PyArray1::from_slice(py, mom.com.as_slice()))?;
    Ok(out)
}

#[pymodule]
fn _spacehil(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("ScenarioError", m.py().get_type::<ScenarioError>())?;
    m.add("RunError", m.py().get_type::<RunError>())?;
    m.add("LogError", m.py().get_type::<LogError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_function(wrap_pyfunction!(scenario_facts, m)?)?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(read_log, m)?)?;
    m.add_function(wrap_pyfunction!(montecarlo, m)?)?;
    m.add_function(wrap_pyfunction!(dynamics, m)?)?;
    Ok(())
}
