//! Kinematic calibration: the geometry of the machine as built, identified from the joint
//! readings the controller reports where a tracker measured the platform.
//!
//! Two kinds of measurement ([`Measurements`]):
//! - **pose mode**: at each pose the tracker measured the platform frame's pose;
//! - **target mode**: at each pose it measured the positions of targets fixed on the platform
//!   (several rows with the same readings); the targets' positions in `{P}` and each pose are
//!   unknown and identified too, and since nothing measures the platform frame, `{P}` is the
//!   frame the three identified joint centres define (SPEC.md: origin at the centre of their
//!   circle, z normal to their plane and upwards, x towards joint 1).
//!
//! The measurements are in `{B}`, or in a free frame `{M}` ([`MeasurementFrame::Free`]) whose
//! six transform parameters are identified too (first estimated by a best-fit rigid transform
//! between the measured points and the nominal machine's forward kinematics).
//!
//! The model of a reading: carriage i reads `d_i + δd_i` and leg i reads `l_i + δl_i`, where
//! `d_i`, `l_i` are the closed-form IK of the platform's pose on the identified geometry (SPEC.md
//! "Inverse kinematics") and `δd_i`, `δl_i` are the reading offsets (a carriage's zero, a
//! cylinder's length offset). Per leg seven parameters: the slideway's start moved along, up
//! and sideways of its nominal direction (m), the direction turned about the nominal upright
//! and side axes (rad), the two offsets (m); then the spherical joints (pose mode: their
//! positions in `{P}`; target mode: the joint circle's radius and the angles of joints 2 and 3
//! on it). The home pose and the travel lengths stay as designed.
//!
//! The identification minimises the residuals (joint readings, and in target mode the target
//! positions; all in metres) by Levenberg-Marquardt on the columns scaled to unit norm
//! (central-difference Jacobian; in target mode each pose fitted to its rows inside, the
//! Jacobian projected off the poses). Combinations the measurements cannot tell apart show as
//! singular values of the scaled Jacobian below [`CalibrationOptions::singular_tolerance`] of
//! the largest: for each, the parameter weighing most in it is held at its nominal value and
//! reported (a slideway's shift along itself is its carriage's zero offset: the shift is held;
//! with a free frame the base and the frame move together: base parameters are held, so the
//! written machine's `{B}` stays where the nominal one is).

mod model;
mod plan;

use nalgebra::{DMatrix, DVector};

pub use model::FrameTransform;
pub use plan::plan_poses;

use crate::error::{Error, Result};
use crate::geometry::{ExplicitGeometry, Platform};
use crate::kinematics::inverse::Placement;
use crate::math::{Real, Vector3};
use crate::pose::{JointVector, Pose};
use model::{Group, Joints, Problem, TargetRow, best_fit, joint_circle};

/// One pose-mode measurement: the controller's joint readings and the pose measured there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurement {
    /// The six joint readings, metres.
    pub readings: JointVector,
    /// The measured pose: home-relative in `{B}` (SI); with a free frame, the platform frame's
    /// placement in the measurement frame `{M}` (its origin's coordinates and its orientation,
    /// not home-relative).
    pub pose: Pose,
}

/// One target-mode row: the controller's joint readings and where one target on the platform
/// was measured. Consecutive rows with the same readings are one pose of the platform.
#[derive(Debug, Clone, PartialEq)]
pub struct TargetMeasurement {
    /// The six joint readings, metres.
    pub readings: JointVector,
    /// The target's name (the same target at every pose it was measured).
    pub target: String,
    /// The target's measured position, metres, in `{B}` (or in `{M}` with a free frame).
    pub position: Vector3,
}

/// The measurements to identify from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Measurements<'a> {
    /// Measured poses.
    Poses(&'a [Measurement]),
    /// Measured targets.
    Targets(&'a [TargetMeasurement]),
}

impl Measurements<'_> {
    /// Rows given.
    #[must_use]
    pub fn len(&self) -> usize {
        match self {
            Self::Poses(m) => m.len(),
            Self::Targets(m) => m.len(),
        }
    }

    /// Whether no rows are given.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// The frame the measurements are given in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum MeasurementFrame {
    /// The base frame `{B}`.
    #[default]
    Base,
    /// A frame `{M}` of the tracker's own, identified with the machine.
    Free,
}

/// Settings of [`calibrate`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CalibrationOptions {
    /// Levenberg-Marquardt iterations at most.
    pub max_iterations: usize,
    /// A scaled singular value below this fraction of the largest marks an unidentifiable
    /// combination.
    pub singular_tolerance: Real,
    /// The frame of the measurements.
    pub frame: MeasurementFrame,
    /// A row more than this off the nominal machine's prediction (metres) cannot be explained
    /// by build errors: it is unreachable on any nearby machine (see [`far_measurements`]).
    pub max_build_error: Real,
}

impl Default for CalibrationOptions {
    fn default() -> Self {
        Self {
            max_iterations: 100,
            singular_tolerance: 1e-7,
            frame: MeasurementFrame::Base,
            max_build_error: 0.02,
        }
    }
}

/// One identified parameter (SI: metres or radians).
#[derive(Debug, Clone, PartialEq)]
pub struct Parameter {
    /// Its name, e.g. `slideway2_start_up`, `joint3_x`, `leg1_offset`, `joint2_angle`,
    /// `frame_turn_z`, `target_A_x`.
    pub name: String,
    /// Its nominal value: the nominal machine's (0 for the moves and turns); for the frame
    /// and the targets, their first estimates.
    pub nominal: Real,
    /// Its identified value.
    pub value: Real,
    /// Its standard deviation from the residuals (0 when held).
    pub std_dev: Real,
    /// Whether it was held at nominal as unidentifiable.
    pub held: bool,
}

/// Residuals over the measurements, metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Residuals {
    /// Root mean square.
    pub rms: Real,
    /// The largest, in absolute value.
    pub worst: Real,
}

/// An identified target.
#[derive(Debug, Clone, PartialEq)]
pub struct Target {
    /// Its name.
    pub name: String,
    /// Its position in the identified `{P}`, metres.
    pub position: Vector3,
    /// The standard deviation of each coordinate, metres.
    pub std_dev: Vector3,
}

/// A row that no machine near the nominal one explains (see [`far_measurements`]).
#[derive(Debug, Clone, PartialEq)]
pub struct FarMeasurement {
    /// The row, from 0, in the order given.
    pub index: usize,
    /// How far it is off the nominal machine's prediction, metres (infinite when a reading is
    /// beyond its travel or the nominal machine does not assemble at its readings).
    pub deviation: Real,
    /// What is wrong with it, in words and millimetres.
    pub reason: String,
}

/// The answer of [`calibrate`].
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    /// The identified geometry (the nominal leg range and home height); in target mode in the
    /// frame `{P}` of its joint centres.
    pub geometry: ExplicitGeometry,
    /// Each carriage's reading offset `δd_i`, metres.
    pub carriage_offsets: [Real; 3],
    /// Each leg's reading offset `δl_i`, metres.
    pub leg_offsets: [Real; 3],
    /// Every parameter.
    pub parameters: Vec<Parameter>,
    /// Joint-reading residuals of the nominal machine (in target mode with its best targets,
    /// poses and frame).
    pub before: Residuals,
    /// Joint-reading residuals of the identified machine.
    pub after: Residuals,
    /// Target mode: the distances between measured and predicted targets, nominal machine.
    pub target_before: Option<Residuals>,
    /// Target mode: the same on the identified machine.
    pub target_after: Option<Residuals>,
    /// A free frame: its identified transform.
    pub frame: Option<FrameTransform>,
    /// A free frame: its first estimate (the transform of the "before" residuals).
    pub initial_frame: Option<FrameTransform>,
    /// Target mode: the identified targets.
    pub targets: Vec<Target>,
    /// Condition number of the scaled identification Jacobian (the identified parameters).
    pub condition: Real,
    /// Names of the parameters held at nominal as unidentifiable.
    pub unidentifiable: Vec<String>,
    /// Iterations taken.
    pub iterations: usize,
    /// Each row's largest residual on the identified machine, metres (in the order given; in
    /// target mode the larger of its target's distance and its pose's joint residuals): a row
    /// far above the rest is an outlier.
    pub row_residuals: Vec<Real>,
}

/// The identification's unknowns need at least this many pose-mode measurements.
fn minimum_poses(problem: &Problem) -> usize {
    // Six readings per pose; six spare for the residual variance.
    (problem.len() + 6).div_ceil(6)
}

fn invalid(reason: String) -> Error {
    Error::InvalidInput {
        what: "calibration".into(),
        reason,
    }
}

/// What [`setup`] gives: the problem, the parameters, the poses, the far rows.
type Setup = (Problem, Vec<Real>, Vec<Pose>, Vec<FarMeasurement>);

/// The problem, the nominal machine's parameters with the frame and the targets fitted to
/// the measurements (where they are unknown) and its poses, and the rows far from it.
fn setup(
    nominal: &Platform,
    measurements: Measurements<'_>,
    options: &CalibrationOptions,
) -> Result<Setup> {
    let free = options.frame == MeasurementFrame::Free;
    let mut far = Vec::new();
    let (problem, mut poses) = match measurements {
        Measurements::Poses(data) => {
            for (k, m) in data.iter().enumerate() {
                m.pose
                    .ensure_finite(&format!("measurement {} pose", k + 1))?;
                m.readings
                    .ensure_finite(&format!("measurement {} readings", k + 1))?;
            }
            let groups = data
                .iter()
                .map(|m| Group::Pose {
                    readings: m.readings.to_array(),
                    pose: m.pose,
                })
                .collect();
            let mut problem =
                Problem::new(nominal, Joints::Free(*nominal.platform_joints()), groups);
            if free {
                // The tracker's platform origins against the nominal FK's.
                let fk = forward_poses(nominal, data.iter().map(|m| m.readings));
                let (from, to): (Vec<Vector3>, Vec<Vector3>) = data
                    .iter()
                    .zip(&fk)
                    .filter_map(|(m, p)| {
                        p.map(|p| {
                            (
                                Vector3::new(m.pose.x, m.pose.y, m.pose.z),
                                p.origin(nominal.home_height()),
                            )
                        })
                    })
                    .unzip();
                for (index, p) in fk.iter().enumerate() {
                    if p.is_none() {
                        far.push(no_assembly(index));
                    }
                }
                if from.len() < 3 {
                    return Err(invalid(format!(
                        "the nominal machine assembles at only {} of the readings: too few to \
                         place the measurement frame",
                        from.len()
                    )));
                }
                problem.frame = Some(best_fit(&from, &to));
            }
            let poses = data.iter().map(|m| m.pose).collect();
            (problem, poses)
        }
        Measurements::Targets(rows) => {
            for (k, m) in rows.iter().enumerate() {
                let row = format!("measurement {}", k + 1);
                m.readings.ensure_finite(&format!("{row} readings"))?;
                if let Some(axis) = (0..3).find(|&a| !m.position[a].is_finite()) {
                    return Err(invalid(format!(
                        "{row}: target position {} is not a finite number",
                        ["x", "y", "z"][axis]
                    )));
                }
                if m.target.trim().is_empty() {
                    return Err(invalid(format!("{row}: the target has no name")));
                }
            }
            target_problem(nominal, rows, free, &mut far)?
        }
    };
    // Readings beyond their travel, and rows the nominal machine is far from at the first
    // estimates; `known` marks the rows already found.
    let mut known = vec![false; measurements.len()];
    for f in &far {
        known[f.index] = true;
    }
    let mut index = 0;
    for group in &problem.groups {
        let rows = group.input_rows();
        if let Some(reason) = beyond_travel(nominal, group.readings(), options.max_build_error) {
            for (k, seen) in known.iter_mut().enumerate().skip(index).take(rows) {
                if std::mem::replace(seen, true) {
                    continue;
                }
                far.push(FarMeasurement {
                    index: k,
                    deviation: Real::INFINITY,
                    reason: reason.clone(),
                });
            }
        }
        index += rows;
    }
    // The frame and the targets fitted to the measurements on the nominal machine, without
    // the poses already known to be bad; the rows are judged at the nominal FK's poses, which
    // a gross row of the same pose does not move.
    let mut x = vec![0.0; problem.len()];
    let fk_poses = poses.clone();
    let first_estimates = problem.first_estimates();
    if !first_estimates.is_empty() {
        let mut first_row = 0;
        let good: Vec<usize> = (0..problem.groups.len())
            .filter(|&g| {
                let rows = problem.groups[g].input_rows();
                first_row += rows;
                !known[first_row - rows..first_row].contains(&true)
            })
            .collect();
        let mut sub = problem.clone();
        sub.groups = good.iter().map(|&g| problem.groups[g].clone()).collect();
        let mut sub_poses: Vec<Pose> = good.iter().map(|&g| poses[g]).collect();
        levenberg_marquardt(
            &sub,
            &mut x,
            &mut sub_poses,
            &first_estimates,
            options.max_iterations,
        );
        for (&g, p) in good.iter().zip(sub_poses) {
            poses[g] = p;
        }
    }
    // Judged at the robust first estimates (the targets' medians), or with a free frame
    // at the fitted frame.
    let state = if problem.frame.is_some() {
        problem.state(&x)
    } else {
        problem.state(&vec![0.0; problem.len()])
    };
    let mut index = 0;
    for (g, pose) in fk_poses.iter().enumerate() {
        let len = problem.groups[g].len();
        let mut r = vec![0.0; len];
        problem.group_residuals(&state, g, pose, &mut r);
        let joints = r[..6].iter().fold(0.0, |a: Real, v| a.max(v.abs()));
        let deviations: Vec<Real> = if len == 6 {
            vec![joints]
        } else {
            r[6..]
                .chunks(3)
                .map(|e| Vector3::new(e[0], e[1], e[2]).norm().max(joints))
                .collect()
        };
        for d in deviations {
            let within = d <= options.max_build_error;
            if !within && !known[index] {
                far.push(FarMeasurement {
                    index,
                    deviation: if d.is_finite() { d } else { Real::INFINITY },
                    reason: format!(
                        "{:.1} mm off what the nominal machine predicts (more than the {:.1} mm \
                         a build error can explain)",
                        d * 1000.0,
                        options.max_build_error * 1000.0
                    ),
                });
            }
            index += 1;
        }
    }
    far.sort_by_key(|f| f.index);
    if problem.is_target_mode() {
        for p in &mut poses {
            if !p.to_array().iter().all(|v| v.is_finite()) {
                *p = Pose::HOME;
            }
        }
    }
    Ok((problem, x, poses, far))
}

fn no_assembly(index: usize) -> FarMeasurement {
    FarMeasurement {
        index,
        deviation: Real::INFINITY,
        reason: "the nominal machine does not assemble at its readings".to_owned(),
    }
}

/// Says which reading is beyond its travel (widened by `margin`, metres) on `nominal`.
fn beyond_travel(nominal: &Platform, readings: &[Real; 6], margin: Real) -> Option<String> {
    let offsets = nominal.reading_offsets().to_array();
    let legs = nominal.leg_length_range();
    (0..6).find_map(|k| {
        let (lo, hi) = if k < 3 {
            (0.0, nominal.slideways()[k].length)
        } else {
            (legs[0], legs[1])
        };
        let (lo, hi) = (lo + offsets[k], hi + offsets[k]);
        let v = readings[k];
        (!(v >= lo - margin && v <= hi + margin)).then(|| {
            format!(
                "{} reads {:.1} mm, beyond its travel [{:.1}, {:.1}] mm by more than a build \
                 error ({:.1} mm)",
                JointVector::COLUMNS[k].trim_end_matches("_mm"),
                v * 1000.0,
                lo * 1000.0,
                hi * 1000.0,
                margin * 1000.0
            )
        })
    })
}

/// The nominal machine's FK of each reading, from home (measured poses are spread over the
/// workspace, not a trajectory), or from the pose before when that fails.
fn forward_poses(
    nominal: &Platform,
    readings: impl Iterator<Item = JointVector>,
) -> Vec<Option<Pose>> {
    let mut before = Pose::HOME;
    readings
        .map(|q| {
            let fk = crate::kinematics::forward::forward_kinematics(nominal, &q, &Pose::HOME)
                .or_else(|_| crate::kinematics::forward::forward_kinematics(nominal, &q, &before))
                .ok()
                .map(|fk| fk.pose);
            before = fk.unwrap_or(Pose::HOME);
            fk
        })
        .collect()
}

/// Target mode: the groups, the joint-circle parametrisation, the first estimates of the poses
/// (the nominal FK, in the frame of the nominal joints' circle), of the frame and of the
/// targets.
fn target_problem(
    nominal: &Platform,
    rows: &[TargetMeasurement],
    free: bool,
    far: &mut Vec<FarMeasurement>,
) -> Result<(Problem, Vec<Pose>)> {
    let mut names: Vec<String> = Vec::new();
    let mut groups: Vec<Group> = Vec::new();
    let mut readings = Vec::new();
    let mut first_row = Vec::new();
    for (k, m) in rows.iter().enumerate() {
        let target = names
            .iter()
            .position(|n| *n == m.target)
            .unwrap_or_else(|| {
                names.push(m.target.clone());
                names.len() - 1
            });
        let row = TargetRow {
            target,
            position: m.position,
        };
        let q = m.readings.to_array();
        match groups.last_mut() {
            Some(Group::Targets { readings: r, rows }) if *r == q => rows.push(row),
            _ => {
                groups.push(Group::Targets {
                    readings: q,
                    rows: vec![row],
                });
                readings.push(m.readings);
                first_row.push(k);
            }
        }
    }
    let (axes, centre, radius, angle2, angle3) = joint_circle(nominal.platform_joints());
    let h = nominal.home_height();
    let fk = forward_poses(nominal, readings.into_iter());
    let placements: Vec<Option<Placement>> = fk
        .iter()
        .map(|p| {
            p.map(|p| {
                let at = Placement::from_pose(&p, h);
                Placement {
                    origin: at.origin + at.rotation * centre,
                    rotation: at.rotation * axes,
                }
            })
        })
        .collect();
    for (g, p) in placements.iter().enumerate() {
        if p.is_none() {
            let Group::Targets { rows: r, .. } = &groups[g] else {
                continue;
            };
            far.extend((0..r.len()).map(|k| no_assembly(first_row[g] + k)));
        }
    }
    // The targets (and a free frame) from the placements: alternate a best-fit frame and the
    // mean of each target's positions in {P}.
    let mut frame = FrameTransform::IDENTITY;
    let mut targets = vec![Vector3::zeros(); names.len()];
    let rounds = if free { 10 } else { 1 };
    for round in 0..rounds {
        if free {
            let (mut from, mut to) = (Vec::new(), Vec::new());
            for (group, p) in groups.iter().zip(&placements) {
                let (Group::Targets { rows: r, .. }, Some(p)) = (group, p) else {
                    continue;
                };
                for row in r {
                    from.push(row.position);
                    to.push(if round == 0 {
                        p.origin
                    } else {
                        p.origin + p.rotation * targets[row.target]
                    });
                }
            }
            if from.len() < 3 {
                return Err(invalid(format!(
                    "the nominal machine assembles at the readings of only {} target rows: too \
                     few to place the measurement frame",
                    from.len()
                )));
            }
            frame = best_fit(&from, &to);
        }
        // The median of each coordinate: a gross row does not move it.
        let mut seen = vec![Vec::new(); names.len()];
        for (group, p) in groups.iter().zip(&placements) {
            let (Group::Targets { rows: r, .. }, Some(p)) = (group, p) else {
                continue;
            };
            for row in r {
                let local = p.rotation.transpose() * (frame.apply(&row.position) - p.origin);
                seen[row.target].push(local);
            }
        }
        for (t, points) in targets.iter_mut().zip(&seen) {
            *t = Vector3::from_fn(|a, _| {
                let mut v: Vec<Real> = points.iter().map(|p| p[a]).collect();
                v.sort_by(Real::total_cmp);
                v.get(v.len() / 2).copied().unwrap_or(0.0)
            });
        }
    }
    let joints = Joints::Circle {
        radius,
        angle2,
        angle3,
    };
    let mut problem = Problem::new(nominal, joints, groups);
    problem.target_names = names;
    problem.target_start = targets;
    problem.frame = free.then_some(frame);
    let poses = placements
        .iter()
        .map(|p| p.map_or(Pose::HOME, |p| p.to_pose(h)))
        .collect();
    Ok((problem, poses))
}

/// The rows no machine near `nominal` explains: their readings (or measured targets) are more
/// than [`CalibrationOptions::max_build_error`] off what the nominal machine predicts at the
/// first estimates (the measured pose, or the nominal FK of the readings), or the nominal
/// machine does not assemble at their readings. Wrong columns, units or frames show here.
///
/// # Errors
/// [`Error::InvalidInput`] for a measurement that is not finite, or a free frame that cannot be
/// placed.
pub fn far_measurements(
    nominal: &Platform,
    measurements: Measurements<'_>,
    options: &CalibrationOptions,
) -> Result<Vec<FarMeasurement>> {
    setup(nominal, measurements, options).map(|(_, _, _, far)| far)
}

/// Levenberg-Marquardt on the `active` parameters from `x` (and, in target mode, the poses
/// from `poses`); returns the residuals at the answer and the iterations taken.
fn levenberg_marquardt(
    problem: &Problem,
    x: &mut Vec<Real>,
    poses: &mut Vec<Pose>,
    active: &[usize],
    max_iterations: usize,
) -> (Vec<Real>, usize) {
    let mut r = problem.residuals(x, poses);
    let mut cost: Real = r.iter().map(|v| v * v).sum();
    let mut lambda = 1e-3;
    let mut iterations = 0;
    for _ in 0..max_iterations {
        iterations += 1;
        let mut j = problem.jacobian(x, poses, active);
        let scales = scale_columns(&mut j);
        let g = j.transpose() * DVector::from_column_slice(&r);
        let h = j.transpose() * &j;
        let mut improved = false;
        for _ in 0..20 {
            let mut a = h.clone();
            for d in 0..a.nrows() {
                a[(d, d)] += lambda * (1.0 + a[(d, d)]);
            }
            let Some(step) = a.cholesky().map(|c| c.solve(&(-&g))) else {
                lambda *= 10.0;
                continue;
            };
            let mut trial = x.clone();
            for (c, &k) in active.iter().enumerate() {
                trial[k] += step[c] * scales[c];
            }
            let mut trial_poses = poses.clone();
            let tr = problem.residuals(&trial, &mut trial_poses);
            let tc: Real = tr.iter().map(|v| v * v).sum();
            if tc.is_finite() && tc < cost {
                let gain = (cost - tc) / cost.max(Real::MIN_POSITIVE);
                *x = trial;
                *poses = trial_poses;
                r = tr;
                cost = tc;
                lambda = (lambda * 0.3).max(1e-12);
                improved = gain > 1e-15;
                break;
            }
            lambda *= 10.0;
        }
        if !improved {
            break;
        }
    }
    (r, iterations)
}

/// Scales each column to unit norm; returns the scales.
fn scale_columns(j: &mut DMatrix<Real>) -> Vec<Real> {
    (0..j.ncols())
        .map(|c| {
            let norm = j.column(c).norm();
            let s = if norm > 0.0 { 1.0 / norm } else { 1.0 };
            j.column_mut(c).scale_mut(s);
            s
        })
        .collect()
}

/// The joint-reading and target-distance summaries of the residuals, and each row's largest.
fn summaries(problem: &Problem, r: &[Real]) -> (Residuals, Option<Residuals>, Vec<Real>) {
    let (mut joints, mut targets, mut rows) = (Vec::new(), Vec::new(), Vec::new());
    let mut at = 0;
    for group in &problem.groups {
        let len = group.len();
        let block = &r[at..at + len];
        joints.extend_from_slice(&block[..6]);
        let worst = block[..6].iter().fold(0.0, |a: Real, v| a.max(v.abs()));
        if len == 6 {
            rows.push(worst);
        }
        for e in block[6..].chunks(3) {
            let d = Vector3::new(e[0], e[1], e[2]).norm();
            targets.push(d);
            rows.push(d.max(worst));
        }
        at += len;
    }
    let summary = |v: &[Real]| Residuals {
        rms: (v.iter().map(|x| x * x).sum::<Real>() / v.len().max(1) as Real).sqrt(),
        worst: v.iter().fold(0.0, |a: Real, x| a.max(x.abs())),
    };
    let target = problem.is_target_mode().then(|| summary(&targets));
    (summary(&joints), target, rows)
}

/// Identifies the geometry of the machine as built from `measurements`, starting from
/// `nominal`.
///
/// # Errors
/// [`Error::InvalidInput`] for fewer measurements than the parameters need, a measurement
/// that is not finite, rows no nearby machine explains (see [`far_measurements`]; the error
/// names them), or an identification that does not converge to a finite answer.
pub fn calibrate(
    nominal: &Platform,
    measurements: Measurements<'_>,
    options: &CalibrationOptions,
) -> Result<Calibration> {
    let (problem, mut x, mut poses, far) = setup(nominal, measurements, options)?;
    let n = problem.len();
    let rows = problem.rows();
    let spare = rows.saturating_sub(if problem.is_target_mode() {
        6 * problem.groups.len()
    } else {
        0
    });
    if spare < n + 6 {
        return Err(invalid(match measurements {
            Measurements::Poses(m) => format!(
                "{} measurements give {} readings for {n} parameters: measure at least {} poses",
                m.len(),
                6 * m.len(),
                minimum_poses(&problem)
            ),
            Measurements::Targets(m) => format!(
                "{} target rows at {} poses give {} target coordinates for {n} parameters: \
                 measure at least {} target rows",
                m.len(),
                problem.groups.len(),
                3 * m.len(),
                (n + 6).div_ceil(3)
            ),
        }));
    }
    if let Some(first) = far.first() {
        return Err(invalid(format!(
            "measurement {}: {}: unreachable on any nearby machine{}; check the columns, \
             their units and the measurement frame",
            first.index + 1,
            first.reason,
            match far.len() {
                1 => String::new(),
                k => format!(" (and {} more rows)", k - 1),
            }
        )));
    }
    let names = problem.names_and_bases();

    // The nominal machine's residuals, with its best frame and targets where they are unknown.
    let r0 = problem.residuals(&x, &mut poses);
    let (before, target_before, _) = summaries(&problem, &r0);
    let initial_frame = problem.frame.map(|_| problem.state(&x).frame);

    // Hold the parameters the measurements cannot tell apart.
    let mut active: Vec<usize> = (0..n).collect();
    let mut held = Vec::new();
    let frame_range = problem.frame_at().map_or(0..0, |at| at..at + 6);
    let full = problem.jacobian(&x, &poses, &active);
    loop {
        let mut j = full.select_columns(active.iter());
        scale_columns(&mut j);
        let svd = j.svd(false, true);
        let (Some(v_t), values) = (svd.v_t, svd.singular_values) else {
            return Err(invalid(
                "the identification Jacobian has no decomposition".into(),
            ));
        };
        let largest = values.max();
        let Some((k, _)) = values
            .iter()
            .enumerate()
            .filter(|(_, s)| **s < options.singular_tolerance * largest)
            .min_by(|a, b| a.1.total_cmp(b.1))
        else {
            break;
        };
        // The parameter weighing most in that combination: a slideway's shift along itself
        // before its carriage's offset, the base's geometry before the reading offsets and
        // the frame.
        let row = v_t.row(k);
        let weight = |c: usize| {
            let name = &names[active[c]].0;
            let factor = if name.ends_with("_start_along") {
                1.0 + 1e-6
            } else if frame_range.contains(&active[c]) {
                1e-3
            } else if name.ends_with("_offset") {
                1e-2
            } else {
                1.0
            };
            row[c].abs() * factor
        };
        let Some(worst) = (0..active.len()).max_by(|a, b| weight(*a).total_cmp(&weight(*b))) else {
            break;
        };
        held.push(active.remove(worst));
        if active.is_empty() {
            return Err(invalid(
                "the measurements identify none of the parameters".into(),
            ));
        }
    }

    // Beyond the combinations every such measurement leaves (a slideway's shift along itself,
    // per leg; with a free frame the base and frame together), a held parameter means the
    // measurements do not span the machine's motion.
    let structural = 3 + if problem.frame.is_some() { 6 } else { 0 };
    if held.len() > structural {
        let extra: Vec<&str> = held[structural..]
            .iter()
            .map(|&k| names[k].0.as_str())
            .collect();
        return Err(invalid(format!(
            "the identification is singular: the {} poses leave {} combinations beyond the {} \
             every calibration has undetermined (first held: {}); measure at more varied poses \
             (`calibrate plan` chooses them)",
            problem.groups.len(),
            extra.len(),
            structural,
            extra.join(", ")
        )));
    }

    let (r, iterations) = levenberg_marquardt(
        &problem,
        &mut x,
        &mut poses,
        &active,
        options.max_iterations,
    );
    if !x.iter().all(|v| v.is_finite()) {
        return Err(invalid(
            "the identification did not converge to a finite machine".into(),
        ));
    }
    let (after, target_after, row_residuals) = summaries(&problem, &r);

    // Standard deviations: σ² (JᵀJ)⁻¹ on the active parameters, σ² the residual variance.
    let mut j = problem.jacobian(&x, &poses, &active);
    let scales = scale_columns(&mut j);
    let svd = j.clone().svd(false, false);
    let condition = svd.singular_values.max() / svd.singular_values.min().max(Real::MIN_POSITIVE);
    let cost: Real = r.iter().map(|v| v * v).sum();
    let dof = spare.saturating_sub(active.len()).max(1) as Real;
    let variance = cost / dof;
    let mut std_dev = vec![0.0; n];
    if let Some(c) = (j.transpose() * &j).try_inverse() {
        for (col, &k) in active.iter().enumerate() {
            std_dev[k] = (variance * c[(col, col)]).max(0.0).sqrt() * scales[col];
        }
    }

    let state = problem.state(&x);
    let slideways = nominal.slideways();
    let geometry = ExplicitGeometry {
        slideway_starts: state.legs.map(|l| l.start),
        slideway_ends: std::array::from_fn(|i| {
            state.legs[i].start + state.legs[i].direction * slideways[i].length
        }),
        platform_joints: state.legs.map(|l| l.joint),
        ..*nominal.explicit_geometry()
    };
    let at = problem.targets_at();
    let targets = problem
        .target_names
        .iter()
        .enumerate()
        .map(|(k, name)| Target {
            name: name.clone(),
            position: state.targets[k],
            std_dev: Vector3::from_fn(|a, _| std_dev[at + 3 * k + a]),
        })
        .collect();
    let parameters = names
        .iter()
        .enumerate()
        .map(|(k, (name, base))| Parameter {
            name: name.clone(),
            nominal: *base,
            value: base + x[k],
            std_dev: std_dev[k],
            held: held.contains(&k),
        })
        .collect();
    Ok(Calibration {
        geometry,
        carriage_offsets: state.legs.map(|l| l.carriage_offset),
        leg_offsets: state.legs.map(|l| l.leg_offset),
        parameters,
        before,
        after,
        target_before,
        target_after,
        frame: problem.frame.map(|_| state.frame),
        initial_frame,
        targets,
        condition,
        unidentifiable: held.iter().map(|&k| names[k].0.clone()).collect(),
        iterations,
        row_residuals,
    })
}

impl Calibration {
    /// The identified machine: `nominal`'s name, limits and everything its description says
    /// beyond the geometry, on the identified geometry with the identified reading offsets.
    ///
    /// # Errors
    /// [`Error::InvalidPlatform`] when the identified geometry is not a valid machine (home
    /// unreachable on it, for one).
    pub fn machine(&self, nominal: &crate::Machine) -> Result<crate::Machine> {
        let platform =
            Platform::from_explicit(nominal.name(), self.geometry, *nominal.platform.limits())?
                .with_reading_offsets(JointVector {
                    slide: self.carriage_offsets,
                    leg: self.leg_offsets,
                })?;
        Ok(crate::Machine {
            platform,
            ..nominal.clone()
        })
    }

    /// A pose measured in the measurement frame, as a home-relative pose in `{B}` on a
    /// machine of home height `home_height` (metres): through the identified frame, or the
    /// first estimate with `initial`; unchanged when the measurements are in `{B}`.
    #[must_use]
    pub fn pose_in_base(&self, measured: &Pose, home_height: Real, initial: bool) -> Pose {
        let frame = if initial {
            self.initial_frame
        } else {
            self.frame
        };
        match frame {
            None => *measured,
            Some(f) => Placement {
                origin: f.apply(&Vector3::new(measured.x, measured.y, measured.z)),
                rotation: f.rotation * measured.rotation(),
            }
            .to_pose(home_height),
        }
    }
}
