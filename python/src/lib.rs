//! `trislide._trislide`: the Rust core of the Python package.
//!
//! The Python layer (`python/python/trislide/__init__.py`) checks and converts the user's arrays
//! (any sequence becomes a C-contiguous `float64` array of the right shape, or
//! `trislide.InvalidInput`), and wraps the answers in small result objects; everything here
//! takes those arrays without copying them, releases the GIL and runs the batch on every core
//! (rayon). Units are the files' and the command line's: millimetres and degrees, home-relative
//! poses; only the Jacobian is SI, as the Rust library's.

use numpy::ndarray::{Array1, Array2, Array3};
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyArray3, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2,
    PyUntypedArrayMethods,
};
use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyList, PyString, PyTuple};
use rayon::prelude::*;
use trislide::batch::{continues, violations_cell};
use trislide::export::ExportOptions;
use trislide::kinematics::rows::{IkRowsOut, RowProblem, inverse_kinematics_rows};
use trislide::kinematics::tracking::{TrackOptions, Tracker};
use trislide::motion::{PoseSample, estimate_derivatives};
use trislide::{
    FkOptions, JointVector, Machine, Platform, Pose, SymmetricGeometry, inverse_kinematics,
};

create_exception!(
    trislide,
    InvalidInput,
    PyValueError,
    "An argument the functions cannot use: a wrong shape, NaN, a non-numeric array, a bad \
     option. The message names what is wrong and where (the row of a batch)."
);
create_exception!(
    trislide,
    InvalidMachine,
    PyValueError,
    "A machine description that cannot be read or is not a valid machine: the message names \
     the file, the key and what is wrong with it."
);

/// Rows of a batch handed to one rayon task at a time.
const ROWS_PER_TASK: usize = 2048;

fn invalid_input(message: impl Into<String>) -> PyErr {
    InvalidInput::new_err(message.into())
}

/// The library's error as the Python exception a user catches: descriptions and unreadable
/// files are `InvalidMachine`, everything else `InvalidInput`.
fn library_error(e: &trislide::Error) -> PyErr {
    match e {
        trislide::Error::InvalidDescription { .. } | trislide::Error::Unreadable { .. } => {
            InvalidMachine::new_err(e.to_string())
        }
        _ => InvalidInput::new_err(e.to_string()),
    }
}

/// The library's error with the inputs it names (`what`) in the Python arguments' words:
/// `names` maps the library's name to the argument's (`("rate", "rate_hz")`).
fn named_error(e: &trislide::Error, names: &[(&str, &str)]) -> PyErr {
    match e {
        trislide::Error::InvalidInput { what, reason } => {
            match names.iter().find(|(library, _)| library == what) {
                Some((_, python)) => invalid_input(format!("{python}: {reason}")),
                None => invalid_input(format!("{what}: {reason}")),
            }
        }
        other => library_error(other),
    }
}

/// The rows of an (N, width) C-contiguous array, or an error naming `what`.
fn rows<'a>(array: &'a PyReadonlyArray2<'_, f64>, width: usize, what: &str) -> PyResult<&'a [f64]> {
    let shape = array.shape();
    if shape[1] != width {
        return Err(invalid_input(format!(
            "{what}: expected {width} columns, got an array of shape ({}, {})",
            shape[0], shape[1]
        )));
    }
    array
        .as_slice()
        .map_err(|_| invalid_input(format!("{what}: the array is not C-contiguous")))
}

fn six(row: &[f64]) -> [f64; 6] {
    std::array::from_fn(|k| row[k])
}

/// The first row of `values` (rows of `width`) holding a non-finite number, with its column.
fn first_non_finite(values: &[f64], width: usize) -> Option<(usize, usize)> {
    values
        .iter()
        .position(|v| !v.is_finite())
        .map(|k| (k / width, k % width))
}

fn check_finite(values: &[f64], width: usize, what: &str, columns: &[&str]) -> PyResult<()> {
    match first_non_finite(values, width) {
        Some((row, column)) => Err(invalid_input(format!(
            "{what} row {row}: {} is {} (every value must be a finite number)",
            columns.get(column).copied().unwrap_or("a value"),
            values[row * width + column]
        ))),
        None => Ok(()),
    }
}

/// Pose column names, for messages.
pub const POSE_NAMES: [&str; 6] = ["x_mm", "y_mm", "z_mm", "roll_deg", "pitch_deg", "yaw_deg"];
/// Vehicle column names (the `cue` CSV's), for messages.
pub const VEHICLE_NAMES: [&str; 7] = [
    "t_s", "fx_mps2", "fy_mps2", "fz_mps2", "wx_deg_s", "wy_deg_s", "wz_deg_s",
];
/// Joint column names, for messages.
pub const JOINT_NAMES: [&str; 6] = ["d1_mm", "d2_mm", "d3_mm", "l1_mm", "l2_mm", "l3_mm"];

fn array2(py: Python<'_>, values: Vec<f64>, width: usize) -> PyResult<Bound<'_, PyArray2<f64>>> {
    let n = values.len() / width;
    let array = Array2::from_shape_vec((n, width), values)
        .map_err(|e| invalid_input(format!("internal shape error: {e}")))?;
    Ok(array.into_pyarray(py))
}

fn array1<T: numpy::Element>(py: Python<'_>, values: Vec<T>) -> Bound<'_, PyArray1<T>> {
    Array1::from_vec(values).into_pyarray(py)
}

/// The slice an output's write guard holds, when the output was asked for.
fn writable<'a, T: numpy::Element, D: numpy::ndarray::Dimension>(
    guard: &'a mut Option<numpy::PyReadwriteArray<'_, T, D>>,
) -> PyResult<Option<&'a mut [T]>> {
    guard
        .as_mut()
        .map(|g| g.as_slice_mut())
        .transpose()
        .map_err(|e| invalid_input(format!("internal: {e}")))
}

/// `buffer` (rows `width` wide) cut into `tasks` parts of [`ROWS_PER_TASK`] rows, or `tasks`
/// absences when the output is not asked for.
fn parts<T>(buffer: Option<&mut [T]>, width: usize, tasks: usize) -> Vec<Option<&mut [T]>> {
    match buffer {
        Some(b) => b.chunks_mut(width * ROWS_PER_TASK).map(Some).collect(),
        None => (0..tasks).map(|_| None).collect(),
    }
}

/// [`inverse_kinematics_rows`] on both cores, in parts of [`ROWS_PER_TASK`] rows, writing the
/// outputs `out` holds (only those); the rows that are not reachable, in order, part by part
/// (kept so: no copy into one list).
fn solve_ik_rows(
    platform: &Platform,
    values: &[f64],
    out: IkRowsOut<'_>,
) -> Vec<Vec<(usize, Problem)>> {
    let tasks = (values.len() / 6).div_ceil(ROWS_PER_TASK);
    let mut joints = parts(out.joints_mm, 6, tasks).into_iter();
    let mut tilt = parts(out.tilt_deg, 3, tasks).into_iter();
    let mut cone = parts(out.cone_deg, 3, tasks).into_iter();
    let mut margin = parts(out.margin_mm, 6, tasks).into_iter();
    let mut reachable = parts(out.reachable, 1, tasks).into_iter();
    let mut det_sign = parts(out.det_sign, 1, tasks).into_iter();
    let outs: Vec<IkRowsOut<'_>> = (0..tasks)
        .map(|_| IkRowsOut {
            joints_mm: joints.next().flatten(),
            tilt_deg: tilt.next().flatten(),
            cone_deg: cone.next().flatten(),
            margin_mm: margin.next().flatten(),
            reachable: reachable.next().flatten(),
            det_sign: det_sign.next().flatten(),
        })
        .collect();
    outs.into_par_iter()
        .zip(values.par_chunks(6 * ROWS_PER_TASK))
        .enumerate()
        .map(|(task, (out, input))| {
            let first = task * ROWS_PER_TASK;
            // The buffers are cut to the input's rows: the call cannot refuse them.
            let problems = inverse_kinematics_rows(platform, input, out).unwrap_or_default();
            problems
                .into_iter()
                .map(|(k, problem)| {
                    let problem = match problem {
                        // The cell is written from the pose again when asked for.
                        RowProblem::Unreachable => {
                            Problem::Unreachable(six(&input[6 * k..6 * k + 6]))
                        }
                        RowProblem::Invalid(e) => Problem::Error(e.to_string()),
                    };
                    (first + k, problem)
                })
                .collect()
        })
        .collect()
}

/// A machine: the kinematic platform and everything its description says (the Rust
/// `trislide::Machine`). Immutable; cheap to share between threads.
#[pyclass(name = "_Machine", module = "trislide._trislide", frozen)]
pub struct PyMachine {
    machine: Machine,
}

impl PyMachine {
    fn platform(&self) -> &Platform {
        &self.machine.platform
    }
}

#[pymethods]
impl PyMachine {
    /// The built-in machine `name` (`paper-optimum`, `paper-round3`).
    #[staticmethod]
    fn builtin(name: &str) -> PyResult<Self> {
        Machine::builtin(name)
            .map(|machine| Self { machine })
            .map_err(|e| library_error(&e))
    }

    /// A machine from description text; `origin` names it in messages.
    #[staticmethod]
    fn from_toml_str(text: &str, origin: &str) -> PyResult<Self> {
        Machine::from_toml_str_named(text, origin, "machine")
            .map(|machine| Self { machine })
            .map_err(|e| library_error(&e))
    }

    /// A machine from a description file.
    #[staticmethod]
    fn from_path(path: &str) -> PyResult<Self> {
        Machine::from_path(path)
            .map(|machine| Self { machine })
            .map_err(|e| library_error(&e))
    }

    /// The symmetric machine of the paper's five parameters (mm).
    #[staticmethod]
    #[pyo3(signature = (platform_height_mm, base_height_mm, home_height_mm, leg_stroke_mm, slide_range_mm, leg_min_length_mm, name))]
    fn from_geometry(
        platform_height_mm: f64,
        base_height_mm: f64,
        home_height_mm: f64,
        leg_stroke_mm: f64,
        slide_range_mm: f64,
        leg_min_length_mm: Option<f64>,
        name: &str,
    ) -> PyResult<Self> {
        let geometry = SymmetricGeometry {
            platform_height: platform_height_mm / 1e3,
            base_height: base_height_mm / 1e3,
            home_height: home_height_mm / 1e3,
            leg_stroke: leg_stroke_mm / 1e3,
            slide_range: slide_range_mm / 1e3,
            leg_min_length: leg_min_length_mm.map(|l| l / 1e3),
        };
        let platform = Platform::from_geometry(name, geometry, trislide::Limits::default())
            .map_err(|e| InvalidMachine::new_err(e.to_string()))?;
        Ok(Self {
            machine: Machine::from_platform(platform),
        })
    }

    /// The description file text that reads back to this machine.
    fn to_toml(&self) -> String {
        self.machine.to_toml()
    }

    /// The machine's name.
    #[getter]
    fn name(&self) -> &str {
        self.machine.name()
    }

    /// Where the machine came from (a path, `built-in NAME`, ...).
    #[getter]
    fn origin(&self) -> &str {
        &self.machine.origin
    }

    /// Whether the description has a `[mass]` table (the dynamics need one).
    #[getter]
    fn has_dynamics(&self) -> bool {
        self.machine.dynamics.is_some()
    }

    /// The joint vector at home (mm).
    fn home_joints<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let ik = inverse_kinematics(self.platform(), &Pose::HOME).map_err(|e| library_error(&e))?;
        Ok(array1(py, ik.joints.to_mm().to_vec()))
    }

    /// `trislide export mjcf`: the MJCF model as text, the same bytes as the command with the
    /// same options. `keyframes` are (name, pose mm and degrees) pairs beyond `home`.
    #[pyo3(signature = (keyframes, timestep_s, kinematic_only, friction))]
    fn to_mjcf(
        &self,
        keyframes: Vec<(String, [f64; 6])>,
        timestep_s: f64,
        kinematic_only: bool,
        friction: bool,
    ) -> PyResult<String> {
        let mut frames = Vec::with_capacity(keyframes.len());
        for (name, pose) in keyframes {
            let what = format!("keyframes['{name}']");
            check_finite(&pose, 6, &what, &POSE_NAMES)?;
            frames.push((name, Pose::from_mm_deg(pose)));
        }
        let options = ExportOptions {
            kinematic_only,
            keyframes: frames,
            timestep: timestep_s,
            friction,
        };
        trislide::export::mjcf(&self.machine, &options).map_err(|e| export_error(&e))
    }

    /// `trislide export urdf`: the URDF open tree as text (the loops are [`Self::loops_yaml`]).
    #[pyo3(signature = (kinematic_only, friction))]
    fn to_urdf(&self, kinematic_only: bool, friction: bool) -> PyResult<String> {
        let options = ExportOptions {
            kinematic_only,
            friction,
            ..ExportOptions::default()
        };
        trislide::export::urdf(&self.machine, &options).map_err(|e| export_error(&e))
    }

    /// The YAML beside the URDF: the loops and the actuated joints.
    fn loops_yaml(&self) -> String {
        trislide::export::loops_yaml(&self.machine)
    }

    /// `trislide describe --json`, as JSON text.
    fn describe_json(&self) -> PyResult<String> {
        trislide::answers::describe_json(&self.machine)
            .map(|v| v.to_string())
            .map_err(|e| library_error(&e))
    }

    /// Inverse kinematics of (N, 6) poses (mm, degrees): joints (N, 6) mm, reachable (N,),
    /// the violations (a [`Violations`], turned into N strings when asked for), tilt and cone
    /// angles (N, 3) degrees, margins (N, 6) mm, the sign of `det J` (N,) int8; each `None`
    /// unless its flag (in that order) asks for it. Only the outputs asked for are computed and written; reachability is
    /// decided on every limit either way.
    ///
    /// Each output is written in place by the worker threads into the buffer numpy then owns.
    #[pyo3(signature = (poses, wanted))]
    fn ik<'py>(
        &self,
        py: Python<'py>,
        poses: PyReadonlyArray2<'py, f64>,
        wanted: [bool; 7],
    ) -> PyResult<Bound<'py, PyTuple>> {
        let [
            want_joints,
            want_reachable,
            want_violations,
            want_tilt,
            want_cone,
            want_margin,
            want_det_sign,
        ] = wanted;
        let values = rows(&poses, 6, "poses")?;
        let platform = self.platform();
        let n = values.len() / 6;
        // numpy's own allocator gives the outputs: it asks the kernel for huge pages for large
        // arrays, which makes the first touch of fresh memory several times cheaper than 4 KiB
        // pages (the larger part of the time on a million poses).
        let matrix = |wanted: bool, width: usize| {
            wanted.then(|| PyArray2::<f64>::zeros(py, [n, width], false))
        };
        let joints = matrix(want_joints, 6);
        let tilt = matrix(want_tilt, 3);
        let cone = matrix(want_cone, 3);
        let margin = matrix(want_margin, 6);
        let reachable = want_reachable.then(|| PyArray1::<bool>::zeros(py, n, false));
        let det_sign = want_det_sign.then(|| PyArray1::<i8>::zeros(py, n, false));
        let problems = {
            let mut joints_guard = joints.as_ref().map(|a| a.readwrite());
            let mut tilt_guard = tilt.as_ref().map(|a| a.readwrite());
            let mut cone_guard = cone.as_ref().map(|a| a.readwrite());
            let mut margin_guard = margin.as_ref().map(|a| a.readwrite());
            let mut reachable_guard = reachable.as_ref().map(|a| a.readwrite());
            let mut det_sign_guard = det_sign.as_ref().map(|a| a.readwrite());
            let out = IkRowsOut {
                joints_mm: writable(&mut joints_guard)?,
                tilt_deg: writable(&mut tilt_guard)?,
                cone_deg: writable(&mut cone_guard)?,
                margin_mm: writable(&mut margin_guard)?,
                reachable: writable(&mut reachable_guard)?,
                det_sign: writable(&mut det_sign_guard)?,
            };
            py.detach(|| solve_ik_rows(platform, values, out))
        };
        // A pose that is not finite is an error of the call, named as the other batches name
        // it; the rows are scanned for it only when some row could not be solved.
        if problems
            .iter()
            .flatten()
            .any(|(_, p)| matches!(p, Problem::Error(_)))
        {
            check_finite(values, 6, "poses", &POSE_NAMES)?;
        }
        let violations = if want_violations {
            Some(Bound::new(
                py,
                Violations {
                    platform: platform.clone(),
                    rows: n,
                    problems,
                },
            )?)
        } else {
            None
        };
        let none = || py.None().into_bound(py);
        PyTuple::new(
            py,
            [
                joints.map_or_else(none, Bound::into_any),
                reachable.map_or_else(none, Bound::into_any),
                violations.map_or_else(none, Bound::into_any),
                tilt.map_or_else(none, Bound::into_any),
                cone.map_or_else(none, Bound::into_any),
                margin.map_or_else(none, Bound::into_any),
                det_sign.map_or_else(none, Bound::into_any),
            ],
        )
    }

    /// Forward kinematics of (N, 6) joint vectors (mm), tracked along a trajectory as
    /// `trislide fk --input` does: poses (N, 6), converged (N,: in the machine's own mode),
    /// residual (N,) mm, iterations (N,), reachable (N,), violations (N strings, the error for
    /// a row that did not converge), the sign of det J (N,) and other_mode (N,).
    #[pyo3(signature = (joints, guess, max_iterations))]
    fn fk<'py>(
        &self,
        py: Python<'py>,
        joints: PyReadonlyArray2<'py, f64>,
        guess: [f64; 6],
        max_iterations: usize,
    ) -> PyResult<Bound<'py, PyTuple>> {
        let values = rows(&joints, 6, "joints")?;
        check_finite(values, 6, "joints", &JOINT_NAMES)?;
        check_finite(&guess, 6, "guess", &POSE_NAMES)?;
        let platform = self.platform();
        let guess = Pose::from_mm_deg(guess);
        let options = TrackOptions {
            fk: FkOptions {
                max_iterations,
                ..FkOptions::default()
            },
            ..TrackOptions::default()
        };
        let n = values.len() / 6;
        let solved = py.detach(|| {
            // Runs of rows that continue each other (`trislide fk --input`'s rule) are solved
            // in order; runs are independent.
            let row = |k: usize| JointVector::from_mm(six(&values[6 * k..6 * k + 6]));
            let mut starts = vec![0];
            for k in 1..n {
                if !continues(&row(k - 1), &row(k)) {
                    starts.push(k);
                }
            }
            starts.push(n);
            let segments: Vec<(usize, usize)> = starts
                .windows(2)
                .map(|w| (w[0], w[1]))
                .filter(|(a, b)| b > a)
                .collect();
            let solved: Vec<Vec<FkRow>> = segments
                .par_iter()
                .map(|&(a, b)| {
                    let mut tracker = Tracker::new(platform, guess, options);
                    let mut previous_solved = false;
                    (a..b)
                        .map(|k| {
                            let q = JointVector::from_mm(six(&values[6 * k..6 * k + 6]));
                            if !previous_solved {
                                tracker.restart();
                            }
                            let row = fk_row(platform, &mut tracker, &q);
                            previous_solved = row.converged;
                            row
                        })
                        .collect()
                })
                .collect();
            solved.into_iter().flatten().collect::<Vec<FkRow>>()
        });
        let mut poses = Vec::with_capacity(n * 6);
        for r in &solved {
            poses.extend_from_slice(&r.pose);
        }
        let empty = PyString::intern(py, "");
        let messages = PyList::new(
            py,
            solved.iter().map(|r| {
                if r.message.is_empty() {
                    empty.clone()
                } else {
                    PyString::new(py, &r.message)
                }
            }),
        )?;
        PyTuple::new(
            py,
            [
                array2(py, poses, 6)?.into_any(),
                array1(py, solved.iter().map(|r| r.converged).collect()).into_any(),
                array1(py, solved.iter().map(|r| r.residual_mm).collect()).into_any(),
                array1(py, solved.iter().map(|r| r.iterations).collect()).into_any(),
                array1(py, solved.iter().map(|r| r.reachable).collect()).into_any(),
                messages.into_any(),
                array1(py, solved.iter().map(|r| r.det_sign).collect()).into_any(),
                array1(py, solved.iter().map(|r| r.other_mode).collect()).into_any(),
            ],
        )
    }

    /// Every assembly mode of one joint vector (mm), nearest `guess` first: poses (k, 6),
    /// residual (k,) mm, reachable (k,), det_sign (k,), violations (k strings), and why the
    /// count is odd (or None).
    fn fk_all<'py>(
        &self,
        py: Python<'py>,
        joints: [f64; 6],
        guess: [f64; 6],
    ) -> PyResult<Bound<'py, PyTuple>> {
        check_finite(&joints, 6, "joints", &JOINT_NAMES)?;
        check_finite(&guess, 6, "guess", &POSE_NAMES)?;
        let platform = self.platform();
        let q = JointVector::from_mm(joints);
        let reference = Pose::from_mm_deg(guess);
        let (rows, reason) = py.detach(|| modes_of_row(platform, &q, &reference));
        let poses: Vec<f64> = rows.iter().flat_map(|r| r.0).collect();
        PyTuple::new(
            py,
            [
                array2(py, poses, 6)?.into_any(),
                array1(py, rows.iter().map(|r| r.1).collect()).into_any(),
                array1(py, rows.iter().map(|r| r.2).collect()).into_any(),
                array1(py, rows.iter().map(|r| r.3).collect()).into_any(),
                PyList::new(py, rows.iter().map(|r| r.4.as_str()))?.into_any(),
                reason.into_pyobject(py)?.into_any(),
            ],
        )
    }

    /// Every assembly mode of each of (N, 6) joint vectors (mm), each row's nearest `guess`
    /// first, on every core: row (K,) the input row of each mode, poses (K, 6), residual (K,)
    /// mm, reachable (K,), det_sign (K,), violations (K strings), and per input row why its
    /// count is odd or why it has no assembly (N: a string or None).
    fn fk_all_rows<'py>(
        &self,
        py: Python<'py>,
        joints: PyReadonlyArray2<'py, f64>,
        guess: [f64; 6],
    ) -> PyResult<Bound<'py, PyTuple>> {
        let values = rows(&joints, 6, "joints")?;
        check_finite(values, 6, "joints", &JOINT_NAMES)?;
        check_finite(&guess, 6, "guess", &POSE_NAMES)?;
        let platform = self.platform();
        let reference = Pose::from_mm_deg(guess);
        let solved: Vec<ModesOfRow> = py.detach(|| {
            values
                .par_chunks(6)
                .map(|row| modes_of_row(platform, &JointVector::from_mm(six(row)), &reference))
                .collect()
        });
        let mut index = Vec::new();
        let mut poses = Vec::new();
        let (mut residual, mut reachable, mut det, mut cells) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for (k, (modes, _)) in solved.iter().enumerate() {
            for m in modes {
                index.push(k as u64);
                poses.extend_from_slice(&m.0);
                residual.push(m.1);
                reachable.push(m.2);
                det.push(m.3);
                cells.push(m.4.as_str());
            }
        }
        let reasons = PyList::new(py, solved.iter().map(|(_, reason)| reason.as_deref()))?;
        PyTuple::new(
            py,
            [
                array1(py, index).into_any(),
                array2(py, poses, 6)?.into_any(),
                array1(py, residual).into_any(),
                array1(py, reachable).into_any(),
                array1(py, det).into_any(),
                PyList::new(py, cells)?.into_any(),
                reasons.into_any(),
            ],
        )
    }

    /// The 6×6 Jacobian at a pose (mm, degrees): q̇ = J (v, ω), SI.
    fn jacobian<'py>(
        &self,
        py: Python<'py>,
        pose: [f64; 6],
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        check_finite(&pose, 6, "pose", &POSE_NAMES)?;
        let j = trislide::jacobian(self.platform(), &Pose::from_mm_deg(pose))
            .map_err(|e| library_error(&e))?;
        let values: Vec<f64> = (0..6)
            .flat_map(|r| (0..6).map(move |c| j[(r, c)]))
            .collect();
        array2(py, values, 6)
    }

    /// `trislide singularity POSE --json`, as JSON text.
    fn singularity_json(&self, pose: [f64; 6]) -> PyResult<String> {
        check_finite(&pose, 6, "pose", &POSE_NAMES)?;
        trislide::answers::singularity_json(self.platform(), &Pose::from_mm_deg(pose))
            .map(|v| v.to_string())
            .map_err(|e| library_error(&e))
    }

    /// `trislide workspace --json` (the single-axis ranges), as JSON text.
    fn workspace_json(&self, py: Python<'_>) -> String {
        let platform = self.platform();
        py.detach(|| {
            let ranges = trislide::workspace::single_axis_ranges(platform);
            trislide::answers::ranges_json(platform, &ranges).to_string()
        })
    }

    /// The constant-orientation workspace's volume, litres, as `trislide workspace volume`.
    fn workspace_volume(
        &self,
        py: Python<'_>,
        resolution_mm: f64,
        orientation_deg: [f64; 3],
    ) -> PyResult<f64> {
        if !resolution_mm.is_finite() || resolution_mm < 0.5 {
            return Err(invalid_input(format!(
                "resolution_mm: must be a finite number of at least 0.5 mm, got {resolution_mm}"
            )));
        }
        check_finite(
            &orientation_deg,
            3,
            "orientation",
            &["roll_deg", "pitch_deg", "yaw_deg"],
        )?;
        let platform = self.platform();
        Ok(py.detach(|| {
            let w = trislide::workspace::constant_orientation_workspace(
                platform,
                orientation_deg.map(f64::to_radians),
                resolution_mm / 1e3,
                &|_| {},
            );
            w.volume() * 1e3
        }))
    }

    /// Inverse dynamics of a sampled motion: t (N,) s, poses (N, 6) mm and degrees, optional
    /// pose rates (mm/s, deg/s) and accelerations (mm/s², deg/s²), estimated as the CLI does
    /// when absent. Returns efforts (N, 6) N, joints (N, 6) mm, joint rates (N, 6) mm/s,
    /// joint accelerations (N, 6) mm/s², power (N,) W and each sample's flags.
    #[pyo3(signature = (t, poses, rates, accelerations, friction))]
    fn dynamics<'py>(
        &self,
        py: Python<'py>,
        t: PyReadonlyArray1<'py, f64>,
        poses: PyReadonlyArray2<'py, f64>,
        rates: Option<PyReadonlyArray2<'py, f64>>,
        accelerations: Option<PyReadonlyArray2<'py, f64>>,
        friction: bool,
    ) -> PyResult<Bound<'py, PyTuple>> {
        let mut model = *self.machine.dynamics().map_err(|e| library_error(&e))?;
        if !friction {
            model.friction = Default::default();
        }
        let samples = pose_samples(&t, &poses, rates.as_ref(), accelerations.as_ref())?;
        let n = samples.len();
        let scale = |k: usize| if k < 3 { 1e-3 } else { 1f64.to_radians() };
        let platform = self.platform();
        let machine = &self.machine;
        let solved = py.detach(|| {
            trislide::dynamics::batch::solve_rows(
                platform,
                &model,
                &machine.ratings,
                &samples,
                None,
            )
        });
        let mut efforts = Vec::with_capacity(6 * n);
        let mut joints = Vec::with_capacity(6 * n);
        let mut joint_rates = Vec::with_capacity(6 * n);
        let mut joint_accelerations = Vec::with_capacity(6 * n);
        let mut power = Vec::with_capacity(n);
        for row in &solved {
            match &row.result {
                Ok(id) => {
                    let f = id.efforts();
                    let v = id.rates.to_array();
                    efforts.extend_from_slice(&f);
                    joints.extend_from_slice(&id.joints.to_mm());
                    joint_rates.extend(v.iter().map(|x| x * 1e3));
                    joint_accelerations.extend(id.accelerations.to_array().iter().map(|x| x * 1e3));
                    power.push(id.power());
                }
                Err(_) => {
                    for column in [
                        &mut efforts,
                        &mut joints,
                        &mut joint_rates,
                        &mut joint_accelerations,
                    ] {
                        column.extend_from_slice(&[f64::NAN; 6]);
                    }
                    power.push(f64::NAN);
                }
            }
        }
        let samples_out: Vec<f64> = samples
            .iter()
            .flat_map(|s| {
                let p = s.pose.to_mm_deg();
                let r: [f64; 6] = std::array::from_fn(|k| s.rates[k] / scale(k));
                let a: [f64; 6] = std::array::from_fn(|k| s.accelerations[k] / scale(k));
                p.into_iter().chain(r).chain(a)
            })
            .collect();
        let motion = Array3::from_shape_vec((n, 3, 6), samples_out)
            .map_err(|e| invalid_input(format!("internal shape error: {e}")))?;
        let motion: Bound<'py, PyArray3<f64>> = motion.into_pyarray(py);
        PyTuple::new(
            py,
            [
                array2(py, efforts, 6)?.into_any(),
                array2(py, joints, 6)?.into_any(),
                array2(py, joint_rates, 6)?.into_any(),
                array2(py, joint_accelerations, 6)?.into_any(),
                array1(py, power).into_any(),
                PyList::new(py, solved.iter().map(|row| row.flags.join(";")))?.into_any(),
                motion.into_any(),
            ],
        )
    }

    /// Forward dynamics (RK4) as `trislide simulate`: the machine under `controller`
    /// following the motion given as arrays (as `dynamics`; none for
    /// `efforts` alone), or under an efforts table (M, 7): t_s and slide1..leg3 N. Returns
    /// t (N,) s, poses (N, 6) mm and degrees, joints (N, 6) mm, efforts (N, 6) N, the
    /// tracking error (N,) mm (NaN without a reference) and the duration simulated, s.
    #[pyo3(signature = (t, poses, rates, accelerations, controller, efforts, kp, kd, bandwidth_hz, start_offset, step_s, duration_s))]
    #[allow(clippy::too_many_arguments)]
    fn simulate<'py>(
        &self,
        py: Python<'py>,
        t: Option<PyReadonlyArray1<'py, f64>>,
        poses: Option<PyReadonlyArray2<'py, f64>>,
        rates: Option<PyReadonlyArray2<'py, f64>>,
        accelerations: Option<PyReadonlyArray2<'py, f64>>,
        controller: &str,
        efforts: Option<PyReadonlyArray2<'py, f64>>,
        kp: f64,
        kd: f64,
        bandwidth_hz: f64,
        start_offset: Option<[f64; 6]>,
        step_s: f64,
        duration_s: Option<f64>,
    ) -> PyResult<Bound<'py, PyTuple>> {
        use trislide::dynamics::run::{Reference, Settings, Simulated, simulate_machine};
        const CONTROLLERS: [&str; 4] = ["feedforward", "pd", "computed-torque", "efforts"];
        if !CONTROLLERS.contains(&controller) {
            return Err(invalid_input(format!(
                "controller: '{controller}' is not one of {}",
                CONTROLLERS.join(", ")
            )));
        }
        self.machine.dynamics().map_err(|e| library_error(&e))?;
        for (name, value, low) in [
            ("kp", kp, 0.0),
            ("kd", kd, 0.0),
            ("bandwidth_hz", bandwidth_hz, 0.0),
        ] {
            if !(value.is_finite() && value >= low) {
                return Err(invalid_input(format!(
                    "{name}: must be a finite number of at least {low}, got {value}"
                )));
            }
        }
        if !(step_s.is_finite() && step_s > 0.0 && step_s <= 0.1) {
            return Err(invalid_input(format!(
                "step_s: must be a positive number of seconds up to 0.1, got {step_s}"
            )));
        }
        if let Some(d) = duration_s
            && !(d.is_finite() && d >= 0.0)
        {
            return Err(invalid_input(format!(
                "duration_s: must be zero or more seconds, got {d}"
            )));
        }
        if let Some(offset) = &start_offset {
            check_finite(offset, 6, "start_offset", &POSE_NAMES)?;
        }
        let samples = match (&t, &poses) {
            (Some(t), Some(p)) => pose_samples(t, p, rates.as_ref(), accelerations.as_ref())?,
            (None, None) => Vec::new(),
            _ => return Err(invalid_input("t_s and poses: give both or neither")),
        };
        let table: Option<Vec<(f64, [f64; 6])>> = match &efforts {
            None => None,
            Some(e) => {
                let values = rows(e, 7, "efforts")?;
                check_finite(
                    values,
                    7,
                    "efforts",
                    &[
                        "t_s", "slide1_N", "slide2_N", "slide3_N", "leg1_N", "leg2_N", "leg3_N",
                    ],
                )?;
                let table: Vec<(f64, [f64; 6])> = values
                    .chunks_exact(7)
                    .map(|r| (r[0], std::array::from_fn(|k| r[k + 1])))
                    .collect();
                if let Some(k) = table.windows(2).position(|w| w[1].0 <= w[0].0) {
                    return Err(invalid_input(format!(
                        "efforts row {}: t_s {} does not increase",
                        k + 1,
                        table[k + 1].0
                    )));
                }
                Some(table)
            }
        };
        if controller == "efforts" && table.as_ref().is_none_or(Vec::is_empty) {
            return Err(invalid_input(
                "controller 'efforts' needs an efforts table (M, 7)",
            ));
        }
        let settings = Settings {
            controller: controller.to_owned(),
            kp,
            kd,
            bandwidth: bandwidth_hz,
            start_offset,
            step: step_s,
            duration: duration_s,
        };
        let machine = &self.machine;
        let Simulated {
            samples: simulated,
            duration,
            tracking,
        } = py
            .detach(|| {
                let reference = Reference {
                    motion: None,
                    samples: &samples,
                };
                simulate_machine(machine, &reference, table.as_deref(), &settings)
            })
            .map_err(|e| named_error(&e, &[("step", "step_s"), ("reference", "t_s and poses")]))?;
        let times: Vec<f64> = simulated.iter().map(|s| s.t).collect();
        let poses_out: Vec<f64> = simulated.iter().flat_map(|s| s.pose.to_mm_deg()).collect();
        let joints: Vec<f64> = simulated.iter().flat_map(|s| s.joints.to_mm()).collect();
        let forces: Vec<f64> = simulated.iter().flat_map(|s| s.efforts).collect();
        let errors: Vec<f64> = tracking
            .iter()
            .map(|e| e.map_or(f64::NAN, |e| e * 1e3))
            .collect();
        PyTuple::new(
            py,
            [
                array1(py, times).into_any(),
                array2(py, poses_out, 6)?.into_any(),
                array2(py, joints, 6)?.into_any(),
                array2(py, forces, 6)?.into_any(),
                array1(py, errors).into_any(),
                duration.into_pyobject(py)?.into_any(),
            ],
        )
    }

    /// Motion cueing offline, as `trislide cue`: vehicle samples (N, 7) as the cue CSV
    /// (t_s, specific force fx, fy, fz m/s² in the vehicle frame, angular velocity wx, wy,
    /// wz deg/s) through the washout, the limiter and the actuator limits, one set-point per
    /// tick. Returns t (M,) s, poses (M, 6), joints (M, 6) mm, joint speeds (M, 6) mm/s,
    /// status bits (M,), their names (M strings), the turntable's angle and rate (M, 2) deg
    /// and deg/s, and its torque (M,) N·m or None. `cueing` is `washout` or `mpc` (the
    /// predictive cueing, its solves inline: reproducible), `preview` the recorded future as
    /// its reference.
    #[pyo3(signature = (vehicle, rate_hz, ramp_s, watchdog_s, turntable, cueing, preview))]
    #[allow(clippy::too_many_arguments)]
    fn cue<'py>(
        &self,
        py: Python<'py>,
        vehicle: PyReadonlyArray2<'py, f64>,
        rate_hz: f64,
        ramp_s: f64,
        watchdog_s: f64,
        turntable: bool,
        cueing: &str,
        preview: bool,
    ) -> PyResult<Bound<'py, PyTuple>> {
        let values = rows(&vehicle, 7, "vehicle")?;
        check_finite(values, 7, "vehicle", &VEHICLE_NAMES)?;
        if values.is_empty() {
            return Err(invalid_input("vehicle: no samples"));
        }
        let samples: Vec<trislide::drive::offline::VehicleSample> = values
            .chunks_exact(7)
            .map(|r| (r[0], [r[1], r[2], r[3]], [r[4], r[5], r[6]]))
            .collect();
        if let Some(k) = samples.windows(2).position(|w| w[1].0 <= w[0].0) {
            return Err(invalid_input(format!(
                "vehicle row {}: t_s {} does not increase from {}",
                k + 1,
                samples[k + 1].0,
                samples[k].0
            )));
        }
        for (name, value) in [("ramp_s", ramp_s), ("watchdog_s", watchdog_s)] {
            if !(value.is_finite() && value > 0.0) {
                return Err(invalid_input(format!(
                    "{name}: must be a positive number of seconds, got {value}"
                )));
            }
        }
        let mut options = trislide::drive::offline::drive_options(
            &self.machine,
            rate_hz,
            ramp_s,
            watchdog_s,
            turntable,
        )
        .map_err(|e| named_error(&e, &[("rate", "rate_hz")]))?;
        match cueing {
            "washout" if preview => {
                return Err(invalid_input(
                    "preview: needs cueing='mpc' (the washout has no horizon)",
                ));
            }
            "washout" => {}
            "mpc" => {
                options.mpc = Some(trislide::drive::mpc::MpcOptions {
                    params: self.machine.mpc,
                    perception: self.machine.perception,
                    solving: trislide::drive::mpc::Solving::Inline,
                });
            }
            other => {
                return Err(invalid_input(format!(
                    "cueing: '{other}' is not one of washout, mpc"
                )));
            }
        }
        let machine = &self.machine;
        let run = py
            .detach(|| trislide::drive::offline::cue_run(machine, &samples, &options, preview))
            .map_err(|e| library_error(&e))?;
        let (points, torque) = (run.points, run.torque);
        let times: Vec<f64> = points.iter().map(|p| p.t).collect();
        let poses: Vec<f64> = points.iter().flat_map(|p| p.pose.to_mm_deg()).collect();
        let joints: Vec<f64> = points.iter().flat_map(|p| p.joints.to_mm()).collect();
        let speeds: Vec<f64> = points.iter().flat_map(|p| p.rates.to_mm()).collect();
        let table: Vec<f64> = points
            .iter()
            .flat_map(|p| p.turntable.map(f64::to_degrees))
            .collect();
        let status: Vec<u16> = points.iter().map(|p| p.status).collect();
        let names = PyList::new(
            py,
            points
                .iter()
                .map(|p| trislide::drive::status::describe(p.status)),
        )?;
        let torque = match torque {
            Some(t) => array1(py, t).into_any(),
            None => py.None().into_bound(py),
        };
        PyTuple::new(
            py,
            [
                array1(py, times).into_any(),
                array2(py, poses, 6)?.into_any(),
                array2(py, joints, 6)?.into_any(),
                array2(py, speeds, 6)?.into_any(),
                array1(py, status).into_any(),
                names.into_any(),
                array2(py, table, 2)?.into_any(),
                torque,
            ],
        )
    }

    fn __repr__(&self) -> String {
        format!("<trislide core machine {:?}>", self.machine.name())
    }
}

/// An export's error in the Python arguments' words: `keyframe NAME` is `keyframes['NAME']`,
/// the timestep `timestep_s`, the `--kinematic-only` flag `kinematic_only=True`.
fn export_error(e: &trislide::Error) -> PyErr {
    match e {
        trislide::Error::InvalidInput { what, reason } => {
            let what = match what.strip_prefix("keyframe ") {
                Some(name) => format!("keyframes['{name}']"),
                None if what == "timestep" => "timestep_s".to_owned(),
                None => what.clone(),
            };
            invalid_input(format!("{what}: {reason}"))
        }
        trislide::Error::InvalidDescription { origin, reason } => InvalidMachine::new_err(format!(
            "{origin}: {}",
            reason.replace("--kinematic-only", "kinematic_only=True")
        )),
        other => library_error(other),
    }
}

/// The samples of a motion given as arrays: times (N,) s, poses (N, 6) mm and degrees,
/// optional pose rates (mm/s, deg/s) and accelerations (mm/s², deg/s²), estimated as the
/// CLI estimates a trajectory's when absent (SI in the samples).
fn pose_samples(
    t: &PyReadonlyArray1<'_, f64>,
    poses: &PyReadonlyArray2<'_, f64>,
    rates: Option<&PyReadonlyArray2<'_, f64>>,
    accelerations: Option<&PyReadonlyArray2<'_, f64>>,
) -> PyResult<Vec<PoseSample>> {
    let times = t
        .as_slice()
        .map_err(|_| invalid_input("t_s: the array is not contiguous"))?;
    let values = rows(poses, 6, "poses")?;
    let n = values.len() / 6;
    if times.len() != n {
        return Err(invalid_input(format!(
            "t_s: {} times for {n} poses (one time per pose)",
            times.len()
        )));
    }
    check_finite(times, 1, "t_s", &["t_s"])?;
    check_finite(values, 6, "poses", &POSE_NAMES)?;
    if let Some(k) = times.windows(2).position(|w| w[1] <= w[0]) {
        return Err(invalid_input(format!(
            "t_s row {}: {} does not increase from {}",
            k + 1,
            times[k + 1],
            times[k]
        )));
    }
    use trislide::batch::{ACCELERATION_COLUMNS, RATE_COLUMNS};
    let given = |array: Option<&PyReadonlyArray2<'_, f64>>,
                 what: &str,
                 names: &[&str]|
     -> PyResult<Option<Vec<f64>>> {
        match array {
            None => Ok(None),
            Some(a) => {
                let v = rows(a, 6, what)?;
                if v.len() != values.len() {
                    return Err(invalid_input(format!(
                        "{what}: {} rows for {n} poses",
                        v.len() / 6
                    )));
                }
                check_finite(v, 6, what, names)?;
                Ok(Some(v.to_vec()))
            }
        }
    };
    let rates = given(rates, "rates", &RATE_COLUMNS)?;
    let accelerations = given(accelerations, "accelerations", &ACCELERATION_COLUMNS)?;
    let scale = |k: usize| if k < 3 { 1e-3 } else { 1f64.to_radians() };
    let mut samples: Vec<PoseSample> = (0..n)
        .map(|i| PoseSample {
            t: times[i],
            pose: Pose::from_mm_deg(six(&values[6 * i..6 * i + 6])),
            rates: rates.as_ref().map_or([0.0; 6], |r| {
                std::array::from_fn(|k| r[6 * i + k] * scale(k))
            }),
            accelerations: accelerations.as_ref().map_or([0.0; 6], |a| {
                std::array::from_fn(|k| a[6 * i + k] * scale(k))
            }),
        })
        .collect();
    estimate_derivatives(&mut samples, rates.is_some(), accelerations.is_some())
        .map_err(|e| library_error(&e))?;
    Ok(samples)
}

/// What was wrong with one row of a batch.
enum Problem {
    /// The pose (mm, degrees) violates limits.
    Unreachable([f64; 6]),
    /// The library's error (a pose it could not solve).
    Error(String),
}

/// The violations of an `ik` batch, kept as the library gave them and written as the CSV's
/// `violations` cells only when asked for: `tolist()` gives one string per row (empty for a
/// reachable pose), and the object indexes like that list.
#[pyclass(module = "trislide._trislide", frozen)]
pub struct Violations {
    platform: Platform,
    rows: usize,
    /// Rows with a problem, in increasing order, in parts: part `t` holds those among rows
    /// `t * ROWS_PER_TASK` to `(t + 1) * ROWS_PER_TASK - 1` (the parts the batch was solved in).
    problems: Vec<Vec<(usize, Problem)>>,
}

impl Violations {
    fn cell(&self, problem: &Problem) -> String {
        match problem {
            Problem::Unreachable(pose) => {
                match inverse_kinematics(&self.platform, &Pose::from_mm_deg(*pose)) {
                    Ok(ik) => violations_cell(&ik.violations),
                    Err(e) => format!("error: {e}"),
                }
            }
            Problem::Error(message) => format!("error: {message}"),
        }
    }
}

#[pymethods]
impl Violations {
    fn __len__(&self) -> usize {
        self.rows
    }

    /// The cell of row `k` (negative counts from the end).
    fn __getitem__(&self, k: isize) -> PyResult<String> {
        let n = self.rows as isize;
        let index = if k < 0 { k + n } else { k };
        if !(0..n).contains(&index) {
            return Err(pyo3::exceptions::PyIndexError::new_err(format!(
                "row {k} of {} rows",
                self.rows
            )));
        }
        let index = index as usize;
        let part = self
            .problems
            .get(index / ROWS_PER_TASK)
            .map_or(&[][..], Vec::as_slice);
        Ok(part
            .binary_search_by_key(&index, |(row, _)| *row)
            .map_or_else(|_| String::new(), |at| self.cell(&part[at].1)))
    }

    /// One string per row.
    fn tolist<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let cells: Vec<(usize, String)> = py.detach(|| {
            self.problems
                .par_iter()
                .flat_map_iter(|part| part.iter().map(|(row, p)| (*row, self.cell(p))))
                .collect()
        });
        let empty = PyString::intern(py, "");
        let mut next = cells.iter().peekable();
        PyList::new(
            py,
            (0..self.rows).map(|k| match next.peek() {
                Some((row, text)) if *row == k => {
                    next.next();
                    PyString::new(py, text)
                }
                _ => empty.clone(),
            }),
        )
    }

    /// How many rows have a problem.
    #[getter]
    fn count(&self) -> usize {
        self.problems.iter().map(Vec::len).sum()
    }
}

/// One assembly mode as `fk_all` gives it: pose (mm, degrees), residual (mm), reachable,
/// det_sign, violations cell.
type ModeRow = ([f64; 6], f64, bool, i8, String);

/// Every assembly mode of one joint vector, and why their count is odd or why there is
/// none.
type ModesOfRow = (Vec<ModeRow>, Option<String>);

fn modes_of_row(platform: &Platform, q: &JointVector, reference: &Pose) -> ModesOfRow {
    let answer = (|| -> trislide::Result<_> {
        let modes = trislide::assembly_modes::assembly_modes(platform, q, reference)?;
        let mut rows = Vec::with_capacity(modes.len());
        for m in &modes {
            let ik = trislide::kinematics::inverse::inverse_kinematics_at(platform, &m.placement)?;
            rows.push((
                m.pose.to_mm_deg(),
                m.residual * 1e3,
                ik.is_reachable(),
                m.det_sign,
                violations_cell(&ik.violations),
            ));
        }
        let reason = trislide::assembly_modes::odd_count_reason(platform, &modes)?;
        Ok((rows, reason.map(|r| r.to_string())))
    })();
    // The joints were checked finite: an error is no real assembly, an empty answer with the
    // reason.
    answer.unwrap_or_else(|e| (Vec::new(), Some(e.to_string())))
}

/// One row of `fk`'s answer.
struct FkRow {
    pose: [f64; 6],
    converged: bool,
    /// In another assembly mode than the machine's own (see `TrackedPose::other_mode`).
    other_mode: bool,
    residual_mm: f64,
    iterations: u64,
    reachable: bool,
    det_sign: i8,
    message: String,
}

fn fk_row(platform: &Platform, tracker: &mut Tracker<'_>, q: &JointVector) -> FkRow {
    let solved = tracker.step(q).and_then(|tracked| {
        trislide::kinematics::inverse::inverse_kinematics_at(platform, &tracked.fk.placement)
            .map(|ik| (tracked, ik))
    });
    match solved {
        Ok((tracked, ik)) => FkRow {
            pose: tracked.fk.pose.to_mm_deg(),
            // Converged in the machine's own mode only.
            converged: !tracked.other_mode,
            other_mode: tracked.other_mode,
            residual_mm: tracked.fk.residual * 1e3,
            iterations: tracked.fk.iterations as u64,
            reachable: ik.is_reachable(),
            det_sign: tracked.det_sign,
            message: violations_cell(&ik.violations),
        },
        Err(e) => {
            let (iterations, residual_mm) = match e {
                trislide::Error::NotConverged {
                    iterations,
                    residual,
                } => (iterations as u64, residual * 1e3),
                _ => (0, f64::NAN),
            };
            FkRow {
                pose: [f64::NAN; 6],
                converged: false,
                other_mode: false,
                residual_mm,
                iterations,
                reachable: false,
                det_sign: 0,
                message: format!("error: {e}"),
            }
        }
    }
}

/// `trislide design --json` of a plan file, as JSON text.
#[pyfunction]
#[pyo3(signature = (path, rounds, optimise))]
fn design_path(py: Python<'_>, path: &str, rounds: usize, optimise: bool) -> PyResult<String> {
    let loaded =
        trislide::description::plan_file::load_plan(path).map_err(|e| library_error(&e))?;
    py.detach(|| design_json(&loaded, rounds, optimise, path))
}

/// `trislide design --json` of a plan given as TOML text; `dir` is where its base machine's
/// file is looked up.
#[pyfunction]
#[pyo3(signature = (text, dir, rounds, optimise))]
fn design_text(
    py: Python<'_>,
    text: &str,
    dir: Option<&str>,
    rounds: usize,
    optimise: bool,
) -> PyResult<String> {
    let loaded = trislide::description::plan_file::read_plan(
        text,
        "plan",
        dir.map(std::path::Path::new),
        "plan",
    )
    .map_err(|e| library_error(&e))?;
    py.detach(|| design_json(&loaded, rounds, optimise, "plan"))
}

/// `trislide design --json` of a plan given as a JSON object (a Python dict, the keys of the
/// plan file), turned into TOML; `dir` is where its base machine's file is looked up.
#[pyfunction]
#[pyo3(signature = (json, dir, rounds, optimise))]
fn design_dict(
    py: Python<'_>,
    json: &str,
    dir: Option<&str>,
    rounds: usize,
    optimise: bool,
) -> PyResult<String> {
    let value: serde_json::Value =
        serde_json::from_str(json).map_err(|e| invalid_input(format!("plan: {e}")))?;
    let text = toml::to_string(&value)
        .map_err(|e| invalid_input(format!("plan: not a table of TOML values: {e}")))?;
    design_text(py, &text, dir, rounds, optimise)
}

fn design_json(
    loaded: &trislide::description::plan_file::PlanFile,
    rounds: usize,
    optimise: bool,
    origin: &str,
) -> PyResult<String> {
    if rounds == 0 || rounds > 100 {
        return Err(invalid_input(format!(
            "rounds: must be between 1 and 100, got {rounds}"
        )));
    }
    let done = trislide::design::run_rounds(&loaded.plan, rounds)
        .map_err(|(round, e)| invalid_input(format!("{origin}: round {round}: {e}")))?;
    let continuous = match (optimise, done.last()) {
        (true, Some((plan, experiment))) => Some(
            trislide::design::optimise(plan, experiment)
                .map_err(|e| invalid_input(format!("{origin}: {e}")))?,
        ),
        _ => None,
    };
    Ok(trislide::answers::design_json(loaded, &done, continuous.as_ref()).to_string())
}

/// A built-in vehicle scenario of `trislide cue --scenario NAME` as rows (N, 7): t_s,
/// fx, fy, fz m/s², wx, wy, wz deg/s.
#[pyfunction]
fn vehicle_scenario<'py>(py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let samples = trislide::drive::offline::scenario(name)
        .map_err(|e| named_error(&e, &[("scenario", "name")]))?;
    let values: Vec<f64> = samples
        .iter()
        .flat_map(|(t, f, w)| std::iter::once(*t).chain(*f).chain(*w))
        .collect();
    array2(py, values, 7)
}

/// The extension module.
#[pymodule]
fn _trislide(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add_class::<PyMachine>()?;
    m.add_function(wrap_pyfunction!(design_path, m)?)?;
    m.add_function(wrap_pyfunction!(design_text, m)?)?;
    m.add_function(wrap_pyfunction!(design_dict, m)?)?;
    m.add_function(wrap_pyfunction!(vehicle_scenario, m)?)?;
    m.add("InvalidInput", py.get_type::<InvalidInput>())?;
    m.add("InvalidMachine", py.get_type::<InvalidMachine>())?;
    m.add(
        "BUILT_IN",
        trislide::description::BUILT_IN
            .iter()
            .map(|(name, _)| *name)
            .collect::<Vec<_>>(),
    )?;
    Ok(())
}
